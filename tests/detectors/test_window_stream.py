"""WindowStreamingDetector: equal to StreamingDetector on the paper pipeline, other estimators,
class order, own buffers, errors, and running inside HandOver-v1."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import Pipeline, make_pipeline

from handover_gym.detectors import DETECTOR_CLASSES
from handover_gym.detectors.baselines import (
    ForceThresholdDetector,
    make_knn_detector,
    make_svm_detector,
)
from handover_gym.detectors.dataset import synthetic_windows
from handover_gym.detectors.features import windows_to_channels
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.streaming import StreamingDetector
from handover_gym.detectors.window_stream import WindowStreamingDetector

N = 1024


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    return synthetic_windows(25, rng=7)


@pytest.fixture(scope="module")
def X(data: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return windows_to_channels(data[0])


@pytest.fixture(scope="module")
def pipe(X: np.ndarray, data: tuple[np.ndarray, np.ndarray]) -> Pipeline:
    return make_paper_detector().fit(X, data[1])


def _stream(seed: int, n: int = 1800) -> np.ndarray:
    """Noise, a load ramp on Fz and a transient on Fx (N); 1 kHz samples."""
    rng = np.random.default_rng(seed)
    w = rng.normal(scale=0.1, size=(n, 6))
    w[:, 2] += np.clip((np.arange(n) - 700) / 500, 0, 1) * 4
    w[1100:1130, 0] += 8 * np.sin(np.arange(30))[: max(0, n - 1100)]
    return w


def _run(det: object, stream: np.ndarray, period: int, t0: float = 0.0) -> list:
    out = []
    for i in range(0, len(stream), period):
        out += det.push(stream[i : i + period], t0 + i * 0.001, 0.001)  # type: ignore[attr-defined]
    return out


def _assert_same_decisions(a: list, b: list) -> None:
    assert len(a) == len(b) > 0
    np.testing.assert_allclose([t for t, _ in a], [t for t, _ in b], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array([p for _, p in a]), np.array([p for _, p in b]), atol=1e-9)


@pytest.mark.parametrize("warmup", ["wait", "pad"])
def test_equals_streaming_detector_on_the_paper_pipeline(pipe: Pipeline, warmup: str) -> None:
    stream = _stream(0)
    ours = WindowStreamingDetector(pipe, warmup=warmup)
    ref = StreamingDetector.from_pipeline(pipe, warmup=warmup)
    got, want = _run(ours, stream, 20, t0=0.5), _run(ref, stream, 20, t0=0.5)
    _assert_same_decisions(got, want)
    np.testing.assert_allclose(ours.probabilities, ref.probabilities, atol=1e-9)
    assert ours.sample_count == ref.sample_count == 1800
    if warmup == "wait":  # decisions every 20 samples once 1024 are in: samples 1040, 1060...
        assert got[0][0] == pytest.approx(0.5 + 1.039) and len(got) == (1800 - 1040) // 20 + 1
    # irregular pushes (one sample, many periods at once, a wrap of the ring) change nothing
    again = WindowStreamingDetector(pipe, warmup=warmup)
    irregular = []
    for a, b in [(0, 1), (1, 777), (777, 790), (790, 1799), (1799, 1800)]:
        irregular += again.push(stream[a:b], 0.5 + a * 0.001, 0.001)
    _assert_same_decisions(irregular, got)


def test_window_rows_are_the_offline_rows(pipe: Pipeline) -> None:
    """The decision at sample i is predict_proba of windows_to_channels of the last N samples,
    reordered to DETECTOR_CLASSES."""
    stream = _stream(1, 1300)
    det = WindowStreamingDetector(pipe, rate_hz=100.0)
    decisions = _run(det, stream, 37)
    ends = [round(t * 1000) for t, _ in decisions]
    assert ends == list(range(1029, 1300, 10))  # every 10 samples once 1024 are in
    rows = windows_to_channels(np.stack([stream[e - N + 1 : e + 1] for e in ends]))
    np.testing.assert_allclose(
        np.array([p for _, p in decisions]), pipe.predict_proba(rows), rtol=0, atol=1e-12
    )


def test_knn_pipeline(X: np.ndarray, data: tuple[np.ndarray, np.ndarray]) -> None:
    est = make_knn_detector(3).fit(X, data[1])
    det = WindowStreamingDetector(est)
    stream = _stream(2, 1300)
    decisions = _run(det, stream, 20)
    assert len(decisions) == (1300 - 1040) // 20 + 1
    p = np.array([d[1] for d in decisions])
    ends = [round(t * 1000) for t, _ in decisions]
    rows = windows_to_channels(np.stack([stream[e - N + 1 : e + 1] for e in ends]))
    # kNN's classes_ are sorted like DETECTOR_CLASSES: the columns are predict_proba's
    np.testing.assert_allclose(p, est.predict_proba(rows), rtol=0, atol=1e-12)
    assert det.classes_ == DETECTOR_CLASSES


def test_force_threshold_one_hot_and_reordered(X: np.ndarray, data: tuple) -> None:
    y = data[1]
    est = ForceThresholdDetector().fit(X, y)
    det = WindowStreamingDetector(make_pipeline(est))
    stream = _stream(3, 2500)
    decisions = _run(det, stream, 20)
    p = np.array([d[1] for d in decisions])
    assert set(np.unique(p)) <= {0.0, 1.0} and np.all(p.sum(axis=1) == 1.0)
    # the class of each one-hot vector is the estimator's predict on the same window
    ends = [round(t * 1000) for t, _ in decisions][::25]
    rows = windows_to_channels(np.stack([stream[e - N + 1 : e + 1] for e in ends]))
    names = [DETECTOR_CLASSES[k] for k in p[::25].argmax(axis=1)]
    assert names == list(est.predict(rows))


def test_missing_classes_get_zero_and_predict_only_is_one_hot(X: np.ndarray, data: tuple) -> None:
    y = data[1]
    keep = y != "collision"
    two = make_knn_detector(3).fit(X[keep], y[keep])  # grasp, noise only
    det = WindowStreamingDetector(two)
    p = np.array([d[1] for d in _run(det, _stream(4, 1400), 100)])
    assert det.estimator_classes == ("grasp", "noise")
    np.testing.assert_array_equal(p[:, 0], 0.0)
    np.testing.assert_allclose(p[:, 1:].sum(axis=1), 1.0)

    svm = make_svm_detector().fit(X, y)  # SVC without probability: predict only
    assert not hasattr(svm, "predict_proba")
    det = WindowStreamingDetector(svm)
    stream = _stream(5, 1400)
    decisions = _run(det, stream, 20)
    p = np.array([d[1] for d in decisions])
    ends = [round(t * 1000) for t, _ in decisions]
    rows = windows_to_channels(np.stack([stream[e - N + 1 : e + 1] for e in ends]))
    expected = np.zeros_like(p)
    expected[np.arange(len(ends)), [DETECTOR_CLASSES.index(c) for c in svm.predict(rows)]] = 1
    np.testing.assert_array_equal(p, expected)


def test_per_axis_and_short_windows(data: tuple) -> None:
    w, y = data
    est = make_knn_detector(3).set_params(
        features__energy__wpt__n_channels=6, features__subband__n_channels=6
    )
    est.fit(windows_to_channels(w, per_axis=True), y)
    det = WindowStreamingDetector(est, per_axis=True)
    assert det.n_channels == 6 and len(_run(det, _stream(6, 1100), 20)) == 4
    with pytest.raises(ValueError, match="per_axis"):
        WindowStreamingDetector(est)  # 6 x 1024 inputs, 2 x 1024 rows

    short = ForceThresholdDetector().fit(windows_to_channels(w[:, -256:]), y)
    det = WindowStreamingDetector(short, n_samples=256, rate_hz=250.0)
    decisions = _run(det, _stream(7, 300), 20)
    assert [round(t * 1000) for t, _ in decisions] == list(range(255, 300, 4))


def test_fresh_and_copies_share_the_estimator_not_the_buffers(pipe: Pipeline) -> None:
    stream = _stream(8, 1700)
    det = WindowStreamingDetector(pipe)
    _run(det, stream[:1500], 100)
    before = det.probabilities
    for other in (det.fresh(), copy.deepcopy(det), copy.copy(det)):
        assert other.estimator is det.estimator
        assert other._ring is not det._ring
        _run(other, stream[1500:], 100)
        other.reset()
        np.testing.assert_array_equal(det.probabilities, before)
        assert det.sample_count == 1500
    twin = copy.deepcopy(det)
    restored = pickle.loads(pickle.dumps(det))
    assert twin.sample_count == restored.sample_count == 1500
    want = _run(det, stream[1500:], 20, t0=1.5)
    _assert_same_decisions(_run(twin, stream[1500:], 20, t0=1.5), want)
    _assert_same_decisions(_run(restored, stream[1500:], 20, t0=1.5), want)


def test_reset_forgets_the_window(pipe: Pipeline) -> None:
    det = WindowStreamingDetector(pipe)
    _run(det, _stream(9, 1100), 50)
    assert det.probabilities.sum() == pytest.approx(1.0)
    det.reset()
    assert det.sample_count == 0 and np.all(det.probabilities == 0)
    assert _run(det, _stream(9, 1000), 20) == []


class _Named(ClassifierMixin, BaseEstimator):
    def __init__(self, names: tuple[str, ...] = ("grasp", "release")) -> None:
        self.names = names

    def fit(self, X: np.ndarray, y: np.ndarray) -> _Named:
        self.classes_ = np.array(self.names)
        self.n_features_in_ = X.shape[1]
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        return np.repeat(self.classes_[:1], len(X))


def test_errors(pipe: Pipeline, X: np.ndarray, data: tuple) -> None:
    with pytest.raises(NotFittedError, match="fitted"):
        WindowStreamingDetector(make_paper_detector())
    with pytest.raises(TypeError, match="estimator"):
        WindowStreamingDetector(object())
    with pytest.raises(ValueError, match="release"):
        WindowStreamingDetector(_Named().fit(X, data[1]))
    with pytest.raises(ValueError, match="rate_hz"):
        WindowStreamingDetector(pipe, rate_hz=300.0)
    with pytest.raises(ValueError, match="warmup"):
        WindowStreamingDetector(pipe, warmup="zero")
    with pytest.raises(ValueError, match="n_samples"):
        WindowStreamingDetector(pipe, n_samples=0)
    with pytest.raises(ValueError, match="2048"):
        WindowStreamingDetector(pipe, n_samples=512)
    det = WindowStreamingDetector(pipe)
    with pytest.raises(ValueError, match="dt"):
        det.push(np.zeros((20, 6)), 0.0, 0.002)
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        det.push(np.zeros((20, 3)), 0.0, 0.001)
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        det.push(np.zeros(6), 0.0, 0.001)
    bad = np.zeros((20, 6))
    bad[3, 4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        det.push(bad, 0.0, 0.001)
    assert det.sample_count == 0  # rejected pushes leave the buffer alone
    assert det.push(np.zeros((0, 6)), 0.0, 0.001) == []
    with pytest.raises(ValueError, match="rows"):
        det.decide_rows(np.zeros((2, 100)))


def test_runs_inside_handover_v1(pipe: Pipeline) -> None:
    import handover_gym.envs  # noqa: F401  (registers the ids)

    det = WindowStreamingDetector(pipe)
    env = gym.make("handover_gym/HandOver-v1", detector=det)
    try:
        own = env.unwrapped.detector  # type: ignore[attr-defined]
        assert isinstance(own, WindowStreamingDetector)
        assert own is not det and own.estimator is det.estimator and own._ring is not det._ring
        env.reset(seed=3)
        for _ in range(60):  # 1.2 s: the first window is full after 1.024 s
            env.step(0)
        assert own.sample_count == 60 * 20
        assert own.probabilities.sum() == pytest.approx(1.0)
        assert det.sample_count == 0  # the object handed in is never stepped
    finally:
        env.close()
