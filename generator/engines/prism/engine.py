"""The PRISM engine: one JVM per model and constant range, failing properties isolated.

    prism MODEL PROPS -const x=0:2,p=0.5 -exportresults OUT.csv:csv -explicit -epsilon 1e-10 ...

PRISM exits 0 when a property fails (an ``Error:`` line in its block) and 1 when it cannot
go on at all (a syntax error in the property file, a crash). The first case is that
property's error (:mod:`.combine`); in the second, if the model itself was read, every
property that has no result yet is run again on its own, so that one bad property gets
PRISM's message and the others their values. A model PRISM cannot read or a missing
executable raise :class:`PrismRunError` / :class:`EngineUnavailable`.

Time budget: a call with n properties is killed (its whole process group, see
:mod:`.process`) after n x ``budget`` seconds; the properties PRISM had not finished come
back ``timed_out`` (the finished ones keep their values from PRISM's log).

Precision (:func:`.commands.precision_args`): PRISM's explicit engine with the relative
convergence criterion at ``epsilon`` = 1e-10, the same relative 1e-10 that the Storm engine
asks of its (sound) solvers, so that both engines' numbers are within ~1e-10 of the truth
and a cross-check at 1e-6 relative compares the models, not the solvers.
"""

from __future__ import annotations

__all__ = ["PRISM_HINT", "PrismEngine", "PrismRunError"]

import functools
import os
import re
import shutil
import signal
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar

from generator.engines.base import CheckRun, PropertyResult, timed_out_result
from generator.engines.prism import at_bound, process
from generator.engines.prism.combine import NO_RESULT, combine_prism_output, located, unsupported_message
from generator.engines.prism.commands import (
    distinct,
    model_type_keyword,
    precision_args,
    prism_const_specs,
    prism_text,
    write_property_file,
)
from generator.engines.prism.results import parse_results_csv
from generator.engines.prism.server import PrismServer, ServerLost, ServerStopped
from generator.engines.prism.stdout import PrismStdout, parse_prism_stdout
from generator.errors import EngineError, EngineUnavailable, InvalidModel
from generator.props.files import NamedProperty
from generator.tolerances import ENGINE_TIME_BUDGET, SOLVER_PRECISION

PRISM_HINT = "PRISM CLI not found: install PRISM and put `prism` on PATH or set PRISM=/path/to/bin/prism"


class PrismRunError(EngineError):
    """PRISM failed or timed out; carries what it did and said."""

    def __init__(
        self, message: str, *, command: Sequence[str], stdout: str, stderr: str, returncode: int | None
    ) -> None:
        super().__init__(message)
        self.command = list(command)
        self.stdout = stdout
        self.stderr = stderr
        self.returncode = returncode


class PrismModelError(PrismRunError, InvalidModel):
    """PRISM rejects the model itself (its words): bad input, exit 2, as with Storm."""


# PRISM's messages about the model itself (not one property): probabilities that do not sum
# to one, negative ones, undeclared identifiers or syntax errors in the model file
MODEL_FAULT = re.compile(
    r"^(Probabilities (sum to|in command)|Negative (probability|rate)|"
    r"Undeclared identifier|Syntax error)"
)


@functools.lru_cache(maxsize=8)
def _prism_version(executable: str) -> str:
    try:
        out = subprocess.run([executable, "-version"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EngineError(f"`{executable} -version` failed: {exc}") from None
    m = re.search(r"PRISM version\s+(\S+)", out.stdout) or re.search(r"Version:\s*(\S+)", out.stdout)
    return (
        f"PRISM {m.group(1)}" if m else f"PRISM ({out.stdout.strip().splitlines()[0] if out.stdout.strip() else '?'})"
    )


@dataclass(frozen=True)
class _Proc:
    command: list[str]
    stdout: str
    stderr: str
    returncode: int
    parsed: PrismStdout
    csv_text: str | None
    timed_out_after: float | None = None  # killed at its time budget (seconds)


def _model_was_read(stdout: str) -> bool:
    """PRISM got as far as the property file (so a fatal error is the properties' fault)."""
    return "Parsing properties file" in stdout


def _model_fault(runs: Sequence[CheckRun]) -> str | None:
    """PRISM's message when every property failed on the model itself (not on a property)."""
    errors = {r.error for run in runs for r in run.results}
    if len(errors) != 1:
        return None
    (error,) = errors
    return error.rstrip(".") if error is not None and MODEL_FAULT.match(error) else None


@dataclass(frozen=True)
class PrismEngine:
    name: str = "prism"
    qualitative_by_graph: ClassVar[bool] = False  # PRISM compares a step-bounded P with 0 or 1 as a float
    executable: str | None = None  # default: $PRISM, then `prism` on PATH
    budget: float = ENGINE_TIME_BUDGET  # seconds per property; a call is killed after n x budget
    epsilon: float = SOLVER_PRECISION  # relative convergence criterion (see the module docstring)
    max_iters: int = 1_000_000
    method: str = "explicit"  # PRISM engine: explicit | sparse | hybrid | mtbdd
    simulate: bool = False  # statistical model checking (kind "estimate")
    sim_samples: int = 10_000
    sim_confidence: float = 0.01
    extra_args: tuple[str, ...] = ()
    # a warm JVM to run the calls on (server.py); not a setting: the answer is prism's own
    server: PrismServer | None = field(default=None, compare=False, repr=False)

    def _resolve(self) -> str | None:
        for cand in (self.executable, os.environ.get("PRISM"), "prism"):
            if not cand:
                continue
            found = shutil.which(cand)
            if found:
                return found
        return None

    def available(self) -> bool:
        return self._resolve() is not None

    def unavailable_reason(self) -> str:
        return "" if self.available() else PRISM_HINT

    def version(self) -> str:
        exe = self._resolve()
        if exe is None:
            raise EngineUnavailable(PRISM_HINT)
        return _prism_version(exe)

    def precision(self, *, model_type: str | None = None, exact: bool = False) -> str:
        """One line for records and reports: how PRISM's numbers were computed."""
        if exact:
            return "exact rational arithmetic (PRISM -exact)"
        if self.simulate:
            return (
                f"statistical: {self.sim_samples} paths, confidence interval at confidence "
                f"{1 - self.sim_confidence:g} (PRISM -sim -simmethod ci)"
            )
        return f"PRISM {' '.join(precision_args(self, model_type=model_type))} (relative criterion, not a sound bound)"

    def command(
        self, *, model: Path, props_file: Path, spec: str, export: Path, exact: bool, model_type: str | None = None
    ) -> list[str]:
        exe = self._resolve()
        if exe is None:
            raise EngineUnavailable(PRISM_HINT)
        cmd = [exe, str(model), str(props_file)]
        if spec:
            cmd += ["-const", spec]
        cmd += ["-exportresults", f"{export}:csv"]
        if exact:
            cmd.append("-exact")
        elif self.simulate:
            cmd += [
                "-sim",
                "-simmethod",
                "ci",
                "-simsamples",
                str(self.sim_samples),
                "-simconf",
                repr(self.sim_confidence),
            ]
        else:
            cmd += precision_args(self, model_type=model_type)
        return cmd + list(self.extra_args)

    def check(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        exact: bool = False,
    ) -> CheckRun:
        return self.check_sweep(model=model, properties=properties, bindings=[constants], exact=exact)[0]

    def check_sweep(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool = False,
    ) -> list[CheckRun]:
        model = Path(model).resolve()
        if not model.is_file():
            raise EngineError(f"{model}: model file not found")
        mtype = model_type_keyword(model.read_text(encoding="utf-8", errors="replace"))
        # a threshold query whose value is at its bound is not decided in floating point
        guard = not exact and not self.simulate and mtype in at_bound.GUARDED_TYPES
        comps = at_bound.companions(properties, mtype) if guard else []
        runs: list[CheckRun] = []
        for spec, group in prism_const_specs(bindings):
            mine = comps
            try:
                got = self._isolated(
                    model=model,
                    properties=list(properties) + [c.value for c in comps],
                    spec=spec,
                    bindings=group,
                    exact=exact,
                    model_type=mtype,
                )
            except PrismRunError:
                if not comps:
                    raise
                # the batch with its companions failed as a whole: as without them (a single
                # property that stops PRISM is then that property's error, not the call's)
                mine = []
                got = self._isolated(
                    model=model, properties=properties, spec=spec, bindings=group, exact=exact, model_type=mtype
                )
            runs.extend(self._decide_at_bound(model, run, properties, mine, mtype) if guard else run for run in got)
        return runs

    def _decide_at_bound(
        self,
        model: Path,
        run: CheckRun,
        properties: Sequence[NamedProperty],
        comps: Sequence[at_bound.Companion],
        model_type: str | None,
    ) -> CheckRun:
        """The run without the companions: trivial probability bounds decided as such, each
        verdict at its bound decided by PRISM's exact engine or withdrawn (at_bound.py)."""
        n = len(properties)
        results = list(run.results[:n])
        for k, prop in enumerate(properties):
            truth = at_bound.trivial(prop.text)
            if truth is not None and results[k].ok and isinstance(results[k].value, bool):
                results[k] = at_bound.decided_trivially(results[k], truth)
        bounds = {c.index: c.bound for c in comps}
        for k, value in at_bound.at_bound(run, n, comps):
            spec, group = prism_const_specs([run.constants])[0]
            try:
                again = self._isolated(
                    model=model,
                    properties=[properties[k]],
                    spec=spec,
                    bindings=group,
                    exact=True,
                    model_type=model_type,
                )[0].results[0]
            except EngineError as exc:
                again = PropertyResult(
                    name=properties[k].name,
                    text=properties[k].text,
                    value=None,
                    exact=None,
                    lower=None,
                    upper=None,
                    kind="numeric",
                    error=str(exc),
                    seconds=0.0,
                )
            if again.timed_out:
                results[k] = timed_out_result(
                    properties[k],
                    self.budget,
                    f"the value {value:.17g} lies at the bound "
                    f"{bounds[k]:g} and PRISM's exact engine did not decide it in time",
                    seconds=results[k].seconds + again.seconds,
                )
            elif again.ok and isinstance(again.value, bool) and again.kind == "exact":
                results[k] = at_bound.decided_exactly(results[k], again, bounds[k])
            else:
                why = again.error or f"it answered {again.value!r}"
                results[k] = at_bound.undecided(results[k], value, bounds[k], why)
        return replace(run, results=tuple(results))

    # --- running ---------------------------------------------------------------------------------

    def _call(
        self, *, model: Path, properties: Sequence[NamedProperty], spec: str, exact: bool, model_type: str | None
    ) -> _Proc:
        # the budget is per property: a call with n properties may take n budgets
        timeout = self.budget * max(1, len(properties))
        what = "PRISM -exact" if exact else f"PRISM -{self.method}"
        what += (
            f" ({len(properties)} properties)"
            if len(properties) > 1
            else f" {properties[0].name}"
            if properties
            else ""
        )
        with process.call_folder() as tmp:
            props_file = tmp / "props.props"
            export = tmp / "results.csv"
            write_property_file(props_file, [replace(p, text=prism_text(p.text)) for p in properties])
            cmd = self.command(
                model=model, props_file=props_file, spec=spec, export=export, exact=exact, model_type=model_type
            )
            try:
                proc = self._run(cmd, cwd=tmp, timeout=timeout, what=what, model=model.name)
            except OSError as exc:
                raise EngineUnavailable(f"{PRISM_HINT} ({exc})") from None
            csv_text = export.read_text(encoding="utf-8") if export.is_file() and not proc.timed_out else None
        code = proc.returncode if proc.returncode is not None else -int(signal.SIGKILL)
        return _Proc(
            cmd,
            proc.stdout,
            proc.stderr,
            code,
            parse_prism_stdout(proc.stdout, exit_code=code),
            csv_text,
            timeout if proc.timed_out else None,
        )

    def _run(self, cmd: list[str], *, cwd: Path, timeout: float, what: str, model: str) -> process.Finished:
        """On the server when there is one for this executable (and no extra arguments, which
        may name files relative to a working directory), else as its own process."""
        srv = self.server
        if srv is not None and srv.stopped:
            raise ServerStopped(f"{model}: not run, the PRISM server was stopped (the run is ending)")
        if srv is not None and srv.alive and not self.extra_args and cmd[0] == srv.executable:
            try:
                return srv.run(cmd, cwd=cwd, timeout=timeout, what=what, model=model)
            except ServerLost:
                pass  # nothing was said about this call: run it as its own process
        return process.run(cmd, cwd=cwd, timeout=timeout, what=what, model=model)

    def _fatal(self, model: Path, p: _Proc) -> PrismRunError:
        first = p.parsed.errors[0] if p.parsed.errors else (p.stderr.strip().splitlines() or ["no message"])[0]
        if not _model_was_read(p.stdout) and MODEL_FAULT.match(first):
            return PrismModelError(
                f"{model}: {first.rstrip('.')}",
                command=p.command,
                stdout=p.stdout,
                stderr=p.stderr,
                returncode=p.returncode,
            )
        return PrismRunError(
            f"{model}: PRISM failed (exit {p.returncode}): {first}",
            command=p.command,
            stdout=p.stdout,
            stderr=p.stderr,
            returncode=p.returncode,
        )

    def _isolated(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        spec: str,
        bindings: Sequence[Mapping[str, object]],
        exact: bool,
        model_type: str | None,
    ) -> list[CheckRun]:
        """All properties in one call; after a fatal exit, the unfinished ones one by one."""
        version = self.version()
        unique, numbers = distinct(properties)
        p = self._call(model=model, properties=unique, spec=spec, exact=exact, model_type=model_type)
        if p.timed_out_after is not None:
            return self._timed_out(p, properties, bindings, exact, version, numbers)
        failed = p.returncode != 0 or (p.parsed.errors and not p.parsed.blocks)
        if failed and not (_model_was_read(p.stdout) and properties):
            raise self._fatal(model, p)
        runs = self._combine(p, properties, bindings, exact, version, numbers)
        fault = _model_fault(runs)
        if fault is not None:
            raise PrismModelError(
                f"{model}: {fault}", command=p.command, stdout=p.stdout, stderr=p.stderr, returncode=p.returncode
            )
        if not failed:
            return runs
        fatal = p.parsed.errors[0] if p.parsed.errors else f"PRISM exited with code {p.returncode}"
        redo = [k for k, prop in enumerate(properties) if any(not run.results[k].ok for run in runs)]
        if len(properties) == 1:  # this property alone stops PRISM: it is its error
            fatal = located(properties[0], fatal)
            return [
                replace(run, results=tuple(self._mark(r, fatal) if not r.ok else r for r in run.results))
                for run in runs
            ]
        results = [list(run.results) for run in runs]
        for k in redo:
            single = self._isolated(
                model=model,
                properties=[properties[k]],
                spec=spec,
                bindings=bindings,
                exact=exact,
                model_type=model_type,
            )
            for pos, run in enumerate(single):
                results[pos][k] = run.results[0]
        if len(redo) == len(properties) and all(r.error == unsupported_message(fatal) for res in results for r in res):
            raise self._fatal(model, p)  # not a property's fault: every one alone fails the same way
        note = f"PRISM stopped on the batch ({fatal}); {len(redo)} property(ies) re-run one by one"
        return [replace(run, results=tuple(res), notes=run.notes + (note,)) for run, res in zip(runs, results)]

    def _timed_out(
        self,
        p: _Proc,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool,
        version: str,
        numbers: Sequence[int],
    ) -> list[CheckRun]:
        """A call killed at its budget: what PRISM printed before is kept (its log has each
        finished property's result), every property without a result timed out."""
        runs = self._combine(p, properties, bindings, exact, version, numbers)
        why = f"PRISM was stopped after {p.timed_out_after:g} s ({len(properties)} property(ies) in the call)"
        out = []
        for run in runs:
            results = tuple(
                timed_out_result(prop, self.budget, why, seconds=r.seconds)
                if (r.error or "").startswith(NO_RESULT)
                else r
                for r, prop in zip(run.results, properties)
            )
            out.append(replace(run, results=results, notes=run.notes + (why,)))
        return out

    @staticmethod
    def _mark(r: PropertyResult, fatal: str) -> PropertyResult:
        return replace(
            r, value=None, exact=None, lower=None, upper=None, kind="numeric", error=unsupported_message(fatal)
        )

    def _combine(
        self,
        p: _Proc,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool,
        version: str,
        numbers: Sequence[int],
    ) -> list[CheckRun]:
        tables = parse_results_csv(p.csv_text) if p.csv_text else []
        runs = combine_prism_output(
            properties=properties,
            bindings=bindings,
            indices=numbers,
            stdout=p.parsed,
            tables=tables,
            exact=exact,
            engine_version=version,
        )
        prec = self.precision(model_type=runs[0].model_type if runs else None, exact=exact)
        return [replace(run, precision=prec) for run in runs]
