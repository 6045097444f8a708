"""policy_gradient_tuner: Algorithm 6.1 as a ROS client of the swim-pattern layer.

For every trial run it does what a person with ``ros2 param`` and
``ros2 service`` would do, through the standard interfaces only:

1. ``set_parameters_atomically`` on ``<ns>/swim_pattern_node`` with the
   eight ``sharp_turn.*`` values of the trial (refused sets are errors);
2. a fresh ``seed`` on ``<ns>/sim_node`` (so the compass noise differs from
   run to run, as on the real fish) and ``<ns>/reset`` (std_srvs/Trigger):
   the fish back at its start, at rest;
3. ``sharp_turn_left`` on ``<ns>/swim_pattern/command``;
4. it waits for ``<ns>/swim_pattern/done`` on simulated time and measures
   the payoff as the chapter did: the final turning angle from the head
   compass (``<ns>/imu`` yaw), :func:`aifi_swim_patterns.payoff.turning_angle`.

Because it only talks ROS, the pair (sim_node + swim_pattern_node) it
drives can run in this process, in others, or on other machines of the
same ROS domain. This module holds :class:`TurnTrialClient` (the trial
protocol over a node and an executor); the learner is
:class:`aifi_learning.policy_gradient.PolicyGradientLearner`.
"""

import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, ros_qos, topics
from aifi_swim_patterns import payoff
from aifi_learning.sharp_turn_learning import NAMES


class TrialError(RuntimeError):
    """A trial that could not be run (a refused parameter set, no answer in time)."""


class TurnTrialClient:
    """Runs sharp-turn trials on the fish under ``namespace`` through ROS interfaces."""

    def __init__(self, node, executor, namespace='/aifi', timeout=30.0, seed=0):
        ns = namespace.rstrip('/') + '/'
        self.node, self.executor, self.timeout = node, executor, timeout
        self.next_seed = seed * 1_000_003
        self.sim_params = node.create_client(
            SetParametersAtomically, ns + 'sim_node/set_parameters_atomically')
        self.set_params = node.create_client(
            SetParametersAtomically, ns + 'swim_pattern_node/set_parameters_atomically')
        self.reset = node.create_client(Trigger, ns + topics.RESET_SERVICE)
        self.command = node.create_publisher(String, ns + topics.SWIM_PATTERN_COMMAND,
                                             ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        self.yaws, self.done = [], []
        self._recording = False
        node.create_subscription(Imu, ns + topics.IMU, self._on_imu, ros_qos.for_topic(topics.IMU))
        node.create_subscription(String, ns + topics.SWIM_PATTERN_DONE,
                                 lambda m: self.done.append(m.data),
                                 ros_qos.for_topic(topics.SWIM_PATTERN_DONE))

    def _on_imu(self, msg):
        if self._recording:
            self.yaws.append(convert.imu_from_msg(msg).yaw)

    def _call(self, client, request, what):
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise TrialError(f'{what}: {client.srv_name} is not available')
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done():
            raise TrialError(f'{what}: no answer from {client.srv_name} in {self.timeout} s')
        return future.result()

    def wait_until_ready(self):
        """Spin until the swim-pattern node listens to our commands."""
        deadline = time.monotonic() + self.timeout
        while self.command.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise TrialError('no swim_pattern_node subscribes to swim_pattern/command')
            self.executor.spin_once(timeout_sec=0.05)

    def run_trial(self, theta):
        """One run of ``theta`` (the eight sharp_turn values): the final turning angle (deg)."""
        parameters = [ParameterMsg(name=f'sharp_turn.{name}', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))
            for name, value in zip(NAMES, theta)]
        result = self._call(self.set_params, SetParametersAtomically.Request(
            parameters=parameters), 'set sharp_turn parameters').result
        if not result.successful:
            raise TrialError(f'swim_pattern_node refused {list(theta)}: {result.reason}')
        self.next_seed += 1
        seeded = self._call(self.sim_params, SetParametersAtomically.Request(parameters=[
            ParameterMsg(name='seed', value=ParameterValue(
                type=ParameterType.PARAMETER_INTEGER, integer_value=self.next_seed % 2**31))]),
            'seed the simulator').result
        if not seeded.successful:
            raise TrialError(f'sim_node refused a new seed: {seeded.reason}')
        reset = self._call(self.reset, Trigger.Request(), 'reset the simulator')
        if not reset.success:
            raise TrialError(f'reset refused: {reset.message}')
        self.yaws.clear()
        self.done.clear()
        self._recording = True
        self.command.publish(String(data='sharp_turn_left'))
        deadline = time.monotonic() + self.timeout
        while not self.done:
            if time.monotonic() > deadline:
                self._recording = False
                raise TrialError(f'no swim_pattern/done within {self.timeout} s of wall time')
            self.executor.spin_once(timeout_sec=0.05)
        self._recording = False
        return payoff.turning_angle(self.yaws, side=-1.0)

    def evaluate(self, thetas):
        """A batch, one after the other (the learner's ``evaluate``)."""
        return [self.run_trial(theta) for theta in thetas]


def tune_via_ros(client, episodes=50, trials=30, repeats=3, seed=0, log=print):
    """Algorithm 6.1 over ``client`` (a :class:`TurnTrialClient`); returns (learner, history, s)."""
    from aifi_learning.policy_gradient import PolicyGradientLearner
    from aifi_learning.sharp_turn_learning import BOUNDS, theta_of
    from aifi_swim_patterns.generator import default_params
    learner = PolicyGradientLearner(
        client.run_trial, theta_of(default_params()['sharp_turn']), [lo for lo, _ in BOUNDS],
        [hi for _, hi in BOUNDS], trials=trials, repeats=repeats, max_episodes=episodes,
        seed=seed, evaluate=client.evaluate)
    started = time.perf_counter()

    def progress(lrn, payoff_value):
        t = len(lrn.history.payoffs)
        elapsed = time.perf_counter() - started
        log(f'episode {t}/{episodes}: turning angle {payoff_value:.1f} deg, '
            f'ETA {elapsed / t * (episodes - t):.0f} s')
    history = learner.run(on_episode=progress)
    return learner, history, time.perf_counter() - started


def main(argv=None):
    """The ``policy_gradient_tuner`` executable: tune the fish under ``--namespace``."""
    import argparse
    import json
    import sys
    from pathlib import Path

    import rclpy
    from aifi_msgs_py.env import confine_dds
    from aifi_msgs_py.files import atomic_write
    from aifi_msgs_py.ros_runtime import make_executor

    argv = list(sys.argv if argv is None else argv)
    ours = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(prog='policy_gradient_tuner', description=__doc__.split('\n')[0])
    parser.add_argument('--namespace', default='/aifi', help='fish to tune (default /aifi)')
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--trials', type=int, default=30)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--out', default='runs/sharp_turn_ros/sharp_turn_learning.json')
    options = parser.parse_args(ours)
    confine_dds()
    rclpy.init(args=argv)
    node = rclpy.create_node('policy_gradient_tuner')
    executor = make_executor('events')
    executor.add_node(node)
    try:
        client = TurnTrialClient(node, executor, options.namespace)
        client.wait_until_ready()
        _, history, wall = tune_via_ros(client, options.episodes, options.trials, options.repeats,
                                        options.seed, log=node.get_logger().info)
        atomic_write(Path(options.out), json.dumps({'wall_s': wall, **history.to_dict()}) + '\n')
        node.get_logger().info(f'{history.payoffs[0]:.1f} -> {history.payoffs[-1]:.1f} deg in '
                               f'{len(history.payoffs)} episodes, {wall:.0f} s; wrote {options.out}')
        return 0
    except TrialError as exc:
        node.get_logger().error(str(exc))
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
