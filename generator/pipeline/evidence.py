"""Evidence provenance: which parameters and models a results artefact was computed from,
and whether that is still the current run's (STALE otherwise).

Every results folder a run writes (``tables/``, ``figures/``, ``beyond/``, ...) carries an
``inputs.json`` sidecar: the parameter file, the SHA-256 digest of its values
(:meth:`generator.model.params.Params.digest`) and the SHA-256 of every model file the
artefacts were computed from. :func:`check_folder` compares a folder's inputs with the
current run's:

* ``CURRENT``: same parameter digest, and every recorded model under ``models/`` still has
  the recorded hash;
* ``STALE``: the parameter digest differs, or a recorded model file changed (or is gone);
* ``UNKNOWN``: the folder records no parameter digest (an artefact written before this
  provenance existed); the model hashes found in its CSV tables (columns ``model`` /
  ``*_model`` with ``model_sha256`` / ``*_sha256``) are still checked, and a changed one
  makes it STALE.
"""

from __future__ import annotations

__all__ = [
    "INPUTS_FILE",
    "Inputs",
    "STATUSES",
    "SectionEvidence",
    "check_folder",
    "current_section",
    "read_inputs",
    "record_folder",
    "results_folder",
    "run_inputs",
    "sha256_file",
    "write_inputs",
]

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator import __version__
from generator.paths import ROOT

INPUTS_FILE = "inputs.json"
STATUSES = ("CURRENT", "STALE", "UNKNOWN")


@dataclass(frozen=True)
class Inputs:
    params_file: str
    params_digest: str | None
    models: tuple[tuple[str, str], ...]  # (path, sha256), sorted
    files: tuple[tuple[str, str], ...] = ()  # sweep and property files: (path, sha256)

    def describe(self) -> str:
        params = (
            f"parameters {Path(self.params_file).name} sha256 {self.params_digest[:12]}"
            if self.params_digest
            else "parameters not recorded"
        )
        names = ", ".join(f"{Path(p).name} {h[:12]}" for p, h in self.models[:3] if p.startswith("models/") or "/" in p)
        more = f" and {len(self.models) - 3} more" if len(self.models) > 3 and names else ""
        return f"{params}; {len(self.models)} model file(s)" + (f": {names}{more}" if names else "")

    def to_json(self) -> dict[str, Any]:
        out = {
            "params_file": self.params_file,
            "params_digest": self.params_digest,
            "models": dict(self.models),
            "toolkit_version": __version__,
        }
        if self.files:
            out["files"] = dict(self.files)
        return out

    def differences(self, other: "Inputs") -> list[str]:
        """What makes ``other`` (a run's inputs) another run than this one (committed): its
        parameter file (by path and by the digest of its values), its sweep file and
        property files (path and SHA-256; compared when this one records them)."""
        out = []
        if other.params_file != self.params_file:
            out.append(f"parameter file {other.params_file} instead of {self.params_file}")
        elif other.params_digest != self.params_digest:
            out.append(f"parameter values of {other.params_file} changed")
        if self.files:
            mine, theirs = dict(self.files), dict(other.files)
            out += [
                f"{f} {'is new' if f not in mine else 'changed'}" for f in sorted(theirs) if mine.get(f) != theirs[f]
            ]
            out += [f"{f} is not read" for f in sorted(mine) if f not in theirs]
        return out

    def digest(self) -> str:
        """12 hex digits naming these inputs (a run folder's suffix)."""
        key = json.dumps([self.params_file, self.params_digest, sorted(self.files)])
        return hashlib.sha256(key.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class SectionEvidence:
    section: str
    status: str  # one of STATUSES
    inputs: Inputs | None  # what the section was computed from (None: unknown)
    reasons: tuple[str, ...] = field(default=())

    @property
    def stale(self) -> bool:
        return self.status == "STALE"

    def line(self) -> str:
        src = self.inputs.describe() if self.inputs else "inputs not recorded"
        tail = f" -- {'; '.join(self.reasons)}" if self.reasons else ""
        return f"{self.status}: {self.section}: computed from {src}{tail}"


def _rel(path: str | Path) -> str:
    p = Path(path)
    try:
        return p.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def sha256_file(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def input_files(paths: Sequence[Path]) -> tuple[tuple[str, str], ...]:
    """(path, sha256) of a run's sweep and property files."""
    return tuple(sorted({(_rel(p), sha256_file(Path(p)) or "missing") for p in paths}))


def run_inputs(
    params_file: str | Path, params_digest: str, records: Sequence[Any], files: Sequence[Path] = ()
) -> Inputs:
    """The inputs of artefacts computed from these sweep records (``files``: the sweep
    file and the property files it read)."""
    models = sorted({(r.model.path, r.model.sha256) for r in records if r.ok and r.model is not None})
    return Inputs(_rel(params_file), params_digest, tuple(models), input_files(files))


RUNS = "runs"  # results/runs/<sweep>-<digest>/: a run whose inputs are not the committed ones


def results_folder(
    default: Path, inputs: Inputs, name: str, results: Path | None = None, runs: Path = ROOT / "results" / RUNS
) -> tuple[Path, str]:
    """Where a run writes, and why (one line; "" for the default folder).

    ``results`` given: that folder. Otherwise ``default`` (the sweep's folder, e.g. results/)
    when it holds no results yet or its ``tables/inputs.json`` records the same inputs;
    when the inputs differ, ``results/runs/<name>-<digest of the inputs>/``, so that the
    committed evidence is never overwritten by a run of other inputs."""
    if results is not None:
        return Path(results), ""
    committed = read_inputs(default / "tables")
    if committed is None:
        return default, ""
    why = committed.differences(inputs)
    if not why:
        return default, ""
    folder = runs / f"{name}-{inputs.digest()}"
    return folder, (
        f"results: {_rel(folder)} (inputs differ from {_rel(default)}: "
        f"{'; '.join(why)}; --results DIR chooses the folder)"
    )


def write_inputs(folder: Path, inputs: Inputs) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / INPUTS_FILE
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(inputs.to_json(), indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)
    return path


def read_inputs(folder: Path) -> Inputs | None:
    try:
        raw = json.loads((folder / INPUTS_FILE).read_text())
        return Inputs(
            str(raw["params_file"]),
            raw.get("params_digest"),
            tuple(sorted((str(k), str(v)) for k, v in raw.get("models", {}).items())),
            tuple(sorted((str(k), str(v)) for k, v in raw.get("files", {}).items())),
        )
    except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError):
        return None


def _csv_models(folder: Path) -> list[tuple[str, str]]:
    """(model path, sha256) pairs named in a folder's CSV tables."""
    pairs: set[tuple[str, str]] = set()
    for f in sorted(folder.glob("*.csv")):
        try:
            df = pd.read_csv(f)
        except Exception:  # an unreadable table names no model (reported elsewhere)
            continue
        for col in df.columns:
            if col == "model" or col.endswith("_model"):
                sha = "model_sha256" if col == "model" else col[: -len("model")] + "sha256"
                if sha in df:
                    pairs |= {
                        (str(m), str(h)) for m, h in zip(df[col], df[sha]) if isinstance(m, str) and isinstance(h, str)
                    }
    return sorted(pairs)


def _model_changes(models: Sequence[tuple[str, str]]) -> list[str]:
    """Recorded models under models/ whose file now has another hash (or is gone)."""
    out = []
    for path, sha in models:
        p = ROOT / path
        if not path.startswith("models/"):
            continue  # content-addressed cache renders: their name carries their hash
        now = sha256_file(p)
        if now is None:
            out.append(f"{path} is gone")
        elif now != sha:
            out.append(f"{path} changed ({sha[:12]} -> {now[:12]})")
    return out


def check_folder(section: str, folder: Path, current: Inputs) -> SectionEvidence:
    """Whether the artefacts in ``folder`` were computed from the ``current`` inputs."""
    recorded = read_inputs(folder)
    models = list(recorded.models) if recorded else _csv_models(folder)
    reasons = _model_changes(models)
    if recorded is None:
        inputs = Inputs("not recorded", None, tuple(models)) if models else None
        if reasons:
            return SectionEvidence(section, "STALE", inputs, tuple(reasons))
        return SectionEvidence(
            section,
            "UNKNOWN",
            inputs,
            (f"no {INPUTS_FILE}: the parameter digest it was computed from is not recorded; re-run it to record it",),
        )
    if recorded.params_digest != current.params_digest:
        reasons.insert(
            0,
            f"parameters sha256 {str(recorded.params_digest)[:12]} "
            f"({Path(recorded.params_file).name}), current "
            f"{str(current.params_digest)[:12]} ({Path(current.params_file).name})",
        )
    return SectionEvidence(section, "STALE" if reasons else "CURRENT", recorded, tuple(reasons))


def current_section(section: str, current: Inputs) -> SectionEvidence:
    """A section computed in this run from the current inputs."""
    return SectionEvidence(section, "CURRENT", current)


def record_folder(folder: Path, params_file: str | Path, params_digest: str) -> Path:
    """Write ``folder``'s inputs.json after a study wrote its tables there: the parameter
    file's digest and the models its CSV tables name (with the hashes they name)."""
    return write_inputs(folder, Inputs(_rel(params_file), params_digest, tuple(_csv_models(folder))))
