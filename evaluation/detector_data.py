"""Labelled wrench windows recorded from HandOver-v0 with the paper's protocol, and
``handover-gym make-dataset``.

The paper protocol (``--protocol paper``) follows the LAAS paper (``docs/design.md``); the
window format, labels and files are :mod:`handover_gym.detectors.dataset` (which never imports
the envs):

* ``grasp``: partners with a firm grasp, no obstacle; the window ends :data:`GRASP_LAG` after
  the secure grasp (the load has been taken);
* ``collision``: partners bumping into the object (and obstacles in the way, when they are hit
  first); the window ends :data:`COLLISION_LAG` after the first collision;
* ``noise``: half event windows of the same episodes shifted by one of
  :data:`ENV_NOISE_SHIFTS`, half windows at random times of episodes where nobody comes.

The robot never releases: it continues, and stops once a collision has happened, so a secure
grasp is followed by a pull on a robot that keeps hold. Train and test windows come from
disjoint episodes; every episode seed is drawn from ``numpy.random.default_rng(seed)`` and
stored with its scenario in the metadata, with the ``env_code_digest``
(:func:`handover_gym.envs.provenance.env_code_digest`) of the code that made the recordings.

``--protocol loop`` (the default, as for ``train-detector``: what the bundled detector learns
from) records HandOver-v1 episodes instead, with every decision of the env's streaming detector
labelled from the ground truth (:mod:`handover_gym.evaluation.detector_loop`); ``paper`` is the
paper's protocol above, on HandOver-v0 (:data:`ENV_ID`), which the paper-table commands use.

Examples::

    handover-gym make-dataset --train-episodes 200 --test-episodes 100 --out data/loop-dataset
    handover-gym make-dataset --protocol paper --out data/detector-dataset   # 639 + 240 windows
    handover-gym make-dataset --protocol paper --source synthetic --out /tmp/synthetic
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.detectors.dataset import (
    CLASSES,
    DATASET_PACKAGES,
    WindowDataset,
    make_synthetic_dataset,
    save_dataset,
)
from handover_gym.detectors.fileio import package_versions
from handover_gym.detectors.recording import save_loop_dataset
from handover_gym.envs.provenance import env_code_digest
from handover_gym.envs.spaces import Action

__all__ = [
    "COLLISION_LAG",
    "ENV_ID",
    "ENV_NOISE_SHIFTS",
    "GRASP_LAG",
    "Episode",
    "cut_window",
    "main",
    "make_dataset",
    "make_env_dataset",
    "record_episode",
]

#: The env of the paper protocol: the paper's tables are reproduced on HandOver-v0, apart from
#: the default env of the other commands (:data:`handover_gym.envs.DEFAULT_ENV_ID`).
ENV_ID = "handover_gym/HandOver-v0"
#: Reaction moments relative to the ground-truth event times (s). HandOver-v0 dates the
#: secure grasp back to the start of a sustained secure grip, when the partner's fingers have
#: just closed; the partner then takes the load over 0.1-0.35 s (measured on the scene: F rises
#: from ~+0.12 s and levels off by ~+0.2-0.35 s). The robot should release once the load is
#: taken, so grasp windows end 0.25 s after the secure-grasp time (the paper's mean reaction
#: delay was 0.37 s); collision windows end one control period (20 ms) after the first
#: collision contact, when the impact is in the signal.
GRASP_LAG = 0.25
COLLISION_LAG = 0.02
#: Shifts (s) of the "wrong moment" event windows in recorded data.
#: Multiples of 0.05 s up to 0.5 s both ways: the longer negative shifts cover the partner's
#: first contact and closing before the secure grasp, which must not read as a grasp.
ENV_NOISE_SHIFTS: tuple[float, ...] = tuple(
    round(0.05 * k, 2) for k in (*range(-10, 0), *range(1, 11))
)
#: Sample rate (Hz) of the env's wrist F/T samples (one per 1 ms physics step).
SAMPLE_RATE_HZ = 1000.0


class Episode(NamedTuple):
    """The wrench stream of one recorded episode."""

    stream: NDArray[np.float64]  # (n, 6) compensated wrench, 1 kHz
    t0: float  # time (s) of stream[0]
    truth: dict[str, Any]
    scenario: dict[str, Any]
    seed: int


def record_episode(env: Any, seed: int, max_steps: int = 1000) -> Episode:
    """Run one HandOver-v0 episode with a never-release robot; keep the wrench stream.

    The robot continues (:attr:`Action.CONTINUE`) and stops (:attr:`Action.STOP`) once a
    collision has happened; it never opens the gripper.

    Parameters
    ----------
    env : gymnasium.Env
        A HandOver-v0 env.
    seed : int
        ``reset`` seed.
    max_steps : int, default 1000
        Env steps at most.

    Returns
    -------
    Episode
    """
    _, info = env.reset(seed=int(seed))
    scenario = info.get("scenario", {})
    chunks, times = [], []
    for _ in range(max_steps):
        action = Action.STOP if info["truth"]["collision_times"] else Action.CONTINUE
        _, _, terminated, truncated, info = env.step(int(action))
        chunks.append(np.asarray(info["ft"], dtype=np.float64))
        times.append(float(info["ft_time"][0]))
        if terminated or truncated:
            break
    stream = np.concatenate(chunks)
    return Episode(stream, times[0], dict(info["truth"]), dict(scenario), int(seed))


def cut_window(ep: Episode, t_end: float, n: int) -> NDArray[np.float64] | None:
    """The n-sample window of ``ep`` whose last sample is at ``t_end`` (s); None if it does
    not fit in the stream."""
    end = round((t_end - ep.t0) * SAMPLE_RATE_HZ)
    if end < n - 1 or end >= len(ep.stream):
        return None
    return ep.stream[end - n + 1 : end + 1]


class _Recorder:
    """Accumulates windows, their labels and the episodes they come from."""

    def __init__(self, rng: np.random.Generator, total: int, progress: bool) -> None:
        import gymnasium as gym
        from tqdm import tqdm

        self.rng = rng
        self.envs = {
            "grasp": gym.make(ENV_ID, behaviours=["firm_grasp"], obstacles=["none"]),
            "collision": gym.make(ENV_ID, behaviours=["bump"]),
            "noise": gym.make(ENV_ID, behaviours=["none"], obstacles=["none"]),
        }
        self.windows: list[NDArray[np.float64]] = []
        self.labels: list[str] = []
        self.split: list[str] = []
        self.episode_ids: list[int] = []
        self.shifts: list[float] = []
        self.episodes: list[dict[str, Any]] = []
        self.skipped = 0
        self.bar = tqdm(total=total, desc="windows", disable=not progress or None, unit="win")

    def add(self, w: NDArray[np.float64], label: str, part: str, ep_id: int, shift: float) -> None:
        self.windows.append(np.array(w))
        self.labels.append(label)
        self.split.append(part)
        self.episode_ids.append(ep_id)
        self.shifts.append(shift)
        self.bar.update(1)

    def new_episode(self, kind: str) -> tuple[Episode, int]:
        ep = record_episode(self.envs[kind], int(self.rng.integers(2**31 - 1)))
        self.episodes.append({"kind": kind, "seed": ep.seed, "scenario": ep.scenario})
        return ep, len(self.episodes) - 1

    def events(self, part: str, n_per: int, n_samples: int) -> None:
        """``n_per`` grasp and collision windows of ``part``, and half as many shifted ones."""
        shifted: list[tuple[NDArray[np.float64], int, float]] = []
        for label in ("grasp", "collision"):
            got = 0
            while got < n_per:
                ep, ep_id = self.new_episode(label)
                if label == "grasp":
                    t_event, lag = ep.truth.get("secure_grasp_time"), GRASP_LAG
                else:
                    times = ep.truth.get("collision_times") or []
                    t_event, lag = (times[0] if times else None), COLLISION_LAG
                w = None if t_event is None else cut_window(ep, t_event + lag, n_samples)
                if w is None:
                    self.skipped += 1
                    continue
                self.add(w, label, part, ep_id, 0.0)
                got += 1
                shift = float(self.rng.choice(ENV_NOISE_SHIFTS))
                ws = cut_window(ep, t_event + lag + shift, n_samples)  # type: ignore[operator]
                if ws is not None:
                    shifted.append((ws, ep_id, shift))
        n_shift = min(len(shifted), n_per // 2)
        for i in self.rng.choice(len(shifted), size=n_shift, replace=False):
            self.add(shifted[i][0], "noise", part, shifted[i][1], shifted[i][2])
        self.quiet(part, n_per - n_shift, n_samples)

    def quiet(self, part: str, n: int, n_samples: int) -> None:
        """``n`` noise windows at random times of episodes where nobody comes."""
        got = 0
        while got < n:
            ep, ep_id = self.new_episode("noise")
            t_first = ep.t0 + n_samples / SAMPLE_RATE_HZ
            t_last = ep.t0 + (len(ep.stream) - 1) / SAMPLE_RATE_HZ
            for t_end in self.rng.uniform(t_first, t_last, size=min(3, n - got)):
                w = cut_window(ep, float(t_end), n_samples)
                if w is not None:
                    self.add(w, "noise", part, ep_id, float("nan"))
                    got += 1

    def close(self) -> None:
        self.bar.close()
        for env in self.envs.values():
            env.close()


def make_env_dataset(
    n_train_per_class: int = 213,
    n_test_per_class: int = 80,
    seed: int = 0,
    n_samples: int = 1024,
    progress: bool = True,
) -> WindowDataset:
    """Windows recorded from HandOver-v0 following the paper's protocol (module docstring).

    Parameters
    ----------
    n_train_per_class, n_test_per_class : int, default 213, 80
        Windows per class (the paper's split); at least 1 and 0.
    seed : int, default 0
        Seed of the generator that draws every episode seed and cut.
    n_samples : int, default 1024
        Window length (1 kHz samples).
    progress : bool, default True
        Show a progress bar.

    Returns
    -------
    WindowDataset
        ``arrays`` holds ``episode`` (index into ``meta["episodes"]``) and ``shift`` (s; NaN
        for windows of quiet episodes) per window.

    Raises
    ------
    ValueError
        Counts out of range.
    """
    if int(n_train_per_class) < 1 or int(n_test_per_class) < 0:
        raise ValueError(
            f"need >= 1 training and >= 0 test windows per class, got "
            f"n_train_per_class={n_train_per_class!r}, n_test_per_class={n_test_per_class!r}"
        )
    rng = np.random.default_rng(seed)
    rec = _Recorder(rng, 3 * (n_train_per_class + n_test_per_class), progress)
    try:
        for part, n_per in (("train", n_train_per_class), ("test", n_test_per_class)):
            rec.events(part, n_per, n_samples)
    finally:
        rec.close()
    labels, split = np.asarray(rec.labels), np.asarray(rec.split)
    counts = {
        part: {c: int(np.sum((labels == c) & (split == part))) for c in CLASSES}
        for part in ("train", "test")
    }
    meta = {
        "source": "env",
        "env_id": ENV_ID,
        "env_code_digest": env_code_digest(),
        "seed": seed,
        "n_samples": n_samples,
        "sample_rate_hz": SAMPLE_RATE_HZ,
        "classes": list(CLASSES),
        "grasp_lag_s": GRASP_LAG,
        "collision_lag_s": COLLISION_LAG,
        "noise_shifts_s": list(ENV_NOISE_SHIFTS),
        "robot": "never releases; continue, stop after a collision",
        "episodes": rec.episodes,
        "skipped_episodes": rec.skipped,
        "counts": counts,
        "versions": package_versions(DATASET_PACKAGES),
    }
    arrays = {
        "episode": np.asarray(rec.episode_ids, dtype=np.int64),
        "shift": np.asarray(rec.shifts, dtype=np.float64),
    }
    return WindowDataset(np.asarray(rec.windows), labels, split, meta, MappingProxyType(arrays))


def make_dataset(
    source: str, n_train_per_class: int = 213, n_test_per_class: int = 80, seed: int = 0
) -> WindowDataset:
    """``"env"`` (:func:`make_env_dataset`) or ``"synthetic"`` windows."""
    makers: dict[str, Callable[..., WindowDataset]] = {
        "env": make_env_dataset,
        "synthetic": make_synthetic_dataset,
    }
    if source not in makers:
        raise ValueError(f"source must be 'env' or 'synthetic', got {source!r}")
    return makers[source](n_train_per_class, n_test_per_class, seed)


def add_dataset_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """The options that choose and size a dataset (shared by the detector commands)."""
    parser.add_argument("--source", choices=("env", "synthetic"), default="env")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--train-per-class", type=_positive, default=213, metavar="N")
    parser.add_argument("--test-per-class", type=_non_negative, default=80, metavar="N")


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _non_negative(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """``handover-gym make-dataset``: record labelled windows and write ``.npz`` + ``.json``."""
    parser = argparse.ArgumentParser(
        prog="handover-gym make-dataset",
        description="Record whole HandOver-v1 episodes with every streaming decision labelled "
        "(--protocol loop, the default), or labelled force/torque windows from HandOver-v0 "
        "with the paper's protocol (--protocol paper; or synthetic ones).",
    )
    parser.add_argument("--out", default="detector-dataset", help="output stem (.npz/.json)")
    parser.add_argument(
        "--protocol",
        choices=("loop", "paper", "receive-loop"),
        default="loop",
        help="loop (default, what the bundled detector learns from): HandOver-v1 decisions in "
        "the loop; paper: the paper's protocol, HandOver-v0 windows (Tables 1-2); "
        "receive-loop: Receive-v0 decisions in its loop (evaluation/receive_loop.py)",
    )
    add_dataset_arguments(parser)
    loop = parser.add_argument_group("--protocol loop")
    loop.add_argument("--train-episodes", type=_non_negative, default=200, metavar="N")
    loop.add_argument("--test-episodes", type=_non_negative, default=100, metavar="N")
    loop.add_argument(
        "--no-randomise",
        action="store_true",
        help="record the env's nominal scenarios (no domain randomisation)",
    )
    args = parser.parse_args(list(argv) if argv is not None else None)
    if args.protocol in ("loop", "receive-loop"):
        return _main_loop(parser, args)
    data = make_dataset(args.source, args.train_per_class, args.test_per_class, args.seed)
    try:
        path = save_dataset(args.out, data)
    except OSError as exc:
        print(f"handover-gym make-dataset: cannot write {args.out}: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({len(data.labels)} windows)")
    return 0


def _main_loop(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """``make-dataset --protocol loop`` (or ``receive-loop``): record, write, print the
    decisions per label/part."""
    if args.source != "env":
        parser.error(
            f"--protocol {args.protocol} records the env; --source synthetic needs --protocol paper"
        )
    if args.train_episodes + args.test_episodes < 1:
        parser.error(f"--protocol {args.protocol} needs at least one episode (--train-episodes N)")
    from .detector_train import recordings  # the training path's first stage

    ds = recordings(
        train_episodes=args.train_episodes,
        test_episodes=args.test_episodes,
        seed=args.seed,
        randomise=not args.no_randomise,
        protocol=args.protocol,
    )
    try:
        path = save_loop_dataset(args.out, ds)
    except OSError as exc:
        print(f"handover-gym make-dataset: cannot write {args.out}: {exc}", file=sys.stderr)
        return 2
    n = ds.meta["n_episodes"]
    print(f"wrote {path} ({n['train']} train + {n['test']} test episodes)")
    labels = (*ds.classes, "ignored")
    print(f"{'part':<6}" + "".join(f"{c:>11}" for c in labels))
    for part, counts in ds.meta["counts"].items():
        print(f"{part:<6}" + "".join(f"{counts[c]:>11}" for c in labels))
    return 0
