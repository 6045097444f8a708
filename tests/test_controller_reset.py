"""The controllers start afresh at a trip's start: ``Arbiter.reset`` in-process, and the
``~/reset`` services of behaviour_node and swim_pattern_node through the graph, which the
border trainer calls before each trip (the trip-by-trip agreement of the two paths is
tests/test_border_ros.py)."""

import pytest
from rclpy.parameter import Parameter

from aifi_behaviours.arbiter import Arbiter, default_params
from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_msgs_py import topics
from aifi_msgs_py.enums import Behaviour as B
from aifi_msgs_py.enums import SwimPattern as P
from aifi_msgs_py.ros.runtime import make_executor
from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
from rostest_utils import spin_until

TIMEOUT = 10.0


def _corner_approach(arbiter, t0=0.0):
    """Follow a wall on the right, then meet a wall ahead: readings every 0.1 s, a
    decision each; returns the decisions' tail patterns."""
    tails = []
    for i in range(8):
        t = t0 + 0.1 * i
        arbiter.perception.add_ir('right', t, 0.25)
        arbiter.perception.add_ir('left', t, 0.4)
        arbiter.perception.add_ir('front', t, 0.4 if i < 4 else 0.3)
        arbiter.perception.add_imu(t, 0.0)
        tails.append(arbiter.decide(t).tail)
    return tails


def test_a_reset_arbiter_decides_as_a_new_one_and_keeps_its_parameters_and_behaviour():
    params = default_params()
    params['follow_wall'] = type(params['follow_wall'])(appointed_distance=0.2)
    arbiter = Arbiter(params, seed=1)
    arbiter.select('follow_wall')
    first = _corner_approach(arbiter)
    assert P.CRUISE_TURN_LEFT in first and arbiter.avoid.busy   # the turn is under way

    arbiter.reset(seed=1)
    assert not arbiter.avoid.busy
    assert arbiter.perception.last_ir_time is None and arbiter.perception.yaw is None
    assert arbiter.selected is B.FOLLOW_WALL
    assert arbiter.params['follow_wall'].appointed_distance == 0.2
    new = Arbiter(params, seed=1)
    new.select('follow_wall')
    # Later readings, stamped on: the reset one decides exactly as the new one does.
    assert _corner_approach(arbiter, t0=10.0) == _corner_approach(new, t0=10.0) == first


@pytest.mark.ros
def test_the_controller_nodes_reset_on_request_and_keep_their_parameters(ros_context):
    from std_srvs.srv import Trigger
    import rclpy

    ns = '/reset_a'
    executor = make_executor('events', context=ros_context)
    behaviour = BehaviourNode(context=ros_context, namespace=ns, parameter_overrides=[
        Parameter('initial_behaviour', value='follow_wall'),
        Parameter('follow_wall.appointed_distance', value=0.2)])
    swim = SwimPatternNode(context=ros_context, namespace=ns)
    probe = rclpy.create_node('reset_probe', namespace=ns, context=ros_context)
    nodes = [behaviour, swim, probe]
    for node in nodes:
        executor.add_node(node)
    try:
        _corner_approach(behaviour.arbiter)
        assert behaviour.arbiter.avoid.busy
        swim.generator.command('cruise_turn_left', 0.0)
        assert swim.generator.tail is P.CRUISE_TURN_LEFT
        for name, node in ((topics.BEHAVIOUR_RESET_SERVICE, behaviour),
                           (topics.SWIM_PATTERN_RESET_SERVICE, swim)):
            client = probe.create_client(Trigger, f'{ns}/{name}')
            assert spin_until(executor, client.service_is_ready, TIMEOUT), name
            future = client.call_async(Trigger.Request())
            assert spin_until(executor, future.done, TIMEOUT), name
            assert future.result().success, future.result().message
        assert not behaviour.arbiter.avoid.busy
        assert behaviour.arbiter.perception.last_ir_time is None
        assert behaviour.arbiter.selected is B.FOLLOW_WALL
        assert behaviour.arbiter.params['follow_wall'].appointed_distance == 0.2
        assert swim.generator.tail is P.STOP
        assert swim.get_parameter('cruise.frequency').value == \
            swim.generator.params['cruise'].frequency
    finally:
        for node in reversed(nodes):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


@pytest.mark.ros
def test_a_new_wander_seed_starts_at_the_next_reset(ros_context):
    """behaviour_node's ``seed`` may be set while it runs (the border trainer sets each
    trip's): the wander under way keeps its stream, and the reset starts the new one, as
    a new arbiter seeded so would."""
    from aifi_behaviours.behaviours import Wander

    behaviour = BehaviourNode(context=ros_context, namespace='/reset_b',
                              parameter_overrides=[Parameter('seed', value=3)])
    try:
        before = behaviour.arbiter.wander.rng.getstate()
        result = behaviour.set_parameters([Parameter('seed', value=11)])[0]
        assert result.successful, result.reason
        assert behaviour.arbiter.wander.rng.getstate() == before   # not until the reset
        from std_srvs.srv import Trigger
        answer = behaviour._on_reset(Trigger.Request(), Trigger.Response())
        assert answer.success and 'wander seed 11' in answer.message
        assert behaviour.arbiter.wander.rng.getstate() == Wander(11).rng.getstate()
        assert behaviour.arbiter.wander.rng.getstate() != Wander(3).rng.getstate()
    finally:
        behaviour.destroy_node()
