"""``handover-gym``: expected errors are one line on stderr and exit code 2, Ctrl-C is 130.

Run in-process through ``main([...])``; the benchmark cases fail before any episode is played.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Iterator
from pathlib import Path

import pytest

from handover_gym.evaluation import cli


def one_line_error(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"handover-gym {command}: error: ")
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["benchmark", "--policies", "magic"], ["magic", "known policies"]),
        (["benchmark", "--suite", "no-such-suite"], ["no-such-suite", "known suites"]),
        (["benchmark", "--policies", "learned:path={tmp}/missing.zip"], ["missing.zip", "exist"]),
        (["benchmark", "--policies", "learned:path={tmp}"], ["not a regular file"]),
        (["benchmark", "--policies", "detector-trigger:threshold=abc"], ["threshold"]),
        (["demo", "--seed", "-1", "--episodes", "1"], ["seed", "-1"]),
    ],
)
def test_bad_invocations_are_one_line_and_exit_2(
    argv: list[str], names: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if argv[0] == "benchmark":
        argv += ["--out", str(tmp_path / "runs"), "--no-progress"]
    assert cli.main(argv) == 2
    line = one_line_error(capsys, argv[0])
    for name in names:
        assert name in line
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").rglob("*.jsonl"))


def test_unknown_command_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["no-such-command"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'no-such-command'" in err and "train-policy" in err


@pytest.fixture
def fake_command(monkeypatch: pytest.MonkeyPatch) -> Iterator[types.ModuleType]:
    """A sub-command whose ``main`` raises what the test sets in ``module.error``."""
    module = types.ModuleType("handover_gym_test_fake_command")

    def main(argv: list[str]) -> int:
        raise module.error

    module.main = main  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(cli.COMMANDS, "fake", (module.__name__, "raises"))
    monkeypatch.delenv("HANDOVER_GYM_TRACEBACK", raising=False)
    yield module


@pytest.mark.parametrize(
    "error",
    [
        ValueError("bad value\nover two lines"),
        FileNotFoundError(2, "No such file or directory", "x.json"),
        IsADirectoryError(21, "Is a directory", "runs/out.jsonl"),
        PermissionError(13, "Permission denied", "/root/x"),
    ],
)
def test_expected_errors_are_one_line(
    fake_command: types.ModuleType, error: Exception, capsys: pytest.CaptureFixture[str]
) -> None:
    fake_command.error = error  # type: ignore[attr-defined]
    assert cli.main(["fake"]) == 2
    line = one_line_error(capsys, "fake")
    assert " ".join(str(error).split()) in line


def test_interrupt_is_130_and_bugs_keep_their_traceback(
    fake_command: types.ModuleType,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fake_command.error = KeyboardInterrupt()  # type: ignore[attr-defined]
    assert cli.main(["fake"]) == cli.EXIT_INTERRUPTED == 130
    assert "interrupted" in capsys.readouterr().err
    for bug in (RuntimeError("a bug"), TypeError("a bug too"), KeyError("a bug as well")):
        fake_command.error = bug  # type: ignore[attr-defined]
        with pytest.raises(type(bug), match="a bug"):
            cli.main(["fake"])
    fake_command.error = ValueError("shown in full")  # type: ignore[attr-defined]
    monkeypatch.setenv("HANDOVER_GYM_TRACEBACK", "1")
    with pytest.raises(ValueError, match="shown in full"):
        cli.main(["fake"])
