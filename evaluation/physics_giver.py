"""``validate-physics`` rows for Receive-v0's giver against the KTH giver.

The giver (``envs/giver.py``) is calibrated to the KTH hand-over's giver through
:func:`~handover_gym.envs.calibration.measure_kth`; these rows measure what it does in
simulated Receive-v0 episodes and set each figure beside the KTH one, read off the KTH sample
by the same function (:func:`giver_figures`, applied to both), so the definitions cannot
drift apart:

============================== ==========================================================
figure                         definition (times from the KTH thresholds, ``measure_kth``)
============================== ==========================================================
release onset - grip onset     (informative: the taker's grip onset is the robot's, set
                               by its policy) the giver's grip first
                               :data:`~handover_gym.envs.calibration.GIVER_DECLINE_DROP_N`
                               below its holding grip (median over
                               :data:`~handover_gym.envs.calibration.GIVER_HOLD_WINDOW_S`)
                               minus the taker's grip onset (above 2 N)
release onset - first touch    the same onset minus the taker's first touch (above 1 N)
release duration               the giver's grip below 2 N minus its release onset
let-go share                   the taker's share of the weight when the giver's grip falls
                               below 2 N
giver's grip / weight          its holding grip over the object's weight
============================== ==========================================================

Episodes: the ``releases`` giver (the KTH giver's behaviour), no obstacle, every pace, the
truth oracle as the taker (it holds still until the giver has let go, as the KTH taker does);
the seeds are the ``receive-training`` block's :data:`SEED_OFFSET` sub-range
(``evaluation/seeds.py``). The giver's grip is the mean of its two pads' normal forces (one
number, as the KTH handle's grip sensor), the taker's onset is on its weaker pad, its first
touch on its stronger one (the judge's, ``envs/receive_judge.py``), sampled at 1 kHz.

The per-sample physics comes from the judge's periods: :func:`record_episode` reads each
:class:`~handover_gym.envs.receive_judge.ReceivePeriod` the env hands its judge by wrapping the
judge's ``record`` on that instance (the env's ``info`` carries the period's truth only);
the wrapper passes every period on unchanged, so the episode is the one the benchmark plays.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import handover_gym.envs  # noqa: F401 (registers the ids)
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs import calibration as cal
from handover_gym.envs.receive_spaces import RECEIVE_MAX_EPISODE_STEPS
from handover_gym.evaluation.physics_report import Row, _fmt
from handover_gym.evaluation.seeds import seed_range
from handover_gym.policies.receive import ReceiveOraclePolicy

FloatArray = NDArray[np.float64]

#: The giver rows' episodes start this far into the ``receive-training`` block (its last
#: 10,000 seeds, which nothing tunes on).
SEED_OFFSET = 90_000
#: The release onset's timing tolerance (s): three KTH samples at 120 Hz (our stated choice:
#: the KTH figure is one trial's threshold crossing, known to a sample or two).
ONSET_TOLERANCE_S = 0.025
#: The release duration's and the grip's spread: the calibration's stated log-sds for timing
#: (``GRIP_RISE_S``, 0.25) and for grip over weight (``PEAK_GRIP_RATIO``, 0.30); a median
#: passes inside the central 95 % of that log-normal around the KTH figure.
RELEASE_LOG_SD = cal.GRIP_RISE_S[1]
GRIP_LOG_SD = cal.PEAK_GRIP_RATIO[1]
#: The let-go share's tolerance (share of the weight; our stated choice, a tenth of the load).
SHARE_TOLERANCE = 0.10
_Z95 = 1.96


class GiverTrace(NamedTuple):
    """One episode's samples (k,) of what the giver rows read."""

    t: FloatArray  # s since reset
    giver_grip: FloatArray  # N, the giver's grip (its pads' mean)
    taker_onset_signal: FloatArray  # N, the taker's grip for its onset (the weaker pad)
    taker_touch_signal: FloatArray  # N, the taker's grip for its first touch (the stronger)
    taker_share: FloatArray  # the taker's share of the weight
    weight: float  # N


class GiverFigures(NamedTuple):
    """The giver's figures of one hand-over (s, share, ratio; NaN: did not happen)."""

    onset_from_grip_onset: float
    onset_from_touch: float
    release_s: float
    let_go_share: float
    grip_over_weight: float


def giver_figures(tr: GiverTrace) -> GiverFigures:
    """The figures of one hand-over, defined as :func:`~handover_gym.envs.calibration.
    measure_kth` defines them on KTH (its thresholds and windows).

    >>> t = np.arange(0.0, 2.0, 0.01)
    >>> giver = np.where(t < 1.003, 20.0, np.clip(20.0 - 40.0 * (t - 1.003), 0.0, None))
    >>> taker = np.where(t >= 1.05, 10.0, 0.0)
    >>> share = np.clip((t - 1.05) / 0.5, 0.0, 1.0)
    >>> f = giver_figures(GiverTrace(t, giver, taker, taker, share, 5.0))
    >>> [round(x, 2) for x in f]
    [0.01, 0.01, 0.4, 0.82, 4.0]
    """
    t = tr.t
    onset = cal.first_crossing(t, tr.taker_onset_signal, cal.GRIP_THRESHOLD_N)
    touch = cal.first_crossing(t, tr.taker_touch_signal, cal.CONTACT_THRESHOLD_N)
    if not math.isfinite(onset):
        return GiverFigures(math.nan, math.nan, math.nan, math.nan, math.nan)
    window = (t >= onset + cal.GIVER_HOLD_WINDOW_S[0]) & (t < onset + cal.GIVER_HOLD_WINDOW_S[1])
    hold = float(np.median(tr.giver_grip[window])) if window.any() else math.nan
    decline = cal.first_crossing(
        t,
        tr.giver_grip,
        hold - cal.GIVER_DECLINE_DROP_N,
        after=onset + cal.GIVER_HOLD_WINDOW_S[1],
        rising=False,
    )
    offset = cal.first_crossing(t, tr.giver_grip, cal.GRIP_THRESHOLD_N, after=onset, rising=False)
    share = math.nan if not math.isfinite(offset) else float(tr.taker_share[t >= offset][0])
    return GiverFigures(
        onset_from_grip_onset=decline - onset,
        onset_from_touch=decline - touch,
        release_s=offset - decline,
        let_go_share=share,
        grip_over_weight=hold / tr.weight,
    )


def kth_giver_figures(rec: cal.KthRecording | None = None) -> GiverFigures:
    """:func:`giver_figures` of the KTH sample (its one grip sensor per partner; the taker's
    share from the interaction sensor, :func:`~handover_gym.envs.calibration.
    load_share_from_interaction`).

    >>> [round(x, 3) for x in kth_giver_figures()]
    [-0.083, 0.0, 0.392, 0.616, 2.346]
    """
    rec = cal.load_kth() if rec is None else rec
    m = cal.measure_kth(rec)
    share, _ = cal.load_share_from_interaction(rec.t, rec.interaction[:, :3], m.taker_onset_s)
    return giver_figures(
        GiverTrace(rec.t, rec.giver_grip, rec.taker_grip, rec.taker_grip, share, m.weight_n)
    )


def record_episode(env: Any, policy: Any, seed: int) -> GiverTrace:
    """Play one seeded Receive episode with ``policy``; the samples of every period its
    judge recorded (the judge is the reset's, so its ``record`` is wrapped after the reset)."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    judge = env.unwrapped.judge
    periods: list[Any] = []
    record = judge.record

    def keep(period: Any, arm: Any) -> None:
        periods.append(period)
        record(period, arm)

    judge.record = keep
    observe = getattr(policy, "observe_info", None)
    if observe is not None:
        observe(info)
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if observe is not None:
            observe(info)
    if not periods:
        raise RuntimeError(f"seed {seed}: the episode recorded no period")
    return _samples(periods, float(judge.weight))


def _samples(periods: Sequence[Any], weight: float) -> GiverTrace:
    """The periods' samples joined into one trace."""
    cat = np.concatenate
    return GiverTrace(
        t=cat([p.times for p in periods]),
        giver_grip=cat([p.giver_pads.mean(axis=1) for p in periods]),
        taker_onset_signal=cat([p.pads.min(axis=1) for p in periods]),
        taker_touch_signal=cat([p.pads.max(axis=1) for p in periods]),
        taker_share=cat([1.0 - p.giver_lift / weight for p in periods]),
        weight=weight,
    )


def measure_giver(episodes: int = 24, seed: int = 0) -> list[GiverFigures]:
    """The figures of ``episodes`` Receive-v0 hand-overs (the ``releases`` giver, no obstacle,
    the paces in turn, the truth oracle taking; seeds from :data:`SEED_OFFSET` into the
    ``receive-training`` block, plus ``seed``)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    first = seed_range("receive-training").seeds.start + SEED_OFFSET + int(seed)
    envs = {
        speed: gym.make(
            RECEIVE_ENV_ID,
            max_episode_steps=RECEIVE_MAX_EPISODE_STEPS,
            givers=["releases"],
            speeds=[speed],
            obstacle_probability=0.0,
        )
        for speed in ("slow", "normal", "fast")
    }
    policy = ReceiveOraclePolicy()
    try:
        traces = [
            record_episode(envs[("slow", "normal", "fast")[k % 3]], policy, first + k)
            for k in range(episodes)
        ]
    finally:
        for env in envs.values():
            env.close()
    return [giver_figures(tr) for tr in traces]


def _median(values: Sequence[float]) -> float:
    known = [v for v in values if math.isfinite(v)]
    return statistics.median(known) if known else math.nan


def _lognormal_range(centre: float, log_sd: float) -> tuple[float, float]:
    return centre * math.exp(-_Z95 * log_sd), centre * math.exp(_Z95 * log_sd)


def _grip_onset_row(sim: Sequence[GiverFigures], kth: GiverFigures, source: str) -> Row:
    """The informative row: the release onset against the taker's grip onset, each side's
    delay from its first touch to its grip onset beside it."""
    grip_delay = _median([f.onset_from_touch - f.onset_from_grip_onset for f in sim])
    kth_delay = kth.onset_from_touch - kth.onset_from_grip_onset
    have = sum(math.isfinite(f.onset_from_grip_onset) for f in sim)
    return Row(
        f"giver: release onset - taker's grip onset (Receive-v0, median of {have}/{len(sim)} "
        "hand-overs), s",
        f"{_fmt(_median([f.onset_from_grip_onset for f in sim]))} (the robot's grip "
        f"onset {_fmt(grip_delay)} s after its first touch)",
        f"{_fmt(kth.onset_from_grip_onset)} (the KTH taker's grip onset {_fmt(kth_delay)} s "
        "after its first touch; the giver keys on the touch, the next row)",
        source,
        None,
    )


def giver_rows(sim: Sequence[GiverFigures], kth: GiverFigures | None = None) -> list[Row]:
    """The rows: each figure's median over the simulated hand-overs (and how many had it)
    beside the KTH giver's, with its tolerance; pass when the median is inside.

    The first row is informative (``passed`` None): the release onset against the taker's
    grip onset counts the taker's own delay from its first touch to its grip onset (the KTH
    taker's 0.083 s, the robot's set by its policy and gripper), which the giver, keyed on the
    touch as the KTH giver is, does not set.

    >>> kth = GiverFigures(-0.083, 0.0, 0.392, 0.616, 2.35)
    >>> rows = giver_rows([kth, kth], kth)
    >>> [r.passed for r in rows]
    [None, True, True, True, True]
    >>> giver_rows([kth._replace(let_go_share=0.9)], kth)[3].passed
    False
    """
    kth = kth_giver_figures() if kth is None else kth
    n = len(sim)
    source = "KTH sample (measure_kth's thresholds; docs/calibration.md section 10)"
    rows = []

    def add(name: str, values: list[float], ref: float, low: float, high: float, unit: str):
        med = _median(values)
        have = sum(math.isfinite(v) for v in values)
        rows.append(
            Row(
                f"giver: {name} (Receive-v0, median of {have}/{n} hand-overs){unit}",
                _fmt(med),
                f"{_fmt(ref)} ({_fmt(low)} to {_fmt(high)})",
                source,
                bool(math.isfinite(med) and low <= med <= high),
            )
        )

    rows.append(_grip_onset_row(sim, kth, source))
    touch = kth.onset_from_touch
    add(
        "release onset - taker's first touch",
        [f.onset_from_touch for f in sim],
        touch,
        touch - ONSET_TOLERANCE_S,
        touch + ONSET_TOLERANCE_S,
        ", s",
    )
    add(
        "release duration (grip 2 N below its hold to below 2 N)",
        [f.release_s for f in sim],
        kth.release_s,
        *_lognormal_range(kth.release_s, RELEASE_LOG_SD),
        ", s",
    )
    share = kth.let_go_share
    add(
        "taker's share of the weight at the giver's let-go (grip < 2 N)",
        [f.let_go_share for f in sim],
        share,
        share - SHARE_TOLERANCE,
        share + SHARE_TOLERANCE,
        "",
    )
    add(
        "holding grip / weight",
        [f.grip_over_weight for f in sim],
        kth.grip_over_weight,
        *_lognormal_range(kth.grip_over_weight, GRIP_LOG_SD),
        "",
    )
    return rows


__all__ = [
    "GiverFigures",
    "GiverTrace",
    "giver_figures",
    "giver_rows",
    "kth_giver_figures",
    "measure_giver",
    "record_episode",
]
