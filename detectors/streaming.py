"""The streaming detector: the compiled WPT-RVM decisions behind the shared ring buffer.

:class:`StreamingDetector` implements the streaming protocol of ``docs/interfaces.md`` (used by
HandOver-v0): it is fed the env's compensated wrench samples, keeps the last window
(1024 samples at 1 kHz by default) per signal and decides at a fixed rate (default 50 Hz, any
divisor of the sample rate). It is three layers:

* the model, an immutable :class:`~handover_gym.detectors.spec.DetectorSpec`;
* its compiled decision function, an immutable
  :class:`~handover_gym.detectors.wavelet_plan.DetectorPlan` (only the selected features;
  see :mod:`~handover_gym.detectors.wavelet_plan`);
* the mutable part, owned by each detector object alone: the ring buffer and decision clock
  (:class:`~handover_gym.detectors.ring.DecisionRing`, shared with
  :class:`~handover_gym.detectors.window_stream.WindowStreamingDetector`) and the latest
  probabilities.

Spec and plan may be shared (:func:`~handover_gym.detectors.model_io.load_detector` caches them
per model file); the buffers never are. :meth:`StreamingDetector.fresh` gives a new detector
with the same spec and plan and empty buffers: an env handed a detector object keeps a fresh
copy, so two envs never share a buffer.

Before the first window is full (``warmup``):

* ``"wait"`` (default): no decision until a whole window has been received (``probabilities``
  stays 0 and ``push`` returns no decision for the first 1024 samples);
* ``"pad"``: the buffer starts filled with the first sample received after
  :meth:`StreamingDetector.reset`, as if that load had been held steadily for a whole window,
  and decisions are taken from the first decision instant on.

``"wait"`` is the default because the classifier only ever saw real windows: a padded window is
a step from the first sample to the current load, which the bundled model reads as a grasp (in
HandOver-v0 episodes "pad" gave false grasp decisions in the first second).
"""

from __future__ import annotations

import copy
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.pipeline import Pipeline

from .ring import DecisionRing, decision_hop
from .spec import DetectorSpec, spec_from_pipeline
from .wavelet_plan import DetectorPlan, compile_plan

__all__ = ["BufferedDetector", "DetectorSpec", "StreamingDetector", "spec_from_pipeline"]

_Float = NDArray[np.float64]
#: (6, 2) 0/1 matrix: wrench samples @ it = (Fx + Fy + Fz, Tx + Ty + Tz) in one product.
_FT_SUMS = np.repeat(np.eye(2), 3, axis=0)
_FT_SUMS.setflags(write=False)


class BufferedDetector:
    """What the streaming detectors share: a :class:`~handover_gym.detectors.ring.DecisionRing`
    and the latest probabilities; copies share the model, never the ring.

    A subclass sets ``_ring`` and ``_probabilities`` in its ``reset`` and implements
    :meth:`fresh` (a new detector with the same model and settings, an empty ring).
    """

    _ring: DecisionRing
    _probabilities: _Float

    def fresh(self) -> Any:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        """Copies share the model (immutable or read-only), never the buffers."""
        new = self.fresh()
        new._ring = self._ring.copy()
        new._probabilities = self._probabilities.copy()
        return new

    def __copy__(self) -> Any:
        return copy.deepcopy(self)

    @property
    def sample_count(self) -> int:
        """Samples received since the last ``reset`` (the decision clock)."""
        return self._ring.count

    @property
    def probabilities(self) -> _Float:
        """Latest decision's probabilities in ``classes_`` order (zeros before the first)."""
        return self._probabilities.copy()


class StreamingDetector(BufferedDetector):
    """Ring buffer + selected-feature WPT-RVM decisions at a fixed rate (protocol in interfaces.md).

    Parameters
    ----------
    spec : DetectorSpec
        The model (:func:`spec_from_pipeline` or
        :func:`~handover_gym.detectors.model_io.load_spec`).
    rate_hz : float, default 50.0
        Decisions per second; the sample rate divided by it must be an integer.
    warmup : {"wait", "pad"}, default "wait"
        Behaviour before a whole window has arrived (see the module docstring).
    method : {"auto", "cascade", "matrix"}, default "auto"
        How the selected features are computed (see
        :mod:`~handover_gym.detectors.wavelet_plan`).
    plan : DetectorPlan, optional
        A plan already compiled for ``spec`` and ``method`` (shared, never modified); compiled
        here when omitted.

    Attributes
    ----------
    spec : DetectorSpec
    plan : DetectorPlan
    classes_ : tuple of str
        Class names, the order of the probabilities.
    rate_hz : float
    hop : int
        Samples between decisions.
    sample_count : int
        Samples received since the last :meth:`reset`.

    Examples
    --------
    The bundled model, fed one second of an unloaded sensor in the env's 20-sample periods:

    >>> from handover_gym.detectors.model_io import load_detector
    >>> det = load_detector("wpt-rvm")
    >>> det.classes_, det.hop
    (('collision', 'grasp', 'noise'), 20)
    >>> decisions = []
    >>> for i in range(0, 1040, 20):
    ...     decisions += det.push(np.zeros((20, 6)), t0=i * 0.001, dt=0.001)
    >>> [(round(t, 3), p.shape) for t, p in decisions]  # the first full window, at 1.039 s
    [(1.039, (3,))]

    A fresh copy shares the model but not the buffer:

    >>> other = det.fresh()
    >>> other.plan is det.plan, other.sample_count, det.sample_count
    (True, 0, 1040)
    """

    def __init__(
        self,
        spec: DetectorSpec,
        rate_hz: float = 50.0,
        warmup: Literal["wait", "pad"] = "wait",
        method: Literal["auto", "cascade", "matrix"] = "auto",
        *,
        plan: DetectorPlan | None = None,
    ) -> None:
        if not isinstance(spec, DetectorSpec):
            raise TypeError(f"spec must be a DetectorSpec, got {type(spec).__name__}")
        spec.validate()
        hop = decision_hop(spec.sample_rate_hz, rate_hz)
        if warmup not in ("pad", "wait"):
            raise ValueError(f"warmup must be 'pad' or 'wait', got {warmup!r}")
        if plan is None:
            plan = compile_plan(spec, method)
        elif plan.spec is not spec or plan.method != method:
            raise ValueError("plan was compiled for another spec or method")
        self.method = method
        self.spec = spec
        self.plan = plan
        self.rate_hz = float(rate_hz)
        self.hop = hop
        self.warmup = warmup
        self.classes_: tuple[str, ...] = spec.classes
        self.reset()

    @classmethod
    def from_pipeline(cls, pipeline: Pipeline, **kwargs: Any) -> StreamingDetector:
        """Streaming detector of a fitted :func:`make_paper_detector` pipeline.

        ``kwargs`` go to the constructor (``rate_hz``, ``warmup``, ``method``).
        """
        return cls(spec_from_pipeline(pipeline), **kwargs)

    def fresh(self) -> StreamingDetector:
        """A new detector with this one's spec, plan and settings, and empty buffers.

        Returns
        -------
        StreamingDetector
            Of ``self``'s class; shares only the immutable spec and plan; stepping it never
            affects ``self``.
        """
        return type(self)(
            self.spec,
            rate_hz=self.rate_hz,
            warmup=self.warmup,
            method=self.method,
            plan=self.plan,
        )

    # -- protocol ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all samples (start of an episode)."""
        s = self.spec
        self._ring = DecisionRing(s.n_channels, s.n_samples, self.hop, self.warmup)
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
            Sample spacing (s); must match the model's sample rate.

        Returns
        -------
        list of (float, ndarray)
            (time of the window's last sample, probabilities) for every decision.
        """
        s = self.spec
        if not math.isclose(dt * s.sample_rate_hz, 1.0, rel_tol=1e-6):
            raise ValueError(f"dt={dt!r} s does not match the model's {s.sample_rate_hz} Hz")
        arr = np.asarray(samples, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 6:
            raise ValueError(f"expected samples of shape (n, 6), got {arr.shape}")
        total = arr.shape[0]
        if total == 0:
            return []
        if s.signals == "axes":
            sig = arr.T
        else:  # F = |Fx + Fy + Fz|, T = |Tx + Ty + Tz| (features.force_torque_signals)
            sig = np.abs(arr @ _FT_SUMS).T
        # NaN or inf anywhere in the samples makes the F/T sums NaN or inf (0 * inf is NaN)
        if not np.isfinite(sig).all():
            raise ValueError("wrench contains NaN or inf samples")
        out: list[tuple[float, _Float]] = []
        for end, window in self._ring.feed(sig):
            p = self.plan._probabilities(window)
            self._probabilities = p
            out.append((float(t0 + end * dt), p.copy()))
        return out

    # -- one window (no buffering) -----------------------------------------------------------
    def features(self, window: ArrayLike) -> _Float:
        """Unscaled classifier features of one window of signals (see
        :meth:`DetectorPlan.features <handover_gym.detectors.wavelet_plan.DetectorPlan.features>`).
        """
        return self.plan.features(window)

    def decide(self, window: ArrayLike) -> _Float:
        """Class probabilities for one window of signals, shape (n_channels, n_samples); the
        buffer is not touched."""
        return self.plan.probabilities(window)
