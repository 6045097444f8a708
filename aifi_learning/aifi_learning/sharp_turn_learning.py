"""The chapter's experiment 6.5.1: policy-gradient learning of the sharp turn, in-process.

Theta is the eight ``sharp_turn.*`` parameters, Theta_0 the hand-tuned
values (``config/swim_patterns.yaml``), the bounds their declared ranges
(prior knowledge). The payoff of one run is the chapter's: the final
turning angle of a left sharp turn from rest, from the head compass
(:func:`aifi_learning.trials.run_pattern_trial`). Every run gets its own
seed, so the compass noise differs from run to run as on the real fish.
Runs are spread over a process pool (every core).
"""

import json
import multiprocessing
import os
import time
from pathlib import Path

from aifi_msgs_py.files import atomic_write

from aifi_msgs_py.settings import ranged_fields
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.params import SharpTurnParams
from aifi_learning.policy_gradient import PolicyGradientLearner

NAMES = [name for name, *_ in ranged_fields(SharpTurnParams)]
BOUNDS = [bounds for _, _, bounds, _ in ranged_fields(SharpTurnParams)]


def theta_of(params):
    return [getattr(params, name) for name in NAMES]


def params_of(theta):
    return SharpTurnParams(**dict(zip(NAMES, (float(v) for v in theta))))


def turn_payoff(job):
    """One run: (theta, seed) -> final turning angle (deg). Top level, so pools can pickle it."""
    from aifi_learning.trials import run_pattern_trial
    theta, seed = job
    params = dict(default_params(), sharp_turn=params_of(theta))
    return run_pattern_trial('sharp_turn_left', params, seed=seed).turn_deg


class PooledTurns:
    """Evaluate batches of thetas on ``workers`` processes, a fresh seed per run."""

    def __init__(self, workers=None, seed=0):
        self.workers = workers or os.cpu_count() or 1
        self.next_seed = seed * 1_000_003
        self.episode = 0
        # spawn, not fork: forking a process that runs rclpy (DDS threads, locks)
        # can leave a child deadlocked on a lock another thread held.
        self.pool = multiprocessing.get_context('spawn').Pool(self.workers) \
            if self.workers > 1 else None

    def __call__(self, thetas):
        jobs = [(list(t), self.next_seed + i) for i, t in enumerate(thetas)]
        self.next_seed += len(jobs)
        if self.pool is None:
            return [turn_payoff(j) for j in jobs]
        return self.pool.map(turn_payoff, jobs, chunksize=max(1, len(jobs) // (4 * self.workers)))

    def close(self):
        if self.pool is not None:
            self.pool.close()
            self.pool.join()


def load_checkpoint(path):
    """The checkpoint at ``path``; ``CheckpointError`` naming the file if it is unusable."""
    try:
        with open(path) as handle:
            state = json.load(handle)
        if state.get('format') != CHECKPOINT_FORMAT:
            raise ValueError(f'not a {CHECKPOINT_FORMAT} file')
        return state
    except (OSError, ValueError) as exc:
        raise CheckpointError(f'checkpoint {path}: {exc}') from None


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed; the message names the file."""


CHECKPOINT_FORMAT = 'aifi-sharp-turn-checkpoint'


def write_checkpoint(path, learner, next_seed):
    """Write ``learner``'s state and the next run's seed to ``path``, atomically."""
    atomic_write(path, json.dumps({'format': CHECKPOINT_FORMAT, 'next_seed': next_seed,
                                   'learner': learner.state_dict()}) + '\n')


def resume_checkpoint(path, learner):
    """Load the checkpoint at ``path`` into ``learner``; return its next seed.

    ``CheckpointError`` naming the file if it is unusable or from other settings.
    """
    state = load_checkpoint(path)
    try:
        learner.load_state_dict(state['learner'])
        return int(state['next_seed'])
    except (KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f'checkpoint {path}: {exc} (resume with the same '
                              'settings, or move the checkpoint away)') from None


def learn_sharp_turn(episodes=50, trials=30, repeats=3, seed=0, workers=None, log=print,
                     checkpoint=None, on_episode=None, evaluator=None, **hyper):
    """Algorithm 6.1 on the sharp turn. With ``checkpoint`` (a path), the state is written
    atomically after every episode and an existing checkpoint is resumed: a run stopped at
    any point and started again ends with the same result as one never stopped.

    ``evaluator`` runs the batches instead of a :class:`PooledTurns` of ``workers``
    processes (the ROS client :class:`~aifi_learning.policy_gradient_tuner.TurnTrialClient`
    is one): a callable on a list of thetas with a ``next_seed`` attribute (the seed of the
    next run, checkpointed so that a resumed run sees the same seeds), an ``episode``
    attribute it may use in messages, and ``close()``. Its ``next_seed`` must start at
    ``seed * 1_000_003`` as :class:`PooledTurns`' does, so both paths give run j the same seed.
    """
    evaluate = evaluator if evaluator is not None else PooledTurns(workers, seed)
    theta0 = theta_of(default_params()['sharp_turn'])
    learner = PolicyGradientLearner(
        lambda t: evaluate([t])[0], theta0, [lo for lo, _ in BOUNDS], [hi for _, hi in BOUNDS],
        trials=trials, repeats=repeats, max_episodes=episodes, seed=seed, evaluate=evaluate,
        **hyper)
    if checkpoint is not None and Path(checkpoint).exists():
        evaluate.next_seed = resume_checkpoint(checkpoint, learner)
        log(f'resumed from {checkpoint} after episode {len(learner.history.payoffs)}')
    started = time.perf_counter()
    done_before = len(learner.history.payoffs)
    evaluate.episode = done_before

    def progress(lrn, payoff):
        t = len(lrn.history.payoffs)
        evaluate.episode = t
        if checkpoint is not None:
            write_checkpoint(checkpoint, lrn, evaluate.next_seed)
        elapsed = time.perf_counter() - started
        log(f'episode {t}/{episodes}: turning angle {payoff:.1f} deg, alpha {lrn.alpha:.4f}, '
            f'ETA {elapsed / max(1, t - done_before) * (episodes - t):.0f} s')
        if on_episode is not None:
            on_episode(lrn, payoff)
    try:
        history = learner.run(on_episode=progress)
    finally:
        evaluate.close()
    return learner, history, time.perf_counter() - started
