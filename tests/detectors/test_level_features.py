"""Level (amplitude) features: interior coefficients against brute force, values, the
transformer's layout and names, the pipeline's third branch."""

from __future__ import annotations

import numpy as np
import pytest
import pywt

from handover_gym.detectors import features as F
from handover_gym.detectors.dataset import synthetic_windows
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.transformers import WPTFeatures


def _brute_interior(n: int, wavelet: str, level: int) -> list[int]:
    """Coefficients of the level-``level`` low node whose weights equal the infinite-line filter.

    The reference filter is an interior coefficient of a long window; a coefficient of the
    n-sample window is free of boundary effects when its weights are that filter, shifted to
    ``2**level * i + offset`` and entirely inside the window.
    """
    w = pywt.Wavelet(wavelet)
    big = 2**level * 64
    ref_rows = F._wpt_batch(np.eye(big), w, level)[-1][:, 0, :].T  # (coefficients, samples)
    mid = ref_rows.shape[0] // 2
    support = np.flatnonzero(ref_rows[mid])
    g = ref_rows[mid, support[0] : support[-1] + 1]
    lead = int(support[0]) - 2**level * mid  # start of coefficient i's support: 2**level i + lead
    rows = F._wpt_batch(np.eye(n), w, level)[-1][:, 0, :].T
    clean = []
    for i, row in enumerate(rows):
        a = 2**level * i + lead
        if a < 0 or a + g.size > n:
            continue
        expect = np.zeros(n)
        expect[a : a + g.size] = g
        if np.allclose(row, expect, rtol=0, atol=1e-12):
            clean.append(i)
    return clean


@pytest.mark.parametrize(
    ("n", "wavelet", "level"),
    [
        (1024, "db4", 5),
        (1024, "db4", 1),
        (1024, "db4", 6),
        (1000, "db4", 4),  # lengths that are odd at some level (periodization's extension)
        (333, "db4", 3),
        (100, "sym5", 2),
        (7, "haar", 2),
        (96, "db2", 4),
    ],
)
def test_interior_matches_brute_force(n: int, wavelet: str, level: int) -> None:
    clean = _brute_interior(n, wavelet, level)
    start, stop = F.level_interior(n, wavelet, level)
    assert clean == list(range(start, stop))


def test_interior_errors() -> None:
    assert _brute_interior(32, "db4", 3) == []  # the 50-sample filter wraps everywhere
    with pytest.raises(ValueError, match="no level-3 low-subband coefficient"):
        F.level_interior(32, "db4", 3)
    with pytest.raises(ValueError, match="level must be"):
        F.level_interior(1024, "db4", 0)


def test_level_features_values() -> None:
    n = 1024
    steady = np.full(n, 7.0)
    np.testing.assert_array_equal(F.level_features(steady), np.zeros(3))
    np.testing.assert_array_equal(F.level_features(np.zeros(n)), np.zeros(3))
    # a ramp of slope b: the local means are the ramp itself (db4 reproduces linear signals), so
    # the change between the first and last interior coefficients is b * 32 * (26 - 1)
    b = 0.004  # N per sample
    ramp = 2.0 + b * np.arange(n)
    r, c, sd = F.level_features(ramp)
    assert np.sinh(c) == pytest.approx(b * 32 * 25, rel=1e-12)
    assert np.expm1(r) == pytest.approx(b * 32 * 25, rel=1e-12)
    assert np.expm1(sd) == pytest.approx(np.std(ramp), rel=1e-12)
    # with every coefficient, the periodization's wrap (end joined to start) would fake a jump
    s_all = F.low_subband(ramp, 5, scale=False) / 2 ** (5 / 2)
    assert s_all.max() - s_all.min() > 1.2 * np.expm1(r)
    # the change is signed; the features scale with the load, unlike the scaled subband
    assert F.level_features(ramp[::-1])[1] == pytest.approx(-c)
    small = 0.3 * np.sin(np.arange(n) / 40.0)
    big = np.r_[np.zeros(n // 2), np.full(n // 2, 5.0)]
    assert np.all(F.level_features(big)[[0, 2]] > F.level_features(small)[[0, 2]] + 1.0)
    np.testing.assert_allclose(
        F.low_subband(small), F.low_subband(small * 16), rtol=0, atol=1e-12
    )  # the paper's subband cannot tell them apart


def test_transformer_layout_and_names() -> None:
    w, _ = synthetic_windows(4, rng=0)
    X = F.windows_to_channels(w)
    base = WPTFeatures().fit(X)
    full = WPTFeatures(use_level=True).fit(X)
    out, ref = full.transform(X), base.transform(X)
    assert out.shape == (X.shape[0], ref.shape[1] + 2 * F.N_LEVEL_FEATURES)
    assert full.n_level_features_ == 6 and full.level_interior_ == (3, 29)
    np.testing.assert_array_equal(out[:, : ref.shape[1]], ref)  # [E, S] unchanged, L last
    sig = X.reshape(X.shape[0], 2, 1024)
    expect = np.array([[F.level_features(s) for s in row] for row in sig]).reshape(X.shape[0], -1)
    np.testing.assert_allclose(out[:, ref.shape[1] :], expect, rtol=0, atol=1e-12)
    names = full.get_feature_names_out()
    assert names.size == out.shape[1]
    assert list(names[-6:]) == [f"ch{c}_L_{k}" for c in (0, 1) for k in ("range", "change", "std")]
    only = WPTFeatures(use_energy=False, use_subband=False, use_level=True).fit(X)
    np.testing.assert_array_equal(only.transform(X), out[:, ref.shape[1] :])
    assert base.n_level_features_ == 0 and base.level_interior_ == (0, 0)
    with pytest.raises(ValueError, match="use_energy, use_subband and use_level"):
        WPTFeatures(use_energy=False, use_subband=False).fit(X)


def test_pipeline_level_branch() -> None:
    w, y = synthetic_windows(10, rng=1)
    X = F.windows_to_channels(w)
    pipe = make_paper_detector(use_level=True).fit(X, y)
    union = pipe.named_steps["features"]
    assert [n for n, _ in union.transformer_list] == ["energy", "subband", "level"]
    assert pipe.named_steps["clf"].n_features_in_ == 13 + 64 + 6
    level = dict(union.transformer_list)["level"]
    assert level.use_level and not (level.use_energy or level.use_subband)
    default = make_paper_detector()
    assert dict(default.named_steps["features"].transformer_list)["level"] == "drop"
    assert (
        make_paper_detector(use_energy=False, use_subband=False, use_level=True)
        .fit(X, y)
        .named_steps["clf"]
        .n_features_in_
        == 6
    )
    with pytest.raises(ValueError, match="at least one"):
        make_paper_detector(use_energy=False, use_subband=False)
