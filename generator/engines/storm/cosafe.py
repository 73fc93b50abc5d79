"""Co-safe LTL reward queries ``R=? [ ψ ]`` (``R=? [ F a & F b ]``), as PRISM answers them.

PRISM (``ProbModelChecker.checkRewardCoSafeLTL``) builds a DFA for ψ, takes the product with
the model, starting in (s0, δ(q0, L(s0))), and computes the expected reward accumulated until
the product reaches an accepting DFA state (Infinity where that has probability < 1). Storm
2.0.0 has no such query, so here:

* ψ is put in negation normal form over its maximal propositional subformulas (atoms, which
  Storm evaluates on every state); with G, R or W left in it ψ is not (syntactically)
  co-safe and the query is an error, as in PRISM ("... co-safe ...");
* the DFA is built on the fly by formula progression: a state is the obligation left, read
  letter by letter; ``X ψ`` waits one letter and a literal ``true`` is discharged only by
  reading a letter, as in the automaton PRISM builds (``R=? [ X true ]`` is the reward of
  one step, ``R=? [ true ]`` is 0: PRISM's dtmc_rewards.pm.cosafety.props);
* the product is built as a Storm model of the same type (matrix, exit rates, state and
  state-action rewards copied from the built model; accepting and rejecting product states
  absorbing), and Storm's ``R=? [ F "acc" ]`` (min/max as the query says) answers it.
Bounded operators in ψ are an error, as in PRISM ("Time-bounded operators not supported in
LTL"); a model with transition-reward matrices or more than ``MAX_DFA_STATES`` obligations
is refused with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from generator.props.prism_lang import Binary, Lit, Node, Query, Temporal, Unary, is_temporal, strip_parens, to_text

MAX_DFA_STATES = 5000
TRUE, FALSE, PENDING = ("t",), ("f",), ("p",)  # discharged, impossible, a literal true not yet read
Formula = tuple  # ("a", index, positive) | ("and"/"or", frozenset) | ("X", f) | ("U", f, g) | ("G", f) | ("R", f, g)


class NotCoSafe(Exception):
    """The reward query is not one this module answers (the message says why); ``rejected``:
    PRISM rejects it too (not co-safe), otherwise it is only unsupported here."""

    def __init__(self, message: str, *, rejected: bool = False) -> None:
        super().__init__(message)
        self.rejected = rejected


def is_cosafe_reward(q: Query) -> bool:
    """An R query whose path is not one of Storm's reward paths (C, C<=t, I=t, S, F φ)."""
    if q.kind != "R":
        return False
    p = strip_parens(q.path)
    if p is not q.path:  # R=? [ (F a) ]: an LTL formula in PRISM's grammar, which Storm's rejects
        return True
    if isinstance(p, Temporal) and p.op in ("C", "I", "S"):
        return False
    if isinstance(p, Temporal) and p.op == "F" and p.right is not None and not is_temporal(p.right):
        return False
    return True


def _and(parts: set[Formula]) -> Formula:
    flat: set[Formula] = set()
    for f in parts:
        if f == FALSE:
            return FALSE
        if f == TRUE:
            continue
        flat |= f[1] if f[0] == "and" else {f}
    if not flat:
        return TRUE
    return next(iter(flat)) if len(flat) == 1 else ("and", frozenset(flat))


def _or(parts: set[Formula]) -> Formula:
    flat: set[Formula] = set()
    for f in parts:
        if f == TRUE:
            return TRUE
        if f == FALSE:
            continue
        flat |= f[1] if f[0] == "or" else {f}
    if not flat:
        return FALSE
    return next(iter(flat)) if len(flat) == 1 else ("or", frozenset(flat))


def nnf(node: Node, atoms: dict[str, int], neg: bool = False) -> Formula:
    """Negation normal form; ``atoms`` collects the propositional subformulas (text -> index)."""
    n = strip_parens(node)
    if isinstance(n, Unary) and n.op == "!":
        return nnf(n.arg, atoms, not neg)
    if isinstance(n, Lit) and isinstance(n.value, bool):
        return PENDING if n.value != neg else FALSE
    if not is_temporal(n):
        i = atoms.setdefault(to_text(n), len(atoms))
        return ("a", i, not neg)
    if isinstance(n, Binary) and n.op in ("&", "|"):
        parts = {nnf(n.left, atoms, neg), nnf(n.right, atoms, neg)}
        return _and(parts) if (n.op == "&") != neg else _or(parts)
    if isinstance(n, Binary) and n.op == "=>":
        return nnf(Binary("|", Unary("!", n.left), n.right), atoms, neg)
    if isinstance(n, Binary) and n.op == "<=>":
        both = Binary("&", n.left, n.right)
        neither = Binary("&", Unary("!", n.left), Unary("!", n.right))
        return nnf(Binary("|", both, neither), atoms, neg)
    if isinstance(n, Temporal):
        if n.bound is not None:
            raise NotCoSafe(f"Time-bounded operators not supported in LTL: {to_text(n)} (as in PRISM)", rejected=True)
        r = nnf(n.right, atoms, neg) if n.right is not None else PENDING
        if n.op == "X":
            return ("X", r)
        if n.op == "F":
            return ("G", r) if neg else ("U", PENDING, r)
        if n.op == "G":
            return ("U", PENDING, r) if neg else ("G", r)
        left = nnf(n.left, atoms, neg) if n.left is not None else PENDING
        if n.op == "U":
            return ("R", left, r) if neg else ("U", left, r)
        if n.op == "R":
            return ("U", left, r) if neg else ("R", left, r)
        if n.op == "W":  # a W b = b R (a | b); !(a W b) = !b U (!a & !b)
            return ("U", r, _and({left, r})) if neg else ("R", r, _or({left, r}))
    raise NotCoSafe(f"{to_text(n)} in a co-safe LTL reward formula")


def check_cosafe(f: Formula, text: str) -> None:
    if f[0] in ("G", "R"):
        raise NotCoSafe(f"the reward formula {text} is not co-safe LTL (PRISM needs co-safe LTL for R)", rejected=True)
    for part in f[1] if f[0] in ("and", "or") else f[1:] if f[0] in ("X", "U") else ():
        check_cosafe(part, text)


def progress(f: Formula, letter: tuple[bool, ...]) -> Formula:
    """The obligation left for the rest of the word after reading ``letter``."""
    kind = f[0]
    if kind in ("t", "f"):
        return f
    if kind == "p":
        return TRUE
    if kind == "a":
        return TRUE if letter[f[1]] == f[2] else FALSE
    if kind == "and":
        return _and({progress(g, letter) for g in f[1]})
    if kind == "or":
        return _or({progress(g, letter) for g in f[1]})
    if kind == "X":
        return f[1]
    if kind == "U":
        return _or({progress(f[2], letter), _and({progress(f[1], letter), f})})
    raise NotCoSafe(f"not co-safe: {kind}")


def reward_vector(
    stormpy: Any,
    built: Any,
    q: Query,
    atom_values: Mapping[str, list[bool]],
    atoms: dict[str, int],
    formula: Formula,
    env: Any,
) -> list[float]:
    """The value of the co-safe reward query in every state of ``built``."""
    names = list(built.reward_models)
    name = q.reward if isinstance(q.reward, str) else (names[0] if len(names) == 1 else None)
    if name is None:
        raise NotCoSafe(f"R without a reward name on a model with {len(names)} reward structures")
    rm = built.reward_models[name]
    if rm.has_transition_rewards:
        raise NotCoSafe("transition-reward matrices in a co-safe LTL reward query")
    kind = str(built.model_type).split(".")[-1]
    if kind not in ("DTMC", "MDP", "CTMC"):
        raise NotCoSafe(f"co-safe LTL rewards on a {kind}")
    n = int(built.nr_states)
    order = sorted(atoms, key=atoms.get)
    letters = [tuple(bool(atom_values[a][s]) for a in order) for s in range(n)]
    dfa: dict[tuple[Formula, tuple[bool, ...]], Formula] = {}

    def step(f: Formula, s: int) -> Formula:
        key = (f, letters[s])
        if key not in dfa:
            dfa[key] = progress(f, letters[s])
            if len({v for v in dfa.values()}) > MAX_DFA_STATES:
                raise NotCoSafe(f"more than {MAX_DFA_STATES} DFA states")
        return dfa[key]

    index: dict[tuple[int, Formula], int] = {}
    todo: list[tuple[int, Formula]] = []

    def state(s: int, f: Formula) -> int:
        if (s, f) not in index:
            index[(s, f)] = len(todo)
            todo.append((s, f))
        return index[(s, f)]

    starts = [state(s, step(formula, s)) for s in range(n)]
    return _solve(stormpy, built, rm, kind, q, todo, state, step, env, starts)


def _solve(
    stormpy: Any,
    built: Any,
    rm: Any,
    kind: str,
    q: Query,
    todo: list[tuple[int, Formula]],
    state: Any,
    step: Any,
    env: Any,
    starts: list[int],
) -> list[float]:
    m = built.transition_matrix
    nondet = kind == "MDP"
    rows: list[list[tuple[int, float]]] = []
    groups: list[int] = []
    state_rewards: list[float] = []
    action_rewards: list[float] = []
    srew = list(rm.state_rewards) if rm.has_state_rewards else None
    arew = list(rm.state_action_rewards) if rm.has_state_action_rewards else None
    exit_rates: list[float] = []
    i = 0
    while i < len(todo):  # todo grows while the product is explored
        s, f = todo[i]
        groups.append(len(rows))
        if f in (TRUE, FALSE):  # accepting or rejecting: absorbing, no reward
            rows.append([(i, 1.0)])
            state_rewards.append(0.0)
            action_rewards.append(0.0)
            exit_rates.append(1.0)
        else:
            rng = range(m.get_row_group_start(s), m.get_row_group_end(s)) if nondet else [s]
            for r in rng:
                row: dict[int, float] = {}
                for e in m.get_row(r):
                    j = state(int(e.column), step(f, int(e.column)))
                    row[j] = row.get(j, 0.0) + float(e.value)
                rows.append(sorted(row.items()))
                action_rewards.append(float(arew[r]) if arew is not None else 0.0)
            state_rewards.append(float(srew[s]) if srew is not None else 0.0)
            exit_rates.append(float(built.exit_rates[s]) if kind == "CTMC" else 0.0)
        i += 1
    builder = stormpy.datastructures.SparseMatrixBuilder(
        rows=len(rows),
        columns=len(todo),
        entries=sum(len(r) for r in rows),
        force_dimensions=True,
        has_custom_row_grouping=nondet,
        row_groups=len(todo) if nondet else 0,
    )
    group_starts = set(groups)
    for r, row in enumerate(rows):
        if nondet and r in group_starts:
            builder.new_row_group(r)
        for j, v in row:
            builder.add_next_value(r, j, v)
    matrix = builder.build()
    labels = stormpy.models.StateLabeling(len(todo))
    labels.add_label("acc")
    labels.add_label("init")
    for k, (_, f) in enumerate(todo):
        if f == TRUE:
            labels.add_label_to_state("acc", k)
    for k in set(starts):
        labels.add_label_to_state("init", k)
    reward = stormpy.models.SparseRewardModel(
        optional_state_reward_vector=state_rewards,
        optional_state_action_reward_vector=action_rewards if arew is not None else None,
    )
    components = stormpy.models.SparseModelComponents(
        transition_matrix=matrix, state_labeling=labels, reward_models={"r": reward}, rate_transitions=kind == "CTMC"
    )
    if kind == "CTMC":
        components.exit_rates = exit_rates
    product = {"DTMC": stormpy.models.SparseDtmc, "MDP": stormpy.models.SparseMdp, "CTMC": stormpy.models.SparseCtmc}[
        kind
    ](components)
    opt = "min" if q.rel.startswith("min") else "max" if q.rel.startswith("max") else ""
    prop = stormpy.parse_properties(f'R{{"r"}}{opt}=? [ F "acc" ]')[0]
    res = (
        stormpy.model_checking(product, prop, environment=env)
        if env is not None
        else stormpy.model_checking(product, prop)
    )
    return [float(res.get_value(k)) for k in starts]
