"""``handover-gym benchmark``: score policies on a scenario suite and print the leaderboard.

With no arguments it runs the default suite (``standard-v1``) for every scripted policy
(the detector-triggered one with the bundled WPT-RVM detector), the bundled learned policy
and the oracle (the upper bound), plus the sensor-limited oracle (the wrist-sensor bound)
when the suite's env reports the partner's load share (HandOver-v1). It writes one results
file per policy under ``runs/<suite>/``, the leaderboard (``leaderboard.md``,
``leaderboard.json``) and plots, and prints the leaderboard. Running it again resumes
unfinished results files.

With ``--heldout`` the same policies then play the held-out conditions suite
(``heldout-v1``, or the suite named after the flag) into ``<out>/<heldout suite>/``, and the
main leaderboard gets the generalisation table (each policy on each condition against its
targets, :mod:`handover_gym.evaluation.targets`;
:func:`handover_gym.evaluation.report.generalisation_rows`).

Examples::

    handover-gym benchmark --quick
    handover-gym benchmark --heldout        # standard-v1, then heldout-v1: generalisation table
    handover-gym benchmark --suite collisions-v1 --policies detector-trigger oracle
    handover-gym benchmark --policies "detector-trigger:threshold=0.7,consecutive=3"
    handover-gym benchmark --suite my_suite.json --workers 2 --out results/
    handover-gym benchmark --quick --backend ray --workers 2
    handover-gym benchmark --backend ray --address auto --workers 64
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from handover_gym.evaluation.suites import (
    BUILTIN_SUITES,
    DEFAULT_SUITE,
    QUICK_SUITE,
    Suite,
    load_suite,
)

if TYPE_CHECKING:
    from handover_gym.evaluation.runner import EpisodeResult, PolicySpec

#: The default line-up: every scripted policy, the bundled learned one, the oracle.
DEFAULT_POLICIES: tuple[str, ...] = (
    "detector-trigger",
    "force-threshold",
    "fixed-delay",
    "never-release",
    "learned",
    "oracle",
)
#: Reference policies added to the default line-up when the suite's env reports the
#: ``info["truth"]`` keys they read (``required_truth``): the sensor-limited oracle needs
#: ``load_share``, which HandOver-v1 reports and HandOver-v0 does not.
TRUTH_DEFAULTS: tuple[str, ...] = ("sensor-oracle",)
#: Policies a version whose action commands the grip adds first (the binary ones play it as
#: "hold, then let go").
GRIP_DEFAULTS: tuple[str, ...] = ("graded-release",)
#: The held-out conditions suite ``--heldout`` plays by default.
HELDOUT_SUITE = "heldout-v1"


def _value(metric: str, value: float | None) -> str:
    """A target's measured value as the verdict line prints it (rates in %, delays in s).

    >>> _value("dropped", 0.0056), _value("release_delay_from_contact", 0.5), _value("x", None)
    ('0.6 %', '0.500 s', 'n/a')
    """
    if value is None:
        return "n/a"
    if metric.endswith(("_from_contact", "_s")):
        return f"{value:.3f} s"
    return f"{100 * value:.1f} %"


def env_truth_keys(suite: Suite) -> frozenset[str]:
    """The ``info["truth"]`` keys the suite's env reports (its first episode's reset info).

    The env is built without a detector (the truth does not depend on it) and closed again.
    """
    from handover_gym.evaluation.runner import episode_setup, make_env

    if not suite.episodes:
        return frozenset()
    first = suite.episodes[0]
    kwargs = {**suite.env_kwargs, **first.env_kwargs, "detector": None}
    build_kwargs, options = episode_setup(suite.env_id, kwargs, first.seed)
    env = make_env(suite.env_id, build_kwargs)
    try:
        _, info = env.reset(seed=int(first.seed), options=options)
    finally:
        env.close()
    return frozenset(info.get("truth") or {})


def commands_grip(suite: Suite) -> bool:
    """Whether the suite's env is a version whose action commands the grip (HandOver-v2)."""
    from handover_gym.evaluation.runner import make_env

    env = make_env(suite.env_id, {**suite.env_kwargs, "detector": None})
    try:
        return isinstance(env.action_space, gym.spaces.MultiDiscrete)
    finally:
        env.close()


def default_policies(truth_keys: Sequence[str] | frozenset[str], grip: bool = False) -> list[str]:
    """The default line-up for an env whose ``info["truth"]`` has ``truth_keys`` (``grip``:
    a version whose action commands the grip adds the graded release).

    >>> default_policies(frozenset({"secure_grasp_time"}))[-1]
    'oracle'
    >>> default_policies(frozenset({"secure_grasp_time", "load_share"}))[-1]
    'sensor-oracle'
    >>> default_policies(frozenset({"secure_grasp_time"}), grip=True)[0]
    'graded-release'
    """
    from handover_gym.policies import make_policy

    keys = set(truth_keys)
    extra = [
        name
        for name in TRUTH_DEFAULTS
        if set(getattr(make_policy(name), "required_truth", ())) <= keys
    ]
    return [*(GRIP_DEFAULTS if grip else ()), *DEFAULT_POLICIES, *extra]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym benchmark",
        description="Score release policies on a hand-over scenario suite (default HandOver-v1).",
    )
    p.add_argument(
        "--suite",
        default=None,
        help=f"bundled suite name ({', '.join(BUILTIN_SUITES)}) or a suite .json path "
        f"(default {DEFAULT_SUITE})",
    )
    p.add_argument("--quick", action="store_true", help=f"use the {QUICK_SUITE!r} suite")
    p.add_argument(
        "--policies",
        nargs="+",
        default=None,
        metavar="SPEC",
        help="policy specs 'name' or 'name:key=value,...' (default: "
        + " ".join(DEFAULT_POLICIES)
        + ", and "
        + " ".join(TRUTH_DEFAULTS)
        + " on envs that report the load share); 'learned:path=my.zip' scores your own SB3 "
        "zip",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes, or with --backend ray episodes running at once (default 1)",
    )
    p.add_argument(
        "--backend",
        choices=("process", "ray"),
        default="process",
        help="'process': worker processes here (default); 'ray': every episode a Ray task, "
        "on a local Ray started on demand or on the cluster at --address (needs the ray "
        'extra: pip install -e ".[ray]")',
    )
    p.add_argument(
        "--address",
        default=None,
        help="address of an existing Ray cluster ('auto', 'ray://head:10001'); only with "
        "--backend ray (default: start a local Ray with --workers CPUs)",
    )
    p.add_argument(
        "--heldout",
        nargs="?",
        const=HELDOUT_SUITE,
        default=None,
        metavar="SUITE",
        help=f"after the main suite, play the held-out conditions suite (default "
        f"{HELDOUT_SUITE}) with the same policies and add the generalisation table to the "
        "leaderboard",
    )
    p.add_argument("--out", default="runs", help="output folder (default runs/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument(
        "--event-views",
        type=int,
        default=2,
        metavar="N",
        help="draw the Fig. 15 event view for N episodes of the best policy (default 2)",
    )
    return p


def _split_specs(items: list[str]) -> list[str]:
    out: list[str] = []
    for item in items:
        if ":" in item:
            out.append(item)
        else:
            out.extend(x for x in (s.strip() for s in item.split(",")) if x)
    return out


def _error(message: str) -> int:
    print(f"handover-gym benchmark: error: {message}", file=sys.stderr)
    return 2


class _Refused(Exception):
    """Bad input found before anything runs: ``main`` prints it and exits with 2."""


#: One suite to play and each policy label's results file for it.
_Run = tuple[Suite, dict[str, Path]]


def _load_suites(args: argparse.Namespace) -> tuple[Suite, Suite | None]:
    """Check the flags that exclude or need each other; load the main and held-out suites."""
    from handover_gym.evaluation.runner import import_ray

    if args.quick and args.suite:
        raise _Refused("--quick and --suite exclude each other")
    if args.workers < 1:
        raise _Refused(f"--workers must be >= 1, got {args.workers}")
    if args.address is not None and args.backend != "ray":
        raise _Refused("--address needs --backend ray")
    if args.backend == "ray":
        try:
            import_ray()
        except ImportError as err:
            raise _Refused(str(err)) from err
    try:
        suite = load_suite(QUICK_SUITE if args.quick else (args.suite or DEFAULT_SUITE))
        heldout = load_suite(args.heldout) if args.heldout else None
    except ValueError as err:
        raise _Refused(str(err)) from err
    if heldout is not None and heldout.name == suite.name:
        raise _Refused(f"--heldout {heldout.name!r} is the main suite itself")
    return suite, heldout


def _check_policy(
    spec: PolicySpec, suite: Suite, grip: bool, truth_keys: frozenset[str] | None
) -> frozenset[str] | None:
    """Build ``spec`` (unknown names, bad arguments, mismatched zips fail here) and refuse it
    if it commands a grip the suite's env does not, or reads truth the env does not report.

    Returns the env's truth keys once they were needed (``truth_keys`` if given), else None.
    """
    built = spec.build()
    if getattr(built, "commands_grip", False) and not grip:
        raise ValueError(
            f"policy {str(spec)!r} commands the grip: play it on a version whose action "
            f"does (HandOver-v2), not {suite.env_id}"
        )
    needs = set(getattr(built, "required_truth", ()))
    if needs:
        if truth_keys is None:
            truth_keys = env_truth_keys(suite)
        missing = sorted(needs - truth_keys)
        if missing:
            what = " and ".join(f"info['truth'][{k!r}]" for k in missing)
            raise ValueError(
                f"policy {str(spec)!r} reads {what}, which {suite.env_id} does not "
                "report (the load share is reported by HandOver-v1 and later)"
            )
    return truth_keys


def _policy_specs(args: argparse.Namespace, suite: Suite) -> list[PolicySpec]:
    """The ``--policies`` (or the default line-up for the suite's env), each checked."""
    from handover_gym.evaluation.runner import PolicySpec

    truth_keys: frozenset[str] | None = None
    try:
        grip = commands_grip(suite)
        if args.policies is None:
            truth_keys = env_truth_keys(suite)
            names = default_policies(truth_keys, grip)
        else:
            names = _split_specs(args.policies)
        specs = [PolicySpec.parse(s) for s in names]
        for spec in specs:
            truth_keys = _check_policy(spec, suite, grip, truth_keys)
    except (ValueError, FileNotFoundError) as err:
        raise _Refused(str(err)) from err
    labels = [spec.label for spec in specs]
    if len(set(labels)) != len(labels):
        raise _Refused(f"the same policy is listed twice: {labels}")
    return specs


def _plan(
    args: argparse.Namespace, suite: Suite, heldout: Suite | None, specs: list[PolicySpec]
) -> list[_Run]:
    """The results file of each policy on the main suite (then the held-out one), each
    inside ``--out`` and, if it exists, a results file of this suite and policy to resume.
    """
    from handover_gym.evaluation.runner import ResultsMismatch, check_results_file

    out_dir = Path(args.out) / suite.name
    paths = {spec.label: out_dir / f"{spec.label}.jsonl" for spec in specs}
    plan = [(suite, paths)]
    if heldout is not None:
        held_dir = Path(args.out) / heldout.name
        plan.append((heldout, {spec.label: held_dir / f"{spec.label}.jsonl" for spec in specs}))
    root = Path(args.out).resolve()
    for _, run_paths in plan:  # suite names and labels are plain names: a second guard
        for file in run_paths.values():
            if not file.resolve().is_relative_to(root):
                raise _Refused(f"results file {str(file)!r} would be outside --out {args.out!r}")
    try:
        for run_suite_, run_paths in plan:
            for spec in specs:
                check_results_file(run_paths[spec.label], run_suite_, spec)
    except (ResultsMismatch, ValueError) as err:
        raise _Refused(str(err)) from err
    return plan


def _play(
    args: argparse.Namespace, plan: list[_Run], specs: list[PolicySpec]
) -> dict[str, dict[str, Any]]:
    """Play every policy on every suite of the plan; return each run's timings (keyed by the
    policy label, ``<suite>/<label>`` for the held-out suite)."""
    from handover_gym.evaluation.runner import run_suite

    main_suite = plan[0][0]
    timings: dict[str, dict[str, Any]] = {}
    for run_suite_, run_paths in plan:
        for spec in specs:
            summary = run_suite(
                run_suite_,
                spec,
                run_paths[spec.label],
                workers=args.workers,
                progress=not args.no_progress,
                backend=args.backend,
                address=args.address,
            )
            key = spec.label if run_suite_ is main_suite else f"{run_suite_.name}/{spec.label}"
            timings[key] = {
                "played": summary.n_played,
                "resumed": summary.n_resumed,
                "wall_time": round(summary.wall_time, 3),
                "episodes_per_second": round(summary.episodes_per_second, 3),
            }
    return timings


def _write_leaderboards(
    plan: list[_Run], specs: list[PolicySpec], out_dir: Path
) -> tuple[Path, list[dict[str, Any]], dict[str, list[EpisodeResult]]]:
    """Write the main leaderboard into ``out_dir`` (with the generalisation table when a
    held-out suite was played, whose own leaderboard goes beside its results files); return
    the main board's markdown path, rows and runs."""
    from handover_gym.evaluation import report

    suite, paths = plan[0]
    runs = report.load_runs(list(paths.values()))
    rows = report.leaderboard(runs)
    title = f"{suite.name} (version {suite.version}, {len(suite)} episodes)"
    generalisation = None
    held_title = ""
    if len(plan) > 1:
        heldout, held_paths = plan[1]
        held_runs = report.load_runs(list(held_paths.values()))
        generalisation = report.generalisation_rows(held_runs, report.episode_conditions(heldout))
        held_title = (
            f"Generalisation: {heldout.name} (version {heldout.version}, {len(heldout)} episodes)"
        )
        # the held-out suite's own leaderboard, beside its results files
        report.write_leaderboard(
            report.leaderboard(held_runs),
            held_paths[specs[0].label].parent,
            held_title.removeprefix("Generalisation: "),
            held_runs,
            generalisation,
            held_title,
        )
    md = report.write_leaderboard(rows, out_dir, title, runs, generalisation, held_title)
    return md, rows, runs


def _write_plots(
    args: argparse.Namespace,
    suite: Suite,
    specs: list[PolicySpec],
    rows: list[dict[str, Any]],
    runs: dict[str, list[EpisodeResult]],
    out_dir: Path,
) -> None:
    """The leaderboard's plots and the event views of the best non-reference policy."""
    from handover_gym.evaluation import report

    plots = report.write_plots(runs, out_dir / "plots")
    best = next((r["policy"] for r in rows if not r.get("reference")), None)
    if best is not None and args.event_views > 0:
        spec = next(s for s in specs if s.label == best)
        chosen = [r for r in runs[best] if r.secure_grasp_time is not None]
        chosen += [r for r in runs[best] if r.collided]
        for r in chosen[: args.event_views]:
            path = out_dir / "plots" / f"event_{best}_{r.episode_index}.png"
            plots.append(report.replay_event_view(suite, r.episode_index, str(spec), path))


def _print_verdict(rows: list[dict[str, Any]]) -> None:
    """The targets line of the best policy that has targets, if any."""
    from handover_gym.evaluation import report

    check = report.target_check(rows)
    if check:
        met = ", ".join(
            f"{check['targets'][k]}: {_value(k, check['values'][k])} {'met' if ok else 'NOT met'}"
            for k, ok in check["met"].items()
        )
        print(f"targets of the best policy that has them ({check['policy']}): {met}")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return the exit code (2 on bad input, with nothing overwritten)."""
    args = _parser().parse_args(argv)
    from handover_gym.evaluation.receive import is_receive_suite

    if is_receive_suite(args.suite):  # the other direction: its own runner and leaderboard
        from handover_gym.evaluation import receive

        return receive.main(list(sys.argv[1:] if argv is None else argv))
    try:
        suite, heldout = _load_suites(args)
        specs = _policy_specs(args, suite)
        plan = _plan(args, suite, heldout, specs)
    except _Refused as err:
        return _error(str(err))
    out_dir = Path(args.out) / suite.name
    start = time.perf_counter()
    try:
        timings = _play(args, plan, specs)
    except KeyboardInterrupt:
        print(
            "\ninterrupted: results so far are kept; run the same command to resume.",
            file=sys.stderr,
        )
        return 130
    total = time.perf_counter() - start
    md, rows, runs = _write_leaderboards(plan, specs, out_dir)
    timings_json = {
        "workers": args.workers,
        "backend": args.backend,
        "total_wall_time": total,
        "runs": timings,
    }
    (out_dir / "timings.json").write_text(json.dumps(timings_json, indent=2))
    if not args.no_plots:
        _write_plots(args, suite, specs, rows, runs, out_dir)
    print(md.read_text())
    _print_verdict(rows)
    played = sum(t["played"] for t in timings.values())
    print(
        f"{played} episodes played in {total:.1f} s ({played / total if total else 0:.2f} "
        f"episodes/s, {args.workers} worker(s), {args.backend} backend); results in "
        f"{out_dir}/"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
