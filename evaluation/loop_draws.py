"""What a loop recording draws per episode: the recording robot and the domain randomisation.

Both draw from generators derived from the episode's scenario seed, so a recording is
reproducible from its seeds alone (:mod:`handover_gym.evaluation.detector_loop` records the
episodes).

**The recording robot** (:class:`RecordingRobot`) acts from ground truth the way
detector-driven robots act, so the windows show the arm tracking, stopping and retracting (all
draws from the episode's own generator, ``numpy.random.default_rng([seed, ROBOT_STREAM])``,
stored in ``robot``):

* :attr:`~handover_gym.envs.spaces.Action.CONTINUE` by default;
* after the first ground-truth collision (an obstacle hit or the partner's bump):
  :attr:`~handover_gym.envs.spaces.Action.STOP` after a reaction drawn in
  :data:`STOP_REACTION_S`; in :data:`RETRACT_PROBABILITY` of those episodes
  :attr:`~handover_gym.envs.spaces.Action.RETRACT` a delay drawn in :data:`RETRACT_DELAY_S`
  after the stop. HandOver-v1 ends an obstacle episode once a stopped arm has rested 0.2 s
  (``collision_handled``), so a retract drawn later than that never happens there; after a
  bump the episode goes on and the retract is seen;
* firm grasps: :attr:`~handover_gym.envs.spaces.Action.RELEASE` when the partner's load share
  (``info["truth"]["load_share"]``) first reaches a level drawn in :data:`RELEASE_SHARE`, in
  :data:`RELEASE_PROBABILITY` of them; the others never release (the partner pulls, then gives
  up: ``timeout``).

**Domain randomisation** (:func:`randomise_scenario`; draws from
``default_rng([seed, RANDOMISATION_STREAM])``, stored in ``randomisation``): the scenario the
env would draw for the seed is perturbed with
:func:`~handover_gym.envs.scenario.perturb_scenario` and passed as ``options={"scenario": ...}``:

* sensor white noise: ``force_std`` and ``torque_std`` times a factor drawn log-uniformly in
  :data:`NOISE_STD_FACTOR`;
* sensor bias: a new constant offset per channel, uniform within :data:`BIAS_COUNTS` counts of
  the ATI Mini45 SI-580-20's resolution (1/4 N, 1/188 N·m for Tx, Ty, 1/376 N·m for Tz:
  :data:`~handover_gym.envs.sensor.MINI45_RESOLUTION`): up to ±0.5 N and ±0.021 / ±0.011 N·m,
  the few tenths of a newton and hundredths of a newton-metre a tared Mini45 drifts by (the
  sensor module models "noise and bias of about one count of its resolution"; two to four counts
  cover a tare some time ago). The v1 robot fits its payload on a static window that includes
  the bias, so part of it ends up in the mass and centre-of-mass estimate, as on a real robot;
* partner timing: the force profile's ``grip_rise_s`` and ``contact_to_grip_s`` each times a
  factor drawn in :data:`TIMING_FACTOR`, and its load-transfer times (``load_t10_s``,
  ``load_t50_s``, ``load_t90_s``, one factor, so their order holds) times a factor in the same
  range: the load ramp is what the wrist sees, and it must not be one simulator's ramp;
* partner force: ``peak_grip_ratio`` times a factor in :data:`GRIP_FORCE_FACTOR`.

The scenario fields derived from the profile are recomputed as
:func:`~handover_gym.envs.scenario.calibrate_partner` derives them (peak grip per pad, the pull's
delay); a combination the constructors refuse is drawn again (at most
:data:`MAX_REDRAWS` times, then the nominal scenario is kept and ``randomisation["redraws"]``
says so).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from handover_gym.envs.scenario import Scenario, perturb_scenario
from handover_gym.envs.sensor import MINI45_RESOLUTION
from handover_gym.envs.spaces import Action

__all__ = [
    "BIAS_COUNTS",
    "GRIP_FORCE_FACTOR",
    "MAX_REDRAWS",
    "NOISE_STD_FACTOR",
    "RANDOMISATION_STREAM",
    "RELEASE_PROBABILITY",
    "RELEASE_SHARE",
    "RETRACT_DELAY_S",
    "RETRACT_PROBABILITY",
    "ROBOT_STREAM",
    "STOP_REACTION_S",
    "TIMING_FACTOR",
    "RecordingRobot",
    "draw_constants",
    "randomise_scenario",
]

#: Recording robot: reaction to the first collision (s, uniform).
STOP_REACTION_S = (0.0, 0.1)
#: Share of collision episodes in which the robot retracts after stopping.
RETRACT_PROBABILITY = 1.0 / 3.0
#: Delay from the stop to the retract (s, uniform).
RETRACT_DELAY_S = (0.3, 1.0)
#: Share of firm-grasp episodes in which the robot releases at all.
RELEASE_PROBABILITY = 0.7
#: Load share at which a releasing robot releases (uniform): early, late and around the KTH
#: giver's 0.616.
RELEASE_SHARE = (0.3, 0.9)
#: Domain randomisation: factor on the sensor's white-noise std (log-uniform).
NOISE_STD_FACTOR = (0.5, 2.0)
#: Domain randomisation: bias per channel, uniform within +- this many counts of the Mini45's
#: resolution (forces, torques).
BIAS_COUNTS = (2.0, 4.0)
#: Domain randomisation: factors on the partner's timing and on its peak grip (uniform).
TIMING_FACTOR = (0.7, 1.4)
GRIP_FORCE_FACTOR = (0.8, 1.25)
#: Draws of the randomisation tried before the nominal scenario is kept.
MAX_REDRAWS = 20
#: Sub-streams of an episode's seed for the robot's and the randomisation's draws.
ROBOT_STREAM = 1
RANDOMISATION_STREAM = 2


def draw_constants() -> dict[str, Any]:
    """The robot's and the randomisation's ranges, JSON-ready (recorded in a dataset's
    ``constants``)."""
    return {
        "stop_reaction_s": list(STOP_REACTION_S),
        "retract_probability": RETRACT_PROBABILITY,
        "retract_delay_s": list(RETRACT_DELAY_S),
        "release_probability": RELEASE_PROBABILITY,
        "release_share": list(RELEASE_SHARE),
        "noise_std_factor": list(NOISE_STD_FACTOR),
        "bias_counts": list(BIAS_COUNTS),
        "bias_resolution": list(MINI45_RESOLUTION),
        "timing_factor": list(TIMING_FACTOR),
        "grip_force_factor": list(GRIP_FORCE_FACTOR),
    }


class RecordingRobot:
    """Acts from ground truth like a detector-driven robot (module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's robot generator; every draw is made at construction.
    behaviour : str
        The partner's behaviour (only firm grasps are released).

    Attributes
    ----------
    draws : dict
        JSON-ready: ``release`` (bool), ``release_share``, ``stop_reaction_s``, ``retract``
        (bool), ``retract_delay_s``.
    """

    def __init__(self, rng: np.random.Generator, behaviour: str) -> None:
        release = bool(rng.random() < RELEASE_PROBABILITY) and behaviour == "firm_grasp"
        self.draws: dict[str, Any] = {
            "release": release,
            "release_share": float(rng.uniform(*RELEASE_SHARE)),
            "stop_reaction_s": float(rng.uniform(*STOP_REACTION_S)),
            "retract": bool(rng.random() < RETRACT_PROBABILITY),
            "retract_delay_s": float(rng.uniform(*RETRACT_DELAY_S)),
        }
        self._stop_at = math.inf
        self._stop_time = math.inf
        self._stopped = self._retracted = self._released = False

    def act(self, info: Mapping[str, Any]) -> Action:
        """The action for the next period, given the last ``info`` (its ``time`` is now)."""
        d, truth, now = self.draws, info["truth"], float(info["time"])
        if d["release"] and not self._released and truth["load_share"] >= d["release_share"]:
            self._released = True
            return Action.RELEASE
        if truth["collision_times"] and math.isinf(self._stop_at):
            self._stop_at = min(truth["collision_times"]) + d["stop_reaction_s"]
        if not self._stopped and now >= self._stop_at - 1e-9:
            self._stopped, self._stop_time = True, now
            return Action.STOP
        retract_at = self._stop_time + d["retract_delay_s"]
        if d["retract"] and not self._retracted and now >= retract_at - 1e-9:
            self._retracted = True
            return Action.RETRACT
        return Action.CONTINUE


def randomise_scenario(
    scenario: Scenario, rng: np.random.Generator
) -> tuple[Scenario, dict[str, Any]]:
    """``scenario`` with the sensor and partner perturbed (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A HandOver-v1 scenario (with a partner force profile).
    rng : numpy.random.Generator
        The episode's randomisation generator.

    Returns
    -------
    Scenario
        Accepted by the constructors (physically consistent).
    dict
        The factors and bias drawn (JSON-ready), ``redraws`` (refused draws) and ``applied``
        (False if every draw was refused and the nominal scenario is returned).
    """
    forces = scenario.forces
    if forces is None:
        raise ValueError("randomise_scenario needs a HandOver-v1 scenario (forces is None)")
    res = np.asarray(MINI45_RESOLUTION)
    counts = np.r_[np.full(3, BIAS_COUNTS[0]), np.full(3, BIAS_COUNTS[1])]
    for redraws in range(MAX_REDRAWS):
        lo, hi = np.log(NOISE_STD_FACTOR)
        d: dict[str, Any] = {
            "noise_std_factor": float(np.exp(rng.uniform(lo, hi))),
            "bias": [float(b) for b in rng.uniform(-1.0, 1.0, 6) * counts * res],
            "grip_rise_factor": float(rng.uniform(*TIMING_FACTOR)),
            "contact_to_grip_factor": float(rng.uniform(*TIMING_FACTOR)),
            "load_time_factor": float(rng.uniform(*TIMING_FACTOR)),
            "peak_grip_factor": float(rng.uniform(*GRIP_FORCE_FACTOR)),
        }
        try:
            out = perturb_scenario(scenario, **d)
        except ValueError:
            continue
        return out, {**d, "redraws": redraws, "applied": True}
    return scenario, {"redraws": MAX_REDRAWS, "applied": False}
