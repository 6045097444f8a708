"""tail_beat: publishes a scripted travelling tail wave (:mod:`aifi_sim.tail_beat`).

A test signal for the driver, for the demo and for the benchmark: for every
control tick (``1/control_rate``) on ``/clock``, read off its own
subscription (:mod:`aifi_msgs_py.ros_ticks`; a wall timer without
``use_sim_time``), it publishes the wave's three joint targets on
``tail_controller/commands``. Run it with ``use_sim_time:=true`` next to
``sim_node``; in lockstep each answer lets the simulator take its next tick.
"""

import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from aifi_msgs_py import convert, ros_qos, topics
from aifi_msgs_py.ros_params import refuse_undeclared
from aifi_msgs_py.ros_ticks import ControlTicks
from aifi_sim.tail_beat import TailBeat

_RANGES = {
    'frequency': (0.1, 5.0, 'tail-beat frequency (Hz)'),
    'amplitude_scale': (0.0, 2.0, 'scale on the default joint amplitudes (0.30, 0.45, 0.60) rad'),
    'phase_lag': (0.0, math.pi, 'phase lag between consecutive joints (rad)'),
    'bias': (-1.0, 1.0, 'bias on every joint (rad); positive turns right'),
    'control_rate': (5.0, 500.0, 'command rate on simulated time (Hz)'),
}


class TailBeatNode(Node):

    def __init__(self, **kwargs):
        super().__init__('tail_beat', **kwargs)
        defaults = {'frequency': 1.5, 'amplitude_scale': 1.0, 'phase_lag': math.pi / 3,
                    'bias': 0.0, 'control_rate': 50.0}
        for name, (lo, hi, description) in _RANGES.items():
            self.declare_parameter(name, defaults[name], ParameterDescriptor(
                description=description, floating_point_range=[
                    FloatingPointRange(from_value=lo, to_value=hi, step=0.0)],
                read_only=(name == 'control_rate')))  # the tick period is fixed at start-up
        self.add_on_set_parameters_callback(self._check)
        self.publisher = self.create_publisher(
            Float64MultiArray, topics.TAIL_COMMANDS, ros_qos.for_topic(topics.TAIL_COMMANDS))
        self.start = None
        self.ticks = ControlTicks(self, 1.0 / self.get_parameter('control_rate').value,
                                  self._tick, on_jump_back=self._restart)

    def _check(self, params):
        refusal = refuse_undeclared(self, params)
        if refusal is not None:
            return refusal
        for p in params:
            if isinstance(p.value, float) and not math.isfinite(p.value):
                return SetParametersResult(successful=False, reason=f'{p.name} must be finite')
        return SetParametersResult(successful=True)

    def beat(self):
        g = self.get_parameter
        scale = g('amplitude_scale').value
        return TailBeat(frequency=g('frequency').value,
                        amplitudes=tuple(scale * a for a in TailBeat().amplitudes),
                        phase_lag=g('phase_lag').value, bias=g('bias').value)

    def _restart(self, now):
        self.start = None   # a restarted simulator: the wave starts again

    def _tick(self, now):
        if self.start is None:
            self.start = now
        self.publisher.publish(convert.tail_command_to_msg(self.beat().angles(now - self.start)))


def main(argv=None):
    from aifi_msgs_py.ros_runtime import run_nodes
    return run_nodes([TailBeatNode], argv, description=__doc__.split('\n')[0])


if __name__ == '__main__':
    main()
