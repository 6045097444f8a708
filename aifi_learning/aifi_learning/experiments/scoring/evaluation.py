"""Evaluation from the overhead camera: laps of the tank border.

This is the only kind of module that reads the camera's track (the
chapter's overhead camera, ``ground_truth/odom``): it scores a run after
the fact, and nothing in it feeds a controller.
"""

import math

from aifi_msgs_py.angles import wrap
from aifi_msgs_py.sim_time import at_clock_resolution


def border_lap(track, tank, since=None, near=0.5):
    """Time (s, from ``since``) of the first full lap of the border, or None.

    A lap is complete when, since ``since``, the heading has turned a full
    circle counter-clockwise (the wall on the right) and the fish has been
    within ``near`` metres of each of the four walls in turn. The time is at the clock's
    resolution: the graph's camera stamps are whole nanoseconds, the in-process ones float
    sums of ticks, and the same lap must come out the same either way.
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
            return at_clock_resolution(o.stamp - t0)
    return None


def desired_path_error(o, tank, offset):
    """Position (m) and heading (rad) error of one camera sample against the desired path.

    The desired path (the chapter's dashed line, Figure 6.5) is the border
    inset by ``offset`` (the appointed distance plus the IR's offset from the
    head's centre line), swum counter-clockwise (wall on the right). The
    nearest side gives both the distance and the direction to swim.
    """
    x0, y0, x1, y1 = offset, offset, tank.length - offset, tank.width - offset
    sides = (  # (distance to the side's line, direction along it)
        (abs(o.y - y0), 0.0), (abs(x1 - o.x), math.pi / 2),
        (abs(y1 - o.y), math.pi), (abs(o.x - x0), -math.pi / 2))
    # Nearest side first; at a corner (two sides equally near) the one swum along.
    return min((distance, abs(wrap(o.yaw - heading))) for distance, heading in sides)


def desired_path_offset(appointed_distance=None):
    """How far the desired path lies inside the border (m): the appointed distance
    (follow-wall's, by default) plus the right IR's offset from the head's centre
    line (half the head's width), since the IR measures from the head's side and the
    camera tracks its centre."""
    from aifi_behaviours.params import FollowWallParams
    from aifi_sim.config import FishConfig
    if appointed_distance is None:
        appointed_distance = FollowWallParams().appointed_distance
    return appointed_distance + FishConfig().head_width / 2


def trip_rms_parts(track, tank, offset):
    """The two parts of a trip's RMS error (Figure 6.6): (RMS position error in m,
    RMS heading error in rad) over the camera samples of ``track``; NaN for none.

    The chapter sums the two parts without saying in which units; metres and
    radians make 10 cm off the path weigh as much as 5.7 degrees off its heading.
    """
    if not track:
        return math.nan, math.nan
    errors = [desired_path_error(o, tank, offset) for o in track]
    position = math.sqrt(sum(p * p for p, _ in errors) / len(errors))
    heading = math.sqrt(sum(h * h for _, h in errors) / len(errors))
    return position, heading


def trip_rms_error(track, tank, offset):
    """RMS error of one trip (Figure 6.6): RMS position error (m) + RMS heading error (rad)."""
    position, heading = trip_rms_parts(track, tank, offset)
    return position + heading
