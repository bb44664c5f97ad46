"""``train-policy --conditions wide``: the training draw is wider than the suites' and
deterministic per seed (:mod:`handover_gym.evaluation.wide_training`)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs.scenario import Scenario, draw_scenario
from handover_gym.evaluation.loop_draws import NOISE_STD_FACTOR
from handover_gym.evaluation.runner import episode_setup
from handover_gym.evaluation.seeds import seed_range
from handover_gym.evaluation.suites import load_suite
from handover_gym.evaluation.training import _parser, train
from handover_gym.evaluation.wide_training import (
    FAST_HEAVY_SHARE,
    TIMING_FACTOR,
    WideConditions,
    check_conditions,
    draw_wide,
    wrap_conditions,
)
from handover_gym.policies.policy_file import card_path

ENV_ID = "handover_gym/HandOver-v1"


def _fields(s: Scenario) -> tuple[float, float, float]:
    assert s.forces is not None
    return s.forces.load_t50_s, s.forces.grip_rise_s, s.noise.force_std


def test_the_wide_draw_is_wider_than_the_suites() -> None:
    suite_fields = []
    for suite_name in ("standard-v1", "heldout-v1"):
        suite = load_suite(suite_name)
        for ep in suite.episodes:
            _, options = episode_setup(suite.env_id, ep.env_kwargs, ep.seed)
            assert options is not None
            suite_fields.append(_fields(options["scenario"]))
    env = gym.make(ENV_ID, detector=None)
    dist = env.unwrapped.distribution  # type: ignore[attr-defined]
    env.close()
    seeds = seed_range("training").seeds[:400]
    wide, factors, noise = [], [], []
    for seed in seeds:
        scenario, d = draw_wide(draw_scenario(seed, dist), np.random.default_rng([seed, 3]))
        assert d["applied"]
        wide.append(_fields(scenario))
        factors.append(d["load_time_factor"])
        noise.append(d["noise_std_factor"])
    # load-transfer time, grip rise, sensor noise: the 5th and 95th percentiles beyond the
    # suites' at both ends (the extremes are a lognormal's tails, a percentile is not)
    suite_lo, suite_hi = np.percentile(suite_fields, [5, 95], axis=0)
    wide_lo, wide_hi = np.percentile(wide, [5, 95], axis=0)
    assert np.all(wide_lo < suite_lo) and np.all(wide_hi > suite_hi), (wide_lo, suite_lo)
    # the load time scaled by factors down to 0.6 and up to 1.6
    assert wide_lo[0] < 0.9 * suite_lo[0] and wide_hi[0] > 1.1 * suite_hi[0]
    assert TIMING_FACTOR[0] <= min(factors) < 0.65 and 1.5 < max(factors) <= TIMING_FACTOR[1]
    assert NOISE_STD_FACTOR[0] <= min(noise) and max(noise) <= NOISE_STD_FACTOR[1]


def _episode_scenarios(seed: int | None, n: int) -> list[tuple[dict, dict]]:
    env = WideConditions(gym.make(ENV_ID, detector=None))
    out = []
    for i in range(n):
        _, info = env.reset(seed=seed if i == 0 else None)
        out.append((info["scenario"], info["wide_conditions"]))
    env.close()
    return out


def test_the_wide_draw_is_deterministic_per_seed_and_keeps_the_envs_draw() -> None:
    first = _episode_scenarios(17, 2)
    assert first == _episode_scenarios(17, 2)  # seeded, then continued: the same episodes
    assert first[0] != _episode_scenarios(18, 1)[0]
    env = gym.make(ENV_ID, detector=None)
    _, info = env.reset(seed=17)
    own = Scenario.from_dict(info["scenario"]) if isinstance(info["scenario"], dict) else None
    env.close()
    wide = Scenario.from_dict(first[0][0]) if isinstance(first[0][0], dict) else first[0][0]
    drawn = own if own is not None else info["scenario"]
    # the env's own draw for the seed, perturbed: what the suites narrow stays as drawn
    for field in ("behaviour", "speed", "orientation", "obstacle"):
        assert getattr(wide, field) == getattr(drawn, field)
    assert wide.forces.load_t50_s == pytest.approx(  # type: ignore[union-attr]
        drawn.forces.load_t50_s * first[0][1]["load_time_factor"]  # type: ignore[union-attr]
    )


def test_wide_fast_draws_its_share_of_fast_partners_with_the_most_rings() -> None:
    env = wrap_conditions(gym.make(ENV_ID, detector=None), "wide-fast")
    flags = []
    for i in range(60):
        _, info = env.reset(seed=40 if i == 0 else None)
        scenario = info["scenario"]
        scenario = Scenario.from_dict(scenario) if isinstance(scenario, dict) else scenario
        fast_heavy = info["wide_conditions"]["fast_heavy"]
        flags.append(fast_heavy)
        if fast_heavy:
            assert (scenario.speed, scenario.rings) == ("fast", 2)
    env.close()
    assert abs(np.mean(flags) - FAST_HEAVY_SHARE) < 0.2
    with pytest.raises(ValueError, match="wide-fast draws fast partners"):
        wrap_conditions(gym.make(ENV_ID, detector=None, speeds=["slow"]), "wide-fast")


def test_a_given_scenario_is_replayed_unchanged() -> None:
    env = WideConditions(gym.make(ENV_ID, detector=None))
    scenario = draw_scenario(5, env.unwrapped.distribution)  # type: ignore[attr-defined]
    _, info = env.reset(seed=5, options={"scenario": scenario})
    played = info["scenario"]
    assert (Scenario.from_dict(played) if isinstance(played, dict) else played) == scenario
    assert info["wide_conditions"] is None
    env.close()


def test_bad_conditions_are_refused_with_the_allowed_values(tmp_path: Path) -> None:
    with pytest.raises(
        ValueError, match="--conditions must be one of env, wide, wide-fast, got 'wider'"
    ):
        check_conditions("wider")
    with pytest.raises(ValueError, match="--conditions must be one of"):
        train(conditions="wider", out=tmp_path / "p.zip", detector=None, eval_suite=None)
    assert not list(tmp_path.glob("p.*"))
    with pytest.raises(SystemExit):
        _parser().parse_args(["--conditions", "wider"])
    with pytest.raises(ValueError, match="needs a hand-over env"):
        WideConditions(gym.make("CartPole-v1"))


def test_wide_training_records_its_ranges_in_the_card(tmp_path: Path) -> None:
    out = train(
        timesteps=32,
        n_envs=1,
        detector=None,
        net_arch=[8],
        hyperparameters={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
        out=tmp_path / "p.zip",
        checkpoint_freq=0,
        eval_suite=None,
        progress=False,
        conditions="wide",
    )
    card = json.loads(card_path(out).read_text())
    conditions = card["training_conditions"]
    assert conditions["conditions"] == "wide"
    assert conditions["load_time_factor"] == list(TIMING_FACTOR)
    assert conditions["noise_std_factor"] == list(NOISE_STD_FACTOR)
