"""Recorded episodes with every streaming decision labelled: the loop recordings.

A :class:`LoopDataset` holds whole recorded episodes (:class:`LoopEpisode`: the compensated
wrench stream at 1 kHz, float32, the decision instants of the env's streaming detector and
their ground-truth labels, :mod:`handover_gym.detectors.decision_labels`, the scenario, the
truth and what the recording robot did) and cuts
:class:`~handover_gym.detectors.dataset.WindowDataset` windows from them
(:meth:`LoopDataset.windows`, :meth:`LoopDataset.paired`), so any window the env's detector
would see can be cut again, and :func:`~handover_gym.detectors.replay.replay` feeds another
detector the same samples in the same periods as the env.

Files: the window-dataset format (:func:`~handover_gym.detectors.dataset.write_dataset_file`,
layout ``"episodes"``, format version 2): ``<stem>.npz`` with the per-episode arrays
concatenated and their offsets, ``<stem>.json`` with the provenance and the episode list
(:func:`save_loop_dataset`, :func:`load_loop_dataset`). A file of the earlier separate loop
format (``handover-gym-loop-dataset`` version 1, the same arrays) is rewritten in this one by
:func:`convert_loop_dataset`.

The episodes are recorded by :mod:`handover_gym.evaluation.detector_loop` (HandOver-v1,
protocol ``loop``) and :mod:`handover_gym.evaluation.receive_loop` (Receive-v0, protocol
``receive-loop``: its own classes and label rule, :data:`LABEL_RULES`); this package never
imports the envs.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .dataset import (
    MAX_DATASET_BYTES,
    WindowDataset,
    read_dataset_file,
    write_dataset_file,
)
from .decision_labels import (
    IGNORED,
    SAMPLE_RATE_HZ,
    WINDOW,
    decision_indices,
    label_decisions,
)
from .fileio import read_npz_pair
from .receive_labels import RECEIVE_CLASSES, label_receive_decisions
from .spec import DETECTOR_CLASSES

__all__ = [
    "LABEL_RULES",
    "PARTS",
    "LoopDataset",
    "LoopEpisode",
    "convert_loop_dataset",
    "decision_counts",
    "episode_labels",
    "json_safe",
    "load_loop_dataset",
    "save_loop_dataset",
]

#: The two parts of a recording, split by scenario seed.
PARTS = ("train", "test")
#: Format name and version of the earlier loop-recording files (:func:`convert_loop_dataset`).
OLD_LOOP_FORMAT = ("handover-gym-loop-dataset", 1)
#: Metadata keys that belong to a file, not to the recordings.
_FILE_KEYS = ("format", "format_version", "layout", "npz_sha256", "episode_list")


@dataclass
class LoopEpisode:
    """One recorded episode (HandOver-v1's, or Receive-v0's for protocol ``receive-loop``)
    and its labelled decisions.

    Attributes
    ----------
    seed : int
        Scenario seed (``env.reset(seed=...)``).
    part : str
        ``"train"`` or ``"test"``.
    scenario : dict
        The scenario played (``Scenario.to_dict``; randomised if ``randomisation["applied"]``).
    stream : ndarray, shape (n, 6), float32
        Compensated wrench (N, N·m) at 1 kHz, every step's ``info["ft"]``.
    t0 : float
        Time of ``stream[0]`` (s).
    decision_index : ndarray of int, shape (d,)
        Stream index of each decision window's last sample.
    labels : ndarray of str, shape (d,)
        Ground-truth label per decision (``""``: ignored).
    truth : dict
        The last step's ``info["truth"]`` (JSON-safe; ``inf`` for events that never happened).
    robot : dict
        The recording robot's draws and what it did (``release_time``, ``stop_time``,
        ``retract_time``, s).
    randomisation : dict
        The domain randomisation drawn (empty with ``randomise=False``).
    events : dict
        The times the labels come from (``t_grasp``, ``release_time``, ``release_end_time``,
        ``collision_times``), s, and the ``outcome``.
    actions : ndarray of int8, shape (steps,)
        The action of every step (replays the episode with ``options={"scenario": ...}``).
    load_share : ndarray of float32, shape (steps,)
        The partner's load share at each period's last sample.
    """

    seed: int
    part: str
    scenario: dict[str, Any]
    stream: NDArray[np.float32]
    t0: float
    decision_index: NDArray[np.int64]
    labels: NDArray[np.str_]
    truth: dict[str, Any]
    robot: dict[str, Any]
    randomisation: dict[str, Any]
    events: dict[str, Any] = field(default_factory=dict)
    actions: NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))
    load_share: NDArray[np.float32] = field(default_factory=lambda: np.zeros(0, np.float32))

    @property
    def decision_time(self) -> NDArray[np.float64]:
        """Time (s) of each decision (its window's last sample)."""
        return self.t0 + self.decision_index / SAMPLE_RATE_HZ


def json_safe(value: Any) -> Any:
    """Plain JSON types (floats stay floats, ``inf`` included)."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


_LabelRule = tuple[tuple[str, ...], Callable[..., NDArray[np.str_]], dict[str, str]]
#: Per recording protocol (``meta["protocol"]``): its classes, the function that labels an
#: episode's decisions and which stored event time (``events``) each of its time arguments
#: is. ``loop``: HandOver-v1 (:func:`~handover_gym.detectors.decision_labels.label_decisions`);
#: ``receive-loop``: Receive-v0
#: (:func:`~handover_gym.detectors.receive_labels.label_receive_decisions`).
LABEL_RULES: dict[str, _LabelRule] = {
    "loop": (
        DETECTOR_CLASSES,
        label_decisions,
        {
            "grasp_time": "t_grasp",
            "release_time": "release_time",
            "release_end_time": "release_end_time",
        },
    ),
    "receive-loop": (
        RECEIVE_CLASSES,
        label_receive_decisions,
        {"giver_release_time": "giver_release_time", "retract_time": "retract_time"},
    ),
}


def episode_labels(ep: LoopEpisode, rule: _LabelRule) -> NDArray[np.str_]:
    """The labels ``rule`` (a value of :data:`LABEL_RULES`) gives ``ep``'s decisions from its
    stored event times."""
    _, labeller, times = rule
    ev = ep.events
    return labeller(
        ep.decision_index,
        t0=ep.t0,
        collision_times=[float(c) for c in ev["collision_times"]],
        **{arg: float(ev[key]) for arg, key in times.items()},
    )


def _rule(meta: Mapping[str, Any]) -> _LabelRule:
    """The label rule of recordings with this metadata (``loop`` when it names none)."""
    protocol = meta.get("protocol", "loop")
    if protocol not in LABEL_RULES:
        raise ValueError(f"protocol must be one of {sorted(LABEL_RULES)}, got {protocol!r}")
    return LABEL_RULES[protocol]


def decision_counts(
    episodes: Sequence[LoopEpisode], classes: Sequence[str] = DETECTOR_CLASSES
) -> dict[str, dict[str, int]]:
    """Decisions per label of ``classes`` (``"ignored"`` for ``""``) and part."""
    out: dict[str, dict[str, int]] = {}
    for part in PARTS:
        labels = [ep.labels for ep in episodes if ep.part == part]
        cat = np.concatenate(labels) if labels else np.zeros(0, dtype=str)
        out[part] = {c: int(np.sum(cat == c)) for c in classes}
        out[part]["ignored"] = int(np.sum(cat == IGNORED))
    return out


def _class_counts(per_class: int | Mapping[str, int], classes: Sequence[str]) -> dict[str, int]:
    counts = (
        {c: per_class.get(c, 0) for c in classes}
        if isinstance(per_class, Mapping)
        else dict.fromkeys(classes, per_class)
    )
    for k in counts.values():
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
            raise ValueError(f"per_class must be None or >= 0, got {per_class!r}")
    return {c: int(k) for c, k in counts.items()}


def _draw(
    gen: np.random.Generator, pool: NDArray[np.int64], n: int, short: str
) -> NDArray[np.int64]:
    """``n`` of ``pool`` without replacement, sorted; ``short`` is the error if it has fewer."""
    if pool.size < n:
        raise ValueError(short)
    return np.sort(gen.choice(pool, size=n, replace=False))


@dataclass
class LoopDataset:
    """Recorded loop episodes and their provenance.

    Attributes
    ----------
    episodes : list of LoopEpisode
    meta : dict
        JSON-ready: ``protocol`` (``"loop"``, HandOver-v1; ``"receive-loop"``, Receive-v0: the
        label rule and classes, :data:`LABEL_RULES`), the constants, ``env_id``, ``env_kwargs``,
        ``env_code_digest``, ``versions``, ``seed``, ``randomise``, ``counts`` (decisions per
        label and part) and ``episodes`` per part.
    """

    episodes: list[LoopEpisode]
    meta: dict[str, Any]

    @property
    def classes(self) -> tuple[str, ...]:
        """The classes of the recordings' protocol (:data:`LABEL_RULES`)."""
        return _rule(self.meta)[0]

    def _candidates(self, part: str, classes: Sequence[str]) -> tuple[NDArray[np.int64], ...]:
        if part not in PARTS:
            raise ValueError(f"part must be 'train' or 'test', got {part!r}")
        eps, decs, labs = [], [], []
        for e, ep in enumerate(self.episodes):
            if ep.part != part:
                continue
            keep = np.flatnonzero(np.isin(ep.labels, list(classes)))
            eps.append(np.full(keep.size, e, dtype=np.int64))
            decs.append(keep.astype(np.int64))
            labs.append(ep.labels[keep])
        if not eps:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, dtype="<U9")
        return np.concatenate(eps), np.concatenate(decs), np.concatenate(labs)

    def _after_contact(
        self, ep_ids: NDArray[np.int64], dec_ids: NDArray[np.int64]
    ) -> NDArray[np.bool_]:
        """Whether each decision is at or after its episode's first contact (``events``'
        ``first_contact_time``, else the truth's)."""
        out = np.zeros(ep_ids.size, dtype=bool)
        for k, (e, d) in enumerate(zip(ep_ids.tolist(), dec_ids.tolist(), strict=True)):
            ep = self.episodes[e]
            first = ep.events.get("first_contact_time", ep.truth.get("first_contact_time"))
            out[k] = ep.decision_time[d] >= float(first)
        return out

    def _sample(
        self,
        part: str,
        candidates: tuple[NDArray[np.int64], ...],
        counts: Mapping[str, int],
        contact_noise: int | None,
        gen: np.random.Generator,
        asked: object = None,
    ) -> NDArray[np.int64]:
        """Indices into ``candidates`` of ``counts[c]`` decisions of each class, drawn in class
        order (the noise ones split by first contact when ``contact_noise`` is given);
        ``asked`` is the ``per_class`` argument, for the error."""
        ep_ids, dec_ids, labels = candidates
        chosen = []
        for c, k in counts.items():
            pool = np.flatnonzero(labels == c)
            if c != "noise" or contact_noise is None:
                short = (
                    f"the {part} part has {pool.size} {c!r} decisions, fewer than "
                    f"per_class={counts if asked is None else asked}"
                )
                chosen.append(_draw(gen, pool, k, short))
                continue
            if not 0 <= int(contact_noise) <= k:
                raise ValueError(
                    f"contact_noise must be in [0, {k}] (the noise count), got {contact_noise!r}"
                )
            touched = self._after_contact(ep_ids[pool], dec_ids[pool])
            for sub, n, when in (
                (pool[touched], int(contact_noise), "at or after"),
                (pool[~touched], k - int(contact_noise), "before"),
            ):
                short = (
                    f"the {part} part has {sub.size} noise decisions {when} the first contact, "
                    f"fewer than {n}"
                )
                chosen.append(_draw(gen, sub, n, short))
        return np.concatenate(chosen) if chosen else np.zeros(0, np.int64)

    def windows(
        self,
        part: str,
        per_class: int | Mapping[str, int] | None = None,
        rng: np.random.Generator | int | None = 0,
        classes: Sequence[str] | None = None,
        contact_noise: int | None = None,
    ) -> WindowDataset:
        """Windows of the labelled decisions of one part (ignored decisions skipped).

        Parameters
        ----------
        part : {"train", "test"}
        per_class : int or mapping of str to int, optional
            Windows per class (or per class name), sampled without replacement; None: every
            decision (mind the memory: 48 KB per window).
        rng : numpy.random.Generator, int or None, default 0
        classes : sequence of str, optional
            Among :attr:`classes` (all of them by default).
        contact_noise : int, optional
            With ``per_class``: of the *noise* windows, this many are drawn from decisions at
            or after the episode's first contact (the hard negatives: the partner touching,
            weak grasps, the end of a bump) and the rest from the others; without it the noise
            windows are drawn from all noise decisions alike (in the loop, mostly free motion).

        Returns
        -------
        WindowDataset
            ``windows`` (N, 1024, 6) float64, ``split`` all ``part``, ``arrays`` ``episode``
            (index into :attr:`episodes`) and ``decision`` (index into that episode's
            decisions); ``meta`` the recordings' provenance (``env_code_digest`` included).

        Raises
        ------
        ValueError
            Unknown part or class, or fewer decisions of a class than ``per_class``.
        """
        classes = self.classes if classes is None else tuple(classes)
        bad = [c for c in classes if c not in self.classes]
        if bad:
            raise ValueError(f"classes must be among {self.classes}, got {bad}")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        ep_ids, dec_ids, labels = self._candidates(part, classes)
        if per_class is not None:
            counts = _class_counts(per_class, classes)
            candidates = (ep_ids, dec_ids, labels)
            sel = self._sample(part, candidates, counts, contact_noise, gen, per_class)
            ep_ids, dec_ids, labels = ep_ids[sel], dec_ids[sel], labels[sel]
        out = np.empty((len(labels), WINDOW, 6), dtype=np.float64)
        for k, (e, d) in enumerate(zip(ep_ids.tolist(), dec_ids.tolist(), strict=True)):
            ep = self.episodes[e]
            end = int(ep.decision_index[d])
            out[k] = ep.stream[end - WINDOW + 1 : end + 1]
        meta = {
            **{k: v for k, v in self.meta.items() if k not in _FILE_KEYS},
            "source": "loop",
            "part": part,
            "per_class": dict(per_class) if isinstance(per_class, Mapping) else per_class,
            "contact_noise": contact_noise,
            "n_samples": WINDOW,
            "sample_rate_hz": SAMPLE_RATE_HZ,
            "classes": list(classes),
        }
        arrays = {"episode": ep_ids, "decision": dec_ids}
        split = np.full(len(labels), part)
        return WindowDataset(out, labels.astype(str), split, meta, MappingProxyType(arrays))

    def paired(
        self,
        per_class_train: int | None,
        per_class_test: int | None,
        rng: np.random.Generator | int | None = 0,
        classes: Sequence[str] | None = None,
    ) -> WindowDataset:
        """One :class:`WindowDataset` with the train part's windows, then the test part's
        (:meth:`windows` of each, drawn with one generator)."""
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        tr = self.windows("train", per_class_train, gen, classes)
        te = self.windows("test", per_class_test, gen, classes)
        arrays = {k: np.concatenate([tr.arrays[k], te.arrays[k]]) for k in tr.arrays}
        meta = {**tr.meta, "part": "both", "per_class": [per_class_train, per_class_test]}
        return WindowDataset(
            np.concatenate([tr.windows, te.windows]),
            np.concatenate([tr.labels, te.labels]),
            np.concatenate([tr.split, te.split]),
            meta,
            MappingProxyType(arrays),
        )


# -- files ---------------------------------------------------------------------------------------

_PER_EPISODE = ("stream", "decision_index", "labels", "actions", "load_share")
_DTYPES = {
    "stream": np.float32,
    "decision_index": np.int64,
    "labels": str,
    "actions": np.int8,
    "load_share": np.float32,
}
#: The per-episode fields kept in the .json's episode list.
_EPISODE_DOC = ("seed", "part", "t0", "scenario", "truth", "robot", "randomisation", "events")


def _episode_arrays(episodes: Sequence[LoopEpisode]) -> dict[str, NDArray[Any]]:
    """The per-episode arrays concatenated, each with its offsets (n_episodes + 1)."""
    arrays: dict[str, NDArray[Any]] = {}
    for key in _PER_EPISODE:
        parts: list[NDArray[Any]] = [
            np.asarray(getattr(ep, key), dtype=_DTYPES[key]) for ep in episodes
        ]
        lengths = [len(p) for p in parts]
        arrays[key] = np.concatenate(parts) if parts else np.zeros(0, dtype=_DTYPES[key])
        arrays[f"{key}_offsets"] = np.r_[0, np.cumsum(lengths, dtype=np.int64)].astype(np.int64)
    arrays["stream"] = arrays["stream"].reshape(-1, 6)
    arrays["labels"] = arrays["labels"].astype(str)
    return arrays


def save_loop_dataset(path: str | os.PathLike[str], ds: LoopDataset) -> Path:
    """Write ``<stem>.npz`` (per-episode arrays concatenated, with offsets) and ``<stem>.json``
    atomically, without pickles, in the window-dataset format (layout ``"episodes"``); return
    the npz path."""
    episodes = [{k: getattr(ep, k) for k in _EPISODE_DOC} for ep in ds.episodes]
    meta = {**ds.meta, "episode_list": json_safe(episodes)}
    return write_dataset_file(path, "episodes", _episode_arrays(ds.episodes), meta)


def load_loop_dataset(
    path: str | os.PathLike[str], max_bytes: int = MAX_DATASET_BYTES
) -> LoopDataset:
    """Read a file pair written by :func:`save_loop_dataset` (never unpickles).

    Raises
    ------
    ValueError
        Missing, oversized or corrupt files, a wrong format, version or layout, inconsistent
        offsets or shapes, unknown labels, or labels that do not follow from the stored event
        times; a file of the earlier loop format names :func:`convert_loop_dataset`.
    """
    where = f"loop dataset {Path(path)}"
    try:
        arrays, meta = read_dataset_file(path, "episodes", max_bytes)
    except ValueError as err:
        if _is_old_loop_file(path):
            raise ValueError(
                f"{where} is in the earlier loop-recording format ({OLD_LOOP_FORMAT[0]} "
                f"version {OLD_LOOP_FORMAT[1]}); rewrite it with "
                "handover_gym.detectors.recording.convert_loop_dataset(old, new)"
            ) from None
        raise ValueError(f"{where}: {err}") from None
    docs = meta.pop("episode_list", None)
    if not isinstance(docs, list):
        raise ValueError(f"{where}: the .json lacks the episode list")
    cols = _split_columns(arrays, len(docs), where)
    try:
        rule = _rule(meta)
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None
    episodes = []
    for i, doc in enumerate(docs):
        try:
            ep = _episode(doc, {k: v[i] for k, v in cols.items()})
            _check_episode(ep, rule)
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{where}: episode {i}: {err}") from None
        episodes.append(ep)
    return LoopDataset(episodes, meta)


def _is_old_loop_file(path: str | os.PathLike[str]) -> bool:
    try:
        _, meta = read_npz_pair(
            path, expected_format=OLD_LOOP_FORMAT[0], max_bytes=MAX_DATASET_BYTES
        )
    except ValueError:
        return False
    return meta.get("format_version") == OLD_LOOP_FORMAT[1]


def convert_loop_dataset(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], max_bytes: int = MAX_DATASET_BYTES
) -> Path:
    """Rewrite a loop recording of the earlier ``handover-gym-loop-dataset`` (version 1) format
    in the window-dataset format; return the new npz path.

    The arrays are the same; the episodes are checked as :func:`load_loop_dataset` checks them.

    Raises
    ------
    ValueError
        ``src`` is not a file pair of the earlier format, or its episodes are inconsistent.
    """
    arrays, meta = read_npz_pair(src, expected_format=OLD_LOOP_FORMAT[0], max_bytes=max_bytes)
    if meta.get("format_version") != OLD_LOOP_FORMAT[1]:
        raise ValueError(
            f"loop dataset {Path(src)}: format version {meta.get('format_version')!r} of "
            f"{OLD_LOOP_FORMAT[0]} is not {OLD_LOOP_FORMAT[1]}"
        )
    rest = {k: v for k, v in meta.items() if k not in _FILE_KEYS or k == "episode_list"}
    out = write_dataset_file(dst, "episodes", arrays, rest)
    load_loop_dataset(out, max_bytes)  # refuse to leave an inconsistent file behind unchecked
    return out


def _split_columns(
    arrays: Mapping[str, NDArray[Any]], n: int, where: str
) -> dict[str, list[NDArray[Any]]]:
    """Each per-episode array cut at its offsets into ``n`` pieces."""
    cols: dict[str, list[NDArray[Any]]] = {}
    for key in _PER_EPISODE:
        data, offs = arrays.get(key), arrays.get(f"{key}_offsets")
        if data is None or offs is None:
            raise ValueError(f"{where}: the .npz lacks {key!r} or its offsets")
        if (
            offs.ndim != 1
            or offs.dtype.kind not in "iu"
            or len(offs) != n + 1
            or offs[0] != 0
            or np.any(np.diff(offs) < 0)
            or offs[-1] != len(data)
        ):
            raise ValueError(f"{where}: bad offsets of {key!r}")
        cols[key] = [data[offs[i] : offs[i + 1]] for i in range(n)]
    if arrays["stream"].ndim != 2 or arrays["stream"].shape[1:] != (6,):
        raise ValueError(f"{where}: stream must be (n, 6), got {arrays['stream'].shape}")
    return cols


def _episode(doc: Mapping[str, Any], cols: Mapping[str, NDArray[Any]]) -> LoopEpisode:
    return LoopEpisode(
        seed=int(doc["seed"]),
        part=str(doc["part"]),
        scenario=dict(doc["scenario"]),
        stream=cols["stream"].astype(np.float32),
        t0=float(doc["t0"]),
        decision_index=cols["decision_index"].astype(np.int64),
        labels=cols["labels"].astype(str),
        truth=dict(doc["truth"]),
        robot=dict(doc["robot"]),
        randomisation=dict(doc["randomisation"]),
        events=dict(doc["events"]),
        actions=cols["actions"].astype(np.int8),
        load_share=cols["load_share"].astype(np.float32),
    )


def _check_episode(ep: LoopEpisode, rule: _LabelRule) -> None:
    classes = rule[0]
    if ep.part not in PARTS:
        raise ValueError(f"part {ep.part!r}")
    if not np.array_equal(ep.decision_index, decision_indices(len(ep.stream))):
        raise ValueError("decision indices are not the streaming detector's instants")
    allowed = (*classes, IGNORED)
    if len(ep.labels) != len(ep.decision_index) or not np.isin(ep.labels, allowed).all():
        raise ValueError("labels do not match the decisions")
    if len(ep.actions) != len(ep.load_share) or len(ep.stream) % max(len(ep.actions), 1):
        raise ValueError("actions, load shares and stream lengths disagree")
    if not np.array_equal(episode_labels(ep, rule), ep.labels):
        raise ValueError("labels do not follow from the stored event times")
