"""Release frontier: dropped objects against release delay, HandOver-v1 and v2 side by side.

A study run from a checkout (it is not part of the installed package)::

    python studies/release_frontier.py --out docs/reports/frontier

A binary release that reads the partner's share of the load faces one trade-off: a weak grasp
(a grip that holds only part of the weight) follows the same load transfer as a firm one until
its grip gives out, so a rule that never drops a weak grasp has to wait until the partner
carries more than any weak grip can hold, and a bump pushes the object up (the share spikes)
without any grasp at all. HandOver-v2 commands the grip instead of one bit: its policies can
lower the grip as the load moves, re-grip on a slip, or probe the partner's grasp.

The study measures the trade-off with the sensor-limited oracle
(:class:`~handover_gym.policies.reference.SensorLimitedOraclePolicy`, spec
``sensor-oracle:share=X``: it releases when the *true* partner share passes ``X``, the best
any wrist-only rule reading the share can do) at the shares :data:`DEFAULT_SHARES` on one suite
(default ``standard-v1``), plus any policy given with ``--policies`` on that suite and any given
with ``--v2-policies`` on a second suite of the same seeds (default ``standard-v2``). A
``--v2-policies`` name that no policy of the registry has is skipped with a message. The
episodes are played by the benchmark's runner
(:func:`~handover_gym.evaluation.runner.run_suite`: worker processes, one resumable,
header-checked results file per policy under ``<out>/<suite>/<label>.jsonl``, so a second run
resumes and never mixes results of another suite, env code, model or policy parameters) and
scored by :func:`~handover_gym.evaluation.metrics.summarise`.

The headline is the dropped object (outcome ``dropped``, of all episodes, with its 95 % Wilson
interval) against the median release delay from first contact. Which delay a point uses
depends on what the policy commands (:data:`DELAY_MEASURES`): a binary release is timed at its
release command, a policy that commands the grip at the release's completion (both robot pads
below 2 N, the KTH giver's criterion); a binary row gives its completion too. The
false-positive releases (let go without a secure grasp, whether the object fell or not) stay
as a second table.

Writes ``frontier.md``, ``frontier.json`` (both atomically) and ``frontier.png`` into
``--out``: the drops table, the false-positive table, the figure (the v1 oracle sweep as the
frontier line, v2 points hollow) and a conclusion computed from the rows (:func:`conclusion`).

Examples::

    python studies/release_frontier.py
    python studies/release_frontier.py --policies detector-trigger learned \\
        --v2-policies graded-release probe-release learned-grip
    python studies/release_frontier.py --suite weak-grasps-v1 --v2-suite weak-grasps-v2 \\
        --shares 0.5 0.7 0.9 --v2-policies graded-release --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from handover_gym.detectors.fileio import atomic_write, machine
from handover_gym.detectors.tables import markdown_table, pct, sec
from handover_gym.envs.spaces import HANDOVER_BEHAVIOURS
from handover_gym.evaluation.metrics import (
    DelayStats,
    EpisodeResult,
    Rate,
    summarise,
)
from handover_gym.evaluation.suites import DEFAULT_SUITE, Suite, load_suite
from handover_gym.evaluation.targets import BINARY_RELEASE

#: Registry name of the sensor-limited oracle.
ORACLE = "sensor-oracle"
#: Load shares of the oracle played by default (partner's share of the object's weight).
DEFAULT_SHARES: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9)
#: The suite ``--v2-policies`` play on by default (``standard-v1``'s seeds on HandOver-v2).
DEFAULT_V2_SUITE = "standard-v2"
#: Default output folder.
DEFAULT_OUT = "runs/frontier"
#: How the study is run; the report's first line names it with the arguments.
COMMAND = "python studies/release_frontier.py"
#: Partner behaviours whose false-positive releases the second table counts apart.
WEAK, BUMP = "weak_grasp", "bump"
#: The delay each point is drawn at: ``command`` for a binary release, ``completion`` for a
#: policy that commands the grip (``commands_grip``), both from first contact.
DELAY_MEASURES: dict[str, str] = {
    "command": (
        "release command minus first contact (s), median over the episodes released at or "
        "after the first contact, drops included (the benchmark's release delay from first "
        "contact)"
    ),
    "completion": (
        "release completion (both robot pads below 2 N, the KTH giver's criterion) minus first "
        "contact (s), median over the episodes whose release completed at or after the first "
        "contact, drops included (the grip table's release_complete_from_contact)"
    ),
}


def drop_target() -> float:
    """The benchmark's bound on dropped objects (a share of the episodes,
    :data:`~handover_gym.evaluation.targets.BINARY_RELEASE`).

    >>> drop_target()
    0.01
    """
    return next(t.bound for t in BINARY_RELEASE if t.metric == "dropped")


# -- input ----------------------------------------------------------------------------------
def check_shares(shares: Sequence[float]) -> list[float]:
    """``shares`` as floats if each is in (0, 1] and none repeats, else ``ValueError``.

    >>> check_shares([0.5, 1])
    [0.5, 1.0]
    """
    out = [float(s) for s in shares]
    if not out:
        raise ValueError("--shares: give at least one share")
    bad = [s for s in out if not 0.0 < s <= 1.0]  # NaN fails too
    if bad:
        raise ValueError(f"--shares: every share must be in (0, 1], got {bad}")
    if len(set(out)) != len(out):
        raise ValueError(f"--shares: a share is listed twice: {out}")
    return out


def oracle_spec(share: float) -> Any:
    """The :class:`~handover_gym.evaluation.runner.PolicySpec` of the oracle at ``share``.

    >>> str(oracle_spec(0.75)), oracle_spec(0.75).label
    ('sensor-oracle:share=0.75', 'sensor-oracle_share=0.75')
    """
    from handover_gym.evaluation.runner import PolicySpec

    return PolicySpec(ORACLE, {"share": float(share)})


# -- scoring --------------------------------------------------------------------------------
def _rate(rate: Rate) -> dict[str, Any]:
    """A :class:`Rate` as a JSON-ready dict (``nan`` rate of an empty set as ``None``)."""
    out = rate._asdict()
    out["rate"] = None if math.isnan(rate.rate) else rate.rate
    return out


def _median(stats: DelayStats) -> float | None:
    return None if math.isnan(stats.median) else stats.median


def frontier_row(
    label: str,
    results: Sequence[EpisodeResult],
    share: float | None = None,
    *,
    commands_grip: bool = False,
    suite: str = "",
    v2: bool = False,
) -> dict[str, Any]:
    """Scores of one policy's results.

    Parameters
    ----------
    label : str
        Policy label.
    results : sequence of EpisodeResult
        Its episodes.
    share : float, optional
        The oracle's share (``None`` for another policy).
    commands_grip : bool
        Whether the policy commands the grip (its point is drawn at the release completion).
    suite : str
        The suite it played.
    v2 : bool
        Whether it is a ``--v2-policies`` row.

    Returns
    -------
    dict
        ``policy``, ``suite``, ``v2``, ``share``, ``n``, ``commands_grip``; ``dropped`` (a
        rate dict: ``k``, ``n``, ``rate``, Wilson ``low`` / ``high``); ``delay_measure`` (a key
        of :data:`DELAY_MEASURES`) and ``delay``, the median it names, with ``delay_n``;
        ``release_delay_from_contact`` (release command, median, s) with ``release_delay_n``;
        ``release_complete_from_contact`` (median, s) with ``release_complete_n``;
        ``handed_over`` (obstacle-free firm grasps ending handed over, a rate dict);
        ``false_positive_release`` (a rate dict) and how many of those releases were weak
        grasps (``fp_weak``), bumps (``fp_bump``), other behaviours (``fp_other``) and ended
        ``dropped`` (``fp_dropped``); ``weak_false_positive`` (of the weak grasps);
        ``firm_release_delay_from_contact`` (release command, median over the obstacle-free
        firm grasps, s) with ``firm_release_delay_n``.
    """
    s = summarise(results)
    fp = [r for r in results if r.false_positive_release]
    firm = [r for r in results if r.behaviour in HANDOVER_BEHAVIOURS and not r.collided]
    weak = [r for r in results if r.behaviour == WEAK]
    firm_delay = DelayStats.of(r.release_delay_from_contact for r in firm)
    command, complete = s.release_delay_from_contact, s.release_complete_from_contact
    chosen = complete if commands_grip else command
    return {
        "policy": label,
        "suite": suite,
        "v2": v2,
        "share": share,
        "n": s.n,
        "commands_grip": commands_grip,
        "dropped": _rate(s.dropped),
        "delay_measure": "completion" if commands_grip else "command",
        "delay": _median(chosen),
        "delay_n": chosen.n,
        "release_delay_from_contact": _median(command),
        "release_delay_n": command.n,
        "release_complete_from_contact": _median(complete),
        "release_complete_n": complete.n,
        "handed_over": _rate(Rate.of(r.outcome == "handed_over" for r in firm)),
        "false_positive_release": _rate(s.false_positive_release),
        "fp_weak": sum(r.behaviour == WEAK for r in fp),
        "fp_bump": sum(r.behaviour == BUMP for r in fp),
        "fp_other": sum(r.behaviour not in (WEAK, BUMP) for r in fp),
        "fp_dropped": sum(r.outcome == "dropped" for r in fp),
        "weak_false_positive": _rate(Rate.of(r.false_positive_release for r in weak)),
        "firm_release_delay_from_contact": _median(firm_delay),
        "firm_release_delay_n": firm_delay.n,
    }


def _oracle_rows(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The main suite's oracle rows by share."""
    picked = (r for r in rows if r["share"] is not None and not r["v2"])
    return sorted(picked, key=lambda r: r["share"])


def frontier_at(rows: Sequence[Mapping[str, Any]], delay: float | None) -> float | None:
    """The oracle line's drop rate at ``delay`` (s): linear between the oracle rows' points
    taken in order of delay; ``None`` outside the delays they span or without two points.

    >>> line = [{"share": s, "v2": False, "delay": d, "dropped": {"rate": p}}
    ...         for s, d, p in [(0.5, 0.4, 0.2), (0.9, 0.6, 0.0)]]
    >>> frontier_at(line, 0.5), frontier_at(line, 0.7)
    (0.1, None)
    """
    points = sorted(
        (r["delay"], r["dropped"]["rate"])
        for r in _oracle_rows(rows)
        if r["delay"] is not None and r["dropped"]["rate"] is not None
    )
    if delay is None or len(points) < 2 or not points[0][0] <= delay <= points[-1][0]:
        return None
    x, y = zip(*points, strict=True)
    return round(float(np.interp(delay, x, y)), 12)


def _position(row: Mapping[str, Any], frontier: float | None) -> str:
    """Where a row lies against the oracle line: ``below`` (its whole interval),
    ``below-point`` (its rate only), ``not-below`` or ``outside`` (no line at its delay)."""
    if frontier is None or row["dropped"]["rate"] is None:
        return "outside"
    if row["dropped"]["high"] < frontier:
        return "below"
    return "below-point" if row["dropped"]["rate"] < frontier else "not-below"


def conclusion(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """What the rows show, computed from them.

    Returns
    -------
    dict
        ``shares_tried``; ``drop_safe_share``: the smallest oracle share whose drops are at
        most :func:`drop_target` of its episodes (``None``: none of the shares tried), with
        that row's ``drop_safe_row``; ``within_target``: the labels (``suite/policy``) of
        every row within it; ``against_frontier``: per non-oracle row its ``policy``,
        ``suite``, ``frontier`` (the oracle line's drop rate at its delay, :func:`frontier_at`)
        and ``position`` (``below``, ``below-point``, ``not-below`` or ``outside``).
    """
    oracle = _oracle_rows(rows)
    budget = drop_target()
    safe = next((r for r in oracle if r["n"] and r["dropped"]["k"] <= budget * r["n"]), None)
    against = []
    for row in rows:
        if row["share"] is not None and not row["v2"]:
            continue
        line = frontier_at(rows, row["delay"])
        against.append(
            {
                "policy": row["policy"],
                "suite": row["suite"],
                "frontier": line,
                "position": _position(row, line),
            }
        )
    return {
        "shares_tried": [r["share"] for r in oracle],
        "drop_safe_share": None if safe is None else safe["share"],
        "drop_safe_row": None if safe is None else safe["policy"],
        "within_target": [
            f"{r['suite']}/{r['policy']}"
            for r in rows
            if r["dropped"]["rate"] is not None and r["dropped"]["k"] <= budget * r["n"]
        ],
        "against_frontier": against,
    }


# -- report ---------------------------------------------------------------------------------
def _pct(rate: Mapping[str, Any]) -> str:
    return pct(rate, ci=True, counts=True)


def _count(rate: Mapping[str, Any]) -> str:
    return pct(rate, counts=True)


def _delay(value: float | None) -> str:
    return "not measured (no release)" if value is None else f"{value:.3f} s"


def _drops(rate: Mapping[str, Any]) -> str:
    """A drop rate in words: ``2.8 % [1.2, 6.3], 5 of 180``.

    >>> _drops({"k": 5, "n": 180, "rate": 5 / 180, "low": 0.0119, "high": 0.0634})
    '2.8 % [1.2, 6.3], 5 of 180'
    """
    return f"{pct(rate)} % [{pct(rate['low'])}, {pct(rate['high'])}], {rate['k']} of {rate['n']}"


def _name(row: Mapping[str, Any]) -> str:
    """A row's name in the tables and the figure: its label, ``(v2)`` for a v2 row."""
    return f"{row['policy']} (v2)" if row["v2"] else row["policy"]


#: How the conclusion words a row's place against the oracle line (:func:`_position`).
POSITION_TEXT: dict[str, str] = {
    "below": "below the v1 frontier, its whole interval too",
    "below-point": "below the v1 frontier, its interval reaching it",
    "not-below": "not below the v1 frontier",
    "outside": "outside the delays the v1 frontier spans",
}


def conclusion_text(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any]) -> str:
    """The report's conclusion in words, from :func:`conclusion` and the rows."""
    by_name = {(r["suite"], r["policy"]): r for r in rows}
    tried = ", ".join(f"{s:g}" for s in summary["shares_tried"])
    budget = f"{100 * drop_target():g} %"
    label = summary["drop_safe_row"]
    if label is None:
        parts = [
            f"None of the oracle's shares tried ({tried}) drops at most {budget} of the objects."
        ]
    else:
        row = next(r for r in _oracle_rows(rows) if r["policy"] == label)
        parts = [
            f"The smallest share of the sensor-limited oracle that drops at most {budget} of "
            f"the objects is {row['share']:g} (dropped {_drops(row['dropped'])}), released "
            f"{_delay(row['delay'])} after first contact (release completion "
            f"{_delay(row['release_complete_from_contact'])})."
        ]
    for item in summary["against_frontier"]:
        row = by_name[(item["suite"], item["policy"])]
        if row["delay"] is None:
            parts.append(
                f"`{_name(row)}` drops {_drops(row['dropped'])} and has no release "
                f"{row['delay_measure']} to time: not on the chart."
            )
            continue
        line = (
            ""
            if item["frontier"] is None
            else f", where the v1 frontier drops {pct(item['frontier'])} %"
        )
        parts.append(
            f"`{_name(row)}` drops {_drops(row['dropped'])} at {_delay(row['delay'])} "
            f"({row['delay_measure']}){line}: {POSITION_TEXT[item['position']]}."
        )
    within = ", ".join(f"`{x}`" for x in summary["within_target"]) or "no row"
    parts.append(f"Within the benchmark's drop target ({budget}): {within}.")
    return " ".join(parts)


def _drops_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The headline table: drops with their intervals against the delays."""
    return markdown_table(
        [
            "policy",
            "suite",
            "n",
            "dropped % [95 % CI] (k/n)",
            "delay drawn",
            "its median from first contact (s)",
            "release command from first contact median (s)",
            "release completion from first contact median (s)",
            "obstacle-free firm grasps handed over % (k/n)",
        ],
        [
            [
                _name(row),
                row["suite"],
                row["n"],
                _pct(row["dropped"]),
                row["delay_measure"],
                sec(row["delay"]),
                sec(row["release_delay_from_contact"]),
                sec(row["release_complete_from_contact"]),
                _count(row["handed_over"]),
            ]
            for row in rows
        ],
    )


def _false_positive_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The second table: releases without a secure grasp, whether the object fell or not."""
    return markdown_table(
        [
            "policy",
            "false-pos. release % [95 % CI] (k/n)",
            "of them weak grasps",
            "of them bumps",
            "of them ended dropped",
            "weak grasps released without a secure grasp % (k/weak)",
            "firm grasps' release command from first contact median (s)",
        ],
        [
            [
                _name(row),
                _pct(row["false_positive_release"]),
                row["fp_weak"],
                row["fp_bump"],
                row["fp_dropped"],
                _count(row["weak_false_positive"]),
                sec(row["firm_release_delay_from_contact"]),
            ]
            for row in rows
        ],
    )


def _suite_text(suite: Mapping[str, Any]) -> str:
    return (
        f"`{suite['name']}` (version {suite['version']}, digest {suite['digest']}, "
        f"{suite['n']} episodes, seeds {suite['seeds'][0]}-{suite['seeds'][1]}, "
        f"{suite['env_id']})"
    )


def markdown(payload: Mapping[str, Any]) -> str:
    """The report: how it was made, the two tables, the definitions and the conclusion."""
    mach, v2 = payload["machine"], payload["v2_suite"]
    rows = payload["rows"]
    lines = [
        "# Release frontier: dropped objects against release delay",
        "",
        f"Made by `{payload['command']}` in {payload['wall_time_s']:.0f} s "
        f"({payload['played']} episodes played, {payload['resumed']} resumed from the results "
        f"files; {payload['workers']} worker(s); machine: {mach['cpu']}, nproc "
        f"{mach['nproc']}, load average {mach['load_avg_1min']} at the end).",
        "",
        f"Suite {_suite_text(payload['suite'])}"
        + ("" if v2 is None else f"; v2 rows on {_suite_text(v2)}, the same seeds")
        + f". Oracle rows: the sensor-limited oracle `{ORACLE}:share=X`, which releases in "
        "the period after the partner's true share of the object's weight passes X (the "
        "bound of any binary release reading the load share).",
    ]
    for item in payload["skipped"]:
        lines += ["", f"Skipped `{item['spec']}`: {item['reason']}."]
    lines += [
        "",
        _drops_table(rows),
        "",
        "Dropped: outcome `dropped`, of all episodes, 95 % Wilson interval. Delay drawn: "
        f"*command* for a binary release, {payload['delay_definitions']['command']}; "
        f"*completion* for a policy that commands the grip, "
        f"{payload['delay_definitions']['completion']}. A binary row gives its completion "
        "too (the gripper still has to open). Firm grasps: the obstacle-free firm grasps.",
        "",
        "False-positive releases (the robot let go without a secure grasp, before it or with "
        "none; some of these objects fall, the others stay in the partner's weak grip or on "
        "its palm):",
        "",
        _false_positive_table(rows),
        "",
        "## Conclusion",
        "",
        payload["conclusion_text"],
        "",
        "![frontier](frontier.png)",
    ]
    return "\n".join(lines) + "\n"


def _point(row: Mapping[str, Any]) -> tuple[float, float, list[list[float]]] | None:
    """A row's delay, drops (%) and interval bar, or None without a measured delay."""
    drop, delay = row["dropped"], row["delay"]
    if drop["rate"] is None or delay is None:
        return None
    y = 100 * drop["rate"]
    return delay, y, [[y - 100 * drop["low"]], [100 * drop["high"] - y]]


def _draw_oracle(ax: Any, rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The main suite's oracle rows by share, joined by a line and labelled with their share;
    returns the rows drawn."""
    drawn = [(r, p) for r in _oracle_rows(rows) if (p := _point(r)) is not None]
    for _, (x, y, err) in drawn:
        ax.errorbar([x], [y], yerr=err, fmt="o", color="C0", capsize=3)
    if drawn:
        ax.plot(
            [p[0] for _, p in drawn],
            [p[1] for _, p in drawn],
            "-",
            color="C0",
            label=f"{ORACLE} (v1, command), by share of the load",
        )
    for r, (x, y, _) in drawn:
        ax.annotate(f"{r['share']:g}", (x, y), xytext=(4, 4), textcoords="offset points")
    return [r for r, _ in drawn]


def _draw_others(ax: Any, rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Every other row as a labelled marker with its interval (v2 rows hollow); returns the
    rows drawn."""
    drawn = []
    others = [r for r in rows if r["share"] is None or r["v2"]]
    for i, row in enumerate(others):
        point = _point(row)
        if point is None:
            continue
        x, y, err = point
        color = f"C{(i + 1) % 10}"
        face = "none" if row["v2"] else color
        ax.errorbar(
            [x],
            [y],
            yerr=err,
            fmt="sD^v<>p*"[i % 8],
            ms=8,
            capsize=3,
            color=color,
            mfc=face,
            label=f"{_name(row)}, {row['delay_measure']}",
        )
        drawn.append(row)
    return drawn


def plot(payload: Mapping[str, Any], path: str | Path) -> Path:
    """The frontier: dropped objects (%, with 95 % Wilson intervals) against the median delay
    from first contact (s) each row draws (:data:`DELAY_MEASURES`); the v1 oracle's shares
    joined by a line, other policies as labelled markers (v2 rows hollow), the benchmark's
    drop target dashed and the KTH giver's release completion dotted. Rows without a
    measured delay (no release) cannot be drawn and are named under the axes."""
    from handover_gym.evaluation.report import _figure

    fig = _figure(10.0, 5.0)
    ax = fig.subplots()
    rows = payload["rows"]
    drawn = _draw_oracle(ax, rows) + _draw_others(ax, rows)
    ax.axhline(
        100 * payload["drop_target"],
        color="0.35",
        ls="--",
        label=f"drop target {100 * payload['drop_target']:g} %",
    )
    human = payload["human_release_complete_from_contact"]
    if human is not None:
        ax.axvline(human, color="0.35", ls=":", label=f"KTH giver's completion {human:.3f} s")
    missing = [_name(r) for r in rows if not any(r is d for d in drawn)]
    right, top = ax.get_xlim()[1], ax.get_ylim()[1]
    ax.set_xlim(0.0, 1.05 * right)
    ax.set_ylim(-0.02 * top, top)  # a point at 0 % shows whole
    xlabel = "median delay from first contact (s): release command, or completion (grip)"
    if missing:
        xlabel += "\nnot drawn (no release): " + ", ".join(missing)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("dropped objects (% of episodes)")
    names = [payload["suite"]["name"]] + (
        [] if payload["v2_suite"] is None else [payload["v2_suite"]["name"]]
    )
    ax.set_title("release frontier on " + " and ".join(names))
    fig.legend(fontsize="small", loc="outside right upper")
    fig.savefig(path, dpi=120)
    return Path(path)


# -- the study ------------------------------------------------------------------------------
def _suite_info(suite: Suite) -> dict[str, Any]:
    seeds = [e.seed for e in suite.episodes]
    return {
        "name": suite.name,
        "version": suite.version,
        "digest": suite.digest,
        "n": len(suite),
        "env_id": suite.env_id,
        "seeds": [min(seeds), max(seeds)] if seeds else [None, None],
    }


class Planned(NamedTuple):
    """One row to play: its policy, the oracle's share (``None`` for another policy), its
    results file, its suite, whether it is a v2 row and whether it commands the grip."""

    spec: Any
    share: float | None
    path: Path
    suite: Suite
    v2: bool
    commands_grip: bool


def _unknown(spec: Any) -> str | None:
    """Why ``spec`` cannot be played here (no such policy, or its model file is missing),
    else None."""
    from handover_gym.policies import POLICY_NAMES

    if spec.name not in POLICY_NAMES:
        return f"no policy of that name in this checkout (known: {', '.join(POLICY_NAMES)})"
    try:
        spec.build()
    except FileNotFoundError as err:
        return f"its model file is missing ({err})"
    return None


def _v2_specs(
    suite: Suite, v2_suite: Suite | None, specs: Sequence[str]
) -> tuple[list[Any], list[dict[str, str]]]:
    """The ``--v2-policies`` that exist, and the skipped ones with why; refuses a v2 suite
    of other seeds than ``suite``'s."""
    from handover_gym.evaluation.benchmark import _split_specs
    from handover_gym.evaluation.runner import PolicySpec

    if not specs or v2_suite is None:
        return [], []
    ours, theirs = [e.seed for e in suite.episodes], [e.seed for e in v2_suite.episodes]
    if ours != theirs:
        raise ValueError(
            f"--v2-suite {v2_suite.name!r} does not play the seeds of --suite {suite.name!r} "
            f"in the same order ({len(theirs)} and {len(ours)} episodes)"
        )
    kept, skipped = [], []
    for text in _split_specs(list(specs)):
        spec = PolicySpec.parse(text)
        reason = _unknown(spec)
        if reason is None:
            kept.append(spec)
        else:
            skipped.append({"spec": str(spec), "reason": reason})
    return kept, skipped


def plan(
    suite: Suite,
    shares: Sequence[float],
    policies: Sequence[str],
    out: str | Path,
    *,
    v2_suite: Suite | None = None,
    v2_policies: Sequence[str] = (),
) -> tuple[list[Planned], list[dict[str, str]]]:
    """Check everything and return the rows to play and the skipped ``--v2-policies``.

    Nothing is written. Raises ``ValueError`` (with the runner's ``ResultsMismatch``) on a
    bad share, an unknown ``--policies`` name or bad arguments, a policy that commands a grip
    its suite's env does not or reads ground truth it does not report, a v2 suite of other
    seeds, a policy listed twice on one suite, or a results file another run wrote.
    """
    from handover_gym.evaluation.benchmark import _check_policy, _split_specs, commands_grip
    from handover_gym.evaluation.runner import PolicySpec, check_results_file

    rows: list[tuple[Any, float | None, Suite, bool]] = [
        (oracle_spec(s), s, suite, False) for s in check_shares(shares)
    ]
    rows += [(PolicySpec.parse(s), None, suite, False) for s in _split_specs(list(policies))]
    kept, skipped = _v2_specs(suite, v2_suite, v2_policies)
    if v2_suite is not None:
        rows += [(spec, None, v2_suite, True) for spec in kept]
    keys = [(s.name, spec.label) for spec, _, s, _ in rows]
    twice = sorted({f"{a}/{b}" for a, b in keys if keys.count((a, b)) > 1})
    if twice:
        raise ValueError(f"the same policy is listed twice: {twice}")
    grip: dict[str, bool] = {}
    truth: dict[str, frozenset[str] | None] = {}
    planned = []
    for spec, share, s, v2 in rows:
        if s.name not in grip:
            grip[s.name], truth[s.name] = commands_grip(s), None
        truth[s.name] = _check_policy(spec, s, grip[s.name], truth[s.name])
        path = Path(out) / s.name / f"{spec.label}.jsonl"
        check_results_file(path, s, spec)
        built = bool(getattr(spec.build(), "commands_grip", False))
        planned.append(Planned(spec, share, path, s, v2, built))
    return planned, skipped


def _human_completion() -> float | None:
    """The KTH giver's release completion from first contact (s), None without its data."""
    from handover_gym.evaluation.report import human_release_delay

    try:
        return round(human_release_delay()["release_delay_from_contact"], 6)
    except (OSError, ValueError):
        return None


def _results_files(rows_plan: Sequence[Planned]) -> dict[str, Any]:
    """Where each row's results are, and what its header says it was played with."""
    from handover_gym.evaluation.runner import header_env_code_digest, read_results

    files = {}
    for row in rows_plan:
        header = read_results(row.path)[0]
        files[f"{row.suite.name}/{row.spec.label}"] = {
            "path": str(row.path),
            "env_code_digest": header_env_code_digest(header),
            **{k: header.get(k) for k in ("model_digests", "versions")},
        }
    return files


def _score(rows_plan: Sequence[Planned]) -> list[dict[str, Any]]:
    """One :func:`frontier_row` per planned row, from its results file."""
    from handover_gym.evaluation.runner import read_results

    rows = []
    for row in rows_plan:
        results = sorted(read_results(row.path)[1], key=lambda r: r.episode_index)
        rows.append(
            frontier_row(
                row.spec.label,
                results,
                row.share,
                commands_grip=row.commands_grip,
                suite=row.suite.name,
                v2=row.v2,
            )
        )
    return rows


def run(
    suite_name: str = DEFAULT_SUITE,
    *,
    shares: Sequence[float] = DEFAULT_SHARES,
    policies: Sequence[str] = (),
    v2_policies: Sequence[str] = (),
    v2_suite_name: str = DEFAULT_V2_SUITE,
    out: str | Path = DEFAULT_OUT,
    workers: int = 1,
    progress: bool = True,
    command: str = "",
) -> dict[str, Any]:
    """Play the oracle at every share and the other policies; write the report into ``out``.

    Returns the JSON payload. Raises ``ValueError`` before anything is written on bad input
    (:func:`plan`, an unknown suite, ``workers`` below 1).
    """
    from handover_gym.evaluation.runner import run_suite

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
    suite = load_suite(suite_name)
    v2_suite = load_suite(v2_suite_name) if v2_policies else None
    rows_plan, skipped = plan(
        suite, shares, policies, out, v2_suite=v2_suite, v2_policies=v2_policies
    )
    for item in skipped:
        print(f"{COMMAND}: skipped {item['spec']}: {item['reason']}", file=sys.stderr)
    start = time.perf_counter()
    played = resumed = 0
    for row in rows_plan:
        summary = run_suite(row.suite, row.spec, row.path, workers=workers, progress=progress)
        played, resumed = played + summary.n_played, resumed + summary.n_resumed
    wall = time.perf_counter() - start
    rows = _score(rows_plan)
    summary_ = conclusion(rows)
    payload: dict[str, Any] = {
        "command": command or f"{COMMAND} --out {out}",
        "suite": _suite_info(suite),
        "v2_suite": None if v2_suite is None else _suite_info(v2_suite),
        "shares": [row.share for row in rows_plan if row.share is not None],
        "policies": [str(row.spec) for row in rows_plan if row.share is None and not row.v2],
        "v2_policies": [str(row.spec) for row in rows_plan if row.v2],
        "skipped": skipped,
        "workers": workers,
        "played": played,
        "resumed": resumed,
        "wall_time_s": round(wall, 1),
        "machine": machine(),
        "delay_definitions": dict(DELAY_MEASURES),
        "drop_target": drop_target(),
        "human_release_complete_from_contact": _human_completion(),
        "rows": rows,
        "conclusion": summary_,
        "conclusion_text": conclusion_text(rows, summary_),
        "results_files": _results_files(rows_plan),
    }
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "frontier.json", (json.dumps(payload, indent=1) + "\n").encode())
    atomic_write(folder / "frontier.md", markdown(payload).encode())
    plot(payload, folder / "frontier.png")
    return payload


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=COMMAND,
        description="Measure the trade-off between dropped objects and release delay of a "
        "binary release reading the partner's load share (the sensor-limited oracle at "
        "several shares), with other policies, and HandOver-v2's, on the same chart.",
    )
    p.add_argument(
        "--suite",
        default=DEFAULT_SUITE,
        help=f"bundled suite name or a suite .json path (default {DEFAULT_SUITE})",
    )
    p.add_argument(
        "--shares",
        nargs="+",
        type=float,
        default=list(DEFAULT_SHARES),
        metavar="X",
        help="load shares of the sensor-limited oracle, each in (0, 1] (default "
        + " ".join(f"{s:g}" for s in DEFAULT_SHARES)
        + ")",
    )
    p.add_argument(
        "--policies",
        nargs="+",
        default=[],
        metavar="SPEC",
        help="other policy specs 'name' or 'name:key=value,...' to play on --suite "
        "(default none), e.g. detector-trigger learned",
    )
    p.add_argument(
        "--v2-policies",
        nargs="+",
        default=[],
        metavar="SPEC",
        help="policy specs to play on --v2-suite and draw beside the others (default none), "
        "e.g. graded-release probe-release learned-grip; a name this checkout has no policy "
        "of is skipped with a message",
    )
    p.add_argument(
        "--v2-suite",
        default=DEFAULT_V2_SUITE,
        help=f"suite of --v2-policies, the seeds of --suite (default {DEFAULT_V2_SUITE})",
    )
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        help=f"output folder; results files go to OUT/<suite>/ (default {DEFAULT_OUT})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def _error(message: str) -> int:
    print(f"{COMMAND}: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run the command; return the exit code (2 on bad input, with nothing written)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    command = (f"{COMMAND} " + shlex.join(argv)).strip()
    try:
        payload = run(
            args.suite,
            shares=args.shares,
            policies=args.policies,
            v2_policies=args.v2_policies,
            v2_suite_name=args.v2_suite,
            out=args.out,
            workers=args.workers,
            progress=not args.no_progress,
            command=command,
        )
    except (ValueError, FileNotFoundError) as err:
        return _error(" ".join(str(err).split()))
    except KeyboardInterrupt:
        print(
            "\ninterrupted: results so far are kept; run the same command to resume.",
            file=sys.stderr,
        )
        return 130
    print(markdown(payload), end="")
    print(f"written: {Path(args.out) / 'frontier.md'}, frontier.json, frontier.png")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
