"""Typed records exchanged by the cores (no rclpy, no message types).

Conventions, used everywhere in the project:

* time ``stamp`` is simulated seconds (float) since the simulator started;
* the tank frame ``tank`` has x along the tank's length, y along its width,
  z up, with the water surface at z = 0, so ``depth = -z`` (metres, >= 0);
* angles are radians; yaw is counter-clockwise from +x (ROS REP 103), so a
  positive yaw rate is a left turn;
* tail joint angles are the angle of link i+1 relative to link i about +z
  (REP 103: counter-clockwise seen from above). Links trail behind their
  joint, so a positive angle swings the tail to the fish's **right**.
"""

import dataclasses
import math
from typing import Tuple


@dataclasses.dataclass(frozen=True)
class RangeReading:
    """One infrared range sample (sensor_msgs/Range, INFRARED)."""

    stamp: float
    range: float
    min_range: float = 0.02
    max_range: float = 0.40
    field_of_view: float = math.radians(20.0)

    @property
    def sees_something(self):
        """True when the ray met an obstacle inside its range."""
        return self.range < self.max_range


@dataclasses.dataclass(frozen=True)
class ImuReading:
    """Inclinometer (roll, pitch), head compass (yaw), gyro and accelerometer."""

    stamp: float
    roll: float
    pitch: float
    yaw: float
    angular_velocity: Tuple[float, float, float]
    linear_acceleration: Tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class PressureReading:
    """Water pressure in pascals (absolute: atmosphere plus water column)."""

    stamp: float
    pressure: float
    variance: float = 0.0


@dataclasses.dataclass(frozen=True)
class JointReading:
    """Servo angle sensors (rad), rates (rad/s) and servo currents (A)."""

    stamp: float
    positions: Tuple[float, ...]
    velocities: Tuple[float, ...]
    currents: Tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class BatteryReading:
    stamp: float
    voltage: float
    current: float
    percentage: float


@dataclasses.dataclass(frozen=True)
class GroundTruth:
    """Where the fish really is: the overhead camera (evaluation only)."""

    stamp: float
    x: float
    y: float
    depth: float
    yaw: float
    pitch: float
    vx: float
    vy: float
    vz: float
    yaw_rate: float

    @property
    def speed(self):
        return math.hypot(self.vx, self.vy)


@dataclasses.dataclass(frozen=True)
class TailCommand:
    """Three tail-joint angle targets (rad), ros2_control forward-command style."""

    angles: Tuple[float, float, float]
