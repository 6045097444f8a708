"""The vertical MDP learning the submerged-obstacle task, in-process (``aifi learn-vertical``).

Task (:mod:`aifi_cognitive.vertical`), in the style of a Gymnasium environment's card:

* **Tank**: ``submerged_step`` (docs/tanks.md): a step (top 0.72 m) then a ledge (top
  0.58 m) rising from the bottom under the border path along the wall y = 0. At the
  task's depth d* = 0.5 m the fish's underside (0.6 m) clears the step but strikes the
  ledge, whose side its IRs do not see.
* **Observation**: the vertical state cs_v (18: the situation, mid-water, near the
  surface or near the bottom, each at d* or off it, from the pressure sensor and the
  down IR; and the vertical action of the last decision, HOLD at the first).
* **Action**: :class:`~aifi_cognitive.mdp.VerticalAction`, keep-level's set-point at
  d* - 0.15, d* or d* + 0.15 m, applied at once as the behaviour layer's coordination
  parameter ``keep_level.desired_depth`` (planner_node sets it through behaviour_node's
  parameter service; here :meth:`Arbiter.set_params`).
* **Reward**: :func:`~aifi_cognitive.mdp.vertical_reward`: -3 for a strike (the
  accelerometer's impact or the down IR touching), +1 in mid-water at d*, +1 for
  RISE arriving near the bottom off d* (clearing what is below), 0 otherwise.
* **Start**: the fish at (0.6, 0.35) m heading +x at d*, the step ahead, the wall on
  its right; the level planner deployed on the shipped border table (it keeps
  following the wall; it does not learn here).
* **End of trip**: ``steps`` decisions of both planners, one every simulated second.

Both MDPs decide on the same tick, side by side, as in planner_node. The figure plots
each trip's strikes and return, and the depth along the wall of the first and last
trips over the tank's profile.
"""

import dataclasses
import json
from pathlib import Path
from typing import List

from aifi_msgs_py import files
from aifi_msgs_py.enums import LevelAction
from aifi_sim.tank import load_tank
from aifi_sim.world import FishSetup
from aifi_cognitive.events import VERTICAL_SITUATION_NAMES, VerticalEventConfig
from aifi_cognitive.mdp import (N_VERTICAL_STATES, VERTICAL_ACTIONS, VERTICAL_STATE_NAMES,
                                VerticalAction, optimistic_initial_q, vertical_state)
from aifi_cognitive.planner import LevelPlanner
from aifi_cognitive.q_learning import QLearner, load_q_table, save_q_table
from aifi_cognitive.vertical import VerticalPlanner, VerticalTaskConfig
from aifi_learning.harness.border_trips import attach
from aifi_learning.harness.in_process_fish import InProcessFish

VERTICAL_TANK = 'submerged_step'
VERTICAL_TABLE = 'vertical_q_table.json'


@dataclasses.dataclass(frozen=True)
class VerticalLearningConfig:
    """The trainer's settings; the learner's are those of ``aifi learn-border``."""

    trips: int = 100            # learning trips
    eval_trips: int = 5         # greedy trips of the learned table and of the control
    steps: int = 40             # decisions per trip (one a simulated second)
    seed: int = 0               # epsilon-greedy's and the simulator's
    alpha: float = 0.5          # equation 6.15's, the chapter's (Figure 6.5)
    gamma: float = 0.9          # the pump takes seconds: a strike comes 3-5 decisions after the choice that causes it
    epsilon: float = 0.1        # more than the level task's 0.01: 30 short trips
    alpha_schedule: str = 'visits'
    initial_q: float = None     # None: optimistic, 1 / (1 - gamma)
    task_depth: float = 0.5     # d* (m)
    start: tuple = (0.5, 0.35, 0.0)   # x, y (m), yaw (rad): the step ahead
    tank_file: str = VERTICAL_TANK
    level_table: str = ''       # '' : the shipped border table

    def __post_init__(self):
        for name in ('trips', 'eval_trips', 'steps'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f'{name} = {value!r} must be a positive whole number')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed = {self.seed!r} must be a whole number >= 0')
        # the rates and the start value are checked by QLearner itself
        QLearner(1, 1, alpha=self.alpha, gamma=self.gamma, epsilon=self.epsilon,
                 initial_q=self.start_q(), alpha_schedule=self.alpha_schedule)

    def start_q(self):
        return optimistic_initial_q(self.gamma) if self.initial_q is None else self.initial_q


@dataclasses.dataclass
class VerticalTrip:
    trip: int
    states: List[int]
    actions: List[int]
    rewards: List[float]
    strikes: int            # the simulator's bumps of the trip (walls, obstacles, landings)
    track: list             # (t, x, y, depth) from the overhead camera, evaluation only

    @property
    def total_reward(self):
        return sum(self.rewards)


def level_planner(table=''):
    from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE
    learner, _ = load_q_table(table or SHIPPED_TABLE)
    return LevelPlanner(learner, learn=False)


def attach_vertical(planner, fish):
    """Feed the vertical planner what planner_node subscribes to: pressure, down IR, imu."""
    def listen(kind, reading):
        if kind == 'pressure':
            planner.events.add_pressure(reading.pressure)
        elif kind == 'ir_down':
            planner.events.add_down(reading.range)
        elif kind == 'imu':
            planner.events.add_accel(reading.linear_acceleration[0])
    fish.listeners.append(listen)


def run_vertical_trip(level, vertical, config, trip=0):
    """One trip of both planners from the task's start; ``vertical`` learns if in learn mode."""
    x, y, yaw = config.start
    fish = InProcessFish(tank=load_tank(config.tank_file), seed=config.seed + trip,
                         start=FishSetup(x=x, y=y, yaw=yaw, depth=vertical.task_depth))
    attach(level, fish)
    attach_vertical(vertical, fish)
    level.end_trip()
    vertical.end_trip()
    states, actions, rewards = [], [], []
    for _ in range(config.steps):
        fish.select(LevelAction(level.decide().action).behaviour.value)
        step = vertical.decide()
        fish.set_desired_depth(step.set_point)
        if step.reward is not None:
            rewards.append(step.reward)
        states.append(step.state)
        actions.append(int(step.action))
        fish.run(1.0)
    final = vertical.decide()
    if final.reward is not None:
        rewards.append(final.reward)
    vertical.end_trip()
    track = [(t.stamp, t.x, t.y, t.depth) for t in fish.trace.truth]
    return VerticalTrip(trip=trip, states=states, actions=actions, rewards=rewards,
                        strikes=fish.sim.bumps(fish.name), track=track)


def new_vertical_planner(config, learn=True, learner=None):
    learner = learner or QLearner(
        N_VERTICAL_STATES, len(VERTICAL_ACTIONS), alpha=config.alpha, gamma=config.gamma,
        epsilon=config.epsilon, seed=config.seed, initial_q=config.start_q(),
        alpha_schedule=config.alpha_schedule)
    return VerticalPlanner(learner, VerticalEventConfig(desired_depth=config.task_depth),
                           VerticalTaskConfig(), learn=learn)


def _fixed_table(config, action):
    """A table whose greedy choice is ``action`` in every state: the control (HOLD is the
    border task's keep-level alone, the set-point at the task's depth)."""
    learner = QLearner(N_VERTICAL_STATES, len(VERTICAL_ACTIONS), seed=config.seed)
    learner.q[:, int(action)] = 1.0
    return learner


def learn_vertical(config, out):
    """``config.trips`` learning trips; the table and a summary written to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    level = level_planner(config.level_table)
    vertical = new_vertical_planner(config)
    trips = [run_vertical_trip(level, vertical, config, trip) for trip in range(config.trips)]
    table = save_q_table(out / VERTICAL_TABLE, vertical.learner, state_names=VERTICAL_STATE_NAMES,
                         action_names=[a.name for a in VerticalAction],
                         meta={'command': f'aifi learn-vertical --trips {config.trips} '
                                          f'--seed {config.seed}',
                               'task': config.tank_file, 'trips': config.trips,
                               'task_depth': config.task_depth})
    deployed = evaluate_vertical(config, vertical.learner)
    control = evaluate_vertical(config, _fixed_table(config, VerticalAction.HOLD))
    summary = {
        'config': dataclasses.asdict(config),
        'trips': [{'trip': t.trip, 'strikes': t.strikes, 'return': t.total_reward}
                  for t in trips],
        'greedy': greedy_policy(vertical.learner),
        'deployed': _scores(deployed),
        'hold_control': _scores(control),
        'q_table': str(table),
    }
    files.atomic_write(out / 'vertical.json', json.dumps(summary, indent=2) + '\n')
    return summary, trips, deployed, control


def _learn_one(job):
    """One seed of :func:`learn_vertical_seeds` (a worker's job): its summary."""
    config, out = job
    return learn_vertical(config, out)[0]


def learn_vertical_seeds(config, seeds, out, workers=None):
    """:func:`learn_vertical` once per seed, each in ``out/seed-N``; ``vertical_seeds.json``
    in ``out`` holds every seed's scores and greedy policy, and how many seeds' tables beat
    the control: strike less than half as often as keep-level alone, return more."""
    from aifi_learning.experiments.worker_pool import WorkerPool
    seeds = list(seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f'seeds = {seeds!r}: give one or more, each once')
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f'workers = {workers!r} must be a whole number >= 1')
    out = Path(out)
    jobs = [(dataclasses.replace(config, seed=seed), out / f'seed-{seed}')
            for seed in seeds]     # every seed checked before anything runs
    out.mkdir(parents=True, exist_ok=True)
    pool = WorkerPool(workers)
    try:
        summaries = pool.map(_learn_one, jobs)
    finally:
        pool.close()
    runs = [{'seed': job[0].seed, 'deployed': s['deployed'], 'hold_control': s['hold_control'],
             'greedy': s['greedy']} for job, s in zip(jobs, summaries)]
    summary = {'config': {k: v for k, v in dataclasses.asdict(config).items() if k != 'seed'},
               'seeds': list(seeds), 'runs': runs,
               'fewer_strikes': sum(_fewer_strikes(r) for r in runs),
               'more_return': sum(_more_return(r) for r in runs)}
    files.atomic_write(out / 'vertical_seeds.json', json.dumps(summary, indent=1) + '\n')
    return summary


def _fewer_strikes(run):
    """The learned table strikes less than half as often as keep-level alone (the learning
    test's bar)."""
    return run['deployed']['mean_strikes'] < 0.5 * run['hold_control']['mean_strikes']


def _more_return(run):
    return run['deployed']['mean_return'] > run['hold_control']['mean_return']


def vertical_seeds_table(summary):
    """The seeds' scores as a Markdown table and a line that counts them."""
    lines = ['| seed | strikes per trip: learned / keep-level alone | return per trip: learned / '
             'keep-level alone |', '|---|---|---|']
    for r in summary['runs']:
        d, c = r['deployed'], r['hold_control']
        lines.append(f"| {r['seed']} | {d['mean_strikes']:.1f} / {c['mean_strikes']:.1f} | "
                     f"{d['mean_return']:.1f} / {c['mean_return']:.1f} |")
    n = len(summary['runs'])
    lines += ['', f"On {summary['fewer_strikes']} of {n} seeds the learned table strikes less "
                  f"than half as often as keep-level alone; on {summary['more_return']} of {n} "
                  'it returns more.']
    return '\n'.join(lines) + '\n'


def greedy_policy(learner):
    """``{situation: {previous action: greedy action or None}}``; None where the learning
    never met the state (its greedy action there is only the initial values' tie)."""
    policy = {}
    for situation, name in enumerate(VERTICAL_SITUATION_NAMES):
        policy[name] = {}
        for previous in VerticalAction:
            state = vertical_state(situation, previous)
            policy[name][previous.name] = VerticalAction(learner.greedy(state)).name \
                if learner.visits[state].sum() > 0 else None
    return policy


def evaluate_vertical(config, learner):
    """``config.eval_trips`` greedy trips of ``learner``'s table, after the learning trips'
    seeds (so never a trip it learned on)."""
    level = level_planner(config.level_table)
    return [run_vertical_trip(level, new_vertical_planner(config, learn=False, learner=learner),
                              config, config.trips + i) for i in range(config.eval_trips)]


def _scores(trips):
    return {'strikes': [t.strikes for t in trips], 'return': [t.total_reward for t in trips],
            'mean_strikes': sum(t.strikes for t in trips) / len(trips),
            'mean_return': sum(t.total_reward for t in trips) / len(trips)}
