"""The project's checks, in the order a reviewer reads them: lint, format, layers, types,
tests.

The import package ``handover_gym`` is assembled from top-level folders by setuptools
``package-dir``; type checkers and import-linter cannot follow setuptools' editable-install
import hook, so this script copies the five folders' Python files into a temporary
``handover_gym/<folder>`` tree, beside it the scripts of ``studies/`` and ``benchmarks/`` as
packages of the same names (they ship in the repository, not in the package), and checks
that: import-linter's contracts (``[tool.importlinter]`` in ``pyproject.toml``, every import
including those inside functions: the layers, the package importing no script, studies and
benchmarks not importing each other), then mypy over the package and the scripts. Extra
arguments go to pytest.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SUBPACKAGES = ("envs", "detectors", "policies", "trajectories", "evaluation")
#: Folders of scripts run from a checkout, checked as packages of their own.
SCRIPT_FOLDERS = ("studies", "benchmarks")


def run(cmd: list[str], cwd: str | Path = ROOT, **kwargs: object) -> None:
    print("+", " ".join(cmd), flush=True)
    result = subprocess.run(cmd, cwd=cwd, **kwargs)  # type: ignore[call-overload]
    if result.returncode != 0:
        sys.exit(result.returncode)


def main() -> None:
    py = sys.executable
    run([py, "-m", "ruff", "check", "."])
    run([py, "-m", "ruff", "format", "--check", "."])
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp, "handover_gym")
        pkg.mkdir()
        for sub in SUBPACKAGES:
            shutil.copytree(
                ROOT / sub, pkg / sub, ignore=shutil.ignore_patterns("__pycache__", "*.npz")
            )
        for folder in SCRIPT_FOLDERS:
            shutil.copytree(
                ROOT / folder, Path(tmp, folder), ignore=shutil.ignore_patterns("__pycache__")
            )
            Path(tmp, folder, "__init__.py").touch()
        env = {**os.environ, "MYPYPATH": tmp, "PYTHONPATH": tmp}
        config = str(ROOT / "pyproject.toml")
        lint_imports = "import sys; from importlinter.cli import lint_imports_command as c; c()"
        run([py, "-c", lint_imports, config, "--no-cache"], env=env, cwd=tmp)
        mods = [arg for sub in SUBPACKAGES for arg in ("-p", f"handover_gym.{sub}")]
        mods += [arg for folder in SCRIPT_FOLDERS for arg in ("-p", folder)]
        run([py, "-m", "mypy", "--config-file", config, *mods], env=env)
    run([py, "-m", "pytest", *sys.argv[1:]])


if __name__ == "__main__":
    main()
