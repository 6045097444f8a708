"""The vertical planner: Algorithm 6.2 on the vertical MDP Gamma_v, beside the level one.

The chapter's architecture has two MDPs in the cognitive layer, "a level MDP and a
vertical MDP" (section 6.2); its border task uses only the level one. This module
gives the vertical one a task that needs it, the *submerged-obstacle task*: keep the
task's depth d* while following the wall, and pass over obstacles rising from the
bottom (the ``submerged_step`` tank: a step the fish clears at d*, then a ledge it
does not). It is learned with the same Q-learning (equation 6.15,
:class:`~aifi_cognitive.q_learning.QLearner`).

* States cs_v: :func:`~aifi_cognitive.mdp.vertical_state`, the eighteen pairs of a
  situation (:func:`~aifi_cognitive.events.vertical_situation`: six, from the pressure
  sensor's depth and the down IR, :class:`VerticalEvents`) and the vertical action taken
  at the last decision (the chapter's "an event can also be a previous swim pattern",
  section 6.4.1; HOLD at a trip's first decision).
* Actions va: :class:`~aifi_cognitive.mdp.VerticalAction`, keep-level's set-point at
  d* - step, d* or d* + step. The caller applies it: the set-point is the behaviour
  layer's coordination parameter ``keep_level.desired_depth`` (planner_node sets it
  through behaviour_node's parameter service).
* Rewards: :func:`~aifi_cognitive.mdp.vertical_reward` of the situation arrived in: -3
  for a strike, +1 at the task's depth in mid-water, +1 for RISE clearing something
  below.

Each :meth:`VerticalPlanner.decide` is one pass of Algorithm 6.2's loop, the level
planner's (:class:`~aifi_cognitive.planner.QLearningLoop`): observe s_{t+1} and r_{t+1}
(line 4), update Q(s_t, a_t) by equation 6.15 (line 5, learn mode only), choose a_{t+1}
epsilon-greedily or greedily (line 3).
"""

import dataclasses
import math
from collections import deque
from typing import Optional

from aifi_msgs_py.readings import in_full_scale
from aifi_msgs_py.settings import setting, validate
from aifi_cognitive.events import (
    EventConfig, VerticalEventConfig, depth_from_pressure, vertical_events, vertical_situation)
from aifi_cognitive.mdp import (
    FIRST_PREVIOUS_ACTION, N_VERTICAL_STATES, VERTICAL_ACTIONS, VerticalAction, vertical_reward,
    vertical_state)
from aifi_cognitive.planner import QLearningLoop
from aifi_cognitive.q_learning import QLearner

_BUMP_DECELERATION = EventConfig().bump_deceleration


@dataclasses.dataclass(frozen=True)
class VerticalTaskConfig:
    """How the vertical actions move keep-level's set-point, and what counts as striking."""

    set_point_step: float = setting(
        0.15, 0.02, 0.5, "distance of RISE's and SINK's set-points from the task's depth (m): "
        "enough to lift the fish's underside over a ledge a few cm above it at the task's depth")
    depth_window: int = setting(
        5, 1, 100, 'pressure readings averaged for the depth (5 = 0.5 s at 10 Hz)')
    bump_deceleration: float = setting(
        _BUMP_DECELERATION, 0.1, 100.0, 'forward specific force below minus this is an impact '
        "(m/s^2; the level events' threshold)")


def _finite(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


class VerticalEvents:
    """The vertical events and the strike from the pressure sensor, the down IR and the
    accelerometer; read :meth:`situation` and :meth:`struck` at each decision."""

    def __init__(self, event_config=None, task_config=None):
        self.config = validate(event_config if event_config is not None else VerticalEventConfig())
        self.task = validate(task_config if task_config is not None else VerticalTaskConfig())
        self.reset()

    def reset(self):
        self._depths = deque(maxlen=self.task.depth_window)
        self._down = None
        self._struck = False
        self.rejected = 0

    def add_pressure(self, pascal):
        """One absolute pressure reading (Pa); one that is not a number within the sensor's
        full scale (:data:`aifi_msgs_py.readings.FULL_SCALE`) is dropped and counted."""
        value = _finite(pascal)
        if value is None or not in_full_scale('pressure', value):
            self.rejected += 1
            return False
        self._depths.append(depth_from_pressure(value))
        return True

    def add_down(self, distance):
        """One down-IR range (m; the IR's max range when nothing is seen); touching what is
        below (at or under ``contact_range``) is a strike."""
        value = _finite(distance)
        if value is None or value < 0:
            self.rejected += 1
            return False
        self._down = value
        if value <= self.config.contact_range:
            self._struck = True
        return True

    def add_accel(self, forward):
        """One forward specific force (m/s^2): an impact (a side struck) is a strike; one
        beyond the accelerometer's full scale is dropped and counted, as a NaN is."""
        value = _finite(forward)
        if value is None or not in_full_scale('accel', value):
            self.rejected += 1
            return False
        if value < -self.task.bump_deceleration:
            self._struck = True
        return True

    @property
    def depth(self):
        """The mean of the recent depths (m), or None before the first pressure reading."""
        return sum(self._depths) / len(self._depths) if self._depths else None

    def situation(self):
        """The vertical situation from the recent depth and the latest down IR (mid-water at
        the depth before any reading: the trip starts at the task's depth)."""
        depth = self.depth
        if depth is None:
            return 1
        down = self._down if self._down is not None else math.inf
        return vertical_situation(*vertical_events(depth, down, self.config))

    def struck(self):
        """Whether the fish struck something since the last call (reading it clears it)."""
        struck, self._struck = self._struck, False
        return struck


@dataclasses.dataclass(frozen=True)
class VerticalStep:
    action: VerticalAction
    state: int                  # cs_v: the situation and the previous action
    situation: int              # the situation alone (events.vertical_situation)
    reward: Optional[float]     # of the previous action; None at a trip's first decision
    td_error: Optional[float]
    set_point: float            # keep-level's desired depth for ``action`` (m)


class VerticalPlanner(QLearningLoop):
    """Algorithm 6.2 on the vertical MDP; see the module docstring."""

    def __init__(self, learner=None, event_config=None, task_config=None, learn=True, seed=None):
        learner = learner or QLearner(N_VERTICAL_STATES, len(VERTICAL_ACTIONS), seed=seed)
        if learner.q.shape != (N_VERTICAL_STATES, len(VERTICAL_ACTIONS)):
            raise ValueError(f'a vertical Q-table is {N_VERTICAL_STATES} x '
                             f'{len(VERTICAL_ACTIONS)}, not {learner.q.shape}')
        super().__init__(learner, learn)
        self.events = VerticalEvents(event_config, task_config)

    @property
    def task_depth(self):
        return self.events.config.desired_depth

    @property
    def previous_action(self):
        """The vertical action of the last decision, the state's second part."""
        return FIRST_PREVIOUS_ACTION if self._previous is None else self._previous[1]

    def decide(self):
        situation = self.events.situation()
        state = vertical_state(situation, self.previous_action)
        struck = self.events.struck()
        index, reward, td_error = self._step(
            state, lambda s, a: vertical_reward(a, situation, struck))
        action = VerticalAction(index)
        self._previous = (state, action)
        set_point = action.set_point(self.task_depth, self.events.task.set_point_step)
        return VerticalStep(action=action, state=state, situation=situation, reward=reward,
                            td_error=td_error, set_point=set_point)

    def end_trip(self):
        self._forget()
        self.events.reset()
