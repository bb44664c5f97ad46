"""StreamingDetector: equality with the offline pipeline, schedule, warm-up, own state, errors."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from sklearn.pipeline import Pipeline

from handover_gym.detectors.dataset import synthetic_windows
from handover_gym.detectors.features import force_torque_signals, windows_to_channels
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.streaming import StreamingDetector, spec_from_pipeline
from handover_gym.detectors.wavelet_plan import compile_plan

N = 1024


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    return synthetic_windows(25, rng=7)


@pytest.fixture(scope="module")
def pipe(data: tuple[np.ndarray, np.ndarray]) -> Pipeline:
    w, y = data
    return make_paper_detector().fit(windows_to_channels(w), y)


def _stream(seed: int, n: int = 2600) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.normal(scale=0.1, size=(n, 6))
    w[:, 2] += np.clip((np.arange(n) - 700) / 500, 0, 1) * 4  # a load ramp
    w[2200:2230, 0] += 8 * np.sin(np.arange(30))[: max(0, n - 2200)]  # a transient
    return w


@pytest.mark.parametrize("method", ["auto", "cascade", "matrix"])
def test_equals_offline_pipeline(
    pipe: Pipeline, data: tuple[np.ndarray, np.ndarray], method: str
) -> None:
    det = StreamingDetector.from_pipeline(pipe, method=method)
    X = windows_to_channels(data[0][:30])
    ref = pipe.predict_proba(X)
    got = np.array([det.decide(x.reshape(2, N)) for x in X])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)
    assert det.classes_ == ("collision", "grasp", "noise")
    # the features themselves match the offline feature union
    feats = pipe[:-2].transform(X[:3])
    for x, f in zip(X[:3], feats, strict=True):
        np.testing.assert_allclose(det.features(x.reshape(2, N)), f, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [{"use_subband": False}, {"use_energy": False}, {"scale": "standard"}, {"scale": "minmax"}],
)
def test_variants_equal_offline(data: tuple[np.ndarray, np.ndarray], kwargs: dict) -> None:
    w, y = data
    X = windows_to_channels(w)
    p = make_paper_detector(n_energy=5, **kwargs).fit(X, y)
    det = StreamingDetector.from_pipeline(p)
    got = np.array([det.decide(x.reshape(2, N)) for x in X[:10]])
    np.testing.assert_allclose(got, p.predict_proba(X[:10]), rtol=0, atol=1e-9)


def test_binary_model(data: tuple[np.ndarray, np.ndarray]) -> None:
    w, y = data
    X = windows_to_channels(w)
    yb = np.where(y == "grasp", "grasp", "other")
    p = make_paper_detector(n_energy=4).fit(X, yb)
    det = StreamingDetector.from_pipeline(p)
    assert det.classes_ == ("grasp", "other")
    np.testing.assert_allclose(det.decide(X[0].reshape(2, N)), p.predict_proba(X[:1])[0], atol=1e-9)


def test_push_schedule_and_windows(pipe: Pipeline) -> None:
    stream = _stream(0)
    det = StreamingDetector.from_pipeline(pipe)  # defaults: 50 Hz, warmup="wait"
    assert det.hop == 20 and np.all(det.probabilities == 0)
    decisions = []
    for i in range(0, len(stream), 20):  # the env's 20-sample periods
        decisions += det.push(stream[i : i + 20], t0=i * 0.001, dt=0.001)
    # first decision once a full window is in, at the first multiple of 20 samples >= 1024
    times = np.array([t for t, _ in decisions])
    ends = np.arange(1040, len(stream) + 1, 20)  # sample counts at the decisions
    np.testing.assert_allclose(times, (ends - 1) * 0.001)
    sig = force_torque_signals(stream)
    X = np.stack([sig[:, e - N : e].reshape(-1) for e in ends])
    ref = pipe.predict_proba(X)
    np.testing.assert_allclose(np.array([p for _, p in decisions]), ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(det.probabilities, decisions[-1][1])


def test_chunking_does_not_matter(pipe: Pipeline) -> None:
    stream = _stream(1, 1500)
    a = StreamingDetector.from_pipeline(pipe, rate_hz=100, warmup="pad")
    b = StreamingDetector.from_pipeline(pipe, rate_hz=100, warmup="pad")
    da = a.push(stream, 0.0, 0.001)
    db = []
    for i in range(0, len(stream), 7):
        db += b.push(stream[i : i + 7], i * 0.001, 0.001)
    assert len(da) == len(db) == 150
    for (ta, pa), (tb, pb) in zip(da, db, strict=True):
        assert ta == pytest.approx(tb)
        np.testing.assert_allclose(pa, pb, atol=1e-12)


def test_pad_warmup_is_a_steady_first_sample(pipe: Pipeline) -> None:
    stream = _stream(2, 40)
    det = StreamingDetector.from_pipeline(pipe, warmup="pad")  # 50 Hz
    out = det.push(stream, t0=1.0, dt=0.001)
    assert [t for t, _ in out] == pytest.approx([1.019, 1.039])
    sig = force_torque_signals(stream)
    window = np.concatenate([np.repeat(sig[:, :1], N - 20, axis=1), sig[:, :20]], axis=1)
    np.testing.assert_allclose(out[0][1], pipe.predict_proba(window.reshape(1, -1))[0], atol=1e-9)
    det.reset()
    assert np.all(det.probabilities == 0)
    out2 = det.push(stream, t0=1.0, dt=0.001)
    np.testing.assert_allclose(out2[1][1], out[1][1], atol=0)


def test_all_zero_window_is_defined(pipe: Pipeline) -> None:
    det = StreamingDetector.from_pipeline(pipe)
    p = det.decide(np.zeros((2, N)))
    np.testing.assert_allclose(p, pipe.predict_proba(np.zeros((1, 2 * N)))[0], atol=1e-9)
    assert p.sum() == pytest.approx(1.0)


def test_errors(pipe: Pipeline) -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        StreamingDetector.from_pipeline(pipe, rate_hz=30)
    with pytest.raises(ValueError, match="warmup"):
        StreamingDetector.from_pipeline(pipe, warmup="later")
    det = StreamingDetector.from_pipeline(pipe)
    with pytest.raises(ValueError, match="dt"):
        det.push(np.zeros((20, 6)), 0.0, 0.002)
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        det.push(np.zeros((20, 5)), 0.0, 0.001)
    with pytest.raises(ValueError, match="NaN"):
        det.push(np.full((20, 6), np.nan), 0.0, 0.001)
    with pytest.raises(ValueError, match="shape"):
        det.decide(np.zeros((2, 1000)))
    assert det.push(np.zeros((0, 6)), 0.0, 0.001) == []
    with pytest.raises(ValueError, match="make_paper_detector"):
        spec_from_pipeline(Pipeline([("clf", pipe.named_steps["clf"])]))


def test_every_split_level_equals_offline(
    pipe: Pipeline, data: tuple[np.ndarray, np.ndarray]
) -> None:
    """Banded operators down to each level, matrices below it: all plans agree."""
    spec = spec_from_pipeline(pipe)
    X = windows_to_channels(data[0][:8])
    ref = pipe.predict_proba(X)
    for split in range(7):
        plan = compile_plan(spec, split=split)
        assert plan.split == split
        det = StreamingDetector(spec, plan=plan)
        got = np.array([det.decide(x.reshape(2, N)) for x in X])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=f"split={split}")
    with pytest.raises(ValueError, match="split"):
        compile_plan(spec, split=7)


def test_detectors_sharing_a_plan_keep_their_own_state(pipe: Pipeline) -> None:
    """Two detectors of one spec and plan, stepped differently, decide as if alone."""
    a = StreamingDetector.from_pipeline(pipe)
    b = a.fresh()
    assert b is not a and b.plan is a.plan and b.spec is a.spec
    alone = StreamingDetector.from_pipeline(pipe)
    s1, s2 = _stream(3), _stream(4)
    out_a, out_b, out_alone = [], [], []
    for i in range(0, len(s1), 20):
        out_a += a.push(s1[i : i + 20], i * 0.001, 0.001)
        if i % 40 == 0:  # b is fed another stream, at half the pace
            j = i // 2
            out_b += b.push(s2[j : j + 20], j * 0.001, 0.001)
        out_alone += alone.push(s1[i : i + 20], i * 0.001, 0.001)
    assert a.sample_count == len(s1) and b.sample_count == len(s1) // 2
    assert len(out_a) == len(out_alone) > 0
    for (ta, pa), (tr, pr) in zip(out_a, out_alone, strict=True):
        assert ta == tr
        np.testing.assert_array_equal(pa, pr)
    ref_b = StreamingDetector.from_pipeline(pipe)
    expect_b = ref_b.push(s2[: b.sample_count], 0.0, 0.001)
    np.testing.assert_allclose([p for _, p in out_b], [p for _, p in expect_b], atol=0)
    # a fresh copy starts empty whatever the state of its source
    c = a.fresh()
    assert c.sample_count == 0 and np.all(c.probabilities == 0)
    assert (c.rate_hz, c.warmup, c.method) == (a.rate_hz, a.warmup, a.method)


def test_spec_and_plan_are_immutable(pipe: Pipeline) -> None:
    det = StreamingDetector.from_pipeline(pipe)
    with pytest.raises(ValueError, match="read-only"):
        det.spec.coef[0, 0] = 1.0
    with pytest.raises(AttributeError, match="immutable"):
        det.plan.method = "matrix"  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        det.plan._deep[0].op_t[0, 0] = 1.0
    # the spec copies its arrays: the fitted classifier stays writable and independent
    clf = pipe.named_steps["clf"]
    assert clf.coef_.flags.writeable and not np.shares_memory(clf.coef_, det.spec.coef)
    with pytest.raises(ValueError, match="another spec"):
        StreamingDetector(spec_from_pipeline(pipe), plan=det.plan)


def test_copies_keep_the_state_and_deepcopy_shares_only_the_plan(pipe: Pipeline) -> None:
    a = StreamingDetector.from_pipeline(pipe)
    s = _stream(5)
    a.push(s[:1100], 0.0, 0.001)
    b = copy.deepcopy(a)
    assert b.plan is a.plan and b.sample_count == a.sample_count == 1100
    ta, tb = a.push(s[1100:1200], 1.1, 0.001), b.push(s[1100:1200], 1.1, 0.001)
    np.testing.assert_array_equal([p for _, p in ta], [p for _, p in tb])
    b.push(s[1200:1300], 1.2, 0.001)
    assert a.sample_count == 1200 and b.sample_count == 1300
    c = pickle.loads(pickle.dumps(a))  # a pickled detector carries its state too
    assert c.sample_count == 1200
    np.testing.assert_array_equal(
        [p for _, p in c.push(s[1200:1300], 1.2, 0.001)],
        [p for _, p in a.push(s[1200:1300], 1.2, 0.001)],
    )
