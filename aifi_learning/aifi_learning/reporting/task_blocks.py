"""The generated blocks of the chapter's task under harder conditions (issue 14): the main
job's lap over seeds, the vertical MDP, the tank matrix, several fish in one tank and the
learning criterion over seeds. Each a
function of the committed results -> Markdown lines, as :mod:`aifi_learning.reporting.blocks`.
"""

from aifi_learning.markdown import _f, _table
from aifi_learning.reporting.format import provenance, ran

SOURCES = {
    'lap_seeds.json': ran(
        'aifi lap-seeds --swim-from docs/results/summary.json --seeds 0 20 --out runs/lap_seeds',
        'runs/lap_seeds/lap_seeds.json'),
    'vertical_learning.json': ran(
        'aifi learn-vertical --trips 100 --seed 0 --out runs/vertical',
        'runs/vertical/vertical.json'),
    'vertical_seeds.json': ran(
        'aifi learn-vertical --trips 100 --seeds 0 1 2 3 4 5 6 7 8 9 10 11 --out runs/vertical-seeds',
        'runs/vertical-seeds/vertical_seeds.json'),
    'evaluation.json': ran(
        'aifi evaluate --via-ros --out runs/evaluation',
        'runs/evaluation/evaluation.json'),
    'school.json': ran(
        'aifi evaluate --fish 3 --via-ros --duration 300 --out runs/school',
        'runs/school/school.json'),
    'evaluation_seeds.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --out runs/evaluation-seeds',
        'runs/evaluation-seeds/evaluation.json'),
    'evaluation_wide_ir.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --sensor ir_field_of_view=0.9 --out runs/evaluation-wide-ir',
        'runs/evaluation-wide-ir/evaluation.json'),
    'evaluation_module_ir.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --sensor ir_field_of_view=0.61 --out runs/evaluation-module-ir',
        'runs/evaluation-module-ir/evaluation.json'),
    'evaluation_compass_bias.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --sensor compass_bias=0.3 --out runs/evaluation-compass-bias',
        'runs/evaluation-compass-bias/evaluation.json'),
    'evaluation_compass_bias_taught.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --sensor compass_bias=0.3 --behaviour follow_wall.bearing_window=10 --out runs/evaluation-compass-bias-taught',
        'runs/evaluation-compass-bias-taught/evaluation.json'),
    'evaluation_bearing_taught.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --behaviour follow_wall.bearing_window=10 --out runs/evaluation-bearing-taught',
        'runs/evaluation-bearing-taught/evaluation.json'),
    'evaluation_learned_turn.json': ran(
        'aifi evaluate --seeds 1 2 3 4 5 6 7 8 --starts 4 --swim-from docs/results/summary.json --out runs/evaluation-learned-turn',
        'runs/evaluation-learned-turn/evaluation.json'),
    'school_seeds.json': ran(
        'aifi evaluate --fish 3 --seeds 3 4 5 6 7 8 9 10 --duration 300 --out runs/school-seeds',
        'runs/school-seeds/school.json'),
    'school_wide_ir.json': ran(
        'aifi evaluate --fish 3 --seeds 3 4 5 6 7 8 9 10 --duration 300 --sensor ir_field_of_view=0.9 --out runs/school-wide-ir',
        'runs/school-wide-ir/school.json'),
    'school_levels.json': ran(
        'aifi evaluate --fish 3 --levels --via-ros --duration 300 --out runs/school-levels',
        'runs/school-levels/school.json'),
    'school_levels_seeds.json': ran(
        'aifi evaluate --fish 3 --levels --seeds 3 4 5 6 7 8 9 10 --duration 300 --out runs/school-levels-seeds',
        'runs/school-levels-seeds/school.json'),
    'criterion.json': ran(
        'aifi learning-criterion --seeds 0 1 2 3 4 --trips 300 --out runs/criterion',
        'runs/criterion/criterion.json'),
}


_source_line, _missing = provenance(SOURCES)


def block_lap_seeds(results):
    data = results.get('lap_seeds.json')
    if data is None:
        return [_missing('lap_seeds.json')]
    rows = []
    for r in data.get('runs', []):
        k = r.get('bump_kinds') or {}
        rows.append((r.get('seed'), f'{r.get("bumps")} ({k.get("wall", 0)}/{k.get("obstacle", 0)})',
                     _f(r.get('wall_found_s'), 1, ' s'), _f(r.get('lap_s'), 1, ' s'),
                     _f(r.get('closest_obstacle_m'), 2, ' m')))
    lines = _table(('seed', 'bumps (wall/obstacle)', 'wall found', 'first lap',
                    'closest obstacle'), rows)
    turn = 'the learned sharp turn of ' + f'`{data["swim_from"]}`' if data.get('swim_from') \
        else 'the default sharp turn'
    q_table = str(data.get('q_table', ''))
    table = 'the shipped table' if q_table.endswith('data/border_q_table.json') \
        else f'`{q_table}`'
    lines += ['', f'{data.get("bumped")} of {data.get("total")} laps ({data.get("via")}, '
                  f'{_f(data.get("duration"), 0, " s")} each, {table}, {turn}) '
                  'bump at least once.',
              '', _source_line('lap_seeds.json', results)]
    return lines


def block_vertical_learning(results):
    data = results.get('vertical_learning.json')
    if data is None:
        return [_missing('vertical_learning.json')]
    config = data.get('config') or {}
    rows = []
    for label, key in (('learned table, greedy', 'deployed'),
                       ('control: HOLD always (keep-level alone)', 'hold_control')):
        scores = data.get(key) or {}
        rows.append((label, _f(scores.get('mean_strikes'), 1), _f(scores.get('mean_return'), 1),
                     ' '.join(str(n) for n in scores.get('strikes', []))))
    lines = _table(('planner', 'strikes per trip (mean)', 'return per trip (mean)',
                    'strikes, trip by trip'), rows)
    lines += ['', f'{config.get("trips", "—")} learning trips of {config.get("steps", "—")} '
                  f'decisions, gamma {config.get("gamma", "—")}, epsilon '
                  f'{config.get("epsilon", "—")}; {config.get("eval_trips", "—")} greedy trips '
                  'each, on seeds the learning never saw. The greedy policy, by situation and '
                  'the action before (— : a state the learning never met):', '']
    greedy = data.get('greedy') or {}
    previous = ('RISE', 'HOLD', 'SINK')
    lines += _table(('situation', *(f'after {a}' for a in previous)),
                    [(situation, *((by.get(a) or '—') for a in previous))
                     for situation, by in greedy.items() if isinstance(by, dict)])
    lines += ['', _source_line('vertical_learning.json', results)]
    return lines


def block_vertical_seeds(results):
    from aifi_learning.experiments.training.vertical_learning import vertical_seeds_table
    data = results.get('vertical_seeds.json')
    if data is None:
        return [_missing('vertical_seeds.json')]
    config = data.get('config') or {}
    return [*vertical_seeds_table(data).rstrip('\n').split('\n'),
            '', f'{config.get("trips", "—")} learning trips per seed, '
                f'{config.get("eval_trips", "—")} greedy trips of each table and of the '
                'control, on seeds the learning never saw.',
            '', _source_line('vertical_seeds.json', results)]


def block_tank_matrix(results):
    data = results.get('evaluation.json')
    if data is None:
        return [_missing('evaluation.json')]
    from aifi_learning.experiments.scoring.tank_matrix import runs_table
    return runs_table(data) + ['', _source_line('evaluation.json', results)]


def _matrix_over_seeds(results, name):
    """The matrix over several seeds from the result file ``name``: per tank, the runs that
    failed; the sensor settings the runs changed, if any, named under the table."""
    data = results.get(name)
    if data is None:
        return [_missing(name)]
    from aifi_learning.experiments.scoring.tank_matrix import seeds_table
    return seeds_table(data) + ['', _source_line(name, results)]


def block_tank_matrix_seeds(results):
    """The matrix over several seeds of the simulator: per tank, the runs that failed."""
    return _matrix_over_seeds(results, 'evaluation_seeds.json')


def block_tank_matrix_wide_ir(results):
    """The same, with a wider IR cone than the simulator's own: how much the cone decides."""
    return _matrix_over_seeds(results, 'evaluation_wide_ir.json')


def block_tank_matrix_module_ir(results):
    """The same, with the 35 deg beam of a plain reflective IR module (an LED beside a
    photodiode): the one other beam a source gives for an IR of Aifi's time."""
    return _matrix_over_seeds(results, 'evaluation_module_ir.json')


def block_tank_matrix_compass_bias(results):
    """The same, every fish's compass 0.3 rad off, which follow_wall.wall_bearing (0) does not
    know: what the bias costs with the bearing taken as exact (the default)."""
    return _matrix_over_seeds(results, 'evaluation_compass_bias.json')


def block_tank_matrix_compass_bias_taught(results):
    """The same bias, the bearing taught by the walls (follow_wall.bearing_window 10,
    TankBearing): what it leaves of the bias."""
    return _matrix_over_seeds(results, 'evaluation_compass_bias_taught.json')


def block_tank_matrix_bearing_taught(results):
    """A true compass, the bearing taught by the walls all the same: what teaching costs
    where there is nothing to learn (a current's crab still moves the bearing)."""
    return _matrix_over_seeds(results, 'evaluation_bearing_taught.json')


def block_tank_matrix_learned_turn(results):
    """The same, every fish swimming the main job's learned sharp turn instead of the
    hand-tuned one (the reflex must work "whatever angle the learned turn reaches")."""
    return _matrix_over_seeds(results, 'evaluation_learned_turn.json')


def _school_over_seeds(results, name):
    """Several fish over several seeds from the result file ``name``: per tank, the runs
    with a fish-to-fish bump; the sensor settings the runs changed, if any, named under it."""
    data = results.get(name)
    if data is None:
        return [_missing(name)]
    from aifi_learning.experiments.scoring.school_tables import seeds_table
    return seeds_table(data) + ['', _source_line(name, results)]


def block_school_seeds(results):
    """Several fish over several seeds: per tank, the runs with a fish-to-fish bump."""
    return _school_over_seeds(results, 'school_seeds.json')


def block_school_wide_ir(results):
    """The same with a wider IR cone than the simulator's own."""
    return _school_over_seeds(results, 'school_wide_ir.json')


def block_school_levels_seeds(results):
    """The same with each fish on a depth level of its own."""
    return _school_over_seeds(results, 'school_levels_seeds.json')


def block_school(results):
    """Several fish in each tank, one run each (the graph's draw)."""
    return _school_runs(results, 'school.json')


def block_school_levels(results):
    """The same with each fish on a depth level of its own."""
    return _school_runs(results, 'school_levels.json')


def _school_runs(results, name):
    """Several fish, one run in each tank, from the result file ``name``."""
    data = results.get(name)
    if data is None:
        return [_missing(name)]
    from aifi_learning.experiments.scoring.school_tables import runs_table
    return runs_table(data) + ['', _source_line(name, results)]


_CRITERION_PARTS = (
    ('zero_ratio', 'last 50 trips / the zero table\'s last 50 (never learns)'),
    ('random_ratio', 'last 50 trips / the uniformly random planner\'s last 50'),
    ('first_ratio', 'last 50 trips / its own first 10'),
    ('block_spread', '(max - min) / mean of the four 25-trip blocks of the last 100'),
)


def block_criterion(results):
    data = results.get('criterion.json')
    if data is None:
        return [_missing('criterion.json')]
    crit = data.get('criterion') or {}
    rows = []
    for name, meaning in _CRITERION_PARTS:
        part = crit.get(name) or {}
        rows.append((meaning, f'{_f(part.get("mean"), 3)} ± {_f(part.get("sd"), 3)}',
                     f'≤ {part.get("bound", "—")}',
                     ('yes' if part.get('met') else '**no**')
                     + ('' if part.get('met_every_seed') else ' (not on every seed)')))
    lines = _table(('part of the criterion', f'mean ± sd over {len(data.get("seeds", []))} seeds',
                    'bound', 'met'), rows)
    rms = {k: crit.get(k) or {} for k in ('last50', 'zero_last50', 'random_last50', 'first10')}
    lines += ['', 'RMS error (m + rad), mean ± sd over seeds: learned, last 50 trips '
                  f'{_f(rms["last50"].get("mean"), 3)} ± {_f(rms["last50"].get("sd"), 3)}; '
                  f'first 10 {_f(rms["first10"].get("mean"), 3)} ± '
                  f'{_f(rms["first10"].get("sd"), 3)}; zero table, last 50 '
                  f'{_f(rms["zero_last50"].get("mean"), 3)} ± {_f(rms["zero_last50"].get("sd"), 3)}; '
                  f'random planner, last 50 {_f(rms["random_last50"].get("mean"), 3)} ± '
                  f'{_f(rms["random_last50"].get("sd"), 3)}. Seeds '
                  + ', '.join(str(s) for s in data.get('seeds', [])) + '.', '']
    per_seed = data.get('per_seed') or {}
    lines += _table(('seed', 'median trip, last 100', 'worst trip, last 100',
                     'final greedy policy (states 0-3)', 'unchanged from trip'),
                    [(seed, _f(m.get('median_last100'), 2), _f(m.get('worst_last100'), 2),
                      m.get('final_policy', '—'), m.get('policy_settled_at', '—'))
                     for seed, m in per_seed.items()])
    lines += ['', _source_line('criterion.json', results)]
    return lines


BLOCKS = {'lap-seeds': block_lap_seeds, 'vertical-learning': block_vertical_learning,
          'vertical-seeds': block_vertical_seeds, 'tank-matrix': block_tank_matrix,
          'school': block_school, 'criterion': block_criterion,
          'tank-matrix-seeds': block_tank_matrix_seeds, 'school-seeds': block_school_seeds,
          'tank-matrix-wide-ir': block_tank_matrix_wide_ir, 'school-wide-ir': block_school_wide_ir,
          'tank-matrix-module-ir': block_tank_matrix_module_ir,
          'tank-matrix-compass-bias': block_tank_matrix_compass_bias,
          'tank-matrix-compass-bias-taught': block_tank_matrix_compass_bias_taught,
          'tank-matrix-bearing-taught': block_tank_matrix_bearing_taught,
          'tank-matrix-learned-turn': block_tank_matrix_learned_turn,
          'school-levels': block_school_levels, 'school-levels-seeds': block_school_levels_seeds}
