"""HandOver-v0 and HandOver-v1: API conformance, determinism, documentation, physics and bad
input. Every test runs on both versions (``env_class``); where a calibrated v1 property
changes an expectation, the test says so."""

from __future__ import annotations

import pickle
import re
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs.handover import HandOverEnv, HandOverVersion
from handover_gym.envs.handover_scene import HOME_Q
from handover_gym.envs.handover_v0 import V0
from handover_gym.envs.handover_v1 import V1
from handover_gym.envs.judge import SECURE_HOLD
from handover_gym.envs.scenario import Scenario, SensorNoise, calibrate_partner, sample_scenario
from handover_gym.envs.spaces import OBS, OBS_SIZE, Action, happened

ACTION_CONTINUE, ACTION_RELEASE, ACTION_STOP = Action.CONTINUE, Action.RELEASE, Action.STOP


class Maker(NamedTuple):
    """Builds the env of one version (called like an env class)."""

    version: HandOverVersion
    id: str

    def __call__(self, **kwargs: Any) -> HandOverEnv:
        return HandOverEnv(version=self.version, **kwargs)


MAKERS = (Maker(V0, "handover_gym/HandOver-v0"), Maker(V1, "handover_gym/HandOver-v1"))


@pytest.fixture(params=MAKERS, ids=["v0", "v1"])
def env_class(request: pytest.FixtureRequest) -> Maker:
    return request.param  # type: ignore[no-any-return]


def for_env(env_class: Maker, s: Scenario) -> Scenario:
    """``s`` as the env's sampler would make it: v1 adds a calibrated partner force profile
    (keeping a patience the test set on purpose)."""
    if not env_class.version.calibrated_partner:
        return s
    calibrated = calibrate_partner(np.random.default_rng(0), s)
    if s.patience != Scenario().patience:
        calibrated = Scenario.from_dict({**calibrated.to_dict(), "patience": s.patience})
    return calibrated


QUIET = SensorNoise(force_std=0.0, torque_std=0.0)


def episode(
    env_class: Maker, scenario: Scenario, policy, max_steps: int = 500, **kwargs
) -> tuple[dict, list]:
    env = env_class(**kwargs)
    env.reset(seed=0, options={"scenario": for_env(env_class, scenario)})
    infos = []
    info: dict = {}
    for _ in range(max_steps):
        _, _, terminated, truncated, info = env.step(policy(env, info))
        infos.append(info)
        if terminated or truncated:
            break
    return info, infos


def oracle(env: HandOverEnv, info: dict) -> int:
    """Release 0.1 s after the secure grasp (test helper; reads ground truth)."""
    secure = info.get("truth", {}).get("secure_grasp_time")
    if happened(secure) and info["time"] >= secure + 0.1:
        return ACTION_RELEASE
    return ACTION_CONTINUE


def release_at_contact(env: HandOverEnv, info: dict) -> int:
    contact = info.get("truth", {}).get("first_contact_time")
    return ACTION_RELEASE if happened(contact) else ACTION_CONTINUE


def never(env: HandOverEnv, info: dict) -> int:
    return ACTION_CONTINUE


# ---------------------------------------------------------------------------------- API
def test_check_env(env_class: Maker) -> None:
    env = gym.make(env_class.id)
    check_env(env.unwrapped, skip_render_check=True)


def test_make_and_spaces(env_class: Maker) -> None:
    env = gym.make(env_class.id)
    assert env.observation_space.shape == (OBS_SIZE,)
    assert env.action_space.n == 4
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    # v0: no samples at reset; v1: the last period measured at rest before the episode
    # the static window's last period, measured by the sensor model before the episode
    assert info["ft"].shape == ((20, 6) if env_class.version.sensor is not None else (0, 6))
    obs, _, _, _, info = env.step(0)
    assert info["ft"].shape == (20, 6)
    assert info["ft_raw"].shape == (20, 6)
    assert set(info["truth"]) >= {"first_contact_time", "secure_grasp_time", "collision_times"}
    assert "reward_outcome" in info and "reward_delay" in info and "reward_force" in info


def test_same_seed_same_rollout(env_class: Maker) -> None:
    a, b = gym.make(env_class.id), gym.make(env_class.id)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    for k in range(60):
        action = [0, 0, 0, 2][k % 4] if k > 40 else 0
        ra = a.step(action)
        rb = b.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(ra[4]["ft"], rb[4]["ft"])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            break


def test_different_seeds_differ(env_class: Maker) -> None:
    env = env_class()
    _, i1 = env.reset(seed=1)
    _, i2 = env.reset(seed=2)
    assert i1["scenario"] != i2["scenario"]


def test_pickle_round_trip_keeps_arguments(env_class: Maker) -> None:
    env = env_class(
        behaviours=("firm_grasp",), speeds=("fast",), rings=(2,), max_velocity=1.2, frame_skip=10
    )
    clone = pickle.loads(pickle.dumps(env))
    assert clone._init_kwargs == env._init_kwargs
    _, info = clone.reset(seed=5)
    assert info["scenario"]["behaviour"] == "firm_grasp"
    assert info["scenario"]["rings"] == 2
    _, _, _, _, info = clone.step(0)
    assert info["ft"].shape == (10, 6)
    oa, _ = env.reset(seed=5)
    ob, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(oa, ob)


def test_scenario_replay_is_exact(env_class: Maker) -> None:
    env = env_class()
    _, info = env.reset(seed=21)
    scenario = Scenario.from_dict(info["scenario"])
    first = [env.step(0)[4]["ft"] for _ in range(30)]
    env.reset(seed=999, options={"scenario": scenario})
    second = [env.step(0)[4]["ft"] for _ in range(30)]
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)


def test_scenario_json_round_trip(env_class: Maker) -> None:
    rng = np.random.default_rng(0)
    env = env_class()
    for _ in range(20):
        s = sample_scenario(rng, env.distribution)
        assert Scenario.from_json(s.to_json()) == s


# ---------------------------------------------------------------------------------- docs
def _documented_rows(env_class: Maker) -> list[tuple[int, int, str, float, float]]:
    doc = HandOverEnv.__doc__ or ""
    section = doc.split("## Observation Space", 1)[1].split("## Rewards", 1)[0]
    rows = []
    for line in section.splitlines():
        m = re.match(
            r"\s*\|\s*(\d+)(?:-(\d+))?\s*\|\s*(\w+)\s*\|.*\|\s*(\S+)\s*\|\s*(\S+)\s*\|$", line
        )
        if m:
            lo = int(m.group(1))
            hi = int(m.group(2) or lo)
            rows.append((lo, hi, m.group(3), float(m.group(4)), float(m.group(5))))
    return rows


def test_documented_observation_table_matches_space(env_class: Maker) -> None:
    rows = _documented_rows(env_class)
    env = env_class()
    space = env.observation_space
    covered = []
    for lo, hi, name, low, high in rows:
        assert getattr(OBS, name) == slice(lo, hi + 1), name
        np.testing.assert_allclose(space.low[lo : hi + 1], low, rtol=1e-6, err_msg=name)
        np.testing.assert_allclose(space.high[lo : hi + 1], high, rtol=1e-6, err_msg=name)
        covered.extend(range(lo, hi + 1))
    assert sorted(covered) == list(range(space.shape[0]))
    assert set(OBS._fields) == {r[2] for r in rows}


# ---------------------------------------------------------------------------------- physics
@pytest.mark.parametrize("rings", [0, 1, 2])
def test_static_wrist_force_is_the_weight(env_class: Maker, rings: int) -> None:
    env = env_class()
    env.reset(
        options={
            "scenario": for_env(env_class, Scenario(behaviour="none", rings=rings, noise=QUIET))
        }
    )
    _, _, _, _, info = env.step(0)
    scene = env.scene
    gripper_mass = float(scene.model.body_mass[scene.gripper_bodies].sum())
    expected = (gripper_mass + 0.529 + 0.227 * rings) * 9.81
    raw = info["ft_raw"]
    measured = float(np.linalg.norm(raw[:, :3], axis=1).mean())
    assert measured == pytest.approx(expected, rel=0.01)
    # after inertial compensation nothing is left but numerical dust
    assert np.abs(info["ft"][:, :3]).max() < 0.05 * expected


def test_inertial_compensation_while_moving(env_class: Maker) -> None:
    """Before the partner touches anything, the compensated wrench stays near zero although
    the raw sensor swings with the arm's accelerations."""
    s = Scenario(behaviour="firm_grasp", speed="fast", reach_duration=0.65, noise=QUIET)
    _, infos = episode(env_class, s, never, max_steps=60)
    contact = next(i["truth"]["first_contact_time"] for i in infos[::-1])
    free = [i for i in infos if not happened(contact) or i["time"] < contact - 0.05]
    raw = np.concatenate([i["ft_raw"][:, :3] for i in free])
    comp = np.concatenate([i["ft"] for i in free])
    swing = np.ptp(np.linalg.norm(raw, axis=1))
    assert swing > 1.0  # the arm really accelerates
    if env_class.version.sensor is None:  # v0: exact payload and motion
        assert np.abs(comp[:, :3]).max() < 0.1 * swing
        assert np.abs(comp[:, :3]).max() < 0.5
    else:  # v1: estimated payload and motion (16 ms lag): a residual of the swing remains
        assert np.abs(comp[:, :3]).max() < 0.3 * swing
        assert np.sqrt(np.mean(comp[:, :3] ** 2)) < 0.1 * swing


def test_firm_grasp_then_release_hands_over(env_class: Maker) -> None:
    s = Scenario(behaviour="firm_grasp", grasp_force=25.0, noise=QUIET)
    info, _infos = episode(env_class, s, oracle)
    assert info["outcome"] == "handed_over", info["truth"]
    truth = info["truth"]
    assert happened(truth["first_contact_time"])
    assert truth["secure_grasp_time"] >= truth["first_contact_time"]
    assert info["release_time"] >= truth["secure_grasp_time"]


@pytest.mark.parametrize("behaviour", ["bump", "weak_grasp", "miss"])
def test_release_without_secure_grasp_drops(env_class: Maker, behaviour: str) -> None:
    s = Scenario(behaviour=behaviour, grasp_force=2.0, miss_offset=(0.0, 0.1, 0.0), noise=QUIET)

    def release_late(env: HandOverEnv, info: dict) -> int:
        # release once the partner has come and closed (or bumped)
        truth = info.get("truth", {})
        t = info.get("time", 0.0)
        ready = s.reach_start + s.reach_duration + 0.6
        return ACTION_RELEASE if t > ready or truth.get("first_contact_time") else 0

    info, _ = episode(env_class, s, release_late)
    assert info["outcome"] == "dropped", info["truth"]
    assert not happened(info["truth"]["secure_grasp_time"])


def test_never_releasing_a_firm_grasp_is_a_timeout(env_class: Maker) -> None:
    s = Scenario(behaviour="firm_grasp", grasp_force=25.0, noise=QUIET)
    info, _ = episode(env_class, s, never)
    assert info["outcome"] == "timeout"


def test_no_partner_is_kept(env_class: Maker) -> None:
    info, _ = episode(env_class, Scenario(behaviour="none", noise=QUIET), never)
    assert info["outcome"] == "kept"


@pytest.mark.parametrize("obstacle", ["bottle", "box", "table"])
def test_obstacle_collision_shows_a_transient(env_class: Maker, obstacle: str) -> None:
    s = Scenario(behaviour="none", obstacle=obstacle, reach_start=0.2, speed="fast")
    s = Scenario(**{**s.__dict__, "behaviour": "firm_grasp"})
    info, infos = episode(env_class, s, never)
    truth = info["truth"]
    assert obstacle in truth["collision_objects"], truth
    t_hit = truth["collision_times"][truth["collision_objects"].index(obstacle)]
    ft = np.concatenate([i["ft"] for i in infos])
    times = np.concatenate([i["ft_time"] for i in infos])
    before = ft[(times < t_hit - 0.1) & (times > t_hit - 0.6), :3]
    after = ft[(times >= t_hit) & (times < t_hit + 0.3), :3]
    noise = np.linalg.norm(before - before.mean(axis=0), axis=1).std()
    peak = np.linalg.norm(after - before.mean(axis=0), axis=1).max()
    assert peak > 10 * max(noise, 0.1), (peak, noise)
    assert info["outcome"] == "collision_unhandled"


def test_stopping_after_a_collision_is_handled(env_class: Maker) -> None:
    s = Scenario(behaviour="firm_grasp", obstacle="bottle", reach_start=0.2, speed="fast")

    def stop_on_hit(env: HandOverEnv, info: dict) -> int:
        return ACTION_STOP if info.get("truth", {}).get("collision_times") else 0

    info, _ = episode(env_class, s, stop_on_hit)
    assert info["outcome"] == "collision_handled"
    assert info["stop_time"] - info["truth"]["collision_times"][0] < 0.05


def test_brake_respects_limits_and_retract_returns_home(env_class: Maker) -> None:
    env = env_class(max_velocity=1.5, max_acceleration=5.0, max_jerk=50.0)
    # a partner who misses: the arm tracks its hand, and nobody holds the object on the way back
    s = Scenario(behaviour="miss", miss_offset=(0.0, 0.11, 0.0), noise=QUIET, patience=6.0)
    env.reset(options={"scenario": for_env(env_class, s)})
    scene = env.scene
    q0 = scene.data.qpos[scene.arm_qadr].copy()
    qs = []
    for _ in range(45):  # tracking the reaching hand
        env.step(0)
        qs.append(env.generator.position.copy())
    moving = np.abs(env.generator.velocity).max()
    assert moving > 0.05
    env.step(ACTION_STOP)
    for _ in range(40):
        env.step(0)
        qs.append(env.generator.position.copy())
    assert env.generator.is_at_rest
    assert np.abs(scene.data.qvel[scene.arm_dadr]).max() < 0.02
    env.step(3)  # retract
    for _ in range(300):
        _, _, term, trunc, _ = env.step(0)
        if term or trunc or env.generator.is_at_rest:
            break
    for _ in range(25):
        env.step(0)
    err = np.abs(scene.data.qpos[scene.arm_qadr] - q0).max()
    assert err < 5e-3, err
    assert np.abs(env.generator.position - np.array(HOME_Q)).max() < 1e-3


# ---------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"behaviours": ("firm_grasp", "juggle")}, "behaviours"),
        ({"speeds": ("warp",)}, "speeds"),
        ({"rings": (3,)}, "rings"),
        ({"rings": (-1,)}, "rings"),
        ({"orientations": ("sideways",)}, "orientations"),
        ({"obstacles": ("wall",)}, "obstacles"),
        ({"max_velocity": -1.0}, "max_velocity"),
        ({"max_jerk": float("nan")}, "max_jerk"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_arguments_name_themselves(env_class: Maker, kwargs: dict, word: str) -> None:
    with pytest.raises((ValueError, TypeError), match=word):
        env_class(**kwargs)


def test_bad_actions(env_class: Maker) -> None:
    env = env_class()
    env.reset(seed=0)
    for bad in (4, -1, 1.5, "release", None):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


@pytest.mark.parametrize(
    "change, word",
    [
        ({"rings": 5}, "rings"),
        ({"grasp_force": float("nan")}, "grasp_force"),
        ({"grasp_force": -2.0}, "grasp_force"),
        ({"behaviour": "dance"}, "behaviour"),
    ],
)
def test_bad_scenarios(env_class: Maker, change: dict, word: str) -> None:
    d = Scenario().to_dict()
    d.update(change)
    env = env_class()
    with pytest.raises((ValueError, TypeError), match=word):
        env.reset(options={"scenario": d})


def test_scenario_dict_missing_or_extra_fields() -> None:
    d = Scenario().to_dict()
    del d["speed"]
    with pytest.raises(ValueError, match="missing fields \\['speed'\\]"):
        Scenario.from_dict(d)
    d = Scenario().to_dict()
    d["colour"] = "red"
    with pytest.raises(ValueError, match="unknown fields \\['colour'\\]"):
        Scenario.from_dict(d)


def test_unknown_reset_option(env_class: Maker) -> None:
    with pytest.raises(ValueError, match="scenery"):
        env_class().reset(options={"scenery": 1})


# ---------------------------------------------------------------------------------- contract
def test_each_observation_block_holds_what_it_says(env_class: Maker) -> None:
    env = env_class(behaviours=("firm_grasp",))
    env.reset(seed=4)
    for k in range(80):
        action = Action.RELEASE if k == 70 else Action.CONTINUE
        obs, _, terminated, _, info = env.step(action)
        ft = info["ft"]
        np.testing.assert_allclose(obs[OBS.wrench], ft[-1], rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(obs[OBS.wrench_mean], ft.mean(axis=0), rtol=1e-6, atol=1e-4)
        peak = np.linalg.norm(ft[:, :3], axis=1).max()
        assert obs[OBS.force_peak][0] == pytest.approx(peak, rel=1e-6)
        assert info["peak_force"] == pytest.approx(peak)
        torque = np.linalg.norm(ft[:, 3:], axis=1).max()
        assert obs[OBS.torque_peak][0] == pytest.approx(torque, rel=1e-5, abs=1e-6)
        assert obs[OBS.time][0] == pytest.approx(info["time"])
        phase = np.zeros(4)
        phase[["track", "hold", "stop", "retract"].index(info["phase"])] = 1.0
        np.testing.assert_array_equal(obs[OBS.phase], phase)
        assert obs[OBS.released][0] == float(happened(info["release_time"]))
        np.testing.assert_array_equal(obs[OBS.detector], 0.0)  # no detector
        if terminated:
            break
    # after the release the robot no longer counts the object in its payload
    gripper_only = obs[OBS.payload_weight][0]
    assert 0.0 < gripper_only < Scenario().weight + 20.0
    assert 0.0 < obs[OBS.gripper_opening][0] <= 0.2


def test_reward_terms_on_a_noise_free_hand_over(env_class: Maker) -> None:
    s = Scenario(behaviour="firm_grasp", noise=QUIET)
    env = env_class()
    env.reset(seed=0, options={"scenario": for_env(env_class, s)})
    info: dict = {}
    total, delays, steps = 0.0, [], 0
    released = False
    while True:
        secure = info.get("truth", {}).get("secure_grasp_time")
        release = happened(secure) and info["time"] >= secure + 0.1 and not released
        _, reward, terminated, truncated, info = env.step(1 if release else 0)
        released = released or release
        steps += 1
        terms = info["reward_outcome"] + info["reward_delay"] + info["reward_force"]
        assert reward == pytest.approx(terms)
        assert info["reward_force"] == pytest.approx(-0.01 * max(0.0, info["peak_force"] - 20.0))
        delays.append(info["reward_delay"])
        total += reward
        if terminated or truncated:
            break
    assert info["outcome"] == "handed_over" and info["reward_outcome"] == 1.0
    paid = [d for d in delays if d != 0.0]
    assert all(d == pytest.approx(-0.02) for d in paid)
    # paid from the step the grasp is known secure (SECURE_HOLD after its start) until the
    # release 0.1 s after its start: 0.05 s, plus up to two periods of step alignment
    assert 0.1 - SECURE_HOLD - 1e-9 <= 0.02 * len(paid) <= 0.1 - SECURE_HOLD + 0.04 + 1e-9


def test_bundled_detector_decides_at_50_hz_into_the_observation(
    env_class: Maker,
) -> None:
    env = env_class(detector="wpt-rvm", behaviours=("firm_grasp",))
    env.reset(seed=1)
    times: list[float] = []
    for _ in range(70):
        obs, _, terminated, _, info = env.step(0)
        decided = info["detector"]
        times += decided["times"]
        if decided["probabilities"]:
            np.testing.assert_allclose(obs[OBS.detector], decided["probabilities"][-1], atol=1e-6)
            assert sum(decided["probabilities"][-1]) == pytest.approx(1.0, abs=1e-6)
        else:
            assert times or not obs[OBS.detector].any()  # zeros before the first decision
        if terminated:
            break
    assert times[0] >= 1.0  # the first decision needs a full 1024-sample window
    np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-9)


def test_two_envs_never_share_a_detector(env_class: Maker) -> None:
    a = env_class(detector="wpt-rvm")
    given = a.detector
    b = env_class(detector=given)
    c = env_class(detector="wpt-rvm")
    assert a.detector is not b.detector and a.detector is not c.detector
    a.reset(seed=2)
    b.reset(seed=2)
    for _ in range(60):
        a.step(0)  # only a moves
    b_obs, *_ = b.step(0)
    fresh = env_class(detector="wpt-rvm")
    fresh.reset(seed=2)
    f_obs, *_ = fresh.step(0)
    np.testing.assert_array_equal(b_obs, f_obs)


def test_reset_plays_the_scenario_draw_scenario_gives(env_class: Maker) -> None:
    from handover_gym.envs.scenario import draw_scenario

    env = env_class(behaviours=("bump", "miss"), rings=(2,))
    dist = HandOverEnv.scenario_distribution(
        version=env_class.version, behaviours=("bump", "miss"), rings=(2,)
    )
    for seed in (0, 5, 99):
        _, info = env.reset(seed=seed)
        assert info["scenario"] == draw_scenario(seed, dist).to_dict()


def test_time_limit_comes_from_gym_make_and_the_judge_gives_the_outcome(
    env_class: Maker,
) -> None:
    s = Scenario(behaviour="firm_grasp", noise=QUIET, patience=9.0)
    for limit in (150, 700):
        env = gym.make(env_class.id, max_episode_steps=limit)
        env.reset(seed=0, options={"scenario": for_env(env_class, s)})
        n = 0
        while True:
            _, _, terminated, truncated, info = env.step(0)
            n += 1
            if terminated or truncated or n >= 1000:
                break
        if limit == 150:  # cut before the partner gave up: the judge's verdict for a cut
            assert truncated and n == 150 and not info["outcome"]
            assert env.unwrapped.outcome_at_time_limit() == "timeout"
        else:  # a longer limit than the registration's 500 steps is honoured
            assert terminated and info["outcome"] == "timeout" and 500 < n < 700
