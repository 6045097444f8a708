"""The trial protocol of the policy-gradient tuner: one run of a swim pattern through ROS.

What it learns is an objective of :mod:`aifi_learning.experiments.training.swim_objectives`
(``objective``: ``sharp_turn``, the chapter's experiment and the default;
``cruise_speed``; ``efficiency``). For every trial run it does what a person
with ``ros2 param`` and ``ros2 service`` would do, through the standard
interfaces only:

1. ``set_parameters_atomically`` on ``<ns>/swim_pattern_node`` with the
   trial's values of the objective's group (the eight ``sharp_turn.*``, or
   the four ``cruise.*``; refused sets are errors);
2. on ``<ns>/sim_node`` the run's own ``seed`` (so the sensor noise differs
   from run to run, as on the real fish), the objective's ``tank_file`` and
   ``start_poses`` (the default tank for the turn, the 50 m lane for the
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
pair runs it (as :class:`aifi_learning.experiments.training.swim_learning.SwimRuns`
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
"""

import collections
import functools
import math
import time

from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from std_msgs.msg import String
from std_srvs.srv import Trigger

from aifi_msgs_py import topics
from aifi_msgs_py.ros.calls import RESEND_AFTER_S, ResentCall
from aifi_msgs_py.ros.remote_params import parameter_msg
from aifi_learning.experiments.training.swim_objectives import DEFAULT_OBJECTIVE, get_objective
from aifi_learning.ros_clients.fish_pair import _STREAM_WHAT, FishPair, normalise_namespace

DEFAULT_TIMEOUT = 10.0     # wall s: a step (service answer, done) that takes longer is a fault
DEFAULT_GIVE_UP = 600.0    # wall s with every pair down before the tuner gives up
RETRY_PAUSE = 0.5          # wall s between a fault and the next attempt on that pair
STILL_WAITING_EVERY = 60.0  # wall s between "still waiting" reminders
STALL_S = 1.0              # wall s without a compass sample mid-run: the world is stuck
STOP_SETTLE_S = 0.5        # simulated s after 'stop' before the next run: the tail straight
                           # (1 rad at the generator's 8 rad/s rate limit takes 0.125 s)



class TrialError(RuntimeError):
    """A trial that cannot be run: refused input, or every pair down for ``give_up`` s."""


class _Fault(Exception):
    """A run interrupted by its pair (gone, stuck: ``down``; repeat it when the pair is
    back) or by the way (samples lost: repeat it at once)."""

    def __init__(self, message, down=True):
        super().__init__(message)
        self.down = down


class _Run:
    """One run of a batch: its index in the batch, theta and seed."""

    def __init__(self, index, theta, seed):
        self.index, self.theta, self.seed = index, list(theta), seed
        self.interrupted_at = None  # wall time of its first interruption




class SwimTrialClient:
    """Runs trials of ``objective`` (default the sharp turn) on the fish under
    ``namespace`` (or every one of ``namespaces``) through ROS interfaces. See the
    module docstring.

    ``log`` has ``info(str)`` and ``warning(str)`` (default: the node's logger).
    ``next_seed`` is the seed of the next run; ``episode`` the number of episodes
    done (both kept by
    :func:`aifi_learning.experiments.training.swim_learning.learn_swim_pattern`).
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
                    value = pair.handler(pair, now)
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
        pair.run, pair.handler, pair.call = None, None, None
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
        pair.run, pair.handler, pair.call = None, None, None
        if pair.down_since is not None:
            self.log.info(f'{pair.namespace} is back after {now - pair.down_since:.1f} s: '
                          f'{self._label(run)} repeated from scratch, resumed')
            pair.down_since = None
        elif run.interrupted_at is not None:
            self.log.info(f'{self._label(run)}, interrupted on another pair, repeated on '
                          f'{pair.namespace}')

    # -- one run on one pair: its steps ---------------------------------------------------
    #
    # A pair not known to be ready (at the start, after a fault) first stops its fish
    # (_stop: hold, halting, released, stopping) and reads swim_pattern_node's
    # generator.turn_settle_time and control_rate (_got_settings). Then every run is
    #   _parameters_set  the objective's group (sharp_turn.* or cruise.*) set on swim_pattern_node
    #   _paused          seed := the run's seed, the objective's tank_file and start_poses,
    #                    paused := true on sim_node
    #   _reset_done      the world rebuilt and held at its tick 0, at simulated time t0
    #   _commanding      the objective's pattern, until swim_pattern/active acknowledges it
    #   _went            paused := false
    #   _running         the sharp turn: until swim_pattern/done and the compass sample of
    #                    the turn's last tick; the cruise: until every stream (camera, servo
    #                    currents, battery) has a sample past t0 + the objective's duration,
    #                    then the fish stopped as above
    # so the pattern starts on the first tick after the reset whatever the timing of the
    # messages, and the payoff is read on simulated time from samples stamped after t0
    # (the turn: bend, return stroke and glide; the cruise: its measuring window): a run
    # with a seed measures the same payoff every time. Each step is a handler
    # ``(pair, now) -> payoff or None`` in ``pair.handler``; a step that waits for a
    # service's answer is :meth:`_answer` around what follows the answer.

    def _start(self, pair, run, now):
        pair.run = run
        if pair.fresh:
            self._stop(pair, now, then=self._read_settings)
        else:
            self._set_parameters(pair, now)

    def _wait(self, pair, handler, now):
        pair.handler, pair.step_started = handler, now

    def _call(self, pair, client, request, on_answer, now):
        """Call ``client``; once it answers, ``on_answer(pair, response, now)``. A parameter
        request is sent again while its answer is late, as a lost one is; a Trigger (the
        reset) is sent once (:mod:`aifi_msgs_py.ros.calls`)."""
        resend_after = None if isinstance(request, Trigger.Request) else RESEND_AFTER_S
        pair.client, pair.call = client, ResentCall(client, request, resend_after)
        self._wait(pair, functools.partial(self._answer, on_answer=on_answer), now)

    def _sim_set(self, pair, now, on_answer, **values):
        parameters = [parameter_msg(k, v) for k, v in values.items()]
        self._call(pair, pair.sim_params, SetParametersAtomically.Request(parameters=parameters),
                   on_answer, now)

    def _answer(self, pair, now, on_answer):
        """The step of a service call: faults while it is pending, then ``on_answer``."""
        call, client = pair.call, pair.client
        who = pair.node_of(client)
        if not call.poll():
            if not client.service_is_ready():
                raise _Fault(f'{who} under {pair.namespace} is gone ({client.srv_name} '
                             'no longer offered)')
            if now - pair.step_started > self.timeout:
                raise _Fault(f'{who} under {pair.namespace} stopped answering '
                             f'({client.srv_name}: no answer within {self.timeout:g} s)')
            return None
        response = call.future.result()
        if response is None:
            raise _Fault(f'{who} under {pair.namespace}: the call failed')
        return on_answer(pair, response, now)

    @staticmethod
    def _accepted(pair, response, what):
        """A parameter set refused is bad input, not a fault: :class:`TrialError`."""
        if not response.result.successful:
            raise TrialError(f'{pair.client.srv_name} refused {what}: {response.result.reason}')

    def _watch(self, pair, now, missing, timed=True):
        """The checks of a step that waits on the pair's topics: its swim_pattern_node is
        there and (``timed``) the step has not taken longer than the timeout."""
        if pair.command.get_subscription_count() == 0:
            raise _Fault(f'swim_pattern_node under {pair.namespace} is gone')
        if timed and now - pair.step_started > self.timeout:
            raise _Fault(f'{missing} from {pair.namespace} within {self.timeout:g} s '
                         '(swim_pattern_node or sim_node stopped answering)')

    # stopping the fish

    def _stop(self, pair, now, then=None):
        """Stop the fish, then go on to the step ``then`` (None: the run is done, its payoff
        ``pair.value``): hold the world, command 'level' and 'stop' (acknowledged), release
        it, and wait STOP_SETTLE_S of simulated time after swim_pattern/active says 'stop'.
        Commands go in while the world is held: one that reaches swim_pattern_node while
        the world runs in lockstep leaves a tick unanswered and the world stuck for
        sim_node's lockstep_timeout (2 s)."""
        pair.after_stop, pair.stopped_at = then, None
        self._sim_set(pair, now, self._held, paused=True)

    def _held(self, pair, response, now):
        self._accepted(pair, response, 'paused := true')
        pair.active.clear()
        self._wait(pair, self._halting, now)
        # 'level' (the vertical channel's neutral) and 'stop' are acknowledged on
        # swim_pattern/active at once, naming what runs (a sharp turn left running by
        # a tuner killed mid-trial runs to its end, once released; then 'stop' follows).
        pair.command.publish(String(data='level'))
        pair.command.publish(String(data='stop'))

    def _halting(self, pair, now):
        self._watch(pair, now, 'no acknowledgement of stop on swim_pattern/active')
        if pair.active:
            self._sim_set(pair, now, self._released, paused=False)

    def _released(self, pair, response, now):
        self._accepted(pair, response, 'paused := false')
        self._wait(pair, self._stopping, now)

    def _stopping(self, pair, now):
        self._watch(pair, now, 'the fish did not stop')
        if pair.stopped_at is None:
            if 'stop' in pair.active and pair.samples:
                pair.stopped_at = pair.samples[-1][0]
        elif pair.samples[-1][0] >= pair.stopped_at + STOP_SETTLE_S:
            if pair.after_stop is None:
                return pair.value
            pair.after_stop(pair, now)
        return None

    def _read_settings(self, pair, now):
        self._call(pair, pair.swim_get, GetParameters.Request(
            names=['generator.turn_settle_time', 'control_rate']), self._got_settings, now)

    def _got_settings(self, pair, response, now):
        settle, rate = (v.double_value for v in response.values)
        if not (settle >= 0.0 and rate > 0.0):
            raise TrialError(f'{pair.client.srv_name}: no usable generator.turn_settle_time '
                             f'({settle}) and control_rate ({rate})')
        pair.settle_time, pair.dt = settle, 1.0 / rate
        pair.fresh = False
        self._set_parameters(pair, now)

    # one run

    def _set_parameters(self, pair, now):
        self._call(pair, pair.swim_params, SetParametersAtomically.Request(parameters=[
            parameter_msg(name, float(value))
            for name, value in zip(self.objective.parameter_names, pair.run.theta)]),
            self._parameters_set, now)

    def _parameters_set(self, pair, response, now):
        objective, run = self.objective, pair.run
        self._accepted(pair, response, f'the {objective.group} parameters {run.theta}')
        self._sim_set(pair, now, self._paused, seed=run.seed % 2**31,
                      tank_file=objective.tank_path(), start_poses=list(objective.start),
                      paused=True)

    def _paused(self, pair, response, now):
        self._accepted(pair, response, f'seed {pair.run.seed}, the {self.objective.name} '
                                       'set-up and paused := true')
        self._call(pair, pair.reset, Trigger.Request(), self._reset_done, now)

    def _reset_done(self, pair, response, now):
        objective, run = self.objective, pair.run
        t0 = topics.reset_reply_time(response.message)
        if not response.success or t0 is None:
            raise TrialError(f'sim_node under {pair.namespace} refused to reset: '
                             f'{response.message}')
        pair.t0 = t0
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
        self._wait(pair, self._commanding, now)
        pair.command.publish(String(data=objective.pattern))

    def _commanding(self, pair, now):
        pattern = self.objective.pattern
        self._watch(pair, now, f'no acknowledgement of {pattern} on swim_pattern/active')
        if pattern in pair.active:
            self._sim_set(pair, now, self._went, paused=False)

    def _went(self, pair, response, now):
        self._accepted(pair, response, 'paused := false')
        self._wait(pair, self._running, now)

    def _running(self, pair, now):
        """The run itself: its payoff once measured (a cruise stops its fish first)."""
        objective = self.objective
        turn = objective.measure == 'turn'
        # A turn must be done within the timeout; a cruise run must keep moving (below).
        self._watch(pair, now, 'no swim_pattern/done', timed=turn)
        if pair.measured():
            lost = pair.lost_samples()
            if lost is not None:
                raise _Fault(f'{pair.namespace}: {lost}', down=False)
            value = objective.payoff(pair.run_samples())
            if turn:
                return value
            pair.value = value
            self._stop(pair, now)
        elif now - max(pair.last_sample_at, pair.step_started) > min(STALL_S, self.timeout):
            # A lockstep tick nobody answered: sim_node would go on after its
            # lockstep_timeout without the answer, and the run would not be exact.
            raise _Fault(f'the world under {pair.namespace} stopped moving (no compass '
                         f'sample for {min(STALL_S, self.timeout):g} s)', down=False)
        elif pair.samples and pair.samples[-1][0] > pair.t_end + 5.0:
            silent = ', '.join(_STREAM_WHAT[t] for t, v in pair.streams.items() if not v)
            what = 'did not report done' if turn else f'sent no {silent} samples'
            raise TrialError(
                f'the pair under {pair.namespace} {what} 5 s of simulated time after the '
                f'run should have ended (t = {pair.t_end:.2f} s)')
        return None
