"""Fault injection (issue 7): each fault is injected from outside the production code, the
recovery is checked, and each test fails when its recovery is taken out (see the report of
issue 7 for how that was shown, fault by fault).

1. A sensor topic falls silent for 2 s of simulated time (a relay in the test drops the
   IR readings between sim_node and behaviour_node): the tail stops within the timeout,
   the node says so on /rosout, and it swims again when the readings come back.
2. sim_node killed mid-learning: ``tests/test_tuner_processes.py``.
3. The in-process learning commands SIGKILLed and started again on their folder: the
   same files, bit for bit, as a run never stopped.
4. A checkpoint or Q-table truncated or filled with garbage: an error naming the file,
   and the file left as it was; a write failing half-way leaves the old file and no
   temporary file.
5. The report folder's disk full: an error naming the file and the cause, exit status 2,
   and every file in the folder complete or absent.
"""

import pytest
from rcl_interfaces.msg import Log
from sensor_msgs.msg import Range
from std_msgs.msg import String

from aifi_behaviours.arbiter import default_params
from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py import topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.enums import SwimPattern as P
from swim_graph import SwimGraph

RELAYED = 'ir_relay/'     # behaviour_node reads its IR from here (remapped), the relay feeds it


# -- 1. a sensor topic goes silent -----------------------------------------------------------

class IrRelay:
    """Forwards sim_node's ``ir/*`` to ``ir_relay/*``, dropping readings stamped in
    ``[mute_from, mute_until)`` (simulated seconds): the fault, outside the nodes."""

    def __init__(self, node, namespace='/aifi/'):
        self.mute_from = self.mute_until = float('inf')
        self.dropped = 0
        self.future_lead = None   # s: the first muted reading goes on, stamped this far ahead
        self.sent_from_the_future = 0
        self._publishers = []
        for topic in topics.IR_TOPICS.values():
            qos = ros_qos.for_topic(topic)
            publisher = node.create_publisher(Range, namespace + RELAYED + topic, qos)
            node.create_subscription(Range, namespace + topic,
                                     lambda m, p=publisher: self._forward(p, m), qos)
            self._publishers.append(publisher)

    def _forward(self, publisher, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.mute_from <= stamp < self.mute_until:
            if self.future_lead is not None and not self.sent_from_the_future:
                # A reading from a driver with a clock far ahead (a bad stamp): taken as
                # fresh, it would hold off the stop on silence until the clock caught up.
                ahead = stamp + self.future_lead
                msg.header.stamp.sec, msg.header.stamp.nanosec = \
                    int(ahead), int(round((ahead % 1.0) * 1e9)) % 1_000_000_000
                publisher.publish(msg)
                self.sent_from_the_future += 1
                return
            self.dropped += 1
        else:
            publisher.publish(msg)


@pytest.mark.ros
@pytest.mark.parametrize('future_lead', [None, 1000.0],
                         ids=['silent', 'silent after a reading stamped 1000 s ahead'])
def test_silent_ir_sensors_stop_the_tail_within_the_timeout_are_logged_and_recovered(
        ros_domain_id, future_lead):
    timeout = default_params()['arbiter'].sensor_timeout
    remaps = [arg for topic in topics.IR_TOPICS.values()
              for arg in ('-r', f'{topic}:={RELAYED}{topic}')]
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # Open water, heading down the middle of the default tank: avoid_obstacle swims
        # straight (cruise_straight) as long as it can see.
        fish = SwimGraph(graph, start=(0.5, 1.0, 0.0, 0.5), seed=2)
        graph.add(BehaviourNode, namespace='aifi', cli_args=['--ros-args', *remaps],
                  parameters={'initial_behaviour': 'avoid_obstacle'})
        relay = IrRelay(fish.probe)
        commands, logs = [], []          # (simulated s, pattern), (simulated s, level, text)
        fish.probe.create_subscription(
            String, '/aifi/' + topics.SWIM_PATTERN_COMMAND,
            lambda m: commands.append((fish.sim.sim.time, m.data)),
            ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        fish.probe.create_subscription(
            Log, '/rosout', lambda m: logs.append((fish.sim.sim.time, m.level, m.msg))
            if m.name.endswith('behaviour_node') else None, 100)

        fish.run_for(4.0)
        tails = [(t, c) for t, c in commands if not P.parse(c).is_vertical]
        assert tails and tails[-1][1] == P.CRUISE_STRAIGHT.value, tails
        silent_from = fish.sim.sim.time
        relay.mute_from, relay.mute_until = silent_from, silent_from + 2.0
        relay.future_lead = future_lead
        fish.run_for(2.0)
        back_at = fish.sim.sim.time
        tail_while_silent = list(fish.sim.sim.fish('aifi').joint_targets)
        fish.run_for(1.0)

    assert relay.dropped > 0
    assert relay.sent_from_the_future == (0 if future_lead is None else 1)
    if future_lead is not None:
        assert any(level == Log.WARN and 'ahead of the clock' in text
                   for t, level, text in logs), logs
    tails = [(t, c) for t, c in commands if not P.parse(c).is_vertical]
    stops = [t for t, c in tails if t >= silent_from and c == P.STOP.value]
    assert stops, tails
    # stop once the last reading is older than the timeout, at the next decision (0.1 s)
    assert silent_from + timeout - 0.1 <= stops[0] <= silent_from + timeout + 0.15, \
        (silent_from, stops[0])
    assert all(c == P.STOP.value for t, c in tails if stops[0] <= t < back_at), tails
    assert tail_while_silent == [0.0, 0.0, 0.0]       # the tail is straight, not beating
    warnings = [(t, text) for t, level, text in logs
                if level == Log.WARN and 'no IR reading' in text]
    assert warnings and abs(warnings[0][0] - stops[0]) < 0.15, logs
    # (the patterns are sent at every decision: the first after back_at may still be stop)
    resumed = [(t, c) for t, c in tails if t >= back_at and c != P.STOP.value]
    assert resumed and resumed[0][1] == P.CRUISE_STRAIGHT.value, tails
    assert resumed[0][0] - back_at <= 0.25, (back_at, resumed[0])
    assert any('IR readings are back' in text for t, level, text in logs if t >= back_at), logs


# -- 3. the learning process SIGKILLed and started again -------------------------------------

def _aifi(args, **popen):
    import subprocess
    import sys
    from rostest_utils import ros_subprocess_env
    return subprocess.Popen([sys.executable, '-m', 'aifi_learning.cli', *args],
                            env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, **popen)


def _finish(process, reader, timeout=60):
    try:
        code = process.wait(timeout=timeout)
    finally:
        _kill_group(process)
    text = reader.drain()
    assert code == 0, text
    return text


def _kill_group(process):
    """SIGKILL what is left of the session we started (the pool's workers of a killed
    learning, say): by its process group id, which is the leader's pid."""
    import contextlib
    import os
    import signal
    if process.poll() is None:
        process.kill()
        process.wait()
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signal.SIGKILL)


def _killed_after(args, line_starts, timeout=60):
    """Run ``aifi args``; SIGKILL it (the main process only) once it prints a line that
    starts with ``line_starts``; return its output so far."""
    import signal
    from rostest_utils import LineReader
    process = _aifi(args)
    reader = LineReader(process.stdout)
    try:
        line = reader.wait_for(lambda text: text.startswith(line_starts), timeout)
        assert line is not None, reader.drain()
        process.send_signal(signal.SIGKILL)
        assert process.wait(timeout=10) == -signal.SIGKILL
    finally:
        _kill_group(process)
    return reader.drain()


def _run(args, timeout=60):
    from rostest_utils import LineReader
    process = _aifi(args)
    return _finish(process, LineReader(process.stdout), timeout)


def _same_files(a, b, names):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


LEARNINGS = {
    # command, what one step prints, the step to kill after, the files to compare,
    # how the checkpoint counts steps done
    'learn-border': (['learn-border', '--trips', '16', '--steps', '25', '--seed', '1'],
                     'trip', 4, ['q_table.json', 'trips.csv', 'checkpoint.json',
                                 'figure_6_5_trajectories.csv', 'figure_6_6_rms.csv',
                                 'figure_6_5_trajectories.png', 'figure_6_6_rms.png'],
                     lambda state: len(state['records'])),
    'learn-sharp-turn': (['learn-sharp-turn', '--episodes', '12', '--trials', '4',
                          '--repeats', '1', '--seed', '1', '--workers', '2'],
                         'episode', 3, ['checkpoint.json', 'figure_6_3_sharp_turn.csv',
                                        'figure_6_3_sharp_turn.png'],
                         lambda state: len(state['learner']['history']['payoffs'])),
}


@pytest.mark.slow
@pytest.mark.parametrize('command', sorted(LEARNINGS))
def test_a_sigkilled_learning_resumes_from_its_checkpoint_bit_for_bit(tmp_path, command):
    import json
    args, step, kill_after, compare, steps_done = LEARNINGS[command]
    total = int(args[2])
    killed, whole = tmp_path / 'killed', tmp_path / 'whole'
    _killed_after([*args, '--out', str(killed)], f'{step} {kill_after}/')
    done = steps_done(json.loads((killed / 'checkpoint.json').read_text()))
    assert kill_after <= done < total, done                  # stopped part of the way
    assert not [p for p in killed.iterdir() if p.name.startswith('.')]  # no temp file left
    text = _run([*args, '--out', str(killed)])
    assert 'resumed' in text and f'{done}' in text.split('resumed', 1)[1].splitlines()[0], text
    assert f'{step} 1/' not in text and f'{step} {total}/{total}' in text, text  # no step twice
    _run([*args, '--out', str(whole)])
    _same_files(killed, whole, compare)
    if command == 'learn-sharp-turn':    # the learning's record, but for its wall time
        record = [{k: v for k, v in json.loads((d / 'sharp_turn_learning.json').read_text())
                   .items() if k != 'wall_s'} for d in (killed, whole)]
        assert record[0] == record[1] and len(record[0]['payoffs']) == total


# -- 4. a checkpoint or Q-table truncated or filled with garbage -----------------------------

def _good_sharp_turn_checkpoint(folder):
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    learn_swim_pattern(1, 2, 1, seed=0, workers=1, log=lambda *_: None,
                       checkpoint=folder / 'checkpoint.json')
    return folder / 'checkpoint.json'


def _good_border_checkpoint(folder):
    from aifi_learning.experiments.training.border_learning import (BorderLearningConfig,
                                                                    BorderTrainer)
    BorderTrainer(BorderLearningConfig(trips=1, steps=3, seed=0), folder,
                  log=lambda *_: None).run()
    return folder / 'checkpoint.json'


FOLLOW_WALL = dict(trials=2, repeats=1, workers=1, seed=0)


def _follow_wall_tuning():
    from aifi_learning.experiments.training import follow_wall_tuning as bt
    return bt.FollowWallTuning(duration=4.0, held_out=2)


def _good_follow_wall_checkpoint(folder):
    from aifi_learning.experiments.training import follow_wall_tuning as bt
    bt.tune_follow_wall(episodes=1, tuning=_follow_wall_tuning(), log=lambda *_: None,
                        checkpoint=folder / 'checkpoint.json', **FOLLOW_WALL)
    return folder / 'checkpoint.json'


def _good_q_table(folder):
    from aifi_cognitive.q_learning import QLearner, save_q_table
    learner = QLearner(4, 4, seed=0)
    learner.q[:, :] = [[0.1 * (i + j) for j in range(4)] for i in range(4)]
    return save_q_table(folder / 'table.json', learner)


def _resume_sharp_turn(path, _):
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    with pytest.raises(CheckpointError) as info:
        learn_swim_pattern(2, 2, 1, seed=0, workers=1, log=lambda *_: None, checkpoint=path)
    return str(info.value)


def _resume_border(path, _):
    from aifi_learning.experiments.training.border_learning import (BorderLearningConfig,
                                                                    BorderTrainer)
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    with pytest.raises(CheckpointError) as info:
        BorderTrainer(BorderLearningConfig(trips=2, steps=3, seed=0), path.parent,
                      log=lambda *_: None)
    return str(info.value)


def _resume_follow_wall(path, _):
    from aifi_learning.experiments.training import follow_wall_tuning as bt
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    with pytest.raises(CheckpointError) as info:
        bt.tune_follow_wall(episodes=2, tuning=_follow_wall_tuning(), log=lambda *_: None,
                            checkpoint=path, **FOLLOW_WALL)
    return str(info.value)


def _resume_ros_tuner(path, _):
    """The executable, with no fish anywhere: the checkpoint is refused at once, not after
    --give-up seconds of waiting for fish."""
    import subprocess
    import sys
    from rostest_utils import ros_subprocess_env
    result = subprocess.run(
        [sys.executable, '-m', 'aifi_learning.ros_clients.policy_gradient_tuner', '--namespace',
         '/no_fish_here', '--give-up', '20', '--out', str(path.parent / 'result.json')],
        env=ros_subprocess_env(), stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=15)
    assert result.returncode == 1, result.stdout + result.stderr
    return result.stdout + result.stderr


def _planner_node(path, ros_context):
    from rclpy.parameter import Parameter
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_cognitive.q_learning import QTableError
    messages = []
    for mode in ('deploy', 'learn'):
        with pytest.raises(QTableError) as info:
            PlannerNode(context=ros_context, parameter_overrides=[
                Parameter('mode', value=mode), Parameter('q_table', value=str(path))])
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    return messages[0]


def _aifi_lap(path, _):
    import contextlib
    import io
    from aifi_learning.cli import main as aifi
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert aifi(['lap', '--q-table', str(path), '--out', str(path.parent / 'lap')]) == 2
    assert not (path.parent / 'lap').exists()
    return err.getvalue()


FILE_KINDS = {   # the user's file: how a good one is made, what reads it back
    'sharp-turn checkpoint': (_good_sharp_turn_checkpoint, _resume_sharp_turn),
    'border checkpoint': (_good_border_checkpoint, _resume_border),
    'follow-wall tuning checkpoint': (_good_follow_wall_checkpoint, _resume_follow_wall),
    'ROS tuner checkpoint': (_good_sharp_turn_checkpoint, _resume_ros_tuner),
    'planner_node q_table': (_good_q_table, _planner_node),
    'aifi lap --q-table': (_good_q_table, _aifi_lap),
}

DAMAGE = {
    'truncated': lambda good: good[:len(good) // 2],
    'empty': lambda good: b'',
    'zeros': lambda good: b'\0' * len(good),       # what a crash before the data hit the disk
    'garbage': lambda good: bytes(range(256)) * 4,
    'another JSON': lambda good: b'[1, 2, 3]\n',
}


@pytest.fixture(scope='module')
def good_files(tmp_path_factory):
    """One good file of each kind, made once: ``{kind: (folder, bytes)}``."""
    made = {}
    for kind, (make, _) in FILE_KINDS.items():
        folder = tmp_path_factory.mktemp(kind.replace(' ', '_').replace('-', '_'))
        made[kind] = (make(folder), folder)
    return made


def _snapshot(folder):
    return {p.relative_to(folder): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob('*')) if p.is_file()}


@pytest.mark.parametrize('kind', sorted(FILE_KINDS))
def test_a_damaged_checkpoint_or_table_is_refused_by_name_and_nothing_is_overwritten(
        kind, good_files, tmp_path, request):
    import shutil
    good_path, good_folder = good_files[kind]
    good = good_path.read_bytes()
    _, read = FILE_KINDS[kind]
    context = request.getfixturevalue('ros_context') if kind == 'planner_node q_table' else None
    for damage, spoil in DAMAGE.items():
        folder = tmp_path / damage.replace(' ', '_')
        shutil.copytree(good_folder, folder)
        path = folder / good_path.name
        path.write_bytes(spoil(good))
        before = _snapshot(folder)
        message = read(path, context)
        assert str(path) in message, (damage, message)
        assert _snapshot(folder) == before, damage   # the file, and every other, as it was


# -- 4b. a write failing half-way, a writer killed half-way -----------------------------------

class _FullDisk:
    """The disk fills after ``budget`` more bytes: a write that does not fit writes what
    fits, then fails with ENOSPC as write(2) does. Installed under aifi_msgs_py.files'
    ``os.fdopen``, i.e. on every file atomic_open writes (matplotlib's PNG included)."""

    def __init__(self, budget):
        self.budget = budget

    def fdopen(self, fd, mode='r', *args, **kwargs):
        import os
        disk, handle = self, os.fdopen(fd, mode, *args, **kwargs)

        class Handle:
            def __getattr__(self, name):
                return getattr(handle, name)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                return handle.__exit__(*exc)

            def write(self, data):
                import errno
                if len(data) > disk.budget:
                    handle.write(data[:disk.budget])
                    handle.flush()
                    disk.budget = 0
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                disk.budget -= len(data)
                return handle.write(data)
        return Handle()


@pytest.fixture
def disk_full(monkeypatch):
    """``disk_full(budget)``: from now on, files written through atomic_open get ``budget``
    bytes more before the disk is full."""
    import os
    import types
    from aifi_msgs_py import files

    def fill(budget):
        disk = _FullDisk(budget)
        monkeypatch.setattr(files, 'os', types.SimpleNamespace(
            **{name: getattr(os, name) for name in dir(os)
               if not name.startswith('__') and name != 'fdopen'}, fdopen=disk.fdopen))
        return disk
    return fill


def _write_text(path, version):
    from aifi_msgs_py.files import atomic_write
    atomic_write(path, f'version {version}\n' * 2000)


def _write_q_table(path, version):
    from aifi_cognitive.q_learning import QLearner, save_q_table
    learner = QLearner(4, 4, seed=0)
    learner.q[:, :] = version
    save_q_table(path, learner, meta={'note': 'x' * 4000})


def _write_checkpoint(path, version):
    from aifi_learning.algorithms.policy_gradient import PolicyGradientLearner
    from aifi_learning.experiments.training.swim_learning import (
        save_checkpoint as write_checkpoint)
    learner = PolicyGradientLearner(lambda t: 0.0, [0.5] * 8, [0.0] * 8, [1.0] * 8, trials=2,
                                    repeats=1, max_episodes=1, seed=version)
    write_checkpoint(path, learner, next_seed=version)


def _write_csv(path, version):
    from aifi_learning.plots.figures import write_csv
    write_csv(path, ['a', 'b'], [(i, version) for i in range(500)])


def _write_png(path, version):
    from aifi_learning.plots.figures import pyplot as _pyplot, save_figure as _save
    fig, ax = _pyplot().subplots()
    ax.plot(range(10), [version * i for i in range(10)])
    _save(fig, path)


WRITERS = {'text (atomic_write)': ('notes.txt', _write_text),
           'Q-table': ('q_table.json', _write_q_table),
           'checkpoint': ('checkpoint.json', _write_checkpoint),
           'CSV (figures.write_csv)': ('figure.csv', _write_csv),
           'PNG (figures._save)': ('figure.png', _write_png)}


@pytest.mark.parametrize('kind', sorted(WRITERS))
def test_a_write_failing_half_way_leaves_the_old_file_and_no_temporary_file(
        kind, tmp_path, disk_full):
    import errno
    name, write = WRITERS[kind]
    path, probe = tmp_path / 'out' / name, tmp_path / 'probe' / name
    write(path, 1)
    old = path.read_bytes()
    write(probe, 2)
    new_size = probe.stat().st_size
    assert new_size > 500 and probe.read_bytes() != old
    disk_full(new_size // 2)
    with pytest.raises(OSError) as info:
        write(path, 2)
    assert info.value.errno == errno.ENOSPC
    assert str(path) in str(info.value), str(info.value)   # which file, and why
    assert 'No space left on device' in str(info.value)
    assert path.read_bytes() == old
    assert sorted(p.name for p in path.parent.iterdir()) == [name]   # no temporary file


def test_a_writer_killed_half_way_leaves_the_old_file_whole(tmp_path):
    """SIGKILL between the first and the last byte: the file is the old one; what is left
    is a hidden ``.<name>.*.tmp`` beside it (a killed process cannot clean up), never a
    half-written ``<name>``."""
    import signal
    import subprocess
    import sys
    from rostest_utils import LineReader
    path = tmp_path / 'q_table.json'
    path.write_bytes(b'{"old": true}\n')
    script = ('import sys, time\nfrom aifi_msgs_py.files import atomic_open\n'
              'with atomic_open(sys.argv[1], "wb") as handle:\n'
              '    handle.write(b"x" * 1_000_000)\n    handle.flush()\n'
              '    print("half", flush=True)\n    time.sleep(60)\n'
              '    handle.write(b"y" * 1_000_000)\n')
    process = subprocess.Popen([sys.executable, '-c', script, str(path)],
                               stdout=subprocess.PIPE, text=True)
    try:
        assert LineReader(process.stdout).wait_for(lambda line: 'half' in line, 20)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert path.read_bytes() == b'{"old": true}\n'
    left = [p for p in tmp_path.iterdir() if p != path]
    assert len(left) == 1 and left[0].name.startswith('.q_table.json.') and \
        left[0].name.endswith('.tmp') and left[0].stat().st_size == 1_000_000


# -- 5. the report folder's disk full ----------------------------------------------------------

def _complete_or_absent(folder):
    """Every file in ``folder`` is whole: no temporary or incomplete file or folder, each
    PNG ends with its IEND chunk, each CSV is rectangular, each JSON parses."""
    import csv
    import json
    for path in sorted(folder.rglob('*')):
        relative = str(path.relative_to(folder))
        assert not path.name.startswith('.') and 'incomplete' not in relative, relative
        if path.suffix == '.png':
            data = path.read_bytes()
            assert data[:8] == b'\x89PNG\r\n\x1a\n' and data[-12:-4] == b'\0\0\0\0IEND', relative
        elif path.suffix == '.csv':
            with open(path, newline='') as handle:
                rows = list(csv.reader(handle))
            assert len(rows) >= 2 and all(len(r) == len(rows[0]) for r in rows), relative
        elif path.suffix == '.json':
            json.loads(path.read_text())


def _report(command, timeout=60):
    import subprocess
    from rostest_utils import ros_subprocess_env
    try:
        return subprocess.run(command, env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        def tail(b):
            return (b or b'').decode(errors='replace')[-3000:]
        pytest.fail(f'aifi report not done in {timeout} s:\n{tail(exc.stdout)}\n{tail(exc.stderr)}')


REPORT = ['report', '--pg-episodes', '2', '--trials', '4', '--repeats', '1', '--trips', '4',
          '--steps', '8', '--lap-duration', '12', '--workers', '1']


@pytest.mark.slow
@pytest.mark.parametrize('limit, fails_on', [(20_000, 'figure_6_3_sharp_turn.png'),
                                             (300_000, 'lap_recording')])
def test_a_full_disk_stops_the_report_naming_the_file_and_leaves_only_whole_files(
        tmp_path, limit, fails_on):
    """``aifi report`` (shrunk stages) in a child with RLIMIT_FSIZE = ``limit`` and SIGXFSZ
    ignored: a write(2) past the limit fails with EFBIG in the kernel, whoever makes it
    (our writers, matplotlib's PNG encoder, rosbags' MCAP writer, json), so a writer that
    bypassed atomic_open would be caught too, which an in-process patch of our own write
    path could not show; and it needs no privileges, unlike mounting a small filesystem for
    a true ENOSPC (the same path in the code: an OSError from write; ENOSPC itself is
    injected in-process above). The limit is per file, so it plays a disk that fills
    during the first file bigger than the limit: the first figure (32 kB) at 20 kB; the
    lap's 1 MB recording at 300 kB, after every figure of the learning stages.

    Then, room again: the same command on the same folder finishes the report."""
    import sys
    out = tmp_path / 'report'

    command = [sys.executable, '-m', 'aifi_learning.cli', *REPORT, '--out', str(out)]
    # The limit is set by a launcher that then execs the job (an ignored signal and the
    # limits survive exec), not by preexec_fn, which can deadlock in a threaded parent.
    launcher = ('import os, resource, signal, sys\n'
                'signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n'
                f'resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))\n'
                'os.execv(sys.executable, [sys.executable, *sys.argv[1:]])\n')
    result = _report([sys.executable, '-c', launcher, *command[1:]])
    assert result.returncode == 2, result.stdout + result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last == f"aifi report: [Errno 27] File too large: '{out / fails_on}'", \
        result.stderr[-3000:]
    assert not (out / fails_on).exists() and not (out / 'summary.json').exists()
    _complete_or_absent(out)
    if limit == 20_000:
        again = _report(command)
        assert again.returncode == 0, again.stdout + again.stderr
        assert 'resumed' in again.stdout and (out / 'summary.json').is_file()
        _complete_or_absent(out)
