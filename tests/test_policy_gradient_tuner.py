"""The policy-gradient tuner as a ROS client (issue 5): it reconfigures swim_pattern_node
through set_parameters_atomically, resets the simulator, commands the pattern and measures
it (the turn from the compass; the cruise speed from the overhead camera, its speed per watt
from the servo currents), in-process here through a composed graph."""

import pytest

from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_learning.algorithms.policy_gradient import PolicyGradientLearner
from aifi_learning.ros_clients.swim_trial_client import (SwimTrialClient, TrialError,
                                                         SwimTrialClient as TurnTrialClient)
from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
BOUNDS, theta_of = OBJECTIVES['sharp_turn'].bounds, OBJECTIVES['sharp_turn'].theta_of
from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
from aifi_learning.harness.swim_trials import run_pattern_trial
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


def test_a_trial_whose_parameter_answers_are_lost_runs_on_their_resends(tuner):
    """Fast DDS can drop a service's answer (aifi_msgs_py.ros.calls): the trial's parameter
    sets are sent again, and the trial measures what it measures with every answer heard."""
    from rostest_utils import LosesFirstAnswers
    client, _ = tuner
    theta = theta_of(default_params()['sharp_turn'])
    seed = client.next_seed
    heard = client.run_trial(theta)
    client.next_seed = seed           # the same run again, its seed included
    pair = client.pairs[0]
    pair.swim_params = swim_lossy = LosesFirstAnswers(pair.swim_params)
    pair.sim_params = sim_lossy = LosesFirstAnswers(pair.sim_params)
    assert client.run_trial(theta) == heard
    assert swim_lossy.sent >= 2 and sim_lossy.sent >= 2 and client.interruptions == 0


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


@pytest.fixture
def cruise_tuner(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        graph.add(SimNode, namespace='aifi', parameters={'lockstep': True, 'seed': 3})
        swim = graph.add(SwimPatternNode, namespace='aifi')
        made = []

        def make(objective):
            client = SwimTrialClient(graph.node(f'tuner_{len(made)}'), graph.executor,
                                     objective=objective)
            client.wait_until_ready()
            made.append(client)
            return client
        yield make, swim


def test_a_cruise_trial_through_ros_measures_the_speed_the_core_measures(cruise_tuner):
    """The cruise run through ROS is the in-process run with the same seed: the same start
    tick (held from the reset to the acknowledgement), the same 30 s on simulated time, the
    same samples. What is left differs in the last bits: the stamps are absolute simulated
    times (the run starts at t0 > 0 through ROS, at 0 in-process) and the battery voltage
    crosses as a float32 (sensor_msgs/BatteryState), so 1e-9 for the speed, 1e-6 relative
    for the speed per watt."""
    make, swim = cruise_tuner
    speed = OBJECTIVES['cruise_speed']
    client = make('cruise_speed')
    theta = speed.theta0()
    measured = client.run_trial(theta, seed=5)
    assert measured == pytest.approx(speed.run_in_process(theta, 5), abs=1e-9)
    assert 0.2 < measured < 0.35       # the hand-tuned cruise, about 0.28 m/s steady
    faster = [2.2, 0.65, 2.5, 3.0]          # set through the parameter service, swims faster
    assert client.run_trial(faster, seed=6) > measured + 0.1
    assert swim.get_parameter('cruise.frequency').value == 2.2
    assert client.pairs[0].active[-1] == 'stop'       # the fish stopped after its run
    efficiency = make('efficiency')
    value = efficiency.run_trial(theta, seed=5)
    assert value == pytest.approx(OBJECTIVES['efficiency'].run_in_process(theta, 5), rel=1e-6)


def test_a_cruise_run_that_lost_a_camera_sample_is_repeated(cruise_tuner, monkeypatch):
    from aifi_learning.ros_clients import fish_pair as tuner_module
    make, _ = cruise_tuner
    client = make('cruise_speed')
    theta = OBJECTIVES['cruise_speed'].theta0()
    straight = client.run_trial(theta, seed=5)
    original = tuner_module.FishPair._on_sample
    dropped = []

    def lossy(samples, read, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        pair = client.pairs[0]
        if not dropped and samples is pair.streams['ground_truth/odom'] and \
                pair.t0 is not None and stamp > pair.t0 + client.objective.settle + 2.0:
            dropped.append(stamp)            # lost on the way, once
            return
        original(samples, read, msg)
    monkeypatch.setattr(tuner_module.FishPair, '_on_sample', staticmethod(lossy))
    # a fresh pair, subscribed through the patched callback
    client.pairs = [tuner_module.FishPair(client.node, '/aifi', client.objective)]
    again = client.run_trial(theta, seed=5)
    assert dropped and client.interruptions == 1
    assert again == pytest.approx(straight, abs=1e-9)
