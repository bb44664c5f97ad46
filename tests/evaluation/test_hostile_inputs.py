"""Command-line inputs a hostile or careless user gives: each is one line on stderr with exit
code 2 (a deeply nested ``--policies`` value, a ``render --time`` of NaN), and SIGTERM stops a
run the way Ctrl-C does (no worker tracebacks, results kept, resumable)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from handover_gym.evaluation.cli import EXIT_TERMINATED, main
from handover_gym.evaluation.runner import read_results, run_suite
from handover_gym.evaluation.suites import load_suite
from handover_gym.policies import MAX_SPEC_DEPTH, parse_policy_spec

TESTS = Path(__file__).resolve().parents[1]


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("depth", [MAX_SPEC_DEPTH + 1, 100_000])
def test_a_deeply_nested_policy_value_is_one_line(
    depth: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 100000 brackets once ended in a RecursionError traceback
    spec = "detector-trigger:threshold=" + "[" * depth + "]" * depth
    with pytest.raises(ValueError, match=f"nests deeper than {MAX_SPEC_DEPTH} levels"):
        parse_policy_spec(spec)
    argv = ["benchmark", "--quick", "--policies", spec, "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "nests deeper" in _one_line_error(capsys)
    assert not any(tmp_path.iterdir())


def test_a_shallow_policy_value_still_parses() -> None:
    assert parse_policy_spec("x:a=[[1]],b=2") == ("x", {"a": [[1]], "b": 2})


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--time", "nan"], r"--time must be a time in \[0, 600\] s, got nan"),
        (["--time", "inf"], "--time must be"),
        (["--time", "-1"], "--time must be"),
        (["--width", "100000"], r"--width must be in 1..4096"),
        (["--height", "0"], "--height must be"),
    ],
)
def test_render_refuses_bad_arguments_before_building_anything(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["render", *argv, "--out", str(tmp_path / "f.png")]) == 2
    err = _one_line_error(capsys)
    assert re.search(message, err), err
    assert not any(tmp_path.iterdir())


def _fake_suite_file(folder: Path, n: int) -> Path:
    behaviours = ["firm_grasp", "weak_grasp", "bump", "none"]
    doc = {
        "name": "fake-term",
        "version": 0,
        "env_id": "fake_handover:FakeHandOver-v0",
        "env_kwargs": {"step_sleep": 0.01},
        "episodes": [
            {"seed": 5 + i, "env_kwargs": {"behaviours": [behaviours[i % 4]]}} for i in range(n)
        ],
    }
    path = folder / "term.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("workers", [1, 2])
def test_sigterm_stops_a_benchmark_like_ctrl_c_and_it_resumes(tmp_path: Path, workers: int) -> None:
    suite_path = _fake_suite_file(tmp_path, 10)
    out = tmp_path / "out"
    results = out / "fake-term" / "oracle.jsonl"
    code = (
        "import sys; sys.path[:0] = [sys.argv[1]]; import fake_handover; "
        "from handover_gym.evaluation.cli import main; raise SystemExit(main(sys.argv[2:]))"
    )
    argv = ["benchmark", "--suite", str(suite_path), "--policies", "oracle"]
    argv += ["--out", str(out), "--workers", str(workers), "--no-progress"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(TESTS / "policies"), *argv],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
        env=env,
    )
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            if results.exists() and len(results.read_bytes().splitlines()) >= 3:
                break
            time.sleep(0.02)
        else:
            pytest.fail("the run did not start")
        proc.send_signal(signal.SIGTERM)  # the parent only, as `kill PID` does
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == EXIT_TERMINATED, err
    assert "Traceback" not in err, err
    assert "run the same command to resume" in err
    done = sorted(r.episode_index for r in read_results(results)[1])
    assert 2 <= len(done) < 10 and len(set(done)) == len(done)
    summary = run_suite(load_suite(suite_path), "oracle", results, progress=False)
    assert summary.n_resumed == len(done)
    assert sorted(r.episode_index for r in read_results(results)[1]) == list(range(10))
