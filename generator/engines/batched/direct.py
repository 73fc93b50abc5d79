"""Storm's explicit build of a PRISM DTMC, done with numpy: the arrays of :mod:`.arrays`
without Storm's state-by-state exploration.

Storm's sparse builder explores a program one state at a time and evaluates every command's
guard in every state: about 10 us a state for the compact spells model (47 commands,
656k states: 6-7 s a point). This builder reads the same program -- the commands, guards,
updates and labels Storm parsed (its expression trees, formulas and constants already
substituted), the reward items from the model text with Storm's expression parser -- and
explores it a breadth-first level at a time. Each expression is evaluated once on the grid
of the variables it reads (a few hundred to a few ten thousand values) and then looked up
per state, so a level costs a few hundred array operations whatever its size.

Semantics are Storm's (and PRISM's for the DTMCs it accepts): synchronised commands
multiply their probabilities in module order, branches of probability zero are not taken
(Storm does not explore them), equal successors are summed. States are numbered in the
order this search meets them (Storm's numbering may differ: the tests match states by their
valuations; values do not depend on it beyond the order of float sums). Anything outside what is read here -- a state
with no or several enabled choices, an update out of its variable's range, an ``init``
block, an operator not listed, a grid too large to index -- raises :class:`NotBuilt` and
the caller builds with Storm. tests/engines/test_direct_build.py compares the result with
Storm's build (states by their valuations, every matrix entry, label and reward) on both
fatigue representations and on small programs for each of those cases.
"""

from __future__ import annotations

__all__ = ["DIRECT_FROM", "NotBuilt", "build", "build_program", "reward_items", "worthwhile"]

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.sparse as sp

from generator.engines.batched.arrays import ModelArrays
from generator.engines.batched.direct_program import (
    TABLE_LIMIT,
    Evaluator,
    NotBuilt,
    Var,
    grid_of,
    literal,
    names_of,
    program_variables,
    reward_items,
)

KEY_LIMIT = 1 << 26
"""Largest product of the variables' ranges indexed by a dense array (4 bytes per value)."""

DIRECT_FROM = 1 << 21
"""Programs whose variables span fewer valuations are left to Storm: its build of the compact
levels model (155k valuations, 7k states) takes 0.07 s, this builder's set-up alone 0.2 s;
the compact spells model spans 22 M valuations (656k states: Storm 5-7.5 s, this 1-1.6 s)."""


@dataclass(frozen=True)
class _Table:
    """One module's commands of one action. ``count`` (enabled commands) and ``which`` (the
    enabled one) are tabulated on the grid of the variables the guards read (``axes``:
    column, stride). Updates are tabulated too where the grid of everything the commands
    read and write is small (``full`` its axes): per update slot j (the j-th update of the
    enabled command) its probability (0 past the command's last update) and the change it
    makes to the state's key (``dkeys``), with ``overflow`` where an update of positive
    probability leaves a variable's range; otherwise each command's expressions are
    evaluated on the states that enable it."""

    axes: tuple[tuple[int, int], ...]
    count: np.ndarray
    which: np.ndarray
    slots: int
    written: tuple[int, ...]
    commands: tuple[tuple[tuple[Any, tuple[tuple[int, Any], ...]], ...], ...]
    full: tuple[tuple[int, int], ...] | None = None
    probs: np.ndarray | None = None  # (slots, grid)
    dkeys: np.ndarray | None = None  # (slots, grid)
    overflow: np.ndarray | None = None  # grid; None: nowhere

    @staticmethod
    def index(axes: tuple[tuple[int, int], ...], off: np.ndarray) -> np.ndarray:
        """Grid positions of states given as offsets from the lower bounds (n x variables)."""
        c, stride = axes[0] if axes else (0, 0)
        idx = off[:, c] * stride
        for c, stride in axes[1:]:
            idx += off[:, c] * stride
        return idx

    def branches(
        self, ev: Evaluator, states: np.ndarray, off: np.ndarray, space: _Space
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per state (rows of ``states``, which enable this action): the slots'
        probabilities and key changes (m x slots each)."""
        if self.full is not None:
            assert self.probs is not None and self.dkeys is not None
            at = self.index(self.full, off)
            if self.overflow is not None and self.overflow[at].any():
                raise NotBuilt(f"an update takes {space.names[self.written[0]]!r} or another variable out of its range")
            return self.probs[:, at].T, self.dkeys[:, at].T
        m = len(states)
        probs = np.zeros((m, self.slots))
        delta = np.zeros((m, self.slots), dtype=np.int64)
        which = self.which[self.index(self.axes, off)]
        for ci, ups in enumerate(self.commands):
            sel = np.flatnonzero(which == ci) if len(self.commands) > 1 else np.arange(m)
            if not len(sel):
                continue
            cols = {name: states[sel, i] for i, name in enumerate(space.names)}
            for j, (pe, asg) in enumerate(ups):
                pr = ev(pe, cols, len(sel))
                probs[sel, j] = pr
                for c, e in asg:
                    v = ev(e, cols, len(sel))
                    if np.any(((v < space.lo[c]) | (v > space.hi[c])) & (pr != 0)):
                        raise NotBuilt(f"an update takes {space.names[c]!r} out of its range")
                    delta[sel, j] += (v - states[sel, c]) * space.strides[c]
        return probs, delta


@dataclass(frozen=True)
class _Space:
    """The state variables in order: names, ranges and the strides of the key (row-major)."""

    names: tuple[str, ...]
    lo: np.ndarray
    hi: np.ndarray
    strides: np.ndarray


def _table(ev: Evaluator, commands: list[Any], variables: Sequence[Var], space: _Space) -> _Table:
    col = {v.name: i for i, v in enumerate(variables)}
    ups = [
        (
            c.guard_expression,
            [(u.probability_expression, [(a.variable.name, a.expression) for a in u.assignments]) for u in c.updates],
        )
        for c in commands
    ]
    reads = set().union(*(names_of(g) for g, _ in ups))
    used = set(reads)
    for _, us in ups:
        for pe, asg in us:
            used |= names_of(pe)
            for var, e in asg:
                used |= {var} | names_of(e)
    missing = sorted(used - set(col))
    if missing:
        raise NotBuilt(f"{missing[0]!r} is not a state variable")
    order = col.__getitem__
    gvs = [variables[col[n]] for n in sorted(reads, key=order)]
    size, strides, grid = grid_of(gvs)
    if size > TABLE_LIMIT:
        raise NotBuilt(f"the guards of a module read {size} valuations, more than {TABLE_LIMIT} tabulated")
    count = np.zeros(size, dtype=np.int64)
    which = np.full(size, -1, dtype=np.int64)
    for ci, (guard, _) in enumerate(ups):
        g = np.asarray(ev(guard, grid, size), dtype=bool)
        count += g
        which = np.where(g, ci, which)
    axes = tuple((col[v.name], st) for v, st in zip(gvs, strides))
    slots = max(len(us) for _, us in ups)
    written = tuple(sorted({col[var] for _, us in ups for _, asg in us for var, _ in asg}))
    commands = tuple(tuple((pe, tuple((col[var], e) for var, e in asg)) for pe, asg in us) for _, us in ups)
    base = _Table(axes, count, which, slots, written, commands)
    fvs = [variables[col[n]] for n in sorted(used, key=order)]
    if math.prod(v.size for v in fvs) > TABLE_LIMIT:
        return base
    fsize, fstrides, fgrid = grid_of(fvs)
    probs = np.zeros((slots, fsize))
    dkeys = np.zeros((slots, fsize), dtype=np.int64)
    overflow = np.zeros(fsize, dtype=bool)
    guards = [np.asarray(ev(guard, fgrid, fsize), dtype=bool) for guard, _ in ups]
    one = np.sum(guards, axis=0) == 1  # exactly one command enabled
    for g, (_, us) in zip(guards, ups):
        for j, (pe, asg) in enumerate(us):
            pr = np.where(g, ev(pe, fgrid, fsize), 0.0)
            probs[j] += pr
            for var, e in asg:
                c = col[var]
                v = np.asarray(ev(e, fgrid, fsize))
                overflow |= g & one & (pr != 0) & ((v < space.lo[c]) | (v > space.hi[c]))
                dkeys[j] += np.where(g, (v - fgrid[var]) * space.strides[c], 0)
    full = tuple((col[v.name], st) for v, st in zip(fvs, fstrides))
    return dataclasses.replace(base, full=full, probs=probs, dkeys=dkeys, overflow=overflow if overflow.any() else None)


def _choices(prog: Any, ev: Evaluator, variables: Sequence[Var], space: _Space) -> list[tuple[str, list[_Table]]]:
    """The program's choices: each unlabelled command alone, and per action the tables of the
    modules that synchronise on it (in module order)."""
    out: list[tuple[str, list[_Table]]] = []
    labelled: dict[str, list[_Table]] = {}
    for m in prog.modules:
        per: dict[str, list[Any]] = {}
        for c in m.commands:
            if c.is_labeled:
                per.setdefault(c.action_name, []).append(c)
            else:
                out.append(("", [_table(ev, [c], variables, space)]))
        for a, cs in per.items():
            labelled.setdefault(a, []).append(_table(ev, cs, variables, space))
    for a, tables in labelled.items():
        seen: set[int] = set()
        for t in tables:
            if seen & set(t.written):
                raise NotBuilt(f"two modules synchronising on [{a}] assign {space.names[min(seen & set(t.written))]!r}")
            seen |= set(t.written)
    return out + list(labelled.items())


def _successors(
    ev: Evaluator, choices: Sequence[tuple[str, list[_Table]]], frontier: np.ndarray, keys: np.ndarray, space: _Space
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every branch out of the frontier's states (valuations n x variables, and their keys:
    positions in the grid of all variables): source index, target key, probability, choice
    code; sorted by source."""
    n = len(frontier)
    off = frontier - space.lo
    enabled = np.zeros(n, dtype=np.int64)
    picked = []
    for code, (action, tables) in enumerate(choices):
        counts = [t.count[t.index(t.axes, off)] for t in tables]
        on = counts[0] >= 1
        for c in counts[1:]:
            on &= c >= 1
        if any(np.any(c[on] > 1) for c in counts):
            raise NotBuilt(f"two commands of one module enabled together for [{action}]")
        enabled += on
        if on.any():
            picked.append((code, tables, np.flatnonzero(on)))
    if np.any(enabled != 1):
        raise NotBuilt(
            "a deadlock state (no command enabled)"
            if np.any(enabled == 0)
            else "a state with several enabled choices (PRISM would pick uniformly)"
        )
    out_src, out_key, out_p, out_c = [], [], [], []
    for code, tables, rows in picked:
        m = len(rows)
        states, soff = (frontier, off) if m == n else (frontier[rows], off[rows])
        key = keys[rows][:, None]
        pr = np.ones((m, 1))
        for t in tables:
            probs, delta = t.branches(ev, states, soff, space)
            pr = (pr[:, :, None] * probs[:, None, :]).reshape(m, -1)
            key = (key[:, :, None] + delta[:, None, :]).reshape(m, -1)
        keep = pr != 0
        out_src.append(np.broadcast_to(rows[:, None], keep.shape)[keep])
        out_key.append(key[keep])
        out_p.append(pr[keep])
        out_c.append(np.full(len(out_src[-1]), code, dtype=np.int64))
    if len(picked) == 1:
        return out_src[0], out_key[0], out_p[0], out_c[0]
    src, key, p, c = (np.concatenate(x) for x in (out_src, out_key, out_p, out_c))
    order = np.argsort(src, kind="stable")
    return src[order], key[order], p[order], c[order]


def _sum_table(
    ev: Evaluator,
    items: Sequence[tuple[Any, Any]],
    variables: Sequence[Var],
    env: Mapping[str, np.ndarray],
    n: int,
    memo: dict[tuple[str, ...], np.ndarray],
) -> np.ndarray:
    """Per state, the sum of the values of the items whose guard holds (in item order, as
    Storm adds them), tabulated on the grid of the variables the items read when it is small."""
    out = np.zeros(n)
    if not items:
        return out
    used = set().union(*(names_of(g) | names_of(v) for g, v in items))
    col = {v.name: i for i, v in enumerate(variables)}
    vs = [variables[col[u]] for u in sorted(used, key=col.__getitem__)]
    size = math.prod(v.size for v in vs)
    if size > TABLE_LIMIT:
        for g, v in items:
            out += np.where(np.asarray(ev(g, env, n), dtype=bool), np.asarray(ev(v, env, n), dtype=float), 0.0)
        return out
    size, strides, grid = grid_of(vs)
    table = np.zeros(size)
    for g, v in items:
        table += np.where(np.asarray(ev(g, grid, size), dtype=bool), np.asarray(ev(v, grid, size), dtype=float), 0.0)
    key = tuple(v.name for v in vs)
    if key not in memo:  # the states' positions on this grid, shared by the structures that read it
        idx = np.zeros(n, dtype=np.int64)
        for v, st in zip(vs, strides):
            idx += (env[v.name] - v.lo) * st
        memo[key] = idx
    return table[memo[key]]


def _state_actions(rows: np.ndarray, acts: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, -1, dtype=np.int64)
    out[rows] = acts
    return out


# --- exploration ------------------------------------------------------------------------------


def worthwhile(prog: Any, least: int = DIRECT_FROM) -> bool:
    """Whether the program's variables span at least ``least`` valuations (DIRECT_FROM: where
    this builder beats Storm's). Read before constants are substituted (a few ms less per
    point than substituting first): a range that names a constant (``r : [0..N]``) counts
    as not worthwhile, and Storm builds that model."""
    try:
        return math.prod(v.size for v in program_variables(prog, literal)) >= least
    except (NotBuilt, RuntimeError):
        return False


def build_program(stormpy: Any, prog: Any, text: str, atoms: Mapping[str, Any]) -> ModelArrays:
    """:func:`build` of an instantiated program as parsed from ``text`` (its model file):
    formulas and constants substituted, reward items read from the text."""
    plain = prog.substitute_formulas().substitute_constants()
    return build(stormpy, plain, atoms, reward_items(stormpy, plain, text))


def build(
    stormpy: Any,
    prog: Any,
    atoms: Mapping[str, Any],
    rewards: Mapping[str, Sequence[tuple[str | None, Any, Any]]],
) -> ModelArrays:
    """The DTMC of an instantiated program (constants substituted) as arrays: the matrix,
    the initial state, the program's labels and ``atoms`` (label name -> Storm expression),
    each reward structure's step and state rewards."""
    if prog.has_initial_states_expression:
        raise NotBuilt("an init ... endinit block")
    variables = program_variables(prog, literal)
    by_name = {v.name: v for v in variables}
    if len(by_name) != len(variables):
        raise NotBuilt("two variables of one name")
    size = math.prod(v.size for v in variables)
    if size > KEY_LIMIT:
        raise NotBuilt(f"{size} valuations, more than {KEY_LIMIT} indexed")
    names = [v.name for v in variables]
    lo = np.array([v.lo for v in variables], dtype=np.int64)
    hi = np.array([v.hi for v in variables], dtype=np.int64)
    strides = np.array([math.prod(v.size for v in variables[i + 1 :]) for i in range(len(variables))], dtype=np.int64)
    space = _Space(tuple(names), lo, hi, strides)
    ev = Evaluator(stormpy, by_name)
    choices = _choices(prog, ev, variables, space)
    seen = np.full(size, -1, dtype=np.int32)  # key -> state number
    frontier = np.array([[v.init for v in variables]], dtype=np.int64)
    fkeys = (frontier - lo) @ strides
    seen[fkeys[0]] = 0
    states, rows, cols, probs, acts = [frontier], [], [], [], []
    count, start = 1, 0
    while len(frontier):
        src, keys, pr, act = _successors(ev, choices, frontier, fkeys, space)
        ids = seen[keys]
        new = ids < 0
        fresh, fkeys = frontier[:0], keys[:0]
        if new.any():
            nk, first = np.unique(keys[new], return_index=True)
            fkeys = nk[np.argsort(first, kind="stable")]  # numbered in the order first met
            seen[fkeys] = np.arange(count, count + len(fkeys), dtype=np.int32)
            fresh = np.stack([fkeys // st % (h - low + 1) + low for st, low, h in zip(strides, lo, hi)], axis=1)
            states.append(fresh)
            count += len(fkeys)
            ids = seen[keys]
        rows.append(src + start)
        cols.append(ids)
        probs.append(pr)
        acts.append(act)
        start += len(frontier)
        frontier = fresh
    r = np.concatenate(rows)  # sorted: each level's sources in order, levels in order
    data = np.concatenate(probs)
    if not np.all(np.isfinite(data) & (data > 0) & (data <= 1)):
        raise NotBuilt("a probability outside (0, 1] or not a number")
    indptr = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(np.bincount(r, minlength=count), out=indptr[1:])
    matrix = sp.csr_matrix((data, np.concatenate(cols), indptr), shape=(count, count))
    matrix.sum_duplicates()  # sorts each row's columns too
    every = np.concatenate(states)
    env = {name: every[:, i] for i, name in enumerate(names)}
    action = _state_actions(r, np.concatenate(acts), count)
    labels: dict[str, np.ndarray] = {"deadlock": np.zeros(count, dtype=bool)}
    for lab in prog.labels:
        labels[lab.name] = np.asarray(ev(lab.expression, env, count), dtype=bool)
    # a property's atom may name the program's constants (trust >= K): their values
    consts = {c.expression_variable: c.definition for c in prog.constants if c.defined}
    for name, e in atoms.items():
        labels[name] = np.asarray(ev(e.substitute(consts) if consts else e, env, count), dtype=bool)
    action_names = np.array([a for a, _ in choices] + [None], dtype=object)
    step: dict[str, np.ndarray] = {}
    state: dict[str, np.ndarray | None] = {}
    memo: dict[tuple[str, ...], np.ndarray] = {}
    for name, items in rewards.items():
        plain = [(g, v) for a, g, v in items if a is None]
        s = _sum_table(ev, plain, variables, env, count, memo)
        a = np.zeros(count)
        for act_name in sorted({a for a, _, _ in items if a is not None}):
            mine = [(g, v) for a, g, v in items if a == act_name]
            a += np.where(action_names[action] == act_name, _sum_table(ev, mine, variables, env, count, memo), 0.0)
        step[name] = s + a
        state[name] = s if plain else None
    return ModelArrays(matrix, 0, labels, step, state, matrix.T.tocsr())
