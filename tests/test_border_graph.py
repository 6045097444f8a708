"""The whole node graph on the tank border task (issue 4): sim_node, swim_pattern_node,
behaviour_node and planner_node in one executor, simulated time, lockstep, fixed seed,
the planner deployed on the Q-table shipped in aifi_cognitive/data, which the
planner's learn mode produced with ``aifi learn-border --trips 300 --seed 0``."""

import math
from importlib import resources

import pytest
from std_msgs.msg import String, UInt8

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_cognitive.q_learning import load_q_table
from aifi_learning.evaluation import border_lap
from aifi_learning.launch_composed import ComposedGraph
from aifi_msgs_py import ros_qos, topics
from aifi_sim.tank import DEFAULT_TANK_FILE, load_tank
from swim_graph import SwimGraph

SHIPPED_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'
OBSTACLE_TANK = DEFAULT_TANK_FILE.with_name('border_obstacle.yaml')


def test_the_shipped_table_says_how_it_was_made_and_follows_walls_at_range():
    learner, meta = load_q_table(SHIPPED_TABLE, expect_shape=(4, 4))
    assert meta['command'] == 'aifi learn-border --trips 300 --seed 0' and meta['trips'] == 300
    assert learner.greedy(3) == 1  # FLW with the wall on the right at the appointed distance


@pytest.mark.ros
def test_deployed_graph_finds_the_wall_and_follows_it_with_the_wall_on_the_right(ros_domain_id):
    """What the deployed graph does today (issue 4's bump-free lap is still open): it
    leaves open water, finds a wall, puts it on its right and follows it, and the
    camera sees it go counter-clockwise round the tank. Bumps and laps are reported."""
    tank = load_tank(OBSTACLE_TANK)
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
        fish.run_for(120.0)
    assert states[0][1] == 0                          # starts in open water
    found = next(t for t, s in states if s == 3)      # wall found, on the right, in range
    assert 'follow_wall' in commands
    after = [s for t, s in states if t >= found]
    assert sum(s in (2, 3) for s in after) > 0.6 * len(after)   # mostly wall on the right
    turned = sum(math.remainder(b.yaw - a.yaw, 2 * math.pi)
                 for a, b in zip(fish.odometry, fish.odometry[1:]) if a.stamp >= found)
    assert turned > math.pi                           # counter-clockwise: wall on the right
    lap = border_lap(fish.odometry, tank, since=found)
    print(f'wall found after {found:.1f} s; lap {lap if lap is None else round(lap, 1)} s; '
          f'{fish.sim.sim.bumps("aifi")} bumps, {fish.sim.sim.fin_touches("aifi")} fin touches')


@pytest.mark.ros
def test_changing_the_appointed_distance_through_ros_moves_the_fish(ros_domain_id, tmp_path):
    from rcl_interfaces.srv import SetParameters
    from rostest_utils import double_parameter
    tank_file = tmp_path / 'long.yaml'
    tank_file.write_text('tank: {length: 8.0, width: 2.0, depth: 1.0}\n')
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish = SwimGraph(graph, start=(0.5, 0.26, 0.0, 0.5), seed=3,
                         sim_parameters={'tank_file': str(tank_file)})
        graph.add(BehaviourNode, namespace='aifi',
                  parameters={'initial_behaviour': 'follow_wall'})
        fish.run_for(15.0)
        near = [o.y for o in fish.odometry if o.stamp > 7.0]
        client = fish.probe.create_client(SetParameters, '/aifi/behaviour_node/set_parameters')
        assert client.wait_for_service(timeout_sec=5.0)
        result = graph.spin_future(client.call_async(SetParameters.Request(
            parameters=[double_parameter('follow_wall.appointed_distance', 0.30)])))
        assert result.results[0].successful
        fish.run_for(15.0)
        far = [o.y for o in fish.odometry if o.stamp > fish.odometry[-1].stamp - 6.0]
    assert sum(far) / len(far) - sum(near) / len(near) > 0.06
