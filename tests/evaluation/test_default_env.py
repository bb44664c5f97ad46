"""Every suite and command defaults to HandOver-v1 (``docs/design.md``, Versions): one
``DEFAULT_ENV_ID`` in :mod:`handover_gym.envs`, read by each of them; the paper protocol of
``make-dataset`` / ``train-detector`` stays on HandOver-v0, chosen explicitly."""

from __future__ import annotations

import argparse
import inspect
from pathlib import Path
from typing import Any

import pytest

from handover_gym.envs import DEFAULT_ENV_ID, HANDOVER_ENVS
from handover_gym.evaluation import (
    demo,
    detector_data,
    detector_loop,
    detector_train,
    physics_report,
    render,
    suites,
    training,
)

V1 = "handover_gym/HandOver-v1"


def test_the_default_is_v1_and_registered() -> None:
    assert DEFAULT_ENV_ID == V1 and V1 in HANDOVER_ENVS


def test_a_suite_without_an_env_id_plays_v1() -> None:
    raw = {"name": "s", "version": 0, "episodes": [{"seed": 1}]}
    assert suites.Suite.from_dict(raw).env_id == V1
    assert suites.Suite(name="s", version=0, episodes=()).env_id == V1
    assert suites.load_suite(suites.DEFAULT_SUITE).env_id == V1


@pytest.mark.parametrize("module", [render, physics_report, training])
def test_each_commands_env_id_option_defaults_to_v1(module: Any) -> None:
    assert module._parser().parse_args([]).env_id == V1


def test_train_policy_trains_on_v1_by_default() -> None:
    assert inspect.signature(training.train).parameters["env_id"].default == V1


def test_the_demo_plays_v1(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[str] = []

    class Stop(Exception):
        pass

    def make(env_id: str, **kwargs: Any) -> None:
        made.append(env_id)
        raise Stop

    monkeypatch.setattr(demo.gym, "make", make)
    with pytest.raises(Stop):
        demo.main(["--episodes", "1"])
    assert made == [V1]


def test_the_detector_commands_default_to_the_loop_on_v1(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    assert detector_loop.LOOP_ENV_ID == V1
    assert detector_train._parser().parse_args([]).protocol == "loop"
    chosen: list[str] = []

    def loop(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
        chosen.append(args.protocol)
        return 0

    monkeypatch.setattr(detector_data, "_main_loop", loop)
    assert detector_data.main(["--out", str(tmp_path / "d")]) == 0
    assert chosen == ["loop"]


def test_the_paper_protocol_is_v0_by_name() -> None:
    assert detector_data.ENV_ID == "handover_gym/HandOver-v0"
    assert detector_train._parser().parse_args(["--protocol", "paper"]).protocol == "paper"
