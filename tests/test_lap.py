"""Figure 6.7: one lap of the tank with a learned table (aifi lap)."""

import csv
import json

import pytest

from aifi_learning.cli import main as aifi
from aifi_learning.experiments.scoring.lap import run_lap


def test_an_in_process_lap_finds_the_wall_and_goes_round_counter_clockwise():
    result = run_lap(duration=80.0)
    assert result.states[0][1] == 0                  # starts in open water
    assert result.wall_found_s is not None and result.wall_found_s < 20.0
    assert result.lap_s is not None and result.lap_s < 80.0
    assert result.closest_obstacle_m > 0.0           # never touched the post
    assert result.rms_position < 0.3


def test_lap_command_writes_figure_6_7_with_a_point_every_3_s(tmp_path, capsys):
    assert aifi(['lap', '--duration', '30', '--out', str(tmp_path)]) == 0
    assert 'in-process' in capsys.readouterr().out
    assert (tmp_path / 'figure_6_7_lap.png').read_bytes()[:4] == b'\x89PNG'
    with open(tmp_path / 'figure_6_7_lap.csv') as handle:
        times = [float(r['t']) for r in csv.DictReader(handle)]
    assert times[0] == 0.0 and len(times) == 10
    assert all(b - a == pytest.approx(3.0, abs=0.05) for a, b in zip(times, times[1:]))
    summary = json.loads((tmp_path / 'lap.json').read_text())
    assert summary['via'] == 'in-process' and 'lap_s' in summary


def test_lap_command_refuses_a_corrupt_table_by_name(tmp_path, capsys):
    table = tmp_path / 'table.json'
    table.write_text('{"format": "aifi-q-table", "version": 1, "q": [[0, ')
    assert aifi(['lap', '--q-table', str(table), '--out', str(tmp_path / 'out')]) == 2
    assert 'table.json' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()
    assert table.read_text().endswith('[[0, ')


def test_the_in_process_lap_starts_where_it_is_told():
    """``start`` is (x, y, yaw, depth): the fish's first camera sample is there."""
    import math
    lap = run_lap(start=(0.8, 0.6, 0.3, 0.4), duration=2.0)
    first = lap.track[0]
    assert (first.x, first.y) == pytest.approx((0.8, 0.6), abs=0.02)
    assert first.yaw == pytest.approx(0.3, abs=0.05)
    assert first.depth == pytest.approx(0.4, abs=0.02)
    assert math.hypot(first.x - 1.0, first.y - 1.0) > 0.3          # not the old (1.0, 1.0)


def test_a_lap_past_a_box_is_scored_by_the_closest_approach_to_its_surface(tmp_path):
    """A block jutting out of a wall: the lap is scored (it ended in an AttributeError on a
    box), and the closest approach is to the nearest of every obstacle's surface."""
    tank_file = tmp_path / 'block.yaml'
    tank_file.write_text('tank: {length: 3.0, width: 2.0, depth: 1.0}\n'
                         'static_obstacles:\n'
                         '  - {shape: box, x: 1.5, y: 0.1, length: 0.3, width: 0.2}\n'
                         '  - {shape: circle, x: 2.5, y: 1.5, radius: 0.05}\n')
    lap = run_lap(tank_file=tank_file, start=(1.5, 1.0, 0.0, 0.5), duration=3.0)
    from aifi_sim.tank import load_tank
    shapes = load_tank(str(tank_file)).static_obstacles
    expected = min(shape.distance(o.x, o.y) for shape in shapes for o in lap.track)
    assert lap.closest_obstacle_m == pytest.approx(expected)
    assert 0.0 < lap.closest_obstacle_m < 1.0


@pytest.mark.ros
def test_the_lap_through_the_graph_is_the_in_process_lap(ros_domain_id):
    """Started as a border trip is (paused, reset, the first decision at t = 0) and with
    times compared at the clock's resolution, the node graph swims the in-process lap:
    the same states at every decision, the same camera track, the same bumps."""
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    in_process = run_lap(duration=45.0)
    graph = run_lap(duration=45.0, graph_lap=lap_via_ros, domain_id=ros_domain_id)
    assert (graph.via, in_process.via) == ('ros', 'in-process')
    assert graph.states == in_process.states
    assert len(graph.track) == len(in_process.track) > 1000
    assert max(max(abs(a.x - b.x), abs(a.y - b.y), abs(a.yaw - b.yaw))
               for a, b in zip(graph.track, in_process.track)) < 1e-9
    assert graph.bump_kinds == in_process.bump_kinds
    assert {s for _, s in graph.states} >= {0, 3}    # it left open water and found the wall


@pytest.mark.ros
@pytest.mark.parametrize('tank, start, duration', [
    ('small', (0.7, 0.42, -2.6, 0.5), 25.0), ('posts', (2.8, 0.875, 0.6, 0.5), 22.0)])
def test_the_lap_through_the_graph_says_what_the_fish_was_doing_at_each_bump(
        ros_domain_id, tank, start, duration):
    """The bump context (what had the tail at each bump episode, and for an obstacle when
    the fish had first seen it) is read off what the graph publishes
    (``ground_truth/bumps``, ``behaviour/decision``), timed from the trip's start: the same
    as the in-process lap's, bump for bump. The draw in the small tank bumps under two
    different phases; the one past the posts strikes a post it had seen."""
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    from aifi_sim.tank import MATRIX_DIR
    lap = dict(tank_file=str(MATRIX_DIR / f'{tank}.yaml'), start=start, duration=duration,
               seed=1)
    in_process = run_lap(**lap)
    graph = run_lap(**lap, graph_lap=lap_via_ros, domain_id=ros_domain_id)
    assert graph.bump_kinds == in_process.bump_kinds
    if tank == 'posts':
        assert any(c.get('seen_s') for c in in_process.bump_context)
    else:
        assert len({c['phase'] for c in in_process.bump_context}) >= 2
    assert graph.bump_context == in_process.bump_context


@pytest.mark.ros
def test_a_laps_sensor_settings_reach_the_simulator_on_both_paths(ros_domain_id):
    """``sensors`` (``aifi evaluate --sensor``) changes the simulated IRs in-process and
    through the graph alike: a wider front cone changes the lap the same way on both."""
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    wide = {'ir_field_of_view': 0.9}
    default = run_lap(duration=30.0)
    in_process = run_lap(duration=30.0, sensors=wide)
    graph = run_lap(duration=30.0, sensors=wide, graph_lap=lap_via_ros, domain_id=ros_domain_id)
    assert max(abs(a.x - b.x) + abs(a.y - b.y)
               for a, b in zip(default.track, in_process.track)) > 0.01
    assert graph.states == in_process.states
    assert max(max(abs(a.x - b.x), abs(a.y - b.y))
               for a, b in zip(graph.track, in_process.track)) < 1e-9


@pytest.mark.ros
def test_a_laps_behaviour_settings_reach_the_behaviour_layer_on_both_paths(ros_domain_id):
    """``behaviour`` (``aifi evaluate --behaviour``) sets behaviour_node's parameters
    in-process and through the graph alike: with the compass 0.3 rad off, the bearing the
    walls teach (``follow_wall.bearing_window``) changes the lap the same way on both."""
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    biased = {'compass_bias': 0.3}
    taught = {'follow_wall.bearing_window': 10.0}
    default = run_lap(duration=30.0, sensors=biased)
    in_process = run_lap(duration=30.0, sensors=biased, behaviour=taught)
    graph = run_lap(duration=30.0, sensors=biased, behaviour=taught, graph_lap=lap_via_ros,
                    domain_id=ros_domain_id)
    assert max(abs(a.x - b.x) + abs(a.y - b.y)
               for a, b in zip(default.track, in_process.track)) > 0.01
    assert graph.states == in_process.states
    assert max(max(abs(a.x - b.x), abs(a.y - b.y))
               for a, b in zip(graph.track, in_process.track)) < 1e-9


def test_a_lap_refuses_a_behaviour_setting_naming_it():
    for bad, named in (({'follow_wall.bearing_window': -1.0}, 'bearing_window'),
                       ({'follow_wall.nope': 1.0}, 'nope'), ({'gain': 1.0}, 'gain'),
                       ({'keep_level.desired_depth': 0.4}, 'desired_depth')):
        with pytest.raises(ValueError, match=named):
            run_lap(duration=1.0, behaviour=bad)


def test_a_lap_refuses_a_sensor_setting_out_of_range_naming_it():
    for bad in ({'ir_field_of_view': 3.0}, {'ir_field_of_view': float('nan')}, {'no_such': 1}):
        with pytest.raises((ValueError, TypeError), match='ir_field_of_view|no_such'):
            run_lap(duration=1.0, sensors=bad)


def test_a_lap_without_a_graph_runner_refuses_a_recording_and_a_flag(tmp_path):
    """In-process (no ``graph_lap``) there is no graph to record; a ``True`` in place of a
    runner is refused by its name before anything runs."""
    with pytest.raises(ValueError, match='record= needs a graph_lap runner'):
        run_lap(duration=1.0, record=tmp_path / 'bag')
    with pytest.raises(TypeError, match='graph_lap = True'):
        run_lap(duration=1.0, graph_lap=True)
    assert not (tmp_path / 'bag').exists()


LEARNED_TURN = {'sharp_turn.bend_duration': 1.2, 'sharp_turn.return_duration': 0.3}


def _spied_laps_and_a_learned_turn(tmp_path, monkeypatch):
    """(the swim parameters of every lap the commands swim from now on, a learned sharp
    turn, a main job summary.json that has it)."""
    from aifi_learning.experiments.scoring import lap as lap_module
    swum = []

    def spy(*args, **kwargs):
        swum.append(kwargs.get('swim_parameters'))
        return run_lap(*args, **kwargs)
    monkeypatch.setattr(lap_module, 'run_lap', spy)
    summary = tmp_path / 'summary.json'
    summary.write_text(json.dumps({'stages': {'sharp_turn': {'learned': LEARNED_TURN}}}))
    return swum, dict(LEARNED_TURN), summary


def test_lap_seeds_counts_the_laps_that_bump_seed_by_seed(tmp_path, capsys, monkeypatch):
    """``aifi lap-seeds``: the lap of ``aifi lap`` once per seed, with a main job's learned
    sharp turn; each run is the lap ``run_lap`` swims for that seed, and the count is theirs."""
    swum, turn, summary = _spied_laps_and_a_learned_turn(tmp_path, monkeypatch)
    out = tmp_path / 'out'
    assert aifi(['lap-seeds', '--swim-from', str(summary), '--seeds', '3', '2',
                 '--duration', '25', '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / 'lap_seeds.json').read_text())
    assert f'{data["bumped"]} of 2 laps bump' in printed
    assert [r['seed'] for r in data['runs']] == [3, 4]
    assert data['swim_parameters'] == turn and data['total'] == 2
    # the shipped table and tank by their place in the repository, not this machine's path
    assert data['q_table'] == 'aifi_cognitive/aifi_cognitive/data/border_q_table.json'
    assert data['tank'] == 'aifi_sim/aifi_sim/tanks/border_obstacle.yaml'
    assert data['bumped'] == sum(1 for r in data['runs'] if r['bumps'] > 0)
    for r in data['runs']:
        alone = run_lap(duration=25.0, seed=r['seed'], swim_parameters=turn)
        assert (r['bumps'], r['lap_s'], r['wall_found_s']) == \
            (alone.bumps, alone.lap_s, alone.wall_found_s)
    assert swum == [turn, turn]      # every lap swam the learned turn


def test_lap_swims_a_main_jobs_learned_sharp_turn(tmp_path, monkeypatch):
    """``aifi lap --swim-from``: the lap with the summary's learned sharp turn, as
    ``aifi lap-seeds`` swims it."""
    swum, turn, summary = _spied_laps_and_a_learned_turn(tmp_path, monkeypatch)
    assert aifi(['lap', '--swim-from', str(summary), '--duration', '5',
                 '--out', str(tmp_path / 'out')]) == 0
    assert swum == [turn]
    assert aifi(['lap', '--duration', '5', '--out', str(tmp_path / 'plain')]) == 0
    assert swum[1] == {}             # without it, the default sharp turn


@pytest.mark.ros
def test_a_summarys_whole_numbers_start_swim_pattern_node(tmp_path, ros_context):
    """A hand-edited summary may give a learned parameter as ``1``: it is the number 1.0
    to every path. A ROS parameter is typed, and swim_pattern_node's are doubles, so the
    integer itself would keep the node of ``--via-ros`` from starting."""
    from rclpy.parameter import Parameter

    from aifi_learning.experiments.scoring.lap import learned_turn
    from aifi_msgs_py.ros.params import ParameterValueError
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    summary = tmp_path / 'summary.json'
    summary.write_text(json.dumps({'stages': {'sharp_turn': {'learned': {
        'sharp_turn.bend_1': 1, 'sharp_turn.return_duration': 0.3}}}}))
    turn = learned_turn(summary)
    assert turn == {'sharp_turn.bend_1': 1.0, 'sharp_turn.return_duration': 0.3}
    assert all(type(v) is float for v in turn.values())
    node = SwimPatternNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in turn.items()])
    try:
        assert node.get_parameter('sharp_turn.bend_1').value == 1.0
    finally:
        node.destroy_node()
    with pytest.raises(ParameterValueError, match='write 1.0, not 1'):
        SwimPatternNode(context=ros_context,
                        parameter_overrides=[Parameter('sharp_turn.bend_1', value=1)])


@pytest.mark.parametrize('command', [['lap'], ['lap-seeds'], ['demo'], ['evaluate']])
@pytest.mark.parametrize('duration', ['0', '-5', 'nan', 'inf', 'long'])
def test_a_commands_duration_must_be_a_finite_number_of_seconds(tmp_path, capsys, command,
                                                                duration):
    """Refused by the command line, naming ``--duration``, before anything runs (``aifi
    evaluate --fish 2 --duration inf`` ran a school for ever). ``aifi launch``, whose default
    is to run until Ctrl-C, checks its own (test_launcher.py)."""
    with pytest.raises(SystemExit) as exit_:
        aifi(command + ['--duration', duration, '--out', str(tmp_path / 'out')])
    assert exit_.value.code == 2
    assert 'argument --duration' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('command', [['lap-seeds', '--seeds', '0', '1'], ['lap']])
@pytest.mark.parametrize('content, message', [
    ('{"stages": {}}', 'not a main job summary'),
    ('{"stages": {"sharp_turn": {"learned": {"sharp_turn.nope": 1.0}}}}', 'sharp_turn.nope'),
    ('{"stages": {"sharp_turn": {"learned": {"sharp_turn.bend_1": NaN}}}}', 'numbers'),
    ('{"stages": ', 'not a main job summary'),
])
def test_lap_commands_refuse_a_summary_without_a_learned_turn_naming_it(tmp_path, capsys,
                                                                        command, content, message):
    summary = tmp_path / 'summary.json'
    summary.write_text(content)
    assert aifi(command + ['--swim-from', str(summary), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert 'summary.json' in err and message in err
    assert not (tmp_path / 'out').exists()
