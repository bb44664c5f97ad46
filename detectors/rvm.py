"""Relevance vector machine classifier (Tipping & Faul 2003 fast marginal likelihood).

The LAAS hand-over detector classifies force/torque features with an RVM with an RBF kernel
(their Table 2: 9 relevance vectors, 97.5 %). This one is written in the project by choice,
not for want of a package: ``fastrvm`` (MIT, a C++ SparseBayes core, on PyPI) installs and runs
here and is compared with it in ``benchmarks/bench_detector.py`` on the same 639 x 77 features
and RBF width (fits interleaved, one thread, CPU time, on the shared 2-core machine):
fastrvm 0.1.5 took 6.0 x our fit time with its defaults, which fit no bias (1.7 points more
accurate on the 240 test windows, exact McNemar p = 0.13; ours at half the RBF width is within
one window of it and still 6 x faster), and 10 x with ``fit_intercept=True`` (0.4 points less
accurate than ours). Ours stays: it is a plain scikit-learn estimator passing
``parametrize_with_checks``, keeps a bias that pruning cannot remove, exposes what the
streaming detector and the model file need (``relevance_vectors_``, ``coef_``, ``intercept_``,
``gamma_``) and adds no compiled dependency; fastrvm is an optional extra for the comparison.
The algorithm:

* Tipping, M. E. & Faul, A. C. (2003), "Fast marginal likelihood maximisation for sparse
  Bayesian models", AISTATS: sequential addition, re-estimation and deletion of basis functions
  using the sparsity and quality factors S, Q, s, q;
* a Bernoulli likelihood handled by the Laplace approximation (Tipping 2001, JMLR 1: 211-244):
  an IRLS (Newton) inner loop finds the posterior mode, which turns the problem into a
  Gaussian one with targets t_hat = Phi w + B^-1 (t - y) and noise B^-1, B = diag(y (1 - y)).

Basis: a bias column (always kept, so nothing can prune everything) plus one kernel column per
training sample, each scaled to unit norm. All linear algebra goes through Cholesky factors;
no matrix is inverted explicitly. Several classes are handled one-vs-rest and the per-class
probabilities are normalised to sum to one.

Cost per iteration (n samples, m = n + 1 basis functions, k active): the IRLS on the k active
rows (O(n k^2) per Newton step; after an add or a re-estimation it starts from the previous
mode's f, y, B and Hessian, which those actions leave unchanged), then S and Q of *all* basis
functions from one product ``[L^-1 P_A^T B; t - y] @ P`` of (k + 1) x n by n x m (L the
Cholesky factor of the Hessian) plus ``b @ P**2``; this product is most of the fit, and the
one-vs-rest problems run side by side (:func:`fit_binary_rvms`) so that each iteration reads
P once for all of them. ``tests/detectors/test_rvm.py`` checks the result against the
algorithm written out plainly (same iterations and relevance vectors, weights to 1e-6).
The loop is tuned without changing any floating-point operation (the bundled model and what
was trained on it depend on the exact fit): reused workspaces instead of large per-step
temporaries, the triangular solve in place, the active set's factors in compact arrays,
reductions without their Python wrappers; ``tests/detectors/test_rvm_exact.py`` checks the
fit bit for bit against its earlier straightforward form.

Choosing the RBF width: ``gamma="scale"`` (1 / (n_features * X.var()), as in scikit-learn's
SVC) is the default; the estimator is a plain scikit-learn classifier, so
``GridSearchCV(RVMClassifier(), {"gamma": np.logspace(-3, 1, 9)}, cv=5)`` chooses it by
cross-validation.
"""

from __future__ import annotations

import warnings
from collections.abc import Generator, Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError
from scipy.linalg.blas import dtrsm
from scipy.linalg.lapack import dpotrf, dpotrs
from scipy.special import expit, log_expit
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

__all__ = [
    "BinaryRVMResult",
    "RVMClassifier",
    "fit_binary_rvm",
    "fit_binary_rvms",
    "kernel_matrix",
    "resolve_gamma",
]

_Float = NDArray[np.float64]

# the reductions behind ndarray.sum / max / any / all, without their Python wrappers
_add_reduce = np.add.reduce
_max_reduce = np.maximum.reduce
_any_reduce = np.logical_or.reduce
_all_reduce = np.logical_and.reduce


def kernel_matrix(X: _Float, Y: _Float, kernel: str, gamma: float) -> _Float:
    """Kernel between the rows of ``X`` and ``Y``.

    Parameters
    ----------
    X : ndarray, shape (n, d)
    Y : ndarray, shape (m, d)
    kernel : {"rbf", "linear"}
        ``exp(-gamma * ||x - y||**2)`` or ``x . y``.
    gamma : float
        RBF width (ignored by the linear kernel).

    Returns
    -------
    ndarray, shape (n, m)

    Examples
    --------
    >>> kernel_matrix(np.zeros((1, 2)), np.array([[1.0, 1.0]]), "rbf", 0.5)
    array([[0.36787944]])
    """
    if kernel == "linear":
        return np.asarray(X @ Y.T, dtype=np.float64)
    if kernel != "rbf":
        raise ValueError(f"unknown kernel {kernel!r}; use 'rbf' or 'linear'")
    d2 = (X * X).sum(axis=1)[:, None] + (Y * Y).sum(axis=1)[None, :] - 2.0 * (X @ Y.T)
    np.maximum(d2, 0.0, out=d2)
    return np.exp(-gamma * d2)


def resolve_gamma(gamma: float | str, X: _Float) -> float:
    """Turn ``gamma`` ("scale", "auto" or a positive float) into a number for data ``X``.

    Parameters
    ----------
    gamma : float or {"scale", "auto"}
        "scale": 1 / (n_features * X.var()) (1 / n_features for constant X); "auto":
        1 / n_features.
    X : ndarray, shape (n, d)

    Returns
    -------
    float

    Examples
    --------
    >>> resolve_gamma("auto", np.ones((3, 4)))
    0.25
    """
    if isinstance(gamma, str):
        if gamma == "scale":
            var = float(X.var())
            return 1.0 / (X.shape[1] * var) if var > 0 else 1.0 / X.shape[1]
        if gamma == "auto":
            return 1.0 / X.shape[1]
        raise ValueError(f"gamma must be 'scale', 'auto' or a positive float, got {gamma!r}")
    if isinstance(gamma, bool) or not np.isfinite(gamma) or gamma <= 0:
        raise ValueError(f"gamma must be 'scale', 'auto' or a positive float, got {gamma!r}")
    return float(gamma)


@dataclass(frozen=True)
class BinaryRVMResult:
    """Outcome of one binary RVM fit on a basis matrix.

    Attributes
    ----------
    active : ndarray of int
        Active basis columns (0 is the bias), in increasing order.
    weights : ndarray
        Posterior-mode weights of the active columns, for the *unscaled* basis.
    alpha : ndarray
        Prior precisions of the active columns (for the unit-norm basis).
    n_iter : int
        Outer iterations (one add / re-estimate / delete each).
    converged : bool
        Whether the stopping rule was met before ``max_iter``.
    """

    active: NDArray[np.intp]
    weights: _Float
    alpha: _Float
    n_iter: int
    converged: bool


def _cholesky(H: _Float) -> _Float:
    """Lower Cholesky factor, with growing jitter if H is numerically not positive definite."""
    L, info = dpotrf(H, lower=1, clean=1)
    if info == 0:
        return np.asarray(L)
    jitter = 0.0
    scale = float(np.mean(np.diag(H))) or 1.0
    eye = np.eye(H.shape[0])
    for _ in range(8):
        jitter = scale * 1e-10 if jitter == 0.0 else jitter * 100.0
        L, info = dpotrf(H + jitter * eye, lower=1, clean=1)
        if info == 0:
            return np.asarray(L)
    raise LinAlgError("Hessian is not positive definite even with jitter")


class _Mode(NamedTuple):
    """Posterior mode of one binary problem on its active rows (see :func:`_mode_rows`).

    Everything but ``w`` and ``L`` depends on the weights only through f = w @ PaT, so an
    add (new weight 0) or a re-estimation (alpha only) leaves it valid for the next search.
    """

    w: _Float  # weights of the active rows, (k,)
    f: _Float  # latent values w @ PaT at the mode, (n,)
    y: _Float  # sigma(f), (n,)
    b: _Float  # y (1 - y), the IRLS weights, (n,)
    BPT: _Float | None  # active rows times b, (k, n); None: to be recomputed from b
    HB: _Float  # BPT @ PaT.T: the Hessian without the prior, (k, k)
    L: _Float  # lower Cholesky factor of HB + diag(alpha), (k, k)
    loglik: float  # log p(t | w) = sum(t f - log(1 + e^f))
    obj: float = float("nan")  # loglik - w.(alpha w) / 2: the log posterior at w (+ const)


def _log_likelihood(t: _Float, f: _Float) -> float:
    """Bernoulli log likelihood sum(t f - log(1 + e^f)) of targets ``t`` at logits ``f``."""
    return float(t @ f + _add_reduce(log_expit(-f)))


def _mode_rows(
    PaT: _Float,
    t: _Float,
    alpha: _Float,
    w: _Float,
    max_iter: int,
    tol: float,
    start: _Mode | None = None,
    work: _Float | None = None,
) -> _Mode:
    """IRLS / Newton for the mode of p(w | t, alpha), basis given as rows ``PaT`` (k, n).

    Newton steps with step halving until the objective stops falling; stops when a step
    changes no weight by more than ``tol * (1 + max|w|)``. The Hessian and its Cholesky
    factor are then evaluated at the final ``w``. ``start`` (optional) holds the
    weight-independent quantities at ``w`` already (f, y, b, HB, loglik) so that the first
    step does not recompute them; its ``w``, ``L`` and ``BPT`` are ignored (``BPT`` is
    recomputed from ``b``, and may be None). ``work`` (optional, C-contiguous, at least k
    rows of n) receives BPT, which is then a view of it (no large temporary per step).

    Every floating-point operation is the one of the plain loop (same operands, same order):
    the loop only avoids repeated work (``lr * step`` is ``step`` for ``lr = 1``, whose
    product is exact; the diagonal is added through a strided view).
    """
    k = PaT.shape[0]
    PaT_T = PaT.T
    BPT_out = np.empty_like(PaT) if work is None else work[:k]
    if start is None:
        f = w @ PaT
        y = expit(f)
        b = y * (1.0 - y)
        BPT = np.multiply(PaT, b, out=BPT_out)
        HB = BPT @ PaT_T
        loglik = _log_likelihood(t, f)
    else:
        f, y, b, HB, loglik = start.f, start.y, start.b, start.HB, start.loglik
        # recomputed by the first step
        BPT = np.multiply(PaT, b, out=BPT_out) if max_iter < 1 else None
    obj = loglik - 0.5 * float((alpha * w) @ w)
    for _ in range(max_iter):
        grad = PaT @ (t - y) - alpha * w
        H = HB.copy(order="C")
        diag = H.reshape(-1)[:: k + 1]  # a view of the diagonal
        np.add(diag, alpha, out=diag)  # H[diag] += alpha
        L, info = dpotrf(H, lower=1, clean=1)
        if info != 0:  # numerically not positive definite: with jitter
            L = _cholesky(H)
        step = dpotrs(L, grad, lower=1)[0]
        # full step first (1.0 * step == step exactly), then halving as before
        w_new = w + step
        f_new = w_new @ PaT
        loglik_new = _log_likelihood(t, f_new)
        obj_new = loglik_new - 0.5 * float((alpha * w_new) @ w_new)
        lr = 1.0
        if not obj_new >= obj - 1e-12 * abs(obj):
            while True:
                lr *= 0.5
                w_new = w + lr * step
                f_new = w_new @ PaT
                loglik_new = _log_likelihood(t, f_new)
                obj_new = loglik_new - 0.5 * float((alpha * w_new) @ w_new)
                if obj_new >= obj - 1e-12 * abs(obj) or lr < 1e-6:
                    break
            step = lr * step
        converged = _max_reduce(np.abs(step)) < tol * (1.0 + _max_reduce(np.abs(w)))
        w, f, obj, loglik = w_new, f_new, obj_new, loglik_new
        y = expit(f)
        b = y * (1.0 - y)
        BPT = np.multiply(PaT, b, out=BPT_out)
        HB = BPT @ PaT_T
        if converged:
            break
    H = HB.copy(order="C")
    diag = H.reshape(-1)[:: k + 1]
    np.add(diag, alpha, out=diag)
    assert BPT is not None
    return _Mode(w, f, y, b, BPT, HB, _cholesky(H), loglik, obj)


def _posterior_mode(
    Phi_a: _Float, t: _Float, alpha: _Float, w: _Float, max_iter: int, tol: float
) -> tuple[_Float, _Float, _Float]:
    """IRLS / Newton for the mode of p(w | t, alpha); returns (w, y, lower Cholesky of H)."""
    m = _mode_rows(np.ascontiguousarray(Phi_a.T), t, alpha, w, max_iter, tol)
    return m.w, m.y, m.L


# One request of a binary fit to the shared basis: rows R (r, n) and IRLS weights b (n,);
# the answer is (R @ P, b @ P**2), both over all m basis columns.
_Request = tuple[_Float, _Float]
_Answer = tuple[_Float, _Float]


def _binary_rvm_steps(
    PT: _Float,
    t: _Float,
    jitter: _Float,
    max_iter: int,
    tol: float,
    alpha_max: float,
    irls_max_iter: int,
    min_gain: float,
    patience: int,
    plateau_tol: float,
) -> Generator[_Request, _Answer, BinaryRVMResult]:
    """The iterations of :func:`fit_binary_rvm` on the unit-norm basis rows ``PT`` (m, n).

    A generator so that several binary problems on the same basis share each pass over it:
    it yields ``(R, b)`` and expects ``(R @ P, b @ P**2)`` back (P = PT.T), where the first
    rows of R are L^-1 P_A^T B (L the Cholesky factor of the Hessian of the active set A)
    and the last row is t - y. Returns the :class:`BinaryRVMResult` (unit-norm weights).
    """
    m, n = PT.shape
    # Start from the bias with a weak prior; the greedy steps then add the kernel columns.
    a_idx = np.zeros(1, dtype=np.intp)
    alpha = np.full(m, np.inf)
    alpha[0] = 1e-6
    w = np.zeros(1)
    converged = False
    n_iter = 0
    history: list[float] = []  # Laplace log marginal likelihood per iteration
    start: _Mode | None = None  # what the last mode search leaves valid for the next
    PaT = PT[a_idx]  # the active rows, kept in step with a_idx
    # workspace (rows 0..k used): BPT of the mode search, then turned in place into the
    # request rows R = [L^-1 BPT; t - y] (so the mode's BPT is gone once R is made)
    work = np.empty((0, n))
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - used after the loop
        k = a_idx.size
        if work.shape[0] < k + 1:
            work = np.empty((2 * k + 8, n))
        alpha_a = alpha[a_idx]
        mode = _mode_rows(PaT, t, alpha_a, w, irls_max_iter, 1e-8, start, work)
        w = mode.w
        # mode.obj is mode.loglik - 0.5 * float((alpha_a * w) @ w), computed by the search
        history.append(
            mode.obj
            - float(_add_reduce(np.log(mode.L.diagonal())))
            + 0.5 * float(_add_reduce(np.log(alpha_a)))
        )
        R = work[: k + 1]
        # L^-1 P_A^T B, as the right-side solve X L^T = B P_A (X = its transpose), in place
        assert mode.BPT is not None  # a view of R[:k] (work)
        RkT = R[:k].T
        X = dtrsm(1.0, mode.L, RkT, side=1, lower=1, trans_a=1, overwrite_b=1)
        if X is not RkT:  # f2py copied after all
            R[:k] = X.T
        np.subtract(t, mode.y, out=R[k])
        mode = mode._replace(BPT=None)
        G, S0 = yield R, mode.b
        start = mode
        Z = G[:k]
        S = S0 - np.einsum("ij,ij->j", Z, Z)
        Q = G[k]
        np.maximum(S, 1e-300, out=S)
        in_a = np.isfinite(alpha)
        # The active set's factors in compact arrays (act: its columns, increasing, as the
        # mask in_a orders them); off it s = S, q = Q. Every value is computed as in the
        # plain masked form (the same elementwise operations on the same operands).
        act = in_a.nonzero()[0]
        al = alpha[act]
        S_a = S[act]
        # alpha > S holds for an active basis (S = alpha s / (alpha + s)); guard rounding
        denom = np.maximum(al - S_a, 1e-12 * al)
        s_a = al * S_a / denom
        q_a = al * Q[act] / denom
        theta = Q * Q - S  # q * q - s off the active set
        theta_a = q_a * q_a - s_a
        theta[act] = theta_a

        gain = np.empty(m)
        gain.fill(-np.inf)
        # add
        add = (theta > 0) & ~in_a
        S_add = S[add]
        Qa2 = Q[add] ** 2
        gain[add] = 0.5 * ((Qa2 - S_add) / S_add + np.log(S_add / Qa2))
        # re-estimate
        bias_active = act.size > 0 and act[0] == 0
        re = theta_a > 0
        alpha_new_a = np.empty(act.size)
        alpha_new_a.fill(np.inf)
        alpha_new_a[re] = s_a[re] ** 2 / theta_a[re]
        re_prune = re & (alpha_new_a > alpha_max)
        if bias_active:
            re_prune[0] = False
        re &= ~re_prune
        alpha_re = al[re]
        alpha_new_re = alpha_new_a[re]
        S_re = S_a[re]
        Q_a = Q[act]
        delta = 1.0 / alpha_new_re - 1.0 / alpha_re
        with np.errstate(divide="ignore", invalid="ignore"):
            g = 0.5 * (Q_a[re] ** 2 * delta / (S_re * delta + 1.0) - np.log1p(S_re * delta))
        # nan_to_num(nan=0) (also +-inf to the largest finite floats) when anything is not finite
        gain[act[re]] = g if _all_reduce(np.isfinite(g)) else np.nan_to_num(g, nan=0.0)
        # delete (the bias never)
        dele = (theta_a <= 0) | re_prune
        if bias_active:
            dele[0] = False
        if k > 1:
            ad = al[dele]
            S_del = S_a[dele]
            ratio = np.minimum(S_del / ad, 1.0 - 1e-12)
            gain[act[dele]] = 0.5 * (Q_a[dele] ** 2 / (S_del - ad) - np.log1p(-ratio))
            any_dele = bool(_any_reduce(dele))
        else:
            dele[:] = False
            any_dele = False

        if not _any_reduce(add) and not any_dele:
            dlog = np.abs(np.log(alpha_new_re) - np.log(alpha_re))
            if dlog.size == 0 or _max_reduce(dlog) < tol:
                converged = True
                break
        best = int((gain + jitter).argmax())
        gain_best = gain[best]
        if not np.isfinite(gain_best) or gain_best < min_gain:
            converged = True
            break
        if len(history) > patience and history[-1] - history[-1 - patience] < plateau_tol:
            # cycling between re-estimations under the moving Laplace approximation: the
            # approximate evidence has stopped improving
            converged = True
            break
        if add[best]:
            alpha[best] = S[best] ** 2 / theta[best]  # s = S off the active set
            pos = int(np.searchsorted(a_idx, best))
            a_idx = np.insert(a_idx, pos, best)
            w = np.insert(w, pos, 0.0)
            # f, y, b unchanged (new weight 0): extend HB by the new row and column (the
            # mode search recomputes BPT from b)
            p_new = PT[best]
            h_new = (PaT * mode.b) @ p_new  # the mode's BPT, recomputed (same products)
            HB = np.empty((k + 1, k + 1))
            HB[:pos, :pos] = mode.HB[:pos, :pos]
            HB[:pos, pos + 1 :] = mode.HB[:pos, pos:]
            HB[pos + 1 :, :pos] = mode.HB[pos:, :pos]
            HB[pos + 1 :, pos + 1 :] = mode.HB[pos:, pos:]
            HB[pos, :pos] = h_new[:pos]
            HB[pos, pos + 1 :] = h_new[pos:]
            HB[:pos, pos] = h_new[:pos]
            HB[pos + 1 :, pos] = h_new[pos:]
            HB[pos, pos] = (p_new * mode.b) @ p_new
            start = mode._replace(BPT=None, HB=HB)
            PaT = PT[a_idx]
        elif dele[j := int(act.searchsorted(best))]:  # best is active here
            pos = int(np.searchsorted(a_idx, best))
            a_idx = np.delete(a_idx, pos)
            w = np.delete(w, pos)
            alpha[best] = np.inf
            start = None  # f changes with the removed weight
            PaT = PT[a_idx]
        else:
            alpha[best] = alpha_new_a[j]  # f, y, b, HB unchanged
    if not converged:
        w = _mode_rows(PaT, t, alpha[a_idx], w, irls_max_iter, 1e-8, start, work).w
    return BinaryRVMResult(
        active=a_idx, weights=w, alpha=alpha[a_idx].copy(), n_iter=n_iter, converged=converged
    )


def fit_binary_rvms(
    Phi: _Float,
    targets: Sequence[_Float],
    max_iter: int = 1000,
    tol: float = 1e-3,
    alpha_max: float = 1e9,
    irls_max_iter: int = 50,
    rng: np.random.Generator | None = None,
    min_gain: float = 1e-6,
    patience: int = 20,
    plateau_tol: float = 1e-3,
) -> list[BinaryRVMResult]:
    """Several binary RVMs on one basis, run side by side so they share each pass over it.

    Each problem runs exactly as :func:`fit_binary_rvm` would alone (same iterations, same
    result up to rounding); per iteration, the products of all the unfinished problems with
    the (n, m) basis are done as one matrix product, which reads the basis once instead of
    once per problem.

    Parameters
    ----------
    Phi : ndarray, shape (n_samples, n_basis)
        Basis matrix shared by the problems (column 0: the bias).
    targets : sequence of ndarray, shape (n_samples,)
        One 0/1 target vector per problem.
    max_iter, tol, alpha_max, irls_max_iter, rng, min_gain, patience, plateau_tol
        As in :func:`fit_binary_rvm`; ``rng`` draws the tie-breaking jitter of the problems
        in order.

    Returns
    -------
    list of BinaryRVMResult
        One per target, in order.

    Examples
    --------
    >>> x = np.linspace(-3, 3, 40)
    >>> Phi = np.c_[np.ones(40), np.exp(-(x[:, None] - x[None, :]) ** 2)]
    >>> a, b = fit_binary_rvms(Phi, [(x > 0).astype(float), (x < -1).astype(float)])
    >>> a.converged and b.converged, bool(a.active[0] == 0 and b.active[0] == 0)
    (True, True)
    """
    m = Phi.shape[1]
    scales = np.sqrt(np.sum(Phi * Phi, axis=0))
    scales[scales == 0] = 1.0
    P = np.ascontiguousarray(Phi / scales)
    PT = np.ascontiguousarray(P.T)  # row access to the active basis functions
    P2 = P * P
    rng = np.random.default_rng(0) if rng is None else rng
    steps = [
        _binary_rvm_steps(
            PT,
            np.asarray(t, dtype=np.float64),
            np.asarray(rng.uniform(0.0, 1e-12, size=m), dtype=np.float64),  # tie breaking only
            max_iter,
            tol,
            alpha_max,
            irls_max_iter,
            min_gain,
            patience,
            plateau_tol,
        )
        for t in targets
    ]
    results: list[BinaryRVMResult | None] = [None] * len(steps)
    pending = {i: next(gen) for i, gen in enumerate(steps)}  # max_iter >= 1: a first request
    # reused buffers for the stacked requests and the product (no large temporaries); the
    # problems use their slice of G only until their next request
    req = np.empty((0, P.shape[0]))
    G_buf = np.empty((0, m))
    while pending:
        order = list(pending)
        rows = [pending[i][0] for i in order]
        n_rows = sum(r.shape[0] for r in rows)
        if G_buf.shape[0] < n_rows:
            req = np.empty((2 * n_rows, P.shape[0]))
            G_buf = np.empty((2 * n_rows, m))
        G = G_buf[:n_rows]
        if len(rows) > 1:
            np.matmul(np.concatenate(rows, out=req[:n_rows]), P, out=G)
        else:
            np.matmul(rows[0], P, out=G)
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
    for r in results:
        assert r is not None
        out.append(replace(r, weights=r.weights / scales[r.active]))
    return out


def fit_binary_rvm(
    Phi: _Float,
    t: _Float,
    max_iter: int = 1000,
    tol: float = 1e-3,
    alpha_max: float = 1e9,
    irls_max_iter: int = 50,
    rng: np.random.Generator | None = None,
    min_gain: float = 1e-6,
    patience: int = 20,
    plateau_tol: float = 1e-3,
) -> BinaryRVMResult:
    """Sequential sparse Bayesian logistic regression on a given basis (Tipping & Faul 2003).

    Each iteration finds the posterior mode for the active set (IRLS, Laplace approximation),
    computes the sparsity and quality factors S, Q of every basis function in one product
    with the basis, and takes the single action (add, re-estimate or delete one alpha) that
    raises the approximate log marginal likelihood most.

    Parameters
    ----------
    Phi : ndarray, shape (n_samples, n_basis)
        Basis matrix; column 0 is the bias and is never pruned. Columns are scaled to unit norm
        internally; returned weights apply to the unscaled columns.
    t : ndarray, shape (n_samples,)
        Targets in {0, 1}.
    max_iter : int, default 1000
        Outer iterations (one basis action each).
    tol : float, default 1e-3
        Stop when no basis should be added or deleted and every re-estimation would change
        log(alpha) by less than ``tol``.
    alpha_max : float, default 1e9
        A re-estimated alpha beyond this prunes the basis.
    irls_max_iter : int, default 50
        Newton steps of the inner posterior-mode search.
    rng : numpy.random.Generator, optional
        Breaks exact ties between candidate actions.
    min_gain : float, default 1e-6
        Also stop when the best action would raise the log marginal likelihood by less.
    patience, plateau_tol : int, float, default 20, 1e-3
        Also stop when the Laplace-approximated log marginal likelihood has risen by less than
        ``plateau_tol`` over the last ``patience`` iterations (re-estimations that cycle because
        the Laplace approximation moves with every update).

    Returns
    -------
    BinaryRVMResult

    Examples
    --------
    >>> x = np.linspace(-3, 3, 40)
    >>> Phi = np.c_[np.ones(40), np.exp(-(x[:, None] - x[None, :]) ** 2)]
    >>> res = fit_binary_rvm(Phi, (x > 0).astype(float))
    >>> res.converged, bool(res.active[0] == 0), len(res.active) < 10
    (True, True, True)
    """
    return fit_binary_rvms(
        Phi,
        [t],
        max_iter=max_iter,
        tol=tol,
        alpha_max=alpha_max,
        irls_max_iter=irls_max_iter,
        rng=rng,
        min_gain=min_gain,
        patience=patience,
        plateau_tol=plateau_tol,
    )[0]


class RVMClassifier(ClassifierMixin, BaseEstimator):
    """Sparse Bayesian kernel classifier (relevance vector machine).

    Fast sequential marginal-likelihood maximisation (Tipping & Faul 2003) with a Bernoulli
    likelihood (Laplace approximation, IRLS inner loop); several classes one-vs-rest with
    normalised probabilities.

    Parameters
    ----------
    kernel : {"rbf", "linear"}, default "rbf"
        Kernel between feature vectors.
    gamma : float or {"scale", "auto"}, default "scale"
        RBF width ``exp(-gamma ||x - x'||**2)``; "scale" = 1 / (n_features * X.var()) as in
        SVC. Choose it by cross-validation with ``GridSearchCV`` if needed.
    max_iter : int, default 1000
        Outer iterations per binary problem.
    tol : float, default 1e-3
        Convergence tolerance on log(alpha).
    alpha_max : float, default 1e9
        Prior precision beyond which a basis is pruned.
    random_state : int, Generator or None, default None
        Only breaks exact ties between candidate basis actions.

    Attributes
    ----------
    classes_ : ndarray, shape (n_classes,)
    relevance_vectors_ : ndarray, shape (n_relevance, n_features)
        Training rows used by any of the binary problems (their union).
    relevance_indices_ : ndarray of int, shape (n_relevance,)
        Their row indices in the training data.
    coef_ : ndarray, shape (n_problems, n_relevance)
        Kernel weights per binary problem (0 where a problem does not use a vector); one
        problem for two classes (``classes_[1]`` positive), else one per class.
    intercept_ : ndarray, shape (n_problems,)
    gamma_ : float
        The RBF width used.
    n_iter_ : ndarray of int, shape (n_problems,)
    converged_ : bool
        Whether every binary problem converged (a ConvergenceWarning is issued otherwise).
    n_features_in_ : int

    Examples
    --------
    >>> from sklearn.datasets import make_blobs
    >>> X, y = make_blobs(n_samples=120, centers=3, random_state=0)
    >>> clf = RVMClassifier(gamma=0.5).fit(X, y)
    >>> bool(clf.score(X, y) > 0.9), len(clf.relevance_vectors_) < 30
    (True, True)
    >>> bool(np.allclose(clf.predict_proba(X[:5]).sum(axis=1), 1.0))
    True
    """

    def __init__(
        self,
        kernel: str = "rbf",
        gamma: float | str = "scale",
        max_iter: int = 1000,
        tol: float = 1e-3,
        alpha_max: float = 1e9,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.kernel = kernel
        self.gamma = gamma
        self.max_iter = max_iter
        self.tol = tol
        self.alpha_max = alpha_max
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike) -> RVMClassifier:
        """Fit the sparse kernel model.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)
        y : array_like, shape (n_samples,)

        Returns
        -------
        self
        """
        Xv, yv = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(yv)
        if self.kernel not in ("rbf", "linear"):
            raise ValueError(f"unknown kernel {self.kernel!r}; use 'rbf' or 'linear'")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int | np.integer):
            raise ValueError(f"max_iter must be a positive integer, got {self.max_iter!r}")
        if self.max_iter < 1 or not self.tol > 0 or not self.alpha_max > 0:
            raise ValueError("max_iter, tol and alpha_max must be positive")
        self.classes_, y_idx = np.unique(yv, return_inverse=True)
        if self.classes_.size < 2:
            raise ValueError(
                f"RVMClassifier needs samples of at least 2 classes; got 1 class "
                f"({self.classes_[0]!r})"
            )
        seed = check_random_state(self.random_state).randint(2**31 - 1)
        rng = np.random.default_rng(seed)
        self.gamma_ = resolve_gamma(self.gamma, Xv)
        K = kernel_matrix(Xv, Xv, self.kernel, self.gamma_)
        Phi = np.hstack([np.ones((Xv.shape[0], 1)), K])
        positives = [1] if self.classes_.size == 2 else list(range(self.classes_.size))
        # Small dense products: BLAS threads only add overhead (and contend on shared cores).
        with threadpool_limits(limits=1):
            results = fit_binary_rvms(
                Phi,
                [(y_idx == k).astype(np.float64) for k in positives],
                max_iter=int(self.max_iter),
                tol=float(self.tol),
                alpha_max=float(self.alpha_max),
                rng=rng,
            )
        used = np.unique(np.concatenate([r.active[r.active > 0] - 1 for r in results]))
        self.relevance_indices_ = used.astype(np.intp)
        self.relevance_vectors_ = Xv[used].copy()
        coef = np.zeros((len(results), used.size))
        intercept = np.zeros(len(results))
        for p, r in enumerate(results):
            kern = r.active > 0
            coef[p, np.searchsorted(used, r.active[kern] - 1)] = r.weights[kern]
            intercept[p] = r.weights[~kern][0] if (~kern).any() else 0.0
        self.coef_ = coef
        self.intercept_ = intercept
        self.n_iter_ = np.array([r.n_iter for r in results], dtype=np.intp)
        self.converged_ = bool(all(r.converged for r in results))
        if not self.converged_:
            warnings.warn(
                f"RVMClassifier did not converge in max_iter={self.max_iter} iterations; "
                "increase max_iter or tol",
                ConvergenceWarning,
                stacklevel=2,
            )
        return self

    def decision_function(self, X: ArrayLike) -> _Float:
        """Latent function values (logits) of the binary problems.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)

        Returns
        -------
        ndarray, shape (n_samples,) for two classes (positive: ``classes_[1]``), else
        (n_samples, n_classes)
        """
        check_is_fitted(self)
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        K = kernel_matrix(Xv, self.relevance_vectors_, self.kernel, self.gamma_)
        f = K @ self.coef_.T + self.intercept_
        return f[:, 0] if self.classes_.size == 2 else f

    def predict_proba(self, X: ArrayLike) -> _Float:
        """Class probabilities, columns in the order of ``classes_``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)

        Returns
        -------
        ndarray, shape (n_samples, n_classes)
            Two classes: (1 - sigma(f), sigma(f)); more: sigma(f_k) / sum_j sigma(f_j).
        """
        check_is_fitted(self)
        return probabilities_from_logits(self.decision_function(X), self.classes_.size)

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """Most probable class.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)

        Returns
        -------
        ndarray, shape (n_samples,)
        """
        check_is_fitted(self)
        return np.asarray(self.classes_[np.argmax(self.predict_proba(X), axis=1)])


def probabilities_from_logits(f: _Float, n_classes: int) -> _Float:
    """One-vs-rest logits -> normalised class probabilities (log-space, no underflow).

    Parameters
    ----------
    f : ndarray, shape (n,) for two classes or (n, n_classes)
    n_classes : int

    Returns
    -------
    ndarray, shape (n, n_classes)

    Examples
    --------
    >>> probabilities_from_logits(np.array([0.0]), 2)
    array([[0.5, 0.5]])
    """
    if n_classes == 2:
        p = expit(np.asarray(f).reshape(-1))
        return np.column_stack([1.0 - p, p])
    logp = log_expit(f)
    logp -= logp.max(axis=-1, keepdims=True)
    p = np.exp(logp)
    return np.asarray(p / p.sum(axis=-1, keepdims=True))
