"""Starting a school through ROS as a border trip starts: ``aifi evaluate --fish N --via-ros``.

A graph left to start running by itself does not swim the in-process school
(:class:`~aifi_learning.harness.in_process_school.InProcessSchool`): there every planner
takes its first decision at t = 0, before the first control tick; in the graph a
``planner_node`` first decides one ``decision_period`` after it hears ``/clock``, so each
fish runs ``behaviour_node``'s ``initial_behaviour`` (find-wall) for the first period
instead of its planner's choice, and the school parts from the in-process one within
the first second.

:class:`SchoolStartClient` starts the graph the way
:meth:`~aifi_learning.ros_clients.border_trainer.BorderTripClient.run_trip` starts a trip,
for every fish at once, through standard interfaces only: with ``sim_node`` built
``paused``, ``reset`` holds the world at its tick 0 (time t0); then, fish by fish,
``behaviour_node/reset`` and ``swim_pattern_node/reset`` (the controllers afresh, wander
seeded with behaviour_node's ``seed``, as in-process) and ``cognitive/end_trip`` (the first
decision at once, on t0, and the planner's ticks counted from t0); once every fish's
first decision is on ``cognitive/state`` and ``behaviour/command``, ``paused`` false.
Then the graph swims the in-process school decision for decision (tests/test_school.py).

With ``depths`` (each fish on a level of its own, ``aifi evaluate --fish N --levels``) it
first waits until each fish's planner_node's task set-up has landed: behaviour_node's
``keep_level.desired_depth``, read through its ``get_parameters``, is the fish's level. In
process the levels are set before the first tick; a world let go sooner would pull every
fish toward behaviour_node's default depth for a while.
"""

import time

from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from rclpy.parameter import parameter_value_to_python
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String, UInt8
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, coordination, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_learning.ros_clients.border_trainer import (DEFAULT_TIMEOUT, BorderRosError,
                                                      call_service, set_parameters, trigger,
                                                      wait_for_services)


def _prefix(namespace):
    return '/' + namespace.strip('/') + '/' if namespace.strip('/') else '/'


class SchoolStartClient:
    """Starts the fish under ``namespaces`` of one ``sim_node`` (under ``sim_namespace``) on
    the same tick, each with its first decision at t0 (module docstring); ``depths``: each
    fish's level (m), in the order of ``namespaces``, or None."""

    def __init__(self, node, executor, namespaces, sim_namespace='/', timeout=DEFAULT_TIMEOUT,
                 depths=None):
        self.node, self.executor, self.timeout = node, executor, float(timeout)
        if depths is not None and len(depths) != len(namespaces):
            raise ValueError(f'{len(depths)} depths for {len(namespaces)} fish')
        sim = _prefix(sim_namespace)
        self.sim_params = node.create_client(SetParametersAtomically,
                                             sim + 'sim_node/set_parameters_atomically')
        self.reset = node.create_client(Trigger, sim + topics.RESET_SERVICE)
        self.fish = [_prefix(ns) for ns in namespaces]
        self.controller_resets = [node.create_client(Trigger, ns + name) for ns in self.fish
                                  for name in (topics.BEHAVIOUR_RESET_SERVICE,
                                               topics.SWIM_PATTERN_RESET_SERVICE)]
        self.end_trips = [node.create_client(Trigger, ns + topics.COGNITIVE_END_TRIP_SERVICE)
                          for ns in self.fish]
        self.depths = {} if depths is None else {
            node.create_client(GetParameters, ns + coordination.SOURCE_NODE + '/get_parameters'):
            float(d) for ns, d in zip(self.fish, depths)}
        self.clock = None
        self.states = {ns: 0 for ns in self.fish}
        self.commands = {ns: 0 for ns in self.fish}
        qos = ros_qos.for_topic

        def on_clock(msg):
            self.clock = convert.time_to_stamp(msg.clock)
        node.create_subscription(Clock, topics.CLOCK, on_clock, qos(topics.CLOCK))
        for ns in self.fish:
            node.create_subscription(UInt8, ns + topics.COGNITIVE_STATE,
                                     lambda m, ns=ns: self._count(self.states, ns),
                                     qos(topics.COGNITIVE_STATE))
            node.create_subscription(String, ns + topics.BEHAVIOUR_COMMAND,
                                     lambda m, ns=ns: self._count(self.commands, ns),
                                     qos(topics.BEHAVIOUR_COMMAND))

    @staticmethod
    def _count(counts, ns):
        counts[ns] += 1

    def _clients(self):
        return [self.sim_params, self.reset, *self.controller_resets, *self.end_trips,
                *self.depths]

    def wait_until_ready(self):
        """Every service there, and each fish's level set on its behaviour_node."""
        wait_for_services(self.executor, self._clients(), self.timeout)
        for client, depth in self.depths.items():
            deadline = time.monotonic() + self.timeout
            while (held := self._desired_depth(client)) != depth:
                if time.monotonic() > deadline:
                    raise BorderRosError(
                        f'{client.srv_name}: {coordination.DESIRED_DEPTH} is {held}, not the '
                        f"task's {depth:g}, after {self.timeout:g} s (planner_node's task "
                        'set-up did not land)')
                self.executor.spin_once(timeout_sec=0.05)

    def _desired_depth(self, client):
        answer = call_service(self.executor, client,
                              GetParameters.Request(names=[coordination.DESIRED_DEPTH]),
                              f'get {coordination.DESIRED_DEPTH}', self.timeout, resend=True)
        return parameter_value_to_python(answer.values[0]) if answer.values else None

    def _trigger(self, client, what):
        return trigger(self.executor, client, what, self.timeout)

    def _set_paused(self, paused):
        set_parameters(self.executor, self.sim_params, {'paused': bool(paused)},
                       f'paused := {paused}', self.timeout)

    def start(self):
        """Reset the world paused, every fish's controllers, take every planner's first
        decision on the reset world's tick 0, then let the world go; returns t0 (s)."""
        self._set_paused(True)
        message = self._trigger(self.reset, 'reset')
        t0 = topics.reset_reply_time(message)
        if t0 is None:
            raise BorderRosError(f'{self.reset.srv_name}: no reset time in {message!r}')
        for client in self.controller_resets:
            self._trigger(client, 'reset')
        for ns in self.fish:
            self.states[ns] = self.commands[ns] = 0
        for client in self.end_trips:
            self._trigger(client, 'end the trip')
        deadline = time.monotonic() + self.timeout
        while not all(self.states[ns] and self.commands[ns] for ns in self.fish):
            if time.monotonic() > deadline:
                late = [ns for ns in self.fish if not (self.states[ns] and self.commands[ns])]
                raise BorderRosError(f'no first decision from {", ".join(late)} within '
                                     f'{self.timeout:g} s')
            self.executor.spin_once(timeout_sec=0.01)
        for _ in range(5 * len(self.fish)):   # let each behaviour_node take its command
            self.executor.spin_once(timeout_sec=0.0)
        self._set_paused(False)
        return t0
