"""What every Aifi executable does around its node(s) (nodes only; imports rclpy).

``run_nodes`` is the ``main()`` shape of ros2/demos (jazzy): default DDS to
loopback, ``rclpy.init`` with the command line, build the node(s), spin,
and leave quietly on Ctrl-C or an external shutdown, destroying the nodes
first. Several nodes passed together are *composed*: they share one
executor in one process.
"""

import argparse
import signal
import sys
import threading
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from aifi_msgs_py.env import confine_dds

EXECUTORS = ('events', 'single')


def make_executor(kind='events', context=None):
    """An executor of ``kind``: ``events`` (rclpy.experimental.EventsExecutor,
    ~10x cheaper per message here) or ``single`` (SingleThreadedExecutor).

    MultiThreadedExecutor is not offered: with a ``/clock`` subscription it
    starves timers on Jazzy.
    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {kind!r}; choose one of {EXECUTORS}')


def warn_undecodable(node, topic, exc):
    """A node's warning for a raw message its CDR reader (:mod:`aifi_msgs_py.cdr`) could not
    decode: the message is dropped, the node goes on."""
    node.get_logger().warn(f'{topic}: dropped an undecodable message: {exc}',
                           throttle_duration_sec=5.0)


def split_ros_args(argv, description):
    """Parse our own ``--help``/``--executor`` and hand the rest (``--ros-args`` ...) to rclpy."""
    argv = list(sys.argv if argv is None else argv)
    ours = argv[1:]
    if '--ros-args' in ours:
        ours = ours[:ours.index('--ros-args')]
    parser = argparse.ArgumentParser(
        prog=argv[0].rsplit('/', 1)[-1], description=description,
        epilog='ROS arguments follow --ros-args, e.g. --ros-args -r __ns:=/aifi '
               '-p use_sim_time:=true --params-file FILE')
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help='executor to spin on (default: events)')
    options = parser.parse_args(ours)
    return options, argv


def _stop_on_signals(stop, signals=(signal.SIGINT, signal.SIGTERM)):
    """Make ``signals`` set ``stop`` (instead of rclpy's handler, which shuts the context
    down at once, under a callback that may be publishing: with rclpy 7.1.6's
    EventsExecutor that logged "publisher's context is invalid" as FATAL, or crashed
    spin_once, when a lockstep node got Ctrl-C mid-tick). The callback in progress ends
    normally; the loop sees ``stop`` and the nodes are destroyed before the shutdown."""
    for sig in signals:
        signal.signal(sig, lambda *_: stop.set())


def run_nodes(factories, argv=None, description=''):
    """Build each node with its zero-argument factory, spin them on one executor, clean up."""
    options, argv = split_ros_args(argv, description)
    confine_dds()
    stop = threading.Event()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    _stop_on_signals(stop)
    nodes = []
    try:
        try:
            nodes = [factory() for factory in factories]
        except (ValueError, OSError) as exc:
            # A node that cannot start on the input it was given (a missing or corrupt
            # file, a bad parameter) says so and exits non-zero, without a traceback.
            print(f'{Path(argv[0]).name}: cannot start: {exc}', file=sys.stderr)
            return 1
        executor = make_executor(options.executor)
        for node in nodes:
            executor.add_node(node)
        # Not executor.spin(): rclpy 7.1.6's EventsExecutor.spin() ignores SIGINT once
        # spinning and keeps a core busy. Spinning towards a future that never completes,
        # 0.1 s at a time, stays in the executor's own (C++) loop between messages, where a
        # spin_once per message went back through Python each time, and still sees ``stop``
        # (set by a signal) within 0.1 s.
        never = Future()
        while rclpy.ok() and not stop.is_set():
            executor.spin_until_future_complete(never, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
