"""Tests of the squeeze study: protocol datasets (.npz + JSON), findings, the quick run."""

from __future__ import annotations

import dataclasses
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from handover_gym.envs.squeeze.provenance import squeeze_code_digest
from handover_gym.evaluation.squeeze.experiments import (
    CLASSIFIERS,
    Score,
    StudyConfig,
    StudyResults,
)
from handover_gym.evaluation.squeeze.protocol import (
    DatasetSpec,
    generate_dataset,
    load_dataset,
    merge_datasets,
    save_dataset,
    study_protocol,
)
from handover_gym.evaluation.squeeze.report import FINDINGS
from handover_gym.evaluation.squeeze.study import main

FIGURES = (
    "accuracy_2f85.png",
    "accuracy_rg6.png",
    "accuracy_softhand.png",
    "accuracy_barrett.png",
    "transfer.png",
    "pca.png",
)


def _spec(name: str) -> DatasetSpec:
    return next(s for s in study_protocol() if s.name == name)


def test_dataset_sizes_round_trip_and_hash(tmp_path: Path) -> None:
    spec = _spec("rg6 everyday")  # the study's 198 / 54 / 54
    small = dataclasses.replace(spec, sizes=(20, 9, 10))
    ds = generate_dataset(small, seed=5)
    assert Counter(ds.split) == {"train": 20, "val": 9, "test": 10}
    per_object = Counter(zip(ds.y, ds.split, strict=True))
    assert {per_object[(o, "val")] for o in set(ds.y)} == {1}
    assert {per_object[(o, "train")] for o in set(ds.y)} == {2, 3}  # 20 over 9 objects
    assert ds.n_channels == 2 and ds.X.dtype == np.float32
    path = save_dataset(ds, tmp_path / "rg6")
    back = load_dataset(path)
    for a, b in zip(back[:5], ds[:5], strict=True):
        np.testing.assert_array_equal(a, b)
    assert back.meta["seed"] == 5 and back.meta["versions"]["numpy"] == np.__version__
    assert back.meta["squeeze_code_digest"] == squeeze_code_digest()
    blob = bytearray(path.read_bytes())
    blob[-10] ^= 0xFF
    path.write_bytes(bytes(blob))
    with pytest.raises(ValueError, match="hash"):
        load_dataset(path)


def test_dataset_is_seeded() -> None:
    spec = dataclasses.replace(_spec("2f85 foams6 100%"), sizes=(12, 6, 6))
    a, b, c = generate_dataset(spec, 1), generate_dataset(spec, 1), generate_dataset(spec, 2)
    np.testing.assert_array_equal(a.X, b.X)
    assert a.X.shape != c.X.shape or not np.array_equal(a.X, c.X, equal_nan=True)


def test_squeeze_only_view_ends_at_release_and_merge() -> None:
    spec = dataclasses.replace(_spec("softhand everyday a1 fast"), sizes=(18, 9, 9))
    ds = generate_dataset(spec)
    s = ds.squeeze_only()
    n_full, n_s = ds.X.shape[1] // 2, s.X.shape[1] // 2
    assert n_s == ds.release_index.max() < n_full
    valid = np.isfinite(s.X[:, :n_s]).sum(axis=1)
    np.testing.assert_array_equal(valid, ds.release_index)
    both = merge_datasets("both", [ds, ds])
    assert len(both.y) == 2 * len(ds.y) and both.meta["merged"] == [spec.name, spec.name]


def test_barrett_dataset_has_107_channels() -> None:
    spec = dataclasses.replace(_spec("barrett everyday a1 1.2"), sizes=(18, 9, 9))
    ds = generate_dataset(spec)
    assert ds.n_channels == 107 and ds.X.shape[1] % 107 == 0


def test_bad_sizes() -> None:
    spec = dataclasses.replace(_spec("rg6 everyday"), sizes=(20, 3, 9))
    with pytest.raises(ValueError, match="sizes"):
        generate_dataset(spec)


def _fake_results(acc: dict[str, dict[str, float]], pca: dict[str, float]) -> StudyResults:
    """A StudyResults with given accuracies per (dataset, classifier) and PCA shares."""
    res = StudyResults(StudyConfig())
    empty = np.array([])
    for d, row in acc.items():
        res.specs[d] = {}
        for c in CLASSIFIERS:
            fit = 10.0 if c == "LSTM" else 0.5
            res.scores[(d, c)] = Score(row.get(c, row.get("*", 0.5)), 0.5, fit, {}, empty, empty)
    res.pca = {g: {"first_two": v} for g, v in pca.items()}
    return res


def test_findings_hold_and_differ() -> None:
    speeds = ("0.68%", "14.45%", "50.85%", "100%")
    acc: dict[str, dict[str, float]] = {}
    for i, s in enumerate(speeds):
        knn = 0.95 - 0.1 * i
        acc[f"2f85 foams6 {s}"] = {"raw-kNN": knn, "feature-kNN": knn, "*": 0.97}
    acc["barrett everyday a1 0.6"] = {"raw-kNN": 1.0, "feature-kNN": 0.99, "*": 0.95}
    acc["rg6 everyday"] = {"feature-kNN": 0.9, "*": 0.97}
    res = _fake_results(acc, {"2f85": 0.7, "rg6": 0.65, "softhand": 0.8, "barrett": 0.3})
    verdicts = {f["finding"]: f["verdict"] for f in findings_subset(res)}
    assert all(v == "holds" for v in verdicts.values()), verdicts
    # a fast squeeze as good as a slow one: the speed finding differs, and says why
    acc["2f85 foams6 100%"] = {"*": 0.97}
    res = _fake_results(acc, {"2f85": 0.7, "rg6": 0.65, "softhand": 0.8, "barrett": 0.7})
    verdicts = {f["finding"]: f["verdict"] for f in findings_subset(res)}
    speed = next(v for k, v in verdicts.items() if "drop with speed" in k)
    assert speed.startswith("differs, because the kNNs do not lose accuracy")
    assert next(v for k, v in verdicts.items() if k.startswith("PCA")).startswith("differs")


def findings_subset(res: StudyResults) -> list[dict]:
    """The findings that need only the datasets of :func:`_fake_results`."""
    from handover_gym.evaluation.squeeze import report as rep

    return [f(res) for f in (rep._barrett, rep._rg6, rep._f85_speed, rep._pca, rep._training_time)]


@pytest.mark.slow
def test_quick_study_writes_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The whole quick study (≈ 40 s): every section, figure and finding."""
    out = tmp_path / "study"
    assert main(["--out", str(out), "--quick", "--no-progress"]) == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 5000, name
    report = (out / "report.md").read_text()
    for section in (
        "## Chapter 4's findings, checked",
        "## Datasets (protocol)",
        "## Test accuracy",
        "## Transfer",
        "## PCA",
        "## Real data: iCub",
    ):
        assert section in report
    results = json.loads((out / "results.json").read_text())
    assert len(results["findings"]) == len(FINDINGS)
    assert all(
        f["verdict"] == "holds" or f["verdict"].startswith("differs, because ")
        for f in results["findings"]
    )
    assert all(0.0 <= a <= 1.0 for a in results["accuracy"].values())
    assert results["icub"]["n_grasps"] == 203
    assert results["icub"]["accuracy"]["feature-SVM"][0] > 0.5  # chance is 0.1
    out_text = capsys.readouterr().out
    assert "wrote" in out_text and out_text.count("\n- ") == len(FINDINGS)
