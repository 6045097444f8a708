"""The ``aifi`` command: the Aifi launcher, experiments and benchmarks.

Subcommands:

* ``aifi launch`` — bring up the node graph (processes, or ``--composed``),
  ``--fish N`` in one tank, ``--record``; Ctrl-C stops it.
* ``aifi report`` — the main job (``make run``): Algorithm 6.1 on the sharp
  turn, Q-learning of the border task, then one lap of the tank through the
  node graph with both learned layers, recorded; figures, a summary table
  next to the chapter's numbers and the rosbag2 under ``--out``.

* ``aifi params-files [--write]`` — check (regenerate) the nodes' parameters
  files against their declarations.
* ``aifi gym-cma`` — CMA-ES on the Gymnasium environment ``aifi/SharpTurn-v0``
  (a standard optimiser on the chapter's payoff).
* ``aifi demo`` — bring up ``sim_node`` with a scripted tail beat (composed,
  lockstep) for ``--duration`` simulated seconds and write a trajectory plot
  (PNG) and a summary (JSON; distance, speed in body lengths per second,
  heading change) under ``--out``.
* ``aifi bench`` — the benchmark; prints a table and, on its last line, a
  JSON object (``sim_rtf``, ``node_rtf``, ...).
* ``aifi explore-sharp-turn`` — random search of the sharp turn's eight
  parameters inside their ranges: how far learning could take the turn.
* ``aifi learn-swim --objective {sharp_turn,cruise_speed,efficiency}`` —
  Algorithm 6.1 on a swim pattern (in-process, or ``--via-ros``);
  ``aifi learn-sharp-turn`` is ``--objective sharp_turn``.
* ``aifi learn-border`` — the q_learning_trainer: Q-learning of the tank
  border exploration (Algorithm 6.2), Figures 6.5 and 6.6 (in-process, or
  ``--via-ros``).
* ``aifi lap`` — one lap of the tank with a learned Q-table, Figure 6.7.
* ``aifi tune-follow-wall`` — Algorithm 6.1 on the follow-wall gains
  (beyond the chapter).

Bad input (a bad number, a corrupt checkpoint or table) ends with a message
naming it and exit status 2, changing nothing.
"""

import argparse
import sys
from pathlib import Path

from aifi_msgs_py.env import confine_dds


def _demo(args):
    from aifi_learning import swim_report
    from aifi_learning.launch_composed import run_tail_beat
    from aifi_sim.tank import load_tank

    tank = load_tank(args.tank or None)
    beat = {'frequency': args.frequency, 'bias': args.bias}
    print(f'aifi demo: {args.duration:g} s of simulated swimming (seed {args.seed}, '
          f'{args.frequency:g} Hz tail beat, bias {args.bias:g} rad) in {tank.source}', flush=True)
    odometry, wall = run_tail_beat(args.duration, seed=args.seed, beat=beat,
                                   tank_file=args.tank or '', start_pose=args.start)
    summary = swim_report.summarise(odometry)
    summary.update({'wall_s': wall, 'real_time_factor': args.duration / wall, 'seed': args.seed,
                    'tail_beat': beat, 'tank': tank.source})
    out = Path(args.out)
    png = swim_report.plot_trajectory(odometry, out / 'trajectory.png', tank=tank,
                                      title=f'Aifi, {args.frequency:g} Hz tail beat, '
                                            f'{args.duration:g} s')
    swim_report.write_summary(summary, out / 'summary.json')
    print(f'distance {summary["distance_m"]:.2f} m, speed {summary["speed_bl_s"]:.2f} BL/s, '
          f'heading change {summary["heading_change_deg"]:+.1f} deg, '
          f'{summary["real_time_factor"]:.0f}x real time')
    print(f'wrote {png} and {out / "summary.json"}')
    return 0


def _report(args):
    """The main job: learn both layers, lap the tank through the graph, write the report."""
    import datetime
    from aifi_learning.main_job import run_main_job
    out = args.out or datetime.datetime.now(datetime.timezone.utc).strftime(
        'runs/report-%Y%m%d-%H%M%S')
    run_main_job(out, seed=args.seed, pg_episodes=args.pg_episodes, trials=args.trials,
                 repeats=args.repeats, trips=args.trips, steps=args.steps,
                 lap_duration=args.lap_duration, workers=args.workers,
                 record=not args.no_record)
    return 0


def _params_files(args):
    from aifi_learning import params_files
    stale = params_files.check(write=args.write)
    if stale and not args.write:
        print('stale: ' + ', '.join(stale) + ' (aifi params-files --write regenerates them)',
              file=sys.stderr)
        return 1
    if not stale:
        print('every parameters file matches its node\'s declarations')
    return 0


def _gym_cma(args):
    from aifi_learning import gym_cma
    return gym_cma.main(args.rest)


def _bench(args):
    from aifi_learning import bench
    bench.run(sim_seconds=args.sim_seconds, graph_seconds=args.graph_seconds,
              repeats=args.repeats, full=args.full, learning=not args.no_learning)
    return 0


def _explore(args):
    from aifi_learning.explore import random_search_sharp_turn
    default, best, params = random_search_sharp_turn(args.samples, args.seed)
    print(f'hand-tuned {default:.1f} deg; best of {args.samples} random settings '
          f'{best:.1f} deg ({best / default:.2f} x): {params}')
    return 0


def _learn_border(args):
    from aifi_learning.border_learning import (BorderLearningConfig, BorderTrainer, rms_ratio,
                                               write_border_figures)
    from aifi_cognitive.events import LEVEL_STATE_NAMES
    from aifi_msgs_py.enums import LevelAction
    optional = {'initial_q': args.initial_q} if args.initial_q is not None else {}
    config = BorderLearningConfig(trips=args.trips, seed=args.seed, steps=args.steps,
                                  starts=args.starts, tank_file=args.tank, **optional)
    out = Path(args.out)
    if args.via_ros:  # the same learning and outputs over the composed node graph
        from aifi_learning.border_ros import RosBorderTrainer as BorderTrainer
    trainer = BorderTrainer(config, out)
    trainer.run()
    records = trainer.records
    write_border_figures(trainer, out)
    learner = trainer.learner
    for state, name in enumerate(LEVEL_STATE_NAMES):
        print(f'{name:>22}: {LevelAction(learner.greedy(state)).name}  '
              f'Q = {[round(float(v), 3) for v in learner.q[state]]}')
    if len(records) >= 100:
        ratio, first, last = rms_ratio(records)
        print(f'RMS error: first 50 trips {first:.3f}, last 50 {last:.3f} ({ratio:.0%})')
    print(f'wrote {trainer.q_table_path}, figure_6_5_trajectories.png/.csv, '
          f'figure_6_6_rms.png/.csv and trips.csv in {out}')
    return 0


def _lap(args):
    from aifi_learning.lap import run_lap, write_lap
    from aifi_sim.tank import load_tank
    result = run_lap(args.q_table or None, args.tank or None, tuple(args.start), args.duration,
                     args.seed, via_ros=args.via_ros)
    png = write_lap(result, load_tank(args.tank or str(__import__(
        'aifi_learning.lap', fromlist=['OBSTACLE_TANK']).OBSTACLE_TANK)), args.out)
    found = 'not found' if result.wall_found_s is None else f'found after {result.wall_found_s:.1f} s'
    lap = 'no full lap' if result.lap_s is None else f'one lap in {result.lap_s:.1f} s'
    print(f'{result.via}: wall {found}, {lap} (the real Aifi: 105 s), {result.bumps} bumps, '
          f'RMS {result.rms_position:.3f} m + {result.rms_heading:.3f} rad, '
          f'{result.wall_s:.1f} s wall time')
    print(f'wrote {png}, figure_6_7_lap.csv and lap.json in {args.out}')
    return 0


def _swim_via_ros(args, checkpoint, objective):
    """The learning as a ROS client: sim_node + swim_pattern_node composed in this process
    (default), or ``--fish N`` pairs as separate processes (respawned if they die)."""
    from aifi_learning.policy_gradient_tuner import SwimTrialClient, TrialError, tune_via_ros

    def tune(graph_node, executor, namespaces):
        client = SwimTrialClient(graph_node, executor, namespaces=namespaces,
                                 timeout=args.timeout, give_up=args.give_up,
                                 objective=objective)
        try:
            client.wait_until_ready()
            _, history, wall = tune_via_ros(client, args.episodes, args.trials, args.repeats,
                                            args.seed, checkpoint=checkpoint)
        except TrialError as exc:   # refused input, or every fish gone for --give-up s
            print(f'aifi {args.command}: {exc}', file=sys.stderr)
            raise SystemExit(1) from None
        if len(namespaces) > 1 or client.interruptions:
            print(f'runs per fish: {dict(client.runs_by_pair)}; '
                  f'{client.interruptions} interrupted run(s) repeated')
        return history, wall

    if not args.fish:
        from aifi_learning.launch_composed import ComposedGraph
        from aifi_sim.sim_node import SimNode
        from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
        with ComposedGraph() as graph:
            graph.add(SimNode, namespace='aifi', parameters={'lockstep': True, 'seed': args.seed})
            graph.add(SwimPatternNode, namespace='aifi')
            return tune(graph.node('policy_gradient_tuner'), graph.executor, ['/aifi'])
    from aifi_learning.launch_composed import ComposedGraph
    from aifi_learning.pair_processes import PairProcesses, pair_namespaces
    namespaces = pair_namespaces(args.fish)
    log_path = (checkpoint.parent if checkpoint else Path('.')) / 'nodes.log'
    log_path.parent.mkdir(parents=True, exist_ok=True)
    print(f'starting {args.fish} pair(s) of sim_node + swim_pattern_node under '
          f'{", ".join(namespaces)} (their output: {log_path})', flush=True)
    with open(log_path, 'a') as output, PairProcesses(namespaces, seed=args.seed, output=output), \
            ComposedGraph() as graph:
        return tune(graph.node('policy_gradient_tuner'), graph.executor, namespaces)


def _learn_swim(args):
    """``aifi learn-swim --objective X`` (and ``learn-sharp-turn``, its sharp_turn alias)."""
    from aifi_learning.swim_learning import learn_swim_pattern, write_swim_outputs
    from aifi_learning.swim_objectives import get_objective
    objective = get_objective(args.objective)
    name = objective.name
    out = Path(args.out if args.out is not None else f'runs/{name}') if args.out != '' else None
    if args.via_ros:
        history, wall = _swim_via_ros(args, out / 'checkpoint_ros.json' if out else None, name)
    else:
        _, history, wall = learn_swim_pattern(
            args.episodes, args.trials, args.repeats, args.seed, workers=args.workers,
            checkpoint=out / 'checkpoint.json' if out else None, objective=name)
    first, last, best = history.payoffs[0], history.payoffs[-1], max(history.payoffs)
    via = 'ros' if args.via_ros else 'in-process'
    ratio = f', {last / first:.2f} x' if first > 0 else ''
    print(f'{len(history.payoffs)} episodes of {name} ({via}) in {wall:.1f} s '
          f'({history.terminated_by}): {objective.format(first)} -> {objective.format(last)} '
          f'(best {objective.format(best)}{ratio})')
    print('learned: ' + ', '.join(f'{n} = {v:.3f}'
                                  for n, v in zip(objective.names, history.thetas[-1])))
    if out:
        written = write_swim_outputs(out, objective, history, wall, via, args.trials, args.repeats)
        print(f'wrote {", ".join(str(p) for p in written)}')
    return 0


def _tune_follow_wall(args):
    """Algorithm 6.1 on the follow-wall gains (beyond the chapter); CSV + PNG + JSON."""
    from aifi_learning.behaviour_tuning import (NAMES, check_counts, tune_follow_wall,
                                                write_outputs)
    check_counts(args.episodes, args.trials, args.repeats, args.workers, args.seed)
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f'--out {args.out} is a file, not a folder')
    result = tune_follow_wall(args.episodes, args.trials, args.repeats, args.seed,
                              workers=args.workers, checkpoint=Path(args.out) / 'checkpoint.json')
    held = result['held_out']
    before, after, gain = held['default']['rms'], held['learned']['rms'], held['rms_gain']
    print(f'{result["episodes"]} episodes in {result["wall_s"]:.1f} s '
          f'({result["terminated_by"]})')
    print(f'held-out RMS error ({held["starts"]} fresh starts): default '
          f'{before["mean"]:.4f} +- {before["std"]:.4f}, learned {after["mean"]:.4f} +- '
          f'{after["std"]:.4f}; gain {gain["mean"]:+.4f} +- {gain["std"]:.4f} '
          f'(better on {gain["improved_starts"]}/{held["starts"]} starts)')
    print('learned: ' + ', '.join(f'{n} = {result["learned"][n]:.4f}' for n in NAMES))
    paths = write_outputs(result, args.out)
    print('wrote ' + ', '.join(str(p) for p in paths))
    return 0


def _add_swim_learning_options(parser):
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--trials', type=int, default=30, help='m (default 30)')
    parser.add_argument('--repeats', type=int, default=3, help='k (default 3)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--workers', type=int, default=None,
                        help='processes (default: every core)')
    parser.add_argument('--out', default=None,
                        help="output folder (default runs/<objective>); its checkpoint.json "
                             "is resumed if present; '' writes nothing")
    parser.add_argument('--via-ros', action='store_true',
                        help='through the node graph: sim_node + swim_pattern_node, tuned by '
                             'the policy_gradient_tuner client (checkpoint: checkpoint_ros.json)')
    parser.add_argument('--fish', type=int, default=0, metavar='N',
                        help='with --via-ros: N pairs as separate processes under /aifi0.. '
                             '(respawned if they die), the runs spread over them (default: '
                             'one pair composed in this process)')
    # policy_gradient_tuner's DEFAULT_TIMEOUT and DEFAULT_GIVE_UP (not imported: it loads rclpy)
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='with --via-ros: wall seconds a step may take before its run '
                             'counts as interrupted and is repeated (default 10)')
    parser.add_argument('--give-up', type=float, default=600.0,
                        help='with --via-ros: wall seconds to wait for a fish that went away '
                             '(default 600)')


def build_parser():
    parser = argparse.ArgumentParser(prog='aifi', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    from aifi_learning import launcher
    launch = sub.add_parser('launch', help='bring up the node graph (sim_node, swim_pattern_node, '
                                           'behaviour_node, planner_node) as processes or '
                                           'composed; Ctrl-C stops it')
    launcher.add_arguments(launch)
    launch.set_defaults(func=launcher.run)
    report = sub.add_parser(
        'report', help='the main job: Algorithm 6.1 on the sharp turn, Q-learning of the '
                       'border task, one recorded lap through the node graph; a report folder')
    report.add_argument('--out', default=None,
                        help='report folder (default: a new runs/report-<UTC time>); give a '
                             "stopped job's folder to resume it")
    report.add_argument('--seed', type=int, default=0)
    report.add_argument('--pg-episodes', type=int, default=50,
                        help='sharp-turn episodes (default 50, the chapter\'s protocol)')
    report.add_argument('--trials', type=int, default=30, help='m (default 30)')
    report.add_argument('--repeats', type=int, default=3, help='k (default 3)')
    report.add_argument('--trips', type=int, default=300, help='border trips (default 300)')
    report.add_argument('--steps', type=int, default=50, help='decisions per trip (default 50)')
    report.add_argument('--lap-duration', type=float, default=110.0,
                        help='simulated s of the final lap (default 110)')
    report.add_argument('--workers', type=int, default=None,
                        help='processes for the sharp turn (default: every core)')
    report.add_argument('--no-record', action='store_true',
                        help='do not record the lap (no rosbag2)')
    report.set_defaults(func=_report)
    pfiles = sub.add_parser('params-files',
                            help="check (or --write) every node's --params-file YAML against "
                                 'its declared parameters')
    pfiles.add_argument('--write', action='store_true', help='regenerate the stale files')
    pfiles.set_defaults(func=_params_files)
    gym_cma = sub.add_parser('gym-cma', add_help=False,
                             help='CMA-ES (the cma package) on the Gymnasium environment '
                                  'aifi/SharpTurn-v0 (aifi gym-cma --help)')
    gym_cma.add_argument('rest', nargs=argparse.REMAINDER)
    gym_cma.set_defaults(func=_gym_cma)
    demo = sub.add_parser('demo', help='swim with a scripted tail beat; write plot + summary')
    demo.add_argument('--duration', type=float, default=20.0, help='simulated seconds (default 20)')
    demo.add_argument('--out', default='runs/demo', help='output folder (default runs/demo)')
    demo.add_argument('--seed', type=int, default=0)
    demo.add_argument('--frequency', type=float, default=1.5, help='tail-beat Hz (default 1.5)')
    demo.add_argument('--bias', type=float, default=0.2,
                      help='tail bias, rad (+ turns right; default 0.2: a circle about 1.4 m across)')
    demo.add_argument('--start', type=float, nargs=4, default=[1.5, 1.7, 0.0, 0.5],
                      metavar=('X', 'Y', 'YAW', 'DEPTH'),
                      help='start pose (default 1.5 1.7 0 0.5: the circle is centred in the tank)')
    demo.add_argument('--tank', default='', help='tank YAML file (default: built-in tank)')
    demo.set_defaults(func=_demo)
    bench = sub.add_parser('bench', help='measure the simulator, the node graph and the '
                                         'learning protocols (a table; JSON on the last line)')
    bench.add_argument('--sim-seconds', type=float, default=60.0,
                       help='simulated s of the core-alone run (default 60)')
    bench.add_argument('--graph-seconds', type=float, default=120.0,
                       help='simulated s of each graph run (default 120: the steady state; '
                            'the first seconds after bring-up run slower)')
    bench.add_argument('--repeats', type=int, default=3,
                       help='runs per speed figure; the median is reported (default 3)')
    bench.add_argument('--full', action='store_true',
                       help='also the sharp-turn protocol through ROS (learn-sharp-turn '
                            '--via-ros: about 5 minutes more)')
    bench.add_argument('--no-learning', action='store_true',
                       help='skip the in-process learning runs (Q-learning 300 trips, the '
                            'sharp-turn protocol)')
    bench.set_defaults(func=_bench)
    explore = sub.add_parser('explore-sharp-turn',
                             help='random search of the sharp-turn ranges (in-process)')
    explore.add_argument('--samples', type=int, default=1500)
    explore.add_argument('--seed', type=int, default=0)
    explore.set_defaults(func=_explore)
    learn = sub.add_parser('learn-border',
                           help='the q_learning_trainer: Q-learning of the tank border '
                                'exploration, Figures 6.5 and 6.6 (in-process or --via-ros)')
    learn.add_argument('--trips', type=int, default=300, help='trips (default 300)')
    learn.add_argument('--steps', type=int, default=50, help='decisions per trip (default 50)')
    learn.add_argument('--seed', type=int, default=0)
    learn.add_argument('--starts', choices=('continue', 'random'), default='continue',
                       help='continue: each trip where the last ended, the first in open water '
                            '(default); random: a fresh open-water start every trip')
    learn.add_argument('--initial-q', type=float, default=None, metavar='Q',
                       help='initial Q-values (default 0: a planner that knows nothing; '
                            '1.4286 = 1 / (1 - gamma) starts it optimistic)')
    learn.add_argument('--out', default='runs/border',
                       help='output folder; its checkpoint.json is resumed if present')
    learn.add_argument('--tank', default='', help='tank YAML file (default: built-in tank)')
    learn.add_argument('--via-ros', action='store_true',
                       help='learn through ROS: sim_node, swim_pattern_node, behaviour_node and '
                            'planner_node composed in this process (aifi_learning.border_ros)')
    learn.set_defaults(func=_learn_border)
    lap = sub.add_parser('lap', help='one lap of the tank with a learned Q-table (Figure 6.7)')
    lap.add_argument('--q-table', default='', help='Q-table (default: the shipped one)')
    lap.add_argument('--tank', default='', help='tank YAML (default: the tank with a post)')
    lap.add_argument('--start', type=float, nargs=4, default=[1.5, 1.0, -1.2, 0.5],
                     metavar=('X', 'Y', 'YAW', 'DEPTH'), help='start pose (default: open water)')
    lap.add_argument('--duration', type=float, default=110.0, help='simulated s (default 110)')
    lap.add_argument('--seed', type=int, default=3)
    lap.add_argument('--via-ros', action='store_true', help='through the four-node graph')
    lap.add_argument('--out', default='runs/lap', help='output folder (default runs/lap)')
    lap.set_defaults(func=_lap)
    from aifi_learning.swim_objectives import OBJECTIVES
    sharp = sub.add_parser('learn-sharp-turn',
                           help="Algorithm 6.1 on the sharp turn, the chapter's protocol "
                                '(learn-swim --objective sharp_turn)')
    sharp.set_defaults(func=_learn_swim, objective='sharp_turn')
    swim = sub.add_parser('learn-swim',
                          help='Algorithm 6.1 on a swim pattern: --objective sharp_turn (the '
                               "chapter's), cruise_speed or efficiency")
    swim.add_argument('--objective', choices=list(OBJECTIVES), default='sharp_turn',
                      help='what is learned and how it is paid: sharp_turn (the final '
                           'turning angle, compass), cruise_speed (steady speed, overhead '
                           'camera) or efficiency (speed per watt, servo currents); default '
                           'sharp_turn')
    swim.set_defaults(func=_learn_swim)
    for learn_parser in (sharp, swim):
        _add_swim_learning_options(learn_parser)
    tune = sub.add_parser('tune-follow-wall',
                          help='Algorithm 6.1 on the follow-wall gains, beyond the chapter '
                               '(in-process)')
    tune.add_argument('--episodes', type=int, default=25)
    tune.add_argument('--trials', type=int, default=30, help='m (default 30)')
    tune.add_argument('--repeats', type=int, default=3, help='k (default 3)')
    tune.add_argument('--seed', type=int, default=0)
    tune.add_argument('--workers', type=int, default=None, help='processes (default: every core)')
    tune.add_argument('--out', default='runs/follow_wall_tuning',
                      help='output folder; its checkpoint.json is resumed if present')
    tune.set_defaults(func=_tune_follow_wall)
    return parser


def main(argv=None):
    confine_dds()
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['gym-cma']:  # its own parser, --help included
        from aifi_learning import gym_cma
        return gym_cma.main(argv[1:])
    args = build_parser().parse_args(argv)
    if getattr(args, 'duration', 1.0) <= 0:
        print('aifi: --duration must be positive', file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        # Bad input (a corrupt checkpoint or table, a bad tank file, ...): say what and where,
        # change nothing, and leave the user's files as they are.
        print(f'aifi {args.command}: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
