"""The npz + JSON pair: round trip, atomic writes, and a ValueError naming the file for every
hostile file (FIFO, device, oversized, zip bomb, deep JSON, pickles, mismatched hash)."""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handover_gym.detectors import fileio
from handover_gym.detectors.dataset import load_dataset
from handover_gym.detectors.fileio import (
    code_digest,
    package_versions,
    read_npz_pair,
    write_npz_pair,
)
from handover_gym.detectors.model_io import load_detector


def _pair(tmp_path: Path) -> Path:
    return write_npz_pair(
        tmp_path / "p", {"x": np.arange(6.0).reshape(2, 3), "s": np.array(["a", "b"])}, {"k": 1}
    )


def _write_raw(stem: Path, blob: bytes, meta: dict | None = None) -> None:
    stem.with_suffix(".npz").write_bytes(blob)
    doc = {"npz_sha256": hashlib.sha256(blob).hexdigest(), **(meta or {})}
    stem.with_suffix(".json").write_text(json.dumps(doc))


def test_round_trip_and_sidecar(tmp_path: Path) -> None:
    path = _pair(tmp_path)
    arrays, meta = read_npz_pair(path.with_suffix(".json"))
    np.testing.assert_array_equal(arrays["x"], np.arange(6.0).reshape(2, 3))
    assert arrays["s"].tolist() == ["a", "b"] and meta["k"] == 1
    assert meta["npz_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    with pytest.raises(ValueError, match=r"p\.json: not a some-format file"):
        read_npz_pair(path, expected_format="some-format")
    with pytest.raises(ValueError, match="dtype object"):
        write_npz_pair(tmp_path / "o", {"o": np.array([{}], dtype=object)}, {})
    assert not (tmp_path / "o.npz").exists()


def test_atomic_write_leaves_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "f"
    fileio.atomic_write(target, b"old")

    def boom(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(fileio.os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        fileio.atomic_write(target, b"new")
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["f"]


def test_hash_mismatch_and_corruption(tmp_path: Path) -> None:
    path = _pair(tmp_path)
    blob = path.read_bytes()
    path.write_bytes(blob[:-10])
    with pytest.raises(ValueError, match=r"p\.npz does not match its \.json"):
        read_npz_pair(path)
    _write_raw(tmp_path / "p", blob[:200])
    with pytest.raises(ValueError, match=r"p\.npz: corrupt \.npz"):
        read_npz_pair(path)
    path.with_suffix(".json").write_bytes(b"\xff\xfe")
    with pytest.raises(ValueError, match="not UTF-8"):
        read_npz_pair(path)
    path.with_suffix(".json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="not an object"):
        read_npz_pair(path)


def test_pickled_member_is_refused_without_running(tmp_path: Path) -> None:
    buf = io.BytesIO()
    np.save(buf, np.array([{"evil": 1}], dtype=object), allow_pickle=True)
    zbuf = io.BytesIO()
    with zipfile.ZipFile(zbuf, "w") as zf:
        zf.writestr("x.npy", buf.getvalue())
    _write_raw(tmp_path / "p", zbuf.getvalue())
    with pytest.raises(ValueError, match=r"corrupt \.npz.*pickle"):
        read_npz_pair(tmp_path / "p")


def test_missing_fifo_and_device_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"metadata file .*nothing\.json. does not exist"):
        read_npz_pair(tmp_path / "nothing")
    path = _pair(tmp_path)
    path.unlink()
    os.mkfifo(path)  # reading a FIFO would block forever
    with pytest.raises(ValueError, match=r"p\.npz' is not a regular file"):
        read_npz_pair(path)
    path.unlink()
    path.symlink_to("/dev/zero")  # would read until memory runs out
    with pytest.raises(ValueError, match="not a regular file"):
        read_npz_pair(path)
    (tmp_path / "d.json").mkdir()
    with pytest.raises(ValueError, match=r"d\.json' is not a regular file"):
        read_npz_pair(tmp_path / "d")


def test_sizes_are_checked_before_reading_and_decompressing(tmp_path: Path) -> None:
    path = write_npz_pair(tmp_path / "z", {"z": np.zeros(100_000)}, {}, compress=True)
    assert path.stat().st_size < 5_000  # 800 kB of zeros compress to ~1 kB
    with pytest.raises(ValueError, match=r"member 'z\.npy' decompresses to 800128 bytes"):
        read_npz_pair(path, max_bytes=100_000)
    with pytest.raises(ValueError, match=r"z\.npz' is \d+ bytes, above the limit of 500"):
        read_npz_pair(path, max_bytes=500)
    assert read_npz_pair(path, max_bytes=1_000_000)[0]["z"].shape == (100_000,)


def test_deep_json_is_a_value_error(tmp_path: Path) -> None:
    path = _pair(tmp_path)
    doc = json.loads(path.with_suffix(".json").read_text())
    deep = "[" * 100_000 + "]" * 100_000  # json.loads would raise RecursionError
    text = json.dumps(doc)[:-1] + ', "deep": ' + deep + "}"
    path.with_suffix(".json").write_text(text)
    with pytest.raises(ValueError, match="nests deeper than 32"):
        read_npz_pair(path)
    # brackets inside strings do not count
    doc["text"] = "[[[[" * 100 + '\\"'
    path.with_suffix(".json").write_text(json.dumps(doc))
    assert read_npz_pair(path)[1]["text"].startswith("[[[[")


def test_package_versions_and_code_digest(tmp_path: Path) -> None:
    v = package_versions(["numpy", "surely-not-installed-pkg"])
    assert v == {"numpy": np.__version__, "surely-not-installed-pkg": None}
    (tmp_path / "sub").mkdir()
    a, b = tmp_path / "a.py", tmp_path / "sub" / "b.xml"
    a.write_text("x = 1\n")
    b.write_text("<m/>")
    d = code_digest([a, b], root=tmp_path)
    assert d == code_digest([b, a, a], root=tmp_path) and len(d) == 64
    b.write_text("<m />")
    assert code_digest([a, b], root=tmp_path) != d
    b.write_text("<m/>")
    b.rename(tmp_path / "sub" / "c.xml")  # same contents, another name
    assert code_digest([a, tmp_path / "sub" / "c.xml"], root=tmp_path) != d


# -- fuzzing: any bytes in either file give a model / dataset or a ValueError ---------------

_BUNDLED = Path(__file__).resolve().parents[2] / "detectors" / "models" / "wpt-rvm"


def _mutate(blob: bytes, data: st.DataObject) -> bytes:
    """Truncate, flip bytes in, or replace ``blob`` (hypothesis draws which)."""
    kind = data.draw(st.sampled_from(["truncate", "flip", "random"]))
    if kind == "truncate":
        return blob[: data.draw(st.integers(0, len(blob)))]
    if kind == "flip":
        out = bytearray(blob)
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(out) - 1))
            out[i] = data.draw(st.integers(0, 255))
        return bytes(out)
    return data.draw(st.binary(max_size=2048))


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data(), which=st.sampled_from([".json", ".npz"]), rehash=st.booleans())
def test_fuzzed_model_files_load_or_raise_value_error(
    tmp_path: Path, data: st.DataObject, which: str, rehash: bool
) -> None:
    stem = tmp_path / "m"
    blobs = {ext: _BUNDLED.with_suffix(ext).read_bytes() for ext in (".json", ".npz")}
    blobs[which] = _mutate(blobs[which], data)
    if rehash and which == ".npz":  # a consistent hash: the npz parser itself is exercised
        doc = json.loads(blobs[".json"])
        doc["npz_sha256"] = hashlib.sha256(blobs[".npz"]).hexdigest()
        blobs[".json"] = json.dumps(doc).encode()
    for ext, blob in blobs.items():
        stem.with_suffix(ext).write_bytes(blob)
    try:
        det = load_detector(stem)
    except ValueError as exc:
        assert "m.json" in str(exc) or "m.npz" in str(exc) or "model file" in str(exc)
    else:
        assert det.classes_ == ("collision", "grasp", "noise")


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzzed_dataset_json_loads_or_raises_value_error(
    tmp_path: Path, data: st.DataObject
) -> None:
    path = write_npz_pair(
        tmp_path / "d",
        {
            "windows": np.zeros((2, 8, 6)),
            "labels": np.array(["noise"] * 2),
            "split": np.array(["train"] * 2),
        },
        {"format": "handover-gym-windows", "format_version": 1},
    )
    json_path = path.with_suffix(".json")
    json_path.write_bytes(_mutate(json_path.read_bytes(), data))
    try:
        load_dataset(path)
    except ValueError:
        pass


def _npz_declaring(shape: tuple[int, ...], descr: str = "<f8", data: bytes = b"\0" * 32) -> bytes:
    """An npz whose one member's npy header declares ``shape`` over a few bytes of data."""
    npy = io.BytesIO()
    header = {"descr": descr, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(npy, header)
    npy.write(data)
    zbuf = io.BytesIO()
    with zipfile.ZipFile(zbuf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("x.npy", npy.getvalue())
    return zbuf.getvalue()


@pytest.mark.parametrize(
    "shape",
    [(150_000_000_000,), (2**40, 2**40), (3,), (0,), (5, 0, 10**20)],
    ids=["1.2TiB", "overflowing", "too-few-bytes-for-data", "empty-with-data", "zero-sized"],
)
def test_npy_header_is_bounded_by_the_bytes_the_member_holds(tmp_path: Path, shape: tuple) -> None:
    # 32 bytes of data hold 4 float64: every other declared shape is refused from the header,
    # before anything is allocated (a 1.2 TiB header once raised MemoryError)
    _write_raw(tmp_path / "h", _npz_declaring(shape), {"format": "handover-gym-detector"})
    with pytest.raises(ValueError, match=r"x\.npy' declares shape .* holds 32 bytes"):
        read_npz_pair(tmp_path / "h")
    with pytest.raises(ValueError, match=r"h\.npz.*declares shape"):
        load_detector(tmp_path / "h")
    _write_raw(tmp_path / "d", _npz_declaring(shape), {"format": "handover-gym-windows"})
    with pytest.raises(ValueError, match="declares shape"):
        load_dataset(tmp_path / "d")


def test_npy_header_of_a_huge_structured_dtype_or_other_version_is_refused(tmp_path: Path) -> None:
    _write_raw(tmp_path / "v", _npz_declaring((), descr="|V2000000000"))
    with pytest.raises(ValueError, match="declares shape"):
        read_npz_pair(tmp_path / "v")
    npy = io.BytesIO()
    np.save(npy, np.arange(4.0))
    raw = bytearray(npy.getvalue())
    raw[6] = 9  # npy format version 9.0
    zbuf = io.BytesIO()
    with zipfile.ZipFile(zbuf, "w") as zf:
        zf.writestr("x.npy", bytes(raw))
    _write_raw(tmp_path / "n", zbuf.getvalue())
    with pytest.raises(ValueError, match="corrupt npy header"):
        read_npz_pair(tmp_path / "n")


def test_npy_header_exact_size_loads(tmp_path: Path) -> None:
    _write_raw(tmp_path / "ok", _npz_declaring((4,)))
    arrays, _ = read_npz_pair(tmp_path / "ok")
    assert arrays["x"].tolist() == [0.0, 0.0, 0.0, 0.0]
