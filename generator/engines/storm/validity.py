"""Model validity as PRISM checks it (Storm's float builder does not: a 1.1 sum is accepted).

* DTMC/MDP/POMDP: the probabilities of every command sum to one within ``SUM_TOLERANCE``
  (PRISM's default ``-sumroundoff`` 1e-5). A command whose probabilities are constant after
  the constants are set is checked once; if any command's probabilities depend on variables,
  every row of the built model is checked (then the message names the state). The message is
  PRISM's: ``probabilities in command 3 of module "die" sum to more than one (e.g. 1.1) for
  some states`` with ``file:line:column`` of the command.
* CTMC: every rate is positive.
Either failure is an :class:`InvalidModel` (an :class:`~generator.errors.EngineError`) for the whole run (exit 2 in
``hrc check``, a failed point in a sweep).
"""

from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator.errors import EngineError
from generator.render.normalise import _mask
from generator.tolerances import PRISM_SUM_ROUNDOFF

SUM_TOLERANCE = PRISM_SUM_ROUNDOFF


class InvalidModel(EngineError):
    """The model is one PRISM rejects (probabilities not summing to one, negative rates)."""


def command_positions(text: str) -> dict[str, list[tuple[int, int]]]:
    """(line, column) of each command ``[...] guard -> ...;`` per module, in file order."""
    masked = _mask(text)
    out: dict[str, list[tuple[int, int]]] = {}
    for m in re.finditer(r"\bmodule\s+([A-Za-z_][A-Za-z0-9_]*)(.*?)\bendmodule\b", masked, re.S):
        body_start = m.start(2)
        positions = []
        for c in re.finditer(r"(?:^|;|\bendmodule\b|\binit\b[^;]*;)\s*(\[)", masked[body_start:m.end(2)]):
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


def _message(total: float, module: str, index: int) -> str:
    side = "more" if total > 1 else "less"
    return (f'probabilities in command {index + 1} of module "{module}" sum to {side} than one '
            f"(e.g. {total:.12g}) for some states, which PRISM rejects")


def check_commands(prog: Any, path: Path) -> bool:
    """Check constant command sums; True when some command's probabilities depend on variables."""
    kind = str(prog.model_type).split(".")[-1]
    if kind not in ("DTMC", "MDP", "POMDP", "CTMC"):
        return False
    variable_dependent = False
    flat = prog.substitute_constants()
    for module in flat.modules:
        for index, command in enumerate(module.commands):
            total = Fraction(0)
            for update in command.updates:
                expr = update.probability_expression
                if expr.contains_variables():
                    variable_dependent = True
                    break
                term = Fraction(str(expr.evaluate_as_rational())) if hasattr(expr, "evaluate_as_rational") \
                    else Fraction(repr(expr.evaluate_as_double()))
                total += term
                if kind == "CTMC" and term < 0:
                    raise InvalidModel(f"{_where(path, module.name, index)}: negative rate {float(term):g} in command "
                                      f'{index + 1} of module "{module.name}"; CTMC rates must be positive')
            else:
                if kind != "CTMC" and abs(float(total) - 1.0) > SUM_TOLERANCE:
                    raise InvalidModel(f"{_where(path, module.name, index)}: {_message(float(total), module.name, index)}")
    return variable_dependent


def check_built_model(stormpy: Any, built: Any, path: Path) -> None:
    """Row sums (DTMC/MDP) or positive rates (CTMC) of a float build."""
    kind = str(built.model_type).split(".")[-1]
    m = built.transition_matrix
    if kind == "CTMC":
        for r in range(m.nr_rows):
            for e in m.get_row(r):
                if float(e.value) < 0:
                    raise InvalidModel(f"{path}: negative rate {float(e.value):g} in state {r}; CTMC rates must be positive")
        return
    if kind not in ("DTMC", "MDP", "POMDP"):
        return
    for r in range(m.nr_rows):
        total = sum(float(e.value) for e in m.get_row(r))
        if abs(total - 1.0) > SUM_TOLERANCE:
            side = "more" if total > 1 else "less"
            raise InvalidModel(f"{path}: probabilities sum to {side} than one (e.g. {total:.12g}) in row {r} of the "
                              "built model, which PRISM rejects")
