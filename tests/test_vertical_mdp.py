"""The vertical MDP (issue 14 item 2): its events, reward and planner, and Q-learning of the
submerged-obstacle task in-process (``aifi learn-vertical``'s core) and through the graph
(planner_node's ``vertical.mode``)."""

import math

import pytest

from aifi_cognitive.events import N_VERTICAL_SITUATIONS, VerticalEventConfig
from aifi_cognitive.mdp import (N_VERTICAL_STATES, VERTICAL_STATE_NAMES, VerticalAction,
                                vertical_reward, vertical_state)
from aifi_cognitive.q_learning import QLearner, load_q_table
from aifi_cognitive.vertical import VerticalEvents, VerticalPlanner

RISE, HOLD, SINK = VerticalAction
ATMOSPHERE = 101325.0


def pressure_at(depth):
    return ATMOSPHERE + 1000.0 * 9.81 * depth


@pytest.mark.parametrize('action, situation, struck, reward', [
    (HOLD, 1, False, 1.0), (RISE, 1, False, 1.0), (SINK, 1, False, 1.0),   # at the depth
    (RISE, 4, False, 1.0),     # risen over something below: the task too
    (SINK, 4, False, 0.0),     # sunk toward the bottom: not clearing it
    (HOLD, 5, False, 0.0),     # at the depth, something close below
    (RISE, 0, False, 0.0), (HOLD, 2, False, 0.0),
    (RISE, 1, True, -3.0), (RISE, 4, True, -3.0),   # a strike overrides everything
])
def test_vertical_reward(action, situation, struck, reward):
    assert vertical_reward(int(action), situation, struck) == reward


def test_vertical_reward_refuses_what_is_not_an_action_a_situation_or_a_bool():
    with pytest.raises(ValueError, match='action'):
        vertical_reward(3, 1, False)
    with pytest.raises(ValueError, match='situation'):
        vertical_reward(RISE, N_VERTICAL_SITUATIONS, False)
    with pytest.raises(ValueError, match='struck'):
        vertical_reward(RISE, 1, 1)


def test_the_vertical_state_is_the_situation_and_the_previous_action():
    # eighteen states, each named by its two parts, each pair its own state
    assert N_VERTICAL_STATES == len(VERTICAL_STATE_NAMES) == 6 * 3
    states = {vertical_state(s, a) for s in range(N_VERTICAL_SITUATIONS) for a in VerticalAction}
    assert states == set(range(N_VERTICAL_STATES))
    assert VERTICAL_STATE_NAMES[vertical_state(5, RISE)] == 'near_bottom_at_depth_after_RISE'
    assert VERTICAL_STATE_NAMES[vertical_state(0, SINK)] == 'mid_water_off_depth_after_SINK'
    for bad in ((6, HOLD), (-1, HOLD), (1, 3), (1, True), (1.0, HOLD)):
        with pytest.raises(ValueError, match='situation|previous'):
            vertical_state(*bad)


def test_vertical_events_from_pressure_and_down_ir_and_the_strikes():
    events = VerticalEvents(VerticalEventConfig(desired_depth=0.5))
    assert events.situation() == 1 and events.depth is None  # nothing heard: the start
    for _ in range(5):
        assert events.add_pressure(pressure_at(0.5))
    assert events.depth == pytest.approx(0.5)
    assert events.add_down(0.4) and events.situation() == 1   # nothing below in range
    assert events.add_down(0.12) and events.situation() == 5  # a step 0.12 m below
    assert not events.struck()
    assert events.add_down(0.02) and events.struck()          # touching: a strike
    assert not events.struck()                                # read once
    assert events.add_accel(-20.0) and events.struck()        # an impact
    for bad in (math.nan, math.inf, None, 'x', 1e308, -1.0):   # (1e308: beyond full scale)
        assert not events.add_pressure(bad)
    assert not events.add_down(-0.1)
    assert not events.add_accel(-1e308) and not events.struck()   # a fault, not an impact
    assert events.rejected == 8 and events.depth == pytest.approx(0.5)


def test_the_planners_step_is_equation_6_15_and_its_set_point_the_action():
    learner = QLearner(N_VERTICAL_STATES, 3, alpha=0.5, gamma=0.9, epsilon=0.0, seed=0)
    at_depth, over_something = vertical_state(1, HOLD), vertical_state(5, HOLD)
    learner.q[at_depth] = [0.0, 2.0, 0.0]          # HOLD at the depth
    learner.q[over_something] = [1.0, 0.0, 0.0]    # RISE over something, after HOLD
    learner.q[vertical_state(4, RISE)] = [0.0, 0.0, 0.5]
    planner = VerticalPlanner(learner, VerticalEventConfig(desired_depth=0.5))
    for _ in range(5):
        planner.events.add_pressure(pressure_at(0.5))
    first = planner.decide()      # a trip's first decision: the previous action is HOLD
    assert (first.state, first.situation, first.action, first.reward, first.set_point) == \
        (at_depth, 1, HOLD, None, 0.5)
    planner.events.add_down(0.12)
    second = planner.decide()
    assert (second.state, second.action, second.reward) == (over_something, RISE, 0.0)
    assert second.set_point == pytest.approx(0.35)            # 0.5 - 0.15
    # Q(s, HOLD) <- Q + alpha (r + gamma max_a Q(s', a) - Q) = 2 + 0.5 (0 + 0.9 - 2)
    assert learner.q[at_depth, 1] == pytest.approx(1.45)
    # off the depth over something, after the RISE: another state, whose values choose
    for _ in range(5):
        planner.events.add_pressure(pressure_at(0.3))
    third = planner.decide()
    assert (third.state, third.situation, third.action) == (vertical_state(4, RISE), 4, SINK)
    assert third.reward == 1.0                                 # RISE arriving over it
    planner.end_trip()            # a new trip starts after HOLD again
    assert planner.previous_action is HOLD
    with pytest.raises(ValueError, match='18 x 3'):
        VerticalPlanner(QLearner(6, 3))


def test_q_learning_of_the_submerged_obstacle_task_in_process(tmp_path):
    from aifi_learning.experiments.training.vertical_learning import (VERTICAL_TABLE,
                                                                      VerticalLearningConfig,
                                                                      learn_vertical)
    # The command's 100 trips (aifi learn-vertical's default, the documented run). 40 were
    # too few on seed 0 (CHANGELOG, session 14), and 60 on session 28's behaviours.
    summary, trips, deployed, control = learn_vertical(
        VerticalLearningConfig(eval_trips=3), tmp_path)
    # keep-level alone (HOLD) strikes the ledge on each pass; the learned table passes it
    assert summary['hold_control']['mean_strikes'] >= 1.5
    assert summary['deployed']['mean_strikes'] < 0.5 * summary['hold_control']['mean_strikes']
    learner, meta = load_q_table(tmp_path / VERTICAL_TABLE, expect_shape=(N_VERTICAL_STATES, 3))
    _rises_where_it_met_most_below(learner)
    assert meta['trips'] == 100 and learner.updates == sum(len(t.rewards) for t in trips)


def _rises_where_it_met_most_below(learner):
    """Over something below, the table rises where it has learned most: in the near-bottom
    state it met most often, RISE worth strictly more than the rest (a table that never
    learned ties there, and a tie goes to RISE). The other near-bottom states are met
    rarely, and their greedy actions change from run to run: no finding."""
    near_bottom = [i for i, name in enumerate(VERTICAL_STATE_NAMES)
                   if name.startswith('near_bottom')]
    assert len(near_bottom) == 6
    most = max(near_bottom, key=lambda s: learner.visits[s].sum())
    others = [a for a in range(3) if a != int(RISE)]
    assert learner.q[most, int(RISE)] > max(learner.q[most, a] for a in others), \
        learner.q[near_bottom]



def _shipped_vertical_table():
    from importlib import resources
    return resources.files('aifi_cognitive') / 'data' / 'vertical_q_table.json'


def test_the_shipped_vertical_table_says_how_it_was_made_and_rises_over_what_is_below():
    learner, meta = load_q_table(_shipped_vertical_table(), expect_shape=(N_VERTICAL_STATES, 3))
    assert meta['command'] == 'aifi learn-vertical --trips 100 --seed 0'
    _rises_where_it_met_most_below(learner)


def _vertical_graph(graph, vertical_parameters):
    from importlib import resources
    from aifi_behaviours.behaviour_node import BehaviourNode
    from aifi_cognitive.planner_node import PlannerNode
    from swim_graph import SwimGraph
    fish = SwimGraph(graph, start=(0.5, 0.35, 0.0, 0.5), seed=3,
                     sim_parameters={'tank_file': 'submerged_step'})
    behaviour = graph.add(BehaviourNode, namespace='aifi',
                          parameters={'initial_behaviour': 'follow_wall'})
    level_table = resources.files('aifi_cognitive') / 'data' / 'border_q_table.json'
    planner = graph.add(PlannerNode, namespace='aifi', parameters={
        'mode': 'deploy', 'q_table': str(level_table), **vertical_parameters})
    return fish, behaviour, planner


def _run_over_the_step(ros_domain_id, vertical_parameters, seconds=14.0):
    from aifi_learning.launch.composed_graph import ComposedGraph
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, behaviour, planner = _vertical_graph(graph, vertical_parameters)
        fish.run_for(seconds)
        return (fish.sim.sim.bumps('aifi'), max(o.x for o in fish.odometry),
                list(planner.coordinator.changes),
                behaviour.arbiter.params['keep_level'].desired_depth)


@pytest.mark.ros
def test_the_deployed_vertical_mdp_lifts_the_fish_over_the_ledge_through_the_graph(
        ros_domain_id):
    from aifi_msgs_py.coordination import DESIRED_DEPTH
    # the control: keep-level alone at 0.5 m strikes the ledge (x = 1.8) and turns back
    strikes, furthest, changes, kept = _run_over_the_step(ros_domain_id, {})
    assert strikes >= 1 and furthest < 1.8 and changes == [] and kept == 0.5
    strikes, furthest, changes, kept = _run_over_the_step(ros_domain_id, {
        'vertical.mode': 'deploy', 'vertical.q_table': str(_shipped_vertical_table())})
    assert strikes == 0 and furthest > 2.5                       # past the ledge (x 1.8-2.5)
    rises = [c for c in changes if c[2].startswith('vertical RISE in ')]   # the reason, logged
    assert rises and rises[0][:2] == (DESIRED_DEPTH, 0.35)       # RISE: 0.5 - 0.15
    assert all(outcome is True for *_, outcome in changes)
    assert kept == changes[-1][1]                                # the owner has the last one


@pytest.mark.ros
def test_the_vertical_mdp_learns_through_the_graph_and_saves_its_table(ros_domain_id, tmp_path):
    from aifi_learning.launch.composed_graph import ComposedGraph
    table = tmp_path / 'vertical.json'
    with ComposedGraph(domain_id=ros_domain_id) as graph:
        fish, behaviour, planner = _vertical_graph(graph, {
            'vertical.mode': 'learn', 'vertical.q_table': str(table)})
        fish.run_for(20.0)
        decisions = planner.decisions
    learner, meta = load_q_table(table, expect_shape=(N_VERTICAL_STATES, 3))   # saved at exit
    assert learner.updates >= decisions - 2 >= 17                # eq. 6.15 at every decision
    assert meta['task_depth'] == 0.5


@pytest.mark.ros
def test_planner_node_refuses_a_missing_corrupt_or_level_shaped_vertical_table(
        ros_context, tmp_path):
    from rclpy.parameter import Parameter
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_cognitive.q_learning import QTableError, save_q_table

    def node(mode, path):
        return PlannerNode(context=ros_context, parameter_overrides=[
            Parameter('vertical.mode', value=mode), Parameter('vertical.q_table', value=str(path))])
    with pytest.raises(FileNotFoundError, match='vertical.*none.json'):
        node('deploy', tmp_path / 'none.json')
    corrupt = tmp_path / 'bad.json'
    corrupt.write_text('{"format": "aifi-q-table", "q": [[1, 2')
    level_shaped = save_q_table(tmp_path / 'level.json', QLearner(4, 4))
    for path in (corrupt, level_shaped):
        before = path.read_bytes()
        for mode in ('deploy', 'learn'):
            with pytest.raises(QTableError, match=path.name):
                node(mode, path)
        assert path.read_bytes() == before    # the user's file is left as it was


@pytest.mark.ros
def test_the_two_learners_of_planner_node_draw_from_their_own_streams(ros_context):
    # Seeded alike, both would explore on the same decisions whenever both learn.
    from rclpy.parameter import Parameter
    from aifi_cognitive.planner_node import PlannerNode
    planner = PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('mode', value='learn'), Parameter('seed', value=5),
        Parameter('vertical.mode', value='learn')])
    try:
        level, vertical = planner.planner.learner.rng, planner.vertical.learner.rng
        assert list(level.random(8)) != list(vertical.random(8))
    finally:
        planner.destroy_node()
    again = PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('mode', value='learn'), Parameter('seed', value=5),
        Parameter('vertical.mode', value='learn')])
    try:                                       # still fixed by the seed
        assert list(again.vertical.learner.rng.random(8)) == list(
            QLearner(1, 1, seed=[5, 1]).rng.random(8))
    finally:
        again.destroy_node()


@pytest.mark.ros
def test_planner_node_hears_the_depth_sensors_only_with_the_vertical_mdp_on(ros_context):
    from rclpy.parameter import Parameter
    from aifi_cognitive.planner_node import PlannerNode
    from aifi_msgs_py import topics
    depth_topics = {'/' + topics.PRESSURE, '/' + topics.IR_DOWN}
    for mode, expected in (('off', set()), ('learn', depth_topics)):
        planner = PlannerNode(context=ros_context, parameter_overrides=[
            Parameter('vertical.mode', value=mode)])
        try:
            assert (planner.vertical is None) == (mode == 'off')
            subscribed = {s.topic_name for s in planner.subscriptions}
            assert subscribed & depth_topics == expected
        finally:
            planner.destroy_node()


@pytest.mark.parametrize('bad', [{'trips': 0}, {'eval_trips': 0}, {'steps': -1}, {'seed': -1},
                                 {'gamma': 1.5}, {'epsilon': float('nan')}])
def test_the_vertical_learning_settings_refuse_bad_values_naming_them(bad):
    from aifi_learning.experiments.training.vertical_learning import VerticalLearningConfig
    with pytest.raises(ValueError, match=next(iter(bad))):
        VerticalLearningConfig(**bad)


def test_learning_over_seeds_writes_each_seed_and_counts_the_tables_that_beat_keep_level(
        tmp_path):
    import json
    from aifi_learning.experiments.training.vertical_learning import (
        VERTICAL_TABLE, VerticalLearningConfig, learn_vertical_seeds, vertical_seeds_table)
    config = VerticalLearningConfig(trips=2, eval_trips=1, steps=5)
    summary = learn_vertical_seeds(config, [3, 1], tmp_path, workers=1)
    written = json.loads((tmp_path / 'vertical_seeds.json').read_text())
    assert written == json.loads(json.dumps(summary))
    assert [r['seed'] for r in summary['runs']] == [3, 1]
    for run in summary['runs']:
        assert (tmp_path / f"seed-{run['seed']}" / VERTICAL_TABLE).exists()
        assert set(run['greedy']) == {'mid_water_off_depth', 'mid_water_at_depth',
                                      'near_surface_off_depth', 'near_surface_at_depth',
                                      'near_bottom_off_depth', 'near_bottom_at_depth'}
    fewer = sum(r['deployed']['mean_strikes'] < 0.5 * r['hold_control']['mean_strikes']
                for r in summary['runs'])
    more = sum(r['deployed']['mean_return'] > r['hold_control']['mean_return']
               for r in summary['runs'])
    assert (summary['fewer_strikes'], summary['more_return']) == (fewer, more)
    assert f'On {fewer} of 2 seeds' in vertical_seeds_table(summary)


@pytest.mark.parametrize('seeds, workers, match', [
    ([], None, 'seeds'), ([1, 1], None, 'seeds'), ([1, -2], None, 'seed'),
    ([1], 0, 'workers'), ([1], True, 'workers')])
def test_learning_over_seeds_refuses_bad_seeds_and_workers_before_anything_runs(
        tmp_path, seeds, workers, match):
    from aifi_learning.experiments.training.vertical_learning import (VerticalLearningConfig,
                                                                      learn_vertical_seeds)
    with pytest.raises(ValueError, match=match):
        learn_vertical_seeds(VerticalLearningConfig(trips=1, eval_trips=1, steps=2), seeds,
                             tmp_path / 'out', workers=workers)
    assert not (tmp_path / 'out').exists()
