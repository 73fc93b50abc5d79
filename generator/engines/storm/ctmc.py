"""CTMC instantaneous rewards ``R=? [ I=t ]`` from the transient distribution.

Storm 2.0.0's own answer is wrong on some CTMCs: on ``tests/corpus/repair.sm`` it is the value
at time 2t (see tests/engines/test_ctmc_instantaneous.py, which characterises when, against
``scipy.linalg.expm`` and against PRISM). This module does not depend on that: the value is
``E[r(X_t) | X_0 = s] = (exp(Q t) r)(s)`` with the generator ``Q = R - diag(R 1)`` of the built
rate matrix and the state-reward vector ``r``, computed for all states at once with
``scipy.sparse.linalg.expm_multiply`` (floating point; the result kind is ``numeric``).
Only state rewards count, as in PRISM (a reward structure with action rewards alone gives 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from generator.engines.base import PropertyResult, error_result
from generator.engines.storm.plan import Prepared
from generator.props.prism_lang import Query, Temporal, parse_property, strip_parens
from generator.props.results import evaluate_constant_expression


def is_instantaneous_reward(stormpy: Any, built: Any, prop: Any) -> bool:
    import stormpy.logic as L  # noqa: N812 - Storm's own module name

    if str(built.model_type).split(".")[-1] != "CTMC":
        return False
    f = prop.get_raw_formula()
    return bool(f.is_reward_operator_formula) and isinstance(f.subformula, L.InstantaneousRewardFormula)


def transient_expectation(built: Any, rewards: list[float], t: float) -> list[float]:
    """``exp(Q t) r`` for the CTMC ``built`` (all states)."""
    import numpy as np  # heavy: only for CTMC instantaneous rewards
    import scipy.sparse as sp
    from scipy.sparse.linalg import expm_multiply

    m = built.transition_matrix
    n = int(built.nr_states)
    rows, cols, data = [], [], []
    for s in range(n):
        for e in m.get_row(s):
            if e.column != s:
                rows.append(s)
                cols.append(int(e.column))
                data.append(float(e.value))
    rate = sp.csr_matrix((data, (rows, cols)), shape=(n, n))
    q = rate - sp.diags(np.asarray(rate.sum(axis=1)).ravel())
    r = np.asarray(rewards, dtype=float)
    if t == 0:
        return list(r)
    return list(expm_multiply(q * t, r))


def check_instantaneous(stormpy: Any, built: Any, p: Prepared, prop: Any, *, constants: Mapping[str, object]) -> PropertyResult:
    f = prop.get_raw_formula()
    q = strip_parens(parse_property(p.direct or p.text))
    assert isinstance(q, Query) and isinstance(q.path, Temporal) and q.path.bound is not None
    t = float(evaluate_constant_expression(q.path.bound.lower, constants))  # type: ignore[arg-type]
    if t < 0:
        return error_result(p.prop, f"R[I=t] with a negative time {t}")
    names = list(built.reward_models)
    name = f.reward_name if f.has_reward_model_name else (names[0] if len(names) >= 1 else None)
    if name is None:
        return error_result(p.prop, "R operator, but the model has no reward structure")
    rm = built.reward_models[name]
    n = int(built.nr_states)
    rewards = [float(x) for x in rm.state_rewards] if rm.has_state_rewards else [0.0] * n
    values = transient_expectation(built, rewards, t)
    inits = [int(s) for s in built.initial_states]
    vals = {round(values[s], 12) for s in inits}
    if len(vals) != 1:
        return error_result(p.prop, f"the model has {len(inits)} initial states; wrap the property in filter(...)")
    value = float(values[inits[0]])
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0,
            "note": "transient distribution (expm_multiply), not Storm's R[I=t]"}
    if f.has_bound:
        threshold = float(f.threshold)
        op = str(f.comparison_type).split(".")[-1]
        truth = {"LESS": value < threshold, "LEQ": value <= threshold, "GREATER": value > threshold,
                 "GEQ": value >= threshold}[op]
        return PropertyResult(value=truth, exact=None, lower=None, upper=None, kind="numeric", **base)
    return PropertyResult(value=value, exact=None, lower=None, upper=None, kind="numeric", **base)
