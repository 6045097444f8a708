"""The whole node graph on the tank border task (issue 4): sim_node, swim_pattern_node,
behaviour_node and planner_node in one executor, simulated time, lockstep, fixed seed,
the planner deployed on the Q-table shipped in aifi_cognitive/data, which the
planner's learn mode produced with ``aifi learn-border --trips 300 --seed 0``."""

import math
from importlib import resources

import pytest
from nav_msgs.msg import Odometry
from std_msgs.msg import String, UInt8

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_cognitive.q_learning import load_q_table
from aifi_learning.experiments.scoring.evaluation import border_lap
from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py import topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_sim.tank import DEFAULT_TANK_FILE, load_tank
from swim_graph import SwimGraph, long_tank, set_double

SHIPPED_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'
OBSTACLE_TANK = DEFAULT_TANK_FILE.with_name('border_obstacle.yaml')


def test_the_shipped_table_says_how_it_was_made_and_follows_walls_at_range():
    learner, meta = load_q_table(SHIPPED_TABLE, expect_shape=(4, 4))
    assert meta['command'] == 'aifi learn-border --trips 300 --seed 0' and meta['trips'] == 300
    # Follow-wall wherever the wall is on the right (states 2 and 3 of Table 6.1).
    assert learner.greedy(2) == 1 and learner.greedy(3) == 1


@pytest.mark.ros
def test_deployed_graph_finds_the_wall_and_laps_the_border_without_a_bump(ros_domain_id):
    tank = load_tank(OBSTACLE_TANK)
    post = tank.static_obstacles[0]
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # Open water: the middle of the tank, every wall beyond the IR's 0.40 m.
        fish = SwimGraph(graph, start=(1.5, 1.0, -1.2, 0.5), seed=3,
                         sim_parameters={'tank_file': str(OBSTACLE_TANK)})
        graph.add(BehaviourNode, namespace='aifi')
        graph.add(PlannerNode, namespace='aifi', parameters={
            'mode': 'deploy', 'q_table': str(SHIPPED_TABLE)})
        commands, states = [], []
        fish.probe.create_subscription(String, '/aifi/' + topics.BEHAVIOUR_COMMAND,
                                       lambda m: commands.append(m.data),
                                       ros_qos.for_topic(topics.BEHAVIOUR_COMMAND))
        fish.probe.create_subscription(UInt8, '/aifi/' + topics.COGNITIVE_STATE,
                                       lambda m: states.append((fish.sim.sim.time, m.data)),
                                       ros_qos.for_topic(topics.COGNITIVE_STATE))
        bumps = []   # (t, bumps so far), sampled with every camera frame
        fish.probe.create_subscription(
            Odometry, '/aifi/' + topics.GROUND_TRUTH_ODOM,
            lambda m: bumps.append((fish.sim.sim.time, fish.sim.sim.bumps('aifi'))),
            ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        fish.run_for(110.0)
    assert states[0][1] == 0                          # starts in open water
    found = next(t for t, s in states if s == 3)      # wall found, on the right, in range
    assert 'follow_wall' in commands
    lap = border_lap(fish.odometry, tank, since=found)  # counter-clockwise: wall on the right
    assert lap is not None, 'no full lap of the border'
    # The lap (issue 4: "one lap ... no bump"); the run goes on into a second lap, where
    # a tail strike at an inside corner can happen (counted, reported below).
    assert max(b for t, b in bumps if t <= found + lap) == 0
    closest = min(math.hypot(o.x - post.x, o.y - post.y) for o in fish.odometry)
    assert closest > post.radius + 0.06               # passed the post by the wall, clear of it
    print(f'wall found after {found:.1f} s; one lap of the border in {lap:.1f} s of simulated '
          f'time (the real Aifi: 105 s); {fish.sim.sim.fin_touches("aifi")} fin touches; '
          f'{bumps[-1][1]} bumps in all 110 s')


def _deployed_with_trace(graph):
    """The deployed graph in the obstacle tank, from open water, on ``graph``; (its
    SwimGraph, the arbiter's own decisions as behaviour_node takes them)."""
    from aifi_learning.harness.in_process_fish import StackTrace
    fish = SwimGraph(graph, start=(1.5, 1.0, -1.2, 0.5), seed=3,
                     sim_parameters={'tank_file': str(OBSTACLE_TANK)})
    behaviour = graph.add(BehaviourNode, namespace='aifi')
    graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'deploy', 'q_table': str(SHIPPED_TABLE)})
    trace = StackTrace()
    behaviour.arbiter.observers.append(trace.decided)
    return fish, trace


@pytest.mark.ros
def test_behaviour_node_says_which_manoeuvre_the_reflex_runs(ros_domain_id):
    """``behaviour/manoeuvre`` carries the reflex's manoeuvre under way by name (``''`` for
    none) whenever it changes: the same sequence as the arbiter's own decisions, read off it
    by an observer. From open water the fish finds a wall, then turns at the corners of the
    wall it follows."""
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, trace = _deployed_with_trace(graph)
        said = []
        fish.probe.create_subscription(String, '/aifi/' + topics.BEHAVIOUR_MANOEUVRE,
                                       lambda m: said.append(m.data),
                                       ros_qos.for_topic(topics.BEHAVIOUR_MANOEUVRE))
        fish.run_for(30.0)

    def changes(names):
        return [m for i, m in enumerate(names) if i == 0 or m != names[i - 1]]
    heard, decided = changes(said), changes([m or '' for *_, m in trace.active])
    # (the last tick's message may still be on its way when the run stops)
    assert heard == decided[:len(heard)] and len(heard) >= len(decided) - 1, (heard, decided)
    assert 'corner turn' in heard and '' in heard


@pytest.mark.ros
def test_behaviour_node_reports_every_decision_stamped_with_its_time(ros_domain_id):
    """``behaviour/decision`` carries each of the arbiter's decisions, stamped with the
    simulated time it was taken: the same records as the arbiter's own observer, decision
    for decision, so what a bump followed can be told from the topic alone."""
    from diagnostic_msgs.msg import DiagnosticArray

    from aifi_msgs_py import convert
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, trace = _deployed_with_trace(graph)
        heard = []
        fish.probe.create_subscription(
            DiagnosticArray, '/aifi/' + topics.BEHAVIOUR_DECISION,
            lambda m: heard.append(convert.decision_from_msg(m)),
            ros_qos.for_topic(topics.BEHAVIOUR_DECISION))
        fish.run_for(20.0)
    records = [(d.stamp, d.active, d.tail, d.manoeuvre) for d in heard]
    # (the last tick's message may still be on its way when the run stops)
    assert len(records) >= len(trace.active) - 1 and len(records) > 150
    assert records == trace.active[:len(records)]
    stamps = [d.stamp for d in heard]
    assert all(b - a == pytest.approx(0.1) for a, b in zip(stamps, stamps[1:]))
    assert {d.active for d in heard} >= {'follow_wall', 'avoid_obstacle'}


@pytest.mark.ros
def test_changing_the_appointed_distance_through_ros_moves_the_fish(ros_domain_id, tmp_path):
    tank_file = long_tank(tmp_path)
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish = SwimGraph(graph, start=(0.5, 0.31, 0.0, 0.5), seed=3,
                         sim_parameters={'tank_file': str(tank_file)})
        graph.add(BehaviourNode, namespace='aifi',
                  parameters={'initial_behaviour': 'follow_wall'})
        fish.run_for(15.0)
        far = [o.y for o in fish.odometry if o.stamp > 7.0]
        result = set_double(graph, fish.probe, '/aifi/behaviour_node',
                            'follow_wall.appointed_distance', 0.15)
        assert result.successful, result.reason
        fish.run_for(25.0)
        near = [o.y for o in fish.odometry if o.stamp > fish.odometry[-1].stamp - 6.0]
    assert sum(far) / len(far) - sum(near) / len(near) > 0.06
