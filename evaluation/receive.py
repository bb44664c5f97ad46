"""Scores of Receive-v0 episodes: the suites, the runner, the metrics and the leaderboard.

Beside HandOver's (``evaluation/runner.py``, ``metrics.py``, ``report.py``), which stay as
they are: a Receive episode's record is :class:`ReceiveResult`, copied from the last step's
``info["truth"]`` (the judge's :class:`~handover_gym.envs.receive_judge.ReceiveTruth`);
nothing is recomputed here but the differences of its times. Scores: handover-sim's statuses
(success, hand contact, drop, timeout) with Wilson intervals, the tug-of-war (peak and
duration of the robot's pull while the giver grips), the time from the giver's release to the
robot's retraction, and the robot's grip rise against the KTH taker's (10-90 % time, peak over
weight, :func:`~handover_gym.envs.calibration.measure_kth`).

``handover-gym benchmark --suite standard-receive-v0`` runs :func:`main`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
from tqdm.auto import tqdm

import handover_gym.envs  # noqa: F401 (registers the ids)
from handover_gym.detectors.fileio import atomic_write
from handover_gym.detectors.tables import markdown_table, pct, sec
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs.calibration import measure_kth, measure_kth_tug
from handover_gym.envs.receive_spaces import (
    RECEIVE_MAX_EPISODE_STEPS,
    RELEASING_GIVERS,
    finite_or_none,
    is_receive_success,
)
from handover_gym.evaluation.metrics import wilson_interval
from handover_gym.policies.receive import RECEIVE_POLICIES

#: The bundled Receive suites (``evaluation/suites/<name>.json``).
RECEIVE_SUITES: tuple[str, ...] = ("standard-receive-v0", "heldout-receive-v0")
#: The file format of a Receive suite.
SUITE_FORMAT = "handover-gym/receive-suite"


@dataclass(frozen=True)
class ReceiveResult:
    """One Receive episode's record (times in s since reset, None: did not happen)."""

    seed: int
    giver: str
    speed: str
    obstacle: str
    outcome: str
    success: bool
    collided: bool
    steps: int
    tug_peak: float
    tug_duration: float
    giver_release_time: float | None
    retract_time: float | None
    grip_rise: float | None  # the robot's grip 10 -> 90 % of its peak, s
    grip_peak_ratio: float | None  # its peak grip per pad over the object's weight
    hand_contact_time: float | None

    @property
    def release_to_retract(self) -> float | None:
        """The robot's retraction minus the giver's release (s; negative: it pulled first)."""
        if self.giver_release_time is None or self.retract_time is None:
            return None
        return self.retract_time - self.giver_release_time


def load_receive_suite(name_or_path: str | Path) -> dict[str, Any]:
    """A Receive suite by bundled name or path; a malformed one is a ValueError naming it."""
    text = str(name_or_path)
    if text in RECEIVE_SUITES:
        path = Path(str(resources.files("handover_gym.evaluation.suites").joinpath(text + ".json")))
    else:
        path = Path(text)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"Receive suite {text!r}: {err}") from err
    if not isinstance(data, dict) or data.get("format") != SUITE_FORMAT:
        raise ValueError(f"Receive suite {text!r}: format must be {SUITE_FORMAT!r}")
    for i, ep in enumerate(data.get("episodes", [])):
        if not isinstance(ep, dict) or not isinstance(ep.get("seed"), int) or ep["seed"] < 0:
            raise ValueError(f"Receive suite {text!r}: episode {i} needs a seed >= 0")
    return data


def is_receive_suite(name_or_path: str | None) -> bool:
    """Whether ``--suite`` names a Receive suite (bundled, or a file of that format)."""
    if name_or_path is None:
        return False
    if name_or_path in RECEIVE_SUITES:
        return True
    try:
        return json.loads(Path(name_or_path).read_text()).get("format") == SUITE_FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def play_episode(env: Any, policy: Any, seed: int) -> ReceiveResult:
    """Play one seeded episode with ``policy``; the record from the last ``info``."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    observe = getattr(policy, "observe_info", None)
    if observe is not None:
        observe(info)
    scenario = env.unwrapped.scenario
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if observe is not None:
            observe(info)
    outcome = info["outcome"] or env.unwrapped.outcome_at_time_limit()
    truth = info["truth"]
    onset = finite_or_none(truth["grip_onset_time"])
    t10, t90 = finite_or_none(truth["grip_t10_time"]), finite_or_none(truth["grip_t90_time"])
    return ReceiveResult(
        seed=seed,
        giver=scenario.giver,
        speed=scenario.base.speed,
        obstacle=scenario.base.obstacle,
        outcome=outcome,
        success=is_receive_success(outcome, scenario.giver, bool(truth["collision_times"])),
        collided=bool(truth["collision_times"]),
        steps=steps,
        tug_peak=float(truth["tug_peak"]),
        tug_duration=float(truth["tug_duration"]),
        giver_release_time=finite_or_none(truth["giver_release_time"]),
        retract_time=finite_or_none(truth["retract_time"]),
        grip_rise=None if onset is None or t10 is None or t90 is None else t90 - t10,
        grip_peak_ratio=(
            None if onset is None else float(truth["grip_peak"]) / truth["object_weight"]
        ),
        hand_contact_time=finite_or_none(truth["hand_contact_time"]),
    )


def run_receive_suite(
    suite: Mapping[str, Any], policy_name: str, policy: Any = None, progress: bool = False
) -> list[ReceiveResult]:
    """Every episode of ``suite`` played serially by the named policy (``policy``: one already
    built, e.g. a learned policy from its own file). A policy that names its env arguments
    (``env_kwargs()``: a learned one's detector, from its card) plays envs built with them.
    ``progress``: a tqdm bar on stderr."""
    if policy_name not in RECEIVE_POLICIES:
        raise ValueError(f"policy must be one of {sorted(RECEIVE_POLICIES)}, got {policy_name!r}")
    if policy is None:
        policy = RECEIVE_POLICIES[policy_name]()
    own = policy.env_kwargs() if hasattr(policy, "env_kwargs") else {}
    base = dict(suite.get("env_kwargs", {}))
    results = []
    envs: dict[str, Any] = {}
    bar = tqdm(suite["episodes"], desc=policy_name, unit="ep", disable=not progress or None)
    for ep in bar:
        kwargs = {**base, **ep.get("env_kwargs", {}), **own}
        key = json.dumps(kwargs, sort_keys=True)
        if key not in envs:
            envs[key] = gym.make(
                RECEIVE_ENV_ID, max_episode_steps=RECEIVE_MAX_EPISODE_STEPS, **kwargs
            )
        results.append(play_episode(envs[key], policy, int(ep["seed"])))
    for env in envs.values():
        env.close()
    return results


def _rate(flags: Sequence[bool]) -> str:
    k, n = sum(flags), len(flags)
    if n == 0:
        return "-"
    low, high = wilson_interval(k, n)
    return f"{pct(k / n)} [{pct(low)}, {pct(high)}]"


def _median(values: Sequence[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return statistics.median(known) if known else None


def leaderboard_rows(board: Mapping[str, Sequence[ReceiveResult]]) -> list[list[str]]:
    """One row per policy: the statuses (Wilson 95 %), the tug, the timing, the grip."""
    rows = []
    for name, results in board.items():
        releasing = [r.tug_peak for r in results if r.giver in RELEASING_GIVERS]
        keeping = [r.tug_peak for r in results if r.giver not in RELEASING_GIVERS]
        rows.append(
            [
                name,
                str(len(results)),
                _rate([r.success for r in results]),
                _rate([r.outcome == "hand_contact" for r in results]),
                _rate([r.outcome == "dropped" for r in results]),
                _rate([r.outcome == "timeout" for r in results]),
                _rate([r.outcome == "collision_handled" for r in results if r.collided]),
                f"{max(releasing):.1f}" if releasing else "-",
                f"{max(keeping):.1f}" if keeping else "-",
                f"{statistics.median(releasing + keeping):.1f}" if results else "-",
                sec(_median([r.tug_duration for r in results])),
                sec(_median([r.release_to_retract for r in results])),
                sec(_median([r.grip_rise for r in results])),
                _fmt(_median([r.grip_peak_ratio for r in results])),
            ]
        )
    return rows


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


HEADER = [
    "policy",
    "episodes",
    "success",
    "hand contact",
    "dropped",
    "timeout",
    "collisions handled",
    "tug peak max, releasing givers (N)",
    "tug peak max, keeping givers (N)",
    "tug peak median (N)",
    "tug duration median",
    "giver release -> retract median",
    "grip 10-90 % median",
    "grip peak / weight median",
]


def reference_line() -> str:
    """The KTH partners' figures the grip and tug columns compare with."""
    kth, tug = measure_kth(), measure_kth_tug()
    return (
        f"KTH reference (envs/calibration.py): the taker's grip 10-90 % in "
        f"{kth.grip_rise_s:.3f} s, peak {kth.peak_ratio:.2f} x the weight (measure_kth); the "
        f"partners' tug peak {tug.peak_n:.2f} N, {tug.peak_n / tug.weight_n:.2f} x the weight "
        f"(measure_kth_tug), {tug.peak_n:.2f} +/- {tug.floor_n:.2f} N with its sensor's floor "
        f"(kth_tug_band)."
    )


#: The issue's targets for the best policy that reads no truth (``docs/changelog.md``).
TARGET_SUCCESS = 0.95
TARGET_DROPS = 0.01
TARGET_HAND_CONTACT = 0.02
TARGET_TIMING_S = 0.1


def kth_tug_band() -> tuple[float, float]:
    """The KTH partners' tug of war as a band (N): their peak pull beyond the load's transfer
    plus or minus the same measure's largest reading before anybody touches the baton
    (:func:`~handover_gym.envs.calibration.measure_kth_tug`: ``peak_n`` and ``floor_n``, the
    interaction sensor's own deviation and the baton's swing), the one trial's figure known to
    within what its sensor reads at rest. The target "no tug beyond the KTH taker's band" is
    every exchange's peak at most the upper edge.

    >>> [round(x, 2) for x in kth_tug_band()]
    [0.7, 3.22]
    """
    tug = measure_kth_tug()
    return tug.peak_n - tug.floor_n, tug.peak_n + tug.floor_n


def target_lines(board: Mapping[str, Sequence[ReceiveResult]]) -> list[str]:
    """Each target, measured on the best policy that reads no truth (highest success; the
    oracles are the policies named ``*oracle*``), and whether it is met."""
    candidates = {n: rs for n, rs in board.items() if "oracle" not in n and rs}
    if not candidates:
        return ["targets: no policy without truth was played"]
    best = max(candidates, key=lambda n: sum(r.success for r in candidates[n]))
    rs = candidates[best]
    n = len(rs)

    def share(outcome: str) -> float:
        return sum(r.outcome == outcome for r in rs) / n

    kth_tug = measure_kth_tug().peak_n
    low, high = kth_tug_band()
    exchanges = [r.tug_peak for r in rs if r.giver in RELEASING_GIVERS and not r.collided]
    tug = max(exchanges, default=0.0)
    tug_median = statistics.median(exchanges) if exchanges else 0.0
    rows = [
        (
            "success",
            sum(r.success for r in rs) / n >= TARGET_SUCCESS,
            pct(sum(r.success for r in rs) / n) + " %",
        ),
        ("drops", share("dropped") <= TARGET_DROPS, pct(share("dropped")) + " %"),
        (
            "hand contact",
            share("hand_contact") <= TARGET_HAND_CONTACT,
            pct(share("hand_contact")) + " %",
        ),
        (
            "tug peak within the KTH partners' band (releasing givers, no obstacle hit; "
            "largest at most its upper edge)",
            tug <= high,
            f"{tug:.2f} N (median {tug_median:.2f} N) vs {kth_tug:.2f} N, band "
            f"{low:.2f}-{high:.2f} N (kth_tug_band)",
        ),
    ]
    mine = _median([r.release_to_retract for r in rs])
    oracle = _median([r.release_to_retract for r in board.get("receive-oracle", [])])
    if mine is not None and oracle is not None:
        rows.append(
            (
                "release -> retract median within 0.1 s of the oracle",
                abs(mine - oracle) <= TARGET_TIMING_S,
                f"{mine:.3f} s vs {oracle:.3f} s",
            )
        )
    lines = [f"Targets, best policy without truth: {best}"]
    lines += [f"- {name}: {value} ({'met' if ok else 'NOT met'})" for name, ok, value in rows]
    return lines


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym benchmark --suite standard-receive-v0",
        description="Score Receive-v0 policies on a Receive suite.",
    )
    p.add_argument("--suite", required=True, help=f"one of {', '.join(RECEIVE_SUITES)} or a path")
    p.add_argument("--policies", nargs="+", default=list(RECEIVE_POLICIES))
    p.add_argument("--out", default="runs", help="output folder (default runs/)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: list[str] | None = None) -> int:
    """Play every policy on the suite; write results, leaderboard.md and leaderboard.json."""
    args, _ = _parser().parse_known_args(argv)
    try:
        suite = load_receive_suite(args.suite)
        for name in args.policies:
            if name not in RECEIVE_POLICIES:
                raise ValueError(f"--policies: {name!r} is not one of {sorted(RECEIVE_POLICIES)}")
    except ValueError as err:
        print(f"error: {err}")
        return 2
    out = Path(args.out) / suite["name"]
    out.mkdir(parents=True, exist_ok=True)
    board: dict[str, list[ReceiveResult]] = {}
    start = time.perf_counter()
    for name in args.policies:
        board[name] = run_receive_suite(suite, name, progress=not args.no_progress)
        lines = "".join(json.dumps(asdict(r)) + "\n" for r in board[name])
        atomic_write(out / f"{name}.jsonl", lines.encode())
    wall = time.perf_counter() - start
    md = (
        f"# {suite['name']}: Receive-v0 leaderboard\n\n"
        f"{len(suite['episodes'])} episodes per policy, {wall:.0f} s wall time in all; "
        f"`handover-gym benchmark --suite {args.suite}`.\n\n"
        + markdown_table(HEADER, leaderboard_rows(board))
        + "\n\n"
        + reference_line()
        + "\n\n"
        + "\n".join(target_lines(board))
        + "\n"
    )
    atomic_write(out / "leaderboard.md", md.encode())
    data = {name: [asdict(r) for r in rs] for name, rs in board.items()}
    atomic_write(out / "leaderboard.json", (json.dumps(data, indent=1) + "\n").encode())
    print(md)
    return 0


__all__ = [
    "RECEIVE_SUITES",
    "ReceiveResult",
    "is_receive_suite",
    "kth_tug_band",
    "leaderboard_rows",
    "load_receive_suite",
    "main",
    "play_episode",
    "run_receive_suite",
    "target_lines",
]
