"""The Gymnasium environments of aifi_learning.gym.envs and the CMA-ES smoke run on them."""

import json
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aifi_learning.gym.envs import (BORDER_EXPLORATION_ID, SHARP_TURN_ID, BorderExplorationEnv,
                               SharpTurnEnv)
from aifi_sim.world import FishSetup

NEAR_SOUTH_WALL_HEADING_EAST = (1.5, 0.3, 0.0)       # the wall (y = 0) on the right
NEAR_SOUTH_WALL_HEADING_WEST = (1.5, 0.3, math.pi)   # the same wall on the left


def _checked(env):
    """check_env on ``env``; the gymnasium warnings it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        check_env(env)
    return [str(w.message) for w in caught if 'WARN' in str(w.message)]


@pytest.mark.parametrize('env_id', [SHARP_TURN_ID, BORDER_EXPLORATION_ID])
def test_registered_ids_pass_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    assert env.spec.id == env_id
    assert _checked(env.unwrapped) == []
    env.close()


def test_sharp_turn_physical_action_space_passes_check_env():
    env = gym.make(SHARP_TURN_ID, normalize=False).unwrapped
    messages = _checked(env)
    # The only complaint is the one normalize=True exists for: an unnormalised Box.
    assert len(messages) == 1 and 'normalized' in messages[0]
    assert np.allclose(env.action_space.low, [0, 0, 0, -1, -1, -1, 0.05, 0.05])
    assert np.allclose(env.action_space.high, [1, 1, 1, 1, 1, 1, 1.5, 1.5])


def test_importing_the_envs_module_loads_no_upper_layer():
    code = ('import sys, aifi_sim, aifi_sim.tank; assert "gymnasium" not in sys.modules; '
            'import aifi_learning.gym.envs, gymnasium; '
            'assert "aifi/SharpTurn-v0" in gymnasium.registry; '
            'bad = [m for m in ("aifi_learning.experiments", "aifi_learning.harness", '
            '                   "aifi_cognitive", "aifi_behaviours", "rclpy") '
            '       if m in sys.modules]; assert not bad, bad')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


# -- SharpTurn-v0 ---------------------------------------------------------------------

def test_sharp_turn_reward_is_the_policy_gradient_objectives_payoff():
    from aifi_learning.experiments.training.swim_objectives import OBJECTIVES, run_job
    objective = OBJECTIVES['sharp_turn']
    theta0 = objective.theta0()
    raw = SharpTurnEnv(normalize=False)
    _, info = raw.reset(seed=5)
    obs, reward, terminated, truncated, _ = raw.step(np.array(theta0))
    assert (terminated, truncated) == (True, False)
    assert obs.tolist() == [0.0]
    assert reward == objective.run_in_process(theta0, info['run_seed'])
    assert 20.0 < reward < 80.0    # the hand-tuned turn: about 45 deg
    # The normalised env runs the same theta (up to float32 rounding) and the same payoff.
    env = SharpTurnEnv()
    env.reset(seed=5)
    _, reward_n, _, _, info_n = env.step(env.action_of(theta0))
    assert np.allclose(info_n['theta'], theta0, atol=1e-6)
    assert reward_n == objective.run_in_process(info_n['theta'], info_n['run_seed'])
    # options={'run_seed': n} is the learner's run with seed n.
    raw.reset(options={'run_seed': 1_000_003})
    assert raw.step(np.array(theta0))[1] == run_job(('sharp_turn', theta0, 1_000_003))


def test_sharp_turn_same_seed_same_reward_other_seed_other_noise():
    env = SharpTurnEnv()
    action = np.full(8, 0.25, dtype=np.float32)

    def reward(seed):
        env.reset(seed=seed)
        return env.step(action)[1]
    assert reward(3) == reward(3)
    assert reward(3) != reward(4)            # the compass noise differs
    env.reset(seed=3)
    first = env.step(action)[1]
    env.reset()                               # continues the seeded stream: a new noise seed
    assert env.step(action)[1] != first


@pytest.mark.parametrize('bad, named', [
    (lambda a: np.r_[a[:6], 1.2, a[7]], 'sharp_turn.bend_duration'),
    (lambda a: np.r_[np.nan, a[1:]], 'sharp_turn.bend_1'),
    (lambda a: a[:7], 'shape'),
    (lambda a: np.r_[a[:3], -1.5, a[4:]], 'sharp_turn.return_1'),
])
def test_sharp_turn_refuses_a_bad_action_and_changes_nothing(bad, named):
    env = SharpTurnEnv()
    action = np.zeros(8, dtype=np.float32)
    env.reset(seed=11)
    with pytest.raises(ValueError, match=named.replace('.', r'\.')):
        env.step(bad(action))
    reward = env.step(action)[1]              # the episode is still open, its seed unchanged
    env.reset(seed=11)
    assert env.step(action)[1] == reward


def test_sharp_turn_physical_space_refuses_values_outside_the_declared_range():
    env = SharpTurnEnv(normalize=False)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r'sharp_turn\.bend_3 = 1\.05 is outside \[0, 1\]'):
        env.step([0.5, 0.8, 1.05, -0.3, -0.3, -0.3, 0.5, 0.3])


def test_sharp_turn_is_one_step():
    env = SharpTurnEnv()
    with pytest.raises(RuntimeError, match='reset'):
        env.step(np.zeros(8, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(8, dtype=np.float32))
    with pytest.raises(RuntimeError, match='reset'):
        env.step(np.zeros(8, dtype=np.float32))


# -- BorderExploration-v0 -------------------------------------------------------------

def _trip(env, seed, actions, options=None):
    obs, info = env.reset(seed=seed, options=options)
    states, rewards, infos = [int(obs)], [], [info]
    for action in actions:
        obs, reward, terminated, _, info = env.step(action)
        assert terminated is False
        states.append(int(obs))
        rewards.append(reward)
        infos.append(info)
    return states, rewards, infos


def test_border_observation_is_the_planners_state_of_the_ir_events():
    env = BorderExplorationEnv()
    states, rewards, _ = _trip(env, 0, [1, 1, 1], {'start': NEAR_SOUTH_WALL_HEADING_EAST})
    assert states[0] == 0                     # no IR history yet at a trip's first decision
    assert all(s in (2, 3) for s in states[1:])   # wall on the right
    assert rewards[-1] == (1.0 if states[-1] == 3 else 0.0)
    states, _, _ = _trip(env, 0, [0, 0], {'start': NEAR_SOUTH_WALL_HEADING_WEST})
    assert states[1:] == [1, 1]               # wall on the left: the wrong way round


def test_border_rewards_and_states_are_run_trips_for_the_same_actions():
    """Replaying a run_trip (the border trainer's in-process trip) through the env gives
    its states and its rewards: the same planner/event code, on the same physics."""
    from aifi_cognitive.planner import LevelPlanner
    from aifi_cognitive.q_learning import QLearner
    from aifi_learning.harness.border_trips import run_trip
    start = FishSetup(x=1.5, y=0.12, yaw=-math.pi / 2)   # heading into the south wall
    planner = LevelPlanner(QLearner(4, 4, epsilon=1.0, seed=1), learn=True)  # random actions
    trip = run_trip(planner, start, seed=7, steps=20)
    env = BorderExplorationEnv(steps=20)
    states, rewards, infos = _trip(env, 0, trip.actions, {'start': start, 'run_seed': 7})
    assert states[:-1] == trip.states
    assert rewards == trip.rewards            # run_trip's last one is its final decision's
    assert {-3.0, 0.0, 1.0} <= set(rewards)   # bumps and following both happen here
    assert infos[-1]['bumps'] == trip.bumps


def test_border_same_seed_same_trip_and_a_random_open_water_start():
    env = BorderExplorationEnv(steps=5)
    actions = [3, 1, 0, 2, 1]
    first = _trip(env, 21, actions)
    second = _trip(env, 21, actions)
    assert first[0] == second[0] and first[1] == second[1]
    assert [i['x'] for i in first[2]] == [i['x'] for i in second[2]]
    starts = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        tank = env.tank
        assert min(info['x'], info['y'], tank.length - info['x'], tank.width - info['y']) >= 0.5
        starts.add((info['x'], info['y'], info['yaw']))
    assert len(starts) == 5


def test_border_trip_is_truncated_after_its_steps():
    env = BorderExplorationEnv(steps=3)
    env.reset(seed=0)
    ends = [env.step(1)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    with pytest.raises(RuntimeError, match='reset'):
        env.step(1)
    assert gym.make(BORDER_EXPLORATION_ID).unwrapped.steps == 50


@pytest.mark.parametrize('bad', [4, -1, 1.5, True, np.nan, 'FLW', None])
def test_border_refuses_a_bad_action_and_changes_nothing(bad):
    env = BorderExplorationEnv(steps=3)
    env.reset(seed=2)
    with pytest.raises(ValueError, match='not a level action'):
        env.step(bad)
    assert env.t == 0 and env.fish.sim.time == 0.0
    after = env.step(np.int64(1))[:2]
    env.reset(seed=2)
    assert env.step(1)[:2] == after


def test_border_arguments_are_checked():
    with pytest.raises(ValueError, match='steps'):
        BorderExplorationEnv(steps=0)
    with pytest.raises(ValueError, match='decision_period'):
        BorderExplorationEnv(decision_period=float('nan'))
    with pytest.raises(ValueError, match='start_margin'):
        BorderExplorationEnv(start_margin=1.0)   # no open water left in a 2 m wide tank
    env = BorderExplorationEnv()
    with pytest.raises(ValueError, match="options\\['start'\\]"):
        env.reset(seed=0, options={'start': (1.0, float('nan'), 0.0)})


# -- CMA-ES on SharpTurn-v0 -----------------------------------------------------------

def test_cma_smoke_run_end_to_end(tmp_path):
    from aifi_learning.gym.cma import main, run_cma
    from aifi_learning.experiments.training.swim_objectives import OBJECTIVES
    result = run_cma(generations=3, popsize=6, seed=0, check_runs=1, log=lambda line: None)
    assert result['evaluations'] == 18 and len(result['history']) == 3
    assert math.isfinite(result['best_angle']) and math.isfinite(result['initial_angle'])
    assert result['best_angle'] >= max(h['best'] for h in result['history'])
    objective = OBJECTIVES['sharp_turn']
    for key in ('best_theta', 'final_theta'):
        assert list(result[key]) == objective.names
        for value, (lo, hi) in zip(result[key].values(), objective.bounds):
            assert lo <= value <= hi
    out = tmp_path / 'cma.json'
    assert main(['--generations', '2', '--popsize', '4', '--check-runs', '1',
                 '--out', str(out)]) == 0
    assert json.loads(out.read_text())['evaluations'] == 8
    assert main(['--popsize', '1']) == 2
