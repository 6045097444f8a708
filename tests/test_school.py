"""Several fish in one tank (``aifi evaluate --fish N``): who met whom, and how."""

import math
from types import SimpleNamespace

import pytest

from aifi_sim.tank import MATRIX_DIR
from aifi_sim.world import FishContact
from aifi_learning.experiments.scoring.school import (CONTACT_KINDS, SchoolFish, SchoolRun,
                                                      contact_kind, run_school)


def _pose(yaw, stamp=0.0):
    return SimpleNamespace(yaw=yaw, stamp=stamp)


def test_a_head_on_a_tail_swimming_the_same_way_is_from_behind():
    assert contact_kind(_pose(0.1), _pose(-0.2), 0, 2) == 'from behind'
    assert contact_kind(_pose(3.0), _pose(-3.1), 1, 0) == 'from behind'   # across +-pi


def test_headings_far_apart_meet_head_on_and_the_rest_from_the_side():
    assert contact_kind(_pose(0.0), _pose(math.pi - 0.3), 0, 0) == 'head-on'
    assert contact_kind(_pose(0.0), _pose(math.pi / 2), 0, 1) == 'side'
    # the same way, head by head: side by side, not one catching the other
    assert contact_kind(_pose(0.0), _pose(0.2), 0, 0) == 'side'
    assert contact_kind(None, _pose(0.0), 0, 2) == 'side'


def test_a_contact_felt_by_both_fish_counts_once_and_a_fin_touch_once():
    track = [_pose(0.0, t / 10) for t in range(100)]
    a = SchoolFish('aifi0', (1, 1, 0, 0.5), {'wall': 0, 'obstacle': 0, 'fish': 2}, None, track,
                   [FishContact(2.0, 'aifi1', 0, 2), FishContact(5.0, 'aifi1', 0, 3)])
    b = SchoolFish('aifi1', (2, 1, 0, 0.5), {'wall': 0, 'obstacle': 0, 'fish': 1}, None, track,
                   [FishContact(2.0, 'aifi0', 2, 0)])
    run = SchoolRun('tank.yaml', 10.0, [a, b], 0.0)
    assert run.fish_bumps == 2
    assert run.contact_kinds() == {'from behind': 2, 'head-on': 0, 'side': 0}


def test_the_in_process_school_scores_every_contact_and_repeats_itself():
    tank = str(MATRIX_DIR / 'small.yaml')
    first = run_school(tank, count=3, duration=40.0, seed=3)
    assert [f.name for f in first.fish] == ['aifi0', 'aifi1', 'aifi2']
    assert all(len(f.track) > 900 for f in first.fish)   # the camera at 25 Hz for 40 s
    kinds = first.contact_kinds()
    assert set(kinds) == set(CONTACT_KINDS) and sum(kinds.values()) == first.fish_bumps
    felt = sum(f.bump_kinds['fish'] for f in first.fish)
    assert (felt + 1) // 2 <= first.fish_bumps <= felt
    again = run_school(tank, count=3, duration=40.0, seed=3)
    assert [f.bump_kinds for f in again.fish] == [f.bump_kinds for f in first.fish]
    assert again.contacts() == first.contacts()


def test_a_school_needs_two_fish():
    with pytest.raises(ValueError, match='at least 2'):
        run_school(str(MATRIX_DIR / 'small.yaml'), count=1)
