"""The chapter's experiment 6.5.1: policy-gradient learning of the sharp turn, in-process.

The sharp turn is the ``sharp_turn`` objective of
:mod:`aifi_learning.swim_objectives`, learned by
:mod:`aifi_learning.swim_learning`; this module keeps the names it had
before there were other objectives. Theta is the eight ``sharp_turn.*``
parameters, Theta_0 the hand-tuned values, the bounds their declared
ranges; the payoff of one run the final turning angle of a left sharp turn
from rest, from the head compass.
"""

import functools

from aifi_learning.swim_learning import (CHECKPOINT_FORMAT, CheckpointError,  # noqa: F401
                                         PooledRuns, learn_swim_pattern, load_checkpoint,
                                         resume_checkpoint, write_checkpoint)
from aifi_learning.swim_objectives import OBJECTIVES

SHARP_TURN = OBJECTIVES['sharp_turn']
NAMES = SHARP_TURN.names
BOUNDS = SHARP_TURN.bounds
theta_of = SHARP_TURN.theta_of
params_of = SHARP_TURN.params_of


def turn_payoff(job):
    """One run: (theta, seed) -> final turning angle (deg)."""
    theta, seed = job
    return SHARP_TURN.run_in_process(theta, seed)


PooledTurns = functools.partial(PooledRuns, objective='sharp_turn')
learn_sharp_turn = functools.partial(learn_swim_pattern, objective='sharp_turn')
