"""Decisions of the scripted policies on observations written through the contract's layout.

Every observation here is built with ``obs[OBS.<entry>] = ...`` (``handover_gym.envs.spaces``),
so a test fails if a policy reads an entry from the wrong place; :func:`test_reads_only_its_entries`
fills every entry a policy does not read with junk and checks its decisions do not move.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from handover_gym.envs.spaces import (
    DETECTOR_CLASSES,
    GRAVITY,
    GRIPPER_MASS,
    OBS,
    OBS_SIZE,
    Action,
)
from handover_gym.policies import POLICY_NAMES, make_policy, parse_policy_spec
from handover_gym.policies.scripted import (
    DetectorTriggerPolicy,
    FixedDelayPolicy,
    ForceThresholdPolicy,
    NeverReleasePolicy,
    OraclePolicy,
    ScriptedPolicy,
    partner_share,
)

C, R, S = Action.CONTINUE, Action.RELEASE, Action.STOP
GRASP = (0.1, 0.8, 0.1)
COLLISION = (0.9, 0.05, 0.05)
NOISE = (0.05, 0.05, 0.9)
DT = 0.02  # control period (s)


def make_obs(
    t: float = 0.0,
    probs: Sequence[float] = NOISE,
    force: float = 0.0,
    load: float = 10.0,
    payload: float = 10.0,
    released: float = 0.0,
    fill: np.ndarray | None = None,
) -> np.ndarray:
    """An observation with the entries the scripted policies read; ``fill`` for the rest."""
    o = np.zeros(OBS_SIZE, dtype=np.float32) if fill is None else fill.astype(np.float32)
    o[OBS.time] = t
    o[OBS.detector] = probs
    o[OBS.force_peak] = force
    o[OBS.held_load] = load
    o[OBS.payload_weight] = payload
    o[OBS.released] = released
    return o


def actions(policy: ScriptedPolicy, observations: Sequence[np.ndarray]) -> list[int]:
    return [int(policy.predict(o)[0]) for o in observations]


def test_contract_order_of_the_detector_classes() -> None:
    # the policy's labels are the contract's: a probability in the grasp slot is a grasp
    probs = np.zeros(len(DETECTOR_CLASSES))
    probs[DETECTOR_CLASSES.index("grasp")] = 1.0
    p = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    assert actions(p, [make_obs(0.0, probs)]) == [R]
    probs = np.roll(probs, 1)  # the same value in the next slot is no grasp
    q = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    assert actions(q, [make_obs(0.0, probs)]) != [R]


def test_detector_trigger_needs_consecutive_grasp_decisions() -> None:
    p = DetectorTriggerPolicy(threshold=0.6, consecutive=3, contact_force=None, load_share=None)
    assert actions(p, [make_obs(DT * i, GRASP) for i in range(3)]) == [C, C, R]
    # after the release: continue, whatever the detector says (the env brakes and retracts)
    assert actions(p, [make_obs(0.06, COLLISION), make_obs(0.08, GRASP)]) == [C, C]
    p.reset()
    # an interrupted streak starts again; a grasp below the threshold is noise
    seq = [GRASP, GRASP, (0.3, 0.4, 0.3), GRASP, GRASP]
    assert R not in actions(p, [make_obs(DT * i, s) for i, s in enumerate(seq)])


def test_detector_trigger_fires_on_the_winning_class_only() -> None:
    # both collision and grasp clear the threshold: the larger one (collision) fires
    p = DetectorTriggerPolicy(
        threshold=0.6, collision_threshold=0.6, consecutive=1, contact_force=None, load_share=None
    )
    assert actions(p, [make_obs(0.0, (0.7, 0.65, 0.0))]) == [S]
    # all-zero probabilities (no decision yet) are no decision at all
    q = DetectorTriggerPolicy(threshold=0.6, consecutive=1, contact_force=None, load_share=None)
    assert actions(q, [make_obs(DT * i, (0.0, 0.0, 0.0)) for i in range(5)]) == [C] * 5


def test_detector_trigger_stops_on_collision_and_holds_until_a_release() -> None:
    p = DetectorTriggerPolicy(consecutive=1, load_share=None)
    seq = [make_obs(0.0, COLLISION), make_obs(0.02, NOISE), make_obs(0.04, GRASP, force=5.0)]
    assert actions(p, seq) == [S, S, R]
    assert p.env_kwargs() == {"detector": "wpt-rvm"}
    q = DetectorTriggerPolicy(consecutive=1, stop_on_collision=False, load_share=None)
    assert actions(q, [make_obs(0.0, COLLISION)]) == [C]
    r = DetectorTriggerPolicy(collision_consecutive=2, load_share=None)
    assert actions(r, [make_obs(0.0, COLLISION), make_obs(0.02, COLLISION)]) == [C, S]


def test_latches_follow_the_executed_action_when_told() -> None:
    """A DAgger round executes the student's action: a teacher told so keeps labelling
    *release* (and drops a stop it was not obeyed in); untold, it latches its own label."""
    told = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    untold = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    labels_told, labels_untold = [], []
    for i in range(3):
        labels_told.append(int(told.predict(make_obs(DT * i, GRASP))[0]))
        told.executed(C)  # the student held on
        labels_untold.append(int(untold.predict(make_obs(DT * i, GRASP))[0]))
    assert labels_told == [R, R, R] and labels_untold == [R, C, C]
    told.executed(R)  # no predict since: nothing to follow
    assert int(told.predict(make_obs(0.1, GRASP))[0]) == R
    told.executed(np.array([0, 0]))  # a grip-commanding version's release: level 0
    assert int(told.predict(make_obs(0.12, GRASP))[0]) == C
    stop = DetectorTriggerPolicy(consecutive=1, load_share=None)
    assert int(stop.predict(make_obs(0.0, COLLISION))[0]) == S
    stop.executed(C)  # the gate or the student kept the arm going: no stop to hold
    assert int(stop.predict(make_obs(0.02, NOISE))[0]) == C
    assert int(stop.predict(make_obs(0.04, COLLISION))[0]) == S
    stop.executed(S)
    assert int(stop.predict(make_obs(0.06, NOISE))[0]) == S
    with pytest.raises(ValueError, match="executed action"):
        stop.executed(np.zeros(3))


def test_detector_trigger_contact_gate_latches_and_leaves_collisions_alone() -> None:
    p = DetectorTriggerPolicy(consecutive=1, contact_force=2.0, load_share=None)
    seq = [
        make_obs(0.0, GRASP, force=1.0),  # no contact yet: the grasp call is ignored
        make_obs(0.02, NOISE, force=2.5),  # contact seen
        make_obs(0.04, GRASP, force=0.0),  # the gate stays open once contact was seen
    ]
    assert actions(p, seq) == [C, C, R]
    q = DetectorTriggerPolicy(consecutive=1, contact_force=2.0, load_share=None)
    assert actions(q, [make_obs(0.0, COLLISION, force=0.5)]) == [S]


def test_partner_share_reads_the_wrist_against_the_estimated_object_weight() -> None:
    gripper = GRIPPER_MASS * GRAVITY
    obs = make_obs(load=gripper + 6.0, payload=gripper + 8.0)  # 2 N of an 8 N object taken
    assert partner_share(obs) == pytest.approx(0.25, abs=1e-5)
    assert partner_share(make_obs(load=gripper, payload=gripper + 8.0)) == pytest.approx(1.0)
    # after a release the payload is the gripper alone: there is no object to share
    assert np.isnan(partner_share(make_obs(load=gripper, payload=gripper)))


def test_detector_trigger_load_share_gate_holds_grasps_until_the_partner_carries_enough() -> None:
    gripper = GRIPPER_MASS * GRAVITY
    payload = gripper + 8.0

    def step(i: int, taken_n: float, probs: Sequence[float] = GRASP) -> np.ndarray:
        return make_obs(DT * i, probs, force=5.0, load=payload - taken_n, payload=payload)

    p = DetectorTriggerPolicy(consecutive=2, load_share=0.75)
    # grasp calls at 50 %, 70 %, 72 % of the weight taken: held; released once 75 % is passed
    seq = [step(0, 4.0), step(1, 5.6), step(2, 5.76), step(3, 6.0)]
    assert actions(p, seq) == [C, C, C, R]
    # the share passes before the streak is long enough: the streak decides
    q = DetectorTriggerPolicy(consecutive=3, load_share=0.75)
    assert actions(q, [step(0, 6.4), step(1, 6.4), step(2, 6.4)]) == [C, C, R]
    # the share falling back (a grip slipping) holds the release again
    s = DetectorTriggerPolicy(consecutive=1, load_share=0.75)
    assert actions(s, [step(0, 3.0), step(1, 5.0)]) == [C, C]
    # collisions are never gated; None trusts the detector alone
    r = DetectorTriggerPolicy(load_share=0.75)
    assert actions(r, [step(0, 0.0, COLLISION)]) == [S]
    n = DetectorTriggerPolicy(consecutive=1, load_share=None)
    assert actions(n, [step(0, 0.5)]) == [R]
    for bad in (0.0, 1.5, float("nan"), "x"):
        with pytest.raises(ValueError, match="load_share"):
            DetectorTriggerPolicy(load_share=bad)


def test_the_observations_released_flag_ends_every_decision() -> None:
    for policy in (DetectorTriggerPolicy(consecutive=1, contact_force=None), FixedDelayPolicy(0)):
        assert actions(policy, [make_obs(0.5, GRASP, force=10.0, released=1.0)]) == [C]


def test_force_threshold_on_load_drop_and_force_jump() -> None:
    p = ForceThresholdPolicy(load_fraction=0.7, consecutive=2, min_time=0.1)
    seq = [make_obs(0.5, load=9.0), make_obs(0.52, load=6.0), make_obs(0.54, load=6.0)]
    assert actions(p, seq) == [C, C, R]
    # start-up transients and an unknown payload never trigger
    q = ForceThresholdPolicy(load_fraction=0.7, consecutive=1, min_time=0.1)
    assert actions(q, [make_obs(0.05, load=0.0), make_obs(0.2, load=-5.0, payload=0.0)]) == [C, C]
    # the load fraction is relative to the believed payload
    assert actions(q, [make_obs(0.3, load=13.0, payload=20.0)]) == [R]
    f = ForceThresholdPolicy(force_change=5.0, consecutive=1)
    assert actions(f, [make_obs(0.5, force=4.0), make_obs(0.52, force=6.0)]) == [C, R]
    with pytest.raises(ValueError, match="load_fraction"):
        ForceThresholdPolicy(load_fraction=1.5)


def test_fixed_delay_counts_from_the_first_force_contact() -> None:
    p = FixedDelayPolicy(delay=0.1, contact_force=2.0)
    # float32 clock: 0.5 s arrives as 0.49999997; the tolerance keeps the release on time
    seq = [make_obs(0.3, force=1.0), make_obs(0.4, force=3.0), make_obs(0.48), make_obs(0.5)]
    assert actions(p, seq) == [C, C, C, R]
    q = FixedDelayPolicy(delay=0.0, contact_force=2.0)
    assert actions(q, [make_obs(0.3, force=1.9), make_obs(0.32, force=2.1)]) == [C, R]


def test_never_release_and_oracle() -> None:
    n = NeverReleasePolicy()
    assert (
        actions(n, [make_obs(DT * i, GRASP, force=50.0, load=0.0) for i in range(50)]) == [C] * 50
    )
    o = OraclePolicy()
    o.observe_info({"truth": {"secure_grasp_time": None, "collision_objects": []}})
    assert actions(o, [make_obs(0.5, GRASP)]) == [C]  # the oracle ignores the detector
    o.observe_info({"truth": {"secure_grasp_time": 0.5, "collision_objects": []}})
    assert actions(o, [make_obs(0.52)]) == [R]
    o.reset()
    o.observe_info({"truth": {"secure_grasp_time": None, "collision_objects": ["partner"]}})
    assert actions(o, [make_obs(0.1)]) == [C]  # touching the partner is no obstacle
    o.observe_info({"truth": {"secure_grasp_time": None, "collision_objects": ["table"]}})
    assert actions(o, [make_obs(0.12)]) == [S]


#: For each policy: a factory, the entries it reads, and a sequence that makes it act.
READS: dict[str, tuple[Callable[[], ScriptedPolicy], set[str], list[dict[str, Any]]]] = {
    "detector-trigger": (
        lambda: DetectorTriggerPolicy(consecutive=2),
        {"time", "released", "detector", "force_peak", "held_load", "payload_weight"},
        [{"probs": GRASP, "force": 4.0, "load": 9.0, "payload": 14.0}] * 2 + [{"probs": COLLISION}],
    ),
    "detector-trigger-ungated": (
        lambda: DetectorTriggerPolicy(consecutive=2, load_share=None),
        {"time", "released", "detector", "force_peak"},
        [{"probs": GRASP, "force": 4.0}] * 2 + [{"probs": COLLISION}],
    ),
    "detector-trigger-stop": (
        lambda: DetectorTriggerPolicy(load_share=None),
        {"time", "released", "detector", "force_peak"},
        [{"probs": COLLISION}] + [{"probs": GRASP, "force": 4.0}] * 4,
    ),
    "force-threshold": (
        lambda: ForceThresholdPolicy(consecutive=2),
        {"time", "released", "held_load", "payload_weight", "force_peak"},
        [{"load": 9.0}, {"load": 5.0}, {"load": 5.0}],
    ),
    "fixed-delay": (
        lambda: FixedDelayPolicy(delay=0.04),
        {"time", "released", "force_peak"},
        [{}, {"force": 4.0}, {}, {}],
    ),
}


@pytest.mark.parametrize("case", sorted(READS))
def test_reads_only_its_entries(case: str) -> None:
    factory, reads, steps = READS[case]
    rng = np.random.default_rng(0)
    clean = [make_obs(0.2 + DT * i, **kw) for i, kw in enumerate(steps)]
    expected = actions(factory(), clean)
    assert set(expected) != {C}, "the sequence must make the policy act"
    for _ in range(5):
        junk = []
        for o in clean:
            noisy = rng.uniform(-50, 50, OBS_SIZE).astype(np.float32)
            for name in reads:
                noisy[getattr(OBS, name)] = o[getattr(OBS, name)]
            junk.append(noisy)
        assert actions(factory(), junk) == expected


def test_batch_predict_and_episode_start() -> None:
    p = DetectorTriggerPolicy(consecutive=2, contact_force=None, load_share=None)
    batch = np.stack([make_obs(0.0, GRASP), make_obs(0.0)])
    a, state = p.predict(batch)
    assert a.shape == (2,) and state is None
    a, _ = p.predict(batch, episode_start=np.array([True, False]))
    assert list(a) == [C, C]  # entry 0 forgot its first decision
    a, _ = p.predict(batch)
    assert list(a) == [R, C]
    with pytest.raises(ValueError, match="shape"):
        p.predict(np.zeros(5))


def test_registry_and_spec_errors() -> None:
    assert set(POLICY_NAMES) >= {"detector-trigger", "oracle", "learned"}
    assert isinstance(make_policy("fixed-delay", delay=0.2), FixedDelayPolicy)
    with pytest.raises(ValueError, match=r"unknown policy 'magic'.*oracle"):
        make_policy("magic")
    with pytest.raises(ValueError, match="bogus"):
        make_policy("oracle", bogus=1)
    with pytest.raises(ValueError, match="key=value"):
        parse_policy_spec("oracle:zap")
    with pytest.raises(ValueError, match="threshold"):
        make_policy("detector-trigger", threshold=0.0)


def rollout(env: gym.Env, policy: Any, seed: int) -> tuple[str | None, list[int], dict[str, Any]]:
    """Play one episode the way the runner does: reset, observe_info (oracle), predict, step."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    observe = getattr(policy, "observe_info", None)
    taken: list[int] = []
    done = False
    while not done:
        if observe is not None:
            observe(info)
        action, _ = policy.predict(obs, deterministic=True)
        taken.append(int(action))
        obs, _, terminated, truncated, info = env.step(int(action))
        done = terminated or truncated
    return info["outcome"], taken, info


@pytest.mark.parametrize(
    ("factory", "behaviour", "outcome"),
    [
        (OraclePolicy, "firm_grasp", "handed_over"),
        (lambda: DetectorTriggerPolicy(detector="fake"), "firm_grasp", "handed_over"),
        (lambda: DetectorTriggerPolicy(detector="fake"), "weak_grasp", "kept"),
        (ForceThresholdPolicy, "firm_grasp", "handed_over"),
        (lambda: FixedDelayPolicy(delay=0.1), "weak_grasp", "dropped"),
        (NeverReleasePolicy, "firm_grasp", "timeout"),
    ],
)
def test_policies_close_the_loop_on_the_fake_env(
    factory: Callable[[], ScriptedPolicy], behaviour: str, outcome: str
) -> None:
    policy = factory()
    env = gym.make(
        "fake_handover:FakeHandOver-v0",
        behaviours=(behaviour,),
        detector=policy.env_kwargs()["detector"],
        disable_env_checker=True,
    )
    got, taken, info = rollout(env, policy, seed=3)
    assert got == outcome
    if outcome == "handed_over":
        secure = info["truth"]["secure_grasp_time"]
        assert secure is not None and 0 <= info["release_time"] - secure < 0.2
        assert taken.count(R) == 1


@pytest.mark.parametrize(
    ("name", "kwargs"),
    [
        ("detector-trigger", {"threshold": "abc"}),
        ("detector-trigger", {"threshold": float("nan")}),
        ("detector-trigger", {"consecutive": 2.5}),
        ("detector-trigger", {"collision_consecutive": True}),
        ("detector-trigger", {"contact_force": "3"}),
        ("detector-trigger", {"stop_on_collision": "no"}),
        ("detector-trigger", {"detector": ""}),
        ("force-threshold", {"load_fraction": None}),
        ("force-threshold", {"min_time": "0.1"}),
        ("force-threshold", {"force_change": float("inf")}),
        ("fixed-delay", {"delay": [0.5]}),
        ("fixed-delay", {"contact_force": None}),
        ("oracle", {"stop_on_collision": 2}),
    ],
)
def test_bad_arguments_name_the_argument(name: str, kwargs: dict[str, Any]) -> None:
    (argument,) = kwargs
    with pytest.raises(ValueError, match=argument):
        make_policy(name, **kwargs)


def test_detector_trigger_has_a_threshold_per_class() -> None:
    # the defaults: a grasp fires from 0.6, a collision only from 0.8
    p = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    assert (p.threshold, p.collision_threshold) == (0.6, 0.8)
    assert actions(p, [make_obs(0.0, (0.7, 0.3, 0.0))]) == [C]
    assert actions(p, [make_obs(0.02, (0.81, 0.19, 0.0))]) == [S]
    q = DetectorTriggerPolicy(consecutive=1, contact_force=None, load_share=None)
    assert actions(q, [make_obs(0.0, (0.3, 0.65, 0.05))]) == [R]
    r = DetectorTriggerPolicy(threshold=0.7, consecutive=1, contact_force=None, load_share=None)
    assert actions(r, [make_obs(0.0, (0.3, 0.65, 0.05))]) == [C]
    with pytest.raises(ValueError, match="collision_threshold"):
        DetectorTriggerPolicy(collision_threshold=1.5)
    assert DetectorTriggerPolicy().params()["collision_threshold"] == 0.8
