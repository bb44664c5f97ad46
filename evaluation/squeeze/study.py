"""``handover-gym squeeze-study``: the CTU thesis's haptic classification study, in simulation.

Run::

    handover-gym squeeze-study --out docs/reports/squeeze          # the study's sizes
    handover-gym squeeze-study --out runs/squeeze --quick          # small run (about 1 min)

Three stages, one module each, run here (which prints the findings):

- :mod:`~handover_gym.evaluation.squeeze.protocol`: the study's datasets (Tables 3.1-3.4) and
  their file format;
- :mod:`~handover_gym.evaluation.squeeze.experiments`: classifiers chosen on validation, scored
  on test, transfer, PCA, the iCub recordings -> a :class:`StudyResults`;
- :mod:`~handover_gym.evaluation.squeeze.report`: findings table, figures, ``report.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from handover_gym.evaluation.squeeze.experiments import (
    QUICK,
    StudyConfig,
    StudyResults,
    run_experiments,
)
from handover_gym.evaluation.squeeze.protocol import (
    SqueezeDataset,
    generate_dataset,
    load_dataset,
    save_dataset,
    study_protocol,
)
from handover_gym.evaluation.squeeze.report import write_figures, write_report

__all__ = [
    "QUICK",
    "SqueezeDataset",
    "StudyConfig",
    "StudyResults",
    "generate_dataset",
    "load_dataset",
    "main",
    "run_study",
    "save_dataset",
    "study_protocol",
]


def run_study(out: Path, cfg: StudyConfig, progress: bool = True) -> tuple[StudyResults, Any]:
    """Run the experiments and write ``out/report.md``, ``results.json`` and the figures."""
    out.mkdir(parents=True, exist_ok=True)
    res = run_experiments(cfg, progress=progress)
    figures = write_figures(res, out)
    return res, write_report(res, out, figures)


def main(argv: list[str]) -> int:
    """Entry point of ``handover-gym squeeze-study``."""
    parser = argparse.ArgumentParser(
        prog="handover-gym squeeze-study",
        description="Reproduce the CTU haptic classification study on Squeeze-v0 "
        "(markdown + PNG report).",
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--quick", action="store_true", help="small run (about 1 min)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the datasets and models")
    parser.add_argument("--save-data", type=Path, default=None, help="also write the datasets")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    args = parser.parse_args(argv)
    base = QUICK if args.quick else StudyConfig()
    save = None if args.save_data is None else str(args.save_data)
    cfg = dataclasses.replace(base, seed=args.seed, save_data=save)
    res, found = run_study(args.out, cfg, progress=not args.no_progress)
    print(f"wrote {args.out / 'report.md'} in {res.seconds:.0f} s")
    for f in found:
        print(f"- {f['finding']}: {f['verdict']}")
    return 0
