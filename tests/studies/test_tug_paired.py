"""``studies/tug_paired.py``: the paired comparison on hand-made tugs, its refusals."""

from __future__ import annotations

import doctest
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from study_loader import load_study

tug = load_study("tug_paired")


def test_a_shift_is_found_with_an_interval_that_excludes_zero() -> None:
    first = {k: 1.0 + 0.01 * k for k in range(40)}
    second = {k: v + 0.2 for k, v in first.items()}
    r = tug.compare(first, second)
    assert r.n_pairs == 40 and r.median_difference == pytest.approx(-0.2)
    assert r.interval[1] < 0 and (r.first_less, r.first_more, r.ties) == (40, 0, 0)
    assert r.sign_p < 1e-6


def test_equal_tugs_are_ties_and_say_nothing() -> None:
    same = {k: 0.9 for k in range(10)}
    r = tug.compare(same, {k: v + 0.005 for k, v in same.items()})
    assert r.ties == 10 and r.sign_p == 1.0
    assert r.interval == pytest.approx((-0.005, -0.005))  # the shift is measured, below TIE_N


def test_no_shared_episode_is_an_error() -> None:
    with pytest.raises(ValueError, match="share no episode"):
        tug.compare({0: 1.0}, {1: 1.0})


def test_different_suites_and_missing_files_are_refused(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suites = iter([("standard-v2", "a", {0: 1.0}), ("standard-v1", "b", {0: 1.0})])
    monkeypatch.setattr(tug, "_tugs", lambda path: next(suites))
    with pytest.raises(ValueError, match="different suites"):
        tug.report("x", "y")
    monkeypatch.undo()
    assert tug.main([str(tmp_path / "none.jsonl"), str(tmp_path / "none.jsonl")]) == 2
    assert "error:" in capsys.readouterr().err


def test_doctests() -> None:
    assert doctest.testmod(tug).failed == 0
