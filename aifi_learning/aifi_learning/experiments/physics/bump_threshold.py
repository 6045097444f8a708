"""The accelerometer's bump threshold: the tail beat's surge against a bump.

The cognitive layer counts a bump (reward -3) when the IMU's forward specific force falls
below ``-EventConfig.bump_deceleration`` (:mod:`aifi_cognitive.events`): an impact stops
the head faster than the water can. That threshold must sit between the most negative
forward specific force of free swimming and that of a head-on bump. Both are measured
here, in-process on the simulator core (no ROS; the default hydrodynamics; the IMU with
its noise, as ``planner_node`` gets it), the swim-pattern generator at the control rate
of the node graph (50 Hz), as :class:`aifi_learning.harness.in_process_fish.InProcessFish`
drives it:

1. **Free swimming** (:func:`swimming`), in open water: every tail pattern from rest;
   from each cruise pattern, every other pattern in turn (and back); random switching
   between all of them, a pattern held 0.1-3 s (0.1 s is the behaviour layer's tick),
   one random sequence per seed. Sensor noise is drawn from each seed too; the swim
   itself does not depend on it (nothing in the loop reads a sensor).
2. **Bumps** (:func:`bumps`): a cruise from rest into a wall head-on after run-ups of a
   few centimetres to 2 m (contact at 0.1 m/s to cruise speed); the glide of a sharp
   turn from rest aimed straight at a wall (contact at the burst's 0.5-0.9 m/s); both
   into a post (a circle obstacle on the fish's axis); and both at 30-60 deg to the
   wall. Each records too whether the IR bump rule (``bump_range``,
   ``bump_side_range``) fires around the contact.

The forward specific force of a bump is the most negative IMU sample from the physics
step of the first contact to ``window`` seconds after it. :func:`propose_threshold`
puts the threshold at the geometric mean of the swimming extreme and the weakest
head-on bump at the speeds a fish swims (the same factor of margin to either side);
:func:`measure` returns everything with which bumps the threshold in force feels.
``aifi physics`` writes it to physics.json (its ``bump`` section; docs/physics.md).
"""

import dataclasses
import math
import random
from typing import List, Optional, Tuple

from aifi_sim.config import FishConfig
from aifi_sim.tank import tank_from_dict
from aifi_sim.world import FishSetup, Simulator
from aifi_cognitive.events import EventConfig
from aifi_swim_patterns.generator import SwimPatternGenerator, default_params

CONTROL_RATE = 50.0   # Hz: swim patterns every control tick, as the node graph runs them
FISH = 'aifi'
NOSE = FishConfig().head_length / 2   # m from the head's centre (FishSetup's x, y) to the nose
CRUISE_PATTERNS = ('cruise_straight', 'cruise_turn_left', 'cruise_turn_right',
                   'cruise_veer_left', 'cruise_veer_right')
SHARP_TURNS = ('sharp_turn_left', 'sharp_turn_right')
TAIL_PATTERNS = CRUISE_PATTERNS + SHARP_TURNS
SWITCH_HOLDS = (0.1, 0.2, 0.5, 1.0, 2.0, 3.0)   # s a pattern is held while switching


@dataclasses.dataclass(frozen=True)
class BumpProtocol:
    """The settings of the measurement (SI units; angles in degrees)."""

    seeds: Tuple[int, ...] = (1, 2, 3)       # the noise of each run; one switching sequence each
    swim_time: float = 8.0                   # s of each pattern from rest
    settle_time: float = 5.0                 # s of a cruise pattern before switching from it
    hold_time: float = 3.0                   # s each pattern (and the cruise again) is held
    switch_time: float = 60.0                # s of random switching per seed
    run_ups: Tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0)  # m from the nose to the wall, cruise
    burst_gaps: Tuple[float, ...] = (0.05, 0.4, 1.0)  # m from the nose at the burst's peak
    oblique_angles: Tuple[float, ...] = (30.0, 45.0, 60.0)  # deg between the path and the wall
    oblique_run_up: float = 1.0              # m, the cruise into an oblique wall or a post
    oblique_burst_gap: float = 0.4           # m, the burst into an oblique wall or a post
    post_radius: float = 0.06                # m (the post of the shipped border_obstacle tank)
    cruise_speed_run_up: float = 0.5         # m: head-on hits after this run-up (or a burst) are
                                             # at the speeds a fish swims, and set the threshold
    window: float = 0.3                      # s after the first contact
    max_time: float = 30.0                   # s before a run that meets nothing gives up
    open_water: float = 40.0                 # m, the side of the open-water tank


@dataclasses.dataclass
class SwimRun:
    """One free swim: its name, seed, the most negative forward specific force and when."""

    name: str
    seed: int
    min_forward: float
    at: float
    samples: List[Tuple[float, float]] = dataclasses.field(default_factory=list, repr=False)

    def row(self):
        return {'name': self.name, 'seed': self.seed, 'min_forward': self.min_forward,
                'at': self.at}


@dataclasses.dataclass
class Hit:
    """One run into a wall or a post and what the accelerometer felt of it."""

    target: str            # 'wall' or 'post'
    approach: str          # 'cruise' (from rest) or 'burst' (a sharp turn's glide)
    angle_deg: float       # aimed angle between the path and the wall (90: head-on)
    distance: float        # m: the run-up (cruise) or the gap at the burst's peak (burst)
    contact_time: Optional[float] = None   # s after the command; None: met nothing
    speed: Optional[float] = None          # m/s of the head at contact
    forward_speed: Optional[float] = None  # m/s of the head along its axis at contact
    impact_angle_deg: Optional[float] = None  # the head's axis to the wall at contact
    min_forward: Optional[float] = None    # most negative forward specific force, m/s^2
    swim_min_forward: Optional[float] = None  # the same before the contact
    front_ir_min: Optional[float] = None   # nearest front IR reading around the contact, m
    side_ir_min: Optional[float] = None    # nearest left or right IR reading around it, m
    ir_felt: Optional[bool] = None         # whether the IR bump rule (EventConfig) fires
    samples: List[Tuple[float, float]] = dataclasses.field(default_factory=list, repr=False)

    @property
    def head_on(self):
        return self.angle_deg == 90.0

    def felt(self, threshold):
        """Whether an extractor with ``bump_deceleration = threshold`` counts it."""
        return self.min_forward is not None and self.min_forward < -threshold

    def label(self):
        """E.g. 'cruise into a wall at 45 deg, 1 m: 0.23 m/s, -7.50 m/s^2 (IR felt)'."""
        what = f'{self.approach} into a {self.target}'
        if self.target == 'wall':
            what += ' head-on' if self.head_on else f' at {self.angle_deg:g} deg'
        what += f', {self.distance:g} m'
        if self.min_forward is None:
            return what + ': no contact'
        ir = 'IR felt' if self.ir_felt else 'IR not felt'
        return f'{what}: {self.speed:.2f} m/s, {self.min_forward:.2f} m/s^2 ({ir})'

    def row(self, threshold=None):
        row = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
               if f.name != 'samples'}
        if threshold is not None:
            row['felt'] = self.felt(threshold)
        return row


# -- driving the fish ---------------------------------------------------------------------

def _tank(length, width, obstacles=()):
    return tank_from_dict({'tank': {'length': length, 'width': width, 'depth': 1.0},
                           'static_obstacles': list(obstacles)}, source='<bump threshold>')


class _Swim:
    """The simulator and the swim-pattern generator ticked as the node graph ticks them."""

    def __init__(self, tank, start, seed, params=None):
        self.sim = Simulator(tank=tank, fish=[start], seed=seed)
        self.generator = SwimPatternGenerator(params or default_params(),
                                              control_period=1.0 / CONTROL_RATE)
        self.steps = max(1, round(self.sim.physics.physics_rate / CONTROL_RATE))
        self.samples = []   # (stamp, forward specific force) of every IMU reading
        self.ranges = []    # (stamp, 'front' | 'left' | 'right', range) of the horizontal IR
        self.contact = None  # (time, ground truth just before) of the first bump
        self.sim.drain(FISH)

    def tick(self, command=None):
        sim = self.sim
        now = sim.time
        if command is not None:
            self.generator.command(command, now)
        out = self.generator.update(now)
        sim.set_tail_targets(FISH, out.joints)
        sim.set_buoyancy(FISH, out.pump)
        sim.set_cog(FISH, out.cog)
        if self.contact is None:
            for _ in range(self.steps):
                before = sim.ground_truth(FISH)
                sim.step(1)
                if self.contact is None and sim.bumps(FISH):
                    self.contact = (sim.time, before)
        else:
            sim.step(self.steps)
        for kind, reading in sim.drain(FISH):
            if kind == 'imu':
                self.samples.append((reading.stamp, reading.linear_acceleration[0]))
            elif kind in ('ir_front', 'ir_left', 'ir_right'):
                self.ranges.append((reading.stamp, kind[3:], reading.range))

    def run(self, schedule, end):
        """``schedule``: (time, pattern) in time order; ticks until ``end`` (s)."""
        pending = list(schedule)
        while self.sim.time < end - 1e-9:
            command = None
            while pending and pending[0][0] <= self.sim.time + 1e-9:
                command = pending.pop(0)[1]
                if pending and pending[0][0] <= self.sim.time + 1e-9:
                    self.generator.command(command, self.sim.time)
            self.tick(command)


def swim_run(name, schedule, end, seed, protocol=None, params=None):
    """A free swim in open water (the fish in the middle, heading +x): a :class:`SwimRun`
    with every IMU forward specific force in ``samples``."""
    protocol = protocol or BumpProtocol()
    side = protocol.open_water
    swim = _Swim(_tank(side, side), FishSetup(x=side / 2, y=side / 2), seed, params)
    swim.run(schedule, end)
    t, worst = min(swim.samples, key=lambda s: s[1])
    return SwimRun(name, seed, worst, t, swim.samples)


def random_schedule(seed, duration):
    """A random switching sequence: a pattern (or stop) held one of SWITCH_HOLDS at a time."""
    rng = random.Random(f'bump-threshold:{seed}')
    choices = TAIL_PATTERNS + ('stop',)
    schedule, t = [], 0.0
    while t < duration:
        schedule.append((round(t, 6), rng.choice(choices)))
        t += rng.choice(SWITCH_HOLDS)
    return schedule


def swim_schedules(protocol):
    """(name, schedule, end, seed) of every free swim of :func:`swimming`."""
    p = protocol
    runs = []
    for seed in p.seeds[:1]:   # the swim does not depend on the seed: noise only
        for pattern in TAIL_PATTERNS:
            runs.append((f'{pattern} from rest', [(0.0, pattern)], p.swim_time, seed))
        for cruise in CRUISE_PATTERNS:
            schedule, t = [(0.0, cruise)], p.settle_time
            for pattern in TAIL_PATTERNS + ('stop',):
                if pattern != cruise:
                    schedule += [(t, pattern), (t + p.hold_time, cruise)]
                    t += 2 * p.hold_time
            runs.append((f'{cruise}, switching to each', schedule, t, seed))
    for seed in p.seeds:
        runs.append((f'random switching {seed}', random_schedule(seed, p.switch_time),
                     p.switch_time, seed))
    return runs


def swimming(protocol=None, params=None):
    """Every free swim of the protocol (module docstring, 1): a list of :class:`SwimRun`."""
    protocol = protocol or BumpProtocol()
    return [swim_run(name, schedule, end, seed, protocol, params)
            for name, schedule, end, seed in swim_schedules(protocol)]


# -- bumps ------------------------------------------------------------------------------

def _burst_reference(protocol, seed, params=None):
    """A sharp turn from rest in open water: the time of the glide's peak forward speed, the
    head's yaw then and the nose's displacement from the start (heading 0 at the start)."""
    side = protocol.open_water
    swim = _Swim(_tank(side, side), FishSetup(x=side / 2, y=side / 2), seed, params)
    best = (-math.inf, None)
    swim.tick(SHARP_TURNS[0])
    while swim.sim.time < 3.0:
        swim.tick()
        g = swim.sim.ground_truth(FISH)
        forward = g.vx * math.cos(g.yaw) + g.vy * math.sin(g.yaw)
        if forward > best[0]:
            best = (forward, (swim.sim.time, g.yaw, g.x + NOSE * math.cos(g.yaw) - side / 2,
                              g.y + NOSE * math.sin(g.yaw) - side / 2))
    return best[1]


def _rotate(x, y, angle):
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def hit(target, approach, angle_deg, distance, protocol=None, seed=1, params=None,
        reference=None):
    """One run into a wall (the tank's +x wall) or a post, aimed at ``angle_deg`` to the
    wall (90: head-on; a post is always head-on, on the fish's axis): a :class:`Hit`.

    ``approach`` 'cruise': cruise_straight from rest, the nose ``distance`` from the wall
    along the path. 'burst': sharp_turn_left from rest, the fish placed so that its glide
    heads at the aimed angle with the nose ``distance`` from the wall at the burst's peak.
    """
    p = protocol or BumpProtocol()
    heading = math.radians(90.0 - angle_deg)   # the path's angle to the wall's normal, +x
    x0, y0 = 2.0, 4.0
    if approach == 'cruise':
        yaw0, (nx, ny) = heading, _rotate(NOSE, 0.0, heading)
        pattern = 'cruise_straight'
    elif approach == 'burst':
        ref = reference or _burst_reference(p, seed, params)
        _, yaw_peak, dx, dy = ref
        yaw0 = heading - yaw_peak
        nx, ny = _rotate(dx, dy, yaw0)
        pattern = SHARP_TURNS[0]
    else:
        raise ValueError(f'approach {approach!r} is neither cruise nor burst')
    nx, ny = x0 + nx, y0 + ny   # the nose where the run-up starts (cruise) or at the peak
    if target == 'wall':
        tank = _tank(nx + distance * math.cos(heading), 2 * y0 + 8.0)
    elif target == 'post':
        r = p.post_radius
        cx, cy = nx + (distance + r) * math.cos(heading), ny + (distance + r) * math.sin(heading)
        tank = _tank(cx + 4.0, 2 * y0 + 8.0,
                     [{'shape': 'circle', 'x': cx, 'y': cy, 'radius': r}])
    else:
        raise ValueError(f'target {target!r} is neither wall nor post')
    swim = _Swim(tank, FishSetup(x=x0, y=y0, yaw=yaw0), seed, params)
    result = Hit(target, approach, float(angle_deg), float(distance))
    swim.tick(pattern)
    while swim.sim.time < p.max_time:
        swim.tick()
        if swim.contact is not None and swim.sim.time >= swim.contact[0] + p.window:
            break
    result.samples = swim.samples
    if swim.contact is None:
        return result
    t, g = swim.contact
    period = 1.0 / swim.sim.sensor_config.imu_rate
    result.contact_time = t
    result.speed = math.hypot(g.vx, g.vy)
    result.forward_speed = g.vx * math.cos(g.yaw) + g.vy * math.sin(g.yaw)
    if target == 'wall':
        result.impact_angle_deg = 90.0 - abs(math.degrees(math.remainder(g.yaw, 2 * math.pi)))
    during = [f for s, f in swim.samples if t - 1e-9 <= s <= t + p.window + period]
    before = [f for s, f in swim.samples if s < t - 1e-9]
    result.min_forward = min(during) if during else None
    result.swim_min_forward = min(before) if before else None
    around = [(side, r) for s, side, r in swim.ranges if t - p.window <= s <= t + p.window]
    front = [r for side, r in around if side == 'front']
    sides = [r for side, r in around if side != 'front']
    result.front_ir_min = min(front) if front else None
    result.side_ir_min = min(sides) if sides else None
    config = EventConfig()
    result.ir_felt = bool((front and min(front) <= config.bump_range) or
                          (sides and min(sides) <= config.bump_side_range))
    return result


def bumps(protocol=None, seed=None, params=None):
    """Every run into a wall or a post of the protocol (module docstring, 2)."""
    p = protocol or BumpProtocol()
    seed = p.seeds[0] if seed is None else seed
    reference = _burst_reference(p, seed, params)
    runs = [('wall', 'cruise', 90.0, d) for d in p.run_ups]
    runs += [('wall', 'burst', 90.0, d) for d in p.burst_gaps]
    runs += [('post', 'cruise', 90.0, p.oblique_run_up),
             ('post', 'burst', 90.0, p.oblique_burst_gap)]
    for angle in p.oblique_angles:
        runs += [('wall', 'cruise', angle, p.oblique_run_up),
                 ('wall', 'burst', angle, p.oblique_burst_gap)]
    return [hit(*run, protocol=p, seed=seed, params=params, reference=reference) for run in runs]


# -- the threshold --------------------------------------------------------------------------

def at_swimming_speed(h, protocol):
    """Whether a head-on hit is at the speeds a fish swims (its run-up long enough, or a
    burst): these bound the threshold from above."""
    return h.head_on and h.min_forward is not None and (
        h.approach == 'burst' or h.distance >= protocol.cruise_speed_run_up)


def propose_threshold(swimming_extreme, bump_weakest, step=0.5):
    """The geometric mean of the swimming extreme's and the weakest bump's magnitudes,
    rounded to ``step`` (m/s^2); ``None`` if they overlap (no threshold separates them)."""
    low, high = abs(swimming_extreme), abs(bump_weakest)
    if high <= low:
        return None
    value = round(math.sqrt(low * high) / step) * step
    return value if low < value < high else math.sqrt(low * high)


@dataclasses.dataclass
class BumpMeasurement:
    swims: List[SwimRun]
    hits: List[Hit]
    swimming_extreme: float            # most negative forward specific force of free swimming
    swimming_extreme_run: str
    head_on_weakest: Optional[float]   # least negative head-on bump at swimming speed
    proposed: Optional[float]          # propose_threshold of the two; None: they overlap
    threshold: float                   # EventConfig's default bump_deceleration, in force

    def summary(self, protocol=None):
        """A dict for physics.json (no sample traces)."""
        return {
            'protocol': dataclasses.asdict(protocol) if protocol is not None else None,
            'rule': 'the geometric mean of the swimming extreme and the weakest head-on bump '
                    'at swimming speed (a run-up of at least cruise_speed_run_up, or a '
                    'burst), rounded to 0.5 m/s^2',
            'swimming_extreme': self.swimming_extreme,
            'swimming_extreme_run': self.swimming_extreme_run,
            'head_on_weakest': self.head_on_weakest,
            'proposed_threshold': self.proposed,
            'threshold': self.threshold,
            'separates': (self.threshold > abs(self.swimming_extreme) and
                          self.head_on_weakest is not None and
                          self.head_on_weakest < -self.threshold),
            'swims': [s.row() for s in self.swims],
            'hits': [h.row(self.threshold) for h in self.hits],
            'unfelt': [h.label() for h in self.hits if not h.felt(self.threshold)],
        }


def measure(protocol=None, params=None, out=print):
    """Free swimming and bumps (module docstring): a :class:`BumpMeasurement`."""
    p = protocol or BumpProtocol()
    swims = swimming(p, params)
    worst = min(swims, key=lambda s: s.min_forward)
    hits = bumps(p, params=params)
    strong = [h.min_forward for h in hits if at_swimming_speed(h, p)]
    weakest = max(strong) if strong else None
    proposed = None if weakest is None else propose_threshold(worst.min_forward, weakest)
    threshold = EventConfig().bump_deceleration
    result = BumpMeasurement(swims, hits, worst.min_forward, worst.name, weakest, proposed,
                             threshold)
    if out is not None:
        weak = 'none met' if weakest is None else f'from {weakest:.2f} m/s^2'
        out(f'  bump: free swimming down to {worst.min_forward:.2f} m/s^2 ({worst.name}); '
            f'head-on bumps at swimming speed {weak}; threshold in force {threshold:g} '
            f'(the rule gives {proposed if proposed is None else round(proposed, 2)})')
        for h in hits:
            if not h.felt(threshold):
                out(f'  bump: not felt by the accelerometer: {h.label()}')
    return result
