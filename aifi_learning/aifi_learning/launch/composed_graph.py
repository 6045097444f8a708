"""Composition: several Aifi nodes in one process, on one executor, own context.

:class:`ComposedGraph` is what the demo, the benchmark and the node tests use
to run a graph in-process (and what ``aifi --composed`` will build on): a
fresh ``rclpy`` context initialised on the given domain (DDS defaulted to
loopback first), the nodes built inside it, one executor, and helpers that
spin until a condition holds on simulated time. Use it as a context manager;
leaving it destroys the nodes and shuts the context down.

Ctrl-C. rclpy's signal handlers are not installed: they shut the context
down under the running callbacks (the executor then fails with a bare
``RuntimeError`` from pybind11). Instead, while the graph is open and nobody
else handles SIGINT (the launcher does, itself), a Ctrl-C is *deferred*: it
is remembered, the spin in progress is ended, and ``KeyboardInterrupt`` is
raised where the spin returns, never inside a node's callback (where the
executor would log it as a FATAL error with a traceback). The block is then
left through ``__exit__``, the nodes destroyed in order.

    with ComposedGraph(domain_id=42) as graph:
        sim = graph.add(SimNode, namespace='aifi', parameters={'lockstep': True})
        graph.add(TailBeatNode, namespace='aifi', sim_time=True)
        graph.spin_until_sim_time(sim, 10.0)
"""

import signal
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from aifi_msgs_py import convert, topics
from aifi_msgs_py.env import confine_dds
from aifi_msgs_py.ros.runtime import make_executor


class _DeferredInterrupt:
    """An executor whose spins end early on Ctrl-C and then raise ``KeyboardInterrupt``.

    Wraps the graph's executor (everything else is passed through). The SIGINT
    handler only sets a flag and cancels the future being spun towards, so no
    callback is interrupted half-way.
    """

    def __init__(self, executor):
        self._executor = executor
        self._spinning_on = None
        self.interrupted = False

    def __getattr__(self, name):
        return getattr(self._executor, name)

    def on_sigint(self, *_):
        self.interrupted = True
        future = self._spinning_on
        if future is not None and not future.done():
            future.cancel()

    def _raise_if_interrupted(self):
        if self.interrupted:
            self.interrupted = False
            raise KeyboardInterrupt

    def spin_once(self, timeout_sec=None):
        self._raise_if_interrupted()
        self._executor.spin_once(timeout_sec=timeout_sec)
        self._raise_if_interrupted()

    def spin_until_future_complete(self, future, timeout_sec=None):
        self._raise_if_interrupted()
        self._spinning_on = future
        try:
            self._executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
        finally:
            self._spinning_on = None
        self._raise_if_interrupted()


class ComposedGraph:

    def __init__(self, domain_id=None, executor='events'):
        confine_dds()
        self.context = Context()
        options = {} if domain_id is None else {'domain_id': domain_id}
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO,
                   **options)
        self.executor = _DeferredInterrupt(make_executor(executor, context=self.context))
        self._previous_sigint = None
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous_sigint = signal.signal(signal.SIGINT, self.executor.on_sigint)
        self.nodes = []
        self._clock_node = None
        self.clock = 0.0

    def add(self, node_class, namespace='', parameters=None, sim_time=False, **kwargs):
        """Build ``node_class`` in this graph's context and put it on the executor."""
        overrides = [Parameter(k, value=v) for k, v in (parameters or {}).items()]
        if sim_time:
            overrides.append(Parameter('use_sim_time', value=True))
        node = node_class(context=self.context, namespace=namespace,
                          parameter_overrides=overrides, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name):
        """A bare node for test probes and clients (put on the executor)."""
        node = rclpy.create_node(name, context=self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def _watch_clock(self):
        if self._clock_node is None:
            self._clock_node = self.node('composed_graph_clock')
            self._clock_waiters = []

            def on_clock(msg):
                self.clock = convert.time_to_stamp(msg.clock)
                for target, future in list(self._clock_waiters):
                    if self.clock >= target - 1e-9 and not future.done():
                        future.set_result(self.clock)
            self._clock_node.create_subscription(Clock, topics.CLOCK, on_clock, 10)

    def spin_until_sim_time(self, target, timeout_sec=120.0):
        """Spin until ``/clock`` reaches ``target`` seconds; return the wall time taken.

        Raises ``TimeoutError`` when the simulated time did not get there.
        """
        self._watch_clock()
        future = Future()
        self._clock_waiters.append((target, future))
        start = time.perf_counter()
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
        self._clock_waiters.remove((target, future))
        if not future.done():
            raise TimeoutError(f'simulated time {self.clock:.3f} s did not reach {target} s '
                               f'within {timeout_sec} s of wall time')
        return time.perf_counter() - start

    def spin_until(self, predicate, timeout_sec=30.0):
        """Spin until ``predicate()`` holds; return whether it did."""
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_future(self, future, timeout_sec=30.0):
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_sec)
        if not future.done():
            raise TimeoutError(f'no answer within {timeout_sec} s')
        return future.result()

    def close(self):
        for node in reversed(self.nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.nodes = []
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
        if self._previous_sigint is not None:
            signal.signal(signal.SIGINT, self._previous_sigint)
            self._previous_sigint = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_tail_beat(duration, seed=0, start_pose=(0.5, 1.0, 0.0, 0.5), beat=None,
                  domain_id=None, executor='events', tank_file=''):
    """Bring up ``sim_node`` (lockstep) with the scripted ``tail_beat``, composed.

    Runs ``duration`` simulated seconds and returns ``(odometry, wall_seconds)``
    where ``odometry`` is the list of :class:`~aifi_msgs_py.readings.GroundTruth`
    received on ``ground_truth/odom`` (the overhead camera: this is evaluation).
    """
    from nav_msgs.msg import Odometry

    from aifi_msgs_py.ros import qos as ros_qos
    from aifi_sim.sim_node import SimNode
    from aifi_sim.tail_beat_node import TailBeatNode

    with ComposedGraph(domain_id=domain_id, executor=executor) as graph:
        graph.add(SimNode, namespace='aifi', parameters={
            'lockstep': True, 'seed': int(seed), 'tank_file': tank_file,
            'start_poses': [float(v) for v in start_pose]})
        graph.add(TailBeatNode, namespace='aifi', sim_time=True, parameters=beat or {})
        odometry = []
        probe = graph.node('odometry_recorder')
        probe.create_subscription(
            Odometry, '/aifi/' + topics.GROUND_TRUTH_ODOM,
            lambda msg: odometry.append(convert.ground_truth_from_odom(msg)),
            ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        wall = graph.spin_until_sim_time(duration, timeout_sec=max(120.0, 10 * duration))
    return odometry, wall
