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
"""

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class TailBeat:
    frequency: float = 1.5                        # Hz
    amplitudes: tuple = (0.30, 0.45, 0.60)        # rad, head to tail
    phase_lag: float = math.pi / 3                # rad between consecutive joints
    bias: float = 0.0                             # rad, same on every joint
    ramp: float = 1.0                             # s to reach full amplitude

    def angles(self, t):
        w = 2 * math.pi * self.frequency * t
        envelope = min(1.0, t / self.ramp) if self.ramp > 0 else 1.0
        return [envelope * a * math.sin(w - i * self.phase_lag) + self.bias
                for i, a in enumerate(self.amplitudes)]
