"""Versioned, pickle-free WPT-RVM model files: ``<name>.npz`` arrays + ``<name>.json`` metadata.

Format versions 1 and 2
-----------------------
``<name>.npz`` (``numpy.savez``, loaded with ``allow_pickle=False``), float64 / int64 arrays:

=====================  =========================  =============================================
array                  shape                      meaning
=====================  =========================  =============================================
``energy_indices``     (n_energy,)                selected energies in the energy map
``scaler_offset``      (n_features,)              feature scaling z = (x - offset) / scale
``scaler_scale``       (n_features,)
``relevance_vectors``  (n_relevance, n_features)  scaled feature vectors of the relevance vectors
``coef``               (n_problems, n_relevance)  kernel weights (one-vs-rest problems)
``intercept``          (n_problems,)              biases
=====================  =========================  =============================================

``<name>.json``: ``format`` (``"handover-gym-detector"``), ``format_version`` (1),
``feature_spec`` (``n_samples``, ``n_channels``, ``signals`` "FT"/"axes", ``wavelet``,
``maxlevel``, ``subband_level``, ``sample_rate_hz``, ``n_features``), ``kernel``
(``name``, ``gamma``), ``classes``, ``shapes`` (of every array), ``npz_sha256`` (ties the two
files together), ``metadata`` (training data hash, library versions, free provenance).

Version 2 is version 1 plus two ``feature_spec`` entries for the level features
(:func:`~handover_gym.detectors.features.level_features`): ``n_level`` (per channel, 0 or
:data:`~handover_gym.detectors.features.N_LEVEL_FEATURES`) and ``level_subband_level``.
:func:`save_detector` writes the oldest version that holds the model: version 1 without level
features (so those files stay readable by older versions of this library, which refuse a
version-2 file with a clear message instead of misreading it), version 2 with them. A
version-1 file (the bundled ``wpt-rvm`` model) loads with ``n_level = 0``.

Both files are written and read by :mod:`handover_gym.detectors.fileio` (atomic writes, npz
first; regular files only, sizes checked before reading or decompressing, a JSON that does not
match its npz (hash) refused). Any unreadable, truncated, corrupt, wrong-version, oversized or
inconsistent file raises ``ValueError`` naming the file; nothing is ever unpickled.
:func:`load_detector` additionally requires the HandOver classes
(:data:`~handover_gym.detectors.spec.DETECTOR_CLASSES`, in that order), or a class list that
fills the env's slots (:data:`~handover_gym.detectors.slots.SLOTS`: Receive-v0's
``receive-wpt-rvm``), for which it returns a :class:`~handover_gym.detectors.slots.SlotDetector`.

Loading compiles the model's wavelet plan (a few milliseconds to tens of milliseconds);
:func:`load_detector` caches the immutable spec and plan per file, keyed by the resolved path
and the files' digests (a file whose contents change is read again), and returns a new
streaming detector (its own buffers) on every call.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import json
import os
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.pipeline import Pipeline

from .features import node_paths
from .fileio import file_stem, package_versions, read_npz_pair, write_npz_pair
from .slots import SLOTS, SlotDetector, slotted_spec
from .spec import DETECTOR_CLASSES, DetectorSpec, check_probability_vector, spec_from_pipeline
from .streaming import StreamingDetector
from .wavelet_plan import DetectorPlan, compile_plan

__all__ = [
    "BUNDLED_MODELS",
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_MODEL_BYTES",
    "READABLE_VERSIONS",
    "load_detector",
    "load_spec",
    "save_detector",
]

FORMAT = "handover-gym-detector"
#: Latest format version (written for models with level features; 1 otherwise).
FORMAT_VERSION = 2
#: Versions this library reads.
READABLE_VERSIONS: tuple[int, ...] = (1, 2)
_LEVEL_KEYS = ("n_level", "level_subband_level")
#: Names resolved to files shipped in ``handover_gym.detectors.models``.
BUNDLED_MODELS: tuple[str, ...] = ("wpt-rvm", "receive-wpt-rvm")
#: Size limit (bytes) of a model file and of its decompressed arrays; the bundled model is
#: about 30 kB, a model keeping all 639 training windows as relevance vectors about 0.4 MB.
MAX_MODEL_BYTES = 64 << 20
#: Packages a model's numbers depend on (recorded in its metadata).
MODEL_PACKAGES: tuple[str, ...] = ("handover-gym", "numpy", "scipy", "PyWavelets", "scikit-learn")
_ARRAYS = (
    "energy_indices",
    "scaler_offset",
    "scaler_scale",
    "relevance_vectors",
    "coef",
    "intercept",
)
#: Compiled (spec, plan) per (resolved file, digest, method); a few models at most per process.
_CACHE: OrderedDict[tuple[str, str, str], DetectorPlan] = OrderedDict()
_CACHE_SIZE = 16
_CACHE_LOCK = threading.Lock()


def _energy_names(spec: DetectorSpec) -> list[str]:
    """Readable names ``<signal>:<node path>`` of the selected energies."""
    paths = node_paths(spec.maxlevel) if spec.maxlevel > 0 else []
    names = ("F", "T") if spec.signals == "FT" else ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
    return [f"{names[g // len(paths)]}:{paths[g % len(paths)]}" for g in spec.energy_indices]


def save_detector(
    detector: Pipeline | StreamingDetector | DetectorSpec,
    path: str | os.PathLike[str],
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Write a model as ``<stem>.npz`` + ``<stem>.json`` (atomically); return the npz path.

    Parameters
    ----------
    detector : Pipeline, StreamingDetector or DetectorSpec
        A fitted :func:`~handover_gym.detectors.pipeline.make_paper_detector` pipeline, or the
        streaming detector / spec made from one.
    path : path-like
        ``name``, ``name.npz`` or ``name.json``; missing directories are created.
    metadata : dict, optional
        JSON-serialisable provenance merged into the spec's metadata (e.g.
        ``{"training_data_sha256": ...}``).

    Returns
    -------
    pathlib.Path
    """
    if isinstance(detector, Pipeline):
        spec = spec_from_pipeline(detector)
    elif isinstance(detector, StreamingDetector):
        spec = detector.spec
    elif isinstance(detector, DetectorSpec):
        spec = detector
    else:
        raise TypeError(f"cannot save a {type(detector).__name__}")
    spec.validate()
    arrays: dict[str, np.ndarray] = {
        "energy_indices": np.asarray(spec.energy_indices, dtype=np.int64),
        "scaler_offset": spec.scaler_offset,
        "scaler_scale": spec.scaler_scale,
        "relevance_vectors": spec.relevance_vectors,
        "coef": spec.coef,
        "intercept": spec.intercept,
    }
    meta_extra = {**spec.metadata, **(metadata or {})}
    meta_extra.setdefault("library_versions", package_versions(MODEL_PACKAGES))
    feature_spec: dict[str, Any] = {
        "n_samples": spec.n_samples,
        "n_channels": spec.n_channels,
        "signals": spec.signals,
        "wavelet": spec.wavelet,
        "maxlevel": spec.maxlevel,
        "subband_level": spec.subband_level,
        "sample_rate_hz": spec.sample_rate_hz,
        "n_features": spec.n_features,
    }
    if spec.n_level:
        feature_spec.update(n_level=spec.n_level, level_subband_level=spec.level_subband_level)
    doc = {
        "format": FORMAT,
        "format_version": 2 if spec.n_level else 1,
        "feature_spec": feature_spec,
        "selected_energies": _energy_names(spec),
        "kernel": {"name": spec.kernel, "gamma": spec.gamma},
        "classes": list(spec.classes),
        "n_relevance_vectors": int(spec.relevance_vectors.shape[0]),
        "shapes": {k: list(v.shape) for k, v in arrays.items()},
        "metadata": meta_extra,
    }
    return write_npz_pair(path, arrays, doc)


def _model_path(name_or_path: str | os.PathLike[str]) -> tuple[Path, str]:
    """(stem, label) of a bundled name or a path."""
    if isinstance(name_or_path, str) and name_or_path in BUNDLED_MODELS:
        pkg = importlib.resources.files("handover_gym.detectors.models")
        return Path(str(pkg.joinpath(name_or_path))), f"bundled model {name_or_path!r}"
    if isinstance(name_or_path, str) and not name_or_path:
        raise ValueError(
            f"model name or path is empty; bundled models: {', '.join(BUNDLED_MODELS)}"
        )
    stem = file_stem(name_or_path)
    return stem, f"model file {stem}"


def model_files(name_or_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """The ``.npz`` and ``.json`` files of a bundled model name or a model path."""
    stem, _ = _model_path(name_or_path)
    return stem.with_suffix(".npz"), stem.with_suffix(".json")


def _read(name_or_path: str | os.PathLike[str]) -> tuple[DetectorSpec, str]:
    """(validated spec, cache key digest) of a bundled name or a path."""
    stem, label = _model_path(name_or_path)
    try:
        arrays, doc = read_npz_pair(stem, expected_format=FORMAT, max_bytes=MAX_MODEL_BYTES)
    except ValueError as exc:
        hint = (
            "" if label.startswith("bundled") else f"; bundled models: {', '.join(BUNDLED_MODELS)}"
        )
        raise ValueError(f"{label}: {exc}{hint}") from exc
    version = doc.get("format_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise ValueError(
            f"{label}: format version {version!r} is not supported "
            f"(this library reads versions {', '.join(map(str, READABLE_VERSIONS))})"
        )
    missing = [k for k in _ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"{label}: .npz lacks arrays {missing}")
    shapes = doc.get("shapes")
    if not isinstance(shapes, dict):
        raise ValueError(f"{label}: metadata lacks the array shapes")
    for k in _ARRAYS:
        if list(arrays[k].shape) != shapes.get(k):
            raise ValueError(
                f"{label}: array {k!r} has shape {arrays[k].shape}, metadata says {shapes.get(k)}"
            )
        if arrays[k].dtype.kind not in "fiu":
            raise ValueError(f"{label}: array {k!r} has non-numeric dtype {arrays[k].dtype}")
    if arrays["energy_indices"].dtype.kind not in "iu":
        raise ValueError(
            f"{label}: array 'energy_indices' must hold integers, "
            f"got dtype {arrays['energy_indices'].dtype}"
        )
    try:
        fs = doc["feature_spec"]
        level = _level_fields(fs, version)
        spec = DetectorSpec(
            n_samples=int(fs["n_samples"]),
            n_channels=int(fs["n_channels"]),
            signals=str(fs["signals"]),
            wavelet=str(fs["wavelet"]),
            maxlevel=int(fs["maxlevel"]),
            energy_indices=arrays["energy_indices"].astype(np.intp),
            subband_level=int(fs["subband_level"]),
            scaler_offset=arrays["scaler_offset"].astype(np.float64),
            scaler_scale=arrays["scaler_scale"].astype(np.float64),
            kernel=str(doc["kernel"]["name"]),
            gamma=float(doc["kernel"]["gamma"]),
            relevance_vectors=arrays["relevance_vectors"].astype(np.float64),
            coef=arrays["coef"].astype(np.float64),
            intercept=arrays["intercept"].astype(np.float64),
            classes=tuple(str(c) for c in doc["classes"]),
            sample_rate_hz=float(fs["sample_rate_hz"]),
            metadata=dict(doc.get("metadata", {})),
            **level,
        )
        spec.validate()
        if doc.get("selected_energies") != _energy_names(spec):
            raise ValueError("selected_energies do not match energy_indices")
        if spec.n_features != int(fs["n_features"]):
            raise ValueError(f"n_features {spec.n_features} != metadata {fs['n_features']}")
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{label}: inconsistent model ({exc})") from exc
    canonical = json.dumps(doc, sort_keys=True, allow_nan=True).encode()
    return spec, f"{doc['npz_sha256']}:{hashlib.sha256(canonical).hexdigest()}"


def _level_fields(fs: dict[str, Any], version: int) -> dict[str, int]:
    """``n_level`` and ``level_subband_level`` of a feature spec (0 in version 1 files).

    Strict: JSON integers only (no floats, strings or booleans), present in version 2 and
    absent (or 0) in version 1; their ranges are checked by :meth:`DetectorSpec.validate`.
    """
    out: dict[str, int] = {}
    for key in _LEVEL_KEYS:
        if version == 1:
            value = fs.get(key, 0)
        elif key not in fs:
            raise ValueError(f"format version 2 needs feature_spec[{key!r}]")
        else:
            value = fs[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"feature_spec[{key!r}] must be an integer, got {value!r}")
        out[key] = value
    if version == 1 and any(out.values()):
        raise ValueError("level features (n_level > 0) need format version 2")
    return out


def load_spec(name_or_path: str | os.PathLike[str]) -> DetectorSpec:
    """Read and validate a model file (or a bundled model name) into a :class:`DetectorSpec`.

    Any class list is accepted here (a 2-class model too); :func:`load_detector` is the
    HandOver entry point and checks the classes.

    Raises
    ------
    ValueError
        Missing, non-regular, oversized, truncated, corrupt, wrong-version or inconsistent
        files; the message names the file.

    Examples
    --------
    >>> load_spec("wpt-rvm").n_features
    83
    """
    return _read(name_or_path)[0]


def _check_classes(classes: tuple[str, ...], what: str) -> None:
    if classes != DETECTOR_CLASSES and classes not in SLOTS:
        raise ValueError(
            f"{what} has classes {list(classes)}; a HandOver detector needs exactly "
            f"{list(DETECTOR_CLASSES)} in that order (3 classes), a detector of other events "
            f"one of {[list(c) for c in SLOTS]} (detectors.slots.SLOTS)"
        )


def _streaming(spec: DetectorSpec, *args: Any, **kwargs: Any) -> StreamingDetector:
    """The streaming detector of a spec with checked classes: a :class:`SlotDetector` for a
    class list of :data:`~handover_gym.detectors.slots.SLOTS`."""
    cls = StreamingDetector if spec.classes == DETECTOR_CLASSES else SlotDetector
    return cls(spec, *args, **kwargs)


def _cached_plan(name_or_path: str | os.PathLike[str], method: str) -> DetectorPlan:
    """The compiled plan of a model file, from the cache while the file is unchanged."""
    stem, label = _model_path(name_or_path)
    spec, digest = _read(name_or_path)
    _check_classes(spec.classes, label)
    key = (str(stem.resolve()), digest, method)
    with _CACHE_LOCK:
        plan = _CACHE.get(key)
        if plan is not None:
            _CACHE.move_to_end(key)
            return plan
    plan = compile_plan(spec, method)  # type: ignore[arg-type]
    check_plan_outputs(plan, label)
    with _CACHE_LOCK:
        _CACHE[key] = plan
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return plan


def probe_windows(n_channels: int, n_samples: int) -> list[np.ndarray]:
    """Windows a loaded model is tried on: silence, a saturated +-1000 square wave, seeded
    noise of 10 N, a slow 50 N ramp (what a wrist sensor can give, from nothing to its rails)."""
    t = np.arange(n_samples)
    square = np.where((t // 16) % 2 == 0, 1000.0, -1000.0)
    noise = np.random.default_rng(0).normal(0.0, 10.0, size=(n_channels, n_samples))
    ramp = np.linspace(0.0, 50.0, n_samples)
    return [
        np.zeros((n_channels, n_samples)),
        np.tile(square, (n_channels, 1)),
        noise,
        np.tile(ramp, (n_channels, 1)),
    ]


def check_plan_outputs(plan: DetectorPlan, label: str) -> None:
    """Refuse a model whose output on :func:`probe_windows` is not a probability vector.

    The spec's value ranges are checked when it is read; this catches what the ranges alone
    do not (a combination of in-range values that still overflows).
    """
    spec = plan.spec
    n = len(spec.classes)
    with np.errstate(all="ignore"):
        for i, window in enumerate(probe_windows(spec.n_channels, spec.n_samples)):
            try:
                check_probability_vector(plan.probabilities(window), n, "its output")
            except ValueError as exc:
                raise ValueError(f"{label}: unusable model: on probe window {i} {exc}") from None


def load_detector(
    name_or_path: str | os.PathLike[str] | Pipeline | StreamingDetector,
    *,
    rate_hz: float = 50.0,
    warmup: str = "wait",
    method: str = "auto",
) -> StreamingDetector:
    """A new :class:`StreamingDetector` (its own buffers) for HandOver's three classes.

    Parameters
    ----------
    name_or_path : str, path-like, Pipeline or StreamingDetector
        A bundled model name (``"wpt-rvm"``), a model file path (``name``, ``name.npz`` or
        ``name.json``), a fitted :func:`make_paper_detector` pipeline, or a streaming detector,
        of which a fresh copy is returned (:meth:`StreamingDetector.fresh`; ``rate_hz``,
        ``warmup`` and ``method`` are then those of the given detector), never the object.
    rate_hz : float, default 50.0
    warmup : {"wait", "pad"}, default "wait"
    method : {"auto", "cascade", "matrix"}, default "auto"
        As for :class:`StreamingDetector`.

    Returns
    -------
    StreamingDetector
        Files: the spec and compiled plan are cached per file (resolved path + digest of its
        contents) and shared between the detectors returned; the buffers never are.

    Raises
    ------
    ValueError
        Unknown name, unreadable or invalid file, or classes other than
        :data:`~handover_gym.detectors.spec.DETECTOR_CLASSES` (in that order) or a class list
        of :data:`~handover_gym.detectors.slots.SLOTS` (a :class:`SlotDetector` is returned
        for those: ``classes_`` the env slots, ``event_classes`` the model's).

    Examples
    --------
    >>> a, b = load_detector("wpt-rvm"), load_detector("wpt-rvm")
    >>> a is b, a.plan is b.plan, a.classes_
    (False, True, ('collision', 'grasp', 'noise'))
    """
    if isinstance(name_or_path, StreamingDetector):
        _check_classes(name_or_path.classes_, "the streaming detector")
        if name_or_path.classes_ != DETECTOR_CLASSES:
            d = name_or_path
            return _streaming(d.spec, d.rate_hz, d.warmup, d.method, plan=d.plan)
        return name_or_path.fresh()
    if isinstance(name_or_path, Pipeline):
        spec = spec_from_pipeline(name_or_path)
        if spec.classes != DETECTOR_CLASSES and sorted(spec.classes) in map(sorted, SLOTS):
            spec = slotted_spec(spec)
        _check_classes(spec.classes, "the pipeline")
        return _streaming(spec, rate_hz, warmup, method)
    if not isinstance(name_or_path, str | os.PathLike):
        raise TypeError(
            "detector must be a model name, a path, a fitted pipeline or a StreamingDetector, "
            f"got {type(name_or_path).__name__}"
        )
    plan = _cached_plan(name_or_path, method)
    return _streaming(plan.spec, rate_hz, warmup, method, plan=plan)
