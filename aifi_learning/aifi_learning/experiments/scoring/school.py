"""Several simulated Aifis in one tank (``aifi evaluate --fish N [--via-ros]``).

The chapter's task asks the fish to "avoid the corner and other fishes" (section 6.5.2).
Here ``fish`` Aifis, all deployed on the same table, share one tank. Through the graph
(built and started by the graph runner the caller hands over, ``graph_school``: the
commands hand over the ROS clients' ``school_via_ros``) each has its own
swim_pattern_node, behaviour_node and planner_node under its own namespace, and they
share one sim_node, in lockstep, in one executor
(:class:`~aifi_learning.launch.composed_graph.ComposedGraph`); in-process they are the
same cores on one simulator
(:class:`~aifi_learning.harness.in_process_school.InProcessSchool`). Each sees the others
only through its IRs, as moving obstacles. Scored per fish from the simulator's bump
record: bumps by what was struck (walls, obstacles, other fish) and the first lap with
the wall on the right; and each fish-to-fish bump by how the two met
(:func:`contact_kind`), from the overhead camera at the moment of the bump, and by which of
the two had seen the other coming on its IRs (:meth:`SchoolRun.contact_sight`).

With ``levels`` (``--levels``) the school's task set-up gives each fish a depth of its own
(:func:`~aifi_learning.launch.levels.school_levels`), sent as each planner_node's ``task.desired_depth``: the cognitive
layer's coordination parameter keep_level.desired_depth (chapter 6.1, "changes the
coordination parameters"), the chapter's "keep itself in a desired depth level" (6.5.2)
with one level per fish. The levels lie further apart than a fish is tall plus both fish's
keep-level dead bands, so fish whose paths cross in plan pass over one another
(:meth:`SchoolRun.meetings`). They do not see one another then: an IR's beam is a line at
its fish's depth.
"""

import bisect
import collections
import dataclasses
import math
import time
from pathlib import Path
from typing import List, Optional

from aifi_msgs_py.angles import wrap
from aifi_msgs_py.sim_time import at_clock_resolution

from aifi_sim.tank import load_tank
from aifi_learning.experiments.scoring.evaluation import border_lap
from aifi_learning.launch.levels import school_levels
from aifi_learning.experiments.scoring.lap import (SHIPPED_TABLE, behaviour_settings,
                                                   check_graph_runner, sensor_settings,
                                                   swim_params_from_parameters)


@dataclasses.dataclass
class SchoolFish:
    name: str
    start: tuple
    bump_kinds: dict
    lap_s: Optional[float]
    track: list = dataclasses.field(repr=False, default=None)
    contacts: list = dataclasses.field(repr=False, default_factory=list)  # FishContact
    # the arbiter's decisions (InProcessFish's trace.active; through the graph, the fish's
    # behaviour/decision), or None if not known
    decisions: Optional[list] = dataclasses.field(repr=False, default=None)


@dataclasses.dataclass
class SchoolRun:
    tank: str
    duration: float
    fish: List[SchoolFish]
    wall_s: float
    seed: Optional[int] = None     # of the simulator
    levels: Optional[list] = None  # each fish's keep-level depth (m) with --levels
    # meetings() once worked out (the tracks do not change once the run is built)
    _meetings: Optional[tuple] = dataclasses.field(default=None, init=False, repr=False,
                                                   compare=False)

    def contacts(self):
        """Every fish-to-fish bump once, as (time, name, other, part, other_part) with
        ``name < other``. A contact of two rigid shapes is in both fish's records; one
        that touched a fish's soft fin only in the other's (a fin touch is no bump)."""
        return sorted({_contact_key(f.name, c) for f in self.fish for c in f.contacts})

    @property
    def fish_bumps(self):
        """Fish-to-fish bumps, each counted once."""
        return len(self.contacts())

    def first_fish_bump(self):
        """When the first fish-to-fish bump came (simulated s); None if none did: the
        issue's five minutes with no bump are a run whose first bump is None."""
        contacts = self.contacts()
        return contacts[0][0] if contacts else None

    def closest_heads(self):
        """The closest any two fish's heads came (m): the overhead camera's poses at the
        same stamps; None without two tracks. Beyond the IR's 0.40 m plus a body length
        (0.5 m) the fish never saw each other: no contact there says nothing of avoiding."""
        gaps = [math.hypot(p.x - q.x, p.y - q.y) for pair in self._pairs() for p, q in pair]
        return min(gaps) if gaps else None

    def _pairs(self):
        """For each two fish, their camera poses at the stamps both have, in time order."""
        by_stamp = [{round(o.stamp, 6): o for o in f.track or []} for f in self.fish]
        for i, a in enumerate(by_stamp):
            for b in by_stamp[i + 1:]:
                yield [(a[stamp], b[stamp]) for stamp in sorted(a.keys() & b.keys())]

    def meetings(self):
        """``(meetings, closest_in_depth)``: how many times two fish's heads came within a
        body length (``MEETING_M``) of each other in plan, the overhead camera's poses at the
        same stamps, and the smallest depth gap (m) between two fish at any stamp while they
        were that close (None if they never were). With fish on one level a meeting is
        where they must steer clear; on levels apart it is where they pass over one
        another. Worked out once: the run's table and its tank's both ask."""
        if self._meetings is not None:
            return self._meetings
        count, closest = 0, None
        for pair in self._pairs():
            near = False
            for p, q in pair:
                was, near = near, math.hypot(p.x - q.x, p.y - q.y) < MEETING_M
                if near:
                    count += not was
                    gap = abs(p.depth - q.depth)
                    closest = gap if closest is None else min(closest, gap)
        self._meetings = (count, closest)
        return self._meetings

    def contact_phases(self):
        """``{phase: n}``: what each of the two fish was doing at each fish-to-fish bump (each
        bump counted once per fish; :func:`~aifi_learning.experiments.scoring.bump_context.
        phase_at`), or None without the fish's decisions."""
        from aifi_learning.experiments.scoring.bump_context import phase_at
        decisions = {f.name: f.decisions for f in self.fish}
        if any(d is None for d in decisions.values()):
            return None
        times = {name: [d[0] for d in ds] for name, ds in decisions.items()}
        phases = {}
        for t, name, other, *_ in self.contacts():
            for fish in (name, other):
                phase = phase_at(t, decisions[fish], times[fish])
                phases[phase] = phases.get(phase, 0) + 1
        return phases

    def contact_sight(self, warning=None):
        """The fish-to-fish bumps by how many of the two fish had seen the other coming: first
        read it on a horizontal IR at least ``warning`` s (``SIGHT_WARNING``) before the bump,
        within the 2 s before it (the simulator's ``SIGHT_MEMORY``): ``both``, ``one`` or
        ``neither`` (:data:`SIGHT_KINDS`). Read: the nearest thing an IR's rays struck was
        that fish (the simulator's ground truth, which no controller reads). An IR reads the
        other fish at the bump itself, so a sighting only that late is no warning. A bump
        seen coming by neither is one no behaviour could have turned from; one seen by both
        is one the behaviours met and did not avoid."""
        warning = SIGHT_WARNING if warning is None else warning
        seen_by = {}
        for f in self.fish:
            for c in f.contacts:
                seen_by[_contact_key(f.name, c)] = sum(
                    ago is not None and ago >= warning
                    for ago in (c.saw_other_s, c.seen_by_other_s))
        counts = {kind: 0 for kind in SIGHT_KINDS}
        for n in seen_by.values():
            counts[SIGHT_KINDS[2 - n]] += 1
        return counts

    def contact_kinds(self):
        """The fish-to-fish bumps by :func:`contact_kind`."""
        tracks = {f.name: (f.track or [], [o.stamp for o in f.track or []]) for f in self.fish}
        kinds = collections.Counter({kind: 0 for kind in CONTACT_KINDS})
        for t, name, other, part, other_part in self.contacts():
            kinds[contact_kind(_pose_at(*tracks[name], t), _pose_at(*tracks[other], t),
                               part, other_part)] += 1
        return dict(kinds)


def _contact_key(name, contact):
    """A contact as ``(time, name, other, part, other_part)`` with ``name < other``, whichever
    of the two fish's records ``contact`` (fish ``name``'s) comes from. The time at the
    clock's resolution (ns): through the graph it comes off the bump marker's stamp,
    in-process off the simulator's float sum of ticks."""
    c, t = contact, at_clock_resolution(contact.time)
    return ((t, name, c.other, c.part, c.other_part) if name < c.other
            else (t, c.other, name, c.other_part, c.part))


CONTACT_KINDS = ('from behind', 'head-on', 'side')
SIGHT_KINDS = ('both', 'one', 'neither')   # of the two fish, who had seen the other coming
# Seen at least this long before a bump (s): in half a second a cruise turn swings the
# heading about 40 degrees (90 in about 1.2 s), so a fish warned this early could have
# started to turn from the other.
SIGHT_WARNING = 0.5
# The column of first_bump_spread in the tables over seeds
FIRST_BUMP_SPREAD = 'first fish-to-fish bump: earliest / in half the runs by'
MEETING_M = 0.5   # heads closer than a body length in plan: the two fish meet
# The column of meetings_text
MEETINGS = 'met within a body length (closest in depth then)'
SAME_WAY = math.radians(60)    # headings closer than this: the two swim the same way
OPPOSITE = math.radians(120)   # headings further apart than this: they meet head-on


def contact_kind(pose, other_pose, part, other_part):
    """How two fish met: ``'from behind'`` (swimming the same way, within ``SAME_WAY``, one
    fish's head on the other's tail: it caught up), ``'head-on'`` (headings more than
    ``OPPOSITE`` apart) or ``'side'`` (crossing, or side by side). ``pose``, ``other_pose``:
    the two fish's camera poses at the bump (anything with ``yaw``; None if unknown, then
    ``'side'``); ``part``, ``other_part``: the shapes that touched, 0 the head."""
    if pose is None or other_pose is None:
        return 'side'
    apart = abs(wrap(other_pose.yaw - pose.yaw))
    if apart > OPPOSITE:
        return 'head-on'
    if apart < SAME_WAY and (part == 0) != (other_part == 0):
        return 'from behind'
    return 'side'


def _pose_at(track, stamps, t):
    """The camera sample of ``track`` (``stamps`` its stamps, sorted) nearest ``t``; None if
    the track is empty."""
    if not track:
        return None
    i = bisect.bisect_left(stamps, t)
    return min(track[max(0, i - 1):i + 1], key=lambda o: abs(o.stamp - t))


def first_bump_spread(first_bumps):
    """Over several runs' first fish-to-fish bumps (s; None: a run with none), the
    earliest and the time by which half the runs had had one (the ceil(n/2)-th earliest;
    None when fewer than half had any): (earliest, half by), each None if not reached."""
    times = sorted(t for t in first_bumps if t is not None)
    half = (len(first_bumps) + 1) // 2
    return (times[0] if times else None,
            times[half - 1] if half and len(times) >= half else None)


def school_starts(tank, count, levels=None):
    """Open-water starts spread round the tank's middle, each heading a different way, at the
    default depth or at each fish's level."""
    from aifi_msgs_py.coordination import DESIRED_DEPTH_DEFAULT
    starts = []
    for i in range(count):
        a = 2 * math.pi * i / count
        x = tank.length / 2 + 0.25 * tank.length * math.cos(a)
        y = tank.width / 2 + 0.25 * tank.width * math.sin(a)
        starts.append((round(x, 3), round(y, 3), round(math.remainder(a + 2.0, 2 * math.pi), 3),
                       DESIRED_DEPTH_DEFAULT if levels is None else levels[i]))
    return starts


def run_school(tank_file, count=3, duration=300.0, seed=3, q_table=None, domain_id=None,
               graph_school=None, sensors=None, levels=False, swim_parameters=None,
               behaviour=None):
    """``count`` fish for ``duration`` simulated s; returns a :class:`SchoolRun`.

    ``graph_school``: None, in-process; else the school through the node graph, run by
    ``graph_school(tank_file, starts, duration, seed, q_table, domain_id, decision_period,
    sim_parameters, levels, swim_parameters, behaviour_parameters=...)`` -> (what it read
    of the simulator: its ``bump_kinds(name)`` and ``fish_contacts(name)``, ``{fish name:
    camera track}``, ``{fish name: decisions}``) on ROS domain ``domain_id`` (default: a
    free one).
    ``sensors`` (``{name: value}`` of the simulator's sensor settings) and ``swim_parameters``
    (``{name: value}`` of every fish's swim_pattern_node, e.g. a learned sharp turn): on
    both paths, as :func:`~aifi_learning.experiments.scoring.lap.run_lap` takes them; so is
    ``behaviour`` (``{'group.name': value}`` of every fish's behaviour_node), passed to
    ``graph_school`` as ``behaviour_parameters``.
    ``levels``: each fish on a depth level of its own
    (:func:`~aifi_learning.launch.levels.school_levels`; each starts there), or all at
    behaviour_node's own."""
    if count < 2:
        raise ValueError(f'fish = {count}: a school needs at least 2')
    check_graph_runner(graph_school, 'graph_school')
    sensor_config, sim_parameters = sensor_settings(sensors)   # refused here, by name, if bad
    behaviour_params, behaviour = behaviour_settings(behaviour)   # ... and here
    swim_parameters = dict(swim_parameters or {})
    swim_params = swim_params_from_parameters(swim_parameters) if swim_parameters else None
    from aifi_cognitive.params import PlannerNodeParams
    tank = load_tank(tank_file)
    depths = school_levels(tank, count) if levels else None   # refused here if they don't fit
    starts = school_starts(tank, count, depths)
    period = PlannerNodeParams().decision_period   # planner_node's, on both paths
    started = time.perf_counter()
    if graph_school is not None:
        simulator, tracks, decisions = graph_school(tank_file, starts, duration, seed,
                                                    q_table, domain_id, period,
                                                    sim_parameters, depths, swim_parameters,
                                                    behaviour_parameters=behaviour)
    else:
        from aifi_learning.harness.in_process_school import InProcessSchool
        school = InProcessSchool(tank, starts, q_table or SHIPPED_TABLE, seed=int(seed),
                                 decision_period=period, sensor_config=sensor_config,
                                 levels=depths, swim_params=swim_params,
                                 behaviour_params=behaviour_params)
        school.run(duration)
        simulator, tracks, decisions = school.sim, school.tracks(), school.decisions()
    fish = [SchoolFish(name=name, start=start, bump_kinds=simulator.bump_kinds(name),
                       lap_s=border_lap(tracks[name], tank), track=tracks[name],
                       contacts=simulator.fish_contacts(name), decisions=decisions.get(name))
            for name, start in zip(tracks, starts)]
    return SchoolRun(tank=str(tank_file), duration=duration, fish=fish,
                     wall_s=time.perf_counter() - started, seed=int(seed), levels=depths)


def run_schools(tank_files, count, duration, seeds, workers=1, progress=print, **options):
    """:func:`run_school` in every tank of ``tank_files`` once per seed of ``seeds``; returns
    the runs, seed by seed, tank by tank. ``options``: :func:`run_school`'s (``q_table``,
    ``graph_school``, ``sensors``, ``levels``, ``swim_parameters``, ``behaviour``).
    ``workers``: the schools on that many processes, in-process or through the graph
    (``graph_school``, each graph on a ROS domain of its own), the same runs, as
    :func:`~aifi_learning.experiments.scoring.tank_matrix.evaluate` runs them."""
    jobs = [(str(path), count, duration, seed, options) for seed in seeds for path in tank_files]
    if workers <= 1:
        return [_reported(run, count, progress) for run in map(_school_run, jobs)]
    from aifi_learning.experiments.worker_pool import WorkerPool
    pool = WorkerPool(workers)
    try:
        return [_reported(run, count, progress) for run in pool.imap(_school_run, jobs)]
    finally:
        pool.close()


def _school_run(job):
    """One school of :func:`run_schools` (a worker's function, so module-level)."""
    tank_file, count, duration, seed, options = job
    return run_school(tank_file, count, duration, seed, **options)


def _reported(run, count, progress):
    if progress:
        progress(f'{Path(run.tank).stem}, seed {run.seed}: {count} fish, {run.duration:g} s: '
                 f'{run.fish_bumps} fish-to-fish bumps ({run.wall_s:.0f} s wall time)')
    return run


def school_per_tank(runs):
    """``{tank: {'runs', 'fish_bumps', 'with_bumps', 'first_bumps_s', 'contact_kinds',
    'contact_sight'}}`` over every run of each tank (several seeds); ``first_bumps_s``: each
    run's first fish-to-fish bump (s, None for none), in the order of the runs;
    ``meetings`` and ``closest_in_depth_m``: :meth:`SchoolRun.meetings` summed and least."""
    tanks = {}
    for r in runs:
        entry = tanks.setdefault(Path(r.tank).stem, {
            'runs': 0, 'fish_bumps': 0, 'with_bumps': 0, 'first_bumps_s': [],
            'contact_kinds': {kind: 0 for kind in CONTACT_KINDS},
            'contact_sight': {kind: 0 for kind in SIGHT_KINDS},
            'meetings': 0, 'closest_in_depth_m': None})
        met, closest = r.meetings()
        entry['meetings'] += met
        if closest is not None:
            least = entry['closest_in_depth_m']
            entry['closest_in_depth_m'] = closest if least is None else min(least, closest)
        entry['runs'] += 1
        entry['fish_bumps'] += r.fish_bumps
        entry['with_bumps'] += r.fish_bumps > 0
        entry['first_bumps_s'].append(r.first_fish_bump())
        for kind, n in r.contact_kinds().items():
            entry['contact_kinds'][kind] += n
        for kind, n in r.contact_sight().items():
            entry['contact_sight'][kind] += n
    return tanks
