"""The directions a rectangular tank's walls can run in, by the compass.

The task's tank is a rectangle (chapter 6.5.2's "tank walls"; the reflex's
``corner_angle`` says so too), so its four walls run at one compass bearing
plus multiples of 90 deg. A wall's direction taken from the compass alone is
off by whatever angle the fish met it at, or crabs at in a current; rounded to
the nearest of the four it is exact, as long as the fish met it within 45 deg
of its run. The bearing is the task's set-up, as the appointed distance is
(``follow_wall.wall_bearing``; not the chapter's, which does not say how its
follow-wall knows the wall's direction), corrected as the fish follows the
walls (:class:`TankBearing`): a compass bias turns every direction the fish
reads by the same angle, which the setting does not know.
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


class TankBearing:
    """The bearing of the tank's walls: ``wall_bearing`` plus a correction the walls teach.

    Set wrong (a compass bias turns every reading by one angle), the bearing
    puts each wall followed that far off its run, and follow-wall's swing
    bound holds the heading to the wrong direction until its trim (integral
    action, :class:`~aifi_behaviours.behaviours.FollowWall`) has moved the
    bound's centre onto the wall; each new wall starts untrimmed, so it does
    so at every wall. The trim is the measurement: while a wall is followed,
    ``dt / bearing_window`` of it per tick moves from the trim into this
    correction (:meth:`transfer`), which the next walls start from. Not all
    of it at once: in a current the trim also holds the crab angle, whose
    sign changes from a wall to the opposite one, so only an average over
    walls is the compass's own error. (The straight-swimming measurement of
    a wall's direction, ``FollowWall._measure_wall``, cannot teach it: with
    the bearing wrong the fish hardly swims straight long enough.)
    """

    def __init__(self):
        self.correction = 0.0   # added to wall_bearing (rad)

    def __call__(self, p):
        """The bearing under follow-wall's parameters ``p``, or None (see :func:`wall_bearing`)."""
        prior = wall_bearing(p)
        if prior is None or self.correction == 0.0:
            return prior
        return wrap(prior + self.correction)

    def transfer(self, trim, dt, p):
        """Move ``dt / bearing_window`` of follow-wall's ``trim`` (rad) into the correction;
        returns the angle moved, which the caller takes off its trim and adds to the wall's
        direction, so the swing bound's centre stays where it is. Nothing with the tank's
        walls not known or ``bearing_window`` 0."""
        if wall_bearing(p) is None or p.bearing_window <= 0.0:
            return 0.0
        moved = min(1.0, dt / p.bearing_window) * trim
        self.correction = wrap(self.correction + moved)
        return moved
