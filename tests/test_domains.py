"""The ROS domain of a graph a command builds for itself (issue 14): a free one unless the
user chose one, so that two such commands at once on one machine each get the result they
get alone."""

import json
import subprocess
import sys

import pytest
from rostest_utils import ros_subprocess_env

from aifi_learning.launch.domains import own_domain


def test_a_given_domain_or_the_users_is_kept_else_a_free_one_is_held(monkeypatch):
    with own_domain(7) as chosen:
        assert chosen == 7
    monkeypatch.setenv('ROS_DOMAIN_ID', '42')
    with own_domain() as chosen:
        assert chosen == 42
    monkeypatch.setenv('ROS_DOMAIN_ID', 'forty-two')
    with pytest.raises(ValueError, match='ROS_DOMAIN_ID'):
        with own_domain():
            pass
    monkeypatch.delenv('ROS_DOMAIN_ID')
    with own_domain() as first, own_domain() as second:
        assert first != second                # each held while its block runs
    with pytest.raises(KeyError):             # an error in the block comes out as itself
        with own_domain():
            raise KeyError('disk full')


def _lap(out):
    env = {k: v for k, v in ros_subprocess_env().items() if k != 'ROS_DOMAIN_ID'}
    return subprocess.Popen([sys.executable, '-m', 'aifi_learning.cli', 'lap', '--via-ros',
                             '--duration', '15', '--out', str(out)],
                            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _result(out):
    result = json.loads((out / 'lap.json').read_text())
    result.pop('wall_s')
    return result


@pytest.mark.slow
def test_two_graph_commands_at_once_each_get_what_they_get_alone(tmp_path):
    """``aifi lap --via-ros`` twice at once, with no ROS_DOMAIN_ID set, then once alone: the
    lockstep laps are the same to the bit (on one domain they heard each other's /clock)."""
    together = [_lap(tmp_path / 'a'), _lap(tmp_path / 'b')]
    outputs = [p.communicate(timeout=120)[0] for p in together]
    assert [p.returncode for p in together] == [0, 0], outputs
    alone = _lap(tmp_path / 'alone')
    output = alone.communicate(timeout=120)[0]
    assert alone.returncode == 0, output
    assert 'jumped back' not in ''.join(outputs)
    assert _result(tmp_path / 'a') == _result(tmp_path / 'b') == _result(tmp_path / 'alone')
