"""Streaming protocol around any fitted window classifier (SVM, kNN, force threshold, ...).

:class:`~handover_gym.detectors.streaming.StreamingDetector` runs the WPT-RVM model through
its compiled feature plan. :class:`WindowStreamingDetector` runs *any* fitted scikit-learn
classifier or pipeline whose input rows are those of
:func:`~handover_gym.detectors.features.windows_to_channels` (channels concatenated along a
row: ``[F(0..n-1), T(0..n-1)]``, or the six signed axes with ``per_axis=True``), e.g.
:func:`~handover_gym.detectors.baselines.make_svm_detector` (``probability=True``),
:func:`~handover_gym.detectors.baselines.make_knn_detector`,
:class:`~handover_gym.detectors.baselines.ForceThresholdDetector` or a fitted
:func:`~handover_gym.detectors.pipeline.make_paper_detector`, with the same protocol
(``docs/interfaces.md``): ``reset()``, ``push(samples, t0, dt)`` -> decisions,
``probabilities``, ``classes_``, ``rate_hz``, :meth:`~WindowStreamingDetector.fresh`.

* The last ``n_samples`` samples are kept in the shared ring buffer
  (:class:`~handover_gym.detectors.ring.DecisionRing`); once it is full (``warmup="wait"``)
  a decision is taken every ``sample_rate_hz / rate_hz`` samples, on the window ending at that
  sample, with the estimator's ``predict_proba`` (all decisions inside one ``push`` in one
  call).
* Probabilities are reported in :data:`~handover_gym.detectors.DETECTOR_CLASSES` order
  (collision, grasp, noise); a class the estimator does not know gets 0, and an estimator
  without ``predict_proba`` gives the one-hot vector of its ``predict``.
* The estimator is shared, read-only, between :meth:`~WindowStreamingDetector.fresh` and deep
  copies (an env keeps a deep copy of the detector it is given); the buffers never are.

The plain pipeline costs more per decision than the compiled WPT-RVM plan (the whole feature
union of one window per decision); that is the price of accepting any estimator.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted

from . import DETECTOR_CLASSES
from .features import force_torque_signals
from .ring import DecisionRing, decision_hop
from .streaming import BufferedDetector

__all__ = ["WindowStreamingDetector"]

_Float = NDArray[np.float64]


class WindowStreamingDetector(BufferedDetector):
    """Ring buffer + decisions of any fitted window classifier at a fixed rate.

    Parameters
    ----------
    estimator : fitted classifier or pipeline
        Takes rows of :func:`~handover_gym.detectors.features.windows_to_channels`
        (``n_channels * n_samples`` values) and has ``classes_`` within
        :data:`~handover_gym.detectors.DETECTOR_CLASSES`; ``predict_proba`` is used when it
        has one, else ``predict``. Shared, never modified.
    n_samples : int, default 1024
        Window length (samples).
    rate_hz : float, default 50.0
        Decisions per second; ``sample_rate_hz / rate_hz`` must be an integer (the hop).
    sample_rate_hz : float, default 1000.0
        Wrench sample rate (Hz); ``push`` checks that ``dt`` matches it.
    per_axis : bool, default False
        Six signed per-axis channels instead of F = |Fx + Fy + Fz| (N) and
        T = |Tx + Ty + Tz| (N·m).
    warmup : {"wait", "pad"}, default "wait"
        ``"wait"``: no decision before a whole window has arrived; ``"pad"``: the buffer starts
        filled with the first sample after :meth:`reset` and decisions start at the first
        decision instant (as in :class:`~handover_gym.detectors.streaming.StreamingDetector`).

    Attributes
    ----------
    estimator : classifier
    classes_ : tuple of str
        Always ``DETECTOR_CLASSES``, the order of the probabilities.
    estimator_classes : tuple of str
        The estimator's own classes.
    n_channels : int
        2 (F, T) or 6 (``per_axis``).
    hop : int
        Samples between decisions.
    rate_hz, sample_rate_hz, n_samples, per_axis, warmup
        As given.

    Examples
    --------
    A force-threshold rule on synthetic windows, fed 1.2 s of an unloaded sensor in the env's
    20-sample periods (1 kHz, decisions at 50 Hz once 1024 samples are in):

    >>> from handover_gym.detectors.baselines import ForceThresholdDetector
    >>> from handover_gym.detectors.dataset import synthetic_windows
    >>> from handover_gym.detectors.features import windows_to_channels
    >>> w, y = synthetic_windows(10, rng=0)
    >>> det = WindowStreamingDetector(ForceThresholdDetector().fit(windows_to_channels(w), y))
    >>> decisions = []
    >>> for i in range(0, 1200, 20):
    ...     decisions += det.push(np.zeros((20, 6)), t0=i * 0.001, dt=0.001)
    >>> [round(t, 3) for t, _ in decisions][:3], det.classes_
    ([1.039, 1.059, 1.079], ('collision', 'grasp', 'noise'))
    >>> det.fresh().sample_count, det.fresh().estimator is det.estimator
    (0, True)
    """

    def __init__(
        self,
        estimator: Any,
        *,
        n_samples: int = 1024,
        rate_hz: float = 50.0,
        sample_rate_hz: float = 1000.0,
        per_axis: bool = False,
        warmup: Literal["wait", "pad"] = "wait",
    ) -> None:
        if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer):
            raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
        if n_samples < 1:
            raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
        fs = float(sample_rate_hz)
        if not (math.isfinite(fs) and fs > 0):
            raise ValueError(f"sample_rate_hz must be a positive number, got {sample_rate_hz!r}")
        hop = decision_hop(fs, rate_hz)
        if warmup not in ("wait", "pad"):
            raise ValueError(f"warmup must be 'wait' or 'pad', got {warmup!r}")
        self.n_samples = int(n_samples)
        self.rate_hz = float(rate_hz)
        self.sample_rate_hz = fs
        self.hop = hop
        self.per_axis = bool(per_axis)
        self.warmup = warmup
        self.n_channels = 6 if self.per_axis else 2
        self.classes_: tuple[str, ...] = DETECTOR_CLASSES
        self.estimator = estimator
        self.estimator_classes, self._columns = _class_columns(estimator)
        n_in = getattr(estimator, "n_features_in_", None)
        if n_in is not None and int(n_in) != self.n_channels * self.n_samples:
            raise ValueError(
                f"the estimator takes rows of {int(n_in)} values, but windows of "
                f"{self.n_samples} samples x {self.n_channels} channels give "
                f"{self.n_channels * self.n_samples} (check n_samples and per_axis)"
            )
        self._proba = hasattr(estimator, "predict_proba")
        if not self._proba and not hasattr(estimator, "predict"):
            raise TypeError(
                f"estimator must have predict_proba or predict; got {type(estimator).__name__}"
            )
        self.reset()

    def fresh(self) -> WindowStreamingDetector:
        """A new detector with this one's estimator and settings, and empty buffers.

        Returns
        -------
        WindowStreamingDetector
            Shares only the (read-only) estimator; stepping it never affects ``self``.
        """
        return WindowStreamingDetector(
            self.estimator,
            n_samples=self.n_samples,
            rate_hz=self.rate_hz,
            sample_rate_hz=self.sample_rate_hz,
            per_axis=self.per_axis,
            warmup=self.warmup,
        )

    # -- protocol ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all samples (start of an episode)."""
        self._ring = DecisionRing(self.n_channels, self.n_samples, self.hop, self.warmup)
        self._probabilities = np.zeros(len(self.classes_))

    def push(self, samples: ArrayLike, t0: float, dt: float) -> list[tuple[float, _Float]]:
        """Feed compensated wrench samples; return the decisions taken inside them.

        Parameters
        ----------
        samples : array_like, shape (n, 6)
            Fx, Fy, Fz (N), Tx, Ty, Tz (N·m), oldest first.
        t0 : float
            Time of the first sample (s).
        dt : float
            Sample spacing (s); must be 1 / ``sample_rate_hz``.

        Returns
        -------
        list of (float, ndarray)
            (time of the window's last sample in s, probabilities in ``classes_`` order) for
            every decision, oldest first.
        """
        if not math.isclose(float(dt) * self.sample_rate_hz, 1.0, rel_tol=1e-6):
            raise ValueError(f"dt={dt!r} s does not match the sample rate {self.sample_rate_hz} Hz")
        arr = np.asarray(samples, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 6:
            raise ValueError(f"expected samples of shape (n, 6), got {arr.shape}")
        if arr.shape[0] == 0:
            return []
        if not np.isfinite(arr).all():
            raise ValueError("wrench contains NaN or inf samples")
        sig = force_torque_signals(arr, per_axis=self.per_axis)  # (n_channels, n)
        rows: list[_Float] = []
        times: list[float] = []
        for end, window in self._ring.feed(sig):
            rows.append(window.flatten())  # a copy
            times.append(float(t0 + end * dt))
        if not rows:
            return []
        proba = self.decide_rows(np.stack(rows))
        self._probabilities = proba[-1].copy()
        return [(t, p) for t, p in zip(times, proba, strict=True)]

    # -- windows without buffering ----------------------------------------------------------
    def decide_rows(self, X: ArrayLike) -> _Float:
        """Probabilities in ``classes_`` order for estimator input rows; no buffer is touched.

        Parameters
        ----------
        X : array_like, shape (n_windows, n_channels * n_samples)
            Rows of :func:`~handover_gym.detectors.features.windows_to_channels`.

        Returns
        -------
        ndarray, shape (n_windows, 3)
        """
        Xv = np.asarray(X, dtype=np.float64)
        if Xv.ndim != 2 or Xv.shape[1] != self.n_channels * self.n_samples:
            raise ValueError(
                f"expected rows of shape (n_windows, {self.n_channels * self.n_samples}), "
                f"got {Xv.shape}"
            )
        out = np.zeros((Xv.shape[0], len(self.classes_)))
        if self._proba:
            p = np.asarray(self.estimator.predict_proba(Xv), dtype=np.float64)
            out[:, self._columns] = p
        else:
            labels = [str(v) for v in np.asarray(self.estimator.predict(Xv)).reshape(-1)]
            out[np.arange(Xv.shape[0]), [self.classes_.index(v) for v in labels]] = 1.0
        return out


def _class_columns(estimator: Any) -> tuple[tuple[str, ...], NDArray[np.intp]]:
    """The fitted estimator's classes and their columns in ``DETECTOR_CLASSES`` order."""
    try:
        check_is_fitted(estimator)
    except NotFittedError as err:
        raise NotFittedError(
            f"WindowStreamingDetector needs a fitted estimator; {type(estimator).__name__} is "
            "not fitted (call fit first)"
        ) from err
    except TypeError as err:  # not an estimator at all
        raise TypeError(f"estimator must be a fitted scikit-learn classifier: {err}") from err
    classes = getattr(estimator, "classes_", None)
    if classes is None:
        raise TypeError(f"estimator {type(estimator).__name__} has no classes_ (a classifier?)")
    names = tuple(str(c) for c in np.asarray(classes).reshape(-1))
    unknown = [c for c in names if c not in DETECTOR_CLASSES]
    if unknown or len(set(names)) != len(names):
        raise ValueError(
            f"estimator classes {names} must be distinct names among {DETECTOR_CLASSES}; "
            f"unknown: {unknown}"
        )
    return names, np.array([DETECTOR_CLASSES.index(c) for c in names], dtype=np.intp)
