"""Ctrl-C on a running lockstep graph (what a terminal does: SIGINT to every process of the
group at once) ends each node cleanly, mid-tick or not: exit 0, no FATAL, no traceback.

rclpy's own SIGINT handler shut the context down under a callback that was publishing
(rclpy 7.1.6, EventsExecutor: "publisher's context is invalid" logged FATAL, once a crash
in spin_once); ``run_nodes`` now only flags the stop and lets the callback finish.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE
from rostest_utils import LineReader, ros_subprocess_env

pytestmark = pytest.mark.slow

NODES = {
    'sim_node': ['aifi_sim.sim_node', '-p', 'lockstep:=true'],
    'swim_pattern_node': ['aifi_swim_patterns.swim_pattern_node'],
    'behaviour_node': ['aifi_behaviours.behaviour_node'],
    'planner_node': ['aifi_cognitive.planner_node', '-p', 'mode:=deploy',
                     '-p', f'q_table:={SHIPPED_TABLE}'],
}


def _start(module, *params):
    return subprocess.Popen(
        [sys.executable, '-m', module, '--ros-args', '-r', '__ns:=/aifi', *params],
        env=ros_subprocess_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_run_ends_every_node_cleanly(signum):
    processes = {name: _start(*argv) for name, argv in NODES.items()}
    readers = {name: LineReader(p.stdout) for name, p in processes.items()}
    try:
        for name, reader in readers.items():
            assert reader.wait_for(lambda line: 'ready' in line, 30.0) is not None, (
                name, reader.drain())
        time.sleep(2.0)   # the lockstep graph ticking as fast as it can
        assert all(p.poll() is None for p in processes.values())
        for p in processes.values():
            os.kill(p.pid, signum)
        deadline = time.monotonic() + 10.0
        codes = {name: p.wait(timeout=max(0.1, deadline - time.monotonic()))
                 for name, p in processes.items()}
        outputs = {name: reader.drain(timeout_sec=0.5) for name, reader in readers.items()}
        for name, code in codes.items():
            assert code == 0, (name, code, outputs[name])
            assert 'FATAL' not in outputs[name] and 'Traceback' not in outputs[name], (
                name, outputs[name])
    finally:
        for p in processes.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
            p.stdout.close()
