"""The swim-pattern core: kinematics, generator rules, payoffs, shipped tuning (no ROS)."""

import dataclasses
import math

import pytest

from aifi_msgs_py.enums import SwimPattern
from aifi_msgs_py.settings import ranged_fields
from aifi_swim_patterns import cruise, payoff, sharp_turn
from aifi_swim_patterns.generator import SwimPatternGenerator, default_params
from aifi_swim_patterns.params import PARAMETER_GROUPS, CruiseParams, SharpTurnParams
from aifi_swim_patterns.swim_pattern_node import hand_tuned_parameters

DT = 0.02


def run(generator, seconds, start=0.0):
    outputs, t = [], start
    for _ in range(int(round(seconds / DT))):
        outputs.append(generator.update(t))
        t += DT
    return outputs, t


def test_the_shipped_yaml_is_the_defaults_and_inside_the_ranges():
    tuned = hand_tuned_parameters()
    expected = {}
    for group, cls in PARAMETER_GROUPS.items():
        for name, default, (lo, hi), _ in ranged_fields(cls):
            expected[f'{group}.{name}'] = default
            assert lo <= default <= hi
    assert tuned == expected


def _phase(samples, ts, frequency):
    """Phase (rad) of the fundamental of ``samples``, as in A sin(omega t + phase)."""
    w = 2 * math.pi * frequency
    return math.atan2(sum(a * math.cos(w * t) for a, t in zip(samples, ts)),
                      sum(a * math.sin(w * t) for a, t in zip(samples, ts)))


def test_body_wave_travels_from_head_to_tail():
    p = CruiseParams()
    ts = [1.0 + i * 0.005 for i in range(int(2 / p.frequency / 0.005))]  # two whole beats
    joints = [[cruise.body_wave_angles(t, p)[j] for t in ts] for j in range(3)]
    phases = [_phase(j, ts, p.frequency) for j in joints]
    lags = [math.remainder(a - b, 2 * math.pi) for a, b in zip(phases, phases[1:])]
    assert all(0.1 < lag < math.pi for lag in lags), lags  # each joint lags the one before
    # The amplitude grows toward the tail and stays inside the servo stop.
    amp = [max(abs(v) for v in j) for j in joints]
    assert amp[0] < amp[2] < 1.0


def test_a_turn_offset_biases_every_joint_toward_the_turn():
    p, turn = CruiseParams(), default_params()['cruise_turn']
    for t in (0.7, 1.3):
        straight = cruise.cruise_angles(t, p)
        right = cruise.cruise_angles(t, p, +1, turn)
        left = cruise.cruise_angles(t, p, -1, turn)
        assert right == pytest.approx([a + turn.offset for a in straight])
        assert left == pytest.approx([a - turn.offset for a in straight])


def test_sharp_turn_phases_and_mirror():
    p = SharpTurnParams()
    assert sharp_turn.sharp_turn_angles(0.1, p, -1) == [-a for a in p.bend]
    assert sharp_turn.sharp_turn_angles(p.bend_duration + 0.01, p, +1) == list(p.return_stroke)
    assert sharp_turn.sharp_turn_angles(p.bend_duration + p.return_duration, p, +1) == [0, 0, 0]
    assert sharp_turn.sharp_turn_duration(p, 1.0) == pytest.approx(
        p.bend_duration + p.return_duration + 1.0)


def test_generator_limits_every_joint_step_to_the_servo_rate():
    gen = SwimPatternGenerator()
    limit = default_params()['generator'].servo_rate_limit * DT
    gen.command('cruise_straight', 0.0)
    outputs, t = run(gen, 2.0)
    gen.command('sharp_turn_right', t)
    more, t = run(gen, 3.0, t)
    gen.command('stop', t)
    rest, t = run(gen, 1.0, t)
    sequence = [o.joints for o in outputs + more + rest]
    steps = [max(abs(b - a) for a, b in zip(x, y)) for x, y in zip(sequence, sequence[1:])]
    assert max(steps) <= limit + 1e-12
    assert max(steps) == pytest.approx(limit)  # the sharp turn does use the full rate
    assert rest[-1].joints == (0.0, 0.0, 0.0)


def test_sharp_turn_runs_to_its_end_reports_done_once_and_resumes():
    gen = SwimPatternGenerator()
    p = default_params()
    duration = sharp_turn.sharp_turn_duration(p['sharp_turn'], p['generator'].turn_settle_time)
    gen.command('cruise_straight', 0.0)
    run(gen, 1.0)
    gen.command('sharp_turn_left', 1.0)
    gen.command('cruise_turn_right', 1.2)   # queued: the stroke is never cut short ...
    outputs, _ = run(gen, duration + 0.5, start=1.0)
    dones = [(i, o.done) for i, o in enumerate(outputs) if o.done is not None]
    assert [d for _, d in dones] == [SwimPattern.SHARP_TURN_LEFT]
    i = dones[0][0]
    stroke = p['sharp_turn'].bend_duration + p['sharp_turn'].return_duration
    assert i * DT == pytest.approx(stroke, abs=DT)  # ... but the glide after it is
    assert all(o.tail_pattern is SwimPattern.SHARP_TURN_LEFT for o in outputs[:i])
    assert outputs[i].tail_pattern is SwimPattern.CRUISE_TURN_RIGHT
    # Without a queued command it goes back to what ran before the turn.
    gen = SwimPatternGenerator()
    gen.command('cruise_straight', 0.0)
    gen.command('sharp_turn_right', 0.0)
    outputs, _ = run(gen, duration + 0.1)
    assert outputs[-1].tail_pattern is SwimPattern.CRUISE_STRAIGHT


def test_unknown_patterns_are_refused_and_change_nothing():
    gen = SwimPatternGenerator()
    gen.command('cruise_straight', 0.0)
    with pytest.raises(ValueError, match='backflip'):
        gen.command('backflip', 0.1)
    assert gen.tail is SwimPattern.CRUISE_STRAIGHT


def test_vertical_channel_runs_beside_the_tail():
    gen = SwimPatternGenerator()
    gen.command('descent', 0.0)  # from stop, descent brings the cruise wave
    out = gen.update(0.0)
    assert out.tail_pattern is SwimPattern.CRUISE_STRAIGHT and out.pump > 0 and out.cog > 0
    gen.command('cruise_turn_left', 0.1)
    out = gen.update(0.1)
    assert out.tail_pattern is SwimPattern.CRUISE_TURN_LEFT and out.pump > 0
    assert out.active == 'cruise_turn_left+descent'
    gen.command('ascent', 0.2)
    assert gen.update(0.2).pump < 0
    gen.command('level', 0.3)
    out = gen.update(0.3)
    assert (out.pump, out.cog, out.active) == (0.0, 0.0, 'cruise_turn_left')


def test_new_parameters_wait_for_the_next_start_and_never_change_a_running_turn():
    gen = SwimPatternGenerator()
    gen.command('sharp_turn_left', 0.0)
    p = default_params()
    bigger = dataclasses.replace(p['sharp_turn'], bend_1=0.9, bend_2=0.9, bend_3=0.9)
    run(gen, 0.2)
    gen.set_params({'sharp_turn': bigger})
    outputs, t = run(gen, 0.3, start=0.2)
    assert outputs[-1].joints == pytest.approx([-a for a in p['sharp_turn'].bend])
    duration = sharp_turn.sharp_turn_duration(p['sharp_turn'], p['generator'].turn_settle_time)
    run(gen, duration, start=t)
    gen.command('sharp_turn_left', 10.0)
    outputs, _ = run(gen, 0.4, start=10.0)
    assert outputs[-1].joints == pytest.approx([-0.9, -0.9, -0.9])


def test_a_running_wave_takes_new_parameters_at_a_beat_boundary_without_a_jump():
    gen = SwimPatternGenerator()
    gen.command('cruise_straight', 0.0)
    run(gen, 2.1)
    faster = dataclasses.replace(default_params()['cruise'], frequency=2.0)
    gen.set_params({'cruise': faster})
    outputs, _ = run(gen, 1.0, start=2.1)
    limit = default_params()['generator'].servo_rate_limit * DT
    steps = [max(abs(b - a) for a, b in zip(x.joints, y.joints))
             for x, y in zip(outputs, outputs[1:])]
    assert max(steps) <= limit + 1e-12
    assert gen._tail_params['cruise'].frequency == 2.0


def test_payoffs():
    assert payoff.turning_angle([0.0, -0.5, -1.0], side=+1) == pytest.approx(math.degrees(1.0))
    assert payoff.turning_angle([0.0, 0.5], side=-1) == pytest.approx(math.degrees(0.5))
    assert payoff.track_speed([(0.0, 0.0, 0.0), (1.0, 0.3, 0.4), (2.0, 0.6, 0.8)]) == 0.5
    assert payoff.servo_power([(1.0, 1.0, 1.0)], [8.0]) == 24.0
    assert payoff.efficiency(0.5, 0.0) == 0.0


# Found by `aifi explore-sharp-turn` (1500 samples, seed 0): the best setting.
ROOMY_SHARP_TURN = SharpTurnParams(bend_1=0.88, bend_2=0.99, bend_3=0.35, return_1=0.9,
                                   return_2=0.02, return_3=0.93, bend_duration=1.49,
                                   return_duration=1.23)


@pytest.mark.parametrize('pattern', ['sharp_turn_left', 'sharp_turn_right'])
def test_the_ranges_leave_the_learning_somewhere_to_go(pattern):
    from aifi_learning.harness.swim_trials import run_pattern_trial
    from aifi_msgs_py.settings import validate
    validate(ROOMY_SHARP_TURN)  # inside every declared range
    default = run_pattern_trial(pattern, seed=1).turn_deg
    roomy = run_pattern_trial(pattern, dict(default_params(), sharp_turn=ROOMY_SHARP_TURN),
                              seed=1).turn_deg
    assert 40.0 <= default <= 70.0
    assert roomy >= 1.8 * default, (default, roomy)


def test_the_offset_moves_quickly_into_and_out_of_a_tight_turn_and_slowly_within_the_veers():
    """A change between cruise patterns keeps the wave and moves the joint offset: at
    turn_offset_rate beyond the veers' offset (a tight turn comes and goes promptly), at
    offset_rate within it (each swing of the tail is a stroke that speeds the fish up)."""
    p = default_params()
    gen, veer = p['generator'], p['cruise_turn'].veer_offset
    straight, moving = SwimPatternGenerator(p), SwimPatternGenerator(p)
    for g in (straight, moving):
        g.command('cruise_straight', 0.0)
    dt, offsets = 0.02, []
    for i in range(1, 400):
        t = i * dt
        if i == 100:
            moving.command('cruise_turn_left', t)
        if i == 200:
            moving.command('cruise_veer_right', t)
        offsets.append(moving.update(t).joints[0] - straight.update(t).joints[0])
    steps = [b - a for a, b in zip(offsets, offsets[1:])]
    # Into the turn: the whole offset at turn_offset_rate.
    assert min(steps[99:130]) == pytest.approx(-gen.turn_offset_rate * dt, rel=1e-6)
    assert offsets[198] == pytest.approx(-p['cruise_turn'].offset)
    # Out of it: fast while beyond the veers' offset, then at offset_rate to the veer right.
    fast = [s for o, s in zip(offsets[199:], steps[199:]) if o < -veer - 1e-9]
    slow = [s for o, s in zip(offsets[199:], steps[199:]) if -veer + 1e-9 < o < veer - 1e-9]
    assert fast and all(s == pytest.approx(gen.turn_offset_rate * dt, rel=1e-6) for s in fast)
    assert slow and all(s == pytest.approx(gen.offset_rate * dt, rel=1e-6) for s in slow)
    assert offsets[-1] == pytest.approx(veer)
