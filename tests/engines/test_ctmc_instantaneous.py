"""CTMC instantaneous rewards: Storm 2.0.0's fault characterised, and the engine's answer.

The reference is the transient distribution ``exp(Q t) r`` (scipy.linalg.expm on the built
generator, independent of Storm's solvers); PRISM 4.10's values for the same queries are the
RESULT lines of tests/corpus/{repair_inst,queue,cell}.props.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from generator.engines.storm import StormEngine, instantiate, load_program
from generator.engines.storm.ctmc import NOTE
from generator.props.files import NamedProperty

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
CASES = [("repair.sm", "downtime", {"lam": 2}), ("queue.sm", "queue", {}), ("queue.sm", "full", {}),
         ("cell.sm", "busy", {})]
TIMES = (0.1, 0.5, 1.0, 2.5, 10.0)


def _probe(model: str, reward: str, consts: dict[str, object], t: float) -> tuple[float, float, float, float]:
    """(Storm sound, Storm plain, exp(Qt) r, exp(2Qt) r) in the initial state."""
    import stormpy

    prog = instantiate(load_program(CORPUS / model), constants=consts, path=CORPUS / model)
    prop = stormpy.parse_properties(f'R{{"{reward}"}}=? [ I={t} ]', prog)[0]
    m = stormpy.build_model(prog, [prop])
    init = int(m.initial_states[0])
    sound = float(stormpy.model_checking(m, prop).get_value(init))
    plain = float(stormpy.model_checking(m, prop, environment=stormpy.Environment()).get_value(init))
    n = int(m.nr_states)
    q = np.zeros((n, n))
    for s in range(n):
        for e in m.transition_matrix.get_row(s):
            if e.column != s:
                q[s, e.column] += float(e.value)
    q -= np.diag(q.sum(axis=1))
    r = np.array(m.reward_models[reward].state_rewards, dtype=float)
    return sound, plain, float((scipy.linalg.expm(q * t) @ r)[init]), float((scipy.linalg.expm(q * 2 * t) @ r)[init])


def test_storm_sound_mode_is_sometimes_at_2t_plain_mode_always_at_t() -> None:
    import stormpy

    at_2t = []
    for model, reward, consts in CASES:
        for t in TIMES:
            sound, plain, exact_t, exact_2t = _probe(model, reward, consts, t)
            assert plain == pytest.approx(exact_t, rel=1e-6, abs=1e-9), (model, reward, t)
            if abs(exact_t - exact_2t) > 1e-6:  # otherwise t and 2t cannot be told apart
                assert sound == pytest.approx(exact_t, rel=1e-6) or sound == pytest.approx(exact_2t, rel=1e-6)
                if sound == pytest.approx(exact_2t, rel=1e-6):
                    at_2t.append((model, reward, t))
    if stormpy.info.storm_version() == "2.0.0":
        # the fault is real and not a simple rule: on the same model one reward is wrong at
        # every t and another only for small t
        assert ("repair.sm", "downtime", 1.0) in at_2t and ("queue.sm", "full", 10.0) in at_2t
        assert ("queue.sm", "queue", 2.5) not in at_2t and ("queue.sm", "queue", 0.5) in at_2t


@pytest.mark.parametrize("model, reward, consts", CASES)
def test_engine_gives_the_value_at_t(model: str, reward: str, consts: dict[str, object]) -> None:
    props = [NamedProperty(name=f"t{i}", text=f'R{{"{reward}"}}=? [ I={t} ]', line=i + 1) for i, t in enumerate(TIMES)]
    run = StormEngine().check(model=CORPUS / model, properties=props, constants=consts)
    for r, t in zip(run.results, TIMES):
        exact_t = _probe(model, reward, consts, t)[2]
        assert r.error is None and r.value == pytest.approx(exact_t, rel=1e-6, abs=1e-9), (t, r)
        assert r.note == NOTE
