"""Labelled force/torque windows: the window format, the labels, synthetic signals, files.

The LAAS paper's protocol (``docs/design.md``): windows of 1024 samples (1 kHz) of the
compensated wrench, labelled

* ``grasp``: the window ends at the moment the robot should release (the partner's secure
  grasp), ``collision``: it ends at the moment the robot should stop (a collision of the arm,
  object or gripper with the partner's hand or an obstacle);
* ``noise``: pure noise (carrying, nobody touching) or an event window cut at the wrong moment,
  shifted by a multiple of 0.05 s (0.05, 0.10, 0.15 s ... earlier or later).

Paper split: 213 windows per class for training (639), 240 for testing (80 per class).

Files (:func:`save_dataset`, :func:`load_dataset`, through
:mod:`handover_gym.detectors.fileio`): ``<stem>.npz`` without pickles (``windows`` (N, n, 6),
``labels`` (N,) str, ``split`` (N,) str "train"/"test", plus any per-window arrays such as
``episode`` (N,) int and ``shift`` (N,) s) and ``<stem>.json`` with ``format``
(``"handover-gym-windows"``), ``format_version`` (1), the provenance (source, seed, scenarios,
``env_code_digest``, versions), ``data_sha256`` and the npz's SHA-256; both written
atomically. The same format holds whole recorded episodes (layout ``"episodes"``, format
version 2: the loop recordings of :mod:`handover_gym.detectors.recording`, from which windows
are cut); :func:`write_dataset_file` and :func:`read_dataset_file` are the one writer and
reader of both layouts.

:func:`synthetic_windows` makes the same three classes from simple signal models (a load ramp
for a grasp, a short high-frequency transient for a collision, sensor noise and drift), used
by the tests and whenever the scene is not needed. Windows recorded from HandOver-v0 are made
by :mod:`handover_gym.evaluation.detector_data` (this package never imports the envs).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .fileio import package_versions, read_npz_pair, write_npz_pair
from .spec import DETECTOR_CLASSES

__all__ = [
    "CLASSES",
    "DATASET_FORMAT",
    "DATASET_PACKAGES",
    "MAX_DATASET_BYTES",
    "WindowDataset",
    "data_hash",
    "load_dataset",
    "make_synthetic_dataset",
    "read_dataset_file",
    "save_dataset",
    "synthetic_windows",
    "write_dataset_file",
]

#: Class names in ``classes_`` order (sorted, as scikit-learn sorts labels).
CLASSES: tuple[str, str, str] = DETECTOR_CLASSES
#: Shifts (s) of the "wrong moment" noise windows: multiples of 0.05 s, both directions.
NOISE_SHIFTS: tuple[float, ...] = (-0.15, -0.10, -0.05, 0.05, 0.10, 0.15)
DATASET_FORMAT = "handover-gym-windows"
#: Version of a file of cut windows (layout ``"windows"``, no ``layout`` key).
DATASET_FORMAT_VERSION = 1
#: Version of a file that also names its layout: ``"windows"`` or ``"episodes"`` (whole
#: recorded streams with labelled decisions, :mod:`handover_gym.detectors.recording`).
LAYOUT_FORMAT_VERSION = 2
#: The layouts of a window-dataset file.
LAYOUTS: tuple[str, ...] = ("windows", "episodes")
#: Size limit (bytes) of a dataset file and its decompressed arrays: 879 windows of
#: 1024 x 6 float64 are 43 MB; 1 GiB leaves room for ~20k windows.
MAX_DATASET_BYTES = 1 << 30
#: Packages whose versions a dataset records.
DATASET_PACKAGES: tuple[str, ...] = (
    "handover-gym",
    "numpy",
    "PyWavelets",
    "scikit-learn",
    "mujoco",
    "gymnasium",
)
_MAIN_ARRAYS = ("windows", "labels", "split")


class WindowDataset(NamedTuple):
    """Windows with labels and a train/test split.

    Attributes
    ----------
    windows : ndarray, shape (N, n_samples, 6)
    labels : ndarray of str, shape (N,)
    split : ndarray of str, shape (N,)
        "train" or "test".
    meta : dict
        JSON-serialisable provenance.
    arrays : mapping of str to ndarray
        Further per-window arrays (e.g. ``episode``, ``shift`` of recorded data).
    """

    windows: NDArray[np.float64]
    labels: NDArray[np.str_]
    split: NDArray[np.str_]
    meta: dict[str, Any]
    arrays: Mapping[str, NDArray[Any]] = MappingProxyType({})

    def part(self, which: str) -> tuple[NDArray[np.float64], NDArray[np.str_]]:
        """(windows, labels) of the "train" or "test" part."""
        mask = self.split == which
        return self.windows[mask], self.labels[mask]


# -- synthetic signals -----------------------------------------------------------------------


def _noise_stream(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """Sensor noise plus a slow drift and the arm's small vibrations, (n, 6)."""
    t = np.arange(n) / 1000.0
    sigma = np.r_[np.full(3, rng.uniform(0.05, 0.2)), np.full(3, rng.uniform(0.003, 0.01))]
    x = rng.normal(size=(n, 6)) * sigma
    drift = rng.normal(size=6) * sigma * 2 * np.sin(2 * np.pi * rng.uniform(0.1, 0.5) * t)[:, None]
    vib_f = rng.uniform(3.0, 12.0)
    vib = rng.normal(size=6) * sigma * np.sin(2 * np.pi * vib_f * t + rng.uniform(0, 6.3))[:, None]
    return np.asarray(x + drift + vib)


def _direction(rng: np.random.Generator) -> NDArray[np.float64]:
    d = rng.normal(size=3)
    d[2] = abs(d[2]) + 1.0  # mostly along the vertical: the partner lifts the object
    return np.asarray(d / np.linalg.norm(d))


def _event_stream(kind: str, rng: np.random.Generator, n: int, t_event: int) -> NDArray[np.float64]:
    """A stream of n samples with a grasp or collision whose reaction moment is ``t_event``."""
    x = _noise_stream(rng, n)
    idx = np.arange(n)
    lever = rng.uniform(0.03, 0.12)  # m, from the sensor to the contact point
    if kind == "grasp":
        # load transfer: a smooth ramp of 0.15-0.6 s ending at the secure grasp
        dur = int(rng.uniform(150, 600))
        amp = rng.uniform(2.0, 7.0)  # N (the 0.529-1.0 kg object's weight, partly)
        u = np.clip((idx - (t_event - dur)) / dur, 0.0, 1.0)
        profile = amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
    elif kind == "collision":
        # impact: a short damped oscillation starting 10-40 ms before the reaction moment
        start = t_event - int(rng.uniform(10, 40))
        amp = rng.uniform(3.0, 15.0)
        freq = rng.uniform(30.0, 120.0)
        tau = rng.uniform(0.005, 0.03)
        s = np.maximum(idx - start, 0) / 1000.0
        profile = np.where(
            idx >= start, amp * np.exp(-s / tau) * np.sin(2 * np.pi * freq * s + 0.5), 0.0
        )
        profile += np.where(idx >= start, rng.uniform(0.0, 0.3) * amp, 0.0)  # residual push
    else:
        raise ValueError(f"unknown event kind {kind!r}")
    d = _direction(rng)
    x[:, 0:3] += profile[:, None] * d
    x[:, 3:6] += lever * profile[:, None] * np.cross(rng.normal(size=3), d) / 1.5
    return x


def synthetic_windows(
    n_per_class: int = 213,
    rng: np.random.Generator | int | None = 0,
    n_samples: int = 1024,
) -> tuple[NDArray[np.float64], NDArray[np.str_]]:
    """Synthetic labelled wrench windows of the three classes, shuffled.

    Parameters
    ----------
    n_per_class : int, default 213
        Windows per class.
    rng : numpy.random.Generator, int or None, default 0
        Randomness (a seed is turned into ``default_rng(seed)``).
    n_samples : int, default 1024
        Window length (1 kHz samples).

    Returns
    -------
    windows : ndarray, shape (3 * n_per_class, n_samples, 6)
        Compensated wrench (N, N·m).
    labels : ndarray of str, shape (3 * n_per_class,)
        "collision", "grasp" or "noise"; half of the noise windows are pure noise, half are
        event windows shifted by a multiple of 0.05 s.

    Examples
    --------
    >>> w, y = synthetic_windows(4, rng=1, n_samples=256)
    >>> w.shape, sorted(set(y.tolist()))
    ((12, 256, 6), ['collision', 'grasp', 'noise'])
    """
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    margin = 200  # samples after the reaction moment, room for positive shifts
    length = n_samples + 2 * margin
    t_event = n_samples + margin
    windows = []
    labels = []
    for kind in CLASSES:
        for i in range(n_per_class):
            if kind == "noise":
                if i % 2 == 0:
                    stream = _noise_stream(gen, length)
                    end = t_event
                else:
                    src = ("grasp", "collision")[(i // 2) % 2]
                    stream = _event_stream(src, gen, length, t_event)
                    shift = NOISE_SHIFTS[int(gen.integers(len(NOISE_SHIFTS)))]
                    end = t_event + round(shift * 1000)
            else:
                stream = _event_stream(kind, gen, length, t_event)
                end = t_event
            windows.append(stream[end - n_samples + 1 : end + 1])
            labels.append(kind)
    order = gen.permutation(len(labels))
    return np.asarray(windows)[order], np.asarray(labels)[order]


# -- files -----------------------------------------------------------------------------------


def data_hash(windows: NDArray[Any], labels: NDArray[Any]) -> str:
    """SHA-256 of the windows (float64, C order) and labels (UTF-8, newline-joined).

    Examples
    --------
    >>> len(data_hash(np.zeros((1, 2, 6)), np.array(["noise"])))
    64
    """
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(windows, dtype=np.float64).tobytes())
    h.update("\n".join(str(v) for v in labels).encode())
    return h.hexdigest()


def save_dataset(path: str | os.PathLike[str], data: WindowDataset) -> Path:
    """Write ``<stem>.npz`` and ``<stem>.json`` atomically; return the npz path.

    Parameters
    ----------
    path : path-like
        ``name``, ``name.npz`` or ``name.json``.
    data : WindowDataset

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile
    >>> d = make_synthetic_dataset(2, 1, seed=0, n_samples=64)
    >>> back = load_dataset(save_dataset(Path(tempfile.mkdtemp()) / "d", d))
    >>> back.windows.shape, back.meta["source"]
    ((9, 64, 6), 'synthetic')
    """
    clash = set(data.arrays) & set(_MAIN_ARRAYS)
    if clash:
        raise ValueError(f"extra arrays may not be named {sorted(clash)}")
    arrays = {
        "windows": np.asarray(data.windows, dtype=np.float64),
        "labels": np.asarray(data.labels, dtype=str),
        "split": np.asarray(data.split, dtype=str),
        **{k: np.asarray(v) for k, v in data.arrays.items()},
    }
    meta = {**data.meta, "data_sha256": data_hash(data.windows, data.labels)}
    return write_dataset_file(path, "windows", arrays, meta)


def write_dataset_file(
    path: str | os.PathLike[str],
    layout: str,
    arrays: Mapping[str, NDArray[Any]],
    meta: Mapping[str, Any],
) -> Path:
    """Write a window-dataset file pair of ``layout`` atomically (compressed, no pickles).

    A ``"windows"`` file is format version 1 (as every such file so far); an ``"episodes"``
    file is version 2 and names its layout.
    """
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    head: dict[str, Any] = {"format": DATASET_FORMAT}
    if layout == "windows":
        head["format_version"] = DATASET_FORMAT_VERSION
    else:
        head.update(format_version=LAYOUT_FORMAT_VERSION, layout=layout)
    rest = {k: v for k, v in meta.items() if k not in ("format", "format_version", "layout")}
    return write_npz_pair(path, dict(arrays), {**rest, **head}, compress=True)


def read_dataset_file(
    path: str | os.PathLike[str], layout: str, max_bytes: int = MAX_DATASET_BYTES
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """The arrays and metadata of a window-dataset file of ``layout`` (never unpickles).

    Raises
    ------
    ValueError
        Missing, oversized or corrupt files, another format, an unsupported version, or
        another layout; the message names the file.
    """
    arrays, meta = read_npz_pair(path, expected_format=DATASET_FORMAT, max_bytes=max_bytes)
    where = f"dataset {Path(path)}"
    version = meta.get("format_version")
    if version == DATASET_FORMAT_VERSION and "layout" not in meta:
        found = "windows"
    elif version == LAYOUT_FORMAT_VERSION and meta.get("layout") in LAYOUTS:
        found = str(meta["layout"])
    else:
        raise ValueError(
            f"{where}: format version {version!r} (layout {meta.get('layout')!r}) not supported"
        )
    if found != layout:
        raise ValueError(f"{where} holds {found}, not {layout}")
    return arrays, meta


def load_dataset(path: str | os.PathLike[str], max_bytes: int = MAX_DATASET_BYTES) -> WindowDataset:
    """Read a dataset written by :func:`save_dataset` (never unpickles).

    Parameters
    ----------
    path : path-like
    max_bytes : int, default :data:`MAX_DATASET_BYTES`

    Raises
    ------
    ValueError
        Missing, oversized, truncated or corrupt files, an npz that does not match its sidecar,
        missing arrays or inconsistent lengths; the message names the file.
    """
    arrays, meta = read_dataset_file(path, "windows", max_bytes)
    where = f"dataset {Path(path)}"
    for key in _MAIN_ARRAYS:
        if key not in arrays:
            raise ValueError(f"{where}: the .npz lacks the array {key!r}")
    w = arrays["windows"]
    if w.ndim != 3 or w.shape[2] != 6 or w.dtype.kind != "f":
        raise ValueError(f"{where}: windows must be float (N, n_samples, 6), got {w.shape}")
    for key, arr in arrays.items():
        if arr.shape[:1] != w.shape[:1]:
            raise ValueError(f"{where}: array {key!r} has {arr.shape[:1]} rows, windows {len(w)}")
    extra = {k: v for k, v in arrays.items() if k not in _MAIN_ARRAYS}
    return WindowDataset(w, arrays["labels"], arrays["split"], meta, MappingProxyType(extra))


def make_synthetic_dataset(
    n_train_per_class: int = 213, n_test_per_class: int = 80, seed: int = 0, n_samples: int = 1024
) -> WindowDataset:
    """Synthetic dataset with the paper's split (213 + 80 windows per class by default).

    Raises
    ------
    ValueError
        ``n_train_per_class`` < 1 or ``n_test_per_class`` < 0.
    """
    if int(n_train_per_class) < 1 or int(n_test_per_class) < 0:
        raise ValueError(
            f"need >= 1 training and >= 0 test windows per class, got "
            f"n_train_per_class={n_train_per_class!r}, n_test_per_class={n_test_per_class!r}"
        )
    rng = np.random.default_rng(seed)
    w_tr, y_tr = synthetic_windows(n_train_per_class, rng, n_samples)
    w_te, y_te = synthetic_windows(n_test_per_class, rng, n_samples)
    split = np.array(["train"] * len(y_tr) + ["test"] * len(y_te))
    meta = {
        "source": "synthetic",
        "seed": seed,
        "n_samples": n_samples,
        "sample_rate_hz": 1000.0,
        "classes": list(CLASSES),
        "versions": package_versions(DATASET_PACKAGES),
    }
    windows = np.concatenate([w_tr, w_te]) if len(y_te) else w_tr
    labels = np.concatenate([y_tr, y_te]) if len(y_te) else y_tr
    return WindowDataset(windows, labels, split, meta)
