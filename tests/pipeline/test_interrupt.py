"""Ctrl-C on `hrc sweep`: the whole process tree is gone within 5 s (local workers with 1
and 2 jobs, and a Dask LocalCluster), the exit code is 130, the records finished before
stay on disk and a rerun completes from them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")

from generator.paths import DEFAULT_PARAMS  # noqa: E402

HRC = Path(sys.executable).parent / "hrc"

# 6 points; the LTL property is outside the compact fragment, so every point also builds
# the full model (a long stormpy call that a Ctrl-C must not wait for)
SWEEP = """
[sweep]
name = "interrupt"
params = "{params}"
properties = ["{props}"]

[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 1]
p = [0.1, 0.5, 0.9]
[grid.params]
"game.rounds" = [30]
"""
PROPS = '"slow": P=? [ F (trust>=6 & F trust<3) ];\n"fast": R{"checks"}=? [ F "end" ];\n'


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _tree(proc: "psutil.Process") -> list:
    return [proc] + proc.children(recursive=True)


def _records(d: Path) -> list[Path]:
    return sorted(d.glob("records/interrupt/*.json")) if d.exists() else []


@pytest.mark.slow
@pytest.mark.parametrize("args", [["--jobs", "1"], ["--jobs", "2"],
                                  ["--jobs", "2", "--executor", "dask"]],
                         ids=["1-job", "2-jobs", "dask"])
def test_sigint_ends_the_sweep_and_keeps_the_records(tmp_path, args):
    if "dask" in args:
        pytest.importorskip("distributed")
    props = tmp_path / "interrupt.props"
    props.write_text(PROPS)
    sweep = tmp_path / "interrupt.toml"
    sweep.write_text(SWEEP.format(params=DEFAULT_PARAMS, props=props))
    results = tmp_path / "res"
    cmd = [str(HRC), "sweep", str(sweep), "--results", str(results), *args]
    # output to files, not pipes: a full pipe would block the process we wait for
    out_f, err_f = tmp_path / "out.txt", tmp_path / "err.txt"
    with open(out_f, "w") as fo, open(err_f, "w") as fe:
        # Ctrl-C's disposition as at a terminal: a background job of a non-interactive shell
        # inherits SIGINT ignored, and Python then never raises KeyboardInterrupt
        proc = subprocess.Popen(cmd, stdout=fo, stderr=fe,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"},
                                preexec_fn=_default_sigint)
    ps = psutil.Process(proc.pid)
    deadline = time.monotonic() + 240
    while not _records(results) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert proc.poll() is None, err_f.read_text()
    assert _records(results), "no record within 240 s"
    time.sleep(0.5)              # let the workers get into their next points
    tree = _tree(ps)
    assert len(tree) >= 2        # the sweep process and its worker(s)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    gone, alive = psutil.wait_procs(tree, timeout=5)
    elapsed = time.monotonic() - t0
    info = [(p.pid, p.cmdline()[-2:]) for p in alive if p.is_running()]
    for p in alive:              # do not leave them behind if the assertion fails
        p.kill()
    assert alive == [], f"still alive after {elapsed:.1f} s: {info}"
    proc.wait(timeout=5)
    out, err = out_f.read_text(), err_f.read_text()
    # psutil reaped the sweep process: its exit code is on the psutil object
    code = next(p.returncode for p in gone if p.pid == proc.pid)
    assert code == 130, (out, err)
    assert "interrupted" in err
    kept = _records(results)
    assert kept and all(json.loads(f.read_text())["status"] == "ok" for f in kept)
    # a rerun reuses every kept record and completes the sweep
    rerun = subprocess.run([str(HRC), "sweep", str(sweep), "--results", str(results),
                            "--jobs", "2"], capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "6 points" in rerun.stdout
    cached = int(rerun.stdout.split("points (")[1].split(" cached")[0])
    assert cached >= len(kept), rerun.stdout
