"""``handover-gym export-minari``: episodes written as a Minari dataset and read back exactly.

The round trip is checked against an independent replay: the env rebuilt by
``dataset.recover_environment()`` is reset with each episode's stored seed and scenario and
played by a fresh oracle; every observation, action, reward, termination, truncation and
recorded info must equal the dataset's bit for bit, and the recorded infos must equal the
env's raw ``info`` entries they come from.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from handover_gym.envs.spaces import OUTCOMES, PARTNER
from handover_gym.evaluation.cli import main as cli_main
from handover_gym.evaluation.minari_export import (
    RUNNING,
    TRUTH_SCALARS,
    export_minari,
    record_info,
    replay_options,
)
from handover_gym.evaluation.runner import PolicySpec, run_suite
from handover_gym.evaluation.suites import load_suite

try:
    import h5py  # noqa: F401  (Minari's storage)
    import minari
except ImportError as err:  # pragma: no cover - the optional extra is installed in CI
    pytest.skip(
        f"export-minari needs minari and h5py ({err.name} is not installed)",
        allow_module_level=True,
    )

#: Short quick-suite episodes, about 210 steps in all: a slow miss that hits the bottle and a
#: fast bump into the partner (so both collision encodings are exercised).
QUICK_EPISODES = (9, 8)
DATASET_ID = "handover/test-oracle-v0"


def _suite_file(folder: Path) -> Path:
    quick = load_suite("quick").to_dict()
    quick["name"] = "minari-test"
    quick["episodes"] = [quick["episodes"][i] for i in QUICK_EPISODES]
    path = folder / "suite.json"
    path.write_text(json.dumps(quick))
    return path


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The two-episode dataset written through the CLI: (datasets folder, suite file)."""
    folder = tmp_path_factory.mktemp("minari")
    suite = _suite_file(folder)
    root = folder / "datasets"
    args = ["export-minari", str(suite), "--policy", "oracle", "--out", DATASET_ID]
    assert cli_main([*args, "--datasets-path", str(root), "--no-progress"]) == 0
    return root, suite


def _assert_equal_tree(got: Any, want: Any, where: str) -> None:
    if isinstance(want, dict):
        assert sorted(got) == sorted(want), where
        for key in want:
            _assert_equal_tree(got[key], want[key], f"{where}.{key}")
    else:
        got, want = np.asarray(got), np.asarray(want)
        assert got.dtype == want.dtype and got.shape == want.shape, where
        np.testing.assert_array_equal(got, want, err_msg=where)


def _check_raw(recorded: dict[str, Any], info: dict[str, Any], step: int) -> None:
    """A recorded info against the env's raw info it was taken from."""
    if step > 0 or len(info["ft"]):
        np.testing.assert_array_equal(recorded["ft"], info["ft"])
        np.testing.assert_array_equal(recorded["ft_time"], info["ft_time"])
    else:  # a reset before the env measured anything: NaN rows of a step's shape
        assert recorded["ft"].shape == (20, 6) and np.isnan(recorded["ft"]).all()
    for key in ("time", "peak_force", "release_time", "release_end_time", "stop_time"):
        assert recorded[key] == info[key], key
    assert recorded["sensor_overload"] == info["sensor_overload"]
    assert recorded["outcome"] == (OUTCOMES.index(info["outcome"]) if info["outcome"] else RUNNING)
    truth, raw = recorded["truth"], info["truth"]
    for key in TRUTH_SCALARS:
        assert truth[key] == raw[key], key
    pairs = zip(raw["collision_times"], raw["collision_objects"], strict=True)
    collisions = list(pairs)
    hits = [t for t, o in collisions if o != PARTNER]
    bumps = [t for t, o in collisions if o == PARTNER]
    assert truth["first_obstacle_hit_time"] == (min(hits) if hits else math.inf)
    assert truth["first_bump_time"] == (min(bumps) if bumps else math.inf)
    assert truth["n_collisions"] == len(raw["collision_times"])


def test_round_trip_exact_and_recovered_env_replays(
    exported: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    root, _ = exported
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    dataset = minari.load_dataset(DATASET_ID)
    assert dataset.total_episodes == len(QUICK_EPISODES)
    assert dataset.storage.metadata["algorithm_name"] == "oracle"
    metadata = list(dataset.storage.get_episode_metadata(range(dataset.total_episodes)))
    env = dataset.recover_environment()
    assert env.spec.id == "handover_gym/HandOver-v1"
    policy = PolicySpec.parse("oracle").build()
    hits = bumps = 0
    for episode, meta in zip(dataset.iterate_episodes(), metadata, strict=True):
        obs, info = env.reset(seed=int(meta["seed"]), options=replay_options(meta))
        policy.reset()
        policy.observe_info(info)
        steps = len(episode)
        assert episode.observations.shape == (steps + 1, 29)
        assert episode.infos["ft"].shape == (steps + 1, 20, 6)
        np.testing.assert_array_equal(episode.observations[0], obs)
        first = {k: _index(v, 0) for k, v in episode.infos.items()}
        _check_raw(first, info, 0)
        for t in range(steps):
            action, _ = policy.predict(obs, deterministic=True)
            assert int(action) == episode.actions[t], t
            obs, reward, terminated, truncated, info = env.step(int(action))
            policy.observe_info(info)
            np.testing.assert_array_equal(episode.observations[t + 1], obs)
            assert (reward, terminated, truncated) == (
                episode.rewards[t],
                episode.terminations[t],
                episode.truncations[t],
            )
            recorded = {k: _index(v, t + 1) for k, v in episode.infos.items()}
            _assert_equal_tree(recorded, record_info(info, 20), f"step {t}")
            _check_raw(recorded, info, t + 1)
        assert terminated or truncated
        hits += int(np.isfinite(episode.infos["truth"]["first_obstacle_hit_time"][-1]))
        bumps += int(np.isfinite(episode.infos["truth"]["first_bump_time"][-1]))
    env.close()
    assert hits == bumps == 1  # the collision encodings are exercised, not only their inf


def _index(value: Any, t: int) -> Any:
    return {k: _index(v, t) for k, v in value.items()} if isinstance(value, dict) else value[t]


def test_results_file_replays_the_same_episodes(
    exported: tuple[Path, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root, suite_path = exported
    results = tmp_path / "run.jsonl"
    run_suite(load_suite(suite_path), "oracle", results, progress=False, limit=1)
    replay = export_minari(results, "handover/test-replay-v0", datasets_path=root, progress=False)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    original = minari.load_dataset(DATASET_ID)[0]
    again = replay[0]
    assert len(replay) == 1 and replay.storage.metadata["algorithm_name"] == "oracle"
    for name in ("observations", "actions", "rewards", "terminations", "truncations"):
        np.testing.assert_array_equal(getattr(again, name), getattr(original, name))
    _assert_equal_tree(again.infos, original.infos, "infos")


def test_bad_arguments_name_them(exported: tuple[Path, Path]) -> None:
    root, suite = exported
    with pytest.raises(ValueError, match="--out"):
        export_minari(suite, "no-version", "oracle", datasets_path=root)
    with pytest.raises(ValueError, match=r"--out: dataset .* already exists"):
        export_minari(suite, DATASET_ID, "oracle", datasets_path=root)
    with pytest.raises(ValueError, match="--policy"):
        export_minari(suite, "handover/other-v0", datasets_path=root)
    with pytest.raises(ValueError, match="RESULTS_OR_SUITE: unknown suite"):
        export_minari("no-such-suite", "handover/other-v0", "oracle", datasets_path=root)
    with pytest.raises(ValueError, match="--policy: "):
        export_minari(suite, "handover/other-v0", "no-such-policy", datasets_path=root)
    with pytest.raises(ValueError, match=r"RESULTS_OR_SUITE: .* does not exist"):
        export_minari(root / "missing.jsonl", "handover/other-v0", datasets_path=root)
    with pytest.raises(ValueError, match="--limit"):
        export_minari(suite, "handover/other-v0", "oracle", datasets_path=root, limit=0)
    assert not (root / "handover" / "other-v0").exists()


def test_record_info_refuses_another_structure() -> None:
    info = {"ft": np.zeros((20, 6)), "ft_time": np.zeros(20), "time": 0.02}
    with pytest.raises(ValueError, match="lacks"):
        record_info(info, 20)


# -- hostile results files: refused before any env is made --------------------------------------
@pytest.fixture(scope="module")
def fake_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from handover_gym.evaluation.suites import Suite

    suite = Suite.from_dict(
        {
            "name": "fake",
            "version": 0,
            "env_id": "FakeHandOver-v0",
            "episodes": [{"seed": 7 + i} for i in range(3)],
        }
    )
    out = tmp_path_factory.mktemp("fake") / "r.jsonl"
    run_suite(suite, "oracle", out, progress=False)
    return out


def _edited(source: Path, dest: Path, header: dict | None = None, rows: list | None = None) -> Path:
    lines = source.read_text().splitlines()
    head = {**json.loads(lines[0]), **(header or {})}
    body = lines[1:] if rows is None else [json.dumps(r) for r in rows]
    dest.write_text("\n".join([json.dumps(head), *body]) + "\n")
    return dest


def test_plan_export_of_a_good_fake_results_file(fake_results: Path) -> None:
    from handover_gym.evaluation.minari_export import plan_export

    plan = plan_export(fake_results)
    assert [e.index for e in plan.episodes] == [0, 1, 2] and plan.env_id == "FakeHandOver-v0"


@pytest.mark.parametrize(
    ("index", "message"),
    [(-1, "episode index -1 is not in the suite"), (10**30, "is not in the suite"), (1, "twice")],
)
def test_export_refuses_negative_absurd_and_repeated_indices(
    fake_results: Path, tmp_path: Path, index: int, message: str
) -> None:
    from handover_gym.evaluation.minari_export import plan_export

    rows = [json.loads(x) for x in fake_results.read_text().splitlines()[1:]]
    rows[0]["episode_index"] = index
    bad = _edited(fake_results, tmp_path / "bad.jsonl", rows=rows)
    with pytest.raises(ValueError, match=f"RESULTS_OR_SUITE: .*{message}"):
        plan_export(bad)


@pytest.mark.parametrize(
    ("header", "message"),
    [
        ({"policy": "oracle"}, "'policy' must be dict"),
        ({"env_id": 3}, "'env_id' must be str"),
        ({"env_id": "nowhere-v9"}, "is not a registered Gymnasium id"),
        ({"env_id": "evilmod_minari:Foo-v0"}, "names the module 'evilmod_minari'"),
    ],
)
def test_export_refuses_a_bad_header_without_importing(
    fake_results: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    header: dict,
    message: str,
) -> None:
    from handover_gym.evaluation.minari_export import plan_export

    marker = tmp_path / "ran"
    (tmp_path / "evilmod_minari.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    bad = _edited(fake_results, tmp_path / "bad.jsonl", header=header)
    with pytest.raises(ValueError, match=f"RESULTS_OR_SUITE: .*{message}"):
        plan_export(bad)
    assert not marker.exists()
