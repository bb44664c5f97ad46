"""``studies/detector_sensitivity.py``: the perturbations, the plan as suites with reset
options, and a tiny real run through the runner."""

from __future__ import annotations

import dataclasses
import doctest
import json
import sys
from pathlib import Path

import pytest

from handover_gym.envs.scenario import MAX_PEAK_GRIP, Scenario
from handover_gym.evaluation.runner import make_env, run_episode
from handover_gym.evaluation.suites import BUILTIN_SUITES, load_suite
from handover_gym.policies import make_policy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_loader import load_study

sensitivity = load_study("detector_sensitivity")
FACTORS, base_scenario = sensitivity.FACTORS, sensitivity.base_scenario


@pytest.fixture(scope="module")
def firm() -> Scenario:
    return base_scenario("firm_grasp", sensitivity.SEED0)


def test_partner_timing_scales_grip_rise_and_reaction_and_moves_the_pull(firm: Scenario) -> None:
    out = sensitivity.scale_partner_timing(firm, 2.0)
    assert out.forces.grip_rise_s == pytest.approx(2 * firm.forces.grip_rise_s)
    assert out.forces.contact_to_grip_s == pytest.approx(2 * firm.forces.contact_to_grip_s)
    assert out.forces.load_t50_s == firm.forces.load_t50_s
    assert out.pull_delay == pytest.approx(firm.pull_delay + firm.forces.contact_to_grip_s)
    assert out.grasp_force == pytest.approx(firm.grasp_force)
    assert sensitivity.scale_partner_timing(firm, 1.0) == firm


def test_load_transfer_scales_the_load_times(firm: Scenario) -> None:
    out = sensitivity.scale_load_transfer(firm, 0.5)
    for name in ("load_t10_s", "load_t50_s", "load_t90_s"):
        assert getattr(out.forces, name) == pytest.approx(0.5 * getattr(firm.forces, name))
    shift = out.forces.load_end_s - firm.forces.load_end_s
    assert shift < 0 and out.pull_delay == pytest.approx(firm.pull_delay + shift)


def test_grip_force_and_mass_follow_the_calibrated_partner(firm: Scenario) -> None:
    stronger = sensitivity.scale_grip_force(firm, 1.3)
    assert stronger.forces.peak_grip_ratio == pytest.approx(1.3 * firm.forces.peak_grip_ratio)
    expected = min(1.3 * firm.forces.peak_grip_ratio * firm.weight, MAX_PEAK_GRIP)
    assert stronger.grasp_force == pytest.approx(expected)
    for rings in (0, 1, 2):
        heavy = sensitivity.set_rings(firm, rings)
        assert heavy.rings == rings
        ratio = firm.forces.peak_grip_ratio
        assert heavy.grasp_force == pytest.approx(min(ratio * heavy.weight, MAX_PEAK_GRIP))
        assert heavy.pull_force >= 1.3 * heavy.weight


def test_noise_and_bias(firm: Scenario) -> None:
    loud = sensitivity.scale_noise(firm, 4.0)
    assert loud.noise.force_std == pytest.approx(4 * firm.noise.force_std)
    assert loud.noise.torque_std == pytest.approx(4 * firm.noise.torque_std)
    assert loud.noise.seed == firm.noise.seed and loud.noise.drift == firm.noise.drift
    biased = sensitivity.set_bias(firm, 2.0)
    assert biased.noise.bias[:3] == (2.0, 2.0, 2.0)
    assert biased.noise.bias[3:] == pytest.approx((2.0 * sensitivity.BIAS_TORQUE_ARM_M,) * 3)


def test_v0_scenario_is_refused_by_the_partner_factors() -> None:
    with pytest.raises(ValueError, match=r"partner_timing.*calibrated partner"):
        sensitivity.scale_partner_timing(Scenario(), 2.0)


def test_episode_plan_mix_and_held_out_seeds() -> None:
    plan = sensitivity.episode_plan(18)
    counts = {b: sum(x == b for x, _ in plan) for b, _ in sensitivity.MIX}
    assert counts == {"firm_grasp": 8, "bump": 4, "none": 2, "weak_grasp": 4}
    assert [b for b, _ in sensitivity.episode_plan(4)] == [
        "firm_grasp",
        "bump",
        "none",
        "weak_grasp",
    ]
    assert sensitivity.episode_plan(20)[:8] == plan[:8]  # more episodes only add seeds
    seeds = {s for _, s in sensitivity.episode_plan(200)}
    assert len(seeds) == 200
    for name in BUILTIN_SUITES:
        assert not seeds & {e.seed for e in load_suite(name).episodes}, name
    assert min(seeds) > 10_000 and not any(500_000 <= s < 510_000 for s in seeds)
    with pytest.raises(ValueError, match="episodes per level"):
        sensitivity.episode_plan(0)


def test_unphysical_level_is_refused_not_played(monkeypatch: pytest.MonkeyPatch) -> None:
    weak = dataclasses.replace(FACTORS["grip_force"], levels=(0.05,))
    monkeypatch.setitem(FACTORS, "grip_force", weak)
    monkeypatch.setattr(sensitivity, "MIX", (("firm_grasp", 1),))
    plays, cells = sensitivity.build_plays(["grip_force"], 1)
    assert plays == [] and cells[0]["play"] is None
    assert "firm_grasp" in cells[0]["error"]


def test_unknown_factor_and_policy_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "s")
    assert sensitivity.main(["--out", out, "--factors", "wind"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python studies/detector_sensitivity.py: error: ")
    assert "unknown factor(s) ['wind']" in err and "bandwidth" in err and err.count("\n") == 1
    assert sensitivity.main(["--out", out, "--policy", "magic"]) == 2
    assert "unknown policy 'magic'" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_plays_become_one_suite_per_cutoff_with_the_scenarios_as_options() -> None:
    base = base_scenario("firm_grasp", sensitivity.SEED0)
    loud = sensitivity.scale_noise(base, 2.0)
    plays = [
        sensitivity.Play(sensitivity.SEED0, base, 150.0),
        sensitivity.Play(sensitivity.SEED0, base, 50.0),
        sensitivity.Play(sensitivity.SEED0, loud, 150.0),
    ]
    suites = sensitivity.play_suites(plays)
    assert [(s.name, indices) for s, indices in suites] == [
        ("sensitivity-150hz", [0, 2]),
        ("sensitivity-50hz", [1]),
    ]
    nominal, narrow = (s for s, _ in suites)
    assert nominal.env_kwargs == {} and nominal.env_id == sensitivity.ENV_ID
    assert narrow.env_kwargs["version"]["sensor"]["cutoff_hz"] == 50.0
    assert [e.options for e in nominal.episodes] == [
        {"scenario": base.to_dict()},
        {"scenario": loud.to_dict()},
    ]
    env = make_env(sensitivity.ENV_ID, narrow.env_kwargs)
    try:
        assert env.unwrapped.version.sensor.cutoff_hz == 50.0
    finally:
        env.close()


def test_doctests() -> None:
    failed, attempted = doctest.testmod(sensitivity)
    assert attempted >= 3 and failed == 0


def test_tiny_run_reaches_the_env_and_writes_the_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sensitivity, "MIX", (("firm_grasp", 1),))
    monkeypatch.setitem(FACTORS, "noise", dataclasses.replace(FACTORS["noise"], levels=(1.0, 4.0)))
    bandwidth = dataclasses.replace(FACTORS["bandwidth"], levels=(150.0, 50.0))
    monkeypatch.setitem(FACTORS, "bandwidth", bandwidth)
    args = ["--out", str(tmp_path), "--episodes", "1", "--factors", "noise", "bandwidth"]
    args += ["--runs", str(tmp_path / "runs")]
    assert sensitivity.main([*args, "--policy", "fixed-delay", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    payload = json.loads((tmp_path / "sensitivity.json").read_text())
    assert payload["plays"] == 3  # noise x1 and 150 Hz are the same nominal episode
    assert payload["command"].startswith("python studies/detector_sensitivity.py --out ")
    assert list(payload["factors"]) == ["noise", "bandwidth"]
    noise = payload["factors"]["noise"]["levels"]
    assert [lv["level"] for lv in noise] == [1.0, 4.0]
    assert [lv["nominal"] for lv in noise] == [True, False]
    for lv in noise + payload["factors"]["bandwidth"]["levels"]:
        assert lv["n"] == 1 and lv["refused"] == 0
        assert lv["handed_over"]["n"] == 1 and lv["bumps_stopped"]["n"] == 0
        assert set(lv) >= {"false_positive_release", "false_negative", "release_delay_from_contact"}
    # the perturbation is in the scenario the env played and in the env's sensor
    base = base_scenario("firm_grasp", sensitivity.SEED0)
    rows = {(e["factor"], e["level"]): e for e in payload["episodes"]}
    assert rows["noise", 4.0]["force_std"] == pytest.approx(4 * base.noise.force_std)
    assert rows["noise", 1.0]["force_std"] == pytest.approx(base.noise.force_std)
    assert rows["bandwidth", 50.0]["cutoff_hz"] == 50.0
    assert rows["bandwidth", 150.0]["cutoff_hz"] == 150.0 == rows["noise", 4.0]["cutoff_hz"]
    md = (tmp_path / "sensitivity.md").read_text()
    assert "## noise" in md and "## bandwidth" in md and "| x 4 | 1 |" in md
    assert "| 150 Hz (nominal) | 1 |" in md and payload["command"] in md
    assert md in printed
    assert (tmp_path / "sensitivity.png").stat().st_size > 0
    # the runner played what run_episode plays with the same scenario as reset options
    loud = sensitivity.scale_noise(base, 4.0)
    env, policy = make_env(sensitivity.ENV_ID, {}), make_policy("fixed-delay")
    try:
        direct = run_episode(env, policy, sensitivity.SEED0, options={"scenario": loud})
    finally:
        env.close()
    assert rows["noise", 4.0]["outcome"] == direct.outcome
    assert rows["noise", 4.0]["release_delay_from_contact"] == direct.release_delay_from_contact
    # the same command again resumes the results files: nothing new is played
    assert sensitivity.main([*args, "--policy", "fixed-delay", "--no-progress"]) == 0
    again = json.loads((tmp_path / "sensitivity.json").read_text())
    assert again["factors"] == payload["factors"] and again["episodes"] == payload["episodes"]
