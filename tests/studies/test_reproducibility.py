"""The reproducibility study's comparisons, on small synthetic stage outputs."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_loader import load_study

study = load_study("reproducibility")


def test_ulp_noise_moves_every_value_by_at_most_one_ulp() -> None:
    x = np.random.default_rng(0).random(1000) * 10
    d = np.abs(study.ulp_noise(x, np.random.default_rng(1)) - x)
    assert np.all(d > 0) and np.all(d <= np.spacing(x))


def test_selection_stability_counts_changes_and_the_margin() -> None:
    y = np.repeat([0, 1], 20)
    X = np.random.default_rng(0).random((40, 20)) + y[:, None] * np.linspace(0.0, 3.0, 20)
    res = study.selection_stability(X, y, draws=3)
    assert set(res["changed"]) == set(study.NOISES)
    assert all(c == [0, 0, 0] for c in res["changed"].values())
    top13, top14 = res["scores"]
    assert top13 >= top14 and res["margin_rel"] == pytest.approx((top13 - top14) / top13)


def test_physics_row_names_the_first_differing_input() -> None:
    ref = np.array([["a"] * 8, ["b"] * 8])
    assert study._physics_row(ref, ref.copy()).startswith("bit-identical")
    run = ref.copy()
    run[1, 4] = "x"  # the applied forces of call 1
    run[1, 7] = "y"
    row = study._physics_row(ref, run)
    assert "call 1 of 2" in row and "applied forces" in row and "0 calls with equal" in row
    own = ref.copy()
    own[0, 7] = "z"  # equal inputs and state, different output: MuJoCo's own
    assert "1 calls with equal inputs" in study._physics_row(ref, own)


def test_first_parting_skips_identical_stages() -> None:
    rows = [
        ("BLAS loaded", "anything"),
        ("1. physics (scene calls)", "bit-identical (3 calls)"),
        ("3. WPT energies", "max rel. 0"),
        ("5. RVM fit, 1 BLAS thread", "9 vectors, probabilities differ"),
        ("6. chain on own windows", "1 of 13 energies differ"),
    ]
    assert study._first_parting(rows).startswith("5. RVM fit")
    assert study._first_parting(rows[:3]).startswith("nowhere")


def test_rel_is_zero_only_when_identical() -> None:
    a = np.array([1.0, 2.0])
    assert study._rel(a, a.copy()) == 0.0
    assert study._rel(a, np.nextafter(a, 3.0)) > 0.0
    assert study._rel(a, np.ones(3)) == float("inf")
