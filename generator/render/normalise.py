"""PRISM model text that PRISM accepts but Storm's parser does not, rewritten so that it does.

Each rewrite keeps the meaning PRISM gives the file and keeps line numbers (edits replace
text in place or pad with spaces), so Storm's error positions still point into the user's file:

* no model-type keyword: PRISM takes an MDP, so ``mdp`` is added;
* the keyword after other declarations (e.g. a ``const`` line first): it is moved to the front;
* constants used before the line that defines them (``slot = 2*sigma`` before ``sigma``): the
  ``const`` statements are put in dependency order; a cycle is an error, as in PRISM;
* a POMDP ``observables ... endobservables`` block after (or between) the modules: Storm reads
  it only before the first module, so it is moved there.

``model_type`` (PRISM's ``-dtmc``/``-ctmc``/``-mdp`` switches) replaces the file's keyword.
"""

from __future__ import annotations

__all__ = ["MODEL_TYPES", "ModelTextError", "Normalised", "mask_comments_and_strings", "normalise_model_text"]

import re
from dataclasses import dataclass

from generator.errors import HrcError

MODEL_TYPES = {
    "dtmc": "dtmc",
    "probabilistic": "dtmc",
    "ctmc": "ctmc",
    "stochastic": "ctmc",
    "mdp": "mdp",
    "nondeterministic": "mdp",
    "pomdp": "pomdp",
    "pta": "pta",
    "ctmdp": "ctmdp",
    "ma": "ma",
    "markov_automaton": "ma",
    "popta": "popta",
    "smg": "smg",
    "csg": "csg",
    "tsg": "tsg",
}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class ModelTextError(HrcError):
    """A model the rewrite cannot make sense of (e.g. cyclic constants), named file:line."""


@dataclass(frozen=True)
class Normalised:
    text: str
    changes: tuple[str, ...]  # what was rewritten, one phrase each (empty: unchanged)


_COMMENT_OR_STRING = re.compile(r'//[^\n]*|"[^"]*"?')


def _masked(m: re.Match[str]) -> str:
    s = m.group(0)
    if s.startswith("//"):
        return " " * len(s)
    if len(s) < 2:  # a quote that ends the text
        return s
    # a string's inside is blanked (newlines too); one left open keeps the text's last character
    return '"' + " " * (len(s) - 2) + s[-1]


def mask_comments_and_strings(text: str) -> str:
    """The text with comments and string literals blanked (same length; newlines outside
    strings kept). One regular-expression scan, left to right: a ``//`` inside a string is
    not a comment, a quote inside a comment opens no string."""
    return _COMMENT_OR_STRING.sub(_masked, text)


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _blank(text: str, start: int, end: int) -> str:
    return text[:start] + "".join(c if c == "\n" else " " for c in text[start:end]) + text[end:]


def _first_statement(masked: str) -> int:
    m = re.search(r"\S", masked)
    return m.start() if m else 0


def _fix_keyword(text: str, model_type: str | None, changes: list[str]) -> str:
    masked = mask_comments_and_strings(text)
    module = re.search(r"\bmodule\b", masked)
    limit = module.start() if module else len(masked)
    found = None
    for m in _WORD.finditer(masked, 0, limit):
        if m.group(0) in MODEL_TYPES:
            found = m
            break
    start = _first_statement(masked)
    if model_type is not None:
        if found is not None and found.group(0) == model_type and found.start() == start:
            return text
        if found is not None:
            text = _blank(text, found.start(), found.end())
        changes.append(f"model type {model_type} (as requested)")
        return text[:start] + model_type + " " + text[start:]
    if found is None:
        changes.append("no model-type keyword: mdp, as PRISM assumes")
        return text[:start] + "mdp " + text[start:]
    if found.start() != start:
        keyword = found.group(0)
        text = _blank(text, found.start(), found.end())
        changes.append(f"'{keyword}' moved before the other declarations")
        return text[:start] + keyword + " " + text[start:]
    return text


_CONST = re.compile(r"\bconst\s+(?:(?:int|double|bool)\s+)?(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?P<rest>[^;]*);")


def _order_constants(text: str, changes: list[str], path: str) -> str:
    masked = mask_comments_and_strings(text)
    module = re.search(r"\bmodule\b", masked)
    limit = module.start() if module else len(masked)
    stmts = [m for m in _CONST.finditer(masked) if m.start() < limit]
    if len(stmts) < 2:
        return text
    names = [m.group("name") for m in stmts]
    index = {n: i for i, n in enumerate(names)}
    deps = []
    for m in stmts:
        rest = m.group("rest")
        expr = rest.split("=", 1)[1] if "=" in rest else ""
        deps.append([index[w] for w in _WORD.findall(expr) if w in index])
    order: list[int] = []
    state = [0] * len(stmts)  # 0 new, 1 on the stack, 2 done

    def visit(i: int, trail: list[int]) -> None:
        if state[i] == 2:
            return
        if state[i] == 1:
            cycle = trail[trail.index(i) :] + [i]
            line = _line_of(text, stmts[i].start())
            raise ModelTextError(
                f"{path}:{line}: cyclic dependency in the definitions of constants "
                + " -> ".join(names[k] for k in cycle)
            )
        state[i] = 1
        for d in deps[i]:
            visit(d, trail + [i])
        state[i] = 2
        order.append(i)

    for i in range(len(stmts)):
        visit(i, [])
    if order == list(range(len(stmts))):
        return text
    pieces, last = [], 0
    for slot, src in zip(stmts, order):
        pieces.append(text[last : slot.start()])
        pieces.append(" ".join(text[stmts[src].start() : stmts[src].end()].split()))
        last = slot.end()
    pieces.append(text[last:])
    changes.append("constants put in dependency order")
    return "".join(pieces)


def _move_observables(text: str, changes: list[str]) -> str:
    """Storm reads ``observables`` only before the first module (PRISM: anywhere)."""
    masked = mask_comments_and_strings(text)
    block = re.search(r"\bobservables\b.*?\bendobservables\b", masked, re.S)
    first_module = re.search(r"\bmodule\b", masked)
    if block is None or first_module is None or block.start() < first_module.start():
        return text
    content = " ".join(text[block.start() : block.end()].split())
    text = _blank(text, block.start(), block.end())
    changes.append("observables block moved before the modules")
    return text[: first_module.start()] + content + " " + text[first_module.start() :]


def normalise_model_text(text: str, *, path: str = "model", model_type: str | None = None) -> Normalised:
    """The model text as Storm's parser takes it, with what changed (see the module doc)."""
    changes: list[str] = []
    out = _fix_keyword(text, model_type, changes)
    out = _order_constants(out, changes, path)
    out = _move_observables(out, changes)
    return Normalised(text=out, changes=tuple(changes))
