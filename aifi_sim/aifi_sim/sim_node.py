"""sim_node: the sensor/servo driver of the simulated Aifi (docs/design.md: topics, parameters, time).

A thin adapter over :class:`aifi_sim.world.Simulator`: it owns the
parameters, the clock, the publishers and the subscriptions, and nothing of
the physics. For every fish in the tank (parameter ``fish_namespaces``) it
publishes, under that fish's namespace, ``ir/front|left|right|down``,
``imu``, ``pressure``, ``joint_states``, ``battery``, ``ground_truth/odom``
and ``markers``, each at its sensor's rate (a topic with no subscriber is not
converted nor published: every reading is drawn all the same, so the noise
streams and the run do not depend on who listens), and ``ground_truth/bumps``,
a marker a bump at the end of its tick (evaluation only, as the camera), and subscribes to
``tail_controller/commands``, ``buoyancy/command`` and ``cog/command``. It
publishes ``/clock`` and serves ``reset`` (std_srvs/Trigger). The border task's
desired path it draws in the markers (Figure 6.5's dashed line) follows the fish's
``behaviour_node`` (``coordination_source``), the owner of the coordination
parameters: the border inset by ``follow_wall.appointed_distance`` plus half the
fish's head width, at ``keep_level.desired_depth``, heard through
``/parameter_events`` and one ``get_parameters`` at start-up
(:class:`~aifi_msgs_py.ros.remote_params.RemoteParameters`).

Time. The simulator owns time: ``/clock`` advances one control tick
(``1/control_rate``) at a time. *Free-running*: ticks follow the wall clock
scaled by ``real_time_factor``. *Lockstep*: the next tick is taken once every
controller has answered the last one (the protocol: ``docs/lockstep.md``; the
bookkeeping: :class:`aifi_sim.lockstep_gate.LockstepGate`), or after
``lockstep_timeout`` wall seconds with a warning (``lockstep_timeouts`` counts
those ticks), so that a lone sim_node still runs. ``reset`` rebuilds the tank and fish
from the current parameters; simulated time keeps counting (it never jumps
back, which would confuse every sim-time timer in the graph). Its answer's
message starts ``reset at t = <simulated time> s``. While ``paused`` is
true no tick is taken, in either mode (``/clock`` stands still); a reset
while paused rebuilds the world and holds it at its tick 0 until
``paused`` is set false. That is how a client starts a trial on an exact
tick: pause, reset, command, unpause.

Bad input never reaches the physics: a command that is malformed (wrong
length, NaN, inf) is refused with a warning; one beyond the servo, pump or
CoG limits is clamped with a warning. A parameter set that is out of range,
not finite, or names an unreadable tank file is refused with the reason.
Physical settings (tank, fish, sensors, seed, start poses) take effect at
the next ``reset``; timing settings at once.
"""

import math
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, FluidPressure, Imu, JointState, Range
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64, Float64MultiArray, Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from aifi_msgs_py import convert, coordination, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.ros.params import (ParameterValueError, check_setting_groups,
                                     declare_settings, read_setting_groups)
from aifi_msgs_py.ros.remote_params import RemoteParameters, resolve_node_name
from aifi_msgs_py.ros.runtime import destroyed_if_it_fails
from aifi_msgs_py.settings import check_value
from aifi_sim.lockstep_gate import LockstepGate
from aifi_sim.markers import TankMarkers
from aifi_sim.params import SIM_NODE_GROUPS
from aifi_sim.tank import TankFileError, load_tank
from aifi_sim.world import FishSetup, Simulator

_SENSOR_TOPIC = {
    'ir_front': (topics.IR_FRONT, Range), 'ir_left': (topics.IR_LEFT, Range),
    'ir_right': (topics.IR_RIGHT, Range), 'ir_down': (topics.IR_DOWN, Range),
    'imu': (topics.IMU, Imu), 'pressure': (topics.PRESSURE, FluidPressure),
    'joint_states': (topics.JOINT_STATES, JointState), 'battery': (topics.BATTERY, BatteryState),
    'ground_truth': (topics.GROUND_TRUTH_ODOM, Odometry),
}
# Readings published even with no reader matched: a TRANSIENT_LOCAL topic's history is for
# a reader the writer matches late (the overhead camera's, for a recorder in another process).
_KEPT = frozenset(kind for kind, (topic, _) in _SENSOR_TOPIC.items()
                  if topics.TOPIC_QOS[topic].transient_local)
# Parameters that take effect at once; every other one at the next reset.
_TIMING = {'control_rate', 'real_time_factor', 'lockstep', 'lockstep_timeout', 'marker_rate',
           'paused', 'lockstep_expect'}
_DISPLAY = {'draw_desired_path'}  # drawn only: takes effect at once, the world untouched
# The coordination parameters the drawn desired path follows: name -> (default, range).
_FOLLOWED = {
    coordination.APPOINTED_DISTANCE: (coordination.APPOINTED_DISTANCE_DEFAULT,
                                      coordination.APPOINTED_DISTANCE_RANGE),
    coordination.DESIRED_DEPTH: (coordination.DESIRED_DEPTH_DEFAULT,
                                 coordination.DESIRED_DEPTH_RANGE)}
_MAX_CATCH_UP = 1000  # ticks a free-running timer firing may run before it gives up on catching up


class _FishPort:
    """Publishers, subscriptions and frame names of one fish."""

    def __init__(self, node, name, prefix):
        self.name = name
        self.namespace = prefix.rstrip('/')
        self.frame_prefix = prefix.strip('/') or 'aifi'
        self.publishers = {
            kind: node.create_publisher(msg_type, prefix + topic, ros_qos.for_topic(topic))
            for kind, (topic, msg_type) in _SENSOR_TOPIC.items()}
        # One message per topic, filled in place before each publish.
        self.messages = {kind: msg_type() for kind, (_, msg_type) in _SENSOR_TOPIC.items()}
        self.frames = {kind: self.frame(kind) for kind in _SENSOR_TOPIC}
        self.markers = node.create_publisher(
            MarkerArray, prefix + topics.MARKERS, ros_qos.for_topic(topics.MARKERS))
        self.marker_source = None  # built from the simulator at the first publish
        self.bumps = node.create_publisher(Marker, prefix + topics.GROUND_TRUTH_BUMPS,
                                           ros_qos.for_topic(topics.GROUND_TRUTH_BUMPS))
        self.bumps_of = (None, 0)  # (the simulator, how many of its bumps are published)
        # what the drawn desired path follows from the fish's behaviour_node (the defaults
        # until it is heard; see SimNode._follow)
        self.coordination = {name: default for name, (default, _) in _FOLLOWED.items()}
        self.follower = None
        self.answer_subscription = node.create_subscription(
            Header, prefix + topics.LOCKSTEP_ANSWER, lambda msg: node.on_answer(self, msg),
            ros_qos.for_topic(topics.LOCKSTEP_ANSWER))
        qos = ros_qos.for_topic(topics.TAIL_COMMANDS)
        self.tail_subscription = node.create_subscription(
            Float64MultiArray, prefix + topics.TAIL_COMMANDS,
            lambda msg: node.on_tail_command(self, msg), qos)
        node.create_subscription(Float64, prefix + topics.BUOYANCY_COMMAND,
                                 lambda msg: node.on_scalar_command(self, msg, 'buoyancy'), qos)
        node.create_subscription(Float64, prefix + topics.COG_COMMAND,
                                 lambda msg: node.on_scalar_command(self, msg, 'cog'), qos)

    def frame(self, kind):
        return f'{self.frame_prefix}/{kind}_link'


class SimNode(Node):

    @destroyed_if_it_fails
    def __init__(self, **kwargs):
        super().__init__('sim_node', **kwargs)
        for group, cls in SIM_NODE_GROUPS.items():
            declare_settings(self, group, cls)
        self.settings = read_setting_groups(self, SIM_NODE_GROUPS)
        self.sim = self._build_simulator()
        self.ports = []
        for i, setup in enumerate(self.sim.setups):
            ns = self.settings[''].fish_namespaces[i]
            prefix = (ns.rstrip('/') + '/') if ns else ''
            self.ports.append(_FishPort(self, setup.name, prefix))
        self.clock_pub = self.create_publisher(
            Clock, topics.CLOCK, ros_qos.for_topic(topics.CLOCK))
        self._clock_msg = Clock()
        self.create_service(Trigger, topics.RESET_SERVICE, self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._answer_subscriptions = {p.name: p.answer_subscription for p in self.ports}
        for port in self.ports:
            port.follower = self._follow(port, self.settings[''].coordination_source)
        self.gate = LockstepGate(list(self._answer_subscriptions), timeout=1.0)
        self._apply_timing()
        self._last_marker_tick = None
        self._timer = None
        self._publish_tick()  # tick 0: the world as it starts
        self._restart_timer()
        self.get_logger().info(
            f'sim_node ready: {len(self.ports)} fish {[p.name for p in self.ports]} in '
            f'{self.sim.tank.source}, {"lockstep" if self.lockstep else "free-running"} at '
            f'{self.control_rate:g} Hz control, physics {self.sim.physics.physics_rate:g} Hz')

    # -- parameters -----------------------------------------------------------

    def _build_simulator(self, overrides=None, start_time=0.0):
        """A Simulator from the parameters (``overrides``: values about to be set)."""
        settings = read_setting_groups(self, SIM_NODE_GROUPS, overrides) if overrides \
            else self.settings
        own = settings['']
        tank = load_tank(own.tank_file or None)
        namespaces, poses = list(own.fish_namespaces), list(own.start_poses)
        if not namespaces or len(set(namespaces)) != len(namespaces):
            raise ParameterValueError(f'fish_namespaces must be distinct and non-empty: '
                                      f'{namespaces}', 'fish_namespaces')
        if len(poses) != 4 * len(namespaces):
            raise ParameterValueError(f'start_poses needs 4 numbers per fish '
                                      f'({4 * len(namespaces)}), got {len(poses)}', 'start_poses')
        for i in range(len(namespaces)):
            yaw = poses[4 * i + 2]
            if not -math.pi <= yaw <= math.pi:   # (NaN too)
                raise ParameterValueError(f'start_poses: the yaw of fish {i + 1}, {yaw!r}, is '
                                          f'outside [-pi, pi] rad', 'start_poses')
        default = self.get_namespace().strip('/') or 'aifi'
        given = list(own.fish_names)
        names = [(given[i] if i < len(given) else '') or ns.strip('/') or default
                 for i, ns in enumerate(namespaces)]
        if len(set(names)) != len(names):
            raise ParameterValueError(f'fish names must be distinct: {names}', 'fish_names')
        setups = [FishSetup(name=names[i], x=poses[4 * i], y=poses[4 * i + 1],
                            yaw=poses[4 * i + 2], depth=poses[4 * i + 3])
                  for i in range(len(namespaces))]
        return Simulator(tank=tank, fish=setups, fish_config=settings['fish'],
                         sensor_config=settings['sensors'], physics=settings['physics'],
                         seed=own.seed, start_time=start_time)

    def _on_set_parameters(self, params):
        verdict = check_setting_groups(self, SIM_NODE_GROUPS, params)
        if not verdict.successful:
            return verdict
        overrides = {p.name: p.value for p in params}
        own = self.settings['']
        for name in ('fish_namespaces', 'fish_names'):   # they name topics and noise streams
            if name in overrides and list(overrides[name]) != list(getattr(own, name)):
                return SetParametersResult(successful=False,
                                           reason=f'{name} is fixed at start-up')
        if set(overrides) - _TIMING - _DISPLAY:
            try:
                self._build_simulator(overrides)  # a dry run: refuse what would not build
            except (TankFileError, ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_timing(self):
        own = self.settings['']
        self.control_rate, self.lockstep = own.control_rate, own.lockstep
        self.real_time_factor, self.lockstep_timeout = own.real_time_factor, own.lockstep_timeout
        self.paused = own.paused
        self.gate.timeout = self.lockstep_timeout
        self.gate.expect = {n for n in own.lockstep_expect if n}
        self.steps_per_tick = max(1, round(self.sim.physics.physics_rate / self.control_rate))
        self.marker_every = max(1, round(self.control_rate / own.marker_rate))

    def _on_parameters_set(self, params):
        self.settings = read_setting_groups(self, SIM_NODE_GROUPS)
        if {p.name for p in params} & _DISPLAY:
            for port in self.ports:
                port.marker_source = None   # rebuilt, with the new path, at the next publish
        if {p.name for p in params} & _TIMING:
            self._apply_timing()
            self._restart_timer()
            if self._lockstep_ready():
                self._advance()  # unpaused with every answer in: don't wait a timer period

    def _restart_timer(self):
        if getattr(self, '_timer', None) is not None:
            self.destroy_timer(self._timer)
        if self.lockstep:
            # Only the timeout needs a timer: answers advance the world themselves.
            period = min(self.lockstep_timeout, 0.05)
        else:
            # At most 200 Hz of wall timer; each firing runs the ticks that are due.
            period = max(1.0 / 200.0, 1.0 / (self.control_rate * self.real_time_factor))
        self._wall_start = None
        self._timer = self.create_timer(period, self._on_timer)

    # -- the desired path (drawn only) --------------------------------------------------

    def _follow(self, port, source):
        """Follow the coordination parameters of ``source`` (in the fish's namespace unless a
        full name) for the path drawn in ``port``'s markers; None for ``''``."""
        if not source:
            return None
        try:
            full = resolve_node_name(self, source, port.namespace)
        except ValueError as exc:
            raise ParameterValueError(f'coordination_source: {exc}', 'coordination_source') \
                from None
        return RemoteParameters(self, full, list(_FOLLOWED),
                                lambda name, value: self._on_coordination(port, name, value))

    def _on_coordination(self, port, name, value):
        check_value(port.follower.source, name, value, _FOLLOWED[name][1])  # else ignored
        if port.coordination[name] != value:
            port.coordination[name] = value
            port.marker_source = None   # rebuilt, with the new path, at the next publish

    def _desired_path(self, port):
        """(inset, depth) of the path drawn for ``port``'s fish: the evaluation's, the border
        inset by the appointed distance plus half the head width; inset 0: not drawn."""
        depth = port.coordination[coordination.DESIRED_DEPTH]
        if not self.settings[''].draw_desired_path:
            return 0.0, depth
        half_head = self.sim.fish_config.head_width / 2
        return port.coordination[coordination.APPOINTED_DISTANCE] + half_head, depth

    # -- time ----------------------------------------------------------------------

    @property
    def lockstep_timeouts(self):
        """Lockstep ticks taken without every answer (timed out)."""
        return self.gate.timeouts

    def _on_timer(self):
        now = time.monotonic()
        if self.paused:
            self.gate.hold(now)
            return
        if self.lockstep:
            if self._all_answered() and self._controllers_matched():
                self._advance()
                return
            if self.gate.commands_in() and not self.gate.waiting_for_any():
                # Waiting for an answerer's first answer: it announces once /clock
                # reaches it, so say the time again (the same stamp: nothing ticks).
                self.clock_pub.publish(self._clock_msg)
            if self.gate.timed_out(now):
                what = self.gate.give_up(self._answerers_matched)
                self.get_logger().warn(
                    f'lockstep: {what} within {self.lockstep_timeout:g} s; advancing anyway',
                    throttle_duration_sec=10.0)
                self._advance()
            return
        if self._wall_start is None:
            self._wall_start, self._ticks_run = now, 0
        due = int((now - self._wall_start) * self.real_time_factor * self.control_rate)
        behind = due - self._ticks_run
        if behind > _MAX_CATCH_UP:
            self.get_logger().warn(
                f'cannot keep real_time_factor {self.real_time_factor:g}: dropping '
                f'{behind - _MAX_CATCH_UP} ticks of catch-up', throttle_duration_sec=10.0)
            self._ticks_run = due - _MAX_CATCH_UP
        while self._ticks_run < due:
            self._advance()
            self._ticks_run += 1

    def _lockstep_ready(self):
        return (self.lockstep and not self.paused and self._all_answered()
                and self._controllers_matched())

    def _answerers_matched(self, fish):
        return self._answer_subscriptions[fish].get_publisher_count()

    def _answerers_on_graph(self, fish):
        return self.count_publishers(self._answer_subscriptions[fish].topic_name)

    def _all_answered(self):
        """Every fish's tail command in, and every answerer due at this tick answered."""
        return self.gate.all_answered(self._answerers_matched, self._answerers_on_graph)

    def _controllers_matched(self):
        return (self.clock_pub.get_subscription_count() > 0 and
                all(p.tail_subscription.get_publisher_count() > 0 for p in self.ports))

    def _advance(self):
        """Run one control tick of physics and publish what it produced."""
        self.sim.step(self.steps_per_tick)
        self._publish_tick()

    def _publish_tick(self):
        """Publish the readings of the tick just run, markers when due, then ``/clock``.

        In lockstep the world then waits for every fish's answer; tick 0
        (start, reset) counts as answered by the initial zero targets, since
        sim-time timers first fire one period after they start.
        """
        for port in self.ports:
            publishers = port.publishers
            for kind, reading in self.sim.drain(port.name):
                # Every reading is drawn (the noise streams do not depend on who listens),
                # but one nobody subscribes to is neither converted nor published, unless
                # its topic keeps a history for late readers (_KEPT).
                if kind in _KEPT or publishers[kind].get_subscription_count():
                    publishers[kind].publish(self._to_msg(port, kind, reading))
            self._publish_bumps(port)
        tick = self.sim.tick // self.steps_per_tick
        if self._last_marker_tick is None or tick - self._last_marker_tick >= self.marker_every:
            self._last_marker_tick = tick
            for port in self.ports:
                if not port.markers.get_subscription_count():
                    continue   # (TRANSIENT_LOCAL: a viewer that comes gets the next ones)
                if port.marker_source is None or port.marker_source.sim is not self.sim:
                    inset, depth = self._desired_path(port)
                    port.marker_source = TankMarkers(self.sim, port.name, inset, depth)
                port.markers.publish(port.marker_source.update(self.sim.time))
        convert.set_time(self._clock_msg.clock, self.sim.time)
        stamp = self._clock_msg.clock
        self.gate.start_tick(stamp.sec * 1_000_000_000 + stamp.nanosec, time.monotonic(),
                             at_start=self.sim.tick == 0)
        self.clock_pub.publish(self._clock_msg)

    def _publish_bumps(self, port):
        """The fish's bumps of the tick just run, each a marker (a reset's new world counts
        from 0); published whoever listens, since the topic keeps them for late readers."""
        sim, sent = port.bumps_of
        if sim is not self.sim:
            sent = 0
        new = self.sim.bump_log(port.name, since=sent)
        if not new and sim is self.sim:
            return   # the usual tick: nothing new, nothing to keep
        for number, bump in enumerate(new, sent):
            port.bumps.publish(convert.bump_to_marker(bump, number))
        port.bumps_of = (self.sim, sent + len(new))

    @staticmethod
    def _to_msg(port, kind, reading):
        msg = port.messages[kind]
        if kind.startswith('ir_'):
            return convert.range_to_msg(reading, port.frames[kind], msg)
        if kind == 'imu':
            return convert.imu_to_msg(reading, port.frames[kind], msg)
        if kind == 'pressure':
            return convert.pressure_to_msg(reading, port.frames[kind], msg)
        if kind == 'joint_states':
            return convert.joints_to_msg(reading, msg)
        if kind == 'battery':
            return convert.battery_to_msg(reading, msg)
        return convert.ground_truth_to_odom(reading, f'{port.frame_prefix}/base_link', msg=msg)

    # -- commands ----------------------------------------------------------------------

    def on_tail_command(self, port, msg):
        try:
            command = convert.tail_command_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warn(f'{port.name}: refused: {exc}', throttle_duration_sec=2.0)
            return
        applied = self.sim.set_tail_targets(port.name, command.angles)
        if any(abs(a - b) > 1e-12 for a, b in zip(applied, command.angles)):
            self.get_logger().warn(
                f'{port.name}: tail targets {list(command.angles)} clamped to the joint limit '
                f'+-{self.sim.fish_config.joint_limit:.3f} rad', throttle_duration_sec=2.0)
        self.gate.on_command(port.name)
        if self.lockstep and not self.paused and self._all_answered():
            self._advance()

    def on_answer(self, port, msg):
        """A lockstep answer: ``msg.frame_id`` is next due at ``msg.stamp`` (docs/lockstep.md)."""
        stamp = msg.stamp
        self.gate.on_answer(port.name, msg.frame_id,
                            -1 if stamp.sec < 0 else stamp.sec * 1_000_000_000 + stamp.nanosec)
        if self.lockstep and not self.paused and self._all_answered():
            self._advance()

    def on_scalar_command(self, port, msg, which):
        topic = topics.BUOYANCY_COMMAND if which == 'buoyancy' else topics.COG_COMMAND
        try:
            value = convert.scalar_command_from_msg(msg, topic)
        except ValueError as exc:
            self.get_logger().warn(f'{port.name}: refused: {exc}', throttle_duration_sec=2.0)
            return
        setter = self.sim.set_buoyancy if which == 'buoyancy' else self.sim.set_cog
        applied = setter(port.name, value)
        if applied != value:
            self.get_logger().warn(f'{port.name}: {topic} {value} clamped to {applied}',
                                   throttle_duration_sec=2.0)

    def _on_reset(self, request, response):
        try:
            sim = self._build_simulator(start_time=self.sim.time)
        except (TankFileError, ValueError) as exc:
            response.success, response.message = False, str(exc)
            return response
        self.sim = sim
        self._apply_timing()
        self._last_marker_tick = None
        self._publish_tick()
        if self._lockstep_ready():
            self._advance()  # tick 0 needs no answer; don't wait a timer period for it
        response.success = True
        response.message = topics.reset_reply(self.sim.time, sim.seed)
        self.get_logger().info(response.message)
        return response


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([SimNode], argv, description=__doc__.split('\n')[0],
                     setting_groups=SIM_NODE_GROUPS)


if __name__ == '__main__':
    raise SystemExit(main())
