"""Every query of a point from one computation on Storm's built DTMC (numpy/scipy).

A query is read by PRISM's grammar (:func:`generator.engines.compact_translate.fragment.read`,
the reader the compact translation uses) into a P or R operator with an integer step window.
All queries of a model are answered by one forward pass from the initial state:

* the forward distribution d_t (one vector for all of them) gives every ``I=k`` (d_k times
  the state rewards), every ``C<=k`` (the sum of d_t times the step rewards for t < k: one
  vector per reward structure, all rewards at once) and every ``F[k,k] phi`` (d_k · phi);
* step-bounded until ``phi1 U[lo,hi] phi2`` that needs its own absorbing set is one column of
  a matrix advanced with d: the mass that has not yet met phi2 and kept to phi1 (steps before
  lo: phi1 only), phi2's share absorbed at each step of the window;
* a nested operator inside a state formula (``P>=0.1 [ F<=30 trust<3 ]``) is a backward pass
  over all states (``hi`` products with the matrix), then compared with its bound.

Floating point throughout (no iteration to converge: every value is a finite sum of
products, as Storm's own step-bounded check). A threshold whose value lies within
THRESHOLD_GUARD of its bound, a probability bound of 0 or 1 (decided on the graph), an
unbounded path, and anything else outside this list raise :class:`NotBatched` with the
reason: the caller checks such a property with Storm's per-property engine.
"""

from __future__ import annotations

__all__ = [
    "COMPARE",
    "Job",
    "MissingLabel",
    "NotBatched",
    "UNIT_ROUNDOFF",
    "Value",
    "atoms",
    "check_shape",
    "evaluate",
    "parts",
    "rounding_bound",
]

import operator
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Mapping, Sequence

import numpy as np

from generator.engines.batched.arrays import ModelArrays
from generator.engines.batched.passes import MAX_SETS, Batch, Column, forward
from generator.engines.compact_translate.fragment import Fragment, is_bool, shape, steps, window
from generator.props.prism_ast import Binary, Label, Lit, Node, Query, Temporal, Unary
from generator.tolerances import THRESHOLD_GUARD

COMPARE: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge,
    ">": operator.gt,
    "<=": operator.le,
    "<": operator.lt,
}


class NotBatched(Exception):
    """The query is outside the batched fragment (the message says why)."""


class MissingLabel(NotBatched):
    """An atom of the query has no label in the built model (a build with every atom of the
    queries gives it one)."""


@dataclass(frozen=True)
class Job:
    """One top-level query: its operator as read, and the atoms' Storm label names."""

    name: str
    op: Query
    frag: Fragment
    labels: Mapping[str, str]  # atom or subformula text (as shown) -> Storm's label for it


def atoms(frag: Fragment, n: Node | None) -> list[str]:
    """The atom texts of a normalised formula (state formulas, nested paths included)."""
    if n is None or is_bool(n) or isinstance(n, Label):
        return []
    s = shape(n)
    if isinstance(n, Unary) and s == "not":
        return atoms(frag, n.arg)
    if isinstance(n, Binary) and s == "binop":
        return atoms(frag, n.left) + atoms(frag, n.right)
    if isinstance(n, Query):
        return atoms(frag, n.path)
    if isinstance(n, Temporal):
        return atoms(frag, n.left) + atoms(frag, n.right)
    return [frag.show(n)]


def parts(frag: Fragment, n: Node | None) -> list[str]:
    """The texts of the state subformulas made of atoms only (no label, literal or operator;
    atoms included): Storm names the label of such an expression by its text, and builds one
    for each such maximal subformula of a query, so :class:`_Reader` reads them from the
    model without a label per atom."""
    out: list[str] = []

    def walk(n: Node | None) -> bool:
        if n is None or is_bool(n) or isinstance(n, Label):
            return False
        s = shape(n)
        if isinstance(n, Query):
            walk(n.path)
            return False
        if isinstance(n, Temporal):
            walk(n.left)
            walk(n.right)
            return False
        if isinstance(n, Unary) and s == "not":
            pure = walk(n.arg)
        elif isinstance(n, Binary) and s == "binop":
            pure = walk(n.left) & walk(n.right)  # both sides walked
        else:
            pure = True
        if pure:
            out.append(frag.show(n))
        return pure

    walk(n)
    return out


def _bound(op: Query) -> float:
    assert isinstance(op.bound, Lit) and isinstance(op.bound.value, Fraction)
    return float(op.bound.value)


def _qualitative(op: Query) -> bool:
    return op.kind == "P" and isinstance(op.bound, Lit) and op.bound.value in (0, 1)


class _Reader:
    """State formulas as boolean vectors over the states; paths as entries of the batch."""

    def __init__(self, arrays: ModelArrays, job: Job):
        self.a = arrays
        self.job = job
        self.back = 0  # most backward steps of a nested pass
        self.nested_values: list[tuple[np.ndarray, float]] = []

    def close_to_bound(self, gamma: float) -> bool:
        """A nested value within THRESHOLD_GUARD or its rounding bound of its threshold."""
        return any(
            bool(np.any(np.abs(v - b) <= THRESHOLD_GUARD * max(1.0, abs(b)) + gamma * np.abs(v)))
            for v, b in self.nested_values
        )

    def state(self, n: Node) -> np.ndarray:
        a, s = self.a, shape(n)
        if is_bool(n):
            return np.full(a.states, is_bool(n, True))
        if isinstance(n, Label):
            if n.name == "init":
                v = np.zeros(a.states, dtype=bool)
                v[a.initial] = True
                return v
            if n.name not in a.labels:
                raise NotBatched(f'label "{n.name}" not in the built model')
            return a.labels[n.name]
        if s in ("not", "binop"):
            # a subformula of atoms only that Storm built a label for (the same expression)
            whole = self.job.labels.get(self.job.frag.show(n))
            if whole is not None and whole in a.labels:
                return a.labels[whole]
        if isinstance(n, Unary) and s == "not":
            return ~self.state(n.arg)
        if isinstance(n, Binary) and s == "binop":
            x, y = self.state(n.left), self.state(n.right)
            return {"&": lambda: x & y, "|": lambda: x | y, "=>": lambda: ~x | y, "<=>": lambda: x == y}[n.op]()
        if isinstance(n, Query):
            return self.nested(n)
        label = self.job.labels.get(self.job.frag.show(n))
        if label is None or label not in a.labels:
            raise MissingLabel(f"atom {self.job.frag.show(n)!r} has no label in the built model")
        return a.labels[label]

    def nested(self, op: Query) -> np.ndarray:
        """A nested P/R bound over all states, by a backward pass."""
        if op.bound is None or op.rel not in COMPARE:
            raise NotBatched("nested operator without a numeric bound")
        if _qualitative(op):
            raise NotBatched("nested bound of 0 or 1 (decided on the graph)")
        values = self.backward(op)
        b = _bound(op)
        if op.kind == "R" and not _nonnegative(self.a, op):
            raise NotBatched("nested bound on a reward with negative entries")
        self.nested_values.append((values, b))
        return COMPARE[op.rel](values, b)

    def backward(self, op: Query) -> np.ndarray:
        P, path = self.a.matrix, op.path
        assert isinstance(path, Temporal)
        self.back = max(self.back, steps(path) if path.op in ("C", "I") else window(path)[1] or 0)
        if op.kind == "R":
            name = self._reward(op)
            if path.op == "C":
                v = np.zeros(self.a.states)
                for _ in range(steps(path)):
                    v = self.a.step_rewards[name] + P @ v
                return v
            if path.op == "I":
                v = self._state_reward(name)
                for _ in range(steps(path)):
                    v = P @ v
                return v
            raise NotBatched(f"nested reward path {path.op}")
        left, right, lo, hi, complement = self._until(path)
        v = right.astype(float)
        go_on = (left & ~right).astype(float)
        for t in range(hi - 1, -1, -1):
            v = (right + go_on * (P @ v)) if t >= lo else left * (P @ v)
        return 1.0 - v if complement else v

    def _until(self, path: Temporal) -> tuple[np.ndarray, np.ndarray, int, int, bool]:
        """left, right, lo, hi of a bounded ``U`` (``G phi`` as the complement of ``F !phi``)."""
        if path.op not in ("U", "G"):
            raise NotBatched(f"path formula {path.op}")
        lo, hi = window(path)
        if hi is None:
            raise NotBatched("unbounded path formula")
        assert path.right is not None
        if path.op == "G":
            return np.ones(self.a.states, dtype=bool), ~self.state(path.right), lo, hi, True
        assert path.left is not None
        return self.state(path.left), self.state(path.right), lo, hi, False

    def _reward(self, op: Query) -> str:
        if not isinstance(op.reward, str) or op.reward not in self.a.step_rewards:
            raise NotBatched(f"reward structure {op.reward!r} not in the built model")
        return op.reward

    def _state_reward(self, name: str) -> np.ndarray:
        v = self.a.state_rewards.get(name)
        if v is None:
            raise NotBatched(f"reward {name!r} has no state rewards (I=k)")
        return v


@dataclass(frozen=True)
class _Ask:
    """How a job's value comes out of the batch: entry index, complement."""

    where: str
    index: int
    complement: bool = False


def check_shape(op: Query, nested: bool = False) -> None:
    """NotBatched unless the operator (and every operator nested in it) has a shape the pass
    answers: P of a step-bounded U/G, R of C<=k or I=k; ``=?`` or a numeric bound not 0 or 1."""
    if op.kind not in ("P", "R") or not (op.rel == "=?" or op.rel in COMPARE):
        raise NotBatched(f"{op.kind}{op.rel} operator")
    if nested and op.bound is None:
        raise NotBatched("nested operator without a numeric bound")
    if op.bound is not None and _qualitative(op):
        raise NotBatched("a probability bound of 0 or 1 (Storm decides it on the graph)")
    path = op.path
    assert isinstance(path, Temporal)
    if op.kind == "R" and path.op not in ("C", "I"):
        raise NotBatched(f"reward to a target (R[{path.op} ...]) is not step-bounded")
    if op.kind == "P":
        if path.op not in ("U", "G"):
            raise NotBatched(f"path formula {path.op}")
        if window(path)[1] is None:
            raise NotBatched("unbounded path formula (Storm solves it per property)")
        for sub in (path.left, path.right):
            for q in _operators(sub):
                check_shape(q, nested=True)


def _operators(n: Node | None) -> list[Query]:
    if isinstance(n, Query):
        return [n]
    if isinstance(n, Unary) and shape(n) == "not":
        return _operators(n.arg)
    if isinstance(n, Binary) and shape(n) == "binop":
        return _operators(n.left) + _operators(n.right)
    return []


def _plan(reader: _Reader, batch: Batch) -> _Ask:
    op = reader.job.op
    check_shape(op)
    path = op.path
    assert isinstance(path, Temporal)
    if op.kind == "R":
        name = reader._reward(op)
        if path.op == "C":
            batch.cumulative.append((steps(path), name))
            return _Ask("cumulative", len(batch.cumulative) - 1)
        if path.op == "I":
            reader._state_reward(name)
            batch.instant.append((steps(path), name))
            return _Ask("instant", len(batch.instant) - 1)
        raise NotBatched(f"reward to a target (R[{path.op} ...]) is not step-bounded")
    left, right, lo, hi, complement = reader._until(path)
    if lo == hi and left.all():
        batch.points.append((lo, right))
        return _Ask("points", len(batch.points) - 1, complement)
    batch.columns.append(Column(left, right, lo, hi))
    return _Ask("columns", len(batch.columns) - 1, complement)


UNIT_ROUNDOFF = 2.0**-53


def rounding_bound(a: ModelArrays, steps: int) -> float:
    """Relative error bound of every value of a pass of ``steps`` steps: all terms are
    nonnegative (probabilities, 0/1 masks, nonnegative rewards), so each result is a sum of
    products computed with at most m = steps * (c + 1) + n + steps + MAX_SETS + 4
    roundings on any term (c: most entries in a row or column, n: states; the pass sums a
    layer's mass over an epoch's steps, dots it with a mask or reward vector, adds up the
    layers of the epoch and then the epochs: at most steps + 1, n, MAX_SETS and 1 more),
    and |computed - exact| <= gamma_m * exact with gamma_m = m u / (1 - m u) (Higham,
    Accuracy and Stability of Numerical Algorithms, sec. 3.1; u = 2^-53)."""
    c = max(int(np.diff(a.matrix.indptr).max(initial=0)), int(np.diff(a.transposed.indptr).max(initial=0)))
    m = steps * (c + 1) + a.states + steps + MAX_SETS + 4
    return m * UNIT_ROUNDOFF / (1 - m * UNIT_ROUNDOFF)


@dataclass(frozen=True)
class Value:
    """A batched value: a float with rounding bounds (None: a reward with negative entries,
    where the bound does not apply), or a threshold's verdict."""

    value: float | bool
    lower: float | None = None
    upper: float | None = None


def _nonnegative(a: ModelArrays, op: Query) -> bool:
    if op.kind != "R":
        return True
    name = op.reward
    assert isinstance(name, str)
    v = a.step_rewards[name] if op.path.op == "C" else a.state_rewards[name]  # type: ignore[union-attr]
    return v is not None and bool((v >= 0).all())


def evaluate(a: ModelArrays, jobs: Sequence[Job]) -> dict[str, Value | NotBatched]:
    """Every job's value (a float with bounds, or a bool for a threshold), or the reason it
    is not batched."""
    batch = Batch()
    asks: dict[str, _Ask | NotBatched] = {}
    readers = []
    for job in jobs:
        reader = _Reader(a, job)
        readers.append(reader)
        try:
            asks[job.name] = _plan(reader, batch)
        except NotBatched as exc:
            asks[job.name] = exc
    values = forward(a, batch) if any(isinstance(x, _Ask) for x in asks.values()) else {}
    horizon = max(
        [k for k, _ in batch.points]
        + [k for k, _ in batch.instant]
        + [k for k, _ in batch.cumulative]
        + [c.hi for c in batch.columns]
        + [0]
    )
    gamma = rounding_bound(a, horizon + max(r.back for r in readers) if readers else horizon)
    out: dict[str, Value | NotBatched] = {}
    for job, reader in zip(jobs, readers):
        ask = asks[job.name]
        if isinstance(ask, NotBatched):
            out[job.name] = ask
            continue
        if reader.close_to_bound(gamma):
            out[job.name] = NotBatched("a nested operator's value lies at its bound in some state")
            continue
        x = float(values[ask.where][ask.index])
        lo, hi = x * (1 - gamma), x * (1 + gamma)
        v = 1.0 - x if ask.complement else x
        lo, hi = (1.0 - hi, 1.0 - lo) if ask.complement else (lo, hi)
        sound = _nonnegative(a, job.op)
        if job.op.bound is None:
            out[job.name] = Value(v, lo if sound else None, hi if sound else None)
            continue
        b = _bound(job.op)
        if not sound or abs(v - b) <= THRESHOLD_GUARD * max(1.0, abs(b)) or lo <= b <= hi:
            out[job.name] = NotBatched(
                f"the value {v:.12g} lies within {THRESHOLD_GUARD:g} of "
                f"the bound {b:g} or inside its rounding bounds (Storm decides it exactly)"
                if sound
                else "a bound on a reward with negative entries"
            )
        else:
            out[job.name] = Value(bool(COMPARE[job.op.rel](v, b)))
    return out
