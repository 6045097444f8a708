"""sim_node through ROS: topics, lockstep determinism, commands, parameters, reset.

Every test runs its graph in-process in its own context (rclpy's own test
style) on the session's ROS domain.
"""

import dataclasses
import math

import pytest
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParametersAtomically
from sensor_msgs.msg import BatteryState, FluidPressure, Imu, JointState, Range
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from aifi_learning.launch.composed_graph import ComposedGraph
from rostest_utils import double_parameter, string_parameter
from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_sim.sim_node import SimNode
from aifi_sim.tail_beat_node import TailBeatNode

pytestmark = pytest.mark.ros

SENSOR_TYPES = {
    topics.IR_FRONT: Range, topics.IR_LEFT: Range, topics.IR_RIGHT: Range, topics.IR_DOWN: Range,
    topics.IMU: Imu, topics.PRESSURE: FluidPressure, topics.JOINT_STATES: JointState,
    topics.BATTERY: BatteryState, topics.GROUND_TRUTH_ODOM: Odometry, topics.MARKERS: MarkerArray,
}


@pytest.fixture
def graph(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as g:
        yield g


def swim_graph(graph, parameters=None, beat=None):
    params = {'lockstep': True, 'start_poses': [0.5, 1.0, 0.0, 0.5], 'seed': 7}
    params.update(parameters or {})
    sim = graph.add(SimNode, namespace='aifi', parameters=params)
    graph.add(TailBeatNode, namespace='aifi', sim_time=True, parameters=beat or {})
    return sim


def odom_trace(graph, seconds):
    probe = graph.node('odom_probe')
    trace = []
    probe.create_subscription(
        Odometry, '/aifi/' + topics.GROUND_TRUTH_ODOM,
        lambda m: trace.append((convert.time_to_stamp(m.header.stamp), m.pose.pose.position.x,
                                m.pose.pose.position.y, m.pose.pose.orientation.z)),
        ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
    graph.spin_until_sim_time(seconds)
    return trace


def test_every_sensor_topic_is_published_at_its_rate_with_the_right_type(graph):
    swim_graph(graph)
    probe = graph.node('probe')
    received = {topic: [] for topic in SENSOR_TYPES}
    for topic, msg_type in SENSOR_TYPES.items():
        probe.create_subscription(msg_type, '/aifi/' + topic, received[topic].append,
                                  ros_qos.for_topic(topic))
    graph.spin_until_sim_time(2.0)
    counts = {topic: len(msgs) for topic, msgs in received.items()}
    # Two simulated seconds at the default rates (IR 20 Hz, IMU/joints 50, pressure 10,
    # battery 1, camera 25), allowing for the first tick before the probe matched.
    expected = {topics.IR_FRONT: 40, topics.IMU: 100, topics.JOINT_STATES: 100,
                topics.PRESSURE: 20, topics.BATTERY: 2, topics.GROUND_TRUTH_ODOM: 50}
    for topic, n in expected.items():
        assert n - 2 <= counts[topic] <= n + 1, (topic, counts)
    assert counts[topics.MARKERS] >= 5
    markers = received[topics.MARKERS][-1].markers
    assert {m.ns for m in markers} == {'tank', 'fish', 'desired_path'}
    path = next(m for m in markers if m.ns == 'desired_path')
    xs, ys = [p.x for p in path.points], [p.y for p in path.points]
    # the dashed line of Figure 6.5: the 3 x 2 m border inset by the evaluation's offset
    from aifi_learning.experiments.scoring.evaluation import desired_path_offset
    inset = desired_path_offset()
    assert min(xs) == pytest.approx(inset) and max(xs) == pytest.approx(3.0 - inset)
    assert min(ys) == pytest.approx(inset) and max(ys) == pytest.approx(2.0 - inset)
    assert len(path.points) % 2 == 0 and len(path.points) > 20   # dashes, not one outline
    fish = [m for m in markers if m.ns == 'fish']
    assert len(fish) == 4 and all(m.header.frame_id == 'tank' for m in markers)
    odom = received[topics.GROUND_TRUTH_ODOM][-1].pose.pose.position
    assert abs(fish[0].pose.position.x - odom.x) < 0.1  # the head marker is where the fish is
    assert received[topics.IR_FRONT][-1].radiation_type == Range.INFRARED
    assert list(received[topics.JOINT_STATES][-1].name) == list(topics.TAIL_JOINT_NAMES)
    assert received[topics.GROUND_TRUTH_ODOM][-1].header.frame_id == 'tank'
    assert received[topics.GROUND_TRUTH_ODOM][-1].pose.pose.position.x > 0.5  # it swims


def test_two_lockstep_runs_with_the_same_seed_give_identical_odometry(ros_domain_id):
    traces = []
    for _ in range(2):
        with ComposedGraph(domain_id=ros_domain_id) as graph:
            swim_graph(graph, beat={'bias': 0.1})
            traces.append(odom_trace(graph, 4.0))
    assert len(traces[0]) >= 95
    n = min(len(traces[0]), len(traces[1]))
    assert traces[0][:n] == traces[1][:n]
    assert traces[0][-1][1] > traces[0][0][1]


def test_lockstep_waits_for_the_controller(graph):
    sim = graph.add(SimNode, namespace='aifi', parameters={'lockstep': True,
                                                           'lockstep_timeout': 3600.0})
    pub_node = graph.node('slow_controller')
    pub = pub_node.create_publisher(Float64MultiArray, '/aifi/' + topics.TAIL_COMMANDS,
                                    ros_qos.for_topic(topics.TAIL_COMMANDS))
    graph.spin_until(lambda: sim.sim.tick > 0, 5.0)  # tick 0 needs no answer
    start = sim.sim.tick
    graph.spin_until(lambda: False, 0.3)
    assert sim.sim.tick == start  # no answer, no time
    for i in range(5):
        pub.publish(convert.tail_command_to_msg([0.0, 0.0, 0.0]))
        assert graph.spin_until(lambda: sim.sim.tick == start + 4 * (i + 1), 5.0)


def test_lone_lockstep_sim_advances_on_its_timeout(graph):
    sim = graph.add(SimNode, namespace='aifi', parameters={'lockstep': True,
                                                           'lockstep_timeout': 0.02})
    assert graph.spin_until(lambda: sim.sim.time >= 0.1, 10.0)


def test_bad_commands_are_refused_or_clamped_and_never_corrupt_the_state(graph):
    sim = graph.add(SimNode, namespace='aifi', parameters={'real_time_factor': 20.0})
    node = graph.node('bad_commander')
    qos = ros_qos.for_topic(topics.TAIL_COMMANDS)
    tail = node.create_publisher(Float64MultiArray, '/aifi/' + topics.TAIL_COMMANDS, qos)
    pump = node.create_publisher(Float64, '/aifi/' + topics.BUOYANCY_COMMAND, qos)
    cog = node.create_publisher(Float64, '/aifi/' + topics.COG_COMMAND, qos)
    graph.spin_until(lambda: tail.get_subscription_count() > 0 and
                     pump.get_subscription_count() > 0, 5.0)
    tail.publish(convert.tail_command_to_msg([0.1, 0.2, 0.3]))
    fish = sim.sim.fish('aifi')
    assert graph.spin_until(lambda: fish.joint_targets == [0.1, 0.2, 0.3], 5.0)
    for bad in ([math.nan, 0.0, 0.0], [0.0, math.inf, 0.0], [0.1], [], [0.0] * 4):
        tail.publish(Float64MultiArray(data=bad))
    pump.publish(Float64(data=math.nan))
    cog.publish(Float64(data=-math.inf))
    graph.spin_until(lambda: False, 0.3)
    assert fish.joint_targets == [0.1, 0.2, 0.3]
    assert (fish.pump_command, fish.cog_command) == (0.0, 0.0)
    limit = sim.sim.fish_config.joint_limit
    tail.publish(convert.tail_command_to_msg([9.0, -9.0, 0.0]))
    pump.publish(Float64(data=5.0))
    assert graph.spin_until(lambda: fish.joint_targets == [limit, -limit, 0.0], 5.0)
    assert graph.spin_until(lambda: fish.pump_command == 1.0, 5.0)
    graph.spin_until(lambda: False, 0.3)
    truth = sim.sim.ground_truth('aifi')
    assert all(math.isfinite(v) for v in (truth.x, truth.y, truth.yaw, truth.depth))


def _set_atomically(graph, client_node, params):
    client = client_node.create_client(SetParametersAtomically,
                                       '/aifi/sim_node/set_parameters_atomically')
    assert client.wait_for_service(timeout_sec=5.0)
    request = SetParametersAtomically.Request(parameters=params)
    return graph.spin_future(client.call_async(request)).result


@pytest.mark.parametrize('bad', [
    [double_parameter('sensors.ir_noise', -1.0)],
    [double_parameter('sensors.ir_noise', math.nan)],
    [double_parameter('fish.joint_limit', math.inf)],
    [string_parameter('sensors.ir_noise', 'loud')],
    [string_parameter('tank_file', '/nonexistent/tank.yaml')],
    [double_parameter('real_time_factor', 0.0)],
    [double_parameter('control_rate', 10.0), double_parameter('sensors.ir_noise', 5.0)],  # atomic: neither
], ids=['negative', 'nan', 'inf', 'wrong-type', 'missing-tank', 'zero-rtf', 'atomic'])
def test_invalid_parameters_are_refused_with_a_reason_and_change_nothing(graph, bad):
    sim = graph.add(SimNode, namespace='aifi')
    before = {p.name: p.value for p in sim._parameters.values()}
    result = _set_atomically(graph, graph.node('param_client'), bad)
    assert not result.successful
    assert result.reason
    assert {p.name: p.value for p in sim._parameters.values()} == before
    assert graph.spin_until(lambda: sim.sim.time > 0.05, 5.0)  # still running



def test_a_start_yaw_outside_plus_minus_pi_is_refused_by_name(graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    def poses(values):
        return Parameter(name='start_poses', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=values))
    sim = graph.add(SimNode, namespace='aifi')
    before = list(sim.get_parameter('start_poses').value)
    client = graph.node('param_client')
    for yaw in (3.2, -4.0, 1e9):
        result = _set_atomically(graph, client, [poses([1.0, 1.0, yaw, 0.5])])
        assert not result.successful and 'yaw' in result.reason and 'fish 1' in result.reason
        assert list(sim.get_parameter('start_poses').value) == before
    assert _set_atomically(graph, client, [poses([1.0, 1.0, -math.pi, 0.5])]).successful

def test_reset_puts_the_fish_back_and_time_keeps_going(graph):
    sim = swim_graph(graph)
    graph.spin_until_sim_time(3.0)
    moved = sim.sim.ground_truth('aifi')
    assert moved.x > 0.6
    client_node = graph.node('reset_client')
    client = client_node.create_client(Trigger, '/aifi/' + topics.RESET_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    response = graph.spin_future(client.call_async(Trigger.Request()))
    assert response.success, response.message
    after = sim.sim.ground_truth('aifi')
    # (lockstep takes the answer-free tick 0 at once, so allow one tick of motion)
    assert after.x == pytest.approx(0.5, abs=0.01) and after.y == pytest.approx(1.0, abs=0.01)
    assert after.stamp >= 3.0
    graph.spin_until_sim_time(after.stamp + 1.0)  # the graph carries on after a reset


def test_physical_parameters_take_effect_at_the_next_reset(graph, tmp_path):
    tank = tmp_path / 'long.yaml'
    tank.write_text('tank: {length: 5.0, width: 2.0, depth: 1.0}\n')
    sim = graph.add(SimNode, namespace='aifi', parameters={'real_time_factor': 20.0})
    node = graph.node('client')
    assert _set_atomically(graph, node, [string_parameter('tank_file', str(tank))]).successful
    assert sim.sim.tank.length == 3.0
    client = node.create_client(Trigger, '/aifi/' + topics.RESET_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    assert graph.spin_future(client.call_async(Trigger.Request())).success
    assert sim.sim.tank.length == 5.0


def test_two_fish_in_one_tank_each_under_its_namespace(graph):
    sim = graph.add(SimNode, parameters={
        'fish_namespaces': ['/aifi', '/bifi'], 'lockstep': True,
        'start_poses': [1.5, 1.0, 0.0, 0.5, 1.5, 1.0 + 0.12 + 0.15, 0.0, 0.5]})
    graph.add(TailBeatNode, namespace='aifi', sim_time=True)
    graph.add(TailBeatNode, namespace='bifi', sim_time=True, parameters={'frequency': 1.0})
    probe = graph.node('probe')
    odoms = {'aifi': [], 'bifi': []}
    left = []
    for name in odoms:
        probe.create_subscription(Odometry, f'/{name}/{topics.GROUND_TRUTH_ODOM}',
                                  odoms[name].append, ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
    probe.create_subscription(Range, '/aifi/' + topics.IR_LEFT, left.append,
                              ros_qos.for_topic(topics.IR_LEFT))
    graph.spin_until_sim_time(0.5)
    assert odoms['aifi'] and odoms['bifi']
    assert {o.child_frame_id for o in odoms['aifi']} == {'aifi/base_link'}
    assert {o.child_frame_id for o in odoms['bifi']} == {'bifi/base_link'}
    assert left[-1].range < 0.25  # aifi's left IR sees the other fish
    assert sim.sim.entry('aifi').fish.joint_targets != sim.sim.entry('bifi').fish.joint_targets


def test_a_camera_reader_matched_late_is_sent_the_frames_it_missed(graph):
    # A recorder or an evaluation probe in another process may be matched by the writer
    # only after simulated time has started (discovery on a loaded machine); the camera's
    # history is kept for it (TRANSIENT_LOCAL), so it loses no frame.
    sim = graph.add(SimNode, namespace='aifi', parameters={'lockstep': True,
                                                           'lockstep_timeout': 0.02})
    assert graph.spin_until(lambda: sim.sim.time >= 1.0, 20.0)
    probe = graph.node('late_probe')
    stamps = []
    probe.create_subscription(
        Odometry, '/aifi/' + topics.GROUND_TRUTH_ODOM,
        lambda m: stamps.append(convert.time_to_stamp(m.header.stamp)),
        ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
    assert graph.spin_until(lambda: len([s for s in stamps if s <= 1.0]) >= 24, 10.0), stamps[:5]
    assert min(stamps) <= 0.05   # from the first frame on


def test_every_bump_is_published_where_and_when_it_happened_also_to_a_late_reader(graph):
    """``ground_truth/bumps``: a marker a bump, numbered from 0, saying which part struck
    what, when, and where it touched (the contact point, so at the wall's face for a wall):
    the simulator's bump record one for one. A reader that joins after the bumps is sent
    them all (the topic keeps them)."""
    # facing the west wall, the nose 0.21 m from it, swimming: it strikes within a second
    sim = swim_graph(graph, {'start_poses': [0.35, 1.0, math.pi, 0.5]})
    probe = graph.node('bump_probe')
    heard = []
    qos = ros_qos.for_topic(topics.GROUND_TRUTH_BUMPS)
    probe.create_subscription(Marker, '/aifi/' + topics.GROUND_TRUTH_BUMPS, heard.append, qos)
    graph.spin_until_sim_time(4.0)
    record = sim.sim.bump_record('aifi')
    assert record and any(struck == 'wall' for _, _, struck in record)
    assert graph.spin_until(lambda: len(heard) == len(record), 10.0), (len(heard), len(record))
    bumps = [convert.bump_from_marker(m) for m in heard]
    assert [m.id for m in heard] == list(range(len(record)))
    assert [(round(b.stamp, 6), b.part, b.struck) for b in bumps] == \
        [(round(t, 6), part, struck) for t, part, struck in record]
    assert all(b.x < 0.35 and abs(b.y - 1.0) < 0.2 and b.depth > 0 for b in bumps)
    # whole: where it touched, at what depth, what (a wall: no name, nothing seen)
    assert [dataclasses.replace(b, stamp=round(b.stamp, 6)) for b in bumps] == \
        [dataclasses.replace(b, stamp=round(b.stamp, 6)) for b in sim.sim.bump_log('aifi')]
    # the west wall's face is x = 0; the head's centre at a bump is 0.14 m off it
    assert all(abs(b.x) < 0.02 for b, (*_, struck) in zip(bumps, record) if struck == 'wall')
    late = []
    graph.node('late_bump_probe').create_subscription(
        Marker, '/aifi/' + topics.GROUND_TRUTH_BUMPS, late.append, qos)
    assert graph.spin_until(lambda: len(late) >= len(record), 10.0), (len(late), len(record))
    assert [m.id for m in late[:len(record)]] == list(range(len(record)))
