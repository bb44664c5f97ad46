"""Throughput of the benchmark: episodes per second on one core and with all workers, and the
wall time of ``handover-gym benchmark`` end to end.

Usage::

    python benchmarks/bench_benchmark.py                      # standard-v0, 60 episodes
    python benchmarks/bench_benchmark.py --episodes 0         # the whole suite
    python benchmarks/bench_benchmark.py --end-to-end --quick # + the CLI on the quick suite
    python benchmarks/bench_benchmark.py --no-ray             # without the Ray figure

Prints one JSON object. Two cores here deliver about one core of throughput (docs/design.md), so
expect ``workers`` to help little; the figure says how much. When Ray is installed it also plays
the subset with ``backend="ray"`` on a local Ray with ``--workers`` CPUs (the target, README's
speed section: >= 1.7x the one-core figure with 2 workers): ``ray_start_s`` is Ray's start-up,
paid once per process and left out of ``ray``'s wall time; ``ray_vs_one_core`` is the ratio of
episodes/s. ``ray`` is the first run (its workers import handover-gym and build the policy and
env inside the timing, as pool processes do); ``ray_warm`` is a second run on the same Ray,
whose worker processes have the modules imported (they still rebuild the policy and env per
run).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from handover_gym.evaluation.runner import _start_ray, import_ray, read_results, run_suite
from handover_gym.evaluation.suites import Suite, load_suite


def _subset(suite: Suite, n: int) -> Suite:
    """Every k-th episode so a subset keeps the stratification."""
    if n <= 0 or n >= len(suite):
        return suite
    step = len(suite) / n
    episodes = tuple(suite.episodes[int(i * step)] for i in range(n))
    return Suite(suite.name, suite.version, episodes, suite.description, suite.env_id)


def throughput(
    suite: Suite, policy: str, workers: int, backend: str = "process"
) -> dict[str, float | str]:
    """Episodes/s and env steps/s of ``policy`` on ``suite`` with ``workers`` processes (or
    ``workers`` Ray tasks at once with ``backend="ray"``)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.jsonl"
        start = time.perf_counter()
        summary = run_suite(suite, policy, out, workers=workers, progress=False, backend=backend)
        wall = time.perf_counter() - start
        _, rows = read_results(out)
    steps = sum(r.length for r in rows)
    figures: dict[str, float | str] = {
        "workers": workers,
        "episodes": summary.n_played,
        "wall_time_s": round(wall, 2),
        "episodes_per_second": round(summary.n_played / wall, 3),
        "env_steps_per_second": round(steps / wall, 1),
        "mean_episode_steps": round(steps / max(1, len(rows)), 1),
    }
    if backend != "process":
        figures["backend"] = backend
    return figures


def ray_figures(suite: Suite, policy: str, workers: int, one_core: float) -> dict[str, object]:
    """Ray's start-up time, its throughput with ``workers`` tasks at once, and the ratio to
    the one-core episodes/s ``one_core``."""
    ray = import_ray()
    start = time.perf_counter()
    _start_ray(ray, workers, None)
    started = time.perf_counter() - start
    figures = throughput(suite, policy, workers, backend="ray")
    warm = throughput(suite, policy, workers, backend="ray")
    ray.shutdown()
    return {
        "ray_start_s": round(started, 2),
        "ray": figures,
        "ray_vs_one_core": round(float(figures["episodes_per_second"]) / one_core, 3),
        "ray_warm": warm,
        "ray_warm_vs_one_core": round(float(warm["episodes_per_second"]) / one_core, 3),
    }


def end_to_end(args: list[str]) -> dict[str, object]:
    """Wall time of ``handover-gym benchmark ARGS`` in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "handover_gym.evaluation.cli", "benchmark", *args]
        cmd += ["--out", tmp, "--no-progress"]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - start
    return {
        "command": " ".join(cmd[3:]),
        "exit_code": proc.returncode,
        "wall_time_s": round(wall, 1),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="standard-v0")
    p.add_argument("--policy", default="detector-trigger")
    p.add_argument("--episodes", type=int, default=60, help="subset size (0: whole suite)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--end-to-end", action="store_true", help="also time the CLI")
    p.add_argument("--quick", action="store_true", help="time the CLI on the quick suite")
    p.add_argument("--no-ray", action="store_true", help="skip the Ray figure")
    args = p.parse_args()
    suite = _subset(load_suite(args.suite), args.episodes)
    report: dict[str, object] = {
        "suite": args.suite,
        "policy": args.policy,
        "one_core": throughput(suite, args.policy, 1),
    }
    if args.workers > 1:
        report["all_workers"] = throughput(suite, args.policy, args.workers)
    if not args.no_ray and importlib.util.find_spec("ray") is not None:
        one_core = report["one_core"]
        assert isinstance(one_core, dict)
        report.update(
            ray_figures(suite, args.policy, args.workers, float(one_core["episodes_per_second"]))
        )
    if args.end_to_end:
        report["end_to_end"] = end_to_end(["--quick"] if args.quick else [])
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
