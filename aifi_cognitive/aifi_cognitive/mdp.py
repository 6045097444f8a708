"""The level MDP Gamma_l of the tank border exploration task (sections 6.4.2, 6.5.2).

* States cs_l: the four level states of Table 6.1
  (:func:`aifi_cognitive.events.level_state`).
* Actions la: the level behaviours WD, FLW, AO, FW (``LevelAction``; FW,
  find-wall, is the one the real fish used in Figure 6.7).
* Rewards r_{t+1} for a transition (cs_l(t), la(t), cs_l(t+1)), whose
  expectation is R_l of equation 6.12: :func:`level_reward`.

The vertical MDP Gamma_v has depth-control actions va that "change the
parameters of the behaviours which control the swimming depth, for example
keep-level behaviour" (section 6.4.1): :class:`VerticalAction` moves
keep-level's desired depth by one step. The tank border task has no
vertical actions (keep-level is enough, section 6.5.2).
"""

import enum
import numbers

import numpy as np

from aifi_msgs_py.enums import LevelAction

from .events import N_LEVEL_STATES, check_state

LEVEL_ACTIONS = tuple(LevelAction)
N_LEVEL_ACTIONS = len(LEVEL_ACTIONS)
LEVEL_ACTION_NAMES = tuple(action.name for action in LEVEL_ACTIONS)

# The rewards of section 6.5.2.
REWARD_KEEPS_FOLLOWING = 1.0
REWARD_LOSES_WALL = -1.0
REWARD_BUMP = -3.0
REWARD_OTHER = 0.0


def optimistic_initial_q(gamma):
    """The largest discounted return of the level MDP, ``r_max / (1 - gamma)`` with r_max
    :data:`REWARD_KEEPS_FOLLOWING`: a table started there (Algorithm 6.2 line 1 allows any
    start) tries every action in every state until its value has come down to what it earns
    (optimistic initial values, Sutton & Barto 2018, section 2.6)."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f'gamma = {gamma!r} must be in [0, 1) for a finite largest return')
    return REWARD_KEEPS_FOLLOWING / (1.0 - gamma)


class VerticalAction(enum.IntEnum):
    """Depth-control actions va of the vertical MDP: move keep-level's desired depth."""

    DEEPER = 0
    HOLD = 1
    SHALLOWER = 2

    @property
    def depth_sign(self):
        """+1, 0 or -1: the sign of the desired-depth change (depth is positive down)."""
        return {VerticalAction.DEEPER: 1, VerticalAction.HOLD: 0,
                VerticalAction.SHALLOWER: -1}[self]


VERTICAL_ACTIONS = tuple(VerticalAction)
N_VERTICAL_ACTIONS = len(VERTICAL_ACTIONS)


def state_has_wall_right(state):
    """Whether level state ``state`` has bv1 = 1 (states 2 and 3 of Table 6.1)."""
    check_state('state', state, N_LEVEL_STATES)
    return state in (2, 3)


def _level_action(action):
    if isinstance(action, bool) or not isinstance(action, numbers.Integral):
        raise ValueError(f'action = {action!r} is not a level action')
    try:
        return LevelAction(action)
    except ValueError:
        known = ', '.join(f'{a.name}={a.value}' for a in LevelAction)
        raise ValueError(f'action = {action!r} is not a level action ({known})') from None


def level_reward(action, previous_state, state, bumped, cornering=False):
    """The reward r_{t+1} of section 6.5.2 for taking ``action`` in ``previous_state``.

    * r = -3 "when there is a bumping between the wall and Aifi", whatever
      the action; it takes precedence over the others.
    * r = +1 "when the fish in the follow-wall behaviour keeps following the
      wall": action FLW and the new state is 3 (wall on the right, in range).
    * r = -1 "when the fish in the follow-wall behaviour loses the wall to
      follow": action FLW, ``previous_state`` had the wall on the right
      (bv1 = 1) and ``state`` has not.
    * r = 0 "for other situations", including FLW ending in state 2.

    Why state 2 (wall on the right, out of range) earns 0 and not +1: the
    task is to "follow tank walls in an appointed distance", the chapter
    measures the learning by the RMS error to the desired path (Figure
    6.6), and bv2 is the only event about that distance. Rewarding state 2
    too would make the reward blind to bv2 (any distance up to the IR's
    range would pay the same). It is not -1 either: the wall is still on
    the right, so it is not lost.

    ``bumped`` is the bump event since the previous decision
    (:meth:`aifi_cognitive.events.EventExtractor.bumped`).

    ``cornering`` (the front IR saw a wall in the recent history,
    :meth:`~aifi_cognitive.events.EventExtractor.wall_ahead`): at an inside
    corner follow-wall turns to the next wall and the right IR leaves the
    old one for a moment. That is the wall handed over, not lost, so it is
    not punished (r = 0). Without this, every corner of every lap costs the
    one action that follows walls a -1, and with alpha = 0.5 and
    epsilon = 0.01 one such corner is enough to make the planner stop
    choosing follow-wall for good.
    """
    action = _level_action(action)
    check_state('previous_state', previous_state, N_LEVEL_STATES)
    check_state('state', state, N_LEVEL_STATES)
    if not isinstance(bumped, (bool, np.bool_)):
        raise ValueError(f'bumped = {bumped!r} is not a bool')
    if bumped:
        return REWARD_BUMP
    if action is LevelAction.FLW:
        if state == 3:
            return REWARD_KEEPS_FOLLOWING
        if (state_has_wall_right(previous_state) and not state_has_wall_right(state)
                and not cornering):
            return REWARD_LOSES_WALL
    return REWARD_OTHER
