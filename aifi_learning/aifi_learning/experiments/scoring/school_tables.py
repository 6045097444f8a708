"""The school's result file and its tables (``aifi evaluate --fish N``).

:func:`write_school` writes ``school.json`` (the summary of
:class:`~aifi_learning.experiments.scoring.school.SchoolRun` s) and ``school.md``. The
tables are drawn from the summary alone, by :func:`runs_table` (one row a run) and
:func:`seeds_table` (one row a tank, over seeds), so the command's ``school.md`` and the
generated blocks of docs/results.md (:mod:`aifi_learning.reporting.task_blocks`) are the
same tables. A summary written before a column was scored shows a dash there.
"""

import json
from pathlib import Path

from aifi_msgs_py import files
from aifi_learning.experiments.recorded_paths import recorded_path
from aifi_learning.experiments.scoring.school import (CONTACT_KINDS, FIRST_BUMP_SPREAD,
                                                      MEETINGS, SIGHT_KINDS, SIGHT_WARNING,
                                                      first_bump_spread, school_per_tank)
from aifi_learning.experiments.scoring.tank_matrix import wilson_interval
from aifi_learning.markdown import _f, _table, settings_changed


def write_school(runs, out, via='in-process', sensors=None, swim_from=None,
                 swim_parameters=None, behaviour=None):
    """school.json and school.md in ``out``; ``via``: 'ros' or 'in-process'; ``sensors``:
    the sensor settings the runs changed, recorded as ``sensors``; ``behaviour``: the
    behaviour_node parameters they changed, recorded as ``behaviour``; ``swim_parameters``:
    the swim_pattern_node parameters every fish swam, from the main job's summary
    ``swim_from`` (None: the hand-tuned defaults), recorded as both. Returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {'runs': [{'tank': recorded_path(r.tank), 'seed': r.seed, 'duration': r.duration,
                         'fish_bumps': r.fish_bumps,
                         'first_fish_bump_s': r.first_fish_bump(),
                         'contact_kinds': r.contact_kinds(),
                         'contact_sight': r.contact_sight(),
                         'closest_heads_m': r.closest_heads(), 'wall_s': r.wall_s,
                         'levels': r.levels, 'contact_phases': r.contact_phases(),
                         **dict(zip(('meetings', 'closest_in_depth_m'), r.meetings())),
                         'fish': [{'name': f.name, 'start': f.start, 'bump_kinds': f.bump_kinds,
                                   'lap_s': f.lap_s} for f in r.fish]} for r in runs],
               'fish_bumps': sum(r.fish_bumps for r in runs), 'via': via,
               'sensors': dict(sensors or {}), 'behaviour': dict(behaviour or {}),
               'sight_warning_s': SIGHT_WARNING,
               'swim_from': recorded_path(swim_from),
               'swim_parameters': dict(swim_parameters or {}),
               'seeds': sorted({r.seed for r in runs if r.seed is not None}),
               # each different set of levels once (one per tank depth); [] without --levels
               'levels': [list(lv) for lv in sorted({tuple(r.levels) for r in runs if r.levels})],
               'per_tank': school_per_tank(runs)}
    summary['contact_phases'] = contact_phases(summary['runs'])
    files.atomic_write(out / 'school.json', json.dumps(summary, indent=1) + '\n')
    files.atomic_write(out / 'school.md', '\n'.join(table(summary)) + '\n')
    return summary


def table(summary):
    """The table a summary is read in: over seeds if it has several, else a row a run."""
    return seeds_table(summary) if len(summary.get('seeds') or []) > 1 else runs_table(summary)


def contact_phases(rows):
    """``{phase: {'fish', 'tanks': {tank: fish}}}`` over the runs' fish-to-fish bumps (the
    summary's run rows, each with its :meth:`SchoolRun.contact_phases`): how many times a
    fish was doing that at one, in the phases' order; None if a run has none (through the
    graph)."""
    from aifi_learning.experiments.scoring.bump_context import in_phase_order
    phases = {}
    for r in rows:
        if r.get('contact_phases') is None:
            return None
        tank = Path(r['tank']).stem
        for phase, n in r['contact_phases'].items():
            entry = phases.setdefault(phase, {'fish': 0, 'tanks': {}})
            entry['fish'] += n
            entry['tanks'][tank] = entry['tanks'].get(tank, 0) + n
    return in_phase_order(phases)


def phases_table(summary):
    """Markdown lines: what the fish were doing at their fish-to-fish bumps, a row a phase
    (each bump counted once for each of its two fish); nothing without bumps, or through
    the graph."""
    phases = summary.get('contact_phases')
    if not phases:
        return []
    rows = [(phase, p['fish'], ', '.join(f'{tank} {n}' for tank, n in sorted(
                p['tanks'].items(), key=lambda kv: (-kv[1], kv[0]))))
            for phase, p in phases.items()]
    return (['', 'What each fish was doing at its fish-to-fish bumps (each bump counted once '
                 'for each of its two fish):', '']
            + _table(('what had the tail', 'fish at a bump', 'tanks'), rows))


def runs_table(summary):
    """Markdown lines: a row a run, the fish-to-fish bumps and each fish's other bumps and
    first lap; under it, the settings the runs changed and the fish's depth levels, if
    any."""
    rows = []
    for r in summary.get('runs', []):
        fish = r.get('fish') or []
        kinds = r.get('contact_kinds')
        rows.append((Path(r.get('tank', '')).stem, len(fish), _f(r.get('duration'), 0, ' s'),
                     r.get('fish_bumps'),
                     # a result written before the first bump was scored has no such key
                     first_bump_text(r['first_fish_bump_s']) if 'first_fish_bump_s' in r else '—',
                     '—' if kinds is None else ' / '.join(str(kinds.get(k, 0))
                                                         for k in CONTACT_KINDS),
                     _sight(r.get('contact_sight')),
                     _f(r.get('closest_heads_m'), 2, ' m'), _meetings(r),
                     ' / '.join(str(f['bump_kinds']['wall']) for f in fish),
                     ' / '.join(str(f['bump_kinds']['obstacle']) for f in fish),
                     ' / '.join(_f(f.get('lap_s'), 0, ' s') for f in fish)))
    lines = _table(('tank', 'fish', 'simulated', 'fish-to-fish bumps', 'first fish-to-fish bump',
                    ' / '.join(CONTACT_KINDS), 'seen before by ' + ' / '.join(SIGHT_KINDS),
                    'closest heads', MEETINGS, 'wall bumps, per fish',
                    'obstacle bumps, per fish', 'first lap, per fish'), rows)
    levels = levels_text([r.get('levels') for r in summary.get('runs', [])]).strip()
    changed = settings_changed(summary)
    return lines + (['', f'The fish swam{changed}.'] if changed else []) \
        + (['', levels] if levels else []) + phases_table(summary)


def seeds_table(summary):
    """Markdown lines: a row a tank over several seeds, the runs with a fish-to-fish bump (and
    the share without one, with its 95 % interval) and the bumps by how the fish met; under it the total, the sensor settings the runs changed,
    who had seen the bumps coming and the fish's depth levels."""
    rows = [(tank, t.get('runs'), t.get('with_bumps'), _rate_without(t),
             '—' if t.get('first_bumps_s') is None
             else ' / '.join(map(first_bump_text, first_bump_spread(t['first_bumps_s']))),
             t.get('fish_bumps'),
             ' / '.join(str((t.get('contact_kinds') or {}).get(k, 0)) for k in CONTACT_KINDS),
             _sight(t.get('contact_sight')), _meetings(t))
            for tank, t in (summary.get('per_tank') or {}).items()]
    lines = _table(('tank', 'runs', 'runs with a fish-to-fish bump',
                    'runs without one (95 % interval)', FIRST_BUMP_SPREAD,
                    'fish-to-fish bumps', ' / '.join(CONTACT_KINDS),
                    'seen before by ' + ' / '.join(SIGHT_KINDS), MEETINGS), rows)
    return lines + ['', f'{summary.get("fish_bumps")} fish-to-fish bumps ({summary.get("via")}, '
                        'seeds ' + ', '.join(str(s) for s in summary.get('seeds', []))
                        + settings_changed(summary) + ').' + _sight_summary(summary)
                        + levels_text(summary.get('levels') or [])] + phases_table(summary)


def _rate_without(entry):
    """The share of a tank's runs with no fish-to-fish bump and its 95 % Wilson interval,
    as the tank matrix gives its bump-free laps; a dash for a tank with no runs."""
    runs = entry.get('runs') or 0
    if runs <= 0 or entry.get('with_bumps') is None:
        return '—'
    without = runs - entry['with_bumps']
    low, high = wilson_interval(without, runs)
    return f'{without / runs:.0%} ({low:.0%}–{high:.0%})'


def first_bump_text(t):
    """A first fish-to-fish bump's time for a table: 'none' for a run without one."""
    return 'none' if t is None else _f(t, 0, ' s')


def meetings_text(count, closest_in_depth):
    """The :data:`MEETINGS` column: '12 (0.29 m)', or '0' if the fish never met."""
    return f'{count} ({closest_in_depth:.2f} m)' if count else '0'


def levels_text(levels):
    """' Each fish on a depth level of its own: 0.15, 0.50 and 0.85 m.' for runs with
    ``--levels`` (each run's ``levels``, None without), else nothing."""
    chosen = sorted({tuple(lv) for lv in levels if lv})
    if not chosen:
        return ''
    return (' Each fish on a depth level of its own (`--levels`): '
            + '; '.join(', '.join(f'{d:.2f}' for d in lv[:-1]) + f' and {lv[-1]:.2f} m'
                        for lv in chosen) + '.')


def _meetings(entry):
    """The meetings column of a run or a tank; a dash for a result written before they
    were scored."""
    if 'meetings' not in entry:
        return '—'
    return meetings_text(entry['meetings'], entry.get('closest_in_depth_m'))


def _sight_summary(summary):
    """' Of them, N came after both fish had seen ...' over every tank of a summary;
    nothing for one without bumps or written before the sight was scored."""
    tanks = (summary.get('per_tank') or {}).values()
    warning = summary.get('sight_warning_s')
    if not tanks or warning is None or any(t.get('contact_sight') is None for t in tanks):
        return ''
    total = {k: sum(t['contact_sight'].get(k, 0) for t in tanks) for k in SIGHT_KINDS}
    if not any(total.values()):   # no bump: nothing to say of them
        return ''
    return (f' Of them, {total["both"]} came after both fish had seen the other coming (on an '
            f'IR at least {warning:g} s before), {total["one"]} after one had, and '
            f'{total["neither"]} after neither had.')


def _sight(counts):
    """'both / one / neither' of a ``contact_sight``; a dash for a result written before it
    was scored."""
    if counts is None:
        return '—'
    return ' / '.join(str(counts.get(k, 0)) for k in SIGHT_KINDS)
