"""HandOver-v0 results score exactly as before HandOver-v1's measurements were added.

``data/v0_results/`` holds results files of five policies on the v0 fake env (written by the
runner) with the summaries that the scoring code of commit 4332ac7 (before the v1 fields)
computed from them: the current code must give the same scores. ``v0_leaderboard.md`` is the
current rendering of those scores (re-rendered when the leaderboard's headline changed to
success, dropped, premature release, failure to let go and the delay from first contact).
"""

from __future__ import annotations

import json
from pathlib import Path

from handover_gym.evaluation import report
from handover_gym.evaluation.metrics import EpisodeResult, summarise

DATA = Path(__file__).resolve().parent / "data" / "v0_results"


def test_v0_records_round_trip_byte_for_byte() -> None:
    files = sorted(DATA.glob("*.jsonl"))
    assert len(files) == 5
    for path in files:
        for line in path.read_text().splitlines()[1:]:
            row = json.loads(line)
            assert row.pop("type") == "episode"
            result = EpisodeResult.from_dict(row)
            assert not result.has_load_truth
            assert result.to_dict() == row


def test_v0_summaries_and_leaderboard_as_before() -> None:
    runs = report.load_runs(sorted(DATA.glob("*.jsonl")))
    expected = json.loads((DATA / "v0_summaries.json").read_text())
    assert set(runs) == set(expected)
    for label, results in runs.items():
        assert summarise(results).to_dict() == expected[label], label
    rows = report.leaderboard(runs)
    assert (
        report.leaderboard_markdown(rows, "fake v0") + "\n"
        == (DATA / "v0_leaderboard.md").read_text()
    )
