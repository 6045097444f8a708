"""The committed results are what the main job gives: ``make run`` on this checkout
reproduces ``docs/results/summary.json`` in every field but wall-clock times and paths,
so a change that moves a result must update the docs (``aifi docs``) in the same commit."""

import json

import pytest

import main_job_run
from aifi_learning.experiments.report import summary_differences


def test_summary_differences_sees_a_changed_number_and_ignores_wall_times():
    a = {'seed': 0, 'wall_s': 1.0, 'stages': {'lap': {'bumps': 3, 'wall_s': 2.0,
                                                       'recording': 'runs/x/bag'}}}
    b = {'seed': 0, 'wall_s': 9.0, 'stages': {'lap': {'bumps': 3, 'wall_s': 7.0,
                                                       'recording': 'runs/y/bag'}}}
    assert summary_differences(a, b) == []
    b['stages']['lap']['bumps'] = 4
    assert summary_differences(a, b) == ['stages.lap.bumps: 3 != 4']
    b['stages']['lap']['extra'] = True
    assert 'stages.lap.extra: only in actual' in summary_differences(a, b)


def test_the_recorded_log_and_clock_counts_are_not_compared_but_every_other_topic_s_is():
    # /rosout: nodes log on wall-clock events; /clock: said again while the lockstep waits
    # for a first answer, as often as the machine is slow.
    def topics(rosout, clock, imu):
        return {'stages': {'lap': {'recorded_topics': {
            '/rosout': {'type': 'rcl_interfaces/msg/Log', 'messages': rosout},
            '/clock': {'type': 'rosgraph_msgs/msg/Clock', 'messages': clock},
            '/aifi/imu': {'type': 'sensor_msgs/msg/Imu', 'messages': imu}}}}}
    assert summary_differences(topics(10, 5501, 500), topics(11, 5502, 500)) == []
    assert summary_differences(topics(10, 5501, 500), topics(10, 5501, 501)) == [
        'stages.lap.recorded_topics./aifi/imu.messages: 500 != 501']


@pytest.mark.slow
@pytest.mark.full_main_job
# The first test to wait for the job may wait for all of it (about 3 minutes alone).
@pytest.mark.timeout(main_job_run.WAIT_TIMEOUT_S)
def test_the_main_job_reproduces_the_committed_summary(repo_root, full_main_job):
    """``make run``'s command (``aifi report``, every size its default) gives the committed
    ``docs/results/summary.json``. The job is the full one, run once per session in the
    background from collection on (tests/main_job_run.py), so the suite does not wait for
    it; this test waits for it to end and compares."""
    committed = json.loads((repo_root / 'docs' / 'results' / 'summary.json').read_text())
    assert full_main_job.command[3:] == ['report', '--out', str(full_main_job.out)]
    produced = full_main_job.summary()
    assert summary_differences(committed, produced) == [], \
        'the main job no longer gives the committed results: run `make run`, copy its ' \
        'summary.json to docs/results/ and regenerate the docs with `aifi docs`'
