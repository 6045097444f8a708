"""What the fish was doing at each bump (aifi_learning.experiments.scoring.bump_context) and
the reflex's manoeuvre it is read from (AvoidObstacle.manoeuvre, Decision.manoeuvre)."""

import dataclasses

import pytest

from aifi_behaviours import obstacle_reflex
from aifi_behaviours.arbiter import Arbiter, default_params
from aifi_behaviours.perception import Perception
from aifi_learning.experiments.scoring import bump_context as bc
from aifi_msgs_py.enums import SwimPattern as P
from aifi_msgs_py.readings import Bump


def _seen(t, front, yaw, right=0.3):
    s = Perception()
    s.add_ir('front', t, front)
    for dt in (0.2, 0.1, 0.0):
        s.add_ir('right', t - dt, right)
    s.add_ir('left', t, 0.4)
    s.add_imu(t, yaw)
    return s


def test_the_reflex_names_its_manoeuvre_corner_turn_then_hold_then_none():
    p = default_params()['avoid_obstacle']
    reflex = obstacle_reflex.AvoidObstacle()
    assert reflex.manoeuvre is None
    reflex(_seen(0.0, 0.3, 0.0), 0.0, p, course=0.0)              # a wall ahead, wall followed
    assert reflex.manoeuvre == obstacle_reflex.CORNER_TURN
    reflex(_seen(0.1, 0.4, p.corner_angle + p.turn_past + 0.01), 0.1, p, course=0.0)
    assert reflex.manoeuvre == obstacle_reflex.HOLD
    reflex(_seen(0.1 + p.settle_time, 0.4, p.corner_angle + p.hold_past), 0.1 + p.settle_time,
           p, course=0.0)
    assert reflex.manoeuvre is None


def test_a_wall_met_in_open_water_and_a_post_lost_early_are_told_apart():
    p = default_params()['avoid_obstacle']
    reflex = obstacle_reflex.AvoidObstacle()
    reflex(_seen(0.0, 0.3, 0.0), 0.0, p)                           # no wall followed
    assert reflex.manoeuvre == obstacle_reflex.OPEN_WATER_TURN
    reflex = obstacle_reflex.AvoidObstacle()
    reflex(_seen(0.0, 0.3, 0.0), 0.0, p, course=0.0)
    reflex(_seen(0.1, 0.4, 0.1), 0.1, p, course=0.0)               # out of view at 0.1 rad
    assert reflex.manoeuvre == obstacle_reflex.NARROW_TURN


@pytest.mark.parametrize('snap_to_walls, manoeuvre', [
    (False, obstacle_reflex.OPEN_WATER_TURN),   # no wall known yet
    (True, obstacle_reflex.CORNER_TURN)])       # the wall on the right is a tank wall, known
def test_the_arbiter_hands_the_manoeuvre_on_only_while_the_reflex_has_the_tail(
        snap_to_walls, manoeuvre):
    params = default_params()
    params['follow_wall'] = dataclasses.replace(params['follow_wall'],
                                                snap_to_walls=snap_to_walls)
    arbiter = Arbiter(params)
    arbiter.select('follow_wall')
    arbiter.perception = _seen(0.0, 0.4, 0.0)
    assert arbiter.decide(0.0).manoeuvre is None                  # follow-wall has it
    arbiter.perception = _seen(0.1, 0.3, 0.0)
    decision = arbiter.decide(0.1)
    assert decision.tail is P.CRUISE_TURN_LEFT
    assert decision.manoeuvre == manoeuvre


def test_bumps_less_than_a_second_apart_are_one_episode():
    record = [(1.0, 0, 'wall'), (1.4, 1, 'wall'), (2.3, 1, 'wall'), (3.3, 0, 'obstacle')]
    assert bc.episodes(record) == [(1.0, 0, 'wall'), (3.3, 0, 'obstacle')]
    assert bc.episodes([]) == []


DECISIONS = [(0.0, 'find_wall', 'cruise_straight', None),
             (1.0, 'avoid_obstacle', 'cruise_turn_left', obstacle_reflex.OPEN_WATER_TURN),
             (2.0, 'follow_wall', 'cruise_veer_left', None),
             (5.0, 'follow_wall', 'cruise_straight', None),
             (6.0, 'avoid_obstacle', 'sharp_turn_left', None),
             (7.0, 'avoid_obstacle', 'cruise_veer_left', None),
             (8.0, 'wander', 'cruise_turn_right', None)]


@pytest.mark.parametrize('t, phase', [
    (-0.1, None), (0.5, bc.FINDING), (1.5, obstacle_reflex.OPEN_WATER_TURN),
    (2.9, bc.AFTER_MANOEUVRE),                  # the turn's last decision 1.9 s before
    (3.1, bc.FOLLOWING), (5.5, bc.FOLLOWING), (6.5, bc.SHARP), (7.5, bc.VEER),
    (8.5, 'wander')])
def test_the_phase_at_a_bump_is_what_had_the_tail_at_the_last_decision(t, phase):
    assert bc.phase_at(t, DECISIONS) == phase


def _bumps(*record):
    """The simulator's bump records of (time, part, struck) tuples (no obstacle named)."""
    return [Bump(stamp=t, part=part, struck=struck, x=0.0, y=0.0, depth=0.5)
            for t, part, struck in record]


def test_contexts_add_up_by_phase_part_struck_and_tank_in_the_phases_order():
    runs = [{'tank': 'posts', 'bump_context': bc.bump_contexts(
                _bumps((1.5, 0, 'obstacle'), (1.6, 0, 'obstacle'), (5.5, 2, 'wall')), DECISIONS)},
            {'tank': 'small', 'bump_context': bc.bump_contexts(_bumps((3.5, 1, 'wall')),
                                                               DECISIONS)},
            {'tank': 'large', 'bump_context': None}]        # through the graph
    phases = bc.context_summary(runs)
    assert list(phases) == [bc.FOLLOWING, obstacle_reflex.OPEN_WATER_TURN]
    assert phases[bc.FOLLOWING] == {'episodes': 2, 'head': 0, 'tail': 2, 'wall': 2,
                                    'obstacle': 0, 'fish': 0, 'tanks': {'posts': 1, 'small': 1}}
    assert phases[obstacle_reflex.OPEN_WATER_TURN]['head'] == 1
    lines = bc.context_table(phases)
    assert lines[2].startswith('| following the wall | 2 | 0 | 2 | 2 | 0 | 0 | posts 1, small 1 |')
    assert lines[-1].startswith('3 bump episodes')
    assert bc.context_summary([{'tank': 'x', 'bump_context': None}]) is None


def test_a_decision_at_a_bumps_time_counts_to_the_clocks_nanosecond():
    """Through the graph a bump and a decision at the same tick carry the same stamp;
    in-process the simulator's float sums of ticks differ in the last bits. Both ways the
    decision is at the bump's time; one a microsecond later is not."""
    turning = (11.700000000000001, 'avoid_obstacle', 'cruise_turn_left', 'corner turn')
    before = (11.6, 'follow_wall', 'cruise_straight', None)
    assert bc.phase_at(11.7, [before, turning]) == 'corner turn'
    assert bc.phase_at(11.700000000000001, [before, (11.7,) + turning[1:]]) == 'corner turn'
    later = (11.700001,) + turning[1:]
    assert bc.phase_at(11.7, [before, later]) == bc.FOLLOWING
