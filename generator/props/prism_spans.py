"""Where each node of a parsed PRISM property was written, for code that prints parts of a
property back exactly as the user wrote them (the compact translation's atoms: ``trust = 3``
stays ``trust = 3``). The grammar is :mod:`generator.props.prism_lang`'s; this module only
records, for every grammar rule, the text the rule consumed for the node it returned, so
:func:`generator.props.prism_lang.parse_property` (what ``hrc check`` reads) is untouched."""

from __future__ import annotations

import functools
from typing import Any, Callable

from generator.props.prism_ast import Node
from generator.props.prism_lang import _parse, _Parser  # the one grammar, with positions recorded

__all__ = ["Spans", "parse_property_spans"]

_HELPERS = frozenset({"peek", "at", "take", "expect", "fail", "query_follows"})  # not grammar rules


class Spans:
    """``source(node)``: the node's text as written (spacing, parentheses), for the nodes of
    one parse only (None for any other node)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self._at: dict[int, tuple[Any, int, int]] = {}  # id -> (node kept alive, start, end)

    def add(self, node: Any, start: int, end: int) -> None:
        self._at.setdefault(id(node), (node, start, end))  # innermost rule first: same text

    def source(self, node: Node) -> str | None:
        hit = self._at.get(id(node))
        return self.text[hit[1]:hit[2]] if hit is not None and hit[0] is node else None


class _SpanParser(_Parser):
    def __init__(self, text: str, spans: Spans) -> None:
        super().__init__(text)
        self.spans = spans


def _spanned(rule: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(rule)
    def recorded(self: _SpanParser, *args: Any) -> Any:
        start = self.peek()[2]
        node = rule(self, *args)
        if node is not None and self.i > 0:
            _, value, pos = self.toks[self.i - 1]
            self.spans.add(node, start, pos + len(value))
        return node

    return recorded


for _name, _rule in vars(_Parser).items():
    if callable(_rule) and not _name.startswith("_") and _name not in _HELPERS:
        setattr(_SpanParser, _name, _spanned(_rule))


def parse_property_spans(text: str) -> tuple[Node, Spans]:
    """:func:`generator.props.prism_lang.parse_property`, and where each node was written."""
    spans = Spans(text)
    return _parse(_SpanParser(text, spans)), spans
