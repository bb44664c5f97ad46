"""HandOver-v2: the grip force as the action. Spaces and their documentation, determinism,
bad actions, the gripper's driver, slip, regrip, the probe, and the policies of every version
on it."""

from __future__ import annotations

import dataclasses
import math
import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs import handover_v2
from handover_gym.envs.gripper import ROBOTIQ_2F85, ROBOTIQ_2F85_DRIVER, GripDriver
from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.scenario import Scenario, SensorNoise, calibrate_partner
from handover_gym.envs.spaces import (
    GRIP_LADDER_N,
    GRIP_OBS_ENTRIES,
    HOLD_LEVEL,
    OBS,
    OBS_GRIP_COMMAND,
    OBS_GRIP_MEASURED,
    OBS_SIZE,
    PROBE_DEPTH,
    happened,
)
from handover_gym.policies import make_policy
from handover_gym.policies.grip import level_for

V2_ID = "handover_gym/HandOver-v2"
QUIET = SensorNoise(force_std=0.0, torque_std=0.0)


def play(env: HandOverEnv, scenario: Scenario, actions, steps: int = 200) -> list[dict]:  # type: ignore[no-untyped-def]
    _, info = env.reset(seed=0, options={"scenario": scenario})
    infos = [info]
    for k in range(steps):
        _, _, terminated, _, info = env.step(np.array(actions(k, info), dtype=np.int64))
        infos.append(info)
        if terminated:
            break
    return infos


def calibrated(**kw) -> Scenario:  # type: ignore[no-untyped-def]
    return calibrate_partner(np.random.default_rng(0), Scenario(noise=QUIET, **kw))


def test_check_env_and_spaces() -> None:
    env = gym.make(V2_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.MultiDiscrete([4, len(GRIP_LADDER_N)])
    obs, info = env.reset(seed=0)
    assert obs.shape == (OBS_SIZE + 2,) and env.observation_space.contains(obs)
    assert obs[OBS_GRIP_COMMAND] == GRIP_LADDER_N[HOLD_LEVEL] == 35.0
    assert obs[OBS_GRIP_MEASURED] == pytest.approx(35.0, abs=0.5)
    assert info["grip_command"] == 35.0


def test_the_documented_tables_match_the_spaces() -> None:
    doc = handover_v2.__doc__ or ""
    rows = re.findall(r"^\| (\d+) \| (\w+) \| .* \| (\S+) \| (\S+) \|$", doc, re.M)
    assert [(int(i), n, float(lo), float(hi)) for i, n, lo, hi in rows] == [
        (OBS_SIZE + k, e.name, e.low, e.high) for k, e in enumerate(GRIP_OBS_ENTRIES)
    ]
    ladder = re.search(r"grip force per pad \(N\): ([\d., ]+) \(", doc)
    assert ladder is not None
    assert tuple(float(x) for x in ladder.group(1).split(", ")) == GRIP_LADDER_N


def test_same_seed_same_rollout() -> None:
    a, b = gym.make(V2_ID), gym.make(V2_ID)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    for k in range(60):
        action = np.array([k % 4 if k > 40 else 0, (k * 5) % 12])
        ra, rb = a.step(action), b.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2]:
            break


def test_pickle_round_trip() -> None:
    env = HandOverEnv(version="v2", behaviours=("firm_grasp",), frame_skip=10)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.version == handover_v2.V2 and clone._init_kwargs == env._init_kwargs


@pytest.mark.parametrize(
    "action", [0, 1, [0], [0, 12], [4, 0], [-1, 3], [0.0, 9.0], [0, 9, 0], "0 9", None]
)
def test_bad_actions_name_the_expected_form(action) -> None:  # type: ignore[no-untyped-def]
    env = HandOverEnv(version="v2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"two ints \[arm in 0..3, grip level in 0..11\]"):
        env.step(action)


def test_the_driver_takes_commands_at_its_rate_and_follows_with_its_lag() -> None:
    times = np.arange(1, 101) * 0.001
    fast = GripDriver(ROBOTIQ_2F85, 0.001, 35.0).limits(times, 0.0)
    slow = GripDriver(ROBOTIQ_2F85_DRIVER, 0.001, 35.0)
    slow.limits(np.arange(1, 21) * 0.001, 35.0)  # a first command taken at t = 1 ms
    late = slow.limits(times + 0.02, 0.0)  # the next slot of a 15 Hz driver is 66.7 ms
    k = np.arange(1, 101)
    np.testing.assert_allclose(fast, 35.0 * math.exp(-0.001 / ROBOTIQ_2F85.lag_s) ** k)
    assert np.all(late[times + 0.02 < 1 / 15 - 1e-9] == 35.0)
    assert late[-1] < 35.0 and fast[-1] < 1.0
    assert GripDriver(ROBOTIQ_2F85, 0.001, 35.0).clip(1e6) == 235.0


def test_slip_is_physics_a_low_grip_lets_the_object_fall() -> None:
    env = HandOverEnv(version="v2")
    # pad friction 1.0 on two pads: a grip of F per pad holds 2 F of weight (with two rings
    # the rings' collar catches on the pads after a slide of 2 cm: geometry, not friction)
    s = Scenario(behaviour="none", rings=1, noise=QUIET)
    low, enough = level_for(0.25 * s.weight), level_for(0.6 * s.weight)
    assert 2 * GRIP_LADDER_N[low] < s.weight < 2 * GRIP_LADDER_N[enough]
    dropped = play(env, s, lambda k, info: (0, low), steps=100)[-1]
    assert dropped["outcome"] == "dropped"
    held = play(env, s, lambda k, info: (0, enough), steps=100)[-1]
    assert held["outcome"] == ""
    assert held["grip_force"] == pytest.approx(GRIP_LADDER_N[enough], rel=0.05)


def test_a_regrip_catches_the_object_and_is_counted() -> None:
    env = HandOverEnv(version="v2")
    s = Scenario(behaviour="none", noise=QUIET)
    infos = play(env, s, lambda k, info: (0, 0 if 20 <= k < 22 else HOLD_LEVEL), steps=60)
    truth = infos[-1]["truth"]
    assert truth["regrips"] == 1 and infos[-1]["outcome"] == ""
    assert happened(truth["release_complete_time"])  # both pads fell below 2 N, then closed
    assert infos[-1]["grip_force"] == pytest.approx(35.0, rel=0.05)


def test_graded_release_hands_a_firm_grasp_over_without_a_tug() -> None:
    env = HandOverEnv(version="v2", detector=None)
    policy = make_policy("graded-release", detector=None)
    s = calibrated(behaviour="firm_grasp")
    obs, info = env.reset(seed=0, options={"scenario": s})
    policy.reset()
    levels = []
    for _ in range(400):
        action, _ = policy.predict(obs)
        levels.append(int(action[1]))
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    truth = info["truth"]
    assert info["outcome"] == "handed_over"
    assert HOLD_LEVEL > min(lv for lv in levels if lv) > 0  # the grip was lowered first
    delay = truth["release_complete_time"] - truth["first_contact_time"]
    assert 0.2 < delay < 1.0 and truth["regrips"] == 0


def test_a_probe_tugs_the_presented_object_and_returns() -> None:
    env = HandOverEnv(version="v2")
    s = calibrated(behaviour="miss", miss_offset=(0.0, 0.11, 0.0), patience=6.0)
    pinch: list[float] = []
    probed: list[int] = []

    def actions(k: int, info: dict) -> tuple[int, int]:
        pinch.append(float(env.scene.site_pos(env.scene.pinch_site)[0]))
        settled = len(pinch) > 5 and abs(pinch[-1] - pinch[-5]) < 1e-4  # presenting, at rest
        probe = info.get("phase") == "hold" and settled and not probed
        if probe:
            probed.append(k)
        return (1 if probe else 0, HOLD_LEVEL)

    play(env, s, actions, steps=160)
    assert probed, "never presented the object"
    k = probed[0]
    during = np.array(pinch[k : k + 30])
    assert during.min() < pinch[k] - 0.6 * PROBE_DEPTH  # pulled towards the robot (-x)
    assert abs(pinch[k + 45] - pinch[k]) < 0.002  # and back


@pytest.mark.parametrize("policy", ["oracle", "detector-trigger", "never-release"])
def test_the_binary_policies_play_v2_as_hold_then_let_go(policy: str) -> None:
    p = make_policy(policy)
    env = HandOverEnv(version="v2", **p.env_kwargs())
    obs, info = env.reset(seed=3, options={"scenario": calibrated(behaviour="firm_grasp")})
    p.reset()
    seen = set()
    observe = getattr(p, "observe_info", None)  # the oracle reads the ground truth
    for _ in range(400):
        if observe is not None:
            observe(info)
        action, _ = p.predict(obs)
        assert np.shape(action) == (2,)
        seen.add(int(action[1]))
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    assert seen <= {0, HOLD_LEVEL}
    if policy == "never-release":
        assert seen == {HOLD_LEVEL}
    else:
        assert info["outcome"] == "handed_over" and obs[OBS.released][0] == 1.0


def test_the_gripper_option_is_independent_of_the_others() -> None:
    """A force-controlled gripper on HandOver-v0's uncalibrated world: the graded release
    hands a firm grasp over there too."""
    import dataclasses

    from handover_gym.envs.handover_v0 import V0

    env = HandOverEnv(version=dataclasses.replace(V0, name="v0-grip", gripper=ROBOTIQ_2F85))
    policy = make_policy("graded-release", detector=None)
    obs, info = env.reset(seed=0, options={"scenario": Scenario(behaviour="firm_grasp")})
    for _ in range(400):
        obs, _, terminated, _, info = env.step(policy.predict(obs)[0])
        if terminated:
            break
    assert info["outcome"] == "handed_over" and obs.shape == (OBS_SIZE + 2,)


def test_a_partner_with_a_slip_response_tightens_when_the_object_slides() -> None:
    """A weak grasp slips in the partner's fingers as it takes the load; with a slip
    response the partner's grip rises after the latency to hold the weight, without it the
    grip stays below what holds the weight."""
    env = HandOverEnv(version="v2", detector=None)
    base = calibrated(behaviour="weak_grasp", rings=1, grasp_force=2.5)
    grips, limits = {}, {}
    for latency in (None, 0.075):
        s = dataclasses.replace(base, slip_response=latency)
        seen: list[float] = []

        def hold(k: int, info: dict, seen: list[float] = seen) -> tuple[int, int]:
            seen.append(float(env.partner.grip_limits(np.array([info["time"]]))[0]))
            return (0, HOLD_LEVEL)

        infos = play(env, s, hold, steps=250)
        grips[latency] = max(info["truth"]["partner_grip_force"] for info in infos[1:])
        limits[latency] = max(seen)
        assert (env.partner.tighten_time is None) == (latency is None)
    assert not base.grip_holds(limits[None])
    assert base.grip_holds(limits[0.075]) and limits[0.075] <= 38.0
    assert grips[0.075] > 1.5 * grips[None]


def test_the_slip_response_is_drawn_last_and_written_only_when_set() -> None:
    plain = HandOverEnv(version="v2")
    slip = HandOverEnv(version="v2", partner_slip_response=True)
    _, a = plain.reset(seed=11)
    _, b = slip.reset(seed=11)
    assert "slip_response" not in a["scenario"]
    latency = b["scenario"].pop("slip_response")
    assert 0.06 <= latency <= 0.09 and a["scenario"] == b["scenario"]
    assert Scenario.from_dict({**a["scenario"], "slip_response": latency}).slip_response == latency
    with pytest.raises(ValueError, match="calibrated partner"):
        HandOverEnv(version="v0", partner_slip_response=True)
    with pytest.raises(ValueError, match="slip_response"):
        Scenario(slip_response=-1.0)


def test_the_tug_of_war_is_the_partners_pull_while_the_robot_grips() -> None:
    """Never letting go, the partner pulls against the robot's 35 N grip; the graded release
    lets the partner take the object with little pull. The KTH giver and taker pulled 1.96 N."""
    env = HandOverEnv(version="v2", detector=None)
    s = calibrated(behaviour="firm_grasp")
    held = play(env, s, lambda k, info: (0, HOLD_LEVEL), steps=300)[-1]["truth"]
    policy = make_policy("graded-release", detector=None)
    obs, info = env.reset(seed=0, options={"scenario": s})
    for _ in range(300):
        action, _ = policy.predict(obs)
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    graded = info["truth"]
    assert info["outcome"] == "handed_over"
    assert held["tug_peak"] > 10.0 and held["tug_time"] > 0.5
    assert graded["tug_peak"] < 0.5 * held["tug_peak"]
    assert math.isfinite(graded["human_release_time"])
