"""Tests of Squeeze-v0: Gymnasium conformance, documentation, determinism, rewards, errors."""

from __future__ import annotations

import math
import pickle
import re
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs.squeeze.render import HEIGHT
from handover_gym.envs.squeeze.squeeze_v0 import OBS_INDEX, OBS_TABLE, SqueezeEnv

ENV_ID = "handover_gym/Squeeze-v0"
NON_DEFAULT = {
    "gripper": "rg6",
    "object_set": "foams",
    "objects": ("T3240", "GV5030", "T1820"),
    "speeds": (0.16,),
    "force_levels": (30.0, 60.0),
    "control_period": 0.2,
    "label_weight": 2.0,
    "time_weight": 0.05,
    "force_weight": 0.5,
}


def _rollout(env: gym.Env, seed: int, actions: list[np.ndarray]) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, term, trunc, info = env.step(a)
        out += [obs, np.asarray([reward]), info["channels"]]
        if term or trunc:
            break
    return out


@pytest.mark.parametrize(
    "kwargs",
    [{}, NON_DEFAULT, {"gripper": "softhand"}, {"gripper": "barrett", "object_set": "everyday"}],
)
def test_check_env(kwargs: dict) -> None:
    env = gym.make(ENV_ID, **kwargs)
    check_env(env.unwrapped)  # the render check included


def test_documented_observation_table_matches_space() -> None:
    doc = SqueezeEnv.__doc__ or ""
    section = doc.split("## Observation Space")[1].split("## Rewards")[0]
    rows = re.findall(
        r"^\s*\| (\d+) \| (\w+) \| ([^|]+) \| ([^|]+) \| ([-\d.]+) \| ([-\d.]+) \|", section, re.M
    )
    env = SqueezeEnv()
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box)
    assert len(rows) == space.shape[0] == len(OBS_TABLE)
    for (idx, name, meaning, unit, lo, hi), row in zip(rows, OBS_TABLE, strict=True):
        i = int(idx)
        assert OBS_INDEX[name] == i
        assert (name, meaning.strip(), unit.strip()) == row[:3]
        assert float(lo) == space.low[i] == row[3]
        assert float(hi) == space.high[i] == row[4]


def test_documented_arguments_match_signature() -> None:
    import inspect

    doc = SqueezeEnv.__doc__ or ""
    section = doc.split("## Arguments")[1].split("## Version History")[0]
    documented = set(re.findall(r"^\s*\| (\w+) \|", section, re.M)) - {"argument"}
    assert documented == set(inspect.signature(SqueezeEnv).parameters)


def test_seeded_determinism() -> None:
    actions = [np.array([2, 1, 0])] * 8 + [np.array([0, 0, 3])]
    a = _rollout(gym.make(ENV_ID), 7, actions)
    b = _rollout(gym.make(ENV_ID), 7, actions)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = _rollout(gym.make(ENV_ID), 8, actions)
    assert any(not np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_pickle_round_trip_non_default() -> None:
    env = SqueezeEnv(**NON_DEFAULT)
    env.reset(seed=3)
    env.step(np.array([0, 1, 0]))
    clone = pickle.loads(pickle.dumps(env))
    for name, value in NON_DEFAULT.items():
        got = getattr(clone, name) if name != "gripper" else clone.gripper.name
        if name == "objects":
            got = tuple(o.name for o in clone.objects)
        assert got == value, name
    # the clone continues exactly like the original
    a = env.step(np.array([0, 1, 0]))
    b = clone.step(np.array([0, 1, 0]))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[4]["channels"], b[4]["channels"])
    # and a fresh reset with the same seed agrees too
    np.testing.assert_array_equal(env.reset(seed=11)[0], clone.reset(seed=11)[0])


def test_one_episode_is_one_squeeze_and_rewards() -> None:
    env = SqueezeEnv(gripper="2f85", object_set="foams6", control_period=0.5)
    obs, info = env.reset(seed=0, options={"object": "RL5045"})
    assert obs[OBS_INDEX["phase_idle"]] == 1.0
    phases = []
    total_time = 0.0
    samples = 0
    for _ in range(200):
        obs, reward, term, _trunc, info = env.step(np.array([3, 0, 0]))  # 131 mm/s, 20 N
        phases.append(info["phase"])
        total_time += info["reward_time"]
        samples += info["n_samples"]
        assert info["channels"].shape == (26, 2)
        if info["phase"] == "done":
            break
    assert phases[-1] == "done"
    assert "holding" in phases and "releasing" in phases
    assert obs[OBS_INDEX["speed"]] == pytest.approx(0.13133)
    assert obs[OBS_INDEX["force_threshold"]] == 20.0
    assert samples == pytest.approx(50 * obs[OBS_INDEX["time"]], abs=30)  # 50 Hz recording
    assert total_time == pytest.approx(-0.01 * 0.5 * len(phases))
    assert info["truth"]["peak_force"] >= 20.0
    label = env.labels.index("RL5045") + 1
    _, reward, term, _, info = env.step(np.array([0, 0, label]))
    assert term and info["outcome"] == "correct"
    assert info["reward_label"] == 1.0
    assert reward == pytest.approx(1.0 - 0.005)


def test_wrong_label_and_force_cost() -> None:
    env = SqueezeEnv(gripper="2f85", object_set="foams6")
    env.reset(seed=0, options={"object": "V4515"})  # limit 34 N
    total_force = 0.0
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([1, 3, 0]))  # 160 N threshold
        total_force += info["reward_force"]
    peak = info["truth"]["peak_force"]
    assert peak > 160.0
    assert total_force == pytest.approx(-(peak - 34.0) / 34.0)
    wrong = env.labels.index("NF2140") + 1
    _, _reward, term, _, info = env.step(np.array([0, 0, wrong]))
    assert term and info["outcome"] == "wrong" and info["reward_label"] == 0.0


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="gripper"):
        SqueezeEnv(gripper="shadow")
    with pytest.raises(ValueError, match="object_set"):
        SqueezeEnv(object_set="toys")
    with pytest.raises(ValueError, match="object"):
        SqueezeEnv(objects=("sponge_bob",))
    with pytest.raises(ValueError, match="speed"):
        SqueezeEnv(gripper="2f85", speeds=(0.2,))
    with pytest.raises(ValueError, match="force_threshold"):
        SqueezeEnv(gripper="softhand", force_levels=(80.0,))
    with pytest.raises(ValueError, match="model"):
        SqueezeEnv(model="fem")
    env = SqueezeEnv()
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options={"object": "tennis_ball"})


def test_registered_max_steps() -> None:
    assert gym.spec(ENV_ID).max_episode_steps == 200


@pytest.mark.slow
def test_flex_model_episode() -> None:
    """The validation model runs behind the same env interface (≈ 1 s of wall time)."""
    env = SqueezeEnv(gripper="2f85", model="flex", speeds=(0.13133,))
    env.reset(seed=0, options={"object": "RL5045"})
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([0, 0, 0]))
        if info["phase"] == "done":
            break
    assert info["phase"] == "done"
    assert info["truth"]["peak_force"] > 1.0


def _structure(info: dict[str, Any]) -> dict[str, Any]:
    """Keys, shapes and dtypes of an info dict, nested dicts included."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        if isinstance(v, dict):
            out[k] = _structure(v)
        else:
            a = np.asarray(v)
            out[k] = (a.shape, a.dtype.kind)
    return out


@pytest.mark.parametrize("gripper", ["2f85", "barrett"])
def test_info_keeps_one_structure(gripper: str) -> None:
    env = SqueezeEnv(gripper=gripper, object_set="everyday")
    _, info = env.reset(seed=1)
    ref = _structure(info)
    for a in ([1, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 2]):
        *_, info = env.step(np.array(a))
        assert _structure(info) == ref
    assert info["outcome"] in ("correct", "wrong") and info["decision"] == env.labels[1]
    assert info["n_samples"] == 0  # the deciding step records nothing


def _vec_rollout(mode: str) -> list[np.ndarray]:
    envs = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode=mode, gripper="rg6", object_set="foams6"
    )
    try:
        obs, info = envs.reset(seed=[3, 4])  # type: ignore[arg-type]  # a list works
        out = [obs, info["channels"], info["truth"]["force"]]
        for a in ([0, 1, 0], [0, 0, 0], [0, 0, 0], [0, 0, 3], [0, 0, 0]):
            obs, rew, term, _trunc, info = envs.step(np.array([a, a]))
            out += [obs, rew, term, info["channels"], info["n_samples"], info["time"]]
        return out
    finally:
        envs.close()


def test_vector_envs_sync_and_async_agree() -> None:
    sync, asyn = _vec_rollout("sync"), _vec_rollout("async")
    assert len(sync) == len(asyn)
    for a, b in zip(sync, asyn, strict=True):
        np.testing.assert_array_equal(a, b)


def test_api_gaps_refused() -> None:
    env = SqueezeEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0, 0, 0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0.7, 0.0, 0.0]))
    env.step(np.array([0, 0, 1]))
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.array([0, 0, 1]))
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options={"objekt": "V4515"})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    for kwargs, name in (
        ({"gripper": ["2f85"]}, "gripper"),
        ({"objects": "RL5045"}, "objects"),
        ({"objects": ["x"]}, "objects"),
        ({"speeds": 0.03}, "speeds"),
        ({"speeds": [1.0]}, "speeds"),
        ({"force_levels": ["x"]}, "force_levels"),
        ({"control_period": 1e200}, "control_period"),
        ({"label_weight": 10**400}, "label_weight"),
    ):
        with pytest.raises((ValueError, TypeError), match=name):
            SqueezeEnv(**kwargs)
    for name, bad in (
        ("force_weight", math.inf),
        ("label_weight", math.nan),
        ("time_weight", -1.0),
    ):
        with pytest.raises(ValueError, match=name):
            SqueezeEnv(**{name: bad})


def test_render_shows_the_object_deform() -> None:
    """rgb_array frames: the fingertips close in and the object shortens and darkens."""
    env = SqueezeEnv(gripper="2f85", object_set="foams6", render_mode="rgb_array")
    env.reset(seed=0, options={"object": "RP1725"})
    before = env.render()
    for _ in range(3):
        env.step(np.array([2, 3, 0]))  # 80 mm/s, 160 N: well into the foam
    during = env.render()
    assert before is not None and during is not None
    assert before.shape == during.shape == (240, 320, 3) and before.dtype == np.uint8
    row = HEIGHT // 2

    def foam_columns(img: np.ndarray) -> int:
        return int(np.sum((img[row, :, 0] > 140) & (img[row, :, 2] < 100)))

    assert foam_columns(during) < 0.8 * foam_columns(before)
    assert SqueezeEnv().render() is None
    with pytest.raises(ValueError, match="render_mode"):
        SqueezeEnv(render_mode="human")


def test_render_collection_wrapper() -> None:
    """Gymnasium's frame-collecting wrapper works on the rgb_array mode (as RecordVideo does)."""
    env = gym.wrappers.RenderCollection(gym.make(ENV_ID, render_mode="rgb_array"))
    env.reset(seed=0)
    for _ in range(4):
        env.step(np.array([3, 0, 0]))
    frames: Any = env.render()
    assert len(frames) == 5 and all(f.shape == (240, 320, 3) for f in frames)
    assert not np.array_equal(frames[0], frames[-1])
