"""studies/rvm_sparsity.py: its shortcut (features once per set) is the whole pipeline's fit,
and its verdict follows the target (its refusal of stale recordings is
``detector_loop.check_env_digest``, tested in ``tests/evaluation/test_detector_loop.py``)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from handover_gym.detectors.dataset import WindowDataset, synthetic_windows
from handover_gym.detectors.features import windows_to_channels
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.train import fit_detector

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_loader import load_study


@pytest.fixture(scope="module")
def script() -> ModuleType:
    return load_study("rvm_sparsity")


def _part(n_per_class: int, seed: int, part: str) -> WindowDataset:
    w, y = synthetic_windows(n_per_class, rng=seed)
    return WindowDataset(w, y, np.full(len(y), part), {})


@pytest.mark.parametrize("scaling", [None, "standard"])
def test_sweep_is_the_whole_pipeline(script: ModuleType, scaling: str | None) -> None:
    """Features fitted once and the scale + clf steps per setting give the model that fitting
    the whole pipeline gives (same relevance vectors, same held-out predictions)."""
    train, test = _part(20, 0, "train"), _part(8, 1, "test")
    rows, _ = script.sweep(
        train,
        test,
        feature_sets={"E+S+L": {"use_level": True}},
        gamma_factors=(1.0,),
        scalings=(scaling,),
        linear=False,
        progress=False,
    )
    (row,) = rows
    whole, _ = fit_detector(make_paper_detector(use_level=True, scale=scaling), train)
    pred = whole.predict(windows_to_channels(test.windows))
    assert row.n_vectors == len(whole.named_steps["clf"].relevance_vectors_)
    assert row.gamma == pytest.approx(whole.named_steps["clf"].gamma_, rel=1e-12)
    np.testing.assert_array_equal(row.predictions, pred)
    assert row.accuracy == pytest.approx(float(np.mean(pred == test.labels)))


def test_verdict_follows_the_target(script: ModuleType) -> None:
    y = np.array(["grasp"] * 40)
    base = script.Row(
        model="RVM",
        features="E",
        scaling="raw",
        kernel="rbf",
        gamma=1.0,
        gamma_factor=1.0,
        n_vectors=15,
        accuracy=0.975,
        recall={"collision": np.nan, "grasp": 0.975, "noise": np.nan},
        fit_cpu_s=0.1,
        converged=True,
        predictions=y,
    )
    ctx = [dataclasses.replace(base, model="kNN")]
    hit = "\n".join(script.conclusion([base], ctx, 40))
    assert "reached by 1 setting(s)" in hit and "at most 1 of 40 windows wrong" in hit
    for miss in (
        dataclasses.replace(base, n_vectors=16),
        dataclasses.replace(base, accuracy=0.96),
    ):
        assert "not reached by any setting" in "\n".join(script.conclusion([miss], ctx, 40))
