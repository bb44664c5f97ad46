"""``handover-gym detector-sensitivity``: how the in-loop scores move off the nominal scenario.

Issue 10 asks for a detector that holds up off its training distribution, and for the
sensitivity of the in-loop scores to what a real set-up varies. For one policy (default
``detector-trigger`` with the bundled ``wpt-rvm`` detector) this plays the same seeded
episodes of HandOver-v1 at every level of one factor at a time, everything else nominal:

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
with :func:`dataclasses.replace` and replayed with ``reset(options={"scenario": ...})``; the
bandwidth is a :class:`~handover_gym.envs.handover_v0.HandOverEnv` subclass whose version
has another sensor (:func:`bandwidth_env_class`; the env's own class is untouched). An
identical play (the nominal level of several factors) runs once. The episodes are a fixed
mix of obstacle-free firm grasps, bumps, partners who never come and weak grasps
(:data:`MIX`), seeds from :data:`SEED0` on (a block outside every bundled suite, the
detector's in-loop scoring block and training). Per level: firm grasps handed over,
false-positive release rate, false-negative rate, median release delay from first contact
(the benchmark's :func:`~handover_gym.evaluation.metrics.summarise`), and bumps stopped (the
arm braked or retracted during a partner's bump, the LAAS robot's answer to a *collision*).

Writes ``sensitivity.md``, ``sensitivity.json`` (both atomically) and ``sensitivity.png``
(one panel per factor) into ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing as mp
import shlex
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
from gymnasium.envs.registration import EnvCreator
from tqdm.auto import tqdm

from handover_gym.detectors.fileio import atomic_write
from handover_gym.envs import HANDOVER_ENVS
from handover_gym.envs.handover_v0 import HandOverEnv
from handover_gym.envs.handover_v1 import V1, V1_SENSOR
from handover_gym.envs.scenario import MAX_PEAK_GRIP, Scenario, with_force_profile
from handover_gym.evaluation.metrics import HANDOVER_BEHAVIOURS, EpisodeResult, Rate, summarise
from handover_gym.evaluation.runner import (
    PolicySpec,
    episode_setup,
    make_env,
    policy_env_kwargs,
    run_episode,
)

ENV_ID = HANDOVER_ENVS[1]
DEFAULT_POLICY = "detector-trigger"
#: First seed of the episodes: outside every bundled suite (100000-400023, heldout-v1
#: 800000+), the detector's in-loop scoring block (500000-509999) and training (0-10000).
SEED0 = 900_000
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
    noise = scenario.noise
    return dataclasses.replace(
        scenario,
        noise=dataclasses.replace(
            noise, force_std=factor * noise.force_std, torque_std=factor * noise.torque_std
        ),
    )


def set_bias(scenario: Scenario, force_bias_n: float) -> Scenario:
    """``scenario`` with a constant bias of ``force_bias_n`` N on each force axis and
    :data:`BIAS_TORQUE_ARM_M` times it (N·m) on each torque axis (the drawn bias replaced).

    >>> from handover_gym.envs.scenario import Scenario
    >>> [round(b, 4) for b in set_bias(Scenario(), 1.5).noise.bias]
    [1.5, 1.5, 1.5, 0.1, 0.1, 0.1]
    """
    torque = BIAS_TORQUE_ARM_M * force_bias_n
    bias = (force_bias_n,) * 3 + (torque,) * 3
    return dataclasses.replace(scenario, noise=dataclasses.replace(scenario.noise, bias=bias))


def _profile(scenario: Scenario, factor_name: str) -> Any:
    if scenario.forces is None:
        raise ValueError(
            f"factor {factor_name!r} needs a calibrated partner (a HandOver-v1 scenario with "
            "a force profile)"
        )
    return scenario.forces


def scale_partner_timing(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's grip rise and touch-to-grip time times ``factor``."""
    forces = _profile(scenario, "partner_timing")
    return with_force_profile(
        scenario,
        dataclasses.replace(
            forces,
            grip_rise_s=factor * forces.grip_rise_s,
            contact_to_grip_s=factor * forces.contact_to_grip_s,
        ),
    )


def scale_load_transfer(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's load-transfer times (10 / 50 / 90 %) times ``factor``."""
    forces = _profile(scenario, "load_transfer")
    return with_force_profile(
        scenario,
        dataclasses.replace(
            forces,
            load_t10_s=factor * forces.load_t10_s,
            load_t50_s=factor * forces.load_t50_s,
            load_t90_s=factor * forces.load_t90_s,
        ),
    )


def scale_grip_force(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with the partner's peak grip ratio times ``factor`` (the peak grip per pad
    follows, capped at :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`)."""
    forces = _profile(scenario, "grip_force")
    return with_force_profile(
        scenario, dataclasses.replace(forces, peak_grip_ratio=factor * forces.peak_grip_ratio)
    )


def set_rings(scenario: Scenario, rings: float) -> Scenario:
    """``scenario`` with ``rings`` bronze rings on the object; the calibrated partner's peak
    grip and pull follow the new weight as when it is drawn."""
    changed = dataclasses.replace(scenario, rings=int(rings))
    if scenario.forces is None:
        return changed
    changed = dataclasses.replace(
        changed, pull_force=float(max(scenario.pull_force, 1.3 * changed.weight))
    )
    return with_force_profile(changed, scenario.forces)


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
_ENV_CLASSES: dict[float, type[HandOverEnv]] = {}


def bandwidth_env_class(cutoff_hz: float) -> type[HandOverEnv]:
    """A HandOver-v1 env class whose wrist sensor has the anti-aliasing cutoff ``cutoff_hz``.

    >>> bandwidth_env_class(50.0).version.sensor.cutoff_hz
    50.0
    """
    cutoff = float(cutoff_hz)
    if cutoff not in _ENV_CLASSES:
        version = dataclasses.replace(V1, sensor=dataclasses.replace(V1_SENSOR, cutoff_hz=cutoff))
        name = f"HandOverV1Cutoff{cutoff:g}Hz"
        _ENV_CLASSES[cutoff] = cast(
            "type[HandOverEnv]", type(name, (HandOverEnv,), {"version": version})
        )
    return _ENV_CLASSES[cutoff]


def make_bandwidth_env(cutoff_hz: float, env_kwargs: Mapping[str, Any]) -> Any:
    """HandOver-v1 (``gym.make``, its wrappers and time limit) with the sensor cutoff
    ``cutoff_hz``: the registered env at the nominal cutoff, else
    :func:`bandwidth_env_class` under the registered spec."""
    if float(cutoff_hz) == float(V1_SENSOR.cutoff_hz):
        return make_env(ENV_ID, env_kwargs)
    cls = bandwidth_env_class(cutoff_hz)
    spec = dataclasses.replace(
        gym.spec(ENV_ID), id=f"{cls.__name__}-v1", entry_point=cast("EnvCreator", cls)
    )
    return gym.make(spec, disable_env_checker=True, **env_kwargs)


_WORKER: dict[str, Any] = {}


def _init_worker(policy: str) -> None:
    spec = PolicySpec.parse(policy)
    _WORKER["policy"] = spec.build()
    _WORKER["label"] = spec.label
    _WORKER["envs"] = {}


def _close_worker() -> None:
    for env in _WORKER.get("envs", {}).values():
        env.close()
    _WORKER.clear()


def _play(task: tuple[int, Play]) -> tuple[int, dict[str, Any], float]:
    """Play one episode in this process; return its index, result and the env's cutoff."""
    index, play = task
    policy = _WORKER["policy"]
    envs: dict[float, Any] = _WORKER["envs"]
    if play.cutoff_hz not in envs:
        envs[play.cutoff_hz] = make_bandwidth_env(play.cutoff_hz, policy_env_kwargs(policy))
    env = envs[play.cutoff_hz]
    result = run_episode(
        env,
        policy,
        play.seed,
        episode_index=index,
        policy_label=_WORKER["label"],
        options={"scenario": play.scenario},
    )
    return index, result.to_dict(), float(env.unwrapped.version.sensor.cutoff_hz)


def _torch_single_thread() -> None:
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass


def _init_pool_worker(policy: str) -> None:
    _torch_single_thread()
    _init_worker(policy)


def play_all(
    plays: Sequence[Play], policy: str, workers: int = 1, progress: bool = True
) -> Iterator[tuple[int, dict[str, Any], float]]:
    """Play every episode of ``plays`` with ``policy`` (serially or in ``workers`` spawned
    processes); yield ``(index, result dict, cutoff_hz)`` as they finish."""
    tasks = list(enumerate(plays))
    bar = tqdm(total=len(tasks), desc=f"sensitivity | {policy}", disable=not progress, unit="ep")
    try:
        if workers == 1 or len(tasks) <= 1:
            _init_worker(policy)
            try:
                for task in tasks:
                    yield _play(task)
                    bar.update(1)
            finally:
                _close_worker()
            return
        ctx = mp.get_context("spawn")
        with ctx.Pool(min(workers, len(tasks)), _init_pool_worker, (policy,)) as pool:
            for row in pool.imap_unordered(_play, tasks, chunksize=1):
                yield row
                bar.update(1)
    finally:
        bar.close()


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
    if rate["rate"] is None:
        return "–"
    return f"{100 * rate['rate']:.0f} ({rate['k']}/{rate['n']})"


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
            "| level | n | firm grasps handed over % | false-pos. release % | false neg. % "
            "| release delay from first contact median (s) | bumps stopped % | bumps kept % |"
            + (" refused |" if refused else ""),
            "|" + " --- |" * (9 if refused else 8),
        ]
        for lv in block["levels"]:
            delay = lv["release_delay_from_contact"]
            level = _level_name(lv["level"], block["unit"]) + (
                " (nominal)" if lv["nominal"] else ""
            )
            lines.append(
                f"| {level} | {lv['n']} | {_pct(lv['handed_over'])} "
                f"| {_pct(lv['false_positive_release'])} | {_pct(lv['false_negative'])} "
                f"| {'–' if delay is None else f'{delay:.3f}'} | {_pct(lv['bumps_stopped'])} "
                f"| {_pct(lv['bumps_kept'])} |" + (f" {lv['refused']} |" if refused else "")
            )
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
) -> dict[str, Any]:
    """Run the study and write ``sensitivity.md``, ``sensitivity.json`` (and the plot) into
    ``out``; return the JSON payload.

    Raises
    ------
    ValueError
        An unknown factor or policy, ``episodes`` or ``workers`` below 1 (nothing written).
    """
    names = check_factors(FACTORS if factors is None else factors)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    plan = episode_plan(episodes)
    spec = PolicySpec.parse(policy)
    spec.build()  # an unknown policy or bad arguments fail here, before anything runs
    start = time.perf_counter()
    plays, cells = build_plays(names, episodes)
    results: dict[int, EpisodeResult] = {}
    cutoffs: dict[int, float] = {}
    for index, row, cutoff in play_all(plays, str(spec), workers, progress):
        results[index] = EpisodeResult.from_dict(row)
        cutoffs[index] = cutoff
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
                cutoff_hz=cutoffs[c["play"]],
            )
        episodes_out.append(entry)
    payload = {
        "command": command or f"handover-gym detector-sensitivity --out {out}",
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
        prog="handover-gym detector-sensitivity",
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
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plot", action="store_true", help="skip sensitivity.png")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the study from the command line; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    command = "handover-gym detector-sensitivity " + shlex.join(argv)
    payload = run(
        args.out,
        policy=args.policy,
        factors=args.factors,
        episodes=args.episodes,
        workers=args.workers,
        progress=not args.no_progress,
        make_plot=not args.no_plot,
        command=command.strip(),
    )
    print(markdown(payload))
    print(f"written: {Path(args.out) / 'sensitivity.md'}, sensitivity.json")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
