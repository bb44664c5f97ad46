"""``detector-report --check``: the comparison of a fresh report with a committed one."""

from __future__ import annotations

import argparse
import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest

from handover_gym.evaluation import detector_study
from handover_gym.evaluation.detector_check import DECISION_BLOCK, check_table, compare


def _results() -> dict[str, Any]:
    trig = {
        "n": 100,
        "success": 0.95,
        "firm_obstacle_free": 16,
        "firm_handed_over": 1.0,
        "false_positive_release": 0.03,
        "false_negative": 0.0,
        "median_delay_from_contact_s": 0.55,
        "collision_stopped": 1.0,
        "n_collisions": 19,
    }
    per_class = {"grasp": {"precision": 0.2, "recall": 0.4, "support": 150}}
    return {
        "ours": {
            "dataset": {"n_test": 240},
            "table1": {"E+S": {"error_pct": 7.5, "n_relevance_vectors": 60, "fit_s": 1.0}},
            "table2": {"RVM": {"vectors": 60, "accuracy_pct": 92.5, "fit_s": 1.0}},
            "fisher": {"selected": [f"F:{i}" for i in range(13)]},
            "subband_sweep": [{"level": 5, "error_pct": 7.5, "n_features": 77}],
        },
        "inloop": {
            "meta": {"n_test_episodes": 120},
            "detectors": {
                "det": {
                    "window_accuracy": 0.9,
                    "n_test_windows": 240,
                    "decisions": {"n_decisions": 15000, "per_class": per_class},
                    "n_vectors": 80,
                    "fit_seconds": 3.0,
                    "trigger": trig,
                }
            },
        },
    }


def _row(rows: list[Any], figure: str) -> Any:
    (row,) = [r for r in rows if r.figure == figure]
    return row


def test_identical_results_pass_and_fit_times_are_not_compared() -> None:
    rows = compare(_results(), _results())
    assert rows and all(r.ok for r in rows)
    assert not [r for r in rows if "fit" in r.figure]
    assert "| figure | committed | fresh | tolerance | ok |" in check_table(rows)


def test_rate_tolerance_is_two_binomial_standard_errors() -> None:
    fresh = _results()
    fresh["ours"]["table1"]["E+S"]["error_pct"] = 10.0
    row = _row(compare(_results(), fresh), "table 1 E+S error (%)")
    assert row.tolerance == pytest.approx(
        200 * math.sqrt(0.1 * 0.9 / 240)
    )  # at the rate nearer 50 %
    assert row.ok
    fresh["ours"]["table1"]["E+S"]["error_pct"] = 12.0
    assert not _row(compare(_results(), fresh), "table 1 E+S error (%)").ok


def test_per_decision_rates_count_blocks_of_decisions() -> None:
    fresh = _results()
    grasp = fresh["inloop"]["detectors"]["det"]["decisions"]["per_class"]["grasp"]
    grasp["recall"] = 0.6  # 20 points: within 2 standard errors of 15 blocks of 10 decisions
    row = _row(compare(_results(), fresh), "det: grasp recall (%)")
    assert row.tolerance == pytest.approx(200 * math.sqrt(0.24 / (150 // DECISION_BLOCK)))
    assert row.ok
    grasp["recall"] = 0.7  # 30 points: beyond the 25.3 of the tolerance
    assert not _row(compare(_results(), fresh), "det: grasp recall (%)").ok


def test_counts_sets_delays_and_missing_figures() -> None:
    fresh = _results()
    fresh["ours"]["table2"]["RVM"]["vectors"] = 74  # 23 % more: within 25 %
    fresh["ours"]["fisher"]["selected"][:3] = ["T:a", "T:b", "T:c"]  # 3 of 13: the limit
    fresh["inloop"]["detectors"]["det"]["trigger"]["median_delay_from_contact_s"] = 0.60
    rows = compare(_results(), fresh)
    assert _row(rows, "table 2 RVM vectors").ok
    assert _row(rows, "Fisher-selected energies").ok
    assert _row(rows, "det: trigger median delay (s)").ok
    fresh["ours"]["table2"]["RVM"]["vectors"] = 76
    fresh["ours"]["fisher"]["selected"][3] = "T:d"
    fresh["inloop"]["detectors"]["det"]["trigger"]["median_delay_from_contact_s"] = 0.61
    del fresh["inloop"]["detectors"]["det"]["n_vectors"]
    bad = {r.figure for r in compare(_results(), fresh) if not r.ok}
    assert bad == {
        "table 2 RVM vectors",
        "Fisher-selected energies",
        "det: trigger median delay (s)",
        "det: vectors",
    }
    assert "missing" in check_table(compare(_results(), fresh))


def _args(tmp_path: Path, check: Path) -> argparse.Namespace:
    return argparse.Namespace(check=str(check), out=str(tmp_path / "fresh"))


@pytest.mark.parametrize("shift", [0.0, 5.0])
def test_check_exit_code(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, shift: float) -> None:
    committed = tmp_path / "committed"
    committed.mkdir()
    (committed / "results.json").write_text(json.dumps(_results()))

    def fresh_run(argv: list[str]) -> int:
        assert "--check" not in argv
        doc = copy.deepcopy(_results())
        doc["ours"]["table1"]["E+S"]["error_pct"] += shift
        out = Path(tmp_path / "fresh")
        out.mkdir(exist_ok=True)
        (out / "results.json").write_text(json.dumps(doc))
        return 0

    monkeypatch.setattr(detector_study, "main", fresh_run)
    raw = ["--check", str(committed), "--out", str(tmp_path / "fresh")]
    code = detector_study._check(_args(tmp_path, committed), raw)
    assert code == (1 if shift else 0)


def test_check_of_a_missing_directory_is_a_user_error(tmp_path: Path) -> None:
    assert detector_study.main(["--check", str(tmp_path / "nowhere")]) == 2
