"""The hand-over core imports nothing from the squeeze sub-packages (they name it by string only:
the Squeeze-v0 registration and the CLI's ``squeeze-study`` command)."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

#: The squeeze sub-packages, apart from the hand-over core.
SQUEEZE_PACKAGES = (
    "handover_gym.envs.squeeze",
    "handover_gym.detectors.haptic",
    "handover_gym.evaluation.squeeze",
)
LAYERS = ("trajectories", "detectors", "envs", "policies", "evaluation")


def _imported(tree: ast.Module, package: str) -> list[str]:
    """Absolute names of every module an AST imports (relative imports resolved)."""
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            names += [base, *(f"{base}.{a.name}" for a in node.names)]
    return names


@pytest.mark.parametrize("layer", LAYERS)
def test_the_core_does_not_import_the_squeeze_subpackages(layer: str) -> None:
    root = Path(importlib.import_module(f"handover_gym.{layer}").__path__[0])
    inside = [Path(importlib.import_module(p).__path__[0]) for p in SQUEEZE_PACKAGES]
    offenders = []
    for path in sorted(root.rglob("*.py")):
        if any(path.is_relative_to(d) for d in inside):
            continue
        rel = path.relative_to(root).with_suffix("")
        module = ".".join(("handover_gym", layer, *rel.parts))
        package = (
            module.rsplit(".", 1)[0] if rel.name != "__init__" else module[: -len(".__init__")]
        )
        tree = ast.parse(path.read_text(encoding="utf-8"))
        offenders += [
            f"{path.name}: {name}"
            for name in _imported(tree, package)
            if any(name == p or name.startswith(p + ".") for p in SQUEEZE_PACKAGES)
        ]
    assert offenders == []
