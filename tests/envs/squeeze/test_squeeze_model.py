"""Tests of the Squeeze-v0 deformation models (lumped viscoelastic and flex validation)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_gym.envs.squeeze.grippers import GRIPPERS, get_gripper
from handover_gym.envs.squeeze.model import (
    SqueezeCommand,
    elastic_stress,
    iso3386_cv40,
    simulate_squeeze,
)
from handover_gym.envs.squeeze.objects import FOAM_TABLE, OBJECT_SETS, get_object

#: Agreement of flex and lumped force at 40 % compression (non-memory foams), relative.
FLEX_TOLERANCE = 0.10


def _force_at_strain(strain: np.ndarray, force: np.ndarray, target: float) -> float:
    k = int(np.flatnonzero(strain >= target)[0])
    return float(np.interp(target, strain[k - 1 : k + 1], force[k - 1 : k + 1]))


def test_catalogue_sizes() -> None:
    assert len(OBJECT_SETS["foams"]) == 20
    assert len(OBJECT_SETS["everyday"]) == 9
    assert len(OBJECT_SETS["foams6"]) == 6
    assert set(OBJECT_SETS["foams6"]) <= set(OBJECT_SETS["foams"])
    cv = [o.cv40_kpa for o in FOAM_TABLE]
    assert min(cv) == 1.5 and max(cv) == 8.0
    memory = {o.name for o in FOAM_TABLE if o.memory}
    assert memory and all(n.startswith(("V", "GV")) for n in memory)


def test_stress_curve_plateau_and_densification() -> None:
    obj = get_object("T3240")
    e = np.linspace(0.0, 0.9, 91)
    s = elastic_stress(obj, e)
    assert float(elastic_stress(obj, 0.4)) == pytest.approx(4000.0)
    assert np.all(np.diff(s) > 0)
    slope = np.gradient(s, e)
    initial, plateau, dense = slope[1], slope[int(0.3 * 100)], slope[int(0.85 * 100)]
    assert plateau < 0.2 * initial  # plateau much flatter than the linear-elastic rise
    assert dense > 5 * plateau  # densification stiffens again


@pytest.mark.parametrize("obj", [o.name for o in FOAM_TABLE])
def test_lumped_gives_cv40_back(obj: str) -> None:
    cv40 = get_object(obj).cv40_kpa
    assert iso3386_cv40(obj) == pytest.approx(cv40, rel=0.10)


@pytest.mark.parametrize("obj", ["T3240", "T1820"])
def test_flex_iso3386_calibration(obj: str) -> None:
    """The flex's large-strain factor (FLEX_LARGE_STRAIN_FACTOR = 1) holds within 10 %."""
    assert iso3386_cv40(obj, model="flex") == pytest.approx(get_object(obj).cv40_kpa, rel=0.10)


@pytest.mark.parametrize(("gripper", "speed"), [("2f85", 0.030), ("rg6", 0.080)])
@pytest.mark.parametrize("obj", ["T3240", "T1820", "RP2865"])
def test_flex_and_lumped_agree_at_40_percent(gripper: str, speed: float, obj: str) -> None:
    cmd = SqueezeCommand(speed, get_gripper(gripper).force_range[0])
    forces = []
    for model in ("lumped", "flex"):
        r = simulate_squeeze(gripper, obj, cmd, model=model, variability=False, noise=False)
        forces.append(_force_at_strain(r.strain, r.force, 0.4))
    lumped, flex = forces
    assert flex == pytest.approx(lumped, rel=FLEX_TOLERANCE)


def test_flex_misses_memory_foam_rate_effect() -> None:
    """The linear flex has no relaxation branch: on a memory foam it reads lower (documented)."""
    cmd = SqueezeCommand(0.08, 20.0)
    f = [
        _force_at_strain(r.strain, r.force, 0.4)
        for r in (
            simulate_squeeze("2f85", "GV5030", cmd, model=m, variability=False, noise=False)
            for m in ("lumped", "flex")
        )
    ]
    assert f[1] < 0.9 * f[0]


def _hold_relaxation(obj: str) -> float:
    r = simulate_squeeze("rg6", obj, SqueezeCommand(0.16, 25.0), variability=False, noise=False)
    hold = (r.time > r.threshold_time + 0.05) & (r.time < r.release_time)
    f = r.force[hold]
    return float(1.0 - f[-1] / f[0])


def test_memory_foams_relax_slowly() -> None:
    normal = _hold_relaxation("T3240")
    memory = _hold_relaxation("V5015")
    assert memory > 0.10
    assert memory > 2.5 * normal


def test_faster_squeeze_is_stiffer_for_memory_foam() -> None:
    f = []
    for speed in (0.0016, 0.13133):
        r = simulate_squeeze("2f85", "GV5030", SqueezeCommand(speed, 20.0), variability=False)
        f.append(_force_at_strain(r.strain, r.force, 0.4))
    assert f[1] > 1.2 * f[0]


def test_threshold_stops_closing() -> None:
    r = simulate_squeeze("2f85", "N4072", SqueezeCommand(0.03, 60.0), variability=False)
    assert np.isfinite(r.threshold_time)
    assert 60.0 <= r.peak_force < 80.0
    hold = (r.time > r.threshold_time + 0.05) & (r.time < r.release_time)
    assert np.ptp(r.gap[hold]) < 1e-9
    # channels: position in metres, current = offset-free 2 mA/N while holding
    np.testing.assert_allclose(r.channels[hold, 1], 0.002 * r.force[hold], atol=0.03)


def test_rg6_threshold_rises_in_steps() -> None:
    r = simulate_squeeze("rg6", "N4072", SqueezeCommand(0.08, 70.0), variability=False)
    assert r.peak_force >= 70.0
    # the force dwells at 25, 40, 55 and 70 N (+ stall overshoot): plateaus in the record
    dwell = np.histogram(r.channels[:, 1], bins=[24, 30, 39, 46, 54, 62, 69, 80])[0]
    assert dwell[0] >= 10 and dwell[2] >= 10 and dwell[4] >= 10 and dwell[6] >= 10


def test_softhand_motor_runs_ahead_of_fingertips() -> None:
    r = simulate_squeeze("softhand", "N4072", SqueezeCommand(0.04, 30.0), variability=False)
    g = GRIPPERS["softhand"]
    motor_gap = g.max_opening - r.channels[:, 0] * g.gap_per_rad
    touching = r.force > 5.0
    assert np.all(r.gap[touching] - motor_gap[touching] > 0.7 * r.force[touching] / 1500.0)


def test_same_seed_same_squeeze() -> None:
    cmd = SqueezeCommand(0.08, 40.0)
    a = simulate_squeeze("2f85", "white_die", cmd, np.random.default_rng(3))
    b = simulate_squeeze("2f85", "white_die", cmd, np.random.default_rng(3))
    c = simulate_squeeze("2f85", "white_die", cmd, np.random.default_rng(4))
    np.testing.assert_array_equal(a.channels, b.channels)
    assert a.channels.shape != c.channels.shape or not np.array_equal(a.channels, c.channels)


def test_barrett_channels_follow_the_squeeze() -> None:
    """107 channels: joints close then stop at breakaway, torques and tactile cells track F."""
    from handover_gym.envs.squeeze.grippers import BARRETT_CHANNELS

    g = GRIPPERS["barrett"]
    r = simulate_squeeze(g, "kinova_cube", SqueezeCommand(0.072, 8.0), noise=False)
    assert r.channels.shape[1] == len(BARRETT_CHANNELS) == 107
    assert np.diff(r.time).max() == pytest.approx(1 / 40)
    idx = {n: i for i, n in enumerate(BARRETT_CHANNELS)}
    peak = int(np.argmax(r.force))
    # finger 3 carries the whole force, fingers 1 and 2 half each (30 mm lever)
    assert r.channels[peak, idx["f3_torque"]] == pytest.approx(0.03 * r.force[peak], abs=0.04)
    assert r.channels[peak, idx["f1_torque"]] == pytest.approx(0.015 * r.force[peak], abs=0.04)
    # TorqueSwitch: the inner joint stops once the finger meets resistance, the outer goes on
    inner, outer = r.channels[:, idx["f3_inner"]], r.channels[:, idx["f3_outer"]]
    after = r.force > 2.0
    assert np.ptp(inner[after]) < 1e-3 < np.ptp(outer[after])
    tactile = r.channels[:, idx["f3_cell00"] : idx["f3_cell00"] + 24]
    assert tactile[peak].max() > 0.5 and tactile[r.force == 0].max() == 0.0
    assert np.all(r.channels[:, idx["palm_cell00"] :] == 0.0)  # the palm does not touch


def test_softhand_waypoints() -> None:
    """The study's SoftHand protocol: open 1 s, close to 0.8, hold 0.5 s, release."""
    cmd = SqueezeCommand(0.0768, 60.0, closure=0.8, start_delay=1.0, hold_time=0.5)
    r = simulate_squeeze("softhand", "blue_cube", cmd, noise=False, variability=False)
    pos = r.channels[:, 0]
    assert np.diff(r.time).max() == pytest.approx(0.1)
    assert pos[r.time < 1.0].max() == 0.0
    assert pos.max() == pytest.approx(0.8, abs=1e-3)
    assert r.release_time == pytest.approx(1.0 + 0.8 * 0.120 / 0.0768 + 0.5, abs=0.02)
    with pytest.raises(ValueError, match="closure"):
        simulate_squeeze("softhand", "blue_cube", SqueezeCommand(0.0768, 60.0, closure=1.5))


def test_wider_object_starts_precompressed() -> None:
    """The 90 mm blue die in the 85 mm 2F-85 starts squeezed by the open fingers."""
    r = simulate_squeeze("2f85", "blue_die", SqueezeCommand(0.03, 20.0), noise=False)
    assert r.strain[1] > 0.0 and r.peak_force >= 20.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("gripperX", "T3240", SqueezeCommand(0.03, 40.0)), "gripper"),
        (("2f85", "no_such_foam", SqueezeCommand(0.03, 40.0)), "object"),
        (("2f85", "T3240", SqueezeCommand(0.5, 40.0)), "speed"),
        (("2f85", "T3240", SqueezeCommand(0.03, 500.0)), "force_threshold"),
        (("rg6", "T3240", SqueezeCommand(0.08, 10.0)), "force_threshold"),
    ],
)
def test_bad_input(args: tuple[str, str, SqueezeCommand], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate_squeeze(*args)


def test_bad_model_name() -> None:
    with pytest.raises(ValueError, match="model"):
        simulate_squeeze("2f85", "T3240", SqueezeCommand(0.03, 40.0), model="fem")


def _force_at_20_percent(r: object) -> float:
    strain, force = r.strain, r.force  # type: ignore[attr-defined]
    top = int(np.argmax(strain))
    return _force_at_strain(strain[: top + 1], force[: top + 1], 0.2)


@pytest.mark.parametrize(
    ("gripper", "speed", "force", "t_tol", "f_tol"),
    [
        ("2f85", 0.030, 20.0, 0.02, 0.02),
        ("rg6", 0.080, 70.0, 0.02, 0.02),
        # the SoftHand's rate-dependent force is left out of its finger deflection in
        # "lumped" (quasi-static compliance): memory foams reach the threshold up to ≈ 25 %
        # later when stepped in MuJoCo
        ("softhand", 0.040, 15.0, 0.25, 0.05),
    ],
)
@pytest.mark.parametrize("obj", ["T3240", "GV5030"])
def test_exact_integration_matches_mujoco_stepping(
    gripper: str, speed: float, force: float, t_tol: float, f_tol: float, obj: str
) -> None:
    """``lumped`` (segment-wise exact integration) vs the same law stepped in MuJoCo."""
    cmd = SqueezeCommand(speed, force)
    fast, stepped = (
        simulate_squeeze(gripper, obj, cmd, model=m, variability=False, noise=False)
        for m in ("lumped", "lumped-mujoco")
    )
    assert stepped.threshold_time == pytest.approx(fast.threshold_time, rel=t_tol)
    assert _force_at_20_percent(stepped) == pytest.approx(_force_at_20_percent(fast), rel=f_tol)
    assert stepped.peak_force == pytest.approx(fast.peak_force, rel=0.1)
