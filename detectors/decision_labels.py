"""Ground-truth labels of the streaming detector's decisions in a recorded episode.

The env's streaming detector decides every :data:`HOP` samples once :data:`WINDOW` samples are
in (50 Hz at 1 kHz, warm-up ``"wait"``), on the window that ends at that sample
(:func:`decision_indices`). Each decision is labelled from the episode's ground-truth event
times (:func:`label_decisions`), in this order:

1. after the release command the decision no longer matters: windows ending after it are
   ignored (``""``, :data:`IGNORED`) until the window starts after the release's end (the pads
   lost the object), then the rules below go on;
2. ``grasp`` from ``t_grasp = max(secure_grasp_time, first time load_share >= GRASP_SHARE)``
   on (:func:`grasp_time`), until the release command, for at most :data:`GRASP_HORIZON` s:
   later decisions of a grasp the robot has not answered (the partner tugs, then gives up)
   are ignored. They are grasps too, but a robot should have let go long before, and a
   never-releasing episode gives up to 250 of them against 3-20 for an answered one: kept,
   they would make the class mostly the tug, not the load transfer the detector must see;
3. ``collision`` for decisions within :data:`COLLISION_HOLD` s after any collision time
   (obstacle hits and the partner's bump);
4. ``noise`` otherwise: nobody touching, free motion, tracking, stopping, retracting, weak
   grasps, misses, the partner touching before the load point.

Pure functions of times and indices: the recordings that carry these labels are
:mod:`handover_gym.detectors.recording`; the episodes are recorded by
:mod:`handover_gym.evaluation.detector_loop`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .spec import DETECTOR_CLASSES

__all__ = [
    "COLLISION_HOLD",
    "GRASP_HORIZON",
    "GRASP_SHARE",
    "HOP",
    "IGNORED",
    "LABELS",
    "SAMPLE_RATE_HZ",
    "WINDOW",
    "decision_indices",
    "grasp_time",
    "label_decisions",
    "label_event_decisions",
]

#: Partner's share of the object's weight from which a decision is a *grasp* (once the grip is
#: also secure): the partner carries more than the robot. The KTH human giver lets go at
#: 61.6 % transfer (:data:`~handover_gym.envs.calibration.KTH_GIVER_RELEASE_SHARE`), so a robot
#: whose decision, 20 ms decision period and Robotiq 2F-85 opening (~20 ms to lose the pads)
#: must be done by then decides before it; and below about half the load a firm grasp cannot
#: be told from a weak one by the wrist: weak grasps in HandOver-v1 take 43-69 % of the load
#: (10-75 % quantiles of their peak share over 45 obstacle-free weak grasps of the default
#: loop recordings) before they slip. 0.25 was tried first: detector-trigger then dropped 10-15 %
#: of the held-out episodes (all weak grasps), against 4 % at 0.5 and 2.7 % at 0.75 (at 0.12 s
#: and 0.27 s more median delay) on 150 held-out trigger episodes (docs/reports/detector).
GRASP_SHARE = 0.5
#: Decisions this long after a collision (s) are *collision* (ten 50 Hz decisions): the impact
#: is in the window's most recent fifth, and the LAAS robot stopped within 0.2 s at best.
COLLISION_HOLD = 0.2
#: Longest stretch (s) of decisions labelled ``grasp`` after ``t_grasp`` (later ones of an
#: unanswered grasp are ignored). One second covers the rest of the load transfer (the KTH
#: taker carries 90 % of the load 0.49 s after the grip began) and the start of the tug.
GRASP_HORIZON = 1.0
#: Sample rate of the wrench stream (Hz): one sample per 1 ms physics step.
SAMPLE_RATE_HZ = 1000.0
#: Window length (samples) and samples between decisions of the env's streaming detector
#: (``StreamingDetector`` defaults: 1024 samples, 50 Hz at 1 kHz).
WINDOW = 1024
HOP = 20
#: Label of an ignored decision (after a release command, before the window is clear of it).
IGNORED = ""
#: Every label a decision may carry.
LABELS: tuple[str, ...] = (*DETECTOR_CLASSES, IGNORED)


def decision_indices(n_samples: int, window: int = WINDOW, hop: int = HOP) -> NDArray[np.int64]:
    """Indices (into the stream) of the last sample of every decision window.

    The streaming detector decides when its sample count is a multiple of ``hop`` and at least
    ``window`` (warm-up ``"wait"``).

    >>> decision_indices(1100).tolist()
    [1039, 1059, 1079, 1099]
    """
    first = -(-window // hop) * hop
    return np.arange(first, n_samples + 1, hop, dtype=np.int64) - 1


def _index(t: float, t0: float) -> float:
    """Stream index of time ``t`` (s); ``inf`` stays ``inf``."""
    if not math.isfinite(t):
        return math.inf
    return float(round((t - t0) * SAMPLE_RATE_HZ))


def label_decisions(
    decision_index: NDArray[np.int64],
    *,
    t0: float,
    grasp_time: float,
    release_time: float,
    release_end_time: float,
    collision_times: Sequence[float],
    window: int = WINDOW,
) -> NDArray[np.str_]:
    """Ground-truth label of each decision of a HandOver episode (rules in the module
    docstring): :func:`label_event_decisions` with the event ``grasp`` from ``grasp_time``
    (``t_grasp``) for :data:`GRASP_HORIZON`, answered by the release command at
    ``release_time``, cleared once the window starts after ``release_end_time`` (the pads lost
    the object); times in s, ``inf``: never; the other arguments are
    :func:`label_event_decisions`'. Labels ``"collision"``, ``"grasp"``, ``"noise"`` or ``""``.

    Examples
    --------
    >>> idx = np.array([1039, 1059, 1079, 1099])
    >>> label_decisions(idx, t0=0.001, grasp_time=1.06, release_time=1.08,
    ...                 release_end_time=1.09, collision_times=[]).tolist()
    ['noise', 'grasp', 'grasp', '']
    """
    times = (grasp_time, release_time, release_end_time)
    return label_event_decisions(
        decision_index, t0, ("grasp", GRASP_HORIZON), times, collision_times, window
    )


def label_event_decisions(
    decision_index: NDArray[np.int64],
    t0: float,
    event: tuple[str, float],
    times: tuple[float, float, float],
    collision_times: Sequence[float],
    window: int = WINDOW,
) -> NDArray[np.str_]:
    """Ground-truth labels of the decisions around one event the robot answers: the rules of
    the module docstring with the event in place of the grasp (HandOver's ``grasp``,
    answered by the release; Receive's ``released``, answered by the retract:
    :mod:`handover_gym.detectors.receive_labels`).

    Times are compared as stream indices (``round((t - t0) * 1000)``), so a decision at the
    sample of an event is exact. In order: ``collision`` for :data:`COLLISION_HOLD` s after
    each collision time; the event's label from its time until the answer, for at most its
    horizon (later decisions of an unanswered event ignored); after the answer ignored until
    the window starts after the clear time; ``noise`` otherwise.

    Parameters
    ----------
    decision_index : ndarray of int
        Stream index of each decision window's last sample.
    t0 : float
        Time of the stream's first sample (s).
    event : (str, float)
        The event's label (at most 9 characters) and its horizon, the longest stretch of its
        decisions (s).
    times : (float, float, float)
        The event, the robot's answer, the end of the answer's effect (s; ``inf``: never).
    collision_times : sequence of float
        Ground-truth collision times (s).
    window : int, default :data:`WINDOW`

    Returns
    -------
    ndarray of str
        ``"collision"``, ``event``, ``"noise"`` or ``""`` (ignored).

    Examples
    --------
    >>> idx = np.array([1039, 1059, 1079, 1099])
    >>> label_event_decisions(idx, 0.001, ("released", 0.03), (1.06, math.inf, math.inf),
    ...                       []).tolist()
    ['noise', 'released', 'released', '']
    """
    label, horizon = event
    if not label or len(label) > 9:
        raise ValueError(f"event must be a label of 1-9 characters, got {label!r}")
    idx = np.asarray(decision_index, dtype=np.int64)
    labels = np.full(idx.shape, "noise", dtype="<U9")
    for c in collision_times:
        ci = _index(c, t0)
        labels[(idx >= ci) & (idx < ci + COLLISION_HOLD * SAMPLE_RATE_HZ)] = "collision"
    gi, ri, ei = (_index(t, t0) for t in times)
    labels[(idx >= gi) & (idx <= ri)] = label
    labels[(idx > gi + horizon * SAMPLE_RATE_HZ) & (idx <= ri)] = IGNORED
    labels[(idx > ri) & (idx - (window - 1) <= ei)] = IGNORED
    return labels


def grasp_time(secure_grasp_time: float, share_times: NDArray[Any], shares: NDArray[Any]) -> float:
    """``t_grasp = max(secure_grasp_time, first time load_share >= GRASP_SHARE)`` (s; ``inf``
    if either never happens); ``shares`` are the load shares at the ``share_times`` (each
    period's last sample)."""
    reached = np.flatnonzero(np.asarray(shares) >= GRASP_SHARE)
    first = float(share_times[reached[0]]) if reached.size else math.inf
    return max(float(secure_grasp_time), first)
