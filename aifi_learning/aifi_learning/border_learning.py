"""Learn the border-exploration Q-table with the planner's learn mode (in-process).

``aifi learn-border --trips N --out FILE``: N trips of the tank border
exploration task (:mod:`aifi_learning.border_task`), each from a random
start in open water, with a :class:`~aifi_cognitive.planner.LevelPlanner`
in learn mode (Algorithm 6.2, alpha = 0.5, gamma = 0.3, epsilon = 0.01 by
default, as in Figure 6.5), its table started optimistic (see
:func:`optimistic_q`). The table is written atomically after every
trip, so an interrupted run keeps what it learned.
"""

import time

from aifi_cognitive.events import LEVEL_STATE_NAMES, N_LEVEL_STATES
from aifi_cognitive.planner import LevelPlanner
from aifi_cognitive.q_learning import QLearner, save_q_table
from aifi_msgs_py.enums import LevelAction
from aifi_sim.tank import load_tank
from aifi_learning.border_task import run_trip, trip_starts


def optimistic_q(gamma, best_reward=1.0):
    """The largest discounted return, best_reward / (1 - gamma): an optimistic start
    (see :class:`~aifi_cognitive.q_learning.QLearner`)."""
    return best_reward / (1.0 - gamma) if gamma < 1 else best_reward * 100.0


def learn_border(trips=60, seed=0, out=None, tank_file=None, alpha=0.5, gamma=0.3,
                 epsilon=0.01, steps=50, decision_period=1.0, log=print):
    tank = load_tank(tank_file)
    learner = QLearner(N_LEVEL_STATES, len(LevelAction), alpha=alpha, gamma=gamma,
                       epsilon=epsilon, seed=seed, initial_q=optimistic_q(gamma))
    planner = LevelPlanner(learner, learn=True)
    results = []
    started = time.perf_counter()
    for i, start in enumerate(trip_starts(tank, trips, seed)):
        result = run_trip(planner, start, tank=tank, seed=seed + i, steps=steps,
                          decision_period=decision_period)
        results.append(result)
        if out is not None:
            save_q_table(out, learner, state_names=LEVEL_STATE_NAMES,
                         action_names=[a.name for a in LevelAction],
                         meta={'trips': i + 1, 'seed': seed, 'steps': steps,
                               'decision_period': decision_period,
                               'command': f'aifi learn-border --trips {trips} --seed {seed}'})
        elapsed = time.perf_counter() - started
        log(f'trip {i + 1}/{trips}: reward {result.total_reward:+.0f}, bumps {result.bumps}, '
            f'ETA {elapsed / (i + 1) * (trips - i - 1):.0f} s')
    return learner, results
