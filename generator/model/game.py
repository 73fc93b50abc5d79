"""The finite game, assembled once from the parameters for one robot.

This is the single source of every table: the PRISM templates, the strategy solvers
and the simulator all read these exact (Fraction) tables, so the model checker and the
Python code see the same numbers.

A round (paper Fig. 5): the task is known; the robot executes with probability
P(exec | task, estimate, fatigue); after an execution the human checks with
P(check | task, trust) and the outcome is a success with P_succ(task); after a quit the
human re-executes. The joint work state and outcome of the round is one of WORK_STATES.
Then the hidden trust, the robot's estimate and the fatigue are updated and the next
task is drawn (P(nrm) = p).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import numpy as np

from generator.model import fatigue as fat
from generator.model.belief import estimate_grid, estimator_table, nearest_index
from generator.model.human import check_probability, check_table
from generator.model.params import TASKS, TRUST_LEVELS, Params, Robot
from generator.model.quantise import quantise_prob
from generator.model.trust import LEVELS, all_matrices

from generator.model.vocabulary import WORK_STATES  # noqa: E402  (index = PRISM's `ws`)

WS_CODE = {w: i for i, w in enumerate(WORK_STATES)}
PLAYED = WORK_STATES[1:]


def scenario_kind(ws: str) -> str:
    """The trust/estimator scenario of a work state (unchecked outcomes look alike)."""
    return "unchecked" if ws.startswith("unchecked") else ws


def human_works(ws: str) -> bool:
    """Checking and re-executing are work; an unchecked round is rest."""
    return ws in ("check_success", "check_failure", "quit")


def robot_executes(ws: str) -> bool:
    return ws != "quit"


def exact(x: float) -> Fraction:
    """A parameter value as the exact decimal it was written as."""
    return Fraction(repr(float(x)))


@dataclass(frozen=True)
class GameTables:
    params: Params
    robot: Robot

    @cached_property
    def grid(self) -> np.ndarray:
        return estimate_grid(self.params)

    @cached_property
    def n_est(self) -> int:
        return len(self.grid)

    @cached_property
    def n_fat(self) -> int:
        return self.params.fatigue.levels + 1

    @cached_property
    def p_success(self) -> dict[str, Fraction]:
        return {t: exact(self.robot.p_success[t]) for t in TASKS}

    @cached_property
    def check_true(self) -> dict[str, tuple[Fraction, ...]]:
        """P(check | task, exec, h) for the true trust h = 1..7 (exact)."""
        return check_table(self.params)

    @cached_property
    def check_pred(self) -> dict[str, tuple[Fraction, ...]]:
        """The robot's prediction S(f(task, h_pre)) * P0 at each estimate (exact)."""
        den = self.params.numerics.probability_denominator
        return {
            t: tuple(quantise_prob(float(check_probability(self.params, t, m)), den) for m in self.grid) for t in TASKS
        }

    @cached_property
    def trust(self) -> dict[str, tuple[tuple[Fraction, ...], ...]]:
        return all_matrices(self.params)

    @cached_property
    def trust_np(self) -> dict[str, np.ndarray]:
        return {k: np.array(v, dtype=float) for k, v in self.trust.items()}

    @cached_property
    def estimator(self) -> dict[tuple[str, str], tuple[dict[int, Fraction], ...]]:
        ct = {t: np.array(v, dtype=float) for t, v in self.check_true.items()}
        return estimator_table(self.params, ct, self.trust_np)

    @cached_property
    def estimator_np(self) -> dict[tuple[str, str], np.ndarray]:
        return {key: _dense(rows, self.n_est) for key, rows in self.estimator.items()}

    @cached_property
    def fatigue(self) -> dict[str, tuple[dict[int, Fraction], ...]]:
        return fat.level_tables(self.params)

    @cached_property
    def fatigue_np(self) -> dict[str, np.ndarray]:
        """The level chain as dense matrices (the ISTSG look-ahead's fatigue predictor)."""
        return {mode: _dense(rows, self.n_fat) for mode, rows in self.fatigue.items()}

    @cached_property
    def fatigue_chain(self) -> fat.FatigueChain:
        """The fatigue representation of the models (fatigue.model: levels or spells)."""
        return fat.fatigue_chain(self.params)

    @cached_property
    def b0(self) -> tuple[Fraction, ...]:
        return tuple(exact(v) for v in self.params.trust.initial_belief)

    @cached_property
    def initial_estimate(self) -> int:
        """Grid index nearest to the mean of the initial belief (deterministic start)."""
        mean = float(np.array(self.b0, dtype=float) @ LEVELS)
        return nearest_index(mean, self.grid)

    def time_reward(self, task: str, ws: str, level: int) -> float:
        """R_time = R_t0 + R_tf with R_tf = -R_t0 * lambda * F when the human works."""
        r0 = self.params.time_rewards[task]
        base = {
            "check_success": r0.exec_check,
            "check_failure": r0.exec_check,
            "unchecked_success": r0.exec_quit,
            "unchecked_failure": r0.exec_quit,
            "quit": r0.quit_rexec,
        }[ws]
        if human_works(ws):
            return base * (1.0 - self.params.fatigue.lam * fat.level_value(self.params.fatigue, level))
        return base

    def accuracy_reward(self, ws: str) -> float:
        a = self.params.accuracy_rewards
        return {
            "check_success": a.exec_check,
            "check_failure": a.exec_check,
            "unchecked_success": a.exec_quit_success,
            "unchecked_failure": a.exec_quit_failure,
            "quit": a.quit_rexec,
        }[ws]

    def ws_probabilities(self, task: str, x: np.ndarray | float, q: np.ndarray | float) -> dict[str, np.ndarray]:
        """P(work state) given P(exec)=x and P(check)=q (arrays broadcast)."""
        ps = float(self.p_success[task])
        x = np.asarray(x, dtype=float)
        q = np.asarray(q, dtype=float)
        return {
            "check_success": x * q * ps,
            "check_failure": x * q * (1 - ps),
            "unchecked_success": x * (1 - q) * ps,
            "unchecked_failure": x * (1 - q) * (1 - ps),
            "quit": 1 - x,
        }


def _dense(rows: tuple[dict[int, Fraction], ...], n: int) -> np.ndarray:
    """Sparse rows {column: probability} as an n x n float matrix."""
    m = np.zeros((n, n))
    for i, row in enumerate(rows):
        for j, pr in row.items():
            m[i, j] = float(pr)
    return m


def build_tables(params: Params, robot: str) -> GameTables:
    return GameTables(params, params.robot(robot))


__all__ = [
    "GameTables",
    "build_tables",
    "WORK_STATES",
    "WS_CODE",
    "PLAYED",
    "scenario_kind",
    "human_works",
    "robot_executes",
    "TRUST_LEVELS",
]
