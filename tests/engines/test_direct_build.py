"""direct.py builds the DTMC Storm builds: the same states (matched by their valuations,
which Storm gives here as one label per variable value), the same matrix entries, labels
and reward vectors; and what it does not read it leaves to Storm (NotBuilt), never guesses.

The reference is Storm's own sparse build of the same program. Entries are compared within
1e-15 absolute: both evaluate the same expressions in doubles, Storm state by state and
direct.py on a grid (tests/engines/test_batched.py compares the values of every paper
property on top)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.batched import BatchedStormEngine, direct  # noqa: E402
from generator.engines.batched.arrays import from_storm  # noqa: E402
from generator.engines.storm import StormEngine  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.props.files import NamedProperty  # noqa: E402
from generator.render.prism import COMPACT, render_model  # noqa: E402

ENTRY_TOL = 1e-15
"""Matrix entries (probabilities, at most 1) and rewards, relative to max(1, |value|): a
reward such as 10 - 0.3*fval may differ in its last bit between the two evaluations."""


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(a - b) <= ENTRY_TOL * np.maximum(1.0, np.abs(b))))


def _variables(prog):
    out = []
    for v in list(prog.global_integer_variables) + [v for m in prog.modules for v in m.integer_variables]:
        out.append((v.name, v.lower_bound_expression.evaluate_as_int(), v.upper_bound_expression.evaluate_as_int()))
    for v in list(prog.global_boolean_variables) + [v for m in prog.modules for v in m.boolean_variables]:
        out.append((v.name, 0, 1))
    return out


def _bool_names(prog):
    return {v.name for v in prog.global_boolean_variables} | {v.name for m in prog.modules for v in m.boolean_variables}


def _storm(prog, atoms: list[str]):
    """Storm's build with one label per variable value and per atom; the states' valuations."""
    variables = _variables(prog)
    bools = _bool_names(prog)
    value_atoms = [
        (name, k, name if (name in bools and k) else f"!{name}" if name in bools else f"{name}={k}")
        for name, lo, hi in variables
        for k in range(lo, hi + 1)
    ]
    texts = [f"P=? [ F {a} ]" for _, _, a in value_atoms] + [f"P=? [ F {a} ]" for a in atoms]
    n_atoms = len(texts)
    # Storm builds the labels and reward structures it is asked about
    texts += [f'P=? [ F "{lab.name}" ]' for lab in prog.labels]
    texts += [f'R{{"{r.name}"}}=? [ C<=1 ]' for r in prog.reward_models]
    props = stormpy.parse_properties(";\n".join(texts), prog)
    model = stormpy.build_model(prog, props)
    arrays = from_storm(stormpy, model)
    label_of = [str(p.get_raw_formula().subformula.subformula) for p in props[:n_atoms]]
    vals = np.full((arrays.states, len(variables)), -1, dtype=np.int64)
    col = {name: i for i, (name, _, _) in enumerate(variables)}
    for (name, k, _), label in zip(value_atoms, label_of):
        vals[arrays.labels[label], col[name]] = k
    assert (vals >= 0).all()
    return arrays, vals, dict(zip(atoms, label_of[len(value_atoms) :]))


def _direct(prog, text: str, atoms: list[str]):
    props = stormpy.parse_properties(";\n".join(f"P=? [ F {a} ]" for a in atoms), prog) if atoms else []
    exprs = {
        str(p.get_raw_formula().subformula.subformula): p.get_raw_formula().subformula.subformula.get_expression()
        for p in props
    }
    return direct.build_program(stormpy, prog, text, exprs)


def assert_same_model(path: Path, constants: dict | None = None, atoms: tuple[str, ...] = ()) -> tuple[int, int]:
    """direct.py's build of the model file equals Storm's: states, matrix, labels, rewards."""
    text = path.read_text()
    prog = stormpy.parse_prism_program(str(path))
    if constants:
        prog, _ = stormpy.instantiate_constants(prog, constants)
    ref, ref_vals, names = _storm(prog, list(atoms))
    variables = _variables(prog)
    got = _direct(prog, text, list(atoms))
    assert got.states == ref.states
    assert got.matrix.nnz == ref.matrix.nnz
    # direct.py numbers its states by their keys; map them through the valuations
    sizes = np.array([hi - lo + 1 for _, lo, hi in variables])
    lows = np.array([lo for _, lo, _ in variables])
    strides = np.array([int(np.prod(sizes[i + 1 :])) for i in range(len(sizes))])
    ref_keys = (ref_vals - lows) @ strides
    got_keys = _direct_keys(got, prog, text, variables)
    assert len(set(got_keys.tolist())) == got.states
    order = np.argsort(got_keys)
    perm = order[np.searchsorted(got_keys[order], ref_keys)]  # Storm state i is direct.py state perm[i]
    assert np.array_equal(got_keys[perm], ref_keys)
    assert perm[ref.initial] == got.initial
    permuted = got.matrix[perm][:, perm]
    diff = abs(permuted - ref.matrix)
    assert (diff.max() if diff.nnz else 0.0) <= ENTRY_TOL
    for a in atoms:
        assert np.array_equal(got.labels[names[a]][perm], ref.labels[names[a]]), a
    for lab in prog.labels:
        assert np.array_equal(got.labels[lab.name][perm], ref.labels[lab.name]), lab.name
    assert set(got.step_rewards) == set(ref.step_rewards)
    for r in ref.step_rewards:
        assert _close(got.step_rewards[r][perm], ref.step_rewards[r]), r
        if ref.state_rewards[r] is None:
            assert got.state_rewards[r] is None, r
        else:
            assert _close(got.state_rewards[r][perm], ref.state_rewards[r]), r
    return got.states, got.matrix.nnz


def _direct_keys(got, prog, text, variables):
    """Each direct.py state's key, from a second build whose atoms are the variable values."""
    bools = _bool_names(prog)
    atoms = [
        (i, k, (name if k else f"!{name}") if name in bools else f"{name}={k}")
        for i, (name, lo, hi) in enumerate(variables)
        for k in range(lo, hi + 1)
    ]
    again = _direct(prog, text, [a for _, _, a in atoms])
    assert again.states == got.states and (again.matrix != got.matrix).nnz == 0  # deterministic
    props = stormpy.parse_properties(";\n".join(f"P=? [ F {a} ]" for _, _, a in atoms), prog)
    vals = np.full((got.states, len(variables)), -1, dtype=np.int64)
    for (i, k, _), p in zip(atoms, props):
        vals[again.labels[str(p.get_raw_formula().subformula.subformula)], i] = k
    assert (vals >= 0).all()
    sizes = np.array([hi - lo + 1 for _, lo, hi in variables])
    lows = np.array([lo for _, lo, _ in variables])
    strides = np.array([int(np.prod(sizes[i + 1 :])) for i in range(len(sizes))])
    return (vals - lows) @ strides


SYNC = """dtmc
const double q = 0.3;
const int K = 3;
global g : [0..2] init 0;
formula near = x >= K - 1;
label "near" = near;
module a
  x : [0..3] init 0;
  [go] x<K -> q : (x'=x+1) + (1-q) : (x'=x);
  [go] x=K -> 0 : (x'=0) + 1 : (x'=K);
  [] false -> true;
endmodule
module b
  y : bool init false;
  [go] !y -> 0.5 : (y'=true) & (g'=min(g+1, 2)) + 0.5 : (y'=false);
  [go] y -> 1 : (y'=!y);
endmodule
rewards "r"
  near : 2.5;
  [go] y : 1;
  x=0 : x + 1/4;
endrewards
rewards "only_action"
  [go] true : 1;
endrewards
"""


def test_a_synchronised_program_with_formulas_globals_and_action_rewards(tmp_path):
    path = tmp_path / "sync.pm"
    path.write_text(SYNC)
    # by hand: y can only be true once g >= 1, so (g, y) takes 5 values beside x's 4: 20
    # states; x < 3 has 2 branches (x=3 one: the 0-probability update is not taken), !y 2
    # and y 1, all to distinct states: 3 * 2 * 8 + 1 * 8 = 56 transitions
    assert assert_same_model(path, atoms=("x=2 & y", "g>=1", "near")) == (20, 56)


def test_the_compact_levels_model(params, tmp_path):
    tables = build_tables(params.replace("game.rounds", 3), "high")
    m = render_model(tables, COMPACT, 0.5, tmp_path)
    m.path.write_text(m.text)
    states, _ = assert_same_model(m.path, {"x": 2, "p": 0.7}, atoms=("trust>=5", "fa<3 & ah=1"))
    assert states > 1000


def test_the_full_model_counts_rounds_and_ends(params, tmp_path):
    tables = build_tables(params.replace("game.rounds", 3), "low")
    m = render_model(tables, "dtmc", 0.3, tmp_path)
    m.path.write_text(m.text)
    assert_same_model(m.path, {"x": 1, "p": 0.3}, atoms=("r=2 & trust<=3",))


def test_a_short_spell_chain(params, tmp_path):
    p = params.replace("game.rounds", 3).replace("fatigue.model", "spells")
    p = p.replace("fatigue.levels", 2).replace("fatigue.saturation", 2.0)
    m = render_model(build_tables(p, "high"), COMPACT, 0.9, tmp_path)
    m.path.write_text(m.text)
    assert_same_model(m.path, {"x": 0, "p": 0.9}, atoms=("fa>=1",))


def test_the_paper_spells_model(params, tmp_path):
    """The sweep's spells compact model at the paper's parameters (656k states)."""
    p = params.replace("fatigue.model", "spells")
    m = render_model(build_tables(p, "high"), COMPACT, 0.9, tmp_path)
    m.path.write_text(m.text)
    states, transitions = assert_same_model(m.path, {"x": 2, "p": 0.9}, atoms=("fa>=5 & trust<=2",))
    assert states > 500_000


OUTSIDE = {
    "a deadlock": "dtmc\nmodule m\n x : [0..2] init 0;\n [] x<2 -> (x'=x+1);\nendmodule\n",
    "several enabled choices": "dtmc\nmodule m\n x : [0..1] init 0;\n [] true -> (x'=0);\n [] x=0 -> (x'=1);\nendmodule\n",
    "out of its range": "dtmc\nmodule m\n x : [0..1] init 0;\n [] true -> 0.5 : (x'=x+1) + 0.5 : (x'=0);\nendmodule\n",
    "init": "dtmc\nmodule m\n x : [0..1];\n [] true -> (x'=1-x);\nendmodule\ninit x=1 endinit\n",
    "enabled together": "dtmc\nmodule m\n x : [0..1] init 0;\n [a] true -> (x'=0);\n [a] x=0 -> (x'=1);\nendmodule\n",
}


@pytest.mark.parametrize("why", sorted(OUTSIDE))
def test_what_it_does_not_read_is_left_to_storm(tmp_path, why):
    path = tmp_path / "m.pm"
    path.write_text(OUTSIDE[why])
    prog = stormpy.parse_prism_program(str(path))
    with pytest.raises(direct.NotBuilt, match=why.split()[-1] if why != "init" else "init"):
        _direct(prog, OUTSIDE[why], [])


def test_the_engine_falls_back_to_storm_and_says_so(tmp_path):
    """A deadlock (Storm adds its self-loop): the batched engine, told to build directly from
    any size, builds with Storm instead and gives Storm's values."""
    path = tmp_path / "m.pm"
    path.write_text(OUTSIDE["a deadlock"])
    props = [NamedProperty("two", "P=? [ F<=3 x=2 ]", 1)]
    run = BatchedStormEngine(direct_from=0).check(model=path, properties=props, constants={})
    ref = StormEngine().check(model=path, properties=props, constants={})
    assert run.results[0].value == pytest.approx(ref.results[0].value, abs=1e-15) and ref.results[0].value == 1.0
    assert any("built by Storm: a deadlock" in n for n in run.notes)
    assert "built by Storm" in run.results[0].note


def test_the_engine_builds_directly_from_its_threshold(tmp_path):
    path = tmp_path / "sync.pm"
    path.write_text(SYNC)
    props = [NamedProperty("r", 'R{"r"}=? [ C<=5 ]', 1), NamedProperty("p", "P=? [ F<=4 x=3 & y ]", 2)]
    on = BatchedStormEngine(direct_from=0).check(model=path, properties=props, constants={})
    off = BatchedStormEngine(direct_from=None).check(model=path, properties=props, constants={})
    ref = StormEngine().check(model=path, properties=props, constants={})
    for a, b, c in zip(on.results, off.results, ref.results):
        assert a.value == pytest.approx(c.value, rel=1e-12, abs=1e-15)
        assert b.value == pytest.approx(c.value, rel=1e-12, abs=1e-15)
    assert all("built by direct.py" in r.note for r in on.results)
    assert all("built by Storm" in r.note for r in off.results)


def test_an_atom_may_name_a_constant_and_a_negative_probability_is_left_to_storm(tmp_path):
    path = tmp_path / "sync.pm"
    path.write_text(SYNC)
    assert_same_model(path, atoms=("x>=K-1 & !y",))
    bad = tmp_path / "neg.pm"
    # sums to 1, so the row-sum check alone would pass it; Storm's parser does not see it
    bad.write_text("dtmc\nmodule m\n x : [0..1] init 1;\n [] true -> (x+2)/2 : (x'=0) + -x/2 : (x'=1);\nendmodule\n")
    with pytest.raises(direct.NotBuilt, match="outside"):
        _direct(stormpy.parse_prism_program(str(bad)), bad.read_text(), [])
