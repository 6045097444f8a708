"""Simulated fish as separate processes: one ``sim_node`` + ``swim_pattern_node`` pair per
namespace, for the policy-gradient tuner (``aifi learn-sharp-turn --via-ros --fish N``).

Each pair runs in lockstep under its own namespace (``/aifi0``, ``/aifi1``, ...) with its
own simulated time: both of its nodes remap ``/clock`` to ``<ns>/clock``, since one
``/clock`` shared by several simulators would interleave their times. Every pair's
simulator names its fish ``aifi`` (``fish_names``), the key of its noise streams, so that
a run with a seed measures the same on any pair. The nodes are the
ordinary executables (``python -m aifi_sim.sim_node``, ``python -m
aifi_swim_patterns.swim_pattern_node``), so a pair started by hand, or on another machine
of the same ROS domain, serves the tuner the same way::

    sim_node --ros-args -r __ns:=/aifi1 -r /clock:=/aifi1/clock -p lockstep:=true \
        -p fish_names:=[aifi] &
    swim_pattern_node --ros-args -r __ns:=/aifi1 -r /clock:=/aifi1/clock &

With ``respawn`` a node that dies is started again (as ``launch``'s ``respawn=True``
does), and the tuner repeats the run it interrupted. This module starts processes only;
it does not import rclpy.
"""

import os
import signal
import subprocess
import sys
import threading
import time

from aifi_msgs_py.env import confine_dds

SIM_MODULE = 'aifi_sim.sim_node'
# Every pair's fish has the same name inside its simulator: the name keys the fish's noise
# streams, so run j (seed j) measures the same on every pair.
FISH_NAME = 'aifi'
SWIM_MODULE = 'aifi_swim_patterns.swim_pattern_node'


def pair_namespaces(count, prefix='/aifi'):
    """``['/aifi']`` for one fish, ``['/aifi0', '/aifi1', ...]`` for several."""
    return [prefix] if count == 1 else [f'{prefix}{i}' for i in range(count)]


def node_command(module, namespace, own_clock=True, parameters=None, python=None):
    """The command line of one node of the pair under ``namespace``."""
    command = [python or sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={namespace}']
    if own_clock:
        command += ['-r', f'/clock:={namespace.rstrip("/")}/clock']
    for name, value in (parameters or {}).items():
        command += ['-p', f'{name}:={value}']
    return command


def pair_commands(namespace, seed=0, own_clock=True, python=None):
    """``{'sim_node': argv, 'swim_pattern_node': argv}`` for the pair under ``namespace``."""
    return {
        'sim_node': node_command(SIM_MODULE, namespace, own_clock,
                                 {'lockstep': 'true', 'seed': int(seed),
                                  'fish_names': f'[{FISH_NAME}]'}, python),
        'swim_pattern_node': node_command(SWIM_MODULE, namespace, own_clock, None, python)}


class PairProcesses:
    """Start ``namespaces``' pairs as processes; with ``respawn``, restart any that dies.

    Use as a context manager; leaving it stops every process (SIGINT, then SIGKILL).
    ``output`` is a file object for the nodes' output (default: discarded).
    """

    def __init__(self, namespaces, seed=0, respawn=True, output=None, log=print, env=None,
                 own_clock=True):
        self.respawn, self.log = respawn, log
        self.output = output if output is not None else subprocess.DEVNULL
        self.env = dict(os.environ if env is None else env)
        confine_dds(self.env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.commands = {}
        for ns in namespaces:
            for name, argv in pair_commands(ns, seed, own_clock).items():
                self.commands[(ns, name)] = argv
        self.processes = {}
        self.restarts = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._watcher = None

    def start(self):
        for key in self.commands:
            self._spawn(key)
        if self.respawn:
            self._watcher = threading.Thread(target=self._watch, daemon=True)
            self._watcher.start()
        return self

    def _spawn(self, key):
        self.processes[key] = subprocess.Popen(
            self.commands[key], env=self.env, stdin=subprocess.DEVNULL, stdout=self.output,
            stderr=subprocess.STDOUT, start_new_session=True)

    def _watch(self):
        while not self._stop.wait(0.5):
            with self._lock:
                for key, process in list(self.processes.items()):
                    code = process.poll()
                    if code is not None and not self._stop.is_set():
                        ns, name = key
                        self.log(f'{name} under {ns} exited ({code}); starting it again')
                        self.restarts += 1
                        self._spawn(key)

    def process(self, namespace, name):
        return self.processes[(namespace, name)]

    def kill(self, namespace, name, sig=signal.SIGKILL):
        """Send ``sig`` to one node (a test's or a user's fault injection); wait for it."""
        with self._lock:
            process = self.processes[(namespace, name)]
            process.send_signal(sig)
            process.wait()

    def restart(self, namespace, name):
        with self._lock:
            self._spawn((namespace, name))

    def close(self):
        self._stop.set()
        if self._watcher is not None:
            self._watcher.join()
        with self._lock:
            for process in self.processes.values():
                if process.poll() is None:
                    process.send_signal(signal.SIGINT)
            deadline = time.monotonic() + 10.0
            for process in self.processes.values():
                try:
                    process.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()
