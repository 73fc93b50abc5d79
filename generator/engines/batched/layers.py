"""The step layers of the batched forward pass: the states reachable at exactly step t and
each step's matrix between consecutive layers, read from Storm's matrix.

For the compact DTMC, whose phase advances with the step, a layer is about a third of the
states, and the layers repeat with the round's period after a few dozen steps. Points of a
sweep with one sparsity pattern (the same model at several strategies' constants, or
design mixes that give the same graph) share the layers' index arrays; only each model's
probabilities are gathered into them.
"""

from __future__ import annotations

__all__ = ["Layers", "MAX_LAYERS", "MAX_SETS", "PATTERN_CACHE_ENTRIES", "Step", "layers"]

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from generator.engines.batched.arrays import ModelArrays

try:  # scipy's own kernels (what ``csr_matrix @ array`` and ``.tocsc()`` run), called
    # directly: on layers of a few thousand states the public operators' checks cost a fifth
    # of the product and two thirds of the transposition
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
    from scipy.sparse._sparsetools import csr_tocsc as _csr_tocsc
except ImportError:  # another scipy layout: the public operators
    _csr_matvecs = _csr_tocsc = None

MAX_LAYERS = 64
"""Distinct step layers tracked before the pass steps through the chain's cyclic classes
(at most MAX_LAYERS of them, :func:`_cyclic`), or else the whole matrix, per step."""

MAX_SETS = 2 * MAX_LAYERS
"""Most state sets a pass steps through: the exact layers, then the cyclic classes."""


@dataclass(frozen=True)
class Step:
    """One step's matrix in CSR (rows: the next layer's states, columns: this layer's)."""

    data: np.ndarray
    indices: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]

    @classmethod
    def of(cls, m: sp.csr_matrix) -> "Step":
        dtype = np.int32 if max(m.nnz, *m.shape) < 2**31 else np.int64
        return cls(m.data, m.indices.astype(dtype), m.indptr.astype(dtype), m.shape)

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        """The step applied to the columns of x (a C-ordered float matrix)."""
        if _csr_matvecs is None:
            return sp.csr_matrix((self.data, self.indices, self.indptr), shape=self.shape) @ x
        y = np.zeros((self.shape[0], x.shape[1]))
        x = np.ascontiguousarray(x, dtype=float)
        _csr_matvecs(self.shape[0], self.shape[1], x.shape[1], self.indptr, self.indices, self.data, x, y)
        return y


@dataclass(frozen=True)
class Layers:
    """The states reachable at exactly step t, as a cycle of sets: step t is in set
    ``order[t]``, and ``steps[j]`` maps a vector on set j to one on the next set
    (transposed rows of the matrix, columns renumbered into the next set; CSR, rows = the
    next set's states). The sets repeat with a period once one recurs, since step t + 1's
    set is the successors of step t's."""

    sets: list[np.ndarray]
    order: list[int]
    steps: list[Step]


@dataclass(frozen=True, eq=False)  # identity: its fields are arrays
class _Pattern:
    """:class:`Layers` without the probabilities: each step's block as the positions of its
    entries in the model's matrix, with the block's own (read-only) column indices and row
    starts. Models with one sparsity pattern share it (a sweep's strategies)."""

    sets: list[np.ndarray]
    order: list[int]
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]]  # entries, indices, indptr, shape


@dataclass(frozen=True, eq=False)  # identity (list.remove below): its fields are arrays
class _Cached:
    size: tuple[int, int, int, int]  # states, entries, initial state, horizon
    indptr: np.ndarray
    indices: np.ndarray
    pattern: _Pattern | None

    def matches(self, size: tuple[int, int, int, int], m: sp.csr_matrix) -> bool:
        return size == self.size and np.array_equal(m.indptr, self.indptr) and np.array_equal(m.indices, self.indices)

    @property
    def entries(self) -> int:
        return len(self.indices) + (0 if self.pattern is None else sum(len(e) for e, *_ in self.pattern.blocks))


_PATTERNS: list[_Cached] = []  # most recently used last
PATTERN_CACHE_ENTRIES = 4_000_000
"""Matrix entries of the patterns kept per process (least recently used ones go first)."""


def layers(a: ModelArrays, horizon: int) -> Layers | None:
    """:class:`Layers` up to ``horizon`` (None: more than MAX_LAYERS distinct sets)."""
    m = a.matrix
    size = (a.states, m.nnz, a.initial, horizon)
    hit = next((c for c in _PATTERNS if c.matches(size, m)), None)
    if hit is not None:
        _PATTERNS.remove(hit)
    else:
        hit = _Cached(size, m.indptr.copy(), m.indices.copy(), _pattern(a, horizon))
        while _PATTERNS and sum(c.entries for c in _PATTERNS) + hit.entries > PATTERN_CACHE_ENTRIES:
            _PATTERNS.pop(0)
    _PATTERNS.append(hit)
    pattern = hit.pattern
    if pattern is None:
        return None
    data = m.data
    return Layers(pattern.sets, pattern.order, [Step(data[e], i, p, shape) for e, i, p, shape in pattern.blocks])


def _pattern(a: ModelArrays, horizon: int) -> _Pattern | None:
    m = a.matrix
    sets: list[np.ndarray] = []
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]] = []
    seen: dict[bytes, int] = {}
    order: list[int] = []
    cur = np.array([a.initial])
    hit = np.zeros(a.states, dtype=bool)
    position = np.empty(a.states, dtype=np.int64)

    def frozen(x: np.ndarray) -> np.ndarray:
        x.setflags(write=False)  # shared by every model of the pattern
        return x

    for t in range(horizon + 1):
        key = cur.tobytes()
        if key in seen:
            first = seen[key]
            period = len(sets) - first
            order += [first + (i % period) for i in range(horizon + 1 - t)]
            break
        if len(sets) >= MAX_LAYERS:
            return _then_cyclic(a, horizon, sets, order, blocks)
        seen[key] = len(sets)
        sets.append(frozen(cur))
        order.append(len(sets) - 1)
        ptr, flat = _rows(m, cur)
        targets = m.indices[flat]
        hit[:] = False
        hit[targets] = True
        cur = np.flatnonzero(hit)
        position[cur] = np.arange(len(cur))
        # the block's transpose in CSR (rows: the next layer), its entries numbered by their
        # place in the matrix
        entries, indices, indptr = _transpose(ptr, position[targets], len(cur))
        blocks.append((frozen(flat[entries]), frozen(indices), frozen(indptr), (len(cur), len(sets[-1]))))
    return _Pattern(sets, order, blocks)


def _then_cyclic(
    a: ModelArrays,
    horizon: int,
    sets: list[np.ndarray],
    order: list[int],
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]],
) -> _Pattern | None:
    """The exact layers found so far, then the cyclic classes (:func:`_cyclic`): the last
    exact layer's block maps into the class of the next step (which holds its successors)."""
    cyc = _cyclic(a, horizon)
    if cyc is None:
        return None
    t, n = len(order), len(sets)
    m = a.matrix
    nxt = cyc.order[t]
    position = np.empty(a.states, dtype=np.int64)
    position[cyc.sets[nxt]] = np.arange(len(cyc.sets[nxt]))
    cur = sets[-1]
    ptr, flat = _rows(m, cur)
    entries, indices, indptr = _transpose(ptr, position[m.indices[flat]], len(cyc.sets[nxt]))
    blocks[-1] = (flat[entries], indices, indptr, (len(cyc.sets[nxt]), len(cur)))
    return _Pattern(
        sets + cyc.sets,
        order + [n + j for j in cyc.order[t:]],
        blocks + cyc.blocks,
    )


def _cyclic(a: ModelArrays, horizon: int) -> _Pattern | None:
    """The chain's cyclic classes as the layers (None: the chain is aperiodic): with d the
    gcd of level(u) + 1 - level(v) over its edges (level: the breadth-first distance from
    the initial state), every path to a state has a length congruent to its level modulo d,
    so the mass at step t lies on the states whose level is t mod d, and each step maps class
    j into class j + 1 (mod d). The compact DTMC's phases make d = 3 whatever the fatigue
    state (the spells' exact layers grow for 200 steps, past MAX_LAYERS)."""
    m = a.matrix
    level = np.full(a.states, -1, dtype=np.int64)
    cur = np.array([a.initial])
    level[cur] = 0
    t = 0
    while len(cur):
        t += 1
        targets = m.indices[_rows(m, cur)[1]]
        cur = np.unique(targets[level[targets] < 0])
        level[cur] = t
    sources = np.repeat(np.arange(a.states), np.diff(m.indptr))
    d = int(np.gcd.reduce(np.abs(level[sources] + 1 - level[m.indices]))) if m.nnz else 0
    if d <= 1 or d > MAX_LAYERS or np.any(level < 0):
        return None
    cls = level % d
    sets = [np.flatnonzero(cls == j) for j in range(d)]
    position = np.empty(a.states, dtype=np.int64)
    for s_ in sets:
        position[s_] = np.arange(len(s_))
    blocks = []
    for j, cur in enumerate(sets):
        ptr, flat = _rows(m, cur)
        nxt = sets[(j + 1) % d]
        entries, indices, indptr = _transpose(ptr, position[m.indices[flat]], len(nxt))
        blocks.append((flat[entries], indices, indptr, (len(nxt), len(cur))))
    for s_ in sets:
        s_.setflags(write=False)
    order = [(int(cls[a.initial]) + t) % d for t in range(horizon + 1)]
    return _Pattern(sets, order, blocks)


def _rows(m: sp.csr_matrix, cur: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``cur`` of a CSR matrix (CSR slicing by hand: scipy's fancy indexing costs
    more): their row starts in the slice, and each slice entry's position in the matrix."""
    first, lens = m.indptr[cur], m.indptr[cur + 1] - m.indptr[cur]
    ptr = np.concatenate([[0], np.cumsum(lens)])
    return ptr, np.arange(ptr[-1]) - np.repeat(ptr[:-1] - first, lens)


def _transpose(ptr: np.ndarray, cols: np.ndarray, n_cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The transpose of the CSR pattern (ptr, cols) with ``n_cols`` columns: for each entry
    of the transpose, in its row order, the entry's number in the original, and the
    transpose's column indices and row starts (int32 where they fit)."""
    n_rows, nnz = len(ptr) - 1, len(cols)
    dtype = np.int32 if max(nnz, n_rows, n_cols) < 2**31 else np.int64
    numbers = np.arange(nnz, dtype=np.int64)
    if _csr_tocsc is None:
        t = sp.csr_matrix((numbers, cols, ptr), shape=(n_rows, n_cols)).T.tocsr()
        return t.data, t.indices.astype(dtype), t.indptr.astype(dtype)
    entries = np.empty(nnz, dtype=np.int64)
    indices = np.empty(nnz, dtype=dtype)
    indptr = np.empty(n_cols + 1, dtype=dtype)
    _csr_tocsc(n_rows, n_cols, ptr.astype(dtype), cols.astype(dtype), numbers, indptr, indices, entries)
    return entries, indices, indptr
