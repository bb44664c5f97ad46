"""Detector data from HandOver-v0 and the detector commands (make-dataset, train-detector,
detector-report)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.envs
from handover_gym.detectors import dataset as ds
from handover_gym.detectors.model_io import load_detector
from handover_gym.envs.provenance import env_code_digest
from handover_gym.evaluation import detector_data as dd
from handover_gym.evaluation import detector_study, detector_train


def test_window_labels_are_the_envs_detector_classes() -> None:
    """The detectors package cannot import the env's contract; both lists must agree."""
    from handover_gym.detectors.spec import DETECTOR_CLASSES
    from handover_gym.envs import spaces

    assert ds.CLASSES == DETECTOR_CLASSES == tuple(spaces.DETECTOR_CLASSES)


def test_env_dataset_follows_the_protocol(tmp_path: Path) -> None:
    data = dd.make_env_dataset(2, 1, seed=3, progress=False)
    counts = data.meta["counts"]
    assert counts["train"] == {"collision": 2, "grasp": 2, "noise": 2}
    assert counts["test"] == {"collision": 1, "grasp": 1, "noise": 1}
    assert data.windows.shape == (9, 1024, 6) and np.all(np.isfinite(data.windows))
    assert data.meta["env_code_digest"] == env_code_digest()
    episodes = data.meta["episodes"]
    ep_ids, shifts = data.arrays["episode"], data.arrays["shift"]
    # train and test windows come from different episodes
    assert not set(ep_ids[data.split == "train"]) & set(ep_ids[data.split == "test"])
    # replaying a grasp episode from its stored seed gives the same window, ending GRASP_LAG
    # after the secure grasp
    i = int(np.flatnonzero(data.labels == "grasp")[0])
    info = episodes[ep_ids[i]]
    env = gym.make(dd.ENV_ID, behaviours=["firm_grasp"], obstacles=["none"])
    ep = dd.record_episode(env, info["seed"])
    env.close()
    assert ep.scenario == info["scenario"]
    t_grasp = ep.truth["secure_grasp_time"]
    np.testing.assert_array_equal(data.windows[i], dd.cut_window(ep, t_grasp + dd.GRASP_LAG, 1024))
    # shifted noise windows are at least 0.05 s off
    noise_shift = shifts[data.labels == "noise"]
    assert np.all(np.isnan(noise_shift) | (np.abs(noise_shift) >= 0.05 - 1e-12))
    assert np.all(shifts[data.labels != "noise"] == 0.0)
    path = ds.save_dataset(tmp_path / "env", data)
    back = ds.load_dataset(path)
    np.testing.assert_array_equal(back.arrays["episode"], ep_ids)
    assert json.loads(path.with_suffix(".json").read_text())["episodes"][0]["seed"] > 0


def test_env_code_digest_covers_the_envs_sources() -> None:
    root = Path(handover_gym.envs.__file__).parent
    assert (root / "assets").is_dir() and any(root.glob("assets/*.xml"))
    digest = env_code_digest()
    assert len(digest) == 64 and digest == env_code_digest()


def test_make_dataset_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--protocol", "paper", "--source", "synthetic", "--out", str(tmp_path / "s")]
    assert dd.main([*argv, "--train-per-class", "3", "--test-per-class", "1"]) == 0
    assert "12 windows" in capsys.readouterr().out
    assert ds.load_dataset(tmp_path / "s").windows.shape == (12, 1024, 6)
    for bad in ("-5", "0"):  # a negative or empty dataset is a usage error, not a file
        with pytest.raises(SystemExit) as exc:
            dd.main([*argv, "--train-per-class", bad])
        assert exc.value.code == 2
        assert "must be >= 1" in capsys.readouterr().err
    with pytest.raises(ValueError, match="n_train_per_class=-5"):
        dd.make_env_dataset(-5, 1, progress=False)


def test_train_detector_cli_is_reproducible(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["--protocol", "paper", "--source", "synthetic"]
    argv += ["--train-per-class", "12", "--test-per-class", "4"]
    assert detector_train.main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert detector_train.main([*argv, "--out", str(tmp_path / "b")]) == 0
    # the model is byte for byte the same; the card differs only in the measured times
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    docs = [json.loads((tmp_path / f"{k}.json").read_text()) for k in "ab"]
    for doc in docs:
        meta = doc["metadata"]
        assert meta["fit_seconds"] >= 0 and meta["training_seconds"] >= 0
        meta.pop("fit_seconds"), meta.pop("training_seconds")
    assert docs[0] == docs[1]
    meta = docs[0]["metadata"]
    assert meta["rebuild"] == (
        "handover-gym train-detector --protocol paper --source synthetic --seed 0"
    )
    assert meta["protocol"] == "paper" and len(meta["training_data_sha256"]) == 64
    load_detector(tmp_path / "a")
    capsys.readouterr()
    assert detector_train.main(["--protocol", "paper", "--dataset", str(tmp_path / "no")]) == 2
    assert "no.json" in capsys.readouterr().err


def test_detector_report_end_to_end(tmp_path: Path) -> None:
    data = ds.make_synthetic_dataset(12, 4, seed=2)
    path = ds.save_dataset(tmp_path / "d", data)
    out = tmp_path / "rep"
    assert detector_study.main(["--out", str(out), "--dataset", str(path), "--quick"]) == 0
    text = (out / "report.md").read_text()
    assert "15.42 %" in text and "97.92 %" in text  # the paper's figures beside ours
    for png in ("fig13_fisher.png", "fig14_subband_level.png", "confusion.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    res = json.loads((out / "results.json").read_text())["ours"]
    assert set(res["table1"]) == {"E", "S", "E+S"}
    assert res["table1"]["E+S"]["n_features"] == 77 and res["table1"]["E"]["n_features"] == 13
    assert sum(map(sum, res["confusion"]["matrix"])) == 12
    assert [s["level"] for s in res["subband_sweep"]] == [3, 4, 5, 6]
    assert res["table2"]["SVM"]["vectors"] > 0
    assert len(res["fisher"]["selected"]) == 13
