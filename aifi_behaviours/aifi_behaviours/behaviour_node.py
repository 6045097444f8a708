"""behaviour_node: the behaviour layer (behaviours + arbiter) as a node.

A thin adapter over :class:`~aifi_behaviours.arbiter.Arbiter`. It listens to
the fish's own sensors — ``ir/front|left|right|down``, ``pressure``,
``imu`` (never the overhead camera: the fish cannot localise itself) —
and to the cognitive layer's choice on ``behaviour/command``. Every
``1/decision_rate`` simulated seconds (counted off ``/clock`` by
:class:`~aifi_msgs_py.ros.ticks.ControlTicks`, not a sim-time timer: from the
node's start, the first decision one period after it) it asks the arbiter for a
decision and publishes the tail and vertical patterns on ``swim_pattern/command``
at every decision, as the in-process stack commands its generator (a finite
pattern, a sharp turn, commanded again after it ended starts again, so sending
only the changes would swim differently), and the behaviour in control on
``behaviour/active`` and the reflex's manoeuvre under way on ``behaviour/manoeuvre``
(its name, ``''`` for none) when they change and once a second, and every decision,
stamped with its time, on ``behaviour/decision`` (what a bump followed can then be told
from a recording, or by a scorer outside the process); then it answers the
tick on ``lockstep/answer`` (the lockstep protocol, docs/lockstep.md):
a decision at tick n sees every reading stamped up to n and none later, a
``behaviour/command`` the planner sent at tick n counts from this node's decision
at n (the decision waits for the planner's answer of n), and the patterns it sends
at tick n run from the simulator's tick n, as in-process.

If the IR sensors fall silent for longer than ``arbiter.sensor_timeout``
simulated seconds it commands ``stop`` and ``level``, says so, and resumes
by itself when readings return. Malformed readings (NaN, negative) are
dropped and counted; an unknown behaviour name is refused with a warning
and the current one kept. Coordination parameters (``follow_wall.*``,
``avoid_obstacle.*``, ``keep_level.*``, ...) are ROS parameters with
ranges, changeable at run time. The service ``~/reset`` (std_srvs/Trigger) makes
it start afresh, as at its start, keeping its parameters and the selected
behaviour: a border trip through the graph begins with it.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, Range
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aifi_msgs_py import cdr, convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.ros.params import default_to_sim_time, serve_setting_groups
from aifi_msgs_py.ros.runtime import destroyed_if_it_fails, warn_undecodable
from aifi_msgs_py.readings import DecisionRecord
from aifi_msgs_py.ros.ticks import ControlTicks
from aifi_behaviours.arbiter import Arbiter
from aifi_behaviours.params import NODE_GROUPS, PARAMETER_GROUPS

REPUBLISH_PERIOD = 1.0


class BehaviourNode(Node):

    @destroyed_if_it_fails
    def __init__(self, **kwargs):
        super().__init__('behaviour_node', **kwargs)
        default_to_sim_time(self)
        settings = serve_setting_groups(self, NODE_GROUPS, self._on_settings)
        own = settings['']
        self.seed = own.seed
        self.arbiter = Arbiter({group: settings[group] for group in PARAMETER_GROUPS},
                               seed=self.seed)
        self.arbiter.select(own.initial_behaviour)
        self.create_service(Trigger, '~/reset', self._on_reset)
        qos = ros_qos.for_topic
        # raw=True: the few fields used are read off the CDR bytes (aifi_msgs_py.cdr), no
        # message is built per sample (most of a sensor callback's cost when it was)
        for which, topic in topics.IR_TOPICS.items():
            self.create_subscription(
                Range, topic, lambda m, w=which: self._on_range(w, m), qos(topic), raw=True)
        self.create_subscription(FluidPressure, topics.PRESSURE, self._on_pressure,
                                 qos(topics.PRESSURE), raw=True)
        self.create_subscription(Imu, topics.IMU, self._on_imu, qos(topics.IMU), raw=True)
        self.create_subscription(String, topics.BEHAVIOUR_COMMAND, self._on_command,
                                 qos(topics.BEHAVIOUR_COMMAND))
        self.pattern_pub = self.create_publisher(String, topics.SWIM_PATTERN_COMMAND,
                                                 qos(topics.SWIM_PATTERN_COMMAND))
        self.active_pub = self.create_publisher(String, topics.BEHAVIOUR_ACTIVE,
                                                qos(topics.BEHAVIOUR_ACTIVE))
        self.manoeuvre_pub = self.create_publisher(String, topics.BEHAVIOUR_MANOEUVRE,
                                                   qos(topics.BEHAVIOUR_MANOEUVRE))
        self.decision_pub = self.create_publisher(DiagnosticArray, topics.BEHAVIOUR_DECISION,
                                                  qos(topics.BEHAVIOUR_DECISION))
        self._decision_msg = None   # reused: one a decision, ten a second
        self._sent = None          # the behaviour in control last published
        self._sent_manoeuvre = None   # ... and the manoeuvre ('' for none)
        self._last_repeat = None
        self._silent = False
        # From /clock itself, not a sim-time timer: the time source's /clock subscription is
        # BEST_EFFORT depth 1 and may skip a tick, and rclpy 7.1.6's EventsExecutor can
        # dispatch such a timer twice (aifi_msgs_py.ros.ticks); it also answers the lockstep.
        self.ticks = ControlTicks(self, 1.0 / own.decision_rate,
                                  self._decide, answer=True, upstream=('planner_node',))
        self.get_logger().info(f'behaviour_node ready: {self.arbiter.selected.value} selected')

    def _on_settings(self, new):
        self.arbiter.set_params({group: new[group] for group in PARAMETER_GROUPS})
        # The wander under way keeps its stream; a new seed starts at the next ~/reset (a
        # border trip through the graph sets the trip's seed, as in-process).
        self.seed = new[''].seed

    def _on_reset(self, request, response):
        """``~/reset``: start afresh as at the node's start (:meth:`Arbiter.reset`), keeping
        the parameters and the selected behaviour; ``behaviour/active`` is published again at
        the next decision."""
        self.arbiter.reset(self.seed)
        self._sent, self._last_repeat, self._silent = None, None, False
        self._sent_manoeuvre = None
        response.success = True
        response.message = (f'behaviour_node reset: {self.arbiter.selected.value} selected, '
                            f'wander seed {self.seed}')
        self.get_logger().info(response.message)
        return response

    def _check(self, accepted, topic, what="a malformed reading, or one beyond its sensor's "
               'full scale'):
        if not accepted:
            self.get_logger().warn(f'{topic}: dropped {what} '
                                   f'({self.arbiter.perception.rejected} so far)',
                                   throttle_duration_sec=5.0)

    def _on_range(self, which, data):
        try:
            sec, nanosec, value = cdr.range_fields(data)
        except ValueError as exc:
            return warn_undecodable(self, topics.IR_TOPICS[which], exc)
        stamp = sec + nanosec / 1_000_000_000
        # A reading stamped further ahead of this node's clock than the sensor timeout is
        # refused: kept, it would count as fresh until the clock caught up with it and hold
        # off the stop on silent sensors that long. (A reading may rightly be a tick ahead:
        # the driver publishes a tick's readings just before that tick's /clock.)
        now = self.get_clock().now().nanoseconds / 1_000_000_000
        lead = self.arbiter.params['arbiter'].sensor_timeout
        what = (f'a reading stamped {stamp:.3f} s, {stamp - now:.3f} s ahead of the clock'
                if stamp > now + lead else 'a malformed reading')
        self._check(self.arbiter.perception.add_ir(which, stamp, value, now=now, max_lead=lead),
                    topics.IR_TOPICS[which], what)

    def _on_pressure(self, data):
        try:
            stamp, value = cdr.pressure_fields(data)
        except ValueError as exc:
            return warn_undecodable(self, topics.PRESSURE, exc)
        self._check(self.arbiter.perception.add_pressure(stamp, value), topics.PRESSURE)

    def _on_imu(self, data):
        try:
            stamp, yaw, yaw_rate, forward_accel = cdr.imu_fields(data)
        except ValueError as exc:
            return warn_undecodable(self, topics.IMU, exc)
        self._check(self.arbiter.perception.add_imu(stamp, yaw, yaw_rate, forward_accel),
                    topics.IMU)

    def _on_command(self, msg):
        # at the planner's tick it belongs to (lockstep; at once without a planner answering)
        self.ticks.deliver(lambda now: self._select(msg.data))

    def _select(self, name):
        try:
            self.arbiter.select(name)
        except ValueError as exc:
            self.get_logger().warn(f'{topics.BEHAVIOUR_COMMAND}: refused: {exc}; keeping '
                                   f'{self.arbiter.selected.value}', throttle_duration_sec=2.0)

    def _decide(self, now):
        """One arbiter decision at (simulated) time ``now``, s."""
        decision = self.arbiter.decide(now)
        if decision.silent and not self._silent:
            self.get_logger().warn(
                f'no IR reading for {self.arbiter.perception.silent_for(now):.2f} s: stopping the '
                'tail until the sensors come back')
        elif self._silent and not decision.silent:
            self.get_logger().info('IR readings are back: resuming '
                                   f'{self.arbiter.selected.value}')
        self._silent = decision.silent
        # Every decision, as InProcessFish commands its generator: the generator starts a
        # sharp turn commanded again after the last one ended, so a pattern sent only on
        # change (and once a second) swam another run (docs/lockstep.md).
        self.pattern_pub.publish(String(data=decision.tail.value))
        self.pattern_pub.publish(String(data=decision.vertical.value))
        repeat = self._last_repeat is None or now - self._last_repeat >= REPUBLISH_PERIOD
        if repeat:
            self._last_repeat = now
        if repeat or decision.active != self._sent:
            self.active_pub.publish(String(data=decision.active.value))
        self._sent = decision.active
        manoeuvre = decision.manoeuvre or ''
        if repeat or manoeuvre != self._sent_manoeuvre:
            self.manoeuvre_pub.publish(String(data=manoeuvre))
        self._sent_manoeuvre = manoeuvre
        self._decision_msg = convert.decision_to_msg(DecisionRecord(
            stamp=now, active=decision.active.value, tail=decision.tail.value,
            vertical=decision.vertical.value, manoeuvre=decision.manoeuvre),
            self._decision_msg)
        self.decision_pub.publish(self._decision_msg)


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([BehaviourNode], argv, description=__doc__.split('\n')[0],
                     setting_groups=NODE_GROUPS)


if __name__ == '__main__':
    raise SystemExit(main())
