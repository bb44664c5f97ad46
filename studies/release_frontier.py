"""Release frontier: dropped objects against release delay for a load-share rule.

A study run from a checkout (it is not part of the installed package)::

    python studies/release_frontier.py --out docs/reports/frontier

The detector-and-policies round's targets (:data:`STUDIED_BOUNDS`) asked the
detector-trigger policy for at most 1 % false-positive releases (the
object drops) *and* a median release delay from first contact of at most 0.45 s on
``standard-v1``, and the learned policy for 1 % and 0.31 s. Any release rule that reads the
partner's share of the load faces one trade-off: a weak grasp (a grip that holds only part of
the weight) follows the same load transfer as a firm one until its grip gives out, so a rule
that never drops a weak grasp has to wait until the partner carries more than any weak grip
can hold, and a bump pushes the object up (the share spikes) without any grasp at all.

This study measures that trade-off with the sensor-limited oracle
(:class:`~handover_gym.policies.reference.SensorLimitedOraclePolicy`, spec
``sensor-oracle:share=X``: it releases when the *true* partner share passes ``X``, the best
any wrist-only rule reading the share can do) at the shares :data:`DEFAULT_SHARES`, plus any
policy given with ``--policies``, on one suite (default ``standard-v1``). The episodes are
played by the benchmark's runner (:func:`~handover_gym.evaluation.runner.run_suite`: worker
processes, one resumable, header-checked results file per policy under
``<out>/<suite>/<label>.jsonl``, so a second run resumes and never mixes results of another
suite, env code, model or policy parameters) and scored by
:func:`~handover_gym.evaluation.metrics.summarise`.

Writes ``frontier.md``, ``frontier.json`` (both atomically) and ``frontier.png`` into
``--out``: one row per policy (false-positive releases with 95 % Wilson intervals, how many
were weak grasps and bumps, obstacle-free firm grasps handed over, the benchmark's median
release delay from first contact, the weak grasps' own drop rate and the firm grasps' own
median delay), the frontier figure with the benchmark's targets and a conclusion computed
from the rows (:func:`conclusion`).

Examples::

    python studies/release_frontier.py
    python studies/release_frontier.py --policies detector-trigger:load_share=0.8 learned
    python studies/release_frontier.py --suite weak-grasps-v1 --shares 0.5 0.7 0.9 --workers 2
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
from typing import Any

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

#: Registry name of the sensor-limited oracle.
ORACLE = "sensor-oracle"
#: Load shares of the oracle played by default (partner's share of the object's weight).
DEFAULT_SHARES: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9)
#: Default output folder.
DEFAULT_OUT = "runs/frontier"
#: How the study is run; the report's first line names it with the arguments.
COMMAND = "python studies/release_frontier.py"
#: Largest share of the suite's episodes the weak grasps may drop in :func:`conclusion`
#: (the benchmark's false-positive target, 1 %).
WEAK_DROP_BUDGET = 0.01
#: Partner behaviours whose false-positive releases the table counts apart.
WEAK, BUMP = "weak_grasp", "bump"
#: What the delay column measures (the benchmark's definition).
DELAY_DEFINITION = (
    "release time minus first-contact time (s), median over every episode released at or "
    "after the first contact, drops included (the benchmark's release delay from first "
    "contact, metrics.summarise)"
)


#: The bounds this study puts its frontier against: the false-positive and delay targets of
#: the detector-and-policies round, which the frontier showed out of a binary release's reach
#: (the benchmark's targets since count drops: ``evaluation/targets.py``).
STUDIED_BOUNDS: dict[str, dict[str, float]] = {
    "detector-trigger": {"false_positive_release": 0.01, "release_delay_from_contact": 0.45},
    "learned": {"false_positive_release": 0.01, "release_delay_from_contact": 0.31},
}


def targets() -> dict[str, dict[str, float]]:
    """The false-positive and delay bounds by policy (:data:`STUDIED_BOUNDS`).

    >>> targets()["detector-trigger"]
    {'false_positive_release': 0.01, 'release_delay_from_contact': 0.45}
    """
    return {name: dict(bounds) for name, bounds in STUDIED_BOUNDS.items()}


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
    label: str, results: Sequence[EpisodeResult], share: float | None = None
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

    Returns
    -------
    dict
        ``policy``, ``share``, ``n``; ``false_positive_release`` (a rate dict: ``k``, ``n``,
        ``rate``, Wilson ``low`` / ``high``) and how many of those releases were weak grasps
        (``fp_weak``), bumps (``fp_bump``) and other behaviours (``fp_other``), and how many
        of them ended ``dropped`` (``fp_dropped``; the others ended with the object still in
        the partner's weak grip);
        ``handed_over`` (obstacle-free firm grasps ending handed over, a rate dict);
        ``release_delay_from_contact`` (median, s, :data:`DELAY_DEFINITION`) with
        ``release_delay_n`` releases; ``weak_false_positive`` (weak grasps released
        without a secure grasp, of the weak grasps); ``firm_release_delay_from_contact``
        (median over the obstacle-free firm grasps, s) with its ``firm_release_delay_n``;
        and ``targets`` (``{policy name: met}``: both bounds of :func:`targets`).
    """
    s = summarise(results)
    fp = [r for r in results if r.false_positive_release]
    firm = [r for r in results if r.behaviour in HANDOVER_BEHAVIOURS and not r.collided]
    weak = [r for r in results if r.behaviour == WEAK]
    firm_delay = DelayStats.of(r.release_delay_from_contact for r in firm)
    row: dict[str, Any] = {
        "policy": label,
        "share": share,
        "n": s.n,
        "false_positive_release": _rate(s.false_positive_release),
        "fp_weak": sum(r.behaviour == WEAK for r in fp),
        "fp_bump": sum(r.behaviour == BUMP for r in fp),
        "fp_other": sum(r.behaviour not in (WEAK, BUMP) for r in fp),
        "fp_dropped": sum(r.outcome == "dropped" for r in fp),
        "handed_over": _rate(Rate.of(r.outcome == "handed_over" for r in firm)),
        "release_delay_from_contact": _median(s.release_delay_from_contact),
        "release_delay_n": s.release_delay_from_contact.n,
        "weak_false_positive": _rate(Rate.of(r.false_positive_release for r in weak)),
        "firm_release_delay_from_contact": _median(firm_delay),
        "firm_release_delay_n": firm_delay.n,
    }
    row["targets"] = {name: meets(row, bounds) for name, bounds in targets().items()}
    return row


def meets(row: Mapping[str, Any], bounds: Mapping[str, float]) -> bool:
    """Whether ``row`` meets both bounds (false-positive rate and median delay, at most);
    a value that could not be measured does not meet its bound."""
    fp = row["false_positive_release"]["rate"]
    delay = row["release_delay_from_contact"]
    return (
        fp is not None
        and delay is not None
        and fp <= bounds["false_positive_release"]
        and delay <= bounds["release_delay_from_contact"]
    )


def conclusion(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """What the rows show, computed from them.

    Returns
    -------
    dict
        ``weak_safe_share``: the smallest oracle share whose weak grasps released without a
        secure grasp are at most :data:`WEAK_DROP_BUDGET` of its episodes (``None``: none of
        the shares tried), with that row's ``weak_safe_row``; ``fp_safe_share`` the same for
        all false-positive releases (weak grasps, bumps and the rest); ``shares_tried``; and
        ``meeting``:
        ``{policy name: labels of the rows that meet both of its targets}``.
    """
    oracle = sorted((r for r in rows if r["share"] is not None), key=lambda r: r["share"])

    def smallest(count: Any) -> Mapping[str, Any] | None:
        return next((r for r in oracle if r["n"] and count(r) <= WEAK_DROP_BUDGET * r["n"]), None)

    weak_safe = smallest(lambda r: r["fp_weak"])
    fp_safe = smallest(lambda r: r["false_positive_release"]["k"])
    return {
        "shares_tried": [r["share"] for r in oracle],
        "weak_safe_share": None if weak_safe is None else weak_safe["share"],
        "weak_safe_row": None if weak_safe is None else weak_safe["policy"],
        "fp_safe_share": None if fp_safe is None else fp_safe["share"],
        "fp_safe_row": None if fp_safe is None else fp_safe["policy"],
        "meeting": {
            name: [r["policy"] for r in rows if r["targets"].get(name)] for name in targets()
        },
    }


# -- report ---------------------------------------------------------------------------------
def _pct(rate: Mapping[str, Any]) -> str:
    return pct(rate, ci=True, counts=True)


def _count(rate: Mapping[str, Any]) -> str:
    return pct(rate, counts=True)


def _delay(value: float | None) -> str:
    return "not measured (no release)" if value is None else f"{value:.3f} s"


def _share_of(rate: Mapping[str, Any]) -> str:
    return f"{100 * rate['rate']:.1f} %, {rate['k']} of {rate['n']}"


def _bounds_text(bounds: Mapping[str, float]) -> str:
    return (
        f"false-positive releases <= {100 * bounds['false_positive_release']:g} % and median "
        f"release delay from first contact <= {bounds['release_delay_from_contact']:.2f} s"
    )


def conclusion_text(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any]) -> str:
    """The report's conclusion in words, from :func:`conclusion` and the rows."""
    by_label = {r["policy"]: r for r in rows}
    tried = ", ".join(f"{s:g}" for s in summary["shares_tried"])
    budget = f"{100 * WEAK_DROP_BUDGET:g} %"
    parts = []
    label = summary["weak_safe_row"]
    if label is None:
        parts.append(
            f"None of the shares tried ({tried}) keeps the sensor-limited oracle's "
            f"false-positive releases of weak grasps within {budget} of the episodes."
        )
    else:
        row = by_label[label]
        parts.append(
            f"The smallest share of the sensor-limited oracle whose false-positive releases "
            f"of weak grasps stay within {budget} of the episodes is {row['share']:g} "
            f"({row['fp_weak']} of "
            f"{row['n']}); there the firm grasps' median release delay from first contact is "
            f"{_delay(row['firm_release_delay_from_contact'])} and the median over all "
            f"releases {_delay(row['release_delay_from_contact'])}."
        )
    label = summary["fp_safe_row"]
    if label is None:
        parts.append(
            f"No share tried keeps all its false-positive releases (weak grasps, bumps and "
            f"the rest) within {budget}."
        )
    else:
        row = by_label[label]
        parts.append(
            f"The smallest share whose false-positive releases of every kind (weak grasps, "
            f"bumps and the rest) stay within {budget} is {row['share']:g} "
            f"({_share_of(row['false_positive_release'])}; median delay from first contact "
            f"{_delay(row['release_delay_from_contact'])})."
        )
    for name, bounds in targets().items():
        met = summary["meeting"].get(name, [])
        which = ", ".join(f"`{m}`" for m in met) if met else "no row"
        parts.append(f"Both {name} targets ({_bounds_text(bounds)}): met by {which}.")
    return " ".join(parts)


def markdown(payload: Mapping[str, Any]) -> str:
    """The report: how it was made, the table, the definitions and the conclusion."""
    suite = payload["suite"]
    mach = payload["machine"]
    lines = [
        "# Release frontier: dropped objects against release delay",
        "",
        f"Made by `{payload['command']}` in {payload['wall_time_s']:.0f} s "
        f"({payload['played']} episodes played, {payload['resumed']} resumed from the results "
        f"files; {payload['workers']} worker(s); machine: {mach['cpu']}, nproc "
        f"{mach['nproc']}, load average {mach['load_avg_1min']} at the end).",
        "",
        f"Suite `{suite['name']}` (version {suite['version']}, digest {suite['digest']}, "
        f"{suite['n']} episodes, seeds {suite['seeds'][0]}-{suite['seeds'][1]}, "
        f"{suite['env_id']}). Oracle rows: the sensor-limited oracle "
        f"`{ORACLE}:share=X`, which releases in the period after the partner's true share of "
        "the object's weight passes X (the bound of any release rule reading the load share).",
        "",
        markdown_table(
            [
                "policy",
                "n",
                "false-pos. release % [95 % CI] (k/n)",
                "of them weak grasps",
                "of them bumps",
                "of them ended dropped",
                "obstacle-free firm grasps handed over %",
                "release delay from first contact median (s)",
                "weak grasps released without a secure grasp % (k/weak)",
                "firm grasps' release delay from first contact median (s)",
            ],
            [
                [
                    row["policy"],
                    row["n"],
                    _pct(row["false_positive_release"]),
                    row["fp_weak"],
                    row["fp_bump"],
                    row["fp_dropped"],
                    _count(row["handed_over"]),
                    sec(row["release_delay_from_contact"]),
                    _count(row["weak_false_positive"]),
                    sec(row["firm_release_delay_from_contact"]),
                ]
                for row in payload["rows"]
            ],
        ),
    ]
    lines += [
        "",
        "False-positive release (the frontier's measure): the robot let go without a secure grasp "
        "(before it, or with none); rate over all episodes, 95 % Wilson interval. Some of "
        "these objects fall (outcome `dropped`, counted apart); the others stay in the "
        "partner's hand (a weak grip, the object on the palm) until the episode ends. "
        "Release delay from first contact: "
        f"{payload['delay_definition']}. Weak grasps released without a secure grasp: of the "
        "weak grasps. Firm grasps: the "
        "obstacle-free firm grasps (handed over: of them; their delay: median over their "
        "releases).",
        "",
        "## Conclusion",
        "",
        payload["conclusion_text"],
        "",
        "![frontier](frontier.png)",
    ]
    return "\n".join(lines) + "\n"


def _draw_row(ax: Any, row: Mapping[str, Any], fmt: str, **style: Any) -> bool:
    """One row's marker with its interval; False (nothing drawn) without a measured delay."""
    fp, delay = row["false_positive_release"], row["release_delay_from_contact"]
    if fp["rate"] is None or delay is None:
        return False
    y = 100 * fp["rate"]
    err = [[y - 100 * fp["low"]], [100 * fp["high"] - y]]
    ax.errorbar([delay], [y], yerr=err, fmt=fmt, capsize=3, **style)
    return True


def _draw_oracle(ax: Any, rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The oracle's rows by share, joined by a line and labelled with their share; returns
    the rows drawn."""
    oracle = sorted((r for r in rows if r["share"] is not None), key=lambda r: r["share"])
    drawn = [r for r in oracle if _draw_row(ax, r, "o", color="C0")]
    if drawn:
        ax.plot(
            [r["release_delay_from_contact"] for r in drawn],
            [100 * r["false_positive_release"]["rate"] for r in drawn],
            "-",
            color="C0",
            label=f"{ORACLE}, by share of the load",
        )
        for r in drawn:
            ax.annotate(
                f"{r['share']:g}",
                (r["release_delay_from_contact"], 100 * r["false_positive_release"]["rate"]),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=8,
            )
    return drawn


def _draw_targets(ax: Any, bounds: Mapping[str, Any]) -> None:
    """The detector-trigger's target box and the learned policy's delay bound, when given."""
    from matplotlib.patches import Rectangle

    trigger = bounds.get("detector-trigger")
    if trigger is not None:
        width = trigger["release_delay_from_contact"]
        height = 100 * trigger["false_positive_release"]
        ax.add_patch(
            Rectangle(
                (0.0, 0.0), width, height, color="C2", alpha=0.35, label="target (detector-trigger)"
            )
        )
        ax.annotate(
            "target",
            (0.5 * width, height),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            fontsize=8,
            color="C2",
        )
    learned = bounds.get("learned")
    if learned is not None:
        ax.axvline(
            learned["release_delay_from_contact"],
            color="C2",
            ls=":",
            label=f"learned target delay {learned['release_delay_from_contact']:.2f} s",
        )


def plot(payload: Mapping[str, Any], path: str | Path) -> Path:
    """The frontier: false-positive releases (%, with 95 % Wilson intervals) against the
    median release delay from first contact (s); the oracle's shares joined by a line, other
    policies as labelled markers, the benchmark's targets as a shaded box (false-positive and delay
    bounds of the detector-trigger policy) and the learned policy's delay bound dotted. Rows
    without a measured delay (no release) cannot be drawn and are named under the axes."""
    from handover_gym.evaluation.report import _figure

    fig = _figure(7.5, 5.0)
    ax = fig.subplots()
    rows = payload["rows"]

    drawn = _draw_oracle(ax, rows)
    others = [r for r in rows if r["share"] is None]
    for i, row in enumerate(others):
        if _draw_row(
            ax, row, "sD^v<>p*"[i % 8], ms=8, color=f"C{(i + 1) % 10}", label=row["policy"]
        ):
            drawn.append(row)
    _draw_targets(ax, payload["targets"])
    missing = [r["policy"] for r in rows if r not in drawn]
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    xlabel = "median release delay from first contact (s)"
    if missing:
        xlabel += "\nnot drawn (no release): " + ", ".join(missing)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("false-positive releases (% of episodes)")
    ax.set_title(f"release frontier on {payload['suite']['name']}")
    ax.legend(fontsize="small")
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


def plan(
    suite: Suite, shares: Sequence[float], policies: Sequence[str], out: str | Path
) -> list[tuple[Any, float | None, Path]]:
    """Check everything and return ``(spec, share or None, results file)`` per row.

    Nothing is written. Raises ``ValueError`` (with the runner's ``ResultsMismatch``) on a
    bad share, an unknown policy or bad arguments, a policy that reads ground truth the
    suite's env does not report, a policy listed twice, or a results file another run
    wrote.
    """
    from handover_gym.evaluation.benchmark import _split_specs, env_truth_keys
    from handover_gym.evaluation.runner import PolicySpec, check_results_file

    rows: list[tuple[Any, float | None]] = [(oracle_spec(s), s) for s in check_shares(shares)]
    rows += [(PolicySpec.parse(s), None) for s in _split_specs(list(policies))]
    truth: frozenset[str] | None = None
    for spec, _ in rows:
        needs = set(getattr(spec.build(), "required_truth", ()))
        if needs:
            truth = env_truth_keys(suite) if truth is None else truth
            missing = sorted(needs - truth)
            if missing:
                raise ValueError(
                    f"policy {str(spec)!r} reads info['truth'] keys {missing}, which "
                    f"{suite.env_id} does not report (HandOver-v1 reports the load share)"
                )
    labels = [spec.label for spec, _ in rows]
    twice = sorted({x for x in labels if labels.count(x) > 1})
    if twice:
        raise ValueError(f"the same policy is listed twice: {twice}")
    folder = Path(out) / suite.name
    out_rows = [(spec, share, folder / f"{spec.label}.jsonl") for spec, share in rows]
    for spec, _, path in out_rows:
        check_results_file(path, suite, spec)
    return out_rows


def run(
    suite_name: str = DEFAULT_SUITE,
    *,
    shares: Sequence[float] = DEFAULT_SHARES,
    policies: Sequence[str] = (),
    out: str | Path = DEFAULT_OUT,
    workers: int = 1,
    progress: bool = True,
    command: str = "",
) -> dict[str, Any]:
    """Play the oracle at every share and the extra policies; write the report into ``out``.

    Returns the JSON payload. Raises ``ValueError`` before anything is written on bad input
    (:func:`plan`, an unknown suite, ``workers`` below 1).
    """
    from handover_gym.evaluation.report import load_runs
    from handover_gym.evaluation.runner import header_env_code_digest, read_results, run_suite

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers!r}")
    suite = load_suite(suite_name)
    rows_plan = plan(suite, shares, policies, out)
    start = time.perf_counter()
    played = resumed = 0
    for spec, _, path in rows_plan:
        summary = run_suite(suite, spec, path, workers=workers, progress=progress)
        played, resumed = played + summary.n_played, resumed + summary.n_resumed
    wall = time.perf_counter() - start
    runs = load_runs([path for _, _, path in rows_plan])
    rows = [frontier_row(spec.label, runs[spec.label], share) for spec, share, _ in rows_plan]
    summary_ = conclusion(rows)
    headers = {spec.label: read_results(path)[0] for spec, _, path in rows_plan}
    payload: dict[str, Any] = {
        "command": command or f"{COMMAND} --out {out}",
        "suite": _suite_info(suite),
        "shares": [share for _, share, _ in rows_plan if share is not None],
        "policies": [str(spec) for spec, share, _ in rows_plan if share is None],
        "workers": workers,
        "played": played,
        "resumed": resumed,
        "wall_time_s": round(wall, 1),
        "machine": machine(),
        "delay_definition": DELAY_DEFINITION,
        "targets": targets(),
        "rows": rows,
        "conclusion": summary_,
        "conclusion_text": conclusion_text(rows, summary_),
        "results_files": {
            spec.label: {
                "path": str(path),
                "env_code_digest": header_env_code_digest(headers[spec.label]),
                **{k: headers[spec.label].get(k) for k in ("model_digests", "versions")},
            }
            for spec, _, path in rows_plan
        },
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
        "release rule reading the partner's load share (the sensor-limited oracle at several "
        "shares), with other policies on the same chart.",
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
        help="other policy specs 'name' or 'name:key=value,...' to put on the same chart "
        "(default none), e.g. detector-trigger learned",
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
