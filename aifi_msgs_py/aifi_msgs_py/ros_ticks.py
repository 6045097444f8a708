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
to ``/clock`` itself and calls ``on_tick(now)`` from that subscription, with
the message's time (the node's own clock may not have taken the same message
yet), for each ``/clock`` time at least one period after the last one
answered. Without ``use_sim_time`` it calls ``on_tick`` from a wall timer of
the period, with the node's clock. As a sim-time timer did, it does not
answer the time it starts at (a simulator's tick 0 needs no answer), and when
simulated time goes back it calls ``on_jump_back(now)`` and counts from the
new time, answering one period later.
"""

from rosgraph_msgs.msg import Clock

from aifi_msgs_py import convert, ros_qos, topics

_TOLERANCE = 1e-3  # of a period: /clock stamps are whole nanoseconds of a float time


class ControlTicks:

    def __init__(self, node, period, on_tick, on_jump_back=None):
        self.node = node
        self.period = float(period)
        self._on_tick = on_tick
        self._on_jump_back = on_jump_back
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.now = self._clock_now()       # the latest time seen (s)
        self.last_tick = self.now          # the latest time answered (s)
        if self.sim_time:
            self.subscription = node.create_subscription(
                Clock, topics.CLOCK, self._on_clock, ros_qos.for_topic(topics.CLOCK))
            self.timer = None
        else:
            self.subscription = None
            self.timer = node.create_timer(self.period, self._on_timer)

    def _clock_now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def _on_clock(self, msg):
        self._at(convert.time_to_stamp(msg.clock))

    def _on_timer(self):
        self._at(self._clock_now())

    def _at(self, now):
        if now < self.now - 1e-9:
            self.now = self.last_tick = now
            if self._on_jump_back is not None:
                self._on_jump_back(now)
            return
        self.now = now
        if now - self.last_tick >= self.period * (1.0 - _TOLERANCE):
            self.last_tick = now
            self._on_tick(now)

    def restart(self):
        """Count the period afresh from the latest time seen (the next tick one period on)."""
        if self.timer is not None:
            self.timer.reset()
            self.now = self._clock_now()
        self.last_tick = self.now

    def destroy(self):
        if self.subscription is not None:
            self.node.destroy_subscription(self.subscription)
        if self.timer is not None:
            self.node.destroy_timer(self.timer)
