"""The wavelet-plan compiler: a spec's selected features and probabilities as fixed operators.

:func:`compile_plan` turns a :class:`~handover_gym.detectors.spec.DetectorSpec` into an
immutable :class:`DetectorPlan` that computes **only the selected features** of one window and
the RVM's class probabilities from them. With ``mode="periodization"`` the wavelet packet
transform is linear in the window, so every node's coefficients are a precomputed matrix times
the window. A dense (m x 1024) matrix per selected node is cheap for the small deep nodes but
not for coarse ones (a level-3 node is 128 x 1024), so the plan (``method="auto"``) splits at a
level ``split`` chosen by a cost model:

* the nodes needed at levels <= ``split`` (the selected ones there, and the level-``split``
  ancestors of the deeper ones) come straight from the window through *banded* operators: with
  periodization a node's coefficient i is one fixed FIR filter applied at sample 2**level * i,
  so one strided view of the window (rows of samples shared by blocks of 4 coefficients) times
  a small tap matrix gives them for all signals at once;
* every deeper selected node (and the level-5 subband) is a small precomputed matrix times its
  level-``split`` ancestor; the matrices below one ancestor, for the union of the nodes the
  channels need there, are stacked into one matrix-matrix product for all channels.

All coefficients a decision reads are laid end to end in one vector: energies are sums of
squares of its segments (one ``np.add.reduceat``) divided by e_0 = ||x||**2 (0 for an all-zero
window), the subband rows are min-max scaled, the level features (when the spec has them,
:func:`~handover_gym.detectors.features.level_features`) read the interior coefficients of the
level subband and the window's spread, and the RVM needs the kernel against its relevance
vectors only, computed with the decision as two matrix-vector products on augmented
vectors. ``method="matrix"`` uses the per-node matrices on the window itself
(``split = 0``) and ``method="cascade"`` a level-by-level ``pywt.dwt`` cascade over the needed
branches (also the fallback when the window is not divisible by ``2**maxlevel``). All give the
offline pipeline's probabilities on the same window to rounding (tested to 1e-9).

A plan holds no state between calls (each call allocates its own feature vector) and its arrays
are read-only, so any number of streaming detectors may share one. Speed (one decision of the
paper-size model, ``python benchmarks/bench_detector.py --quick``) is measured there, not in
the tests; every plan variant is proven equal to the offline pipeline in
``tests/detectors/test_streaming.py`` and ``test_level_streaming.py``.
"""

from __future__ import annotations

from typing import Any, Literal, NamedTuple

import numpy as np
import pywt
from numpy.typing import ArrayLike, NDArray
from scipy.special import expit, log_expit

from .features import N_LEVEL_FEATURES, _wavelet, _wpt_batch, level_interior
from .spec import DetectorSpec

__all__ = ["METHODS", "DetectorPlan", "compile_plan"]

_Float = NDArray[np.float64]
_PAD = np.zeros(1)  # the end of the coefficient vector w (see DetectorPlan._build_plan)
_PAD.setflags(write=False)
#: Ways to compute the selected features (see the module docstring).
METHODS: tuple[str, ...] = ("auto", "cascade", "matrix")


def _circular_pieces(ext: NDArray[np.intp]) -> list[tuple[int, int]]:
    """``ext`` (consecutive indices modulo n) as a list of (start, stop) slices."""
    pieces: list[tuple[int, int]] = []
    start = int(ext[0])
    prev = start
    for v in ext[1:].tolist():
        if v != prev + 1:
            pieces.append((start, prev + 1))
            start = v
        prev = v
    pieces.append((start, prev + 1))
    return pieces


class _Band(NamedTuple):
    """Some nodes of one level computed straight from the window (see ``_make_band``)."""

    level: int
    nodes: tuple[int, ...]
    ext: NDArray[np.intp]
    length: int
    m: int
    taps: _Float
    block: int
    block_taps: _Float


class _DeepOp(NamedTuple):
    """Stacked operator from the level-``split`` node ``k0`` of some channels to the union of
    their needed descendants: ``base[rows] @ op_t`` is (channels, union rows)."""

    rows: NDArray[np.intp] | slice
    op_t: _Float


class DetectorPlan:
    """Compiled, immutable decision function of one spec: window -> features -> probabilities.

    Made by :func:`compile_plan`; attributes cannot be set once built and its arrays are
    read-only.

    Attributes
    ----------
    spec : DetectorSpec
    method : {"auto", "cascade", "matrix"}
    split : int
        Level down to which the cascade (or the banded operators) runs; matrices below it.
    """

    spec: DetectorSpec
    method: str

    def __init__(self, spec: DetectorSpec, method: str = "auto", split: int | None = None) -> None:
        spec.validate()
        if method not in METHODS:
            raise ValueError(f"method must be 'auto', 'cascade' or 'matrix', got {method!r}")
        self.spec = spec
        self.method = method
        self._build_operators(split)
        for value in vars(self).values():
            _freeze(value)
        self._frozen = True

    def __setattr__(self, name: str, value: Any) -> None:
        if getattr(self, "_frozen", False):
            raise AttributeError(f"a DetectorPlan is immutable (cannot set {name!r})")
        object.__setattr__(self, name, value)

    @property
    def split(self) -> int:
        """Level down to which the cascade runs (0: matrices on the window itself)."""
        return self._split

    def _build_operators(self, split_level: int | None) -> None:
        s = self.spec
        self._w = _wavelet(s.wavelet)
        self._n_ch = s.n_channels
        self._n_sub = s.subband_length
        self._n_features = s.n_features
        self._n_energy = int(s.energy_indices.size)
        self._offset = s.scaler_offset
        self._inv_scale = 1.0 / s.scaler_scale
        self._identity_scale = bool(np.all(s.scaler_offset == 0) and np.all(s.scaler_scale == 1))
        self._rbf = s.kernel == "rbf"
        self._n_problems = s.coef.shape[0]
        self._gamma = float(s.gamma)
        self._build_kernel()
        depth = max(s.maxlevel, s.subband_level, s.level_subband_level)
        # banded operators need shift-equivariance: the window must split evenly to depth
        self._banded = self.method != "cascade" and s.n_samples % 2**depth == 0
        if split_level is not None:
            if not 0 <= split_level <= depth:
                raise ValueError(f"split must be in [0, {depth}], got {split_level!r}")
            split = split_level
        elif self.method == "matrix":
            split = 0
        elif self.method == "cascade" or not self._banded:
            split = depth
        else:
            split = min(range(depth + 1), key=self._plan_cost)
        self._build_plan(split)

    def _build_kernel(self) -> None:
        """The kernel and decision as two matrix-vector products on augmented vectors.

        The feature vector is extended to ``z+ = [z, 1, ||z||**2]``; ``_kern_op @ z+`` gives, for
        an RBF kernel, ``-gamma ||z - rv||**2 = 2 gamma rv.z - gamma ||rv||**2 - gamma ||z||**2``
        per relevance vector (then ``exp``), or ``rv.z`` for a linear one, and a last entry that
        is 1 after the kernel (0 before ``exp``, or 1 for the linear kernel), so that
        ``_decision_op @ kernel = coef @ kernel + intercept``.
        """
        s = self.spec
        rv = s.relevance_vectors
        n_rv, nf = rv.shape
        op = np.zeros((n_rv + 1, nf + 2))
        if self._rbf:
            op[:n_rv, :nf] = 2.0 * s.gamma * rv
            op[:n_rv, nf] = -s.gamma * np.sum(rv**2, axis=1)
            op[:n_rv, nf + 1] = -s.gamma
            # last row 0: exp(0) = 1 multiplies the intercept
        else:
            op[:n_rv, :nf] = rv
            op[n_rv, nf] = 1.0
        self._kern_op = op
        self._decision_op = np.ascontiguousarray(np.hstack([s.coef, s.intercept[:, None]]))

    def _needed_nodes(
        self,
    ) -> tuple[list[tuple[int, int, int]], list[tuple[int, int, int]], list[tuple[int, int, int]]]:
        """(channel, level, index) of the selected energies (feature order), subbands, levels."""
        s = self.spec
        energy = []
        for g in s.energy_indices:
            c, node = divmod(int(g), s.n_nodes)
            j = int(np.floor(np.log2(node + 2)))  # level of the node-th node (1-based levels)
            energy.append((c, j, node - (2**j - 2)))
        sub = [(c, s.subband_level, 0) for c in range(s.n_channels)] if s.subband_level else []
        lev = [(c, s.level_subband_level, 0) for c in range(s.n_channels)] if s.n_level else []
        return energy, sub, lev

    def _plan_cost(self, split: int) -> float:
        """Rough cost (µs) of a decision's features when cascading down to level ``split``."""
        energy, sub, lev = self._needed_nodes()
        nodes = set(energy) | set(sub) | set(lev)
        n = self.spec.n_samples
        m0 = n >> split
        deep: dict[tuple[int, int], int] = {}
        for c, j, k in nodes:
            if j > split:
                key = (c, k >> (j - split))
                deep[key] = deep.get(key, 0) + (n >> j)
        levels = {j for _, j, _ in nodes if j <= split}
        if deep:
            levels.add(split)
        levels.discard(0)
        w_len = self._w.dec_len
        band = sum(4.0 + 1e-3 * 2 * (n >> j) * ((w_len - 1) * (2**j - 1) + 1) for j in levels)
        return band + sum(1.5 + 2e-4 * rows * m0 for rows in deep.values())

    def _make_band(self, level: int, nodes: list[int]) -> _Band:
        """Banded operator of some nodes of one level: a circular FIR filter and a stride.

        With periodization and a window divisible by ``2**level``, coefficient ``i`` of a node
        at ``level`` is a fixed filter applied to the samples ``2**level * i + offset + t``
        (mod n), t < L: one strided view of the (rotated, extended) window times a (L, nodes)
        tap matrix gives those nodes for every channel at once.
        """
        n = self.spec.n_samples
        basis = _wpt_batch(np.eye(n), self._w, level)[-1]  # (n, 2**level, m)
        rows = basis[:, nodes, 0].T  # coefficient 0 of each node, as a function of the input
        support = np.flatnonzero(np.any(rows != 0, axis=0))
        if support.size == 0:
            support = np.array([0])
        # smallest circular window holding the support: start after the largest gap
        gaps = np.diff(np.r_[support, support[0] + n])
        start = int(support[(int(np.argmax(gaps)) + 1) % support.size])
        length = int(n - gaps.max() + 1)
        idx = (start + np.arange(length)) % n
        taps = np.ascontiguousarray(rows[:, idx].T)  # (L, nodes)
        m = n >> level
        # shift-equivariance check of the whole operator (exact up to rounding)
        stride = 2**level
        ext = (start + np.arange(n + length)) % n
        probe = np.random.default_rng(0).normal(size=n)
        view = np.lib.stride_tricks.sliding_window_view(probe[ext], length)[::stride][:m]
        ref = np.einsum("i,ikm->km", probe, basis[:, nodes, :])
        if not np.allclose(view @ taps, ref.T, rtol=0, atol=1e-10 * np.abs(ref).max()):
            raise AssertionError("banded wavelet-packet operator is not shift-equivariant")
        # blocks of P consecutive coefficients share one row of samples (P * stride + L - stride
        # wide): P times fewer overlapping rows to copy for a product P times wider (P ~ L / 2
        # strides was fastest for db4 at levels 1-6 on 1024 samples)
        block = 1
        while 2 * block <= max(1.0, length / (2 * stride)) * 1.5 and m % (2 * block) == 0:
            block *= 2
        width = block * stride + length - stride
        block_taps = np.zeros((width, block * len(nodes)))
        for p in range(block):
            block_taps[p * stride : p * stride + length, p * len(nodes) : (p + 1) * len(nodes)] = (
                taps
            )
        return _Band(
            level=level,
            nodes=tuple(nodes),
            ext=ext,
            length=length,
            m=m,
            taps=taps,
            block=block,
            block_taps=block_taps,
        )

    def _build_plan(self, split: int) -> None:
        """Cascade (batched ``pywt.dwt``) or banded operators down to level ``split``, matrices
        below it, and the index maps of every feature into one coefficient vector.

        Level by level, one ``pywt.dwt`` call transforms every (channel, node) row whose
        descendants are needed (or, banded, the needed nodes of a level come straight from the
        window). Below ``split``, each needed node's coefficients are a fixed linear map of its
        level-``split`` ancestor, precomputed as a matrix; the matrices of one ancestor are
        stacked, so each such ancestor costs one small matrix-vector product. ``split = 0`` is
        the pure matrix method (operators on the window itself).

        All coefficients a decision reads are then laid end to end in one vector ``w``: the
        needed rows of the levels <= ``split``, then the outputs of the stacked matrices. Every
        node is a contiguous segment of ``w``, so all energies are one ``np.add.reduceat`` of
        ``w**2``, and the subbands and level features are gathers with precomputed indices.
        """
        s = self.spec
        n, n_ch = s.n_samples, s.n_channels
        energy, sub, lev = self._needed_nodes()
        needed = list(dict.fromkeys([*energy, *sub, *lev]))  # energy nodes first
        self._split = split
        lens = [n]  # coefficients per node at each level (pywt's periodization: ceil(len / 2))
        for _ in range(max((j for _, j, _ in needed), default=0)):
            lens.append((lens[-1] + 1) // 2)
        # -- the cascade over levels 0..split
        required: set[tuple[int, int, int]] = set()
        for c, j, k in needed:
            for level in range(min(j, split) + 1):
                required.add((c, level, k >> (j - level)))
        row_of: dict[tuple[int, int, int], int] = {(c, 0, 0): c for c in range(n_ch)}
        n_rows: dict[int, int] = {0: n_ch}
        self._parents: list[NDArray[np.intp]] = []
        self._bands: list[_Band] = []
        top = max((lv for _, lv, _ in required), default=0)
        if self._banded:
            # levels 1..split computed straight from the window, only the nodes used there
            direct: dict[int, set[int]] = {}
            for _c, j, k in needed:
                if j <= split:
                    direct.setdefault(j, set()).add(k)
                else:
                    direct.setdefault(split, set()).add(k >> (j - split))
            direct.pop(0, None)
            for j, ks in sorted(direct.items()):
                band = self._make_band(j, sorted(ks))
                self._bands.append(band)
                n_rows[j] = n_ch * len(band.nodes)
                for c in range(n_ch):
                    for i, k in enumerate(band.nodes):
                        row_of[(c, j, k)] = c * len(band.nodes) + i
            top = 0
        for j in range(top):
            parents = sorted(
                (c, jj, k)
                for (c, jj, k) in required
                if jj == j and ((c, j + 1, 2 * k) in required or (c, j + 1, 2 * k + 1) in required)
            )
            self._parents.append(np.array([row_of[p] for p in parents], dtype=np.intp))
            n_rows[j + 1] = 2 * len(parents)
            for i, (c, _, k) in enumerate(parents):
                row_of[(c, j + 1, 2 * k)] = i
                row_of[(c, j + 1, 2 * k + 1)] = len(parents) + i
        # -- w, part 1: the needed rows of the shallow levels (whole arrays when all are needed)
        offset_of: dict[tuple[int, int, int], int] = {}
        w_parts: list[tuple[int, NDArray[np.intp] | None]] = []
        size = 0
        for j in range(1, split + 1):
            shallow = [node for node in needed if node[1] == j]
            if not shallow:
                continue
            rows = sorted({row_of[node] for node in shallow})
            w_parts.append(
                (j, None if rows == list(range(n_rows[j])) else np.array(rows, dtype=np.intp))
            )
            for node in shallow:
                offset_of[node] = size + rows.index(row_of[node]) * lens[j]
            size += len(rows) * lens[j]
        self._w_parts = w_parts
        # -- w, part 2: deep nodes, one stacked operator per level-split ancestor
        m0 = lens[split]
        rel_depth = max((j - split for _, j, _ in needed), default=0)
        rel_basis = _wpt_batch(np.eye(m0), self._w, rel_depth) if rel_depth > 0 else []
        # nodes below one level-split ancestor k0, the union over channels: one operator read
        # once for all channels (a matrix-matrix product) beats one per channel
        groups: dict[int, dict[tuple[int, int], set[int]]] = {}
        for c, j, k in needed:
            if j > split:
                groups.setdefault(k >> (j - split), {}).setdefault((j, k), set()).add(c)
        self._deep: list[_DeepOp] = []
        for k0, union in sorted(groups.items()):
            chans = sorted(set().union(*union.values()))
            blocks: list[_Float] = []
            starts: dict[tuple[int, int], int] = {}
            count = 0
            for j, k in sorted(union):
                jj = j - split
                block = rel_basis[jj - 1][:, k - (k0 << jj), :]  # (m0, rows): already op.T
                starts[(j, k)] = count
                count += block.shape[1]
                blocks.append(block)
            for (j, k), cs in union.items():
                for c in cs:
                    offset_of[(c, j, k)] = size + chans.index(c) * count + starts[(j, k)]
            size += len(chans) * count
            rows = [row_of[(c, split, k0)] for c in chans]
            step = rows[1] - rows[0] if len(rows) > 1 else 1
            regular = step > 0 and rows == list(range(rows[0], rows[-1] + 1, step))
            self._deep.append(
                _DeepOp(
                    rows=slice(rows[0], rows[-1] + 1, step)
                    if regular
                    else np.array(rows, dtype=np.intp),
                    op_t=np.ascontiguousarray(np.hstack(blocks)),
                )
            )
        self._w_size = size + 1  # one padding element: every reduceat index is < len(w)
        # -- energies: (start, stop) pairs of w in feature order; reduceat's even outputs are
        #    the segment sums (its odd ones, gaps or single elements, are not read)
        bounds: list[int] = []
        for node in energy:
            bounds += [offset_of[node], offset_of[node] + lens[node[1]]]
        self._e_bounds = np.asarray(bounds, dtype=np.intp)
        self._e_chan = np.asarray([c for c, _, _ in energy], dtype=np.intp)
        # -- subbands (all coefficients) and level features (interior ones): gathers from w
        self._sub_idx = (
            np.array([offset_of[node] + np.arange(self._n_sub) for node in sub], dtype=np.intp)
            if sub
            else None
        )
        self._lev_idx: NDArray[np.intp] | None = None
        if lev:
            a, b = level_interior(n, self._w, s.level_subband_level)
            self._lev_idx = np.array(
                [offset_of[node] + np.arange(a, b) for node in lev], dtype=np.intp
            )
        self._lev_scale = 2.0 ** (-s.level_subband_level / 2)  # coefficients -> local mean
        self._sub_slot = self._n_energy
        self._lev_slot = self._n_energy + n_ch * self._n_sub
        # windows are extended circularly for the banded operators by slicing, not gathering
        self._band_pieces = [tuple(_circular_pieces(b.ext)) for b in self._bands]

    # -- one window ------------------------------------------------------------
    def features(self, window: ArrayLike) -> _Float:
        """Unscaled classifier features of one window of signals.

        Parameters
        ----------
        window : array_like, shape (n_channels, n_samples)

        Returns
        -------
        ndarray, shape (n_features,)
            Same values (to rounding) and order as the offline pipeline's feature union.
        """
        x = self._checked(window)
        return self._features(x)[: self._n_features].copy()

    def _checked(self, window: ArrayLike) -> _Float:
        x = np.asarray(window, dtype=np.float64)
        if x.shape != (self.spec.n_channels, self.spec.n_samples):
            raise ValueError(
                f"window has shape {x.shape}, expected "
                f"({self.spec.n_channels}, {self.spec.n_samples})"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError("window contains NaN or inf samples")
        return x

    def _coefficients(self, x: _Float) -> _Float:
        """The vector ``w`` of every coefficient a decision reads (see :meth:`_build_plan`)."""
        levels: dict[int, _Float] = {0: x}
        cur = x
        for j, parents in enumerate(self._parents, start=1):
            a, d = pywt.dwt(cur[parents], self._w, mode="periodization", axis=-1)
            cur = np.concatenate((a, d))
            levels[j] = cur
        n_ch = self._n_ch
        for band, pieces in zip(self._bands, self._band_pieces, strict=True):
            xe = np.concatenate([x[:, a:b] for a, b in pieces], axis=1)
            st = xe.strides
            bt = band.block_taps
            view = np.ndarray(
                (n_ch, band.m // band.block, bt.shape[0]),
                dtype=np.float64,
                buffer=xe,
                strides=(st[0], (st[1] * band.block) << band.level, st[1]),
            )  # the (overlapping) sample rows of the FIR blocks (a view, like as_strided)
            out = np.ascontiguousarray(view) @ bt  # (n_ch, m / P, P * nodes)
            k = len(band.nodes)
            levels[band.level] = out.reshape(n_ch, band.m, k).transpose(0, 2, 1).reshape(-1, band.m)
        parts = [
            levels[j].reshape(-1) if rows is None else levels[j][rows].reshape(-1)
            for j, rows in self._w_parts
        ]
        if self._deep:
            base = levels[self._split]
            parts += [(base[d_op.rows] @ d_op.op_t).reshape(-1) for d_op in self._deep]
        parts.append(_PAD)
        return np.concatenate(parts)

    def _features(self, x: _Float) -> _Float:
        """Augmented feature vector ``[features, 1, 0]`` of a checked window (see
        :meth:`_build_kernel`)."""
        nf = self._n_features
        feat = np.zeros(nf + 2)
        feat[nf] = 1.0
        w = self._coefficients(x)
        n_e = self._n_energy
        if n_e:
            e0 = np.einsum("ij,ij->i", x, x)[self._e_chan]
            sums = np.add.reduceat(w * w, self._e_bounds)[::2]
            np.divide(sums, e0, out=feat[:n_e], where=e0 > 0)  # e_b / e_0, 0 if e_0 = 0
        if self._sub_idx is not None:
            sb = w[self._sub_idx]
            lo = np.minimum.reduce(sb, axis=1, keepdims=True)
            span = np.maximum.reduce(sb, axis=1, keepdims=True) - lo
            sub = feat[self._sub_slot : self._lev_slot].reshape(sb.shape)
            np.subtract(sb, lo, out=sub)  # exactly 0 where the span is 0
            np.divide(sub, span, out=sub, where=span > 0)
        if self._lev_idx is not None:
            loc = w[self._lev_idx] * self._lev_scale  # local means, signal units
            lv = feat[self._lev_slot : nf].reshape(self._n_ch, N_LEVEL_FEATURES)
            np.log1p(loc.max(axis=1) - loc.min(axis=1), out=lv[:, 0])
            np.arcsinh(loc[:, -1] - loc[:, 0], out=lv[:, 1])
            dev = x - (np.add.reduce(x, axis=1) / x.shape[1])[:, None]
            np.log1p(np.sqrt(np.einsum("ij,ij->i", dev, dev) / x.shape[1]), out=lv[:, 2])
        return feat

    def probabilities(self, window: ArrayLike) -> _Float:
        """Class probabilities for one window of signals (no buffering).

        Parameters
        ----------
        window : array_like, shape (n_channels, n_samples)

        Returns
        -------
        ndarray, shape (n_classes,)
        """
        return self._probabilities(self._checked(window))

    def _probabilities(self, x: _Float) -> _Float:
        """:meth:`probabilities` without the input checks (the streaming buffer's fast path)."""
        z = self._features(x)
        nf = self._n_features
        if not self._identity_scale:
            zf = z[:nf]
            np.subtract(zf, self._offset, out=zf)
            np.multiply(zf, self._inv_scale, out=zf)
        if self._rbf:
            zf = z[:nf]
            # -gamma ||z - rv||**2 expanded (<= 0 up to rounding; the offline kernel clamps the
            # distance at 0, a 1e-16 difference)
            z[nf + 1] = zf @ zf
            kern = self._kern_op @ z
            np.exp(kern, out=kern)
        else:
            kern = self._kern_op @ z
        f = self._decision_op @ kern
        if self._n_problems == 1:
            p = float(expit(f[0]))
            return np.array([1.0 - p, p])
        sig = expit(f)
        total = sum(sig.tolist())
        if total > 1e-200:
            sig /= total
            return sig
        logp = log_expit(f)  # every class very unlikely: normalise in log space
        p = np.exp(logp - logp.max())
        return np.asarray(p / p.sum())


def _freeze(value: Any) -> None:
    """Make the arrays in ``value`` (nested in tuples, lists, named tuples) read-only."""
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif isinstance(value, tuple | list):
        for v in value:
            _freeze(v)


def compile_plan(
    spec: DetectorSpec,
    method: Literal["auto", "cascade", "matrix"] = "auto",
    split: int | None = None,
) -> DetectorPlan:
    """Compile a spec into the operators of its selected features.

    Parameters
    ----------
    spec : DetectorSpec
    method : {"auto", "cascade", "matrix"}, default "auto"
        See the module docstring.
    split : int, optional
        Force the split level (0 .. max(maxlevel, subband_level)) instead of the cost model's
        choice; every split gives the same probabilities (a test proves it).

    Returns
    -------
    DetectorPlan

    Examples
    --------
    >>> from handover_gym.detectors.model_io import load_spec
    >>> plan = compile_plan(load_spec("wpt-rvm"))
    >>> p = plan.probabilities(np.zeros((2, 1024)))
    >>> p.shape, bool(abs(p.sum() - 1) < 1e-12)
    ((3,), True)
    """
    return DetectorPlan(spec, method, split)
