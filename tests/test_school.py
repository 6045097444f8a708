"""Several fish in one tank (``aifi evaluate --fish N``): who met whom, and how."""

import math
from types import SimpleNamespace

import pytest

from aifi_sim.tank import MATRIX_DIR
from aifi_sim.contacts import FishContact
from aifi_learning.experiments.scoring.school import (CONTACT_KINDS, SchoolFish, SchoolRun,
                                                      contact_kind, first_bump_spread,
                                                      run_school)
from aifi_learning.launch.levels import level_gap, school_levels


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


def test_each_bump_is_counted_by_how_many_of_the_two_had_seen_the_other_coming():
    # aifi0's record of each bump: how long before it aifi0 first saw aifi1, and aifi1 aifi0
    a = SchoolFish('aifi0', None, {}, None, [], [
        FishContact(2.0, 'aifi1', 0, 2, 1.5, 0.6),     # both, in time
        FishContact(5.0, 'aifi1', 0, 0, 1.5, 0.1),     # aifi1 only as they touched
        FishContact(7.0, 'aifi1', 0, 1, None, None),   # neither in the 2 s before
        FishContact(9.0, 'aifi1', 1, 3, 0.8, None)])   # on its fin: in aifi0's record only
    b = SchoolFish('aifi1', None, {}, None, [], [
        FishContact(2.0, 'aifi0', 2, 0, 0.6, 1.5), FishContact(5.0, 'aifi0', 0, 0, 0.1, 1.5),
        FishContact(7.0, 'aifi0', 1, 0, None, None)])
    run = SchoolRun('t', 10.0, [a, b], 0.0)
    assert run.contact_sight() == {'both': 1, 'one': 2, 'neither': 1}
    assert run.contact_sight(warning=0.05) == {'both': 2, 'one': 1, 'neither': 1}
    assert run.contact_sight(warning=1.0) == {'both': 0, 'one': 2, 'neither': 2}
    assert sum(run.contact_sight().values()) == run.fish_bumps


def test_each_fish_to_fish_bump_counts_what_each_of_its_two_fish_was_doing():
    following = [(0.0, 'follow_wall', 'cruise_straight', None)]
    turning = [(0.0, 'follow_wall', 'cruise_straight', None),
               (4.0, 'avoid_obstacle', 'cruise_turn_left', 'corner turn')]
    a = SchoolFish('aifi0', None, {}, None, [], [FishContact(2.0, 'aifi1', 0, 2),
                                                 FishContact(5.0, 'aifi1', 0, 0)],
                   decisions=following)
    b = SchoolFish('aifi1', None, {}, None, [], [FishContact(2.0, 'aifi0', 2, 0),
                                                 FishContact(5.0, 'aifi0', 0, 0)],
                   decisions=turning)
    assert SchoolRun('t', 10.0, [a, b], 0.0).contact_phases() == {
        'following the wall': 3, 'corner turn': 1}
    b.decisions = None            # through the graph: not known
    assert SchoolRun('t', 10.0, [a, b], 0.0).contact_phases() is None


def test_the_first_fish_bump_is_the_earliest_in_either_record_and_none_without_one():
    a = SchoolFish('aifi0', None, {}, None, [], [FishContact(7.0, 'aifi1', 0, 2)])
    b = SchoolFish('aifi1', None, {}, None, [], [FishContact(7.0, 'aifi0', 2, 0),
                                                 FishContact(4.5, 'aifi0', 0, 3)])
    assert SchoolRun('t', 10.0, [a, b], 0.0).first_fish_bump() == 4.5
    clean = [SchoolFish(n, None, {}, None, [], []) for n in ('aifi0', 'aifi1')]
    assert SchoolRun('t', 10.0, clean, 0.0).first_fish_bump() is None


def test_first_bump_spread_is_the_earliest_and_when_half_the_runs_had_had_one():
    assert first_bump_spread([None, 120.0, 80.0]) == (80.0, 120.0)
    assert first_bump_spread([90.0, 30.0, 60.0, 200.0]) == (30.0, 60.0)     # 2 of 4 by 60 s
    assert first_bump_spread([None, None, 80.0]) == (80.0, None)            # 1 of 3: not half
    assert first_bump_spread([None, None]) == (None, None)
    assert first_bump_spread([]) == (None, None)


def test_closest_heads_is_the_nearest_two_heads_came_at_one_stamp():
    def track(points):
        return [SimpleNamespace(stamp=t, x=x, y=y, yaw=0.0) for t, x, y in points]
    # aifi1 passes where aifi0 was a second before, and is 0.5 m from it at any one stamp;
    # aifi2 comes within 0.3 m of aifi1 at t = 1.
    a = SchoolFish('aifi0', None, {}, None, track([(0.0, 0.0, 0.0), (1.0, 1.0, 0.0)]))
    b = SchoolFish('aifi1', None, {}, None, track([(0.0, 0.5, 0.0), (1.0, 1.5, 0.0)]))
    c = SchoolFish('aifi2', None, {}, None, track([(0.0, 3.0, 0.0), (1.0, 1.5, 0.3)]))
    assert SchoolRun('t', 1.0, [a, b], 0.0).closest_heads() == pytest.approx(0.5)
    assert SchoolRun('t', 1.0, [a, b, c], 0.0).closest_heads() == pytest.approx(0.3)
    assert SchoolRun('t', 1.0, [a], 0.0).closest_heads() is None


def test_the_in_process_school_scores_every_contact_and_repeats_itself():
    tank = str(MATRIX_DIR / 'small.yaml')
    first = run_school(tank, count=3, duration=40.0, seed=3)
    assert [f.name for f in first.fish] == ['aifi0', 'aifi1', 'aifi2']
    assert all(len(f.track) > 900 for f in first.fish)   # the camera at 25 Hz for 40 s
    kinds = first.contact_kinds()
    assert set(kinds) == set(CONTACT_KINDS) and sum(kinds.values()) == first.fish_bumps
    assert sum(first.contact_sight().values()) == first.fish_bumps
    felt = sum(f.bump_kinds['fish'] for f in first.fish)
    assert (felt + 1) // 2 <= first.fish_bumps <= felt
    again = run_school(tank, count=3, duration=40.0, seed=3)
    assert [f.bump_kinds for f in again.fish] == [f.bump_kinds for f in first.fish]
    assert again.contacts() == first.contacts()


@pytest.mark.ros
def test_a_schools_behaviour_settings_reach_every_fish_on_both_paths(ros_domain_id):
    """``behaviour`` (``aifi evaluate --fish N --behaviour``) sets every fish's behaviour_node
    in-process and through the graph alike: a shorter reflex distance changes the school
    the same way on both."""
    from aifi_learning.ros_clients.graph_runs import school_via_ros
    tank_file = str(MATRIX_DIR / 'small.yaml')
    nearer = {'avoid_obstacle.reflex_distance': 0.2}
    default = run_school(tank_file, count=2, duration=20.0, seed=3)
    in_process = run_school(tank_file, count=2, duration=20.0, seed=3, behaviour=nearer)
    graph = run_school(tank_file, count=2, duration=20.0, seed=3, behaviour=nearer,
                       graph_school=school_via_ros, domain_id=ros_domain_id)
    assert any(max(abs(a.x - b.x) + abs(a.y - b.y) for a, b in zip(d.track, t.track)) > 0.01
               for d, t in zip(default.fish, in_process.fish))
    for ours, theirs in zip(graph.fish, in_process.fish):
        assert max(max(abs(a.x - b.x), abs(a.y - b.y))
                   for a, b in zip(ours.track, theirs.track)) < 1e-9
    with pytest.raises(ValueError, match='reflex_distance'):
        run_school(tank_file, count=2, duration=1.0, behaviour={
            'avoid_obstacle.reflex_distance': 2.0})


@pytest.mark.ros
@pytest.mark.parametrize('tank, levels', [('small', False), ('current_diagonal', False),
                                          ('small', True)])
def test_the_school_through_the_graph_is_the_in_process_school(ros_domain_id, tank, levels):
    """The graph swims the in-process school: every fish's camera track to 1e-9 m, the same
    bumps and the same fish-to-fish contacts. It parted in two ways. Started running, the
    graph's planners first decided at t = 1 s (in the small tank the third fish's track
    parted at 0.12 s); it now starts as a border trip does (paused, reset, every planner's
    first decision at t = 0). And behaviour_node sent its patterns only when they changed
    (and once a second), where in-process the generator is commanded at every decision: a
    sharp turn still wanted when the last one ended starts again at the next decision in
    one and not in the other (current_diagonal, the first fish, at 21 s). On levels of
    their own the depths match too: each planner_node's task set-up has set its fish's
    level before the world is let go, as in-process before the first tick."""
    from aifi_learning.ros_clients.graph_runs import school_via_ros
    tank_file = str(MATRIX_DIR / f'{tank}.yaml')
    in_process = run_school(tank_file, count=3, duration=30.0, seed=3, levels=levels)
    graph = run_school(tank_file, count=3, duration=30.0, seed=3, graph_school=school_via_ros,
                       domain_id=ros_domain_id, levels=levels)
    assert [f.name for f in graph.fish] == [f.name for f in in_process.fish]
    for ours, theirs in zip(graph.fish, in_process.fish):
        assert [round(o.stamp, 6) for o in ours.track] == \
            [round(o.stamp, 6) for o in theirs.track]
        assert len(ours.track) == 750      # the camera at 25 Hz, from 0.04 s to 30 s
        assert max(max(abs(a.x - b.x), abs(a.y - b.y), abs(a.yaw - b.yaw), abs(a.depth - b.depth))
                   for a, b in zip(ours.track, theirs.track)) < 1e-9
        assert ours.bump_kinds == theirs.bump_kinds
        # every decision from the first one the graph takes, a period after the reset
        # (in-process the stack also decides at tick 0, before any reading: stop)
        assert theirs.decisions[0][:2] == (0.0, 'stop') and ours.decisions[0][0] == 0.1
        assert ours.decisions == theirs.decisions[1:] and len(ours.decisions) == 299
    assert graph.contacts() == in_process.contacts()
    assert graph.contact_phases() == in_process.contact_phases()
    assert graph.levels == in_process.levels
    if levels:
        assert len({round(f.track[-1].depth, 1) for f in graph.fish}) == 3   # three levels
    else:
        assert in_process.fish_bumps > 0 or tank != 'small'   # they met: contacts compared


@pytest.mark.ros
@pytest.mark.parametrize('setting, changed, bad, every', [
    # a wider IR cone (aifi evaluate --fish N --sensor): it changes how the fish swim
    ('sensors', {'ir_field_of_view': 0.9}, {'ir_field_of_view': 2.0}, False),
    # swim_pattern_node's parameters (--swim-from: a learned sharp turn); a slower tail beat,
    # which every fish swims from its first second, shows them (a sharp turn shows only in
    # a run that makes one)
    ('swim_parameters', {'cruise.frequency': 0.6}, {'cruise.nope': 1.0}, True),
], ids=['sensors', 'swim_parameters'])
def test_a_schools_settings_reach_every_fish_alike_on_both_paths(ros_domain_id, setting,
                                                                 changed, bad, every):
    """``sensors`` reach the simulator and ``swim_parameters`` every fish's swim patterns,
    alike in-process and through the graph; a bad one is refused by its name."""
    from aifi_learning.ros_clients.graph_runs import school_via_ros
    tank_file = str(MATRIX_DIR / 'small.yaml')
    default = run_school(tank_file, count=2, duration=15.0, seed=3)
    in_process = run_school(tank_file, count=2, duration=15.0, seed=3, **{setting: changed})
    graph = run_school(tank_file, count=2, duration=15.0, seed=3, **{setting: changed},
                       graph_school=school_via_ros, domain_id=ros_domain_id)
    moved = [max(abs(a.x - b.x) + abs(a.y - b.y) for a, b in zip(d.track, c.track)) > 0.01
             for d, c in zip(default.fish, in_process.fish)]
    assert all(moved) if every else any(moved)
    for ours, theirs in zip(graph.fish, in_process.fish):
        assert max(max(abs(a.x - b.x), abs(a.y - b.y))
                   for a, b in zip(ours.track, theirs.track)) < 1e-9
    with pytest.raises(ValueError, match=next(iter(bad)).replace('.', r'\.')):
        run_school(tank_file, count=2, duration=1.0, **{setting: bad})


def _camera(points):
    return [SimpleNamespace(stamp=i * 0.04, x=x, y=y, depth=d, yaw=0.0)
            for i, (x, y, d) in enumerate(points)]


def test_meetings_count_each_time_two_heads_came_within_a_body_length_and_the_depth_then():
    # b swims past a twice, 0.3 m below it the first time and 0.25 m the second; c never near
    a = _camera([(0.0, 0.0, 0.5)] * 6)
    b = _camera([(2.0, 0.0, 0.8), (0.3, 0.0, 0.8), (2.0, 0.0, 0.8),
                 (0.4, 0.1, 0.75), (0.1, 0.0, 0.9), (2.0, 0.0, 0.75)])
    c = _camera([(5.0, 5.0, 0.5)] * 6)
    fish = [SchoolFish(name=n, start=(), bump_kinds={}, lap_s=None, track=t)
            for n, t in (('a', a), ('b', b), ('c', c))]
    run = SchoolRun(tank='t.yaml', duration=0.2, fish=fish, wall_s=0.0)
    count, closest = run.meetings()
    assert count == 2 and closest == pytest.approx(0.25)
    apart = SchoolRun(tank='t.yaml', duration=0.2, fish=[fish[0], fish[2]], wall_s=0.0)
    assert apart.meetings() == (0, None)


def test_school_levels_lie_a_fish_height_and_both_dead_bands_apart_within_the_tank():
    from aifi_behaviours.params import KeepLevelParams
    from aifi_msgs_py.coordination import DESIRED_DEPTH_RANGE
    from aifi_sim.config import FishConfig
    from aifi_sim.tank import load_tank
    fish, band = FishConfig(), KeepLevelParams().tolerance
    tallest = max(fish.head_height, *fish.link_heights)
    assert level_gap() == pytest.approx(tallest + 2 * band)
    tank = load_tank(str(MATRIX_DIR / 'small.yaml'))
    for count in (2, 3):
        levels = school_levels(tank, count)
        assert len(levels) == count and levels == sorted(levels)
        assert all(b - a >= level_gap() - 1e-9 for a, b in zip(levels, levels[1:]))
        assert levels[0] - tallest / 2 >= band - 1e-9        # clear of the surface
        assert levels[-1] + tallest / 2 <= tank.depth - band + 1e-9   # and of the floor
        assert all(DESIRED_DEPTH_RANGE[0] <= d <= DESIRED_DEPTH_RANGE[1] for d in levels)
    with pytest.raises(ValueError, match=r'4 fish need levels 0\.30 m apart.*holds 3'):
        school_levels(tank, 4)
    with pytest.raises(ValueError, match=r'3 fish .* 0\.6 m deep, holds 2'):
        school_levels(SimpleNamespace(depth=0.6), 3)


def test_on_levels_of_their_own_fish_that_meet_in_plan_pass_over_one_another():
    """In the small tank three fish at one depth bump within seconds; on their levels they
    meet in plan as often and pass over one another, each holding its level."""
    tank = str(MATRIX_DIR / 'small.yaml')
    one_depth = run_school(tank, count=3, duration=60.0, seed=3)
    levelled = run_school(tank, count=3, duration=60.0, seed=3, levels=True)
    assert one_depth.fish_bumps > 0 and one_depth.levels is None
    assert levelled.levels == school_levels(SimpleNamespace(depth=1.0), 3)
    assert levelled.fish_bumps == 0
    met, closest_in_depth = levelled.meetings()
    assert met >= 3
    from aifi_behaviours.params import KeepLevelParams
    from aifi_sim.config import FishConfig
    fish, band = FishConfig(), KeepLevelParams().tolerance
    assert closest_in_depth > max(fish.head_height, *fish.link_heights)   # no shapes overlap
    for f, level in zip(levelled.fish, levelled.levels):
        assert f.start[3] == level
        # the dead band, and the pump's lag past it now and then
        assert max(abs(o.depth - level) for o in f.track) < 2 * band


def test_a_school_needs_two_fish():
    with pytest.raises(ValueError, match='at least 2'):
        run_school(str(MATRIX_DIR / 'small.yaml'), count=1)


def test_the_docs_school_tables_show_who_had_seen_whom_and_say_so_for_older_results():
    from aifi_learning.reporting import task_blocks
    tank = {'runs': 2, 'with_bumps': 1, 'fish_bumps': 3, 'first_bumps_s': [None, 81.4],
            'contact_kinds': {'from behind': 1, 'head-on': 0, 'side': 2},
            'contact_sight': {'both': 2, 'one': 1, 'neither': 0}}
    data = {'fish_bumps': 3, 'via': 'in-process', 'seeds': [1, 2], 'sensors': {},
            'sight_warning_s': 0.5, 'per_tank': {'small': tank}, 'provenance': {}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': data, 'provenance': {}})
    assert '| small | 2 | 1 | 50% (9%–91%) | 81 s / 81 s | 3 | 1 / 0 / 2 | 2 / 1 / 0 | — |' in lines
    met = {**data, 'levels': [[0.15, 0.5, 0.85]],
           'per_tank': {'small': {**tank, 'meetings': 7, 'closest_in_depth_m': 0.2912},
                        'large': {**tank, 'meetings': 0, 'closest_in_depth_m': None}}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': met, 'provenance': {}})
    assert '| small | 2 | 1 | 50% (9%–91%) | 81 s / 81 s | 3 | 1 / 0 / 2 | 2 / 1 / 0 | 7 (0.29 m) |' in lines
    assert '| large | 2 | 1 | 50% (9%–91%) | 81 s / 81 s | 3 | 1 / 0 / 2 | 2 / 1 / 0 | 0 |' in lines
    clean = {**met, 'per_tank': {'large': {**tank, 'runs': 8, 'with_bumps': 0}}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': clean, 'provenance': {}})
    assert any(line.startswith('| large | 8 | 0 | 100% (68%–100%) |') for line in lines)
    assert any(line.endswith('Each fish on a depth level of its own (`--levels`): 0.15, 0.50 '
                             'and 0.85 m.') for line in lines)
    none = {**met, 'fish_bumps': 0, 'per_tank': {'small': {
        **met['per_tank']['small'], 'fish_bumps': 0,
        'contact_sight': {'both': 0, 'one': 0, 'neither': 0}}}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': none, 'provenance': {}})
    assert any(line.startswith('0 fish-to-fish bumps') for line in lines)
    assert not any('Of them' in line for line in lines)
    before = {**data, 'per_tank': {'small': {k: v for k, v in tank.items()
                                             if k != 'first_bumps_s'}}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': before, 'provenance': {}})
    assert '| small | 2 | 1 | 50% (9%–91%) | — | 3 | 1 / 0 / 2 | 2 / 1 / 0 | — |' in lines
    assert not any('depth level' in line for line in lines)
    assert any('Of them, 2 came after both fish had seen the other coming (on an IR at least '
               '0.5 s before), 1 after one had, and 0 after neither had.' in line
               for line in lines)
    older = {**data, 'per_tank': {'small': {k: v for k, v in tank.items()
                                            if k != 'contact_sight'}}}
    lines = task_blocks.block_school_seeds({'school_seeds.json': older, 'provenance': {}})
    assert '| small | 2 | 1 | 50% (9%–91%) | 81 s / 81 s | 3 | 1 / 0 / 2 | — | — |' in lines
    assert not any('Of them' in line for line in lines)
    unsaid = {k: v for k, v in data.items() if k != 'sight_warning_s'}   # how early: unknown
    lines = task_blocks.block_school_seeds({'school_seeds.json': unsaid, 'provenance': {}})
    assert not any('Of them' in line for line in lines)


def test_the_docs_per_run_school_table_says_when_the_first_fish_bump_came():
    from aifi_learning.reporting import task_blocks
    fish = [{'bump_kinds': {'wall': 0, 'obstacle': 0}, 'lap_s': 30.0}] * 2
    run = {'tank': 'small.yaml', 'duration': 300.0, 'fish_bumps': 2, 'fish': fish,
           'contact_kinds': {'from behind': 0, 'head-on': 2, 'side': 0},
           'contact_sight': {'both': 2, 'one': 0, 'neither': 0}, 'closest_heads_m': 0.1}
    runs = [{**run, 'first_fish_bump_s': 42.4},
            {**run, 'tank': 'large.yaml', 'fish_bumps': 0, 'first_fish_bump_s': None},
            {**run, 'tank': 'posts.yaml'}]                      # written before it was scored
    lines = task_blocks.block_school({'school.json': {'runs': runs}, 'provenance': {}})
    firsts = {line.split(' | ')[0].strip('| '): line.split(' | ')[4]
              for line in lines if line.startswith('| ') and 'yaml' not in line
              and not line.startswith('| tank') and not line.startswith('|---')}
    assert firsts == {'small': '42 s', 'large': 'none', 'posts': '—'}
    assert not any('depth level' in line for line in lines)
    levelled = [{**run, 'fish_bumps': 0, 'first_fish_bump_s': None, 'meetings': 4,
                 'closest_in_depth_m': 0.3, 'levels': [0.15, 0.85]}]
    lines = task_blocks.block_school_levels({'school_levels.json': {'runs': levelled},
                                             'provenance': {}})
    row = next(line for line in lines if line.startswith('| small'))
    assert row.split(' | ')[8] == '4 (0.30 m)'
    assert 'Each fish on a depth level of its own (`--levels`): 0.15 and 0.85 m.' in lines
