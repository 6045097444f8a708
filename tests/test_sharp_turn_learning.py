"""The chapter's sharp-turn protocol in-process (issue 5): 50 episodes, m = 30, k = 3,
from the hand-tuned turn (about 55 deg on the reactive model; the chapter's about 50).
About 80 s on two cores: 55 -> 210 deg, stopped by (6.9) after 30 episodes (seed 0)."""

import numpy as np
import pytest

from aifi_learning.experiments.swim_learning import learn_sharp_turn
from aifi_learning.experiments.swim_objectives import OBJECTIVES

BOUNDS = OBJECTIVES['sharp_turn'].bounds


@pytest.mark.slow
def test_the_chapters_protocol_raises_the_turn_1_8_times_and_levels_off():
    learner, history, wall = learn_sharp_turn(episodes=50, trials=30, repeats=3, seed=0,
                                              log=lambda *a: None)
    payoffs = np.asarray(history.payoffs)
    assert len(payoffs) >= 30
    assert 40.0 <= payoffs[0] <= 70.0                         # the hand-tuned start
    late = payoffs[-10:].mean()
    assert late >= 1.8 * payoffs[0], (payoffs[0], late)      # the chapter: ~50 -> ~110 deg
    # Levelled off: the last ten episodes gain little over the ten before them.
    assert late - payoffs[-20:-10].mean() < 0.15 * late
    for theta in history.thetas:
        assert all(lo <= v <= hi for v, (lo, hi) in zip(theta, BOUNDS))
    print(f'{payoffs[0]:.1f} -> {late:.1f} deg in {len(payoffs)} episodes, {wall:.1f} s')


def test_an_interrupted_run_resumes_from_its_checkpoint_with_the_same_result(tmp_path):
    small = dict(episodes=6, trials=6, repeats=1, seed=5, workers=1, log=lambda *a: None)
    _, straight, _ = learn_sharp_turn(**small)
    checkpoint = tmp_path / 'pg.json'

    class Killed(Exception):
        pass

    def kill_after_three(learner, payoff):
        if len(learner.history.payoffs) == 3:
            raise Killed

    with pytest.raises(Killed):
        learn_sharp_turn(checkpoint=checkpoint, on_episode=kill_after_three, **small)
    _, resumed, _ = learn_sharp_turn(checkpoint=checkpoint, **small)
    assert resumed.payoffs == straight.payoffs            # every episode, exactly once
    assert resumed.thetas == straight.thetas and resumed.alphas == straight.alphas


def test_a_corrupt_checkpoint_is_named_and_left_alone(tmp_path):
    from aifi_learning.experiments.checkpoints import CheckpointError
    checkpoint = tmp_path / 'pg.json'
    checkpoint.write_text('{"format": "aifi-sharp-turn-checkpoint", "learner": {"theta": [1, ')
    before = checkpoint.read_bytes()
    with pytest.raises(CheckpointError, match='pg.json'):
        learn_sharp_turn(episodes=2, trials=2, repeats=1, workers=1, checkpoint=checkpoint,
                         log=lambda *a: None)
    assert checkpoint.read_bytes() == before
