"""The benchmark report's generalisation table (issue 10), on hand-made results and the fakes."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "policies"))

from handover_gym.evaluation import report, targets  # noqa: E402
from handover_gym.evaluation.benchmark import main  # noqa: E402
from handover_gym.evaluation.metrics import EpisodeResult  # noqa: E402
from handover_gym.evaluation.suites import Suite, load_suite  # noqa: E402

CONTACT = 1.0  # first contact of every hand-made episode (s)


def handed(i: int, delay: float, label: str = "detector-trigger") -> EpisodeResult:
    """A firm grasp handed over ``delay`` s after the first contact."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome="handed_over",
        behaviour="firm_grasp",
        first_contact_time=CONTACT,
        secure_grasp_time=CONTACT + 0.1,
        release_time=CONTACT + delay,
        load_onset_time=CONTACT + 0.05,
        policy=label,
    )


def timed_out(i: int) -> EpisodeResult:
    """A firm grasp the robot never let go of (a false negative)."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome="timeout",
        behaviour="firm_grasp",
        first_contact_time=CONTACT,
        secure_grasp_time=CONTACT + 0.1,
        load_onset_time=CONTACT + 0.05,
    )


def dropped(i: int) -> EpisodeResult:
    """A bump in which the robot let go: a false-positive release."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome="dropped",
        behaviour="bump",
        first_contact_time=CONTACT,
        release_time=CONTACT + 0.2,
        share_at_release=0.0,
    )


def kept(i: int, behaviour: str = "none") -> EpisodeResult:
    return EpisodeResult(episode_index=i, seed=i, scenario={}, outcome="kept", behaviour=behaviour)


def _runs() -> tuple[dict[str, list[EpisodeResult]], dict[int, str]]:
    # condition "easy": 0-3, condition "hard": 4-9
    trigger = [handed(0, 0.3), handed(1, 0.4), kept(2), kept(3, "bump")]
    trigger += [handed(4, 0.5), timed_out(5), dropped(6), kept(7), kept(8), handed(9, 0.6)]
    learned = [handed(i, 0.2, "learned") for i in (0, 1, 4, 9)]
    learned += [kept(i) for i in (2, 3, 6, 7, 8)] + [timed_out(5)]
    conditions = {i: "easy" if i < 4 else "hard" for i in range(10)}
    return {
        "detector-trigger": trigger,
        "learned": sorted(learned, key=lambda r: r.episode_index),
    }, conditions


def _by(rows: list[dict]) -> dict[tuple[str, str], dict]:
    return {(r["policy"], r["condition"]): r for r in rows}


def test_rows_score_each_condition_and_mark_the_targets() -> None:
    runs, conditions = _runs()
    rows = report.generalisation_rows(runs, conditions)
    by = _by(rows)
    assert [(r["policy"], r["condition"]) for r in rows] == [
        ("detector-trigger", "easy"),
        ("detector-trigger", "hard"),
        ("detector-trigger", "all"),
        ("learned", "easy"),
        ("learned", "hard"),
        ("learned", "all"),
    ]
    easy = by["detector-trigger", "easy"]
    assert easy["n"] == 4 and easy["handed_over"] == 1.0 and easy["handed_over_n"] == 2
    assert easy["false_positive_release"] == 0.0 and easy["false_negative"] == 0.0
    assert easy["release_delay_from_contact"] == pytest.approx(0.35)
    # no obstacle was hit, so the collisions-stopped target has nothing to measure: left out
    assert easy["targets"] == {"handed_over": True, "dropped": True}
    hard = by["detector-trigger", "hard"]
    assert hard["n"] == 6 and hard["handed_over"] == pytest.approx(2 / 3)
    assert hard["false_positive_release"] == pytest.approx(1 / 6)
    assert hard["dropped"] == pytest.approx(1 / 6)
    assert hard["false_negative"] == pytest.approx(1 / 3)
    # releases at 0.5 and 0.6 s after contact and the bump's drop at 0.2 s
    assert hard["release_delay_from_contact"] == pytest.approx(0.5)
    assert hard["targets"] == {"handed_over": False, "dropped": False}
    pooled = by["detector-trigger", "all"]
    assert pooled["n"] == 10 and pooled["handed_over"] == pytest.approx(4 / 5)
    # the learned policy has the binary-release targets too: it drops nothing here
    assert by["learned", "hard"]["targets"] == {"handed_over": False, "dropped": True}
    assert by["learned", "easy"]["targets"] == {"handed_over": True, "dropped": True}


def test_markdown_marks_and_policies_without_targets() -> None:
    runs, conditions = _runs()
    runs["fixed-delay"] = [kept(i) for i in range(10)]
    rows = report.generalisation_rows(runs, conditions)
    md = report.generalisation_markdown(rows, "held out")
    lines = md.splitlines()
    assert lines[0] == "### held out"
    easy = next(line for line in lines if line.startswith("| detector-trigger | easy |"))
    assert easy.count("✓") == 2 and "✗" not in easy and easy.endswith("| 2/2 |")
    hard = next(line for line in lines if line.startswith("| detector-trigger | hard |"))
    assert hard.count("✗") == 2 and "| 66.7 ✗ |" in hard and "| 16.7 ✗ |" in hard
    assert "| 33.3 |" in hard  # failures to let go: no target, no mark
    fixed = next(line for line in lines if line.startswith("| fixed-delay | easy |"))
    assert "✓" not in fixed and "✗" not in fixed and fixed.endswith("| – |")
    # no firm grasp was released, so no delay: '–', and the fixed-delay has no grasps
    assert "| – |" in fixed
    assert "detector-trigger: firm grasps handed over >= 95 %, dropped <= 1 %" in md
    assert "collisions stopped >= 95 %" in md and "evaluation/targets.py" in md


def test_collisions_stopped_is_marked_once_an_obstacle_was_hit() -> None:
    hit = dataclasses.replace(
        kept(0),
        outcome="collision_handled",
        collision_times=(0.8,),
        collision_objects=("box",),
        stop_time=0.85,
    )
    rows = report.generalisation_rows({"learned": [hit]}, {0: "c"})
    assert rows[0]["collision_stopped"] == 1.0 and rows[0]["targets"]["collision_stopped"]


def test_episodes_without_a_condition_are_refused() -> None:
    with pytest.raises(ValueError, match=r"learned: episodes \[3\] have no condition"):
        report.generalisation_rows({"learned": [kept(3)]}, {0: "c"})


def test_episode_conditions_names_untagged_episodes_by_their_narrowing() -> None:
    held = load_suite("heldout-v1")
    names = report.episode_conditions(held)
    assert names[0] == "fast+2rings" and len(set(names.values())) == 6
    plain = Suite.from_dict(
        {
            "name": "p",
            "version": 0,
            "episodes": [
                {"seed": 1, "env_kwargs": {"speeds": ["fast"], "rings": [2]}},
                {"seed": 2, "env_kwargs": {"behaviours": ["bump"]}},
            ],
        }
    )
    assert report.episode_conditions(plain) == {0: "rings=2,speeds=fast", 1: "all"}


def test_leaderboard_files_get_the_table_only_when_asked(tmp_path: Path) -> None:
    runs, conditions = _runs()
    rows = report.leaderboard(runs)
    plain = report.write_leaderboard(rows, tmp_path / "a", "t", runs).read_text()
    assert "firm grasps handed over" not in plain
    assert "generalisation" not in json.loads((tmp_path / "a" / "leaderboard.json").read_text())
    gen = report.generalisation_rows(runs, conditions)
    text = report.write_leaderboard(rows, tmp_path / "b", "t", runs, gen, "Gen").read_text()
    assert text.startswith(plain.rstrip("\n")) and "### Gen" in text
    board = json.loads((tmp_path / "b" / "leaderboard.json").read_text())
    assert board["generalisation"]["rows"] == json.loads(json.dumps(gen))
    assert board["generalisation"]["targets"]["learned"] == {
        t.metric: t.describe() for t in targets.BINARY_RELEASE
    }


def _suite(path: Path, name: str, seed0: int, tagged: bool) -> Path:
    behaviours = ["firm_grasp", "bump", "none"]
    episodes = []
    for i in range(6):
        episode: dict = {"seed": seed0 + i, "env_kwargs": {"behaviours": [behaviours[i % 3]]}}
        if tagged:
            episode["condition"] = "first" if i < 3 else "second"
        episodes.append(episode)
    data = {
        "name": name,
        "version": 0,
        "env_id": "fake_handover_v1:FakeHandOverV1-v0",
        "episodes": episodes,
    }
    path.write_text(json.dumps(data))
    return path


def test_benchmark_heldout_adds_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    main_suite = _suite(tmp_path / "main.json", "fake-main", 0, False)
    held = _suite(tmp_path / "held.json", "fake-held", 100, True)
    policies = ["sensor-oracle", "fixed-delay"]
    args = ["--suite", str(main_suite), "--heldout", str(held), "--policies", *policies]
    args += ["--out", str(tmp_path / "runs"), "--no-progress", "--no-plots"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "### Generalisation: fake-held (version 0, 6 episodes)" in out
    assert "| sensor-oracle | first | 3 |" in out and "| fixed-delay | second | 3 |" in out
    assert {p.name for p in (tmp_path / "runs" / "fake-held").glob("*.jsonl")} == {
        "sensor-oracle.jsonl",
        "fixed-delay.jsonl",
    }
    board = json.loads((tmp_path / "runs" / "fake-main" / "leaderboard.json").read_text())
    conditions = {r["condition"] for r in board["generalisation"]["rows"]}
    assert conditions == {"first", "second", "all"}
    assert (tmp_path / "runs" / "fake-held" / "leaderboard.md").is_file()
    # the main suite as its own held-out suite is refused before anything runs
    bad = ["--suite", str(main_suite), "--heldout", str(main_suite), "--policies", "oracle"]
    assert main([*bad, "--out", str(tmp_path / "x"), "--no-progress"]) == 2
    assert "is the main suite itself" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
