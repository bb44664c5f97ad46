"""``handover-gym validate-physics``: the simulated world measured against people and datasheets.

The report overlays the simulated partner's grip force and load share (aligned
at the grip onset) on the KTH human-to-human recording, shows the distributions sampled over
seeded episodes next to the calibrated ranges, and tabulates collision peaks, stop times,
bump peaks and wrist-signal noise, each row against its reference with pass or fail.

It runs on any env id whose ``step`` fills these ``info`` keys (HandOver-v1 does):

=========================================== ======================================================
key                                         meaning
=========================================== ======================================================
``info["truth"]["partner_grip_force"]``     partner's grip force this step, N
``info["truth"]["load_share"]``             share of the object's weight the partner carries
``info["truth"]["first_contact_time"]``     s since reset, NaN until the partner touches
``info["truth"]["collision_times"]``        s since reset of each collision so far
``info["truth"]["arm_at_rest_time"]``       s, NaN until the arm is at rest after a stop
``info["peak_force"]``                      largest wrist force magnitude this step, N
``info["sensor_overload"]``                 True if the wrist sensor saturated this step
``info["stop_time"]``                       s, NaN until the stop command
``info["ft"]``                              (n, 6) wrist samples of this step, N and N·m
=========================================== ======================================================

Optional: ``info["truth"]["object_weight"]`` (N; enables the peak-grip/weight row),
``info["truth"]["behaviour"]`` (the scenario's partner behaviour; enables the bump row) and
``info["truth"]["travel_after_collision"]`` (m the wrist moved after the first collision;
enables the stop-distance row).

The pure functions take arrays (tested on synthetic data and on KTH); only
:func:`run_episodes` touches an env. A grip-commanding version (``--grip-version``, HandOver-v2
by default) adds the rows of :mod:`~handover_gym.evaluation.physics_grip`: its gripper
against the datasheet and its stated lag, slip against friction, the probe by partner
behaviour, the partner's slip response against Cole & Abbs 1988 and the tug of war against
KTH (``docs/calibration.md`` section 9). ``--giver-episodes`` Receive-v0 hand-overs add the
rows of :mod:`~handover_gym.evaluation.physics_giver`: the giver's release onset, duration
and let-go share and its grip over weight against the KTH giver (section 10).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from handover_gym.detectors import tables
from handover_gym.envs import DEFAULT_ENV_ID
from handover_gym.envs import calibration as cal
from handover_gym.envs.sensor import MINI45, SensorSpec
from handover_gym.envs.spaces import happened, obstacle_hits
from handover_gym.evaluation.runner import PolicySpec, make_env, play_steps

FloatArray = NDArray[np.float64]

#: Where ``main`` writes by default.
DEFAULT_OUT = Path("docs/reports/physics")

#: The design card's targets (over seeded obstacle episodes with an immediate stop;
#: ``docs/calibration.md``, Checking an env).
COLLISION_MEDIAN_PEAK_MAX_N = 150.0
BUMP_MEDIAN_PEAK_MAX_N = 60.0
#: HandOver-v0 measured 0.22-0.30 s from hit to rest; a Panda-class arm decelerates several
#: times faster (its datasheet's joint limits, ``trajectories/limits.py``). The v1 reference
#: is "faster than v0's best".
COLLISION_TO_REST_MAX_S = 0.22
#: ATI quotes the Mini45's resolution "after dropping four counts of noise": more than four
#: counts of force noise at rest is more than a Mini45 shows.
NOISE_MAX_COUNTS = 4.0


# --------------------------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------------------------


@dataclass
class EpisodeTrace:
    """What the report needs from one episode (one value per control step unless named)."""

    dt: float
    grip: FloatArray
    share: FloatArray
    peak_force: FloatArray
    overload: NDArray[np.bool_]
    ft: FloatArray  # all wrist samples, (steps * n, 6)
    first_contact_time: float = math.nan
    collision_times: tuple[float, ...] = ()
    stop_time: float = math.nan
    arm_at_rest_time: float = math.nan
    object_weight: float = math.nan
    behaviour: str | None = None
    travel_after_collision: float = math.nan

    @property
    def t(self) -> FloatArray:
        """End time of each control step, s."""
        return np.asarray(self.dt * np.arange(1, self.grip.size + 1), dtype=np.float64)


class Row(NamedTuple):
    """One line of the validation table; ``passed`` is None for an informative row."""

    quantity: str
    sim: str
    reference: str
    source: str
    passed: bool | None


def _fmt(x: float, digits: int = 3) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}g}"


# --------------------------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------------------------


class ProfileMetrics(NamedTuple):
    """Grip and load-share figures of one profile (times in s after the 2 N grip onset)."""

    onset_s: float
    grip_rise_s: float
    peak_grip_n: float
    peak_ratio: float
    load_t10_s: float
    load_t50_s: float
    load_t90_s: float


def grip_onset(t: FloatArray, grip: FloatArray) -> float:
    """Time of the grip onset: the first sample above
    :data:`~handover_gym.envs.calibration.GRIP_ONSET_FRACTION` of the peak grip (exactly the
    design card's 2 N on KTH, whose peak is 38.3 N; weight-independent for other objects).
    NaN if the grip never exceeds 2 N.

    >>> t = np.arange(6) * 0.02
    >>> grip_onset(t, np.array([0.0, 1.0, 3.0, 20.0, 38.3, 38.3]))
    0.04
    """
    grip = np.asarray(grip, dtype=np.float64)
    if grip.size == 0 or float(np.max(grip)) <= cal.GRIP_THRESHOLD_N:
        return math.nan
    return cal.first_crossing(np.asarray(t), grip, cal.GRIP_ONSET_FRACTION * float(np.max(grip)))


def profile_metrics(
    t: FloatArray, grip: FloatArray, share: FloatArray, weight_n: float = math.nan
) -> ProfileMetrics:
    """The calibrated figures of one grip/share profile, measured as on KTH.

    Onset: :func:`grip_onset` (2 N on KTH, the same fraction of the peak elsewhere); rise:
    10 -> 90 % of the peak after it; load times: first samples at 10 / 50 / 90 % share.
    All NaN if the grip never passes 2 N.
    """
    t = np.asarray(t, dtype=np.float64)
    grip = np.asarray(grip, dtype=np.float64)
    share = np.asarray(share, dtype=np.float64)
    onset = grip_onset(t, grip)
    if not np.isfinite(onset):
        nan = math.nan
        return ProfileMetrics(nan, nan, nan, nan, nan, nan, nan)
    t10, t90, peak = cal.rise_times(t, grip, onset)
    l10, l50, l90 = cal.share_crossings(t, share, onset)
    return ProfileMetrics(onset, t90 - t10, peak, peak / weight_n, l10, l50, l90)


def kth_curves() -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """KTH taker grip (N) and load share against time since the taker's onset, and the weight."""
    rec = cal.load_kth()
    m = cal.measure_kth(rec)
    share, _ = cal.load_share_from_interaction(rec.t, rec.interaction[:, :3], m.taker_onset_s)
    return rec.t - m.taker_onset_s, rec.taker_grip, share, m.weight_n


def plot_profile_overlay(
    sims: Sequence[tuple[FloatArray, FloatArray, FloatArray]],
    path: Path,
    kth: tuple[FloatArray, FloatArray, FloatArray, float] | None = None,
) -> Path:
    """Simulated grip (normalised by its peak) and load share over KTH, aligned at the onset
    (:func:`grip_onset`).

    ``sims``: (t, grip, share) per episode, t in s since reset. Writes a PNG at ``path``.
    """
    from matplotlib.figure import Figure

    kt, kg, ks, _ = kth_curves() if kth is None else kth
    fig = Figure(figsize=(9, 3.6))
    ax_g, ax_s = fig.subplots(1, 2, sharex=True)
    for t, grip, share in sims:
        onset = grip_onset(t, grip)
        if not np.isfinite(onset):
            continue
        peak = float(np.max(grip[t >= onset]))
        ax_g.plot(t - onset, grip / peak, color="tab:blue", alpha=0.25, lw=1)
        ax_s.plot(t - onset, share, color="tab:blue", alpha=0.25, lw=1)
    sel = (kt > -0.5) & (kt < 1.5)
    kpeak = float(np.max(kg[kt >= 0]))
    ax_g.plot(kt[sel], kg[sel] / kpeak, color="k", lw=2, label="KTH taker (Khanna et al. 2023)")
    ax_s.plot(kt[sel], ks[sel], color="k", lw=2, label="KTH interaction sensor")
    ax_g.plot([], [], color="tab:blue", label="simulated partners")
    ax_g.set(xlabel="time since grip onset, s", ylabel="grip force / peak", xlim=(-0.5, 1.5))
    ax_s.set(xlabel="time since grip onset, s", ylabel="partner's share of the weight")
    ax_g.legend(fontsize=8, loc="lower right")
    ax_s.legend(fontsize=8, loc="lower right")
    for ax in (ax_g, ax_s):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------------------------
# Distributions
# --------------------------------------------------------------------------------------------


class Reference(NamedTuple):
    """A calibrated quantity's KTH value, 90 % range, and where it comes from."""

    kth: float
    low: float
    high: float
    source: str


def _lognormal_range(
    spec: tuple[float, float], pace_range: tuple[float, float] | None
) -> tuple[float, float]:
    median, log_sd = spec
    lo, hi = median * math.exp(-1.645 * log_sd), median * math.exp(1.645 * log_sd)
    if pace_range is not None:
        lo *= pace_range[0] ** cal.PACE_EXPONENT
        hi *= pace_range[1] ** cal.PACE_EXPONENT
    return lo, hi


#: Paces the scenario sampler draws (trajectories.REACH_DURATIONS: fast 0.65, slow 1.4).
PACE_RANGE = (0.65, 1.4)


def calibrated_references(pace_range: tuple[float, float] = PACE_RANGE) -> dict[str, Reference]:
    """The 90 % range of each calibrated distribution (over the paces), with the KTH value."""
    k = cal.KTH_PROFILE
    src = "KTH sample (envs.calibration.measure_kth), spread stated in envs.calibration"
    t10 = (
        cal.LOAD_T50_S[0] * cal.LOAD_T10_OVER_T50[0],
        math.hypot(*[cal.LOAD_T50_S[1], cal.LOAD_T10_OVER_T50[1]]),
    )
    t90 = (
        cal.LOAD_T50_S[0] * cal.LOAD_T90_OVER_T50[0],
        math.hypot(*[cal.LOAD_T50_S[1], cal.LOAD_T90_OVER_T50[1]]),
    )
    return {
        "grip_rise_s": Reference(
            k.grip_rise_s, *_lognormal_range(cal.GRIP_RISE_S, pace_range), src
        ),
        "peak_ratio": Reference(
            k.peak_grip_ratio, *_lognormal_range(cal.PEAK_GRIP_RATIO, None), src
        ),
        "load_t10_s": Reference(k.load_t10_s, *_lognormal_range(t10, pace_range), src),
        "load_t50_s": Reference(k.load_t50_s, *_lognormal_range(cal.LOAD_T50_S, pace_range), src),
        "load_t90_s": Reference(k.load_t90_s, *_lognormal_range(t90, pace_range), src),
    }


_LABELS = {
    "grip_rise_s": "partner grip rise 10->90 %, s",
    "peak_ratio": "peak grip / object weight",
    "load_t10_s": "load share 10 % after grip onset, s",
    "load_t50_s": "load share 50 % after grip onset, s",
    "load_t90_s": "load share 90 % after grip onset, s",
}


def distribution_rows(
    metrics: Sequence[ProfileMetrics], refs: dict[str, Reference] | None = None
) -> list[Row]:
    """One row per calibrated quantity: the simulated median [5 %, 95 %] against the
    calibrated range; passes if the median lies inside it."""
    refs = calibrated_references() if refs is None else refs
    rows = []
    for name, ref in refs.items():
        x = np.array([getattr(m, name) for m in metrics], dtype=np.float64)
        x = x[np.isfinite(x)]
        if x.size == 0:
            rows.append(Row(_LABELS[name], "n/a", _ref_text(ref), ref.source, None))
            continue
        med = float(np.median(x))
        p5, p95 = np.quantile(x, [0.05, 0.95])
        sim = f"{_fmt(med)} [{_fmt(p5)}, {_fmt(p95)}] (n={x.size})"
        rows.append(Row(_LABELS[name], sim, _ref_text(ref), ref.source, ref.low <= med <= ref.high))
    return rows


def _ref_text(ref: Reference) -> str:
    return f"KTH {_fmt(ref.kth)}; calibrated 90 % {_fmt(ref.low)}-{_fmt(ref.high)}"


def plot_distributions(
    metrics: Sequence[ProfileMetrics], path: Path, refs: dict[str, Reference] | None = None
) -> Path:
    """Histograms of the simulated quantities, the calibrated 90 % range shaded, KTH a line."""
    from matplotlib.figure import Figure

    refs = calibrated_references() if refs is None else refs
    fig = Figure(figsize=(3.0 * len(refs), 2.8))
    axes = fig.subplots(1, len(refs))
    for ax, (name, ref) in zip(np.atleast_1d(axes), refs.items(), strict=True):
        x = np.array([getattr(m, name) for m in metrics], dtype=np.float64)
        x = x[np.isfinite(x)]
        ax.axvspan(ref.low, ref.high, color="tab:green", alpha=0.2, label="calibrated 90 %")
        if x.size:
            ax.hist(x, bins=20, color="tab:blue", alpha=0.7, label="simulated")
        ax.axvline(ref.kth, color="k", lw=2, label="KTH")
        ax.set_title(_LABELS[name], fontsize=8)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------------------------
# Collisions, bumps, noise
# --------------------------------------------------------------------------------------------


def collision_rows(
    peaks_n: FloatArray,
    overloads: NDArray[np.bool_],
    collision_times: FloatArray,
    stop_times: FloatArray,
    rest_times: FloatArray,
    spec: SensorSpec = MINI45,
    travel_m: FloatArray | None = None,
) -> list[Row]:
    """Rows for the episodes with a collision: one value per episode in each array (the first
    collision's time, the stop command's time, the arm-at-rest time and, optionally, the
    distance the wrist travelled after the hit; NaN if none)."""
    peaks = np.asarray(peaks_n, dtype=np.float64)
    if peaks.size == 0:
        return [Row("collision episodes", "0", "-", "-", None)]
    rated = float(spec.rated_range[0])
    med, p95 = float(np.median(peaks)), float(np.quantile(peaks, 0.95))
    to_rest = np.asarray(rest_times) - np.asarray(collision_times)
    to_stop = np.asarray(stop_times) - np.asarray(collision_times)
    rest_med = float(np.nanmedian(to_rest)) if np.isfinite(to_rest).any() else math.nan
    stop_med = float(np.nanmedian(to_stop)) if np.isfinite(to_stop).any() else math.nan
    return [
        Row(
            "collision peak wrist force, median, N",
            f"{_fmt(med)} (n={peaks.size})",
            f"<= {COLLISION_MEDIAN_PEAK_MAX_N:g}",
            "design target (docs/calibration.md: validate-physics)",
            med <= COLLISION_MEDIAN_PEAK_MAX_N,
        ),
        Row(
            "collision peak wrist force, 95th percentile, N",
            _fmt(p95),
            f"<= {rated:g} (rated Fx, Fy)",
            f"{spec.model} datasheet",
            p95 <= rated,
        ),
        Row(
            "collision episodes with sensor overload",
            f"{100.0 * float(np.mean(overloads)):.0f} %",
            "flagged, not hidden",
            "design target (docs/calibration.md: validate-physics)",
            None,
        ),
        Row(
            "collision -> stop command, median, s",
            _fmt(stop_med),
            "-",
            "the policy's reaction (informative)",
            None,
        ),
        Row(
            "collision -> arm at rest, median, s",
            _fmt(rest_med),
            f"< {COLLISION_TO_REST_MAX_S:g} (v0: 0.22-0.30)",
            "HandOver-v0 measured; a Panda-class arm brakes several times faster",
            bool(np.isfinite(rest_med) and rest_med < COLLISION_TO_REST_MAX_S),
        ),
        Row(
            "travel after the hit, median, cm",
            _fmt(100.0 * _nanmedian(travel_m)),
            "shorter than v0's 4-12 cm",
            "HandOver-v0 measured; informative",
            None,
        ),
    ]


def _nanmedian(x: FloatArray | None) -> float:
    if x is None:
        return math.nan
    arr = np.asarray(x, dtype=np.float64)
    return float(np.nanmedian(arr)) if np.isfinite(arr).any() else math.nan


def bump_rows(peaks_n: FloatArray) -> list[Row]:
    """Row for the bump episodes' peak wrist force (one value per bump episode)."""
    peaks = np.asarray(peaks_n, dtype=np.float64)
    if peaks.size == 0:
        return [
            Row(
                "bump peak wrist force, median, N",
                "n/a (no bump episodes)",
                "<= 60",
                "design target (docs/calibration.md: validate-physics)",
                None,
            )
        ]
    med = float(np.median(peaks))
    return [
        Row(
            "bump peak wrist force, median, N",
            f"{_fmt(med)} (n={peaks.size})",
            f"<= {BUMP_MEDIAN_PEAK_MAX_N:g}",
            "design target (docs/calibration.md: validate-physics)",
            med <= BUMP_MEDIAN_PEAK_MAX_N,
        )
    ]


def noise_spectrum(ft: FloatArray, fs: float = 1000.0) -> tuple[FloatArray, FloatArray]:
    """Welch power spectral density (N²/Hz) of the force channels (mean over Fx, Fy, Fz) of
    ``ft`` (n, 6) with its mean removed; returns (frequencies Hz, PSD)."""
    x = np.asarray(ft, dtype=np.float64)[:, :3]
    x = x - x.mean(axis=0)
    nper = min(256, x.shape[0])
    f, p = signal.welch(x, fs=fs, nperseg=nper, axis=0)
    return np.asarray(f), np.asarray(p.mean(axis=1))


def noise_rows(quiet_ft: FloatArray, spec: SensorSpec = MINI45) -> list[Row]:
    """Force noise of the wrist signal before any contact against the sensor's resolution."""
    x = np.asarray(quiet_ft, dtype=np.float64)
    if x.shape[0] < 16:
        return [Row("wrist force noise before contact, std, N", "n/a", "-", "-", None)]
    std = float(np.mean(np.std(x[:, :3] - x[:, :3].mean(axis=0), axis=0)))
    limit = NOISE_MAX_COUNTS * float(spec.resolution[0])
    return [
        Row(
            "wrist force noise before contact, std (mean of Fx, Fy, Fz), N",
            _fmt(std),
            f"<= {limit:g} ({NOISE_MAX_COUNTS:g} counts of {spec.resolution[0]:g} N)",
            f"{spec.model} resolution, quoted after dropping 4 counts of noise",
            std <= limit,
        )
    ]


def plot_noise_spectrum(quiet_ft: FloatArray, path: Path, spec: SensorSpec = MINI45) -> Path:
    """The quiet wrist signal's PSD with the sensor filter's |H(f)|² scaled to its low band."""
    from matplotlib.figure import Figure

    f, p = noise_spectrum(quiet_ft, spec.sample_rate_hz)
    fig = Figure(figsize=(5, 3.2))
    ax = fig.subplots()
    ax.semilogy(f[1:], p[1:], label="simulated wrist force (before contact)")
    w, h = signal.sosfreqz(spec.sos(), worN=f[1:], fs=spec.sample_rate_hz)
    band = (f[1:] > 1) & (f[1:] < spec.cutoff_hz / 3)
    level = float(np.median(p[1:][band])) if band.any() else float(np.median(p[1:]))
    ax.semilogy(w, level * np.abs(h) ** 2, "--", label=f"{spec.model} low-pass |H|² (scaled)")
    ax.axvline(spec.cutoff_hz, color="grey", lw=1)
    ax.set(xlabel="frequency, Hz", ylabel="PSD, N²/Hz")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------


def kth_rows() -> list[Row]:
    """The KTH measurements next to the design card's figures (the calibration's own check)."""
    m = cal.measure_kth()
    card = [
        ("taker grip > 2 N, s", m.taker_onset_s, 3.21, 0.02),
        ("giver grip < 2 N, s", m.giver_offset_s, 3.52, 0.02),
        ("taker grip 10->90 %, s", m.grip_rise_s, 0.43, 0.03),
        ("taker grip peak one-sample rate, N/s", m.grip_peak_rate_n_per_s, 180.0, 20.0),
        ("taker peak grip, N", m.peak_grip_n, 38.0, 1.5),
        ("peak grip / weight (0.8 kg baton)", m.peak_ratio, 4.9, 0.2),
        ("load 10 % after onset, s", m.load_t10_s, 0.075, 0.02),
        ("load 50 % after onset, s", m.load_t50_s, 0.27, 0.02),
        ("load 90 % after onset, s", m.load_t90_s, 0.49, 0.02),
        ("giver decline before onset, s", m.taker_onset_s - m.giver_decline_s, 0.08, 0.03),
        ("load share at giver release", m.giver_release_share, 0.61, 0.05),
    ]
    return [
        Row(
            f"KTH: {name}",
            _fmt(value, 4),
            f"{ref:g} ± {tol:g}",
            "KTH sample, measured by envs.calibration.measure_kth (docs/calibration.md)",
            abs(value - ref) <= tol,
        )
        for name, value, ref, tol in card
    ]


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows as a GitHub markdown table.

    >>> print(markdown_table([Row("peak, N", "90", "<= 150", "docs/calibration.md", True)]))
    | quantity | simulated | reference | source | result |
    | --- | --- | --- | --- | --- |
    | peak, N | 90 | <= 150 | docs/calibration.md | pass |
    """
    mark = {True: "pass", False: "**FAIL**", None: "-"}
    return tables.markdown_table(
        ["quantity", "simulated", "reference", "source", "result"],
        [[r.quantity, r.sim, r.reference, r.source, mark[r.passed]] for r in rows],
    )


def write_markdown(
    path: Path, rows: Sequence[Row], figures: Sequence[Path], meta: dict[str, Any]
) -> Path:
    """Write the report: a header with how it was made, the table, the figures."""
    n_pass = sum(r.passed is True for r in rows)
    n_fail = sum(r.passed is False for r in rows)
    parts = [
        "# Physics validation",
        "",
        f"Made with `{meta.get('command', 'handover-gym validate-physics')}`.",
        "",
        "```json",
        json.dumps(meta, indent=2, sort_keys=True, default=str),
        "```",
        "",
        f"{n_pass} rows pass, {n_fail} fail; rows marked '-' are informative.",
        "",
        markdown_table(rows),
        "",
    ]
    for fig in figures:
        parts += [f"![{fig.stem}]({fig.name})", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(parts))
    return path


def build_report(
    traces: Sequence[EpisodeTrace],
    out: Path,
    meta: dict[str, Any],
    grip_rows: Sequence[Row] = (),
) -> list[Row]:
    """All rows and figures from episode traces, then ``grip_rows`` (a grip-commanding
    version's, :func:`~handover_gym.evaluation.physics_grip.grip_rows`); writes
    ``out/README.md`` and the PNGs."""
    metrics = [profile_metrics(tr.t, tr.grip, tr.share, tr.object_weight) for tr in traces]
    rows = kth_rows() + distribution_rows(metrics)
    coll = [tr for tr in traces if tr.collision_times]
    rows += collision_rows(
        np.array([tr.peak_force.max(initial=0.0) for tr in coll]),
        np.array([bool(tr.overload.any()) for tr in coll]),
        np.array([tr.collision_times[0] for tr in coll]),
        np.array([tr.stop_time for tr in coll]),
        np.array([tr.arm_at_rest_time for tr in coll]),
        travel_m=np.array([tr.travel_after_collision for tr in coll]),
    )
    rows += bump_rows(
        np.array([tr.peak_force.max(initial=0.0) for tr in traces if tr.behaviour == "bump"])
    )
    quiet = _quiet_samples(traces)
    rows += noise_rows(quiet)
    rows += list(grip_rows)
    figures = [
        plot_profile_overlay([(tr.t, tr.grip, tr.share) for tr in traces], out / "profiles.png"),
        plot_distributions(metrics, out / "distributions.png"),
    ]
    if quiet.shape[0] >= 16:
        figures.append(plot_noise_spectrum(quiet, out / "noise_spectrum.png"))
    write_markdown(out / "README.md", rows, figures, meta)
    return rows


def _quiet_samples(traces: Sequence[EpisodeTrace]) -> FloatArray:
    """Wrist samples before the first contact or collision of each episode."""
    chunks = []
    for tr in traces:
        per_step = tr.ft.shape[0] // max(tr.grip.size, 1)
        events = [tr.first_contact_time, *tr.collision_times]
        first = min(
            (e for e in events if np.isfinite(e)), default=tr.t[-1] if tr.grip.size else 0.0
        )
        n_steps = int(np.floor(first / tr.dt)) - 1
        if n_steps > 2:
            chunks.append(tr.ft[per_step : n_steps * per_step])  # skip the first step's transient
    return np.concatenate(chunks) if chunks else np.zeros((0, 6))


# --------------------------------------------------------------------------------------------
# Episodes (the only part that touches an env)
# --------------------------------------------------------------------------------------------


def _event(value: float | None) -> float:
    """An info time or quantity as a float for the statistics: NaN until it happened (the
    env reports ``inf`` until then; ``None`` is read the same way)."""
    return float(value) if value is not None and happened(value) else math.nan


@dataclass
class _Collector:
    dt: float
    grip: list[float] = field(default_factory=list)
    share: list[float] = field(default_factory=list)
    peak: list[float] = field(default_factory=list)
    overload: list[bool] = field(default_factory=list)
    ft: list[FloatArray] = field(default_factory=list)

    def add(self, info: dict[str, Any]) -> None:
        truth = info["truth"]
        self.grip.append(float(truth["partner_grip_force"]))
        self.share.append(float(truth["load_share"]))
        self.peak.append(float(info["peak_force"]))
        self.overload.append(bool(info["sensor_overload"]))
        self.ft.append(np.asarray(info["ft"], dtype=np.float64))

    def trace(self, info: dict[str, Any]) -> EpisodeTrace:
        truth = info["truth"]
        return EpisodeTrace(
            dt=self.dt,
            grip=np.array(self.grip),
            share=np.array(self.share),
            peak_force=np.array(self.peak),
            overload=np.array(self.overload, dtype=bool),
            ft=np.concatenate(self.ft) if self.ft else np.zeros((0, 6)),
            first_contact_time=_event(truth["first_contact_time"]),
            collision_times=tuple(
                obstacle_hits(truth["collision_times"], truth["collision_objects"])
            ),
            stop_time=_event(info["stop_time"]),
            arm_at_rest_time=_event(truth["arm_at_rest_time"]),
            object_weight=float(truth.get("object_weight", math.nan)),
            behaviour=truth.get("behaviour"),
            travel_after_collision=_event(truth.get("travel_after_collision")),
        )


#: The validation protocol: (group, narrowing arguments, policy). Partner profiles are
#: measured with a robot that never lets go (the partner's own grip and load take-up, as
#: calibrated); collisions on the way to a partner who reaches, with the truth oracle's
#: immediate stop (the issue's "seeded obstacle episodes with an immediate stop"); bumps with
#: a robot that holds.
PROTOCOL: tuple[tuple[str, dict[str, Any], str], ...] = (
    ("grasps", {"behaviours": ("firm_grasp",), "obstacles": ("none",)}, "never-release"),
    (
        "obstacles",
        {
            "behaviours": ("firm_grasp", "weak_grasp", "miss"),
            "obstacles": ("table", "bottle", "box"),
        },
        "oracle",
    ),
    ("bumps", {"behaviours": ("bump",), "obstacles": ("none",)}, "never-release"),
)


def _play(env: Any, policy: Any, seed: int, dt: float) -> EpisodeTrace:
    """One episode (the runner's :func:`~handover_gym.evaluation.runner.play_steps`: the
    oracle gets every ``info`` through its ``observe_info`` hook)."""
    col = _Collector(dt)
    steps = play_steps(env, policy, seed)
    info = next(steps).info
    for step in steps:
        info = step.info
        col.add(info)
    return col.trace(info)


def run_episodes(
    env_id: str, episodes: int, seed: int, progress: bool = True
) -> list[EpisodeTrace]:
    """Play ``episodes`` seeded episodes of each group of :data:`PROTOCOL` (seeds ``seed,
    seed + 1, ...`` in each group)."""
    from tqdm import tqdm

    traces = []
    bar = tqdm(total=episodes * len(PROTOCOL), desc="validate-physics", disable=not progress)
    for _group, narrowing, policy_name in PROTOCOL:
        policy = PolicySpec.parse(policy_name).build()
        env = make_env(env_id, narrowing)
        dt = float(env.unwrapped.control_dt)
        try:
            for k in range(episodes):
                traces.append(_play(env, policy, seed + k, dt))
                bar.update()
        finally:
            env.close()
    bar.close()
    return traces


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym validate-physics",
        description="Measure an env's partner, collisions and wrist signal against KTH and "
        "datasheets.",
    )
    p.add_argument("--env-id", default=DEFAULT_ENV_ID, help="env id (default: %(default)s)")
    p.add_argument(
        "--episodes",
        type=int,
        default=40,
        help="seeded episodes per protocol group (default: %(default)s)",
    )
    p.add_argument("--seed", type=int, default=0, help="first seed (default: %(default)s)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default: %(default)s)")
    p.add_argument(
        "--grip-version",
        default="v2",
        help="grip-commanding version whose gripper, slip, probe, slip response and tug are "
        "measured ('none': skip them; default: %(default)s)",
    )
    p.add_argument(
        "--giver-episodes",
        type=int,
        default=24,
        help="Receive-v0 hand-overs whose giver is measured against the KTH giver "
        "(0: skip; default: %(default)s)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _grip_rows(version: str, seed: int) -> list[Row]:
    from handover_gym.evaluation.physics_grip import grip_rows

    return grip_rows(version, seed)


def _giver_rows(episodes: int, seed: int) -> list[Row]:
    from handover_gym.evaluation.physics_giver import giver_rows, measure_giver

    return giver_rows(measure_giver(episodes, seed))


def _grip_version_problem(version: str) -> str | None:
    """Why ``--grip-version`` cannot be measured (None if it can)."""
    if version == "none":
        return None
    from handover_gym.envs.handover import resolve_version

    try:
        gripper = resolve_version(version).gripper
    except ValueError as err:
        return f"--grip-version: {err}"
    if gripper is None:
        return f"--grip-version {version!r} does not command the grip (try 'v2' or 'none')"
    return None


def main(
    argv: list[str] | None = None,
    run: Callable[..., list[EpisodeTrace]] = run_episodes,
    grip: Callable[[str, int], list[Row]] = _grip_rows,
    giver: Callable[[int, int], list[Row]] = _giver_rows,
) -> int:
    """Run the report; returns 0 if every row with a pass/fail passes, 1 otherwise, 2 on bad
    input. ``run`` is the episode runner, ``grip`` the grip-commanding version's rows
    (``grip(version, seed)``) and ``giver`` Receive-v0's giver rows (``giver(episodes,
    seed)``), all replaceable in tests."""
    args = _parser().parse_args(argv)
    if args.episodes < 1:
        print(
            f"handover-gym validate-physics: error: --episodes must be >= 1, got {args.episodes}",
            file=sys.stderr,
        )
        return 2
    if args.giver_episodes < 0:
        print(
            "handover-gym validate-physics: error: --giver-episodes must be >= 0 (0: skip), "
            f"got {args.giver_episodes}",
            file=sys.stderr,
        )
        return 2
    problem = _grip_version_problem(args.grip_version)
    if problem:
        print(f"handover-gym validate-physics: error: {problem}", file=sys.stderr)
        return 2
    traces = run(args.env_id, args.episodes, args.seed, not args.no_progress)
    extra = [] if args.grip_version == "none" else grip(args.grip_version, args.seed)
    if args.giver_episodes > 0:
        extra += giver(args.giver_episodes, args.seed)
    meta = {
        "command": "handover-gym validate-physics "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "env_id": args.env_id,
        "episodes": args.episodes,
        "seed": args.seed,
        "grip_version": args.grip_version,
        "giver_episodes": args.giver_episodes,
        "protocol": [
            (group, {k: list(v) for k, v in kw.items()}, pol) for group, kw, pol in PROTOCOL
        ],
    }
    rows = build_report(traces, Path(args.out), meta, extra)
    print(markdown_table(rows))
    return 0 if all(r.passed is not False for r in rows) else 1


__all__ = [
    "EpisodeTrace",
    "ProfileMetrics",
    "Reference",
    "Row",
    "build_report",
    "bump_rows",
    "calibrated_references",
    "collision_rows",
    "distribution_rows",
    "grip_onset",
    "kth_curves",
    "kth_rows",
    "main",
    "markdown_table",
    "noise_rows",
    "noise_spectrum",
    "plot_distributions",
    "plot_noise_spectrum",
    "plot_profile_overlay",
    "profile_metrics",
    "run_episodes",
    "write_markdown",
]

if __name__ == "__main__":
    raise SystemExit(main())
