"""The main job (``aifi report``, the README's run command): the report folder holds every
figure, the summary table and the recording, each non-empty and well-formed.

The job runs here with the chapter's stages shrunk (a few episodes, trips and simulated
seconds) so that the test takes seconds; the full sizes are the command's defaults.
"""

import csv
import json
from pathlib import Path

import pytest

from aifi_learning.experiments import report as main_job
from aifi_learning.experiments.report import CHAPTER

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def report(tmp_path_factory, ros_domain_id):
    from aifi_learning.ros_clients.graph_runs import lap_via_ros
    out = tmp_path_factory.mktemp('report') / 'report'
    lines = []
    summary = main_job.run_main_job(out, seed=0, pg_episodes=2, trials=4, repeats=1, trips=4,
                                    steps=8, lap_duration=12.0, workers=1,
                                    domain_id=ros_domain_id, log=lines.append,
                                    graph_lap=lap_via_ros)
    return out, summary, lines


def test_every_figure_is_a_png_with_its_csv(report):
    out, _, _ = report
    import matplotlib.image
    for figure in main_job.FIGURES:
        png = out / f'{figure}.png'
        assert png.read_bytes()[:8] == PNG_SIGNATURE, png
        height, width = matplotlib.image.imread(png).shape[:2]
        assert height > 100 and width > 100, (png, height, width)
        with open(out / f'{figure}.csv', newline='') as handle:
            rows = list(csv.reader(handle))
        assert len(rows) >= 2, figure             # a header and data
        assert all(len(r) == len(rows[0]) for r in rows), figure
        for row in rows[1:]:
            for cell in row:
                if cell and cell[0].isdigit():    # numeric cells parse
                    float(cell)


def test_summary_table_sets_each_result_beside_the_chapter(report):
    out, summary, _ = report
    text = (out / main_job.SUMMARY_MD).read_text()
    table = [line for line in text.splitlines() if line.startswith('| ')]
    assert table[0] == '| result | the chapter | this run |'
    rows = [[cell.strip() for cell in line.strip('|').split('|')] for line in table[1:]]
    assert len(rows) == 4
    assert all(len(r) == 3 and all(r) for r in rows)
    assert [r[1] for r in rows] == [CHAPTER[k] for k in
                                    ('sharp_turn', 'border', 'policy', 'lap')]
    st = summary['stages']['sharp_turn']
    assert f'{st["first_deg"]:.1f}° → {st["last_deg"]:.1f}°' in rows[0][2]
    assert json.loads((out / main_job.SUMMARY_JSON).read_text())['stages']['border']['trips'] == 4


def test_recording_is_a_rosbag2_mcap_of_the_lap(report):
    out, summary, _ = report
    from rosbags.rosbag2 import Reader
    bag = Path(summary['stages']['lap']['recording'])
    assert bag.parent == out and bag.is_dir()
    assert 'mcap' in (bag / 'metadata.yaml').read_text()
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {}
        for connection, _, _ in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    assert types['/aifi/imu'] == 'sensor_msgs/msg/Imu'
    assert types['/aifi/ground_truth/odom'] == 'nav_msgs/msg/Odometry'
    assert types['/aifi/cognitive/state'] == 'std_msgs/msg/UInt8'
    assert types['/clock'] == 'rosgraph_msgs/msg/Clock'
    # 12 simulated seconds of the graph: the clock ticks at 50 Hz, the camera at 25 Hz.
    assert counts['/clock'] >= 0.8 * 12 * 50
    assert counts['/aifi/ground_truth/odom'] >= 0.8 * 12 * 25
    view = out / main_job.RECORDING_VIEW
    assert view.read_bytes()[:8] == PNG_SIGNATURE
    recorded = summary['stages']['lap']['recorded_topics']
    assert recorded['/aifi/imu']['messages'] == counts['/aifi/imu']


def test_progress_names_each_stage(report):
    _, _, lines = report
    stages = [line for line in lines if line.startswith('[')]
    assert [s[:5] for s in stages] == ['[1/3]', '[2/3]', '[3/3]']
    assert any(line.startswith('episode 2/2') for line in lines)
    assert any(line.startswith('trip 4/4') for line in lines)


def _no_lap(*args, **kwargs):
    raise AssertionError('a refused job runs no lap')


def test_a_finished_report_is_refused_and_left_alone(report):
    out, _, _ = report
    before = {p: p.stat().st_mtime_ns for p in out.rglob('*')}
    with pytest.raises(ValueError, match='already holds a finished report'):
        main_job.run_main_job(out, pg_episodes=1, trials=2, repeats=1, trips=2, steps=2,
                              lap_duration=1.0, graph_lap=_no_lap)
    assert {p: p.stat().st_mtime_ns for p in out.rglob('*')} == before


@pytest.mark.parametrize('bad', [{'trips': 0}, {'pg_episodes': -1}, {'lap_duration': float('nan')},
                                 {'lap_duration': 0.0}, {'graph_lap': None}])
def test_bad_sizes_are_refused_before_anything_is_written(tmp_path, bad):
    out = tmp_path / 'never'
    with pytest.raises(ValueError, match=next(iter(bad))):
        main_job.run_main_job(out, **{'graph_lap': _no_lap, **bad})
    assert not out.exists()
