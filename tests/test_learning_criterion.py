"""The border task's learning criterion over seeds (issue 14 item 5), on synthetic series
and on short runs of its three planners."""

import pytest

from aifi_learning.experiments.training.border_learning import BorderLearningConfig
from aifi_learning.experiments.training.learning_criterion import (
    measure, planner_trainer, trip_metrics, verdict)


def test_trip_metrics_are_the_four_parts_of_the_criterion():
    learned = [2.0] * 10 + [1.0] * 190 + [0.5] * 100      # falls, then flat
    zero, random = [2.0] * 300, [1.0] * 300
    m = trip_metrics(learned, zero, random)
    assert m['last50'] == 0.5 and m['first10'] == 2.0
    assert (m['zero_ratio'], m['random_ratio'], m['first_ratio']) == (0.25, 0.5, 0.25)
    assert m['blocks'] == [0.5] * 4 and m['block_spread'] == 0.0
    # still falling over the last 100 trips: not converged
    falling = learned[:200] + [1.0] * 25 + [0.8] * 25 + [0.6] * 25 + [0.5] * 25
    assert trip_metrics(falling, zero, random)['block_spread'] == pytest.approx(0.5 / 0.725)


def test_the_verdict_is_on_the_mean_over_seeds_and_says_which_seeds_fail():
    good = trip_metrics([2.0] * 10 + [0.5] * 290, [2.0] * 300, [1.0] * 300)
    bad = trip_metrics([2.0] * 10 + [0.9] * 290, [2.0] * 300, [1.0] * 300)
    v = verdict({0: good, 1: good, 2: bad})
    assert v['random_ratio']['mean'] == pytest.approx((0.5 + 0.5 + 0.9) / 3)
    assert v['random_ratio']['met'] and not v['random_ratio']['met_every_seed']
    assert v['zero_ratio']['sd'] == pytest.approx(0.11547, rel=1e-4)


def test_measure_needs_a_hundred_trips(tmp_path):
    with pytest.raises(ValueError, match='at least 100'):
        measure([0], tmp_path, trips=99)


def test_the_controls_never_learn_and_the_random_one_chooses_uniformly():
    config = BorderLearningConfig(trips=3, steps=20, seed=1)
    zero = planner_trainer('zero', config, None)
    zero.run()
    assert zero.learner.updates == 0 and not zero.learner.q.any()
    assert {a for r in zero.records for a in r.actions} == {0}   # wanders, always
    rand = planner_trainer('random', config, None)
    rand.run()
    actions = [a for r in rand.records for a in r.actions]
    assert rand.learner.epsilon == 1.0 and len(set(actions)) == 4
    learned = planner_trainer('learned', config, None)
    learned.run()
    assert learned.learner.updates > 0
    with pytest.raises(ValueError, match='planner'):
        planner_trainer('greedy', config, None)


def test_policy_settling_is_the_first_trip_from_which_the_policy_never_changed():
    from aifi_learning.experiments.training.learning_criterion import policy_settling
    assert policy_settling(['A', 'B', 'A', 'A']) == ('A', 3)
    assert policy_settling(['A', 'A']) == ('A', 1)
    assert policy_settling(['A', 'B']) == ('B', 2)
