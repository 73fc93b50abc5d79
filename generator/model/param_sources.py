"""Where each value of a parameter file is declared and where it comes from, read from its
source comments: the report's parameter table (pipeline/report/tables.parameter_frame) and
``hrc calibrate``'s refusal to free a value the paper states (issue 17) both read it here.

The parameter files say where each value comes from in a comment (paper.toml's header:
``[paper]``, ``[sheng]``, ``[chosen]``; a calibrated file adds ``[fitted]``). A value's tags
are those of the comment on its line; on an inline table (``p_success = { nrm = .., cpx =
.. }  # [paper] cpx 0.80 (Sec. 5.2); nrm [chosen]``) each entry takes the tags of the
``;``-separated parts that name it; a line without a tag takes its section's (the comment
block directly above the header, or a comment on the header line; a dotted section without
either continues its sibling's: ``[rewards.time.cpx]`` after ``# Table 1 ... [paper]`` and
``[rewards.time.nrm]``). Multi-line arrays are read to their closing bracket.

The reader fails closed: :func:`unread_keys` lists the keys that TOML finds in the file but
this reader did not (unusual syntax), and the calibration refuses to free those too.
"""

from __future__ import annotations

__all__ = ["Source", "TAG", "paper_stated", "sources", "unread_keys"]

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TAG = re.compile(r"\[(paper|sheng|chosen|fitted)\]")
_HEADER = re.compile(r"^\[\[?\s*([A-Za-z_\"'][^\]]*?)\s*\]\]?\s*(?:#\s*(.*))?$")
_KEY = re.compile(r"^([A-Za-z0-9_-]+)\s*=\s*(.*)$")


@dataclass(frozen=True)
class Source:
    line: int
    tags: frozenset[str]
    comment: str
    value: str = ""  # the value as written (a multi-line array joined on one line)
    entry: bool = False  # an entry of an inline table (its table's key has its own Source)


def _split_comment(text: str) -> tuple[str, str]:
    """(value, comment) of a TOML line tail: the first # outside a string starts the comment."""
    quote = ""
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return text[:i].rstrip(), text[i + 1 :].strip()
    return text.rstrip(), ""


def _balance(value: str) -> int:
    depth, quote = 0, ""
    for ch in value:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
    return depth


def sources(params_file: Path) -> dict[str, Source]:
    """Dotted key -> where it is declared and its source tags (see the module docstring)."""
    out: dict[str, Source] = {}
    lines = params_file.read_text().splitlines()
    section, section_tags, block = "", frozenset(), []
    siblings: dict[str, frozenset[str]] = {}  # parent section -> its children's tags
    i = 0
    while i < len(lines):
        n, line = i + 1, lines[i].strip()
        i += 1
        if line.startswith("#"):
            block.append(line)
            continue
        head = _HEADER.match(line)
        if head:
            name = head.group(1).replace('"', "").replace("'", "").replace(" ", "")
            own = {t for c in block + [head.group(2) or ""] for t in TAG.findall(c)}
            parent = name.rpartition(".")[0]
            if own or block or head.group(2) or not parent:
                section_tags = frozenset(own)
                if parent:
                    siblings[parent] = section_tags
            else:  # no comment of its own: continue its siblings' (a dotted section)
                section_tags = siblings.get(parent, frozenset())
            section, block = name, []
            continue
        block = []
        m = _KEY.match(line)
        if not m:
            continue
        key, (value, comment) = m.group(1), _split_comment(m.group(2))
        comments = [comment]
        while _balance(value) > 0 and i < len(lines):  # a multi-line array or table
            more, c = _split_comment(lines[i].strip())
            value, i = value + " " + more, i + 1
            comments.append(c)
        text = "; ".join(c for c in comments if c)
        tags = frozenset(TAG.findall(text)) or section_tags
        dotted = f"{section}.{key}" if section else key
        entries = re.findall(r"([A-Za-z0-9_-]+)\s*=", value) if value.startswith("{") else []
        out[dotted] = Source(n, tags, text, value)
        for sub in entries:
            mine = [g for g in text.split(";") if re.search(rf"\b{re.escape(sub)}\b", g)]
            sub_tags = frozenset(t for g in mine for t in TAG.findall(g)) if mine else tags
            out[f"{dotted}.{sub}"] = Source(n, sub_tags, text, entry=True)
    return out


def paper_stated(params_file: Path) -> dict[str, Source]:
    """The keys whose only tag is ``[paper]``."""
    return {k: s for k, s in sources(params_file).items() if s.tags == {"paper"}}


def _leaves(node: Any, prefix: str = "") -> set[str]:
    """Dotted keys of every value that is not a table (inline tables' entries included)."""
    keys: set[str] = set()
    for k, v in node.items():
        dotted = f"{prefix}.{k}" if prefix else str(k)
        keys |= _leaves(v, dotted) if isinstance(v, dict) else {dotted}
    return keys


def unread_keys(params_file: Path) -> set[str]:
    """Keys TOML finds in the file that :func:`sources` could not place on a line."""
    return _leaves(tomllib.loads(params_file.read_text())) - set(sources(params_file))
