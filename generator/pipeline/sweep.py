"""Sweeps: a grid over robots, design mixes, strategies, task mixes and any core-model
parameter, each point checked by an engine and written as one self-describing JSON record.

* A point that fails becomes an error record; the others go on.
* Records are written atomically (temp file + rename) as soon as a point finishes, so an
  interrupted sweep keeps what it finished.
* A record is reused when its key -- the SHA-256 of model text, property texts, engine and
  version, constants -- is unchanged and its own checksum verifies; a corrupted record is
  detected and recomputed. ``--force`` recomputes everything.
* Points run in local processes (``--jobs``) or on a Dask cluster (``--executor dask``,
  :mod:`generator.pipeline.executors`); the records are the same. A point whose task never finished
  (its worker died and was not retried successfully) is reported by label as missing.
* ``[grid] design``: ``"cartesian"`` (default) sweeps the full product of ``[grid.params]``;
  ``"one-at-a-time"`` varies one parameter at a time, the others at the parameter file's
  values (keys with a single value, e.g. ``"game.rounds" = [20]``, apply to every point).
"""

from __future__ import annotations

__all__ = [
    "DESIGNS",
    "ENGINES",
    "REFERENCE_MODES",
    "SweepSpec",
    "compact_model_for",
    "load_records",
    "load_sweep",
    "missing_labels",
    "model_text_for",
    "parameter_defaults",
    "params_for",
    "points",
    "prepare_point",
    "reference_mode",
    "run_point",
    "run_sweep",
    "value_properties",
    "with_engine",
]

import contextlib
import dataclasses
import hashlib
import json
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from tqdm import tqdm

from generator import __version__
from generator.engines.crosscheck import compare_runs
from generator.engines.registry import CompactForm, PointModel, point_checkers
from generator.errors import HrcError
from generator.model.game import GameTables, build_tables
from generator.model.params import Params
from generator.paths import DEFAULT_PARAMS, MODELS, RESULTS, ROOT
from generator.pipeline.executors import DEFAULT_RETRIES, execute
from generator.pipeline.records import (
    ERROR,
    OK,
    ModelRef,
    Point,
    Record,
    atomic_write_text,
    load_records as _load_records,
    now,
    write_record,
)
from generator.props.files import read_properties
from generator.props.pctl import bound_of
from generator.pipeline.point_key import cached_record, record_key
from generator.pipeline.sweep_spec import (
    DESIGNS,
    ENGINES,
    REFERENCE_MODES,
    SweepSpec,
    load_sweep,
    parameter_defaults,
    params_for,
    points,
    reference_mode,
    with_engine,
)
from generator.pipeline.progress import reporting, watching
from generator.render.prism import COMPACT, horizon_steps, model_filename, render_model


_RENDERED: dict[tuple[Any, ...], Any] = {}
_TABLES: dict[tuple[str, str], GameTables] = {}


def _tables(params: Params, robot: str) -> GameTables:
    """The game tables of a point, one object per parameter set and robot in a process: its
    cached trust matrices, strategies and estimator (most of a render) then serve every
    design mix and strategy of the robot (10.8 instead of 17.6 ms per render)."""
    key = (params.digest(), robot)
    if key not in _TABLES:
        if len(_TABLES) > 8:
            _TABLES.clear()
        _TABLES[key] = build_tables(params, robot)
    return _TABLES[key]


def _cached_render(tables: GameTables, form: str, design_mix: float) -> tuple[Path, str]:
    """Render a model into results/cache/models/<name>_<sha16>.<ext> (written once); the text
    is kept per process for the points that share it (one model, three strategies)."""
    key = (tables.params.digest(), tables.robot.name, form, design_mix)
    if key not in _RENDERED:
        if len(_RENDERED) > 8:
            _RENDERED.clear()
        _RENDERED[key] = render_model(tables, form, design_mix)
    rendered = _RENDERED[key]
    ext = ".compact.pm" if form == COMPACT else ".pm"
    digest = hashlib.sha256(rendered.text.encode()).hexdigest()[:16]
    path = RESULTS / "cache" / "models" / f"{rendered.path.name[: -len(ext)]}_{digest}{ext}"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists():
        atomic_write_text(path, rendered.text)
    return path, rendered.text


def model_text_for(spec: SweepSpec, point: Point, tables: GameTables) -> tuple[Path, str]:
    """The DTMC file of a point: the committed one, or a render with the overrides."""
    if not point.overrides and spec.params_file == DEFAULT_PARAMS.resolve():
        path = MODELS / model_filename("dtmc", point.robot, point.design_mix)
        if path.exists():
            return path, path.read_text()
    return _cached_render(tables, "dtmc", point.design_mix)


def compact_model_for(point: Point, tables: GameTables) -> CompactForm:
    """The compact form of a point's DTMC (generator/engines/compact.py), rendered into the cache."""
    path, text = _cached_render(tables, COMPACT, point.design_mix)
    return CompactForm(path, text, horizon_steps(tables.params.rounds))


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _error_path(out_dir: Path, spec: SweepSpec, point: Point) -> Path:
    """Where a point's error record goes (one per point, whatever the model version)."""
    base = {"sweep": spec.name, "point": point.to_json(), "toolkit_version": __version__}
    return out_dir / f"error_{_sha(json.dumps(base, sort_keys=True))[:24]}.json"


def value_properties(props: Sequence[Any]) -> list[Any]:
    """For each bounded property, the same formula with =? (named <name>__value)."""
    out = []
    for p in props:
        b = bound_of(p.text)
        if b:
            out.append(dataclasses.replace(p, name=f"{p.name}__value", text=b[2], results=()))
    return out


@dataclass(frozen=True)
class PreparedPoint:
    """What checking one point needs: its parameters, model, properties and record key."""

    params: Any
    path: Path
    text: str
    props: tuple[Any, ...]
    key: str
    task: PointModel


def prepare_point(spec: SweepSpec, point: Point, checkers: Sequence[Any]) -> PreparedPoint:
    """The point as ``checkers`` see it (for run_point and pipeline/prism_batch.py's plan)."""
    params = params_for(spec, point)
    tables = _tables(params, point.robot)
    path, text = model_text_for(spec, point, tables)
    props = [p for f in spec.property_files for p in read_properties(path=f)]
    props += value_properties(props)
    constants = {"x": point.x, "p": point.p}
    # storm and prism both check the compact form (the runner's model; the translation is
    # exact and tested on its own), so that a cross-check compares engines on one model
    compact = compact_model_for(point, tables) if any(c.uses_compact for c in checkers) else None
    key = record_key(spec, text, compact, props, checkers, constants)
    task = PointModel(
        model=path,
        model_text=text,
        properties=tuple(props),
        constants=constants,
        exact=spec.exact,
        tables=tables,
        strategy=point.strategy,
        design_mix=point.design_mix,
        task_mix=point.p,
        compact=compact,
        sim_paths=spec.sim_paths,
        sim_seed=spec.sim_seed,
        budget=spec.budget,
    )
    return PreparedPoint(params, path, text, tuple(props), key, task)


def run_point(spec: SweepSpec, point: Point, out_dir: Path, force: bool = False) -> Record:
    """Check one point (or reuse its cached record) and write its record."""
    t0 = time.perf_counter()
    try:
        checkers = point_checkers(spec.engine, reference_mode(spec))
        prep = prepare_point(spec, point, checkers)
        params, path, text, props, key, task = prep.params, prep.path, prep.text, prep.props, prep.key, prep.task
        rec_path = out_dir / f"{key[:24]}.json"
        old = None if force else cached_record(rec_path, key)
        if old is not None:
            # same answers; the record now belongs to this sweep's parameter file
            # (a copy with equal values has the same key but another name)
            return dataclasses.replace(old, cached=True, params_file=str(spec.params_file.name))
        with reporting(out_dir, point.label()):
            runs = tuple(c.check_point(task) for c in checkers)
        # every other engine against the primary; both runs and the comparisons stay in the
        # record, a mismatch makes it an error record naming the property and both values
        outcomes = [compare_runs({runs[0].engine: [runs[0]], other.engine: [other]}) for other in runs[1:]]
        bad = next((o for o in outcomes if not o.ok), None)
        record = Record(
            sweep=spec.name,
            point=point,
            status=OK if bad is None else ERROR,
            toolkit_version=__version__,
            key=key,
            error=bad.message(path.name) if bad else None,
            runs=runs,
            cross_check=tuple(c for o in outcomes for c in o.comparisons),
            model=ModelRef(str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path), _sha(text)),
            params_digest=params.digest(),
            params_file=str(spec.params_file.name),
            properties={p.name: p.text for p in props},
            seconds=time.perf_counter() - t0,
            machine=platform.node(),
            created=now(),
        )
    except Exception as exc:  # a crash in one point must not lose the others
        message = str(exc) if isinstance(exc, HrcError) else f"{type(exc).__name__}: {exc}"
        record = Record(
            sweep=spec.name,
            point=point,
            status=ERROR,
            toolkit_version=__version__,
            error=message,
            seconds=time.perf_counter() - t0,
            created=now(),
            params_file=str(spec.params_file.name),
        )
        rec_path = _error_path(out_dir, spec, point)
    record = write_record(rec_path, record)
    if record.ok:  # a stale error record of this point is obsolete now
        _error_path(out_dir, spec, point).unlink(missing_ok=True)
    return record


def run_sweep(
    spec: SweepSpec,
    *,
    results: Path = RESULTS,
    jobs: int = 1,
    force: bool = False,
    progress: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
    retries: int | None = None,
    point_fn: Any = None,
) -> list[Record]:
    """Run every point of ``spec``; return its records in grid order.

    ``executor`` "local" (``jobs`` processes) or "dask" (a LocalCluster of ``jobs`` workers,
    or the cluster at ``scheduler``), see :mod:`generator.pipeline.executors`. Points whose
    task never finished come back as error records with ``missing`` set (not written to
    disk; see :func:`missing_labels`); every finished record is returned and on disk.
    ``point_fn`` replaces :func:`run_point` (same signature; tests).
    """
    out_dir = results / "records" / spec.name
    out_dir.mkdir(parents=True, exist_ok=True)
    pts = points(spec)
    fn = point_fn or run_point
    records: list[Record] = []
    # in a log (no terminal) a few updates are enough
    bar = tqdm(
        total=len(pts),
        desc=f"sweep {spec.name}",
        unit="pt",
        disable=not progress,
        mininterval=0.1 if sys.stderr.isatty() else 15.0,
    )
    try:
        # closing: an interrupt stops the workers here, not when the traceback is freed
        with (
            watching(out_dir, bar) if progress else contextlib.nullcontext(),
            contextlib.closing(
                execute(
                    executor,
                    fn,
                    spec,
                    pts,
                    out_dir,
                    force,
                    jobs=jobs,
                    scheduler=scheduler,
                    retries=DEFAULT_RETRIES if retries is None else retries,
                )
            ) as outcomes,
        ):
            for out in outcomes:
                records.append(
                    out.record
                    or _written_record(spec, out.point, out_dir)
                    or _missing_record(spec, out.point, out.failure or "unknown")
                )
                bar.update()
    finally:
        bar.close()
    order = {pt.label(): i for i, pt in enumerate(pts)}
    records.sort(key=lambda r: order.get(r.label, 1 << 30))
    return records


def _written_record(spec: SweepSpec, pt: Point, out_dir: Path) -> Record | None:
    """The record of a point whose task did not come back although its worker wrote it
    (a pool broken by another worker's death), if it is on disk and verifies."""
    try:
        prep = prepare_point(spec, pt, point_checkers(spec.engine, reference_mode(spec)))
    except HrcError:
        return None
    return cached_record(out_dir / f"{prep.key[:24]}.json", prep.key)


def _missing_record(spec: SweepSpec, pt: Point, reason: str) -> Record:
    return Record(
        sweep=spec.name,
        point=pt,
        status=ERROR,
        toolkit_version=__version__,
        error=f"missing: {reason}",
        missing=True,
        params_file=str(spec.params_file.name),
    )


def missing_labels(records: Sequence[Record]) -> list[str]:
    """Labels of the points whose task never finished (no record was written)."""
    return [r.label for r in records if r.missing]


def load_records(results: Path, name: str, spec: SweepSpec | None = None) -> list[Record]:
    """The records on disk of sweep ``name``: for each point the newest record (by its
    ``created`` time; the cache also keeps records of earlier model versions), restricted
    to the points of ``spec`` when given, in grid order."""
    return _load_records(results / "records" / name, points(spec) if spec else None)
