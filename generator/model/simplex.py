"""A belief quantised on the simplex: the diagnostic behind issue 16's estimator limit.

The finite estimator of the models (belief.py) keeps one number, the estimate m, and
resets the belief to a canonical shape every round. The natural way to keep the *whole*
belief finite is a grid on the simplex: the beliefs whose seven probabilities are
multiples of 1/D. After each exact Bayes step the new belief b is split between the
vertices of the Freudenthal sub-simplex that contains it, with its barycentric weights
(Lovejoy 1991, "Computationally feasible bounds for partially observed Markov decision
processes"), so the expected belief is b itself (mean-preserving, like the estimator's
split of the mean; no information but the grid's is lost). As D grows the chain converges
to the exact filter; the question this module answers is at what size.

Coordinates: y_i = D * (b_i + ... + b_7), i = 1..7 (y_1 = D). With v = floor(y) and the
fractional parts d = y - v sorted in decreasing order (permutation p), the vertices are
v, v + e_p(1), v + e_p(1) + e_p(2), ..., with weights 1 - d_p(1), d_p(1) - d_p(2), ...,
d_p(k) - d_p(k+1), ... Adding unit vectors in this order keeps every vertex non-increasing,
so each is a belief of the grid (b_i = (y_i - y_i+1) / D).

:func:`reachable` is the set of grid beliefs any strategy can reach (every scenario of every
task applied, breadth first, for up to `rounds` rounds); simulate.py's belief mode
"simplex" samples the split.
"""

from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np

from generator.model.belief import bayes_update

ZERO_WEIGHT = 1e-12  # a barycentric weight below this is a vertex the belief does not reach


def _cumulative(belief: np.ndarray, denominator: int) -> np.ndarray:
    """y = D * tail sums of the belief (n, 7), y[:, 0] = D."""
    tail = np.cumsum(belief[:, ::-1], axis=1)[:, ::-1]
    return tail * denominator


def vertices(belief: np.ndarray, denominator: int) -> tuple[np.ndarray, np.ndarray]:
    """The Freudenthal split of a batch of beliefs (n, 7): integer counts (n, 7, 7) of the
    seven candidate vertices (counts c, belief c / D) and their weights (n, 7), which sum
    to 1 and average the vertices to the belief exactly (up to floating point). A vertex of
    weight 0 (a tie among the fractional parts) need not be a belief; every vertex of
    positive weight is one."""
    b = np.atleast_2d(np.asarray(belief, dtype=float))
    n, k = b.shape
    y = _cumulative(b, denominator)
    y[:, 0] = denominator  # exact: the tail sum of all of b
    y[:, 1:] = np.minimum(y[:, 1:], denominator)  # a belief summing to 1 + 1 ulp
    v = np.floor(y + 1e-12)
    d = np.clip(y - v, 0.0, 1.0)
    d[:, 0] = 0.0
    key = d.copy()
    key[:, 0] = -1.0  # y_1 = D is never stepped: last
    order = np.argsort(-key, axis=1, kind="stable")  # p(1), p(2), ...: decreasing d
    ds = np.take_along_axis(d, order, axis=1)  # sorted, ds[:, -1] == d_1 == 0
    weights = np.empty((n, k))
    weights[:, 0] = 1.0 - ds[:, 0]
    weights[:, 1:] = ds[:, :-1] - ds[:, 1:]
    steps = np.zeros((n, k, k))
    rows = np.arange(n)
    for j in range(1, k):  # vertex j = vertex j-1 + e_p(j)
        steps[:, j] = steps[:, j - 1]
        steps[rows, j, order[:, j - 1]] += 1.0
    ys = v[:, None, :] + steps  # (n, vertex, coordinate)
    counts = ys - np.concatenate([ys[:, :, 1:], np.zeros((n, k, 1))], axis=2)
    return np.rint(counts).astype(np.int64), weights


def split(belief: np.ndarray, denominator: int) -> dict[tuple[int, ...], float]:
    """The split of one belief: {grid belief as counts: weight} (weights > ZERO_WEIGHT)."""
    counts, weights = vertices(np.asarray(belief, dtype=float)[None, :], denominator)
    out: dict[tuple[int, ...], float] = {}
    for c, w in zip(counts[0], weights[0]):
        if w > ZERO_WEIGHT:
            key = tuple(int(x) for x in c)
            out[key] = out.get(key, 0.0) + float(w)
    return out


def sample(rng: np.random.Generator, belief: np.ndarray, denominator: int) -> np.ndarray:
    """One grid belief per row, drawn with the split's weights: E[result] = belief."""
    counts, weights = vertices(belief, denominator)
    cum = np.cumsum(weights, axis=1)
    cum /= cum[:, -1:]  # ends at 1 exactly: u < 1 never lands past the last weight
    u = rng.random(len(cum))[:, None]
    pick = np.minimum((u >= cum).sum(axis=1), cum.shape[1] - 1)
    return counts[np.arange(len(pick)), pick] / denominator


def _encode(counts: np.ndarray, denominator: int) -> np.ndarray:
    """Grid beliefs (n, 7) as one integer each (base D + 1)."""
    return counts.astype(np.int64) @ (denominator + 1) ** np.arange(counts.shape[1], dtype=np.int64)


def _decode(codes: np.ndarray, denominator: int, k: int = 7) -> np.ndarray:
    base = denominator + 1
    return np.stack([(codes // base**i) % base for i in range(k)], axis=1)


def reachable(
    initial: Iterable[float], denominator: int, updates: Mapping[str, tuple[np.ndarray, str, np.ndarray]], rounds: int
) -> int:
    """How many grid beliefs any strategy can reach within `rounds` rounds: the split of the
    initial belief, then every update (name -> (P(check | h), kind, trust matrix)) applied
    to every belief reached so far, each result split again (breadth first)."""
    first = np.array(list(split(np.asarray(list(initial), dtype=float), denominator)))
    seen = np.unique(_encode(first, denominator))
    frontier = seen
    for _ in range(rounds):
        if not len(frontier):
            break
        b = _decode(frontier, denominator) / denominator
        found = []
        for check_true, kind, matrix in updates.values():
            counts, weights = vertices(bayes_update(b, check_true, kind, matrix), denominator)
            found.append(_encode(counts[weights > ZERO_WEIGHT], denominator))
        frontier = np.setdiff1d(np.concatenate(found), seen)  # unique, sorted
        seen = np.union1d(seen, frontier)
    return len(seen)
