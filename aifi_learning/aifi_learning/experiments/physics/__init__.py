"""The simulated fish measured against published fish data (``aifi physics``): cruise, glide, sharp turn, the bump threshold."""
