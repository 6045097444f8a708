"""The main job (``aifi report``, the README's run command): learn, then show the whole
architecture, and write a report folder.

Three stages, each one of the chapter's experiments at its own layer, each feeding the next:

1. **Swim-pattern layer** — Algorithm 6.1 tunes the sharp turn in-process (the chapter's
   protocol: m = 30 trials repeated k = 3 times per episode; ``pg_episodes`` of them,
   50 by default, under a minute on two cores): Figure 6.3.
2. **Cognitive layer** — Algorithm 6.2 learns the border exploration task's Q-table
   in-process (300 trips of 50 decisions, section 6.5.2): Figures 6.5 and 6.6.
3. **The whole graph** — ``sim_node``, ``swim_pattern_node`` (with the learned sharp turn,
   which avoid-obstacle swims), ``behaviour_node`` and ``planner_node`` (deploying the
   learned table) composed in lockstep, one lap of the tank with the post (Figure 6.7),
   every topic recorded to a rosbag2 (MCAP) by a ``bag_recorder`` node, and drawn from
   the recording alone (``lap_recording_view.png``, :mod:`aifi_learning.recording.bag_view`).

Then ``summary.md`` (and ``summary.json``): this run's numbers next to the chapter's.
Learning stages checkpoint in the report folder as their own commands do, so a job
stopped half-way and started again with the same ``--out`` resumes; a folder that
already holds a finished report is refused, not overwritten.
"""

import json
import math
import time
from pathlib import Path

from aifi_msgs_py.files import atomic_write
from aifi_learning.launch.domains import own_domain
from aifi_learning.markdown import _f, _finite, _pct

# The report folder's layout: every file a finished report holds (checked by the tests).
FIGURES = ('figure_6_3_sharp_turn', 'figure_6_5_trajectories', 'figure_6_6_rms',
           'figure_6_7_lap')
RECORDING = 'lap_recording'
RECORDING_VIEW = 'lap_recording_view.png'   # the recording's markers + camera track, drawn
SUMMARY_MD, SUMMARY_JSON = 'summary.md', 'summary.json'



def check_report_folder(out):
    """Refuse a folder holding a finished report (or a file in the way), naming it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f'{out} exists and is not a folder')
    if (out / SUMMARY_JSON).exists():
        raise ValueError(f'{out} already holds a finished report ({SUMMARY_JSON}); '
                         'choose another --out or move it away')


def recording_path(out):
    """Where the lap's bag goes: ``lap_recording``, or ``lap_recording-N`` if an earlier
    stopped job left one (a user's recording is never overwritten)."""
    out = Path(out)
    path, n = out / RECORDING, 1
    while path.exists():
        path, n = out / f'{RECORDING}-{n}', n + 1
    return path


def run_main_job(out='runs/report', seed=0, pg_episodes=50, trials=30, repeats=3, trips=300,
                 steps=50, lap_duration=110.0, workers=None, record=True, domain_id=None,
                 log=print, *, graph_lap):
    """Run the three stages into ``out``; returns the summary (also written there).

    ``graph_lap``: what runs stage 3's lap through the node graph, as
    :func:`~aifi_learning.experiments.scoring.lap.run_lap` takes it; the main job's lap
    always goes through the graph, so there is no in-process default."""
    from aifi_learning.experiments.training.swim_learning import (learn_swim_pattern,
                                                                  write_swim_outputs)
    from aifi_learning.experiments.training.swim_objectives import get_objective

    for name, value, low in (('pg_episodes', pg_episodes, 1), ('trials', trials, 1),
                             ('repeats', repeats, 1), ('trips', trips, 1), ('steps', steps, 1)):
        if not isinstance(value, int) or value < low:
            raise ValueError(f'{name} = {value!r} must be an integer >= {low}')
    if not (isinstance(lap_duration, (int, float)) and math.isfinite(lap_duration)
            and lap_duration > 0):
        raise ValueError(f'lap_duration = {lap_duration!r} must be a positive number of seconds')
    if not callable(graph_lap):
        raise ValueError(f'graph_lap = {graph_lap!r}: the main job laps through the node graph, '
                         'and needs a graph runner')
    out = Path(out)
    check_report_folder(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    summary = {'seed': seed, 'stages': {}}

    # 1. Swim-pattern layer: Algorithm 6.1 on the sharp turn.
    log(f'[1/3] swim-pattern layer: Algorithm 6.1 on the sharp turn, {pg_episodes} episodes '
        f'of m = {trials}, k = {repeats} (in-process)')
    objective = get_objective('sharp_turn')
    _, history, wall = learn_swim_pattern(pg_episodes, trials, repeats, seed, workers=workers,
                                          log=log, checkpoint=out / 'checkpoint_sharp_turn.json')
    write_swim_outputs(out, objective, history, wall, 'in-process', trials, repeats)
    learned_turn = dict(zip(objective.parameter_names, (float(v) for v in history.thetas[-1])))
    summary['stages']['sharp_turn'] = {
        'episodes': len(history.payoffs), 'first_deg': history.payoffs[0],
        'last_deg': history.payoffs[-1], 'best_deg': max(history.payoffs),
        'terminated_by': history.terminated_by, 'wall_s': wall, 'learned': learned_turn}

    # 2. Cognitive layer: Algorithm 6.2 on the border exploration task.
    trainer, summary['stages']['border'] = _border_stage(out, trips, steps, seed, log)

    # 3. The whole graph: one lap with both learned layers, recorded.
    bag = recording_path(out) if record else None
    summary['stages']['lap'] = _lap_stage(out, trainer.q_table_path, learned_turn, bag, seed,
                                          lap_duration, domain_id, graph_lap, log)

    summary['wall_s'] = time.perf_counter() - started
    atomic_write(out / SUMMARY_MD, summary_table(summary))
    atomic_write(out / SUMMARY_JSON, json.dumps(summary, indent=1, default=_plain) + '\n')
    log(f'report in {out} after {summary["wall_s"]:.0f} s: {SUMMARY_MD}, figures '
        f'{", ".join(FIGURES)}' + (f', {bag.name}' if bag else ''))
    return summary


def _border_stage(out, trips, steps, seed, log):
    """Stage 2: Algorithm 6.2 on the border task from scratch, and its never-learning
    control; (the trainer, the stage's summary)."""
    from aifi_cognitive.events import LEVEL_STATE_NAMES
    from aifi_msgs_py.enums import LevelAction
    from aifi_learning.experiments.training.border_learning import (
        CONTROL_TRIPS, BorderLearningConfig, BorderTrainer, never_learning_control, rms_ratio,
        write_border_figures)
    log(f'[2/3] cognitive layer: Q-learning of the border exploration, {trips} trips of '
        f'{steps} decisions (in-process)')
    border_started = time.perf_counter()
    config = BorderLearningConfig(trips=trips, steps=steps, seed=seed)
    trainer = BorderTrainer(config, out, log=log)
    trainer.run()
    write_border_figures(trainer, out)
    records = trainer.records
    window = min(50, len(records) // 2) or 1
    ratio, first, last = (rms_ratio(records, window) if len(records) >= 2 * window
                          else (math.nan, records[0].rms, records[-1].rms))
    policy = [LevelAction(trainer.learner.greedy(s)).name for s in range(len(LEVEL_STATE_NAMES))]
    control_trips = min(CONTROL_TRIPS, trips)
    log(f'      the control: {control_trips} trips of the same run with a planner that never '
        'learns')
    control = never_learning_control(config, control_trips)
    control_rms = sum(r.rms for r in control) / len(control)
    return trainer, {
        'trips': len(records), 'window': window, 'first_rms': first, 'last_rms': last,
        'ratio': ratio, 'greedy_policy': dict(zip(LEVEL_STATE_NAMES, policy)),
        'control_trips': control_trips, 'control_rms': control_rms,
        'control_ratio': last / control_rms,
        'wall_s': time.perf_counter() - border_started, 'q_table': str(trainer.q_table_path)}


def _lap_stage(out, q_table, learned_turn, bag, seed, lap_duration, domain_id, graph_lap, log):
    """Stage 3: one lap of the tank with the post through the node graph with both learned
    layers, recorded to ``bag`` unless it is None; the stage's summary."""
    from aifi_learning.experiments.scoring.lap import OBSTACLE_TANK, run_lap, write_lap
    from aifi_sim.tank import load_tank
    log(f'[3/3] the node graph: one lap of the tank with the post, {lap_duration:g} simulated s, '
        f'learned sharp turn and Q-table' + (f', recording every topic to {bag}' if bag else ''))
    with own_domain(domain_id) as lap_domain:
        lap = run_lap(q_table, OBSTACLE_TANK, duration=lap_duration, seed=seed,
                      graph_lap=graph_lap, domain_id=lap_domain, swim_parameters=learned_turn,
                      record=bag)
    write_lap(lap, load_tank(str(OBSTACLE_TANK)), out)
    stage = dict(lap.summary(), recording=str(bag) if bag else None)
    if bag is not None:
        from aifi_learning.recording.bag_view import render
        from aifi_learning.recording.bag_writer import read_bag_summary
        topics = read_bag_summary(bag)
        stage['recorded_topics'] = {
            topic: {'type': msgtype, 'messages': count}
            for topic, (msgtype, count) in sorted(topics.items())}
        render(bag, out / RECORDING_VIEW,
               title='The lap as recorded: /aifi/markers (last) and /aifi/ground_truth/odom')
    return stage


# What differs between two runs of the same job by their nature: wall-clock times, the
# paths of the files written (they name the run's own folder), and the recorded /rosout
# log, whose number of messages the seed does not fix (nodes log there on wall-clock
# events too: a fresh clone gave 11 where the committed run had 10, every other field equal),
# and the recorded /clock: while the lockstep waits for a controller's first answer, the
# simulator says the time again (the same stamp, nothing ticks) at every timer tick, so how
# many times depends on how fast the machine is (5502 on a loaded CI run against 5501
# committed, every other topic's count equal). Every other topic's count is compared: a
# frame lost on the way to the bag shows there.
UNREPRODUCIBLE = ('wall_s', 'q_table', 'recording', '/rosout', '/clock')


def summary_differences(expected, actual, path='', rel=1e-9):
    """Where two summaries (``summary.json`` objects) differ, but for
    :data:`UNREPRODUCIBLE` fields: a list of ``'path: expected != actual'``.

    Numbers match to ``rel`` (the job is seeded and deterministic; the tolerance
    only absorbs the last bits of a float printed and read back).
    """
    if isinstance(expected, dict) and isinstance(actual, dict):
        found = []
        for key in sorted(set(expected) | set(actual)):
            if key in UNREPRODUCIBLE:
                continue
            where = f'{path}.{key}' if path else key
            if key not in expected or key not in actual:
                found.append(f'{where}: only in {"actual" if key in actual else "expected"}')
            else:
                found += summary_differences(expected[key], actual[key], where, rel)
        return found
    if isinstance(expected, list) and isinstance(actual, list) and len(expected) == len(actual):
        return [d for i, (e, a) in enumerate(zip(expected, actual))
                for d in summary_differences(e, a, f'{path}[{i}]', rel)]
    numbers = (int, float)
    if isinstance(expected, numbers) and isinstance(actual, numbers) \
            and not isinstance(expected, bool) and not isinstance(actual, bool):
        if expected == actual or abs(expected - actual) <= rel * max(abs(expected), abs(actual)):
            return []
    elif expected == actual:
        return []
    return [f'{path}: {expected!r} != {actual!r}']


def _plain(value):
    return float(value) if hasattr(value, '__float__') else str(value)


# The chapter's numbers (section 6.5 and docs/design.md), beside the main job's.
CHAPTER = {
    'sharp_turn': 'about 50° → about 110° in 50 episodes (m = 30, k = 3); 90 hours on the fish',
    'border': 'RMS error "decreases and converges to a low value" over 300 trips of 50 steps',
    'policy': 'follow-wall with the wall on the right',
    'lap': '105 s round the real tank, an obstacle avoided by a sharp left turn',
}


def main_job_rows(summary):
    """The main job's four results beside the chapter's, as (result, the chapter, this run)
    rows: the report's summary.md and the docs' tables both show these."""
    st = summary['stages']['sharp_turn']
    border = summary['stages']['border']
    lap = summary['stages']['lap']
    first, last = st.get('first_deg'), st.get('last_deg')
    gain = last / first if _finite(first) and _finite(last) and first > 0 else None
    found = lap.get('wall_found_s')
    lap_s = lap.get('lap_s')
    closest = lap.get('closest_obstacle_m')
    policy = border.get('greedy_policy') or {}
    return [
        ('Sharp turn (Algorithm 6.1): turning angle, first → last episode',
         CHAPTER['sharp_turn'],
         f'{_f(first, 1, "°")} → {_f(last, 1, "°")} ({_f(gain, 2, "×")}) in '
         f'{st.get("episodes", "—")} episodes, {_f(st.get("wall_s"), 0, " s")}'),
        (f'Border exploration (Algorithm 6.2): mean RMS error, first → last '
         f'{border.get("window", "—")} trips', CHAPTER['border'],
         f'{_f(border.get("first_rms"), 2)} → {_f(border.get("last_rms"), 2)} '
         f'({_pct(border.get("ratio"))}) over {border.get("trips", "—")} trips, '
         f'{_f(border.get("wall_s"), 0, " s")}'
         + ('' if border.get('control_rms') is None else
            f'; a planner that never learns {_f(border.get("control_rms"), 2)} over its '
            f'{border.get("control_trips", "—")} (last {border.get("window", "—")} at '
            f'{_pct(border.get("control_ratio"))} of it)')),
        ('Learned greedy policy (' + ' / '.join(policy) + ')' if policy else
         'Learned greedy policy', CHAPTER['policy'], ' / '.join(policy.values()) or '—'),
        ('One lap of the tank with a post (Figure 6.7), through the node graph',
         CHAPTER['lap'],
         ('wall not found' if found is None else f'wall found after {_f(found, 0, " s")}')
         + (', no full lap' if lap_s is None else f', lap {_f(lap_s, 0, " s")}')
         + f', {lap.get("bumps", "—")} bump{"" if lap.get("bumps") == 1 else "s"}'
         + ('' if closest is None else f', closest to the post {_f(closest, 2, " m")}')),
    ]


def summary_table(summary):
    """The report's Markdown: a table of this run's results next to the chapter's."""
    lap = summary['stages']['lap']
    rows = main_job_rows(summary)
    lines = ['# Aifi: the learning control system, one run', '',
             f'Seed {summary["seed"]}; {summary["wall_s"]:.0f} s of wall time.', '',
             '| result | the chapter | this run |', '|---|---|---|']
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows]
    topics = lap.get('recorded_topics')
    if topics:
        total = sum(t['messages'] for t in topics.values())
        lines += ['', f'Recording of the lap: `{Path(lap["recording"]).name}/` (rosbag2, MCAP), '
                  f'{len(topics)} topics, {total} messages; `{RECORDING_VIEW}` draws its '
                  'markers, camera track and bumps.']
    lines += ['', 'Figures: ' + ', '.join(f'`{f}.png`' for f in FIGURES) + ' (data in the '
              'matching `.csv`).', '']
    return '\n'.join(lines)
