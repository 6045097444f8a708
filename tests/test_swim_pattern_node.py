"""swim_pattern_node through the ROS graph (issue 3): sim_node + swim_pattern_node
in one executor, simulated time, lockstep, fixed seed."""

import math

import pytest
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically

from aifi_learning.launch.composed_graph import ComposedGraph
from rostest_utils import double_parameter, string_parameter
from aifi_msgs_py.angles import heading_change
from aifi_sim.world import FishSetup
from aifi_swim_patterns import payoff
from aifi_swim_patterns.params import PARAMETER_GROUPS
from aifi_msgs_py.settings import ranged_fields
from swim_graph import SwimGraph

pytestmark = pytest.mark.ros
BL = 0.5


@pytest.fixture
def graph(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as g:
        yield g


def test_cruise_straight_swims_forward(graph):
    fish = SwimGraph(graph, start=(0.4, 1.0, 0.0, 0.5))
    fish.command('cruise_straight')
    fish.run_for(12.0)
    cruise = fish.odometry[len(fish.odometry) // 2:]
    speed = payoff.track_speed([(o.stamp, o.x, o.y) for o in cruise]) / BL
    assert 0.3 <= speed <= 1.0, speed
    assert fish.odometry[-1].x - fish.odometry[0].x > 1.0
    assert abs(math.degrees(heading_change([o.yaw for o in fish.odometry]))) < 15
    assert fish.active[-1] == 'cruise_straight'


@pytest.mark.parametrize('pattern, sign', [('cruise_turn_left', +1), ('cruise_turn_right', -1)])
def test_cruise_turns_turn_steadily_their_way(graph, pattern, sign):
    fish = SwimGraph(graph, start=(1.5, 1.0 - 0.7 * sign, 0.0, 0.5))
    fish.command(pattern)
    fish.run_for(14.0)
    steady = fish.odometry[len(fish.odometry) // 4:]
    per_second = [math.degrees(heading_change([o.yaw for o in steady[i:i + 25]]))
                  for i in range(0, len(steady) - 25, 25)]
    assert all(sign * turn > 3.0 for turn in per_second), per_second  # left: yaw grows
    assert fish.sim.sim.bumps('aifi') == 0


def _sharp_turn_through_ros(graph, pattern, seed=3):
    fish = SwimGraph(graph, seed=seed)
    fish.run_for(0.1)
    fish.yaws.clear()
    fish.command(pattern)
    assert graph.spin_until(lambda: fish.done, 60.0), 'no swim_pattern/done'
    side = -1.0 if pattern.endswith('left') else 1.0
    return fish, payoff.turning_angle(fish.yaws, side)


def _sharp_turn_in_process(pattern, seed=3, rest=0.1):
    """The core path on the graph's schedule: ``rest`` s at rest, the command at that time,
    and its first targets one control tick later, computed for the tick they reach the
    simulator. In lockstep swim_pattern_node answers the sensors of the tick the command
    arrived in with targets for the next tick, which sim_node applies then: the pattern's
    durations run from the command's arrival, so its first tick passes before its first
    targets act (the bend acts one tick, 0.02 s, shorter than its bend_duration)."""
    from aifi_sim.world import Simulator
    from aifi_swim_patterns.generator import SwimPatternGenerator, default_params
    sim = Simulator(fish=[FishSetup(x=1.5, y=1.0, depth=0.5)], seed=seed)
    generator, yaws = SwimPatternGenerator(default_params()), []
    while sim.time < rest - 1e-9:
        sim.set_tail_targets('aifi', generator.update(sim.time).joints)
        sim.step(4)
        sim.drain('aifi')
    generator.command(pattern, sim.time)
    sim.step(4)                      # the tick the command arrived in: the old targets act
    yaws += [r.yaw for kind, r in sim.drain('aifi') if kind == 'imu']
    while True:
        out = generator.update(sim.time)
        sim.set_tail_targets('aifi', out.joints)
        if out.done is not None:
            break
        sim.step(4)
        yaws += [r.yaw for kind, r in sim.drain('aifi') if kind == 'imu']
    return payoff.turning_angle(yaws, -1.0 if pattern.endswith('left') else 1.0)


@pytest.mark.parametrize('pattern', ['sharp_turn_left', 'sharp_turn_right'])
def test_sharp_turns_turn_their_way_by_the_default_angle_and_report_done(graph, pattern):
    fish, angle = _sharp_turn_through_ros(graph, pattern)
    assert fish.done == [pattern]
    # Positive: turned toward its own side; the default tuning turns 40-70 deg.
    assert 40.0 <= angle <= 70.0, angle
    # The in-process core path gives the same angle within compass noise, on the same
    # schedule (_sharp_turn_in_process: the first targets a tick after the command). The
    # angle depends on just when the turn starts (the noise stream the run has reached) and
    # on that tick: the bend ends at about 280 deg/s, so a bend one tick shorter turns about
    # 6 deg less (applied at once, in-process, seeds 1-4: 44-49 deg; a tick later: 36-42,
    # through ROS 40-42.5). So the core path runs from t = 0, after 0.1 s and after 0.12 s at
    # rest, and the ROS angle must be within 4 deg of one of them.
    core = [_sharp_turn_in_process(pattern, rest=rest) for rest in (0.0, 0.1, 0.12)]
    assert min(abs(angle - c) for c in core) < 4.0, (angle, core)
    graph.spin_until(lambda: False, 0.2)
    assert fish.active[-1] == 'stop'  # back to what ran before the turn


@pytest.mark.parametrize('pattern, sign', [('ascent', -1), ('descent', +1)])
def test_ascent_rises_and_descent_sinks(graph, pattern, sign):
    fish = SwimGraph(graph, start=(0.4, 1.0, 0.0, 0.5))
    fish.command(pattern)
    fish.run_for(8.0)
    change = fish.odometry[-1].depth - fish.odometry[0].depth
    assert sign * change >= 0.1, change
    assert fish.active[-1] == f'cruise_straight+{pattern}'


def test_stop_lets_the_fish_coast_to_rest(graph, tmp_path):
    # The reactive model's glide is nearly frictionless and its drag quadratic, so the fish
    # coasts long and far: from 0.26 m/s it was at 0.07 m/s after 18 s, 1.8 m on (glide C_D,
    # docs/physics.md); v = v0 / (1 + k v0 t) with k about 0.6 /m. From the 0.19 m/s it has
    # after 6 s of cruise it falls to a tenth in about 80 s and 4.5 m (in the 3 m default tank
    # it met the end wall after 20 s and was bouncing back at 0.12 m/s). So: a long tank, and
    # 120 s to come to rest.
    tank_file = tmp_path / 'long.yaml'
    tank_file.write_text('tank: {length: 8.0, width: 2.0, depth: 1.0}\n')
    fish = SwimGraph(graph, start=(0.4, 1.0, 0.0, 0.5),
                     sim_parameters={'tank_file': str(tank_file)})
    fish.command('cruise_straight')
    fish.run_for(6.0)
    cruising = fish.odometry[-1].speed
    fish.command('stop')
    fish.run_for(120.0)
    assert cruising > 0.1
    assert fish.sim.sim.bumps('aifi') == 0
    assert fish.odometry[-1].speed < 0.1 * cruising
    assert fish.sim.sim.fish('aifi').joint_targets == [0.0, 0.0, 0.0]


def test_unknown_pattern_is_refused_and_the_fish_keeps_its_pattern(graph):
    fish = SwimGraph(graph)
    fish.command('cruise_straight')
    fish.run_for(0.5)
    fish.command('moonwalk')
    fish.run_for(1.5)
    assert fish.swim.generator.tail.value == 'cruise_straight'
    assert fish.active[-1] == 'cruise_straight'


def _all_parameters():
    return [(f'{group}.{name}', lo, hi) for group, cls in PARAMETER_GROUPS.items()
            for name, _, (lo, hi), _ in ranged_fields(cls)]


def test_every_parameter_refuses_bad_values_through_the_parameter_services(graph):
    fish = SwimGraph(graph)
    client_node = graph.node('param_client')
    base = '/aifi/swim_pattern_node/'
    set_one = client_node.create_client(SetParameters, base + 'set_parameters')
    set_all = client_node.create_client(SetParametersAtomically,
                                        base + 'set_parameters_atomically')
    get = client_node.create_client(GetParameters, base + 'get_parameters')
    for client in (set_one, set_all, get):
        assert client.wait_for_service(timeout_sec=5.0)
    names = [n for n, _, _ in _all_parameters()] + ['control_rate']
    before = graph.spin_future(get.call_async(GetParameters.Request(names=names))).values
    fish.command('cruise_straight')
    for name, lo, hi in _all_parameters() + [('control_rate', 5.0, 500.0)]:
        bad_values = [double_parameter(name, hi + 1.0), double_parameter(name, lo - 1.0),
                      double_parameter(name, math.nan), double_parameter(name, math.inf),
                      double_parameter(name, -math.inf), string_parameter(name, 'fast')]
        results = graph.spin_future(set_one.call_async(
            SetParameters.Request(parameters=bad_values))).results
        assert [r.successful for r in results] == [False] * len(bad_values), (name, results)
        assert all(r.reason for r in results)
        # Atomically with a valid value: nothing at all is set.
        mixed = [double_parameter(name, (lo + hi) / 2), double_parameter(name, math.nan)]
        assert not graph.spin_future(set_all.call_async(
            SetParametersAtomically.Request(parameters=mixed))).result.successful
    after = graph.spin_future(get.call_async(GetParameters.Request(names=names))).values
    assert [v.double_value for v in after] == [v.double_value for v in before]
    fish.run_for(0.5)  # still running and answering every tick
    assert fish.swim.generator.tail.value == 'cruise_straight'


def test_a_valid_parameter_takes_effect_from_the_next_pattern_start(graph):
    fish = SwimGraph(graph)
    node = graph.node('param_client')
    client = node.create_client(SetParametersAtomically,
                                '/aifi/swim_pattern_node/set_parameters_atomically')
    assert client.wait_for_service(timeout_sec=5.0)
    fish.command('sharp_turn_left')
    fish.run_for(0.2)
    request = SetParametersAtomically.Request(parameters=[
        double_parameter('sharp_turn.bend_1', 0.9), double_parameter('sharp_turn.bend_3', 0.2)])
    assert graph.spin_future(client.call_async(request)).result.successful
    fish.run_for(0.2)
    running = fish.sim.sim.fish('aifi').joint_targets
    assert running[0] == pytest.approx(-0.5) and running[2] == pytest.approx(-1.0)
    assert graph.spin_until(lambda: fish.done, 30.0)
    fish.command('sharp_turn_left')
    fish.run_for(0.4)
    assert fish.sim.sim.fish('aifi').joint_targets[0] == pytest.approx(-0.9)
