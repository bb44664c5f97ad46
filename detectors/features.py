"""Wavelet-packet features of force/torque windows (the LAAS hand-over detector).

Flat, pure functions over one window (1-D array), PyWavelets underneath. The LAAS paper
(robot-to-human hand-over with the instrumented Bidule object) classifies 1024-sample windows
of the force and torque signals F = |Fx + Fy + Fz| and T = |Tx + Ty + Tz| with

* the relative energies of all wavelet-packet nodes of levels 1..6 (``db4``), level 0 left out
  because it is always 1: E_b = e_b / e_0 with e = sum x(k)**2 (126 values per signal);
* the first (lowest-frequency) node of one level, level 5 (32 values per 1024-sample signal),
  scaled to [0, 1].

Both groups are blind to amplitude (a 0.3 N wiggle and a 5 N load transfer can look alike), so
an optional third group, the *level features* (:func:`level_features`, ours, not the paper's),
adds :data:`N_LEVEL_FEATURES` amplitude values per signal: the range and the change of the
low subband expressed as a local mean in signal units, and the window's standard deviation.

The packet transform uses ``mode="periodization"``: with a window length divisible by
``2**maxlevel`` every level halves the sizes exactly and, the wavelet being orthogonal, the
energy is preserved (the energies of one level sum to e_0). Other lengths follow PyWavelets'
periodization rule (odd lengths are extended by one sample) and lose the exact energy balance.

The transform is linear in the window, which :mod:`handover_gym.detectors.streaming` uses to
compute only the selected features with precomputed matrices.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pywt
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "LEVEL_FEATURE_NAMES",
    "N_LEVEL_FEATURES",
    "effective_maxlevel",
    "force_torque_signals",
    "level_features",
    "level_interior",
    "low_subband",
    "node_paths",
    "relative_energy",
    "scale_unit",
    "windows_to_channels",
    "wpt_levels",
]

Order = Literal["natural", "freq"]

#: Level features per signal (:func:`level_features`): range, change, standard deviation.
N_LEVEL_FEATURES = 3
#: Their names, in output order.
LEVEL_FEATURE_NAMES: tuple[str, ...] = ("range", "change", "std")


def _wavelet(wavelet: str | pywt.Wavelet) -> pywt.Wavelet:
    if isinstance(wavelet, pywt.Wavelet):
        if not wavelet.orthogonal:
            raise ValueError(f"wavelet {wavelet.name!r} is not orthogonal")
        return wavelet
    if not isinstance(wavelet, str) or wavelet not in pywt.wavelist(kind="discrete"):
        raise ValueError(
            f"unknown wavelet {wavelet!r}; use a discrete wavelet name from "
            "pywt.wavelist(kind='discrete'), e.g. 'db4'"
        )
    w = pywt.Wavelet(wavelet)
    if not w.orthogonal:
        raise ValueError(f"wavelet {wavelet!r} is not orthogonal (energy would not be preserved)")
    return w


def _window(x: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"expected a 1-D window, got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("window contains NaN or inf samples")
    return arr


def effective_maxlevel(
    n_samples: int, wavelet: str | pywt.Wavelet = "db4", maxlevel: int = 6
) -> int:
    """Deepest usable packet level for a window: ``maxlevel`` capped by its length.

    Parameters
    ----------
    n_samples : int
        Window length.
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.
    maxlevel : int, default 6
        Requested depth (>= 1).

    Returns
    -------
    int
        ``min(maxlevel, pywt.dwt_max_level(n_samples, filter_length))``.

    Raises
    ------
    ValueError
        If ``maxlevel < 1`` or the window is too short for even one level.

    Examples
    --------
    >>> effective_maxlevel(1024), effective_maxlevel(32), effective_maxlevel(16)
    (6, 2, 1)
    """
    w = _wavelet(wavelet)
    if isinstance(maxlevel, bool) or not isinstance(maxlevel, int | np.integer) or maxlevel < 1:
        raise ValueError(f"maxlevel must be an integer >= 1, got {maxlevel!r}")
    cap = pywt.dwt_max_level(int(n_samples), w.dec_len)
    if cap < 1:
        raise ValueError(
            f"a window of {n_samples} sample(s) is too short for wavelet {w.name!r} "
            f"(filter length {w.dec_len}); {n_samples} feature(s) per channel"
        )
    return int(min(int(maxlevel), cap))


def _gray_permutation(level: int) -> NDArray[np.intp]:
    """Natural-order index of each node in frequency order (PyWavelets' ``order="freq"``)."""
    i = np.arange(2**level)
    return np.asarray(i ^ (i >> 1), dtype=np.intp)


def _wpt_batch(
    x: NDArray[np.float64], wavelet: pywt.Wavelet, maxlevel: int
) -> list[NDArray[np.float64]]:
    """Packet levels of windows stacked along the first axes: x (..., n) -> [(..., 2**j, m_j)]."""
    levels: list[NDArray[np.float64]] = []
    cur = x[..., np.newaxis, :]
    for _ in range(maxlevel):
        a, d = pywt.dwt(cur, wavelet, mode="periodization", axis=-1)
        # natural order: node k has children 2k (approximation) and 2k + 1 (detail)
        cur = np.stack([a, d], axis=-2).reshape(*a.shape[:-2], 2 * a.shape[-2], a.shape[-1])
        levels.append(cur)
    return levels


def wpt_levels(
    x: ArrayLike,
    wavelet: str | pywt.Wavelet = "db4",
    maxlevel: int = 6,
    order: Order = "natural",
) -> list[NDArray[np.float64]]:
    """Wavelet packet tree of one window, level by level.

    Parameters
    ----------
    x : array_like, shape (n,)
        The window (finite samples).
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.
    maxlevel : int, default 6
        Deepest level, capped by the window length (:func:`effective_maxlevel`).
    order : {"natural", "freq"}, default "natural"
        Node order inside a level: PyWavelets' natural (path) order or frequency order. The
        first node (all approximations) is the lowest-frequency one in both.

    Returns
    -------
    list of ndarray
        Element ``j - 1`` has shape ``(2**j, n / 2**j)`` (``mode="periodization"``): the
        coefficients of the nodes of level ``j``, one node per row.

    Raises
    ------
    ValueError
        For a non-1-D window, NaN or inf samples, an unknown or non-orthogonal wavelet, a window
        too short for one level, or an unknown order.

    Examples
    --------
    >>> x = np.sin(np.linspace(0, 20, 64))
    >>> levels = wpt_levels(x, "db4", maxlevel=3)
    >>> [lv.shape for lv in levels]
    [(2, 32), (4, 16), (8, 8)]
    >>> bool(np.isclose((levels[2] ** 2).sum(), (x ** 2).sum()))  # energy preserved
    True
    """
    arr = _window(x)
    w = _wavelet(wavelet)
    if order not in ("natural", "freq"):
        raise ValueError(f"order must be 'natural' or 'freq', got {order!r}")
    level = effective_maxlevel(arr.size, w, maxlevel)
    levels = _wpt_batch(arr, w, level)
    if order == "freq":
        levels = [lv[_gray_permutation(j)] for j, lv in enumerate(levels, start=1)]
    return levels


def node_paths(maxlevel: int, order: Order = "natural") -> list[str]:
    """PyWavelets node paths ('a'/'d' strings) in the order of :func:`relative_energy`.

    Parameters
    ----------
    maxlevel : int
        Deepest level.
    order : {"natural", "freq"}, default "natural"
        Node order inside a level.

    Returns
    -------
    list of str
        ``2 + 4 + ... + 2**maxlevel`` paths, level 1 first.

    Examples
    --------
    >>> node_paths(2)
    ['a', 'd', 'aa', 'ad', 'da', 'dd']
    >>> node_paths(2, order="freq")[2:]
    ['aa', 'ad', 'dd', 'da']
    """
    paths: list[str] = []
    for j in range(1, maxlevel + 1):
        level = ["".join("ad"[(k >> (j - 1 - b)) & 1] for b in range(j)) for k in range(2**j)]
        if order == "freq":
            level = [level[i] for i in _gray_permutation(j)]
        paths += level
    return paths


def _relative(energies: NDArray[np.float64], e0: NDArray[np.float64]) -> NDArray[np.float64]:
    """e_b / e_0 with 0 where e_0 == 0 (an all-zero window), without a warning."""
    out = np.zeros(np.broadcast_shapes(energies.shape, e0.shape))
    np.divide(energies, e0, out=out, where=e0 > 0)
    return out


def relative_energy(
    x: ArrayLike,
    wavelet: str | pywt.Wavelet = "db4",
    maxlevel: int = 6,
    order: Order = "natural",
) -> NDArray[np.float64]:
    """Relative energies E_b = e_b / e_0 of all packet nodes of levels 1..maxlevel.

    Parameters
    ----------
    x : array_like, shape (n,)
        The window.
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.
    maxlevel : int, default 6
        Deepest level, capped by the window length.
    order : {"natural", "freq"}, default "natural"
        Node order inside a level (see :func:`node_paths`).

    Returns
    -------
    ndarray, shape (2**(maxlevel + 1) - 2,)
        Level 1 first (126 values for a 1024-sample window and level 6), e = sum of squared
        coefficients, e_0 = sum x**2. An all-zero window gives all zeros.

    Examples
    --------
    >>> x = np.cos(np.arange(256) * 0.05)
    >>> E = relative_energy(x, maxlevel=4)
    >>> E.shape
    (30,)
    >>> bool(np.isclose(E[:2].sum(), 1.0)), bool(E[0] > 0.99)  # a slow signal: all in 'a'
    (True, True)
    >>> relative_energy(np.zeros(64), maxlevel=3).max()
    np.float64(0.0)
    """
    levels = wpt_levels(x, wavelet, maxlevel, order)
    e0 = np.asarray(np.sum(np.square(np.asarray(x, dtype=np.float64))))
    energies = np.concatenate([np.sum(lv * lv, axis=-1) for lv in levels])
    return _relative(energies, e0)


def scale_unit(c: ArrayLike) -> NDArray[np.float64]:
    """Min-max scale a vector to [0, 1]; a constant vector (an all-zero window) gives zeros.

    Parameters
    ----------
    c : array_like, shape (m,) or (..., m)
        Values, scaled along the last axis.

    Returns
    -------
    ndarray
        ``(c - min) / (max - min)``, or 0 where ``max == min``.

    Examples
    --------
    >>> scale_unit([2.0, 4.0, 3.0])
    array([0. , 1. , 0.5])
    >>> scale_unit([5.0, 5.0])
    array([0., 0.])
    """
    arr = np.asarray(c, dtype=np.float64)
    lo = arr.min(axis=-1, keepdims=True)
    span = arr.max(axis=-1, keepdims=True) - lo
    out = np.zeros(arr.shape)
    np.divide(arr - lo, span, out=out, where=span > 0)
    return out


def low_subband(
    x: ArrayLike,
    level: int = 5,
    wavelet: str | pywt.Wavelet = "db4",
    scale: bool = True,
) -> NDArray[np.float64]:
    """First (lowest-frequency) packet node of one level, scaled to [0, 1].

    Parameters
    ----------
    x : array_like, shape (n,)
        The window.
    level : int, default 5
        Packet level (capped by the window length like ``maxlevel``); the node is the
        approximation of that level, 32 values for a 1024-sample window at level 5.
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.
    scale : bool, default True
        Min-max scale the coefficients of this window to [0, 1] (:func:`scale_unit`); a constant
        node (e.g. an all-zero window) gives zeros.

    Returns
    -------
    ndarray, shape (n / 2**level,)

    Examples
    --------
    >>> x = np.r_[np.zeros(128), np.ones(128)]  # a load step
    >>> s = low_subband(x, level=5)
    >>> s.shape, float(s.min()), float(s.max())
    ((8,), 0.0, 1.0)
    >>> low_subband(np.zeros(256), level=5)
    array([0., 0., 0., 0., 0., 0., 0., 0.])
    """
    node = wpt_levels(x, wavelet, level)[-1][0]
    return scale_unit(node) if scale else node


def _approx_support(wavelet: pywt.Wavelet) -> tuple[int, int]:
    """(offset, taps) of one periodized ``pywt.dwt`` approximation step away from the ends.

    Coefficient ``i`` of the approximation of an even-length signal ``x`` is a fixed filter
    applied to ``x[2 i + offset + t]``, ``t < taps`` (indices modulo the length): measured on
    impulses of a signal long enough for the middle coefficients not to wrap.
    """
    length = 8 * wavelet.dec_len
    a = pywt.dwt(np.eye(length), wavelet, mode="periodization", axis=-1)[0]  # (input, coef)
    i = length // 4
    support = np.flatnonzero(a[:, i])
    return int(support[0]) - 2 * i, int(support[-1] - support[0]) + 1


def level_interior(
    n_samples: int, wavelet: str | pywt.Wavelet = "db4", level: int = 5
) -> tuple[int, int]:
    """Coefficients ``[start, stop)`` of the level-``level`` low subband free of boundary effects.

    :func:`wpt_levels` uses ``mode="periodization"``: the window is treated as one period of a
    periodic signal, so coefficients near either end mix the window's last samples with its
    first ones (and an odd length is extended by repeating its last sample). A coefficient is
    *interior* when, at every level of the approximation cascade, the filter reads only genuine
    samples without wrapping: it then equals the coefficient of the same signal on an infinite
    line. For ``db4`` (8 taps; coefficient ``i`` of a step reads inputs ``2i - 3 .. 2i + 4``)
    and a 1024-sample window this drops 2 coefficients at the start and 2 at the end of level 1,
    and 3 at each end from level 2 on (level 5: coefficients 3..28 of 32 are kept).

    Parameters
    ----------
    n_samples : int
        Window length.
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.
    level : int, default 5
        Level of the approximation (the first packet node of that level), >= 1.

    Returns
    -------
    (int, int)
        ``start`` and ``stop`` indices into that node's coefficients.

    Raises
    ------
    ValueError
        If ``level < 1`` or no coefficient is free of boundary effects (a window too short for
        the wavelet at that level).

    Examples
    --------
    >>> level_interior(1024, "db4", 5), level_interior(1024, "db4", 1)
    ((3, 29), (2, 510))
    >>> level_interior(7, "haar", 2)  # odd length: the last coefficient reads the extension
    (0, 1)
    """
    w = _wavelet(wavelet)
    if isinstance(level, bool) or not isinstance(level, int | np.integer) or level < 1:
        raise ValueError(f"level must be an integer >= 1, got {level!r}")
    offset, taps = _approx_support(w)
    length, start, stop = int(n_samples), 0, int(n_samples)
    for _ in range(int(level)):
        # coefficient i reads inputs 2i + offset .. 2i + offset + taps - 1 of the previous level
        start = max(0, -((offset - start) // 2))  # ceil((start - offset) / 2)
        stop = (stop - offset - taps) // 2 + 1
        length = (length + 1) // 2  # pywt's periodization output length, ceil(length / 2)
        stop = min(stop, length)
        if stop <= start:
            raise ValueError(
                f"a window of {n_samples} sample(s) has no level-{level} low-subband coefficient "
                f"free of boundary effects with wavelet {w.name!r}; use a longer window, a "
                "lower subband level or a shorter wavelet"
            )
    return start, stop


def _level_block(
    windows: NDArray[np.float64], approx: NDArray[np.float64], level: int, interior: tuple[int, int]
) -> NDArray[np.float64]:
    """Level features of stacked windows (..., n) from their level-``level`` approximations."""
    s = approx[..., interior[0] : interior[1]] * 2.0 ** (-level / 2)  # local mean, signal units
    out = np.empty((*windows.shape[:-1], N_LEVEL_FEATURES))
    out[..., 0] = np.log1p(s.max(axis=-1) - s.min(axis=-1))
    out[..., 1] = np.arcsinh(s[..., -1] - s[..., 0])
    out[..., 2] = np.log1p(windows.std(axis=-1))
    return out


def level_features(
    x: ArrayLike, level: int = 5, wavelet: str | pywt.Wavelet = "db4"
) -> NDArray[np.float64]:
    """Amplitude ("level") features of one window, in signal units: range, change, spread.

    S is the window's low subband at ``level`` divided by ``2**(level / 2)``: with an
    orthogonal wavelet the approximation filter sums to ``2**(level / 2)``, so S is a local
    weighted mean of the signal (weights summing to 1, some negative), in its unit (N for F,
    N·m for T), one value per ``2**level`` samples. Only the interior coefficients
    (:func:`level_interior`) are used, so the periodization's wrap-around (the window's end
    mixed with its start) never fakes a change.

    Parameters
    ----------
    x : array_like, shape (n,)
        The window (finite samples).
    level : int, default 5
        Level of the low subband (capped by the window length like :func:`low_subband`).
    wavelet : str or pywt.Wavelet, default "db4"
        Orthogonal discrete wavelet.

    Returns
    -------
    ndarray, shape (N_LEVEL_FEATURES,) = (3,)
        ``log1p(max(S) - min(S))`` (log1p of a range in signal units),
        ``asinh(S[-1] - S[0])`` (signed change of the local mean from the first to the last
        interior coefficient, asinh of signal units: about linear below 1, logarithmic above)
        and ``log1p(std(x))`` (log1p of the window's standard deviation, signal units).

    Raises
    ------
    ValueError
        As :func:`wpt_levels`, or a window without interior coefficients
        (:func:`level_interior`).

    Examples
    --------
    A 5 N load step in the middle of a 1024-sample window, and a 0.3 N sine wiggle:

    >>> step = np.r_[np.zeros(512), np.full(512, 5.0)]
    >>> r, c, sd = level_features(step)
    >>> round(float(np.expm1(r)), 2), round(float(np.sinh(c)), 2), round(float(np.expm1(sd)), 2)
    (5.74, 5.0, 2.5)
    >>> r, c, sd = level_features(0.3 * np.sin(np.arange(1024) / 20))
    >>> round(float(np.expm1(r)), 2), round(float(np.expm1(sd)), 2)
    (0.58, 0.21)
    >>> level_features(np.full(1024, 7.0))  # a steady load: no range, no change, no spread
    array([0., 0., 0.])

    The range of the step is 5.74 N, not 5 N: the ``db4`` approximation filter has negative
    taps and overshoots a step by about 15 % on each side.
    """
    arr = _window(x)
    w = _wavelet(wavelet)
    lev = effective_maxlevel(arr.size, w, level)
    interior = level_interior(arr.size, w, lev)
    approx = _wpt_batch(arr, w, lev)[-1][0]
    return _level_block(arr, approx, lev, interior)


def force_torque_signals(wrench: ArrayLike, per_axis: bool = False) -> NDArray[np.float64]:
    """The paper's signals F = |Fx + Fy + Fz| and T = |Tx + Ty + Tz| from a wrench stream.

    Parameters
    ----------
    wrench : array_like, shape (n, 6)
        Compensated wrench samples (Fx, Fy, Fz in N, Tx, Ty, Tz in N·m), or a stack of windows
        of shape (..., n, 6).
    per_axis : bool, default False
        Return the six signed per-axis channels instead of F and T.

    Returns
    -------
    ndarray, shape (2, n) or (6, n) (or (..., 2, n) / (..., 6, n) for stacked windows)
        Channels first.

    Raises
    ------
    ValueError
        If the last axis is not of size 6 or the samples are not finite.

    Examples
    --------
    >>> w = np.array([[1.0, 2.0, -4.0, 0.1, 0.2, 0.3]])
    >>> force_torque_signals(w).round(6)
    array([[1. ],
           [0.6]])
    >>> force_torque_signals(w, per_axis=True).shape
    (6, 1)
    """
    arr = np.asarray(wrench, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != 6:
        raise ValueError(f"expected wrench samples of shape (n, 6), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("wrench contains NaN or inf samples")
    if per_axis:
        return np.ascontiguousarray(np.swapaxes(arr, -1, -2))
    f = np.abs(arr[..., 0:3].sum(axis=-1))
    t = np.abs(arr[..., 3:6].sum(axis=-1))
    return np.stack([f, t], axis=-2)


def windows_to_channels(windows: ArrayLike, per_axis: bool = False) -> NDArray[np.float64]:
    """Wrench windows (n_windows, n_samples, 6) -> 2-D estimator input.

    Parameters
    ----------
    windows : array_like, shape (n_windows, n_samples, 6)
        Compensated wrench windows.
    per_axis : bool, default False
        Six per-axis channels instead of F and T.

    Returns
    -------
    ndarray, shape (n_windows, n_channels * n_samples)
        Channels concatenated along a row: ``[F(0..n-1), T(0..n-1)]``, the layout that
        :class:`~handover_gym.detectors.transformers.WPTFeatures` expects.

    Examples
    --------
    >>> windows_to_channels(np.ones((3, 8, 6))).shape
    (3, 16)
    """
    arr = np.asarray(windows, dtype=np.float64)
    if arr.ndim != 3:
        raise ValueError(f"expected windows of shape (n_windows, n_samples, 6), got {arr.shape}")
    sig = force_torque_signals(arr, per_axis=per_axis)
    return sig.reshape(arr.shape[0], -1)
