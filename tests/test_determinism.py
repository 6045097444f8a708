"""Issue 7 item 4: the same seed in lockstep gives bit-identical trajectories, composed or as
processes, run after run.

The full four-node graph (``sim_node``, ``swim_pattern_node``, ``behaviour_node``,
``planner_node`` deployed on the shipped Q-table) is started by ``aifi launch`` (a
subprocess, on this session's ROS domain) for :data:`SIM_S` simulated seconds, twice as
separate processes and once composed, each recording itself (``--record``); every
``/aifi/ground_truth/odom`` message (evaluation only: the overhead camera) is read back
from the bags and the three tracks must be bit-identical stamp for stamp. The lockstep protocol that makes this hold is
described in docs/lockstep.md.
"""

import subprocess
import sys

import pytest
from rostest_utils import ros_subprocess_env

pytestmark = pytest.mark.slow
SIM_S = 20.0           # simulated seconds per run
CAMERA_HZ = 25.0       # ground_truth/odom rate
RUN_TIMEOUT_S = 120.0  # wall seconds a run may take (bring-up included; 2 busy cores)


def _track(tmp_path, *args):
    """({stamp (ns): (x, y, z, qz, qw, vx, vy, wz)}, delivery warnings) of one launch: the
    fish's camera track and what its nodes said about messages lost on the way.

    Read from the launch's own recording (``--record``): the launcher has the recorder
    subscribed before simulated time starts, so no frame is missed however fast the graph
    runs, where a probe in this process could match the publisher only after a composed
    graph at 60x had run a good part of its 20 s."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    bag = tmp_path / 'bag'
    command = [sys.executable, '-m', 'aifi_learning.launch.launcher', '--quiet', '--seed', '0',
               '--duration', str(SIM_S), '--log-dir', str(tmp_path / 'logs'),
               '--record', str(bag), *args]
    try:
        result = subprocess.run(command, env=ros_subprocess_env(), stdin=subprocess.DEVNULL,
                                capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f'the launch did not end within {RUN_TIMEOUT_S:g} s: {exc.stdout}')
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert 'lockstep: no' not in output, output   # no tick taken on a lockstep timeout
    typestore = get_typestore(Stores.ROS2_JAZZY)
    track = {}
    with Reader(bag) as reader:
        odom = [c for c in reader.connections if c.topic == '/aifi/ground_truth/odom']
        for connection, _, raw in reader.messages(connections=odom):
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            p, t = msg.pose.pose, msg.twist.twist
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            track[stamp] = (p.position.x, p.position.y, p.position.z, p.orientation.z,
                            p.orientation.w, t.linear.x, t.linear.y, t.angular.z)
    return track, _delivery_warnings(tmp_path / 'logs')


def _delivery_warnings(log_dir):
    """What the nodes said about messages that did not reach a reader (the recorder's
    ``lost``, a writer's ``not every reader``): the first thing to read when frames are
    missing."""
    return [line for log in sorted(log_dir.glob('*.log'))
            for line in log.read_text(errors='replace').splitlines()
            if 'lost' in line or 'not every reader' in line]


def _first_difference(a, b):
    for stamp in sorted(set(a) & set(b)):
        if a[stamp] != b[stamp]:
            return f't = {stamp * 1e-9:.2f} s: {a[stamp]} != {b[stamp]}'
    return None


def test_same_seed_gives_bit_identical_trajectories_composed_and_as_processes(
        ros_domain_id, tmp_path):
    recorded = {'processes 1': _track(tmp_path / 'p1'),
                'processes 2': _track(tmp_path / 'p2'),
                'composed': _track(tmp_path / 'c', '--composed')}
    runs = {name: track for name, (track, _) in recorded.items()}
    said = {name: warnings for name, (_, warnings) in recorded.items() if warnings}
    reference = runs['processes 1']
    frames = SIM_S * CAMERA_HZ
    for name, track in runs.items():
        assert len(track) >= frames / 2, \
            f'{name}: only {len(track)} camera frames; the nodes said: {said}'
    moved = abs(reference[max(reference)][0] - reference[min(reference)][0]) + \
        abs(reference[max(reference)][1] - reference[min(reference)][1])
    assert moved > 0.2, 'the fish did not swim'
    for name in ('processes 2', 'composed'):
        common = set(reference) & set(runs[name])
        assert len(common) >= frames / 4, f'{name}: {len(common)} frames in common'
        difference = _first_difference(reference, runs[name])
        assert difference is None, f'processes 1 and {name} differ first at {difference}'
    # Every frame, from the first tick to the last: the recorder is up before the first tick
    # (within one frame, for the frame of tick 0); a frame the transport dropped on the way
    # is sent again within the run (the writers' 100 ms heartbeat, aifi_msgs_py.env), and
    # the last ones reach the recorder before it is told to stop (the writer waits for its
    # readers' acknowledgements, the launcher stops the recorder last, and the recorder
    # writes what is still queued for it).
    for name, track in runs.items():
        assert len(track) >= frames - 1, \
            f'{name}: {len(track)} of {frames:g} camera frames; the nodes said: {said}'
        assert max(track) >= (SIM_S - 0.1) * 1e9, \
            f'{name}: ends at {max(track) * 1e-9:.2f} s; the nodes said: {said}'
