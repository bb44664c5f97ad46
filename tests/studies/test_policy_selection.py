"""``studies/policy_selection.py``: the grids' benchmark commands are the ones the report
names, and a tiny grid on the fake env runs the benchmark and copies its leaderboards."""

from __future__ import annotations

import doctest
import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "evaluation"))  # the fake HandOver-v1

from study_loader import ROOT, load_study  # noqa: E402

selection = load_study("policy_selection")


def test_doctests() -> None:
    failed, attempted = doctest.testmod(selection)
    assert attempted >= 1 and failed == 0


def test_the_trigger_grid_is_the_reports_command() -> None:
    args = selection.benchmark_args("trigger", "/tmp/trigsel_final")
    report = selection.REPORT
    assert args[:4] == [
        "--suite",
        str(report / "policy-selection-v1.json"),
        "--heldout",
        str(report / "trigger-selection-v1.json"),
    ]
    specs = (report / "trigger" / "specs.txt").read_text().split()
    tail = ["--workers", "2", "--out", "/tmp/trigsel_final", "--no-progress", "--no-plots"]
    assert args[4:] == ["--policies", *specs, *tail, "--event-views", "0"]
    readme = (ROOT / "docs" / "reports" / "policy-selection" / "README.md").read_text()
    assert "python studies/policy_selection.py trigger" in readme
    assert "python studies/policy_selection.py ppo" in readme


def test_ppo_candidates_and_bad_input() -> None:
    args = selection.benchmark_args("ppo", "r", candidates=["/tmp/a.zip"])
    assert args[args.index("--policies") + 1 : args.index("--workers")] == [
        "learned",
        "learned:path=/tmp/a.zip",
    ]
    with pytest.raises(ValueError, match="unknown grid"):
        selection.benchmark_args("svm", "r")
    with pytest.raises(ValueError, match="--candidates is for the ppo grid"):
        selection.benchmark_args("trigger", "r", candidates=["x.zip"])


def test_a_tiny_trigger_grid_runs_and_copies(tmp_path: Path) -> None:
    report = tmp_path / "report"
    (report / "trigger").mkdir(parents=True)
    (report / "trigger" / "specs.txt").write_text("fixed-delay never-release\n")
    for name, seed in (("policy-selection-v1", 0), ("trigger-selection-v1", 10)):
        suite = {
            "name": name,
            "version": 0,
            "env_id": "fake_handover_v1:FakeHandOverV1-v0",
            "episodes": [
                {"seed": seed + i, "env_kwargs": {"behaviours": [b]}}
                for i, b in enumerate(["firm_grasp", "weak_grasp"])
            ],
        }
        (report / f"{name}.json").write_text(json.dumps(suite))
    runs = tmp_path / "runs"
    argv = ["trigger", "--runs", str(runs), "--workers", "1", "--report", str(report)]
    assert selection.main(argv) == 0
    for source, dest in selection.copies("trigger", runs, report):
        assert dest.read_bytes() == source.read_bytes()
    board = report / "trigger" / "trigger-selection-v1" / "leaderboard.json"
    assert "never-release" in board.read_text()
