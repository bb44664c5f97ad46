"""The Receive runner and leaderboard on a few episodes; the suites' seeds."""

from __future__ import annotations

import dataclasses

import pytest

from handover_gym.envs.receive_spaces import RECEIVE_OUTCOMES, expected_receive_outcome
from handover_gym.evaluation.receive import (
    RECEIVE_SUITES,
    ReceiveResult,
    kth_tug_band,
    leaderboard_rows,
    load_receive_suite,
    run_receive_suite,
    target_lines,
)
from handover_gym.evaluation.seeds import seed_range


@pytest.mark.parametrize(
    ("name", "block"),
    [(RECEIVE_SUITES[0], "receive-standard"), (RECEIVE_SUITES[1], "receive-heldout")],
)
def test_suites_within_their_seed_block(name: str, block: str) -> None:
    suite = load_receive_suite(name)
    seeds = [ep["seed"] for ep in suite["episodes"]]
    assert len(seeds) == len(set(seeds)) == 48
    assert all(s in seed_range(block).seeds for s in seeds)


def test_bad_suite_is_a_clear_error(tmp_path) -> None:
    bad = tmp_path / "x.json"
    bad.write_text('{"format": "handover-gym/suite"}')
    with pytest.raises(ValueError, match="format must be"):
        load_receive_suite(bad)
    with pytest.raises(ValueError, match="policy must be one of"):
        run_receive_suite({"episodes": []}, "nope")


def test_runner_scores_two_episodes() -> None:
    suite = load_receive_suite(RECEIVE_SUITES[0])
    suite = {**suite, "episodes": suite["episodes"][:1] + suite["episodes"][3:4]}
    results = run_receive_suite(suite, "receive-oracle")
    assert [r.giver for r in results] == ["releases", "early_release"]
    rows = leaderboard_rows({"receive-oracle": results})
    assert rows[0][1] == "2"
    for r in results:
        assert r.outcome in RECEIVE_OUTCOMES
        assert r.success == (r.outcome == expected_receive_outcome(r.giver, r.collided))


def test_release_to_retract() -> None:
    r = ReceiveResult(
        seed=1,
        giver="releases",
        speed="slow",
        obstacle="none",
        outcome="received",
        success=True,
        collided=False,
        steps=10,
        tug_peak=0.0,
        tug_duration=0.0,
        giver_release_time=1.5,
        retract_time=1.7,
        grip_rise=0.02,
        grip_peak_ratio=4.0,
        hand_contact_time=None,
    )
    assert r.release_to_retract == pytest.approx(0.2)
    assert dataclasses.replace(r, retract_time=None).release_to_retract is None


def test_the_tug_target_is_the_kth_band_s_upper_edge() -> None:
    low, high = kth_tug_band()
    assert low == pytest.approx(1.96 - 1.26, abs=0.01) and high == pytest.approx(3.22, abs=0.01)
    base = ReceiveResult(1, "releases", "slow", "none", "received", True, False, 10, 0.0, 0.0,
                         1.5, 1.6, 0.02, 4.0, None)  # fmt: skip
    for peak, met in ((high - 0.01, True), (high + 0.01, False)):
        lines = target_lines({"receive-scripted": [dataclasses.replace(base, tug_peak=peak)]})
        tug = next(line for line in lines if "tug peak" in line)
        assert tug.endswith("(met)") is met and "band 0.70-3.22 N" in tug
    hit = dataclasses.replace(base, tug_peak=30.0, collided=True)  # a hit is no exchange
    lines = target_lines({"receive-scripted": [dataclasses.replace(base, tug_peak=1.0), hit]})
    assert next(line for line in lines if "tug peak" in line).endswith("(met)")


def test_benchmark_command_plays_a_receive_suite(tmp_path) -> None:
    import json

    from handover_gym.evaluation import benchmark

    suite = load_receive_suite(RECEIVE_SUITES[0])
    suite = {**suite, "name": "one-receive", "episodes": suite["episodes"][:1]}
    path = tmp_path / "one.json"
    path.write_text(json.dumps(suite))
    code = benchmark.main(
        ["--suite", str(path), "--out", str(tmp_path), "--policies", "receive-oracle"]
    )
    assert code == 0
    board = (tmp_path / "one-receive" / "leaderboard.md").read_text()
    assert "| receive-oracle | 1 |" in board and "no policy without truth" in board
    assert benchmark.main(["--suite", str(path), "--policies", "nope"]) == 2
