"""The full main job (``make run``: ``aifi report``), run once per test session in the background.

Its run takes about three minutes on two cores and no test can shorten it (it is what
``docs/results/summary.json`` records), so rather than have a test start it and wait, the
session starts it as soon as the tests are collected (``pytest_collection_finish`` in
``conftest.py``), if a selected test is marked ``full_main_job``, and the rest of the suite
runs meanwhile; the marked tests are moved to the end of the session (they wait for the
job). A test marked so gets the run from the ``full_main_job`` fixture and calls
:meth:`MainJobRun.wait`, which waits for the job to end and returns its report folder, or
:meth:`MainJobRun.summary`, the ``summary.json`` in it.

Besides ``docs/results/summary.json`` (tests/test_results_reproduce.py), the job's first two
stages are the chapter's two learning runs at their default sizes, the same calls as
``aifi learn-sharp-turn`` and ``aifi learn-border --trips 300 --seed 0``, whose results
tests/test_sharp_turn_learning.py and tests/test_border_learning.py check from the report
folder instead of learning them a second and third time (``ARGS`` says what sizes the
job ran with, for those tests to check).

The job runs at a lower CPU priority (``NICENESS``): it is a batch computation that only
has to be done by the time the last tests need it, and the suite's timing-sensitive
process tests keep the CPU they had without it.

The job is the README's command itself, ``aifi report --out DIR`` (``make run`` is
``aifi report``), in a child process with defaults for every size; only the report folder is
a temporary one. It picks a free ROS domain for its lap with ``domain_coordinator`` as it
does for a user, so it does not meet this session's graphs.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from aifi_learning import cli
from rostest_utils import ros_subprocess_env

MARKER = 'full_main_job'
COMMAND = ['report']   # `make run` is `aifi report $(ARGS)`; ARGS is empty by default
# What the command's options are (every one its default): the sizes the job runs with.
ARGS = vars(cli.build_parser().parse_args(COMMAND))
NICENESS = 10
# A guard against a hung job, not a measurement: the job takes about 3 minutes alone.
JOB_TIMEOUT_S = 900.0
# pytest-timeout for a test that waits for the job (the first of them may wait for all of it).
WAIT_TIMEOUT_S = JOB_TIMEOUT_S + 60


# Runs the job at a lower priority, SIGKILLed if pytest ends without stopping it (Linux:
# PR_SET_PDEATHSIG): set by a launcher that then execs the job (the niceness and the
# death signal survive exec), not by preexec_fn, which can deadlock in a threaded parent.
_LAUNCHER = ('import os, signal, sys\n'
             f'os.nice({NICENESS})\n'
             'if sys.platform == "linux":\n'
             '    import ctypes\n'
             '    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)\n'
             'os.execv(sys.executable, [sys.executable, *sys.argv[1:]])\n')


class MainJobRun:
    """One ``aifi report`` run in a child process (its own session), in a temporary folder."""

    def __init__(self):
        self.folder = Path(tempfile.mkdtemp(prefix='aifi-main-job-'))
        self.out = self.folder / 'report'
        self.log_path = self.folder / 'job.log'
        self.command = [sys.executable, '-m', 'aifi_learning.cli', *COMMAND, '--out',
                        str(self.out)]
        self.started = time.monotonic()
        # Without this session's ROS_DOMAIN_ID, which a user's choice of domain would be:
        # the job's lap then takes a free domain, away from the session's graphs.
        env = {k: v for k, v in ros_subprocess_env().items() if k != 'ROS_DOMAIN_ID'}
        with open(self.log_path, 'wb') as log:
            self.process = subprocess.Popen(
                [sys.executable, '-c', _LAUNCHER, *self.command[1:]], cwd=self.folder,
                env=env, stdin=subprocess.DEVNULL, stdout=log,
                stderr=subprocess.STDOUT, start_new_session=True)

    def _log_tail(self, lines=40):
        try:
            text = self.log_path.read_text(errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.splitlines()[-lines:])

    def wait(self):
        """Wait for the job to end; its report folder. Raises if it failed."""
        left = JOB_TIMEOUT_S - (time.monotonic() - self.started)
        try:
            returncode = self.process.wait(timeout=max(left, 1.0))
        except subprocess.TimeoutExpired:
            self.stop()
            raise AssertionError(f'`aifi report` did not end within {JOB_TIMEOUT_S:g} s; '
                                 f'its last lines:\n{self._log_tail()}') from None
        if returncode != 0:
            raise AssertionError(f'`aifi report` exited with {returncode}; its last lines:\n'
                                 f'{self._log_tail()}')
        return self.out

    def summary(self):
        """Wait for the job to end; its ``summary.json`` (a dict). Raises if it failed."""
        return json.loads((self.wait() / 'summary.json').read_text())

    def stop(self):
        """End the job's process group if it still runs, and remove its folder."""
        if self.process.poll() is None:
            for signum, wait_s in ((signal.SIGINT, 10.0), (signal.SIGKILL, 10.0)):
                try:
                    os.killpg(self.process.pid, signum)
                except ProcessLookupError:
                    break
                try:
                    self.process.wait(timeout=wait_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        shutil.rmtree(self.folder, ignore_errors=True)
