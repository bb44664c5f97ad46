"""HandOver-v1's calibrated properties, each checked as a range on seeded episodes.

The v0 tests in ``test_handover_v0.py`` run on v1 as well; these check what v1 adds: the
partner's grip and load transfer, the release's duration, free-standing obstacles, Panda
braking, the sensor's saturation and bandwidth, and the fixed ``info`` structure.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from handover_gym.envs.calibration import GRIP_RISE_S, LOAD_T50_S, PEAK_GRIP_RATIO
from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.handover_v1 import V1_SENSOR
from handover_gym.envs.scenario import Scenario, SensorNoise, calibrate_partner
from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS, OBS, Action

QUIET = SensorNoise(force_std=0.0, torque_std=0.0)


def run(env: HandOverEnv, seed: int, policy, limit: int = 500) -> list[dict]:
    _, info = env.reset(seed=seed)
    infos = [info]
    for _ in range(limit):
        _, _, terminated, truncated, info = env.step(policy(info))
        infos.append(info)
        if terminated or truncated:
            break
    return infos


def hold(info: dict) -> int:
    return Action.CONTINUE


def release_at_half_load(info: dict) -> int:
    return Action.RELEASE if info["truth"]["load_share"] >= 0.5 else Action.CONTINUE


def test_partner_grip_and_load_transfer_follow_the_calibrated_profile() -> None:
    """Each episode's measured grip rise, peak and load transfer against its own drawn
    profile (20 ms sampling, the 1.5 N closing force and the servo's reach allowed for), and
    the drawn profiles inside the cited distributions."""
    env = HandOverEnv(
        version="v1", behaviours=("firm_grasp",), obstacles=("none",), speeds=("normal",)
    )
    for seed in range(4):
        infos = run(env, seed, hold)
        s = env.scenario
        assert s is not None and s.forces is not None
        f = s.forces
        t = np.array([i["time"] for i in infos[1:]])
        grip = np.array([i["truth"]["partner_grip_force"] for i in infos[1:]])
        peak = grip.max()
        t10, t90 = (t[np.argmax(grip >= x * peak)] for x in (0.1, 0.9))
        assert peak == pytest.approx(s.grasp_force, rel=0.1)
        assert abs((t90 - t10) - f.grip_rise_s) <= 0.04 + 0.25 * f.grip_rise_s
        onset = env.partner.touch_time + f.contact_to_grip_s
        t10_load, t50_load, _ = infos[-1]["truth"]["load_transfer_times"]
        assert abs((t50_load - onset) - f.load_t50_s) <= 0.04 + 0.3 * f.load_t50_s
        assert t10_load < t50_load
        # the drawn profile lies inside the calibrated distributions' 99.7 % ranges
        for value, (median, log_sd) in (
            (f.grip_rise_s, GRIP_RISE_S),
            (f.load_t50_s, LOAD_T50_S),
            (f.peak_grip_ratio, PEAK_GRIP_RATIO),
        ):
            scale = s.pace**0.5 if value is not f.peak_grip_ratio else 1.0
            lo, hi = median * math.exp(-3 * log_sd), median * math.exp(3 * log_sd)
            assert lo * scale <= value <= hi * scale


def test_gripper_mass_constant_is_the_models_and_the_payload_estimate_holds_the_object() -> None:
    env = HandOverEnv(version="v1")
    try:
        obs, info = env.reset(seed=3)
        scene = env.scene
        assert sum(scene.model.body_mass[b] for b in scene.gripper_bodies) == pytest.approx(
            GRIPPER_MASS, abs=1e-9
        )
        # the estimated payload minus the known gripper is the object, to the sensor's bias
        object_weight = float(obs[OBS.payload_weight][0]) - GRIPPER_MASS * GRAVITY
        true_weight = Scenario.from_dict(info["scenario"]).weight
        assert object_weight == pytest.approx(true_weight, abs=0.5)
    finally:
        env.close()


def test_release_takes_tens_of_milliseconds_and_is_reported() -> None:
    env = HandOverEnv(version="v1", behaviours=("firm_grasp",), obstacles=("none",))
    infos = run(env, 2, release_at_half_load)
    last = infos[-1]
    assert last["outcome"] == "handed_over"
    duration = last["release_end_time"] - last["release_time"]
    assert 0.005 <= duration <= 0.1, duration
    assert 0.45 <= last["truth"]["share_at_release"] <= 0.8


def test_free_standing_bottle_moves_when_hit() -> None:
    env = HandOverEnv(
        version="v1", behaviours=("firm_grasp",), obstacles=("bottle",), speeds=("fast",)
    )
    adr = env.scene.obstacle_qadr["bottle"]
    for seed in range(6):
        env.reset(seed=seed)
        before = env.scene.data.qpos[adr : adr + 7].copy()
        for _ in range(150):
            _, _, terminated, truncated, info = env.step(Action.CONTINUE)
            if terminated or truncated:
                break
        if "bottle" in info["truth"]["collision_objects"]:
            break
    else:
        pytest.fail("no bottle hit in 6 seeded episodes")
    after = env.scene.data.qpos[adr : adr + 7]
    shifted = np.linalg.norm(after[:3] - before[:3])
    tilted = 2.0 * math.acos(min(1.0, abs(float(np.dot(after[3:], before[3:])))))
    assert shifted > 0.005 or tilted > 0.05, (shifted, tilted)  # it slid, tipped or fell


def test_panda_braking_stops_faster_than_the_tracking_limits() -> None:
    s = Scenario(behaviour="miss", miss_offset=(0.0, 0.11, 0.0), noise=QUIET, patience=6.0)
    times = {}
    for name in ("v0", "v1"):
        env = HandOverEnv(version=name)
        scenario = s
        if env.version.calibrated_partner:
            scenario = calibrate_partner(np.random.default_rng(0), s)
        env.reset(options={"scenario": scenario})
        for _ in range(45):
            env.step(0)
        assert np.abs(env.generator.velocity).max() > 0.05  # tracking the reaching hand
        env.step(Action.STOP)
        steps = 1
        while not env.generator.is_at_rest:
            env.step(0)
            steps += 1
        times[name] = steps * env.control_dt
    assert times["v1"] < 0.5 * times["v0"], times


def test_sensor_saturates_at_its_rated_range_and_flags_overload() -> None:
    env = HandOverEnv(version="v1")
    assert env.wrist is not None
    big = np.zeros((20, 6))
    big[:, 0] = 2000.0  # well beyond the Mini45's 580 N on Fx
    raw, overload = env.wrist.measure(big, np.zeros((20, 6)))
    assert overload and np.abs(raw[:, 0]).max() <= V1_SENSOR.rated_range[0]


def test_no_one_millisecond_spike_passes_the_anti_aliasing_filter() -> None:
    env = HandOverEnv(version="v1")
    assert env.wrist is not None
    spike = np.zeros((40, 6))
    spike[10, 2] = 70.0  # the v0 contact-chatter spike size
    raw, _ = env.wrist.measure(spike, np.zeros((40, 6)))
    assert raw[:, 2].max() < 0.5 * 70.0


def test_info_keeps_one_structure_at_reset_and_every_step() -> None:
    env = HandOverEnv(version="v1", behaviours=("firm_grasp",))
    infos = run(env, 0, release_at_half_load)

    def shape(d: dict) -> dict:
        out = {}
        for k, v in d.items():
            if k in ("ft", "ft_raw", "ft_time"):
                out[k] = ("array", np.asarray(v).shape[1:], np.asarray(v).dtype)
            elif isinstance(v, dict):
                out[k] = shape(v)
            elif isinstance(v, list):
                out[k] = "list"
            else:
                out[k] = type(v)
        return out

    reference = shape(infos[1])
    for info in infos[1:]:
        assert shape(info) == reference
    reset = dict(infos[0])
    assert isinstance(reset.pop("scenario"), dict)  # the scenario: in the reset's info only
    assert shape(reset) == reference  # the reset info too
    assert isinstance(infos[0]["release_time"], float) and infos[0]["release_time"] == math.inf


def test_sync_and_async_vector_envs_agree_infos_included() -> None:
    import gymnasium as gym

    results = {}
    for mode in ("sync", "async"):
        envs = gym.make_vec("handover_gym/HandOver-v1", num_envs=2, vectorization_mode=mode)
        obs, info = envs.reset(seed=[4, 5])
        steps = [(obs, info["ft"], info["truth"]["load_share"])]
        for _ in range(8):
            obs, reward, terminated, truncated, info = envs.step(np.array([0, 2]))
            steps.append(
                (
                    obs,
                    reward,
                    terminated,
                    truncated,
                    info["ft"],
                    info["truth"]["partner_grip_force"],
                )
            )
        envs.close()
        results[mode] = steps
    for a, b in zip(results["sync"], results["async"], strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
