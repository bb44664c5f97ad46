"""Loop recordings in the window-dataset format: one writer and reader, the old format converted."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from handover_gym.detectors import dataset as wds
from handover_gym.detectors import recording as rec
from handover_gym.detectors.decision_labels import decision_indices, label_decisions
from handover_gym.detectors.fileio import write_npz_pair


def _episode(seed: int, part: str, n_steps: int = 150) -> rec.LoopEpisode:
    """A recorded episode without the env: noise, a grasp at 1.2 s released at 1.3 s."""
    rng = np.random.default_rng(seed)
    stream = rng.normal(size=(20 * n_steps, 6)).astype(np.float32)
    idx = decision_indices(len(stream))
    events = {
        "t_grasp": 1.2,
        "release_time": 1.3,
        "release_end_time": 1.32,
        "collision_times": [],
        "outcome": "handed_over",
    }
    labels = label_decisions(
        idx,
        t0=0.001,
        grasp_time=1.2,
        release_time=1.3,
        release_end_time=1.32,
        collision_times=[],
    )
    return rec.LoopEpisode(
        seed=seed,
        part=part,
        scenario={"behaviour": "firm_grasp"},
        stream=stream,
        t0=0.001,
        decision_index=idx,
        labels=labels,
        truth={"first_contact_time": 1.15, "secure_grasp_time": 1.1},
        robot={"release": True},
        randomisation={},
        events=events,
        actions=np.zeros(n_steps, np.int8),
        load_share=np.linspace(0, 1, n_steps).astype(np.float32),
    )


@pytest.fixture
def loop() -> rec.LoopDataset:
    episodes = [_episode(1, "train"), _episode(2, "train"), _episode(3, "test")]
    meta = {"protocol": "loop", "env_code_digest": "ab" * 32, "seed": 0}
    return rec.LoopDataset(episodes, {**meta, "counts": rec.decision_counts(episodes)})


def _same(a: rec.LoopDataset, b: rec.LoopDataset) -> None:
    assert len(a.episodes) == len(b.episodes)
    for x, y in zip(a.episodes, b.episodes, strict=True):
        for key in ("stream", "decision_index", "labels", "actions", "load_share"):
            np.testing.assert_array_equal(getattr(x, key), getattr(y, key))
        assert (x.seed, x.part, x.t0, x.events) == (y.seed, y.part, y.t0, y.events)


def test_recordings_are_window_dataset_files(tmp_path: Path, loop: rec.LoopDataset) -> None:
    path = rec.save_loop_dataset(tmp_path / "loop", loop)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert (meta["format"], meta["format_version"], meta["layout"]) == (
        wds.DATASET_FORMAT,
        wds.LAYOUT_FORMAT_VERSION,
        "episodes",
    )
    back = rec.load_loop_dataset(path)
    _same(loop, back)
    assert back.meta["env_code_digest"] == "ab" * 32
    # the one reader tells the layouts apart
    with pytest.raises(ValueError, match="holds episodes, not windows"):
        wds.load_dataset(path)
    windows = loop.paired(2, 1, rng=0, classes=("grasp", "noise"))
    assert windows.meta["env_code_digest"] == "ab" * 32 and "layout" not in windows.meta
    wpath = wds.save_dataset(tmp_path / "windows", windows)
    assert json.loads(wpath.with_suffix(".json").read_text())["format_version"] == 1
    with pytest.raises(ValueError, match="holds windows, not episodes"):
        rec.load_loop_dataset(wpath)
    np.testing.assert_array_equal(wds.load_dataset(wpath).windows, windows.windows)


def test_an_old_loop_file_is_converted_by_one_function(
    tmp_path: Path, loop: rec.LoopDataset
) -> None:
    # the earlier writer: the same arrays, its own format name and version
    episodes = [{k: getattr(ep, k) for k in rec._EPISODE_DOC} for ep in loop.episodes]
    old_meta = {
        **loop.meta,
        "format": "handover-gym-loop-dataset",
        "format_version": 1,
        "episode_list": rec.json_safe(episodes),
    }
    old = write_npz_pair(tmp_path / "old", rec._episode_arrays(loop.episodes), old_meta)
    with pytest.raises(ValueError, match="convert_loop_dataset"):
        rec.load_loop_dataset(old)
    new = rec.convert_loop_dataset(old, tmp_path / "new")
    _same(loop, rec.load_loop_dataset(new))
    with pytest.raises(ValueError, match="not a handover-gym-loop-dataset file"):
        rec.convert_loop_dataset(new, tmp_path / "again")


def test_windows_and_their_sampling(loop: rec.LoopDataset) -> None:
    every = loop.windows("train")
    assert set(every.labels.tolist()) == {"grasp", "noise"}
    ep, dec = every.arrays["episode"][0], every.arrays["decision"][0]
    end = loop.episodes[ep].decision_index[dec]
    np.testing.assert_array_equal(every.windows[0], loop.episodes[ep].stream[end - 1023 : end + 1])
    n_grasp = int(np.sum(every.labels == "grasp"))
    picked = loop.windows(
        "train", {"grasp": n_grasp, "noise": 6}, rng=1, classes=("grasp", "noise"), contact_noise=2
    )
    assert sorted(picked.labels.tolist()) == ["grasp"] * n_grasp + ["noise"] * 6
    after = [
        loop.episodes[e].decision_time[d] >= 1.15
        for e, d, y in zip(
            picked.arrays["episode"], picked.arrays["decision"], picked.labels, strict=True
        )
        if y == "noise"
    ]
    assert sum(after) == 2
    with pytest.raises(ValueError, match="fewer than per_class"):
        loop.windows("train", n_grasp + 1, classes=("grasp",))
    with pytest.raises(ValueError, match="contact_noise"):
        loop.windows("train", 3, classes=("noise",), contact_noise=4)
    assert math.isclose(float(loop.episodes[0].decision_time[0]), 1.04)
