"""``handover-gym train-policy``: tiny SB3 runs (net_arch=[8], a few hundred steps) on the fake env.

The trained file is loaded back the safe way (``make_policy("learned", path=...)``: weights
with ``torch.load(weights_only=True)``, the rest from the card) and must act exactly as SB3's
own loader on the same, trusted file.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from handover_gym.envs.spaces import OBS, OBS_SIZE, Action, happened
from handover_gym.evaluation.suites import Suite, save_suite
from handover_gym.evaluation.training import (
    ALGO_CLASSES,
    SUBPROC_START_METHOD,
    ActionGates,
    _parser,
    main,
    train,
)
from handover_gym.policies import make_policy
from handover_gym.policies.learned import BUNDLED_POLICY, gate_release, gate_stop
from handover_gym.policies.policy_file import CARD_VERSION, card_path
from handover_gym.policies.scripted import LOAD_SHARE_GATE

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "policies"))
FAKE = "fake_handover:FakeHandOver-v0"


def fake_suite_file(folder: Path, n: int = 4) -> Path:
    behaviours = ["firm_grasp", "weak_grasp", "bump", "none"]
    suite = Suite.from_dict(
        {
            "name": "fake-training",
            "version": 0,
            "env_id": FAKE,
            "env_kwargs": {},
            "episodes": [
                {"seed": 11 + i, "env_kwargs": {"behaviours": [behaviours[i % 4]]}}
                for i in range(n)
            ],
        }
    )
    path = folder / "fake_suite.json"
    save_suite(suite, path)
    return path


@pytest.mark.parametrize("algo", ["ppo", "dqn"])
def test_train_writes_a_card_that_loads_safely_and_acts_as_sb3(algo: str, tmp_path: Path) -> None:
    params = (
        {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
        if algo == "ppo"
        else {"learning_starts": 50, "buffer_size": 1000, "batch_size": 16}
    )
    out = train(
        algo=algo,
        timesteps=256,
        n_envs=2,
        seed=1,
        detector="fake",
        net_arch=[8],
        hyperparameters=params,
        out=tmp_path / f"tiny_{algo}.zip",
        checkpoint_freq=128,
        checkpoint_dir=tmp_path / "ckpt",
        eval_suite=str(fake_suite_file(tmp_path)) if algo == "ppo" else None,
        progress=False,
        env_id=FAKE,
        release_gate=LOAD_SHARE_GATE,
    )
    card = json.loads(card_path(out).read_text())
    assert card["format_version"] == CARD_VERSION and card["algo"] == algo
    assert card["net_arch"] == [8] and card["seed"] == 1 and card["detector"] == "fake"
    assert card["activation_fn"] == ("tanh" if algo == "ppo" else "relu")
    assert card["hyperparameters"]["batch_size"] == params["batch_size"]
    assert list((tmp_path / "ckpt").glob("*.zip"))
    if algo == "ppo":
        assert card["evaluation"]["suite"] == "fake-training" and card["evaluation"]["n"] == 4
    policy = make_policy("learned", path=out)
    assert policy.card.algo == algo and policy.env_kwargs() == {"detector": "fake"}
    reference = ALGO_CLASSES[algo].load(out, device="cpu")  # our own file: trusted
    obs = np.random.default_rng(0).normal(scale=5.0, size=(64, OBS_SIZE)).astype(np.float32)
    obs[:, OBS.force_peak] = np.abs(obs[:, OBS.force_peak])
    raw, _ = reference.predict(obs, deterministic=True)
    expected = gate_release(gate_stop(raw, obs, 3.0), obs, LOAD_SHARE_GATE)
    assert card["release_gate"] == LOAD_SHARE_GATE
    assert policy.predict(obs)[0].tolist() == expected.tolist()


def test_a_window_policy_trains_loads_and_acts_as_sb3_on_the_window(tmp_path: Path) -> None:
    """``--history 3``: SB3 trains on the window the wrapper builds; the card records one
    frame and 3; the loaded policy, fed frame by frame, acts as SB3's model on the window."""
    from handover_gym.policies.history import ObservationHistory

    out = train(
        timesteps=128,
        n_envs=2,
        seed=1,
        detector="fake",
        net_arch=[8],
        history=3,
        hyperparameters={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        out=tmp_path / "window.zip",
        checkpoint_freq=0,
        eval_suite=None,
        progress=False,
        env_id=FAKE,
    )
    card = json.loads(card_path(out).read_text())
    assert card["history"] == 3 and card["observation_space"]["shape"] == [OBS_SIZE]
    reference = ALGO_CLASSES["ppo"].load(out, device="cpu")  # our own file: trusted
    assert reference.observation_space.shape == (3 * OBS_SIZE,)
    policy = make_policy("learned", path=out)
    policy.reset()
    window = ObservationHistory(3, OBS_SIZE)
    frames = np.random.default_rng(0).normal(scale=5.0, size=(8, OBS_SIZE)).astype(np.float32)
    frames[:, OBS.force_peak] = 10.0  # past the stop gate: the network's own action
    for frame in frames:
        want, _ = reference.predict(window.push(frame), deterministic=True)
        assert int(policy.predict(frame)[0]) == int(want)


@pytest.mark.slow  # ~10 s: starting the workers imports the package in each
def test_subprocess_envs_train_as_the_in_process_ones_and_load(tmp_path: Path) -> None:
    """``--envs 2``: two envs in worker subprocesses, seeded seed + i, the same wrappers.

    The same seed, hyper-parameters and wrappers in this process (``DummyVecEnv``, two envs)
    must give the same policy: the workers see the same seeds and the same stop gate.
    """
    common: dict[str, Any] = {
        "algo": "ppo",
        "timesteps": 256,
        "n_envs": 2,
        "seed": 3,
        "detector": "fake",
        "net_arch": [8],
        "hyperparameters": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        "checkpoint_freq": 0,
        "eval_suite": None,
        "progress": False,
        "env_id": FAKE,
    }
    sub = train(**common, envs=2, out=tmp_path / "sub.zip")
    local = train(**common, envs=1, out=tmp_path / "local.zip")
    card = json.loads(card_path(sub).read_text())
    assert card["n_envs"] == 2 and card["vec_env"] == "SubprocVecEnv"
    assert card["start_method"] == SUBPROC_START_METHOD in ("forkserver", "spawn")
    local_card = json.loads(card_path(local).read_text())
    assert local_card["vec_env"] == "DummyVecEnv" and local_card["start_method"] is None
    policy, reference = make_policy("learned", path=sub), make_policy("learned", path=local)
    obs = np.random.default_rng(1).normal(scale=5.0, size=(64, OBS_SIZE)).astype(np.float32)
    obs[:, OBS.force_peak] = np.abs(obs[:, OBS.force_peak])
    assert policy.predict(obs)[0].tolist() == reference.predict(obs)[0].tolist()
    assert card["weights"]["sha256"] == local_card["weights"]["sha256"]


def test_in_process_default_is_four_envs(tmp_path: Path) -> None:
    out = train(
        timesteps=64,
        detector="fake",
        net_arch=[8],
        hyperparameters={"n_steps": 16, "batch_size": 64, "n_epochs": 1},
        out=tmp_path / "p.zip",
        checkpoint_freq=0,
        eval_suite=None,
        progress=False,
        env_id=FAKE,
    )
    card = json.loads(card_path(out).read_text())
    assert (card["n_envs"], card["vec_env"]) == (4, "DummyVecEnv")


def test_the_bundled_cards_gates_and_window_are_its_commands() -> None:
    # the bundled card's command must rebuild the bundled policy: its release gate and
    # window are the ones the command gives (the defaults: no release gate, one frame)
    bundled = json.loads(card_path(BUNDLED_POLICY).read_text())
    args = _parser().parse_args(bundled["command"][2:])
    assert bundled["release_gate"] == (None if args.release_gate < 0 else args.release_gate)
    assert bundled["history"] == args.history and bundled["stop_gate"] == args.stop_gate
    assert _parser().parse_args([]).release_gate < 0 and _parser().parse_args([]).history == 1


def test_release_gate_wrapper_holds_releases_until_the_share_passes() -> None:
    env = ActionGates(
        gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True), None, 0.75
    )
    env.reset(seed=0)
    _, _, _, _, info = env.step(Action.RELEASE)  # the robot carries all of it: held
    assert not happened(info["release_time"])
    free = ActionGates(gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True))
    free.reset(seed=0)
    _, _, _, _, info = free.step(Action.RELEASE)  # no gates: the release goes through
    assert happened(info["release_time"])


def test_stop_gate_wrapper_gates_what_reaches_the_env() -> None:
    env = ActionGates(gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True), 3.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(Action.STOP)  # no force yet: the stop becomes continue
    assert not happened(info["stop_time"])
    for _ in range(25):  # contact at 0.4 s gives 5 N > 3 N
        _, _, _, _, info = env.step(Action.CONTINUE)
    _, _, _, _, info = env.step(Action.STOP)
    assert happened(info["stop_time"])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--env-kwargs", "[1]"], "JSON object"),
        (["--out", "policy.txt"], r"must end in \.zip"),
        (["--stop-gate", "nan"], "stop_gate"),
        (["--release-gate", "1.5"], "release_gate"),
        (["--timesteps", "0"], ">= 1"),
        (["--set", "novalue"], "KEY=VALUE"),
        (["--envs", "0"], "--envs must be an integer >= 1"),
        (["--envs", "-2"], "--envs must be an integer >= 1"),
        (["--envs", "2", "--n-envs", "3"], "--envs 2 runs one env per subprocess"),
        (["--n-envs", "0"], "--n-envs must be an integer >= 1"),
    ],
)
def test_bad_arguments_fail_before_training(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from handover_gym.evaluation.cli import main as cli

    out = ["--out", str(tmp_path / "p.zip")] if "--out" not in argv else []
    assert cli(["train-policy", *out, *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert re.search(message, err)
    assert not list(tmp_path.glob("*.zip"))
    with pytest.raises(SystemExit):
        main(["--algo", "a2c"])


@pytest.mark.parametrize("envs", [0, -1, 1.5, True, "2"])
def test_train_refuses_a_bad_envs_value(envs: object, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="--envs must be an integer >= 1"):
        train(envs=envs, out=tmp_path / "p.zip", env_id=FAKE)
    assert not list(tmp_path.iterdir())


# -- every input checked before the first step -------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--net-arch", "4097"], r"--net-arch must be 1 to 16 layer sizes in 1..4096"),
        (["--net-arch", "0"], "--net-arch must be"),
        (["--net-arch", "-3"], "--net-arch must be"),
        (["--net-arch", "8,x"], "--net-arch must be comma-separated"),
        (["--net-arch", ",".join(["8"] * 17)], "--net-arch must be 1 to 16"),
        (["--net-arch", "4096,4096"], "parameters, above the limit"),
        (["--eval-suite", "missing.json"], r"--eval-suite: suite file 'missing\.json'"),
        (["--eval-suite", "no-such-suite"], "--eval-suite: unknown suite"),
        (["--set", "n_steps=0"], r"--set n_steps=0: n_steps must be an integer in \[1,"),
        (["--set", "n_epochs=-1"], "n_epochs must be an integer"),
        (["--set", "learning_rate=abc"], r"learning_rate must be a number in \(0, 1\]"),
        (["--set", "gamma=1.5"], "gamma must be a number"),
        (["--set", "batch_size=1"], "at least 2"),
        (["--set", "nosuch=1"], "'nosuch' is not a hyper-parameter of ppo"),
        (["--algo", "dqn", "--set", "buffer_size=1000000000"], "buffer_size must be"),
        (["--seed", "-1"], r"--seed must be an integer in \[0, 2\*\*32\)"),
        (["--history", "0"], r"--history must be an int in \[1, 16\]"),
        (["--grip-floor"], "--grip-floor holds until the release gate's share"),
        (["--grip-floor", "graded"], "--grip-floor holds until the release gate's share"),
        (["--grip-floor", "margin"], "grip_floor must be true, false or one of .*'margin'"),
        (["--release-max-rise", "0.15"], "--release-max-rise must be .* beside a --release-gate"),
        (["--release-max-rise", "2", "--release-gate", "0.75"], "--release-max-rise must be"),
        (["--grip-floor", "--release-gate", "0.75"], "--grip-floor: .* does not command"),
        (["--grip-floor", "graded", "--release-gate", "0.75"], "--grip-floor: .* does not command"),
        (["--history", "17"], r"--history must be an int in \[1, 16\]"),
        (["--env-kwargs", '{"bogus": 1}'], "--env-id .*bogus"),
        (["--env-id", "Nowhere-v9"], "is not a registered Gymnasium id"),
    ],
)
def test_bad_training_inputs_fail_before_any_training(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from handover_gym.evaluation.cli import main as cli

    # once these trained to the end, wrote the zip and card, then failed (or a traceback)
    base = ["--env-id", FAKE, "--detector", "fake", "--timesteps", "64", "--no-progress"]
    base += ["--eval-suite", str(fake_suite_file(tmp_path))] if "--eval-suite" not in argv else []
    base += ["--checkpoint-freq", "0", "--out", str(tmp_path / "p.zip")]
    if "--env-id" in argv:
        base = base[2:]
    assert cli(["train-policy", *base, *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert re.search(message, err), err
    assert not list(tmp_path.glob("p.*")) and not (tmp_path / "runs").exists()


def test_a_missing_detector_fails_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from handover_gym.evaluation.cli import main as cli

    argv = ["train-policy", "--detector", str(tmp_path / "nope"), "--timesteps", "64"]
    assert cli([*argv, "--out", str(tmp_path / "p.zip"), "--eval-suite", ""]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "nope" in err
    assert not list(tmp_path.glob("p.*"))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"eval_suite": "missing.json"}, r"sweep trial 0 .*--eval-suite"),
        ({"detector": "no-such-model"}, "sweep trial 0 .*no-such-model"),
        ({"env_kwargs": {"bogus": 1}}, "sweep trial 0 .*bogus"),
        ({"env_id": "Nowhere-v9"}, "sweep trial 0 .*not a registered"),
        ({"grid": {"n_steps": [64, 0]}}, r"sweep trial 1 \{'n_steps': 0\}"),
    ],
)
def test_a_sweep_with_a_bad_argument_fails_before_any_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], changes: dict, message: str
) -> None:
    sweep = {
        "format": "handover-gym/sweep",
        "algo": "ppo",
        "timesteps": 64,
        "eval_suite": str(fake_suite_file(tmp_path)),
        "env_id": "handover_gym/HandOver-v1",
        "grid": {"seed": [0, 1]},
        **changes,
    }
    path = tmp_path / "s.json"
    path.write_text(json.dumps(sweep))
    assert main(["--sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(message, err), err
    assert not (tmp_path / "out").exists()
