"""The ``// RESULT`` goldens of the property library, checked on the committed models
(``make verify``'s goldens phase; ``hrc check MODEL PROPS --test`` is the same check for one
file on the command line)."""

from __future__ import annotations

__all__ = ["GOLDEN_CONSTANTS", "GoldenRun", "golden_files", "golden_run", "goldens_started", "run_goldens"]

import concurrent.futures as cf
import contextlib
import dataclasses
import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from generator.engines.base import CheckRun
from generator.engines.storm import StormEngine, load_program, program_constants
from generator.errors import HrcError
from generator.paths import PROPERTIES
from generator.pipeline.check import FAIL, PASS, UNSUPPORTED_STATUS, run_tests
from generator.pipeline.json_cache import cached_json
from generator.props.constants import parse_constant_spec
from generator.props.files import NamedProperty, read_property_file
from generator.tolerances import RESULT_REL_TOL


@dataclass(frozen=True)
class GoldenRun:
    """The ``// RESULT`` annotations of one property file checked on one model (what
    ``hrc check MODEL PROPS --test`` counts)."""

    props: str
    model: str
    passed: int
    failed: int
    unsupported: int
    lines: tuple[str, ...]  # why a run failed: FAIL outcomes, engine errors, bad input


GOLDEN_CONSTANTS = "x=0,p=0:1:1"  # the RESULT lines of properties/ are for x=0, p in {0, 1}


def golden_files() -> list[Path]:
    """The files of the property library with RESULT lines."""
    return [f for f in sorted(PROPERTIES.glob("*.props")) if "// RESULT" in f.read_text()]


def golden_run(
    model: Path, props: Path, *, constants: str = GOLDEN_CONSTANTS, tol: float = RESULT_REL_TOL
) -> GoldenRun:
    """Check the RESULT annotations of ``props`` on ``model`` with stormpy at ``constants``
    (the library side of ``hrc check MODEL PROPS --test --const CONSTANTS``). An engine
    error on a property without an annotation, or a file that cannot be read, counts as a
    failure."""
    return run_goldens([model], [props], constants=constants, tol=tol)[0]


def _golden_outcome(
    props: Path, model: Path, properties: Sequence[NamedProperty], runs: Sequence[CheckRun], tol: float
) -> GoldenRun:
    outcomes = run_tests(properties=properties, runs_by_engine={"storm": list(runs)}, tol=tol, exact=False)
    tested = {o.property for o in outcomes if o.status != "SKIP"}
    errors = [
        f"{r.name}: {r.error}"
        for run in runs
        for r in run.results
        if r.error is not None and not r.unsupported and r.name not in tested
    ]
    n = {s: sum(1 for o in outcomes if o.status == s) for s in (PASS, FAIL, UNSUPPORTED_STATUS)}
    failed = n[FAIL] or (1 if errors else 0)
    lines = tuple(
        f"FAIL {o.property}:{o.line}: got {o.got}, expected {o.expected}" for o in outcomes if o.status == FAIL
    ) + tuple(errors)
    return GoldenRun(props.name, model.name, n[PASS], failed, n[UNSUPPORTED_STATUS], lines)


def _failed(props: Path, model: Path, why: str) -> GoldenRun:
    return GoldenRun(props.name, model.name, 0, 1, 0, (why,))


def run_goldens(
    models: list[Path],
    prop_files: list[Path],
    *,
    constants: str = GOLDEN_CONSTANTS,
    tol: float = RESULT_REL_TOL,
    jobs: int = 1,
) -> list[GoldenRun]:
    """:func:`golden_run` for each model and property file, in that order. Each model is
    built once per constant binding for the properties of all the files together (the 100-
    round model has 697k states: one build per file and binding was most of the goldens'
    time); each file's annotations are still judged on their own. ``jobs`` > 1: the models
    in that many processes."""
    if jobs > 1 and len(models) > 1:
        with cf.ProcessPoolExecutor(max_workers=min(jobs, len(models))) as pool:
            per_model = list(
                pool.map(
                    _model_goldens, models, [prop_files] * len(models), [constants] * len(models), [tol] * len(models)
                )
            )
    else:
        per_model = [_model_goldens(m, prop_files, constants, tol) for m in models]
    return [g for runs in per_model for g in runs]


def _worker_signals() -> None:
    """A goldens worker leaves Ctrl-C to its parent, which terminates it (SIGTERM: default)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def goldens_started(
    models: list[Path],
    prop_files: list[Path],
    *,
    jobs: int,
    constants: str = GOLDEN_CONSTANTS,
    tol: float = RESULT_REL_TOL,
) -> Iterator[Callable[[], list[GoldenRun]]]:
    """:func:`run_goldens` started now in ``jobs`` processes (one model each), to run beside
    the caller's next step (verify: beside PRISM's JVMs, which leave a core idle while they
    warm up); yields the function that waits for the runs. The processes are forked here,
    before that step starts any thread. Leaving the block on an exception terminates them."""
    pool = multiprocessing.get_context("fork").Pool(max(1, min(jobs, len(models))), initializer=_worker_signals)
    try:
        pending = [pool.apply_async(_model_goldens, (m, prop_files, constants, tol)) for m in models]
        yield lambda: [g for r in pending for g in r.get()]
    except BaseException:  # interrupted: the builds in flight end with the run
        pool.terminate()
        raise
    else:
        pool.close()
    finally:
        pool.join()


def _model_goldens(model: Path, prop_files: list[Path], constants: str, tol: float) -> list[GoldenRun]:
    """One model's golden runs; kept in results/cache/goldens/ when every one passed (by the
    model's and the files' texts, constants, tolerance and Storm's version)."""
    try:
        texts = [model.read_text(), [(f.name, f.read_text()) for f in prop_files]]
    except (OSError, UnicodeDecodeError):  # a file that cannot be read: its error, not cached
        return _model_goldens_now(model, prop_files, constants, tol)
    parts = [*texts, constants, tol, StormEngine().version()]
    return cached_json(
        "goldens",
        parts,
        lambda: _model_goldens_now(model, prop_files, constants, tol),
        dump=lambda runs: [dataclasses.asdict(g) for g in runs],
        load=lambda rows: [GoldenRun(**{**r, "lines": tuple(r["lines"])}) for r in rows],
        keep=lambda runs: all(g.failed == 0 for g in runs),
    )


def _model_goldens_now(model: Path, prop_files: list[Path], constants: str, tol: float) -> list[GoldenRun]:
    files: list[tuple[Path, list[NamedProperty]]] = []
    unread: dict[Path, str] = {}
    for f in prop_files:
        try:
            files.append((f, list(read_property_file(path=f).properties)))
        except HrcError as exc:
            unread[f] = str(exc)
    # one name space for the joint check: g<file>_<name>, renamed back per file
    joint = [dataclasses.replace(p, name=f"g{k}_{p.name}") for k, (_, props) in enumerate(files) for p in props]
    try:
        program = load_program(model)
        order = [c.name for c in program_constants(program) if not c.defined]
        bindings = parse_constant_spec(constants, order=order)
        runs = StormEngine().check_sweep(model=model, properties=joint, bindings=bindings, exact=False) if joint else []
    except HrcError as exc:
        return [_failed(f, model, unread.get(f, str(exc))) for f in prop_files]
    by_file: dict[Path, GoldenRun] = {f: _failed(f, model, why) for f, why in unread.items()}
    for k, (f, props) in enumerate(files):
        prefix = f"g{k}_"
        mine = [
            dataclasses.replace(
                run,
                results=tuple(
                    dataclasses.replace(r, name=r.name[len(prefix) :]) for r in run.results if r.name.startswith(prefix)
                ),
            )
            for run in runs
        ]
        by_file[f] = _golden_outcome(f, model, props, mine, tol)
    return [by_file[f] for f in prop_files]
