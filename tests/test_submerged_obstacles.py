"""Submerged obstacles: a tank-file obstacle with a ``top`` below the surface (aifi_sim.tank).

The fish collides with it and its horizontal IRs see it only below its top; above it, it is
the floor the down IR sees and the fish cannot sink through.
"""

import dataclasses

import pytest

from aifi_behaviours.arbiter import default_params
from aifi_learning.harness.in_process_fish import InProcessFish
from aifi_sim.tank import BoxObstacle, TankFileError, load_tank, tank_from_dict
from aifi_sim.world import FishSetup, Simulator

STEP_TANK = 'submerged_step'


def test_a_top_makes_an_obstacle_submerged_and_raises_the_floor_over_it():
    tank = tank_from_dict({'static_obstacles': [
        {'shape': 'box', 'x': 1.0, 'y': 0.5, 'length': 0.4, 'width': 0.4, 'top': 0.7},
        {'shape': 'circle', 'x': 2.0, 'y': 1.0, 'radius': 0.1}]})
    assert tank.static_obstacles[0] == BoxObstacle(1.0, 0.5, 0.4, 0.4, 0.0, top=0.7)
    assert tank.submerged_obstacles == tank.static_obstacles[:1]
    assert tank.floor_depth(1.0, 0.5) == 0.7       # over the block
    assert tank.floor_depth(1.5, 0.5) == 1.0       # beside it: the bottom
    assert tank.floor_depth(2.0, 1.0) == 1.0       # a full-depth post is no floor


@pytest.mark.parametrize('item, key', [
    ({'top': 1.0}, 'top'), ({'top': 1.5}, 'top'), ({'top': -0.1}, 'top'),
    ({'top': float('nan')}, 'top'), ({'height': 0.3}, 'height')])
def test_a_bad_top_or_an_unknown_obstacle_key_is_refused_naming_it(item, key):
    obstacle = {'shape': 'box', 'x': 1.0, 'y': 0.5, 'length': 0.4, 'width': 0.4, **item}
    with pytest.raises(TankFileError, match=rf'static_obstacles\[0\]\.{key}'):
        tank_from_dict({'static_obstacles': [obstacle]})


def _follow_wall_over_the_step(depth, seconds=14.0):
    """Follow the wall at y = 0 from x = 0.5 over the step (x 0.6-1.8) and the ledge (1.8-2.5)."""
    params = default_params()
    params['keep_level'] = dataclasses.replace(params['keep_level'], desired_depth=depth)
    fish = InProcessFish(tank=load_tank(STEP_TANK), seed=0, behaviour_params=params,
                         start=FishSetup(x=0.5, y=0.35, yaw=0.0, depth=depth))
    fish.select('follow_wall')
    down = []
    fish.run(seconds, on_tick=lambda f: down.append(
        (f.sim.ground_truth(f.name).x, f.sim.latest(f.name, 'ir_down').range)))
    return fish, down


def test_a_fish_below_the_ledges_top_strikes_it_and_one_above_passes_over():
    low, _ = _follow_wall_over_the_step(0.5)    # underside 0.6 m, the ledge's top 0.58 m
    high, down = _follow_wall_over_the_step(0.3)
    assert low.sim.bumps(low.name) >= 1
    assert max(t.x for t in low.trace.truth) < 1.85     # stopped at the ledge (x = 1.8)
    # named; not seen coming: the IRs, at 0.5 m, are above the ledge's top
    first = low.sim.bump_log(low.name)[0]
    assert (first.struck, first.what, first.saw_s) == ('obstacle', 'obstacle 1', None)
    assert high.sim.bumps(high.name) == 0
    assert max(t.x for t in high.trace.truth) > 2.5     # past it
    # the down IR sees the bottom (out of range), the step, then the ledge
    over_step = [r for x, r in down if 0.7 < x < 1.7]
    over_ledge = [r for x, r in down if 1.9 < x < 2.4]
    assert all(0.27 < r < 0.35 for r in over_step)      # 0.72 - 0.3 - 0.1 = 0.32
    assert all(0.13 < r < 0.21 for r in over_ledge)     # 0.58 - 0.4 = 0.18
    assert min(r for x, r in down if x < 0.57) == pytest.approx(0.4)   # the bottom: 0.6 away


def test_the_horizontal_irs_see_a_submerged_side_only_from_below_its_top():
    tank = tank_from_dict({'static_obstacles': [
        {'shape': 'box', 'x': 1.5, 'y': 1.0, 'length': 0.2, 'width': 1.0, 'top': 0.6}]})
    ranges, saw = {}, {}
    for depth in (0.45, 0.75):   # the IRs are at the fish's depth
        sim = Simulator(tank=tank, fish=[FishSetup(x=1.15, y=1.0, yaw=0.0, depth=depth)])
        sim.advance(0.1)
        ranges[depth] = sim.latest('aifi', 'ir_front').range
        saw[depth] = sim.entry('aifi').sensors.first_saw('obstacle 0', sim.time)
    assert ranges[0.45] == pytest.approx(0.4)          # nothing in range
    assert 0.1 < ranges[0.75] < 0.4                    # the block's side, 0.2-0.3 m ahead
    # and kept as a sighting of it, by name, for the scoring of a bump (ground truth)
    assert saw[0.45] is None and saw[0.75] is not None


def test_a_fish_sinking_onto_a_submerged_top_bumps_it_once_and_rests_on_it():
    tank = tank_from_dict({'static_obstacles': [
        {'shape': 'box', 'x': 1.5, 'y': 1.0, 'length': 1.0, 'width': 1.0, 'top': 0.6}]})
    sim = Simulator(tank=tank, fish=[FishSetup(x=1.5, y=1.0, yaw=0.0, depth=0.3)])
    sim.set_buoyancy('aifi', 1.0)      # sink
    sim.advance(20.0)
    fish = sim.fish('aifi')
    assert fish.depth == pytest.approx(0.5)    # the top less half the head's height
    assert sim.bumps('aifi') == 1
    assert [(b.struck, b.what) for b in sim.bump_log('aifi')] == [('obstacle', 'obstacle 0')]
    assert sim.latest('aifi', 'ir_down').range == pytest.approx(0.02)   # the IR's least range
