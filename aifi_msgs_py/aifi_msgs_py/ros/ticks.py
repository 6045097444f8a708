"""Control ticks for a lockstep controller, read off ``/clock`` (nodes only; imports rclpy).

The controllers' side of the lockstep protocol, which is described once, in
``docs/lockstep.md``. :class:`ControlTicks` calls ``on_tick(now)`` for each
``/clock`` time at least one period after the last one answered, from its own
raw ``/clock`` subscription (it takes over the node's time source, so each
message is taken once per node), not from a sim-time timer, which rclpy 7.1.6's
``EventsExecutor`` can dispatch twice for one tick and then miss the next;
without ``use_sim_time`` it uses a wall timer of the period. It does not answer
the time it starts at, and when simulated time goes back it calls
``on_jump_back(now)`` and counts from the new time.

``answer=True`` publishes the node's next due time on ``lockstep/answer``
(``answer=LISTENING``: only the "I hear /clock" announcement); ``upstream``
names the answerers whose commands :meth:`ControlTicks.deliver` places on the
tick they belong to. See ``docs/lockstep.md`` for what these mean.
"""

import struct

from rclpy.clock import ClockType
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos

LISTENING = 'listening'   # answer=LISTENING: announce once, answer ticks by other means
_TOLERANCE = 1e-3  # of a period: /clock stamps are whole nanoseconds of a float time
_SLACK_NS = 1000   # a due time within this of a /clock time is due at it (float -> ns)


_CLOCK_CDR = {1: struct.Struct('<iI'), 0: struct.Struct('>iI')}  # after the 4-byte CDR header


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def take_over_time_source(node):
    """Drop the node's own ``/clock`` subscription (its TimeSource's) and return a
    ``feed(sec, nanosec)`` that sets the node's clock as that subscription did, or None.

    One subscription per node instead of two: each ``/clock`` message is taken and
    handled once (the TimeSource's was BEST_EFFORT depth 1 besides; ours is RELIABLE)."""
    source = getattr(node, '_time_source', None)
    subscription = getattr(source, '_clock_sub', None)
    if subscription is None or not hasattr(source, '_associated_clocks'):
        return None
    node.destroy_subscription(subscription)
    source._clock_sub = None

    def feed(sec, nanosec):
        time = Time(seconds=sec, nanoseconds=nanosec, clock_type=ClockType.ROS_TIME)
        source._last_time_set = time
        for clock in source._associated_clocks:
            clock.set_ros_time_override(time)
    feed.source = source
    return feed


class ControlTicks:

    def __init__(self, node, period, on_tick, on_jump_back=None, answer=False, upstream=()):
        self.node = node
        self.period = float(period)
        self._on_tick = on_tick
        self._on_jump_back = on_jump_back
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.now = self._clock_now()       # the latest time seen (s)
        self.last_tick = self.now          # the latest time answered (s)
        self._feed_clock = None
        if self.sim_time:
            # raw: a /clock message is two integers; read them without building a message
            self.subscription = node.create_subscription(
                Clock, topics.CLOCK, self._on_raw_clock, ros_qos.for_topic(topics.CLOCK),
                raw=True)
            self._feed_clock = take_over_time_source(node)
            self.timer = None
        else:
            self.subscription = None
            self.timer = node.create_timer(self.period, self._on_timer)
        self.answers = None
        self._listening_only = answer == LISTENING
        if answer and self.sim_time:
            self.answers = node.create_publisher(Header, topics.LOCKSTEP_ANSWER,
                                                 ros_qos.for_topic(topics.LOCKSTEP_ANSWER))
            self._answer = Header(frame_id=node.get_fully_qualified_name())
        self._heard_clock = False   # first announced once /clock reaches it (see _at)
        self.upstream = tuple(upstream) if self.sim_time else ()
        self._upstream_due = {}   # upstream node (full name) -> its announced due time (ns)
        self._pending = None      # a tick held until its upstream ticks are answered
        self._queued = []         # (tick ns, apply) of commands that came ahead of their tick
        self.upstream_subscription = None
        if self.upstream:
            self.upstream_subscription = node.create_subscription(
                Header, topics.LOCKSTEP_ANSWER, self._on_upstream_answer,
                ros_qos.for_topic(topics.LOCKSTEP_ANSWER))

    def _on_upstream_answer(self, msg):
        if msg.frame_id.rsplit('/', 1)[-1] not in self.upstream:
            return
        self._upstream_due[msg.frame_id] = _ns(msg.stamp)
        if self._pending is not None and self._upstream_ready(self._pending):
            pending, self._pending = self._pending, None
            self._at(pending)

    def _upstream_ready(self, now):
        """Every upstream due at or before the tick ``now`` has answered it, so every
        command it decided up to ``now`` is in."""
        held = round(now * 1e9) + _SLACK_NS
        return all(due > held for due in self._upstream_due.values())

    def deliver(self, apply):
        """Run ``apply(now)`` for a command just received from upstream, at the tick it
        belongs to (docs/lockstep.md); without a known upstream: at once, with
        the latest time handled."""
        if not self._upstream_due:
            apply(self.now)
            return
        tick = min(self._upstream_due.values())
        if tick <= round(self.now * 1e9) + _SLACK_NS:
            apply(self.now)
        else:
            self._queued.append((tick, apply))

    def _apply_queued(self):
        if self._queued:
            handled = round(self.now * 1e9) + _SLACK_NS
            ready = [a for tick, a in self._queued if tick <= handled]
            self._queued = [(tick, a) for tick, a in self._queued if tick > handled]
            for apply in ready:
                apply(self.now)

    @property
    def next_due(self):
        """The earliest simulated time (s) the next tick can fall on."""
        return self.last_tick + self.period * (1.0 - _TOLERANCE)

    def _publish_answer(self):
        if self._listening_only:
            return
        if self.answers is not None and self._heard_clock:
            convert.set_time(self._answer.stamp, self.next_due)
            self.answers.publish(self._answer)

    def _clock_now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_clock(self, msg):
        self._at(convert.time_to_stamp(msg.clock))

    def _on_raw_clock(self, data):
        sec, nanosec = _CLOCK_CDR[data[1] & 1].unpack_from(data, 4)
        if sec < 0 or nanosec >= 1_000_000_000:
            # Simulated time starts at 0: such a stamp is no time at all (rclpy's Time
            # raises on it, which took the node down). Dropped, changing nothing.
            self.node.get_logger().warning(
                f'/clock stamp {sec} s {nanosec} ns is not a simulated time (negative, or '
                'nanoseconds past a second): ignored', throttle_duration_sec=5.0)
            return
        if self._feed_clock is not None:
            self._feed_clock(sec, nanosec)
        self._at(sec + nanosec / 1_000_000_000)   # == convert.time_to_stamp

    def _on_timer(self):
        self._at(self._clock_now())

    def _at(self, now):
        if not self._heard_clock:
            # Announce only once /clock reaches this node: the simulator holds its ticks
            # until every answerer it has matched has announced, so none misses a tick.
            self._heard_clock = True
            if self._listening_only and self.answers is not None:
                self._answer.stamp.sec, self._answer.stamp.nanosec = -1, 0
                self.answers.publish(self._answer)
            if now <= self.now + 1e-9 or now - self.last_tick < self.period * (1 - _TOLERANCE):
                self._publish_answer()
        if now < self.now - 1e-9:
            self.now = self.last_tick = now
            self._pending, self._queued = None, []
            if self._on_jump_back is not None:
                self._on_jump_back(now)
            self._publish_answer()
            return
        if now - self.last_tick >= self.period * (1.0 - _TOLERANCE):
            if self.upstream and not self._upstream_ready(now):
                self._pending = now     # taken when the upstream's answer comes
                return
            self.now = self.last_tick = now
            self._apply_queued()        # the upstream's commands of this tick act in it
            self._on_tick(now)
            self._publish_answer()
        else:
            self.now = now
        self._apply_queued()

    def restart(self):
        """Count the period afresh from the latest time seen (the next tick one period on).

        A caller that then decides at once, out of turn (planner_node at a trip's
        start), calls :meth:`begin_out_of_turn` first and :meth:`restart` after."""
        if self.timer is not None:
            self.timer.reset()
            self.now = self._clock_now()
        self.last_tick = self.now
        self._publish_answer()

    def begin_out_of_turn(self):
        """Say that what this node publishes next belongs to the current tick (answered
        by the :meth:`restart` that follows)."""
        if self.answers is not None and self._heard_clock and not self._listening_only:
            convert.set_time(self._answer.stamp, self.now)
            self.answers.publish(self._answer)

    def destroy(self):
        if self.subscription is not None:
            self.node.destroy_subscription(self.subscription)
        if self._feed_clock is not None:   # give the node its own /clock subscription back
            self._feed_clock.source._subscribe_to_clock_topic()
            self._feed_clock = None
        if self.timer is not None:
            self.node.destroy_timer(self.timer)
        if self.answers is not None:
            self.node.destroy_publisher(self.answers)
        if self.upstream_subscription is not None:
            self.node.destroy_subscription(self.upstream_subscription)
