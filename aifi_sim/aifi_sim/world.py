"""The simulator core: a tank with one or more fish, stepped at a fixed rate.

:class:`Simulator` owns the pymunk space, the fish, the moving obstacles and
the sensor schedule. Time is an integer count of physics steps (``tick``),
so simulated time never drifts and a seed fixes the whole run: every source
of randomness is a :class:`~aifi_sim.noise.GaussianNoise` stream seeded from
``(seed, fish name)``, and pymunk is deterministic for a given sequence of
calls.

Each sensor samples on the physics steps that are multiples of its period
(``physics_rate / rate``, rounded); its readings go to the fish's
``latest`` dict and, when a consumer asked for them (``queue_readings``),
to ``outbox`` in time order, which is what ``sim_node`` publishes.
``Simulator(sample_sensors=False)`` steps the physics alone: no sensor is
sampled (``drain`` returns nothing, ``latest`` has nothing), while
``ground_truth`` still reads the fish on demand (``aifi bench``'s
``sim_physics_rtf``).

Minimal use::

    sim = Simulator(seed=1)
    sim.set_tail_targets('aifi', [0.2, 0.3, 0.4])
    sim.advance(2.0)
    truth = sim.ground_truth('aifi')
"""

import dataclasses
import functools
import math

import pymunk
from pymunk._chipmunk import lib as _cp

from aifi_msgs_py import readings
from aifi_msgs_py.settings import validate
from aifi_sim import config as sim_config
from aifi_sim.contacts import (OBSTACLE_COLLISION_TYPE, SUBMERGED_COLLISION_TYPE,
                               WALL_COLLISION_TYPE, ContactRules, fish_contacts,
                               obstacle_contacts)
from aifi_sim.fish import SimulatedFish
from aifi_sim.noise import GaussianNoise
from aifi_sim.sensors import SUBMERGED_CATEGORY, FishSensors, OtherFishPart
from aifi_sim.tank import BoxObstacle, CircleObstacle, Tank

_get_position = _cp.cpBodyGetPosition
_get_velocity = _cp.cpBodyGetVelocity
_get_angle = _cp.cpBodyGetAngle
_get_angular_velocity = _cp.cpBodyGetAngularVelocity
_set_velocity = _cp.cpBodySetVelocity

SENSOR_KINDS = ('ir_front', 'ir_left', 'ir_right', 'ir_down', 'imu', 'pressure',
                'joint_states', 'battery', 'ground_truth')
# The sampling schedule repeats every lcm(periods) ticks; the plan of each sampling
# tick (the kinds due, the ticks to the next) is cached by its phase in that cycle
# when the cycle is at most this long (any default: 200 ticks).
_PLAN_CYCLE_LIMIT = 100_000
_KIND_RATE = {'ir_front': 'ir_rate', 'ir_left': 'ir_rate', 'ir_right': 'ir_rate',
              'ir_down': 'ir_rate', 'imu': 'imu_rate', 'pressure': 'pressure_rate',
              'joint_states': 'joint_states_rate', 'battery': 'battery_rate',
              'ground_truth': 'ground_truth_rate'}


@dataclasses.dataclass
class FishSetup:
    """A fish to put in the tank, and where (the head's centre; depth below the surface)."""

    name: str = 'aifi'
    x: float = 1.5
    y: float = 1.0
    yaw: float = 0.0
    depth: float = 0.5


class _Entry:
    """A fish with its sensors, schedule, outbox and bump record."""

    def __init__(self, fish, sensors):
        self.fish = fish
        self.sensors = sensors
        self.latest = {}
        self.outbox = []
        self.queue_readings = False
        self.samplers = {}   # kind -> reading at a stamp (Simulator._samplers)
        self.bumps = 0
        self.bump_kinds = {'wall': 0, 'obstacle': 0, 'fish': 0}   # what each bump struck
        self.fin_touches = 0
        self.last_bump_time = None
        self.bump_log = []   # every bump, an aifi_msgs_py.readings.Bump (what and where)


class Simulator:
    """A tank, its fish and its obstacles; see the module docstring.

    Arguments:
        tank: a :class:`~aifi_sim.tank.Tank` (default: 3.0 x 2.0 x 1.0 m, empty).
        fish: the :class:`FishSetup` of each fish (default: one fish ``aifi``
            in the middle of the tank, facing +x).
        fish_config, sensor_config, physics: the settings of
            :mod:`aifi_sim.config`; validated here.
        seed: fixes every noise sample.
        start_time: simulated time at tick 0 (s); a driver that rebuilds the
            world keeps its clock running by passing the time it had reached.
        sample_sensors: False steps the physics alone (see the module docstring);
            the trajectory is the same either way.
    """

    def __init__(self, tank=None, fish=None, fish_config=None, sensor_config=None,
                 physics=None, seed=0, start_time=0.0, sample_sensors=True):
        self.tank = tank or Tank()
        self.setups = [dataclasses.replace(f) for f in (fish or [FishSetup()])]
        names = [f.name for f in self.setups]
        if len(set(names)) != len(names):
            raise ValueError(f'fish names must be unique, got {names}')
        self.fish_config = validate(fish_config or sim_config.FishConfig())
        self.sensor_config = validate(sensor_config or sim_config.SensorConfig())
        self.physics = validate(physics or sim_config.PhysicsConfig())
        self.dt = 1.0 / self.physics.physics_rate
        self.seed = seed
        self.start_time = float(start_time)
        self.sample_sensors = bool(sample_sensors)
        self.reset()

    # -- building -------------------------------------------------------------

    def reset(self, seed=None, setups=None):
        """Rebuild the tank and every fish from scratch (same seed: same run)."""
        if seed is not None:
            self.seed = seed
        if setups is not None:
            self.setups = [dataclasses.replace(f) for f in setups]
        for setup in self.setups:
            if not self.tank.contains(setup.x, setup.y):
                raise ValueError(f'start of fish {setup.name!r} ({setup.x}, {setup.y}) '
                                 f'is outside the tank')
        self.tick = 0
        space = pymunk.Space()
        space.iterations = self.physics.solver_iterations
        self.space = space
        self._build_tank()
        self.entries = {}
        self._fishes = []
        self._shape_owner = {}
        for group, setup in enumerate(self.setups, start=1):
            fish = SimulatedFish(space, setup.name, self.fish_config, group, setup.x,
                                 setup.y, setup.yaw, setup.depth, self.tank.depth, self.dt)
            noise = GaussianNoise(f'{self.seed}:{setup.name}')
            entry = _Entry(fish, FishSensors(space, fish, self.sensor_config, noise))
            entry.sensors.submerged = tuple(self._submerged_tops.items())
            fish.floor = self.tank.floor_depth(setup.x, setup.y)
            self.entries[setup.name] = entry
            self._fishes.append(fish)
            for shape in fish.shapes:
                self._shape_owner[shape] = entry
        for entry in self.entries.values():
            entry.sensors.fish_shapes = {
                shape._shape: OtherFishPart(other.fish.name, other.fish, height / 2)
                for other in self.entries.values() if other is not entry
                for shape, height in zip(other.fish.shapes, other.fish.heights)}
        by_handle = {shape._shape: name for shape, name in self._obstacle_names.items()}
        for entry in self.entries.values():
            entry.sensors.obstacle_shapes = by_handle   # read only: one map for every fish
        ContactRules(self._shape_owner, self._submerged_tops, lambda: self.time,
                     self._obstacle_names).install(space)
        rate = self.physics.physics_rate
        self._periods = {kind: max(1, round(rate / getattr(self.sensor_config, attr)))
                         for kind, attr in _KIND_RATE.items()}
        self._cycle = math.lcm(*self._periods.values())
        self._plans = {}
        for entry in self.entries.values():
            entry.samplers = self._samplers(entry)
        space.step(0.0)  # pymunk's checks of every body; chipmunk skips a zero step
        if self.sample_sensors:
            self._sample_all()
        else:
            self._next_sample_tick = math.inf

    def _samplers(self, entry):
        """Each kind's reading of ``entry``'s fish at a stamp (what ``_sample`` calls)."""
        s = entry.sensors
        dt, joint_period = self.dt, self._periods['joint_states'] * self.dt
        return {'ir_front': functools.partial(s.ir, 'front'),
                'ir_left': functools.partial(s.ir, 'left'),
                'ir_right': functools.partial(s.ir, 'right'),
                'ir_down': functools.partial(s.ir, 'down'),
                'imu': s.imu,
                'pressure': s.pressure,
                'joint_states': lambda stamp: s.joint_states(stamp, dt, joint_period),
                'battery': s.battery,
                'ground_truth': functools.partial(self._truth, entry)}

    def _build_tank(self):
        t = self.tank
        static = self.space.static_body
        self._submerged_tops = {}   # pymunk shape -> its top (m below the surface), for
        # the collisions (the fish passes over) and the horizontal IRs (sensors)
        # Wall segments are rounded: set them back by their radius so that the
        # water side of each wall lies exactly on the tank's boundary.
        r = 0.01
        corners = [(-r, -r), (t.length + r, -r), (t.length + r, t.width + r), (-r, t.width + r)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            wall = pymunk.Segment(static, a, b, r)
            wall.collision_type = WALL_COLLISION_TYPE
            wall.friction = 0.3
            self.space.add(wall)
        # every obstacle by name (submerged ones too), for scoring: ``obstacle N``, N counted
        # over the tank file's static, then moving, obstacles
        self._obstacle_names = {}
        for number, obstacle in enumerate(t.static_obstacles):
            if isinstance(obstacle, CircleObstacle):
                shape = pymunk.Circle(static, obstacle.radius, (obstacle.x, obstacle.y))
            elif isinstance(obstacle, BoxObstacle):
                shape = pymunk.Poly(static, obstacle.corners())
            else:  # pragma: no cover - tank_from_dict only builds the two
                raise TypeError(obstacle)
            shape.collision_type = OBSTACLE_COLLISION_TYPE
            if obstacle.top is not None:
                shape.collision_type = SUBMERGED_COLLISION_TYPE
                shape.filter = pymunk.ShapeFilter(categories=SUBMERGED_CATEGORY)
                self._submerged_tops[shape] = obstacle.top
            self._obstacle_names[shape] = f'obstacle {number}'
            self.space.add(shape)
        self.movers = []
        for number, mover in enumerate(t.moving_obstacles, len(t.static_obstacles)):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = mover.waypoints[0]
            shape = pymunk.Circle(body, mover.radius)
            shape.collision_type = OBSTACLE_COLLISION_TYPE
            self._obstacle_names[shape] = f'obstacle {number}'
            self.space.add(body, shape)
            self.movers.append([body, mover, 1])

    # -- commands ---------------------------------------------------------------

    def entry(self, name):
        try:
            return self.entries[name]
        except KeyError:
            raise KeyError(f'no fish {name!r} in the tank; fish: {sorted(self.entries)}') from None

    def fish(self, name='aifi'):
        return self.entry(name).fish

    def set_tail_targets(self, name, angles):
        """Servo targets (rad) for the three tail joints; returns them clamped to the limits.

        Raises ``ValueError`` for a wrong count or a non-finite angle and then
        changes nothing.
        """
        angles = list(angles)
        fish = self.fish(name)
        if len(angles) != len(fish.motors) or not all(map(math.isfinite, angles)):
            raise ValueError(f'tail targets must be {len(fish.motors)} finite angles, got {angles}')
        return fish.set_joint_targets(angles)

    def set_buoyancy(self, name, value):
        """Pump command in [-1, 1] (+1 full: sinks); returns it clamped."""
        return self._set_vertical(name, 'pump_command', value)

    def set_cog(self, name, value):
        """Centre-of-gravity command in [-1, 1] (+1 forward: nose down); returns it clamped."""
        return self._set_vertical(name, 'cog_command', value)

    def _set_vertical(self, name, attribute, value):
        if not math.isfinite(value):
            raise ValueError(f'{attribute} must be finite, got {value!r}')
        fish = self.fish(name)
        value = min(1.0, max(-1.0, float(value)))
        setattr(fish, attribute, value)
        return value

    # -- stepping -----------------------------------------------------------------

    @property
    def time(self):
        return self.start_time + self.tick * self.dt

    def step(self, n=1):
        """Advance ``n`` physics steps."""
        dt = self.dt
        cx, cy = self.tank.current
        fishes, movers = self._fishes, self.movers
        # Straight to chipmunk: pymunk's Space.step adds bookkeeping for bodies
        # added or removed during a step, which this world never does (reset
        # ran one pymunk step of length 0 to get its body checks).
        space_step, space = _cp.cpSpaceStep, self.space._space
        # The tick in a local, written back every step: the bump callback (during
        # the pymunk step) and the samplers read self.tick / self.time.
        tick, next_sample = self.tick, self._next_sample_tick
        for _ in range(n):
            for record in movers:
                self._move_obstacle(record)
            for fish in fishes:
                fish.apply_forces(cx, cy)
            space_step(space, dt)
            if self._submerged_tops:
                self._step_vertical_over_floor()
            else:
                for fish in fishes:
                    fish.step_vertical(dt)
            tick += 1
            self.tick = tick
            if tick >= next_sample:
                self._sample_due()
                next_sample = self._next_sample_tick

    def _step_vertical_over_floor(self):
        """The vertical step with the floor under each head, which a submerged obstacle
        raises; a fish that comes down onto one has bumped it (with its head)."""
        floor_under = self.tank.floor_under
        for entry in self.entries.values():
            fish = entry.fish
            position = _get_position(fish.head_handle)
            fish.floor, under = floor_under(position.x, position.y)
            landings = fish.landings
            fish.step_vertical(self.dt)
            if fish.landings != landings:
                entry.bumps += 1
                entry.bump_kinds['obstacle'] += 1
                entry.last_bump_time = self.time
                entry.bump_log.append(readings.Bump(   # under the head
                    stamp=self.time, part=0, struck='obstacle', x=position.x, y=position.y,
                    depth=fish.depth, what=None if under is None else f'obstacle {under}'))

    def advance(self, seconds):
        """Advance by ``seconds`` of simulated time (rounded to whole steps)."""
        self.step(max(0, int(round(seconds / self.dt))))

    def _move_obstacle(self, record):
        """Steer a kinematic obstacle along its looped waypoints at its speed."""
        body, mover, index = record
        target = mover.waypoints[index]
        position = _get_position(body._body)   # body.position without its Vec2d
        dx, dy = target[0] - position.x, target[1] - position.y
        dist = math.hypot(dx, dy)
        if dist <= mover.speed * self.dt:
            record[2] = (index + 1) % len(mover.waypoints)
        if dist > 1e-9:
            _set_velocity(body._body, (mover.speed * dx / dist, mover.speed * dy / dist))

    def _sample_due(self):
        tick = self.tick
        phase = tick % self._cycle
        plan = self._plans.get(phase)
        if plan is None:
            plan = self._plan(tick)
            if self._cycle <= _PLAN_CYCLE_LIMIT:
                self._plans[phase] = plan
        kinds, gap = plan
        self._sample(kinds)
        self._next_sample_tick = tick + gap

    def _plan(self, tick):
        """(the kinds due at ``tick``, in SENSOR_KINDS order; ticks to the next sample).

        Both depend on ``tick`` only through ``tick % lcm(periods)``, hence the cache."""
        kinds = tuple(kind for kind, period in self._periods.items() if tick % period == 0)
        return kinds, min((tick // p + 1) * p for p in self._periods.values()) - tick

    def _schedule_next(self):
        tick = self.tick
        self._next_sample_tick = min((tick // p + 1) * p for p in self._periods.values())

    def _sample_all(self):
        self._sample(SENSOR_KINDS)
        self._schedule_next()

    def _sample(self, kinds):
        stamp = self.time
        for entry in self.entries.values():
            samplers, latest = entry.samplers, entry.latest
            outbox = entry.outbox if entry.queue_readings else None
            for kind in kinds:
                reading = samplers[kind](stamp)
                latest[kind] = reading
                if outbox is not None:
                    outbox.append((kind, reading))

    # -- reading out ------------------------------------------------------------------

    def drain(self, name):
        """Readings queued since the last call, in time order (``queue_readings`` on)."""
        entry = self.entry(name)
        entry.queue_readings = True
        out, entry.outbox = entry.outbox, []
        return out

    def latest(self, name, kind):
        return self.entry(name).latest[kind]

    def ground_truth(self, name='aifi'):
        """Where the fish is now (the overhead camera; evaluation only)."""
        return self._truth(self.entry(name), self.time)

    def _truth(self, entry, stamp):
        fish = entry.fish
        head = fish.head_handle   # chipmunk's: no Vec2d per read (see sensors.py)
        position, velocity = _get_position(head), _get_velocity(head)
        vx, vy = velocity.x, velocity.y
        angle = _get_angle(head)
        c, s = math.cos(angle), math.sin(angle)
        forward = vx * c + vy * s
        return readings.GroundTruth(
            stamp=stamp, x=position.x, y=position.y, depth=fish.depth,
            yaw=math.atan2(s, c),   # wrap(angle), with its sine and cosine at hand
            pitch=fish.pitch, vx=vx, vy=vy,
            vz=fish.sink_speed + forward * math.sin(fish.pitch),
            yaw_rate=_get_angular_velocity(head))

    def bumps(self, name='aifi'):
        """Collisions of the head or the rigid tail links with walls, obstacles, other fish."""
        return self.entry(name).bumps

    def bump_kinds(self, name='aifi'):
        """The bumps of :meth:`bumps` by what was struck: ``{'wall', 'obstacle', 'fish'}``
        (a fish's caudal-fin touches are not bumps; a moving or submerged obstacle is an
        obstacle)."""
        return dict(self.entry(name).bump_kinds)

    def bump_log(self, name='aifi', since=0):
        """Every bump so far, each a :class:`~aifi_msgs_py.readings.Bump`: when, which shape
        struck (0 the head, 1 and 2 the rigid tail links), what (as :meth:`bump_kinds`
        counts it, and which obstacle or fish), where it touched (the contact point on the
        fish; a landing on a submerged obstacle: under the head) and how long before it
        the fish's IR first saw what it struck. ``since``: only those after the first
        ``since`` (a publisher's new ones). ``ground_truth/bumps`` carries them whole."""
        return self.entry(name).bump_log[since:]

    def bump_record(self, name='aifi', since=0):
        """:meth:`bump_log` as (time, shape, struck)."""
        return [(b.stamp, b.part, b.struck) for b in self.entry(name).bump_log[since:]]

    def obstacle_contacts(self, name='aifi'):
        """Every bump of ``name`` with an obstacle (submerged ones too), as
        :class:`ObstacleContact` (with how long before it the fish's IR first saw it)."""
        return obstacle_contacts(self.entry(name).bump_log)

    def fish_contacts(self, name='aifi'):
        """Every bump of ``name`` with another fish, as :class:`FishContact` (each contact is
        in both fish's lists, each from its own side)."""
        return fish_contacts(self.entry(name).bump_log)

    def fin_touches(self, name='aifi'):
        """Contacts of the soft caudal fin (counted apart from bumps)."""
        return self.entry(name).fin_touches

    def link_poses(self, name='aifi'):
        return self.fish(name).link_poses()
