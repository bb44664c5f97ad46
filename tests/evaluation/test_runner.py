"""Tests of the runner: results files, resume after interruption, version checks, workers.

They run on the test-only fake env (tests/policies/fake_handover.py), so they are fast and
independent of MuJoCo; the real env is exercised in tests/evaluation/test_benchmark.py.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from handover_gym.evaluation.runner import (
    PolicySpec,
    ResultsLocked,
    ResultsMismatch,
    check_results_file,
    read_results,
    results_lock,
    run_suite,
)
from handover_gym.evaluation.suites import Suite
from handover_gym.policies import DetectorTriggerPolicy

FAKE_DIR = Path(__file__).resolve().parents[1] / "policies"
sys.path.insert(0, str(FAKE_DIR))
FAKE_ID = "fake_handover:FakeHandOver-v0"


def fake_suite(n: int = 10, version: int = 0, step_sleep: float = 0.0) -> Suite:
    behaviours = ["firm_grasp", "weak_grasp", "bump", "miss", "none"]
    data = {
        "name": "fake",
        "version": version,
        "env_id": FAKE_ID,
        "env_kwargs": {"step_sleep": step_sleep},
        "episodes": [
            {
                "seed": 7 + i,
                "env_kwargs": {
                    "behaviours": [behaviours[i % 5]],
                    "obstacles": ["table" if i % 4 == 3 else "none"],
                },
            }
            for i in range(n)
        ],
    }
    return Suite.from_dict(data)


def indices(path: Path) -> list[int]:
    return sorted(r.episode_index for r in read_results(path)[1])


def strip(rows: list) -> list[dict]:
    out = []
    for r in rows:
        d = r.to_dict()
        d.pop("wall_time")
        out.append(d)
    return sorted(out, key=lambda d: d["episode_index"])


def test_results_file_layout(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    summary = run_suite(fake_suite(), 'detector-trigger:detector="fake"', out, progress=False)
    assert summary.n_played == 10 and summary.n_resumed == 0
    lines = out.read_text().splitlines()
    header = json.loads(lines[0])
    assert header["type"] == "header"
    assert (header["suite"], header["suite_version"]) == ("fake", 0)
    assert header["policy"]["name"] == "detector-trigger"
    assert header["policy"]["params"] == DetectorTriggerPolicy(detector="fake").params()
    assert header["env_kwargs"] == {"step_sleep": 0.0, "detector": "fake"}
    assert header["versions"]["gymnasium"]
    assert len(lines) == 11 and all(json.loads(x)["type"] == "episode" for x in lines[1:])
    _, rows = read_results(out)
    collided = [r for r in rows if r.collided]
    assert collided and all(r.outcome == "collision_handled" for r in collided)
    assert all(r.detector_times for r in rows)


def test_resume_plays_only_missing_episodes(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    suite = fake_suite()
    first = run_suite(suite, "oracle", out, progress=False, limit=4)
    assert first.n_played == 4
    with out.open("a") as fh:  # a torn line, as a killed writer leaves it
        fh.write('{"type": "episode", "episode_ind')
    second = run_suite(suite, "oracle", out, progress=False)
    assert (second.n_resumed, second.n_played) == (4, 6)
    assert indices(out) == list(range(10))
    third = run_suite(suite, "oracle", out, progress=False)
    assert third.n_played == 0 and indices(out) == list(range(10))


def test_other_suite_version_or_policy_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    run_suite(fake_suite(version=0), "never-release", out, progress=False, limit=2)
    before = out.read_bytes()
    with pytest.raises(ResultsMismatch, match=r"version 0.*version 1"):
        run_suite(fake_suite(version=1), "never-release", out, progress=False)
    with pytest.raises(ResultsMismatch, match="oracle"):
        run_suite(fake_suite(version=0), "oracle", out, progress=False)
    with pytest.raises(ValueError, match="unknown policy"):
        run_suite(fake_suite(version=0), "nobody", out, progress=False)
    assert out.read_bytes() == before
    (tmp_path / "junk.jsonl").write_text('{"hello": 1}\n')
    with pytest.raises(ValueError, match="not a handover-gym results file"):
        run_suite(fake_suite(), "oracle", tmp_path / "junk.jsonl", progress=False)


def test_workers_give_the_same_results(tmp_path: Path) -> None:
    suite = fake_suite(8)
    run_suite(suite, "fixed-delay", tmp_path / "a.jsonl", progress=False)
    run_suite(suite, "fixed-delay", tmp_path / "b.jsonl", progress=False, workers=2)
    a, b = read_results(tmp_path / "a.jsonl")[1], read_results(tmp_path / "b.jsonl")[1]
    assert strip(a) == strip(b)


def test_killed_run_resumes_without_loss_or_repeat(tmp_path: Path) -> None:
    out = tmp_path / "killed.jsonl"
    script = tmp_path / "run.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import sys
            sys.path.insert(0, {str(FAKE_DIR)!r})
            sys.path.insert(0, {str(Path(__file__).parent)!r})
            import fake_handover  # registers FakeHandOver-v0, as a user registers an env
            from test_runner import fake_suite
            from handover_gym.evaluation.runner import run_suite
            run_suite(fake_suite(12, step_sleep=0.004), "oracle", {str(out)!r}, progress=False)
            """
        )
    )
    proc = subprocess.Popen([sys.executable, str(script)], start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            if out.exists() and len(out.read_bytes().splitlines()) >= 4:
                break
            time.sleep(0.02)
        else:
            pytest.fail("the run did not start")
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    done_before = indices(out)
    assert 3 <= len(done_before) < 12
    summary = run_suite(fake_suite(12, step_sleep=0.004), "oracle", out, progress=False)
    assert summary.n_resumed == len(done_before)
    assert indices(out) == list(range(12))


def test_policy_spec_round_trip() -> None:
    spec = PolicySpec.parse("detector-trigger:threshold=0.7,consecutive=3")
    assert spec.kwargs == {"threshold": 0.7, "consecutive": 3}
    assert PolicySpec.parse(str(spec)) == spec
    assert spec.label == "detector-trigger_consecutive=3_threshold=0.7"


def test_results_of_another_env_version_are_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    run_suite(fake_suite(), "oracle", out, progress=False, limit=2)
    lines = out.read_text().splitlines()
    header = json.loads(lines[0])
    header["env_code_digest"] = "0123456789abcdef" * 4
    out.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    before = out.read_bytes()
    with pytest.raises(ResultsMismatch, match="env_code_digest"):
        run_suite(fake_suite(), "oracle", out, progress=False)
    assert out.read_bytes() == before


def test_a_header_with_the_old_16_digit_env_digest_resumes_only_if_it_is_the_same(
    tmp_path: Path,
) -> None:
    from handover_gym.evaluation.runner import _check_resume, header_env_code_digest

    out = tmp_path / "r.jsonl"
    run_suite(fake_suite(), "oracle", out, progress=False, limit=2)
    header = read_results(out)[0]
    assert header["env_code_digest"] is None  # not a handover-gym env
    legacy = {k: v for k, v in header.items() if k != "env_code_digest"}
    _check_resume(out, {**legacy, "env_digest": None}, header)
    digest = "0123456789abcdef" * 4
    new = {**header, "env_code_digest": digest}
    _check_resume(out, {**legacy, "env_digest": digest[:16]}, new)  # the same digest's prefix
    assert header_env_code_digest({**legacy, "env_digest": digest[:16]}) == digest[:16]
    assert header_env_code_digest(new) == digest
    for old in ("fedcba9876543210", None):
        with pytest.raises(ResultsMismatch, match="old 16-digit 'env_digest'"):
            _check_resume(out, {**legacy, "env_digest": old}, new)
    # the committed v0 results files carry the old key and still read
    v0 = Path(__file__).parent / "data" / "v0_results" / "oracle.jsonl"
    old_header, episodes = read_results(v0)
    assert "env_code_digest" not in old_header and header_env_code_digest(old_header) is None
    assert len(episodes) == old_header["n_episodes"]


def test_a_second_runner_on_the_same_file_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    suite = fake_suite(4)
    with results_lock(out):  # another runner holds the file
        with pytest.raises(ResultsLocked, match="another runner"):
            run_suite(suite, "oracle", out, progress=False)
    assert not out.exists() or indices(out) == []
    run_suite(suite, "oracle", out, progress=False)  # released: the run goes ahead
    assert indices(out) == [0, 1, 2, 3]


def test_results_with_repeated_or_foreign_episodes_are_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    suite = fake_suite(4)
    run_suite(suite, "oracle", out, progress=False)
    lines = out.read_text().splitlines()
    doubled = tmp_path / "doubled.jsonl"
    doubled.write_text("\n".join([*lines, lines[1]]) + "\n")
    with pytest.raises(ValueError, match="appears twice"):
        check_results_file(doubled, suite, "oracle")
    with pytest.raises(ValueError, match="appears twice"):
        run_suite(suite, "oracle", doubled, progress=False)
    foreign = tmp_path / "foreign.jsonl"
    row = json.loads(lines[1])
    row["episode_index"] = 99
    foreign.write_text("\n".join([*lines, json.dumps(row)]) + "\n")
    with pytest.raises(ValueError, match="not in the suite"):
        check_results_file(foreign, suite, "oracle")


def test_resuming_after_the_detector_file_changed_is_refused(tmp_path: Path) -> None:
    model = tmp_path / "m"
    (tmp_path / "m.npz").write_bytes(b"weights one")
    (tmp_path / "m.json").write_text("{}")
    out = tmp_path / "r.jsonl"
    spec = f"detector-trigger:detector={json.dumps(str(model))}"
    run_suite(fake_suite(3), spec, out, progress=False, limit=1)
    header = json.loads(out.read_text().splitlines()[0])
    assert set(header["model_digests"]) == {"detector"}
    (tmp_path / "m.npz").write_bytes(b"weights two")  # same path, other contents
    with pytest.raises(ResultsMismatch, match="model_digests"):
        run_suite(fake_suite(3), spec, out, progress=False)
    assert indices(out) == [0]  # the file was left as it was


# -- hostile headers, and resuming by the model's digest ---------------------------------------
def _with_header(path: Path, source: Path, **changes: object) -> Path:
    lines = source.read_text().splitlines()
    header = json.loads(lines[0])
    for key, value in changes.items():
        if value is None:
            header.pop(key)
        else:
            header[key] = value
    path.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"policy": "oracle"}, r"'policy' must be dict"),
        ({"policy": {"spec": 3, "name": "x", "params": {}}}, r"policy\['spec'\] must be str"),
        ({"policy": {"spec": "oracle", "name": "oracle", "params": []}}, r"policy\['params'\]"),
        ({"env_id": None}, "lacks 'env_id'"),
        ({"env_id": ""}, "'env_id' is empty"),
        ({"env_id": ["a"]}, "'env_id' must be str"),
        ({"env_kwargs": "x"}, "'env_kwargs' must be dict"),
        ({"n_episodes": "12"}, "'n_episodes' must be int"),
        ({"n_episodes": 10**30}, "'n_episodes' is out of range"),
        ({"suite_version": True}, "'suite_version' must be int"),
        ({"format_version": 7}, "format_version 7 is not supported"),
        ({"model_digests": {"detector": 5}}, "'model_digests' must map"),
        ({"env_code_digest": 5}, "'env_code_digest' must be str or null"),
    ],
)
def test_results_headers_are_type_checked(tmp_path: Path, changes: dict, message: str) -> None:
    good = tmp_path / "good.jsonl"
    run_suite(fake_suite(4), "oracle", good, progress=False)
    bad = _with_header(tmp_path / "bad.jsonl", good, **changes)
    with pytest.raises(ValueError, match=message):
        read_results(bad)
    before = bad.read_bytes()
    with pytest.raises(ValueError, match=message):  # on resume, too: the file is untouched
        run_suite(fake_suite(4), "oracle", bad, progress=False)
    assert bad.read_bytes() == before


def test_a_learned_policy_resumes_by_its_digest_not_its_path(tmp_path: Path) -> None:
    import shutil

    from handover_gym.evaluation.runner import _check_resume, make_header
    from handover_gym.policies.learned import BUNDLED_POLICY

    # the same model at two paths (an editable checkout and an installed package)
    copies = []
    for folder in ("editable", "installed"):
        (tmp_path / folder).mkdir()
        for suffix in (".zip", ".json"):
            shutil.copy(BUNDLED_POLICY.with_suffix(suffix), tmp_path / folder / f"p{suffix}")
        copies.append(tmp_path / folder / "p.zip")
    suite = fake_suite(2)
    headers = [
        make_header(suite, spec, spec.build())
        for spec in (PolicySpec("learned", {"path": str(p)}) for p in copies)
    ]
    assert headers[0]["policy"]["params"]["path"] != headers[1]["policy"]["params"]["path"]
    _check_resume(tmp_path / "r.jsonl", headers[0], headers[1])  # resumes
    card = json.loads(copies[1].with_suffix(".json").read_text())
    card["seed"] = 99  # another card: another model
    copies[1].with_suffix(".json").write_text(json.dumps(card))
    spec = PolicySpec("learned", {"path": str(copies[1])})
    other = make_header(suite, spec, spec.build())
    with pytest.raises(ResultsMismatch, match="parameters"):
        _check_resume(tmp_path / "r.jsonl", headers[0], other)


@pytest.mark.parametrize("index", [None, "1", 1.5, True])
def test_an_episode_index_must_be_an_integer(tmp_path: Path, index: object) -> None:
    good = tmp_path / "good.jsonl"
    run_suite(fake_suite(2), "oracle", good, progress=False)
    lines = good.read_text().splitlines()
    row = json.loads(lines[1])
    row["episode_index"] = index
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join([lines[0], json.dumps(row), *lines[2:]]) + "\n")
    with pytest.raises(ValueError, match=r"bad\.jsonl:2: (episode_index must be|invalid episode)"):
        read_results(bad)
