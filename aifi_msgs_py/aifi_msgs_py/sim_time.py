"""Simulated time at the resolution of ``/clock``.

``/clock`` and every message stamp carry whole nanoseconds. A control tick's time
summed in-process (``start + k dt``) and the same time read off a message
(``sec + nanosec / 1e9``) can differ in the last bits of a float, and a
comparison on a tick (a window's edge, a timeout of a whole number of ticks)
then falls on one side in one deployment and on the other in the next. The
layers compare times at the clock's resolution, so a seeded run takes the same
decisions in-process and through the node graph.
"""

NANOSECOND_DIGITS = 9


def at_clock_resolution(seconds):
    """``seconds`` (a time, or a difference of two) rounded to the nanosecond."""
    return round(seconds, NANOSECOND_DIGITS)
