"""Evaluate a planned property tree (see plan.py) on a built Storm model, state by state.

Leaves are Storm queries and state formulas, checked on *all* states; the rest follows
PRISM's semantics: arithmetic, comparisons and Boolean operators state-wise, ``filter(op, φ,
states)`` over the states satisfying ``states`` (default: all), and the result of the whole
property is its value in the initial state (with several initial states: all of them for a
Boolean property; a number only when they agree). ``first``, ``argmin``, ``argmax`` and
``print`` use PRISM's state order (variables in declaration order, lexicographic).
CTL ``E``/``A`` are graph algorithms on the model's transition relation (ctl.py).
"""

from __future__ import annotations

__all__ = ["EvaluationError", "Evaluator", "Values"]

import math
from dataclasses import replace
from collections.abc import Mapping
from fractions import Fraction
from typing import Any, Callable

from generator.engines.storm import cosafe, ctl, ctmc, qualitative
from generator.props.prism_lang import (
    Binary,
    Filter,
    Func,
    Ident,
    Ite,
    Label,
    Lit,
    Node,
    PathQuant,
    Query,
    Unary,
    parse_property,
    strip_parens,
    to_text,
)
from generator.props.results import apply_binary, apply_function

Values = list  # one value per state (bool, float or Fraction)


class EvaluationError(Exception):
    """A property PRISM would reject on this model (e.g. filter(state) on several states)."""


class Evaluator:
    def __init__(
        self,
        *,
        stormpy: Any,
        built: Any,
        leaves: Mapping[str, Any],
        env: Any,
        exact: bool,
        constants: Mapping[str, object],
        valuations: list[dict[str, object]] | None,
        variable_order: list[str],
    ) -> None:
        self.stormpy = stormpy
        self.built = built
        self.leaves = leaves  # Storm text -> parsed Storm property
        self.env = env
        self.exact = exact
        self.constants = constants
        self.valuations = valuations
        self.variable_order = variable_order
        self.n = int(built.nr_states)
        self._cache: dict[str, Values] = {}
        self._succ: list[list[int]] | None = None

    # -- leaves --------------------------------------------------------------------------------

    def storm(self, text: str) -> Values:
        if text in self._cache:
            return self._cache[text]
        prop = self.leaves[text]
        by_graph = qualitative.satisfying_states(self.stormpy, self.built, prop)  # a bound of 0 or 1
        if by_graph is not None:
            self._cache[text] = [bool(v) for v in by_graph[0]]
            return self._cache[text]
        if ctmc.is_instantaneous_reward(self.stormpy, self.built, prop):  # by uniformisation (ctmc.py)
            if self.exact:
                raise EvaluationError("UNSUPPORTED: R[I=t] on a CTMC in exact arithmetic (it needs exp(Qt))")
            try:
                vals = ctmc.instantaneous_vector(self.built, _as_query(text), self.constants)
            except ctmc.TransientError as exc:
                raise EvaluationError(f"UNSUPPORTED: R[I=t] on this CTMC: {exc}") from None
            self._cache[text] = vals
            return vals
        env = self.env
        res = (
            self.stormpy.model_checking(self.built, prop, environment=env)
            if env is not None
            else self.stormpy.model_checking(self.built, prop)
        )
        if res is None:
            raise EvaluationError(f"UNSUPPORTED: Storm has no procedure for {text} on a {self.built.model_type}")
        if res.is_qualitative():
            vals: Values = [bool(res[s]) for s in range(self.n)]
        elif self.exact:
            vals = [_exact(res.get_value(s)) for s in range(self.n)]
        else:
            vals = [float(res.get_value(s)) for s in range(self.n)]
        self._cache[text] = vals
        return vals

    def cosafe(self, q: Query, planned_atoms: tuple[Node, ...]) -> Values:
        """A co-safe LTL reward query in every state, by a DFA product (cosafe.py); the
        atoms come planned as state trees, in the order nnf numbers them."""
        if self.exact:
            raise EvaluationError("UNSUPPORTED: co-safe LTL rewards in exact arithmetic")
        atoms: dict[str, int] = {}
        try:
            formula = cosafe.nnf(q.path, atoms)
            order = sorted(atoms, key=atoms.get)
            vals = {a: [bool(v) for v in self.vector(t)] for a, t in zip(order, planned_atoms)}
            values = cosafe.reward_vector(self.stormpy, self.built, q, vals, atoms, formula, self.env)
        except cosafe.NotCoSafe as exc:
            raise EvaluationError(str(exc) if exc.rejected else f"UNSUPPORTED: {exc}") from None
        if q.bound is None:
            return values
        c = float(self.value(q.bound))
        rel = q.rel.removeprefix("min").removeprefix("max")
        return [apply_binary(rel, v, c) for v in values]

    def successors(self) -> list[list[int]]:
        if self._succ is None:
            m = self.built.transition_matrix
            nondet = bool(self.built.is_nondeterministic_model)
            succ: list[list[int]] = []
            for s in range(self.n):
                rows = range(m.get_row_group_start(s), m.get_row_group_end(s)) if nondet else [s]
                targets = {e.column for r in rows for e in m.get_row(r) if float(e.value) > 0}
                succ.append(sorted(targets))
            self._succ = succ
        return self._succ

    # -- evaluation ----------------------------------------------------------------------------

    def value(self, node: Node) -> Any:
        """A scalar, or a list with one value per state."""
        if isinstance(node, Lit):
            return node.value if isinstance(node.value, bool) or self.exact else float(node.value)
        if isinstance(node, Ident):
            if node.name in self.constants:
                v = self.constants[node.name]
                return v if isinstance(v, bool) or self.exact else float(v)  # type: ignore[arg-type]
            if self.valuations is None:
                raise EvaluationError(f"UNSUPPORTED: {node.name} (no state valuations)")
            return [self._number(val[node.name]) for val in self.valuations]
        if isinstance(node, (Query, Label)):
            return self.storm(to_text(node))
        if isinstance(node, Func) and node.name == "__storm__":
            return self.storm(to_text(node.args[0]))
        if isinstance(node, Func) and node.name == "__cosafe__":
            return self.cosafe(node.args[0], node.args[1:])  # type: ignore[arg-type]
        if isinstance(node, Unary):
            a = self.value(node.arg)
            if node.op == "()":
                return a
            return _map(lambda x: (not x) if node.op == "!" else -x, a)
        if isinstance(node, Binary):
            return _map2(lambda x, y: apply_binary(node.op, x, y), self.value(node.left), self.value(node.right))
        if isinstance(node, Ite):
            c, t, o = self.value(node.cond), self.value(node.then), self.value(node.other)
            return (
                [(_at(t, s) if _at(c, s) else _at(o, s)) for s in range(self.n)]
                if _any_list(c, t, o)
                else (t if c else o)
            )
        if isinstance(node, Func):
            args = [self.value(a) for a in node.args]
            if not _any_list(*args):
                return apply_function(node.name, args)
            return [apply_function(node.name, [_at(a, s) for a in args]) for s in range(self.n)]
        if isinstance(node, Filter):
            return self.filter(node)
        if isinstance(node, PathQuant):
            return ctl.check(self, node)
        raise EvaluationError(f"UNSUPPORTED: {to_text(node)}")

    def _number(self, v: object) -> object:
        if isinstance(v, bool) or isinstance(v, int):
            return v if isinstance(v, bool) or self.exact else float(v)
        return Fraction(str(v)) if self.exact else float(v)  # type: ignore[arg-type]

    def vector(self, node: Node) -> Values:
        v = self.value(node)
        return v if isinstance(v, list) else [v] * self.n

    def prism_order(self, states: list[int]) -> list[int]:
        if self.valuations is None:
            raise EvaluationError("UNSUPPORTED: PRISM's state order needs state valuations")
        key = lambda s: tuple(_sortable(self.valuations[s].get(v)) for v in self.variable_order)  # type: ignore[index]  # noqa: E731
        return sorted(states, key=key)

    def filter(self, f: Filter) -> Any:
        vals = self.vector(f.expr)
        sel = self.vector(f.states) if f.states is not None else [True] * self.n
        states = [s for s in range(self.n) if sel[s]]
        if not states:
            raise EvaluationError(f"filter {to_text(f.states) if f.states else 'true'} is satisfied by no state")
        picked = [vals[s] for s in states]
        boolean = all(isinstance(v, bool) for v in picked)
        op = f.op
        if op == "state":
            if len(states) != 1:
                raise EvaluationError(
                    f"filter should be satisfied in exactly 1 state (but "
                    f'"{to_text(f.states) if f.states else "true"}" is true in {len(states)} states)'
                )
            return picked[0]
        if op in ("forall", "exists"):
            if not boolean:
                raise EvaluationError(f"filter({op}, ...) needs a Boolean property")
            return all(picked) if op == "forall" else any(picked)
        if op == "count":
            if not boolean:
                raise EvaluationError("filter(count, ...) needs a Boolean property")
            c = sum(1 for v in picked if v)
            return c if self.exact else float(c)
        if op in ("print", "printall"):
            return vals
        if op == "first":
            return vals[self.prism_order(states)[0]]
        if boolean and op in ("min", "max", "sum", "avg", "argmin", "argmax"):
            raise EvaluationError(f"filter({op}, ...) needs a numerical property")
        if op == "min":
            return min(picked)
        if op == "max":
            return max(picked)
        if op == "sum":
            return sum(picked) if self.exact else math.fsum(picked)
        if op == "avg":
            return (sum(picked) / len(picked)) if self.exact else math.fsum(picked) / len(picked)
        if op in ("argmin", "argmax"):
            best = min(picked) if op == "argmin" else max(picked)
            chosen = {s for s in states if vals[s] == best}
            return [s in chosen for s in range(self.n)]
        raise EvaluationError(f"UNSUPPORTED: filter operator {op!r} (its result is not a single value)")

    def result(self, node: Node) -> Any:
        """The property's value: in the initial state(s) when the tree gives a vector."""
        v = self.value(node)
        if not isinstance(v, list):
            return v
        inits = [int(s) for s in self.built.initial_states]
        values = [v[s] for s in inits]
        if all(isinstance(x, bool) for x in values):
            return all(values)
        if len(set(values)) == 1:
            return values[0]
        raise EvaluationError(
            f"UNSUPPORTED: {len(inits)} initial states with different values "
            f"(PRISM reports a range); wrap the property in filter(...) to say which value is wanted"
        )


def _as_query(text: str) -> str:
    """``R{..}>=c [ I=t ]`` as its ``=?`` form (the leaf's numbers; a bound is compared above it)."""
    node = strip_parens(parse_property(text))
    if isinstance(node, Query) and node.bound is not None:
        return to_text(replace(node, rel="=?", bound=None))
    return text


def _exact(v: Any) -> object:
    if isinstance(v, float):
        return v
    return Fraction(str(v))


def _sortable(v: object) -> object:
    return int(v) if isinstance(v, bool) else v


def _at(v: Any, s: int) -> Any:
    return v[s] if isinstance(v, list) else v


def _any_list(*vs: Any) -> bool:
    return any(isinstance(v, list) for v in vs)


def _map(fn: Callable[[Any], Any], a: Any) -> Any:
    return [fn(x) for x in a] if isinstance(a, list) else fn(a)


def _map2(fn: Callable[[Any, Any], Any], a: Any, b: Any) -> Any:
    if isinstance(a, list) or isinstance(b, list):
        n = len(a) if isinstance(a, list) else len(b)
        return [fn(_at(a, s), _at(b, s)) for s in range(n)]
    return fn(a, b)
