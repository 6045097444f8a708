"""The own parameters of ``sim_node`` and ``tail_beat`` (the driver's and the test signal's).

Each field is an :func:`aifi_msgs_py.settings.setting` (a number with its range) or an
:func:`~aifi_msgs_py.settings.option` (a file name, a switch, a list); the nodes declare
one top-level ROS parameter per field, and ``sim_node`` the settings of
:mod:`aifi_sim.config` under ``fish.*``, ``sensors.*`` and ``physics.*``
(:data:`SIM_NODE_GROUPS`). ``--help`` lists them from here.
"""

import dataclasses
import math

from aifi_msgs_py import coordination
from aifi_msgs_py.settings import option, setting
from aifi_sim import config


@dataclasses.dataclass(frozen=True)
class SimNodeParams:
    """sim_node's tank, seed, timing, lockstep and display settings."""

    tank_file: str = option('', 'tank YAML file; empty for the built-in 3.0 x 2.0 x 1.0 m tank')
    seed: int = setting(0, 0, 2**31 - 1, 'seed of every noise sample')
    control_rate: float = setting(
        50.0, 5.0, 500.0, 'control ticks per simulated second: /clock step and lockstep unit (Hz)')
    real_time_factor: float = setting(
        1.0, 0.01, 1000.0, 'free-running speed: simulated seconds per wall second')
    lockstep: bool = option(
        False, 'advance a tick only after every fish answered with a tail command')
    lockstep_timeout: float = setting(
        2.0, 0.001, 3600.0, 'wall seconds to wait for a lockstep answer before advancing anyway')
    lockstep_expect: tuple = option(
        ('',), "lockstep: full names of the nodes (e.g. '/aifi/behaviour_node') that must have "
        'announced on lockstep/answer (they hear /clock) before the first tick is taken; '
        "'' entries are ignored")
    paused: bool = option(
        False, 'hold simulated time: no tick is taken while true (a reset holds at tick 0)')
    marker_rate: float = setting(5.0, 0.1, 50.0, 'markers per simulated second (Hz)')
    draw_desired_path: bool = option(
        True, "draw the border task's desired path in the markers: the tank's border inset by "
        "the coordination source's follow_wall.appointed_distance plus half the fish's head "
        'width (the evaluation\'s path), at its keep_level.desired_depth')
    coordination_source: str = option(
        coordination.SOURCE_NODE, 'the node whose coordination parameters the drawn desired '
        "path follows at run time: a node name in each fish's namespace, or a full name; "
        "'' follows none (the defaults hold)", read_only=True)
    fish_namespaces: tuple = option(
        ('',), "namespace of each fish in the tank; '' is the node's own namespace")
    fish_names: tuple = option(
        ('',), "name of each fish in the simulator (it keys the fish's noise streams); a missing "
        "or '' entry is taken from the fish's namespace")
    start_poses: tuple = option(
        (1.5, 1.0, 0.0, 0.5), 'x, y (m), yaw (rad, in [-pi, pi]), depth (m) of each fish, four '
        'numbers per fish')


SIM_NODE_GROUPS = {'': SimNodeParams, 'fish': config.FishConfig,
                   'sensors': config.SensorConfig, 'physics': config.PhysicsConfig}


@dataclasses.dataclass(frozen=True)
class TailBeatNodeParams:
    """tail_beat's wave (:class:`aifi_sim.tail_beat.TailBeat`) and rate."""

    frequency: float = setting(1.5, 0.1, 5.0, 'tail-beat frequency (Hz)')
    amplitude_scale: float = setting(
        1.0, 0.0, 2.0, 'scale on the default joint amplitudes (0.20, 0.30, 0.40) rad')
    phase_lag: float = setting(
        math.pi / 3, 0.0, math.pi, 'phase lag between consecutive joints (rad)')
    bias: float = setting(0.0, -1.0, 1.0, 'bias on every joint (rad); positive turns right')
    control_rate: float = setting(   # the tick period is fixed at start-up
        50.0, 5.0, 500.0, 'command rate on simulated time (Hz)', read_only=True)


TAIL_BEAT_GROUPS = {'': TailBeatNodeParams}
