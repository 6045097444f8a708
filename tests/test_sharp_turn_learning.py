"""The chapter's sharp-turn protocol in-process (issue 5): 50 episodes, m = 30, k = 3,
from the hand-tuned turn (about 55 deg on the reactive model; the chapter's about 50).
About 80 s on two cores: 55 -> 210 deg, stopped by (6.9) after 30 episodes (seed 0); run
once per session, as the main job's first stage (tests/main_job_run.py)."""

import dataclasses
import json

import numpy as np
import pytest

import main_job_run
from aifi_learning.algorithms.policy_gradient import PGHistory
from aifi_learning.experiments.training.swim_learning import learn_sharp_turn
from aifi_learning.experiments.training.swim_objectives import OBJECTIVES

BOUNDS = OBJECTIVES['sharp_turn'].bounds


@pytest.mark.slow
@pytest.mark.full_main_job
@pytest.mark.timeout(main_job_run.WAIT_TIMEOUT_S)
def test_the_chapters_protocol_raises_the_turn_1_8_times_and_levels_off(full_main_job):
    """The chapter's protocol, 50 episodes of m = 30, k = 3 from seed 0: the run is the main
    job's first stage (``aifi report`` at its default sizes: ``learn_swim_pattern`` on the
    sharp turn, in-process on every core, the same call as ``learn_sharp_turn(episodes=50,
    trials=30, repeats=3, seed=0)``), which the suite runs once for every test that needs it
    (tests/main_job_run.py); its history is read back from the report's
    ``sharp_turn_learning.json``."""
    args = main_job_run.ARGS
    assert (args['pg_episodes'], args['trials'], args['repeats'], args['seed'],
            args['workers']) == (50, 30, 3, 0, None)
    record = json.loads((full_main_job.wait() / 'sharp_turn_learning.json').read_text())
    assert record['objective'] == 'sharp_turn' and record['via'] == 'in-process'
    history = PGHistory(**{f.name: record[f.name] for f in dataclasses.fields(PGHistory)})
    wall = record['wall_s']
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
    from aifi_learning.experiments.training.checkpoints import CheckpointError
    checkpoint = tmp_path / 'pg.json'
    checkpoint.write_text('{"format": "aifi-sharp-turn-checkpoint", "learner": {"theta": [1, ')
    before = checkpoint.read_bytes()
    with pytest.raises(CheckpointError, match='pg.json'):
        learn_sharp_turn(episodes=2, trials=2, repeats=1, workers=1, checkpoint=checkpoint,
                         log=lambda *a: None)
    assert checkpoint.read_bytes() == before
