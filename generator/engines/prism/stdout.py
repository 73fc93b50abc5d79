"""PRISM's log (stdout): property list, per-property blocks (model/property constants,
result, error, time), model sizes, warnings and fatal errors. Pure; tested on recorded
PRISM output."""

from __future__ import annotations

__all__ = [
    "ModelInfo",
    "PrismStdout",
    "StdoutBlock",
    "constants_close",
    "constants_match",
    "normalised_text",
    "parse_prism_stdout",
]

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from generator.engines.prism.results import PrismValue, parse_prism_value
from generator.props import pctl
from generator.props.constants import parse_value
from generator.tolerances import same_float

# --- stdout ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StdoutBlock:
    """One property check (or simulation) in PRISM's log."""

    index: int | None  # 1-based index into the property list
    text: str | None  # header text (None: an error printed without a header)
    mode: str  # "check" | "simulate"
    model_constants: tuple[tuple[str, str], ...] | None  # None: unknown (header-less error)
    property_constants: tuple[tuple[str, str], ...]
    result: PrismValue | None
    bounds: tuple[float, float] | None  # POMDP "Result bounds: [a,b]" (as printed)
    error: str | None
    seconds: float | None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class ModelInfo:
    model_constants: tuple[tuple[str, str], ...]
    type: str | None
    states: int | None
    initial: int | None
    transitions: int | None
    choices: int | None
    observations: int | None
    build_seconds: float | None


@dataclass(frozen=True)
class PrismStdout:
    version: str | None
    command: str | None
    model_type: str | None
    properties: tuple[str, ...]
    blocks: tuple[StdoutBlock, ...]
    models: tuple[ModelInfo, ...]
    errors: tuple[str, ...]  # errors not tied to a property (fatal ones)
    warnings: tuple[str, ...]


def normalised_text(text: str) -> str:
    return re.sub(r"\s+", "", pctl.split_name(text.strip())[1])


def _pairs(text: str) -> tuple[tuple[str, str], ...]:
    out = []
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if eq:
            out.append((name.strip(), value.strip()))
    return tuple(out)


@dataclass
class _Open:  # mutable while parsing
    index: int | None
    text: str | None
    mode: str
    model_constants: tuple[tuple[str, str], ...] | None
    property_constants: tuple[tuple[str, str], ...] = ()
    result: PrismValue | None = None
    bounds: tuple[float, float] | None = None
    error: str | None = None
    seconds: float | None = None
    warnings: list[str] = field(default_factory=list)

    def freeze(self) -> StdoutBlock:
        # a block with a header always has known model constants (none printed = none)
        consts = self.model_constants if self.model_constants is not None or self.text is None else ()
        return StdoutBlock(
            index=self.index,
            text=self.text,
            mode=self.mode,
            model_constants=consts,
            property_constants=self.property_constants,
            result=self.result,
            bounds=self.bounds,
            error=self.error,
            seconds=self.seconds,
            warnings=tuple(self.warnings),
        )


@dataclass
class _OpenModel:
    model_constants: tuple[tuple[str, str], ...]
    type: str | None = None
    states: int | None = None
    initial: int | None = None
    transitions: int | None = None
    choices: int | None = None
    observations: int | None = None
    build_seconds: float | None = None


def parse_prism_stdout(text: str, *, exit_code: int = 0) -> PrismStdout:
    """Parse PRISM's log. With a non-zero ``exit_code`` the last ``Error:`` is fatal (global);
    with exit code 0 every ``Error:`` belongs to a property: the open one, or, when PRISM
    printed none (e.g. simulation method errors), the next property in order."""
    lines = text.splitlines()
    version = command = model_type = None
    properties: list[str] = []
    blocks: list[_Open] = []
    models: list[_OpenModel] = []
    errors: list[str] = []
    warnings: list[str] = []
    current: _Open | None = None
    model: _OpenModel | None = None
    model_constants: tuple[tuple[str, str], ...] = ()
    last_done = 0
    in_list = False
    error_lines = [i for i, ln in enumerate(lines) if ln.startswith("Error:")]
    fatal_line = error_lines[-1] if exit_code != 0 and error_lines else None

    def find_index(header: str) -> int | None:
        if not properties:
            return None
        n = len(properties)
        for k in range(n):
            j = (last_done + k) % n  # start after the last finished property, cyclically
            if normalised_text(properties[j]) == normalised_text(header):
                return j + 1
        return None

    for i, line in enumerate(lines):
        s = line.strip()
        if in_list:
            m = re.match(r"^\((\d+)\)\s+(.*)$", s)
            if m:
                properties.append(m.group(2))
                continue
            in_list = False
        if s.startswith("Version:") and version is None:
            version = s.partition(":")[2].strip()
        elif s.startswith("Command line:") and command is None:
            command = s.partition(":")[2].strip()
        elif re.match(r"^\d+ propert(y|ies):$", s):
            in_list = True
        elif s.startswith("Model checking:") or s.startswith("Simulating:"):
            header = s.partition(":")[2].strip()
            current = _Open(
                index=find_index(header),
                text=header,
                mode="simulate" if s.startswith("Simulating") else "check",
                model_constants=None,
            )
            blocks.append(current)
        elif s.startswith("Model constants:"):
            model_constants = _pairs(s.partition(":")[2])
            if (
                current is not None
                and current.result is None
                and current.error is None
                and current.model_constants is None
            ):
                current.model_constants = model_constants
        elif s.startswith("Property constants:") and current is not None:
            current.property_constants = _pairs(s.partition(":")[2])
        elif s.startswith("Building model"):
            model = _OpenModel(model_constants=model_constants)
            models.append(model)
        elif s.startswith("Type:"):
            t = s.partition(":")[2].strip()
            if model is not None and model.type is None:
                model.type = t
            elif model_type is None:
                model_type = t
        elif s.startswith("States:") and model is not None:
            m = re.match(r"States:\s+(\d+)(?:\s+\((\d+) initial\))?", s)
            if m:
                model.states = int(m.group(1))
                model.initial = int(m.group(2)) if m.group(2) else None
        elif s.startswith("Transitions:") and model is not None:
            model.transitions = int(s.split()[1])
        elif s.startswith("Choices:") and model is not None:
            model.choices = int(s.split()[1])
        elif s.startswith("Obs/unobs:") and model is not None:
            model.observations = int(s.split()[1].split("/")[0])
        elif s.startswith("Time for model construction:") and model is not None:
            model.build_seconds = float(s.split(":")[1].split()[0])
        elif s.startswith("Time for model checking:") and current is not None:
            current.seconds = float(s.split(":")[1].split()[0])
        elif s.startswith("Result bounds:") and current is not None:
            m = re.search(r"\[([^,\]]+),([^\]]+)\]", s)
            if m:
                current.bounds = (float(m.group(1)), float(m.group(2)))
        elif s.startswith("Result:") and current is not None and current.result is None:
            current.result = parse_prism_value(s.partition(":")[2])
            last_done = current.index or last_done
            current = None
        elif s.startswith("Warning:"):
            w = s.partition(":")[2].strip()
            if current is not None:
                current.warnings.append(w)
            if w not in warnings:
                warnings.append(w)
        elif s.startswith("Error:"):
            msg = s.partition(":")[2].strip()
            if i == fatal_line:
                errors.append(msg)
            elif current is not None and current.result is None and current.error is None:
                current.error = msg
                last_done = current.index or last_done
                current = None
            elif properties:
                index = last_done % len(properties) + 1
                wrapped = index <= last_done
                blocks.append(
                    _Open(
                        index=index,
                        text=None,
                        mode=blocks[-1].mode if blocks else "check",
                        model_constants=None if wrapped else model_constants,
                        error=msg,
                    )
                )
                last_done = index
            else:
                errors.append(msg)
    return PrismStdout(
        version=version,
        command=command,
        model_type=model_type,
        properties=tuple(properties),
        blocks=tuple(b.freeze() for b in blocks),
        models=tuple(
            ModelInfo(
                model_constants=m.model_constants,
                type=m.type,
                states=m.states,
                initial=m.initial,
                transitions=m.transitions,
                choices=m.choices,
                observations=m.observations,
                build_seconds=m.build_seconds,
            )
            for m in models
        ),
        errors=tuple(errors),
        warnings=tuple(warnings),
    )


# --- constant values as PRISM prints them ---------------------------------------------------


def constants_close(a: object, b: object) -> bool:
    """Constant values as PRISM prints them (doubles such as 0.30000000000000004) vs ours."""
    try:
        va = parse_value(a) if isinstance(a, str) else a
        vb = parse_value(b) if isinstance(b, str) else b
    except ValueError:
        return str(a) == str(b)
    if isinstance(va, bool) or isinstance(vb, bool):
        return va is vb or (isinstance(va, bool) and isinstance(vb, bool) and va == vb)
    fa, fb = float(va), float(vb)  # type: ignore[arg-type]
    return same_float(fa, fb)


def constants_match(pairs: Sequence[tuple[str, str]], binding: Mapping[str, object]) -> bool:
    return all(name in binding and constants_close(value, binding[name]) for name, value in pairs)
