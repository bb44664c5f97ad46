"""The ring buffer of the last window and the decision clock, shared by the streaming detectors.

A :class:`DecisionRing` keeps the last ``n_samples`` samples of each channel and counts the
samples received since :meth:`~DecisionRing.reset`. A decision is due whenever that count is a
multiple of ``hop`` (the sample rate divided by the decision rate) and, with ``warmup="wait"``,
at least ``n_samples``; with ``warmup="pad"`` the buffer starts filled with the first sample
after a reset and decisions are due from the first multiple of ``hop`` on.

Each sample is written twice, at ``i`` and ``i + n_samples``, so the last window is always the
contiguous slice ``[pos, pos + n_samples)`` of a ``(n_channels, 2 * n_samples)`` array: a
decision reads a view, never a gathered copy.
:class:`~handover_gym.detectors.streaming.StreamingDetector` and
:class:`~handover_gym.detectors.window_stream.WindowStreamingDetector` feed their signals
through one and decide on the windows it yields.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["DecisionRing", "decision_hop"]

_Float = NDArray[np.float64]


def decision_hop(sample_rate_hz: float, rate_hz: float) -> int:
    """Samples between decisions: ``sample_rate_hz / rate_hz``, which must be an integer >= 1.

    Raises
    ------
    ValueError
        The rate does not divide the sample rate (the message names both).

    Examples
    --------
    >>> decision_hop(1000.0, 50.0)
    20
    """
    rate = float(rate_hz)
    hop = float(sample_rate_hz) / rate if rate > 0 else math.inf
    if not math.isfinite(hop) or hop < 1 or abs(hop - round(hop)) > 1e-9:
        raise ValueError(
            f"rate_hz={rate_hz!r} must divide the sample rate {sample_rate_hz} Hz "
            "(e.g. 50, 100, 250, 500, 1000)"
        )
    return round(hop)


class DecisionRing:
    """The last ``n_samples`` samples of ``n_channels`` signals and the decision clock.

    Parameters
    ----------
    n_channels : int
        Signals per sample.
    n_samples : int
        Window length (samples).
    hop : int
        Samples between decisions.
    warmup : {"wait", "pad"}, default "wait"
        ``"wait"``: no decision before a whole window has arrived; ``"pad"``: the buffer starts
        filled with the first sample after :meth:`reset`.

    Attributes
    ----------
    count : int
        Samples received since the last :meth:`reset` (the decision clock).

    Examples
    --------
    Windows of 4 samples, a decision every 2 samples; 7 samples fed in one call:

    >>> ring = DecisionRing(1, 4, hop=2)
    >>> [(end, w.tolist()) for end, w in ring.feed(np.arange(7.0)[None, :])]
    [(3, [[0.0, 1.0, 2.0, 3.0]]), (5, [[2.0, 3.0, 4.0, 5.0]])]
    >>> ring.count, ring.window().tolist()
    (7, [[3.0, 4.0, 5.0, 6.0]])
    """

    def __init__(
        self, n_channels: int, n_samples: int, hop: int, warmup: Literal["wait", "pad"] = "wait"
    ) -> None:
        if int(n_channels) < 1 or int(n_samples) < 1 or int(hop) < 1:
            raise ValueError(
                f"n_channels, n_samples and hop must be >= 1, got {n_channels!r}, "
                f"{n_samples!r}, {hop!r}"
            )
        if warmup not in ("wait", "pad"):
            raise ValueError(f"warmup must be 'wait' or 'pad', got {warmup!r}")
        self.n_channels = int(n_channels)
        self.n_samples = int(n_samples)
        self.hop = int(hop)
        self.warmup = warmup
        self.reset()

    def reset(self) -> None:
        """Forget all samples."""
        self._buf = np.zeros((self.n_channels, 2 * self.n_samples))
        self._pos = 0
        self.count = 0

    def copy(self) -> DecisionRing:
        """An independent ring with the same contents and clock."""
        new = DecisionRing(self.n_channels, self.n_samples, self.hop, self.warmup)
        new._buf = self._buf.copy()
        new._pos, new.count = self._pos, self.count
        return new

    def window(self) -> _Float:
        """The last ``n_samples`` samples, shape (n_channels, n_samples) (a view)."""
        return self._buf[:, self._pos : self._pos + self.n_samples]

    def feed(self, sig: _Float) -> Iterator[tuple[int, _Float]]:
        """Append signals ``(n_channels, k)``, oldest first; yield every decision due in them.

        Yields
        ------
        end : int
            Index into ``sig`` of the decision window's last sample.
        window : ndarray, shape (n_channels, n_samples)
            A view of the buffer, valid until the generator is resumed.
        """
        n, hop, buf = self.n_samples, self.hop, self._buf
        total = sig.shape[1]
        if total and self.count == 0 and self.warmup == "pad":
            buf[:] = sig[:, :1]
        pos = 0
        while pos < total:
            k = min(total - pos, hop - self.count % hop, n)
            p0 = self._pos
            first = min(k, n - p0)  # up to the end of the ring, then wrap to its start
            chunk = sig[:, pos : pos + first]
            buf[:, p0 : p0 + first] = chunk
            buf[:, p0 + n : p0 + n + first] = chunk
            if first < k:
                chunk = sig[:, pos + first : pos + k]
                buf[:, : k - first] = chunk
                buf[:, n : n + k - first] = chunk
            self._pos = p1 = (p0 + k) % n
            self.count += k
            pos += k
            if self.count % hop == 0 and (self.count >= n or self.warmup == "pad"):
                yield pos - 1, buf[:, p1 : p1 + n]
