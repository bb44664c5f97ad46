"""validate-physics rows for Receive-v0's giver: the figures on made-up traces and on KTH, the
rows' pass and fail, one recorded episode."""

from __future__ import annotations

import doctest
import math

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.evaluation.physics_giver as pg
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs.calibration import measure_kth
from handover_gym.envs.receive_spaces import RECEIVE_MAX_EPISODE_STEPS
from handover_gym.policies.receive import ReceiveOraclePolicy


def _trace(release_start: float = 1.0, onset: float = 1.05) -> pg.GiverTrace:
    t = np.arange(0.0, 2.0, 0.001)
    giver = np.where(t < release_start, 20.0, np.clip(20.0 - 50.0 * (t - release_start), 0, None))
    taker = np.where(t >= onset, 10.0, 0.0)
    share = np.clip((t - onset) / 0.5, 0.0, 1.0)
    return pg.GiverTrace(t, giver, taker, taker, share, 5.0)


def test_figures_follow_the_giver_s_release() -> None:
    early, late = pg.giver_figures(_trace(1.0)), pg.giver_figures(_trace(1.1))
    assert early.onset_from_grip_onset == pytest.approx(1.041 - 1.05, abs=1e-9)
    assert late.onset_from_grip_onset - early.onset_from_grip_onset == pytest.approx(0.1, abs=2e-3)
    assert early.release_s == pytest.approx(0.36 - 0.04, abs=2e-3)
    assert early.grip_over_weight == pytest.approx(4.0)
    none = pg.giver_figures(_trace()._replace(taker_onset_signal=np.zeros(2000)))
    assert all(math.isnan(x) for x in none)


def test_kth_figures_are_measure_kth_s() -> None:
    m, f = measure_kth(), pg.kth_giver_figures()
    assert f.onset_from_grip_onset == pytest.approx(m.giver_decline_s - m.taker_onset_s)
    assert f.onset_from_touch == pytest.approx(m.giver_decline_s - m.taker_contact_s)
    assert f.release_s == pytest.approx(m.giver_release_ramp_s)
    assert f.let_go_share == pytest.approx(m.giver_release_share)


def test_rows_pass_inside_and_fail_outside_their_tolerance() -> None:
    kth = pg.kth_giver_figures()
    assert [r.passed for r in pg.giver_rows([kth] * 3, kth)] == [None] + [True] * 4
    late = kth._replace(onset_from_touch=0.08, onset_from_grip_onset=0.04)
    rows = pg.giver_rows([late, late, kth], kth)
    assert [r.passed for r in rows] == [None, False, True, True, True]
    assert "2/3" not in rows[1].quantity and "3/3" in rows[1].quantity
    # the informative row says the robot's touch-to-grip delay beside the KTH taker's
    assert "0.04 s after its first touch" in rows[0].sim and "0.0833 s" in rows[0].reference
    hard = kth._replace(grip_over_weight=5.0, release_s=math.nan)
    rows = pg.giver_rows([hard], kth)
    assert rows[2].passed is False and rows[2].sim == "n/a" and rows[4].passed is False


def test_measure_giver_rejects_no_episodes() -> None:
    with pytest.raises(ValueError, match="episodes"):
        pg.measure_giver(0)


def test_a_recorded_episode_is_the_judge_s() -> None:
    env = gym.make(
        RECEIVE_ENV_ID,
        max_episode_steps=RECEIVE_MAX_EPISODE_STEPS,
        givers=["releases"],
        obstacle_probability=0.0,
    )
    tr = pg.record_episode(env, ReceiveOraclePolicy(), 30_290_000)
    truth = env.unwrapped.judge.truth()
    env.close()
    assert np.all(np.diff(tr.t) > 0)
    touch = float(tr.t[np.argmax(tr.taker_touch_signal > 1.0)])
    assert touch == pytest.approx(truth.robot_touch_time)
    f = pg.giver_figures(tr)
    assert 0.0 < f.release_s < 1.0 and 0.3 < f.let_go_share <= 1.0


def test_doctests() -> None:
    assert doctest.testmod(pg).failed == 0
