"""``aifi launch``: bring up the Aifi node graph, watch it, and take it down cleanly.

The graph is ``sim_node`` (the tank; it owns ``/clock``) and, for every fish,
``swim_pattern_node``, ``behaviour_node`` and ``planner_node`` under the fish's
namespace (docs/design.md). By default the planner is deployed
greedy on the Q-table shipped in ``aifi_cognitive/data``, so the fish does the
tank border task: it finds the wall and follows it, wall on the right.

Two ways to run it:

* **processes** (the default): one process per node, exactly what ``ros2 run``
  starts: the console scripts ``sim_node``, ``swim_pattern_node``,
  ``behaviour_node`` and ``planner_node`` found next to ``sys.executable``
  (``python -m <module>`` when a script is missing), each with
  ``--ros-args -r __ns:=<ns> -p ... [--params-file FILE]``;
* **composed** (``--composed``): the same nodes, given the same ROS arguments
  (as node ``cli_args``), on one ``EventsExecutor`` in this process
  (:class:`aifi_learning.launch.composed_graph.ComposedGraph`).

Bring-up, in order: ``sim_node`` starts ``paused``; once its ``reset`` service,
its ``/clock`` publisher and every fish's ``ground_truth/odom`` publisher are
seen on the graph, the controllers start, and once each has its publishers up
(``swim_pattern/active``, ``behaviour/active``, ``cognitive/state``, ...) the
launcher sets ``paused`` false through sim_node's parameter service: simulated
time starts at 0 with the whole graph listening. A small rclpy node of the
launcher's (``aifi_launcher``) watches the graph (publishers by node and by
topic, services) and ``/clock`` (for ``--duration``, in simulated seconds, and
the real-time factor it reports).

Shutdown: Ctrl-C (SIGINT, or SIGTERM, to the launcher), or the end of
``--duration``, sends SIGINT to every node process (sim_node first, a recorder once
the others are gone), then SIGTERM to a node still running
:data:`~aifi_learning.launch.supervisor.SIGINT_GRACE` s after its SIGINT and SIGKILL
:data:`~aifi_learning.launch.supervisor.SIGTERM_GRACE` s later; exit status 0 (sim_node
is paused and stopped first, so the controllers are idle when they get SIGINT). Each
node waits up to :data:`~aifi_msgs_py.topics.DELIVERY_WAIT_S` s, before it exits, for
its readers to acknowledge what it published, so that a recorder has the run's last
ticks. Should the launcher itself
be killed, Linux sends every node SIGTERM (``PR_SET_PDEATHSIG``): none is left
behind. Each node runs in a session of its own, so a terminal's Ctrl-C reaches
the launcher only, which forwards it. A node that exits on its own
stops the others and the launcher says which one died and how (exit code or
signal) with the last lines it wrote; exit status 1. Each node's output (stdout
and stderr) goes to ``<log dir>/<node>-<ns>.log`` (composed: all of it to
``<log dir>/composed.log``, :mod:`~aifi_learning.launch.node_output`) and, unless
``--quiet``, to the launcher's stdout prefixed with ``[<node> <ns>]`` (``[composed]``). Bad options (a tank
file that cannot be read, ``--fish 0``, a negative duration, a missing
params file, ...) are refused with a message naming what was wrong before
anything starts; exit status 2.

Parameters. Every node gets ``--params-file FILE`` first, then the parameters
the launcher sets (as ``-p``; in rcl the later of two settings wins): sim_node's
``seed``, ``lockstep``, ``real_time_factor`` (with ``--realtime``), ``tank_file``
(with ``--tank``), ``start_poses`` (with ``--start`` or ``--fish N``),
``fish_namespaces`` (N > 1), ``paused`` and, in lockstep, ``lockstep_expect`` (every
controller's full name: no tick before each has heard ``/clock``); behaviour_node's ``seed``;
planner_node's ``mode``, ``q_table`` and ``seed``. So the launcher's options
always mean what they say (a params file listing every default, such as the
shipped ``config/<node>.yaml``, does not undo ``--tank`` or lockstep), and the file
sets everything else (the tunables).

Several fish (``--fish N``, N > 1) share ONE tank: one ``sim_node`` at the root
namespace (``/sim_node``, ``/reset``, ``/clock``) with
``fish_namespaces:=[<ns>0, <ns>1, ...]``, and one swim_pattern_node,
behaviour_node and planner_node under each ``<ns>i``. Each fish's controllers
only hear their own namespace's topics; in the simulator every fish's IR rays
hit the other fish, which are moving obstacles to it.

The parts: :mod:`~aifi_learning.launch.config` (the options checked, the nodes
to start) and :mod:`~aifi_learning.launch.supervisor` (the processes) are plain
Python; :mod:`~aifi_learning.launch.graph_watcher` (the launcher's rclpy node)
is imported when the graph is started; this module runs them.

Exit status: 0 after Ctrl-C or ``--duration``; 1 when a node died or the graph did
not come up; 2 for bad options.
"""

import argparse
import math
import os
import signal
import sys
import time
from pathlib import Path

from aifi_msgs_py.env import confine_dds

from aifi_learning.launch.config import (DEFAULT_STARTUP_TIMEOUT, PLANNER_MODES, PROG, RECORDER,
                                         RECORDER_MODULE, config_from_args, graph_specs)
from aifi_learning.launch.graph_watcher import GraphWatcher, Refused
from aifi_learning.launch.node_output import captured_output
from aifi_learning.launch.supervisor import NodeDied, Supervisor, describe_exit

class _Stop:
    """SIGINT/SIGTERM to the launcher: ask the main loop to stop (the second one: at once)."""

    def __init__(self):
        self.reason = None
        self.count = 0
        self.reported = False
        self.wake = None            # called on a signal: ends the main loop's spin at once
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._on_signal)
        return self

    def _on_signal(self, signum, frame):
        self.count += 1
        self.reason = self.reason or f'{signal.Signals(signum).name} received'
        if self.wake is not None:
            self.wake()
        if self.count > 1 and signum == signal.SIGINT:
            raise KeyboardInterrupt

    def check(self):
        """Raise :class:`Stopped` once a stop was asked for (during the bring-up)."""
        if self.reason is not None:
            raise Stopped(self.reason)

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


class Stopped(Exception):
    """Ctrl-C during the bring-up."""


def _say(text):
    print(f'[{PROG}] {text}', file=sys.stderr, flush=True)


def _echo(line):
    print(line, flush=True)


def _run_loop(watcher, config, stop, check, say):
    """Spin until Ctrl-C, the end of ``--duration`` or ``check()`` raising; report the RTF."""
    started = time.monotonic()
    t0 = watcher.clock or 0.0
    end = t0 + config.duration
    reported = started
    stop.wake = watcher.wake
    while stop.reason is None:
        reached = watcher.spin_until_clock(end, timeout_sec=0.05)
        check()
        if reached or (watcher.clock is not None and watcher.clock >= end - 1e-9):
            stop.reason = f'--duration {config.duration:g} s of simulated time reached'
        now = time.monotonic()
        if now - reported >= 10.0 and watcher.clock is not None:
            reported = now
            say(f'simulated time {watcher.clock:.1f} s, {watcher.clock / (now - started):.2f}x '
                'real time')
    wall = time.monotonic() - started
    simulated = (watcher.clock or t0) - t0
    stop.reported = True
    say(f'{stop.reason}: {simulated:.1f} s simulated in {wall:.1f} s of wall time '
        f'(real-time factor {simulated / wall if wall > 0 else 0:.2f})')


def run_processes(config, stop, say=_say, echo=_echo):
    """The graph as one process per node. Returns the exit status."""
    import rclpy
    from aifi_msgs_py.ros.runtime import make_executor
    from rclpy.context import Context

    confine_dds()
    specs = graph_specs(config)
    supervisor = Supervisor(config.log_dir, config.params_file, say=say,
                            echo=None if config.quiet else echo)
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('aifi_launcher', context=context)
    executor = make_executor('events', context=context)
    executor.add_node(node)
    watcher = GraphWatcher(node, executor, say=say)
    status = 0
    running = False   # simulated time was started

    def check():
        supervisor.check()
        stop.check()
    try:
        started = time.monotonic()
        sim, controllers = specs[0], specs[1:]
        supervisor.start(sim)
        watcher.wait_until_up([sim], config.startup_timeout, check, report=say)
        say(f'{sim.label} up after {time.monotonic() - started:.1f} s')
        for spec in controllers:
            supervisor.start(spec)
        watcher.wait_until_up(specs, config.startup_timeout, check, report=say)
        watcher.set_paused(sim, False, check=check)
        running = True
        say(f'graph up after {time.monotonic() - started:.1f} s: {len(specs)} nodes '
            f'({", ".join(s.label for s in specs)}), {"free-running at 1x" if config.realtime else "lockstep"}'
            f'; pids {supervisor.pids()}')
        _run_loop(watcher, config, stop, supervisor.check, say)
    except NodeDied as died:
        say(str(died))
        say('stopping the other nodes')
        status = 1
    except TimeoutError as exc:
        say(f'the graph did not come up: {exc}')
        status = 1
    except Refused as exc:
        say(f'the graph did not start: {exc}')
        status = 1
    except (Stopped, KeyboardInterrupt):
        stop.reason = stop.reason or 'interrupted'
    finally:
        if stop.reason is not None and not stop.reported:
            say(f'{stop.reason}: stopping')
        if running and supervisor.processes[0].poll() is None:
            # Hold the world first: the nodes then take SIGINT idle, not mid-tick (a node
            # told to stop while its callback publishes logs an error about its context).
            try:
                watcher.set_paused(sim, True, timeout=0.5)
            except (TimeoutError, RuntimeError):
                pass
        took = supervisor.stop(last=(RECORDER,))
        left = [p.spec.label for p in supervisor.processes if p.poll() is None]
        codes = ', '.join(f'{p.spec.label} {describe_exit(p.poll())}'
                          for p in supervisor.processes)
        say(f'all nodes stopped in {took:.1f} s ({codes})' if not left else
            f'still running after {took:.1f} s: {", ".join(left)}')
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return status


def run_composed(config, stop, say=_say):
    """The graph composed in this process on one EventsExecutor. Returns the exit status."""
    from aifi_learning.launch.composed_graph import ComposedGraph

    specs = graph_specs(config)
    classes = _node_classes(specs)
    started = time.monotonic()
    status = 0
    with ComposedGraph() as graph:
        watcher = GraphWatcher(graph.node('aifi_launcher'), graph.executor, say=say)
        try:
            for spec in specs:
                args = ['--ros-args'] + spec.ros_args(config.params_file, namespace=False)
                try:
                    graph.add(classes[spec.name], namespace=spec.namespace, cli_args=args)
                except Exception as exc:  # noqa: BLE001 (any error of a node's constructor)
                    say(f'{spec.label} could not start: {type(exc).__name__}: {exc}')
                    return 1
            watcher.wait_until_up(specs, config.startup_timeout, stop.check, report=say)
            watcher.set_paused(specs[0], False, check=stop.check)
            say(f'graph up after {time.monotonic() - started:.1f} s: {len(specs)} nodes '
                f'composed in pid {os.getpid()} '
                f'({"free-running at 1x" if config.realtime else "lockstep"})')
            _run_loop(watcher, config, stop, lambda: None, say)
        except TimeoutError as exc:
            say(f'the graph did not come up: {exc}')
            status = 1
        except Refused as exc:
            say(f'the graph did not start: {exc}')
            status = 1
        except (Stopped, KeyboardInterrupt):
            say(f'{stop.reason or "interrupted"}: stopping')
        except Exception as exc:  # noqa: BLE001 (a node's callback raised: the graph is done)
            import traceback
            say(f'a composed node failed: {type(exc).__name__}: {exc}\n' +
                traceback.format_exc())
            status = 1
        stopping = time.monotonic()
    say(f'all nodes destroyed in {time.monotonic() - stopping:.1f} s')
    return status


def _node_classes(specs):
    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_sim.sim_node import SimNode
    from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
    classes = {'sim_node': SimNode, 'swim_pattern_node': SwimPatternNode,
               'behaviour_node': BehaviourNode, 'planner_node': PlannerNode}
    if any(s.name == RECORDER for s in specs):
        from aifi_learning.recording.recorder_node import BagRecorderNode
        classes[RECORDER] = BagRecorderNode
    return classes


# -- the command line ---------------------------------------------------------------------------

def add_arguments(parser):
    """The options of ``aifi launch`` (also ``python -m aifi_learning.launch.launcher``)."""
    parser.add_argument('--namespace', default='/aifi',
                        help='namespace of the fish (default /aifi); with --fish N > 1 the '
                             'prefix: <ns>0, <ns>1, ...')
    parser.add_argument('--fish', type=int, default=1, metavar='N',
                        help='fish side by side in one tank (default 1)')
    parser.add_argument('--levels', action='store_true',
                        help='with --fish N: each fish on a depth level of its own (its '
                             "planner_node's task.desired_depth), far enough apart that fish "
                             'pass over one another; refused if the tank is too shallow for N')
    parser.add_argument('--tank', default='', metavar='FILE',
                        help="tank YAML file, or a shipped tank's name (border_obstacle, "
                             'cruise_lane); default: the built-in 3 x 2 x 1 m tank')
    parser.add_argument('--start', type=float, nargs=4, action='append',
                        metavar=('X', 'Y', 'YAW', 'DEPTH'),
                        help='start pose of a fish (m, m, rad, m); once per fish. Default: '
                             'the middle of the tank, several fish side by side across it')
    parser.add_argument('--params-file', default='', metavar='FILE',
                        help='ROS 2 parameters file passed to every node (as ros2 launch '
                             "does); the launcher's own options win over it for the "
                             'parameters they set (seed, tank_file, lockstep, start_poses, '
                             'mode, q_table)')
    parser.add_argument('--duration', type=float, default=math.inf, metavar='S',
                        help='simulated seconds to run, then shut down cleanly '
                             '(default: until Ctrl-C)')
    parser.add_argument('--realtime', action='store_true',
                        help='free-running at real-time factor 1 (default: lockstep, as fast '
                             'as the graph answers, reproducible with --seed)')
    parser.add_argument('--seed', type=int, default=0,
                        help="seed of the simulator's noise, the wander behaviour and the "
                             "planner's exploration (default 0)")
    parser.add_argument('--composed', action='store_true',
                        help='all nodes in this process on one EventsExecutor (default: one '
                             'process per node)')
    parser.add_argument('--planner-mode', choices=PLANNER_MODES, default='deploy',
                        help='deploy: greedy on --q-table (default); learn: epsilon-greedy '
                             'Q-learning, saving to --q-table if given')
    parser.add_argument('--q-table', default='', metavar='FILE',
                        help='Q-table of the planner (default in deploy mode: the shipped '
                             'border table aifi_cognitive/aifi_cognitive/data/border_q_table.json)')
    parser.add_argument('--record', default='', metavar='BAG',
                        help='record every topic to a rosbag2 (MCAP) directory BAG '
                             f'({RECORDER_MODULE})')
    parser.add_argument('--log-dir', default='', metavar='DIR',
                        help="where each node's output goes (default: $ROS_LOG_DIR or "
                             '~/.ros/log, under aifi_launch/<time>-<pid>)')
    parser.add_argument('--startup-timeout', type=float, default=DEFAULT_STARTUP_TIMEOUT,
                        metavar='S', help='wall seconds the graph may take to come up '
                                          f'(default {DEFAULT_STARTUP_TIMEOUT:g})')
    parser.add_argument('--quiet', action='store_true',
                        help="do not echo the nodes' output (it still goes to the log dir)")
    return parser


def run(args):
    """Run ``aifi launch`` with parsed ``args``; returns the exit status."""
    try:
        config = config_from_args(args)
    except ValueError as exc:   # LaunchError, TankFileError
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 2
    confine_dds()   # children inherit
    Path(config.log_dir).mkdir(parents=True, exist_ok=True)
    _say(f'{len(config.namespaces)} fish {config.namespaces} in '
         f'{config.tank or "the built-in tank"}, {"composed" if config.composed else "processes"}'
         f', seed {config.seed}, planner {config.planner_mode} '
         f'{config.q_table or "(table in memory)"}; logs in {config.log_dir}')
    with _Stop() as stop:
        if config.composed:
            with captured_output(Path(config.log_dir) / 'composed.log', config.quiet) as output:
                return run_composed(config, stop, say=lambda text: output.say(f'[{PROG}] {text}'))
        return run_processes(config, stop)


def build_parser():
    parser = argparse.ArgumentParser(
        prog='python -m aifi_learning.launch.launcher',
        description='Bring up the Aifi node graph (sim_node, swim_pattern_node, '
                    'behaviour_node, planner_node) as processes or composed; Ctrl-C stops it.')
    return add_arguments(parser)


def main(argv=None):
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    return run(args)


if __name__ == '__main__':
    sys.exit(main())
