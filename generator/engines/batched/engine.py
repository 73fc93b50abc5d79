"""The batched Storm engine: one stormpy build, every query of the fragment in one pass.

``check`` builds the model once with stormpy (with every property and every atom of them, so
that Storm builds their labels and reward structures), reads Storm's matrix, labels and
reward vectors (:mod:`.arrays`) and answers every query of the batched fragment
(:mod:`.evaluate`) in one forward pass. A property outside it -- and every property of an
exact run, which Storm's exact engine answers in fractions -- is checked by Storm's own
per-property engine (:class:`generator.engines.storm.StormEngine`), and its note says why.

With ``reference`` Storm's per-property check runs as well on the batched properties --
every one (``reference=1``, ``--reference all``) or every k-th of them in name order from an
offset read from the point (``reference=k``, :func:`reference_sample`; ``hrc verify``'s
default, k = REFERENCE_SAMPLE, so that over a sweep's points every property is compared
somewhere) -- and each compared value must equal Storm's within BATCHED_REL (a threshold:
the same verdict); a difference makes that property an error naming both values.
"""

from __future__ import annotations

__all__ = [
    "BatchedStormEngine",
    "Explained",
    "NOTE",
    "REFERENCE_DIFFERS",
    "REFERENCE_NOTE",
    "REFERENCE_SAMPLE",
    "explain",
    "explain_on_fast_path",
    "reference_sample",
    "same_value",
]

import contextlib
import dataclasses
import functools
import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from generator.engines import activity
from generator.engines.base import CheckRun, PropertyResult, error_result
from generator.engines.batched import direct
from generator.engines.batched.arrays import ModelFormatError, from_storm
from generator.engines.batched.evaluate import Job, MissingLabel, NotBatched, atoms, check_shape, evaluate, parts
from generator.engines.compact_translate import Untranslatable, explain_property, model_facts
from generator.engines.compact_translate.fragment import read
from generator.engines.storm import StormEngine, instantiate, load_program
from generator.engines.storm import validity
from generator.engines.storm.program import constant_values, model_kind, stormpy_module
from generator.props.files import NamedProperty, expand_property_text
from generator.tolerances import BATCHED_ABS, BATCHED_REL

NOTE = "batched: one forward pass on the built model (floating point)"
REFERENCE_NOTE = "equals Storm's per-property value"
REFERENCE_DIFFERS = "batched vs Storm per property: "
REFERENCE_SAMPLE = 4
"""``hrc verify``'s reference: Storm per property on every 4th batched property of each point."""


def reference_sample(names: Sequence[str], every: int, salt: str) -> set[str]:
    """The batched properties Storm checks again at one point: all of them (``every`` <= 1),
    else every ``every``-th in name order from an offset read from ``salt`` (the model file
    and the constants), so that the points of a sweep compare different ones."""
    if every <= 1:
        return set(names)
    offset = int(hashlib.sha256(salt.encode()).hexdigest(), 16) % every
    return {n for i, n in enumerate(sorted(names)) if i % every == offset}


def same_value(a: float | bool, b: float | bool | None) -> bool:
    """A batched value equals Storm's per-property one (BATCHED_REL relative, with the
    absolute floor BATCHED_ABS of summing a probability distribution)."""
    if isinstance(a, bool) or isinstance(b, bool) or b is None or a == b:
        return a == b
    return abs(a - b) <= max(BATCHED_REL * max(abs(a), abs(b)), BATCHED_ABS)


@dataclass(frozen=True)
class Explained:
    """How a property is answered: batched, or by Storm per property and why."""

    name: str
    batched: bool
    reason: str


@dataclass(frozen=True)
class BatchedStormEngine:
    name: str = "storm"
    qualitative_by_graph: ClassVar[bool] = True  # bounds of 0 or 1 go to Storm (qualitative.py)
    reference: int = 0  # 0: none; 1: every batched property; k: every k-th (reference_sample)
    storm: StormEngine = field(default_factory=StormEngine)
    direct_from: int | None = direct.DIRECT_FROM  # valuations from which direct.py builds (None: never)

    def available(self) -> bool:
        return self.storm.available()

    def unavailable_reason(self) -> str:
        return self.storm.unavailable_reason()

    def version(self) -> str:
        ref = {0: "", 1: ", every value also by Storm per property"}.get(
            int(self.reference), f", 1 in {int(self.reference)} values also by Storm per property"
        )
        return f"{self.storm.version()}; batched{ref}"

    def check_sweep(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool = False,
    ) -> list[CheckRun]:
        return [self.check(model=model, properties=properties, constants=b, exact=exact) for b in bindings]

    def check(
        self, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool = False
    ) -> CheckRun:
        if exact or not properties:
            return self.storm.check(model=model, properties=properties, constants=constants, exact=exact)
        model = Path(model)
        stormpy = stormpy_module()
        prog = instantiate(_program(model), constants=constants, path=model, properties=properties)
        if model_kind(prog) != "DTMC":
            return self._storm_only(model, properties, constants, "not a DTMC")
        ints = _ints(prog, constants)
        use_direct = self.direct_from is not None and direct.worthwhile(prog, self.direct_from)
        jobs, why, exprs = self._jobs(stormpy, prog, properties, ints, want_exprs=use_direct)
        t0 = time.perf_counter()
        values: dict[str, Any] = {}
        run_notes: list[str] = []
        builder = "Storm"
        states = transitions = None
        if jobs and use_direct:
            with activity.doing(self.name, model.name, f"direct build and batched pass ({len(jobs)} properties)"):
                try:
                    arrays = _direct(stormpy, prog, model, exprs)
                except direct.NotBuilt as exc:
                    run_notes.append(f"built by Storm: {exc}")
                else:
                    states, transitions = arrays.states, int(arrays.matrix.nnz)
                    activity.sized(states)
                    self._check_rows(prog, model, arrays)
                    values = evaluate(arrays, [job for _, _, job in jobs.values()])
                    if any(isinstance(v, MissingLabel) for v in values.values()):
                        values = {}
                    else:
                        builder = BUILT_DIRECT
        if jobs and not values:
            # one step for the progress line (and for the budget: it cannot be split)
            with activity.doing(self.name, model.name, f"batched pass ({len(jobs)} properties)"):
                # the queries alone: Storm labels each maximal subformula of atoms, which
                # the pass reads (evaluate.parts); an atom left without one (rare) is built
                # in a second build with every atom of the queries
                queries = [q for q, _, _ in jobs.values()]
                for formulas in (queries, queries + [x for _, xs, _ in jobs.values() for x in xs]):
                    built = stormpy.build_model(prog, formulas)
                    states, transitions = int(built.nr_states), int(built.nr_transitions)
                    activity.sized(states)
                    try:
                        arrays = from_storm(stormpy, built)
                    except ModelFormatError as exc:
                        return self._storm_only(model, properties, constants, str(exc))
                    self._check_rows(prog, model, arrays)
                    values = evaluate(arrays, [job for _, _, job in jobs.values()])
                    if not any(isinstance(v, MissingLabel) for v in values.values()):
                        break
        seconds = time.perf_counter() - t0
        for name, v in values.items():
            if isinstance(v, NotBatched):
                why[name] = str(v)
        rest = [p for p in properties if p.name in why]
        run_s = self.storm.check(model=model, properties=rest, constants=constants) if rest else None
        done = [p for p in properties if p.name not in why]
        salt = f"{model.name}|{sorted((str(k), str(v)) for k, v in constants.items())}"
        compared = reference_sample([p.name for p in done], int(self.reference), salt) if self.reference else set()
        again = [p for p in done if p.name in compared]
        run_ref = self.storm.check(model=model, properties=again, constants=constants) if again else None
        results = []
        for p in properties:
            if p.name in why:
                assert run_s is not None
                r = run_s.result(p.name)
                note = f"Storm per property: {why[p.name]}"
                results.append(dataclasses.replace(r, note=f"{r.note}; {note}" if r.note else note))
                continue
            v = values[p.name]
            bounded = v.lower is not None and not isinstance(v.value, bool)
            res = PropertyResult(
                name=p.name,
                text=p.text,
                value=v.value,
                exact=None,
                lower=v.lower,
                upper=v.upper,
                kind="sound-bounds" if bounded or isinstance(v.value, bool) else "numeric",
                error=None,
                seconds=seconds / max(1, len(done)),
                note=f"{NOTE}; built by {builder}",
            )
            if run_ref is not None and p.name in compared:
                res = _against(res, run_ref.result(p.name))
            results.append(res)
        if run_s is not None:
            states = states if states is not None else run_s.states
            transitions = transitions if transitions is not None else run_s.transitions
            run_notes.append(f"{len(rest)} properties checked by Storm per property")
        if run_ref is not None:
            run_notes.append(
                f"{len(again)} of {len(done)} batched values cross-checked against Storm's per-property check "
                f"(BATCHED_REL {BATCHED_REL:g}, BATCHED_ABS {BATCHED_ABS:g})"
            )
        base = run_s or run_ref
        return CheckRun(
            engine=self.name,
            engine_version=self.version(),
            constants=dict(constants),
            states=states,
            transitions=transitions,
            choices=None,
            observations=None,
            build_seconds=seconds + (run_s.build_seconds if run_s else 0.0),
            results=tuple(results),
            model_type="DTMC",
            notes=(
                f"{len(done)} properties batched ({NOTE}; built by {builder})",
                *run_notes,
                *(base.notes if base else ()),
            ),
            precision=(
                f"batched forward pass on the model built by {builder}: floating point, bounds from "
                "the rounding-error bound of its sums of nonnegative products"
                + (f"; per property: {run_s.precision}" if run_s else "")
            ),
        )

    # -- helpers -----------------------------------------------------------------------------

    def _jobs(
        self,
        stormpy: Any,
        prog: Any,
        properties: Sequence[NamedProperty],
        ints: Mapping[str, int],
        *,
        want_exprs: bool = False,
    ) -> tuple[dict[str, tuple[Any, list[Any], Job]], dict[str, str], dict[str, Any]]:
        """Each property read into a job, with its Storm query and the Storm formulas of its
        atoms (parsed in one call with the texts of its subformulas, whose Storm names the
        job's labels map; one by one only if that call fails, to find the property Storm
        rejects); with ``want_exprs``, Storm's expression of each label name (for direct.py)."""
        read_: dict[str, tuple[list[str], list[str], Any, Any]] = {}
        why: dict[str, str] = {}
        for p in properties:
            try:
                read_[p.name] = _read(p, ints)
            except (Untranslatable, NotBatched) as exc:
                why[p.name] = str(exc)
        texts = [t for ts, _, _, _ in read_.values() for t in ts]
        try:
            flat = stormpy.parse_properties(";\n".join(texts), prog) if texts else []
        except Exception:  # noqa: BLE001 - one text Storm rejects: parse them one by one below
            flat = None
        jobs: dict[str, tuple[Any, list[Any], Job]] = {}
        exprs: dict[str, Any] = {}
        i = 0
        for name, (ts, atom_texts, op, frag) in read_.items():
            if flat is not None and len(flat) == len(texts):
                parsed = dict(zip(ts, flat[i : i + len(ts)]))
                i += len(ts)
            else:
                try:
                    parsed = {t: stormpy.parse_properties(t, prog)[0] for t in [ts[0], *atom_texts]}
                except Exception as exc:  # noqa: BLE001 - Storm's per-property check reports it
                    why[name] = f"Storm does not parse it: {str(exc).splitlines()[0]}"
                    continue
                for t in ts[1:]:
                    if t not in parsed:
                        with contextlib.suppress(Exception):  # a subformula Storm does not read alone: its atoms serve
                            parsed[t] = stormpy.parse_properties(t, prog)[0]
            labels = {}
            for t, q in parsed.items():
                if t == ts[0]:
                    continue
                raw = q.get_raw_formula()
                labels[t] = str(raw)
                if want_exprs and hasattr(raw, "get_expression"):  # an atomic expression, not a label
                    exprs[labels[t]] = raw.get_expression()
            jobs[name] = (parsed[ts[0]], [parsed[t] for t in atom_texts], Job(name, op, frag, labels))
        return jobs, why, exprs

    def _check_rows(self, prog: Any, model: Path, arrays: Any) -> None:
        """PRISM's probability-sum check (validity.py) on every row of the built model: a
        command whose probabilities do not sum to one leaves a row that does not (Storm does not
        normalise), in every state where it is enabled."""
        sums = np.asarray(arrays.matrix.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums - 1.0) > validity.SUM_TOLERANCE)
        if len(bad):
            total = float(sums[bad[0]])
            side = "more" if total > 1 else "less"
            raise validity.InvalidModel(
                f"{model}: probabilities sum to {side} than one (e.g. {total:.12g}) in row "
                f"{int(bad[0])} of the built model, which PRISM rejects"
            )

    def _storm_only(
        self, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], reason: str
    ) -> CheckRun:
        run = self.storm.check(model=model, properties=properties, constants=constants)
        note = f"Storm per property: {reason}"
        return dataclasses.replace(
            run,
            results=tuple(dataclasses.replace(r, note=f"{r.note}; {note}" if r.note else note) for r in run.results),
        )


_PROGRAMS: dict[tuple[str, int, int], Any] = {}
_TEXTS: dict[tuple[str, int, int], str] = {}

BUILT_DIRECT = "direct.py (Storm's program explored with numpy)"


def _version(path: Path) -> tuple[str, int, int]:
    """A model file's version: path, modification time, size (the caches' key)."""
    st = path.stat()
    return (str(path.resolve()), st.st_mtime_ns, st.st_size)


def _direct(stormpy: Any, prog: Any, model: Path, exprs: Mapping[str, Any]) -> Any:
    """The arrays of the instantiated program from direct.py (NotBuilt: Storm builds it)."""
    key = _version(model)
    if key not in _TEXTS:
        if len(_TEXTS) > 8:
            _TEXTS.clear()
        _TEXTS[key] = model.read_text()
    return direct.build_program(stormpy, prog, _TEXTS[key], exprs)


def _program(path: Path) -> Any:
    """The parsed program of a model file, once per file version (a sweep checks each compact
    model at three strategies)."""
    key = _version(path)
    if key not in _PROGRAMS:
        if len(_PROGRAMS) > 8:
            _PROGRAMS.clear()
        _PROGRAMS[key] = load_program(path)
    return _PROGRAMS[key]


def _read(p: NamedProperty, ints: Mapping[str, int]) -> tuple[list[str], list[str], Any, Any]:
    """The query's text and the texts of its subformulas of atoms (evaluate.parts), the texts
    of its atoms (a subset of those), the operator and its fragment."""
    text = expand_property_text(p, constants={}) if p.declarations else p.text
    return _read_text(text, tuple(sorted(ints.items())))


@functools.lru_cache(maxsize=4096)
def _read_text(text: str, ints: tuple[tuple[str, int], ...]) -> tuple[list[str], list[str], Any, Any]:
    """:func:`_read` of a text, memoised (a sweep reads the same texts with the same
    constants at every point; the fragment reading is memoised too, its nodes are frozen and
    the lists returned are only read; NotBatched is raised, not cached)."""
    try:
        op, frag = read(text, dict(ints))
        check_shape(op)
    except Untranslatable as exc:
        raise NotBatched(str(exc)) from None
    subs = list(dict.fromkeys(parts(frag, op.path)))
    return [text, *subs], list(dict.fromkeys(atoms(frag, op.path))), op, frag


def explain(
    engine: BatchedStormEngine, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object]
) -> list[Explained]:
    """Per property: batched, or why Storm checks it per property (without building)."""
    prog = instantiate(_program(Path(model)), constants=constants, path=Path(model), properties=properties)
    ints = _ints(prog, constants)
    out = []
    for p in properties:
        try:
            _read(p, ints)
            out.append(Explained(p.name, True, "batched"))
        except NotBatched as exc:
            out.append(Explained(p.name, False, str(exc)))
    return out


def _ints(prog: Any, constants: Mapping[str, object]) -> dict[str, int]:
    return {
        k: v
        for k, v in {**constant_values(prog), **constants}.items()
        if isinstance(v, int) and not isinstance(v, bool)
    }


def explain_on_fast_path(p: NamedProperty, full_text: str) -> str:
    """How the sweep runner answers ``p`` on a model of this toolkit (the full DTMC's text):
    on the compact form, batched or by Storm per property, or on the full model -- and why
    (``hrc check --explain``). Read from the texts alone; nothing is built."""
    text = expand_property_text(p, constants={}) if p.declarations else p.text
    try:
        facts = model_facts(full_text)
    except Untranslatable as exc:
        return f"full model ({exc}); {_batched_text(p, text, {})}"
    t = explain_property(text, facts)
    if isinstance(t, str):
        return f"full model, not the compact form: {t}; {_batched_text(p, text, {'N': facts.rounds})}"
    try:
        value_complement = t.complement and read(t.text, {})[0].bound is None  # a bound is flipped instead
    except Untranslatable:
        value_complement = t.complement
    head = f"compact form as {'1 - ' if value_complement else ''}{t.text} ({t.rule})"
    return f"{head}; {_batched_text(p, t.text, {'N': facts.rounds})}"


def _batched_text(p: NamedProperty, text: str, ints: Mapping[str, int]) -> str:
    try:
        _read(dataclasses.replace(p, text=text, declarations=()), ints)
    except NotBatched as exc:
        return f"Storm per property: {exc}"
    return "batched (one forward pass)"


def _against(res: PropertyResult, ref: PropertyResult) -> PropertyResult:
    if ref.error is not None:
        return error_result(
            res,
            f"{REFERENCE_DIFFERS}Storm's per-property check failed where the batched pass gave "
            f"{res.value!r}: {ref.error}",
        )
    if same_value(res.value, ref.value):  # type: ignore[arg-type]
        return dataclasses.replace(
            res,
            note=f"{res.note}; {REFERENCE_NOTE} (BATCHED_REL {BATCHED_REL:g}, BATCHED_ABS {BATCHED_ABS:g})",
        )
    return error_result(
        res,
        f"{REFERENCE_DIFFERS}batched value {res.value!r} differs from Storm's per-property value "
        f"{ref.value!r} by more than BATCHED_REL {BATCHED_REL:g} (BATCHED_ABS {BATCHED_ABS:g})",
    )
