"""The behaviours: each maps recent sensor readings to a swim pattern.

Small readable controllers (the chapter encodes its behaviours as fuzzy
logic controllers; where a behaviour steers by a continuous error, here
follow_wall, the error and its rate are combined into one steering score
and the pattern is picked by thresholds, which is what a three-rule fuzzy
controller with crisp output sets reduces to). All take a
:class:`~aifi_behaviours.perception.Perception` and the behaviour's own
parameters (:mod:`aifi_behaviours.params`), and return a
:class:`~aifi_msgs_py.enums.SwimPattern`.

Signs: yaw is counter-clockwise, so turning left increases it.
"""

import random

from aifi_msgs_py.angles import wrap
from aifi_msgs_py.enums import SwimPattern as P


def avoid_obstacle(seen, p):
    """The reflex: an obstacle close ahead or at a side -> turn away, sharply if very close.

    Returns None when nothing is close (the arbiter then runs the selected
    behaviour). Ahead, it turns toward the side with more room; a tie goes
    left, because the task keeps the wall on the right. At a side, it turns
    away only while that side's range is falling.
    """
    front, left, right = seen.ranges['front'], seen.ranges['left'], seen.ranges['right']
    if front < p.reflex_distance:
        turn_left = left >= right
        if front < p.sharp_distance:
            return P.SHARP_TURN_LEFT if turn_left else P.SHARP_TURN_RIGHT
        return P.CRUISE_TURN_LEFT if turn_left else P.CRUISE_TURN_RIGHT
    # A side wall is only a threat while the fish closes in on it: turning
    # away from a wall it is already leaving pivots the tail into it.
    if right < p.side_distance and seen.rate('right') < 0.0:
        return P.CRUISE_TURN_LEFT
    if left < p.side_distance and seen.rate('left') < 0.0:
        return P.CRUISE_TURN_RIGHT
    return None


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


def follow_wall(seen, p):
    """Keep the wall on the right at the appointed distance.

    Steering score ``u = gain (right - d) + damping d(right)/dt + yaw_damping
    yaw_rate`` (the gyro: a left yaw rate swings the fish away from the wall
    and its tail toward it, so it counts as drifting away): positive
    means drifting away from the wall (turn right), negative closing in
    (turn left); inside the dead band swim straight. The corrections are
    veers (wide turns that keep the IR on the wall and the tail off it),
    except a tight left turn when closing in on the wall. When the right IR
    loses the wall (an outside corner, the end of a wall, or it swung away)
    it turns right, tight: the wall is that way. If the wall has not come
    back within ``search_after`` seconds (more than half a circle) it is not
    near: swim straight on to find one (the reflex turns at what is ahead),
    rather than circle in open water for ever.
    """
    if not seen.sees('right'):
        if seen.unseen_for('right') > p.search_after:
            return P.CRUISE_STRAIGHT
        return P.CRUISE_TURN_RIGHT
    u = (p.gain * (seen.ranges['right'] - p.appointed_distance) + p.damping * seen.rate('right')
         + p.yaw_damping * seen.yaw_rate)
    if u > p.gain * p.tolerance:
        # Drifting off: veer back. A tight turn toward the wall would swing the
        # right IR round to look along the wall, past its range, and lose it.
        return P.CRUISE_VEER_RIGHT
    if u < -p.gain * p.tolerance:
        # Closer than the appointed distance. Closing in: turn away now. Holding
        # or easing off: veer, since a tight turn away would pivot the tail into
        # the wall.
        return P.CRUISE_TURN_LEFT if seen.rate('right') < 0.0 else P.CRUISE_VEER_LEFT
    return P.CRUISE_STRAIGHT


def find_wall(seen, p):
    """Swim straight until a wall is seen, then turn until it is on the right.

    A wall ahead or on the left is put on the right by turning left (toward
    and past it); once only the right IR sees it, swim straight (follow_wall
    takes over from there).
    """
    if seen.sees('front') or seen.sees('left'):
        return P.CRUISE_TURN_LEFT
    return P.CRUISE_STRAIGHT


class Wander:
    """Random choice among cruise_straight and cruise-in-left/right-turning (chapter 6.5.2),
    each held for a random time in [min_hold, max_hold], from a seeded generator."""

    CHOICES = (P.CRUISE_STRAIGHT, P.CRUISE_TURN_LEFT, P.CRUISE_TURN_RIGHT)

    def __init__(self, seed=None):
        self.rng = random.Random(seed)
        self.pattern = None
        self.until = -1.0

    def __call__(self, now, p):
        if self.pattern is None or now >= self.until:
            self.pattern = self.rng.choice(self.CHOICES)
            self.until = now + self.rng.uniform(p.min_hold, max(p.min_hold, p.max_hold))
        return self.pattern


def keep_level(seen, p):
    """Hold the desired depth (from the pressure sensor) with ascent / descent / level.

    Score ``e = (depth - desired) + damping * d(depth)/dt``: the pump takes
    seconds to fill, so the depth rate stands in for where the fish will be
    when a pump command has taken effect, and the fish levels off early
    instead of overshooting.
    """
    if seen.depth is None:
        return P.LEVEL
    error = seen.depth - p.desired_depth + p.damping * seen.depth_rate()
    if error > p.tolerance:
        return P.ASCENT
    if error < -p.tolerance:
        return P.DESCENT
    return P.LEVEL


def seek_goal(seen, p):
    """Turn toward the goal bearing (compass), straight when within tolerance."""
    if seen.yaw is None:
        return P.CRUISE_STRAIGHT
    error = wrap(p.goal_bearing - seen.yaw)
    if error > p.tolerance:
        return P.CRUISE_TURN_LEFT
    if error < -p.tolerance:
        return P.CRUISE_TURN_RIGHT
    return P.CRUISE_STRAIGHT
