"""Versions are data: every combination of :class:`HandOverVersion`'s options builds, plays an
episode and reports the one ``info`` layout; a version round-trips through JSON and through
``gym.make``."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs.handover import HandOverEnv, HandOverVersion, resolve_version
from handover_gym.envs.handover_scene import SceneOptions
from handover_gym.envs.handover_v0 import V0
from handover_gym.envs.handover_v1 import V1
from handover_gym.envs.handover_v2 import V2
from handover_gym.envs.scenario import Scenario, SensorNoise, calibrate_partner
from handover_gym.envs.spaces import Action, happened

#: Each option of a version, off (v0's value) and on (v1's).
OPTIONS: dict[str, tuple[Any, Any]] = {
    "free_obstacles": (False, True),
    "hand_timeconst": (None, V1.scene.hand_timeconst),
    "calibrated_partner": (False, True),
    "gripper_speed": (None, V1.gripper_speed),
    "brake_limits": (None, V1.brake_limits),
    "sensor": (None, V1.sensor),
}


def combination(bits: tuple[bool, ...]) -> HandOverVersion:
    chosen = {k: v[b] for (k, v), b in zip(OPTIONS.items(), bits, strict=True)}
    scene = dataclasses.replace(
        V1.scene if chosen["free_obstacles"] else SceneOptions(),
        free_obstacles=chosen.pop("free_obstacles"),
        hand_timeconst=chosen.pop("hand_timeconst"),
    )
    name = "combo-" + "".join(str(int(b)) for b in bits)
    return HandOverVersion(name=name, scene=scene, **chosen)


def _layout(d: dict[str, Any]) -> dict[str, Any]:
    """Keys and value kinds of an info (arrays by their trailing shape and dtype)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, np.ndarray):
            out[k] = ("array", v.shape[1:], v.dtype)
        elif isinstance(v, dict):
            out[k] = _layout(v)
        else:
            out[k] = type(v).__name__
    return out


REFERENCE_LAYOUT: dict[str, Any] = {}


@pytest.mark.parametrize(
    "bits", list(itertools.product((False, True), repeat=len(OPTIONS))), ids=lambda b: str(b)
)
def test_every_combination_of_options_plays_with_one_info_layout(bits: tuple[bool, ...]) -> None:
    version = combination(bits)
    env = HandOverEnv(version=version)
    scenario = Scenario(behaviour="firm_grasp", speed="fast", noise=SensorNoise(0.0, 0.0))
    if version.calibrated_partner:
        scenario = calibrate_partner(np.random.default_rng(0), scenario)
    _, info = env.reset(seed=0, options={"scenario": scenario})
    assert isinstance(info.pop("scenario"), dict)
    layouts = [_layout(info)]
    released = False
    for _ in range(500):
        secure = happened(info["truth"]["secure_grasp_time"])
        action = Action.RELEASE if secure and not released else Action.CONTINUE
        released = released or action == Action.RELEASE
        _, _, terminated, _, info = env.step(action)
        layouts.append(_layout(info))
        if terminated:
            break
    assert "scenario" not in info
    # the ground truth is always tracked: a partner (calibrated or not) grips and is felt
    truth = info["truth"]
    assert happened(truth["first_contact_time"]) and happened(truth["secure_grasp_time"])
    assert truth["peak_force"] > 0.0 and truth["load_share"] > 0.0
    assert info["outcome"] == "handed_over", (version.name, info["outcome"])
    assert happened(truth["release_end_time"]) and 0.0 <= truth["share_at_release"] <= 1.5
    for layout in layouts[1:]:
        assert layout == layouts[1]
    reset = dict(layouts[0])
    assert {k: v for k, v in reset.items() if k not in ("ft", "ft_raw", "ft_time")} == {
        k: v for k, v in layouts[1].items() if k not in ("ft", "ft_raw", "ft_time")
    }
    # the same layout in every version
    REFERENCE_LAYOUT.setdefault("layout", layouts[1])
    assert layouts[1] == REFERENCE_LAYOUT["layout"]


def test_an_older_version_dict_takes_the_defaults_of_later_options() -> None:
    assert HandOverVersion.from_dict({"name": "v0"}) == V0


@pytest.mark.parametrize("version", [V0, V1, V2, HandOverVersion(name="x", gripper_speed=0.02)])
def test_version_json_round_trip(version: HandOverVersion) -> None:
    data = json.loads(json.dumps(version.to_dict()))
    assert HandOverVersion.from_dict(data) == version
    assert resolve_version(data) == version


def test_registered_ids_pass_the_version_by_name_and_make_takes_another() -> None:
    assert gym.spec("handover_gym/HandOver-v1").kwargs == {"version": "v1"}
    assert gym.make("handover_gym/HandOver-v0").unwrapped.version == V0
    slow = dataclasses.replace(V1, name="v1-slow-gripper", gripper_speed=0.01)
    env = gym.make("handover_gym/HandOver-v1", version=slow.to_dict())
    assert env.unwrapped.version == slow


@pytest.mark.parametrize(
    ("version", "word"),
    [
        ("v9", "version must be one of"),
        ({**V0.to_dict(), "gripper": {"model": "x"}}, "missing keys"),
        ({**V0.to_dict(), "fixed_info": True}, "unknown keys ['fixed_info']"),
        (HandOverVersion(name="x").to_dict() | {"gripper_speed": -1.0}, "gripper_speed"),
        (3, "version must be a name"),
    ],
)
def test_bad_versions_are_refused_with_the_reason(version: Any, word: str) -> None:
    with pytest.raises((ValueError, TypeError), match=word.replace("[", r"\[").replace("]", r"\]")):
        HandOverEnv(version=version)


def test_time_convention_is_inf_until_it_happens() -> None:
    _, info = HandOverEnv(version="v0").reset(seed=1)
    assert info["release_time"] == math.inf and info["truth"]["first_contact_time"] == math.inf
    assert info["outcome"] == ""
