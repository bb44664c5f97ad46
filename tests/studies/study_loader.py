"""Import a script of ``studies/`` (or ``benchmarks/``) by path: they are run from a checkout
and are not part of the installed package."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]


def load_script(folder: str, name: str) -> ModuleType:
    """The module of ``<folder>/<name>.py``, imported once (cached in ``sys.modules``)."""
    key = f"_{folder}_{name}"
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, ROOT / folder / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module  # dataclasses and pickle look their module up
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[key]
        raise
    return module


def load_study(name: str) -> ModuleType:
    """The module of ``studies/<name>.py``."""
    return load_script("studies", name)
