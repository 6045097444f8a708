"""The launcher's wait for the graph: what it says while a bring-up is slow (no ROS needed:
the watcher's graph queries and executor are stood in for)."""

import types

import pytest

from aifi_learning.launch import graph_watcher
from aifi_learning.launch.graph_watcher import GraphWatcher


class _Spec:
    def __init__(self, label):
        self.label = label


class _Executor:
    def __init__(self, clock):
        self.clock = clock

    def spin_once(self, timeout_sec):
        self.clock[0] += timeout_sec


def _watcher(monkeypatch, up_after):
    """A watcher whose node ``b`` lacks a publisher until ``up_after`` (fake) s."""
    clock = [0.0]
    # the module's own clock only: the time module itself stays real for the rest of the
    # process (the background main job's reader, pytest's timeout)
    monkeypatch.setattr(graph_watcher, 'time', types.SimpleNamespace(monotonic=lambda: clock[0]))
    watcher = GraphWatcher.__new__(GraphWatcher)
    watcher.executor = _Executor(clock)
    watcher.missing = lambda spec: (['publisher /b/out'] if spec.label == 'b'
                                    and clock[0] < up_after else [])
    return watcher


def test_a_slow_bring_up_says_what_it_still_waits_for_every_so_often(monkeypatch):
    said = []
    watcher = _watcher(monkeypatch, up_after=25.0)
    took = watcher.wait_until_up([_Spec('a'), _Spec('b')], 60.0, report=said.append, every=10.0)
    assert took == pytest.approx(25.0, abs=0.1)
    assert said == ['still waiting after 10 s for b: no publisher /b/out',
                    'still waiting after 20 s for b: no publisher /b/out']


def test_a_bring_up_that_never_ends_times_out_naming_what_is_missing(monkeypatch):
    said = []
    watcher = _watcher(monkeypatch, up_after=float('inf'))
    with pytest.raises(TimeoutError, match='not up after 30 s: b: no publisher /b/out'):
        watcher.wait_until_up([_Spec('a'), _Spec('b')], 30.0, report=said.append, every=10.0)
    assert len(said) == 2        # at 10 and 20 s; at 30 s the timeout says it


# -- which node an endpoint is on: the by-node and the by-topic views --------------------------

class _Graph:
    """The launcher's node as GraphWatcher asks it, over a graph the test lays out: the
    endpoints of each topic with the node each is on (what ``get_*_info_by_topic`` says),
    and the endpoints the by-node queries report for a name (``by_node``: the graph cache
    answers a name with the FIRST node of that name it holds, in any participant)."""

    def __init__(self):
        self.publishers = {}       # topic: [(node name, namespace)] (by topic)
        self.subscriptions = {}
        self.by_node = {}          # (name, namespace): {'publisher': {topic}, 'subscription': ...}

    def add(self, kind, topic, name, namespace):
        """An endpoint on the graph, reported both ways."""
        (self.publishers if kind == 'publisher' else self.subscriptions).setdefault(
            topic, []).append((name, namespace))
        self.by_node.setdefault((name, namespace), {'publisher': set(), 'subscription': set()})[
            kind].add(topic)

    def _by_node(self, kind, name, namespace):
        from rclpy.impl.implementation_singleton import rclpy_implementation
        if (name, namespace) not in self.by_node:
            raise rclpy_implementation.NodeNameNonExistentError(name)
        return [(topic, ['some_msgs/msg/Type']) for topic in self.by_node[(name, namespace)][kind]]

    def get_publisher_names_and_types_by_node(self, name, namespace):
        return self._by_node('publisher', name, namespace)

    def get_subscriber_names_and_types_by_node(self, name, namespace):
        return self._by_node('subscription', name, namespace)

    @staticmethod
    def _info(endpoints):
        return [types.SimpleNamespace(node_name=name, node_namespace=ns,
                                      topic_type='some_msgs/msg/Type') for name, ns in endpoints]

    def get_publishers_info_by_topic(self, topic):
        return self._info(self.publishers.get(topic, []))

    def get_subscriptions_info_by_topic(self, topic):
        return self._info(self.subscriptions.get(topic, []))

    def get_node_names_and_namespaces(self):
        return [(name, ns) for name, ns in self.by_node]

    def create_subscription(self, *args):
        return None

    def create_client(self, srv_type, name):
        return types.SimpleNamespace(service_is_ready=lambda: True)


def _two_fish_sim():
    from aifi_learning.launch.config import NodeSpec
    return NodeSpec('sim_node', '/', fish=('/aifi0', '/aifi1'))


SIM_TOPICS = ('/clock', '/aifi0/ground_truth/odom', '/aifi1/ground_truth/odom')


def test_an_endpoint_the_by_node_view_lost_counts_if_by_topic_it_is_on_that_node():
    graph = _Graph()
    for topic in SIM_TOPICS:
        graph.add('publisher', topic, 'sim_node', '/')
    sim = _two_fish_sim()
    watcher = GraphWatcher(graph, None)
    # The by-node view loses the fish's odometry (as when another node named /sim_node,
    # publishing /clock only, is the one the graph cache answers the name with) ...
    graph.by_node[('sim_node', '/')]['publisher'] = {'/clock'}
    # ... which by topic is still on /sim_node: the node is up.
    assert watcher.missing(sim) == []


def test_an_endpoint_of_another_node_on_the_topic_does_not_count():
    graph = _Graph()
    graph.add('publisher', '/clock', 'sim_node', '/')
    graph.add('publisher', '/aifi0/ground_truth/odom', 'sim_node', '/')
    graph.add('publisher', '/aifi1/ground_truth/odom', 'sim_node', '/elsewhere')
    graph.add('publisher', '/aifi1/ground_truth/odom', 'odom_relay', '/')
    assert GraphWatcher(graph, None).missing(_two_fish_sim()) == [
        'publisher /aifi1/ground_truth/odom']


def test_a_subscription_the_by_node_view_lost_counts_if_by_topic_it_is_on_that_node():
    from aifi_learning.launch.config import READY_SUBSCRIPTIONS, RECORDER, NodeSpec
    recorder = NodeSpec(RECORDER, '/', fish=('/aifi',))
    graph = _Graph()
    wanted = sorted(t if t.startswith('/') else f'/aifi/{t}' for t in READY_SUBSCRIPTIONS[RECORDER])
    for topic in wanted:
        graph.add('subscription', topic, RECORDER, '/')
    # the first lost by node only, the last both ways (by topic it is another node's)
    graph.by_node[(RECORDER, '/')]['subscription'] = set(wanted[1:-1])
    graph.subscriptions[wanted[-1]] = [(RECORDER, '/other')]
    assert GraphWatcher(graph, None).missing(recorder) == [f'subscription {wanted[-1]}']


def test_views_that_disagree_are_reported_once_with_the_nodes_of_that_name():
    graph = _Graph()
    for topic in SIM_TOPICS:
        graph.add('publisher', topic, 'sim_node', '/')
    said = []
    watcher = GraphWatcher(graph, None, say=said.append)
    sim = _two_fish_sim()
    assert watcher.missing(sim) == [] and said == []          # the views agree: nothing said
    watcher._up.clear()                                        # (asked afresh)
    graph.by_node[('sim_node', '/')]['publisher'] = {'/clock'}
    assert watcher.missing(sim) == []
    watcher._up.clear()
    assert watcher.missing(sim) == []
    assert said == ['graph views disagree on sim_node (/): by topic it has publisher '
                    '/aifi0/ground_truth/odom, /aifi1/ground_truth/odom, by node name not; '
                    '1 node(s) named /sim_node on the graph']


def test_a_node_seen_up_stays_up_and_one_never_up_is_still_waited_for():
    from aifi_learning.launch.config import NodeSpec
    graph = _Graph()
    for topic in SIM_TOPICS:
        graph.add('publisher', topic, 'sim_node', '/')
    watcher = GraphWatcher(graph, None)
    sim, tail = _two_fish_sim(), NodeSpec('swim_pattern_node', '/aifi0', fish=('/aifi0',))
    assert watcher.missing(sim) == []
    assert watcher.missing(tail) == ['node /aifi0/swim_pattern_node']
    graph.by_node.clear()                                      # both views lose everything
    graph.publishers.clear()
    assert watcher.missing(sim) == []
    assert watcher.missing(tail) == ['node /aifi0/swim_pattern_node']


def test_a_refused_pause_is_an_error_of_its_own_naming_the_node_and_its_reason():
    """A sim_node that refuses ``paused`` (the one that answered may be another of that
    name on the domain) ends the launch with a message naming it, not a traceback: the
    launcher catches this error by its class."""
    from concurrent.futures import Future
    answer = types.SimpleNamespace(results=[types.SimpleNamespace(
        successful=False, reason='paused: lockstep waits for /aifi9')])

    class Client:
        def call_async(self, request):
            assert [p.name for p in request.parameters] == ['paused']
            done = Future()
            done.set_result(answer)
            return done
    watcher = GraphWatcher.__new__(GraphWatcher)
    watcher._clients = {'/sim_node/set_parameters': Client()}
    watcher.executor = _Executor([0.0])
    from aifi_learning.launch.config import NodeSpec
    with pytest.raises(graph_watcher.Refused,
                       match=r'/sim_node/set_parameters refused paused := False: paused: '
                             r'lockstep waits for /aifi9'):
        watcher.set_paused(NodeSpec('sim_node', '/'), False)
    answer.results[0].successful = True
    watcher.set_paused(NodeSpec('sim_node', '/'), False)   # accepted: no error
