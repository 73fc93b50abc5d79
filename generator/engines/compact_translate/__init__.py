"""Exact translation of a property of the full DTMC into one of the compact DTMC.

Why it is exact. The full DTMC counts rounds (``r``); the compact one does not. From the
start, step 0 (``ph=0``) is followed by three steps per round (``ph=1`` act, ``ph=2`` trust,
``ph=3`` update, render/prism.py STEPS_PER_ROUND), so at step s < K = 1 + 3N the full model
is in the compact model's step-s state with ``r = round_of(s)`` (0 for s <= 3, else
(s-1) // 3). From step K on the full model sits in its "end" state forever: the compact
step-K state except ``task`` (the full model keeps the last round's task, the compact one
draws the next) and with ``r = N``. Hence, for state formulas over any model variable:

* an atom on ``r`` (``r<10``, ``r>=N-5``, the label "end" = ``r=N``) is a set of rounds, i.e.
  a window of steps: ``F (r<10 & phi)`` == ``F<=30 phi``; the window of the end round is
  clamped to step K (the state no longer changes);
* unbounded F, G, U are bounded by K; ``G phi`` == 1 - ``F !phi`` (a complement: the
  result is 1 - value, bounds flip); X is the step window [1,1];
* a formula evaluated at step K (the end state) must not mention ``task``;
* ``C<=k`` == ``C<=min(k,K)`` for rewards that are the same in both forms, do not mention r
  and are zero in the end state; ``I=k`` (k < K) is the same; ``R[F target]`` for a target
  that first holds at step s0 on every path (``F "end"``: s0 = K) is ``C<=s0``; the
  "instant" rewards trust_end/fatigue_end (collected at step K-1 in the full model, state
  rewards ``ph=1`` in the compact one) become ``I=K`` or 0 (``C<=0``);
* a nested P/R operator is the same number in both forms at step s when its path formula
  looks at most B steps ahead and s + B < K (the B steps stay before the end); it must not
  mention r.

Anything else (LTL, filters, a reward to a target that is not reached on every path, a
target whose rounds form several windows, ...) returns ``None``: the caller checks it on the
full model. The rules are tested property by property against the full model in exact
arithmetic (tests/engines/test_compact.py). The package: ``fragment`` (the property read
by PRISM's grammar, :mod:`generator.props.prism_lang`, normalised into the fragment, and
printed back; :class:`Untranslatable` outside it), ``facts`` (what is read from the model
texts), ``translate`` (the rules); the round counter and the instant rewards are facts of
the template (:mod:`generator.render.prism`).
"""

from __future__ import annotations

from generator.engines.compact_translate.fragment import Untranslatable
from generator.render.prism import INSTANT_REWARDS, ROUND_VAR
from generator.engines.compact_translate.facts import ModelFacts, model_facts, reward_blocks
from generator.engines.compact_translate.translate import Translation, explain_property, translate_property

__all__ = [
    "INSTANT_REWARDS",
    "ModelFacts",
    "ROUND_VAR",
    "Translation",
    "Untranslatable",
    "explain_property",
    "model_facts",
    "reward_blocks",
    "translate_property",
]
