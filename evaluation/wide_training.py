"""``train-policy --conditions wide``: training episodes drawn wider than the suites.

The suites play scenarios the env draws (:func:`~handover_gym.envs.scenario.draw_scenario`
with a suite's narrowing). :class:`WideConditions` trains on wider ones: each episode's
scenario is the one the env draws, then perturbed with
:func:`~handover_gym.envs.scenario.perturb_scenario` (the one place a scenario is perturbed,
also behind the detector's domain randomisation,
:func:`~handover_gym.evaluation.loop_draws.randomise_scenario`) and passed as
``reset(options={"scenario": ...})``:

* the partner's load-transfer times (10 / 50 / 90 %, one factor, so their order holds), its
  grip rise and its touch-to-grip time, each times a factor drawn log-uniformly in
  :data:`TIMING_FACTOR`: below 1 a partner faster than the suites' fast one, above 1 slower
  than their slow one;
* its peak grip ratio times a factor drawn log-uniformly in :data:`PEAK_GRIP_FACTOR` (the peak
  per pad stays capped, :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`);
* the bronze rings drawn uniformly over :data:`~handover_gym.envs.spaces.RINGS` (a calibrated
  partner's grip and pull follow the new weight);
* the sensor's white-noise std times a factor drawn log-uniformly in
  :data:`~handover_gym.evaluation.loop_draws.NOISE_STD_FACTOR` (the detector's domain
  randomisation's range).

A combination the scenario refuses as unphysical is drawn again, at most
:data:`~handover_gym.evaluation.loop_draws.MAX_REDRAWS` times, then the env's own draw is
played (``info["wide_conditions"]["applied"]`` is False). The draws are deterministic per
seed: ``reset(seed=s)`` draws the scenario ``reset(seed=s)`` would play and the factors from
``numpy.random.default_rng([s, WIDE_STREAM])``; a reset without a seed continues both (the
env's own generator for the scenario, the wrapper's for the factors). The policy card
records the ranges (:func:`conditions_card`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np

from handover_gym.envs.scenario import Scenario, draw_scenario, perturb_scenario
from handover_gym.envs.spaces import RINGS
from handover_gym.evaluation.loop_draws import MAX_REDRAWS, NOISE_STD_FACTOR

__all__ = [
    "CONDITIONS",
    "FAST_HEAVY_SHARE",
    "PEAK_GRIP_FACTOR",
    "TIMING_FACTOR",
    "WIDE_STREAM",
    "WideConditions",
    "check_conditions",
    "conditions_card",
    "draw_wide",
    "wrap_conditions",
]

#: ``--conditions`` values: ``env``, the env's own draw (the suites' distribution); ``wide``,
#: :class:`WideConditions`; ``wide-fast``, the same with :data:`FAST_HEAVY_SHARE` of the
#: episodes drawn as a fast partner taking the heaviest object.
CONDITIONS: tuple[str, ...] = ("env", "wide", "wide-fast")
#: ``wide-fast``: the share of episodes whose base draw is narrowed to a fast partner and
#: whose rings are the most (:data:`~handover_gym.envs.spaces.RINGS`), before the factors.
FAST_HEAVY_SHARE = 0.5
#: Factor on the partner's load-transfer times, grip rise and touch-to-grip time
#: (log-uniform, one draw each).
TIMING_FACTOR: tuple[float, float] = (0.6, 1.6)
#: Factor on the partner's peak grip ratio (log-uniform).
PEAK_GRIP_FACTOR: tuple[float, float] = (0.6, 1.6)
#: Sub-stream of a reset seed for the factors (the loop recordings use 1 and 2).
WIDE_STREAM = 3


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(math.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1]))))


def draw_wide(
    scenario: Scenario, rng: np.random.Generator, rings: int | None = None
) -> tuple[Scenario, dict[str, Any]]:
    """``scenario`` drawn wider (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A HandOver-v1 scenario (with a partner force profile).
    rng : numpy.random.Generator
        The factors' generator.
    rings : int, optional
        The rings instead of a uniform draw over :data:`~handover_gym.envs.spaces.RINGS`.

    Returns
    -------
    Scenario
        Accepted by the constructors (physically consistent).
    dict
        The factors and rings drawn (JSON-ready), ``redraws`` (refused draws) and ``applied``
        (False if every draw was refused and ``scenario`` is returned).

    >>> from handover_gym.envs.scenario import ScenarioDistribution
    >>> s = draw_scenario(7, ScenarioDistribution.create(calibrated_partner=True))
    >>> wide, d = draw_wide(s, np.random.default_rng(0))
    >>> d["applied"], wide == draw_wide(s, np.random.default_rng(0))[0]
    (True, True)
    """
    if scenario.forces is None:
        raise ValueError("draw_wide needs a HandOver-v1 scenario (forces is None)")
    for redraws in range(MAX_REDRAWS):
        d: dict[str, Any] = {
            "load_time_factor": _log_uniform(rng, TIMING_FACTOR),
            "grip_rise_factor": _log_uniform(rng, TIMING_FACTOR),
            "contact_to_grip_factor": _log_uniform(rng, TIMING_FACTOR),
            "peak_grip_factor": _log_uniform(rng, PEAK_GRIP_FACTOR),
            "rings": int(rng.choice(RINGS)) if rings is None else int(rings),
            "noise_std_factor": _log_uniform(rng, NOISE_STD_FACTOR),
        }
        try:
            out = perturb_scenario(scenario, **d)
        except ValueError:
            continue
        return out, {**d, "redraws": redraws, "applied": True}
    return scenario, {"redraws": MAX_REDRAWS, "applied": False}


class WideConditions(gym.Wrapper):
    """Plays every episode of a HandOver-v1 env on a scenario drawn wider (module docstring).

    ``reset(options={"scenario": ...})`` replays the given scenario unchanged. ``info`` of a
    reset carries ``wide_conditions``: the draws of :func:`draw_wide` (None on a replay).
    ``fast_heavy_share`` of the episodes (``wide-fast``: :data:`FAST_HEAVY_SHARE`) have
    their base draw narrowed to a fast partner and the most rings (``fast_heavy`` in the
    draws); the choice comes from the factors' generator, first.
    """

    def __init__(self, env: gym.Env, fast_heavy_share: float = 0.0) -> None:
        super().__init__(env)
        dist = getattr(env.unwrapped, "distribution", None)
        if dist is None:
            raise ValueError(
                f"--conditions wide needs a hand-over env (with a scenario distribution), "
                f"got {env.unwrapped!r}"
            )
        if not 0.0 <= fast_heavy_share <= 1.0:
            raise ValueError(f"fast_heavy_share must be in [0, 1], got {fast_heavy_share!r}")
        if fast_heavy_share > 0 and "fast" not in dist.speeds:
            raise ValueError(
                "--conditions wide-fast draws fast partners, which the env's narrowing leaves "
                f"out (speeds {dist.speeds!r})"
            )
        self.fast_heavy_share = float(fast_heavy_share)
        self._rng = np.random.default_rng()  # until the first seeded reset

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if options is not None and "scenario" in options:
            obs, info = self.env.reset(seed=seed, options=options)
            return obs, {**info, "wide_conditions": None}
        base_env: Any = self.env.unwrapped
        if seed is not None:
            self._rng = np.random.default_rng([int(seed), WIDE_STREAM])
        fast_heavy = bool(self.fast_heavy_share > 0 and self._rng.random() < self.fast_heavy_share)
        dist = base_env.distribution
        if fast_heavy:
            dist = dataclasses.replace(dist, speeds=("fast",))
        base = draw_scenario(int(seed) if seed is not None else base_env.np_random, dist)
        scenario, draws = draw_wide(base, self._rng, rings=max(RINGS) if fast_heavy else None)
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "scenario": scenario})
        return obs, {**info, "wide_conditions": {**draws, "fast_heavy": fast_heavy}}


def check_conditions(conditions: Any) -> str:
    """``conditions`` if it is one of :data:`CONDITIONS`, else ``ValueError`` naming them."""
    if conditions not in CONDITIONS:
        raise ValueError(f"--conditions must be one of {', '.join(CONDITIONS)}, got {conditions!r}")
    return str(conditions)


def wrap_conditions(env: gym.Env, conditions: str) -> gym.Env:
    """``env`` for the training conditions ``conditions`` (:data:`CONDITIONS`)."""
    if check_conditions(conditions) == "env":
        return env
    return WideConditions(env, FAST_HEAVY_SHARE if conditions == "wide-fast" else 0.0)


def conditions_card(conditions: str) -> dict[str, Any]:
    """What the policy card records of the training conditions (JSON-ready)."""
    if check_conditions(conditions) == "env":
        return {"conditions": "env"}
    return {
        "conditions": conditions,
        "fast_heavy_share": FAST_HEAVY_SHARE if conditions == "wide-fast" else 0.0,
        "module": __name__,
        "load_time_factor": list(TIMING_FACTOR),
        "grip_rise_factor": list(TIMING_FACTOR),
        "contact_to_grip_factor": list(TIMING_FACTOR),
        "peak_grip_factor": list(PEAK_GRIP_FACTOR),
        "noise_std_factor": list(NOISE_STD_FACTOR),
        "factors": "log-uniform",
        "rings": list(RINGS),
        "stream": WIDE_STREAM,
    }
