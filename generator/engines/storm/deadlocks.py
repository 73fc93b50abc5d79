"""State rewards in deadlock states, as PRISM gives them: Storm 2.0.0 gives them zero.

PRISM fixes a deadlock (a state where no command is enabled) with a self-loop and keeps the
state's rewards: ``rewards "r" true : 1; endrewards`` is 1 there. Storm's builder adds the
same self-loop but writes a *zero* state reward for every deadlock state, so each reward
query that sees such a state is wrong: on ``peer2peer4_4.sm`` (the state where every client
has every block is a deadlock) ``R=? [ I=1.1 ]`` is 0.0292 in Storm and 0.9975 in PRISM
(P(all done by 1.1) = 0.968); on a two-state DTMC whose second state is a deadlock,
``R=? [ I=5 ]`` with reward 1 everywhere is 0.03125 in Storm and 1.0 in PRISM.

Here the state-reward items ``guard : value;`` of every reward structure are read from the
model text (with its formulas and the run's constants), evaluated exactly at each deadlock
state's variable values, summed as PRISM sums them, and written into the built model's
reward vectors (``set_state_reward``) before any property is checked. A value that cannot
be evaluated (a parameter, a function this module does not know) is not guessed: the
caller gets the reason and the reward properties become errors.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from fractions import Fraction
from typing import Any

from generator.props.prism_lang import Node, PrismSyntaxError, parse_expression
from generator.props.results import evaluate_constant_expression
from generator.render.normalise import mask_comments_and_strings


class DeadlockRewardError(Exception):
    """A deadlock state's reward cannot be computed here (the reason is the message)."""


def _items(body: str) -> list[tuple[str, str]]:
    """(guard, value) of the state-reward items of one ``rewards`` block (transition items skipped)."""
    out = []
    for piece in body.split(";"):
        s = piece.strip()
        if not s or s.startswith("["):
            continue
        guard, colon, value = s.partition(":")
        if not colon:
            raise DeadlockRewardError(f"cannot read the reward item {s!r}")
        out.append((guard.strip(), value.strip()))
    return out


def reward_items(text: str) -> dict[str, list[tuple[Node, Node]]]:
    """Reward structure name ("" when unnamed) -> its state-reward items, parsed."""
    masked = mask_comments_and_strings(text)
    out: dict[str, list[tuple[Node, Node]]] = {}
    for m in re.finditer(r"\brewards\b(\s*\"[^\"]*\")?(.*?)\bendrewards\b", masked, re.S):
        name = text[m.start(1) : m.end(1)].strip().strip('"') if m.group(1) else ""
        try:
            out[name] = [(parse_expression(g), parse_expression(v)) for g, v in _items(m.group(2))]
        except PrismSyntaxError as exc:
            raise DeadlockRewardError(f'cannot read reward structure "{name}": {exc}') from None
    return out


def formulas(text: str) -> dict[str, Node]:
    masked = mask_comments_and_strings(text)
    out: dict[str, Node] = {}
    for m in re.finditer(r"\bformula\s+([A-Za-z_][A-Za-z0-9_]*)\s*=(.*?);", masked, re.S):
        try:
            out[m.group(1)] = parse_expression(m.group(2).strip())
        except PrismSyntaxError as exc:
            raise DeadlockRewardError(f"cannot read formula {m.group(1)}: {exc}") from None
    return out


class _Scope(Mapping[str, object]):
    """Variables of one state, the run's constants, and the model's formulas (evaluated on demand)."""

    def __init__(self, values: Mapping[str, object], forms: Mapping[str, Node]) -> None:
        self.values = dict(values)
        self.forms = forms

    def __getitem__(self, name: str) -> object:
        if name not in self.values:
            if name not in self.forms:
                raise KeyError(name)
            self.values[name] = evaluate_constant_expression(self.forms[name], self)
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self.values or name in self.forms

    def __iter__(self) -> Any:
        return iter({**dict.fromkeys(self.forms), **self.values})

    def __len__(self) -> int:
        return len(set(self.values) | set(self.forms))


def state_reward(items: list[tuple[Node, Node]], scope: Mapping[str, object]) -> Fraction | float:
    """PRISM's state reward: the sum of the values of the items whose guard holds."""
    total: Fraction | float = Fraction(0)
    for guard, value in items:
        try:
            if evaluate_constant_expression(guard, scope):
                v = evaluate_constant_expression(value, scope)
                if isinstance(v, bool):
                    raise DeadlockRewardError("a reward value is Boolean")
                total += v
        except (KeyError, ValueError, ZeroDivisionError) as exc:
            raise DeadlockRewardError(f"cannot evaluate a reward item in a deadlock state: {exc}") from None
    return total


def deadlock_states(built: Any) -> list[int]:
    if "deadlock" not in built.labeling.get_labels():
        return []
    return sorted(int(s) for s in built.labeling.get_states("deadlock"))


def needs_fix(built: Any) -> bool:
    """The build has deadlock states and a reward structure with state rewards."""
    if not deadlock_states(built):
        return False
    return any(built.reward_models[n].has_state_rewards for n in built.reward_models)


def refusal(built: Any) -> str | None:
    """Why reward values of a build that is not fixed here would be wrong (None: they are not)."""
    if not needs_fix(built):
        return None
    return (
        f"{len(deadlock_states(built))} deadlock state(s) with state rewards, which Storm's builder sets "
        "to 0 (PRISM keeps them); this check path does not restore them"
    )


def fix_rewards(
    stormpy: Any,
    built: Any,
    model_text: str,
    constants: Mapping[str, object],
    valuations: list[dict[str, object]],
    *,
    exact: bool,
) -> tuple[Any, int]:
    """(the model with PRISM's state rewards in its deadlock states, how many values were set).

    Storm's reward models are copies when read from a model, so the model is put together
    again from its parts (matrix, labels, rates, observations, valuations) with the new ones."""
    items = reward_items(model_text)
    forms = formulas(model_text)
    changed = 0
    rewards: dict[str, Any] = {}
    for name in built.reward_models:
        rm = built.reward_models[name]  # a copy
        rewards[name] = rm
        if not rm.has_state_rewards:
            continue
        if name not in items:
            raise DeadlockRewardError(f'reward structure "{name}" not found in the model text')
        for s in deadlock_states(built):
            v = state_reward(items[name], _Scope({**constants, **valuations[s]}, forms))
            rm.set_state_reward(s, stormpy.Rational(str(Fraction(v))) if exact else float(v))
            changed += 1
    return _with_rewards(stormpy, built, rewards), changed


def _with_rewards(stormpy: Any, built: Any, rewards: Mapping[str, Any]) -> Any:
    kind = str(built.model_type).split(".")[-1]
    if kind not in ("DTMC", "CTMC", "MDP", "POMDP", "MA"):
        raise DeadlockRewardError(f"a {kind} cannot be put together again here")
    components = stormpy.models.SparseModelComponents(
        transition_matrix=built.transition_matrix,
        state_labeling=built.labeling,
        reward_models=dict(rewards),
        rate_transitions=kind in ("CTMC", "MA"),
        markovian_states=built.markovian_states if kind == "MA" else None,
    )
    if kind in ("CTMC", "MA"):
        components.exit_rates = built.exit_rates
    if kind == "POMDP":
        components.observability_classes = built.observations
        if built.has_observation_valuations():
            components.observation_valuations = built.observation_valuations
    if built.has_state_valuations():
        components.state_valuations = built.state_valuations
    if built.has_choice_labeling():
        components.choice_labeling = built.choice_labeling
    if built.has_choice_origins():
        components.choice_origins = built.choice_origins
    return type(built)(components)
