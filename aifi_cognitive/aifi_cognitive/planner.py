"""The level planner: Algorithm 6.2 on the level MDP, one decision at a time.

Each call of :meth:`LevelPlanner.decide` is one pass of Algorithm 6.2's loop:

    line 4 (second half)  observe the new state s_{t+1} from the events
                          (:class:`~aifi_cognitive.events.EventExtractor`) and
                          the reward r_{t+1} of the action taken at the last
                          decision (:func:`~aifi_cognitive.mdp.level_reward`)
    line 5                update Q(s_t, a_t) by equation 6.15 (``learn`` only)
    line 3                choose a_{t+1} from s_{t+1}: epsilon-greedy when
                          learning, greedy when deployed
    line 4 (first half)   the caller takes the action: it selects the
                          behaviour ``LevelAction.behaviour``

The first decision of a trip has no previous action, so it only chooses.
:meth:`end_trip` forgets the previous step, so that no update bridges two
trips (each starts from a reset tank).
"""

import dataclasses
from typing import Optional

from aifi_msgs_py.enums import LevelAction
from aifi_cognitive.events import EventExtractor, N_LEVEL_STATES
from aifi_cognitive.mdp import level_reward
from aifi_cognitive.q_learning import QLearner


@dataclasses.dataclass(frozen=True)
class PlannerStep:
    action: LevelAction
    state: int
    reward: Optional[float]     # of the previous action; None at a trip's first decision
    td_error: Optional[float]
    bumped: bool


class QLearningLoop:
    """One pass of Algorithm 6.2's loop on a table, whatever the MDP (the level one here, the
    vertical one in :mod:`aifi_cognitive.vertical`): the caller observes ``state`` (line 4),
    :meth:`_step` takes the previous action's reward, updates by equation 6.15 (line 5,
    learn mode only) and chooses the next action (line 3: epsilon-greedy when learning,
    greedy when deployed)."""

    def __init__(self, learner, learn):
        self.learner = learner
        self.learn = learn
        self._previous = None  # (state, action) of the last decision

    def _step(self, state, reward_of):
        """``(action index, reward, td_error)``; ``reward_of(previous_state, previous_action)``
        gives r_{t+1} (None, None at a trip's first decision)."""
        reward = td_error = None
        if self._previous is not None:
            previous_state, previous_action = self._previous
            reward = reward_of(previous_state, previous_action)
            if self.learn:
                td_error = self.learner.update(previous_state, int(previous_action), reward, state)
        index = self.learner.select(state) if self.learn else self.learner.greedy(state)
        return index, reward, td_error

    def _forget(self):
        """No update bridges two trips (each starts from a reset tank)."""
        self._previous = None


class LevelPlanner(QLearningLoop):

    def __init__(self, learner=None, event_config=None, learn=True, seed=None):
        super().__init__(learner or QLearner(N_LEVEL_STATES, len(LevelAction), seed=seed), learn)
        self.events = EventExtractor(event_config)

    def observe_ir(self, front, left, right):
        return self.events.add_ir(front, left, right)

    def observe_accel(self, forward):
        return self.events.add_accel(forward)

    def decide(self):
        state = self.events.state()
        bumped = self.events.bumped()
        index, reward, td_error = self._step(state, lambda s, a: level_reward(
            a, s, state, bumped, cornering=self.events.wall_ahead()))
        action = LevelAction(index)
        self._previous = (state, action)
        return PlannerStep(action=action, state=state, reward=reward, td_error=td_error,
                           bumped=bumped)

    def end_trip(self):
        self._forget()
        self.events.reset()
