"""The directions a rectangular tank's walls can run in, by the compass.

The task's tank is a rectangle (chapter 6.5.2's "tank walls"; the reflex's
``corner_angle`` says so too), so its four walls run at one compass bearing
plus multiples of 90 deg. A wall's direction taken from the compass alone is
off by whatever angle the fish met it at, or crabs at in a current; rounded to
the nearest of the four it is exact, as long as the fish met it within 45 deg
of its run. The bearing is the task's set-up, as the appointed distance is
(``follow_wall.wall_bearing``; not the chapter's, which does not say how its
follow-wall knows the wall's direction): the fish cannot measure it, since
its compass gives its heading, not the direction it goes.
"""

import math

from aifi_msgs_py.angles import wrap

QUARTER_TURN = math.pi / 2


def nearest_wall(direction, bearing):
    """The tank wall direction (``bearing`` plus a multiple of 90 deg) nearest to
    ``direction`` (rad), or ``direction`` itself if either is None."""
    if direction is None or bearing is None:
        return direction
    return wrap(bearing + round(wrap(direction - bearing) / QUARTER_TURN) * QUARTER_TURN)


def wall_bearing(p):
    """The bearing ``nearest_wall`` rounds to under follow-wall's parameters ``p``, or None
    when they say the walls are not to be taken from it (``snap_to_walls`` off)."""
    return p.wall_bearing if p.snap_to_walls else None
