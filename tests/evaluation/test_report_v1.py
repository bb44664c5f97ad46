"""run_episode's episode record and the leaderboard's wrist-sensor table, on the test-only
fakes; records without the load truth (the committed HandOver-v0 results, written before the
one episode record) still score and render as they did."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "policies"))

from handover_gym.evaluation import report  # noqa: E402
from handover_gym.evaluation.metrics import (  # noqa: E402
    GRIP_FIELDS,
    LOAD_TRUTH_FIELDS,
    EpisodeResult,
)
from handover_gym.evaluation.runner import run_episode  # noqa: E402
from handover_gym.policies import make_policy  # noqa: E402

V1_ENV = "fake_handover_v1:FakeHandOverV1-v0"
V0_ENV = "fake_handover:FakeHandOver-v0"


def play(env_id: str, policy: str, behaviour: str, obstacle: str = "none", **kw: Any):  # type: ignore[no-untyped-def]
    env = gym.make(env_id, behaviours=(behaviour,), obstacles=(obstacle,))
    try:
        return run_episode(env, make_policy(policy, **kw), seed=0, policy_label=policy)
    finally:
        env.close()


def legacy(result: EpisodeResult) -> EpisodeResult:
    """``result`` as a results file written before the load truth existed stores it."""
    old = (*LOAD_TRUTH_FIELDS, *GRIP_FIELDS, "sensor_overload", "regrips")
    return EpisodeResult.from_dict({k: v for k, v in result.to_dict().items() if k not in old})


def test_run_episode_fills_the_v1_fields_from_the_last_info() -> None:
    r = play(V1_ENV, "sensor-oracle", "firm_grasp")
    assert r.outcome == "handed_over"
    # the share passes 50 % at 0.62 s; the oracle releases in the next period
    assert r.release_time == pytest.approx(0.64)
    assert r.share_at_release == pytest.approx((0.64 - 0.42) / 0.4)
    assert r.release_end_time == pytest.approx(0.68)
    assert r.load_onset_time == pytest.approx(0.44)
    assert (r.load_t10, r.load_t50) == (pytest.approx(0.46), pytest.approx(0.62))
    assert r.load_t90 is None  # NaN in the env: had not happened when it ended
    assert r.secure_grasp_time == pytest.approx(0.6) and r.stop_time is None
    assert r.arm_at_rest_time is None and r.travel_after_collision is None
    assert r.sensor_overload is False
    assert r.release_delay_from_contact == pytest.approx(0.24)
    assert r.release_delay_from_onset == pytest.approx(0.2)
    assert EpisodeResult.from_dict(r.to_dict()) == r
    for value in r.to_dict().values():
        assert not (isinstance(value, float) and math.isnan(value))


def test_run_episode_collision_rest_travel_and_overload_over_the_episode() -> None:
    r = play(V1_ENV, "sensor-oracle", "none", obstacle="box")
    assert r.outcome == "collision_handled"
    assert r.stop_time == pytest.approx(0.82)
    assert r.reaction_delay == pytest.approx(0.02)
    assert r.rest_delay == pytest.approx(0.12)
    assert r.travel_after_collision == pytest.approx(0.022)
    # overloaded in the hit's period only; the last info says False, the episode True
    assert r.sensor_overload is True
    assert r.share_at_release is None and r.load_onset_time is None


def test_run_episode_on_a_v0_world_copies_the_same_record() -> None:
    r = play(V0_ENV, "oracle", "firm_grasp")  # a world whose partner carries no share
    assert r.outcome == "handed_over" and r.has_load_truth and r.sensor_overload is False
    assert all(getattr(r, f) is None for f in ("release_end_time", "load_t50"))
    assert EpisodeResult.from_dict(r.to_dict()) == r
    old = legacy(r)  # a record of the committed v0 results files
    assert not old.has_load_truth and "sensor_overload" not in old.to_dict()


def test_sensor_oracle_needs_the_load_share_in_info() -> None:
    from handover_gym.policies.reference import SensorLimitedOraclePolicy

    oracle = SensorLimitedOraclePolicy()
    with pytest.raises(ValueError, match="does not report the load share"):
        oracle.observe_info({"truth": {"first_contact_time": 0.4}})


def test_v1_weak_grasp_is_kept_by_the_sensor_oracle() -> None:
    r = play(V1_ENV, "sensor-oracle", "weak_grasp")  # the share stops at 30 %
    assert r.outcome == "kept" and r.release_time is None and r.load_t50 is None
    assert r.load_t10 == pytest.approx(0.46)


# -- the leaderboard ----------------------------------------------------------------------
def runs(env_id: str, policies: list[str]) -> dict[str, list[EpisodeResult]]:
    cases = [("firm_grasp", "none"), ("weak_grasp", "none"), ("none", "box")]
    return {p: [play(env_id, p, b, o) for b, o in cases] for p in policies}


def legacy_runs(policies: list[str]) -> dict[str, list[EpisodeResult]]:
    return {p: [legacy(r) for r in rs] for p, rs in runs(V0_ENV, policies).items()}


def test_v0_leaderboard_has_no_wrist_table_and_no_new_keys() -> None:
    v0 = legacy_runs(["oracle", "never-release"])
    rows = report.leaderboard(v0)
    for row in rows:
        assert not any(k.endswith("_median") and "from" in k for k in row)
        assert "share_at_release_median" not in row and "has_load_truth" not in row["summary"]
    md = report.leaderboard_markdown(rows)
    assert report.wrist_truth_markdown(rows) == ""
    assert "load-transfer onset" not in md and "wrist-sensor bound" not in md
    assert md.splitlines()[0].count("|") == 10  # the nine v0 columns


def test_v1_leaderboard_scores_what_a_wrist_sensor_can_see() -> None:
    v1 = runs(V1_ENV, ["sensor-oracle", "fixed-delay", "never-release"])
    rows = report.leaderboard(v1)
    by = {r["policy"]: r for r in rows}
    assert by["sensor-oracle"]["reference"] == "wrist-sensor bound"
    assert not by["sensor-oracle"]["upper_bound"]
    so = by["sensor-oracle"]
    assert so["release_delay_from_contact_median"] == pytest.approx(0.24)
    assert so["release_delay_from_onset_median"] == pytest.approx(0.2)
    assert so["share_at_release_median"] == pytest.approx(0.55)
    assert so["released_below_half_share"] == 0.0
    # fixed delay lets go 0.5 s after contact: 0.92 s, all the load moved on the firm grasp,
    # the weak partner's 30 % on the weak one (a drop)
    fd = by["fixed-delay"]
    assert fd["release_delay_from_contact_median"] == pytest.approx(0.52)
    assert fd["share_at_release_median"] == pytest.approx(0.65)
    assert fd["released_below_half_share"] == 0.5
    assert so["rest_delay_median"] == pytest.approx(0.12)
    assert so["travel_after_collision_median"] == pytest.approx(0.022)
    assert by["never-release"]["share_at_release_median"] is None
    assert report.target_check(rows) == {}  # none of these policies has targets
    md = report.leaderboard_markdown(rows, "fake v1")
    table = md.split("Load-transfer onset")[0].strip().split("\n\n")[-1].splitlines()
    assert "release delay from the secure grasp" in table[0] and len(table) == 2 + len(rows)
    line = next(t for t in table if t.startswith("| sensor-oracle (wrist-sensor bound)"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == "0.040 / 0.040 / 0.040" and cells[2] == "0.200 / 0.200 / 0.200"
    head = md.split("\n\n")[1].splitlines()  # the headline: the delay from first contact
    assert "release delay from first contact" in head[0]
    first = next(t for t in head if t.startswith("| sensor-oracle (wrist-sensor bound)"))
    assert [c.strip() for c in first.strip("|").split("|")][6] == "0.240 / 0.240 / 0.240"
    assert cells[3] == "55" and cells[4].startswith("0.0 [")
    assert cells[5] == "0.020" and cells[6] == "0.120 / 0.120 / 0.120" and cells[7] == "0.022"
    assert cells[8].startswith("33.3 [")  # the box hit overloaded the sensor: 1 of 3 episodes
    assert "61 % transfer" in md


def test_mixed_board_shows_dashes_for_v0_rows() -> None:
    mixed = {**runs(V1_ENV, ["sensor-oracle"]), "oracle": legacy_runs(["oracle"])["oracle"]}
    md = report.wrist_truth_markdown(report.leaderboard(mixed))
    line = next(t for t in md.splitlines() if t.startswith("| oracle"))
    assert line.count("–") == 8


def test_only_a_v1_leaderboard_counts_the_dropped_objects(tmp_path: Path) -> None:
    v1 = runs(V1_ENV, ["fixed-delay", "never-release"])
    md = report.write_leaderboard(
        report.leaderboard(v1), tmp_path / "v1", "fake v1", v1
    ).read_text()
    dropped = md.split("| dropped % |")[1].split("\n\n")[0].splitlines()
    row = {ln.split("|")[1].strip(): ln for ln in dropped if ln.startswith("| ")}
    # fixed delay lets go of the weak grasp, which falls; never-release drops nothing
    assert any("(1/1)" in c for c in row["fixed-delay"].split("|"))
    assert "(1/" not in row["never-release"] and report.DROPPED_NOTE in md
    v0 = legacy_runs(["oracle", "never-release"])
    md0 = report.write_leaderboard(report.leaderboard(v0), tmp_path / "v0", "v0", v0).read_text()
    assert "| dropped % |" not in md0 and report.DROPPED_NOTE not in md0
