"""``train-policy`` on Receive-v0: PPO on its ``MultiDiscrete([3, 12])``, warm-started from
the scripted Receive policy, a few hundred steps on the real env; the card loads as a
Receive policy and plays a Receive suite. The HandOver action gates, suites and teachers are
refused with a clear error before anything is built or written.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs.receive_spaces import RECEIVE_OBS_SIZE
from handover_gym.evaluation.training import evaluate, is_receive_env, main, train
from handover_gym.policies.learned import load_receive_policy
from handover_gym.policies.policy_file import card_path

TINY: dict[str, Any] = {
    "n_envs": 1,
    "seed": 5,
    "detector": None,
    "net_arch": [8],
    "hyperparameters": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    "checkpoint_freq": 0,
    "progress": False,
    "env_id": RECEIVE_ENV_ID,
    "stop_gate": None,
}


def test_ppo_trains_on_receive_and_its_card_loads_as_a_receive_policy(tmp_path: Path) -> None:
    out = train(
        timesteps=128,
        out=tmp_path / "receive.zip",
        eval_suite=None,
        warm_start="receive-scripted",
        warm_start_episodes=1,
        warm_start_epochs=1,
        **TINY,
    )
    card = json.loads(card_path(out).read_text())
    assert card["observation_space"] == {"shape": [RECEIVE_OBS_SIZE], "dtype": "float32"}
    assert card["action_space"] == {"nvec": [3, 12]}
    assert card["env_id"] == RECEIVE_ENV_ID and card["stop_gate"] is None
    assert card["warm_start"]["teacher"] == "receive-scripted"
    assert card["warm_start"]["rounds"][0]["seeds"] == [5005, 5005]  # training block
    policy = load_receive_policy(out)
    env = gym.make(RECEIVE_ENV_ID)
    obs = np.stack([env.observation_space.sample() for _ in range(16)])
    env.close()
    sb3 = PPO.load(out, device="cpu")  # SB3's own (unpickling) loader, on our own file
    want, _ = sb3.predict(obs, deterministic=True)
    got, _ = policy.predict(obs)
    assert got.shape == (16, 2) and np.array_equal(got, want)  # no gate on top


def test_the_card_scores_a_receive_suite(tmp_path: Path) -> None:
    out = train(timesteps=64, out=tmp_path / "r.zip", eval_suite=None, **TINY)
    suite = tmp_path / "one.json"
    suite.write_text(
        json.dumps(
            {
                "format": "handover-gym/receive-suite",
                "name": "one-receive",
                "version": 1,
                "env_kwargs": {"obstacle_probability": 0.0},
                "episodes": [{"seed": 7, "env_kwargs": {"givers": ["early_release"]}}],
            }
        )
    )
    scores = evaluate(out, str(suite))
    assert scores["suite"] == "one-receive" and scores["n"] == 1
    assert 0.0 <= scores["success"] <= 1.0 and scores["tug_peak_max"] >= 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stop_gate": 3.0}, "gates read HandOver's observation layout, not Receive-v0's"),
        ({"release_gate": 0.75}, "give --stop-gate -1 and --release-gate -1"),
        ({"eval_suite": "quick"}, "a HandOver suite cannot score a policy of"),
        ({"warm_start": "graded-release"}, "not a policy of handover_gym/Receive-v0"),
        ({"warm_start": "receive-oracle"}, "reads the truth"),
    ],
)
def test_handover_options_are_refused_on_receive(
    tmp_path: Path, kwargs: dict[str, Any], message: str
) -> None:
    arguments = {**TINY, "eval_suite": None, **kwargs}
    with pytest.raises(ValueError, match=message):
        train(timesteps=64, out=tmp_path / "r.zip", **arguments)
    assert not list(tmp_path.iterdir())


def test_receive_suites_and_teachers_are_refused_on_handover(tmp_path: Path) -> None:
    handover = {**TINY, "env_id": "handover_gym/HandOver-v2", "eval_suite": None}
    with pytest.raises(ValueError, match="a Receive suite cannot score"):
        train(
            timesteps=64,
            out=tmp_path / "h.zip",
            **{**handover, "eval_suite": "standard-receive-v0"},
        )
    with pytest.raises(ValueError, match="not a policy of handover_gym/HandOver-v2"):
        train(timesteps=64, out=tmp_path / "h.zip", warm_start="receive-scripted", **handover)
    assert not list(tmp_path.iterdir())


def test_the_command_line_refuses_the_default_stop_gate_on_receive(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--stop-gate -1"):
        main(["--env-id", RECEIVE_ENV_ID, "--out", str(tmp_path / "r.zip"), "--eval-suite", ""])
    assert is_receive_env(RECEIVE_ENV_ID) and not is_receive_env("handover_gym/HandOver-v1")
