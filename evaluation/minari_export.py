"""``handover-gym export-minari``: record hand-over episodes as a Minari offline-RL dataset.

Episodes come from a scenario suite (a bundled name or a suite ``.json`` path) or from a
results file (``.jsonl``, :func:`~handover_gym.evaluation.runner.read_results`: its episodes
are replayed from their recorded seeds and scenarios), and are played with one policy::

    handover-gym export-minari quick --policy oracle --out handover/quick-oracle-v0
    handover-gym export-minari runs/quick.jsonl --out handover/quick-replay-v0 --limit 5
    MINARI_DATASETS_PATH=data/minari python3 -c "import minari; \\
        print(minari.load_dataset('handover/quick-oracle-v0').total_episodes)"

The dataset is written under ``--datasets-path`` (default: Minari's own choice,
``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``); nothing is ever downloaded. Read it back
with ``minari.load_dataset(ID)`` (with ``MINARI_DATASETS_PATH`` set to the same folder);
``dataset.recover_environment()`` rebuilds the env (its id and keyword arguments are stored in
the dataset's env spec), and each episode's metadata holds the reset ``seed`` and
``options={"scenario": ...}`` that replay it exactly (:func:`replay_options`).

What an episode holds (``dataset.iterate_episodes()``, ``T`` steps, ``T + 1`` observations
and infos: the reset's first, as Minari stores them):

- ``observations`` ``(T + 1, 29)`` float32, ``actions`` ``(T,)`` int64 (continue, release,
  stop, retract), ``rewards`` ``(T,)`` float64, ``terminations``, ``truncations`` ``(T,)``
  bool: exactly what the env returned.
- ``infos``: the fixed-structure part of the env's ``info`` (:func:`record_info`, listed in
  :data:`INFO_FIELDS` and :data:`TRUTH_FIELDS`): the compensated wrist wrench window ``ft``
  ``(T + 1, 20, 6)`` (N, N·m) with its sample times ``ft_time`` ``(T + 1, 20)`` (s), the
  robot's command times, the peak force and overload flag, the outcome code and the scalar
  ground truth under ``infos["truth"]``. Times are seconds since reset, ``inf`` until the
  event happens.

This needs the optional packages ``minari`` and ``h5py`` (its storage); ``jax``, which
Minari's own ``DataCollector`` wrapper needs to buffer steps, is not needed: each episode is
buffered here and written with ``minari.create_dataset_from_buffers`` /
``MinariDataset.update_dataset_from_buffer``, one episode at a time.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import shutil
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from tqdm.auto import tqdm

from handover_gym.detectors import fileio
from handover_gym.envs.spaces import NARROWING, OUTCOMES, PARTNER, obstacle_hits
from handover_gym.evaluation.runner import (
    EnvCache,
    PolicySpec,
    episode_setup,
    play_steps,
    policy_env_kwargs,
    read_results,
)
from handover_gym.evaluation.suites import check_env_id, load_suite

#: Top-level ``info`` entries recorded at every step (the rest of ``info`` is left out, see
#: :func:`record_info`).
INFO_FIELDS: tuple[str, ...] = (
    "ft",
    "ft_time",
    "time",
    "peak_force",
    "sensor_overload",
    "release_time",
    "release_end_time",
    "stop_time",
    "retract_time",
    "outcome",
)
#: Scalar ground truth copied from ``info["truth"]`` (floats; times in s, ``inf`` until they
#: happen; shares are fractions of the object's weight; ``partner_grip_force`` in N).
TRUTH_SCALARS: tuple[str, ...] = (
    "first_contact_time",
    "secure_grasp_time",
    "load_share",
    "load_onset_time",
    "share_at_release",
    "partner_grip_force",
    "arm_at_rest_time",
    "travel_after_collision",
)
#: Everything recorded under ``infos["truth"]``: the scalars, the 10/50/90 % load-transfer
#: times ``(3,)`` and the fixed-size encoding of the variable-length collision lists.
TRUTH_FIELDS: tuple[str, ...] = (
    *TRUTH_SCALARS,
    "load_transfer_times",
    "first_obstacle_hit_time",
    "first_bump_time",
    "n_collisions",
)
#: Code of a running episode in ``infos["outcome"]`` (else the index in :data:`OUTCOMES`).
RUNNING = -1
#: Package versions written as the dataset's ``requirements``.
REQUIREMENT_PACKAGES = ("handover-gym", "gymnasium", "mujoco")
#: Minari's dataset id: ``(namespace/)name-vVERSION`` (its ``parse_dataset_id`` rule).
_DATASET_ID = re.compile(r"^(?:[-_\w][-_\w/]*[-_\w]+/)?[-_\w]+?-v\d+$")
#: Minari's warnings about optional metadata it would like (an author, a code link).
_METADATA_NAGS = r"`(author|author_email|code_permalink)` is set to None"


# -- the info filter ------------------------------------------------------------------------
def record_info(info: Mapping[str, Any], period_samples: int) -> dict[str, Any]:
    """The part of a hand-over ``info`` that keeps one structure at every step.

    Minari stacks each info entry over an episode, so every recorded entry must have the same
    shape and dtype at reset and at every step. Recorded: :data:`INFO_FIELDS` at the top
    level and :data:`TRUTH_FIELDS` under ``"truth"``.

    Left out, and why:

    - ``truth.collision_times`` / ``truth.collision_objects`` and ``detector.times`` /
      ``detector.probabilities``: their length changes from step to step. Collisions are
      encoded at a fixed size instead: ``first_obstacle_hit_time`` (first hit of anything but
      the partner, s), ``first_bump_time`` (first collision with the partner, s), both ``inf``
      while none happened, and ``n_collisions``. The detector's latest probabilities are in
      the observation already.
    - strings (``phase``, ``truth.partner_state``, ``truth.behaviour``): Minari reads them
      back as bytes; ``outcome`` is recorded as a code instead (:data:`RUNNING` while the
      episode runs, else its index in :data:`~handover_gym.envs.spaces.OUTCOMES`; an episode
      cut by the time limit keeps :data:`RUNNING`).
    - ``scenario``: constant over the episode, stored once per episode in its metadata
      (the reset ``options``).
    - ``ft_raw`` (the uncompensated sensor reading) and the reward terms: the compensated
      window ``ft`` is what detectors read, and the rewards are recorded; leaving them out
      keeps the dataset at about half the size.

    A reset info without samples (an env that measures nothing before the first step)
    gets NaN rows in ``ft`` and ``ft_time``, so its shape still matches a step's.

    Parameters
    ----------
    info : mapping
        A HandOver-v1 ``info`` (from ``reset`` or ``step``).
    period_samples : int
        Wrist samples per env step (the env's ``frame_skip``; 20).

    Returns
    -------
    dict
        Floats, bools, ints and float64 arrays ``ft`` ``(period_samples, 6)``, ``ft_time``
        ``(period_samples,)`` and ``truth.load_transfer_times`` ``(3,)``.

    Raises
    ------
    ValueError
        ``info`` lacks a recorded entry, or its wrench window has another shape.
    """
    truth = _check_info_keys(info)
    ft, ft_time = _ft_window(info, period_samples)
    collisions = _fixed_size_truth(truth)
    outcome = str(info["outcome"] or "")
    if outcome and outcome not in OUTCOMES:
        raise ValueError(f"info['outcome'] {outcome!r} is not one of {OUTCOMES}")
    return {
        "ft": ft,
        "ft_time": ft_time,
        "time": float(info["time"]),
        "peak_force": float(info["peak_force"]),
        "sensor_overload": bool(info["sensor_overload"]),
        "release_time": float(info["release_time"]),
        "release_end_time": float(info["release_end_time"]),
        "stop_time": float(info["stop_time"]),
        "retract_time": float(info["retract_time"]),
        "outcome": OUTCOMES.index(outcome) if outcome else RUNNING,
        "truth": {**{k: float(truth[k]) for k in TRUTH_SCALARS}, **collisions},
    }


def _check_info_keys(info: Mapping[str, Any]) -> Mapping[str, Any]:
    """``info["truth"]``, once ``info`` is found to hold every entry :func:`record_info` reads."""
    missing = [k for k in INFO_FIELDS if k not in info]
    truth = info.get("truth")
    if not isinstance(truth, Mapping):
        missing.append("truth")
    else:
        needed = (*TRUTH_SCALARS, "load_transfer_times", "collision_times", "collision_objects")
        missing += [f"truth.{k}" for k in needed if k not in truth]
    if missing:
        raise ValueError(f"info lacks {missing}: export-minari records HandOver-v1's info contract")
    assert isinstance(truth, Mapping)
    return truth


def _ft_window(info: Mapping[str, Any], period_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The step's wrench window and its times, NaN rows for a reset without samples."""
    ft = np.asarray(info["ft"], dtype=np.float64)
    ft_time = np.asarray(info["ft_time"], dtype=np.float64)
    if ft.shape == (0, 6) and ft_time.shape == (0,):
        ft = np.full((period_samples, 6), np.nan)
        ft_time = np.full(period_samples, np.nan)
    if ft.shape != (period_samples, 6) or ft_time.shape != (period_samples,):
        raise ValueError(
            f"info['ft'] has shape {ft.shape} and info['ft_time'] {ft_time.shape}; expected "
            f"({period_samples}, 6) and ({period_samples},) at every step"
        )
    return ft, ft_time


def _fixed_size_truth(truth: Mapping[str, Any]) -> dict[str, Any]:
    """The recorded ``truth`` apart from its scalars: the load-transfer times and the
    collisions at a fixed size (first obstacle hit, first bump, count)."""
    times = [float(t) for t in truth["collision_times"]]
    objects = [str(o) for o in truth["collision_objects"]]
    obstacle = obstacle_hits(times, objects)
    bump = [t for t, o in zip(times, objects, strict=True) if o == PARTNER]
    load_times = np.asarray(truth["load_transfer_times"], dtype=np.float64)
    if load_times.shape != (3,):
        raise ValueError(
            f"info['truth']['load_transfer_times'] must hold 3 times, got {load_times.shape}"
        )
    return {
        "load_transfer_times": load_times,
        "first_obstacle_hit_time": min(obstacle, default=float("inf")),
        "first_bump_time": min(bump, default=float("inf")),
        "n_collisions": len(times),
    }


def stack_infos(infos: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Stack per-step :func:`record_info` dicts into arrays (nested dicts stay nested)."""
    out: dict[str, Any] = {}
    for key, first in infos[0].items():
        if isinstance(first, Mapping):
            out[key] = stack_infos([i[key] for i in infos])
        else:
            out[key] = np.stack([np.asarray(i[key]) for i in infos])
    return out


# -- which episodes -------------------------------------------------------------------------
@dataclass(frozen=True)
class PlannedEpisode:
    """One episode to record: its reset seed and options and the env arguments to build."""

    index: int
    seed: int
    build_kwargs: dict[str, Any]
    options: dict[str, Any] | None


@dataclass(frozen=True)
class ExportPlan:
    """The env, the policy (its spec and the built object) and the episodes of an export."""

    env_id: str
    source: str
    spec: PolicySpec
    policy: Any
    episodes: tuple[PlannedEpisode, ...]


def _json_options(options: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """Reset options as plain data (the scenario as its dict), so Minari can store them."""
    if options is None:
        return None
    out = dict(options)
    scenario = out.get("scenario")
    if scenario is not None and hasattr(scenario, "to_dict"):
        out["scenario"] = scenario.to_dict()
    return out


def _policy(text: str) -> tuple[PolicySpec, Any]:
    """Parse and build a policy spec; its errors name ``--policy``."""
    try:
        spec = PolicySpec.parse(text)
        return spec, spec.build()
    except (ValueError, TypeError) as err:
        raise ValueError(f"--policy: {err}") from err


def plan_export(source: str | Path, policy: str | None = None) -> ExportPlan:
    """The episodes of a suite (name or ``.json`` path) or of a results file (``.jsonl``).

    A suite's episodes are set up as the runner plays them
    (:func:`~handover_gym.evaluation.runner.episode_setup`). A results file's episodes are
    replayed from their recorded seeds and scenarios (``options={"scenario": ...}``), with
    the env arguments of its header; ``policy`` defaults to the header's policy.

    Raises
    ------
    ValueError
        An unknown suite, an unreadable results file, no policy for a suite, or episodes that
        need different env arguments (a Minari dataset has one env spec).
    """
    text = str(source)
    if text.endswith(".jsonl"):
        if not Path(text).is_file():
            raise ValueError(f"RESULTS_OR_SUITE: results file {text!r} does not exist")
        try:
            header, records = read_results(text)
        except ValueError as err:
            raise ValueError(f"RESULTS_OR_SUITE: {err}") from err
        # the header's fields are type-checked and its episode indices are the suite's
        # (read_results); its env id must be registered already: never imported on its say-so
        try:
            env_id = check_env_id(header["env_id"], f"{text}: env_id")
        except ValueError as err:
            raise ValueError(f"RESULTS_OR_SUITE: {err}") from err
        spec_text = policy or header["policy"]["spec"]
        if not spec_text:
            raise ValueError(f"--policy: {text} names no policy; pass --policy SPEC")
        spec, built = _policy(spec_text)
        common = {**header.get("env_kwargs", {}), **policy_env_kwargs(built)}
        base = {k: v for k, v in common.items() if k not in NARROWING}
        episodes = []
        for r in sorted(records, key=lambda r: r.episode_index):
            if not r.scenario:
                raise ValueError(
                    f"RESULTS_OR_SUITE: episode {r.episode_index} of {text} has no recorded "
                    "scenario to replay"
                )
            episodes.append(
                PlannedEpisode(r.episode_index, r.seed, base, {"scenario": dict(r.scenario)})
            )
    else:
        if policy is None:
            raise ValueError("--policy: a suite needs a policy spec (e.g. --policy oracle)")
        spec, built = _policy(policy)
        try:
            suite = load_suite(text)
        except ValueError as err:
            raise ValueError(f"RESULTS_OR_SUITE: {err}") from err
        env_id = suite.env_id
        common = {**suite.env_kwargs, **policy_env_kwargs(built)}
        episodes = []
        for i, ep in enumerate(suite.episodes):
            build, options = episode_setup(env_id, {**common, **ep.env_kwargs}, ep.seed)
            episodes.append(PlannedEpisode(i, ep.seed, build, _json_options(options)))
    builds = {repr(sorted(e.build_kwargs.items())) for e in episodes}
    if len(builds) > 1:
        raise ValueError(
            f"RESULTS_OR_SUITE: {text}'s episodes build the env with different arguments "
            f"({len(builds)} sets); a Minari dataset has one env spec"
        )
    return ExportPlan(env_id, text, spec, built, tuple(episodes))


def replay_options(episode_metadata: Mapping[str, Any]) -> dict[str, Any] | None:
    """Reset ``options`` of a recorded episode from its Minari metadata, as plain data.

    Minari stores the options as HDF5 attributes and reads lists back as arrays; this turns
    them back into the lists and Python scalars the env's ``Scenario.from_dict`` takes.

    >>> replay_options({"seed": 3, "options": {"scenario": {"x": np.array([1.0, 2.0])}}})
    {'scenario': {'x': [1.0, 2.0]}}
    """
    options = episode_metadata.get("options")
    return None if options is None else _plain(options)


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


# -- recording ------------------------------------------------------------------------------
def play_episode(env: Any, policy: Any, seed: int, options: Mapping[str, Any] | None) -> dict:
    """Play one episode; return its arrays (``observations`` ... ``infos``) as Minari stores them.

    The policy gets ``reset()``, ``predict(obs, deterministic=True)`` and, if it has one
    (the oracle), ``observe_info(info)`` with the full ``info`` after every reset and step.
    """
    period = int(env.unwrapped.frame_skip)
    steps = play_steps(env, policy, seed, options)
    first = next(steps)
    observations, infos = [first.obs], [record_info(first.info, period)]
    actions: list[int] = []
    rewards: list[float] = []
    terminations: list[bool] = []
    truncations: list[bool] = []
    for obs, info, action, reward, terminated, truncated in steps:
        observations.append(obs)
        infos.append(record_info(info, period))
        actions.append(cast(int, action))  # every step after the reset has one
        rewards.append(reward)
        terminations.append(terminated)
        truncations.append(truncated)
    return {
        "observations": np.stack(observations),
        "actions": np.asarray(actions, dtype=np.int64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminations": np.asarray(terminations, dtype=bool),
        "truncations": np.asarray(truncations, dtype=bool),
        "infos": stack_infos(infos),
    }


@contextlib.contextmanager
def datasets_root(path: str | Path | None) -> Iterator[Path]:
    """Point Minari at ``path`` (``MINARI_DATASETS_PATH``) while the block runs.

    ``None`` keeps Minari's own choice (the variable if set, else ``~/.minari/datasets``).
    """
    old = os.environ.get("MINARI_DATASETS_PATH")
    if path is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(Path(path).resolve())
    try:
        from minari.storage import get_dataset_path

        yield Path(get_dataset_path())
    finally:
        if path is not None:
            if old is None:
                os.environ.pop("MINARI_DATASETS_PATH", None)
            else:
                os.environ["MINARI_DATASETS_PATH"] = old


def _import_minari() -> Any:
    try:
        import h5py  # noqa: F401  (Minari's default storage)
        import minari
    except ImportError as err:
        raise ValueError(
            f"export-minari needs the packages minari and h5py ({err.name} is missing): "
            'pip install -e ".[minari]"'
        ) from err
    return minari


def export_minari(
    source: str | Path,
    dataset_id: str,
    policy: str | None = None,
    *,
    datasets_path: str | Path | None = None,
    limit: int | None = None,
    description: str | None = None,
    author: str | None = None,
    author_email: str | None = None,
    code_permalink: str | None = None,
    progress: bool = True,
) -> Any:
    """Record the episodes of a suite or results file as the Minari dataset ``dataset_id``.

    Parameters
    ----------
    source : str or path
        A suite (bundled name or ``.json`` path) or a results file (``.jsonl``).
    dataset_id : str
        Minari id, ``(namespace/)name-vVERSION``; it must not exist yet.
    policy : str, optional
        Policy spec (``"oracle"``, ``"detector-trigger:threshold=0.6"``); required for a
        suite, defaults to a results file's own policy.
    datasets_path : path, optional
        Folder of Minari datasets (sets ``MINARI_DATASETS_PATH`` while writing); default
        Minari's own.
    limit : int, optional
        Record only the first ``limit`` episodes.
    description, author, author_email, code_permalink : str, optional
        Dataset metadata (a description naming the source, policy and info layout is made
        when none is given).
    progress : bool
        Show a tqdm progress bar (on stderr).

    Returns
    -------
    minari.MinariDataset

    Raises
    ------
    ValueError
        Bad id, an existing dataset, a bad source or policy, minari/h5py missing. A dataset
        left half-written by an error is removed.
    """
    minari = _import_minari()
    _check_export_arguments(dataset_id, limit)
    plan = plan_export(source, policy)
    episodes = plan.episodes[:limit] if limit is not None else plan.episodes
    if not episodes:
        raise ValueError(f"RESULTS_OR_SUITE: {plan.source} holds no episodes")
    requirements = _requirements()
    if description is None:
        description = _default_description(plan, len(episodes))
    envs = EnvCache(plan.env_id)
    with datasets_root(datasets_path) as root:
        target = root / dataset_id
        if target.exists():
            raise ValueError(f"--out: dataset {dataset_id!r} already exists in {root}")
        env = envs.get(episodes[0].build_kwargs)
        try:
            dataset = _new_dataset(
                minari,
                dataset_id,
                env,
                plan,
                author=author,
                author_email=author_email,
                code_permalink=code_permalink,
                description=description,
                requirements=requirements,
            )
            _record_episodes(dataset, dataset_id, env, plan, episodes, progress)
        except BaseException:
            shutil.rmtree(target, ignore_errors=True)
            raise
        finally:
            envs.close()
    return dataset


def _check_export_arguments(dataset_id: Any, limit: Any) -> None:
    """A Minari dataset id and a positive ``limit`` (or None)."""
    if not isinstance(dataset_id, str) or not _DATASET_ID.fullmatch(dataset_id):
        raise ValueError(
            f"--out: {dataset_id!r} is not a Minari dataset id: (namespace/)name-vVERSION, "
            "e.g. handover/quick-oracle-v0"
        )
    if limit is not None and (isinstance(limit, bool) or limit < 1):
        raise ValueError(f"--limit must be a positive int, got {limit!r}")


def _requirements() -> list[str]:
    """The dataset's ``requirements``: ``name==version`` of each installed
    :data:`REQUIREMENT_PACKAGES`."""
    versions = fileio.package_versions(REQUIREMENT_PACKAGES)
    return [f"{k}=={v}" for k, v in versions.items() if v is not None]


def _new_dataset(minari: Any, dataset_id: str, env: Any, plan: ExportPlan, **metadata: Any) -> Any:
    """An empty Minari dataset of ``env`` played by the plan's policy, with ``metadata``
    (author, description, requirements ...; Minari's nags about missing ones silenced)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_METADATA_NAGS, category=UserWarning)
        return minari.create_dataset_from_buffers(
            dataset_id,
            [],
            env=env,
            eval_env=env.spec,
            algorithm_name=str(plan.spec),
            **metadata,
        )


def _default_description(plan: ExportPlan, n_episodes: int) -> str:
    """The dataset's description when none is given: source, policy and the info layout."""
    return (
        f"{n_episodes} episodes of {plan.source} on {plan.env_id} played by policy "
        f"{plan.spec}; infos: {', '.join(INFO_FIELDS)} (outcome: {RUNNING} while "
        f"running, else the index in {list(OUTCOMES)}) and truth: "
        f"{', '.join(TRUTH_FIELDS)}; written by handover_gym.evaluation.minari_export"
    )


def _record_episodes(
    dataset: Any,
    dataset_id: str,
    env: Any,
    plan: ExportPlan,
    episodes: Sequence[PlannedEpisode],
    progress: bool,
) -> None:
    """Play each planned episode with the plan's policy and add it to ``dataset``."""
    from minari.data_collector import EpisodeBuffer

    bar = tqdm(
        episodes,
        desc=f"{dataset_id} | {plan.spec.label}",
        unit="ep",
        disable=not progress,
        dynamic_ncols=True,
    )
    with bar:
        for number, ep in enumerate(bar):
            data = play_episode(env, plan.policy, ep.seed, ep.options)
            buffer = EpisodeBuffer(id=number, seed=ep.seed, options=ep.options, **data)
            dataset.update_dataset_from_buffer([buffer])


# -- command line ---------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym export-minari",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("source", metavar="RESULTS_OR_SUITE", help="suite name/.json or results .jsonl")
    p.add_argument("--policy", default=None, help="policy spec (default: a results file's own)")
    p.add_argument("--out", required=True, metavar="ID", help="Minari dataset id (name-vN)")
    p.add_argument("--datasets-path", type=Path, default=None, help="folder of Minari datasets")
    p.add_argument("--limit", type=int, default=None, help="record only the first N episodes")
    p.add_argument("--description", default=None)
    p.add_argument("--author", default=None)
    p.add_argument("--author-email", default=None)
    p.add_argument("--code-permalink", default=None)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str]) -> int:
    """Entry point of ``handover-gym export-minari``."""
    args = _parser().parse_args(argv)
    dataset = export_minari(
        args.source,
        args.out,
        args.policy,
        datasets_path=args.datasets_path,
        limit=args.limit,
        description=args.description,
        author=args.author,
        author_email=args.author_email,
        code_permalink=args.code_permalink,
        progress=not args.no_progress,
    )
    with datasets_root(args.datasets_path) as root:
        print(
            f"wrote {dataset.total_episodes} episodes, {dataset.total_steps} steps as "
            f"{args.out} in {root} (minari.load_dataset({args.out!r}) with "
            f"MINARI_DATASETS_PATH={root})"
        )
    return 0


__all__ = [
    "INFO_FIELDS",
    "TRUTH_FIELDS",
    "export_minari",
    "main",
    "plan_export",
    "play_episode",
    "record_info",
    "replay_options",
]
