"""The immutable WPT-RVM model: :class:`DetectorSpec` (plain numbers and arrays) and its extraction.

A spec is what a model file holds (:mod:`handover_gym.detectors.model_io`): the window and
wavelet settings, the selected energies, the subband and level-feature settings, the feature
scaling and the RVM's relevance vectors and weights. It is frozen and its arrays are read-only,
so one spec can back any number of :class:`~handover_gym.detectors.streaming.StreamingDetector`
objects.
:func:`spec_from_pipeline` takes one out of a fitted
:func:`~handover_gym.detectors.pipeline.make_paper_detector` pipeline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.pipeline import FeatureUnion, Pipeline
from sklearn.preprocessing import MinMaxScaler, StandardScaler

from . import DETECTOR_CLASSES  # defined once, in the package
from .features import N_LEVEL_FEATURES, _wavelet, _wpt_batch, level_interior
from .rvm import RVMClassifier
from .transformers import FisherSelector, WPTFeatures

__all__ = [
    "DETECTOR_CLASSES",
    "MAX_N_SAMPLES",
    "DetectorSpec",
    "check_probability_vector",
    "spec_from_pipeline",
]


_Float = NDArray[np.float64]


#: Longest window (samples per signal) a spec may declare: the plan compiler builds
#: (n x n) operators, 8 MB at 1024 samples and 128 MB at this limit.
MAX_N_SAMPLES = 4096
#: Largest RBF ``gamma`` (1 / squared length, in scaled-feature units) a spec may hold. The
#: features are scaled to about [0, 1] (or z-scores) and the fitted models' gammas are about
#: 0.01-1; past this the kernel is 0 a hair away from each relevance vector, and gamma near
#: 1e308 overflows the kernel to NaN.
MAX_GAMMA = 1e6
#: Largest sample rate (Hz) a spec may declare (the wrist sensor runs at 1 kHz).
MAX_SAMPLE_RATE_HZ = 1e6
#: Largest magnitude of a scaler offset or relevance-vector entry (features are energies,
#: scaled subbands and logarithms of forces: at most a few thousand before scaling).
MAX_FEATURE_VALUE = 1e6
#: Range of a scaler's ``scale`` magnitude (a feature range or standard deviation).
MIN_SCALE, MAX_SCALE = 1e-12, 1e12
#: Largest magnitude of a kernel weight or bias (the bundled model's largest is about 120).
MAX_WEIGHT = 1e9
#: How far from 1 a probability vector's sum may be (:func:`check_probability_vector`).
PROBABILITY_SUM_TOLERANCE = 1e-6


def check_probability_vector(p: Any, n_classes: int, what: str = "detector output") -> _Float:
    """``p`` as a float array if it is a probability vector over ``n_classes`` classes.

    A probability vector has shape ``(n_classes,)``, finite non-negative entries and sums to 1
    within :data:`PROBABILITY_SUM_TOLERANCE`.

    Parameters
    ----------
    p : array_like
        Class probabilities (a detector's output).
    n_classes : int
        Number of classes.
    what : str
        Names ``p`` in the error message.

    Returns
    -------
    ndarray, shape (n_classes,)

    Raises
    ------
    ValueError
        Wrong shape, NaN or inf, a negative entry, or a sum away from 1; the message names
        ``what`` and the value.

    Examples
    --------
    >>> check_probability_vector([0.2, 0.3, 0.5], 3).tolist()
    [0.2, 0.3, 0.5]
    >>> check_probability_vector([float("nan"), 0.5, 0.5], 3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: detector output must be 3 finite, non-negative probabilities ... [nan, 0.5, 0.5]
    """
    try:
        arr = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    ok = (
        arr is not None
        and arr.shape == (n_classes,)
        and bool(np.all(np.isfinite(arr)))
        and bool(np.all(arr >= 0.0))
        and abs(float(arr.sum()) - 1.0) <= PROBABILITY_SUM_TOLERANCE
    )
    if not ok or arr is None:
        shown = arr.tolist() if arr is not None and arr.size <= 16 else p
        raise ValueError(
            f"{what} must be {n_classes} finite, non-negative probabilities summing to 1 "
            f"(within {PROBABILITY_SUM_TOLERANCE:g}), got {shown!r}"
        )
    return arr


_ARRAY_FIELDS: dict[str, Any] = {
    "energy_indices": np.intp,
    "scaler_offset": np.float64,
    "scaler_scale": np.float64,
    "relevance_vectors": np.float64,
    "coef": np.float64,
    "intercept": np.float64,
}


@dataclass(frozen=True, eq=False)
class DetectorSpec:
    """Everything a WPT-RVM decision needs, as plain numbers and arrays (the model file content).

    Attributes
    ----------
    n_samples : int
        Window length per signal.
    n_channels : int
        Signals per window.
    signals : {"FT", "axes"}
        ``"FT"``: F = |Fx+Fy+Fz|, T = |Tx+Ty+Tz|; ``"axes"``: the six signed wrench components.
    wavelet : str
    maxlevel : int
        Levels of the energy map (0 without energy features).
    energy_indices : ndarray of int
        Selected energies as indices into the ``n_channels * (2**(maxlevel+1) - 2)`` energy map
        (channel-major, levels 1..maxlevel, natural order), increasing.
    subband_level : int
        Level of the low subband (0 without subband features).
    scaler_offset, scaler_scale : ndarray, shape (n_features,)
        Feature scaling z = (x - offset) / scale.
    kernel : {"rbf", "linear"}
    gamma : float
    relevance_vectors : ndarray, shape (n_relevance, n_features)
    coef : ndarray, shape (n_problems, n_relevance)
    intercept : ndarray, shape (n_problems,)
    classes : tuple of str
    sample_rate_hz : float
    metadata : dict
        Free-form provenance (training data hash, versions...).
    n_level : int, default 0
        Level features per channel (0 or
        :data:`~handover_gym.detectors.features.N_LEVEL_FEATURES`), last in the feature vector:
        ``[selected energies, n_channels x subband, n_channels x n_level]``.
    level_subband_level : int, default 0
        Level of the low subband the level features read (0 without level features; the
        ``subband_level`` of the pipeline's ``level`` branch).
    """

    n_samples: int
    n_channels: int
    signals: str
    wavelet: str
    maxlevel: int
    energy_indices: NDArray[np.intp]
    subband_level: int
    scaler_offset: _Float
    scaler_scale: _Float
    kernel: str
    gamma: float
    relevance_vectors: _Float
    coef: _Float
    intercept: _Float
    classes: tuple[str, ...]
    sample_rate_hz: float = 1000.0
    metadata: dict[str, Any] = field(default_factory=dict)
    n_level: int = 0
    level_subband_level: int = 0

    def __post_init__(self) -> None:
        # private read-only copies: the spec never changes and never aliases a fitted estimator
        for name, dtype in _ARRAY_FIELDS.items():
            arr = np.array(getattr(self, name), dtype=dtype, copy=True)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "classes", tuple(str(c) for c in self.classes))
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n_nodes(self) -> int:
        """Energy-map nodes per channel."""
        return 2 ** (self.maxlevel + 1) - 2 if self.maxlevel > 0 else 0

    @cached_property
    def subband_length(self) -> int:
        """Low-subband values per channel (0 without the subband)."""
        if self.subband_level <= 0:
            return 0
        return int(
            _wpt_batch(np.zeros(self.n_samples), _wavelet(self.wavelet), self.subband_level)[
                -1
            ].shape[-1]
        )

    @property
    def n_features(self) -> int:
        """Classifier input size."""
        return int(
            self.energy_indices.size + self.n_channels * (self.subband_length + self.n_level)
        )

    def validate(self) -> None:
        """Check shapes and values; raise ``ValueError`` naming the first inconsistency.

        Sizes are checked first, so a hostile spec (a huge window, a deep level) is refused
        before anything is allocated for it.
        """
        self._validate_window()
        self._validate_features()
        self._validate_model()

    def _validate_window(self) -> None:
        """The window, the levels, the wavelet, the signals, the kernel."""
        if not (2 <= self.n_samples <= MAX_N_SAMPLES):
            raise ValueError(f"n_samples must be in [2, {MAX_N_SAMPLES}], got {self.n_samples!r}")
        if not (
            math.isfinite(self.sample_rate_hz) and 0 < self.sample_rate_hz <= MAX_SAMPLE_RATE_HZ
        ):
            raise ValueError(
                f"sample_rate_hz must be in (0, {MAX_SAMPLE_RATE_HZ:g}], "
                f"got {self.sample_rate_hz!r}"
            )
        max_level = int(math.log2(self.n_samples))
        for name in ("maxlevel", "subband_level", "n_level", "level_subband_level"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise ValueError(f"{name} must be an integer, got {value!r}")
        if self.n_level not in (0, N_LEVEL_FEATURES):
            raise ValueError(
                f"n_level must be 0 or {N_LEVEL_FEATURES} (level features per channel), "
                f"got {self.n_level!r}"
            )
        if (self.n_level == 0) != (self.level_subband_level == 0):
            raise ValueError(
                f"level_subband_level={self.level_subband_level!r} and n_level={self.n_level!r} "
                "disagree: both 0 (no level features) or both positive"
            )
        for name in ("maxlevel", "subband_level", "level_subband_level"):
            if not 0 <= getattr(self, name) <= max_level:
                raise ValueError(
                    f"{name} must be in [0, {max_level}] for {self.n_samples} samples, "
                    f"got {getattr(self, name)!r}"
                )
        _wavelet(self.wavelet)
        if self.signals not in ("FT", "axes"):
            raise ValueError(f"signals must be 'FT' or 'axes', got {self.signals!r}")
        expected_channels = 2 if self.signals == "FT" else 6
        if self.n_channels != expected_channels:
            raise ValueError(f"signals={self.signals!r} needs {expected_channels} channels")
        if self.kernel not in ("rbf", "linear"):
            raise ValueError(f"unknown kernel {self.kernel!r}")
        if not (math.isfinite(self.gamma) and 0 < self.gamma <= MAX_GAMMA):
            raise ValueError(f"gamma must be a number in (0, {MAX_GAMMA:g}], got {self.gamma!r}")
        if self.n_level:
            level_interior(self.n_samples, self.wavelet, self.level_subband_level)

    def _validate_features(self) -> None:
        """The selected energies and the scaler: one entry per feature."""
        if (
            self.maxlevel < 0
            or self.subband_level < 0
            or (self.maxlevel == 0) != (self.energy_indices.size == 0)
        ):
            raise ValueError("inconsistent maxlevel / energy_indices / subband_level")
        idx = self.energy_indices
        if idx.ndim != 1 or (
            idx.size and (idx.min() < 0 or idx.max() >= self.n_channels * self.n_nodes)
        ):
            raise ValueError("energy_indices out of range of the energy map")
        if idx.size and np.any(np.diff(idx) <= 0):
            raise ValueError("energy_indices must be strictly increasing")
        nf = self.n_features
        if nf == 0:
            raise ValueError("the model uses no features")
        for name in ("scaler_offset", "scaler_scale"):
            arr = getattr(self, name)
            if arr.shape != (nf,):
                raise ValueError(f"{name} has shape {arr.shape}, expected ({nf},)")
        if np.any(self.scaler_scale == 0):
            raise ValueError("scaler_scale contains zeros")

    def _validate_model(self) -> None:
        """The relevance vectors, classes and weights: shapes, finite, within bounds."""
        nf = self.n_features
        rv, coef, b = self.relevance_vectors, self.coef, self.intercept
        if rv.ndim != 2 or rv.shape[1] != nf:
            raise ValueError(f"relevance_vectors has shape {rv.shape}, expected (n, {nf})")
        n_problems = 1 if len(self.classes) == 2 else len(self.classes)
        if len(self.classes) < 2 or len(set(self.classes)) != len(self.classes):
            raise ValueError(f"classes must be >= 2 distinct names, got {self.classes!r}")
        if coef.shape != (n_problems, rv.shape[0]):
            raise ValueError(f"coef has shape {coef.shape}, expected ({n_problems}, {rv.shape[0]})")
        if b.shape != (n_problems,):
            raise ValueError(f"intercept has shape {b.shape}, expected ({n_problems},)")
        for name in ("scaler_offset", "scaler_scale", "relevance_vectors", "coef", "intercept"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} contains NaN or inf")
        bounds = {
            "scaler_offset": MAX_FEATURE_VALUE,
            "relevance_vectors": MAX_FEATURE_VALUE,
            "scaler_scale": MAX_SCALE,
            "coef": MAX_WEIGHT,
            "intercept": MAX_WEIGHT,
        }
        for name, bound in bounds.items():
            arr = np.abs(getattr(self, name))
            if arr.size and float(arr.max()) > bound:
                raise ValueError(f"{name} holds {float(arr.max()):g}, beyond +-{bound:g}")
        if float(np.abs(self.scaler_scale).min()) < MIN_SCALE:
            raise ValueError(
                f"scaler_scale holds {float(np.abs(self.scaler_scale).min()):g}, below the "
                f"smallest feature scale {MIN_SCALE:g}"
            )


def _affine(step: Any, n_features: int) -> tuple[_Float, _Float]:
    if step is None or step == "passthrough":
        return np.zeros(n_features), np.ones(n_features)
    if isinstance(step, StandardScaler):
        mean = step.mean_ if step.with_mean else np.zeros(n_features)
        scale = step.scale_ if step.with_std else np.ones(n_features)
        return np.asarray(mean, dtype=np.float64), np.asarray(scale, dtype=np.float64)
    if isinstance(step, MinMaxScaler):
        if step.clip:
            raise ValueError("MinMaxScaler(clip=True) is not supported by the streaming detector")
        s = np.asarray(step.scale_, dtype=np.float64)
        return -np.asarray(step.min_, dtype=np.float64) / s, 1.0 / s
    raise ValueError(f"unsupported scaling step {step!r}; use StandardScaler, MinMaxScaler or none")


def _pipeline_steps(pipeline: Any) -> tuple[dict[str, Any], Any, RVMClassifier]:
    """The feature union's branches by name, the scaler and the fitted RVM of a
    :func:`make_paper_detector` pipeline, its steps and branches checked by name."""
    if not isinstance(pipeline, Pipeline) or [n for n, _ in pipeline.steps] != [
        "features",
        "scale",
        "clf",
    ]:
        raise ValueError("expected a pipeline made by make_paper_detector (features, scale, clf)")
    union, scaler, clf = (s for _, s in pipeline.steps)
    if not isinstance(clf, RVMClassifier) or not hasattr(clf, "coef_"):
        raise ValueError("the pipeline's classifier must be a fitted RVMClassifier")
    if not isinstance(union, FeatureUnion):
        raise ValueError("the features step must be a FeatureUnion")
    parts = dict(union.transformer_list)
    if [n for n, _ in union.transformer_list] not in (
        ["energy", "subband"],
        ["energy", "subband", "level"],
    ):
        raise ValueError("the feature union must list 'energy', 'subband' (then 'level')")
    return parts, scaler, clf


def _energy_branch(energy: Any) -> tuple[int, NDArray[np.intp], WPTFeatures | None]:
    """The energy branch's deepest level, selected energy indices and WPT step (0, none and
    None when dropped)."""
    if energy == "drop":
        return 0, np.zeros(0, dtype=np.intp), None
    wpt, fisher = energy.named_steps["wpt"], energy.named_steps["fisher"]
    if not isinstance(wpt, WPTFeatures) or not isinstance(fisher, FisherSelector):
        raise ValueError("the energy branch must be WPTFeatures + FisherSelector")
    if wpt.use_subband or not wpt.use_energy:
        raise ValueError("the energy branch's WPTFeatures must output energies only")
    return wpt.maxlevel_, np.asarray(fisher.get_support(indices=True), dtype=np.intp), wpt


def _subband_branch(subband: Any, ref: WPTFeatures | None) -> tuple[int, WPTFeatures | None]:
    """The subband branch's level (0 when dropped) and the WPT step the next branch is
    checked against; ``ref`` is the energy branch's."""
    if subband == "drop":
        return 0, ref
    if not isinstance(subband, WPTFeatures) or subband.use_energy or not subband.use_subband:
        raise ValueError("the subband branch must be WPTFeatures(use_energy=False)")
    subband_level = subband.subband_level_
    if ref is not None and (ref.wavelet != subband.wavelet or ref.n_samples_ != subband.n_samples_):
        raise ValueError("energy and subband branches disagree on wavelet or window")
    return subband_level, subband


def _level_branch(level: Any, ref: WPTFeatures | None) -> tuple[int, int, WPTFeatures | None]:
    """The level branch's features per channel and level (0, 0 when dropped) and the last
    WPT step; ``ref`` is the previous branches' (checked to agree with this one)."""
    if level == "drop":
        return 0, 0, ref
    if (
        not isinstance(level, WPTFeatures)
        or level.use_energy
        or level.use_subband
        or not level.use_level
    ):
        raise ValueError("the level branch must be WPTFeatures(use_level=True) only")
    if ref is not None and (
        ref.wavelet != level.wavelet
        or ref.n_samples_ != level.n_samples_
        or ref.n_channels != level.n_channels
    ):
        raise ValueError("the level branch disagrees with the others on wavelet or window")
    return level.n_level_features_ // int(level.n_channels), level.subband_level_, level


def spec_from_pipeline(
    pipeline: Pipeline, signals: str = "FT", sample_rate_hz: float = 1000.0
) -> DetectorSpec:
    """Extract a :class:`DetectorSpec` from a fitted :func:`make_paper_detector` pipeline.

    Parameters
    ----------
    pipeline : sklearn.pipeline.Pipeline
        Fitted; steps ``features`` (FeatureUnion of ``energy`` = WPTFeatures + FisherSelector,
        ``subband`` = WPTFeatures and, optionally, ``level`` = WPTFeatures(use_level=True) only;
        any may be ``"drop"``; pipelines made before the ``level`` branch existed have two
        branches), ``scale``, ``clf`` (a fitted
        :class:`~handover_gym.detectors.rvm.RVMClassifier`).
    signals : {"FT", "axes"}, default "FT"
        How the rows were made from the wrench.
    sample_rate_hz : float, default 1000.0

    Returns
    -------
    DetectorSpec
        Frozen, with private read-only copies of the fitted arrays.

    Examples
    --------
    >>> from handover_gym.detectors.dataset import synthetic_windows
    >>> from handover_gym.detectors.features import windows_to_channels
    >>> from handover_gym.detectors.pipeline import make_paper_detector
    >>> w, y = synthetic_windows(10, rng=0)
    >>> spec = spec_from_pipeline(make_paper_detector().fit(windows_to_channels(w), y))
    >>> spec.n_features, spec.classes, spec.coef.flags.writeable
    (77, ('collision', 'grasp', 'noise'), False)
    """
    parts, scaler, clf = _pipeline_steps(pipeline)
    energy, subband, level = parts["energy"], parts["subband"], parts.get("level", "drop")
    maxlevel, indices, ref = _energy_branch(energy)
    subband_level, ref = _subband_branch(subband, ref)
    n_level, level_level, ref = _level_branch(level, ref)
    if ref is None:
        raise ValueError("the feature union has no branch left (all 'drop')")
    n_features = int(clf.n_features_in_)
    offset, scale = _affine(scaler, n_features)
    spec = DetectorSpec(
        n_samples=int(ref.n_samples_),
        n_channels=int(ref.n_channels),
        signals=signals,
        wavelet=str(ref.wavelet),
        maxlevel=int(maxlevel),
        energy_indices=indices,
        subband_level=int(subband_level),
        scaler_offset=offset,
        scaler_scale=scale,
        kernel=str(clf.kernel),
        gamma=float(clf.gamma_),
        relevance_vectors=np.asarray(clf.relevance_vectors_, dtype=np.float64),
        coef=np.asarray(clf.coef_, dtype=np.float64),
        intercept=np.asarray(clf.intercept_, dtype=np.float64),
        classes=tuple(str(c) for c in clf.classes_),
        sample_rate_hz=float(sample_rate_hz),
        n_level=int(n_level),
        level_subband_level=int(level_level),
    )
    if spec.n_features != n_features:
        raise ValueError(
            f"the classifier takes {n_features} features, the feature union makes {spec.n_features}"
        )
    spec.validate()
    return spec
