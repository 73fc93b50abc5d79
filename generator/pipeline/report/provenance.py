"""What the report says about how its numbers were obtained, computed from the run's records.

Nothing here is a constant sentence about the engine: the engines and versions, the
arithmetic (exact fractions, sound floating-point bounds, plain floating point, statistical
estimates), the precision actually achieved (the widest interval an engine guaranteed), the
PRISM version when PRISM ran, and the cross-engine outcome are all read from the records.
Document control (report id, git state, command) is computed from the run's inputs.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from generator.engines.base import PropertyResult
from generator.paths import ROOT
from generator.pipeline.records import Record
from generator.tolerances import CROSS_CHECK_ABS, CROSS_CHECK_REL

KIND_WORDS = {
    "exact": "exact rational arithmetic",
    "sound-bounds": "floating point with guaranteed (sound) lower and upper bounds",
    "numeric": "floating point without guaranteed bounds",
    "estimate": "statistical estimates with 95 % confidence intervals",
    "parametric": "rational functions of open parameters",
    "pomdp-lower": "POMDP lower bounds",
    "pomdp-upper": "POMDP upper bounds",
    "pomdp-bounds": "POMDP lower and upper bounds",
}


@dataclass(frozen=True)
class EngineUse:
    engine: str
    version: str
    points: int  # records with a run of this engine
    values: int  # results it produced without an error (values and true/false)


@dataclass(frozen=True)
class KindUse:
    kind: str
    words: str
    values: int


@dataclass(frozen=True)
class CrossCheck:
    engines: tuple[str, ...]  # engines compared ("" when only one engine ran)
    compared_points: int  # ok records with two engines' runs (they agreed)
    disagreements: int  # error records a cross-check mismatch produced
    values_compared: int  # comparisons with status "agree" in the records
    statement: str


@dataclass(frozen=True)
class Provenance:
    engines: tuple[EngineUse, ...]
    kinds: tuple[KindUse, ...]
    arithmetic: str
    precision: str
    prism: str
    crosscheck: CrossCheck
    booleans: int  # true/false answers (bounded properties), not counted in kinds
    compact_points: int  # points whose F "end" properties ran on the compact form
    full_points: int
    sim_notes: tuple[str, ...]

    def lines(self) -> tuple[tuple[str, str], ...]:
        """(item, statement) pairs: the provenance lines of the report."""
        return (
            (
                "engines",
                "; ".join(
                    f"{e.engine} ({e.version}): {e.values} results on {_n(e.points, 'point')}" for e in self.engines
                )
                or "none (no point ran)",
            ),
            ("arithmetic", self.arithmetic),
            ("precision", self.precision),
            ("PRISM", self.prism),
            ("cross-check", self.crosscheck.statement),
            (
                "model form",
                f'{self.compact_points} points on the compact DTMC form (F "end" '
                f"properties as step bounds), {self.full_points} on the full DTMC",
            ),
        )


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def _ok(records: Sequence[Record]) -> list[Record]:
    return [r for r in records if r.ok]


def _numbers(results: Iterable[PropertyResult]) -> Iterable[PropertyResult]:
    for res in results:
        if res.error is None and isinstance(res.value, (int, float)) and not isinstance(res.value, bool):
            yield res


def _width(res: PropertyResult) -> tuple[float, float] | None:
    lo, hi = res.lower, res.upper
    if not isinstance(lo, (int, float)) or not isinstance(hi, (int, float)):
        return None
    w = float(hi) - float(lo)
    if not math.isfinite(w):
        return None
    scale = max(abs(float(lo)), abs(float(hi)))
    return w, (w / scale if scale else 0.0)


def provenance(records: Sequence[Record]) -> Provenance:
    ok = _ok(records)
    engines: dict[tuple[str, str], list[int]] = {}
    kinds: dict[str, int] = {}
    widest = {"sound-bounds": (0.0, 0.0), "estimate": (0.0, 0.0)}
    seen_width = {k: False for k in widest}
    compact = full = booleans = 0
    sim_notes: list[str] = []
    for rec in ok:
        runs = rec.runs
        notes = [n for run in runs for n in run.notes]
        if any(n.startswith("compact form") for n in notes):
            compact += 1
        else:
            full += 1
        for run in runs:
            key = (run.engine, run.engine_version)
            slot = engines.setdefault(key, [0, 0])
            slot[0] += 1
            for res in run.results:
                if res.error is None:
                    slot[1] += 1
                    if isinstance(res.value, bool):
                        booleans += 1
            for res in _numbers(run.results):
                kinds[res.kind] = kinds.get(res.kind, 0) + 1
                if res.kind in widest:
                    w = _width(res)
                    if w is not None:
                        seen_width[res.kind] = True
                        widest[res.kind] = (max(widest[res.kind][0], w[0]), max(widest[res.kind][1], w[1]))
            if run.engine == "sim":  # without the per-point timing
                sim_notes += [re.sub(r", [0-9.]+ s$", "", n) for n in run.notes if n.startswith("statistical")]
    kind_uses = tuple(KindUse(k, KIND_WORDS.get(k, k), n) for k, n in sorted(kinds.items(), key=lambda kv: -kv[1]))
    total = sum(kinds.values())
    arithmetic = (
        "; ".join(f"{u.words} ({u.values} of {total} values)" for u in kind_uses) if kind_uses else "no numeric values"
    )
    if booleans:
        arithmetic += f"; {booleans} true/false answers of bounded properties"
    precision = _precision_statement(kinds, widest, seen_width)
    prism = [(e, v) for (e, v) in engines if e == "prism"]
    prism_line = (
        "; ".join(f"{v}, {_n(engines[(e, v)][0], 'point')}" for e, v in prism)
        if prism
        else "not used in this run (no record has a PRISM run)"
    )
    return Provenance(
        engines=tuple(EngineUse(e, v, n[0], n[1]) for (e, v), n in sorted(engines.items())),
        kinds=kind_uses,
        arithmetic=arithmetic,
        precision=precision,
        prism=prism_line,
        crosscheck=_crosscheck(records),
        booleans=booleans,
        compact_points=compact,
        full_points=full,
        sim_notes=tuple(dict.fromkeys(sim_notes)),
    )


def _precision_statement(kinds: dict[str, int], widest: dict[str, tuple[float, float]], seen: dict[str, bool]) -> str:
    parts = []
    if kinds.get("exact"):
        parts.append(f"{kinds['exact']} values exact (no rounding error)")
    if seen["sound-bounds"]:
        w, rel = widest["sound-bounds"]
        parts.append(
            f"sound bounds: widest guaranteed interval {w:.3g} (relative {rel:.3g})"
            if w
            else f"sound bounds: lower and upper bound coincide for all "
            f"{kinds['sound-bounds']} values (widest interval 0)"
        )
    if kinds.get("numeric"):
        parts.append(f"{kinds['numeric']} floating-point values without a guaranteed bound")
    if seen["estimate"]:
        w, rel = widest["estimate"]
        parts.append(f"estimates: widest 95 % confidence interval {w:.3g} (relative {rel:.3g})")
    return "; ".join(parts) or "no numeric values"


def _crosscheck(records: Sequence[Record]) -> CrossCheck:
    """From each record's comparisons (Record.cross_check, one per property compared) and
    the error records a mismatch produced (the sweep stops a point whose engines disagree)."""
    both = [r for r in _ok(records) if len(set(r.engines)) >= 2]
    mismatched = [r for r in records if not r.ok and "disagree" in str(r.error or "").lower()]
    names = tuple(sorted({e for r in both for e in r.engines}))
    status = [c.status for r in both for c in r.cross_check]
    agree, unsupported, both_err = status.count("agree"), status.count("unsupported"), status.count("both-error")
    diffs = [c.rel_diff for r in both for c in r.cross_check if c.status == "agree" and c.rel_diff is not None]
    tol = f"|a - b| <= max({CROSS_CHECK_REL:g} * max(|a|, |b|), {CROSS_CHECK_ABS:g}), or overlapping bounds"
    if not both and not mismatched:
        statement = "not run (one engine per point)"
    elif mismatched:
        statement = (
            f"{len(mismatched)} points DISAGREE between engines ({mismatched[0].error}); {len(both)} points agree"
        )
    else:
        statement = (
            f"{' and '.join(names)} agree on all {_n(len(both), 'point')}: {agree} values "
            f"agree ({tol}; largest relative difference {max(diffs, default=0.0):.2g})"
            + (f", {unsupported} unsupported by one engine" if unsupported else "")
            + (f", {both_err} errors on both engines" if both_err else "")
        )
    return CrossCheck(names, len(both), len(mismatched), agree, statement)


# ---- document control -------------------------------------------------------------------


@dataclass(frozen=True)
class DocumentControl:
    report_id: str
    toolkit: str
    commit: str
    tree: str  # "clean" | "uncommitted changes" | "not a git checkout"
    date: str
    command: str
    params_file: str
    params_sha256: str
    sweep: str
    records: int

    def lines(self) -> tuple[tuple[str, str], ...]:
        return (
            ("report id", self.report_id),
            ("toolkit", self.toolkit),
            ("git commit", f"{self.commit} ({self.tree})"),
            ("date (UTC)", self.date),
            ("command", self.command),
            ("parameters", f"{self.params_file} (sha256 {self.params_sha256})"),
            ("sweep", f"{self.sweep}: {self.records} records"),
        )


def git_state(root: Path = ROOT) -> tuple[str, str]:
    """(commit, "clean" | "uncommitted changes" | "not a git checkout")."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return "unknown", "not a git checkout"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown", "not a git checkout"
    return head.stdout.strip(), ("uncommitted changes" if dirty.strip() else "clean")


def invoked_command(argv: Sequence[str] | None = None) -> str:
    """The command line of this process, with the entry point shown as ``hrc``."""
    args = list(sys.argv if argv is None else argv)
    if not args:
        return "(library call)"
    head = Path(args[0]).name
    if head in ("hrc", "__main__.py"):
        return shlex.join(["hrc", *args[1:]])
    return shlex.join([head, *args[1:]])


def report_id(records: Sequence[Record], inputs: Sequence[tuple[str, str]]) -> str:
    """SHA-256 (first 16 hex digits) of everything the report is computed from: each record's
    checksum (or its error text) and the named input digests (parameters, requirements,
    goldens, tables of other runs that are included)."""
    h = hashlib.sha256()
    for rec in sorted(records, key=lambda r: json.dumps(r.point.to_json(), sort_keys=True)):
        h.update(json.dumps([rec.point.to_json(), rec.checksum or rec.error], sort_keys=True).encode())
    for name, digest in inputs:
        h.update(f"{name}={digest}".encode())
    return h.hexdigest()[:16]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()
