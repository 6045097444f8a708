"""Algorithm 6.1 on the ``efficiency`` objective (speed per watt) makes an un-fish-like cruise
wave fish-like in Strouhal number (issue 13, "Must show" (a)): St = f A / U of the learned
wave, as ``aifi physics`` measures it (swim_learning.wave_physics), is inside the 0.2-0.4 of
cruising fish (Taylor, Nudds & Thomas 2003).

The start is the hand-tuned wave with four times its amplitude (c1, c2 x 4): the tail tip
swings more than twice a cruising fish's 0.2 L peak to peak (the servo's rate limit keeps it
under 0.5 L), at St about 0.5. The hand-tuned wave itself is inside the band (St 0.26), so it
would show nothing: the test checks that its start is outside the band.
About 40 s on two cores (8 episodes of m = 12, k = 1: the runs are deterministic but for
the current sensors' noise, a few parts in 10^4 of the payoff, so one run a trial does).
"""

import pytest

from aifi_learning.experiments.training.swim_learning import learn_swim_pattern, wave_physics
from aifi_learning.experiments.training.swim_objectives import OBJECTIVES

ST_BAND = (0.2, 0.4)
HAND_TUNED = OBJECTIVES['efficiency'].theta0()
OVER_SWUNG = [HAND_TUNED[0], 4 * HAND_TUNED[1], 4 * HAND_TUNED[2], HAND_TUNED[3]]


@pytest.mark.slow
def test_efficiency_learning_brings_an_over_swung_wave_into_the_fish_strouhal_band():
    start = wave_physics(OVER_SWUNG)
    assert not ST_BAND[0] <= start['strouhal'] <= ST_BAND[1], start      # a test that can fail
    assert start['steady'] and start['amplitude_l'] > 2 * 0.2
    _, history, wall = learn_swim_pattern(episodes=8, trials=12, repeats=1, seed=0, workers=2,
                                          objective='efficiency', theta0=OVER_SWUNG,
                                          log=lambda *a: None)
    assert history.thetas[0] == pytest.approx(OVER_SWUNG)
    assert history.payoffs[-1] > 2 * history.payoffs[0]                 # it did learn
    learned = wave_physics(history.thetas[-1])
    assert learned['steady'], learned
    assert ST_BAND[0] <= learned['strouhal'] <= ST_BAND[1], learned
    assert learned['strouhal'] < start['strouhal']
    print(f'St {start["strouhal"]:.3f} -> {learned["strouhal"]:.3f}, A/L '
          f'{start["amplitude_l"]:.3f} -> {learned["amplitude_l"]:.3f}, stride '
          f'{start["stride"]:.2f} -> {learned["stride"]:.2f} in {wall:.1f} s')
