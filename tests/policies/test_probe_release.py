"""The scripted probe-then-release on HandOver-v2: a firm grip resists the probe and is
handed the object; a weak grip does not and the robot keeps it; bad arguments and
observations are refused."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.scenario import Scenario, SensorNoise, calibrate_partner
from handover_gym.envs.spaces import ArmCommand
from handover_gym.policies import make_policy

QUIET = SensorNoise(force_std=0.0, torque_std=0.0)


def episode(behaviour: str, grasp_force: float = 20.0, **kw: object) -> tuple[dict, list[int]]:
    env = HandOverEnv(version="v2", detector=None)
    s = Scenario(behaviour=behaviour, grasp_force=grasp_force, noise=QUIET)
    s = calibrate_partner(np.random.default_rng(0), s)
    policy = make_policy("probe-release", detector=None, **kw)
    obs, info = env.reset(seed=0, options={"scenario": s})
    arms = []
    for _ in range(400):
        action, _ = policy.predict(obs)
        arms.append(int(action[0]))
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return info, arms


def test_a_firm_grip_resists_the_probe_and_is_handed_the_object() -> None:
    info, arms = episode("firm_grasp")
    assert arms.count(ArmCommand.PROBE) == 1
    assert info["outcome"] == "handed_over" and info["truth"]["regrips"] == 0


def test_a_weak_grip_does_not_resist_and_the_robot_keeps_the_object() -> None:
    info, arms = episode("weak_grasp", grasp_force=1.8)  # holds 70 % of the 5.2 N
    assert arms.count(ArmCommand.PROBE) == 1
    assert info["outcome"] == "kept" and info["release_time"] == float("inf")


@pytest.mark.parametrize(
    "kw", [{"probe_share": 2.0}, {"resist_force": "6"}, {"streak": 0}, {"detector": 3}]
)
def test_bad_arguments_are_refused(kw: dict) -> None:
    with pytest.raises(ValueError):
        make_policy("probe-release", **kw)


def test_a_binary_versions_observation_is_refused() -> None:
    with pytest.raises(ValueError, match="grip-commanding"):
        make_policy("probe-release").predict(np.zeros(29))


def _stopped_obs(p_grasp: float, share: float) -> np.ndarray:
    """A v2 observation of an arm stopped before its probe: the detector's call and the
    partner's share (the payload is the gripper plus a 5 N object)."""
    from handover_gym.envs.spaces import (
        DETECTOR_CLASSES,
        GRAVITY,
        GRIPPER_MASS,
        OBS,
        PHASES,
        observation_space,
    )

    obs = np.zeros(observation_space(grip=True).shape, dtype=np.float32)
    gripper = GRIPPER_MASS * GRAVITY
    obs[OBS.payload_weight] = gripper + 5.0
    obs[OBS.held_load] = gripper + 5.0 * (1.0 - share)
    obs[OBS.phase.start + PHASES.index("stop")] = 1.0
    probs = np.full(len(DETECTOR_CLASSES), (1.0 - p_grasp) / (len(DETECTOR_CLASSES) - 1))
    probs[DETECTOR_CLASSES.index("grasp")] = p_grasp
    obs[OBS.detector] = probs
    return obs


def test_a_stopped_arm_falls_back_to_the_detector_trigger_s_release() -> None:
    from handover_gym.policies.probe import FALLBACK_STREAK

    policy = make_policy("probe-release")
    levels = [int(policy.predict(_stopped_obs(0.9, 0.3))[0][1]) for _ in range(FALLBACK_STREAK)]
    assert all(level > 0 for level in levels)  # armed, but the partner carries 30 %: hold
    assert int(policy.predict(_stopped_obs(0.1, 0.8))[0][1]) == 0  # past the 75 % gate: let go


def test_a_stopped_arm_without_a_grasp_call_keeps_the_object() -> None:
    policy = make_policy("probe-release")
    for _ in range(20):  # a bump or a weak grasp: the share can read high, no grasp call
        action, _ = policy.predict(_stopped_obs(0.3, 0.9))
        assert int(action[1]) > 0


def _presenting_obs(share: float, force: tuple[float, float, float]) -> np.ndarray:
    """A v2 observation of a presenting arm (phase ``hold``, no detector call): the partner's
    share of a 5 N object and the wrist's compensated force."""
    from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS, OBS, PHASES, observation_space

    obs = np.zeros(observation_space(grip=True).shape, dtype=np.float32)
    gripper = GRIPPER_MASS * GRAVITY
    obs[OBS.payload_weight] = gripper + 5.0
    obs[OBS.held_load] = gripper + 5.0 * (1.0 - share)
    obs[OBS.phase.start + PHASES.index("hold")] = 1.0
    obs[OBS.wrench.start : OBS.wrench.start + 3] = force
    return obs


def _probing_policy(start: tuple[float, float, float]) -> Any:
    """probe-release presented to a partner carrying 45 % until it probes; the wrist reads
    ``start`` at the probe's start."""
    policy = make_policy("probe-release")
    for _ in range(20):
        action, _ = policy.predict(_presenting_obs(0.45, start))
        if int(action[0]) == ArmCommand.PROBE:
            return policy
    raise AssertionError("no probe")


def test_a_force_that_goes_away_during_the_probe_is_not_a_resistance() -> None:
    # heldout-v2 seed 800035: a fast weak grasp's push at contact (here 7.2 N) settles during
    # the probe; the change reads past resist_force (6 N) as the norm falls: hold on
    policy = _probing_policy((-4.0, 0.0, 6.0))
    for force in ((0.0, 0.0, 0.0), (-4.0, 0.0, -2.0)):  # change 7.2 N, 8 N; norm 0, 4.5 N
        assert int(policy.predict(_presenting_obs(0.3, force))[0][1]) > 0
    # a grip holding the object back adds force: a change of 14 N, the norm up to 8.9 N
    assert int(policy.predict(_presenting_obs(0.6, (-4.0, 0.0, -8.0)))[0][1]) == 0


def test_a_growing_force_past_resist_force_is_a_resistance() -> None:
    policy = _probing_policy((-2.0, 0.0, -0.5))
    assert int(policy.predict(_presenting_obs(0.5, (-3.0, 0.0, -4.0)))[0][1]) > 0  # 3.7 N
    assert int(policy.predict(_presenting_obs(0.7, (-4.0, 0.0, -6.5)))[0][1]) == 0  # 6.3 N
