"""Run policies on scenario suites and write one JSON Lines results file per run.

One function, :func:`run_episode`, scores scripted and learned policies alike: it only calls
``policy.reset()``, ``policy.predict(obs, deterministic=True)`` and, for the oracle alone,
``policy.observe_info(info)``.

:func:`run_suite` plays every episode of a suite with one policy and writes a results file:

- line 1, the header: ``{"type": "header", "suite": ..., "suite_version": ...,
  "suite_digest": ..., "policy": {...}, "env_id": ..., "env_kwargs": ...,
  "env_code_digest": ..., "model_digests": ..., "versions": ...}``;
- then one ``{"type": "episode", ...}`` line per episode (:class:`EpisodeResult` fields), in
  the order they finish, flushed as each one is written.

Running again on an existing file resumes it: the header must match (same suite name,
version and digest, same policy spec, env arguments, env-code and model digests; a file
written before the env-code digest had its name carries the digest's first 16 hex digits as
``env_digest`` and resumes only if they are the current digest's; otherwise
:class:`ResultsMismatch`
is raised and the file is left untouched), a torn last line from a killed run is dropped,
and only the episodes not yet in the file are played, so none is lost or repeated.
``workers > 1`` plays episodes in that many ``spawn``-ed processes, each building its own env
and policy; only the parent writes the file.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import multiprocessing as mp
import os
import re
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from tqdm.auto import tqdm

from handover_gym.detectors import fileio, model_io
from handover_gym.envs import HANDOVER_ENVS
from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.provenance import code_digest_for
from handover_gym.envs.scenario import draw_scenario
from handover_gym.envs.spaces import NARROWING, OUTCOMES
from handover_gym.evaluation.metrics import (
    EpisodeResult,
    compact_decisions,
)
from handover_gym.evaluation.suites import Suite

RESULTS_FORMAT = "handover-gym/results"
RESULTS_FORMAT_VERSION = 1
#: Largest results file read (bytes; the v0 test files hold about 2.5 kB an episode).
MAX_RESULTS_BYTES = 1 << 30


class ResultsMismatch(ValueError):
    """An existing results file belongs to another suite version, policy or env set-up."""


class ResultsLocked(ValueError):
    """Another runner is writing the results file."""


@contextlib.contextmanager
def results_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (through ``<path>.lock``) while a runner writes it.

    The lock is an ``fcntl.flock`` on a side file, so it is released when the process dies
    (a killed run can be resumed at once); a second runner gets :class:`ResultsLocked`.
    """
    lock_path = path.with_name(path.name + ".lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with lock_path.open("a+") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as err:
            raise ResultsLocked(
                f"{path} is being written by another runner (lock {lock_path}); wait for it "
                "to finish or pass another output folder"
            ) from err
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


# -- policies -------------------------------------------------------------------------------
@dataclass(frozen=True)
class PolicySpec:
    """A policy by registry name and keyword arguments; picklable, so workers rebuild it."""

    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def parse(cls, spec: str) -> PolicySpec:
        """From ``"name:key=value,..."`` (see :func:`handover_gym.policies.parse_policy_spec`)."""
        from handover_gym.policies import parse_policy_spec

        name, kwargs = parse_policy_spec(spec)
        return cls(name, kwargs)

    def __str__(self) -> str:
        if not self.kwargs:
            return self.name
        args = ",".join(f"{k}={json.dumps(v)}" for k, v in sorted(self.kwargs.items()))
        return f"{self.name}:{args}"

    @property
    def label(self) -> str:
        """A file-name-safe label (``detector-trigger_threshold=0.6``)."""
        if not self.kwargs:
            return self.name
        args = "_".join(f"{k}={v}" for k, v in sorted(self.kwargs.items()))
        return re.sub(r"[^A-Za-z0-9_.=+-]+", "-", f"{self.name}_{args}")

    def build(self) -> Any:
        """Instantiate the policy (:func:`handover_gym.policies.make_policy`)."""
        from handover_gym.policies import make_policy

        return make_policy(self.name, **self.kwargs)


def policy_env_kwargs(policy: Any) -> dict[str, Any]:
    """Env keyword arguments a policy needs (its detector); ``{}`` if it does not say."""
    getter = getattr(policy, "env_kwargs", None)
    return dict(getter()) if callable(getter) else {}


def policy_params(policy: Any) -> dict[str, Any]:
    """A policy's parameters for the results header."""
    getter = getattr(policy, "params", None)
    return dict(getter()) if callable(getter) else {}


# -- envs -----------------------------------------------------------------------------------
def make_env(env_id: str, env_kwargs: Mapping[str, Any]) -> Any:
    """``gym.make`` with JSON lists turned into the tuples the narrowing arguments take.

    A detector given by name or path is loaded by the env itself, which owns its streaming
    state (two envs never share a detector's buffers).
    """
    kwargs: dict[str, Any] = {
        k: tuple(v) if k in NARROWING and isinstance(v, list) else v for k, v in env_kwargs.items()
    }
    return gym.make(env_id, disable_env_checker=True, **kwargs)


class EnvCache:
    """Keeps the last env and rebuilds it only when the keyword arguments change."""

    def __init__(self, env_id: str) -> None:
        self.env_id = env_id
        self._key: str | None = None
        self._env: Any = None

    def get(self, env_kwargs: Mapping[str, Any]) -> Any:
        """The env for ``env_kwargs``."""
        key = json.dumps(env_kwargs, sort_keys=True, default=repr)
        if key != self._key:
            self.close()
            self._env, self._key = make_env(self.env_id, env_kwargs), key
        return self._env

    def close(self) -> None:
        """Close the cached env."""
        if self._env is not None:
            self._env.close()
        self._env, self._key = None, None


# -- one episode ----------------------------------------------------------------------------
@dataclass
class Trace:
    """Per-sample record of an episode, for the Fig. 15 view (:func:`run_episode` fills it)."""

    ft_time: list[np.ndarray] = field(default_factory=list)
    ft: list[np.ndarray] = field(default_factory=list)
    step_time: list[float] = field(default_factory=list)
    action: list[Any] = field(default_factory=list)  # an int, or [arm, grip level]
    detector_times: list[float] = field(default_factory=list)
    detector_probabilities: list[list[float]] = field(default_factory=list)
    truth: dict[str, Any] = field(default_factory=dict)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Sample times (s) and compensated wrenches ``(n, 6)`` of the whole episode."""
        if not self.ft:
            return np.zeros(0), np.zeros((0, 6))
        return np.concatenate(self.ft_time), np.concatenate(self.ft)


def _scenario_dict(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if hasattr(value, "to_dict"):
        return dict(value.to_dict())
    return dict(value)


def final_outcome(env: Any, info: Mapping[str, Any], truncated: bool) -> str:
    """The outcome of an episode that just ended, as the env's judge decided it.

    An episode the env terminated carries ``info["outcome"]``; one cut by the time limit
    gets the judge's verdict for a cut (``env.unwrapped.outcome_at_time_limit()``).

    Raises
    ------
    ValueError
        The env ended an episode without an outcome, or reported an unknown one.
    """
    outcome = info.get("outcome") or None  # HandOver-v1 reports "" while running
    if outcome is None and truncated:
        verdict = getattr(env.unwrapped, "outcome_at_time_limit", None)
        outcome = verdict() if callable(verdict) else None
    if outcome is None:
        name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
        raise ValueError(f"{name}: the episode ended without an outcome")
    if outcome not in OUTCOMES:
        raise ValueError(f"env reported unknown outcome {outcome!r}")
    return str(outcome)


class Step(NamedTuple):
    """One step of :func:`play_steps` (the reset is the first, with ``action`` None)."""

    obs: Any
    info: dict[str, Any]
    action: Any
    reward: float
    terminated: bool
    truncated: bool


def play_steps(
    env: Any, policy: Any, seed: int, options: Mapping[str, Any] | None = None
) -> Iterator[Step]:
    """Play one episode of ``env`` with ``policy`` from ``reset(seed=seed)``, step by step.

    The one loop every episode player uses (the runner, the Minari export, the physics
    report): the policy gets ``reset()``, ``predict(obs, deterministic=True)`` and, if it has
    one (the oracle), ``observe_info(info)`` with every ``info``. Yields the reset first, then
    every step until the episode terminates or is truncated.
    """
    obs, info = env.reset(seed=int(seed), options=dict(options) if options else None)
    reset_policy = getattr(policy, "reset", None)
    if callable(reset_policy):
        reset_policy()
    observe: Callable[[Mapping[str, Any]], None] | None = getattr(policy, "observe_info", None)
    if observe is not None:
        observe(info)
    yield Step(obs, info, None, 0.0, False, False)
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        action = _env_action(action)
        obs, reward, terminated, truncated, info = env.step(action)
        if observe is not None:
            observe(info)
        yield Step(obs, info, action, float(reward), bool(terminated), bool(truncated))
        if terminated or truncated:
            return


def _env_action(action: Any) -> Any:
    """A policy's action as the env takes it: an int for a ``Discrete`` action (SB3 returns
    arrays of one), int64 values for a grip-commanding version's ``[arm, grip level]``."""
    arr = np.asarray(action)
    if arr.size == 1:
        return int(arr.reshape(-1)[0])
    return arr.reshape(-1).astype(np.int64)


def run_episode(
    env: Any,
    policy: Any,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    episode_index: int = 0,
    policy_label: str = "",
    options: Mapping[str, Any] | None = None,
    trace: Trace | None = None,
) -> EpisodeResult:
    """Play one episode of ``env`` with ``policy`` from ``reset(seed=seed)`` and score it.

    Parameters
    ----------
    env : gymnasium.Env
        A hand-over env (any env with HandOver-v0's ``info`` contract). Measurements an env
        reports beyond it (HandOver-v1: ``release_end_time``, ``sensor_overload`` and the
        load-transfer truth) are kept; those it does not report stay ``None``, and NaN
        ("has not happened") is stored as ``None``.
    policy : object
        Anything with SB3's ``predict`` and a ``reset()``; if it has ``observe_info`` (the
        oracle) it gets every ``info``.
    seed : int
        Reset seed.
    env_kwargs : mapping, optional
        The arguments ``env`` was built with; not used to play, kept for the caller's
        records (the runner writes them in the results header).
    episode_index : int
        Index of the episode in its suite.
    policy_label : str
        Stored in the result.
    options : mapping, optional
        ``reset`` options (``{"scenario": ...}`` replays a scenario).
    trace : Trace, optional
        Filled with every force sample, action and decision (for plots).

    Returns
    -------
    EpisodeResult
    """
    del env_kwargs  # recorded by the caller
    start = time.perf_counter()
    steps = play_steps(env, policy, seed, options)
    reset_info = next(steps).info
    scenario = _scenario_dict(reset_info.get("scenario"))
    played = _play_out(steps, reset_info, trace)
    info = played.info
    truth = dict(info["truth"])
    outcome = final_outcome(env, info, played.truncated)
    times_c, probs_c = compact_decisions(played.detector_times, played.detector_probabilities)
    if trace is not None:
        trace.detector_times = list(times_c)
        trace.detector_probabilities = [list(p) for p in probs_c]
        trace.truth = truth
    return EpisodeResult.from_truth(
        truth,
        episode_index=int(episode_index),
        seed=int(seed),
        scenario=scenario,
        outcome=outcome,
        policy=policy_label,
        release_time=info["release_time"],
        stop_time=info["stop_time"],
        retract_time=info["retract_time"],
        detector_times=times_c,
        detector_probabilities=probs_c,
        length=played.length,
        duration=float(info["time"]),
        total_reward=round(played.total_reward, 6),
        wall_time=round(time.perf_counter() - start, 6),
        sensor_overload=played.overload,
    )


class _Played(NamedTuple):
    """What the steps after the reset add up to: the last step's ``info``, whether it was
    truncated, the step count, the summed reward, any sensor overload and every detector
    decision (times and probabilities, uncompacted)."""

    info: Mapping[str, Any]
    truncated: bool
    length: int
    total_reward: float
    overload: bool
    detector_times: list[float]
    detector_probabilities: list[Any]


def _play_out(steps: Iterator[Step], info: Mapping[str, Any], trace: Trace | None) -> _Played:
    """Play ``steps`` (after the reset's, whose ``info`` is given) to the end, adding up what
    the record keeps and filling ``trace`` with every step's time, action and force samples."""
    det_times: list[float] = []
    det_probs: list[Any] = []
    total_reward, length, overload, truncated = 0.0, 0, False, False
    for step in steps:
        info, truncated = step.info, step.truncated
        length += 1
        total_reward += step.reward
        overload = overload or bool(info["sensor_overload"])
        detector = info["detector"]
        det_times.extend(detector["times"])
        det_probs.extend(detector["probabilities"])
        if trace is not None:
            trace.step_time.append(float(info["time"]))
            trace.action.append(step.action)  # every step after the reset has one
            trace.ft.append(np.asarray(info["ft"], dtype=float))
            trace.ft_time.append(np.asarray(info["ft_time"], dtype=float))
    return _Played(info, truncated, length, total_reward, overload, det_times, det_probs)


# -- results files --------------------------------------------------------------------------
#: Packages whose versions a results header records.
RESULT_PACKAGES = (
    "handover-gym",
    "gymnasium",
    "mujoco",
    "numpy",
    "scikit-learn",
    "stable-baselines3",
    "torch",
)


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages a result depends on."""
    return fileio.package_versions(RESULT_PACKAGES)


def suite_env_code_digest(env_id: str) -> str | None:
    """The env-code digest (:func:`~handover_gym.envs.provenance.code_digest_for`, 64 hex
    digits: HandOver's or Receive's) for handover-gym envs, None for others."""
    if not env_id.startswith("handover_gym/"):
        return None
    return code_digest_for(env_id)


#: The header key of the env-code digest in results files written before it was named
#: ``env_code_digest``: the same digest's first 16 hex digits.
LEGACY_ENV_DIGEST_KEY = "env_digest"


def header_env_code_digest(header: Mapping[str, Any]) -> str | None:
    """A results header's env-code digest: ``env_code_digest``, or the 16-digit prefix an older
    file carries under ``env_digest``."""
    if "env_code_digest" in header:
        return header["env_code_digest"]
    return header.get(LEGACY_ENV_DIGEST_KEY)


def make_header(suite: Suite, spec: PolicySpec, policy: Any) -> dict[str, Any]:
    """The header line of a results file.

    A learned policy's ``params`` carry its path for the reader, but a run resumes a file
    by the model's digests (:func:`policy_key`), so an editable and an installed package
    resume each other's files.
    """
    return {
        "type": "header",
        "format": RESULTS_FORMAT,
        "format_version": RESULTS_FORMAT_VERSION,
        "suite": suite.name,
        "suite_version": suite.version,
        "suite_digest": suite.digest,
        "n_episodes": len(suite),
        "policy": {"spec": str(spec), "name": spec.name, "params": policy_params(policy)},
        "env_id": suite.env_id,
        "env_kwargs": {**suite.env_kwargs, **policy_env_kwargs(policy)},
        "env_code_digest": suite_env_code_digest(suite.env_id),
        "model_digests": model_digests({**suite.env_kwargs, **policy_env_kwargs(policy)}),
        "versions": package_versions(),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def model_digests(env_kwargs: Mapping[str, Any]) -> dict[str, str]:
    """SHA-256 of every model file a run's env loads (its detector, by name or path), so a
    results file never mixes two versions of a model behind one name (the learned policy's
    own file digests are in its ``params``)."""
    detector = env_kwargs.get("detector")
    if not isinstance(detector, str | os.PathLike):
        return {}
    files = [f for f in model_io.model_files(detector) if f.is_file()]
    return {"detector": fileio.code_digest(files)} if files else {}


#: Header fields that must agree for a run to resume an existing file.
_RESUME_KEYS = (
    "format",
    "suite",
    "suite_version",
    "suite_digest",
    "env_id",
    "env_kwargs",
    "env_code_digest",
    "model_digests",
)


#: Header fields and the types they must have (``None`` allowed where listed).
_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "format_version": (int,),
    "suite": (str,),
    "suite_version": (int,),
    "suite_digest": (str,),
    "n_episodes": (int,),
    "policy": (dict,),
    "env_id": (str,),
    "env_kwargs": (dict,),
    "env_code_digest": (str, type(None)),
}
#: Optional header fields (files written before them lack them) and their types.
_OPTIONAL_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "model_digests": (dict,),
    "versions": (dict,),
    "created": (str,),
}
#: Most episodes a results header may declare (the largest bundled suite has 432).
MAX_RESULTS_EPISODES = 10_000_000


def check_header(header: dict[str, Any], path: Path) -> None:
    """Every field of a results header present with its type, or ``ValueError`` naming the
    file and the field (a string for the policy record, or no ``env_id``, once ended in an
    ``AttributeError`` or ``KeyError`` on resume and in ``export-minari``)."""
    fields = {**_HEADER_TYPES, **{k: t for k, t in _OPTIONAL_HEADER_TYPES.items() if k in header}}
    if "env_code_digest" not in header and LEGACY_ENV_DIGEST_KEY in header:
        fields[LEGACY_ENV_DIGEST_KEY] = fields.pop("env_code_digest")
    for key, types in fields.items():
        if key not in header:
            raise ValueError(f"{path}: results header lacks {key!r}")
        value = header[key]
        if isinstance(value, bool) or not isinstance(value, types):
            names = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            raise ValueError(f"{path}: results header {key!r} must be {names}, got {value!r}")
    if header["format_version"] != RESULTS_FORMAT_VERSION:
        raise ValueError(
            f"{path}: results format_version {header['format_version']!r} is not supported "
            f"(this version reads {RESULTS_FORMAT_VERSION})"
        )
    for key in ("suite_version", "n_episodes"):
        if not 0 <= header[key] <= MAX_RESULTS_EPISODES:
            raise ValueError(f"{path}: results header {key!r} is out of range: {header[key]!r}")
    if not header["env_id"]:
        raise ValueError(f"{path}: results header 'env_id' is empty")
    policy = header["policy"]
    for key, types in (("spec", (str,)), ("name", (str,)), ("params", (dict,))):
        if not isinstance(policy.get(key), types):
            raise ValueError(
                f"{path}: results header policy[{key!r}] must be "
                f"{types[0].__name__}, got {policy.get(key)!r}"
            )
    digests = header.get("model_digests", {})
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in digests.items()):
        raise ValueError(f"{path}: results header 'model_digests' must map names to digests")


def policy_key(record: Mapping[str, Any]) -> tuple[str, Any]:
    """What identifies a results header's policy for resuming: its spec and parameters,
    without the model's path when the parameters carry the model's digest (``sha256``)."""
    spec, params = str(record.get("spec")), record.get("params")
    if not (isinstance(params, dict) and isinstance(params.get("sha256"), str)):
        return spec, params
    params = {k: v for k, v in params.items() if k != "path"}
    try:
        parsed = PolicySpec.parse(spec)
    except ValueError:
        return spec, params
    kwargs = {k: v for k, v in parsed.kwargs.items() if k != "path"}
    return str(PolicySpec(parsed.name, kwargs)), params


def read_results(path: str | Path) -> tuple[dict[str, Any], list[EpisodeResult]]:
    """Read a results file: its header and its episodes (a torn last line is ignored).

    Raises
    ------
    ValueError
        Not a results file, a header field missing or of the wrong type, a corrupt line
        other than the last, or an episode index outside the header's ``n_episodes`` or
        repeated.
    """
    file = Path(path)
    header, records, _ = _read(file)
    _check_episodes(file, records, header["n_episodes"])
    return header, records


def _read(path: Path) -> tuple[dict[str, Any], list[EpisodeResult], int]:
    """Header, episodes and the byte length of the file's complete lines.

    Only a regular file of at most :data:`MAX_RESULTS_BYTES` is read (a FIFO would hang);
    every problem is a ``ValueError`` naming the file (and the line)."""
    data = fileio.read_regular_file(path, MAX_RESULTS_BYTES, "results file")
    lines = data.split(b"\n")
    # Everything after the last newline is a torn line from a killed writer.
    complete = len(data) - len(lines[-1])
    lines = lines[:-1]
    if not lines:
        raise ValueError(f"{path}: empty results file (no header)")
    try:
        header = json.loads(lines[0])
    except (ValueError, RecursionError) as err:  # JSONDecodeError, UnicodeDecodeError
        raise ValueError(f"{path}: first line is not a JSON header ({err})") from err
    if not isinstance(header, dict) or header.get("type") != "header":
        raise ValueError(f"{path}: not a handover-gym results file (no header line)")
    if header.get("format") != RESULTS_FORMAT:
        raise ValueError(f"{path}: format {header.get('format')!r} is not {RESULTS_FORMAT!r}")
    check_header(header, path)
    records = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (ValueError, RecursionError) as err:  # JSONDecodeError, UnicodeDecodeError
            raise ValueError(f"{path}:{number}: corrupt line ({err})") from err
        if not isinstance(row, dict) or row.pop("type", None) != "episode":
            raise ValueError(f"{path}:{number}: not an episode line")
        try:
            record = EpisodeResult.from_dict(row)
        except (TypeError, ValueError, KeyError, AttributeError, OverflowError) as err:
            raise ValueError(f"{path}:{number}: invalid episode ({err})") from err
        index = record.episode_index
        if isinstance(index, bool) or not isinstance(index, int):
            raise ValueError(f"{path}:{number}: episode_index must be an integer, got {index!r}")
        records.append(record)
    return header, records, complete


def _check_episodes(path: Path, records: Sequence[EpisodeResult], n_episodes: int) -> None:
    """Every episode index in range and present once (a file written twice is refused)."""
    seen: set[int] = set()
    for r in records:
        if not 0 <= r.episode_index < n_episodes:
            raise ValueError(
                f"{path}: episode index {r.episode_index} is not in the suite (0..{n_episodes - 1})"
            )
        if r.episode_index in seen:
            raise ValueError(f"{path}: episode {r.episode_index} appears twice")
        seen.add(r.episode_index)


def _check_legacy_env_digest(path: Path, header: dict[str, Any], new: dict[str, Any]) -> None:
    """A header with the old 16-digit ``env_digest`` resumes only if it is the current
    digest's prefix (None for other envs on both sides)."""
    old, ours = header[LEGACY_ENV_DIGEST_KEY], new["env_code_digest"]
    if old is None and ours is None:
        return
    if old is None or ours is None or ours[:16] != old:
        raise ResultsMismatch(
            f"{path} was written with the env-code digest {old!r} (the old 16-digit "
            f"'env_digest' header key), which is not the current env code's digest "
            f"{ours!r}: its episodes were played by other env code. The file was not "
            "modified; pass another output folder or delete it to start over."
        )


def _check_resume(path: Path, header: dict[str, Any], new: dict[str, Any]) -> None:
    keys = list(_RESUME_KEYS)
    if "env_code_digest" not in header and LEGACY_ENV_DIGEST_KEY in header:
        _check_legacy_env_digest(path, header, new)
        keys.remove("env_code_digest")
    for key in keys:
        if header.get(key) != new.get(key):
            raise ResultsMismatch(
                f"{path} holds results of suite {header.get('suite')!r} version "
                f"{header.get('suite_version')} (digest {header.get('suite_digest')}), "
                f"env {header.get('env_id')} {header.get('env_kwargs')}; this run is suite "
                f"{new['suite']!r} version {new['suite_version']} (digest "
                f"{new['suite_digest']}), env {new['env_id']} {new['env_kwargs']}: "
                f"{key!r} differs ({header.get(key)!r} != {new.get(key)!r}). The file was "
                "not modified; pass another output folder or delete it to start over."
            )
    old_policy = header.get("policy", {})
    (old_spec, old_params), (new_spec, new_params) = (
        policy_key(old_policy),
        policy_key(new["policy"]),
    )
    if old_spec != new_spec:
        raise ResultsMismatch(
            f"{path} holds results of policy {old_policy.get('spec')!r}, not "
            f"{new['policy']['spec']!r}. The file was not modified."
        )
    if old_params != new_params:
        raise ResultsMismatch(
            f"{path} holds results of policy {old_policy.get('spec')!r} with parameters "
            f"{old_policy.get('params')}, now {new['policy']['params']} (changed defaults or "
            "a retrained model). The file was not modified; pass another output folder or "
            "delete it to start over."
        )


def check_results_file(path: str | Path, suite: Suite, policy: PolicySpec | str) -> int:
    """Check that ``path`` (if it exists) can be resumed by this run; return its episode count.

    Raises
    ------
    ResultsMismatch
        Another suite version, policy or env set-up.
    ValueError
        Not a results file, or episodes outside the suite or repeated.
    """
    spec = PolicySpec.parse(policy) if isinstance(policy, str) else policy
    file = Path(path)
    if not file.exists() or file.stat().st_size == 0:
        return 0
    header, records, _ = _read(file)
    _check_resume(file, header, make_header(suite, spec, spec.build()))
    _check_episodes(file, records, len(suite))
    return len(records)


# -- workers --------------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(spec: PolicySpec, env_id: str, label: str, single_thread: bool = True) -> None:
    if single_thread:  # one worker per core: no torch thread pool per worker
        try:
            import torch

            torch.set_num_threads(1)
        except ImportError:  # pragma: no cover - torch is a dependency
            pass
    _WORKER["policy"] = spec.build()
    _WORKER["envs"] = EnvCache(env_id)
    _WORKER["label"] = label


#: Arguments of a hand-over env that shape its scenario distribution besides the narrowing.
_DISTRIBUTION_KWARGS = ("obstacle_probability", "noise_scale")


def episode_setup(
    env_id: str, env_kwargs: Mapping[str, Any], seed: int
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Env arguments to build with and ``reset`` options for one suite episode.

    For the hand-over envs (:data:`handover_gym.envs.HANDOVER_ENVS`) the narrowing arguments
    are taken out of the env's arguments and the scenario ``reset(seed=seed)`` would play is
    drawn here with the env's own :func:`~handover_gym.envs.scenario.draw_scenario` and passed
    as ``options={"scenario": ...}`` (the env is then built once per worker instead of once
    per episode; a test checks both routes give the same scenario). Other envs get the
    narrowing arguments at construction and no options.
    """
    if env_id not in HANDOVER_ENVS:
        return dict(env_kwargs), None
    narrowing = {k: v for k, v in env_kwargs.items() if k in NARROWING}
    base = {k: v for k, v in env_kwargs.items() if k not in NARROWING}
    dist_kwargs = {k: base[k] for k in _DISTRIBUTION_KWARGS if k in base}
    spec = gym.spec(env_id)
    entry = spec.entry_point
    env_class = load_env_creator(entry) if isinstance(entry, str) else entry
    if not (isinstance(env_class, type) and issubclass(env_class, HandOverEnv)):
        raise ValueError(f"{env_id}: entry point {entry!r} is not a hand-over env class")
    version = base.get("version", spec.kwargs.get("version", "v1"))
    dist = env_class.scenario_distribution(version=version, **narrowing, **dist_kwargs)
    return base, {"scenario": draw_scenario(int(seed), dist)}


#: One episode to play: suite index, seed, env keyword arguments, the episode's own ``reset``
#: options (None: the seed's scenario).
Task = tuple[int, int, dict[str, Any], dict[str, Any] | None]


def _work(task: Task) -> dict[str, Any]:
    index, seed, env_kwargs, episode_options = task
    cache: EnvCache = _WORKER["envs"]
    build_kwargs, options = episode_setup(cache.env_id, env_kwargs, seed)
    if episode_options:  # the suite's scenario replaces the one the seed draws
        options = {**(options or {}), **episode_options}
    result = run_episode(
        cache.get(build_kwargs),
        _WORKER["policy"],
        seed,
        env_kwargs,
        episode_index=index,
        policy_label=_WORKER["label"],
        options=options,
    )
    return result.to_dict()


def _play_serial(
    tasks: list[Task], spec: PolicySpec, env_id: str, label: str
) -> Iterator[dict[str, Any]]:
    _init_worker(spec, env_id, label, single_thread=False)
    try:
        for task in tasks:
            yield _work(task)
    finally:
        _WORKER["envs"].close()


def _play_parallel(
    tasks: list[Task],
    spec: PolicySpec,
    env_id: str,
    label: str,
    workers: int,
) -> Iterator[dict[str, Any]]:
    ctx = mp.get_context("spawn")
    pool = ctx.Pool(workers, initializer=_init_worker, initargs=(spec, env_id, label))
    try:
        yield from pool.imap_unordered(_work, tasks, chunksize=1)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()


#: How to get Ray when the Ray backend is asked for without it.
RAY_INSTALL_HINT = 'pip install -e ".[ray]" (or pip install "handover-gym[ray]")'

#: Execution backends of :func:`run_suite`.
BACKENDS = ("process", "ray")


def import_ray() -> Any:
    """The ``ray`` module, or an ``ImportError`` that says how to install it."""
    try:
        import ray
    except ImportError as err:
        raise ImportError(
            f"backend 'ray' needs Ray, which is not installed ({err}); install it with "
            f"{RAY_INSTALL_HINT}"
        ) from err
    return ray


def _ray_work(run_id: str, spec: PolicySpec, env_id: str, label: str, task: Task) -> dict[str, Any]:
    """One episode as a Ray task: the worker process builds the policy and env cache once per
    run (keyed by ``run_id``, as :func:`_init_worker` does once per pool process) and reuses
    them for the run's later tasks it executes."""
    if _WORKER.get("run_id") != run_id:
        old = _WORKER.get("envs")
        if old is not None:
            old.close()
        _WORKER.clear()
        _init_worker(spec, env_id, label)
        _WORKER["run_id"] = run_id
    return _work(task)


def _start_ray(ray: Any, workers: int, address: str | None) -> bool:
    """Connect to Ray unless already connected; return whether this call connected.

    With no ``address`` a local Ray with ``workers`` CPUs is started, without the dashboard,
    without usage-stats reporting (``RAY_USAGE_STATS_ENABLED=0`` unless set) and without
    forwarding worker logs, so nothing reaches the network. With an ``address`` (``"auto"``,
    ``"ray://host:10001"``, ``"host:6379"``) an existing cluster is joined; its nodes need
    handover-gym installed.
    """
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address is None:
        ray.init(
            num_cpus=workers,
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
        )
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    return True


def _play_ray(
    tasks: list[Task],
    spec: PolicySpec,
    env_id: str,
    label: str,
    workers: int,
    address: str | None,
) -> Iterator[dict[str, Any]]:
    """Play ``tasks`` as Ray tasks; yield results as they finish.

    At most ``2 * workers`` tasks are submitted at a time, so a worker finds its next task
    queued instead of waiting for the parent (measured here: 1.3x -> 1.45x serial with 2
    workers); a local Ray started here has ``workers`` CPUs, so ``workers`` run at once.

    Ray is started on demand (see :func:`_start_ray`) and left running for the rest of the
    process, so later runs (the benchmark's other policies) do not pay its start-up again; a
    Ray the caller already started is used as it is. Each task takes one CPU; on stop
    (error, interrupt, ``close``) the unfinished tasks are cancelled.
    """
    ray = import_ray()
    _start_ray(ray, workers, address)
    remote = ray.remote(num_cpus=1, max_retries=0)(_ray_work)
    run_id = os.urandom(8).hex()
    pending = iter(tasks)
    running: list[Any] = []
    try:
        for task in pending:
            running.append(remote.remote(run_id, spec, env_id, label, task))
            if len(running) >= 2 * workers:
                break
        while running:
            ready, running = ray.wait(running, num_returns=1)
            row = ray.get(ready[0])
            following = next(pending, None)
            if following is not None:
                running.append(remote.remote(run_id, spec, env_id, label, following))
            yield row
    finally:
        for ref in running:
            ray.cancel(ref, force=True)


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run_suite` did."""

    path: Path
    n_total: int
    n_resumed: int
    n_played: int
    wall_time: float

    @property
    def episodes_per_second(self) -> float:
        """Episodes played per wall-clock second in this call."""
        return self.n_played / self.wall_time if self.wall_time > 0 else float("nan")


def run_suite(
    suite: Suite,
    policy: PolicySpec | str,
    out: str | Path,
    *,
    workers: int = 1,
    progress: bool = True,
    limit: int | None = None,
    on_result: Callable[[EpisodeResult], None] | None = None,
    backend: str = "process",
    address: str | None = None,
) -> RunSummary:
    """Play every episode of ``suite`` with ``policy``; write/resume the results file ``out``.

    Parameters
    ----------
    suite : Suite
        The scenarios.
    policy : PolicySpec or str
        The policy (a spec string is parsed).
    out : path
        Results file (``.jsonl``); created, or resumed when it exists.
    workers : int
        Number of worker processes; 1 plays in this process. With ``backend="ray"``: the
        CPUs of a local Ray started here (episodes running at once); at most ``2 * workers``
        tasks are submitted at a time, also on a cluster.
    progress : bool
        Show a tqdm progress bar (on stderr).
    limit : int, optional
        Play at most this many new episodes (for tests and partial runs).
    on_result : callable, optional
        Called with every new result.
    backend : {"process", "ray"}
        ``"process"``: worker processes on this machine. ``"ray"``: every episode is a Ray
        task (one CPU each), on a local Ray started on demand when ``address`` is None, or on
        the cluster at ``address``; same results file, resume and lock. Needs the ``ray``
        extra.
    address : str, optional
        Address of an existing Ray cluster (``"auto"``, ``"ray://head:10001"``); only with
        ``backend="ray"``.

    Raises
    ------
    ImportError
        ``backend="ray"`` and Ray is not installed (the message says how to install it).
    ResultsMismatch
        ``out`` belongs to another suite version, policy or env set-up (left untouched).
    """

    spec = PolicySpec.parse(policy) if isinstance(policy, str) else policy
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for backend 'ray', not {backend!r}")
    if backend == "ray":
        import_ray()  # fails early when Ray is missing, before any file is touched
    path = Path(out)
    policy_obj = spec.build()  # fails early on bad names/arguments, before any file is touched
    header = make_header(suite, spec, policy_obj)
    with results_lock(path):
        return _run_locked(
            path,
            suite,
            spec,
            policy_obj,
            header,
            workers,
            limit,
            progress,
            on_result,
            backend,
            address,
        )


def _run_locked(
    path: Path,
    suite: Suite,
    spec: PolicySpec,
    policy_obj: Any,
    header: dict[str, Any],
    workers: int,
    limit: int | None,
    progress: bool,
    on_result: Callable[[EpisodeResult], None] | None,
    backend: str = "process",
    address: str | None = None,
) -> RunSummary:
    """The body of :func:`run_suite`, under the results file's lock."""
    done: set[int] = set()
    if path.exists() and path.stat().st_size > 0:
        old_header, records, complete = _read(path)
        _check_resume(path, old_header, header)
        _check_episodes(path, records, len(suite))
        done = {r.episode_index for r in records}
        if complete < path.stat().st_size:  # drop a torn last line
            with path.open("r+b") as fh:
                fh.truncate(complete)
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(header) + "\n")
    common = {**suite.env_kwargs, **policy_env_kwargs(policy_obj)}
    tasks: list[Task] = [
        (i, ep.seed, {**common, **ep.env_kwargs}, ep.options)
        for i, ep in enumerate(suite.episodes)
        if i not in done
    ]
    if limit is not None:
        tasks = tasks[: max(0, limit)]
    del policy_obj
    start = time.perf_counter()
    played = 0
    stream: Iterable[dict[str, Any]]
    if backend == "ray" and tasks:
        stream = _play_ray(tasks, spec, suite.env_id, spec.label, workers, address)
    elif workers == 1 or len(tasks) <= 1:
        stream = _play_serial(tasks, spec, suite.env_id, spec.label)
    else:
        stream = _play_parallel(tasks, spec, suite.env_id, spec.label, min(workers, len(tasks)))
    bar = tqdm(
        total=len(suite),
        initial=len(done),
        desc=f"{suite.name} | {spec.label}",
        disable=not progress,
        unit="ep",
        dynamic_ncols=True,
    )
    try:
        with path.open("a") as fh:
            for row in stream:
                fh.write(json.dumps({"type": "episode", **row}) + "\n")
                fh.flush()
                played += 1
                bar.update(1)
                if on_result is not None:
                    on_result(EpisodeResult.from_dict(row))
            os.fsync(fh.fileno())
    finally:
        bar.close()
        close = getattr(stream, "close", None)
        if close is not None:
            close()
    return RunSummary(path, len(suite), len(done), played, time.perf_counter() - start)
