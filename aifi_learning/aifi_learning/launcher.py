"""``aifi launch``: bring up the Aifi node graph, watch it, and take it down cleanly.

The graph is ``sim_node`` (the tank; it owns ``/clock``) and, for every fish,
``swim_pattern_node``, ``behaviour_node`` and ``planner_node`` under the fish's
namespace (DESIGN.md sections 1, 2 and 4). By default the planner is deployed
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
  (:class:`aifi_learning.launch_composed.ComposedGraph`).

Bring-up, in order: ``sim_node`` starts ``paused``; once its ``reset`` service,
its ``/clock`` publisher and every fish's ``ground_truth/odom`` publisher are
seen on the graph, the controllers start, and once each has its publishers up
(``swim_pattern/active``, ``behaviour/active``, ``cognitive/state``, ...) the
launcher sets ``paused`` false through sim_node's parameter service: simulated
time starts at 0 with the whole graph listening. A small rclpy node of the
launcher's (``aifi_launcher``) watches the graph (publishers by node, services)
and ``/clock`` (for ``--duration``, in simulated seconds, and the real-time
factor it reports).

Shutdown: Ctrl-C (SIGINT, or SIGTERM, to the launcher), or the end of
``--duration``, sends SIGINT to every node process, then SIGTERM after
:data:`SIGINT_GRACE` s and SIGKILL after :data:`SIGTERM_GRACE` s more, so that
every node is gone within 5 s; exit status 0 (sim_node is paused and stopped first,
so the controllers are idle when they get SIGINT). Should the launcher itself
be killed, Linux sends every node SIGTERM (``PR_SET_PDEATHSIG``): none is left
behind. Each node runs in a session of its own, so a terminal's Ctrl-C reaches
the launcher only, which forwards it. A node that exits on its own
stops the others and the launcher says which one died and how (exit code or
signal) with the last lines it wrote; exit status 1. Each node's output (stdout
and stderr) goes to ``<log dir>/<node>-<ns>.log`` and, unless ``--quiet``, to
the launcher's stdout prefixed with ``[<node> <ns>]``. Bad options (a tank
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

The process supervision (:class:`Supervisor`, :func:`describe_exit`) is plain
Python and does not import rclpy; the graph watching (:class:`GraphWatcher`) is
the only part that does, imported when the graph is started.

Exit status: 0 after Ctrl-C or ``--duration``; 1 when a node died or the graph did
not come up; 2 for bad options.
"""

import argparse
import collections
import dataclasses
import math
import os
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime
from importlib import resources
from importlib.util import find_spec
from pathlib import Path

PROG = 'aifi launch'
SIGINT_GRACE = 3.0      # wall s after SIGINT before SIGTERM
SIGTERM_GRACE = 1.0     # wall s after SIGTERM before SIGKILL
TAIL_LINES = 20         # last lines of each node's output kept in memory
DEFAULT_STARTUP_TIMEOUT = 60.0
SHIPPED_Q_TABLE = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'
PLANNER_MODES = ('deploy', 'learn')

# executable (== node name) -> (package, module with main())
EXECUTABLES = {
    'sim_node': ('aifi_sim', 'aifi_sim.sim_node'),
    'swim_pattern_node': ('aifi_swim_patterns', 'aifi_swim_patterns.swim_pattern_node'),
    'behaviour_node': ('aifi_behaviours', 'aifi_behaviours.behaviour_node'),
    'planner_node': ('aifi_cognitive', 'aifi_cognitive.planner_node'),
}
RECORDER = 'bag_recorder'
RECORDER_MODULE = 'aifi_learning.recording'
# What each node publishes once it is up (relative to its fish's namespace).
READY_PUBLISHERS = {
    'swim_pattern_node': ('swim_pattern/active', 'tail_controller/commands'),
    'behaviour_node': ('behaviour/active', 'swim_pattern/command', 'lockstep/answer'),
    'planner_node': ('cognitive/state', 'behaviour/command', 'lockstep/answer'),
}
# What the recorder subscribes to once it is up (of every fish; /clock is absolute).
READY_SUBSCRIPTIONS = {
    RECORDER: ('/clock', 'ground_truth/odom', 'swim_pattern/active', 'behaviour/active',
               'cognitive/state'),
}


class LaunchError(ValueError):
    """A launch that cannot start: the message says what was wrong."""


class NodeDied(RuntimeError):
    """A node of the graph exited while it should have been running."""

    def __init__(self, process):
        self.process = process
        super().__init__(process.death_report())


# -- the graph (plain Python) -----------------------------------------------------------------

def _ns(namespace):
    """``'/aifi'`` from ``'aifi'``, ``'/aifi/'``; ``'/'`` stays ``'/'``."""
    return '/' + namespace.strip('/')


def _join(namespace, name):
    return _ns(namespace).rstrip('/') + '/' + name


def _value(value):
    """A ``-p name:=value`` value: YAML, floats always with a point (a double array stays one)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_value(v) for v in value) + ']'
    return str(value)


@dataclasses.dataclass
class NodeSpec:
    """One node of the graph: which executable, under which namespace, with what."""

    name: str                      # executable and node name
    namespace: str                 # the node's namespace
    parameters: dict = dataclasses.field(default_factory=dict)   # -p, after --params-file
    fish: tuple = ()               # fish namespaces it serves (sim_node: all of them)

    @property
    def label(self):
        return f'{self.name} ({self.namespace})'

    @property
    def module(self):
        return RECORDER_MODULE if self.name == RECORDER else EXECUTABLES[self.name][1]

    @property
    def log_name(self):
        ns = self.namespace.strip('/').replace('/', '_')
        return f'{self.name}-{ns}.log' if ns else f'{self.name}.log'

    def ros_args(self, params_file=None, namespace=True):
        """The arguments after ``--ros-args``, as ``ros2 run ... --ros-args`` takes them."""
        args = ['-r', f'__ns:={self.namespace}'] if namespace else []
        if params_file:
            args += ['--params-file', str(params_file)]
        for key, value in self.parameters.items():
            args += ['-p', f'{key}:={_value(value)}']
        return args


@dataclasses.dataclass
class LaunchConfig:
    """What ``aifi launch`` was asked for, checked (see :func:`config_from_args`)."""

    namespaces: list
    sim_namespace: str
    tank: str = ''
    tank_size: tuple = (3.0, 2.0, 1.0)
    params_file: str = ''
    duration: float = math.inf
    realtime: bool = False
    seed: int = 0
    composed: bool = False
    record: str = ''
    planner_mode: str = 'deploy'
    q_table: str = ''
    starts: list = None
    log_dir: str = ''
    startup_timeout: float = DEFAULT_STARTUP_TIMEOUT
    quiet: bool = False


def default_starts(count, tank_size):
    """Start poses of ``count`` fish: across the tank's middle, side by side, heading +x."""
    length, width, depth = tank_size
    return [(length / 2, width * (i + 1) / (count + 1), 0.0, min(0.5, depth / 2))
            for i in range(count)]


def graph_specs(config):
    """The nodes to start, in order: sim_node first, then each fish's controllers."""
    sim_parameters = {'seed': config.seed, 'lockstep': not config.realtime, 'paused': True}
    if config.realtime:
        sim_parameters['real_time_factor'] = 1.0
    if config.tank:
        sim_parameters['tank_file'] = config.tank
    if config.starts is not None:
        sim_parameters['start_poses'] = [float(v) for pose in config.starts for v in pose]
    if len(config.namespaces) > 1:    # one fish: the default, sim_node's own namespace
        sim_parameters['fish_namespaces'] = list(config.namespaces)
    if not config.realtime:   # no tick before every controller hears /clock (sim_node docs)
        sim_parameters['lockstep_expect'] = [_join(ns, name) for ns in config.namespaces
                                             for name in READY_PUBLISHERS]
    specs = [NodeSpec('sim_node', config.sim_namespace, sim_parameters,
                      fish=tuple(config.namespaces))]
    for ns in config.namespaces:
        specs.append(NodeSpec('swim_pattern_node', ns, fish=(ns,)))
        specs.append(NodeSpec('behaviour_node', ns, {'seed': config.seed}, fish=(ns,)))
        specs.append(NodeSpec('planner_node', ns, {
            'mode': config.planner_mode, 'q_table': config.q_table, 'seed': config.seed,
        }, fish=(ns,)))
    if config.record:
        # Every topic (its topics parameter unset), stamped with simulated time; started with
        # the controllers, up once it has subscribed to /clock and every fish's topics.
        specs.append(NodeSpec(RECORDER, config.sim_namespace,
                              {'use_sim_time': True, 'output': config.record},
                              fish=tuple(config.namespaces)))
    return specs


def node_command(spec, params_file=None, bin_dir=None):
    """The command line of ``spec``'s process: its console script next to ``sys.executable``
    (what ``ros2 run`` starts), or ``python -m <module>`` when there is none."""
    bin_dir = Path(sys.executable).parent if bin_dir is None else Path(bin_dir)
    script = bin_dir / spec.name
    if spec.name in EXECUTABLES and script.is_file() and os.access(script, os.X_OK):
        command = [str(script)]
    else:
        command = [sys.executable, '-m', spec.module]
    return command + ['--ros-args'] + spec.ros_args(params_file)


def _resolve_tank(tank):
    """A tank file path: as given, or a shipped tank by name (``border_obstacle``)."""
    from aifi_sim.tank import DEFAULT_TANK_FILE
    path = Path(tank).expanduser()
    if not path.exists() and os.sep not in tank:
        for candidate in (DEFAULT_TANK_FILE.with_name(tank),
                          DEFAULT_TANK_FILE.with_name(f'{tank}.yaml')):
            if candidate.is_file():
                return candidate
    return path.resolve()


def default_log_dir():
    """``$ROS_LOG_DIR``, else ``$ROS_HOME/log``, else ``~/.ros/log``; then ``aifi_launch/<time>-<pid>``."""
    base = os.environ.get('ROS_LOG_DIR') or os.path.join(
        os.environ.get('ROS_HOME') or os.path.expanduser('~/.ros'), 'log')
    stamp = datetime.now().strftime('%Y-%m-%d-%H-%M-%S')
    return str(Path(base) / 'aifi_launch' / f'{stamp}-{os.getpid()}')


def config_from_args(args):
    """A :class:`LaunchConfig` from parsed options; :class:`LaunchError` naming what is wrong."""
    if args.fish < 1:
        raise LaunchError(f'--fish must be at least 1, not {args.fish}')
    if not (args.duration > 0):   # also refuses nan
        raise LaunchError(f'--duration must be a positive number of simulated seconds, '
                          f'not {args.duration:g}')
    if not (args.startup_timeout > 0):
        raise LaunchError(f'--startup-timeout must be positive, not {args.startup_timeout:g}')
    if not 0 <= args.seed < 2**31:
        raise LaunchError(f'--seed must be in [0, 2^31), not {args.seed}')
    namespace = args.namespace.strip()
    if not namespace.strip('/'):
        raise LaunchError(f'--namespace must name a namespace, not {args.namespace!r}')
    namespace = _ns(namespace)
    from aifi_sim.tank import load_tank
    tank = str(_resolve_tank(args.tank)) if args.tank else ''
    try:
        loaded = load_tank(tank or None)
    except ValueError as exc:   # TankFileError: names the file and the key
        raise LaunchError(f'--tank: {exc}') from None
    size = (loaded.length, loaded.width, loaded.depth)
    params_file = ''
    if args.params_file:
        params_file = str(Path(args.params_file).expanduser().resolve())
        _check_params_file(params_file)
    namespaces = [namespace] if args.fish == 1 else [f'{namespace}{i}' for i in range(args.fish)]
    starts = None
    if args.start:
        if len(args.start) != args.fish:
            raise LaunchError(f'--start given {len(args.start)} times for {args.fish} fish '
                              '(once per fish, or not at all)')
        starts = [tuple(float(v) for v in pose) for pose in args.start]
        for i, (x, y, _, depth) in enumerate(starts):
            if not all(math.isfinite(v) for v in starts[i]) or \
                    not loaded.contains(x, y) or not 0 <= depth <= loaded.depth:
                raise LaunchError(f'--start {" ".join(f"{v:g}" for v in starts[i])}: not inside '
                                  f'the {size[0]:g} x {size[1]:g} x {size[2]:g} m tank '
                                  f'({loaded.source})')
    elif args.fish > 1:
        starts = default_starts(args.fish, size)
    q_table = args.q_table or (str(SHIPPED_Q_TABLE) if args.planner_mode == 'deploy' else '')
    if q_table:
        q_table = str(Path(q_table).expanduser().resolve())
        if args.planner_mode == 'deploy' and not Path(q_table).is_file():
            raise LaunchError(f'--q-table {q_table}: no such file (deploy mode needs a table)')
    record = ''
    if args.record:
        if find_spec(RECORDER_MODULE) is None:
            raise LaunchError(f'--record needs {RECORDER_MODULE} (BagRecorderNode), which is '
                              'not installed')
        from aifi_learning.recording import check_output
        try:
            record = str(check_output(args.record))   # refuses a path it would overwrite
        except ValueError as exc:
            raise LaunchError(f'--record: {exc}') from None
    return LaunchConfig(
        namespaces=namespaces, sim_namespace=namespace if args.fish == 1 else '/',
        tank=tank, tank_size=size, params_file=params_file, duration=float(args.duration),
        realtime=args.realtime, seed=args.seed, composed=args.composed, record=record,
        planner_mode=args.planner_mode, q_table=q_table, starts=starts,
        log_dir=args.log_dir or default_log_dir(), startup_timeout=args.startup_timeout,
        quiet=args.quiet)


def _check_params_file(path):
    import yaml
    try:
        with open(path) as handle:
            data = yaml.safe_load(handle)
    except OSError as exc:
        raise LaunchError(f'--params-file {path}: cannot read ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise LaunchError(f'--params-file {path}: not YAML ({exc})') from None
    if not isinstance(data, dict) or not all(
            isinstance(v, dict) and 'ros__parameters' in v for v in data.values()):
        raise LaunchError(f'--params-file {path}: not a ROS 2 parameters file '
                          "(<node or /**>: {ros__parameters: {...}})")


# -- process supervision (plain Python, no rclpy) -----------------------------------------------

def describe_exit(returncode):
    """``'exited with code 1'``, ``'killed by SIGKILL'``, ... for a Popen ``returncode``."""
    if returncode is None:
        return 'still running'
    if returncode < 0:
        try:
            return f'killed by {signal.Signals(-returncode).name}'
        except ValueError:
            return f'killed by signal {-returncode}'
    return f'exited with code {returncode}'


def _parent_death_signal():
    """A preexec_fn that asks Linux to SIGTERM the child when the launcher dies (or None)."""
    try:
        import ctypes
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    pr_set_pdeathsig = 1

    def preexec():
        prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
    return preexec


class NodeProcess:
    """One node's process: its output copied to a log file (and a tail kept in memory)."""

    def __init__(self, spec, command, log_path, env, echo=None):
        self.spec, self.command, self.log_path = spec, command, Path(log_path)
        self.tail = collections.deque(maxlen=TAIL_LINES)
        self.echo = echo
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        # Open for the process's whole life (closed by finish_output), not one block.
        self._log = open(self.log_path, 'w', buffering=1)  # noqa: SIM115
        self._log.write('$ ' + ' '.join(command) + '\n')
        self.popen = subprocess.Popen(
            command, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, errors='replace', bufsize=1,
            start_new_session=True,   # a terminal's Ctrl-C reaches the launcher, which forwards it
            # Only one prctl call through a function looked up beforehand: no lock, no
            # allocation that another thread of this process could hold across the fork.
            preexec_fn=_parent_death_signal())  # noqa: PLW1509
        self.pid = self.popen.pid
        self.expected_exit = False
        self._pump = threading.Thread(target=self._copy_output, daemon=True,
                                      name=f'output of {spec.label}')
        self._pump.start()

    def _copy_output(self):
        prefix = f'[{self.spec.name} {self.spec.namespace}] '
        for line in iter(self.popen.stdout.readline, ''):
            self._log.write(line)
            self.tail.append(line.rstrip('\n'))
            if self.echo is not None:
                self.echo(prefix + line.rstrip('\n'))
        self.popen.stdout.close()

    def poll(self):
        return self.popen.poll()

    def send(self, sig):
        if self.popen.poll() is None:
            try:
                self.popen.send_signal(sig)
            except ProcessLookupError:
                pass

    def finish_output(self, timeout=1.0):
        """Wait (briefly) for the rest of its output, then close the log."""
        self._pump.join(timeout)
        if not self._pump.is_alive():
            self._log.close()

    def death_report(self):
        self.finish_output()
        lines = list(self.tail)[-8:]
        last = ('; last lines:\n' + '\n'.join('    ' + line for line in lines)) if lines else \
            '; it wrote nothing'
        return f'{self.spec.label} died: {describe_exit(self.popen.returncode)}{last}\n' \
               f'    (whole output: {self.log_path})'


class Supervisor:
    """Start node processes, notice one that dies, stop them all (SIGINT, SIGTERM, SIGKILL).

    ``say(text)`` reports what it does (the launcher prints to stderr); ``echo(line)``,
    if given, gets every line the nodes write, prefixed with the node's name.
    """

    def __init__(self, log_dir, params_file=None, env=None, say=print, echo=None,
                 bin_dir=None):
        self.log_dir = Path(log_dir)
        self.params_file = params_file
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
        self.env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        self.say, self.echo, self.bin_dir = say, echo, bin_dir
        self.processes = []

    def start(self, spec, command=None):
        """Start ``spec``'s node (``command``: another command line for it, e.g. in a test)."""
        command = command or node_command(spec, self.params_file, self.bin_dir)
        process = NodeProcess(spec, command, self.log_dir / spec.log_name, self.env, self.echo)
        self.processes.append(process)
        self.say(f'started {spec.label}: pid {process.pid}, log {process.log_path}')
        return process

    def dead(self):
        """The first node process that has exited, or None."""
        for process in self.processes:
            if process.poll() is not None and not process.expected_exit:
                return process
        return None

    def check(self):
        """Raise :class:`NodeDied` if a node process has exited."""
        process = self.dead()
        if process is not None:
            raise NodeDied(process)

    def stop(self, sigint_grace=SIGINT_GRACE, sigterm_grace=SIGTERM_GRACE, first=('sim_node',),
             first_grace=1.0):
        """SIGINT every node still running, ``first`` (the simulator) ahead of the others;
        SIGTERM to those left ``sigint_grace`` s after the first SIGINT, SIGKILL
        ``sigterm_grace`` s later. Returns the wall seconds until all were gone.

        The simulator goes first (the others get SIGINT once it is gone, or after
        ``first_grace`` s): with ``/clock`` stopped the controllers are idle when they
        are told to stop, instead of in the middle of a tick.
        """
        started = time.monotonic()
        for process in self.processes:
            process.expected_exit = True

        def wait(processes, until):
            while time.monotonic() < until and any(p.poll() is None for p in processes):
                time.sleep(0.02)
        leading = [p for p in self.processes if p.spec.name in first and p.poll() is None]
        for process in leading:
            process.send(signal.SIGINT)
        wait(leading, started + min(first_grace, sigint_grace))
        for process in self.processes:
            if process not in leading:
                process.send(signal.SIGINT)
        wait(self.processes, started + sigint_grace)
        for sig, grace in ((signal.SIGTERM, sigterm_grace), (signal.SIGKILL, 5.0)):
            running = [p for p in self.processes if p.poll() is None]
            if not running:
                break
            self.say(f'{sig.name} to {", ".join(p.spec.label for p in running)} '
                     f'(still running {time.monotonic() - started:.1f} s after SIGINT)')
            for process in running:
                process.send(sig)
            wait(running, time.monotonic() + grace)
        for process in self.processes:
            process.finish_output(timeout=0.5)
        return time.monotonic() - started

    def pids(self):
        return {p.spec.label: p.pid for p in self.processes}


# -- watching the graph (rclpy) --------------------------------------------------------------------

class GraphWatcher:
    """The launcher's eye on the graph: an rclpy node on ``executor`` (its own, or the
    composed graph's) that checks what each node serves and follows ``/clock``."""

    def __init__(self, node, executor):
        from rosgraph_msgs.msg import Clock

        from aifi_msgs_py import ros_qos, topics
        self.node, self.executor = node, executor
        self.clock = None          # latest /clock (s)
        self._clients = {}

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
        """The topics ``spec``'s node publishes (or subscribes to); None: no such node yet."""
        from rclpy.impl.implementation_singleton import rclpy_implementation
        by_node = (self.node.get_publisher_names_and_types_by_node if kind == 'publisher' else
                   self.node.get_subscriber_names_and_types_by_node)
        try:
            pairs = by_node(spec.name, _ns(spec.namespace))
        except rclpy_implementation.NodeNameNonExistentError:
            return None
        return {name for name, _ in pairs}

    def missing(self, spec):
        """What of ``spec``'s node is not on the graph yet (empty when it is up)."""
        from rcl_interfaces.srv import SetParameters
        from std_srvs.srv import Trigger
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
        gone = [f'publisher {t}' for t in wanted if t not in published]
        if spec.name in READY_SUBSCRIPTIONS:
            subscribed = self._topics(spec, 'subscription') or set()
            gone += [f'subscription {t}' for t in sorted({
                t if t.startswith('/') else _join(ns, t)
                for t in READY_SUBSCRIPTIONS[spec.name] for ns in spec.fish}) if t not in subscribed]
        gone += [f'service {name}' for srv, name in services
                 if not self._client(srv, name).service_is_ready()]
        return gone

    def wait_until_up(self, specs, timeout, check=lambda: None):
        """Spin until every node of ``specs`` is up; ``check()`` may raise (a node died).

        Returns the wall seconds it took; raises ``TimeoutError`` naming what is missing."""
        started = time.monotonic()
        while True:
            missing = {spec.label: self.missing(spec) for spec in specs}
            missing = {k: v for k, v in missing.items() if v}
            if not missing:
                return time.monotonic() - started
            check()
            if time.monotonic() - started > timeout:
                raise TimeoutError('not up after {:g} s: {}'.format(timeout, '; '.join(
                    f'{label}: no {", ".join(what)}' for label, what in missing.items())))
            self.executor.spin_once(timeout_sec=0.05)

    def set_paused(self, sim_spec, paused, timeout=10.0, check=lambda: None):
        """Set sim_node's ``paused`` through its parameter service, as ``ros2 param set`` would."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        name = _join(sim_spec.namespace, 'sim_node/set_parameters')
        future = self._client(SetParameters, name).call_async(SetParameters.Request(parameters=[
            Parameter(name='paused', value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                          bool_value=bool(paused)))]))
        deadline = time.monotonic() + timeout
        while not future.done():
            check()
            if time.monotonic() > deadline:
                raise TimeoutError(f'{name}: no answer within {timeout:g} s')
            self.executor.spin_once(timeout_sec=0.05)
        result = future.result().results[0]
        if not result.successful:
            raise RuntimeError(f'{name} refused paused := {paused}: {result.reason}')


# -- running ----------------------------------------------------------------------------------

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
    from aifi_msgs_py.env import confine_dds
    from aifi_msgs_py.ros_runtime import make_executor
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
    watcher = GraphWatcher(node, executor)
    status = 0
    running = False   # simulated time was started

    def check():
        supervisor.check()
        stop.check()
    try:
        started = time.monotonic()
        sim, controllers = specs[0], specs[1:]
        supervisor.start(sim)
        watcher.wait_until_up([sim], config.startup_timeout, check)
        say(f'{sim.label} up after {time.monotonic() - started:.1f} s')
        for spec in controllers:
            supervisor.start(spec)
        watcher.wait_until_up(specs, config.startup_timeout, check)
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
        took = supervisor.stop()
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
    from aifi_learning.launch_composed import ComposedGraph

    specs = graph_specs(config)
    classes = _node_classes(specs)
    started = time.monotonic()
    status = 0
    with ComposedGraph() as graph:
        watcher = GraphWatcher(graph.node('aifi_launcher'), graph.executor)
        try:
            for spec in specs:
                args = ['--ros-args'] + spec.ros_args(config.params_file, namespace=False)
                try:
                    graph.add(classes[spec.name], namespace=spec.namespace, cli_args=args)
                except Exception as exc:  # noqa: BLE001 (any error of a node's constructor)
                    say(f'{spec.label} could not start: {type(exc).__name__}: {exc}')
                    return 1
            watcher.wait_until_up(specs, config.startup_timeout, stop.check)
            watcher.set_paused(specs[0], False, check=stop.check)
            say(f'graph up after {time.monotonic() - started:.1f} s: {len(specs)} nodes '
                f'composed in pid {os.getpid()} '
                f'({"free-running at 1x" if config.realtime else "lockstep"})')
            _run_loop(watcher, config, stop, lambda: None, say)
        except TimeoutError as exc:
            say(f'the graph did not come up: {exc}')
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
        from aifi_learning.recording import BagRecorderNode
        classes[RECORDER] = BagRecorderNode
    return classes


# -- the command line ---------------------------------------------------------------------------

def add_arguments(parser):
    """The options of ``aifi launch`` (also ``python -m aifi_learning.launcher``)."""
    parser.add_argument('--namespace', default='/aifi',
                        help='namespace of the fish (default /aifi); with --fish N > 1 the '
                             'prefix: <ns>0, <ns>1, ...')
    parser.add_argument('--fish', type=int, default=1, metavar='N',
                        help='fish side by side in one tank (default 1)')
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
                             'border table aifi_cognitive/data/border_q_table.json)')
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
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')   # children inherit
    Path(config.log_dir).mkdir(parents=True, exist_ok=True)
    _say(f'{len(config.namespaces)} fish {config.namespaces} in '
         f'{config.tank or "the built-in tank"}, {"composed" if config.composed else "processes"}'
         f', seed {config.seed}, planner {config.planner_mode} '
         f'{config.q_table or "(table in memory)"}; logs in {config.log_dir}')
    with _Stop() as stop:
        if config.composed:
            return run_composed(config, stop)
        return run_processes(config, stop)


def build_parser():
    parser = argparse.ArgumentParser(
        prog='python -m aifi_learning.launcher',
        description='Bring up the Aifi node graph (sim_node, swim_pattern_node, '
                    'behaviour_node, planner_node) as processes or composed; Ctrl-C stops it.')
    return add_arguments(parser)


def main(argv=None):
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    return run(args)


if __name__ == '__main__':
    sys.exit(main())
