"""Model files: round trip, bundled model, per-file cache, class checks, and a clear ValueError
for every broken or hostile file."""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np
import pytest
from sklearn.pipeline import Pipeline

import handover_gym.detectors as detectors
from handover_gym.detectors import model_io
from handover_gym.detectors.dataset import synthetic_windows
from handover_gym.detectors.features import windows_to_channels
from handover_gym.detectors.model_io import FORMAT_VERSION, load_detector, load_spec, save_detector
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.streaming import StreamingDetector


@pytest.fixture(scope="module")
def fitted() -> tuple[Pipeline, np.ndarray]:
    w, y = synthetic_windows(20, rng=3)
    X = windows_to_channels(w)
    return make_paper_detector().fit(X, y), X


@pytest.fixture
def saved(tmp_path: Path, fitted: tuple[Pipeline, np.ndarray]) -> Path:
    return save_detector(fitted[0], tmp_path / "m", metadata={"training_data_sha256": "abc"})


def test_round_trip(saved: Path, fitted: tuple[Pipeline, np.ndarray]) -> None:
    pipe, X = fitted
    assert saved.name == "m.npz" and saved.with_suffix(".json").exists()
    det = load_detector(saved)
    assert isinstance(det, StreamingDetector) and det.rate_hz == 50.0
    assert det.classes_ == ("collision", "grasp", "noise")
    got = np.array([det.decide(x.reshape(2, 1024)) for x in X[:10]])
    np.testing.assert_allclose(got, pipe.predict_proba(X[:10]), rtol=0, atol=1e-12)
    for name in (saved.with_suffix(""), saved.with_suffix(".json"), str(saved)):
        assert load_detector(name, rate_hz=100).rate_hz == 100.0
    doc = json.loads(saved.with_suffix(".json").read_text())
    assert doc["format_version"] == 1  # no level features: the oldest version that holds it
    assert "n_level" not in doc["feature_spec"]
    assert doc["feature_spec"]["n_features"] == 77 and len(doc["selected_energies"]) == 13
    assert doc["metadata"]["training_data_sha256"] == "abc"
    assert "scikit-learn" in doc["metadata"]["library_versions"]
    assert doc["n_relevance_vectors"] == len(pipe.named_steps["clf"].relevance_vectors_)
    with np.load(saved, allow_pickle=False) as z:  # plain arrays only
        assert all(z[k].dtype != object for k in z.files)
    # a streaming detector and a spec save to identical files
    other = save_detector(load_detector(saved), saved.parent / "again")
    assert other.read_bytes() == saved.read_bytes()


def test_bundled_model_loads_by_name() -> None:
    det = detectors.load_detector("wpt-rvm")
    assert det.classes_ == ("collision", "grasp", "noise")
    # the bundled in-loop variant: 13 energies + 2 x 32 subband values + 2 x 3 level features
    assert det.spec.n_samples == 1024 and det.spec.n_features == 83 and det.spec.n_level == 3
    assert det.push(np.zeros((1020, 6)), 0.0, 0.001) == []  # warm-up: a full window first
    p = det.push(np.zeros((20, 6)), 1.02, 0.001)
    assert len(p) == 1 and p[0][0] == pytest.approx(1.039) and p[0][1].sum() == pytest.approx(1.0)


def _rewrite_npz(path: Path, **changes: np.ndarray) -> None:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())
    doc = json.loads(path.with_suffix(".json").read_text())
    doc["npz_sha256"] = hashlib.sha256(buf.getvalue()).hexdigest()
    path.with_suffix(".json").write_text(json.dumps(doc))


def _edit_json(path: Path, **changes: object) -> None:
    doc = json.loads(path.with_suffix(".json").read_text())
    doc.update(changes)
    path.with_suffix(".json").write_text(json.dumps(doc))


def test_truncated_npz(saved: Path) -> None:
    saved.write_bytes(saved.read_bytes()[:500])
    with pytest.raises(ValueError, match="does not match"):
        load_detector(saved)


def test_truncated_npz_with_matching_hash(saved: Path) -> None:
    blob = saved.read_bytes()[:500]
    saved.write_bytes(blob)
    _edit_json(saved, npz_sha256=hashlib.sha256(blob).hexdigest())
    with pytest.raises(ValueError, match=r"corrupt \.npz"):
        load_detector(saved)


def test_corrupt_json(saved: Path) -> None:
    saved.with_suffix(".json").write_text('{"format": "handover-gym-detector", ')
    with pytest.raises(ValueError, match=r"m\.json. is not valid JSON"):
        load_detector(saved)


def test_wrong_version_and_format(saved: Path) -> None:
    _edit_json(saved, format_version=99)
    with pytest.raises(ValueError, match="format version 99"):
        load_detector(saved)
    _edit_json(saved, format="something-else")
    with pytest.raises(ValueError, match="not a handover-gym-detector"):
        load_detector(saved)


def test_mismatched_shapes(saved: Path) -> None:
    with np.load(saved, allow_pickle=False) as z:
        coef = z["coef"]
    _rewrite_npz(saved, coef=coef[:, :-1])
    with pytest.raises(ValueError, match="'coef' has shape"):
        load_detector(saved)
    doc = json.loads(saved.with_suffix(".json").read_text())
    doc["shapes"]["coef"] = list(coef[:, :-1].shape)
    saved.with_suffix(".json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"inconsistent model.*coef"):
        load_detector(saved)


def test_object_array_is_refused_without_unpickling(saved: Path) -> None:
    with np.load(saved, allow_pickle=False) as z:
        shape = z["intercept"].shape
    _rewrite_npz(saved, intercept=np.array([{"evil": 1}] * shape[0], dtype=object))
    with pytest.raises(ValueError, match=r"corrupt \.npz|pickle"):
        load_detector(saved)


def test_missing_files_and_unknown_name(tmp_path: Path, saved: Path) -> None:
    with pytest.raises(ValueError, match="bundled models: wpt-rvm"):
        load_detector("no-such-model")
    saved.unlink()
    with pytest.raises(ValueError, match="does not exist"):
        load_spec(saved.with_suffix(".json"))


def test_atomic_write_keeps_old_files_on_failure(
    saved: Path, fitted: tuple[Pipeline, np.ndarray], monkeypatch: pytest.MonkeyPatch
) -> None:
    before = {p.name: p.read_bytes() for p in saved.parent.iterdir()}

    def boom(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(model_io.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_detector(fitted[0], saved)
    after = {p.name: p.read_bytes() for p in saved.parent.iterdir()}
    assert after == before  # no temp file left, old model intact
    monkeypatch.undo()
    assert os.path.exists(saved)
    load_detector(saved)


def test_unfitted_or_foreign_objects() -> None:
    with pytest.raises(ValueError, match="fitted RVMClassifier"):
        save_detector(make_paper_detector(), "/tmp/never-written")
    with pytest.raises(TypeError, match="cannot save"):
        save_detector(object(), "/tmp/never-written")
    assert not os.path.exists("/tmp/never-written.npz")


def test_load_detector_returns_new_detectors_sharing_one_cached_plan(
    saved: Path, fitted: tuple[Pipeline, np.ndarray], tmp_path: Path
) -> None:
    a, b = load_detector(saved), load_detector(str(saved.with_suffix("")))
    assert a is not b and a.plan is b.plan and a.spec is b.spec
    a.push(np.zeros((1040, 6)), 0.0, 0.001)
    assert a.sample_count == 1040 and b.sample_count == 0
    # a detector object is copied, never handed back
    c = load_detector(a)
    assert c is not a and c.plan is a.plan and c.sample_count == 0
    assert load_detector("wpt-rvm", rate_hz=100).plan is load_detector("wpt-rvm").plan
    assert load_detector(saved, method="matrix").plan is not a.plan
    # new contents at the same path: read and compiled again
    X = fitted[1]
    w, y = synthetic_windows(20, rng=4)
    other = make_paper_detector(n_energy=5).fit(windows_to_channels(w), y)
    save_detector(other, saved)
    d = load_detector(saved)
    assert d.plan is not a.plan and d.spec.energy_indices.size == 5
    np.testing.assert_allclose(
        d.decide(X[0].reshape(2, 1024)), other.predict_proba(X[:1])[0], atol=1e-9
    )


def test_classes_must_be_the_handover_classes(
    saved: Path, fitted: tuple[Pipeline, np.ndarray], tmp_path: Path
) -> None:
    doc = json.loads(saved.with_suffix(".json").read_text())
    doc["classes"] = ["grasp", "collision", "noise"]  # reordered: probabilities in wrong slots
    saved.with_suffix(".json").write_text(json.dumps(doc))
    assert load_spec(saved).classes == ("grasp", "collision", "noise")  # a valid spec ...
    with pytest.raises(ValueError, match=r"classes \['grasp', 'collision', 'noise'\]"):
        load_detector(saved)  # ... but not a HandOver detector
    w, y = synthetic_windows(10, rng=5)
    binary = make_paper_detector(n_energy=4).fit(
        windows_to_channels(w), np.where(y == "grasp", "grasp", "other")
    )
    path = save_detector(binary, tmp_path / "binary")
    with pytest.raises(ValueError, match=r"exactly \['collision', 'grasp', 'noise'\]"):
        load_detector(path)
    with pytest.raises(ValueError, match="the pipeline has classes"):
        load_detector(binary)
    with pytest.raises(ValueError, match="the streaming detector has classes"):
        load_detector(StreamingDetector.from_pipeline(binary))
    with pytest.raises(TypeError, match="got int"):
        load_detector(5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="empty"):
        load_detector("")


def test_hostile_spec_is_refused_before_allocating(saved: Path) -> None:
    doc = json.loads(saved.with_suffix(".json").read_text())
    doc["feature_spec"]["n_samples"] = 2**20  # the plan would need (n x n) operators: 8 TB
    saved.with_suffix(".json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"n_samples must be in \[2, 4096\]"):
        load_detector(saved)
    doc["feature_spec"].update(n_samples=1024, maxlevel=40)
    saved.with_suffix(".json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="maxlevel must be in"):
        load_detector(saved)


def test_oversized_model_member_is_refused_before_decompression(
    saved: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with np.load(saved, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["padding"] = np.zeros(200_000)  # 1.6 MB inflated, ~2 kB compressed
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    saved.write_bytes(buf.getvalue())
    _edit_json(saved, npz_sha256=hashlib.sha256(buf.getvalue()).hexdigest())
    monkeypatch.setattr(model_io, "MAX_MODEL_BYTES", 1 << 20)
    with pytest.raises(ValueError, match=r"model file .*'padding\.npy' decompresses"):
        load_detector(saved)


def test_fifo_model_file_does_not_hang(saved: Path) -> None:
    saved.unlink()
    os.mkfifo(saved)
    with pytest.raises(ValueError, match="not a regular file"):
        load_detector(saved)


@pytest.fixture(scope="module")
def level_fitted() -> tuple[Pipeline, np.ndarray]:
    w, y = synthetic_windows(20, rng=4)
    X = windows_to_channels(w * np.linspace(0.5, 4.0, len(w))[:, None, None])
    return make_paper_detector(use_level=True).fit(X, y), X


@pytest.fixture
def level_saved(tmp_path: Path, level_fitted: tuple[Pipeline, np.ndarray]) -> Path:
    return save_detector(level_fitted[0], tmp_path / "lv")


def test_level_model_round_trip(
    level_saved: Path, level_fitted: tuple[Pipeline, np.ndarray]
) -> None:
    pipe, X = level_fitted
    doc = json.loads(level_saved.with_suffix(".json").read_text())
    assert doc["format_version"] == FORMAT_VERSION == 2
    assert doc["feature_spec"]["n_level"] == 3 and doc["feature_spec"]["level_subband_level"] == 5
    assert doc["feature_spec"]["n_features"] == 83
    spec = load_spec(level_saved)
    assert spec.n_level == 3 and spec.level_subband_level == 5 and spec.n_features == 83
    det = load_detector(level_saved)
    got = np.array([det.decide(x.reshape(2, 1024)) for x in X[:8]])
    np.testing.assert_allclose(got, pipe.predict_proba(X[:8]), rtol=0, atol=1e-12)


def test_files_without_level_fields_load_as_no_level_features(saved: Path) -> None:
    # a model of the paper's features is written as version 1, as before level features
    doc = json.loads(model_io.model_files(saved)[1].read_text())
    assert doc["format_version"] == 1 and "n_level" not in doc["feature_spec"]
    spec = load_spec(saved)
    assert spec.n_level == 0 and spec.level_subband_level == 0 and spec.n_features == 77
    _edit_json(saved, format_version=2)  # version 2 must say it
    with pytest.raises(ValueError, match="version 2 needs feature_spec"):
        load_spec(saved)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"n_level": 7}, "n_level must be 0 or 3"),
        ({"n_level": -3}, "n_level must be 0 or 3"),
        ({"n_level": 3.5}, "must be an integer"),
        ({"n_level": "3"}, "must be an integer"),
        ({"n_level": True}, "must be an integer"),
        ({"level_subband_level": 0}, "disagree"),
        ({"level_subband_level": 99}, "level_subband_level must be in"),
        ({"level_subband_level": -1}, "level_subband_level must be in"),
    ],
)
def test_hostile_level_fields_are_refused(level_saved: Path, changes: dict, match: str) -> None:
    doc = json.loads(level_saved.with_suffix(".json").read_text())
    doc["feature_spec"].update(changes)
    level_saved.with_suffix(".json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=match):
        load_detector(level_saved)


def test_level_fields_in_a_version_1_file_are_refused(level_saved: Path) -> None:
    _edit_json(level_saved, format_version=1)
    with pytest.raises(ValueError, match="need format version 2"):
        load_spec(level_saved)


# -- numerical ranges of the model's values ---------------------------------------------------
@pytest.mark.parametrize(
    ("kind", "field", "value", "message"),
    [
        ("kernel", "gamma", 1e308, r"gamma must be a number in \(0, 1e\+06\]"),
        ("kernel", "gamma", 1e7, "gamma must be"),
        ("npz", "coef", 1e300, r"coef holds 1e\+300, beyond"),
        ("npz", "intercept", -1e300, "intercept holds"),
        ("npz", "relevance_vectors", 1e200, "relevance_vectors holds"),
        ("npz", "scaler_offset", 1e300, "scaler_offset holds"),
        ("npz", "scaler_scale", 1e300, "scaler_scale holds"),
        ("npz", "scaler_scale", 1e-300, "below the smallest feature scale"),
        ("spec", "sample_rate_hz", 1e300, "sample_rate_hz must be in"),
    ],
)
def test_absurd_model_values_are_refused(
    saved: Path, kind: str, field: str, value: float, message: str
) -> None:
    # gamma = 1e308 once loaded; its probabilities were NaN and detector-trigger never fired
    doc = json.loads(saved.with_suffix(".json").read_text())
    if kind == "kernel":
        _edit_json(saved, kernel={**doc["kernel"], field: value})
    elif kind == "spec":
        _edit_json(saved, feature_spec={**doc["feature_spec"], field: value})
    else:
        with np.load(saved, allow_pickle=False) as z:
            arr = np.array(z[field], dtype=np.float64)
        arr.flat[0] = value
        _rewrite_npz(saved, **{field: arr})
    with pytest.raises(ValueError, match=message):
        load_spec(saved)


def test_a_model_whose_output_is_not_a_probability_vector_is_refused(
    saved: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from handover_gym.detectors.wavelet_plan import DetectorPlan

    nan = np.array([np.nan, 0.5, 0.5])
    monkeypatch.setattr(DetectorPlan, "probabilities", lambda self, window: nan)
    with pytest.raises(ValueError, match=r"unusable model: on probe window 0 its output must be"):
        load_detector(saved)


def test_bundled_model_passes_the_probe_windows() -> None:
    plan = load_detector("wpt-rvm").plan
    for window in model_io.probe_windows(2, 1024):
        p = detectors.check_probability_vector(plan.probabilities(window), 3)
        assert p.shape == (3,)


@pytest.mark.parametrize(
    "p",
    [
        [0.2, 0.3],
        [0.2, 0.3, 0.4],
        [np.nan, 0.5, 0.5],
        [np.inf, 0.0, 0.0],
        [-0.1, 0.6, 0.5],
        [[0.2, 0.3, 0.5]],
        "abc",
        [1.0 + 2e-6, 0.0, 0.0],
    ],
)
def test_check_probability_vector_refuses(p: object) -> None:
    with pytest.raises(ValueError, match="detector output must be 3 finite, non-negative"):
        detectors.check_probability_vector(p, 3)


def test_check_probability_vector_accepts() -> None:
    assert detectors.check_probability_vector([1.0 - 5e-7, 0.0, 0.0], 3).dtype == np.float64
    assert detectors.check_probability_vector(np.array([0.0, 1.0], np.float32), 2).tolist() == [
        0.0,
        1.0,
    ]
