"""One simulated fish as the policy-gradient tuner sees it: a sim_node + swim_pattern_node pair.

:class:`FishPair` holds the tuner's service clients, command publisher and
subscriptions for the pair under one namespace, the samples of the run in
progress (compass; for the cruise the camera track, servo currents and
battery voltage, all stamped with simulated time) and the checks on them:
the measuring window, lost samples, whether the run is fully measured.
The trial protocol that drives it is :mod:`aifi_learning.ros_clients.swim_trial_client`.
"""

import functools
import time

from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_learning.experiments.training.swim_objectives import DEFAULT_OBJECTIVE, get_objective
from aifi_learning.harness.swim_trials import RunSamples

IMU_QUEUE = 2000           # compass samples the subscription holds (40 s of simulated time)


def _stamp(msg):
    stamp = msg.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9


def _lost(stamps, begin, what):
    """Why ``stamps`` (a window starting at ``begin``) are incomplete, or None if whole."""
    if len(stamps) < 2:
        return f'{len(stamps)} {what} sample(s) arrived'
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    period = gaps[len(gaps) // 2]
    if stamps[0] - begin > 1.5 * period or gaps[-1] > 1.5 * period:
        return (f'{what} samples were lost on the way (the largest gap is '
                f'{gaps[-1]:.3f} s, the sampling period {period:.3f} s)')
    return None


# The readings a cruise payoff is measured from: topic -> (message type, value of a message).
_CRUISE_STREAMS = {
    topics.GROUND_TRUTH_ODOM: (Odometry, lambda m: (m.pose.pose.position.x,
                                                    m.pose.pose.position.y)),
    topics.JOINT_STATES: (JointState, lambda m: convert.joints_from_msg(m).currents),
    topics.BATTERY: (BatteryState, lambda m: m.voltage),
}
_STREAM_WHAT = {topics.GROUND_TRUTH_ODOM: 'camera', topics.JOINT_STATES: 'servo current',
                topics.BATTERY: 'battery voltage'}


def normalise_namespace(namespace):
    return '/' + namespace.strip('/')


class FishPair:
    """The clients, publisher and subscriptions for the pair under one namespace, the
    samples of its run, and where that run is (the step :class:`SwimTrialClient` polls)."""

    def __init__(self, node, namespace, objective=DEFAULT_OBJECTIVE):
        self.objective = get_objective(objective)
        self.namespace = normalise_namespace(namespace)
        ns = self.namespace.rstrip('/') + '/'
        self.swim_params = node.create_client(
            SetParametersAtomically, ns + 'swim_pattern_node/set_parameters_atomically')
        self.swim_get = node.create_client(GetParameters, ns + 'swim_pattern_node/get_parameters')
        self.sim_params = node.create_client(
            SetParametersAtomically, ns + 'sim_node/set_parameters_atomically')
        self.reset = node.create_client(Trigger, ns + topics.RESET_SERVICE)
        self.command = node.create_publisher(String, ns + topics.SWIM_PATTERN_COMMAND,
                                             ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        self.samples, self.done, self.active = [], [], []
        self.last_sample_at = 0.0
        # A deep queue: the world runs as fast as the pair can go, and a tuner that falls
        # behind for a moment must not lose the compass samples the payoff is read from.
        imu_qos = ros_qos.for_topic(topics.IMU)
        imu_qos.depth = IMU_QUEUE
        node.create_subscription(Imu, ns + topics.IMU, self._on_imu, imu_qos)
        node.create_subscription(String, ns + topics.SWIM_PATTERN_DONE,
                                 lambda m: self.done.append(m.data),
                                 ros_qos.for_topic(topics.SWIM_PATTERN_DONE))
        node.create_subscription(String, ns + topics.SWIM_PATTERN_ACTIVE,
                                 lambda m: self.active.append(m.data),
                                 ros_qos.for_topic(topics.SWIM_PATTERN_ACTIVE))
        # The cruise's camera track, servo currents and battery voltage: (stamp, value).
        self.streams = {}
        if self.objective.measure != 'turn':
            for topic, (msg_type, read) in _CRUISE_STREAMS.items():
                qos = ros_qos.for_topic(topic)
                qos.depth = IMU_QUEUE
                samples = self.streams[topic] = []
                node.create_subscription(msg_type, ns + topic,
                                         functools.partial(self._on_sample, samples, read), qos)
        self.run = None           # the _Run in progress
        self.handler = None       # the step the run is at: a SwimTrialClient step handler
        self.client = self.call = None   # the service a step waits on, and its ResentCall
        self.step_started = 0.0
        self.fresh = True         # not yet (or no longer) known to be idle and unpaused
        self.settle_time = self.dt = None   # the swim node's generator.turn_settle_time, tick
        self.t0 = self.t_end = None
        self.after_stop = None    # what follows a stop: a step, or None (the run is done)
        self.stopped_at = None    # compass stamp when the stop was acknowledged
        self.value = None         # the payoff of a run that is stopping
        self.down_since = None    # wall time of the fault that took it down; None when up
        self.retry_at = 0.0
        self.reminded_at = 0.0

    def _on_imu(self, msg):
        stamp = msg.header.stamp
        self.last_sample_at = time.monotonic()
        self.samples.append((stamp.sec + stamp.nanosec * 1e-9, convert.imu_from_msg(msg).yaw))
        if len(self.samples) > 2 * IMU_QUEUE:   # between runs nobody reads them
            del self.samples[:IMU_QUEUE]

    @staticmethod
    def _on_sample(samples, read, msg):
        samples.append((_stamp(msg), read(msg)))
        if len(samples) > 2 * IMU_QUEUE:
            del samples[:IMU_QUEUE]

    @property
    def yaws(self):
        """The compass yaws of the last finished run (the window it was measured on)."""
        return [yaw for _, yaw in self.window()]

    def window(self):
        """(stamp, yaw) from the first tick after the reset to the tick the turn ended."""
        if self.t0 is None:
            return []
        half = 0.5 * self.dt
        return sorted((s, y) for s, y in self.samples
                      if self.t0 + half < s <= self.t_end + half)

    def lost_samples(self):
        """Why the samples of the run are incomplete (one lost on the way), or None."""
        if self.objective.measure == 'turn':
            return _lost([stamp for stamp, _ in self.window()], self.t0, 'compass (turn)')
        begin = self.t0 + self.objective.settle
        for topic, samples in self.streams.items():
            window = self.objective.in_window(sorted(samples), self.t0)
            lost = _lost([stamp for stamp, _ in window], begin, f'{_STREAM_WHAT[topic]} (run)')
            if lost is not None:
                return lost
        return None

    def measured(self):
        """Whether every sample of the run is in: each stream has one past the window."""
        if self.objective.measure == 'turn':
            return bool(self.done and self.samples and
                        self.samples[-1][0] >= self.t_end - 0.5 * self.dt)
        end = self.t_end + 0.5 * self.dt
        return all(samples and max(s for s, _ in samples[-4:]) > end
                   for samples in self.streams.values())

    def run_samples(self):
        """The :class:`RunSamples` the objective's payoff is read from."""
        streams = {topic: sorted(samples) for topic, samples in self.streams.items()}
        return RunSamples(
            t0=self.t0, yaws=self.yaws,
            track=[(t, x, y) for t, (x, y) in streams.get(topics.GROUND_TRUTH_ODOM, [])],
            currents=streams.get(topics.JOINT_STATES, []),
            voltages=streams.get(topics.BATTERY, []))

    def missing(self):
        """What of the pair is not there (empty when it is all there)."""
        what = [c.srv_name for c in (self.swim_params, self.swim_get, self.sim_params,
                                     self.reset) if not c.service_is_ready()]
        if self.command.get_subscription_count() == 0:
            what.append(f'a subscriber of {self.command.topic_name}')
        return what

    def node_of(self, client):
        """Which node of the pair answers ``client``."""
        return 'swim_pattern_node' if client in (self.swim_params, self.swim_get) else 'sim_node'
