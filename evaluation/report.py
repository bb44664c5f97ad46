"""Leaderboard tables and plots from benchmark results files.

- :func:`leaderboard` / :func:`leaderboard_markdown`: one row per policy with success,
  false-positive release, false negatives, release and reaction delays (95 % Wilson
  intervals on rates); the oracle is flagged as the upper bound, not ranked. Runs with
  load-transfer ground truth (HandOver-v1) get a second table, the delays a wrist sensor can
  see: release delay from first contact and from the load-transfer onset, the partner's share
  of the load at release, and the collision reaction scored to the arm at rest (with the stop
  command's delay and the travel after the hit beside it); the sensor-limited oracle is
  flagged as the wrist-sensor bound.
- :func:`generalisation_rows` / :func:`generalisation_markdown`: the generalisation table,
  each policy on each held-out condition of a conditions suite (``heldout-v1``:
  a fast partner with two rings, a slow one with none, each orientation) with success,
  firm grasps handed over, false-positive release, false negatives and the median release
  delay from first contact, marked against :data:`handover_gym.evaluation.targets.POLICY_TARGETS`.
- Plots (matplotlib, drawn on :class:`matplotlib.figure.Figure` so no GUI backend is used):
  outcome rates per policy and behaviour (:func:`plot_outcomes`), release-delay
  distributions (:func:`plot_release_delays`), reaction-delay CDF
  (:func:`plot_reaction_cdf`), and the LAAS paper's Fig. 15 view, the wrist force around an
  event with the event and the detector's decision marked (:func:`plot_event_view`).
- Comparison with people (:data:`PAPER_MEAN_REACTION_DELAY`, :func:`human_release_delay`):
  the LAAS robot reacted with a mean delay of 0.37 s; in the real human-to-human baton
  hand-over of the KTH-RPL dataset (bundled in ``envs/data/real/kth-handover-sample``,
  Khanna et al. 2023) the giver let go about 0.31 s after the taker began to grip, measured
  by :func:`handover_gym.envs.calibration.measure_kth`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from handover_gym.detectors.fileio import atomic_write
from handover_gym.detectors.tables import DASH, markdown_table, pct, sec
from handover_gym.envs.calibration import load_kth, measure_kth, measure_kth_tug
from handover_gym.evaluation import targets as tgt
from handover_gym.evaluation.metrics import (
    HALF_SHARE,
    OUTCOMES,
    EpisodeResult,
    Summary,
    clear_firm_handed_over,
    summarise,
)

#: Mean reaction delay of the LAAS robot from the grasp to the release (s); below 0.5 s in
#: every trial, 0.2 s with a model trained on fast exchanges only (LAAS paper, Sec. VI).
PAPER_MEAN_REACTION_DELAY = 0.37
ORACLE = "oracle"
#: Reference policies that are not competitors: the upper bound, the bound of any wrist-only
#: policy (releases when the partner truly carries a set share of the load) and the floor.
REFERENCES = {
    "oracle": "upper bound",
    "sensor-oracle": "wrist-sensor bound",
    "never-release": "floor",
}
#: Share of the load on the taker when the giver let go in the KTH-RPL human-to-human
#: hand-over sample (about 61 %, measured by envs.calibration.measure_kth).
HUMAN_SHARE_AT_RELEASE = 0.61


def human_release_delay() -> dict[str, float]:
    """The giver's release delay in the bundled KTH-RPL human-to-human hand-over sample.

    Measured by :func:`handover_gym.envs.calibration.measure_kth` (grip force is ``-Fz`` of
    each grip sensor; the taker grips from its first 2 N, the giver has let go when its grip
    then falls below 2 N).

    Returns
    -------
    dict
        ``taker_grip_time``, ``giver_release_time``, ``release_delay`` (s, from the taker's
        grip onset), ``taker_contact_time``, ``release_delay_from_contact`` (s, from the
        taker's first touch: the reference of every delay "from first contact") and the peak
        grip forces ``taker_peak``, ``giver_peak`` (N).
    """
    rec = load_kth()
    m = measure_kth(rec)
    return {
        "taker_grip_time": m.taker_onset_s,
        "giver_release_time": m.giver_offset_s,
        "release_delay": m.giver_offset_s - m.taker_onset_s,
        "taker_contact_time": m.taker_contact_s,
        "release_delay_from_contact": m.giver_offset_s - m.taker_contact_s,
        "taker_peak": m.peak_grip_n,
        "giver_peak": float(np.max(rec.giver_grip)),
    }


# -- loading --------------------------------------------------------------------------------
def load_runs(paths: Sequence[str | Path]) -> dict[str, list[EpisodeResult]]:
    """Results files -> ``{policy label: episodes sorted by index}``."""
    from handover_gym.evaluation.runner import PolicySpec, read_results

    runs: dict[str, list[EpisodeResult]] = {}
    for path in paths:
        header, rows = read_results(path)
        label = PolicySpec.parse(header["policy"]["spec"]).label
        runs[label] = sorted(rows, key=lambda r: r.episode_index)
    return runs


# -- leaderboard ----------------------------------------------------------------------------
def _num(value: float) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else value


def leaderboard(runs: Mapping[str, Sequence[EpisodeResult]]) -> list[dict[str, Any]]:
    """One row per policy: rates with intervals and delay statistics, best success first.

    With load-transfer ground truth (HandOver-v1) a row also has the medians of the release
    delay from first contact and from the load-transfer onset, of the partner's share at
    release, of the time to rest after an obstacle hit and of the travel after it, and the
    rate of releases below half the load (``*_median``, ``released_below_half_share``); a
    HandOver-v0 row is as it always was.

    The references are not competitors: the oracle row comes last, flagged
    ``upper_bound``; ``sensor-oracle`` is flagged ``reference: "wrist-sensor bound"``;
    ``never-release`` (zero hand-overs by construction, but it "succeeds"
    whenever keeping the object is right) is flagged ``reference: "floor"`` and is never the
    best policy of :func:`target_check`.
    """
    rows: list[dict[str, Any]] = []
    for label, results in runs.items():
        s: Summary = summarise(results)
        rows.append(
            {
                "policy": label,
                "upper_bound": label.split("_")[0] == ORACLE,
                "reference": REFERENCES.get(label.split("_")[0]),
                "n": s.n,
                "summary": s.to_dict(),
                "success": _num(s.success.rate),
                "dropped": _num(s.dropped.rate),
                "handed_over": _num(clear_firm_handed_over(results).rate),
                "collision_stopped": _num(s.collision_stopped.rate),
                "false_positive_release": _num(s.false_positive_release.rate),
                "false_negative": _num(s.false_negative.rate),
                "release_delay_median": _num(s.release_delay.median),
                "release_delay_mean": _num(s.release_delay.mean),
                "reaction_delay_mean": _num(s.reaction_delay.mean),
            }
        )
        if s.has_load_truth:
            rows[-1].update(
                {
                    "release_delay_from_contact_median": _num(s.release_delay_from_contact.median),
                    "release_delay_from_onset_median": _num(s.release_delay_from_onset.median),
                    "share_at_release_median": _num(s.share_at_release.median),
                    "released_below_half_share": _num(s.released_below_half_share.rate),
                    "rest_delay_median": _num(s.rest_delay.median),
                    "travel_after_collision_median": _num(s.travel_after_collision.median),
                }
            )
    rows.sort(
        key=lambda r: (
            r["upper_bound"],
            -(r["success"] or 0.0),
            r["dropped"] or 0.0,
            r["false_positive_release"] or 0.0,
            _or_inf(r.get("release_delay_from_contact_median")),
            _or_inf(r["release_delay_median"]),
        )
    )
    return rows


def _or_inf(value: float | None) -> float:
    return math.inf if value is None else value


def behaviour_table(runs: Mapping[str, Sequence[EpisodeResult]], metric: str = "success") -> str:
    """Markdown table of one rate (``success``, ``false_positive_release``...) per behaviour."""
    from handover_gym.evaluation.metrics import summarise_by

    behaviours = sorted({r.behaviour for rs in runs.values() for r in rs})
    rows = []
    for label, results in runs.items():
        by = summarise_by(results, "behaviour")
        rows.append(
            [label]
            + [pct(getattr(by[b], metric) if b in by else None, 0, counts=True) for b in behaviours]
        )
    return markdown_table([f"{metric.replace('_', ' ')} %", *behaviours], rows)


def _pct(rate: Mapping[str, Any]) -> str:
    return pct(rate, ci=True)


_sec = sec


def _stats(stats: Mapping[str, Any] | None) -> str:
    """``median / mean / p95`` of a :class:`DelayStats` dict (s), ``–`` when empty."""
    if not stats or not stats["n"]:
        return DASH
    return f"{_sec(stats['median'])} / {_sec(stats['mean'])} / {_sec(stats['p95'])}"


def _row_name(row: Mapping[str, Any]) -> str:
    return f"{row['policy']} ({row['reference']})" if row.get("reference") else row["policy"]


def wrist_truth_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Markdown table of the scores that need load-transfer ground truth (HandOver-v1).

    One line per :func:`leaderboard` row, in the same order; rows without that truth (a
    HandOver-v0 run) show ``–``. Empty string when no row has it.
    """
    if not any(row["summary"].get("has_load_truth") for row in rows):
        return ""
    header = [
        "policy",
        "release delay from the secure grasp median / mean / p95 (s)",
        "from load-transfer onset median / mean / p95 (s)",
        "partner's share at release median %",
        "released below 50 % share %",
        "stop command delay mean (s)",
        "arm at rest after the hit median / mean / p95 (s)",
        "travel after the hit median (m)",
        "sensor overload %",
    ]
    cells = []
    for row in rows:
        s = row["summary"]
        if not s.get("has_load_truth"):
            cells.append([_row_name(row)] + [DASH] * 8)
            continue
        share, travel = s["share_at_release"], s["travel_after_collision"]
        cells.append(
            [
                _row_name(row),
                _stats(s["release_delay"]),
                _stats(s["release_delay_from_onset"]),
                pct(share["median"] if share["n"] else None, 0),
                _pct(s["released_below_half_share"]),
                _sec(s["reaction_delay"]["mean"]),
                _stats(s["rest_delay"]),
                _sec(travel["median"] if travel["n"] else None),
                _pct(s["sensor_overload"]),
            ]
        )
    lines = [
        "What a wrist sensor can see (the release delay counted from other instants than the "
        "first table's first contact; the collision reaction scored to the arm at rest):",
        "",
        markdown_table(header, cells),
        "",
        "Load-transfer onset: the partner first carries 5 % of the object's weight. Reference: "
        f"the human giver of the KTH-RPL hand-over let go at about "
        f"{100 * HUMAN_SHARE_AT_RELEASE:.0f} % transfer.",
    ]
    return "\n".join(lines)


def _median_p95(stats: Mapping[str, Any] | None, digits: int = 3) -> str:
    """``median / p95`` of a stats dict, or a dash when empty (or absent: older runs)."""
    if not stats or not stats.get("n"):
        return DASH
    return f"{stats['median']:.{digits}f} / {stats['p95']:.{digits}f}"


def grip_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Markdown table of the grip's side of a release: when it completed (both robot pads
    below 2 N, the criterion the KTH giver is measured by) counted from first contact and
    from the moment the partner carried the KTH giver's let-go share (61.6 %), the robot's
    over-holding, the regrips, and the tug of war (the partner's pull beyond its share of the
    weight while the robot grips). Empty string when no row has them."""
    if not any(row["summary"].get("release_complete_from_contact") for row in rows):
        return ""
    header = [
        "policy",
        "release completion from first contact median / mean / p95 (s)",
        "completion minus the 61.6 % share median / p95 (s)",
        "over-holding median / mean / p95 (N·s)",
        "regripped %",
        "tug of war peak median / p95 (N)",
    ]
    cells = []
    for row in rows:
        s = row["summary"]
        complete = s.get("release_complete_from_contact")
        tug = _median_p95(s.get("tug_peak"), 2)
        if complete is None:
            cells.append([_row_name(row), DASH, DASH, DASH, DASH, tug])
            continue
        over = s["over_holding"]
        over_text = (
            DASH
            if not over["n"]
            else f"{over['median']:.3f} / {over['mean']:.3f} / {over['p95']:.3f}"
        )
        human_like = _median_p95(s.get("release_complete_from_human"))
        cells.append(
            [_row_name(row), _stats(complete), human_like, over_text, _pct(s["regripped"]), tug]
        )
    try:
        human = f"{human_release_delay()['release_delay_from_contact']:.3f} s"
    except (OSError, ValueError):
        human = "n/a (data not found)"
    try:
        kth_tug = measure_kth_tug()
        tug_ref = (
            f"{kth_tug.peak_n:.2f} N, {kth_tug.peak_n / kth_tug.weight_n:.2f} of the baton's "
            f"weight (the sensor's own reading before contact reaches {kth_tug.floor_n:.2f} N)"
        )
    except (OSError, ValueError):
        tug_ref = "n/a (data not found)"
    return "\n".join(
        [
            "The grip (release completion: both robot pads below 2 N; over-holding: the robot's "
            "grip force integrated while the partner carries 90 % of the weight; tug of war: "
            "the partner's force on the object beyond the upward part that carries its share "
            "of the weight, while the robot grips, over the episodes with a secure grasp):",
            "",
            markdown_table(header, cells),
            "",
            f"References: from first contact, the KTH-RPL human giver's grip was below 2 N after "
            f"{human}, when the taker carried 61.6 % (a human-like completion is 0 s after the "
            f"61.6 % share); the KTH partners' tug of war peaked at {tug_ref}.",
        ]
    )


def leaderboard_markdown(rows: Sequence[Mapping[str, Any]], title: str = "") -> str:
    """Markdown table of :func:`leaderboard` rows, headed by what the hand-over literature
    looks at: success, dropped objects (the safety measure), premature releases (before a
    secure grasp, whether the object fell or not), failures to let go, the release delay from
    first contact; then the reaction to collisions, and the human and LAAS references, each
    with the instant it counts from.

    Followed by :func:`wrist_truth_markdown` when a row has load-transfer ground truth.
    """
    header = [
        "policy",
        "n",
        "success % [95 % CI]",
        "dropped % [95 % CI]",
        "premature release %",
        "failure to let go %",
        "release delay from first contact median / mean / p95 (s)",
        "stopped/retracted on collision %",
        "stopped before any contact %",
    ]
    cells = [
        [
            _row_name(row),
            row["n"],
            _pct(s["success"]),
            _pct(s["dropped"]),
            _pct(s["false_positive_release"]),
            _pct(s["false_negative"]),
            _stats(s.get("release_delay_from_contact")),
            _pct(s["collision_stopped"]),
            _pct(s["spurious_stop"]),
        ]
        for row in rows
        for s in [row["summary"]]
    ]
    lines = [f"### {title}", ""] if title else []
    lines += [markdown_table(header, cells), "", reference_line()]
    for table in (wrist_truth_markdown(rows), grip_markdown(rows)):
        if table:
            lines += ["", table]
    return "\n".join(lines)


def reference_line() -> str:
    """The human and LAAS reference delays, each with the instant it counts from."""
    try:
        human = human_release_delay()
        kth = (
            "the KTH-RPL human giver's grip was below 2 N "
            f"{human['release_delay_from_contact']:.3f} s after the taker's first touch "
            f"({human['release_delay']:.2f} s after the taker's grip onset)"
        )
    except (OSError, ValueError):
        kth = "the KTH-RPL human giver: n/a (data not found)"
    return (
        f"References, release delay from first contact: {kth}. The LAAS robot reacted "
        f"{PAPER_MEAN_REACTION_DELAY:.2f} s (mean) after the event its classifier detected, "
        "which counts from the grasp, not from first contact."
    )


def target_check(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Where the best policy that has targets stands against them
    (:data:`handover_gym.evaluation.targets.POLICY_TARGETS`): the main job's verdict."""
    best = next((r for r in rows if tgt.targets_for(r["policy"])), None)
    if best is None:
        return {}
    targets = tgt.targets_for(best["policy"])
    values = {t.metric: best.get(t.metric) for t in targets}
    return {
        "policy": best["policy"],
        "targets": {t.metric: t.describe() for t in targets},
        "values": values,
        "met": tgt.check(targets, values),
    }


# -- generalisation ---------------------------------------------------------------------------
#: Condition of the rows that pool every condition of a policy.
ALL_CONDITIONS = "all"


def episode_conditions(suite: Any) -> dict[int, str]:
    """``{episode index: condition}`` of a suite (:class:`~handover_gym.evaluation.suites.Suite`).

    An episode without a ``condition`` is named after its narrowing
    (``"speeds=fast,rings=2"``), or ``"all"`` when it narrows nothing.
    """
    out: dict[int, str] = {}
    for i, episode in enumerate(suite.episodes):
        name = episode.condition
        if name is None:
            kwargs = suite.episode_env_kwargs(i)
            parts = [
                f"{k}={'/'.join(str(v) for v in kwargs[k])}"
                for k in sorted(kwargs)
                if k not in ("behaviours", "obstacles") and isinstance(kwargs[k], list)
            ]
            name = ",".join(parts) or ALL_CONDITIONS
        out[i] = name
    return out


def _target_marks(policy: str, values: Mapping[str, float | None]) -> dict[str, bool]:
    """``{metric: met}`` for the targets of ``policy`` (empty when it has none)."""
    return tgt.check(tgt.targets_for(policy), values)


def generalisation_rows(
    runs: Mapping[str, Sequence[EpisodeResult]], conditions: Mapping[int, str]
) -> list[dict[str, Any]]:
    """One row per policy and held-out condition (plus one pooling all of a policy's
    conditions, condition :data:`ALL_CONDITIONS`), scored by :func:`summarise` and marked
    against :data:`handover_gym.evaluation.targets.POLICY_TARGETS`.

    Parameters
    ----------
    runs : mapping
        ``{policy label: results}`` of a conditions suite (``heldout-v1``).
    conditions : mapping
        ``{episode index: condition name}`` (:func:`episode_conditions`).

    Returns
    -------
    list of dict
        ``policy``, ``condition``, ``n``, the rates ``success``, ``handed_over`` (of the
        obstacle-free firm grasps; ``handed_over_n`` of them), ``false_positive_release``,
        ``false_negative`` (of the secure grasps), ``release_delay_from_contact`` (median, s;
        ``None`` without load-transfer truth or releases), and ``targets``
        (``{metric: met}``, empty for a policy without targets).
    """
    order = list(dict.fromkeys(conditions[i] for i in sorted(conditions)))
    rows: list[dict[str, Any]] = []
    for label, results in runs.items():
        missing = sorted({r.episode_index for r in results} - set(conditions))
        if missing:
            raise ValueError(f"{label}: episodes {missing[:5]} have no condition")
        groups = {c: [r for r in results if conditions[r.episode_index] == c] for c in order}
        groups[ALL_CONDITIONS] = list(results)
        for condition, group in groups.items():
            if not group:
                continue
            s = summarise(group)
            handed = clear_firm_handed_over(group)
            values = {
                "success": _num(s.success.rate),
                "handed_over": _num(handed.rate),
                "dropped": _num(s.dropped.rate),
                "collision_stopped": _num(s.collision_stopped.rate),
                "false_positive_release": _num(s.false_positive_release.rate),
                "false_negative": _num(s.false_negative.rate),
                "release_delay_from_contact": _num(s.release_delay_from_contact.median),
            }
            rows.append(
                {
                    "policy": label,
                    "condition": condition,
                    "n": s.n,
                    **values,
                    "handed_over_n": handed.n,
                    "collision_stopped_n": s.collision_stopped.n,
                    "false_negative_n": s.false_negative.n,
                    "targets": _target_marks(label, values),
                }
            )
    return rows


def generalisation_markdown(rows: Sequence[Mapping[str, Any]], title: str = "") -> str:
    """Markdown table of :func:`generalisation_rows`, targets marked ✓ (met) / ✗ (not met)."""
    header = [
        "policy",
        "condition",
        "n",
        "success %",
        "firm grasps handed over %",
        "dropped %",
        "premature release %",
        "failure to let go %",
        "collisions stopped %",
        "release delay from first contact median (s)",
        "targets met",
    ]

    def cell(row: Mapping[str, Any], metric: str, n: int | None = None) -> str:
        text = pct(None if n == 0 else row.get(metric))
        met = row["targets"].get(metric)
        return text if met is None else f"{text} {'✓' if met else '✗'}"

    cells = []
    for row in rows:
        marks = row["targets"]
        cells.append(
            [
                row["policy"],
                row["condition"],
                row["n"],
                cell(row, "success"),
                cell(row, "handed_over", row["handed_over_n"]),
                cell(row, "dropped"),
                pct(row["false_positive_release"]),
                pct(None if row["false_negative_n"] == 0 else row["false_negative"]),
                cell(row, "collision_stopped", row.get("collision_stopped_n")),
                _sec(row["release_delay_from_contact"]),
                f"{sum(marks.values())}/{len(marks)}" if marks else DASH,
            ]
        )
    lines = [f"### {title}", ""] if title else []
    lines.append(markdown_table(header, cells))
    described = "; ".join(
        f"{name}: " + ", ".join(t.describe() for t in targets)
        for name, targets in tgt.POLICY_TARGETS.items()
    )
    lines += [
        "",
        f"Targets ({described}; `evaluation/targets.py`). Firm grasps handed over: "
        "obstacle-free firm grasps ending handed over; failures to let go: of the episodes "
        "with a secure grasp; collisions stopped: of the episodes with an obstacle hit; the "
        "release delay from first contact counts every release at or after it. Other "
        "policies have no targets (–).",
    ]
    return "\n".join(lines)


#: What the dropped-objects table of a HandOver-v1 leaderboard counts.
DROPPED_NOTE = (
    "Dropped: the object fell (outcome `dropped`: it reached the floor, or fell with neither "
    "the gripper nor the partner's pads touching it), of the episodes. A false-positive "
    "release (the robot let go without a secure grasp) that did not drop the object either "
    "left it held up until the episode ended (outcome `kept`: in the partner's weak grip, on "
    "the palm, or on an obstacle) or was followed by a secure grasp (`handed_over`)."
)


def write_leaderboard(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    title: str,
    runs: Mapping[str, Sequence[EpisodeResult]] | None = None,
    generalisation: Sequence[Mapping[str, Any]] | None = None,
    generalisation_title: str = "",
) -> Path:
    """Write ``leaderboard.md`` and ``leaderboard.json`` into ``out_dir``; return the .md.

    With ``runs``, the markdown also gets success and false-positive release per behaviour,
    and, when the runs have load-transfer ground truth (HandOver-v1), the objects dropped per
    behaviour (:data:`DROPPED_NOTE`); with ``generalisation`` (:func:`generalisation_rows` of
    a held-out conditions suite) the generalisation table under ``generalisation_title``, and
    the JSON a ``generalisation`` entry. Without them both files are what they always were.
    Both files are written atomically.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "leaderboard.md"
    text = leaderboard_markdown(rows, title)
    if runs:
        text += "\n\n" + behaviour_table(runs, "success")
        text += "\n\n" + behaviour_table(runs, "false_positive_release")
        if any(r.has_load_truth for results in runs.values() for r in results):
            text += "\n\n" + behaviour_table(runs, "dropped") + "\n\n" + DROPPED_NOTE
    if generalisation:
        text += "\n\n" + generalisation_markdown(generalisation, generalisation_title)
    atomic_write(md, (text + "\n").encode())
    payload: dict[str, Any] = {"title": title, "rows": list(rows), "targets": target_check(rows)}
    if generalisation:
        payload["generalisation"] = {
            "title": generalisation_title,
            "targets": {
                name: {t.metric: t.describe() for t in targets}
                for name, targets in tgt.POLICY_TARGETS.items()
            },
            "rows": list(generalisation),
        }
    try:
        payload["human"] = human_release_delay()
    except (OSError, ValueError):
        payload["human"] = None
    payload["paper_mean_reaction_delay"] = PAPER_MEAN_REACTION_DELAY
    atomic_write(out / "leaderboard.json", (json.dumps(payload, indent=2) + "\n").encode())
    return md


# -- plots ----------------------------------------------------------------------------------
def _figure(width: float = 7.0, height: float = 4.0) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def plot_outcomes(runs: Mapping[str, Sequence[EpisodeResult]], path: str | Path) -> Path:
    """Stacked outcome fractions per policy (rows) and partner behaviour (columns)."""
    behaviours = sorted({r.behaviour for rs in runs.values() for r in rs})
    fig = _figure(3.0 + 2.2 * len(behaviours), 1.2 + 0.45 * len(runs))
    axes = fig.subplots(1, max(1, len(behaviours)), sharey=True, squeeze=False)[0]
    colours = dict(zip(OUTCOMES, ("C2", "C3", "C1", "C4", "C0", "C7"), strict=True))
    labels = list(runs)
    for ax, behaviour in zip(axes, behaviours, strict=False):
        left = np.zeros(len(labels))
        for outcome in OUTCOMES:
            frac = []
            for label in labels:
                rs = [r for r in runs[label] if r.behaviour == behaviour]
                frac.append(sum(r.outcome == outcome for r in rs) / len(rs) if rs else 0.0)
            ax.barh(labels, frac, left=left, color=colours[outcome], label=outcome)
            left += np.asarray(frac)
        ax.set_title(behaviour)
        ax.set_xlim(0, 1)
        ax.set_xlabel("fraction of episodes")
    axes[-1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_release_delays(runs: Mapping[str, Sequence[EpisodeResult]], path: str | Path) -> Path:
    """Box plots of release delays per policy, with the paper's and the human figure."""
    fig = _figure()
    ax = fig.subplots()
    labels = [k for k, rs in runs.items() if any(r.release_delay is not None for r in rs)]
    data = [[r.release_delay for r in runs[k] if r.release_delay is not None] for k in labels]
    if data:
        ax.boxplot(data, orientation="horizontal", tick_labels=labels)
    ax.axvline(PAPER_MEAN_REACTION_DELAY, color="C3", ls="--", label="LAAS robot mean 0.37 s")
    try:
        human = human_release_delay()["release_delay"]
        ax.axvline(human, color="C2", ls=":", label=f"human giver {human:.2f} s (KTH)")
    except (OSError, ValueError):
        pass
    ax.set_xlabel("release delay after the secure grasp (s)")
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_share_at_release(runs: Mapping[str, Sequence[EpisodeResult]], path: str | Path) -> Path:
    """Box plots of the partner's share of the load at release per policy (load truth only).

    Marks the 50 % line of the below-half rate and the KTH human giver's 61 % transfer.
    """
    fig = _figure()
    ax = fig.subplots()
    labels = [
        k
        for k, rs in runs.items()
        if any(r.share_at_release is not None and r.release_time is not None for r in rs)
    ]
    data = [
        [100 * r.share_at_release for r in runs[k] if r.share_at_release is not None]
        for k in labels
    ]
    if data:
        ax.boxplot(data, orientation="horizontal", tick_labels=labels)
    ax.axvline(100 * HALF_SHARE, color="C3", ls="--", label="half the load")
    ax.axvline(
        100 * HUMAN_SHARE_AT_RELEASE,
        color="C2",
        ls=":",
        label=f"human giver {100 * HUMAN_SHARE_AT_RELEASE:.0f} % (KTH)",
    )
    ax.set_xlim(-2, 102)
    ax.set_xlabel("partner's share of the object's weight at the release command (%)")
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_reaction_cdf(runs: Mapping[str, Sequence[EpisodeResult]], path: str | Path) -> Path:
    """Empirical CDF of the reaction delay to collisions (unstopped collisions never reach 1)."""
    fig = _figure()
    ax = fig.subplots()
    all_delays = [
        r.reaction_delay for rs in runs.values() for r in rs if r.reaction_delay is not None
    ]
    right = 1.1 * max(all_delays, default=1.0)
    for label, results in runs.items():
        collided = [r for r in results if r.collided]
        if not collided:
            continue
        delays = np.sort([r.reaction_delay for r in collided if r.reaction_delay is not None])
        y = np.arange(1, len(delays) + 1) / len(collided)
        last = y[-1] if y.size else 0.0
        ax.step(np.r_[0.0, delays, right], np.r_[0.0, y, last], where="post", label=label)
    ax.set_xlabel("reaction delay: stop/retract time - first obstacle collision (s)")
    ax.set_ylabel("fraction of collision episodes stopped")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_event_view(
    result: EpisodeResult,
    ft_time: np.ndarray,
    ft: np.ndarray,
    path: str | Path,
    window: tuple[float, float] = (-0.6, 1.0),
) -> Path:
    """The LAAS paper's Fig. 15 view: wrist force around an event.

    Plots F = |Fx + Fy + Fz| (the paper's summed-component magnitude) of the compensated
    wrench around the episode's event (secure grasp, else first collision, else first
    contact), with the event, the detector's grasp/collision probabilities and the robot's
    release/stop marked.
    """
    candidates = (
        ("secure grasp", result.secure_grasp_time),
        ("collision", min(result.collision_times) if result.collision_times else None),
        ("first contact", result.first_contact_time),
    )
    name, event = next(((n, t) for n, t in candidates if t is not None), ("", None))
    centre = event if event is not None else 0.5 * result.duration
    lo, hi = centre + window[0], centre + window[1]
    mask = (ft_time >= lo) & (ft_time <= hi)
    fig = _figure(7.0, 4.5)
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    force = np.abs(ft[:, :3].sum(axis=1))
    ax.plot(ft_time[mask], force[mask], lw=0.8, color="k", label="|Fx+Fy+Fz| (N)")
    if event is not None:
        for a in (ax, ax2):
            a.axvline(event, color="C2", lw=1.5)
        ax.text(event, ax.get_ylim()[1], f" {name}", color="C2", va="top")
    for mark, label, colour in (
        (result.release_time, "release", "C0"),
        (result.stop_time, "stop", "C3"),
    ):
        if mark is not None and lo <= mark <= hi:
            for a in (ax, ax2):
                a.axvline(mark, color=colour, ls="--", lw=1.2)
            ax.text(mark, 0.9 * ax.get_ylim()[1], f" {label}", color=colour, va="top")
    ax.set_ylabel("force (N)")
    ax.set_title(
        f"episode {result.episode_index} ({result.behaviour}, {result.speed}): {result.outcome}"
    )
    if result.detector_times:
        t = np.asarray(result.detector_times)
        p = np.asarray(result.detector_probabilities)
        m = (t >= lo) & (t <= hi)
        ax2.plot(t[m], p[m, 1], color="C0", label="P(grasp)")
        ax2.plot(t[m], p[m, 0], color="C3", label="P(collision)")
        ax2.legend(fontsize="small", loc="upper left")
    ax2.set_ylim(-0.02, 1.02)
    ax2.set_ylabel("detector")
    ax2.set_xlabel("time (s)")
    fig.savefig(path, dpi=120)
    return Path(path)


def write_plots(runs: Mapping[str, Sequence[EpisodeResult]], out_dir: str | Path) -> list[Path]:
    """Write the outcome, release-delay and reaction-delay plots into ``out_dir``.

    With load-transfer ground truth also the share at release (``share_at_release.png``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_outcomes(runs, out / "outcomes.png"),
        plot_release_delays(runs, out / "release_delays.png"),
        plot_reaction_cdf(runs, out / "reaction_cdf.png"),
    ]
    if any(r.has_load_truth for rs in runs.values() for r in rs):
        paths.append(plot_share_at_release(runs, out / "share_at_release.png"))
    return paths


def replay_event_view(
    suite: Any, index: int, policy: str, path: str | Path, window: tuple[float, float] = (-0.6, 1.0)
) -> Path:
    """Replay episode ``index`` of ``suite`` with ``policy`` and draw its Fig. 15 view.

    Episodes are seeded, so the replay is the episode of the results file.
    """
    from handover_gym.evaluation.runner import (
        EnvCache,
        PolicySpec,
        Trace,
        episode_setup,
        policy_env_kwargs,
        run_episode,
    )

    spec = PolicySpec.parse(policy)
    policy_obj = spec.build()
    kwargs = {**suite.episode_env_kwargs(index), **policy_env_kwargs(policy_obj)}
    seed = suite.episodes[index].seed
    build_kwargs, options = episode_setup(suite.env_id, kwargs, seed)
    cache = EnvCache(suite.env_id)
    try:
        trace = Trace()
        result = run_episode(
            cache.get(build_kwargs),
            policy_obj,
            seed,
            kwargs,
            episode_index=index,
            policy_label=spec.label,
            options=options,
            trace=trace,
        )
    finally:
        cache.close()
    ft_time, ft = trace.arrays()
    return plot_event_view(result, ft_time, ft, path, window)
