"""The Fisher ranking decides ties and near-ties by index, never by the last bits."""

from __future__ import annotations

import numpy as np
import pytest

from handover_gym.detectors.transformers import FisherSelector, fisher_scores, rank_scores


def _data(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat([0, 1, 2], 30)
    X = rng.random((90, 40)) + y[:, None] * np.linspace(0.0, 2.0, 40)
    return X, y


def test_ranking_is_by_decreasing_score_away_from_ties() -> None:
    X, y = _data()
    scores = fisher_scores(X, y)
    assert np.array_equal(rank_scores(scores), np.argsort(-scores, kind="stable"))


def test_exact_tie_at_the_kth_place_keeps_the_lower_index() -> None:
    X, y = _data()
    X = np.hstack([X[:, :1], X, X[:, :1]])  # columns 0 and 41 identical: an exact tie
    scores = fisher_scores(X, y)
    k = int(np.sum(scores > scores[0])) + 1  # the tie sits at the k-th place
    support = FisherSelector(k=k).fit(X, y).get_support(indices=True)
    assert 0 in support and X.shape[1] - 1 not in support


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_near_tie_is_decided_by_index_whichever_is_larger(sign: float) -> None:
    scores = np.array([2.0, 1.0, 1.0 * (1.0 + sign * 1e-13), 0.5])
    assert list(rank_scores(scores)) == [0, 1, 2, 3]
    sel = FisherSelector(k=2)
    sel.scores_ = scores  # the mask reads the scores only
    assert list(sel.get_support(indices=True)) == [0, 1]


def test_selection_does_not_flip_on_last_bit_noise() -> None:
    X, y = _data(1)
    base = FisherSelector(k=13).fit(X, y).get_support(indices=True)
    rng = np.random.default_rng(2)
    for _ in range(10):
        up = rng.random(X.shape) < 0.5
        noisy = np.where(up, np.nextafter(X, np.inf), np.nextafter(X, -np.inf))
        assert np.array_equal(FisherSelector(k=13).fit(noisy, y).get_support(indices=True), base)


def test_infinite_first_nan_last_and_bad_input() -> None:
    assert list(rank_scores([1.0, np.nan, np.inf, 2.0])) == [2, 3, 0, 1]
    with pytest.raises(ValueError, match="bits"):
        rank_scores([1.0], bits=0)
    with pytest.raises(ValueError, match="1-D"):
        rank_scores([[1.0]])
