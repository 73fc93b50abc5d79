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
from scipy.sparse import csgraph
from threadpoolctl import threadpool_limits

from generator.model.fatigue import FatigueChain
from generator.model.game import GameTables, human_works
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
    order, mats = _fatigue_steps(ch)
    first = order.first  # the first round that reaches each state, in state order

    def reach(r: int) -> int:  # the states the distribution after r rounds lives on
        return int(np.searchsorted(first, r, side="right"))

    val = (np.array([float(v) for v in ch.value]) / unit)[order.states]  # in levels
    lvl = np.array(ch.level)[order.states]
    ne, n = tables.n_est, len(order.states)
    # the round's work and rest parts before the fatigue step, on all states: the states a
    # round does not reach keep their zeros, so the step reads the full matrices
    z_work, z_rest = np.zeros((7, ne, n)), np.zeros((7, ne, n))
    strat = table.as_float()[:, :, lvl]  # (task, est, s): P(exec)
    q = np.array([tables.check_true[t] for t in TASKS], dtype=float)  # (task, h): P(check)
    mix = np.array([task_mix, 1.0 - task_mix])
    b0 = np.array(tables.b0, dtype=float)
    # The distribution after a round, before the next task is drawn: X[h, e, s]; the
    # chain's state in a round of task t has probability mix[t] * X (the task is drawn
    # independently of the rest).
    X = np.zeros((7, ne, reach(0)))
    X[:, tables.initial_estimate, 0] = b0  # the initial state is the first
    tot = dict.fromkeys(METRICS, 0.0)
    # The round's probability of (task, work state) factors as mix[t] * a(h) * b(e, s):
    # a = P(check | t, h) or its complement (times P_succ or not), b = P(exec) or
    # P(quit); the trust update T and the estimator update E of a (task, scenario kind)
    # act on h and e alone. So a round is, per (task, kind) group g of the same fatigue
    # move (work or rest), Z[h', e', s] = sum_e E_g[e, e'] b_g[e, s] sum_h a_g[h]
    # T_g[h, h'] X[h, e, s]: one product over h for all groups, the factor b, one product
    # over (g, e) per fatigue move, then the fatigue step (all terms are non-negative, so
    # the order of the sums moves the values by rounding only).
    groups: list[tuple[int, str, str]] = []  # (task index, kind, fatigue move)
    for move in ("work", "rest"):
        for ti in range(len(TASKS)):
            for kind in ("check_success", "check_failure", "quit", "unchecked"):
                if (kind != "unchecked") == (move == "work"):
                    groups.append((ti, kind, move))
    lhs = np.zeros((7, len(groups), 7))  # [h', g, h] = mix * a_g[h] * T_g[h, h']
    bfac = np.empty((len(groups), ne, n))  # b_g[e, s]
    est: dict[str, list[np.ndarray]] = {"work": [], "rest": []}  # E_g per move, in group order
    for gi, (ti, kind, move) in enumerate(groups):
        task = TASKS[ti]
        ps = float(tables.p_success[task])
        a = {
            "check_success": q[ti] * ps,
            "check_failure": q[ti] * (1 - ps),
            "unchecked": 1 - q[ti],  # unchecked success and failure: one scenario
            "quit": np.ones(7),
        }[kind]
        lhs[:, gi, :] = (mix[ti] * a[:, None] * tables.trust_np[f"{task}_{kind}"]).T
        bfac[gi] = 1 - strat[ti] if kind == "quit" else strat[ti]
        est[move].append(tables.estimator_np[(task, kind)])
    lhs = lhs.reshape(7 * len(groups), 7)
    n_work = len(est["work"])
    e_work = np.vstack(est["work"]).T.copy()  # (e', (g e))
    e_rest = np.vstack(est["rest"]).T.copy()
    # the expected rewards read the masses of every work state per fatigue state:
    # sum_{h, e} a(h) b(e, s) X[h, e, s] for a in (q, 1 - q, 1) and b in (x, 1 - x)
    weights = np.vstack([np.vstack([q[ti], 1 - q[ti], np.ones(7)]) for ti in range(len(TASKS))])
    bmass = np.stack([b for ti in range(len(TASKS)) for b in (strat[ti], strat[ti], 1 - strat[ti])])
    rewards = []  # per task: (work state, row of its mass, factor on it, base time reward)
    for ti, task in enumerate(TASKS):
        ps = float(tables.p_success[task])
        r0 = p.time_rewards[task]
        rewards.append(
            (
                ("check_success", 0, ps, r0.exec_check),
                ("check_failure", 0, 1 - ps, r0.exec_check),
                ("unchecked_success", 1, ps, r0.exec_quit),
                ("unchecked_failure", 1, 1 - ps, r0.exec_quit),
                ("quit", 2, 1.0, r0.quit_rexec),
            )
        )
    for r in range(n_rounds):
        k, k_next = reach(r), reach(r + 1)  # the states X lives on, and after this round
        flat = X.reshape(7, ne * k)
        fs = ((weights @ flat).reshape(-1, ne, k) * bmass[:, :, :k]).sum(axis=1)  # (task x 3, s)
        masses = fs.sum(axis=1)
        at_vals = fs @ val[:k]
        for ti, rows in enumerate(rewards):
            for ws, row, factor, base in rows:
                scale = mix[ti] * factor
                mass = float(scale * masses[3 * ti + row])
                at_val = float(scale * at_vals[3 * ti + row])
                if human_works(ws):
                    tot["efficiency"] += base * (mass - f.lam * unit * at_val)
                else:
                    tot["efficiency"] += base * mass
                tot["accuracy"] += tables.accuracy_reward(ws) * mass / n_rounds
                tot["fatigue_mean"] += at_val / n_rounds
                if ws in _COUNTS:
                    tot[_COUNTS[ws]] += mass
        R = (lhs @ flat).reshape(7, len(groups), ne, k)
        R *= bfac[None, :, :, :k]
        R = R.reshape(7, len(groups) * ne, k)
        np.matmul(e_work, R[:, : n_work * ne], out=z_work[:, :, :k])  # (h', e', s)
        np.matmul(e_rest, R[:, n_work * ne :], out=z_rest[:, :, :k])
        step = mats["work"] @ z_work.reshape(7 * ne, n).T + mats["rest"] @ z_rest.reshape(7 * ne, n).T
        X = step[:k_next].T.reshape(7, ne, k_next)
        tot["trust_mean"] += float(X.reshape(7, -1).sum(axis=1) @ LEVELS) / n_rounds
    D = mix[:, None, None, None] * X[None]
    last = D.sum(axis=0)
    tot["trust_end"] = float(last.sum((1, 2)) @ LEVELS)
    fs = last.sum((0, 1))  # on the states reached by the last round
    tot["fatigue_end"] = float(fs @ val[: len(fs)])
    fdist = np.bincount(lvl[: len(fs)], weights=fs, minlength=f.levels + 1)
    return Evaluation(
        task_mix,
        ch.model,
        ch.n,
        {k: float(v) for k, v in tot.items()},
        tuple(float(v) for v in last.sum((1, 2))),
        tuple(float(v) for v in fdist),
    )


@dataclass(frozen=True)
class _Reach:
    states: np.ndarray  # the chain's reachable states, by the first round that reaches them
    first: np.ndarray  # that round, per state in this order (ascending)


def _fatigue_steps(ch: FatigueChain) -> tuple[_Reach, dict[str, sparse.csr_matrix]]:
    """The fatigue states in the order of the first round that can reach them (by the
    chain's structure, from its initial state; unreachable ones left out), and the work and
    rest steps on them as (s', s) matrices (the step is mats[m] @ Z.T for Z: (h e) x s).
    The distribution after r rounds lives on the states reached by round r, a prefix of
    this order, so a round computes on that prefix alone (the rest holds exact zeros)."""
    entries = {
        m: [(i, j, float(pr)) for i, row in enumerate(rows) for j, pr in row.items()]
        for m, rows in (("work", ch.work), ("rest", ch.rest))
    }
    both = entries["work"] + entries["rest"]
    graph = sparse.csr_matrix(
        (np.ones(len(both)), ([i for i, _, _ in both], [j for _, j, _ in both])), shape=(ch.n, ch.n)
    )
    dist = csgraph.shortest_path(graph, indices=ch.initial, unweighted=True)
    states = np.argsort(dist, kind="stable")[: int(np.isfinite(dist).sum())]
    pos = np.full(ch.n, -1)
    pos[states] = np.arange(len(states))
    mats = {}
    for m, es in entries.items():
        es = [(i, j, v) for i, j, v in es if pos[i] >= 0]  # a reachable state reaches only those
        mats[m] = sparse.csr_matrix(
            ([v for _, _, v in es], ([pos[j] for _, j, _ in es], [pos[i] for i, _, _ in es])),
            shape=(len(states), len(states)),
        )
    return _Reach(states, dist[states]), mats
