"""The learning objectives of the swim-pattern layer (issue 5, build item 2): the payoffs
from known samples, Algorithm 6.1 on the cruise in-process, checkpoints that know their
objective, and the command lines refusing an unknown one."""

import math

import pytest

from aifi_learning.experiments.training.swim_objectives import OBJECTIVES, get_objective
from aifi_learning.harness.swim_trials import RunSamples


def _samples(t0=5.0):
    """One cruise run as the objectives time it (``settle`` then ``window`` s): 0.1 m/s while
    it settles, then 0.3 m/s; the servos draw 2 A each while it settles and 0.5, 0.4,
    0.3 A after; the battery reads 9.0 V while it settles, 7.0 V after."""
    cruise = OBJECTIVES['cruise_speed']
    settle, duration = cruise.settle, cruise.duration
    track, currents, voltages = [], [], []
    x = 1.0
    for i in range(round(duration * 25) + 1):          # the camera at 25 Hz
        t = t0 + i * 0.04
        if i:
            x += 0.04 * (0.1 if t <= t0 + settle + 1e-9 else 0.3)
        track.append((t, x, 2.0))
    for i in range(round(duration * 50) + 1):          # the servo current sensors at 50 Hz
        t = t0 + i * 0.02
        currents.append((t, (2.0, 2.0, 2.0) if t < t0 + settle - 1e-9 else (0.5, 0.4, 0.3)))
    for i in range(round(duration) + 1):               # the battery at 1 Hz
        voltages.append((t0 + i, 9.0 if i < settle else 7.0))
    return RunSamples(t0=t0, track=track, currents=currents, voltages=voltages)


def test_the_cruise_speed_is_the_steady_speed_from_the_camera_track():
    speed = OBJECTIVES['cruise_speed'].payoff(_samples())
    assert speed == pytest.approx(0.3, rel=1e-9)    # the settling 0.1 m/s is not counted


def test_the_efficiency_is_that_speed_per_watt_of_servo_power():
    # 7.0 V x (0.5 + 0.4 + 0.3) A = 8.4 W over the window
    assert OBJECTIVES['efficiency'].payoff(_samples()) == pytest.approx(0.3 / 8.4, rel=1e-9)


def test_the_sharp_turn_payoff_is_the_final_turning_angle_from_the_compass():
    yaws = [0.01 * i for i in range(81)]          # counter-clockwise: a left turn of 0.8 rad
    assert OBJECTIVES['sharp_turn'].payoff(RunSamples(t0=0.0, yaws=yaws)) == \
        pytest.approx(math.degrees(0.8))


@pytest.mark.parametrize('scale, within', [(1.0, 0.005), (0.5, 0.03)])
def test_the_cruise_window_measures_the_steady_speed_even_of_a_slow_wave(scale, within):
    """The payoff's window (after ``settle``) against the speed 50-60 s from rest, for the
    hand-tuned wave and for it at half its amplitude (about half its speed, 0.14 m/s:
    the slowest a learning plausibly tries). The reactive model's fish takes metres to get
    up to speed, so the old 6-10 s window fell short of these by far more than the
    tolerance (87 % of the hand-tuned wave's on the rotating-frame physics)."""
    from aifi_learning.experiments.training.swim_objectives import LANE_START, _tank
    from aifi_learning.harness.swim_trials import run_pattern_trial
    from aifi_sim.world import FishSetup
    from aifi_swim_patterns import payoff
    objective = OBJECTIVES['cruise_speed']
    f, c1, c2, k = objective.theta0()
    x, y, yaw, depth = LANE_START
    lane = _tank(objective.tank_path())
    run = run_pattern_trial('cruise_straight', objective.swim_params([f, c1 * scale, c2 * scale, k]),
                            duration=60.0, max_duration=61.0, tank=lane,
                            start=FishSetup(x=x, y=y, yaw=yaw, depth=depth))

    def speed(begin, end):
        return payoff.track_speed([s for s in run.track
                                   if run.start + begin - 1e-4 <= s[0] <= run.start + end + 1e-4])
    steady = speed(50.0, 60.0)
    assert steady > 0.1 and run.track[-1][1] < lane.length - 1.0     # no wall met
    measured = objective.payoff(run.samples())        # the first 30 s of the same run
    assert measured == pytest.approx(speed(objective.settle, objective.duration), rel=1e-9)
    assert abs(measured / steady - 1) < within, (measured, steady)
    assert 1 - speed(6.0, 10.0) / steady > 2 * within   # the old window would not have held


def test_each_objective_learns_its_own_group_from_the_hand_tuned_values():
    turn, cruise = OBJECTIVES['sharp_turn'], OBJECTIVES['cruise_speed']
    assert len(turn.names) == 8 and turn.pattern == 'sharp_turn_left' and turn.duration is None
    assert cruise.parameter_names == ['cruise.frequency', 'cruise.c1', 'cruise.c2',
                                      'cruise.wave_number']
    assert cruise.theta0() == [0.8, 0.149, 0.946, 8.0]   # the hand-tuned cruise (params.py)
    assert cruise.bounds[0] == (0.3, 3.0) and cruise.pattern == 'cruise_straight'
    # 25 s to settle, 5 s measured (the reactive model's start-up; swim_objectives' docstring)
    assert OBJECTIVES['efficiency'].names == cruise.names and cruise.duration == 30.0
    assert OBJECTIVES['efficiency'].duration == cruise.duration
    with pytest.raises(ValueError, match="'bogus'"):
        get_objective('bogus')


def test_two_episodes_of_cruise_speed_learning_in_process_stay_inside_the_ranges(tmp_path):
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    objective = OBJECTIVES['cruise_speed']
    checkpoint = tmp_path / 'cruise.json'
    _, history, _ = learn_swim_pattern(episodes=2, trials=6, repeats=1, seed=2, workers=1,
                                       objective='cruise_speed', checkpoint=checkpoint,
                                       log=lambda *a: None)
    assert len(history.payoffs) == 2
    assert history.payoffs[0] == pytest.approx(objective.run_in_process(objective.theta0(), 0))
    assert all(0.1 < p < 0.7 for p in history.payoffs)     # m/s: the hand-tuned 0.28
    for theta in history.thetas:
        assert all(lo <= v <= hi for v, (lo, hi) in zip(theta, objective.bounds))
    # the checkpoint knows its objective: another one refuses it by name, and leaves it
    before = checkpoint.read_bytes()
    with pytest.raises(CheckpointError, match=r'cruise\.json is a cruise_speed learning, '
                                              r'not efficiency'):
        learn_swim_pattern(episodes=3, trials=6, repeats=1, seed=2, workers=1,
                           objective='efficiency', checkpoint=checkpoint, log=lambda *a: None)
    assert checkpoint.read_bytes() == before


@pytest.mark.parametrize('command', [
    ['aifi_learning.cli', 'learn-swim'],
    ['aifi_learning.ros_clients.policy_gradient_tuner']])
def test_the_command_lines_refuse_an_unknown_objective(command, capsys):
    import importlib
    main = importlib.import_module(command[0]).main
    with pytest.raises(SystemExit) as exit_:
        if len(command) > 1:
            main(command[1:] + ['--objective', 'fastest'])
        else:
            main(['policy_gradient_tuner', '--objective', 'fastest'])
    assert exit_.value.code == 2
    assert "'fastest'" in capsys.readouterr().err


def test_a_cruise_learnings_record_has_its_waves_strouhal_stride_and_amplitude(tmp_path):
    """The JSON of ``aifi learn-swim --objective efficiency``: the start and the learned
    wave as ``aifi physics`` measures them (St, stride, tail-tip amplitude), and the run's
    settle and window; from a start given as ``theta0``."""
    import json
    from aifi_learning.experiments.training.swim_learning import (learn_swim_pattern, wave_physics,
                                                                  write_swim_outputs)
    start = [1.5, 0.25, 1.6, 8.0]
    _, history, wall = learn_swim_pattern(episodes=1, trials=2, repeats=1, seed=0, workers=1,
                                          objective='efficiency', theta0=start,
                                          log=lambda *a: None)
    assert history.thetas[0] == start
    write_swim_outputs(tmp_path, 'efficiency', history, wall, 'in-process', 2, 1, seed=0)
    record = json.loads((tmp_path / 'efficiency_learning.json').read_text())
    assert (record['settle_s'], record['window_s']) == (25.0, 5.0)
    assert (record['trials'], record['repeats'], record['seed']) == (2, 1, 0)
    physics = record['physics']
    assert physics['published_strouhal'] == [0.2, 0.4]
    for which, theta in (('start', start), ('learned', history.thetas[-1])):
        measured = physics[which]
        assert measured['theta'] == dict(zip(OBJECTIVES['efficiency'].names, theta))
        expected = wave_physics(theta)
        for key in ('strouhal', 'stride', 'amplitude_l', 'speed'):
            assert measured[key] == pytest.approx(expected[key])
        assert measured['strouhal'] == pytest.approx(
            theta[0] * measured['amplitude'] / measured['speed'])
    # the old hand-tuned cruise: its tail tip swings wider than a fish's 0.2 L (0.27 L)
    assert physics['start']['amplitude_l'] > 0.25 and physics['start']['steady']
    sharp = learn_swim_pattern(episodes=1, trials=1, repeats=1, workers=1,
                               log=lambda *a: None)[1]
    write_swim_outputs(tmp_path, 'sharp_turn', sharp, 0.0, 'in-process', 1, 1)
    assert 'physics' not in json.loads((tmp_path / 'sharp_turn_learning.json').read_text())


def test_a_start_outside_the_ranges_is_refused_by_name(capsys):
    from aifi_learning.cli import main
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    with pytest.raises(ValueError, match=r'cruise\.c2 = 7 is outside its range \[0, 6\]'):
        learn_swim_pattern(episodes=1, objective='efficiency', theta0=[1.0, 0.1, 7.0, 8.0],
                           workers=1, log=lambda *a: None)
    with pytest.raises(ValueError, match='theta has 3 values'):
        learn_swim_pattern(episodes=1, objective='efficiency', theta0=[1.0, 0.1, 1.0],
                           workers=1, log=lambda *a: None)
    assert main(['learn-swim', '--objective', 'efficiency', '--theta0', '5', '0.1', '1', '8',
                 '--out', '']) == 2
    assert 'cruise.frequency = 5 is outside its range' in capsys.readouterr().err
