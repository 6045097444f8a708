"""The learning runs (Algorithm 6.1 on swim patterns and follow-wall gains, Algorithm 6.2 on the border and vertical tasks), what they learn, their checkpoints and the learning criterion."""
