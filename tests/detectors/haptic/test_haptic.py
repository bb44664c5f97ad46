"""Tests of the haptic classifiers: scikit-learn's common checks and accuracy on squeezes."""

from __future__ import annotations

import doctest
from typing import Any

import numpy as np
import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from handover_gym.detectors.haptic import classifiers as haptic
from handover_gym.detectors.haptic.classifiers import (
    FeatureKNNClassifier,
    FeatureSVMClassifier,
    LSTMClassifier,
    RawKNNClassifier,
)

ESTIMATORS = [
    RawKNNClassifier(),
    FeatureKNNClassifier(),
    FeatureSVMClassifier(random_state=0),
    LSTMClassifier(hidden_size=16, epochs=40, random_state=0),
]


def _expected_failures(estimator: object) -> dict[str, str]:
    if isinstance(estimator, FeatureSVMClassifier):
        # The common check fits 2-column blobs, i.e. "series" of two samples: the nine
        # time-domain features of two samples are symmetric in them (min, max, mean, ...), so
        # blobs that differ by swapping the columns cannot be separated from the features.
        return {"check_classifiers_train": "time-domain features are order-invariant"}
    return {}


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_expected_failures)
def test_sklearn_compatible(estimator: object, check: Any) -> None:
    check(estimator)


def test_doctests() -> None:
    result = doctest.testmod(haptic, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


def _toy_squeezes(n_per_class: int = 12, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Two channels; classes differ in stiffness (slope) and relaxation; variable lengths."""
    rng = np.random.default_rng(seed)
    rows, labels = [], []
    width = 120
    for label, (slope, relax) in enumerate([(1.0, 0.0), (2.0, 0.0), (2.0, 0.5)]):
        for _ in range(n_per_class):
            n = int(rng.integers(60, width))
            t = np.linspace(0, 1, n)
            effort = slope * np.minimum(t, 0.5) * (1 - relax * np.maximum(t - 0.5, 0))
            effort = effort + rng.normal(0, 0.03, n)
            pos = 1 - np.minimum(t, 0.5) + rng.normal(0, 0.01, n)
            row = np.full(2 * width, np.nan)
            row[:n] = pos
            row[width : width + n] = effort
            rows.append(row)
            labels.append(f"object{label}")
    return np.array(rows), np.array(labels)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=lambda e: type(e).__name__)
def test_learns_toy_squeezes(estimator: Any) -> None:
    x, y = _toy_squeezes(seed=0)
    xt, yt = _toy_squeezes(seed=1)
    model = estimator.set_params(n_channels=2).fit(x, y)
    assert model.score(xt, yt) >= 0.85


def test_padding_does_not_change_features_classifier() -> None:
    x, y = _toy_squeezes()
    model = FeatureSVMClassifier(n_channels=2, random_state=0).fit(x, y)
    wider = np.full((len(x), 2 * 150), np.nan)
    wider[:, :120] = x[:, :120]
    wider[:, 150:270] = x[:, 120:]
    other = FeatureSVMClassifier(n_channels=2, random_state=0).fit(wider, y)
    np.testing.assert_array_equal(model.predict(x), other.predict(wider))
    assert model.best_params_["kernel"] in ("linear", "rbf")


def test_padding_does_not_change_raw_knn() -> None:
    """Right NaN padding is invisible to the raw kNN (the squeeze study's transfer relies on it)."""
    x, y = _toy_squeezes()
    wider = np.full((len(x), 2 * 150), np.nan)
    wider[:, :120] = x[:, :120]
    wider[:, 150:270] = x[:, 120:]
    a = RawKNNClassifier(n_neighbors=1, n_channels=2).fit(x, y)
    b = RawKNNClassifier(n_neighbors=1, n_channels=2).fit(wider, y)
    np.testing.assert_array_equal(a.predict_proba(x), b.predict_proba(wider))


def test_lstm_is_seeded() -> None:
    x, y = _toy_squeezes(n_per_class=6)
    a = LSTMClassifier(n_channels=2, epochs=5, random_state=3).fit(x, y)
    b = LSTMClassifier(n_channels=2, epochs=5, random_state=3).fit(x, y)
    np.testing.assert_allclose(a.predict_proba(x), b.predict_proba(x))
    assert a.loss_curve_ == b.loss_curve_


def test_lstm_keeps_the_best_validation_epoch() -> None:
    x, y = _toy_squeezes(n_per_class=6)
    xv, yv = _toy_squeezes(n_per_class=4, seed=9)
    m = LSTMClassifier(n_channels=2, epochs=12, val_every=3, random_state=0)
    m.fit(x, y, X_val=xv, y_val=yv)
    epochs, accs = zip(*m.val_curve_, strict=True)
    assert epochs == (3, 6, 9, 12)
    assert m.best_epoch_ == epochs[int(np.argmax(accs))]
    assert np.mean(m.predict(xv) == yv) == pytest.approx(max(accs))
    with pytest.raises(ValueError, match="X_val"):
        m.fit(x, y, X_val=xv)


@pytest.mark.parametrize(
    "estimator", [RawKNNClassifier, FeatureKNNClassifier, FeatureSVMClassifier, LSTMClassifier]
)
def test_bad_n_channels(estimator: Any) -> None:
    x, y = _toy_squeezes(n_per_class=4)
    with pytest.raises(ValueError, match="n_channels"):
        estimator(n_channels=7).fit(x, y)
