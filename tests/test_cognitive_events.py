"""Events, states and rewards of the cognitive layer (chapter 6.4.1, 6.5.2, Table 6.1)."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from aifi_cognitive.events import (
    LEVEL_STATE_NAMES, N_LEVEL_STATES, N_VERTICAL_SITUATIONS, VERTICAL_SITUATION_NAMES, EventConfig,
    EventExtractor, VerticalEventConfig, depth_from_pressure, level_events, level_state,
    vertical_events, vertical_situation)
from aifi_cognitive.mdp import (
    LEVEL_ACTIONS, VerticalAction, level_reward, state_has_wall_right)
from aifi_msgs_py.enums import LevelAction
from aifi_msgs_py import coordination
from aifi_msgs_py.settings import ranged_fields

NOTHING = 0.40  # what an IR reads when it sees nothing
# The readings below are written for an appointed distance of 0.25 m (a wall "in range" at
# 0.18-0.32 m with the 0.07 m tolerance); the default is coordination's (0.30 m).
AT_025 = EventConfig(appointed_distance=0.25)
WD, FLW, AO, FW = LevelAction.WD, LevelAction.FLW, LevelAction.AO, LevelAction.FW


def feed(extractor, n, front=NOTHING, left=NOTHING, right=NOTHING, noise=0.005, seed=0):
    """Add ``n`` IR samples around the given ranges, with sensor-like noise and clamping."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        sample = []
        for value in (front, left, right):
            if value >= NOTHING:
                sample.append(NOTHING)
            else:
                sample.append(float(np.clip(value + rng.normal(0, noise), 0.02, NOTHING)))
        assert extractor.add_ir(*sample)


# --- Table 6.1 -----------------------------------------------------------------

@pytest.mark.parametrize('bv1, bv2, bv3, state', [
    (0, 0, 0, 0),
    (0, 0, 1, 1),
    (1, 0, 0, 2),
    (1, 1, 0, 3),
])
def test_level_state_reproduces_table_6_1(bv1, bv2, bv3, state):
    assert level_state(bv1, bv2, bv3) == state
    assert level_state(bool(bv1), bool(bv2), bool(bv3)) == state
    assert level_events(state) == (bv1, bv2, bv3)


@pytest.mark.parametrize('bv1, bv2, bv3, names', [
    (1, 0, 1, 'bv3'),   # wall nearest on both sides
    (1, 1, 1, 'bv3'),
    (0, 1, 0, 'bv2'),   # in range of a wall that is not on the right
    (0, 1, 1, 'bv2'),
])
def test_level_state_refuses_impossible_combinations(bv1, bv2, bv3, names):
    with pytest.raises(ValueError, match=rf'bv1={bv1}, bv2={bv2}, bv3={bv3}') as info:
        level_state(bv1, bv2, bv3)
    assert names in str(info.value)


@pytest.mark.parametrize('bad', [2, -1, 0.0, 1.0, '1', None, float('nan')])
def test_level_state_takes_bools_and_0_1_only(bad):
    with pytest.raises(ValueError, match='bv2'):
        level_state(1, bad, 0)


def test_level_state_names():
    assert N_LEVEL_STATES == 4 == len(LEVEL_STATE_NAMES) == len(set(LEVEL_STATE_NAMES))
    assert all(isinstance(name, str) and name for name in LEVEL_STATE_NAMES)


# --- EventConfig ------------------------------------------------------------------

def test_event_config_defaults_are_ranged_settings():
    fields = {name: (default, bounds) for name, default, bounds, _ in ranged_fields(EventConfig)}
    assert fields['history'][0] == 10
    assert fields['max_range'][0] == 0.40
    assert fields['appointed_distance'] == (coordination.APPOINTED_DISTANCE_DEFAULT, (0.08, 0.35))
    assert fields['distance_tolerance'][0] == 0.07
    assert fields['seen_fraction'][0] == 0.6
    assert fields['in_range_fraction'][0] == 0.8
    assert fields['bump_range'][0] == 0.05
    assert fields['bump_side_range'][0] == 0.03
    assert fields['bump_deceleration'][0] == 8.0
    assert set(fields) == {f.name for f in dataclasses.fields(EventConfig)}


def test_out_of_range_config_is_refused():
    with pytest.raises(ValueError, match='appointed_distance'):
        EventExtractor(EventConfig(appointed_distance=0.5))
    extractor = EventExtractor()
    with pytest.raises(ValueError, match='appointed_distance'):
        extractor.set_appointed_distance(0.01)
    assert extractor.config.appointed_distance == coordination.APPOINTED_DISTANCE_DEFAULT  # unchanged
    with pytest.raises(ValueError, match='history'):
        extractor.config = EventConfig(history=2.5)


# --- the extractor on synthetic IR histories --------------------------------------

def test_fresh_extractor_sees_nothing():
    extractor = EventExtractor(AT_025)
    assert extractor.events() == (0, 0, 0)
    assert extractor.state() == 0
    assert not extractor.bumped()


def test_wall_on_the_right_at_the_appointed_distance_is_state_3():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.20)
    assert extractor.events() == (1, 1, 0)
    assert extractor.state() == 3


def test_wall_on_the_right_but_too_far_is_state_2():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.33)  # seen, but outside 0.20 +- 0.07
    assert extractor.state() == 2
    feed(extractor, 10, right=0.08)  # too near
    assert extractor.state() == 2


def test_wall_on_the_left_is_state_1():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, left=0.20)
    assert extractor.events() == (0, 0, 1)
    assert extractor.state() == 1


def test_open_water_is_state_0():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10)
    assert extractor.state() == 0
    feed(extractor, 10, front=0.3)  # a wall ahead only: not a wall on either side
    assert extractor.state() == 0


def test_nearest_wall_wins_and_a_tie_goes_to_the_right():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, left=0.30, right=0.20)   # channel, right nearer
    assert extractor.events() == (1, 1, 0)
    feed(extractor, 10, left=0.15, right=0.30)   # left nearer: reversed direction
    assert extractor.events() == (0, 0, 1)
    feed(extractor, 10, left=0.20, right=0.20, noise=0.0)  # exact tie
    assert extractor.events() == (1, 1, 0)


def test_one_stray_reading_does_not_make_a_wall():
    extractor = EventExtractor(AT_025)
    feed(extractor, 9)
    extractor.add_ir(NOTHING, 0.10, NOTHING)  # a passing fish on the left, once
    assert extractor.state() == 0
    # and a left that sees something only now and then does not beat a steady right wall
    extractor.reset()
    for i in range(10):
        extractor.add_ir(NOTHING, 0.10 if i % 3 == 0 else NOTHING, 0.2)
    assert extractor.state() == 3


def test_seen_fraction_and_in_range_fraction_thresholds():
    extractor = EventExtractor(AT_025)
    # right sees the wall in 6 of 10 samples: exactly seen_fraction
    for i in range(10):
        extractor.add_ir(NOTHING, NOTHING, 0.2 if i < 6 else NOTHING)
    bv1, bv2, _ = extractor.events()
    assert bv1 == 1 and bv2 == 0  # only 6/10 in range < 0.8
    extractor.reset()
    for i in range(10):
        extractor.add_ir(NOTHING, NOTHING, 0.2 if i < 5 else NOTHING)
    assert extractor.events() == (0, 0, 0)
    extractor.reset()
    for i in range(10):
        extractor.add_ir(NOTHING, NOTHING, 0.2 if i < 8 else 0.35)
    assert extractor.events() == (1, 1, 0)  # 8/10 in range


def test_only_the_recent_history_counts():
    extractor = EventExtractor(AT_025)
    feed(extractor, 30, right=0.2)
    feed(extractor, 10)  # wall lost: the last 10 samples see nothing
    assert extractor.state() == 0
    assert extractor.n_samples == 10


def test_fewer_samples_than_the_history_use_what_there_is():
    extractor = EventExtractor(AT_025)
    extractor.add_ir(NOTHING, NOTHING, 0.21)
    assert extractor.state() == 3
    extractor.add_ir(NOTHING, 0.1, NOTHING)
    assert extractor.n_samples == 2


@pytest.mark.parametrize('bad', [float('nan'), float('inf'), -float('inf'), -0.1, None, 'x', True])
def test_noisy_and_nan_samples_are_rejected(bad):
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.2)
    before = extractor.events()
    for position in range(3):
        sample = [NOTHING, NOTHING, 0.2]
        sample[position] = bad
        assert not extractor.add_ir(*sample)
    assert extractor.rejected == 3
    assert extractor.n_samples == 10
    assert extractor.events() == before
    assert not extractor.bumped()  # a negative or NaN reading is not a bump


def test_nan_only_history_is_open_water():
    extractor = EventExtractor(AT_025)
    for _ in range(20):
        extractor.add_ir(math.nan, math.nan, math.nan)
    assert extractor.rejected == 20 and extractor.state() == 0


def test_readings_beyond_max_range_mean_nothing_seen():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.2)
    for _ in range(10):
        assert extractor.add_ir(5.0, 5.0, 5.0)
    assert extractor.state() == 0


def test_appointed_distance_change_takes_effect_on_the_next_call():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.34)
    assert extractor.state() == 2
    extractor.set_appointed_distance(0.34)
    assert extractor.state() == 3
    extractor.config = dataclasses.replace(extractor.config, appointed_distance=0.12)
    assert extractor.state() == 2
    assert extractor.n_samples == 10  # the history is kept


def test_history_change_keeps_the_newest_samples():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, right=0.2)
    feed(extractor, 4)
    assert extractor.state() == 2  # 6/10 still see the wall, too few in range
    extractor.config = dataclasses.replace(extractor.config, history=4)
    assert extractor.n_samples == 4
    assert extractor.state() == 0


def test_reset_forgets_everything():
    extractor = EventExtractor(AT_025)
    feed(extractor, 10, front=0.01, right=0.2)
    extractor.add_ir(math.nan, 0, 0)
    extractor.reset()
    assert extractor.events() == (0, 0, 0)
    assert (extractor.n_samples, extractor.rejected, extractor.bumped()) == (0, 0, False)


# --- bumps --------------------------------------------------------------------------

def test_front_bump_is_reported_once():
    extractor = EventExtractor(AT_025)
    feed(extractor, 5, front=0.2)
    assert not extractor.bumped()
    extractor.add_ir(0.05, NOTHING, NOTHING)  # at bump_range: a bump
    assert extractor.bumped()
    assert not extractor.bumped()  # cleared by reading it
    extractor.add_ir(0.051, NOTHING, NOTHING)
    assert not extractor.bumped()


def test_side_bump():
    extractor = EventExtractor(AT_025)
    extractor.add_ir(NOTHING, NOTHING, 0.04)
    assert not extractor.bumped()
    extractor.add_ir(NOTHING, 0.03, NOTHING)
    assert extractor.bumped()
    extractor.add_ir(NOTHING, NOTHING, 0.02)
    extractor.add_ir(NOTHING, NOTHING, 0.2)
    assert extractor.bumped() and not extractor.bumped()
    assert extractor.bumps == 2


def test_deceleration_spike_is_a_bump():
    extractor = EventExtractor(AT_025)
    assert extractor.add_accel(-5.0)  # the tail beat's surge at its strongest: not a bump
    assert extractor.add_accel(9.0)  # speeding up is not an impact
    assert not extractor.bumped()
    assert extractor.add_accel(-13.0)  # a head-on bump at swimming speed (aifi physics)
    assert extractor.bumped()
    assert not extractor.add_accel(math.nan)
    assert not extractor.add_accel(-1e308)    # beyond any accelerometer: a fault, no bump
    assert extractor.rejected == 2 and not extractor.bumped()


def test_bump_thresholds_are_settings():
    extractor = EventExtractor(EventConfig(appointed_distance=0.25, bump_range=0.1, bump_deceleration=10.0))
    extractor.add_ir(0.08, NOTHING, NOTHING)
    extractor.add_accel(-5.0)
    assert extractor.bumped()
    assert not extractor.bumped()
    extractor.add_accel(-5.0)
    assert not extractor.bumped()


# --- vertical events ---------------------------------------------------------------

def test_depth_from_pressure():
    assert depth_from_pressure(101325.0) == 0.0
    assert depth_from_pressure(101325.0 + 1000 * 9.81 * 0.5) == pytest.approx(0.5)
    assert depth_from_pressure(2000.0, rho=1000.0, g=10.0, atmosphere=0.0) == pytest.approx(0.2)
    for bad in (math.nan, math.inf, None):
        with pytest.raises(ValueError, match='pascal'):
            depth_from_pressure(bad)
    with pytest.raises(ValueError, match='rho'):
        depth_from_pressure(101325.0, rho=0.0)


@pytest.mark.parametrize('depth, down_range, events, state', [
    (0.3, 0.40, (0, 0, 0), 0),    # mid-water, above the desired 0.5 m
    (0.52, 0.40, (0, 1, 0), 1),   # at the desired depth
    (0.05, 0.40, (1, 0, 0), 2),   # near the surface
    (0.05, 0.10, (1, 0, 0), 2),   # the down IR sees something, but we are at the surface
    (0.8, 0.10, (0, 0, 1), 4),    # near the bottom
    (0.5, 0.15, (0, 1, 1), 5),    # near the bottom at the desired depth
    (0.5, math.inf, (0, 1, 0), 1),
])
def test_vertical_events_and_situations(depth, down_range, events, state):
    assert vertical_events(depth, down_range) == events
    assert vertical_situation(*events) == state


def test_vertical_situation_table_and_impossible_combination():
    table = {(0, 0, 0): 0, (0, 1, 0): 1, (1, 0, 0): 2, (1, 1, 0): 3, (0, 0, 1): 4, (0, 1, 1): 5}
    assert sorted(table.values()) == list(range(N_VERTICAL_SITUATIONS))
    for events, state in table.items():
        assert vertical_situation(*events) == state
    assert len(VERTICAL_SITUATION_NAMES) == N_VERTICAL_SITUATIONS <= 6
    for at_depth in (0, 1):
        with pytest.raises(ValueError, match='near_surface=1.*near_bottom=1'):
            vertical_situation(1, at_depth, 1)
    with pytest.raises(ValueError, match='at_desired_depth'):
        vertical_situation(0, 2, 0)


def test_vertical_events_use_the_config_and_refuse_bad_readings():
    cfg = VerticalEventConfig(desired_depth=0.1, near_surface_depth=0.12)
    assert vertical_events(0.1, 0.4, cfg) == (1, 1, 0)
    assert vertical_situation(*vertical_events(0.1, 0.4, cfg)) == 3
    with pytest.raises(ValueError, match='depth'):
        vertical_events(math.nan, 0.4)
    with pytest.raises(ValueError, match='down_range'):
        vertical_events(0.5, -0.1)
    with pytest.raises(ValueError, match='desired_depth'):
        vertical_events(0.5, 0.4, VerticalEventConfig(desired_depth=-1.0))


# --- the level MDP's rewards (section 6.5.2) -------------------------------------------

def test_level_actions():
    assert LEVEL_ACTIONS == (WD, FLW, AO, FW)
    assert [int(a) for a in LEVEL_ACTIONS] == [0, 1, 2, 3]
    assert [int(a) for a in VerticalAction] == [0, 1, 2]
    assert [a.name for a in VerticalAction] == ['RISE', 'HOLD', 'SINK']
    assert [a.depth_sign for a in VerticalAction] == [-1, 0, 1]
    assert [a.set_point(0.5, 0.2) for a in VerticalAction] == pytest.approx([0.3, 0.5, 0.7])


def test_state_has_wall_right():
    assert [state_has_wall_right(s) for s in range(4)] == [False, False, True, True]
    with pytest.raises(ValueError, match='state'):
        state_has_wall_right(4)


@pytest.mark.parametrize('action', LEVEL_ACTIONS)
@pytest.mark.parametrize('previous_state', range(4))
@pytest.mark.parametrize('state', range(4))
def test_a_bump_costs_3_whatever_else(action, previous_state, state):
    assert level_reward(action, previous_state, state, True) == -3.0


def test_follow_wall_rewards():
    # keeps following the wall in range: +1, from any state
    for previous_state in range(4):
        assert level_reward(FLW, previous_state, 3, False) == 1.0
    # wall on the right but out of range: 0 (not following at the appointed distance, not lost)
    for previous_state in range(4):
        assert level_reward(FLW, previous_state, 2, False) == 0.0
    # loses the wall: -1
    for previous_state in (2, 3):
        for state in (0, 1):
            assert level_reward(FLW, previous_state, state, False) == -1.0
    # never had it: 0
    for previous_state in (0, 1):
        for state in (0, 1):
            assert level_reward(FLW, previous_state, state, False) == 0.0


@pytest.mark.parametrize('action', [WD, AO, FW])
def test_other_actions_earn_nothing_without_a_bump(action):
    for previous_state in range(4):
        for state in range(4):
            assert level_reward(action, previous_state, state, False) == 0.0
    assert level_reward(int(action), 3, 0, False) == 0.0


def test_level_reward_validation():
    with pytest.raises(ValueError, match='action'):
        level_reward(4, 0, 0, False)
    with pytest.raises(ValueError, match='previous_state'):
        level_reward(FLW, -1, 0, False)
    with pytest.raises(ValueError, match='state'):
        level_reward(FLW, 0, 1.0, False)
    with pytest.raises(ValueError, match='bumped'):
        level_reward(FLW, 0, 0, 1)


def test_core_modules_do_not_import_rclpy():
    code = ('import sys; import aifi_cognitive.events, aifi_cognitive.mdp, '
            'aifi_cognitive.q_learning; sys.exit("rclpy" in sys.modules)')
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


def test_a_wall_handed_over_at_a_corner_is_not_a_lost_wall():
    from aifi_cognitive.mdp import level_reward
    from aifi_msgs_py.enums import LevelAction
    assert level_reward(LevelAction.FLW, 3, 0, False) == -1.0
    assert level_reward(LevelAction.FLW, 3, 0, False, cornering=True) == 0.0
    assert level_reward(LevelAction.FLW, 3, 0, True, cornering=True) == -3.0
    extractor = EventExtractor(AT_025)
    for _ in range(10):
        extractor.add_ir(0.4, 0.4, 0.2)
    assert not extractor.wall_ahead()
    extractor.add_ir(0.3, 0.4, 0.4)
    assert extractor.wall_ahead()
