"""Level features in the compiled plan and the spec: streaming = offline pipeline (to 1e-9) for
every method, split and feature-group combination; old two-branch pipelines; spec checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sklearn.pipeline import FeatureUnion, Pipeline

from handover_gym.detectors.dataset import synthetic_windows
from handover_gym.detectors.features import N_LEVEL_FEATURES, windows_to_channels
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.spec import spec_from_pipeline
from handover_gym.detectors.streaming import StreamingDetector
from handover_gym.detectors.wavelet_plan import compile_plan

N = 1024


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    w, y = synthetic_windows(20, rng=11)
    # amplitude matters here: scale some windows up so the level features spread out
    w = w * np.linspace(0.3, 6.0, len(w))[:, None, None]
    return w, y


@pytest.fixture(scope="module")
def level_pipe(data: tuple[np.ndarray, np.ndarray]) -> Pipeline:
    w, y = data
    return make_paper_detector(use_level=True).fit(windows_to_channels(w), y)


def test_spec_holds_the_level_features(level_pipe: Pipeline) -> None:
    spec = spec_from_pipeline(level_pipe)
    assert spec.n_level == N_LEVEL_FEATURES and spec.level_subband_level == 5
    assert spec.n_features == 13 + 64 + 6 == level_pipe.named_steps["clf"].n_features_in_


@pytest.mark.parametrize("method", ["auto", "cascade", "matrix"])
def test_level_features_equal_offline(
    level_pipe: Pipeline, data: tuple[np.ndarray, np.ndarray], method: str
) -> None:
    det = StreamingDetector.from_pipeline(level_pipe, method=method)
    X = windows_to_channels(data[0][:12])
    np.testing.assert_allclose(
        np.array([det.decide(x.reshape(2, N)) for x in X]),
        level_pipe.predict_proba(X),
        rtol=0,
        atol=1e-9,
    )
    feats = level_pipe[:-2].transform(X[:4])
    for x, f in zip(X[:4], feats, strict=True):
        np.testing.assert_allclose(det.features(x.reshape(2, N)), f, rtol=0, atol=1e-12)


def test_every_split_level_equals_offline(
    level_pipe: Pipeline, data: tuple[np.ndarray, np.ndarray]
) -> None:
    spec = spec_from_pipeline(level_pipe)
    X = windows_to_channels(data[0][:6])
    ref = level_pipe.predict_proba(X)
    for split in range(7):
        det = StreamingDetector(spec, plan=compile_plan(spec, split=split))
        got = np.array([det.decide(x.reshape(2, N)) for x in X])
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9, err_msg=f"split={split}")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"use_subband": False},
        {"use_energy": False},
        {"use_energy": False, "use_subband": False},
        {"scale": "standard"},
        {"subband_level": 4},  # a subband node shallower than the deep energies
        {"subband_level": 6, "maxlevel": 4},
    ],
)
def test_variants_equal_offline(data: tuple[np.ndarray, np.ndarray], kwargs: dict) -> None:
    w, y = data
    X = windows_to_channels(w)
    p = make_paper_detector(n_energy=6, use_level=True, **kwargs).fit(X, y)
    spec = spec_from_pipeline(p)
    assert spec.n_level == N_LEVEL_FEATURES
    for method in ("auto", "cascade", "matrix"):
        det = StreamingDetector(spec, method=method)
        got = np.array([det.decide(x.reshape(2, N)) for x in X[:8]])
        np.testing.assert_allclose(got, p.predict_proba(X[:8]), rtol=0, atol=1e-9, err_msg=method)


def test_per_axis_signals_and_push(data: tuple[np.ndarray, np.ndarray]) -> None:
    w, y = data
    X = windows_to_channels(w, per_axis=True)
    p = make_paper_detector(n_channels=6, n_energy=8, use_level=True).fit(X, y)
    det = StreamingDetector(spec_from_pipeline(p, signals="axes"), rate_hz=125)  # hop 8
    decisions = []
    stream = w[0]
    for i in range(0, N, 16):
        decisions += det.push(stream[i : i + 16], t0=i * 0.001, dt=0.001)
    assert len(decisions) == 1
    np.testing.assert_allclose(decisions[0][1], p.predict_proba(X[:1])[0], rtol=0, atol=1e-9)


def test_push_with_level_features_equals_offline(level_pipe: Pipeline) -> None:
    rng = np.random.default_rng(5)
    n = 1800
    stream = rng.normal(scale=0.05, size=(n, 6))
    stream[:, 2] += np.clip((np.arange(n) - 900) / 300, 0, 1) * 5.0  # a 5 N load transfer
    det = StreamingDetector.from_pipeline(level_pipe)
    out = []
    for i in range(0, n, 20):
        out += det.push(stream[i : i + 20], i * 0.001, 0.001)
    ends = np.arange(1040, n + 1, 20)
    from handover_gym.detectors.features import force_torque_signals

    sig = force_torque_signals(stream)
    X = np.stack([sig[:, e - N : e].reshape(-1) for e in ends])
    np.testing.assert_allclose(
        np.array([p for _, p in out]), level_pipe.predict_proba(X), rtol=0, atol=1e-9
    )


def test_all_zero_window_with_level_features(level_pipe: Pipeline) -> None:
    det = StreamingDetector.from_pipeline(level_pipe)
    feats = det.features(np.zeros((2, N)))
    np.testing.assert_array_equal(feats[-6:], np.zeros(6))
    np.testing.assert_allclose(
        det.decide(np.zeros((2, N))), level_pipe.predict_proba(np.zeros((1, 2 * N)))[0], atol=1e-9
    )


def test_two_branch_pipeline_still_works(data: tuple[np.ndarray, np.ndarray]) -> None:
    """A pipeline made before the level branch existed (energy, subband) gives the same spec."""
    w, y = data
    X = windows_to_channels(w)
    new = make_paper_detector(n_energy=5).fit(X, y)
    union = new.named_steps["features"]
    old = Pipeline(
        [
            ("features", FeatureUnion(union.transformer_list[:2])),
            ("scale", new.named_steps["scale"]),
            ("clf", new.named_steps["clf"]),
        ]
    )
    a, b = spec_from_pipeline(new), spec_from_pipeline(old)
    assert b.n_level == 0 and a.n_features == b.n_features == 5 + 64
    assert np.array_equal(a.energy_indices, b.energy_indices)
    np.testing.assert_allclose(
        StreamingDetector(b).decide(X[0].reshape(2, N)), old.predict_proba(X[:1])[0], atol=1e-9
    )


def test_spec_refuses_bad_level_fields(level_pipe: Pipeline) -> None:
    spec = spec_from_pipeline(level_pipe)
    for bad, match in [
        ({"n_level": 7}, "n_level must be 0 or 3"),
        ({"n_level": -3}, "n_level must be 0 or 3"),
        ({"n_level": True}, "n_level must be an integer"),
        ({"n_level": 3.0}, "n_level must be an integer"),
        ({"n_level": 0}, "disagree"),
        ({"level_subband_level": 0}, "disagree"),
        ({"level_subband_level": 11}, "level_subband_level must be in"),
    ]:
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(spec, **bad).validate()
    with pytest.raises(ValueError, match="free of boundary effects"):
        dataclasses.replace(spec, n_samples=64, level_subband_level=4).validate()


def test_spec_from_pipeline_refuses_a_wrong_level_branch(level_pipe: Pipeline) -> None:
    union = level_pipe.named_steps["features"]
    bad = dict(union.transformer_list)["subband"]  # a subband transformer in the level slot
    broken = Pipeline(
        [
            (
                "features",
                FeatureUnion([*union.transformer_list[:2], ("level", bad)]),
            ),
            ("scale", level_pipe.named_steps["scale"]),
            ("clf", level_pipe.named_steps["clf"]),
        ]
    )
    with pytest.raises(ValueError, match="level branch must be"):
        spec_from_pipeline(broken)
    swapped = Pipeline(
        [
            ("features", FeatureUnion(union.transformer_list[::-1])),
            ("scale", level_pipe.named_steps["scale"]),
            ("clf", level_pipe.named_steps["clf"]),
        ]
    )
    with pytest.raises(ValueError, match="'energy', 'subband'"):
        spec_from_pipeline(swapped)
