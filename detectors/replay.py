"""Replay recorded episodes through a streaming detector exactly as the env feeds it.

:func:`replay` pushes every episode of one part of a
:class:`~handover_gym.detectors.recording.LoopDataset` through a fresh copy of a streaming
detector, in the env's 20-sample periods with the env's sample times, checks that its decision
instants are the recording's, and returns the labelled decisions with the detector's
probabilities (the evaluation's per-decision scores are computed from them).
"""

from __future__ import annotations

import copy
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .decision_labels import IGNORED, SAMPLE_RATE_HZ
from .recording import PARTS, LoopDataset

__all__ = ["ReplayResult", "replay"]


class ReplayResult(NamedTuple):
    """Per labelled decision of a replay: truth, prediction, probabilities, where and when."""

    y_true: NDArray[np.str_]
    y_pred: NDArray[np.str_]
    proba: NDArray[np.float64]  # (N, 3) in the detector's classes_ order
    episode: NDArray[np.int64]  # index into dataset.episodes
    time: NDArray[np.float64]  # s, the decision's window's last sample


def _fresh(detector: Any) -> Any:
    own = detector.fresh() if hasattr(detector, "fresh") else copy.deepcopy(detector)
    own.reset()
    return own


def _env_periods(n_samples: int, period: int) -> list[tuple[int, float]]:
    """(first sample index, ``t0`` of the push) of every env period, computed as the env
    computes its sample times (``steps * frame_skip * dt + dt``)."""
    dt = 1.0 / SAMPLE_RATE_HZ
    return [(k * period, (k * period) * dt + dt) for k in range(n_samples // period)]


def replay(dataset: LoopDataset, detector: Any, part: str = "test") -> ReplayResult:
    """Push every episode of ``part`` through a fresh copy of ``detector`` as the env does.

    Parameters
    ----------
    dataset : LoopDataset
    detector : streaming detector
        Streaming protocol (``reset``, ``push``, ``classes_``); copied with ``fresh()`` or
        :func:`copy.deepcopy`, never modified.
    part : {"train", "test"}, default "test"

    Returns
    -------
    ReplayResult
        Ignored decisions dropped; ``y_pred`` the class of highest probability.

    Raises
    ------
    AssertionError
        The detector's decision instants differ from the dataset's (another window or rate).
    """
    if part not in PARTS:
        raise ValueError(f"part must be 'train' or 'test', got {part!r}")
    classes = np.asarray(tuple(detector.classes_))
    dt = 1.0 / SAMPLE_RATE_HZ
    y_true, proba, eps, times = [], [], [], []
    for e, ep in enumerate(dataset.episodes):
        if ep.part != part:
            continue
        det = _fresh(detector)
        stream = ep.stream.astype(np.float64)
        period = len(stream) // max(len(ep.actions), 1)
        dec_t: list[float] = []
        dec_p: list[NDArray[np.float64]] = []
        for start, t0 in _env_periods(len(stream), period):
            for t, p in det.push(stream[start : start + period], t0, dt):
                dec_t.append(t)
                dec_p.append(np.asarray(p, dtype=np.float64))
        got = np.asarray(dec_t)
        assert got.shape == ep.decision_index.shape and np.allclose(
            got, ep.decision_time, atol=1e-9, rtol=0
        ), f"episode {e} (seed {ep.seed}): the detector's decision instants differ"
        keep = ep.labels != IGNORED
        y_true.append(ep.labels[keep])
        proba.append(np.asarray(dec_p).reshape(-1, len(classes))[keep])
        eps.append(np.full(int(keep.sum()), e, dtype=np.int64))
        times.append(got[keep])
    if not y_true:
        empty = np.zeros(0)
        return ReplayResult(
            empty.astype(str),
            empty.astype(str),
            np.zeros((0, len(classes))),
            empty.astype(np.int64),
            empty,
        )
    p = np.concatenate(proba)
    return ReplayResult(
        np.concatenate(y_true),
        classes[np.argmax(p, axis=1)] if len(p) else np.zeros(0, dtype=str),
        p,
        np.concatenate(eps),
        np.concatenate(times),
    )
