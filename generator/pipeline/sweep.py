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

import dataclasses
import hashlib
import itertools
import json
import os
import platform
import sys
import time
import tomllib
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

from tqdm import tqdm

from generator import __version__
from generator.errors import HrcError, SweepError
from generator.model.params import DEFAULT_PARAMS, Params, load_params
from generator.render.prism import COMPACT, MODELS, ROOT, horizon_steps, model_filename, render_model
from generator.model.game import GameTables, build_tables
from generator.engines.compact import check_with_compact
from generator.props.pctl import bound_of

from generator.paths import DEFAULT_SWEEP, PROPERTIES, RESULTS  # noqa: E402
STRATEGY_NAMES = {0: "no-trust", 1: "single-round", 2: "multi-round"}


@dataclass(frozen=True)
class SweepSpec:
    name: str
    source: Path
    engine: str
    params_file: Path
    property_files: tuple[Path, ...]
    robots: tuple[str, ...]
    design_mixes: tuple[float, ...]
    xs: tuple[int, ...]
    ps: tuple[float, ...] | None            # None: p = design mix
    overrides: tuple[tuple[str, tuple[Any, ...]], ...]
    design: str = "cartesian"               # or "one-at-a-time" (see points())
    sim_paths: int = 10000                  # engine "sim": paths per point
    sim_seed: int = 1                       # engine "sim": seed
    exact: bool = False                     # exact rational arithmetic (storm, prism -exact)


DESIGNS = ("cartesian", "one-at-a-time")
ENGINES = ("storm", "prism", "both", "sim")   # "both": storm and prism, cross-checked


@dataclass(frozen=True)
class Point:
    robot: str
    design_mix: float
    x: int
    p: float
    overrides: tuple[tuple[str, Any], ...]

    def label(self) -> str:
        extra = "".join(f",{k}={v}" for k, v in self.overrides)
        return f"robot={self.robot},design={self.design_mix:g},x={self.x},p={self.p:g}{extra}"


def load_sweep(path: Path | None = None) -> SweepSpec:
    src = Path(path) if path else DEFAULT_SWEEP
    try:
        raw = tomllib.loads(src.read_text())
    except OSError as exc:
        raise SweepError(f"{src}: cannot read sweep file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{src}: TOML syntax error: {exc}") from None

    def need(table: dict, key: str, where: str) -> Any:
        if key not in table:
            raise SweepError(f"{src}: missing key '{where}.{key}'")
        return table[key]

    for top in raw:
        if top not in ("sweep", "grid"):
            raise SweepError(f"{src}: unknown table '{top}'; expected [sweep] and [grid]")
    sw, grid = need(raw, "sweep", "<file>"), need(raw, "grid", "<file>")
    allowed = {"sweep": {"name", "engine", "params", "properties", "paths", "seed", "exact"},
               "grid": {"robot", "design_mix", "x", "p", "params", "design"}}
    for tname, table in (("sweep", sw), ("grid", grid)):
        for k in table:
            if k not in allowed[tname]:
                raise SweepError(f"{src}: unknown key '{tname}.{k}'; expected {sorted(allowed[tname])}")
    engine = sw.get("engine", "storm")
    if engine not in ENGINES:
        raise SweepError(f"{src}: key 'sweep.engine': expected storm, prism, both or sim, "
                         f"got {engine!r}")
    sim_paths, sim_seed = sw.get("paths", 10000), sw.get("seed", 1)
    if not isinstance(sim_paths, int) or isinstance(sim_paths, bool) or sim_paths < 2:
        raise SweepError(f"{src}: key 'sweep.paths': expected an integer >= 2, got {sim_paths!r}")
    if not isinstance(sim_seed, int) or isinstance(sim_seed, bool):
        raise SweepError(f"{src}: key 'sweep.seed': expected an integer, got {sim_seed!r}")
    exact = sw.get("exact", False)
    if not isinstance(exact, bool):
        raise SweepError(f"{src}: key 'sweep.exact': expected true or false, got {exact!r}")
    params_file = (src.parent / sw.get("params", str(DEFAULT_PARAMS))).resolve()
    props = tuple((PROPERTIES / f) for f in need(sw, "properties", "sweep"))
    for f in props:
        if not f.exists():
            raise SweepError(f"{src}: key 'sweep.properties': no file {f}")
    xs = tuple(int(v) for v in need(grid, "x", "grid"))
    if any(v not in STRATEGY_NAMES for v in xs):
        raise SweepError(f"{src}: key 'grid.x': expected values in 0, 1, 2, got {xs}")
    p_raw = grid.get("p", "design_mix")
    if p_raw == "design_mix":
        ps = None
    elif isinstance(p_raw, list) and all(isinstance(v, (int, float)) and 0 <= v <= 1 for v in p_raw):
        ps = tuple(float(v) for v in p_raw)
    else:
        raise SweepError(f"{src}: key 'grid.p': expected \"design_mix\" or a list of probabilities")
    over = grid.get("params", {})
    overrides = tuple((k, tuple(v if isinstance(v, list) else [v])) for k, v in sorted(over.items()))
    design = grid.get("design", "cartesian")
    if design not in DESIGNS:
        raise SweepError(f"{src}: key 'grid.design': expected \"cartesian\" or "
                         f"\"one-at-a-time\", got {design!r}")
    return SweepSpec(str(sw.get("name", src.stem)), src, engine, params_file, props,
                     tuple(need(grid, "robot", "grid")),
                     tuple(float(v) for v in need(grid, "design_mix", "grid")), xs, ps, overrides,
                     design, sim_paths, sim_seed, exact)


def points(spec: SweepSpec) -> list[Point]:
    out = []
    if spec.design == "one-at-a-time":
        combos = _one_at_a_time(spec)
    else:
        keys = [k for k, _ in spec.overrides]
        combos = [tuple(zip(keys, c)) for c in
                  itertools.product(*[vals for _, vals in spec.overrides])] or [()]
    for ov in combos:
        for robot in spec.robots:
            for dm in spec.design_mixes:
                for x in spec.xs:
                    for p in (spec.ps if spec.ps is not None else (dm,)):
                        out.append(Point(robot, dm, x, p, ov))
    return out


_NO_DEFAULT = object()


def _file_value(params_file: Path, dotted: str) -> Any:
    """The value of a dotted key in the parameter file (``_NO_DEFAULT`` if it has none)."""
    try:
        node: Any = tomllib.loads(params_file.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return _NO_DEFAULT
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return _NO_DEFAULT
        node = node[part]
    return node


def _one_at_a_time(spec: SweepSpec) -> list[tuple[tuple[str, Any], ...]]:
    """Override sets of a one-at-a-time design, baseline first.

    Keys with one value are fixed (in every set). The baseline has only the fixed keys; then,
    for each key with several values in file order, one set per value with that key changed
    and every other varied key at the parameter file's value. A listed value equal to the
    file's value is the baseline itself and is not repeated.
    """
    fixed = [(k, vals[0]) for k, vals in spec.overrides if len(vals) == 1]
    out = [tuple(fixed)]
    for k, vals in spec.overrides:
        if len(vals) == 1:
            continue
        default = _file_value(spec.params_file, k)
        for v in vals:
            if v == default:
                continue
            out.append(tuple(sorted(fixed + [(k, v)])))
    return list(dict.fromkeys(out))


def parameter_defaults(spec: SweepSpec) -> dict[str, Any]:
    """The parameter file's value of each key the sweep varies (keys with several values
    and a value in the file)."""
    out = {k: _file_value(spec.params_file, k) for k, vals in spec.overrides if len(vals) > 1}
    return {k: v for k, v in out.items() if v is not _NO_DEFAULT}


def params_for(spec: SweepSpec, point: Point) -> Params:
    """The parameters of one point: the sweep's file with the point's overrides applied."""
    params = load_params(spec.params_file)
    for k, v in point.overrides:
        params = params.replace(k, v)
    return params


def _cached_render(tables: GameTables, form: str, design_mix: float) -> tuple[Path, str]:
    """Render a model into results/cache/models/<name>_<sha16>.<ext> (written once)."""
    rendered = render_model(tables, form, design_mix)
    ext = ".compact.pm" if form == COMPACT else ".pm"
    digest = hashlib.sha256(rendered.text.encode()).hexdigest()[:16]
    path = RESULTS / "cache" / "models" / f"{rendered.path.name[:-len(ext)]}_{digest}{ext}"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists():
        _atomic_write(path, rendered.text)
    return path, rendered.text


def model_text_for(spec: SweepSpec, point: Point, tables: GameTables) -> tuple[Path, str]:
    """The DTMC file of a point: the committed one, or a render with the overrides."""
    if not point.overrides and spec.params_file == DEFAULT_PARAMS.resolve():
        path = MODELS / model_filename("dtmc", point.robot, point.design_mix)
        if path.exists():
            return path, path.read_text()
    return _cached_render(tables, "dtmc", point.design_mix)


def _simulated_run(spec: SweepSpec, point: Point, tables: GameTables, props: Sequence[Any],
                   constants: dict[str, Any], eng: Any) -> Any:
    from generator.engines.base import CheckRun
    from generator.engines.sim import simulate_properties
    from generator.model.strategies import strategy

    table = strategy(tables, STRATEGY_NAMES[point.x], point.design_mix)
    t0 = time.perf_counter()
    results = simulate_properties(tables, table, task_mix=point.p, properties=props,
                                  paths=spec.sim_paths, seed=spec.sim_seed)
    return CheckRun(engine="sim", engine_version=eng.version(), constants=constants,
                    states=None, transitions=None, choices=None, observations=None,
                    build_seconds=0.0, results=tuple(results), model_type="DTMC (simulated)",
                    notes=(f"statistical: {spec.sim_paths} paths, seed {spec.sim_seed}, "
                           f"{time.perf_counter() - t0:.2f} s",))


def compact_model_for(point: Point, tables: GameTables) -> tuple[Path, str, int]:
    """The compact form of a point's DTMC (generator/compact.py), rendered into the cache."""
    path, text = _cached_render(tables, COMPACT, point.design_mix)
    return path, text, horizon_steps(tables.params.rounds)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _checksum(record: dict[str, Any]) -> str:
    body = {k: v for k, v in record.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class SimulationEngineRef:
    """Marker for the statistical engine (generator/engines/sim.py): it simulates the game
    from the point's tables and strategy instead of reading the model file."""

    name: str = "sim"

    def version(self) -> str:
        import numpy

        return f"hrc-sim {__version__} (numpy {numpy.__version__})"


def _engines(name: str) -> list[Any]:
    from generator.engines.storm import StormEngine

    if name == "storm":
        return [StormEngine()]
    if name == "sim":
        return [SimulationEngineRef()]
    from generator.engines.prism import PrismEngine

    prism = PrismEngine()
    if not prism.available():
        from generator.errors import EngineUnavailable
        raise EngineUnavailable(prism.unavailable_reason())
    return [prism] if name == "prism" else [StormEngine(), prism]


def value_properties(props: Sequence[Any]) -> list[Any]:
    """For each bounded property, the same formula with =? (named <name>__value)."""
    out = []
    for p in props:
        b = bound_of(p.text)
        if b:
            out.append(dataclasses.replace(p, name=f"{p.name}__value", text=b[2], results=()))
    return out


def run_point(spec: SweepSpec, point: Point, out_dir: Path, force: bool = False) -> dict[str, Any]:
    """Check one point (or reuse its cached record) and write its record."""
    from generator.props.files import read_properties

    t0 = time.perf_counter()
    base: dict[str, Any] = {"sweep": spec.name, "point": {
        "robot": point.robot, "design_mix": point.design_mix, "x": point.x,
        "strategy": STRATEGY_NAMES[point.x], "p": point.p,
        "overrides": {k: v for k, v in point.overrides}}, "toolkit_version": __version__}
    try:
        params = params_for(spec, point)
        tables = build_tables(params, point.robot)
        path, text = model_text_for(spec, point, tables)
        props = [p for f in spec.property_files for p in read_properties(path=f)]
        props += value_properties(props)
        engines = _engines(spec.engine)
        constants = {"x": point.x, "p": point.p}
        compact = (compact_model_for(point, tables)
                   if any(e.name == "storm" for e in engines) else None)
        key_src = json.dumps({"sim": [spec.sim_paths, spec.sim_seed] if spec.engine == "sim" else None,
                              "exact": spec.exact,
                              "model": hashlib.sha256(text.encode()).hexdigest(),
                              "compact": compact and hashlib.sha256(compact[1].encode()).hexdigest(),
                              "props": [p.text for p in props], "names": [p.name for p in props],
                              "engines": [(e.name, e.version()) for e in engines],
                              "constants": constants}, sort_keys=True)
        key = hashlib.sha256(key_src.encode()).hexdigest()
        rec_path = out_dir / f"{key[:24]}.json"
        if not force and rec_path.exists():
            try:
                old = json.loads(rec_path.read_text())
                if old.get("key") == key and old.get("checksum") == _checksum(old) \
                        and old.get("status") == "ok":
                    old["cached"] = True
                    return old
            except (json.JSONDecodeError, OSError):
                pass  # corrupted: recompute
        runs = []
        for eng in engines:
            if eng.name == "sim":
                runs.append(_simulated_run(spec, point, tables, props, constants, eng))
            elif eng.name == "storm" and compact is not None:
                runs.append(check_with_compact(eng, full_path=path, full_text=text,
                                               compact_path=compact[0], horizon=compact[2],
                                               properties=props, constants=constants,
                                               exact=spec.exact))
            else:  # other engines check the full model: an independent cross-check
                runs.append(eng.check(model=path, properties=props, constants=constants,
                                      exact=spec.exact))
        if len(runs) == 2:
            from generator.engines.crosscheck import assert_runs_agree
            assert_runs_agree(runs[0], runs[1], model=path)
        from generator.engines.base import run_to_json
        record = {**base, "key": key, "status": "ok", "error": None,
                  "params_digest": params.digest(), "params_file": str(spec.params_file.name),
                  "model": {"path": str(path.relative_to(ROOT)) if path.is_relative_to(ROOT)
                            else str(path), "sha256": hashlib.sha256(text.encode()).hexdigest()},
                  "runs": [run_to_json(r) for r in runs],
                  "properties": {p.name: p.text for p in props},
                  "seconds": time.perf_counter() - t0,
                  "machine": platform.node(), "created": datetime.now(timezone.utc).isoformat()}
    except HrcError as exc:
        record = {**base, "key": None, "status": "error", "error": str(exc),
                  "seconds": time.perf_counter() - t0}
        key = hashlib.sha256(json.dumps(base, sort_keys=True).encode()).hexdigest()
        rec_path = out_dir / f"error_{key[:24]}.json"
    except Exception as exc:  # a crash in one point must not lose the others
        record = {**base, "key": None, "status": "error", "error": f"{type(exc).__name__}: {exc}",
                  "seconds": time.perf_counter() - t0}
        key = hashlib.sha256(json.dumps(base, sort_keys=True).encode()).hexdigest()
        rec_path = out_dir / f"error_{key[:24]}.json"
    record["checksum"] = _checksum(record)
    out_dir.mkdir(parents=True, exist_ok=True)
    _atomic_write(rec_path, json.dumps(record, indent=1, sort_keys=True))
    if record["status"] == "ok":  # a stale error record of this point is obsolete now
        stale_err = out_dir / ("error_" + hashlib.sha256(
            json.dumps(base, sort_keys=True).encode()).hexdigest()[:24] + ".json")
        stale_err.unlink(missing_ok=True)
    return record


def run_sweep(spec: SweepSpec, *, results: Path = RESULTS, jobs: int = 1, force: bool = False,
              progress: bool = True, executor: str = "local", scheduler: str | None = None,
              retries: int | None = None, point_fn: Any = None) -> list[dict[str, Any]]:
    """Run every point of ``spec``; return its records in grid order.

    ``executor`` "local" (``jobs`` processes) or "dask" (a LocalCluster of ``jobs`` workers,
    or the cluster at ``scheduler``), see :mod:`generator.pipeline.executors`. Points whose task never
    finished come back as error records with ``"missing": True`` (not written to disk; see
    :func:`missing_labels`); every finished record is returned and on disk.
    ``point_fn`` replaces :func:`run_point` (same signature; tests).
    """
    from generator.pipeline.executors import DEFAULT_RETRIES, execute

    out_dir = results / "records" / spec.name
    out_dir.mkdir(parents=True, exist_ok=True)
    pts = points(spec)
    fn = point_fn or run_point
    records: list[dict[str, Any]] = []
    # in a log (no terminal) a few updates are enough
    bar = tqdm(total=len(pts), desc=f"sweep {spec.name}", unit="pt", disable=not progress,
               mininterval=0.1 if sys.stderr.isatty() else 15.0)
    try:
        for out in execute(executor, fn, spec, pts, out_dir, force, jobs=jobs,
                           scheduler=scheduler,
                           retries=DEFAULT_RETRIES if retries is None else retries):
            records.append(out.record if out.record is not None
                           else _missing_record(spec, out.point, out.failure or "unknown"))
            bar.update()
    finally:
        bar.close()
    order = {pt.label(): i for i, pt in enumerate(pts)}
    records.sort(key=lambda r: order.get(record_label(r), 1 << 30))
    return records


def _missing_record(spec: SweepSpec, pt: Point, reason: str) -> dict[str, Any]:
    return {"sweep": spec.name, "point": {
        "robot": pt.robot, "design_mix": pt.design_mix, "x": pt.x,
        "strategy": STRATEGY_NAMES.get(pt.x, str(pt.x)), "p": pt.p,
        "overrides": {k: v for k, v in pt.overrides}}, "toolkit_version": __version__,
        "key": None, "status": "error", "missing": True, "error": f"missing: {reason}"}


def missing_labels(records: Sequence[dict[str, Any]]) -> list[str]:
    """Labels of the points whose task never finished (no record was written)."""
    return [record_label(r) for r in records if r.get("missing")]


def record_label(rec: dict[str, Any]) -> str:
    """The label of a record's point (:meth:`Point.label`)."""
    pt = rec["point"]
    ov = tuple(sorted(pt.get("overrides", {}).items()))
    return Point(pt["robot"], pt["design_mix"], pt["x"], pt["p"], ov).label()


def load_records(results: Path, name: str, spec: SweepSpec | None = None
                 ) -> list[dict[str, Any]]:
    """The records on disk of sweep ``name``: for each point the newest record (the cache
    also keeps records of earlier model versions), restricted to the points of ``spec``
    when given, in grid order."""
    newest: dict[str, tuple[float, dict[str, Any]]] = {}
    for f in (results / "records" / name).glob("*.json"):
        try:
            rec = json.loads(f.read_text())
            label = record_label(rec)
        except (json.JSONDecodeError, KeyError, TypeError, OSError):
            continue
        mtime = f.stat().st_mtime
        if label not in newest or mtime > newest[label][0]:
            newest[label] = (mtime, rec)
    if spec is None:
        return [rec for _, (_, rec) in sorted(newest.items())]
    return [newest[pt.label()][1] for pt in points(spec) if pt.label() in newest]
