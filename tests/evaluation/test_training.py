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

from handover_gym.envs.spaces import OBS, OBS_SIZE, Action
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


def test_release_gate_is_off_by_default_as_the_bundled_policy_was_trained() -> None:
    # the bundled card's command must rebuild the bundled policy: no release gate
    bundled = json.loads(card_path(BUNDLED_POLICY).read_text())
    assert bundled.get("release_gate") is None and "--release-gate" not in bundled["command"]
    assert _parser().parse_args([]).release_gate < 0


def test_release_gate_wrapper_holds_releases_until_the_share_passes() -> None:
    env = ActionGates(
        gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True), None, 0.75
    )
    env.reset(seed=0)
    _, _, _, _, info = env.step(Action.RELEASE)  # the robot carries all of it: held
    assert info["release_time"] is None
    free = ActionGates(gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True))
    free.reset(seed=0)
    _, _, _, _, info = free.step(Action.RELEASE)  # no gates: the release goes through
    assert info["release_time"] is not None


def test_stop_gate_wrapper_gates_what_reaches_the_env() -> None:
    env = ActionGates(gym.make(FAKE, behaviours=("firm_grasp",), disable_env_checker=True), 3.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(Action.STOP)  # no force yet: the stop becomes continue
    assert info["stop_time"] is None
    for _ in range(25):  # contact at 0.4 s gives 5 N > 3 N
        _, _, _, _, info = env.step(Action.CONTINUE)
    _, _, _, _, info = env.step(Action.STOP)
    assert info["stop_time"] is not None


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
