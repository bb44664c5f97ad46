"""Loop datasets: HandOver-v1 episodes with every streaming decision labelled from the truth."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from handover_gym.detectors import DETECTOR_CLASSES, load_detector
from handover_gym.detectors import dataset as wds
from handover_gym.detectors import decision_labels as dlab
from handover_gym.detectors import recording as rec
from handover_gym.detectors import replay as rp
from handover_gym.envs.scenario import MAX_PEAK_GRIP, Scenario, draw_scenario
from handover_gym.envs.sensor import MINI45_RESOLUTION
from handover_gym.envs.spaces import Action
from handover_gym.evaluation import detector_data as dd
from handover_gym.evaluation import detector_loop as dl
from handover_gym.evaluation import loop_draws as draws
from handover_gym.evaluation.suites import BUILTIN_SUITES, load_suite

#: Short firm-grasp episodes (3.6 s: the grasp comes at ~2-3 s) keep the tests fast.
FIRM: dict[str, Any] = {
    "behaviours": ["firm_grasp"],
    "obstacles": ["none"],
    "max_episode_steps": 180,
}


@pytest.fixture(scope="module")
def firm() -> rec.LoopDataset:
    """Two training and one test firm-grasp episodes."""
    return dl.record_loop_dataset(2, 1, seed=5, progress=False, env_kwargs=FIRM)


def test_decision_instants_are_the_streaming_detectors() -> None:
    det = load_detector("wpt-rvm")
    rng = np.random.default_rng(0)
    times = []
    for k in range(0, 1300, 20):
        times += [t for t, _ in det.push(rng.normal(size=(20, 6)), 0.001 + k * 0.001, 0.001)]
    idx = dlab.decision_indices(1300)
    np.testing.assert_allclose(times, 0.001 + idx * 0.001, atol=1e-12)
    assert idx[0] == 1039 and np.all(np.diff(idx) == dlab.HOP)
    assert (dlab.WINDOW, dlab.HOP, dlab.SAMPLE_RATE_HZ) == (1024, 20, 1000.0)


def test_label_rules() -> None:
    t0 = 0.001
    idx = dlab.decision_indices(4000)
    t = t0 + idx / 1000.0

    def lab(**kw: object) -> np.ndarray:
        args: dict = {
            "grasp_time": math.inf,
            "release_time": math.inf,
            "release_end_time": math.inf,
            "collision_times": [],
        }
        args.update(kw)
        return dlab.label_decisions(idx, t0=t0, **args)

    assert set(lab()) == {"noise"}
    # collision: from the hit's sample for COLLISION_HOLD s (ten decisions)
    y = lab(collision_times=[1.5])
    hit = (t >= 1.5 - 1e-9) & (t < 1.5 + dlab.COLLISION_HOLD - 1e-9)
    assert hit.sum() == 10 and set(y[hit]) == {"collision"} and set(y[~hit]) == {"noise"}
    # grasp from t_grasp to the release command; ignored until the window clears the release
    y = lab(grasp_time=2.0, release_time=2.4, release_end_time=2.45, collision_times=[1.97])
    grasp = (t >= 2.0 - 1e-9) & (t <= 2.4 + 1e-9)
    ignored = (t > 2.4 + 1e-9) & (t - 1.023 <= 2.45 + 1e-9)
    assert set(y[grasp]) == {"grasp"} and set(y[ignored]) == {""}
    assert y[np.flatnonzero(grasp)[0] - 1] == "collision"  # grasp overrides the hit's hold
    assert set(y[t > 2.45 + 1.023 + 1e-9]) == {"noise"}
    # a grasp never released is a grasp for GRASP_HORIZON s, then ignored (the tug)
    y = lab(grasp_time=2.0)
    within = (t >= 2.0 - 1e-9) & (t <= 2.0 + dlab.GRASP_HORIZON + 1e-9)
    assert set(y[within]) == {"grasp"} and set(y[t > 2.0 + dlab.GRASP_HORIZON + 1e-9]) == {""}


def test_grasp_time_is_the_later_of_secure_and_share() -> None:
    times = np.array([1.0, 1.02, 1.04, 1.06])
    shares = np.array([0.0, 0.1, dlab.GRASP_SHARE, 0.5])
    assert dlab.grasp_time(0.9, times, shares) == 1.04
    assert dlab.grasp_time(1.05, times, shares) == 1.05
    assert dlab.grasp_time(math.inf, times, shares) == math.inf
    assert dlab.grasp_time(0.9, times, shares * 0) == math.inf


def _info(t: float, share: float = 0.0, hits: list[float] | None = None) -> dict:
    return {"time": t, "truth": {"load_share": share, "collision_times": hits or []}}


def test_recording_robot_stops_retracts_and_releases() -> None:
    seeds = range(60)
    robots = [draws.RecordingRobot(np.random.default_rng([s, 1]), "firm_grasp") for s in seeds]
    releasing = sum(r.draws["release"] for r in robots)
    assert 0.5 < releasing / len(robots) < 0.9  # RELEASE_PROBABILITY = 0.7
    for r in robots[:10]:
        d = r.draws
        assert draws.RELEASE_SHARE[0] <= d["release_share"] <= draws.RELEASE_SHARE[1]
        assert draws.STOP_REACTION_S[0] <= d["stop_reaction_s"] <= draws.STOP_REACTION_S[1]
    rel = next(r for r in robots if r.draws["release"])
    level = rel.draws["release_share"]
    assert rel.act(_info(2.0, level - 0.01)) == Action.CONTINUE
    assert rel.act(_info(2.02, level)) == Action.RELEASE
    assert rel.act(_info(2.04, 1.0)) == Action.CONTINUE  # once
    # weak grasps are never released; a collision is stopped after the drawn reaction
    weak = draws.RecordingRobot(np.random.default_rng([3, 1]), "weak_grasp")
    assert not weak.draws["release"]
    retracting = next(r for r in robots if r.draws["retract"])
    d = retracting.draws
    stop_at = 1.5 + d["stop_reaction_s"]
    acts = [retracting.act(_info(t, 0.0, [1.5])) for t in np.arange(1.5, 3.5, 0.02)]
    first_stop = 1.5 + 0.02 * acts.index(Action.STOP)
    assert stop_at - 1e-9 <= first_stop < stop_at + 0.02
    first_retract = 1.5 + 0.02 * acts.index(Action.RETRACT)
    assert first_stop + d["retract_delay_s"] - 1e-9 <= first_retract
    assert first_retract < first_stop + d["retract_delay_s"] + 0.02
    assert acts.count(Action.STOP) == acts.count(Action.RETRACT) == 1
    # the same seed draws the same robot
    again = draws.RecordingRobot(np.random.default_rng([0, 1]), "firm_grasp")
    assert again.draws == robots[0].draws


def test_randomised_scenarios_stay_in_range_and_physical() -> None:
    env = gym.make(dl.LOOP_ENV_ID)
    dist = env.unwrapped.distribution  # type: ignore[attr-defined]
    env.close()
    for seed in range(40):
        nominal = draw_scenario(seed, dist)
        sc, d = draws.randomise_scenario(nominal, np.random.default_rng([seed, 2]))
        assert d["applied"] and Scenario.from_dict(sc.to_dict()) == sc
        f, f0 = sc.forces, nominal.forces
        assert f is not None and f0 is not None
        k = d["noise_std_factor"]
        assert 0.5 <= k <= 2.0 and math.isclose(sc.noise.force_std, k * nominal.noise.force_std)
        res = np.asarray(MINI45_RESOLUTION)
        assert np.all(np.abs(sc.noise.bias) <= res * np.r_[[2.0] * 3, [4.0] * 3] + 1e-12)
        assert np.all(np.abs(sc.noise.bias[:3]) <= 0.5)
        for name, key, lo, hi in (
            ("grip_rise_s", "grip_rise_factor", *draws.TIMING_FACTOR),
            ("contact_to_grip_s", "contact_to_grip_factor", *draws.TIMING_FACTOR),
            ("load_t50_s", "load_time_factor", *draws.TIMING_FACTOR),
            ("peak_grip_ratio", "peak_grip_factor", *draws.GRIP_FORCE_FACTOR),
        ):
            assert lo <= d[key] <= hi
            assert math.isclose(getattr(f, name), d[key] * getattr(f0, name))
        if sc.behaviour != "weak_grasp":
            expected = min(f.peak_grip_ratio * sc.weight, MAX_PEAK_GRIP)
            assert math.isclose(sc.grasp_force, expected)
        assert math.isclose(sc.pull_delay, f.contact_to_grip_s + f.load_end_s + f.pull_delay_s)
        assert sc.noise.seed == nominal.noise.seed and sc.behaviour == nominal.behaviour


def test_randomisation_redraws_refused_combinations() -> None:
    """A firm grasp whose grip barely holds: a weaker draw is refused and drawn again."""
    env = gym.make(dl.LOOP_ENV_ID, behaviours=["firm_grasp"])
    nominal = draw_scenario(1, env.unwrapped.distribution)  # type: ignore[attr-defined]
    env.close()
    assert nominal.forces is not None
    ratio = 0.51  # peak grip per pad / weight: 2 x 0.51 >= 1 holds, 0.8 x that does not
    forces = dataclasses.replace(nominal.forces, peak_grip_ratio=ratio)
    tight = dataclasses.replace(nominal, forces=forces, grasp_force=ratio * nominal.weight)
    redraws = []
    for seed in range(20):
        sc, d = draws.randomise_scenario(tight, np.random.default_rng(seed))
        assert sc.grip_holds(sc.grasp_force)
        if d["applied"]:
            assert d["peak_grip_factor"] * ratio * 2 >= 1.0
        redraws.append(d["redraws"])
    assert max(redraws) > 0


def test_seeds_are_disjoint_from_the_suites() -> None:
    assert dl.TRAIN_SEEDS.step == dl.TEST_SEEDS.step == 1
    assert dl.TRAIN_SEEDS.stop <= dl.TEST_SEEDS.start  # disjoint ranges
    for name in BUILTIN_SUITES:
        for ep in load_suite(name).episodes:
            assert ep.seed not in dl.TRAIN_SEEDS and ep.seed not in dl.TEST_SEEDS, name


def test_recorded_episodes(firm: rec.LoopDataset) -> None:
    ds = firm
    assert ds.meta["protocol"] == "loop" and ds.meta["env_id"] == dl.LOOP_ENV_ID
    assert ds.meta["n_episodes"] == {"train": 2, "test": 1}
    parts = {p: {ep.seed for ep in ds.episodes if ep.part == p} for p in rec.PARTS}
    assert all(s in dl.TRAIN_SEEDS for s in parts["train"])
    assert all(s in dl.TEST_SEEDS for s in parts["test"])
    counts = {p: {c: 0 for c in (*DETECTOR_CLASSES, "ignored")} for p in rec.PARTS}
    for ep in ds.episodes:
        assert ep.stream.dtype == np.float32 and ep.stream.shape == (20 * len(ep.actions), 6)
        assert math.isclose(ep.t0, 0.001)
        np.testing.assert_array_equal(ep.decision_index, dlab.decision_indices(len(ep.stream)))
        assert ep.scenario["behaviour"] == "firm_grasp" and ep.randomisation["applied"]
        assert ep.robot["release"] == math.isfinite(ep.events["release_time"])
        for c in counts[ep.part]:
            counts[ep.part][c] += int(np.sum(ep.labels == ("" if c == "ignored" else c)))
        if math.isfinite(ep.events["t_grasp"]):
            first = ep.decision_time[np.argmax(ep.labels == "grasp")]
            assert first >= ep.events["t_grasp"] - 1e-9
            assert first >= ep.truth["secure_grasp_time"] - 1e-9
            # the share had reached GRASP_SHARE by then (period-end shares)
            k = round((first - ep.t0) * 1000 + 1) // 20 - 1
            assert ep.load_share[k] >= dlab.GRASP_SHARE
    assert counts == ds.meta["counts"]
    assert sum(c["grasp"] for c in counts.values()) > 0


def test_randomise_false_plays_the_envs_own_draw() -> None:
    kw: dict[str, Any] = {"behaviours": ["none"], "max_episode_steps": 60}
    ds = dl.record_loop_dataset(1, 0, seed=1, randomise=False, progress=False, env_kwargs=kw)
    ep = ds.episodes[0]
    env = gym.make(dl.LOOP_ENV_ID, **kw)
    _, info = env.reset(seed=ep.seed)
    env.close()
    assert ep.scenario == info["scenario"] and ep.randomisation == {}
    assert set(ep.labels) == {"noise"} and len(ep.labels) == (1200 - 1040) // 20 + 1


def test_windows_and_paired(firm: rec.LoopDataset, tmp_path: Path) -> None:
    w = firm.windows("train", None)
    n_labelled = sum(int(np.sum(ep.labels != "")) for ep in firm.episodes if ep.part == "train")
    assert w.windows.shape == (n_labelled, 1024, 6) and w.windows.dtype == np.float64
    assert set(w.split) == {"train"}
    k = len(w.labels) // 2
    ep = firm.episodes[w.arrays["episode"][k]]
    end = ep.decision_index[w.arrays["decision"][k]]
    np.testing.assert_array_equal(w.windows[k], ep.stream[end - 1023 : end + 1])
    assert w.labels[k] == ep.labels[w.arrays["decision"][k]] != ""
    n_grasp = int(np.sum(w.labels == "grasp"))
    b = firm.windows("train", n_grasp, rng=1, classes=("grasp", "noise"))
    assert sorted(b.labels.tolist()) == ["grasp"] * n_grasp + ["noise"] * n_grasp
    assert (
        len({(e, d) for e, d in zip(b.arrays["episode"], b.arrays["decision"], strict=True)})
        == 2 * n_grasp
    )
    with pytest.raises(ValueError, match="fewer than per_class"):
        firm.windows("train", n_grasp + 1, classes=("grasp",))
    with pytest.raises(ValueError, match="part must be"):
        firm.windows("validation")
    both = firm.paired(2, 1, rng=0, classes=("grasp", "noise"))
    assert both.split.tolist().count("train") == 4 and both.split.tolist().count("test") == 2
    parts = [firm.episodes[e].part for e in both.arrays["episode"]]
    assert parts == both.split.tolist()
    back = wds.load_dataset(wds.save_dataset(tmp_path / "windows", both))  # the paper's format
    np.testing.assert_array_equal(back.windows, both.windows)
    np.testing.assert_array_equal(back.arrays["decision"], both.arrays["decision"])


def test_save_load_round_trip_and_corrupt_files(firm: rec.LoopDataset, tmp_path: Path) -> None:
    path = rec.save_loop_dataset(tmp_path / "loop", firm)
    back = rec.load_loop_dataset(path)
    assert back.meta["counts"] == firm.meta["counts"]
    for a, b in zip(firm.episodes, back.episodes, strict=True):
        np.testing.assert_array_equal(a.stream, b.stream)
        np.testing.assert_array_equal(a.labels, b.labels)
        np.testing.assert_array_equal(a.actions, b.actions)
        assert (a.seed, a.part, a.t0, a.scenario, a.truth) == (
            b.seed,
            b.part,
            b.t0,
            b.scenario,
            b.truth,
        )
        assert (a.robot, a.randomisation, a.events) == (b.robot, b.randomisation, b.events)
    # streams concatenated, never pickled
    with np.load(path, allow_pickle=False) as z:
        assert z["stream"].shape == (sum(len(e.stream) for e in firm.episodes), 6)
    blob = path.read_bytes()
    path.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ValueError, match="does not match"):
        rec.load_loop_dataset(path)
    path.write_bytes(blob)
    meta_path = path.with_suffix(".json")
    doc = json.loads(meta_path.read_text())
    doc["episode_list"][0]["events"]["t_grasp"] = 0.5  # labels no longer follow
    meta_path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="labels do not follow"):
        rec.load_loop_dataset(path)
    with pytest.raises(ValueError, match="above the limit"):
        rec.load_loop_dataset(path, max_bytes=1000)
    with pytest.raises(ValueError, match="does not exist"):
        rec.load_loop_dataset(tmp_path / "missing")


def test_replay_equals_the_envs_own_detector(firm: rec.LoopDataset) -> None:
    """The env run with detector="wpt-rvm", the same scenario and the same actions decides at
    the same instants with the same probabilities as replay() on the recorded stream."""
    ep = firm.episodes[-1]
    env = gym.make(dl.LOOP_ENV_ID, detector="wpt-rvm", **FIRM)
    _, info = env.reset(seed=ep.seed, options={"scenario": Scenario.from_dict(ep.scenario)})
    times, probs, chunks, obs_probs = [], [], [], []
    for a in ep.actions:
        obs, _, terminated, truncated, info = env.step(int(a))
        chunks.append(info["ft"])
        times += info["detector"]["times"]
        probs += info["detector"]["probabilities"]
        if info["detector"]["times"]:
            obs_probs.append(obs[26:29])
    env.close()
    assert terminated or truncated
    np.testing.assert_array_equal(np.concatenate(chunks).astype(np.float32), ep.stream)
    np.testing.assert_allclose(times, ep.decision_time, atol=1e-9)
    r = rp.replay(firm, load_detector("wpt-rvm"), part="test")
    keep = ep.labels != ""
    assert len(r.y_true) == int(keep.sum()) and set(r.episode) == {len(firm.episodes) - 1}
    np.testing.assert_array_equal(r.y_true, ep.labels[keep])
    np.testing.assert_allclose(r.time, np.asarray(times)[keep], atol=1e-12)
    # the stream is stored as float32: probabilities agree to float32 rounding
    np.testing.assert_allclose(r.proba, np.asarray(probs)[keep], atol=1e-5)
    np.testing.assert_allclose(np.asarray(obs_probs)[keep], r.proba, atol=1e-5)
    assert np.mean(r.y_pred == np.asarray(DETECTOR_CLASSES)[np.argmax(probs, 1)][keep]) == 1.0


def test_make_dataset_protocol_loop_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "loop"
    argv = ["--protocol", "loop", "--train-episodes", "1", "--test-episodes", "1", "--seed", "3"]
    assert dd.main([*argv, "--out", str(out), "--no-randomise"]) == 0
    text = capsys.readouterr().out
    assert "1 train + 1 test episodes" in text and "grasp" in text and "ignored" in text
    ds = rec.load_loop_dataset(out)
    assert ds.meta["randomise"] is False and len(ds.episodes) == 2
    for bad in (["--train-episodes", "0", "--test-episodes", "0"], ["--source", "synthetic"]):
        with pytest.raises(SystemExit) as exc:
            dd.main(["--protocol", "loop", *bad, "--out", str(out)])
        assert exc.value.code == 2
    with pytest.raises(ValueError, match="n_train_episodes=-1"):
        dl.record_loop_dataset(-1, 1, progress=False)
    with pytest.raises(ValueError, match="detector"):
        dl.record_loop_dataset(1, 0, progress=False, env_kwargs={"detector": "wpt-rvm"})


def test_train_detector_refuses_recordings_of_other_env_code(
    firm: rec.LoopDataset, tmp_path: Path
) -> None:
    from handover_gym.evaluation.detector_train import train_loop_model

    dl.check_env_digest(firm, "fresh")  # recorded by this code: accepted
    for meta in ({"env_code_digest": "0" * 64}, {}):
        with pytest.raises(ValueError, match="env code"):
            dl.check_env_digest(rec.LoopDataset([], meta), "ds")
    stale = rec.LoopDataset(firm.episodes, {**firm.meta, "env_code_digest": "0" * 64})
    path = rec.save_loop_dataset(tmp_path / "stale", stale)
    with pytest.raises(ValueError, match="recorded by env code 0000"):
        train_loop_model(loop_dataset=str(path), progress=False)
