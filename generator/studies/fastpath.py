"""The compact fast path for the studies, whose full DTMC is too large to build (1,000
rounds is about 7 million states): every property must translate exactly to the compact
form (engines/compact.py); one that does not is an error, never a value from the wrong model."""

from __future__ import annotations

__all__ = ["NO_TRANSLATION", "QUALITATIVE_ON_FULL", "check_compact_only", "compact_text"]

import dataclasses
from pathlib import Path
from typing import Any, Mapping, Sequence

from generator.engines.base import UNSUPPORTED, CheckRun, error_result
from generator.engines.compact import check_with_compact, plan
from generator.errors import EngineError
from generator.props.files import NamedProperty
from generator.render.prism import RenderedModel

NO_TRANSLATION = f"{UNSUPPORTED}no exact compact-form translation, and the full model is not built here"


def compact_text(text: str, horizon: int, full_text: str) -> str:
    """The compact-form text the runner checks for a property (for ``G phi`` that is the
    ``F !phi`` whose complement the runner reports: the same model-checking work);
    EngineError when it has none."""
    t = plan(text, full_text, horizon=horizon)
    if t is None:
        raise EngineError(f"{text}: {NO_TRANSLATION}")
    return t.text


QUALITATIVE_ON_FULL = (
    f"{UNSUPPORTED}a bound of 0 or 1 on an unbounded path: this engine would decide it "
    "on the compact form by comparing a float, and the full model is not built here"
)


def _why_not_compact(engine: Any, text: str, full_text: str, horizon: int) -> str | None:
    """None when the compact form answers ``text`` for ``engine`` (engines/compact.py)."""
    t = plan(text, full_text, horizon=horizon)
    if t is None:
        return NO_TRANSLATION
    if t.qualitative_unbounded and not getattr(engine, "qualitative_by_graph", False):
        return QUALITATIVE_ON_FULL
    return None


def check_compact_only(
    engine: Any,
    *,
    full: RenderedModel,
    compact_path: Path,
    horizon: int,
    properties: Sequence[NamedProperty],
    constants: Mapping[str, Any],
    exact: bool = False,
) -> CheckRun:
    """:func:`check_with_compact` on the translatable properties; the others get an error
    result (in their place, the rest unaffected)."""
    why_not = {p.name: _why_not_compact(engine, p.text, full.text, horizon) for p in properties}
    ok = [p for p in properties if why_not[p.name] is None]
    if not ok:
        raise EngineError(f"{compact_path}: {NO_TRANSLATION} (for every property)")
    run = check_with_compact(
        engine,
        full_path=full.path,
        full_text=full.text,
        compact_path=compact_path,
        horizon=horizon,
        properties=ok,
        constants=constants,
        exact=exact,
    )
    results = tuple(
        run.result(p.name) if why_not[p.name] is None else error_result(p, why_not[p.name]) for p in properties
    )
    return dataclasses.replace(run, results=results)
