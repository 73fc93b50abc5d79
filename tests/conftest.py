"""Shared fixtures, independent reference computations and the test tiers.

Tiers (docs/development.md): `make test` runs the fast tier, every test not named in
SLOW_TIER below; `make test-all` (`pytest --runslow`) runs both. Each slow-tier test is named
here once, with the one marker that says why it is slow (TIER_MARKERS); no test file
applies a tier marker itself.

`propagate` is a second implementation of the game's semantics: it pushes the exact joint
distribution over (task, hidden trust, trust estimate, fatigue level) forward round by
round, reading only the probability tables of a GameTables and a strategy table. It
shares no code with the PRISM template, the simulator or the strategy solver, so the
model checker's numbers and the simulator's estimates can be compared against it.
"""

from __future__ import annotations

from collections import defaultdict
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable

import pytest

from generator.model.game import GameTables, build_tables
from generator.model.params import Params, load_params

TASK_NAMES = ("nrm", "cpx")
# (work state, trust/estimator scenario kind, human works?, table 1 column, table 2 column)
WORK_STATES = (
    ("check_success", "check_success", True, "exec_check", "exec_check"),
    ("check_failure", "check_failure", True, "exec_check", "exec_check"),
    ("unchecked_success", "unchecked", False, "exec_quit", "exec_quit_success"),
    ("unchecked_failure", "unchecked", False, "exec_quit", "exec_quit_failure"),
    ("quit", "quit", True, "quit_rexec", "quit_rexec"),
)


@pytest.fixture(scope="session")
def params() -> Params:
    return load_params()


@pytest.fixture(scope="session")
def tables_high(params: Params) -> GameTables:
    return build_tables(params, "high")


@pytest.fixture(scope="session")
def tables_low(params: Params) -> GameTables:
    return build_tables(params, "low")


def _dec(x: float) -> Fraction:
    """The exact decimal a parameter was written as."""
    return Fraction(repr(float(x)))


def propagate(tables: GameTables, table: Any, p: Fraction | float | str, *, exact: bool = True) -> dict[str, Any]:
    """Exact expected values of the N-round game by forward propagation.

    Returns Fractions when exact (tables are exact Fractions, p is read as a decimal),
    floats otherwise. Keys: time, c_rate, trust_mean, fatigue_mean, trust_end,
    fatigue_end, trust_end_dist (7 values, trust 1..7), fatigue_end_dist (levels 0..L),
    checks, rexec, errors, mass (total probability at the end, must be 1).
    """
    par = tables.params
    conv: Callable[[Any], Any] = (lambda v: Fraction(v)) if exact else float
    N = par.rounds
    fat = par.fatigue
    pr = Fraction(str(p)) if exact else float(p)
    task_prob = {"nrm": pr, "cpx": 1 - pr}
    unit = _dec(fat.F_max) / fat.levels if exact else fat.F_max / fat.levels
    lam = _dec(fat.lam) if exact else fat.lam

    def time_reward(task: str, col: str, works: bool, level: int):
        base = getattr(par.time_rewards[task], col)
        base = _dec(base) if exact else float(base)
        # R_time = R_t0 + R_tf with R_tf = -R_t0 * lambda * F on human work (paper eq. 7)
        return base - base * lam * level * unit if works else base

    def acc_reward(col: str):
        v = getattr(par.accuracy_rewards, col)
        return _dec(v) if exact else float(v)

    zero = Fraction(0) if exact else 0.0
    out = {k: zero for k in ("time", "c_rate", "trust_mean", "fatigue_mean", "checks", "rexec", "errors")}
    dist: dict[tuple, Any] = defaultdict(lambda: zero)
    e0, f0 = tables.initial_estimate, fat.initial_level
    for t in TASK_NAMES:
        for h in range(1, 8):
            w = task_prob[t] * conv(tables.b0[h - 1])
            if w:
                dist[(t, h, e0, f0)] += w
    for r in range(N):
        new: dict[tuple, Any] = defaultdict(lambda: zero)
        nxt = task_prob if r < N - 1 else None
        for (t, h, e, f), pi in dist.items():
            x = conv(table.p_exec(t, e, f))
            q = conv(tables.check_true[t][h - 1])
            ps = conv(tables.p_success[t])
            pws = {
                "check_success": x * q * ps,
                "check_failure": x * q * (1 - ps),
                "unchecked_success": x * (1 - q) * ps,
                "unchecked_failure": x * (1 - q) * (1 - ps),
                "quit": 1 - x,
            }
            out["fatigue_mean"] += pi * f / N
            for ws, kind, works, tcol, acol in WORK_STATES:
                pw = pws[ws]
                if not pw:
                    continue
                w = pi * pw
                out["time"] += w * time_reward(t, tcol, works, f)
                out["c_rate"] += w * acc_reward(acol) / N
                out["checks"] += w if ws.startswith("check") else zero
                out["rexec"] += w if ws == "quit" else zero
                out["errors"] += w if ws == "unchecked_failure" else zero
                trow = tables.trust[f"{t}_{kind}"][h - 1]
                erow = tables.estimator[(t, kind)][e]
                frow = tables.fatigue["work" if works else "rest"][f]
                tasks_next = nxt if nxt is not None else {t: 1}
                for h2 in range(1, 8):
                    th = conv(trow[h2 - 1])
                    if not th:
                        continue
                    out["trust_mean"] += w * th * h2 / N
                    for e2, pe2 in erow.items():
                        for f2, pf2 in frow.items():
                            for t2, pt2 in tasks_next.items():
                                if pt2:
                                    new[(t2, h2, e2, f2)] += w * th * conv(pe2) * conv(pf2) * pt2
        dist = new
    out["trust_end_dist"] = tuple(sum((v for k, v in dist.items() if k[1] == h), zero) for h in range(1, 8))
    out["trust_end"] = sum((k[1] * v for k, v in dist.items()), zero)
    out["fatigue_end"] = sum((k[3] * v for k, v in dist.items()), zero)
    out["fatigue_end_dist"] = tuple(sum((v for k, v in dist.items() if k[3] == f), zero) for f in range(fat.levels + 1))
    out["mass"] = sum(dist.values(), zero)
    return out


@pytest.fixture(scope="session")
def forward() -> Callable[..., dict[str, Any]]:
    """The independent forward propagation (see `propagate`)."""
    return propagate


def write_text(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- a stand-in `prism` executable ---------------------------------------------------------

_FAKE_PRISM = r'''#!{python}
"""Stand-in for PRISM 4.10: answers every property of the file it is given from a fixed
table (name -> printed value or "Error: ..."), in PRISM's log and CSV formats."""
import json, re, sys
answers = json.loads({answers!r})
args = sys.argv[1:]
if args == ["-version"]:
    print("PRISM version 4.10.2-dev (fake)")
    sys.exit(0)
model, props_file = args[0], args[1]
consts = args[args.index("-const") + 1] if "-const" in args else ""
export = args[args.index("-exportresults") + 1].rsplit(":", 1)[0] if "-exportresults" in args else None
props = []
for line in open(props_file).read().splitlines():
    m = re.match(r'^"([^"]+)":\s*(.*)$', line)
    if m:
        props.append((m.group(1), m.group(2)))
out = ["PRISM", "=====", "", "Version: 4.10.2-dev", "", f'Parsing PRISM model file "{{model}}"...', "",
       "Type:        DTMC", "", f'Parsing properties file "{{props_file}}"...', "", f"{{len(props)}} properties:"]
out += [f'({{i}}) "{{n}}": {{t}}' for i, (n, t) in enumerate(props, 1)]
given = [answers.get(n, answers.get("*", "")) for n, _ in props]
fatal = [a[len("FATAL: "):] for a in given if a.startswith("FATAL: ")]
if fatal:  # like a syntax error in the property file: PRISM stops before checking anything
    print("\n".join(out[:10] + ["", "Error: " + fatal[0]]))
    sys.exit(1)
csv = []
for n, t in props:
    ans = answers.get(n, answers.get("*", "Error: no answer for this property"))
    out += ["", "-" * 69, "", f'Model checking: "{{n}}": {{t}}', f"Model constants: {{consts}}", "",
            "Type:        DTMC", "States:      3 (1 initial)", "Transitions: 5", ""]
    out += [ans if ans.startswith("Error") else f"Result: {{ans}}"]
    csv += ['"' + f'"{{n}}": {{t}}'.replace('"', '""') + '"', "Result", ans, ""]
print("\n".join(out))
if export:
    open(export, "w").write("\n".join(csv))
'''


@pytest.fixture
def fake_prism(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[[dict[str, str]], Path]:
    """``fake_prism({"steps": "7.0", "reach": "Error: boom"})`` writes a stand-in PRISM
    executable answering those properties (``"*"``: any other) and points $PRISM at it.
    ``"FATAL: msg"``: a file holding that property makes PRISM exit 1 with ``Error: msg``."""
    import json
    import sys

    def make(answers: dict[str, str]) -> Path:
        script = tmp_path / "fake-prism"
        script.write_text(_FAKE_PRISM.format(python=sys.executable, answers=json.dumps(answers)))
        script.chmod(0o755)
        monkeypatch.setenv("PRISM", str(script))
        return script

    return make


# --- tiers: the one place that says which tests are slow and why -----------------------------

TIER_MARKERS = {
    "slow": "builds full 100-round models (697k states), checks larger models in exact "
    "arithmetic, or runs a real sweep",
    "prism": "runs the real PRISM CLI, a JVM per call (the fast tier reads PRISM's output "
    "from recorded runs and a stand-in executable, and runs the real one once)",
    "dask": "starts Dask LocalClusters (seconds of process start-up per cluster)",
    "browser": "prints and probes the report in headless Chromium",
}
"""One marker per reason a test is in the slow tier (``pytest --runslow -m dask`` runs one
reason's tests)."""

_PRISM_PARAMS = (
    "dtmc_exact_fractions",
    "sweep_returns_one_run_per_binding",
    "property_file_constants_and_labels",
    "property_file_formulas",
    "ctmc_rates",
    "mdp_optimum",
    "pomdp_gives_bounds_not_the_mdp_relaxation",
    "one_failing_property_keeps_the_others",
)

SLOW_TIER: dict[str, str] = {
    # full 100-round models (and the spells' 655k-state compact model)
    "tests/engines/test_storm_validity.py::test_the_project_models_are_valid": "slow",
    "tests/engines/test_batched.py::test_batched_equals_storm_at_100_rounds": "slow",
    "tests/engines/test_direct_build.py::test_the_paper_spells_model": "slow",
    # every runnable block of README.md and docs/ (seconds each, minutes together)
    "tests/test_docs.py::test_every_runnable_block_runs": "slow",
    "tests/pipeline/test_representations.py::test_cost_is_a_sweep_check_the_evaluator_reproduces": "slow",
    "tests/engines/test_compact.py::test_compact_equals_full_at_100_rounds": "slow",
    "tests/pipeline/test_check.py::test_check_test_passes_on_every_property_file": "slow",
    # exact arithmetic on 4-round models, beyond the one point per rule of the fast tier
    "tests/engines/test_compact.py::test_compact_equals_full_exactly": "slow",
    "tests/engines/test_compact.py::test_every_rule_equals_the_full_model_exactly_other_points": "slow",
    "tests/engines/test_compact.py::test_every_question_equals_the_full_model_exactly[0-7/10]": "slow",
    "tests/render/test_spells.py::test_compact_spells_equal_the_full_dtmc_exactly": "slow",
    "tests/engines/test_qualitative_bounds.py::test_a_reward_bound_at_the_value_is_decided_exactly_on_the_compact_path": "slow",
    "tests/engines/test_qualitative_bounds.py::test_compact_path_gives_the_full_models_answer[True]": "slow",
    # the issue-30 case at 1e-7 (the corpus test of peer2peer.csl checks the same CTMC and
    # query at the corpus tolerance in the fast tier)
    "tests/engines/test_ctmc_instantaneous.py::test_peer2peer_is_prisms_value": "slow",
    # the spells fatigue chain (1,252 fatigue states) through two engines; levels stays fast
    "tests/engines/test_forward.py::test_forward_gives_storms_values[spells]": "slow",
    # the approximation table of 30 points twice (2 rounds), once from verify's warmed cache
    "tests/pipeline/test_model_error.py::test_the_warmed_cache_gives_the_serial_table": "slow",
    # real sweeps (the fast tier has the same assertions on tiny ones)
    "tests/cli/test_sweep_folders.py::test_the_sensitivity_recipe_leaves_the_paper_tables_byte_identical": "slow",
    # the real PRISM CLI (test_dtmc_closed_forms[prism] stays in the fast tier)
    **{f"tests/engines/test_engines.py::test_{name}[prism]": "prism" for name in _PRISM_PARAMS},
    "tests/engines/test_engines.py::test_cross_check_storm_against_prism_on_the_corpus": "prism",
    # PRISM's own words for each error (several JVMs each); the Storm side of the same
    # contract stays in the fast tier
    "tests/cli/test_error_contract.py::test_prism_says_what_the_tests_expect": "prism",
    "tests/cli/test_error_contract.py::test_unknown_label_in_prisms_words_and_a_test_failure[prism]": "prism",
    "tests/cli/test_error_contract.py::test_invalid_model_exits_2_in_prisms_words_with_any_engine[prism]": "prism",
    "tests/cli/test_error_contract.py::test_invalid_model_exits_2_in_prisms_words_with_any_engine[both]": "prism",
    "tests/engines/test_prism_at_bound.py::test_a_verdict_at_the_bound_is_decided_exactly": "prism",
    "tests/engines/test_prism_at_bound.py::test_a_verdict_at_the_bound_prism_cannot_decide_exactly_is_withdrawn": "prism",
    "tests/engines/test_prism_at_bound.py::test_an_mdp_bound_is_judged_on_every_scheduler": "prism",
    "tests/engines/test_prism_at_bound.py::test_trivial_bounds_are_decided_whatever_prisms_float": "prism",
    "tests/engines/test_qualitative_bounds.py::test_prism_agrees_on_the_unbounded_bounds": "prism",
    "tests/engines/test_qualitative_bounds.py::test_prism_withdraws_a_step_bounded_verdict_at_the_bound": "prism",
    "tests/engines/test_qualitative_bounds.py::test_prism_on_the_fast_path_uses_the_full_model_for_a_bound_of_0_or_1": "prism",
    "tests/engines/test_qualitative_bounds.py::test_prism_agrees_on_the_reward_bounds_at_the_value": "prism",
    "tests/engines/test_qualitative_bounds.py::test_prism_on_the_compact_path_at_the_bound_asks_the_full_model": "prism",
    "tests/engines/test_prism_isolation.py::test_real_prism_syntax_error_in_one_property_keeps_the_others": "prism",
    "tests/engines/test_prism_server.py::test_a_warm_server_answers_as_prism_does_with_each_question_asked_once": "prism",
    **{
        f"tests/pipeline/test_interrupt.py::test_signal_during_verifys_cross_check_ends_its_prism_servers_and_goldens[{i}]": "prism"
        for i in ("sigint-nohup", "sigterm")
    },
    "tests/render/test_spells.py::test_prism_parses_every_spell_form_and_agrees_with_stormpy": "prism",
    "tests/pipeline/test_records.py::test_both_engines_reach_the_record_and_the_tables": "prism",
    "tests/pipeline/test_report.py::test_a_run_on_both_engines_names_prism_and_the_cross_check": "prism",
    "tests/pipeline/test_verify_prism.py::test_verify_against_the_real_prism": "prism",
    "tests/engines/test_prism_batch.py::test_verify_asks_prism_once_per_model_file": "prism",
    "tests/engines/test_ctmc_instantaneous.py::test_instantaneous_rewards_agree_with_prism": "prism",
    "tests/cli/test_check_corpus_prism.py::test_prism_passes_its_own_annotations": "prism",
    "tests/pipeline/test_interrupt.py::test_signal_to_a_background_sweep_ends_its_whole_tree[sigint-nohup-prism]": "prism",
    "tests/pipeline/test_interrupt.py::test_signal_to_a_background_sweep_ends_its_whole_tree[sigterm-prism]": "prism",
    "tests/studies/test_fastpath.py::test_a_bound_of_0_or_1_on_the_fast_path": "prism",
    # Ctrl-C with one local worker (two workers stay in the fast tier): a sweep of 30-round
    # full models, interrupted and run again
    "tests/pipeline/test_interrupt.py::test_sigint_ends_the_sweep_and_keeps_the_records[1-job]": "slow",
    # Dask clusters
    "tests/pipeline/test_executors.py::test_dask_local_cluster_gives_the_local_records": "dask",
    "tests/pipeline/test_game_verdicts.py::test_dask_gives_the_same_table": "dask",
    "tests/pipeline/test_executors.py::test_killed_worker_is_retried_and_nothing_is_lost": "dask",
    "tests/pipeline/test_executors.py::test_a_point_that_keeps_killing_its_worker_is_reported_missing": "dask",
    "tests/pipeline/test_interrupt.py::test_sigint_ends_the_sweep_and_keeps_the_records[dask]": "dask",
    # headless Chromium
    "tests/pipeline/test_report.py::test_the_report_reads_in_a_browser_at_1280_px": "browser",
    "tests/pipeline/test_report.py::test_a_pdf_of_at_least_three_pages_is_printed_beside_the_html": "browser",
    # (the fast tier reads the same banner and cells from the HTML: ..._names_the_failure_...)
    "tests/pipeline/test_report.py::test_a_failing_requirement_turns_the_banner_fail_and_its_cell_red": "browser",
}
"""Node id -> marker. A key names one test (with its ``[parameters]``), a test with all its
parameters (no ``[...]``), or a whole module (a path ending in ``.py``)."""


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--runslow",
        action="store_true",
        default=False,
        help="run the slow tier too (make test-all); default: the fast tier only",
    )


def pytest_configure(config: pytest.Config) -> None:
    for name, reason in TIER_MARKERS.items():
        config.addinivalue_line("markers", f"{name}: slow tier: {reason}")


def _tier_marker(nodeid: str) -> str | None:
    module, _, rest = nodeid.partition("::")
    function = rest.split("[", 1)[0]
    for key in (nodeid, f"{module}::{function}", module):
        if key in SLOW_TIER:
            return SLOW_TIER[key]
    return None


def _names_a_test(root: Path, key: str) -> bool:
    module, _, rest = key.partition("::")
    path = root / module
    if not path.is_file():
        return False
    function = rest.split("[", 1)[0]
    return not function or f"def {function}(" in path.read_text()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    fast, slow = [], []
    elsewhere = [item.nodeid for item in items if any(mark.name in TIER_MARKERS for mark in item.iter_markers())]
    if elsewhere:  # a tier marker in a test file would be a second place that says "slow"
        raise pytest.UsageError(
            f"tier markers belong in tests/conftest.py SLOW_TIER, not in the test file: {', '.join(elsewhere[:5])}"
        )
    for item in items:
        marker = _tier_marker(item.nodeid)
        if marker is None:
            fast.append(item)
            continue
        item.add_marker(getattr(pytest.mark, marker))
        slow.append(item)
    # an entry that names no test is stale (a renamed test would silently move to the fast tier)
    root = Path(str(config.rootpath))
    stale = [k for k in SLOW_TIER if not _names_a_test(root, k)]
    if stale:
        raise pytest.UsageError(f"tests/conftest.py SLOW_TIER names no test: {', '.join(stale)}")
    unknown = sorted({m for m in SLOW_TIER.values() if m not in TIER_MARKERS})
    if unknown:
        raise pytest.UsageError(f"tests/conftest.py SLOW_TIER: unknown marker(s) {', '.join(unknown)}")
    if not config.getoption("--runslow") and slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = fast
