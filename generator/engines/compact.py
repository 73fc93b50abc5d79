"""The compact DTMC: the sweep runner's fast form, and the exact property translation.

The full DTMC counts rounds (`r`), so its state space is N times that of one round. Every
path of it reaches "end" at exactly step K = 1 + 3N (one start step, three steps per
round) and stays there, and r is a function of the step count. Forgetting r gives the
compact model: the same chain for steps 0..K, with about N times fewer states. On it

    P~b [ F "end" & phi ]     ==  P~b [ F[K,K] phi ]        (phi not mentioning r or labels)
    R{s}~b [ F "end" ]        ==  R{s}~b [ C<=K ]           (reward s not mentioning r)
    R{s}~b [ F "end" ]        ==  R{s}~b [ I=K ]            (s in INSTANT_REWARDS: the
                                                             compact form renders them as
                                                             the state value at step K)

hold exactly (same numbers, not an approximation): the first K steps of the two chains
are isomorphic once r is dropped, the F-reward stops accumulating at step K because
"end" is first reached there, and at step K the full model is in the end state that
corresponds to the compact one. Any other property is checked on the full model. The
equivalence is tested property by property on small horizons (exact arithmetic) and at
N = 100 (tests/test_compact.py).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

from generator.engines.base import CheckRun

INSTANT_REWARDS = frozenset({"trust_end", "fatigue_end"})

_OP = r"(=\?|(?:<=|>=|<|>)\s*[0-9.eE+-]+)"
_P_END = re.compile(rf'^\s*(P(?:min|max)?)\s*{_OP}\s*\[\s*F\s+"end"\s*(?:&\s*(.+?))?\s*\]\s*$')
_R_END = re.compile(rf'^\s*(R\{{"([^"]+)"\}}(?:min|max)?)\s*{_OP}\s*\[\s*F\s+"end"\s*\]\s*$')
_MENTIONS_R = re.compile(r"(?<![\w'])r(?![\w'])")


def reward_blocks(model_text: str) -> dict[str, str]:
    """Reward structure name -> its body, from a rendered PRISM model."""
    return {m.group(1): m.group(2) for m in
            re.finditer(r'rewards\s+"([^"]+)"(.*?)endrewards', model_text, re.S)}


def translate(text: str, horizon: int, full_model_text: str) -> str | None:
    """The compact-form text of a property, or None when it must run on the full model."""
    m = _P_END.match(text)
    if m:
        phi = (m.group(3) or "true").strip()
        if _MENTIONS_R.search(phi) or '"' in phi or "[" in phi:
            return None
        return f"{m.group(1)}{m.group(2)} [ F[{horizon},{horizon}] {phi} ]"
    m = _R_END.match(text)
    if m:
        name = m.group(2)
        body = reward_blocks(full_model_text).get(name)
        if body is None:
            return None               # unknown reward: let the full model report the error
        if name in INSTANT_REWARDS:
            return f"{m.group(1)}{m.group(3)} [ I={horizon} ]"
        if _MENTIONS_R.search(_strip_comments(body)):
            return None
        return f"{m.group(1)}{m.group(3)} [ C<={horizon} ]"
    return None


def _strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", text)


def check_with_compact(engine: Any, *, full_path: Path, full_text: str, compact_path: Path,
                       horizon: int, properties: Sequence[Any], constants: Mapping[str, Any],
                       exact: bool = False) -> CheckRun:
    """Check every property, translated ones on the compact model and the rest on the full
    one, and merge the answers in the original order under their original texts."""
    plan = [(p, translate(p.text, horizon, full_text)) for p in properties]
    cprops = [dataclasses.replace(p, text=t) for p, t in plan if t]
    fprops = [p for p, t in plan if t is None]
    run_c = (engine.check(model=compact_path, properties=cprops, constants=constants, exact=exact)
             if cprops else None)
    run_f = (engine.check(model=full_path, properties=fprops, constants=constants, exact=exact)
             if fprops else None)
    results = []
    for p, t in plan:
        if t:
            assert run_c is not None
            r = run_c.result(p.name)
            note = f"checked on the compact form as {t}"
            results.append(dataclasses.replace(r, text=p.text,
                                               note=f"{r.note}; {note}" if r.note else note))
        else:
            assert run_f is not None
            results.append(run_f.result(p.name))
    built = run_c or run_f
    assert built is not None
    notes = [f"compact form {compact_path.name}: {run_c.states} states, {run_c.transitions} "
             f"transitions, {len(cprops)} properties" if run_c else "compact form: not used",
             f"full form {full_path.name}: {run_f.states} states, {run_f.transitions} "
             f"transitions, {len(fprops)} properties" if run_f else "full form: not built"]
    return CheckRun(engine=built.engine, engine_version=built.engine_version,
                    constants=dict(built.constants), states=built.states,
                    transitions=built.transitions, choices=built.choices,
                    observations=built.observations,
                    build_seconds=sum(r.build_seconds for r in (run_c, run_f) if r),
                    results=tuple(results), model_type=built.model_type,
                    notes=tuple(notes) + tuple(n for r in (run_c, run_f) if r for n in r.notes))
