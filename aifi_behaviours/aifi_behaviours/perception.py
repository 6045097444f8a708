"""What the behaviours know of the world: the recent readings of the fish's own sensors.

No position, no speed: Aifi cannot localise itself (chapter 6.2). The
behaviours see the four IR ranges (the latest, and how the right and left
ones are changing), the depth from the pressure sensor, and the compass.
Bad samples (NaN, infinite, negative, beyond the sensor's full scale:
:data:`aifi_msgs_py.readings.FULL_SCALE`) are dropped and counted.
"""

import collections
import math

from aifi_msgs_py.readings import in_full_scale
from aifi_msgs_py.sim_time import at_clock_resolution

ATMOSPHERE_PA = 101325.0
RHO_G = 1000.0 * 9.81
# A reading stamped exactly a window's length before the latest is in the window: the
# stamps fall on the control ticks, and without the slack the float subtraction
# (16.1 - 0.4 > 15.7) decided whether the edge reading, which moves an end-point rate by
# up to 0.1 m/s, counted.
STAMP_SLACK = 1e-6


class Perception:

    def __init__(self, max_range=0.40, rate_window=0.4):
        self.max_range = max_range
        self.rate_window = rate_window
        self.ranges = {'front': max_range, 'left': max_range, 'right': max_range,
                       'down': max_range}
        self._history = {side: collections.deque(maxlen=32) for side in ('left', 'right')}
        self._depths = collections.deque(maxlen=16)
        self._yaws = collections.deque(maxlen=1024)
        self.depth = None
        self.yaw = None
        self.yaw_rate = 0.0
        self.forward_accel = 0.0
        self.last_ir_time = None
        self.first_ir_time = None
        self.last_seen = {'front': None, 'left': None, 'right': None, 'down': None}
        self.rejected = 0

    def add_ir(self, which, stamp, value, now=None, max_lead=math.inf):
        """Take one IR reading; False (and counted in ``rejected``) if it is not finite,
        negative, or stamped more than ``max_lead`` s ahead of ``now`` (when given): a
        reading from the future would count as fresh until the clock caught up with it."""
        if not (math.isfinite(value) and value >= 0.0 and math.isfinite(stamp)) or \
                (now is not None and stamp > now + max_lead):
            self.rejected += 1
            return False
        value = min(value, self.max_range)
        stamp = at_clock_resolution(stamp)
        self.ranges[which] = value
        if which in self._history:
            self._history[which].append((stamp, value))
        self.last_ir_time = stamp if self.last_ir_time is None else max(self.last_ir_time, stamp)
        if self.first_ir_time is None:
            self.first_ir_time = stamp
        if value < self.max_range and which in self.last_seen:
            last = self.last_seen[which]
            self.last_seen[which] = stamp if last is None else max(last, stamp)
        return True

    def add_pressure(self, stamp, pascal):
        if not in_full_scale('pressure', pascal):
            self.rejected += 1
            return False
        self.depth = max(0.0, (pascal - ATMOSPHERE_PA) / RHO_G)
        self._depths.append((at_clock_resolution(stamp), self.depth))
        return True

    def depth_rate(self, window=1.0):
        """d(depth)/dt over the last ``window`` s of pressure readings (m/s, + sinking)."""
        if len(self._depths) < 2:
            return 0.0
        latest = self._depths[-1][0]
        recent = [(t, d) for t, d in self._depths if t >= latest - window - STAMP_SLACK]
        if len(recent) < 2 or recent[-1][0] <= recent[0][0]:
            return 0.0
        return (recent[-1][1] - recent[0][1]) / (recent[-1][0] - recent[0][0])

    def add_imu(self, stamp, yaw, yaw_rate=0.0, forward_accel=0.0):
        if not (math.isfinite(yaw) and in_full_scale('gyro', yaw_rate)
                and in_full_scale('accel', forward_accel)):
            self.rejected += 1
            return False
        self.yaw = yaw
        self._yaws.append((at_clock_resolution(stamp), math.cos(yaw), math.sin(yaw), yaw_rate))
        self.yaw_rate = yaw_rate
        self.forward_accel = forward_accel
        return True

    def mean_yaw(self, window=2.0):
        """The compass heading averaged (as a direction) over the last ``window`` s of IMU
        readings (rad); None before any. The tail beat swings the head's heading by a few
        degrees each beat; the mean is the direction the fish has been swimming."""
        recent = self._recent_imu(window)
        if not recent:
            return None
        return math.atan2(sum(r[2] for r in recent), sum(r[1] for r in recent))

    def mean_yaw_rate(self, window=2.0):
        """The gyro's yaw rate averaged over the last ``window`` s (rad/s), 0 before any."""
        recent = self._recent_imu(window)
        return sum(r[3] for r in recent) / len(recent) if recent else 0.0

    def _recent_imu(self, window):
        if not self._yaws:
            return []
        latest = self._yaws[-1][0]
        return [r for r in self._yaws if r[0] >= latest - window - STAMP_SLACK]

    def sees(self, which):
        return self.ranges[which] < self.max_range

    def unseen_for(self, which):
        """Seconds (of IR stamps) since the ``which`` IR last saw something; since the
        first IR reading if it never has; 0 before any reading."""
        if self.last_ir_time is None:
            return 0.0
        since = self.last_seen[which]
        return self.last_ir_time - (self.first_ir_time if since is None else since)

    def rate(self, which):
        """d(range)/dt over the last ``rate_window`` s of *seen* readings (m/s), 0 if unknown."""
        samples = [(t, r) for t, r in self._history[which] if r < self.max_range]
        if len(samples) < 2:
            return 0.0
        latest = samples[-1][0]
        window = [(t, r) for t, r in samples if t >= latest - self.rate_window - STAMP_SLACK]
        if len(window) < 2 or window[-1][0] <= window[0][0]:
            return 0.0
        return (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])

    def closing(self, which):
        """Whether the ``which`` side IR is closing in on something: its range falling, or
        something just come into view (too few readings yet for a rate)."""
        if not self.sees(which):
            return False
        samples = [(t, r) for t, r in self._history[which] if r < self.max_range]
        recent = [s for s in samples if s[0] >= samples[-1][0] - self.rate_window - STAMP_SLACK]
        return len(recent) < 3 or self.rate(which) < 0.0

    def silent_for(self, now):
        """Seconds since the last IR reading (inf if none yet)."""
        return math.inf if self.last_ir_time is None else now - self.last_ir_time
