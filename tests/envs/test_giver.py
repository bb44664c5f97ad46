"""Receive-v0's giver: its grip against the KTH giver's, its release onset at the robot's
first touch, and its slip response (the controller alone, then one episode)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_gym.envs import giver as gv
from handover_gym.envs.calibration import (
    GIVER_DECLINE_DROP_N,
    GRIP_THRESHOLD_N,
    KTH_PROFILE,
    measure_kth,
)
from handover_gym.envs.partner import SLIP_RISE_S
from handover_gym.envs.receive import ReceiveEnv
from handover_gym.envs.receive_scenario import ReceiveDistribution, draw_receive_scenario
from handover_gym.evaluation.physics_giver import SEED_OFFSET
from handover_gym.evaluation.seeds import seed_range
from handover_gym.policies.receive import ReceiveOraclePolicy


def _giver(seed: int = 3, giver: str = "releases") -> gv.GiverController:
    scenario = draw_receive_scenario(
        np.random.default_rng(seed), ReceiveDistribution.create(givers=(giver,))
    )
    rest, exchange = np.zeros(3), np.array([0.3, 0.0, 0.0])
    return gv.GiverController(scenario, rest, exchange, lift_per_newton=1e-3)


def _present(g: gv.GiverController) -> float:
    """Run the controller until it presents; the time it does (s)."""
    t = 0.0
    while g.phase != "present":
        g.update(t, None, g.weight)
        t += 0.02
    return t


def test_the_hold_is_the_kth_giver_s_ratio_at_the_profile_s_centre() -> None:
    g = _giver()
    ratio = measure_kth().giver_hold_ratio
    expected = ratio * g.forces.hold_force_n(g.weight) / KTH_PROFILE.hold_force_n(1.0)
    assert g.hold == pytest.approx(min(expected, gv.MAX_PEAK_GRIP))
    assert 2.0 < ratio < 2.7  # KTH: 18.4 N on the 7.85 N baton


def test_the_release_drops_2_n_at_the_touch_then_reaches_2_n_after_the_kth_ramp() -> None:
    g = _giver()
    t = _present(g)
    touch = t + 0.005
    g.update(t + 0.02, touch, 0.0)  # the touch read at the period's end; nothing felt
    assert g.phase == "release" and g.release_start == pytest.approx(touch)
    hold, ramp = g.hold, g.release_ramp
    times = touch + np.array([0.0, gv.DECLINE_S, gv.DECLINE_S + ramp, gv.DECLINE_S + 2 * ramp])
    limits = g.grip_limits(times)
    assert limits[0] == pytest.approx(hold)
    assert limits[1] == pytest.approx(hold - GIVER_DECLINE_DROP_N)
    assert limits[2] == pytest.approx(GRIP_THRESHOLD_N)
    assert limits[3] == pytest.approx(0.0)
    assert ramp == pytest.approx(measure_kth().giver_release_ramp_s)


def test_the_release_never_falls_below_what_the_felt_load_needs() -> None:
    g = _giver()
    t = _present(g)
    g.update(t + 0.02, t, g.weight)  # it still feels the whole weight
    floor = gv.GRIP_MARGIN * g.weight / gv.grip_capacity(1.0)
    assert g.grip_limits(np.array([t + 2.0]))[0] == pytest.approx(min(floor, g.hold))


def test_a_slip_raises_the_hold_after_the_latency_once_at_a_time() -> None:
    g = _giver(giver="never_releases")
    t = _present(g)
    hold = g.hold
    g.slipped(t)
    g.slipped(t + 0.01)  # a rise is under way: ignored
    start = t + gv.SLIP_LATENCY_S
    assert g.slips == [pytest.approx(start)]
    limits = g.grip_limits(np.array([start, start + SLIP_RISE_S / 2, start + SLIP_RISE_S]))
    high = min(gv.SLIP_GRIP_GAIN * hold, gv.MAX_PEAK_GRIP)
    assert limits == pytest.approx([hold, (hold + high) / 2, high])
    g.update(start + SLIP_RISE_S, None, g.weight)
    assert g.hold == pytest.approx(high)


def test_no_slip_response_once_the_release_started() -> None:
    g = _giver()
    t = _present(g)
    g.update(t + 0.02, t, g.weight)
    g.slipped(t + 0.03)
    assert g.slips == [] and not g.gripping


def test_a_horizontal_object_turning_in_the_kth_grip_makes_the_giver_tighten() -> None:
    """The physics rows' seed 12 (slow, one ring, horizontal): at the KTH giver's 2.35 x the
    weight the object turns in the hand and drifts out of the robot's reach unless the giver
    tightens; with the slip response it is handed over."""
    env = ReceiveEnv(givers=("releases",), speeds=("slow",), obstacle_probability=0.0)
    seed = seed_range("receive-training").seeds.start + SEED_OFFSET + 12
    obs, info = env.reset(seed=seed)
    assert env.scenario is not None and env.scenario.base.orientation == "horizontal"
    policy = ReceiveOraclePolicy()
    policy.reset()
    policy.observe_info(info)
    for _ in range(500):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        policy.observe_info(info)
        if terminated or truncated:
            break
    assert env.giver.slips and info["outcome"] == "received"
