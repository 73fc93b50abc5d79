"""The forward pass of the batched engine: Storm's matrix stepped from the initial state.

One pass answers a :class:`Batch`: point queries ``d_k · phi`` and instantaneous rewards on
the distribution d_t, cumulative rewards (one vector per reward structure, all at once) and
the until columns, each with its own absorbing set. Every step runs on the states
reachable at that step only (:func:`layers`): for the compact DTMC, whose phase advances
with the step, that is about a third of the matrix per step.
"""

from __future__ import annotations

__all__ = ["Batch", "Column", "Layers", "MAX_LAYERS", "forward", "layers"]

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


@dataclass(frozen=True)
class Layers:
    """The states reachable at exactly step t, as a cycle of sets: step t is in set
    ``order[t]``, and ``steps[j]`` maps a vector on set j to one on the next set
    (transposed rows of the matrix, columns renumbered into the next set). The sets repeat
    with a period once one recurs, since step t + 1's set is the successors of step t's."""

    sets: list[np.ndarray]
    order: list[int]
    steps: list[sp.spmatrix]


def layers(a: ModelArrays, horizon: int) -> Layers | None:
    """:class:`Layers` up to ``horizon`` (None: more than MAX_LAYERS distinct sets)."""
    m = a.matrix
    sets: list[np.ndarray] = []
    blocks: list[sp.spmatrix] = []
    seen: dict[bytes, int] = {}
    order: list[int] = []
    cur = np.array([a.initial])
    hit = np.zeros(a.states, dtype=bool)
    position = np.empty(a.states, dtype=np.int64)
    for t in range(horizon + 1):
        key = cur.tobytes()
        if key in seen:
            first = seen[key]
            period = len(sets) - first
            order += [first + (i % period) for i in range(horizon + 1 - t)]
            return Layers(sets, order, blocks)
        if len(sets) >= MAX_LAYERS:
            return None
        seen[key] = len(sets)
        sets.append(cur)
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
        block = sp.csr_matrix((m.data[flat], position[targets], ptr), shape=(len(sets[-1]), len(cur)))
        blocks.append(block.T)  # CSC: a step is block.T @ mass
    return Layers(sets, order, blocks)


def forward(a: ModelArrays, batch: Batch) -> dict[str, np.ndarray]:
    """One pass from the initial state: the shared distribution and the until columns, each
    step on the states reachable at that step only (:func:`layers`)."""
    horizon = max(
        [k for k, _ in batch.points]
        + [k for k, _ in batch.instant]
        + [k for k, _ in batch.cumulative]
        + [c.hi for c in batch.columns]
        + [0]
    )
    q = len(batch.columns)
    lay = layers(a, horizon)
    if lay is None:
        lay = Layers([np.arange(a.states)], [0] * (horizon + 1), [a.transposed])
    sets, order = lay.sets, lay.order
    names = sorted({r for _, r in batch.cumulative})
    full_rewards = np.stack([a.step_rewards[r] for r in names], axis=1) if names else None
    # column 0 is the distribution d_t (never masked), columns 1.. the until columns
    one = np.ones((a.states, 1))
    zero = np.zeros((a.states, 1))
    L = np.hstack([one] + [c.left[:, None] for c in batch.columns]).astype(float)
    R = np.hstack([zero] + [c.right[:, None] for c in batch.columns]).astype(float)
    K = L * (1.0 - R)
    lo = np.array([0] + [c.lo for c in batch.columns])
    hi = np.array([horizon + 1] + [c.hi for c in batch.columns])
    per_step = np.zeros((horizon + 1, len(names)))
    points = np.zeros(len(batch.points))
    instant = np.zeros(len(batch.instant))
    until = np.zeros(1 + q)
    by_step: dict[int, list[int]] = {}
    for i, (k, _) in enumerate(batch.points):
        by_step.setdefault(k, []).append(i)
    inst_by_step: dict[int, list[int]] = {}
    for i, (k, _) in enumerate(batch.instant):
        inst_by_step.setdefault(k, []).append(i)
    # rewards per layer; on a large layer as a sparse (reward x state) matrix: most states
    # collect none in a step (dense is faster below about 50,000 states)
    layer_rewards = (
        {
            j: (sp.csr_matrix(full_rewards[sets[j]].T) if len(sets[j]) > 50_000 else full_rewards[sets[j]])
            for j in set(order)
        }
        if full_rewards is not None
        else {}
    )
    # a column whose left side is true everywhere carries the distribution itself until its
    # window opens: it joins the pass at lo (a copy of d_lo); every column leaves after hi.
    # Between these events the columns' masks depend on the step's layer only.
    start = [0] + [c.lo if c.left.all() else 0 for c in batch.columns]
    events = sorted({0} | {int(x) for j in range(1, q + 1) for x in (start[j], lo[j], hi[j])})
    active = [0]  # column 0: the distribution d_t
    mults: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    mass = np.zeros((len(sets[order[0]]), 1))
    mass[np.searchsorted(sets[order[0]], a.initial), 0] = 1.0
    epoch, live_any = -1, False
    live = absorbed = np.zeros(1)
    event_set = set(events)
    for t in range(horizon + 1):
        S = sets[order[t]]
        if t in event_set:
            if epoch >= 0:
                until[active] += absorbed
            joining = [j for j in range(1, q + 1) if start[j] == t]
            if joining:
                active = active + joining
                mass = np.hstack([mass] + [mass[:, :1]] * len(joining))
            epoch += 1
            cols = np.array(active)
            live = ((lo[cols] <= t) & (t <= hi[cols])).astype(float)
            live[0] = 0.0
            live_any = bool(live.any())
            status = np.where(lo[cols] > t, 0, np.where(t < hi[cols], 1, 2))  # before, in, at the end
            absorbed = np.zeros(len(active))
        d = mass[:, 0]
        for i in by_step.get(t, ()):
            points[i] = d[batch.points[i][1][S]].sum()
        for i in inst_by_step.get(t, ()):
            instant[i] = d @ a.state_rewards[batch.instant[i][1]][S]
        if names:
            rw = layer_rewards[order[t]]
            per_step[t] = rw @ d if sp.issparse(rw) else d @ rw
        if len(active) > 1:
            key = (order[t], epoch)
            if key not in mults:
                Rs = R[S][:, cols]
                mults[key] = (
                    Rs,
                    np.where(status == 0, L[S][:, cols], np.where(status == 1, K[S][:, cols], 0.0)),
                    np.ones(len(S)),
                )
            Rs, mult, ones = mults[key]
            if live_any:
                absorbed += live * (ones @ (mass * Rs))
            mass *= mult
            if (status == 2).any():  # windows that closed at this step leave
                until[active] += absorbed
                keep = status != 2
                active = [j for j, k in zip(active, keep) if k]
                mass = np.ascontiguousarray(mass[:, keep])
                cols, status, live = np.array(active), status[keep], live[keep]
                live_any, absorbed, epoch = bool(live.any()), np.zeros(len(active)), epoch + 1
        if t < horizon:
            mass = lay.steps[order[t]] @ mass
    until[active] += absorbed
    cum_index = {r: j for j, r in enumerate(names)}
    cumulative = np.array([per_step[:k, cum_index[r]].sum() for k, r in batch.cumulative])
    return {"points": points, "instant": instant, "columns": until[1:], "cumulative": cumulative}
