"""What touches what in the tank, and what each touch counts as.

The simulator's pymunk shapes carry a collision type (a fish's shapes, the
walls, the obstacles, the submerged obstacles); :class:`ContactRules` installs
the handlers that decide, for each contact of a fish, whether the bodies
collide and what the fish's record counts: a *bump* for the head and the
rigid tail links, a *fin touch* for the caudal fin. A fish passes over a
submerged obstacle whose top is below its underside, and over or under
another fish whose outline does not reach its depth (each shape spans its
own height about its fish's depth). Coming together in depth while two
shapes overlap in plan is a bump as a contact in plan is; docs/physics.md
says what is left out (the vertical model does not stop a fish on another).
"""

import dataclasses
import math
from typing import Optional

from aifi_msgs_py import readings
from aifi_sim.fish import FISH_COLLISION_TYPE

WALL_COLLISION_TYPE = 2
OBSTACLE_COLLISION_TYPE = 3
SUBMERGED_COLLISION_TYPE = 4
_STRUCK = {WALL_COLLISION_TYPE: 'wall', OBSTACLE_COLLISION_TYPE: 'obstacle',
           SUBMERGED_COLLISION_TYPE: 'obstacle', FISH_COLLISION_TYPE: 'fish'}


@dataclasses.dataclass(frozen=True)
class FishContact:
    """A bump between two fish, as one of them felt it."""

    time: float        # simulated s
    other: str         # the other fish's name
    part: int          # this fish's shape that touched: 0 the head, 1 and 2 the rigid tail links
    other_part: int    # the other fish's shape: 0 the head, 1 and 2 the rigid links, 3 its fin
    # How long before the bump (s) each had first seen the other on a horizontal IR (the
    # nearest thing a reading was of) within the sensors' SIGHT_MEMORY; None: not in it.
    saw_other_s: Optional[float] = None
    seen_by_other_s: Optional[float] = None


@dataclasses.dataclass(frozen=True)
class ObstacleContact:
    """A bump of a fish with an obstacle (a post, a box, a moving or a submerged one)."""

    time: float        # simulated s
    part: int          # the fish's shape that struck: 0 the head, 1 and 2 the rigid tail links
    obstacle: str      # which obstacle (``obstacle N``, its place in the tank file's lists)
    # How long before the bump (s) a horizontal IR of the fish first read that obstacle (the
    # nearest thing a reading was of) within the sensors' SIGHT_MEMORY; None: not in it.
    saw_s: Optional[float] = None


class ContactRules:
    """The collision handlers of one simulator's space.

    ``shape_owner``: pymunk shape of a fish -> its simulator entry (``fish``, ``sensors``
    and the bump record); ``submerged_tops``: submerged obstacle's shape -> its top (m
    below the surface); ``clock()``: the simulated time to stamp a bump with;
    ``obstacle_names``: pymunk shape of an obstacle (submerged ones too) -> its name."""

    def __init__(self, shape_owner, submerged_tops, clock, obstacle_names=None):
        self.shape_owner = shape_owner
        self.submerged_tops = submerged_tops
        self.clock = clock
        self.obstacle_names = obstacle_names or {}

    def install(self, space):
        for kind in (WALL_COLLISION_TYPE, OBSTACLE_COLLISION_TYPE):
            space.on_collision(FISH_COLLISION_TYPE, kind, begin=self._on_bump)
        for other, apart in ((FISH_COLLISION_TYPE, self._fish_apart),
                             (SUBMERGED_COLLISION_TYPE, self._fish_passes_over)):
            begin, pre_solve, separate = self._passable(apart)
            space.on_collision(FISH_COLLISION_TYPE, other, begin=begin, pre_solve=pre_solve,
                               separate=separate)

    def _fish_passes_over(self, arbiter):
        """Whether the fish of this contact has its underside above the submerged shape's top."""
        fish_shape, other = arbiter.shapes
        entry = self.shape_owner.get(fish_shape)
        if entry is None:
            fish_shape, other = other, fish_shape
            entry = self.shape_owner[fish_shape]
        fish = entry.fish
        return fish.depth + fish.config.head_height / 2 <= self.submerged_tops[other]

    def _fish_apart(self, arbiter):
        """Whether the two fish's shapes of this contact, which overlap in the level plane,
        are apart in depth: their vertical extents (each shape's height about its fish's
        depth) do not overlap, and one passes over or under the other."""
        first, second = arbiter.shapes
        a, b = self.shape_owner[first].fish, self.shape_owner[second].fish
        reach = (a.heights[a.shapes.index(first)] + b.heights[b.shapes.index(second)]) / 2
        return abs(a.depth - b.depth) >= reach

    def _passable(self, apart):
        """The begin, pre_solve and separate handlers of a contact that one shape may pass
        over or under (``apart(arbiter)``, asked at every step of the contact): while the
        shapes are apart in depth they do not collide; a contact that begins together in
        depth is a bump, and so is one that comes together while the shapes overlap in plan
        (a fish sinking or rising onto the other). One that comes apart (a fish rising
        clear) stops colliding. Begin never rejects the contact: chipmunk would then ignore
        the pair until it separates in plan, and a fish could sink straight through
        another."""
        held_apart = set()   # shape pairs in contact in plan and, when last asked, apart

        def pair(arbiter):
            first, second = arbiter.shapes
            return frozenset((id(first), id(second)))

        def begin(arbiter, space, data):
            if apart(arbiter):
                held_apart.add(pair(arbiter))
            else:
                self._on_bump(arbiter, space, data)

        def pre_solve(arbiter, space, data):
            if apart(arbiter):
                arbiter.process_collision = False   # this step only
                held_apart.add(pair(arbiter))
            elif held_apart and pair(arbiter) in held_apart:   # no key built while none is held
                held_apart.discard(pair(arbiter))
                self._on_bump(arbiter, space, data)

        def separate(arbiter, space, data):
            held_apart.discard(pair(arbiter))
        return begin, pre_solve, separate

    def _on_bump(self, arbiter, space, data):
        """Count a contact: a *bump* for the head and the rigid tail links, a *fin touch*
        for the caudal fin, which is a soft, flexible plate on the real fish (it
        brushes along a wall rather than striking it, and neither the front IR nor
        the accelerometer would feel it)."""
        first, second = arbiter.shapes
        now = self.clock()
        for shape, other in ((first, second), (second, first)):
            entry = self.shape_owner.get(shape)
            if entry is None:
                continue
            if shape is entry.fish.shapes[-1]:
                entry.fin_touches += 1
            else:
                entry.bumps += 1
                kind = _STRUCK.get(other.collision_type, 'obstacle')
                entry.bump_kinds[kind] += 1
                entry.last_bump_time = now
                entry.bump_log.append(self._bump(entry, shape, other, kind, now,
                                                 _contact_point(arbiter, shape is first)))

    def _bump(self, entry, shape, other, kind, now, point):
        """The :class:`~aifi_msgs_py.readings.Bump` of ``entry``'s ``shape`` striking
        ``other``: which obstacle or fish, and when each had first seen the other."""
        what = other_part = saw = seen_by = None
        obstacle = self.obstacle_names.get(other)
        struck = self.shape_owner.get(other)
        if obstacle is not None:
            what, saw = obstacle, entry.sensors.first_saw(obstacle, now)
        elif struck is not None:
            what, other_part = struck.fish.name, struck.fish.shapes.index(other)
            saw = entry.sensors.first_saw(struck.fish.name, now)
            seen_by = struck.sensors.first_saw(entry.fish.name, now)
        return readings.Bump(stamp=now, part=entry.fish.shapes.index(shape), struck=kind,
                             x=point[0], y=point[1], depth=entry.fish.depth, what=what,
                             other_part=other_part, saw_s=saw, seen_by_other_s=seen_by)


def obstacle_contacts(bump_log):
    """The bumps of ``bump_log`` (:class:`~aifi_msgs_py.readings.Bump` s, as the simulator
    keeps them or ``ground_truth/bumps`` carries them) with a named obstacle (every
    obstacle of the tank file is named: in the level plane or submerged), as
    :class:`ObstacleContact`."""
    return [ObstacleContact(b.stamp, b.part, b.what, b.saw_s) for b in bump_log
            if b.struck == 'obstacle' and b.what is not None]


def fish_contacts(bump_log):
    """The bumps of ``bump_log`` with another fish, as :class:`FishContact`."""
    return [FishContact(b.stamp, b.what, b.part, b.other_part, b.saw_s, b.seen_by_other_s)
            for b in bump_log if b.struck == 'fish']


def _contact_point(arbiter, first):
    """Where the contact is, in the tank frame (m): on the fish's shape (the arbiter's
    ``first`` or second), its deepest contact point; (nan, nan) if chipmunk gives none."""
    points = arbiter.contact_point_set.points
    if not points:
        return (math.nan, math.nan)
    deepest = min(points, key=lambda p: p.distance)
    point = deepest.point_a if first else deepest.point_b
    return (point.x, point.y)
