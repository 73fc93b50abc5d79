"""Docs that run: every shell block of README.md and docs/ preceded by the line
``<!-- runnable -->`` is executed from the repository root (``bash -euo pipefail``, a fresh
TMPDIR), so a documented command that breaks fails the suite. The blocks are kept to
seconds each (``--rounds 5``, docs/examples/tutorial.toml); together they take longer than
the fast tier's budget, hence in the slow tier (tests/conftest.py SLOW_TIER)."""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- runnable -->"
_FENCE = re.compile(r"^```(\w*)")


@dataclass(frozen=True)
class Block:
    where: str  # file:line of the fence
    code: str


def runnable_blocks(path: Path) -> list[Block]:
    """The marked blocks of one Markdown file; a marker not followed by a ```sh fence is an
    error (it would otherwise silently run nothing)."""
    lines = path.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        if line.strip() != MARKER:
            continue
        m = _FENCE.match(lines[i + 1]) if i + 1 < len(lines) else None
        if m is None or m.group(1) not in ("sh", "bash"):
            raise AssertionError(f"{path}:{i + 1}: {MARKER} is not followed by a ```sh block")
        end = next((j for j in range(i + 2, len(lines)) if lines[j].startswith("```")), None)
        if end is None:
            raise AssertionError(f"{path}:{i + 2}: unclosed runnable block")
        out.append(Block(f"{path.relative_to(ROOT)}:{i + 2}", "\n".join(lines[i + 2 : end])))
    return out


def all_blocks() -> list[Block]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    return [b for f in files for b in runnable_blocks(f)]


def run_block(block: Block, tmp: Path) -> str | None:
    """None when the block succeeds, else what went wrong (exit code and the output's tail)."""
    env = dict(os.environ, TMPDIR=str(tmp))
    proc = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", block.code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    if proc.returncode == 0:
        return None
    tail = (proc.stdout + proc.stderr).strip().splitlines()[-5:]
    return f"{block.where}: exit {proc.returncode}: " + " | ".join(tail)


def test_every_runnable_block_runs(tmp_path, capsys):
    blocks = all_blocks()
    failures = []
    for k, block in enumerate(blocks):
        work = tmp_path / str(k)
        work.mkdir()
        problem = run_block(block, work)
        if problem:
            failures.append(problem)
    with capsys.disabled():
        print(
            f"\nrunnable docs blocks: {len(blocks)} run, {len(failures)} failed "
            f"({len({b.where.split(':')[0] for b in blocks})} files)"
        )
    assert len(blocks) >= 5, "the README's tutorial alone has three runnable blocks"
    assert not failures, "\n".join(failures)


def test_a_broken_documented_command_fails(tmp_path):
    # the real strategy block of docs/sweeps.md, with one argument broken
    real = next(b for b in all_blocks() if "hrc strategy" in b.code)
    broken = Block(real.where, real.code.replace("--task cpx", "--task nosuch"))
    assert broken.code != real.code
    problem = run_block(broken, tmp_path)
    assert problem is not None and "exit 2" in problem and real.where in problem


def test_a_failing_command_inside_a_pipe_fails(tmp_path):
    # `| tail -1` must not hide the failure of what it reads (pipefail)
    assert run_block(Block("x.md:1", "false | tail -1"), tmp_path) is not None
    assert run_block(Block("x.md:1", "true | tail -1"), tmp_path) is None


def test_a_marker_without_a_shell_block_is_an_error(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(f"{MARKER}\nnot a fence\n")
    with pytest.raises(AssertionError, match="not followed by a ```sh block"):
        runnable_blocks(page)
