"""The learned policy: its stop gate, and loading that never unpickles anything from the file.

Policy files here are built by hand (a zip with ``policy.pth`` written by ``torch.save`` of a
``state_dict``, as SB3's ``save`` writes it, and a card from ``network_fields``), so the tests
need no training and no MuJoCo.
"""

from __future__ import annotations

import base64
import io
import json
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.dqn.policies import DQNPolicy

from handover_gym.envs.spaces import (
    GRAVITY,
    GRIPPER_MASS,
    OBS,
    OBS_SIZE,
    Action,
    action_space,
    observation_space,
)
from handover_gym.policies import LearnedPolicy, make_policy
from handover_gym.policies import policy_file as pf
from handover_gym.policies.history import ObservationHistory
from handover_gym.policies.learned import BUNDLED_POLICY, gate_release, gate_stop

RECORDED = Path(__file__).parent / "data" / "handover_v0_observations.npy"


def _no_lr(_: float) -> float:
    return 0.0


def tiny_network(algo: str = "ppo", net_arch: Any = (8,), seed: int = 0) -> Any:
    torch.manual_seed(seed)
    if algo == "ppo":
        return ActorCriticPolicy(
            observation_space(), action_space(), _no_lr, net_arch=list(net_arch)
        )
    return DQNPolicy(observation_space(), action_space(), _no_lr, net_arch=list(net_arch))


def weights_bytes(network: Any) -> bytes:
    buf = io.BytesIO()
    torch.save(network.state_dict(), buf)
    return buf.getvalue()


class Payload:
    """Unpickling this creates ``marker`` (harmless stand-in for arbitrary code)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.mkdir, (str(self.marker),))


def write_policy(
    folder: Path,
    network: Any = None,
    algo: str = "ppo",
    net_arch: Any = (8,),
    activation: str = "tanh",
    card: dict[str, Any] | None = None,
    members: dict[str, bytes] | None = None,
    weights: bytes | None = None,
    name: str = "policy",
) -> Path:
    """A policy zip + card in ``folder``; ``card`` entries override (``None`` deletes)."""
    network = network if network is not None else tiny_network(algo, net_arch)
    weights = weights_bytes(network) if weights is None else weights
    zip_path = folder / f"{name}.zip"
    with zipfile.ZipFile(zip_path, "w") as z:
        z.writestr(pf.WEIGHTS_MEMBER, weights)
        for member, data in (members or {}).items():
            z.writestr(member, data)
    fields = pf.network_fields(algo, list(net_arch), activation, weights)
    fields.update({"stop_gate": 3.0, "detector": "wpt-rvm"})
    for key, value in (card or {}).items():
        if value is None:
            fields.pop(key, None)
        else:
            fields[key] = value
    pf.card_path(zip_path).write_text(json.dumps(fields))
    return zip_path


def sb3_data_with_payload(marker: Path) -> bytes:
    """An SB3 ``data`` member whose spaces are cloudpickled payloads, as SB3's loader reads."""
    blob = base64.b64encode(pickle.dumps(Payload(marker))).decode()
    entry = {":type:": "<class 'gymnasium.spaces.box.Box'>", ":serialized:": blob}
    return json.dumps({"observation_space": entry, "action_space": entry, "policy_class": entry})


# -- the stop gate ------------------------------------------------------------------------------
def test_gate_stop_turns_stop_and_retract_into_continue_below_the_gate() -> None:
    obs = np.zeros((6, OBS_SIZE), dtype=np.float32)
    obs[:, OBS.force_peak.start] = [0.0, 3.0, 3.01, 0.0, 10.0, 0.0]
    act = np.array([Action.STOP, Action.RETRACT, Action.STOP, Action.RELEASE, Action.RETRACT, 0])
    gated = gate_stop(act, obs, 3.0)
    assert gated.tolist() == [0, 0, Action.STOP, Action.RELEASE, Action.RETRACT, 0]
    assert act[0] == Action.STOP  # the input is not modified
    assert gate_stop(act, obs, None).tolist() == act.tolist()
    # the gate reads force_peak, nothing else
    other = obs.copy()
    other[:, : OBS.force_peak.start] = 99.0
    other[:, OBS.force_peak.stop :] = 99.0
    assert gate_stop(act, other, 3.0).tolist() == gated.tolist()
    assert int(gate_stop(np.asarray(Action.STOP), obs[0], 3.0)) == Action.CONTINUE


def always(network: Any, action: int) -> Any:
    """Make a PPO network choose ``action`` whatever it sees."""
    with torch.no_grad():
        network.action_net.weight.zero_()
        network.action_net.bias.fill_(-10.0)
        network.action_net.bias[action] = 10.0
    return network


@pytest.mark.parametrize("action", [Action.STOP, Action.RETRACT])
def test_learned_policy_applies_its_cards_stop_gate(tmp_path: Path, action: int) -> None:
    path = write_policy(tmp_path, always(tiny_network(), action), card={"stop_gate": 2.5})
    policy = make_policy("learned", path=path)
    obs = np.zeros((3, OBS_SIZE), dtype=np.float32)
    obs[:, OBS.force_peak.start] = [0.0, 2.5, 2.6]
    a, _ = policy.predict(obs)
    assert a.tolist() == [Action.CONTINUE, Action.CONTINUE, action]
    assert int(policy.predict(obs[0], deterministic=False)[0]) == Action.CONTINUE
    ungated = write_policy(
        tmp_path, always(tiny_network(), action), name="u", card={"stop_gate": None}
    )
    assert make_policy("learned", path=ungated).predict(obs)[0].tolist() == [action] * 3
    release = write_policy(tmp_path, always(tiny_network(), Action.RELEASE), name="r")
    assert make_policy("learned", path=release).predict(obs)[0].tolist() == [Action.RELEASE] * 3


def test_learned_policy_applies_its_cards_release_gate(tmp_path: Path) -> None:
    path = write_policy(
        tmp_path, always(tiny_network(), Action.RELEASE), name="g", card={"release_gate": 0.75}
    )
    policy = make_policy("learned", path=path)
    assert policy.params()["release_gate"] == 0.75
    gripper = GRIPPER_MASS * GRAVITY
    obs = np.zeros((3, OBS_SIZE), dtype=np.float32)
    obs[:, OBS.payload_weight.start] = gripper + 8.0  # an 8 N object
    obs[:, OBS.held_load.start] = [gripper + 8.0, gripper + 2.2, gripper + 1.9]  # 0, 72, 76 %
    assert policy.predict(obs)[0].tolist() == [Action.CONTINUE, Action.CONTINUE, Action.RELEASE]
    # after a release the payload is the gripper alone: no share, no release
    obs[:, OBS.payload_weight.start] = gripper
    assert policy.predict(obs)[0].tolist() == [Action.CONTINUE] * 3
    for bad in (0, 1.5, "0.7", float("inf")):
        broken = write_policy(
            tmp_path, always(tiny_network(), Action.RELEASE), name="b", card={"release_gate": bad}
        )
        with pytest.raises(ValueError, match="release_gate must be null or a share"):
            make_policy("learned", path=broken)


# -- the bundled policy -------------------------------------------------------------------------
def test_bundled_policy_acts_as_sb3s_own_loader_on_recorded_observations() -> None:
    from stable_baselines3 import PPO

    policy = make_policy("learned")
    assert policy.path == BUNDLED_POLICY and policy.card.version == pf.CARD_VERSION
    obs = np.load(RECORDED, allow_pickle=False)  # HandOver-v0 observations, wpt-rvm detector
    reference = PPO.load(BUNDLED_POLICY, device="cpu")  # trusted file: SB3's loader is safe here
    # the network reads the card's window of observations, oldest first (one episode's)
    history = ObservationHistory(policy.card.history, OBS_SIZE)
    windows = np.stack([history.push(o) for o in obs])
    assert reference.observation_space.shape == windows.shape[1:]
    raw, _ = reference.predict(windows, deterministic=True)
    expected = gate_release(
        gate_stop(raw, obs, policy.card.stop_gate), obs, policy.card.release_gate
    )
    assert (expected != raw).any() and len(set(raw.tolist())) >= 2  # gated and varied cases
    policy.reset()
    assert [int(policy.predict(o)[0]) for o in obs] == expected.tolist()
    with torch.no_grad():
        t = torch.as_tensor(windows)
        ours = policy.policy.get_distribution(t).distribution.logits
        theirs = reference.policy.get_distribution(t).distribution.logits
    assert torch.equal(ours, theirs)
    assert policy.env_kwargs() == {"detector": policy.card.detector}
    assert policy.params()["sha256"] and policy.params()["card_sha256"]


# -- files that must not run code ---------------------------------------------------------------
def test_a_payload_in_the_sb3_data_never_runs(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    # the payload is live: SB3's own loader runs it
    live = tmp_path / "sb3_ran_the_payload"
    probe = write_policy(tmp_path, name="probe", members={"data": sb3_data_with_payload(live)})
    with pytest.raises(Exception):  # noqa: B017  (SB3 fails after the payload ran)
        PPO.load(probe, device="cpu")
    assert live.exists()
    # our loader never reads `data`: the weights load, the payload never runs
    marker = tmp_path / "payload_ran"
    network = tiny_network()
    members = {
        "data": sb3_data_with_payload(marker),
        "pytorch_variables.pth": pickle.dumps(Payload(marker)),
        "policy.optimizer.pth": pickle.dumps(Payload(marker)),
    }
    path = write_policy(tmp_path, network, members=members)
    policy = make_policy("learned", path=path)
    obs = np.random.default_rng(0).normal(size=(16, OBS_SIZE)).astype(np.float32)
    expected = gate_stop(network.predict(obs, deterministic=True)[0], obs, 3.0)
    assert policy.predict(obs)[0].tolist() == expected.tolist()
    assert not marker.exists()


def test_a_payload_in_the_weights_is_refused_without_running(tmp_path: Path) -> None:
    marker = tmp_path / "payload_ran"
    buf = io.BytesIO()
    torch.save({"weights": Payload(marker)}, buf)  # torch's own format, with a pickled object
    for weights in (buf.getvalue(), pickle.dumps(Payload(marker))):
        path = write_policy(tmp_path, weights=weights)
        with pytest.raises(ValueError, match="not a plain tensor file") as err:
            make_policy("learned", path=path)
        assert str(path) in str(err.value)
        assert not marker.exists()


# -- bad files: one ValueError naming the file and the problem ----------------------------------
def corrupt(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 64] = b"\0" * 64
    path.write_bytes(bytes(data))


CASES: dict[str, tuple[Any, str]] = {
    "missing zip": (lambda p: p.unlink(), "does not exist"),
    "missing card": (lambda p: pf.card_path(p).unlink(), "no card"),
    "junk zip": (lambda p: p.write_bytes(b"not a zip"), "not a readable zip"),
    "corrupt zip": (corrupt, "corrupt|not a readable zip|not a plain tensor file|sha256"),
    "no weights": (
        lambda p: zipfile.ZipFile(p, "w").writestr("data", "{}"),
        "no 'policy.pth' member",
    ),
    "card not json": (lambda p: pf.card_path(p).write_text("{"), "not valid JSON"),
    "truncated card": (
        lambda p: pf.card_path(p).write_text(pf.card_path(p).read_text()[:40]),
        "not valid JSON",
    ),
    "card list": (lambda p: pf.card_path(p).write_text("[]"), "must be a JSON object"),
    "card algo 5": (
        lambda p: pf.card_path(p).write_text(json.dumps({"format": pf.CARD_FORMAT, "algo": 5})),
        "algo must be one of",
    ),
    "deep card": (lambda p: pf.card_path(p).write_text("[" * 100_000), "nests deeper"),
    "card folder": (
        lambda p: (pf.card_path(p).unlink(), pf.card_path(p).mkdir()),
        "not a regular file",
    ),
    "fifo zip": (lambda p: (p.unlink(), os.mkfifo(p)), "not a regular file"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_files_are_a_value_error_naming_the_file(tmp_path: Path, case: str) -> None:
    path = write_policy(tmp_path)
    damage, message = CASES[case]
    damage(path)
    with pytest.raises(ValueError, match=message) as err:
        make_policy("learned", path=path)
    assert path.stem in str(err.value)


@pytest.mark.parametrize(
    ("card", "message"),
    [
        ({"net_arch": [16]}, "do not fit the network"),
        ({"activation_fn": "softsign"}, "activation_fn"),
        ({"format_version": 3}, "format_version 3"),
        ({"observation_space": {"shape": [4], "dtype": "float32"}}, "does not fit the env"),
        ({"action_space": {"n": 2}}, "does not fit the env"),
        ({"stop_gate": "abc"}, "stop_gate"),
        ({"stop_gate": -1.0}, "stop_gate"),
        ({"weights": None}, "weights must be"),
        ({"policy_class": "DQNPolicy"}, "policy_class"),
        ({"net_arch": [0]}, "layer sizes"),
        ({"net_arch": [10**9]}, "layer sizes"),
        ({"format": "sb3"}, "format must be"),
    ],
)
def test_bad_cards_are_refused(tmp_path: Path, card: dict[str, Any], message: str) -> None:
    path = write_policy(tmp_path, card=card)
    with pytest.raises(ValueError, match=message) as err:
        make_policy("learned", path=path)
    assert path.stem in str(err.value)


def test_bad_load_arguments_name_the_argument(tmp_path: Path) -> None:
    path = write_policy(tmp_path)
    with pytest.raises(ValueError, match="deterministic"):
        make_policy("learned", path=path, deterministic="abc")
    with pytest.raises(ValueError, match="stop_gate"):
        make_policy("learned", path=path, stop_gate=1.0)  # the gate is the card's


def test_weights_the_card_does_not_describe_are_refused(tmp_path: Path) -> None:
    path = write_policy(tmp_path)
    other = write_policy(tmp_path, tiny_network(seed=1), name="other")
    os.replace(other, path)  # same network, other weights, the first card
    with pytest.raises(ValueError, match="is not the one its card"):
        make_policy("learned", path=path)
    network = tiny_network()
    with torch.no_grad():
        network.action_net.bias[0] = float("nan")
    with pytest.raises(ValueError, match="not finite"):
        make_policy("learned", path=write_policy(tmp_path, network, name="nan"))


def test_size_limits_are_checked_before_reading(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_policy(tmp_path)
    size = zipfile.ZipFile(path).getinfo(pf.WEIGHTS_MEMBER).file_size
    monkeypatch.setattr(pf, "MAX_WEIGHTS_BYTES", size - 1)
    with pytest.raises(ValueError, match="above the limit"):
        make_policy("learned", path=path)
    monkeypatch.setattr(pf, "MAX_ZIP_BYTES", path.stat().st_size - 1)
    with pytest.raises(ValueError, match="above the limit"):
        make_policy("learned", path=path)
    monkeypatch.setattr(pf, "MAX_ZIP_BYTES", path.stat().st_size)
    monkeypatch.setattr(pf, "MAX_WEIGHTS_BYTES", size)
    make_policy("learned", path=path)  # exactly at the limits: loads
    monkeypatch.setattr(pf, "MAX_CARD_BYTES", 10)
    with pytest.raises(ValueError, match=r"policy card .* above the limit"):
        make_policy("learned", path=path)


def test_a_zip_bomb_member_is_refused_from_its_declared_size(tmp_path: Path) -> None:
    path = tmp_path / "bomb.zip"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr(pf.WEIGHTS_MEMBER, b"\0" * (pf.MAX_WEIGHTS_BYTES + 1))
    assert path.stat().st_size < 100_000
    with pytest.raises(ValueError, match="above the limit"):
        pf.read_zip_member(path.read_bytes(), pf.WEIGHTS_MEMBER, path, pf.MAX_WEIGHTS_BYTES)


# -- other networks -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("algo", "net_arch", "activation"),
    [("ppo", [8, 4], "relu"), ("dqn", [8], "relu"), ("dqn", [6, 6], "tanh")],
)
def test_networks_load_as_their_card_says(
    tmp_path: Path, algo: str, net_arch: list[int], activation: str
) -> None:
    torch.manual_seed(3)
    cls = ActorCriticPolicy if algo == "ppo" else DQNPolicy
    network = cls(
        observation_space(),
        action_space(),
        _no_lr,
        net_arch=net_arch,
        activation_fn=pf.activation_class(activation),
    )
    path = write_policy(tmp_path, network, algo=algo, net_arch=net_arch, activation=activation)
    policy = LearnedPolicy.load(path)
    obs = np.random.default_rng(1).normal(scale=5.0, size=(32, OBS_SIZE)).astype(np.float32)
    expected = gate_stop(network.predict(obs, deterministic=True)[0], obs, 3.0)
    assert policy.predict(obs)[0].tolist() == expected.tolist()
    assert policy.card.algo == algo and policy.params()["algo"] == algo


def test_version_1_cards_use_sb3s_mlp_defaults(tmp_path: Path) -> None:
    network = tiny_network()
    v1 = {"format_version": None, "policy_class": None, "activation_fn": None, "weights": None}
    policy = make_policy("learned", path=write_policy(tmp_path, network, card=v1))
    assert policy.card.version == 1 and policy.card.activation_fn == "tanh"
    obs = np.random.default_rng(2).normal(size=(8, OBS_SIZE)).astype(np.float32)
    with torch.no_grad():
        t = torch.as_tensor(obs)
        assert torch.equal(
            policy.policy.get_distribution(t).distribution.logits,
            network.get_distribution(t).distribution.logits,
        )


# -- fuzz: any bytes are loaded or refused with a ValueError ------------------------------------
@pytest.fixture(scope="module")
def good_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, bytes]:
    path = write_policy(tmp_path_factory.mktemp("good"))
    return path.read_bytes(), pf.card_path(path).read_bytes()


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    which=st.sampled_from(["zip", "card"]),
    position=st.floats(0.0, 1.0),
    chunk=st.binary(min_size=1, max_size=64),
    truncate=st.booleans(),
)
def test_fuzzed_policy_files_load_or_raise_value_error(
    tmp_path: Path,
    good_files: tuple[bytes, bytes],
    which: str,
    position: float,
    chunk: bytes,
    truncate: bool,
) -> None:
    zip_bytes, card_bytes = good_files
    target = bytearray(zip_bytes if which == "zip" else card_bytes)
    at = int(position * (len(target) - 1))
    target[at : at + len(chunk)] = chunk
    if truncate:
        del target[at + len(chunk) :]
    path = tmp_path / "fuzz.zip"
    path.write_bytes(bytes(target) if which == "zip" else zip_bytes)
    pf.card_path(path).write_bytes(bytes(target) if which == "card" else card_bytes)
    try:
        policy = make_policy("learned", path=path)
    except ValueError as err:
        assert "fuzz" in str(err)
    else:
        a, _ = policy.predict(np.zeros(OBS_SIZE, dtype=np.float32))
        assert 0 <= int(a) < 4


# -- hostile tensors and networks -----------------------------------------------------------------
def _state_with(network: Any, key: str, tensor: torch.Tensor) -> bytes:
    state = dict(network.state_dict())
    state[key] = tensor
    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.getvalue()


def test_an_expanded_tensor_of_the_right_shape_is_refused(tmp_path: Path) -> None:
    # stride 0: one float stands for the whole [8, 29] layer; it used to load
    network = tiny_network()
    key = "mlp_extractor.policy_net.0.weight"
    weights = _state_with(network, key, torch.zeros(1).expand(8, OBS_SIZE))
    path = write_policy(tmp_path, network, weights=weights)
    with pytest.raises(ValueError, match=r"declare 232 elements .* strides \[0, 0\]"):
        make_policy("learned", path=path)


def test_a_tensor_declaring_billions_of_elements_is_refused_cheaply(tmp_path: Path) -> None:
    import resource

    # a 1.6 kB file whose tensor declares 3e9 elements (12 GB) over one float: once it took
    # 20 GB of memory; now its shape is compared with the card's network before any value
    network = tiny_network()
    key = "mlp_extractor.policy_net.0.weight"
    for tensor in (torch.zeros(1).expand(3_000_000_000), torch.zeros(1).expand(8, 10**12)):
        weights = _state_with(network, key, tensor)
        path = write_policy(tmp_path, network, weights=weights)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        with pytest.raises(ValueError, match=r"weights 'mlp_extractor.policy_net.0.weight'"):
            make_policy("learned", path=path)
        grown_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
        assert grown_kb < 200_000
    # a tensor the network does not have, declaring 1e12 elements: refused from its layout
    weights = _state_with(network, "extra", torch.zeros(1).expand(10**12))
    with pytest.raises(ValueError, match=r"'extra' declare 1000000000000 elements"):
        make_policy("learned", path=write_policy(tmp_path, network, weights=weights))


def test_a_compressed_record_in_the_weights_is_refused(tmp_path: Path) -> None:
    network = tiny_network()
    raw = weights_bytes(network)
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(raw)) as zin, zipfile.ZipFile(out, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info), compress_type=zipfile.ZIP_DEFLATED)
    path = write_policy(tmp_path, network, weights=out.getvalue())
    with pytest.raises(ValueError, match="compressed"):
        make_policy("learned", path=path)


@pytest.mark.parametrize(
    "net_arch", [[2048, 2048, 2048], [4096] * 16, {"pi": [4096] * 2, "vf": [8]}]
)
def test_a_card_asking_for_a_huge_network_is_refused_before_building(
    tmp_path: Path, net_arch: Any
) -> None:
    path = write_policy(tmp_path, card={"net_arch": net_arch})
    with pytest.raises(ValueError, match=r"net_arch .* parameters, above the limit of 8388608"):
        make_policy("learned", path=path)


@pytest.mark.parametrize(
    ("algo", "net_arch"), [("ppo", [8, 4]), ("ppo", {"pi": [8], "vf": [6, 3]}), ("dqn", [5, 7])]
)
def test_parameter_count_is_the_networks(algo: str, net_arch: Any) -> None:
    cls = ActorCriticPolicy if algo == "ppo" else DQNPolicy
    network = cls(observation_space(), action_space(), _no_lr, net_arch=net_arch)
    assert pf.parameter_count(algo, net_arch) == sum(
        v.numel() for v in network.state_dict().values()
    )


def test_policy_file_doctests() -> None:
    import doctest

    result = doctest.testmod(pf)
    assert result.failed == 0 and result.attempted > 0
