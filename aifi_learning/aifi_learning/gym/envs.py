"""Gymnasium environments on the simulated Aifi: the chapter's two learning tasks.

Importing this module registers two environment ids with Gymnasium::

    import gymnasium as gym
    import aifi_learning.gym.envs                       # registers the ids below
    env = gym.make('aifi/SharpTurn-v0')            # experiment 6.5.1
    env = gym.make('aifi/BorderExploration-v0')    # experiment 6.5.2

(``gym.make('aifi_learning.gym.envs:aifi/SharpTurn-v0')`` imports the module itself.)
Both run the *same* in-process cores that the chapter's own learners use, so a
standard RL or black-box optimiser (e.g. CMA-ES, :mod:`aifi_learning.gym.cma`)
is compared with Algorithm 6.1 and Algorithm 6.2 on identical physics, sensors
and rewards:

:class:`SharpTurnEnv` (``aifi/SharpTurn-v0``)
    one sharp turn per episode; the reward is
    :meth:`aifi_learning.experiments.training.swim_objectives.SwimObjective.run_in_process` of the
    ``sharp_turn`` objective, the very function the policy-gradient learner
    (:mod:`aifi_learning.experiments.training.swim_learning`) calls for every trial.
:class:`BorderExplorationEnv` (``aifi/BorderExploration-v0``)
    one trip of the tank border task per episode, one step per planner
    decision; the fish and its controller are
    :class:`aifi_learning.harness.in_process_fish.InProcessFish` (simulator, swim patterns and
    behaviours ticked as the node graph ticks them), the readings reach a
    :class:`aifi_cognitive.planner.LevelPlanner` through
    :func:`aifi_learning.harness.border_trips.attach`, and the observation and the
    reward are that planner's :class:`~aifi_cognitive.planner.PlannerStep`
    ``state`` and ``reward``: what ``planner_node`` publishes on
    ``cognitive/state`` and ``cognitive/reward``.

Layering. The environments sit in the learning layer, on top of the cores they
tie together (the simulator, swim patterns, behaviours, the cognitive layer and
the in-process harness). This module imports only ``gymnasium`` and ``numpy``
at import time -- registering the ids is cheap -- and the cores inside the
environment constructors. Nothing here imports ``rclpy``.
"""

import math
import numbers
import random
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

SHARP_TURN_ID = 'aifi/SharpTurn-v0'
BORDER_EXPLORATION_ID = 'aifi/BorderExploration-v0'
SEED_RANGE = 2 ** 31 - 1    # simulator seeds drawn from the episode's np_random


def _check_seed(name, value):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or value < 0:
        raise ValueError(f'{name} = {value!r} is not a non-negative integer seed')
    return int(value)


class SharpTurnEnv(gym.Env):
    """The sharp-turn tuning task of experiment 6.5.1 as a one-step episode.

    ## Description

    Aifi starts at rest in the default tank (3 m x 2 m, head at (1.5, 1.0) m,
    heading +x) and performs one ``sharp_turn_left`` with the eight
    kinematic parameters theta = (bend_1, bend_2, bend_3, return_1,
    return_2, return_3, bend_duration, return_duration) of the C-shaped turn
    (:class:`aifi_swim_patterns.params.SharpTurnParams`): the bend, the
    return stroke and the glide, run until the pattern reports done. This is
    one trial of Algorithm 6.1 (section 6.3, equations 6.1-6.10), as a
    bandit: the action is theta, there is no state to carry.

    ## Action Space

    ``Box(-1, 1, (8,), float32)`` by default (``normalize=True``): action
    a_i maps linearly onto theta_i's declared range [lo_i, hi_i] (the
    chapter's "scope of learning parameters", the same ranges
    ``swim_pattern_node`` declares and the policy-gradient learner clips to),
    theta_i = lo_i + (a_i + 1) / 2 (hi_i - lo_i). With ``normalize=False``
    the action is theta itself, ``Box(lo, hi, (8,), float64)``, in rad and s:

    | i | theta_i          | range (rad / s) | hand-tuned Theta_0 |
    |---|------------------|-----------------|--------------------|
    | 0 | bend_1           | [0, 1]          | 0.5                |
    | 1 | bend_2           | [0, 1]          | 0.8                |
    | 2 | bend_3           | [0, 1]          | 1.0                |
    | 3 | return_1         | [-1, 1]         | -0.3               |
    | 4 | return_2         | [-1, 1]         | -0.3               |
    | 5 | return_3         | [-1, 1]         | -0.3               |
    | 6 | bend_duration    | [0.05, 1.5]     | 0.5                |
    | 7 | return_duration  | [0.05, 1.5]     | 0.3                |

    :meth:`theta_of` and :meth:`action_of` convert. An action outside the
    space, of the wrong shape or not finite raises ``ValueError`` naming the
    parameter; nothing is clipped and the episode is unchanged.

    ## Observation Space

    ``Box(-1, 1, (1,), float32)``, always ``[0.0]``. Every turn starts from
    the same pose at rest in a rebuilt tank, so there is no state: the only
    thing that differs between episodes is the sensor noise (the seed), which
    the learner cannot observe. The previous turn's angle is not given: it
    says nothing about the next turn (the tank is reset in between) and
    would make the task look sequential when it is a bandit.

    ## Rewards

    "The instant reward is set to equal the final turning angle once
    sharp-turning finishes" (section 6.5.1): the heading change in degrees
    (positive = to the left, the commanded side) from the head compass's
    readings during the turn (:func:`aifi_swim_patterns.payoff.turning_angle`).
    The hand-tuned Theta_0 turns about 45 deg; the chapter's fish learned
    from about 50 to about 110 deg.

    ## Starting State

    The fish at rest at (1.5, 1.0) m, yaw 0, depth 0.5 m in the default
    tank. The simulator's seed (every sensor noise stream) is drawn from the
    episode's ``np_random``, so ``reset(seed=s)`` then the same action give
    the same reward; ``reset(options={'run_seed': n})`` sets it directly
    (the policy-gradient learner gives its run j the seed
    ``seed * 1_000_003 + j``,
    :class:`aifi_learning.experiments.training.swim_learning.SwimRuns`).

    ## Episode End

    Terminated after the one step (the turn). Never truncated (a turn that
    does not report done within 20 simulated s ends there anyway).

    ## Arguments

    ``normalize`` (bool, default True): the [-1, 1] action space above, or
    the physical ranges. ``info`` of :meth:`step`: ``theta`` (the eight
    values run), ``run_seed``; of :meth:`reset`: ``run_seed``.
    """

    metadata: ClassVar[dict] = {'render_modes': []}

    def __init__(self, normalize=True, render_mode=None):
        from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
        if render_mode is not None:
            raise ValueError(f'render_mode = {render_mode!r}: this environment does not render')
        self.render_mode = None
        self.objective = OBJECTIVES['sharp_turn']
        self.normalize = bool(normalize)
        self.names = list(self.objective.parameter_names)
        bounds = np.array(self.objective.bounds, dtype=np.float64)
        self.low, self.high = bounds[:, 0].copy(), bounds[:, 1].copy()
        if self.normalize:
            self.action_space = spaces.Box(-1.0, 1.0, (len(self.names),), dtype=np.float32)
        else:
            self.action_space = spaces.Box(self.low, self.high, dtype=np.float64)
        self.observation_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.run_seed = None
        self._done = True

    # -- theta <-> action ----------------------------------------------------------

    def theta_of(self, action):
        """The eight physical parameters of ``action`` (a list of floats)."""
        a = np.asarray(action, dtype=np.float64)
        if not self.normalize:
            return [float(v) for v in a]
        theta = self.low + (a + 1.0) / 2.0 * (self.high - self.low)
        # Only rounding can leave the range here (a was checked inside [-1, 1]).
        return [float(v) for v in np.clip(theta, self.low, self.high)]

    def action_of(self, theta):
        """The action that runs ``theta`` (inverse of :meth:`theta_of`)."""
        t = np.asarray(theta, dtype=np.float64)
        if not self.normalize:
            return t.astype(self.action_space.dtype)
        a = 2.0 * (t - self.low) / (self.high - self.low) - 1.0
        return np.clip(a, -1.0, 1.0).astype(self.action_space.dtype)

    def _check_action(self, action):
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f'action = {action!r} is not {len(self.names)} numbers') from None
        if a.shape != self.action_space.shape:
            raise ValueError(f'action has shape {a.shape}, expected {self.action_space.shape} '
                             f'({", ".join(self.names)})')
        low, high = self.action_space.low.astype(np.float64), self.action_space.high.astype(np.float64)
        for name, value, lo, hi in zip(self.names, a.tolist(), low.tolist(), high.tolist()):
            if not math.isfinite(value):
                raise ValueError(f'action for {name} = {value!r} is not finite')
            if not lo <= value <= hi:
                raise ValueError(f'action for {name} = {value!r} is outside [{lo:g}, {hi:g}]')
        return a

    # -- Env ---------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        drawn = int(self.np_random.integers(SEED_RANGE))
        self.run_seed = _check_seed('run_seed', options['run_seed']) \
            if 'run_seed' in options else drawn
        self._done = False
        return np.zeros(1, dtype=np.float32), {'run_seed': self.run_seed}

    def step(self, action):
        if self._done:
            raise RuntimeError('the sharp turn is over (or never started): call reset()')
        a = self._check_action(action)
        theta = self.theta_of(a)
        reward = float(self.objective.run_in_process(theta, self.run_seed))
        self._done = True
        return (np.zeros(1, dtype=np.float32), reward, True, False,
                {'theta': theta, 'run_seed': self.run_seed})


class BorderExplorationEnv(gym.Env):
    """The tank border exploration task of experiment 6.5.2, one decision per step.

    ## Description

    Aifi swims in the default tank (3 m x 2 m; walls only) and should follow
    the tank's walls at the appointed distance, wall on the right. Each step
    is one decision of the level planner (Algorithm 6.2, line 3-4): the agent
    picks a level behaviour, the behaviour layer runs it for
    ``decision_period`` simulated seconds (swim patterns at 50 Hz, the
    arbiter at 10 Hz, keep-level holding the depth), and the new level state
    and the reward come from the planner's event code. Replace the
    Q-learner of equation 6.15 by any agent; the physics, the behaviours and
    the reward are the ones ``aifi border-learn`` trains on.

    ## Action Space

    ``Discrete(4)``, the level actions la_i
    (:class:`aifi_msgs_py.enums.LevelAction`):

    | action | name | behaviour       |
    |--------|------|-----------------|
    | 0      | WD   | wander          |
    | 1      | FLW  | follow wall     |
    | 2      | AO   | avoid obstacle  |
    | 3      | FW   | find wall       |

    Anything else (3.5, -1, 4, NaN, a bool) raises ``ValueError`` naming it;
    the episode is unchanged.

    ## Observation Space

    ``Discrete(4)``, the level state cs_l of Table 6.1 from the binary events
    bv1, bv2, bv3 (section 6.4.1) that
    :class:`aifi_cognitive.events.EventExtractor` derives from the last 0.5 s
    of the front, left and right IR readings (and the accelerometer, for
    bumps):

    | state | bv1 bv2 bv3 | meaning                                  |
    |-------|-------------|------------------------------------------|
    | 0     | 0   0   0   | open water: no wall on either side       |
    | 1     | 0   0   1   | wall on the left (wrong way round)       |
    | 2     | 1   0   0   | wall on the right, not at the distance   |
    | 3     | 1   1   0   | wall on the right at the appointed distance |

    The fish cannot localise itself (docs/design.md: topics): the observation
    never comes from the overhead camera. Its pose is in ``info`` for
    evaluation only (``x``, ``y``, ``yaw``: the camera's last sample), as
    are ``bumps`` (the simulator's contact count) and ``t`` (simulated s).

    ## Rewards

    The chapter's r (section 6.5.2), :func:`aifi_cognitive.mdp.level_reward`
    as computed by :meth:`aifi_cognitive.planner.LevelPlanner.decide`:
    r = -3 for a bump (front IR at a few cm, or an impact on the
    accelerometer) whatever the action; r = +1 when in follow-wall the fish
    keeps following the wall (new state 3); r = -1 when in follow-wall it
    loses the wall (state 2 or 3 before, 0 or 1 after, not at an inside
    corner); r = 0 otherwise.

    ## Starting State

    A random pose in open water from the episode's ``np_random``
    (:func:`aifi_learning.harness.border_trips.random_start`: every wall at least
    ``start_margin`` = 0.5 m away, out of the IR's 0.40 m range, any
    heading, depth 0.5 m), at rest, and a fresh planner history. The first
    observation is the planner's state at the trip's first decision, as in
    :func:`aifi_learning.harness.border_trips.run_trip`: with no IR history yet it is
    always 0, which is also the truth for such a start.
    ``reset(options={'start': (x, y, yaw), 'run_seed': n})`` sets the start
    pose and the simulator's seed instead (``run_trip(planner, start,
    seed=n)`` then sees the same physics and noise).

    ## Episode End

    No terminal state: the episode is truncated after ``steps`` decisions
    (50, a trip of Figure 6.6).

    ## Arguments

    ``steps`` (50): decisions per trip. ``decision_period`` (1.0 s):
    simulated time per decision. ``tank_file`` ('' = the default tank; a
    YAML tank file, :func:`aifi_sim.tank.load_tank`). ``start_margin``
    (0.5 m). ``event_config`` (:class:`aifi_cognitive.events.EventConfig`),
    ``swim_params`` and ``behaviour_params`` (parameter groups, as
    :func:`~aifi_learning.harness.border_trips.run_trip` takes them): None for the
    shipped defaults.
    """

    metadata: ClassVar[dict] = {'render_modes': []}

    def __init__(self, steps=50, decision_period=1.0, tank_file='', start_margin=0.5,
                 event_config=None, swim_params=None, behaviour_params=None, render_mode=None):
        from aifi_cognitive.events import LEVEL_STATE_NAMES, N_LEVEL_STATES
        from aifi_msgs_py.enums import LevelAction
        from aifi_sim.tank import load_tank
        if render_mode is not None:
            raise ValueError(f'render_mode = {render_mode!r}: this environment does not render')
        if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1:
            raise ValueError(f'steps = {steps!r} is not a positive integer')
        for name, value in (('decision_period', decision_period), ('start_margin', start_margin)):
            if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                    or not math.isfinite(value) or value <= 0:
                raise ValueError(f'{name} = {value!r} is not a positive number (s, m)')
        self.render_mode = None
        self.steps = int(steps)
        self.decision_period = float(decision_period)
        self.tank = load_tank(tank_file or None)
        if 2 * start_margin >= min(self.tank.length, self.tank.width):
            raise ValueError(f'start_margin = {start_margin!r} leaves no open water in a '
                             f'{self.tank.length} m x {self.tank.width} m tank')
        self.start_margin = float(start_margin)
        self.event_config = event_config
        self.swim_params = swim_params
        self.behaviour_params = behaviour_params
        self._actions = LevelAction
        self._state_names = LEVEL_STATE_NAMES
        self.action_space = spaces.Discrete(len(LevelAction))
        self.observation_space = spaces.Discrete(N_LEVEL_STATES)
        self.fish = self.planner = self.start = None
        self.run_seed = None
        self.t = 0
        self.state = None
        self._chooser = _Commanded()

    def _check_action(self, action):
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, numbers.Integral) \
                or not 0 <= action < self.action_space.n:
            known = ', '.join(f'{a.value}={a.name}' for a in self._actions)
            raise ValueError(f'action = {action!r} is not a level action ({known})')
        return self._actions(int(action))

    def _info(self):
        truth = self.fish.trace.truth[-1] if self.fish.trace.truth else None
        start = self.start
        x, y, yaw = (truth.x, truth.y, truth.yaw) if truth else (start.x, start.y, start.yaw)
        return {'t': float(self.fish.sim.time), 'step': self.t,
                'state_name': self._state_names[self.state],
                'bumps': int(self.fish.sim.bumps(self.fish.name)),
                'x': float(x), 'y': float(y), 'yaw': float(yaw),   # camera: evaluation only
                'run_seed': self.run_seed}

    def reset(self, *, seed=None, options=None):
        from aifi_cognitive.planner import LevelPlanner
        from aifi_learning.harness.border_trips import attach, random_start
        from aifi_learning.harness.in_process_fish import InProcessFish
        from aifi_sim.world import FishSetup
        super().reset(seed=seed)
        options = options or {}
        # Both draws always happen, so options change nothing else of the episode.
        start = random_start(random.Random(int(self.np_random.integers(SEED_RANGE))),
                             self.tank, margin=self.start_margin)
        run_seed = int(self.np_random.integers(SEED_RANGE))
        if 'start' in options:
            start = _start_of(options['start'], FishSetup)
        if 'run_seed' in options:
            run_seed = _check_seed('run_seed', options['run_seed'])
        self.start, self.run_seed = start, run_seed
        self.fish = InProcessFish(tank=self.tank, start=start, seed=run_seed,
                                  swim_params=self.swim_params,
                                  behaviour_params=self.behaviour_params)
        # learn=False: the agent, not a Q-table, chooses (the _Commanded chooser).
        self.planner = LevelPlanner(learner=self._chooser, event_config=self.event_config,
                                    learn=False)
        attach(self.planner, self.fish)
        self.planner.end_trip()
        self.t = 0
        self._chooser.action = self._actions.WD   # placeholder: replaced at the first step
        self.state = int(self.planner.decide().state)
        return np.int64(self.state), self._info()

    def step(self, action):
        if self.planner is None:
            raise RuntimeError('call reset() before step()')
        if self.t >= self.steps:
            raise RuntimeError(f'the trip is over ({self.steps} decisions): call reset()')
        action = self._check_action(action)
        # Algorithm 6.2 line 3-4 on the planner's own decide(): a decision at the same
        # instant as the one that produced the current observation (no new readings in
        # between, so the same state), which now pairs that state with the agent's action.
        self._chooser.action = action
        self.planner.decide()
        self.fish.select(action.behaviour.value)
        self.fish.run(self.decision_period)
        # The next decision observes s_{t+1} and r_{t+1} for (s_t, a_t) (line 4); the
        # action it picks is a placeholder, re-paired at the next step as above.
        outcome = self.planner.decide()
        self.t += 1
        self.state = int(outcome.state)
        info = self._info()
        info['behaviour'] = action.behaviour.value
        info['bumped'] = bool(outcome.bumped)
        return (np.int64(self.state), float(outcome.reward), False, self.t >= self.steps, info)


class _Commanded:
    """The planner's chooser when an outside agent picks the actions (``learn=False``):
    :meth:`~aifi_cognitive.planner.LevelPlanner.decide` takes ``greedy(state)``."""

    action = 0

    def greedy(self, state):
        return int(self.action)

    def select(self, state):
        return int(self.action)


def _start_of(value, fish_setup):
    """A start pose from ``options['start']``: a FishSetup or (x, y, yaw[, depth])."""
    if isinstance(value, fish_setup):
        return value
    try:
        numbers_ = [float(v) for v in value]
    except (TypeError, ValueError):
        numbers_ = []
    if len(numbers_) not in (3, 4) or not all(math.isfinite(v) for v in numbers_):
        raise ValueError(f"options['start'] = {value!r} is not (x, y, yaw[, depth]) or a FishSetup")
    return fish_setup(x=numbers_[0], y=numbers_[1], yaw=numbers_[2],
                      depth=numbers_[3] if len(numbers_) == 4 else 0.5)


def register_envs():
    """Register both ids with Gymnasium (done on import; a second call does nothing)."""
    for env_id, entry_point in ((SHARP_TURN_ID, 'aifi_learning.gym.envs:SharpTurnEnv'),
                                (BORDER_EXPLORATION_ID, 'aifi_learning.gym.envs:BorderExplorationEnv')):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, nondeterministic=False)


register_envs()
