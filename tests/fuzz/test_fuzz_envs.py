"""Fuzz tests of the envs (issue 11): constructor arguments, reset options and actions.

The property, for HandOver-v0, HandOver-v1 and Squeeze-v0: every input either works or raises
``ValueError`` / ``TypeError`` whose message names the argument; nothing else escapes, and a
run that works has only finite numbers in its observations, rewards and ``info["ft"]``
(Squeeze-v0: ``info["channels"]``), observations inside ``observation_space``.

Inputs that Squeeze-v0 currently mishandles are left out of its properties and pinned one by
one as strict xfails (:data:`SQUEEZE_FINDINGS`), so a fix shows up as an XPASS.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.scenario import draw_scenario
from handover_gym.envs.spaces import BEHAVIOURS, OBSTACLES, ORIENTATIONS, RINGS, SPEEDS
from handover_gym.envs.squeeze.squeeze_v0 import SqueezeEnv

FUZZ = settings.get_profile("handover-fuzz")
#: The hand-over env of each version (called like an env class).
HANDOVER_CLASSES = (
    functools.partial(HandOverEnv, version="v0"),
    functools.partial(HandOverEnv, version="v1"),
)
ERRORS = (ValueError, TypeError)


class Opaque:
    """An object of no expected type (and no useful ``repr``)."""

    def __repr__(self) -> str:
        return "<opaque>"


#: Values no argument expects, or that sit on an edge: wrong types, non-finite and huge
#: numbers (an int beyond float range too), empty and unordered containers.
HOSTILE_SCALARS: list[Any] = [
    None,
    True,
    False,
    0,
    1,
    -1,
    2,
    7,
    0.5,
    -0.5,
    1e-300,
    1e200,
    -1e200,
    10**400,
    math.nan,
    math.inf,
    -math.inf,
    "",
    "abc",
    "side",
    b"x",
    [],
    (),
    {},
    set(),
    Opaque(),
    np.float64(0.3),
    np.int64(3),
    np.array([1.0, 2.0]),
]
hostile = st.one_of(
    st.sampled_from(HOSTILE_SCALARS),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.lists(st.sampled_from([None, 0, 1.5, "x", "normal", "firm_grasp"]), max_size=3),
)


def narrowing(universe: Sequence[Any]) -> st.SearchStrategy[Any]:
    """Valid narrowings (ordered, non-empty), unordered ones, or hostile values."""
    items = st.sampled_from(list(universe))
    return st.one_of(
        st.lists(items, min_size=1, max_size=3).map(tuple),
        st.lists(items, min_size=1, max_size=3),
        st.sets(items, min_size=1, max_size=3),
        st.frozensets(items, min_size=1, max_size=3),
        st.just(()),
        items,  # a bare value instead of a collection
        hostile,
    )


def number(low: float, high: float) -> st.SearchStrategy[Any]:
    """In-range numbers, or hostile values."""
    return st.one_of(st.floats(low, high), hostile)


#: Each HandOver constructor argument with what to try for it.
HANDOVER_ARGS: dict[str, st.SearchStrategy[Any]] = {
    "detector": st.one_of(
        st.sampled_from([None, "wpt-rvm", "", "no-such-model", "/nonexistent/model.npz"]), hostile
    ),
    "behaviours": narrowing(BEHAVIOURS),
    "speeds": narrowing(SPEEDS),
    "rings": narrowing(RINGS),
    "orientations": narrowing(tuple(ORIENTATIONS)),
    "obstacles": narrowing(OBSTACLES),
    "obstacle_probability": number(0.0, 1.0),
    "noise_scale": number(0.0, 5.0),
    "frame_skip": st.one_of(st.integers(1, 40), hostile),
    "max_velocity": number(0.1, 3.0),
    "max_acceleration": number(0.5, 20.0),
    "max_jerk": number(5.0, 500.0),
    "collision_deadline": number(0.0, 3.0),
    "outcome_weight": number(0.0, 10.0),
    "delay_weight": number(0.0, 10.0),
    "force_weight": number(0.0, 1.0),
    "render_mode": st.one_of(st.sampled_from([None, "rgb_array", "human"]), hostile),
    "width": st.one_of(st.integers(1, 64), hostile),
    "height": st.one_of(st.integers(1, 64), hostile),
    "camera": st.one_of(st.sampled_from(["side", "front", "top"]), hostile),
    "collision_reflex": st.one_of(st.none(), number(1.0, 200.0)),
}


@st.composite
def handover_kwargs(draw: st.DrawFn) -> dict[str, Any]:
    """One to three constructor arguments (the others keep their defaults)."""
    names = draw(st.lists(st.sampled_from(sorted(HANDOVER_ARGS)), min_size=1, max_size=3))
    return {name: draw(HANDOVER_ARGS[name]) for name in dict.fromkeys(names)}


def assert_names_argument(err: BaseException, names: Sequence[str]) -> None:
    """The error message names one of ``names``."""
    message = str(err)
    assert any(name in message for name in names), (
        f"{type(err).__name__} names none of {list(names)}: {message!r}"
    )


def assert_finite_step(env: Any, obs: Any, reward: Any, info: Mapping[str, Any], key: str) -> None:
    """Observation in its space, reward and ``info[key]`` finite."""
    assert np.all(np.isfinite(obs)), obs
    assert env.observation_space.contains(obs), obs
    assert math.isfinite(float(reward)), reward
    assert np.all(np.isfinite(np.asarray(info[key], dtype=np.float64))), info[key]


def rollout(env: Any, seed: int, actions: Sequence[Any], key: str = "ft") -> None:
    """Reset, then step ``actions`` until the episode ends; every number finite."""
    obs, info = env.reset(seed=seed)
    assert_finite_step(env, obs, 0.0, info, key)
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        assert_finite_step(env, obs, reward, info, key)
        if terminated or truncated:
            break


# -- HandOver-v0 / v1 ---------------------------------------------------------------------------
@pytest.mark.parametrize("env_class", HANDOVER_CLASSES, ids=["v0", "v1"])
@settings(FUZZ, max_examples=60)
@given(
    kwargs=handover_kwargs(),
    seed=st.integers(0, 2**32),
    actions=st.lists(st.integers(0, 3), min_size=1, max_size=4),
)
def test_handover_constructor(
    env_class: Callable[..., HandOverEnv], kwargs: dict[str, Any], seed: int, actions: list[int]
) -> None:
    """Any constructor arguments: an env that runs finite, or an error naming an argument;
    an accepted narrowing is ordered (a set's order would follow PYTHONHASHSEED) and the
    scenarios drawn stay inside it."""
    try:
        env = env_class(**kwargs)
    except ERRORS as err:
        assert_names_argument(err, list(kwargs))
        return
    try:
        for name in ("behaviours", "speeds", "rings", "orientations", "obstacles"):
            if kwargs.get(name) is not None:
                assert isinstance(kwargs[name], Sequence), f"{name}={kwargs[name]!r} accepted"
        s = draw_scenario(seed, env.distribution)
        assert s.obstacle in env.distribution.obstacles, (s.obstacle, env.distribution)
        assert s.orientation in env.distribution.orientations, (s.orientation, env.distribution)
        rollout(env, seed, actions)
        if env.render_mode is not None:
            frame = env.render()
            assert frame is not None and frame.shape == (env.height, env.width, 3)
    finally:
        env.close()


@pytest.mark.parametrize("env_class", HANDOVER_CLASSES, ids=["v0", "v1"])
@settings(FUZZ, max_examples=25)
@given(width=HANDOVER_ARGS["width"], height=HANDOVER_ARGS["height"], camera=HANDOVER_ARGS["camera"])
def test_handover_render_arguments(
    env_class: Callable[..., HandOverEnv], width: Any, height: Any, camera: Any
) -> None:
    """``render_mode="rgb_array"`` with any size and camera: refused at construction with an
    error naming the argument, or a frame of that size at the first render."""
    kwargs = {"width": width, "height": height, "camera": camera}
    try:
        env = env_class(render_mode="rgb_array", **kwargs)
    except ERRORS as err:
        assert_names_argument(err, list(kwargs))
        return
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame is not None and frame.shape == (height, width, 3)
    finally:
        env.close()


@pytest.fixture(scope="module", params=HANDOVER_CLASSES, ids=["v0", "v1"])
def handover_env(request: pytest.FixtureRequest) -> Any:
    env = request.param()
    yield env
    env.close()


def scenario_field(name: str) -> st.SearchStrategy[Any]:
    """What to put in one scenario field: a hostile value, or a number of any size."""
    return st.one_of(hostile, st.floats(-1e6, 1e6), st.sampled_from([0.0, 1e-9, 1e5, 1e300]))


@st.composite
def reset_options(draw: st.DrawFn, env: HandOverEnv) -> Any:
    """``options`` for ``reset``: none, unknown keys, a scenario (object or dict) with one or
    two fields (possibly of ``noise`` / ``forces``) replaced, or not a mapping at all."""
    kind = draw(st.sampled_from(["none", "empty", "unknown", "scenario", "dict", "hostile"]))
    if kind == "none":
        return None
    if kind == "empty":
        return {}
    if kind == "unknown":
        return {draw(st.sampled_from(["seed", "scenari", "object"])): draw(hostile)}
    if kind == "hostile":
        return draw(hostile)
    scenario = draw_scenario(draw(st.integers(0, 1000)), env.distribution)
    if kind == "scenario":
        return {"scenario": scenario}
    data = scenario.to_dict()
    for _ in range(draw(st.integers(1, 2))):
        target = data
        keys = [k for k in data if k != "forces" or data["forces"] is not None]
        key = draw(st.sampled_from(sorted(keys)))
        if isinstance(data[key], dict) and draw(st.booleans()):
            target, key = data[key], draw(st.sampled_from(sorted(data[key])))
        if isinstance(target[key], list) and draw(st.booleans()):
            i = draw(st.integers(0, len(target[key]) - 1))
            target[key][i] = draw(scenario_field(key))
        else:
            target[key] = draw(scenario_field(key))
    return {"scenario": data}


def scenario_names(data: Mapping[str, Any]) -> list[str]:
    """The field names of a scenario dict, nested ones (``noise``, ``forces``) included."""
    names = [str(k) for k in data]
    for value in data.values():
        if isinstance(value, Mapping):
            names += [str(k) for k in value]
    return names


action_values = st.one_of(
    st.integers(0, 3),
    st.integers(0, 3).map(np.int64),
    st.integers(0, 3).map(lambda a: np.array(a)),
    hostile,
)


@settings(FUZZ, max_examples=60)
@given(data=st.data())
def test_handover_reset_and_step(handover_env: HandOverEnv, data: st.DataObject) -> None:
    """Any seed, options and actions: a finite episode, or an error naming ``seed``,
    ``options`` (or the scenario field) or ``action``."""
    env = handover_env
    seed = data.draw(st.one_of(st.none(), st.integers(-5, 2**64), hostile), label="seed")
    options = data.draw(reset_options(env), label="options")
    try:
        obs, info = env.reset(seed=seed, options=options)
    except ERRORS as err:
        names = ["seed", "options", "scenario"]
        scenario = options.get("scenario") if isinstance(options, dict) else None
        if isinstance(scenario, dict):
            names += scenario_names(scenario)
        assert_names_argument(err, names)
        return
    assert_finite_step(env, obs, 0.0, info, "ft")
    for action in data.draw(st.lists(action_values, min_size=1, max_size=4), label="actions"):
        try:
            obs, reward, terminated, _, info = env.step(action)
        except ERRORS as err:
            assert_names_argument(err, ["action"])
            continue
        assert_finite_step(env, obs, reward, info, "ft")
        if terminated:
            break


NOISE_FIELDS = [
    "force_std",
    "torque_std",
    *(f"{k}[{i}]" for k in ("bias", "drift") for i in range(6)),
]


@settings(FUZZ, max_examples=30)
@given(
    seed=st.integers(0, 1000),
    fields=st.lists(st.sampled_from(NOISE_FIELDS), min_size=1, max_size=3, unique=True),
    data=st.data(),
)
def test_handover_sensor_noise(
    handover_env: HandOverEnv, seed: int, fields: list[str], data: st.DataObject
) -> None:
    """A scenario's sensor noise of any magnitude (std, bias, drift up to 1e308): a finite
    episode, or an error naming the noise field."""
    env = handover_env
    doc = draw_scenario(seed, env.distribution).to_dict()
    for name in fields:
        value = data.draw(
            st.one_of(st.floats(-1e308, 1e308), st.sampled_from([1e5, -1e5, 1e200, 1e308]))
        )
        key, _, index = name.partition("[")
        if index:
            doc["noise"][key][int(index[:-1])] = value
        else:
            doc["noise"][key] = abs(value)
    try:
        obs, info = env.reset(seed=seed, options={"scenario": doc})
    except ERRORS as err:
        assert_names_argument(err, [name.partition("[")[0] for name in fields])
        return
    assert_finite_step(env, obs, 0.0, info, "ft")
    for _ in range(3):
        obs, reward, terminated, _, info = env.step(0)
        assert_finite_step(env, obs, reward, info, "ft")
        if terminated:
            break


# -- Squeeze-v0 ---------------------------------------------------------------------------------
def squeeze_finding(kwargs: dict[str, Any], reason: str) -> Any:
    return pytest.param(kwargs, id=reason)


#: Squeeze-v0 inputs that escaped the contract when this suite first ran them (each id says
#: how); fixed in squeeze_v0.py by 0ec80e4, kept as minimal regression cases.
SQUEEZE_FINDINGS = [
    squeeze_finding({"gripper": ["2f85"]}, "TypeError 'unhashable type: list', names nothing"),
    squeeze_finding({"object_set": ["foams6"]}, "TypeError 'unhashable type: list'"),
    squeeze_finding({"objects": "N2015"}, "a str is iterated: ValueError \"unknown object 'N'\""),
    squeeze_finding({"objects": 5}, "TypeError \"'int' object is not iterable\""),
    squeeze_finding({"objects": ["x"]}, "message names 'object', not the argument 'objects'"),
    squeeze_finding({"speeds": 0.03}, "TypeError \"'float' object is not iterable\""),
    squeeze_finding({"speeds": ["abc"]}, "ValueError 'could not convert string to float'"),
    squeeze_finding({"speeds": [None]}, "TypeError from float(None), names nothing"),
    squeeze_finding({"speeds": [1.0]}, "message names 'speed', not the argument 'speeds'"),
    squeeze_finding({"force_levels": 5.0}, "TypeError \"'float' object is not iterable\""),
    squeeze_finding({"force_levels": ["x"]}, "ValueError 'could not convert string to float'"),
    squeeze_finding({"force_levels": [1e6]}, "message names 'force_threshold', not 'force_levels'"),
    squeeze_finding({"control_period": None}, "TypeError \"'>' not supported ... NoneType\""),
    squeeze_finding({"control_period": "abc"}, "TypeError \"'>' not supported ... str\""),
    squeeze_finding(
        {"control_period": np.array([1.0, 2.0])}, "ValueError 'truth value of an array ...'"
    ),
    squeeze_finding(
        {"control_period": 1e200},
        "no upper bound: info arrays hold control_period x sample rate samples; 1e200 raises "
        "numpy's 'Maximum allowed dimension exceeded', 1e9 allocates ~800 GB (OOM kill)",
    ),
    squeeze_finding({"control_period": 10**400}, "OverflowError 'int too large to convert'"),
    squeeze_finding({"label_weight": 10**400}, "OverflowError 'int too large to convert'"),
    pytest.param({"render_mode": np.array([1.0, 2.0])}, id="render_mode-array"),
]


@pytest.mark.parametrize("kwargs", SQUEEZE_FINDINGS)
def test_squeeze_finding(kwargs: dict[str, Any]) -> None:
    """Each former finding: the contract (works finite, or an error naming the argument)."""
    try:
        env = SqueezeEnv(**kwargs)
    except ERRORS as err:
        assert_names_argument(err, list(kwargs))
        return
    rollout(env, 0, [np.array([0, 0, 0])] * 2, key="channels")


#: Seeds whose reset raised gymnasium.error.Error (fixed by 0ec80e4).
SQUEEZE_RESET_FINDINGS = [
    0.0,
    -1,
    "1",
]


@pytest.mark.parametrize("seed", SQUEEZE_RESET_FINDINGS)
def test_squeeze_reset_finding(seed: Any) -> None:
    """Each former reset finding: a ValueError / TypeError naming ``seed``."""
    with pytest.raises(ERRORS) as err:
        SqueezeEnv().reset(seed=seed)
    assert_names_argument(err.value, ["seed"])


def test_squeeze_reset_takes_a_numpy_integer_seed() -> None:
    """Former finding: the seed check accepted np.int64 but gymnasium's seeding refused it."""
    env = SqueezeEnv()
    a, _ = env.reset(seed=np.int64(3))
    b, _ = env.reset(seed=3)
    np.testing.assert_array_equal(a, b)


SQUEEZE_OBJECTS = ["GV5030", "N4072", "RL4040", "sponge", "x"]

SQUEEZE_ARGS: dict[str, st.SearchStrategy[Any]] = {
    "gripper": st.one_of(st.sampled_from(["2f85", "rg6", "softhand", "barrett", "x"]), hostile),
    "object_set": st.one_of(st.sampled_from(["everyday", "foams", "foams6", "x"]), hostile),
    "objects": st.one_of(
        st.none(), st.lists(st.sampled_from(SQUEEZE_OBJECTS), max_size=3), hostile
    ),
    "speeds": st.one_of(st.none(), st.lists(st.floats(0.0, 0.2), max_size=2), hostile),
    "force_levels": st.one_of(st.none(), st.lists(st.floats(0.0, 300.0), max_size=2), hostile),
    "model": st.one_of(st.sampled_from(["lumped", "lumped-mujoco"]), hostile),
    "control_period": number(0.05, 2.0),
    "label_weight": number(0.0, 10.0),
    "time_weight": number(0.0, 1.0),
    "force_weight": number(0.0, 10.0),
    "render_mode": st.one_of(
        st.sampled_from([None, "rgb_array", "human"]),
        hostile.filter(lambda v: not isinstance(v, np.ndarray)),  # SQUEEZE_FINDINGS
    ),
}


@st.composite
def squeeze_kwargs(draw: st.DrawFn) -> dict[str, Any]:
    names = draw(st.lists(st.sampled_from(sorted(SQUEEZE_ARGS)), min_size=1, max_size=3))
    return {name: draw(SQUEEZE_ARGS[name]) for name in dict.fromkeys(names)}


@settings(FUZZ, max_examples=60)
@given(kwargs=squeeze_kwargs(), seed=st.integers(0, 2**32), data=st.data())
def test_squeeze_constructor_and_rollout(
    kwargs: dict[str, Any], seed: int, data: st.DataObject
) -> None:
    """Squeeze-v0: any constructor arguments, then in-range
    actions: a finite episode, or an error naming an argument."""
    try:
        env = SqueezeEnv(**kwargs)
    except ERRORS as err:
        assert_names_argument(err, list(kwargs))
        return
    nvec = env.action_space.nvec
    actions = data.draw(
        st.lists(
            st.tuples(*(st.integers(0, int(n) - 1) for n in nvec)).map(np.array),
            min_size=1,
            max_size=3,
        )
    )
    rollout(env, seed, actions, key="channels")
    if env.render_mode is not None:
        assert env.render() is not None


@settings(FUZZ, max_examples=40)
@given(data=st.data())
def test_squeeze_reset_and_step(data: st.DataObject) -> None:
    """Squeeze-v0: any seed, options and actions: a finite episode, or an error naming
    ``seed``, ``options`` or ``action``."""
    env = SqueezeEnv()
    seed = data.draw(
        st.one_of(st.none(), st.integers(-5, 2**64), hostile).filter(
            lambda v: not isinstance(v, np.integer)  # a finding: SQUEEZE_RESET_FINDINGS
        ),
        label="seed",
    )
    options = data.draw(
        st.one_of(
            st.none(),
            st.fixed_dictionaries({"object": st.one_of(st.sampled_from(env.labels), hostile)}),
            st.dictionaries(st.sampled_from(["seed", "objects", "scenario"]), hostile, max_size=1),
        ),
        label="options",
    )
    try:
        obs, info = env.reset(seed=seed, options=options)
    except ERRORS as err:
        assert_names_argument(err, ["seed", "options", "object"])
        return
    assert_finite_step(env, obs, 0.0, info, "channels")
    squeeze_actions = st.one_of(
        st.tuples(*(st.integers(0, int(n) - 1) for n in env.action_space.nvec)).map(np.array),
        st.lists(st.integers(-2, 8), min_size=3, max_size=3).map(np.array),
        hostile,
    )
    for action in data.draw(st.lists(squeeze_actions, min_size=1, max_size=4), label="actions"):
        try:
            obs, reward, _, _, info = env.step(action)
        except ERRORS as err:
            assert_names_argument(err, ["action"])
            continue
        except RuntimeError as err:  # a step after the end: documented
            assert "reset" in str(err)
            break
        assert_finite_step(env, obs, reward, info, "channels")
