"""CTMC instantaneous rewards ``R=? [ I=t ]`` by uniformisation, computed here.

Storm 2.0.0 is not used for these: with its default *sound* environment it returns the
value at time 2t for some (model, reward, t) and at t for others, with no rule visible from
outside (tests/engines/test_ctmc_instantaneous.py shows both on one model), and choosing
between its modes by trying models is not a method. Instead, on the built model:

* Q is the generator of the built rate matrix (self-loops cancel: they do not move mass),
  q >= the largest exit rate, P = I + Q/q (stochastic);
* the value in every state is ``sum_k Pois(k; q t) (P^k r)``, r the state-reward vector
  (with PRISM's rewards in deadlock states, see deadlocks.py);
* the Poisson weights are truncated at both ends so that the left-out mass is at most
  ``CTMC_TRANSIENT_EPS`` (tolerances.py); since every ``P^k r`` lies within [min r, max r],
  the truncation error is at most ``CTMC_TRANSIENT_EPS * max|r|`` in every state, plus float
  rounding (one matrix-vector product per weight).

The result is ``numeric`` (that bound, not Storm's sound interval). Exact arithmetic is
refused (the value is irrational in general: exp(Qt)), and so is a product count over
``MAX_WORK`` (q t too large for this method here: PRISM's own sparse engine would be needed).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from generator.engines.base import UNSUPPORTED, PropertyResult, error_result
from generator.engines.storm.plan import Prepared
from generator.props.prism_lang import Query, Temporal, parse_property, strip_parens
from generator.props.results import evaluate_constant_expression
from generator.tolerances import CTMC_THRESHOLD_MARGIN, CTMC_TRANSIENT_EPS

MAX_WORK = 5e9  # matrix entries touched (products x non-zeros) before the method is refused
NOTE = f"uniformisation on the built CTMC (Poisson tail <= {CTMC_TRANSIENT_EPS:g} x max reward)"


class TransientError(Exception):
    """The method cannot give this value here (the message says why)."""


def is_instantaneous_reward(stormpy: Any, built: Any, prop: Any) -> bool:
    # stormpy loads on first use (heavy; see program.stormpy_module)
    import stormpy.logic as L  # noqa: N812 - Storm's own module name

    if str(built.model_type).split(".")[-1] != "CTMC":
        return False
    f = prop.get_raw_formula()
    return bool(f.is_reward_operator_formula) and isinstance(f.subformula, L.InstantaneousRewardFormula)


def _time_and_reward(text: str, constants: Mapping[str, object]) -> tuple[float, str | None]:
    q = strip_parens(parse_property(text))
    if not isinstance(q, Query) or not isinstance(q.path, Temporal) or q.path.op != "I" or q.path.bound is None:
        raise TransientError(f"not an R[I=t] query: {text}")
    t = float(evaluate_constant_expression(q.path.bound.upper, constants))  # type: ignore[arg-type]
    if t < 0:
        raise TransientError(f"negative time {t:g}")
    return t, q.reward if isinstance(q.reward, str) else None


def _generator(built: Any) -> tuple[Any, float]:
    import numpy as np  # heavy: only for CTMC transient values
    import scipy.sparse as sp  # heavy: only for CTMC transient values

    n = int(built.nr_states)
    rows, cols, vals = [], [], []
    m = built.transition_matrix
    for s in range(n):
        for e in m.get_row(s):
            if e.column != s and float(e.value) != 0.0:
                rows.append(s)
                cols.append(int(e.column))
                vals.append(float(e.value))
    rates = sp.csr_matrix(
        (np.array(vals), (np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64))), shape=(n, n)
    )
    exit_rates = np.asarray(rates.sum(axis=1)).ravel()
    return rates, float(exit_rates.max()) if n else 0.0


def transient_values(rates: Any, q_max: float, r: Any, t: float) -> Any:
    """``exp(Q t) r`` in every state, Q the generator of ``rates`` (see the module's bound)."""
    import numpy as np  # heavy: only for CTMC transient values
    import scipy.sparse as sp  # heavy: only for CTMC transient values
    from scipy.stats import poisson  # heavy: only for CTMC transient values

    if t == 0 or q_max == 0:
        return np.array(r, dtype=float)
    q = q_max * 1.02  # PRISM's uniformisation rate
    lam = q * t
    left = int(poisson.ppf(CTMC_TRANSIENT_EPS / 2, lam))
    right = int(poisson.isf(CTMC_TRANSIENT_EPS / 2, lam)) + 1
    if right * max(rates.nnz, 1) > MAX_WORK:
        raise TransientError(
            f"q*t = {lam:.4g} needs {right} matrix-vector products on {rates.nnz} rates (over {MAX_WORK:g} entries)"
        )
    exit_rates = np.asarray(rates.sum(axis=1)).ravel()
    p = (rates / q + sp.diags(1.0 - exit_rates / q)).tocsr()
    weights = poisson.pmf(np.arange(left, right + 1), lam)
    v = np.array(r, dtype=float)
    out = np.zeros_like(v)
    for k in range(right + 1):
        if k >= left:
            out += weights[k - left] * v
        if k < right:
            v = p @ v
    return out


def instantaneous_vector(built: Any, text: str, constants: Mapping[str, object]) -> list[float]:
    """The value of the ``R[I=t]`` query ``text`` (its ``=?`` form) in every state."""
    import numpy as np  # heavy: only for CTMC transient values

    t, name = _time_and_reward(text, constants)
    names = list(built.reward_models)
    if name is None:
        if len(names) != 1:
            raise TransientError(f"R without a reward name on a model with {len(names)} reward structures")
        name = names[0]
    rm = built.reward_models[name]
    n = int(built.nr_states)
    r = np.array(rm.state_rewards, dtype=float) if rm.has_state_rewards else np.zeros(n)
    rates, q_max = _generator(built)
    return [float(x) for x in transient_values(rates, q_max, r, t)]


def _compare(value: float, rel: str, threshold: float) -> bool:
    return {"<": value < threshold, "<=": value <= threshold, ">": value > threshold, ">=": value >= threshold}[rel]


def check_instantaneous(
    stormpy: Any, built: Any, p: Prepared, prop: Any, *, exact: bool, constants: Mapping[str, object]
) -> PropertyResult:
    if exact:
        return error_result(p.prop, f"{UNSUPPORTED}R[I=t] on a CTMC in exact arithmetic (it needs exp(Qt))")
    text = p.direct or p.text
    q = strip_parens(parse_property(text))
    assert isinstance(q, Query)
    try:
        values = instantaneous_vector(built, text, constants)
    except TransientError as exc:
        return error_result(p.prop, f"{UNSUPPORTED}R[I=t] on this CTMC: {exc}")
    inits = [int(s) for s in built.initial_states]
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0, "note": NOTE}
    if q.bound is not None:
        threshold = float(evaluate_constant_expression(q.bound, constants))  # type: ignore[arg-type]
        rel = q.rel.removeprefix("min").removeprefix("max")
        margin = CTMC_THRESHOLD_MARGIN * max(1.0, abs(threshold))
        close = [values[s] for s in inits if abs(values[s] - threshold) <= margin]
        if close:
            return error_result(
                p.prop,
                f"{UNSUPPORTED}R[I=t] = {close[0]:.12g} is within {margin:g} of the bound "
                f"{threshold:g}: not decided at this precision",
            )
        return PropertyResult(
            value=all(_compare(values[s], rel, threshold) for s in inits),
            exact=None,
            lower=None,
            upper=None,
            kind="numeric",
            **base,
        )
    at_init = {values[s] for s in inits}
    if len(at_init) != 1:
        return error_result(p.prop, f"the model has {len(inits)} initial states; wrap the property in filter(...)")
    return PropertyResult(value=at_init.pop(), exact=None, lower=None, upper=None, kind="numeric", **base)
