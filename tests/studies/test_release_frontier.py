"""``studies/release_frontier.py``: rows and conclusion from hand-made results, refusals,
and small real runs (the fake v1 env, then HandOver-v1 itself)."""

from __future__ import annotations

import doctest
import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "evaluation"))  # the fake HandOver-v1

from study_loader import load_study  # noqa: E402

from handover_gym.evaluation.metrics import EpisodeResult, wilson_interval  # noqa: E402
from handover_gym.evaluation.runner import make_header, read_results  # noqa: E402
from handover_gym.evaluation.suites import load_suite  # noqa: E402

frontier = load_study("release_frontier")

FAKE_V1 = "fake_handover_v1:FakeHandOverV1-v0"
CONTACT = 1.0  # first contact of every hand-made episode (s)


def firm(i: int, delay: float | None, obstacle: bool = False) -> EpisodeResult:
    """An obstacle-free firm grasp handed over ``delay`` s after first contact (None: the
    robot never let go); with ``obstacle`` the arm hit the table first."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome=("handed_over" if delay is not None else "timeout")
        if not obstacle
        else "collision_handled",
        behaviour="firm_grasp",
        first_contact_time=CONTACT,
        secure_grasp_time=CONTACT + 0.05,
        release_time=None if delay is None else CONTACT + delay,
        collision_times=(0.5,) if obstacle else (),
        collision_objects=("table",) if obstacle else (),
        load_onset_time=CONTACT + 0.02,
    )


def weak(i: int, delay: float | None) -> EpisodeResult:
    """A weak grasp: dropped when released ``delay`` s after contact, else kept."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome="kept" if delay is None else "dropped",
        behaviour="weak_grasp",
        first_contact_time=CONTACT,
        release_time=None if delay is None else CONTACT + delay,
        load_onset_time=CONTACT + 0.02,
    )


def bump(i: int, delay: float | None) -> EpisodeResult:
    """A bump: dropped when released ``delay`` s after contact, else kept."""
    return EpisodeResult(
        episode_index=i,
        seed=i,
        scenario={},
        outcome="kept" if delay is None else "dropped",
        behaviour="bump",
        first_contact_time=CONTACT,
        release_time=None if delay is None else CONTACT + delay,
        collision_times=(CONTACT,),
        collision_objects=("partner",),
        share_at_release=None if delay is None else 0.9,
    )


def _episodes(share: float) -> list[EpisodeResult]:
    """Ten episodes: the lower the share, the earlier and the more drops."""
    firm_delay = 0.2 + share / 2
    rows = [firm(i, firm_delay + 0.01 * i) for i in range(4)]
    rows += [firm(4, firm_delay, obstacle=True), firm(5, None)]
    rows += [weak(6, 0.25 if share < 0.8 else None), weak(7, 0.3 if share < 0.6 else None)]
    rows += [bump(8, 0.1 if share < 0.9 else None), bump(9, None)]
    return rows


def test_doctests() -> None:
    failed, attempted = doctest.testmod(frontier)
    assert attempted >= 3 and failed == 0


def test_row_counts_drops_by_behaviour_and_splits_the_delays() -> None:
    row = frontier.frontier_row("sensor-oracle_share=0.5", _episodes(0.5), 0.5)
    assert row["n"] == 10 and row["share"] == 0.5
    fp = row["false_positive_release"]
    assert (fp["k"], fp["n"]) == (3, 10)
    assert (fp["low"], fp["high"]) == pytest.approx(wilson_interval(3, 10))
    assert (row["fp_weak"], row["fp_bump"], row["fp_other"]) == (2, 1, 0)
    assert row["fp_dropped"] == 3
    # obstacle-free firm grasps: 4 handed over, 1 timed out; the table hit is not one
    assert (row["handed_over"]["k"], row["handed_over"]["n"]) == (4, 5)
    assert (row["weak_false_positive"]["k"], row["weak_false_positive"]["n"]) == (2, 2)
    # all releases at or after contact: 5 firm (0.45..0.48, one of them the table episode),
    # 2 weak (0.25, 0.3), 1 bump (0.1) -> median of 8 values
    delays = sorted([0.45, 0.46, 0.47, 0.48, 0.45, 0.25, 0.3, 0.1])
    assert row["release_delay_from_contact"] == pytest.approx(sum(delays[3:5]) / 2)
    assert row["release_delay_n"] == 8
    assert row["firm_release_delay_from_contact"] == pytest.approx(0.465)
    assert row["firm_release_delay_n"] == 4
    assert row["targets"] == {"detector-trigger": False, "learned": False}


def test_a_row_without_releases_has_no_delay_and_meets_no_target() -> None:
    row = frontier.frontier_row("never-release", [firm(0, None), weak(1, None)])
    assert row["release_delay_from_contact"] is None
    assert row["firm_release_delay_from_contact"] is None
    assert row["false_positive_release"]["rate"] == 0.0
    assert not any(row["targets"].values())


def test_the_bounds_are_the_studied_ones() -> None:
    got = frontier.targets()
    assert got["detector-trigger"] == {
        "false_positive_release": 0.01,
        "release_delay_from_contact": 0.45,
    }
    assert got["learned"] == {"false_positive_release": 0.01, "release_delay_from_contact": 0.31}


def _rows(shares: list[float]) -> list[dict]:
    return [frontier.frontier_row(f"o{s}", _episodes(s), s) for s in shares]


def test_conclusion_finds_the_smallest_safe_shares() -> None:
    rows = _rows([0.9, 0.5, 0.8, 0.6])  # out of order on purpose
    fast = [firm(i, 0.2) for i in range(100)] + [weak(100, None)]
    rows.append(frontier.frontier_row("fast", fast))
    summary = frontier.conclusion(rows)
    assert summary["shares_tried"] == [0.5, 0.6, 0.8, 0.9]
    # weak grasps stop dropping at 0.8; the bump still drops there, so all drops stop at 0.9
    assert summary["weak_safe_share"] == 0.8 and summary["weak_safe_row"] == "o0.8"
    assert summary["fp_safe_share"] == 0.9
    assert summary["meeting"] == {"detector-trigger": ["fast"], "learned": ["fast"]}
    text = frontier.conclusion_text(rows, summary)
    firm_delay = rows[2]["firm_release_delay_from_contact"]
    assert "is 0.8 (0 of 10)" in text and f"{firm_delay:.3f} s" in text
    assert "met by `fast`" in text


def test_conclusion_says_when_no_share_is_safe() -> None:
    rows = _rows([0.5, 0.6])
    summary = frontier.conclusion(rows)
    assert summary["weak_safe_share"] is None and summary["fp_safe_share"] is None
    text = frontier.conclusion_text(rows, summary)
    assert "None of the shares tried (0.5, 0.6)" in text
    assert text.count("met by no row") == 2


def _payload(rows: list[dict]) -> dict:
    summary = frontier.conclusion(rows)
    return {
        "command": "python studies/release_frontier.py --out x",
        "suite": {
            "name": "s",
            "version": 1,
            "digest": "d",
            "n": 10,
            "env_id": "e",
            "seeds": [5, 14],
        },
        "workers": 1,
        "played": 20,
        "resumed": 0,
        "wall_time_s": 3.0,
        "machine": frontier.machine(),
        "delay_definition": frontier.DELAY_DEFINITION,
        "targets": frontier.targets(),
        "rows": rows,
        "conclusion": summary,
        "conclusion_text": frontier.conclusion_text(rows, summary),
    }


def test_markdown_has_one_line_per_row_and_the_plot_draws(tmp_path: Path) -> None:
    rows = [*_rows([0.5, 0.9]), frontier.frontier_row("never-release", [firm(0, None)])]
    payload = _payload(rows)
    text = frontier.markdown(payload)
    assert "| o0.5 | 10 | 30.0 [10.8, 60.3] (3/10) | 2 | 1 | 3 | 80.0 (4/5) |" in text
    assert "| never-release | 1 | 0.0" in text
    assert "seeds 5-14" in text and "`python studies/release_frontier.py --out x`" in text
    assert payload["conclusion_text"] in text
    path = frontier.plot(payload, tmp_path / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--suite", "no-such-suite"], "no-such-suite"),
        (["--shares", "0"], "(0, 1]"),
        (["--shares", "1.5", "0.5"], "(0, 1]"),
        (["--shares", "nan"], "(0, 1]"),
        (["--shares", "0.5", "0.5"], "twice"),
        (["--policies", "no-such-policy"], "unknown policy"),
        (["--policies", "sensor-oracle:share=0.5", "--shares", "0.5"], "twice"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bad_input_is_refused_with_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert frontier.main([*args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python studies/release_frontier.py: error:") and message in err
    assert not out.exists()


def _suite(path: Path, env_id: str, episodes: list[dict]) -> Path:
    data = {"name": "tiny", "version": 0, "env_id": env_id, "episodes": episodes}
    path.write_text(json.dumps(data))
    return path


def test_fake_run_writes_the_report_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    behaviours = ["firm_grasp", "bump", "none", "firm_grasp"]
    episodes = [{"seed": i, "env_kwargs": {"behaviours": [b]}} for i, b in enumerate(behaviours)]
    suite = _suite(tmp_path / "tiny.json", FAKE_V1, episodes)
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--shares", "0.5", "0.9", "--policies", "fixed-delay"]
    args += ["--out", str(out), "--no-progress"]
    assert frontier.main(args) == 0
    printed = capsys.readouterr().out
    md = (out / "frontier.md").read_text()
    assert printed.startswith(md)
    payload = json.loads((out / "frontier.json").read_text())
    assert payload["command"] == "python studies/release_frontier.py " + " ".join(args)
    assert [r["policy"] for r in payload["rows"]] == [
        "sensor-oracle_share=0.5",
        "sensor-oracle_share=0.9",
        "fixed-delay",
    ]
    assert payload["played"] == 12 and payload["resumed"] == 0
    assert payload["suite"]["seeds"] == [0, 3] and payload["suite"]["n"] == 4
    assert (out / "frontier.png").is_file()
    header, results = read_results(out / "tiny" / "sensor-oracle_share=0.9.jsonl")
    assert header["policy"]["spec"] == "sensor-oracle:share=0.9" and len(results) == 4
    # the same command again plays nothing and reports the same rows
    assert frontier.main(args) == 0
    again = json.loads((out / "frontier.json").read_text())
    assert (again["played"], again["resumed"]) == (0, 12)
    assert again["rows"] == payload["rows"]


def test_results_of_another_policy_set_up_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    episodes = [{"seed": 0, "env_kwargs": {"behaviours": ["firm_grasp"]}}]
    suite = _suite(tmp_path / "tiny.json", FAKE_V1, episodes)
    out = tmp_path / "out"
    foreign = out / "tiny" / "sensor-oracle_share=0.5.jsonl"
    foreign.parent.mkdir(parents=True)
    other = load_suite(_suite(tmp_path / "other.json", FAKE_V1, [{"seed": 9}]))
    spec = frontier.oracle_spec(0.5)
    foreign.write_text(json.dumps(make_header(other, spec, spec.build())) + "\n")
    before = foreign.read_bytes()
    args = ["--suite", str(suite), "--shares", "0.5", "--out", str(out), "--no-progress"]
    assert frontier.main(args) == 2
    assert "was not modified" in capsys.readouterr().err
    assert foreign.read_bytes() == before
    assert not (out / "frontier.md").exists()


def test_tiny_real_run_on_handover_v1(tmp_path: Path) -> None:
    """Two HandOver-v1 episodes of standard-v1 (a weak grasp, a firm one) at two shares."""
    from handover_gym.evaluation.suites import load_suite

    standard = load_suite("standard-v1")
    picked = []
    for behaviour in ("weak_grasp", "firm_grasp"):
        episode = next(
            e
            for e in standard.episodes
            if e.env_kwargs.get("behaviours") == [behaviour]
            and e.env_kwargs.get("obstacles") == ["none"]
        )
        picked.append(episode.to_dict())
    suite = _suite(tmp_path / "tiny.json", standard.env_id, picked)
    out = tmp_path / "out"
    payload = frontier.run(str(suite), shares=(0.3, 0.9), out=out, progress=False)
    low, high = payload["rows"]
    assert low["n"] == high["n"] == 2
    # the higher share never releases earlier in the same episode
    assert low["firm_release_delay_from_contact"] is not None
    if high["firm_release_delay_from_contact"] is not None:
        assert high["firm_release_delay_from_contact"] >= low["firm_release_delay_from_contact"]
    assert high["fp_weak"] <= low["fp_weak"]
    assert (out / "frontier.md").read_text() == frontier.markdown(payload)
