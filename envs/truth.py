"""HandOver-v1's extra ground truth: the load moving to the partner, and the arm's reaction.

Both trackers are fed one control period of physics samples at a time (vectorised over the
samples) and keep first-crossing times; times are NaN until the event happens.

>>> t = LoadTracker(weight=5.0)
>>> t.update(np.array([0.01, 0.02, 0.03]), np.array([0.0, 2.6, 5.0]))
>>> t.times()
(0.02, 0.02, 0.02, 0.03)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import KTH_GIVER_RELEASE_SHARE

FloatArray = NDArray[np.float64]

#: The load-transfer onset: the partner carries this share of the weight (5 %).
ONSET_SHARE = 0.05
#: The shares whose first crossing times are reported (10 / 50 / 90 %).
REPORTED_SHARES = (0.10, 0.50, 0.90)
#: The share the KTH giver let go at (its grip below 2 N, ``docs/calibration.md``): when a
#: human-like release completes.
HUMAN_RELEASE_SHARE = KTH_GIVER_RELEASE_SHARE
#: The arm is at rest when no joint set-point moves faster than this (rad/s).
REST_SPEED = 1e-3

NAN = math.nan


class LoadTracker:
    """The partner's share of the object's weight over time and its crossing times.

    Parameters
    ----------
    weight : float
        The object's weight (N).
    """

    def __init__(self, weight: float) -> None:
        if not weight > 0:
            raise ValueError(f"weight must be > 0 N, got {weight!r}")
        self.weight = float(weight)
        self.share = 0.0
        self._levels = np.array((ONSET_SHARE, *REPORTED_SHARES, HUMAN_RELEASE_SHARE))
        self._crossed = np.full(self._levels.size, NAN)
        self._lowest_todo = float(self._levels.min())  # no crossing below this share

    def update(self, times: FloatArray, lift: FloatArray) -> None:
        """One period: sample times (s) and the partner's upward force on the object (N)."""
        weight = self.weight
        self.share = float(lift[-1] / weight)
        # max(lift / w) == max(lift) / w (rounded division by w > 0 is monotonic): most
        # periods cross nothing, and this skips the per-level comparison
        if float(lift.max()) / weight < self._lowest_todo:  # NaN: the full check below
            return
        share = lift / weight
        todo = np.isnan(self._crossed)
        if not todo.any():
            return
        above = share[None, :] >= self._levels[todo, None]  # (levels, samples)
        hit = above.any(axis=1)
        first = times[np.argmax(above, axis=1)]
        idx = np.flatnonzero(todo)[hit]
        self._crossed[idx] = first[hit]
        left = self._levels[np.isnan(self._crossed)]
        self._lowest_todo = float(left.min()) if left.size else math.inf

    def times(self) -> tuple[float, float, float, float]:
        """Onset, 10 %, 50 % and 90 % crossing times (s; NaN until reached)."""
        c = self._crossed
        return float(c[0]), float(c[1]), float(c[2]), float(c[3])

    def human_release_time(self) -> float:
        """When the share first reached :data:`HUMAN_RELEASE_SHARE` (s; NaN until then)."""
        return float(self._crossed[4])


class ReactionTracker:
    """When the arm comes to rest after an obstacle hit, and how far the pinch point travels.

    Only a reaction counts: the time at rest is the first sample, after the first obstacle
    hit and after a stop or retract command, at which no joint set-point moves faster than
    :data:`REST_SPEED`. The travel is the pinch point's path length from the hit to that
    sample.
    """

    def __init__(self, dt: float) -> None:
        self.dt = float(dt)
        self.hit_time = NAN
        self.rest_time = NAN
        self.travel = 0.0
        self._last_q: FloatArray | None = None
        self._last_pinch: FloatArray | None = None

    def update(
        self,
        times: FloatArray,
        setpoints: FloatArray,
        pinch: FloatArray,
        hit_time: float | None,
        reaction_time: float | None,
    ) -> None:
        """One period: sample times, joint set-points (n, 7), pinch positions (n, 3), the first
        obstacle hit and the first stop/retract command so far (s or None)."""
        q_prev = setpoints[:1] if self._last_q is None else self._last_q[None, :]
        p_prev = pinch[:1] if self._last_pinch is None else self._last_pinch[None, :]
        self._last_q, self._last_pinch = setpoints[-1].copy(), pinch[-1].copy()
        if hit_time is None or not math.isnan(self.rest_time):
            return
        self.hit_time = hit_time
        steps = np.linalg.norm(np.diff(pinch, axis=0, prepend=p_prev), axis=1)
        after = times > hit_time
        speed = np.abs(np.diff(setpoints, axis=0, prepend=q_prev)).max(axis=1) / self.dt
        resting = after & (speed < REST_SPEED)
        if reaction_time is not None:
            resting &= times > reaction_time
        else:
            resting[:] = False
        if resting.any():
            k = int(np.argmax(resting))
            self.rest_time = float(times[k])
            self.travel += float(steps[: k + 1][after[: k + 1]].sum())
        else:
            self.travel += float(steps[after].sum())

    def travel_after_hit(self) -> float:
        """Path length (m) from the hit to rest; NaN until the arm is at rest."""
        return self.travel if not math.isnan(self.rest_time) else NAN


__all__ = ["ONSET_SHARE", "REPORTED_SHARES", "REST_SPEED", "LoadTracker", "ReactionTracker"]
