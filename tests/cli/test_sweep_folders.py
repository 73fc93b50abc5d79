"""Each sweep writes under its own folder: the paper sweep keeps results/, any other sweep
writes results/<sweep name>/ (records, tables, figures), so running the sensitivity recipe
leaves the paper's results/tables byte-identical; `hrc tables` / `hrc figures` take a
sweep file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import generator.paths as paths
from generator.cli.main import main
from generator.errors import SweepError
from generator.paths import DEFAULT_SWEEP, RESULTS, SENSITIVITY_SWEEP, sweep_results

pytest.importorskip("stormpy")


def test_default_folders():
    assert sweep_results("paper", DEFAULT_SWEEP) == RESULTS
    assert sweep_results("sensitivity", SENSITIVITY_SWEEP) == RESULTS / "sensitivity"
    assert sweep_results("sensitivity", SENSITIVITY_SWEEP, Path("/tmp/x")) == Path("/tmp/x")
    # a copy of the paper's sweep file is another sweep: it gets its own folder
    assert sweep_results("paper", Path("/tmp/my_paper.toml")) == RESULTS / "paper"


def test_no_other_sweep_writes_into_the_papers_folder():
    with pytest.raises(SweepError, match="paper sweep's folder"):
        sweep_results("sensitivity", SENSITIVITY_SWEEP, RESULTS)
    with pytest.raises(SweepError, match="reserved"):
        sweep_results("tables", Path("/tmp/t.toml"))


def _paper_tables(root: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted((root / "tables").glob("*"))}


@pytest.fixture
def fake_results(tmp_path, monkeypatch):
    """results/ in a temporary folder, with a copy of the paper's tables in it."""
    root = tmp_path / "results"
    (root / "tables").mkdir(parents=True)
    for f in (RESULTS / "tables").glob("*"):
        shutil.copy(f, root / "tables" / f.name)
    if not list((root / "tables").glob("*")):
        (root / "tables" / "metrics.csv").write_text("robot,strategy\nhigh,no-trust\n")
    monkeypatch.setattr(paths, "RESULTS", root)
    return root


def _reduced_sensitivity(tmp_path: Path) -> Path:
    """The sensitivity sweep file (same name), cut to 4 two-round points."""
    text = SENSITIVITY_SWEEP.read_text()
    head, _, _ = text.partition("[grid.params]")
    head = head.replace('params = "paper.toml"', f'params = "{paths.DEFAULT_PARAMS}"')
    f = tmp_path / "sweep_sensitivity.toml"
    f.write_text(head + '[grid.params]\n"game.rounds" = [2]\n"fatigue.k_work" = [0.075]\n')
    return f


def test_another_sweep_leaves_the_paper_tables_alone(fake_results, tmp_path, capsys):
    before = _paper_tables(fake_results)
    f = _reduced_sensitivity(tmp_path)
    assert main(["sweep", str(f), "--jobs", "1"]) == 0
    own = fake_results / "sensitivity"
    assert (own / "tables" / "metrics.csv").exists()
    assert list((own / "records" / "sensitivity").glob("*.json"))
    assert _paper_tables(fake_results) == before
    assert main(["tables", str(f)]) == 0
    assert main(["figures", str(f)]) == 0
    assert (own / "figures").is_dir()
    assert _paper_tables(fake_results) == before
    assert "results" in capsys.readouterr().out


def test_the_sensitivity_recipe_leaves_the_paper_tables_byte_identical(fake_results):
    before = _paper_tables(fake_results)
    assert main(["sweep", str(SENSITIVITY_SWEEP), "--jobs", "2"]) == 0
    assert (fake_results / "sensitivity" / "tables" / "metrics.csv").exists()
    assert _paper_tables(fake_results) == before
