"""A sweep file (``[sweep]``, ``[grid]``, TOML) read into a :class:`SweepSpec`, its points,
and each point's parameters. What runs them is :mod:`generator.pipeline.sweep`.

* ``[grid] design``: ``"cartesian"`` (default) sweeps the full product of ``[grid.params]``;
  ``"one-at-a-time"`` varies one parameter at a time, the others at the parameter file's
  values (keys with a single value, e.g. ``"game.rounds" = [20]``, apply to every point).
* ``[sweep] reference``: which batched values Storm checks again per property
  (:func:`reference_mode`).
"""

from __future__ import annotations

__all__ = [
    "DESIGNS",
    "ENGINES",
    "REFERENCE_MODES",
    "SweepSpec",
    "load_sweep",
    "parameter_defaults",
    "params_for",
    "points",
    "reference_mode",
    "with_engine",
]

import dataclasses
import itertools
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.engines.registry import CHOICES, REFERENCE_MODES
from generator.errors import SweepError
from generator.model.params import Params, load_params
from generator.model.vocabulary import STRATEGIES
from generator.paths import DEFAULT_PARAMS, DEFAULT_SWEEP, PROPERTIES
from generator.pipeline.records import Point
from generator.tolerances import ENGINE_TIME_BUDGET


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
    ps: tuple[float, ...] | None  # None: p = design mix
    overrides: tuple[tuple[str, tuple[Any, ...]], ...]
    design: str = "cartesian"  # or "one-at-a-time" (see points())
    sim_paths: int = 10000  # engine "sim": paths per point
    sim_seed: int = 1  # engine "sim": seed
    exact: bool = False  # exact rational arithmetic (storm, prism -exact)
    budget: float = ENGINE_TIME_BUDGET  # seconds an engine may spend on one property
    reference: str | None = None  # none | sample | all; None: sample with engine both (reference_mode)


DESIGNS = ("cartesian", "one-at-a-time")
ENGINES = tuple(CHOICES)  # storm, prism, both (cross-checked), sim, forward (engines/registry.py)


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
    allowed = {
        "sweep": {"name", "engine", "params", "properties", "paths", "seed", "exact", "budget", "reference"},
        "grid": {"robot", "design_mix", "x", "p", "params", "design"},
    }
    for tname, table in (("sweep", sw), ("grid", grid)):
        for k in table:
            if k not in allowed[tname]:
                raise SweepError(f"{src}: unknown key '{tname}.{k}'; expected {sorted(allowed[tname])}")
    engine = sw.get("engine", "storm")
    if engine not in ENGINES:
        raise SweepError(f"{src}: key 'sweep.engine': expected one of {', '.join(ENGINES)}, got {engine!r}")
    sim_paths, sim_seed = sw.get("paths", 10000), sw.get("seed", 1)
    if not isinstance(sim_paths, int) or isinstance(sim_paths, bool) or sim_paths < 2:
        raise SweepError(f"{src}: key 'sweep.paths': expected an integer >= 2, got {sim_paths!r}")
    if not isinstance(sim_seed, int) or isinstance(sim_seed, bool):
        raise SweepError(f"{src}: key 'sweep.seed': expected an integer, got {sim_seed!r}")
    exact = sw.get("exact", False)
    if not isinstance(exact, bool):
        raise SweepError(f"{src}: key 'sweep.exact': expected true or false, got {exact!r}")
    budget = sw.get("budget", ENGINE_TIME_BUDGET)
    if not isinstance(budget, (int, float)) or isinstance(budget, bool) or not budget > 0:
        raise SweepError(f"{src}: key 'sweep.budget': expected seconds > 0, got {budget!r}")
    reference = sw.get("reference")
    if reference is not None and reference not in REFERENCE_MODES:
        raise SweepError(
            f"{src}: key 'sweep.reference': expected one of {', '.join(map(repr, REFERENCE_MODES))}, got {reference!r}"
        )
    params_file = (src.parent / sw.get("params", str(DEFAULT_PARAMS))).resolve()
    props = tuple((PROPERTIES / f) for f in need(sw, "properties", "sweep"))
    for f in props:
        if not f.exists():
            raise SweepError(f"{src}: key 'sweep.properties': no file {f}")
    xs = tuple(int(v) for v in need(grid, "x", "grid"))
    if any(v not in range(len(STRATEGIES)) for v in xs):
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
        raise SweepError(f'{src}: key \'grid.design\': expected "cartesian" or "one-at-a-time", got {design!r}')
    return SweepSpec(
        str(sw.get("name", src.stem)),
        src,
        engine,
        params_file,
        props,
        tuple(need(grid, "robot", "grid")),
        tuple(float(v) for v in need(grid, "design_mix", "grid")),
        xs,
        ps,
        overrides,
        design,
        sim_paths,
        sim_seed,
        exact,
        float(budget),
        reference,
    )


def reference_mode(spec: SweepSpec) -> str:
    """Which batched values Storm checks again per property (engines/registry.py
    REFERENCE_MODES): the sweep's ``reference``, else ``sample`` for a cross-checked sweep
    (engine both) and ``none`` otherwise. ``hrc verify`` samples whatever the engine."""
    if spec.reference is not None:
        return spec.reference
    return "sample" if spec.engine == "both" else "none"


def with_engine(spec: SweepSpec, engine: str | None) -> SweepSpec:
    """The one engine rule (``hrc sweep`` and ``hrc verify``): ``--engine`` given on the
    command line overrides the sweep file's ``engine``; not given, the file decides (storm
    when it names none)."""
    if engine is None or engine == spec.engine:
        return spec
    if engine not in ENGINES:
        raise SweepError(f"--engine {engine}: expected one of {', '.join(ENGINES)}")
    return dataclasses.replace(spec, engine=engine)


def points(spec: SweepSpec) -> list[Point]:
    out = []
    if spec.design == "one-at-a-time":
        combos = _one_at_a_time(spec)
    else:
        keys = [k for k, _ in spec.overrides]
        combos = [tuple(zip(keys, c)) for c in itertools.product(*[vals for _, vals in spec.overrides])] or [()]
    for ov in combos:
        for robot in spec.robots:
            for dm in spec.design_mixes:
                for x in spec.xs:
                    for p in spec.ps if spec.ps is not None else (dm,):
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
