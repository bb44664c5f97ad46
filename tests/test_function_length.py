"""No function of the package, the studies or the benchmarks is longer than about
:data:`MAX_LINES` lines (``def`` to its last line, docstring included), except the numerical
kernels (:data:`KERNELS`, ``docs/design.md``'s style notes). The list names functions that are
over the limit today: an entry whose function was split, renamed or removed fails too, so the
list only shrinks."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("envs", "trajectories", "detectors", "policies", "evaluation", "studies", "benchmarks")
MAX_LINES = 80

#: Numerical kernels, exempt: one loop over arrays that reads as its paper's algorithm, with
#: its state in locals; split, the state would travel through every helper's arguments.
KERNELS = frozenset(
    {
        "detectors/rvm.py::_binary_rvm_steps",
        "detectors/rvm.py::fit_binary_rvms",
        "detectors/wavelet_plan.py::DetectorPlan._build_plan",
    }
)


def _lengths(path: Path) -> dict[str, int]:
    """Every function of ``path`` by qualified name (``Class.method``, ``outer.inner``): its
    length in lines."""
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    assert child.end_lineno is not None
                    out[name] = child.end_lineno - child.lineno + 1
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(path.read_text(encoding="utf-8")), "")
    return out


def _all_lengths() -> dict[str, int]:
    found: dict[str, int] = {}
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            found.update({f"{rel}::{name}": n for name, n in _lengths(path).items()})
    return found


LENGTHS = _all_lengths()


def test_the_folders_are_read() -> None:
    assert {key.split("/")[0] for key in LENGTHS} == set(FOLDERS)


def test_no_function_is_over_the_limit() -> None:
    long = {k: n for k, n in LENGTHS.items() if n > MAX_LINES and k not in KERNELS}
    assert not long, (
        f"functions over {MAX_LINES} lines (split them into helpers that each do one thing): "
        + ", ".join(f"{k} ({n})" for k, n in sorted(long.items()))
    )


@pytest.mark.parametrize("key", sorted(KERNELS))
def test_every_exemption_is_still_needed(key: str) -> None:
    assert key in LENGTHS, f"{key} no longer exists: take it off the list"
    assert LENGTHS[key] > MAX_LINES, (
        f"{key} is {LENGTHS[key]} lines now, within the limit: take it off the list"
    )
