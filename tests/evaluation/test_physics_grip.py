"""validate-physics rows of a grip-commanding version: the pure measurements on made-up
signals, each group's rows passing and failing on made-up figures, and one short env run."""

from __future__ import annotations

import doctest
import math

import mujoco
import numpy as np
import pytest

from handover_gym.envs.handover_scene import HandOverScene
from handover_gym.envs.spaces import GRIP_LADDER_N, HOLD_LEVEL
from handover_gym.evaluation import physics_grip as pg


def _passed(rows: list) -> list:  # type: ignore[type-arg]
    return [r.passed for r in rows]


def test_doctests() -> None:
    assert doctest.testmod(pg, raise_on_error=False).failed == 0


def test_step_response_finds_the_delay_and_the_time_constant_of_either_sign() -> None:
    t = np.arange(1, 301) * 0.001
    up = np.where(t > 0.05, 5.0 + 30.0 * (1.0 - np.exp(-(t - 0.05) / 0.02)), 5.0)
    delay, t63 = pg.step_response(t, up, 0.02, 5.0, 35.0)
    assert delay == pytest.approx(0.031, abs=1e-9) and t63 == pytest.approx(0.050, abs=1e-3)
    down = 40.0 - up
    assert pg.step_response(t, down, 0.02, 35.0, 5.0) == (delay, t63)
    assert all(math.isnan(x) for x in pg.step_response(t, np.full(300, 5.0), 0.0, 5.0, 35.0))


def test_the_friction_prediction_and_the_holding_level() -> None:
    # the bare object, one and two rings (0.529 + k 0.227 kg)
    weights = [9.81 * (0.529 + 0.227 * k) for k in range(3)]
    assert [GRIP_LADDER_N[pg.predicted_holding_level(w)] for w in weights] == [3.0, 4.0, 6.0]
    assert pg.predicted_holding_level(weights[0], friction=0.5) == GRIP_LADDER_N.index(6.0)
    assert pg.smallest_holding_level([9, 8, 7], [0.0, 1e-4, 5e-4]) == 7
    assert pg.smallest_holding_level([9, 8], [0.01, 0.0]) is None
    assert pg.smallest_holding_level([9, 8, 7], [0.0, -0.002, 0.0]) == 9


def test_the_pad_friction_is_the_scenes() -> None:
    model = HandOverScene().model
    for name in ("pad_left", "pad_right"):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert model.geom_friction[gid, 0] == pg.PAD_FRICTION


def test_probe_response_and_slip_detection_on_made_up_signals() -> None:
    t = np.arange(1, 61) * 0.02
    force = np.where((t > 0.4) & (t < 0.8), 5.0 * np.sin(np.pi * (t - 0.4) / 0.4), 0.0) + 2.0
    position = np.where((t > 0.4) & (t < 0.8), 0.004 * np.sin(np.pi * (t - 0.4) / 0.4), 0.0)
    df, dx = pg.probe_response(t, force, position, 0.4)
    assert df == pytest.approx(5.0, rel=1e-3) and dx == pytest.approx(0.004, rel=1e-3)
    assert all(math.isnan(x) for x in pg.probe_response(t, force, position, 0.0))
    rel = np.where(t > 0.5, -0.05 * (t - 0.5), 0.0)  # slides at 5 cm/s from 0.5 s
    gripping = t > 0.3
    assert pg.first_slip(t, rel, gripping) == pytest.approx(0.52)
    assert math.isnan(pg.first_slip(t, rel, t > 2.0))
    assert math.isnan(pg.first_slip(t, np.zeros(60), gripping))


def test_grip_rise_time_extrapolates_a_linear_rise_between_samples() -> None:
    t = np.arange(1, 21) * 0.02
    base = np.full(20, 3.0)
    grip = base + np.maximum(0.0, 40.0 * (t - 0.213))
    assert pg.grip_rise_time(t, grip, base, 0.1) == pytest.approx(0.213, abs=1e-9)
    assert math.isnan(pg.grip_rise_time(t, grip, base, 0.5))
    assert math.isnan(pg.grip_rise_time(t, base, base, 0.0))


def _gripper(**kw: object) -> pg.GripperFigures:
    good = dict(
        commanded=(4.0, 35.0),
        reached=(4.01, 34.9),
        t63=(0.021, 0.020),
        driver_delays=(0.01, 0.066),
        opening_speed=0.148,
    )
    return pg.GripperFigures(**{**good, **kw})  # type: ignore[arg-type]


def test_gripper_rows_pass_and_fail() -> None:
    assert _passed(pg.gripper_rows(_gripper())) == [True] * 5
    assert _passed(pg.gripper_rows(_gripper(reached=(3.5, 34.9))))[:2] == [False, True]
    assert _passed(pg.gripper_rows(_gripper(t63=(0.021, 0.03))))[2] is False
    assert _passed(pg.gripper_rows(_gripper(driver_delays=(0.01, 0.09))))[3] is False
    assert _passed(pg.gripper_rows(_gripper(opening_speed=0.055)))[4] is False


def test_slip_rows_compare_with_friction() -> None:
    weights = (5.19, 7.42, 9.64)
    good = pg.SlipFigures((0, 1, 2), weights, (2, 3, 4), (0.1, 0.09, 0.06))
    assert _passed(pg.slip_rows(good)) == [True] * 6
    bad = pg.SlipFigures((0, 1, 2), weights, (1, None, 5), (0.1, math.nan, 0.0))
    assert _passed(pg.slip_rows(bad)) == [False, True, False, None, False, False]


def test_probe_rows_tell_firm_weak_and_miss() -> None:
    def figures(firm: float, weak: float, miss: float, kp: float = 1500.0) -> pg.ProbeFigures:
        return pg.ProbeFigures(
            pg.PROBE_BEHAVIOURS,
            ((firm, firm + 0.5), (weak, weak), (miss, miss)),
            ((0.0088, 0.0088),) * 3,
            kp,
        )

    assert _passed(pg.probe_rows(figures(13.0, 2.2, 0.4))) == [True] * 4
    assert _passed(pg.probe_rows(figures(2.0, 0.5, 0.4)))[0] is False  # a firm grasp gives way
    assert _passed(pg.probe_rows(figures(13.0, 12.0, 0.4)))[1] is False  # a weak one resists
    assert _passed(pg.probe_rows(figures(13.0, 2.2, 3.0)))[2] is False  # a miss feels something
    assert _passed(pg.probe_rows(figures(13.0, 2.2, 0.4, kp=5000.0)))[3] is False


def test_slip_response_rows_hold_the_latency_to_half_a_period() -> None:
    latencies = (0.070, 0.068)
    good = pg.SlipResponseFigures(latencies, (2.68, 3.0), (2.752, 3.072))
    assert _passed(pg.slip_response_rows(good)) == [True, True]
    late = pg.SlipResponseFigures(latencies, (2.68, 3.0), (2.77, 3.072))
    assert _passed(pg.slip_response_rows(late))[0] is False
    never = pg.SlipResponseFigures(latencies, (2.68, math.nan), (2.752, math.nan))
    assert _passed(pg.slip_response_rows(never))[0] is False
    slow = pg.SlipResponseFigures((0.12,), (2.0,), (2.12,))
    assert _passed(pg.slip_response_rows(slow)) == [True, False]


def test_tug_rows_want_the_graded_release_below_holding_on() -> None:
    good = pg.TugFigures(1.96, 7.85, (17.6, 16.2), (0.97, 0.67), (7.4, 7.4))
    assert _passed(pg.tug_rows(good)) == [None, True]
    bad = pg.TugFigures(1.96, 7.85, (17.6, 16.2), (0.97, 16.5), (7.4, 7.4))
    assert _passed(pg.tug_rows(bad)) == [None, False]


def test_measure_slip_on_the_env_holds_each_mass_where_friction_says() -> None:
    figures = pg.measure_slip()
    assert figures.held_levels == tuple(pg.predicted_holding_level(w) for w in figures.weights_n)
    assert all(s > 0.01 for s in figures.slide_speeds)  # cm/s and more at the level below
    assert HOLD_LEVEL > max(level for level in figures.held_levels if level is not None)
