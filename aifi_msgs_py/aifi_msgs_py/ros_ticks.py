"""Control ticks for a lockstep controller, read off ``/clock`` (nodes only; imports rclpy).

In lockstep ``sim_node`` takes its next tick only once the controller has
answered the current one, so a controller must answer every ``/clock`` tick
exactly once. A sim-time timer (``create_timer`` on ``/clock``) does not
guarantee that under rclpy 7.1.6's ``EventsExecutor``: its timers manager
re-checks timers from clock-jump callbacks and from an update it queues after
each dispatch, and when both see the timer due before it is dispatched, the
timer is dispatched twice; ``rcl_timer_call`` does not check that a timer is
due, so the second call uses up the *next* period and the next tick goes
unanswered (sim_node then waits its ``lockstep_timeout``). It happens when a
``/clock`` message arrives between a dispatch and that queued update: with a
command answered ahead of the timer, or at random with nodes in separate
processes.

:class:`ControlTicks` avoids the timer: with ``use_sim_time`` it subscribes
to ``/clock`` itself (raw: the two integers read off the CDR bytes, no message
built; and in place of the node's TimeSource subscription, whose job of setting
the node's clock it takes over, so a message is taken once per node) and calls ``on_tick(now)`` from that subscription, with
the message's time (the node's own clock may not have taken the same message
yet), for each ``/clock`` time at least one period after the last one
answered. Without ``use_sim_time`` it calls ``on_tick`` from a wall timer of
the period, with the node's clock. As a sim-time timer did, it does not
answer the time it starts at (a simulator's tick 0 needs no answer), and when
simulated time goes back it calls ``on_jump_back(now)`` and counts from the
new time, answering one period later.

Lockstep answers (``answer=True``). A controller whose ticks are slower than the
simulator's (behaviour_node's decisions, planner_node's) tells the simulator when
it next has to be waited for: on ``lockstep/answer`` (std_msgs/Header,
TRANSIENT_LOCAL, so a simulator that matches late still gets it) it publishes the
earliest ``/clock`` time its next tick can fall on (``stamp``) and its full node
name (``frame_id``): once when the first ``/clock`` reaches it, after each ``on_tick`` has run (so after
everything the tick published), at :meth:`restart` and after a jump back.
``sim_node`` in lockstep does not take the tick after time t until every answerer
it knows has said it is next due after t. ``answer=LISTENING`` (swim_pattern_node,
which answers every tick with its tail command) publishes only the first
announcement, with ``stamp.sec`` = -1: "I hear /clock".

Upstream (``upstream=('behaviour_node',)``): the answerers, in the node's
namespace, whose commands this node takes. Their answers say which tick a command
that arrives belongs to: one sent at the upstream's tick m (the first ``/clock``
time at or after the due time it last announced) arrives after that announcement
and before its next one (one node's messages to another come in the order they were
sent). :meth:`deliver` applies such a command once this node has handled tick m
(at once if it has, else right after it does: never earlier, even when the command
overtook ``/clock`` m), with ``now = m``; and a tick t of this node waits until
every upstream tick before t is answered, so every command of those ticks is in.
So a command of tick m counts from this node's first tick after m, whatever the
executor, process layout or scheduling. See :mod:`aifi_sim.sim_node` for the whole
protocol.
"""

import struct

from rclpy.clock import ClockType
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from aifi_msgs_py import convert, ros_qos, topics

LISTENING = 'listening'   # answer=LISTENING: announce once, answer ticks by other means
_TOLERANCE = 1e-3  # of a period: /clock stamps are whole nanoseconds of a float time
_SLACK_NS = 1000   # a due time within this of a /clock time is due at it (float -> ns)


_CLOCK_CDR = {1: struct.Struct('<iI'), 0: struct.Struct('>iI')}  # after the 4-byte CDR header


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _take_over_time_source(node):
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
            self._feed_clock = _take_over_time_source(node)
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
        if self._pending is not None and self._upstream_ready():
            pending, self._pending = self._pending, None
            self._at(pending)

    def _upstream_ready(self):
        """Every upstream tick up to the latest /clock time handled (before the held one)
        has been answered."""
        handled = round(self.now * 1e9) + _SLACK_NS
        return all(due > handled for due in self._upstream_due.values())

    def deliver(self, apply):
        """Run ``apply(now)`` for a command just received from upstream, at the tick it
        belongs to (see the module docstring); without a known upstream: at once, with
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
            if self.upstream and not self._upstream_ready():
                self._pending = now     # taken when the upstream's answer comes
                return
            self.now = self.last_tick = now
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
