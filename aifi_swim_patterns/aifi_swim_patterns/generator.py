"""The swim-pattern generator: pattern commands in, joint/pump/CoG targets out.

Two channels run side by side:

* the **tail** channel runs one of cruise_straight, cruise_turn_left/right,
  cruise_veer_left/right, sharp_turn_left/right or stop;
* the **vertical** channel holds one of ascent, descent or level (pump and
  CoG set-points, :mod:`aifi_swim_patterns.depth`).

so that keep_level can descend while follow_wall steers. Rules:

* A command for the running continuous pattern changes nothing (its wave
  keeps its phase). A change between the cruise patterns (straight, turns,
  veers) keeps the running wave too and moves its joint offset toward the
  new pattern's gradually: restarting the wave, or swinging the bent tail
  across at the servos' speed, would flick the tail, and with the reactive
  hydrodynamics a flick is a thrust stroke (a follow-wall run that switched
  its turns that way swam at twice the cruise speed and yawed +-25 deg).
  Into and out of a tight cruise turn (an offset beyond the veers') it
  moves at ``turn_offset_rate``: the tail swinging out toward the turn
  meets the water broadside, which brakes the fish and starts the yaw, and
  coming out of it promptly ends the turn where it was asked to end
  (straightening slowly, the fish turned on another 25 deg). Within the
  veers' range it moves at the slower ``offset_rate``: each swing of the
  tail is a small stroke, and follow-wall's veers at 1 rad/s swam the fish
  at 0.32-0.40 m/s, at 0.5 rad/s at 0.28, the cruise's own speed. Any
  other tail pattern starts at once, except that a
  sharp turn, once started, runs its bend and return stroke to the end: a
  tail command received meanwhile is kept (the latest one) and starts when
  the stroke is over, cutting short the glide that otherwise follows it.
* When a sharp turn ends the generator reports it once (``done``) and goes
  on with the queued command, else with the continuous pattern that ran
  before the turn, else stop.
* ascent/descent/level set the vertical channel; ascent and descent come
  "with the cruise wave" (chapter 6.1), so if the tail is stopped they also
  start cruise_straight.
* Parameters (:meth:`set_params`) never change a running sharp turn: they
  take effect at the next pattern start, and for a running continuous wave
  at its next beat boundary (where the new wave starts at the same phase, so
  the tail does not jump).
* Every joint target moves at most ``servo_rate_limit * dt`` per update, so
  no pattern change asks the servos for a jump they cannot make.
* Time differences (since the pattern start, since the last update) are
  rounded to the nanosecond, the resolution of ``/clock``: ``(t0 + 0.6) - t0``
  is not exactly 0.6 in floating point, and a phase boundary on a tick would
  otherwise fall on one side or the other depending on the absolute time the
  run started at. So a run gives the same targets whenever it starts.
"""

import dataclasses
import math
from typing import Optional, Tuple

from aifi_msgs_py.enums import SwimPattern
from aifi_msgs_py.sim_time import at_clock_resolution
from aifi_swim_patterns import cruise, depth, params as swim_params, sharp_turn

_TURN_SIDE = {SwimPattern.CRUISE_TURN_LEFT: -1, SwimPattern.CRUISE_STRAIGHT: 0,
              SwimPattern.CRUISE_TURN_RIGHT: +1, SwimPattern.CRUISE_VEER_LEFT: -1,
              SwimPattern.CRUISE_VEER_RIGHT: +1}
_VEER = (SwimPattern.CRUISE_VEER_LEFT, SwimPattern.CRUISE_VEER_RIGHT)
_TIGHT = (SwimPattern.CRUISE_TURN_LEFT, SwimPattern.CRUISE_TURN_RIGHT)
_SHARP_SIDE = {SwimPattern.SHARP_TURN_LEFT: -1, SwimPattern.SHARP_TURN_RIGHT: +1}


def _since(start, now):
    """``now - start`` (s), rounded to the nanosecond (see the module docstring)."""
    return at_clock_resolution(now - start)


def default_params():
    """Every parameter group at its default: {'cruise': CruiseParams(), ...}."""
    return {group: cls() for group, cls in swim_params.PARAMETER_GROUPS.items()}


@dataclasses.dataclass(frozen=True)
class SwimOutput:
    joints: Tuple[float, float, float]
    pump: float
    cog: float
    tail_pattern: SwimPattern
    vertical_pattern: SwimPattern
    done: Optional[SwimPattern] = None  # the finite pattern that ended at this update

    @property
    def active(self):
        """What ``swim_pattern/active`` says: ``tail`` or ``tail+vertical``."""
        if self.vertical_pattern is SwimPattern.LEVEL:
            return self.tail_pattern.value
        return f'{self.tail_pattern.value}+{self.vertical_pattern.value}'


class SwimPatternGenerator:
    """See the module docstring. ``update(now)`` once per control tick.

    ``control_period`` is the tick the first update assumes has passed (later
    ones measure it), so that a generator created just before a command
    moves the joints on its first tick, as a long-running one does.
    """

    def __init__(self, params=None, control_period=0.02):
        self._params = dict(params or default_params())
        self._pending = None
        self.tail = SwimPattern.STOP
        self.vertical = SwimPattern.LEVEL
        self._tail_params = self._params
        self._start = 0.0
        self._ramp = True
        self._beat = 0
        self._queued = None
        self._resume = SwimPattern.STOP
        self._joints = [0.0, 0.0, 0.0]
        self._last_time = None
        self._control_period = control_period
        self._offset = 0.0  # the cruise wave's joint offset now (rad)

    @property
    def params(self):
        """The parameters new patterns will use (pending ones included)."""
        return self._pending or self._params

    def set_params(self, params):
        """New parameter groups (a dict like :func:`default_params`); see the module docstring."""
        merged = dict(self.params)
        merged.update(params)
        self._pending = merged

    def command(self, name, now):
        """Take a pattern command; ``ValueError`` (naming it) for an unknown name."""
        pattern = SwimPattern.parse(name)
        if pattern.is_vertical:
            self.vertical = pattern
            if pattern is not SwimPattern.LEVEL and self.tail is SwimPattern.STOP:
                self._start_tail(SwimPattern.CRUISE_STRAIGHT, now)
            return
        if self.tail.is_finite:
            if pattern is not self.tail:
                self._queued = pattern
            return
        if pattern is self.tail:
            return
        if pattern in _TURN_SIDE and self.tail in _TURN_SIDE:
            self.tail = pattern
            return
        self._start_tail(pattern, now)

    def _start_tail(self, pattern, now):
        if self._pending is not None:
            self._params, self._pending = self._pending, None
        if pattern.is_finite and not self.tail.is_finite:
            self._resume = self.tail
        self.tail = pattern
        self._tail_params = self._params
        self._start = now
        self._ramp = True
        self._beat = 0

    def update(self, now):
        """Targets at simulated time ``now`` (s); call once per control tick."""
        dt = self._control_period if self._last_time is None else \
            max(0.0, _since(self._last_time, now))
        self._last_time = now
        done = None
        p = self._tail_params
        t = _since(self._start, now)
        if self.tail.is_finite:
            settle = p['generator'].turn_settle_time
            moving = sharp_turn.sharp_turn_duration(p['sharp_turn'], 0.0)
            # Done after the glide; or as soon as the stroke is over if another
            # tail command is waiting (the glide is for reading the payoff, and a
            # fish that must turn again should not coast into the wall meanwhile).
            if t >= moving + settle or (self._queued is not None and t >= moving):
                done = self.tail
                following = self._queued or self._resume
                self._queued = None
                self.tail = SwimPattern.STOP  # so that _start_tail does not take it as resumable
                self._start_tail(following, now)
                p, t = self._tail_params, 0.0
        elif self.tail is not SwimPattern.STOP:
            frequency = p['cruise'].frequency
            beat = math.floor(t * frequency)
            if self._pending is not None and beat > self._beat:
                # Past a beat boundary: restart the wave on the new parameters from
                # that boundary (phase 2 pi n = 0, so the tail does not jump), unramped.
                self._start += beat / frequency
                self._params, self._pending = self._pending, None
                self._tail_params = p = self._params
                self._ramp = False
                t = _since(self._start, now)
                beat = math.floor(t * p['cruise'].frequency)
            self._beat = beat
        self._move_offset(p, dt)
        wanted = self._tail_targets(p, t)
        limit = p['generator'].servo_rate_limit * dt
        self._joints = [prev + max(-limit, min(limit, want - prev))
                        for prev, want in zip(self._joints, wanted)]
        pump, cog = depth.depth_setpoints(self.vertical.value, self._params['depth'])
        return SwimOutput(joints=tuple(self._joints), pump=pump, cog=cog,
                          tail_pattern=self.tail, vertical_pattern=self.vertical, done=done)

    def _move_offset(self, p, dt):
        """Move the cruise offset toward the running cruise pattern's (0 for any other)."""
        target = 0.0
        if self.tail in _TURN_SIDE:
            target = cruise.turn_offset(_TURN_SIDE[self.tail], p['cruise_turn'],
                                        veer=self.tail in _VEER)
        generator = p['generator']
        tight = self.tail in _TIGHT or abs(self._offset) > p['cruise_turn'].veer_offset
        step = (generator.turn_offset_rate if tight else generator.offset_rate) * dt
        self._offset += max(-step, min(step, target - self._offset))

    def _tail_targets(self, p, t):
        if self.tail is SwimPattern.STOP:
            return (0.0, 0.0, 0.0)
        if self.tail.is_finite:
            return sharp_turn.sharp_turn_angles(t, p['sharp_turn'], _SHARP_SIDE[self.tail])
        return cruise.cruise_angles(t, p['cruise'], ramp=self._ramp, offset=self._offset)
