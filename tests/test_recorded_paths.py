"""A result names the files its runs read the same way on every machine (recorded_paths)."""

from aifi_learning.experiments.recorded_paths import recorded_path
from aifi_learning.experiments.scoring.lap import SHIPPED_TABLE
from aifi_sim.tank import MATRIX_DIR, TANKS_DIR


def test_a_shipped_file_is_named_by_its_place_in_the_repository():
    assert recorded_path(MATRIX_DIR) == 'aifi_sim/aifi_sim/tanks/matrix'
    assert recorded_path(MATRIX_DIR / 'posts.yaml') == 'aifi_sim/aifi_sim/tanks/matrix/posts.yaml'
    assert recorded_path(SHIPPED_TABLE) == 'aifi_cognitive/aifi_cognitive/data/border_q_table.json'


def test_a_shipped_file_read_from_elsewhere_is_named_the_same(tmp_path):
    # (a link stands in for another checkout's or an install's path to the same files)
    link = tmp_path / 'elsewhere'
    link.symlink_to(TANKS_DIR, target_is_directory=True)
    assert recorded_path(link / 'matrix' / 'small.yaml') == \
        'aifi_sim/aifi_sim/tanks/matrix/small.yaml'
    assert recorded_path(str(link / 'default.yaml')) == 'aifi_sim/aifi_sim/tanks/default.yaml'


def test_a_users_file_is_named_relative_to_the_working_directory_or_as_given(tmp_path,
                                                                             monkeypatch):
    mine = tmp_path / 'work' / 'tanks' / 'mine.yaml'
    mine.parent.mkdir(parents=True)
    mine.write_text('tank: {length: 2.0}\n')
    monkeypatch.chdir(tmp_path / 'work')
    assert recorded_path(mine) == 'tanks/mine.yaml'
    assert recorded_path('tanks/mine.yaml') == 'tanks/mine.yaml'
    elsewhere = tmp_path / 'other.yaml'
    assert recorded_path(elsewhere) == str(elsewhere)
    assert recorded_path(None) is None
