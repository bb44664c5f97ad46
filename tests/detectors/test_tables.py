"""The one table writer and number formats of the reports (``detectors/tables.py``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from handover_gym.detectors.tables import DASH, markdown_table, pct, sec
from handover_gym.evaluation.metrics import Rate


def test_a_table_is_header_rule_and_rows() -> None:
    text = markdown_table(["a", "b"], [[1, "x"], ["", 2.5]])
    assert text.splitlines() == ["| a | b |", "| --- | --- |", "| 1 | x |", "|  | 2.5 |"]
    assert markdown_table(["a"], [], align=["right"]) == "| a |\n| ---: |"
    assert markdown_table(["a", "b"], [["1", "2"]], compact_rule=True).splitlines()[1] == (
        "|---|---|"
    )


@pytest.mark.parametrize(
    ("rows", "align", "message"),
    [
        ([["only one"]], None, "a row has 1 cells for 2 columns"),
        ([], ["left"], "align must give"),
        ([], ["left", "centre"], "align must give"),
    ],
)
def test_a_table_refuses_rows_or_alignments_of_another_width(
    rows: list[list[str]], align: list[str] | None, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        markdown_table(["a", "b"], rows, align=align)


def test_pct_reads_fractions_rate_tuples_and_their_json_alike() -> None:
    rate = Rate.of([True, False, False, True])
    as_json = rate._asdict()
    for value in (rate, as_json):
        assert pct(value) == "50.0"
        assert pct(value, 0, counts=True) == "50 (2/4)"
        low, high = 100 * rate.low, 100 * rate.high
        assert pct(value, ci=True, counts=True) == f"50.0 [{low:.1f}, {high:.1f}] (2/4)"
    assert pct(np.float32(0.125), 2) == "12.50"


def test_missing_values_are_one_mark() -> None:
    empty = Rate.of([])
    assert math.isnan(empty.rate)
    for missing in (None, math.nan, math.inf, empty, {"k": 0, "n": 0, "rate": None}):
        assert pct(missing) == DASH
    assert pct(None, empty="n/a") == "n/a"
    assert (sec(None), sec(math.nan, empty="-"), sec(0.25), sec(1.0, 1)) == (
        DASH,
        "-",
        "0.250",
        "1.0",
    )
