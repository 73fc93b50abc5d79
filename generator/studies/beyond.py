"""Beyond the paper (issue 7): how good is ISTSG, and how robust is it?

1. **Optimality gap** (:func:`optimality_gap`). The paper's strategies (no-trust,
   single-round, multi-round ISTSG; DTMC ``hrc_<robot>_p<mix>.pm`` at p = its design mix)
   against three benchmarks for the same game:

   * the *full-information* robot, which sees the human's trust (MDP ``hrc_<robot>.nm``):
     ``R{"time"}max=? [F "end"]`` (unconstrained) and Storm's multi-objective
     ``multi(R{"time"}max=? [F "end"], R{"c_rate"}>=E_p [F "end"])`` (the best efficiency of
     any -- possibly randomised, history-dependent -- robot that meets the accuracy
     requirement E_p);
   * the best *observation-based* robot (POMDP ``hrc_<robot>.pomdp``, trust hidden):
     ``R{"time"}max=? [F "end"]`` bracketed by belief unfolding (a LOWER bound for max, with
     exploration limits) and Freudenthal belief discretisation (an UPPER bound for max).
     Storm has no multi-objective POMDP procedure, so the POMDP bounds are *unconstrained*.

   The DTMC is the POMDP with the robot's choice resolved by a randomised finite-memory
   controller whose memory (the estimate ``est``) is updated from observables only
   (task, ah, out), so every DTMC strategy value is also a lower bound for the POMDP optimum;
   ``pomdp_lower_best`` is the best of Storm's unfolding bound and those policy values.

2. **Robustness to task-mix shift** (:func:`robustness`, :func:`parametric_robustness`).
   The strategy tables designed for p0 (file ``hrc_<robot>_p<p0>.pm``) are kept fixed while
   the true task mix p moves over [0, 1]: a dense float sweep on the full model, and exact
   rational functions of p from stormpy's parametric engine on a small horizon (the
   rational functions are cross-checked against float point checks).

:func:`write_beyond` writes ``results/beyond/{optimality_gap,robustness}.{csv,md,png,svg}``
and ``parametric_robustness.json``; ``hrc beyond`` (generator/cli/beyond.py) runs them.
Every row carries provenance: model sha256, engine version, rounds used and the bound type.

Measured on the 2-core machine (high robot, 100 rounds, p=0.5): MDP build 1.4 s, Rmax 0.2 s,
multi-objective 2-9 s; POMDP build 2 s, unfolding stopped by the 10^6-belief limit after 15 s,
discretisation (resolution 3, 1.45 M beliefs, completes, ~3 GB RSS) 19 s; a parametric
DTMC build takes 21.7 s at 15 rounds, 25.3 s at 16, 32.2 s at 17 (so 16 is the largest
horizon that builds in < 30 s); a 100-round float DTMC point takes ~7 s build + ~1 s check.
Belief discretisation has no exploration limit in Storm 2.0.0 (``NotSupportedException:
Belief discretization does not support exploration size or time limits.``), so each POMDP
computation runs in a child process with a wall-clock timeout.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import pandas as pd

from generator.errors import EngineError
from generator.model.game import build_tables
from generator.model.params import Params, load_params
from generator.render.prism import MODELS, ROOT, RenderedModel, render_model

from generator.paths import RESULTS  # noqa: E402
STRATEGY_NAMES = {0: "no-trust", 1: "single-round", 2: "multi-round"}
GAP_MIXES: tuple[float, ...] = (0.9, 0.7, 0.5, 0.3, 0.1)
SWEEP_PS: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(11))

EFFICIENCY = 'R{"time"}=? [ F "end" ]'
ACCURACY = 'R{"c_rate"}=? [ F "end" ]'


@dataclass(frozen=True)
class PomdpLimits:
    """Budgets of the POMDP bounds (chosen so that each takes < ~60 s on 100 rounds)."""

    max_beliefs: int = 1_000_000        # unfolding: discovered-belief limit
    max_seconds: int = 45               # unfolding: exploration-time limit
    resolution: int = 3                 # discretisation: Freudenthal resolution
    timeout: float = 180.0              # wall clock per child process (either method)

    def describe(self) -> str:
        return (f"unfolding <= {self.max_beliefs} beliefs / {self.max_seconds} s; "
                f"discretisation resolution {self.resolution}; child timeout {self.timeout:g} s")


# Storm's multi-objective default precision is 1e-4 (absolute); tightened here.
MULTI_PRECISION = Fraction(1, 10**6)
PARAMETRIC_ROUNDS = 16      # largest horizon whose parametric DTMC builds in < 30 s (measured)
SMALL_HORIZON = 5           # horizon on which the POMDP unfolding completes (exact optimum)


# --------------------------------------------------------------------------- stormpy helpers


def _stormpy() -> Any:
    try:
        import stormpy
        import stormpy.pomdp  # noqa: F401
    except ImportError as exc:  # pragma: no cover - hard dependency
        raise EngineError(f"stormpy is not importable ({exc}); run `make setup`") from None
    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
    return stormpy


def engine_version() -> str:
    sp = _stormpy()
    return f"stormpy {sp.__version__} (Storm {sp.info.storm_version()})"


def file_sha256(path: Path | str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _exact(value: Any) -> Fraction:
    if isinstance(value, Fraction):
        return value
    if isinstance(value, float):
        return Fraction(repr(value))
    return Fraction(value)


def _program(path: Path | str, constants: Mapping[str, Any] | None = None) -> Any:
    """Parse a PRISM file and define its open constants (doubles exactly, as decimals)."""
    sp = _stormpy()
    try:
        prog = sp.parse_prism_program(str(path), prism_compatibility=True)
    except Exception as exc:
        raise EngineError(f"{path}: {str(exc).splitlines()[0]}") from None
    if constants:
        kinds = {c.name: str(c.type) for c in prog.constants}
        values: dict[str, Any] = {}
        for name, v in constants.items():
            if kinds.get(name) in ("int", "integer"):
                values[name] = int(v)
            else:
                f = _exact(v)
                values[name] = sp.Rational(f"{f.numerator}/{f.denominator}")
        prog, _ = sp.instantiate_constants(prog, values)
    return prog


def _value(res: Any, state: int) -> tuple[float, float | None, float | None]:
    """(value, lower, upper) of a float result at ``state``; bounds when Storm gives them."""
    bv = res[state]
    try:
        lo = float(bv.lower) if bv.has_lower else None
        up = float(bv.upper) if bv.has_upper else None
        return float(bv.value), lo, up
    except AttributeError:
        return float(res.get_value(state)), None, None


def dtmc_point(path: Path | str, constants: Mapping[str, Any],
               properties: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Float build + sound check of ``properties`` (name -> PCTL) at one constant binding."""
    sp = _stormpy()
    props_txt = dict(properties or {"efficiency": EFFICIENCY, "accuracy": ACCURACY})
    prog = _program(path, constants)
    props = sp.parse_properties("; ".join(props_txt.values()), prog)
    t0 = time.perf_counter()
    model = sp.build_model(prog, props)
    build_s = time.perf_counter() - t0
    init = int(model.initial_states[0])
    out: dict[str, Any] = {"states": int(model.nr_states), "transitions": int(model.nr_transitions),
                           "build_seconds": build_s}
    t0 = time.perf_counter()
    for name, prop in zip(props_txt, props):
        res = sp.model_checking(model, prop, only_initial_states=True)
        out[name], out[f"{name}_lower"], out[f"{name}_upper"] = _value(res, init)
    out["check_seconds"] = time.perf_counter() - t0
    return out


def mdp_optimum(path: Path | str, constants: Mapping[str, Any] | None = None, *,
                reward: str = "time", constraint_reward: str = "c_rate",
                threshold: float = 0.9, target: str = "end",
                precision: Fraction = MULTI_PRECISION) -> dict[str, Any]:
    """Full-information optimum on an MDP.

    ``unconstrained``: ``R{reward}max=? [F target]`` (sound value iteration, bounds), the value
    of ``constraint_reward`` under the optimal (memoryless deterministic) scheduler; and
    ``constrained``: ``multi(R{reward}max=? [F target], R{constraint_reward}>=threshold [F target])``
    (Storm's Pareto-curve approximation, absolute precision ``precision``; its optimal
    scheduler may randomise). ``constrained`` is None when the constraint is infeasible.
    """
    sp = _stormpy()
    prog = _program(path, constants)
    thr = _exact(threshold)
    texts = {
        "max": f'R{{"{reward}"}}max=? [ F "{target}" ]',
        "multi": (f'multi(R{{"{reward}"}}max=? [ F "{target}" ], '
                  f'R{{"{constraint_reward}"}}>={thr.numerator}/{thr.denominator} [ F "{target}" ])'),
        "constraint": f'R{{"{constraint_reward}"}}=? [ F "{target}" ]',
        "constraint_max": f'R{{"{constraint_reward}"}}max=? [ F "{target}" ]',
    }
    props = dict(zip(texts, sp.parse_properties("; ".join(texts.values()), prog)))
    t0 = time.perf_counter()
    model = sp.build_model(prog, list(props.values()))
    out: dict[str, Any] = {"build_seconds": time.perf_counter() - t0, "states": int(model.nr_states),
                           "choices": int(model.nr_choices)}
    init = int(model.initial_states[0])
    t0 = time.perf_counter()
    res = sp.model_checking(model, props["max"], extract_scheduler=True)
    out["unconstrained"], out["unconstrained_lower"], out["unconstrained_upper"] = _value(res, init)
    dtmc = model.apply_scheduler(res.get_scheduler(), True)
    acc = sp.model_checking(dtmc, props["constraint"], only_initial_states=True)
    out["unconstrained_constraint_value"] = _value(acc, int(dtmc.initial_states[0]))[0]
    out["unconstrained_seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cmax = sp.model_checking(model, props["constraint_max"], only_initial_states=True)
    out["constraint_max"] = _value(cmax, init)[0]
    env = sp.environments.sound()
    env.modelchecker().multi().precision = sp.Rational(f"{precision.numerator}/{precision.denominator}")
    res = sp.model_checking(model, props["multi"], environment=env, only_initial_states=True)
    v = float(res.get_value(init))
    out["constrained"] = None if math.isinf(v) and v < 0 else v
    out["constrained_seconds"] = time.perf_counter() - t0
    out["multi_precision"] = float(precision)
    out["properties"] = texts
    return out


def pomdp_bound(path: Path | str, constants: Mapping[str, Any] | None, prop_text: str, method: str, *,
                limits: PomdpLimits = PomdpLimits()) -> dict[str, Any]:
    """One belief-based bound of an unbounded Rmax/Rmin/Pmax/Pmin property on a POMDP.

    ``method="unfolding"``: belief-MDP unfolding with ``limits.max_beliefs``/``max_seconds``;
    a lower bound for max (upper for min). ``method="discretization"``: Freudenthal grid of
    ``limits.resolution``; an upper bound for max (lower for min). ``completed`` says whether
    the exploration finished (for unfolding: then the value is the POMDP optimum; for
    discretisation it refers to the grid MDP and does not make the value exact).
    """
    sp = _stormpy()
    import stormpy.logic as L
    import stormpy.pomdp as spo

    prog = _program(path, constants)
    prop = sp.parse_properties(prop_text, prog)[0]
    t0 = time.perf_counter()
    pomdp = spo.make_canonic(sp.build_model(prog, [prop]))
    build_s = time.perf_counter() - t0
    maximise = prop.get_raw_formula().optimality_type == L.OptimizationDirection.MAXIMIZE
    t0 = time.perf_counter()
    if method == "unfolding":
        r = spo.verify_with_belief_unfolding(pomdp, prop, max_exploration_size=limits.max_beliefs,
                                             max_exploration_time=limits.max_seconds)
        bound = "lower" if maximise else "upper"
        setting = f"unfolding, <= {limits.max_beliefs} beliefs / {limits.max_seconds} s"
    elif method == "discretization":
        r = spo.verify_with_belief_discretization(pomdp, prop, resolution=limits.resolution)
        bound = "upper" if maximise else "lower"
        setting = f"discretisation, resolution {limits.resolution}"
    else:
        raise ValueError(f"unknown POMDP method {method!r}")
    st = r.statistics
    return {"method": method, "value": float(r.value), "bound": bound, "completed": bool(r.completed_exploration),
            "explored_beliefs": int(st.explored_beliefs), "discovered_beliefs": int(st.discovered_beliefs),
            "belief_mdp_states": int(st.belief_mdp_states), "states": int(pomdp.nr_states),
            "observations": int(pomdp.nr_observations), "build_seconds": build_s,
            "seconds": time.perf_counter() - t0, "setting": setting, "error": None}


def pomdp_bound_isolated(path: Path | str, constants: Mapping[str, Any] | None, prop_text: str, method: str, *,
                         limits: PomdpLimits = PomdpLimits()) -> dict[str, Any]:
    """:func:`pomdp_bound` in a child process (``python -m generator.studies.beyond``), killed after
    ``limits.timeout`` seconds (belief discretisation has no exploration limit)."""
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-pomdp-") as tmpd:
        job, res = Path(tmpd) / "job.json", Path(tmpd) / "result.json"
        job.write_text(json.dumps({
            "path": str(path), "constants": {k: str(_exact(v)) for k, v in (constants or {}).items()},
            "prop": prop_text, "method": method, "limits": dataclasses.asdict(limits)}))
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-m", "generator.studies.beyond", "pomdp-child", str(job), str(res)],
                                  cwd=str(ROOT), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                  timeout=limits.timeout)
            if res.exists():
                result = json.loads(res.read_text())
            else:
                tail = (proc.stderr or "").strip().splitlines()[-1:] or [""]
                result = {"error": f"child exited with code {proc.returncode}: {tail[0]}"}
        except subprocess.TimeoutExpired:
            result = {"error": f"timeout after {limits.timeout:g} s (child killed)"}
        result.setdefault("method", method)
        result["wall_seconds"] = time.perf_counter() - t0
        return result


def _pomdp_child_main(job_path: str, result_path: str) -> int:  # pragma: no cover - child process
    job = json.loads(Path(job_path).read_text())
    try:
        consts = {k: Fraction(v) for k, v in job["constants"].items()}
        out = pomdp_bound(job["path"], consts, job["prop"], job["method"], limits=PomdpLimits(**job["limits"]))
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        text = str(exc).strip().splitlines()
        out = {"error": f"{type(exc).__name__}: {text[0] if text else ''}"}
    Path(result_path).write_text(json.dumps(out))
    return 0


# --------------------------------------------------------------------------- models


def _model(params: Params, robot: str, form: str, design_mix: float | None, rounds: int | None,
           tmp: Path) -> tuple[Path, str, str]:
    """(path, sha256, where) of the model; models/ is used when it holds exactly this text."""
    p = params if rounds is None or rounds == params.rounds else params.replace("game.rounds", rounds)
    rendered: RenderedModel = render_model(build_tables(p, robot), form, design_mix, MODELS)
    if rendered.path.exists() and rendered.path.read_text() == rendered.text:
        return rendered.path, rendered.sha256, str(rendered.path.relative_to(ROOT))
    out = tmp / f"N{p.rounds}" / rendered.path.name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(rendered.text)
    where = (f"rendered with rounds={p.rounds} (temp)" if p.rounds != params.rounds
             else "rendered (models/ differs from a fresh render)")
    return out, rendered.sha256, f"{rendered.path.name} {where}"


def _record_index(results_dir: Path) -> dict[tuple[str, int, Fraction], dict[str, Any]]:
    """(model sha256, x, p) -> values of the paper sweep's records (ok records only)."""
    index: dict[tuple[str, int, Fraction], dict[str, Any]] = {}
    for f in sorted((Path(results_dir) / "records" / "paper").glob("*.json")):
        try:
            rec = json.loads(f.read_text())
            if rec.get("error") or rec.get("status", "ok") != "ok":
                continue
            pt = rec["point"]
            vals = {r["name"]: r for r in rec["runs"][0]["results"] if r.get("error") is None}
            if "efficiency" not in vals or "accuracy" not in vals:
                continue
            key = (rec["model"]["sha256"], int(pt["x"]), _exact(pt["p"]))
            index[key] = {"efficiency": vals["efficiency"]["value"], "accuracy": vals["accuracy"]["value"],
                          "efficiency_lower": vals["efficiency"].get("lower"),
                          "efficiency_upper": vals["efficiency"].get("upper"),
                          "accuracy_lower": vals["accuracy"].get("lower"),
                          "accuracy_upper": vals["accuracy"].get("upper"),
                          "source": f"record {rec.get('key', f.stem)[:16]}"}
        except (KeyError, IndexError, TypeError, ValueError, json.JSONDecodeError):
            continue
    return index


def _strategy_values(path: Path, sha: str, x: int, p: float, index: Mapping) -> dict[str, Any]:
    hit = index.get((sha, x, _exact(p)))
    if hit is not None:
        return dict(hit)
    t0 = time.perf_counter()
    out = dtmc_point(path, {"x": x, "p": p})
    out["source"] = f"computed ({time.perf_counter() - t0:.1f} s)"
    return out


# --------------------------------------------------------------------------- 1. optimality gap


def _pct(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not b or not math.isfinite(b):
        return None
    return 100.0 * a / b


def _num(v: Any) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def derived_gap_columns(row: Mapping[str, Any], threshold: float) -> dict[str, Any]:
    """Columns computed from one optimality-gap row's values (no model checking).

    * ``pomdp_lower_best``: max of Storm's unfolding bound and the DTMC strategy values (each
      DTMC robot is an observation-based controller of the same POMDP);
    * ``pomdp_optimum``: the unfolding value when its exploration completed (then it is exact);
    * ``obs_constrained_upper`` = min(MDP constrained optimum, POMDP optimum or upper bound): an upper bound
      for any observation-based robot that meets the accuracy requirement (its value is at most
      the unconstrained POMDP optimum and at most the full-information constrained optimum);
    * ``istsg_pct_*``: ISTSG efficiency as a percentage of each benchmark.
    """
    out: dict[str, Any] = {}
    cands = [(_num(row.get("pomdp_lower")), "Storm unfolding")]
    cands += [(_num(row.get(f"{s}_eff")), f"{STRATEGY_NAMES[x]} policy") for x, s in ((0, "nt"), (1, "sr"), (2, "istsg"))]
    cands = [c for c in cands if c[0] is not None]
    out["pomdp_lower_best"], out["pomdp_lower_best_source"] = max(cands, key=lambda c: c[0])
    done = row.get("pomdp_lower_completed")
    exact = _num(row.get("pomdp_lower")) if isinstance(done, (bool, int)) and bool(done) else None
    out["pomdp_optimum"] = exact     # the unfolding completed: its value is the POMDP optimum
    pomdp_up = exact if exact is not None else _num(row.get("pomdp_upper"))
    ups = [v for v in (_num(row.get("mdp_constrained")), pomdp_up) if v is not None]
    out["obs_constrained_upper"] = min(ups) if ups else None
    ist = _num(row.get("istsg_eff"))
    for key, col in (("pomdp_upper", "pomdp_upper"), ("pomdp_lower", "pomdp_lower"),
                     ("mdp_constrained", "mdp_constrained"), ("mdp_unconstrained", "mdp_unconstrained")):
        out[f"istsg_pct_{key}"] = _pct(ist, _num(row.get(col)))
    out["istsg_pct_obs_constrained_upper"] = _pct(ist, out["obs_constrained_upper"])
    out["istsg_meets_accuracy"] = bool(ist is not None and float(row["istsg_acc"]) >= threshold)
    return out


def optimality_gap(params: Params | None = None, *, robot: str = "high",
                   mixes: Sequence[float] = GAP_MIXES, rounds: int | None = None,
                   limits: PomdpLimits = PomdpLimits(), results_dir: Path = RESULTS,
                   use_records: bool = True, progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """ISTSG and the paper's other strategies against the full-information (MDP) and the
    observation-based (POMDP) optima, one row per task mix p (DTMC at its design mix p).

    ``rounds=None`` uses the parameter file's horizon (100) and the committed models; another
    value renders all three forms with that horizon to a temp dir (all columns consistently).
    """
    params = params or load_params()
    say = progress or (lambda _msg: None)
    thr = params.accuracy_requirement
    n = rounds or params.rounds
    index = _record_index(results_dir) if use_records and n == params.rounds else {}
    version = engine_version()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-") as tmpd:
        tmp = Path(tmpd)
        mdp_path, mdp_sha, mdp_where = _model(params, robot, "mdp", None, n, tmp)
        pomdp_path, pomdp_sha, pomdp_where = _model(params, robot, "pomdp", None, n, tmp)
        for p in mixes:
            row: dict[str, Any] = {"robot": robot, "rounds": n, "p": p}
            dtmc_path, dtmc_sha, dtmc_where = _model(params, robot, "dtmc", p, n, tmp)
            sources = []
            for x, short in ((0, "nt"), (1, "sr"), (2, "istsg")):
                v = _strategy_values(dtmc_path, dtmc_sha, x, p, index)
                row[f"{short}_eff"], row[f"{short}_acc"] = v["efficiency"], v["accuracy"]
                sources.append(f"x={x}: {v['source']}")
            say(f"N={n} p={p:g}: strategies {row['nt_eff']:.2f} / {row['sr_eff']:.2f} / {row['istsg_eff']:.2f}")
            m = mdp_optimum(mdp_path, {"p": p}, threshold=thr)
            row.update({"mdp_unconstrained": m["unconstrained"], "mdp_unconstrained_acc": m["unconstrained_constraint_value"],
                        "mdp_constrained": m["constrained"], "mdp_max_acc": m["constraint_max"],
                        "mdp_build_s": m["build_seconds"], "mdp_unconstrained_s": m["unconstrained_seconds"],
                        "mdp_multi_s": m["constrained_seconds"]})
            say(f"N={n} p={p:g}: MDP max {m['unconstrained']:.2f} (acc {m['unconstrained_constraint_value']:.4f}), "
                f"constrained {m['constrained']}, {m['build_seconds'] + m['unconstrained_seconds'] + m['constrained_seconds']:.1f} s")
            prop = 'R{"time"}max=? [ F "end" ]'
            lo = pomdp_bound_isolated(pomdp_path, {"p": p}, prop, "unfolding", limits=limits)
            up = pomdp_bound_isolated(pomdp_path, {"p": p}, prop, "discretization", limits=limits)
            for tag, r in (("lower", lo), ("upper", up)):
                row[f"pomdp_{tag}"] = r.get("value")
                row[f"pomdp_{tag}_completed"] = r.get("completed")
                row[f"pomdp_{tag}_beliefs"] = r.get("explored_beliefs")
                row[f"pomdp_{tag}_s"] = r.get("wall_seconds")
                row[f"pomdp_{tag}_error"] = r.get("error")
            say(f"N={n} p={p:g}: POMDP [{lo.get('value')}, {up.get('value')}] "
                f"(unfolding completed={lo.get('completed')} {lo.get('wall_seconds', 0):.1f} s, "
                f"discretisation {up.get('wall_seconds', 0):.1f} s) {lo.get('error') or ''}{up.get('error') or ''}")
            row.update(derived_gap_columns(row, thr))
            row.update({
                "dtmc_model": dtmc_where, "dtmc_sha256": dtmc_sha, "mdp_model": mdp_where, "mdp_sha256": mdp_sha,
                "pomdp_model": pomdp_where, "pomdp_sha256": pomdp_sha, "engine": version,
                "strategy_source": "; ".join(sources),
                "bound_types": ("strategies: sound VI (DTMC); mdp_unconstrained: sound VI; "
                                f"mdp_constrained: multi-objective PCAA, abs. precision {float(MULTI_PRECISION):g}; "
                                "pomdp_lower: belief unfolding = lower bound for max (exact iff completed); "
                                "pomdp_upper: belief discretisation = upper bound for max; both unconstrained"),
                "pomdp_limits": limits.describe(), "accuracy_requirement": thr,
            })
            rows.append(row)
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- 2. robustness


def robustness(params: Params | None = None, *, robot: str = "high", design_mix: float = 0.5,
               ps: Sequence[float] = SWEEP_PS, xs: Sequence[int] = (0, 1, 2), rounds: int | None = None,
               results_dir: Path = RESULTS, use_records: bool = True,
               progress: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Efficiency and accuracy of the strategies designed for ``design_mix`` at true task
    mixes ``ps`` (float builds, sound value iteration), one row per (strategy, p)."""
    params = params or load_params()
    say = progress or (lambda _msg: None)
    n = rounds or params.rounds
    thr = params.accuracy_requirement
    index = _record_index(results_dir) if use_records and n == params.rounds else {}
    version = engine_version()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-") as tmpd:
        path, sha, where = _model(params, robot, "dtmc", design_mix, n, Path(tmpd))
        matched: dict[float, dict[str, Any]] = {}
        if 2 in xs:     # ISTSG designed for the true p, where such a file exists (design mixes)
            for p in ps:
                if any(math.isclose(p, m) for m in params.design_task_mixes):
                    mp, msha, _ = _model(params, robot, "dtmc", p, n, Path(tmpd))
                    matched[p] = _strategy_values(mp, msha, 2, p, index)
        for x in xs:
            for p in ps:
                t0 = time.perf_counter()
                v = _strategy_values(path, sha, x, p, index)
                mv = matched.get(p) if x == 2 else None
                rows.append({
                    "matched_design_efficiency": mv["efficiency"] if mv else None,
                    "matched_design_accuracy": mv["accuracy"] if mv else None,
                    "efficiency_pct_of_matched": _pct(v["efficiency"], mv["efficiency"]) if mv else None,
                    "robot": robot, "design_mix": design_mix, "x": x, "strategy": STRATEGY_NAMES[x], "p": p,
                    "efficiency": v["efficiency"], "efficiency_lower": v.get("efficiency_lower"),
                    "efficiency_upper": v.get("efficiency_upper"), "accuracy": v["accuracy"],
                    "accuracy_lower": v.get("accuracy_lower"), "accuracy_upper": v.get("accuracy_upper"),
                    "meets_accuracy": v["accuracy"] >= thr, "seconds": time.perf_counter() - t0,
                    "source": v["source"], "rounds": n, "model": where, "model_sha256": sha, "engine": version,
                    "bound_type": "sound value iteration (value with lower/upper bounds)",
                })
                say(f"robustness x={x} p={p:g}: eff {v['efficiency']:.2f} acc {v['accuracy']:.4f} "
                    f"({time.perf_counter() - t0:.1f} s)")
    return pd.DataFrame(rows)


def accuracy_ranges(df: pd.DataFrame, threshold: float = 0.9) -> pd.DataFrame:
    """Per strategy: the grid points with accuracy >= threshold, as intervals, with the
    crossing points linearly interpolated between neighbouring grid points."""
    out = []
    for (x, name), g in df.sort_values("p").groupby(["x", "strategy"]):
        ps, acc = list(g["p"]), list(g["accuracy"])
        intervals: list[tuple[float, float]] = []
        start = None
        for i, (p, a) in enumerate(zip(ps, acc)):
            ok = a >= threshold
            if ok and start is None:
                start = ps[0] if i == 0 else _cross(ps[i - 1], acc[i - 1], p, a, threshold)
            if not ok and start is not None:
                intervals.append((start, _cross(ps[i - 1], acc[i - 1], p, a, threshold)))
                start = None
        if start is not None:
            intervals.append((start, ps[-1]))
        grid = [p for p, a in zip(ps, acc) if a >= threshold]
        out.append({"x": x, "strategy": name, "grid_points_meeting": ", ".join(f"{p:g}" for p in grid) or "none",
                    "range_interpolated": _fmt_intervals(intervals),
                    "min_accuracy": min(acc), "p_at_min": ps[acc.index(min(acc))]})
    return pd.DataFrame(out)


def _cross(p0: float, a0: float, p1: float, a1: float, thr: float) -> float:
    return p0 + (thr - a0) * (p1 - p0) / (a1 - a0) if a1 != a0 else p0


def _fmt_intervals(iv: Iterable[tuple[float, float]], digits: int = 3) -> str:
    parts = [f"[{a:.{digits}f}, {b:.{digits}f}]" for a, b in iv]
    return " u ".join(parts) if parts else "empty"


# --------------------------------------------------------------------------- exact polynomials


class _Poly:
    """Polynomial in one variable with Fraction coefficients (index = degree)."""

    def __init__(self, coeffs: Sequence[Fraction]):
        c = list(coeffs)
        while len(c) > 1 and c[-1] == 0:
            c.pop()
        self.c = c or [Fraction(0)]

    @staticmethod
    def const(v: Fraction | int) -> "_Poly":
        return _Poly([Fraction(v)])

    def __add__(self, o: "_Poly") -> "_Poly":
        n = max(len(self.c), len(o.c))
        return _Poly([(self.c[i] if i < len(self.c) else 0) + (o.c[i] if i < len(o.c) else 0) for i in range(n)])

    def __neg__(self) -> "_Poly":
        return _Poly([-v for v in self.c])

    def __sub__(self, o: "_Poly") -> "_Poly":
        return self + (-o)

    def __mul__(self, o: "_Poly") -> "_Poly":
        out = [Fraction(0)] * (len(self.c) + len(o.c) - 1)
        for i, a in enumerate(self.c):
            if a:
                for j, b in enumerate(o.c):
                    out[i + j] += a * b
        return _Poly(out)

    def __pow__(self, k: int) -> "_Poly":
        out = _Poly.const(1)
        for _ in range(k):
            out = out * self
        return out

    def is_const(self) -> bool:
        return len(self.c) == 1

    def __call__(self, x: Fraction) -> Fraction:
        acc = Fraction(0)
        for v in reversed(self.c):
            acc = acc * x + v
        return acc


def poly_from_text(text: str, var: str = "p") -> _Poly:
    """Parse Storm's (CLN) polynomial text, e.g. ``3*p^2+(-1)*p+1`` or ``(p-1)*(2*p+1)``."""
    tree = ast.parse(text.replace("^", "**"), mode="eval")

    def ev(node: ast.AST) -> _Poly:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int):
            return _Poly.const(node.value)
        if isinstance(node, ast.Name) and node.id == var:
            return _Poly([Fraction(0), Fraction(1)])
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            a, b = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Add):
                return a + b
            if isinstance(node.op, ast.Sub):
                return a - b
            if isinstance(node.op, ast.Mult):
                return a * b
            if isinstance(node.op, ast.Div) and b.is_const() and b.c[0] != 0:
                return a * _Poly.const(1 / b.c[0])
            if isinstance(node.op, ast.Pow) and b.is_const() and b.c[0].denominator == 1 and b.c[0] >= 0:
                return a ** int(b.c[0])
        raise ValueError(f"cannot read polynomial text near {ast.dump(node)[:80]}")

    return ev(tree)


@dataclass(frozen=True)
class ExactFunction:
    """A rational function num(p)/den(p) with exact coefficients, from a Storm result."""

    text: str
    num: _Poly
    den: _Poly

    @classmethod
    def from_storm(cls, rf: Any, var: str = "p") -> "ExactFunction":
        return cls(str(rf), poly_from_text(str(rf.numerator), var), poly_from_text(str(rf.denominator), var))

    def __call__(self, p: Fraction | float | str) -> Fraction:
        x = _exact(p) if not isinstance(p, str) else Fraction(p)
        return self.num(x) / self.den(x)

    @property
    def degree(self) -> tuple[int, int]:
        return len(self.num.c) - 1, len(self.den.c) - 1

    def level_set(self, level: float | Fraction, *, grid: int = 1000, tol: Fraction = Fraction(1, 10**10),
                  lo: Fraction = Fraction(0), hi: Fraction = Fraction(1)) -> list[tuple[float, float]]:
        """Intervals of [lo, hi] where f(p) >= level: sign changes on a grid of ``grid``
        steps, refined by exact bisection to ``tol`` (a double root between two grid points
        with no sign change would be missed)."""
        lev = _exact(level)
        pts = [lo + (hi - lo) * Fraction(k, grid) for k in range(grid + 1)]
        ok = [self(p) >= lev for p in pts]
        out: list[tuple[float, float]] = []
        start: Fraction | None = pts[0] if ok[0] else None
        for i in range(1, len(pts)):
            if ok[i] != ok[i - 1]:
                a, b = pts[i - 1], pts[i]
                while b - a > tol:
                    mid = (a + b) / 2
                    if (self(mid) >= lev) == ok[i - 1]:
                        a = mid
                    else:
                        b = mid
                cross = (a + b) / 2
                if ok[i]:
                    start = cross
                else:
                    out.append((float(start), float(cross)))  # type: ignore[arg-type]
                    start = None
        if start is not None:
            out.append((float(start), float(hi)))
        return out


# --------------------------------------------------------------------------- 2a. parametric


def parametric_functions(path: Path | str, x: int, properties: Mapping[str, str] | None = None
                         ) -> tuple[dict[str, Any], dict[str, float]]:
    """Exact rational functions of the open p for a DTMC with x instantiated:
    ({name: storm FactorizedRationalFunction}, {"states", "transitions", "build_seconds", "check_seconds"})."""
    sp = _stormpy()
    texts = dict(properties or {"efficiency": EFFICIENCY, "accuracy": ACCURACY})
    prog = _program(path, {"x": x})
    props = sp.parse_properties("; ".join(texts.values()), prog)
    t0 = time.perf_counter()
    pm = sp.build_model[sp.RationalFunction](prog, props)
    info: dict[str, float] = {"states": pm.nr_states, "transitions": pm.nr_transitions,
                              "build_seconds": time.perf_counter() - t0}
    t0 = time.perf_counter()
    init = int(pm.initial_states[0])
    fns = {name: sp.model_checking(pm, prop, only_initial_states=True).get_value(init)
           for name, prop in zip(texts, props)}
    info["check_seconds"] = time.perf_counter() - t0
    return fns, info


def _storm_eval(rf: Any, p: Fraction) -> float:
    sp = _stormpy()
    variables = list(rf.gather_variables())
    if not variables:                     # constant in p
        return float(rf.evaluate({}))
    return float(rf.evaluate({variables[0]: sp.RationalFunctionCoefficient(f"{p.numerator}/{p.denominator}")}))


def _strategy_lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip().startswith("formula pe_")]


def parametric_robustness(params: Params | None = None, *, robot: str = "high", design_mix: float = 0.5,
                          rounds: int = PARAMETRIC_ROUNDS, xs: Sequence[int] = (0, 1, 2),
                          check_ps: Sequence[float] = (0.2, 0.5, 0.8), curve_points: int = 101,
                          progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Exact efficiency and accuracy as rational functions of p (strategy tables of
    ``design_mix`` fixed, ``rounds``-round horizon), with float point checks at ``check_ps``
    and the exact p-range where accuracy >= the requirement."""
    params = params or load_params()
    say = progress or (lambda _msg: None)
    thr = params.accuracy_requirement
    pp = params.replace("game.rounds", rounds) if rounds != params.rounds else params
    tables = build_tables(pp, robot)
    full = render_model(build_tables(params, robot), "dtmc", design_mix, MODELS)
    out: dict[str, Any] = {"robot": robot, "design_mix": design_mix, "rounds": rounds, "engine": engine_version(),
                           "accuracy_requirement": thr, "bound_type": "exact (rational functions of p)",
                           "strategies": {}}
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-par-") as tmpd:
        rendered = render_model(tables, "dtmc", design_mix, Path(tmpd))
        rendered.path.write_text(rendered.text)
        out["model"] = f"{rendered.path.name} rendered with rounds={rounds} (temp)"
        out["model_sha256"] = rendered.sha256
        out["strategy_tables_match_full_model"] = _strategy_lines(rendered.text) == _strategy_lines(full.text)
        for x in xs:
            fns, info = parametric_functions(rendered.path, x)
            entry: dict[str, Any] = {"strategy": STRATEGY_NAMES[x], **info, "functions": {}, "point_checks": []}
            exact = {name: ExactFunction.from_storm(rf) for name, rf in fns.items()}
            for name, f in exact.items():
                entry["functions"][name] = {"text": f.text, "degree_num_den": f.degree}
            for p in check_ps:
                fl = dtmc_point(rendered.path, {"x": x, "p": p})
                for name, f in exact.items():
                    v_exact = f(p)
                    entry["point_checks"].append({
                        "p": p, "property": name, "exact": str(v_exact), "exact_float": float(v_exact),
                        "storm_evaluate": _storm_eval(fns[name], _exact(p)), "float_check": fl[name],
                        "abs_diff": abs(float(v_exact) - fl[name])})
            entry["max_abs_diff"] = max(c["abs_diff"] for c in entry["point_checks"])
            entry["accuracy_ge_requirement"] = exact["accuracy"].level_set(thr)
            grid = [Fraction(k, curve_points - 1) for k in range(curve_points)]
            entry["curve"] = {"p": [float(g) for g in grid],
                              **{name: [float(f(g)) for g in grid] for name, f in exact.items()}}
            say(f"parametric N={rounds} x={x}: build {info['build_seconds']:.1f} s, check {info['check_seconds']:.1f} s, "
                f"max |exact - float| = {entry['max_abs_diff']:.2e}, accuracy >= {thr}: "
                f"{_fmt_intervals(entry['accuracy_ge_requirement'], 4)}")
            out["strategies"][str(x)] = entry
    return out


# --------------------------------------------------------------------------- figures


def _style() -> Any:
    import matplotlib
    import matplotlib.style

    return matplotlib.style.context("default"), matplotlib.rc_context(
        {"svg.hashsalt": "hrc-trust-verify-beyond", "svg.fonttype": "path", "font.size": 9})


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    png, svg = out / f"{stem}.png", out / f"{stem}.svg"
    s1, s2 = _style()
    with s1, s2:
        fig.savefig(png, dpi=120, format="png", metadata={"Software": None})
        fig.savefig(svg, format="svg", metadata={"Date": None, "Creator": None})
    return [png, svg]


_COLOURS = {"no-trust": "tab:gray", "single-round": "tab:orange", "multi-round": "tab:green"}


def gap_figure(df: pd.DataFrame, out_dir: Path) -> list[Path]:
    from matplotlib.figure import Figure

    s1, s2 = _style()
    with s1, s2:
        fig = Figure(figsize=(10, 4), layout="constrained")
        ax1, ax2 = fig.subplots(1, 2)
        main = df[df["rounds"] == df["rounds"].max()].sort_values("p")
        n = int(main["rounds"].iloc[0])
        p = main["p"]
        ax1.fill_between(p, main["pomdp_lower_best"], main["pomdp_upper"], color="tab:purple", alpha=0.15,
                         label="POMDP optimum lies here")
        for col, lab, st in (("mdp_unconstrained", "MDP (trust seen), unconstrained", "k--"),
                             ("mdp_constrained", "MDP, accuracy >= req.", "k-"),
                             ("pomdp_upper", "POMDP upper (discretisation)", "m:"),
                             ("pomdp_lower", "POMDP lower (Storm unfolding)", "m-."),
                             ("nt_eff", "no-trust", None), ("sr_eff", "single-round", None),
                             ("istsg_eff", "multi-round (ISTSG)", None)):
            if col in ("nt_eff", "sr_eff", "istsg_eff"):
                name = {"nt_eff": "no-trust", "sr_eff": "single-round", "istsg_eff": "multi-round"}[col]
                ax1.plot(p, main[col], "o-", color=_COLOURS[name], label=lab)
            else:
                ax1.plot(p, main[col], st, label=lab)
        ax1.set_xlabel("task mix P(nrm) = design mix")
        ax1.set_ylabel("efficiency R{time}")
        ax1.set_title(f"efficiency, high robot, {n} rounds")
        ax1.legend(fontsize=7)
        width = 0.035
        for k, (col, lab) in enumerate((("istsg_pct_pomdp_upper", "of POMDP upper bound"),
                                        ("istsg_pct_mdp_constrained", "of MDP constrained optimum"),
                                        ("istsg_pct_mdp_unconstrained", "of MDP unconstrained optimum"))):
            ax2.bar(p + (k - 1) * width, main[col], width=width, label=lab)
        ax2.axhline(100, color="k", lw=0.8)
        lo = min(main[["istsg_pct_pomdp_upper", "istsg_pct_mdp_constrained", "istsg_pct_mdp_unconstrained"]].min())
        ax2.set_ylim(max(0.0, math.floor(lo / 5) * 5 - 5), 101)
        ax2.set_xlabel("task mix P(nrm)")
        ax2.set_ylabel("ISTSG efficiency, % of benchmark")
        ax2.set_title("ISTSG as a share of the optima")
        ax2.legend(fontsize=7, loc="lower right")
    return _save(fig, out_dir, "optimality_gap")


def robustness_figure(df: pd.DataFrame, par: Mapping[str, Any] | None, out_dir: Path, threshold: float) -> list[Path]:
    from matplotlib.figure import Figure

    s1, s2 = _style()
    with s1, s2:
        fig = Figure(figsize=(12, 3.8), layout="constrained")
        axes = fig.subplots(1, 3 if par else 2)
        n = int(df["rounds"].iloc[0])
        p0 = float(df["design_mix"].iloc[0])
        for name, g in df.sort_values("p").groupby("strategy", sort=False):
            axes[0].plot(g["p"], g["efficiency"], "o-", color=_COLOURS[name], label=name, ms=3)
            axes[1].plot(g["p"], g["accuracy"], "o-", color=_COLOURS[name], label=name, ms=3)
        if "matched_design_efficiency" in df.columns:
            mt = df[df["matched_design_efficiency"].notna()]
            if not mt.empty:
                axes[0].plot(mt["p"], mt["matched_design_efficiency"], "D", mfc="none", color="tab:green",
                             label="ISTSG designed for p")
                axes[1].plot(mt["p"], mt["matched_design_accuracy"], "D", mfc="none", color="tab:green",
                             label="ISTSG designed for p")
        for ax in axes:
            ax.axvline(p0, color="k", lw=0.6, ls=":")
            ax.set_xlabel("true task mix P(nrm)")
        axes[0].set_ylabel("efficiency R{time}")
        axes[0].set_title(f"efficiency, tables for p0={p0:g}, {n} rounds")
        axes[1].axhline(threshold, color="tab:red", lw=0.8, ls="--", label=f"requirement {threshold:g}")
        axes[1].set_ylabel("accuracy R{c_rate}")
        axes[1].set_title(f"accuracy, {n} rounds (float sweep)")
        axes[0].legend(fontsize=7)
        axes[1].legend(fontsize=7)
        if par:
            ax = axes[2]
            for x, e in par["strategies"].items():
                name = e["strategy"]
                ax.plot(e["curve"]["p"], e["curve"]["accuracy"], "-", color=_COLOURS[name], label=f"{name} (exact)")
                pts = [c for c in e["point_checks"] if c["property"] == "accuracy"]
                ax.plot([c["p"] for c in pts], [c["float_check"] for c in pts], "x", color="k", ms=5)
            ax.axhline(threshold, color="tab:red", lw=0.8, ls="--")
            ax.set_ylabel("accuracy")
            ax.set_title(f"exact in p, {par['rounds']} rounds (x = float checks)")
            ax.legend(fontsize=7)
    return _save(fig, out_dir, "robustness")


# --------------------------------------------------------------------------- writing


def _md_table(df: pd.DataFrame, floatfmt: str = ".6g", formats: Mapping[str, str] | None = None) -> str:
    """Markdown table; ``formats`` maps column names to format specs (others: ``floatfmt``)."""
    if not formats:
        return df.to_markdown(index=False, floatfmt=floatfmt)
    df = df.copy()
    for col in df.columns:
        spec = formats.get(col, floatfmt)
        df[col] = [("" if v is None or (isinstance(v, float) and math.isnan(v))
                    else format(v, spec) if isinstance(v, float) else str(v)) for v in df[col]]
    return df.to_markdown(index=False, disable_numparse=True, colalign=["right"] * len(df.columns))


def _gap_markdown(df: pd.DataFrame) -> str:
    lines = ["# Optimality gap: ISTSG against the full-information and observation-based optima", ""]
    thr = df["accuracy_requirement"].iloc[0]
    for n, g in df.groupby("rounds", sort=False):
        g = g.sort_values("p", ascending=False)
        lines += [f"## {n} rounds (high robot; DTMC strategies at p = their design mix)", ""]
        vals = g[["p", "nt_eff", "sr_eff", "istsg_eff", "istsg_acc", "pomdp_lower", "pomdp_lower_completed",
                  "pomdp_lower_best", "pomdp_upper", "mdp_constrained", "mdp_unconstrained",
                  "mdp_unconstrained_acc"]].rename(columns={
                      "nt_eff": "no-trust", "sr_eff": "single-round", "istsg_eff": "ISTSG", "istsg_acc": "ISTSG acc",
                      "pomdp_lower": "POMDP lower (unfolding)", "pomdp_lower_completed": "unfolding complete",
                      "pomdp_lower_best": "POMDP lower (best)", "pomdp_upper": "POMDP upper (discr.)",
                      "mdp_constrained": f"MDP acc>={thr:g}", "mdp_unconstrained": "MDP unconstr.",
                      "mdp_unconstrained_acc": "its acc"})
        lines += [_md_table(vals, ".2f", {"p": ".1f", "ISTSG acc": ".4f", "its acc": ".4f"}), ""]
        pct = g[["p", "istsg_pct_pomdp_lower", "istsg_pct_pomdp_upper", "istsg_pct_mdp_constrained",
                 "istsg_pct_mdp_unconstrained", "obs_constrained_upper", "istsg_pct_obs_constrained_upper",
                 "mdp_multi_s", "pomdp_lower_s", "pomdp_upper_s"]].rename(columns={
                     "obs_constrained_upper": "obs.+acc. upper", "istsg_pct_obs_constrained_upper": "% of obs.+acc. upper",
                     "istsg_pct_pomdp_lower": "% of POMDP lower", "istsg_pct_pomdp_upper": "% of POMDP upper",
                     "istsg_pct_mdp_constrained": "% of MDP constr.", "istsg_pct_mdp_unconstrained": "% of MDP unconstr.",
                     "mdp_multi_s": "multi-obj. s", "pomdp_lower_s": "unfolding s", "pomdp_upper_s": "discr. s"})
        lines += ["ISTSG efficiency as a percentage of each benchmark (and run times):", "",
                  _md_table(pct, ".2f", {"p": ".1f"}), ""]
    r0 = df.iloc[0]
    lines += ["## Reading the table", "",
              f"* Bound types: {r0['bound_types']}.",
              f"* POMDP limits: {r0['pomdp_limits']}.",
              "* `POMDP lower (best)` is the larger of Storm's unfolding bound and the best DTMC strategy value: the "
              "DTMC robot is an observation-based (randomised, finite-memory) controller of the same POMDP, so its value "
              "is achievable by an observation-based robot. The POMDP optimum lies in [POMDP lower (best), POMDP upper].",
              "* `obs.+acc. upper` = min(MDP acc>=req., POMDP optimum if the unfolding completed, else POMDP upper): no observation-based robot that meets the "
              "accuracy requirement can be more efficient (Storm computes neither a constrained POMDP optimum nor a "
              "scheduler for the multi-objective query).",
              "* The POMDP values are for the unconstrained objective (Storm has no multi-objective POMDP analysis); "
              "the MDP values are for a robot that sees the hidden trust, an upper bound for any real robot.",
              "* No MDP value is ever presented as a POMDP value.", "",
              "## Provenance", ""]
    prov = df[["rounds", "p", "dtmc_model", "dtmc_sha256", "mdp_model", "mdp_sha256", "pomdp_model", "pomdp_sha256",
               "engine", "strategy_source"]].copy()
    for c in ("dtmc_sha256", "mdp_sha256", "pomdp_sha256"):
        prov[c] = prov[c].str[:16]
    lines += [_md_table(prov), ""]
    errs = df[[c for c in df.columns if c.endswith("_error")]].dropna(how="all")
    if not errs.empty:
        lines += ["## Errors", "", _md_table(errs), ""]
    return "\n".join(lines) + "\n"


def _robust_markdown(df: pd.DataFrame, ranges: pd.DataFrame, par: Mapping[str, Any] | None) -> str:
    n = int(df["rounds"].iloc[0])
    p0 = df["design_mix"].iloc[0]
    thr = None
    lines = ["# Robustness to task-mix shift", "",
             f"Strategy tables of `{df['model'].iloc[0]}` (designed for p0 = {p0:g}) kept fixed; true task mix p varied.",
             "", f"## Float sweep, {n} rounds (sound value iteration)", ""]
    eff = df.pivot(index="p", columns="strategy", values="efficiency")
    acc = df.pivot(index="p", columns="strategy", values="accuracy")
    order = [s for s in STRATEGY_NAMES.values() if s in eff.columns]
    tab = pd.DataFrame({"p": eff.index})
    for s in order:
        tab[f"eff {s}"] = eff[s].values
    for s in order:
        tab[f"acc {s}"] = acc[s].values
    lines += [_md_table(tab, ".4f", {c: ".2f" for c in tab.columns if c.startswith("eff")} | {"p": ".1f"}), ""]
    mt = df[(df["x"] == 2) & df["matched_design_efficiency"].notna()]
    if not mt.empty:
        lines += [f"ISTSG with the p0 = {p0:g} tables against ISTSG designed for the true p (files "
                  "`hrc_<robot>_p<p>.pm`, where they exist):", "",
                  _md_table(mt[["p", "efficiency", "matched_design_efficiency", "efficiency_pct_of_matched",
                                "accuracy", "matched_design_accuracy"]].rename(columns={
                                    "efficiency": f"eff (p0={p0:g} tables)", "matched_design_efficiency": "eff (tables for p)",
                                    "efficiency_pct_of_matched": "% of matched", "accuracy": f"acc (p0={p0:g})",
                                    "matched_design_accuracy": "acc (matched)"}), ".4f",
                            {"p": ".1f", f"eff (p0={p0:g} tables)": ".2f", "eff (tables for p)": ".2f",
                             "% of matched": ".2f"}), ""]
    lines += ["Where accuracy meets the requirement (grid points; crossings linearly "
              "interpolated between grid points):", "", _md_table(ranges, ".4f"), ""]
    if par:
        thr = par["accuracy_requirement"]
        lines += [f"## Exact (parametric engine), {par['rounds']} rounds", "",
                  f"Model {par['model']} (sha256 {par['model_sha256'][:16]}); strategy tables identical to the "
                  f"{n}-round file: {par['strategy_tables_match_full_model']}. Engine {par['engine']}.", ""]
        rows = []
        for x, e in par["strategies"].items():
            rows.append({"strategy": e["strategy"], "states": e["states"], "build s": e["build_seconds"],
                         "check s": e["check_seconds"],
                         "degree eff (num, den)": str(tuple(e["functions"]["efficiency"]["degree_num_den"])),
                         "degree acc (num, den)": str(tuple(e["functions"]["accuracy"]["degree_num_den"])),
                         "max |exact - float|": e["max_abs_diff"],
                         f"p with accuracy >= {thr:g} (exact)": _fmt_intervals(e["accuracy_ge_requirement"], 4)})
        lines += [_md_table(pd.DataFrame(rows), ".3g"), "", "Point checks (exact rational function vs float build):", ""]
        pc = [{"strategy": e["strategy"], **{k: c[k] for k in ("p", "property", "exact_float", "float_check", "abs_diff")}}
              for e in par["strategies"].values() for c in e["point_checks"]]
        lines += [_md_table(pd.DataFrame(pc), ".10g"), "",
                  "The full rational functions are in `parametric_robustness.json`. Accuracy is a per-round rate, so "
                  f"its p-range on {par['rounds']} rounds is indicative for, not equal to, the {n}-round range.", ""]
    lines += ["## Provenance", "",
              _md_table(df[["rounds", "model", "model_sha256", "engine", "bound_type"]].drop_duplicates()), ""]
    return "\n".join(lines) + "\n"


def write_beyond(results_dir: Path | str = RESULTS, *, params: Params | None = None, quick: bool = False,
                 progress: Callable[[str], None] | None = None) -> list[Path]:
    """Run the three studies and write results/beyond/ (CSV, Markdown, JSON, PNG + SVG).

    ``quick`` (smoke test): p=0.5 only, robustness at p in {0, 0.5, 1}, parametric on 4 rounds,
    no small-horizon POMDP rows."""
    results_dir = Path(results_dir)
    out = results_dir / "beyond"
    out.mkdir(parents=True, exist_ok=True)
    params = params or load_params()
    say = progress or (lambda _msg: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    mixes = (0.5,) if quick else GAP_MIXES
    frames = [optimality_gap(params, mixes=mixes, results_dir=results_dir, progress=say)]
    if not quick:
        frames.append(optimality_gap(params, mixes=mixes, rounds=SMALL_HORIZON, results_dir=results_dir, progress=say))
    gap = pd.concat(frames, ignore_index=True)
    timings["optimality_gap"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rob = robustness(params, ps=(0.0, 0.5, 1.0) if quick else SWEEP_PS, results_dir=results_dir, progress=say)
    timings["robustness"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    par = parametric_robustness(params, rounds=4 if quick else PARAMETRIC_ROUNDS, progress=say)
    timings["parametric_robustness"] = time.perf_counter() - t0
    gap.to_csv(out / "optimality_gap.csv", index=False)
    rob.to_csv(out / "robustness.csv", index=False)
    (out / "parametric_robustness.json").write_text(json.dumps({**par, "timings_seconds": timings}, indent=1) + "\n")
    say("timings: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()))
    return [out / "optimality_gap.csv", out / "robustness.csv", out / "parametric_robustness.json"] + \
        render_beyond(results_dir, threshold=params.accuracy_requirement)


def render_beyond(results_dir: Path | str = RESULTS, *, threshold: float | None = None) -> list[Path]:
    """(Re)write the Markdown tables and the figures of results/beyond/ from its CSV and JSON
    files (no model checking)."""
    out = Path(results_dir) / "beyond"
    gap = pd.read_csv(out / "optimality_gap.csv")
    rob = pd.read_csv(out / "robustness.csv")
    par = json.loads((out / "parametric_robustness.json").read_text())
    thr = float(gap["accuracy_requirement"].iloc[0]) if threshold is None else threshold
    derived = pd.DataFrame([derived_gap_columns(r, thr) for r in gap.to_dict("records")])
    gap = pd.concat([gap.drop(columns=[c for c in derived.columns if c in gap.columns]), derived], axis=1)
    gap.to_csv(out / "optimality_gap.csv", index=False)
    ranges = accuracy_ranges(rob, thr)
    (out / "optimality_gap.md").write_text(_gap_markdown(gap))
    (out / "robustness.md").write_text(_robust_markdown(rob, ranges, par))
    paths = [out / "optimality_gap.md", out / "robustness.md"]
    paths += gap_figure(gap, out)
    paths += robustness_figure(rob, par, out, thr)
    return paths


if __name__ == "__main__":  # pragma: no cover - used by pomdp_bound_isolated
    if len(sys.argv) == 4 and sys.argv[1] == "pomdp-child":
        raise SystemExit(_pomdp_child_main(sys.argv[2], sys.argv[3]))
    raise SystemExit("usage: python -m generator.studies.beyond pomdp-child JOB.json RESULT.json (internal)")
