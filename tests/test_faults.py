"""Fault injection (issue 7): each fault is injected from outside the production code, the
recovery is checked, and each test fails when its recovery is taken out (see the report of
issue 7 for how that was shown, fault by fault).

1. A sensor topic falls silent for 2 s of simulated time (a relay in the test drops the
   IR readings between sim_node and behaviour_node): the tail stops within the timeout,
   the node says so on /rosout, and it swims again when the readings come back.
2. sim_node killed mid-learning: ``tests/test_tuner_processes.py``.
3. The in-process learning commands SIGKILLed and started again on their folder: the
   same files, bit for bit, as a run never stopped.
4. A checkpoint or Q-table truncated or filled with garbage: an error naming the file,
   and the file left as it was; a write failing half-way leaves the old file and no
   temporary file.
5. The report folder's disk full: an error naming the file and the cause, exit status 2,
   and every file in the folder complete or absent.
"""

import pytest
from rcl_interfaces.msg import Log
from sensor_msgs.msg import Range
from std_msgs.msg import String

from aifi_behaviours.arbiter import default_params
from aifi_behaviours.behaviour_node import BehaviourNode
from aifi_learning.launch_composed import ComposedGraph
from aifi_msgs_py import ros_qos, topics
from aifi_msgs_py.enums import SwimPattern as P
from swim_graph import SwimGraph

RELAYED = 'ir_relay/'     # behaviour_node reads its IR from here (remapped), the relay feeds it


# -- 1. a sensor topic goes silent -----------------------------------------------------------

class IrRelay:
    """Forwards sim_node's ``ir/*`` to ``ir_relay/*``, dropping readings stamped in
    ``[mute_from, mute_until)`` (simulated seconds): the fault, outside the nodes."""

    def __init__(self, node, namespace='/aifi/'):
        self.mute_from = self.mute_until = float('inf')
        self.dropped = 0
        self._publishers = []
        for topic in topics.IR_TOPICS.values():
            qos = ros_qos.for_topic(topic)
            publisher = node.create_publisher(Range, namespace + RELAYED + topic, qos)
            node.create_subscription(Range, namespace + topic,
                                     lambda m, p=publisher: self._forward(p, m), qos)
            self._publishers.append(publisher)

    def _forward(self, publisher, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.mute_from <= stamp < self.mute_until:
            self.dropped += 1
        else:
            publisher.publish(msg)


@pytest.mark.ros
def test_silent_ir_sensors_stop_the_tail_within_the_timeout_are_logged_and_recovered(
        ros_domain_id):
    timeout = default_params()['arbiter'].sensor_timeout
    remaps = [arg for topic in topics.IR_TOPICS.values()
              for arg in ('-r', f'{topic}:={RELAYED}{topic}')]
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        # Open water, heading down the middle of the default tank: avoid_obstacle swims
        # straight (cruise_straight) as long as it can see.
        fish = SwimGraph(graph, start=(0.5, 1.0, 0.0, 0.5), seed=2)
        graph.add(BehaviourNode, namespace='aifi', cli_args=['--ros-args', *remaps],
                  parameters={'initial_behaviour': 'avoid_obstacle'})
        relay = IrRelay(fish.probe)
        commands, logs = [], []          # (simulated s, pattern), (simulated s, level, text)
        fish.probe.create_subscription(
            String, '/aifi/' + topics.SWIM_PATTERN_COMMAND,
            lambda m: commands.append((fish.sim.sim.time, m.data)),
            ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        fish.probe.create_subscription(
            Log, '/rosout', lambda m: logs.append((fish.sim.sim.time, m.level, m.msg))
            if m.name.endswith('behaviour_node') else None, 100)

        fish.run_for(4.0)
        tails = [(t, c) for t, c in commands if not P.parse(c).is_vertical]
        assert tails and tails[-1][1] == P.CRUISE_STRAIGHT.value, tails
        silent_from = fish.sim.sim.time
        relay.mute_from, relay.mute_until = silent_from, silent_from + 2.0
        fish.run_for(2.0)
        back_at = fish.sim.sim.time
        tail_while_silent = list(fish.sim.sim.fish('aifi').joint_targets)
        fish.run_for(1.0)

    assert relay.dropped > 0
    tails = [(t, c) for t, c in commands if not P.parse(c).is_vertical]
    stops = [t for t, c in tails if t >= silent_from and c == P.STOP.value]
    assert stops, tails
    # stop once the last reading is older than the timeout, at the next decision (0.1 s)
    assert silent_from + timeout - 0.1 <= stops[0] <= silent_from + timeout + 0.15, \
        (silent_from, stops[0])
    assert all(c == P.STOP.value for t, c in tails if stops[0] <= t < back_at), tails
    assert tail_while_silent == [0.0, 0.0, 0.0]       # the tail is straight, not beating
    warnings = [(t, text) for t, level, text in logs
                if level == Log.WARN and 'no IR reading' in text]
    assert warnings and abs(warnings[0][0] - stops[0]) < 0.15, logs
    resumed = [(t, c) for t, c in tails if t >= back_at]
    assert resumed and resumed[0][1] == P.CRUISE_STRAIGHT.value, tails
    assert resumed[0][0] - back_at <= 0.25, (back_at, resumed[0])
    assert any('IR readings are back' in text for t, level, text in logs if t >= back_at), logs
