"""``handover-gym train-policy --sweep FILE``: a grid of SB3 trainings as Ray Tune trials.

A sweep file names one algorithm, a training budget and a held-out suite, and a grid of seeds
and hyper-parameters. Each point of the grid is one Ray Tune trial (a function trainable that
takes one CPU) and one :func:`handover_gym.evaluation.training.train` call, which writes its
own policy zip and JSON card under ``--out`` and scores the policy on the suite with the
benchmark runner. The trials' scores go to Tune (``ray.tune.report``) and into a table of the
trials, best first (success rate descending, then false-positive release rate ascending, then
median release delay ascending), written as ``trials.md`` and ``trials.json``.

The sweep file (JSON, at most :data:`MAX_SWEEP_BYTES` bytes)::

    {
      "format": "handover-gym/sweep",
      "name": "ppo-lr",
      "algo": "ppo",
      "timesteps": 20000,
      "eval_suite": "quick",
      "env_kwargs": {},
      "hyperparameters": {"n_epochs": 5},
      "grid": {"seed": [0, 1], "learning_rate": [3e-4, 1e-3], "n_steps": [256, 512]},
      "max_concurrent": 2
    }

======================  ========  ==========================================================
key                     required  meaning
======================  ========  ==========================================================
``format``              yes       ``"handover-gym/sweep"``
``algo``                yes       ``"ppo"`` or ``"dqn"``
``timesteps``           yes       env steps of each trial (integer >= 1)
``grid``                yes       parameter -> non-empty list of distinct values; the trials
                                  are all combinations, numbered in file order (the last key
                                  varies fastest). Parameters: ``seed``, ``net_arch`` and the
                                  algorithm's SB3 hyper-parameters (``learning_rate``...)
``name``                no        sweep name (letters, digits, ``._-``; default: file stem);
                                  default ``--out`` is ``runs/sweeps/<name>``
``eval_suite``          no        held-out suite, a bundled name or a suite ``.json`` path
                                  (relative to the working folder); default ``"quick"``
``env_id``              no        Gymnasium id trained on (default: ``train-policy``'s)
``env_kwargs``          no        JSON object of env arguments, as ``--env-kwargs``
``detector``            no        detector in the observation (``null``: none)
``n_envs``              no        in-process vectorised envs per trial, as ``--n-envs``
``net_arch``            no        hidden layer sizes, e.g. ``[64, 64]``
``stop_gate``           no        force gate in N, as ``--stop-gate`` (``null``: no gate)
``release_gate``        no        load-share gate in (0, 1], as ``--release-gate``
                                  (``null``: no gate)
``history``             no        observations the network reads, as ``--history``
                                  (integer in 1..16; default 1)
``seed``                no        seed of every trial when ``grid`` has no ``seed``
``hyperparameters``     no        fixed SB3 hyper-parameters, over the algorithm's defaults
``max_concurrent``      no        trials at once (integer >= 1; default: as many as CPUs)
======================  ========  ==========================================================

Unknown keys, unknown hyper-parameters of the algorithm, wrong types, empty or duplicated grid
values are refused with a ``ValueError`` naming the key and the value. Integer
hyper-parameters (``n_steps``...) take integers, float ones (``learning_rate``...) numbers;
the other SB3 arguments take JSON scalars.

Output under ``--out``: ``trial_0000/policy.zip`` (+ its card ``policy.json``, whose
``"command"`` is the single-run ``train-policy`` command of that trial), ... ,
``trials.md``, ``trials.json``, and Tune's own experiment folder ``ray/<name>/``.

Ray is started on demand as the runner's ``backend="ray"`` does (a local Ray with
``max_concurrent`` CPUs, or as many as the machine has, no dashboard) and shut down at the end;
with an ``address`` an existing cluster is joined (its nodes need handover-gym installed and
the same paths: ``--out`` must be on storage every node sees). The trials run in the driver's
working folder, not in Tune's per-trial one (``RAY_CHDIR_TO_TRIAL_DIR=0`` unless set), so a
relative path in the file (a suite, a detector model) means what it means on the command line.

This module takes the training function and the algorithms from its caller
(:mod:`handover_gym.evaluation.training`), so the two do not import each other; it imports Ray
only when a sweep runs.
"""

from __future__ import annotations

import inspect
import itertools
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from handover_gym.detectors.fileio import atomic_write, read_json_file
from handover_gym.detectors.tables import markdown_table, sec
from handover_gym.evaluation.runner import _start_ray, import_ray
from handover_gym.policies.history import check_history
from handover_gym.policies.policy_file import card_path

__all__ = [
    "FORMAT",
    "MAX_SWEEP_BYTES",
    "MAX_TRIALS",
    "TABLE_FORMAT",
    "TUNE_INSTALL_HINT",
    "Sweep",
    "TrialRow",
    "hyperparameter_names",
    "import_tune",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
    "sort_trials",
    "trial_command",
    "write_table",
]

#: ``"format"`` of a sweep file.
FORMAT = "handover-gym/sweep"
#: ``"format"`` of the ``trials.json`` table.
TABLE_FORMAT = "handover-gym/sweep-trials"
#: Largest sweep file read (bytes); a grid of thousands of points fits in a few kB.
MAX_SWEEP_BYTES = 1 << 20
#: Most trials one sweep file may ask for (a guard against a mistyped grid).
MAX_TRIALS = 10_000
#: How to get Ray Tune when ``--sweep`` is asked for without it.
TUNE_INSTALL_HINT = 'pip install -e ".[ray]" (Ray with its tune extra: pip install "ray[tune]")'

#: SB3 constructor arguments that ``train`` sets itself: not hyper-parameters of a sweep.
_RESERVED = frozenset(
    {
        "self",
        "policy",
        "env",
        "seed",
        "device",
        "verbose",
        "tensorboard_log",
        "policy_kwargs",
        "_init_setup_model",
        # classes and their arguments: not JSON values
        "rollout_buffer_class",
        "rollout_buffer_kwargs",
        "replay_buffer_class",
        "replay_buffer_kwargs",
    }
)
_REQUIRED = ("format", "algo", "timesteps", "grid")
_OPTIONAL = (
    "name",
    "eval_suite",
    "env_id",
    "env_kwargs",
    "detector",
    "n_envs",
    "net_arch",
    "stop_gate",
    "release_gate",
    "history",
    "seed",
    "hyperparameters",
    "max_concurrent",
)
#: Tune's switch for moving each trial into its own working folder (default on).
_CHDIR_VAR = "RAY_CHDIR_TO_TRIAL_DIR"
_NAME = re.compile(r"^[A-Za-z0-9._-]{1,100}$")

#: ``train(**kwargs) -> Path`` of the policy zip (:func:`handover_gym.evaluation.training.train`).
TrainFn = Callable[..., Path]


def hyperparameter_names(algorithm: type) -> frozenset[str]:
    """Keyword arguments of an SB3 algorithm class that a sweep may set.

    Everything its constructor takes except what ``train`` sets itself (policy, env, seed,
    device, verbosity, TensorBoard folder, ``policy_kwargs``: ``net_arch`` is its own key) and
    the buffer classes and their arguments, which are no JSON values.

    Parameters
    ----------
    algorithm : type
        SB3 algorithm class, e.g. ``stable_baselines3.PPO``.

    Returns
    -------
    frozenset of str
        The accepted names.
    """
    return frozenset(inspect.signature(algorithm).parameters) - _RESERVED


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return (_is_int(value) or isinstance(value, float)) and math.isfinite(value)


def _check_int(value: Any, what: str, minimum: int) -> int:
    if not _is_int(value) or value < minimum:
        raise ValueError(f"{what} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_net_arch(value: Any, what: str) -> list[int]:
    if not isinstance(value, list) or not value or not all(_is_int(v) and v >= 1 for v in value):
        raise ValueError(f"{what} must be a non-empty list of integers >= 1, got {value!r}")
    return list(value)


def _check_hyperparameter(
    algo: str, name: str, value: Any, names: frozenset[str], defaults: Mapping[str, Any], what: str
) -> Any:
    """``value`` if ``name`` is a hyper-parameter of ``algo`` and ``value`` fits it."""
    if name not in names:
        raise ValueError(
            f"{what}: {name!r} is not a hyper-parameter of {algo}; "
            f"known: {', '.join(sorted(names))}"
        )
    default = defaults.get(name)
    if _is_int(default) and not _is_int(value):
        raise ValueError(f"{what}: {name} takes an integer, got {value!r}")
    if isinstance(default, float) and not _is_number(value):
        raise ValueError(f"{what}: {name} takes a finite number, got {value!r}")
    if not (value is None or isinstance(value, str | bool) or _is_number(value)):
        raise ValueError(f"{what}: {name} takes a JSON scalar, got {value!r}")
    return value


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file (see the module docstring for the keys).

    ``train_kwargs`` holds only the optional training arguments the file gives, so the
    defaults stay those of ``train``; ``points`` is the expanded grid, one dict per trial.
    """

    name: str
    algo: str
    timesteps: int
    eval_suite: str
    grid: dict[str, list[Any]]
    points: list[dict[str, Any]]
    hyperparameters: dict[str, Any]
    seed: int = 0
    net_arch: list[int] | None = None
    max_concurrent: int | None = None
    train_kwargs: dict[str, Any] = field(default_factory=dict)

    def trial_kwargs(self, index: int) -> dict[str, Any]:
        """Arguments of ``train`` for trial ``index`` (without ``out`` and the run options)."""
        point = self.points[index]
        params = {k: v for k, v in point.items() if k not in ("seed", "net_arch")}
        kwargs: dict[str, Any] = {
            **self.train_kwargs,
            "algo": self.algo,
            "timesteps": self.timesteps,
            "seed": point.get("seed", self.seed),
            "hyperparameters": {**self.hyperparameters, **params},
            "eval_suite": self.eval_suite,
        }
        arch = point.get("net_arch", self.net_arch)
        if arch is not None:
            kwargs["net_arch"] = list(arch)
        return kwargs


def _check_keys(doc: Any) -> None:
    """``doc`` is an object with only known keys, every required one, and our format."""
    if not isinstance(doc, dict):
        raise ValueError(f"a sweep file holds a JSON object, got {type(doc).__name__}")
    unknown = sorted(set(doc) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise ValueError(
            f"unknown key(s) {', '.join(map(repr, unknown))}; known: "
            f"{', '.join((*_REQUIRED, *_OPTIONAL))}"
        )
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise ValueError(f"missing key(s) {', '.join(map(repr, missing))}")
    if doc["format"] != FORMAT:
        raise ValueError(f"format must be {FORMAT!r}, got {doc['format']!r}")


def _check_eval_suite(doc: dict[str, Any]) -> str:
    """The ``eval_suite`` (default ``quick``); a ``.json`` path made absolute."""
    suite = doc.get("eval_suite", "quick")
    if not isinstance(suite, str) or not suite:
        raise ValueError(f"eval_suite must be a suite name or .json path, got {suite!r}")
    if suite.endswith(".json"):  # the trials may run in another working folder
        suite = str(Path(suite).resolve())
    return suite


def _check_train_kwargs(doc: dict[str, Any]) -> dict[str, Any]:
    """The ``train`` arguments the file sets for every trial (env, detector, envs, gates)."""
    train_kwargs: dict[str, Any] = {}
    for key in ("env_id", "detector"):
        if key in doc:
            value = doc[key]
            if not (isinstance(value, str) and value) and not (key == "detector" and value is None):
                raise ValueError(f"{key} must be a non-empty string, got {value!r}")
            train_kwargs[key] = value
    if "env_kwargs" in doc:
        if not isinstance(doc["env_kwargs"], dict):
            raise ValueError(f"env_kwargs must be a JSON object, got {doc['env_kwargs']!r}")
        train_kwargs["env_kwargs"] = dict(doc["env_kwargs"])
    if "n_envs" in doc:
        train_kwargs["n_envs"] = _check_int(doc["n_envs"], "n_envs", 1)
    if "stop_gate" in doc:
        gate = doc["stop_gate"]
        if gate is not None and not (_is_number(gate) and gate >= 0):
            raise ValueError(f"stop_gate must be null or a finite force >= 0 N, got {gate!r}")
        train_kwargs["stop_gate"] = gate
    if "release_gate" in doc:
        share = doc["release_gate"]
        if share is not None and not (_is_number(share) and 0 < share <= 1):
            raise ValueError(f"release_gate must be null or a share in (0, 1], got {share!r}")
        train_kwargs["release_gate"] = share
    if "history" in doc:
        train_kwargs["history"] = check_history(doc["history"])
    return train_kwargs


def _check_fixed_hyperparameters(
    doc: dict[str, Any], algo: str, names: frozenset[str], algo_defaults: Mapping[str, Any]
) -> dict[str, Any]:
    """The algorithm's defaults with the file's ``hyperparameters`` over them, each checked."""
    fixed = doc.get("hyperparameters", {})
    if not isinstance(fixed, dict):
        raise ValueError(f"hyperparameters must be a JSON object, got {fixed!r}")
    hyper = dict(algo_defaults)
    for key, value in fixed.items():
        hyper[key] = _check_hyperparameter(
            algo, key, value, names, algo_defaults, "hyperparameters"
        )
    return hyper


def _check_grid(
    grid: Any, algo: str, names: frozenset[str], algo_defaults: Mapping[str, Any]
) -> dict[str, list[Any]]:
    """The grid: each key a non-empty list of distinct, checked values; at most
    :data:`MAX_TRIALS` points."""
    if not isinstance(grid, dict) or not grid:
        raise ValueError(f"grid must be a non-empty JSON object of lists, got {grid!r}")
    checked: dict[str, list[Any]] = {}
    for key, values in grid.items():
        what = f"grid[{key!r}]"
        if not isinstance(values, list) or not values:
            raise ValueError(f"{what} must be a non-empty list of values, got {values!r}")
        if key == "seed":
            values = [_check_int(v, what, 0) for v in values]
        elif key == "net_arch":
            values = [_check_net_arch(v, what) for v in values]
        else:
            values = [
                _check_hyperparameter(algo, key, v, names, algo_defaults, what) for v in values
            ]
        encoded = [json.dumps(v) for v in values]
        if len(set(encoded)) != len(encoded):
            raise ValueError(f"{what} repeats a value: {values!r}")
        checked[key] = values
    n_trials = math.prod(len(v) for v in checked.values())
    if n_trials > MAX_TRIALS:
        raise ValueError(f"grid has {n_trials} points, above the limit of {MAX_TRIALS} trials")
    return checked


def parse_sweep(
    doc: Any,
    algorithms: Mapping[str, type],
    defaults: Mapping[str, Mapping[str, Any]],
    name: str = "sweep",
) -> Sweep:
    """Validate a sweep document (parsed JSON) strictly.

    Parameters
    ----------
    doc : Any
        The parsed JSON.
    algorithms : Mapping[str, type]
        SB3 class per ``algo`` name (``training.ALGO_CLASSES``).
    defaults : Mapping[str, Mapping[str, Any]]
        Default hyper-parameters per ``algo`` (``training.DEFAULTS``): the base of every trial
        and the source of the integer / float types checked.
    name : str
        Sweep name when the file has none (the file's stem).

    Returns
    -------
    Sweep

    Raises
    ------
    ValueError
        Naming the key and the bad value.
    """
    _check_keys(doc)
    algo = doc["algo"]
    if not isinstance(algo, str) or algo not in algorithms or algo not in defaults:
        raise ValueError(f"algo must be one of {', '.join(sorted(algorithms))}, got {algo!r}")
    names = hyperparameter_names(algorithms[algo])
    algo_defaults = defaults[algo]
    sweep_name = doc.get("name", name)
    if not isinstance(sweep_name, str) or not _NAME.match(sweep_name):
        raise ValueError(f"name must be 1-100 letters, digits, '.', '_' or '-', got {sweep_name!r}")
    timesteps = _check_int(doc["timesteps"], "timesteps", 1)
    suite = _check_eval_suite(doc)
    train_kwargs = _check_train_kwargs(doc)
    seed = _check_int(doc.get("seed", 0), "seed", 0)
    net_arch = _check_net_arch(doc["net_arch"], "net_arch") if "net_arch" in doc else None
    max_concurrent = doc.get("max_concurrent")
    if max_concurrent is not None:
        max_concurrent = _check_int(max_concurrent, "max_concurrent", 1)
    hyper = _check_fixed_hyperparameters(doc, algo, names, algo_defaults)
    checked = _check_grid(doc["grid"], algo, names, algo_defaults)
    points = [
        dict(zip(checked, combo, strict=True)) for combo in itertools.product(*checked.values())
    ]
    return Sweep(
        name=sweep_name,
        algo=algo,
        timesteps=timesteps,
        eval_suite=suite,
        grid=checked,
        points=points,
        hyperparameters=hyper,
        seed=seed,
        net_arch=net_arch,
        max_concurrent=max_concurrent,
        train_kwargs=train_kwargs,
    )


def load_sweep(
    path: str | os.PathLike[str],
    algorithms: Mapping[str, type],
    defaults: Mapping[str, Mapping[str, Any]],
) -> Sweep:
    """Read (bounded, :func:`~handover_gym.detectors.fileio.read_json_file`) and validate a
    sweep file; errors name the file. See :func:`parse_sweep`."""
    p = Path(path)
    doc = read_json_file(p, MAX_SWEEP_BYTES, "sweep file")
    stem = p.stem if _NAME.match(p.stem) else "sweep"
    try:
        return parse_sweep(doc, algorithms, defaults, name=stem)
    except ValueError as err:
        raise ValueError(f"sweep file {str(p)!r}: {err}") from None


def trial_command(kwargs: Mapping[str, Any], out: Path) -> list[str]:
    """The single-run ``train-policy`` arguments that train one trial again on its own.

    An ``env_id`` of the sweep file becomes ``--env-id``.

    >>> trial_command({"algo": "ppo", "timesteps": 64, "seed": 1,
    ...                "hyperparameters": {"n_steps": 16}, "eval_suite": "quick"}, Path("p.zip"))
    ['--algo', 'ppo', '--timesteps', '64', '--seed', '1', '--set', 'n_steps=16', \
'--eval-suite', 'quick', '--checkpoint-freq', '0', '--out', 'p.zip']
    """
    cmd = ["--algo", kwargs["algo"], "--timesteps", str(kwargs["timesteps"])]
    cmd += ["--seed", str(kwargs["seed"])]
    if "env_id" in kwargs:
        cmd += ["--env-id", str(kwargs["env_id"])]
    if "n_envs" in kwargs:
        cmd += ["--n-envs", str(kwargs["n_envs"])]
    if "detector" in kwargs:
        cmd += ["--detector", kwargs["detector"] or ""]
    if "env_kwargs" in kwargs:
        cmd += ["--env-kwargs", json.dumps(kwargs["env_kwargs"], sort_keys=True)]
    if "net_arch" in kwargs:
        cmd += ["--net-arch", ",".join(map(str, kwargs["net_arch"]))]
    if "stop_gate" in kwargs:
        gate = kwargs["stop_gate"]
        cmd += ["--stop-gate", "-1" if gate is None else str(gate)]
    if "release_gate" in kwargs:
        share = kwargs["release_gate"]
        cmd += ["--release-gate", "-1" if share is None else str(share)]
    if "history" in kwargs:
        cmd += ["--history", str(kwargs["history"])]
    for key, value in kwargs["hyperparameters"].items():
        cmd += ["--set", f"{key}={json.dumps(value)}"]
    cmd += ["--eval-suite", kwargs["eval_suite"], "--checkpoint-freq", "0", "--out", str(out)]
    return cmd


class TrialRow(NamedTuple):
    """One row of the table of trials. Rates in [0, 1], times in s."""

    trial: str
    params: dict[str, Any]
    success: float | None
    false_positive_release: float | None
    median_release_delay: float | None
    training_time_s: float | None
    zip: str | None
    error: str | None = None


def sort_trials(rows: Sequence[TrialRow]) -> list[TrialRow]:
    """Best first: success descending, false-positive release ascending, median release delay
    ascending (no release: after every delay), then trial id; failed trials last."""

    def key(r: TrialRow) -> tuple[Any, ...]:
        if r.error is not None or r.success is None:
            return (1, 0.0, 0.0, 1, 0.0, r.trial)
        fp = r.false_positive_release if r.false_positive_release is not None else math.inf
        delay = r.median_release_delay
        return (0, -r.success, fp, delay is None, delay or 0.0, r.trial)

    return sorted(rows, key=key)


def _fmt(value: float | None, digits: int) -> str:
    return sec(value, digits, empty="-")


def _markdown(rows: Sequence[TrialRow], sweep: Sweep) -> str:
    header = [
        "rank",
        "trial",
        "params",
        "success",
        "FP release",
        "median delay (s)",
        "training (s)",
        "policy",
    ]
    right, left = "right", "left"
    cells = []
    for rank, r in enumerate(rows, 1):
        params = ", ".join(f"{k}={json.dumps(v)}" for k, v in r.params.items())
        policy = f"`{r.zip}`" if r.error is None else f"failed: {r.error.splitlines()[0][:120]}"
        cells.append(
            [
                rank,
                r.trial,
                params,
                _fmt(r.success, 3),
                _fmt(r.false_positive_release, 3),
                _fmt(r.median_release_delay, 3),
                _fmt(r.training_time_s, 1),
                policy,
            ]
        )
    table = markdown_table(
        header, cells, align=[right, left, left, right, right, right, right, left]
    )
    lines = [
        f"# Sweep {sweep.name}: {len(rows)} trials of {sweep.algo}, {sweep.timesteps} steps each",
        "",
        f"Scored on suite `{sweep.eval_suite}`; best first (success desc, false-positive "
        "release asc, median release delay asc).",
        "",
        table,
    ]
    return "\n".join(lines) + "\n"


def write_table(rows: Sequence[TrialRow], sweep: Sweep, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``trials.md`` and ``trials.json`` (sorted best first) atomically into ``out``.

    Returns
    -------
    list of Path
        The markdown and the JSON path.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    ordered = sort_trials(rows)
    doc = {
        "format": TABLE_FORMAT,
        "version": 1,
        "sweep": sweep.name,
        "algo": sweep.algo,
        "timesteps": sweep.timesteps,
        "eval_suite": sweep.eval_suite,
        "grid": sweep.grid,
        "trials": [r._asdict() for r in ordered],
    }
    md, js = folder / "trials.md", folder / "trials.json"
    atomic_write(md, _markdown(ordered, sweep).encode())
    atomic_write(js, (json.dumps(doc, indent=2) + "\n").encode())
    return [md, js]


def import_tune() -> Any:
    """The ``ray.tune`` module, or an ``ImportError`` that says how to install it."""
    try:
        import_ray()
        from ray import tune
    except ImportError as err:
        raise ImportError(
            f"--sweep needs Ray Tune, which is not installed ({err}); install it with "
            f"{TUNE_INSTALL_HINT}"
        ) from err
    return tune


def _trial_dir(out: Path, index: int) -> Path:
    return out / f"trial_{index:04d}"


def _run_trial(config: dict[str, Any], sweep: Sweep, out: str, train_fn: TrainFn) -> None:
    """Tune's function trainable: one ``train`` call, its card's evaluation reported."""
    index = int(config["index"])
    kwargs = sweep.trial_kwargs(index)
    zip_path = _trial_dir(Path(out), index) / "policy.zip"
    path = train_fn(
        **kwargs,
        out=zip_path,
        checkpoint_freq=0,
        progress=False,
        command=trial_command(kwargs, zip_path),
    )
    card = json.loads(card_path(path).read_text())
    evaluation = card["evaluation"] or {}
    import_tune().report(
        {
            "success": evaluation.get("success"),
            "false_positive_release": evaluation.get("false_positive_release"),
            "median_release_delay": evaluation.get("median_release_delay"),
            "n_episodes": evaluation.get("n"),
            "training_time_s": card["training_time_s"],
            "zip": str(path),
        }
    )


def _tuner(tune: Any, sweep: Sweep, folder: Path, train_fn: TrainFn, verbose: int) -> Any:
    """A Tune grid search over the sweep's points, one CPU and one :func:`_run_trial` each,
    its trials named ``trial_NNNN``, its state under ``folder / "ray"``."""
    trainable = tune.with_resources(
        tune.with_parameters(_run_trial, sweep=sweep, out=str(folder), train_fn=train_fn),
        {"cpu": 1},
    )
    return tune.Tuner(
        trainable,
        param_space={"index": tune.grid_search(list(range(len(sweep.points))))},
        tune_config=tune.TuneConfig(
            max_concurrent_trials=sweep.max_concurrent,
            trial_name_creator=lambda t: f"trial_{int(t.config['index']):04d}",
            trial_dirname_creator=lambda t: f"trial_{int(t.config['index']):04d}",
        ),
        run_config=tune.RunConfig(
            name=sweep.name, storage_path=str(folder / "ray"), verbose=verbose
        ),
    )


def _trial_rows(grid: Any, sweep: Sweep) -> list[TrialRow]:
    """One row per result of Tune's grid, in its order; a failed or silent trial's row holds
    its error."""
    rows = []
    for result in grid:
        index = int(result.config["index"])
        trial = f"trial_{index:04d}"
        m = result.metrics or {}
        if result.error is not None or "success" not in m:
            error = str(result.error or "the trial reported nothing")
            rows.append(TrialRow(trial, sweep.points[index], None, None, None, None, None, error))
            continue
        rows.append(
            TrialRow(
                trial,
                sweep.points[index],
                m["success"],
                m["false_positive_release"],
                m["median_release_delay"],
                m["training_time_s"],
                m["zip"],
            )
        )
    return rows


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike[str],
    train_fn: TrainFn,
    *,
    address: str | None = None,
    num_cpus: int | None = None,
    verbose: int = 0,
) -> list[TrialRow]:
    """Run every grid point of ``sweep`` as a Ray Tune trial; write and return the table.

    Parameters
    ----------
    sweep : Sweep
        The validated sweep (:func:`load_sweep`).
    out : str or path-like
        Output folder (made absolute: Tune's trials run in other working folders); it must
        not hold a sweep already (no ``trial_*`` folder, no ``trials.json``).
    train_fn : callable
        :func:`handover_gym.evaluation.training.train`.
    address : str, optional
        Ray cluster to join (``"auto"``, ``"host:6379"``, ``"ray://host:10001"``); None starts
        a local Ray (and shuts it down at the end) unless this process is connected already.
    num_cpus : int, optional
        CPUs of a local Ray (default: ``max_concurrent``, else the machine's count).
    verbose : int
        Tune's console verbosity (0: silent, 1: the trial table).

    Returns
    -------
    list of TrialRow
        Best first, as in ``trials.md`` / ``trials.json``.
    """
    tune = import_tune()
    ray = import_ray()
    folder = Path(out).resolve()
    if (folder / "trials.json").exists() or any(folder.glob("trial_*")):
        raise ValueError(f"--out {str(folder)!r} holds a sweep already; give another folder")
    folder.mkdir(parents=True, exist_ok=True)
    cpus = num_cpus or sweep.max_concurrent or os.cpu_count() or 1
    chdir = os.environ.get(_CHDIR_VAR)
    # trials run in the driver's working folder (Tune's default moves each into its own), so
    # a relative path in the file means what it means on the command line; Tune passes the
    # variable on to the trials
    os.environ[_CHDIR_VAR] = "0" if chdir is None else chdir
    started = _start_ray(ray, cpus, address)
    try:
        rows = _trial_rows(_tuner(tune, sweep, folder, train_fn, verbose).fit(), sweep)
    finally:
        if started:
            ray.shutdown()
        if chdir is None:
            os.environ.pop(_CHDIR_VAR, None)
    write_table(rows, sweep, folder)
    return sort_trials(rows)
