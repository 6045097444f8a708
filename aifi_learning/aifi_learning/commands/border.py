"""``aifi learn-border`` (the q_learning_trainer: Algorithm 6.2 on the tank border
exploration, Figures 6.5 and 6.6) and ``aifi lap`` (one lap with a learned table,
Figure 6.7)."""

from pathlib import Path

from aifi_learning.commands import (add_command, add_seed_option, add_swim_from_option,
                                    add_tank_option, config_overrides, positive_number,
                                    positive_whole_number, resume_from, seed_number)


def learn_border(args):
    from aifi_cognitive.events import LEVEL_STATE_NAMES
    from aifi_msgs_py.enums import LevelAction
    from aifi_learning.experiments.training.border_learning import (BorderLearningConfig,
                                                                    BorderTrainer, rms_ratio,
                                                                    write_border_figures)
    trainer_class = BorderTrainer
    from aifi_sim.tank import resolve_tank_file
    optional = {'initial_q': args.initial_q} if args.initial_q is not None else {}
    optional['alpha_schedule'] = args.alpha_schedule
    tank_file = str(resolve_tank_file(args.tank)) if args.tank else ''
    config = BorderLearningConfig(trips=args.trips, seed=args.seed, steps=args.steps,
                                  starts=args.starts, tank_file=tank_file, **optional)
    out = Path(args.out)
    if args.via_ros:  # the same learning and outputs over the composed node graph
        from aifi_learning.ros_clients.border_trainer import RosBorderTrainer
        trainer_class = RosBorderTrainer
    trainer = trainer_class(config, out)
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


def _graph_lap(args):
    """The lap's graph runner with ``--via-ros``, else None (in-process); rclpy is imported
    only for a run through the graph."""
    if not args.via_ros:
        return None
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    return lap_via_ros


def _graph_school(args):
    """The school's graph runner with ``--via-ros``, else None (in-process), as
    :func:`_graph_lap`."""
    if not args.via_ros:
        return None
    from aifi_learning.ros_clients.graph_runs import school_via_ros
    return school_via_ros


def lap(args):
    from aifi_learning.experiments.scoring.lap import (OBSTACLE_TANK, learned_turn, run_lap,
                                                       write_lap)
    from aifi_sim.tank import load_tank, resolve_tank_file
    tank_file = str(resolve_tank_file(args.tank)) if args.tank else None
    turn = learned_turn(args.swim_from) if args.swim_from else {}
    result = run_lap(args.q_table or None, tank_file, tuple(args.start), args.duration,
                     args.seed, graph_lap=_graph_lap(args), swim_parameters=turn)
    png = write_lap(result, load_tank(tank_file or str(OBSTACLE_TANK)), args.out)
    found = 'not found' if result.wall_found_s is None else f'found after {result.wall_found_s:.1f} s'
    laps = 'no full lap' if result.lap_s is None else f'one lap in {result.lap_s:.1f} s'
    print(f'{result.via}: wall {found}, {laps} (the real Aifi: 105 s), {result.bumps} bumps, '
          f'RMS {result.rms_position:.3f} m + {result.rms_heading:.3f} rad, '
          f'{result.wall_s:.1f} s wall time')
    print(f'wrote {png}, figure_6_7_lap.csv and lap.json in {args.out}')
    return 0


def lap_seeds(args):
    import json
    import shlex
    import sys
    from aifi_msgs_py.files import atomic_write
    from aifi_learning.experiments.recorded_paths import recorded_path
    from aifi_learning.experiments.scoring.lap import (OBSTACLE_TANK, SHIPPED_TABLE,
                                                       laps_over_seeds, learned_turn)
    from aifi_sim.tank import load_tank, resolve_tank_file
    first, count = args.seeds
    if count < 1:
        raise ValueError(f'--seeds {first} {count}: the count must be at least 1')
    tank_file = str(resolve_tank_file(args.tank)) if args.tank else str(OBSTACLE_TANK)
    load_tank(tank_file)                       # refused here, naming the file, if bad
    turn = learned_turn(args.swim_from) if args.swim_from else {}
    runs = laps_over_seeds(range(first, first + count), args.q_table or None, tank_file,
                           tuple(args.start), args.duration, turn, graph_lap=_graph_lap(args))
    for run in runs:
        kinds = run['bump_kinds']
        lap = 'no lap' if run['lap_s'] is None else f'lap {run["lap_s"]:.1f} s'
        print(f'seed {run["seed"]:>4}: {run["bumps"]} bumps (wall {kinds["wall"]}, obstacle '
              f'{kinds["obstacle"]}), {lap}')
    bumped = sum(1 for run in runs if run['bumps'])
    print(f'{bumped} of {len(runs)} laps bump')
    summary = {'command': shlex.join(['aifi'] + sys.argv[1:]) if sys.argv[1:2] == ['lap-seeds']
               else 'aifi lap-seeds',
               'q_table': recorded_path(args.q_table or SHIPPED_TABLE),
               'tank': recorded_path(tank_file),
               'start': list(args.start), 'duration': args.duration,
               'via': 'ros' if args.via_ros else 'in-process',
               'swim_from': recorded_path(args.swim_from or None), 'swim_parameters': turn,
               'runs': runs, 'bumped': bumped, 'total': len(runs)}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / 'lap_seeds.json', json.dumps(summary, indent=1) + '\n')
    print(f'wrote lap_seeds.json in {out}')
    return 0


def _add_lap_options(parser):
    """The options of a lap, shared by ``aifi lap`` and ``aifi lap-seeds``."""
    from aifi_learning.experiments.scoring.lap import DEFAULT_START
    parser.add_argument('--q-table', default='', metavar='FILE',
                        help='Q-table (default: the shipped one, '
                             'aifi_cognitive/aifi_cognitive/data/border_q_table.json)')
    add_tank_option(parser, default_help='border_obstacle, the tank with a post')
    parser.add_argument('--start', type=float, nargs=4, default=list(DEFAULT_START),
                        metavar=('X', 'Y', 'YAW', 'DEPTH'),
                        help='start pose, m m rad m (open water)')
    parser.add_argument('--duration', type=positive_number, default=110.0,
                        help='simulated seconds a lap')
    parser.add_argument('--via-ros', action='store_true', help='through the four-node graph')
    add_swim_from_option(parser)


def learn_vertical(args):
    from aifi_learning.experiments.training.vertical_learning import (VerticalLearningConfig,
                                                                      learn_vertical as learn)
    from aifi_learning.plots.vertical import vertical_figure
    from aifi_sim.tank import load_tank
    config = VerticalLearningConfig(trips=args.trips, seed=args.seed, eval_trips=args.eval_trips)
    out = Path(args.out)
    if args.seeds:
        from aifi_learning.experiments.training.vertical_learning import (
            learn_vertical_seeds, vertical_seeds_table)
        print(vertical_seeds_table(learn_vertical_seeds(config, args.seeds, out, args.workers)),
              end='')
        print(f'wrote vertical_seeds.json and a folder seed-N for each seed in {out}')
        return 0
    summary, trips, deployed, control = learn(config, out)
    png = vertical_figure(summary, trips, deployed, control, load_tank(config.tank_file),
                          out / 'vertical_learning.png', out / 'vertical_learning.csv')
    print(f'{"greedy action after":>24}: RISE HOLD SINK  (-: never met)')
    for situation, by_previous in summary['greedy'].items():
        print(f'{situation:>24}: ' + ' '.join(f'{by_previous[a] or "-":<4}'
                                             for a in ('RISE', 'HOLD', 'SINK')))
    for name, scores in (('learned, greedy', summary['deployed']),
                         ('control, HOLD always', summary['hold_control'])):
        print(f'{name:>22}: mean strikes {scores["mean_strikes"]:.1f}, mean return '
              f'{scores["mean_return"]:.1f} over {config.eval_trips} trips')
    print(f'wrote {summary["q_table"]}, vertical.json, {png.name} and vertical_learning.csv in {out}')
    return 0


def evaluate(args):
    import shlex
    import sys
    from aifi_learning.experiments.scoring.tank_matrix import (evaluate as run, table,
                                                               write_evaluation)
    from aifi_sim.config import SensorConfig
    from aifi_learning.experiments.scoring.lap import learned_turn
    sensors = config_overrides(SensorConfig, args.sensor, '--sensor')
    behaviour = _behaviour_overrides(args.behaviour)
    turn = learned_turn(args.swim_from) if args.swim_from else {}   # refused here if bad
    if args.via_ros:
        from aifi_learning.launch.domains import check_side_by_side
        check_side_by_side(args.workers)
    if args.fish > 1:
        return _evaluate_school(args, sensors, turn, behaviour)
    if args.levels:
        raise ValueError('--levels gives each of several fish a depth level of its own; it '
                         'needs --fish N > 1')
    runs = run(args.tanks or None, args.q_table or None, args.starts,
               graph_lap=_graph_lap(args), laps=args.laps, sensors=sensors,
               swim_parameters=turn, seeds=args.seeds or [args.seed], workers=args.workers,
               behaviour=behaviour)
    command = 'aifi ' + ' '.join(shlex.quote(a) for a in sys.argv[1:]) \
        if sys.argv[1:2] == ['evaluate'] else 'aifi evaluate'
    summary, png = write_evaluation(runs, args.out, args.tanks or None,
                                    'ros' if args.via_ros else 'in-process', command, sensors,
                                    args.swim_from or None, turn, behaviour)
    print('\n'.join(table(summary)))
    print(f'wrote evaluation.json, evaluation.csv, evaluation.md and {png.name} in {args.out}')
    return 0 if summary['passed'] == summary['total'] else 1


def _behaviour_overrides(texts):
    """``--behaviour group.name=value`` texts as ``{'group.name': value}``, each checked as
    ``--sensor`` is (:func:`~aifi_learning.commands.config_overrides`, by its group's
    class) and as the lap takes them (:func:`~aifi_learning.experiments.scoring.lap.
    behaviour_settings`), before anything runs; a ``ValueError`` naming what was wrong."""
    from aifi_behaviours.params import PARAMETER_GROUPS
    from aifi_learning.experiments.scoring.lap import behaviour_settings
    out = {}
    for text in texts:
        key, sep, value = text.partition('=')
        group, _, name = key.partition('.')
        if not sep or group not in PARAMETER_GROUPS:
            raise ValueError(f'a --behaviour override is group.name=value with a group of '
                             f'{", ".join(PARAMETER_GROUPS)}, not {text!r}')
        for field, number in config_overrides(PARAMETER_GROUPS[group], [f'{name}={value}'],
                                              '--behaviour').items():
            out[f'{group}.{field}'] = number
    return behaviour_settings(out)[1]


def learning_criterion(args):
    from aifi_learning.experiments.training.learning_criterion import criterion_figure, measure
    summary = measure(args.seeds, args.out, trips=args.trips, workers=args.workers)
    png = criterion_figure(summary, Path(args.out) / 'criterion.png')
    for name, part in summary['criterion'].items():
        if 'bound' in part:
            print(f'{name:>13}: {part["mean"]:.3f} ± {part["sd"]:.3f} (at most {part["bound"]}) '
                  f'{"met" if part["met"] else "NOT met"}'
                  f'{"" if part["met_every_seed"] else " (not on every seed)"}')
    print(f'wrote criterion.json and {png.name} in {args.out}')
    return 0 if summary['met'] else 1


def _evaluate_school(args, sensors, turn, behaviour=None):
    from aifi_learning.experiments.scoring.school import run_schools
    from aifi_learning.experiments.scoring.school_tables import table, write_school
    from aifi_learning.experiments.scoring.tank_matrix import tank_files
    runs = run_schools(tank_files(args.tanks or None), args.fish, args.duration,
                       args.seeds or [args.seed], workers=args.workers,
                       q_table=args.q_table or None, graph_school=_graph_school(args),
                       sensors=sensors, levels=args.levels, swim_parameters=turn,
                       behaviour=behaviour)
    summary = write_school(runs, args.out, 'ros' if args.via_ros else 'in-process', sensors,
                           args.swim_from or None, turn, behaviour)
    print('\n'.join(table(summary)))
    print(f'wrote school.json and school.md in {args.out}')
    return 0 if summary['fish_bumps'] == 0 else 1


def add_commands(subparsers):
    for add in (_add_learn_border, _add_learning_criterion, _add_evaluate, _add_learn_vertical,
                _add_lap, _add_lap_seeds):
        add(subparsers)


def _add_learn_border(subparsers):
    learn = add_command(subparsers, 'learn-border',
                        'the q_learning_trainer: Q-learning of the tank border exploration, '
                        'Figures 6.5 and 6.6 (in-process or --via-ros)', learn_border,
                        resume_from(lambda args: args.out))
    learn.add_argument('--trips', type=int, default=300, help='learning trips')
    learn.add_argument('--steps', type=int, default=50, help='planner decisions per trip')
    add_seed_option(learn, what='the starts, the exploration and the simulator')
    learn.add_argument('--starts', choices=('continue', 'random'), default='continue',
                       help='continue: each trip where the last ended, the first in open '
                            'water; random: a fresh open-water start every trip')
    learn.add_argument('--initial-q', type=float, default=0.0, metavar='Q',
                       help='initial Q-values (default: 0, a planner that knows nothing; '
                            '1 / (1 - gamma) = 1.43, the largest discounted return, starts '
                            'optimistic)')
    learn.add_argument('--alpha-schedule', choices=('visits', 'constant'), default='visits',
                       help="visits: each entry's alpha falls as 1/n after its first update "
                            '(0.5), so the table settles; constant: 0.5 always, equation 6.15 '
                            'as written, which keeps swinging between actions')
    learn.add_argument('--out', default='runs/border',
                       help='output folder; its checkpoint.json is resumed if present')
    add_tank_option(learn)
    learn.add_argument('--via-ros', action='store_true',
                       help='learn through ROS: sim_node, swim_pattern_node, behaviour_node and '
                            'planner_node composed in this process')


def _add_learning_criterion(subparsers):
    crit = add_command(subparsers, 'learning-criterion',
                       "the border task's learning criterion over several seeds: Q-learning "
                       'against a zero table that never learns and a uniformly random planner '
                       '(same trips and seeds); exits 1 unless met', learning_criterion,
                       resume_from(lambda args: args.out))
    crit.add_argument('--seeds', type=seed_number, nargs='+', default=[0, 1, 2, 3, 4],
                      help='the seeds, each one run of every planner')
    crit.add_argument('--trips', type=int, default=300, help='trips of each run (at least 100)')
    crit.add_argument('--workers', type=int, default=None,
                      help='worker processes (default: one per core)')
    crit.add_argument('--out', default='runs/criterion',
                      help='output folder; each run checkpoints in it and resumes')


def _add_evaluate(subparsers):
    ev = add_command(subparsers, 'evaluate',
                     'a deployed planner over a folder of tank files, several starts each '
                     '(in-process or --via-ros): wall found, lap time, bumps, RMS error, '
                     'closest approach; exits 1 unless every run laps without a bump', evaluate)
    ev.add_argument('--tanks', default='', metavar='FOLDER',
                    help="folder of tank files (default: the shipped matrix, "
                         "aifi_sim/aifi_sim/tanks/matrix)")
    ev.add_argument('--q-table', default='', help='Q-table (default: the shipped border table)')
    ev.add_argument('--starts', type=int, default=2, choices=range(1, 5),
                    help='starts in each tank')
    ev.add_argument('--laps', type=positive_number, default=2.0,
                    help="each run's length, in laps of its tank at 0.25 m/s (plus 40 s)")
    add_seed_option(ev, default=3, what='the simulator')
    ev.add_argument('--seeds', type=seed_number, nargs='+', default=None, metavar='SEED',
                    help='several seeds of the simulator instead of --seed: every run once per '
                         'seed, and the table counts per tank the runs that failed (with '
                         '--fish N, the fish-to-fish bumps); each run is one draw (default: '
                         'none, --seed alone)')
    ev.add_argument('--via-ros', action='store_true',
                    help='through the node graph (lockstep, one executor) instead of in-process')
    ev.add_argument('--fish', type=positive_whole_number, default=1,
                    help='fish in each tank; more than 1 runs them together (in-process, or '
                         'through the node graph with --via-ros) for --duration s and scores the '
                         'fish-to-fish bumps, by how the fish met (exit 1 if any)')
    ev.add_argument('--levels', action='store_true',
                    help='with --fish N: each fish on a depth level of its own, far enough '
                         'apart that fish pass over one another (each planner_node\'s '
                         'task.desired_depth; refused if the tank is too shallow for N)')
    ev.add_argument('--duration', type=positive_number, default=300.0,
                    help='simulated s of each run with --fish N > 1')
    ev.add_argument('--sensor', action='append', default=[], metavar='NAME=VALUE',
                    help="a simulator sensor setting for every run (sim_node's sensors.NAME), "
                         'e.g. ir_field_of_view=0.9 to ask how much the IR cone decides; '
                         'repeatable (default: none, the simulator\'s own)')
    ev.add_argument('--behaviour', action='append', default=[], metavar='GROUP.NAME=VALUE',
                    help="a behaviour_node coordination parameter for every fish of every run, "
                         'e.g. follow_wall.bearing_window=10 with --sensor compass_bias=0.3; '
                         "repeatable (default: none, behaviour_node's own; not the task's "
                         'appointed distance or depth, which planner_node sets)')
    add_swim_from_option(ev, who='every fish swims')
    ev.add_argument('--workers', type=positive_whole_number, default=1,
                    help='runs (or schools) on this many processes, the same runs run for '
                         'run; with --via-ros, this many graphs at once, each on a ROS domain '
                         'of its own')
    ev.add_argument('--out', default='runs/evaluation', help='output folder')


def _add_learn_vertical(subparsers):
    vertical = add_command(subparsers, 'learn-vertical',
                           "Q-learning of the vertical MDP on the submerged-obstacle task "
                           "(the submerged_step tank), the level MDP deployed beside it "
                           "(in-process; planner_node's vertical.mode learns the same "
                           "through the graph)", learn_vertical)
    vertical.add_argument('--trips', type=int, default=60, help='learning trips (40 s each)')
    vertical.add_argument('--eval-trips', type=int, default=5,
                          help='greedy trips of the learned table and of the HOLD control')
    add_seed_option(vertical, what='the exploration and the simulator')
    vertical.add_argument('--seeds', type=seed_number, nargs='+', default=None, metavar='SEED',
                          help='learn once per seed instead (each in OUT/seed-N) and count the '
                               "seeds whose table beats keep-level alone (vertical_seeds.json); "
                               'default: --seed alone')
    vertical.add_argument('--workers', type=int, default=None,
                          help='processes for --seeds (default: every core)')
    vertical.add_argument('--out', default='runs/vertical', help='output folder')


def _add_lap(subparsers):
    parser = add_command(subparsers, 'lap',
                         'one lap of the tank with a learned Q-table (Figure 6.7)', lap)
    _add_lap_options(parser)
    add_seed_option(parser, default=3, what="the simulator's noise and the wander behaviour")
    parser.add_argument('--out', default='runs/lap', help='output folder')


def _add_lap_seeds(subparsers):
    seeds = add_command(subparsers, 'lap-seeds',
                        'the lap of aifi lap over many seeds: how often it bumps', lap_seeds)
    _add_lap_options(seeds)
    seeds.add_argument('--seeds', type=seed_number, nargs=2, default=[0, 20],
                       metavar=('FIRST', 'COUNT'),
                       help='seeds FIRST, FIRST + 1, ... (COUNT of them)')
    seeds.add_argument('--out', default='runs/lap_seeds', help='output folder')
