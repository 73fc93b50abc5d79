"""The forward pass of the batched engine: Storm's matrix stepped from the initial state.

One pass answers a :class:`Batch`: point queries ``d_k · phi`` and instantaneous rewards on
the distribution d_t, cumulative rewards (one vector per reward structure, all at once) and
the until columns, each with its own absorbing set. Every step runs on the states
reachable at that step only (:func:`layers`): for the compact DTMC, whose phase advances
with the step, that is about a third of the matrix per step.
"""

from __future__ import annotations

__all__ = ["Batch", "Column", "Layers", "MAX_LAYERS", "Step", "forward", "layers"]

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from generator.engines.batched.arrays import ModelArrays


@dataclass
class Column:
    left: np.ndarray
    right: np.ndarray
    lo: int
    hi: int


@dataclass
class Batch:
    """What the forward pass computes: point queries, rewards per step, until columns."""

    points: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (step, target)
    cumulative: list[tuple[int, str]] = field(default_factory=list)  # (k, reward)
    instant: list[tuple[int, str]] = field(default_factory=list)  # (k, reward)
    columns: list[Column] = field(default_factory=list)


MAX_LAYERS = 64
"""Distinct step layers tracked before the pass falls back to the whole matrix per step."""


try:  # scipy's own CSR x dense kernel (what ``csr_matrix @ array`` runs), called directly:
    # on layers of a few thousand states the operator's checks cost a fifth of the product
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
except ImportError:  # another scipy layout: the public operator
    _csr_matvecs = None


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


@dataclass(frozen=True)
class _Pattern:
    """:class:`Layers` without the probabilities: each step's block as the positions of its
    entries in the model's matrix, with the block's own (read-only) column indices and row
    starts. Models with one sparsity pattern share it (a sweep's strategies)."""

    sets: list[np.ndarray]
    order: list[int]
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]]  # entries, indices, indptr, shape


_PATTERNS: OrderedDict[bytes, _Pattern | None] = OrderedDict()
PATTERN_CACHE_ENTRIES = 2_000_000
"""Matrix entries of the patterns kept per process (least recently used ones go first)."""


def layers(a: ModelArrays, horizon: int) -> Layers | None:
    """:class:`Layers` up to ``horizon`` (None: more than MAX_LAYERS distinct sets)."""
    m = a.matrix
    key = hashlib.blake2b(
        np.array([a.states, a.initial, horizon], dtype=np.int64).tobytes()
        + np.ascontiguousarray(m.indptr, dtype=np.int64).tobytes()
        + np.ascontiguousarray(m.indices, dtype=np.int64).tobytes(),
        digest_size=16,
    ).digest()
    if key in _PATTERNS:
        _PATTERNS.move_to_end(key)
        pattern = _PATTERNS[key]
    else:
        pattern = _pattern(a, horizon)
        _PATTERNS[key] = pattern
        while (
            sum(0 if p is None else sum(len(e) for e, *_ in p.blocks) for p in _PATTERNS.values())
            > (PATTERN_CACHE_ENTRIES)
            and len(_PATTERNS) > 1
        ):
            _PATTERNS.popitem(last=False)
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
            return None
        seen[key] = len(sets)
        sets.append(frozen(cur))
        order.append(len(sets) - 1)
        # the rows of the layer (CSR slicing by hand: scipy's fancy indexing costs more)
        first, lens = m.indptr[cur], m.indptr[cur + 1] - m.indptr[cur]
        ptr = np.concatenate([[0], np.cumsum(lens)])
        flat = np.arange(ptr[-1]) - np.repeat(ptr[:-1] - first, lens)
        targets = m.indices[flat]
        hit[:] = False
        hit[targets] = True
        cur = np.flatnonzero(hit)
        position[cur] = np.arange(len(cur))
        # the block's transpose in CSR, its entries numbered by their place in the matrix
        block = sp.csr_matrix((np.arange(len(flat)), position[targets], ptr), shape=(len(sets[-1]), len(cur)))
        step = Step.of(block.T.tocsr())
        blocks.append((frozen(flat[step.data]), frozen(step.indices), frozen(step.indptr), step.shape))
    return _Pattern(sets, order, blocks)


@dataclass(frozen=True)
class _Groups:
    """The distinct until columns (same left, right and lo; they differ in ``hi`` only) as
    columns 1.. of state x column masks, column 0 being the distribution itself (left true,
    right false). Group g joins the pass at ``start[g]``, its window opens at ``lo[g]`` and
    it leaves after ``end[g]``, its last step whose layer meets its right side (later
    steps absorb nothing); ``member[i]`` is column i's group."""

    left: np.ndarray
    right: np.ndarray
    lo: np.ndarray
    start: np.ndarray
    end: np.ndarray
    member: list[int]
    meets: np.ndarray  # layer x group: the right side meets the layer
    full: np.ndarray  # layer x group: the left side holds on the whole layer


def _groups(a: ModelArrays, lay: Layers, columns: list[Column]) -> _Groups:
    """A column whose left side is true everywhere carries the distribution itself until it
    first absorbs: it joins the pass then (a copy of d_t), not at step 0."""
    index: dict[tuple[bytes, bytes, int], int] = {}
    first: list[Column] = []
    hi: list[int] = []
    member = []
    for c in columns:
        key = (c.left.tobytes(), c.right.tobytes(), c.lo)
        if key not in index:
            index[key] = len(first) + 1
            first.append(c)
            hi.append(c.hi)
        g = index[key]
        hi[g - 1] = max(hi[g - 1], c.hi)
        member.append(g)
    n = a.states
    left = np.column_stack([np.ones(n, dtype=bool)] + [c.left for c in first])
    right = np.column_stack([np.zeros(n, dtype=bool)] + [c.right for c in first])
    meets = np.array([np.take(right, s, axis=0).any(axis=0) for s in lay.sets])
    full = np.array([np.take(left, s, axis=0).all(axis=0) for s in lay.sets])
    lo = np.array([0] + [c.lo for c in first])
    start = np.zeros(len(lo), dtype=np.int64)
    end = np.full(len(lo), len(lay.order) - 1)
    order = np.array(lay.order)
    for g, c in enumerate(first, start=1):
        useful = c.lo + np.flatnonzero(meets[order[c.lo : hi[g - 1] + 1], g])
        if len(useful) == 0:
            start[g], end[g] = hi[g - 1] + 1, -1  # absorbs nothing: never joins
        else:
            start[g] = useful[0] if c.left.all() else 0
            end[g] = useful[-1]
    return _Groups(left, right, lo, start, end, member, meets, full)


@dataclass
class _Config:
    """The columns of the pass and which are inside their window, with the groups' masks
    for them over all states (float, C order: numpy multiplies mixed layouts several times
    slower); per layer, their rows (``rows``), computed when a step first needs them."""

    cols: np.ndarray
    inwin: np.ndarray
    absorb: np.ndarray  # states x cols: right, inside the window
    keep: np.ndarray  # states x cols: before the window left, inside left and not right
    rows: dict[int, tuple[np.ndarray | None, np.ndarray | None]] = field(default_factory=dict)


def _config(g: _Groups, cols: np.ndarray, t: int) -> _Config:
    inwin = g.lo[cols] <= t
    absorb = g.right[:, cols] & inwin
    keep = g.left[:, cols] & ~absorb
    return _Config(cols, inwin, absorb.astype(float, order="C"), keep.astype(float, order="C"))


def _rows(c: _Config, g: _Groups, j: int, S: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Layer j's rows of the configuration's masks: where each column absorbs and what
    survives the step; None where that is nothing / everything (read from the groups'
    per-layer summaries, without looking at the rows)."""
    if j not in c.rows:
        absorbs = bool((g.meets[j, c.cols] & c.inwin).any())
        whole = bool(np.where(c.inwin, g.meets[j, c.cols] == 0, True).all() and g.full[j, c.cols].all())
        c.rows[j] = (
            np.take(c.absorb, S, axis=0) if absorbs else None,
            None if whole else np.take(c.keep, S, axis=0),
        )
    return c.rows[j]


def forward(a: ModelArrays, batch: Batch) -> dict[str, np.ndarray]:
    """One pass from the initial state: the shared distribution and the until columns, each
    step on the states reachable at that step only (:func:`layers`).

    Between two events (a column joins, opens its window or leaves; a query's step) the
    masks of a layer are fixed, so the pass only sums the mass of each layer over the steps
    of such an epoch; what the columns absorbed and what the rewards collected in it are
    those sums times the layer's masks and reward vectors, taken when the epoch ends. All
    terms stay nonnegative sums of products (:func:`..evaluate.rounding_bound`)."""
    horizon = max(
        [k for k, _ in batch.points]
        + [k for k, _ in batch.instant]
        + [k for k, _ in batch.cumulative]
        + [c.hi for c in batch.columns]
        + [0]
    )
    lay = layers(a, horizon)
    if lay is None:
        lay = Layers([np.arange(a.states)], [0] * (horizon + 1), [Step.of(a.transposed)])
    sets, order = lay.sets, lay.order
    g = _groups(a, lay, batch.columns)
    points = np.zeros(len(batch.points))
    instant = np.zeros(len(batch.instant))
    by_step: dict[int, list[int]] = {}
    for i, (k, _) in enumerate(batch.points):
        by_step.setdefault(k, []).append(i)
    inst_by_step: dict[int, list[int]] = {}
    for i, (k, _) in enumerate(batch.instant):
        inst_by_step.setdefault(k, []).append(i)
    names = sorted({r for _, r in batch.cumulative})
    rewards = np.stack([a.step_rewards[r] for r in names], axis=1) if names else np.zeros((a.states, 0))
    last_k = max([k for k, _ in batch.cumulative], default=0)
    joins = g.start <= g.end
    events = (
        {0, horizon + 1}
        | {k for k, _ in batch.cumulative}
        | {c.hi + 1 for c in batch.columns}
        | {int(x) for i in np.flatnonzero(joins) for x in (g.start[i], g.lo[i], g.end[i] + 1)}
    )
    bounds = sorted(e for e in events if e <= horizon + 1)  # epoch e: steps bounds[e] .. bounds[e + 1] - 1
    absorbed = np.zeros((len(bounds), len(g.lo)))  # [epoch, group]
    collected = np.zeros((len(bounds), len(names)))  # [epoch, reward]
    cols = np.zeros(1, dtype=np.int64)  # the groups in the pass; column 0: the distribution
    config = _config(g, cols, 0)
    # layer -> its mass summed over the epoch's steps (the distribution's column only where
    # no column absorbs on the layer: within an epoch that holds at every visit)
    sums: dict[int, np.ndarray] = {}
    reward_rows: dict[int, np.ndarray] = {}

    def close(e: int) -> None:
        """The epoch's absorbed mass per column and rewards collected, from its sums."""
        for j, acc in sums.items():
            if names:
                if j not in reward_rows:
                    reward_rows[j] = np.take(rewards, sets[j], axis=0)
                collected[e] += (acc[:, 0] if acc.ndim == 2 else acc) @ reward_rows[j]
            absorb = config.rows[j][0]
            if absorb is not None:
                absorbed[e, cols] += np.ones(len(acc)) @ (acc * absorb)
        sums.clear()

    mass = np.zeros((len(sets[order[0]]), 1))
    mass[np.searchsorted(sets[order[0]], a.initial), 0] = 1.0
    epoch = -1
    for t in range(horizon + 1):
        j = order[t]
        S = sets[j]
        if t == bounds[epoch + 1]:
            if epoch >= 0:
                close(epoch)
            stay = g.end[cols] >= t
            stay[0] = True
            if not stay.all():
                mass, cols = np.ascontiguousarray(mass[:, stay]), cols[stay]
            joining = np.flatnonzero(joins & (g.start == t))
            if len(joining):
                mass = np.hstack([mass] + [mass[:, :1]] * len(joining))
                cols = np.concatenate([cols, joining])
            if not np.array_equal(cols, config.cols) or not np.array_equal(config.inwin, g.lo[cols] <= t):
                config = _config(g, cols, t)
            epoch += 1
        d = mass[:, 0]
        for i in by_step.get(t, ()):
            points[i] = d[batch.points[i][1][S]].sum()
        for i in inst_by_step.get(t, ()):
            instant[i] = d @ a.state_rewards[batch.instant[i][1]][S]
        absorb, keep = _rows(config, g, j, S)
        if absorb is not None:
            if j in sums:
                sums[j] += mass
            else:
                sums[j] = mass.copy()
        elif t < last_k:
            if j in sums:
                sums[j] += d
            else:
                sums[j] = d.copy()
        if keep is not None:
            mass *= keep
        if t < horizon:
            mass = lay.steps[j] @ mass
    close(epoch)
    cum_index = {r: i for i, r in enumerate(names)}
    first = {b: e for e, b in enumerate(bounds)}  # an event's step -> the epoch it opens
    cumulative = np.array([collected[: first[k], cum_index[r]].sum() for k, r in batch.cumulative])
    columns = np.array([absorbed[: first[c.hi + 1], grp].sum() for c, grp in zip(batch.columns, g.member)])
    return {"points": points, "instant": instant, "columns": columns, "cumulative": cumulative}
