"""``handover-gym detector-report --check DIR``: a fresh report against a committed one.

Machines part in the last bits of the env's own numpy arithmetic (the payload's gravity
feed-forward goes through OpenBLAS, whose kernels depend on the CPU), and MuJoCo's contact
dynamics turn that into different trajectories in some recorded episodes
(``docs/reports/reproducibility/``). The report's figures then move within their sampling
noise, so each compared figure has a tolerance (:data:`TOLERANCE_RULES`, quoted in the
report's "Reproducibility" section):

* error rates and accuracies: two binomial standard errors on the figure's count (the test
  windows, the trigger episodes, the firm grasps, the collisions), taken at whichever of the
  committed and the fresh rate is nearer 50 %, and at least one unit of that count; the
  per-decision precision and recall count blocks of :data:`DECISION_BLOCK` decisions, not
  decisions (consecutive 50 Hz decisions share most of their window: 10 decisions are the
  0.2 s a collision label lasts), so they rest on a few dozen events and are loose;
* relevance and support vector counts: 25 % of the committed count;
* the Fisher-selected energies: at most 3 of the 13 differ;
* median release delays: 0.05 s;
* decision counts: 1 %;
* fit times are not compared (they measure the machine).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import Any, NamedTuple

from handover_gym.detectors.tables import markdown_table

__all__ = [
    "DECISION_BLOCK",
    "TOLERANCE_RULES",
    "CheckRow",
    "check_table",
    "compare",
    "figures",
    "reproducibility_markdown",
]

#: Stated tolerances: kind -> (parameter, what it means), see the module docstring.
TOLERANCE_RULES: dict[str, tuple[float, str]] = {
    "rate": (2.0, "2 binomial standard errors, at least 1/n"),
    "count": (0.25, "25 % of the committed count"),
    "set": (3.0, "at most 3 of the 13 differ"),
    "delay": (0.05, "0.05 s"),
    "size": (0.01, "1 %"),
}


#: Decisions counted as one independent observation in a per-decision rate (0.2 s at 50 Hz).
DECISION_BLOCK = 10


class Figure(NamedTuple):
    """One compared figure: its value, its kind of tolerance and the count behind a rate."""

    value: Any
    kind: str
    n: int = 0


class CheckRow(NamedTuple):
    """One line of the check's table."""

    figure: str
    committed: Any
    fresh: Any
    tolerance: float
    ok: bool


def _offline(ours: Mapping[str, Any]) -> Iterator[tuple[str, Figure]]:
    n = int(ours["dataset"]["n_test"])
    for name, row in ours["table1"].items():
        yield f"table 1 {name} error (%)", Figure(row["error_pct"] / 100, "rate", n)
        yield f"table 1 {name} relevance vectors", Figure(row["n_relevance_vectors"], "count")
    for name, row in ours["table2"].items():
        yield f"table 2 {name} accuracy (%)", Figure(row["accuracy_pct"] / 100, "rate", n)
        if row.get("vectors") is not None:
            yield f"table 2 {name} vectors", Figure(row["vectors"], "count")
    yield "Fisher-selected energies", Figure(list(ours["fisher"]["selected"]), "set")
    for row in ours["subband_sweep"]:
        yield f"subband level {row['level']} error (%)", Figure(row["error_pct"] / 100, "rate", n)


def _inloop(inloop: Mapping[str, Any]) -> Iterator[tuple[str, Figure]]:
    for name, row in inloop["detectors"].items():
        yield (
            f"{name}: window accuracy (%)",
            Figure(row["window_accuracy"], "rate", int(row["n_test_windows"] or 0)),
        )
        dec = row["decisions"]
        yield f"{name}: decisions", Figure(dec["n_decisions"], "size")
        for cls, scores in dec["per_class"].items():
            blocks = int(scores["support"]) // DECISION_BLOCK
            for key in ("precision", "recall"):
                yield f"{name}: {cls} {key} (%)", Figure(scores[key], "rate", blocks)
        if row.get("n_vectors") is not None:
            yield f"{name}: vectors", Figure(row["n_vectors"], "count")
        yield from _trigger(name, row["trigger"])
    for name, trig in inloop["meta"].get("extra_trigger_rows", {}).items():
        yield from _trigger(name, trig)


def _trigger(name: str, trig: Mapping[str, Any]) -> Iterator[tuple[str, Figure]]:
    n = int(trig["n"])
    for key in ("success", "firm_handed_over", "false_positive_release", "false_negative"):
        count = int(trig["firm_obstacle_free"]) if key == "firm_handed_over" else n
        yield f"{name}: trigger {key} (%)", Figure(trig[key], "rate", count)
    stopped = Figure(trig["collision_stopped"], "rate", int(trig["n_collisions"]))
    yield f"{name}: trigger collision_stopped (%)", stopped
    yield f"{name}: trigger median delay (s)", Figure(trig["median_delay_from_contact_s"], "delay")


def figures(doc: Mapping[str, Any]) -> dict[str, Figure]:
    """The compared figures of a ``results.json`` document, by name (fit times left out)."""
    out = dict(_offline(doc["ours"]))
    if doc.get("inloop"):
        out.update(_inloop(doc["inloop"]))
    return out


def _tolerance(fig: Figure, fresh: Any) -> float:
    k = TOLERANCE_RULES[fig.kind][0]
    if fig.kind == "rate":
        if fig.n < 1:
            return math.inf
        rates = [float(v) for v in (fig.value, fresh) if v is not None and math.isfinite(v)]
        var = max((p * (1.0 - p) for p in rates), default=0.25)
        return max(k * math.sqrt(var / fig.n), 1.0 / fig.n)
    if fig.kind in ("count", "size"):
        return k * abs(float(fig.value))
    return k


def _distance(fig: Figure, fresh: Any) -> float:
    if fig.kind == "set":
        return float(len(set(fig.value) - set(fresh)))
    if fig.value is None or fresh is None:
        return 0.0 if fig.value is None and fresh is None else math.inf
    a, b = float(fig.value), float(fresh)
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    return abs(a - b)


def compare(committed: Mapping[str, Any], fresh: Mapping[str, Any]) -> list[CheckRow]:
    """Every figure of ``committed`` against ``fresh`` within its tolerance.

    A figure missing from the fresh results is a breach. Rates are shown and compared as
    percentages.

    Examples
    --------
    >>> doc = {"ours": {"dataset": {"n_test": 100}, "table1": {}, "table2": {},
    ...        "fisher": {"selected": ["a", "b"]}, "subband_sweep": [
    ...        {"level": 5, "error_pct": 10.0}]}}
    >>> new = {"ours": {**doc["ours"], "subband_sweep": [{"level": 5, "error_pct": 20.0}]}}
    >>> [(r.figure, r.ok) for r in compare(doc, new)]
    [('Fisher-selected energies', True), ('subband level 5 error (%)', False)]
    """
    new = figures(fresh)
    rows = []
    for name, fig in figures(committed).items():
        got = new.get(name)
        tol = _tolerance(fig, None if got is None else got.value)
        ok = got is not None and _distance(fig, got.value) <= tol + 1e-12
        scale = 100.0 if fig.kind == "rate" else 1.0
        shown = (
            (fig.value, None if got is None else got.value)
            if fig.kind == "set" or scale == 1.0
            else (100 * fig.value, None if got is None else 100 * got.value)
        )
        rows.append(CheckRow(name, *shown, scale * tol, ok))
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return "missing"
    if isinstance(value, list):
        return ", ".join(str(v) for v in value)
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def check_table(rows: list[CheckRow]) -> str:
    """The check as a markdown table: figure, committed, fresh, tolerance, ok."""
    body = [
        (
            r.figure,
            _cell(r.committed),
            _cell(r.fresh),
            f"{r.tolerance:.3g}",
            "ok" if r.ok else "**NO**",
        )
        for r in rows
    ]
    return markdown_table(("figure", "committed", "fresh", "tolerance", "ok"), body)


#: What each kind of tolerance covers, in the report's words.
_APPLIES = {
    "rate": "error rates, accuracies, per-decision precision and recall (on blocks of "
    f"{DECISION_BLOCK} decisions), trigger rates",
    "count": "relevance and support vectors",
    "set": "Fisher-selected energies",
    "delay": "median release delays from first contact",
    "size": "decisions replayed",
}


def reproducibility_markdown() -> str:
    """The report's "Reproducibility" section: why figures move between machines, and by how
    much a fresh run may differ (:data:`TOLERANCE_RULES`)."""
    rows = [(_APPLIES[kind], rule) for kind, (_, rule) in TOLERANCE_RULES.items()]
    return "\n".join(
        [
            "## Reproducibility",
            "",
            "These figures are bit for bit only on the machine that made them. Machines part in "
            "the last bits of the env's numpy arithmetic, which goes through OpenBLAS with "
            "kernels chosen by the CPU (first the payload's gravity feed-forward), and MuJoCo's "
            "contact dynamics turn that into different trajectories in some recorded and "
            "trigger episodes; from the same windows the features and the Fisher selection are "
            "bit-identical and the RVM differs in the last bits only "
            "(`docs/reports/reproducibility/report.md`). A run on another machine agrees "
            "within these tolerances; `handover-gym detector-report --check docs/reports/"
            "detector` runs afresh and compares (exit code 1 on a breach). Fit times are not "
            "compared.",
            "",
            markdown_table(("figures", "tolerance"), rows),
            "",
        ]
    )
