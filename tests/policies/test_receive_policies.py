"""Receive-v0's scripted rules: the open gripper's hit, the soft close, the plateau pull and the
give-back, on made-up observations; one training-block bottle episode the 15 N rule missed."""

from __future__ import annotations

import doctest

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.envs  # noqa: F401 (registers the ids)
import handover_gym.policies.receive as rp
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs.receive_spaces import (
    RECEIVE_MAX_EPISODE_STEPS,
    RECEIVE_OBS,
    RECEIVE_OBS_SIZE,
    RECEIVE_PHASES,
    ReceiveArm,
)
from handover_gym.envs.spaces import BIDULE_MASS, GRAVITY, GRIP_LADDER_N
from handover_gym.evaluation.receive import play_episode


def _obs(
    *,
    t: float = 0.5,
    rel: tuple[float, float, float] = (0.2, 0.0, 0.0),
    force: tuple[float, float, float] = (0.0, 0.0, 0.0),
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0),
    command: float = 0.0,
    opening: float = 0.094,
    carried: float = 0.0,
    phase: str = "approach",
    collision: float = 0.0,
) -> np.ndarray:
    obs = np.zeros(RECEIVE_OBS_SIZE)
    obs[RECEIVE_OBS.time] = t
    obs[RECEIVE_OBS.object_rel] = rel
    obs[RECEIVE_OBS.wrench_mean] = (*force, *torque)
    obs[RECEIVE_OBS.grip_command] = command
    obs[RECEIVE_OBS.gripper_opening] = opening
    obs[RECEIVE_OBS.payload_weight] = 10.0
    obs[RECEIVE_OBS.held_load] = 10.0 + carried
    obs[RECEIVE_OBS.phase.start + RECEIVE_PHASES.index(phase)] = 1.0
    obs[RECEIVE_OBS.detector.start] = collision
    return obs


@pytest.mark.parametrize(
    ("kwargs", "rate", "hit"),
    [
        ({}, 0.0, False),  # quiet, far
        ({"force": (0.0, 1.2, 0.0)}, 20.0, False),  # the approach's largest quiet reading
        ({"force": (0.0, 3.0, 0.0)}, 0.0, True),  # a light bottle hit, far
        ({"force": (0.0, 1.2, 0.0)}, 80.0, True),  # a fast change, far
        ({"torque": (0.3, 0.0, 0.0)}, 0.0, True),  # a hit on a finger, far
        ({"collision": 0.9}, 0.0, True),  # the detector says so, far
        ({"rel": (0.01, 0.0, 0.0), "force": (0.0, 14.0, 0.0)}, 500.0, False),  # the object
        ({"rel": (0.01, 0.0, 0.0), "force": (0.0, 16.0, 0.0)}, 0.0, True),  # a hard hit, near
    ],
)
def test_open_gripper_hit(kwargs: dict, rate: float, hit: bool) -> None:
    assert rp.open_gripper_hit(_obs(**kwargs), rate) is hit


def test_a_light_far_hit_stops_for_good_but_not_with_the_gripper_closed() -> None:
    p = rp.ScriptedReceivePolicy()
    assert p.predict(_obs(t=0.5))[0].tolist() == [int(ReceiveArm.APPROACH), 0]
    # the force's change, 0.0 -> 1.5 N in 20 ms (75 N/s), is a hit far from the object
    assert p.predict(_obs(t=0.52, force=(0.0, 1.5, 0.0)))[0][0] == ReceiveArm.STOP
    assert p.predict(_obs(t=0.54))[0][0] == ReceiveArm.STOP  # latched
    closed = rp.ScriptedReceivePolicy()
    closed.predict(_obs(t=0.5, rel=(0.001, 0.0, 0.0)))  # closes
    action = closed.predict(_obs(t=0.52, rel=(0.05, 0, 0), force=(0, 3.0, 0), command=3.0))[0]
    assert action[0] == ReceiveArm.APPROACH  # a closed gripper's force is the object's


def test_the_close_is_soft_until_the_fingers_stop_then_ramps_to_the_hold() -> None:
    p = rp.ScriptedReceivePolicy()
    near = (0.001, 0.0, 0.0)
    levels = [int(p.predict(_obs(t=0.5, rel=near))[0][1])]
    soft = GRIP_LADDER_N[rp.SOFT_LEVEL]
    t, opening = 0.52, 0.094
    for _ in range(5):  # the fingers close about 1.3 mm a period
        opening -= 0.0013
        levels.append(int(p.predict(_obs(t=t, rel=near, command=soft, opening=opening))[0][1]))
        t += 0.02
    assert levels == [rp.SOFT_LEVEL] * 6
    for _ in range(rp.CLOSE_LEVEL - rp.SOFT_LEVEL + 1):  # both pads on: the fingers stand
        levels.append(int(p.predict(_obs(t=t, rel=near, command=soft, opening=opening))[0][1]))
        t += 0.02
    assert levels[6:] == [*range(rp.SOFT_LEVEL + 1, rp.CLOSE_LEVEL + 1), rp.CLOSE_LEVEL]


def _closed_policy() -> tuple[rp.ScriptedReceivePolicy, float]:
    p = rp.ScriptedReceivePolicy()
    p.predict(_obs(t=0.5, rel=(0.001, 0.0, 0.0)))
    return p, 0.52


def test_the_pull_waits_for_the_load_to_stop_changing() -> None:
    p, t = _closed_policy()
    share = p.carry_share * BIDULE_MASS * GRAVITY
    arms = []
    # the giver's release: the load rises 0.2 N a period past the share, then stands
    loads = [share - 0.4 + 0.2 * k for k in range(6)] + [share + 0.6] * 4
    for load in loads:
        arms.append(int(p.predict(_obs(t=t, rel=(0.001, 0, 0), command=35.0, carried=load))[0][0]))
        t += 0.02
    first = arms.index(int(ReceiveArm.RETRACT))
    assert first == 5 + rp.PLATEAU_PERIODS  # the first period with a flat window
    assert loads[first] == loads[first - rp.PLATEAU_PERIODS]


def test_a_flat_load_below_the_share_is_no_pull() -> None:
    p, t = _closed_policy()
    low = 0.5 * BIDULE_MASS * GRAVITY
    for _ in range(6):
        action = p.predict(_obs(t=t, rel=(0.001, 0, 0), command=35.0, carried=low))[0]
        t += 0.02
        assert action[0] == ReceiveArm.APPROACH


@pytest.mark.parametrize(
    ("force", "gives_back"),
    [((0.0, 0.0, -6.0), True), ((0.0, 8.0, 0.0), False), ((0.0, 0.0, 6.0), False)],
)
def test_give_back_reads_the_pull_along_the_approach_axis(
    force: tuple[float, float, float], gives_back: bool
) -> None:
    p, t = _closed_policy()
    action = p.predict(_obs(t=t, rel=(0.001, 0, 0), command=35.0, force=force))[0]
    assert (action.tolist() == [int(ReceiveArm.RETRACT), 0]) is gives_back


def test_bad_arguments_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="carry_share"):
        rp.ScriptedReceivePolicy(carry_share=0.0)
    with pytest.raises(ValueError, match="shape"):
        rp.ScriptedReceivePolicy().predict(np.zeros(3))


def test_a_light_bottle_hit_is_handled() -> None:
    """Training seed 30200010 (never_releases, a bottle; ``receive-training``): the gripper
    tips the bottle at 4.6 N, which the 15 N rule did not feel (collision_unhandled)."""
    env = gym.make(
        RECEIVE_ENV_ID,
        max_episode_steps=RECEIVE_MAX_EPISODE_STEPS,
        givers=["never_releases"],
        obstacles=["bottle"],
        obstacle_probability=1.0,
    )
    result = play_episode(env, rp.ScriptedReceivePolicy(), 30_200_010)
    env.close()
    assert result.collided and result.outcome == "collision_handled"


def test_doctests() -> None:
    assert doctest.testmod(rp).failed == 0
