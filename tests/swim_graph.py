"""A composed sim_node + swim_pattern_node graph for the swim-pattern tests."""

from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from aifi_msgs_py import convert, topics
from aifi_msgs_py.ros import qos as ros_qos
from aifi_sim.sim_node import SimNode
from aifi_swim_patterns.swim_pattern_node import SwimPatternNode

NS = '/aifi/'


class SwimGraph:
    """sim (lockstep, seeded) + swim_pattern_node + a probe that commands and records."""

    def __init__(self, graph, start=(1.5, 1.0, 0.0, 0.5), seed=3, sim_parameters=None,
                 swim_parameters=None):
        params = {'lockstep': True, 'seed': seed, 'start_poses': list(map(float, start))}
        params.update(sim_parameters or {})
        self.graph = graph
        self.sim = graph.add(SimNode, namespace='aifi', parameters=params)
        self.swim = graph.add(SwimPatternNode, namespace='aifi', parameters=swim_parameters)
        self.probe = graph.node('swim_probe')
        self.odometry, self.yaws, self.done, self.active = [], [], [], []
        self.probe.create_subscription(
            Odometry, NS + topics.GROUND_TRUTH_ODOM,
            lambda m: self.odometry.append(convert.ground_truth_from_odom(m)),
            ros_qos.for_topic(topics.GROUND_TRUTH_ODOM))
        self.probe.create_subscription(
            Imu, NS + topics.IMU, lambda m: self.yaws.append(convert.imu_from_msg(m).yaw),
            ros_qos.for_topic(topics.IMU))
        self.probe.create_subscription(String, NS + topics.SWIM_PATTERN_DONE,
                                       lambda m: self.done.append(m.data),
                                       ros_qos.for_topic(topics.SWIM_PATTERN_DONE))
        self.probe.create_subscription(String, NS + topics.SWIM_PATTERN_ACTIVE,
                                       lambda m: self.active.append(m.data),
                                       ros_qos.for_topic(topics.SWIM_PATTERN_ACTIVE))
        self.commands = self.probe.create_publisher(
            String, NS + topics.SWIM_PATTERN_COMMAND, ros_qos.for_topic(topics.SWIM_PATTERN_COMMAND))
        assert graph.spin_until(lambda: self.commands.get_subscription_count() > 0, 10.0)

    def command(self, name):
        self.commands.publish(String(data=name))

    def run_for(self, seconds):
        """Spin until ``seconds`` more of simulated time have passed."""
        self.graph.spin_until_sim_time(self.sim.sim.time + seconds)

    def clear(self):
        for record in (self.odometry, self.yaws, self.done, self.active):
            record.clear()


def long_tank(folder):
    """A 15 m tank file in ``folder``: long enough for a 40 s run along its wall at follow-wall's
    0.28-0.33 m/s (11-13 m) never to meet the end wall."""
    tank_file = folder / 'long.yaml'
    tank_file.write_text('tank: {length: 15.0, width: 2.0, depth: 1.0}\n')
    return tank_file


def set_double(graph, probe, node_name, name, value):
    """Set the double ``name`` on node ``node_name`` through its ``set_parameters`` service,
    as ``ros2 param set`` does, spinning ``graph`` until it answers; the SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rostest_utils import double_parameter
    client = probe.create_client(SetParameters, f'{node_name}/set_parameters')
    assert client.wait_for_service(timeout_sec=5.0), f'{node_name} serves no parameters'
    result = graph.spin_future(client.call_async(SetParameters.Request(
        parameters=[double_parameter(name, value)])))
    return result.results[0]
