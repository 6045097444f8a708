"""Evaluation from the overhead camera: laps of the tank border.

This is the only kind of module that reads the camera's track (the
chapter's overhead camera, ``ground_truth/odom``): it scores a run after
the fact, and nothing in it feeds a controller.
"""

import math

from aifi_msgs_py.angles import wrap


def border_lap(track, tank, since=None, near=0.5):
    """Time (s, from ``since``) of the first full lap of the border, or None.

    A lap is complete when, since ``since``, the heading has turned a full
    circle counter-clockwise (the wall on the right) and the fish has been
    within ``near`` metres of each of the four walls in turn.
    """
    samples = [o for o in track if since is None or o.stamp >= since]
    if len(samples) < 2:
        return None
    t0 = samples[0].stamp
    turned, previous = 0.0, samples[0].yaw
    visited = set()
    for o in samples:
        turned += wrap(o.yaw - previous)
        previous = o.yaw
        for wall, distance in (('south', o.y), ('east', tank.length - o.x),
                               ('north', tank.width - o.y), ('west', o.x)):
            if distance < near:
                visited.add(wall)
        if turned >= 2 * math.pi and len(visited) == 4:
            return o.stamp - t0
    return None
