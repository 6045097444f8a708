"""Every setting of the simulated fish and its sensors, with its range.

Each field is an :func:`aifi_msgs_py.settings.setting` carrying its
description and the closed range of values that is physically meaningful;
``sim_node`` declares one ROS parameter per field from it, and
``validate`` refuses anything else, so the ranges live here and only here.

Where a number comes from: the chapter gives Aifi's size (0.50 x 0.20 x
0.12 m), three tail joints on servos, a CoG motor, a pump, four IR sensors
with 40 cm range, an inclinometer, a gyro, a compass, a pressure sensor and
servo current sensors (section 6.2). Masses, drag coefficients and servo
limits are our choices for a fish of that size (see docs/design.md, "The simulated
fish"), tuned so that the swimming tests of issue 2 hold.
"""

import dataclasses
import math

from aifi_msgs_py.settings import option, setting


@dataclasses.dataclass
class FishConfig:
    """Geometry, inertia, drag and actuators of one fish (SI units)."""

    # Link lengths, head first; they sum to the fish's 0.50 m.
    head_length: float = setting(0.28, 0.1, 0.5, 'length of the rigid head+trunk (m)')
    link_lengths: tuple = (0.08, 0.07, 0.07)
    # Lateral (side-on) height of each link: the area the water pushes on.
    head_height: float = setting(0.20, 0.05, 0.4, 'height of the head seen from the side (m)')
    link_heights: tuple = (0.14, 0.10, 0.22)  # the last is the caudal fin
    head_width: float = setting(0.12, 0.05, 0.3, 'width of the head seen from above (m)')
    link_widths: tuple = (0.08, 0.05, 0.02)
    head_mass: float = setting(3.6, 0.5, 20.0, 'dry mass of the head+trunk (kg)')
    link_masses: tuple = (0.5, 0.3, 0.15)
    hydrodynamics: str = option(
        'reactive', "the water's forces: 'resistive' (quadratic drag per link, linear skin "
        "friction, added mass folded into mass equally in all directions) or 'reactive' "
        "(added mass across and along each link, the momentum shed at the caudal fin's "
        "trailing edge after Lighthill 1971, flat-plate skin friction; docs/physics.md)",
        choices=('resistive', 'reactive'))
    added_mass_ratio: float = setting(
        0.5, 0.0, 3.0, "resistive model: water moved with each link, as a fraction of its mass, "
        'folded into mass and inertia; both models: the vertical model\'s added mass')
    added_mass_coefficient: float = setting(
        1.0, 0.0, 2.0, 'reactive model: C in the lateral added mass per unit length '
        'C rho pi h^2 / 4 of a section of span h (1: slender-body theory, Lighthill 1960)')
    added_mass_rotation: bool = option(
        True, "reactive model: the rotating-frame terms of the head's and rigid links' "
        'anisotropic added mass and the Munk moment (Kirchhoff; hydro.ReactiveDynamics): a '
        'turning fish goes where it points. Off, it slides on like a puck after a turn '
        '(kept for comparison)')
    axial_added_mass_ratio: float = setting(
        0.08, 0.0, 0.5, 'reactive model: added mass along a link as a fraction of the water it '
        'displaces (a prolate spheroid of fineness ratio 4: about 0.08, Lamb 1932)')
    kinematic_viscosity: float = setting(
        1.0e-6, 0.3e-6, 2.0e-6, "reactive model: the water's kinematic viscosity (m^2/s; "
        '1.0e-6 at 20 C)')
    skin_friction_factor: float = setting(
        1.0, 0.1, 10.0, 'reactive model: multiplies the laminar flat-plate friction '
        '1.328/sqrt(Re) on the wetted area (an undulating body thins its boundary layer: '
        'factors of 1-5, Bone & Lighthill; Ehrenstein & Eloy 2013)')
    water_density: float = setting(1000.0, 900.0, 1100.0, 'water density (kg/m^3)')
    normal_drag_coefficient: float = setting(
        1.5, 0.1, 5.0, 'drag coefficient across a link (a flat plate of aspect ratio 2-5 is 1.2-1.5)')
    tangential_drag_coefficient: float = setting(
        0.15, 0.001, 2.0, 'drag coefficient along a link (streamlined body)')
    linear_drag_tangential: float = setting(
        0.8, 0.0, 20.0, 'linear (skin-friction) drag along the fish, whole body (N s/m)')
    linear_drag_normal: float = setting(
        2.0, 0.0, 50.0, 'linear drag across the fish, whole body (N s/m)')
    # Servos: the three tail joints.
    joint_limit: float = setting(math.radians(60), 0.1, 1.5, 'joint angle limit (rad, +-)')
    servo_rate_limit: float = setting(8.0, 0.5, 30.0, 'servo no-load speed (rad/s)')
    servo_torque_limit: float = setting(2.5, 0.05, 10.0, 'servo stall torque (N m)')
    servo_gain: float = setting(40.0, 1.0, 200.0, 'servo position loop gain (1/s)')
    servo_torque_constant: float = setting(0.6, 0.05, 5.0, 'servo torque per amp (N m/A)')
    servo_idle_current: float = setting(0.08, 0.0, 1.0, 'servo current at rest (A)')
    servo_winding_resistance: float = setting(
        2.0, 0.0, 20.0, "servo motor's winding resistance seen through the gearbox (ohm): "
        'the full battery over it gives the stall current, 8.4 V / 2.0 ohm = 4.2 A = stall '
        'torque / torque constant')
    # Vertical plane: pump, centre of gravity, depth.
    buoyancy_force_max: float = setting(
        1.0, 0.01, 20.0, 'net weight with the pump full (N); empty gives -this')
    pump_rate: float = setting(0.25, 0.01, 5.0, 'pump fill speed (fraction of full per s)')
    vertical_drag_coefficient: float = setting(1.0, 0.1, 5.0, 'drag coefficient seen from above')
    cog_rate: float = setting(0.5, 0.01, 5.0, 'CoG slider speed (fraction of travel per s)')
    cog_pitch_max: float = setting(math.radians(25), 0.0, 1.2, 'pitch at full CoG travel (rad)')
    pitch_time_constant: float = setting(1.0, 0.05, 10.0, 'pitch response time constant (s)')
    # Power.
    battery_voltage_full: float = setting(8.4, 1.0, 30.0, 'battery voltage when full (V)')
    battery_voltage_empty: float = setting(6.6, 0.5, 29.0, 'battery voltage when empty (V)')
    battery_capacity_ah: float = setting(2.2, 0.1, 50.0, 'battery capacity (A h)')
    battery_resistance: float = setting(0.05, 0.0, 2.0, 'battery internal resistance (ohm)')
    electronics_current: float = setting(0.4, 0.0, 5.0, 'Gumstix and sensors current (A)')
    pump_current: float = setting(0.3, 0.0, 5.0, 'pump current while running (A)')

    @property
    def length(self):
        return self.head_length + sum(self.link_lengths)


@dataclasses.dataclass
class SensorConfig:
    """Noise (standard deviation), bias and rate of every sensor."""

    ir_max_range: float = 0.40  # the chapter's 40 cm (fixed by the interface contract, docs/design.md)
    ir_min_range: float = 0.02
    ir_field_of_view: float = setting(
        math.radians(20), 0.0, 1.0, 'IR cone full angle (rad); 0 casts one ray')
    ir_noise: float = setting(0.005, 0.0, 0.1, 'IR range noise (m)')
    ir_bias: float = setting(0.0, -0.1, 0.1, 'IR range bias (m)')
    compass_noise: float = setting(math.radians(1.0), 0.0, 0.5, 'head compass noise (rad)')
    compass_bias: float = setting(0.0, -math.pi, math.pi, 'head compass bias (rad)')
    gyro_noise: float = setting(0.01, 0.0, 1.0, 'yaw-rate gyro noise (rad/s)')
    gyro_bias: float = setting(0.0, -1.0, 1.0, 'yaw-rate gyro bias (rad/s)')
    inclinometer_noise: float = setting(math.radians(0.5), 0.0, 0.5, 'roll/pitch noise (rad)')
    accelerometer_noise: float = setting(0.05, 0.0, 5.0, 'accelerometer noise (m/s^2)')
    pressure_noise: float = setting(30.0, 0.0, 2000.0, 'pressure noise (Pa; 1 cm of water ~ 98 Pa)')
    pressure_bias: float = setting(0.0, -5000.0, 5000.0, 'pressure bias (Pa)')
    joint_angle_noise: float = setting(math.radians(0.5), 0.0, 0.2, 'servo angle sensor noise (rad)')
    current_noise: float = setting(0.01, 0.0, 1.0, 'servo current sensor noise (A)')
    # Rates (Hz). Each sensor publishes at its own rate, as a real driver does.
    ir_rate: float = setting(20.0, 1.0, 200.0, 'IR sampling rate (Hz)')
    imu_rate: float = setting(50.0, 1.0, 200.0, 'IMU sampling rate (Hz)')
    pressure_rate: float = setting(10.0, 1.0, 200.0, 'pressure sampling rate (Hz)')
    joint_states_rate: float = setting(50.0, 1.0, 200.0, 'servo sensor sampling rate (Hz)')
    battery_rate: float = setting(1.0, 0.1, 200.0, 'battery sampling rate (Hz)')
    ground_truth_rate: float = setting(25.0, 1.0, 200.0, 'overhead camera rate (Hz)')


@dataclasses.dataclass
class PhysicsConfig:
    physics_rate: float = setting(200.0, 50.0, 2000.0, 'physics steps per simulated second (Hz)')
    solver_iterations: int = setting(10, 1, 100, 'pymunk solver iterations per step')
