"""How fish-like is the simulated fish's swimming? Measurements to set beside published ranges.

In-process on the simulator core (no ROS), at a fixed seed, for either hydrodynamic model
of :class:`aifi_sim.config.FishConfig` (``'resistive'`` or ``'reactive'``):

1. **Cruise sweeps** (:func:`frequency_sweep`, :func:`amplitude_sweep`): the hand-tuned
   cruise wave with its ``c1``, ``c2`` scaled so that the tail tip's peak-to-peak
   amplitude ``A`` is a given fraction of the body length ``L`` (:func:`swim_steady`
   searches the scale while the fish swims), in open water, to steady speed ``U``; the
   Strouhal number ``St = f A / U`` (Taylor, Nudds & Thomas 2003, Nature 425:707) and the
   stride ``U / (f L)`` (Bainbridge 1958, J. Exp. Biol. 35:109; Videler & Wardle 1991,
   Rev. Fish Biol. Fish. 1:23).
2. **Glide** (:func:`glide`): the tail commanded straight from steady swimming; the drag
   coefficient on the wetted area ``C_D = 2 M (-dU/dt) / (rho S U^2)`` (:func:`glide_drag`)
   beside coasting fish and the laminar flat plate ``1.328 / sqrt(Re)`` (Blasius).
3. **Sharp turn**: :mod:`aifi_learning.experiments.physics.physics_turn`.

The published ranges and their sources: :data:`aifi_learning.commands.physics.PUBLISHED`.
Every measure is a plain function of recorded samples, checkable on a synthetic track.
"""

import dataclasses
import math
from typing import NamedTuple

from aifi_msgs_py.settings import option, setting
from aifi_sim.config import FishConfig
from aifi_sim.fish import wetted_area as link_wetted_area
from aifi_sim.tank import tank_from_dict
from aifi_sim.world import FishSetup, Simulator
from aifi_swim_patterns.cruise import cruise_angles
from aifi_swim_patterns.generator import default_params
from aifi_swim_patterns.params import CruiseParams

CONTROL_RATE = 50.0          # Hz: the swim-pattern tick, as in the learning harness
MAX_SCALE = 10.0             # the setting's bound; largest_scale() is the real one


@dataclasses.dataclass
class PhysicsProtocol:
    """The settings of the measurements (SI units; ``validate`` checks the ranges)."""

    frequencies: tuple = option((0.5, 1.0, 1.5, 2.0, 2.5, 3.0), 'tail-beat frequencies of '
                                'the frequency sweep (Hz)')
    target_amplitude: float = setting(0.20, 0.02, 0.6, 'tail-tip peak-to-peak amplitude of '
                                      'the frequency sweep, fraction of body length')
    amplitude_tolerance: float = setting(0.01, 0.001, 0.1, 'the search stops within this '
                                         'of the target amplitude (fraction of L)')
    amplitude_scale: float = setting(0.0, 0.0, MAX_SCALE, "frequency sweep: a fixed factor "
                                     "on the default cruise wave's c1, c2; 0: searched per "
                                     "frequency")
    initial_scale: float = setting(1.0, 0.05, MAX_SCALE, 'first guess of the scale at the '
                                   'target amplitude (the search corrects it)')
    amplitudes: tuple = option((0.10, 0.15, 0.20, 0.25, 0.30, 0.35), 'target amplitudes of '
                               'the amplitude sweep (fraction of L)')
    sweep_frequency: float = setting(1.5, 0.2, 5.0, 'frequency of the amplitude sweep, the '
                                     'glide (Hz)')
    window: float = setting(2.0, 0.2, 20.0, 'averaging window (s; rounded to whole beats)')
    steady_tolerance: float = setting(0.01, 0.0001, 0.5, 'steady when the mean speeds of '
                                      'the last two windows differ by less than this')
    max_time: float = setting(60.0, 1.0, 600.0, 'most simulated time of one steady swim (s)')
    glide_time: float = setting(10.0, 0.5, 60.0, 'glide recorded after the tail is straight (s)')
    glide_fit: tuple = option((0.2, 1.0), 'glide: dU/dt is fitted between these times after '
                              'the tail is commanded straight (s)')
    turn_pattern: str = option('sharp_turn_left', 'the sharp turn measured',
                               choices=('sharp_turn_left', 'sharp_turn_right'))
    seed: int = setting(1, 0, 2 ** 31 - 1, "the simulator's noise")
    tank_length: float = setting(120.0, 5.0, 1000.0, 'open-water tank length (m)')
    tank_width: float = setting(30.0, 2.0, 1000.0, 'open-water tank width (m)')


class Sample(NamedTuple):
    """One control tick of a swim: time (s), centre of mass (dry masses), head yaw, tail
    tip, the CoM's speed, servo power (battery volts x servo amps, W; shaft power cannot be
    had: the servo torques the fish reports are magnitudes), whether a servo is at its
    stall torque, joint angles and targets (rad)."""

    t: float
    cx: float
    cy: float
    yaw: float
    tip_x: float
    tip_y: float
    speed: float = 0.0
    servo_power: float = 0.0
    stalled: bool = False
    joints: tuple = ()
    targets: tuple = ()


# -- the fish and its water -----------------------------------------------------------------

def open_water_tank(protocol):
    """A tank so large the fish never meets a wall (no current, no obstacle)."""
    return tank_from_dict({'tank': {'length': protocol.tank_length,
                                    'width': protocol.tank_width, 'depth': 1.0}},
                          source='<open water>')


def make_simulator(hydrodynamics, protocol, tank=None, start=None):
    """A :class:`Simulator` with one fish of the given model; default: open water, the fish
    in the middle of the -x end, heading +x."""
    tank = tank or open_water_tank(protocol)
    start = start or FishSetup(x=2.0, y=tank.width / 2, yaw=0.0)
    return Simulator(tank=tank, fish=[start], seed=protocol.seed,
                     fish_config=FishConfig(hydrodynamics=hydrodynamics))


def scaled_cruise(frequency, scale):
    """The default cruise wave at ``frequency`` with its c1, c2 multiplied by ``scale``."""
    cruise = default_params()['cruise']
    return dataclasses.replace(cruise, frequency=frequency, c1=cruise.c1 * scale,
                               c2=cruise.c2 * scale)


def largest_scale():
    """The largest scale that keeps c1, c2 inside CruiseParams' ranges."""
    cruise = default_params()['cruise']
    hi = {f.name: f.metadata['range'][1] for f in dataclasses.fields(CruiseParams)}
    return min(hi['c1'] / cruise.c1 if cruise.c1 else math.inf,
               hi['c2'] / cruise.c2 if cruise.c2 else math.inf)


def dry_masses(config):
    return (config.head_mass,) + tuple(config.link_masses)


def effective_mass(fish):
    """The mass a glide decelerates (kg): reactive, the dry masses plus each link's axial
    added mass ``m_ax``; resistive, the bodies' masses (dry x (1 + added_mass_ratio))."""
    if fish.reactive is not None:
        return sum(dry_masses(fish.config)) + sum(link.m_ax for link in fish.reactive.links)
    return sum(body.mass for body in fish.bodies)


def wetted_area(config):
    """The skin (m^2): each link's elliptic section perimeter times its length, as
    :mod:`aifi_sim.fish` computes it for the reactive model's skin friction."""
    lengths = (config.head_length,) + tuple(config.link_lengths)
    heights = (config.head_height,) + tuple(config.link_heights)
    widths = (config.head_width,) + tuple(config.link_widths)
    return sum(link_wetted_area(l, h, w) for l, h, w in zip(lengths, heights, widths))


def sample(sim, name='aifi'):
    """The :class:`Sample` of the fish now (call right after a control tick)."""
    fish = sim.fish(name)
    masses = dry_masses(fish.config)
    total = sum(masses)
    cx = sum(m * b.position.x for m, b in zip(masses, fish.bodies)) / total
    cy = sum(m * b.position.y for m, b in zip(masses, fish.bodies)) / total
    vx = sum(m * b.velocity.x for m, b in zip(masses, fish.bodies)) / total
    vy = sum(m * b.velocity.y for m, b in zip(masses, fish.bodies)) / total
    last = fish.bodies[-1]
    a, half = last.angle, fish.lengths[-1] / 2
    torques = fish.servo_torques(sim.dt)
    joints = sim.latest(name, 'joint_states')
    volts = sim.latest(name, 'battery').voltage
    limit = 0.98 * fish.config.servo_torque_limit
    return Sample(sim.time, cx, cy, fish.head.angle, last.position.x - math.cos(a) * half,
                  last.position.y - math.sin(a) * half, math.hypot(vx, vy),
                  volts * sum(joints.currents), any(abs(q) >= limit for q in torques),
                  tuple(fish.joint_angles()), tuple(fish.joint_targets))


def control_tick(sim, targets, name='aifi'):
    """Command the tail, advance one control period, return the :class:`Sample`."""
    sim.set_tail_targets(name, targets)
    sim.step(max(1, round(sim.physics.physics_rate / CONTROL_RATE)))
    return sample(sim, name)


# -- measures on a track ----------------------------------------------------------------------

def whole_beats(frequency, window):
    """``window`` rounded to a whole number (at least 1) of beats (s)."""
    return max(1, round(window * frequency)) / frequency


def _index(samples, t):
    """The index of the sample nearest to time ``t`` (samples evenly spaced in time)."""
    dt = (samples[-1].t - samples[0].t) / max(1, len(samples) - 1)
    i = round((t - samples[0].t) / dt) if dt > 0 else 0
    return min(len(samples) - 1, max(0, i))


def _at(samples, t):
    return samples[_index(samples, t)]


def window_speed(samples, window, end=None):
    """Mean speed (m/s) over ``[end - window, end]``: the chord of the centre of mass over
    the time (over whole beats the sideways recoil cancels)."""
    end = samples[-1].t if end is None else end
    a, b = _at(samples, end - window), _at(samples, end)
    return math.hypot(b.cx - a.cx, b.cy - a.cy) / (b.t - a.t) if b.t > a.t else 0.0


def tip_amplitude(samples, frequency, window, end=None):
    """Tail-tip peak-to-peak amplitude (m), the mean over the whole beats of the last
    ``window``: for each beat, the tip's excursion across the chord of the centre of
    mass over that beat (the swimming direction of that beat)."""
    end = samples[-1].t if end is None else end
    period, beats, amplitudes = 1.0 / frequency, max(1, round(window * frequency)), []
    for k in range(beats):
        i, j = _index(samples, end - (k + 1) * period), _index(samples, end - k * period)
        a, b = samples[i], samples[j]
        norm = math.hypot(b.cx - a.cx, b.cy - a.cy) or 1.0
        nx, ny = (a.cy - b.cy) / norm, (b.cx - a.cx) / norm
        side = [(s.tip_x - a.cx) * nx + (s.tip_y - a.cy) * ny for s in samples[i:j + 1]]
        amplitudes.append(max(side) - min(side))
    return sum(amplitudes) / len(amplitudes)


def strouhal(frequency, amplitude, speed):
    """St = f A / U, A peak-to-peak (Taylor, Nudds & Thomas 2003)."""
    return frequency * amplitude / speed if speed > 0 else math.inf


def stride(speed, frequency, length):
    """Distance per tail beat in body lengths, U / (f L) (Bainbridge 1958)."""
    return speed / (frequency * length)


def mean_of(samples, field, start):
    values = [getattr(s, field) for s in samples if s.t >= start - 1e-9]
    return sum(values) / len(values) if values else 0.0


def joint_tracking(samples, start):
    """The worst joint's achieved over commanded peak-to-peak angle since ``start``."""
    kept = [s for s in samples if s.t >= start - 1e-9]
    ratios = []
    for i in range(len(kept[0].joints)):
        want = max(s.targets[i] for s in kept) - min(s.targets[i] for s in kept)
        got = max(s.joints[i] for s in kept) - min(s.joints[i] for s in kept)
        if want > 1e-6:
            ratios.append(got / want)
    return min(ratios) if ratios else 1.0


def slope(ts, ys):
    """Least-squares slope of y against t."""
    mt, my = sum(ts) / len(ts), sum(ys) / len(ys)
    stt = sum((t - mt) ** 2 for t in ts)
    return sum((t - mt) * (y - my) for t, y in zip(ts, ys)) / stt if stt > 0 else math.nan


def fit_exponent(xs, ys):
    """b of y = a x^b, least squares on the logarithms."""
    return slope([math.log(x) for x in xs], [math.log(y) for y in ys])


# -- steady cruise ------------------------------------------------------------------------------

@dataclasses.dataclass
class SwimResult:
    """One steady swim (the last window); ``steady``: the speed criterion was met,
    ``on_target``: the amplitude is within tolerance (always True at a fixed scale)."""

    hydrodynamics: str
    frequency: float
    scale: float
    speed: float
    amplitude: float
    length: float
    sim_time: float
    steady: bool
    on_target: bool
    speed_change: float          # relative change of the mean speed over the last two windows
    servo_power: float
    stalled: float               # fraction of ticks with a servo at its stall torque
    tracking: float              # see joint_tracking
    heading_deg: float           # direction of the last window's chord (0: straight on)
    wave_length: float           # of the commanded body wave, 2 pi / k (m)

    @property
    def amplitude_l(self):
        return self.amplitude / self.length

    @property
    def strouhal(self):
        return strouhal(self.frequency, self.amplitude, self.speed)

    @property
    def stride(self):
        return stride(self.speed, self.frequency, self.length)

    @property
    def slip(self):
        """U over the commanded wave's speed f lambda."""
        return self.speed / (self.frequency * self.wave_length)

    def row(self):
        """Every field and derived value, with the wave's c1, c2 (a dict)."""
        cruise = scaled_cruise(self.frequency, self.scale)
        data = dataclasses.asdict(self)
        data.update(c1=cruise.c1, c2=cruise.c2, speed_bl=self.speed / self.length,
                    amplitude_l=self.amplitude_l, strouhal=self.strouhal, stride=self.stride,
                    slip=self.slip)
        return data


def swim_steady(sim, frequency, scale, protocol, target=None, samples=None):
    """Swim the scaled cruise wave until the speed is steady (and, with ``target`` A/L,
    the amplitude on target), at most ``protocol.max_time`` s; returns a
    :class:`SwimResult`. After every window past two windows since the last change, a
    tip amplitude off target by more than the tolerance rescales the wave
    (:func:`next_scale`) and restarts the clock."""
    samples = [] if samples is None else samples
    fish, window = sim.fish('aifi'), whole_beats(frequency, protocol.window)
    length = fish.config.length
    per_window = round(window * CONTROL_RATE)
    start, changed, ticks, tried = sim.time, 0.0, 0, []
    while True:
        cruise = scaled_cruise(frequency, scale)
        samples.append(control_tick(sim, cruise_angles(sim.time - start, cruise)))
        if not math.isfinite(samples[-1].cx):
            raise FloatingPointError(f'the fish left the numbers at t = {sim.time:.2f} s')
        ticks += 1
        elapsed = sim.time - start
        if elapsed - changed < 2 * window - 1e-9 or ticks % per_window:
            if elapsed < protocol.max_time - 1e-9:
                continue
        amplitude = tip_amplitude(samples, frequency, window)
        off = abs(amplitude / length - target) if target is not None else 0.0
        on_target = off <= protocol.amplitude_tolerance
        u1, u0 = window_speed(samples, window), window_speed(samples, window, sim.time - window)
        change = abs(u1 - u0) / u1 if u1 > 0 else math.inf
        done = elapsed >= protocol.max_time - 1e-9
        if not on_target and not done:
            tried.append((scale, amplitude))
            scale, changed = next_scale(tried, target * length), elapsed
            continue
        if change < protocol.steady_tolerance or done:
            return _swim_result(sim, frequency, scale, samples, window, u1, amplitude,
                                elapsed, change < protocol.steady_tolerance, on_target, change)


def _swim_result(sim, frequency, scale, samples, window, speed, amplitude, elapsed, steady,
                 on_target, change):
    fish, since = sim.fish('aifi'), sim.time - window
    a, b = _at(samples, since), samples[-1]
    cruise = scaled_cruise(frequency, scale)
    return SwimResult(
        hydrodynamics=fish.config.hydrodynamics, frequency=frequency, scale=scale,
        speed=speed, amplitude=amplitude, length=fish.config.length, sim_time=elapsed,
        steady=steady, on_target=on_target, speed_change=change,
        servo_power=mean_of(samples, 'servo_power', since),
        stalled=mean_of(samples, 'stalled', since), tracking=joint_tracking(samples, since),
        heading_deg=math.degrees(math.atan2(b.cy - a.cy, b.cx - a.cx)),
        wave_length=2 * math.pi / cruise.wave_number if cruise.wave_number else math.inf)


def next_scale(tried, target):
    """The next scale of the amplitude search from the (scale, amplitude) pairs tried so
    far: a secant step on log A against log scale (the exponent kept in [0.5, 2]; A is
    close to proportional to the scale, more so at low amplitude), from a single pair
    A proportional to the scale."""
    scale, amplitude = tried[-1]
    exponent = 1.0
    if len(tried) > 1 and tried[-2][0] != scale and tried[-2][1] > 0 and amplitude > 0:
        exponent = math.log(amplitude / tried[-2][1]) / math.log(scale / tried[-2][0])
        exponent = min(2.0, max(0.5, exponent))
    step = (target / max(amplitude, 1e-6)) ** (1 / exponent)
    return min(largest_scale(), max(0.02, scale * step))


def frequency_sweep(hydrodynamics, protocol, out=print):
    """:func:`swim_steady` at each of ``protocol.frequencies``, amplitude searched (or the
    fixed ``amplitude_scale``), each from rest; the scale found is the next guess."""
    results, scale = [], protocol.amplitude_scale or protocol.initial_scale
    search = protocol.target_amplitude if not protocol.amplitude_scale else None
    for f in protocol.frequencies:
        r = swim_steady(make_simulator(hydrodynamics, protocol), f, scale, protocol, search)
        out(f'  {hydrodynamics} {f:g} Hz: scale {r.scale:.3f}, U {r.speed:.3f} m/s, '
            f'A/L {r.amplitude_l:.3f}, St {r.strouhal:.2f}, stride {r.stride:.2f}'
            f'{"" if r.steady else " (not steady)"}{"" if r.on_target else " (A off target)"}')
        results.append(r)
        scale = r.scale if search is not None else scale
    return results


def hand_tuned_cruise(hydrodynamics, protocol, out=print):
    """:func:`swim_steady` on the hand-tuned cruise wave itself (the swim-pattern
    defaults, ``config/swim_patterns.yaml``), from rest: what ``cruise_straight`` does."""
    frequency = default_params()['cruise'].frequency
    r = swim_steady(make_simulator(hydrodynamics, protocol), frequency, 1.0, protocol)
    out(f'  {hydrodynamics} hand-tuned cruise ({frequency:g} Hz): U {r.speed:.3f} m/s, '
        f'A/L {r.amplitude_l:.3f}, St {r.strouhal:.2f}, stride {r.stride:.2f}'
        f'{"" if r.steady else " (not steady)"}')
    return r


def amplitude_sweep(hydrodynamics, protocol, scale_at_target=None, out=print):
    """:func:`swim_steady` at ``protocol.sweep_frequency`` for each of ``protocol.amplitudes``
    (first guess: proportional to the scale found at the target amplitude)."""
    base = scale_at_target or protocol.initial_scale
    results = []
    for target in protocol.amplitudes:
        guess = min(largest_scale(), base * target / protocol.target_amplitude)
        r = swim_steady(make_simulator(hydrodynamics, protocol), protocol.sweep_frequency,
                        guess, protocol, target)
        out(f'  {hydrodynamics} A/L {r.amplitude_l:.3f}: U {r.speed:.3f} m/s, St '
            f'{r.strouhal:.2f}{"" if r.steady else " (not steady)"}')
        results.append(r)
    return results


def speed_exponents(by_frequency, by_amplitude):
    """Fitted exponents of U against f (frequency sweep), against A (amplitude sweep) and
    against f A (both sweeps pooled): 1, 1 and 1 if U = f A / St at a constant St."""
    def fit(results, x):
        kept = [r for r in results if r.speed > 0]
        if len(kept) < 2:
            return math.nan
        return fit_exponent([x(r) for r in kept], [r.speed for r in kept])
    return {'u_vs_f': fit(by_frequency, lambda r: r.frequency),
            'u_vs_a': fit(by_amplitude, lambda r: r.amplitude),
            'u_vs_fa': fit(list(by_frequency) + list(by_amplitude),
                           lambda r: r.frequency * r.amplitude)}


# -- glide ----------------------------------------------------------------------------------------

def glide_drag(ts, speeds, mass, rho, area, viscosity, length):
    """``C_D = 2 M (-dU/dt) / (rho S U^2)`` from a speed trace: dU/dt the least-squares
    slope, U the mean speed; with ``Re = U L / nu`` and the laminar flat plate's
    ``1.328 / sqrt(Re)`` for comparison."""
    u = sum(speeds) / len(speeds)
    decel = -slope(ts, speeds)
    re = u * length / viscosity
    return {'speed': u, 'deceleration': decel, 'cd': 2 * mass * decel / (rho * area * u * u),
            're': re, 'cd_laminar': 1.328 / math.sqrt(re) if re > 0 else math.inf}


def glide(hydrodynamics, protocol, scale, out=print):
    """Steady at ``sweep_frequency`` and the target amplitude, then the tail straight for
    ``glide_time`` s: the trace (t since the command, CoM speed) and its drag at the
    start (fit window ``glide_fit``) and over the glide."""
    sim = make_simulator(hydrodynamics, protocol)
    steady = swim_steady(sim, protocol.sweep_frequency, scale, protocol,
                         protocol.target_amplitude)
    fish, t0 = sim.fish('aifi'), sim.time
    trace = [(0.0, sample(sim).speed)]
    while sim.time - t0 < protocol.glide_time - 1e-9:
        s = control_tick(sim, (0.0, 0.0, 0.0))
        trace.append((s.t - t0, s.speed))
    cfg, mass, area = fish.config, effective_mass(fish), wetted_area(fish.config)
    lo, hi = protocol.glide_fit
    fit = [(t, u) for t, u in trace if lo - 1e-9 <= t <= hi + 1e-9]
    start = glide_drag([t for t, _ in fit], [u for _, u in fit], mass, cfg.water_density,
                       area, cfg.kinematic_viscosity, cfg.length)
    half = next((t for t, u in trace if u <= steady.speed / 2), None)
    summary = dict(start, steady_speed=steady.speed, effective_mass=mass, wetted_area=area,
                   half_speed_time=half, final_speed=trace[-1][1], scale=steady.scale,
                   distance=sum((b[0] - a[0]) * (a[1] + b[1]) / 2
                                for a, b in zip(trace, trace[1:])))
    out(f'  {hydrodynamics} glide from {steady.speed:.3f} m/s: -dU/dt {start["deceleration"]:.4f}'
        f' m/s^2, C_D {start["cd"]:.4f} at Re {start["re"]:.3g} (laminar plate '
        f'{start["cd_laminar"]:.4f})')
    return trace, summary, local_drag(trace, mass, cfg, area)


def local_drag(trace, mass, config, area, span=0.5):
    """C_D and Re along a glide trace, from the slope over ``span`` s around each point."""
    dt = trace[1][0] - trace[0][0]
    half = max(1, round(span / dt / 2))
    rows = []
    for i in range(half, len(trace) - half, half):
        part = trace[i - half:i + half + 1]
        d = glide_drag([t for t, _ in part], [u for _, u in part], mass,
                       config.water_density, area, config.kinematic_viscosity, config.length)
        rows.append((trace[i][0], d['speed'], d['re'], d['cd']))
    return rows

