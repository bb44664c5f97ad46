"""Tests of the Ray backend of the runner (``run_suite(backend="ray")``, ``--backend ray``).

The fast tests check the refusals and the message when Ray is missing (the import is
monkeypatched away). The slow ones start a local Ray with 2 CPUs (several seconds) and play the
quick suite on the real env: same per-episode results as the serial run, resume and lock as
with the process backend. They are skipped, with the reason, when Ray is not installed.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from handover_gym.evaluation import benchmark
from handover_gym.evaluation.metrics import EpisodeResult
from handover_gym.evaluation.runner import (
    RAY_INSTALL_HINT,
    ResultsLocked,
    import_ray,
    read_results,
    results_lock,
    run_suite,
)
from handover_gym.evaluation.suites import QUICK_SUITE, Suite, load_suite

HAVE_RAY = importlib.util.find_spec("ray") is not None
needs_ray = pytest.mark.skipif(
    not HAVE_RAY, reason='ray is not installed (pip install -e ".[ray]")'
)
POLICY = "detector-trigger"


def strip(rows: list[EpisodeResult]) -> list[dict]:
    """Episode dicts without the wall time, in episode order."""
    out = []
    for r in rows:
        d = r.to_dict()
        d.pop("wall_time")
        out.append(d)
    return sorted(out, key=lambda d: d["episode_index"])


def small_suite(n: int) -> Suite:
    quick = load_suite(QUICK_SUITE)
    return Suite(quick.name, quick.version, quick.episodes[:n], quick.description, quick.env_id)


# -- fast: no Ray started ---------------------------------------------------------------------
@pytest.fixture
def no_ray(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``import ray`` fail as it does when Ray is not installed."""
    monkeypatch.setitem(sys.modules, "ray", None)


def test_missing_ray_says_how_to_install_it(no_ray: None, tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    with pytest.raises(ImportError, match=r"pip install -e \"\.\[ray\]\""):
        import_ray()
    with pytest.raises(ImportError, match="needs Ray"):
        run_suite(small_suite(2), POLICY, out, progress=False, backend="ray")
    assert not out.exists()  # refused before any file is touched


def test_cli_missing_ray_is_a_clean_error(
    no_ray: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = benchmark.main(["--quick", "--backend", "ray", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "needs Ray" in err and RAY_INSTALL_HINT in err
    assert not any(tmp_path.iterdir())


def test_bad_backend_or_address_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.jsonl"
    with pytest.raises(ValueError, match="backend must be one of"):
        run_suite(small_suite(2), POLICY, out, progress=False, backend="dask")
    with pytest.raises(ValueError, match="address is for backend 'ray'"):
        run_suite(small_suite(2), POLICY, out, progress=False, address="auto")
    assert not out.exists()
    assert benchmark.main(["--quick", "--address", "auto", "--out", str(tmp_path)]) == 2
    assert "--address needs --backend ray" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        benchmark.main(["--quick", "--backend", "dask"])


# -- slow: a local Ray with 2 CPUs ------------------------------------------------------------
@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    """A local Ray with 2 CPUs for this module's tests, started the way the runner starts it."""
    ray = pytest.importorskip("ray", reason='ray is not installed (pip install -e ".[ray]")')
    from handover_gym.evaluation.runner import _start_ray

    started = _start_ray(ray, 2, None)
    yield
    if started:
        ray.shutdown()


@needs_ray
@pytest.mark.slow
def test_ray_results_equal_serial_on_the_quick_suite(local_ray: None, tmp_path: Path) -> None:
    suite = load_suite(QUICK_SUITE)
    serial = run_suite(suite, POLICY, tmp_path / "serial.jsonl", progress=False)
    ray_run = run_suite(
        suite, POLICY, tmp_path / "ray.jsonl", progress=False, workers=2, backend="ray"
    )
    assert serial.n_played == ray_run.n_played == len(suite)
    h_serial, a = read_results(tmp_path / "serial.jsonl")
    h_ray, b = read_results(tmp_path / "ray.jsonl")
    assert strip(a) == strip(b)
    assert len({r.episode_index for r in b}) == len(suite)
    for key in ("suite_digest", "env_kwargs", "env_code_digest", "model_digests", "policy"):
        assert h_serial[key] == h_ray[key]


@needs_ray
@pytest.mark.slow
def test_ray_resumes_and_respects_the_lock(local_ray: None, tmp_path: Path) -> None:
    suite = small_suite(6)
    out = tmp_path / "r.jsonl"
    first = run_suite(suite, POLICY, out, progress=False, workers=2, backend="ray", limit=3)
    assert first.n_played == 3
    with out.open("a") as fh:  # a torn line from a killed writer
        fh.write('{"type": "episode", "episode_ind')
    # resumed by the process backend: same file format
    second = run_suite(suite, POLICY, out, progress=False, workers=1, limit=1)
    assert (second.n_resumed, second.n_played) == (3, 1)
    third = run_suite(suite, POLICY, out, progress=False, workers=2, backend="ray")
    assert (third.n_resumed, third.n_played) == (4, 2)
    rows = read_results(out)[1]
    assert sorted(r.episode_index for r in rows) == list(range(6))
    serial = run_suite(suite, POLICY, tmp_path / "s.jsonl", progress=False)
    assert serial.n_played == 6
    assert strip(rows) == strip(read_results(tmp_path / "s.jsonl")[1])
    with results_lock(out), pytest.raises(ResultsLocked):
        run_suite(suite, POLICY, out, progress=False, workers=2, backend="ray")


@needs_ray
@pytest.mark.slow
def test_cli_backend_ray(local_ray: None, tmp_path: Path) -> None:
    args = ["--quick", "--policies", "fixed-delay", "--backend", "ray", "--workers", "2"]
    args += ["--out", str(tmp_path), "--no-progress", "--no-plots"]
    assert benchmark.main(args) == 0
    rows = read_results(tmp_path / QUICK_SUITE / "fixed-delay.jsonl")[1]
    assert len(rows) == len(load_suite(QUICK_SUITE))
