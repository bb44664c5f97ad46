"""Every docstring example of the package runs: ``doctest`` over every module of
``handover_gym`` (the subpackages are top-level folders, so pytest's ``--doctest-modules``
would import them under the wrong names)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

SUBPACKAGES = ("trajectories", "detectors", "envs", "policies", "evaluation")


def package_modules() -> list[str]:
    """Names of every module of the package, subpackages included."""
    names = []
    for sub in SUBPACKAGES:
        package = importlib.import_module(f"handover_gym.{sub}")
        names.append(package.__name__)
        for info in pkgutil.walk_packages(package.__path__, prefix=f"{package.__name__}."):
            names.append(info.name)
    return sorted(names)


MODULES = package_modules()


def test_every_subpackage_is_walked() -> None:
    assert {"handover_gym.envs.scenario", "handover_gym.evaluation.runner"} <= set(MODULES)
    assert len(MODULES) > 60


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str) -> None:
    module = importlib.import_module(name)
    failed, _ = doctest.testmod(module, report=True)
    assert failed == 0, f"{name}: {failed} doctest example(s) failed (see the output above)"
