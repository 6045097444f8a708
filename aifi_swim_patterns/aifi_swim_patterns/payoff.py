"""Payoff probes: what the chapter measured, from what the chapter measured it with.

Section 6.3: "the linear speed is measured by an overhead camera; the
angular speed and the power consumption are measured by an embedded compass
and an electric current sensor respectively", and for the sharp turn (6.5.1)
"the instant reward is set to equal the final turning angle once
sharp-turning finishes", read from the head compass. These functions take
plain sample lists, so the learning layer can feed them from ROS topics or
from the simulator core alike; none of them is used by a controller (the
camera track exists only for evaluation).
"""

import math

from aifi_msgs_py.angles import heading_change


def turning_angle(compass_yaws, side=1.0):
    """Final turning angle (deg) from the compass samples of one turn.

    Positive when the fish turned toward ``side`` (+1 right, -1 left):
    yaw is counter-clockwise, so a right turn makes it fall.
    """
    return -side * math.degrees(heading_change(compass_yaws))


def track_speed(track):
    """Mean speed (m/s) along a camera track of (t, x, y): path length over time."""
    if len(track) < 2:
        return 0.0
    length = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(track, track[1:]))
    elapsed = track[-1][0] - track[0][0]
    return length / elapsed if elapsed > 0 else 0.0


def servo_power(current_samples, voltage_samples, default_voltage=7.4):
    """Mean electrical power of the servos (W): battery voltage times summed servo current."""
    if not current_samples:
        return 0.0
    voltage = (sum(voltage_samples) / len(voltage_samples)) if voltage_samples else default_voltage
    return voltage * sum(sum(c) for c in current_samples) / len(current_samples)


def efficiency(speed, power):
    """Speed per watt (m/s/W = m/J): the cruise efficiency payoff."""
    return speed / power if power > 0 else 0.0
