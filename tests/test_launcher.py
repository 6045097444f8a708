"""``aifi launch`` (aifi_learning.launch.launcher): the node graph as processes and composed.

The launcher runs as a subprocess (``python -m aifi_learning.launch.launcher``) in the session's
ROS domain; the test watches the graph from its own rclpy context and reads
``ground_truth/odom`` (evaluation only: no controller reads it) to see the fish swim.
Child PIDs come from the launcher's ``started <node> (<ns>): pid N`` lines.
"""

import math
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from rostest_utils import LineReader, ros_subprocess_env, spin_until

UP_S = 60.0          # wall s the graph may take to come up (2 busy cores)
STOP_S = 5.0         # every node gone within this after Ctrl-C
STARTED = re.compile(r'started (\w+) \((/[\w/]*)\): pid (\d+)')


def alive(pid):
    """Whether ``pid`` is a live process (a zombie is not)."""
    try:
        with open(f'/proc/{pid}/stat') as handle:
            return handle.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False


class Launch:
    """``python -m aifi_learning.launch.launcher ARGS`` (``via_cli``: ``aifi launch ARGS``)
    with its output read line by line."""

    def __init__(self, tmp_path, *args, via_cli=False):
        self.log_dir = tmp_path / 'logs'
        module = ['aifi_learning.cli', 'launch'] if via_cli else ['aifi_learning.launch.launcher']
        self.command = [sys.executable, '-m', *module, '--quiet',
                        '--log-dir', str(self.log_dir), *args]
        self.process = subprocess.Popen(
            self.command, env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        self.reader = LineReader(self.process.stdout)
        self.started = time.monotonic()

    def wait_up(self, timeout=UP_S):
        line = self.reader.wait_for(lambda text: 'graph up after' in text or
                                    'died' in text, timeout)
        assert line is not None and 'graph up after' in line, self.text()
        return line

    def pids(self):
        """{(node, namespace): pid} of the processes the launcher said it started."""
        return {(m[1], m[2]): int(m[3]) for m in STARTED.finditer(''.join(self.reader.lines))}

    def wait(self, timeout):
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def text(self):
        if self.process.poll() is not None:
            return self.reader.drain()
        return ''.join(self.reader.lines)

    def kill_all(self):
        """Leave nothing behind whatever the test did (the launcher and its children). The
        launcher first: killed after them, it could start another node meanwhile, one whose
        "started" line this had not read."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.text()    # every line the launcher wrote, so every child it said it started
        for pid in list(self.pids().values()):
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


@pytest.fixture
def launch(tmp_path):
    made = []

    def start(*args, **kwargs):
        made.append(Launch(tmp_path / str(len(made)), *args, **kwargs))
        return made[-1]
    yield start
    for one in made:
        one.kill_all()


PROBE_HISTORY = 5000   # messages a probe's subscription keeps until it spins (about 4 min of IR)


class Probe:
    """A node of the test's own that records what it is told to (evaluation side)."""

    def __init__(self, context):
        import rclpy
        from aifi_msgs_py.ros.runtime import make_executor
        self.node = rclpy.create_node('launcher_test_probe', context=context)
        self.executor = make_executor('events', context=context)
        self.executor.add_node(self.node)
        self.records = {}

    def record(self, msg_type, topic, convert=lambda m: m):
        """Record ``topic`` from the first message on. The probe does not spin until the test
        has seen the graph come up, and in lockstep the simulator runs on meanwhile, seconds
        of simulated time on a fast machine: with the topic's own history (10 for a sensor,
        half a second of IR) the first readings were gone by then. So the history is deep
        (a subscriber's history is its own: the QoS stays compatible)."""
        from aifi_msgs_py.ros import qos as ros_qos
        relative = topic.split('/', 2)[2]    # '/aifi0/ir/front' -> 'ir/front' (its QoS)
        qos = ros_qos.for_topic(relative)
        qos.depth = max(qos.depth, PROBE_HISTORY)
        self.records[topic] = []
        self.node.create_subscription(msg_type, topic,
                                      lambda m: self.records[topic].append(convert(m)), qos)
        return self.records[topic]

    def spin_until(self, predicate, timeout):
        return spin_until(self.executor, predicate, timeout)

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


@pytest.fixture
def probe(ros_context):
    made = Probe(ros_context)
    yield made
    made.close()


def odometry(probe, namespace):
    from nav_msgs.msg import Odometry

    from aifi_msgs_py import convert
    return probe.record(Odometry, f'{namespace}/ground_truth/odom', convert.ground_truth_from_odom)


def moved(track):
    return max((math.hypot(o.x - track[0].x, o.y - track[0].y) for o in track), default=0.0)


def stop_with_sigint(run):
    """Ctrl-C to the launcher; returns (exit status, wall s until every node was gone)."""
    pids = list(run.pids().values()) or [run.process.pid]
    sent = time.monotonic()
    run.process.send_signal(signal.SIGINT)
    status = run.wait(STOP_S + 5.0)
    while any(alive(pid) for pid in pids) and time.monotonic() - sent < STOP_S + 5.0:
        time.sleep(0.02)
    return status, time.monotonic() - sent, [pid for pid in pids if alive(pid)]


# -- the graph swims, and Ctrl-C ends it -------------------------------------------------------

def test_aifi_launch_runs_until_ctrl_c_by_default(launch):
    """``aifi launch`` with no ``--duration`` (its default: until Ctrl-C) comes up and runs:
    the other commands' ``--duration`` must be finite, the launcher's need not be."""
    run = launch(via_cli=True)
    run.wait_up()
    status, _, left = stop_with_sigint(run)
    assert status == 0 and not left, run.text()


@pytest.mark.parametrize('mode', ['processes', 'composed'])
def test_the_graph_comes_up_the_fish_swims_and_ctrl_c_ends_every_node(mode, launch, probe):
    track = odometry(probe, '/aifi')
    run = launch(*(['--composed'] if mode == 'composed' else []))
    run.wait_up()
    up = time.monotonic() - run.started
    pids = run.pids()
    if mode == 'processes':
        assert set(pids) == {('sim_node', '/aifi'), ('swim_pattern_node', '/aifi'),
                             ('behaviour_node', '/aifi'), ('planner_node', '/aifi')}
        assert len(set(pids.values())) == 4 and run.process.pid not in pids.values()
    else:
        assert pids == {} and f'composed in pid {run.process.pid}' in run.text()
    # The border task with the shipped table: the fish sets off; within 20 simulated s it
    # has swum more than 0.2 m (the camera: evaluation).
    assert probe.spin_until(lambda: track and moved(track) > 0.2, 60.0), \
        (moved(track) if track else 'no odometry', run.text())
    assert track[-1].stamp - track[0].stamp < 20.0
    assert all(alive(pid) for pid in pids.values())
    status, took, left = stop_with_sigint(run)
    text = run.text()
    print(f'{mode}: graph up {up:.1f} s after start; moved {moved(track):.2f} m from simulated '
          f't = {track[0].stamp:.1f} s to {track[-1].stamp:.1f} s; every node gone {took:.2f} s '
          'after SIGINT')
    assert status == 0, text
    assert left == [] and took < STOP_S, (left, took, text)
    assert 'SIGINT received' in text
    if mode == 'processes':
        assert re.search(r'all nodes stopped in [\d.]+ s \(sim_node \(/aifi\) exited with '
                         r'code 0, swim_pattern_node \(/aifi\) exited with code 0, behaviour_node '
                         r'\(/aifi\) exited with code 0, planner_node \(/aifi\) exited with code 0\)',
                         text), text


# -- a node that dies ---------------------------------------------------------------------------

def test_a_killed_node_stops_the_others_and_is_named_with_its_last_lines(launch):
    run = launch()
    run.wait_up()
    pids = run.pids()
    os.kill(pids[('behaviour_node', '/aifi')], signal.SIGKILL)
    status = run.wait(15.0)
    text = run.text()
    assert status == 1, text
    # what died, how, and the last thing it said (its ready line, as it said nothing since)
    assert re.search(r'behaviour_node \(/aifi\) died: killed by SIGKILL; last lines:\n'
                     r'(    .*\n)*    .*behaviour_node ready', text), text
    assert 'stopping the other nodes' in text
    assert [pid for pid in pids.values() if alive(pid)] == [], text
    log = (run.log_dir / 'behaviour_node-aifi.log').read_text()
    assert 'behaviour_node ready' in log


def test_a_killed_launcher_leaves_no_node_behind(launch):
    run = launch()
    run.wait_up()
    pids = run.pids()
    assert len(pids) == 4 and all(alive(pid) for pid in pids.values())
    run.process.send_signal(signal.SIGKILL)     # no chance to stop them: the kernel's turn
    run.wait(5.0)
    deadline = time.monotonic() + STOP_S
    while any(alive(pid) for pid in pids.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [pid for pid in pids.values() if alive(pid)] == []


# -- two fish in one tank ---------------------------------------------------------------------------

def test_two_fish_in_one_tank_do_not_hear_each_other_and_see_each_other(launch, probe):
    from sensor_msgs.msg import Range
    from std_msgs.msg import String

    from aifi_msgs_py.ros import qos as ros_qos
    # Fish 1 0.7 m ahead of fish 0, both heading +x: fish 0's nose is 0.2 m behind fish 1's
    # tail tip; nothing else is within the IR's 0.40 m of either nose.
    tracks = {ns: odometry(probe, ns) for ns in ('/aifi0', '/aifi1')}
    fronts = {ns: probe.record(Range, f'{ns}/ir/front',
                               lambda m: (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                                          m.range, m.max_range))
              for ns in ('/aifi0', '/aifi1')}
    active = {ns: probe.record(String, f'{ns}/swim_pattern/active', lambda m: m.data)
              for ns in ('/aifi0', '/aifi1')}
    command = probe.node.create_publisher(String, '/aifi0/swim_pattern/command',
                                          ros_qos.for_topic('swim_pattern/command'))
    run = launch('--fish', '2', '--start', '0.8', '1.0', '0', '0.5',
                 '--start', '1.5', '1.0', '0', '0.5')
    run.wait_up()
    pids = run.pids()
    assert [name for name, _ in pids].count('sim_node') == 1   # one tank
    assert {ns for name, ns in pids if name != 'sim_node'} == {'/aifi0', '/aifi1'}
    assert probe.spin_until(lambda: all(moved(t) > 0.2 for t in tracks.values()), 60.0), \
        ({ns: moved(t) if t else None for ns, t in tracks.items()}, run.text())

    # Each sees the other: at the start fish 0's front IR reads fish 1's tail at about
    # 0.2 m, while fish 1's, open water ahead, reads nothing (max) all the first second.
    early = {ns: [r for t, r, _ in f if t <= 1.0] for ns, f in fronts.items()}
    assert early['/aifi0'] and early['/aifi1'], fronts
    assert early['/aifi0'][0] < 0.3, early['/aifi0']
    assert min(early['/aifi1']) == fronts['/aifi1'][0][2] == pytest.approx(0.40)

    # No cross-talk: 'stop' commanded under /aifi0 stops /aifi0's tail, and /aifi1's
    # swim_pattern_node, still talking, never says stop.
    assert probe.spin_until(lambda: command.get_subscription_count() >= 1, 10.0)
    for record in active.values():
        record.clear()
    last_sent = [-1.0]

    def stopped():
        # Sent again every 50 ms until heard: behaviour_node commands /aifi0's tail on every
        # change of its decision, and one that lands in the same control tick as a single
        # 'stop' replaces it before the tick runs (so the tail never runs it).
        if time.monotonic() - last_sent[0] >= 0.05:
            command.publish(String(data='stop'))
            last_sent[0] = time.monotonic()
        return any(a.startswith('stop') for a in active['/aifi0'])
    assert probe.spin_until(stopped, 10.0), active
    heard = len(active['/aifi1'])
    assert probe.spin_until(lambda: len(active['/aifi1']) >= heard + 2, 10.0)
    assert active['/aifi1'] and not any(a.startswith('stop') for a in active['/aifi1']), active
    status, took, left = stop_with_sigint(run)
    assert status == 0 and left == [] and took < STOP_S, (status, left, took, run.text())



def test_another_node_named_sim_node_on_the_domain_does_not_hide_the_launched_one(
        launch, probe, ros_context):
    """The graph cache answers a query by node name with the first node of that full name it
    holds, in any participant: a stranger named /sim_node (here the test's own, never spun,
    as a test's node whose constructor raised stays until it is collected) hid the launched
    sim_node's ``ground_truth/odom`` publishers whenever its participant came first. By
    topic, each publisher is on its own node: the graph comes up all the same."""
    import rclpy
    from rosgraph_msgs.msg import Clock

    from aifi_msgs_py import topics
    from aifi_msgs_py.ros import qos as ros_qos
    stranger = rclpy.create_node('sim_node', context=ros_context)
    try:
        stranger.create_publisher(Clock, topics.CLOCK, ros_qos.for_topic(topics.CLOCK))
        run = launch('--fish', '2')
        run.wait_up()
        status, took, left = stop_with_sigint(run)
        assert status == 0 and left == [] and took < STOP_S, (status, left, took, run.text())
    finally:
        stranger.destroy_node()


@pytest.mark.parametrize('mode', ['processes', 'composed'])
def test_a_refused_start_ends_the_launch_naming_the_refusal_with_status_1(mode, tmp_path,
                                                                          monkeypatch):
    """sim_node refusing ``paused := false`` (another node of its name on the domain may have
    answered) ends either launch mode with what was refused, not an uncaught error, and
    every node it started stops."""
    from aifi_learning.launch import launcher
    from aifi_learning.launch.graph_watcher import GraphWatcher, Refused
    set_paused = GraphWatcher.set_paused

    def refuse_the_start(self, sim_spec, paused, **kwargs):
        if not paused:
            raise Refused(f'{sim_spec.label} refused paused := False: a stranger answered')
        return set_paused(self, sim_spec, paused, **kwargs)
    monkeypatch.setattr(GraphWatcher, 'set_paused', refuse_the_start)
    args = launcher.build_parser().parse_args(
        ['--quiet', '--log-dir', str(tmp_path)] + (['--composed'] if mode == 'composed' else []))
    said = []
    with launcher._Stop() as stop:
        run = launcher.run_composed if mode == 'composed' else launcher.run_processes
        status = run(launcher.config_from_args(args), stop, say=said.append)
    assert status == 1, said
    assert 'the graph did not start: sim_node (/aifi) refused paused := False: a stranger ' \
           'answered' in said, said
    assert not any('graph up after' in line for line in said), said
    if mode == 'processes':
        pids = [int(m[3]) for m in STARTED.finditer('\n'.join(said))]
        assert len(pids) == 4 and not any(alive(pid) for pid in pids), said


# -- options ------------------------------------------------------------------------------------------

def _launcher(*args, timeout=30.0):
    return subprocess.run([sys.executable, '-m', 'aifi_learning.launch.launcher', *args], check=False,
                          env=ros_subprocess_env(), capture_output=True, text=True,
                          timeout=timeout)


def test_help_lists_the_options():
    result = _launcher('--help')
    assert result.returncode == 0, result.stderr
    for option in ('--namespace', '--fish', '--tank', '--params-file', '--duration',
                   '--realtime', '--seed', '--composed', '--record', '--start', '--levels'):
        assert option in result.stdout


@pytest.mark.parametrize('args, says', [
    (['--tank', '/no/such/tank.yaml'], r'--tank: tank file /no/such/tank\.yaml: cannot read'),
    (['--fish', '0'], r'--fish must be at least 1, not 0'),
    (['--duration', '-3'], r'--duration must be a positive number of simulated seconds, not -3'),
    (['--params-file', '/no/such/params.yaml'], r'--params-file /no/such/params\.yaml: cannot read'),
    (['--start', '9', '9', '0', '0.5'], r'--start 9 9 0 0\.5: not inside the 3 x 2 x 1 m tank'),
    (['--levels'], r'--levels gives each of several fish a depth level of its own; it needs '
                   r'--fish N > 1'),
    (['--fish', '4', '--levels'], r'--levels: 4 fish need levels 0\.30 m apart; the tank, 1 m '
                                  r'deep, holds 3'),
])
def test_a_bad_option_is_named_and_nothing_starts(args, says, tmp_path):
    logs = tmp_path / 'logs'
    started = time.monotonic()
    result = _launcher(*args, '--log-dir', str(logs))
    assert result.returncode == 2
    assert re.search(says, result.stderr), result.stderr
    assert 'started' not in result.stderr + result.stdout
    assert not logs.exists()                      # nothing started, not even a log
    assert time.monotonic() - started < 20.0


# -- the process supervision on its own (no ROS) ------------------------------------------------------

def test_stop_escalates_to_sigterm_and_sigkill_and_a_self_ended_process_is_reported(tmp_path):
    from aifi_learning.launch.config import NodeSpec
    from aifi_learning.launch.supervisor import Supervisor
    said = []
    supervisor = Supervisor(tmp_path, say=said.append)
    stubborn = ('import signal, sys, time\n'
                'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
                'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
                'print("ignoring SIGINT and SIGTERM", flush=True)\n'
                'time.sleep(60)\n')
    polite = 'import time\nprint("ready", flush=True)\ntime.sleep(60)\n'
    quits = 'import sys\nprint("bad input: quitting", flush=True)\nsys.exit(3)\n'
    a = supervisor.start(NodeSpec('stubborn', '/t'), [sys.executable, '-c', stubborn])
    b = supervisor.start(NodeSpec('polite', '/t'), [sys.executable, '-c', polite])
    c = supervisor.start(NodeSpec('quits', '/t'), [sys.executable, '-c', quits])
    assert c.popen.wait(10) == 3
    time.sleep(0.5)
    dead = supervisor.dead()
    assert dead is c
    report = dead.death_report()
    assert report.startswith('quits (/t) died: exited with code 3; last lines:\n')
    assert 'bad input: quitting' in report
    took = supervisor.stop(sigint_grace=1.0, sigterm_grace=0.5)
    assert took < STOP_S
    assert b.poll() == -signal.SIGINT        # Python's default: KeyboardInterrupt, by SIGINT
    assert a.poll() == -signal.SIGKILL
    assert any(line.startswith('SIGTERM to stubborn (/t)') for line in said), said
    assert any(line.startswith('SIGKILL to stubborn (/t)') for line in said), said
    assert 'ignoring SIGINT and SIGTERM' in (tmp_path / 'stubborn-t.log').read_text()



def test_a_launcher_started_with_sigint_ignored_still_stops_its_nodes_by_sigint(tmp_path):
    """A launcher started in the background by a non-interactive shell inherits SIGINT
    ignored, and an ignored signal stays ignored through the exec: its nodes would ignore
    the SIGINT it stops them with. Its children get SIGINT back at its default."""
    from aifi_learning.launch.config import NodeSpec
    from aifi_learning.launch.supervisor import Supervisor
    supervisor = Supervisor(tmp_path, say=lambda *_: None)
    polite = 'import time\nprint("ready", flush=True)\ntime.sleep(60)\n'
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        node = supervisor.start(NodeSpec('polite', '/t'), [sys.executable, '-c', polite])
    finally:
        signal.signal(signal.SIGINT, before)
    deadline = time.monotonic() + 10
    while 'ready' not in (tmp_path / 'polite-t.log').read_text() and \
            time.monotonic() < deadline:
        time.sleep(0.05)
    supervisor.stop(sigint_grace=5.0, sigterm_grace=0.5)
    assert node.poll() == -signal.SIGINT     # KeyboardInterrupt, not the SIGTERM after


@pytest.mark.parametrize('parent, ends', [('os.getppid()', False), ('os.getpid()', True)])
def test_a_node_whose_launcher_went_before_the_parent_death_request_ends_itself(parent, ends):
    """The child of a launcher killed between the fork and the child's ``prctl`` would get no
    SIGTERM when the launcher dies (it already has): it checks its parent and signals itself.
    Here the script plays the child after the fork, before the exec: the launcher's Python
    SIGTERM handler, which only notes a stop, is still in place and must not swallow it."""
    script = ('import os, signal, sys, time\n'
              'from aifi_learning.launch.supervisor import _parent_death_signal\n'
              'signal.signal(signal.SIGTERM, lambda *_: print("swallowed", flush=True))\n'
              f'_parent_death_signal(parent={parent})()\n'
              'time.sleep(0.5)\n'
              'print("still running", flush=True)\n')
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=30)
    if ends:
        assert result.returncode == -signal.SIGTERM, result
        assert result.stdout == ''
    else:
        assert result.returncode == 0, result
        assert result.stdout == 'still running\n'


def test_stop_tells_the_simulator_first_and_a_recorder_last(tmp_path):
    """The recorder gets its SIGINT once the other nodes are gone, also when the simulator
    takes longer than ``first_grace`` to go (it waits for its readers' acknowledgements):
    a recorder told before that would close its bag without the samples still coming."""
    from aifi_learning.launch.config import NodeSpec
    from aifi_learning.launch.supervisor import Supervisor
    supervisor = Supervisor(tmp_path, say=lambda *_: None)
    stamp = tmp_path / 'order'
    script = ('import signal, sys, time\n'
              'def stop(*_):\n'
              f'    open({str(stamp)!r}, "a").write(sys.argv[1] + "\\n")\n'
              '    time.sleep(float(sys.argv[2]))\n'
              f'    open({str(stamp)!r}, "a").write(sys.argv[1] + "-gone\\n")\n'
              '    sys.exit(0)\n'
              'signal.signal(signal.SIGINT, stop)\n'
              'print("ready", flush=True)\n'
              'time.sleep(60)\n')
    for name, takes in (('bag_recorder', 0.2), ('sim_node', 1.6), ('planner_node', 0.2)):
        supervisor.start(NodeSpec(name, '/t'), [sys.executable, '-c', script, name, str(takes)])
    time.sleep(1.0)
    supervisor.stop(sigint_grace=4.0, sigterm_grace=0.5, first_grace=1.0,
                    last=('bag_recorder',))
    order = stamp.read_text().split()
    assert sorted(order) == sorted(['sim_node', 'planner_node', 'planner_node-gone',
                                    'sim_node-gone', 'bag_recorder', 'bag_recorder-gone'])
    assert order[0] == 'sim_node'
    # the others are told after first_grace, while the simulator is still going ...
    assert order.index('planner_node') < order.index('sim_node-gone')
    # ... and the recorder only once both are gone
    assert order.index('bag_recorder') > max(order.index('sim_node-gone'),
                                             order.index('planner_node-gone'))


def test_every_node_gets_the_params_file_then_the_launchers_settings():
    from aifi_learning.launch.config import LaunchConfig, graph_specs, node_command
    config = LaunchConfig(namespaces=['/aifi0', '/aifi1'], sim_namespace='/', seed=5,
                          starts=[(0.8, 1.0, 0.0, 0.5), (1.5, 1.0, 0.0, 0.5)],
                          q_table='/tmp/table.json')
    specs = graph_specs(config)
    assert [(s.name, s.namespace) for s in specs] == [
        ('sim_node', '/'),
        ('swim_pattern_node', '/aifi0'), ('behaviour_node', '/aifi0'), ('planner_node', '/aifi0'),
        ('swim_pattern_node', '/aifi1'), ('behaviour_node', '/aifi1'), ('planner_node', '/aifi1')]
    argv = node_command(specs[0], params_file='/tmp/p.yaml')
    assert argv[0] == os.path.join(os.path.dirname(sys.executable), 'sim_node')  # as ros2 run
    args = argv[argv.index('--ros-args') + 1:]
    assert args[:4] == ['-r', '__ns:=/', '--params-file', '/tmp/p.yaml']
    # later wins in rcl: the launcher's settings come after the file
    for setting in ('seed:=5', 'lockstep:=true', 'paused:=true',
                    'fish_namespaces:=[/aifi0, /aifi1]',
                    'start_poses:=[0.8, 1.0, 0.0, 0.5, 1.5, 1.0, 0.0, 0.5]'):
        assert args[args.index(setting) - 1] == '-p'
    planner = specs[3].ros_args()
    assert planner[:2] == ['-r', '__ns:=/aifi0'] and 'q_table:=/tmp/table.json' in planner
    assert 'mode:=deploy' in planner and 'seed:=5' in planner


def test_levels_start_each_fish_on_its_own_level_and_tell_its_planner_the_task_depth():
    import argparse
    from aifi_learning.experiments.scoring.school import school_levels
    from aifi_learning.launch.config import config_from_args, graph_specs
    from aifi_learning.launch.launcher import add_arguments
    from aifi_sim.tank import load_tank
    parse = add_arguments(argparse.ArgumentParser()).parse_args
    config = config_from_args(parse(['--fish', '3', '--levels', '--log-dir', '/tmp/x']))
    levels = school_levels(load_tank(None), 3)
    assert config.levels == levels and [pose[3] for pose in config.starts] == levels
    planners = [s for s in graph_specs(config) if s.name == 'planner_node']
    assert [p.parameters['task.desired_depth'] for p in planners] == levels
    assert f'task.desired_depth:={levels[0]!r}' in planners[0].ros_args()
    plain = config_from_args(parse(['--fish', '3', '--log-dir', '/tmp/x']))
    assert plain.levels is None
    assert not any('task.desired_depth' in s.parameters for s in graph_specs(plain))
    given = config_from_args(parse(['--fish', '2', '--levels', '--log-dir', '/tmp/x',
                                    '--start', '1', '1', '0', '0.5', '--start', '2', '1', '0', '0.5']))
    assert [pose[3] for pose in given.starts] == [0.5, 0.5]   # the user's starts stand
    assert given.levels == school_levels(load_tank(None), 2)


def test_a_params_file_reaches_every_node_and_the_launchers_settings_win(tmp_path, launch,
                                                                          probe):
    from rcl_interfaces.srv import GetParameters

    from aifi_msgs_py.ros.calls import call_until_answered
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    seed: 9\n    lockstep: false\n'
                      '    follow_wall.appointed_distance: 0.21\n')
    run = launch('--params-file', str(params), '--seed', '4', '--composed')
    run.wait_up()

    def get(node, names):
        # A bound on the wait, not on the speed: the composed lockstep graph runs flat out on
        # one executor, and under the whole suite's load an answer once took over 10 s, and
        # once never came (Fast DDS drops an answer to a client it has not matched yet:
        # aifi_msgs_py.ros.calls, which sends the request again).
        client = probe.node.create_client(GetParameters, f'/aifi/{node}/get_parameters')
        assert client.wait_for_service(timeout_sec=30.0)
        answer = call_until_answered(probe.executor, client, GetParameters.Request(names=names),
                                     30.0)
        assert answer is not None, f'/aifi/{node}/get_parameters: no answer in 30 s'
        return answer.values
    seed, lockstep = get('sim_node', ['seed', 'lockstep'])
    assert (seed.integer_value, lockstep.bool_value) == (4, True)      # the launcher's
    (distance,) = get('behaviour_node', ['follow_wall.appointed_distance'])
    assert distance.double_value == pytest.approx(0.21)                # the file's
    status, _, left = stop_with_sigint(run)
    assert status == 0 and left == [], run.text()
