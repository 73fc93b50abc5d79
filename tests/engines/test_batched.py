"""The batched engine (engines/batched/) gives Storm's own per-property values: every
property of the paper sweep and properties/questions.props, checked through the runner's
fast path (compact form where a property translates, full model otherwise) once with Storm
per property and once batched, on both fatigue representations. The reference is Storm's
sound per-property check of the same model files; the tolerance is BATCHED_REL (relative)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.batched import BatchedStormEngine, explain, explain_on_fast_path, same_value  # noqa: E402
from generator.engines.batched.arrays import from_storm  # noqa: E402
from generator.engines.batched.passes import layers  # noqa: E402
from generator.engines.compact import check_with_compact  # noqa: E402
from generator.engines.storm import StormEngine  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.paths import PROPERTIES  # noqa: E402
from generator.pipeline.sweep import value_properties  # noqa: E402
from generator.props.files import NamedProperty, read_properties  # noqa: E402
from generator.render.prism import COMPACT, horizon_steps, render_model  # noqa: E402
from generator.tolerances import BATCHED_REL  # noqa: E402

SWEEP_FILES = (
    "trust.props",
    "efficiency.props",
    "fatigue.props",
    "accuracy.props",
    "requirements.props",
    "questions.props",
)
HELD_OUT = PROPERTIES / "held_out" / "safety.props"


def _props(*files: Path) -> list[NamedProperty]:
    props = [p for f in files for p in read_properties(path=f)]
    return props + value_properties(props)


def _render(params, d: Path, rounds: int, fatigue: str, robot: str = "high", mix: float = 0.5, small: bool = False):
    p = params.replace("game.rounds", rounds).replace("fatigue.model", fatigue)
    if small and fatigue == "spells":  # a short spell chain (50 k compact states): the fast tier
        p = p.replace("fatigue.levels", 2).replace("fatigue.saturation", 2.0)
    tables = build_tables(p, robot)
    full = render_model(tables, "dtmc", mix, d)
    comp = render_model(tables, COMPACT, mix, d)
    for m in (full, comp):
        m.path.write_text(m.text)
    return full, comp, horizon_steps(rounds)


def _both(full, comp, horizon, props, consts, engine=None):
    kw = dict(
        full_path=full.path,
        full_text=full.text,
        compact_path=comp.path,
        horizon=horizon,
        properties=props,
        constants=consts,
    )
    return check_with_compact(engine or BatchedStormEngine(), **kw), check_with_compact(StormEngine(), **kw)


def _assert_same(batched, storm, props, *, all_batched: bool = True):
    assert len(batched.results) == len(props)
    for b, s in zip(batched.results, storm.results):
        assert b.error is None and s.error is None, (b.name, b.error, s.error)
        if _complement(b) and _complement(s):  # both 1 - (the same compact value): compare that
            assert same_value(1 - b.value, 1 - s.value), (b.name, b.value, s.value)
        else:
            assert same_value(b.value, s.value), (b.name, b.value, s.value)
        if all_batched and "compact form" in (b.note or ""):
            assert "per property" not in (b.note or ""), (b.name, b.note)


@pytest.mark.parametrize("fatigue,x,direct_from", [("levels", 0, None), ("levels", 2, None), ("spells", 2, 0)])
def test_batched_equals_storm_per_property(params, tmp_path, fatigue, x, direct_from):
    """Every property of the sweep (5 rounds: r-windows, nested look-ahead and the end all
    inside the horizon or cut by it), batched vs Storm per property; levels on Storm's build,
    the short spell chain on direct.py's (direct_from=0: at any size; the cyclic-class test
    below passes it through Storm's build)."""
    full, comp, k = _render(params, tmp_path, 5, fatigue, small=True)
    props = _props(*(PROPERTIES / f for f in SWEEP_FILES))
    b, s = _both(full, comp, k, props, {"x": x, "p": 0.5}, BatchedStormEngine(direct_from=direct_from))
    _assert_same(b, s, props)
    assert any("properties batched" in n for n in b.notes)
    builder = "direct.py" if direct_from == 0 else "Storm"
    assert all(f"built by {builder}" in r.note for r in b.results if "compact form" in (r.note or "")), builder


def test_held_out_questions_batched(params, tmp_path):
    """The held-out-style questions (properties/held_out/safety.props): each on the
    compact form and batched, equal to Storm per property."""
    full, comp, k = _render(params, tmp_path, 100, "levels")
    props = _props(HELD_OUT)
    b, s = _both(full, comp, k, props, {"x": 2, "p": 0.5})
    _assert_same(b, s, props)
    for r in b.results:
        assert "compact form" in (r.note or "") and "per property" not in (r.note or ""), (r.name, r.note)


def test_layers_are_the_states_of_each_step(params, tmp_path):
    """The step layers: the set of step t is the support of the distribution at step t
    (computed with the whole matrix), and the cycle repeats them."""
    full, comp, k = _render(params, tmp_path, 3, "levels")
    prog = stormpy.parse_prism_program(str(comp.path))
    prog, _ = stormpy.instantiate_constants(prog, "x=2,p=0.5")
    a = from_storm(stormpy, stormpy.build_model(prog))
    lay = layers(a, 40)
    assert lay is not None
    d = np.zeros(a.states)
    d[a.initial] = 1.0
    for t in range(41):
        assert set(np.flatnonzero(d)) <= set(lay.sets[lay.order[t]].tolist())
        d = a.transposed @ d


def test_threshold_at_bound_goes_to_storm(params, tmp_path):
    """A threshold equal to its value (P>=1 [ F<=k true ]: a bound of 1) and one within the
    guard are decided by Storm per property, and say so."""
    full, comp, k = _render(params, tmp_path, 3, "levels")
    props = [
        NamedProperty("one", "P>=1 [ F<=5 true ]", 1, named=True),
        NamedProperty("half", 'R{"checks"}<=0 [ C<=0 ]', 2, named=True),
        NamedProperty("plain", 'R{"checks"}=? [ C<=7 ]', 3, named=True),
    ]
    run = BatchedStormEngine().check(model=comp.path, properties=props, constants={"x": 2, "p": 0.5})
    one, half, plain = run.results
    assert one.value is True and "per property" in one.note and "0 or 1" in one.note
    assert half.value is True and "per property" in half.note and "bound" in half.note
    assert "per property" not in plain.note
    ex = {
        e.name: e
        for e in explain(BatchedStormEngine(), model=comp.path, properties=props, constants={"x": 2, "p": 0.5})
    }
    assert not ex["one"].batched and ex["plain"].batched


def test_subformula_labels_and_the_build_with_atoms(params, tmp_path, monkeypatch):
    """The pass reads a subformula of atoms from the label Storm builds for it (one build with
    the queries alone); an atom without a label of its own there (``trust>=4`` beside a
    literal, which Storm keeps in one expression) takes a second build with every atom. Both
    are batched and equal Storm's per-property values."""
    full, comp, k = _render(params, tmp_path, 3, "levels")
    props = [
        NamedProperty("whole", "P=? [ F<=7 (trust>=4 & ah=1) ]", 1, named=True),
        NamedProperty("literal", "P=? [ F<=7 (trust>=4 & !false) ]", 2, named=True),
    ]
    consts = {"x": 2, "p": 0.5}
    builds = []
    real = stormpy.build_model
    monkeypatch.setattr(
        stormpy, "build_model", lambda prog, formulas: builds.append(len(formulas)) or real(prog, formulas)
    )
    run = BatchedStormEngine().check(model=comp.path, properties=props[:1], constants=consts)
    assert builds == [1]  # the query alone: its label ((trust >= 4) & (ah = 1)) serves
    both = BatchedStormEngine().check(model=comp.path, properties=props, constants=consts)
    assert builds[1:] == [2, 5]  # then the queries, and the queries with their three atoms
    storm = StormEngine().check(model=comp.path, properties=props, constants=consts)
    for b, s in zip((*run.results, *both.results[1:]), storm.results):
        assert "per property" not in b.note and same_value(b.value, s.value), (b.name, b.value, s.value, b.note)


def test_reference_mode_flags_a_difference(params, tmp_path, monkeypatch):
    """With reference=True each batched value is compared with Storm's: a wrong batched value
    (here: the forward pass's reward vector doubled) is an error naming both values."""
    full, comp, k = _render(params, tmp_path, 3, "levels")
    props = [NamedProperty("checks", 'R{"checks"}=? [ C<=7 ]', 1, named=True)]
    consts = {"x": 2, "p": 0.5}
    ok = BatchedStormEngine(reference=True).check(model=comp.path, properties=props, constants=consts)
    assert ok.results[0].error is None and "equals Storm" in ok.results[0].note
    import generator.engines.batched.engine as eng  # noqa: PLC0415 - the module to patch

    real = eng.evaluate
    monkeypatch.setattr(
        eng,
        "evaluate",
        lambda a, jobs: {k: dataclasses.replace(v, value=v.value * 2) for k, v in real(a, jobs).items()},
    )
    bad = BatchedStormEngine(reference=True).check(model=comp.path, properties=props, constants=consts)
    assert bad.results[0].error is not None and "differs from Storm" in bad.results[0].error
    assert f"{BATCHED_REL:g}" in bad.results[0].error


def test_cyclic_layers_after_the_exact_ones(params, tmp_path, monkeypatch):
    """Past MAX_LAYERS exact layers the pass steps through the chain's cyclic classes (the
    compact model's three phases): each step's support lies in its set, and every sweep
    property still equals Storm per property."""
    from generator.engines.batched import layers as layers_module

    monkeypatch.setattr(layers_module, "MAX_LAYERS", 5)
    monkeypatch.setattr(layers_module, "_PATTERNS", [])  # no pattern of another test's exact layers
    full, comp, k = _render(params, tmp_path, 5, "spells", small=True)
    prog = stormpy.parse_prism_program(str(comp.path))
    prog, _ = stormpy.instantiate_constants(prog, "x=2,p=0.5")
    a = from_storm(stormpy, stormpy.build_model(prog))
    lay = layers(a, 40)
    assert lay is not None and len(lay.sets) == 5 + 3
    assert lay.order[:5] == [0, 1, 2, 3, 4] and set(lay.order[5:]) == {5, 6, 7}
    d = np.zeros(a.states)
    d[a.initial] = 1.0
    for t in range(41):
        assert set(np.flatnonzero(d)) <= set(lay.sets[lay.order[t]].tolist())
        d = a.transposed @ d
    # the values on the cyclic classes equal those on the exact layers (which
    # test_batched_equals_storm_per_property compares with Storm), to the rounding bound
    props = _props(*(PROPERTIES / f for f in SWEEP_FILES))
    kw = dict(full_path=full.path, full_text=full.text, compact_path=comp.path, horizon=k, properties=props)
    cyclic = check_with_compact(BatchedStormEngine(), constants={"x": 2, "p": 0.5}, **kw)
    monkeypatch.setattr(layers_module, "MAX_LAYERS", 64)
    monkeypatch.setattr(layers_module, "_PATTERNS", [])
    exact = check_with_compact(BatchedStormEngine(), constants={"x": 2, "p": 0.5}, **kw)
    assert len(cyclic.results) == len(props)
    for c, e in zip(cyclic.results, exact.results):
        assert c.error is None and e.error is None, (c.name, c.error, e.error)
        assert same_value(c.value, e.value), (c.name, c.value, e.value)


@pytest.mark.parametrize("fatigue", ["levels", "spells"])
def test_batched_equals_storm_at_100_rounds(params, tmp_path, fatigue):
    """The paper's 100 rounds, both representations (the spells' compact form has about
    0.6 M states): every sweep property batched, equal to Storm per property."""
    full, comp, k = _render(params, tmp_path, 100, fatigue)
    props = _props(*(PROPERTIES / f for f in SWEEP_FILES))
    b = check_with_compact(
        BatchedStormEngine(),
        full_path=full.path,
        full_text=full.text,
        compact_path=comp.path,
        horizon=k,
        properties=props,
        constants={"x": 2, "p": 0.5},
    )
    # the reference: Storm per property on the compact form (no full 100-round build)
    s = StormEngine().check(
        model=comp.path,
        properties=[
            p.__class__(**{**p.__dict__, "text": _compact_text(p, full.text, k), "declarations": ()}) for p in props
        ],
        constants={"x": 2, "p": 0.5},
    )
    for rb, rs in zip(b.results, s.results):
        assert rb.error is None, (rb.name, rb.error)
        # a complement (G as 1 - F) is compared on the compact value both engines computed:
        # 1 - x loses the relative precision of x near 1 alike for both
        v = rb.value if isinstance(rb.value, bool) or not _complement(rb) else 1 - rb.value
        assert same_value(v, rs.value), (rb.name, v, rs.value)


def _compact_text(p: NamedProperty, full_text: str, k: int) -> str:
    from generator.studies.fastpath import compact_text  # noqa: PLC0415 - studies: test-only helper

    return compact_text(p.text, k, full_text)


def _complement(r) -> bool:
    return "as 1 - " in (r.note or "")


@pytest.mark.parametrize(
    "text,expected",
    [
        ('R{"time"}=? [ F r=50 ]', 'compact form as R{"time"}=? [ C<=151 ] (target first holds at step 151); batched'),
        ("P=? [ G (r>=10 => trust>=2) ]", "compact form as 1 - P=? [ F[31,301] !(trust>=2) ]"),
        ("P>=0.9 [ G (r>=10 => trust>=2) ]", "compact form as P<=0.1 [ F[31,301] !(trust>=2) ]"),
        (
            'R{"time"}=? [ F (r=2 & trust>=4) ]',
            "full model, not the compact form: reward to a target that is not reached at one fixed step",
        ),
        ("P=? [ F (r<2 | trust>=6) ]", "full model, not the compact form: target holds in several round windows"),
        (
            "P>=1 [ F<=30 trust>=4 ]",
            "compact form as P>=1 [ F<=30 trust>=4 ] (step window); Storm per property: a probability bound of 0 or 1",
        ),
        (
            'P=? [ F "end" & task=0 ]',
            "full model, not the compact form: formula on task at the end state; "
            "Storm per property: unbounded path formula",
        ),
    ],
)
def test_explain_says_where_and_why(text, expected):
    """``hrc check --explain``: the fast path's route for a property of the paper's model."""
    model = Path(__file__).resolve().parents[2] / "models" / "hrc_high_p0.5.pm"
    how = explain_on_fast_path(NamedProperty("q", text, 1), model.read_text())
    assert how.startswith(expected), how


def test_check_explain_cli(tmp_path, capsys):
    from generator.cli.main import main  # noqa: PLC0415 - the CLI, only for this test

    props = tmp_path / "q.props"
    props.write_text('"t50": R{"time"}=? [ F r=50 ];\n"two": P=? [ F (r<2 | trust>=6) ];\n')
    model = Path(__file__).resolve().parents[2] / "models" / "hrc_high_p0.5.pm"
    assert main(["check", str(model), str(props), "--explain"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("t50: compact form as") and out[0].endswith("batched (one forward pass)")
    assert out[1].startswith("two: full model, not the compact form: target holds in several round windows")


def test_same_value_has_the_absolute_floor_of_a_sum_over_a_distribution():
    """The 100-round levels pair of q_never_check_then_likely_check (a G computed as a
    complement near 1): 2.2e-17 apart, 4e-12 relative, within BATCHED_ABS; a difference of
    1e-12 at that size is not, nor is a relative 1e-11 on a value of order 1."""
    assert same_value(5.387928248745677e-05, 5.3879282487234725e-05)
    assert not same_value(5.4e-05, 5.4e-05 + 1e-12)
    assert not same_value(0.5, 0.5 * (1 + 1e-11))
    assert same_value(0.5, 0.5 * (1 + 1e-13))


def test_a_reference_sample_partitions_the_properties_over_the_points():
    """reference_sample with every=4: each point's subset is one residue class of the sorted
    names (so the subsets of two points are equal or disjoint), of size 2 or 3 for 10
    names, and over many points every name is compared somewhere."""
    from generator.engines.batched.engine import reference_sample

    names = [f"q{i}" for i in range(10)]
    subsets = {frozenset(reference_sample(names, 4, f"hrc_high_p0.{i}.pm|x={i % 3}")) for i in range(40)}
    assert set().union(*subsets) == set(names)
    assert all(len(s) in (2, 3) for s in subsets)
    assert all(a == b or not (a & b) for a in subsets for b in subsets)
    ordered = sorted(names)
    for s in subsets:  # a residue class: every 4th of the sorted names
        idx = sorted(ordered.index(n) for n in s)
        assert all(b - a == 4 for a, b in zip(idx, idx[1:]))
    assert reference_sample(names, 1, "any") == set(names)
    assert reference_sample(names, 4, "same") == reference_sample(list(reversed(names)), 4, "same")


def test_a_sampled_reference_compares_only_its_sample(params, tmp_path, monkeypatch):
    """reference=4: the sampled quarter of a point's batched values carry Storm's
    confirmation, the rest the batched note alone; a wrong batched value is an error where it
    is compared and, undetected, a value elsewhere (what the sample does not see)."""
    from generator.engines.batched.engine import REFERENCE_DIFFERS, REFERENCE_NOTE

    full, comp, k = _render(params, tmp_path, 3, "levels")
    props = [NamedProperty(f"c{i}", f'R{{"checks"}}=? [ C<={i} ]', 1, named=True) for i in range(1, 9)]
    consts = {"x": 2, "p": 0.5}
    run = BatchedStormEngine(reference=4).check(model=comp.path, properties=props, constants=consts)
    sample = {r.name for r in run.results if REFERENCE_NOTE in r.note}
    assert len(sample) == 2  # 8 properties, 1 in 4: one residue class of the sorted names
    first, second = sorted(int(n[1:]) for n in sample)
    assert second - first == 4
    assert all(r.error is None for r in run.results)
    assert "1 in 4 values" in BatchedStormEngine(reference=4).version()
    import generator.engines.batched.engine as eng  # noqa: PLC0415 - the module to patch

    real = eng.evaluate
    monkeypatch.setattr(
        eng,
        "evaluate",
        lambda a, jobs: {k: dataclasses.replace(v, value=v.value * 2) for k, v in real(a, jobs).items()},
    )
    bad = BatchedStormEngine(reference=4).check(model=comp.path, properties=props, constants=consts)
    nonzero = {r.name for r in run.results if r.value != 0}  # doubling a 0 changes nothing
    assert len(sample & nonzero) >= 1
    assert {r.name for r in bad.results if r.error and r.error.startswith(REFERENCE_DIFFERS)} == sample & nonzero
    assert all(r.error is None for r in bad.results if r.name not in sample)
