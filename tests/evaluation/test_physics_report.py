"""validate-physics: the pure measurement, table and report functions, on synthetic and KTH data."""

from __future__ import annotations

import doctest
import importlib
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.typing import NDArray

from handover_gym.envs import calibration as cal
from handover_gym.envs.sensor import MINI45, ForceTorqueSensor
from handover_gym.envs.spaces import OBS_SIZE
from handover_gym.evaluation import physics_report as pr

DT = 0.02  # a control period


def _synthetic_trace(
    rng: np.random.Generator,
    *,
    profile: cal.PartnerForceProfile | None = None,
    weight: float = 5.0,
    collision: float | None = None,
    peak: float = 40.0,
    rest_after: float = 0.15,
    behaviour: str = "firm",
) -> pr.EpisodeTrace:
    """An episode whose partner follows a calibrated profile, touching at 1.0 s."""
    profile = cal.sample_partner_forces(rng) if profile is None else profile
    steps = 150
    t = DT * np.arange(1, steps + 1)
    onset = 1.0 + profile.contact_to_grip_s
    grip = cal.grip_force(t - onset, profile, weight)
    share = cal.load_share(t - onset, profile)
    sensor = ForceTorqueSensor(MINI45, rng)
    ft = sensor.process(np.zeros((steps * 20, 6))).samples
    coll = () if collision is None else (collision,)
    return pr.EpisodeTrace(
        dt=DT,
        grip=grip,
        share=share,
        peak_force=np.full(steps, peak),
        overload=np.zeros(steps, dtype=bool),
        ft=ft,
        first_contact_time=1.0 if collision is None else math.nan,
        collision_times=coll,
        stop_time=math.nan if collision is None else collision + 0.02,
        arm_at_rest_time=math.nan if collision is None else collision + rest_after,
        object_weight=weight,
        behaviour=behaviour,
    )


def test_profile_metrics_recover_a_known_profile_at_the_control_rate() -> None:
    p, w = cal.KTH_PROFILE, 5.0
    t = DT * np.arange(1, 200)
    onset = 1.31  # between two samples
    m = pr.profile_metrics(t, cal.grip_force(t - onset, p, w), cal.load_share(t - onset, p), w)
    assert m.onset_s == pytest.approx(onset, abs=DT)
    assert m.grip_rise_s == pytest.approx(p.grip_rise_s, abs=2 * DT)
    assert m.peak_ratio == pytest.approx(p.peak_grip_ratio, rel=0.01)
    assert (m.load_t10_s, m.load_t50_s, m.load_t90_s) == pytest.approx(
        (p.load_t10_s, p.load_t50_s, p.load_t90_s), abs=2 * DT
    )


def test_profile_metrics_on_kth_are_the_design_card_figures() -> None:
    t, grip, share, weight = pr.kth_curves()
    m = pr.profile_metrics(t, grip, share, weight)
    assert m.onset_s == pytest.approx(0.0, abs=1e-9)
    assert 0.40 <= m.grip_rise_s <= 0.46
    assert 4.7 <= m.peak_ratio <= 5.1
    assert 0.05 <= m.load_t10_s <= 0.10 and 0.24 <= m.load_t50_s <= 0.30
    assert 0.46 <= m.load_t90_s <= 0.52


def test_grip_onset_is_2_n_on_kth_and_a_fraction_of_the_peak_elsewhere() -> None:
    t, grip, _, _ = pr.kth_curves()
    onset = pr.grip_onset(t, grip)
    assert onset == pytest.approx(0.0, abs=1e-9)
    assert pr.grip_onset(t, 2.0 * grip) == onset  # scale-free
    assert math.isnan(pr.grip_onset(t, 0.05 * grip))  # never above 2 N: no grip


def test_profile_metrics_nan_without_a_grip() -> None:
    t = DT * np.arange(1, 50)
    m = pr.profile_metrics(t, np.zeros(49), np.zeros(49))
    assert all(math.isnan(x) for x in m)


def test_kth_rows_all_pass() -> None:
    rows = pr.kth_rows()
    assert len(rows) == 11 and all(r.passed for r in rows)


def test_distribution_rows_pass_for_calibrated_partners_and_fail_for_scripted_ones() -> None:
    rng = np.random.default_rng(0)
    good = [
        pr.profile_metrics(tr.t, tr.grip, tr.share, tr.object_weight)
        for tr in (_synthetic_trace(rng) for _ in range(40))
    ]
    rows = pr.distribution_rows(good)
    assert [r.passed for r in rows] == [True] * 5
    # HandOver-v0's partner: a 17 ms grip rise and a load moved in 0.06-0.09 s
    v0 = cal.PartnerForceProfile(0.017, 2.5, 1.0, 0.02, 0.06, 0.09, 0.004, 5.0, 0.3, 2.0)
    bad_trace = _synthetic_trace(rng, profile=v0)
    bad = [pr.profile_metrics(bad_trace.t, bad_trace.grip, bad_trace.share, 5.0)] * 10
    failed = {r.quantity for r in pr.distribution_rows(bad) if r.passed is False}
    assert "partner grip rise 10->90 %, s" in failed
    assert "peak grip / object weight" in failed


def test_calibrated_references_contain_kth() -> None:
    for ref in pr.calibrated_references().values():
        assert ref.low < ref.kth < ref.high


def test_collision_rows_pass_and_fail_on_the_targets() -> None:
    n = 20
    ok = pr.collision_rows(
        np.full(n, 100.0), np.zeros(n, bool), np.ones(n), np.full(n, 1.02), np.full(n, 1.12)
    )
    assert [r.passed for r in ok if r.passed is not None] == [True, True, True]
    peaks = np.r_[np.full(10, 200.0), np.full(10, 900.0)]
    bad = pr.collision_rows(peaks, np.ones(n, bool), np.ones(n), np.full(n, 1.02), np.full(n, 1.4))
    assert [r.passed for r in bad if r.passed is not None] == [False, False, False]
    assert "100 %" in bad[2].sim
    assert bad[-1].sim == "n/a"
    with_travel = pr.collision_rows(
        np.full(n, 100.0),
        np.zeros(n, bool),
        np.ones(n),
        np.full(n, 1.02),
        np.full(n, 1.12),
        travel_m=np.full(n, 0.02),
    )
    assert with_travel[-1].sim == "2"
    assert pr.collision_rows(np.array([]), np.array([], bool), *[np.array([])] * 3)[0].sim == "0"


def test_bump_rows() -> None:
    assert pr.bump_rows(np.array([30.0, 50.0, 70.0]))[0].passed is True
    assert pr.bump_rows(np.array([80.0, 90.0]))[0].passed is False
    assert pr.bump_rows(np.array([]))[0].passed is None


def test_noise_rows_and_spectrum_see_the_sensor_bandwidth() -> None:
    rng = np.random.default_rng(1)
    quiet = ForceTorqueSensor(MINI45, rng).process(np.zeros((4000, 6))).samples
    assert pr.noise_rows(quiet)[0].passed is True
    loud = quiet + rng.normal(0.0, 3.0, size=quiet.shape)
    assert pr.noise_rows(loud)[0].passed is False
    # white noise through the anti-aliasing filter: far less power above the cutoff
    filtered = ForceTorqueSensor(MINI45).filter(rng.normal(0.0, 5.0, size=(8000, 6)))
    f, p = pr.noise_spectrum(filtered)
    low = p[(f > 5) & (f < 50)].mean()
    high = p[f > 400].mean()
    assert high < 0.05 * low


def test_markdown_table_marks_rows() -> None:
    rows = [
        pr.Row("a", "1", "2", "s", True),
        pr.Row("b", "1", "2", "s", False),
        pr.Row("c", "", "", "", None),
    ]
    text = pr.markdown_table(rows)
    assert "| a | 1 | 2 | s | pass |" in text
    assert "**FAIL**" in text and text.count("\n") == 4


def test_collector_reads_the_info_contract() -> None:
    col = pr._Collector(DT)
    nan = math.nan
    for k in range(3):
        info = {
            "truth": {
                "partner_grip_force": float(k),
                "load_share": 0.1 * k,
                "first_contact_time": 0.02 if k else nan,
                "collision_times": [],
                "collision_objects": [],
                "arm_at_rest_time": nan,
            },
            "peak_force": 5.0 * k,
            "sensor_overload": k == 2,
            "stop_time": nan,
            "ft": np.zeros((20, 6)),
        }
        col.add(info)
    tr = col.trace(info)
    assert tr.grip.tolist() == [0.0, 1.0, 2.0]
    assert tr.overload.tolist() == [False, False, True]
    assert tr.ft.shape == (60, 6) and tr.first_contact_time == 0.02
    assert tr.t.tolist() == pytest.approx([0.02, 0.04, 0.06])
    assert math.isnan(tr.object_weight) and tr.behaviour is None


def test_main_writes_the_report_with_a_fake_runner(tmp_path: Path) -> None:
    def fake_run(env_id: str, episodes: int, seed: int, progress: bool):
        rng = np.random.default_rng(seed)
        traces = [_synthetic_trace(rng) for _ in range(episodes)]
        traces += [_synthetic_trace(rng, collision=1.5, peak=90.0) for _ in range(5)]
        traces += [_synthetic_trace(rng, peak=40.0, behaviour="bump") for _ in range(3)]
        return traces

    def fake_grip(version: str, seed: int) -> list[pr.Row]:
        return [pr.Row(f"gripper of {version}, seed {seed}", "1", "1", "test", True)]

    out = tmp_path / "physics"
    argv = ["--episodes", "12", "--out", str(out), "--no-progress"]

    def fake_giver(episodes: int, seed: int) -> list[pr.Row]:
        return [pr.Row(f"giver of {episodes} hand-overs, seed {seed}", "1", "1", "test", True)]

    code = pr.main([*argv, "--giver-episodes", "5"], run=fake_run, grip=fake_grip, giver=fake_giver)
    assert code == 0
    text = (out / "README.md").read_text()
    assert "| quantity |" in text and "**FAIL**" not in text
    assert "| gripper of v2, seed 0 |" in text
    assert "| giver of 5 hand-overs, seed 0 |" in text and '"giver_episodes": 5' in text
    for name in ("profiles.png", "distributions.png", "noise_spectrum.png"):
        assert (out / name).stat().st_size > 1000
    assert "![profiles](profiles.png)" in text


def test_main_fails_on_bad_collisions_and_rejects_bad_input(tmp_path: Path) -> None:
    def fake_run(env_id: str, episodes: int, seed: int, progress: bool):
        rng = np.random.default_rng(seed)
        return [_synthetic_trace(rng, collision=1.5, peak=400.0, rest_after=0.4) for _ in range(4)]

    argv = ["--episodes", "4", "--out", str(tmp_path), "--no-progress", "--giver-episodes", "0"]
    assert pr.main(argv, run=fake_run, grip=lambda version, seed: []) == 1
    assert pr.main(["--episodes", "0", "--out", str(tmp_path)], run=fake_run) == 2
    assert pr.main([*argv, "--giver-episodes", "-1"], run=fake_run) == 2
    for bad in ("v1", "v9"):  # no grip command; no such version
        assert pr.main([*argv, "--grip-version", bad], run=fake_run) == 2


def test_doctests() -> None:
    mod = importlib.import_module("handover_gym.evaluation.physics_report")
    result = doctest.testmod(mod, extraglobs={"np": np})
    assert result.failed == 0 and result.attempted > 0


class _FakePhysicsEnv(gym.Env[NDArray[np.float32], np.int64]):
    """A stand-in that fills the info contract: calibrated partner, touch at 0.5 s."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,))
        self.action_space = gym.spaces.Discrete(4)
        self.control_dt = DT
        self._k = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self._k = 0
        self._profile = cal.sample_partner_forces(self.np_random)
        return np.zeros(OBS_SIZE, dtype=np.float32), {}

    def step(
        self, action: np.int64
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self._k += 1
        t = self._k * DT
        onset = 0.5 + self._profile.contact_to_grip_s
        info = {
            "truth": {
                "partner_grip_force": float(cal.grip_force(t - onset, self._profile, 5.0)),
                "load_share": float(cal.load_share(t - onset, self._profile)),
                "first_contact_time": 0.5 if t >= 0.5 else math.nan,
                "collision_times": [],
                "collision_objects": [],
                "arm_at_rest_time": math.nan,
                "object_weight": 5.0,
            },
            "peak_force": 3.0,
            "sensor_overload": False,
            "stop_time": math.nan,
            "ft": self.np_random.normal(0.0, 0.25, size=(20, 6)),
        }
        return np.zeros(OBS_SIZE, dtype=np.float32), 0.0, self._k >= 100, False, info


def _make_fake_env(**kwargs: Any) -> gym.Env[Any, Any]:
    """Entry point; ignores the runner's ``detector=`` argument."""
    return _FakePhysicsEnv()


def test_run_episodes_collects_the_info_contract_from_an_env() -> None:
    env_id = "handover_gym_test/FakePhysics-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=_make_fake_env)
    traces = pr.run_episodes(env_id, 3, seed=5, progress=False)
    assert len(traces) == 3 * len(pr.PROTOCOL)
    for tr in traces:
        assert tr.grip.shape == (100,) and tr.ft.shape == (2000, 6) and tr.dt == DT
        assert tr.first_contact_time == 0.5 and tr.object_weight == 5.0
        m = pr.profile_metrics(tr.t, tr.grip, tr.share, tr.object_weight)
        assert 0.1 < m.grip_rise_s < 1.0
    assert traces[0].grip.tolist() != traces[1].grip.tolist()  # one partner per seed
    again = pr.run_episodes(env_id, 1, seed=5, progress=False)
    np.testing.assert_array_equal(again[0].grip, traces[0].grip)  # seeded
