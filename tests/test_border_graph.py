"""The whole node graph on the tank border task (issue 4): sim_node, swim_pattern_node,
behaviour_node and planner_node in one executor, simulated time, lockstep, fixed seed,
the planner deployed on the Q-table shipped in aifi_cognitive/data (learned by
``aifi learn-border --trips 300 --seed 0``)."""

import math
from importlib import resources

import pytest
from std_msgs.msg import String, UInt8

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_learning.launch_composed import ComposedGraph
from aifi_msgs_py import ros_qos, topics
from aifi_msgs_py.angles import heading_change
from aifi_sim.tank import DEFAULT_TANK_FILE
from swim_graph import SwimGraph

SHIPPED_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'


@pytest.mark.ros
def test_deployed_graph_finds_the_wall_and_follows_it_with_the_wall_on_the_right(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish = SwimGraph(graph, start=(1.5, 1.0, -1.2, 0.5), seed=3, sim_parameters={
            'tank_file': str(DEFAULT_TANK_FILE.with_name('border_obstacle.yaml'))})
        graph.add(BehaviourNode, namespace='aifi')
        graph.add(PlannerNode, namespace='aifi', parameters={
            'mode': 'deploy', 'q_table': str(SHIPPED_TABLE)})
        commands, states = [], []
        fish.probe.create_subscription(String, '/aifi/' + topics.BEHAVIOUR_COMMAND,
                                       lambda m: commands.append(m.data),
                                       ros_qos.for_topic(topics.BEHAVIOUR_COMMAND))
        fish.probe.create_subscription(UInt8, '/aifi/' + topics.COGNITIVE_STATE,
                                       lambda m: states.append(m.data),
                                       ros_qos.for_topic(topics.COGNITIVE_STATE))
        fish.run_for(60.0)
    assert states[0] == 0                      # it starts in open water ...
    assert 3 in states                         # ... finds a wall, gets it on the right ...
    assert 'follow_wall' in commands           # ... and follows it
    at_wall = states.index(3)
    assert states[at_wall:].count(3) > 0.5 * len(states[at_wall:])
    turned = heading_change([o.yaw for o in fish.odometry])
    assert turned > math.pi                    # counter-clockwise round the tank: wall on the right
    bumps = fish.sim.sim.bumps('aifi')
    print(f'60 s deployed: {bumps} bumps, {fish.sim.sim.fin_touches("aifi")} fin touches, '
          f'turned {math.degrees(turned):.0f} deg')
