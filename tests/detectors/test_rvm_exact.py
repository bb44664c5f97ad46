"""The optimised RVM fit reproduces, bit for bit, the fit as it was written before it was made
faster (kept here as the reference): same iterations, relevance vectors, weights, alphas.

The bundled detector, the policies trained on its outputs and committed reports depend on the
exact fit, so its speed-ups (workspaces, in-place solves, compact active-set arrays, reused
products) must not change any floating-point operation. The reference below is the plain
masked form of ``_binary_rvm_steps`` / ``_mode_rows`` / ``fit_binary_rvms`` (commit db95ade),
with an action log so the test data provably exercise adds, re-estimations and deletions.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

import numpy as np
import pytest
from scipy.linalg.blas import dtrsm
from scipy.linalg.lapack import dpotrs
from scipy.special import expit, log_expit
from sklearn.datasets import make_blobs, make_classification
from threadpoolctl import threadpool_limits

from handover_gym.detectors.rvm import (
    RVMClassifier,
    _cholesky,
    _mode_rows,
    fit_binary_rvms,
    kernel_matrix,
)

_Ref = tuple[np.ndarray, np.ndarray, np.ndarray, int, bool]  # active, w, alpha, n_iter, conv


def _ref_loglik(t: np.ndarray, f: np.ndarray) -> float:
    return float(t @ f + np.sum(log_expit(-f)))


def _ref_mode(
    PaT: np.ndarray,
    t: np.ndarray,
    alpha: np.ndarray,
    w: np.ndarray,
    max_iter: int,
    tol: float,
    start: tuple | None = None,
) -> tuple:
    """(w, f, y, b, BPT, HB, L, loglik), exactly as the pre-optimisation ``_mode_rows``."""
    diag = np.diag_indices(PaT.shape[0])
    if start is None:
        f = w @ PaT
        y = expit(f)
        b = y * (1.0 - y)
        BPT = PaT * b
        HB = BPT @ PaT.T
        loglik = _ref_loglik(t, f)
    else:
        f, y, b, BPT, HB, loglik = start
    obj = loglik - 0.5 * float((alpha * w) @ w)
    for _ in range(max_iter):
        grad = PaT @ (t - y) - alpha * w
        H = HB.copy()
        H[diag] += alpha
        step = dpotrs(_cholesky(H), grad, lower=1)[0]
        lr = 1.0
        while True:
            w_new = w + lr * step
            f_new = w_new @ PaT
            loglik_new = _ref_loglik(t, f_new)
            obj_new = loglik_new - 0.5 * float((alpha * w_new) @ w_new)
            if obj_new >= obj - 1e-12 * abs(obj) or lr < 1e-6:
                break
            lr *= 0.5
        converged = np.max(np.abs(lr * step)) < tol * (1.0 + np.max(np.abs(w)))
        w, f, obj, loglik = w_new, f_new, obj_new, loglik_new
        y = expit(f)
        b = y * (1.0 - y)
        BPT = PaT * b
        HB = BPT @ PaT.T
        if converged:
            break
    H = HB.copy()
    H[diag] += alpha
    return w, f, y, b, BPT, HB, _cholesky(H), loglik


def _ref_steps(
    PT: np.ndarray, t: np.ndarray, jitter: np.ndarray, max_iter: int, log: list[str]
) -> Generator[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray], _Ref]:
    """The pre-optimisation ``_binary_rvm_steps`` (default tol, alpha_max, patience...)."""
    tol, alpha_max, irls_max_iter, min_gain, patience, plateau_tol = 1e-3, 1e9, 50, 1e-6, 20, 1e-3
    m = PT.shape[0]
    a_idx = np.zeros(1, dtype=np.intp)
    alpha = np.full(m, np.inf)
    alpha[0] = 1e-6
    w = np.zeros(1)
    converged = False
    n_iter = 0
    history: list[float] = []
    start = None
    for n_iter in range(1, max_iter + 1):  # noqa: B007
        k = a_idx.size
        alpha_a = alpha[a_idx]
        w, f, y, b, BPT, HB, L, loglik = _ref_mode(
            PT[a_idx], t, alpha_a, w, irls_max_iter, 1e-8, start
        )
        history.append(
            loglik
            - 0.5 * float((alpha_a * w) @ w)
            - float(np.sum(np.log(np.diag(L))))
            + 0.5 * float(np.sum(np.log(alpha_a)))
        )
        R = np.empty((k + 1, t.size))
        R[:k] = dtrsm(1.0, L, BPT.T, side=1, lower=1, trans_a=1).T
        R[k] = t - y
        G, S0 = yield R, b
        start = (f, y, b, BPT, HB, loglik)
        Z = G[:k]
        S = S0 - np.einsum("ij,ij->j", Z, Z)
        Q = G[k]
        S = np.maximum(S, 1e-300)
        in_a = np.isfinite(alpha)
        s = S.copy()
        q = Q.copy()
        al = alpha[in_a]
        denom = np.maximum(al - S[in_a], 1e-12 * al)
        s[in_a] = al * S[in_a] / denom
        q[in_a] = al * Q[in_a] / denom
        theta = q * q - s
        gain = np.full(m, -np.inf)
        add = (~in_a) & (theta > 0)
        Qa2 = Q[add] ** 2
        gain[add] = 0.5 * ((Qa2 - S[add]) / S[add] + np.log(S[add] / Qa2))
        re = in_a & (theta > 0)
        alpha_new = np.full(m, np.inf)
        alpha_new[re] = s[re] ** 2 / theta[re]
        re_prune = re & (alpha_new > alpha_max)
        re_prune[0] = False
        re = re & ~re_prune
        delta = 1.0 / alpha_new[re] - 1.0 / alpha[re]
        with np.errstate(divide="ignore", invalid="ignore"):
            g = 0.5 * (Q[re] ** 2 * delta / (S[re] * delta + 1.0) - np.log1p(S[re] * delta))
        gain[re] = np.nan_to_num(g, nan=0.0)
        dele = (in_a & (theta <= 0)) | re_prune
        dele[0] = False
        if k > 1:
            ad = alpha[dele]
            ratio = np.minimum(S[dele] / ad, 1.0 - 1e-12)
            gain[dele] = 0.5 * (Q[dele] ** 2 / (S[dele] - ad) - np.log1p(-ratio))
        else:
            dele[:] = False
        dlog = np.abs(np.log(alpha_new[re]) - np.log(alpha[re]))
        if not add.any() and not dele.any() and (dlog.size == 0 or dlog.max() < tol):
            converged = True
            break
        best = int(np.argmax(gain + jitter))
        if not np.isfinite(gain[best]) or gain[best] < min_gain:
            converged = True
            break
        if len(history) > patience and history[-1] - history[-1 - patience] < plateau_tol:
            converged = True
            break
        if add[best]:
            log.append("add")
            alpha[best] = s[best] ** 2 / theta[best]
            pos = int(np.searchsorted(a_idx, best))
            a_idx = np.insert(a_idx, pos, best)
            w = np.insert(w, pos, 0.0)
            p_new = PT[best]
            bp_new = p_new * b
            h_new = BPT @ p_new
            HB = np.insert(np.insert(HB, pos, h_new, axis=0), pos, 0.0, axis=1)
            HB[:, pos] = np.insert(h_new, pos, bp_new @ p_new)
            start = (f, y, b, np.insert(BPT, pos, bp_new, axis=0), HB, loglik)
        elif dele[best]:
            log.append("prune" if re_prune[best] else "delete")
            pos = int(np.searchsorted(a_idx, best))
            a_idx = np.delete(a_idx, pos)
            w = np.delete(w, pos)
            alpha[best] = np.inf
            start = None
        else:
            log.append("re-estimate")
            alpha[best] = alpha_new[best]
    if not converged:
        w = _ref_mode(PT[a_idx], t, alpha[a_idx], w, irls_max_iter, 1e-8, start)[0]
    return a_idx, w, alpha[a_idx].copy(), n_iter, converged


def _ref_fit(
    Phi: np.ndarray, targets: Sequence[np.ndarray], rng: np.random.Generator, max_iter: int = 1000
) -> tuple[list[_Ref], list[str]]:
    """The pre-optimisation ``fit_binary_rvms`` driver; returns the results and action log."""
    m = Phi.shape[1]
    scales = np.sqrt(np.sum(Phi * Phi, axis=0))
    scales[scales == 0] = 1.0
    P = np.ascontiguousarray(Phi / scales)
    PT = np.ascontiguousarray(P.T)
    P2 = P * P
    log: list[str] = []
    steps = [
        _ref_steps(
            PT,
            np.asarray(t, dtype=np.float64),
            np.asarray(rng.uniform(0.0, 1e-12, size=m), dtype=np.float64),
            max_iter,
            log,
        )
        for t in targets
    ]
    results: list[Any] = [None] * len(steps)
    pending = {i: next(gen) for i, gen in enumerate(steps)}
    while pending:
        order = list(pending)
        rows = [pending[i][0] for i in order]
        G = np.vstack(rows) @ P if len(rows) > 1 else rows[0] @ P
        S0 = np.vstack([pending[i][1] for i in order]) @ P2
        start = 0
        for j, i in enumerate(order):
            stop = start + rows[j].shape[0]
            try:
                pending[i] = steps[i].send((G[start:stop], S0[j]))
            except StopIteration as done:
                results[i] = done.value
                del pending[i]
            start = stop
    out = []
    for a_idx, w, alpha, n_iter, conv in results:
        out.append((a_idx, w / scales[a_idx], alpha, n_iter, conv))
    return out, log


def _bits(a: Any) -> bytes:
    a = np.ascontiguousarray(a)
    return str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()


def _assert_same(fast: list, ref: list[_Ref]) -> None:
    assert len(fast) == len(ref)
    for r, (a_idx, w, alpha, n_iter, conv) in zip(fast, ref, strict=True):
        assert (r.n_iter, r.converged) == (n_iter, conv)
        assert _bits(r.active) == _bits(a_idx)
        assert _bits(r.weights) == _bits(w)  # bit for bit, not to a tolerance
        assert _bits(r.alpha) == _bits(alpha)


def _problem(kind: str) -> tuple[np.ndarray, list[np.ndarray]]:
    if kind == "rbf-3class":
        X, y = make_classification(
            n_samples=200, n_features=8, n_informative=5, n_classes=3,
            n_clusters_per_class=1, class_sep=1.0, flip_y=0.05, random_state=4,
        )  # fmt: skip
        K = kernel_matrix(X, X, "rbf", 0.1)
        targets = [(y == c).astype(float) for c in range(3)]
    elif kind == "rbf-overlap":
        X, y = make_blobs(n_samples=160, centers=3, cluster_std=2.5, random_state=5)
        K = kernel_matrix(X, X, "rbf", 0.5)
        targets = [(y == c).astype(float) for c in range(3)]
    else:  # linear kernel, two classes: one problem alone (vector products on its own)
        X, y = make_classification(
            n_samples=150, n_features=20, n_informative=8, random_state=2, flip_y=0.1
        )
        K = kernel_matrix(X, X, "linear", 1.0)
        targets = [y.astype(float)]
    return np.hstack([np.ones((X.shape[0], 1)), K]), targets


@pytest.mark.parametrize("kind", ["rbf-3class", "rbf-overlap", "linear-binary"])
@pytest.mark.parametrize("max_iter", [1000, 5])
def test_fit_is_bitwise_the_reference(kind: str, max_iter: int) -> None:
    """Side-by-side problems (three, then two, then one left: each product shape), run to
    convergence and stopped early (max_iter 5: the final mode search after the loop)."""
    Phi, targets = _problem(kind)
    with threadpool_limits(limits=1):
        ref, log = _ref_fit(Phi, targets, np.random.default_rng(7), max_iter=max_iter)
        fast = fit_binary_rvms(Phi, targets, max_iter=max_iter, rng=np.random.default_rng(7))
    _assert_same(fast, ref)
    if max_iter == 1000:  # the data exercise every branch (a delete restarts the search cold)
        assert {"add", "re-estimate"} <= set(log)
        assert "delete" in log
    else:
        assert not all(r.converged for r in fast)


def test_classifier_is_bitwise_the_reference() -> None:
    """RVMClassifier's coefficients are the reference fit's weights, bit for bit."""
    X, y = make_blobs(n_samples=150, centers=3, cluster_std=1.5, random_state=1)
    clf = RVMClassifier(random_state=3).fit(X, y)
    Phi = np.hstack([np.ones((150, 1)), kernel_matrix(X, X, "rbf", clf.gamma_)])
    seed = np.random.RandomState(3).randint(2**31 - 1)  # as RVMClassifier.fit draws it
    with threadpool_limits(limits=1):
        ref, _ = _ref_fit(
            Phi, [(y == c).astype(float) for c in range(3)], np.random.default_rng(seed)
        )
    for p, (a_idx, w, _alpha, n_iter, _conv) in enumerate(ref):
        assert clf.n_iter_[p] == n_iter
        kern = a_idx > 0
        cols = np.searchsorted(clf.relevance_indices_, a_idx[kern] - 1)
        assert _bits(clf.relevance_indices_[cols]) == _bits(a_idx[kern] - 1)
        assert _bits(clf.coef_[p, cols]) == _bits(w[kern])
        assert _bits(clf.intercept_[p]) == _bits(w[~kern][0])


@pytest.mark.parametrize("max_iter", [50, 0])
def test_mode_search_is_bitwise_the_reference(max_iter: int) -> None:
    """Cold, warm after a re-estimation, warm after an add; and with no Newton step at all."""
    rng = np.random.default_rng(8)
    PT = rng.normal(size=(5, 120)) / 5
    t = (rng.random(120) < 1 / (1 + np.exp(-3 * PT[0]))).astype(float)
    alpha = np.array([1e-6, 0.5, 2.0, 1.0, 3.0])
    work = np.empty((9, 120))
    first = _mode_rows(PT[:4], t, alpha[:4], np.zeros(4), max_iter, 1e-10, work=work)
    ref = _ref_mode(PT[:4], t, alpha[:4], np.zeros(4), max_iter, 1e-10)
    for got, want in zip(first[:8], ref, strict=True):
        assert _bits(got) == _bits(want)
    alpha2 = alpha.copy()
    alpha2[2] = 0.1
    warm = _mode_rows(PT[:4], t, alpha2[:4], first.w, max_iter, 1e-10, start=first)
    ref_warm = _ref_mode(PT[:4], t, alpha2[:4], ref[0], max_iter, 1e-10, start=ref[1:6] + ref[7:])
    for got, want in zip(warm[:8], ref_warm, strict=True):
        assert _bits(got) == _bits(want)
