"""Shared fixtures and independent reference computations for the test suite.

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


def propagate(tables: GameTables, table: Any, p: Fraction | float | str, *,
              exact: bool = True) -> dict[str, Any]:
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
    out = {k: zero for k in ("time", "c_rate", "trust_mean", "fatigue_mean", "checks",
                             "rexec", "errors")}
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
            pws = {"check_success": x * q * ps, "check_failure": x * q * (1 - ps),
                   "unchecked_success": x * (1 - q) * ps,
                   "unchecked_failure": x * (1 - q) * (1 - ps), "quit": 1 - x}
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
    out["trust_end_dist"] = tuple(sum((v for k, v in dist.items() if k[1] == h), zero)
                                  for h in range(1, 8))
    out["trust_end"] = sum((k[1] * v for k, v in dist.items()), zero)
    out["fatigue_end"] = sum((k[3] * v for k, v in dist.items()), zero)
    out["fatigue_end_dist"] = tuple(sum((v for k, v in dist.items() if k[3] == f), zero)
                                    for f in range(fat.levels + 1))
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
