"""The engine interface, tested with the same expectations on every available engine.

Golden values are derived by hand in the comments of tests/corpus/*.{pm,nm,sm,pomdp};
tolerances are stated per assertion. PRISM-backed cases skip (with PRISM's one-line
install hint) when the CLI is absent; that skip lives in :func:`require` only.
"""

from __future__ import annotations

import math
import os
import sys
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from generator.engines import get_engine
from generator.engines.base import CheckRun, Engine, PropertyResult, format_result
from generator.engines.crosscheck import compare_results, cross_check
from generator.engines.prism import PRISM_HINT, PrismEngine, PrismRunError, prism_const_specs
from generator.engines.storm import StormEngine, load_program
from generator.errors import CrossCheckMismatch, EngineError
from generator.props.files import NamedProperty, read_properties

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
SHARED = Path(os.environ.get("HRC_SHARED") or Path(__file__).resolve().parents[3] / "shared")  # beside the clone
SAMPLES = SHARED / "prism-output"

ENGINES: list[Engine] = [StormEngine(), PrismEngine()]


def require(engine: Engine) -> Engine:
    """The one place where engine-dependent tests skip."""
    if not engine.available():
        pytest.skip(f"{engine.name} unavailable: {engine.unavailable_reason()}")
    return engine


@pytest.fixture(params=ENGINES, ids=lambda e: e.name)
def engine(request: pytest.FixtureRequest) -> Engine:
    return require(request.param)


def props(name: str, model: str | None = None) -> list[NamedProperty]:
    if model:
        load_program(CORPUS / model)  # the model must load before its properties are read
    return read_properties(path=CORPUS / name)


def by_name(run: CheckRun) -> dict[str, PropertyResult]:
    return {r.name: r for r in run.results}


def value(r: PropertyResult) -> float:
    assert r.error is None, r.error
    assert r.value is not None and not isinstance(r.value, bool), r
    return float(r.value)


# --- the shared interface --------------------------------------------------------------------


def test_dtmc_closed_forms(engine: Engine) -> None:
    run = engine.check(model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={"p": Fraction(1, 2)})
    r = by_name(run)
    assert run.engine == engine.name and run.engine_version
    assert (run.states, run.transitions) == (3, 5)  # s0, s1: two successors each; s2: a self-loop
    assert run.choices is None and run.observations is None
    assert value(r["reach"]) == pytest.approx(1.0, abs=1e-9)
    assert value(r["steps"]) == pytest.approx(6.0, rel=1e-8)  # (1+p)/p^2
    assert value(r["moves"]) == pytest.approx(12.0, rel=1e-8)
    assert value(r["within3"]) == pytest.approx(0.375, abs=1e-12)  # p^2 (2-p)
    assert r["prop5"].value is True  # P>=0.3 [F<=3 goal]
    assert value(r["prop6"]) == pytest.approx(0.75, abs=1e-12)  # 1 - p^2
    assert value(r["prop7"]) == pytest.approx(2.0, abs=1e-12)
    assert value(r["prop8"]) == pytest.approx(1.0, abs=1e-9)  # variable expression F s=1
    assert value(r["worst"]) == pytest.approx(6.0, rel=1e-8)  # filter(max, ..., s<2)
    assert value(r["prop10"]) == pytest.approx(5.0, rel=1e-8)  # filter(avg, ..., s<2)
    assert r["prop11"].value is True  # filter(forall, ...)
    assert value(r["prop12"]) == 2  # filter(count, !"goal", true)


def test_dtmc_exact_fractions(engine: Engine) -> None:
    run = engine.check(
        model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={"p": Fraction(1, 5)}, exact=True
    )
    r = by_name(run)
    assert r["steps"].kind == "exact" and Fraction(r["steps"].exact) == 30  # (1+p)/p^2 at p=1/5
    assert Fraction(r["moves"].exact) == 60
    if engine.name == "prism":  # PRISM 4.10's exact engine has no bounded until and no R[I=k] (14_exact.csv)
        assert r["within3"].unsupported and "Bounded until" in r["within3"].error
        assert r["prop5"].unsupported and r["prop6"].unsupported and "I operator" in r["prop6"].error
        assert Fraction(r["prop10"].exact) == Fraction(55, 2)  # avg of E0 = 30 and E1 = 1 + (1-p) E0 = 25
        return
    assert Fraction(r["within3"].exact) == Fraction(9, 125)  # p^2 (2-p)
    assert Fraction(r["prop6"].exact) == Fraction(24, 25)
    assert r["prop5"].value is False


def test_sweep_returns_one_run_per_binding(engine: Engine) -> None:
    bindings = [{"p": Fraction(1, 5)}, {"p": Fraction(1, 2)}, {"p": 1}]
    runs = engine.check_sweep(model=CORPUS / "chain3.pm", properties=props("chain3.props")[:2], bindings=bindings)
    assert [dict(r.constants) for r in runs] == bindings
    assert [value(by_name(r)["steps"]) for r in runs] == pytest.approx([30.0, 6.0, 2.0], rel=1e-8)


def test_property_file_constants_and_labels(engine: Engine) -> None:
    ps = props("chain3_decl.props", "chain3.pm")
    runs = engine.check_sweep(
        model=CORPUS / "chain3.pm",
        properties=ps,
        bindings=[{"p": Fraction(1, 2), "T": 2}, {"p": Fraction(1, 2), "T": 3}],
    )
    assert [value(by_name(r)["bounded"]) for r in runs] == pytest.approx([0.25, 0.375], abs=1e-12)
    assert value(by_name(runs[0])["leave"]) == pytest.approx(0.5, abs=1e-12)
    assert by_name(runs[0])["prop3"].value is True


def test_property_file_formulas(engine: Engine) -> None:
    """A formula declaration in the property file, used in a property and in a label: PRISM
    4.10 rejects the declaration itself, so the PRISM engine inlines it (p and p^2 by hand)."""
    ps = props("chain3_formula.props", "chain3.pm")
    r = by_name(engine.check(model=CORPUS / "chain3.pm", properties=ps, constants={"p": Fraction(1, 2)}))
    assert value(r["moved"]) == pytest.approx(0.5, abs=1e-12)
    assert value(r["done"]) == pytest.approx(0.25, abs=1e-12)


def test_ctmc_rates(engine: Engine) -> None:
    run = engine.check(model=CORPUS / "repair.sm", properties=props("repair.props"), constants={"lam": 2})
    r = by_name(run)
    assert run.model_type == "CTMC" and run.states == 2
    assert value(r["avail"]) == pytest.approx(0.4, rel=1e-6)  # lam/(lam+mu); Storm's CTMC steady state is not sound
    assert value(r["fail_by_1"]) == pytest.approx(1 - math.exp(-2), rel=1e-8)
    assert value(r["mttf"]) == pytest.approx(0.5, rel=1e-8)
    assert value(r["prop5"]) == pytest.approx(0.4 * (1 - (1 - math.exp(-5)) / 5), rel=1e-8)


def test_mdp_optimum(engine: Engine) -> None:
    run = engine.check(model=CORPUS / "choice.nm", properties=props("choice.props"), constants={"q": Fraction(1, 2)})
    r = by_name(run)
    assert run.model_type == "MDP" and (run.states, run.choices, run.transitions) == (3, 4, 6)
    assert value(r["pmax"]) == pytest.approx(1.0, abs=1e-9)
    assert value(r["pmin"]) == pytest.approx(0.9, abs=1e-12)
    assert value(r["rmin"]) == pytest.approx(1.0, abs=1e-12)
    assert value(r["rmax"]) == pytest.approx(2.0, rel=1e-8)  # 1/q tries
    assert value(r["pmax2"]) == pytest.approx(0.95, abs=1e-12)
    assert r["prop7"].value is True


def test_pomdp_gives_bounds_not_the_mdp_relaxation(engine: Engine) -> None:
    run = engine.check(model=CORPUS / "doors.pomdp", properties=props("doors.props"), constants={})
    r = by_name(run)
    assert run.model_type == "POMDP" and run.observations is not None
    for name, expected in (("win", 0.85), ("lose", 0.15), ("prize", 8.5)):
        res = r[name]
        assert res.kind == "pomdp-bounds", res
        assert res.lower is not None and res.upper is not None
        assert res.lower <= expected + 1e-9 and res.upper >= expected - 1e-9
        assert res.upper - res.lower <= 1e-6  # K=1 listen: beliefs are exact on the grid
    assert abs(value(r["win"]) - 1.0) > 0.1  # the fully observable MDP would say 1.0


def test_one_failing_property_keeps_the_others(engine: Engine) -> None:
    good = props("doors.props")[0]
    hidden = replace(good, name="hidden", text="Pmax=? [ F door=1 ]")  # target not observable
    run = engine.check(
        model=CORPUS / "doors.pomdp", properties=[good, hidden, replace(good, name="again")], constants={}
    )
    r = by_name(run)
    assert r["hidden"].error is not None and r["hidden"].value is None
    assert value(r["win"]) == pytest.approx(0.85, abs=1e-6)
    assert value(r["again"]) == pytest.approx(0.85, abs=1e-6)


# --- Storm specifics -------------------------------------------------------------------------------


STORM = StormEngine()


def test_storm_reports_sound_bounds_around_the_value() -> None:
    r = by_name(STORM.check(model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={"p": 0.5}))[
        "steps"
    ]
    assert r.kind == "sound-bounds"
    assert r.lower <= 6.0 <= r.upper and r.upper - r.lower <= 1e-8  # precision 1e-10 (relative) by default
    loose = StormEngine(precision=None)  # Storm's own default precision 1e-6
    r2 = by_name(loose.check(model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={"p": 0.5}))[
        "steps"
    ]
    assert r2.lower <= 6.0 <= r2.upper and r2.upper - r2.lower > 1e-7


def test_storm_exact_pomdp_and_mdp() -> None:
    r = by_name(STORM.check(model=CORPUS / "doors.pomdp", properties=props("doors.props"), constants={}, exact=True))
    assert r["win"].exact == "17/20" and r["lose"].exact == "3/20" and r["prize"].exact == "17/2"
    m = by_name(
        STORM.check(
            model=CORPUS / "choice.nm", properties=props("choice.props"), constants={"q": Fraction(1, 2)}, exact=True
        )
    )
    assert m["pmax2"].exact == "19/20" and m["rmax"].exact == "2"


def test_storm_pomdp_unsupported_queries_are_labelled() -> None:
    run = STORM.check(model=CORPUS / "doors.pomdp", properties=props("doors_unsupported.props"), constants={})
    reasons = [r.error for r in run.results]
    assert all(r.unsupported and r.value is None for r in run.results), reasons
    assert "bounded" in reasons[0] and "threshold" in reasons[1] and "not observable" in reasons[2]
    assert "X" in reasons[3] and "min or max" in reasons[4]


def test_storm_ctmc_instantaneous_reward_bug_is_still_there_and_avoided() -> None:
    """Storm 2.0.0 computes R[I=t] on repair.sm at time 2t; the engine computes it from the
    transient distribution instead (engines/storm/ctmc.py) and gets the value at t."""
    import stormpy

    prog = load_program(CORPUS / "repair.sm")
    prog, _ = stormpy.instantiate_constants(prog, {"lam": 2.0})
    prop = stormpy.parse_properties('R{"downtime"}=? [ I=1 ]', prog)
    raw = stormpy.model_checking(stormpy.build_model(prog, prop), prop[0]).get_value(0)
    q = np.array([[-2.0, 2.0], [3.0, -3.0]])  # up -> down at lam=2, down -> up at mu=3
    at_1, at_2 = scipy.linalg.expm(q)[0, 1], scipy.linalg.expm(2 * q)[0, 1]
    assert at_1 == pytest.approx(0.4 * (1 - math.exp(-5)), rel=1e-12)  # the hand formula in repair.sm
    if stormpy.info.storm_version() == "2.0.0":
        assert raw == pytest.approx(at_2, rel=1e-9) and abs(raw - at_1) > 1e-3
    r = by_name(STORM.check(model=CORPUS / "repair.sm", properties=props("repair.props"), constants={"lam": 2}))[
        "prop4"
    ]
    assert r.value == pytest.approx(at_1, rel=1e-9)


def _eval_rf(text: str, p: Fraction) -> Fraction:
    """Evaluate Storm's rational-function text (``(p+1)/(p^2)``) exactly."""
    expr = text.replace("^", "**")
    return eval(expr, {"__builtins__": {}}, {"p": p})  # noqa: S307 - our own engine's output


def test_storm_parametric_rational_functions() -> None:
    run = STORM.check_parametric(
        model=CORPUS / "chain3.pm", properties=props("chain3.props")[:4], constants={}, parameters=["p"]
    )
    r = by_name(run)
    assert all(r[n].kind == "parametric" and r[n].exact for n in ("reach", "steps", "moves"))
    assert r["within3"].unsupported  # Storm has no parametric bounded until
    for pv in (Fraction(1, 5), Fraction(1, 2), Fraction(1, 3)):
        assert _eval_rf(r["steps"].exact, pv) == (1 + pv) / pv**2
        assert _eval_rf(r["moves"].exact, pv) == 2 * (1 + pv) / pv**2
        assert _eval_rf(r["reach"].exact, pv) == 1
    with pytest.raises(EngineError, match="not an undefined constant"):
        STORM.check_parametric(
            model=CORPUS / "chain3.pm", properties=props("chain3.props")[:1], constants={}, parameters=["s"]
        )


def test_storm_errors_name_the_file() -> None:
    with pytest.raises(EngineError, match=r"bad_syntax\.pm:5:34: expecting"):
        STORM.check(
            model=CORPUS.parent / "corpus_bad" / "bad_syntax.pm", properties=props("chain3.props"), constants={}
        )
    with pytest.raises(EngineError, match=r"undefined constant p \(double\).*--const p="):
        STORM.check(model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={})
    with pytest.raises(EngineError, match=r"unknown constant 'M'"):
        STORM.check(model=CORPUS / "chain3.pm", properties=props("chain3.props"), constants={"p": 0.5, "M": 1})
    with pytest.raises(EngineError, match="not found"):
        STORM.check(model=CORPUS / "nope.pm", properties=props("chain3.props"), constants={})


def test_storm_unknown_label_and_reward_are_per_property_errors() -> None:
    base = props("chain3.props")[0]
    ps = [
        base,
        replace(base, name="lab", text='P=? [ F "nolabel" ]'),
        replace(base, name="rew", text='R{"nope"}=? [ F "goal" ]'),
    ]
    r = by_name(STORM.check(model=CORPUS / "chain3.pm", properties=ps, constants={"p": 0.5}))
    assert value(r["reach"]) == pytest.approx(1.0)
    assert r["lab"].error.startswith('Undeclared label (""nolabel""')  # PRISM's words
    assert 'unknown reward structure "nope"' in r["rew"].error


def test_storm_unnamed_reward_means_the_first_structure_like_prism() -> None:
    guess = SAMPLES / "models" / "guess.pomdp"
    if not guess.is_file():
        pytest.skip(f"{SAMPLES} not present (CI keeps shared/ beside the clone)")
    ps = read_properties(path=SAMPLES / "models" / "guess.props")
    r = by_name(STORM.check(model=guess, properties=ps, constants={}))
    assert value(r["prop3"]) == pytest.approx(8.0, abs=1e-9)  # Rmax = R{"prize"}max; PRISM says 8 as well


def test_storm_multiple_initial_states_need_a_filter(tmp_path: Path) -> None:
    model = tmp_path / "two_init.pm"
    model.write_text("dtmc\nmodule m\n  s : [0..1];\n  [] true -> true;\nendmodule\ninit true endinit\n")
    base = props("chain3.props")[0]
    ps = [
        replace(base, name="plain", text="P=? [ F s=1 ]"),
        replace(base, name="filtered", text="filter(max, P=? [ F s=1 ], true)"),
    ]
    r = by_name(STORM.check(model=model, properties=ps, constants={}))
    assert "2 initial states" in r["plain"].error
    assert value(r["filtered"]) == pytest.approx(1.0)


# --- PRISM plumbing (a stand-in executable replays recorded PRISM output) ---------------------------------


def _fake_prism(tmp_path: Path, *, stdout_file: Path, csv_file: Path | None, rc: int = 0, sleep: float = 0.0) -> Path:
    log = tmp_path / "argv.txt"
    script = tmp_path / "prism"
    script.write_text(
        textwrap.dedent(f"""\
        #!{sys.executable}
        import shutil, sys, time
        args = sys.argv[1:]
        if args == ["-version"]:
            print("PRISM version 4.10.2-dev"); sys.exit(0)
        open({str(log)!r}, "w").write("\\n".join(args))
        time.sleep({sleep})
        if {str(csv_file) if csv_file else ""!r} and "-exportresults" in args:
            shutil.copy({str(csv_file) if csv_file else ""!r}, args[args.index("-exportresults") + 1].rsplit(":", 1)[0])
        sys.stdout.write(open({str(stdout_file)!r}).read())
        sys.exit({rc})
        """)
    )
    script.chmod(0o755)
    return script


needs_samples = pytest.mark.skipif(
    not SAMPLES.is_dir(), reason=f"{SAMPLES} not present (CI keeps shared/ beside the clone)"
)


@needs_samples
def test_prism_engine_runs_one_jvm_and_maps_csv_and_stdout(tmp_path: Path) -> None:
    exe = _fake_prism(tmp_path, stdout_file=SAMPLES / "02_sweep_csv.stdout.txt", csv_file=SAMPLES / "02_sweep.csv")
    eng = PrismEngine(executable=str(exe))
    assert eng.available() and eng.version() == "PRISM 4.10.2-dev"
    ps = read_properties(path=SAMPLES / "models" / "chain.pctl")
    runs = eng.check_sweep(
        model=SAMPLES / "models" / "chain.pm", properties=ps, bindings=[{"N": n} for n in range(1, 6)]
    )
    argv = (tmp_path / "argv.txt").read_text().splitlines()
    assert argv[argv.index("-const") + 1] == "N=1:5"
    assert argv[argv.index("-epsilon") + 1] == "1e-10" and int(argv[argv.index("-maxiters") + 1]) >= 100_000
    assert argv[argv.index("-exportresults") + 1].endswith(":csv")
    assert len(runs) == 5 and [r.states for r in runs] == [3, 5, 7, 9, 11]
    for run in runs:
        n = run.constants["N"]
        r = by_name(run)
        assert value(r["prop2"]) == pytest.approx(5 * (1 - 0.8**n), rel=1e-12)
        assert r["prop7"].value is ((1 - 0.8**n) > 0.4)


@needs_samples
def test_prism_engine_errors_carry_command_and_output(tmp_path: Path) -> None:
    bad = tmp_path / "fatal.txt"
    bad.write_text('PRISM\n=====\n\nVersion: 4.10.2-dev\n\nError: Undefined constant "N" must be defined.\n')
    exe = _fake_prism(tmp_path, stdout_file=bad, csv_file=None, rc=1)
    ps = read_properties(path=SAMPLES / "models" / "chain.pctl")
    with pytest.raises(PrismRunError, match='exit 1.*Undefined constant "N"') as info:
        PrismEngine(executable=str(exe)).check(model=SAMPLES / "models" / "chain.pm", properties=ps, constants={})
    assert (
        info.value.returncode == 1 and "Undefined constant" in info.value.stdout and info.value.command[0] == str(exe)
    )
    # past its budget (n properties x budget) the call is killed: every property timed out
    slow = _fake_prism(tmp_path, stdout_file=SAMPLES / "01_dtmc_N3.stdout.txt", csv_file=None, sleep=30)
    run = PrismEngine(executable=str(slow), budget=0.1).check(
        model=SAMPLES / "models" / "chain.pm", properties=ps, constants={"N": 3}
    )
    assert [r.timed_out for r in run.results] == [True] * len(ps)
    assert all(r.value is None and "timed out" in (r.error or "") for r in run.results)


def test_prism_unavailable_reason_is_the_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("PRISM", raising=False)
    eng = PrismEngine()
    assert not eng.available() and eng.unavailable_reason() == PRISM_HINT
    assert "\n" not in PRISM_HINT and "PRISM=" in PRISM_HINT


def test_prism_const_specs() -> None:
    grid = [{"N": n, "p": p} for n in (1, 2, 3) for p in (Fraction(1, 10), Fraction(3, 10), Fraction(1, 2))]
    assert prism_const_specs(grid) == [("N=1:3,p=0.1:0.2:0.5", grid)]
    assert prism_const_specs([{}]) == [("", [{}])]
    odd = [{"N": 1}, {"N": 2}, {"N": 5}]  # not an arithmetic progression: one JVM per value
    assert [s for s, _ in prism_const_specs(odd)] == ["N=1", "N=2", "N=5"]
    assert prism_const_specs([{"b": True}]) == [("b=true", [{"b": True}])]


# --- cross-checking -----------------------------------------------------------------------------------


class _Shifted:
    """A stand-in engine: Storm's results times (1 + factor)."""

    def __init__(self, factor: float) -> None:
        self.name = "shifted"
        self.factor = factor

    def available(self) -> bool:
        return True

    def unavailable_reason(self) -> str:
        return ""

    def version(self) -> str:
        return "shifted 0"

    def check(
        self, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool = False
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
        runs = STORM.check_sweep(model=model, properties=properties, bindings=bindings, exact=exact)
        out = []
        for run in runs:
            res = tuple(
                replace(r, value=r.value * (1 + self.factor), lower=None, upper=None, kind="numeric")
                if isinstance(r.value, float)
                else r
                for r in run.results
            )
            out.append(replace(run, engine=self.name, results=res))
        return out


def test_cross_check_agrees_within_tolerance_and_names_mismatches() -> None:
    ps = props("chain3.props")[:3]
    bindings = [{"p": Fraction(1, 2)}, {"p": Fraction(1, 5)}]
    runs = cross_check(engines=[STORM, _Shifted(1e-9)], model=CORPUS / "chain3.pm", properties=ps, bindings=bindings)
    assert set(runs) == {"storm", "shifted"} and len(runs["shifted"]) == 2
    with pytest.raises(CrossCheckMismatch, match=r"reach at p=0\.5: storm=1, shifted=1\.001;") as info:
        cross_check(engines=[STORM, _Shifted(1e-3)], model=CORPUS / "chain3.pm", properties=ps, bindings=bindings)
    assert len(info.value.mismatches) == 6  # 3 properties x 2 bindings, all off by 0.1 %
    assert {m.property for m in info.value.mismatches} == {"reach", "steps", "moves"}


def test_compare_results_rules() -> None:
    def res(**kw: object) -> PropertyResult:
        base = dict(
            name="x",
            text="P=? [F a]",
            value=None,
            exact=None,
            lower=None,
            upper=None,
            kind="numeric",
            error=None,
            seconds=0.0,
        )
        base.update(kw)
        return PropertyResult(**base)  # type: ignore[arg-type]

    tol = {"rel_tol": 1e-6, "abs_tol": 1e-12}

    def status(a: PropertyResult, b: PropertyResult) -> str:
        return compare_results(a, b, **tol)[0]

    assert status(res(value=0.5), res(value=0.5 + 1e-9)) == "agree"
    assert compare_results(res(value=0.5), res(value=0.5 + 1e-9), **tol)[2] == pytest.approx(2e-9, rel=1e-3)
    assert status(res(value=0.5), res(value=0.51)) == "mismatch"
    assert status(res(value=True), res(value=False)) == "mismatch"
    assert status(res(value=0.85), res(kind="pomdp-bounds", lower=0.84, upper=0.9)) == "agree"
    assert status(res(value=0.95), res(kind="pomdp-bounds", lower=0.84, upper=0.9)) == "mismatch"
    assert status(res(value=0.7), res(kind="pomdp-lower", lower=0.6)) == "agree"
    assert status(res(value=math.inf), res(value=math.inf)) == "agree"
    assert status(res(value=math.inf), res(value=3.0)) == "mismatch"
    assert status(res(kind="exact", exact="1/3", value=1 / 3), res(kind="exact", exact="2/6", value=1 / 3)) == "agree"
    # an engine that errs where the other answers disagrees with it ...
    assert status(res(error="boom"), res(value=1.0)) == "mismatch"
    assert status(res(value=1.0), res(value=None)) == "mismatch"
    # ... unless it declares the query unsupported (counted and reported, see CrossCheckOutcome)
    assert (
        status(res(value=1.0), res(error="UNSUPPORTED: PRISM: Bounded until operator not supported")) == "unsupported"
    )
    assert status(res(error="a"), res(error="b")) == "both-error"


def test_cross_check_storm_against_prism_on_the_corpus() -> None:
    prism = require(PrismEngine())
    for model, pfile, binding in (
        ("chain3.pm", "chain3.props", {"p": Fraction(1, 2)}),
        ("choice.nm", "choice.props", {"q": Fraction(1, 2)}),
        ("doors.pomdp", "doors.props", {}),
    ):
        cross_check(engines=[STORM, prism], model=CORPUS / model, properties=props(pfile), bindings=[binding])


def test_get_engine_names() -> None:
    assert isinstance(get_engine("storm"), StormEngine) and isinstance(get_engine("prism"), PrismEngine)
    with pytest.raises(ValueError):
        get_engine("mcsta")
    assert (
        format_result(
            PropertyResult(
                name="a",
                text="t",
                value=None,
                exact=None,
                lower=0.1,
                upper=0.2,
                kind="pomdp-bounds",
                error=None,
                seconds=0.0,
            )
        )
        == "[0.1, 0.2]"
    )


def test_prism_property_file_keeps_only_used_declarations(tmp_path: Path) -> None:
    from generator.engines.prism import write_property_file

    bounded, leave, half = props("chain3_decl.props")
    out = tmp_path / "p.props"
    write_property_file(out, [leave])
    assert (
        out.read_text() == 'label "start" = s=0;\n"leave": P=? [ X !"start" ]\n'
    )  # T is unused: PRISM would demand it
    write_property_file(out, [half])
    assert out.read_text() == 'const double half = 1/2;\nlabel "start" = s=0;\nP>=half [ X !"start" ]\n'
    write_property_file(out, [bounded])
    assert out.read_text().splitlines()[0] == "const int T;"


def test_storm_joint_build_failure_is_isolated_to_the_culprit(monkeypatch: pytest.MonkeyPatch) -> None:
    import generator.engines.storm.plan as plan_mod

    monkeypatch.setattr(plan_mod, "_reference_problem", lambda tree, program, prop: None)  # let the builder see it
    base = props("chain3.props")[1]
    ps = [base, replace(base, name="bad", text='R{"nope"}=? [ F "goal" ]')]
    run = STORM.check(model=CORPUS / "chain3.pm", properties=ps, constants={"p": 0.5})
    r = by_name(run)
    assert value(r["steps"]) == pytest.approx(6.0, rel=1e-8)
    assert "unknown reward model 'nope'" in r["bad"].error and run.notes == ("rebuilt without bad",)


def test_assert_runs_agree_pairwise() -> None:
    from generator.engines.crosscheck import assert_runs_agree

    ps = props("chain3.props")[:2]
    [a] = STORM.check_sweep(model=CORPUS / "chain3.pm", properties=ps, bindings=[{"p": Fraction(1, 2)}])
    [b] = _Shifted(1e-9).check_sweep(model=CORPUS / "chain3.pm", properties=ps, bindings=[{"p": Fraction(1, 2)}])
    assert {c.status for c in assert_runs_agree(a, b).comparisons} == {"agree"}
    [bad] = _Shifted(1e-2).check_sweep(model=CORPUS / "chain3.pm", properties=ps, bindings=[{"p": Fraction(1, 2)}])
    with pytest.raises(CrossCheckMismatch, match="steps at p=0.5"):
        assert_runs_agree(a, replace(bad, results=(a.results[0], bad.results[1])))


def test_pomdp_discretisation_refines_into_prisms_interval() -> None:
    """3x3grid.prism (PRISM's tests): PRISM 4.10 gives [2.8496094277343733, 2.875] at grid
    resolution 16. With the unfolding cut short (3 beliefs) the lower bound of Rmin is the
    discretisation's: 2.25 at resolution 2, inside PRISM's interval once refined to 16; with
    the whole belief MDP explored the bounds are its optimum, 2.875."""
    from generator.props.files import read_properties

    corpus = Path(__file__).resolve().parents[1] / "corpus_prism" / "pomdps"
    props = read_properties(path=corpus / "3x3grid.prism.props")
    model = corpus / "3x3grid.prism"
    coarse = StormEngine(pomdp_max_beliefs=3).check(model=model, properties=props, constants={}).results[0]
    fine = (
        StormEngine(pomdp_max_beliefs=3, pomdp_max_resolution=16)
        .check(model=model, properties=props, constants={})
        .results[0]
    )
    full = StormEngine().check(model=model, properties=props, constants={}).results[0]
    assert coarse.lower == pytest.approx(2.25) and coarse.lower < 2.8496094277343733
    assert fine.lower == pytest.approx(2.8496094277343733, rel=1e-5) and "resolution 16" in (
        fine.note or ""
    )  # RESULT tol
    assert full.lower == full.upper == pytest.approx(2.875, rel=1e-12)
