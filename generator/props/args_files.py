"""``PROPS.args`` files beside a property file, as PRISM's test harness (prism-auto) uses them.

Each non-blank line is one run's PRISM switches (``# ...`` lines are comments). What they
mean here:

* ``-const SPEC`` (repeatable): constant values, PRISM's syntax (``N=2:4,p=0.5``);
* ``-exact``: exact arithmetic; ``-dtmc``/``-ctmc``/``-mdp``: the model type PRISM should
  take (it overrides the file's keyword); ``-prop N``/``-property N``: only that property;
* engine and solver switches (``-ex``, ``-mtbdd``, ``-s``, ``-h``, ``-gs``, ``-epsilon 1e-8``,
  ...) choose *how* PRISM computes, not *what*: ignored (listed in the run's notes);
* ``-fair`` (fairness for MDPs) and ``-param`` change what is computed and have no
  counterpart here: the run is unsupported with that reason.

Runs that are the same after this mapping are one run (``-ex`` and ``-mtbdd`` lines differ
only in PRISM's engine). A model's own ``MODEL.args`` (``3x3grid_bounded.prism.args``:
``-const K=2``) is read too: as in PRISM's harness (prism-auto), every line of it is combined
with every line of the ``PROPS.args`` (:func:`combine`).
"""

from __future__ import annotations

__all__ = ["RunOptions", "args_file_for", "combine", "parse_args_line", "read_args_file"]

import shlex
from dataclasses import dataclass
from pathlib import Path

from generator.errors import PropertyFileError

_IGNORED_WITH_VALUE = {
    "-epsilon",
    "-e",
    "-maxiters",
    "-precision",
    "-sumroundoff",
    "-heuristic",
    "-cuddmaxmem",
    "-javamaxmem",
    "-javastack",
    "-engine",
    "-timeout",
    "-sbmax",
    "-gsmax",
    "-sbl",
    "-gsl",
    "-omega",
    "-gridresolution",
    "-exportresults",
    "-exportstrat",
    "-exportadv",
    "-exportmodel",
    "-exporttrans",
    "-exportstates",
    "-exportlabels",
    "-exportprism",
    "-simsamples",
    "-simconf",
    "-simwidth",
    "-simapprox",
    "-simmaxpath",
    "-simpathlen",
    "-simmethod",
    "-multimaxpoints",
    "-paretoepsilon",
    "-cuddepsilon",
    "-lpsolver",
    "-ddextrareachvars",
    "-ddextraactionvars",
    "-mainlog",
    "-techlog",
    "-ltl2datool",
    "-ltl2dasyntax",
    "-exportvector",
    "-importmodel",
    "-transientmethod",
    "-steadystatemethod",
    "-mdpsolnmethod",
    "-ptamethod",
    "-seed",
}
_IGNORED = {
    "-ex",
    "-explicit",
    "-m",
    "-mtbdd",
    "-s",
    "-sparse",
    "-h",
    "-hybrid",
    "-gs",
    "-gaussseidel",
    "-jacobi",
    "-jor",
    "-pow",
    "-power",
    "-bgs",
    "-bgaussseidel",
    "-sor",
    "-psor",
    "-bpsor",
    "-valiter",
    "-politer",
    "-modpoliter",
    "-linprog",
    "-lp",
    "-intervaliter",
    "-ii",
    "-topological",
    "-nopre",
    "-pre",
    "-fixdl",
    "-noprob0",
    "-noprob1",
    "-relative",
    "-absolute",
    "-nocompact",
    "-noexportheaders",
    "-test",
    "-testall",
    "-exact-lp",
    "-sim",
    "-bscc",
    "-nobscc",
    "-symm",
    "-fb",
    "-mdpmultistrat",
    "-prodmodelcheck",
    "-noprobchecks",
    "-nossdetect",
    "-ssdetect",
    "-zerorewardcheck",
    "-nozerorewardcheck",
    "-dd",
    "-nodd",
    "-pathviaautomata",  # PRISM computes every path formula through an automaton: the same values
    "-pareto",  # multi(...) with two numerical objectives is a Pareto curve here anyway
    "-buildall",
    "-pgs",
}
_UNSUPPORTED = {"-fair": "PRISM's fairness option for MDPs (-fair)", "-param": "PRISM's parametric mode (-param)"}
_MODEL_TYPES = {"-dtmc": "dtmc", "-ctmc": "ctmc", "-mdp": "mdp"}


@dataclass(frozen=True)
class RunOptions:
    """One run: from the command line, or one line of a ``.args`` file."""

    const: str = ""
    exact: bool = False
    model_type: str | None = None
    props: tuple[str, ...] = ()
    unsupported: str | None = None  # why this run cannot be done here
    ignored: tuple[str, ...] = ()  # PRISM switches without meaning here
    source: str = ""  # "file.args:3" or "" (the command line)

    def key(self) -> tuple[object, ...]:
        return (self.const, self.exact, self.model_type, self.props, self.unsupported)

    def describe(self) -> str:
        parts = []
        if self.const:
            parts.append(f"-const {self.const}")
        if self.exact:
            parts.append("-exact")
        if self.model_type:
            parts.append(f"-{self.model_type}")
        if self.props:
            parts.append(f"-prop {','.join(self.props)}")
        return " ".join(parts) or "(no options)"


def args_file_for(props: Path) -> Path:
    return Path(str(props) + ".args")


def parse_args_line(line: str, *, source: str = "") -> RunOptions:
    try:
        words = shlex.split(line, comments=True)
    except ValueError as exc:
        raise PropertyFileError(f"{source}: cannot read the options: {exc}") from None
    consts: list[str] = []
    exact = False
    model_type = None
    props: list[str] = []
    ignored: list[str] = []
    unsupported = None
    i = 0
    while i < len(words):
        w = words[i]
        value = words[i + 1] if i + 1 < len(words) else None
        if w in ("-const", "-prop", "-property") or w in _IGNORED_WITH_VALUE:
            if value is None:
                raise PropertyFileError(f"{source}: {w} needs a value")
            if w == "-const":
                consts.append(value)
            elif w in ("-prop", "-property"):
                props.extend(v for v in value.split(",") if v)
            else:
                ignored.append(f"{w} {value}")
            i += 2
            continue
        if w == "-exact":
            exact = True
        elif w in _MODEL_TYPES:
            model_type = _MODEL_TYPES[w]
        elif w in _UNSUPPORTED:
            unsupported = unsupported or _UNSUPPORTED[w]
        else:
            ignored.append(w)
        i += 1
    return RunOptions(
        const=",".join(consts),
        exact=exact,
        model_type=model_type,
        props=tuple(props),
        unsupported=unsupported,
        ignored=tuple(ignored),
        source=source,
    )


def read_args_file(path: Path) -> list[RunOptions]:
    """The distinct runs of an ``.args`` file (empty when there is none)."""
    if not path.is_file():
        return []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise PropertyFileError(f"{path}: cannot read: {exc}") from None
    runs: list[RunOptions] = []
    seen: set[tuple[object, ...]] = set()
    for n, line in enumerate(lines, start=1):
        if not line.strip() or line.strip().startswith("#"):
            continue
        opts = parse_args_line(line, source=f"{path}:{n}")
        if opts.key() in seen:
            continue
        seen.add(opts.key())
        runs.append(opts)
    return runs


def combine(model_runs: list[RunOptions], props_runs: list[RunOptions]) -> list[RunOptions]:
    """Each ``MODEL.args`` line with each ``PROPS.args`` line (either list may be empty)."""
    if not model_runs:
        return props_runs
    if not props_runs:
        return model_runs
    out: list[RunOptions] = []
    seen: set[tuple[object, ...]] = set()
    for m in model_runs:
        for p in props_runs:
            r = RunOptions(
                const=",".join(c for c in (m.const, p.const) if c),
                exact=m.exact or p.exact,
                model_type=p.model_type or m.model_type,
                props=m.props + p.props,
                unsupported=m.unsupported or p.unsupported,
                ignored=m.ignored + p.ignored,
                source=f"{m.source} + {p.source}",
            )
            if r.key() not in seen:
                seen.add(r.key())
                out.append(r)
    return out
