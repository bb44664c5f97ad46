"""Scenarios of the hand-over scene: what the partner does, what the robot carries, what is
in the way, and how noisy the wrist sensor is.

A :class:`Scenario` is a frozen, JSON-serialisable dataclass; :func:`sample_scenario` draws one
from an explicit :class:`numpy.random.Generator` (dm_control passes ``random_state`` into every
episode hook the same way), so ``HandOverEnv.reset(seed=...)`` is reproducible and
``reset(options={"scenario": s})`` replays ``s`` exactly.

Sources of the figures:

- Object: the LAAS instrumented "Bidule", 0.529 kg, with up to two bronze rings of 0.227 kg
  each, held in four orientations; partners exchanged it at three speeds (LAAS
  paper); the names and values live in :mod:`handover_gym.envs.spaces`.
- Partner timing: reach durations from :data:`handover_gym.trajectories.REACH_DURATIONS`
  (human reach-to-grasp movements last about 0.6-1.5 s). In the real human-to-human
  hand-over of ``envs/data/real/kth-handover-sample`` the taker's grip rose above 2 N 0.31 s before
  the giver let go and peaked at about 38 N: grasp forces are drawn around those figures.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from handover_gym.envs.calibration import PartnerForceProfile, sample_partner_forces
from handover_gym.envs.spaces import (
    BEHAVIOURS,
    BIDULE_MASS,
    GRAVITY,
    OBSTACLES,
    ORIENTATIONS,
    RING_MASS,
    RINGS,
    SPEEDS,
)
from handover_gym.trajectories import REACH_DURATIONS

#: Friction coefficient of the partner's finger pads on the object (skin on plastic ~ 1).
PARTNER_FRICTION = 1.0
#: Largest ``noise_scale`` accepted: 1000 x the sampled noise is already hundreds of N of white
#: noise and bias, beyond any wrist sensor's rated range; far larger scales overflow to inf.
MAX_NOISE_SCALE = 1000.0
#: Largest sensor-noise magnitude a scenario accepts (std and |bias| in N or N·m, |drift| in
#: N/s or N·m/s): ten times the observation's +-1000 saturation; beyond it the period's force
#: norms and the reward overflow (a bias of 1e308 N gave an infinite reward).
MAX_NOISE = 1e4
#: Physical ranges of a scenario's fields. Generous (the sampler's values are far inside),
#: they bound what MuJoCo is asked to simulate: a meeting offset or bump depth of 1e300 m
#: made the simulation unstable while the episode was still scored.
#: Longest duration or delay of the partner (s): an episode lasts 10 s.
MAX_SCENARIO_TIME = 60.0
#: Largest |component| of the partner's meeting and miss offsets (m): the sampler's lie
#: within 0.4 m of the robot's home pinch point.
MAX_OFFSET = 1.0
#: Deepest a bumping palm may aim past the object's surface (m; the sampler draws 1-3 cm).
MAX_BUMP_DEPTH = 0.2
#: Largest pad grip force (N; human power grip peaks at about 500 N) and arm pull (N).
MAX_GRIP_FORCE, MAX_PULL_FORCE = 500.0, 1000.0
#: Largest share of the object's weight the partner's hand lifts when taking the load.
MAX_TAKE_FRACTION = 10.0


def object_mass(rings: int) -> float:
    """Mass of the object (kg) with ``rings`` bronze rings (0, 1 or 2)."""
    _check_choice("rings", rings, RINGS)
    return _object_mass(rings)


def _object_mass(rings: int) -> float:
    """:func:`object_mass` of a checked ring count."""
    return BIDULE_MASS + rings * RING_MASS


def partner_pace(reach_duration: float) -> float:
    """A partner's pace: its reach duration relative to a normal reach (1 = normal)."""
    return reach_duration / REACH_DURATIONS["normal"]


def grip_capacity(pad_force: Any) -> Any:
    """Weight (N) a two-pad friction grip holds with ``pad_force`` (N) on each pad: 2 μ F."""
    return 2.0 * PARTNER_FRICTION * pad_force


def _check_choice(name: str, value: object, allowed: Sequence[object]) -> None:
    if isinstance(value, bool) or value not in allowed:
        raise ValueError(f"{name}={value!r} is not one of {list(allowed)}")


def _check_finite(
    name: str, value: float, *, low: float | None = None, high: float | None = None
) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an int beyond float range
        finite = False
    if not finite:
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and value < low:
        raise ValueError(f"{name} must be >= {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high:g}, got {value!r}")


def _vector(
    name: str, value: Sequence[float], n: int, *, bound: float | None = None
) -> tuple[float, ...]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a sequence of {n} numbers, got {value!r}")
    if len(value) != n:
        raise ValueError(f"{name} must have {n} entries, got {len(value)}")
    for i, v in enumerate(value):
        if isinstance(v, np.generic):
            v = v.item()
        low = None if bound is None else -bound
        _check_finite(f"{name}[{i}]", v, low=low, high=bound)
    return tuple(float(v) for v in value)


@dataclass(frozen=True)
class SensorNoise:
    """Wrist F/T sensor noise: white noise, a constant bias and a linear drift.

    Parameters
    ----------
    force_std, torque_std
        White noise standard deviation, N and N·m (industrial 6-axis F/T sensors at 1 kHz:
        roughly 0.05-0.2 N and 2-10 mN·m).
    bias
        Constant offset of (Fx, Fy, Fz, Tx, Ty, Tz), N and N·m.
    drift
        Linear drift rate of the six channels, N/s and N·m/s.
    seed
        Seed of the noise stream, so a scenario replays the same noise.
    """

    force_std: float = 0.1
    torque_std: float = 0.005
    bias: tuple[float, ...] = (0.0,) * 6
    drift: tuple[float, ...] = (0.0,) * 6
    seed: int = 0

    def __post_init__(self) -> None:
        _check_finite("force_std", self.force_std, low=0.0, high=MAX_NOISE)
        _check_finite("torque_std", self.torque_std, low=0.0, high=MAX_NOISE)
        object.__setattr__(self, "bias", _vector("bias", self.bias, 6, bound=MAX_NOISE))
        object.__setattr__(self, "drift", _vector("drift", self.drift, 6, bound=MAX_NOISE))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative int, got {self.seed!r}")


@dataclass(frozen=True)
class Scenario:
    """One hand-over episode's conditions. All lengths in m, times in s, forces in N.

    Parameters
    ----------
    behaviour
        Partner behaviour, one of :data:`BEHAVIOURS`.
    speed
        Partner pace, one of :data:`SPEEDS`.
    reach_duration
        Duration of the partner's minimum-jerk reach (s).
    reach_start
        Time at which the partner starts reaching (s).
    meeting_offset
        Pre-grasp target of the partner's palm relative to the robot's home pinch point
        (world frame, m).
    rings
        Number of bronze rings on the object (0, 1, 2).
    orientation
        Object orientation in the gripper, a key of :data:`ORIENTATIONS`.
    grasp_force
        Force limit of each of the partner's finger pads (N).
    close_duration
        Time the partner takes to close its fingers (s).
    reaction_time
        Pause between the end of the approach and closing the fingers (s).
    take_fraction
        After closing its fingers the partner takes the load: its hand lifts with this
        fraction of the object's weight (a weak grip slips before it gets there).
    take_duration
        Time over which the partner takes the load (s).
    pull_delay
        Time after the fingers closed at which the partner starts to pull (s).
    pull_direction
        Unit direction of the pull (world frame).
    pull_force
        Force limit of the partner's arm (N): how hard it can tug.
    patience
        How long after closing its fingers the partner keeps trying before giving up (s).
    miss_offset
        For ``miss``: offset of the grasp from the object (world frame, m); the sampler puts
        it 8-12 cm short of the object, towards the partner.
    bump_depth
        For ``bump``: how far past the object's surface the palm aims (m).
    obstacle
        Obstacle in the arm's path, one of :data:`OBSTACLES`.
    obstacle_fraction
        Where along the path the obstacle stands (0: start, 1: exchange point).
    noise
        Wrist sensor noise.
    forces
        The partner's calibrated force profile (HandOver-v1: grip rise, peak grip, load
        transfer; :mod:`handover_gym.envs.calibration`), or None for HandOver-v0's scripted
        partner. With a profile, ``grasp_force`` is the peak grip per pad.
    slip_response
        A calibrated partner that tightens its grip when the object slides in its fingers:
        the latency (s) of the tightening after the slip (Cole & Abbs 1988: 60-90 ms after a
        load increase), or None (the default of every bundled suite): the grip follows its
        profile whatever happens. Written to JSON only when set.
    """

    behaviour: str = "firm_grasp"
    speed: str = "normal"
    reach_duration: float = 1.0
    reach_start: float = 0.3
    meeting_offset: tuple[float, float, float] = (0.3, 0.0, -0.05)
    rings: int = 0
    orientation: str = "antenna_up"
    grasp_force: float = 20.0
    close_duration: float = 0.25
    reaction_time: float = 0.15
    take_fraction: float = 1.2
    take_duration: float = 0.2
    pull_delay: float = 0.35
    pull_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    pull_force: float = 25.0
    patience: float = 2.5
    miss_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bump_depth: float = 0.02
    obstacle: str = "none"
    obstacle_fraction: float = 0.5
    noise: SensorNoise = field(default_factory=SensorNoise)
    forces: PartnerForceProfile | None = None
    slip_response: float | None = None

    def __post_init__(self) -> None:
        _check_choice("behaviour", self.behaviour, BEHAVIOURS)
        _check_choice("speed", self.speed, SPEEDS)
        _check_choice("rings", self.rings, RINGS)
        _check_choice("orientation", self.orientation, tuple(ORIENTATIONS))
        _check_choice("obstacle", self.obstacle, OBSTACLES)
        for name in ("reach_duration", "close_duration", "take_duration"):
            _check_finite(name, getattr(self, name), low=1e-3, high=MAX_SCENARIO_TIME)
        for name in ("reach_start", "reaction_time", "pull_delay", "patience"):
            _check_finite(name, getattr(self, name), low=0.0, high=MAX_SCENARIO_TIME)
        _check_finite("bump_depth", self.bump_depth, low=0.0, high=MAX_BUMP_DEPTH)
        if self.slip_response is not None:
            _check_finite("slip_response", self.slip_response, low=0.0, high=1.0)
        _check_finite("grasp_force", self.grasp_force, low=0.0, high=MAX_GRIP_FORCE)
        _check_finite("pull_force", self.pull_force, low=0.0, high=MAX_PULL_FORCE)
        _check_finite("take_fraction", self.take_fraction, low=0.0, high=MAX_TAKE_FRACTION)
        _check_finite("obstacle_fraction", self.obstacle_fraction, low=0.0)
        if self.obstacle_fraction > 1.0:
            raise ValueError(f"obstacle_fraction must be <= 1, got {self.obstacle_fraction}")
        for name in ("meeting_offset", "miss_offset"):
            value = _vector(name, getattr(self, name), 3, bound=MAX_OFFSET)
            object.__setattr__(self, name, value)
        direction = np.array(_vector("pull_direction", self.pull_direction, 3))
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            raise ValueError("pull_direction must not be the zero vector")
        if abs(norm - 1.0) > 1e-9:  # normalise once, so a JSON round trip is exact
            direction = direction / norm
        object.__setattr__(self, "pull_direction", tuple(float(v) for v in direction))
        if not isinstance(self.noise, SensorNoise):
            raise TypeError(f"noise must be a SensorNoise, got {type(self.noise).__name__}")
        if self.forces is not None and not isinstance(self.forces, PartnerForceProfile):
            raise TypeError(
                f"forces must be a PartnerForceProfile or None, got {type(self.forces).__name__}"
            )
        # Behaviours are defined by physics, so a contradictory scenario is an error.
        weight = self.weight
        if self.behaviour == "weak_grasp" and self.grip_holds(self.grasp_force):
            raise ValueError(
                f"grasp_force={self.grasp_force} N holds {self.grip_capacity:.1f} N >= the "
                f"object's weight {weight:.1f} N: a weak_grasp needs grasp_force < "
                f"{weight / (2 * PARTNER_FRICTION):.2f} N"
            )
        if self.behaviour == "firm_grasp" and not self.grip_holds(self.grasp_force):
            raise ValueError(
                f"grasp_force={self.grasp_force} N cannot hold the object's weight "
                f"{weight:.1f} N: a firm_grasp needs grasp_force >= "
                f"{weight / (2 * PARTNER_FRICTION):.2f} N"
            )
        if self.obstacle == "table" and self.orientation == "horizontal":
            raise ValueError(
                "obstacle='table' with orientation='horizontal': the arm cannot bring a "
                "horizontal object low enough to touch the table; use another orientation"
            )
        if self.behaviour == "miss" and float(np.linalg.norm(self.miss_offset)) < 0.08:
            raise ValueError(
                f"miss_offset={self.miss_offset} is too small for a miss (the fingers would "
                "close on the object): use an offset of at least 0.08 m"
            )

    @property
    def object_mass(self) -> float:
        """Mass of the object with its rings (kg)."""
        return object_mass(self.rings)

    @property
    def grip_capacity(self) -> float:
        """Weight (N) the partner's two-pad friction grip can hold: 2 μ F."""
        return grip_capacity(self.grasp_force)

    @property
    def weight(self) -> float:
        """Weight of the object with its rings (N; the ring count was checked at
        construction: the judge and the partner ask for it every period)."""
        return _object_mass(self.rings) * GRAVITY

    @property
    def pace(self) -> float:
        """The partner's pace: its reach duration relative to a normal reach (1 = normal)."""
        return partner_pace(self.reach_duration)

    def grip_holds(self, pad_force: Any) -> Any:
        """Whether a two-pad friction grip with normal force ``pad_force`` (N, the weaker
        pad; scalar or array) can hold this object's weight: 2 μ F >= m g."""
        return grip_capacity(pad_force) >= self.weight

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (tuples become lists)."""
        data: dict[str, Any] = json.loads(json.dumps(dataclasses.asdict(self)))
        if data["slip_response"] is None:
            del data["slip_response"]  # the scenarios written before the option read the same
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """Inverse of :meth:`to_dict`; missing or extra fields raise ``ValueError``."""
        if not isinstance(data, Mapping):
            raise TypeError(f"scenario must be a mapping, got {type(data).__name__}")
        data = dict(data)
        noise = data.get("noise")
        if isinstance(noise, Mapping):
            _check_fields(SensorNoise, noise, "scenario.noise")
            data["noise"] = SensorNoise(**noise)
        data.setdefault("forces", None)  # scenarios written by HandOver-v0 have no profile
        data.setdefault("slip_response", None)  # written only when set
        forces = data["forces"]
        if isinstance(forces, Mapping):
            _check_fields(PartnerForceProfile, forces, "scenario.forces")
            data["forces"] = PartnerForceProfile.from_dict(dict(forces))
        _check_fields(cls, data, "scenario")
        return cls(**data)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        """Inverse of :meth:`to_json`; invalid JSON raises ``ValueError`` too."""
        try:
            data = json.loads(text)
        except (ValueError, RecursionError) as err:  # JSONDecodeError; nesting too deep
            raise ValueError(f"scenario: not valid JSON ({type(err).__name__}: {err})") from None
        return cls.from_dict(data)


def _check_fields(cls: type, data: Mapping[str, Any], what: str) -> None:
    names = {f.name for f in dataclasses.fields(cls)}
    missing = sorted(names - set(data))
    extra = sorted(set(data) - names)
    if missing or extra:
        raise ValueError(f"{what}: missing fields {missing}, unknown fields {extra}")


def _narrow(name: str, allowed: Sequence[Any] | None, universe: Sequence[Any]) -> tuple[Any, ...]:
    if allowed is None:
        return tuple(universe)
    if isinstance(allowed, str | int):
        raise TypeError(f"{name} must be a tuple of allowed values, e.g. ({allowed!r},)")
    if not isinstance(allowed, Sequence) or isinstance(allowed, bytes):
        # a set's order follows PYTHONHASHSEED, so seeded draws from it would not replay
        raise TypeError(
            f"{name} must be an ordered sequence (tuple or list) of allowed values, "
            f"got {type(allowed).__name__}"
        )
    values = tuple(allowed)
    if not values:
        raise ValueError(f"{name} must not be empty")
    for value in values:
        _check_choice(name, value, universe)
    return values


@dataclass(frozen=True)
class ScenarioDistribution:
    """The allowed values the sampler draws from (constructor arguments of the env).

    ``obstacle_probability`` is the chance that an episode carries the object into one of the
    allowed obstacles (when ``obstacles`` contains anything besides ``"none"``).
    A horizontal object cannot reach the table: when the draw gives both, another allowed
    orientation is drawn, or, with ``horizontal`` the only one, another allowed obstacle (or
    none). The bundled suites rely on this (``standard-v0`` has four such narrowings, which
    play without the table), so it is a documented rule, not an error.
    ``calibrated_partner`` (HandOver-v1) draws the partner's force profile from the cited
    distributions of :mod:`handover_gym.envs.calibration` after everything HandOver-v0 draws,
    so the v0 fields of a seed's scenario are the same in both. ``slip_response`` (a
    calibrated partner only) then draws the latency of the partner's tightening on a slip
    (:data:`SLIP_RESPONSE_LATENCY_S`), last, so the other fields are those without it.
    """

    behaviours: tuple[str, ...] = BEHAVIOURS
    speeds: tuple[str, ...] = SPEEDS
    rings: tuple[int, ...] = RINGS
    orientations: tuple[str, ...] = tuple(ORIENTATIONS)
    obstacles: tuple[str, ...] = OBSTACLES
    obstacle_probability: float = 0.25
    noise_scale: float = 1.0
    calibrated_partner: bool = False
    slip_response: bool = False

    @classmethod
    def create(
        cls,
        behaviours: Sequence[str] | None = None,
        speeds: Sequence[str] | None = None,
        rings: Sequence[int] | None = None,
        orientations: Sequence[str] | None = None,
        obstacles: Sequence[str] | None = None,
        obstacle_probability: float = 0.25,
        noise_scale: float = 1.0,
        calibrated_partner: bool = False,
        slip_response: bool = False,
    ) -> ScenarioDistribution:
        _check_finite("obstacle_probability", obstacle_probability, low=0.0)
        if obstacle_probability > 1:
            raise ValueError(f"obstacle_probability must be <= 1, got {obstacle_probability}")
        _check_finite("noise_scale", noise_scale, low=0.0)
        if noise_scale > MAX_NOISE_SCALE:
            raise ValueError(f"noise_scale must be <= {MAX_NOISE_SCALE:g}, got {noise_scale!r}")
        allowed_obstacles = _narrow("obstacles", obstacles, OBSTACLES)
        allowed_orientations = _narrow("orientations", orientations, tuple(ORIENTATIONS))
        return cls(
            behaviours=_narrow("behaviours", behaviours, BEHAVIOURS),
            speeds=_narrow("speeds", speeds, SPEEDS),
            rings=_narrow("rings", rings, RINGS),
            orientations=allowed_orientations,
            obstacles=allowed_obstacles,
            obstacle_probability=float(obstacle_probability),
            noise_scale=float(noise_scale),
            calibrated_partner=bool(calibrated_partner),
            slip_response=bool(slip_response),
        )


def draw_scenario(source: int | np.random.Generator, dist: ScenarioDistribution) -> Scenario:
    """The scenario ``reset(seed=source)`` plays: the one draw both the env and the runner use.

    Parameters
    ----------
    source : int or numpy.random.Generator
        A reset seed (turned into a generator exactly as :meth:`gymnasium.Env.reset` seeds
        ``np_random``), or the env's own generator (``reset`` without a seed continues it).
    dist : ScenarioDistribution
        The allowed values (the env's narrowing arguments).

    >>> dist = ScenarioDistribution.create(behaviours=("firm_grasp",))
    >>> draw_scenario(7, dist) == draw_scenario(7, dist)
    True
    """
    if isinstance(source, np.random.Generator):
        return sample_scenario(source, dist)
    if isinstance(source, bool) or not isinstance(source, int | np.integer):
        raise TypeError(f"source must be an int seed or a Generator, got {source!r}")
    rng, _ = seeding.np_random(int(source))
    return sample_scenario(rng, dist)


def sample_scenario(rng: np.random.Generator, dist: ScenarioDistribution) -> Scenario:
    """Draw a :class:`Scenario` from ``dist`` with the generator ``rng``."""
    scenario = _sample_v0(rng, dist)
    if not dist.calibrated_partner:
        return scenario
    scenario = calibrate_partner(rng, scenario)
    if dist.slip_response:  # drawn last: every other field is the draw without the option
        latency = float(rng.uniform(*SLIP_RESPONSE_LATENCY_S))
        scenario = dataclasses.replace(scenario, slip_response=latency)
    return scenario


#: The latency of a person's grip increase after the load in its fingers rises (s, uniform):
#: Cole & Abbs 1988 (J Neurophysiol 60:1513, abstract): "grip force increases occurred
#: consistently from 60 to 90 ms after onset of the load force increase".
SLIP_RESPONSE_LATENCY_S: tuple[float, float] = (0.06, 0.09)


#: What a weak grasp's pads can hold by friction, as a share of the object's weight (lowest,
#: highest; the draw of every weak grasp's grip): never the whole weight,
#: so a weak grip alone never carries the object, and a release onto it drops the object
#: unless the palm or an obstacle holds it up.
WEAK_GRIP_SHARE: tuple[float, float] = (0.25, 0.70)
#: What a firm grasp's pads can hold, as a multiple of the object's weight (lowest, highest):
#: a margin for pulling the object away (the KTH sample's peak human grip is ~38 N).
FIRM_GRIP_SHARE: tuple[float, float] = (2.5, 4.5)


#: Calibrated partner: peak grip per pad is at most this (N): the KTH taker's peak (38 N), and
#: about what the simulated hand's finger servos reach (stiffness 2000 N/m times the travel
#: left at contact, ~19 mm); a heavier object's ratio to its weight is capped by it.
MAX_PEAK_GRIP = 38.0


def calibrate_partner(rng: np.random.Generator, s: Scenario) -> Scenario:
    """``s`` with a partner force profile drawn from the cited distributions.

    The profile sets the peak grip of a grasping partner (``peak_grip_ratio`` × the weight;
    a weak grasp keeps its too-weak peak), when the partner pulls (after the load is taken:
    first touch + grip onset + load end + the profile's pull delay) and its patience (the
    profile's give-up time). The hand takes the load itself (``take_fraction`` 0: the profile's
    load share drives the lift).
    """
    forces = sample_partner_forces(rng, s.pace)
    return dataclasses.replace(
        with_force_profile(s, forces),
        pull_force=float(max(s.pull_force, 1.3 * s.weight)),
        take_fraction=0.0,
        patience=float(forces.give_up_s),
    )


def with_force_profile(s: Scenario, forces: PartnerForceProfile) -> Scenario:
    """``s`` with the force profile ``forces`` and what the calibrated partner derives from it.

    The one rule (used by :func:`calibrate_partner` and by whoever perturbs a profile: the
    loop recordings' randomisation, the sensitivity study): a grasping partner's peak grip per
    pad is ``peak_grip_ratio`` x the weight, at most :data:`MAX_PEAK_GRIP` (a weak grasp keeps
    its too-weak peak), and the pull starts after the load is taken: touch-to-grip time +
    load end + the profile's pull delay after the first touch.
    """
    grasp_force = s.grasp_force
    if s.behaviour != "weak_grasp":
        grasp_force = float(min(forces.peak_grip_ratio * s.weight, MAX_PEAK_GRIP))
    pull_delay = forces.contact_to_grip_s + forces.load_end_s + forces.pull_delay_s
    return dataclasses.replace(
        s, forces=forces, grasp_force=grasp_force, pull_delay=float(pull_delay)
    )


def perturb_scenario(
    s: Scenario,
    *,
    noise_std_factor: float = 1.0,
    bias: Sequence[float] | None = None,
    grip_rise_factor: float = 1.0,
    contact_to_grip_factor: float = 1.0,
    load_time_factor: float = 1.0,
    peak_grip_factor: float = 1.0,
    rings: int | None = None,
) -> Scenario:
    """``s`` with its wrist sensor, its partner's force profile or its mass changed.

    The one place a scenario is perturbed (the loop recordings' domain randomisation,
    ``evaluation.detector_loop.randomise_scenario``, and the sensitivity study,
    ``studies/detector_sensitivity.py``); what is left at its default stays as drawn.

    Parameters
    ----------
    s : Scenario
        The scenario to change.
    noise_std_factor : float
        Factor on the sensor's white-noise std (force and torque).
    bias : sequence of 6 floats, optional
        Constant bias (N, N·m) replacing the drawn one.
    grip_rise_factor, contact_to_grip_factor : float
        Factors on the partner's grip rise (10-90 %) and touch-to-grip time.
    load_time_factor : float
        Factor on the partner's load-transfer times (10 / 50 / 90 %).
    peak_grip_factor : float
        Factor on the partner's peak grip ratio; the peak per pad stays capped at
        :data:`MAX_PEAK_GRIP` (:func:`with_force_profile`).
    rings : int, optional
        Bronze rings on the object instead of the drawn number; a calibrated partner's peak
        grip and pull follow the new weight as when it is drawn.

    Raises
    ------
    ValueError
        A partner factor on a scenario without a force profile (HandOver-v0's), or a change
        the scenario refuses as unphysical.

    >>> s = Scenario()
    >>> perturb_scenario(s, noise_std_factor=2.0).noise.force_std == 2 * s.noise.force_std
    True
    >>> perturb_scenario(s, rings=2).rings, perturb_scenario(s) == s
    (2, True)
    """
    timing = (grip_rise_factor, contact_to_grip_factor, load_time_factor, peak_grip_factor)
    forces = s.forces
    if forces is None and any(f != 1.0 for f in timing):
        raise ValueError(
            "a partner factor needs a calibrated partner (a HandOver-v1 scenario with a force "
            "profile); this scenario has none"
        )
    out = s
    if rings is not None:
        out = dataclasses.replace(out, rings=int(rings))
        if forces is not None:
            out = dataclasses.replace(out, pull_force=float(max(s.pull_force, 1.3 * out.weight)))
    if forces is not None and (rings is not None or any(f != 1.0 for f in timing)):
        new_forces = dataclasses.replace(
            forces,
            grip_rise_s=forces.grip_rise_s * grip_rise_factor,
            contact_to_grip_s=forces.contact_to_grip_s * contact_to_grip_factor,
            load_t10_s=forces.load_t10_s * load_time_factor,
            load_t50_s=forces.load_t50_s * load_time_factor,
            load_t90_s=forces.load_t90_s * load_time_factor,
            peak_grip_ratio=forces.peak_grip_ratio * peak_grip_factor,
        )
        out = with_force_profile(out, new_forces)
    if noise_std_factor != 1.0 or bias is not None:
        noise = dataclasses.replace(
            s.noise,
            force_std=s.noise.force_std * noise_std_factor,
            torque_std=s.noise.torque_std * noise_std_factor,
            bias=s.noise.bias if bias is None else tuple(float(b) for b in bias),
        )
        out = dataclasses.replace(out, noise=noise)
    return out


def _sample_v0(rng: np.random.Generator, dist: ScenarioDistribution) -> Scenario:
    """HandOver-v0's draw: the categories, the partner's forces, its reach and pull, the
    exchange point, the sensor noise, then its timing (this order: every draw of a seed
    keeps its place in the generator's stream)."""
    behaviour, speed, rings, orientation, obstacle = _draw_categories(rng, dist)
    grasp_force, pull_force = _draw_forces(rng, behaviour, object_mass(rings) * GRAVITY)
    reach = REACH_DURATIONS[speed] * float(rng.uniform(0.85, 1.15))
    pull_dir = np.array([1.0, rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.4)])
    miss = np.zeros(3)
    if behaviour == "miss":
        # closes its fingers 8-12 cm short of the object (misjudged distance)
        miss = np.array(
            [rng.uniform(0.08, 0.12), rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)]
        )
    meeting = (
        float(rng.uniform(0.25, 0.38)),
        float(rng.uniform(-0.12, 0.12)),
        float(rng.uniform(-0.15, 0.0)),
    )
    noise = _draw_noise(rng, dist.noise_scale)
    timing = _draw_timing(rng, partner_pace(reach))
    return Scenario(
        behaviour=behaviour,
        speed=speed,
        reach_duration=float(reach),
        reach_start=timing["reach_start"],
        meeting_offset=meeting,
        rings=rings,
        orientation=orientation,
        grasp_force=grasp_force,
        close_duration=timing["close_duration"],
        reaction_time=timing["reaction_time"],
        take_fraction=timing["take_fraction"],
        take_duration=timing["take_duration"],
        pull_delay=timing["pull_delay"],
        pull_direction=tuple(float(v) for v in pull_dir),  # type: ignore[arg-type]
        pull_force=pull_force,
        patience=timing["patience"],
        miss_offset=tuple(float(v) for v in miss),  # type: ignore[arg-type]
        bump_depth=timing["bump_depth"],
        obstacle=obstacle,
        obstacle_fraction=timing["obstacle_fraction"],
        noise=noise,
    )


def _draw_categories(
    rng: np.random.Generator, dist: ScenarioDistribution
) -> tuple[str, str, int, str, str]:
    """Behaviour, speed, rings, orientation and obstacle: the obstacle "none" when allowed
    alone, otherwise with ``obstacle_probability``; a table obstacle never meets a horizontal
    object (another orientation, or another obstacle if there is none)."""
    behaviour = str(rng.choice(dist.behaviours))
    speed = str(rng.choice(dist.speeds))
    rings = int(rng.choice(dist.rings))
    orientation = str(rng.choice(dist.orientations))
    real = [o for o in dist.obstacles if o != "none"]
    if real and ("none" not in dist.obstacles or rng.random() < dist.obstacle_probability):
        obstacle = str(rng.choice(real))
    else:
        obstacle = "none"
    if obstacle == "table" and orientation == "horizontal":
        others = [o for o in dist.orientations if o != "horizontal"]
        if others:
            orientation = str(rng.choice(others))
        else:
            obstacle = str(rng.choice([o for o in real if o != "table"] or ["none"]))
    return behaviour, speed, rings, orientation, obstacle


def _draw_forces(rng: np.random.Generator, behaviour: str, weight: float) -> tuple[float, float]:
    """The partner's pad force and tug strength (N) for an object of ``weight`` (N)."""
    # Grip: what the partner's pads can hold by friction, a share of the weight.
    if behaviour == "weak_grasp":
        capacity = weight * rng.uniform(*WEAK_GRIP_SHARE)
    else:
        capacity = weight * rng.uniform(*FIRM_GRIP_SHARE)
    grasp_force = float(min(capacity / grip_capacity(1.0), 45.0))
    # Tug strength: enough to carry the object (1.3-2x its weight, at least 12 N) but, for a
    # firm grasp, below 80 % of the grip, so a firm grip does not slip when the robot holds on.
    pull_force = float(max(12.0, weight * rng.uniform(1.3, 2.0)))
    if behaviour != "weak_grasp":
        pull_force = min(pull_force, 0.8 * grip_capacity(grasp_force))
    return grasp_force, pull_force


def _draw_noise(rng: np.random.Generator, noise_scale: float) -> SensorNoise:
    """The wrist sensor's white noise, bias and drift, scaled by ``noise_scale``."""
    return SensorNoise(
        force_std=float(noise_scale * rng.uniform(0.05, 0.2)),
        torque_std=float(noise_scale * rng.uniform(0.002, 0.01)),
        bias=tuple(
            float(v) for v in noise_scale * np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 0.02, 3)]
        ),
        drift=tuple(
            float(v) for v in noise_scale * np.r_[rng.normal(0, 0.03, 3), rng.normal(0, 0.002, 3)]
        ),
        seed=int(rng.integers(0, 2**31 - 1)),
    )


def _draw_timing(rng: np.random.Generator, pace: float) -> dict[str, float]:
    """The partner's timing (s, scaled by its ``pace``), patience and the bump's depth and
    the obstacle's place, drawn in the order of :class:`Scenario`'s fields."""
    return {
        "reach_start": float(rng.uniform(0.2, 0.6)),
        "close_duration": float(0.25 * pace * rng.uniform(0.8, 1.2)),
        "reaction_time": float(rng.uniform(0.08, 0.25) * pace),
        "take_fraction": float(rng.uniform(1.05, 1.5)),
        "take_duration": float(rng.uniform(0.12, 0.25) * pace),
        "pull_delay": float(rng.uniform(0.3, 0.7) * pace),
        "patience": float(rng.uniform(2.0, 3.0)),
        "bump_depth": float(rng.uniform(0.01, 0.03)),
        "obstacle_fraction": float(rng.uniform(0.45, 0.65)),
    }
