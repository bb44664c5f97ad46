"""The human partner's force behaviour, calibrated: measured on KTH, spread from the literature.

Three parts, all pure (no MuJoCo):

1. **Measurements on the bundled KTH-RPL human-to-human hand-over** (Khanna et al. 2023; one
   baton hand-over, 120 Hz; :func:`load_kth`, :func:`measure_kth`). How each figure is taken
   is in the function's docstring and in ``docs/calibration.md``.
2. **A partner force profile** (:class:`PartnerForceProfile`) drawn once per scenario by
   :func:`sample_partner_forces` from distributions whose centre is the KTH figure and whose
   spread is stated per constant (the literature searched gives qualitative findings, not
   spreads we could read: see the constants' comments and the docs).
3. **Pure profile functions** the env uses as the partner's commands: :func:`grip_force`
   (N, the taker's grip) and :func:`load_share` (the share of the object's weight the partner
   carries), both of time since the partner's grip onset, vectorised, smooth and monotone
   where they should be.

Plus the datasheet figures the HandOver-v1 world needs (gripper opening speed, obstacle
masses and friction), each with its source or an explicit "no source found".

Time origin: the partner's **grip onset** is when its grip force reaches
:data:`GRIP_ONSET_FRACTION` of its peak: on KTH the 2 N threshold of the design card, which is
5.2 % of the 38.3 N peak; a fraction makes the origin independent of the object's weight.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from handover_gym.envs.realdata import data_dir
from handover_gym.envs.spaces import GRAVITY

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# 1. The KTH recording
# --------------------------------------------------------------------------------------------

#: Sample rate of the KTH recording, Hz (its ``Readme_description_handover.txt``: 801 rows
#: "@120 Hz = 6.675 seconds").
KTH_RATE_HZ = 120.0

#: Mass of the KTH baton in the "normal baton" setting, kg. Source: the dataset's README
#: (github.com/paragkhanna1/dataset: "Setting1- Normal baton transfer - 0.8 kg baton"); the
#: bundled sample is a normal-baton hand-over (its taker grip and load swing fit 0.8 kg, not the
#: 1.8 kg heavy baton).
KTH_BATON_MASS_KG = 0.8

#: Grip force that counts as gripping, N (the design card's 2 N threshold).
GRIP_THRESHOLD_N = 2.0

#: Taker grip that counts as first touch, N: twice the largest taker reading while nobody
#: touches its side (0.58 N over 0-2.9 s of the sample).
CONTACT_THRESHOLD_N = 1.0


class KthRecording(NamedTuple):
    """The KTH sample: time (n,) s and the three wrenches (n, 6) (N, N·m), baton pose (n, 7).

    The grip sensors' z axis points into the handle, so grip force is ``-Fz``.
    """

    t: FloatArray
    taker: FloatArray
    giver: FloatArray
    interaction: FloatArray
    pose: FloatArray

    @property
    def taker_grip(self) -> FloatArray:
        """Taker's grip force, N (``-Fz`` of its grip sensor)."""
        return -self.taker[:, 2]

    @property
    def giver_grip(self) -> FloatArray:
        """Giver's grip force, N."""
        return -self.giver[:, 2]


def load_kth(folder: Path | None = None) -> KthRecording:
    """Read the bundled KTH hand-over sample (or the same files in ``folder``)."""
    root = data_dir("kth-handover-sample") if folder is None else Path(folder)

    def read(name: str) -> FloatArray:
        return np.loadtxt(root / name, delimiter=",", skiprows=1, dtype=np.float64)

    taker = read("Wrench_taker_saved.csv")
    t = np.arange(taker.shape[0]) / KTH_RATE_HZ
    return KthRecording(
        t,
        taker,
        read("Wrench_giver_saved.csv"),
        read("Wrench_interaction_saved.csv"),
        read("baton_pose_saved.csv"),
    )


def first_crossing(
    t: FloatArray, x: FloatArray, level: float, *, after: float = -math.inf, rising: bool = True
) -> float:
    """Time of the first sample at or after ``after`` with ``x > level`` (``x < level`` if not
    ``rising``); NaN if none. Sample times, no interpolation.

    >>> first_crossing(np.arange(5.0), np.array([0, 1, 3, 5, 2.0]), 2.0)
    2.0
    """
    ok = (t >= after) & ((x > level) if rising else (x < level))
    idx = np.flatnonzero(ok)
    return float(t[idx[0]]) if idx.size else math.nan


def rise_times(
    t: FloatArray, x: FloatArray, start: float, lo: float = 0.1, hi: float = 0.9
) -> tuple[float, float, float]:
    """Times (s) at which ``x`` first exceeds ``lo`` and ``hi`` of its peak after ``start``,
    and the peak value.

    >>> rise_times(np.arange(11.0), np.minimum(np.arange(11.0), 5.0), 0.0)
    (1.0, 5.0, 5.0)
    """
    seg = t >= start
    peak = float(np.max(x[seg]))
    return (
        first_crossing(t, x, lo * peak, after=start),
        first_crossing(t, x, hi * peak - 1e-12, after=start),
        peak,
    )


def window_mean(t: FloatArray, x: FloatArray, start: float, stop: float) -> FloatArray:
    """Mean of ``x`` (n, ...) over samples with ``start <= t < stop``."""
    sel = (t >= start) & (t < stop)
    if not sel.any():
        raise ValueError(f"no samples in [{start}, {stop}) s")
    return np.asarray(np.mean(x[sel], axis=0))


#: Windows, relative to the taker's grip onset (s), for the interaction sensor's levels before
#: (giver carries all) and after (taker carries all) the transfer.
SHARE_BEFORE_WINDOW_S = (-0.3, -0.1)
SHARE_AFTER_WINDOW_S = (0.6, 1.0)


def load_share_from_interaction(
    t: FloatArray,
    force: FloatArray,
    onset: float,
    before: tuple[float, float] = SHARE_BEFORE_WINDOW_S,
    after: tuple[float, float] = SHARE_AFTER_WINDOW_S,
) -> tuple[FloatArray, float]:
    """The taker's share of the load (n,) from the interaction sensor's force (n, 3).

    The interaction sensor sits between the giver's and the taker's handles: while the giver
    carries the baton it holds up the taker's half, afterwards the giver's half, in the other
    direction. The share is the force's projection on the change between the two levels (mean
    over ``before`` and ``after``, relative to ``onset``), scaled so the levels are 0 and 1.
    Returns the share and the size of the change (N).
    """
    f0 = window_mean(t, force, onset + before[0], onset + before[1])
    f1 = window_mean(t, force, onset + after[0], onset + after[1])
    d = f1 - f0
    swing = float(np.linalg.norm(d))
    return (force - f0) @ d / (swing * swing), swing


def share_crossings(
    t: FloatArray, share: FloatArray, start: float, levels: tuple[float, ...] = (0.1, 0.5, 0.9)
) -> tuple[float, ...]:
    """Times (s, relative to ``start``) the share first reaches each level at or after
    ``start - 0.2`` s (the transfer may begin slightly before the grip onset)."""
    return tuple(first_crossing(t, share, lv - 1e-12, after=start - 0.2) - start for lv in levels)


#: Window (s, relative to the taker's onset) over which the giver's holding grip is taken.
GIVER_HOLD_WINDOW_S = (-0.6, -0.2)
#: Fall below the giver's holding grip (N) that marks the start of its release.
GIVER_DECLINE_DROP_N = 2.0
#: Window (s, relative to the taker's onset) of the taker's steady grip after its peak.
TAKER_HOLD_WINDOW_S = (0.8, 1.3)


class KthMeasurements(NamedTuple):
    """Figures read off the KTH sample (times in s; forces in N). See :func:`measure_kth`."""

    taker_onset_s: float
    taker_contact_s: float
    giver_decline_s: float
    giver_offset_s: float
    grip_t10_s: float
    grip_t90_s: float
    grip_rise_s: float
    grip_mean_rate_n_per_s: float
    grip_peak_rate_n_per_s: float
    peak_grip_n: float
    weight_n: float
    peak_ratio: float
    hold_grip_n: float
    hold_ratio: float
    load_t10_s: float
    load_t50_s: float
    load_t90_s: float
    giver_release_share: float
    giver_release_ramp_s: float
    interaction_swing_n: float
    giver_hold_n: float
    giver_hold_ratio: float


def measure_kth(rec: KthRecording | None = None) -> KthMeasurements:
    """Every figure the partner is calibrated to, measured on the KTH sample.

    - ``taker_onset_s``: first sample with taker grip > :data:`GRIP_THRESHOLD_N`.
    - ``taker_contact_s``: first sample with taker grip > :data:`CONTACT_THRESHOLD_N`.
    - ``giver_decline_s``: first sample after the hold window where the giver's grip is
      :data:`GIVER_DECLINE_DROP_N` below its median over :data:`GIVER_HOLD_WINDOW_S`.
    - ``giver_offset_s``: first sample after the taker's onset with giver grip < 2 N.
    - ``grip_t10_s``, ``grip_t90_s``: taker grip first above 10 % / 90 % of its peak after the
      onset; ``grip_rise_s`` their difference; ``grip_mean_rate_n_per_s`` = 0.8 peak / rise;
      ``grip_peak_rate_n_per_s``: largest one-sample increase times 120 Hz (the design card's
      "about 180 N/s").
    - ``weight_n``: :data:`KTH_BATON_MASS_KG` times g (dataset README); ``peak_ratio``,
      ``hold_ratio``: peak and steady grip (mean over :data:`TAKER_HOLD_WINDOW_S`) over it.
    - ``load_t*_s``: times after the onset at which :func:`load_share_from_interaction` first
      reaches 10 / 50 / 90 %; ``giver_release_share``: the share at ``giver_offset_s``;
      ``giver_release_ramp_s``: ``giver_offset_s - giver_decline_s``, the giver's release;
      ``interaction_swing_n``: the size of the interaction force's change (a cross-check of the
      weight: the sensor does not carry its own mass nor the handles' mounts);
    - ``giver_hold_n``: the giver's holding grip, its median over :data:`GIVER_HOLD_WINDOW_S`
      (the level its decline is measured from); ``giver_hold_ratio``: that over the weight
      (Receive-v0's giver grips with it, ``envs/giver.py``).
    """
    rec = load_kth() if rec is None else rec
    t, taker, giver = rec.t, rec.taker_grip, rec.giver_grip
    onset = first_crossing(t, taker, GRIP_THRESHOLD_N)
    contact = first_crossing(t, taker, CONTACT_THRESHOLD_N)
    hold_g = float(
        np.median(
            giver[(t >= onset + GIVER_HOLD_WINDOW_S[0]) & (t < onset + GIVER_HOLD_WINDOW_S[1])]
        )
    )
    decline = first_crossing(
        t, giver, hold_g - GIVER_DECLINE_DROP_N, after=onset + GIVER_HOLD_WINDOW_S[1], rising=False
    )
    offset = first_crossing(t, giver, GRIP_THRESHOLD_N, after=onset, rising=False)
    t10, t90, peak = rise_times(t, taker, onset)
    rise = t90 - t10
    seg = t >= onset
    peak_rate = float(np.max(np.diff(taker[seg]))) * KTH_RATE_HZ
    weight = KTH_BATON_MASS_KG * GRAVITY
    hold = float(
        window_mean(t, taker, onset + TAKER_HOLD_WINDOW_S[0], onset + TAKER_HOLD_WINDOW_S[1])
    )
    share, swing = load_share_from_interaction(t, rec.interaction[:, :3], onset)
    l10, l50, l90 = share_crossings(t, share, onset)
    release_share = float(share[np.searchsorted(t, offset)])
    return KthMeasurements(
        taker_onset_s=onset,
        taker_contact_s=contact,
        giver_decline_s=decline,
        giver_offset_s=offset,
        grip_t10_s=t10,
        grip_t90_s=t90,
        grip_rise_s=rise,
        grip_mean_rate_n_per_s=0.8 * peak / rise,
        grip_peak_rate_n_per_s=peak_rate,
        peak_grip_n=peak,
        weight_n=weight,
        peak_ratio=peak / weight,
        hold_grip_n=hold,
        hold_ratio=hold / weight,
        load_t10_s=l10,
        load_t50_s=l50,
        load_t90_s=l90,
        giver_release_share=release_share,
        giver_release_ramp_s=offset - decline,
        interaction_swing_n=swing,
        giver_hold_n=hold_g,
        giver_hold_ratio=hold_g / weight,
    )


class KthTug(NamedTuple):
    """The KTH hand-over's tug-of-war: the interaction force beyond the load's transfer."""

    peak_n: float  # largest deviation while both hold (taker's first touch to giver's offset)
    peak_s: float  # when (s)
    median_n: float  # median deviation over the same span
    floor_n: float  # the largest deviation before anybody touches (the sensor's own)
    weight_n: float  # the baton's weight


def measure_kth_tug(rec: KthRecording | None = None) -> KthTug:
    """How hard the KTH partners pulled against each other beyond passing the load.

    The interaction sensor between the two handles reads ``f0`` while the giver carries the
    baton and ``f0 + d`` once the taker does (:func:`load_share_from_interaction`'s levels);
    a pure transfer of the load reads ``f0 + share d`` with the share in [0, 1]. The tug is
    the norm of the reading's deviation from that, ``|f - f0 - clip(share, 0, 1) d|``: the
    partners' pull on each other (and the baton's acceleration), the simulated partner's
    force on the object beyond its share of the weight (``EpisodeTruth.tug_peak``). Taken
    from the taker's first touch to the giver's grip below 2 N; ``floor_n`` is the same
    deviation's largest value in the samples before the taker's first touch less 0.5 s.

    >>> tug = measure_kth_tug()
    >>> round(tug.peak_n, 2), round(tug.peak_n / tug.weight_n, 2), round(tug.floor_n, 2)
    (1.96, 0.25, 1.26)
    """
    rec = load_kth() if rec is None else rec
    m = measure_kth(rec)
    t, force = rec.t, rec.interaction[:, :3]
    onset = m.taker_onset_s
    f0 = window_mean(t, force, onset + SHARE_BEFORE_WINDOW_S[0], onset + SHARE_BEFORE_WINDOW_S[1])
    f1 = window_mean(t, force, onset + SHARE_AFTER_WINDOW_S[0], onset + SHARE_AFTER_WINDOW_S[1])
    d = f1 - f0
    share, _ = load_share_from_interaction(t, force, onset)
    deviation = np.linalg.norm(force - f0 - np.clip(share, 0.0, 1.0)[:, None] * d, axis=1)
    both = (t >= m.taker_contact_s) & (t <= m.giver_offset_s)
    k = int(np.argmax(np.where(both, deviation, -np.inf)))
    return KthTug(
        peak_n=float(deviation[k]),
        peak_s=float(t[k]),
        median_n=float(np.median(deviation[both])),
        floor_n=float(deviation[t < m.taker_contact_s - 0.5].max()),
        weight_n=m.weight_n,
    )


# --------------------------------------------------------------------------------------------
# 2. Calibrated distributions (centre = KTH measurement, spread stated)
# --------------------------------------------------------------------------------------------
# Literature (read this session through the search tool; see docs/calibration.md):
# - Mason & MacKenzie 2005 (Exp Brain Res 163:173-187), abstract: the passer's grip forces and
#   grip/load ratios "were variable on a trial-to-trial basis"; passers time the start of
#   their release by vision, both partners coordinate the transfer rate by touch. No numeric
#   spread could be read (full text not in the sources searched).
# - Chan et al. 2012 (HRI'12, pp. 9-16), abstract: giver and receiver use a similar grip-vs-load
#   strategy; the giver is responsible for the object's safety, the receiver for efficiency.
#   No numbers read.
# - Controzzi et al. 2018 (Exp Brain Res 236:3363-3377), abstract: the passer starts releasing
#   "in synchrony with the collision with the receiver", and the passer's speed of release is
#   correlated with the receiver's reaching speed. No numbers read. On KTH the giver's grip
#   starts falling 0.083 s before the taker's 2 N onset, at the taker's first touch (1 N),
#   consistent with it.
# - Kopnarski et al. 2023 (Front. Psychol. 14:1147296), systematic review of nine studies:
#   four phases (reach and grasp, object transport, object transfer, end of handover); the
#   start of release is feedforward, the release itself feedback-controlled. No spreads read.
# So every spread below is OUR stated choice around the single KTH trial ("one trial: use it
# for shapes and orders of magnitude"), written as a log-normal (median, log-sd) unless noted.

#: Share of the load the partner carries when the KTH giver lets go (grip < 2 N): 0.616. The
#: physically grounded release point for a wrist-only policy ("sensor-limited oracle").
KTH_GIVER_RELEASE_SHARE = 0.616
#: Duration of the KTH giver's release, s: grip falling from hold - 2 N to < 2 N, 0.392 s
#: (:func:`measure_kth`; the design card's "release itself a 0.39 s ramp", docs/calibration.md).
KTH_GIVER_RELEASE_RAMP_S = 0.392

#: Taker grip rise 10 -> 90 %, s: median = KTH 0.425 s (measure_kth), log-sd 0.25 (stated).
GRIP_RISE_S = (0.425, 0.25)
#: Peak grip / object weight: median = KTH 38.3 N / 7.85 N = 4.88, log-sd 0.30 (stated; wider
#: than the timing because Mason & MacKenzie 2005 report grip/load ratios variable trial to
#: trial).
PEAK_GRIP_RATIO = (4.88, 0.30)
#: Steady grip after the peak / peak: KTH 34.3 / 38.3 = 0.90; normal, sd 0.05, clipped to
#: [0.6, 1.0] (stated).
HOLD_OVER_PEAK = (0.90, 0.05)
#: Load share 50 % time after grip onset, s: median = KTH 0.267 s, log-sd 0.25 (stated).
LOAD_T50_S = (0.267, 0.25)
#: 10 % time / 50 % time: KTH 0.075 / 0.267 = 0.28, log-sd 0.30 (stated), clipped to
#: [0.05, 0.8].
LOAD_T10_OVER_T50 = (0.28, 0.30)
#: 90 % time / 50 % time: KTH 0.492 / 0.267 = 1.84, log-sd 0.12 (stated), clipped to
#: [1.2, 3.0].
LOAD_T90_OVER_T50 = (1.84, 0.12)
#: First touch -> grip onset, s: KTH 3.208 - 3.125 = 0.083 s, log-sd 0.30 (stated).
CONTACT_TO_GRIP_S = (0.083, 0.30)
#: Pull on the object when the robot does not let go, N. NO SOURCE FOUND (neither KTH, whose
#: giver lets go, nor the abstracts read give one): a design value of the order of the object's
#: weight, median 5 N, log-sd 0.4.
PULL_FORCE_N = (5.0, 0.40)
#: Time after the load is taken (90 %) before the partner starts pulling, s. NO SOURCE FOUND:
#: design value, median 0.3 s, log-sd 0.3.
PULL_DELAY_S = (0.3, 0.30)
#: Time after first touch at which a partner whose grasp is not answered gives up, s. NO SOURCE
#: FOUND: design value, median 2.0 s, log-sd 0.25.
GIVE_UP_S = (2.0, 0.25)
#: Exponent of the partner's pace on all durations (time scale = pace ** exponent, pace = reach
#: duration / normal reach). Controzzi et al. 2018 report release speed correlated with reach
#: speed (no slope read); 0.5 is our stated choice (a fast partner, pace 0.65, grips in 0.81 x
#: the normal time).
PACE_EXPONENT = 0.5

#: Grip onset as a fraction of the peak grip: KTH 2 N / 38.3 N (design card threshold).
GRIP_ONSET_FRACTION = 2.0 / 38.3
#: Duration of the fall from the peak to the steady grip, s (KTH: peak at onset + 0.59 s,
#: steady from about onset + 0.8 s; 0.3 s, stated).
GRIP_SETTLE_S = 0.3


def _smoothstep(u: FloatArray) -> FloatArray:
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _smoothstep_inverse(y: float) -> float:
    """``u`` with ``_smoothstep(u) == y`` (bisection; ``y`` in [0, 1])."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(_smoothstep(np.array(mid))) < y:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


_U_ONSET = _smoothstep_inverse(GRIP_ONSET_FRACTION)
_U10 = _smoothstep_inverse(0.1)
_U90 = _smoothstep_inverse(0.9)


@dataclass(frozen=True)
class PartnerForceProfile:
    """One partner's hand-over forces: drawn once per scenario, then fixed.

    Times are relative to the partner's grip onset (see the module docstring) unless named.

    Attributes
    ----------
    grip_rise_s : float
        Grip force 10 -> 90 % of its peak, s.
    peak_grip_ratio : float
        Peak grip force / the object's weight.
    hold_over_peak : float
        Steady grip after the peak / peak grip.
    load_t10_s, load_t50_s, load_t90_s : float
        Times after grip onset at which the partner carries 10 / 50 / 90 % of the weight, s.
    contact_to_grip_s : float
        First touch -> grip onset, s (the partner's reaction).
    pull_force_n : float
        Pull on the object once the partner carries the load but the robot still holds it, N.
    pull_delay_s : float
        Time after the 90 % load point before the pull starts, s.
    give_up_s : float
        Time after first touch at which an unanswered partner gives up, s.
    """

    grip_rise_s: float
    peak_grip_ratio: float
    hold_over_peak: float
    load_t10_s: float
    load_t50_s: float
    load_t90_s: float
    contact_to_grip_s: float
    pull_force_n: float
    pull_delay_s: float
    give_up_s: float

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"PartnerForceProfile.{name} must be finite and > 0, got {value!r}"
                )
        if not self.load_t10_s < self.load_t50_s < self.load_t90_s:
            raise ValueError(
                "PartnerForceProfile load times must increase: "
                f"{self.load_t10_s}, {self.load_t50_s}, {self.load_t90_s}"
            )
        if self.hold_over_peak > 1.0:
            raise ValueError(f"hold_over_peak must be <= 1, got {self.hold_over_peak}")

    @property
    def grip_ramp_s(self) -> float:
        """Duration of the whole grip rise from zero to the peak, s."""
        return self.grip_rise_s / (_U90 - _U10)

    @property
    def grip_start_s(self) -> float:
        """When the grip leaves zero, relative to the grip onset (negative), s."""
        return -_U_ONSET * self.grip_ramp_s

    @property
    def grip_peak_time_s(self) -> float:
        """When the grip peaks, relative to the grip onset, s."""
        return self.grip_start_s + self.grip_ramp_s

    @property
    def load_start_s(self) -> float:
        """When the load starts moving to the partner, relative to the grip onset, s."""
        return self.load_t10_s - 0.5 * (self.load_t50_s - self.load_t10_s)

    @property
    def load_end_s(self) -> float:
        """When the partner carries the whole load, relative to the grip onset, s."""
        return self.load_t90_s + 0.5 * (self.load_t90_s - self.load_t50_s)

    def hold_force_n(self, weight_n: float) -> float:
        """The steady grip force, N, for an object of ``weight_n`` N."""
        return self.hold_over_peak * self.peak_grip_ratio * weight_n

    def to_dict(self) -> dict[str, float]:
        """Plain JSON-ready dict (floats)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, float]) -> PartnerForceProfile:
        """Inverse of :meth:`to_dict` (unknown or missing keys raise)."""
        return cls(**{k: float(v) for k, v in data.items()})


#: The KTH trial itself as a profile (the distributions' centre at pace 1).
KTH_PROFILE = PartnerForceProfile(
    grip_rise_s=GRIP_RISE_S[0],
    peak_grip_ratio=PEAK_GRIP_RATIO[0],
    hold_over_peak=HOLD_OVER_PEAK[0],
    load_t10_s=LOAD_T10_OVER_T50[0] * LOAD_T50_S[0],
    load_t50_s=LOAD_T50_S[0],
    load_t90_s=LOAD_T90_OVER_T50[0] * LOAD_T50_S[0],
    contact_to_grip_s=CONTACT_TO_GRIP_S[0],
    pull_force_n=PULL_FORCE_N[0],
    pull_delay_s=PULL_DELAY_S[0],
    give_up_s=GIVE_UP_S[0],
)


def _lognormal(rng: np.random.Generator, spec: tuple[float, float]) -> float:
    median, log_sd = spec
    return float(median * math.exp(log_sd * rng.standard_normal()))


def sample_partner_forces(rng: np.random.Generator, pace: float = 1.0) -> PartnerForceProfile:
    """Draw one partner's force profile.

    Parameters
    ----------
    rng
        The scenario's generator (the env's ``np_random``).
    pace
        The partner's pace: reach duration relative to a normal reach (1 = normal, < 1 fast);
        every duration scales with ``pace ** PACE_EXPONENT``.

    Returns
    -------
    PartnerForceProfile

    Examples
    --------
    >>> p = sample_partner_forces(np.random.default_rng(0), pace=1.0)
    >>> p.load_t10_s < p.load_t50_s < p.load_t90_s
    True
    """
    if not (math.isfinite(pace) and pace > 0):
        raise ValueError(f"pace must be finite and > 0, got {pace!r}")
    scale = pace**PACE_EXPONENT
    t50 = _lognormal(rng, LOAD_T50_S) * scale
    r10 = min(max(_lognormal(rng, LOAD_T10_OVER_T50), 0.05), 0.8)
    r90 = min(max(_lognormal(rng, LOAD_T90_OVER_T50), 1.2), 3.0)
    hold = min(max(HOLD_OVER_PEAK[0] + HOLD_OVER_PEAK[1] * rng.standard_normal(), 0.6), 1.0)
    return PartnerForceProfile(
        grip_rise_s=_lognormal(rng, GRIP_RISE_S) * scale,
        peak_grip_ratio=_lognormal(rng, PEAK_GRIP_RATIO),
        hold_over_peak=float(hold),
        load_t10_s=r10 * t50,
        load_t50_s=t50,
        load_t90_s=r90 * t50,
        contact_to_grip_s=_lognormal(rng, CONTACT_TO_GRIP_S) * scale,
        pull_force_n=_lognormal(rng, PULL_FORCE_N),
        pull_delay_s=_lognormal(rng, PULL_DELAY_S) * scale,
        give_up_s=_lognormal(rng, GIVE_UP_S) * scale,
    )


# --------------------------------------------------------------------------------------------
# 3. Profile functions (the partner's commands)
# --------------------------------------------------------------------------------------------


def grip_force(t: ArrayLike, profile: PartnerForceProfile, weight_n: float) -> FloatArray:
    """The partner's commanded grip force (N) at times ``t`` since its grip onset (s).

    Zero until :attr:`PartnerForceProfile.grip_start_s`, a quintic smooth step (C2, monotone)
    up to ``peak_grip_ratio * weight_n`` with the profile's 10 -> 90 % rise time, then a smooth
    monotone fall over :data:`GRIP_SETTLE_S` to the steady :meth:`hold_force_n`.

    >>> p = KTH_PROFILE
    >>> float(grip_force(0.0, p, 7.845)).__round__(2)  # the onset: 5.2 % of the peak
    2.0
    """
    tt = np.asarray(t, dtype=np.float64)
    peak = profile.peak_grip_ratio * weight_n
    hold = profile.hold_force_n(weight_n)
    rise = _smoothstep((tt - profile.grip_start_s) / profile.grip_ramp_s)
    settle = _smoothstep((tt - profile.grip_peak_time_s) / GRIP_SETTLE_S)
    return np.asarray(peak * rise - (peak - hold) * settle)


@functools.lru_cache(maxsize=256)
def _share_knots(profile: PartnerForceProfile) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Knot times, values and PCHIP slopes of the load-share curve (cached per profile)."""
    knots = np.array(
        [
            profile.load_start_s,
            profile.load_t10_s,
            profile.load_t50_s,
            profile.load_t90_s,
            profile.load_end_s,
        ]
    )
    values = np.array([0.0, 0.1, 0.5, 0.9, 1.0])
    slopes = PchipInterpolator(knots, values).derivative()(knots)
    slopes[[0, -1]] = 0.0  # flat at both ends: C1 with the constant 0 and 1 outside
    return knots, values, np.asarray(slopes)


def load_share(t: ArrayLike, profile: PartnerForceProfile) -> FloatArray:
    """The share of the object's weight the partner takes up at times ``t`` since its grip
    onset (s): 0 before :attr:`~PartnerForceProfile.load_start_s`, 1 after
    :attr:`~PartnerForceProfile.load_end_s`, in between a monotone C1 cubic Hermite curve
    (PCHIP slopes, flat at both ends) through 10 / 50 / 90 % at the profile's times.

    >>> [round(float(x), 3) for x in load_share([-1.0, KTH_PROFILE.load_t50_s, 5.0], KTH_PROFILE)]
    [0.0, 0.5, 1.0]
    """
    tt = np.asarray(t, dtype=np.float64)
    knots, values, slopes = _share_knots(profile)
    tc = np.clip(tt, knots[0], knots[-1])
    i = np.clip(np.searchsorted(knots, tc, side="right") - 1, 0, knots.size - 2)
    h = knots[i + 1] - knots[i]
    u = (tc - knots[i]) / h
    u2 = u * u
    u3 = u2 * u
    out = (
        (2 * u3 - 3 * u2 + 1) * values[i]
        + (u3 - 2 * u2 + u) * h * slopes[i]
        + (-2 * u3 + 3 * u2) * values[i + 1]
        + (u3 - u2) * h * slopes[i + 1]
    )
    return np.asarray(np.clip(out, 0.0, 1.0), dtype=np.float64)


# --------------------------------------------------------------------------------------------
# 4. Datasheet figures for the HandOver-v1 world
# --------------------------------------------------------------------------------------------

#: Robotiq 2F-85 stroke, m (datasheet: 85 mm; as already quoted in envs/squeeze/grippers.py).
ROBOTIQ_2F85_STROKE_M = 0.085
#: Robotiq 2F-85 closing/opening speed range, m/s (datasheet: 20-150 mm/s).
ROBOTIQ_2F85_SPEED_M_S = (0.020, 0.150)
#: Robotiq 2F-85 grip force range, N (datasheet: 20-235 N).
ROBOTIQ_2F85_FORCE_N = (20.0, 235.0)
#: Speed measured at the 100 % command, m/s (CTU thesis: 131.33 mm/s).
ROBOTIQ_2F85_MEASURED_FULL_SPEED_M_S = 0.13133


def gripper_opening_time(
    opening_m: float, speed_m_s: float = ROBOTIQ_2F85_MEASURED_FULL_SPEED_M_S
) -> float:
    """Time (s) a 2F-85 needs to open its fingers by ``opening_m`` (m) at ``speed_m_s``.

    The 2F-85 speed is the stroke rate (both fingers together); a 10 mm release at the
    measured full speed takes 76 ms:

    >>> round(gripper_opening_time(0.010), 3)
    0.076
    """
    if not (opening_m >= 0 and speed_m_s > 0):
        raise ValueError(f"need opening_m >= 0 and speed_m_s > 0, got {opening_m}, {speed_m_s}")
    return opening_m / speed_m_s


#: Water density at room temperature, kg/m³ (0.998 at 20 °C, CRC Handbook; rounded).
WATER_DENSITY_KG_M3 = 998.0
#: Mass of an empty 0.5 l PET bottle with cap, kg. NO SOURCE FOUND in the searched material:
#: an estimate of the usual 10-25 g; 0.02 kg.
PET_BOTTLE_EMPTY_KG = 0.02
#: A full 0.5 l plastic bottle, kg: 0.5 l of water plus the bottle.
BOTTLE_MASS_KG = 0.5e-3 * WATER_DENSITY_KG_M3 + PET_BOTTLE_EMPTY_KG
#: Bottle on the table, static friction coefficient (PET on a wooden/laminate table top).
#: NO SOURCE FOUND (the searched pages name the test methods, ASTM D1894 and TAPPI T 816, not
#: values): design range 0.25-0.45, centre 0.35.
BOTTLE_FRICTION = (0.25, 0.45)
#: Small empty cardboard box (about 20 x 15 x 10 cm), kg. NO SOURCE FOUND: estimate 0.15 kg
#: (range 0.1-0.25).
BOX_MASS_KG = (0.10, 0.25)
#: Cardboard on a table top, static friction coefficient. NO SOURCE FOUND (TAPPI T 815/T 816
#: define the measurement only): design range 0.3-0.5.
BOX_FRICTION = (0.30, 0.50)


__all__ = [
    "BOTTLE_FRICTION",
    "BOTTLE_MASS_KG",
    "BOX_FRICTION",
    "BOX_MASS_KG",
    "CONTACT_TO_GRIP_S",
    "GIVE_UP_S",
    "GRAVITY",
    "GRIP_ONSET_FRACTION",
    "GRIP_RISE_S",
    "GRIP_THRESHOLD_N",
    "HOLD_OVER_PEAK",
    "KTH_BATON_MASS_KG",
    "KTH_GIVER_RELEASE_RAMP_S",
    "KTH_GIVER_RELEASE_SHARE",
    "KTH_PROFILE",
    "KTH_RATE_HZ",
    "LOAD_T10_OVER_T50",
    "LOAD_T50_S",
    "LOAD_T90_OVER_T50",
    "PACE_EXPONENT",
    "PEAK_GRIP_RATIO",
    "PULL_DELAY_S",
    "PULL_FORCE_N",
    "ROBOTIQ_2F85_FORCE_N",
    "ROBOTIQ_2F85_MEASURED_FULL_SPEED_M_S",
    "ROBOTIQ_2F85_SPEED_M_S",
    "ROBOTIQ_2F85_STROKE_M",
    "KthMeasurements",
    "KthRecording",
    "KthTug",
    "PartnerForceProfile",
    "first_crossing",
    "grip_force",
    "gripper_opening_time",
    "load_kth",
    "load_share",
    "load_share_from_interaction",
    "measure_kth",
    "measure_kth_tug",
    "rise_times",
    "sample_partner_forces",
    "share_crossings",
]
