"""The CTU study's dataset protocol (its Tables 3.1-3.4) and the squeeze datasets' file format.

One :class:`DatasetSpec` per dataset of the study: a hand, an object set, a command (speed,
force limit or waypoint closure) and the study's train / validation / test sizes (totals over
all objects, split as evenly as the objects allow). The sizes, speeds and actions are those of
``envs/squeeze/data/ctu-squeeze/README.md``; where the source gives a range of sizes (the 6 foams at
four speeds: 143-167 train; the SoftHand: 540-600; the Barrett Hand: 333-346) its midpoint is
used. Merged datasets (the Barrett Hand's a1, a3 and all) are unions of the per-(action,
velocity) datasets, so their sizes follow. The SoftHand's two parts, "s" (squeeze only) and
"sq" (squeeze and release), are two views of the same recordings: "s" ends at the release.

What the source names without details, chosen here (stated in the report):

* Barrett Hand actions a1 and a3: the hand's close command, stalling at a squeeze force of
  6 N (a1) or 14 N (a3), held 1 s, then opened;
* qb SoftHand actions: the study's example waypoints (open until 1 s, close to 0.8 of the motor
  range, hold 0.5 s) as "a1" and a shallower closure to 0.6 as "a2"; speeds: 0.8 of the range
  in 1.25 s (the example) and in 2.5 s;
* force limits of the 2F-85 (its minimum, 20 N) and the RG6 (thresholds rising from 25 N to
  70 N in 15 N steps); the RG6 closes at 80 mm/s.

Files: :func:`save_dataset` / :func:`load_dataset` write and read the ``.npz`` + JSON pair
through :mod:`handover_gym.detectors.fileio` (atomic, hash-checked, pickle-free).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from handover_gym.detectors.fileio import package_versions, read_npz_pair, write_npz_pair
from handover_gym.envs.squeeze.grippers import GRIPPERS, get_gripper
from handover_gym.envs.squeeze.model import SqueezeCommand, simulate_squeeze
from handover_gym.envs.squeeze.objects import OBJECT_SETS, object_set
from handover_gym.envs.squeeze.provenance import squeeze_code_digest

__all__ = [
    "DATASET_FORMAT",
    "DatasetSpec",
    "SqueezeDataset",
    "generate_dataset",
    "load_dataset",
    "merge_datasets",
    "save_dataset",
    "study_protocol",
]

DATASET_FORMAT = "handover-gym squeeze dataset v2"

#: The Barrett Hand's actions: force limit of the close command, N (see module docstring).
BARRETT_ACTIONS: dict[str, float] = {"a1": 6.0, "a3": 14.0}
#: The study's Barrett velocities 0.6 and 1.2 (rad/s of the inner joints) as gap speeds, m/s.
BARRETT_VELOCITIES: dict[str, float] = {"0.6": 0.072, "1.2": 0.144}
#: The SoftHand's actions: motor closure of the waypoint (see module docstring).
SOFTHAND_ACTIONS: dict[str, float] = {"a1": 0.8, "a2": 0.6}
#: The SoftHand's speeds: motor-gap speed closing 0.8 of its 120 mm range in 2.5 s / 1.25 s.
SOFTHAND_SPEEDS: dict[str, float] = {"slow": 0.096 / 2.5, "fast": 0.096 / 1.25}
#: SoftHand waypoints: open until 1 s, hold 0.5 s (study); its current limit, N (datasheet).
SOFTHAND_START, SOFTHAND_HOLD, SOFTHAND_LIMIT = 1.0, 0.5, 62.0
#: 2F-85 speeds of the study, m/s, by command percentage.
F85_SPEEDS: dict[str, float] = dict(
    zip(GRIPPERS["2f85"].speed_labels, GRIPPERS["2f85"].study_speeds, strict=True)
)


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of the study.

    Attributes
    ----------
    name : str
        Unique name, ``"<hand> <set> <condition>"``.
    gripper, object_set : str
    command : SqueezeCommand
    sizes : (int, int, int)
        Train, validation, test totals (the study's Tables 3.1-3.4).
    condition : dict of str to str
        What varies within the hand's datasets (``speed``, ``action``).
    """

    name: str
    gripper: str
    object_set: str
    command: SqueezeCommand
    sizes: tuple[int, int, int]
    condition: dict[str, str]

    def scaled(self, factor: float) -> DatasetSpec:
        """The same dataset with every size scaled (at least 2 train, 1 val, 1 test a class)."""
        n_obj = len(OBJECT_SETS[self.object_set])
        floors = (2 * n_obj, n_obj, n_obj)
        tr, va, te = (max(f, round(s * factor)) for s, f in zip(self.sizes, floors, strict=True))
        return dataclasses.replace(self, sizes=(tr, va, te))


def study_protocol() -> list[DatasetSpec]:
    """The study's datasets (Tables 3.1-3.4), merged datasets excluded (see :func:`merge`)."""
    specs: list[DatasetSpec] = []
    for label, v in F85_SPEEDS.items():
        cmd = SqueezeCommand(v, 20.0)
        specs.append(
            DatasetSpec(
                f"2f85 foams6 {label}", "2f85", "foams6", cmd, (155, 90, 90), {"speed": label}
            )
        )
    slow = SqueezeCommand(F85_SPEEDS["0.68%"], 20.0)
    specs.append(
        DatasetSpec(
            "2f85 everyday 0.68%", "2f85", "everyday", slow, (244, 135, 135), {"speed": "0.68%"}
        )
    )
    specs.append(
        DatasetSpec("2f85 foams 0.68%", "2f85", "foams", slow, (502, 300, 300), {"speed": "0.68%"})
    )
    specs.append(
        DatasetSpec(
            "rg6 everyday",
            "rg6",
            "everyday",
            SqueezeCommand(0.080, 70.0),
            (198, 54, 54),
            {"speed": "80 mm/s"},
        )
    )
    for act, closure in SOFTHAND_ACTIONS.items():
        for sp, v in SOFTHAND_SPEEDS.items():
            cmd = SqueezeCommand(v, SOFTHAND_LIMIT, closure, SOFTHAND_START, SOFTHAND_HOLD)
            specs.append(
                DatasetSpec(
                    f"softhand everyday {act} {sp}",
                    "softhand",
                    "everyday",
                    cmd,
                    (570, 180, 180),
                    {"action": act, "speed": sp},
                )
            )
    for act, force in BARRETT_ACTIONS.items():
        for vel, v in BARRETT_VELOCITIES.items():
            cmd = SqueezeCommand(v, force)
            specs.append(
                DatasetSpec(
                    f"barrett everyday {act} {vel}",
                    "barrett",
                    "everyday",
                    cmd,
                    (340, 135, 135),
                    {"action": act, "speed": vel},
                )
            )
    return specs


class SqueezeDataset(NamedTuple):
    """Squeezes of one dataset.

    Attributes
    ----------
    X : ndarray (n, n_channels * n_samples), float32
        Channel-major recordings, right-padded with NaN.
    y : ndarray (n,) of str
        Object names.
    split : ndarray (n,) of str
        ``"train"``, ``"val"`` or ``"test"``.
    peak_force : ndarray (n,)
        True peak squeezing force, N.
    release_index : ndarray (n,) of int
        First sample of the release (the "s" part is the samples before it).
    meta : dict
        JSON-able description (spec, gripper, objects, seed, versions, the squeeze env's
        code digest).
    """

    X: NDArray[np.float32]
    y: NDArray[np.str_]
    split: NDArray[np.str_]
    peak_force: NDArray[np.float64]
    release_index: NDArray[np.int64]
    meta: dict[str, Any]

    @property
    def n_channels(self) -> int:
        """Channels per recording."""
        return int(self.meta["n_channels"])

    def part(self, name: str) -> tuple[NDArray[np.float32], NDArray[np.str_]]:
        """Recordings and labels of the ``"train"``, ``"val"`` or ``"test"`` split."""
        mask = self.split == name
        return self.X[mask], self.y[mask]

    def squeeze_only(self) -> SqueezeDataset:
        """The "s" view: every recording cut at the start of its release (NaN after)."""
        n = self.X.shape[1] // self.n_channels
        chans = self.X.reshape(len(self.X), self.n_channels, n).copy()
        cut = np.arange(n)[None, :] >= self.release_index[:, None]
        chans[np.broadcast_to(cut[:, None, :], chans.shape)] = np.nan
        width = int(self.release_index.max())
        x = chans[:, :, :width].reshape(len(self.X), -1)
        return self._replace(X=x, meta={**self.meta, "part": "s"})


def _split_counts(total: int, n_objects: int) -> list[int]:
    """``total`` spread over the objects as evenly as possible (the first get one more)."""
    base, extra = divmod(total, n_objects)
    return [base + (i < extra) for i in range(n_objects)]


def generate_dataset(spec: DatasetSpec, seed: int = 0, progress: bool = False) -> SqueezeDataset:
    """Squeeze every object of the spec's set with the lumped model.

    The generator is seeded with ``(seed, the spec's name)``, so each dataset is reproducible
    on its own. Per object, its share of the train, validation and test totals are squeezed
    in a shuffled order.
    """
    from tqdm import tqdm

    g = get_gripper(spec.gripper)
    objs = object_set(spec.object_set)
    if any(s < len(objs) for s in spec.sizes):
        raise ValueError(f"sizes: {spec.sizes} leave an object without train/val/test squeezes")
    rng = np.random.default_rng([seed, *spec.name.encode()])
    counts = [_split_counts(s, len(objs)) for s in spec.sizes]
    records: list[NDArray[np.float64]] = []
    labels: list[str] = []
    split: list[str] = []
    peaks: list[float] = []
    release: list[int] = []
    bar = tqdm(total=sum(spec.sizes), desc=spec.name, disable=not progress, leave=False)
    for k, o in enumerate(objs):
        parts = np.array(
            ["train"] * counts[0][k] + ["val"] * counts[1][k] + ["test"] * counts[2][k]
        )
        rng.shuffle(parts)
        for part in parts:
            r = simulate_squeeze(g, o, spec.command, rng)
            records.append(r.channels)
            labels.append(o.name)
            split.append(str(part))
            peaks.append(r.peak_force)
            release.append(int(np.searchsorted(r.time, r.release_time, side="right")))
            bar.update()
    bar.close()
    width = max(len(c) for c in records)
    X = np.full((len(records), g.n_channels, width), np.nan, dtype=np.float32)
    for i, c in enumerate(records):
        X[i, :, : len(c)] = c.T
    meta = {
        "format": DATASET_FORMAT,
        "name": spec.name,
        "gripper": spec.gripper,
        "object_set": spec.object_set,
        "objects": [o.name for o in objs],
        "command": {
            "speed": spec.command.speed,
            "force_threshold": spec.command.force_threshold,
            "closure": spec.command.closure,
            "start_delay": spec.command.start_delay,
            "hold_time": spec.command.hold_time,
        },
        "condition": spec.condition,
        "sizes": {"train": spec.sizes[0], "val": spec.sizes[1], "test": spec.sizes[2]},
        "seed": seed,
        "model": "lumped",
        "n_channels": g.n_channels,
        "sample_rate": g.sample_rate,
        "part": "sq",
        "layout": "channel-major rows, right-padded with NaN",
        "versions": package_versions(),
        "squeeze_code_digest": squeeze_code_digest(),
    }
    return SqueezeDataset(
        X.reshape(len(records), -1),
        np.array(labels),
        np.array(split),
        np.array(peaks),
        np.array(release, dtype=np.int64),
        meta,
    )


def _pad_width(x: NDArray[np.float32], n_channels: int, width: int) -> NDArray[np.float32]:
    chans = x.reshape(len(x), n_channels, -1)
    out = np.full((len(x), n_channels, width), np.nan, dtype=x.dtype)
    out[:, :, : chans.shape[2]] = chans
    return out.reshape(len(x), -1)


def merge_datasets(name: str, parts: list[SqueezeDataset]) -> SqueezeDataset:
    """Union of datasets of one hand and object set (the study's merged datasets)."""
    n_ch = parts[0].n_channels
    if any(p.n_channels != n_ch or p.meta["objects"] != parts[0].meta["objects"] for p in parts):
        raise ValueError("parts: merged datasets need the same hand and object set")
    width = max(p.X.shape[1] // n_ch for p in parts)
    return SqueezeDataset(
        np.concatenate([_pad_width(p.X, n_ch, width) for p in parts]),
        np.concatenate([p.y for p in parts]),
        np.concatenate([p.split for p in parts]),
        np.concatenate([p.peak_force for p in parts]),
        np.concatenate([p.release_index for p in parts]),
        {**parts[0].meta, "name": name, "merged": [p.meta["name"] for p in parts], "condition": {}},
    )


def save_dataset(ds: SqueezeDataset, path: str | Path) -> Path:
    """Write ``<path>.npz`` (arrays, no pickles) and ``<path>.json`` (metadata, npz hash)."""
    arrays = {
        "X": ds.X,
        "y": ds.y,
        "split": ds.split,
        "peak_force": ds.peak_force,
        "release_index": ds.release_index,
    }
    return write_npz_pair(path, arrays, ds.meta, compress=True)


def load_dataset(path: str | Path) -> SqueezeDataset:
    """Read a dataset written by :func:`save_dataset` (hash-checked, never unpickles)."""
    arrays, meta = read_npz_pair(path, expected_format=DATASET_FORMAT)
    need = ("X", "y", "split", "peak_force", "release_index")
    missing = [k for k in need if k not in arrays]
    if missing:
        raise ValueError(f"path: {path} lacks the arrays {missing}")
    x = arrays["X"]
    n = len(x)
    if any(len(arrays[k]) != n for k in need) or x.ndim != 2 or not math.isfinite(n):
        raise ValueError(f"path: {path} has arrays of inconsistent lengths")
    meta.pop("npz_sha256", None)
    return SqueezeDataset(
        x, arrays["y"], arrays["split"], arrays["peak_force"], arrays["release_index"], meta
    )
