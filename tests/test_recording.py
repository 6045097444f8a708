"""Recording (issue 6, item 3): a real rosbag2 bag (MCAP storage) of the graph's topics.

Every bag is read back with rosbags' own ``Reader`` and type store, not with
the writer's code, and checked for its topics, types, message counts and
contents.
"""

import contextlib
import itertools
import math
import os
import signal
import subprocess
import sys

import pytest
import yaml
from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_learning.recording.bag_writer import (
    BAG_VERSION,
    INCOMPLETE_SUFFIX,
    BagWriter,
    RecordingError,
    read_bag_summary,
)
from aifi_learning.recording.recorder_node import QUEUE_DEPTH, BagRecorderNode
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rostest_utils import LineReader, ros_subprocess_env
from std_msgs.msg import String

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TICK = 0.02  # sim_node's control tick at its default 50 Hz


def read_back(path):
    """``({topic: msgtype}, {topic: [(log time s, message)]}, metadata dict)`` via rosbags."""
    messages = {}
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, stamp, data in reader.messages():
            messages.setdefault(connection.topic, []).append(
                (stamp * 1e-9, TYPESTORE.deserialize_cdr(data, connection.msgtype)))
    metadata = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return types, messages, metadata


def siblings(path):
    return sorted(p.name for p in path.parent.iterdir() if p.name.startswith(path.name))


# -- the writer alone (no ROS) ---------------------------------------------------------------

def test_bag_writer_writes_an_mcap_rosbag2_that_rosbags_reads_back(tmp_path):
    out = tmp_path / 'bag'
    string = TYPESTORE.types['std_msgs/msg/String']
    with BagWriter(out) as writer:
        assert writer.temp_path.parent.name.startswith('bag' + INCOMPLETE_SUFFIX)
        assert not out.exists()  # nothing under the requested name while writing
        for i in range(3):
            data = TYPESTORE.serialize_cdr(string(data=f'hello {i}'), 'std_msgs/msg/String')
            writer.write('/greeting', 'std_msgs/msg/String', data, (i + 1) * 10**9)
    assert writer.counts == {'/greeting': 3}
    assert siblings(out) == ['bag']  # the temporary directory is gone
    assert sorted(p.name for p in out.iterdir()) == ['bag.mcap', 'metadata.yaml']
    assert (out / 'bag.mcap').read_bytes()[:8] == b'\x89MCAP0\r\n'
    assert (out / 'bag.mcap').read_bytes()[-8:] == b'\x89MCAP0\r\n'
    types, messages, metadata = read_back(out)
    assert metadata['storage_identifier'] == 'mcap' and metadata['version'] == BAG_VERSION
    assert types == {'/greeting': 'std_msgs/msg/String'}
    assert [(t, m.data) for t, m in messages['/greeting']] == [
        (1.0, 'hello 0'), (2.0, 'hello 1'), (3.0, 'hello 2')]
    assert read_bag_summary(out) == {'/greeting': ('std_msgs/msg/String', 3)}


def test_bag_writer_refuses_bad_input_with_the_reason(tmp_path):
    with BagWriter(tmp_path / 'bag') as writer:
        with pytest.raises(RecordingError, match='my_pkg/msg/Thing'):
            writer.add_topic('/thing', 'my_pkg/msg/Thing')
        writer.add_topic('/x', 'std_msgs/msg/String')
        with pytest.raises(RecordingError, match='/x: recorded as std_msgs/msg/String'):
            writer.add_topic('/x', 'std_msgs/msg/Float64')
        with pytest.raises(RecordingError, match='stamp'):
            writer.write('/x', 'std_msgs/msg/String', b'\x00\x01\x00\x00', -1)
        with pytest.raises(RecordingError, match='bytes'):
            writer.write('/x', 'std_msgs/msg/String', 'text', 0)
    assert read_bag_summary(tmp_path / 'bag') == {'/x': ('std_msgs/msg/String', 0)}
    with pytest.raises(RecordingError, match='no bag path'):
        BagWriter('')


@pytest.mark.parametrize('kind', ['non-empty directory', 'file'])
def test_an_existing_output_is_refused_and_left_untouched(tmp_path, kind):
    out = tmp_path / 'users_bag'
    if kind == 'file':
        out.write_text('precious')
    else:
        out.mkdir()
        (out / 'metadata.yaml').write_text('precious')
    with pytest.raises(RecordingError, match=f"output '{out}' exists.*refusing to overwrite"):
        BagWriter(out)
    assert siblings(out) == ['users_bag']  # no temporary directory either
    assert (out if kind == 'file' else out / 'metadata.yaml').read_text() == 'precious'
    if kind != 'file':
        assert [p.name for p in out.iterdir()] == ['metadata.yaml']


def test_an_existing_empty_directory_is_taken(tmp_path):
    out = tmp_path / 'empty'
    out.mkdir()
    with BagWriter(out) as writer:
        writer.add_topic('/x', 'std_msgs/msg/String')
    assert (out / 'metadata.yaml').is_file() and siblings(out) == ['empty']


def test_a_discarded_bag_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), BagWriter(tmp_path / 'bag') as writer:
        writer.add_topic('/x', 'std_msgs/msg/String')
        raise RuntimeError('the run failed')
    assert list(tmp_path.iterdir()) == []


# -- the node in a composed graph -------------------------------------------------------------

# sim_node's default rates (aifi_sim.config.SensorConfig; markers: sim_node's marker_rate)
RATES = {'/aifi/imu': 50, '/aifi/joint_states': 50, '/aifi/ir/front': 20, '/aifi/ir/down': 20,
         '/aifi/pressure': 10, '/aifi/battery': 1, '/aifi/ground_truth/odom': 25,
         '/aifi/markers': 5, '/clock': 50, '/aifi/tail_controller/commands': 50}
TYPES = {'/aifi/imu': 'sensor_msgs/msg/Imu', '/clock': 'rosgraph_msgs/msg/Clock',
         '/aifi/ground_truth/odom': 'nav_msgs/msg/Odometry',
         '/aifi/markers': 'visualization_msgs/msg/MarkerArray',
         '/aifi/ground_truth/bumps': 'visualization_msgs/msg/Marker',   # (none: no bump)
         '/aifi/ir/front': 'sensor_msgs/msg/Range', '/aifi/ir/left': 'sensor_msgs/msg/Range',
         '/aifi/ir/right': 'sensor_msgs/msg/Range', '/aifi/ir/down': 'sensor_msgs/msg/Range',
         '/aifi/pressure': 'sensor_msgs/msg/FluidPressure',
         '/aifi/battery': 'sensor_msgs/msg/BatteryState',
         '/aifi/joint_states': 'sensor_msgs/msg/JointState',
         '/aifi/tail_controller/commands': 'std_msgs/msg/Float64MultiArray',
         '/rosout': 'rcl_interfaces/msg/Log',
         '/parameter_events': 'rcl_interfaces/msg/ParameterEvent'}
SECONDS = 4.0


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, ros_domain_id):
    """Record SECONDS of a lockstep sim_node + tail_beat graph with two recorders.

    ``all``: every topic; ``some``: ``topics: ['imu', '/clock']`` in the
    ``aifi`` namespace (so ``imu`` is ``/aifi/imu``). The sim starts paused
    and runs once both recorders have subscribed, so that counts are exact.
    """
    from aifi_sim.sim_node import SimNode
    from aifi_sim.tail_beat_node import TailBeatNode

    root = tmp_path_factory.mktemp('recording')
    paths = {'all': root / 'all', 'some': root / 'some'}
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        sim = graph.add(SimNode, namespace='aifi', parameters={
            'lockstep': True, 'paused': True, 'seed': 5, 'start_poses': [0.5, 1.0, 0.0, 0.5]})
        graph.add(TailBeatNode, namespace='aifi', sim_time=True)
        everything = graph.add(BagRecorderNode, sim_time=True,
                               parameters={'output': str(paths['all'])})
        some = graph.add(BagRecorderNode, namespace='aifi', sim_time=True, parameters={
            'output': str(paths['some']), 'topics': ['imu', '/clock']})
        assert graph.spin_until(lambda: set(RATES) <= everything.recorded_topics and
                                some.recorded_topics == {'/aifi/imu', '/clock'}, 10.0)
        sim.set_parameters([Parameter('paused', value=False)])
        graph.spin_until_sim_time(SECONDS, timeout_sec=60.0)
        assert not paths['all'].exists()  # still being written, under the temporary name
    # leaving the graph destroyed the recorders: the bags are closed and in place, with
    # what was still queued for them when they stopped
    return paths, {'all': everything.counts, 'some': some.counts}


def test_the_bag_is_mcap_with_every_topic_and_its_type(recorded):
    paths, _ = recorded
    bag = paths['all']
    assert siblings(bag) == ['all']
    assert (bag / 'all.mcap').is_file()
    types, _, metadata = read_back(bag)
    assert metadata['storage_identifier'] == 'mcap'
    assert metadata['relative_file_paths'] == ['all.mcap']
    assert types == TYPES
    # The QoS the publishers offered is in the metadata (a YAML string in version 8).
    qos = {t['topic_metadata']['name']: yaml.safe_load(t['topic_metadata']['offered_qos_profiles'])
           for t in metadata['topics_with_message_count']}
    assert qos['/aifi/imu'][0]['reliability'] == 1  # RELIABLE
    assert qos['/aifi/markers'][0]['durability'] == 1  # TRANSIENT_LOCAL


def test_message_counts_follow_the_publishers_rates(recorded):
    paths, counts = recorded
    summary = read_bag_summary(paths['all'])
    assert {topic: n for topic, (_, n) in summary.items()} == counts['all']
    for topic, rate in RATES.items():
        expected = rate * SECONDS
        if topic == '/aifi/markers':
            expected += 1  # the latched tick-0 markers (TRANSIENT_LOCAL)
        assert abs(summary[topic][1] - expected) <= 1, (topic, summary[topic], expected)
    metadata = read_back(paths['all'])[2]
    assert metadata['message_count'] == sum(n for _, n in summary.values())
    assert metadata['duration']['nanoseconds'] == pytest.approx(SECONDS * 1e9, abs=TICK * 1e9)


def test_messages_deserialize_with_sane_fields_and_sim_time_stamps(recorded):
    paths, _ = recorded
    _, messages, _ = read_back(paths['all'])
    clocks = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in messages['/clock']]
    assert clocks[-1] == pytest.approx(SECONDS)
    assert all(b - a == pytest.approx(TICK) for a, b in itertools.pairwise(clocks))
    for log_time, imu in messages['/aifi/imu']:
        q = imu.orientation
        assert math.isclose(math.hypot(q.x, q.y, q.z, q.w), 1.0, abs_tol=1e-6)
        assert imu.header.frame_id == 'aifi/imu_link'
        stamp = imu.header.stamp.sec + imu.header.stamp.nanosec * 1e-9
        # receive time on simulated time: the reading comes just before its /clock tick
        assert stamp - TICK - 1e-6 <= log_time <= stamp + 1e-6, (log_time, stamp)
    odom = [m.pose.pose.position for _, m in messages['/aifi/ground_truth/odom']]
    assert odom[0].x == pytest.approx(0.5, abs=0.05) and odom[-1].x > odom[0].x + 0.05  # it swims
    assert all(0.0 <= p.x <= 3.0 and 0.0 <= p.y <= 2.0 for p in odom)
    markers = messages['/aifi/markers'][-1][1].markers
    assert {'tank', 'fish'} <= {m.ns for m in markers}
    commands = [m.data for _, m in messages['/aifi/tail_controller/commands']]
    assert all(len(c) == 3 for c in commands) and max(abs(v) for c in commands for v in c) > 0.1


def test_the_topics_parameter_records_only_those_topics(recorded):
    paths, counts = recorded
    summary = read_bag_summary(paths['some'])
    assert summary == {'/aifi/imu': ('sensor_msgs/msg/Imu', counts['some']['/aifi/imu']),
                       '/clock': ('rosgraph_msgs/msg/Clock', counts['some']['/clock'])}
    assert counts['some'] == {t: counts['all'][t] for t in ('/aifi/imu', '/clock')}


def test_a_topic_that_appears_later_is_recorded(tmp_path, ros_domain_id):
    out = tmp_path / 'late'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        recorder = graph.add(BagRecorderNode, parameters={
            'output': str(out), 'discovery_period': 0.05})
        graph.spin_until(lambda: False, 0.2)
        assert '/late_news' not in recorder.recorded_topics
        publisher = graph.node('latecomer').create_publisher(String, '/late_news', 10)
        assert graph.spin_until(lambda: '/late_news' in recorder.recorded_topics, 10.0)
        assert graph.spin_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        for i in range(5):
            publisher.publish(String(data=f'news {i}'))
        assert graph.spin_until(lambda: recorder.counts.get('/late_news') == 5, 10.0)
    _, messages, _ = read_back(out)
    assert [m.data for _, m in messages['/late_news']] == [f'news {i}' for i in range(5)]


def _swimming_into_the_west_wall(graph):
    """sim_node (lockstep, paused) with the fish facing the west wall 0.21 m off it and a
    scripted tail beat on ``graph``: let go, it strikes within a second. The sim_node."""
    from aifi_sim.sim_node import SimNode
    from aifi_sim.tail_beat_node import TailBeatNode
    sim = graph.add(SimNode, namespace='aifi', parameters={
        'lockstep': True, 'paused': True, 'seed': 5, 'start_poses': [0.35, 1.0, math.pi, 0.5]})
    graph.add(TailBeatNode, namespace='aifi', sim_time=True)
    return sim


def _let_go(graph, sim):
    """Unpause ``sim`` (of :func:`_swimming_into_the_west_wall`) for 3 simulated s; its
    bump record, which is not empty."""
    sim.set_parameters([Parameter('paused', value=False)])
    graph.spin_until_sim_time(3.0, timeout_sec=60.0)
    record = sim.sim.bump_record('aifi')
    assert record
    return record


def test_a_recordings_bumps_are_read_back_and_drawn_from_the_bag_alone(tmp_path, ros_domain_id,
                                                                       capfd):
    """``ground_truth/bumps`` in a bag: :func:`bag_view.read_bumps` gives the simulator's bump
    record back from the recording alone, and the top view draws them."""
    from aifi_learning.recording.bag_view import read_bumps, render
    out = tmp_path / 'bumps'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        sim = _swimming_into_the_west_wall(graph)
        recorder = graph.add(BagRecorderNode, sim_time=True, parameters={'output': str(out)})
        assert graph.spin_until(
            lambda: {'/aifi/ground_truth/bumps', '/aifi/markers'} <= recorder.recorded_topics,
            10.0)
        record = _let_go(graph, sim)
        assert graph.spin_until(
            lambda: recorder.counts.get('/aifi/ground_truth/bumps') == len(record), 10.0)
    bumps = read_bumps(out)
    assert [(round(b.stamp, 6), b.part, b.struck) for b in bumps] == \
        [(round(t, 6), part, struck) for t, part, struck in record]
    assert render(out, tmp_path / 'view.png').stat().st_size > 0
    # aifi view: the same drawn beside the bag, and the bumps listed
    from aifi_learning.cli import main as aifi
    assert aifi(['view', str(out)]) == 0
    printed = capfd.readouterr().out.splitlines()
    assert printed[-1] == f'{len(record)} bumps of /aifi in {out}; wrote {out}_view.png'
    assert sum(': wall' in line for line in printed[:-1]) == \
        sum(struck == 'wall' for *_, struck in record)
    assert (tmp_path / 'bumps_view.png').stat().st_size > 0
    # not a bag: refused, naming it, nothing written
    assert aifi(['view', str(tmp_path), '--out', str(tmp_path / 'x.png')]) == 2
    assert 'not a rosbag2 directory' in capfd.readouterr().err
    assert not (tmp_path / 'x.png').exists()


def test_a_recorded_obstacle_bump_names_the_obstacle_and_when_it_was_first_seen(
        tmp_path, ros_domain_id, capfd):
    """A bump of a post in a bag reads back as the simulator recorded it, whole: which
    obstacle, and how long before it the fish's IR had first read it (the bump marker's
    text carries them); ``aifi view`` says so beside the bump."""
    from aifi_learning.recording.bag_view import read_bumps
    from aifi_sim.sim_node import SimNode
    from aifi_sim.tail_beat_node import TailBeatNode
    tank = tmp_path / 'post.yaml'
    tank.write_text(yaml.safe_dump({
        'tank': {'length': 3.0, 'width': 2.0, 'depth': 1.0},
        'static_obstacles': [{'shape': 'circle', 'x': 0.6, 'y': 1.0, 'radius': 0.05}]}))
    out = tmp_path / 'post_bag'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # facing the post, the nose 0.21 m from its edge, swimming
        sim = graph.add(SimNode, namespace='aifi', parameters={
            'lockstep': True, 'paused': True, 'seed': 5, 'tank_file': str(tank),
            'start_poses': [1.0, 1.0, math.pi, 0.5]})
        graph.add(TailBeatNode, namespace='aifi', sim_time=True)
        recorder = graph.add(BagRecorderNode, sim_time=True, parameters={'output': str(out)})
        assert graph.spin_until(
            lambda: '/aifi/ground_truth/bumps' in recorder.recorded_topics, 10.0)
        record = _let_go(graph, sim)
        assert graph.spin_until(
            lambda: recorder.counts.get('/aifi/ground_truth/bumps') == len(record), 10.0)
        log = sim.sim.bump_log('aifi')
    assert log[0].what == 'obstacle 0' and log[0].saw_s > 0.3
    assert [b.what for b in read_bumps(out)] == [b.what for b in log]
    assert [b.saw_s for b in read_bumps(out)] == [b.saw_s for b in log]
    from aifi_learning.cli import main as aifi
    assert aifi(['view', str(out)]) == 0
    first = next(line for line in capfd.readouterr().out.splitlines() if ' at (' in line)
    assert f'obstacle 0, seen {log[0].saw_s:.2f} s before' in first, first


def test_a_recordings_decisions_say_what_the_fish_was_doing_at_each_bump(tmp_path,
                                                                          ros_domain_id, capfd):
    """``behaviour/decision`` in a bag: :func:`bag_view.read_view` gives back every decision
    behaviour_node took, stamped, and ``aifi view`` names, beside each bump, what had the
    tail at the last decision before it (:func:`bump_context.phase_at`)."""
    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_learning.experiments.scoring.bump_context import phase_at
    from aifi_learning.harness.in_process_fish import StackTrace
    from aifi_learning.recording.bag_view import read_view
    out = tmp_path / 'decided'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # behaviour_node decides on what the IR sees, while the scripted tail beat swims
        sim = _swimming_into_the_west_wall(graph)
        behaviour = graph.add(BehaviourNode, namespace='aifi')
        trace = StackTrace()
        behaviour.arbiter.observers.append(trace.decided)
        recorder = graph.add(BagRecorderNode, sim_time=True, parameters={'output': str(out)})
        assert graph.spin_until(lambda: {'/aifi/ground_truth/bumps', '/aifi/markers',
                                         '/aifi/behaviour/decision'} <= recorder.recorded_topics,
                                10.0)
        record = _let_go(graph, sim)
        assert graph.spin_until(
            lambda: recorder.counts.get('/aifi/behaviour/decision', 0) >= len(trace.active), 10.0)
    decisions = read_view(out).decisions
    assert [(d.stamp, d.active, d.tail, d.manoeuvre) for d in decisions] == trace.active
    assert len(decisions) >= 25 and decisions[0].vertical == 'level'
    from aifi_learning.cli import main as aifi
    assert aifi(['view', str(out)]) == 0
    printed = capfd.readouterr().out.splitlines()
    doing = [phase_at(t, trace.active) for t, *_ in record]
    assert all(doing) and {'veer off a side', 'sharp turn from something very close ahead',
                           'turn from a wall met in open water'} & set(doing)
    listed = [line for line in printed if ' at (' in line]
    assert len(listed) == len(record)
    assert all(line.endswith(f', {phase}') for line, phase in zip(listed, doing)), listed


def test_a_recorded_decision_that_is_not_one_is_refused_naming_the_bag():
    from types import SimpleNamespace as Msg

    from aifi_learning.recording import bag_view
    stamp = Msg(sec=4, nanosec=500_000_000)
    status = Msg(name='decision', message='follow_wall', values=[
        Msg(key='tail', value='cruise_straight'), Msg(key='vertical', value='level')])
    with pytest.raises(ValueError, match=r'lap.bag: /aifi/behaviour/decision at 4.500000000 s '
                                         'is not a decision'):
        bag_view._decision('lap.bag', '/aifi/behaviour/decision',
                           Msg(header=Msg(stamp=stamp), status=[status]))
    status.values.append(Msg(key='manoeuvre', value=''))
    assert bag_view._decision('lap.bag', '/aifi/behaviour/decision',
                              Msg(header=Msg(stamp=stamp), status=[status])).stamp == 4.5


def test_messages_still_queued_when_the_recorder_stops_are_written(tmp_path, ros_domain_id):
    """A recorder behind the graph is told to stop with messages delivered to it but not yet
    taken (the end of a fast lockstep run): they are in the bag, none lost."""
    out = tmp_path / 'behind'
    sent = 300   # under the recorder's queue depth, so the middleware keeps every one
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        publisher = graph.node('talker').create_publisher(String, '/news', QUEUE_DEPTH)
        recorder = graph.add(BagRecorderNode, parameters={'output': str(out)})
        assert '/news' in recorder.recorded_topics
        assert graph.spin_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        for i in range(sent):
            publisher.publish(String(data=f'news {i}'))
        # Delivered to the recorder's queue, never spun: nothing taken yet.
        assert publisher.wait_for_all_acked(Duration(seconds=10.0))
        assert recorder.counts['/news'] == 0
        assert recorder.close() == out
    _, messages, _ = read_back(out)
    assert [m.data for _, m in messages['/news']] == [f'news {i}' for i in range(sent)]


def test_messages_the_middleware_reports_lost_are_counted_and_named(tmp_path, ros_domain_id,
                                                                    capfd):
    """The recorder's subscriptions carry a message-lost handler: what the middleware
    reports lost (a gap a writer could no longer fill) is counted per topic, warned of at
    once and named again when the bag is closed; the bag itself is still finished. (The
    report is the middleware's: it is fed here through the subscription's own handler,
    as the executor would call it, since a loss cannot be provoked on loopback at will.)"""
    from types import SimpleNamespace
    from rclpy.event_handler import QoSSubscriptionEventType
    out = tmp_path / 'lossy'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        graph.node('talker').create_publisher(String, '/news', QUEUE_DEPTH)
        recorder = graph.add(BagRecorderNode, parameters={'output': str(out)})
        assert '/news' in recorder.recorded_topics
        handlers = [h for h in recorder._recording['/news'].event_handlers
                    if h.event_type == QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST]
        assert len(handlers) == 1
        handlers[0].callback(SimpleNamespace(total_count=3, total_count_change=3))
        handlers[0].callback(SimpleNamespace(total_count=3, total_count_change=0))  # no news
        handlers[0].callback(SimpleNamespace(total_count=5, total_count_change=2))
        assert recorder.lost == {'/news': 5}
        assert recorder.close() == out
    logged = capfd.readouterr()
    text = logged.out + logged.err
    assert '/news: 3 messages lost before they reached the recorder' in text
    assert "messages lost before they reached the recorder: {'/news': 5}" in text
    assert (out / 'metadata.yaml').is_file()


def test_the_node_refuses_an_existing_bag_and_leaves_it_untouched(tmp_path, ros_domain_id):
    out = tmp_path / 'users_bag'
    out.mkdir()
    (out / 'users_bag.mcap').write_bytes(b'precious')
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        with pytest.raises(ValueError, match=f"output '{out}' exists and is not empty"):
            graph.add(BagRecorderNode, parameters={'output': str(out)})
        with pytest.raises(ValueError, match="topics: 'no spaces' is not a valid topic name"):
            graph.add(BagRecorderNode, parameters={
                'output': str(tmp_path / 'other'), 'topics': ['no spaces']})
        with pytest.raises(ValueError, match='discovery_period out of range'):
            graph.add(BagRecorderNode, parameters={
                'output': str(tmp_path / 'other'), 'discovery_period': 0.0})
    assert siblings(out) == ['users_bag'] and not (tmp_path / 'other').exists()
    assert [p.name for p in out.iterdir()] == ['users_bag.mcap']
    assert (out / 'users_bag.mcap').read_bytes() == b'precious'


# -- process mode --------------------------------------------------------------------------------

@contextlib.contextmanager
def _recorder_process(out):
    """``python -m aifi_learning.recording.recorder_node`` recording /chatter into ``out``, in
    a session of its own, once it says it records: ``(process, reader of its output)``;
    killed afterwards if still running."""
    process = subprocess.Popen(
        [sys.executable, '-m', 'aifi_learning.recording.recorder_node', '--ros-args',
         '-p', f'output:={out}', '-p', 'topics:=[/chatter]'],
        env=ros_subprocess_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    reader = LineReader(process.stdout)
    try:
        assert reader.wait_for(lambda line: 'recording' in line, 20.0), reader.drain()
        yield process, reader
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        process.stdout.close()


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=['SIGINT', 'SIGTERM', 'SIGKILL'])
def test_the_recorder_process_finishes_its_bag_on_a_signal(tmp_path, ros_domain_id, signum):
    """``python -m aifi_learning.recording.recorder_node``: Ctrl-C or SIGTERM finish the bag; SIGKILL
    leaves only the clearly named temporary directory, never a bag under ``output``."""
    out = tmp_path / 'proc'
    with _recorder_process(out) as (process, reader):
        with ComposedGraph(domain_id=ros_domain_id) as graph:
            talker = graph.node('talker')
            publisher = talker.create_publisher(String, '/chatter', 10)
            assert graph.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0)
            for i in range(10):
                publisher.publish(String(data=f'hello {i}'))
            graph.spin_until(lambda: False, 0.5)  # let them arrive
            os.killpg(process.pid, signum)
            returncode = process.wait(timeout=20)
        output = reader.drain()
    if signum == signal.SIGKILL:
        assert returncode == -signal.SIGKILL
        assert not out.exists()
        assert siblings(out) == [f'proc{INCOMPLETE_SUFFIX}{process.pid}']
        return
    assert returncode == 0, output
    assert siblings(out) == ['proc'], output
    assert f'bag {out}: 10 messages on 1 topics' in output
    _, messages, metadata = read_back(out)
    assert metadata['storage_identifier'] == 'mcap'
    assert [m.data for _, m in messages['/chatter']] == [f'hello {i}' for i in range(10)]


def test_a_recorder_that_joins_before_hearing_the_clock_stamps_nothing_with_time_zero(
        tmp_path, ros_domain_id):
    """Messages it takes before its first /clock are written at the first simulated time it
    hears, not at 0 (a bag that joined a graph at t = 5 s claimed to start at 0); a /clock
    with a negative stamp is ignored (rclpy's time source raised on it)."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    out = tmp_path / 'joined'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        talker = graph.node('talker')
        chatter = talker.create_publisher(String, '/chatter', 10)
        clock = talker.create_publisher(Clock, '/clock', 10)
        recorder = graph.add(BagRecorderNode, parameters={
            'output': str(out), 'topics': ['/chatter'], 'discovery_period': 0.05},
            sim_time=True)
        assert graph.spin_until(lambda: chatter.get_subscription_count() > 0, 10.0)
        for i in range(3):
            chatter.publish(String(data=f'early {i}'))
        assert graph.spin_until(lambda: len(recorder._held) == 3, 10.0)
        assert recorder.counts.get('/chatter', 0) == 0          # held, not written at 0
        assert graph.spin_until(lambda: clock.get_subscription_count() > 0, 10.0)
        clock.publish(Clock(clock=Time(sec=-3)))       # not a time: ignored, not fatal
        graph.spin_until(lambda: False, 0.3)
        assert len(recorder._held) == 3
        clock.publish(Clock(clock=Time(sec=5)))
        graph.spin_until(lambda: False, 0.3)
        chatter.publish(String(data='late'))
        assert graph.spin_until(lambda: recorder.counts.get('/chatter') == 4, 10.0)
    _, messages, _ = read_back(out)
    stamps = [t for t, _ in messages['/chatter']]
    assert [m.data for _, m in messages['/chatter']] == ['early 0', 'early 1', 'early 2', 'late']
    assert min(stamps) == pytest.approx(5.0)


def test_the_recorder_reports_a_lost_bag_in_its_exit_status(tmp_path, ros_domain_id,
                                                          monkeypatch):
    """A write that fails (the disk full) loses the bag: exit_status 1, which
    aifi_msgs_py.ros.runtime.run_nodes returns as the process's status; a finished bag: 0."""
    import errno
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        talker = graph.node('talker')
        chatter = talker.create_publisher(String, '/chatter', 10)
        good = graph.add(BagRecorderNode, parameters={
            'output': str(tmp_path / 'good'), 'topics': ['/chatter']})
        assert graph.spin_until(lambda: chatter.get_subscription_count() > 0, 10.0)
        chatter.publish(String(data='kept'))
        assert graph.spin_until(lambda: good.counts.get('/chatter') == 1, 10.0)
        good.close()
        assert good.exit_status == 0 and good.bag_path is not None

        def full(self, *args):
            raise OSError(errno.ENOSPC, 'No space left on device')
        lost = graph.add(BagRecorderNode, parameters={
            'output': str(tmp_path / 'lost'), 'topics': ['/chatter']})
        assert graph.spin_until(lambda: chatter.get_subscription_count() > 0, 10.0)
        monkeypatch.setattr(lost.writer._writer, 'write', full.__get__(lost.writer._writer))
        chatter.publish(String(data='lost'))
        assert graph.spin_until(lambda: lost.failure is not None, 10.0)
        lost.close()
        assert lost.exit_status == 1 and not (tmp_path / 'lost').exists()


def test_the_recorder_process_exits_non_zero_when_its_bag_cannot_be_finished(tmp_path):
    """The standalone ``bag_recorder``: a bag that cannot be put at ``output`` (something
    else took the place while it recorded) is not a success: exit status 1, and the message
    says where the finished bag is."""
    out = tmp_path / 'proc'
    with _recorder_process(out) as (process, reader):
        out.mkdir()
        (out / 'someone_elses.txt').write_text('taken')
        os.killpg(process.pid, signal.SIGINT)
        returncode = process.wait(timeout=20)
        output = reader.drain()
    assert returncode == 1, output
    assert 'could not be moved' in output
    assert (out / 'someone_elses.txt').read_text() == 'taken'
