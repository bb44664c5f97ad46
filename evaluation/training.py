"""``handover-gym train-policy``: train a release policy with stable-baselines3 and score it.

Trains PPO or DQN on HandOver-v1 (``--env-id``) with detector probabilities in the observation
(on a version whose action commands the grip, HandOver-v2, PPO on its ``MultiDiscrete``
``[arm, grip level]`` as SB3 takes it; on Receive-v0, ``--env-id handover_gym/Receive-v0``,
PPO on its ``MultiDiscrete([3, 12])``, without the action gates, which read HandOver's
observation, and scored on a Receive suite), on
vectorised, seeded envs (in this process, or with ``--envs N`` in N worker subprocesses),
with a tqdm progress bar and periodic checkpoints (TensorBoard only
when ``--tensorboard DIR`` is given). Writes SB3's zip and our JSON policy card beside it
(:mod:`handover_gym.policies.policy_file`: algorithm, network, spaces, the weights' digest,
stop gate, detector; plus hyper-parameters, env arguments, seeds, training time and the
evaluation score on a suite). The policy is then loaded back the way every user loads it,
without unpickling anything, and scored with the benchmark runner.

This module sits in ``evaluation`` because it scores itself through the runner; the policies
package keeps only what acting needs (:class:`~handover_gym.policies.learned.LearnedPolicy`,
the loader, :func:`~handover_gym.policies.learned.gate_stop`).

The bundled policy (``policies/models/release_ppo.zip``) was made by the command recorded in
its card (``"command"``), by default::

    handover-gym train-policy --algo ppo --out policies/models/release_ppo.zip
"""

from __future__ import annotations

import argparse
import functools
import importlib
import inspect
import json
import math
import multiprocessing
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

import handover_gym.envs  # noqa: F401  (registers the ids, also in spawned env workers)
from handover_gym.detectors.fileio import atomic_write, machine, read_regular_file
from handover_gym.envs import DEFAULT_ENV_ID
from handover_gym.envs.provenance import code_digest_for
from handover_gym.envs.receive import ReceiveEnv
from handover_gym.evaluation.metrics import summarise
from handover_gym.evaluation.receive import (
    ReceiveResult,
    is_receive_suite,
    load_receive_suite,
    run_receive_suite,
)
from handover_gym.evaluation.runner import PolicySpec, package_versions, read_results, run_suite
from handover_gym.evaluation.seeds import seed_range
from handover_gym.evaluation.suites import load_suite
from handover_gym.evaluation.sweep import import_tune, load_sweep, run_sweep
from handover_gym.evaluation.wide_training import (
    CONDITIONS,
    check_conditions,
    conditions_card,
    wrap_conditions,
)
from handover_gym.policies.grip import floor_law
from handover_gym.policies.history import ObservationHistory, check_history, stacked_space
from handover_gym.policies.learned import (
    LearnedPolicy,
    gate_grip_floor,
    gate_release,
    gate_steady,
    gate_stop,
    load_receive_policy,
)
from handover_gym.policies.policy_file import (
    CONTRACTS,
    DEFAULT_ACTIVATION,
    MAX_LAYERS,
    MAX_WEIGHTS_BYTES,
    MAX_WIDTH,
    MAX_ZIP_BYTES,
    WEIGHTS_MEMBER,
    activation_class,
    card_path,
    check_network_size,
    network_fields,
    read_zip_member,
    spaces_contract,
)
from handover_gym.policies.scripted import LOAD_SHARE_GATE

#: Start method of the ``--envs N`` worker processes: never ``fork`` (a forked MuJoCo or torch
#: state is not safe); ``forkserver`` where the platform has it (Linux, macOS), else ``spawn``.
SUBPROC_START_METHOD = (
    "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
)
#: In-process envs when ``--envs 1`` and ``--n-envs`` is not given (today's default).
DEFAULT_N_ENVS = 4

#: SB3 algorithm per ``--algo`` name.
ALGO_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "dqn": DQN}
#: Default hyper-parameters per algorithm (small MLPs: the observation has 29 entries).
DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {
        "learning_rate": 3e-4,
        "n_steps": 512,
        "batch_size": 256,
        "n_epochs": 5,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "ent_coef": 0.01,
        "clip_range": 0.2,
    },
    "dqn": {
        "learning_rate": 5e-4,
        "buffer_size": 50_000,
        "learning_starts": 1_000,
        "batch_size": 128,
        "gamma": 0.99,
        "train_freq": 4,
        "target_update_interval": 1_000,
        "exploration_fraction": 0.3,
        "exploration_final_eps": 0.02,
    },
}


class ActionGates(gym.Wrapper):
    """Applies the learned policy's gates to every action in training.

    :func:`~handover_gym.policies.learned.gate_stop` (no *stop* or *retract* while the
    compensated force is at most ``gate`` N) and
    :func:`~handover_gym.policies.learned.gate_release` (no *release* while the partner
    carries less than ``release_gate`` of the weight); the learned policy applies the same
    functions when it acts, so each rule is defined once. ``None`` disables a gate;
    ``grip_floor`` adds :func:`~handover_gym.policies.learned.gate_grip_floor` (until the
    release gate's share), ``max_rise`` :func:`~handover_gym.policies.learned.gate_steady`
    (against the previous observation).
    """

    def __init__(
        self,
        env: gym.Env,
        gate: float | None = None,
        release_gate: float | None = None,
        grip_floor: bool | str = False,
        max_rise: float | None = None,
    ) -> None:
        super().__init__(env)
        self.gate = None if gate is None else float(gate)
        self.release_gate = None if release_gate is None else float(release_gate)
        self.grip_floor = floor_law(grip_floor)  # "" for none
        self.max_rise = None if max_rise is None else float(max_rise)
        self._obs: Any = None
        self._previous: Any = None

    def reset(self, **kwargs: Any) -> Any:
        obs, info = self.env.reset(**kwargs)
        self._obs, self._previous = obs, None
        return obs, info

    def step(self, action: Any) -> Any:
        stop_gated = gate_stop(np.asarray(action), self._obs, self.gate)
        released = np.asarray(gate_release(stop_gated, self._obs, self.release_gate))
        if self.grip_floor:
            floored = gate_grip_floor(released, self._obs, self.release_gate, self.grip_floor)
            released = np.asarray(floored)
        released = np.asarray(gate_steady(released, self._obs, self._previous, self.max_rise))
        self._previous = self._obs
        # an int for a Discrete action, int64 [arm, grip level] for a grip-commanding one
        gated = int(released) if released.size == 1 else released.astype(np.int64)
        obs, reward, terminated, truncated, info = self.env.step(gated)
        self._obs = obs
        return obs, reward, terminated, truncated, info


class HistoryObservation(gym.Wrapper):
    """Feeds the agent the last ``frames`` observations (``--history``), oldest first.

    The window is :class:`~handover_gym.policies.history.ObservationHistory`, the one the
    learned policy keeps when it acts, so training and acting read alike. It wraps the action
    gates (:class:`ActionGates`), which read the newest observation, never the window.
    """

    def __init__(self, env: gym.Env, frames: int) -> None:
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"--history stacks 1-D Box observations, got {space!r}")
        self._history = ObservationHistory(frames, int(space.shape[0]))
        self.observation_space = stacked_space(space, frames)

    def reset(self, **kwargs: Any) -> Any:
        obs, info = self.env.reset(**kwargs)
        self._history.reset()
        return self._history.push(obs), info

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._history.push(obs), reward, terminated, truncated, info


class TqdmCallback(BaseCallback):
    """A tqdm progress bar over the training timesteps (SB3's own one needs ``rich``)."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        super().__init__()
        self.total = total
        self.enabled = enabled
        self._bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self._bar = tqdm(total=self.total, unit="step", disable=not self.enabled)

    def _on_step(self) -> bool:
        if self._bar is not None:
            self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()


def make_env(env_id: str, **env_kwargs: Any) -> gym.Env:
    """Build one training env the way SB3's ``make_vec_env`` does for an id string.

    A module-level function, so a spawned or forkserver worker unpickles it by reference and
    imports this module first, which registers the ``handover_gym/...`` ids there too.
    ``render_mode="rgb_array"`` is asked for unless given, with SB3's fallback for envs that
    take no ``render_mode``.

    Parameters
    ----------
    env_id : str
        Gymnasium id (``"module:Id"`` ids import their module).
    **env_kwargs : Any
        Arguments of the env.

    Returns
    -------
    gymnasium.Env
        The env made by ``gymnasium.make``.
    """
    try:
        return gym.make(env_id, **{"render_mode": "rgb_array", **env_kwargs})
    except TypeError:
        return gym.make(env_id, **env_kwargs)


def _env_layout(envs: Any, n_envs: Any) -> int:
    """Validate ``--envs`` against ``--n-envs``; return the number of envs to build."""
    if isinstance(envs, bool) or not isinstance(envs, int) or envs < 1:
        raise ValueError(f"--envs must be an integer >= 1 (worker subprocesses), got {envs!r}")
    if n_envs is not None and (
        isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1
    ):
        raise ValueError(f"--n-envs must be an integer >= 1, got {n_envs!r}")
    if envs == 1:
        return DEFAULT_N_ENVS if n_envs is None else n_envs
    if n_envs is not None and n_envs != envs:
        raise ValueError(
            f"--envs {envs} runs one env per subprocess ({envs} envs): leave --n-envs out or "
            f"give {envs}, got --n-envs {n_envs}"
        )
    return envs


#: Integer hyper-parameters: (smallest, largest) value. The largest bound what SB3 allocates
#: up front (a replay buffer of ``buffer_size`` observations, a rollout of ``n_steps``).
_INT_RANGES: dict[str, tuple[int, int]] = {
    "n_steps": (1, 1_000_000),
    "batch_size": (1, 1_000_000),
    "n_epochs": (1, 10_000),
    "buffer_size": (1, 5_000_000),
    "learning_starts": (0, 10**12),
    "train_freq": (1, 10**9),
    "gradient_steps": (-1, 10**6),
    "target_update_interval": (1, 10**12),
    "stats_window_size": (1, 10**6),
    "sde_sample_freq": (-1, 10**9),
}
#: Float hyper-parameters: (smallest, largest, whether the smallest is excluded).
_FLOAT_RANGES: dict[str, tuple[float, float, bool]] = {
    "learning_rate": (0.0, 1.0, True),
    "gamma": (0.0, 1.0, False),
    "gae_lambda": (0.0, 1.0, False),
    "clip_range": (0.0, 1e6, True),
    "clip_range_vf": (0.0, 1e6, True),
    "ent_coef": (0.0, 1e6, False),
    "vf_coef": (0.0, 1e6, False),
    "max_grad_norm": (0.0, 1e12, True),
    "target_kl": (0.0, 1e6, True),
    "tau": (0.0, 1.0, False),
    "exploration_fraction": (0.0, 1.0, False),
    "exploration_initial_eps": (0.0, 1.0, False),
    "exploration_final_eps": (0.0, 1.0, False),
}
#: Float hyper-parameters SB3 also takes as ``None`` (off).
_NULLABLE = frozenset({"clip_range_vf", "target_kl"})


def check_hyperparameters(algo: str, params: dict[str, Any], n_envs: int) -> None:
    """Every hyper-parameter is one of ``algo``'s and in its range; ``ValueError`` naming the
    first bad one (``--set KEY=VALUE``) before anything is built."""
    from handover_gym.evaluation.sweep import hyperparameter_names

    names = hyperparameter_names(ALGO_CLASSES[algo])
    for key, value in params.items():
        what = f"--set {key}={value!r}"
        if key not in names:
            raise ValueError(
                f"{what}: {key!r} is not a hyper-parameter of {algo}; known: "
                f"{', '.join(sorted(names))}"
            )
        if key in _INT_RANGES:
            low, high = _INT_RANGES[key]
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ValueError(f"{what}: {key} must be an integer in [{low}, {high}]")
        elif key in _FLOAT_RANGES:
            if value is None and key in _NULLABLE:
                continue
            low_f, high_f, open_low = _FLOAT_RANGES[key]
            number = not isinstance(value, bool) and isinstance(value, int | float)
            if (
                not number
                or not math.isfinite(value)
                or value > high_f
                or value < low_f
                or (open_low and value == low_f)
            ):
                bracket = "(" if open_low else "["
                raise ValueError(
                    f"{what}: {key} must be a number in {bracket}{low_f:g}, {high_f:g}]"
                )
        elif not (value is None or isinstance(value, str | bool | int | float)):
            raise ValueError(f"{what}: {key} takes a JSON scalar")
    if algo == "ppo":
        n_steps = params.get("n_steps", DEFAULTS["ppo"]["n_steps"])
        batch = params.get("batch_size", DEFAULTS["ppo"]["batch_size"])
        if n_steps * n_envs < 2:
            raise ValueError(f"PPO needs n_steps * n_envs > 1, got {n_steps} * {n_envs}")
        if batch < 2:
            raise ValueError(f"--set batch_size={batch}: PPO needs a batch of at least 2")


def check_net_arch(algo: str, net_arch: Any) -> list[int]:
    """``net_arch`` as a list of layer sizes a policy card may hold (at most
    :data:`~handover_gym.policies.policy_file.MAX_LAYERS` layers of 1 to
    :data:`~handover_gym.policies.policy_file.MAX_WIDTH` units, at most
    :data:`~handover_gym.policies.policy_file.MAX_PARAMETERS` parameters), else
    ``ValueError`` naming ``--net-arch``: the loader refuses any other card."""
    if (
        not isinstance(net_arch, list | tuple)
        or not 1 <= len(net_arch) <= MAX_LAYERS
        or not all(type(n) is int and 1 <= n <= MAX_WIDTH for n in net_arch)
    ):
        raise ValueError(
            f"--net-arch must be 1 to {MAX_LAYERS} layer sizes in 1..{MAX_WIDTH}, got {net_arch!r}"
        )
    arch = list(net_arch)
    check_network_size(algo, arch, "--net-arch")
    return arch


def check_train_arguments(
    algo: str,
    timesteps: Any,
    n_envs: int,
    seed: Any,
    net_arch: Any,
    stop_gate: Any,
    release_gate: Any,
    params: dict[str, Any],
    out: str | Path,
    checkpoint_freq: Any,
    eval_suite: str | None,
    env_id: str,
    env_kwargs: dict[str, Any],
    build_env: bool = True,
    history: Any = 1,
    grip_floor: Any = False,
    max_rise: Any = None,
) -> list[int]:
    """Check every argument of :func:`train` before anything is built or written; return
    the network's layer sizes. The env is built once (and closed) with its arguments and
    detector, so a bad env argument or detector fails here, not at the first step.

    Raises
    ------
    ValueError
        The first bad argument, named as on the command line.
    """
    from handover_gym.evaluation.suites import check_env_id

    if algo not in DEFAULTS:
        raise ValueError(f"unknown algorithm {algo!r}; known: {', '.join(sorted(DEFAULTS))}")
    if isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1:
        raise ValueError(f"timesteps must be >= 1, got {timesteps!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ValueError(f"--seed must be an integer in [0, 2**32), got {seed!r}")
    _check_gates(stop_gate, release_gate, grip_floor, max_rise)
    if Path(out).suffix != ".zip":
        raise ValueError(f"--out must end in .zip, got {str(out)!r}")
    if isinstance(checkpoint_freq, bool) or not isinstance(checkpoint_freq, int):
        raise ValueError(f"--checkpoint-freq must be an integer, got {checkpoint_freq!r}")
    arch = check_net_arch(algo, net_arch)
    history = check_history(history, "--history")
    check_hyperparameters(algo, params, n_envs)
    check_env_id(env_id, "--env-id")
    receive = is_receive_env(env_id)
    if receive and (stop_gate is not None or release_gate is not None):
        raise ValueError(
            f"--env-id {env_id}: the stop and release gates read HandOver's observation layout, "
            f"not Receive-v0's; give --stop-gate -1 and --release-gate -1 (got {stop_gate!r} "
            f"and {release_gate!r})"
        )
    if eval_suite:
        _check_eval_suite(eval_suite, env_id, receive)
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {env_kwargs!r}")
    if build_env:
        _check_env(algo, arch, env_id, env_kwargs, history, bool(grip_floor))
    return arch


def _check_gates(stop_gate: Any, release_gate: Any, grip_floor: Any, max_rise: Any) -> None:
    """The stop gate (None or N >= 0), the release gate (None or a share in (0, 1]) and the
    grip floor and steady share, which need a release gate; ``ValueError`` otherwise."""
    if stop_gate is not None and (
        isinstance(stop_gate, bool)
        or not isinstance(stop_gate, int | float)
        or not math.isfinite(stop_gate)
        or stop_gate < 0
    ):
        raise ValueError(f"stop_gate must be None or a finite force >= 0 N, got {stop_gate!r}")
    if release_gate is not None and (
        isinstance(release_gate, bool)
        or not isinstance(release_gate, int | float)
        or not math.isfinite(release_gate)
        or not 0 < release_gate <= 1
    ):
        raise ValueError(f"release_gate must be None or a share in (0, 1], got {release_gate!r}")
    if floor_law(grip_floor) and release_gate is None:
        raise ValueError("--grip-floor holds until the release gate's share: give --release-gate")
    if max_rise is not None and (
        isinstance(max_rise, bool)
        or not isinstance(max_rise, int | float)
        or not math.isfinite(max_rise)
        or not 0 < max_rise <= 1
        or release_gate is None
    ):
        raise ValueError(
            f"--release-max-rise must be a share rise in (0, 1] beside a --release-gate, got "
            f"{max_rise!r} (release gate {release_gate!r})"
        )


def is_receive_env(env_id: str) -> bool:
    """Whether ``env_id`` is registered with Receive-v0's env class (the robot takes the
    object), whose observation the action gates cannot read and whose suites are Receive's.
    ``env_id`` is checked first (``check_env_id``: ``"module:Id"`` names an imported module's
    ``Id``)."""
    entry = gym.spec(env_id.partition(":")[2] or env_id).entry_point
    return entry is ReceiveEnv or entry == f"{ReceiveEnv.__module__}:{ReceiveEnv.__name__}"


def _check_eval_suite(eval_suite: str, env_id: str, receive: bool) -> None:
    """``--eval-suite`` loads and is of the env's direction (a Receive suite for Receive-v0,
    a HandOver one otherwise); ``ValueError`` naming it."""
    if is_receive_suite(eval_suite) != receive:
        raise ValueError(
            f"--eval-suite {eval_suite}: a {'HandOver' if receive else 'Receive'} suite cannot "
            f"score a policy of {env_id}; give "
            f"{'standard-receive-v0 or heldout-receive-v0' if receive else 'a HandOver suite'}"
            ", or '' to skip the evaluation"
        )
    try:
        (load_receive_suite if receive else load_suite)(eval_suite)
    except ValueError as err:
        raise ValueError(f"--eval-suite: {err}") from None


def _check_env(
    algo: str,
    arch: list[int],
    env_id: str,
    env_kwargs: dict[str, Any],
    history: int = 1,
    grip_floor: bool | str = False,
) -> None:
    """Build the env once (and close it): a bad env argument or detector fails here; its
    spaces must be a policy contract's (a card of other spaces would not load); an action
    that commands the grip (``MultiDiscrete``) needs PPO (SB3's DQN takes a ``Discrete`` one
    only), and the network is bounded on that env's spaces."""
    try:
        env = make_env(env_id, **env_kwargs)
        contract = spaces_contract(env.observation_space, env.action_space)
        spaces = (env.observation_space, env.action_space)
        env.close()
    except (TypeError, ValueError, gym.error.Error) as err:
        message = " ".join(str(err).split())
        raise ValueError(f"--env-id {env_id} with --env-kwargs / --detector: {message}") from None
    if contract is None or (contract == "receive") != is_receive_env(env_id):
        raise ValueError(
            f"--env-id {env_id}: its spaces {spaces[0]} and {spaces[1]} are no policy "
            f"contract's ({', '.join(CONTRACTS)}, policies/policy_file.py): the policy "
            "would not load"
        )
    grip = contract != "release"
    if grip and algo != "ppo":
        raise ValueError(
            f"--algo {algo}: {env_id}'s action commands the grip (MultiDiscrete [arm, grip "
            "level]), which SB3's DQN does not take; use --algo ppo"
        )
    check_network_size(algo, arch, "--net-arch", contract, history)
    if grip_floor and contract != "grip":
        raise ValueError(
            f"--grip-floor: {env_id}'s action does not command HandOver's grip (contract "
            f"{contract!r}); the floor is a grip-commanding HandOver version's"
        )


def _add_training_options(p: argparse.ArgumentParser) -> None:
    """The algorithm, the envs, the detector, the network, the gates, the hyper-parameters."""
    p.add_argument("--algo", choices=sorted(DEFAULTS), default="ppo")
    p.add_argument("--timesteps", type=int, default=60_000, help="total env steps")
    p.add_argument(
        "--n-envs",
        type=int,
        default=None,
        help=f"vectorised envs (default {DEFAULT_N_ENVS} in-process ones with --envs 1, "
        "else the --envs value)",
    )
    p.add_argument(
        "--envs",
        type=int,
        default=1,
        metavar="N",
        help="1 (default): the envs step in this process (DummyVecEnv); N > 1: N envs, one per "
        f"worker subprocess (SubprocVecEnv, start method {SUBPROC_START_METHOD!r}), env i "
        "seeded seed + i",
    )
    p.add_argument("--seed", type=int, default=seed_range("training").seeds.start)
    p.add_argument("--detector", default="wpt-rvm", help="detector in the observation")
    p.add_argument(
        "--env-id", default=DEFAULT_ENV_ID, help=f"hand-over env to train on ({DEFAULT_ENV_ID})"
    )
    p.add_argument("--env-kwargs", default="{}", help="JSON object of extra env arguments")
    p.add_argument(
        "--conditions",
        choices=CONDITIONS,
        default="env",
        help="env (default): each episode the env's own draw; wide: drawn wider than the "
        "suites; wide-fast: wide, half of the episodes a fast partner with the most rings "
        "(evaluation/wide_training.py)",
    )
    p.add_argument("--net-arch", default="64,64", help="hidden layer sizes, comma-separated")
    p.add_argument(
        "--history",
        type=int,
        default=1,
        metavar="K",
        help="the network reads the last K observations, oldest first (default 1: the "
        "current one; policies/history.py), in training, in the warm start and when it acts",
    )
    _add_gate_options(p)
    _add_warm_start_options(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a hyper-parameter (JSON value), repeatable",
    )


def _add_gate_options(p: argparse.ArgumentParser) -> None:
    """The action gates: the stop gate, the release gate and what rides on it."""
    p.add_argument(
        "--stop-gate",
        type=float,
        default=3.0,
        help="no 'stop'/'retract' while the compensated force is <= this (N), in training and "
        "acting; "
        "a negative value disables the gate (HandOver only: Receive-v0 takes -1)",
    )
    p.add_argument(
        "--release-gate",
        type=float,
        default=-1.0,
        help="no 'release' (on a grip-commanding version: no grip level 0 before the robot "
        "has let go) while the partner carries less than this share of the object's "
        "weight, as the wrist measures it, in training and acting (e.g. "
        f"{LOAD_SHARE_GATE}, the detector-trigger's gate); default: no gate, as the bundled "
        "policy was trained",
    )
    p.add_argument(
        "--release-max-rise",
        type=float,
        default=-1.0,
        metavar="RISE",
        help="with --release-gate: hold a release in a period whose partner share rose more "
        "than RISE since the previous period (policies/learned.py gate_steady; graded-release "
        "uses 0.15), in training and acting; default: off",
    )
    p.add_argument(
        "--grip-floor",
        nargs="?",
        const=True,
        default=False,
        metavar="LAW",
        help="with --release-gate on a grip-commanding version: until the partner carries "
        "that share, a grip level too weak for the load the robot holds is raised to the "
        "weakest that holds it ('holds', the default LAW) or to graded-release's law "
        "('graded': 0.75 held + 1 N; policies/learned.py gate_grip_floor), in training and "
        "acting",
    )


def _add_warm_start_options(p: argparse.ArgumentParser) -> None:
    """The warm start's teacher, episodes, epochs and DAgger rounds."""
    p.add_argument(
        "--warm-start",
        default=None,
        metavar="POLICY",
        help="fit the model to this policy's episodes (a policy spec, e.g. graded-release; "
        "receive-scripted on Receive-v0) "
        "before training it: behaviour cloning of the actor, the critic fitted to the "
        "returns (evaluation/warm_start.py)",
    )
    p.add_argument(
        "--warm-start-episodes",
        type=int,
        default=300,
        help="demonstration episodes (training-block seeds seed + 5000 + i)",
    )
    p.add_argument("--warm-start-epochs", type=int, default=30, help="behaviour-cloning epochs")
    p.add_argument(
        "--warm-start-rounds",
        type=int,
        default=0,
        help="DAgger rounds after the teacher's episodes: as many episodes of the model's own, "
        "labelled by the teacher, each followed by a fit to all gathered (default 0)",
    )


def _add_output_options(p: argparse.ArgumentParser) -> None:
    """Where the zip, the checkpoints and the logs go; the card's evaluation suite."""
    p.add_argument(
        "--out",
        default="runs/policies/release.zip",
        help="output .zip path (with --sweep: the sweep folder, default runs/sweeps/<name>)",
    )
    p.add_argument(
        "--checkpoint-freq", type=int, default=20_000, help="checkpoint every N steps (0: off)"
    )
    p.add_argument(
        "--checkpoint-dir",
        default=None,
        help="checkpoint folder (default runs/checkpoints/<name of --out>)",
    )
    p.add_argument("--tensorboard", default=None, metavar="DIR", help="TensorBoard log folder")
    p.add_argument(
        "--eval-suite",
        default="quick",
        help="suite for the card's evaluation score ('' skips; a Receive suite such as "
        "standard-receive-v0 for Receive-v0)",
    )
    p.add_argument("--no-progress", action="store_true")


def _add_sweep_options(p: argparse.ArgumentParser) -> None:
    """A sweep file of trials instead of one training, and the Ray cluster to run it on."""
    p.add_argument(
        "--sweep",
        default=None,
        metavar="FILE",
        help="run the grid of a sweep file (JSON, see handover_gym.evaluation.sweep) as Ray "
        "Tune trials, one training each, and write a table of the trials; the options the "
        "file sets are refused beside it",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --sweep: address of an existing Ray cluster ('auto', 'ray://head:10001'); "
        "default: a local Ray started for the sweep",
    )


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym train-policy",
        description="Train a release policy for HandOver-v1 (or a grip policy for HandOver-v2, "
        "--env-id handover_gym/HandOver-v2, or a Receive-v0 policy, --env-id "
        "handover_gym/Receive-v0 --stop-gate -1 --eval-suite standard-receive-v0) with "
        "stable-baselines3.",
    )
    _add_training_options(p)
    _add_output_options(p)
    _add_sweep_options(p)
    return p


#: Single-run options that a sweep file sets: refused beside ``--sweep`` (argparse dests).
SWEEP_SETS = (
    "algo",
    "timesteps",
    "n_envs",
    "envs",
    "seed",
    "detector",
    "env_id",
    "env_kwargs",
    "net_arch",
    "history",
    "stop_gate",
    "release_gate",
    "grip_floor",
    "release_max_rise",
    "conditions",
    "set",
    "checkpoint_freq",
    "checkpoint_dir",
    "tensorboard",
    "eval_suite",
)


def _given(parser: argparse.ArgumentParser, raw: list[str], dests: tuple[str, ...]) -> list[str]:
    """Which of ``dests`` the command line gives (a default value given explicitly counts):
    argparse leaves alone an attribute the namespace holds already, so None stays None."""
    probe = parser.parse_args(raw, namespace=argparse.Namespace(**dict.fromkeys(dests)))
    return [d for d in dests if getattr(probe, d) is not None]


def _main_sweep(parser: argparse.ArgumentParser, args: argparse.Namespace, raw: list[str]) -> int:
    """``--sweep FILE``: validate, run the trials on Ray Tune, print the table's place."""
    conflicts = _given(parser, raw, SWEEP_SETS)
    try:
        if conflicts:
            options = ", ".join("--" + d.replace("_", "-") for d in conflicts)
            raise ValueError(f"--sweep sets {options} from the file: leave them out")
        sweep = load_sweep(args.sweep, ALGO_CLASSES, DEFAULTS)
        check_sweep_trials(sweep)
        out = Path(args.out) if _given(parser, raw, ("out",)) else Path("runs/sweeps") / sweep.name
        if out.suffix == ".zip":
            raise ValueError(f"--out with --sweep is a folder, got {str(out)!r}")
        import_tune()
        start = time.perf_counter()
        rows = run_sweep(sweep, out, train, address=args.address, verbose=int(not args.no_progress))
    except (ValueError, ImportError) as err:
        message = " ".join(str(err).split())
        print(f"handover-gym train-policy: error: {message}", file=sys.stderr)
        return 2
    failed = [r.trial for r in rows if r.error is not None]
    print(
        f"{len(rows)} trials in {time.perf_counter() - start:.1f} s; table: "
        f"{out / 'trials.md'} and {out / 'trials.json'}"
        + (f"; failed: {', '.join(failed)}" if failed else "")
    )
    return 1 if failed else 0


def _hyperparameters(algo: str, overrides: list[str]) -> dict[str, Any]:
    params = dict(DEFAULTS[algo])
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return params


def _prepare(
    built: set[str] | None = None, **a: Any
) -> tuple[int, dict[str, Any], dict[str, Any], list[int]]:
    """:func:`train`'s arguments ``a`` checked (:func:`check_train_arguments`): the number of
    envs, the env arguments (detector included), the hyper-parameters and the layer sizes.
    ``built`` remembers the env set-ups already built once (a sweep checks each once)."""
    if a["algo"] not in DEFAULTS:
        raise ValueError(f"unknown algorithm {a['algo']!r}; known: {', '.join(sorted(DEFAULTS))}")
    n_envs = _env_layout(a["envs"], a["n_envs"])
    if a["env_kwargs"] is not None and not isinstance(a["env_kwargs"], dict):
        raise ValueError(f"--env-kwargs must be a JSON object, got {a['env_kwargs']!r}")
    kwargs = {**(a["env_kwargs"] or {}), "detector": a["detector"]}
    hyper = a["hyperparameters"]
    if hyper is not None and not isinstance(hyper, dict):
        raise ValueError(f"hyperparameters must be a mapping, got {hyper!r}")
    params = dict(hyper if hyper is not None else DEFAULTS[a["algo"]])
    key = json.dumps([a["env_id"], kwargs], sort_keys=True, default=str)
    arch = check_train_arguments(
        a["algo"],
        a["timesteps"],
        n_envs,
        a["seed"],
        [64, 64] if a["net_arch"] is None else a["net_arch"],
        a["stop_gate"],
        a["release_gate"],
        params,
        a["out"],
        a["checkpoint_freq"],
        a["eval_suite"],
        a["env_id"],
        kwargs,
        build_env=built is None or key not in built,
        history=a["history"],
        grip_floor=a["grip_floor"],
        max_rise=a["release_max_rise"],
    )
    if built is not None:
        built.add(key)
    return n_envs, kwargs, params, arch


def check_sweep_trials(sweep: Any) -> None:
    """Check every trial of a sweep as :func:`train` would, before any trial starts: a
    missing eval suite, detector or env argument fails the sweep at once, not each trial
    after its training."""
    built: set[str] = set()
    defaults = {
        k: v.default for k, v in inspect.signature(train).parameters.items() if k != "command"
    }
    for index in range(len(sweep.points)):
        kwargs = {**defaults, **sweep.trial_kwargs(index), "out": "trial.zip"}
        try:
            _prepare(built, **kwargs)
        except ValueError as err:
            raise ValueError(f"sweep trial {index} {sweep.points[index]}: {err}") from None


def _vec_env(
    env_id: str,
    kwargs: dict[str, Any],
    n_envs: int,
    seed: int,
    envs: int,
    gates: dict[str, Any],
    conditions: str = "env",
    history: int = 1,
) -> Any:
    """The seeded vectorised envs: ``n_envs`` in this process, or one per worker subprocess
    when ``envs > 1``, each wrapped for its ``conditions``, in the action gates when a gate
    is set (``gates``: :func:`_wrap`'s ``gate``, ``release_gate``, ``grip_floor`` and
    ``max_rise``) and in the observation window when ``history > 1`` (:func:`_wrap`)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    subproc = envs > 1
    # the floor and the steady share need a release gate
    gated = gates["gate"] is not None or gates["release_gate"] is not None
    return make_vec_env(
        # in workers, a picklable module-level factory (same env as SB3 makes from the id)
        cast(Any, functools.partial(make_env, env_id)) if subproc else env_id,
        n_envs=n_envs,
        seed=seed,  # env i: action space seeded seed + i, reset(seed=seed + i) first
        env_kwargs=kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
        vec_env_kwargs={"start_method": SUBPROC_START_METHOD} if subproc else None,
        wrapper_class=cast(Any, _wrap),
        wrapper_kwargs={**gates, "gated": gated, "conditions": conditions, "history": history},
    )


def _wrap(
    env: gym.Env,
    gate: float | None,
    release_gate: float | None,
    gated: bool,
    conditions: str,
    history: int = 1,
    grip_floor: bool | str = False,
    max_rise: float | None = None,
) -> gym.Env:
    """One training env's wrappers: its conditions inside, then the action gates, the
    observation window (``history > 1``) outside."""
    env = wrap_conditions(env, conditions)
    env = ActionGates(env, gate, release_gate, grip_floor, max_rise) if gated else env
    return HistoryObservation(env, history) if history > 1 else env


def _callbacks(
    timesteps: int,
    progress: bool,
    checkpoint_freq: int,
    checkpoint_dir: str | Path | None,
    n_envs: int,
    out_path: Path,
) -> BaseCallback:
    """The progress bar and, when ``checkpoint_freq > 0``, the periodic checkpoints (under
    ``runs/checkpoints/<stem>`` unless ``checkpoint_dir`` is given)."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    callbacks: list[BaseCallback] = [TqdmCallback(timesteps, enabled=progress)]
    if checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, checkpoint_freq // n_envs),
                save_path=str(
                    checkpoint_dir
                    if checkpoint_dir is not None
                    else Path("runs") / "checkpoints" / out_path.stem
                ),
                name_prefix=out_path.stem,
            )
        )
    return CallbackList(callbacks)


def _card(
    model: BaseAlgorithm,
    out_path: Path,
    arch: list[int],
    activation: str,
    params: dict[str, Any],
    kwargs: dict[str, Any],
    n_envs: int,
    training_time: float,
    a: dict[str, Any],
    machine_info: dict[str, Any],
) -> dict[str, Any]:
    """The policy card of the zip saved at ``out_path`` (its network read back from the zip's
    weights); ``a`` holds :func:`train`'s arguments as called (the card records some as
    given), the others what :func:`_prepare` made of them, how long training took, on
    which machine (``machine_info``: CPU, CPUs usable, load average when training started)
    and on which env code (its ``env_code_digest`` when training started,
    :mod:`handover_gym.envs.provenance`)."""
    subproc = a["envs"] > 1
    weights = read_zip_member(
        read_regular_file(out_path, MAX_ZIP_BYTES, "policy file"),
        WEIGHTS_MEMBER,
        out_path,
        MAX_WEIGHTS_BYTES,
    )
    return {
        **network_fields(
            a["algo"],
            arch,
            activation,
            weights,
            spaces=(model.observation_space, model.action_space),
            history=a["history"],
        ),
        "stop_gate": a["stop_gate"],
        "release_gate": a["release_gate"],
        "grip_floor": a["grip_floor"],
        "release_max_rise": a["release_max_rise"],
        "training_conditions": conditions_card(a["conditions"]),
        "hyperparameters": params,
        "env_id": a["env_id"],
        "env_kwargs": {k: v for k, v in kwargs.items() if k != "detector"},
        "detector": a["detector"],
        "seed": a["seed"],
        "n_envs": n_envs,
        "vec_env": "SubprocVecEnv" if subproc else "DummyVecEnv",
        "start_method": SUBPROC_START_METHOD if subproc else None,
        "total_timesteps": a["timesteps"],
        "training_time_s": round(training_time, 2),
        "steps_per_second": round(a["timesteps"] / training_time, 1),
        "machine": {k: v for k, v in machine_info.items() if k != "env_code_digest"},
        "env_code_digest": machine_info["env_code_digest"],
        "versions": package_versions(),
        "command": ["handover-gym", "train-policy", *(a["command"] or [])],
        "evaluation": None,
    }


def train(
    algo: str = "ppo",
    timesteps: int = 60_000,
    n_envs: int | None = None,
    seed: int = 0,
    detector: str | None = "wpt-rvm",
    env_kwargs: dict[str, Any] | None = None,
    net_arch: list[int] | None = None,
    history: int = 1,
    stop_gate: float | None = 3.0,
    release_gate: float | None = None,
    grip_floor: bool | str = False,
    release_max_rise: float | None = None,
    conditions: str = "env",
    hyperparameters: dict[str, Any] | None = None,
    out: str | Path = "runs/policies/release.zip",
    checkpoint_freq: int = 20_000,
    checkpoint_dir: str | Path | None = None,
    tensorboard: str | None = None,
    eval_suite: str | None = "quick",
    progress: bool = True,
    env_id: str = DEFAULT_ENV_ID,
    command: list[str] | None = None,
    envs: int = 1,
    warm_start: str | None = None,
    warm_start_episodes: int = 300,
    warm_start_epochs: int = 30,
    warm_start_rounds: int = 0,
) -> Path:
    """Train and save a policy zip plus its JSON card; return the zip path.

    See ``handover-gym train-policy --help`` for the meaning of the arguments. ``envs`` is
    ``--envs``: 1 steps ``n_envs`` envs (default 4) in this process with ``DummyVecEnv``; N > 1
    steps N envs, one per worker subprocess, with ``SubprocVecEnv`` (start method
    :data:`SUBPROC_START_METHOD`); ``n_envs`` must then be None or N. Either way env ``i`` is
    seeded ``seed + i`` at its first reset and carries the same Monitor and action-gate wrappers.
    ``conditions`` is ``--conditions`` (:data:`~handover_gym.evaluation.wide_training.CONDITIONS`).
    ``warm_start`` names a teacher policy (a policy spec, e.g. ``"graded-release"``) whose
    ``warm_start_episodes`` episodes the model is fitted to for ``warm_start_epochs`` epochs
    before PPO trains it, then ``warm_start_rounds`` times as many episodes of the model's
    own, labelled by the teacher (DAgger; :mod:`handover_gym.evaluation.warm_start`).
    """
    given = dict(locals())  # the arguments as called, before any other local is bound
    import torch

    # everything is checked before anything is built or written (as check_sweep_trials does)
    n_envs, kwargs, params, arch = _prepare(
        **{k: v for k, v in given.items() if k not in _NOT_PREPARED}
    )
    teacher = _teacher(warm_start, warm_start_episodes, warm_start_rounds, seed, env_id)
    check_conditions(conditions)
    torch.set_num_threads(1)
    out_path = Path(out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    activation = DEFAULT_ACTIVATION[algo]  # SB3's MlpPolicy default, written down in the card
    gates = {
        "gate": stop_gate,
        "release_gate": release_gate,
        "grip_floor": grip_floor,
        "max_rise": release_max_rise,
    }
    vec = _vec_env(env_id, kwargs, n_envs, seed, envs, gates, conditions, history)
    try:  # the env workers stop also when training fails
        model = _model(algo, vec, seed, tensorboard, arch, activation, params)
        training_time, machine_info, warm = _learn(model, teacher, kwargs, given, n_envs, out_path)
    finally:
        vec.close()
    _save(
        model,
        out_path,
        eval_suite,
        warm,
        (arch, activation, params, kwargs, n_envs, training_time, given, machine_info),
    )
    return out_path


def _save(
    model: BaseAlgorithm,
    out_path: Path,
    eval_suite: str | None,
    warm: dict[str, Any] | None,
    card_args: tuple[Any, ...],
) -> None:
    """Save the zip and its card (:func:`_card` of ``card_args``, the warm start's figures
    in it), check that the file loads the way users load it (no unpickling), and score it on
    ``eval_suite`` into the card."""
    model.save(str(out_path))
    card = _card(model, out_path, *card_args)
    card["warm_start"] = warm
    _write_card(out_path, card)
    LearnedPolicy.load(out_path)
    if eval_suite:
        card["evaluation"] = evaluate(out_path, eval_suite)
        _write_card(out_path, card)


def _learn(
    model: BaseAlgorithm,
    teacher: Any,
    kwargs: dict[str, Any],
    a: dict[str, Any],
    n_envs: int,
    out_path: Path,
) -> tuple[float, dict[str, Any], dict[str, Any] | None]:
    """The warm start (with a ``teacher``), then the training (``a``: :func:`train`'s
    arguments): how long the training took, the machine and env code it started on, and the
    warm start's figures (None without one)."""
    callback = _callbacks(
        a["timesteps"], a["progress"], a["checkpoint_freq"], a["checkpoint_dir"], n_envs, out_path
    )
    machine_info = {**machine(), "env_code_digest": code_digest_for(a["env_id"])}  # at the start
    warm = None if teacher is None else _warm_start(model, teacher, a["env_id"], kwargs, a)
    start = time.perf_counter()
    model.learn(total_timesteps=a["timesteps"], callback=callback)
    return time.perf_counter() - start, machine_info, warm


#: :func:`train`'s arguments that :func:`_prepare` does not check.
_NOT_PREPARED = (
    "command",
    "warm_start",
    "warm_start_episodes",
    "warm_start_epochs",
    "warm_start_rounds",
)


def _model(
    algo: str,
    vec: Any,
    seed: int,
    tensorboard: str | None,
    arch: list[int],
    activation: str,
    params: dict[str, Any],
) -> BaseAlgorithm:
    """The SB3 model on ``vec`` with an ``MlpPolicy`` of ``arch`` and ``activation``."""
    return ALGO_CLASSES[algo](
        "MlpPolicy",
        vec,
        seed=seed,
        device="cpu",
        verbose=0,
        tensorboard_log=tensorboard,
        policy_kwargs={"net_arch": arch, "activation_fn": activation_class(activation)},
        **params,
    )


def _teacher(spec: str | None, episodes: int, rounds: int, seed: int, env_id: str) -> Any:
    """The warm start's teacher built from its policy spec (None without a warm start); the
    episode count, rounds and seeds checked (:mod:`handover_gym.evaluation.warm_start`). It
    must be a policy of ``env_id``'s direction (a Receive policy for Receive-v0) that acts on
    the observation alone (no ``observe_info``: the demonstrations feed it no truth)."""
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 0 <= rounds <= 20:
        raise ValueError(f"warm-start rounds must be an int in [0, 20], got {rounds!r}")
    if spec is None:
        if rounds:
            raise ValueError("warm-start rounds need a warm-start teacher (--warm-start)")
        return None
    from handover_gym.evaluation import warm_start
    from handover_gym.policies import make_policy, parse_policy_spec

    warm_start.check_counts(episodes, seed)
    warm_start.check_counts(episodes * (1 + rounds), seed)
    from handover_gym.policies.receive import RECEIVE_POLICIES

    name, policy_kwargs = parse_policy_spec(spec)
    receive = is_receive_env(env_id)
    if (name in RECEIVE_POLICIES) != receive:
        known = sorted(RECEIVE_POLICIES) if receive else "the HandOver policies"
        raise ValueError(
            f"--warm-start {spec}: not a policy of {env_id} (its teacher must be one of {known})"
        )
    teacher = make_policy(name, **policy_kwargs)
    if hasattr(teacher, "observe_info"):
        raise ValueError(
            f"--warm-start {spec}: it reads the truth (observe_info), which the demonstrations "
            "do not feed it; a teacher acts on the observation alone"
        )
    return teacher


def _warm_start(
    model: BaseAlgorithm,
    teacher: Any,
    env_id: str,
    kwargs: dict[str, Any],
    a: dict[str, Any],
) -> dict[str, Any]:
    """Fit ``model`` to the teacher's demonstrations, then to ``warm_start_rounds`` rounds of
    its own episodes labelled by the teacher (``a``: :func:`train`'s arguments: the episodes
    per round, epochs, rounds, seed and gates); the figures the card records, per round."""
    from handover_gym.evaluation import warm_start

    demo = {
        "episodes": a["warm_start_episodes"],
        "epochs": a["warm_start_epochs"],
        "rounds": a["warm_start_rounds"],
        "seed": a["seed"],
    }
    stop_gate, release_gate = a["stop_gate"], a["release_gate"]
    env = make_env(env_id, **kwargs)
    gamma = float(getattr(model, "gamma", 0.99))
    rounds: list[dict[str, Any]] = []
    demos = None
    try:
        for r in range(demo["rounds"] + 1):
            new = warm_start.collect_demonstrations(
                env,
                teacher,
                demo["episodes"],
                demo["seed"],
                gamma=gamma,
                stop_gate=stop_gate,
                release_gate=release_gate,
                grip_floor=a["grip_floor"],
                max_rise=a["release_max_rise"],
                student=model if r > 0 else None,
                first_episode=r * demo["episodes"],
                history=a["history"],
            )
            demos = new if demos is None else warm_start.merge(demos, new)
            fit = warm_start.pretrain(model, demos, epochs=demo["epochs"], seed=demo["seed"] + r)
            rounds.append(
                {
                    "played_by": "student" if r > 0 else "teacher",
                    "seeds": list(new.seeds),
                    "outcomes": new.outcomes,
                    "seconds": round(new.seconds, 1),
                    "fit": fit,
                }
            )
    finally:
        env.close()
    return {
        "episodes_per_round": demo["episodes"],
        "epochs": demo["epochs"],
        "rounds": rounds,
        "teacher": a["warm_start"],
    }


def _write_card(zip_path: Path, card: dict[str, Any]) -> None:
    atomic_write(card_path(zip_path), (json.dumps(card, indent=2) + "\n").encode())


def evaluate(zip_path: str | Path, suite_name: str) -> dict[str, Any]:
    """Score a saved policy on a suite with the benchmark runner (for the card); a Receive
    suite with Receive's runner (:func:`~handover_gym.evaluation.receive.receive_scores`)."""
    if is_receive_suite(suite_name):
        receive_suite = load_receive_suite(suite_name)
        played = run_receive_suite(
            receive_suite, "receive-learned", policy=load_receive_policy(zip_path)
        )
        return {
            "suite": receive_suite["name"],
            "suite_version": receive_suite.get("version"),
            **_receive_scores(played),
        }
    suite = load_suite(suite_name)
    spec = PolicySpec("learned", {"path": str(zip_path)})
    with tempfile.TemporaryDirectory() as tmp:
        results = Path(tmp) / "eval.jsonl"
        run_suite(suite, spec, results, progress=False)
        _, rows = read_results(results)
    s = summarise(rows)
    scores = {
        "suite": suite.name,
        "suite_version": suite.version,
        "n": s.n,
        "success": s.success.rate,
        "false_positive_release": s.false_positive_release.rate,
        "median_release_delay": None if s.release_delay.n == 0 else s.release_delay.median,
        "dropped": s.dropped.rate,
        "median_release_complete_from_contact": (
            None
            if s.release_complete_from_contact.n == 0
            else s.release_complete_from_contact.median
        ),
    }
    return scores


def _receive_scores(results: list[ReceiveResult]) -> dict[str, Any]:
    """A Receive suite's figures for the card: the statuses' rates, the median time from the
    giver's release to the retraction (s) and the largest tug of war (N)."""
    n = len(results)
    delays = [r.release_to_retract for r in results if r.release_to_retract is not None]
    return {
        "n": n,
        "success": sum(r.success for r in results) / n,
        **{
            key: sum(r.outcome == key for r in results) / n
            for key in ("hand_contact", "dropped", "timeout")
        },
        "median_release_to_retract": float(np.median(delays)) if delays else None,
        "tug_peak_max": max(r.tug_peak for r in results),
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``handover-gym train-policy``."""
    raw = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    args = parser.parse_args(raw)
    if args.sweep is not None:
        return _main_sweep(parser, args, raw)
    if args.address is not None:
        print("handover-gym train-policy: error: --address needs --sweep", file=sys.stderr)
        return 2
    try:
        env_kwargs = json.loads(args.env_kwargs)
        if not isinstance(env_kwargs, dict):
            raise ValueError("--env-kwargs must be a JSON object")
        try:
            net_arch = [int(x) for x in args.net_arch.split(",") if x.strip()]
        except ValueError:
            raise ValueError(
                f"--net-arch must be comma-separated layer sizes, got {args.net_arch!r}"
            ) from None
        params = _hyperparameters(args.algo, args.set)
        if ":" in args.env_id:
            # a module named on the command line is the user's own: import it (and register
            # its env) as gymnasium.make would; ids from files are never imported
            try:
                importlib.import_module(args.env_id.partition(":")[0])
            except ImportError as err:
                raise ValueError(f"--env-id {args.env_id}: {err}") from None
    except ValueError as err:
        print(f"handover-gym train-policy: error: {err}", file=sys.stderr)
        return 2
    path = train(
        algo=args.algo,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        envs=args.envs,
        env_id=args.env_id,
        seed=args.seed,
        detector=args.detector or None,
        env_kwargs=env_kwargs,
        net_arch=net_arch,
        history=args.history,
        stop_gate=None if args.stop_gate < 0 else args.stop_gate,
        release_gate=None if args.release_gate < 0 else args.release_gate,
        grip_floor=args.grip_floor,
        release_max_rise=None if args.release_max_rise < 0 else args.release_max_rise,
        conditions=args.conditions,
        hyperparameters=params,
        out=args.out,
        checkpoint_freq=args.checkpoint_freq,
        checkpoint_dir=args.checkpoint_dir,
        tensorboard=args.tensorboard,
        eval_suite=args.eval_suite or None,
        progress=not args.no_progress,
        command=raw,
        warm_start=args.warm_start,
        warm_start_episodes=args.warm_start_episodes,
        warm_start_epochs=args.warm_start_epochs,
        warm_start_rounds=args.warm_start_rounds,
    )
    card = json.loads(card_path(path).read_text())
    print(f"saved {path} and {card_path(path).name}")
    print(f"training time {card['training_time_s']:.1f} s; evaluation: {card['evaluation']}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
