"""Seeded Monte Carlo simulation of the full game, independent of PRISM and Storm.

Two switches say how close to the paper's continuous model a run is:

* belief = "finite": the robot carries the finite estimate of the PRISM models (same
  table); belief = "exact": the robot runs the exact Bayes filter (belief.py) and looks
  up its strategy at the grid estimate nearest to the posterior mean h_pre; belief =
  "exact-split" (a diagnostic): the exact filter, but the strategy is looked up at one of
  the two grid points around h_pre drawn with mean-preserving weights (those of the
  finite estimator's projection, belief.project, before it quantises them to
  1/rounding_denominator), so the difference to "exact" is what the randomised rounding
  of the read alone costs, whatever the belief's shape.
  belief = "simplex" (a diagnostic, model/simplex.py): the exact Bayes step, then the
  belief is split between the vertices of its cell of the simplex grid 1/D
  (simplex_denominator D) with its barycentric weights, and the strategy is looked up at
  the grid estimate nearest to the mean of that grid belief: the whole belief kept, only
  quantised, so its difference to "exact" is what a finite belief of that size costs.
* fatigue = "levels" or "spells": that finite fatigue representation of the PRISM models
  (fatigue.py; the chain's states, values and levels); fatigue = "continuous": the
  paper's curves with the anchor t0 at every work/rest switch, the efficiency penalty
  using the continuous value. The robot reads the level nearest to the fatigue value
  (fatigue.level_of) and looks its strategy up there, in every mode.

("finite", "levels"/"spells") simulates exactly the DTMC of that representation, so its
confidence intervals must cover the model checker's values; ("exact", "continuous") is
the paper's game, and the difference between the two is the approximation error of the
finite model.
Estimates carry normal-approximation confidence intervals (default 95 %).
"""

from __future__ import annotations

__all__ = [
    "BELIEF_MODES",
    "Estimate",
    "FATIGUE_MODES",
    "METRICS",
    "PathSamples",
    "SimulationResult",
    "simulate",
    "simulate_paths",
]

from dataclasses import dataclass, field
from numbers import Integral
from statistics import NormalDist

import numpy as np

from generator.model import fatigue as fat
from generator.model import simplex as sx
from generator.model.belief import likelihood, posterior
from generator.errors import ParameterError
from generator.model.game import PLAYED, GameTables, human_works, scenario_kind
from generator.model.params import TASKS
from generator.model.strategies import StrategyTable
from generator.model.trust import LEVELS
from generator.model.vocabulary import METRICS

BELIEF_MODES = ("finite", "exact", "exact-split", "simplex")
FATIGUE_MODES = ("levels", "spells", "continuous")


@dataclass(frozen=True)
class Estimate:
    mean: float
    half_width: float
    confidence: float

    @property
    def lower(self) -> float:
        return self.mean - self.half_width

    @property
    def upper(self) -> float:
        return self.mean + self.half_width

    def covers(self, value: float, slack: float = 0.0) -> bool:
        return self.lower - slack <= value <= self.upper + slack


@dataclass(frozen=True)
class SimulationResult:
    paths: int
    seed: int
    belief: str
    fatigue: str
    task_mix: float
    estimates: dict[str, Estimate]
    trust_end_distribution: tuple[float, ...] = field(default=())
    # P(final trust = n) and P(final fatigue level = n) as estimates, keys "trust_end_<n>",
    # "fatigue_end_<n>" (continuous fatigue: the nearest level)
    distribution: dict[str, Estimate] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "paths": self.paths,
            "seed": self.seed,
            "belief": self.belief,
            "fatigue": self.fatigue,
            "task_mix": self.task_mix,
            "estimates": {
                k: {"mean": e.mean, "half_width": e.half_width, "confidence": e.confidence}
                for k, e in self.estimates.items()
            },
            "trust_end_distribution": list(self.trust_end_distribution),
        }


def _sample_rows(rng: np.random.Generator, cum: np.ndarray) -> np.ndarray:
    """Sample one column index per row of a cumulative-probability matrix."""
    u = rng.random(cum.shape[0])[:, None]
    return np.minimum((u >= cum).sum(axis=1), cum.shape[1] - 1)


def _sample_by(u: np.ndarray, cum: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """:func:`_sample_rows` of the rows ``cum[rows]`` with the uniform numbers ``u`` given:
    the number of the first n - 1 cumulative probabilities at most u (the rows do not
    decrease, so this is the column count of _sample_rows, capped at n - 1), one column at
    a time (a sum over the rows' short axis costs more than the comparisons)."""
    cols = np.ascontiguousarray(cum.reshape(-1, cum.shape[-1]).T)
    k = np.zeros(len(u), dtype=np.intp)
    for col in cols[:-1]:
        k += u >= np.take(col, rows)
    return k


def _nearest(grid: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The index of the grid point nearest to each x, the lower one on a tie: the first
    argmin of |grid - x| (grid ascending; its distances fall up to x and rise after it)."""
    hi = np.clip(np.searchsorted(grid, x), 1, len(grid) - 1)
    lo = hi - 1
    return np.where(np.abs(grid[lo] - x) <= np.abs(grid[hi] - x), lo, hi)


def _split_read(rng: np.random.Generator, grid: np.ndarray, h_pre: np.ndarray) -> np.ndarray:
    """Grid index lo or lo+1 around each h_pre, the upper one with probability
    (h_pre - grid[lo]) / step: E[grid[index]] = h_pre (clipped to the grid)."""
    x = np.clip(h_pre, grid[0], grid[-1])
    lo = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, len(grid) - 2)
    w = (x - grid[lo]) / (grid[lo + 1] - grid[lo])
    return lo + (rng.random(len(x)) < w)


@dataclass(frozen=True)
class PathSamples:
    """One value per simulated path: ``metrics`` the path's quantity of every METRICS name
    (accumulated rewards, final trust and fatigue value), ``final`` the final state's
    variables as the models name them: ``trust`` (hidden trust 1..7) and ``fa`` (the fatigue
    level the robot reads, the nearest level of the final value)."""

    metrics: dict[str, np.ndarray]
    final: dict[str, np.ndarray]

    @property
    def paths(self) -> int:
        return len(next(iter(self.metrics.values())))


def simulate(
    tables: GameTables,
    table: StrategyTable,
    *,
    task_mix: float,
    paths: int = 10000,
    seed: int = 1,
    belief: str = "finite",
    fatigue: str = "levels",
    confidence: float = 0.95,
    rounds: int | None = None,
    simplex_denominator: int | None = None,
) -> SimulationResult:
    s = simulate_paths(
        tables,
        table,
        task_mix=task_mix,
        paths=paths,
        seed=seed,
        belief=belief,
        fatigue=fatigue,
        rounds=rounds,
        simplex_denominator=simplex_denominator,
    )
    M, f = s.paths, tables.params.fatigue
    h, lvl = s.final["trust"] - 1, s.final["fa"]
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    est_out = {
        k: Estimate(float(v.mean()), float(z * v.std(ddof=1) / np.sqrt(M)), confidence) for k, v in s.metrics.items()
    }
    dist = tuple(float((h == i).mean()) for i in range(7))
    indicators = {f"trust_end_{n}": (h + 1 == n) for n in range(1, 8)}
    indicators.update({f"fatigue_end_{n}": (lvl == n) for n in range(f.levels + 1)})
    dist_est = {
        k: Estimate(float(v.mean()), float(z * v.std(ddof=1) / np.sqrt(M)), confidence) for k, v in indicators.items()
    }
    return SimulationResult(M, seed, belief, fatigue, task_mix, {k: est_out[k] for k in METRICS}, dist, dist_est)


def simulate_paths(
    tables: GameTables,
    table: StrategyTable,
    *,
    task_mix: float,
    paths: int = 10000,
    seed: int | np.random.SeedSequence = 1,
    belief: str = "finite",
    fatigue: str = "levels",
    rounds: int | None = None,
    simplex_denominator: int | None = None,
) -> PathSamples:
    """The paths of :func:`simulate` themselves (``seed``: an int or a SeedSequence)."""
    if belief not in BELIEF_MODES:
        raise ParameterError(f"simulate: belief must be one of {list(BELIEF_MODES)}, got {belief!r}")
    if fatigue not in FATIGUE_MODES:
        raise ParameterError(f"simulate: fatigue must be one of {list(FATIGUE_MODES)}, got {fatigue!r}")
    if not 0 <= task_mix <= 1:
        raise ParameterError(f"simulate: task mix P(nrm) must be in [0, 1], got {task_mix}")
    if (belief == "simplex") != (simplex_denominator is not None):
        raise ParameterError(
            "simulate: simplex_denominator is given exactly when belief is "
            f"'simplex' (belief {belief!r}, simplex_denominator "
            f"{simplex_denominator!r})"
        )
    if simplex_denominator is not None and (
        isinstance(simplex_denominator, bool)
        or not isinstance(simplex_denominator, Integral)
        or simplex_denominator < 1
    ):
        raise ParameterError(f"simulate: simplex_denominator must be a positive integer, got {simplex_denominator!r}")
    if paths < 2:
        raise ParameterError(f"simulate: paths must be >= 2, got {paths}")
    p = tables.params
    n_rounds = rounds or p.rounds
    rng = np.random.default_rng(seed)
    M = paths
    f = p.fatigue
    unit = f.F_max / f.levels
    strat = table.as_float()
    check_true = np.array([tables.check_true[t] for t in TASKS], dtype=float)  # (2, 7)
    ps = np.array([float(tables.p_success[t]) for t in TASKS])
    trust_cum = {k: np.cumsum(v, axis=1) for k, v in tables.trust_np.items()}
    est_cum = {k: np.cumsum(v, axis=1) for k, v in tables.estimator_np.items()}
    chain = None if fatigue == "continuous" else (fat.level_chain(p) if fatigue == "levels" else fat.spell_chain(p))
    if chain is not None:
        fat_cum = {m: np.cumsum(chain.dense(m), axis=1) for m in ("work", "rest")}
        ch_val = np.array([float(v) for v in chain.value])
        ch_lvl = np.array(chain.level)
    b0 = np.array(tables.b0, dtype=float)

    task = (rng.random(M) >= task_mix).astype(int)  # 0 nrm, 1 cpx
    h = _sample_rows(rng, np.tile(np.cumsum(b0), (M, 1)))  # trust index 0..6
    est = np.full(M, tables.initial_estimate)
    bel = np.tile(b0, (M, 1))
    post_next = np.empty_like(bel)  # the next beliefs in group order (belief != "finite")
    if simplex_denominator is not None:
        bel = sx.sample(rng, bel, simplex_denominator)
    state = np.full(M, chain.initial if chain is not None else 0)
    F = np.full(M, f.initial_level * unit, dtype=float)
    anchor, since, mode = F.copy(), np.zeros(M), np.full(M, -1)
    base_w = fat._s(-f.k_work * f.t_half)

    # per (task, work state) group g = task * len(PLAYED) + ws: the base time reward, its
    # fatigue penalty coefficient, the scenario (trust, estimator and likelihood tables)
    n_ws, n_groups = len(PLAYED), len(TASKS) * len(PLAYED)
    base_tab = np.array([tables.time_reward(t, name, 0) for t in TASKS for name in PLAYED])
    coef_tab = np.array([tables.time_reward(t, name, 0) * f.lam for t in TASKS for name in PLAYED])
    works_ws = np.array([human_works(name) for name in PLAYED])
    acc_tab = np.array([tables.accuracy_reward(name) for name in PLAYED])
    keys = [(t, scenario_kind(name)) for t in TASKS for name in PLAYED]
    trust_cum_all = np.stack([trust_cum[f"{t}_{kind}"] for t, kind in keys])
    trust_all = np.stack([tables.trust_np[f"{t}_{kind}"] for t, kind in keys])
    est_cum_all = np.stack([est_cum[key] for key in keys])
    n_est = est_cum_all.shape[1]
    lik_all = np.stack([likelihood(check_true[TASKS.index(t)], kind) for t, kind in keys])
    tot = {
        k: np.zeros(M) for k in ("efficiency", "accuracy", "trust_mean", "fatigue_mean", "checks", "rexec", "errors")
    }
    for _ in range(n_rounds):
        if belief in ("exact", "simplex"):
            e_idx = _nearest(tables.grid, bel @ LEVELS)
        elif belief == "exact-split":
            e_idx = _split_read(rng, tables.grid, bel @ LEVELS)
        else:
            e_idx = est
        if chain is not None:
            F = ch_val[state]
            lvl_now = ch_lvl[state]
        else:
            lvl_now = fat.levels_of(f, F)
        pe = strat[task, e_idx, lvl_now]
        ex = rng.random(M) < pe
        chk = ex & (rng.random(M) < check_true[task, h])
        ok = rng.random(M) < ps[task]
        ws = np.where(~ex, 4, np.where(chk, np.where(ok, 0, 1), np.where(ok, 2, 3)))
        # rewards for this round, per path from its (task, work state) group
        grp = task * n_ws + ws  # group index, task-major as the draws below take them
        tot["efficiency"] += base_tab[grp] - np.where(works_ws[ws], coef_tab[grp] * F, 0.0)
        tot["accuracy"] += acc_tab[ws]  # divided by N at the end
        tot["fatigue_mean"] += F / unit / n_rounds
        tot["checks"] += chk
        tot["rexec"] += ~ex
        tot["errors"] += ex & ~chk & ~ok
        # trust, estimate / belief, fatigue updates, grouped by (task, work state) in that
        # order, each group's paths in index order: the random numbers are drawn as one
        # call per group would draw them (Generator.random(a + b) continues as
        # random(a), random(b)), so the paths do not depend on the grouping
        works = (ws == 0) | (ws == 1) | (ws == 4)
        order = np.argsort(grp.astype(np.int8), kind="stable")
        counts = np.bincount(grp, minlength=n_groups)
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        new_est = est
        if belief != "finite":
            u_trust = np.empty(M)
            u_trust[order] = rng.random(M)
        else:  # per group its trust draws, then its estimate draws
            sorted_grp = np.take(grp, order)
            u = rng.random(2 * M)
            at = starts[sorted_grp] + np.arange(M)
            u_trust, u_est = np.empty(M), np.empty(M)
            u_trust[order] = u[at]
            u_est[order] = u[at + counts[sorted_grp]]
            new_est = _sample_by(u_est, est_cum_all, grp * n_est + est)
        new_h = _sample_by(u_trust, trust_cum_all, grp * 7 + h)
        if belief != "finite":
            # bayes_update per group: the posteriors in group order, one product per group
            # (np.take: row gathers by index cost a fifth of fancy indexing)
            sorted_grp = np.take(grp, order)
            post = posterior(np.take(bel, order, axis=0), np.take(lik_all, sorted_grp, axis=0))
            for gi in np.flatnonzero(counts):
                block = slice(starts[gi], starts[gi] + counts[gi])
                np.matmul(post[block], trust_all[gi], out=post_next[block])
            back = np.empty_like(order)
            back[order] = np.arange(M)
            bel = np.take(post_next, back, axis=0)
        if simplex_denominator is not None:
            bel = sx.sample(rng, bel, simplex_denominator)
        h, est = new_h, new_est
        tot["trust_mean"] += (h + 1) / n_rounds
        if chain is not None:
            ns = state.copy()
            for m_name, sel in (("work", works), ("rest", ~works)):
                if sel.any():
                    ns[sel] = _sample_rows(rng, fat_cum[m_name][state[sel]])
            state = ns
            F = ch_val[state]
        else:
            m_now = works.astype(int)
            switch = m_now != mode
            anchor = np.where(switch, F, anchor)
            since = np.where(switch, 0, since) + 1
            mode = m_now
            g = 1.0 / (1.0 + np.exp(-f.k_work * (since - f.t_half))) - base_w  # eq. 8
            Fw = g * (f.F_max - anchor) + anchor
            Fr = anchor * np.exp(-f.k_rest * since)  # eq. 9
            F = np.where(works, Fw, Fr)
        task = (rng.random(M) >= task_mix).astype(int)
    fatigue_end = F / unit
    lvl = ch_lvl[state] if chain is not None else fat.levels_of(f, F)
    tot["accuracy"] /= n_rounds
    samples = dict(tot)
    samples["trust_end"] = (h + 1).astype(float)
    samples["fatigue_end"] = fatigue_end
    return PathSamples({k: samples[k] for k in METRICS}, {"trust": h + 1, "fa": lvl})
