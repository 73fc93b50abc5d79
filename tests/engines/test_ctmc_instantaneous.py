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
CASES = [
    ("repair.sm", "downtime", {"lam": 2}),
    ("queue.sm", "queue", {}),
    ("queue.sm", "full", {}),
    ("cell.sm", "busy", {}),
]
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


# --- uniformisation (engines/storm/ctmc.py) against scipy and PRISM -------------------------------------

PRISM_CORPUS = Path(__file__).resolve().parents[1] / "corpus_prism"


def _random_ctmc(seed: int, n: int) -> tuple[object, np.ndarray]:
    import scipy.sparse as sp

    rng = np.random.default_rng(seed)
    rates = rng.exponential(3.0, size=(n, n)) * (rng.random((n, n)) < 0.4)
    np.fill_diagonal(rates, 0.0)
    return sp.csr_matrix(rates), rng.normal(size=n) * 5


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("t", (0.0, 0.05, 1.0, 7.5))
def test_uniformisation_matches_the_matrix_exponential(seed: int, t: float) -> None:
    """exp(Qt) r by scipy.linalg.expm (Pade) against the uniformised sum, within its bound."""
    from generator.engines.storm.ctmc import transient_values
    from generator.tolerances import CTMC_TRANSIENT_EPS

    rates, r = _random_ctmc(seed, 12)
    dense = rates.toarray()
    q = dense - np.diag(dense.sum(axis=1))
    expected = scipy.linalg.expm(q * t) @ r
    got = transient_values(rates, float(dense.sum(axis=1).max()), r, t)
    assert np.max(np.abs(got - expected)) <= CTMC_TRANSIENT_EPS * np.max(np.abs(r)) + 1e-11


def _prism_values(model: Path, texts: list[str], consts: dict[str, object]) -> list[float]:
    from generator.engines.prism import PrismEngine

    props = [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(texts)]
    run = PrismEngine().check(model=model, properties=props, constants=consts)
    assert all(r.error is None for r in run.results), [r.error for r in run.results]
    return [float(r.value) for r in run.results]


# (model, R[I=t] queries, constants): PRISM's own examples and tests, the corpus CTMCs, and a
# CTMC with a deadlock state (its reward is the one Storm's builder drops)
PRISM_CASES = [
    # PRISM's explicit engine takes ~50 s on its 65536 states (the prism tier, tests/conftest.py)
    pytest.param(PRISM_CORPUS / "ctmcs" / "peer2peer4_4.sm", ["R=? [ I=1.1 ]", "R=? [ I=0.3 ]"], {}),
    (PRISM_CORPUS / "ctmcs" / "ctmc_rewards.sm", [f'R{{"a"}}=? [ I={t} ]' for t in (0, 0.1, 0.5, 1, 3)], {}),
    (
        PRISM_CORPUS / "ctmcs" / "ctmc_rewards2.sm",
        [f'R{{"{r}"}}=? [ I={t} ]' for r in ("r", "s", "s3") for t in (0.4, 2)],
        {},
    ),
    (PRISM_CORPUS / "ctmcs" / "deadlock_rewards.sm", [f'R{{"s"}}=? [ I={t} ]' for t in (0.3, 5, 40)], {}),
    (
        CORPUS / "repair.sm",
        [f'R{{"{r}"}}=? [ I={t} ]' for r in ("downtime", "uptime") for t in (0.1, 1, 2.5, 10)],
        {"lam": 2},
    ),
    (CORPUS / "queue.sm", [f'R{{"{r}"}}=? [ I={t} ]' for r in ("queue", "full") for t in (0.5, 1.5, 10)], {}),
    (CORPUS / "cell.sm", [f'R{{"busy"}}=? [ I={t} ]' for t in (0.1, 1, 10)], {}),
]


@pytest.mark.parametrize(
    "model, texts, consts", PRISM_CASES, ids=[(c.values[0] if hasattr(c, "values") else c[0]).name for c in PRISM_CASES]
)
def test_instantaneous_rewards_agree_with_prism(model: Path, texts: list[str], consts: dict[str, object]) -> None:
    from generator.engines.prism import PrismEngine

    if not PrismEngine().available():
        pytest.skip("PRISM not installed (set PRISM=/path/to/prism)")
    expected = _prism_values(model, texts, consts)
    props = [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(texts)]
    run = StormEngine().check(model=model, properties=props, constants=consts)
    for r, e, text in zip(run.results, expected, texts):
        assert r.error is None and r.value == pytest.approx(e, rel=1e-6, abs=1e-9), (text, r, e)


def test_peer2peer_is_prisms_value() -> None:
    """The case of issue 30: 0.0292 before (Storm's zero reward in the deadlock state where
    every client has every block); PRISM 4.10 -ex gives 0.997522508745 (-h 0.99752246630)."""
    props = [NamedProperty(name="r", text="R=? [ I=1.1 ]", line=1)]
    run = StormEngine().check(model=PRISM_CORPUS / "ctmcs" / "peer2peer4_4.sm", properties=props, constants={})
    assert run.results[0].value == pytest.approx(0.997522508745, rel=1e-7)


def test_threshold_and_filter_forms_use_the_same_values() -> None:
    texts = [
        'R{"s"}>=2.8 [ I=5 ]',
        'R{"s"}<2.8 [ I=5 ]',
        'filter(min, R{"s"}=? [ I=5 ], true)',
        'R{"s"}=? [ I=5 ] > 2.83',
    ]
    props = [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(texts)]
    run = StormEngine().check(model=PRISM_CORPUS / "ctmcs" / "deadlock_rewards.sm", properties=props, constants={})
    assert [r.value for r in run.results[:2]] == [True, False]
    assert run.results[2].value == pytest.approx(1 + 2 * (1 - np.exp(-2.5)), rel=1e-9)  # by hand, see the model
    assert run.results[3].value is True
