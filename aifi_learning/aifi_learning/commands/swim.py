"""``aifi learn-swim`` / ``learn-sharp-turn`` (Algorithm 6.1 on a swim pattern),
``aifi explore-sharp-turn`` (a random search of its ranges) and ``aifi demo``
(a scripted tail beat through ``sim_node``)."""

import os
import sys
from pathlib import Path

from aifi_learning.commands import (add_command, add_seed_option, add_tank_option,
                                    positive_number, resume_from)


def _out_folder(args):
    """The output folder of a swim learning: --out, else runs/<objective>; '' none."""
    if args.out == '':
        return None
    return Path(args.out if args.out is not None else f'runs/{args.objective}')


def _swim_via_ros(args, checkpoint, objective):
    """The learning as a ROS client: sim_node + swim_pattern_node composed in this process
    (default), or ``--fish N`` pairs as separate processes (respawned if they die)."""
    from aifi_learning.launch.composed_graph import ComposedGraph
    from aifi_learning.launch.domains import own_domain
    from aifi_learning.ros_clients.policy_gradient_tuner import tune_via_ros
    from aifi_learning.ros_clients.swim_trial_client import SwimTrialClient, TrialError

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
        from aifi_sim.sim_node import SimNode
        from aifi_swim_patterns.swim_pattern_node import SwimPatternNode
        with own_domain() as domain, ComposedGraph(domain_id=domain) as graph:
            graph.add(SimNode, namespace='aifi', parameters={'lockstep': True, 'seed': args.seed})
            graph.add(SwimPatternNode, namespace='aifi')
            return tune(graph.node('policy_gradient_tuner'), graph.executor, ['/aifi'])
    from aifi_learning.ros_clients.pair_processes import PairProcesses, pair_namespaces
    namespaces = pair_namespaces(args.fish)
    log_path = (checkpoint.parent if checkpoint else Path('.')) / 'nodes.log'
    log_path.parent.mkdir(parents=True, exist_ok=True)
    print(f'starting {args.fish} pair(s) of sim_node + swim_pattern_node under '
          f'{", ".join(namespaces)} (their output: {log_path})', flush=True)
    with own_domain() as domain, open(log_path, 'a') as output, \
            PairProcesses(namespaces, seed=args.seed, output=output,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain))), \
            ComposedGraph(domain_id=domain) as graph:
        return tune(graph.node('policy_gradient_tuner'), graph.executor, namespaces)


def learn_swim(args):
    """``aifi learn-swim --objective X`` (and ``learn-sharp-turn``, its sharp_turn alias)."""
    from aifi_learning.experiments.training.swim_learning import (check_theta, format_wave,
                                                                  learn_swim_pattern,
                                                                  learned_wave_physics,
                                                                  write_swim_outputs)
    from aifi_learning.experiments.training.swim_objectives import get_objective
    objective = get_objective(args.objective)
    name = objective.name
    out = _out_folder(args)
    theta0 = getattr(args, 'theta0', None)
    if theta0 is not None:
        if args.via_ros:
            print(f'aifi {args.command}: --theta0 is for the in-process learning only',
                  file=sys.stderr)
            return 2
        try:
            theta0 = check_theta(objective, theta0)
        except ValueError as exc:
            print(f'aifi {args.command}: --theta0: {exc}', file=sys.stderr)
            return 2
    if args.via_ros:
        history, wall = _swim_via_ros(args, out / 'checkpoint_ros.json' if out else None, name)
    else:
        _, history, wall = learn_swim_pattern(
            args.episodes, args.trials, args.repeats, args.seed, workers=args.workers,
            checkpoint=out / 'checkpoint.json' if out else None, objective=name,
            theta0=theta0)
    first, last, best = history.payoffs[0], history.payoffs[-1], max(history.payoffs)
    via = 'ros' if args.via_ros else 'in-process'
    ratio = f', {last / first:.2f} x' if first > 0 else ''
    print(f'{len(history.payoffs)} episodes of {name} ({via}) in {wall:.1f} s '
          f'({history.terminated_by}): {objective.format(first)} -> {objective.format(last)} '
          f'(best {objective.format(best)}{ratio})')
    print('learned: ' + ', '.join(f'{n} = {v:.3f}'
                                  for n, v in zip(objective.names, history.thetas[-1])))
    physics = learned_wave_physics(objective, history)
    if physics is not None:   # a cruise wave: how fish-like, as aifi physics measures it
        for which in ('start', 'learned'):
            print(f'{which} wave: {format_wave(physics[which])}')
    if out:
        written = write_swim_outputs(out, objective, history, wall, via, args.trials,
                                     args.repeats, physics=physics, seed=args.seed)
        print(f'wrote {", ".join(str(p) for p in written)}')
    return 0


def _add_swim_learning_options(parser):
    parser.add_argument('--episodes', type=int, default=50,
                        help='episodes of Algorithm 6.1 (T_E)')
    parser.add_argument('--trials', type=int, default=30, help='m, trial policies an episode')
    parser.add_argument('--repeats', type=int, default=3, help='k, runs of each trial')
    add_seed_option(parser, what='the perturbations and the runs (run j gets seed*1000003+j)')
    parser.add_argument('--workers', type=int, default=None,
                        help='processes for the runs (default: every core)')
    parser.add_argument('--out', default=None,
                        help="output folder (default runs/<objective>); its checkpoint.json "
                             "is resumed if present; '' writes nothing")
    parser.add_argument('--via-ros', action='store_true',
                        help='through the node graph: sim_node + swim_pattern_node, tuned by '
                             'the policy_gradient_tuner client (checkpoint: checkpoint_ros.json)')
    parser.add_argument('--fish', type=int, default=0, metavar='N',
                        help='with --via-ros: N pairs as separate processes under /aifi0.. '
                             '(respawned if they die), the runs spread over them (default 0: '
                             'one pair composed in this process)')
    # policy_gradient_tuner's DEFAULT_TIMEOUT and DEFAULT_GIVE_UP (not imported: it loads rclpy)
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='with --via-ros: wall seconds a step may take before its run '
                             'counts as interrupted and is repeated')
    parser.add_argument('--give-up', type=float, default=600.0,
                        help='with --via-ros: wall seconds to wait for a fish that went away')


def explore_sharp_turn(args):
    from aifi_learning.experiments.training.sharp_turn_search import random_search_sharp_turn
    default, best, params = random_search_sharp_turn(args.samples, args.seed)
    print(f'hand-tuned {default:.1f} deg; best of {args.samples} random settings '
          f'{best:.1f} deg ({best / default:.2f} x): {params}')
    return 0


def demo(args):
    """A scripted tail beat through ``sim_node`` (composed, lockstep): plot + summary."""
    from aifi_learning.experiments.recorded_paths import recorded_path
    from aifi_learning.launch.composed_graph import run_tail_beat
    from aifi_learning.plots import swim_summary
    from aifi_sim.tank import load_tank, resolve_tank_file

    tank = load_tank(args.tank or None)
    tank_file = str(resolve_tank_file(args.tank)) if args.tank else ''
    beat = {'frequency': args.frequency, 'bias': args.bias}
    print(f'aifi demo: {args.duration:g} s of simulated swimming (seed {args.seed}, '
          f'{args.frequency:g} Hz tail beat, bias {args.bias:g} rad) in {tank.source}', flush=True)
    odometry, wall = run_tail_beat(args.duration, seed=args.seed, beat=beat,
                                   tank_file=tank_file, start_pose=args.start)
    summary = swim_summary.summarise(odometry)
    summary.update({'wall_s': wall, 'real_time_factor': args.duration / wall, 'seed': args.seed,
                    'tail_beat': beat, 'tank': recorded_path(tank.source)})
    out = Path(args.out)
    png = swim_summary.plot_trajectory(odometry, out / 'trajectory.png', tank=tank,
                                       title=f'Aifi, {args.frequency:g} Hz tail beat, '
                                             f'{args.duration:g} s')
    swim_summary.write_summary(summary, out / 'summary.json')
    print(f'distance {summary["distance_m"]:.2f} m, speed {summary["speed_bl_s"]:.2f} BL/s, '
          f'heading change {summary["heading_change_deg"]:+.1f} deg, '
          f'{summary["real_time_factor"]:.0f}x real time')
    print(f'wrote {png} and {out / "summary.json"}')
    return 0


def add_commands(subparsers):
    from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
    resumable = resume_from(_out_folder)
    sharp = add_command(subparsers, 'learn-sharp-turn',
                        "Algorithm 6.1 on the sharp turn, the chapter's protocol "
                        '(learn-swim --objective sharp_turn)', learn_swim, resumable)
    sharp.set_defaults(objective='sharp_turn')
    swim = add_command(subparsers, 'learn-swim',
                       'Algorithm 6.1 on a swim pattern: --objective sharp_turn (the '
                       "chapter's), cruise_speed or efficiency", learn_swim, resumable)
    swim.add_argument('--objective', choices=list(OBJECTIVES), default='sharp_turn',
                      help='what is learned and how it is paid: sharp_turn (the final '
                           'turning angle, compass), cruise_speed (steady speed, overhead '
                           'camera) or efficiency (speed per watt, servo currents)')
    for parser in (sharp, swim):
        _add_swim_learning_options(parser)
    swim.add_argument('--theta0', type=float, nargs='+', default=None, metavar='V',
                      help="in-process: start from these values of the objective's "
                           'parameters, in order (cruise: frequency c1 c2 wave_number; '
                           'default: the hand-tuned ones)')
    explore = add_command(subparsers, 'explore-sharp-turn',
                          'random search of the sharp-turn ranges (in-process)',
                          explore_sharp_turn)
    explore.add_argument('--samples', type=int, default=1500,
                         help='random settings of the eight sharp_turn.* parameters to try')
    add_seed_option(explore, what='the random settings')
    parser = add_command(subparsers, 'demo',
                         'swim with a scripted tail beat through sim_node; write plot + summary',
                         demo)
    parser.add_argument('--duration', type=positive_number, default=20.0,
                        help='simulated seconds')
    parser.add_argument('--out', default='runs/demo', help='output folder')
    add_seed_option(parser, what="the simulator's noise")
    parser.add_argument('--frequency', type=float, default=1.5, help='tail-beat frequency (Hz)')
    parser.add_argument('--bias', type=float, default=0.2,
                        help='tail bias, rad (+ turns right; 0.2: a circle about 1.4 m across)')
    parser.add_argument('--start', type=float, nargs=4, default=[1.5, 1.7, 0.0, 0.5],
                        metavar=('X', 'Y', 'YAW', 'DEPTH'),
                        help='start pose, m m rad m (1.5 1.7 0 0.5 centres the circle in the '
                             'default tank)')
    add_tank_option(parser)
