"""What every Aifi executable does around its node(s) (nodes only; imports rclpy).

``run_nodes`` is the ``main()`` shape of ros2/demos (jazzy): default DDS to
loopback, ``rclpy.init`` with the command line, build the node(s), spin,
and leave quietly on Ctrl-C or an external shutdown, destroying the nodes
first. Several nodes passed together are *composed*: they share one
executor in one process.

The command line. ``--help`` lists the node's parameters (its setting groups,
passed to :func:`run_nodes`) with their types, defaults, ranges and
descriptions, without starting ROS. A node that cannot start on what it was
given — a ``--params-file`` that cannot be read or is not YAML, a value out of
range or of the wrong type (from a file or ``-p``), a missing or corrupt data
file — says so in one line on stderr, naming the file or parameter, and exits
with status 1, without a traceback.
"""

import argparse
import functools
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import rclpy
import rclpy.node
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from aifi_msgs_py.env import confine_dds
from aifi_msgs_py.topics import DELIVERY_WAIT_S

EXECUTORS = ('events', 'single')
_EVERY_NODES_TOPICS = ('/rosout', '/parameter_events')


def destroyed_if_it_fails(init):
    """For a node's ``__init__``: if it raises after ``Node.__init__`` has run (a parameter
    refused, a data file that cannot be read), the node is destroyed before the error goes
    on (by rclpy's ``Node.destroy_node``: the node's own override would tear down what
    was never built). Otherwise the half-built node stays on the graph, under its name, until Python
    collects it: the traceback holds it, in a cycle, maybe for minutes. Another node of that
    full name hides this one from queries by node name (the rmw graph cache answers with the
    first it holds), and a launcher waiting for it waits on."""
    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        try:
            init(self, *args, **kwargs)
        except BaseException:
            if getattr(self, 'handle', None) is not None:   # Node.__init__ ran
                # rclpy's own: a node's override tears down what its __init__ did not build
                rclpy.node.Node.destroy_node(self)
            raise
    return __init__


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


def program_name(argv):
    """The executable's name (``planner_node``, also for ``python -m ...planner_node``)."""
    name = Path(argv[0]).name if argv else 'node'
    return name[:-3] if name.endswith('.py') else name


def split_ros_args(argv, description, parameters=None):
    """Parse our own ``--help``/``--executor`` and hand the rest (``--ros-args`` ...) to rclpy.

    ``parameters``: the help text of the node's parameters (or a callable giving it,
    called only for ``--help``), listed after the options."""
    argv = list(sys.argv if argv is None else argv)
    ours = argv[1:]
    if '--ros-args' in ours:
        ours = ours[:ours.index('--ros-args')]
    epilog = ('ROS arguments follow --ros-args, e.g. --ros-args -r __ns:=/aifi '
              '-p use_sim_time:=true --params-file FILE')
    if parameters is not None and any(a in ('-h', '--help') for a in ours):
        text = parameters() if callable(parameters) else parameters
        epilog += ('\n\nparameters (--ros-args -p NAME:=VALUE, or --params-file FILE):\n'
                   + text)
    parser = argparse.ArgumentParser(prog=program_name(argv), description=description,
                                     epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help='executor to spin on (default: events)')
    options = parser.parse_args(ours)
    return options, argv


class StartError(Exception):
    """What keeps a node from starting, as the one line it prints."""


def ros_arguments(argv):
    """``('file', path)`` for each ``--params-file`` and ``('param', name)`` for each ``-p``
    among the ROS arguments of ``argv``, in order (later ones win in rcl)."""
    found, inside, args = [], False, list(argv[1:])
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and i + 1 < len(args) and arg in ('--params-file', '-p', '--param'):
            value = args[i + 1]
            found.append(('file', value) if arg == '--params-file' else
                         ('param', value.split(':=', 1)[0]))
            i += 1
        i += 1
    return found


def _one_line(text):
    return ' '.join(str(text).split())


def read_params_file(path):
    """The parameters ``{name: value}`` of every node section of a ``--params-file``; a file
    that cannot be read, is not YAML or not in the format raises :class:`StartError`."""
    import yaml
    try:
        with open(path, encoding='utf-8') as handle:
            data = yaml.safe_load(handle)
    except OSError as exc:
        raise StartError(f'--params-file {path}: cannot read it ({exc.strerror})') from None
    except UnicodeDecodeError:
        raise StartError(f'--params-file {path}: not a text file') from None
    except yaml.YAMLError as exc:
        raise StartError(f'--params-file {path}: not YAML: {_one_line(exc)}') from None
    flat = {}
    if not isinstance(data, dict) or not _collect_sections(data, flat):
        raise StartError(f'--params-file {path}: not a ROS 2 parameters file '
                         '(<node or /**>: {ros__parameters: {name: value, ...}})')
    return flat


def _collect_sections(tree, flat):
    """Flatten the ``ros__parameters`` of every (possibly namespaced) node section of
    ``tree`` into ``flat``; False if the tree is not made of such sections."""
    for value in tree.values():
        if not isinstance(value, dict):
            return False
        if 'ros__parameters' in value:
            if not isinstance(value['ros__parameters'], dict):
                return False
            _flatten(value['ros__parameters'], '', flat)
        elif not _collect_sections(value, flat):
            return False
    return True


def _flatten(tree, prefix, out):
    for key, value in tree.items():
        if isinstance(value, dict):
            _flatten(value, f'{prefix}{key}.', out)
        else:
            out[f'{prefix}{key}'] = value


def _init_rclpy(argv):
    """``rclpy.init`` on the command line; rcl's own error log lines are held back and a
    failure (a params file rcl cannot parse, a malformed ROS argument) raises
    :class:`StartError` with its reason in one line. What rcl writes otherwise is kept."""
    import tempfile
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:   # no stderr to hold back
        saved = None
    if saved is None:
        try:
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        except _rclpy.RCLError as exc:
            raise StartError(_rcl_reason(exc)) from None
        return
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
            failure = None
        except _rclpy.RCLError as exc:
            failure = exc
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        if failure is not None:
            raise StartError(_rcl_reason(failure))
        held.seek(0)
        sys.stderr.write(held.read().decode(errors='replace'))


_RCLPY_PARAMETER_ERRORS = ('Invalid parameter', 'Trying to set parameter', 'Attempted to modify',
                           'Invalid access to undeclared')


def _rcl_reason(exc):
    """An RCLError in one line, without rcl's source locations."""
    reason = re.sub(r', at /\S+:\d+', '', _one_line(exc))
    return reason.removeprefix('failed to initialize rcl: ')


def start_error(exc, argv):
    """The one line saying why a node could not be built: the error, and for a parameter
    where its value came from (the last ``--params-file`` or ``-p`` that sets it)."""
    text = _one_line(exc)
    name = getattr(exc, 'parameter', None)
    if name is None:   # rclpy's own wording: '... Reason: <why>: <name>' or "... 'name' ...: name"
        match = re.fullmatch(r'(.*?)(?:Reason: (.*))?: ([\w.]+)', text)
        if match and text.startswith(_RCLPY_PARAMETER_ERRORS):
            name = match.group(3)
            text = f'{name}: {match.group(2) or match.group(1)}'
    source = None
    for kind, value in ros_arguments(argv) if name else ():
        if kind == 'param' and value == name:
            source = '-p'
        elif kind == 'file':
            try:
                if name in read_params_file(value):
                    source = f'--params-file {value}'
            except StartError:
                pass
    return f'{text} (from {source})' if source else text


def wait_until_delivered(nodes, timeout_s=DELIVERY_WAIT_S):
    """Wait, at most ``timeout_s`` wall seconds in all, until every reliable reader has
    acknowledged what ``nodes`` published; return the topics still unacknowledged then.

    What a process does before it destroys its nodes. A reader in another process on a
    loaded machine (a recorder behind a lockstep run) may miss samples on the way; the
    writer repairs the gaps from its history at its next heartbeat (every 100 ms with the
    project's Fast DDS profile, :mod:`aifi_msgs_py.env`; every 3 s with Fast DDS's own).
    A writer destroyed first takes the samples with it: the reader never has them
    (a bag's camera track with seconds missing, in the middle or at the end of a run).
    Each topic still unacknowledged at the deadline is named in a warning.
    """
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy
    deadline = time.monotonic() + timeout_s
    late = []
    for node in nodes:
        if not node.context.ok():
            continue
        for publisher in node.publishers:
            if publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE or \
                    publisher.topic_name in _EVERY_NODES_TOPICS:
                continue   # best effort: nothing is acknowledged; logs: not a node's output
            left = max(deadline - time.monotonic(), 0.0)
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                late.append(publisher.topic_name)
    if late:
        nodes[0].get_logger().warning(
            f'not every reader had what was published on {late} {timeout_s:g} s after the '
            'stop: the rest is lost to them')
    return late


def _stop_on_signals(stop, stopped, signals=(signal.SIGINT, signal.SIGTERM)):
    """Make ``signals`` set ``stop`` and complete the future ``stopped`` (instead of
    rclpy's handler, which shuts the context down at once, under a callback that may be
    publishing: with rclpy 7.1.6's EventsExecutor that logged "publisher's context is
    invalid" as FATAL, or crashed spin_once, when a lockstep node got Ctrl-C mid-tick).
    The callback in progress ends normally; the loop sees ``stop`` and the nodes are
    destroyed before the shutdown."""
    def handler(*_):
        stop.set()
        if not stopped.done():
            stopped.set_result(True)
    for sig in signals:
        signal.signal(sig, handler)


def run_nodes(factories, argv=None, description='', setting_groups=None, defaults=None,
              skip=()):
    """Build each node with its zero-argument factory, spin them on one executor, clean up.

    ``setting_groups`` {prefix: dataclass} (with ``defaults`` {name: value}, or a callable
    giving them, and ``skip``, as :func:`aifi_msgs_py.ros.params.serve_setting_groups`
    takes them): the node's parameters, listed by ``--help``. Returns the exit status: 1 when
    a node cannot start, else the largest ``exit_status`` a node has once destroyed (0 when
    none has one)."""
    from rclpy.exceptions import ParameterException

    def parameters():
        from aifi_msgs_py.ros.params import describe_groups
        return describe_groups(setting_groups, defaults() if callable(defaults) else defaults,
                               skip)
    options, argv = split_ros_args(argv, description,
                                   parameters if setting_groups is not None else None)
    confine_dds()
    try:
        for kind, value in ros_arguments(argv):
            if kind == 'file':
                read_params_file(value)
        _init_rclpy(argv)
    except StartError as exc:
        print(f'{program_name(argv)}: cannot start: {exc}', file=sys.stderr)
        return 1
    stop, stopped = threading.Event(), Future()
    _stop_on_signals(stop, stopped)
    nodes = []
    try:
        try:
            nodes = [factory() for factory in factories]
        except (ValueError, OSError, ParameterException) as exc:
            # A node that cannot start on the input it was given (a missing or corrupt
            # file, a bad parameter) says so and exits non-zero, without a traceback.
            print(f'{program_name(argv)}: cannot start: {start_error(exc, argv)}',
                  file=sys.stderr)
            return 1
        executor = make_executor(options.executor)
        for node in nodes:
            executor.add_node(node)
        # Not executor.spin(): rclpy 7.1.6's EventsExecutor.spin() ignores SIGINT once
        # spinning and keeps a core busy. Spinning towards the future a signal completes
        # stays in the executor's own (C++) loop between messages, where a spin_once per
        # message went back through Python each time. The signal completes it, rather than
        # the 0.1 s timeout alone ending each spin: on a busy graph that loop returns only
        # once its future is done (GraphWatcher.spin_until_clock), and a lockstep sim_node
        # once went on more than 10 s after its SIGINT (tests/test_node_shutdown.py).
        while rclpy.ok() and not stop.is_set():
            executor.spin_until_future_complete(stopped, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if nodes:
            wait_until_delivered(nodes)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    # A node that lost what it was for (a recorder whose bag is gone) says so in its
    # ``exit_status``, read once it is destroyed: the process exits non-zero.
    return max([0] + [int(getattr(node, 'exit_status', 0) or 0) for node in nodes])
