"""The level planner (Algorithm 6.2 step by step) and planner_node (issue 4)."""

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String, UInt8

from aifi_cognitive.planner import LevelPlanner
from aifi_cognitive.planner_node import PlannerNode
from aifi_cognitive.q_learning import QLearner, QTableError, load_q_table, save_q_table
from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.enums import LevelAction


def feed(planner, right, n=10, left=0.4, front=0.4):
    for _ in range(n):
        planner.observe_ir(front, left, right)


def test_one_decision_is_one_pass_of_algorithm_6_2():
    learner = QLearner(4, 4, alpha=0.5, gamma=0.3, epsilon=0.0, seed=1)
    learner.q[3, LevelAction.FLW] = 1.0  # FLW is greedy at the wall
    learner.q[0, LevelAction.FW] = 0.5
    planner = LevelPlanner(learner, learn=True)
    first = planner.decide()  # open water: only a choice, no reward yet
    assert (first.state, first.action, first.reward) == (0, LevelAction.FW, None)
    feed(planner, right=0.28)  # the wall is on the right at the appointed distance
    second = planner.decide()
    assert second.state == 3 and second.action is LevelAction.FLW
    assert second.reward == 0.0  # FW is not follow-wall: r = 0
    # Equation 6.15 on (s=0, a=FW, r=0, s'=3): 0.5 + 0.5 (0 + 0.3 * 1.0 - 0.5)
    assert learner.q[0, LevelAction.FW] == pytest.approx(0.5 + 0.5 * (0.3 * 1.0 - 0.5))
    third = planner.decide()
    assert third.reward == 1.0  # followed the wall and still in range
    feed(planner, right=0.4)    # the wall is gone
    assert planner.decide().reward == -1.0
    planner.end_trip()
    assert planner.decide().reward is None  # no update bridges two trips


def test_deploy_mode_is_greedy_and_never_learns():
    learner = QLearner(4, 4, epsilon=1.0, seed=1)
    learner.q[0] = [0.0, 0.0, 0.0, 2.0]
    before = learner.q.copy()
    planner = LevelPlanner(learner, learn=False)
    assert all(planner.decide().action is LevelAction.FW for _ in range(20))
    assert np.array_equal(learner.q, before)


def test_a_bump_costs_three_whatever_the_action():
    planner = LevelPlanner(QLearner(4, 4, epsilon=0.0, seed=1), learn=True)
    planner.decide()
    planner.observe_ir(0.03, 0.4, 0.4)  # front IR at the bump range
    assert planner.decide().reward == -3.0


@pytest.fixture
def graph(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as g:
        yield g


def test_planner_node_deploys_a_saved_table_and_publishes_its_choice(graph, tmp_path):
    table = tmp_path / 'q.json'
    learner = QLearner(4, 4)
    learner.q[:, LevelAction.FW] = 1.0
    save_q_table(table, learner)
    before = table.read_bytes()
    graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'deploy', 'q_table': str(table), 'decision_period': 0.5})
    probe = graph.node('probe')
    commands, states = [], []
    probe.create_subscription(String, '/aifi/' + topics.BEHAVIOUR_COMMAND,
                              lambda m: commands.append(m.data),
                              ros_qos.for_topic(topics.BEHAVIOUR_COMMAND))
    probe.create_subscription(UInt8, '/aifi/' + topics.COGNITIVE_STATE,
                              lambda m: states.append(m.data),
                              ros_qos.for_topic(topics.COGNITIVE_STATE))
    clock = probe.create_publisher(Clock, topics.CLOCK, ros_qos.for_topic(topics.CLOCK))
    t = 0.0
    for _ in range(40):  # drive simulated time by hand: 4 s, no IR, so open water
        t += 0.1
        clock.publish(Clock(clock=convert.stamp_to_time(t)))
        graph.spin_until(lambda: False, 0.02)
    assert commands and set(commands) == {'find_wall'} and set(states) == {0}
    assert table.read_bytes() == before  # deploy never writes


def test_planner_node_refuses_a_missing_or_corrupt_table_naming_it(ros_context, tmp_path):
    missing = tmp_path / 'none.json'
    with pytest.raises(FileNotFoundError, match='none.json'):
        PlannerNode(context=ros_context, parameter_overrides=[
            Parameter('mode', value='deploy'), Parameter('q_table', value=str(missing))])
    corrupt = tmp_path / 'bad.json'
    corrupt.write_text('{"format": "aifi-q-table", "q": [[1, 2')
    before = corrupt.read_bytes()
    for mode in ('deploy', 'learn'):
        with pytest.raises(QTableError, match='bad.json'):
            PlannerNode(context=ros_context, parameter_overrides=[
                Parameter('mode', value=mode), Parameter('q_table', value=str(corrupt))])
    assert corrupt.read_bytes() == before  # the user's file is left as it was


def test_planner_node_in_learn_mode_saves_its_table(ros_context, tmp_path):
    table = tmp_path / 'learned.json'
    node = PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('mode', value='learn'), Parameter('q_table', value=str(table))])
    # learned from scratch, the table starts at zero, as aifi learn-border's does
    assert (node.planner.learner.q == 0.0).all()
    node.planner.learner.q[0, 0] = 0.25
    node.destroy_node()
    learner, meta = load_q_table(table)
    assert learner.q[0, 0] == 0.25 and meta['decisions'] == 0


def test_planner_node_end_trip_forgets_saves_and_restarts_the_decisions(graph, tmp_path):
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    table = tmp_path / 'learned.json'
    node = graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'learn', 'q_table': str(table), 'decision_period': 1.0, 'save_every': 0,
        'initial_q': 0.5, 'ties': 'random'})
    assert node.planner.learner.ties == 'random' and (node.planner.learner.q == 0.5).all()
    probe = graph.node('probe')
    clock = probe.create_publisher(Clock, topics.CLOCK, ros_qos.for_topic(topics.CLOCK))
    now = [0.0]
    states, rewards = [], []
    # Each message stamped with the simulated time the node decided at (the probe may get
    # it a clock step later on a loaded machine).
    probe.create_subscription(UInt8, '/aifi/' + topics.COGNITIVE_STATE,
                              lambda m: states.append(round(node.last_decision_time, 6)),
                              ros_qos.for_topic(topics.COGNITIVE_STATE))
    probe.create_subscription(Float64, '/aifi/' + topics.COGNITIVE_REWARD,
                              lambda m: rewards.append(round(node.last_decision_time, 6)),
                              ros_qos.for_topic(topics.COGNITIVE_REWARD))
    client = probe.create_client(Trigger, '/aifi/' + topics.COGNITIVE_END_TRIP_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)

    def advance_to(t_end):
        while now[0] < t_end - 1e-9:  # simulated time by hand, 0.05 s steps, no IR
            now[0] = round(now[0] + 0.05, 6)
            clock.publish(Clock(clock=convert.stamp_to_time(now[0])))
            graph.spin_until(lambda: False, 0.02)

    advance_to(2.45)
    assert states == [1.0, 2.0] and rewards == [2.0] and not table.exists()
    answer = graph.spin_future(client.call_async(Trigger.Request()))
    assert answer.success, answer.message
    assert answer.message.startswith('trip started at t = 2.450 s, decision 3;')
    assert str(table) in answer.message
    _, meta = load_q_table(table)
    assert meta['decisions'] == 2           # saved before the new trip's first decision
    advance_to(4.6)
    # The first decision at once, with no reward (the previous step is forgotten), then
    # one every second from the trip's start, not on the old phase (3.0, 4.0).
    assert states == [1.0, 2.0, 2.45, 3.45, 4.45]
    assert rewards == [2.0, 3.45, 4.45]


def test_planner_node_save_writes_the_table_and_takes_no_decision(graph, tmp_path):
    from std_srvs.srv import Trigger
    table = tmp_path / 'learned.json'
    node = graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'learn', 'q_table': str(table), 'save_every': 0})
    node.planner.learner.q[1, 2] = 0.75
    probe = graph.node('probe')
    client = probe.create_client(Trigger, '/aifi/' + topics.COGNITIVE_SAVE_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    decisions = node.decisions
    answer = graph.spin_future(client.call_async(Trigger.Request()))
    assert answer.success and answer.message == f'table saved to {table}'
    assert node.decisions == decisions
    learner, _ = load_q_table(table)
    assert learner.q[1, 2] == 0.75
    # Unwritable (a folder where the file should be): refused by name, nothing decided.
    table.unlink()
    table.mkdir()
    answer = graph.spin_future(client.call_async(Trigger.Request()))
    assert not answer.success and 'could not be saved' in answer.message
    assert node.decisions == decisions
    table.rmdir()   # (the node saves again when it is destroyed)


def test_planner_node_end_trip_in_deploy_mode_never_writes(graph, tmp_path):
    from std_srvs.srv import Trigger
    table = tmp_path / 'q.json'
    save_q_table(table, QLearner(4, 4))
    before = table.read_bytes()
    graph.add(PlannerNode, namespace='aifi', parameters={'mode': 'deploy', 'q_table': str(table)})
    probe = graph.node('probe')
    client = probe.create_client(Trigger, '/aifi/' + topics.COGNITIVE_END_TRIP_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    answer = graph.spin_future(client.call_async(Trigger.Request()))
    assert answer.success and 'not saved (deploy mode)' in answer.message
    assert table.read_bytes() == before
