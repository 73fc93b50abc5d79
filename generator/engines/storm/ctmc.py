"""CTMC instantaneous rewards ``R=? [ I=t ]``: Storm's fault in 2.0.0 and how it is avoided.

Characterised in tests/engines/test_ctmc_instantaneous.py (four CTMCs, t from 0.1 to 10,
against ``scipy.linalg.expm`` and PRISM 4.10): with stormpy's default *sound* environment,
Storm 2.0.0 returns the instantaneous reward at time 2t for some (model, reward, t) and the
one at t for others (repair.sm: 2t for t <= 3; a 4-state queue: 2t up to t = 1.5 for one
reward structure and for every t for another), with no rule visible from outside. With
Storm's plain environment (``stormpy.Environment()``, uniformisation without the sound
refinement) the value is the one at t on every case probed. So these queries run in the
plain environment; the result is ``numeric`` (no sound bounds).
"""

from __future__ import annotations

from typing import Any

from generator.engines.base import UNSUPPORTED, PropertyResult, error_result
from generator.engines.storm.plan import Prepared

NOTE = "Storm's plain environment (its sound mode computes R[I=t] on CTMCs at 2t in Storm 2.0.0)"


def is_instantaneous_reward(stormpy: Any, built: Any, prop: Any) -> bool:
    # stormpy loads on first use (heavy; see program.stormpy_module)
    import stormpy.logic as L  # noqa: N812 - Storm's own module name

    if str(built.model_type).split(".")[-1] != "CTMC":
        return False
    f = prop.get_raw_formula()
    return bool(f.is_reward_operator_formula) and isinstance(f.subformula, L.InstantaneousRewardFormula)


def check_instantaneous(stormpy: Any, built: Any, p: Prepared, prop: Any, *, exact: bool) -> PropertyResult:
    if exact:
        return error_result(p.prop, f"{UNSUPPORTED}R[I=t] on a CTMC in exact arithmetic (it needs exp(Qt))")
    inits = [int(s) for s in built.initial_states]
    res = stormpy.model_checking(built, prop, environment=stormpy.Environment())
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0, "note": NOTE}
    if res.is_qualitative():
        return PropertyResult(value=all(bool(res[s]) for s in inits), exact=None, lower=None, upper=None,
                              kind="numeric", **base)
    values = {float(res.get_value(s)) for s in inits}
    if len(values) != 1:
        return error_result(p.prop, f"the model has {len(inits)} initial states; wrap the property in filter(...)")
    return PropertyResult(value=values.pop(), exact=None, lower=None, upper=None, kind="numeric", **base)
