"""The layout's rules, checked on the source (ast, no imports executed):

1. no import cycle between the modules of generator/, counting every import -- function-
   local ones and ``if TYPE_CHECKING:`` ones included;
2. layers import one way only, lowest first: paths/errors/tolerances -> model -> render ->
   props -> engines -> pipeline -> studies -> cli (annotation-only imports may look up);
3. no module over 500 lines (400 before ruff format wrapped calls one argument a line);
4. ``argparse``, ``print(`` and ``sys.exit`` only under generator/cli/;
5. a function-local import says why it is local (a comment on its line or just above it);
6. no module imports another module's private (``_name``) names, and a module others import
   from lists what they take in its ``__all__``.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "generator"
LAYERS = ("model", "render", "props", "engines", "pipeline", "studies", "cli")
BASE = {"generator", "generator.paths", "generator.errors", "generator.tolerances"}
MAX_LINES = 500
# 400 lines as the project wrote them; `ruff format` (line length 120) wraps long calls one
# argument a line and grew generator/ from 24,529 to 29,282 lines (+19 %), the largest module
# from 400 to 480, without adding code: the same bound in formatted lines is 400 * 1.19 ~ 480.


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()


def _type_checking_imports(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                for n in ast.walk(sub):
                    if isinstance(n, (ast.Import, ast.ImportFrom)):
                        lines.add(n.lineno)
    return lines


def _imports(name: str) -> list[tuple[str, int, bool]]:
    """(imported generator module, line, annotation-only) for every import in ``name``."""
    path = MODULES[name]
    tree = ast.parse(path.read_text())
    annotations = _type_checking_imports(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative import
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            subs = [f"{base}.{a.name}" for a in node.names]
            # `from package import submodule` depends on the submodule, not on the
            # package's __init__ (which Python runs for any import below it anyway)
            targets = subs if all(t in MODULES for t in subs) else [base] + subs
        else:
            continue
        for t in targets:
            if t in MODULES and t != name:
                out.append((t, node.lineno, node.lineno in annotations))
    return out


GRAPH = {m: {t for t, _, _ in _imports(m)} for m in MODULES}


def _cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_walker_sees_function_local_and_relative_imports():
    # the walker must not miss the imports the rules are about
    assert ("generator.pipeline.verify", True) in {
        (t, True) for t, _, _ in _imports("generator.cli.verify")
    }  # function-local
    assert "generator.paths" in GRAPH["generator.pipeline.sweep"]


def test_no_import_cycle():
    assert _cycles() == []


def _layer(module: str) -> int:
    if module in BASE:
        return -1
    return LAYERS.index(module.split(".")[1])


def test_layers_import_downwards_only():
    up = [
        f"{m} -> {t} (line {line})"
        for m in MODULES
        for t, line, ann in _imports(m)
        if not ann and _layer(t) > _layer(m)
    ]
    assert up == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_is_too_long(name):
    n = len(MODULES[name].read_text().splitlines())
    assert n <= MAX_LINES, f"{MODULES[name]}: {n} lines (at most {MAX_LINES}; split it by topic)"


_TERMINAL = re.compile(r"\bargparse\b|(?<![\w.])print\(|\bsys\.exit\b")


def test_terminal_code_only_in_cli():
    offenders = []
    for name, path in MODULES.items():
        if name.startswith("generator.cli"):
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if _TERMINAL.search(code):
                offenders.append(f"{path.relative_to(PACKAGE.parent)}:{i}: {line.strip()}")
    assert offenders == []


def _silent_local_imports(path: Path) -> list[str]:
    """Function-local imports without a reason: no comment on the import's line, nor on a
    comment line just above the block of imports (blank lines and ``try:`` allowed) it is in.
    A bare ``# noqa`` is not a reason."""
    src = path.read_text().splitlines()
    tree = ast.parse("\n".join(src))
    in_import: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            in_import.update(range(node.lineno, (node.end_lineno or node.lineno) + 1))

    def reason(line: str) -> bool:
        comment = line.split("#", 1)[1].strip() if "#" in line else ""
        return bool(comment) and not comment.startswith("noqa")

    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            said = any(reason(src[i - 1]) for i in range(node.lineno, (node.end_lineno or node.lineno) + 1))
            j = node.lineno - 1  # 1-based line above the import
            while not said and j >= 1:
                line = src[j - 1].strip()
                if line.startswith("#"):
                    said = reason(line)
                    break
                if not (j in in_import or line == "" or line.startswith("try:")):
                    break
                said = (j in in_import or line.startswith("try:")) and reason(src[j - 1])
                j -= 1
            if not said:
                out.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {src[node.lineno - 1].strip()}")
    return out


def test_function_local_imports_say_why():
    silent = [s for path in MODULES.values() for s in _silent_local_imports(path)]
    assert silent == []


def _private_imports(name: str) -> list[str]:
    """``from generator.x import _y`` of another module's private name (line: text)."""
    tree = ast.parse(MODULES[name].read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("generator") and not node.level:
            for a in node.names:
                if a.name.startswith("_") and not a.name.startswith("__") and node.module != name:
                    out.append(
                        f"{MODULES[name].relative_to(PACKAGE.parent)}:{node.lineno}: {a.name} from {node.module}"
                    )
    return out


def test_no_module_imports_another_modules_private_names():
    # a leading underscore says "not part of this module's interface": a name another module
    # needs is public (and listed in the defining module's __all__ where it has one)
    found = [hit for name in MODULES for hit in _private_imports(name)]
    assert found == [], "\n".join(found)


def _all_names(name: str) -> set[str] | None:
    tree = ast.parse(MODULES[name].read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(x, "id", None) == "__all__" for x in node.targets):
            return set(ast.literal_eval(node.value))
    return None


def test_names_imported_from_a_module_are_in_its_all():
    # a module others import from states its interface: `__all__` lists every name they take
    taken: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module in MODULES and node.module != name and not node.level:
                taken.setdefault(node.module, set()).update(
                    a.name for a in node.names if f"{node.module}.{a.name}" not in MODULES
                )
    problems = []
    for module, names in sorted(taken.items()):
        if not names:  # only submodules were imported from the package
            continue
        listed = _all_names(module)
        if listed is None:
            problems.append(
                f"{MODULES[module].relative_to(PACKAGE.parent)}: no __all__ (others import {sorted(names)})"
            )
        elif names - listed:
            problems.append(f"{MODULES[module].relative_to(PACKAGE.parent)}: __all__ lacks {sorted(names - listed)}")
    assert problems == [], "\n".join(problems)
