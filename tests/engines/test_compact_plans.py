"""The compact translation reads PRISM's grammar (props/prism_lang) and gives, on frozen models,
the plan that the private tokenizer/parser it replaced gave for every property text of the
repository (properties/, tests/corpus and the tests' own texts as of a4eefde, plus hand-made
edge cases): data/compact_plans/plans.json was written by that parser, not by this code.
The only differences are where the old parser misread PRISM (CORRECTED, each checked against
PRISM 4.10 or its grammar)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Callable

from generator.engines.compact import plan

DATA = Path(__file__).parent / "data" / "compact_plans"


def _f(body: str) -> Callable[[int], list | None]:
    """The plan of ``P=? [ F body ]`` at N rounds: unbounded F is F<=K, K = 1 + 3N."""
    return lambda n: [f"P=? [ F<={1 + 3 * n} {body} ]", False, "step window"]


# text -> its plan at N rounds, where the old parser was wrong
CORRECTED: dict[str, Callable[[int], list | None]] = {
    # PRISM: => binds looser than <=> ("s=1 => s=1 <=> s=1" is true in s=0, so it is
    # s=1 => (s=1 <=> s=1)); the old parser read (a => b) <=> c
    "P=? [ F (trust>=6 => ah=1 <=> out=2) ]": _f("(!(trust>=6) | (ah=1 <=> out=2))"),
    # PRISM: "s=1 <=> s=1 => s=0" is true in s=0, so it is (s=1 <=> s=1) => s=0; the old
    # parser read a <=> (b => c)
    "P=? [ F (trust>=6 <=> ah=1 => out=2) ]": _f("(!(trust>=6 <=> ah=1) | out=2)"),
    # the bound is N-1 (PRISM's grammar reads a sum after F<=); the old parser took the bound
    # N and the target "-1 trust=1", a text no engine parses
    "P=? [ F<=N-1 trust=1 ]": lambda n: [f"P=? [ F<={n - 1} trust=1 ]", False, "step window"],
    # not PRISM syntax (PRISM: 'Syntax error ("{", line 1, column 5)'); the old parser
    # translated it
    'Rmin{"time"}=? [ F "end" ]': lambda n: None,
    # the old parser wrote texts no engine parses: "F[1,1] (<=2 trust=1)", "(trust==1)",
    # "(trust=1 {ph=1})" (a state filter inside the target)
    "P=? [ X<=2 trust=1 ]": lambda n: None,
    "P=? [ F trust==1 ]": lambda n: None,
    "P=? [ F trust=1 {ph=1} ]": lambda n: None,
}


def _golden() -> dict[str, dict[str, list | None]]:
    return json.loads((DATA / "plans.json").read_text())["plans"]


def test_plans_equal_those_of_the_replaced_parser() -> None:
    diffs, pairs, translated = [], 0, 0
    for name, expected in _golden().items():
        full, compact = (DATA / f"{name}.pm").read_text(), (DATA / f"{name}.compact.pm").read_text()
        m = re.search(r"const int N = (\d+);", full)
        assert m, name
        for text, old in expected.items():
            want = CORRECTED[text](int(m.group(1))) if text in CORRECTED else old
            p = plan(text, full, compact)
            got = None if p is None else [p.text, p.complement, p.rule]
            pairs += 1
            translated += got is not None
            if got != want:
                diffs.append((name, text, want, got))
    assert diffs == []
    assert pairs >= 3 * 400 and translated >= 3 * 150, (pairs, translated)


def test_the_corrections_are_real_differences() -> None:
    """Every CORRECTED text is in the golden file with another plan (the old parser's)."""
    for name, expected in _golden().items():
        n = int(re.search(r"const int N = (\d+);", (DATA / f"{name}.pm").read_text()).group(1))
        for text, fix in CORRECTED.items():
            assert text in expected and expected[text] != fix(n), (name, text)
