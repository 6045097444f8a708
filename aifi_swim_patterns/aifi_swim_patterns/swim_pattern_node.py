"""swim_pattern_node: the swim-pattern layer as a reconfigurable node.

A thin adapter over :class:`~aifi_swim_patterns.generator.SwimPatternGenerator`.
For every control tick on ``/clock`` (its own subscription, see
:mod:`aifi_msgs_py.ros.ticks`; a wall timer of ``1/control_rate`` without
``use_sim_time``) it publishes the three joint targets on
``tail_controller/commands`` (so in lockstep every tick is answered, exactly
once), and ``buoyancy/command`` / ``cog/command`` when they change and
once a second. It takes pattern names on ``swim_pattern/command``, says
what runs on ``swim_pattern/active`` (on change, once a second, and right
after each accepted command, which tells a client its command is in even
while simulated time stands still) and names each finished sharp turn on
``swim_pattern/done``.

Parameters: every kinematic parameter of :mod:`aifi_swim_patterns.params`
as ``<group>.<name>`` (``cruise.frequency``, the eight ``sharp_turn.*``,
...), declared with its description and range, defaulting to the shipped
hand-tuned ``config/swim_patterns.yaml``; plus ``control_rate``. A set that
is out of range, NaN, infinite or of the wrong type is refused with the
reason and changes nothing; a valid one takes effect from the next pattern
start (a running sharp turn is never changed; a running wave changes at its
next beat). An unknown pattern name is refused with a warning and the fish
keeps its pattern. The node runs on ``/clock`` unless told otherwise.

A command takes effect from the next control tick: each tick is answered as
its ``/clock`` message arrives, so a command is applied at the latest tick
the node has seen (and answered with what ran before), and the next tick is
the new pattern's first. (A sim-time timer answered later than the ``/clock``
message; under the EventsExecutor it could be dispatched twice and skip the
next tick, which sim_node then waited ``lockstep_timeout`` for.) With a
``behaviour_node`` answering the lockstep in its namespace (``lockstep/answer``,
docs/lockstep.md), its commands are placed by its answers rather
than by when they happen to arrive: the node answers tick t only once
behaviour_node has answered every tick up to t, and a pattern it decided at
tick m is applied at m before the node's own tick m, so it runs from tick m, as
in the in-process stack, and the same seed gives the same run composed or as
processes.

If simulated time jumps back (a simulator restarted: its ``/clock`` starts
again from 0) the node says so and starts afresh from stop, with its
current parameters: a turn begun on the old clock would otherwise run
until the new clock caught up with it. The service ``~/reset``
(std_srvs/Trigger) does the same on request: a border trip through the graph
begins with it.
"""

from importlib import resources

from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.ros.params import default_to_sim_time, load_params_file, serve_setting_groups
from aifi_msgs_py.ros.runtime import destroyed_if_it_fails
from aifi_msgs_py.ros.ticks import LISTENING, ControlTicks
from aifi_swim_patterns.generator import SwimOutput, SwimPatternGenerator
from aifi_swim_patterns.params import NODE_GROUPS, PARAMETER_GROUPS

NODE_NAME = 'swim_pattern_node'
HAND_TUNED = resources.files('aifi_swim_patterns') / 'config' / 'swim_patterns.yaml'
REPUBLISH_PERIOD = 1.0  # s of simulated time between repeats of latched-like state


def _patterns(settings):
    """The pattern groups of a node's settings (without its own ``control_rate``)."""
    return {group: settings[group] for group in PARAMETER_GROUPS}


def hand_tuned_parameters():
    """The shipped manual tuning, {'cruise.frequency': 1.5, ...}."""
    return load_params_file(HAND_TUNED, NODE_NAME)


class SwimPatternNode(Node):

    @destroyed_if_it_fails
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        default_to_sim_time(self)
        settings = serve_setting_groups(
            self, NODE_GROUPS, lambda new: self.generator.set_params(_patterns(new)),
            defaults=hand_tuned_parameters())
        self.control_period = 1.0 / settings[''].control_rate
        self.generator = SwimPatternGenerator(_patterns(settings),
                                              control_period=self.control_period)
        qos = ros_qos.for_topic
        self.tail_pub = self.create_publisher(Float64MultiArray, topics.TAIL_COMMANDS,
                                              qos(topics.TAIL_COMMANDS))
        self.pump_pub = self.create_publisher(Float64, topics.BUOYANCY_COMMAND,
                                              qos(topics.BUOYANCY_COMMAND))
        self.cog_pub = self.create_publisher(Float64, topics.COG_COMMAND, qos(topics.COG_COMMAND))
        self.active_pub = self.create_publisher(String, topics.SWIM_PATTERN_ACTIVE,
                                                qos(topics.SWIM_PATTERN_ACTIVE))
        self.done_pub = self.create_publisher(String, topics.SWIM_PATTERN_DONE,
                                              qos(topics.SWIM_PATTERN_DONE))
        self.create_subscription(String, topics.SWIM_PATTERN_COMMAND, self._on_command,
                                 qos(topics.SWIM_PATTERN_COMMAND))
        self._tail_msg = Float64MultiArray(data=[0.0, 0.0, 0.0])
        self._last_vertical = None
        self._last_active = None
        self._last_repeat = None
        self.ticks = ControlTicks(self, self.control_period,
                                  self._tick, on_jump_back=self._restart,
                                  upstream=('behaviour_node',), answer=LISTENING)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.get_logger().info(f'{NODE_NAME} ready: hand-tuned defaults from {HAND_TUNED}')

    # -- patterns -------------------------------------------------------------------

    def _restart(self, now):
        """Start afresh if simulated time went back (a restarted simulator)."""
        self.get_logger().warn(
            f'simulated time jumped back to {now:.3f} s (simulator restarted?): '
            'starting afresh from stop')
        self._start_afresh()

    def _on_reset(self, request, response):
        """``~/reset``: start afresh from stop, with the current parameters."""
        self._start_afresh()
        response.success, response.message = True, f'{NODE_NAME} reset: from stop'
        self.get_logger().info(response.message)
        return response

    def _start_afresh(self):
        self.generator = SwimPatternGenerator(self.generator.params,
                                              control_period=self.control_period)
        self._last_vertical = self._last_active = self._last_repeat = None

    def _on_command(self, msg):
        # At the latest tick answered (see the module docstring); from behaviour_node in
        # lockstep, at the tick its command belongs to (ControlTicks.deliver).
        self.ticks.deliver(lambda now: self._command(msg.data, now))

    def _command(self, name, now):
        try:
            self.generator.command(name, now)
        except ValueError as exc:
            self.get_logger().warn(f'{topics.SWIM_PATTERN_COMMAND}: refused: {exc}; keeping '
                                   f'{self.generator.tail.value}', throttle_duration_sec=2.0)
            return
        g = self.generator
        self._last_active = SwimOutput(joints=(0.0, 0.0, 0.0), pump=0.0, cog=0.0,
                                       tail_pattern=g.tail, vertical_pattern=g.vertical).active
        self.active_pub.publish(String(data=self._last_active))

    def _tick(self, now):
        out = self.generator.update(now)
        repeat = self._last_repeat is None or now - self._last_repeat >= REPUBLISH_PERIOD
        if repeat:
            self._last_repeat = now
        if repeat or (out.pump, out.cog) != self._last_vertical:
            self._last_vertical = (out.pump, out.cog)
            self.pump_pub.publish(convert.scalar_command_to_msg(out.pump))
            self.cog_pub.publish(convert.scalar_command_to_msg(out.cog))
        if repeat or out.active != self._last_active:
            self._last_active = out.active
            self.active_pub.publish(String(data=out.active))
        if out.done is not None:
            self.done_pub.publish(String(data=out.done.value))
            self.get_logger().info(f'{out.done.value} done')
        # Last: the tail command answers the tick (docs/lockstep.md), and the simulator may
        # step as soon as it has it, so the pump and CoG commands of the tick go before it.
        self._tail_msg.data = list(out.joints)
        self.tail_pub.publish(self._tail_msg)


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([SwimPatternNode], argv, description=__doc__.split('\n')[0],
                     setting_groups=NODE_GROUPS, defaults=hand_tuned_parameters)


if __name__ == '__main__':
    raise SystemExit(main())
