"""Exact expected metrics of the finite model, by forward propagation (a second method).

The finite DTMC of a point (rendered by render/prism.py, checked by Storm) is a chain on
(task, trust, estimate, fatigue state) with one round per step. This module propagates
its distribution round by round in floating point and accumulates the expected rewards,
so it computes the same numbers as the model checker without building a PRISM model
(tests/model/test_evaluate.py checks it against Storm). It is what the approximation
study uses for the representation that the committed models do not carry, and it makes
the convergence table cheap.

Metrics, as the properties define them: efficiency = sum of R_time, accuracy = correct
rounds / N, trust_mean = mean over rounds of the trust after the round's update,
fatigue_mean = mean over rounds of the fatigue value (in levels) during the round,
trust_end / fatigue_end = expectations after the last round; checks, rexec, errors =
expected numbers of checks, re-executions and unchecked failures.
"""

from __future__ import annotations

__all__ = ["Evaluation", "METRICS", "evaluate"]

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from threadpoolctl import threadpool_limits

from generator.model.fatigue import FatigueChain
from generator.model.game import PLAYED, GameTables, human_works, scenario_kind
from generator.model.params import TASKS
from generator.model.strategies import StrategyTable
from generator.model.trust import LEVELS
from generator.model.vocabulary import METRICS

_COUNTS = {
    "check_success": "checks",
    "check_failure": "checks",
    "quit": "rexec",
    "unchecked_failure": "errors",
}  # the model's rewards "checks", "rexec", "errors"


@dataclass(frozen=True)
class Evaluation:
    task_mix: float
    fatigue_model: str
    fatigue_states: int
    values: dict[str, float]
    trust_end_distribution: tuple[float, ...]
    fatigue_end_distribution: tuple[float, ...]  # P(level = n) after the last round


def evaluate(
    tables: GameTables,
    table: StrategyTable,
    *,
    task_mix: float,
    chain: FatigueChain | None = None,
    rounds: int | None = None,
) -> Evaluation:
    # One BLAS thread: the contractions are thin (7..25 x up to ~10^4), so OpenBLAS's
    # threads only contend, with each other and with the sweep's other jobs (measured on the
    # 2-core machine with spells, r = 2: 13.2 s with its default threads, 3.4 s with one).
    with threadpool_limits(limits=1, user_api="blas"):
        return _evaluate(tables, table, task_mix=task_mix, chain=chain, rounds=rounds)


def _evaluate(
    tables: GameTables, table: StrategyTable, *, task_mix: float, chain: FatigueChain | None, rounds: int | None
) -> Evaluation:
    p = tables.params
    n_rounds = rounds or p.rounds
    ch = chain or tables.fatigue_chain
    f = p.fatigue
    unit = f.F_max / f.levels
    val = np.array([float(v) for v in ch.value]) / unit  # in levels
    lvl = np.array(ch.level)
    mats = {m: sparse.csr_matrix(ch.dense(m)).T.tocsr() for m in ("work", "rest")}  # (s', s)
    strat = table.as_float()[:, :, lvl]  # (task, est, s)
    q = np.array([tables.check_true[t] for t in TASKS], dtype=float)  # (task, h)
    mix = np.array([task_mix, 1.0 - task_mix])
    b0 = np.array(tables.b0, dtype=float)
    D = np.zeros((2, 7, tables.n_est, ch.n))
    D[:, :, tables.initial_estimate, ch.initial] = mix[:, None] * b0[None, :]
    tot = dict.fromkeys(METRICS, 0.0)
    ne = tables.n_est
    # the trust and estimate updates of a (task, scenario kind) as one (h e) x (h' e') matrix:
    # W'[h', e', s] = sum_{h, e} T[h, h'] E[e, e'] W[h, e, s] is kron(T, E).T @ W[(h e), s]
    kron = {
        (task, kind): np.kron(tables.trust_np[f"{task}_{kind}"], tables.estimator_np[(task, kind)]).T.copy()
        for task in TASKS
        for kind in {scenario_kind(ws) for ws in PLAYED}
    }
    for _ in range(n_rounds):
        acc = {"work": np.zeros((7 * ne, ch.n)), "rest": np.zeros((7 * ne, ch.n))}
        for ti, task in enumerate(TASKS):
            pe = strat[ti][None, :, :]  # (1, e, s)
            qq = q[ti][:, None, None]  # (h, 1, 1)
            probs = tables.ws_probabilities(task, pe, qq)
            r0 = p.time_rewards[task]
            grouped: dict[tuple[str, str], np.ndarray] = {}  # (kind, work or rest) -> mass
            for ws in PLAYED:
                W = D[ti] * probs[ws]
                fs = W.sum((0, 1))  # mass per fatigue state
                mass = float(fs.sum())
                if mass == 0.0:
                    continue
                base = {
                    "check_success": r0.exec_check,
                    "check_failure": r0.exec_check,
                    "unchecked_success": r0.exec_quit,
                    "unchecked_failure": r0.exec_quit,
                    "quit": r0.quit_rexec,
                }[ws]
                at_val = float(fs @ val)
                if human_works(ws):
                    tot["efficiency"] += base * (mass - f.lam * unit * at_val)
                else:
                    tot["efficiency"] += base * mass
                tot["accuracy"] += tables.accuracy_reward(ws) * mass / n_rounds
                tot["fatigue_mean"] += at_val / n_rounds
                if ws in _COUNTS:
                    tot[_COUNTS[ws]] += mass
                key = (scenario_kind(ws), "work" if human_works(ws) else "rest")
                grouped[key] = grouped[key] + W if key in grouped else W
            for (kind, m), W in grouped.items():
                acc[m] += kron[(task, kind)] @ W.reshape(7 * ne, ch.n)
        new = sum((mats[m] @ acc[m].T).T for m in acc).reshape(7, ne, ch.n)
        D = mix[:, None, None, None] * new[None]
        tot["trust_mean"] += float(new.sum((1, 2)) @ LEVELS) / n_rounds
    last = D.sum(axis=0)
    tot["trust_end"] = float(last.sum((1, 2)) @ LEVELS)
    fs = last.sum((0, 1))
    tot["fatigue_end"] = float(fs @ val)
    fdist = np.bincount(lvl, weights=fs, minlength=f.levels + 1)
    return Evaluation(
        task_mix,
        ch.model,
        ch.n,
        {k: float(v) for k, v in tot.items()},
        tuple(float(v) for v in last.sum((1, 2))),
        tuple(float(v) for v in fdist),
    )
