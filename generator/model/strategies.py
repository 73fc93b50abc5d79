"""The three robot strategy models (paper Sec. 5.2), each a table
P(exec | task, trust estimate, fatigue level) with values on the strategy grid.

* no-trust: execute normal tasks, quit complex ones, whatever the trust.
* single-round Stackelberg: the grid point x maximising the expected immediate
  efficiency, the human's response predicted from the estimate (the robot leads, the
  human follows with P(check) = S(f(task, h_pre)) P0), subject to the expected
  accuracy of the round >= E_P.
* multi-round ISTSG: the same with a Bellman look-ahead of depth n. A finite-horizon
  dynamic programme over (task, estimate, fatigue): stage d's policy maximises
      R(x) + lambda_R * E[V_{d-1}(next)]
  subject to the discounted average accuracy over the look-ahead
      (g(x) + lambda_P * E[G_{d-1}(next)]) / (1 + lambda_P + ... + lambda_P^d) >= E_P,
  where V_{d-1}, G_{d-1} are the reward and accuracy sums of the stage-(d-1) policy and
  the next state follows the estimator and fatigue tables, the next task ~ (p, 1-p).
  Depth 0 is exactly the single-round strategy. Every grid point is evaluated at every
  state (exhaustive, vectorised), but the future is a DP, not an enumeration of paths.

Ties in the objective (within tolerances.STRATEGY_TIE) go to the smaller execution probability; a state
where no grid point meets the requirement takes the most accurate point (this never
happens for the single-round model, where x = 0 has accuracy 1).
"""

from __future__ import annotations

__all__ = [
    "MODELS",
    "MODEL_CODE",
    "StrategyTable",
    "istsg",
    "multi_round",
    "no_trust",
    "single_round",
    "single_round_point",
    "strategy",
]

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from generator.tolerances import STRATEGY_FEASIBLE, STRATEGY_TIE
from generator.errors import ParameterError
from generator.model.game import PLAYED, GameTables, human_works, scenario_kind
from generator.model.human import check_probability
from generator.model.params import TASKS
from generator.model.vocabulary import STRATEGIES, STRATEGY_CODE

MODELS = STRATEGIES  # the strategy models (re-exported; x = index)
MODEL_CODE = STRATEGY_CODE  # the paper's `const int x`
_TIE = STRATEGY_TIE
_FEAS = STRATEGY_FEASIBLE


@dataclass(frozen=True)
class StrategyTable:
    """P(exec) as integers k over `denominator` (the grid), indexed [task][est][fat]."""

    model: str
    robot: str
    task_mix: float | None  # design P(nrm) (multi-round only)
    denominator: int
    numerators: np.ndarray  # shape (2, n_est, n_fat), int
    grid: np.ndarray  # estimate values
    value: np.ndarray | None = None  # stage objective at the chosen x (multi/single)
    accuracy: np.ndarray | None = None  # constraint LHS (averaged accuracy) at chosen x

    def p_exec(self, task: str, est: int, fat: int) -> Fraction:
        return Fraction(int(self.numerators[TASKS.index(task), est, fat]), self.denominator)

    def as_float(self) -> np.ndarray:
        return self.numerators / self.denominator

    def to_json(self) -> dict[str, Any]:
        rows = []
        for ti, task in enumerate(TASKS):
            for e, m in enumerate(self.grid):
                for f in range(self.numerators.shape[2]):
                    pe = float(Fraction(int(self.numerators[ti, e, f]), self.denominator))
                    rows.append(
                        {
                            "task": task,
                            "trust_estimate": float(m),
                            "fatigue_level": f,
                            "p_exec": pe,
                            "p_quit": round(1.0 - pe, 12),
                        }
                    )
        return {
            "model": self.model,
            "robot": self.robot,
            "design_task_mix": self.task_mix,
            "grid_denominator": self.denominator,
            "entries": rows,
        }


def _grid(tables: GameTables) -> tuple[int, np.ndarray]:
    k = round(1.0 / tables.params.strategy.grid_step)
    return k, np.arange(k + 1) / k


def no_trust(tables: GameTables) -> StrategyTable:
    k, _ = _grid(tables)
    num = np.zeros((2, tables.n_est, tables.n_fat), dtype=np.int64)
    num[TASKS.index("nrm")] = k
    return StrategyTable("no-trust", tables.robot.name, None, k, num, tables.grid)


def _stage_terms(tables: GameTables) -> tuple[np.ndarray, np.ndarray]:
    """Immediate reward and accuracy per (work state, task, est, fat)."""
    nw = len(PLAYED)
    R = np.zeros((nw, 2, tables.n_est, tables.n_fat))
    A = np.zeros_like(R)
    for wi, ws in enumerate(PLAYED):
        for ti, task in enumerate(TASKS):
            for f in range(tables.n_fat):
                R[wi, ti, :, f] = tables.time_reward(task, ws, f)
            A[wi, ti] = tables.accuracy_reward(ws)
    return R, A


def _ws_prob(tables: GameTables, xs: np.ndarray) -> np.ndarray:
    """P(work state | x) per (ws, task, est, x) using the robot's predicted P(check)."""
    out = np.zeros((len(PLAYED), 2, tables.n_est, len(xs)))
    for ti, task in enumerate(TASKS):
        q = np.array(tables.check_pred[task], dtype=float)[:, None]
        probs = tables.ws_probabilities(task, xs[None, :], q)
        for wi, ws in enumerate(PLAYED):
            out[wi, ti] = np.broadcast_to(probs[ws], (tables.n_est, len(xs)))
    return out


def _continuation(tables: GameTables, V: np.ndarray, mix: np.ndarray) -> np.ndarray:
    """E[V(next) | ws, task, est, fat] per (ws, task, est, fat)."""
    vmix = np.tensordot(mix, V, axes=(0, 0))  # (est', fat')
    out = np.zeros((len(PLAYED), 2, tables.n_est, tables.n_fat))
    for wi, ws in enumerate(PLAYED):
        fm = tables.fatigue_np["work" if human_works(ws) else "rest"]
        for ti, task in enumerate(TASKS):
            em = tables.estimator_np[(task, scenario_kind(ws))]
            out[wi, ti] = em @ vmix @ fm.T
    return out


def _solve_stage(Qx: np.ndarray, Ax: np.ndarray, bound: float) -> tuple[np.ndarray, ...]:
    """Pick x per state: Qx, Ax are (task, est, fat, x). Returns index, Q and A chosen."""
    feasible = Ax >= bound - _FEAS
    anyf = feasible.any(axis=-1, keepdims=True)
    masked = np.where(feasible, Qx, -np.inf)
    best = masked.max(axis=-1, keepdims=True)
    # smallest x within _TIE of the best feasible value
    cand = feasible & (Qx >= best - _TIE)
    idx_feas = np.argmax(cand, axis=-1)
    amax = Ax.max(axis=-1, keepdims=True)
    idx_acc = np.argmax(Ax >= amax - _TIE, axis=-1)
    idx = np.where(anyf[..., 0], idx_feas, idx_acc)
    take = idx[..., None]
    return idx, np.take_along_axis(Qx, take, -1)[..., 0], np.take_along_axis(Ax, take, -1)[..., 0]


def istsg(
    tables: GameTables, *, depth: int | None = None, task_mix: float | None = None, model: str = "multi-round"
) -> StrategyTable:
    """ISTSG by dynamic programming; depth 0 is the single-round Stackelberg strategy."""
    st = tables.params.strategy
    n = st.depth if depth is None else depth
    if n < 0:
        raise ParameterError(f"strategy.depth: expected an integer >= 0, got {n}")
    if n > 0 and task_mix is None:
        raise ParameterError("multi-round strategy needs the design task mix P(nrm) (task_mix)")
    if task_mix is not None and not 0.0 <= task_mix <= 1.0:
        raise ParameterError(f"task mix P(nrm): expected a probability in [0, 1], got {task_mix}")
    k, xs = _grid(tables)
    mix = np.array([task_mix, 1 - task_mix]) if task_mix is not None else np.array([0.5, 0.5])
    R, A = _stage_terms(tables)  # (ws, task, est, fat)
    P = _ws_prob(tables, xs)  # (ws, task, est, x)
    e_p = tables.params.accuracy_requirement
    V = np.zeros((2, tables.n_est, tables.n_fat))
    G = np.zeros_like(V)
    weight = 0.0
    idx = None
    for d in range(n + 1):
        weight = weight * st.lambda_P + 1.0 if d else 1.0
        if d == 0:
            cv = np.zeros((len(PLAYED), 2, tables.n_est, tables.n_fat))
            cg = np.zeros_like(cv)
        else:
            cv = _continuation(tables, V, mix)
            cg = _continuation(tables, G, mix)
        # (ws, task, est, fat, 1) * (ws, task, est, 1, x) summed over ws
        Qx = np.einsum("wtef,wtex->tefx", R + st.lambda_R * cv, P)
        Ax = np.einsum("wtef,wtex->tefx", A + st.lambda_P * cg, P)
        idx, V, G = _solve_stage(Qx, Ax, e_p * weight)
    assert idx is not None
    name = model if n > 0 else "single-round"
    return StrategyTable(
        name,
        tables.robot.name,
        task_mix if n > 0 else None,
        k,
        idx.astype(np.int64),
        tables.grid,
        value=V,
        accuracy=G / weight,
    )


def single_round(tables: GameTables) -> StrategyTable:
    return istsg(tables, depth=0)


def multi_round(tables: GameTables, task_mix: float) -> StrategyTable:
    return istsg(tables, task_mix=task_mix)


def strategy(tables: GameTables, model: str, task_mix: float | None = None) -> StrategyTable:
    if model == "no-trust":
        return no_trust(tables)
    if model == "single-round":
        return single_round(tables)
    if model == "multi-round":
        if task_mix is None:
            raise ParameterError("multi-round strategy needs --task-mix (design P(nrm))")
        return multi_round(tables, task_mix)
    raise ParameterError(f"unknown strategy model '{model}'; expected one of {list(MODELS)}")


def single_round_point(tables: GameTables, task: str, h_pre: float, level: int) -> tuple[float, float]:
    """Single-round optimum at an arbitrary estimate h_pre: (p_exec, predicted P(check))."""
    k, xs = _grid(tables)
    q = float(check_probability(tables.params, task, h_pre))
    probs = tables.ws_probabilities(task, xs, q)
    Q = sum(probs[w] * tables.time_reward(task, w, level) for w in PLAYED)
    Acc = sum(probs[w] * tables.accuracy_reward(w) for w in PLAYED)
    idx, _, _ = _solve_stage(Q[None, :], Acc[None, :], tables.params.accuracy_requirement)
    return float(xs[int(idx[0])]), q
