"""Learned-policy files that cannot run code: SB3's zip for the weights, our JSON card for the rest.

A trained policy is two files side by side, ``<name>.zip`` (written by SB3's ``save``) and
``<name>.json`` (the *policy card*, written by ``handover-gym train-policy``). SB3's own
loader unpickles the zip's ``data`` member (cloudpickled spaces, schedules, classes), so it
runs whatever code a crafted file carries. This module never does:

- the zip is read as bytes (regular file, at most :data:`MAX_ZIP_BYTES`, checked before it
  is read), and only its ``policy.pth`` member is opened (at most :data:`MAX_WEIGHTS_BYTES`,
  checked from the zip directory before it is decompressed); ``data`` and every other member
  are never read;
- the weights are read with ``torch.load(..., weights_only=True)`` (tensors and plain
  containers only) and must be a flat mapping of names to finite floating-point tensors;
- the algorithm, the network (class, layer sizes, activation) and the spaces come from the
  card (JSON, at most :data:`MAX_CARD_BYTES` and :data:`MAX_JSON_DEPTH` levels deep); the
  spaces must be one of the :data:`CONTRACTS`' (HandOver's binary release, its
  grip-commanding version's, Receive-v0's: :func:`contract_spaces`), which also builds
  them (no MuJoCo);
- the SB3 policy object is built from the card and given the weights with a strict
  ``load_state_dict`` (every name and shape must match).

Every problem is a ``ValueError`` naming the file and what is wrong with it.

Card format (``"format": "handover-gym/policy-card"``)
------------------------------------------------------
Version 2 (``"format_version": 2``) has these fields that loading reads; everything else
(hyper-parameters, seeds, env arguments, versions, command, evaluation) is provenance:

=============================  ==========================================================
``algo``                       ``"ppo"`` or ``"dqn"``
``policy_class``               ``"ActorCriticPolicy"`` (PPO) or ``"DQNPolicy"`` (DQN)
``net_arch``                   hidden layer sizes, e.g. ``[64, 64]`` (PPO also takes
                               ``{"pi": [...], "vf": [...]}``)
``activation_fn``              one of :data:`ACTIVATIONS` (``"tanh"``, ``"relu"``, ...)
``share_features_extractor``   PPO only, bool (SB3's default ``true``)
``observation_space``          ``{"shape": [29], "dtype": "float32"}`` (``[31]`` for a policy
                               that commands the grip, ``[27]`` for a Receive-v0 policy)
``action_space``               ``{"n": 4}`` (the binary release), or ``{"nvec": [4, 12]}``:
                               ``[arm, grip level]`` of a version whose action commands the
                               grip (HandOver-v2, :func:`~handover_gym.envs.spaces.
                               grip_action_space`; PPO only), or ``{"nvec": [3, 12]}``:
                               Receive-v0's ``[arm, grip level]`` (:func:`~handover_gym.envs.
                               receive_spaces.receive_action_space`; PPO only); the pair
                               names the card's contract (:data:`CONTRACTS`)
``stop_gate``                  N or ``null`` (see :func:`~handover_gym.policies.learned.gate_stop`;
                               a Receive-v0 card's is ``null``: the gate reads HandOver's layout)
``release_gate``               share in (0, 1] or ``null``; absent: ``null`` (see
                               :func:`~handover_gym.policies.learned.gate_release`; a
                               Receive-v0 card's is ``null``)
``detector``                   the detector the policy was trained with, or ``null``
                               (absent: ``"wpt-rvm"``)
``grip_floor``                 ``false`` (absent), ``true`` or a law's name: a grip level too
                               weak for the load the robot holds is raised until the partner
                               carries ``release_gate``, to the weakest that holds it
                               (``true``, ``"holds"``) or to graded-release's law
                               (``"graded"``; see
                               :func:`~handover_gym.policies.learned.gate_grip_floor`); a grip
                               contract with a release gate only
``release_max_rise``           null (absent) or a share rise in (0, 1]: a release is held in a
                               period whose share rose more than this since the previous one
                               (see :func:`~handover_gym.policies.learned.gate_steady`);
                               HandOver policies with a release gate only
``release_latch``              bool (absent: ``false``): once the robot has let go, every
                               later grip level is 0 (see :func:`~handover_gym.policies.
                               learned.gate_latch`), applied when the policy acts; a grip
                               contract only
``release_stall``              bool (absent: ``false``): graded-release's stall rule around the
                               network (see :class:`~handover_gym.policies.learned.
                               StallGate`), applied when the policy acts; a grip contract only
``history``                    frames the network reads, an int in 1..16 (absent: 1): the
                               network's input is the last ``history`` observations, oldest
                               first (:mod:`~handover_gym.policies.history`); the card's
                               ``observation_space`` is one frame's, the contract's
``weights``                    ``{"member": "policy.pth", "sha256": <hex>, "bytes": <int>}``:
                               the weights the card describes (checked on load)
=============================  ==========================================================

Version 1 cards (no ``format_version``; written before version 2) lack ``policy_class``,
``activation_fn``, ``share_features_extractor`` and ``weights``: SB3's ``MlpPolicy`` defaults
are used (tanh for PPO, ReLU for DQN, shared extractor) and the weights are not pinned.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import math
import os
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from handover_gym.detectors.fileio import parse_json_bytes, read_regular_file
from handover_gym.envs.receive_spaces import receive_action_space, receive_observation_space
from handover_gym.envs.spaces import action_space, grip_action_space, observation_space
from handover_gym.policies.grip import floor_law
from handover_gym.policies.history import check_history, stacked_space

CARD_FORMAT = "handover-gym/policy-card"
#: Card format version written by :func:`network_fields`.
CARD_VERSION = 2
#: Largest policy zip read (bytes); the bundled one is about 0.2 MB.
MAX_ZIP_BYTES = 64 * 2**20
#: Largest decompressed ``policy.pth`` member (bytes).
MAX_WEIGHTS_BYTES = 32 * 2**20
#: Largest card (bytes) and deepest nesting of its JSON.
MAX_CARD_BYTES = 2**20
MAX_JSON_DEPTH = 32
#: The zip member that holds the policy's ``state_dict`` (SB3's ``save`` names it so).
WEIGHTS_MEMBER = "policy.pth"
ALGOS: tuple[str, ...] = ("ppo", "dqn")
#: SB3 policy class per algorithm (what ``"MlpPolicy"`` resolves to).
POLICY_CLASSES: dict[str, str] = {"ppo": "ActorCriticPolicy", "dqn": "DQNPolicy"}
#: Activation names a card may use (``torch.nn`` classes).
ACTIVATIONS: tuple[str, ...] = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")
#: SB3's ``MlpPolicy`` default activation per algorithm (used for version-1 cards).
DEFAULT_ACTIVATION: dict[str, str] = {"ppo": "tanh", "dqn": "relu"}
#: Most hidden layers and widest layer a card (and ``train-policy``) may ask for.
MAX_LAYERS, MAX_WIDTH = 16, 4096
#: Most parameters a card's network may hold: what :data:`MAX_WEIGHTS_BYTES` stores as
#: float32, so a card cannot make the loader build a network larger than its weights may be
#: (a 16 x 4096 card once built 2.3 GB before the weights were compared).
MAX_PARAMETERS = MAX_WEIGHTS_BYTES // 4


def activation_class(name: str) -> type[Any]:
    """The ``torch.nn`` module class of an activation name in :data:`ACTIVATIONS`."""
    from torch import nn

    classes = {
        "tanh": nn.Tanh,
        "relu": nn.ReLU,
        "elu": nn.ELU,
        "leaky_relu": nn.LeakyReLU,
        "gelu": nn.GELU,
        "silu": nn.SiLU,
    }
    if name not in classes:
        raise ValueError(f"unknown activation_fn {name!r}; known: {', '.join(ACTIVATIONS)}")
    return classes[name]


# -- bounded reads ------------------------------------------------------------------------------
def read_zip_member(raw: bytes, member: str, path: Path, max_bytes: int) -> bytes:
    """One member of the zip file ``raw`` (read from ``path``), size checked before reading.

    Only ``member`` is decompressed; its declared size is checked against ``max_bytes`` from
    the zip directory first, and the read stops at ``max_bytes + 1`` bytes whatever the
    directory claims. Raises ``ValueError`` naming the file and the problem.
    """
    try:
        archive = zipfile.ZipFile(io.BytesIO(raw))
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError) as err:
        raise ValueError(f"policy file {str(path)!r} is not a readable zip file ({err})") from None
    with archive:
        try:
            info = archive.getinfo(member)
        except KeyError:
            raise ValueError(
                f"policy file {str(path)!r} has no {member!r} member (not an SB3 policy zip)"
            ) from None
        if info.is_dir():
            raise ValueError(f"policy file {str(path)!r}: {member!r} is a folder")
        if info.flag_bits & 0x1:
            raise ValueError(f"policy file {str(path)!r}: {member!r} is encrypted")
        if info.file_size > max_bytes:
            raise ValueError(
                f"policy file {str(path)!r}: {member!r} holds {info.file_size} bytes, above "
                f"the limit of {max_bytes}"
            )
        try:
            with archive.open(info) as fh:
                data = fh.read(max_bytes + 1)
        except (zipfile.BadZipFile, NotImplementedError, OSError, ValueError, EOFError) as err:
            raise ValueError(f"policy file {str(path)!r}: {member!r} is corrupt ({err})") from None
    if len(data) > max_bytes:
        raise ValueError(
            f"policy file {str(path)!r}: {member!r} decompresses above {max_bytes} bytes"
        )
    return data


# -- the card -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class PolicyCard:
    """What loading a policy needs from its card (validated); ``fields`` keeps all of it."""

    algo: str
    net_arch: list[int] | dict[str, list[int]]
    activation_fn: str
    share_features_extractor: bool
    stop_gate: float | None
    release_gate: float | None
    detector: str | None
    weights_sha256: str | None
    version: int
    fields: dict[str, Any]
    #: The contract its spaces are (:data:`CONTRACTS`).
    contract: str = "release"
    #: Frames the network reads (:mod:`~handover_gym.policies.history`; 1: the observation).
    history: int = 1
    #: A too weak grip is raised while the release gate holds (``gate_grip_floor``): the law
    #: it is raised to (``"holds"``, the card's ``true``, or ``"graded"``), "" for none.
    grip_floor: str = ""
    #: A release is held in a period whose share rose more than this (``gate_steady``).
    release_max_rise: float | None = None
    #: Once the robot has let go, every later grip level is 0 (``gate_latch``).
    release_latch: bool = False
    #: graded-release's stall rule around the network (``StallGate``).
    release_stall: bool = False

    @property
    def commands_grip(self) -> bool:
        """Its action is ``[arm, grip level]`` (a grip-commanding HandOver version's or
        Receive-v0's), not a binary one."""
        return self.contract != "release"


def _layers(value: Any, source: str, key: str) -> list[int]:
    if (
        not isinstance(value, list)
        or len(value) > MAX_LAYERS
        or not all(type(n) is int and 1 <= n <= MAX_WIDTH for n in value)
    ):
        raise ValueError(
            f"policy card {source}: {key} must be a list of at most {MAX_LAYERS} layer sizes "
            f"in 1..{MAX_WIDTH}, got {value!r}"
        )
    return list(value)


def _net_arch(value: Any, algo: str, source: str) -> list[int] | dict[str, list[int]]:
    if isinstance(value, dict) and algo == "ppo":
        if set(value) != {"pi", "vf"}:
            raise ValueError(f"policy card {source}: net_arch must have keys 'pi' and 'vf'")
        return {k: _layers(value[k], source, f"net_arch[{k!r}]") for k in ("pi", "vf")}
    return _layers(value, source, "net_arch")


def _mlp_parameters(n_in: int, layers: list[int], n_out: int) -> int:
    """Weights and biases of a fully connected network ``n_in -> layers -> n_out``."""
    sizes = [n_in, *layers, n_out]
    return sum((a + 1) * b for a, b in itertools.pairwise(sizes))


#: The contracts a policy may act on, by name: HandOver's binary release (``Box(29,)``,
#: ``Discrete(4)``), a grip-commanding HandOver version's (``Box(31,)``,
#: ``MultiDiscrete([4, 12])``) and Receive-v0's (``Box(27,)``, ``MultiDiscrete([3, 12])``).
CONTRACTS: tuple[str, ...] = ("release", "grip", "receive")


def contract_spaces(contract: str = "release") -> tuple[Any, Any]:
    """The ``(observation_space, action_space)`` of the contract named ``contract`` (one of
    :data:`CONTRACTS`); another name is a ``ValueError`` listing them."""
    if contract == "release":
        return observation_space(), action_space()
    if contract == "grip":
        return observation_space(grip=True), grip_action_space()
    if contract == "receive":
        return receive_observation_space(), receive_action_space()
    raise ValueError(f"unknown policy contract {contract!r}; known: {', '.join(CONTRACTS)}")


def network_spaces(contract: str = "release", history: int = 1) -> tuple[Any, Any]:
    """The ``(observation_space, action_space)`` the network of a card of ``contract`` and
    ``history`` frames is built on: the contract's (:func:`contract_spaces`), its
    observation stacked ``history`` times (:func:`~handover_gym.policies.history.
    stacked_space`).

    >>> network_spaces("grip", 4)[0].shape
    (124,)
    """
    obs_space, act_space = contract_spaces(contract)
    if check_history(history) == 1:
        return obs_space, act_space
    return stacked_space(obs_space, history), act_space


def space_fields(obs_space: Any, act_space: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """A card's ``observation_space`` and ``action_space`` fields for two spaces.

    >>> space_fields(*contract_spaces("grip"))
    ({'shape': [31], 'dtype': 'float32'}, {'nvec': [4, 12]})
    >>> space_fields(*contract_spaces("receive"))
    ({'shape': [27], 'dtype': 'float32'}, {'nvec': [3, 12]})
    """
    obs = {
        "shape": list(getattr(obs_space, "shape", None) or ()),
        "dtype": str(getattr(obs_space, "dtype", None)),
    }
    nvec = getattr(act_space, "nvec", None)
    if nvec is not None:
        return obs, {"nvec": [int(n) for n in nvec]}
    return obs, {"n": int(getattr(act_space, "n", 0))}


def parameter_count(
    algo: str,
    net_arch: list[int] | dict[str, list[int]],
    contract: str = "release",
    history: int = 1,
) -> int:
    """Parameters of the SB3 network ``algo`` builds with ``net_arch`` on the spaces of
    ``contract`` with ``history`` frames (:func:`network_spaces`).

    PPO: the policy and value heads (``net_arch`` for both, or ``{"pi": ..., "vf": ...}``;
    a ``MultiDiscrete`` action has one logit per value of each part); DQN: the Q-network and
    its target copy. Counted from the sizes alone, so a card can be refused before anything
    is built.

    >>> parameter_count("ppo", [64, 64]) == sum(
    ...     (a + 1) * b for a, b in [(29, 64), (64, 64), (64, 4), (29, 64), (64, 64), (64, 1)]
    ... )
    True
    >>> parameter_count("ppo", [8], "grip") == (31 + 1) * 8 + (8 + 1) * 16 + (31 + 1) * 8 + 9
    True
    >>> parameter_count("ppo", [8], "receive") == (27 + 1) * 8 + (8 + 1) * 15 + (27 + 1) * 8 + 9
    True
    """
    obs_space, act_space = network_spaces(contract, history)
    n_in = int(obs_space.shape[0])
    nvec = getattr(act_space, "nvec", None)
    n_actions = int(sum(nvec)) if nvec is not None else int(act_space.n)
    if algo == "ppo":
        pi, vf = (net_arch["pi"], net_arch["vf"]) if isinstance(net_arch, dict) else (net_arch,) * 2
        return _mlp_parameters(n_in, pi, n_actions) + _mlp_parameters(n_in, vf, 1)
    if isinstance(net_arch, dict):
        raise ValueError(f"DQN net_arch must be a list of layer sizes, got {net_arch!r}")
    return 2 * _mlp_parameters(n_in, net_arch, n_actions)


def check_network_size(
    algo: str,
    net_arch: list[int] | dict[str, list[int]],
    what: str = "net_arch",
    contract: str = "release",
    history: int = 1,
) -> int:
    """``parameter_count`` if it is at most :data:`MAX_PARAMETERS`, else ``ValueError``."""
    count = parameter_count(algo, net_arch, contract, history)
    if count > MAX_PARAMETERS:
        raise ValueError(
            f"{what} {net_arch!r} makes a {algo} network of {count} parameters, above the "
            f"limit of {MAX_PARAMETERS} (what {MAX_WEIGHTS_BYTES} bytes of float32 weights hold)"
        )
    return count


def spaces_contract(obs_space: Any, act_space: Any) -> str | None:
    """The name of the contract (:data:`CONTRACTS`) whose spaces ``obs_space`` and
    ``act_space`` are, judged as a card records them (:func:`space_fields`); None if none.

    >>> spaces_contract(*contract_spaces("receive"))
    'receive'
    """
    got = space_fields(obs_space, act_space)
    for name in CONTRACTS:
        if got == space_fields(*contract_spaces(name)):
            return name
    return None


def _check_spaces(card: Mapping[str, Any], algo: str, source: str) -> str:
    """The card's spaces are exactly one contract's (:data:`CONTRACTS`); return its name.
    ``ValueError`` naming what the card holds and every contract's spaces otherwise."""
    got_obs, got_act = card.get("observation_space"), card.get("action_space")
    contract = None
    for name in CONTRACTS:
        want_obs, want_act = space_fields(*contract_spaces(name))
        if (
            isinstance(got_obs, dict)
            and isinstance(got_act, dict)
            and {k: got_obs.get(k) for k in want_obs} == want_obs
            and {k: got_act.get(k) for k in ("n", "nvec") if k in got_act} == want_act
        ):
            contract = name
    if contract is None:
        known = "; ".join(
            f"{name}: observation {obs}, action {act}"
            for name, (obs, act) in ((n, space_fields(*contract_spaces(n))) for n in CONTRACTS)
        )
        raise ValueError(
            f"policy {source} does not fit the env: its observation space {got_obs!r} and "
            f"action space {got_act!r} are no contract's ({known}). Train a policy for "
            "this env with 'handover-gym train-policy'."
        )
    if contract != "release" and algo != "ppo":
        raise ValueError(
            f"policy card {source}: a {algo} policy cannot command the grip (SB3's {algo} "
            "takes a Discrete action only); PPO can"
        )
    return contract


def _gates(fields: Mapping[str, Any], contract: str, source: str) -> tuple[Any, Any]:
    """The card's ``stop_gate`` (null or N >= 0) and ``release_gate`` (null or a share in
    (0, 1]; absent: null, cards before it), both null on a Receive-v0 card (the gates read
    HandOver's observation layout)."""
    gate = fields.get("stop_gate")
    if gate is not None and (type(gate) not in (int, float) or not math.isfinite(gate) or gate < 0):
        raise ValueError(f"policy card {source}: stop_gate must be null or a finite N >= 0")
    release = fields.get("release_gate")
    if release is not None and (
        type(release) not in (int, float) or not math.isfinite(release) or not 0 < release <= 1
    ):
        raise ValueError(f"policy card {source}: release_gate must be null or a share in (0, 1]")
    if contract == "receive" and (gate is not None or release is not None):
        raise ValueError(
            f"policy card {source}: a Receive-v0 policy's stop_gate and release_gate must be "
            f"null (the gates read HandOver's observation layout), got {gate!r} and {release!r}"
        )
    return gate, release


def _grip_floor(fields: Mapping[str, Any], contract: str, release: Any, source: str) -> str:
    """The law of the card's ``grip_floor`` (``true``: ``"holds"``, ``"graded"``; absent or
    false: ""); only on a grip contract with a release gate (the floor holds until its
    share)."""
    try:
        law = floor_law(fields.get("grip_floor", False))
    except ValueError as err:
        raise ValueError(f"policy card {source}: {err}") from None
    if law and (contract != "grip" or release is None):
        raise ValueError(
            f"policy card {source}: grip_floor needs a grip-commanding HandOver policy with a "
            f"release_gate (contract {contract!r}, release_gate {release!r})"
        )
    return law


def _grip_flag(fields: Mapping[str, Any], key: str, contract: str, source: str) -> bool:
    """A grip contract's boolean card field ``key`` (absent: false): ``release_latch``,
    ``release_stall``."""
    value = fields.get(key, False)
    if type(value) is not bool:
        raise ValueError(f"policy card {source}: {key} must be true or false")
    if value and contract != "grip":
        raise ValueError(
            f"policy card {source}: {key} needs a grip-commanding HandOver policy "
            f"(contract {contract!r})"
        )
    return value


def _max_rise(fields: Mapping[str, Any], contract: str, release: Any, source: str) -> Any:
    """The card's ``release_max_rise`` (absent: null): a share rise in (0, 1], on a HandOver
    card with a release gate only."""
    rise = fields.get("release_max_rise")
    if rise is None:
        return None
    if type(rise) not in (int, float) or not math.isfinite(rise) or not 0 < rise <= 1:
        raise ValueError(f"policy card {source}: release_max_rise must be null or in (0, 1]")
    if contract == "receive" or release is None:
        raise ValueError(
            f"policy card {source}: release_max_rise needs a HandOver policy with a "
            f"release_gate (contract {contract!r}, release_gate {release!r})"
        )
    return float(rise)


def parse_card(fields: Any, source: str) -> PolicyCard:
    """Validate a decoded card (see the module docstring); ``source`` names it in errors."""
    if not isinstance(fields, dict):
        raise ValueError(f"policy card {source} must be a JSON object, got {type(fields).__name__}")
    if fields.get("format") != CARD_FORMAT:
        raise ValueError(
            f"policy card {source}: format must be {CARD_FORMAT!r}, got {fields.get('format')!r}"
        )
    version = fields.get("format_version", 1)
    if type(version) is not int or version not in (1, CARD_VERSION):
        raise ValueError(
            f"policy card {source}: format_version {version!r} is not supported "
            f"(this version reads 1 and {CARD_VERSION})"
        )
    algo = fields.get("algo")
    if algo not in ALGOS:
        raise ValueError(f"policy card {source}: algo must be one of {ALGOS}, got {algo!r}")
    if fields.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"policy card {source}: only 'MlpPolicy' is supported")
    if "net_arch" not in fields:
        raise ValueError(f"policy card {source}: net_arch is missing")
    net_arch = _net_arch(fields["net_arch"], algo, source)
    contract = _check_spaces(fields, algo, source)
    try:
        history = check_history(fields.get("history", 1))
    except ValueError as err:
        raise ValueError(f"policy card {source}: {err}") from None
    check_network_size(algo, net_arch, f"policy card {source}: net_arch", contract, history)
    activation = fields.get("activation_fn", DEFAULT_ACTIVATION[algo] if version == 1 else None)
    if activation not in ACTIVATIONS:
        raise ValueError(
            f"policy card {source}: activation_fn must be one of {ACTIVATIONS}, got {activation!r}"
        )
    policy_class = fields.get("policy_class", POLICY_CLASSES[algo] if version == 1 else None)
    if policy_class != POLICY_CLASSES[algo]:
        raise ValueError(
            f"policy card {source}: policy_class must be {POLICY_CLASSES[algo]!r} for "
            f"{algo}, got {policy_class!r}"
        )
    share = fields.get("share_features_extractor", True)
    if type(share) is not bool:
        raise ValueError(f"policy card {source}: share_features_extractor must be true or false")
    gate, release = _gates(fields, contract, source)
    detector = fields.get("detector", "wpt-rvm")  # absent: the bundled detector
    if detector is not None and (not isinstance(detector, str) or not detector):
        raise ValueError(f"policy card {source}: detector must be null or a non-empty string")
    sha = None
    if version >= 2:
        weights = fields.get("weights")
        sha = weights.get("sha256") if isinstance(weights, dict) else None
        if (
            not isinstance(weights, dict)
            or weights.get("member") != WEIGHTS_MEMBER
            or not isinstance(sha, str)
            or len(sha) != 64
        ):
            raise ValueError(
                f"policy card {source}: weights must be "
                f'{{"member": "{WEIGHTS_MEMBER}", "sha256": <64 hex digits>, ...}}'
            )
    return PolicyCard(
        algo=algo,
        net_arch=net_arch,
        activation_fn=activation,
        share_features_extractor=share,
        stop_gate=None if gate is None else float(gate),
        release_gate=None if release is None else float(release),
        detector=detector,
        weights_sha256=sha,
        version=version,
        fields=fields,
        contract=contract,
        history=history,
        grip_floor=_grip_floor(fields, contract, release, source),
        release_max_rise=_max_rise(fields, contract, release, source),
        release_latch=_grip_flag(fields, "release_latch", contract, source),
        release_stall=_grip_flag(fields, "release_stall", contract, source),
    )


def card_path(zip_path: str | Path) -> Path:
    """The JSON card beside a policy zip (same name, ``.json``)."""
    return Path(zip_path).with_suffix(".json")


def read_card(zip_path: Path) -> tuple[PolicyCard, bytes]:
    """Read and validate the card beside ``zip_path``; also return its bytes (for a digest)."""
    path = card_path(zip_path)
    if not os.path.lexists(path):
        raise ValueError(
            f"policy file {str(zip_path)!r} has no card {path.name!r} beside it: the card holds "
            "the algorithm, network and spaces (SB3's own ones are pickled, and never read)"
        )
    raw = read_regular_file(path, MAX_CARD_BYTES, "policy card")
    fields = parse_json_bytes(raw, f"policy card {str(path)!r}", MAX_JSON_DEPTH)
    return parse_card(fields, repr(str(path))), raw


def network_fields(
    algo: str,
    net_arch: list[int] | dict[str, list[int]],
    activation_fn: str,
    weights: bytes,
    share_features_extractor: bool = True,
    spaces: tuple[Any, Any] | None = None,
    history: int = 1,
) -> dict[str, Any]:
    """The card fields that describe the network and pin its weights (for the trainer).

    ``weights`` are the bytes of the zip's ``policy.pth`` member; ``spaces`` the
    ``(observation_space, action_space)`` the model was trained on (default: the contract's),
    its observation a window of ``history`` frames (the card records one frame's space).
    """
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")
    fields: dict[str, Any] = {
        "format": CARD_FORMAT,
        "format_version": CARD_VERSION,
        "algo": algo,
        "policy": "MlpPolicy",
        "policy_class": POLICY_CLASSES[algo],
        "net_arch": net_arch,
        "activation_fn": activation_fn,
    }
    if algo == "ppo":
        fields["share_features_extractor"] = bool(share_features_extractor)
    obs_space, act_space = spaces if spaces is not None else contract_spaces()
    if check_history(history) > 1:
        obs_space = _frame_space(obs_space, history)
    if spaces_contract(obs_space, act_space) is None:
        raise ValueError(
            f"spaces {space_fields(obs_space, act_space)} are no policy contract's "
            f"({', '.join(CONTRACTS)}): a card of them would not load"
        )
    fields["observation_space"], fields["action_space"] = space_fields(obs_space, act_space)
    fields["history"] = history
    fields["weights"] = {
        "member": WEIGHTS_MEMBER,
        "sha256": hashlib.sha256(weights).hexdigest(),
        "bytes": len(weights),
    }
    return fields


def _frame_space(window: Any, history: int) -> Any:
    """One frame's space of a window of ``history`` frames (a 1-D ``Box``: its last part)."""
    from gymnasium import spaces as gym_spaces

    shape: tuple[int, ...] = tuple(getattr(window, "shape", None) or ())
    if not isinstance(window, gym_spaces.Box) or len(shape) != 1 or shape[0] % history:
        raise ValueError(
            f"observation space {window!r} is no window of {history} frames of a 1-D Box"
        )
    size = shape[0] // history
    return gym_spaces.Box(window.low[-size:], window.high[-size:], dtype=window.dtype)


# -- weights and the policy object ----------------------------------------------------------------
def _check_tensor_archive(raw: bytes, source: str) -> None:
    """``policy.pth`` is the zip ``torch.save`` writes, every record stored uncompressed (so
    no record holds more bytes than the member itself)."""
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError) as err:
        raise ValueError(
            f"policy file {source}: {WEIGHTS_MEMBER!r} is not a plain tensor file ({err})"
        ) from None
    for info in infos:
        if info.compress_type != zipfile.ZIP_STORED or info.file_size > len(raw):
            raise ValueError(
                f"policy file {source}: {WEIGHTS_MEMBER!r} record {info.filename!r} is "
                f"compressed or larger than the file ({info.file_size} bytes); torch.save "
                "writes stored records"
            )


def load_weights(
    raw: bytes, source: str, expected: Mapping[str, tuple[int, ...]] | None = None
) -> dict[str, Any]:
    """A ``state_dict`` from ``policy.pth`` bytes, unpickling nothing but tensors.

    Every tensor's layout is checked before any of its values is read: a dense,
    floating-point, contiguous CPU tensor whose elements lie inside its own storage (an
    ``expand``-ed tensor may declare billions of elements over a few bytes), the storages
    together no larger than ``raw``; with ``expected`` (name -> shape, the card's network),
    exactly those names and shapes. Only then are the values checked to be finite.
    """
    import torch

    _check_tensor_archive(raw, source)
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises UnpicklingError, RuntimeError, EOFError ...
        raise ValueError(
            f"policy file {source}: {WEIGHTS_MEMBER!r} is not a plain tensor file "
            f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})"
        ) from None
    if not isinstance(state, dict) or not state:
        raise ValueError(f"policy file {source}: {WEIGHTS_MEMBER!r} holds no state_dict")
    storages: dict[int, int] = {}
    for key, value in state.items():
        if not isinstance(key, str) or not isinstance(value, torch.Tensor):
            raise ValueError(f"policy file {source}: {WEIGHTS_MEMBER!r} entry {key!r} is no tensor")
        what = f"policy file {source}: weights {key!r}"
        if value.layout != torch.strided or value.is_quantized or value.device.type != "cpu":
            raise ValueError(f"{what} are not a dense CPU tensor ({value.layout})")
        if not value.is_floating_point():
            raise ValueError(f"{what} are not finite floating-point numbers ({value.dtype})")
        shape = tuple(int(n) for n in value.shape)
        if expected is not None and key in expected and shape != tuple(expected[key]):
            raise ValueError(
                f"{what} have shape {list(shape)}: they do not fit the network of its card, "
                f"which needs {list(expected[key])}"
            )
        storage = value.untyped_storage()
        needed = (value.storage_offset() + math.prod(shape)) * value.element_size()
        if not value.is_contiguous() or needed > storage.nbytes():
            raise ValueError(
                f"{what} declare {math.prod(shape)} elements (shape {list(shape)}, strides "
                f"{list(value.stride())}) over a storage of {storage.nbytes()} bytes"
            )
        storages[storage.data_ptr()] = storage.nbytes()
    if sum(storages.values()) > len(raw):
        raise ValueError(
            f"policy file {source}: {WEIGHTS_MEMBER!r} declares {sum(storages.values())} bytes "
            f"of tensors in {len(raw)} bytes"
        )
    if expected is not None and set(state) != set(expected):
        missing, extra = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
        raise ValueError(
            f"policy file {source}: the weights do not fit the network of its card "
            f"(missing {missing}, unexpected {extra})"
        )
    for key, value in state.items():
        if not bool(torch.isfinite(value).all()):
            raise ValueError(
                f"policy file {source}: weights {key!r} are not finite floating-point numbers"
            )
    return state


def _no_learning(_progress_remaining: float) -> float:
    """Learning-rate schedule of a loaded policy (it is never trained further)."""
    return 0.0


def build_policy(card: PolicyCard, state: Mapping[str, Any], source: str) -> Any:
    """The SB3 policy object the card describes, with ``state`` loaded (strict)."""
    return load_state(new_network(card, source), card, state, source)


def new_network(card: PolicyCard, source: str) -> Any:
    """The SB3 policy object the card describes, with fresh weights (its size was bounded by
    :func:`check_network_size` when the card was read)."""
    activation = activation_class(card.activation_fn)
    obs_space, act_space = network_spaces(card.contract, card.history)
    policy: Any
    if card.algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy

        policy = ActorCriticPolicy(
            obs_space,
            act_space,
            lr_schedule=_no_learning,
            net_arch=card.net_arch,
            activation_fn=activation,
            ortho_init=False,  # the weights are loaded below
            share_features_extractor=card.share_features_extractor,
        )
    else:
        from stable_baselines3.dqn.policies import DQNPolicy

        if not isinstance(card.net_arch, list):
            raise ValueError(f"policy card {source}: DQN net_arch must be a list")
        policy = DQNPolicy(
            obs_space,
            act_space,
            lr_schedule=_no_learning,
            net_arch=card.net_arch,
            activation_fn=activation,
        )
    return policy


def load_state(policy: Any, card: PolicyCard, state: Mapping[str, Any], source: str) -> Any:
    """``policy`` with ``state`` loaded (strict), frozen for acting."""
    import torch

    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as err:
        first = str(err).splitlines()
        raise ValueError(
            f"policy file {source}: the weights do not fit the network of its card "
            f"({card.algo}, net_arch={card.net_arch}): {' '.join(s.strip() for s in first[:3])}"
        ) from None
    policy.set_training_mode(False)
    with torch.no_grad():
        for parameter in policy.parameters():
            parameter.requires_grad_(False)
    return policy


@dataclass(frozen=True)
class LoadedPolicy:
    """A policy read by :func:`load_policy_file`, with digests of both files."""

    policy: Any
    card: PolicyCard
    zip_sha256: str
    card_sha256: str


def load_policy_file(zip_path: Path) -> LoadedPolicy:
    """Read a policy zip and its card without unpickling anything (see the module docstring)."""
    source = repr(str(zip_path))
    zip_raw = read_regular_file(zip_path, MAX_ZIP_BYTES, "policy file")
    card, card_raw = read_card(zip_path)
    weights_raw = read_zip_member(zip_raw, WEIGHTS_MEMBER, zip_path, MAX_WEIGHTS_BYTES)
    if card.weights_sha256 is not None:
        got = hashlib.sha256(weights_raw).hexdigest()
        if got != card.weights_sha256:
            raise ValueError(
                f"policy file {source}: its {WEIGHTS_MEMBER!r} (sha256 {got[:16]}...) is not "
                f"the one its card {card_path(zip_path).name!r} describes "
                f"({card.weights_sha256[:16]}...)"
            )
    network = new_network(card, source)
    expected = {k: tuple(v.shape) for k, v in network.state_dict().items()}
    state = load_weights(weights_raw, source, expected)
    return LoadedPolicy(
        policy=load_state(network, card, state, source),
        card=card,
        zip_sha256=hashlib.sha256(zip_raw).hexdigest(),
        card_sha256=hashlib.sha256(card_raw).hexdigest(),
    )
