"""Sensitivity of the in-loop scores: how they move off the nominal scenario.

A study run from a checkout (it is not part of the installed package)::

    python studies/detector_sensitivity.py --out docs/reports/detector

For one policy (default ``detector-trigger`` with the bundled ``wpt-rvm`` detector) this plays
the same seeded episodes of HandOver-v1 at every level of one factor at a time, everything
else nominal:

- ``noise``: white-noise std of the wrist sensor (force and torque), x 0.5, 1, 2, 4;
- ``bias``: a constant bias on each force axis, 0, 0.5, 1, 2 N, with
  :data:`BIAS_TORQUE_ARM_M` times it on each torque axis (instead of the drawn bias);
- ``bandwidth``: the sensor's anti-aliasing cutoff ``cutoff_hz``, 50, 100, 150, 300 Hz;
- ``partner_timing``: the partner's grip rise (10-90 %) and touch-to-grip time
  (``PartnerForceProfile``), x 0.5, 0.75, 1, 1.5, 2;
- ``load_transfer``: the partner's load-transfer times (10/50/90 %), x 0.5, 0.75, 1, 1.5, 2;
- ``grip_force``: the partner's peak grip (``peak_grip_ratio``), x 0.7, 1, 1.3;
- ``mass``: bronze rings on the object (0.529 kg + 0.227 kg each), 0, 1, 2.

Each episode's scenario is the one its seed draws (:func:`runner.episode_setup`), changed
with :func:`~handover_gym.envs.scenario.perturb_scenario`. The distinct plays become suites
played by the benchmark's runner (:func:`~handover_gym.evaluation.runner.run_suite`), one
suite per sensor cutoff: each episode is its seed with the changed scenario as its reset
options, and the cutoff is the suite's env argument ``version`` (HandOver-v1's version with
another sensor, as data; none at the nominal cutoff). The results files go under ``--runs``
(one per suite, resumable and header-checked). An identical play (the nominal level of
several factors) runs once. The episodes are a fixed mix of obstacle-free firm grasps, bumps,
partners who never come and weak grasps (:data:`MIX`), seeds from :data:`SEED0` on (a block
outside every bundled suite, the detector's in-loop scoring block and training). Per level:
firm grasps handed over, false-positive release rate, false-negative rate, median release
delay from first contact (the benchmark's
:func:`~handover_gym.evaluation.metrics.summarise`), and bumps stopped (the arm braked or
retracted during a partner's bump, the LAAS robot's answer to a *collision*).

Writes ``sensitivity.md``, ``sensitivity.json`` (both atomically) and ``sensitivity.png``
(one panel per factor) into ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from handover_gym.detectors.fileio import atomic_write
from handover_gym.detectors.tables import markdown_table, pct, sec
from handover_gym.envs import DEFAULT_ENV_ID
from handover_gym.envs.handover_v1 import V1, V1_SENSOR
from handover_gym.envs.scenario import MAX_PEAK_GRIP, Scenario, perturb_scenario
from handover_gym.envs.spaces import HANDOVER_BEHAVIOURS
from handover_gym.evaluation.metrics import EpisodeResult, Rate, summarise
from handover_gym.evaluation.runner import (
    PolicySpec,
    check_results_file,
    episode_setup,
    read_results,
    run_suite,
)
from handover_gym.evaluation.seeds import seed_range
from handover_gym.evaluation.suites import Suite

#: How the study is run; the report's first line names it with the arguments.
COMMAND = "python studies/detector_sensitivity.py"
#: Default folder of the results files (one per suite of plays).
DEFAULT_RUNS = "runs/sensitivity"

ENV_ID = DEFAULT_ENV_ID
DEFAULT_POLICY = "detector-trigger"
#: First seed of the episodes: the study's block of
#: :data:`~handover_gym.evaluation.seeds.SEED_RANGES`, outside every suite's, the selection
#: sets' and training's.
SEED0 = seed_range("sensitivity").seeds.start
#: Seeds of one behaviour are ``SEED0 + offset + i``, so more episodes only add seeds.
_BEHAVIOUR_SEED_STRIDE = 10_000
#: The mix of every level: (behaviour, weight); :func:`episode_plan` splits ``--episodes``.
MIX: tuple[tuple[str, int], ...] = (
    ("firm_grasp", 4),
    ("bump", 2),
    ("none", 1),
    ("weak_grasp", 2),  # the wrist's hard case: most false-positive releases are weak grasps
)
DEFAULT_EPISODES = 18
#: Torque bias per newton of force bias (m): the ratio of the scenario sampler's bias spreads,
#: N(0, 0.02) N·m over N(0, 0.3) N (envs/scenario.py), so a bias level keeps their proportion.
BIAS_TORQUE_ARM_M = 0.02 / 0.3


# -- factors --------------------------------------------------------------------------------
def scale_noise(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the sensor's white-noise std (force and torque) times ``factor``."""
    return perturb_scenario(scenario, noise_std_factor=factor)


def set_bias(scenario: Scenario, force_bias_n: float) -> Scenario:
    """``scenario`` with a constant bias of ``force_bias_n`` N on each force axis and
    :data:`BIAS_TORQUE_ARM_M` times it (N·m) on each torque axis (the drawn bias replaced).

    >>> from handover_gym.envs.scenario import Scenario
    >>> [round(b, 4) for b in set_bias(Scenario(), 1.5).noise.bias]
    [1.5, 1.5, 1.5, 0.1, 0.1, 0.1]
    """
    torque = BIAS_TORQUE_ARM_M * force_bias_n
    return perturb_scenario(scenario, bias=(force_bias_n,) * 3 + (torque,) * 3)


def _needs_profile(scenario: Scenario, factor_name: str) -> None:
    if scenario.forces is None:
        raise ValueError(
            f"factor {factor_name!r} needs a calibrated partner (a HandOver-v1 scenario with "
            "a force profile)"
        )


def scale_partner_timing(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's grip rise and touch-to-grip time times ``factor``."""
    _needs_profile(scenario, "partner_timing")
    return perturb_scenario(scenario, grip_rise_factor=factor, contact_to_grip_factor=factor)


def scale_load_transfer(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's load-transfer times (10 / 50 / 90 %) times ``factor``."""
    _needs_profile(scenario, "load_transfer")
    return perturb_scenario(scenario, load_time_factor=factor)


def scale_grip_force(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's peak grip ratio times ``factor`` (the peak grip per pad
    follows, capped at :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`)."""
    _needs_profile(scenario, "grip_force")
    return perturb_scenario(scenario, peak_grip_factor=factor)


def set_rings(scenario: Scenario, rings: float) -> Scenario:
    """``scenario`` with ``rings`` bronze rings on the object; the calibrated partner's peak
    grip and pull follow the new weight as when it is drawn."""
    return perturb_scenario(scenario, rings=int(rings))


@dataclass(frozen=True)
class Factor:
    """One factor of the study: its levels and how a level changes an episode.

    Attributes
    ----------
    name : str
        The factor's name on the command line.
    description : str
        What changes, with units.
    unit : str
        Unit of the levels (``"x"`` for a factor on the drawn value).
    levels : tuple of float
        The levels played.
    nominal : float or None
        The level that leaves the scenario as drawn (None: every level replaces a drawn
        value).
    change : callable or None
        ``change(scenario, level) -> scenario``; None for the sensor bandwidth, which is the
        env's (``level`` is the cutoff in Hz).
    """

    name: str
    description: str
    unit: str
    levels: tuple[float, ...]
    nominal: float | None
    change: Callable[[Scenario, float], Scenario] | None = None

    def apply(self, scenario: Scenario, level: float) -> tuple[Scenario, float]:
        """The scenario to play and the sensor cutoff (Hz) of level ``level``."""
        if self.change is None:
            return scenario, float(level)
        cutoff = float(V1_SENSOR.cutoff_hz)
        if self.nominal is not None and level == self.nominal:
            return scenario, cutoff
        return self.change(scenario, level), cutoff


#: The factors, in the report's order.
FACTORS: dict[str, Factor] = {
    f.name: f
    for f in (
        Factor(
            "noise",
            "white-noise std of the wrist sensor (force and torque) times the drawn one",
            "x",
            (0.5, 1.0, 2.0, 4.0),
            1.0,
            scale_noise,
        ),
        Factor(
            "bias",
            "constant bias on each force axis (N), with "
            f"{BIAS_TORQUE_ARM_M:.3f} m times it on each torque axis (N·m), instead of the "
            "drawn bias (about N(0, 0.3) N per axis)",
            "N",
            (0.0, 0.5, 1.0, 2.0),
            None,
            set_bias,
        ),
        Factor(
            "bandwidth",
            f"anti-aliasing cutoff of the wrist sensor (Hz; the Mini45 model: "
            f"{V1_SENSOR.cutoff_hz:g} Hz)",
            "Hz",
            (50.0, 100.0, 150.0, 300.0),
            float(V1_SENSOR.cutoff_hz),
        ),
        Factor(
            "partner_timing",
            "the partner's grip rise (10-90 %) and touch-to-grip time times the drawn ones",
            "x",
            (0.5, 0.75, 1.0, 1.5, 2.0),
            1.0,
            scale_partner_timing,
        ),
        Factor(
            "load_transfer",
            "the partner's load-transfer times (10/50/90 % of the weight) times the drawn ones",
            "x",
            (0.5, 0.75, 1.0, 1.5, 2.0),
            1.0,
            scale_load_transfer,
        ),
        Factor(
            "grip_force",
            "the partner's peak grip (ratio to the weight) times the drawn one; the peak per "
            f"pad stays capped at {MAX_PEAK_GRIP:g} N (what the simulated fingers reach), so "
            "a strong grip on a heavy object may not change",
            "x",
            (0.7, 1.0, 1.3),
            1.0,
            scale_grip_force,
        ),
        Factor(
            "mass",
            "bronze rings on the object (0.227 kg each) instead of the drawn number",
            "rings",
            (0.0, 1.0, 2.0),
            None,
            set_rings,
        ),
    )
}


def check_factors(names: Iterable[str]) -> list[str]:
    """``names`` if all are known factors, else ``ValueError`` listing the known ones."""
    out = list(names)
    unknown = [n for n in out if n not in FACTORS]
    if unknown:
        raise ValueError(f"unknown factor(s) {unknown}; known factors: {', '.join(FACTORS)}")
    if not out:
        raise ValueError("no factor given")
    return out


# -- episodes -------------------------------------------------------------------------------
def episode_plan(n: int) -> list[tuple[str, int]]:
    """``(behaviour, seed)`` of the ``n`` episodes of every level: :data:`MIX` split by
    largest remainders, every behaviour at least once when ``n`` allows it.

    >>> [b for b, _ in episode_plan(7)].count("firm_grasp"), episode_plan(1)
    (3, [('firm_grasp', 900000)])
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"episodes per level must be an integer >= 1, got {n!r}")
    total = sum(w for _, w in MIX)
    exact = [n * w / total for _, w in MIX]
    counts = [math.floor(x) for x in exact]
    for i in sorted(range(len(MIX)), key=lambda i: exact[i] - counts[i], reverse=True):
        if sum(counts) >= n:
            break
        counts[i] += 1
    if n >= len(MIX):  # every behaviour at least once, taken from the largest
        for i, c in enumerate(counts):
            if c == 0:
                counts[i] = 1
                counts[counts.index(max(counts))] -= 1
    plan = []
    for j, ((behaviour, _), count) in enumerate(zip(MIX, counts, strict=True)):
        seed0 = SEED0 + j * _BEHAVIOUR_SEED_STRIDE
        plan += [(behaviour, seed0 + i) for i in range(count)]
    return plan


def base_scenario(behaviour: str, seed: int) -> Scenario:
    """The scenario ``seed`` draws on HandOver-v1 for an obstacle-free ``behaviour``."""
    _, options = episode_setup(ENV_ID, {"behaviours": [behaviour], "obstacles": ["none"]}, seed)
    assert options is not None  # HandOver-v1 is a hand-over env: the runner draws it
    return options["scenario"]


@dataclass(frozen=True)
class Play:
    """One distinct episode to play: seed, scenario and the sensor's cutoff (Hz)."""

    seed: int
    scenario: Scenario
    cutoff_hz: float

    @property
    def key(self) -> str:
        """What makes two plays the same episode."""
        payload = [self.seed, self.scenario.to_dict(), self.cutoff_hz]
        return json.dumps(payload, sort_keys=True)


def build_plays(factors: Sequence[str], n: int) -> tuple[list[Play], list[dict[str, Any]]]:
    """The distinct plays and, for every (factor, level, episode), which play it is.

    Returns
    -------
    plays : list of Play
    cells : list of dict
        ``factor``, ``level``, ``behaviour``, ``seed`` and ``play`` (an index into
        ``plays``, or None with ``error`` when the scenario refuses the change).
    """
    plan = episode_plan(n)
    bases = {(b, s): base_scenario(b, s) for b, s in plan}
    plays: list[Play] = []
    index: dict[str, int] = {}
    cells: list[dict[str, Any]] = []
    for name in factors:
        factor = FACTORS[name]
        for level in factor.levels:
            for behaviour, seed in plan:
                cell: dict[str, Any] = {
                    "factor": name,
                    "level": level,
                    "behaviour": behaviour,
                    "seed": seed,
                    "play": None,
                }
                try:
                    scenario, cutoff = factor.apply(bases[behaviour, seed], level)
                except ValueError as err:  # a change the scenario refuses as unphysical
                    cell["error"] = str(err)
                    cells.append(cell)
                    continue
                play = Play(seed, scenario, cutoff)
                if play.key not in index:
                    index[play.key] = len(plays)
                    plays.append(play)
                cell["play"] = index[play.key]
                cells.append(cell)
    return plays, cells


# -- playing --------------------------------------------------------------------------------
def version_kwargs(cutoff_hz: float) -> dict[str, Any]:
    """HandOver-v1's env arguments for a wrist sensor with the cutoff ``cutoff_hz`` (Hz): none
    at the nominal cutoff (the registered env), else ``version``: HandOver-v1's version with
    another sensor, as data (``HandOverVersion.to_dict``).

    >>> version_kwargs(150.0), version_kwargs(50.0)["version"]["sensor"]["cutoff_hz"]
    ({}, 50.0)
    """
    cutoff = float(cutoff_hz)
    if cutoff == float(V1_SENSOR.cutoff_hz):
        return {}
    version = dataclasses.replace(V1, sensor=dataclasses.replace(V1_SENSOR, cutoff_hz=cutoff))
    return {"version": json.loads(json.dumps(version.to_dict()))}  # as a suite file holds it


def play_suites(plays: Sequence[Play]) -> list[tuple[Suite, list[int]]]:
    """The plays as suites for the runner, one per sensor cutoff, each with the index into
    ``plays`` of each of its episodes.

    An episode is the play's seed with its scenario as reset options (the suite format's
    ``options``); the cutoff is the suite's env arguments (:func:`version_kwargs`).
    """
    groups: dict[float, list[int]] = {}
    for i, play in enumerate(plays):
        groups.setdefault(play.cutoff_hz, []).append(i)
    out = []
    for cutoff, indices in groups.items():
        name = f"sensitivity-{cutoff:g}hz"
        data = {
            "name": name,
            "version": 0,
            "description": f"sensitivity study plays, wrist sensor cutoff {cutoff:g} Hz",
            "env_id": ENV_ID,
            "env_kwargs": version_kwargs(cutoff),
            "episodes": [
                {"seed": plays[i].seed, "options": {"scenario": plays[i].scenario.to_dict()}}
                for i in indices
            ],
        }
        out.append((Suite.from_dict(data, source=name), indices))
    return out


def play_all(
    plays: Sequence[Play],
    policy: PolicySpec,
    runs: str | Path,
    workers: int = 1,
    progress: bool = True,
) -> dict[int, EpisodeResult]:
    """Play every episode of ``plays`` with ``policy`` through :func:`run_suite` (results
    files ``<runs>/<suite>/<policy label>.jsonl``, resumed when they exist); return the result
    of each play by its index.

    Every results file is checked before anything is played (``ResultsMismatch``: a file of
    another plan, policy or env set-up, left untouched).
    """
    suites = play_suites(plays)
    paths = [Path(runs) / suite.name / f"{policy.label}.jsonl" for suite, _ in suites]
    for (suite, _), path in zip(suites, paths, strict=True):
        check_results_file(path, suite, policy)
    results: dict[int, EpisodeResult] = {}
    for (suite, indices), path in zip(suites, paths, strict=True):
        run_suite(suite, policy, path, workers=workers, progress=progress)
        for result in read_results(path)[1]:
            results[indices[result.episode_index]] = result
    return results


# -- scoring --------------------------------------------------------------------------------
def _rate(rate: Rate) -> dict[str, Any]:
    value = None if math.isnan(rate.rate) else rate.rate
    return {"k": rate.k, "n": rate.n, "rate": value, "low": rate.low, "high": rate.high}


def score_level(results: Sequence[EpisodeResult]) -> dict[str, Any]:
    """Scores of one level: ``n``, ``handed_over`` (obstacle-free firm grasps handed over),
    ``false_positive_release``, ``false_negative`` (of the secure grasps), the median
    ``release_delay_from_contact`` (s, None without releases), ``bumps_stopped`` (bumps in
    which the arm braked or retracted) and ``bumps_kept`` (bumps ending ``kept``)."""
    s = summarise(results)
    firm = [r for r in results if r.behaviour in HANDOVER_BEHAVIOURS and not r.collided]
    bumps = [r for r in results if r.behaviour == "bump"]
    median = s.release_delay_from_contact.median
    return {
        "n": s.n,
        "handed_over": _rate(Rate.of(r.outcome == "handed_over" for r in firm)),
        "false_positive_release": _rate(s.false_positive_release),
        "false_negative": _rate(s.false_negative),
        "release_delay_from_contact": None if math.isnan(median) else median,
        "bumps_stopped": _rate(Rate.of(r.reaction_time is not None for r in bumps)),
        "bumps_kept": _rate(Rate.of(r.outcome == "kept" for r in bumps)),
    }


def score(
    cells: Sequence[Mapping[str, Any]],
    results: Mapping[int, EpisodeResult],
    factors: Sequence[str],
) -> dict[str, Any]:
    """``{factor: {"levels": [{level, nominal, refused, **score_level}, ...], ...}}``."""
    out: dict[str, Any] = {}
    for name in factors:
        factor = FACTORS[name]
        levels = []
        for level in factor.levels:
            mine = [c for c in cells if c["factor"] == name and c["level"] == level]
            played = [results[c["play"]] for c in mine if c["play"] is not None]
            levels.append(
                {
                    "level": level,
                    "nominal": level == factor.nominal,
                    "refused": sum(c["play"] is None for c in mine),
                    **score_level(played),
                }
            )
        out[name] = {"description": factor.description, "unit": factor.unit, "levels": levels}
    return out


# -- report ---------------------------------------------------------------------------------
def _pct(rate: Mapping[str, Any]) -> str:
    return pct(rate, 0, counts=True)


def _level_name(level: float, unit: str) -> str:
    text = f"{level:g}"
    return f"x {text}" if unit == "x" else f"{text} {unit}"


def markdown(payload: Mapping[str, Any]) -> str:
    """The report: how it was made, then one table per factor."""
    mix = ", ".join(f"{k} {v}" for k, v in payload["mix"].items())
    lines = [
        "# Sensitivity of the in-loop scores",
        "",
        f"Made by `{payload['command']}` ({payload['plays']} distinct episodes in "
        f"{payload['wall_time_s']:.0f} s, {payload['workers']} worker(s)).",
        "",
        f"Policy `{payload['policy']}` on {payload['env_id']}; every level plays the same "
        f"{payload['episodes_per_level']} obstacle-free episodes ({mix}; seeds "
        f"{payload['seed0']}+ by behaviour), one factor changed at a time, everything else as "
        "each seed draws it. Firm grasps handed over: of the firm grasps; false-positive "
        "release: of all episodes; false negatives: of the secure grasps; release delay from "
        "first contact: median over releases; bumps stopped: bumps in which the arm braked or "
        "retracted (the answer to a collision).",
    ]
    for name, block in payload["factors"].items():
        refused = any(lv["refused"] for lv in block["levels"])
        lines += [
            "",
            f"## {name}",
            "",
            block["description"] + ".",
            "",
        ]
        header = [
            "level",
            "n",
            "firm grasps handed over %",
            "false-pos. release %",
            "false neg. %",
            "release delay from first contact median (s)",
            "bumps stopped %",
            "bumps kept %",
        ]
        rows = []
        for lv in block["levels"]:
            level = _level_name(lv["level"], block["unit"]) + (
                " (nominal)" if lv["nominal"] else ""
            )
            rows.append(
                [
                    level,
                    lv["n"],
                    _pct(lv["handed_over"]),
                    _pct(lv["false_positive_release"]),
                    _pct(lv["false_negative"]),
                    sec(lv["release_delay_from_contact"]),
                    _pct(lv["bumps_stopped"]),
                    _pct(lv["bumps_kept"]),
                ]
                + ([lv["refused"]] if refused else [])
            )
        lines.append(markdown_table(header + (["refused"] if refused else []), rows))
    return "\n".join(lines) + "\n"


def plot(payload: Mapping[str, Any], path: str | Path) -> Path:
    """One panel per factor: the rates (%) against the level, the median delay on the right."""
    from matplotlib.figure import Figure

    names = list(payload["factors"])
    cols = min(3, len(names))
    rows = math.ceil(len(names) / cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    series = (
        ("handed_over", "firm grasps handed over", "C2"),
        ("false_positive_release", "false-pos. release", "C3"),
        ("false_negative", "false neg.", "C1"),
        ("bumps_stopped", "bumps stopped", "C0"),
    )
    twins: list[Any] = []
    for ax, name in zip(axes, names, strict=False):
        block = payload["factors"][name]
        x = [lv["level"] for lv in block["levels"]]
        for key, label, colour in series:
            y = [
                math.nan if lv[key]["rate"] is None else 100 * lv[key]["rate"]
                for lv in block["levels"]
            ]
            ax.plot(x, y, "o-", color=colour, label=label)
        delay = [
            math.nan
            if lv["release_delay_from_contact"] is None
            else lv["release_delay_from_contact"]
            for lv in block["levels"]
        ]
        twin = ax.twinx()
        twins.append(twin)
        twin.plot(x, delay, "s--", color="k", label="median delay from contact (s)")
        twin.set_ylabel("delay (s)")
        nominal = [lv["level"] for lv in block["levels"] if lv["nominal"]]
        for level in nominal:
            ax.axvline(level, color="0.7", lw=1)
        ax.set_ylim(-3, 103)
        ax.set_title(name)
        ax.set_xlabel(block["unit"] if block["unit"] != "x" else "factor on the drawn value")
        ax.set_ylabel("%")
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    extra, extra_labels = twins[0].get_legend_handles_labels() if twins else ([], [])
    fig.legend(
        handles + extra,
        labels + extra_labels,
        loc="outside lower center",
        ncols=5,
        fontsize="small",
    )
    fig.savefig(path, dpi=110)
    return Path(path)


# -- the study ------------------------------------------------------------------------------
def run(
    out: str | Path,
    *,
    policy: str = DEFAULT_POLICY,
    factors: Sequence[str] | None = None,
    episodes: int = DEFAULT_EPISODES,
    workers: int = 1,
    progress: bool = True,
    make_plot: bool = True,
    command: str = "",
    runs: str | Path = DEFAULT_RUNS,
) -> dict[str, Any]:
    """Run the study and write ``sensitivity.md``, ``sensitivity.json`` (and the plot) into
    ``out``; return the JSON payload. The results files go under ``runs`` (:func:`play_all`).

    Raises
    ------
    ValueError
        An unknown factor or policy, ``episodes`` or ``workers`` below 1, results files of
        another plan under ``runs`` (nothing written).
    """
    names = check_factors(FACTORS if factors is None else factors)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    plan = episode_plan(episodes)
    spec = PolicySpec.parse(policy)
    spec.build()  # an unknown policy or bad arguments fail here, before anything runs
    start = time.perf_counter()
    plays, cells = build_plays(names, episodes)
    results = play_all(plays, spec, runs, workers, progress)
    wall = time.perf_counter() - start
    mix: dict[str, int] = {}
    for behaviour, _ in plan:
        mix[behaviour] = mix.get(behaviour, 0) + 1
    episodes_out = []
    for c in cells:
        entry = {k: c[k] for k in ("factor", "level", "behaviour", "seed")}
        if c["play"] is None:
            entry["refused"] = c["error"]
        else:
            r = results[c["play"]]
            entry.update(
                outcome=r.outcome,
                release_delay_from_contact=r.release_delay_from_contact,
                force_std=r.scenario["noise"]["force_std"],
                force_bias=r.scenario["noise"]["bias"][:3],
                rings=r.scenario["rings"],
                forces=r.scenario.get("forces"),
                cutoff_hz=plays[c["play"]].cutoff_hz,
            )
        episodes_out.append(entry)
    payload = {
        "command": command or f"{COMMAND} --out {out}",
        "policy": str(spec),
        "env_id": ENV_ID,
        "episodes_per_level": episodes,
        "mix": mix,
        "seed0": SEED0,
        "plays": len(plays),
        "workers": workers,
        "wall_time_s": round(wall, 1),
        "factors": score(cells, results, names),
        "episodes": episodes_out,
    }
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "sensitivity.json", (json.dumps(payload, indent=1) + "\n").encode())
    atomic_write(folder / "sensitivity.md", markdown(payload).encode())
    if make_plot:
        plot(payload, folder / "sensitivity.png")
    return payload


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=COMMAND,
        description="Vary one factor at a time around the nominal HandOver-v1 scenario "
        "(sensor noise, bias, bandwidth; partner timing, load transfer, grip; object mass) and "
        "report the in-loop scores of a policy at each level.",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_EPISODES,
        metavar="N",
        help=f"episodes per level, split {':'.join(str(w) for _, w in MIX)} over "
        f"{', '.join(b for b, _ in MIX)} (default {DEFAULT_EPISODES})",
    )
    p.add_argument(
        "--policy",
        default=DEFAULT_POLICY,
        metavar="SPEC",
        help=f"policy spec 'name' or 'name:key=value,...' (default {DEFAULT_POLICY}, with the "
        "bundled wpt-rvm detector)",
    )
    p.add_argument(
        "--factors",
        nargs="+",
        default=None,
        metavar="NAME",
        help=f"factors to vary (default all: {' '.join(FACTORS)})",
    )
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument(
        "--runs",
        default=DEFAULT_RUNS,
        help=f"folder of the results files, resumed when they exist (default {DEFAULT_RUNS})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plot", action="store_true", help="skip sensitivity.png")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the study from the command line; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    command = f"{COMMAND} " + shlex.join(argv)
    try:
        payload = run(
            args.out,
            policy=args.policy,
            factors=args.factors,
            episodes=args.episodes,
            workers=args.workers,
            progress=not args.no_progress,
            make_plot=not args.no_plot,
            command=command.strip(),
            runs=args.runs,
        )
    except ValueError as err:
        print(f"{COMMAND}: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "\ninterrupted: results so far are kept; run the same command to resume.",
            file=sys.stderr,
        )
        return 130
    print(markdown(payload))
    print(f"written: {Path(args.out) / 'sensitivity.md'}, sensitivity.json")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
