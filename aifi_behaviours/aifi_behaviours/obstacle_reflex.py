"""The avoid-obstacle reflex: the low-level behaviour that pre-empts the selected one.

Chapter 6.4.1: obstacle-avoiding "is not listed as one of actions in the
cognitive layer because it is a low-level behaviour". :func:`avoid_obstacle` says
what it asks for now; :class:`AvoidObstacle` commits its turn from a wall ahead
as one manoeuvre, and :data:`MANOEUVRES` names what it is doing with the tail.
:func:`guard_tail_clearance` keeps another behaviour's tight turn from pivoting
the tail into a near side wall. Each takes a
:class:`~aifi_behaviours.perception.Perception` and the reflex's parameters
(:class:`~aifi_behaviours.params.AvoidObstacleParams`) and returns a
:class:`~aifi_msgs_py.enums.SwimPattern` (or None: nothing close).

Signs: yaw is counter-clockwise, so turning left increases it.
"""

import dataclasses
import math
from typing import Optional

from aifi_msgs_py.angles import wrap
from aifi_msgs_py.enums import SwimPattern as P
from aifi_behaviours.tank_walls import QUARTER_TURN, nearest_wall


def avoid_obstacle(seen, p, sides=('left', 'right')):
    """What the reflex asks for now: turn away from an obstacle ahead, veer off a side one.

    Returns None when nothing is close (the arbiter then runs the selected
    behaviour). Ahead, it turns toward the side with more room, sharply if
    very close; a tie goes left, because the task keeps the wall on the
    right. A turn away from a wall ahead is committed by
    :class:`AvoidObstacle`. At a side, it veers away only while that side's
    range is falling: a tight turn away would first push the fish toward
    the wall (a bent tail steers like a rudder: turning left crabs the fish
    to the right) and pivot its tail into it, and turning away from a wall
    the fish is already leaving does only that.
    """
    front, left, right = seen.ranges['front'], seen.ranges['left'], seen.ranges['right']
    if front < p.reflex_distance:
        turn_left = left >= right
        if front < p.sharp_distance:
            return P.SHARP_TURN_LEFT if turn_left else P.SHARP_TURN_RIGHT
        return P.CRUISE_TURN_LEFT if turn_left else P.CRUISE_TURN_RIGHT
    if 'right' in sides and right < p.side_distance and seen.rate('right') < 0.0:
        return P.CRUISE_VEER_LEFT
    if 'left' in sides and left < p.side_distance and seen.rate('left') < 0.0:
        return P.CRUISE_VEER_RIGHT
    return None


# What AvoidObstacle is doing with the tail (AvoidObstacle.manoeuvre), by name.
CORNER_TURN = 'corner turn'
OPEN_WATER_TURN = 'turn from a wall met in open water'
NARROW_TURN = 'turn past a narrow obstacle'
HOLD = 'heading held after a turn'
MANOEUVRES = (CORNER_TURN, OPEN_WATER_TURN, NARROW_TURN, HOLD)


@dataclasses.dataclass
class _Turn:
    """A turn away from a wall ahead, as :class:`AvoidObstacle` commits to it."""

    pattern: P                        # the turn's swim pattern
    side: float                       # +1 left, -1 right
    wall: Optional[float]             # direction of the wall to follow next (rad), if known
    start_heading: Optional[float]    # beat-averaged compass at the start (rad), if any
    start: float                      # when it began (s)
    followed: Optional[float]         # direction of the wall followed before (rad), if any
    lost_at: Optional[float]          # see AvoidObstacle._wall_lost_at (rad), if known
    narrow: bool = False              # left the front IR's view early: a post, a fish


class AvoidObstacle:
    """The reflex with its turns committed: a wall ahead is turned from by the compass.

    Chapter 6.5.2 asks the fish to "follow tank walls in an appointed
    distance, be able to avoid the corner and other fishes". With the
    reactive hydrodynamics a cruise turn pivots the fish about its heavy
    head (90 deg in about 1.2 s, the head 0.18 m forward and hardly
    sideways) while its tail sweeps toward the side it turns from, and the
    heavy body keeps its course: after the turn it slides on sideways (about
    0.2 m) and its head weathervanes back toward the old course. Decided
    afresh every tick from ranges the turn itself sweeps across the walls,
    the turn overturned, swung the tail into the new wall or stopped short.
    So a wall ahead is turned from as one manoeuvre:

    1. a wall closer than ``reflex_distance`` ahead starts a cruise turn
       toward the side with more room. Following a wall, it is an inside
       corner of the rectangular tank: the next wall runs ``corner_angle``
       round from the one followed (unless the compass points more than
       ``same_wall_angle`` into the wall it follows: then that is the wall
       ahead, and the turn is back along it). The compass as it reads, not
       its beat average: the fish may be mid-veer, and the average lags it
       by tens of degrees;
    2. the turn goes on until the compass is ``turn_past`` beyond that
       direction, or for ``turn_timeout``. A wall met from open water (its
       direction unknown) is turned from until it is out of view ahead and
       the side IR no longer closes on it. An obstacle the front IR loses
       before the turn has reached ``narrow_angle`` is narrow (a post,
       another fish: a wall stays in view far longer) and the turn ends at
       ``narrow_angle``, once the side IR no longer closes (an oblique wall
       leaves the front IR's view as early). At an inside corner a flat
       wall leaves the view once the compass is ``acos(front cos(theta0) /
       range)`` round from the wall followed (``theta0`` the compass's angle
       into the turn at its start, :meth:`_wall_lost_at`): for one met near
       the IR's range, or with the fish already pointing into the turn,
       well short of ``narrow_angle``, and only losing it sooner than that
       is narrow there;
    3. then the heading ``hold_past`` beyond the new wall's direction (a
       narrow obstacle: the heading turned to) is held with veers for at
       least ``settle_time`` s and until reached, whatever the selected
       behaviour asks, while the sideslip dies out: a correction toward or
       away from the new wall meanwhile would swing the tail or the sliding
       head into it. A wall coming into view ahead meanwhile ends the hold
       and is turned from at once (the fish goes where it points: veering on
       to the held heading would swim it into that wall). So does the side
       IR turned from closing within ``side_distance``: a current or a slide
       pushes the fish onto the new wall, or the "post" was a wall met at an
       angle (as early out of view) that the heading still points into; the
       selected behaviour, steering by that range, corrects it. After a wall
       met from open water, or a narrow obstacle with no wall followed, the
       selected behaviour has the tail at once: no slide to wait for, and a
       flat wall met near the IR's range leaves the view as soon as a post.

    With the tank's walls known (``bearing``, see
    :mod:`aifi_behaviours.tank_walls`) a wall met from open water is no
    longer of unknown direction: the wall ahead is the tank wall nearest
    square to the compass (within ``square_within``), and a turn left from
    it is turned and held as at a corner, to the tank wall a quarter turn
    round from the compass.

    ``course`` says afterwards which way the wall to follow runs, and
    ``oblique`` that it is unknown (for follow-wall). Very close ahead
    (``sharp_distance``) the turn is a sharp turn, which the swim-pattern
    generator runs to its end by itself.

    ``turn_past`` is set by ``aifi wall-bumps``: the fish goes nearly where it
    points, so an overturn carries it off the new wall and back onto it steeply.
    ``hold_past`` is 0 by ``aifi lap-seeds``: held past the new wall, the
    front IR's cone points away from a post on the follow line.
    """

    def __init__(self):
        self.turn = None     # the turn under way (:class:`_Turn`)
        self.hold = None     # (heading to hold, until, side IR turned from or None)
        self.course = None   # direction of the wall to follow after the last turn (rad)
        self.oblique = False   # ... unknown: the last turn was from a wall met at an angle

    @property
    def busy(self):
        return self.turn is not None or self.hold is not None

    @property
    def manoeuvre(self):
        """What the reflex is doing with the tail, by name (:data:`MANOEUVRES`), or None:
        a turn with the next wall's direction known from the one followed (an inside corner;
        or, the fish pointing more than ``same_wall_angle`` into the wall it follows, back
        along that wall: both are :data:`CORNER_TURN`), from a wall met in open water (its
        direction known or not), past a narrow obstacle
        (one lost from view early, whatever the turn began as), or the heading held after
        one."""
        if self.turn is not None:
            if self.turn.narrow:
                return NARROW_TURN
            known = self.turn.wall is not None and self.turn.followed is not None
            return CORNER_TURN if known else OPEN_WATER_TURN
        return HOLD if self.hold is not None else None

    def __call__(self, seen, now, p, course=None, sides=('left', 'right'), bearing=None):
        """``course``: the direction of the wall being followed, if known. ``sides``: the
        side walls it veers off (see :func:`avoid_obstacle`). ``bearing``: the compass
        bearing of the tank's walls, if known (:func:`~aifi_behaviours.tank_walls.
        wall_bearing`)."""
        if self.turn is not None:
            pattern = self._turning(seen, now, p)
            if pattern is not None:
                return pattern
        wanted = avoid_obstacle(seen, p, sides)
        if self.hold is not None:
            heading, until, far = self.hold
            settled = heading is None or seen.yaw is None or \
                abs(wrap(heading - seen.yaw)) <= p.hold_tolerance
            if now >= until + p.turn_timeout or (now >= until and settled):
                self.hold = None
            elif far is not None and seen.ranges[far] < p.side_distance and seen.closing(far):
                # Pushed onto the new wall (a current, a slide the hold does not outlast):
                # the selected behaviour, which steers by that wall's range, corrects it.
                self.hold = None
            elif wanted in (P.SHARP_TURN_LEFT, P.SHARP_TURN_RIGHT):
                self.hold = None
                return wanted
            elif wanted not in (P.CRUISE_TURN_LEFT, P.CRUISE_TURN_RIGHT):
                return self._holding(seen, heading, p)
            # A wall ahead ends the hold at once: the fish goes where it points, so
            # veering on to the held heading swims it into that wall.
        if wanted in (P.CRUISE_TURN_LEFT, P.CRUISE_TURN_RIGHT):
            side = 1.0 if wanted is P.CRUISE_TURN_LEFT else -1.0
            heading = seen.mean_yaw(p.heading_window)
            self.turn = _Turn(wanted, side, self._next_wall(side, seen.yaw, course, p, bearing),
                              heading,
                              now, course, self._wall_lost_at(seen, side, course))
            self.hold = None
        return wanted

    @staticmethod
    def _next_wall(side, heading, course, p, bearing=None):
        """The direction of the wall to follow once turned, if known: at an inside corner
        ``corner_angle`` round from the one followed; the one followed itself if the fish
        points more than ``same_wall_angle`` into it (what is ahead is that wall). With no
        wall followed but the tank's walls known (``bearing``), a turn left goes to the tank
        wall a quarter turn round from the compass: the wall ahead is the one nearest square
        to it, and the turn puts it on the right, the side the task follows. Not so when the
        compass is more than ``square_within`` off square to that wall (the wall ahead may as
        well be the other wall of a corner: met 53 deg off, the fish took the wrong one and
        turned to follow the wall behind it), nor for a turn right (it would put the wall on
        the left, no wall to follow): those end as from any wall of unknown direction."""
        if heading is None:
            return None
        if course is None:
            if bearing is None or side < 0:
                return None
            ahead = nearest_wall(heading, bearing)   # the direction square to the wall ahead
            if abs(wrap(heading - ahead)) > p.square_within:
                return None
            return wrap(ahead + side * QUARTER_TURN)
        if side * wrap(heading - course) < -p.same_wall_angle:
            return course
        return wrap(course + side * p.corner_angle)

    @staticmethod
    def _wall_lost_at(seen, side, course):
        """At an inside corner (``course``, the wall followed, known), how far round from
        ``course`` the compass will be when a flat next wall, square to it, leaves the front
        IR's view (rad).

        Met at range ``front`` with the compass ``theta0`` round from the course, the wall is
        ``front cos(theta0)`` ahead along the course; the beam leaves it at
        ``acos(front cos(theta0) / range)``. A fish already pointing into the turn (a veer
        away from the followed wall before it) loses the wall that much sooner, and losing
        it there is no sign of a post. The instantaneous compass, not the beat-averaged
        heading: it is the beam's direction now that counts."""
        if course is None or seen.yaw is None:
            return None
        theta0 = side * wrap(seen.yaw - course)
        ahead = seen.ranges['front'] * math.cos(theta0)
        return math.acos(max(-1.0, min(1.0, ahead / seen.max_range)))

    def _turning(self, seen, now, p):
        turn = self.turn
        pattern, side, wall, start_heading, start, followed = (
            turn.pattern, turn.side, turn.wall, turn.start_heading, turn.start, turn.followed)
        if start_heading is None or seen.yaw is None:   # no compass: by time alone
            if now - start < p.turn_timeout:
                return pattern
            self.turn, self.hold, self.course = None, (None, now + p.settle_time, None), None
            return None
        turned = side * wrap(seen.yaw - start_heading)
        # At an inside corner (the next wall expected ahead) a flat wall stays in the front
        # IR's view until the compass is ``lost_at`` round from the wall followed: one met at
        # the edge of the range (the reflex distance is nearly the IR's range), or with the
        # fish already pointing into the turn, leaves it well before narrow_angle. (From
        # open water a post met there leaves the view as late as that: there narrow_angle
        # alone decides.)
        early = turned < p.narrow_angle
        if wall is not None and turn.lost_at is not None:
            early = early and side * wrap(seen.yaw - followed) < turn.lost_at
        if early and not seen.sees('front'):
            turn.narrow = True    # lost from view this soon: a post, a fish
        narrow = turn.narrow
        far = 'right' if side > 0 else 'left'
        if narrow:
            # (an oblique wall leaves the front IR's view as early; the side IR still closes)
            done = turned >= p.narrow_angle and not seen.closing(far)
        elif wall is not None:
            done = side * wrap(seen.yaw - wall) >= p.turn_past
        else:
            # A wall met from open water, its direction unknown: until it is out of view
            # ahead and no longer closing on the side turned from.
            done = not seen.sees('front') and not seen.closing(far)
        if not done and now - start < p.turn_timeout:
            return pattern
        self.turn = None
        if narrow and followed is not None:
            # Past a post or a fish: on at the heading turned to; the wall is where it was.
            self.hold = (wrap(start_heading + side * p.narrow_angle), now + p.settle_time, far)
            self.course = followed
        elif wall is not None:
            self.hold = (wrap(wall + side * p.hold_past), now + p.settle_time, far)
            self.course = wall
        else:
            # From open water (narrow too: see the docstring): follow-wall at once.
            self.hold, self.course, self.oblique = None, None, True
        return None

    @staticmethod
    def _holding(seen, heading, p):
        if heading is None or seen.yaw is None:
            return P.CRUISE_STRAIGHT
        error = wrap(heading - seen.yaw)
        if error > p.hold_tolerance:
            return P.CRUISE_VEER_LEFT
        if error < -p.hold_tolerance:
            return P.CRUISE_VEER_RIGHT
        return P.CRUISE_STRAIGHT


def guard_tail_clearance(pattern, seen, p):
    """No tight turn away from a near side wall: swim straight instead.

    A cruise turn pivots the fish about its heavy head, so its tail sweeps
    toward the side it turns away from; with a wall within
    ``tail_clearance`` there the tail would strike it. Straight on, the
    fish leaves the wall as it came (the reflex handles closing in).
    """
    if pattern is P.CRUISE_TURN_LEFT and seen.ranges['right'] < p.tail_clearance:
        return P.CRUISE_STRAIGHT
    if pattern is P.CRUISE_TURN_RIGHT and seen.ranges['left'] < p.tail_clearance:
        return P.CRUISE_STRAIGHT
    return pattern
