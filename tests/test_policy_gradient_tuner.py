"""The policy-gradient tuner as a ROS client (issue 5, first part): it reconfigures
swim_pattern_node through set_parameters_atomically, resets the simulator, commands the
turn and measures it from the compass, in-process here through a composed graph."""

import pytest

from aifi_learning.launch_composed import ComposedGraph
from aifi_learning.policy_gradient import PolicyGradientLearner
from aifi_learning.policy_gradient_tuner import TrialError, TurnTrialClient
from aifi_learning.sharp_turn_learning import BOUNDS, theta_of
from aifi_learning.trials import run_pattern_trial
from aifi_sim.sim_node import SimNode
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.swim_pattern_node import SwimPatternNode

pytestmark = pytest.mark.ros


@pytest.fixture
def tuner(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        graph.add(SimNode, namespace='aifi', parameters={'lockstep': True, 'seed': 3})
        swim = graph.add(SwimPatternNode, namespace='aifi')
        client = TurnTrialClient(graph.node('tuner'), graph.executor)
        client.wait_until_ready()
        yield client, swim


def test_a_trial_through_ros_measures_the_turn_the_core_measures(tuner):
    client, swim = tuner
    theta = theta_of(default_params()['sharp_turn'])
    angle = client.run_trial(theta)
    core = run_pattern_trial('sharp_turn_left', seed=3)
    assert angle == pytest.approx(core.turn_deg, abs=4.0)
    # a bigger bend, set through the parameter service, turns further
    bigger = list(theta)
    bigger[2], bigger[6] = 1.0, 1.2  # bend_3, bend_duration
    assert client.run_trial(bigger) > angle + 5.0
    assert swim.get_parameter('sharp_turn.bend_duration').value == 1.2


def test_a_refused_parameter_set_is_an_error_and_changes_nothing(tuner):
    client, swim = tuner
    theta = theta_of(default_params()['sharp_turn'])
    theta[0] = 5.0  # beyond the joint stop
    with pytest.raises(TrialError, match='refused'):
        client.run_trial(theta)
    assert swim.get_parameter('sharp_turn.bend_1').value == default_params()['sharp_turn'].bend_1


def test_two_episodes_of_algorithm_6_1_through_ros(tuner):
    client, _ = tuner
    theta0 = theta_of(default_params()['sharp_turn'])
    learner = PolicyGradientLearner(client.run_trial, theta0, [lo for lo, _ in BOUNDS],
                                    [hi for _, hi in BOUNDS], trials=4, repeats=1,
                                    max_episodes=2, seed=1, evaluate=client.evaluate)
    history = learner.run()
    assert len(history.payoffs) == 2 and all(30 < p < 90 for p in history.payoffs)
