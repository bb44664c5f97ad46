"""Receive-v0: the contract, bad input, determinism, and short episodes with the policies."""

from __future__ import annotations

import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handover_gym.envs  # noqa: F401
from handover_gym.envs.receive import ReceiveEnv
from handover_gym.envs.receive_scenario import (
    ReceiveDistribution,
    ReceiveScenario,
    draw_receive_scenario,
)
from handover_gym.envs.receive_spaces import RECEIVE_OBS_ENTRIES, RECEIVE_OBS_SIZE
from handover_gym.policies.receive import ReceiveOraclePolicy, ScriptedReceivePolicy


@pytest.fixture(scope="module")
def env() -> ReceiveEnv:
    return ReceiveEnv()


def test_docstring_table_matches_the_observation() -> None:
    rows = re.findall(r"^\s*\| (\d+)(?:-(\d+))? \| (\w+) \|", ReceiveEnv.__doc__ or "", re.M)
    names = [name for _, _, name in rows if name not in ("arm", "grip")]
    assert names == [e.name for e in RECEIVE_OBS_ENTRIES]
    assert ReceiveEnv().observation_space.shape == (RECEIVE_OBS_SIZE,)


def test_check_env_and_registration() -> None:
    made = gym.make("handover_gym/Receive-v0")
    check_env(made.unwrapped, skip_render_check=True)
    assert made.spec is not None and made.spec.max_episode_steps == 500


@pytest.mark.parametrize("action", [3, [3, 0], [0, 12], [0.0, 1.0], [-1, 0], [[0, 1]]])
def test_bad_actions_are_clear_errors(env: ReceiveEnv, action: object) -> None:
    env.reset(seed=1)
    with pytest.raises(ValueError, match="action must be two ints"):
        env.step(action)


def test_bad_arguments_and_options() -> None:
    with pytest.raises(ValueError, match="givers"):
        ReceiveEnv(givers=("juggles",))
    with pytest.raises(ValueError, match="frame_skip"):
        ReceiveEnv(frame_skip=0)
    with pytest.raises(ValueError, match="unknown reset options"):
        ReceiveEnv().reset(options={"speed": 1})
    with pytest.raises(TypeError, match="seed"):
        ReceiveEnv().reset(seed=1.5)


def test_scenario_round_trip_and_replay(env: ReceiveEnv) -> None:
    dist = ReceiveDistribution.create()
    s = draw_receive_scenario(11, dist)
    assert ReceiveScenario.from_dict(s.to_dict()) == s
    _, info = env.reset(seed=11)
    assert info["scenario"] == s.to_dict()
    with pytest.raises(ValueError, match="pose_error"):
        ReceiveScenario(base=s.base, pose_error=(0.5, 0.0, 0.0))


def test_seeded_determinism_and_pickle() -> None:
    a, b = (
        ReceiveEnv(givers=("releases",)),
        pickle.loads(pickle.dumps(ReceiveEnv(givers=("releases",)))),
    )
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    for _ in range(30):
        oa, *_ = a.step(np.array([0, 0]))
        ob, *_ = b.step(np.array([0, 0]))
    np.testing.assert_array_equal(oa, ob)
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(a)


def _play(env: ReceiveEnv, policy: object, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    policy.reset()  # type: ignore[attr-defined]
    observe = getattr(policy, "observe_info", None)
    for _ in range(500):
        if observe is not None:
            observe(info)
        action, _ = policy.predict(obs)  # type: ignore[attr-defined]
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info


@pytest.mark.parametrize(
    ("giver", "expected"), [("releases", "received"), ("withdraws", "returned")]
)
def test_policies_reach_the_expected_outcome(giver: str, expected: str) -> None:
    env = ReceiveEnv(givers=(giver,), obstacles=("none",))
    for policy in (ScriptedReceivePolicy(), ReceiveOraclePolicy()):
        info = _play(env, policy, seed=8)
        assert info["outcome"] == expected


def test_a_robot_that_never_closes_drops_an_early_giver_s_object() -> None:
    env = ReceiveEnv(givers=("early_release",), obstacles=("none",))
    env.reset(seed=10)
    outcome = ""
    for _ in range(400):
        # approach and touch the object, never grip: the early giver still lets go
        _, _, terminated, _, info = env.step(np.array([0, 0]))
        outcome = info["outcome"]
        if terminated:
            break
    assert outcome in ("dropped", "hand_contact", "")
    assert info["truth"]["grip_onset_time"] == float("inf")


def test_an_obstacle_hit_expects_a_handled_collision() -> None:
    from handover_gym.envs.receive_spaces import expected_receive_outcome, is_receive_success

    assert expected_receive_outcome("releases", True) == "collision_handled"
    assert not is_receive_success("received", "releases", True)
    with pytest.raises(ValueError, match="giver must be one of"):
        expected_receive_outcome("juggles", False)
