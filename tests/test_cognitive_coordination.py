"""The cognitive layer sets coordination parameters through the graph (issue 14 item 1).

planner_node sends its task's coordination parameters (``task.*``) to behaviour_node's
``set_parameters`` service at start-up and whenever they change, and logs each change;
behaviour_node, their one owner, checks and applies them; the fish follows. The whole
graph (sim_node, swim_pattern_node, behaviour_node, planner_node deployed on the shipped
table) in one executor, simulated time, lockstep, as test_border_graph.
"""

from importlib import resources

import pytest

from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_cognitive.planner_node import PlannerNode
from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py.coordination import APPOINTED_DISTANCE, DESIRED_DEPTH
from swim_graph import SwimGraph, long_tank, set_double

pytestmark = pytest.mark.ros

SHIPPED_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'


def _graph(graph, tmp_path, planner_parameters):
    fish = SwimGraph(graph, start=(0.5, 0.31, 0.0, 0.5), seed=3,
                     sim_parameters={'tank_file': str(long_tank(tmp_path))})
    behaviour = graph.add(BehaviourNode, namespace='aifi',
                          parameters={'initial_behaviour': 'follow_wall'})
    planner = graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'deploy', 'q_table': str(SHIPPED_TABLE), **planner_parameters})
    return fish, behaviour, planner


def _mean(values):
    return sum(values) / len(values)


def test_the_planners_task_depth_is_set_on_keep_level_and_the_fish_goes_there(
        ros_domain_id, tmp_path):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, behaviour, planner = _graph(graph, tmp_path, {'task.desired_depth': 0.3})
        fish.run_for(40.0)
        assert behaviour.arbiter.params['keep_level'].desired_depth == 0.3
        assert planner.coordinator.changes == [(DESIRED_DEPTH, 0.3, 'task set-up', True)]
        late = [o.depth for o in fish.odometry if o.stamp > 30.0]
    assert _mean(late) == pytest.approx(0.3, abs=0.05)     # from the start's 0.5 m


def test_a_changed_task_distance_reaches_follow_wall_and_the_fish_closes_on_the_wall(
        ros_domain_id, tmp_path):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, behaviour, planner = _graph(graph, tmp_path, {})
        fish.run_for(15.0)
        assert planner.coordinator.changes == []    # task.* 0: the behaviour layer's own
        far = [o.y for o in fish.odometry if o.stamp > 7.0]
        # as `ros2 param set /aifi/planner_node task.appointed_distance 0.15` does
        result = set_double(graph, fish.probe, '/aifi/planner_node', 'task.appointed_distance', 0.15)
        assert result.successful, result.reason
        fish.run_for(25.0)
        assert behaviour.arbiter.params['follow_wall'].appointed_distance == 0.15
        assert planner.coordinator.changes == [(APPOINTED_DISTANCE, 0.15, 'task set-up', True)]
        # the planner's own events follow the owner's new value (bv2)
        assert planner.planner.events.config.appointed_distance == 0.15
        near = [o.y for o in fish.odometry if o.stamp > fish.odometry[-1].stamp - 6.0]
    assert _mean(far) - _mean(near) > 0.06


def test_a_task_value_the_behaviour_layer_refuses_is_logged_and_changes_nothing(
        ros_domain_id, tmp_path):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # 0.05 m is inside the planner's [0, 0.35] but below follow-wall's least 0.08 m
        fish, behaviour, planner = _graph(graph, tmp_path, {'task.appointed_distance': 0.05})
        fish.run_for(2.0)
        assert graph.spin_until(lambda: planner.coordinator.changes, timeout_sec=10.0)
        ((name, value, why, outcome),) = planner.coordinator.changes
        assert (name, value) == (APPOINTED_DISTANCE, 0.05)
        assert outcome is not True and 'appointed_distance' in outcome
        assert behaviour.arbiter.params['follow_wall'].appointed_distance != 0.05
