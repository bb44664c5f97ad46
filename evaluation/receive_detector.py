"""``handover-gym train-detector --protocol receive-loop``: the Receive-v0 detector, trained in
its env's loop for its own events, and its card.

HandOver's training path (:mod:`handover_gym.evaluation.detector_train`) on Receive-v0's loop
recordings (:mod:`handover_gym.evaluation.receive_loop`; classes ``collision``,
``released``, ``noise``: :data:`~handover_gym.detectors.receive_labels.RECEIVE_CLASSES`):

1. **record** (``detector_train.recordings(protocol="receive-loop")``): seeded Receive-v0
   episodes played by the recording robot, split by scenario seed, or a saved recording
   loaded and checked against the current env code;
2. **fit**: the WPT-RVM variant :data:`VARIANT` (HandOver's bundled choice, E + S + L: the
   paper's relative energies and low subband, plus the window's level features) on
   class-balanced training windows (:data:`RECEIVE_DEFAULTS`), with
   :func:`~handover_gym.detectors.train.fit_detector`. Nothing is chosen on the held-out part;
3. **score** (:func:`held_out_scores`): the held-out windows' accuracy as HandOver's card
   reports it (a class-balanced sample), and every held-out decision replayed through the
   streaming detector as the env feeds it: accuracy, macro recall and confusion matrix, raw
   and with a guard band (:data:`GUARD_S`: decisions within 0.1 s of a change of their
   episode's label left out, where the label is a matter of a few samples);
4. **card and file**: the model is written with its classes in the env's slot order
   (:func:`~handover_gym.detectors.slots.slotted_spec`), so ``detector="receive-wpt-rvm"``
   fills Receive-v0's three detector slots with p(collision), p(released), p(noise)
   (:class:`~handover_gym.detectors.slots.SlotDetector`).

Examples::

    handover-gym train-detector --protocol receive-loop     # the bundled receive-wpt-rvm
    handover-gym train-detector --protocol receive-loop --loop-dataset data/receive-loop \\
        --out /tmp/receive-wpt-rvm
"""

from __future__ import annotations

import shlex
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from handover_gym.detectors.decision_labels import IGNORED
from handover_gym.detectors.features import windows_to_channels
from handover_gym.detectors.model_io import save_detector
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.receive_labels import RECEIVE_CLASSES
from handover_gym.detectors.recording import LoopDataset
from handover_gym.detectors.replay import replay
from handover_gym.detectors.slots import SLOTS, SlotDetector, slotted_spec
from handover_gym.detectors.spec import spec_from_pipeline
from handover_gym.detectors.train import fit_detector

from .detector_inloop import CANDIDATES, held_out_window_count
from .detector_train import dataset_card
from .receive_loop import PROTOCOL

__all__ = [
    "GUARD_S",
    "PROTOCOL",
    "RECEIVE_DEFAULTS",
    "RECEIVE_STEM",
    "VARIANT",
    "guard_band",
    "held_out_scores",
    "train_receive_model",
    "write_receive_model",
]

#: Stem of the bundled Receive model files.
RECEIVE_STEM = Path(__file__).resolve().parents[1] / "detectors" / "models" / "receive-wpt-rvm"
#: The WPT-RVM variant fitted (a name of
#: :data:`~handover_gym.evaluation.detector_inloop.CANDIDATES`): HandOver's bundled choice.
VARIANT = "E+S+L"
#: Defaults of the Receive loop protocol: recorded episodes per part, training windows per
#: event class (collision, released), noise windows and how many of them from after the
#: robot's first touch (the grip while the giver holds: the hard negatives), the seed, and
#: the held-out windows per class of the balanced accuracy (HandOver's 80). ``per_class`` is
#: every collision decision the default recording's train part holds (205).
RECEIVE_DEFAULTS: dict[str, int] = {
    "train_episodes": 200,
    "test_episodes": 100,
    "per_class": 205,
    "noise": 900,
    "contact_noise": 600,
    "seed": 0,
    "test_per_class": 80,
}
#: Guard band (s): held-out decisions this close to a change of their episode's class (from
#: noise to an event and back: where the event is only a few samples into the window) are
#: left out of the guarded scores (:func:`guard_band`).
GUARD_S = 0.1


def guard_band(data: LoopDataset, part: str = "test", guard_s: float = GUARD_S) -> np.ndarray:
    """Per labelled decision of ``part`` (in :func:`~handover_gym.detectors.replay.replay`'s
    order: episodes in order, ignored decisions dropped), whether a labelled decision of its
    episode at most ``guard_s`` away carries another class: the decision is within ``guard_s``
    of a change of class. Ignored stretches are not scored, so a boundary with one is no
    change (a *released* stretch ends in one: the retract, or its horizon's end).

    >>> from handover_gym.detectors.recording import LoopEpisode
    >>> lab = np.array(["noise"] * 8 + ["released"] * 4 + [""] * 2)
    >>> ep = LoopEpisode(0, "test", {}, np.zeros((1, 6), np.float32), 0.0,
    ...                  np.arange(14) * 20, lab, {}, {}, {})
    >>> guard_band(LoopDataset([ep], {}), guard_s=0.04).astype(int).tolist()
    [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0]
    """
    out = []
    for ep in data.episodes:
        if ep.part != part:
            continue
        keep = ep.labels != IGNORED
        t, lab = ep.decision_time[keep], ep.labels[keep]
        near = np.abs(t[:, None] - t[None, :]) <= guard_s + 1e-9
        out.append((near & (lab[:, None] != lab[None, :])).any(axis=1))
    return np.concatenate(out) if out else np.zeros(0, dtype=bool)


def _decision_summary(y_true: np.ndarray, y_pred: np.ndarray) -> dict[str, Any]:
    """Accuracy, per-class recall and precision, macro recall, confusion (rows true, columns
    predicted, :data:`RECEIVE_CLASSES` order)."""
    classes = list(RECEIVE_CLASSES)
    confusion = [[int(np.sum((y_true == a) & (y_pred == b))) for b in classes] for a in classes]
    recall = {
        c: float(np.mean(y_pred[y_true == c] == c)) if np.any(y_true == c) else None
        for c in classes
    }
    precision = {
        c: float(np.mean(y_true[y_pred == c] == c)) if np.any(y_pred == c) else None
        for c in classes
    }
    known = [r for r in recall.values() if r is not None]
    return {
        "n_decisions": len(y_true),
        "accuracy": float(np.mean(y_true == y_pred)) if len(y_true) else None,
        "macro_recall": float(np.mean(known)) if known else None,
        "recall": recall,
        "precision": precision,
        "confusion": confusion,
    }


def held_out_scores(
    data: LoopDataset, pipeline: Any, *, seed: int, test_per_class: int
) -> dict[str, Any]:
    """The fitted pipeline on the held-out part: the class-balanced window accuracy (as
    HandOver's card's ``test_accuracy``) and every decision replayed as the env feeds it,
    raw and outside the guard band (:func:`guard_band`)."""
    n = held_out_window_count(data, test_per_class)
    test = data.windows("test", per_class=n, rng=seed + 1)
    acc = None  # a class without held-out decisions: no balanced sample
    if n > 0:
        with threadpool_limits(limits=1):
            pred = pipeline.predict(windows_to_channels(test.windows))
        acc = float(np.mean(pred == test.labels))
    spec = slotted_spec(spec_from_pipeline(pipeline))
    res = replay(data, SlotDetector(spec).fresh(), part="test")
    y_true = np.asarray(res.y_true)
    y_pred = np.asarray(spec.classes)[np.argmax(res.proba, axis=1)] if len(y_true) else y_true
    guard = guard_band(data, "test")
    return {
        "test_accuracy": acc,
        "n_test_windows": len(test.labels),
        "decisions": _decision_summary(y_true, y_pred),
        "guard_band_s": GUARD_S,
        "decisions_guarded": _decision_summary(y_true[~guard], y_pred[~guard]),
    }


def train_receive_model(
    data: LoopDataset,
    *,
    per_class: int = RECEIVE_DEFAULTS["per_class"],
    noise: int = RECEIVE_DEFAULTS["noise"],
    contact_noise: int = RECEIVE_DEFAULTS["contact_noise"],
    seed: int = RECEIVE_DEFAULTS["seed"],
    test_per_class: int = RECEIVE_DEFAULTS["test_per_class"],
) -> tuple[Any, dict[str, Any]]:
    """Fit :data:`VARIANT` on ``data``'s training windows and score it on its held-out part;
    return (the fitted pipeline, the card).

    Raises
    ------
    ValueError
        ``data`` is not a Receive loop recording, or has fewer decisions of a class than asked.
    """
    if data.meta.get("protocol") != PROTOCOL:
        raise ValueError(
            f"the Receive detector trains on {PROTOCOL!r} recordings, got protocol "
            f"{data.meta.get('protocol')!r}"
        )
    counts = {"collision": per_class, "released": per_class, "noise": noise}
    train = data.windows("train", per_class=counts, rng=seed, contact_noise=contact_noise)
    pipe, fit_s = fit_detector(make_paper_detector(**CANDIDATES[VARIANT]), train)
    scores = held_out_scores(data, pipe, seed=seed, test_per_class=test_per_class)
    card = {
        "variant": VARIANT,
        "variant_arguments": CANDIDATES[VARIANT],
        "protocol": PROTOCOL,
        "how_chosen": (
            "not chosen: HandOver's bundled variant (E+S+L) fitted once on the Receive loop's "
            "class-balanced training windows; the held-out part is only scored"
        ),
        "env_slots": SLOTS[RECEIVE_CLASSES],
        "dataset": dataset_card(data, train, contact_noise),
        **scores,
        "n_relevance_vectors": len(pipe.named_steps["clf"].relevance_vectors_),
        "fit_seconds": round(fit_s, 2),
    }
    return pipe, card


def rebuild_command(card: Mapping[str, Any]) -> str:
    """The from-scratch command of a card (recordings loaded from a file are remade by their
    seed and episode counts, which the card records)."""
    ds = card["dataset"]
    parts = ["handover-gym", "train-detector", "--protocol", PROTOCOL]
    parts += ["--train-episodes", str(ds["n_train_episodes"])]
    parts += ["--test-episodes", str(ds["n_test_episodes"])]
    counts = ds["per_class"]
    parts += ["--per-class", str(counts["collision"]), "--noise", str(counts["noise"])]
    parts += ["--contact-noise", str(ds["contact_noise"]), "--loop-seed", str(ds["seed"])]
    return shlex.join(parts)


def write_receive_model(
    pipe: Any, card: dict[str, Any], out: str | Path, started: float
) -> tuple[Path, str]:
    """Write the model (classes in the env's slot order) with its card; return (the npz path,
    the line to print). ``started``: ``time.perf_counter()`` when the path began."""
    card = {**card, "rebuild": rebuild_command(card)}
    card["training_seconds"] = round(time.perf_counter() - started, 1)
    path = save_detector(slotted_spec(spec_from_pipeline(pipe)), out, metadata=card)
    raw, guarded = card["decisions"], card["decisions_guarded"]
    line = (
        f"wrote {path}: {card['variant']}, {card['n_relevance_vectors']} relevance vectors, "
        f"held-out window accuracy {_f(card['test_accuracy'])}; per decision accuracy "
        f"{_f(raw['accuracy'])} (macro recall {_f(raw['macro_recall'])}), outside the "
        f"{GUARD_S} s guard band {_f(guarded['accuracy'])} ({_f(guarded['macro_recall'])}); "
        f"trained in {card['training_seconds']} s"
    )
    return path, line


def _f(x: float | None) -> str:
    return "-" if x is None else f"{x:.4f}"
