"""Per-episode results of a hand-over and the scores computed from them.

An :class:`EpisodeResult` is what the runner keeps of one episode (one JSON Lines record);
:func:`summarise` turns a list of them into the benchmark's scores:

- **success**: the episode ended with the outcome its scenario calls for
  (:func:`expected_outcome`): ``handed_over`` for a firm grasp, ``kept`` for a weak grasp, a
  bump, a miss or no partner, ``collision_handled`` when the arm hit an obstacle;
- **false-positive release**: the robot let go without a secure grasp (before it, or when there
  never was one): a premature release; the object may fall (outcome ``dropped``, counted by
  **dropped**) or stay in the partner's weak grip, on the palm or on an obstacle (``kept``);
- **dropped**: the object fell (outcome ``dropped``), of all episodes: the safety measure;
- **false negative**: a secure grasp came but the robot never let go (the episode times out);
- **release delay**: release time minus secure-grasp time (s), mean / median / 95th percentile;
- **reaction delay**: stop time minus first-collision time (s) and the peak contact force after
  the first collision (N).

Envs that report more ground truth (HandOver-v1: the load the partner carries, the release's
end, the arm at rest; see :class:`EpisodeResult`) add scores a wrist sensor can see:

- **release delay from first contact** (release time minus first-contact time) and **from the
  load-transfer onset** (release time minus the time the partner's share of the weight first
  passed 5 %), s, mean / median / 95th percentile;
- **share at release**: the partner's share of the object's weight at the release command
  (median) and the rate of releases below 50 % (:data:`HALF_SHARE`);
- **reaction to rest**: arm-at-rest time minus first obstacle-hit time (s), beside the command
  delay above, and the gripper's **travel after the hit** to rest (m);
- **sensor overload**: episodes in which the wrist sensor exceeded its rated range.

Results without these measurements (HandOver-v0) leave them ``None`` and score exactly as
before; a :class:`Summary` of such results has ``has_load_truth`` false and its
:meth:`Summary.to_dict` is the v0 one.

Every rate carries a 95 % Wilson score interval (:func:`wilson_interval`). Reference figures:
the LAAS robot reacted to a grasp with a mean delay of 0.37 s (below 0.5 s in all trials);
see :mod:`handover_gym.evaluation.report` for the human-to-human figure.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.stats import binomtest

from handover_gym.envs.spaces import HANDOVER_BEHAVIOURS, OUTCOMES, happened, obstacle_hits
from handover_gym.envs.spaces import expected_outcome as spaces_expected_outcome

#: Decimals kept for times (s) and probabilities in stored detector decisions.
_TIME_DECIMALS = 3
_PROB_DECIMALS = 3


#: Share of the object's weight on the partner below which a release counts as "early" in
#: the share-at-release score (a half: the partner carries less than the robot).
HALF_SHARE = 0.5


def optional_float(value: Any) -> float | None:
    """``value`` as a float, with ``None`` and NaN (an event that did not happen) as ``None``.

    The rule is the contract's :func:`~handover_gym.envs.spaces.happened`.

    >>> optional_float(float("nan")) is None, optional_float(None), optional_float(0.25)
    (True, None, 0.25)
    """
    number = None if value is None else float(value)
    return number if happened(number) else None


def optional_bool(value: Any) -> bool | None:
    """``value`` as a bool, ``None`` kept (the env did not report it)."""
    return None if value is None else bool(value)


#: Optional float fields of :class:`EpisodeResult` that every hand-over env reports
#: (``None``: did not happen).
_V0_OPTIONAL = (
    "first_contact_time",
    "secure_grasp_time",
    "release_time",
    "stop_time",
    "retract_time",
    "peak_force_after_collision",
)
#: Optional float fields reported by envs with load-transfer ground truth (HandOver-v1);
#: ``None`` when not reported or not happened, and left out of a record while ``None``.
LOAD_TRUTH_FIELDS: tuple[str, ...] = (
    "release_end_time",
    "load_onset_time",
    "load_t10",
    "load_t50",
    "load_t90",
    "share_at_release",
    "arm_at_rest_time",
    "travel_after_collision",
)


@dataclass(frozen=True)
class EpisodeResult:
    """What is kept of one scored hand-over episode.

    Times are seconds since ``reset``; ``None`` means the event never happened.

    Attributes
    ----------
    episode_index : int
        Position of the episode in its suite (the resume key of a run).
    seed : int
        Seed passed to ``env.reset``.
    scenario : dict
        ``Scenario.to_dict()`` of the episode (replays it exactly).
    outcome : str
        One of :data:`OUTCOMES`.
    behaviour : str
        Partner behaviour (``firm_grasp``, ``weak_grasp``, ``bump``, ``miss``, ``none``).
    speed : str or None
        Partner speed (``slow``, ``normal``, ``fast``).
    first_contact_time, secure_grasp_time : float or None
        Ground-truth event times (s).
    collision_times : tuple of float
        Ground-truth collision times (s): obstacle hits and a partner's bump.
    collision_objects : tuple of str
        What was hit, one name per entry of ``collision_times`` (``"partner"`` for a bump,
        else the obstacle: ``table``, ``bottle``, ``box``).
    release_time, stop_time, retract_time : float or None
        When the robot opened the gripper / braked the arm / started to retract (s).
    detector_times : tuple of float
        Times of the detector's decisions (s), rounded to 1 ms.
    detector_probabilities : tuple of tuple of float
        The decisions' class probabilities (collision, grasp, noise), rounded to 1e-3.
    peak_force : float
        Largest compensated wrist force norm over the episode (N).
    peak_force_after_collision : float or None
        Largest compensated wrist force norm from the first collision on (N).
    length : int
        Number of env steps.
    duration : float
        Simulated time of the episode (s).
    policy : str
        Label of the policy that ran it.
    total_reward : float
        Sum of the env's rewards.
    wall_time : float
        Wall-clock time the episode took (s), for throughput figures.
    release_end_time : float or None
        When the robot's pads lost contact with the object after the release (s).
    load_onset_time : float or None
        Load-transfer onset: first time the partner's share of the object's weight passed 5 %
        (s).
    load_t10, load_t50, load_t90 : float or None
        First times the partner's share passed 10 / 50 / 90 % (s).
    share_at_release : float or None
        The partner's share of the object's weight at the release command (0 before contact,
        about 1 when the partner carries it all).
    arm_at_rest_time : float or None
        First time the arm came to rest after the stop/retract (command or reflex) that
        followed an obstacle hit (s).
    travel_after_collision : float or None
        Distance travelled by the gripper's pinch point from the first obstacle hit to rest
        (m).
    sensor_overload : bool or None
        Whether a wrist-sensor channel exceeded its rated range in any control period
        (``None``: the env does not report overload).

    The last nine are reported by envs with load-transfer ground truth (HandOver-v1); they
    are ``None`` for HandOver-v0 results (whose stored records do not have them).
    """

    episode_index: int
    seed: int
    scenario: dict[str, Any]
    outcome: str
    behaviour: str
    speed: str | None = None
    first_contact_time: float | None = None
    secure_grasp_time: float | None = None
    collision_times: tuple[float, ...] = ()
    collision_objects: tuple[str, ...] = ()
    release_time: float | None = None
    stop_time: float | None = None
    retract_time: float | None = None
    detector_times: tuple[float, ...] = ()
    detector_probabilities: tuple[tuple[float, ...], ...] = ()
    peak_force: float = 0.0
    peak_force_after_collision: float | None = None
    length: int = 0
    duration: float = 0.0
    policy: str = ""
    total_reward: float = 0.0
    wall_time: float = 0.0
    release_end_time: float | None = None
    load_onset_time: float | None = None
    load_t10: float | None = None
    load_t50: float | None = None
    load_t90: float | None = None
    share_at_release: float | None = None
    arm_at_rest_time: float | None = None
    travel_after_collision: float | None = None
    sensor_overload: bool | None = None
    release_complete_time: float | None = None
    over_holding: float | None = None
    regrips: int | None = None
    load_t_human: float | None = None
    tug_peak: float | None = None
    tug_time: float | None = None

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome: {self.outcome!r} is not one of {OUTCOMES}")
        if len(self.detector_times) != len(self.detector_probabilities):
            raise ValueError(
                "detector_times and detector_probabilities differ in length "
                f"({len(self.detector_times)} != {len(self.detector_probabilities)})"
            )
        for name in (*_V0_OPTIONAL, *LOAD_TRUTH_FIELDS):
            value = getattr(self, name)
            if value is not None and math.isnan(value):
                raise ValueError(f"{name}: NaN is not stored; use None for 'did not happen'")

    # -- JSON round trip ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready dict (tuples become lists); :meth:`from_dict` inverts it.

        The load-transfer fields (:data:`LOAD_TRUTH_FIELDS`, ``sensor_overload``) are left
        out while they are ``None``, so a HandOver-v0 record is written as before.
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in _LOAD_TRUTH_KEYS:
                continue
            if isinstance(value, tuple):
                value = [list(v) if isinstance(v, tuple) else v for v in value]
            out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EpisodeResult:
        """Build a result from :meth:`to_dict` output; missing or unknown fields raise."""
        names = {f.name for f in dataclasses.fields(cls)}
        required = {
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        }
        extra = set(data) - names
        if extra:
            raise ValueError(f"EpisodeResult: unknown field(s) {sorted(extra)}")
        missing = required - set(data)
        if missing:
            raise ValueError(f"EpisodeResult: missing field(s) {sorted(missing)}")
        kwargs = dict(data)
        kwargs["collision_times"] = tuple(float(t) for t in data.get("collision_times", ()))
        kwargs["collision_objects"] = tuple(str(o) for o in data.get("collision_objects", ()))
        kwargs["detector_times"] = tuple(float(t) for t in data.get("detector_times", ()))
        kwargs["detector_probabilities"] = tuple(
            tuple(float(p) for p in row) for row in data.get("detector_probabilities", ())
        )
        for key in (*_V0_OPTIONAL, *LOAD_TRUTH_FIELDS, *GRIP_FIELDS):
            kwargs[key] = optional_float(data.get(key))
        kwargs["sensor_overload"] = optional_bool(data.get("sensor_overload"))
        regrips = data.get("regrips")
        if regrips is not None and (
            isinstance(regrips, bool) or not isinstance(regrips, int) or regrips < 0
        ):
            raise ValueError(f"EpisodeResult: regrips must be an int >= 0 or null, got {regrips!r}")
        kwargs["regrips"] = regrips
        kwargs["scenario"] = dict(data["scenario"])
        return cls(**kwargs)

    @classmethod
    def from_truth(cls, truth: Mapping[str, Any], **fields: Any) -> EpisodeResult:
        """The result of an episode from the env's episode record (``info["truth"]`` of its
        last step: :class:`~handover_gym.envs.judge.EpisodeTruth` and the partner's state)
        and the fields the record does not hold (the robot's commands, the run's own).

        The record is copied, not recomputed: the env reports ``inf`` for what has not
        happened and the result stores ``None`` (JSON has no infinity); forces are rounded
        to 0.1 mN, as every record is stored.
        """
        t10, t50, t90 = truth["load_transfer_times"]
        peak_after = optional_float(truth["peak_force_after_collision"])
        scenario = fields.get("scenario", {})
        return cls.from_dict(
            {
                "behaviour": str(truth["behaviour"]),
                "speed": scenario.get("speed"),
                "first_contact_time": truth["first_contact_time"],
                "secure_grasp_time": truth["secure_grasp_time"],
                "collision_times": truth["collision_times"],
                "collision_objects": truth["collision_objects"],
                "peak_force": round(float(truth["peak_force"]), 4),
                "peak_force_after_collision": None if peak_after is None else round(peak_after, 4),
                "release_end_time": truth["release_end_time"],
                "load_onset_time": truth["load_onset_time"],
                "load_t10": t10,
                "load_t50": t50,
                "load_t90": t90,
                "share_at_release": truth["share_at_release"],
                "arm_at_rest_time": truth["arm_at_rest_time"],
                "travel_after_collision": truth["travel_after_collision"],
                "release_complete_time": truth["release_complete_time"],
                "over_holding": round(float(truth["over_holding"]), 6),
                "regrips": int(truth["regrips"]),
                "load_t_human": truth["human_release_time"],
                "tug_peak": round(float(truth["tug_peak"]), 4),
                "tug_time": round(float(truth["tug_time"]), 6),
                **fields,
            }
        )

    # -- derived quantities ---------------------------------------------------------------
    @property
    def obstacle_collision_times(self) -> tuple[float, ...]:
        """Times of collisions with obstacles (a partner's bump is not one), s."""
        return tuple(obstacle_hits(self.collision_times, self.collision_objects))

    @property
    def collided(self) -> bool:
        """Whether the arm hit an obstacle (the env then scores the reaction)."""
        return bool(self.obstacle_collision_times) or self.outcome.startswith("collision_")

    @property
    def success(self) -> bool:
        """Whether the outcome is the one the scenario calls for (:func:`expected_outcome`)."""
        return self.outcome == expected_outcome(self)

    @property
    def false_positive_release(self) -> bool:
        """Released without a secure grasp (before it, or with none at all)."""
        if self.release_time is None:
            return False
        return self.secure_grasp_time is None or self.release_time < self.secure_grasp_time

    @property
    def false_negative(self) -> bool:
        """A secure grasp came and the robot never let go."""
        return self.secure_grasp_time is not None and self.release_time is None

    @property
    def spurious_stop(self) -> bool:
        """Stopped or retracted the arm before anything touched it (no contact, no obstacle).

        A policy that freezes at the start keeps the object and never meets the obstacle, so
        it "succeeds" whenever keeping is right; this flag exposes it.
        """
        own = [t for t in (self.stop_time, self.retract_time) if t is not None]
        if self.release_time is not None:  # the env retracts by itself after a release
            own = [t for t in own if t < self.release_time]
        if not own:
            return False
        events = [
            t for t in (self.first_contact_time, *self.obstacle_collision_times) if t is not None
        ]
        return not events or min(own) < min(events)

    @property
    def release_delay(self) -> float | None:
        """Release time minus secure-grasp time (s), if the release came after the grasp."""
        if self.release_time is None or self.secure_grasp_time is None:
            return None
        delay = self.release_time - self.secure_grasp_time
        return delay if delay >= 0.0 else None

    @property
    def has_load_truth(self) -> bool:
        """Whether the env reported load-transfer ground truth (HandOver-v1 and later)."""
        return any(getattr(self, name) is not None for name in _LOAD_TRUTH_KEYS)

    @property
    def release_complete_from_contact(self) -> float | None:
        """Release completion (both robot pads below 2 N, the KTH giver's criterion) minus
        first contact (s), if it came at or after it."""
        return _delay(self.release_complete_time, self.first_contact_time)

    @property
    def release_complete_from_human(self) -> float | None:
        """Release completion minus the moment the partner's share reached the KTH giver's
        at its let-go (61.6 %, ``load_t_human``), s: signed (negative: the robot's grip let
        go before that share); None unless both happened."""
        if self.release_complete_time is None or self.load_t_human is None:
            return None
        return self.release_complete_time - self.load_t_human

    @property
    def release_delay_from_contact(self) -> float | None:
        """Release time minus first-contact time (s), if the release came at or after it."""
        return _delay(self.release_time, self.first_contact_time)

    @property
    def release_delay_from_onset(self) -> float | None:
        """Release time minus load-transfer onset time (s), if the release came at or after it."""
        return _delay(self.release_time, self.load_onset_time)

    @property
    def released_below_half_share(self) -> bool | None:
        """Released while the partner carried less than :data:`HALF_SHARE` of the weight.

        ``None`` without a release or without a measured share.
        """
        if self.release_time is None or self.share_at_release is None:
            return None
        return self.share_at_release < HALF_SHARE

    @property
    def first_obstacle_hit(self) -> float | None:
        """Time of the first obstacle collision (s), ``None`` without one."""
        hits = self.obstacle_collision_times
        return min(hits) if hits else None

    @property
    def rest_delay(self) -> float | None:
        """Arm-at-rest time minus first obstacle-hit time (s): the reaction that protects people."""
        return _delay(self.arm_at_rest_time, self.first_obstacle_hit)

    @property
    def reaction_time(self) -> float | None:
        """When the arm reacted: the first stop or retract (s), as the env scores it.

        A retract after a release is the env's own follow-up, not a reaction, and is ignored.
        """
        retract = self.retract_time
        if retract is not None and self.release_time is not None and retract >= self.release_time:
            retract = None
        times = [t for t in (self.stop_time, retract) if t is not None]
        return min(times) if times else None

    @property
    def reaction_delay(self) -> float | None:
        """Reaction (stop or retract) time minus first obstacle-collision time (s)."""
        hits = self.obstacle_collision_times
        reaction = self.reaction_time
        if not hits or reaction is None:
            return None
        delay = reaction - min(hits)
        return delay if delay >= 0.0 else None


#: Field names that are absent from a HandOver-v0 record.
#: The grip side of the episode record (written since the one episode record; left out of a
#: record while None, so older records read and write as they were).
GRIP_FIELDS: tuple[str, ...] = (
    "release_complete_time",
    "over_holding",
    "load_t_human",
    "tug_peak",
    "tug_time",
)
_LOAD_TRUTH_KEYS = frozenset({*LOAD_TRUTH_FIELDS, *GRIP_FIELDS, "sensor_overload", "regrips"})


def _delay(later: float | None, earlier: float | None) -> float | None:
    """``later - earlier`` (s) when both exist and the difference is not negative."""
    if later is None or earlier is None:
        return None
    delay = later - earlier
    return delay if delay >= 0.0 else None


def compact_decisions(
    times: Iterable[float], probabilities: Iterable[Sequence[float]]
) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
    """Round detector decisions for storage: times to 1 ms, probabilities to 1e-3.

    >>> compact_decisions([0.0200004], [[0.12345, 0.8, 0.07655]])
    ((0.02,), ((0.123, 0.8, 0.077),))
    """
    t = tuple(round(float(x), _TIME_DECIMALS) for x in times)
    p = tuple(tuple(round(float(v), _PROB_DECIMALS) for v in row) for row in probabilities)
    return t, p


def expected_outcome(result: EpisodeResult) -> str:
    """The outcome a perfect robot reaches in this episode
    (:func:`handover_gym.envs.spaces.expected_outcome`, the rule the env rewards with)."""
    return spaces_expected_outcome(result.behaviour, result.collided)


def clear_firm_grasps(results: Iterable[EpisodeResult]) -> list[EpisodeResult]:
    """The obstacle-free firm grasps: the episodes whose partner grasped firmly and whose arm
    hit no obstacle (whether or not one stood in the path). The one definition behind every
    "firm grasps handed over" figure."""
    return [r for r in results if r.behaviour in HANDOVER_BEHAVIOURS and not r.collided]


def clear_firm_handed_over(results: Iterable[EpisodeResult]) -> Rate:
    """The share of the obstacle-free firm grasps (:func:`clear_firm_grasps`) handed over."""
    return Rate.of(r.outcome == "handed_over" for r in clear_firm_grasps(results))


# -- statistics -----------------------------------------------------------------------------
def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion ``k / n``.

    SciPy's ``binomtest(k, n).proportion_ci(method="wilson")``; this wrapper only adds the
    uninformative interval for ``n == 0`` and argument checks.

    Parameters
    ----------
    k : int
        Number of successes, ``0 <= k <= n``.
    n : int
        Number of trials; ``n == 0`` gives the uninformative ``(0.0, 1.0)``.
    confidence : float
        Confidence level (0.95 for 95 %).

    Returns
    -------
    (low, high) : tuple of float
        Interval bounds in [0, 1].

    Examples
    --------
    >>> [round(x, 4) for x in wilson_interval(5, 10)]
    [0.2366, 0.7634]
    >>> [round(x, 4) for x in wilson_interval(0, 10)]
    [0.0, 0.2775]
    >>> [round(x, 4) for x in wilson_interval(81, 263)]
    [0.2553, 0.3662]
    """
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"wilson_interval: confidence must be in (0, 1), got {confidence!r}")
    if n == 0:
        return 0.0, 1.0
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


class Rate(NamedTuple):
    """A proportion ``k / n`` with its 95 % Wilson interval."""

    k: int
    n: int
    rate: float
    low: float
    high: float

    @classmethod
    def of(cls, flags: Iterable[bool]) -> Rate:
        """Rate of ``True`` in ``flags`` (``nan`` when empty)."""
        values = list(flags)
        k, n = sum(bool(v) for v in values), len(values)
        low, high = wilson_interval(k, n)
        return cls(k, n, k / n if n else math.nan, low, high)


class DelayStats(NamedTuple):
    """Mean, median, 95th percentile and maximum of delays (s); ``nan`` when empty."""

    n: int
    mean: float
    median: float
    p95: float
    max: float

    @classmethod
    def of(cls, delays: Iterable[float | None]) -> DelayStats:
        """Statistics of the non-``None`` delays."""
        values = np.asarray([d for d in delays if d is not None], dtype=float)
        if values.size == 0:
            return cls(0, math.nan, math.nan, math.nan, math.nan)
        return cls(
            int(values.size),
            float(values.mean()),
            float(np.median(values)),
            float(np.percentile(values, 95)),
            float(values.max()),
        )


#: :class:`Summary` fields computed from the load-transfer ground truth (HandOver-v1); a
#: summary of results without it leaves them out of :meth:`Summary.to_dict`.
LOAD_TRUTH_SCORES: tuple[str, ...] = (
    "release_delay_from_contact",
    "release_delay_from_onset",
    "share_at_release",
    "released_below_half_share",
    "rest_delay",
    "travel_after_collision",
    "sensor_overload",
    "release_complete_from_contact",
    "over_holding",
    "regripped",
    "release_complete_from_human",
    "tug_peak",
    "tug_time",
)
_EMPTY_STATS = DelayStats(0, math.nan, math.nan, math.nan, math.nan)
_EMPTY_RATE = Rate.of(())


@dataclass(frozen=True)
class Summary:
    """Scores of a set of episodes (:func:`summarise`).

    The fields of :data:`LOAD_TRUTH_SCORES` are empty (``n == 0``) and ``has_load_truth`` is
    false when no result carries load-transfer ground truth (HandOver-v0).
    """

    n: int
    success: Rate
    false_positive_release: Rate
    dropped: Rate
    false_negative: Rate
    timeout: Rate
    release_delay: DelayStats
    reaction_delay: DelayStats
    collision_stopped: Rate
    spurious_stop: Rate
    peak_force_after_collision: DelayStats
    outcomes: dict[str, int]
    has_load_truth: bool = False
    release_delay_from_contact: DelayStats = _EMPTY_STATS
    release_delay_from_onset: DelayStats = _EMPTY_STATS
    share_at_release: DelayStats = _EMPTY_STATS
    released_below_half_share: Rate = _EMPTY_RATE
    rest_delay: DelayStats = _EMPTY_STATS
    travel_after_collision: DelayStats = _EMPTY_STATS
    sensor_overload: Rate = _EMPTY_RATE
    release_complete_from_contact: DelayStats = _EMPTY_STATS
    over_holding: DelayStats = _EMPTY_STATS
    regripped: Rate = _EMPTY_RATE
    release_complete_from_human: DelayStats = _EMPTY_STATS
    tug_peak: DelayStats = _EMPTY_STATS
    tug_time: DelayStats = _EMPTY_STATS

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready nested dict (``nan`` becomes ``None``).

        Without load-transfer ground truth the :data:`LOAD_TRUTH_SCORES` and
        ``has_load_truth`` are left out: the dict of a HandOver-v0 run is the one it always
        was.
        """

        def clean(value: Any) -> Any:
            if isinstance(value, tuple) and hasattr(value, "_asdict"):
                return {k: clean(v) for k, v in value._asdict().items()}
            if isinstance(value, float) and math.isnan(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            return value

        skip = set() if self.has_load_truth else {*LOAD_TRUTH_SCORES, "has_load_truth"}
        return {
            f.name: clean(getattr(self, f.name))
            for f in dataclasses.fields(self)
            if f.name not in skip
        }


def _load_truth_scores(
    results: Sequence[EpisodeResult],
    grasped: Sequence[EpisodeResult],
    collided: Sequence[EpisodeResult],
) -> dict[str, Any]:
    """The :data:`LOAD_TRUTH_SCORES` of :func:`summarise` (its docstring says over what)."""
    return {
        "has_load_truth": True,
        "release_delay_from_contact": DelayStats.of(r.release_delay_from_contact for r in results),
        "release_delay_from_onset": DelayStats.of(r.release_delay_from_onset for r in results),
        "share_at_release": DelayStats.of(
            r.share_at_release for r in results if r.release_time is not None
        ),
        "released_below_half_share": Rate.of(
            flag for r in results if (flag := r.released_below_half_share) is not None
        ),
        "rest_delay": DelayStats.of(r.rest_delay for r in collided),
        "travel_after_collision": DelayStats.of(r.travel_after_collision for r in collided),
        "sensor_overload": Rate.of(
            r.sensor_overload for r in results if r.sensor_overload is not None
        ),
        "release_complete_from_contact": DelayStats.of(
            r.release_complete_from_contact for r in results
        ),
        "over_holding": DelayStats.of(
            r.over_holding for r in results if r.release_time is not None
        ),
        "regripped": Rate.of(r.regrips > 0 for r in results if r.regrips is not None),
        "release_complete_from_human": DelayStats.of(
            r.release_complete_from_human for r in results
        ),
        "tug_peak": DelayStats.of(r.tug_peak for r in grasped),
        "tug_time": DelayStats.of(r.tug_time for r in grasped),
    }


def summarise(results: Sequence[EpisodeResult]) -> Summary:
    """Score a set of episodes.

    Rates and their denominators:

    - ``success``, ``false_positive_release``, ``dropped``, ``timeout``, ``spurious_stop``: all
      episodes;
    - ``false_negative``: episodes with a secure grasp;
    - ``collision_stopped``: collision episodes in which the arm was stopped or retracted
      (before or after the first obstacle hit);
    - ``release_delay``: episodes released at or after the secure grasp;
    - ``reaction_delay`` and ``peak_force_after_collision``: episodes with an obstacle hit.

    With load-transfer ground truth (``has_load_truth``):

    - ``release_delay_from_contact`` / ``release_delay_from_onset``: episodes released at or
      after the first contact / the load-transfer onset (a release that drops the object is
      counted too: its outcome is scored by the rates above);
    - ``share_at_release`` (the partner's share, not a delay: mean / median / p95 / max) and
      ``released_below_half_share``: episodes with a release and a measured share;
    - ``rest_delay`` (arm at rest minus first obstacle hit, s) and ``travel_after_collision``
      (m): episodes with an obstacle hit in which the arm came to rest;
    - ``sensor_overload``: all episodes that report it;
    - ``release_complete_from_contact``: episodes whose release completed (both robot pads
      below 2 N) at or after the first contact; ``over_holding`` (N·s of the robot's grip
      while the partner carried 90 % of the weight): released episodes; ``regripped``:
      episodes that report regrips; ``release_complete_from_human`` (signed, s): episodes
      with a release completion and a partner share that reached 61.6 %; ``tug_peak`` (N)
      and ``tug_time`` (s), the partner's pull beyond its share of the weight while the robot
      held the object: episodes with a secure grasp.
    """
    grasped = [r for r in results if r.secure_grasp_time is not None]
    collided = [r for r in results if r.collided]
    outcomes = {o: sum(r.outcome == o for r in results) for o in OUTCOMES}
    extended = (
        _load_truth_scores(results, grasped, collided)
        if any(r.has_load_truth for r in results)
        else {}
    )
    return Summary(
        n=len(results),
        success=Rate.of(r.success for r in results),
        false_positive_release=Rate.of(r.false_positive_release for r in results),
        dropped=Rate.of(r.outcome == "dropped" for r in results),
        false_negative=Rate.of(r.false_negative for r in grasped),
        timeout=Rate.of(r.outcome == "timeout" for r in results),
        release_delay=DelayStats.of(r.release_delay for r in results),
        reaction_delay=DelayStats.of(r.reaction_delay for r in collided),
        collision_stopped=Rate.of(r.reaction_time is not None for r in collided),
        spurious_stop=Rate.of(r.spurious_stop for r in results),
        peak_force_after_collision=DelayStats.of(r.peak_force_after_collision for r in collided),
        outcomes=outcomes,
        **extended,
    )


def summarise_by(
    results: Sequence[EpisodeResult], key: str | Callable[[EpisodeResult], Any] = "behaviour"
) -> dict[Any, Summary]:
    """Score ``results`` grouped by an attribute name or a key function, in sorted key order."""
    getter: Callable[[EpisodeResult], Any] = (
        (lambda r: getattr(r, key)) if isinstance(key, str) else key
    )
    groups: dict[Any, list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault(getter(r), []).append(r)
    return {k: summarise(groups[k]) for k in sorted(groups, key=str)}
