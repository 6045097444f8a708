"""tail_beat: publishes a scripted travelling tail wave (:mod:`aifi_sim.tail_beat`).

A test signal for the driver, for the demo and for the benchmark: for every
control tick (``1/control_rate``) on ``/clock``, read off its own
subscription (:mod:`aifi_msgs_py.ros.ticks`; a wall timer without
``use_sim_time``), it publishes the wave's three joint targets on
``tail_controller/commands``. Run it with ``use_sim_time:=true`` next to
``sim_node``; in lockstep each answer lets the simulator take its next tick.
"""

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_msgs_py.ros.params import serve_setting_groups
from aifi_msgs_py.ros.ticks import ControlTicks
from aifi_sim.params import TAIL_BEAT_GROUPS
from aifi_sim.tail_beat import TailBeat


class TailBeatNode(Node):

    def __init__(self, **kwargs):
        super().__init__('tail_beat', **kwargs)
        self.wave = serve_setting_groups(self, TAIL_BEAT_GROUPS, self._on_change)['']
        self.publisher = self.create_publisher(
            Float64MultiArray, topics.TAIL_COMMANDS, ros_qos.for_topic(topics.TAIL_COMMANDS))
        self.start = None
        self.ticks = ControlTicks(self, 1.0 / self.wave.control_rate,
                                  self._tick, on_jump_back=self._restart)

    def _on_change(self, settings):
        self.wave = settings['']

    def beat(self):
        w = self.wave
        return TailBeat(frequency=w.frequency,
                        amplitudes=tuple(w.amplitude_scale * a for a in TailBeat().amplitudes),
                        phase_lag=w.phase_lag, bias=w.bias)

    def _restart(self, now):
        self.start = None   # a restarted simulator: the wave starts again

    def _tick(self, now):
        if self.start is None:
            self.start = now
        self.publisher.publish(convert.tail_command_to_msg(self.beat().angles(now - self.start)))


def main(argv=None):
    from aifi_msgs_py.ros.runtime import run_nodes
    return run_nodes([TailBeatNode], argv, description=__doc__.split('\n')[0],
                     setting_groups=TAIL_BEAT_GROUPS)


if __name__ == '__main__':
    raise SystemExit(main())
