"""A learned Receive-v0 policy (``MultiDiscrete([3, 12])`` on ``Box(27,)``): its card, its
loading, and the refusals between it and HandOver's contracts.

Policy files are built by hand, as in ``test_learned.py``: no training, no MuJoCo.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import ActorCriticPolicy

from handover_gym.envs.receive_spaces import (
    RECEIVE_OBS_SIZE,
    receive_action_space,
    receive_observation_space,
)
from handover_gym.envs.spaces import OBS_SIZE
from handover_gym.policies import LearnedPolicy, make_policy
from handover_gym.policies import policy_file as pf
from handover_gym.policies.learned import (
    BUNDLED_RECEIVE_POLICY,
    gate_release,
    gate_stop,
    load_receive_policy,
)
from handover_gym.policies.receive import RECEIVE_POLICIES


def _no_lr(_: float) -> float:
    return 0.0


def receive_network(net_arch: tuple[int, ...] = (8,), seed: int = 0) -> ActorCriticPolicy:
    torch.manual_seed(seed)
    return ActorCriticPolicy(
        receive_observation_space(), receive_action_space(), _no_lr, net_arch=list(net_arch)
    )


def write_receive_policy(
    folder: Path, network: Any = None, card: dict[str, Any] | None = None
) -> Path:
    """A Receive policy's zip + card in ``folder``; ``card`` entries override."""
    network = network if network is not None else receive_network()
    buf = io.BytesIO()
    torch.save(network.state_dict(), buf)
    weights = buf.getvalue()
    zip_path = folder / "receive.zip"
    with zipfile.ZipFile(zip_path, "w") as z:
        z.writestr(pf.WEIGHTS_MEMBER, weights)
    fields = pf.network_fields("ppo", [8], "tanh", weights, spaces=pf.contract_spaces("receive"))
    fields.update({"stop_gate": None, "release_gate": None, "detector": None, **(card or {})})
    pf.card_path(zip_path).write_text(json.dumps(fields))
    return zip_path


def observations(n: int, seed: int = 3) -> np.ndarray:
    space = receive_observation_space()
    space.seed(seed)
    return np.stack([space.sample() for _ in range(n)])


def test_a_receive_card_loads_and_acts_as_its_network(tmp_path: Path) -> None:
    network = receive_network()
    path = write_receive_policy(tmp_path, network)
    card = json.loads(pf.card_path(path).read_text())
    assert card["observation_space"] == {"shape": [RECEIVE_OBS_SIZE], "dtype": "float32"}
    assert card["action_space"] == {"nvec": [3, 12]}
    policy = load_receive_policy(path)
    assert policy.card.contract == "receive" and policy.commands_grip
    assert policy.env_kwargs() == {"detector": None}
    obs = observations(16)
    want, _ = network.predict(obs, deterministic=True)
    got, _ = policy.predict(obs, deterministic=True)
    assert got.shape == (16, 2) and np.array_equal(got, want)
    one, _ = policy.predict(obs[0])
    assert one.shape == (2,) and receive_action_space().contains(one.astype(np.int64))
    by_name = make_policy("receive-learned", path=str(path))
    assert np.array_equal(by_name.predict(obs)[0], want)


def test_a_handover_card_is_refused_for_receive(tmp_path: Path) -> None:
    from tests.policies.test_learned import write_policy
    from tests.policies.test_learned_grip import write_grip_policy

    (tmp_path / "binary").mkdir()
    for path in (write_policy(tmp_path / "binary"), write_grip_policy(tmp_path)):
        with pytest.raises(ValueError, match=r"is a HandOver policy .*not a Receive-v0 one"):
            load_receive_policy(path)
        policy = LearnedPolicy.load(path)
        with pytest.raises(ValueError, match=r"acts on HandOver's observations.*\(27,\)"):
            policy.predict(np.zeros(RECEIVE_OBS_SIZE, dtype=np.float32))


def test_a_receive_card_refuses_handover_observations(tmp_path: Path) -> None:
    policy = load_receive_policy(write_receive_policy(tmp_path))
    for size in (OBS_SIZE, OBS_SIZE + 2):
        with pytest.raises(ValueError, match=rf"acts on Receive-v0's observations.*\({size},\)"):
            policy.predict(np.zeros(size, dtype=np.float32))


@pytest.mark.parametrize(
    "card",
    [
        {"action_space": {"nvec": [4, 12]}},  # HandOver-v2's action on Receive's observation
        {"observation_space": {"shape": [31], "dtype": "float32"}},  # and the other way round
        {"action_space": {"nvec": [3, 11]}},
        {"observation_space": {"shape": [27], "dtype": "float64"}},
    ],
)
def test_a_card_of_no_contracts_spaces_is_refused(tmp_path: Path, card: dict[str, Any]) -> None:
    path = write_receive_policy(tmp_path, card=card)
    with pytest.raises(ValueError, match=r"no contract's.*receive: observation") as err:
        LearnedPolicy.load(path)
    assert str(pf.card_path(path)) in str(err.value)


@pytest.mark.parametrize("gate", [{"stop_gate": 3.0}, {"release_gate": 0.75}])
def test_a_receive_card_with_a_gate_is_refused(tmp_path: Path, gate: dict[str, float]) -> None:
    path = write_receive_policy(tmp_path, card=gate)
    with pytest.raises(ValueError, match="Receive-v0 policy's stop_gate and release_gate"):
        LearnedPolicy.load(path)


def test_the_gates_refuse_receive_observations() -> None:
    obs = np.zeros((2, RECEIVE_OBS_SIZE), dtype=np.float32)
    action = np.zeros((2, 2), dtype=np.int64)
    with pytest.raises(ValueError, match="stop gate reads HandOver's observation layout"):
        gate_stop(action, obs, 3.0)
    with pytest.raises(ValueError, match="release gate reads HandOver's observation layout"):
        gate_release(action, obs, 0.75)
    assert gate_stop(action, obs, None) is action  # no gate: nothing read


def test_parameter_count_of_a_receive_network_is_the_networks() -> None:
    network = receive_network((16, 8))
    count = pf.parameter_count("ppo", [16, 8], "receive")
    assert count == sum(p.numel() for p in network.parameters())


def test_an_unknown_contract_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"unknown policy contract 'receiver'.*receive"):
        pf.contract_spaces("receiver")


def test_the_bundled_receive_policy_loads_by_name() -> None:
    assert "receive-learned" in RECEIVE_POLICIES
    policy = make_policy("receive-learned")
    assert policy.path == BUNDLED_RECEIVE_POLICY and policy.card.contract == "receive"
    card = policy.card.fields
    assert card["env_id"] == "handover_gym/Receive-v0" and card["detector"] is None
    assert 0 <= card["seed"] < 10_000  # evaluation/seeds.py's training range
    assert card["warm_start"]["teacher"] == "receive-scripted"
    for key in ("command", "training_time_s", "steps_per_second", "machine", "evaluation"):
        assert card.get(key), key
    action, _ = policy.predict(observations(1)[0])
    assert receive_action_space().contains(np.asarray(action, dtype=np.int64))
