"""Pattern commands published while the world runs in lockstep cost no lockstep timeout.

A client commands swim_pattern_node from its ground_truth/odom callback, mid-run:
sim_node must never have to advance without an answer (``lockstep_timeouts``),
every tick is answered exactly once, and each command takes effect from the tick
after the one the client saw. Before swim_pattern_node answered from its own
``/clock`` subscription, its sim-time timer was dispatched twice by the
EventsExecutor after such a command and skipped the next tick: one 2 s timeout
per command.
"""

import pytest
from nav_msgs.msg import Odometry

from aifi_learning.launch.composed_graph import ComposedGraph
from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from swim_graph import NS, SwimGraph

pytestmark = pytest.mark.ros
COMMANDS = {1.0: 'cruise_straight', 2.0: 'level', 2.5: 'descent', 3.0: 'level',
            3.5: 'cruise_turn_left', 4.0: 'stop'}


def _close(a, b):
    return abs(a - b) < 1e-6


@pytest.mark.parametrize('executor', ['events', 'single'])
def test_commands_mid_run_cost_no_lockstep_timeout_and_land_on_the_next_tick(
        ros_domain_id, executor):
    with ComposedGraph(domain_id=ros_domain_id, executor=executor) as graph:
        fish = SwimGraph(graph)
        answers, sent = [], []
        sim, on_tail_command = fish.sim, fish.sim.on_tail_command

        def record_answer(port, msg):
            # the tick an answer answers: the one the world is at when it arrives
            answers.append((sim.sim.time, list(msg.data)))
            on_tail_command(port, msg)
        sim.on_tail_command = record_answer

        def on_odometry(msg):
            t = convert.time_to_stamp(msg.header.stamp)
            if len(sent) < len(COMMANDS) and t >= list(COMMANDS)[len(sent)] - 1e-6:
                name = list(COMMANDS.values())[len(sent)]
                fish.command(name)
                sent.append((t, name))

        fish.probe.create_subscription(Odometry, NS + topics.GROUND_TRUTH_ODOM, on_odometry,
                                       ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        graph.spin_until_sim_time(5.0, timeout_sec=60.0)

        assert [name for _, name in sent] == list(COMMANDS.values())
        assert sim.lockstep_timeouts == 0
        # every tick answered exactly once (the last one may still be on its way)
        stamps = [t for t, _ in answers]
        assert len(set(stamps)) == len(stamps), 'a tick answered twice'
        period = 1.0 / 50.0
        assert all(_close(b - a, period) for a, b in zip(stamps, stamps[1:])), 'a tick skipped'
        assert stamps[-1] >= 5.0 - period - 1e-6
        # the tick the client saw is answered with what ran before, the next with the command
        joints = {round(t, 6): data for t, data in answers}
        first = round(sent[0][0], 6)
        assert joints[first] == [0.0, 0.0, 0.0]
        assert any(abs(v) > 1e-6 for v in joints[round(first + period, 6)])
