"""Deployed controllers scored from the overhead camera: laps, the tank matrix, a school of fish, where follow-wall bumps."""
