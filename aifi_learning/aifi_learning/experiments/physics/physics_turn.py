"""The sharp turn of the physics check: yaw and yaw rate of the head against time.

The sharp turn from rest as the learning harness runs it
(:func:`aifi_learning.harness.swim_trials.run_pattern_trial`: the swim-pattern generator at
50 Hz, the default tank and start), with the head's ground-truth yaw and yaw rate read at
every physics step (200 Hz), to set beside fish fast-starts: Domenici & Blake 1997
(J. Exp. Biol. 200:1165) review them; the stage-1 turning rate (the angle of the first
bend over its duration) and the peak turning rate are the measures of that literature
(e.g. Domenici, Standen & Levine 2004, J. Exp. Biol. 207:2339). The protocol settings are
:class:`aifi_learning.experiments.physics.physics_check.PhysicsProtocol`'s.
"""

import math

from aifi_sim.config import FishConfig
from aifi_sim.world import Simulator
from aifi_swim_patterns.generator import SwimPatternGenerator, default_params
from aifi_swim_patterns.params import SharpTurnParams
from aifi_learning.experiments.physics.physics_check import CONTROL_RATE
from aifi_learning.harness.swim_trials import run_pattern_trial


def learned_sharp_turn(summary):
    """The pattern parameters with the sharp turn of a results summary (the dict of
    docs/results/summary.json: ``stages.sharp_turn.learned``, keys ``sharp_turn.NAME``)."""
    learned = summary['stages']['sharp_turn']['learned']
    values = {key.split('.', 1)[1]: float(v) for key, v in learned.items()
              if key.startswith('sharp_turn.')}
    return dict(default_params(), sharp_turn=SharpTurnParams(**values))


def unwrap(angles):
    """Angles (rad) without the jumps of 2 pi."""
    out = list(angles[:1])
    for a in angles[1:]:
        out.append(out[-1] + math.remainder(a - out[-1], 2 * math.pi))
    return out


def sharp_turn_trace(hydrodynamics, protocol, params=None):
    """The sharp turn from rest as the learning harness runs it (the generator at 50 Hz,
    the default tank and start, ``run_pattern_trial``), with the head's ground-truth yaw
    and yaw rate read at every physics step: a list of (t, yaw rad, yaw rate rad/s)
    from the command, and whether the pattern reported done."""
    params = params or default_params()
    sim = Simulator(seed=protocol.seed, fish_config=FishConfig(hydrodynamics=hydrodynamics))
    generator = SwimPatternGenerator(params, control_period=1.0 / CONTROL_RATE)
    steps = max(1, round(sim.physics.physics_rate / CONTROL_RATE))
    t0 = sim.time
    generator.command(protocol.turn_pattern, t0)
    truth = sim.ground_truth()
    times, yaws, rates = [0.0], [truth.yaw], [truth.yaw_rate]
    done = False
    while sim.time - t0 < 20.0:
        out = generator.update(sim.time)
        sim.set_tail_targets('aifi', out.joints)
        sim.set_buoyancy('aifi', out.pump)
        sim.set_cog('aifi', out.cog)
        if out.done is not None:
            done = True
            break
        for _ in range(steps):
            sim.step(1)
            truth = sim.ground_truth()
            times.append(sim.time - t0)
            yaws.append(truth.yaw)
            rates.append(truth.yaw_rate)
    return list(zip(times, unwrap(yaws), rates)), done, sim.bumps()


def turn_summary(trace, side, bend_duration):
    """Peak yaw rate toward ``side`` (+1: counter-clockwise, a left turn) in deg/s, its
    time, the final and the largest turning angle (deg) and the mean rate over the bend
    (the fast-start literature's stage 1)."""
    t0, yaw0 = trace[0][0], trace[0][1]
    toward = [(t, side * math.degrees(y - yaw0), side * math.degrees(r)) for t, y, r in trace]
    peak = max(toward, key=lambda p: p[2])
    bend = min(toward, key=lambda p: abs(p[0] - t0 - bend_duration))
    return {'peak_rate_deg_s': peak[2], 'time_to_peak_s': peak[0] - t0,
            'final_angle_deg': toward[-1][1], 'largest_angle_deg': max(p[1] for p in toward),
            'bend_mean_rate_deg_s': bend[1] / bend_duration, 'duration_s': toward[-1][0] - t0}


def sharp_turn(hydrodynamics, protocol, params=None, label='hand-tuned', out=print):
    """:func:`sharp_turn_trace` and :func:`turn_summary`, with the chapter's payoff (the
    compass's final turning angle from ``run_pattern_trial``) for comparison."""
    params = params or default_params()
    trace, done, bumps = sharp_turn_trace(hydrodynamics, protocol, params)
    side = 1.0 if protocol.turn_pattern == 'sharp_turn_left' else -1.0
    summary = turn_summary(trace, side, params['sharp_turn'].bend_duration)
    sim = Simulator(seed=protocol.seed, fish_config=FishConfig(hydrodynamics=hydrodynamics))
    payoff = run_pattern_trial(protocol.turn_pattern, params, seed=protocol.seed, sim=sim)
    summary.update(label=label, done=done, bumps=bumps, payoff_turn_deg=payoff.turn_deg)
    out(f'  {hydrodynamics} {label} sharp turn: peak {summary["peak_rate_deg_s"]:.0f} deg/s at '
        f'{summary["time_to_peak_s"]:.2f} s, final {summary["final_angle_deg"]:.1f} deg '
        f'(compass payoff {payoff.turn_deg:.1f} deg)')
    return trace, summary
