"""Helpers for tests that use ROS 2 (plain module, importable from any test).

Following rclpy's own tests: every test gets its own ``rclpy.context.Context``
(see the ``ros_context`` fixture in ``conftest.py``) and spins an executor
until a condition holds, with a wall-clock timeout instead of sleeps.
"""

import os
import queue
import threading
import time

DISCOVERY_RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
DEFAULT_DISCOVERY_RANGE = 'LOCALHOST'


def spin_until(executor, predicate, timeout_sec):
    """Spin ``executor`` until ``predicate()`` is true or ``timeout_sec`` of wall time pass.

    Returns whether the predicate became true. The predicate is checked before
    the first spin and after every ``spin_once(timeout_sec=0.01)``.
    """
    deadline = time.monotonic() + timeout_sec
    while not predicate():
        if time.monotonic() >= deadline:
            return bool(predicate())
        executor.spin_once(timeout_sec=0.01)
    return True


def ros_subprocess_env(base=None, **extra):
    """Environment for a child process that creates an rclpy context.

    A copy of ``base`` (default ``os.environ``) with DDS discovery defaulted to
    the loopback interface (a user's own setting wins), unbuffered Python and
    rcutils logging (so log lines can be read as they come), and ``extra``.
    The session's ``ROS_DOMAIN_ID`` is inherited from ``os.environ``.
    """
    env = dict(os.environ if base is None else base)
    env.setdefault(DISCOVERY_RANGE_VARIABLE, DEFAULT_DISCOVERY_RANGE)
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    env.update({k: str(v) for k, v in extra.items()})
    return env


class LineReader:
    """Collect the lines a subprocess writes to a text pipe, in a background thread."""

    def __init__(self, stream):
        self.lines = []
        self._queue = queue.Queue()
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream):
        for line in iter(stream.readline, ''):
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, predicate, timeout_sec):
        """Wait until a line with ``predicate(line)`` arrives; return it, or None.

        Returns None at the timeout or when the stream closes first.
        """
        deadline = time.monotonic() + timeout_sec
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                line = self._queue.get(timeout=min(remaining, 0.1))
            except queue.Empty:
                continue
            if line is None:
                self._queue.put(None)  # stay closed for later calls
                return None
            self.lines.append(line)
            if predicate(line):
                return line

    def drain(self, timeout_sec=1.0):
        """Collect what is left (after the process ended); return all text so far."""
        self._thread.join(timeout_sec)
        while True:
            try:
                line = self._queue.get_nowait()
            except queue.Empty:
                break
            if line is None:
                self._queue.put(None)
                break
            self.lines.append(line)
        return ''.join(self.lines)


def double_parameter(name, value):
    """An rcl_interfaces/Parameter message holding a double (for parameter-service calls)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


def string_parameter(name, value):
    """An rcl_interfaces/Parameter message holding a string."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                     string_value=value))


class LosesFirstAnswers:
    """``client`` whose first ``lost`` sends are acted on by the server but never answered
    to the caller (the future it gets never completes)."""

    def __init__(self, client, lost=1):
        self.client, self.lost, self.sent = client, lost, 0

    def call_async(self, request):
        from rclpy.task import Future
        self.sent += 1
        future = self.client.call_async(request)
        return Future() if self.sent <= self.lost else future

    def __getattr__(self, name):
        return getattr(self.client, name)
