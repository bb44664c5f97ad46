"""``handover-gym train-detector``: the one detector-training path, and the command.

The path (``--protocol loop``, the default; the bundled ``detectors/models/wpt-rvm``), one
function a stage, called in this order by :func:`train_loop_model`:

1. **record** (:func:`recordings`): HandOver-v1 episodes recorded in the streaming loop
   (:mod:`handover_gym.evaluation.detector_loop`, seeded, split by scenario seed), or a saved
   recording loaded and checked against the current env code;
2. **fit candidates** (:func:`training_windows`, :func:`fit_candidates`): every candidate of
   the LAAS family (:data:`~handover_gym.evaluation.detector_inloop.CANDIDATES`) fitted on the
   same class-balanced training windows (:func:`~handover_gym.detectors.train.fit_detector`);
3. **choose in the loop** (:func:`choose_in_loop`): each scored on held-out recordings and
   held-out trigger episodes (:func:`~handover_gym.evaluation.detector_inloop.score_in_loop`),
   the one :func:`~handover_gym.evaluation.detector_inloop.choose` picks kept;
4. **card** (:func:`model_card`): what it is, how it was chosen (the whole selection table),
   on what data (``env_code_digest`` of the env code that recorded it) and how long training
   took.

``--protocol receive-loop`` is the same path for Receive-v0's own events (*released*,
*collision*, *noise*; the bundled ``detectors/models/receive-wpt-rvm``):
:mod:`handover_gym.evaluation.receive_detector`.

``--protocol paper`` is the paper's window protocol on HandOver-v0 recordings
(:mod:`handover_gym.evaluation.detector_data`), the paper pipeline fitted on the 639 training
windows (:func:`~handover_gym.detectors.train.fit_paper_model`, the same
:func:`~handover_gym.detectors.train.fit_detector`).

The same seed and library versions give the same ``.npz`` byte for byte; the ``.json`` card
differs between runs only in its ``training_seconds`` / ``fit_seconds``.

Examples::

    handover-gym train-detector                      # the bundled model (loop protocol)
    handover-gym train-detector --loop-dataset data/loop.npz --out /tmp/wpt-rvm
    handover-gym train-detector --protocol paper --source synthetic --out /tmp/paper-rvm

While the scene code is developed, recordings (and so the model) change with it: the card
records ``env_code_digest`` of the code that made its data.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

from handover_gym.detectors.dataset import WindowDataset, data_hash, load_dataset, save_dataset
from handover_gym.detectors.model_io import save_detector
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.recording import LoopDataset, load_loop_dataset, save_loop_dataset
from handover_gym.detectors.train import (
    BUNDLED_STEM,
    fit_detector,
    fit_paper_model,
    model_metadata,
)

from .detector_data import add_dataset_arguments, make_dataset
from .detector_loop import check_env_digest, record_loop_dataset

__all__ = [
    "LOOP_COUNTS",
    "LOOP_DEFAULTS",
    "MOUNT_CHOICES",
    "MOUNT_LEVER_M",
    "MOUNT_STREAM",
    "MOUNT_TWIST_DEG",
    "choose_in_loop",
    "fit_candidates",
    "main",
    "model_card",
    "randomise_mount",
    "rebuild_command",
    "recordings",
    "train_loop_model",
    "training_windows",
]

#: Defaults of the loop protocol: recorded episodes, training windows per event class
#: (collision, grasp), noise windows and how many of them from after the first contact
#: (:data:`~handover_gym.evaluation.detector_inloop.TRAIN_COUNTS`, ``CONTACT_NOISE``), held-out
#: trigger episodes used for the choice, the seed of everything.
LOOP_DEFAULTS: dict[str, int] = {
    "train_episodes": 240,
    "test_episodes": 120,
    "per_class": 213,
    "noise": 900,
    "contact_noise": 600,
    "trigger_episodes": 100,
    "seed": 0,
}


#: The loop protocol's count options (``--train-episodes`` ...), each >= 1.
LOOP_COUNTS = (
    "train_episodes",
    "test_episodes",
    "per_class",
    "noise",
    "contact_noise",
    "trigger_episodes",
)


def rebuild_command(args: argparse.Namespace, data: WindowDataset) -> str:
    """The command that remakes a paper-protocol model from scratch (a cached dataset made by
    ``make-dataset`` with a seed is remade by that seed; its hash is in the metadata)."""
    source = data.meta.get("source", args.source) if args.dataset else args.source
    seed = data.meta.get("seed", args.seed) if args.dataset else args.seed
    if source in ("env", "synthetic") and seed is not None:
        return f"handover-gym train-detector --protocol paper --source {source} --seed {seed}"
    return f"handover-gym train-detector --protocol paper --dataset {args.dataset}"


def recordings(
    loop_dataset: str | None = None,
    *,
    train_episodes: int = LOOP_DEFAULTS["train_episodes"],
    test_episodes: int = LOOP_DEFAULTS["test_episodes"],
    seed: int = LOOP_DEFAULTS["seed"],
    randomise: bool = True,
    save_loop: str | None = None,
    progress: bool = True,
    protocol: str = "loop",
) -> LoopDataset:
    """Stage 1, record: the loop recordings, loaded from ``loop_dataset`` (refused if another
    env code made them, or another protocol) or recorded (domain randomisation unless
    ``randomise`` is False) and written to ``save_loop`` if given. ``protocol``: ``"loop"``
    (HandOver-v1) or ``"receive-loop"`` (Receive-v0,
    :mod:`~handover_gym.evaluation.receive_loop`)."""
    from .receive_loop import record_receive_dataset

    record = {"loop": record_loop_dataset, "receive-loop": record_receive_dataset}
    if protocol not in record:
        raise ValueError(f"protocol must be one of {sorted(record)}, got {protocol!r}")
    if loop_dataset:
        data = load_loop_dataset(loop_dataset)
        check_env_digest(data, f"loop dataset {loop_dataset}")
        if data.meta.get("protocol", "loop") != protocol:
            raise ValueError(
                f"loop dataset {loop_dataset} holds {data.meta.get('protocol')!r} recordings, "
                f"not {protocol!r}"
            )
        return data
    data = record[protocol](
        train_episodes, test_episodes, seed=seed, randomise=randomise, progress=progress
    )
    if save_loop:
        save_loop_dataset(save_loop, data)
    return data


#: Mount randomisation of the training recordings (:func:`randomise_mount`): the point the
#: wrench is referred to moves from the sensor towards the pinch point by up to the pinch's
#: 0.21 m along the sensor's z axis (``envs/assets/handover.xml``: a sensor mounted nearer
#: the grasp, or its reading referred there), and the frame turns about the sensor's x axis
#: (world up at the exchange pose) by a uniform angle.
MOUNT_LEVER_M = (0.0, 0.21)
MOUNT_TWIST_DEG = (0.0, 360.0)
#: Sub-stream of an episode's seed for its mount draw.
MOUNT_STREAM = 3


#: The mount randomisations ``--mount-randomisation`` offers: the lever alone, or the lever
#: and the turn.
MOUNT_CHOICES = ("lever", "lever-turn")


def randomise_mount(data: LoopDataset, mode: str = "lever-turn") -> LoopDataset:
    """``data`` with each *training* episode's wrench seen through a randomised mount.

    Per training episode, from ``default_rng([seed, MOUNT_STREAM])``: a shift ``dz`` uniform in
    :data:`MOUNT_LEVER_M` of the point the torque is taken about (``tau - (dz z) x f``), then
    (``mode="lever-turn"``) a turn of forces and torques about the sensor's x axis by an angle
    uniform in :data:`MOUNT_TWIST_DEG`; ``mode="lever"`` draws the angle too and leaves it at 0.
    The held-out episodes are left as recorded (the loop's own mount), so the candidate is
    scored on the wrist it will run on.
    """
    if mode not in MOUNT_CHOICES:
        raise ValueError(f"mount randomisation must be one of {list(MOUNT_CHOICES)}, got {mode!r}")
    import dataclasses

    import numpy as np

    episodes = []
    for ep in data.episodes:
        if ep.part != "train":
            episodes.append(ep)
            continue
        rng = np.random.default_rng([ep.seed, MOUNT_STREAM])
        dz = rng.uniform(*MOUNT_LEVER_M)
        a = np.radians(rng.uniform(*MOUNT_TWIST_DEG)) if mode == "lever-turn" else 0.0
        turn = np.array(
            [[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]]
        )
        w = ep.stream.astype(np.float64)
        f, tau = w[:, :3], w[:, 3:] - np.cross([0.0, 0.0, dz], w[:, :3])
        stream = np.hstack([f @ turn.T, tau @ turn.T]).astype(ep.stream.dtype)
        episodes.append(dataclasses.replace(ep, stream=stream))
    twist = list(MOUNT_TWIST_DEG) if mode == "lever-turn" else [0.0, 0.0]
    meta = {**data.meta, "mount_randomisation": {
        "mode": mode, "lever_m": list(MOUNT_LEVER_M), "twist_deg": twist}}  # fmt: skip
    return LoopDataset(episodes, meta)


def training_windows(
    data: LoopDataset, counts: Mapping[str, int], contact_noise: int, seed: int
) -> WindowDataset:
    """The class-balanced training windows every candidate is fitted on."""
    return data.windows("train", per_class=counts, rng=seed, contact_noise=contact_noise)


def fit_candidates(names: Sequence[str], train: WindowDataset) -> dict[str, tuple[Any, float]]:
    """Stage 2, fit: each named candidate
    (:data:`~handover_gym.evaluation.detector_inloop.CANDIDATES`) fitted on ``train``
    (:func:`~handover_gym.detectors.train.fit_detector`); name -> (pipeline, fit seconds)."""
    from .detector_inloop import CANDIDATES

    _check_candidates(names)
    return {n: fit_detector(make_paper_detector(**CANDIDATES[n]), train) for n in names}


def _check_candidates(names: Sequence[str]) -> None:
    from .detector_inloop import CANDIDATES

    unknown = [n for n in names if n not in CANDIDATES]
    if unknown:
        raise ValueError(f"unknown candidate(s) {unknown}; known: {list(CANDIDATES)}")


def choose_in_loop(
    data: LoopDataset,
    fitted: Mapping[str, tuple[Any, float]],
    *,
    n_train: int,
    trigger_seeds: Sequence[int],
    seed: int,
    progress: bool = True,
) -> tuple[str, dict[str, dict[str, Any]]]:
    """Stage 3, choose: every fitted candidate scored in the loop (held-out recordings and
    trigger episodes), and the one :func:`~handover_gym.evaluation.detector_inloop.choose`
    picks; (its name, the whole table)."""
    from .detector_inloop import choose, score_in_loop

    table = score_in_loop(
        data,
        fitted,
        n_train=n_train,
        trigger_seeds=trigger_seeds,
        sample_seed=seed,
        progress=progress,
    )
    return choose(table), table


def model_card(
    data: LoopDataset,
    train: WindowDataset,
    chosen: str,
    table: Mapping[str, Mapping[str, Any]],
    *,
    trigger_seeds: Sequence[int],
    contact_noise: int,
) -> dict[str, Any]:
    """Stage 4, card: what the chosen model is, how it was chosen (the whole table), on what
    data (the recordings' provenance, ``env_code_digest`` included); its timing is added by
    :func:`train_loop_model`."""
    from .detector_inloop import CANDIDATES

    best = table[chosen]
    first, last = trigger_seeds[0], trigger_seeds[-1]
    return {
        "variant": chosen,
        "variant_arguments": CANDIDATES[chosen],
        "protocol": "loop",
        "how_chosen": (
            "evaluation.detector_inloop.choose: most issue-10 trigger targets met on held-out "
            f"HandOver-v1 trigger episodes (seeds {first}-{last}; detector-trigger "
            "without its load-share gate, so the detector's own calls decide), then fewer "
            "false-positive releases, then the shorter median delay, then the higher "
            "per-decision macro recall on the held-out loop recordings; no bundled suite is used"
        ),
        "selection": {
            name: {
                "window_accuracy": row["window_accuracy"],
                "macro_recall": row["decisions"]["macro_recall"],
                "n_relevance_vectors": row["n_vectors"],
                "trigger": {k: v for k, v in row["trigger"].items() if k != "outcomes"},
            }
            for name, row in table.items()
        },
        "dataset": dataset_card(data, train, contact_noise),
        "test_accuracy": best["window_accuracy"],
        "n_test_windows": best["n_test_windows"],
        "n_relevance_vectors": best["n_vectors"],
        "fit_seconds": round(best["fit_seconds"], 2),
    }


def dataset_card(data: LoopDataset, train: WindowDataset, contact_noise: int) -> dict[str, Any]:
    """The card's ``dataset``: the recordings' provenance (``env_code_digest`` included), their
    episodes and decisions, and the training windows drawn from them."""
    return {
        **{k: data.meta.get(k) for k in ("protocol", "env_id", "seed")},
        "env_code_digest": data.meta.get("env_code_digest"),
        "n_train_episodes": sum(ep.part == "train" for ep in data.episodes),
        "n_test_episodes": sum(ep.part == "test" for ep in data.episodes),
        "counts": data.meta.get("counts"),
        "n_train_windows": len(train.labels),
        "per_class": train.meta["per_class"],
        "contact_noise": contact_noise,
        "training_data_sha256": data_hash(train.windows, train.labels),
    }


def train_loop_model(
    *,
    loop_dataset: str | None = None,
    train_episodes: int = LOOP_DEFAULTS["train_episodes"],
    test_episodes: int = LOOP_DEFAULTS["test_episodes"],
    per_class: int = LOOP_DEFAULTS["per_class"],
    noise: int = LOOP_DEFAULTS["noise"],
    contact_noise: int = LOOP_DEFAULTS["contact_noise"],
    trigger_episodes: int = LOOP_DEFAULTS["trigger_episodes"],
    seed: int = LOOP_DEFAULTS["seed"],
    candidates: Sequence[str] | None = None,
    save_loop: str | None = None,
    progress: bool = True,
    mount_randomisation: str | None = None,
) -> tuple[Any, dict[str, Any], dict[str, dict[str, Any]]]:
    """The training path: record (or load), fit the candidates, choose in the loop, write the
    card's metadata; return (pipeline, card metadata, table).

    Parameters
    ----------
    loop_dataset : str, optional
        A saved loop dataset (``make-dataset --protocol loop``) instead of recording one.
    train_episodes, test_episodes : int
        Episodes recorded per part when recording.
    per_class : int
        Training windows per event class (collision, grasp).
    noise, contact_noise : int
        Noise training windows, and how many of them from after the first contact.
    trigger_episodes : int
        Held-out trigger episodes per candidate
        (:data:`~handover_gym.evaluation.detector_inloop.TRIGGER_SEEDS`).
    seed : int
        Seed of the recordings and the window sample.
    candidates : sequence of str, optional
        Names from :data:`~handover_gym.evaluation.detector_inloop.CANDIDATES` (all by default).
    save_loop : str, optional
        Also write the recordings here.
    progress : bool, default True
    mount_randomisation : {"lever", "lever-turn"} or None, default None
        Train on the recordings seen through randomised mounts (:func:`randomise_mount`).

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline
        The chosen candidate, fitted.
    metadata : dict
        What goes into the model card.
    table : dict
        :func:`~handover_gym.evaluation.detector_inloop.score_in_loop`'s result.
    """
    from .detector_inloop import CANDIDATES, TRIGGER_SEEDS

    t_start = time.perf_counter()
    names = list(candidates or CANDIDATES)
    _check_candidates(names)  # before anything is recorded
    data = recordings(
        loop_dataset,
        train_episodes=train_episodes,
        test_episodes=test_episodes,
        seed=seed,
        save_loop=save_loop,
        progress=progress,
    )
    counts = {"collision": per_class, "grasp": per_class, "noise": noise}
    if mount_randomisation is not None:
        data = randomise_mount(data, mount_randomisation)
    train = training_windows(data, counts, contact_noise, seed)
    fitted = fit_candidates(names, train)
    seeds = list(TRIGGER_SEEDS[:trigger_episodes])
    chosen, table = choose_in_loop(
        data, fitted, n_train=len(train.labels), trigger_seeds=seeds, seed=seed, progress=progress
    )
    meta = model_card(data, train, chosen, table, trigger_seeds=seeds, contact_noise=contact_noise)
    if mount_randomisation is not None:
        meta["mount_randomisation"] = data.meta["mount_randomisation"]
    meta["training_seconds"] = round(time.perf_counter() - t_start, 1)
    return table[chosen]["estimator"], meta, table


def _loop_command(args: argparse.Namespace, dataset: dict[str, Any]) -> str:
    """The from-scratch command (recordings loaded from a file are remade by their seed and
    episode counts, which their metadata records; their hash is in the card)."""
    parts = ["handover-gym", "train-detector"]
    parts += ["--train-episodes", str(dataset["n_train_episodes"])]
    parts += ["--test-episodes", str(dataset["n_test_episodes"])]
    parts += ["--per-class", str(args.per_class), "--noise", str(args.noise)]
    parts += ["--contact-noise", str(args.contact_noise)]
    parts += ["--trigger-episodes", str(args.trigger_episodes)]
    seed = dataset.get("seed")
    parts += ["--loop-seed", str(args.loop_seed if seed is None else seed)]
    if getattr(args, "mount_randomisation", None):
        parts += ["--mount-randomisation", args.mount_randomisation]
    return shlex.join(parts)


def _parser() -> argparse.ArgumentParser:
    from .receive_detector import RECEIVE_DEFAULTS

    parser = argparse.ArgumentParser(
        prog="handover-gym train-detector",
        description="Rebuild the WPT-RVM detector model from scratch (reproducibly).",
    )
    parser.add_argument(
        "--protocol",
        choices=("loop", "paper", "receive-loop"),
        default="loop",
        help="loop (default, the bundled model): HandOver-v1 in the streaming loop; paper: the "
        "paper's window protocol on HandOver-v0; receive-loop: Receive-v0 in its loop, its "
        "own events (collision, released, noise: the bundled receive-wpt-rvm)",
    )
    parser.add_argument(
        "--out",
        help="model stem (.npz/.json; default: the bundled wpt-rvm, or receive-wpt-rvm with "
        "--protocol receive-loop)",
    )
    loop = parser.add_argument_group("loop protocol")
    loop.add_argument("--loop-dataset", help="saved loop recordings instead of recording")
    loop.add_argument("--save-loop-dataset", help="also write the loop recordings here")
    for name in LOOP_COUNTS:
        loop.add_argument(
            "--" + name.replace("_", "-"),
            type=int,
            metavar="N",
            help=f"default {LOOP_DEFAULTS[name]}, {RECEIVE_DEFAULTS.get(name, '-')} with "
            "--protocol receive-loop",
        )
    loop.add_argument("--loop-seed", type=int)
    loop.add_argument("--no-progress", action="store_true")
    loop.add_argument(
        "--mount-randomisation",
        choices=MOUNT_CHOICES,
        help="train on the recordings seen through randomised sensor mounts: the torque's "
        "reference point (lever), and a turn about the sensor's x axis (lever-turn)",
    )
    paper = parser.add_argument_group("paper protocol")
    add_dataset_arguments(paper)
    paper.add_argument("--dataset", help="use this dataset (.npz/.json) instead of making one")
    paper.add_argument("--save-dataset", help="also write the dataset used (.npz/.json)")
    return parser


def _defaults(args: argparse.Namespace, defaults: Mapping[str, int], out: Any) -> None:
    """Fill the loop options not given from the protocol's ``defaults`` and ``--out``."""
    for name in (*LOOP_COUNTS, "seed"):
        key = "loop_seed" if name == "seed" else name
        if getattr(args, key, None) is None and name in defaults:
            setattr(args, key, defaults[name])
    args.out = str(out) if args.out is None else args.out


def _main_receive(args: argparse.Namespace) -> str:
    """The Receive loop protocol (:mod:`~handover_gym.evaluation.receive_detector`)."""
    from .receive_detector import (
        PROTOCOL,
        RECEIVE_DEFAULTS,
        RECEIVE_STEM,
        train_receive_model,
        write_receive_model,
    )

    _defaults(args, RECEIVE_DEFAULTS, RECEIVE_STEM)
    for name in ("train_episodes", "test_episodes", "per_class", "noise", "contact_noise"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1")
    started = time.perf_counter()
    given = {k: getattr(args, k) for k in ("train_episodes", "test_episodes")}
    given.update(seed=args.loop_seed, save_loop=args.save_loop_dataset)
    data = recordings(args.loop_dataset, progress=not args.no_progress, protocol=PROTOCOL, **given)
    pipe, card = train_receive_model(
        data,
        per_class=args.per_class,
        noise=args.noise,
        contact_noise=args.contact_noise,
        seed=args.loop_seed,
    )
    return write_receive_model(pipe, card, args.out, started)[1]


def _main_loop(args: argparse.Namespace) -> str:
    """The loop protocol: the training path, the card written; the line to print."""
    _defaults(args, LOOP_DEFAULTS, BUNDLED_STEM)
    for name in LOOP_COUNTS:
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1")
    pipe, meta, _ = train_loop_model(
        loop_dataset=args.loop_dataset,
        train_episodes=args.train_episodes,
        test_episodes=args.test_episodes,
        per_class=args.per_class,
        noise=args.noise,
        contact_noise=args.contact_noise,
        trigger_episodes=args.trigger_episodes,
        seed=args.loop_seed,
        save_loop=args.save_loop_dataset,
        progress=not args.no_progress,
        mount_randomisation=args.mount_randomisation,
    )
    meta["rebuild"] = _loop_command(args, meta["dataset"])
    path = save_detector(pipe, args.out, metadata=meta)
    return (
        f"wrote {path}: {meta['variant']}, {meta['n_relevance_vectors']} relevance "
        f"vectors, held-out window accuracy {meta['test_accuracy']:.4f}, trained in "
        f"{meta['training_seconds']} s"
    )


def _main_paper(args: argparse.Namespace) -> str:
    """The paper protocol: windows made or loaded, the paper pipeline fitted, the card
    written; the line to print."""
    args.out = str(BUNDLED_STEM) if args.out is None else args.out
    if args.dataset:
        data = load_dataset(args.dataset)
    else:
        data = make_dataset(args.source, args.train_per_class, args.test_per_class, args.seed)
    if args.save_dataset:
        save_dataset(args.save_dataset, data)
    t = time.perf_counter()
    pipe, summary = fit_paper_model(data)
    meta = model_metadata(data, summary, rebuild_command(args, data))
    meta.update(
        protocol="paper",
        fit_seconds=summary["fit_seconds"],
        training_seconds=round(time.perf_counter() - t, 1),
    )
    path = save_detector(pipe, args.out, metadata=meta)
    acc = summary["test_accuracy"]
    return (
        f"wrote {path}: {summary['n_relevance_vectors']} relevance vectors, "
        f"test accuracy {acc if acc is None else f'{acc:.4f}'}, "
        f"fit {summary['fit_seconds']} s"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``handover-gym train-detector``."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    try:
        main_of = {"loop": _main_loop, "paper": _main_paper, "receive-loop": _main_receive}
        line = main_of[args.protocol](args)
    except (ValueError, OSError) as exc:
        print(f"handover-gym train-detector: {exc}", file=sys.stderr)
        return 2
    print(line)
    return 0
