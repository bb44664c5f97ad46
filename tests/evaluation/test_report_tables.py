"""The committed reports are what their commands print: re-rendered from their committed
JSON with the one table writer (``detectors/tables.py``), they come out byte for byte."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from handover_gym.detectors import report as detector_report
from handover_gym.evaluation import detector_check, detector_inloop

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
from study_loader import ROOT, load_study

REPORTS = ROOT / "docs" / "reports"


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def test_the_frontier_report_re_renders() -> None:
    frontier = load_study("release_frontier")
    folder = REPORTS / "frontier"
    text = frontier.markdown(_json(folder / "frontier.json"))
    assert text == (folder / "frontier.md").read_text()


def test_the_sensitivity_report_re_renders() -> None:
    sensitivity = load_study("detector_sensitivity")
    folder = REPORTS / "detector"
    text = sensitivity.markdown(_json(folder / "sensitivity.json"))
    assert text == (folder / "sensitivity.md").read_text()


def test_the_detector_report_re_renders() -> None:
    """Tables 1-2, the confusion matrix, the subband sweep and the in-loop tables, as
    ``detector-report`` joins them."""
    folder = REPORTS / "detector"
    committed = (folder / "report.md").read_text()
    results = _json(folder / "results.json")
    made_by = re.search(r"Made by `([^`]*)`", committed)
    assert made_by is not None
    paper = detector_report.markdown(results["ours"], command=made_by.group(1))
    meta = results["inloop"]["meta"]
    loop = detector_inloop.markdown(
        results["inloop"]["detectors"], chosen=meta["bundled_variant"], meta=meta
    )
    section = detector_check.reproducibility_markdown()
    assert paper.rstrip("\n") + "\n\n" + loop.rstrip("\n") + "\n\n" + section == committed
