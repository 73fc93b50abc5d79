"""Typed sweep records: :class:`Point` (one grid point), :class:`Record` (what checking it
gave: every engine's run, the cross-check, provenance) and their JSON files.

A record file is ``results/records/<sweep>/<key[:24]>.json`` (``error_<...>.json`` for a
point that failed), written atomically (temp file + rename) with a SHA-256 ``checksum`` of
its own content; :func:`read_record` refuses a file whose checksum does not match. The
*newest* record of a point is the one with the latest ``created`` time stamp
(:func:`newest`), whatever the files' modification times say.

JSON layout (unchanged from the dict records it replaces, so old files stay readable):
``sweep``, ``point`` {robot, design_mix, x, strategy, p, overrides}, ``toolkit_version``,
``key``, ``status`` ("ok" | "error"), ``error``, ``seconds``, ``created``, ``checksum``; ok
records add ``params_digest``, ``params_file``, ``model`` {path, sha256}, ``runs`` (one
per engine, primary first, :func:`generator.engines.base.run_to_json`), ``properties``
{name: text}, ``machine`` and, with several engines, ``cross_check`` (one entry per
property compared).
"""

from __future__ import annotations

__all__ = [
    "ERROR",
    "ModelRef",
    "OK",
    "Point",
    "Record",
    "atomic_write_text",
    "checksum_of",
    "comparison_from_json",
    "comparison_to_json",
    "load_records",
    "newest",
    "now",
    "property_error_line",
    "property_errors",
    "read_record",
    "read_records",
    "result_from_json",
    "run_from_json",
    "write_record",
]

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from generator.engines.base import CheckRun, PropertyResult, run_to_json, withdrawn_at_bound
from generator.engines.crosscheck import Comparison
from generator.errors import RecordError
from generator.model.vocabulary import strategy_name

OK, ERROR = "ok", "error"


@dataclass(frozen=True)
class Point:
    """One point of a sweep grid: robot, design task mix, strategy code x, task mix p, and
    the parameter overrides (sorted (dotted key, value) pairs)."""

    robot: str
    design_mix: float
    x: int
    p: float
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def strategy(self) -> str:
        return strategy_name(self.x)

    def label(self) -> str:
        extra = "".join(f",{k}={v}" for k, v in self.overrides)
        return f"robot={self.robot},design={self.design_mix:g},x={self.x},p={self.p:g}{extra}"

    def field(self, name: str) -> Any:
        """The value of ``robot``, ``design_mix``, ``x``, ``strategy``, ``p`` or an override
        key (requirement scopes and expected-failure conditions name them)."""
        if name in ("robot", "design_mix", "x", "p", "strategy"):
            return getattr(self, name)
        return dict(self.overrides)[name]

    def to_json(self) -> dict[str, Any]:
        return {
            "robot": self.robot,
            "design_mix": self.design_mix,
            "x": self.x,
            "strategy": strategy_name(self.x),
            "p": self.p,
            "overrides": {k: v for k, v in self.overrides},
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Point:
        return cls(d["robot"], d["design_mix"], d["x"], d["p"], tuple(sorted(d.get("overrides", {}).items())))


@dataclass(frozen=True)
class ModelRef:
    path: str  # relative to the repository when inside it
    sha256: str


@dataclass(frozen=True)
class Record:
    """One point's outcome. ``runs`` holds every engine's answers (primary first); with
    several engines ``cross_check`` compares the primary with each other engine."""

    sweep: str
    point: Point
    status: str  # OK | ERROR
    toolkit_version: str
    key: str | None = None  # SHA-256 of everything the answer depends on
    error: str | None = None
    runs: tuple[CheckRun, ...] = ()
    cross_check: tuple[Comparison, ...] = ()
    model: ModelRef | None = None
    params_digest: str | None = None
    params_file: str | None = None
    properties: Mapping[str, str] = field(default_factory=dict)  # name -> text
    seconds: float | None = None
    machine: str | None = None
    created: str | None = None  # ISO 8601, UTC
    checksum: str | None = None
    cached: bool = False  # reused from disk (not stored)
    missing: bool = False  # its task never finished (not stored)

    @property
    def ok(self) -> bool:
        return self.status == OK

    @property
    def label(self) -> str:
        return self.point.label()

    @property
    def run(self) -> CheckRun:
        """The primary engine's run."""
        if not self.runs:
            raise RecordError(f"record {self.label}: no run ({self.error or self.status})")
        return self.runs[0]

    @property
    def engines(self) -> tuple[str, ...]:
        return tuple(r.engine for r in self.runs)

    def run_of(self, engine: str) -> CheckRun:
        for r in self.runs:
            if r.engine == engine:
                return r
        raise KeyError(engine)

    def result(self, name: str, engine: str | None = None) -> PropertyResult | None:
        """The named property's result of ``engine`` (default: the primary), or None."""
        if not self.runs:
            return None
        run = self.run if engine is None else self.run_of(engine)
        try:
            return run.result(name)
        except KeyError:
            return None

    def property_errors(self) -> list[PropertyResult]:
        """The primary engine's results that are errors: neither UNSUPPORTED (the engine
        cannot answer that query) nor undecided (at the bound, out of time budget)."""
        if not self.runs:
            return []
        return [
            r
            for r in self.run.results
            if r.error is not None and not r.unsupported and not withdrawn_at_bound(r) and not r.timed_out
        ]

    def values(self, engine: str | None = None) -> dict[str, float | bool]:
        """Property name -> value of the results that have one (no error, not None)."""
        if not self.runs:
            return {}
        run = self.run if engine is None else self.run_of(engine)
        return {r.name: r.value for r in run.results if r.error is None and r.value is not None}

    def created_at(self) -> datetime:
        if not self.created:
            return datetime.min.replace(tzinfo=timezone.utc)
        try:
            return datetime.fromisoformat(self.created)
        except ValueError:
            return datetime.min.replace(tzinfo=timezone.utc)

    def to_json(self) -> dict[str, Any]:
        """The stored JSON (without ``checksum``, ``cached`` and ``missing``)."""
        d: dict[str, Any] = {
            "sweep": self.sweep,
            "point": self.point.to_json(),
            "toolkit_version": self.toolkit_version,
            "key": self.key,
            "status": self.status,
            "error": self.error,
        }
        if self.ok:
            assert self.model is not None
            d.update(
                {
                    "params_digest": self.params_digest,
                    "params_file": self.params_file,
                    "model": {"path": self.model.path, "sha256": self.model.sha256},
                    "runs": [run_to_json(r) for r in self.runs],
                    "properties": dict(self.properties),
                    "seconds": self.seconds,
                    "machine": self.machine,
                    "created": self.created,
                }
            )
            if self.cross_check:
                d["cross_check"] = [comparison_to_json(c) for c in self.cross_check]
        else:
            d["seconds"] = self.seconds
            if self.created is not None:
                d["created"] = self.created
            if self.runs:  # engines that disagreed: both runs and the comparisons are kept
                d["runs"] = [run_to_json(r) for r in self.runs]
                d["cross_check"] = [comparison_to_json(c) for c in self.cross_check]
        return d

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Record:
        try:
            model = d.get("model")
            return cls(
                sweep=d["sweep"],
                point=Point.from_json(d["point"]),
                status=d["status"],
                toolkit_version=d.get("toolkit_version", ""),
                key=d.get("key"),
                error=d.get("error"),
                runs=tuple(run_from_json(r) for r in d.get("runs", ())),
                cross_check=tuple(comparison_from_json(c) for c in d.get("cross_check", ())),
                model=ModelRef(model["path"], model["sha256"]) if model else None,
                params_digest=d.get("params_digest"),
                params_file=d.get("params_file"),
                properties=dict(d.get("properties", {})),
                seconds=d.get("seconds"),
                machine=d.get("machine"),
                created=d.get("created"),
                checksum=d.get("checksum"),
            )
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            raise RecordError(f"not a sweep record ({type(exc).__name__}: {exc})") from None


# --------------------------------------------------------------------------- JSON of runs


def _float(v: Any) -> Any:
    """Inverse of engines.base._json_value for numbers: "Infinity", "-Infinity", "NaN"."""
    if v == "Infinity":
        return math.inf
    if v == "-Infinity":
        return -math.inf
    if v == "NaN":
        return math.nan
    return v


def result_from_json(d: Mapping[str, Any]) -> PropertyResult:
    return PropertyResult(
        name=d["name"],
        text=d["text"],
        value=_float(d["value"]),
        exact=d.get("exact"),
        lower=_float(d.get("lower")),
        upper=_float(d.get("upper")),
        kind=d["kind"],
        error=d.get("error"),
        seconds=d.get("seconds", 0.0),
        note=d.get("note"),
        timed_out=bool(d.get("timed_out", False)),
        points=tuple(tuple(float(x) for x in pt) for pt in d.get("points", ())),
    )


def _constants(d: Mapping[str, Any]) -> dict[str, Any]:
    """A run's constants in their original order: the JSON object is stored with sorted
    keys, ``constants_text`` ("x=2,p=0.5") keeps the order."""
    consts = dict(d.get("constants", {}))
    order = [part.split("=", 1)[0] for part in (d.get("constants_text") or "").split(",") if "=" in part]
    return {**{n: consts[n] for n in order if n in consts}, **consts}


def run_from_json(d: Mapping[str, Any]) -> CheckRun:
    """Inverse of :func:`generator.engines.base.run_to_json`."""
    return CheckRun(
        engine=d["engine"],
        engine_version=d["engine_version"],
        constants=_constants(d),
        states=d.get("states"),
        transitions=d.get("transitions"),
        choices=d.get("choices"),
        observations=d.get("observations"),
        build_seconds=d.get("build_seconds", 0.0),
        results=tuple(result_from_json(r) for r in d["results"]),
        model_type=d.get("model_type"),
        notes=tuple(d.get("notes", ())),
        precision=d.get("precision"),
    )


def comparison_to_json(c: Comparison) -> dict[str, Any]:
    """Pairs, not objects: records are stored with sorted keys, and the order matters
    (constants as given, the primary engine first)."""
    return {
        "property": c.property,
        "constants": [[k, v] for k, v in c.constants.items()],
        "values": [[e, v] for e, v in c.values],
        "status": c.status,
        "reason": c.reason,
        "rel_diff": c.rel_diff,
    }


def comparison_from_json(d: Mapping[str, Any]) -> Comparison:
    return Comparison(
        property=d["property"],
        constants={k: v for k, v in d.get("constants", ())},
        values=tuple((e, v) for e, v in d.get("values", ())),
        status=d["status"],
        reason=d.get("reason", ""),
        rel_diff=d.get("rel_diff"),
    )


# --------------------------------------------------------------------------- files


def checksum_of(d: Mapping[str, Any]) -> str:
    """SHA-256 of a record's JSON without its ``checksum`` field."""
    body = {k: v for k, v in d.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temp file in the same directory and a rename, so a
    reader never sees a half-written file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_record(path: Path, record: Record) -> Record:
    """Store ``record`` atomically with its checksum; returns it with the checksum set."""
    d = record.to_json()
    d["checksum"] = checksum_of(d)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(d, indent=1, sort_keys=True))
    return dataclasses.replace(record, checksum=d["checksum"])


def read_record(path: Path) -> Record:
    """The record in ``path``; :class:`RecordError` when it is unreadable, not a record, or
    its checksum does not match its content (corrupted or edited)."""
    try:
        d = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path}: cannot read record ({exc})") from None
    if not isinstance(d, dict) or d.get("checksum") != checksum_of(d):
        raise RecordError(f"{path}: checksum does not match the record's content")
    try:
        return Record.from_json(d)
    except RecordError as exc:
        raise RecordError(f"{path}: {exc}") from None


def read_records(directory: Path) -> list[Record]:
    """Every readable record in ``directory`` (unreadable or corrupted files are skipped)."""
    out = []
    for f in sorted(Path(directory).glob("*.json")):
        try:
            out.append(read_record(f))
        except RecordError:
            continue
    return out


def newest(records: Iterable[Record]) -> dict[str, Record]:
    """Label -> the newest record of that point (latest ``created``; a record without a
    time stamp is older than any with one)."""
    best: dict[str, Record] = {}
    for r in records:
        cur = best.get(r.label)
        if cur is None or r.created_at() > cur.created_at():
            best[r.label] = r
    return best


def load_records(directory: Path, points: Sequence[Point] | None = None) -> list[Record]:
    """The newest record per point in ``directory``; restricted to ``points`` and in their
    order when given, else sorted by label."""
    latest = newest(read_records(directory))
    if points is None:
        return [latest[k] for k in sorted(latest)]
    return [latest[pt.label()] for pt in points if pt.label() in latest]


def now() -> str:
    """The ``created`` time stamp of a record written now."""
    return datetime.now(timezone.utc).isoformat()


def property_errors(records: Iterable[Record]) -> dict[str, list[tuple[str, str]]]:
    """Property name -> (point label, error) of every ok record where it errored (see
    :meth:`Record.property_errors`): a sweep with any of these did not answer everything."""
    out: dict[str, list[tuple[str, str]]] = {}
    for rec in records:
        if rec.ok:
            for r in rec.property_errors():
                seen = out.setdefault(r.name.removesuffix("__value"), [])
                if not seen or seen[-1][0] != rec.label:  # a requirement and its value
                    seen.append((rec.label, str(r.error)))
    return out


def property_error_line(errors: Mapping[str, Sequence[tuple[str, str]]]) -> str:
    """``, 2 properties errored at 30 points`` for a sweep's summary line ("" when none)."""
    if not errors:
        return ""
    pts = {label for v in errors.values() for label, _ in v}
    return (
        f", {len(errors)} propert{'y' if len(errors) == 1 else 'ies'} errored at "
        f"{len(pts)} point{'' if len(pts) == 1 else 's'}"
    )
