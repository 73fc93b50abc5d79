"""Answers kept on disk by what they depend on (results/cache/<kind>/<key>.json).

The key is the SHA-256 of the kind, :func:`generator.code_digest` (every Python source of the
package: an answer of other code is recomputed, never reused) and the caller's parts (model
and property texts, parameters, seeds, engine versions). A file that does not read back is
recomputed; ``force`` recomputes and overwrites; ``keep`` says whether an answer may be kept
(an engine error or a failed check is recomputed next time, not replayed).
"""

from __future__ import annotations

__all__ = ["cached_at", "cached_json", "json_key"]

import hashlib
import json
from pathlib import Path
from typing import Any, Callable, Sequence, TypeVar

from generator import code_digest
from generator.paths import CACHE

T = TypeVar("T")


def json_key(kind: str, parts: Sequence[Any]) -> str:
    blob = json.dumps([kind, code_digest(), *parts], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def cached_json(
    kind: str,
    parts: Sequence[Any],
    compute: Callable[[], T],
    *,
    dump: Callable[[T], Any],
    load: Callable[[Any], T],
    keep: Callable[[T], bool] = lambda _: True,
    force: bool = False,
    folder: Path | None = CACHE,
) -> T:
    """``compute()``, or its answer from an earlier run with the same key."""
    if folder is None:
        return compute()
    path = folder / kind / f"{json_key(kind, parts)}.json"
    return cached_at(path, compute, dump=dump, load=load, keep=keep, force=force)


def cached_at(
    path: Path,
    compute: Callable[[], T],
    *,
    dump: Callable[[T], Any],
    load: Callable[[Any], T],
    keep: Callable[[T], bool] = lambda _: True,
    force: bool = False,
) -> T:
    """``compute()`` kept in the JSON file ``path`` (written atomically), read back from it
    when it is there and loads; for callers that name their files themselves."""
    if not force and path.exists():
        try:
            return load(json.loads(path.read_text()))
        except (ValueError, KeyError, TypeError):
            pass  # unreadable or of another shape: recomputed below
    out = compute()
    if keep(out):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{id(out)}.tmp")
        tmp.write_text(json.dumps(dump(out), sort_keys=True))
        tmp.replace(path)
    return out
