"""Names of swim patterns, behaviours and cognitive-layer actions.

The string values are what travels on ``swim_pattern/command``,
``behaviour/command`` and friends (std_msgs/String), so they are part of the
interface contract: rename nothing without an issue.
"""

import enum


class SwimPattern(str, enum.Enum):
    """Primary swim patterns of the swim-pattern layer (chapter section 6.1).

    Ours, beside the chapter's: ``level``, the neutral vertical set-point
    (pump and CoG centred) keep_level needs between ascents and descents; and
    ``cruise_veer_left/right``, cruise-in-turning with a small offset: a wide
    turn that keeps the tail near the centre line, for easing off a wall
    the fish is too close to, where the tight turn would pivot the tail into it.
    """

    CRUISE_STRAIGHT = 'cruise_straight'
    CRUISE_TURN_LEFT = 'cruise_turn_left'
    CRUISE_TURN_RIGHT = 'cruise_turn_right'
    CRUISE_VEER_LEFT = 'cruise_veer_left'
    CRUISE_VEER_RIGHT = 'cruise_veer_right'
    SHARP_TURN_LEFT = 'sharp_turn_left'
    SHARP_TURN_RIGHT = 'sharp_turn_right'
    ASCENT = 'ascent'
    DESCENT = 'descent'
    LEVEL = 'level'
    STOP = 'stop'

    @classmethod
    def parse(cls, name):
        """Return the pattern called ``name``; ``ValueError`` naming it otherwise."""
        return _parse(cls, name)

    @property
    def is_vertical(self):
        """ascent, descent and level drive the pump and CoG; the others drive the tail."""
        return self in (SwimPattern.ASCENT, SwimPattern.DESCENT, SwimPattern.LEVEL)

    @property
    def is_finite(self):
        """Sharp turns end by themselves (and report ``swim_pattern/done``)."""
        return self in (SwimPattern.SHARP_TURN_LEFT, SwimPattern.SHARP_TURN_RIGHT)


class Behaviour(str, enum.Enum):
    """Behaviours of the behaviour layer (chapter sections 6.1 and 6.5.2)."""

    AVOID_OBSTACLE = 'avoid_obstacle'
    FOLLOW_WALL = 'follow_wall'
    FIND_WALL = 'find_wall'
    WANDER = 'wander'
    KEEP_LEVEL = 'keep_level'
    SEEK_GOAL = 'seek_goal'
    STOP = 'stop'

    @classmethod
    def parse(cls, name):
        return _parse(cls, name)


class LevelAction(enum.IntEnum):
    """Level-plane actions ``la_i`` of the cognitive layer (section 6.5.2).

    The integer is the column of the level Q-table. Find-wall is the fourth
    action the real fish used in Figure 6.7 ("it selects the find-wall
    behaviour and executes it until reaching the left wall").
    """

    WD = 0   # wander
    FLW = 1  # follow wall (wall on the right)
    AO = 2   # avoid obstacle, limited to the level plane
    FW = 3   # find wall

    @property
    def behaviour(self):
        return _LEVEL_ACTION_BEHAVIOUR[self]


_LEVEL_ACTION_BEHAVIOUR = {
    LevelAction.WD: Behaviour.WANDER,
    LevelAction.FLW: Behaviour.FOLLOW_WALL,
    LevelAction.AO: Behaviour.AVOID_OBSTACLE,
    LevelAction.FW: Behaviour.FIND_WALL,
}


def _parse(enum_cls, name):
    if isinstance(name, enum_cls):
        return name
    try:
        return enum_cls(name)
    except ValueError:
        known = ', '.join(member.value for member in enum_cls)
        raise ValueError(
            f'unknown {enum_cls.__name__} {name!r}; known: {known}') from None
