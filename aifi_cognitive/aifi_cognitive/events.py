"""Binary events of the cognitive layer and the states they make (section 6.4.1).

"Each event is denoted by a binary variant bv. Once an event occurs, the
related bv is set to 1, otherwise it is clear to 0. Grouping n events
(bv_1, ..., bv_n) in an order generates a state cs for the cognitive layer"
(section 6.4.1). The events come from a *temporal and spatial combination*
of several sensors: here, the recent history of the IR sensors (and the
pressure sensor for the vertical events). The fish cannot localise itself,
so nothing here reads the overhead camera.

Level events (section 6.5.2, tank border exploration)
-----------------------------------------------------

* ``bv1``: is the wall on the right side of Aifi?
* ``bv2``: is Aifi in a reasonable range from the wall? ("similar to bv1 but
  it has more strict conditions")
* ``bv3``: is the wall on the left side of Aifi? ("the nearest wall is on
  the left side of fish", i.e. it swims the wrong way round the tank)

Table 6.1 (bv1 = 1 and bv3 = 1 exclude each other, and so do bv1 = 0 and
bv2 = 1, so 2^3 = 8 combinations shrink to 4 states)::

    cs_l | bv1 | bv2 | bv3 | meaning
    -----+-----+-----+-----+-------------------------------------
      0  |  0  | (0) |  0  | no wall on either side (open water)
      1  |  0  | (0) |  1  | wall on the left (wrong direction)
      2  |  1  |  0  | (0) | wall on the right, out of range
      3  |  1  |  1  | (0) | wall on the right at the appointed distance

(the chapter's "N/A" entries are in brackets: they can only be 0).

How the events are decided from the last ``history`` IR samples (the
chapter only says "recent history of these sensors satisfied some
conditions"; these are our conditions):

* A side *sees something* when at least ``seen_fraction`` of its readings
  in the history are below ``max_range`` (the IR reads exactly
  ``max_range`` for "no return"). A fraction, not one reading, so that a
  single noisy reading or a passing fish does not flip the state.
* ``bv1``: the right side sees something AND the left did not see something
  nearer: either the left does not see something (in the sense above) or
  the median of its seen readings is >= the median of the right's seen
  readings. The median, not the mean, so that a few stray readings do not
  move it.
* ``bv3``: the mirror: the left sees something AND it is strictly nearer
  than anything the right sees.
* A tie (both sides see the wall at the same median distance, e.g. in a
  narrow channel) goes to the right, ``bv1 = 1``: the task wants the wall on
  the right, and follow-wall can work with a wall on the right whatever is
  on the left, so this is the state that lets the planner keep following.
  The two rules therefore never hold together, as Table 6.1 requires.
* ``bv2`` = ``bv1`` AND at least ``in_range_fraction`` of *all* the right
  readings of the history (not only the seen ones) are within
  ``appointed_distance`` +- ``distance_tolerance``: stricter than ``bv1`` in
  both the fraction and the distance, as the chapter says.
* The front IR is used for bumps only. The chapter lists it among the
  sensors of bv1; we leave it out of bv1 because a wall ahead while the
  right wall is still there (a corner) is not a lost wall: turning at the
  corner is follow-wall's and avoid-obstacle's job in the behaviour layer,
  and counting it would make bv1 flicker at every corner.

A *bump* (reward -3, section 6.5.2) is a new IR sample with the front IR at
or below ``bump_range`` or a side IR at or below ``bump_side_range``, or a
forward deceleration spike from the accelerometer (an impact stops the
head faster than the water can).

Vertical events (section 6.4.1's example; the vertical MDP Gamma_v)
-------------------------------------------------------------------

The tank border task has no vertical actions ("the keep-level behaviour is
capable enough"), but the chapter defines the vertical MDP, so its events
are here: see :func:`vertical_events` and :func:`vertical_situation` (the vertical
MDP's state adds the previous vertical action to the situation:
:func:`aifi_cognitive.mdp.vertical_state`).
"""

import dataclasses
import math
import numbers
import statistics
from collections import deque

import numpy as np

from aifi_msgs_py import coordination
from aifi_msgs_py.readings import in_full_scale
from aifi_msgs_py.settings import setting, validate

# --- level states (Table 6.1) ------------------------------------------------

N_LEVEL_STATES = 4
LEVEL_STATE_NAMES = (
    'open_water',           # 0: bv1=0, bv3=0
    'wall_left',            # 1: bv1=0, bv3=1
    'wall_right_far',       # 2: bv1=1, bv2=0
    'wall_right_in_range',  # 3: bv1=1, bv2=1
)


def _event_bit(name, value):
    """``value`` as 0 or 1; ``ValueError`` naming it unless it is a bool or an int 0/1."""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, numbers.Integral) and value in (0, 1):
        return int(value)
    raise ValueError(f'{name} = {value!r} is not an event: give a bool or 0/1')


def level_state(bv1, bv2, bv3):
    """The level state cs_l of Table 6.1 from the events (bv1, bv2, bv3).

    ``cs_l <- bv1, bv2, bv3`` (section 6.4.1), reduced to four states because
    bv1 = 1 excludes bv3 = 1 and bv1 = 0 excludes bv2 = 1 (Table 6.1);
    those combinations raise ``ValueError``.
    """
    bv1, bv2, bv3 = _event_bit('bv1', bv1), _event_bit('bv2', bv2), _event_bit('bv3', bv3)
    if bv1 and bv3:
        raise ValueError(
            f'impossible events (bv1={bv1}, bv2={bv2}, bv3={bv3}): the wall cannot be '
            'the nearest on both the right (bv1) and the left (bv3) (Table 6.1)')
    if bv2 and not bv1:
        raise ValueError(
            f'impossible events (bv1={bv1}, bv2={bv2}, bv3={bv3}): in range of the wall '
            '(bv2) needs the wall on the right (bv1) (Table 6.1)')
    if bv1:
        return 3 if bv2 else 2
    return 1 if bv3 else 0


def level_events(state):
    """The events (bv1, bv2, bv3) of level state ``state`` (Table 6.1 read backwards)."""
    check_state('state', state, N_LEVEL_STATES)
    return ((0, 0, 0), (0, 0, 1), (1, 0, 0), (1, 1, 0))[state]


def check_state(name, state, n_states):
    """``ValueError`` naming ``name`` unless ``state`` is an int in [0, n_states)."""
    if isinstance(state, (bool, np.bool_)) or not isinstance(state, numbers.Integral):
        raise ValueError(f'{name} = {state!r} is not an integer state')
    if not 0 <= state < n_states:
        raise ValueError(f'{name} = {state!r} is outside [0, {n_states})')


# --- level events from the IR history ----------------------------------------

@dataclasses.dataclass(frozen=True)
class EventConfig:
    """Thresholds of the level events and the bump (see the module docstring)."""

    history: int = setting(
        10, 1, 200, 'IR samples the level events look back over (10 = 0.5 s at 20 Hz)')
    max_range: float = setting(
        0.40, 0.05, 2.0, "the IR reading that means nothing seen, the IR's range (m)")
    # The behaviour layer's (follow_wall.appointed_distance, its one owner): given to the
    # extractor, never a planner parameter; planner_node follows behaviour_node's value.
    appointed_distance: float = setting(
        coordination.APPOINTED_DISTANCE_DEFAULT, *coordination.APPOINTED_DISTANCE_RANGE,
        'distance to the right wall that follow-wall keeps (m)')
    distance_tolerance: float = setting(
        0.07, 0.005, 0.2, 'how far from appointed_distance still counts as in range, bv2 (m)')
    seen_fraction: float = setting(
        0.6, 0.05, 1.0, 'fraction of the history in which a side IR must see something')
    in_range_fraction: float = setting(
        0.8, 0.05, 1.0, 'fraction of the history the right IR must read in range for bv2')
    bump_range: float = setting(
        0.05, 0.0, 0.2, 'front IR at or below this is a bump (m)')
    bump_side_range: float = setting(
        0.03, 0.0, 0.2, 'left or right IR at or below this is a bump (m)')
    # Between the tail beat's surge and a head-on bump, both measured on the simulator
    # by `aifi physics` (physics.json's bump section; docs/physics.md;
    # aifi_learning.experiments.physics.bump_threshold): the geometric mean of free
    # swimming's most negative forward specific force (every pattern, from rest, cruising and
    # switching) and of the weakest head-on bump at swimming speed, rounded to 0.5.
    # Too low, the tail beat passes for an impact and teaches the planner that every
    # behaviour bumps; slow nudges and oblique scrapes fall under it, and the IR bump
    # ranges above catch those. tests/test_bump_threshold.py checks both sides.
    bump_deceleration: float = setting(
        8.0, 0.1, 100.0, 'forward specific force below minus this is an impact (m/s^2)')


def _reading(value):
    """``value`` as a float if it is a usable IR or accelerometer reading, else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


class EventExtractor:
    """Level events (bv1, bv2, bv3) and bumps from the recent IR history.

    Feed it with :meth:`add_ir` (and optionally :meth:`add_accel`); read
    :meth:`events`, :meth:`state` and :meth:`bumped`. Changing
    :attr:`config` (or :meth:`set_appointed_distance`) takes effect on the
    next :meth:`events` call; the history is kept.
    """

    def __init__(self, config=None):
        self._config = None
        self._front = self._left = self._right = None
        self.config = config if config is not None else EventConfig()
        self.reset()

    @property
    def config(self):
        return self._config

    @config.setter
    def config(self, config):
        validate(config)
        if not isinstance(config.history, numbers.Integral) or isinstance(config.history, bool):
            raise ValueError(f'EventConfig.history = {config.history!r} is not an integer')
        self._config = config
        if self._right is not None:  # keep the newest samples in a history of the new length
            self._front = deque(self._front, maxlen=config.history)
            self._left = deque(self._left, maxlen=config.history)
            self._right = deque(self._right, maxlen=config.history)

    def set_appointed_distance(self, distance):
        """Set the wall distance bv2 is about (e.g. a cognitive action changed it)."""
        self.config = dataclasses.replace(self._config, appointed_distance=distance)

    def reset(self):
        """Forget the history, any pending bump and the rejected count (a fresh extractor)."""
        history = self._config.history
        self._front = deque(maxlen=history)
        self._left = deque(maxlen=history)
        self._right = deque(maxlen=history)
        self._bump_pending = False
        self.rejected = 0
        self.bumps = 0

    @property
    def n_samples(self):
        """IR samples in the history now (at most ``config.history``)."""
        return len(self._right)

    def add_ir(self, front, left, right):
        """Add one sample of the three horizontal IR ranges (m); return whether it was kept.

        A sample with any value that is not a finite, non-negative number
        (NaN, inf, negative, None) is dropped whole and counted in
        :attr:`rejected`: the three readings of a sample belong together,
        and a broken reading says nothing about the wall. Readings above
        ``max_range`` are kept and mean "nothing seen".
        """
        values = [_reading(v) for v in (front, left, right)]
        if any(v is None or v < 0.0 for v in values):
            self.rejected += 1
            return False
        front, left, right = values
        self._front.append(front)
        self._left.append(left)
        self._right.append(right)
        cfg = self._config
        if front <= cfg.bump_range or min(left, right) <= cfg.bump_side_range:
            self._register_bump()
        return True

    def add_accel(self, forward):
        """Add one forward specific force (m/s^2, body frame); an impact is a bump.

        A non-finite value, or one beyond the accelerometer's full scale
        (:data:`aifi_msgs_py.readings.FULL_SCALE`: no impact, a fault), is dropped and
        counted in :attr:`rejected`. Returns whether it was kept.
        """
        forward = _reading(forward)
        if forward is None or not in_full_scale('accel', forward):
            self.rejected += 1
            return False
        if forward < -self._config.bump_deceleration:
            self._register_bump()
        return True

    def _register_bump(self):
        self._bump_pending = True
        self.bumps += 1

    def bumped(self):
        """Whether there was a bump since the last call (reading it clears it)."""
        bumped, self._bump_pending = self._bump_pending, False
        return bumped

    def events(self):
        """The level events (bv1, bv2, bv3) as ints, from the history now (module docstring)."""
        n = len(self._right)
        if n == 0:
            return (0, 0, 0)
        cfg = self._config
        seen_right = [r for r in self._right if r < cfg.max_range]
        seen_left = [r for r in self._left if r < cfg.max_range]
        right_sees = len(seen_right) >= cfg.seen_fraction * n
        left_sees = len(seen_left) >= cfg.seen_fraction * n
        # Ties go to the right: the task keeps the wall on the right.
        left_nearer = (right_sees and left_sees and
                       statistics.median(seen_left) < statistics.median(seen_right))
        wall_right = right_sees and not left_nearer
        wall_left = left_sees and (not right_sees or left_nearer)
        in_range = sum(abs(r - cfg.appointed_distance) <= cfg.distance_tolerance
                       for r in self._right)
        wall_in_range = wall_right and in_range >= cfg.in_range_fraction * n
        return (int(wall_right), int(wall_in_range), int(wall_left))

    def state(self):
        """The level state cs_l (Table 6.1) of :meth:`events`."""
        return level_state(*self.events())

    def wall_ahead(self):
        """Whether the front IR saw a wall in any sample of the history.

        Not an event of Table 6.1: the reward uses it to tell a wall *lost*
        from a wall *handed over* at an inside corner, where the right IR
        leaves one wall because the fish turns to follow the next one, which
        the front IR sees.
        """
        return any(f < self._config.max_range for f in self._front)


# --- vertical events ------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class VerticalEventConfig:
    """Thresholds of the vertical events (depth positive downward, m)."""

    desired_depth: float = setting(
        coordination.DESIRED_DEPTH_DEFAULT, *coordination.DESIRED_DEPTH_RANGE,
        "the task's depth (m below the surface): at_desired_depth is measured from it")
    depth_tolerance: float = setting(
        0.05, 0.005, 0.5, 'how far from desired_depth still counts as at it (m)')
    near_bottom_range: float = setting(
        0.3, 0.0, 2.0, 'down IR at or below this means near the bottom (m): over an '
        'obstacle 0.1-0.2 m below the fish\'s underside, whatever the set-point')
    near_surface_depth: float = setting(
        0.1, 0.0, 2.0, 'depth at or above this (shallower) means near the surface (m)')
    contact_range: float = setting(
        0.03, 0.0, 0.2, "down IR at or below this is touching what is below (m; the IR's "
        'least range is 0.02 m)')


N_VERTICAL_SITUATIONS = 6
VERTICAL_SITUATION_NAMES = (
    'mid_water_off_depth',        # 0: ns=0, ad=0, nb=0
    'mid_water_at_depth',         # 1: ns=0, ad=1, nb=0
    'near_surface_off_depth',     # 2: ns=1, ad=0, nb=0
    'near_surface_at_depth',      # 3: ns=1, ad=1, nb=0
    'near_bottom_off_depth',      # 4: ns=0, ad=0, nb=1
    'near_bottom_at_depth',       # 5: ns=0, ad=1, nb=1
)


def depth_from_pressure(pascal, rho=1000.0, g=9.81, atmosphere=101325.0):
    """Depth (m, positive down) from absolute pressure: d = (p - p_atm) / (rho g).

    Not clamped: sensor noise can give a few millimetres above the surface,
    which :func:`vertical_events` reads as near the surface anyway.
    """
    for name, value in (('pascal', pascal), ('rho', rho), ('g', g), ('atmosphere', atmosphere)):
        if _reading(value) is None:
            raise ValueError(f'depth_from_pressure: {name} = {value!r} is not a finite number')
    if rho <= 0 or g <= 0:
        raise ValueError(f'depth_from_pressure: rho = {rho!r} and g = {g!r} must be positive')
    return (float(pascal) - atmosphere) / (rho * g)


def vertical_events(depth, down_range, config=None):
    """The vertical events (near_surface, at_desired_depth, near_bottom) as ints.

    * near_surface = depth <= ``near_surface_depth`` (pressure sensor).
    * at_desired_depth = |depth - ``desired_depth``| <= ``depth_tolerance``.
    * near_bottom = the down IR reads at or below ``near_bottom_range`` AND
      the pressure says we are not near the surface: the chapter's own
      example of an event from two sensors ("if the down-facing infrared
      sensor outputs a higher value and the pressure sensor is larger than
      a threshold value, they indicate that the fish is near to the bottom",
      section 6.4.1). This makes near_surface and near_bottom exclusive.

    ``depth`` must be finite; ``down_range`` a non-negative number (inf is
    "nothing seen").
    """
    cfg = validate(config if config is not None else VerticalEventConfig())
    if _reading(depth) is None:
        raise ValueError(f'vertical_events: depth = {depth!r} is not a finite number')
    if isinstance(down_range, bool) or not isinstance(down_range, numbers.Real) or \
            math.isnan(down_range) or down_range < 0:
        raise ValueError(f'vertical_events: down_range = {down_range!r} is not a range (m)')
    near_surface = depth <= cfg.near_surface_depth
    at_desired_depth = abs(depth - cfg.desired_depth) <= cfg.depth_tolerance
    near_bottom = (not near_surface) and down_range <= cfg.near_bottom_range
    return (int(near_surface), int(at_desired_depth), int(near_bottom))


def vertical_situation(near_surface, at_desired_depth, near_bottom):
    """Where the fish is in the vertical plane, from its events, built like Table 6.1.

    ::

        sit. | near_surface | at_desired_depth | near_bottom | meaning
        -----+--------------+------------------+-------------+---------------------------
          0  |      0       |        0         |      0      | mid-water, off the depth
          1  |      0       |        1         |      0      | mid-water, at the depth
          2  |      1       |        0         |     (0)     | near the surface, off it
          3  |      1       |        1         |     (0)     | near the surface, at it
          4  |     (0)      |        0         |      1      | near the bottom, off it
          5  |     (0)      |        1         |      1      | near the bottom, at it

    i.e. 2 * zone + at_desired_depth with zone 0 mid-water, 1 near the
    surface, 2 near the bottom. near_surface = 1 and near_bottom = 1
    exclude each other (a fish cannot be near both in a tank deeper than
    the fish), so 8 combinations give 6 situations; that one raises
    ``ValueError``. At the desired depth near the surface or the bottom is
    possible when the desired depth itself is shallow or deep, which is
    exactly what a depth-control action should learn to move away from.
    Off the depth in mid-water does not say which way; the previous
    vertical action, which the vertical MDP's state adds
    (:func:`aifi_cognitive.mdp.vertical_state`), does.
    """
    ns = _event_bit('near_surface', near_surface)
    ad = _event_bit('at_desired_depth', at_desired_depth)
    nb = _event_bit('near_bottom', near_bottom)
    if ns and nb:
        raise ValueError(
            f'impossible events (near_surface={ns}, at_desired_depth={ad}, near_bottom={nb}): '
            'the fish cannot be near the surface and near the bottom at once')
    zone = 1 if ns else 2 if nb else 0
    return 2 * zone + ad
