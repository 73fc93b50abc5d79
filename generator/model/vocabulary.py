"""The game's words, once: tasks, trust levels, scenario kinds, work states and the three
strategy models with the paper's code ``x`` (``const int x`` in every PRISM model).

Everything else imports these names from here (directly or through the modules that
re-export them: params, game, strategies).
"""

from __future__ import annotations

__all__ = [
    "METRICS",
    "SCENARIO_KINDS",
    "STRATEGIES",
    "STRATEGY_CODE",
    "TASKS",
    "TRUST_LEVELS",
    "WORK_STATES",
    "strategy_name",
]

TASKS: tuple[str, ...] = ("nrm", "cpx")
"""Task types: normal and complex."""

TRUST_LEVELS: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7)
"""The human's hidden trust levels (the paper's 7-point scale)."""

SCENARIO_KINDS: tuple[str, ...] = ("unchecked", "check_success", "check_failure", "quit")
"""Joint work state + observed outcome of a round, as the robot sees it (the trust and
estimator scenarios: an unchecked success and an unchecked failure look alike)."""

WORK_STATES: tuple[str, ...] = (
    "none",
    "check_success",
    "check_failure",
    "unchecked_success",
    "unchecked_failure",
    "quit",
)
"""Joint work state and outcome of a round; index 0 is "no round played yet". The PRISM
variable ``ws`` holds the index."""

STRATEGIES: tuple[str, ...] = ("no-trust", "single-round", "multi-round")
"""The strategy models; the index is the paper's ``x``."""

STRATEGY_CODE: dict[str, int] = {name: x for x, name in enumerate(STRATEGIES)}
"""Strategy name -> ``x``."""

METRICS: tuple[str, ...] = (
    "efficiency",
    "accuracy",
    "trust_end",
    "trust_mean",
    "fatigue_end",
    "fatigue_mean",
    "checks",
    "rexec",
    "errors",
)
"""The per-game quantities the evaluator (model/evaluate.py) computes exactly and the
simulator (model/simulate.py) estimates, as the properties define them."""


def strategy_name(x: int) -> str:
    """The strategy model of code ``x`` (0, 1, 2); KeyError for any other."""
    if not isinstance(x, int) or isinstance(x, bool) or not 0 <= x < len(STRATEGIES):
        raise KeyError(x)
    return STRATEGIES[x]
