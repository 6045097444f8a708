"""The chapter's sharp-turn protocol in-process (issue 5): 50 episodes, m = 30, k = 3,
from the hand-tuned turn (about 45 deg). About 40 s on two cores."""

import numpy as np
import pytest

from aifi_learning.sharp_turn_learning import BOUNDS, learn_sharp_turn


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
