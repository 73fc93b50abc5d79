"""A sweep point's record key and its cached record (shared by the sweep runner and the
cross-check's planning in verify, which must know which points the sweep will compute)."""

from __future__ import annotations

__all__ = ["cached_record", "record_key"]

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from generator import code_digest
from generator.errors import HrcError
from generator.pipeline.records import Record, read_record


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def record_key(
    spec: Any, text: str, compact: Any, props: Sequence[Any], checkers: Sequence[Any], constants: Mapping[str, Any]
) -> str:
    """Everything a point's answers depend on: code, model and compact texts, properties,
    engines and their versions, constants (and the simulation's paths and seed)."""
    return _sha(
        json.dumps(
            {
                "code": code_digest(),
                "sim": [spec.sim_paths, spec.sim_seed] if any(c.statistical for c in checkers) else None,
                "exact": spec.exact,
                "model": _sha(text),
                "compact": compact and _sha(compact.text),
                "props": [p.text for p in props],
                "names": [p.name for p in props],
                "engines": [(c.name, c.version()) for c in checkers],
                "constants": constants,
            },
            sort_keys=True,
        )
    )


def _timed_out(record: Record) -> bool:
    """A record with a property that ran out of its time budget is recomputed, not reused."""
    return any(r.timed_out for run in record.runs for r in run.results)


def cached_record(rec_path: Path, key: str) -> Record | None:
    """The ok record at ``rec_path`` if it has this key and no timed-out answer, else None
    (missing, corrupted, another key, an error record)."""
    if not rec_path.exists():
        return None
    try:
        old = read_record(rec_path)
    except HrcError:
        return None  # corrupted: recompute
    return old if old.key == key and old.ok and not _timed_out(old) else None
