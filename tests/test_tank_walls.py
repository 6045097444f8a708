"""A rectangular tank's walls by the compass (aifi_behaviours.tank_walls), and the two
behaviours that use them: follow-wall's wall direction and the reflex's turn from a wall met
in open water."""

import dataclasses
import math

import pytest

from aifi_msgs_py.angles import wrap
from aifi_msgs_py.enums import SwimPattern as P
from aifi_behaviours import behaviours, obstacle_reflex
from aifi_behaviours.arbiter import default_params
from aifi_behaviours.tank_walls import TankBearing, nearest_wall, wall_bearing
from aifi_learning.harness.in_process_fish import InProcessFish
from aifi_sim.config import SensorConfig
from aifi_sim.tank import tank_from_dict
from aifi_sim.world import FishSetup
from behaviour_readings import SHOULDER, seen


def same_direction(a, b):
    return abs(wrap(a - b)) < 1e-9


@pytest.mark.parametrize('direction, bearing, wall', [
    (0.3, 0.0, 0.0), (0.9, 0.0, math.pi / 2), (0.7, 0.0, 0.0), (-0.9, 0.0, -math.pi / 2), (2.5, 0.0, math.pi),
    (-2.5, 0.0, math.pi), (1.0, 0.2, 0.2 + math.pi / 2), (0.5, -3.0, -3.0 + math.pi)])
def test_nearest_wall_rounds_to_the_nearest_of_the_four(direction, bearing, wall):
    assert same_direction(nearest_wall(direction, bearing), wall)


def test_nearest_wall_passes_an_unknown_through_and_the_switch_turns_it_off():
    assert nearest_wall(None, 0.0) is None and nearest_wall(0.4, None) == 0.4
    p = default_params()['follow_wall']
    assert p.snap_to_walls and wall_bearing(p) == p.wall_bearing
    assert wall_bearing(dataclasses.replace(p, snap_to_walls=False)) is None


def test_follow_wall_takes_the_nearest_tank_wall_at_first_sight_and_knows_it():
    p = default_params()['follow_wall']
    follow = behaviours.FollowWall()
    follow(seen(right=p.appointed_distance, yaw=0.6), 0.0, p)
    assert follow.wall == 0.0 and follow.following(seen(yaw=0.6), 0.1, p) == 0.0
    # Without the tank's walls, the compass at first sight stands for the wall, not yet
    # known: the reflex turns at what is ahead as from open water.
    off = dataclasses.replace(p, snap_to_walls=False)
    follow = behaviours.FollowWall()
    follow(seen(right=off.appointed_distance, yaw=0.6), 0.0, off)
    assert follow.wall == 0.6 and follow.following(seen(yaw=0.6), 0.1, off) is None


def _open_water_turn(bearing):
    """A wall met ahead from open water, the compass at 1.3 rad; then the turn swings the
    front IR off it at 2.5 rad, the right IR not closing."""
    p = default_params()['avoid_obstacle']
    reflex = obstacle_reflex.AvoidObstacle()
    first = reflex(seen(front=0.3, yaw=1.3), 0.0, p, bearing=bearing)
    return reflex, first, reflex(seen(front=0.4, t=0.1, yaw=2.5), 0.1, p, bearing=bearing), p


def test_with_the_tank_walls_known_a_wall_met_from_open_water_is_turned_to_the_tank_wall():
    reflex, first, then, p = _open_water_turn(bearing=0.0)
    assert first is P.CRUISE_TURN_LEFT and reflex.manoeuvre == obstacle_reflex.OPEN_WATER_TURN
    # The wall ahead is the north one (compass nearest square to it: pi/2); the wall to
    # follow on the right then runs west, and the turn goes on to it with the front clear.
    assert same_direction(reflex.turn.wall, math.pi) and then is P.CRUISE_TURN_LEFT
    assert reflex(seen(t=0.2, yaw=math.pi + p.turn_past + 0.01), 0.2, p, bearing=0.0) is \
        P.CRUISE_STRAIGHT                                   # turned: the heading is held
    assert reflex.manoeuvre == obstacle_reflex.HOLD and same_direction(reflex.course, math.pi)
    # Its direction unknown, the same turn ends once the wall is out of view ahead.
    reflex, first, then, _ = _open_water_turn(bearing=None)
    assert first is P.CRUISE_TURN_LEFT
    assert then is None and reflex.oblique and reflex.course is None


def _closest_to_the_wall(snap_to_walls):
    """A fish meets a long wall at 0.7 rad in a 5 cm/s current onto it, following the wall
    from the start: its closest approach (m, right IR to wall, by the camera) and bumps."""
    tank = tank_from_dict({'tank': {'length': 12.0, 'width': 3.0, 'depth': 1.0},
                           'current': [0.0, -0.05]})
    params = default_params()
    params['follow_wall'] = dataclasses.replace(params['follow_wall'],
                                                snap_to_walls=snap_to_walls)
    fish = InProcessFish(tank=tank, start=FishSetup(x=0.5, y=0.9, yaw=-0.7), seed=2,
                         behaviour_params=params)
    fish.select('follow_wall')
    fish.run(20.0)
    return min(o.y - SHOULDER for o in fish.trace.truth if o.stamp >= 5.0), fish.sim.bumps()


def test_a_wall_met_at_an_angle_in_a_current_is_held_off_when_its_direction_is_the_tank_walls():
    """Taken as the compass at first sight, the wall's direction is 0.7 rad wrong, the swing
    bound holds the heading near it, and the current pushes the fish in to about half the
    appointed 0.30 m (measured: 0.15 m, seed 2); as the tank wall it comes no nearer than
    about 0.22 m."""
    snapped, bumps = _closest_to_the_wall(True)
    unsnapped, _ = _closest_to_the_wall(False)
    assert bumps == 0 and snapped > 0.19, snapped
    assert unsnapped < 0.17, unsnapped


@pytest.mark.parametrize('yaw, side_ir', [
    (2.5, 'right'),    # 0.64 rad off square to the west wall, 0.93 off the north one
    (0.3, 'left')])    # square enough, but more room on the right: a turn right
def test_a_wall_met_far_off_square_or_turned_from_to_the_right_stays_of_unknown_direction(
        yaw, side_ir):
    p = default_params()['avoid_obstacle']
    assert abs(wrap(yaw - nearest_wall(yaw, 0.0))) > p.square_within or side_ir == 'left'
    reflex = obstacle_reflex.AvoidObstacle()
    ranges = {'front': 0.3, 'left': 0.4, 'right': 0.4, side_ir: 0.2}
    reflex(seen(yaw=yaw, **ranges), 0.0, p, bearing=0.0)
    assert reflex.turn is not None and reflex.turn.wall is None
    assert reflex.manoeuvre == obstacle_reflex.OPEN_WATER_TURN


def test_the_trim_moves_into_the_bearing_at_dt_over_the_window_and_not_when_switched_off():
    assert default_params()['follow_wall'].bearing_window == 0.0   # off unless asked for
    p = dataclasses.replace(default_params()['follow_wall'], wall_bearing=0.1, bearing_window=10.0)
    bearing = TankBearing()
    assert bearing(p) == 0.1
    moved = bearing.transfer(0.2, 0.5, p)
    assert moved == pytest.approx(0.01) and bearing(p) == pytest.approx(0.11)
    assert bearing.transfer(0.2, 30.0, p) == pytest.approx(0.2)   # at most all of it
    for off in (dataclasses.replace(p, bearing_window=0.0),
                dataclasses.replace(p, snap_to_walls=False)):
        fresh = TankBearing()
        assert fresh.transfer(0.2, 0.5, off) == 0.0 and fresh.correction == 0.0
    assert TankBearing()(dataclasses.replace(p, snap_to_walls=False)) is None


def test_follow_wall_keeps_the_bounds_centre_while_its_trim_moves_into_the_bearing():
    p = dataclasses.replace(default_params()['follow_wall'], bearing_window=10.0)
    follow = behaviours.FollowWall()
    follow(seen(right=p.appointed_distance, yaw=0.0), 0.0, p)
    follow.trim = 0.3
    follow(seen(right=p.appointed_distance, t=0.1, yaw=0.0), 0.1, p)
    moved = follow.bearing.correction
    assert moved == pytest.approx(0.3 * 0.1 / p.bearing_window)
    assert same_direction(follow.wall + follow.trim, 0.3)
    assert same_direction(follow.wall, moved)


def _bearing_after(seconds, bearing_window):
    """A fish following a long wall with its compass 0.3 rad off (the wall reads 0.3): the
    tank's bearing follow-wall holds after ``seconds``, and the bumps."""
    tank = tank_from_dict({'tank': {'length': 12.0, 'width': 3.0, 'depth': 1.0}})
    params = default_params()
    params['follow_wall'] = dataclasses.replace(params['follow_wall'],
                                                bearing_window=bearing_window)
    fish = InProcessFish(tank=tank, start=FishSetup(x=0.5, y=0.45, yaw=0.0), seed=1,
                         behaviour_params=params, sensor_config=SensorConfig(compass_bias=0.3))
    fish.select('follow_wall')
    fish.run(seconds)
    return fish.arbiter.follow.bearing(params['follow_wall']), fish.sim.bumps()


def test_a_compass_bias_is_learned_from_the_wall_followed():
    """wall_bearing 0 with the compass 0.3 rad off: in 30 s along the wall the bearing comes
    within 0.05 rad of 0.3 (measured: 0.289, seed 1); taken as exact it stays at 0."""
    learned, bumps = _bearing_after(30.0, 10.0)
    assert bumps == 0 and abs(learned - 0.3) < 0.05, learned
    assert _bearing_after(30.0, 0.0)[0] == 0.0
