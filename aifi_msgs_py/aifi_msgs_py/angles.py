"""Angle helpers shared by the simulator, the payoff probes and evaluation."""

import math


def wrap(angle):
    """The same direction as ``angle``, in [-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def heading_change(yaws):
    """Total signed turn along a sequence of yaw samples (rad), unwrapping +-pi jumps.

    Positive is counter-clockwise (a left turn). Consecutive samples must be
    less than pi apart for the unwrapping to be right, which a compass
    sampled at 50 Hz always is for a fish.
    """
    total = 0.0
    it = iter(yaws)
    try:
        prev = next(it)
    except StopIteration:
        return 0.0
    for yaw in it:
        total += wrap(yaw - prev)
        prev = yaw
    return total
