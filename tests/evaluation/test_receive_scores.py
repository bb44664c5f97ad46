"""The Receive runner and leaderboard on a few episodes; the suites' seeds."""

from __future__ import annotations

import pytest

from handover_gym.evaluation.receive import (
    RECEIVE_SUITES,
    ReceiveResult,
    leaderboard_rows,
    load_receive_suite,
    run_receive_suite,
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
        assert r.outcome in ("received", "returned", "hand_contact", "dropped", "timeout")


def test_release_to_retract() -> None:
    r = ReceiveResult(
        1, "releases", "slow", "none", "received", True, 10, 0.0, 0.0, 1.5, 1.7, 0.02, 4.0, None
    )
    assert r.release_to_retract == pytest.approx(0.2)
