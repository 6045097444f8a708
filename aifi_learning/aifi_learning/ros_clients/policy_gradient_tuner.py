"""policy_gradient_tuner: Algorithm 6.1 as a ROS client of the swim-pattern layer.

What it learns is an objective of :mod:`aifi_learning.experiments.training.swim_objectives`
(``objective``: ``sharp_turn``, the chapter's experiment and the default;
``cruise_speed``; ``efficiency``); each trial run goes through the standard
interfaces only, as a person with ``ros2 param`` and ``ros2 service`` would do
it (:mod:`aifi_learning.ros_clients.swim_trial_client` has the protocol, and
what happens when a fish goes away mid-run).

The ``policy_gradient_tuner`` executable (:func:`main`, ``--objective``) and
``aifi learn-swim --via-ros --objective ...`` checkpoint after every episode
with :mod:`aifi_learning.experiments.training.swim_learning`'s checkpoint, and resume it.
"""

from aifi_learning.experiments.training.swim_objectives import DEFAULT_OBJECTIVE
from aifi_learning.ros_clients.swim_trial_client import (DEFAULT_GIVE_UP, DEFAULT_TIMEOUT,
                                                         SwimTrialClient, TrialError)


def tune_via_ros(client, episodes=50, trials=30, repeats=3, seed=0, log=print, checkpoint=None,
                 on_episode=None):
    """Algorithm 6.1 over ``client`` (a :class:`SwimTrialClient`) on its objective: the
    in-process learning
    (:func:`~aifi_learning.experiments.training.swim_learning.learn_swim_pattern`) with the
    client as its evaluator, so the same checkpoint is written after every episode and
    resumed. Returns (learner, history, wall seconds)."""
    from aifi_learning.experiments.training.swim_learning import learn_swim_pattern
    client.next_seed = seed * 1_000_003
    return learn_swim_pattern(episodes, trials, repeats, seed, log=log, checkpoint=checkpoint,
                              on_episode=on_episode, evaluator=client,
                              objective=client.objective)


def _add_tuner_options(parser):
    """The options the executable and ``aifi learn-sharp-turn --via-ros`` share."""
    parser.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT,
                        help='wall seconds a step may take before its run counts as '
                             f'interrupted (default {DEFAULT_TIMEOUT:g})')
    parser.add_argument('--give-up', type=float, default=DEFAULT_GIVE_UP,
                        help='wall seconds to wait for a pair that went away before giving '
                             f'up (default {DEFAULT_GIVE_UP:g})')


def main(argv=None):
    """The ``policy_gradient_tuner`` executable: tune the fish under ``--namespace``."""
    import argparse
    import json
    import sys
    from pathlib import Path

    import rclpy
    from aifi_msgs_py.env import confine_dds
    from aifi_msgs_py.files import atomic_write
    from aifi_msgs_py.ros.runtime import make_executor
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    from aifi_learning.experiments.training.swim_learning import load_checkpoint
    from aifi_learning.experiments.training.swim_objectives import OBJECTIVES

    argv = list(sys.argv if argv is None else argv)
    ours = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    parser = argparse.ArgumentParser(
        prog='policy_gradient_tuner', description=__doc__.split('\n')[0],
        epilog='Several fish: --namespace /aifi0 --namespace /aifi1 (each pair with its own '
               '/clock, e.g. -r /clock:=/aifi0/clock on both of its nodes).')
    parser.add_argument('--namespace', action='append', default=None,
                        help='fish to tune (default /aifi); repeat it for several fish')
    parser.add_argument('--episodes', type=int, default=50)
    parser.add_argument('--trials', type=int, default=30)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--objective', choices=list(OBJECTIVES), default=DEFAULT_OBJECTIVE,
                        help='sharp_turn (the final turning angle, compass; the default), '
                             'cruise_speed (steady speed, overhead camera) or efficiency '
                             '(speed per watt, servo currents)')
    parser.add_argument('--out', default=None,
                        help='result file (JSON; default '
                             'runs/<objective>_ros/<objective>_learning.json)')
    parser.add_argument('--checkpoint', default=None,
                        help='checkpoint written after every episode and resumed if present '
                             '(default: checkpoint.json beside --out)')
    _add_tuner_options(parser)
    options = parser.parse_args(ours)
    name = options.objective
    out = Path(options.out or f'runs/{name}_ros/{name}_learning.json')
    checkpoint = Path(options.checkpoint) if options.checkpoint else out.parent / 'checkpoint.json'
    confine_dds()
    rclpy.init(args=argv)
    node = rclpy.create_node('policy_gradient_tuner')
    executor = make_executor('events')
    executor.add_node(node)
    logger = node.get_logger()
    try:
        if checkpoint.exists():   # a corrupt one is refused now, not once the fish are found
            load_checkpoint(checkpoint)
        client = SwimTrialClient(node, executor, namespaces=options.namespace or ['/aifi'],
                                 timeout=options.timeout, give_up=options.give_up,
                                 objective=name)
        client.wait_until_ready()
        _, history, wall = tune_via_ros(client, options.episodes, options.trials,
                                        options.repeats, options.seed, log=logger.info,
                                        checkpoint=checkpoint)
        objective = client.objective
        atomic_write(out, json.dumps({'wall_s': wall, 'objective': name, 'names': objective.names,
                                      'runs_by_pair': dict(client.runs_by_pair),
                                      'interruptions': client.interruptions,
                                      **history.to_dict()}) + '\n')
        logger.info(f'{objective.format(history.payoffs[0])} -> '
                    f'{objective.format(history.payoffs[-1])} in '
                    f'{len(history.payoffs)} episodes, {wall:.0f} s; wrote {out}')
        return 0
    except (TrialError, CheckpointError, ValueError, OSError) as exc:
        logger.error(str(exc))
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    import sys
    sys.exit(main())
