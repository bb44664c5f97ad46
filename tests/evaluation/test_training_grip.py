"""``train-policy`` on a version whose action commands the grip (HandOver-v2): PPO on its
``MultiDiscrete([4, 12])`` as SB3 takes it, a few hundred steps on the real env.

The trained file is loaded back the safe way and must act exactly as SB3's own loader on the
same, trusted file; the action gates must hand the env ``[arm, grip level]``.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs.spaces import GRIP_LADDER_N, HOLD_LEVEL, OBS_SIZE, happened
from handover_gym.evaluation.training import ActionGates, train
from handover_gym.policies import make_policy
from handover_gym.policies.learned import gate_release, gate_stop
from handover_gym.policies.policy_file import card_path

V2 = "handover_gym/HandOver-v2"


def test_ppo_trains_on_the_grip_action_and_its_card_loads_safely(tmp_path: Path) -> None:
    out = train(
        timesteps=128,
        n_envs=1,
        seed=3,
        detector=None,
        net_arch=[8],
        hyperparameters={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        out=tmp_path / "grip.zip",
        checkpoint_freq=0,
        eval_suite=None,
        progress=False,
        env_id=V2,
        release_gate=0.75,
    )
    card = json.loads(card_path(out).read_text())
    assert card["action_space"] == {"nvec": [4, len(GRIP_LADDER_N)]}
    assert card["observation_space"] == {"shape": [OBS_SIZE + 2], "dtype": "float32"}
    assert card["env_id"] == V2 and card["release_gate"] == 0.75
    assert card["machine"]["cpu"] and card["steps_per_second"] > 0
    policy = make_policy("learned", path=str(out))
    assert policy.commands_grip
    env = gym.make(V2)
    obs = np.stack([env.observation_space.sample() for _ in range(32)])
    env.close()
    sb3 = PPO.load(out, device="cpu")  # SB3's own (unpickling) loader, on our own file
    want, _ = sb3.predict(obs, deterministic=True)
    got, _ = policy.predict(obs, deterministic=True)
    # the card's gates act on top of the network, as in training
    assert got.shape == (32, 2)
    assert np.array_equal(got, gate_release(gate_stop(want, obs, 3.0), obs, 0.75))


def test_dqn_is_refused_on_the_grip_action(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"--algo dqn: .*commands the grip"):
        train(algo="dqn", env_id=V2, detector=None, out=tmp_path / "q.zip", eval_suite=None)
    assert not list(tmp_path.iterdir())


def test_the_release_gate_hands_the_env_the_hold_level_before_the_share() -> None:
    env = ActionGates(gym.make(V2, disable_env_checker=True), gate=3.0, release_gate=0.75)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0, 0]))  # let go at once: gated, still holding
    assert not happened(info["release_time"])
    assert info["grip_command"] == GRIP_LADDER_N[HOLD_LEVEL]
    _, _, _, _, info = env.step(np.array([3, 4]))  # retract at no force: gated, grip passes
    assert not happened(info["retract_time"]) and info["grip_command"] == GRIP_LADDER_N[4]
    env.close()
