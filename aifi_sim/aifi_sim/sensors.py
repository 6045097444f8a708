"""Sensor models of Aifi (chapter section 6.2; docs/design.md: topics).

Every sensor returns a :mod:`aifi_msgs_py.readings` record with Gaussian
noise of the configured standard deviation plus a fixed bias, drawn from the
fish's own seeded generator so that a seed fixes every sample.

* **IR** (front, left, right, down), 0.02-0.40 m. The horizontal sensors sit
  on the head (front at the nose, left/right at the shoulders, looking
  sideways) and cast three rays across their cone (centre and both edges;
  one ray if the cone is 0) against walls, obstacles and other fish; the
  reading is the nearest hit plus noise, clamped to [min, max]. A sensor
  that sees nothing reads exactly ``max_range``, as sensor_msgs/Range
  prescribes for "no return". The down sensor sees the tank bottom.
* **IMU**: roll and pitch from the inclinometer, yaw from the head compass
  (wrapped to [-pi, pi]), yaw rate from the gyro, and the accelerometer's
  specific force in the body frame (the head's mean acceleration since the
  last sample, minus gravity).
* **Pressure**: absolute, 101325 Pa + rho g depth at the sensor.
* **Joint states**: servo angle sensors, rates, and the current each servo
  draws from the battery, ``I = I_idle + (|tau omega| + R (tau / k_t)^2) / V``:
  a PWM-driven DC motor takes from its supply the mechanical power it gives
  the joint plus its copper loss, with ``tau`` the torque it applied,
  ``omega`` the joint's rate, ``R`` the winding resistance and ``V`` the
  battery's open-circuit voltage. Braking the tail costs power as driving it
  does (hobby servos do not regenerate), hence ``|tau omega|``. (A current
  of ``|tau| / k_t`` drawn at the full battery voltage whatever the speed
  would make a fast tail beat cost what a slow one does.)
* **Battery**: open-circuit voltage falling linearly with the charge used,
  minus the internal-resistance drop; current is servos + pump + electronics.
"""

import collections
import math
import typing

import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _cp

from aifi_msgs_py import readings
from aifi_msgs_py.angles import wrap

ATMOSPHERE_PA = 101325.0
GRAVITY = 9.81
SUBMERGED_CATEGORY = 0b10   # aifi_sim.world's shape category of submerged obstacles
SIGHT_MEMORY = 2.0          # s of sightings (other fish, obstacles) kept for scoring bumps

# Straight to chipmunk (pymunk 7.4's cffi handles): the attribute wrappers build a
# Vec2d per read and cost several times more (see aifi_sim.hydro.apply_drag).
_get_position = _cp.cpBodyGetPosition
_get_velocity = _cp.cpBodyGetVelocity
_get_angle = _cp.cpBodyGetAngle
_get_angular_velocity = _cp.cpBodyGetAngularVelocity
_segment_query_first = _cp.cpSpaceSegmentQueryFirst
_NULL = _ffi.NULL
_cos = math.cos
_sin = math.sin


class OtherFishPart(typing.NamedTuple):
    """A shape of another fish in the tank, as this fish's IRs meet it."""

    name: str            # the other fish's
    fish: object         # its SimulatedFish (for its depth now)
    half_height: float   # half the shape's height (m): its extent above and below the depth


class FishSensors:
    """Samples the sensors of one :class:`~aifi_sim.fish.SimulatedFish`."""

    def __init__(self, space, fish, config, noise):
        self.space = space
        self.fish = fish
        self.config = config
        self.noise = noise
        # The rays leave out submerged obstacles (their own category, set by the
        # simulator), which ir() tests one by one against the IR's depth.
        self.filter = pymunk.ShapeFilter(group=fish.group,
                                         mask=pymunk.ShapeFilter.ALL_MASKS() ^ SUBMERGED_CATEGORY)
        self.submerged = ()   # (pymunk shape, top) of the tank's submerged obstacles
        # The other fish's shapes (set by the simulator): chipmunk shape handle (cffi
        # pointers hash by address) -> its OtherFishPart. A horizontal IR's beam is a line at this fish's depth: it passes over or
        # under a part whose vertical extent does not reach that depth (_out_of_band).
        # sightings, ground truth for scoring and never a reading: name -> the stamps of
        # the readings of that fish, or of that obstacle (``obstacle_shapes``: chipmunk
        # handle -> its name, set by the simulator), over the last SIGHT_MEMORY s
        # (first_saw reads them).
        self.fish_shapes = {}
        self.obstacle_shapes = {}
        self.sightings = {}
        # Raycasts are the sensors' main cost: call chipmunk directly with a
        # prebuilt filter and result struct (Space.segment_query_first builds
        # both and a result object per ray). The filter is a cffi struct: handing
        # chipmunk the ShapeFilter tuple converts it on every ray, which costs more
        # than the raycast itself.
        self._space_handle = space._space
        self._query_info = _ffi.new('cpSegmentQueryInfo *')
        self._filter_struct = _ffi.new('cpShapeFilter *', {
            'group': self.filter.group, 'categories': self.filter.categories,
            'mask': self.filter.mask})
        self._filter = self._filter_struct[0]   # by value; _filter_struct owns the memory
        self._head = fish.head_handle
        # value + bias + a draw, one call a sample (GaussianNoise.noisy)
        self._noisy = noise.noisy
        head = fish.config.head_length / 2
        shoulder = fish.config.head_width / 2
        # (origin in the head frame, direction angle in the head frame)
        self.mounts = {
            'front': ((head, 0.0), 0.0),
            'left': ((head - 0.06, shoulder), math.pi / 2),
            'right': ((head - 0.06, -shoulder), -math.pi / 2),
        }
        half = config.ir_field_of_view / 2
        self.ray_offsets = (0.0, -half, half) if half > 0 else (0.0,)
        self.charge_used_ah = 0.0
        self._last_accel_velocity = None
        self._last_accel_time = None
        self.last_current = 0.0

    def ir(self, which, stamp):
        cfg = self.config
        max_range = cfg.ir_max_range
        if which == 'down':
            # fish.floor: the bottom, or a submerged obstacle's top under the head
            distance = self.fish.floor - self.fish.depth - self.fish.config.head_height / 2
        else:
            (ox, oy), direction = self.mounts[which]
            head = self._head
            angle = _get_angle(head)
            c, s = _cos(angle), _sin(angle)
            position = _get_position(head)
            px, py = position.x, position.y
            sx, sy = px + c * ox - s * oy, py + s * ox + c * oy
            start = (sx, sy)
            space, shape_filter, info = self._space_handle, self._filter, self._query_info
            distance = math.inf
            nearest = None   # the chipmunk shape of the nearest hit, if a ray's
            for offset in self.ray_offsets:
                a = angle + direction + offset
                end = (sx + max_range * _cos(a), sy + max_range * _sin(a))
                if _segment_query_first(space, start, end, 0.0, shape_filter, info) != _NULL:
                    hit_at, hit = info.alpha * max_range, info.shape
                    if self.fish_shapes and self._out_of_band(hit):
                        hit_at, hit = self._nearest_in_band(start, end, max_range)
                    if hit_at < distance:
                        distance, nearest = hit_at, hit
                for shape, top in self.submerged:
                    if self.fish.depth > top:   # the IR is below the top: it sees the side
                        hit = shape.segment_query(start, end)
                        hit_at = math.inf if hit is None else hit.alpha * max_range
                        if hit_at < distance:
                            distance, nearest = hit_at, shape._shape
            if nearest is not None and distance < max_range and (
                    self.fish_shapes or self.obstacle_shapes):   # a bare tank: nothing to keep
                part = self.fish_shapes.get(nearest) if self.fish_shapes else None
                seen = part.name if part is not None else self.obstacle_shapes.get(nearest)
                if seen is not None:
                    stamps = self.sightings.setdefault(seen, collections.deque())
                    stamps.append(stamp)
                    while stamps[0] < stamp - SIGHT_MEMORY:
                        stamps.popleft()
        if distance >= max_range:
            value = max_range
        else:
            value = min(max(self._noisy(distance, cfg.ir_noise, cfg.ir_bias),
                            cfg.ir_min_range), max_range)
        return readings.RangeReading(
            stamp=stamp, range=value, min_range=cfg.ir_min_range,
            max_range=max_range, field_of_view=cfg.ir_field_of_view)

    def _out_of_band(self, handle):
        """Whether the shape ``handle`` is another fish's part that the beam, a line at
        this fish's depth, passes over or under."""
        part = self.fish_shapes.get(handle)
        return part is not None and abs(part.fish.depth - self.fish.depth) >= part.half_height

    def _nearest_in_band(self, start, end, max_range):
        """The ray's nearest hit (distance, chipmunk handle) leaving out the other fish's
        parts above or below the beam; (inf, None) if none. Only called when the first hit
        was such a part, so a school at one depth reads as the fast path does."""
        best, shape = math.inf, None
        for hit in self.space.segment_query(start, end, 0.0, self.filter):
            handle = hit.shape._shape
            if not self._out_of_band(handle) and hit.alpha * max_range < best:
                best, shape = hit.alpha * max_range, handle
        return best, shape

    def first_saw(self, name, now):
        """How long before ``now`` (s) a horizontal IR first read the fish, or the obstacle,
        ``name`` within the last ``SIGHT_MEMORY`` s; None if none did (ground truth, for
        scoring)."""
        stamps = self.sightings.get(name)
        if not stamps:
            return None
        first = next((t for t in stamps if t >= now - SIGHT_MEMORY), None)
        return None if first is None else now - first

    def imu(self, stamp):
        cfg = self.config
        head = self._head
        velocity = _get_velocity(head)
        vx, vy = velocity.x, velocity.y
        angle = _get_angle(head)
        if self._last_accel_time is None or stamp <= self._last_accel_time:
            ax = ay = 0.0
        else:
            dt = stamp - self._last_accel_time
            ax = (vx - self._last_accel_velocity[0]) / dt
            ay = (vy - self._last_accel_velocity[1]) / dt
        self._last_accel_velocity = (vx, vy)
        self._last_accel_time = stamp
        c, s = _cos(angle), _sin(angle)
        pitch = self.fish.pitch
        forward = c * ax + s * ay
        left = -s * ax + c * ay
        noisy, an = self._noisy, cfg.accelerometer_noise
        # The draws in a fixed order (keyword arguments are evaluated as written):
        # roll, pitch, yaw, yaw rate, then the specific force's three axes.
        return readings.ImuReading(
            stamp=stamp,
            roll=noisy(0.0, cfg.inclinometer_noise),
            pitch=noisy(pitch, cfg.inclinometer_noise),
            yaw=wrap(noisy(angle, cfg.compass_noise, cfg.compass_bias)),
            angular_velocity=(0.0, 0.0, noisy(_get_angular_velocity(head), cfg.gyro_noise,
                                              cfg.gyro_bias)),
            linear_acceleration=(noisy(forward - GRAVITY * _sin(pitch), an),   # specific force
                                 noisy(left, an),
                                 noisy(GRAVITY * _cos(pitch), an)))

    def pressure(self, stamp):
        cfg = self.config
        rho = self.fish.config.water_density
        true = ATMOSPHERE_PA + rho * GRAVITY * self.fish.depth
        return readings.PressureReading(
            stamp=stamp, pressure=self._noisy(true, cfg.pressure_noise, cfg.pressure_bias),
            variance=cfg.pressure_noise ** 2)

    def joint_states(self, stamp, dt, period):
        """Servo sensors; also integrates the charge drawn over ``period`` seconds."""
        cfg, fcfg, fish = self.config, self.fish.config, self.fish
        angles, rates, torques = fish.joint_readouts(dt)
        idle, torque_constant = fcfg.servo_idle_current, fcfg.servo_torque_constant
        resistance, volts = fcfg.servo_winding_resistance, self.open_circuit_voltage()
        currents = [idle + (abs(t * w) + resistance * (t / torque_constant) ** 2) / volts
                    for t, w in zip(torques, rates)]
        total = sum(currents) + fcfg.electronics_current + (
            fcfg.pump_current if fish.pump_running else 0.0)
        self.last_current = total
        self.charge_used_ah += total * period / 3600.0
        noisy, angle_noise, current_noise = self._noisy, cfg.joint_angle_noise, cfg.current_noise
        # The draws in a fixed order: the three angles, then the three currents.
        # (List comprehensions, not generators, inside tuple(): they cost half as much.)
        positions = tuple([noisy(a, angle_noise) for a in angles])
        measured = tuple([max(0.0, noisy(i, current_noise)) for i in currents])
        return readings.JointReading(stamp=stamp, positions=positions,
                                     velocities=tuple(rates), currents=measured)

    def charge_left(self):
        """Fraction of the battery's capacity left (0..1)."""
        return max(0.0, 1.0 - self.charge_used_ah / self.fish.config.battery_capacity_ah)

    def open_circuit_voltage(self):
        """Battery voltage with no load: falls linearly from full to empty with the charge."""
        f = self.fish.config
        return f.battery_voltage_empty + self.charge_left() * (
            f.battery_voltage_full - f.battery_voltage_empty)

    def battery(self, stamp):
        f = self.fish.config
        fraction_left, open_circuit = self.charge_left(), self.open_circuit_voltage()
        return readings.BatteryReading(
            stamp=stamp, voltage=open_circuit - f.battery_resistance * self.last_current,
            current=self.last_current, percentage=fraction_left)
