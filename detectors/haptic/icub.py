"""Parser of the real iCub grasp recordings (Soh, Su & Demiris, IROS 2012).

The data set (bundled with its notice in ``envs/data/real/icub-grasp``: the caller passes the
folder, e.g. ``handover_gym.envs.realdata.data_dir("icub-grasp") / "iCubGraspDataset"``, as
this package cannot import the envs; see its ``README.txt``) holds about 20 grasps of
each of 10 objects plus "no object", one grasp per text file named ``<object>_<trial>.txt``.
Each grasp starts with a ``-10000`` line, followed by time slices of 7 lines:

1. the 9 hand-joint encoder values (iCub joints 7-15);
2. the 5 per-finger tactile maxima, ``max(255 - reading)``;
3. to 7. the 12 tactile cells of the thumb, index, middle, ring and little finger.

A grasp has 4-24 slices. ``full_coke`` is left out by default, as its authors advise ("we had
problems during data collection and this data should not be considered reliable"): 10
classes remain.

Malformed input raises ``ValueError`` naming the file and the line.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEFAULT_EXCLUDE",
    "Grasp",
    "IcubDataset",
    "grasps_to_series",
    "load_grasp_file",
    "load_icub_dataset",
    "parse_grasps",
]

FloatArray = NDArray[np.float64]

#: Objects left out by default (unreliable according to the data set's README).
DEFAULT_EXCLUDE: tuple[str, ...] = ("full_coke",)
#: Marker line that starts each grasp.
GRASP_MARKER = -10000.0
#: Values per line of a time slice: encoders, tactile maxima, then 5 fingers × 12 cells.
SLICE_WIDTHS: tuple[int, ...] = (9, 5, 12, 12, 12, 12, 12)
_FILE_RE = re.compile(r"^(?P<label>.+)_(?P<trial>\d+)\.txt$")


class Grasp(NamedTuple):
    """One grasp.

    Attributes
    ----------
    encoders : ndarray (n_slices, 9)
        Hand-joint encoder values (joints 7-15), degrees.
    tactile_max : ndarray (n_slices, 5)
        Per-finger tactile maxima ``max(255 - reading)`` (thumb to little finger).
    tactile : ndarray (n_slices, 5, 12)
        Raw tactile cell readings per finger.
    source : str
        File (and first line) the grasp came from.
    """

    encoders: FloatArray
    tactile_max: FloatArray
    tactile: FloatArray
    source: str


class IcubDataset(NamedTuple):
    """Grasps with their object labels and files."""

    grasps: list[Grasp]
    labels: list[str]
    files: list[str]


def parse_grasps(text: str, source: str = "<string>") -> list[Grasp]:
    """Parse the grasps of one recording's text.

    Parameters
    ----------
    text : str
        File content (CRLF or LF line ends; blank lines are ignored).
    source : str
        Name used in error messages.

    Returns
    -------
    list of Grasp

    Raises
    ------
    ValueError
        Naming ``source`` and the line: a value that is not a number, a line with the wrong
        number of values, a slice cut short, data before the first ``-10000`` marker, or a
        grasp without slices.

    Examples
    --------
    >>> enc = " ".join(["1"] * 9)
    >>> tmax = " ".join(["2"] * 5)
    >>> cells = "\\n".join([" ".join(["240"] * 12)] * 5)
    >>> g = parse_grasps(f"-10000\\n{enc}\\n{tmax}\\n{cells}\\n")
    >>> len(g), g[0].encoders.shape, g[0].tactile.shape
    (1, (1, 9), (1, 5, 12))
    """
    grasps: list[Grasp] = []
    current: list[list[float]] = []
    start_line = 0
    last = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        last = number
        values = _numbers(line, number, source)
        if len(values) == 1 and values[0] == GRASP_MARKER:
            if start_line:
                grasps += _finish_grasp(current, start_line, number - 1, source)
            current = []
            start_line = number
            continue
        if not start_line:
            raise ValueError(f"{source}: line {number}: data before the first -10000 marker")
        expected = SLICE_WIDTHS[len(current) % len(SLICE_WIDTHS)]
        if len(values) != expected:
            raise ValueError(
                f"{source}: line {number}: expected {expected} values "
                f"(line {len(current) % len(SLICE_WIDTHS) + 1} of a time slice), "
                f"got {len(values)}"
            )
        current.append(values)
    if start_line:
        grasps += _finish_grasp(current, start_line, last, source)
    if not grasps:
        raise ValueError(f"{source}: line 1: no grasp (no -10000 marker)")
    return grasps


def _numbers(line: str, number: int, source: str) -> list[float]:
    """The values of one non-blank line (``number`` and ``source`` name it in the error)."""
    try:
        return [float(v) for v in line.split()]
    except ValueError:
        raise ValueError(f"{source}: line {number}: not a list of numbers: {line[:40]!r}") from None


def _finish_grasp(
    rows: list[list[float]], start_line: int, end_line: int, source: str
) -> list[Grasp]:
    """The grasp whose marker is on ``start_line`` (``[]`` without one), from its lines up to
    ``end_line``: whole time slices of :data:`SLICE_WIDTHS` lines each, at least one."""
    if not rows and start_line:
        raise ValueError(f"{source}: line {start_line}: grasp without any time slice")
    if len(rows) % len(SLICE_WIDTHS):
        raise ValueError(
            f"{source}: line {end_line}: time slice cut short "
            f"({len(rows) % len(SLICE_WIDTHS)} of {len(SLICE_WIDTHS)} lines)"
        )
    if not rows:
        return []
    n = len(rows) // len(SLICE_WIDTHS)
    enc = np.array([rows[7 * i] for i in range(n)])
    tmax = np.array([rows[7 * i + 1] for i in range(n)])
    cells = np.array([[rows[7 * i + 2 + f] for f in range(5)] for i in range(n)])
    return [Grasp(enc, tmax, cells, f"{source}:{start_line}")]


def load_grasp_file(path: str | Path) -> list[Grasp]:
    """Parse one recording file; errors name the file and line."""
    p = Path(path)
    return parse_grasps(p.read_text(encoding="ascii", errors="replace"), source=str(p))


def load_icub_dataset(root: str | Path, exclude: Iterable[str] = DEFAULT_EXCLUDE) -> IcubDataset:
    """Load every ``<object>_<trial>.txt`` under ``root``.

    Parameters
    ----------
    root : path
        Folder of the recordings (``iCubGraspDataset``).
    exclude : iterable of str
        Object labels to leave out (default: ``full_coke``).

    Returns
    -------
    IcubDataset
        Sorted by label, then trial number.
    """
    folder = Path(root)
    if not folder.is_dir():
        raise ValueError(f"root: {folder} is not a folder of iCub recordings")
    skip = set(exclude)
    entries: list[tuple[str, int, Path]] = []
    for p in folder.iterdir():
        m = _FILE_RE.match(p.name)
        if m is None or m["label"] in skip:
            continue
        entries.append((m["label"], int(m["trial"]), p))
    if not entries:
        raise ValueError(f"root: no <object>_<trial>.txt recordings in {folder}")
    entries.sort()
    grasps: list[Grasp] = []
    labels: list[str] = []
    files: list[str] = []
    for label, _, p in entries:
        for g in load_grasp_file(p):
            grasps.append(g)
            labels.append(label)
            files.append(p.name)
    return IcubDataset(grasps, labels, files)


def grasps_to_series(
    grasps: Sequence[Grasp], channels: Sequence[str] = ("encoders", "tactile_max")
) -> tuple[FloatArray, int]:
    """Stack grasps into the estimators' 2-D layout, right-padded with NaN.

    Parameters
    ----------
    grasps : sequence of Grasp
    channels : sequence of {"encoders", "tactile_max", "tactile"}
        Which signals to use: 9 encoder channels, 5 tactile maxima, 60 tactile cells.

    Returns
    -------
    X : ndarray (n_grasps, n_channels * max_slices)
        Channel-major rows.
    n_channels : int

    Examples
    --------
    >>> g = Grasp(np.ones((2, 9)), np.zeros((2, 5)), np.zeros((2, 5, 12)), "x")
    >>> x, c = grasps_to_series([g], channels=("tactile_max",))
    >>> x.shape, c
    ((1, 10), 5)
    """
    known = ("encoders", "tactile_max", "tactile")
    for c in channels:
        if c not in known:
            raise ValueError(f"channels: unknown signal {c!r}; known: {known}")
    if not grasps:
        raise ValueError("grasps: expected at least one grasp")

    def signals(g: Grasp) -> FloatArray:
        parts = []
        for c in channels:
            a = g.tactile.reshape(len(g.tactile), -1) if c == "tactile" else getattr(g, c)
            parts.append(np.asarray(a, dtype=np.float64))
        return np.concatenate(parts, axis=1).T  # (n_channels, n_slices)

    mats = [signals(g) for g in grasps]
    n_channels = mats[0].shape[0]
    width = max(m.shape[1] for m in mats)
    out = np.full((len(mats), n_channels, width), np.nan)
    for i, m in enumerate(mats):
        out[i, :, : m.shape[1]] = m
    return out.reshape(len(mats), -1), n_channels
