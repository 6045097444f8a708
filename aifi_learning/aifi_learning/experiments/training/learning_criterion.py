"""``aifi learning-criterion``: the border task's learning criterion over several seeds.

The chapter's claim (section 6.5.2, Figure 6.6) is that "the RMS error decreases and
converges to a low value as the number of learning trips increases". Measured against
controls the learner cannot influence, with every run the same configuration
(:class:`~aifi_learning.experiments.training.border_learning.BorderLearningConfig`: trips, steps,
starts, tank) and seed, for each seed of ``seeds``:

* **learned**: ``aifi learn-border`` (Algorithm 6.2 learning);
* **zero table**: a planner that never learns, the zero table deployed greedily
  (:func:`~aifi_learning.experiments.training.border_learning.never_learning_control`: it
  wanders);
* **random**: a uniformly random planner (every decision an action drawn uniformly,
  epsilon-greedy with epsilon = 1, whatever its table holds).

The criterion has four parts, each checked on the mean over seeds and reported with
its standard deviation over seeds:

1. the learned planner's last 50 of 300 trips at most half the zero table's RMS error
   over the same trips (``ZERO_RATIO``);
2. at most 0.7 of the random planner's (``RANDOM_RATIO``);
3. at most half of its own first 10 trips' (``FIRST_RATIO``);
4. converged: the four 25-trip blocks of its last 100 trips within 15 % of each other
   (``(max - min) / mean``, ``BLOCK_SPREAD``).

This replaces the first-50/last-50 ratio, which rewards slow learning. Each run
checkpoints into its own folder under ``out`` (``seed<N>/learned``, ``/zero``,
``/random``), so an interrupted measurement resumes; runs go to a pool of worker
processes, one per core.
"""

import dataclasses
import json
import statistics
from pathlib import Path

from aifi_msgs_py.enums import LevelAction
from aifi_msgs_py.files import atomic_write
from aifi_cognitive.planner import LevelPlanner
from aifi_learning.experiments.training.border_learning import BorderLearningConfig, BorderTrainer
from aifi_learning.experiments.worker_pool import WorkerPool

PLANNERS = ('learned', 'zero', 'random')
ZERO_RATIO = 0.5
RANDOM_RATIO = 0.7
FIRST_RATIO = 0.5
BLOCK_SPREAD = 0.15
LAST, FIRST, BLOCK = 50, 10, 25


def planner_trainer(kind, config, out):
    """The trainer of one run: ``kind`` one of :data:`PLANNERS`."""
    if kind == 'learned':
        return BorderTrainer(config, out, log=lambda *_: None)
    if kind == 'zero':
        trainer = BorderTrainer(dataclasses.replace(config, initial_q=0.0), out,
                                log=lambda *_: None)
        trainer.planner = LevelPlanner(trainer.learner, learn=False)
        return trainer
    if kind == 'random':
        return BorderTrainer(dataclasses.replace(config, epsilon=1.0), out, log=lambda *_: None)
    raise ValueError(f'planner {kind!r} is not one of {", ".join(PLANNERS)}')


def _run(job):
    kind, config, out = job
    trainer = planner_trainer(kind, config, out)
    trainer.run()
    return {'rms': [r.rms for r in trainer.records],
            'policy': ['/'.join(LevelAction(a).name for a in r.policy) for r in trainer.records]}


def policy_settling(policies):
    """The final greedy policy and the first trip (1-based) from which it never changed."""
    final = policies[-1]
    settled = len(policies)
    while settled > 1 and policies[settled - 2] == final:
        settled -= 1
    return final, settled


def trip_metrics(learned, zero, random):
    """The four parts of the criterion for one seed's three RMS-per-trip series."""
    mean = statistics.fmean
    last = mean(learned[-LAST:])
    blocks = [mean(learned[-100 + i * BLOCK: -100 + (i + 1) * BLOCK or None]) for i in range(4)]
    return {
        'last50': last, 'zero_last50': mean(zero[-LAST:]), 'random_last50': mean(random[-LAST:]),
        'first10': mean(learned[:FIRST]),
        'zero_ratio': last / mean(zero[-LAST:]), 'random_ratio': last / mean(random[-LAST:]),
        'first_ratio': last / mean(learned[:FIRST]),
        'blocks': blocks, 'block_spread': (max(blocks) - min(blocks)) / mean(blocks),
    }


def _mean_sd(values):
    return {'mean': statistics.fmean(values),
            'sd': statistics.stdev(values) if len(values) > 1 else 0.0}


def verdict(per_seed):
    """Mean ± sd over seeds of each part, and whether the mean meets it."""
    parts = {'zero_ratio': ZERO_RATIO, 'random_ratio': RANDOM_RATIO,
             'first_ratio': FIRST_RATIO, 'block_spread': BLOCK_SPREAD}
    out = {}
    for name, bound in parts.items():
        values = [m[name] for m in per_seed.values()]
        out[name] = {**_mean_sd(values), 'bound': bound, 'met': statistics.fmean(values) <= bound,
                     'met_every_seed': all(v <= bound for v in values)}
    for name in ('last50', 'zero_last50', 'random_last50', 'first10'):
        out[name] = _mean_sd([m[name] for m in per_seed.values()])
    return out


def measure(seeds, out, trips=300, workers=None, config=None):
    """Every planner on every seed (resuming what is done); writes ``criterion.json``."""
    if trips < 100:
        raise ValueError(f'trips = {trips}: the criterion needs at least 100 trips')
    out = Path(out)
    base = config or BorderLearningConfig(trips=trips)
    base = dataclasses.replace(base, trips=trips)
    jobs = [(kind, dataclasses.replace(base, seed=seed), out / f'seed{seed}' / kind)
            for seed in seeds for kind in PLANNERS]
    pool = WorkerPool(workers)
    try:
        series = pool.map(_run, jobs)
    finally:
        pool.close()
    by_seed, policies = {}, {}
    for (kind, config, _), run in zip(jobs, series):
        by_seed.setdefault(config.seed, {})[kind] = run['rms']
        if kind == 'learned':
            policies[config.seed] = run['policy']
    per_seed = {}
    for seed, s in by_seed.items():
        last100 = sorted(s['learned'][-100:])
        final, settled = policy_settling(policies[seed])
        per_seed[seed] = {**trip_metrics(s['learned'], s['zero'], s['random']),
                          'median_last100': statistics.median(last100),
                          'worst_last100': last100[-1],
                          'final_policy': final, 'policy_settled_at': settled}
    summary = {'command': f'aifi learning-criterion --seeds {" ".join(map(str, seeds))} '
                          f'--trips {trips}',
               'config': dataclasses.asdict(base), 'seeds': list(seeds),
               'per_seed': {str(k): v for k, v in per_seed.items()},
               'criterion': verdict(per_seed),
               'rms': {str(k): v for k, v in by_seed.items()}}
    summary['met'] = all(part['met'] for name, part in summary['criterion'].items()
                         if 'bound' in part)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / 'criterion.json', json.dumps(summary, indent=1) + '\n')
    return summary


def criterion_figure(summary, path_png, window=10):
    """Mean RMS error per ``window``-trip block over seeds (± sd), per planner."""
    from aifi_learning.plots.figures import pyplot, save_figure
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for kind, colour in zip(PLANNERS, ('tab:blue', 'tab:grey', 'tab:orange')):
        runs = [summary['rms'][str(seed)][kind] for seed in summary['seeds']]
        n = min(len(r) for r in runs) // window
        blocks = [[statistics.fmean(r[i * window:(i + 1) * window]) for r in runs]
                  for i in range(n)]
        mid = [statistics.fmean(b) for b in blocks]
        sd = [statistics.stdev(b) if len(b) > 1 else 0.0 for b in blocks]
        x = [(i + 0.5) * window for i in range(n)]
        label = {'learned': 'Q-learning (Algorithm 6.2)', 'zero': 'zero table, never learns',
                 'random': 'uniformly random planner'}[kind]
        ax.plot(x, mid, '-', color=colour, label=label)
        ax.fill_between(x, [m - s for m, s in zip(mid, sd)], [m + s for m, s in zip(mid, sd)],
                        color=colour, alpha=0.2)
    ax.set_xlabel('trip')
    ax.set_ylabel(f'RMS error, mean of {window} trips (m + rad)')
    ax.set_title(f'Border task over {len(summary["seeds"])} seeds (mean ± sd)', fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path_png)
