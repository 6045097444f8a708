"""A scripted tail beat: a travelling wave sampled at the three tail joints.

Joint i (1..3) follows

    phi_i(t) = A_i sin(2 pi f t - (i - 1) dphi) + b

with amplitudes ``A_i`` growing toward the tail, so that the wave travels
from head to tail (the phase lag ``dphi`` per joint) and pushes water
backward; a common bias ``b`` bends the mean tail shape and turns the fish
(positive angles rotate a link counter-clockwise seen from above, which
swings the tail to the fish's right: a positive bias turns it right). The
amplitude ramps up linearly over the first ``ramp`` seconds: a wave switched
on at full amplitude kicks the head sideways once and leaves a heading
offset that a symmetric wave never takes back.
This is the driver-level test signal of issue 2 and the demo; the swim
patterns proper live in ``aifi_swim_patterns``.

The default amplitudes make a fish-like wave for the reactive hydrodynamics
(docs/physics.md): the tail tip swings about 0.19 L peak to peak (fish:
about one fifth of the length, Bainbridge 1958), and at 1.5 Hz the fish
cruises in open water at 1.23 BL/s, Strouhal 0.24 and a stride of 0.82 L
a beat (fish: St 0.2-0.4, stride 0.5-0.9 L). The earlier (0.30, 0.45, 0.60)
rad, sized for the resistive model, swing the tip 0.42 L in the reactive
model (St 0.30 but a stride of 1.4 L).
"""

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class TailBeat:
    frequency: float = 1.5                        # Hz
    amplitudes: tuple = (0.20, 0.30, 0.40)        # rad, head to tail: tip 0.19 L p-p
    phase_lag: float = math.pi / 3                # rad between consecutive joints
    bias: float = 0.0                             # rad, same on every joint
    ramp: float = 1.0                             # s to reach full amplitude

    def angles(self, t):
        w = 2 * math.pi * self.frequency * t
        envelope = min(1.0, t / self.ramp) if self.ramp > 0 else 1.0
        return [envelope * a * math.sin(w - i * self.phase_lag) + self.bias
                for i, a in enumerate(self.amplitudes)]
