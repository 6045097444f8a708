"""policy_gradient_tuner: Algorithm 6.1 as a ROS client of the swim-pattern layer.

What it learns is an objective of :mod:`aifi_learning.swim_objectives`
(``objective``: ``sharp_turn``, the chapter's experiment and the default;
``cruise_speed``; ``efficiency``). For every trial run it does what a person
with ``ros2 param`` and ``ros2 service`` would do, through the standard
interfaces only:

1. ``set_parameters_atomically`` on ``<ns>/swim_pattern_node`` with the
   trial's values of the objective's group (the eight ``sharp_turn.*``, or
   the four ``cruise.*``; refused sets are errors);
2. on ``<ns>/sim_node`` the run's own ``seed`` (so the sensor noise differs
   from run to run, as on the real fish), the objective's ``tank_file`` and
   ``start_poses`` (the default tank for the turn, the 10 m lane for the
   cruise) and ``paused``; then ``<ns>/reset`` (std_srvs/Trigger): the fish
   at its start, at rest, the world held;
3. the objective's pattern (``sharp_turn_left``, ``cruise_straight``) on
   ``<ns>/swim_pattern/command``, acknowledged on ``<ns>/swim_pattern/active``;
   then ``paused`` false;
4. it measures the payoff as the chapter did, on simulated time
   (the stamps of the samples, i.e. ``/clock``; the world stays in lockstep):
   for the turn it waits for ``<ns>/swim_pattern/done`` and reads the final
   turning angle from the head compass (``<ns>/imu`` yaw) over the turn's
   ticks; for the cruise it runs for the objective's 10 simulated seconds
   and reads the speed from the overhead camera (``<ns>/ground_truth/odom``;
   evaluation, as the chapter's camera was) and the power from the servo
   currents (``<ns>/joint_states`` effort) and the battery voltage
   (``<ns>/battery``) over the measuring window, then commands ``stop`` and
   lets the tail come straight (0.5 s) before the next run.

Holding the world from the reset to the acknowledgement makes a run
exact: the pattern starts on the first tick after the reset whatever the
message timing, so a run with a seed measures the same payoff to the last
bit, on any pair, in any process (before this, the few ticks between the
reset and the command's arrival varied and the angle with them, by ±1.5°).

Because it only talks ROS, the pairs (sim_node + swim_pattern_node) it
drives can run in this process, in others, or on other machines of the
same ROS domain. With several pairs (``namespaces``), the runs of a batch
are spread over them and run concurrently, each on the first free pair;
run j of the whole learning gets seed ``seed * 1_000_003 + j`` whichever
pair runs it (as :class:`aifi_learning.sharp_turn_learning.PooledTurns`
gives it in-process), so the results do not depend on the pairs.

Faults. A run that cannot finish because its pair is gone or stuck (a
service no longer offered or not answering within ``timeout`` wall
seconds, the swim-pattern node no longer subscribed to its commands, no
``done`` within ``timeout``) is *interrupted*: the tuner logs what
happened, puts the run back at the head of the queue, waits until the
pair's services and command subscriber are there again (a restarted node
counts), and runs it again from scratch (parameters, seed, reset); its
partial result is never used. Other pairs go on meanwhile. After
``give_up`` wall seconds with every pair down it raises
:class:`TrialError`. A refused parameter set, seed or reset is bad input,
not a fault: :class:`TrialError` at once.

The ``policy_gradient_tuner`` executable (:func:`main`, ``--objective``) and
``aifi learn-swim --via-ros --objective ...`` checkpoint after every episode
with :mod:`aifi_learning.swim_learning`'s checkpoint, and resume it.
"""

import collections
import functools
import math
import re
import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aifi_msgs_py import convert, ros_qos, topics
from aifi_learning.swim_objectives import DEFAULT_OBJECTIVE, RunSamples, get_objective

DEFAULT_TIMEOUT = 10.0     # wall s: a step (service answer, done) that takes longer is a fault
DEFAULT_GIVE_UP = 600.0    # wall s with every pair down before the tuner gives up
RETRY_PAUSE = 0.5          # wall s between a fault and the next attempt on that pair
STILL_WAITING_EVERY = 60.0  # wall s between "still waiting" reminders
IMU_QUEUE = 2000           # compass samples the subscription holds (40 s of simulated time)
STALL_S = 1.0              # wall s without a compass sample mid-run: the world is stuck
STOP_SETTLE_S = 0.5        # simulated s after 'stop' before the next run: the tail straight
                           # (1 rad at the generator's 8 rad/s rate limit takes 0.125 s)


class TrialError(RuntimeError):
    """A trial that cannot be run: refused input, or every pair down for ``give_up`` s."""


def _double(name, value):
    return ParameterMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))


def _bool(name, value):
    return ParameterMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_BOOL, bool_value=bool(value)))


def _integer(name, value):
    return ParameterMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_INTEGER, integer_value=int(value)))


def _parameter(name, value):
    """A parameter message of ``value``'s type (bool, int, str or a list of floats)."""
    if isinstance(value, bool):
        return _bool(name, value)
    if isinstance(value, int):
        return _integer(name, value)
    if isinstance(value, str):
        return ParameterMsg(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=value))
    return ParameterMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[float(v) for v in value]))


def _stamp(msg):
    stamp = msg.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9


def _lost(stamps, begin, what):
    """Why ``stamps`` (a window starting at ``begin``) are incomplete, or None if whole."""
    if len(stamps) < 2:
        return f'{len(stamps)} {what} sample(s) arrived'
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    period = gaps[len(gaps) // 2]
    if stamps[0] - begin > 1.5 * period or gaps[-1] > 1.5 * period:
        return (f'{what} samples were lost on the way (the largest gap is '
                f'{gaps[-1]:.3f} s, the sampling period {period:.3f} s)')
    return None


# The readings a cruise payoff is measured from: topic -> (message type, value of a message).
_CRUISE_STREAMS = {
    topics.GROUND_TRUTH_ODOM: (Odometry, lambda m: (m.pose.pose.position.x,
                                                    m.pose.pose.position.y)),
    topics.JOINT_STATES: (JointState, lambda m: convert.joints_from_msg(m).currents),
    topics.BATTERY: (BatteryState, lambda m: m.voltage),
}
_STREAM_WHAT = {topics.GROUND_TRUTH_ODOM: 'camera', topics.JOINT_STATES: 'servo current',
                topics.BATTERY: 'battery voltage'}


def normalise_namespace(namespace):
    return '/' + namespace.strip('/')


class _Run:
    """One run of a batch: its index in the batch, theta and seed."""

    def __init__(self, index, theta, seed):
        self.index, self.theta, self.seed = index, list(theta), seed
        self.interrupted_at = None  # wall time of its first interruption


class FishPair:
    """The clients, publisher and subscriptions for the pair under one namespace, and the
    state of the run it is doing (a small state machine polled by :class:`SwimTrialClient`)."""

    def __init__(self, node, namespace, objective=DEFAULT_OBJECTIVE):
        self.objective = get_objective(objective)
        self.namespace = normalise_namespace(namespace)
        ns = self.namespace.rstrip('/') + '/'
        self.swim_params = node.create_client(
            SetParametersAtomically, ns + 'swim_pattern_node/set_parameters_atomically')
        self.swim_get = node.create_client(GetParameters, ns + 'swim_pattern_node/get_parameters')
        self.sim_params = node.create_client(
            SetParametersAtomically, ns + 'sim_node/set_parameters_atomically')
        self.reset = node.create_client(Trigger, ns + topics.RESET_SERVICE)
        self.command = node.create_publisher(String, ns + topics.SWIM_PATTERN_COMMAND,
                                             ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        self.samples, self.done, self.active = [], [], []
        self.last_sample_at = 0.0
        # A deep queue: the world runs as fast as the pair can go, and a tuner that falls
        # behind for a moment must not lose the compass samples the payoff is read from.
        imu_qos = ros_qos.for_topic(topics.IMU)
        imu_qos.depth = IMU_QUEUE
        node.create_subscription(Imu, ns + topics.IMU, self._on_imu, imu_qos)
        node.create_subscription(String, ns + topics.SWIM_PATTERN_DONE,
                                 lambda m: self.done.append(m.data),
                                 ros_qos.for_topic(topics.SWIM_PATTERN_DONE))
        node.create_subscription(String, ns + topics.SWIM_PATTERN_ACTIVE,
                                 lambda m: self.active.append(m.data),
                                 ros_qos.for_topic(topics.SWIM_PATTERN_ACTIVE))
        # The cruise's camera track, servo currents and battery voltage: (stamp, value).
        self.streams = {}
        if self.objective.measure != 'turn':
            for topic, (msg_type, read) in _CRUISE_STREAMS.items():
                qos = ros_qos.for_topic(topic)
                qos.depth = IMU_QUEUE
                samples = self.streams[topic] = []
                node.create_subscription(msg_type, ns + topic,
                                         functools.partial(self._on_sample, samples, read), qos)
        self.run = None           # the _Run in progress
        self.step = None          # see SwimTrialClient._poll
        self.future = None
        self.step_started = 0.0
        self.fresh = True         # not yet (or no longer) known to be idle and unpaused
        self.settle_time = self.dt = None   # the swim node's generator.turn_settle_time, tick
        self.t0 = self.t_end = None
        self.after_stop = None    # the 'stop' step: what follows it ('settings' or 'finish')
        self.stopped_at = None    # compass stamp when the stop was acknowledged
        self.value = None         # the payoff of a run that is stopping
        self.down_since = None    # wall time of the fault that took it down; None when up
        self.retry_at = 0.0
        self.reminded_at = 0.0

    def _on_imu(self, msg):
        stamp = msg.header.stamp
        self.last_sample_at = time.monotonic()
        self.samples.append((stamp.sec + stamp.nanosec * 1e-9, convert.imu_from_msg(msg).yaw))
        if len(self.samples) > 2 * IMU_QUEUE:   # between runs nobody reads them
            del self.samples[:IMU_QUEUE]

    @staticmethod
    def _on_sample(samples, read, msg):
        samples.append((_stamp(msg), read(msg)))
        if len(samples) > 2 * IMU_QUEUE:
            del samples[:IMU_QUEUE]

    @property
    def yaws(self):
        """The compass yaws of the last finished run (the window it was measured on)."""
        return [yaw for _, yaw in self.window()]

    def window(self):
        """(stamp, yaw) from the first tick after the reset to the tick the turn ended."""
        if self.t0 is None:
            return []
        half = 0.5 * self.dt
        return sorted((s, y) for s, y in self.samples
                      if self.t0 + half < s <= self.t_end + half)

    def lost_samples(self):
        """Why the samples of the run are incomplete (one lost on the way), or None."""
        if self.objective.measure == 'turn':
            return _lost([stamp for stamp, _ in self.window()], self.t0, 'compass (turn)')
        begin = self.t0 + self.objective.settle
        for topic, samples in self.streams.items():
            window = self.objective.in_window(sorted(samples), self.t0)
            lost = _lost([stamp for stamp, _ in window], begin, f'{_STREAM_WHAT[topic]} (run)')
            if lost is not None:
                return lost
        return None

    def measured(self):
        """Whether every sample of the run is in: each stream has one past the window."""
        if self.objective.measure == 'turn':
            return bool(self.done and self.samples and
                        self.samples[-1][0] >= self.t_end - 0.5 * self.dt)
        end = self.t_end + 0.5 * self.dt
        return all(samples and max(s for s, _ in samples[-4:]) > end
                   for samples in self.streams.values())

    def run_samples(self):
        """The :class:`RunSamples` the objective's payoff is read from."""
        streams = {topic: sorted(samples) for topic, samples in self.streams.items()}
        return RunSamples(
            t0=self.t0, yaws=self.yaws,
            track=[(t, x, y) for t, (x, y) in streams.get(topics.GROUND_TRUTH_ODOM, [])],
            currents=streams.get(topics.JOINT_STATES, []),
            voltages=streams.get(topics.BATTERY, []))

    def missing(self):
        """What of the pair is not there (empty when it is all there)."""
        what = [c.srv_name for c in (self.swim_params, self.swim_get, self.sim_params,
                                     self.reset) if not c.service_is_ready()]
        if self.command.get_subscription_count() == 0:
            what.append(f'a subscriber of {self.command.topic_name}')
        return what

    def who(self):
        """Which node the current step waits for."""
        if self.step in ('halt', 'run', 'stop'):
            return 'swim_pattern_node or sim_node'
        if self.step in ('settings', 'parameters', 'command'):
            return 'swim_pattern_node'
        return 'sim_node'


class SwimTrialClient:
    """Runs trials of ``objective`` (default the sharp turn) on the fish under
    ``namespace`` (or every one of ``namespaces``) through ROS interfaces. See the
    module docstring.

    ``log`` has ``info(str)`` and ``warning(str)`` (default: the node's logger).
    ``next_seed`` is the seed of the next run; ``episode`` the number of episodes
    done (both kept by :func:`aifi_learning.swim_learning.learn_swim_pattern`).
    """

    def __init__(self, node, executor, namespace='/aifi', timeout=DEFAULT_TIMEOUT, seed=0,
                 namespaces=None, give_up=DEFAULT_GIVE_UP, log=None,
                 objective=DEFAULT_OBJECTIVE):
        self.objective = get_objective(objective)
        self.node, self.executor = node, executor
        self.timeout, self.give_up = float(timeout), float(give_up)
        self.log = log or node.get_logger()
        self.next_seed = seed * 1_000_003
        self.episode = 0
        names = [normalise_namespace(n) for n in (namespaces or [namespace])]
        if len(set(names)) != len(names):
            raise ValueError(f'namespaces must be distinct: {names}')
        self.pairs = [FishPair(node, n, self.objective) for n in names]
        self.runs_by_pair = collections.Counter()   # namespace -> runs finished there
        self.interruptions = 0

    # -- the old single-pair interface (tests, scripts) ----------------------------------

    @property
    def yaws(self):
        return self.pairs[0].yaws

    def wait_until_ready(self, timeout=None):
        """Spin until every pair's services and command subscriber are there
        (``timeout`` wall seconds, default ``give_up``), saying so if it takes a while."""
        timeout = self.give_up if timeout is None else timeout
        started = time.monotonic()
        said = False
        while True:
            missing = [m for pair in self.pairs for m in pair.missing()]
            if not missing:
                if said:
                    self.log.info('every fish is there')
                return
            waited = time.monotonic() - started
            if waited > timeout:
                raise TrialError(f'not there after {timeout:g} s: {", ".join(missing)}')
            if not said and waited > 5.0:
                said = True
                self.log.info(f'waiting (up to {timeout:g} s) for {", ".join(missing)}')
            self.executor.spin_once(timeout_sec=0.05)

    def run_trial(self, theta, seed=None):
        """One run of ``theta`` (the objective's group): its payoff (for the sharp turn the
        final turning angle, deg)."""
        if seed is None:
            seed = self.next_seed
            self.next_seed += 1
        return self._run_batch([_Run(0, theta, seed)])[0]

    def evaluate(self, thetas):
        """A batch (the learner's ``evaluate``): run j gets seed ``next_seed + j``."""
        runs = [_Run(i, theta, self.next_seed + i) for i, theta in enumerate(thetas)]
        results = self._run_batch(runs)
        self.next_seed += len(runs)
        return results

    __call__ = evaluate

    def close(self):
        """Nothing to release: the node and executor belong to the caller."""

    # -- the batch loop ----------------------------------------------------------------

    def _run_batch(self, runs):
        self._batch_size = len(runs)
        queue = collections.deque(runs)
        results = [None] * len(runs)
        remaining = len(runs)
        while remaining:
            now = time.monotonic()
            for pair in self.pairs:
                if pair.run is None and queue and self._usable(pair, now):
                    self._start(pair, queue.popleft(), now)
            self.executor.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            for pair in self.pairs:
                if pair.run is None:
                    continue
                try:
                    value = self._poll(pair, now)
                except _Fault as fault:
                    queue.appendleft(self._interrupt(pair, fault, now))
                    continue
                if value is not None:
                    run = pair.run
                    self._finish(pair, run, now)
                    results[run.index] = value
                    remaining -= 1
            if queue and all(p.down_since is not None for p in self.pairs):
                self._check_give_up(now)
        return results

    def _usable(self, pair, now):
        """Up, or down but due for another attempt and all there again."""
        if pair.down_since is None:
            return True
        if now < pair.retry_at:
            return False
        missing = pair.missing()
        if missing:
            if now - pair.reminded_at >= STILL_WAITING_EVERY:
                pair.reminded_at = now
                self.log.warning(f'{pair.namespace}: still waiting ({now - pair.down_since:.0f} s)'
                                 f' for {", ".join(missing)}')
            pair.retry_at = now + RETRY_PAUSE
            return False
        return True

    def _check_give_up(self, now):
        longest = min(now - p.down_since for p in self.pairs)
        if longest > self.give_up:
            raise TrialError(
                f'gave up: no pair answered for {self.give_up:g} s '
                f'({", ".join(p.namespace for p in self.pairs)}); the checkpoint has every '
                'finished episode: start the tuner again to go on')

    def _label(self, run):
        return f'trial {run.index + 1}/{self._batch_size} of episode {self.episode + 1}'

    def _interrupt(self, pair, fault, now):
        run, what = pair.run, str(fault)
        pair.run, pair.step, pair.future = None, None, None
        pair.fresh = True
        self.interruptions += 1
        if not fault.down:
            self.log.warning(f'{what} during {self._label(run)}; repeating it from scratch')
            return run
        if run.interrupted_at is None:
            run.interrupted_at = now
        if pair.down_since is None:
            pair.down_since = pair.reminded_at = now
            self.log.warning(f'{what} during {self._label(run)}; waiting for it to come back '
                             f'(giving up after {self.give_up:g} s); the trial will be repeated '
                             'from scratch')
        pair.retry_at = now + RETRY_PAUSE
        return run

    def _finish(self, pair, run, now):
        self.runs_by_pair[pair.namespace] += 1
        pair.run, pair.step, pair.future = None, None, None
        if pair.down_since is not None:
            self.log.info(f'{pair.namespace} is back after {now - pair.down_since:.1f} s: '
                          f'{self._label(run)} repeated from scratch, resumed')
            pair.down_since = None
        elif run.interrupted_at is not None:
            self.log.info(f'{self._label(run)}, interrupted on another pair, repeated on '
                          f'{pair.namespace}')

    # -- one run on one pair: a state machine ----------------------------------------------
    #
    # A pair not known to be ready (at the start, after a fault) first stops its fish:
    #   hold      sim_node paused := true
    #   halt      'level' and 'stop', until swim_pattern/active acknowledges them
    #   release   paused := false (a tuner killed mid-trial may have left it paused)
    #   stop      until swim_pattern/active says 'stop' (a sharp turn left running ends
    #             first), then STOP_SETTLE_S of simulated time: the tail straight (a cruise
    #             left running would otherwise start the next one from its bent tail)
    # and then reads
    #   settings  generator.turn_settle_time and control_rate of swim_pattern_node
    # then every run is
    #   parameters  the objective's group (sharp_turn.* or cruise.*) on swim_pattern_node
    #   pause       seed := the run's seed, the objective's tank_file and start_poses,
    #               paused := true on sim_node
    #   reset       the world rebuilt and held at its tick 0, at simulated time t0
    #   command     the objective's pattern, until swim_pattern/active acknowledges it (at t0)
    #   go          paused := false
    #   run         the sharp turn: until swim_pattern/done and the compass sample of the
    #               turn's last tick; the cruise: until every stream (camera, servo
    #               currents, battery) has a sample past t0 + the objective's duration
    #   hold, halt, release, stop   (cruise) the fish stopped as above
    # so the pattern starts on the first tick after the reset whatever the timing of the
    # messages, and the payoff is read on simulated time from samples stamped after t0
    # (the turn: bend, return stroke and glide; the cruise: its measuring window): a run
    # with a seed measures the same payoff every time.

    def _call(self, pair, client, request, step, now):
        pair.step, pair.step_started = step, now
        pair.future = client.call_async(request)

    def _wait(self, pair, step, now):
        pair.step, pair.step_started, pair.future = step, now, None

    def _sim_set(self, pair, step, now, **values):
        parameters = [_parameter(k, v) for k, v in values.items()]
        self._call(pair, pair.sim_params, SetParametersAtomically.Request(parameters=parameters),
                   step, now)

    def _start(self, pair, run, now):
        pair.run = run
        if pair.fresh:
            self._stop(pair, now, 'settings')
        else:
            self._set_parameters(pair, now)

    def _set_parameters(self, pair, now):
        self._call(pair, pair.swim_params, SetParametersAtomically.Request(parameters=[
            _double(name, value) for name, value in zip(self.objective.parameter_names,
                                                        pair.run.theta)]),
            'parameters', now)

    def _stop(self, pair, now, then):
        """Stop the fish, then go on to ``then``: hold the world, command 'level' and 'stop'
        (acknowledged), release it, and wait STOP_SETTLE_S of simulated time after
        swim_pattern/active says 'stop'. Commands go in while the world is held: one that
        reaches swim_pattern_node while the world runs in lockstep leaves a tick
        unanswered and the world stuck for sim_node's lockstep_timeout (2 s)."""
        pair.after_stop, pair.stopped_at = then, None
        self._sim_set(pair, 'hold', now, paused=True)

    _CLIENT_OF_STEP = {'hold': 'sim_params', 'release': 'sim_params', 'settings': 'swim_get',
                       'parameters': 'swim_params', 'pause': 'sim_params', 'reset': 'reset',
                       'go': 'sim_params'}

    def _poll(self, pair, now):
        """Advance ``pair``'s run; its payoff once finished, else None. Raises _Fault."""
        run, objective = pair.run, self.objective
        if pair.step in ('halt', 'command', 'run', 'stop'):
            if pair.command.get_subscription_count() == 0:
                raise _Fault(f'swim_pattern_node under {pair.namespace} is gone')
            turn = objective.measure == 'turn'
            # A turn must be done within the timeout; a cruise run must keep moving (below).
            if now - pair.step_started > self.timeout and (pair.step != 'run' or turn):
                what = {'halt': 'no acknowledgement of stop on swim_pattern/active',
                        'command': f'no acknowledgement of {objective.pattern} on '
                                   'swim_pattern/active',
                        'run': 'no swim_pattern/done',
                        'stop': 'the fish did not stop'}
                raise _Fault(f'{what[pair.step]} from {pair.namespace} within {self.timeout:g} s '
                             '(swim_pattern_node or sim_node stopped answering)')
            if pair.step == 'halt':
                if pair.active:
                    self._sim_set(pair, 'release', now, paused=False)
            elif pair.step == 'command':
                if objective.pattern in pair.active:
                    self._sim_set(pair, 'go', now, paused=False)
            elif pair.step == 'stop':
                if pair.stopped_at is None:
                    if 'stop' in pair.active and pair.samples:
                        pair.stopped_at = pair.samples[-1][0]
                elif pair.samples[-1][0] >= pair.stopped_at + STOP_SETTLE_S:
                    if pair.after_stop == 'finish':
                        return pair.value
                    self._call(pair, pair.swim_get, GetParameters.Request(
                        names=['generator.turn_settle_time', 'control_rate']), 'settings', now)
            elif pair.measured():
                lost = pair.lost_samples()
                if lost is not None:
                    raise _Fault(f'{pair.namespace}: {lost}', down=False)
                value = objective.payoff(pair.run_samples())
                if turn:
                    return value
                pair.value = value
                self._stop(pair, now, 'finish')
            elif now - max(pair.last_sample_at, pair.step_started) > min(STALL_S, self.timeout):
                # A lockstep tick nobody answered: sim_node would go on after its
                # lockstep_timeout without the answer, and the run would not be exact.
                raise _Fault(f'the world under {pair.namespace} stopped moving (no compass '
                             f'sample for {min(STALL_S, self.timeout):g} s)', down=False)
            elif pair.samples and pair.samples[-1][0] > pair.t_end + 5.0:
                what = ('did not report done' if turn else
                        f'sent no {", ".join(_STREAM_WHAT[t] for t, v in pair.streams.items() if not v)} samples')
                raise TrialError(
                    f'the pair under {pair.namespace} {what} 5 s of simulated time after the '
                    f'run should have ended (t = {pair.t_end:.2f} s)')
            return None
        future = pair.future
        client = getattr(pair, self._CLIENT_OF_STEP[pair.step])
        if not future.done():
            if not client.service_is_ready():
                raise _Fault(f'{pair.who()} under {pair.namespace} is gone ({client.srv_name} '
                             'no longer offered)')
            if now - pair.step_started > self.timeout:
                raise _Fault(f'{pair.who()} under {pair.namespace} stopped answering '
                             f'({client.srv_name}: no answer within {self.timeout:g} s)')
            return None
        response = future.result()
        if response is None:
            raise _Fault(f'{pair.who()} under {pair.namespace}: the call failed')
        step = pair.step
        if step in ('hold', 'release', 'pause', 'go', 'parameters') and \
                not response.result.successful:
            what = {'parameters': f'the {objective.group} parameters {run.theta}',
                    'pause': f'seed {run.seed}, the {objective.name} set-up and paused := true',
                    'hold': 'paused := true'}.get(step, 'paused := false')
            raise TrialError(f'{client.srv_name} refused {what}: {response.result.reason}')
        if step == 'hold':
            pair.active.clear()
            self._wait(pair, 'halt', now)
            # 'level' (the vertical channel's neutral) and 'stop' are acknowledged on
            # swim_pattern/active at once, naming what runs (a sharp turn left running by
            # a tuner killed mid-trial runs to its end, once released; then 'stop' follows).
            pair.command.publish(String(data='level'))
            pair.command.publish(String(data='stop'))
        elif step == 'release':
            self._wait(pair, 'stop', now)
        elif step == 'settings':
            settle, rate = (v.double_value for v in response.values)
            if not (settle >= 0.0 and rate > 0.0):
                raise TrialError(f'{client.srv_name}: no usable generator.turn_settle_time '
                                 f'({settle}) and control_rate ({rate})')
            pair.settle_time, pair.dt = settle, 1.0 / rate
            pair.fresh = False
            self._set_parameters(pair, now)
        elif step == 'parameters':
            self._sim_set(pair, 'pause', now, seed=run.seed % 2**31,
                          tank_file=objective.tank_path(), start_poses=list(objective.start),
                          paused=True)
        elif step == 'pause':
            self._call(pair, pair.reset, Trigger.Request(), 'reset', now)
        elif step == 'reset':
            match = _RESET_TIME.match(response.message or '')
            if not response.success or match is None:
                raise TrialError(f'sim_node under {pair.namespace} refused to reset: '
                                 f'{response.message}')
            pair.t0 = float(match.group(1))
            if objective.measure == 'turn':
                names = objective.names
                moving = run.theta[names.index('bend_duration')] + \
                    run.theta[names.index('return_duration')]
                ticks = math.ceil((moving + pair.settle_time) / pair.dt - 1e-6)
                pair.t_end = pair.t0 + ticks * pair.dt
            else:
                pair.t_end = objective.window_end(pair.t0)
            # (older samples, even from a simulator since restarted at 0, cannot mix in)
            pair.samples.clear()
            for samples in pair.streams.values():
                samples.clear()
            pair.done.clear()
            pair.active.clear()
            self._wait(pair, 'command', now)
            pair.command.publish(String(data=objective.pattern))
        elif step == 'go':
            self._wait(pair, 'run', now)
        return None


_RESET_TIME = re.compile(r'reset at t = ([0-9.eE+-]+) s')


class _Fault(Exception):
    """A run interrupted by its pair (gone, stuck: ``down``; repeat it when the pair is
    back) or by the way (samples lost: repeat it at once)."""

    def __init__(self, message, down=True):
        super().__init__(message)
        self.down = down


def tune_via_ros(client, episodes=50, trials=30, repeats=3, seed=0, log=print, checkpoint=None,
                 on_episode=None):
    """Algorithm 6.1 over ``client`` (a :class:`SwimTrialClient`) on its objective: the
    in-process learning (:func:`~aifi_learning.swim_learning.learn_swim_pattern`) with the
    client as its evaluator, so the same checkpoint is written after every episode and
    resumed. Returns (learner, history, wall seconds)."""
    from aifi_learning.swim_learning import learn_swim_pattern
    client.next_seed = seed * 1_000_003
    return learn_swim_pattern(episodes, trials, repeats, seed, log=log, checkpoint=checkpoint,
                              on_episode=on_episode, evaluator=client,
                              objective=client.objective)


# The name it had when the sharp turn was its only objective.
TurnTrialClient = SwimTrialClient


def _add_tuner_options(parser):
    """The options the executable and ``aifi learn-sharp-turn --via-ros`` share."""
    parser.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT,
                        help='wall seconds a step may take before its run counts as '
                             f'interrupted (default {DEFAULT_TIMEOUT:g})')
    parser.add_argument('--give-up', type=float, default=DEFAULT_GIVE_UP,
                        help='wall seconds to wait for a pair that went away before giving '
                             f'up (default {DEFAULT_GIVE_UP:g})')


def main(argv=None):
    """The ``policy_gradient_tuner`` executable: tune the fish under ``--namespace``."""
    import argparse
    import json
    import sys
    from pathlib import Path

    import rclpy
    from aifi_msgs_py.env import confine_dds
    from aifi_msgs_py.files import atomic_write
    from aifi_msgs_py.ros_runtime import make_executor
    from aifi_learning.swim_learning import CheckpointError, load_checkpoint
    from aifi_learning.swim_objectives import OBJECTIVES

    argv = list(sys.argv if argv is None else argv)
    ours = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(
        prog='policy_gradient_tuner', description=__doc__.split('\n')[0],
        epilog='Several fish: --namespace /aifi0 --namespace /aifi1 (each pair with its own '
               '/clock, e.g. -r /clock:=/aifi0/clock on both of its nodes).')
    parser.add_argument('--namespace', action='append', default=None,
                        help='fish to tune (default /aifi); repeat it for several fish')
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--trials', type=int, default=30)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--objective', choices=list(OBJECTIVES), default=DEFAULT_OBJECTIVE,
                        help='sharp_turn (the final turning angle, compass; the default), '
                             'cruise_speed (steady speed, overhead camera) or efficiency '
                             '(speed per watt, servo currents)')
    parser.add_argument('--out', default=None,
                        help='result file (JSON; default '
                             'runs/<objective>_ros/<objective>_learning.json)')
    parser.add_argument('--checkpoint', default=None,
                        help='checkpoint written after every episode and resumed if present '
                             '(default: checkpoint.json beside --out)')
    _add_tuner_options(parser)
    options = parser.parse_args(ours)
    name = options.objective
    out = Path(options.out or f'runs/{name}_ros/{name}_learning.json')
    checkpoint = Path(options.checkpoint) if options.checkpoint else out.parent / 'checkpoint.json'
    confine_dds()
    rclpy.init(args=argv)
    node = rclpy.create_node('policy_gradient_tuner')
    executor = make_executor('events')
    executor.add_node(node)
    logger = node.get_logger()
    try:
        if checkpoint.exists():   # a corrupt one is refused now, not once the fish are found
            load_checkpoint(checkpoint)
        client = SwimTrialClient(node, executor, namespaces=options.namespace or ['/aifi'],
                                 timeout=options.timeout, give_up=options.give_up,
                                 objective=name)
        client.wait_until_ready()
        _, history, wall = tune_via_ros(client, options.episodes, options.trials,
                                        options.repeats, options.seed, log=logger.info,
                                        checkpoint=checkpoint)
        objective = client.objective
        atomic_write(out, json.dumps({'wall_s': wall, 'objective': name, 'names': objective.names,
                                      'runs_by_pair': dict(client.runs_by_pair),
                                      'interruptions': client.interruptions,
                                      **history.to_dict()}) + '\n')
        logger.info(f'{objective.format(history.payoffs[0])} -> '
                    f'{objective.format(history.payoffs[-1])} in '
                    f'{len(history.payoffs)} episodes, {wall:.0f} s; wrote {out}')
        return 0
    except (TrialError, CheckpointError, ValueError, OSError) as exc:
        logger.error(str(exc))
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    import sys
    sys.exit(main())
