"""One place for file safety and provenance: the ``.npz`` + JSON pair, versions, code digests.

Every array file of the project (detector models, window datasets, squeeze-study data) is a
pair ``<stem>.npz`` (plain numeric or string arrays, never pickles) + ``<stem>.json`` (metadata,
with the npz's SHA-256 in ``npz_sha256`` tying the two together). :func:`write_npz_pair` writes
both through temporary files and :func:`os.replace` (the npz first), so a reader never sees a
half-written file; :func:`read_npz_pair` is the one reader. It is written for hostile files:

* only regular files are opened (a FIFO would hang, ``/dev/zero`` would read forever), and
  their sizes are checked against ``max_bytes`` before they are read;
* the npz's SHA-256 must match the JSON, and every member's uncompressed size (from the zip
  directory) is checked against ``max_bytes`` before anything is decompressed, so a small file
  that inflates to gigabytes is refused up front;
* arrays are loaded with ``allow_pickle=False``; object arrays are refused;
* JSON nesting deeper than :data:`MAX_JSON_DEPTH` is refused before it can raise
  ``RecursionError``.

Every failure is a ``ValueError`` whose message names the file and the problem.

Provenance: :func:`package_versions` (installed versions, ``None`` when missing) and
:func:`code_digest` (SHA-256 over sorted relative paths and contents of a file set).
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import io
import json
import math
import os
import platform
import stat
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_PACKAGES",
    "MAX_JSON_DEPTH",
    "atomic_write",
    "code_digest",
    "file_stem",
    "json_depth",
    "package_versions",
    "parse_json_bytes",
    "read_json_file",
    "read_npz_pair",
    "read_regular_file",
    "write_npz_pair",
]

#: Default size limit (bytes) of each file of a pair and of the arrays it decompresses to.
#: 1 GiB: the largest file the project writes (the 879-window dataset) is about 50 MB.
DEFAULT_MAX_BYTES = 1 << 30
#: Deepest JSON nesting :func:`read_npz_pair` accepts (our files use at most 5 levels).
MAX_JSON_DEPTH = 32
#: Packages whose versions :func:`package_versions` reports by default.
DEFAULT_PACKAGES: tuple[str, ...] = (
    "handover-gym",
    "numpy",
    "scipy",
    "PyWavelets",
    "scikit-learn",
    "mujoco",
    "gymnasium",
)


def file_stem(path: str | os.PathLike[str]) -> Path:
    """``path`` without a ``.npz`` / ``.json`` suffix: the name both files of a pair share.

    Examples
    --------
    >>> file_stem("models/wpt-rvm.json").as_posix(), file_stem("data/ds").as_posix()
    ('models/wpt-rvm', 'data/ds')
    """
    p = Path(path)
    return p.with_suffix("") if p.suffix in (".npz", ".json") else p


def atomic_write(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and :func:`os.replace`.

    An interrupted write leaves the old file (or none), never a half-written one; the
    temporary file is removed on any failure.

    Parameters
    ----------
    path : path-like
        Destination; its directory must exist.
    data : bytes
    """
    dest = Path(path)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files; models and data are for everyone
        os.replace(tmp, dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_npz_pair(
    path: str | os.PathLike[str],
    arrays: Mapping[str, np.ndarray],
    meta: Mapping[str, Any],
    *,
    compress: bool = False,
) -> Path:
    """Write ``<stem>.npz`` (the arrays) and ``<stem>.json`` (``meta`` + ``npz_sha256``).

    Parameters
    ----------
    path : path-like
        ``name``, ``name.npz`` or ``name.json``; missing directories are created.
    arrays : mapping of str to ndarray
        Numeric, boolean or string arrays (object arrays are refused: they would need pickle).
    meta : mapping
        JSON-serialisable metadata; ``npz_sha256`` is added (a given one is replaced).
    compress : bool, default False
        ``numpy.savez_compressed`` instead of ``numpy.savez``.

    Returns
    -------
    pathlib.Path
        The npz path.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> p = write_npz_pair(d / "x", {"a": np.arange(3)}, {"what": "demo"})
    >>> arrays, meta = read_npz_pair(p)
    >>> arrays["a"].tolist(), meta["what"], len(meta["npz_sha256"])
    ([0, 1, 2], 'demo', 64)
    """
    out: dict[str, Any] = {}
    for name, value in arrays.items():
        arr = np.asarray(value)
        if arr.dtype.hasobject:
            raise ValueError(f"array {name!r} has dtype object, which cannot be stored safely")
        out[name] = arr
    buf = io.BytesIO()
    if compress:
        np.savez_compressed(buf, **out)
    else:
        np.savez(buf, **out)
    blob = buf.getvalue()
    doc = {**meta, "npz_sha256": hashlib.sha256(blob).hexdigest()}
    text = json.dumps(doc, indent=1, sort_keys=True, allow_nan=True) + "\n"
    stem = file_stem(path)
    stem.parent.mkdir(parents=True, exist_ok=True)
    npz = stem.with_suffix(".npz")
    atomic_write(npz, blob)
    atomic_write(stem.with_suffix(".json"), text.encode())
    return npz


def read_regular_file(path: Path, max_bytes: int, what: str) -> bytes:
    """Bytes of ``path`` if it is a regular file of at most ``max_bytes`` (checked first).

    Raises ``ValueError`` naming ``what`` and the path for a missing file, a folder, a FIFO
    or device, or a file above the limit, and never opens anything but a regular file (a
    FIFO would block, ``/dev/zero`` never ends). The one bounded reader of the project's
    model, dataset, policy and results files.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ValueError(f"{what} {str(path)!r} does not exist") from None
    except OSError as err:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {err.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{what} {str(path)!r} is not a regular file")
    if st.st_size > max_bytes:
        raise ValueError(
            f"{what} {str(path)!r} is {st.st_size} bytes, above the limit of {max_bytes}"
        )
    try:
        # O_NONBLOCK: a path swapped for a FIFO after the stat does not hang the open
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ValueError(f"{what} {str(path)!r} is not a regular file")
            data = fh.read(max_bytes + 1)
    except OSError as err:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {err.strerror}") from None
    if len(data) > max_bytes:
        raise ValueError(f"{what} {str(path)!r} grew above the limit of {max_bytes} bytes")
    return data


def json_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` in a JSON text (brackets inside strings ignored).

    >>> json_depth('{"a": [1, {"b": "[["}]}')
    3
    """
    depth = deepest = 0
    in_string = escaped = False
    for char in text:
        if in_string:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == '"':
                in_string = False
        elif char == '"':
            in_string = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def read_json_file(path: Path, max_bytes: int, what: str, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """The JSON document in ``path``: a bounded read (:func:`read_regular_file`), then
    :func:`parse_json_bytes`."""
    return parse_json_bytes(read_regular_file(path, max_bytes, what), f"{what} {str(path)!r}")


def parse_json_bytes(raw: bytes, label: str, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """``raw`` as a JSON document: UTF-8, at most ``max_depth`` levels of nesting (checked
    before parsing), valid JSON; every problem a ``ValueError`` naming ``label``."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{label} is not UTF-8 text ({err})") from None
    if json_depth(text) > max_depth:
        raise ValueError(f"{label} nests deeper than {max_depth} levels")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as err:
        raise ValueError(f"{label} is not valid JSON ({err})") from None


#: Largest npy header read (bytes); numpy's own default limit.
MAX_NPY_HEADER_BYTES = 10_000


def npy_header(fh: Any, label: str) -> tuple[tuple[int, ...], np.dtype[Any], int]:
    """Shape, dtype and data size (bytes) an ``.npy`` stream declares, read from its header
    alone (nothing is allocated for the data).

    Only format versions 1.0 and 2.0 are read (what :func:`numpy.save` writes for plain
    arrays); object dtypes are refused. Raises ``ValueError`` naming ``label``.

    >>> buf = io.BytesIO(); np.save(buf, np.zeros((2, 3))); _ = buf.seek(0)
    >>> npy_header(buf, "x")
    ((2, 3), dtype('float64'), 48)
    """
    try:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh, MAX_NPY_HEADER_BYTES)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh, MAX_NPY_HEADER_BYTES)
        else:
            raise ValueError(f"npy format version {version} is not read (1.0 or 2.0 only)")
    except (OSError, EOFError, SyntaxError, TypeError, KeyError) as exc:
        raise ValueError(f"{label}: corrupt npy header ({type(exc).__name__}: {exc})") from None
    except ValueError as exc:
        raise ValueError(f"{label}: corrupt npy header ({exc})") from None
    if dtype.hasobject:
        raise ValueError(
            f"{label}: corrupt .npz (dtype {dtype} holds Python objects: needs pickle)"
        )
    if not all(type(n) is int and n >= 0 for n in shape):
        raise ValueError(f"{label}: npy header declares the shape {shape!r}")
    return tuple(shape), dtype, math.prod(shape) * dtype.itemsize


def _check_npz_members(zf: zipfile.ZipFile, label: str, max_bytes: int) -> None:
    """Every member's declared size (zip directory) and its npy header's shape and dtype
    checked against ``max_bytes`` and against the bytes the member holds, before any array
    is allocated: a header may declare any shape, whatever the file's size."""
    total = 0
    for info in zf.infolist():
        total += info.file_size
        if info.file_size > max_bytes or total > max_bytes:
            raise ValueError(
                f"{label}: .npz member {info.filename!r} decompresses to {info.file_size} bytes "
                f"(total {total}), above the limit of {max_bytes}"
            )
    for info in zf.infolist():
        where = f"{label}: .npz member {info.filename!r}"
        with zf.open(info) as fh:
            shape, dtype, nbytes = npy_header(fh, where)
            header_bytes = fh.tell()
        data_bytes = info.file_size - header_bytes
        if nbytes != data_bytes:
            raise ValueError(
                f"{where} declares shape {shape} of {dtype} ({nbytes} bytes) but holds "
                f"{data_bytes} bytes of data"
            )


def _load_npz(blob: bytes, label: str, max_bytes: int) -> dict[str, np.ndarray]:
    """Arrays of an npz held in memory, members' sizes and npy headers checked first."""
    try:
        with zipfile.ZipFile(io.BytesIO(blob)) as zf:
            _check_npz_members(zf, label, max_bytes)
    except (
        zipfile.BadZipFile,
        zipfile.LargeZipFile,
        OSError,
        EOFError,
        NotImplementedError,
        zlib.error,
    ) as exc:
        raise ValueError(f"{label}: corrupt .npz ({exc})") from exc
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            return {k: np.array(z[k]) for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError, zlib.error) as exc:
        raise ValueError(f"{label}: corrupt .npz ({exc})") from exc
    except MemoryError:  # the checks above bound every array by the file's size
        raise ValueError(f"{label}: its arrays do not fit in memory") from None


def read_npz_pair(
    path: str | os.PathLike[str],
    *,
    expected_format: str | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a pair written by :func:`write_npz_pair`; never unpickles, never hangs.

    Parameters
    ----------
    path : path-like
        ``name``, ``name.npz`` or ``name.json``.
    expected_format : str, optional
        Required value of the JSON's ``format`` key.
    max_bytes : int, default :data:`DEFAULT_MAX_BYTES`
        Limit on each file's size and on the arrays' total uncompressed size.

    Returns
    -------
    arrays : dict of str to ndarray
    meta : dict
        The JSON document (``npz_sha256`` included).

    Raises
    ------
    ValueError
        Missing or non-regular file, size above ``max_bytes``, corrupt or too deeply nested
        JSON, wrong ``format``, an npz that does not match its JSON (hash), corrupt npz,
        object arrays. The message names the file.
    """
    stem = file_stem(path)
    json_path, npz_path = stem.with_suffix(".json"), stem.with_suffix(".npz")
    meta = read_json_file(json_path, max_bytes, "metadata file")
    if not isinstance(meta, dict):
        raise ValueError(f"{json_path}: JSON metadata is not an object")
    if expected_format is not None and meta.get("format") != expected_format:
        raise ValueError(f"{json_path}: not a {expected_format} file")
    blob = read_regular_file(npz_path, max_bytes, "array file")
    if hashlib.sha256(blob).hexdigest() != meta.get("npz_sha256"):
        raise ValueError(f"{npz_path} does not match its .json (hash; truncated or replaced)")
    return _load_npz(blob, str(npz_path), max_bytes), meta


def machine() -> dict[str, Any]:
    """CPU model, ``nproc`` (CPUs this process may use) and the 1-min load average: the
    machine an absolute time was measured on, for reports and benchmarks."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    nproc = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return {"cpu": model, "nproc": nproc, "load_avg_1min": round(load, 2)}


def package_versions(names: Sequence[str] = DEFAULT_PACKAGES) -> dict[str, str | None]:
    """Installed versions of ``names`` (distribution names), ``None`` for a missing one.

    Examples
    --------
    >>> v = package_versions(["numpy", "no-such-package-xyz"])
    >>> v["numpy"] == np.__version__, v["no-such-package-xyz"]
    (True, None)
    """
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = None
    return out


def code_digest(paths: Iterable[Path], root: Path | None = None) -> str:
    """SHA-256 over the sorted relative paths and contents of ``paths``.

    Parameters
    ----------
    paths : iterable of Path
        Files to digest (order and duplicates do not matter).
    root : Path, optional
        Base of the relative paths; default: the files' common parent directory.

    Returns
    -------
    str
        Hex digest; it changes when a file is renamed, added, removed or edited.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "a.py").write_text("x = 1")
    >>> code_digest([d / "a.py"]) == code_digest([d / "a.py", d / "a.py"])
    True
    """
    files = sorted({Path(p).resolve() for p in paths})
    if root is None:
        base = Path(os.path.commonpath([str(f.parent) for f in files])) if files else Path()
    else:
        base = Path(root).resolve()
    h = hashlib.sha256()
    for f in files:
        rel = f.relative_to(base).as_posix().encode()
        data = f.read_bytes()
        # length-prefixed, so no concatenation of names and contents can collide
        h.update(len(rel).to_bytes(8, "little") + rel)
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()
