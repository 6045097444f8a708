"""By default nothing the graph sends leaves the loopback interface.

Every datagram a node sends is seen at the system-call level (``strace`` on ``sendto``,
``sendmsg``, ``sendmmsg`` and ``connect``) and each IPv4/IPv6 destination must be a
loopback address. The executables and the launcher are started with
``ROS_AUTOMATIC_DISCOVERY_RANGE`` *unset*, so what is tested is their own default.

Each run happens in a private network namespace (``unshare --net``, loopback only), so a
broken default could not reach the LAN even while the test fails; the counterfactual
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, which multicasts discovery to 239.255.0.1)
shows the detector sees traffic that is not loopback. Needs root (for the namespace) and
strace; skipped, saying so, where either is missing.
"""

import ipaddress
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
STRACE = shutil.which('strace')
UNSHARE = shutil.which('unshare')
needs_sandbox = pytest.mark.skipif(
    not (STRACE and UNSHARE and os.geteuid() == 0),
    reason='needs strace, unshare and root for a private network namespace')

DESTINATION = re.compile(r'inet_addr\("([0-9.]+)"\)|inet_pton\(AF_INET6, "([^"]+)"')


def _traced_run(tmp_path, commands, discovery_range=None, seconds=5):
    """Run ``commands`` (argv lists) side by side for ``seconds`` in a fresh network
    namespace, each under strace; return every destination address they sent to."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    if discovery_range is not None:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
    lines = ['ip link set lo up']
    traces = []
    for i, argv in enumerate(commands):
        trace = tmp_path / f'trace{i}'
        traces.append(trace)
        lines.append(f'timeout -s INT {seconds} {STRACE} -f -qq -e trace=sendto,sendmsg,'
                     f'sendmmsg,connect -e signal=none -o {trace} '
                     + ' '.join(map(str, argv)) + ' >/dev/null 2>&1 &')
    lines.append('wait')
    # A PID namespace too, whose processes all die with it: a node that does not stop on
    # SIGINT fails the test by the timeout, and does not run on through the rest of the suite.
    subprocess.run([UNSHARE, '--net', '--pid', '--fork', '--kill-child', 'bash', '-c',
                    '\n'.join(lines)], env=env,
                   stdin=subprocess.DEVNULL, timeout=seconds + 60, check=True)
    addresses = []
    for trace in traces:
        text = ''.join(p.read_text() for p in tmp_path.glob(trace.name + '*'))
        assert text, f'strace wrote nothing for {trace}'
        addresses += [ipaddress.ip_address(a or b) for a, b in DESTINATION.findall(text)]
    return addresses


@needs_sandbox
def test_nodes_send_only_to_loopback_by_default(tmp_path, ros_domain_id):
    addresses = _traced_run(tmp_path, [
        [BIN / 'sim_node', '--ros-args', '-p', 'lockstep:=true'],
        [BIN / 'swim_pattern_node', '--ros-args', '-p', 'use_sim_time:=true'],
        [BIN / 'behaviour_node', '--ros-args', '-p', 'use_sim_time:=true']])
    assert addresses, 'no datagram seen: the detector saw nothing'
    assert all(a.is_loopback for a in addresses), sorted({str(a) for a in addresses})


@needs_sandbox
def test_the_launcher_and_its_nodes_send_only_to_loopback(tmp_path, ros_domain_id):
    addresses = _traced_run(tmp_path, [[BIN / 'aifi', 'launch', '--duration', '3', '--quiet',
                                        '--log-dir', tmp_path / 'logs']], seconds=40)
    assert addresses
    assert all(a.is_loopback for a in addresses), sorted({str(a) for a in addresses})


@needs_sandbox
def test_a_subnet_range_is_caught_by_the_same_check(tmp_path, ros_domain_id):
    addresses = _traced_run(tmp_path, [
        [BIN / 'sim_node'], [BIN / 'swim_pattern_node']], discovery_range='SUBNET')
    assert any(not a.is_loopback for a in addresses), sorted({str(a) for a in addresses})
