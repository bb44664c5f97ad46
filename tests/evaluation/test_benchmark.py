"""Tests of ``handover-gym benchmark`` and the report, on the test-only fake env."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from handover_gym.evaluation import report
from handover_gym.evaluation.benchmark import (
    DEFAULT_POLICIES,
    default_policies,
    env_truth_keys,
    main,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # fake_handover_v1

V1_FAKE = "fake_handover_v1:FakeHandOverV1-v0"


def write_suite(
    path: Path, version: int = 0, n: int = 10, env_id: str = "fake_handover:FakeHandOver-v0"
) -> Path:
    behaviours = ["firm_grasp", "weak_grasp", "bump", "miss", "none"]
    data = {
        "name": "fake-suite",
        "version": version,
        "env_id": env_id,
        "episodes": [
            {
                "seed": i,
                "env_kwargs": {
                    "behaviours": [behaviours[i % 5]],
                    "obstacles": ["box" if i % 3 == 2 else "none"],
                },
            }
            for i in range(n)
        ],
    }
    path.write_text(json.dumps(data))
    return path


POLICIES = ["oracle", "never-release", "fixed-delay", "detector-trigger:detector=fake"]


def test_benchmark_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    suite = write_suite(tmp_path / "s.json")
    code = main(
        ["--suite", str(suite), "--policies", *POLICIES, "--out", str(tmp_path), "--no-progress"]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "| policy |" in out and "oracle (upper bound)" in out
    assert "0.37 s" in out and "0.31 s" in out
    folder = tmp_path / "fake-suite"
    files = {p.name for p in folder.iterdir()}
    assert {"oracle.jsonl", "never-release.jsonl", "leaderboard.md", "leaderboard.json"} <= files
    plots = {p.name for p in (folder / "plots").iterdir()}
    assert {"outcomes.png", "release_delays.png", "reaction_cdf.png"} <= plots
    assert "share_at_release.png" in plots  # every env reports the load truth
    assert any(name.startswith("event_") for name in plots)
    board = json.loads((folder / "leaderboard.json").read_text())
    rows = {r["policy"]: r for r in board["rows"]}
    assert rows["oracle"]["upper_bound"] and rows["oracle"]["success"] == 1.0
    assert rows["never-release"]["summary"]["outcomes"]["handed_over"] == 0
    assert board["rows"][-1]["policy"] == "oracle"
    # a second run resumes: nothing is played again
    assert main(["--suite", str(suite), "--policies", "oracle", "--out", str(tmp_path),
                 "--no-progress", "--no-plots"]) == 0  # fmt: skip
    assert "0 episodes played" in capsys.readouterr().out


def test_bad_input_exits_2_and_keeps_results(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--suite", "nope", "--out", str(tmp_path)]) == 2
    assert "unknown suite 'nope'" in capsys.readouterr().err
    suite = write_suite(tmp_path / "s.json")
    assert main(["--suite", str(suite), "--policies", "magic", "--out", str(tmp_path)]) == 2
    assert "unknown policy 'magic'" in capsys.readouterr().err
    args = ["--suite", str(suite), "--policies", "oracle", "--out", str(tmp_path)]
    assert main([*args, "--no-progress", "--no-plots"]) == 0
    capsys.readouterr()
    results = tmp_path / "fake-suite" / "oracle.jsonl"
    before = results.read_bytes()
    write_suite(tmp_path / "s.json", version=1)
    assert main([*args, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "version 0" in err and "version 1" in err and "not modified" in err
    assert results.read_bytes() == before
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "x", "version": 0, "episodes": [{"seed": "one"}]}))
    assert main(["--suite", str(bad), "--out", str(tmp_path)]) == 2
    assert "episodes[0].seed" in capsys.readouterr().err
    assert main(["--policies", "learned:path=/nonexistent.zip", "--out", str(tmp_path)]) == 2
    # one clear line naming the file (its wording is the policy loader's)
    err = capsys.readouterr().err
    assert err.startswith("handover-gym benchmark: error: ") and err.count("\n") == 1
    assert "/nonexistent.zip" in err


def test_default_line_up_adds_the_sensor_oracle_where_the_env_reports_the_share(
    tmp_path: Path,
) -> None:
    from handover_gym.evaluation.suites import load_suite

    v0 = load_suite(str(write_suite(tmp_path / "v0.json", n=2)))
    v1 = load_suite(str(write_suite(tmp_path / "v1.json", n=2, env_id=V1_FAKE)))
    real_v0 = load_suite("standard-v0")
    for suite in (v0, v1, real_v0):  # one info layout: every hand-over env reports it
        assert "load_share" in env_truth_keys(suite)
    assert default_policies(env_truth_keys(v1)) == [*DEFAULT_POLICIES, "sensor-oracle"]
    assert default_policies(frozenset({"secure_grasp_time"})) == list(DEFAULT_POLICIES)
    assert "sensor-oracle" not in DEFAULT_POLICIES


def test_benchmark_on_v1_scores_the_wrist_sensor_bound(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = write_suite(tmp_path / "s.json", env_id=V1_FAKE)
    policies = ["sensor-oracle", "never-release", "fixed-delay"]
    code = main(["--suite", str(suite), "--policies", *policies, "--out", str(tmp_path),
                 "--no-progress", "--event-views", "0"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "sensor-oracle (wrist-sensor bound)" in out
    assert "release delay from first contact" in out and "61 % transfer" in out
    board = json.loads((tmp_path / "fake-suite" / "leaderboard.json").read_text())
    rows = {r["policy"]: r for r in board["rows"]}
    bound = rows["sensor-oracle"]
    assert bound["reference"] == "wrist-sensor bound" and bound["success"] == 1.0
    assert bound["share_at_release_median"] == pytest.approx(0.55)
    assert bound["summary"]["has_load_truth"] is True
    assert board["targets"] == {}  # none of these policies has targets
    assert (tmp_path / "fake-suite" / "plots" / "share_at_release.png").stat().st_size > 0


def test_human_release_delay_from_kth_sample() -> None:
    human = report.human_release_delay()
    # data README: taker above 2 N at 3.21 s, giver below 2 N at 3.52 s -> about 0.31 s
    assert human["taker_grip_time"] == pytest.approx(3.21, abs=0.01)
    assert human["giver_release_time"] == pytest.approx(3.52, abs=0.01)
    assert human["release_delay"] == pytest.approx(0.31, abs=0.01)
    assert human["taker_peak"] == pytest.approx(38, abs=1)
    assert human["giver_peak"] == pytest.approx(23, abs=1)


# -- on the real HandOver-v0 ----------------------------------------------------------------
def _real_subset(name: str, keep, n: int):  # type: ignore[no-untyped-def]
    from handover_gym.evaluation.suites import Suite, load_suite

    suite = load_suite(name)
    episodes = tuple(e for e in suite.episodes if keep(e.env_kwargs))[:n]
    return Suite(suite.name, suite.version, episodes, suite.description, suite.env_id)


def _play(suite, policy: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    from handover_gym.evaluation.runner import read_results, run_suite

    out = tmp_path / f"{policy.split(':')[0]}.jsonl"
    run_suite(suite, policy, out, progress=False)
    return read_results(out)[1]


def test_runner_draws_the_scenario_the_env_draws() -> None:
    import gymnasium as gym

    import handover_gym.envs  # noqa: F401
    from handover_gym.evaluation.runner import episode_setup, make_env

    kwargs = {"behaviours": ["weak_grasp"], "rings": [2], "obstacles": ["box"]}
    base, options = episode_setup("handover_gym/HandOver-v0", kwargs, 1234)
    assert base == {} and options is not None
    env = make_env("handover_gym/HandOver-v0", kwargs)
    _, info = env.reset(seed=1234)
    assert info["scenario"] == options["scenario"].to_dict()
    assert isinstance(env, gym.Env)


def test_oracle_hands_over_every_firm_grasp(tmp_path: Path) -> None:
    suite = _real_subset(
        "standard-v0",
        lambda k: k["behaviours"] == ["firm_grasp"] and k["obstacles"] == ["none"],
        6,
    )
    rows = _play(suite, "oracle", tmp_path)
    assert len(rows) == 6
    assert [r.outcome for r in rows] == ["handed_over"] * 6
    # the oracle sees the truth after the step in which the grasp became secure and acts on
    # the next one: a few control periods (20 ms) of latency at most
    assert all(r.release_delay is not None and r.release_delay <= 0.1 for r in rows)
    assert not any(r.false_positive_release for r in rows)


def test_oracle_hands_over_all_firm_grasps_of_standard(tmp_path: Path) -> None:
    suite = _real_subset(
        "standard-v0",
        lambda k: k["behaviours"] == ["firm_grasp"] and k["obstacles"] == ["none"],
        1000,
    )
    rows = _play(suite, "oracle", tmp_path)
    assert [r.outcome for r in rows] == ["handed_over"] * len(rows)


def test_never_release_hands_nothing_over(tmp_path: Path) -> None:
    suite = _real_subset("quick", lambda k: True, 8)
    rows = _play(suite, "never-release", tmp_path)
    assert len(rows) == 8 and not any(r.outcome == "handed_over" for r in rows)
    assert not any(r.release_time is not None for r in rows)


def test_detector_trigger_drops_fewer_than_fixed_delay_on_weak_grasps(tmp_path: Path) -> None:
    suite = _real_subset("weak-grasps-v0", lambda k: True, 10)
    trigger = _play(suite, "detector-trigger", tmp_path)
    fixed = _play(suite, "fixed-delay", tmp_path)
    drops_trigger = sum(r.outcome == "dropped" for r in trigger)
    drops_fixed = sum(r.outcome == "dropped" for r in fixed)
    assert drops_trigger < drops_fixed, (drops_trigger, drops_fixed)
