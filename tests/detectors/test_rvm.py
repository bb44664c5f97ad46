"""RVMClassifier: sparsity, accuracy, probabilities, convergence, and the IRLS inner loop."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.datasets import make_blobs, make_classification
from sklearn.exceptions import ConvergenceWarning, NotFittedError
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV

from handover_gym.detectors.rvm import (
    RVMClassifier,
    _mode_rows,
    _posterior_mode,
    fit_binary_rvm,
    fit_binary_rvms,
    kernel_matrix,
    probabilities_from_logits,
    resolve_gamma,
)


def test_separable_three_classes_is_sparse_and_accurate() -> None:
    X, y = make_blobs(n_samples=300, centers=3, cluster_std=0.6, random_state=0)
    labels = np.array(["noise", "grasp", "collision"])[y]
    clf = RVMClassifier(gamma=0.2).fit(X[:200], labels[:200])
    assert clf.converged_
    assert list(clf.classes_) == ["collision", "grasp", "noise"]
    assert clf.score(X[200:], labels[200:]) > 0.95
    assert 2 <= len(clf.relevance_vectors_) <= 20  # a few vectors, as in the paper's 9
    assert clf.coef_.shape == (3, len(clf.relevance_vectors_))
    np.testing.assert_array_equal(clf.relevance_vectors_, X[:200][clf.relevance_indices_])
    # every relevance vector is used by at least one problem
    assert np.all(np.any(clf.coef_ != 0, axis=0))
    proba = clf.predict_proba(X[200:])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.classes_[proba.argmax(axis=1)], clf.predict(X[200:]))
    # columns follow classes_: at each blob centre the right column wins with confidence
    for k, name in enumerate(["noise", "grasp", "collision"]):
        centre = X[:200][y[:200] == k].mean(axis=0, keepdims=True)
        p = clf.predict_proba(centre)[0]
        assert clf.classes_[p.argmax()] == name and p.max() > 0.8


def test_paper_size_accuracy_and_sparsity() -> None:
    """The paper's problem size (639 x 77); its fit time is measured in
    benchmarks/bench_detector.py, not asserted here."""
    X, y = make_classification(
        n_samples=879, n_features=77, n_informative=10, n_classes=3,
        n_clusters_per_class=1, class_sep=2.0, random_state=0,
    )  # fmt: skip
    clf = RVMClassifier().fit(X[:639], y[:639])
    assert clf.converged_ and np.all(clf.n_iter_ >= 1)
    assert clf.score(X[639:], y[639:]) > 0.95
    assert len(clf.relevance_vectors_) < 60


def test_binary_decision_function_and_probabilities() -> None:
    X, y = make_blobs(n_samples=120, centers=2, random_state=1)
    clf = RVMClassifier(gamma=0.5, random_state=0).fit(X, y)
    f = clf.decision_function(X)
    assert f.shape == (120,)
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[(f > 0).astype(int)])
    p = clf.predict_proba(X)
    np.testing.assert_allclose(p[:, 1], 1 / (1 + np.exp(-f)))
    assert clf.coef_.shape[0] == 1 and clf.n_iter_.shape == (1,)


def test_no_signal_keeps_bias_only_with_prior_probability() -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3))
    y = (rng.random(200) < 0.25).astype(int)
    clf = RVMClassifier(gamma=0.1).fit(X, y)
    assert len(clf.relevance_vectors_) <= 2  # nothing to explain; the bias always stays
    p = clf.predict_proba(X)[:, 1]
    assert abs(p.mean() - y.mean()) < 0.02 and p.std() < 0.05


def test_convergence_warning_and_flag() -> None:
    X, y = make_blobs(n_samples=80, centers=2, random_state=2)
    with pytest.warns(ConvergenceWarning, match="did not converge"):
        clf = RVMClassifier(max_iter=2).fit(X, y)
    assert not clf.converged_ and clf.n_iter_[0] == 2


def test_errors() -> None:
    X, y = make_blobs(n_samples=20, centers=2, random_state=0)
    with pytest.raises(NotFittedError):
        RVMClassifier().predict(X)
    with pytest.raises(ValueError, match="1 class"):
        RVMClassifier().fit(X, np.zeros(20))
    with pytest.raises(ValueError, match="kernel"):
        RVMClassifier(kernel="poly").fit(X, y)
    with pytest.raises(ValueError, match="gamma"):
        RVMClassifier(gamma=-1.0).fit(X, y)
    with pytest.raises(ValueError, match="gamma"):
        RVMClassifier(gamma="wide").fit(X, y)


def test_gamma_by_cross_validation() -> None:
    X, y = make_blobs(n_samples=90, centers=3, random_state=3)
    search = GridSearchCV(RVMClassifier(), {"gamma": [0.01, 0.3, 100.0]}, cv=3).fit(X, y)
    assert search.best_params_["gamma"] != 100.0  # far too narrow: memorises, generalises badly
    assert search.best_score_ > 0.9


def test_irls_mode_equals_l2_logistic_regression() -> None:
    rng = np.random.default_rng(5)
    Phi = rng.normal(size=(150, 4))
    t = (Phi @ [1.0, -2.0, 0.5, 0.0] + rng.normal(size=150) > 0).astype(float)
    alpha = np.full(4, 2.0)
    w, y, L = _posterior_mode(Phi, t, alpha, np.zeros(4), max_iter=50, tol=1e-12)
    ref = LogisticRegression(C=1 / 2.0, fit_intercept=False, tol=1e-12, max_iter=10000)
    ref.fit(Phi, t)
    np.testing.assert_allclose(w, ref.coef_[0], rtol=1e-5, atol=1e-7)
    H = Phi.T @ ((y * (1 - y))[:, None] * Phi) + np.diag(alpha)
    np.testing.assert_allclose(L @ L.T, H, rtol=1e-10)


def test_fit_binary_rvm_keeps_bias_and_finds_the_relevant_column() -> None:
    rng = np.random.default_rng(6)
    x = rng.normal(size=200)
    Phi = np.c_[np.ones(200), rng.normal(size=(200, 5)), x]  # only the last column matters
    t = (3 * x + 0.3 * rng.normal(size=200) > 0).astype(float)
    res = fit_binary_rvm(Phi, t)
    assert res.converged and res.active[0] == 0 and 6 in res.active
    assert len(res.active) <= 4


def test_helpers() -> None:
    X = np.array([[0.0, 0.0], [1.0, 2.0]])
    K = kernel_matrix(X, X, "rbf", 0.5)
    np.testing.assert_allclose(K, [[1.0, np.exp(-2.5)], [np.exp(-2.5), 1.0]])
    np.testing.assert_allclose(kernel_matrix(X, X, "linear", 1.0), X @ X.T)
    assert resolve_gamma("scale", X) == pytest.approx(1 / (2 * X.var()))
    p = probabilities_from_logits(np.array([[-800.0, -900.0, -1000.0]]), 3)
    assert np.all(np.isfinite(p)) and p[0, 0] == pytest.approx(1.0)


# -- the fast fit against the plain algorithm ------------------------------------------------


def _plain_mode(Pa: np.ndarray, t: np.ndarray, alpha: np.ndarray, w: np.ndarray) -> tuple:
    """Newton with step halving, everything recomputed from scratch (numpy only)."""

    def objective(w_: np.ndarray) -> float:
        f = Pa @ w_
        return float(np.sum(t * f - np.logaddexp(0.0, f)) - 0.5 * np.sum(alpha * w_ * w_))

    obj = objective(w)
    for _ in range(50):
        y = 1.0 / (1.0 + np.exp(-(Pa @ w)))
        H = Pa.T @ ((y * (1 - y))[:, None] * Pa) + np.diag(alpha)
        step = np.linalg.solve(H, Pa.T @ (t - y) - alpha * w)
        lr = 1.0
        while objective(w + lr * step) < obj - 1e-12 * abs(obj) and lr >= 1e-6:
            lr *= 0.5
        converged = np.max(np.abs(lr * step)) < 1e-8 * (1.0 + np.max(np.abs(w)))
        w = w + lr * step
        obj = objective(w)
        if converged:
            break
    y = 1.0 / (1.0 + np.exp(-(Pa @ w)))
    H = Pa.T @ ((y * (1 - y))[:, None] * Pa) + np.diag(alpha)
    return w, y, H, obj


def _plain_fit_binary_rvm(Phi: np.ndarray, t: np.ndarray, jitter: np.ndarray) -> tuple:
    """The sequential algorithm of fit_binary_rvm written plainly: per iteration the mode,
    then S, Q of every basis function from Sigma = H^-1 (Tipping & Faul 2003, eq. 23-24),
    then the one best add / re-estimate / delete. Returns (active, unit-norm weights, n_iter)."""
    P = Phi / np.linalg.norm(Phi, axis=0)
    m = P.shape[1]
    active, alpha, w, history = [0], np.full(m, np.inf), np.zeros(1), []
    alpha[0] = 1e-6
    for n_iter in range(1, 1001):  # noqa: B007
        a = np.array(active)
        w, y, H, obj = _plain_mode(P[:, a], t, alpha[a], w)
        history.append(obj - 0.5 * np.linalg.slogdet(H)[1] + 0.5 * np.sum(np.log(alpha[a])))
        b = y * (1 - y)
        BP = b[:, None] * P
        S = np.maximum(
            np.sum(P * BP, axis=0)
            - np.sum((BP.T @ P[:, a]) @ np.linalg.inv(H) * (BP.T @ P[:, a]), axis=1),
            1e-300,
        )
        Q = P.T @ (t - y)
        in_a = np.isfinite(alpha)
        s, q = S.copy(), Q.copy()
        den = np.maximum(alpha[in_a] - S[in_a], 1e-12 * alpha[in_a])
        s[in_a], q[in_a] = alpha[in_a] * S[in_a] / den, alpha[in_a] * Q[in_a] / den
        theta = q * q - s
        gain = np.full(m, -np.inf)
        add = ~in_a & (theta > 0)
        gain[add] = 0.5 * ((Q[add] ** 2 - S[add]) / S[add] + np.log(S[add] / Q[add] ** 2))
        re = in_a & (theta > 0)
        new = np.full(m, np.inf)
        new[re] = s[re] ** 2 / theta[re]
        prune = re & (new > 1e9)
        prune[0] = False
        re &= ~prune
        d = 1 / new[re] - 1 / alpha[re]
        with np.errstate(divide="ignore", invalid="ignore"):
            gain[re] = np.nan_to_num(0.5 * (Q[re] ** 2 * d / (S[re] * d + 1) - np.log1p(S[re] * d)))
        dele = (in_a & (theta <= 0)) | prune
        dele[0] = False
        if len(active) > 1:
            r = np.minimum(S[dele] / alpha[dele], 1 - 1e-12)
            gain[dele] = 0.5 * (Q[dele] ** 2 / (S[dele] - alpha[dele]) - np.log1p(-r))
        else:
            dele[:] = False
        dlog = np.abs(np.log(new[re]) - np.log(alpha[re]))
        if not add.any() and not dele.any() and (dlog.size == 0 or dlog.max() < 1e-3):
            break
        best = int(np.argmax(gain + jitter))
        if not np.isfinite(gain[best]) or gain[best] < 1e-6:
            break
        if len(history) > 20 and history[-1] - history[-21] < 1e-3:
            break
        if add[best]:
            alpha[best] = s[best] ** 2 / theta[best]
            pos = int(np.searchsorted(a, best))
            active.insert(pos, best)
            w = np.insert(w, pos, 0.0)
        elif dele[best]:
            pos = active.index(best)
            active.pop(pos)
            w = np.delete(w, pos)
            alpha[best] = np.inf
        else:
            alpha[best] = new[best]
    return np.array(active), w, n_iter


def test_fast_fit_equals_the_plain_algorithm() -> None:
    """Same relevance vectors, iterations and (to rounding) weights as the plain algorithm, for
    each one-vs-rest problem of a 3-class set; predictions of the classifier unchanged."""
    X, y = make_classification(
        n_samples=300, n_features=8, n_informative=5, n_classes=3,
        n_clusters_per_class=1, class_sep=1.0, flip_y=0.05, random_state=4,
    )  # fmt: skip
    clf = RVMClassifier(random_state=0).fit(X[:200], y[:200])
    Phi = np.hstack([np.ones((200, 1)), kernel_matrix(X[:200], X[:200], "rbf", clf.gamma_)])
    seed = np.random.RandomState(0).randint(2**31 - 1)  # as RVMClassifier.fit draws it
    rng = np.random.default_rng(seed)
    coef = np.zeros_like(clf.coef_)
    intercept = np.zeros(3)
    scales = np.linalg.norm(Phi, axis=0)
    for k in range(3):
        active, w, n_iter = _plain_fit_binary_rvm(
            Phi, (y[:200] == k) * 1.0, rng.uniform(0, 1e-12, 201)
        )
        assert n_iter == clf.n_iter_[k] > 5
        kern = active > 0
        coef[k, np.searchsorted(clf.relevance_indices_, active[kern] - 1)] = (w / scales[active])[
            kern
        ]
        intercept[k] = (w / scales[active])[~kern][0]
    np.testing.assert_allclose(clf.coef_, coef, rtol=1e-6, atol=1e-9 * np.abs(coef).max())
    np.testing.assert_allclose(clf.intercept_, intercept, rtol=1e-6)
    assert np.all(np.any(coef != 0, axis=0))  # the same relevance vectors, none extra
    K = kernel_matrix(X[200:], clf.relevance_vectors_, "rbf", clf.gamma_)
    ref = probabilities_from_logits(K @ coef.T + intercept, 3)
    np.testing.assert_allclose(clf.predict_proba(X[200:]), ref, atol=1e-8)


def test_side_by_side_problems_equal_separate_fits() -> None:
    X, y = make_blobs(n_samples=150, centers=3, cluster_std=2.0, random_state=5)
    Phi = np.hstack([np.ones((150, 1)), kernel_matrix(X, X, "rbf", 0.3)])
    targets = [(y == k).astype(float) for k in range(3)]
    together = fit_binary_rvms(Phi, targets, rng=np.random.default_rng(1))
    rng = np.random.default_rng(1)
    for t, r in zip(targets, together, strict=True):
        alone = fit_binary_rvm(Phi, t, rng=rng)
        np.testing.assert_array_equal(r.active, alone.active)
        # rounding differs (one product for all problems); the IRLS stops at 1e-8 relative
        scale = np.abs(alone.weights).max()
        np.testing.assert_allclose(r.weights, alone.weights, rtol=1e-6, atol=1e-8 * scale)
        assert r.n_iter == alone.n_iter and r.converged == alone.converged


def test_warm_started_mode_equals_cold_start() -> None:
    """The IRLS started from a previous mode's f, y, B, Hessian (after an add or a
    re-estimation) finds the same mode as one started from scratch."""
    rng = np.random.default_rng(8)
    PT = rng.normal(size=(5, 120)) / 5
    t = (rng.random(120) < 1 / (1 + np.exp(-3 * PT[0]))).astype(float)
    alpha = np.array([1e-6, 0.5, 2.0, 1.0, 3.0])
    first = _mode_rows(PT[:4], t, alpha[:4], np.zeros(4), 50, 1e-10)
    # re-estimate alpha_2, then add row 4 with weight 0: f is unchanged in both cases
    alpha2 = alpha.copy()
    alpha2[2] = 0.1
    warm = _mode_rows(PT[:4], t, alpha2[:4], first.w, 50, 1e-10, start=first)
    cold = _mode_rows(PT[:4], t, alpha2[:4], first.w, 50, 1e-10)
    np.testing.assert_allclose(warm.w, cold.w, rtol=1e-10, atol=1e-12)
    HB = PT[:5] @ (warm.b[:, None] * PT[:5].T)
    start = warm._replace(BPT=PT[:5] * warm.b, HB=HB)
    grown = _mode_rows(PT, t, alpha2, np.append(warm.w, 0.0), 50, 1e-10, start=start)
    cold = _mode_rows(PT, t, alpha2, np.append(warm.w, 0.0), 50, 1e-10)
    np.testing.assert_allclose(grown.w, cold.w, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(grown.L @ grown.L.T, cold.HB + np.diag(alpha2), rtol=1e-10)
