"""A learned policy that commands the grip (HandOver-v2's ``MultiDiscrete([4, 12])``): its card,
its loading, its gates and its refusals.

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

from handover_gym.envs.spaces import (
    GRAVITY,
    GRIPPER_MASS,
    HOLD_LEVEL,
    OBS,
    OBS_SIZE,
    ArmCommand,
    grip_action_space,
    observation_space,
)
from handover_gym.policies import LearnedPolicy, make_policy
from handover_gym.policies import policy_file as pf
from handover_gym.policies.learned import BUNDLED_GRIP_POLICY, gate_release, gate_stop

GRIP_OBS = OBS_SIZE + 2


def _no_lr(_: float) -> float:
    return 0.0


def grip_network(
    net_arch: tuple[int, ...] = (8,), seed: int = 0, history: int = 1
) -> ActorCriticPolicy:
    """A grip network; with ``history`` k, on a window of k observations."""
    torch.manual_seed(seed)
    obs_space, act_space = pf.network_spaces("grip", history)
    assert history > 1 or (obs_space, act_space) == (
        observation_space(grip=True),
        grip_action_space(),
    )
    return ActorCriticPolicy(obs_space, act_space, _no_lr, net_arch=list(net_arch))


def write_grip_policy(
    folder: Path,
    network: Any = None,
    card: dict[str, Any] | None = None,
    algo: str = "ppo",
    history: int = 1,
) -> Path:
    """A grip policy's zip + card in ``folder`` (of ``history`` frames); ``card`` entries
    override."""
    network = network if network is not None else grip_network(history=history)
    buf = io.BytesIO()
    torch.save(network.state_dict(), buf)
    weights = buf.getvalue()
    zip_path = folder / "grip.zip"
    with zipfile.ZipFile(zip_path, "w") as z:
        z.writestr(pf.WEIGHTS_MEMBER, weights)
    spaces = pf.network_spaces("grip", history)
    fields = pf.network_fields(algo, [8], "tanh", weights, spaces=spaces, history=history)
    fields.update({"stop_gate": None, "detector": "wpt-rvm", **(card or {})})
    pf.card_path(zip_path).write_text(json.dumps(fields))
    return zip_path


def observations(n: int, seed: int = 3) -> np.ndarray:
    """Observations of a grip-commanding version inside its bounds."""
    space = observation_space(grip=True)
    space.seed(seed)
    return np.stack([space.sample() for _ in range(n)])


def test_grip_card_round_trip_acts_as_its_network(tmp_path: Path) -> None:
    network = grip_network()
    path = write_grip_policy(tmp_path, network)
    card = json.loads(pf.card_path(path).read_text())
    assert card["action_space"] == {"nvec": [4, 12]}
    assert card["observation_space"] == {"shape": [GRIP_OBS], "dtype": "float32"}
    policy = LearnedPolicy.load(path)
    assert policy.commands_grip and policy.card.commands_grip
    obs = observations(16)
    want, _ = network.predict(obs, deterministic=True)
    got, _ = policy.predict(obs, deterministic=True)
    assert got.shape == (16, 2) and np.array_equal(got, want)
    one, _ = policy.predict(obs[0], deterministic=True)
    assert one.shape == (2,) and grip_action_space().contains(one.astype(np.int64))


def test_a_binary_card_still_loads_as_binary(tmp_path: Path) -> None:
    from tests.policies.test_learned import write_policy

    policy = LearnedPolicy.load(write_policy(tmp_path))
    assert not policy.commands_grip
    assert json.loads(pf.card_path(policy.path).read_text())["action_space"] == {"n": 4}


@pytest.mark.parametrize(
    ("card", "message"),
    [
        ({"action_space": {"nvec": [4, 11]}}, "no contract's"),
        ({"action_space": {"nvec": [4, 12]}, "observation_space": {"shape": [29]}}, "fit the env"),
        ({"observation_space": {"shape": [31], "dtype": "float32"}, "action_space": {"n": 4}}, ""),
        ({"action_space": {"n": 12}}, "no contract's"),
    ],
)
def test_a_card_whose_spaces_do_not_match_is_refused(
    tmp_path: Path, card: dict[str, Any], message: str
) -> None:
    path = write_grip_policy(tmp_path, card=card)
    with pytest.raises(ValueError, match=f"{message}.*train-policy") as err:
        LearnedPolicy.load(path)
    assert str(pf.card_path(path)) in str(err.value)


def test_a_binary_network_under_a_grip_card_is_refused(tmp_path: Path) -> None:
    from tests.policies.test_learned import tiny_network

    path = write_grip_policy(tmp_path, network=tiny_network("ppo"))
    with pytest.raises(ValueError, match="do not fit the network of its card"):
        LearnedPolicy.load(path)


def test_a_dqn_card_cannot_command_the_grip(tmp_path: Path) -> None:
    path = write_grip_policy(tmp_path, card={"algo": "dqn", "policy_class": "DQNPolicy"})
    with pytest.raises(ValueError, match="dqn policy cannot command the grip"):
        LearnedPolicy.load(path)


def test_a_grip_policy_refuses_a_binary_versions_observation(tmp_path: Path) -> None:
    policy = LearnedPolicy.load(write_grip_policy(tmp_path))
    with pytest.raises(ValueError, match=r"commands the grip.*HandOver-v2.*\(29,\)"):
        policy.predict(np.zeros(OBS_SIZE, dtype=np.float32))


def test_parameter_count_of_a_grip_network_is_the_networks() -> None:
    network = grip_network((16, 8))
    assert pf.parameter_count("ppo", [16, 8], "grip") == sum(
        p.numel() for p in network.parameters()
    )


def _grip_obs(share: float, released: bool = False, force: float = 0.0) -> np.ndarray:
    obs = np.zeros(GRIP_OBS, dtype=np.float32)
    weight = 8.0
    obs[OBS.payload_weight] = GRIPPER_MASS * GRAVITY + weight
    obs[OBS.held_load] = GRIPPER_MASS * GRAVITY + (1.0 - share) * weight
    obs[OBS.released] = float(released)
    obs[OBS.force_peak] = force
    return obs


def test_the_release_gate_holds_grip_level_0_until_the_share_passes() -> None:
    batch = np.stack([_grip_obs(0.5), _grip_obs(0.8), _grip_obs(0.5, released=True)])
    action = np.array([[ArmCommand.CONTINUE, 0]] * 3)
    assert gate_release(action, batch, 0.75).tolist() == [[0, HOLD_LEVEL], [0, 0], [0, 0]]
    low = np.array([[ArmCommand.CONTINUE, 1]] * 3)  # a low grip is no release: it passes
    assert gate_release(low, batch, 0.75).tolist() == low.tolist()
    assert gate_release(action, batch, None).tolist() == action.tolist()


def test_the_stop_gate_gates_the_arm_part_only() -> None:
    batch = np.stack([_grip_obs(0.0, force=1.0), _grip_obs(0.0, force=5.0)] * 2)
    action = np.array(
        [
            [ArmCommand.STOP, 4],
            [ArmCommand.STOP, 4],
            [ArmCommand.RETRACT, 0],
            [ArmCommand.PROBE, 11],
        ]
    )
    gated = gate_stop(action, batch, 3.0)
    assert gated.tolist() == [[0, 4], [2, 4], [0, 0], [1, 11]]
    assert action[0, 0] == ArmCommand.STOP  # the input is not modified


def test_a_binary_action_on_a_grip_observation_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"\[arm, grip level\]"):
        gate_stop(np.array([2, 2, 2]), np.zeros((3, GRIP_OBS)), 3.0)


def test_the_bundled_grip_policy_loads_by_name() -> None:
    policy = make_policy("learned-grip")
    assert policy.commands_grip and policy.path == BUNDLED_GRIP_POLICY
    card = policy.card.fields
    assert card["env_id"] == "handover_gym/HandOver-v2" and card["detector"] == "wpt-rvm"
    assert 0 <= card["seed"] < 10_000  # evaluation/seeds.py's training range
    for key in ("command", "training_time_s", "steps_per_second", "machine"):
        assert card.get(key), key
    action, _ = policy.predict(observations(1)[0])
    assert grip_action_space().contains(np.asarray(action, dtype=np.int64))


# -- the grip floor ------------------------------------------------------------------------------
def _floor_obs(held: float, weight: float = 8.0, released: bool = False) -> np.ndarray:
    """A grip observation: the robot holds ``held`` N of a ``weight`` N object."""
    obs = np.zeros(GRIP_OBS, dtype=np.float32)
    obs[OBS.payload_weight] = GRIPPER_MASS * GRAVITY + weight
    obs[OBS.held_load] = GRIPPER_MASS * GRAVITY + held
    obs[OBS.released] = 1.0 if released else 0.0
    return obs


def test_the_grip_floor_raises_a_grip_too_weak_for_the_held_load() -> None:
    from handover_gym.policies.learned import gate_grip_floor

    # 7 N held: 3.5 N per pad at friction 1, the ladder's 4.0 N (level 3)
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(7.0), 0.75).tolist() == [0, 3]
    assert gate_grip_floor(np.array([0, 5]), _floor_obs(7.0), 0.75).tolist() == [0, 5]
    # level 0 is the release gate's; past the share, after the release, or off: unchanged
    assert gate_grip_floor(np.array([0, 0]), _floor_obs(7.0), 0.75).tolist() == [0, 0]
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(1.5), 0.75).tolist() == [0, 1]
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(7.0, released=True), 0.75).tolist() == [
        0,
        1,
    ]
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(7.0), None).tolist() == [0, 1]
    batch = np.stack([_floor_obs(7.0), _floor_obs(1.0)])
    assert gate_grip_floor(np.array([[0, 1], [2, 1]]), batch, 0.75).tolist() == [[0, 3], [2, 1]]
    # a binary action on HandOver-v1's observation passes
    v1 = _floor_obs(7.0)[:OBS_SIZE]
    assert int(gate_grip_floor(np.array(1), v1, 0.75)) == 1


def test_the_graded_floor_keeps_graded_releases_margin() -> None:
    from handover_gym.policies.learned import gate_grip_floor

    # 3.3 N held: level 1 holds 3.8 N, past graded-release's 80 %; its law 0.75 * 3.3 + 1 N
    # takes level 3 (4.0 N), where the no-margin floor leaves level 1
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(3.3), 0.75, "graded").tolist() == [0, 3]
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(3.3), 0.75).tolist() == [0, 1]
    # 3.0 N held (79 % of 3.8 N): the let-go grip passes; 7 N: 6.25 N per pad, level 5 (8 N)
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(3.0), 0.75, "graded").tolist() == [0, 1]
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(7.0), 0.75, "graded").tolist() == [0, 5]
    # past the share, after the release, a level at the floor or above, or level 0: unchanged
    assert gate_grip_floor(np.array([0, 1]), _floor_obs(1.5), 0.75, "graded").tolist() == [0, 1]
    done = _floor_obs(7.0, released=True)
    assert gate_grip_floor(np.array([0, 1]), done, 0.75, "graded").tolist() == [0, 1]
    assert gate_grip_floor(np.array([0, 6]), _floor_obs(7.0), 0.75, "graded").tolist() == [0, 6]
    assert gate_grip_floor(np.array([0, 0]), _floor_obs(7.0), 0.75, "graded").tolist() == [0, 0]
    with pytest.raises(ValueError, match="grip floor law must be one of"):
        gate_grip_floor(np.array([0, 1]), _floor_obs(7.0), 0.75, "margin")


def test_a_card_with_the_graded_floor_applies_it(tmp_path: Path) -> None:
    zip_path = write_grip_policy(tmp_path, card={"release_gate": 0.75, "grip_floor": "graded"})
    policy = LearnedPolicy.load(zip_path)
    assert policy.card.grip_floor == "graded" and policy.params()["grip_floor"] == "graded"
    policy.policy.predict = lambda *a, **k: (np.array([ArmCommand.CONTINUE, 1]), None)
    assert policy.predict(_floor_obs(3.3))[0].tolist() == [0, 3]


def test_a_card_with_the_grip_floor_applies_it(tmp_path: Path) -> None:
    zip_path = write_grip_policy(tmp_path, card={"release_gate": 0.75, "grip_floor": True})
    policy = LearnedPolicy.load(zip_path)
    assert policy.card.grip_floor and policy.params()["grip_floor"] is True
    policy.policy.predict = lambda *a, **k: (np.array([ArmCommand.CONTINUE, 1]), None)
    assert policy.predict(_floor_obs(7.0))[0].tolist() == [0, 3]
    plain = LearnedPolicy.load(write_grip_policy(tmp_path, card={"release_gate": 0.75}))
    assert "grip_floor" not in plain.params()
    plain.policy.predict = lambda *a, **k: (np.array([ArmCommand.CONTINUE, 1]), None)
    assert plain.predict(_floor_obs(7.0))[0].tolist() == [0, 1]


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"grip_floor": 1}, "grip_floor must be true, false or one of"),
        ({"grip_floor": "tight"}, "grip_floor must be true, false or one of"),
        ({"grip_floor": True}, "grip_floor needs .* release_gate"),
    ],
)
def test_a_bad_grip_floor_is_refused(tmp_path: Path, fields: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LearnedPolicy.load(write_grip_policy(tmp_path, card=fields))


def _network_always(policy: LearnedPolicy, action: list[int]) -> None:
    """Make ``policy``'s network answer ``action`` for every observation (one or a batch)."""
    answer = np.asarray(action, dtype=np.int64)
    policy.policy.predict = lambda obs, *a, **k: (np.tile(answer, (*np.shape(obs)[:-1], 1)), None)


# -- the release latch ---------------------------------------------------------------------------
def test_the_latch_keeps_the_let_go_for_the_episode() -> None:
    from handover_gym.policies.learned import gate_latch

    holding, let_go = _floor_obs(3.0), _floor_obs(0.0, released=True)
    assert gate_latch(np.array([0, 9]), holding, False)[0].tolist() == [0, 9]
    action, latched = gate_latch(np.array([2, 9]), let_go, False)
    assert action.tolist() == [2, 0] and latched  # the arm command passes
    # the released flag falls once a regrip is commanded: the latch does not
    action, latched = gate_latch(np.array([0, 9]), holding, True)
    assert action.tolist() == [0, 0] and latched
    assert gate_latch(np.array(1), holding[:OBS_SIZE], True)[0].tolist() == 1  # binary: passes
    # a let-go at a collision stop (the object pressed on an obstacle) does not latch
    at_stop = let_go.copy()
    at_stop[OBS.phase] = [0.0, 0.0, 1.0, 0.0]
    action, latched = gate_latch(np.array([2, 9]), at_stop, False)
    assert action.tolist() == [2, 9] and not latched


def test_a_card_with_the_latch_never_closes_again(tmp_path: Path) -> None:
    zip_path = write_grip_policy(tmp_path, card={"release_gate": 0.75, "release_latch": True})
    policy = LearnedPolicy.load(zip_path)
    assert policy.params()["release_latch"] is True
    _network_always(policy, [ArmCommand.CONTINUE, 9])
    assert policy.predict(_floor_obs(3.0))[0].tolist() == [0, 9]
    assert policy.predict(_floor_obs(0.0, released=True))[0].tolist() == [0, 0]
    assert policy.predict(_floor_obs(3.0))[0].tolist() == [0, 0]  # latched
    policy.reset()  # a new episode
    assert policy.predict(_floor_obs(3.0))[0].tolist() == [0, 9]
    with pytest.raises(ValueError, match="one observation at a time"):
        policy.predict(np.stack([_floor_obs(3.0)] * 2))
    assert "release_latch" not in LearnedPolicy.load(write_grip_policy(tmp_path)).params()


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"release_latch": 1}, "release_latch must be true or false"),
        ({"release_latch": "yes"}, "release_latch must be true or false"),
    ],
)
def test_a_bad_latch_is_refused(tmp_path: Path, fields: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        LearnedPolicy.load(write_grip_policy(tmp_path, card=fields))


# -- the stall rule ------------------------------------------------------------------------------
def _let_go_obs(share: float, command: float = 1.9, released: bool = False) -> np.ndarray:
    """The robot at grip ``command`` N, the partner carrying ``share`` of 7.4 N."""
    from handover_gym.envs.spaces import OBS_GRIP_COMMAND

    obs = _floor_obs((1.0 - share) * 7.4, weight=7.4, released=released)
    obs[OBS_GRIP_COMMAND] = command
    return obs


def test_the_stall_gate_grips_again_when_the_share_stops_rising() -> None:
    from handover_gym.policies.learned import StallGate

    gate = StallGate()
    # a firm grasp: the share keeps rising at the let-go grip, the gate passes
    levels = [int(gate(np.array([0, 1]), _let_go_obs(0.5 + 0.04 * i))[1]) for i in range(10)]
    assert levels == [1] * 10
    gate.reset()
    # a weak grip at its hold: after five periods without a rise of 0.05, the load-following
    # grip (0.75 * 3.3 N + 1 N: level 3) until the share reaches 75 %
    levels = [int(gate(np.array([0, 1]), _let_go_obs(0.55))[1]) for _ in range(8)]
    assert levels == [1] * 5 + [3] * 3
    assert int(gate(np.array([0, 1]), _let_go_obs(0.6, command=4.0))[1]) == 3  # still stalled
    assert int(gate(np.array([0, 1]), _let_go_obs(0.8, command=4.0))[1]) == 1  # past 75 %
    assert int(gate(np.array([0, 6]), _let_go_obs(0.55))[1]) == 6  # a higher level passes
    assert int(gate(np.array([0, 0]), _let_go_obs(0.55, released=True))[1]) == 0
    assert int(gate(np.array(1), _let_go_obs(0.55)[:OBS_SIZE])) == 1  # binary: passes


def test_a_card_with_the_stall_rule_applies_it(tmp_path: Path) -> None:
    zip_path = write_grip_policy(tmp_path, card={"release_gate": 0.75, "release_stall": True})
    policy = LearnedPolicy.load(zip_path)
    assert policy.params()["release_stall"] is True
    _network_always(policy, [ArmCommand.CONTINUE, 1])
    levels = [int(policy.predict(_let_go_obs(0.55))[0][1]) for _ in range(7)]
    assert levels == [1] * 5 + [3] * 2
    policy.reset()  # a new episode: no stall
    assert int(policy.predict(_let_go_obs(0.55))[0][1]) == 1
    with pytest.raises(ValueError, match="one observation at a time"):
        policy.predict(np.stack([_let_go_obs(0.55)] * 2))
    assert "release_stall" not in LearnedPolicy.load(write_grip_policy(tmp_path)).params()
    with pytest.raises(ValueError, match="release_stall must be true or false"):
        LearnedPolicy.load(write_grip_policy(tmp_path, card={"release_stall": 1}))


# -- the steady share ----------------------------------------------------------------------------
def test_a_release_waits_for_a_share_that_did_not_jump() -> None:
    from handover_gym.policies.learned import gate_steady

    before, jump, steady = _floor_obs(6.0), _floor_obs(0.0), _floor_obs(5.5)
    # 0.25 -> 1.0 in one period: held; 0.25 -> 0.31: passes; no previous: held
    assert gate_steady(np.array([0, 0]), jump, before, 0.15).tolist() == [0, HOLD_LEVEL]
    assert gate_steady(np.array([0, 0]), steady, before, 0.15).tolist() == [0, 0]
    assert gate_steady(np.array([0, 0]), jump, None, 0.15).tolist() == [0, HOLD_LEVEL]
    assert gate_steady(np.array([0, 0]), jump, before, None).tolist() == [0, 0]
    assert gate_steady(np.array([0, 3]), jump, before, 0.15).tolist() == [0, 3]
    # a binary release on HandOver-v1's observation becomes continue
    v1 = int(gate_steady(np.array(1), jump[:OBS_SIZE], before[:OBS_SIZE], 0.15))
    assert v1 == int(ArmCommand.CONTINUE)


def test_a_card_with_release_max_rise_compares_with_the_previous_observation(
    tmp_path: Path,
) -> None:
    zip_path = write_grip_policy(tmp_path, card={"release_gate": 0.75, "release_max_rise": 0.15})
    policy = LearnedPolicy.load(zip_path)
    assert policy.params()["release_max_rise"] == 0.15
    _network_always(policy, [0, 0])
    policy.reset()
    assert policy.predict(_floor_obs(6.0))[0].tolist() == [0, HOLD_LEVEL]  # no previous
    assert policy.predict(_floor_obs(0.0))[0].tolist() == [0, HOLD_LEVEL]  # jumped to 1.0
    assert policy.predict(_floor_obs(0.0))[0].tolist() == [0, 0]  # steady at 1.0
    with pytest.raises(ValueError, match="one observation at a time"):
        policy.predict(np.stack([_floor_obs(0.0)] * 2))


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"release_gate": 0.75, "release_max_rise": 0.0}, r"release_max_rise must be null or"),
        ({"release_gate": 0.75, "release_max_rise": "0.1"}, r"release_max_rise must be null or"),
        ({"release_max_rise": 0.15}, "release_max_rise needs .* release_gate"),
    ],
)
def test_a_bad_release_max_rise_is_refused(
    tmp_path: Path, fields: dict[str, Any], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        LearnedPolicy.load(write_grip_policy(tmp_path, card=fields))
