"""The episode judge on hand-built periods: truth events, the collision deadline, the rest
rule, retract as handling, and every outcome."""

from __future__ import annotations

import math

import numpy as np
import pytest

from handover_gym.envs.handover_scene import CONTACT_NAMES
from handover_gym.envs.judge import (
    COLLISION_DEADLINE,
    REST_CONFIRM,
    SECURE_HOLD,
    ArmStatus,
    ContactIndex,
    EpisodeJudge,
    PeriodPhysics,
)
from handover_gym.envs.scenario import Scenario

ROWS = ContactIndex.from_names(CONTACT_NAMES)
DT = 0.001
K = 20
START_HEIGHT = 1.2


def period(
    step: int,
    *,
    partner_pad: float = 0.0,
    robot_pad: float = 20.0,
    contacts: dict[str, float] | None = None,
    height: float = START_HEIGHT,
    wrist_force: float = 0.0,
    lift: float = 0.0,
) -> PeriodPhysics:
    times = DT * np.arange(step * K + 1, (step + 1) * K + 1)
    c = np.zeros((len(CONTACT_NAMES), K))
    for name, force in (contacts or {}).items():
        c[CONTACT_NAMES.index(name)] = force
    return PeriodPhysics(
        times=times,
        contacts=c,
        pads=np.full((K, 2), robot_pad),
        partner_pads=np.full((K, 2), partner_pad),
        object_height=height,
        force_norm=np.full(K, wrist_force),
        partner_lift=np.full(K, lift),
        setpoints=np.zeros((K, 7)),
        pinch=np.zeros((K, 3)),
    )


def arm(step: int, **kw: object) -> ArmStatus:
    base = {
        "time": (step + 1) * K * DT,
        "phase": "hold",
        "at_rest": False,
        "released": False,
        "stop_time": None,
        "retract_time": None,
    }
    base.update(kw)
    return ArmStatus(**base)  # type: ignore[arg-type]


#: The arm holding the object, with no command yet (what record() reads of the robot).
HOLDING = ArmStatus(0.0, "hold", False, False, None, None)


def judge(**scenario: object) -> EpisodeJudge:
    return EpisodeJudge(Scenario(**scenario), ROWS, START_HEIGHT)  # type: ignore[arg-type]


def test_secure_needs_the_hold_time_and_enough_grip() -> None:
    j = judge()
    weight = Scenario().weight
    j.record(period(0, partner_pad=0.4 * weight), HOLDING)  # 2 mu F = 0.8 mg: cannot hold
    assert j.first_contact == pytest.approx(0.001) and j.secure_time is None
    j.record(period(1, partner_pad=0.6 * weight), HOLDING)  # holds from t = 0.021 s
    j.record(period(2, partner_pad=0.6 * weight), HOLDING)
    assert j.secure_time is None  # 0.04 s < SECURE_HOLD
    j.record(period(3, partner_pad=0.6 * weight), HOLDING)
    assert j.secure_time == pytest.approx(0.021)
    assert SECURE_HOLD == pytest.approx(0.05)


def test_bump_is_a_partner_collision_not_an_obstacle() -> None:
    j = judge(behaviour="bump")
    j.record(period(0, contacts={"object_palm": 30.0}), HOLDING)
    assert j.collision_objects == ["partner"]
    assert j.decide(period(0), arm(0), "approach", False) is None


def hit_then(statuses: list[ArmStatus]) -> list[str | None]:
    j = judge()
    j.record(period(0, contacts={"object_box": 50.0}), HOLDING)
    return [j.decide(period(k), a, "reach", False) for k, a in enumerate(statuses)]


def test_stop_in_time_then_rest_is_handled() -> None:
    rest_steps = round(REST_CONFIRM / (K * DT))
    statuses = [arm(0, phase="stop", stop_time=0.01)]
    statuses += [arm(k, phase="stop", stop_time=0.01, at_rest=True) for k in range(1, 20)]
    outcomes = hit_then(statuses)
    first = next(k for k, o in enumerate(outcomes) if o is not None)
    assert outcomes[first] == "collision_handled"
    # at rest from step 1; handled REST_CONFIRM later (within one period: float clock)
    assert 1 + rest_steps <= first <= 2 + rest_steps
    assert all(o is None for o in outcomes[:first])


def test_retract_in_time_is_handled_at_once() -> None:
    outcomes = hit_then([arm(0, phase="retract", retract_time=0.015)])
    assert outcomes == ["collision_handled"]


def test_no_reaction_by_the_deadline_is_unhandled() -> None:
    steps = round(COLLISION_DEADLINE / (K * DT)) + 2
    outcomes = hit_then([arm(k, phase="track") for k in range(steps)])
    assert outcomes[-1] == "collision_unhandled"
    assert all(o is None for o in outcomes[: steps - 2])


def test_a_late_stop_is_unhandled() -> None:
    late = 0.001 + COLLISION_DEADLINE + 0.1
    steps = round((late + 0.3) / (K * DT))
    statuses = [arm(k, phase="stop", stop_time=late, at_rest=True) for k in range(steps)]
    assert "collision_unhandled" in hit_then(statuses)


def test_fall_out_of_both_hands_is_a_drop() -> None:
    j = judge()
    j.record(period(0), HOLDING)
    assert j.decide(period(0), arm(0), "reach", False) is None
    low = period(1, robot_pad=0.0, height=START_HEIGHT - 0.11)
    j.record(low, HOLDING)
    assert j.decide(low, arm(1, released=True), "pull", False) == "dropped"


def test_release_and_partner_done_holding_is_a_hand_over() -> None:
    j = judge()
    weight = Scenario().weight
    p = period(0, partner_pad=weight, robot_pad=0.0)
    j.record(p, HOLDING)
    assert j.decide(p, arm(0, released=True), "pull", False) is None
    assert j.decide(p, arm(1, released=True), "done", False) == "handed_over"


@pytest.mark.parametrize(
    ("secure", "phase", "gave_up", "expected"),
    [
        (True, "withdraw", True, "timeout"),
        (True, "done", False, "timeout"),
        (False, "done", False, "kept"),
        (False, "withdraw", True, None),
    ],
)
def test_partner_leaving_decides(secure: bool, phase: str, gave_up: bool, expected: str) -> None:
    j = judge()
    if secure:
        j.secure_time = 0.5
    assert j.decide(period(0), arm(0), phase, gave_up) == expected


def test_no_partner_is_kept_after_the_idle_patience() -> None:
    j = judge(behaviour="none", reach_start=0.3)
    assert j.decide(period(0), arm(100), "idle", False) is None  # t = 2.02 s
    assert j.decide(period(0), arm(200), "idle", False) == "kept"  # t = 4.02 s


def test_outcome_is_latched_and_time_limit_verdicts() -> None:
    j = judge()
    assert j.outcome_at_time_limit() == "kept"
    j.secure_time = 1.0
    assert j.outcome_at_time_limit() == "timeout"
    floor = period(0, contacts={"object_floor": 5.0})
    j.record(floor, HOLDING)
    assert j.decide(floor, arm(0), "hold", False) == "dropped"
    assert j.decide(period(1), arm(1, phase="retract"), "done", False) == "dropped"
    assert j.outcome_at_time_limit() == "dropped"


def test_the_episode_record_holds_peaks_share_and_release_end() -> None:
    j = judge()
    weight = Scenario().weight
    j.record(period(0, wrist_force=12.0, lift=0.3 * weight), HOLDING)
    truth = j.truth()
    assert truth.peak_force == 12.0 and math.isinf(truth.peak_force_after_collision)
    assert truth.load_share == pytest.approx(0.3) and math.isinf(truth.share_at_release)
    assert truth.outcome == "" and math.isinf(truth.secure_grasp_time)
    j.record(period(1, contacts={"object_box": 50.0}, wrist_force=30.0, lift=0.6 * weight), HOLDING)
    released = HOLDING._replace(released=True)
    j.record(period(2, robot_pad=0.0, wrist_force=5.0, lift=weight), released)
    truth = j.truth()
    assert truth.peak_force == 30.0 and truth.peak_force_after_collision == 30.0
    assert truth.share_at_release == pytest.approx(0.6)  # the share when release was commanded
    assert truth.release_end_time == pytest.approx(2 * K * DT + DT)
    assert truth.collision_objects == ("box",) and j.hit_obstacle
