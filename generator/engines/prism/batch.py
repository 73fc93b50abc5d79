"""PRISM's runs computed ahead, one JVM per model file and many constants.

A cross-checked sweep (``both``) asks PRISM about one point at a time: a JVM start, a parse
and a model build per point, three points per model file in the paper sweep. PRISM sweeps
model constants itself (``-const x=0:2,p=0.5``, :meth:`PrismEngine.check_sweep`), so
``hrc verify`` first asks it once per model file for every point of that file
(:func:`prefetch`, several files in parallel), stores each run in a folder named by
:data:`BATCH_ENV`, and :class:`PrefetchedPrismEngine` -- the sweep's PRISM -- answers a
point from there when it finds exactly that model text, those properties, those constants
and these engine settings; anything else it runs as before. The folder lives for one verify
run (a temporary directory), so a stored run never outlives the inputs it was computed for.
"""

from __future__ import annotations

__all__ = ["BATCH_ENV", "PrefetchedPrismEngine", "Request", "prefetch", "run_key", "stored"]

import dataclasses
import hashlib
import json
import os
import pickle
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from generator.engines.base import CheckRun
from generator.engines.prism.engine import PrismEngine
from generator.props.constants import format_constant_value
from generator.props.files import NamedProperty

BATCH_ENV = "HRC_PRISM_BATCH"
"""Environment variable: the folder of prefetched runs (inherited by sweep workers)."""


def _constants(constants: Mapping[str, object]) -> list[tuple[str, str]]:
    return sorted((k, format_constant_value(v)) for k, v in constants.items())


def run_key(
    engine: PrismEngine, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool
) -> str:
    """Everything a PRISM run depends on: model text, properties (name, text, declarations),
    constants, arithmetic, the engine's settings and PRISM's version."""
    settings = {f.name: repr(getattr(engine, f.name)) for f in dataclasses.fields(engine) if f.compare}
    doc = {
        "model": hashlib.sha256(Path(model).read_bytes()).hexdigest(),
        "properties": [(p.name, p.text, repr(p.declarations)) for p in properties],
        "constants": _constants(constants),
        "exact": exact,
        "engine": settings,
        "version": engine.version(),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _path(folder: Path, key: str) -> Path:
    return folder / f"{key[:32]}.pickle"


def stored(folder: Path, key: str) -> CheckRun | None:
    """The run stored under ``key`` (pickled: the very CheckRun PRISM's call returned, its
    floats and fractions unchanged), or None."""
    path = _path(folder, key)
    if not path.is_file():
        return None
    got_key, run = pickle.loads(path.read_bytes())  # our own file, in our own temporary folder
    return run if got_key == key and isinstance(run, CheckRun) else None


@dataclass(frozen=True)
class Request:
    """One PRISM call the sweep will make (model, properties, constants)."""

    model: Path
    properties: tuple[NamedProperty, ...]
    constants: Mapping[str, object]
    exact: bool


def prefetch(
    folder: Path,
    model: Path,
    properties: Sequence[NamedProperty],
    bindings: Sequence[Mapping[str, object]],
    exact: bool = False,
    engine: PrismEngine | None = None,
) -> int:
    """Run ``properties`` on ``model`` for every binding not stored yet in ONE PRISM call
    (:meth:`PrismEngine.check_sweep`) and store each run under its key; returns the number of
    runs stored. A PRISM failure of the whole call stores nothing (the sweep then asks PRISM
    point by point and records the error as it always did)."""
    engine = engine or PrismEngine()
    keys = [run_key(engine, model, properties, b, exact) for b in bindings]
    todo = [(b, k) for b, k in zip(bindings, keys) if stored(folder, k) is None]
    if not todo:
        return 0
    runs = engine.check_sweep(model=model, properties=properties, bindings=[b for b, _ in todo], exact=exact)
    by_constants = {tuple(_constants(r.constants)): r for r in runs}
    n = 0
    for b, k in todo:
        run = by_constants.get(tuple(_constants(b)))
        if run is None or any(r.timed_out for r in run.results):
            continue  # the batch took longer than one point may: the sweep asks for it alone
        tmp = _path(folder, k).with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps((k, run)))
        tmp.replace(_path(folder, k))
        n += 1
    return n


@dataclass(frozen=True)
class PrefetchedPrismEngine(PrismEngine):
    """:class:`PrismEngine` that answers from the prefetched runs of :data:`BATCH_ENV` when
    it holds this very call, and runs PRISM otherwise (same name, version and settings, so
    records and their keys are those of PrismEngine)."""

    def check(
        self, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool = False
    ) -> CheckRun:
        folder = os.environ.get(BATCH_ENV)
        if folder and Path(folder).is_dir():
            run = stored(Path(folder), run_key(self, model, properties, constants, exact))
            if run is not None:
                return run
        return super().check(model=model, properties=properties, constants=constants, exact=exact)
