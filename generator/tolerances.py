"""Every numerical tolerance of the toolkit, once, with what it means.

Lowest layer (imports nothing of the package): model, engines, props, pipeline and studies
all take their tolerances from here, so a reader sees in one place which comparisons are
exact, which are up to float rounding and which are statistical or solver tolerances.
"""

from __future__ import annotations

__all__ = [
    "BATCHED_ABS",
    "BATCHED_REL",
    "CI_SLACK",
    "CROSS_CHECK_ABS",
    "CROSS_CHECK_REL",
    "CTMC_THRESHOLD_MARGIN",
    "CTMC_TRANSIENT_EPS",
    "ENGINE_TIME_BUDGET",
    "MULTI_PRECISION",
    "PARETO_POINT_TOL",
    "PARETO_SAME",
    "POMDP_COINCIDE_REL",
    "PRISM_SUM_ROUNDOFF",
    "QUANTISE_GUARD",
    "RESULT_REL_TOL",
    "ROUNDING_GUARD",
    "SAME_FLOAT",
    "SMC_ALPHA",
    "SMC_BETA",
    "SMC_LOOKS",
    "SOLVER_PRECISION",
    "STRATEGY_FEASIBLE",
    "STRATEGY_TIE",
    "THRESHOLD_GUARD",
    "WORKED_EXAMPLE_CHECK_TOL",
    "WORKED_EXAMPLE_EXEC_TOL",
    "same_float",
]

# --- float rounding: the same number written or computed two ways -----------------------
SAME_FLOAT = 1e-9
"""Two floats that stand for the same decimal (a parameter written in a file and its value
after arithmetic, a constant given as 0.1 and as 1/10, a grid value typed on the command
line): equal when they differ by at most this, relative to max(1, |a|, |b|)."""

ROUNDING_GUARD = 1e-12
"""Slack against float rounding when a computed value is floored to an integer, located on a
grid or compared with an end of a closed range: a value this close to the boundary counts
as on it."""

QUANTISE_GUARD = 1e-9
"""Quantising probabilities to multiples of 1/denominator: a scaled value within this of the
next integer is that integer (so 0.3 * 10 floors to 3, not 2)."""

# --- the strategy solver ------------------------------------------------------------------
STRATEGY_TIE = 1e-9
"""Two candidate execution probabilities whose objectives differ by at most this are tied;
the tie goes to the smaller execution probability (model/strategies.py)."""

STRATEGY_FEASIBLE = 1e-12
"""A constraint (accuracy requirement) holds when it is violated by at most this."""

# --- model checking -------------------------------------------------------------------------
SOLVER_PRECISION = 1e-10
"""Precision asked of the engines' iterative solvers (Storm's sound value iteration,
PRISM's -epsilon): the guaranteed width of Storm's bounds, PRISM's convergence criterion."""

ENGINE_TIME_BUDGET = 120.0
"""Seconds an engine may spend on one property before it is given up as timed out
(``PropertyResult.timed_out``; the verdict is INCONCLUSIVE). Not a tolerance on a number
but a bound on the work that decides one; ``--budget`` and the sweep file's
``[sweep] budget`` change it. PRISM is killed at it; stormpy cannot be stopped inside a
call, so its budget is checked between properties (docs/long-runs.md)."""

POMDP_COINCIDE_REL = 1e-9
"""A POMDP's lower and upper bound this close (relative) are reported as one value."""

PRISM_SUM_ROUNDOFF = 1e-5
"""PRISM's ``-sumroundoff``: a command's probabilities must sum to one within this (absolute),
otherwise the model is rejected as PRISM rejects it (engines/storm/validity.py)."""

THRESHOLD_GUARD = 1e-9
"""A bound ``P>=p`` whose p lies within this (relative to max(1, |p|)) of the value's sound
interval is decided in exact arithmetic instead (engines/storm/plain.py)."""

MULTI_PRECISION = 1e-9
"""Absolute precision of Storm's multi-objective (Pareto) method for ``hrc check``; an
achievability bound within ten times this of the optimum is reported undecidable
(engines/storm/multi.py)."""

CTMC_TRANSIENT_EPS = 1e-12
"""CTMC ``R[I=t]`` by uniformisation (engines/storm/ctmc.py): the Poisson weights left out at
both ends sum to at most this, so each value is within this times the largest |state reward|
of exp(Qt) r (plus float rounding)."""

CTMC_THRESHOLD_MARGIN = 1e-9
"""A bound ``R>=c [ I=t ]`` on a CTMC whose value lies within this (relative to max(1, |c|))
of c is not decided from the uniformised value (reported undecidable instead)."""

PARETO_SAME = 1e-9
"""Two vertices of a Pareto curve closer than this in every objective are one point."""

PARETO_POINT_TOL = 1e-5
"""A Pareto curve matches a RESULT list of points when every point of each has a point of
the other within this in every coordinate (absolute): PRISM's ``Point.isCloseTo``."""

RESULT_REL_TOL = 1e-5
"""A ``// RESULT`` golden passes when the value is within this, relative (as ``prism -test``);
an expected 0 needs an absolute difference within it."""

CROSS_CHECK_REL = 1e-6
CROSS_CHECK_ABS = 1e-9
"""Two engines agree on a value when |a - b| <= max(CROSS_CHECK_REL * max(|a|, |b|),
CROSS_CHECK_ABS): Storm's sound bounds and PRISM's convergence criterion are both far
inside this."""

BATCHED_REL = 1e-12
BATCHED_ABS = 1e-13
"""The batched engine (engines/batched/) and Storm's per-property check of the same built
model agree on a value when |a - b| <= max(BATCHED_REL * max(|a|, |b|), BATCHED_ABS): both
are finite sums of the same products, summed in another order (no iteration, no convergence
criterion). The absolute floor is the rounding that summing a distribution of mass at most 1
accumulates over a 100-round (301-step) horizon, n * 2**-53 with n up to ~900 terms a state:
a small probability (5.4e-05 at 100 rounds) differs by 2.2e-17 between the two orders,
4e-12 of its own size but far inside the floor."""

# --- statistics -------------------------------------------------------------------------------
CI_SLACK = 1e-9
"""A value inside a confidence interval up to float rounding: lower - CI_SLACK <= v <=
upper + CI_SLACK (the interval's ends are themselves floats)."""


def same_float(a: float, b: float) -> bool:
    """``a`` and ``b`` are the same decimal up to float rounding (:data:`SAME_FLOAT`)."""
    return abs(a - b) <= SAME_FLOAT * max(1.0, abs(a), abs(b))


# --- calibration (issue 17) ---------------------------------------------------------------
WORKED_EXAMPLE_EXEC_TOL = 0.01
"""The paper's worked example (Sec. 5.2) gives P(exec) = 0.71 at estimate 5 on a 0.01 grid:
a parameter set reproduces it when its P(exec) is within one grid step (as
tests/model/test_strategies.py)."""

WORKED_EXAMPLE_CHECK_TOL = 0.005
"""The worked example's predicted check probabilities 0.30 (estimate 5) and 0.94 (estimate 1)
are printed to two decimals: reproduced within half a unit of the last digit."""

# --- statistical model checking of the game (issue 26, docs/game-verdicts.md) -----------------
SMC_ALPHA = 0.01
"""A game verdict FAIL on a requirement that holds on the game has probability at most this
(per requirement and point), whatever the number of looks: every look's failing-side bound
is at level SMC_ALPHA / len(SMC_LOOKS) (union bound over the looks)."""

SMC_BETA = 0.01
"""A game verdict PASS on a requirement that does not hold on the game has probability at most
this (per requirement and point); every look's passing-side bound is at level
SMC_BETA / len(SMC_LOOKS)."""

SMC_LOOKS = (1000, 2000, 4000, 8000, 16000, 32000)
"""The geometric schedule of looks: the test decides after this many paths (cumulative) or
takes more; after the last look an undecided test is UNDECIDED. Fixed in advance, so the
union bound over the looks is valid (a fixed-n interval checked at every new path is not)."""
