"""The simulated fish swims like a fish (issue 13's "Must show"), reactive model, fixed seeds.

In-process on the simulator core (no ROS), in open water, with the measures of
:mod:`aifi_learning.experiments.physics.physics_check` and
:mod:`aifi_learning.experiments.physics.physics_turn` (the ones ``aifi physics`` writes
docs/physics.md from). The published ranges are
:data:`aifi_learning.commands.physics.PUBLISHED`'s: Strouhal number 0.2-0.4 (Taylor, Nudds &
Thomas 2003; the issue allows up to 0.45), stride 0.5-0.9 L a beat, tail-tip amplitude about
one fifth of the length (Bainbridge 1958; the issue's 0.15-0.25 L). The whole module runs
in a few seconds: the simulator is far faster than real time.
"""

import pytest

from aifi_learning.commands.physics import PUBLISHED
from aifi_learning.experiments.physics import physics_check as pc
from aifi_learning.experiments.physics import physics_turn as pt
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.params import CruiseParams, SharpTurnParams

MODEL = 'reactive'
SEED = 1
# Steady: the mean speeds of the last two windows (2 s, whole beats) within 0.3 %. The
# hand-tuned cruise at 0.8 Hz takes about 25 s of simulated time to get there (20 s to 1 %).
PROTOCOL = pc.PhysicsProtocol(seed=SEED, steady_tolerance=0.003, max_time=60.0)
SWEEP_FREQUENCIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


def steady_swim(frequency, scale=1.0):
    """The hand-tuned cruise wave (c1, c2 times ``scale``) at ``frequency``, from rest in open
    water, to steady speed: a :class:`physics_check.SwimResult`."""
    result = pc.swim_steady(pc.make_simulator(MODEL, PROTOCOL), frequency, scale, PROTOCOL)
    assert result.hydrodynamics == MODEL
    assert result.steady, result        # reached within max_time
    return result


def test_the_hand_tuned_cruise_swims_at_a_fish_like_strouhal_number_stride_and_amplitude():
    cruise = CruiseParams()
    assert default_params()['cruise'] == cruise        # scale 1 is the hand-tuned wave itself
    r = steady_swim(cruise.frequency)
    assert r.row()['c1'] == pytest.approx(cruise.c1) and r.row()['c2'] == pytest.approx(cruise.c2)
    # measured (seed 1): A 0.163 L, U 0.55 BL/s (0.275 m/s), St 0.236, stride 0.69 L
    assert 0.15 <= r.amplitude_l <= 0.25, r.amplitude_l
    assert 0.2 <= r.strouhal <= 0.45, r.strouhal
    assert PUBLISHED['strouhal']['range'] == [0.2, 0.4]
    assert 0.5 <= r.stride <= 0.9, r.stride
    assert PUBLISHED['stride']['range'] == [0.5, 0.9]
    assert abs(r.heading_deg) < 5.0, r.heading_deg        # a straight wave swims straight
    assert r.stalled == 0.0 and r.tracking > 0.9          # the servos follow the wave


def test_speed_rises_monotonically_with_the_tail_beat_frequency():
    runs = [steady_swim(f) for f in SWEEP_FREQUENCIES]
    speeds = [r.speed / r.length for r in runs]
    # measured (BL/s): 0.34, 0.69, 1.05, 1.41, 1.77, 2.13
    assert all(b > a for a, b in zip(speeds, speeds[1:])), speeds
    # The same wave shape at every frequency: the tail tip's amplitude barely moves, so the
    # rise is the frequency's (measured 0.160-0.164 L).
    amplitudes = [r.amplitude_l for r in runs]
    assert max(amplitudes) < 1.1 * min(amplitudes), amplitudes
    # A wave six times faster swims more than four times faster (Bainbridge: about f).
    assert speeds[-1] > 4 * speeds[0], speeds


def test_the_glide_decays_with_the_drag_of_a_streamlined_body():
    """The tail commanded straight from steady swimming (1.5 Hz, tip amplitude 0.2 L, as
    ``aifi physics`` does): docs/physics.md gives the reactive model's glide C_D on the wetted
    area as 0.027, at Re about 3e5, beside coasting fish's 0.0075-0.024 (sailfish model,
    bluegill, zebrafish) and far above the laminar flat plate's 0.0025."""
    trace, summary, local = pc.glide(MODEL, PROTOCOL, PROTOCOL.initial_scale, out=lambda *a: None)
    # measured (seed 1): C_D 0.0266 at Re 2.7e5 (laminar plate 0.0025), from 0.60 m/s
    assert 0.02 <= summary['cd'] <= 0.035, summary
    assert summary['cd'] > 5 * summary['cd_laminar'], summary   # skin friction and form drag
    assert 2e5 <= summary['re'] <= 4e5, summary
    # The speed decays: steadily falling once the tail is straight, below a third by 10 s.
    every_half_second = [u for t, u in trace if t >= 0.5 - 1e-9][::25]
    assert all(b < a for a, b in zip(every_half_second, every_half_second[1:])), every_half_second
    assert trace[-1][1] < summary['steady_speed'] / 3, (trace[-1], summary['steady_speed'])
    assert summary['half_speed_time'] is not None
    # A drag quadratic in the speed: C_D holds along the glide (measured 0.0266-0.0275
    # between 0.5 and 3 s; the first point is the tail still straightening).
    drags = [cd for t, _, _, cd in local if 0.5 <= t <= 3.0]
    assert max(drags) < 1.15 * min(drags), drags


def test_the_default_sharp_turn_from_rest_turns_the_head_as_documented():
    """The hand-tuned sharp turn (``SharpTurnParams()``) from rest, as the learning harness
    runs it: docs/physics.md gives the reactive model's peak turning rate as 257 deg/s and
    its final turning angle as 54.7 deg (below fish fast-starts' 434-1023 deg/s, by 1.7)."""
    params = dict(default_params(), sharp_turn=SharpTurnParams())
    trace, done, bumps = pt.sharp_turn_trace(MODEL, PROTOCOL, params)
    assert done and bumps == 0
    side = 1.0 if PROTOCOL.turn_pattern == 'sharp_turn_left' else -1.0
    s = pt.turn_summary(trace, side, params['sharp_turn'].bend_duration)
    # measured (seed 1): final 54.7 deg (largest 66.8), peak 257 deg/s at 0.135 s
    assert 45.0 <= s['final_angle_deg'] <= 65.0, s
    assert 200.0 <= s['peak_rate_deg_s'] <= 320.0, s
    assert s['time_to_peak_s'] < params['sharp_turn'].bend_duration, s   # during the bend
