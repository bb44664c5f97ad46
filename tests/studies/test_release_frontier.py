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
COMPLETE = 0.08  # release completion after the release command in them (s)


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
        release_complete_time=None if delay is None else CONTACT + delay + COMPLETE,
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
        release_complete_time=None if delay is None else CONTACT + delay + COMPLETE,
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
        release_complete_time=None if delay is None else CONTACT + delay + COMPLETE,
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
    row = frontier.frontier_row("sensor-oracle_share=0.5", _episodes(0.5), 0.5, suite="s")
    assert row["n"] == 10 and row["share"] == 0.5 and row["suite"] == "s" and not row["v2"]
    drop = row["dropped"]
    assert (drop["k"], drop["n"]) == (3, 10)
    assert (drop["low"], drop["high"]) == pytest.approx(wilson_interval(3, 10))
    fp = row["false_positive_release"]
    assert (fp["k"], fp["n"]) == (3, 10)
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
    # a binary row is drawn at its release command; completions are 0.08 s later here
    assert row["delay_measure"] == "command"
    assert row["delay"] == row["release_delay_from_contact"] and row["delay_n"] == 8
    assert row["release_complete_from_contact"] == pytest.approx(sum(delays[3:5]) / 2 + 0.08)
    assert row["firm_release_delay_from_contact"] == pytest.approx(0.465)
    assert row["firm_release_delay_n"] == 4


def test_a_grip_row_is_drawn_at_its_completion() -> None:
    row = frontier.frontier_row("graded", _episodes(0.5), commands_grip=True, suite="v2", v2=True)
    assert row["delay_measure"] == "completion" and row["v2"] and row["commands_grip"]
    assert row["delay"] == row["release_complete_from_contact"]
    assert row["delay"] == pytest.approx(row["release_delay_from_contact"] + 0.08)
    assert row["delay_n"] == row["release_complete_n"] == 8


def test_a_row_without_releases_has_no_delay() -> None:
    row = frontier.frontier_row("never-release", [firm(0, None), weak(1, None)])
    assert row["release_delay_from_contact"] is None and row["delay"] is None
    assert row["firm_release_delay_from_contact"] is None
    assert row["release_complete_from_contact"] is None
    assert row["dropped"]["rate"] == 0.0 and row["false_positive_release"]["rate"] == 0.0


def test_the_drop_target_is_the_benchmarks() -> None:
    from handover_gym.evaluation.targets import BINARY_RELEASE

    assert [t.bound for t in BINARY_RELEASE if t.metric == "dropped"] == [frontier.drop_target()]


def _rows(shares: list[float]) -> list[dict]:
    return [frontier.frontier_row(f"o{s}", _episodes(s), s, suite="s") for s in shares]


def test_the_frontier_line_is_read_between_the_oracle_points() -> None:
    rows = _rows([0.9, 0.5])  # drops 0 at 0.5 + 0.2 s..., 3 of 10 earlier
    low, high = sorted(rows, key=lambda r: r["delay"])
    mid = (low["delay"] + high["delay"]) / 2
    expected = (low["dropped"]["rate"] + high["dropped"]["rate"]) / 2
    assert frontier.frontier_at(rows, mid) == pytest.approx(expected)
    assert frontier.frontier_at(rows, high["delay"] + 0.01) is None
    assert frontier.frontier_at(rows[:1], low["delay"]) is None
    # a v2 oracle row is not part of the v1 line
    v2 = frontier.frontier_row("o", _episodes(0.3), 0.3, suite="v2", v2=True)
    assert frontier.frontier_at([*rows, v2], low["delay"] - 0.05) is None


def test_conclusion_finds_the_smallest_safe_share_and_places_the_others() -> None:
    rows = _rows([0.9, 0.5, 0.8, 0.6])  # out of order on purpose
    fast = [firm(i, 0.5) for i in range(100)] + [weak(100, None)]
    rows.append(frontier.frontier_row("fast", fast, suite="s2", v2=True, commands_grip=True))
    rows.append(frontier.frontier_row("never", [firm(0, None)], suite="s"))
    summary = frontier.conclusion(rows)
    assert summary["shares_tried"] == [0.5, 0.6, 0.8, 0.9]
    # the bump still drops at 0.8; nothing drops at 0.9
    assert summary["drop_safe_share"] == 0.9 and summary["drop_safe_row"] == "o0.9"
    assert summary["within_target"] == ["s/o0.9", "s2/fast", "s/never"]
    fast_item, never_item = summary["against_frontier"]
    assert fast_item["suite"] == "s2" and fast_item["position"] in ("below", "below-point")
    assert fast_item["frontier"] == pytest.approx(frontier.frontier_at(rows, rows[4]["delay"]))
    assert never_item == {"policy": "never", "suite": "s", "frontier": None, "position": "outside"}
    text = frontier.conclusion_text(rows, summary)
    assert "is 0.9 (dropped 0.0 % [0.0, 27.8], 0 of 10)" in text
    assert "`fast (v2)` drops 0.0 % [0.0, 3.7], 0 of 101 at 0.580 s (completion)" in text
    assert "Within the benchmark's drop target (1 %): `s/o0.9`, `s2/fast`, `s/never`." in text
    assert "`never` drops 0.0 % [0.0, 79.3], 0 of 1 and has no release command to time" in text


def test_conclusion_says_when_no_share_is_safe() -> None:
    rows = _rows([0.5, 0.6])
    summary = frontier.conclusion(rows)
    assert summary["drop_safe_share"] is None and summary["against_frontier"] == []
    text = frontier.conclusion_text(rows, summary)
    assert "None of the oracle's shares tried (0.5, 0.6)" in text and "no row" in text


def _suite_info(name: str) -> dict:
    return {"name": name, "version": 1, "digest": "d", "n": 10, "env_id": "e", "seeds": [5, 14]}


def _payload(rows: list[dict], v2: bool = True) -> dict:
    summary = frontier.conclusion(rows)
    return {
        "command": "python studies/release_frontier.py --out x",
        "suite": _suite_info("s"),
        "v2_suite": _suite_info("s2") if v2 else None,
        "skipped": [{"spec": "probe-release", "reason": "no policy of that name"}],
        "workers": 1,
        "played": 20,
        "resumed": 0,
        "wall_time_s": 3.0,
        "machine": frontier.machine(),
        "delay_definitions": dict(frontier.DELAY_MEASURES),
        "drop_target": frontier.drop_target(),
        "human_release_complete_from_contact": 0.392,
        "rows": rows,
        "conclusion": summary,
        "conclusion_text": frontier.conclusion_text(rows, summary),
    }


def test_markdown_has_both_tables_with_one_line_per_row_and_the_plot_draws(
    tmp_path: Path,
) -> None:
    grip = frontier.frontier_row("graded", _episodes(0.9), suite="s2", v2=True, commands_grip=True)
    never = frontier.frontier_row("never-release", [firm(0, None)], suite="s")
    payload = _payload([*_rows([0.5, 0.9]), grip, never])
    text = frontier.markdown(payload)
    drops = "| o0.5 | s | 10 | 30.0 [10.8, 60.3] (3/10) | command | 0.450 | 0.450 | 0.530 |"
    assert drops in text
    assert "| graded (v2) | s2 | 10 | 0.0 [0.0, 27.8] (0/10) | completion |" in text
    assert "| o0.5 | 30.0 [10.8, 60.3] (3/10) | 2 | 1 | 3 | 100.0 (2/2) | 0.465 |" in text
    assert text.count("| never-release |") == 2 and text.count("| graded (v2) |") == 2
    assert "seeds 5-14" in text and "v2 rows on `s2`" in text
    assert "Skipped `probe-release`: no policy of that name." in text
    assert "`python studies/release_frontier.py --out x`" in text
    assert payload["conclusion_text"] in text
    path = frontier.plot(payload, tmp_path / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # without v2 rows nor the human reference
    payload = _payload(_rows([0.5]), v2=False)
    payload["human_release_complete_from_contact"] = None
    assert "v2 rows" not in frontier.markdown(payload)
    assert frontier.plot(payload, tmp_path / "g.png").is_file()


def test_the_plot_marks_v2_points_hollow_with_their_intervals(tmp_path: Path) -> None:
    import matplotlib.figure

    grip = frontier.frontier_row("graded", _episodes(0.9), suite="s2", v2=True, commands_grip=True)
    payload = _payload([*_rows([0.5, 0.9]), grip])
    captured = {}
    original = matplotlib.figure.Figure.savefig

    def keep(fig, *args, **kwargs):  # type: ignore[no-untyped-def]
        captured["fig"] = fig
        return original(fig, *args, **kwargs)

    matplotlib.figure.Figure.savefig = keep  # type: ignore[method-assign]
    try:
        frontier.plot(payload, tmp_path / "f.png")
    finally:
        matplotlib.figure.Figure.savefig = original  # type: ignore[method-assign]
    ax = captured["fig"].axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    bars = {c.get_label(): c for c in ax.containers}
    marker, _, (bar,) = bars["graded (v2), completion"]
    assert marker.get_markerfacecolor() == "none"
    assert list(marker.get_xdata()) == [grip["delay"]]
    low, high = grip["dropped"]["low"], grip["dropped"]["high"]
    assert bar.get_segments()[0][:, 1] == pytest.approx([100 * low, 100 * high])
    oracle = lines["sensor-oracle (v1, command), by share of the load"]
    assert list(oracle.get_ydata()) == [30.0, 0.0]
    assert "drop target 1 %" in lines and "KTH giver's completion 0.392 s" in lines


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


def _suite(path: Path, env_id: str, episodes: list[dict], name: str = "tiny") -> Path:
    data = {"name": name, "version": 0, "env_id": env_id, "episodes": episodes}
    path.write_text(json.dumps(data))
    return path


def test_fake_run_writes_the_report_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    behaviours = ["firm_grasp", "bump", "none", "firm_grasp"]
    episodes = [{"seed": i, "env_kwargs": {"behaviours": [b]}} for i, b in enumerate(behaviours)]
    suite = _suite(tmp_path / "tiny.json", FAKE_V1, episodes)
    second = _suite(tmp_path / "tiny2.json", FAKE_V1, episodes, name="tiny2")
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--shares", "0.5", "0.9", "--policies", "fixed-delay"]
    args += ["--v2-suite", str(second), "--v2-policies", "fixed-delay", "no-such-policy"]
    args += ["--out", str(out), "--no-progress"]
    assert frontier.main(args) == 0
    captured = capsys.readouterr()
    assert "skipped no-such-policy: no policy of that name" in captured.err
    md = (out / "frontier.md").read_text()
    assert captured.out.startswith(md)
    payload = json.loads((out / "frontier.json").read_text())
    assert payload["command"] == "python studies/release_frontier.py " + " ".join(args)
    assert [(r["suite"], r["policy"], r["v2"]) for r in payload["rows"]] == [
        ("tiny", "sensor-oracle_share=0.5", False),
        ("tiny", "sensor-oracle_share=0.9", False),
        ("tiny", "fixed-delay", False),
        ("tiny2", "fixed-delay", True),
    ]
    assert payload["skipped"][0]["spec"] == "no-such-policy"
    assert "Skipped `no-such-policy`" in md and "| fixed-delay (v2) | tiny2 | 4 |" in md
    assert payload["played"] == 16 and payload["resumed"] == 0
    assert payload["suite"]["seeds"] == [0, 3] and payload["suite"]["n"] == 4
    assert payload["v2_suite"]["name"] == "tiny2"
    assert (out / "frontier.png").is_file()
    header, results = read_results(out / "tiny" / "sensor-oracle_share=0.9.jsonl")
    assert header["policy"]["spec"] == "sensor-oracle:share=0.9" and len(results) == 4
    assert len(read_results(out / "tiny2" / "fixed-delay.jsonl")[1]) == 4
    # the same command again plays nothing and reports the same rows
    assert frontier.main(args) == 0
    again = json.loads((out / "frontier.json").read_text())
    assert (again["played"], again["resumed"]) == (0, 16)
    assert again["rows"] == payload["rows"]


def test_a_v2_suite_of_other_seeds_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    suite = _suite(tmp_path / "tiny.json", FAKE_V1, [{"seed": 0}, {"seed": 1}])
    other = _suite(tmp_path / "tiny2.json", FAKE_V1, [{"seed": 1}, {"seed": 0}], name="tiny2")
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--shares", "0.5", "--v2-suite", str(other)]
    args += ["--v2-policies", "fixed-delay", "--out", str(out), "--no-progress"]
    assert frontier.main(args) == 2
    assert "does not play the seeds" in capsys.readouterr().err
    assert not out.exists()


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
