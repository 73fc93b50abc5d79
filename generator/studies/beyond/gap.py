"""Optimality gap: the paper's strategies against the full-information (MDP) and the
observation-based (POMDP) optima of the same game.

* MDP ``hrc_<robot>.nm`` (the robot sees trust): ``R{"time"}max=? [F "end"]`` with the
  accuracy of its optimal scheduler, and Storm's multi-objective
  ``multi(R{"time"}max=? [F "end"], R{"c_rate"}>=E_p [F "end"])`` (the best efficiency of
  any -- possibly randomised, history-dependent -- robot meeting the requirement E_p);
* POMDP ``hrc_<robot>.pomdp`` (trust hidden): ``R{"time"}max=? [F "end"]`` bracketed by
  belief unfolding (a LOWER bound for max) and belief discretisation (an UPPER bound).
  Storm has no multi-objective POMDP procedure, so the POMDP bounds are *unconstrained*.

The DTMC is the POMDP with the robot's choice resolved by a randomised finite-memory
controller updated from observables only, so every DTMC strategy value is also a lower
bound for the POMDP optimum (``pomdp_lower_best``).

Measured on the 2-core machine (high robot, 100 rounds, p=0.5): MDP build 1.4 s, Rmax
0.2 s, multi-objective 2-9 s; POMDP build 2 s, unfolding stopped by the 10^6-belief limit
after 15 s, discretisation (resolution 3, 1.45 M beliefs, ~3 GB RSS) 19 s. Belief
discretisation has no exploration limit in Storm 2.0.0, so each POMDP bound runs in a child
process with a wall-clock timeout.
"""

from __future__ import annotations

__all__ = [
    "GAP_MIXES",
    "GAP_POMDP_ENGINE",
    "POMDP_TIMEOUT",
    "SMALL_HORIZON",
    "derived_gap_columns",
    "mdp_optimum",
    "optimality_gap",
    "pomdp_bound",
    "pomdp_bound_isolated",
    "pomdp_limits",
]

import math
import multiprocessing as mp
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import pandas as pd

from generator.engines.storm import StormEngine
from generator.errors import HrcError
from generator.model.params import Params, load_params
from generator.paths import RESULTS
from generator.props.files import NamedProperty
from generator.studies.beyond.common import (
    ENGINE,
    STRATEGY_COLUMNS,
    STRATEGY_NAMES,
    exact,
    record_index,
    strategy_values,
    study_model,
)

GAP_MIXES: tuple[float, ...] = (0.9, 0.7, 0.5, 0.3, 0.1)
# The gap study's POMDP budgets, on StormEngine's own fields (its defaults suit `hrc check`;
# these were measured to keep each bound under ~60 s at 100 rounds).
GAP_POMDP_ENGINE = StormEngine(pomdp_max_beliefs=1_000_000, pomdp_max_seconds=45, pomdp_resolution=3)
POMDP_TIMEOUT = 180.0  # wall clock per child process (either method), seconds
SMALL_HORIZON = 5  # horizon on which the POMDP unfolding completes (exact optimum)


def pomdp_limits(engine: StormEngine, timeout: float) -> str:
    return (
        f"unfolding <= {engine.pomdp_max_beliefs} beliefs / {engine.pomdp_max_seconds} s; "
        f"discretisation resolution {engine.pomdp_resolution}; child timeout {timeout:g} s"
    )


def mdp_optimum(
    path: Path | str,
    constants: Mapping[str, Any] | None = None,
    *,
    reward: str = "time",
    constraint_reward: str = "c_rate",
    threshold: float = 0.9,
    target: str = "end",
    engine: StormEngine = ENGINE,
) -> dict[str, Any]:
    """Full-information optimum on an MDP: ``unconstrained`` = ``R{reward}max=? [F target]``
    with ``unconstrained_constraint_value`` (``constraint_reward`` under its optimal scheduler),
    ``constraint_max``, and ``constrained`` = the multi-objective optimum subject to
    ``R{constraint_reward}>=threshold`` (None when infeasible; its scheduler may randomise)."""
    thr = exact(threshold)
    texts = {
        "max": f'R{{"{reward}"}}max=? [ F "{target}" ]',
        "multi": (
            f'multi(R{{"{reward}"}}max=? [ F "{target}" ], '
            f'R{{"{constraint_reward}"}}>={thr.numerator}/{thr.denominator} [ F "{target}" ])'
        ),
        "constraint": f'R{{"{constraint_reward}"}}=? [ F "{target}" ]',
        "constraint_max": f'R{{"{constraint_reward}"}}max=? [ F "{target}" ]',
    }
    props = {n: NamedProperty(name=n, text=t, line=i + 1) for i, (n, t) in enumerate(texts.items())}
    consts = dict(constants or {})
    t0 = time.perf_counter()
    sched = engine.check_under_scheduler(
        model=Path(path), constants=consts, optimise=props["max"], evaluate=[props["constraint"]]
    )
    out: dict[str, Any] = {"build_seconds": sched.build_seconds, "states": sched.states, "choices": sched.choices}
    best, acc = sched.result("max"), sched.result("constraint")
    for r in (best, acc):
        if r.error or r.value is None:
            raise HrcError(f"{path}: {r.name}: {r.error}")
    out["unconstrained"], out["unconstrained_lower"], out["unconstrained_upper"] = best.value, best.lower, best.upper
    out["unconstrained_constraint_value"] = acc.value
    out["unconstrained_seconds"] = time.perf_counter() - t0 - sched.build_seconds
    t0 = time.perf_counter()
    run = engine.check(model=Path(path), properties=[props["constraint_max"], props["multi"]], constants=consts)
    cmax, multi = run.result("constraint_max"), run.result("multi")
    for r in (cmax, multi):
        if r.error or r.value is None:
            raise HrcError(f"{path}: {r.name}: {r.error or 'no value'}")
    out["constraint_max"] = cmax.value
    v = float(multi.value)  # Storm: -inf when the constraint cannot be met
    out["constrained"] = None if math.isinf(v) and v < 0 else v
    out["constrained_seconds"] = time.perf_counter() - t0 - run.build_seconds
    out["multi_precision"] = engine.multi_precision
    out["properties"] = texts
    return out


def pomdp_bound(
    path: Path | str,
    constants: Mapping[str, Any] | None,
    prop_text: str,
    method: str,
    *,
    engine: StormEngine = GAP_POMDP_ENGINE,
) -> dict[str, Any]:
    """One belief-based bound (:meth:`StormEngine.pomdp_bound`) as a row dict (error None)."""
    prop = NamedProperty(name="pomdp", text=prop_text, line=1)
    b = engine.pomdp_bound(model=Path(path), constants=dict(constants or {}), prop=prop, method=method)
    return {**{k: getattr(b, k) for k in b.__dataclass_fields__}, "error": None}


def _child(
    send: Any, path: str, constants: dict[str, Any], prop_text: str, method: str, engine: StormEngine
) -> None:  # pragma: no cover - runs in the child process
    try:
        out = pomdp_bound(path, constants, prop_text, method, engine=engine)
    except Exception as exc:  # noqa: BLE001 - reported to the parent
        text = str(exc).strip().splitlines()
        out = {"error": f"{type(exc).__name__}: {text[0] if text else ''}"}
    send.send(out)
    send.close()


def pomdp_bound_isolated(
    path: Path | str,
    constants: Mapping[str, Any] | None,
    prop_text: str,
    method: str,
    *,
    engine: StormEngine = GAP_POMDP_ENGINE,
    timeout: float = POMDP_TIMEOUT,
) -> dict[str, Any]:
    """:func:`pomdp_bound` in a child process, killed after ``timeout`` seconds (belief
    discretisation has no exploration limit). Errors come back in ``"error"``."""
    ctx = mp.get_context("spawn")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(
        target=_child, args=(send, str(path), dict(constants or {}), prop_text, method, engine), daemon=True
    )
    t0 = time.perf_counter()
    proc.start()
    send.close()
    try:
        if recv.poll(timeout):
            result = recv.recv()
        else:
            result = {"error": f"timeout after {timeout:g} s (child killed)"}
    except EOFError:
        proc.join()
        result = {"error": f"child exited with code {proc.exitcode} before answering"}
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        recv.close()
    result.setdefault("method", method)
    result["wall_seconds"] = time.perf_counter() - t0
    return result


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
    * ``obs_constrained_upper`` = min(MDP constrained optimum, POMDP optimum or upper bound): an
      upper bound for any observation-based robot that meets the accuracy requirement;
    * ``istsg_pct_*``: ISTSG efficiency as a percentage of each benchmark.
    """
    out: dict[str, Any] = {}
    cands = [(_num(row.get("pomdp_lower")), "Storm unfolding")]
    cands += [(_num(row.get(f"{s}_eff")), f"{STRATEGY_NAMES[x]} policy") for x, s in STRATEGY_COLUMNS]
    cands = [c for c in cands if c[0] is not None]
    out["pomdp_lower_best"], out["pomdp_lower_best_source"] = max(cands, key=lambda c: c[0])
    done = row.get("pomdp_lower_completed")
    exact_value = _num(row.get("pomdp_lower")) if isinstance(done, (bool, int)) and bool(done) else None
    out["pomdp_optimum"] = exact_value  # the unfolding completed: its value is the POMDP optimum
    pomdp_up = exact_value if exact_value is not None else _num(row.get("pomdp_upper"))
    ups = [v for v in (_num(row.get("mdp_constrained")), pomdp_up) if v is not None]
    out["obs_constrained_upper"] = min(ups) if ups else None
    ist = _num(row.get("istsg_eff"))
    for col in ("pomdp_upper", "pomdp_lower", "mdp_constrained", "mdp_unconstrained"):
        out[f"istsg_pct_{col}"] = _pct(ist, _num(row.get(col)))
    out["istsg_pct_obs_constrained_upper"] = _pct(ist, out["obs_constrained_upper"])
    out["istsg_meets_accuracy"] = bool(ist is not None and float(row["istsg_acc"]) >= threshold)
    return out


def optimality_gap(
    params: Params | None = None,
    *,
    robot: str = "high",
    mixes: Sequence[float] = GAP_MIXES,
    rounds: int | None = None,
    pomdp_engine: StormEngine = GAP_POMDP_ENGINE,
    timeout: float = POMDP_TIMEOUT,
    results_dir: Path = RESULTS,
    use_records: bool = True,
    progress: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """One row per task mix p: the paper's strategies (DTMC at its design mix p), the MDP
    optima and the POMDP bounds. ``rounds=None`` uses the parameter file's horizon and the
    committed models; another value renders all three forms with that horizon (temp dir)."""
    params = params or load_params()
    say = progress or (lambda _msg: None)
    thr = params.accuracy_requirement
    n = rounds or params.rounds
    index = record_index(results_dir) if use_records and n == params.rounds else {}
    version = ENGINE.version()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-") as tmpd:
        tmp = Path(tmpd)
        mdp_path, mdp_sha, mdp_where = study_model(params, robot, "mdp", None, n, tmp)
        pomdp_path, pomdp_sha, pomdp_where = study_model(params, robot, "pomdp", None, n, tmp)
        for p in mixes:
            row: dict[str, Any] = {"robot": robot, "rounds": n, "p": p}
            dtmc_path, dtmc_sha, dtmc_where = study_model(params, robot, "dtmc", p, n, tmp)
            sources = []
            for x, short in STRATEGY_COLUMNS:
                v = strategy_values(dtmc_path, dtmc_sha, x, p, index)
                row[f"{short}_eff"], row[f"{short}_acc"] = v["efficiency"], v["accuracy"]
                sources.append(f"x={x}: {v['source']}")
            say(f"N={n} p={p:g}: strategies {row['nt_eff']:.2f} / {row['sr_eff']:.2f} / {row['istsg_eff']:.2f}")
            m = mdp_optimum(mdp_path, {"p": p}, threshold=thr)
            row.update(
                {
                    "mdp_unconstrained": m["unconstrained"],
                    "mdp_unconstrained_acc": m["unconstrained_constraint_value"],
                    "mdp_constrained": m["constrained"],
                    "mdp_max_acc": m["constraint_max"],
                    "mdp_build_s": m["build_seconds"],
                    "mdp_unconstrained_s": m["unconstrained_seconds"],
                    "mdp_multi_s": m["constrained_seconds"],
                }
            )
            say(
                f"N={n} p={p:g}: MDP max {m['unconstrained']:.2f} (acc {m['unconstrained_constraint_value']:.4f}), "
                f"constrained {m['constrained']}, {m['build_seconds'] + m['unconstrained_seconds'] + m['constrained_seconds']:.1f} s"
            )
            prop = 'R{"time"}max=? [ F "end" ]'
            lo = pomdp_bound_isolated(pomdp_path, {"p": p}, prop, "unfolding", engine=pomdp_engine, timeout=timeout)
            up = pomdp_bound_isolated(
                pomdp_path, {"p": p}, prop, "discretization", engine=pomdp_engine, timeout=timeout
            )
            for tag, r in (("lower", lo), ("upper", up)):
                row[f"pomdp_{tag}"] = r.get("value")
                row[f"pomdp_{tag}_completed"] = r.get("completed")
                row[f"pomdp_{tag}_beliefs"] = r.get("explored_beliefs")
                row[f"pomdp_{tag}_s"] = r.get("wall_seconds")
                row[f"pomdp_{tag}_error"] = r.get("error")
            say(
                f"N={n} p={p:g}: POMDP [{lo.get('value')}, {up.get('value')}] "
                f"(unfolding completed={lo.get('completed')} {lo.get('wall_seconds', 0):.1f} s, "
                f"discretisation {up.get('wall_seconds', 0):.1f} s) {lo.get('error') or ''}{up.get('error') or ''}"
            )
            row.update(derived_gap_columns(row, thr))
            row.update(
                {
                    "dtmc_model": dtmc_where,
                    "dtmc_sha256": dtmc_sha,
                    "mdp_model": mdp_where,
                    "mdp_sha256": mdp_sha,
                    "pomdp_model": pomdp_where,
                    "pomdp_sha256": pomdp_sha,
                    "engine": version,
                    "strategy_source": "; ".join(sources),
                    "bound_types": (
                        "strategies: sound VI (DTMC); mdp_unconstrained: sound VI; "
                        f"mdp_constrained: multi-objective PCAA, abs. precision {ENGINE.multi_precision:g}; "
                        "pomdp_lower: belief unfolding = lower bound for max (exact iff completed); "
                        "pomdp_upper: belief discretisation = upper bound for max; both unconstrained"
                    ),
                    "pomdp_limits": pomdp_limits(pomdp_engine, timeout),
                    "accuracy_requirement": thr,
                }
            )
            rows.append(row)
    return pd.DataFrame(rows)
