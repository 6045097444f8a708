"""bag_recorder: record the graph's topics into a rosbag2 bag (MCAP storage).

What ``aifi --record FILE`` runs. The bag is written with the maintained
`rosbags <https://gitlab.com/ternaris/rosbags>`_ library (rosbag2 metadata
version 8, the one ROS 2 Jazzy's ``ros2 bag`` writes and reads; MCAP storage),
so ``ros2 bag info/play`` on a full ROS install, rosbags' ``Reader`` and
Foxglove all open it.

Two parts:

* :class:`~aifi_learning.recording.bag_writer.BagWriter` (no ``rclpy`` use,
  its own module): writes the bag from serialized messages;
  :func:`~aifi_learning.recording.bag_writer.read_bag_summary` reads one back.
* :class:`BagRecorderNode` (node name ``bag_recorder``, here): discovers topics in
  the graph, subscribes with ``raw=True`` (rclpy hands over the serialized
  bytes, which are stored as they came) and feeds the writer.

Parameters (read-only once the node runs):

``output`` (string)
    The bag directory to create. An existing non-empty path (a directory with
    anything in it, or any file) is refused with an error naming it: a user's
    bag is never overwritten. An existing empty directory is taken.
``topics`` (string array)
    Topics to record; relative names resolve against the node's namespace.
    Unset or empty: every topic the graph publishes (hidden topics, those
    with a name part starting ``_``, are left out as ``ros2 bag record``
    does). The graph is looked at again every ``discovery_period``, so
    topics that appear later are recorded from then on.
``discovery_period`` (double, wall seconds, default 0.1: rosbag2's polling interval)
    How often the graph is searched for new topics (a steady-clock timer, so
    it runs while simulated time stands still).
``use_sim_time``
    The standard one; see *Time stamps*.

QoS. Each topic is subscribed once it has a publisher, adapted to what the
publishers offer (as rosbag2 does): RELIABLE unless one of them is
BEST_EFFORT, TRANSIENT_LOCAL when all of them are (so the latched tank
``markers`` are recorded even when the recorder comes late), KEEP_LAST with
a deep queue (:data:`QUEUE_DEPTH`) so that a fast lockstep graph in another
process does not outrun it. A publisher that appears later with a QoS that
does not match is not recorded (rosbag2 warns about the same case).

Time stamps. Each message is written with its *receive* time, the recorder
node's clock when the callback takes it, as rosbag2 does: simulated time
with ``use_sim_time:=true`` (the launcher sets it: playback then follows
simulated time), system time otherwise. A reading that ``sim_node``
publishes just before the ``/clock`` tick it belongs to is therefore stamped
with the previous tick (one control tick, 20 ms at 50 Hz, early); the exact
time is in the message's own ``header.stamp``. Messages taken before the
first ``/clock`` (a recorder joining a running graph) are held and written
at the first simulated time it hears, not at 0; should no ``/clock`` ever
come, at 0 when the bag is closed, with a warning.

Stopping. Told to stop (``close``, ``destroy_node``, SIGINT or SIGTERM), the
recorder first takes and writes every message still queued for it (a recorder
behind the graph has up to :data:`QUEUE_DEPTH` per topic), then closes the bag.
Messages the middleware reports lost before they reached it (the ``message_lost``
event: a gap its writer could no longer fill) cannot be in the bag; they are
counted per topic (``lost``) and named in a warning, at once and on closing.

Exit status (the process): 0 with the bag finished, 1 when it was lost (a
write or the finish failed: the disk full) or the node could not start.

The recorder publishes nothing of its own apart from the ``/rosout`` and
``/parameter_events`` every node has; those are graph topics and are
recorded like the others.

Wiring. Composed (:class:`aifi_learning.launch.composed_graph.ComposedGraph`):
``graph.add(BagRecorderNode, parameters={'output': path}, sim_time=True)``
*after* every other node. Its first search of the graph runs in the
constructor and, in one process, already sees every publisher, so nothing
is missed before the first spin; a node added later is found within one
``discovery_period`` of wall time, and what it published until then is not
in the bag. Separate processes: ``python -m aifi_learning.recording.recorder_node
--ros-args -p output:=DIR -p use_sim_time:=true`` (or the ``bag_recorder``
executable), started before a lockstep ``sim_node`` is unpaused, stopped
with SIGINT or SIGTERM.

Completeness. The bag is written into a sibling directory
``<output>.incomplete-<pid>/`` (as ``<output>.incomplete-<pid>/<name>/``, so
that file names inside are those of the final bag) and renamed to
``<output>`` only when the writer is closed: on ``destroy_node`` (a clean
shutdown, including Ctrl-C and SIGTERM through ``main``). An interrupted run
never leaves a half-written bag under the requested name. After SIGKILL (or a
crash) the ``.incomplete-<pid>`` directory stays: its MCAP file holds the
messages of every completed chunk (rosbags closes a chunk at 1 MiB) but no
summary section and no ``metadata.yaml``; the ``mcap recover`` command of the
MCAP project can salvage it. Delete it or rescue it by hand: it is never
reused or cleaned up automatically.

Message types must be ROS 2 Jazzy types that rosbags knows (every standard
message is; the project has no custom messages, docs/design.md: topics). A topic
of another type is not recorded and the node warns once, naming it.
"""

import dataclasses
import importlib
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as RosClock
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from aifi_msgs_py.ros.params import declare_settings, read_setting_groups, refuse_undeclared
from aifi_msgs_py.ros.runtime import destroyed_if_it_fails
from aifi_msgs_py.ros.ticks import take_over_time_source
from aifi_msgs_py.settings import option, setting

from aifi_learning.recording.bag_writer import BagWriter, RecordingError

QUEUE_DEPTH = 1000

USAGE = ('Record the graph\'s topics into a rosbag2 bag (MCAP storage): '
         'bag_recorder --ros-args -p output:=DIR [-p use_sim_time:=true] '
         '[-p "topics:=[/clock, /aifi/imu]"] [-p discovery_period:=0.1]. '
         'DIR must not exist (or be an empty directory); the bag appears there on '
         'Ctrl-C or SIGTERM, written until then in DIR.incomplete-<pid>/.')


def qos_from_profile(profile):
    """A rosbags ``Qos`` from an rclpy ``QoSProfile`` (as the graph reports publishers)."""
    def duration(d):
        ns = d.nanoseconds
        return QosTime(ns // 10**9, ns % 10**9)  # infinite: 9223372036 s 854775807 ns, as Jazzy
    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)),
               durability=QosDurability(int(profile.durability)),
               deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
               liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=duration(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def is_hidden(topic):
    return any(part.startswith('_') for part in topic.split('/'))


# -- the node ------------------------------------------------------------------------------


def message_class(msgtype):
    """The Python class of ``pkg/msg/Name`` (what rclpy needs to subscribe)."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def subscription_qos(offered):
    """The QoS to subscribe with, adapted to the publishers' ``offered`` profiles."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


@dataclasses.dataclass
class BagRecorderParams:
    """The recorder's parameters (all read-only once it runs; see the module docstring)."""

    output: str = option('', 'bag directory to create (MCAP storage); an existing non-empty '
                             'path is refused, never overwritten', read_only=True)
    topics: tuple = option((), 'topics to record; unset or empty: every (non-hidden) topic '
                               'in the graph, looked for again every discovery_period',
                           read_only=True, element=str)
    discovery_period: float = setting(0.1, 0.01, 60.0, 'wall seconds between searches of the '
                                                       'graph for new topics', read_only=True)


PARAMETER_GROUPS = {'': BagRecorderParams}


class BagRecorderNode(Node):
    """Records the graph's topics into a rosbag2 bag (MCAP); see the module docstring."""

    @destroyed_if_it_fails
    def __init__(self, **kwargs):
        super().__init__('bag_recorder', **kwargs)
        for group, cls in PARAMETER_GROUPS.items():
            declare_settings(self, group, cls)   # a bad value: ParameterValueError naming it
        self.params = read_setting_groups(self, PARAMETER_GROUPS)['']
        # Every parameter is read-only; this refuses a name '' (rclpy lets it through).
        self.add_on_set_parameters_callback(
            lambda params: refuse_undeclared(self, params) or SetParametersResult(successful=True))
        self.wanted = self._wanted_topics()
        self.writer = BagWriter(self.params.output)
        self.bag_path = None  # the final path, once closed
        self.failure = None   # the OSError that lost the bag (disk full, ...), if one did
        self._recording = {}  # topic -> Subscription
        self._skipped = set()  # topics warned about once and left out
        self.lost = {}         # topic -> messages the middleware reports lost on the way
        self._held = []        # (topic, msgtype, data) taken before the first /clock
        self._time_known = not self.get_parameter('use_sim_time').value
        self._first_clock_ns = 0
        # /clock taken here rather than by rclpy's time source, which starts at Time(0)
        # whether or not it has heard one, and raises on a negative stamp.
        self._feed_clock = None if self._time_known else take_over_time_source(self)
        self._clock_watch = None if self._time_known else self.create_subscription(
            RosClock, '/clock', self._on_clock, 10)
        try:
            self._discover()
            self._discovery_timer = self.create_timer(
                self.params.discovery_period, self._discover,
                clock=Clock(clock_type=ClockType.STEADY_TIME))
        except BaseException:
            self.writer.discard()  # no half-made bag left behind by a node that never ran
            raise
        which = 'every topic' if self.wanted is None else f'{sorted(self.wanted)}'
        self.get_logger().info(f'recording {which} into {self.writer.path} '
                               f'(writing in {self.writer.temp_path} until closed)')

    def _wanted_topics(self):
        names = self.params.topics
        if not names:
            return None
        wanted = set()
        for name in names:
            try:
                wanted.add(self.resolve_topic_name(name))
            except RuntimeError as exc:
                raise ValueError(f'topics: {name!r} is not a valid topic name ({exc})') from None
        return wanted

    @property
    def counts(self):
        """``{topic: messages written}`` so far."""
        return dict(self.writer.counts)

    @property
    def recorded_topics(self):
        """Topics subscribed to (recording) so far."""
        return set(self._recording)

    def _discover(self):
        if self.writer.closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recording or topic in self._skipped:
                continue
            if self.wanted is None and is_hidden(topic):
                continue
            if self.wanted is not None and topic not in self.wanted:
                continue
            if len(types) != 1:
                self._skip(topic, f'it has more than one type {types}; not recorded')
                continue
            msgtype = types[0]
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue  # subscribers only so far: wait for a publisher to adapt to
            if not self.writer.knows_type(msgtype):
                self._skip(topic, f'type {msgtype} is not a ROS 2 Jazzy type known to rosbags; '
                                  'not recorded')
                continue
            try:
                msg_class = message_class(msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self._skip(topic, f'cannot import {msgtype} ({exc}); not recorded')
                continue
            self.writer.add_topic(topic, msgtype, [qos_from_profile(p) for p in offered])
            self._recording[topic] = self.create_subscription(
                msg_class, topic, self._receiver(topic, msgtype), subscription_qos(offered),
                raw=True, event_callbacks=SubscriptionEventCallbacks(
                    message_lost=lambda info, topic=topic: self._on_lost(topic, info)))

    def _on_lost(self, topic, info):
        # The middleware's count of samples that never reached this reader (a gap a
        # writer could no longer fill): they cannot be in the bag, so it says so.
        if info.total_count_change <= 0:
            return
        self.lost[topic] = self.lost.get(topic, 0) + int(info.total_count_change)
        self.get_logger().warning(f'{topic}: {self.lost[topic]} messages lost before they '
                                  'reached the recorder', throttle_duration_sec=1.0)

    def _skip(self, topic, why):
        self._skipped.add(topic)
        self.get_logger().warn(f'{topic}: {why}')

    def _on_clock(self, msg):
        sec, nanosec = msg.clock.sec, msg.clock.nanosec
        if sec < 0 or nanosec >= 1_000_000_000:
            self.get_logger().warning(f'/clock stamp {sec} s {nanosec} ns is not a simulated '
                                      'time: ignored', throttle_duration_sec=5.0)
            return
        if self._feed_clock is not None:
            self._feed_clock(sec, nanosec)
        if not self._time_known:
            self._time_known = True
            self._first_clock_ns = sec * 1_000_000_000 + nanosec
            self._flush_held(self._first_clock_ns)

    def _write(self, topic, msgtype, data, stamp_ns):
        try:
            self.writer.write(topic, msgtype, data, stamp_ns)
        except OSError as exc:   # disk full: the bag is gone, say so once, go on
            self.failure = exc
            self._say('error', f'recording stopped, the incomplete bag removed: {exc}')

    def _flush_held(self, stamp_ns):
        held, self._held = self._held, []
        for topic, msgtype, data in held:
            if not self.writer.closed:
                self._write(topic, msgtype, data, stamp_ns)

    def _receiver(self, topic, msgtype):
        writer, clock = self.writer, self.get_clock()

        def on_message(data):
            if writer.closed:
                return
            if not self._time_known:
                # Joined a running graph: until /clock arrives the clock reads 0, a time the
                # messages do not have. Held, and written at the first simulated time known
                # (the earliest the recorder can vouch for: they came before it).
                self._held.append((topic, msgtype, bytes(data)))
                return
            self._write(topic, msgtype, data, max(clock.now().nanoseconds, self._first_clock_ns))
        return on_message

    def close(self):
        """Stop recording and finish the bag; return its path (None when it failed)."""
        if self.writer.closed:
            return self.bag_path
        taken_late = self._drain()
        if taken_late:
            self._say('info', f'{taken_late} messages still queued when told to stop: written')
        for subscription in self._recording.values():
            self.destroy_subscription(subscription)
        self.destroy_timer(self._discovery_timer)
        if self._clock_watch is not None:
            self.destroy_subscription(self._clock_watch)
        if self._held:
            self._say('warn', f'{len(self._held)} messages taken before any /clock, and none '
                              'came: written at time 0')
            self._flush_held(0)
        missing = sorted(self.wanted - set(self._recording)) if self.wanted else []
        if missing:
            self._say('warn', f'never found, not recorded: {missing}')
        total = sum(self.writer.counts.values())
        try:
            self.bag_path = self.writer.close()
        except RecordingError as exc:
            self._say('error', str(exc))
            return None
        except OSError as exc:           # disk full while finishing: the bag is removed
            self.failure = exc
            self._say('error', f'the bag could not be finished and was removed: {exc}')
            return None
        self._say('info', f'bag {self.bag_path}: {total} messages on '
                          f'{len(self.writer.counts)} topics')
        if self.lost:
            self._say('warn', f'messages lost before they reached the recorder: {self.lost}')
        return self.bag_path

    def _drain(self):
        """Take and write what every subscription still holds; return how many.

        A recorder on a loaded machine runs behind a lockstep graph: when it is told to stop,
        its subscriptions' queues still hold up to :data:`QUEUE_DEPTH` messages each that
        the middleware has delivered and acknowledged, so their writers may have dropped
        them: not taken, they would be lost with the process. Taken here the way an
        executor takes them, oldest first, and written by the topic's own callback (receive
        time: the clock as it stands, the last ``/clock`` heard).
        """
        if not self.context.ok():
            return 0   # a context shut down elsewhere: its handles cannot be taken from
        taken = 0
        for subscription in self._recording.values():
            while not self.writer.closed:
                with subscription.handle:
                    message = subscription.handle.take_message(subscription.msg_type,
                                                               subscription.raw)
                if message is None:
                    break
                subscription.callback(message[0])
                taken += 1
        return taken

    @property
    def exit_status(self):
        """1 once the bag is lost (a write or the finish failed), else 0: the process's exit
        status (:func:`aifi_msgs_py.ros.runtime.run_nodes`)."""
        lost = self.failure is not None or (self.writer.closed and self.bag_path is None)
        return 1 if lost else 0

    def _say(self, level, text):
        # After Ctrl-C the context is already shut down and /rosout is gone: stderr only.
        # One call line per severity: rclpy raises "Logger severity cannot be changed between
        # calls" when one line logs at two severities (a warn, then the info, in close()).
        if self.context.ok():
            logger = self.get_logger()
            if level == 'info':
                logger.info(text)
            elif level == 'warn':
                logger.warn(text)
            else:
                logger.error(text)
        else:
            print(f'[{level.upper()}] [{self.get_name()}]: {text}', file=sys.stderr)

    def destroy_node(self):
        if hasattr(self, 'writer'):
            self.close()
        return super().destroy_node()


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([BagRecorderNode], argv, description=USAGE, setting_groups=PARAMETER_GROUPS)


if __name__ == '__main__':
    raise SystemExit(main())
