"""What Algorithm 6.1 learns: one swim pattern's parameters and the payoff they earn.

Section 6.3: "we define the learning objective for each of robotic fish
swim patterns according to their functions ... In our situation, the
linear speed is measured by an overhead camera; the angular speed and the
power consumption are measured by an embedded compass and an electric
current sensor respectively". Each :class:`SwimObjective` is one such
learning problem, and the one place both learning paths (in-process,
:mod:`aifi_learning.experiments.training.swim_learning`; through ROS,
:mod:`aifi_learning.ros_clients.policy_gradient_tuner`) take it from:

``sharp_turn`` (default; the chapter's experiment 6.5.1)
    theta: the eight ``sharp_turn.*``. A ``sharp_turn_left`` from rest in
    the default tank, run until it reports done; payoff: "the final turning
    angle once sharp-turning finishes" (deg) from the head compass.
``cruise_speed``
    theta: the four ``cruise.*`` (frequency, c1, c2, wave_number).
    ``cruise_straight`` from rest along a 50 m lane
    (``aifi_sim/tanks/cruise_lane.yaml``) for 30 s of simulated time;
    payoff: the speed (m/s) along the overhead camera's track
    (:func:`~aifi_swim_patterns.payoff.track_speed`) over the last 5 s.
``efficiency``
    theta as cruise_speed, the same run; payoff: that speed per watt of
    servo power (m/s/W = m/J): the servo currents (``joint_states``
    effort) times the battery voltage, over the same 5 s.

Why 25 s of settling, then 5 s measured. The payoff must be the *steady*
cruise speed, not the start from rest. On the reactive model the fish
takes a roughly constant *distance*, 3-4 m (7 body lengths), to reach 95 %
of its steady speed, so slow waves take longest. Measured with
:func:`~aifi_learning.harness.swim_trials.run_pattern_trial` (seed 0, a
200 m tank; steady: the camera-track speed over 70-80 s; the mean speed
over whole beats, about 2 s, against time): the hand-tuned wave (0.8 Hz,
0.276 m/s steady) reaches 90 % of it after 11.7 s, 95 % after 14.1 s,
98 % after 17.4 s; the slowest plausible waves, the hand-tuned wave at
half its amplitude (0.142 m/s) or at 0.5 Hz (0.169 m/s), reach 95 % after
22.9 s and 21.1 s. The 25-30 s window measures 99.9 % of the hand-tuned
steady speed and 98.1 % and 98.7 % of those two; waves of 0.3 m/s and more
are within 0.2 %. The old 6-10 s window (from a 1.5 Hz wave on the
resistive model, which settled in 2.5 s) measured 80 % of the hand-tuned
speed and 57 % of the half-amplitude wave's, rewarding quick starts over
speed. Only much slower waves still (0.1 m/s: the hand-tuned amplitude at
0.3 Hz, or half of it at 0.5 Hz) are measured short, by 9-10 %. 5 s is
four beats at the hand-tuned frequency (1.5 even at the lowest, 0.3 Hz).
The fastest waves inside the ranges (3 Hz, about 1.4 m/s) cover 45.5 m in
the 30 s (the longest of 105 waves, 100 of them random across the ranges),
so the lane is 50 m; the waves the learnings visit drift under 1 m
sideways in the 30 s, and only large amplitudes at high frequency swim
curves wide enough (several metres) to reach the side walls of the 10 m
wide lane. A 30 s run costs about 0.25 s of one core.

Gymnasium-style, one run of an objective is a one-step episode::

    action       theta (``names``, inside ``bounds``): the parameter group
    reset(seed)  the tank rebuilt, the fish at ``start`` at rest, run seed ``seed``
    step(theta)  ``pattern`` commanded; run until done (sharp turn) or for
                 ``duration`` simulated s (cruise); samples collected:
                 compass yaws, camera track, servo currents, battery voltage
    reward       ``payoff(samples)``; terminated after the one step

:meth:`SwimObjective.run_in_process` is that episode on the simulator core;
the ROS client collects the same :class:`RunSamples` from ``imu``,
``ground_truth/odom``, ``joint_states`` and ``battery`` and calls the same
``payoff``. The overhead camera is evaluation, as the chapter's was: no
controller reads it.

``tau`` is the termination threshold of (6.9) in the payoff's own unit
(1 deg for the turn, as before; under 1 % of the hand-tuned payoff for the
others: 0.7 % of its speed, 0.35 % of its speed per watt), since
|E[r_t] - E[r_t-1]| < 1 would otherwise hold at once for a speed in m/s.
"""

import dataclasses
import functools
from importlib import resources
from typing import Optional, Tuple

from aifi_msgs_py.settings import ranged_fields
from aifi_sim.world import FishSetup
from aifi_swim_patterns import payoff as probes
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.params import PARAMETER_GROUPS

from aifi_learning.harness.swim_trials import run_pattern_trial

WINDOW_EPS = 1e-4   # s: stamps on a window edge count in (physics steps are 5 ms apart)
DEFAULT_START = (1.5, 1.0, 0.0, 0.5)   # x, y (m), yaw (rad), depth (m): sim_node's default
LANE_START = (0.6, 5.0, 0.0, 0.5)      # the lane's start: tail clear of the wall at x = 0


@dataclasses.dataclass(frozen=True)
class SwimObjective:
    """One learning problem of Algorithm 6.1; see the module docstring."""

    name: str
    group: str                 # parameter prefix on swim_pattern_node ('sharp_turn', 'cruise')
    pattern: str               # what a run commands
    measure: str               # 'turn', 'speed' or 'efficiency'
    label: str                 # what the payoff is, for messages
    unit: str
    digits: int                # decimals worth printing
    tau: float                 # (6.9) threshold, in ``unit``
    tank_file: str = ''        # '' the default tank, else a file of aifi_sim/tanks
    start: Tuple[float, float, float, float] = DEFAULT_START
    settle: Optional[float] = None    # s from the start before measuring (continuous patterns)
    window: Optional[float] = None    # s measured after ``settle``

    # -- theta ------------------------------------------------------------------------

    @property
    def params_cls(self):
        return PARAMETER_GROUPS[self.group]

    @property
    def names(self):
        return [name for name, *_ in ranged_fields(self.params_cls)]

    @property
    def bounds(self):
        return [bounds for _, _, bounds, _ in ranged_fields(self.params_cls)]

    @property
    def parameter_names(self):
        """The ROS parameters of swim_pattern_node that theta sets."""
        return [f'{self.group}.{name}' for name in self.names]

    def theta_of(self, params):
        """theta from a parameter dataclass of the group."""
        return [getattr(params, name) for name in self.names]

    def theta0(self):
        """The hand-tuned values (``config/swim_patterns.yaml``, the same as the defaults)."""
        return self.theta_of(default_params()[self.group])

    def params_of(self, theta):
        return self.params_cls(**dict(zip(self.names, (float(v) for v in theta))))

    def swim_params(self, theta):
        """Every parameter group, this one set to ``theta`` (the generator's input)."""
        return dict(default_params(), **{self.group: self.params_of(theta)})

    # -- the run ----------------------------------------------------------------------

    @property
    def duration(self):
        """Simulated s a run lasts; None: until the pattern reports done."""
        return None if self.settle is None else self.settle + self.window

    def tank_path(self):
        """The tank file, as a path ``sim_node``'s ``tank_file`` takes ('' the default)."""
        if not self.tank_file:
            return ''
        return str(resources.files('aifi_sim') / 'tanks' / self.tank_file)

    def run_in_process(self, theta, seed):
        """One run on the simulator core (:func:`~aifi_learning.harness.swim_trials.run_pattern_trial`)."""
        x, y, yaw, depth = self.start
        # a cruise run may last longer than run_pattern_trial's default limit (20 s)
        limit = {} if self.duration is None else {'max_duration': self.duration + 1.0}
        result = run_pattern_trial(self.pattern, self.swim_params(theta), seed=seed,
                                   duration=self.duration, tank=_tank(self.tank_path()) if self.tank_file else None,
                                   start=FishSetup(x=x, y=y, yaw=yaw, depth=depth), **limit)
        return self.payoff(result.samples())

    # -- the payoff -------------------------------------------------------------------

    def in_window(self, stamped, t0):
        """The samples of ``stamped`` ((t, ...) tuples) inside the measuring window."""
        begin, end = t0 + self.settle - WINDOW_EPS, t0 + self.duration + WINDOW_EPS
        return [s for s in stamped if begin <= s[0] <= end]

    def window_end(self, t0):
        return t0 + self.duration

    def payoff(self, samples):
        """The payoff of one run from its :class:`RunSamples`."""
        if self.measure == 'turn':
            return probes.turning_angle(samples.yaws, side=-1.0)   # a left turn
        speed = probes.track_speed(self.in_window(samples.track, samples.t0))
        if self.measure == 'speed':
            return speed
        power = probes.servo_power([c for _, c in self.in_window(samples.currents, samples.t0)],
                                   [v for _, v in self.in_window(samples.voltages, samples.t0)])
        return probes.efficiency(speed, power)

    def format(self, value):
        return f'{value:.{self.digits}f} {self.unit}'


_CRUISE = dict(group='cruise', pattern='cruise_straight', tank_file='cruise_lane.yaml',
               start=LANE_START, settle=25.0, window=5.0)

OBJECTIVES = {objective.name: objective for objective in (
    SwimObjective('sharp_turn', 'sharp_turn', 'sharp_turn_left', 'turn', 'turning angle',
                  'deg', 1, tau=1.0),
    SwimObjective('cruise_speed', measure='speed', label='cruise speed', unit='m/s', digits=4,
                  tau=0.002, **_CRUISE),
    SwimObjective('efficiency', measure='efficiency', label='speed per watt', unit='m/J',
                  digits=5, tau=0.0001, **_CRUISE),
)}
DEFAULT_OBJECTIVE = 'sharp_turn'


def get_objective(name):
    """The objective called ``name`` (or ``name`` itself if it is one); ``ValueError`` naming it."""
    if isinstance(name, SwimObjective):
        return name
    try:
        return OBJECTIVES[name]
    except KeyError:
        raise ValueError(f'unknown objective {name!r} (known: {", ".join(OBJECTIVES)})') \
            from None


@functools.lru_cache(maxsize=None)
def _tank(path):
    from aifi_sim.tank import load_tank
    return load_tank(path or None)


def run_job(job):
    """(objective name, theta, seed) -> payoff: one run, top level so pools can pickle it."""
    name, theta, seed = job
    return OBJECTIVES[name].run_in_process(theta, seed)
