"""Paired comparison of two policies' tug of war on the same seeded episodes.

A study run from a checkout (it is not part of the installed package). The leaderboards give
each policy's tug-of-war median on its own (``EpisodeTruth.tug_peak``: the partner's force on
the object beyond its share of the weight while a robot pad presses 2 N or more); two medians
a few hundredths of a newton apart say nothing about which policy pulls less. Here the two
results files of one suite are paired by episode (the same seed, scenario and partner),
over the episodes where both policies reached a secure grasp (the leaderboard's tug
columns count the same episodes), and the study prints:

- the median of the per-episode difference (first minus second) with a seeded bootstrap
  95 % interval (:data:`BOOTSTRAP_DRAWS` resamples of the pairs);
- how many pairs the first pulls less, more, or the same (within :data:`TIE_N`), and the
  two-sided sign test on the untied pairs (``scipy.stats.binomtest``, p = 0.5).

::

    python studies/tug_paired.py RUNS/standard-v2/graded-release.jsonl \\
        RUNS/standard-v2/detector-trigger.jsonl
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from scipy.stats import binomtest

from handover_gym.evaluation.runner import read_results

#: Bootstrap resamples of the pairs (seeded with :data:`BOOTSTRAP_SEED`).
BOOTSTRAP_DRAWS = 10_000
BOOTSTRAP_SEED = 0
#: Two tugs closer than this count as a tie in the sign test (N; the force is read off the
#: simulation to far better, this is our stated resolution: a hundredth of a newton).
TIE_N = 0.01


class PairedTug(NamedTuple):
    """The paired comparison (differences are first minus second, N)."""

    n_pairs: int
    median_first: float
    median_second: float
    median_difference: float
    interval: tuple[float, float]
    first_less: int
    first_more: int
    ties: int
    sign_p: float


def _tugs(path: str | Path) -> tuple[str, str, dict[int, float]]:
    """(suite, policy label, {episode index: tug peak}) over the episodes with a secure
    grasp."""
    header, records = read_results(path)
    tugs = {
        r.episode_index: float(r.tug_peak)
        for r in records
        if r.tug_peak is not None
        and r.secure_grasp_time is not None
        and math.isfinite(r.secure_grasp_time)
    }
    return str(header["suite"]), str(header["policy"]["name"]), tugs


def compare(first: dict[int, float], second: dict[int, float]) -> PairedTug:
    """The paired comparison of two ``{episode index: tug}`` maps on their shared episodes.

    >>> r = compare({0: 1.0, 1: 2.0, 2: 3.0}, {0: 1.5, 1: 2.5, 2: 3.0, 9: 7.0})
    >>> r.n_pairs, r.median_difference, (r.first_less, r.first_more, r.ties)
    (3, -0.5, (2, 0, 1))
    """
    keys = sorted(set(first) & set(second))
    if not keys:
        raise ValueError("the two results files share no episode with a secure grasp")
    a = np.array([first[k] for k in keys])
    b = np.array([second[k] for k in keys])
    diff = a - b
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    draws = rng.integers(0, len(diff), size=(BOOTSTRAP_DRAWS, len(diff)))
    medians = np.median(diff[draws], axis=1)
    less, more = int(np.sum(diff < -TIE_N)), int(np.sum(diff > TIE_N))
    untied = less + more
    p = binomtest(less, untied, 0.5).pvalue if untied else 1.0
    return PairedTug(
        n_pairs=len(keys),
        median_first=float(np.median(a)),
        median_second=float(np.median(b)),
        median_difference=float(np.median(diff)),
        interval=(float(np.percentile(medians, 2.5)), float(np.percentile(medians, 97.5))),
        first_less=less,
        first_more=more,
        ties=len(keys) - untied,
        sign_p=float(p),
    )


def report(first_path: str | Path, second_path: str | Path) -> str:
    """The comparison as a few lines of markdown."""
    suite_a, name_a, tugs_a = _tugs(first_path)
    suite_b, name_b, tugs_b = _tugs(second_path)
    if suite_a != suite_b:
        raise ValueError(f"the results files are of different suites: {suite_a} and {suite_b}")
    r = compare(tugs_a, tugs_b)
    lo, hi = r.interval
    return (
        f"Tug of war, paired by episode on `{suite_a}` ({r.n_pairs} episodes with a secure "
        f"grasp for both): `{name_a}` median {r.median_first:.3f} N, `{name_b}` "
        f"{r.median_second:.3f} N; per-episode difference ({name_a} minus {name_b}) median "
        f"{r.median_difference:+.3f} N, bootstrap 95 % interval [{lo:+.3f}, {hi:+.3f}] N "
        f"({BOOTSTRAP_DRAWS} resamples, seed {BOOTSTRAP_SEED}); `{name_a}` pulls less in "
        f"{r.first_less}, more in {r.first_more}, the same within {TIE_N} N in {r.ties}; "
        f"sign test p = {r.sign_p:.3g}."
    )


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("first", help="results file (JSON Lines) of the first policy")
    p.add_argument("second", help="results file of the second policy, same suite")
    args: Any = p.parse_args(argv)
    try:
        print(report(args.first, args.second))
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
