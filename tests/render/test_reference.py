"""docs/model-reference.md is generated (generator/render/reference.py): it must equal a
fresh render byte for byte, and a template change it does not follow must be caught --
shown on a temporary copy of templates/, never on the real one."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from generator.errors import ModelError
from generator.paths import TEMPLATES
from generator.render.reference import MEANINGS, REFERENCE, declarations, reference_stale, render_reference


@pytest.fixture(scope="module")
def fresh(params) -> str:
    return render_reference(params)


def test_committed_reference_is_fresh(fresh):
    assert REFERENCE.read_bytes() == fresh.encode(), reference_stale(fresh)
    assert reference_stale(fresh) is None


def test_reference_lists_every_declared_name_once(fresh):
    # the rows, read back off the page, are exactly the table of meanings (one row each)
    rows = re.findall(r"^\| `([^`]+)` \|", fresh, re.M)
    assert sorted(rows) == sorted(name for _, name in MEANINGS)
    assert "| `r` | 0 .. N = 100, init 0 |" in fresh  # N resolved from the file
    assert "| `ps_nrm` | double, 0.98 (high); double, 0.9 (low) |" in fresh  # paper.toml's two robots


def test_declarations_of_a_small_model():
    text = (
        "mdp\nconst int K = 4;\nconst double q;\nformula busy = s>0;\nmodule m\n"
        '  s : [0..K] init 1;\nendmodule\nlabel "done" = s=K;\nrewards "cost"\n  true : 1;\nendrewards\n'
    )
    got = [(d.kind, d.name, d.detail) for d in declarations(text)]
    assert got == [
        ("constant", "K", "int, 4"),
        ("constant", "q", "double, open"),
        ("formula", "busy", "formula"),
        ("variable", "s", "0 .. K = 4, init 1"),
        ("label", "done", "s=K"),
        ("reward", "cost", "reward structure"),
    ]


def _copy_templates(tmp_path: Path, old: str, new: str) -> Path:
    copy = tmp_path / "templates"
    shutil.copytree(TEMPLATES, copy)
    model = copy / "hrc.prism.j2"
    text = model.read_text()
    assert re.search(old, text), old
    model.write_text(re.sub(old, new, text))
    return copy


def test_a_renamed_variable_fails_the_render(params, tmp_path):
    templates = _copy_templates(tmp_path, r"\bout\b", "outcome")
    with pytest.raises(
        ModelError,
        match=r"declared without a meaning: variable outcome.*"
        r"meaning of nothing declared: variable out\b",
    ):
        render_reference(params, templates)


def test_a_changed_range_makes_the_committed_page_stale(params, tmp_path):
    templates = _copy_templates(tmp_path, r"ah : \[0\.\.3\]", "ah : [0..4]")
    problem = reference_stale(render_reference(params, templates))
    assert problem is not None and "0 .. 4" in problem and "make docs" in problem
