"""The detector on the one real hand-over: the KTH recording replayed as HandOver-v1's wrist."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from handover_gym.envs.calibration import KTH_BATON_MASS_KG, load_kth, measure_kth
from handover_gym.envs.scenario import SensorNoise
from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS, observation_space, saturation_bounds
from handover_gym.evaluation import kth_replay as kr
from handover_gym.policies.scripted import DetectorTriggerPolicy

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def replays() -> list[kr.KthReplay]:
    """The bundled wpt-rvm with the default detector-trigger policy, three noise seeds."""
    return [kr.replay_kth(seed=seed) for seed in SEEDS]


@pytest.fixture(scope="module")
def firm_grasp() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A HandOver-v1 firm grasp (no detector, the robot keeps holding): the wrist frame's
    axes and the pinch site (sensor frame) at half transfer, the compensated force before the
    first contact and at half transfer."""
    env = gym.make(
        "handover_gym/HandOver-v1",
        behaviours=("firm_grasp",),
        obstacles=("none",),
        detector=None,
    )
    scene = env.unwrapped.scene  # type: ignore[attr-defined]
    env.reset(seed=960000)
    fts = []
    while True:
        _, _, term, trunc, info = env.step(0)
        fts.append(info["ft"])
        if info["truth"]["load_share"] > 0.5 or term or trunc:
            break
    assert not (term or trunc), "the partner never took half of the load"
    d = scene.data
    rot = d.site_xmat[scene.wrist_site].reshape(3, 3)
    pinch = rot.T @ (d.site_xpos[scene.pinch_site] - d.site_xpos[scene.wrist_site])
    ft = np.concatenate(fts)
    contact = int(info["truth"]["first_contact_time"] * 1000)
    before = ft[contact - 300 : contact - 100, :3].mean(axis=0)
    env.close()
    return rot, pinch, before, ft[-20:, :3].mean(axis=0)


def test_the_mapping_reads_the_scenes_wrist(firm_grasp: tuple[np.ndarray, ...]) -> None:
    rot, pinch, before, during = firm_grasp
    up_in_sensor = rot[2]  # world up in the sensor frame
    assert up_in_sensor @ -np.asarray(kr.WRIST_TRANSFER_AXIS) > 0.999
    change = during - before  # the partner's lift, as the wrist reads it
    assert change @ np.asarray(kr.WRIST_TRANSFER_AXIS) > 0.95 * np.linalg.norm(change)
    np.testing.assert_allclose(pinch, kr.PINCH_OFFSET_M, atol=0.005)


def test_wrist_stream_follows_the_recordings_share() -> None:
    rec = load_kth()
    w = kr.kth_wrist(rec, seed=0)
    assert w.t.shape == (round(rec.t.shape[0] * 1000 / 120),) and w.wrench.shape == (w.t.size, 6)
    np.testing.assert_allclose(w.rotation @ w.rotation.T, np.eye(3), atol=1e-12)
    weight = KTH_BATON_MASS_KG * GRAVITY
    assert w.payload_weight == pytest.approx((GRIPPER_MASS + KTH_BATON_MASS_KG) * GRAVITY)
    # the robot's held load = payload - weight x share, to the sensor's noise and 1/4 N counts
    expected = w.payload_weight - weight * w.share
    gap = w.held_load - expected
    residual = gap[: gap.size // 20 * 20].reshape(-1, 20).mean(axis=1)  # period means
    assert np.abs(residual).max() < 0.35
    # the force moves along the wrist's transfer axis by weight x share, the torque by its lever
    along = w.contact[:, :3] @ np.asarray(kr.WRIST_TRANSFER_AXIS)
    # (polyphase resampling against the share's linear interpolation: 0.4 N in the fastest rise)
    np.testing.assert_allclose(along, weight * w.share, atol=0.5)
    lever = np.cross(kr.PINCH_OFFSET_M, w.contact[:, :3])
    assert np.abs(w.contact[:, 3:] - lever).max() < 0.3  # the interaction torque is small
    late = kr.kth_wrist(rec, seed=0, start_s=2.0)
    assert np.all(late.contact[late.t < 2.0] == 0.0)
    np.testing.assert_allclose(late.contact[late.t > 2.5], w.contact[w.t > 2.5], atol=1e-3)


def test_noise_is_seeded() -> None:
    a, b, c = (kr.kth_wrist(seed=s).raw for s in (3, 3, 4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    quiet = kr.kth_wrist(noise=SensorNoise(force_std=0.0, torque_std=0.0, seed=3))
    error = np.abs(quiet.wrench - quiet.contact)[:, :3]  # the 150 Hz filter and 1/4 N counts
    assert error.mean() < 0.1 and error.max() < 0.6


def test_the_detector_releases_in_the_human_window(replays: list[kr.KthReplay]) -> None:
    m = measure_kth()
    for replay in replays:
        ok, reasons = kr.check_replay(replay)
        assert ok, reasons
        first = replay.first_action
        assert first is not None and first[0] >= m.taker_contact_s
        release = replay.release_time
        assert release is not None
        assert m.taker_onset_s <= release <= m.giver_offset_s + kr.RELEASE_LATE_S
        assert replay.probabilities.shape == (replay.times.size, 3)


def test_no_grasp_call_while_nobody_touches(replays: list[kr.KthReplay]) -> None:
    for replay in replays:
        before = replay.times < replay.first_touch_s
        assert replay.probabilities[before, 1].max() < 0.6  # the policy's grasp threshold


def test_the_observation_is_the_envs(replays: list[kr.KthReplay]) -> None:
    w = kr.kth_wrist(seed=0)
    space = observation_space()
    bounds = saturation_bounds()
    obs = kr._observation(
        w, slice(3600, 3620), 3.62, np.array([0.0, 1.0, 0.0]), "track", False, bounds
    )
    assert space.contains(obs)
    share = replays[0].share[np.isclose(replays[0].times, 3.62)]
    assert share.size == 1 and 0.6 < share[0] < 0.9


@pytest.mark.xfail(
    strict=True,
    reason="measured: without the pinch lever (the interaction torque alone, 0.1-0.2 N·m) the "
    "bundled wpt-rvm's grasp probability peaks at 0.39 (3.40 s, 29 % share) and is 0.0006 when "
    "the 75 % load-share gate opens: no release; it leans on the torque a wrist sees",
)
def test_without_the_lever_the_bundled_model_never_releases() -> None:
    replay = kr.replay_kth(seed=0, lever_m=(0.0, 0.0, 0.0))
    ok, reasons = kr.check_replay(replay)
    assert ok, reasons


def test_check_fails_early_late_and_missing_actions() -> None:
    base = {"times": np.zeros(1), "probabilities": np.zeros((1, 3)), "share": np.zeros(1)}
    instants = {"first_touch_s": 3.125, "grip_onset_s": 3.21, "giver_offset_s": 3.52}
    good = kr.KthReplay(**base, actions=[(3.5, "RELEASE")], **instants)
    assert kr.check_replay(good) == (True, [])
    early = kr.KthReplay(**base, actions=[(3.0, "STOP"), (3.5, "RELEASE")], **instants)
    assert not kr.check_replay(early)[0]
    late = kr.KthReplay(**base, actions=[(3.9, "RELEASE")], **instants)
    assert "outside" in kr.check_replay(late)[1][0]
    never = kr.KthReplay(**base, actions=[], **instants)
    assert kr.check_replay(never) == (False, ["never released"])


def test_bad_input_gets_a_clear_error() -> None:
    with pytest.raises(ValueError, match="predict"):
        kr.replay_kth(policy=object())
    with pytest.raises(ValueError, match="scale"):
        kr.kth_wrist(scale=-1.0)
    with pytest.raises(ValueError, match="lever_m"):
        kr.kth_wrist(lever_m=(0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="noise"):
        kr.kth_wrist(noise=0.1)
    with pytest.raises(ValueError, match="twist_deg"):
        kr.kth_wrist(twist_deg=math.inf)
    with pytest.raises(ValueError, match="detector"):
        kr.replay_kth(DetectorTriggerPolicy(), detector="no-such-model")


def test_transfer_rotation() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        r = kr.transfer_rotation(a, b)
        np.testing.assert_allclose(r @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
    flip = kr.transfer_rotation([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0])
    np.testing.assert_allclose(flip @ [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError):
        kr.transfer_rotation([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])


def test_mount_randomisation_moves_the_training_wrench_only() -> None:
    from handover_gym.evaluation import detector_loop as dl
    from handover_gym.evaluation import detector_train as dt

    firm = {"behaviours": ["firm_grasp"], "obstacles": ["none"], "max_episode_steps": 150}
    data = dl.record_loop_dataset(2, 1, seed=5, progress=False, env_kwargs=firm)
    mounted = dt.randomise_mount(data)
    assert mounted.meta["mount_randomisation"]["lever_m"] == list(dt.MOUNT_LEVER_M)
    again = dt.randomise_mount(data)
    for ep, new, same in zip(data.episodes, mounted.episodes, again.episodes, strict=True):
        np.testing.assert_array_equal(new.stream, same.stream)  # drawn from the seed
        if ep.part == "test":
            assert new is ep
            continue
        f, g = ep.stream[:, :3].astype(np.float64), new.stream[:, :3].astype(np.float64)
        # the turn is about x: the force along x and the force's size are kept
        np.testing.assert_allclose(g[:, 0], f[:, 0], atol=1e-4)
        np.testing.assert_allclose(np.linalg.norm(g, axis=1), np.linalg.norm(f, axis=1), atol=1e-4)
        assert not np.allclose(new.stream[:, 3:], ep.stream[:, 3:])
        np.testing.assert_array_equal(new.labels, ep.labels)
    for ep, new in zip(data.episodes, dt.randomise_mount(data, "lever").episodes, strict=True):
        np.testing.assert_array_equal(new.stream[:, :3], ep.stream[:, :3])  # no turn
    with pytest.raises(ValueError, match="mount randomisation"):
        dt.randomise_mount(data, "turn")
