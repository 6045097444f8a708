"""The hydrodynamic stand-in is plausible (issue 2), each with a fixed seed.

These run the simulator core alone (no rclpy). Speeds are in body lengths
(BL = 0.50 m) per second; headings in degrees, positive = left (CCW).
"""

import math

import pytest

from aifi_msgs_py.angles import heading_change
from aifi_sim.config import FishConfig, SensorConfig
from aifi_sim.sensors import ATMOSPHERE_PA, GRAVITY
from aifi_sim.tail_beat import TailBeat
from aifi_sim.tank import Tank, tank_from_dict
from aifi_sim.world import FishSetup, Simulator

BL = FishConfig().length
CONTROL_STEPS = 4  # 50 Hz control at 200 Hz physics


def swim(sim, beat, seconds, name='aifi'):
    """Drive ``beat`` for ``seconds``; return the ground truth at every control tick."""
    trace = []
    t0 = sim.time
    for _ in range(int(round(seconds * 50))):
        sim.set_tail_targets(name, beat.angles(sim.time - t0))
        sim.step(CONTROL_STEPS)
        trace.append(sim.ground_truth(name))
    return trace


def path_speed(trace):
    """Mean speed along the path over the trace, sampled once per second (m/s)."""
    points = trace[::50]
    length = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(points, points[1:]))
    return length / (points[-1].stamp - points[0].stamp)


def test_symmetric_wave_swims_forward_straight():
    assert BL == pytest.approx(0.50)
    # A fish-like wave swims about a body length a second at 1.5 Hz (the reactive model):
    # the default 3 m tank would end the swim after about 7 s, so a 10 m long one (as
    # wide: a drift still meets the side walls) lets it reach its cruising speed.
    long_tank = tank_from_dict({'tank': {'length': 10.0, 'width': 2.0, 'depth': 1.0}})
    sim = Simulator(tank=long_tank, seed=3, fish=[FishSetup(x=0.4, y=1.0, yaw=0.0)])
    beat = TailBeat(frequency=1.5)
    trace = swim(sim, beat, 10.0)
    cruise = trace[len(trace) // 2:]  # after the start-up transient
    speed_bl = path_speed(cruise) / BL
    # A fish's stride, 0.5-0.9 L a beat (docs/physics.md): 0.75-1.35 BL/s at 1.5 Hz
    # (measured 1.16 BL/s; the resistive model's 0.3-1.0 BL/s was a stride of 0.2-0.67 L).
    assert 0.5 * beat.frequency <= speed_bl <= 0.9 * beat.frequency, speed_bl
    assert trace[-1].x - trace[0].x > 3.0  # it went forward (+x), several metres (4.4)
    drift = math.degrees(heading_change([g.yaw for g in trace]))
    assert abs(drift) < 10.0, drift
    assert sim.bumps() == 0


# A bias of 0.3 rad: the reactive fish swims faster at a given bias than the resistive one
# did, and 0.2 rad (the resistive model's) circles 3 m across in open water (a radius of
# 2.95 BL), wider than the 2 m tank; 0.3 rad circles 1.4 m across (a radius of 1.43 BL).
@pytest.mark.parametrize('bias, sign', [(0.3, -1), (-0.3, +1)])
def test_biased_wave_turns_steadily_in_the_sign_of_the_bias(bias, sign):
    # Positive joint angles swing the tail to the right, so a positive bias turns right.
    # Start off-centre so that the circle (about 1.4 m across) is centred in the tank.
    sim = Simulator(seed=3, fish=[FishSetup(x=1.5, y=1.0 - 0.7 * sign, yaw=0.0)])
    trace = swim(sim, TailBeat(frequency=1.5, bias=bias), 16.0)
    steady = trace[len(trace) // 4:]
    per_beat = [math.degrees(heading_change([g.yaw for g in steady[i:i + 33]]))
                for i in range(0, len(steady) - 33, 33)]  # 1.5 Hz: 33 ticks a beat
    assert all(sign * turn > 0 for turn in per_beat), per_beat
    mean_turn = sum(per_beat) / len(per_beat)
    assert max(abs(turn - mean_turn) for turn in per_beat) < 0.35 * abs(mean_turn), per_beat
    yaw_rate = abs(heading_change([g.yaw for g in steady])) / (
        steady[-1].stamp - steady[0].stamp)
    radius_bl = path_speed(steady) / yaw_rate / BL
    assert 0.5 <= radius_bl <= 3.0, radius_bl
    assert sim.bumps() == 0


@pytest.mark.parametrize('cruise', [0.0, 3.0])
@pytest.mark.parametrize('side', [+1, -1])
def test_fast_one_sided_bend_and_return_turns_the_head_tens_of_degrees(side, cruise):
    """A C-shaped bend (tail to one side, growing toward the tip) held 0.4 s, a
    0.3 s return stroke past straight, then glide: the head turns toward the
    bend (positive angles bend the tail right: a right turn), from rest or
    from cruising."""
    # The return stroke kicks the reactive fish into a glide at 0.8-0.9 m/s: it starts on
    # the side of the tank away from the turn, and the turn is read 1.5 s after the bend
    # began (the yaw rate is below 2 deg/s by then), before the glide meets a wall.
    sim = Simulator(seed=3, fish=[FishSetup(x=0.4, y=1.0 + 0.4 * side, yaw=0.0)])
    if cruise:
        swim(sim, TailBeat(frequency=1.5), cruise)
    sim.set_tail_targets('aifi', [0.0, 0.0, 0.0])
    sim.advance(0.5)  # tail straight: the same start whatever the beat's phase was
    yaws = [sim.ground_truth().yaw]
    for tick in range(75):
        shape = (0.5, 0.8, 1.0) if tick < 20 else (-0.3, -0.3, -0.3) if tick < 35 else (0, 0, 0)
        sim.set_tail_targets('aifi', [side * a for a in shape])
        sim.step(CONTROL_STEPS)
        yaws.append(sim.ground_truth().yaw)
    turn = math.degrees(heading_change(yaws))
    # Measured (reactive): 41.7 deg from rest, 62-64 deg after cruising; the head turns
    # furthest (54 deg, 75-76 deg) early in the return stroke, which takes back about 12.
    assert -side * turn >= 35.0, turn
    assert -side * turn < 90.0, turn
    assert sim.bumps() == 0


def test_filling_the_pump_sinks_and_emptying_it_rises():
    sim = Simulator(seed=3)
    start = sim.ground_truth().depth
    sim.set_buoyancy('aifi', 1.0)
    sim.advance(5.0)
    sunk = sim.ground_truth().depth
    assert sunk >= start + 0.1, (start, sunk)
    sim.set_buoyancy('aifi', -1.0)
    sim.advance(8.0)
    risen = sim.ground_truth().depth
    assert risen <= sunk - 0.1, (sunk, risen)
    # Neutral: the depth holds still once the sinking speed has died out.
    sim.set_buoyancy('aifi', 0.0)
    sim.advance(6.0)
    before = sim.ground_truth().depth
    sim.advance(2.0)
    assert abs(sim.ground_truth().depth - before) < 0.01


def test_centre_of_gravity_pitches_the_fish_and_swimming_nose_down_dives():
    sim = Simulator(seed=3, fish=[FishSetup(x=0.4, y=1.0, yaw=0.0, depth=0.3)])
    sim.set_cog('aifi', 1.0)
    trace = swim(sim, TailBeat(frequency=1.5), 8.0)
    assert trace[-1].pitch > math.radians(15)
    assert trace[-1].depth > 0.3 + 0.1


def test_ir_reads_the_wall_distance_and_max_range_when_nothing_is_near():
    noise = SensorConfig().ir_noise
    head = FishConfig()
    shoulder = head.head_width / 2
    # Facing +x along the y = 0 wall, right shoulder 0.25 m from it.
    sim = Simulator(seed=3, fish=[FishSetup(x=1.5, y=0.25 + shoulder, yaw=0.0)])
    samples = []
    for _ in range(20):
        sim.step(10)  # one IR period
        samples.append(sim.latest('aifi', 'ir_right').range)
    assert all(abs(r - 0.25) < 4 * noise for r in samples), samples
    assert sum(samples) / len(samples) == pytest.approx(0.25, abs=2 * noise)
    # Nothing within 0.40 m ahead or to the left, the bottom 0.4 m below the belly: max range.
    for kind in ('ir_front', 'ir_left', 'ir_down'):
        assert sim.latest('aifi', kind).range == SensorConfig().ir_max_range, kind


def test_ir_sees_an_obstacle_and_another_fish():
    tank = tank_from_dict({'static_obstacles': [{'shape': 'circle', 'x': 1.9, 'y': 1.0,
                                                 'radius': 0.05}]})
    nose = FishConfig().head_length / 2
    sim = Simulator(tank=tank, seed=3, fish=[
        FishSetup('aifi', x=1.9 - 0.05 - 0.2 - nose, y=1.0, yaw=0.0),   # post 0.2 m ahead
        FishSetup('other', x=1.6, y=1.0 + 0.06 + 0.15 + 0.06, yaw=0.0)])  # 0.15 m to the left
    sim.step(10)
    assert sim.latest('aifi', 'ir_front').range == pytest.approx(0.2, abs=0.03)
    assert sim.latest('aifi', 'ir_left').range < 0.25
    assert sim.latest('other', 'ir_right').range < 0.25


def test_the_front_ir_cone_misses_a_post_in_the_heads_path_that_a_wider_cone_sees():
    """The blind spot the tank matrix's posts fall into (docs/results.md): the 20 deg cone
    from the nose is narrower than the head within 0.34 m, so a post whose edge lies inside
    the head's half-width of its path, off the cone, is seen by no IR until struck."""
    import dataclasses
    post_x, post_y, radius = 1.9, 1.3, 0.08
    tank = tank_from_dict({'static_obstacles': [{'shape': 'circle', 'x': post_x, 'y': post_y,
                                                 'radius': radius}]})
    head = FishConfig()
    x = post_x - radius - 0.045         # the post's edge 1.5 cm inside the head's half-width
    assert post_x - x < radius + head.head_width / 2   # on course to strike it
    nose = head.head_length / 2
    gap = 0.15                          # from the nose to the post, along the path
    y = post_y - radius - gap - nose

    def front(field_of_view):
        sensors = dataclasses.replace(SensorConfig(), ir_field_of_view=field_of_view)
        sim = Simulator(tank=tank, seed=3, sensor_config=sensors,
                        fish=[FishSetup(x=x, y=y, yaw=math.pi / 2)])
        sim.step(10)
        return sim.latest('aifi', 'ir_front').range

    assert front(SensorConfig().ir_field_of_view) == SensorConfig().ir_max_range
    assert front(0.9) < 0.3


def test_pressure_follows_depth():
    sim = Simulator(seed=3)
    sim.set_buoyancy('aifi', 1.0)
    noise = SensorConfig().pressure_noise
    for _ in range(30):
        sim.step(20)  # one pressure period
        reading = sim.latest('aifi', 'pressure').pressure
        expected = ATMOSPHERE_PA + 1000.0 * GRAVITY * sim.ground_truth().depth
        assert abs(reading - expected) < 5 * noise
    assert sim.ground_truth().depth > 0.6


def test_same_seed_same_run_and_seed_changes_the_noise():
    def run(seed):
        sim = Simulator(seed=seed)
        trace = swim(sim, TailBeat(frequency=1.5, bias=0.1), 3.0)
        return [(g.x, g.y, g.yaw) for g in trace], sim.latest('aifi', 'imu').yaw

    first, second, other = run(5), run(5), run(6)
    assert first == second
    assert first[0] == other[0]  # noise does not move the fish ...
    assert first[1] != other[1]  # ... it changes what the sensors say


def test_reset_restores_the_start_exactly():
    sim = Simulator(seed=2)
    start = sim.ground_truth()
    trace = swim(sim, TailBeat(), 2.0)
    sim.reset()
    assert sim.ground_truth() == start
    assert swim(sim, TailBeat(), 2.0) == trace


def test_bad_commands_change_nothing_and_limits_clamp():
    sim = Simulator(seed=1)
    fish = sim.fish()
    sim.set_tail_targets('aifi', [0.1, 0.2, 0.3])
    for bad in ([math.nan, 0, 0], [0.0, math.inf, 0.0], [0.1, 0.2], [0, 0, 0, 0]):
        with pytest.raises(ValueError):
            sim.set_tail_targets('aifi', bad)
        assert fish.joint_targets == [0.1, 0.2, 0.3]
    limit = sim.fish_config.joint_limit
    assert sim.set_tail_targets('aifi', [5.0, -5.0, 0.0]) == [limit, -limit, 0.0]
    with pytest.raises(ValueError):
        sim.set_buoyancy('aifi', math.nan)
    assert sim.set_buoyancy('aifi', 7.0) == 1.0
    assert sim.set_cog('aifi', -3.0) == -1.0
    sim.advance(1.0)
    assert max(abs(a) for a in fish.joint_angles()) <= limit + 0.02


def test_bumping_a_wall_is_counted():
    sim = Simulator(seed=1, fish=[FishSetup(x=2.6, y=1.0, yaw=0.0)])
    swim(sim, TailBeat(frequency=2.0), 5.0)
    assert sim.bumps() >= 1
    assert sim.ground_truth().x < 3.0
    kinds = sim.bump_kinds()
    assert kinds['wall'] == sim.bumps() and kinds['obstacle'] == kinds['fish'] == 0


def test_bumps_are_counted_by_what_was_struck():
    tank = tank_from_dict({'static_obstacles': [{'shape': 'circle', 'x': 1.9, 'y': 0.5,
                                                 'radius': 0.1}]})
    # one fish swims into a post, another into a third fish's flank
    sim = Simulator(tank=tank, seed=1, fish=[
        FishSetup('post', x=1.4, y=0.5, yaw=0.0), FishSetup('rammer', x=1.0, y=1.4, yaw=0.0),
        FishSetup('flank', x=1.85, y=1.6, yaw=-math.pi / 2)])
    beat = TailBeat(frequency=2.0)
    end = sim.time + 6.0
    while sim.time < end:
        targets = beat.angles(sim.time)
        for name in ('post', 'rammer'):
            sim.set_tail_targets(name, targets)
        sim.advance(0.02)
    assert sim.bump_kinds('post')['obstacle'] >= 1 and sim.bump_kinds('post')['fish'] == 0
    assert sim.bump_kinds('rammer')['fish'] >= 1
    assert sim.bump_kinds('flank')['fish'] >= 1 and sim.bump_kinds('flank')['obstacle'] == 0
    for name in ('post', 'rammer', 'flank'):
        assert sum(sim.bump_kinds(name).values()) == sim.bumps(name)
    # who struck whom, with what: the rammer's head, into the flank fish's rigid links
    rammed = sim.fish_contacts('rammer')
    assert rammed and all(c.other == 'flank' for c in rammed)
    assert rammed[0].part == 0 and rammed[0].other_part in (0, 1, 2)
    felt = sim.fish_contacts('flank')
    assert [(c.time, c.other) for c in felt] == [(c.time, 'rammer') for c in rammed
                                                  if c.other_part != 3]
    assert sim.fish_contacts('post') == []


def test_a_bump_with_a_fish_records_who_had_seen_whom_on_the_irs():
    """Ground truth for scoring: a fish swimming up behind another that drifts sees its
    tail on the front IR all the way in; the one ahead looks ahead and to
    its sides and never sees it. Head-on, each sees the other from 0.4 m away."""
    def run(setups, swimmers, seconds=6.0):
        sim = Simulator(tank=tank_from_dict({}), seed=1, fish=setups)
        beat = TailBeat(frequency=2.0)
        end = sim.time + seconds
        while sim.time < end and not sim.fish_contacts(swimmers[0]):
            for name in swimmers:
                sim.set_tail_targets(name, beat.angles(sim.time))
            sim.advance(0.02)
        return sim
    sim = run([FishSetup('follower', x=0.6, y=1.0, yaw=0.0),
               FishSetup('ahead', x=1.7, y=1.0, yaw=0.0)], ['follower'])
    struck = sim.fish_contacts('follower')
    assert struck, 'the follower never reached the fish ahead'
    assert struck[0].other == 'ahead'
    # first seen at the IR's range, well before the touch (the follower starts from rest)
    assert struck[0].saw_other_s is not None and struck[0].saw_other_s > 0.5
    assert struck[0].seen_by_other_s is None
    sim = run([FishSetup('east', x=0.9, y=1.0, yaw=0.0),
               FishSetup('west', x=2.1, y=1.0, yaw=math.pi)], ['east', 'west'])
    met = sim.fish_contacts('east')
    assert met and met[0].other == 'west'
    # closing at twice the cruise speed from 0.4 m: seen half a second or so before
    assert 0.3 < met[0].saw_other_s < 2.0 and 0.3 < met[0].seen_by_other_s < 2.0


def test_fish_at_depths_apart_pass_over_one_another_unseen():
    """The fish are 0.2 m tall: two swimming head-on along one line, one at 0.25 m and the
    other at 0.75 m, pass over one another without a touch, and neither IR reads the other
    (the beam is a line at the fish's own depth). The same run at one depth meets head-on
    (the test above)."""
    sim = Simulator(tank=tank_from_dict({}), seed=1, fish=[
        FishSetup('east', x=0.9, y=1.0, yaw=0.0, depth=0.25),
        FishSetup('west', x=2.1, y=1.0, yaw=math.pi, depth=0.75)])
    beat = TailBeat(frequency=2.0)
    # until they are past one another, short of the far walls
    while sim.time < 6.0 and sim.ground_truth('east').x < 2.3:
        for name in ('east', 'west'):
            sim.set_tail_targets(name, beat.angles(sim.time))
        sim.advance(0.02)
    assert sim.fish_contacts('east') == [] and sim.fish_contacts('west') == []
    assert sim.bumps('east') == 0 and sim.bumps('west') == 0
    assert sim.ground_truth('east').x > 2.1 and sim.ground_truth('west').x < 0.9, \
        'the two fish did not swim past one another'
    assert sim.entry('east').sensors.first_saw('west', sim.time) is None
    assert sim.entry('west').sensors.first_saw('east', sim.time) is None


def test_a_fish_sinking_onto_another_bumps_it_when_their_outlines_meet_in_depth():
    """One fish lies across another 0.4 m above it, overlapping in plan (apart in depth:
    no contact) and sinks. The bump comes when the two heads' heights (0.20 m each) first
    overlap, once; a begin that rejected the pair would have let it sink through unfelt
    until the two parted in plan."""
    sim = Simulator(tank=tank_from_dict({}), seed=1, fish=[
        FishSetup('below', x=1.5, y=1.0, yaw=0.0, depth=0.6),
        FishSetup('above', x=1.5, y=1.03, yaw=math.pi / 2, depth=0.2)])
    sim.set_buoyancy('above', 1.0)
    reach = FishConfig().head_height
    gaps = []
    while sim.time < 8.0 and not sim.fish_contacts('above'):
        sim.advance(0.01)
        gaps.append(sim.ground_truth('below').depth - sim.ground_truth('above').depth)
    assert sim.fish_contacts('above'), 'the sinking fish never bumped the one below'
    assert gaps[0] > reach + 0.1 and reach - 0.02 < gaps[-1] <= reach
    first = sim.fish_contacts('above')[0]
    assert first.other == 'below' and first.part == 0 and first.other_part == 0
    assert [c.other for c in sim.fish_contacts('below')] == ['above']


@pytest.mark.parametrize('depth, reads', [(0.5, 0.04), (0.2, 0.2)])
def test_a_fish_across_the_beam_hides_what_is_behind_it_only_at_the_beams_depth(depth, reads):
    """A fish lying across the front IR's beam 0.04-0.16 m ahead, a post 0.2 m ahead: at the
    IR's depth (0.5 m) the IR reads the fish; 0.3 m above it, the beam passes under the
    fish to the post."""
    tank = tank_from_dict({'static_obstacles': [{'shape': 'circle', 'x': 1.9, 'y': 1.0,
                                                 'radius': 0.05}]})
    nose_x = 1.9 - 0.05 - 0.2
    sim = Simulator(tank=tank, seed=3, fish=[
        FishSetup('aifi', x=nose_x - FishConfig().head_length / 2, y=1.0, yaw=0.0),
        FishSetup('across', x=nose_x + 0.1, y=1.0 + 0.05, yaw=-math.pi / 2, depth=depth)])
    sim.step(10)
    assert sim.latest('aifi', 'ir_front').range == pytest.approx(reads, abs=0.03)


def test_moving_obstacle_follows_its_waypoints_and_current_drifts_the_fish():
    tank = tank_from_dict({'current': [0.05, 0.0], 'moving_obstacles': [
        {'radius': 0.08, 'speed': 0.2, 'waypoints': [[0.5, 0.5], [2.5, 0.5]]}]})
    sim = Simulator(tank=tank, seed=1)
    start = sim.ground_truth()
    sim.advance(5.0)
    body = sim.movers[0][0]
    assert body.position.x == pytest.approx(1.5, abs=0.05)
    # A passive fish drifts downstream (slowly: quadratic drag is weak at low speed).
    sim.advance(15.0)
    end = sim.ground_truth()
    assert end.x - start.x > 0.1
    assert abs(end.y - start.y) < 0.02
    assert 0.0 < end.vx < 0.05


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match='joint_limit'):
        Simulator(fish_config=FishConfig(joint_limit=3.0))
    with pytest.raises(ValueError, match='ir_noise'):
        Simulator(sensor_config=SensorConfig(ir_noise=math.nan))
    with pytest.raises(ValueError, match='outside the tank'):
        Simulator(tank=Tank(), fish=[FishSetup(x=5.0)])


def test_each_sensor_samples_at_its_own_rate():
    sim = Simulator(seed=1)
    sim.drain('aifi')
    sim.advance(2.0)
    counts = {}
    for kind, reading in sim.drain('aifi'):
        counts[kind] = counts.get(kind, 0) + 1
    rates = SensorConfig()
    assert counts == {'ir_front': 2 * rates.ir_rate, 'ir_left': 2 * rates.ir_rate,
                      'ir_right': 2 * rates.ir_rate, 'ir_down': 2 * rates.ir_rate,
                      'imu': 2 * rates.imu_rate, 'pressure': 2 * rates.pressure_rate,
                      'joint_states': 2 * rates.joint_states_rate,
                      'battery': 2 * rates.battery_rate,
                      'ground_truth': 2 * rates.ground_truth_rate}
