"""``handover-gym train-policy --sweep FILE``: sweep files, the table of trials, Ray Tune trials.

The fast tests need no Ray: strict validation of the sweep file, the expansion of the grid into
trials, the single-run command each trial records, the table's order and files (from made-up
trial results), and the command line's refusals (conflicting options, Ray missing). The slow
one runs a 2-trial sweep (256 steps each, scored on a 2-episode suite) on a local Ray with 2
CPUs and checks the table against the trials' own cards.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

from handover_gym.evaluation import sweep as sweep_mod
from handover_gym.evaluation.suites import QUICK_SUITE, Suite, load_suite, save_suite
from handover_gym.evaluation.sweep import (
    FORMAT,
    TABLE_FORMAT,
    TUNE_INSTALL_HINT,
    TrialRow,
    load_sweep,
    parse_sweep,
    run_sweep,
    sort_trials,
    trial_command,
    write_table,
)
from handover_gym.evaluation.training import ALGO_CLASSES, DEFAULTS, _parser, main, train
from handover_gym.policies.policy_file import card_path

HAVE_TUNE = importlib.util.find_spec("ray") is not None and importlib.util.find_spec("pandas")


def doc(**changes: Any) -> dict[str, Any]:
    """A valid sweep document with ``changes`` applied (a value of ``...`` removes the key)."""
    base: dict[str, Any] = {
        "format": FORMAT,
        "algo": "ppo",
        "timesteps": 20_000,
        "eval_suite": "quick",
        "grid": {"seed": [0, 1], "learning_rate": [3e-4, 1e-3], "n_steps": [256, 512]},
        "max_concurrent": 2,
    }
    base.update(changes)
    return {k: v for k, v in base.items() if v is not ...}


def parse(d: dict[str, Any]) -> sweep_mod.Sweep:
    return parse_sweep(d, ALGO_CLASSES, DEFAULTS)


def write(folder: Path, d: Any, name: str = "s.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(d))
    return path


# -- the sweep file -------------------------------------------------------------------------
def test_grid_expands_in_file_order_over_the_defaults() -> None:
    s = parse(doc(hyperparameters={"n_epochs": 3}, net_arch=[16], stop_gate=None))
    assert len(s.points) == 8 and s.max_concurrent == 2
    assert s.points[0] == {"seed": 0, "learning_rate": 3e-4, "n_steps": 256}
    assert s.points[1] == {"seed": 0, "learning_rate": 3e-4, "n_steps": 512}  # last key fastest
    assert s.points[7] == {"seed": 1, "learning_rate": 1e-3, "n_steps": 512}
    kwargs = s.trial_kwargs(5)
    assert kwargs["seed"] == 1 and kwargs["net_arch"] == [16] and kwargs["stop_gate"] is None
    assert kwargs["hyperparameters"] == {
        **DEFAULTS["ppo"],
        "n_epochs": 3,
        "learning_rate": 3e-4,
        "n_steps": 512,
    }
    assert "detector" not in kwargs and "env_id" not in kwargs  # train's own defaults stay


def test_grid_of_net_arch_and_a_fixed_seed() -> None:
    s = parse(doc(seed=7, grid={"net_arch": [[8], [16, 16]]}, algo="dqn"))
    assert [s.trial_kwargs(i)["net_arch"] for i in range(2)] == [[8], [16, 16]]
    assert {s.trial_kwargs(i)["seed"] for i in range(2)} == {7}
    assert s.trial_kwargs(0)["hyperparameters"] == DEFAULTS["dqn"]


@pytest.mark.parametrize(
    ("d", "message"),
    [
        ([1, 2], "JSON object"),
        (doc(grids={}), r"unknown key\(s\) 'grids'"),
        (doc(timesteps=...), r"missing key\(s\) 'timesteps'"),
        (doc(format="handover-gym/suite"), "format must be"),
        (doc(algo="a2c"), "algo must be one of dqn, ppo, got 'a2c'"),
        (doc(timesteps=0), "timesteps must be an integer >= 1, got 0"),
        (doc(timesteps=1e4), "timesteps must be an integer"),
        (doc(timesteps=True), "timesteps must be an integer"),
        (doc(grid={}), "grid must be a non-empty JSON object"),
        (doc(grid=[["seed", [0]]]), "grid must be a non-empty JSON object"),
        (doc(grid={"seed": []}), r"grid\['seed'\] must be a non-empty list"),
        (doc(grid={"seed": 0}), r"grid\['seed'\] must be a non-empty list"),
        (doc(grid={"seed": [0, -1]}), r"grid\['seed'\] must be an integer >= 0, got -1"),
        (doc(grid={"seed": [0, 0]}), "repeats a value"),
        (doc(grid={"lr": [0.1]}), "'lr' is not a hyper-parameter of ppo; known: batch_size"),
        (doc(grid={"buffer_size": [10]}), "'buffer_size' is not a hyper-parameter of ppo"),
        (doc(grid={"n_steps": [256.5]}), "n_steps takes an integer, got 256.5"),
        (doc(grid={"n_steps": ["256"]}), "n_steps takes an integer"),
        (doc(grid={"learning_rate": ["fast"]}), "learning_rate takes a finite number"),
        (doc(grid={"target_kl": [[0.1]]}), "target_kl takes a JSON scalar"),
        (doc(grid={"policy_kwargs": [None]}), "'policy_kwargs' is not a hyper-parameter"),
        (doc(grid={"net_arch": [[8, 0]]}), "must be a non-empty list of integers >= 1"),
        (doc(hyperparameters={"n_step": 5}), "hyperparameters: 'n_step' is not"),
        (doc(hyperparameters=[1]), "hyperparameters must be a JSON object"),
        (doc(max_concurrent=0), "max_concurrent must be an integer >= 1"),
        (doc(eval_suite=""), "eval_suite must be"),
        (doc(name="a/b"), "name must be"),
        (doc(env_kwargs=[]), "env_kwargs must be a JSON object"),
        (doc(stop_gate=-1), "stop_gate must be null or a finite force >= 0 N"),
        (doc(n_envs=0), "n_envs must be an integer >= 1"),
        (doc(history=0), r"history must be an int in \[1, 16\]"),
        (doc(history="4"), r"history must be an int in \[1, 16\]"),
        (doc(env_id=""), "env_id must be a non-empty string"),
        (doc(grid={"seed": list(range(101)), "n_steps": list(range(1, 101))}), "above the limit"),
    ],
)
def test_bad_sweep_files_are_refused_with_the_key_and_value(d: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse(d)


def test_load_names_the_file_bounds_its_size_and_takes_its_stem(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path, doc(), "lr-grid.json")
    assert load_sweep(path, ALGO_CLASSES, DEFAULTS).name == "lr-grid"
    assert load_sweep(write(tmp_path, doc(name="x")), ALGO_CLASSES, DEFAULTS).name == "x"
    with pytest.raises(ValueError, match=r"sweep file '.*bad.json': unknown key"):
        load_sweep(write(tmp_path, doc(extra=1), "bad.json"), ALGO_CLASSES, DEFAULTS)
    with pytest.raises(ValueError, match="not valid JSON"):
        (tmp_path / "t.json").write_text("{")
        load_sweep(tmp_path / "t.json", ALGO_CLASSES, DEFAULTS)
    monkeypatch.setattr(sweep_mod, "MAX_SWEEP_BYTES", 64)
    with pytest.raises(ValueError, match="above the limit of 64"):
        load_sweep(path, ALGO_CLASSES, DEFAULTS)


def test_a_suite_path_is_made_absolute(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    s = parse(doc(eval_suite="suites/held.json"))
    assert s.eval_suite == str(tmp_path / "suites" / "held.json")


def test_each_trial_records_the_single_run_command_that_trains_it_again() -> None:
    s = parse(
        doc(
            detector=None, env_kwargs={"a": 1}, net_arch=[8, 8], stop_gate=None, n_envs=2, history=4
        )
    )
    kwargs = s.trial_kwargs(3)
    assert kwargs["history"] == 4
    cmd = trial_command(kwargs, Path("runs/t/trial_0003/policy.zip"))
    args = _parser().parse_args(cmd)
    assert (args.algo, args.timesteps, args.seed, args.n_envs) == ("ppo", 20_000, 0, 2)
    assert args.detector == "" and json.loads(args.env_kwargs) == {"a": 1}
    assert args.net_arch == "8,8" and args.stop_gate < 0 and args.eval_suite == "quick"
    assert args.history == 4
    assert args.out == "runs/t/trial_0003/policy.zip" and args.checkpoint_freq == 0
    given = {k: json.loads(v) for k, _, v in (item.partition("=") for item in args.set)}
    assert given == kwargs["hyperparameters"]


# -- the table ------------------------------------------------------------------------------
def rows() -> list[TrialRow]:
    return [
        TrialRow("trial_0000", {"seed": 0}, 0.5, 0.1, 0.40, 10.0, "a.zip"),
        TrialRow("trial_0001", {"seed": 1}, 0.75, 0.2, 0.50, 11.0, "b.zip"),
        TrialRow("trial_0002", {"seed": 2}, 0.75, 0.1, None, 12.0, "c.zip"),
        TrialRow("trial_0003", {"seed": 3}, 0.75, 0.1, 0.30, 13.0, "d.zip"),
        TrialRow("trial_0004", {"seed": 4}, None, None, None, None, None, "boom\nline 2"),
        TrialRow("trial_0005", {"seed": 5}, 0.75, 0.1, 0.35, 9.0, "f.zip"),
    ]


def test_trials_sort_by_success_then_false_positives_then_delay() -> None:
    order = [r.trial[-1] for r in sort_trials(rows())]
    assert order == ["3", "5", "2", "1", "0", "4"]  # no release after every delay; failed last


def test_table_is_written_best_first_as_markdown_and_json(tmp_path: Path) -> None:
    s = parse(doc(grid={"seed": [0, 1, 2, 3, 4, 5]}))
    md, js = write_table(list(reversed(rows())), s, tmp_path / "t")
    table = json.loads(js.read_text())
    assert table["format"] == TABLE_FORMAT and table["sweep"] == "sweep"
    assert table["grid"] == {"seed": [0, 1, 2, 3, 4, 5]}
    assert [TrialRow(**r) for r in table["trials"]] == sort_trials(rows())
    lines = [x for x in md.read_text().splitlines() if x.startswith("| ") and "trial_" in x]
    assert [x.split(" | ")[1] for x in lines] == [r.trial for r in sort_trials(rows())]
    assert lines[0] == "| 1 | trial_0003 | seed=3 | 0.750 | 0.100 | 0.300 | 13.0 | `d.zip` |"
    assert lines[2].split(" | ")[5] == "-" and lines[-1].endswith("failed: boom |")
    assert not list((tmp_path / "t").glob("*.tmp*"))


# -- the command line -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--seed", "0"], "--sweep sets --seed from the file"),
        (["--algo", "ppo", "--set", "n_steps=8"], "--sweep sets --algo, --set from the file"),
        (["--timesteps", "60000"], "--timesteps"),  # the default value, given: still refused
        (["--eval-suite", ""], "--eval-suite"),
        (["--out", "x.zip"], "--out with --sweep is a folder"),
    ],
)
def test_cli_refuses_options_the_file_sets(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, doc())
    assert main(["--sweep", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_cli_bad_file_and_address_alone(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--sweep", str(write(tmp_path, doc(grid={})))]) == 2
    assert "grid must be a non-empty" in capsys.readouterr().err
    assert main(["--address", "auto", "--out", str(tmp_path / "p.zip")]) == 2
    assert capsys.readouterr().err.strip().endswith("--address needs --sweep")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_cli_without_ray_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.setitem(sys.modules, "ray.tune", None)
    path = write(tmp_path, doc())
    assert main(["--sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "needs Ray Tune" in err
    assert TUNE_INSTALL_HINT in err and not (tmp_path / "out").exists()


# -- a real sweep ---------------------------------------------------------------------------
def train_noting_the_folder(**kwargs: Any) -> Path:
    """``train``, then the trial's working folder written beside its policy."""
    path = train(**kwargs)
    (path.parent / "cwd.txt").write_text(os.getcwd())
    return path


@pytest.mark.slow  # ~45-60 s: a local Ray, two PPO trainings of 256 steps, 2 episodes each
@pytest.mark.skipif(not HAVE_TUNE, reason=f"Ray Tune is not installed ({TUNE_INSTALL_HINT})")
def test_two_trial_sweep_on_a_local_ray_writes_the_table_of_its_trials(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ray

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("RAY_CHDIR_TO_TRIAL_DIR", raising=False)

    quick = load_suite(QUICK_SUITE)
    suite = tmp_path / "two.json"
    save_suite(Suite("two", 0, quick.episodes[:2], "2 quick episodes", quick.env_id), suite)
    s = parse(
        doc(
            timesteps=256,
            n_envs=1,
            net_arch=[8],
            eval_suite=str(suite),
            hyperparameters={"batch_size": 64, "n_epochs": 1},
            grid={"seed": [0], "n_steps": [64, 128]},
            name="tiny",
        )
    )
    out = tmp_path / "sweep"
    from ray import cloudpickle  # this test module is no importable module in Ray's workers

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        got = run_sweep(s, out, train_noting_the_folder, num_cpus=2)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert not ray.is_initialized()  # the Ray started for the sweep is shut down
    assert "RAY_CHDIR_TO_TRIAL_DIR" not in os.environ  # set for the trials only
    assert sorted(r.trial for r in got) == ["trial_0000", "trial_0001"]
    assert all(r.error is None for r in got) and got == sort_trials(got)
    table = json.loads((out / "trials.json").read_text())
    assert [TrialRow(**r) for r in table["trials"]] == got
    for r in got:
        index = int(r.trial[-4:])
        assert r.params == s.points[index]
        assert r.zip == str(out.resolve() / r.trial / "policy.zip")
        card = json.loads(card_path(Path(r.zip)).read_text())
        assert card["seed"] == 0 and card["net_arch"] == [8] and card["n_envs"] == 1
        assert card["hyperparameters"]["n_steps"] == s.points[index]["n_steps"]
        assert card["command"][2:] == trial_command(s.trial_kwargs(index), Path(r.zip))
        ev = card["evaluation"]
        assert ev["suite"] == "two" and ev["n"] == 2
        assert (r.success, r.false_positive_release, r.median_release_delay) == (
            ev["success"],
            ev["false_positive_release"],
            ev["median_release_delay"],
        )
        assert r.training_time_s == card["training_time_s"]
        assert (out / r.trial / "cwd.txt").read_text() == str(tmp_path)  # not Tune's folder
    assert (out / "ray" / "tiny").is_dir()  # Tune's own records, under --out
    # a trial is the single run of its arguments: the same weights, trained in this process
    direct = train(
        **{**s.trial_kwargs(1), "eval_suite": None},
        out=tmp_path / "direct.zip",
        checkpoint_freq=0,
        progress=False,
    )
    trial_card = json.loads(card_path(out / "trial_0001" / "policy.zip").read_text())
    assert json.loads(card_path(direct).read_text())["weights"] == trial_card["weights"]
    with pytest.raises(ValueError, match="holds a sweep already"):
        run_sweep(s, out, train, num_cpus=2)
