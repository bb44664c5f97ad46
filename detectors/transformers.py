"""scikit-learn transformers: wavelet-packet features and Fisher feature selection.

Inputs are 2-D, ``(n_windows, n_channels * n_samples)`` (channels concatenated along a row, see
:func:`~handover_gym.detectors.features.windows_to_channels`), so scikit-learn's common checks
apply unchanged.
"""

from __future__ import annotations

from numbers import Integral
from typing import Any, ClassVar

import numpy as np
import pywt
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.feature_selection import SelectKBest
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from .features import (
    LEVEL_FEATURE_NAMES,
    N_LEVEL_FEATURES,
    _level_block,
    _relative,
    _wavelet,
    _wpt_batch,
    effective_maxlevel,
    level_interior,
    node_paths,
    scale_unit,
)

__all__ = ["SCORE_BITS", "FisherSelector", "WPTFeatures", "fisher_scores", "rank_scores"]


class WPTFeatures(TransformerMixin, BaseEstimator):
    """Wavelet-packet relative energies, the scaled low subband and level features per channel.

    Parameters
    ----------
    n_channels : int, default 2
        Channels per row (F and T in the paper); ``n_features`` must be divisible by it.
    wavelet : str, default "db4"
        Orthogonal discrete PyWavelets wavelet.
    maxlevel : int, default 6
        Deepest packet level of the energy map, capped by the window length.
    subband_level : int, default 5
        Level whose first (lowest-frequency) node is the subband feature, capped likewise.
    use_energy : bool, default True
        Output the relative energies (levels 1..maxlevel, natural order, per channel).
    use_subband : bool, default True
        Output the low subband of each channel, min-max scaled to [0, 1] per window.
    use_level : bool, default False
        Output :data:`~handover_gym.detectors.features.N_LEVEL_FEATURES` amplitude features per
        channel (:func:`~handover_gym.detectors.features.level_features`, in signal units: N for
        F, N·m for T), read off the low subband at ``subband_level`` (its interior
        coefficients) and the window itself.

    Attributes
    ----------
    n_samples_ : int
        Samples per channel window.
    maxlevel_, subband_level_ : int
        Levels actually used.
    n_energy_features_ : int
        Number of energy columns (first in the output), ``n_channels * (2**(maxlevel_+1) - 2)``.
    n_subband_features_ : int
        Number of subband columns (after the energies).
    n_level_features_ : int
        Number of level columns (last), ``n_channels * N_LEVEL_FEATURES`` or 0.
    level_interior_ : tuple of int
        Interior low-subband coefficients ``[start, stop)`` the level features read
        (:func:`~handover_gym.detectors.features.level_interior`; ``(0, 0)`` without them).
    n_features_in_ : int

    Notes
    -----
    Output layout: ``[E(ch0, levels 1..L), E(ch1, ...), ..., S(ch0), S(ch1), ...,
    L(ch0: range, change, std), L(ch1: ...), ...]``, each group present only when enabled:
    ``range = log1p(max(S) - min(S))`` and ``change = asinh(S_end - S_start)`` of the channel's
    low subband as a local mean S in signal units (interior coefficients only), and
    ``std = log1p(std(x))`` of the channel's window. Energies of an all-zero channel are 0, and
    so are its subband and level features.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(4, 2 * 1024))
    >>> WPTFeatures().fit_transform(X).shape  # 2 * 126 energies + 2 * 32 subband values
    (4, 316)
    >>> lv = WPTFeatures(use_energy=False, use_subband=False, use_level=True).fit(X)
    >>> lv.transform(X).shape, lv.get_feature_names_out()[:3].tolist()
    ((4, 6), ['ch0_L_range', 'ch0_L_change', 'ch0_L_std'])
    """

    def __init__(
        self,
        n_channels: int = 2,
        wavelet: str = "db4",
        maxlevel: int = 6,
        subband_level: int = 5,
        use_energy: bool = True,
        use_subband: bool = True,
        use_level: bool = False,
    ) -> None:
        self.n_channels = n_channels
        self.wavelet = wavelet
        self.maxlevel = maxlevel
        self.subband_level = subband_level
        self.use_energy = use_energy
        self.use_subband = use_subband
        self.use_level = use_level

    def _check_params(self, n_features: int) -> tuple[pywt.Wavelet, int]:
        if (
            isinstance(self.n_channels, bool)
            or not isinstance(self.n_channels, int | np.integer)
            or self.n_channels < 1
        ):
            raise ValueError(f"n_channels must be a positive integer, got {self.n_channels!r}")
        if not (self.use_energy or self.use_subband or self.use_level):
            raise ValueError("at least one of use_energy, use_subband and use_level must be True")
        if n_features % self.n_channels:
            raise ValueError(
                f"{n_features} feature(s) per row is not a multiple of n_channels="
                f"{self.n_channels}; rows must be n_channels * n_samples long"
            )
        return _wavelet(self.wavelet), n_features // int(self.n_channels)

    def fit(self, X: ArrayLike, y: ArrayLike | None = None) -> WPTFeatures:
        """Validate the parameters and the window length; no statistics are learnt.

        Parameters
        ----------
        X : array_like, shape (n_windows, n_channels * n_samples)
        y : ignored

        Returns
        -------
        self
        """
        Xv = validate_data(self, X, dtype=np.float64)
        w, n = self._check_params(Xv.shape[1])
        self.maxlevel_ = effective_maxlevel(n, w, self.maxlevel)
        self.subband_level_ = effective_maxlevel(n, w, self.subband_level)
        self.n_samples_ = n
        n_nodes = 2 ** (self.maxlevel_ + 1) - 2
        self.n_energy_features_ = int(self.n_channels) * n_nodes if self.use_energy else 0
        sub_len = _wpt_batch(np.zeros(n), w, self.subband_level_)[-1].shape[-1]
        self.n_subband_features_ = int(self.n_channels) * sub_len if self.use_subband else 0
        self.level_interior_ = (
            level_interior(n, w, self.subband_level_) if self.use_level else (0, 0)
        )
        self.n_level_features_ = int(self.n_channels) * N_LEVEL_FEATURES if self.use_level else 0
        return self

    def transform(self, X: ArrayLike) -> NDArray[np.float64]:
        """Compute the features.

        Parameters
        ----------
        X : array_like, shape (n_windows, n_channels * n_samples)

        Returns
        -------
        ndarray, shape (n_windows, n_energy_features_ + n_subband_features_ + n_level_features_)
        """
        check_is_fitted(self)
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        w = _wavelet(self.wavelet)
        windows = Xv.reshape(Xv.shape[0], int(self.n_channels), self.n_samples_)
        depth = max(self.maxlevel_ if self.use_energy else 0, self.subband_level_)
        levels = _wpt_batch(windows, w, depth)
        parts: list[NDArray[np.float64]] = []
        if self.use_energy:
            e0 = np.sum(windows * windows, axis=-1, keepdims=True)
            energies = np.concatenate(
                [np.sum(lv * lv, axis=-1) for lv in levels[: self.maxlevel_]], axis=-1
            )
            parts.append(_relative(energies, e0).reshape(Xv.shape[0], -1))
        approx = levels[self.subband_level_ - 1][:, :, 0, :]
        if self.use_subband:
            parts.append(scale_unit(approx).reshape(Xv.shape[0], -1))
        if self.use_level:
            block = _level_block(windows, approx, self.subband_level_, self.level_interior_)
            parts.append(block.reshape(Xv.shape[0], -1))
        return np.concatenate(parts, axis=1)

    def get_feature_names_out(self, input_features: Any = None) -> NDArray[np.object_]:
        """Names ``ch{c}_E_{path}``, ``ch{c}_S{level}_{k}`` and ``ch{c}_L_{range,change,std}``.

        Parameters
        ----------
        input_features : ignored

        Returns
        -------
        ndarray of str
        """
        check_is_fitted(self)
        names: list[str] = []
        if self.use_energy:
            paths = node_paths(self.maxlevel_)
            names += [f"ch{c}_E_{p}" for c in range(int(self.n_channels)) for p in paths]
        if self.use_subband:
            m = self.n_subband_features_ // int(self.n_channels)
            names += [
                f"ch{c}_S{self.subband_level_}_{k}"
                for c in range(int(self.n_channels))
                for k in range(m)
            ]
        if self.use_level:
            names += [
                f"ch{c}_L_{f}" for c in range(int(self.n_channels)) for f in LEVEL_FEATURE_NAMES
            ]
        return np.asarray(names, dtype=object)


def fisher_scores(X: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """Per-feature Fisher criterion J = tr(S_W⁻¹ S_B), i.e. S_B / S_W for one feature.

    Parameters
    ----------
    X : array_like, shape (n_samples, n_features)
    y : array_like, shape (n_samples,)
        Class labels.

    Returns
    -------
    ndarray, shape (n_features,)
        S_B = sum_c n_c (mu_c - mu)**2, S_W = sum_c sum_{i in c} (x_i - mu_c)**2 (both over n);
        J = 0 where both are 0 (a constant feature), inf where only S_W is 0.

    Examples
    --------
    >>> X = np.array([[0.0, 1.0], [0.1, 0.0], [1.0, 1.0], [1.1, 0.0]])
    >>> fisher_scores(X, [0, 0, 1, 1]).round(3)
    array([100.,   0.])
    """
    Xa = np.asarray(X, dtype=np.float64)
    _, inv, counts = np.unique(np.asarray(y), return_inverse=True, return_counts=True)
    mu = Xa.mean(axis=0)
    sums = np.zeros((counts.size, Xa.shape[1]))
    np.add.at(sums, inv, Xa)
    means = sums / counts[:, None]
    s_b = np.sum(counts[:, None] * (means - mu) ** 2, axis=0)
    s_w = np.sum((Xa - means[inv]) ** 2, axis=0)
    out = np.zeros(Xa.shape[1])
    tiny = s_w <= 1e-300
    np.divide(s_b, s_w, out=out, where=~tiny)
    out[tiny & (s_b > 0)] = np.inf
    return out


#: Significant bits the Fisher ranking compares scores on (2**-30: about 1e-9 relative, far
#: above floating-point noise of 1e-16 and far below the 13th-14th margins measured on the
#: detector report's data, 1.8e-3 of the 13th score: ``docs/reports/reproducibility/``).
SCORE_BITS = 30


def rank_scores(scores: ArrayLike, bits: int = SCORE_BITS) -> NDArray[np.intp]:
    """Feature indices by decreasing score, compared on ``bits`` significant bits, ties by index.

    Each finite score is rounded to ``bits`` significant bits (its binary mantissa, exactly:
    ``frexp``/``ldexp``), so two scores closer than about ``2**-bits`` of their size rank as a
    tie and the lower index comes first; infinite scores rank first, NaN last.

    Parameters
    ----------
    scores : array_like, shape (n_features,)
    bits : int, default :data:`SCORE_BITS`
        Significant bits compared (1..52).

    Returns
    -------
    ndarray of intp, shape (n_features,)

    Examples
    --------
    >>> rank_scores([1.0, 3.0, 2.0])
    array([1, 2, 0])
    >>> rank_scores([1.0, 1.0 + 1e-12, 0.5])  # a near-tie: by index, not by the last bits
    array([0, 1, 2])
    >>> rank_scores([1.0, 1.0 + 1e-6, 0.5])
    array([1, 0, 2])
    """
    if not 1 <= int(bits) <= 52:
        raise ValueError(f"bits must be in 1..52, got {bits!r}")
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim != 1:
        raise ValueError(f"scores must be 1-D, got shape {s.shape}")
    finite = np.isfinite(s)
    mant, expo = np.frexp(np.where(finite, s, 0.0))
    q = np.ldexp(np.round(mant * 2.0 ** int(bits)), expo - int(bits))
    q = np.where(finite, q, np.where(np.isnan(s), -np.inf, s))
    return np.asarray(np.lexsort((np.arange(s.size), -q)), dtype=np.intp)


class FisherSelector(SelectKBest):
    """Keep the ``k`` features with the largest Fisher criterion: scikit-learn's
    :class:`~sklearn.feature_selection.SelectKBest` with :func:`fisher_scores` as its score
    function.

    It selects exactly the features of ranking by decreasing J (the paper's rule; a test checks
    it on the study's 252 energies). Two deliberate differences from a bare
    ``SelectKBest(fisher_scores, k=13)``: ``k`` must be >= 1 (selecting nothing is an error
    here), and a ``k`` above the number of features keeps them all without a warning (short
    windows have fewer energies than the paper's 13). The ranking is :func:`rank_scores`: on
    scores rounded to :data:`SCORE_BITS` significant bits (a relative precision of about
    1e-9), ties broken by the lower index, so a tie or near-tie at the k-th place is decided
    the same way on every machine (SelectKBest keeps the later of two exactly tied features and
    lets the last bits decide a near-tie). The scores themselves are sums in a fixed order
    (numpy's own loops, no BLAS), bit-identical across BLAS kernels and thread counts
    (``docs/reports/reproducibility/``).

    Parameters
    ----------
    k : int or "all", default 13
        Features to keep (the paper keeps 13 energies); capped at ``n_features`` (all kept).

    Attributes
    ----------
    scores_ : ndarray, shape (n_features,)
        J per feature (:func:`fisher_scores`).
    n_features_in_ : int

    Examples
    --------
    >>> X = np.array([[0.0, 1.0, 5.0], [0.1, 0.0, 5.1], [1.0, 1.0, 5.0], [1.1, 0.0, 5.2]])
    >>> FisherSelector(k=1).fit(X, [0, 0, 1, 1]).get_support(indices=True)
    array([0])
    """

    #: The score function SelectKBest calls (a class attribute, so ``get_params`` is ``k`` only).
    score_func = staticmethod(fisher_scores)
    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "k": [StrOptions({"all"}), Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, k: int | str = 13) -> None:
        self.k = k

    def fit(self, X: ArrayLike, y: ArrayLike) -> FisherSelector:
        """Score the features (dense input) and choose the ``k`` best.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)
        y : array_like, shape (n_samples,)

        Returns
        -------
        self
        """
        Xv, yv = validate_data(self, X, y, dtype=np.float64, reset=True)
        check_classification_targets(yv)
        return super().fit(Xv, yv)

    def _check_params(self, X: Any, y: Any) -> None:
        """No warning when ``k`` exceeds the number of features: all are kept."""

    def _get_support_mask(self) -> NDArray[np.bool_]:
        """The ``k`` first features of :func:`rank_scores` (all when ``k`` is "all" or more)."""
        check_is_fitted(self)
        n = self.scores_.shape[0]
        mask = np.zeros(n, dtype=bool)
        k = n if self.k == "all" else min(int(self.k), n)
        mask[rank_scores(self.scores_)[:k]] = True
        return mask

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        tags.input_tags.sparse = False  # fisher_scores works on dense arrays
        return tags
