"""The batched forward pass (engines/batched/passes.py) against a naive computation of each
query on its own over the whole matrix: random DTMCs with a phase (the layers cycle), one
whose layers never repeat (the whole-matrix fallback), columns that share a group, columns
whose left side is not true everywhere, windows that open late, reward sums at several k."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from generator.engines.batched.arrays import ModelArrays
from generator.engines.batched.passes import MAX_LAYERS, Batch, Column, forward, layers

REL = 1e-13  # both sides sum the same nonnegative terms in another order


def _chain(n: int, phases: int, seed: int) -> ModelArrays:
    """A DTMC on n states in `phases` phases: each state moves to 1-4 random states of the
    next phase (so the states reachable at step t depend on t mod phases, plus the start)."""
    rng = np.random.default_rng(seed)
    phase = np.arange(n) % phases
    rows, cols, vals = [], [], []
    for s in range(n):
        nxt = np.flatnonzero(phase == (phase[s] + 1) % phases)
        k = min(len(nxt), int(rng.integers(1, 5)))
        tgt = rng.choice(nxt, size=k, replace=False)
        p = rng.random(k) + 0.1
        rows += [s] * k
        cols += list(tgt)
        vals += list(p / p.sum())
    m = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    labels = {f"l{i}": rng.random(n) < 0.3 for i in range(4)}
    steps = {"a": rng.random(n), "b": rng.random(n) * (rng.random(n) < 0.5)}
    return ModelArrays(m, 0, labels, steps, {"a": rng.random(n), "b": None}, m.T.tocsr())


def _line(n: int) -> ModelArrays:
    """0 -> 1 -> ... -> n-1 (absorbing), half a step back from each: no two layers equal."""
    rows, cols, vals = [], [], []
    for s in range(n - 1):
        rows += [s, s]
        cols += [s + 1, max(s - 1, 0)]
        vals += [0.5, 0.5]
    rows.append(n - 1)
    cols.append(n - 1)
    vals.append(1.0)
    m = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    m.sum_duplicates()
    rng = np.random.default_rng(1)
    labels = {f"l{i}": rng.random(n) < 0.4 for i in range(4)}
    return ModelArrays(m, 0, labels, {"a": rng.random(n), "b": rng.random(n)}, {"a": rng.random(n)}, m.T.tocsr())


def _naive_until(a: ModelArrays, left, right, lo: int, hi: int) -> float:
    v = np.zeros(a.states)
    v[a.initial] = 1.0
    total = 0.0
    for t in range(hi + 1):
        if t >= lo:
            total += v[right].sum()
            v = v * (left & ~right)
        else:
            v = v * left
        v = a.transposed @ v
    return total


def _naive_distributions(a: ModelArrays, horizon: int) -> list[np.ndarray]:
    d = np.zeros(a.states)
    d[a.initial] = 1.0
    out = [d]
    for _ in range(horizon):
        out.append(a.transposed @ out[-1])
    return out


def _batch(a: ModelArrays, horizon: int) -> Batch:
    L = a.labels
    everywhere = np.ones(a.states, dtype=bool)
    cols = [
        Column(everywhere, L["l0"], 0, horizon),  # F<=h l0
        Column(everywhere, L["l0"], 0, 3),  # same group, shorter
        Column(everywhere, L["l0"], 0, horizon // 2),
        Column(everywhere, L["l0"], 0, horizon),  # a duplicate
        Column(everywhere, L["l1"] & ~L["l2"], 2, horizon - 1),  # window opens late
        Column(L["l3"] | L["l1"], L["l2"], 0, horizon),  # left not everywhere
        Column(L["l3"] | L["l1"], L["l2"], 4, 7),  # ... with a late window
        Column(everywhere, np.zeros(a.states, dtype=bool), 0, horizon),  # absorbs nothing
        Column(everywhere, L["l1"], horizon - 2, horizon),
    ]
    return Batch(
        points=[(horizon, L["l0"]), (3, L["l1"]), (0, L["l2"])],
        cumulative=[(horizon, "a"), (horizon, "b"), (1, "a"), (5, "b"), (0, "a"), (horizon - 3, "a")],
        instant=[(horizon, "a"), (2, "a")],
        columns=cols,
    )


@pytest.mark.parametrize(
    "arrays,horizon",
    [(_chain(60, 3, 0), 40), (_chain(45, 2, 1), 17), (_chain(30, 1, 2), 12), (_line(MAX_LAYERS + 30), 80)],
    ids=["phase3", "phase2", "aperiodic", "no-cycle"],
)
def test_forward_equals_each_query_alone(arrays, horizon):
    a = arrays
    batch = _batch(a, horizon)
    got = forward(a, batch)
    ds = _naive_distributions(a, horizon)
    want_points = [ds[k][phi].sum() for k, phi in batch.points]
    want_cum = [sum(ds[t] @ a.step_rewards[r] for t in range(k)) for k, r in batch.cumulative]
    want_inst = [ds[k] @ a.state_rewards[r] for k, r in batch.instant]
    want_cols = [_naive_until(a, c.left, c.right, c.lo, c.hi) for c in batch.columns]
    for name, want in (
        ("points", want_points),
        ("cumulative", want_cum),
        ("instant", want_inst),
        ("columns", want_cols),
    ):
        np.testing.assert_allclose(got[name], want, rtol=REL, atol=0, err_msg=name)
    assert got["columns"][7] == 0.0  # a target never met
    assert any(0 < x < 1 for x in got["columns"])  # the columns are not trivial


def test_no_cycle_falls_back_to_the_whole_matrix():
    assert layers(_line(MAX_LAYERS + 30), 80) is None
    lay = layers(_chain(60, 3, 0), 40)
    assert lay is not None and len(lay.sets) < 10 and len(lay.order) == 41


def test_layers_are_shared_by_one_sparsity_pattern():
    """Two models with the same pattern and other probabilities: one pattern, each model's
    own probabilities in its steps."""
    a = _chain(60, 3, 0)
    m2 = a.matrix.copy()
    m2.data = m2.data * 0.5
    b = ModelArrays(m2, a.initial, a.labels, a.step_rewards, a.state_rewards, m2.T.tocsr())
    la, lb = layers(a, 20), layers(b, 20)
    assert la is not None and lb is not None
    assert la.sets[1] is lb.sets[1]  # the cached pattern
    for sa, sb in zip(la.steps, lb.steps):
        np.testing.assert_array_equal(sb.data, sa.data * 0.5)


def test_public_scipy_path_gives_the_same_values(monkeypatch):
    """Without scipy's private kernels (another scipy layout) the public operators run:
    the same products, the same values."""
    import generator.engines.batched.layers as lay_mod  # noqa: PLC0415 - the module to patch

    a = _chain(60, 3, 0)
    batch = _batch(a, 40)
    fast = forward(a, batch)
    monkeypatch.setattr(lay_mod, "_csr_matvecs", None)
    monkeypatch.setattr(lay_mod, "_csr_tocsc", None)
    monkeypatch.setattr(lay_mod, "_PATTERNS", [])
    slow = forward(a, batch)
    for k in fast:
        np.testing.assert_array_equal(fast[k], slow[k], err_msg=k)


def test_two_patterns_of_one_size_are_kept_apart():
    """Two models with equal sizes (states, entries, initial state, horizon) and different
    graphs: each gets its own layers, and reusing one while the other is cached works (the
    sensitivity sweep's 20-round points once failed here: cache entries were compared as
    arrays)."""
    a = _chain(60, 3, 0)
    coo = a.matrix.tocoo()
    m2 = sp.csr_matrix((coo.data, (coo.row, (coo.col + 3) % 60)), shape=a.matrix.shape)  # same phases
    b = ModelArrays(m2, a.initial, a.labels, a.step_rewards, a.state_rewards, m2.T.tocsr())
    assert m2.nnz == a.matrix.nnz and (m2 != a.matrix).nnz > 0
    lb, la, la2 = layers(b, 20), layers(a, 20), layers(a, 20)
    assert la is not None and lb is not None and la2 is not None
    assert la2.sets[1] is la.sets[1] and not np.array_equal(la.sets[2], lb.sets[2])
