"""The observation history a learned policy's network reads: the last ``k`` observations.

A scripted release reads more than one control period: the detector-trigger waits for a
*grasp* call four periods in a row and then for the load-share gate, the Receive rule reads
three. A feed-forward network fed one observation cannot count such a streak, and a clone of
those rules fails where it must count (``docs/reports/policy-selection/wide``). The usual
remedy for a Markov policy on a partially observed task is to feed it a window of past
observations (frame stacking: Mnih et al. 2015; SB3's ``VecFrameStack``).

:class:`ObservationHistory` is that window, written once and used wherever the network
reads: the trainer's env wrapper (``handover_gym.evaluation.training``), the warm start's
demonstrations and :class:`~handover_gym.policies.learned.LearnedPolicy` when it acts, so
what the network sees in training is what it sees when it plays. The window is the ``k``
newest frames, oldest first, concatenated (``k * frame`` entries, float32); after a reset it
is filled with copies of the first frame (Gymnasium's ``FrameStackObservation`` padding
``"reset"``). The action gates read the newest frame only (:func:`newest_frame`), never the
window. A policy card's ``history`` field holds ``k`` (absent: 1, one frame, no window).

>>> h = ObservationHistory(3, 2)
>>> h.push(np.array([1.0, 2.0])).tolist()
[1.0, 2.0, 1.0, 2.0, 1.0, 2.0]
>>> h.push(np.array([3.0, 4.0])).tolist()
[1.0, 2.0, 1.0, 2.0, 3.0, 4.0]
>>> newest_frame(h.push(np.array([5.0, 6.0])), 2).tolist()
[5.0, 6.0]
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = [
    "HISTORY_MAX",
    "ObservationHistory",
    "check_history",
    "newest_frame",
    "stacked_space",
]

#: Most frames a window may hold (0.32 s at HandOver's 50 Hz control rate).
HISTORY_MAX = 16


def check_history(value: Any, what: str = "history") -> int:
    """``value`` as a window length: an int in ``[1, HISTORY_MAX]``, else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{what} must be an int in [1, {HISTORY_MAX}], got {value!r}")
    if not 1 <= int(value) <= HISTORY_MAX:
        raise ValueError(f"{what} must be an int in [1, {HISTORY_MAX}], got {value!r}")
    return int(value)


def stacked_space(frame: spaces.Box, frames: int) -> spaces.Box:
    """The window's space: ``frame``'s bounds tiled ``frames`` times (a 1-D ``Box``).

    >>> stacked_space(spaces.Box(-1.0, 1.0, (2,)), 3).shape
    (6,)
    """
    frames = check_history(frames)
    if not isinstance(frame, spaces.Box) or len(frame.shape) != 1:
        raise ValueError(f"a window stacks 1-D Box observations, got {frame!r}")
    return spaces.Box(
        low=np.tile(frame.low, frames), high=np.tile(frame.high, frames), dtype=frame.dtype
    )


def newest_frame(window: np.ndarray, frame_size: int) -> np.ndarray:
    """The newest frame of a window (its last ``frame_size`` entries; batches too)."""
    return np.asarray(window)[..., -frame_size:]


class ObservationHistory:
    """The last ``frames`` observations of one episode, oldest first.

    Parameters
    ----------
    frames : int
        Window length ``k`` (1 passes every observation through unchanged).
    frame_size : int
        Entries of one observation.
    """

    def __init__(self, frames: int, frame_size: int) -> None:
        self.frames = check_history(frames)
        if isinstance(frame_size, bool) or not isinstance(frame_size, int) or frame_size < 1:
            raise ValueError(f"frame_size must be an int >= 1, got {frame_size!r}")
        self.frame_size = frame_size
        self._window: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Entries of the window (``frames * frame_size``)."""
        return self.frames * self.frame_size

    def reset(self) -> None:
        """Forget the episode: the next :meth:`push` fills the window with its frame."""
        self._window = None

    def push(self, observation: np.ndarray) -> np.ndarray:
        """Add the newest observation ``(frame_size,)``; return the window ``(size,)``
        (a copy). Another shape is a ``ValueError``."""
        frame = np.asarray(observation, dtype=np.float32)
        if frame.shape != (self.frame_size,):
            raise ValueError(
                f"an observation history of {self.frame_size}-entry frames takes one "
                f"observation of shape ({self.frame_size},) at a time, got shape {frame.shape}"
            )
        if self._window is None:
            self._window = np.tile(frame, self.frames)
        else:
            self._window = np.concatenate([self._window[self.frame_size :], frame])
        return self._window.copy()
