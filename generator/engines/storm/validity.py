"""Model validity as PRISM checks it (Storm's float builder does not: a 1.1 sum is accepted).

* DTMC/MDP/POMDP: the probabilities of every command sum to one within ``SUM_TOLERANCE``
  (PRISM's default ``-sumroundoff`` 1e-5), with PRISM's message: ``probabilities in command
  3 of module "die" sum to more than one (e.g. 1.1) for some states``, named
  ``file:line:column`` of the command.
* CTMC: every rate is positive.

How: a command whose probabilities are constant (after the constants are set) is checked
once. One whose probabilities depend on variables is evaluated with numpy on the grid of
the variables it reads (their declared ranges, where its guard holds), which is what PRISM's
default (symbolic) engine checks: it also rejects a bad sum in an unreachable state
(tests/corpus_bad/unreachable_sum.pm). A command whose grid is too large (over
``GRID_LIMIT`` points) or whose expressions this module cannot read is checked on the rows
of the built model when that has at most ``ROW_LIMIT`` transitions; otherwise it is not
checked, and :func:`check_commands` says so in its notes.
Failures are :class:`InvalidModel` (an EngineError): exit 2 in ``hrc check``, an error
record in a sweep.
"""

from __future__ import annotations

__all__ = [
    "CommandCheck",
    "GRID_LIMIT",
    "InvalidModel",
    "ROW_LIMIT",
    "SUM_TOLERANCE",
    "check_built_model",
    "check_commands",
    "command_positions",
]

import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator import errors
from generator.props.prism_lang import Binary, Func, Ident, Ite, Lit, Node, PrismSyntaxError, Unary, parse_expression
from generator.render.normalise import mask_comments_and_strings
from generator.tolerances import PRISM_SUM_ROUNDOFF

SUM_TOLERANCE = PRISM_SUM_ROUNDOFF
GRID_LIMIT = 2_000_000
ROW_LIMIT = 200_000


InvalidModel = errors.InvalidModel  # (defined in errors.py: the PRISM engine raises it too)


@dataclass(frozen=True)
class CommandCheck:
    """The commands :func:`check_commands` left to the row check of the built model."""

    unchecked: tuple[tuple[str, int], ...] = ()  # (module, command index)

    @property
    def needs_rows(self) -> bool:
        return bool(self.unchecked)


def command_positions(text: str) -> dict[str, list[tuple[int, int]]]:
    """(line, column) of each command ``[...] guard -> ...;`` per module, in file order."""
    masked = mask_comments_and_strings(text)
    out: dict[str, list[tuple[int, int]]] = {}
    for m in re.finditer(r"\bmodule\s+([A-Za-z_][A-Za-z0-9_]*)(.*?)\bendmodule\b", masked, re.S):
        body_start = m.start(2)
        positions = []
        for c in re.finditer(r"(?:^|;)\s*(\[)", masked[body_start : m.end(2)]):
            pos = body_start + c.start(1)
            line = masked.count("\n", 0, pos) + 1
            col = pos - (masked.rfind("\n", 0, pos) + 1) + 1
            positions.append((line, col))
        out[m.group(1)] = positions
    return out


def _where(path: Path, module: str, index: int) -> str:
    try:
        positions = command_positions(path.read_text(encoding="utf-8")).get(module, [])
    except OSError:
        positions = []
    if index < len(positions):
        line, col = positions[index]
        return f"{path}:{line}:{col}"
    return str(path)


def _message(path: Path, module: str, index: int, total: float) -> str:
    side = "more" if total > 1 else "less"
    return (
        f'{_where(path, module, index)}: Probabilities in command {index + 1} of module "{module}" sum to {side} '
        f"than one (e.g. {total:.12g}) for some states, which PRISM rejects"
    )


# --- numpy evaluation of Storm expressions ------------------------------------------------------


def _np_eval(node: Node, env: dict[str, Any]) -> Any:
    import numpy as np  # heavy: only for variable-dependent probabilities

    if isinstance(node, Lit):
        return float(node.value) if not isinstance(node.value, bool) else node.value
    if isinstance(node, Ident):
        return env[node.name]
    if isinstance(node, Unary):
        a = _np_eval(node.arg, env)
        return a if node.op == "()" else (np.logical_not(a) if node.op == "!" else -a)
    if isinstance(node, Ite):
        return np.where(_np_eval(node.cond, env), _np_eval(node.then, env), _np_eval(node.other, env))
    if isinstance(node, Func) and node.name in ("min", "max") and node.args:
        vals = [_np_eval(a, env) for a in node.args]
        out = vals[0]
        for v in vals[1:]:
            out = np.minimum(out, v) if node.name == "min" else np.maximum(out, v)
        return out
    if isinstance(node, Binary):
        a, b = _np_eval(node.left, env), _np_eval(node.right, env)
        ops = {
            "+": np.add,
            "-": np.subtract,
            "*": np.multiply,
            "/": np.divide,
            "&": np.logical_and,
            "|": np.logical_or,
            "=": np.equal,
            "!=": np.not_equal,
            "<": np.less,
            "<=": np.less_equal,
            ">": np.greater,
            ">=": np.greater_equal,
        }
        if node.op == "=>":
            return np.logical_or(np.logical_not(a), b)
        if node.op == "<=>":
            return np.equal(a, b)
        return ops[node.op](a, b)
    raise ValueError(f"cannot evaluate {type(node).__name__}")


def _domains(prog: Any) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for v in list(prog.global_integer_variables) + [v for m in prog.modules for v in m.integer_variables]:
        lo, hi = int(v.lower_bound_expression.evaluate_as_int()), int(v.upper_bound_expression.evaluate_as_int())
        out[v.name] = list(range(lo, hi + 1))
    for v in list(prog.global_boolean_variables) + [v for m in prog.modules for v in m.boolean_variables]:
        out[v.name] = [0, 1]
    return out


def _grid_sums(command: Any, domains: dict[str, list[int]], bool_names: set[str]) -> list[float] | None:
    """Sums of the command's probabilities at grid points where its guard holds (None: cannot)."""
    import numpy as np  # heavy: only for variable-dependent probabilities

    exprs = [command.guard_expression] + [u.probability_expression for u in command.updates]
    names = sorted({v.name for e in exprs for v in e.get_variables()})
    if any(n not in domains for n in names):
        return None
    size = 1
    for n in names:
        size *= len(domains[n])
    if size > GRID_LIMIT:
        return None
    try:
        trees = [parse_expression(str(e)) for e in exprs]
    except PrismSyntaxError:
        return None
    axes = np.meshgrid(*[np.array(domains[n]) for n in names], indexing="ij") if names else []
    env = {n: (a.astype(bool) if n in bool_names else a.astype(float)) for n, a in zip(names, axes)}
    try:
        guard = np.broadcast_to(_np_eval(trees[0], env), axes[0].shape if names else ())
        total = sum(np.broadcast_to(_np_eval(t, env), axes[0].shape if names else ()).astype(float) for t in trees[1:])
    except (ValueError, KeyError, TypeError):
        return None
    bad = np.abs(total - 1.0) > SUM_TOLERANCE
    return [float(x) for x in np.atleast_1d(total)[np.atleast_1d(guard & bad)][:1]]


def check_commands(prog: Any, path: Path) -> CommandCheck:
    """Check every command of an instantiated program (see the module doc)."""
    kind = str(prog.model_type).split(".")[-1]
    if kind not in ("DTMC", "MDP", "POMDP", "CTMC"):
        return CommandCheck()
    flat = prog.substitute_constants()
    domains: dict[str, list[int]] | None = None
    bool_names = {
        v.name for v in list(flat.global_boolean_variables) + [v for m in flat.modules for v in m.boolean_variables]
    }
    unchecked: list[tuple[str, int]] = []
    for module in flat.modules:
        for index, command in enumerate(module.commands):
            probs = [u.probability_expression for u in command.updates]
            if not any(e.contains_variables() for e in probs):
                terms = [Fraction(str(e.evaluate_as_rational())) for e in probs]
                if kind == "CTMC":
                    for term in terms:
                        if term < 0:
                            raise InvalidModel(
                                f"{_where(path, module.name, index)}: negative rate {float(term):g} in "
                                f'command {index + 1} of module "{module.name}"; CTMC rates must be positive'
                            )
                elif abs(float(sum(terms)) - 1.0) > SUM_TOLERANCE:
                    raise InvalidModel(_message(path, module.name, index, float(sum(terms))))
                continue
            if kind == "CTMC":
                unchecked.append((module.name, index))
                continue
            if domains is None:
                domains = _domains(flat)
            bad = _grid_sums(command, domains, bool_names)
            if bad is None:
                unchecked.append((module.name, index))
            elif bad:
                raise InvalidModel(_message(path, module.name, index, bad[0]))
    return CommandCheck(unchecked=tuple(unchecked))


def check_built_model(built: Any, path: Path, found: CommandCheck) -> tuple[str, ...]:
    """Check the rows of the built model for the commands left unchecked; notes when it cannot."""
    if not found.needs_rows:
        return ()
    kind = str(built.model_type).split(".")[-1]
    m = built.transition_matrix
    if int(built.nr_transitions) > ROW_LIMIT:
        return (
            f"probability sums of {len(found.unchecked)} variable-dependent command(s) not "
            f"checked: the model has {int(built.nr_transitions)} transitions (row check limit {ROW_LIMIT})",
        )
    for r in range(m.nr_rows):
        values = [float(e.value) for e in m.get_row(r)]
        if kind == "CTMC":
            if any(v < 0 for v in values):
                raise InvalidModel(f"{path}: negative rate {min(values):g} in row {r}; CTMC rates must be positive")
            continue
        total = sum(values)
        if abs(total - 1.0) > SUM_TOLERANCE:
            side = "more" if total > 1 else "less"
            raise InvalidModel(
                f"{path}: probabilities sum to {side} than one (e.g. {total:.12g}) in row {r} of the "
                "built model, which PRISM rejects"
            )
    return ()
