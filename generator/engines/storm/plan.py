"""How one PRISM property is answered with Storm: directly, or by evaluating its tree.

A property Storm's parser takes as it is (after exact rewrites) is checked *directly*: one
Storm query, with Storm's sound bounds, exact fractions and POMDP methods. Anything else that
PRISM's language has and Storm's lacks is a *tree* (:mod:`generator.props.prism_lang`) whose
leaves are Storm queries or state formulas, evaluated on all states and combined here in
Python: ``filter(...)`` of every kind, in-query state filters ``{φ}{min}{max}``, arithmetic
and comparison over query results, ``=>``/``<=>`` around queries, CTL ``E``/``A``.

Exact rewrites (each is an identity of PRISM's semantics, tested against PRISM):
``P⋈p [ G φ ] ≡ P⋈̄(1-p) [ F ¬φ ]`` (also bounded, and W/R, see ``complement_path``) and, in
discrete time, ``F>=k φ ≡ X…X F φ`` (k times X; Storm has no lower step bounds).
"""

from __future__ import annotations

__all__ = ["BUILTIN_LABELS", "Prepared", "prepare"]

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from generator.engines.base import UNSUPPORTED
from generator.engines.base import undeclared_label as base_undeclared_label
from generator.engines.storm import cosafe
from generator.engines.storm.bounds import bound_problem
from generator.props.files import NamedProperty, expand_property_text
from generator.props.prism_ast import Bound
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
    PrismSyntaxError,
    Query,
    Temporal,
    Unary,
    complemented_query,
    is_temporal,
    parse_property,
    strip_parens,
    to_text,
)
from generator.props.results import evaluate_constant_expression

BUILTIN_LABELS = ("init", "deadlock")
MAX_UNFOLD = 200  # a lower step bound on U is unfolded into this many X at most


@dataclass(frozen=True)
class Prepared:
    prop: NamedProperty
    text: str  # the property with the file's declarations inlined
    direct: str | None = None  # one Storm query for the whole property
    tree: Node | None = None  # otherwise: evaluated over all states (see evaluate.py)
    leaves: tuple[str, ...] = ()  # the Storm texts the tree needs (built with the model)
    needs_valuations: bool = False  # the tree reads variables or state order
    error: str | None = None
    syntax_error: str | None = None  # PRISM's grammar rejects it: Storm's parser is tried as it is


def _has_query(n: Node) -> bool:
    n = strip_parens(n)
    if isinstance(n, (Query, PathQuant, Filter)):
        return True
    return any(_has_query(c) for c in _children(n))


def _children(n: Node) -> list[Node]:
    if isinstance(n, Unary):
        return [n.arg]
    if isinstance(n, Binary):
        return [n.left, n.right]
    if isinstance(n, Ite):
        return [n.cond, n.then, n.other]
    if isinstance(n, Func):
        return list(n.args)
    if isinstance(n, Temporal):
        return [c for c in (n.left, n.right) if c is not None]
    return []


class _Planner:
    def __init__(
        self,
        program: Any,
        model_type: str,
        constants: Mapping[str, object],
        reward_names: list[str],
        variables: set[str],
    ) -> None:
        self.program = program
        self.discrete = model_type in ("DTMC", "MDP", "POMDP")
        self.model_type = model_type
        self.constants = constants
        self.rewards = reward_names
        self.variables = variables
        self.leaves: list[str] = []
        self.valuations = False

    # -- rewriting ------------------------------------------------------------------------------

    def _int_bound(self, node: Node) -> int:
        value = evaluate_constant_expression(node, self.constants)
        if isinstance(value, bool) or int(value) != value:
            raise ValueError(f"step bound {to_text(node)} is not an integer")
        return int(value)

    def _is_zero(self, node: Node) -> bool:
        try:
            return evaluate_constant_expression(node, self.constants) == 0
        except (KeyError, ValueError, ZeroDivisionError):
            return False

    def rewrite_path(self, p: Node) -> Node:
        """Storm-native path formulas for discrete lower bounds (F>=k ≡ X^k F)."""
        p0 = strip_parens(p)
        if isinstance(p0, Temporal) and p0.bound is not None and p0.bound.upper is None and p0.bound.lower is not None:
            if not self.discrete:
                raise _Unsupported("lower time bounds without an upper bound on a continuous-time model")
            if p0.op == "U":
                return self._lower_until(p0)
            if p0.op not in ("F", "G"):
                raise _Unsupported(f"lower step bound on {p0.op}")
            k = self._int_bound(p0.bound.lower) + (1 if p0.bound.lower_strict else 0)
            inner: Node = Temporal(p0.op, None, p0.right, None)
            for _ in range(k):
                inner = Temporal("X", None, Unary("()", inner), None)
            return inner
        if (
            isinstance(p0, Temporal)
            and p0.op == "U"
            and p0.bound is not None
            and p0.bound.lower is not None
            and not p0.bound.equal
            and self.discrete
        ):
            return self._lower_until(p0)
        return p

    def _lower_until(self, p0: Temporal) -> Node:
        """``a U[l,u] b ≡ a & X (a U[l-1,u-1] b)`` in discrete time, down to ``a U<=u-l b``
        (``a U b`` without an upper bound)."""
        assert p0.bound is not None and p0.bound.lower is not None and p0.left is not None
        k = self._int_bound(p0.bound.lower) + (1 if p0.bound.lower_strict else 0)
        if k > MAX_UNFOLD:
            raise _Unsupported(f"a lower step bound of {k} on U (unfolded as X...X up to {MAX_UNFOLD})")
        bound = None
        if p0.bound.upper is not None:
            u = self._int_bound(p0.bound.upper) - (1 if p0.bound.upper_strict else 0)
            bound = Bound(upper=Lit(u - k, str(u - k)))
        inner: Node = Temporal("U", p0.left, p0.right, bound)
        for _ in range(k):
            inner = Binary("&", Unary("()", p0.left), Temporal("X", None, Unary("()", inner), None))
        return inner

    def rewrite_reward(self, q: Query) -> Query:
        if q.kind == "R" and q.reward is None and len(self.rewards) > 1:
            return replace(q, reward=self.rewards[0])  # PRISM: the first reward structure
        if q.kind == "R" and q.reward is not None and not isinstance(q.reward, str):
            k = self._int_bound(q.reward)  # PRISM's R{k}: the k-th reward structure (1-based)
            if not 1 <= k <= len(self.rewards):
                raise ValueError(f"reward structure index {k} (the model has {len(self.rewards)})")
            return replace(q, reward=self.rewards[k - 1])
        return q

    # -- classification -------------------------------------------------------------------------

    def native_state(self, n: Node) -> bool:
        """A state formula or expression Storm's property parser takes."""
        n = strip_parens(n)
        if isinstance(n, (Lit, Ident, Label)):
            return True
        if isinstance(n, Unary):
            return self.native_state(n.arg)
        if isinstance(n, Binary):
            if n.op in ("=>", "<=>") and _has_query(n):
                return False
            return self.native_state(n.left) and self.native_state(n.right)
        if isinstance(n, (Ite, Func)):
            return not _has_query(n)
        if isinstance(n, Query):
            return n.bound is not None and self.native_query(n)
        return False

    def native_path(self, p: Node) -> bool:
        p = strip_parens(p)
        if isinstance(p, Temporal):
            if p.op in ("W", "R") or (p.op == "G" and p.bound is not None):
                return False
            if p.bound is not None and p.bound.upper is None and not p.bound.equal:
                return False
            return all(self.native_path(c) for c in _children(p))
        if isinstance(p, Unary):
            return self.native_path(p.arg)
        if isinstance(p, Binary) and p.op in ("&", "|"):
            return self.native_path(p.left) and self.native_path(p.right)
        return self.native_state(p)

    def native_query(self, q: Query) -> bool:
        return q.state_filter is None and (q.kind == "S" and self.native_state(q.path) or self.native_path(q.path))

    # -- planning -------------------------------------------------------------------------------

    def query(self, q: Query) -> Node:
        """A query node as a tree whose Query leaves are all Storm-native."""
        q = self.rewrite_reward(q)
        if q.state_filter is not None:
            sf = q.state_filter
            inner = self.query(replace(q, state_filter=None))
            if q.bound is not None:
                op = "forall"
            else:
                op = (
                    "range"
                    if sf.want_min and sf.want_max
                    else "min"
                    if sf.want_min
                    else "max"
                    if sf.want_max
                    else "state"
                )
            return Filter(op, inner, self.state(sf.expr))
        zero = strip_parens(q.path)
        if (
            q.kind == "R"
            and q.bound is None
            and q.state_filter is None
            and isinstance(zero, Temporal)
            and zero.op == "C"
            and zero.bound is not None
            and zero.bound.upper is not None
            and not zero.bound.upper_strict
            and self._is_zero(zero.bound.upper)
        ):
            return Lit(0, "0")  # R[C<=0] is 0 (PRISM); Storm rejects the bound 0 on CTMCs
        if cosafe.is_cosafe_reward(q):  # R=? [ LTL ]: a DFA product (cosafe.py)
            atoms: dict[str, int] = {}
            try:
                cosafe.check_cosafe(cosafe.nnf(q.path, atoms), to_text(q.path))
            except cosafe.NotCoSafe as exc:
                raise (_Rejected(str(exc)) if exc.rejected else _Unsupported(str(exc))) from None
            planned = tuple(self.state(parse_property(a)) for a in sorted(atoms, key=atoms.get))
            opt = "min" if self.model_type in ("MDP", "POMDP", "MA") else ""
            reward = f'{{"{q.reward}"}}' if isinstance(q.reward, str) else ""
            self.leaves.append(f"R{reward}{opt}=? [ F true ]")  # so that the build has the reward structure
            return Func("__cosafe__", (q, *planned))
        if q.kind == "P" and not self.native_path(q.path):
            comp = complemented_query(q)
            if comp is not None:
                comp = replace(comp, path=self.rewrite_path(comp.path))
                if self.native_path(comp.path):
                    if comp.bound is not None:
                        return self.leaf_query(comp)
                    return Binary("-", Lit(1, "1"), self.leaf_query(comp))
            path = self.rewrite_path(q.path)
            if self.native_path(path):
                return self.leaf_query(replace(q, path=path))
            raise _Unsupported(f"path formula {to_text(q.path)} (no exact translation to Storm's language)")
        if not self.native_query(q):
            raise _Unsupported(f"{to_text(q)} (no exact translation to Storm's language)")
        return self.leaf_query(q)

    def leaf_query(self, q: Query) -> Node:
        self.leaves.append(to_text(q))
        return q

    def state(self, n: Node) -> Node:
        """A state-level tree: Storm leaves for queries, labels and Boolean state formulas."""
        n0 = strip_parens(n)
        if isinstance(n0, Query):
            return self.query(n0)
        if isinstance(n0, Filter):
            if n0.op in ("first", "argmin", "argmax", "print", "printall"):
                self.valuations = True
            return Filter(n0.op, self.state(n0.expr), self.state(n0.states) if n0.states is not None else None)
        if isinstance(n0, PathQuant):
            return PathQuant(n0.kind, self.ctl_path(n0.path))
        if isinstance(n0, Label):
            self.leaves.append(to_text(n0))
            return n0
        if isinstance(n0, Ident) and n0.name in self.variables:
            self.valuations = True
            return n0
        if isinstance(n0, Ident) and n0.name not in self.constants:  # a formula of the model: Storm knows it
            self.leaves.append(n0.name)
            return Func("__storm__", (n0,))
        if isinstance(n0, (Lit, Ident)):
            return n0
        if (
            not _has_query(n0)
            and isinstance(n0, Binary)
            and n0.op in ("&", "|", "=>", "<=>", "=", "!=", "<", "<=", ">", ">=")
        ):
            self.leaves.append(to_text(n0))  # Boolean state formula: Storm evaluates it
            return Func("__storm__", (n0,))
        if isinstance(n0, Unary):
            return Unary(n0.op, self.state(n0.arg))
        if isinstance(n0, Binary):
            return Binary(n0.op, self.state(n0.left), self.state(n0.right))
        if isinstance(n0, Ite):
            return Ite(self.state(n0.cond), self.state(n0.then), self.state(n0.other))
        if isinstance(n0, Func):
            if n0.name == "multi":
                raise _Unsupported("multi(...) inside a larger expression")
            return Func(n0.name, tuple(self.state(a) for a in n0.args))
        raise _Unsupported(f"{to_text(n0)}")

    def ctl_path(self, p: Node) -> Node:
        p0 = strip_parens(p)
        if not isinstance(p0, Temporal) or any(is_temporal(c) for c in _children(p0)):
            raise _Unsupported(f"CTL path formula {to_text(p)} (only X, F, G, U, W, R over state formulas)")
        if p0.bound is not None:  # as PRISM: "Model checking of bounded CTL operators is not supported"
            raise _Unsupported(f"bounded CTL operators ({to_text(p)}), as in PRISM")
        return Temporal(
            p0.op,
            self.state(p0.left) if p0.left is not None else None,
            self.state(p0.right) if p0.right is not None else None,
            None,
        )


class _Unsupported(Exception):
    pass


class _Rejected(Exception):
    """A property PRISM rejects (its error, not 'unsupported')."""


def undeclared_label(prop: NamedProperty, name: str, known: str) -> str:
    """PRISM's words for a label the model lacks (base.undeclared_label), and what it has."""
    return f'{base_undeclared_label(prop, name)}; the model has {known}, plus "init" and "deadlock"'


def _reference_problem(node: Node, program: Any, prop: NamedProperty) -> str | None:
    """Unknown reward structure or label (cheap, before building)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, Query):
            if n.kind == "R":
                if not list(program.reward_models):
                    return "R operator, but the model has no reward structure"
                if isinstance(n.reward, str) and not program.has_reward_model(n.reward):
                    known = ", ".join(f'"{r.name}"' for r in program.reward_models) or "none"
                    return f'unknown reward structure "{n.reward}" (the model has {known})'
            stack += (
                [n.path]
                + ([n.bound] if n.bound is not None else [])
                + ([n.state_filter.expr] if n.state_filter is not None else [])
            )
        elif isinstance(n, Label):
            if n.name not in BUILTIN_LABELS and not program.has_label(n.name):
                known = ", ".join(f'"{lab.name}"' for lab in program.labels) or "none"
                return undeclared_label(prop, n.name, known)
        elif isinstance(n, Filter):
            stack += [n.expr] + ([n.states] if n.states is not None else [])
        elif isinstance(n, PathQuant):
            stack.append(n.path)
        else:
            stack += _children(n)
    return None


def _zero_cumulative(q: Query) -> bool:
    p = strip_parens(q.path)
    return (
        q.kind == "R"
        and isinstance(p, Temporal)
        and p.op == "C"
        and p.bound is not None
        and isinstance(strip_parens(p.bound.upper), Lit)
        and strip_parens(p.bound.upper).value == 0
    )


def _map_tree(n: Node, fn: Any) -> Node:
    """Apply ``fn`` bottom-up to every node (queries, filters and path quantifiers included)."""
    if isinstance(n, Unary):
        n = Unary(n.op, _map_tree(n.arg, fn))
    elif isinstance(n, Binary):
        n = Binary(n.op, _map_tree(n.left, fn), _map_tree(n.right, fn))
    elif isinstance(n, Ite):
        n = Ite(_map_tree(n.cond, fn), _map_tree(n.then, fn), _map_tree(n.other, fn))
    elif isinstance(n, Func):
        if n.name == "multi":  # its bounds are achievability constraints: left as written
            return n
        n = Func(n.name, tuple(_map_tree(a, fn) for a in n.args))
    elif isinstance(n, Temporal):
        n = Temporal(
            n.op,
            _map_tree(n.left, fn) if n.left is not None else None,
            _map_tree(n.right, fn) if n.right is not None else None,
            n.bound,
        )
    elif isinstance(n, Query):
        sf = n.state_filter
        n = replace(
            n,
            path=_map_tree(n.path, fn),
            state_filter=replace(sf, expr=_map_tree(sf.expr, fn)) if sf is not None else None,
        )
    elif isinstance(n, Filter):
        n = Filter(n.op, _map_tree(n.expr, fn), _map_tree(n.states, fn) if n.states is not None else None)
    elif isinstance(n, PathQuant):
        n = PathQuant(n.kind, _map_tree(n.path, fn))
    return fn(n)


def _prism_direction(n: Node) -> Node:
    """PRISM: on a nondeterministic model ``P>=p`` holds for all schedulers, so it is
    ``Pmin>=p`` (``P<=p``: ``Pmax<=p``); Storm would pick a direction of its own."""
    if isinstance(n, Query) and n.bound is not None and n.rel in ("<", "<=", ">", ">="):
        return replace(n, rel=("min" if n.rel.startswith(">") else "max") + n.rel)
    return n


def prepare(
    prop: NamedProperty,
    program: Any,
    constants: Mapping[str, object],
    *,
    model_type: str,
    model_constants: Mapping[str, object],
    variables: set[str],
) -> Prepared:
    """Plan one property (never raises: problems are the property's ``error``)."""
    missing = [d.name for d in prop.undefined_constants() if d.name not in constants]
    if missing:
        return Prepared(
            prop,
            prop.text,
            error=f"undefined property constant {', '.join(missing)}: give it with --const {missing[0]}=<value>",
        )
    text = expand_property_text(prop, constants=constants)
    try:
        tree = parse_property(text)
    except PrismSyntaxError as exc:  # Storm's grammar is more lenient in places (LTL inside parentheses)
        return Prepared(prop, text, direct=text, syntax_error=f"parse error at column {exc.column + 1}: {exc}")
    problem = _reference_problem(tree, program, prop) or bound_problem(
        tree, {**model_constants, **constants}, discrete=model_type in ("DTMC", "MDP", "POMDP")
    )
    if problem:
        return Prepared(prop, text, error=problem)
    if model_type in ("MDP", "POMDP", "MA"):
        directed = _map_tree(tree, _prism_direction)
        if directed != tree:
            tree, text = directed, to_text(directed)
    rewards = [r.name for r in program.reward_models]
    planner = _Planner(program, model_type, {**model_constants, **constants}, rewards, variables)
    top = strip_parens(tree)
    try:
        if isinstance(top, Func) and top.name == "multi":
            return Prepared(prop, text, direct=text)
        if (
            isinstance(top, Query)
            and not cosafe.is_cosafe_reward(top)
            and not _zero_cumulative(top)
            and planner.native_query(planner.rewrite_reward(top))
        ):
            rewritten = planner.rewrite_reward(top)
            return Prepared(prop, text, direct=text if rewritten is top else to_text(rewritten))
        planned = planner.state(top)
    except _Unsupported as exc:
        return Prepared(prop, text, error=f"{UNSUPPORTED}{exc}")
    except _Rejected as exc:
        return Prepared(prop, text, error=str(exc))
    except (ValueError, KeyError, ZeroDivisionError) as exc:
        return Prepared(prop, text, error=f"{UNSUPPORTED}{exc}")
    if isinstance(planned, Query):  # a rewritten query that is one Storm query again
        return Prepared(prop, text, direct=to_text(planned))
    return Prepared(
        prop, text, tree=planned, leaves=tuple(dict.fromkeys(planner.leaves)), needs_valuations=planner.valuations
    )
