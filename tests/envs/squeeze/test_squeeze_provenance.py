"""The hand-over, Receive and squeeze env-code digests cover the file sets they name."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from handover_gym.envs import provenance
from handover_gym.envs.squeeze import provenance as squeeze_provenance


@pytest.fixture
def envs_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the envs package's digested files, with both digests pointed at it."""
    root = tmp_path / "envs"
    squeeze_files = squeeze_provenance.squeeze_code_files()
    for f in {*provenance.receive_code_files(), *squeeze_files}:
        target = root / f.relative_to(provenance.ENVS_ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, target)
    monkeypatch.setattr(provenance, "ENVS_ROOT", root)
    monkeypatch.setattr(squeeze_provenance, "SQUEEZE_ROOT", root / "squeeze")
    return root


def test_file_sets_are_disjoint_and_name_the_right_files() -> None:
    handover = set(provenance.env_code_files())
    squeeze = set(squeeze_provenance.squeeze_code_files())
    assert handover and squeeze and not handover & squeeze
    assert {"judge.py", "scenario.py", "spaces.py", "handover.xml"} <= {f.name for f in handover}
    assert {"squeeze_v0.py", "model.py", "foams.tsv", "squeeze_flex.xml"} <= {
        f.name for f in squeeze
    }
    assert all("squeeze" not in f.relative_to(provenance.ENVS_ROOT).parts for f in handover)


def test_editing_a_squeeze_file_leaves_the_handover_digest(envs_copy: Path) -> None:
    handover, squeeze = provenance.env_code_digest(), squeeze_provenance.squeeze_code_digest()
    foams = envs_copy / "squeeze" / "data" / "ctu-squeeze" / "foams.tsv"
    foams.write_text(foams.read_text() + "\n")
    env = envs_copy / "squeeze" / "squeeze_v0.py"
    env.write_text(env.read_text() + "\n# edited\n")
    assert provenance.env_code_digest() == handover
    assert squeeze_provenance.squeeze_code_digest() != squeeze


def test_editing_a_handover_file_leaves_the_squeeze_digest(envs_copy: Path) -> None:
    handover, squeeze = provenance.env_code_digest(), squeeze_provenance.squeeze_code_digest()
    judge = envs_copy / "judge.py"
    judge.write_text(judge.read_text() + "\n# edited\n")
    assert provenance.env_code_digest() != handover
    assert squeeze_provenance.squeeze_code_digest() == squeeze


def test_receive_only_files_are_in_receives_set_only() -> None:
    handover = {f.name for f in provenance.env_code_files()}
    receive = {f.name for f in provenance.receive_code_files()}
    only = {"giver.py", "receive.py", "receive_judge.py", "receive_scenario.py"}
    assert only <= receive - handover and handover < receive


def test_editing_the_giver_leaves_the_handover_digest(envs_copy: Path) -> None:
    handover, receive = provenance.env_code_digest(), provenance.receive_code_digest()
    giver = envs_copy / "giver.py"
    giver.write_text(giver.read_text() + "\n# edited\n")
    assert provenance.env_code_digest() == handover
    assert provenance.receive_code_digest() != receive


def test_editing_a_shared_file_moves_both_digests(envs_copy: Path) -> None:
    handover, receive = provenance.env_code_digest(), provenance.receive_code_digest()
    scene = envs_copy / "assets" / "handover.xml"
    scene.write_text(scene.read_text() + "\n<!-- edited -->\n")
    assert provenance.env_code_digest() != handover
    assert provenance.receive_code_digest() != receive


def test_the_copy_digests_as_the_package(envs_copy: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The digests depend on relative paths and contents only, so the copy matches."""
    copied = provenance.env_code_digest(), squeeze_provenance.squeeze_code_digest()
    monkeypatch.setattr(provenance, "ENVS_ROOT", Path(provenance.__file__).resolve().parent)
    squeeze_root = Path(squeeze_provenance.__file__).resolve().parent
    monkeypatch.setattr(squeeze_provenance, "SQUEEZE_ROOT", squeeze_root)
    assert copied == (provenance.env_code_digest(), squeeze_provenance.squeeze_code_digest())
