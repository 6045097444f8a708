"""CMA-ES on ``aifi/SharpTurn-v0``: a standard optimiser on the chapter's sharp turn.

A smoke run of the Gymnasium route (:mod:`aifi_learning.gym.envs`), not a
benchmark: the ``cma`` package's CMA-ES (ask/tell) drives the registered
environment, each candidate theta one episode (one sharp turn from rest,
a fresh sensor-noise seed each, as every trial of Algorithm 6.1 gets), and
maximises the payoff of section 6.5.1, the final turning angle from the
compass. The physics, the ranges and the payoff are exactly those of
:mod:`aifi_learning.experiments.training.swim_learning` (Algorithm 6.1), so the two can be put side
by side.

The search runs in the environment's normalised action space [-1, 1]^8
(the declared ranges of the eight ``sharp_turn.*`` parameters, mapped
linearly), starting at the hand-tuned Theta_0 with step size ``sigma``
there; cma's bound handling keeps every candidate inside the box.

Because one noisy evaluation of the best candidate is biased upward, the
result also re-measures Theta_0 and CMA-ES's final mean on ``check_runs``
fresh seeds each (those runs are counted apart from the search's).
"""

import argparse
import json
import math
import sys
import time

import numpy as np


def run_cma(generations=20, popsize=10, sigma=0.3, seed=0, check_runs=3, log=print):
    """CMA-ES on the sharp turn; returns a dict (JSON-ready) of what it found.

    Keys: ``initial_angle`` and ``final_mean_angle`` (deg, means over
    ``check_runs`` fresh seeds of Theta_0 and of CMA-ES's final mean),
    ``best_angle`` (the best single evaluation; noise biases it upward) and ``best_theta`` (its eight
    parameters by name), ``final_theta``, ``evaluations`` (search episodes),
    ``history`` (per generation: best and mean angle), ``wall_s``.
    """
    import cma
    import gymnasium as gym
    from aifi_learning.gym.envs import SHARP_TURN_ID

    for name, value, low in (('generations', generations, 1), ('popsize', popsize, 2),
                             ('check_runs', check_runs, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f'{name} = {value!r} is not an integer >= {low}')
    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and 0 < sigma <= 2):
        raise ValueError(f'sigma = {sigma!r} is not in (0, 2] (the action box is 2 wide)')
    started = time.perf_counter()
    env = gym.make(SHARP_TURN_ID)
    turn = env.unwrapped
    env.reset(seed=seed)   # seeds the episode stream; every later reset draws a fresh noise seed

    def angle(action):
        env.reset()
        _, reward, terminated, _, _ = env.step(np.asarray(action, dtype=np.float32))
        assert terminated
        return reward

    def theta_dict(action):
        return dict(zip(turn.objective.names, turn.theta_of(np.asarray(action, np.float32))))

    x0 = turn.action_of(turn.objective.theta0()).astype(np.float64)
    initial = [angle(x0) for _ in range(check_runs)]
    # cma's seed 0 means "from the clock": shift it so every seed is reproducible.
    es = cma.CMAEvolutionStrategy(x0, sigma, {'bounds': [-1.0, 1.0], 'popsize': popsize,
                                              'seed': seed + 1, 'verbose': -9})
    history, best_angle, best_action, evaluations = [], -math.inf, x0, 0
    for generation in range(generations):
        candidates = es.ask()
        angles = [angle(c) for c in candidates]
        evaluations += len(angles)
        es.tell(candidates, [-a for a in angles])     # cma minimises
        top = int(np.argmax(angles))
        if angles[top] > best_angle:
            best_angle, best_action = angles[top], np.asarray(candidates[top])
        history.append({'generation': generation + 1, 'best': max(angles),
                        'mean': float(np.mean(angles))})
        log(f'generation {generation + 1}/{generations}: best {max(angles):.1f} deg, '
            f'mean {np.mean(angles):.1f} deg, sigma {es.sigma:.3f}')
    # The distribution's mean in the box (cma's BoundTransform maps its genotype mean,
    # which may lie outside, into the bounds); the clip only guards float rounding.
    final = np.clip(es.result.xfavorite, -1.0, 1.0)
    final_angles = [angle(final) for _ in range(check_runs)]
    env.close()
    return {'initial_angle': float(np.mean(initial)),
            'final_mean_angle': float(np.mean(final_angles)),
            'best_angle': float(best_angle), 'best_theta': theta_dict(best_action),
            'final_theta': theta_dict(final), 'evaluations': evaluations,
            'generations': generations, 'popsize': popsize, 'sigma': sigma, 'seed': seed,
            'history': history, 'wall_s': time.perf_counter() - started}


def build_parser():
    parser = argparse.ArgumentParser(
        prog='aifi gym-cma',
        description='CMA-ES (the cma package) on the Gymnasium env aifi/SharpTurn-v0: '
                    'a standard optimiser on the chapter\'s sharp-turn payoff.')
    parser.add_argument('--generations', type=int, default=20)
    parser.add_argument('--popsize', type=int, default=10)
    parser.add_argument('--sigma', type=float, default=0.3,
                        help='initial step size in the [-1, 1] action box (default 0.3)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--check-runs', type=int, default=3,
                        help='fresh-seed runs re-measuring Theta_0 and the final mean')
    parser.add_argument('--out', default=None, help='write the result as JSON to this file')
    return parser


def main(argv=None):
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        result = run_cma(args.generations, args.popsize, args.sigma, args.seed,
                         args.check_runs, log=lambda line: print(line, flush=True))
        if args.out:
            from aifi_msgs_py.files import atomic_write
            atomic_write(args.out, json.dumps(result, indent=2) + '\n')
    except (ValueError, OSError) as exc:
        print(f'aifi gym-cma: {exc}', file=sys.stderr)
        return 2
    print(f'hand-tuned {result["initial_angle"]:.1f} deg -> CMA-ES mean '
          f'{result["final_mean_angle"]:.1f} deg (best single turn {result["best_angle"]:.1f} '
          f'deg) in {result["evaluations"]} episodes, {result["wall_s"]:.1f} s')
    print(json.dumps({k: v for k, v in result.items() if k != 'history'}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
