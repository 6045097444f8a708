"""Issue 7 item 4: the same seed in lockstep gives bit-identical trajectories, composed or as
processes, run after run.

The full four-node graph (``sim_node``, ``swim_pattern_node``, ``behaviour_node``,
``planner_node`` deployed on the shipped Q-table) is started by ``aifi launch`` (a
subprocess, on this session's ROS domain) for :data:`SIM_S` simulated seconds, twice as
separate processes and once composed; a probe in this process records every
``/aifi/ground_truth/odom`` message (evaluation only: the overhead camera) and the three
tracks must be bit-identical stamp for stamp. The lockstep protocol that makes this hold is
described in :mod:`aifi_sim.sim_node` and :mod:`aifi_msgs_py.ros_ticks`.
"""

import subprocess
import sys
import time

import pytest
from rostest_utils import ros_subprocess_env

pytestmark = pytest.mark.ros
SIM_S = 20.0           # simulated seconds per run
CAMERA_HZ = 25.0       # ground_truth/odom rate
RUN_TIMEOUT_S = 120.0  # wall seconds a run may take (bring-up included; 2 busy cores)


def _track(context, tmp_path, *args):
    """{stamp (ns): (x, y, z, qz, qw, vx, vy, wz)} of the fish's camera over one launch."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node = rclpy.create_node('determinism_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    track = {}

    def on_odom(msg):
        p, t = msg.pose.pose, msg.twist.twist
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        track[stamp] = (p.position.x, p.position.y, p.position.z, p.orientation.z,
                        p.orientation.w, t.linear.x, t.linear.y, t.angular.z)
    # A deep queue: the probe must not lose camera frames while the graph runs at 30x.
    node.create_subscription(Odometry, '/aifi/ground_truth/odom', on_odom,
                             QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
    command = [sys.executable, '-m', 'aifi_learning.launcher', '--quiet', '--seed', '0',
               '--duration', str(SIM_S), '--log-dir', str(tmp_path / 'logs'), *args]
    launcher = subprocess.Popen(command, env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + RUN_TIMEOUT_S
    try:
        while launcher.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        for _ in range(50):    # what is still queued
            executor.spin_once(timeout_sec=0.01)
    finally:
        if launcher.poll() is None:
            launcher.kill()
        output = launcher.communicate()[0]
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
    assert launcher.returncode == 0, output
    assert 'lockstep: no' not in output, output   # no tick taken on a lockstep timeout
    return track


def _first_difference(a, b):
    for stamp in sorted(set(a) & set(b)):
        if a[stamp] != b[stamp]:
            return f't = {stamp * 1e-9:.2f} s: {a[stamp]} != {b[stamp]}'
    return None


def test_same_seed_gives_bit_identical_trajectories_composed_and_as_processes(
        ros_context, tmp_path):
    runs = {'processes 1': _track(ros_context, tmp_path / 'p1'),
            'processes 2': _track(ros_context, tmp_path / 'p2'),
            'composed': _track(ros_context, tmp_path / 'c', '--composed')}
    reference = runs['processes 1']
    frames = SIM_S * CAMERA_HZ
    for name, track in runs.items():
        # The probe may miss the first frames (a composed graph can be up and running before
        # this process has matched its publisher) but then keeps up; a tick's difference
        # anywhere before grows into a difference of every later pose.
        assert len(track) >= 0.5 * frames, f'{name}: only {len(track)} camera frames'
        assert max(track) >= (SIM_S - 0.1) * 1e9, f'{name}: ends at {max(track) * 1e-9} s'
    moved = abs(reference[max(reference)][0] - reference[min(reference)][0]) + \
        abs(reference[max(reference)][1] - reference[min(reference)][1])
    assert moved > 0.2, 'the fish did not swim'
    for name in ('processes 2', 'composed'):
        common = set(reference) & set(runs[name])
        assert len(common) >= 0.5 * frames, f'{name}: {len(common)} frames in common'
        difference = _first_difference(reference, runs[name])
        assert difference is None, f'processes 1 and {name} differ first at {difference}'
