"""Rendered PRISM models: rendering, freshness, parsing, state-space sizes, and the
semantics check (stormpy's numbers against an independent forward propagation)."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")
import stormpy.pomdp  # noqa: E402,F401,F811

from generator.model.game import build_tables  # noqa: E402
from generator.render.prism import FORMS, MODELS, model_filename, render_all, render_model, stale  # noqa: E402
from generator.model.strategies import multi_round, no_trust, single_round  # noqa: E402

stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)

ROOT = Path(__file__).resolve().parents[2]
PROPERTIES = ROOT / "properties"
_KIND = {"dtmc": "DTMC", "mdp": "MDP", "pomdp": "POMDP"}


# ---------------------------------------------------------------- helpers


def _write(model) -> Path:
    model.path.parent.mkdir(parents=True, exist_ok=True)
    model.path.write_text(model.text)
    return model.path


def _render_dtmc(params, robot: str, out: Path, design_mix: float = 0.5):
    tables = build_tables(params, robot)
    path = _write(render_model(tables, "dtmc", design_mix, out))
    return tables, path


def _strategy_table(tables, x: int, design_mix: float):
    return {0: no_trust, 1: single_round}[x](tables) if x in (0, 1) else multi_round(tables, design_mix)


def _props_text(levels: int) -> str:
    lines = [
        '"time": R{"time"}=? [ F "end" ]',
        '"c_rate": R{"c_rate"}=? [ F "end" ]',
        '"trust_end": R{"trust_end"}=? [ F "end" ]',
        '"fatigue_end": R{"fatigue_end"}=? [ F "end" ]',
        '"trust_mean": R{"trust"}=? [ F "end" ]',
        '"fatigue_mean": R{"fatigue"}=? [ F "end" ]',
        '"checks": R{"checks"}=? [ F "end" ]',
        '"rexec": R{"rexec"}=? [ F "end" ]',
        '"errors": R{"errors"}=? [ F "end" ]',
        '"terminates": P=? [ F "end" ]',
    ]
    lines += [f'"trust_{k}": P=? [ F "end" & trust={k} ]' for k in range(1, 8)]
    lines += [f'"fa_{n}": P=? [ F "end" & fa={n} ]' for n in range(levels + 1)]
    return ";\n".join(lines) + ";\n"


def _check(path: Path, consts: dict, props_text: str, *, exact: bool):
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(props_text, prog)
    if exact:
        opts = stormpy.BuilderOptions(props)
        opts.set_exploration_checks(True)
        model = stormpy.build_model[stormpy.Rational](prog, options=opts)
    else:
        model = stormpy.build_model(prog, props)
    init = model.initial_states[0]
    vals = {}
    for prop in props:
        v = stormpy.model_checking(model, prop, only_initial_states=True).get_value(init)
        vals[prop.get_name()] = Fraction(str(v)) if exact else float(v)
    return model, vals


def _expected(ref: dict, levels: int) -> dict:
    out = {
        k: ref[k]
        for k in (
            "time",
            "c_rate",
            "trust_end",
            "fatigue_end",
            "trust_mean",
            "fatigue_mean",
            "checks",
            "rexec",
            "errors",
        )
    }
    out["terminates"] = ref["mass"]
    out.update({f"trust_{k}": ref["trust_end_dist"][k - 1] for k in range(1, 8)})
    out.update({f"fa_{n}": ref["fatigue_end_dist"][n] for n in range(levels + 1)})
    return out


# ---------------------------------------------------------------- rendering


@pytest.fixture(scope="module")
def fresh(params):
    return render_all(params)


def test_every_template_renders_at_every_grid_point(params, tmp_path):
    models = render_all(params, out_dir=tmp_path)
    expected = {
        (form, robot, mix if form == "dtmc" else None)
        for robot in params.robots
        for form in FORMS
        for mix in (params.design_task_mixes if form == "dtmc" else [None])
    }
    got = {(m.form, m.robot, m.design_mix) for m in models}
    assert got == expected and len(models) == len(expected) == 2 * (5 + 2)
    for m in models:
        assert m.path.parent == tmp_path
        assert m.path.name == model_filename(m.form, m.robot, m.design_mix)
        for token in ("{{", "}}", "{%", "%}", "{#"):
            assert token not in m.text, (m.path.name, token)
        assert f"\n{m.form}\n" in m.text
        assert f"const int N = {params.rounds};" in m.text
        assert ("const int x;" in m.text) == (m.form == "dtmc")
        if m.form == "pomdp":
            assert "observables" in m.text and "trust" not in m.text.split("observables")[1].split("endobservables")[0]


def test_committed_models_are_fresh(fresh):
    assert stale(fresh) == []


def test_stale_detects_an_edited_file(params, tmp_path):
    models = render_all(params, out_dir=tmp_path, robots=["high"], mixes=[0.5])
    for m in models:
        _write(m)
    assert stale(models) == []
    victim = models[0].path
    victim.write_text(victim.read_text().replace("const int N = 100;", "const int N = 99;"))
    (tmp_path / "hrc_extra.pm").write_text("dtmc\n")
    problems = stale(models)
    assert len(problems) == 2
    assert any(victim.name in p and "differs" in p for p in problems)
    assert any("hrc_extra.pm" in p and "not produced" in p for p in problems)


@pytest.mark.parametrize("name", sorted(p.name for p in MODELS.glob("hrc_*")))
def test_stormpy_parses_every_committed_model(name):
    prog = stormpy.parse_prism_program(str(MODELS / name))
    form = {"pm": "dtmc", "nm": "mdp", "pomdp": "pomdp"}[name.rsplit(".", 1)[1]]
    assert prog.model_type.name == _KIND[form]
    undefined = {c.name for c in prog.constants if not c.defined}
    assert undefined == ({"x", "p"} if form == "dtmc" else {"p"})


# ---------------------------------------------------------------- state spaces


def _derived_counts_all_quit(tables) -> tuple[int, int]:
    """States and transitions of the DTMC at x=0 (no-trust), p=0, derived by reasoning.

    p=0: every task is complex and no-trust quits it, so each round is
    ph=1 (decide) -> ph=2 (quit, re-execution) -> ph=3 (trust moved by cpx_quit)
    -> next ph=1 with est/fa split by the cpx_quit estimator row and the work row.
    Storm drops zero-probability branches. b0 has full support and every column of the
    cpx_quit matrix has a nonzero entry, so at every phase all 7 trust levels occur with
    every reachable (est, fa) pair S_r (trust' is chosen independently of est', fa').
      states = 1 (ph=0) + sum_r 3*7*|S_r| + 7*|S_N| (end states)
      transitions = 7 (start) + sum_r [7|S_r| (act) + |S_r|*nnz(cpx_quit) (trust)
                    + sum_{(e,f) in S_r} 7*|est row e|*|work row f| (upd)] + 7*|S_N| (self-loops)
    """
    M = tables.trust["cpx_quit"]
    assert all(v > 0 for v in tables.b0)
    assert all(any(row[k] for row in M) for k in range(7))
    nnz = sum(1 for row in M for v in row if v)
    est, work = tables.estimator[("cpx", "quit")], tables.fatigue["work"]
    S = {(tables.initial_estimate, tables.params.fatigue.initial_level)}
    states, trans = 1, 7
    for _ in range(tables.params.rounds):
        states += 3 * 7 * len(S)
        trans += 7 * len(S) + nnz * len(S) + sum(7 * len(est[e]) * len(work[f]) for e, f in S)
        S = {(e2, f2) for e, f in S for e2 in est[e] for f2 in work[f]}
    return states + 7 * len(S), trans + 7 * len(S)


def test_trivial_state_count_by_hand(params):
    # rounds=1 spelled out: 1 initial + 7 (ph=1) + 7 (ph=2) + 7 (ph=3) + 7*2*2 end states
    # (estimate 4 -> {3, 4}: cpx_quit row 3 is a split; fatigue 0 -> {0, 1} under work)
    tables = build_tables(params.replace("game.rounds", 1), "high")
    assert sorted(tables.estimator[("cpx", "quit")][3]) == [2, 3]
    assert sorted(tables.fatigue["work"][0]) == [0, 1]
    assert _derived_counts_all_quit(tables) == (1 + 7 + 7 + 7 + 28, 107)


# (rounds, x, p) -> (states, transitions), high robot, design mix 0.5; recorded from
# stormpy 2.0.0 (float and exact builds agree). The x=0, p=0 rows are also derived.
RECORDED = {
    (1, 0, 0.0): (50, 107),
    (1, 0, 0.5): (155, 432),
    (1, 1, 0.5): (99, 226),
    (1, 2, 0.5): (155, 432),
    (2, 0, 0.0): (169, 430),
    (2, 0, 0.5): (778, 2807),
    (2, 1, 0.5): (316, 955),
    (2, 2, 0.5): (778, 2843),
}


@pytest.fixture(scope="module")
def small_models(params, tmp_path_factory):
    out = {}
    for rounds in (1, 2):
        p = params.replace("game.rounds", rounds)
        out[rounds] = _render_dtmc(p, "high", tmp_path_factory.mktemp(f"r{rounds}"))
    return out


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_dtmc_sizes(small_models, key):
    rounds, x, p = key
    tables, path = small_models[rounds]
    text = '"time": R{"time"}=? [ F "end" ]'
    m_float, v_float = _check(path, {"x": x, "p": p}, text, exact=False)
    m_exact, v_exact = _check(path, {"x": x, "p": p}, text, exact=True)
    assert (m_float.nr_states, m_float.nr_transitions) == RECORDED[key]
    assert (m_exact.nr_states, m_exact.nr_transitions) == RECORDED[key]
    assert m_exact.is_exact and not m_float.is_exact
    if p == 0.0 and x == 0:
        assert _derived_counts_all_quit(tables) == RECORDED[key]
        # every round re-executes a complex task, reward 16*(1 - 0.03*fa): round 1 at
        # fa=0; round 2 at E[fa] = 0.073 (the work row of level 0 is 0.927/0.073)
        hand = {1: Fraction(16), 2: 16 + 16 * (1 - Fraction("0.03") * Fraction("0.073"))}
        assert v_exact["time"] == hand[rounds]
        assert v_float["time"] == pytest.approx(float(hand[rounds]), abs=1e-9)


def _derived_observations(tables) -> int:
    """Observation count of the POMDP at 0 < p < 1, derived by reasoning.

    Observables: ph, r, task, ar, ah, out, fa (not trust). In round r both tasks occur with
    every reachable fatigue level F_r; at ph=1 the robot may exec or quit, so ph=2 and
    ph=3 show all 5 work states (0 < P(check) < 1, 0 < P_succ < 1). The end states show
    (task, fa) for fa in F_N. F_{r+1} = union of the supports of the work and rest rows.
      observations = 1 + sum_r (2 + 10 + 10)*|F_r| + 2*|F_N|
    """
    fw, fr = tables.fatigue["work"], tables.fatigue["rest"]
    F = {tables.params.fatigue.initial_level}
    n = 1
    for _ in range(tables.params.rounds):
        n += 22 * len(F)
        F = {g for f in F for g in list(fw[f]) + list(fr[f])}
    return n + 2 * len(F)


@pytest.mark.parametrize("rounds, n_obs", [(1, 27), (2, 73)])
def test_pomdp_observation_count(params, tmp_path, rounds, n_obs):
    tables = build_tables(params.replace("game.rounds", rounds), "high")
    path = _write(render_model(tables, "pomdp", None, tmp_path))
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, {"p": 0.5})
    props = stormpy.parse_properties('R{"time"}max=? [ F "end" ]', prog)
    opts = stormpy.BuilderOptions(props)
    opts.set_build_choice_labels()
    opts.set_build_state_valuations()
    pomdp = stormpy.build_model(prog, options=opts)
    assert pomdp.nr_observations == n_obs
    assert _derived_observations(tables) == n_obs
    # second method: distinct valuations of the observable variables over the states
    seen = set()
    for s in range(pomdp.nr_states):
        v = json.loads(str(pomdp.state_valuations.to_json(s)))
        seen.add(tuple(v[k] for k in ("ph", "r", "task", "ar", "ah", "out", "fa")))
    assert len(seen) == n_obs


# ---------------------------------------------------------------- semantics

CONFIGS = {
    "high_r1": ("high", 1, {}),
    "high_r2": ("high", 2, {}),
    "low_r2": ("low", 2, {}),
    # a finer estimate grid (13 points), 5 fatigue levels of 2 units, not rested at start
    "high_r2_fine": ("high", 2, {"estimator.resolution": 2, "fatigue.levels": 5, "fatigue.initial_level": 1}),
}


@pytest.fixture(scope="module")
def config_models(params, tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            robot, rounds, changes = CONFIGS[name]
            p = params.replace("game.rounds", rounds)
            for k, v in changes.items():
                p = p.replace(k, v)
            cache[name] = _render_dtmc(p, robot, tmp_path_factory.mktemp(name))
        return cache[name]

    return get


@pytest.mark.parametrize("config", sorted(CONFIGS))
@pytest.mark.parametrize("x", [0, 1, 2])
def test_model_values_equal_forward_propagation(config_models, forward, config, x):
    """Exact build (exploration checks on) == propagation's Fractions, at the design mix;
    float build within 1e-9, at the design mix and at another mix."""
    tables, path = config_models(config)
    levels = tables.params.fatigue.levels
    table = _strategy_table(tables, x, 0.5)
    text = _props_text(levels)
    ref = _expected(forward(tables, table, "0.5", exact=True), levels)
    assert ref["terminates"] == 1
    _, exact_vals = _check(path, {"x": x, "p": 0.5}, text, exact=True)
    assert set(exact_vals) == set(ref)
    for name, want in ref.items():
        assert exact_vals[name] == want, (name, exact_vals[name], want)
    for p in (0.5, 0.3):
        ref_f = _expected(forward(tables, table, p, exact=False), levels)
        _, float_vals = _check(path, {"x": x, "p": p}, text, exact=False)
        for name, want in ref_f.items():
            assert float_vals[name] == pytest.approx(want, abs=1e-9, rel=0), (p, name)


def test_expected_values_are_consistent_with_distributions(config_models, forward):
    """sum_k k*P(trust=k) = E[trust_end] and sum_n n*P(fa=n) = E[fatigue_end] (two
    different reward/label encodings in the model)."""
    tables, path = config_models("high_r2")
    _, v = _check(path, {"x": 2, "p": 0.5}, _props_text(tables.params.fatigue.levels), exact=True)
    assert sum(k * v[f"trust_{k}"] for k in range(1, 8)) == v["trust_end"]
    assert sum(n * v[f"fa_{n}"] for n in range(tables.params.fatigue.levels + 1)) == v["fatigue_end"]
    assert sum(v[f"trust_{k}"] for k in range(1, 8)) == 1


def test_accuracy_credits_reach_the_model(params, tmp_path, forward):
    """A changed accuracy credit (Table 2) reaches the rendered c_rate reward, so the model
    checks the accuracy the strategies were optimised for."""
    p = params.replace("game.rounds", 1).replace("rewards.accuracy.exec_quit_failure", 0.5)
    tables, path = _render_dtmc(p, "high", tmp_path)
    table = multi_round(tables, 0.5)
    ref = forward(tables, table, "0.5", exact=True)
    _, v = _check(path, {"x": 2, "p": 0.5}, '"c_rate": R{"c_rate"}=? [ F "end" ];\n', exact=True)
    assert v["c_rate"] == ref["c_rate"]


def test_mdp_one_round_optimum_by_hand(params, tmp_path, forward):
    """rounds=1: the full-information robot sees the sampled trust before its only move,
    so Rmax = sum_task P(task) sum_h b0(h) max(exec value, quit value) at fatigue 0."""
    p = params.replace("game.rounds", 1)
    tables = build_tables(p, "high")
    path = _write(render_model(tables, "mdp", None, tmp_path))
    half = Fraction(1, 2)
    best = Fraction(0)
    for task, pt in (("nrm", half), ("cpx", half)):
        r0 = p.time_rewards[task]
        for h in range(7):
            q = tables.check_true[task][h]
            exec_v = q * Fraction(repr(r0.exec_check)) + (1 - q) * Fraction(repr(r0.exec_quit))
            best += pt * tables.b0[h] * max(exec_v, Fraction(repr(r0.quit_rexec)))
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, {"p": 0.5})
    props = stormpy.parse_properties('R{"time"}max=? [ F "end" ]; R{"c_rate"}max=? [ F "end" ]', prog)
    model = stormpy.build_model[stormpy.Rational](prog, props)
    init = model.initial_states[0]
    vals = [Fraction(str(stormpy.model_checking(model, q, only_initial_states=True).get_value(init))) for q in props]
    assert vals[0] == best
    assert vals[1] == 1  # quitting every round is always correct (Table 2)
    # the full-information optimum bounds every trust-estimate strategy from above
    for x in (0, 1, 2):
        assert forward(tables, _strategy_table(tables, x, 0.5), "0.5")["time"] <= best
