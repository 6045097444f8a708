"""What the fish was doing when it bumped: the tank matrix's bumps by the controller's phase.

The matrix's tables count bumps; this says where in the controller they came from, which
is what decides what could mend them. Each *bump episode* (a fish's bumps less than
:data:`EPISODE_S` apart are one: a contact made and broken with each tail beat counts a
bump each time) is put under what had the tail at the arbiter's last decision before its
first bump (:data:`PHASES`), with the part that struck (the head, or a rigid tail link)
and what it struck:

* the reflex's manoeuvres (:data:`aifi_behaviours.obstacle_reflex.MANOEUVRES`): a turn at an
  inside corner, from a wall met in open water, past a narrow obstacle, and the heading
  held after one;
* the reflex without one: a sharp turn from something very close ahead, or a veer off a
  side;
* the selected behaviour: following the wall (within :data:`AFTER_MANOEUVRE_S` of a
  manoeuvre's end, while the fish still slides, or not), finding it, or another.

In-process the arbiter's decisions are the stack's trace and the bumps the simulator's
record; through the graph both are what the graph publishes (``behaviour/decision``,
``ground_truth/bumps``), so both paths, and a recording, give the same context.
"""

import bisect
import statistics

from aifi_behaviours.obstacle_reflex import MANOEUVRES
from aifi_msgs_py.enums import Behaviour, SwimPattern
from aifi_msgs_py.sim_time import at_clock_resolution
from aifi_sim.sensors import SIGHT_MEMORY
from aifi_learning.markdown import _table

EPISODE_S = 1.0          # bumps closer than this are one episode (s)
AFTER_MANOEUVRE_S = 2.0  # a bump this soon after a manoeuvre ended is counted as after it (s)
# An obstacle first seen this long before a bump could have been avoided by a turn begun
# then (a cruise turn turns the heading 0.6 rad in about 0.8 s); one seen later could not.
SEEN_SOON_S = 0.5

FOLLOWING = 'following the wall'
AFTER_MANOEUVRE = f'following the wall, within {AFTER_MANOEUVRE_S:g} s of a manoeuvre'
SHARP = 'sharp turn from something very close ahead'
VEER = 'veer off a side'
FINDING = 'finding the wall'
PHASES = (FOLLOWING, AFTER_MANOEUVRE, *MANOEUVRES, SHARP, VEER, FINDING)
_SHARP_TURNS = (SwimPattern.SHARP_TURN_LEFT.value, SwimPattern.SHARP_TURN_RIGHT.value)


def episodes(bump_record, gap=EPISODE_S):
    """The first bump of each episode of ``bump_record`` (tuples whose first item is the
    time, such as (time, shape, struck), in time order): a bump less than ``gap`` s after
    the one before it belongs to that one's."""
    first, last = [], None
    for bump in bump_record:
        if last is None or bump[0] - last >= gap:
            first.append(bump)
        last = bump[0]
    return first


_HALF_TICK_OF_CLOCK = 0.5e-9   # builtin_interfaces/Time counts nanoseconds


def decision_row(record, zero=0.0):
    """A :class:`~aifi_msgs_py.readings.DecisionRecord` (``behaviour/decision``, live or
    recorded) as the arbiter's observers record a decision, ``(time - zero, behaviour, tail
    pattern, manoeuvre or None)``: the rows :func:`phase_at` reads."""
    return (record.stamp - zero, record.active, record.tail, record.manoeuvre)


def phase_at(t, decisions, times=None):
    """What had the tail at the last of ``decisions`` ((time, behaviour, tail pattern,
    manoeuvre or None), in time order) at or before ``t``; None before the first.
    ``times``: the decisions' times, if the caller has them (one list for many bumps).
    "At" is at the clock's resolution (a nanosecond): through the graph times come off
    message stamps, in-process off the simulator's float sum of ticks, and the two differ
    in the last bits."""
    times = [d[0] for d in decisions] if times is None else times
    i = bisect.bisect_right(times, t + _HALF_TICK_OF_CLOCK) - 1
    if i < 0:
        return None
    _, behaviour, pattern, manoeuvre = decisions[i]
    if manoeuvre is not None:
        return manoeuvre
    if behaviour == Behaviour.AVOID_OBSTACLE.value:
        return SHARP if pattern in _SHARP_TURNS else VEER
    if behaviour == Behaviour.FOLLOW_WALL.value:
        since = bisect.bisect_left(times, t - AFTER_MANOEUVRE_S - _HALF_TICK_OF_CLOCK)
        recent = any(d[3] is not None for d in decisions[since:i])
        return AFTER_MANOEUVRE if recent else FOLLOWING
    if behaviour == Behaviour.FIND_WALL.value:
        return FINDING
    return behaviour


def bump_contexts(bump_log, decisions):
    """One ``{'t', 'part', 'struck', 'phase'}`` per bump episode of ``bump_log`` (its
    :class:`~aifi_msgs_py.readings.Bump` s, the simulator's or those of
    ``ground_truth/bumps``): ``part`` 'head' or 'tail' (a rigid tail link), ``struck``
    'wall', 'obstacle' or 'fish'. An episode that began on a named obstacle (any of the
    tank file's) also has ``seen_s``: how long before it the fish's IR first saw that obstacle
    (None: not within the sensors' sight memory)."""
    times = [d[0] for d in decisions]
    contexts = []
    for t, shape, struck, bump in episodes([(b.stamp, b.part, b.struck, b) for b in bump_log]):
        # At the clock's resolution (ns): through the graph a bump's time comes off its
        # marker's stamp, in-process off the simulator's float sum of ticks.
        context = {'t': at_clock_resolution(t), 'part': 'head' if shape == 0 else 'tail',
                   'struck': struck, 'phase': phase_at(t, decisions, times)}
        if struck == 'obstacle' and bump.what is not None:
            context['seen_s'] = bump.saw_s
        contexts.append(context)
    return contexts


def obstacle_sight(runs, soon=SEEN_SOON_S):
    """``{tank: {'episodes', 'seen_before', 'seen_late', 'median_seen_s'}}`` over the obstacle
    bump episodes of the runs' ``bump_context`` that say when the obstacle was first seen
    (``seen_s``): ``seen_before`` those an IR had read the obstacle at least ``soon`` s
    before, ``seen_late`` the others (later, or not within the sight memory), and the median
    of the times known. None if no run says (through the graph, or no obstacle bump)."""
    tanks = {}
    for run in runs:
        for bump in run.get('bump_context') or ():
            if 'seen_s' not in bump:
                continue
            entry = tanks.setdefault(run['tank'], {'episodes': 0, 'seen_before': 0,
                                                   'seen_late': 0, 'times': []})
            seen = bump['seen_s']
            entry['episodes'] += 1
            entry['seen_before' if seen is not None and seen >= soon else 'seen_late'] += 1
            if seen is not None:
                entry['times'].append(seen)
    if not tanks:
        return None
    return {tank: {'episodes': e['episodes'], 'seen_before': e['seen_before'],
                   'seen_late': e['seen_late'],
                   'median_seen_s': statistics.median(e['times']) if e['times'] else None}
            for tank, e in sorted(tanks.items())}


def sight_table(sight, soon=SEEN_SOON_S):
    """Markdown lines: a row a tank with obstacle bump episodes, how many the fish's IR had
    seen the obstacle at least ``soon`` s before (so the controller had time to act) and how
    many it saw later or not at all (its IR's geometry decided)."""
    rows = [(tank, e['episodes'], e['seen_before'], e['seen_late'],
             '—' if e['median_seen_s'] is None else f'{e["median_seen_s"]:.2f}')
            for tank, e in sight.items()]
    before = sum(e['seen_before'] for e in sight.values())
    total = sum(e['episodes'] for e in sight.values())
    return _table(('tank', 'obstacle bump episodes', f'seen ≥ {soon:g} s before',
                   f'seen < {soon:g} s before, or not in the last {SIGHT_MEMORY:g} s',
                   'median first sight before the bump (s)'), rows) + [
        '', f'{before} of {total} obstacle bump episodes came after an IR had read the '
            f'obstacle at least {soon:g} s before (a reading of it the nearest thing in the '
            'beam; ground truth, the simulator\'s).']


def context_summary(runs):
    """``{phase: {'episodes', 'head', 'tail', 'wall', 'obstacle', 'fish', 'tanks': {tank:
    episodes}}}`` over the runs' ``bump_context`` (rows of tank-matrix runs), phases in
    :data:`PHASES` order, then any other; None if no run has a context (through the graph)."""
    with_context = [r for r in runs if r.get('bump_context') is not None]
    if not with_context:
        return None
    phases = {}
    for run in with_context:
        for bump in run['bump_context']:
            entry = phases.setdefault(bump['phase'], {
                'episodes': 0, 'head': 0, 'tail': 0, 'wall': 0, 'obstacle': 0, 'fish': 0,
                'tanks': {}})
            entry['episodes'] += 1
            entry[bump['part']] += 1
            entry[bump['struck']] += 1
            entry['tanks'][run['tank']] = entry['tanks'].get(run['tank'], 0) + 1
    return in_phase_order(phases)


def in_phase_order(phases):
    """``phases`` (a dict keyed by phase) in :data:`PHASES` order, then any other by name."""
    order = {phase: i for i, phase in enumerate(PHASES)}
    return dict(sorted(phases.items(), key=lambda kv: (order.get(kv[0], len(order)),
                                                       str(kv[0]))))


def context_table(phases):
    """Markdown lines: a row a phase with bumps, the episodes by the part that struck and
    what it struck, and the tanks they came in (most first)."""
    rows = []
    for phase, p in phases.items():
        tanks = sorted(p['tanks'].items(), key=lambda kv: (-kv[1], kv[0]))
        rows.append((phase, p['episodes'], p['head'], p['tail'], p['wall'], p['obstacle'],
                     p['fish'], ', '.join(f'{tank} {n}' for tank, n in tanks)))
    total = sum(p['episodes'] for p in phases.values())
    lines = _table(('what had the tail at the bump', 'episodes', 'head', 'tail', 'wall',
                    'obstacle', 'fish', 'tanks'), rows) if rows else []
    return lines + ['', f'{total} bump episodes (bumps less than {EPISODE_S:g} s apart are '
                        'one), each under what had the tail at the last decision before it.']
