"""Every script CI ships beside the package is at least imported: the benchmarks and the
studies (run from a checkout, not installed), with their docstring examples; and each imports
only the standard library, third-party packages and ``handover_gym``, never another script
(``.ci/check.py``'s import-linter contracts keep the package and the two folders apart)."""

from __future__ import annotations

import ast
import doctest
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "studies"))
from study_loader import ROOT, load_script

FOLDERS = ("benchmarks", "studies")
SCRIPTS = sorted((folder, p.stem) for folder in FOLDERS for p in (ROOT / folder).glob("*.py"))
#: Names a script could use to import another script or folder.
LOCAL_NAMES = {*FOLDERS, *(name for _, name in SCRIPTS)}


def test_every_folder_has_scripts() -> None:
    found = {folder for folder, _ in SCRIPTS}
    assert found == set(FOLDERS)
    assert ("benchmarks", "bench_training") in SCRIPTS
    assert ("studies", "detector_sensitivity") in SCRIPTS


@pytest.mark.parametrize(("folder", "name"), SCRIPTS, ids=[f"{f}/{n}" for f, n in SCRIPTS])
def test_script_imports_and_its_doctests_pass(folder: str, name: str) -> None:
    module = load_script(folder, name)
    assert callable(getattr(module, "main", None)), f"{folder}/{name}.py has no main()"
    failed, _ = doctest.testmod(module, report=True)
    assert failed == 0


@pytest.mark.parametrize(("folder", "name"), SCRIPTS, ids=[f"{f}/{n}" for f, n in SCRIPTS])
def test_script_imports_no_other_script(folder: str, name: str) -> None:
    tree = ast.parse((ROOT / folder / f"{name}.py").read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {alias.name.partition(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{folder}/{name}.py: relative import"
            roots.add((node.module or "").partition(".")[0])
    assert not roots & LOCAL_NAMES, f"{folder}/{name}.py imports {sorted(roots & LOCAL_NAMES)}"
