"""``aifi evaluate``: a deployed planner over a folder of tank files (issue 14 item 4).

For every tank file of the folder (by default the shipped matrix,
``aifi_sim/aifi_sim/tanks/matrix``: none of its tanks was learned or tuned on) and every
start of :func:`starts_for`, one run of :func:`~aifi_learning.experiments.scoring.lap.run_lap`
(the planner deployed, greedy; in-process or through the node graph), long enough for
about two laps of that tank. Each run is scored from the overhead camera: when the
wall was found, the first full lap with the wall on the right, the bumps by what was
struck (walls, obstacles, other fish), the RMS error to the desired path and the
closest approach to a static obstacle. The table and the figures are written to the
output folder (``evaluation.json``, ``evaluation.csv``, ``evaluation.md``,
``evaluation_tracks.png``).

A tank passes when every one of its runs completes a lap without a bump.
"""

import dataclasses
import functools
import json
import math
from pathlib import Path
from typing import Optional

from aifi_msgs_py import files
from aifi_sim.tank import MATRIX_DIR, load_tank

from aifi_learning.experiments.recorded_paths import recorded_path
from aifi_learning.experiments.scoring.bump_context import (context_summary, context_table,
                                                            obstacle_sight, sight_table)
from aifi_learning.experiments.scoring.lap import run_lap
from aifi_learning.markdown import _f, _table, settings_changed

CRUISE_SPEED = 0.25   # m/s, about follow-wall's (docs/results.md), for the run's length


@dataclasses.dataclass
class EvaluationRun:
    tank: str
    start: tuple
    wall_found_s: Optional[float]
    lap_s: Optional[float]
    bumps: int
    bump_kinds: dict
    rms_position: float
    rms_heading: float
    closest_obstacle_m: Optional[float]
    duration: float
    track: list = dataclasses.field(repr=False, default=None)
    seed: Optional[int] = None     # of the simulator
    bump_context: Optional[list] = None   # LapResult.bump_context

    @property
    def passed(self):
        return self.lap_s is not None and self.bumps == 0

    def row(self):
        return {k: v for k, v in dataclasses.asdict(self).items() if k != 'track'} | \
            {'passed': self.passed}


def run_duration(tank, laps=2.0, settle=40.0):
    """Simulated seconds for ``laps`` laps of ``tank``'s border at the cruise speed, plus
    ``settle`` to find the wall."""
    return settle + laps * 2 * (tank.length + tank.width) / CRUISE_SPEED


def starts_for(tank, count=2, clearance=0.35):
    """``count`` starts in open water: the first at the tank's centre heading away from the
    wall the fish will follow (as the chapter's S), the next ones at fixed fractions of the
    tank with other headings; each moved off any obstacle, and off any moving obstacle's
    path (it would strike the fish before it swam off), by ``clearance``."""
    fractions = ((0.5, 0.5, -1.2), (0.3, 0.65, 2.4), (0.7, 0.35, 0.6), (0.35, 0.3, -2.6))
    obstacles = tank.static_obstacles + tank.moving_obstacles
    starts = []
    for fx, fy, yaw in fractions[:count]:
        x, y = fx * tank.length, fy * tank.width
        for _ in range(20):   # step clear
            near = [o for o in obstacles if o.distance(x, y) < clearance]
            if not near:
                break
            x += 0.1
        starts.append((round(x, 3), round(y, 3), yaw, 0.5))
    return starts


def tank_files(folder=None):
    folder = Path(folder) if folder else MATRIX_DIR
    found = sorted(folder.glob('*.yaml'))
    if not found:
        raise FileNotFoundError(f'no tank files (*.yaml) in {folder}')
    return found


def evaluate(folder=None, q_table=None, starts=2, seed=3, graph_lap=None, laps=2.0,
             progress=print, sensors=None, swim_parameters=None, seeds=None, workers=1,
             behaviour=None):
    """Every tank of ``folder`` from ``starts`` starts, once per seed of ``seeds`` (default:
    ``seed`` alone); returns the runs, seed by seed, tank by tank. ``graph_lap`` (None:
    in-process), ``sensors`` (the simulator's sensor settings for every run, ``{name:
    value}``), ``swim_parameters`` (swim_pattern_node's, e.g. a learned sharp turn) and
    ``behaviour`` (behaviour_node's coordination parameters, ``{'group.name': value}``): as
    :func:`~aifi_learning.experiments.scoring.lap.run_lap` takes them. ``workers``: the
    runs on that many processes, in-process or through the graph (each graph on a ROS
    domain of its own, as every graph runner takes a free one); each run is a seeded
    simulation of its own, and a lockstep graph swims the in-process run, so the runs are
    the same run for run whatever ``workers`` is (tests/test_tank_matrix.py)."""
    jobs = []
    for each in (seed,) if seeds is None else seeds:
        for path in tank_files(folder):
            tank = load_tank(path)       # refused here, naming the file, if bad
            duration = run_duration(tank, laps)
            jobs += [(q_table, str(path), start, duration, each, sensors, swim_parameters,
                      behaviour)
                     for start in starts_for(tank, starts)]
    one = functools.partial(_matrix_run, graph_lap=graph_lap)   # (a graph runner pickles)
    if workers <= 1:
        return [_reported(run, progress) for run in map(one, jobs)]
    from aifi_learning.experiments.worker_pool import WorkerPool
    pool = WorkerPool(workers)
    try:
        return [_reported(run, progress) for run in pool.imap(one, jobs)]
    finally:
        pool.close()


def _matrix_run(job, graph_lap=None):
    """One run of the matrix: ``job`` = (q_table, tank file, start, duration, seed, sensors,
    swim_parameters, behaviour); a worker's function, so module-level."""
    q_table, tank_file, start, duration, seed, sensors, swim_parameters, behaviour = job
    result = run_lap(q_table, tank_file, start, duration, seed, graph_lap=graph_lap,
                     sensors=sensors, swim_parameters=swim_parameters, behaviour=behaviour)
    return EvaluationRun(
        tank=Path(tank_file).stem, start=start, wall_found_s=result.wall_found_s,
        lap_s=result.lap_s, bumps=result.bumps, bump_kinds=result.bump_kinds,
        rms_position=result.rms_position, rms_heading=result.rms_heading,
        closest_obstacle_m=result.closest_obstacle_m, duration=duration,
        track=[(o.x, o.y) for o in result.track], seed=seed,
        bump_context=result.bump_context)


def _reported(run, progress):
    if progress:
        progress(_line(run))
    return run


def _line(run):
    kinds = ', '.join(f'{k} {n}' for k, n in run.bump_kinds.items() if n) or 'none'
    return (f'{run.tank:>18} from ({run.start[0]:.2f}, {run.start[1]:.2f}): wall '
            f'{_f(run.wall_found_s, 1, " s")}, lap {_f(run.lap_s, 1, " s")}, {run.bumps} bumps '
            f'({kinds}), RMS {_f(run.rms_position, 3)} m, closest {_f(run.closest_obstacle_m, 2, " m")}'
            f' {"PASS" if run.passed else "FAIL"}')


def table(summary):
    """The table an evaluation summary is read in: over seeds if it has several, else a row
    a run. The command's evaluation.md and the docs blocks are these tables."""
    return seeds_table(summary) if len(summary.get('seeds') or []) > 1 else runs_table(summary)


def runs_table(summary):
    """Markdown lines: a row a run; under it, how many laps were bump-free and where."""
    rows = []
    for r in summary.get('runs', []):
        k = r.get('bump_kinds') or {}
        start = r.get('start') or [None] * 3
        rows.append((r.get('tank'), f'({_f(start[0], 2)}, {_f(start[1], 2)}, {_f(start[2], 1)})',
                     _f(r.get('wall_found_s'), 1, ' s'), _f(r.get('lap_s'), 1, ' s'),
                     f'{r.get("bumps")} ({k.get("wall", 0)}/{k.get("obstacle", 0)}/'
                     f'{k.get("fish", 0)})', _f(r.get('rms_position'), 3, ' m'),
                     _f(r.get('rms_heading'), 3, ' rad'), _f(r.get('closest_obstacle_m'), 2, ' m'),
                     'yes' if r.get('passed') else '**no**'))
    lines = _table(('tank', 'start (x, y, yaw)', 'wall found', 'first lap',
                    'bumps (wall/obstacle/fish)', 'RMS position', 'RMS heading',
                    'closest obstacle', 'lap, no bump'), rows)
    return _with_context(lines + [
        '', f'{summary.get("passed")} of {summary.get("total")} runs ({summary.get("via")}'
            f'{settings_changed(summary)}) completed a lap without a bump; tanks where '
            'every run did: ' + (', '.join(summary.get('tanks_passed') or []) or 'none')
            + '.'], summary)


def per_tank(runs):
    """``{tank: {'runs', 'failed', 'no_lap', 'bump_kinds'}}`` over every run of each tank
    (several starts, several seeds)."""
    tanks = {}
    for r in runs:
        entry = tanks.setdefault(r.tank, {'runs': 0, 'failed': 0, 'no_lap': 0,
                                          'bump_kinds': {'wall': 0, 'obstacle': 0, 'fish': 0}})
        entry['runs'] += 1
        entry['failed'] += not r.passed
        entry['no_lap'] += r.lap_s is None
        for kind, n in r.bump_kinds.items():
            entry['bump_kinds'][kind] = entry['bump_kinds'].get(kind, 0) + n
    return tanks


def wilson_interval(successes, trials, z=1.96):
    """The Wilson score interval of a binomial rate (95 % for ``z`` = 1.96): (low, high).
    Unlike the normal approximation it stays inside [0, 1] and is not of width 0 at 0 or
    all of ``trials`` (E. B. Wilson, J. Am. Stat. Assoc. 22:209, 1927)."""
    if trials <= 0:
        raise ValueError(f'trials = {trials!r}: a rate needs at least one trial')
    p, n = successes / trials, trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def bump_free_rates(per_tank):
    """``{tank: (rate, low, high)}``: the share of each tank's runs that completed a lap
    without a bump, with its 95 % Wilson interval (:func:`wilson_interval`)."""
    rates = {}
    for tank, t in per_tank.items():
        runs, passed = t['runs'], t['runs'] - t['failed']
        rates[tank] = (passed / runs, *wilson_interval(passed, runs))
    return rates


def seeds_table(summary):
    """Markdown lines over several seeds: a row a tank, the runs that failed (a bump or no
    lap), the bumps by what was struck and the share of bump-free laps with its 95 %
    interval (:func:`bump_free_rates`); under it the total, the sensor settings the runs
    changed, if any, and the chance at those rates that one seed's runs are all bump-free
    laps."""
    per = summary.get('per_tank') or {}
    rates = bump_free_rates(per)
    rows = []
    for tank, t in per.items():
        k = t.get('bump_kinds') or {}
        rate, low, high = rates[tank]
        rows.append((tank, t.get('runs'), t.get('failed'), t.get('no_lap'),
                     f'{sum(k.values())} ({k.get("wall", 0)}/{k.get("obstacle", 0)}/'
                     f'{k.get("fish", 0)})', f'{rate:.0%} ({low:.0%}–{high:.0%})'))
    lines = _table(('tank', 'runs', 'failed', 'no lap', 'bumps (wall/obstacle/fish)',
                    'bump-free laps (95 % interval)'), rows)
    failed = (summary.get('total') or 0) - (summary.get('passed') or 0)
    seeds = summary.get('seeds') or []
    starts = {t['runs'] // max(1, len(seeds)) for t in per.values()}
    draw = ''
    if per and len(starts) == 1:
        # a draw: every start of every tank once, with one seed
        (starts,) = starts
        every = math.prod(rate for rate, _, _ in rates.values()) ** starts
        draw = (f' Taking each run for an independent draw at its tank\'s rate, one seed\'s '
                f'{starts * len(per)} runs ({starts} starts a tank) would all be bump-free laps '
                f'with a chance of {_chance(every)}.')
    return _with_context(lines + [
        '', f'{failed} of {summary.get("total")} runs ({summary.get("via")}, seeds '
            + ', '.join(str(s) for s in seeds)
            + f'{settings_changed(summary)}) failed: a bump, or no lap.' + draw], summary)


def _chance(p):
    """A probability for a reader: ``about 1 in 2,500``, or a percentage from a half up."""
    if p <= 0.0:
        return '0 (a tank none of whose runs passed)'
    if p >= 0.5:
        return f'{p:.0%}'
    odds = 1.0 / p
    if odds < 1e6:
        return f'about 1 in {round(odds):,}'
    exponent = math.floor(math.log10(odds))
    mantissa = round(odds / 10 ** exponent)
    if mantissa == 10:   # 9.6 x 10^5 reads 1 x 10^6
        mantissa, exponent = 1, exponent + 1
    return f'about 1 in {mantissa} × 10^{exponent}'


def _with_context(lines, summary):
    """``lines``, then what the fish was doing at its bumps if the runs recorded it (in
    process, with a bump)."""
    phases = summary.get('bump_context')
    if not phases:
        return lines
    lines = lines + ['', 'What the fish was doing at each bump:', ''] + context_table(phases)
    sight = summary.get('obstacle_sight')
    if not sight:
        return lines
    return lines + ['', 'When the fish first saw the obstacle it bumped:', ''] + \
        sight_table(sight)


def write_evaluation(runs, out, folder=None, via='in-process', command=None, sensors=None,
                     swim_from=None, swim_parameters=None, behaviour=None):
    """evaluation.json / .csv / .md and the tracks figure under ``out``; ``sensors``: the
    sensor settings the runs changed (``{name: value}``), recorded as ``sensors``;
    ``behaviour``: the behaviour_node parameters they changed, recorded as ``behaviour``;
    ``swim_parameters``: the swim_pattern_node parameters they swam, read from the main
    job's summary ``swim_from`` (None: the hand-tuned defaults), recorded as both."""
    from aifi_learning.plots.figures import write_csv
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [r.row() for r in runs]
    summary = {'command': command, 'via': via, 'folder': recorded_path(folder or MATRIX_DIR),
               'sensors': dict(sensors or {}), 'behaviour': dict(behaviour or {}),
               'swim_from': recorded_path(swim_from),
               'swim_parameters': dict(swim_parameters or {}),
               'runs': rows, 'passed': sum(r.passed for r in runs), 'total': len(runs),
               'tanks_passed': sorted({r.tank for r in runs} - {r.tank for r in runs
                                                               if not r.passed}),
               'seeds': sorted({r.seed for r in runs if r.seed is not None}),
               'per_tank': per_tank(runs), 'bump_context': context_summary(rows),
               'obstacle_sight': obstacle_sight(rows)}
    files.atomic_write(out / 'evaluation.json', json.dumps(summary, indent=1) + '\n')
    header = ['tank', 'seed', 'x', 'y', 'yaw', 'wall_found_s', 'lap_s', 'bumps', 'wall_bumps',
              'obstacle_bumps', 'fish_bumps', 'rms_position', 'rms_heading',
              'closest_obstacle_m', 'passed']
    write_csv(out / 'evaluation.csv', header, [
        (r.tank, r.seed, *r.start[:3], r.wall_found_s, r.lap_s, r.bumps,
         r.bump_kinds.get('wall', 0),
         r.bump_kinds.get('obstacle', 0), r.bump_kinds.get('fish', 0), r.rms_position,
         r.rms_heading, r.closest_obstacle_m, r.passed) for r in runs])
    several = len(summary['seeds']) > 1
    files.atomic_write(out / 'evaluation.md', '\n'.join(table(summary)) + '\n')
    # (over several seeds the figure shows the first seed's runs: one panel, one track a start)
    drawn = [r for r in runs if r.seed == summary['seeds'][0]] if several else runs
    png = tracks_figure(drawn, folder, out / 'evaluation_tracks.png')
    return summary, png


def tracks_figure(runs, folder, path_png):
    """One panel per tank: the tank, its obstacles and every run's track."""
    from aifi_learning.plots.figures import _draw_tank, pyplot, save_figure
    plt = pyplot()
    by_tank = {}
    for r in runs:
        by_tank.setdefault(r.tank, []).append(r)
    paths = {p.stem: p for p in tank_files(folder)}
    n = len(by_tank)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), dpi=100, squeeze=False)
    for ax, (name, tank_runs) in zip(axes.flat, by_tank.items()):
        _draw_tank(ax, load_tank(paths[name]))
        for r, colour in zip(tank_runs, ('tab:blue', 'tab:orange', 'tab:green', 'tab:purple')):
            ax.plot([x for x, _ in r.track], [y for _, y in r.track], '-', lw=0.7, color=colour)
            ax.plot(*r.start[:2], 'o', ms=4, color=colour)
        verdict = ', '.join(f'{r.bumps} bumps' + ('' if r.lap_s is not None else ', no lap')
                            for r in tank_runs)
        ax.set_title(f'{name}: {verdict}', fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis('off')
    fig.tight_layout()
    return save_figure(fig, path_png)
