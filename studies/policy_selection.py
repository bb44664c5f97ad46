"""Policy-selection grids on held-out seeds (``docs/reports/policy-selection/``).

A study run from a checkout (it is not part of the installed package). Each grid is the
benchmark (``handover-gym benchmark``, whose episodes
:func:`~handover_gym.evaluation.runner.run_suite` plays into resumable results files) on the
selection suites kept beside the report, after which the leaderboards are copied into the
report folder:

- ``trigger``: the detector-trigger's grasp threshold x streak with the load-share gate in
  place (the specs in ``trigger/specs.txt``) on ``policy-selection-v1.json``, then on
  ``trigger-selection-v1.json`` (``--heldout``); leaderboards to ``trigger/`` and
  ``trigger/trigger-selection-v1/``::

      python studies/policy_selection.py trigger --runs /tmp/trigsel_final --workers 2

- ``ppo``: the bundled PPO against retrained candidates (their zips, rebuilt with the
  commands in their cards under ``cards/``) on ``policy-selection-v1.json``; leaderboard to
  the report folder itself::

      python studies/policy_selection.py ppo --runs /tmp/selrun --workers 2 \\
          --candidates /tmp/ppo3/release_ppo.zip /tmp/ppo4/release_ppo.zip \\
          /tmp/ppo5/release_ppo.zip

``--dry-run`` prints the benchmark command a grid runs, and the copies, without running it.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

#: The report folder, beside this checkout's studies/.
REPORT = Path(__file__).resolve().parents[1] / "docs" / "reports" / "policy-selection"
#: The selection suites (seeds 500000-500279: the ``selection`` block of
#: ``handover_gym.evaluation.seeds.SEED_RANGES``, apart from every suite and training set).
SELECTION_SUITE = "policy-selection-v1"
TRIGGER_SUITE = "trigger-selection-v1"
#: The leaderboard files the benchmark writes into ``<runs>/<suite>/``.
LEADERBOARD_FILES = ("leaderboard.md", "leaderboard.json")
GRIDS = ("trigger", "ppo")


def trigger_specs(report: Path = REPORT) -> list[str]:
    """The detector-trigger grid's policy specs (``trigger/specs.txt``, one line).

    >>> trigger_specs()[:2]
    ['detector-trigger', 'detector-trigger:threshold=0.5,consecutive=2']
    """
    return (report / "trigger" / "specs.txt").read_text().split()


def benchmark_args(
    grid: str,
    runs: str | Path,
    workers: int = 2,
    candidates: Sequence[str] = (),
    report: Path = REPORT,
) -> list[str]:
    """The ``handover-gym benchmark`` arguments of ``grid``.

    Raises
    ------
    ValueError
        An unknown grid, or candidates given to another grid than ``ppo``.
    """
    if grid not in GRIDS:
        raise ValueError(f"unknown grid {grid!r}; known grids: {', '.join(GRIDS)}")
    if candidates and grid != "ppo":
        raise ValueError("--candidates is for the ppo grid")
    args = ["--suite", str(report / f"{SELECTION_SUITE}.json")]
    if grid == "trigger":
        args += ["--heldout", str(report / f"{TRIGGER_SUITE}.json")]
        args += ["--policies", *trigger_specs(report)]
    else:
        args += ["--policies", "learned", *(f"learned:path={c}" for c in candidates)]
    args += ["--workers", str(workers), "--out", str(runs)]
    return [*args, "--no-progress", "--no-plots", "--event-views", "0"]


def copies(grid: str, runs: str | Path, report: Path = REPORT) -> list[tuple[Path, Path]]:
    """``(source, destination)`` of every leaderboard file ``grid`` puts into the report."""
    folders = (
        [(SELECTION_SUITE, report / "trigger"), (TRIGGER_SUITE, report / "trigger" / TRIGGER_SUITE)]
        if grid == "trigger"
        else [(SELECTION_SUITE, report)]
    )
    return [
        (Path(runs) / suite / name, dest / name)
        for suite, dest in folders
        for name in LEADERBOARD_FILES
    ]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python studies/policy_selection.py",
        description="Score a policy-selection grid on the held-out selection suites and copy "
        "its leaderboards into docs/reports/policy-selection/.",
    )
    p.add_argument("grid", choices=GRIDS, help="which grid")
    p.add_argument("--runs", required=True, help="benchmark output folder (results files)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument(
        "--candidates", nargs="+", default=[], metavar="ZIP", help="ppo grid: candidate zips"
    )
    p.add_argument("--report", default=str(REPORT), help="report folder (default the checkout's)")
    p.add_argument("--dry-run", action="store_true", help="print what would run, run nothing")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run a grid; return the exit code (2 on bad input, the benchmark's on its failure)."""
    args = _parser().parse_args(argv)
    report = Path(args.report)
    try:
        bench = benchmark_args(args.grid, args.runs, args.workers, args.candidates, report)
    except (ValueError, OSError) as err:
        print(f"python studies/policy_selection.py: error: {err}", file=sys.stderr)
        return 2
    plan = copies(args.grid, args.runs, report)
    if args.dry_run:
        print(shlex.join(["handover-gym", "benchmark", *bench]))
        for source, dest in plan:
            print(f"copy {source} -> {dest}")
        return 0
    from handover_gym.evaluation import benchmark

    code = benchmark.main(bench)
    if code != 0:
        return code
    for source, dest in plan:
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, dest)
        print(f"copied {source} -> {dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
