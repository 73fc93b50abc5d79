"""The forward pass of the batched engine: Storm's matrix stepped from the initial state.

One pass answers a :class:`Batch`: point queries ``d_k · phi`` and instantaneous rewards on
the distribution d_t, cumulative rewards (one vector per reward structure, all at once) and
the until columns, each with its own absorbing set. Every step runs on the states
reachable at that step only (:func:`layers`): for the compact DTMC, whose phase advances
with the step, that is about a third of the matrix per step.
"""

from __future__ import annotations

__all__ = ["Batch", "Column", "Layers", "MAX_LAYERS", "MAX_SETS", "Step", "forward", "layers"]

from dataclasses import dataclass, field

import numpy as np

from generator.engines.batched.arrays import ModelArrays
from generator.engines.batched.layers import MAX_LAYERS, MAX_SETS, Layers, Step, layers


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


FLOAT_ROWS_KEPT = 1_000_000
"""Largest layer x rewards block kept as floats between epochs (8 MB per array)."""


@dataclass(frozen=True)
class _Groups:
    """The distinct until columns (same left, right and lo; they differ in ``hi`` only) as
    columns 1.. of state x column masks, column 0 being the distribution itself (left true,
    right false), kept as each layer's rows. Group g joins the pass at ``start[g]``, its
    window opens at ``lo[g]`` and it leaves after ``end[g]``, its last step whose layer
    meets its right side (later steps absorb nothing); ``member[i]`` is column i's group."""

    left: list[np.ndarray]  # per layer: its states x groups
    right: list[np.ndarray]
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
    # every layer's rows in one gather (np.take: faster than fancy indexing), then per layer
    at = np.concatenate([[0], np.cumsum([len(s) for s in lay.sets])])
    states = np.concatenate(lay.sets)
    left = np.take(np.column_stack([np.ones(n, dtype=bool)] + [c.left for c in first]), states, axis=0)
    right = np.take(np.column_stack([np.zeros(n, dtype=bool)] + [c.right for c in first]), states, axis=0)
    meets = np.logical_or.reduceat(right, at[:-1], axis=0)
    full = np.logical_and.reduceat(left, at[:-1], axis=0)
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
    rows = list(zip(at[:-1], at[1:]))
    return _Groups([left[i:k] for i, k in rows], [right[i:k] for i, k in rows], lo, start, end, member, meets, full)


@dataclass
class _Config:
    """The columns of the pass and which are inside their window; per layer (``rows``,
    computed when a step first needs them) where each absorbs (its right side, inside its
    window) and what survives the step (before the window: left; inside: left and not
    right), None where that is nothing / everything. Float, C order: numpy multiplies mixed
    layouts several times slower."""

    cols: np.ndarray
    inwin: np.ndarray
    rows: dict[int, tuple[np.ndarray | None, np.ndarray | None]] = field(default_factory=dict)

    def masks(self, g: _Groups, j: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Layer j's rows: where a column absorbs (its right side, inside its window) and what
        survives (left, and not absorbed), taken and combined as booleans (an eighth of the
        bytes of floats), then 0/1 floats."""
        if j not in self.rows:
            absorbs = bool((g.meets[j, self.cols] & self.inwin).any())
            absorb = keep = None
            if absorbs or not g.full[j, self.cols].all():
                left = np.take(g.left[j], self.cols, axis=1)
                if absorbs:
                    right = np.take(g.right[j], self.cols, axis=1)
                    if not self.inwin.all():
                        right &= self.inwin
                    absorb = right.astype(float)
                    left &= ~right
                # a column that absorbs nothing on this layer (before its window, or its right
                # side does not meet the layer) keeps its left side
                keep = left.astype(float)
            self.rows[j] = (absorb, keep)
        return self.rows[j]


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
    config = _Config(cols, g.lo[cols] <= 0)
    # layer -> its mass summed over the epoch's steps (the distribution's column only where
    # no column absorbs on the layer: within an epoch that holds at every visit)
    sums: dict[int, np.ndarray] = {}
    reward_rows: dict[int, np.ndarray] = {}

    ones: dict[int, np.ndarray] = {}

    def close(e: int) -> None:
        """The epoch's absorbed mass per column and rewards collected, from its sums."""
        for j, acc in sums.items():
            if names and bounds[e] < last_k:
                rows = reward_rows.get(j)
                if rows is None:
                    rows = np.take(rewards, sets[j], axis=0)
                    if rows.size <= FLOAT_ROWS_KEPT:  # large layers: taken again when needed
                        reward_rows[j] = rows
                collected[e] += (acc[:, 0] if acc.ndim == 2 else acc) @ rows
            absorb = config.rows[j][0]
            if absorb is not None:
                if j not in ones:
                    ones[j] = np.ones(len(acc))
                absorbed[e, cols] += ones[j] @ (acc * absorb)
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
                config = _Config(cols, g.lo[cols] <= t)
            epoch += 1
        d = mass[:, 0]
        for i in by_step.get(t, ()):
            points[i] = d[batch.points[i][1][S]].sum()
        for i in inst_by_step.get(t, ()):
            instant[i] = d @ a.state_rewards[batch.instant[i][1]][S]
        absorb, keep = config.masks(g, j)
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
