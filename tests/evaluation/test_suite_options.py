"""A suite episode's ``options`` (a whole scenario to replay): validated, in the digest, and
played by the runner instead of the scenario the seed draws."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from handover_gym.envs import HANDOVER_ENVS
from handover_gym.envs.scenario import Scenario
from handover_gym.evaluation.runner import episode_setup, read_results, run_suite
from handover_gym.evaluation.suites import Suite, load_suite, save_suite

ENV_ID = HANDOVER_ENVS[1]
SEED = 900_123


def drawn(seed: int = SEED) -> Scenario:
    """The obstacle-free 'miss' scenario ``seed`` draws on HandOver-v1 (a short episode)."""
    _, options = episode_setup(ENV_ID, {"behaviours": ["miss"], "obstacles": ["none"]}, seed)
    assert options is not None
    return options["scenario"]


def suite_data(options: object) -> dict:
    return {
        "name": "opts",
        "version": 0,
        "env_id": ENV_ID,
        "episodes": [{"seed": SEED, "options": options}],
    }


def test_options_round_trip_and_enter_the_digest(tmp_path: Path) -> None:
    scenario = drawn()
    suite = Suite.from_dict(suite_data({"scenario": scenario.to_dict()}))
    assert suite.episodes[0].options == {"scenario": scenario.to_dict()}
    save_suite(suite, tmp_path / "s.json")
    assert load_suite(tmp_path / "s.json") == suite
    heavier = dataclasses.replace(scenario, rings=(scenario.rings + 1) % 3)
    other = Suite.from_dict(suite_data({"scenario": heavier.to_dict()}))
    plain = Suite.from_dict({**suite_data(None), "episodes": [{"seed": SEED}]})
    assert len({suite.digest, other.digest, plain.digest}) == 3
    assert "options" not in plain.episodes[0].to_dict()  # old suites keep their digests


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ([1], r"episodes\[0\]\.options: must be an object"),
        ({"seed": 3}, r"options: unknown field\(s\) \['seed'\]; known: \['scenario'\]"),
        ({"scenario": {"behaviour": "bump"}}, r"options\.scenario: .*missing fields"),
        ({"scenario": "firm"}, r"options\.scenario: scenario must be a mapping"),
    ],
)
def test_bad_options_name_the_field(options: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Suite.from_dict(suite_data(options))


def test_a_scenario_with_narrowing_is_refused() -> None:
    data = suite_data({"scenario": drawn().to_dict()})
    data["episodes"][0]["env_kwargs"] = {"behaviours": ["bump"]}
    with pytest.raises(ValueError, match=r"options\.scenario is a whole scenario"):
        Suite.from_dict(data)


def test_the_runner_plays_the_suites_scenario(tmp_path: Path) -> None:
    scenario = drawn()
    changed = dataclasses.replace(scenario, rings=(scenario.rings + 1) % 3)
    data = suite_data({"scenario": changed.to_dict()})
    data["episodes"].append({"seed": SEED, "env_kwargs": {"behaviours": ["miss"]}})
    data["episodes"][1]["env_kwargs"]["obstacles"] = ["none"]
    suite = Suite.from_dict(data)
    out = tmp_path / "r.jsonl"
    run_suite(suite, "fixed-delay", out, progress=False)
    header, results = read_results(out)
    by_index = {r.episode_index: r for r in results}
    assert by_index[0].scenario == json.loads(json.dumps(changed.to_dict()))
    assert by_index[1].scenario == json.loads(json.dumps(scenario.to_dict()))
    assert header["suite_digest"] == suite.digest
