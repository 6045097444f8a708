"""The policy-gradient tuner against sim_node + swim_pattern_node in separate processes
(issue 5): a simulator killed mid-run is waited for and the interrupted trial repeated,
a killed tuner resumes from its checkpoint, and one batch is spread over two fish.

Each pair is the ordinary executables (``python -m aifi_sim.sim_node``, ``python -m
aifi_swim_patterns.swim_pattern_node``) under its own namespace and ``/clock``, started
by :class:`aifi_learning.ros_clients.pair_processes.PairProcesses`; the tuner runs in the test
process (its own rclpy context) unless the test is about killing it.
"""

import json
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from rostest_utils import LineReader, ros_subprocess_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]

READY_S = 60.0


class Log:
    """A logger for TurnTrialClient that keeps what it was told (and prints it)."""

    def __init__(self):
        self.lines = []

    def info(self, message):
        self.lines.append(message)
        print(message, flush=True)

    warning = info

    def text(self):
        return '\n'.join(self.lines)


@pytest.fixture
def tuner_graph(ros_domain_id):
    """``make(namespaces, **client_options) -> TurnTrialClient`` on a node of its own context."""
    import rclpy
    from rclpy.context import Context
    from aifi_msgs_py.ros.runtime import make_executor
    from aifi_learning.ros_clients.swim_trial_client import SwimTrialClient as TurnTrialClient

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    made = []

    def make(namespaces, **options):
        node = rclpy.create_node(f'tuner_{len(made)}', context=context)
        executor = make_executor('events', context=context)
        executor.add_node(node)
        made.append((node, executor))
        client = TurnTrialClient(node, executor, namespaces=namespaces, **options)
        client.wait_until_ready(timeout=READY_S)
        return client

    try:
        yield make
    finally:
        for node, executor in made:
            executor.remove_node(node)
            node.destroy_node()
            executor.shutdown()
        rclpy.try_shutdown(context=context)


class _BoundedExecutor:
    """The client's executor, whose ``spin_once`` raises TimeoutError after a deadline
    (a proxy: rclpy's EventsExecutor does not let its methods be replaced)."""

    def __init__(self, executor, client, seconds):
        self._executor, self._client, self._seconds = executor, client, seconds
        self._deadline = time.monotonic() + seconds

    def spin_once(self, *args, **kwargs):
        if time.monotonic() > self._deadline:
            raise TimeoutError(f'the learning did not finish within {self._seconds:g} s '
                               f'({sum(self._client.runs_by_pair.values())} runs done)')
        return self._executor.spin_once(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._executor, name)


def bounded(client, seconds):
    """Make ``client`` fail with TimeoutError once ``seconds`` of wall time have passed, so
    that a trial that is never finished (an interrupted run dropped instead of repeated)
    fails this test in bounded time rather than at pytest's timeout."""
    client.executor = _BoundedExecutor(client.executor, client, seconds)


def same(a, b):
    """Equal, to 1e-9 (deg, or theta units). A run with a seed is exact through ROS; what is
    left differs in the last bits between processes (pymunk's collision bookkeeping)."""
    import numpy as np
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-9))


def pairs(namespaces, tmp_path, **options):
    from aifi_learning.ros_clients.pair_processes import PairProcesses
    output = open(tmp_path / 'nodes.log', 'a')
    return PairProcesses(namespaces, env=ros_subprocess_env(), output=output, **options)


def thetas(count, seed=0):
    """``count`` sharp-turn settings around the hand-tuned one, inside the ranges."""
    import numpy as np
    from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
    BOUNDS, theta_of = OBJECTIVES['sharp_turn'].bounds, OBJECTIVES['sharp_turn'].theta_of
    from aifi_swim_patterns.generator import default_params
    rng = np.random.default_rng(seed)
    base = np.asarray(theta_of(default_params()['sharp_turn']))
    lo, hi = np.asarray(BOUNDS).T
    return [np.clip(base + rng.normal(0, 0.1, base.size) * (hi - lo), lo, hi).tolist()
            for _ in range(count)]


def test_a_killed_simulator_is_waited_for_and_the_interrupted_trial_repeated(
        tmp_path, tuner_graph):
    from aifi_learning.ros_clients.policy_gradient_tuner import TrialError, tune_via_ros
    small = dict(episodes=3, trials=2, repeats=1, seed=4)
    with pairs(['/aifi'], tmp_path, respawn=False) as fish:
        log = Log()
        client = tuner_graph(['/aifi'], timeout=2.0, log=log)
        _, straight, _ = tune_via_ros(client, log=log.info, **small)

        def kill_the_simulator_mid_run():
            while sum(client.runs_by_pair.values()) < 9 + 4:   # 4 runs into the second run
                time.sleep(0.001)
            time.sleep(0.02)   # into the turn of that run
            fish.kill('/aifi', 'sim_node')
            time.sleep(1.0)
            fish.restart('/aifi', 'sim_node')

        killer = threading.Thread(target=kill_the_simulator_mid_run, daemon=True)
        killer.start()
        checkpoint = tmp_path / 'checkpoint.json'
        bounded(client, 90.0)
        _, history, _ = tune_via_ros(client, log=log.info, checkpoint=checkpoint, **small)
        killer.join(timeout=30)
        text = log.text()
        assert client.interruptions >= 1
        # what happened, that it waits, and that it resumed (the wording depends on where in
        # the run the kill fell: a service gone or silent, the world stopped, no done)
        assert re.search(r'(sim_node under /aifi (is gone|stopped answering)|no swim_pattern/'
                         r'done from /aifi).*waiting for it to come back', text), text
        assert re.search(r'/aifi is back after .* repeated from scratch, resumed', text), text
        # every episode exactly once, each run counted once, and nothing of the interrupted
        # run used: the history is the one of the run that was never disturbed
        assert sum(client.runs_by_pair.values()) == 2 * 9
        assert same(history.payoffs, straight.payoffs) and same(history.thetas, straight.thetas)
        state = json.loads(checkpoint.read_text())
        assert len(state['learner']['history']['payoffs']) == 3

        # gone for good: the tuner gives up after give_up seconds, saying so
        fish.kill('/aifi', 'sim_node')
        client.give_up, client.timeout = 2.0, 1.0
        started = time.monotonic()
        with pytest.raises(TrialError, match='gave up'):
            client.evaluate(thetas(1))
        assert time.monotonic() - started < 15.0


def _tuner(out, extra=()):
    command = [sys.executable, '-m', 'aifi_learning.ros_clients.policy_gradient_tuner', '--episodes', '6',
               '--trials', '2', '--repeats', '1', '--seed', '7', '--timeout', '5',
               '--out', str(out), *extra]
    process = subprocess.Popen(command, env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    return process, LineReader(process.stdout)


def test_a_killed_tuner_resumes_from_its_checkpoint_with_the_same_history(
        tmp_path, tuner_graph):
    from aifi_learning.ros_clients.policy_gradient_tuner import tune_via_ros
    with pairs(['/aifi'], tmp_path, respawn=False):
        out = tmp_path / 'ros' / 'result.json'
        process, reader = _tuner(out)
        try:
            line = reader.wait_for(lambda text: 'episode 2/6' in text, READY_S)
            assert line is not None, reader.drain()
            process.send_signal(signal.SIGKILL)
            process.wait(timeout=10)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        assert not out.exists()
        checkpoint = out.parent / 'checkpoint.json'
        done = len(json.loads(checkpoint.read_text())['learner']['history']['payoffs'])
        assert 2 <= done < 6
        process, reader = _tuner(out)
        try:
            assert process.wait(timeout=60) == 0, reader.drain()
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        text = reader.drain()
        assert f'resumed from {checkpoint} after episode {done}' in text, text
        assert [line for line in text.splitlines() if 'episode 1/6' in line] == []
        resumed = json.loads(out.read_text())
        # the same learning, never stopped, in this process
        client = tuner_graph(['/aifi'], timeout=5.0, log=Log())
        _, straight, _ = tune_via_ros(client, 6, 2, 1, seed=7, log=lambda *a: None)
        assert len(resumed['payoffs']) == 6
        assert same(resumed['payoffs'], straight.payoffs)
        assert same(resumed['thetas'], straight.thetas) and resumed['alphas'] == straight.alphas


def test_a_batch_is_spread_over_two_fish_and_measures_what_one_fish_measures(
        tmp_path, tuner_graph):
    batch = thetas(12, seed=1)
    with pairs(['/aifi0', '/aifi1'], tmp_path, respawn=False):
        both = tuner_graph(['/aifi0', '/aifi1'], seed=3, log=Log())
        together = both.evaluate(batch)
        assert set(both.runs_by_pair) == {'/aifi0', '/aifi1'}, both.runs_by_pair   # both served
        assert sum(both.runs_by_pair.values()) == len(batch)
        alone = tuner_graph(['/aifi1'], seed=3, log=Log())
        assert same(alone.evaluate(batch), together)
        assert all(10 < angle < 150 for angle in together)


def test_aifi_learn_sharp_turn_via_ros_on_two_fish_processes(tmp_path):
    out = tmp_path / 'st'
    result = subprocess.run(
        [sys.executable, '-m', 'aifi_learning.cli', 'learn-sharp-turn', '--via-ros', '--fish', '2',
         '--episodes', '2', '--trials', '3', '--repeats', '1', '--out', str(out)],
        env=ros_subprocess_env(), stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'runs per fish' in result.stdout and '/aifi0' in result.stdout, result.stdout
    history = json.loads((out / 'sharp_turn_learning.json').read_text())
    assert len(history['payoffs']) == 2 and history['via'] == 'ros'
    assert (out / 'checkpoint_ros.json').is_file()
