"""The compact fast path for the studies, whose full DTMC is too large to build (1,000
rounds is about 7 million states): every property must translate exactly to the compact
form (engines/compact.py); one that does not is an error, never a value from the wrong model."""

from __future__ import annotations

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


def check_compact_only(engine: Any, *, full: RenderedModel, compact_path: Path, horizon: int,
                       properties: Sequence[NamedProperty], constants: Mapping[str, Any],
                       exact: bool = False) -> CheckRun:
    """:func:`check_with_compact` on the translatable properties; the others get an error
    result (in their place, the rest unaffected)."""
    ok = [p for p in properties if plan(p.text, full.text, horizon=horizon) is not None]
    if not ok:
        raise EngineError(f"{compact_path}: {NO_TRANSLATION} (for every property)")
    run = check_with_compact(engine, full_path=full.path, full_text=full.text, compact_path=compact_path,
                             horizon=horizon, properties=ok, constants=constants, exact=exact)
    done = {p.name for p in ok}
    results = tuple(run.result(p.name) if p.name in done else error_result(p, NO_TRANSLATION)
                    for p in properties)
    return dataclasses.replace(run, results=results)
