"""Detector datasets recorded where the detector acts: every decision of seeded HandOver-v1
episodes, labelled from the ground truth (issue 10, deliverable 1).

The paper's protocol (:mod:`handover_gym.evaluation.detector_data`) cuts one window per event
at a fixed lag after it on HandOver-v0, with a robot that never lets go. Here the detector's own
decision instants are kept: a :class:`~handover_gym.detectors.streaming.StreamingDetector` in
HandOver-v1 decides every :data:`HOP` samples once :data:`WINDOW` samples are in (50 Hz at
1 kHz, warm-up ``"wait"``), on the window that ends at that sample. Each recorded episode keeps
its whole compensated wrench stream (``info["ft"]``, float32), so any window the env's detector
would see can be cut again, and :func:`replay` feeds another detector the same samples in the
same 20-sample periods as the env.

**The recording robot** acts from ground truth the way detector-driven robots act, so the
windows show the arm tracking, stopping and retracting (all draws from the episode's own
generator, ``numpy.random.default_rng([seed, ROBOT_STREAM])``, stored in ``robot``):

* :attr:`~handover_gym.envs.spaces.Action.CONTINUE` by default;
* after the first ground-truth collision (an obstacle hit or the partner's bump):
  :attr:`~handover_gym.envs.spaces.Action.STOP` after a reaction drawn in
  :data:`STOP_REACTION_S`; in :data:`RETRACT_PROBABILITY` of those episodes
  :attr:`~handover_gym.envs.spaces.Action.RETRACT` a delay drawn in :data:`RETRACT_DELAY_S`
  after the stop. HandOver-v1 ends an obstacle episode once a stopped arm has rested 0.2 s
  (``collision_handled``), so a retract drawn later than that never happens there; after a
  bump the episode goes on and the retract is seen;
* firm grasps: :attr:`~handover_gym.envs.spaces.Action.RELEASE` when the partner's load share
  (``info["truth"]["load_share"]``) first reaches a level drawn in :data:`RELEASE_SHARE`, in
  :data:`RELEASE_PROBABILITY` of them; the others never release (the partner pulls, then gives
  up: ``timeout``).

**Domain randomisation** (deliverable 5; ``randomise=True``, draws from
``default_rng([seed, RANDOMISATION_STREAM])``, stored in ``randomisation``): the scenario the
env would draw for the seed is perturbed with
:func:`~handover_gym.envs.scenario.perturb_scenario` and passed as ``options={"scenario": ...}``:

* sensor white noise: ``force_std`` and ``torque_std`` times a factor drawn log-uniformly in
  :data:`NOISE_STD_FACTOR`;
* sensor bias: a new constant offset per channel, uniform within :data:`BIAS_COUNTS` counts of
  the ATI Mini45 SI-580-20's resolution (1/4 N, 1/188 N·m for Tx, Ty, 1/376 N·m for Tz:
  :data:`~handover_gym.envs.sensor.MINI45_RESOLUTION`): up to ±0.5 N and ±0.021 / ±0.011 N·m,
  the few tenths of a newton and hundredths of a newton-metre a tared Mini45 drifts by (the
  sensor module models "noise and bias of about one count of its resolution"; two to four counts
  cover a tare some time ago). The v1 robot fits its payload on a static window that includes
  the bias, so part of it ends up in the mass and centre-of-mass estimate, as on a real robot;
* partner timing: the force profile's ``grip_rise_s`` and ``contact_to_grip_s`` each times a
  factor drawn in :data:`TIMING_FACTOR`, and its load-transfer times (``load_t10_s``,
  ``load_t50_s``, ``load_t90_s``, one factor, so their order holds) times a factor in the same
  range: the load ramp is what the wrist sees, and it must not be one simulator's ramp;
* partner force: ``peak_grip_ratio`` times a factor in :data:`GRIP_FORCE_FACTOR`.

The scenario fields derived from the profile are recomputed as
:func:`~handover_gym.envs.scenario.calibrate_partner` derives them (peak grip per pad, the pull's
delay); a combination the constructors refuse is drawn again (at most
:data:`MAX_REDRAWS` times, then the nominal scenario is kept and ``randomisation["redraws"]``
says so).

**Labels** per decision, from the ground truth (:func:`label_decisions`), in this order:

1. after the release command the decision no longer matters: windows ending after it are
   ignored (``""``) until the window starts after the release's end
   (``info["release_end_time"]``, the pads lost the object), then the rules below go on;
2. ``grasp`` from ``t_grasp = max(secure_grasp_time, first time load_share >= GRASP_SHARE)``
   on, until the release command (:data:`GRASP_SHARE`), for at most :data:`GRASP_HORIZON` s:
   later decisions of a grasp the robot has not answered (the partner tugs, then gives up)
   are ignored (``""``). They are grasps too, but a robot should have let go long before, and
   a never-releasing episode gives up to 250 of them against 3-20 for an answered one: kept,
   they would make the class mostly the tug, not the load transfer the detector must see;
3. ``collision`` for decisions within :data:`COLLISION_HOLD` s after any collision time
   (``truth["collision_times"]``: obstacle hits and the partner's bump);
4. ``noise`` otherwise: nobody touching, free motion, tracking, stopping, retracting, weak
   grasps, misses, the partner touching before the load point.

**Split by scenario seed**: training episodes take seeds from :data:`TRAIN_SEEDS`, test episodes
from :data:`TEST_SEEDS`; both ranges are disjoint from each other and from every bundled suite's
seeds (100000-400023; checked by a test).

Examples::

    handover-gym make-dataset --protocol loop --train-episodes 200 --test-episodes 100 \\
        --out data/loop-dataset
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

import handover_gym.envs  # noqa: F401  (registers the envs)
from handover_gym.detectors import DETECTOR_CLASSES
from handover_gym.detectors.dataset import DATASET_PACKAGES, WindowDataset
from handover_gym.detectors.fileio import package_versions, read_npz_pair, write_npz_pair
from handover_gym.envs.calibration import KTH_GIVER_RELEASE_SHARE
from handover_gym.envs.provenance import env_code_digest
from handover_gym.envs.scenario import Scenario, draw_scenario, perturb_scenario
from handover_gym.envs.sensor import MINI45_RESOLUTION
from handover_gym.envs.spaces import Action

__all__ = [
    "BIAS_COUNTS",
    "COLLISION_HOLD",
    "GRASP_HORIZON",
    "GRASP_SHARE",
    "GRIP_FORCE_FACTOR",
    "HOP",
    "LOOP_DATASET_FORMAT",
    "LOOP_ENV_ID",
    "NOISE_STD_FACTOR",
    "RELEASE_PROBABILITY",
    "RELEASE_SHARE",
    "RETRACT_DELAY_S",
    "RETRACT_PROBABILITY",
    "SAMPLE_RATE_HZ",
    "STOP_REACTION_S",
    "TEST_SEEDS",
    "TIMING_FACTOR",
    "TRAIN_SEEDS",
    "WINDOW",
    "LoopDataset",
    "LoopEpisode",
    "RecordingRobot",
    "ReplayResult",
    "check_env_digest",
    "decision_indices",
    "label_decisions",
    "load_loop_dataset",
    "randomise_scenario",
    "record_loop_dataset",
    "record_loop_episode",
    "replay",
    "save_loop_dataset",
]

#: The env the datasets are recorded in.
LOOP_ENV_ID = "handover_gym/HandOver-v1"
#: Partner's share of the object's weight from which a decision is a *grasp* (once the grip is
#: also secure): the partner carries more than the robot. The KTH human giver lets go at
#: 61.6 % transfer (:data:`~handover_gym.envs.calibration.KTH_GIVER_RELEASE_SHARE`), so a robot
#: whose decision, 20 ms decision period and Robotiq 2F-85 opening (~20 ms to lose the pads)
#: must be done by then decides before it; and below about half the load a firm grasp cannot
#: be told from a weak one by the wrist: weak grasps in HandOver-v1 take 43-69 % of the load
#: (10-75 % quantiles of their peak share over 45 obstacle-free weak grasps of the default
#: loop recordings) before they slip. 0.25 was tried first: detector-trigger then dropped 10-15 %
#: of the held-out episodes (all weak grasps), against 4 % at 0.5 and 2.7 % at 0.75 (at 0.12 s
#: and 0.27 s more median delay) on 150 held-out trigger episodes (docs/reports/detector).
GRASP_SHARE = 0.5
#: Decisions this long after a collision (s) are *collision* (ten 50 Hz decisions): the impact
#: is in the window's most recent fifth, and the LAAS robot stopped within 0.2 s at best.
COLLISION_HOLD = 0.2
#: Longest stretch (s) of decisions labelled ``grasp`` after ``t_grasp`` (later ones of an
#: unanswered grasp are ignored). One second covers the rest of the load transfer (the KTH
#: taker carries 90 % of the load 0.49 s after the grip began) and the start of the tug.
GRASP_HORIZON = 1.0
#: Sample rate of the wrench stream (Hz): one sample per 1 ms physics step.
SAMPLE_RATE_HZ = 1000.0
#: Window length (samples) and samples between decisions of the env's streaming detector
#: (``StreamingDetector`` defaults: 1024 samples, 50 Hz at 1 kHz).
WINDOW = 1024
HOP = 20
#: Recording robot: reaction to the first collision (s, uniform).
STOP_REACTION_S = (0.0, 0.1)
#: Share of collision episodes in which the robot retracts after stopping.
RETRACT_PROBABILITY = 1.0 / 3.0
#: Delay from the stop to the retract (s, uniform).
RETRACT_DELAY_S = (0.3, 1.0)
#: Share of firm-grasp episodes in which the robot releases at all.
RELEASE_PROBABILITY = 0.7
#: Load share at which a releasing robot releases (uniform): early, late and around the KTH
#: giver's 0.616.
RELEASE_SHARE = (0.3, 0.9)
#: Domain randomisation: factor on the sensor's white-noise std (log-uniform).
NOISE_STD_FACTOR = (0.5, 2.0)
#: Domain randomisation: bias per channel, uniform within +- this many counts of the Mini45's
#: resolution (forces, torques).
BIAS_COUNTS = (2.0, 4.0)
#: Domain randomisation: factors on the partner's timing and on its peak grip (uniform).
TIMING_FACTOR = (0.7, 1.4)
GRIP_FORCE_FACTOR = (0.8, 1.25)
#: Draws of the randomisation tried before the nominal scenario is kept.
MAX_REDRAWS = 20
#: Scenario seeds of the two parts: disjoint, and disjoint from the bundled suites' seeds
#: (100000-400023).
TRAIN_SEEDS = range(10_000_000, 20_000_000)
TEST_SEEDS = range(20_000_000, 30_000_000)
#: Sub-streams of an episode's seed for the robot's and the randomisation's draws.
ROBOT_STREAM = 1
RANDOMISATION_STREAM = 2
LOOP_DATASET_FORMAT = "handover-gym-loop-dataset"
LOOP_DATASET_FORMAT_VERSION = 1
#: Size limit (bytes) of a loop dataset's files and decompressed arrays: a 20 s episode is
#: 0.5 MB of float32 wrench, so 1 GiB holds about 2000 such episodes.
MAX_LOOP_DATASET_BYTES = 1 << 30
#: Label of an ignored decision (after a release command, before the window is clear of it).
IGNORED = ""
PARTS = ("train", "test")

_LABELS = (*DETECTOR_CLASSES, IGNORED)


# -- labels --------------------------------------------------------------------------------------


def decision_indices(n_samples: int, window: int = WINDOW, hop: int = HOP) -> NDArray[np.int64]:
    """Indices (into the stream) of the last sample of every decision window.

    The streaming detector decides when its sample count is a multiple of ``hop`` and at least
    ``window`` (warm-up ``"wait"``).

    >>> decision_indices(1100).tolist()
    [1039, 1059, 1079, 1099]
    """
    first = -(-window // hop) * hop
    return np.arange(first, n_samples + 1, hop, dtype=np.int64) - 1


def _index(t: float, t0: float) -> float:
    """Stream index of time ``t`` (s); ``inf`` stays ``inf``."""
    if not math.isfinite(t):
        return math.inf
    return float(round((t - t0) * SAMPLE_RATE_HZ))


def label_decisions(
    decision_index: NDArray[np.int64],
    *,
    t0: float,
    grasp_time: float,
    release_time: float,
    release_end_time: float,
    collision_times: Sequence[float],
    window: int = WINDOW,
) -> NDArray[np.str_]:
    """Ground-truth label of each decision (rules in the module docstring).

    Times are compared as stream indices (``round((t - t0) * 1000)``), so a decision at the
    sample of an event is exact.

    Parameters
    ----------
    decision_index : ndarray of int
        Stream index of each decision window's last sample.
    t0 : float
        Time of the stream's first sample (s).
    grasp_time : float
        ``t_grasp`` (s; ``inf``: never).
    release_time, release_end_time : float
        Release command and the pads' losing the object (s; ``inf``: never).
    collision_times : sequence of float
        Ground-truth collision times (s).
    window : int, default :data:`WINDOW`

    Returns
    -------
    ndarray of str
        ``"collision"``, ``"grasp"``, ``"noise"`` or ``""`` (ignored).

    Examples
    --------
    >>> idx = np.array([1039, 1059, 1079, 1099])
    >>> label_decisions(idx, t0=0.001, grasp_time=1.06, release_time=1.08,
    ...                 release_end_time=1.09, collision_times=[]).tolist()
    ['noise', 'grasp', 'grasp', '']
    """
    idx = np.asarray(decision_index, dtype=np.int64)
    labels = np.full(idx.shape, "noise", dtype="<U9")
    for c in collision_times:
        ci = _index(c, t0)
        labels[(idx >= ci) & (idx < ci + COLLISION_HOLD * SAMPLE_RATE_HZ)] = "collision"
    gi, ri, ei = _index(grasp_time, t0), _index(release_time, t0), _index(release_end_time, t0)
    labels[(idx >= gi) & (idx <= ri)] = "grasp"
    labels[(idx > gi + GRASP_HORIZON * SAMPLE_RATE_HZ) & (idx <= ri)] = IGNORED
    labels[(idx > ri) & (idx - (window - 1) <= ei)] = IGNORED
    return labels


def grasp_time(secure_grasp_time: float, share_times: NDArray[Any], shares: NDArray[Any]) -> float:
    """``t_grasp = max(secure_grasp_time, first time load_share >= GRASP_SHARE)`` (s; ``inf``
    if either never happens); ``shares`` are the load shares at the ``share_times`` (each
    period's last sample)."""
    reached = np.flatnonzero(np.asarray(shares) >= GRASP_SHARE)
    first = float(share_times[reached[0]]) if reached.size else math.inf
    return max(float(secure_grasp_time), first)


# -- the recording robot -------------------------------------------------------------------------


class RecordingRobot:
    """Acts from ground truth like a detector-driven robot (module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's robot generator; every draw is made at construction.
    behaviour : str
        The partner's behaviour (only firm grasps are released).

    Attributes
    ----------
    draws : dict
        JSON-ready: ``release`` (bool), ``release_share``, ``stop_reaction_s``, ``retract``
        (bool), ``retract_delay_s``.
    """

    def __init__(self, rng: np.random.Generator, behaviour: str) -> None:
        release = bool(rng.random() < RELEASE_PROBABILITY) and behaviour == "firm_grasp"
        self.draws: dict[str, Any] = {
            "release": release,
            "release_share": float(rng.uniform(*RELEASE_SHARE)),
            "stop_reaction_s": float(rng.uniform(*STOP_REACTION_S)),
            "retract": bool(rng.random() < RETRACT_PROBABILITY),
            "retract_delay_s": float(rng.uniform(*RETRACT_DELAY_S)),
        }
        self._stop_at = math.inf
        self._stop_time = math.inf
        self._stopped = self._retracted = self._released = False

    def act(self, info: Mapping[str, Any]) -> Action:
        """The action for the next period, given the last ``info`` (its ``time`` is now)."""
        d, truth, now = self.draws, info["truth"], float(info["time"])
        if d["release"] and not self._released and truth["load_share"] >= d["release_share"]:
            self._released = True
            return Action.RELEASE
        if truth["collision_times"] and math.isinf(self._stop_at):
            self._stop_at = min(truth["collision_times"]) + d["stop_reaction_s"]
        if not self._stopped and now >= self._stop_at - 1e-9:
            self._stopped, self._stop_time = True, now
            return Action.STOP
        retract_at = self._stop_time + d["retract_delay_s"]
        if d["retract"] and not self._retracted and now >= retract_at - 1e-9:
            self._retracted = True
            return Action.RETRACT
        return Action.CONTINUE


# -- domain randomisation ------------------------------------------------------------------------


def randomise_scenario(
    scenario: Scenario, rng: np.random.Generator
) -> tuple[Scenario, dict[str, Any]]:
    """``scenario`` with the sensor and partner perturbed (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A HandOver-v1 scenario (with a partner force profile).
    rng : numpy.random.Generator
        The episode's randomisation generator.

    Returns
    -------
    Scenario
        Accepted by the constructors (physically consistent).
    dict
        The factors and bias drawn (JSON-ready), ``redraws`` (refused draws) and ``applied``
        (False if every draw was refused and the nominal scenario is returned).
    """
    forces = scenario.forces
    if forces is None:
        raise ValueError("randomise_scenario needs a HandOver-v1 scenario (forces is None)")
    res = np.asarray(MINI45_RESOLUTION)
    counts = np.r_[np.full(3, BIAS_COUNTS[0]), np.full(3, BIAS_COUNTS[1])]
    for redraws in range(MAX_REDRAWS):
        lo, hi = np.log(NOISE_STD_FACTOR)
        d: dict[str, Any] = {
            "noise_std_factor": float(np.exp(rng.uniform(lo, hi))),
            "bias": [float(b) for b in rng.uniform(-1.0, 1.0, 6) * counts * res],
            "grip_rise_factor": float(rng.uniform(*TIMING_FACTOR)),
            "contact_to_grip_factor": float(rng.uniform(*TIMING_FACTOR)),
            "load_time_factor": float(rng.uniform(*TIMING_FACTOR)),
            "peak_grip_factor": float(rng.uniform(*GRIP_FORCE_FACTOR)),
        }
        try:
            out = perturb_scenario(scenario, **d)
        except ValueError:
            continue
        return out, {**d, "redraws": redraws, "applied": True}
    return scenario, {"redraws": MAX_REDRAWS, "applied": False}


# -- episodes and datasets -----------------------------------------------------------------------


@dataclass
class LoopEpisode:
    """One recorded HandOver-v1 episode and its labelled decisions.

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


def _json_safe(value: Any) -> Any:
    """Plain JSON types (floats stay floats, ``inf`` included)."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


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
        Apply :func:`randomise_scenario` to the scenario the seed draws.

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
    chunks: list[NDArray[np.float64]] = []
    actions: list[int] = []
    shares: list[float] = []
    share_times: list[float] = []
    t0 = math.nan
    while True:
        action = robot.act(info)
        _, _, terminated, truncated, info = env.step(int(action))
        if not chunks:
            t0 = float(info["ft_time"][0])
        chunks.append(info["ft"])
        actions.append(int(action))
        shares.append(float(info["truth"]["load_share"]))
        share_times.append(float(info["ft_time"][-1]))
        if terminated or truncated:
            break
    stream = np.concatenate(chunks).astype(np.float32)
    truth = _json_safe(info["truth"])
    share_arr = np.asarray(shares)
    events = {
        "t_grasp": grasp_time(truth["secure_grasp_time"], np.asarray(share_times), share_arr),
        "release_time": float(info["release_time"]),
        "release_end_time": float(info["release_end_time"]),
        "collision_times": [float(c) for c in truth["collision_times"]],
        "outcome": info["outcome"] or env.unwrapped.outcome_at_time_limit(),  # type: ignore[attr-defined]
    }
    idx = decision_indices(len(stream))
    labels = label_decisions(
        idx,
        t0=t0,
        grasp_time=events["t_grasp"],
        release_time=events["release_time"],
        release_end_time=events["release_end_time"],
        collision_times=events["collision_times"],
    )
    robot_doc = {
        **robot.draws,
        "release_time": float(info["release_time"]),
        "stop_time": float(info["stop_time"]),
        "retract_time": float(info["retract_time"]),
    }
    return LoopEpisode(
        seed=seed,
        part=part,
        scenario=_json_safe(scenario.to_dict()),
        stream=stream,
        t0=t0,
        decision_index=idx,
        labels=labels,
        truth=truth,
        robot=robot_doc,
        randomisation=randomisation,
        events=events,
        actions=np.asarray(actions, dtype=np.int8),
        load_share=share_arr.astype(np.float32),
    )


def _counts(episodes: Sequence[LoopEpisode]) -> dict[str, dict[str, int]]:
    """Decisions per label (``"ignored"`` for ``""``) and part."""
    out: dict[str, dict[str, int]] = {}
    for part in PARTS:
        labels = [ep.labels for ep in episodes if ep.part == part]
        cat = np.concatenate(labels) if labels else np.zeros(0, dtype=str)
        out[part] = {c: int(np.sum(cat == c)) for c in DETECTOR_CLASSES}
        out[part]["ignored"] = int(np.sum(cat == IGNORED))
    return out


@dataclass
class LoopDataset:
    """Recorded loop episodes and their provenance.

    Attributes
    ----------
    episodes : list of LoopEpisode
    meta : dict
        JSON-ready: ``protocol`` ("loop"), the constants, ``env_id``, ``env_kwargs``,
        ``env_code_digest``, ``versions``, ``seed``, ``randomise``, ``counts`` (decisions per
        label and part) and ``episodes`` per part.
    """

    episodes: list[LoopEpisode]
    meta: dict[str, Any]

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
        """Whether each decision is at or after its episode's first contact."""
        out = np.zeros(ep_ids.size, dtype=bool)
        for k, (e, d) in enumerate(zip(ep_ids.tolist(), dec_ids.tolist(), strict=True)):
            ep = self.episodes[e]
            out[k] = ep.decision_time[d] >= float(ep.truth["first_contact_time"])
        return out

    def windows(
        self,
        part: str,
        per_class: int | Mapping[str, int] | None = None,
        rng: np.random.Generator | int | None = 0,
        classes: Sequence[str] = DETECTOR_CLASSES,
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
        classes : sequence of str, default ``DETECTOR_CLASSES``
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
            decisions).

        Raises
        ------
        ValueError
            Unknown part or class, or fewer decisions of a class than ``per_class``.
        """
        bad = [c for c in classes if c not in DETECTOR_CLASSES]
        if bad:
            raise ValueError(f"classes must be among {DETECTOR_CLASSES}, got {bad}")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        ep_ids, dec_ids, labels = self._candidates(part, classes)
        if per_class is not None:
            counts = (
                {c: per_class.get(c, 0) for c in classes}
                if isinstance(per_class, Mapping)
                else dict.fromkeys(classes, per_class)
            )
            chosen = []
            for c in classes:
                k = counts[c]
                if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
                    raise ValueError(f"per_class must be None or >= 0, got {per_class!r}")
                pool = np.flatnonzero(labels == c)
                if c == "noise" and contact_noise is not None:
                    if not 0 <= int(contact_noise) <= k:
                        raise ValueError(
                            f"contact_noise must be in [0, {k}] (the noise count), "
                            f"got {contact_noise!r}"
                        )
                    touched = self._after_contact(ep_ids[pool], dec_ids[pool])
                    for sub, n in (
                        (pool[touched], int(contact_noise)),
                        (pool[~touched], k - int(contact_noise)),
                    ):
                        if sub.size < n:
                            raise ValueError(
                                f"the {part} part has {sub.size} noise decisions of that kind, "
                                f"fewer than {n}"
                            )
                        chosen.append(np.sort(gen.choice(sub, size=n, replace=False)))
                    continue
                if pool.size < k:
                    raise ValueError(
                        f"the {part} part has {pool.size} {c!r} decisions, fewer than "
                        f"per_class={per_class}"
                    )
                chosen.append(np.sort(gen.choice(pool, size=int(k), replace=False)))
            sel = np.concatenate(chosen) if chosen else np.zeros(0, np.int64)
            ep_ids, dec_ids, labels = ep_ids[sel], dec_ids[sel], labels[sel]
        out = np.empty((len(labels), WINDOW, 6), dtype=np.float64)
        for k, (e, d) in enumerate(zip(ep_ids.tolist(), dec_ids.tolist(), strict=True)):
            ep = self.episodes[e]
            end = int(ep.decision_index[d])
            out[k] = ep.stream[end - WINDOW + 1 : end + 1]
        meta = {
            **{k: v for k, v in self.meta.items() if k != "episode_list"},
            "source": "loop",
            # the key the window datasets and model cards use for the recording code's digest
            "env_source_sha256": self.meta.get("env_code_digest"),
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
        classes: Sequence[str] = DETECTOR_CLASSES,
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


def _part_seeds(n: int, seeds: range, rng: np.random.Generator) -> list[int]:
    if n > len(seeds):
        raise ValueError(f"at most {len(seeds)} episodes per part, got {n}")
    picks = rng.choice(len(seeds), size=n, replace=False)
    return [seeds[int(i)] for i in picks]


def record_loop_dataset(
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
        :data:`TRAIN_SEEDS` and :data:`TEST_SEEDS`).
    randomise : bool, default True
        Domain randomisation (:func:`randomise_scenario`); False: the env's nominal draws.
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
    plan = [(s, "train") for s in _part_seeds(n_tr, TRAIN_SEEDS, rng)]
    plan += [(s, "test") for s in _part_seeds(n_te, TEST_SEEDS, rng)]
    env = gym.make(LOOP_ENV_ID, **kwargs)
    episodes: list[LoopEpisode] = []
    try:
        bar = tqdm(plan, desc="episodes", unit="ep", disable=not progress or None)
        for s, part in bar:
            episodes.append(record_loop_episode(env, s, part, randomise))
    finally:
        env.close()
    meta = {
        "format": LOOP_DATASET_FORMAT,
        "format_version": LOOP_DATASET_FORMAT_VERSION,
        "protocol": "loop",
        "env_id": LOOP_ENV_ID,
        "env_kwargs": _json_safe({k: v for k, v in kwargs.items() if k != "detector"}),
        "env_code_digest": env_code_digest(),
        "seed": int(seed),
        "randomise": bool(randomise),
        "constants": _constants(),
        "classes": list(DETECTOR_CLASSES),
        "n_episodes": {p: sum(ep.part == p for ep in episodes) for p in PARTS},
        "counts": _counts(episodes),
        "versions": package_versions(DATASET_PACKAGES),
    }
    return LoopDataset(episodes, meta)


def _constants() -> dict[str, Any]:
    return {
        "grasp_share": GRASP_SHARE,
        "collision_hold_s": COLLISION_HOLD,
        "grasp_horizon_s": GRASP_HORIZON,
        "sample_rate_hz": SAMPLE_RATE_HZ,
        "window": WINDOW,
        "hop": HOP,
        "stop_reaction_s": list(STOP_REACTION_S),
        "retract_probability": RETRACT_PROBABILITY,
        "retract_delay_s": list(RETRACT_DELAY_S),
        "release_probability": RELEASE_PROBABILITY,
        "release_share": list(RELEASE_SHARE),
        "noise_std_factor": list(NOISE_STD_FACTOR),
        "bias_counts": list(BIAS_COUNTS),
        "bias_resolution": list(MINI45_RESOLUTION),
        "timing_factor": list(TIMING_FACTOR),
        "grip_force_factor": list(GRIP_FORCE_FACTOR),
        "kth_giver_release_share": KTH_GIVER_RELEASE_SHARE,
        "train_seeds": [TRAIN_SEEDS.start, TRAIN_SEEDS.stop],
        "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop],
    }


# -- replay --------------------------------------------------------------------------------------


class ReplayResult(NamedTuple):
    """Per labelled decision of a replay: truth, prediction, probabilities, where and when."""

    y_true: NDArray[np.str_]
    y_pred: NDArray[np.str_]
    proba: NDArray[np.float64]  # (N, 3) in the detector's classes_ order
    episode: NDArray[np.int64]  # index into dataset.episodes
    time: NDArray[np.float64]  # s, the decision's window's last sample


def _fresh(detector: Any) -> Any:
    own = detector.fresh() if hasattr(detector, "fresh") else copy.deepcopy(detector)
    own.reset()
    return own


def _env_periods(n_samples: int, period: int) -> list[tuple[int, float]]:
    """(first sample index, ``t0`` of the push) of every env period, computed as the env
    computes its sample times (``steps * frame_skip * dt + dt``)."""
    dt = 1.0 / SAMPLE_RATE_HZ
    return [(k * period, (k * period) * dt + dt) for k in range(n_samples // period)]


def replay(dataset: LoopDataset, detector: Any, part: str = "test") -> ReplayResult:
    """Push every episode of ``part`` through a fresh copy of ``detector`` as the env does.

    Parameters
    ----------
    dataset : LoopDataset
    detector : streaming detector
        Streaming protocol (``reset``, ``push``, ``classes_``); copied with ``fresh()`` or
        :func:`copy.deepcopy`, never modified.
    part : {"train", "test"}, default "test"

    Returns
    -------
    ReplayResult
        Ignored decisions dropped; ``y_pred`` the class of highest probability.

    Raises
    ------
    AssertionError
        The detector's decision instants differ from the dataset's (another window or rate).
    """
    if part not in PARTS:
        raise ValueError(f"part must be 'train' or 'test', got {part!r}")
    classes = np.asarray(tuple(detector.classes_))
    dt = 1.0 / SAMPLE_RATE_HZ
    y_true, proba, eps, times = [], [], [], []
    for e, ep in enumerate(dataset.episodes):
        if ep.part != part:
            continue
        det = _fresh(detector)
        stream = ep.stream.astype(np.float64)
        period = len(stream) // max(len(ep.actions), 1)
        dec_t: list[float] = []
        dec_p: list[NDArray[np.float64]] = []
        for start, t0 in _env_periods(len(stream), period):
            for t, p in det.push(stream[start : start + period], t0, dt):
                dec_t.append(t)
                dec_p.append(np.asarray(p, dtype=np.float64))
        got = np.asarray(dec_t)
        assert got.shape == ep.decision_index.shape and np.allclose(
            got, ep.decision_time, atol=1e-9, rtol=0
        ), f"episode {e} (seed {ep.seed}): the detector's decision instants differ"
        keep = ep.labels != IGNORED
        y_true.append(ep.labels[keep])
        proba.append(np.asarray(dec_p).reshape(-1, len(classes))[keep])
        eps.append(np.full(int(keep.sum()), e, dtype=np.int64))
        times.append(got[keep])
    if not y_true:
        empty = np.zeros(0)
        return ReplayResult(
            empty.astype(str),
            empty.astype(str),
            np.zeros((0, len(classes))),
            empty.astype(np.int64),
            empty,
        )
    p = np.concatenate(proba)
    return ReplayResult(
        np.concatenate(y_true),
        classes[np.argmax(p, axis=1)] if len(p) else np.zeros(0, dtype=str),
        p,
        np.concatenate(eps),
        np.concatenate(times),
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


def save_loop_dataset(path: str | os.PathLike[str], ds: LoopDataset) -> Path:
    """Write ``<stem>.npz`` (per-episode arrays concatenated, with offsets) and ``<stem>.json``
    atomically, without pickles; return the npz path."""
    arrays: dict[str, NDArray[Any]] = {}
    for key in _PER_EPISODE:
        parts: list[NDArray[Any]] = [
            np.asarray(getattr(ep, key), dtype=_DTYPES[key]) for ep in ds.episodes
        ]
        lengths = [len(p) for p in parts]
        arrays[key] = np.concatenate(parts) if parts else np.zeros(0, dtype=_DTYPES[key])
        arrays[f"{key}_offsets"] = np.r_[0, np.cumsum(lengths, dtype=np.int64)].astype(np.int64)
    arrays["stream"] = arrays["stream"].reshape(-1, 6)
    arrays["labels"] = arrays["labels"].astype(str)
    episodes = [
        {
            "seed": ep.seed,
            "part": ep.part,
            "t0": ep.t0,
            "scenario": ep.scenario,
            "truth": ep.truth,
            "robot": ep.robot,
            "randomisation": ep.randomisation,
            "events": ep.events,
        }
        for ep in ds.episodes
    ]
    meta = {
        **ds.meta,
        "format": LOOP_DATASET_FORMAT,
        "format_version": LOOP_DATASET_FORMAT_VERSION,
        "episode_list": _json_safe(episodes),
    }
    return write_npz_pair(path, arrays, meta, compress=True)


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
        :func:`~handover_gym.envs.provenance.env_code_digest`: their windows are not what the
        env produces now.
    """
    theirs, ours = data.meta.get("env_code_digest"), env_code_digest()
    if theirs != ours:
        raise ValueError(
            f"{where} was recorded by env code {str(theirs)[:16]}..., the current env code is "
            f"{ours[:16]}...: its windows are not what the env produces now; record a new "
            "one (run without --loop-dataset, or `handover-gym train-detector "
            "--save-loop-dataset PATH`)"
        )


def load_loop_dataset(
    path: str | os.PathLike[str], max_bytes: int = MAX_LOOP_DATASET_BYTES
) -> LoopDataset:
    """Read a file pair written by :func:`save_loop_dataset` (never unpickles).

    Raises
    ------
    ValueError
        Missing, oversized or corrupt files, a wrong format or version, inconsistent offsets
        or shapes, unknown labels, or labels that do not follow from the stored event times.
    """
    arrays, meta = read_npz_pair(path, expected_format=LOOP_DATASET_FORMAT, max_bytes=max_bytes)
    where = f"loop dataset {Path(path)}"
    if meta.get("format_version") != LOOP_DATASET_FORMAT_VERSION:
        raise ValueError(f"{where}: format version {meta.get('format_version')!r} not supported")
    docs = meta.pop("episode_list", None)
    if not isinstance(docs, list):
        raise ValueError(f"{where}: the .json lacks the episode list")
    cols: dict[str, list[NDArray[Any]]] = {}
    for key in _PER_EPISODE:
        data, offs = arrays.get(key), arrays.get(f"{key}_offsets")
        if data is None or offs is None:
            raise ValueError(f"{where}: the .npz lacks {key!r} or its offsets")
        if (
            offs.ndim != 1
            or offs.dtype.kind not in "iu"
            or len(offs) != len(docs) + 1
            or offs[0] != 0
            or np.any(np.diff(offs) < 0)
            or offs[-1] != len(data)
        ):
            raise ValueError(f"{where}: bad offsets of {key!r}")
        cols[key] = [data[offs[i] : offs[i + 1]] for i in range(len(docs))]
    if arrays["stream"].ndim != 2 or arrays["stream"].shape[1:] != (6,):
        raise ValueError(f"{where}: stream must be (n, 6), got {arrays['stream'].shape}")
    episodes = []
    for i, doc in enumerate(docs):
        try:
            ep = LoopEpisode(
                seed=int(doc["seed"]),
                part=str(doc["part"]),
                scenario=dict(doc["scenario"]),
                stream=cols["stream"][i].astype(np.float32),
                t0=float(doc["t0"]),
                decision_index=cols["decision_index"][i].astype(np.int64),
                labels=cols["labels"][i].astype(str),
                truth=dict(doc["truth"]),
                robot=dict(doc["robot"]),
                randomisation=dict(doc["randomisation"]),
                events=dict(doc["events"]),
                actions=cols["actions"][i].astype(np.int8),
                load_share=cols["load_share"][i].astype(np.float32),
            )
            _check_episode(ep)
        except (KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{where}: episode {i}: {err}") from None
        episodes.append(ep)
    return LoopDataset(episodes, meta)


def _check_episode(ep: LoopEpisode) -> None:
    if ep.part not in PARTS:
        raise ValueError(f"part {ep.part!r}")
    if not np.array_equal(ep.decision_index, decision_indices(len(ep.stream))):
        raise ValueError("decision indices are not the streaming detector's instants")
    if len(ep.labels) != len(ep.decision_index) or not np.isin(ep.labels, _LABELS).all():
        raise ValueError("labels do not match the decisions")
    if len(ep.actions) != len(ep.load_share) or len(ep.stream) % max(len(ep.actions), 1):
        raise ValueError("actions, load shares and stream lengths disagree")
    ev = ep.events
    expected = label_decisions(
        ep.decision_index,
        t0=ep.t0,
        grasp_time=float(ev["t_grasp"]),
        release_time=float(ev["release_time"]),
        release_end_time=float(ev["release_end_time"]),
        collision_times=[float(c) for c in ev["collision_times"]],
    )
    if not np.array_equal(expected, ep.labels):
        raise ValueError("labels do not follow from the stored event times")
