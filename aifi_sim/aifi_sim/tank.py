"""The tank: walls, static obstacles, moving obstacles and a uniform current.

A tank file is YAML::

    tank: {length: 3.0, width: 2.0, depth: 1.0}     # metres; x along length
    current: [0.0, 0.0]                              # uniform water velocity (m/s)
    static_obstacles:                                # posts and blocks
      - {shape: circle, x: 1.5, y: 0.2, radius: 0.05}
      - {shape: box, x: 2.0, y: 1.0, length: 0.3, width: 0.1, yaw: 0.0}
      - {shape: box, x: 1.0, y: 0.3, length: 0.6, width: 0.6, top: 0.7}  # submerged
    moving_obstacles:                                # "other fishes", looped paths
      - {radius: 0.08, speed: 0.1, waypoints: [[0.5, 0.5], [2.5, 0.5]]}

Every key is optional; what is missing takes the default tank's value (3.0 x
2.0 x 1.0 m, still water, no obstacles). Wherever a tank file is asked for, a
shipped tank's name (:func:`shipped_tanks`: ``border_obstacle``,
``cruise_lane``, ...) does as well as a path; ``docs/tanks.md`` documents
every key. The frame is the one of
:mod:`aifi_msgs_py.readings`: the tank spans x in [0, length], y in [0, width].
"""

import dataclasses
import math
from pathlib import Path
from typing import Optional, Tuple

import yaml

TANKS_DIR = Path(__file__).with_name('tanks')
DEFAULT_TANK_FILE = TANKS_DIR / 'default.yaml'
# The evaluation's tanks (aifi evaluate): none of them was learned or tuned on.
MATRIX_DIR = TANKS_DIR / 'matrix'


def shipped_tanks():
    """The names of the tank files shipped with ``aifi_sim`` (``default``, ``border_obstacle``, ...)."""
    return sorted(p.stem for p in TANKS_DIR.glob('*.yaml'))


def resolve_tank_file(tank):
    """The path of ``tank``: a path as given, or a shipped tank's name (with or without
    ``.yaml``) when no such path exists; ``None`` or ``''`` is the default tank."""
    if tank is None or str(tank) == '':
        return DEFAULT_TANK_FILE
    path = Path(tank).expanduser()
    if not path.exists() and len(path.parts) == 1:
        for candidate in (TANKS_DIR / path.name, TANKS_DIR / f'{path.name}.yaml'):
            if candidate.is_file():
                return candidate
    return path


class TankFileError(ValueError):
    """A tank file that cannot be used; the message names the file and the key."""


@dataclasses.dataclass(frozen=True)
class CircleObstacle:
    """A round post; ``top`` (m below the surface) makes it submerged: see :class:`Tank`."""

    x: float
    y: float
    radius: float
    top: Optional[float] = None

    def distance(self, x, y):
        """Distance (m) of the point (x, y) from the post's surface; negative inside it."""
        return math.hypot(x - self.x, y - self.y) - self.radius


@dataclasses.dataclass(frozen=True)
class BoxObstacle:
    """A block; ``top`` (m below the surface) makes it submerged: see :class:`Tank`."""

    x: float
    y: float
    length: float
    width: float
    yaw: float = 0.0
    top: Optional[float] = None

    def corners(self):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hl, hw = self.length / 2, self.width / 2
        return [(self.x + c * dx - s * dy, self.y + s * dx + c * dy)
                for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]

    def distance(self, x, y):
        """Distance (m) of the point (x, y) from the box's surface; negative inside it
        (the depth to the nearest side)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        along, across = c * (x - self.x) + s * (y - self.y), -s * (x - self.x) + c * (y - self.y)
        out_x, out_y = abs(along) - self.length / 2, abs(across) - self.width / 2
        if out_x <= 0 and out_y <= 0:
            return max(out_x, out_y)
        return math.hypot(max(out_x, 0.0), max(out_y, 0.0))


@dataclasses.dataclass(frozen=True)
class MovingObstacle:
    radius: float
    speed: float
    waypoints: Tuple[Tuple[float, float], ...]

    def distance(self, x, y):
        """The closest (m) the obstacle's surface comes to the point (x, y) anywhere on its
        looped path (the last waypoint back to the first); negative on the path."""
        points = self.waypoints
        return min(_segment_distance(x, y, a, b)
                   for a, b in zip(points, points[1:] + points[:1])) - self.radius


def _segment_distance(x, y, a, b):
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / length2))
    return math.hypot(x - (ax + t * dx), y - (ay + t * dy))


@dataclasses.dataclass(frozen=True)
class Tank:
    """The tank; see the module docstring for the file.

    A static obstacle with a ``top`` is submerged: it rises from the bottom to ``top``
    (m below the surface). The level plane is 2-D, so such an obstacle is a column
    whose presence depends on the fish's depth: a fish collides with it, and the
    horizontal IRs see it, only while the fish's underside (``depth + head_height /
    2``) is below its top, for the collision, or the IR's own depth (the fish's) is,
    for the IRs; above it, it is the floor the down IR sees and the fish may not sink
    through (:meth:`floor_depth`).
    """

    length: float = 3.0
    width: float = 2.0
    depth: float = 1.0
    current: Tuple[float, float] = (0.0, 0.0)
    static_obstacles: tuple = ()
    moving_obstacles: tuple = ()
    source: str = '<default tank>'

    def contains(self, x, y, margin=0.0):
        return margin <= x <= self.length - margin and margin <= y <= self.width - margin

    @property
    def submerged_obstacles(self):
        return tuple(o for o in self.static_obstacles if o.top is not None)

    def floor_depth(self, x, y):
        """Depth (m) of what is below the point (x, y): the tank bottom, or the top of a
        submerged obstacle the point is over."""
        return self.floor_under(x, y)[0]

    def floor_under(self, x, y):
        """(depth, which) of what is below the point (x, y): the tank bottom, (depth, None),
        or the highest top of the submerged obstacles the point is over, with that
        obstacle's place in ``static_obstacles``."""
        floor, which = self.depth, None
        for number, obstacle in enumerate(self.static_obstacles):
            if obstacle.top is not None and obstacle.top < floor and obstacle.distance(x, y) <= 0:
                floor, which = obstacle.top, number
        return floor, which


def load_tank(path=None):
    """Read a tank file, or a shipped tank by name (``None``: the built-in default tank)."""
    path = resolve_tank_file(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise TankFileError(f'tank file {path}: cannot read ({exc.strerror}); a shipped tank '
                            f'is one of {", ".join(shipped_tanks())}') from None
    except UnicodeDecodeError as exc:
        raise TankFileError(f'tank file {path}: not a text file ({exc.reason})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise TankFileError(f'tank file {path}: not valid YAML ({exc})') from None
    return tank_from_dict(data or {}, source=str(path))


def tank_from_dict(data, source='<dict>'):
    """Build and check a :class:`Tank`; ``TankFileError`` names ``source`` and the key."""
    read = _TankReader(source)
    if not isinstance(data, dict):
        read.fail('<top>', 'the file must hold a mapping')
    unknown = set(data) - {'tank', 'current', 'static_obstacles', 'moving_obstacles'}
    if unknown:
        read.fail(', '.join(sorted(unknown)), 'unknown key')
    box = data.get('tank', {}) or {}
    if not isinstance(box, dict):
        read.fail('tank', 'must be a mapping with length, width, depth')
    read.length = read.number(box.get('length', 3.0), 'tank.length', positive=True)
    read.width = read.number(box.get('width', 2.0), 'tank.width', positive=True)
    read.depth = read.number(box.get('depth', 1.0), 'tank.depth', positive=True)
    current = read.point(data.get('current', [0.0, 0.0]), 'current')
    static = [read.static_obstacle(item, f'static_obstacles[{i}]')
              for i, item in enumerate(data.get('static_obstacles', []) or [])]
    moving = [read.moving_obstacle(item, f'moving_obstacles[{i}]')
              for i, item in enumerate(data.get('moving_obstacles', []) or [])]
    return Tank(length=read.length, width=read.width, depth=read.depth, current=current,
                static_obstacles=tuple(static), moving_obstacles=tuple(moving), source=source)


class _TankReader:
    """The checks of :func:`tank_from_dict`, each raising ``TankFileError`` naming the
    source and the key; ``length``, ``width`` and ``depth`` once the tank's are read."""

    def __init__(self, source):
        self.source = source
        self.length = self.width = self.depth = None

    def fail(self, key, why):
        raise TankFileError(f'tank file {self.source}: {key}: {why}')

    def number(self, value, key, positive=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, f'{value!r} is not a finite number')
        if positive and value <= 0:
            self.fail(key, f'{value!r} must be positive')
        return float(value)

    def point(self, value, key):
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            self.fail(key, f'{value!r} is not a pair [x, y]')
        return (self.number(value[0], f'{key}[0]'), self.number(value[1], f'{key}[1]'))

    def inside(self, x, y, key):
        if not (0 <= x <= self.length and 0 <= y <= self.width):
            self.fail(key, f'({x}, {y}) is outside the {self.length} x {self.width} m tank')

    def static_obstacle(self, item, key):
        """A circle or a box, inside the tank, its top (if any) above the tank's bottom."""
        if not isinstance(item, dict):
            self.fail(key, 'must be a mapping')
        shape = item.get('shape', 'circle')
        x, y = self.number(item.get('x'), f'{key}.x'), self.number(item.get('y'), f'{key}.y')
        self.inside(x, y, key)
        top = item.get('top')
        if top is not None:
            top = self.number(top, f'{key}.top', positive=True)
            if top >= self.depth:
                self.fail(f'{key}.top',
                          f'{top} m is not above the bottom of the {self.depth} m deep tank')
        known = {'shape', 'x', 'y', 'top'} | ({'radius'} if shape == 'circle' else
                                               {'length', 'width', 'yaw'})
        unknown = set(item) - known
        if shape in ('circle', 'box') and unknown:
            self.fail(f'{key}.{sorted(unknown)[0]}', f'unknown key for a {shape}')
        if shape == 'circle':
            return CircleObstacle(x, y, self.number(item.get('radius'), f'{key}.radius', True),
                                  top=top)
        if shape == 'box':
            return BoxObstacle(
                x, y, self.number(item.get('length'), f'{key}.length', True),
                self.number(item.get('width'), f'{key}.width', True),
                self.number(item.get('yaw', 0.0), f'{key}.yaw'), top=top)
        self.fail(f'{key}.shape', f'{shape!r} is neither circle nor box')

    def moving_obstacle(self, item, key):
        """A circle driven along at least two waypoints, all inside the tank."""
        if not isinstance(item, dict):
            self.fail(key, 'must be a mapping')
        waypoints = item.get('waypoints')
        if not isinstance(waypoints, (list, tuple)) or len(waypoints) < 2:
            self.fail(f'{key}.waypoints', 'needs at least two [x, y] points')
        points = tuple(self.point(p, f'{key}.waypoints[{j}]') for j, p in enumerate(waypoints))
        for j, (x, y) in enumerate(points):
            self.inside(x, y, f'{key}.waypoints[{j}]')
        return MovingObstacle(
            radius=self.number(item.get('radius', 0.08), f'{key}.radius', True),
            speed=self.number(item.get('speed', 0.1), f'{key}.speed', True),
            waypoints=points)
