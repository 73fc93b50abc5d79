"""verify's cross-check step: PRISM's runs of a ``both`` sweep, one JVM per model file.

For every point the sweep will compute (no cached record), the point is planned exactly as
the sweep checks it -- the registry's PRISM checker on the point's model, so the compact
form, the translated properties and any full-model remainder are the sweep's own -- with a
PRISM stand-in that notes each call instead of running it. The calls are grouped by model
file and properties, each group is one PRISM call over all its points' constants
(``-const x=0:2,p=0.5``), ``jobs`` groups at a time, and the runs are stored for the sweep
(:mod:`generator.engines.prism.batch`); the sweep then compares Storm with them point by
point as before. Anything not planned here (a retry on the full model after a withdrawn
verdict) the sweep asks PRISM itself.
"""

from __future__ import annotations

__all__ = ["Plan", "Prefetched", "plan", "prefetch_sweep"]

import concurrent.futures as cf
import dataclasses
import queue
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.engines.prism import process
from generator.engines.prism.batch import PrefetchedPrismEngine, prefetch
from generator.engines.prism.server import PrismServer, servers
from generator.engines.registry import FastPathChecker, point_checkers
from generator.errors import HrcError
from generator.pipeline.point_key import cached_record
from generator.pipeline.sweep import SweepSpec, points, prepare_point, reference_mode
from generator.props.files import NamedProperty


class _Noted(Exception):
    """Raised by the stand-in after it noted a call (nothing downstream needs an answer)."""


@dataclass(frozen=True)
class _Call:
    engine: PrefetchedPrismEngine  # the sweep's PRISM, with the point's settings
    model: Path
    properties: tuple[NamedProperty, ...]
    constants: Mapping[str, object]
    exact: bool


_SETTINGS = [f.name for f in dataclasses.fields(PrefetchedPrismEngine)]


@dataclass(frozen=True)
class _NotingPrism(PrefetchedPrismEngine):
    calls: list[_Call] = dataclasses.field(default_factory=list, compare=False)

    def check(
        self, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool = False
    ) -> Any:
        engine = PrefetchedPrismEngine(**{k: getattr(self, k) for k in _SETTINGS})
        self.calls.append(_Call(engine, Path(model), tuple(properties), dict(constants), exact))
        raise _Noted


@dataclass(frozen=True)
class Plan:
    """The PRISM calls of a sweep: (model, properties, exact) -> the bindings to run."""

    groups: tuple[
        tuple[PrefetchedPrismEngine, Path, tuple[NamedProperty, ...], bool, tuple[Mapping[str, object], ...]], ...
    ]
    points: int  # points the sweep will compute (no cached record)


def plan(spec: SweepSpec, out_dir: Path, force: bool = False) -> Plan:
    """The first PRISM call of every point of ``spec`` that has no cached record in ``out_dir``."""
    checkers = point_checkers(spec.engine, reference_mode(spec))
    if not any(c.name == "prism" for c in checkers):
        return Plan((), 0)
    groups: dict[tuple[Any, ...], tuple[_Call, list[Mapping[str, object]]]] = {}
    n = 0
    for point in points(spec):
        try:
            prep = prepare_point(spec, point, checkers)
        except HrcError:
            continue  # the sweep reports it as that point's error
        if not force and cached_record(out_dir / f"{prep.key[:24]}.json", prep.key) is not None:
            continue
        n += 1
        task = prep.task
        noting = _NotingPrism()
        try:
            FastPathChecker(noting).check_point(task)
        except _Noted:
            pass
        except HrcError:
            continue
        for call in noting.calls:
            gkey = (
                call.engine,
                call.model,
                call.exact,
                tuple((p.name, p.text, repr(p.declarations)) for p in call.properties),
            )
            groups.setdefault(gkey, (call, []))[1].append(call.constants)
    return Plan(
        tuple((c.engine, c.model, c.properties, c.exact, tuple(bindings)) for c, bindings in groups.values()), n
    )


def _run_group(
    folder: Path,
    engine: PrefetchedPrismEngine,
    model: Path,
    properties: tuple[NamedProperty, ...],
    exact: bool,
    bindings: tuple[Mapping[str, object], ...],
) -> int:
    try:
        return prefetch(folder, model, properties, bindings, exact=exact, engine=engine)
    except HrcError:
        return 0  # the sweep asks PRISM point by point and records why


@dataclass(frozen=True)
class Prefetched:
    calls: int  # PRISM calls made (one per model file and properties)
    runs: int  # point runs stored for the sweep
    points: int  # points the sweep will compute
    servers: int = 0  # warm PRISM JVMs the calls ran on (engines/prism/server.py)
    server_calls: int = 0  # PRISM runs made on them (the others started their own JVM)

    def line(self) -> str:
        on = (
            f", {self.server_calls} of them on {self.servers} PRISM server(s)"
            if self.servers
            else ", each its own JVM"
            if self.calls
            else ""
        )
        return f"PRISM ahead of the sweep: {self.calls} calls for {self.points} points ({self.runs} runs stored{on})"


def prefetch_sweep(spec: SweepSpec, folder: Path, out_dir: Path, *, jobs: int = 1, force: bool = False) -> Prefetched:
    """Plan the sweep's PRISM calls and run them, ``jobs`` model files at a time, into ``folder``:
    on ``jobs`` warm PRISM servers when this PRISM has its server mode (each server serves one
    call at a time), else one JVM per call."""
    p = plan(spec, out_dir, force)
    if not p.groups:
        return Prefetched(0, 0, p.points)
    exes = {g[0]._resolve() for g in p.groups}
    n = min(max(1, jobs), len(p.groups))
    with servers(exes.pop() if len(exes) == 1 else None, n) as ready:
        idle: queue.SimpleQueue[PrismServer] = queue.SimpleQueue()
        for s in ready:
            idle.put(s)

        def run(group: Any) -> int:
            try:
                srv: PrismServer | None = idle.get_nowait()
            except queue.Empty:
                srv = None
            try:
                return _run_group(folder, dataclasses.replace(group[0], server=srv), *group[1:])
            finally:
                if srv is not None:
                    idle.put(srv)

        if n == 1:
            runs = [run(g) for g in p.groups]
        else:
            pool = cf.ThreadPoolExecutor(max_workers=n)  # each call is its own JVM or server
            futures = [pool.submit(run, g) for g in p.groups]
            try:
                runs = [f.result() for f in futures]
            except BaseException:  # interrupted: nothing more starts, nothing keeps running
                for f in futures:
                    f.cancel()
                for s in ready:
                    s.close()  # a call in flight on a server ends (ServerStopped), none runs instead
                while not all(f.done() for f in futures):  # a call's own JVM dies until its thread ends
                    process.kill_all()
                    cf.wait(futures, timeout=0.2)
                raise
            finally:
                pool.shutdown(wait=False)
        on_servers = sum(s.calls for s in ready)
    return Prefetched(len(p.groups), sum(runs), p.points, len(ready), on_servers)
