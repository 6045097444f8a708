"""One owner for the coordination parameters (issue 12 item 3).

``behaviour_node`` declares ``follow_wall.appointed_distance`` (and the other
coordination parameters) once; ``planner_node``'s event extractor (bv2) and the desired
path ``sim_node`` draws follow it at run time through ``/parameter_events``, after one
``get_parameters`` at start-up. Each test builds the nodes in its own context and
spins them on one executor built with it (rclpy's own test style); a parameter is set
through the owner's ``set_parameters`` service, as ``ros2 param set`` does.
"""

import time

import pytest
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameter_events
from visualization_msgs.msg import MarkerArray

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_msgs_py import topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.coordination import APPOINTED_DISTANCE, APPOINTED_DISTANCE_DEFAULT
from aifi_msgs_py.ros.params import ParameterValueError
from aifi_msgs_py.ros.runtime import make_executor
from aifi_sim.config import FishConfig
from aifi_sim.sim_node import SimNode
from rostest_utils import double_parameter, spin_until

pytestmark = pytest.mark.ros

HALF_HEAD = FishConfig().head_width / 2
TIMEOUT = 10.0


class Graph:
    """Nodes of one test on one executor of the test's context; destroyed at the end."""

    def __init__(self, context):
        self.context = context
        self.executor = make_executor('events', context=context)
        self.nodes = []

    def add(self, node_class, **kwargs):
        node = node_class(context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def probe(self, namespace):
        import rclpy
        node = rclpy.create_node('coordination_probe', namespace=namespace, context=self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout=TIMEOUT):
        return spin_until(self.executor, predicate, timeout)

    def set_remote(self, probe, node_name, name, value):
        """Set ``name`` on ``node_name`` through its set_parameters service."""
        client = probe.create_client(SetParameters, f'{node_name}/set_parameters')
        assert self.spin_until(client.service_is_ready), f'{node_name} serves no parameters'
        future = client.call_async(SetParameters.Request(
            parameters=[double_parameter(name, value)]))
        assert self.spin_until(future.done)
        return future.result().results[0]

    def close(self):
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


@pytest.fixture
def graph(ros_context):
    g = Graph(ros_context)
    yield g
    g.close()


def bv2_with_right_wall_at(planner, distance):
    """bv2 of the planner's own event extractor after a history of the right IR reading
    ``distance`` (nothing ahead or on the left)."""
    events = planner.planner.events
    events.reset()
    for _ in range(events.config.history):
        assert events.add_ir(0.4, 0.4, distance)
    return events.events()[1]


def desired_path_min_x(array):
    path = [m for m in array.markers if m.ns == 'desired_path']
    return min(p.x for p in path[0].points) if path else None


def test_planner_and_sim_follow_the_behaviour_nodes_appointed_distance(graph):
    ns = '/coord_a'
    sim = graph.add(SimNode, namespace=ns, parameter_overrides=[
        Parameter('real_time_factor', value=5.0)])
    behaviour = graph.add(BehaviourNode, namespace=ns)
    planner = graph.add(PlannerNode, namespace=ns)
    probe = graph.probe(ns)
    markers = []
    probe.create_subscription(MarkerArray, f'{ns}/{topics.MARKERS}', markers.append,
                              ros_qos.for_topic(topics.MARKERS))
    port = sim.ports[0]
    assert planner.coordination.source == port.follower.source == f'{ns}/behaviour_node'
    # start-up: both asked the owner once and heard the default; nothing changed
    assert graph.spin_until(lambda: planner.coordination.answered and port.follower.answered)
    assert planner.coordination.values == {APPOINTED_DISTANCE: APPOINTED_DISTANCE_DEFAULT}
    assert planner.planner.events.config.appointed_distance == APPOINTED_DISTANCE_DEFAULT
    assert not planner.has_parameter('events.appointed_distance')   # not the planner's
    assert bv2_with_right_wall_at(planner, 0.15) == 0   # 0.10 m off 0.25: out of range
    assert graph.spin_until(lambda: markers and desired_path_min_x(markers[-1]) is not None)
    assert desired_path_min_x(markers[-1]) == pytest.approx(APPOINTED_DISTANCE_DEFAULT + HALF_HEAD)

    result = graph.set_remote(probe, f'{ns}/behaviour_node', APPOINTED_DISTANCE, 0.15)
    assert result.successful, result.reason
    assert behaviour.arbiter.params['follow_wall'].appointed_distance == 0.15
    assert graph.spin_until(lambda: planner.planner.events.config.appointed_distance == 0.15)
    assert bv2_with_right_wall_at(planner, 0.15) == 1   # in range of the new distance
    assert bv2_with_right_wall_at(planner, 0.25) == 0
    assert graph.spin_until(
        lambda: desired_path_min_x(markers[-1]) == pytest.approx(0.15 + HALF_HEAD))
    assert port.coordination[APPOINTED_DISTANCE] == 0.15

    # a refused set on the owner changes nothing downstream
    assert not graph.set_remote(probe, f'{ns}/behaviour_node', APPOINTED_DISTANCE, 0.9).successful
    graph.spin_until(lambda: False, 0.3)
    assert planner.planner.events.config.appointed_distance == 0.15
    # the event thresholds the planner owns still change on their own, the distance kept
    assert planner.set_parameters([Parameter('events.distance_tolerance',
                                             value=0.05)])[0].successful
    assert planner.planner.events.config.appointed_distance == 0.15
    assert planner.planner.events.config.distance_tolerance == 0.05


def test_a_value_set_before_the_followers_start_comes_with_their_get_parameters(graph):
    ns = '/coord_b'
    graph.add(BehaviourNode, namespace=ns,
              parameter_overrides=[Parameter(APPOINTED_DISTANCE, value=0.2)])
    graph.spin_until(lambda: False, 0.2)   # its declaration event is gone before they listen
    planner = graph.add(PlannerNode, namespace=ns)
    sim = graph.add(SimNode, namespace=ns)
    assert graph.spin_until(lambda: planner.coordination.answered and
                            sim.ports[0].follower.answered)
    assert planner.planner.events.config.appointed_distance == 0.2
    assert sim._desired_path(sim.ports[0])[0] == pytest.approx(0.2 + HALF_HEAD)


def test_only_the_behaviour_node_of_the_followers_namespace_counts(graph):
    planner = graph.add(PlannerNode, namespace='/coord_c')
    other = graph.add(BehaviourNode, namespace='/coord_other')
    probe = graph.probe('/coord_c')
    heard = []
    probe.create_subscription(ParameterEvent, '/parameter_events',
                              lambda m: heard.append(m.node), qos_profile_parameter_events)
    assert graph.spin_until(lambda: probe.count_subscribers('/parameter_events') >= 2)
    assert other.set_parameters([Parameter(APPOINTED_DISTANCE, value=0.1)])[0].successful
    assert graph.spin_until(lambda: '/coord_other/behaviour_node' in heard)
    graph.spin_until(lambda: False, 0.5)
    assert planner.planner.events.config.appointed_distance == APPOINTED_DISTANCE_DEFAULT


def test_a_source_out_of_the_range_is_ignored_and_an_empty_source_follows_none(graph):
    import rclpy
    fake = rclpy.create_node('behaviour_node', namespace='/coord_fake', context=graph.context)
    graph.nodes.append(fake)
    graph.executor.add_node(fake)
    fake.declare_parameter(APPOINTED_DISTANCE, 0.9)   # no range: beyond the layer's 0.35
    planner = graph.add(PlannerNode, namespace='/coord_d', parameter_overrides=[
        Parameter('coordination_source', value='/coord_fake/behaviour_node')])
    sim = graph.add(SimNode, namespace='/coord_d', parameter_overrides=[
        Parameter('coordination_source', value='/coord_fake/behaviour_node')])
    port = sim.ports[0]
    assert graph.spin_until(lambda: planner.coordination.answered and port.follower.answered)
    assert planner.coordination.values == {}   # refused, with a warning
    assert planner.planner.events.config.appointed_distance == APPOINTED_DISTANCE_DEFAULT
    assert port.follower.values == {}
    assert port.coordination[APPOINTED_DISTANCE] == APPOINTED_DISTANCE_DEFAULT
    lone = graph.add(PlannerNode, namespace='/coord_e', parameter_overrides=[
        Parameter('coordination_source', value='')])
    assert lone.coordination is None
    assert lone.planner.events.config.appointed_distance == APPOINTED_DISTANCE_DEFAULT


@pytest.mark.parametrize('node_class, name', [(PlannerNode, 'planner_node'),
                                              (SimNode, 'sim_node')])
def test_a_bad_coordination_source_stops_the_node_naming_it(ros_context, node_class, name):
    """... and the half-built node leaves the graph at once, while the error (which holds it
    in a cycle until Python collects it) is still about: left there, it hid a launched node
    of the same name from queries by node name (CHANGELOG, session 21)."""
    import gc
    import rclpy
    probe = rclpy.create_node('probe', namespace='/coord_probe', context=ros_context)
    gc.disable()   # a collection would destroy a leaked node too
    try:
        with pytest.raises(ParameterValueError,
                           match="coordination_source: 'a b' is not a node name") as failed:
            node_class(context=ros_context, parameter_overrides=[
                Parameter('coordination_source', value='a b')])
        deadline = time.monotonic() + 5.0
        while (name, '/') in probe.get_node_names_and_namespaces() and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        assert (name, '/') not in probe.get_node_names_and_namespaces()
        assert failed.traceback   # the error, and all it holds, still about
    finally:
        gc.enable()
        probe.destroy_node()


def test_coordination_source_is_read_only(graph):
    planner = graph.add(PlannerNode, namespace='/coord_f')
    result = planner.set_parameters([Parameter('coordination_source', value='x')])[0]
    assert not result.successful and 'read-only' in result.reason


def test_an_event_heard_after_asking_is_not_overwritten_by_the_older_answer(ros_context):
    """The owner may answer get_parameters and then take a set; the set's event can arrive
    before the answer. The follower keeps the event's value."""
    import rclpy
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters
    from rclpy.task import Future

    from aifi_msgs_py.ros.remote_params import RemoteParameters
    node = rclpy.create_node('follower', namespace='/coord_g', context=ros_context)
    try:
        seen = []
        follower = RemoteParameters(node, '/coord_g/behaviour_node', [APPOINTED_DISTANCE],
                                    lambda name, value: seen.append(value))
        follower.asked = True   # (as _ask does once the service is there)

        def answer(value):
            future = Future()
            future.set_result(GetParameters.Response(values=[ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value)]))
            follower._on_answer(APPOINTED_DISTANCE, future)

        follower._on_event(ParameterEvent(node='/coord_g/other_node',
                                          changed_parameters=[double_parameter(
                                              APPOINTED_DISTANCE, 0.3)]))
        assert seen == []   # another node's
        follower._on_event(ParameterEvent(node='/coord_g/behaviour_node',
                                          changed_parameters=[double_parameter(
                                              APPOINTED_DISTANCE, 0.2)]))
        answer(0.25)
        assert seen == [0.2] and follower.values == {APPOINTED_DISTANCE: 0.2}
        assert follower.answered
        follower.destroy()
    finally:
        node.destroy_node()
