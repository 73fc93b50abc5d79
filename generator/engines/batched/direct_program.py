"""What direct.py reads of a Storm program: its variables, its expressions evaluated with
numpy, and the reward items of the model text.

Storm's expression trees (formulas and constants already substituted) are evaluated on
arrays of variable values with numpy broadcasting; each expression is tabulated once on the
grid of the variables it reads (TABLE_LIMIT) and then looked up per state. Reward items are
not exposed by stormpy's program object, so they are read from the model text and parsed
by Storm's own expression parser with the program's variables, constants and formulas.
Whatever is not read here raises NotBuilt, and Storm builds the model instead.
"""

from __future__ import annotations

__all__ = [
    "Evaluator",
    "NotBuilt",
    "SHARED_TABLES",
    "TABLE_LIMIT",
    "Var",
    "grid_of",
    "literal",
    "names_of",
    "program_variables",
    "reward_items",
]

import math
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

TABLE_LIMIT = 1 << 20
"""Largest grid an expression is tabulated on; larger ones are evaluated state by state."""


class NotBuilt(Exception):
    """The program is outside what this builder reads (the message says why): Storm builds it."""


@dataclass(frozen=True)
class Var:
    name: str
    lo: int
    hi: int
    init: int
    boolean: bool

    @property
    def size(self) -> int:
        return self.hi - self.lo + 1


# --- expressions ----------------------------------------------------------------------------


def _ops(stormpy: Any) -> dict[Any, Callable[..., Any]]:
    o = stormpy.expressions.OperatorType

    def divide(a: Any, b: Any) -> Any:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.true_divide(a, b)

    def modulo(a: Any, b: Any) -> Any:
        if np.any(np.asarray(a) < 0) or np.any(np.asarray(b) <= 0):
            raise NotBuilt("mod of a negative number or by a nonpositive one")
        return np.mod(a, b)

    def power(a: Any, b: Any) -> Any:
        return np.power(np.asarray(a, dtype=float), b)

    return {
        o.AND: np.logical_and,
        o.OR: np.logical_or,
        o.XOR: np.logical_xor,
        o.IMPLIES: lambda a, b: np.logical_or(np.logical_not(a), b),
        o.IFF: lambda a, b: np.asarray(a) == np.asarray(b),
        o.NOT: np.logical_not,
        o.PLUS: np.add,
        o.TIMES: np.multiply,
        o.DIVIDE: divide,
        o.MIN: np.minimum,
        o.MAX: np.maximum,
        o.POWER: power,
        o.MODULO: modulo,
        o.FLOOR: lambda a: np.floor(a).astype(np.int64),
        o.CEIL: lambda a: np.ceil(a).astype(np.int64),
        o.EQUAL: np.equal,
        o.NOT_EQUAL: np.not_equal,
        o.LESS: np.less,
        o.LESS_OR_EQUAL: np.less_equal,
        o.GREATER: np.greater,
        o.GREATER_OR_EQUAL: np.greater_equal,
    }


SHARED_TABLES = 4096
"""Expression tables kept per process: a sweep's points share most of their expressions
(the fatigue curves, the trust matrices, the estimator), so a later point's build only
tabulates what its constants change."""

_SHARED: dict[tuple[str, tuple[Var, ...]], np.ndarray] = {}


class Evaluator:
    """Storm expressions evaluated on arrays of variable values (numpy broadcasting)."""

    def __init__(self, stormpy: Any, variables: Mapping[str, Var]) -> None:
        self.vars = variables
        self.ops = _ops(stormpy)
        self.o = stormpy.expressions.OperatorType
        self._tables: dict[str, tuple[tuple[Var, ...], np.ndarray | None, Any]] = {}  # per build

    def tree(self, e: Any, env: Mapping[str, np.ndarray]) -> Any:
        if e.is_function_application:
            op = e.operator
            args = [self.tree(e.get_operand(i), env) for i in range(e.arity)]
            if op == self.o.ITE:
                return np.where(args[0], args[1], args[2])
            if op == self.o.MINUS:
                return np.negative(args[0]) if len(args) == 1 else np.subtract(args[0], args[1])
            f = self.ops.get(op)
            if f is None:
                raise NotBuilt(f"operator {op} in {e}")
            return f(*args)
        if e.is_variable():
            name = e.get_identifier()
            if name not in env:
                raise NotBuilt(f"{name!r} is not a state variable")
            return env[name]
        if e.is_literal():
            if e.has_boolean_type():
                return np.bool_(e.evaluate_as_bool())
            if e.has_integer_type():
                return np.int64(e.evaluate_as_int())
            return np.float64(e.evaluate_as_double())
        raise NotBuilt(f"expression {e} of an unknown kind")

    def _compiled(self, e: Any) -> tuple[tuple[Var, ...], np.ndarray | None, Any]:
        # the type is part of the key: "1" is an integer in an assignment, a rational as a probability
        key = f"{'b' if e.has_boolean_type() else 'i' if e.has_integer_type() else 'r'}:{e}"
        hit = self._tables.get(key)
        if hit is not None:
            return hit
        names = sorted(v.name for v in e.get_variables())
        missing = [n for n in names if n not in self.vars]
        if missing:
            raise NotBuilt(f"{missing[0]!r} in {key[2:80]} is not a state variable")
        vs = tuple(self.vars[n] for n in names)
        size = math.prod(v.size for v in vs)
        table = None
        shared = (key, vs)  # the same text on the same variable ranges: the same table
        if shared in _SHARED:
            table = _SHARED[shared]
        elif size <= TABLE_LIMIT:
            shape = tuple(v.size for v in vs)
            env = {}
            for i, v in enumerate(vs):
                axis = np.arange(v.lo, v.hi + 1, dtype=np.int64).reshape([-1 if j == i else 1 for j in range(len(vs))])
                env[v.name] = axis != 0 if v.boolean else axis
            table = np.broadcast_to(np.asarray(self.tree(e, env)), shape).ravel()
            table.setflags(write=False)
            if len(_SHARED) >= SHARED_TABLES:
                _SHARED.clear()
            _SHARED[shared] = table
        hit = (vs, table, e)
        self._tables[key] = hit
        return hit

    def __call__(self, e: Any, cols: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """The expression's value in each of n states (``cols``: variable -> values)."""
        vs, table, expr = self._compiled(e)
        if table is None:
            env = {v.name: cols[v.name] != 0 if v.boolean else cols[v.name] for v in vs}
            return np.broadcast_to(np.asarray(self.tree(expr, env)), (n,))
        if not vs:
            return np.broadcast_to(table, (n,)) if table.size == 1 else table
        idx = np.zeros(n, dtype=np.int64)
        for v in vs:
            idx *= v.size
            idx += cols[v.name] - v.lo
        return table[idx]


# --- the program ------------------------------------------------------------------------------


def program_variables(prog: Any, ev: Callable[[Any], Any]) -> list[Var]:
    out = []
    ints = list(prog.global_integer_variables) + [v for m in prog.modules for v in m.integer_variables]
    bools = list(prog.global_boolean_variables) + [v for m in prog.modules for v in m.boolean_variables]
    for v in ints:
        lo, hi = int(ev(v.lower_bound_expression)), int(ev(v.upper_bound_expression))
        init = v.initial_value_expression
        out.append(Var(v.name, lo, hi, int(ev(init)) if init is not None and str(init) else lo, False))
    for v in bools:
        init = v.initial_value_expression
        out.append(Var(v.name, 0, 1, int(bool(ev(init))) if init is not None and str(init) else 0, True))
    return out


def literal(e: Any) -> Any:
    if e.get_variables():
        raise NotBuilt(f"variable bound or initial value {e} is not constant")
    return e.evaluate_as_int() if e.has_integer_type() else e.evaluate_as_bool()


_COMMENT = re.compile(r"//[^\n]*")
_REWARDS = re.compile(r'\brewards\s+"([^"]*)"(.*?)\bendrewards\b', re.S)
_FORMULA = re.compile(r"\bformula\s+([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?);", re.S)


def _split_item(item: str) -> tuple[str | None, str, str]:
    """``[a] guard : value`` as (action, guard, value), action None for a state reward
    (``guard : value``) and "" for ``[] guard : value``; the ':' of a ``? :`` is not the split."""
    item = item.strip()
    action = None
    if item.startswith("["):
        close = item.index("]")
        action, item = item[1:close].strip(), item[close + 1 :]
    depth = 0
    for i, ch in enumerate(item):
        if ch == "?":
            depth += 1
        elif ch == ":":
            if depth == 0:
                return action, item[:i].strip(), item[i + 1 :].strip()
            depth -= 1
    raise NotBuilt(f"reward item {item!r} without ':'")


def reward_items(stormpy: Any, prog: Any, text: str) -> dict[str, list[tuple[str | None, Any, Any]]]:
    """Each reward structure of the model text: its items as (action, guard, value), parsed by
    Storm's expression parser with the program's variables, constants and formulas."""
    text = _COMMENT.sub("", text)
    parser = stormpy.expressions.ExpressionParser(prog.expression_manager)
    mapping: dict[str, Any] = {}
    for c in prog.constants:
        if c.defined:
            mapping[c.name] = c.definition
    for v in list(prog.global_integer_variables) + list(prog.global_boolean_variables):
        mapping[v.name] = v.expression_variable.get_expression()
    for m in prog.modules:
        for v in list(m.integer_variables) + list(m.boolean_variables):
            mapping[v.name] = v.expression_variable.get_expression()

    def parse(s: str) -> Any:
        parser.set_identifier_mapping(mapping)
        try:
            return parser.parse_from_string(s, False)
        except Exception as exc:  # noqa: BLE001 - Storm's parser error: Storm builds the model
            raise NotBuilt(f"Storm's expression parser rejects {s[:60]!r}: {str(exc).splitlines()[0]}") from None

    for name, body in _FORMULA.findall(text):
        mapping[name] = parse(body)
    out: dict[str, list[tuple[str | None, Any, Any]]] = {}
    for name, body in _REWARDS.findall(text):
        items = []
        for item in body.split(";"):
            if item.strip():
                action, guard, value = _split_item(item)
                items.append((action, parse(guard), parse(value)))
        out[name] = items
    names = {r.name for r in prog.reward_models}
    if set(out) != names:
        raise NotBuilt(f"reward structures read {sorted(out)}, Storm parsed {sorted(names)}")
    return out


def grid_of(vs: Sequence[Var]) -> tuple[int, list[int], dict[str, np.ndarray]]:
    """The size, strides and variable values of the grid of ``vs`` (row-major)."""
    size = math.prod(v.size for v in vs)
    strides = [math.prod(v.size for v in vs[i + 1 :]) for i in range(len(vs))]
    flat = np.arange(size, dtype=np.int64)
    return size, strides, {v.name: flat // st % v.size + v.lo for v, st in zip(vs, strides)}


def names_of(e: Any) -> set[str]:
    return {v.name for v in e.get_variables()}
