"""Markdown tables and the number formats of every report.

The one writer of the project's reports' tables (the detector report here; the leaderboards,
the physics, squeeze, sweep and in-loop reports in ``evaluation``; the studies), kept in the
bottom layer so that every layer may use it. It formats only: each report chooses its columns
and its words.

- :func:`markdown_table`: a GitHub markdown table from a header and rows of cells.
- :func:`pct`: a fraction as a percentage, or a rate (``k / n`` with its Wilson interval,
  as :class:`~handover_gym.evaluation.metrics.Rate` or its JSON dict) with its interval and
  counts on request.
- :func:`sec`: a time (s) or another float with fixed decimals.

A value that is missing (``None``, ``nan``, a rate of no episodes) is written :data:`DASH`
unless the report asks for another mark.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

__all__ = ["DASH", "markdown_table", "pct", "sec"]

#: What a table shows for a value that does not exist (an en dash).
DASH = "–"

#: The rule cell of each column alignment.
_RULES = {"left": "---", "right": "---:"}


def markdown_table(
    header: Sequence[str],
    rows: Iterable[Sequence[object]],
    *,
    align: Sequence[str] | None = None,
    compact_rule: bool = False,
) -> str:
    """A GitHub markdown table: the header, the rule, one line per row.

    Parameters
    ----------
    header : sequence of str
        The column titles.
    rows : iterable of sequences
        The cells of each row, one per column, written with ``str``.
    align : sequence of str, optional
        ``"left"`` (default) or ``"right"`` per column.
    compact_rule : bool
        Write the rule without spaces (``|---|---|``) instead of ``| --- | --- |``.

    Returns
    -------
    str
        The table's lines joined by newlines, without a final newline.

    Raises
    ------
    ValueError
        If a row or ``align`` does not have one entry per column, or an alignment is unknown.

    Examples
    --------
    >>> print(markdown_table(["policy", "success %"], [["oracle", pct(1.0)], ["never", DASH]]))
    | policy | success % |
    | --- | --- |
    | oracle | 100.0 |
    | never | – |
    >>> print(markdown_table(["rank", "trial"], [[1, "t0"]], align=["right", "left"]))
    | rank | trial |
    | ---: | --- |
    | 1 | t0 |
    >>> print(markdown_table(["a", "b"], [], compact_rule=True))
    | a | b |
    |---|---|
    """
    n = len(header)
    kinds = ["left"] * n if align is None else list(align)
    if len(kinds) != n or any(k not in _RULES for k in kinds):
        raise ValueError(f"align must give 'left' or 'right' for each of {n} columns: {align!r}")
    rules = [_RULES[k] for k in kinds]
    lines = [_line(header), "|" + "|".join(rules) + "|" if compact_rule else _line(rules)]
    for row in rows:
        cells = [str(c) for c in row]
        if len(cells) != n:
            raise ValueError(f"a row has {len(cells)} cells for {n} columns: {cells!r}")
        lines.append(_line(cells))
    return "\n".join(lines)


def _line(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _missing(value: float | None) -> bool:
    return value is None or not math.isfinite(value)


def pct(
    value: float | Mapping[str, Any] | Any | None,
    digits: int = 1,
    *,
    ci: bool = False,
    counts: bool = False,
    empty: str = DASH,
) -> str:
    """A fraction as a percentage with ``digits`` decimals, or ``empty`` when missing.

    Parameters
    ----------
    value : float, rate or None
        A fraction (``0.25`` is 25 %), or a rate: a mapping or an object with ``rate``,
        ``k``, ``n`` and, for ``ci``, ``low`` and ``high`` (fractions).
    digits : int
        Decimals of every percentage written.
    ci : bool
        Add the rate's 95 % interval: ``25.0 [10.2, 49.5]``.
    counts : bool
        Add the rate's counts: ``25.0 (3/12)``.
    empty : str
        What a missing value is written as: ``None``, ``nan``, or a rate of ``n = 0``.

    Examples
    --------
    >>> pct(0.0625), pct(0.0625, 0), pct(None), pct(float("nan"))
    ('6.2', '6', '–', '–')
    >>> rate = {"k": 3, "n": 12, "rate": 0.25, "low": 0.089, "high": 0.532}
    >>> pct(rate, ci=True), pct(rate, 0, counts=True), pct(rate, ci=True, counts=True)
    ('25.0 [8.9, 53.2]', '25 (3/12)', '25.0 [8.9, 53.2] (3/12)')
    >>> pct({"k": 0, "n": 0, "rate": None, "low": 0.0, "high": 1.0}, ci=True)
    '–'
    """
    if value is None or isinstance(value, numbers.Real):
        fraction = None if value is None else float(value)
        return empty if fraction is None or _missing(fraction) else _percent(fraction, digits)
    get: Callable[[str], Any] = (
        value.__getitem__ if isinstance(value, Mapping) else lambda key: getattr(value, key)
    )
    rate, n = get("rate"), get("n")
    if n == 0 or rate is None or _missing(float(rate)):
        return empty
    text = _percent(float(rate), digits)
    if ci:
        text += f" [{_percent(float(get('low')), digits)}, {_percent(float(get('high')), digits)}]"
    if counts:
        text += f" ({get('k')}/{n})"
    return text


def _percent(fraction: float, digits: int) -> str:
    return f"{100 * fraction:.{digits}f}"


def sec(value: float | None, digits: int = 3, *, empty: str = DASH) -> str:
    """A time in s (or any float) with ``digits`` decimals, or ``empty`` when missing.

    >>> sec(0.4567), sec(12.34, 1), sec(None), sec(float("inf"), empty="-")
    ('0.457', '12.3', '–', '-')
    """
    return empty if _missing(value) else f"{value:.{digits}f}"
