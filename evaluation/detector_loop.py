"""Detector datasets recorded where the detector acts: every decision of seeded HandOver-v1
episodes, labelled from the ground truth.

The paper's protocol (:mod:`handover_gym.evaluation.detector_data`) cuts one window per event
at a fixed lag after it on HandOver-v0, with a robot that never lets go. Here the detector's own
decision instants are kept: a :class:`~handover_gym.detectors.streaming.StreamingDetector` in
HandOver-v1 decides every :data:`~handover_gym.detectors.decision_labels.HOP` samples once
:data:`~handover_gym.detectors.decision_labels.WINDOW` samples are in (50 Hz at 1 kHz, warm-up
``"wait"``), on the window that ends at that sample. Each recorded episode keeps its whole
compensated wrench stream (``info["ft"]``, float32), so any window the env's detector would see
can be cut again.

This module is the recorder (:func:`record_loop_episode`, :func:`record_loop_dataset`) and the
check that a recording was made by the current env code (:func:`check_env_digest`). The rest of
a recording's life is elsewhere, one concern a module:

* what each episode draws, the recording robot and the domain randomisation:
  :mod:`handover_gym.evaluation.loop_draws`;
* the labels of the decisions, from the truth: :mod:`handover_gym.detectors.decision_labels`;
* the recordings, the windows cut from them and their files (the window-dataset format,
  layout ``"episodes"``): :mod:`handover_gym.detectors.recording`;
* the replay of a recording through another detector: :mod:`handover_gym.detectors.replay`.

**Split by scenario seed**: training episodes take seeds from :data:`TRAIN_SEEDS`, test episodes
from :data:`TEST_SEEDS`, the ``loop-train`` and ``loop-test`` blocks of
:data:`~handover_gym.evaluation.seeds.SEED_RANGES` (disjoint from each other and from every
suite's and selection set's seeds; checked by a test).

Examples::

    handover-gym make-dataset --protocol loop --train-episodes 200 --test-episodes 100 \\
        --out data/loop-dataset
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

import handover_gym.envs  # noqa: F401  (registers the envs)
from handover_gym.detectors import DETECTOR_CLASSES
from handover_gym.detectors.dataset import DATASET_PACKAGES
from handover_gym.detectors.decision_labels import (
    COLLISION_HOLD,
    GRASP_HORIZON,
    GRASP_SHARE,
    HOP,
    SAMPLE_RATE_HZ,
    WINDOW,
    decision_indices,
    grasp_time,
)
from handover_gym.detectors.fileio import package_versions
from handover_gym.detectors.recording import (
    LABEL_RULES,
    PARTS,
    LoopDataset,
    LoopEpisode,
    decision_counts,
    episode_labels,
    json_safe,
)
from handover_gym.envs import DEFAULT_ENV_ID
from handover_gym.envs.calibration import KTH_GIVER_RELEASE_SHARE
from handover_gym.envs.provenance import code_digest_for
from handover_gym.envs.scenario import draw_scenario

from .loop_draws import (
    RANDOMISATION_STREAM,
    ROBOT_STREAM,
    RecordingRobot,
    draw_constants,
    randomise_scenario,
)
from .seeds import seed_range

__all__ = [
    "HANDOVER_LOOP",
    "LOOP_ENV_ID",
    "TEST_SEEDS",
    "TRAIN_SEEDS",
    "LoopRecorder",
    "check_env_digest",
    "labelled_episode",
    "play_steps",
    "record_loop_dataset",
    "record_loop_episode",
    "stream_constants",
]

#: The env the datasets are recorded in.
LOOP_ENV_ID = DEFAULT_ENV_ID
#: Scenario seeds of the two parts (:data:`~handover_gym.evaluation.seeds.SEED_RANGES`).
TRAIN_SEEDS = seed_range("loop-train").seeds
TEST_SEEDS = seed_range("loop-test").seeds


class _Played(NamedTuple):
    """One episode's samples and per-period records, as the env gave them."""

    stream: NDArray[np.float32]  # (n, 6)
    t0: float  # s, time of stream[0]
    actions: NDArray[np.int8]
    shares: NDArray[np.float64]  # the load share at each period's last sample
    share_times: NDArray[np.float64]  # s
    info: dict[str, Any]  # the last step's


class Steps(NamedTuple):
    """An episode as :func:`play_steps` stepped it."""

    stream: NDArray[np.float32]  # (n, 6): every step's ``info["ft"]``
    t0: float  # s, time of stream[0]
    actions: list[Any]  # the action of every step
    infos: list[dict[str, Any]]  # every step's ``info``


def play_steps(
    env: gym.Env[Any, Any], act: Callable[[Any, dict[str, Any]], Any], obs: Any, info: Any
) -> Steps:
    """Step ``env`` from the reset's ``obs`` and ``info`` with ``act(obs, info)`` (the action
    for the next period) until the episode ends."""
    actions: list[Any] = []
    infos: list[dict[str, Any]] = []
    while True:
        action = act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        actions.append(action)
        infos.append(info)
        if terminated or truncated:
            break
    stream = np.concatenate([i["ft"] for i in infos]).astype(np.float32)
    return Steps(stream, float(infos[0]["ft_time"][0]), actions, infos)


def _play(env: gym.Env[Any, Any], robot: RecordingRobot, info: dict[str, Any]) -> _Played:
    """Step ``env`` with ``robot`` from the reset's ``info`` until the episode ends."""
    steps = play_steps(env, lambda _, inf: int(robot.act(inf)), None, info)
    return _Played(
        steps.stream,
        steps.t0,
        np.asarray(steps.actions, dtype=np.int8),
        np.asarray([float(i["truth"]["load_share"]) for i in steps.infos]),
        np.asarray([float(i["ft_time"][-1]) for i in steps.infos]),
        steps.infos[-1],
    )


def record_loop_episode(
    env: gym.Env[Any, Any], seed: int, part: str, randomise: bool = True
) -> LoopEpisode:
    """Record one episode of ``env`` (a HandOver-v1 without detector) with the recording robot.

    Parameters
    ----------
    env : gymnasium.Env
        ``gym.make(LOOP_ENV_ID, detector=None, ...)``.
    seed : int
        Scenario seed; the robot's and the randomisation's generators derive from it.
    part : str
        ``"train"`` or ``"test"`` (stored).
    randomise : bool, default True
        Apply :func:`~handover_gym.evaluation.loop_draws.randomise_scenario` to the scenario
        the seed draws.

    Returns
    -------
    LoopEpisode
    """
    seed = int(seed)
    scenario = draw_scenario(seed, env.unwrapped.distribution)  # type: ignore[attr-defined]
    randomisation: dict[str, Any] = {}
    if randomise:
        scenario, randomisation = randomise_scenario(
            scenario, np.random.default_rng([seed, RANDOMISATION_STREAM])
        )
    robot = RecordingRobot(np.random.default_rng([seed, ROBOT_STREAM]), scenario.behaviour)
    _, info = env.reset(seed=seed, options={"scenario": scenario})
    played = _play(env, robot, info)
    info = played.info
    truth = json_safe(info["truth"])
    events = {
        "t_grasp": grasp_time(truth["secure_grasp_time"], played.share_times, played.shares),
        "release_time": float(info["release_time"]),
        "release_end_time": float(info["release_end_time"]),
        "collision_times": [float(c) for c in truth["collision_times"]],
        "outcome": info["outcome"] or env.unwrapped.outcome_at_time_limit(),  # type: ignore[attr-defined]
    }
    robot_doc = {
        **robot.draws,
        **{k: float(info[k]) for k in ("release_time", "stop_time", "retract_time")},
    }
    doc = json_safe(scenario.to_dict())
    return labelled_episode("loop", seed, part, doc, played, robot_doc, randomisation, events)


def labelled_episode(
    protocol: str,
    seed: int,
    part: str,
    scenario: dict[str, Any],
    played: Any,
    robot: dict[str, Any],
    randomisation: dict[str, Any],
    events: dict[str, Any],
) -> LoopEpisode:
    """A recorded episode with its decisions labelled by ``protocol``'s rule
    (:data:`~handover_gym.detectors.recording.LABEL_RULES`) from its ``events``; ``played``
    has the episode's ``stream``, ``t0``, ``actions``, ``shares`` (the taker's load share per
    period) and last ``info``."""
    ep = LoopEpisode(
        seed=seed,
        part=part,
        scenario=scenario,
        stream=played.stream,
        t0=played.t0,
        decision_index=decision_indices(len(played.stream)),
        labels=np.zeros(0, dtype=str),
        truth=json_safe(played.info["truth"]),
        robot=robot,
        randomisation=randomisation,
        events=events,
        actions=played.actions,
        load_share=np.asarray(played.shares, dtype=np.float32),
    )
    ep.labels = episode_labels(ep, LABEL_RULES[protocol])
    return ep


def _part_seeds(n: int, seeds: range, rng: np.random.Generator) -> list[int]:
    if n > len(seeds):
        raise ValueError(f"at most {len(seeds)} episodes per part, got {n}")
    picks = rng.choice(len(seeds), size=n, replace=False)
    return [seeds[int(i)] for i in picks]


class LoopRecorder(NamedTuple):
    """How one env's loop recordings are made: what :meth:`record` needs besides the counts.

    Attributes
    ----------
    protocol : str
        ``meta["protocol"]``, a key of :data:`~handover_gym.detectors.recording.LABEL_RULES`.
    env_id : str
    classes : tuple of str
        The protocol's classes.
    seeds : (range, range)
        The train and test blocks of scenario seeds.
    record_episode : callable
        ``(env, seed, part, randomise) -> LoopEpisode``.
    constants : callable
        ``() -> dict``: the protocol's constants, JSON-ready (``meta["constants"]``).
    """

    protocol: str
    env_id: str
    classes: tuple[str, ...]
    seeds: tuple[range, range]
    record_episode: Callable[[gym.Env[Any, Any], int, str, bool], LoopEpisode]
    constants: Callable[[], dict[str, Any]]

    def record(
        self,
        n_train_episodes: int,
        n_test_episodes: int,
        seed: int = 0,
        *,
        randomise: bool = True,
        progress: bool = True,
        env_kwargs: Mapping[str, Any] | None = None,
    ) -> LoopDataset:
        """Record a loop dataset (module docstring).

        Parameters
        ----------
        n_train_episodes, n_test_episodes : int
            Episodes of each part (>= 0; at least one in all).
        seed : int, default 0
            Seed of the generator that picks the scenario seeds of both parts (from
            :attr:`seeds`).
        randomise : bool, default True
            Domain randomisation
            (:func:`~handover_gym.evaluation.loop_draws.randomise_scenario`); False: the env's
            nominal draws.
        progress : bool, default True
            A tqdm bar over episodes.
        env_kwargs : mapping, optional
            More ``gym.make`` arguments (narrowing, ``max_episode_steps``...); ``detector`` is
            always None.

        Returns
        -------
        LoopDataset

        Raises
        ------
        ValueError
            Negative or zero counts, or a ``detector`` in ``env_kwargs``.
        """
        n_tr, n_te = int(n_train_episodes), int(n_test_episodes)
        if n_tr < 0 or n_te < 0 or n_tr + n_te < 1:
            raise ValueError(
                f"need >= 0 episodes per part and >= 1 in all, got n_train_episodes="
                f"{n_train_episodes!r}, n_test_episodes={n_test_episodes!r}"
            )
        kwargs = dict(env_kwargs or {})
        if kwargs.get("detector") is not None:
            raise ValueError("env_kwargs may not set a detector: the recording env has none")
        kwargs["detector"] = None
        rng = np.random.default_rng(seed)
        plan = [(s, "train") for s in _part_seeds(n_tr, self.seeds[0], rng)]
        plan += [(s, "test") for s in _part_seeds(n_te, self.seeds[1], rng)]
        env = gym.make(self.env_id, **kwargs)
        episodes: list[LoopEpisode] = []
        try:
            bar = tqdm(plan, desc="episodes", unit="ep", disable=not progress or None)
            for s, part in bar:
                episodes.append(self.record_episode(env, s, part, randomise))
        finally:
            env.close()
        meta = {
            "protocol": self.protocol,
            "env_id": self.env_id,
            "env_kwargs": json_safe({k: v for k, v in kwargs.items() if k != "detector"}),
            "env_code_digest": code_digest_for(self.env_id),
            "seed": int(seed),
            "randomise": bool(randomise),
            "constants": self.constants(),
            "classes": list(self.classes),
            "n_episodes": {p: sum(ep.part == p for ep in episodes) for p in PARTS},
            "counts": decision_counts(episodes, self.classes),
            "versions": package_versions(DATASET_PACKAGES),
        }
        return LoopDataset(episodes, meta)


def stream_constants() -> dict[str, Any]:
    """The decision stream's and the collision label's constants (every protocol's)."""
    return {
        "collision_hold_s": COLLISION_HOLD,
        "sample_rate_hz": SAMPLE_RATE_HZ,
        "window": WINDOW,
        "hop": HOP,
    }


def _constants() -> dict[str, Any]:
    return {
        "grasp_share": GRASP_SHARE,
        "grasp_horizon_s": GRASP_HORIZON,
        **stream_constants(),
        **draw_constants(),
        "kth_giver_release_share": KTH_GIVER_RELEASE_SHARE,
        "train_seeds": [TRAIN_SEEDS.start, TRAIN_SEEDS.stop],
        "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop],
    }


#: HandOver-v1's loop recordings (protocol ``loop``).
HANDOVER_LOOP = LoopRecorder(
    "loop",
    LOOP_ENV_ID,
    DETECTOR_CLASSES,
    (TRAIN_SEEDS, TEST_SEEDS),
    record_loop_episode,
    _constants,
)
#: Record a HandOver-v1 loop dataset (:meth:`LoopRecorder.record`).
record_loop_dataset = HANDOVER_LOOP.record


def check_env_digest(data: LoopDataset, where: str) -> None:
    """Refuse recordings made by other env code than the current one.

    Parameters
    ----------
    data : LoopDataset
    where : str
        What to call the recordings in the error (e.g. ``"loop dataset PATH"``).

    Raises
    ------
    ValueError
        The recordings' ``env_code_digest`` is missing or differs from
        :func:`~handover_gym.envs.provenance.code_digest_for` of their env: their windows are
        not what the env produces now.
    """
    env_id = str(data.meta.get("env_id", ""))
    theirs, ours = data.meta.get("env_code_digest"), code_digest_for(env_id)
    if theirs != ours:
        raise ValueError(
            f"{where} was recorded by env code {str(theirs)[:16]}..., the current env code is "
            f"{ours[:16]}...: its windows are not what the env produces now; record a new "
            "one (run without --loop-dataset, or `handover-gym train-detector "
            "--save-loop-dataset PATH`)"
        )
