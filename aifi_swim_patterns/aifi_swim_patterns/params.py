"""The kinematic parameters of every swim pattern, with their scopes.

Each dataclass field is a :func:`aifi_msgs_py.settings.setting`: default,
range and description. The ranges are the chapter's prior knowledge that
"limits the learning trace in a narrow feasible parameter space" (section
6.3): joint angles within the servos' mechanical stop (+-60 deg, kept a
little inside), tail-beat frequencies a fish and these servos can do,
durations a servo can follow. ``swim_pattern_node`` declares one ROS
parameter per field (``cruise.frequency``, ``sharp_turn.bend_1``, ...) and
the policy-gradient learner takes its bounds from the same metadata.

The shipped hand-tuned values (the chapter's "manual tuning") are in
``config/swim_patterns.yaml``; the defaults here are the same numbers.
"""

import dataclasses

from aifi_msgs_py.settings import setting

JOINT_LIMIT = 1.0  # rad; the servos' stop is 60 deg = 1.047 rad


@dataclasses.dataclass(frozen=True)
class CruiseParams:
    """The travelling body wave y(x, t) = (c1 x + c2 x^2) sin(k x - 2 pi f t)."""

    frequency: float = setting(0.8, 0.3, 3.0, 'tail-beat frequency f (Hz)')
    c1: float = setting(0.149, 0.0, 1.0, 'linear amplitude coefficient c1 of the body wave (m/m)')
    c2: float = setting(0.946, 0.0, 6.0, 'quadratic amplitude coefficient c2 of the body wave (1/m)')
    wave_number: float = setting(8.0, 0.0, 30.0, 'body wave number k (rad/m)')


@dataclasses.dataclass(frozen=True)
class TurnParams:
    """cruise_turn_left/right: the cruise wave plus a joint offset toward the turn."""

    offset: float = setting(0.6, 0.0, 0.8, 'offset added to every joint, toward the turn (rad)')
    veer_offset: float = setting(
        0.2, 0.0, 0.8, 'offset of cruise_veer_left/right: a wide turn, tail near the centre line')


@dataclasses.dataclass(frozen=True)
class SharpTurnParams:
    """The C-shaped sharp turn: bend, return stroke, then glide (eight parameters).

    Angles are toward the turn's side (the node mirrors them for a right
    turn); a negative return angle overshoots straight to the other side.
    """

    bend_1: float = setting(0.5, 0.0, JOINT_LIMIT, 'joint 1 angle of the C bend (rad)')
    bend_2: float = setting(0.8, 0.0, JOINT_LIMIT, 'joint 2 angle of the C bend (rad)')
    bend_3: float = setting(1.0, 0.0, JOINT_LIMIT, 'joint 3 angle of the C bend (rad)')
    return_1: float = setting(-0.3, -JOINT_LIMIT, JOINT_LIMIT, 'joint 1 angle of the return stroke (rad)')
    return_2: float = setting(-0.3, -JOINT_LIMIT, JOINT_LIMIT, 'joint 2 angle of the return stroke (rad)')
    return_3: float = setting(-0.3, -JOINT_LIMIT, JOINT_LIMIT, 'joint 3 angle of the return stroke (rad)')
    bend_duration: float = setting(0.5, 0.05, 1.5, 'time the bend is held (s)')
    return_duration: float = setting(0.3, 0.05, 1.5, 'time the return stroke is held (s)')

    @property
    def bend(self):
        return (self.bend_1, self.bend_2, self.bend_3)

    @property
    def return_stroke(self):
        return (self.return_1, self.return_2, self.return_3)


@dataclasses.dataclass(frozen=True)
class DepthParams:
    """ascent/descent: pump and centre-of-gravity set-points (fractions of full travel)."""

    pump: float = setting(0.3, 0.0, 1.0, 'pump set-point magnitude (0..1 of full)')
    cog: float = setting(0.1, 0.0, 1.0, 'centre-of-gravity set-point magnitude (0..1 of travel)')


@dataclasses.dataclass(frozen=True)
class GeneratorParams:
    """Limits and timing of the generator itself (not learned)."""

    servo_rate_limit: float = setting(
        8.0, 0.5, 30.0, 'largest joint-target change per second (rad/s): smooth transitions')
    turn_settle_time: float = setting(
        1.0, 0.0, 5.0, 'glide after a sharp turn before it reports done (s)')
    turn_offset_rate: float = setting(
        1.0, 0.05, 30.0, 'how fast the joint offset moves into and out of a tight cruise turn '
        '(rad/s): the tail swung out brakes the fish and starts the yaw; straightened promptly, '
        'the turn ends where it was asked to; a much quicker swing is a tail flick, a thrust '
        'stroke (docs/physics.md)')
    offset_rate: float = setting(
        0.5, 0.05, 30.0, 'how fast the joint offset moves within the veers\' range (rad/s): each '
        'swing of the tail is a small stroke that speeds the fish up')


# Parameter prefix -> dataclass: the one table the node and the learner read.
PARAMETER_GROUPS = {
    'cruise': CruiseParams,
    'cruise_turn': TurnParams,
    'sharp_turn': SharpTurnParams,
    'depth': DepthParams,
    'generator': GeneratorParams,
}


@dataclasses.dataclass(frozen=True)
class SwimNodeParams:
    """swim_pattern_node's own setting (its tick)."""

    control_rate: float = setting(
        50.0, 5.0, 500.0, 'joint-target rate on simulated time (Hz); the lockstep tick',
        read_only=True)


# What swim_pattern_node declares: its own control_rate and every group above.
NODE_GROUPS = {'': SwimNodeParams, **PARAMETER_GROUPS}
