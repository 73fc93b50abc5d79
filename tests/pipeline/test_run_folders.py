"""Committed evidence is never overwritten by a run of other inputs (issue 25): a run whose
parameter file, sweep file or property files differ from the ``inputs.json`` of the
folder it would write to gets a folder of its own, derived from its inputs; ``hrc diff``
compares a folder git does not hold with the committed paper results."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from generator.cli.main import main
from generator.model.params import load_params
from generator.paths import DEFAULT_PARAMS, DEFAULT_SWEEP, PROPERTIES, RESULTS
from generator.pipeline.evidence import read_inputs, results_folder, run_inputs, write_inputs

FILES = (DEFAULT_SWEEP, PROPERTIES / "efficiency.props", PROPERTIES / "requirements.props")


def _inputs(params: Path, files=FILES):
    return run_inputs(params, load_params(params).digest(), (), files=files)


def _committed(tmp: Path) -> Path:
    default = tmp / "results"
    write_inputs(default / "tables", _inputs(DEFAULT_PARAMS))
    return default


def test_the_same_inputs_write_to_the_committed_folder(tmp_path):
    default = _committed(tmp_path)
    assert results_folder(default, _inputs(DEFAULT_PARAMS), "paper", runs=tmp_path / "runs") == (default, "")
    # a folder without results yet is the default too
    assert results_folder(tmp_path / "new", _inputs(DEFAULT_PARAMS), "paper")[0] == tmp_path / "new"


def test_a_copy_of_the_parameter_file_writes_to_a_folder_of_its_own(tmp_path):
    default = _committed(tmp_path)
    copy = tmp_path / "COPY.toml"
    shutil.copy(DEFAULT_PARAMS, copy)  # the same values, another file
    assert load_params(copy).digest() == load_params(DEFAULT_PARAMS).digest()
    folder, note = results_folder(default, _inputs(copy), "paper", runs=tmp_path / "runs")
    assert folder.parent == tmp_path / "runs" and folder.name.startswith("paper-")
    assert f"parameter file {copy} instead of generator/config/paper.toml" in note
    assert str(folder) in note
    # derived from the inputs: the same copy, the same folder; --results wins
    assert results_folder(default, _inputs(copy), "paper", runs=tmp_path / "runs")[0] == folder
    assert results_folder(default, _inputs(copy), "paper", tmp_path / "mine")[0] == tmp_path / "mine"


def test_a_changed_property_file_writes_elsewhere(tmp_path):
    default = _committed(tmp_path)
    props = tmp_path / "requirements.props"
    props.write_text((PROPERTIES / "requirements.props").read_text() + "\n// a new line\n")
    files = FILES[:2] + (props,)
    folder, note = results_folder(default, _inputs(DEFAULT_PARAMS, files), "paper", runs=tmp_path / "runs")
    assert folder != default and f"{props} is new" in note and "requirements.props is not read" in note
    recorded = read_inputs(default / "tables")
    assert (
        dict(recorded.files)["properties/requirements.props"]
        == dict(_inputs(DEFAULT_PARAMS).files)["properties/requirements.props"]
    )


def test_diff_of_a_folder_outside_git_is_against_the_committed_paper_results(tmp_path, capsys):
    metrics = pd.read_csv(RESULTS / "tables" / "metrics.csv")
    old = float(metrics.loc[0, "efficiency"])
    metrics.loc[0, "efficiency"] = old * 1.5
    (tmp_path / "tables").mkdir()
    metrics.to_csv(tmp_path / "tables" / "metrics.csv", index=False)
    assert main(["diff", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "the committed paper results" in out
    assert "efficiency" in out and "+50" in out
