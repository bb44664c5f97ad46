"""Fuzz tests of hostile inputs that cost memory, time or a write outside the output folder:
policy weights (tensors whose layout lies about their size), npy headers (any declared shape
and dtype), suite and results headers (names that are paths, ids that would import a module,
fields of the wrong type) and the arguments of ``train-policy``.

The property: each input either works or raises ``ValueError`` naming the file or the
argument, before anything is allocated beyond the file's size, imported, trained or written.
"""

from __future__ import annotations

import io
import json
import re
import resource
import sys
import zipfile
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import torch
from hypothesis import event, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.policies import ActorCriticPolicy

from handover_gym.detectors.fileio import read_npz_pair
from handover_gym.envs.spaces import action_space, observation_space
from handover_gym.evaluation.cli import main as cli
from handover_gym.evaluation.runner import read_results
from handover_gym.evaluation.suites import Suite, load_suite, save_suite
from handover_gym.policies import make_policy
from handover_gym.policies import policy_file as pf

FUZZ = settings.get_profile("handover-fuzz")
REPO = Path(__file__).resolve().parents[2]
RESULTS_FILE = REPO / "tests" / "evaluation" / "data" / "v0_results" / "oracle.jsonl"
#: Most the process's peak memory may grow over a fuzz test (kB, ``ru_maxrss``).
MAX_GROWTH_KB = 400_000


def _peak_kb() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _names(err: BaseException, *names: str) -> None:
    assert any(n in str(err) for n in names), f"{type(err).__name__} names none of {names}: {err}"


# -- policy weights -------------------------------------------------------------------------------
torch.manual_seed(0)
NETWORK = ActorCriticPolicy(observation_space(), action_space(), lambda _: 0.0, net_arch=[8])
STATE = {k: v.detach().clone() for k, v in NETWORK.state_dict().items()}
HUGE = st.integers(1, 10**7)


@st.composite
def hostile_state(draw: st.DrawFn) -> dict[str, torch.Tensor]:
    """The tiny network's state with one entry replaced by a tensor that lies about its
    size, has the wrong shape, dtype or layout, or is left out, or with an extra entry."""
    state = {k: v.clone() for k, v in STATE.items()}
    key = draw(st.sampled_from(sorted(state)))
    shape = tuple(state[key].shape)
    kind = draw(
        st.sampled_from(
            ["expand", "expand-huge", "shape", "dtype", "overlap", "offset", "extra", "drop", "nan"]
        )
    )
    if kind == "expand":
        state[key] = torch.zeros(1).expand(*shape)
    elif kind == "expand-huge":
        dims = draw(st.lists(HUGE, min_size=1, max_size=3))
        state[key] = torch.zeros(1).expand(*dims)
    elif kind == "shape":
        state[key] = torch.zeros(tuple(draw(st.lists(st.integers(0, 40), max_size=3))))
    elif kind == "dtype":
        dtype = draw(st.sampled_from([torch.int32, torch.bool, torch.complex64, torch.float16]))
        state[key] = state[key].to(dtype)
    elif kind == "overlap":
        state[key] = torch.zeros(64).as_strided(shape, (1,) * len(shape))  # rows overlap
    elif kind == "offset":
        extra = draw(st.integers(1, 64))
        state[key] = torch.zeros(state[key].numel() + extra)[extra:].view(shape)
    elif kind == "extra":
        state[draw(st.sampled_from(["extra", "log_std", key + ".x"]))] = torch.zeros(3)
    elif kind == "drop":
        del state[key]
    else:
        state[key] = state[key].clone()
        state[key].view(-1)[0] = float("nan")
    return state


@settings(FUZZ, max_examples=40)
@given(state=hostile_state())
def test_policy_weights(tmp_path_factory: pytest.TempPathFactory, state: dict) -> None:
    """Hostile ``policy.pth`` tensors (card pinned to them): a policy acting in its space, or a
    ValueError naming the file, with the process's peak memory bounded."""
    folder = tmp_path_factory.mktemp("weights")
    buf = io.BytesIO()
    torch.save(state, buf)
    weights = buf.getvalue()
    zip_path = folder / "hostile.zip"
    with zipfile.ZipFile(zip_path, "w") as z:
        z.writestr(pf.WEIGHTS_MEMBER, weights)
    card = pf.network_fields("ppo", [8], "tanh", weights)
    pf.card_path(zip_path).write_text(json.dumps({**card, "stop_gate": 3.0}))
    before = _peak_kb()
    try:
        policy = make_policy("learned", path=str(zip_path))
    except ValueError as err:
        event("refused")
        _names(err, "hostile")
    else:
        event("loaded")
        action, _ = policy.predict(np.zeros(29, np.float32), deterministic=True)
        assert int(action) in range(4)
    assert _peak_kb() - before < MAX_GROWTH_KB


# -- npy headers ----------------------------------------------------------------------------------
DESCRS = ["<f8", ">f4", "<i4", "|u1", "|b1", "<c16", "<U10", "|V16", "|V2000000000", "|O", "<f9"]


@st.composite
def npy_member(draw: st.DrawFn) -> tuple[bytes, int]:
    """An npy stream whose header declares any shape and dtype over a few bytes of data."""
    shape = tuple(draw(st.lists(st.integers(0, 2**62), max_size=4)))
    header = {
        "descr": draw(st.sampled_from(DESCRS)),
        "fortran_order": draw(st.booleans()),
        "shape": shape,
    }
    buf = io.BytesIO()
    write = draw(
        st.sampled_from(
            [np.lib.format.write_array_header_1_0, np.lib.format.write_array_header_2_0]
        )
    )
    try:
        write(buf, header)
    except (ValueError, TypeError):
        buf = io.BytesIO(b"\x93NUMPY\x01\x00" + draw(st.binary(max_size=16)))
    n_data = draw(st.integers(0, 256))
    buf.write(b"\0" * n_data)
    return buf.getvalue(), n_data


@settings(FUZZ, max_examples=80)
@given(member=npy_member(), compress=st.booleans())
def test_npy_headers(
    tmp_path_factory: pytest.TempPathFactory, member: tuple[bytes, int], compress: bool
) -> None:
    """Any declared shape and dtype: the arrays (exactly the bytes the member holds), or a
    ValueError naming the file; never a MemoryError, never more memory than the file."""
    import hashlib

    raw, n_data = member
    folder = tmp_path_factory.mktemp("npy")
    zbuf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(zbuf, "w", compression=method) as z:
        z.writestr("x.npy", raw)
    blob = zbuf.getvalue()
    (folder / "hostile.npz").write_bytes(blob)
    doc = {"npz_sha256": hashlib.sha256(blob).hexdigest()}
    (folder / "hostile.json").write_text(json.dumps(doc))
    before = _peak_kb()
    try:
        arrays, _ = read_npz_pair(folder / "hostile")
    except ValueError as err:
        event("refused")
        _names(err, "hostile")
    else:
        event("loaded")
        assert arrays["x"].nbytes == n_data
    assert _peak_kb() - before < MAX_GROWTH_KB


# -- suite and results headers -----------------------------------------------------------------
HOSTILE_TEXT = st.one_of(
    st.sampled_from(
        [
            "../../elsewhere",
            "/some/where",
            "a/b",
            "..",
            ".",
            "x\\y",
            "nul\x00",
            "this:Foo-v0",
            "evilmod_fuzz:Foo-v0",
            "handover_gym/HandOver-v1",
            "handover_gym/HandOver-v9",
            "FakeHandOver-v0",
            "fake_handover:FakeHandOver-v0",
            "a:b:c",
            "",
        ]
    ),
    st.text(alphabet="ab./:\\-_0\x00\t", max_size=12),
)
QUICK = load_suite("quick").to_dict()


@settings(FUZZ, max_examples=60)
@given(field=st.sampled_from(["name", "env_id"]), value=HOSTILE_TEXT)
def test_suite_headers(tmp_path_factory: pytest.TempPathFactory, field: str, value: str) -> None:
    """A suite's name or env id: a suite whose name is one path component and whose env id is
    registered, or a ValueError naming the file; no module named by the file is imported."""
    folder = tmp_path_factory.mktemp("suite")
    marker = folder / "ran"
    (folder / "evilmod_fuzz.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    sys.path.insert(0, str(folder))
    try:
        path = folder / "hostile.json"
        path.write_text(json.dumps({**QUICK, field: value}))
        try:
            suite = load_suite(path)
        except ValueError as err:
            event("refused")
            _names(err, "hostile")
        else:
            event("loaded")
            assert "/" not in suite.name and ".." not in suite.name and suite.name.strip()
            import gymnasium as gym

            assert suite.env_id.partition(":")[2] in gym.registry or suite.env_id in gym.registry
    finally:
        sys.path.remove(str(folder))
    assert not marker.exists() and "this" not in sys.modules


HEADER_VALUES = st.one_of(
    st.sampled_from([None, True, 0, -1, 10**30, 1.5, "", "x", [], [1], {}, {"spec": 1}]),
    HOSTILE_TEXT,
)
HEADER_KEYS = [
    "policy",
    "env_id",
    "env_kwargs",
    "n_episodes",
    "suite",
    "suite_version",
    "suite_digest",
    "format_version",
    "env_digest",
    "model_digests",
    "versions",
]


@settings(FUZZ, max_examples=60)
@given(changes=st.dictionaries(st.sampled_from(HEADER_KEYS), HEADER_VALUES, min_size=1, max_size=3))
def test_results_headers(tmp_path_factory: pytest.TempPathFactory, changes: dict) -> None:
    """Header fields of any type: a header whose fields have their types, or a ValueError
    naming the file (never an AttributeError, KeyError or TypeError)."""
    lines = RESULTS_FILE.read_text().splitlines()
    header = {**json.loads(lines[0]), **changes}
    path = tmp_path_factory.mktemp("results") / "hostile.jsonl"
    path.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    try:
        got, records = read_results(path)
    except ValueError as err:
        event("refused")
        _names(err, "hostile")
        return
    event("read")
    assert isinstance(got["policy"], dict) and isinstance(got["policy"]["params"], dict)
    assert isinstance(got["env_id"], str) and isinstance(got["n_episodes"], int)
    assert all(0 <= r.episode_index < got["n_episodes"] for r in records)


# -- train-policy arguments --------------------------------------------------------------------
OPTIONS: dict[str, list[str]] = {
    "--net-arch": ["8", "0", "-3", "4097", "8,8", "x", "4096,4096", ",".join(["8"] * 17)],
    "--seed": ["0", "-1", "4294967296", "3"],
    "--timesteps": ["0", "-5", "64"],
    "--stop-gate": ["nan", "inf", "-1", "3"],
    "--release-gate": ["0", "0.5", "2", "nan"],
    "--env-kwargs": ["{}", "[1]", '{"bogus": 1}', "nope", '{"step_sleep": 0.0}'],
    "--eval-suite": ["", "missing.json", "no-such-suite"],
    "--n-envs": ["0", "1", "3"],
}
SET_KEYS = ["n_steps", "n_epochs", "batch_size", "learning_rate", "gamma", "clip_range", "nosuch"]
SET_VALUES = ["0", "-1", "1", "64", "0.5", "1.5", "abc", "null", "true", "1e308", "[1]"]


class Reached(Exception):
    """Training would start: every argument passed the checks."""


@st.composite
def train_args(draw: st.DrawFn) -> list[str]:
    argv: list[str] = []
    for option in draw(st.lists(st.sampled_from(sorted(OPTIONS)), max_size=3, unique=True)):
        argv += [option, draw(st.sampled_from(OPTIONS[option]))]
    for _ in range(draw(st.integers(0, 2))):
        key, value = draw(st.sampled_from(SET_KEYS)), draw(st.sampled_from(SET_VALUES))
        argv += ["--set", f"{key}={value}"]
    return argv


@settings(FUZZ, max_examples=60)
@given(argv=train_args())
def test_train_policy_arguments(
    tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    """``train-policy`` arguments: refused in one line with exit code 2 before anything is
    built or written, or every check passes and training would start."""
    folder = tmp_path_factory.mktemp("train")
    suite = Suite.from_dict(
        {"name": "fuzz", "version": 0, "env_id": "FakeHandOver-v0", "episodes": [{"seed": 1}]}
    )
    save_suite(suite, folder / "suite.json")
    base = ["--env-id", "fake_handover:FakeHandOver-v0", "--detector", "fake", "--no-progress"]
    base += ["--eval-suite", str(folder / "suite.json"), "--checkpoint-freq", "0"]
    base += ["--out", str(folder / "out" / "p.zip")]
    capsys.readouterr()
    with mock.patch("stable_baselines3.common.env_util.make_vec_env", side_effect=Reached):
        try:
            code = cli(["train-policy", *base, *argv])
        except Reached:
            event("training would start")
            return
    event("refused")
    err = capsys.readouterr().err
    assert code == 2, (argv, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, (argv, err)
    assert re.match(r"handover-gym train-policy: error: ", err), err
    assert not (folder / "out").exists()
