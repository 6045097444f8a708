"""The launcher's own rclpy node: it watches the graph come up and ``/clock`` go on.

:class:`GraphWatcher` sees which publishers, subscriptions and services each
node of the launch has (bring-up is ordered on them: sim_node paused, the
controllers up, then ``paused`` false through sim_node's parameter service) and
follows ``/clock`` for ``--duration`` and the real-time factor it reports.

Two views of the graph say which node has an endpoint, and they can disagree. By node
name (``get_publisher_names_and_types_by_node``) the rmw graph cache takes the FIRST node
of that name and namespace it holds, in any participant: another node of the same full
name on the domain (one left over by an earlier run, or a test's node whose constructor
raised and which is not destroyed yet) hides the launched node's endpoints. By topic
(``get_publishers_info_by_topic``) each endpoint is named with the node of its own
participant. So an endpoint counts as there when either view has it on ``spec``'s node;
a disagreement is reported once. And a node seen up stays up: its endpoints are created
once and never destroyed, so the graph needs to be up only once (a node that dies is the
supervisor's to see, not the graph's).
"""

import time

from aifi_learning.launch.config import READY_PUBLISHERS, READY_SUBSCRIPTIONS, _join, _ns

class Refused(RuntimeError):
    """A node refused a parameter the launcher set (another node of its name on the domain
    may have answered)."""


class GraphWatcher:
    """The launcher's eye on the graph: an rclpy node on ``executor`` (its own, or the
    composed graph's) that checks what each node serves and follows ``/clock``."""

    def __init__(self, node, executor, say=None):
        from rosgraph_msgs.msg import Clock

        from aifi_msgs_py import topics
        from aifi_msgs_py.ros import qos as ros_qos
        self.node, self.executor = node, executor
        self.say = say             # say(text): where a disagreement of the views is reported
        self.clock = None          # latest /clock (s)
        self._clients = {}
        self._up = set()           # (name, namespace) of the nodes seen up: they stay up
        self._reported = set()     # the disagreements already reported

        self._waiting = None       # (simulated end, wall deadline, Future) of spin_until_clock

        def on_clock(msg):
            self.clock = msg.clock.sec + msg.clock.nanosec * 1e-9
            if self._waiting is not None:
                end, deadline, future = self._waiting
                if (self.clock >= end - 1e-9 or time.monotonic() >= deadline) and \
                        not future.done():
                    future.set_result(self.clock)
        node.create_subscription(Clock, topics.CLOCK, on_clock, ros_qos.for_topic(topics.CLOCK))

    def spin_until_clock(self, end, timeout_sec):
        """Spin until ``/clock`` reaches ``end``, ``timeout_sec`` wall s pass or :meth:`wake`;
        True if simulated time reached ``end``.

        The executor's own loop (C++ for the EventsExecutor) instead of one ``spin_once``
        call per message from Python: a composed graph runs its callbacks without a Python
        round trip each (about 10 % of its time). That loop returns only once its future
        is done (on a busy graph its timeout is not enough), so the /clock callback also
        ends it at the wall deadline, and a signal through :meth:`wake`."""
        from rclpy.task import Future
        future = Future()
        self._waiting = (end, time.monotonic() + timeout_sec, future)
        try:
            self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
        finally:
            self._waiting = None
        return self.clock is not None and self.clock >= end - 1e-9

    def wake(self):
        """End a :meth:`spin_until_clock` now (from a signal handler)."""
        waiting = self._waiting
        if waiting is not None and not waiting[2].done():
            waiting[2].set_result(self.clock)

    def _client(self, srv_type, name):
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, name)
        return self._clients[name]

    def _topics(self, spec, kind='publisher'):
        """The topics ``spec``'s node publishes (or subscribes to) by node name; None: no such
        node yet."""
        from rclpy.impl.implementation_singleton import rclpy_implementation
        by_node = (self.node.get_publisher_names_and_types_by_node if kind == 'publisher' else
                   self.node.get_subscriber_names_and_types_by_node)
        try:
            pairs = by_node(spec.name, _ns(spec.namespace))
        except rclpy_implementation.NodeNameNonExistentError:
            return None
        return {name for name, _ in pairs}

    def _on_topic(self, spec, topic, kind):
        """Whether, by topic, ``topic`` has a publisher (subscription) of ``spec``'s node."""
        endpoints = (self.node.get_publishers_info_by_topic if kind == 'publisher' else
                     self.node.get_subscriptions_info_by_topic)(topic)
        return any(e.node_name == spec.name and e.node_namespace == _ns(spec.namespace)
                   for e in endpoints)

    def _lacking(self, spec, kind, wanted, by_node):
        """``'<kind> <topic>'`` of each of ``wanted`` that neither view has on ``spec``'s node;
        one the by-node view lacks but the by-topic view has is reported."""
        gone, hidden = [], []
        for topic in wanted:
            if topic in by_node:
                continue
            if self._on_topic(spec, topic, kind):
                hidden.append(topic)
            else:
                gone.append(f'{kind} {topic}')
        if hidden:
            self._report_hidden(spec, kind, hidden)
        return gone

    def _report_hidden(self, spec, kind, topics):
        key = (spec.label, kind, tuple(topics))
        if self.say is None or key in self._reported:
            return
        self._reported.add(key)
        full = (_ns(spec.namespace), spec.name)
        same = sum(1 for name, ns in self.node.get_node_names_and_namespaces()
                   if (ns, name) == full)
        self.say(f'graph views disagree on {spec.label}: by topic it has {kind} '
                 f'{", ".join(topics)}, by node name not; {same} node(s) named '
                 f'{_join(spec.namespace, spec.name)} on the graph')

    def missing(self, spec):
        """What of ``spec``'s node is not on the graph yet (empty when it is up, and from then
        on)."""
        from rcl_interfaces.srv import SetParameters
        from std_srvs.srv import Trigger
        key = (spec.name, _ns(spec.namespace))
        if key in self._up:
            return []
        published = self._topics(spec)
        if published is None:
            return [f'node {_join(spec.namespace, spec.name)}']
        if spec.name == 'sim_node':
            wanted = ['/clock'] + [_join(ns, 'ground_truth/odom') for ns in spec.fish]
            services = [(Trigger, _join(spec.namespace, 'reset')),
                        (SetParameters, _join(spec.namespace, 'sim_node/set_parameters'))]
        else:
            wanted = [_join(spec.namespace, t) for t in READY_PUBLISHERS.get(spec.name, ())]
            services = []
        gone = self._lacking(spec, 'publisher', wanted, published)
        if spec.name in READY_SUBSCRIPTIONS:
            subscribed = self._topics(spec, 'subscription') or set()
            gone += self._lacking(spec, 'subscription', sorted({
                t if t.startswith('/') else _join(ns, t)
                for t in READY_SUBSCRIPTIONS[spec.name] for ns in spec.fish}), subscribed)
        gone += [f'service {name}' for srv, name in services
                 if not self._client(srv, name).service_is_ready()]
        if not gone:
            self._up.add(key)
        return gone

    def wait_until_up(self, specs, timeout, check=lambda: None, report=None, every=10.0):
        """Spin until every node of ``specs`` is up; ``check()`` may raise (a node died).

        Returns the wall seconds it took; raises ``TimeoutError`` naming what is missing.
        ``report(text)``, if given, is told what is still missing every ``every`` s of the
        wait: a slow bring-up says what it waits for before the timeout does."""
        started = time.monotonic()
        next_report = started + every
        while True:
            missing = {spec.label: self.missing(spec) for spec in specs}
            missing = {k: v for k, v in missing.items() if v}
            if not missing:
                return time.monotonic() - started
            check()
            now = time.monotonic()
            if now - started > timeout:
                raise TimeoutError(f'not up after {timeout:g} s: {_missing_text(missing)}')
            if report is not None and now >= next_report:
                report(f'still waiting after {now - started:.0f} s for {_missing_text(missing)}')
                next_report = now + every
            self.executor.spin_once(timeout_sec=0.05)

    def set_paused(self, sim_spec, paused, timeout=10.0, check=lambda: None):
        """Set sim_node's ``paused`` through its parameter service, as ``ros2 param set`` would."""
        from rcl_interfaces.srv import SetParameters

        from aifi_msgs_py.ros.calls import call_until_answered
        from aifi_msgs_py.ros.remote_params import parameter_msg
        name = _join(sim_spec.namespace, 'sim_node/set_parameters')
        answer = call_until_answered(self.executor, self._client(SetParameters, name),
                                     SetParameters.Request(
                                         parameters=[parameter_msg('paused', bool(paused))]),
                                     timeout, check=check)
        if answer is None:
            raise TimeoutError(f'{name}: no answer within {timeout:g} s')
        result = answer.results[0]
        if not result.successful:
            raise Refused(f'{name} refused paused := {paused}: {result.reason}')


def _missing_text(missing):
    """``{label: [what]}`` of the nodes not up yet, as one line."""
    return '; '.join(f'{label}: no {", ".join(what)}' for label, what in missing.items())


# -- running ----------------------------------------------------------------------------------
