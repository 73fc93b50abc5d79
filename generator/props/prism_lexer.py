"""The one tokenizer of PRISM's property language (:mod:`generator.props.prism_lang` parses
its tokens; everything that needs the identifiers or labels of a property text asks here)."""

from __future__ import annotations

import re

from generator.errors import PropertyFileError

__all__ = ["PrismSyntaxError", "identifiers", "tokenize"]


class PrismSyntaxError(PropertyFileError):
    """A property that does not parse; ``column`` is 0-based within the property text."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message)
        self.column = column


_TOKEN = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<str>"[^"]*")
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op><=>|=>|<=|>=|!=|[-+*/!&|=<>?:,()\[\]{}])
""",
    re.X,
)


def tokenize(text: str, strict: bool = True) -> list[tuple[str, str, int]]:
    """(kind, text, position) of each token, ending with ("eof", "", len(text)); kind is num,
    str, ident or op. A character outside the language is an error, or with ``strict=False``
    a token of kind "other" (for code that only looks for identifiers or labels)."""
    out: list[tuple[str, str, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            if strict:
                raise PrismSyntaxError(f"unexpected character {text[pos]!r}", pos)
            out.append(("other", text[pos], pos))
            pos += 1
            continue
        kind = m.lastgroup or ""
        if kind != "ws":
            out.append((kind, m.group(0), pos))
        pos = m.end()
    out.append(("eof", "", len(text)))
    return out


def identifiers(text: str) -> list[str]:
    """The identifiers of a property or expression text in order, outside quoted labels
    (keywords such as ``F`` included); never raises."""
    return [value for kind, value, _ in tokenize(text, strict=False) if kind == "ident"]
