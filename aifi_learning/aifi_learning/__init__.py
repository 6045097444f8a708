"""Aifi learning: policy gradient (Alg. 6.1), Q-learning trainer, experiments, plots, aifi CLI."""
