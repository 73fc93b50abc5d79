"""What the translation reads from the full and the compact model text (rounds, rewards, variables)."""

from __future__ import annotations

__all__ = ["ModelFacts", "model_facts", "reward_blocks"]

import functools
import re
from dataclasses import dataclass

from generator.engines.compact_translate.fragment import Untranslatable


# ---------------------------------------------------------------------------- model facts


@dataclass(frozen=True)
class ModelFacts:
    """What the translation needs to know about the full model and its compact form."""

    rounds: int
    idents: frozenset[str]  # variables, formulas, constants of the model
    depends: dict[str, frozenset[str]]  # formula/variable -> variables it reads
    full_rewards: dict[str, str]  # reward name -> body (full form)
    compact_rewards: dict[str, str]  # reward name -> body (compact form)

    @functools.cached_property
    def key(self) -> tuple:
        """Everything the translation reads, hashable (translate.explain_property's cache;
        computed once: the facts are not changed after model_facts made them)."""
        return (
            self.rounds,
            self.idents,
            tuple(sorted(self.depends.items())),
            tuple(sorted(self.full_rewards.items())),
            tuple(sorted(self.compact_rewards.items())),
        )

    @property
    def horizon(self) -> int:
        return 1 + 3 * self.rounds

    def variables_of(self, idents: frozenset[str]) -> frozenset[str]:
        out: set[str] = set()
        for name in idents:
            out |= self.depends.get(name, frozenset())
        return frozenset(out)


def _strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", text)


def reward_blocks(model_text: str) -> dict[str, str]:
    """Reward structure name -> its body (comments removed), from a PRISM model."""
    return {
        m.group(1): m.group(2).strip()
        for m in re.finditer(r'rewards\s+"([^"]+)"(.*?)endrewards', _strip_comments(model_text), re.S)
    }


def model_facts(full_text: str, compact_text: str | None = None) -> ModelFacts:
    """The facts of a full model text and its compact form's text, memoised on both texts (a
    sweep asks them of the same two texts at each strategy; nobody changes the facts;
    Untranslatable is raised, not cached)."""
    return _model_facts(full_text, compact_text)


@functools.lru_cache(maxsize=32)
def _model_facts(full_text: str, compact_text: str | None) -> ModelFacts:
    text = _strip_comments(full_text)
    m = re.search(r"const\s+int\s+N\s*=\s*(\d+)\s*;", text)
    if not m:
        raise Untranslatable("the model has no round count N")
    variables = set(re.findall(r"^\s*([A-Za-z_]\w*)\s*:\s*(?:\[|bool)", text, re.M))
    consts = set(re.findall(r"const\s+(?:int|double|bool)?\s*([A-Za-z_]\w*)", text))
    formulas = dict(re.findall(r"formula\s+([A-Za-z_]\w*)\s*=\s*([^;]*);", text))
    depends: dict[str, frozenset[str]] = {v: frozenset({v}) for v in variables}
    depends.update({c: frozenset() for c in consts})

    def resolve(name: str, seen: frozenset[str]) -> frozenset[str]:
        if name in depends:
            return depends[name]
        if name in seen or name not in formulas:
            return frozenset()
        out: set[str] = set()
        for ident in re.findall(r"[A-Za-z_]\w*", formulas[name]):
            out |= resolve(ident, seen | {name})
        depends[name] = frozenset(out)
        return depends[name]

    for f in formulas:
        resolve(f, frozenset())
    return ModelFacts(
        int(m.group(1)),
        frozenset(depends),
        depends,
        reward_blocks(full_text),
        reward_blocks(compact_text) if compact_text else reward_blocks(full_text),
    )
