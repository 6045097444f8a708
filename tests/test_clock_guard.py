"""A /clock message with a negative stamp (simulated time starts at 0) is refused with a
warning by every lockstep controller, not fatal (issue 14): rclpy's Time raises on a
negative time, which had taken the node and its executor down."""

import pytest
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py import topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_swim_patterns.swim_pattern_node import SwimPatternNode


@pytest.mark.ros
def test_a_negative_clock_stamp_is_ignored_and_the_controller_goes_on(ros_domain_id):
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        swim = graph.add(SwimPatternNode, namespace='aifi', sim_time=True)
        probe = graph.node('clock_probe')
        clock = probe.create_publisher(Clock, '/clock', ros_qos.for_topic(topics.CLOCK))
        commands = []
        probe.create_subscription(Float64MultiArray, '/aifi/' + topics.TAIL_COMMANDS,
                                  lambda m: commands.append(list(m.data)),
                                  ros_qos.for_topic(topics.TAIL_COMMANDS))
        assert graph.spin_until(lambda: clock.get_subscription_count() > 0, 10.0)

        def tick(sec, nanosec=0):
            clock.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
            graph.spin_until(lambda: False, 0.1)
        for ms in (0, 20, 40):
            tick(0, ms * 1_000_000)
        before = len(commands)
        assert before >= 1                                    # it answers ticks
        tick(-5)                                              # not a time: dropped
        tick(-1, 999_999_999)
        assert swim.get_clock().now().nanoseconds == 40_000_000   # its time unchanged
        for ms in (60, 80):
            tick(0, ms * 1_000_000)
        assert len(commands) > before                         # and it goes on
        assert swim.get_clock().now().nanoseconds == 80_000_000
