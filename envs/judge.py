"""The one judge of a hand-over episode: ground-truth events and the outcome.

The env feeds :class:`EpisodeJudge` every control period's physics record (contact forces,
pad forces, sample times) and the arm's and the partner's state; the judge keeps the ground
truth (first contact, secure grasp, collisions, when the arm came to rest) and decides the
outcome. Nothing else in the project decides outcomes: the runner and the metrics read
``info["outcome"]`` and ``info["truth"]``, which come from here.

Outcomes (:data:`handover_gym.envs.spaces.OUTCOMES`):

- ``dropped``: the object is on the floor, or out of both hands and 10 cm below where a hand
  last held it;
- ``collision_handled``: after the first obstacle hit the robot commanded a stop or a retract
  within ``collision_deadline`` s, and the arm is retracting or has rested for
  :data:`REST_CONFIRM` s; ``collision_unhandled``: no such command by the deadline (an
  episode where the robot had released is decided by the fall or the partner instead);
- ``handed_over``: the robot released, the partner finished pulling and its grip holds;
- ``timeout``: the partner's grip was secure but the robot never let go (the partner gave up
  or left); ``kept``: no secure grasp ever happened and the robot kept the object until the
  partner left (or never came, :data:`IDLE_PATIENCE` s after its planned start).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.scenario import Scenario
from handover_gym.envs.spaces import PARTNER, event_time, obstacle_hits
from handover_gym.envs.truth import LoadTracker, ReactionTracker

FloatArray = NDArray[np.float64]

#: A contact force above this is a touch (N).
CONTACT_THRESHOLD = 0.5
#: How long the partner's grip must be able to hold the weight to count as secure (s).
SECURE_HOLD = 0.05
#: A robot that has not reacted this long after a collision has not handled it (s).
COLLISION_DEADLINE = 1.0
#: A stopped arm must rest this long for the collision to count as handled (s).
REST_CONFIRM = 0.2
#: The object has fallen when it is this far below where a hand last held it (m).
DROP_HEIGHT = 0.10
#: A partner that never starts its reach: the robot has kept the object this long after the
#: planned reach start (s).
IDLE_PATIENCE = 3.0
#: The robot has let go when both its pads press less than this on the object (N): the
#: criterion the KTH hand-over's giver is measured by (``docs/calibration.md``).
RELEASED_GRIP = 2.0
#: Over-holding counts the robot's grip while the partner carries at least this share.
CARRIED_SHARE = 0.9
#: A pull of the partner beyond its share of the weight above this counts as a tug (N): below
#: the largest such deviation the KTH interaction sensor reads before anybody touches
#: (1.26 N, :func:`~handover_gym.envs.calibration.measure_kth_tug`).
TUG_THRESHOLD = 1.0
#: Obstacles the judge watches, with the names of their contact pairs in the scene.
OBSTACLE_NAMES: tuple[str, ...] = ("table", "bottle", "box")


class ContactIndex(NamedTuple):
    """Rows of the scene's contact-force record the judge reads."""

    palm: int
    gripper_partner: int
    floor: int
    obstacles: tuple[tuple[int, int], ...]  # (object-obstacle, gripper-obstacle) per obstacle

    @classmethod
    def from_names(cls, names: tuple[str, ...]) -> ContactIndex:
        """Rows by the scene's contact-sensor names (``object_palm``, ``object_table``, ...)."""
        row = {name: i for i, name in enumerate(names)}
        return cls(
            palm=row["object_palm"],
            gripper_partner=row["gripper_partner"],
            floor=row["object_floor"],
            obstacles=tuple((row[f"object_{o}"], row[f"gripper_{o}"]) for o in OBSTACLE_NAMES),
        )


def pull_beyond_share(force: FloatArray, weight: float) -> FloatArray:
    """A partner's pull beyond its share of the weight (N), per sample: the norm of its force
    on the object (k, 3; world, N) less the upward part that carries the weight,
    ``|F - clip(F_z, 0, W) z|`` (the tug of war; the KTH figure is
    :func:`~handover_gym.envs.calibration.measure_kth_tug`).

    >>> pull_beyond_share(np.array([[3.0, 0.0, 2.0], [0.0, 0.0, 9.0]]), 5.0).tolist()
    [3.0, 4.0]
    """
    lift = np.clip(force[:, 2], 0.0, weight)
    return np.sqrt(force[:, 0] ** 2 + force[:, 1] ** 2 + (force[:, 2] - lift) ** 2)


class PeriodPhysics(NamedTuple):
    """What the judge reads of one control period (``k`` physics samples)."""

    times: FloatArray  # (k,) sample times, s
    contacts: FloatArray  # (n_contacts, k) contact-pair normal forces, N
    pads: FloatArray  # (k, 2) robot finger pad forces, N
    partner_pads: FloatArray  # (k, 2) partner finger pad forces, N
    object_height: float  # object's height at the period's end, m
    force_norm: FloatArray  # (k,) norm of the compensated wrist force the robot measures, N
    partner_lift: FloatArray  # (k,) upward force of the partner's hand on the object, N
    setpoints: FloatArray  # (k, 7) the arm's joint set-points, rad
    pinch: FloatArray  # (k, 3) the gripper's pinch point, world, m
    partner_force: FloatArray | None = None  # (k, 3) the partner's net force on the object, N


class EpisodeTruth(NamedTuple):
    """The one record of an episode's ground truth, as the judge knows it after a period.

    ``info["truth"]`` shows it (as a dict, with the partner's state beside it) and the
    benchmark runner copies it into the episode's result. Times are in s since reset and,
    like every quantity defined once an event happened, ``inf`` until then; the outcome is
    ``""`` while the episode runs.
    """

    first_contact_time: float  # the partner's hand or fingers first touch the object or gripper
    secure_grasp_time: float  # the partner's grip can hold the weight, for SECURE_HOLD s
    collision_times: tuple[float, ...]  # first hit of each object hit (partner's bump too)
    collision_objects: tuple[str, ...]  # what was hit ("table", "bottle", "box", "partner")
    peak_force: float  # N, max compensated force norm so far (0 before the first step)
    peak_force_after_collision: float  # N, the same from the first obstacle hit on
    load_share: float  # the partner's share of the weight at the period's last sample
    load_onset_time: float  # the share first reaches ONSET_SHARE (5 %)
    load_transfer_times: tuple[float, float, float]  # the share reaches 10 / 50 / 90 %
    human_release_time: float  # the share reaches the KTH giver's at its let-go (61.6 %)
    share_at_release: float  # the share when the robot was told to release
    release_end_time: float  # the robot's pads lose the object after the release
    release_complete_time: float  # both pads below RELEASED_GRIP for good (see the judge)
    regrips: int  # times the gripper closed again after a release
    over_holding: float  # N·s, the robot's grip while the partner carries CARRIED_SHARE
    tug_peak: float  # N, the partner's largest pull beyond its share while the robot grips
    tug_time: float  # s, how long that pull exceeded TUG_THRESHOLD
    arm_at_rest_time: float  # the arm at rest after an obstacle hit and a stop/retract
    travel_after_collision: float  # m, the pinch point's path from the hit to that rest
    object_weight: float  # N
    outcome: str  # one of OUTCOMES, "" while the episode runs


class ArmStatus(NamedTuple):
    """The robot's side during a period (its commands) and at its end (phase, rest)."""

    time: float  # s since reset
    phase: str  # one of PHASES
    at_rest: bool  # the trajectory generator is at rest
    released: bool
    stop_time: float | None
    retract_time: float | None
    regrips: int = 0  # times the gripper closed again after a release
    grip_command: float = math.inf  # the grip force commanded (N per pad; inf: not graded)


#: ``a.any()`` and ``a.max()``: the reductions those methods call, without their Python
#: wrappers (the same results, NaN included; pass ``axis=None`` for the whole array)
_any = np.logical_or.reduce
_max = np.maximum.reduce


def _max_above(row: FloatArray) -> bool:
    """``row.max() > CONTACT_THRESHOLD`` (a NaN in ``row`` makes it False, as there)."""
    if row.shape == (2,):  # two pads: plain floats are cheaper than a reduction
        a, b = row.tolist()
        return a == a and b == b and (a > CONTACT_THRESHOLD or b > CONTACT_THRESHOLD)
    return bool(row.max() > CONTACT_THRESHOLD)


class EpisodeJudge:
    """Ground truth and outcome of one episode.

    Parameters
    ----------
    scenario : Scenario
        The episode's scenario (behaviour, object weight, planned reach start).
    contacts : ContactIndex
        Rows of the contact record.
    start_height : float
        The object's height at reset (m).
    collision_deadline : float
        Time allowed to command a stop or retract after an obstacle hit (s).
    dt_physics : float
        The physics time step (s), for the arm's set-point speeds.
    """

    def __init__(
        self,
        scenario: Scenario,
        contacts: ContactIndex,
        start_height: float,
        collision_deadline: float = COLLISION_DEADLINE,
        dt_physics: float = 0.001,
    ) -> None:
        self.scenario = scenario
        self.rows = contacts
        self.collision_deadline = float(collision_deadline)
        self.first_contact: float | None = None
        self.secure_time: float | None = None
        self.collision_times: list[float] = []
        self.collision_objects: list[str] = []
        self.rest_since: float | None = None
        self.outcome: str | None = None
        self._secure_since: float | None = None
        self._supported_height = float(start_height)
        rows = sorted(i for pair in contacts.obstacles for i in pair)
        consecutive = rows == list(range(rows[0], rows[0] + len(rows)))
        # the obstacle rows as a slice when they are consecutive (a view, not a gather)
        self._obstacles: slice | NDArray[np.intp] = (
            slice(rows[0], rows[-1] + 1) if consecutive else np.array(rows)
        )
        self._hits: list[float] = []  # obstacle_hits of the collision lists, kept with them
        self._hits_of = 0  # the length of the collision lists _hits was taken from
        self._period: PeriodPhysics | None = None  # the period the last contact hits are of
        self._period_hits: NDArray[np.bool_] | None = None
        self.load = LoadTracker(scenario.weight)
        self.reaction = ReactionTracker(dt_physics)
        self.peak_force = 0.0
        self.peak_after_hit = math.inf
        self.share_at_release = math.inf
        self.release_end: float | None = None
        self.release_complete: float | None = None
        self._light_since: float | None = None  # a run of a let-go grip before the release
        self.over_holding = 0.0
        self.tug_peak = 0.0
        self.tug_time = 0.0
        self.regrips = 0
        self._dt = float(dt_physics)

    # ---------------------------------------------------------------- events
    def record(self, period: PeriodPhysics, arm: ArmStatus) -> None:
        """Update the ground truth from one period's samples: first contact, secure grasp,
        collisions, the peak forces, the load share, the release's end, the arm's reaction
        (``arm``: the robot's commands so far)."""
        self._record_events(period)
        times = period.times
        if arm.released and math.isinf(self.share_at_release):
            self.share_at_release = self.load.share  # the share when the release was commanded
        self.load.update(times, period.partner_lift)
        norms = period.force_norm
        self.peak_force = max(self.peak_force, float(_max(norms, axis=None)))
        hits = self._obstacle_hits()
        if hits:
            after = norms[times >= min(hits) - 1e-9]
            if after.size:
                peak = float(after.max())
                self.peak_after_hit = (
                    peak if math.isinf(self.peak_after_hit) else max(self.peak_after_hit, peak)
                )
        if not arm.released:
            self._track_light_grip(period, arm)
        elif self.release_complete is None and self._light_since is not None:
            self.release_complete = self._light_since  # the grip had let go before the command
        if arm.released and (self.release_end is None or self.release_complete is None):
            pad_max = period.pads.max(axis=1)
            if self.release_end is None:
                free = pad_max < CONTACT_THRESHOLD
                if free.any():
                    self.release_end = float(times[np.argmax(free)])
            if self.release_complete is None:
                let_go = pad_max < RELEASED_GRIP
                if let_go.any():
                    self.release_complete = float(times[np.argmax(let_go)])
        self.regrips = arm.regrips
        if period.partner_force is not None:
            self._track_tug(period)
        carried = period.partner_lift >= CARRIED_SHARE * self.load.weight
        if _any(carried, axis=None):
            self.over_holding += float(period.pads[carried].mean(axis=1).sum()) * self._dt
        reactions = [x for x in (arm.stop_time, arm.retract_time) if x is not None]
        self.reaction.update(
            times,
            period.setpoints,
            period.pinch,
            min(hits) if hits else None,
            min(reactions) if reactions else None,
        )

    def _track_light_grip(self, period: PeriodPhysics, arm: ArmStatus) -> None:
        """Before the release command: the start of the current run of samples where both
        pads press less than :data:`RELEASED_GRIP` while the robot commands less than that (a
        graded release that lowered the grip to a let-go hand's before opening), or None.

        The release completion is the start of the run the release command finds (a grip that
        let go by the KTH criterion, then opened), else the first sample below it after the
        command. A binary release commands its holding grip until the command, so its
        completion is the first such sample after it."""
        if (
            arm.grip_command >= RELEASED_GRIP
            or not _max(period.pads[-1], axis=None) < RELEASED_GRIP
        ):
            self._light_since = None
            return
        if self._light_since is not None:
            return
        firm = period.pads.max(axis=1) >= RELEASED_GRIP
        start = int(np.flatnonzero(firm)[-1]) + 1 if firm.any() else 0
        self._light_since = float(period.times[start])

    def _track_tug(self, period: PeriodPhysics) -> None:
        """The partner's pull beyond its share of the weight while the robot grips the object
        (a pad pressing :data:`RELEASED_GRIP` or more: the window of the KTH figure,
        ``measure_kth_tug``, from the taker's first touch to the giver's grip below 2 N): the
        norm of the partner's force on the object less the upward part that carries the
        weight, ``|F - clip(F_z, 0, W) z|``. A grip let go below 2 N (a graded release's
        light grip, the opening fingers dragging on the object the partner takes away) is
        not a tug of war; a regrip is one again."""
        force = period.partner_force
        assert force is not None
        if not _any(force[-1], axis=None) and not _any(force[0], axis=None):
            return  # the partner does not touch the object (its force is exactly zero)
        beyond = pull_beyond_share(force, self.load.weight)
        holding = _max(period.pads, axis=1) >= RELEASED_GRIP
        if not _any(holding, axis=None):
            return
        pull = beyond[holding]
        self.tug_peak = max(self.tug_peak, float(_max(pull, axis=None)))
        self.tug_time += float(np.count_nonzero(pull > TUG_THRESHOLD)) * self._dt

    def _record_events(self, period: PeriodPhysics) -> None:
        """First contact, secure grasp and collisions."""
        times, pads = period.times, period.partner_pads
        hits = period.contacts > CONTACT_THRESHOLD
        self._period, self._period_hits = period, hits  # decide reads the floor row
        rows = self.rows
        if self.first_contact is None:
            touch = (
                (pads.max(axis=1) > CONTACT_THRESHOLD)
                | hits[rows.palm]
                | hits[rows.gripper_partner]
            )
            if touch.any():
                self.first_contact = float(times[np.argmax(touch)])
                if self.scenario.behaviour == "bump":
                    self.collision_times.append(self.first_contact)
                    self.collision_objects.append(PARTNER)
        if self.secure_time is None:
            self._update_secure(times, pads)
        if _any(hits[self._obstacles], axis=None):
            self._update_collisions(times, hits)

    def _update_secure(self, times: FloatArray, pads: FloatArray) -> None:
        # Secure: the pads' friction grip could lift the object's weight, and keeps being able
        # to for SECURE_HOLD s (impacts of closing fingers do not count).
        # 2 μ F is monotonic in F: no sample's weaker pad holds if the strongest pad of the
        # period does not (unless a NaN is there, which the full check below handles)
        strongest = float(_max(pads, axis=None))
        if strongest == strongest and not self.scenario.grip_holds(strongest):
            self._secure_since = None
            return
        secure = self.scenario.grip_holds(pads.min(axis=1))
        if not secure.any():  # the loop below would end with the same state
            self._secure_since = None
            return
        for k, ok in enumerate(secure.tolist()):
            if not ok:
                self._secure_since = None
                continue
            if self._secure_since is None:
                self._secure_since = float(times[k])
            if times[k] - self._secure_since >= SECURE_HOLD - 1e-9:
                self.secure_time = self._secure_since
                return

    def _update_collisions(self, times: FloatArray, hits: NDArray[np.bool_]) -> None:
        for name, (obj, grip) in zip(OBSTACLE_NAMES, self.rows.obstacles, strict=True):
            if name in self.collision_objects:
                continue
            hit = hits[obj] | hits[grip]
            if hit.any():
                self.collision_times.append(float(times[np.argmax(hit)]))
                self.collision_objects.append(name)

    def _obstacle_hits(self) -> list[float]:
        """:func:`obstacle_hits` of the collision lists (taken again when they grow)."""
        if len(self.collision_times) != self._hits_of:
            self._hits = obstacle_hits(self.collision_times, self.collision_objects)
            self._hits_of = len(self.collision_times)
        return list(self._hits)

    @property
    def hit_obstacle(self) -> bool:
        """Whether the arm or the object hit an obstacle (the partner's bump is not one)."""
        return bool(self._obstacle_hits())

    def partner_holding(self, partner_pads: FloatArray) -> bool:
        """Whether the partner's grip at the period's last sample can hold the weight."""
        # np.minimum.reduce is what np.min calls, without its Python wrapper
        return bool(self.scenario.grip_holds(float(np.minimum.reduce(partner_pads[-1]))))

    # ---------------------------------------------------------------- outcome
    def decide(
        self, period: PeriodPhysics, arm: ArmStatus, partner_phase: str, partner_gave_up: bool
    ) -> str | None:
        """The outcome after this period, or None while the episode goes on (latched)."""
        if self.outcome is not None:
            return self.outcome
        if arm.phase == "stop" and arm.at_rest:
            if self.rest_since is None:
                self.rest_since = arm.time
        elif arm.phase != "stop":
            self.rest_since = None
        outcome = self._fall(period) or self._collision(arm)
        if outcome is None:
            outcome = self._exchange(period, arm, partner_phase, partner_gave_up)
        self.outcome = outcome
        return outcome

    def _fall(self, period: PeriodPhysics) -> str | None:
        height = period.object_height
        supported = _max_above(period.pads[-1]) or _max_above(period.partner_pads[-1])
        if supported:
            self._supported_height = height
        hits = self._period_hits if period is self._period else None
        if hits is None:
            hits = period.contacts > CONTACT_THRESHOLD
        on_floor = bool(_any(hits[self.rows.floor], axis=None))
        fallen = not supported and height < self._supported_height - DROP_HEIGHT
        return "dropped" if on_floor or fallen else None

    def _collision(self, arm: ArmStatus) -> str | None:
        hits = self._obstacle_hits()
        if not hits or arm.released:
            return None  # a released object is decided by the fall or the partner
        reacted = [x for x in (arm.stop_time, arm.retract_time) if x is not None]
        if reacted and min(reacted) <= hits[0] + self.collision_deadline:
            resting = self.rest_since is not None and arm.time - self.rest_since >= REST_CONFIRM
            return "collision_handled" if arm.phase == "retract" or resting else None
        if arm.time > hits[0] + self.collision_deadline:
            return "collision_unhandled"
        return None

    def _exchange(
        self, period: PeriodPhysics, arm: ArmStatus, partner_phase: str, partner_gave_up: bool
    ) -> str | None:
        secure = self.secure_time is not None
        if arm.released:
            done = partner_phase == "done" and self.partner_holding(period.partner_pads)
            return "handed_over" if done else None
        if partner_gave_up and secure:
            return "timeout"
        if partner_phase == "done":
            return "timeout" if secure else "kept"
        if partner_phase == "idle" and arm.time >= self.scenario.reach_start + IDLE_PATIENCE:
            return "kept"
        return None

    def outcome_at_time_limit(self) -> str:
        """The outcome of an episode cut by a time limit now: ``timeout`` after a secure grasp
        (the robot held on), else ``kept``."""
        return self.outcome or ("timeout" if self.secure_time is not None else "kept")

    def truth(self) -> EpisodeTruth:
        """The episode's ground truth so far (:class:`EpisodeTruth`)."""
        onset, t10, t50, t90 = self.load.times()
        return EpisodeTruth(
            first_contact_time=event_time(self.first_contact),
            secure_grasp_time=event_time(self.secure_time),
            collision_times=tuple(self.collision_times),
            collision_objects=tuple(self.collision_objects),
            peak_force=self.peak_force,
            peak_force_after_collision=self.peak_after_hit,
            load_share=self.load.share,
            load_onset_time=event_time(onset),
            load_transfer_times=(event_time(t10), event_time(t50), event_time(t90)),
            human_release_time=event_time(self.load.human_release_time()),
            share_at_release=self.share_at_release,
            release_end_time=event_time(self.release_end),
            release_complete_time=event_time(self.release_complete),
            regrips=self.regrips,
            over_holding=self.over_holding,
            tug_peak=self.tug_peak,
            tug_time=self.tug_time,
            arm_at_rest_time=event_time(self.reaction.rest_time),
            travel_after_collision=event_time(self.reaction.travel_after_hit()),
            object_weight=self.load.weight,
            outcome=self.outcome or "",
        )


__all__ = [
    "CARRIED_SHARE",
    "COLLISION_DEADLINE",
    "CONTACT_THRESHOLD",
    "PARTNER",
    "RELEASED_GRIP",
    "SECURE_HOLD",
    "TUG_THRESHOLD",
    "ArmStatus",
    "ContactIndex",
    "EpisodeJudge",
    "EpisodeTruth",
    "PeriodPhysics",
    "pull_beyond_share",
]
