"""How far can the sharp turn go inside its ranges? A random search (in-process).

Samples the eight ``sharp_turn.*`` parameters uniformly inside their
declared ranges and runs each as an in-process trial from rest (the
chapter's payoff: the final turning angle from the compass). It shows the
learning has somewhere to go from the hand-tuned start; it is not a
learner (Algorithm 6.1 is ``aifi_learning.algorithms.policy_gradient``).
"""

import dataclasses
import random

from aifi_msgs_py.settings import ranged_fields
from aifi_sim.world import Simulator
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.params import SharpTurnParams
from aifi_learning.harness.swim_trials import run_pattern_trial


def random_search_sharp_turn(samples=1500, seed=0, trial_seed=1, out=print):
    rng = random.Random(seed)
    base = default_params()
    sim = Simulator(seed=trial_seed)
    default = run_pattern_trial('sharp_turn_left', base, seed=trial_seed, sim=sim).turn_deg
    best_angle, best = default, base['sharp_turn']
    fields = list(ranged_fields(SharpTurnParams))
    for i in range(samples):
        values = {name: rng.uniform(lo, hi) for name, _, (lo, hi), _ in fields}
        params = dict(base, sharp_turn=SharpTurnParams(**values))
        angle = run_pattern_trial('sharp_turn_left', params, seed=trial_seed, sim=sim).turn_deg
        if angle > best_angle:
            best_angle, best = angle, params['sharp_turn']
            out(f'sample {i}: {angle:.1f} deg ({angle / default:.2f} x the hand-tuned '
                f'{default:.1f} deg)')
    return default, best_angle, dataclasses.asdict(best)
