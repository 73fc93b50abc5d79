"""Ctrl-C and SIGTERM on `hrc sweep`: the whole process tree is gone within 5 s (local
workers with 1 and 2 jobs, a Dask LocalCluster, PRISM JVMs), whatever SIGINT disposition
hrc inherited (a background job of a non-interactive shell -- `nohup hrc ... &`, CI
runners -- starts with SIGINT ignored), no PRISM temporary folder is left, the exit code is
128 + the signal, the records finished before stay on disk and a rerun completes from them."""

from __future__ import annotations

import contextlib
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
"game.rounds" = [15]
"""
PROPS = '"slow": P=? [ G F trust>=6 ];\n"fast": R{"checks"}=? [ F "end" ];\n'


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _tree(proc: "psutil.Process") -> list:
    return [proc] + proc.children(recursive=True)


def _records(d: Path) -> list[Path]:
    return sorted(d.glob("records/interrupt/*.json")) if d.exists() else []


@pytest.mark.parametrize(
    "args", [["--jobs", "1"], ["--jobs", "2"], ["--jobs", "2", "--executor", "dask"]], ids=["1-job", "2-jobs", "dask"]
)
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
        proc = subprocess.Popen(
            cmd, stdout=fo, stderr=fe, env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=_default_sigint
        )
    ps = psutil.Process(proc.pid)
    deadline = time.monotonic() + 240
    while not _records(results) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert proc.poll() is None, err_f.read_text()
    assert _records(results), "no record within 240 s"
    time.sleep(0.5)  # let the workers get into their next points
    tree = _tree(ps)
    assert len(tree) >= 2  # the sweep process and its worker(s)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    gone, alive = psutil.wait_procs(tree, timeout=5)
    elapsed = time.monotonic() - t0
    info = [(p.pid, p.cmdline()[-2:]) for p in alive if p.is_running()]
    for p in alive:  # do not leave them behind if the assertion fails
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
    rerun = subprocess.run(
        [str(HRC), "sweep", str(sweep), "--results", str(results), "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "6 points" in rerun.stdout
    cached = int(rerun.stdout.split("points (")[1].split(" cached")[0])
    assert cached >= len(kept), rerun.stdout


# a small sweep (4 points, 5 rounds): a point takes about a second (PRISM: a few JVMs)
SMALL = SWEEP.replace('"game.rounds" = [15]', '"game.rounds" = [5]').replace("p = [0.1, 0.5, 0.9]", "p = [0.1, 0.9]")
assert "[5]" in SMALL and "p = [0.1, 0.9]" in SMALL  # the replacements above matched


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what `nohup hrc ... &` inherits


def _java(tree: list) -> list:
    out = []
    for p in tree:
        try:
            if "java" in p.name():
                out.append(p)
        except psutil.Error:
            continue
    return out


def _leftover_prism_dirs(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.glob("hrc-prism-*"))


def _stragglers(alive: list, tmp: Path) -> list[tuple[int, str]]:
    """(pid, name) of ``alive`` and of any process started with TMPDIR=tmp (any child of any
    child), each killed: empty when the tree is gone."""
    late = [
        p
        for p in psutil.process_iter(["environ"])
        if p.pid != os.getpid() and (p.info["environ"] or {}).get("TMPDIR") == str(tmp)
    ]
    info = []
    for p in alive + late:
        try:
            info.append((p.pid, p.name()))
            p.kill()
        except psutil.Error:
            info.append((p.pid, "(gone while killed)"))
    return info


def _hrc_in_background(args: list[str], tmp: Path, err: Path) -> subprocess.Popen:
    """``hrc ARGS`` as `nohup hrc ... &` starts it (SIGINT ignored), TMPDIR=tmp, stderr to err."""
    with open(err, "w") as fe:
        return subprocess.Popen(
            [str(HRC), *args],
            stdout=subprocess.DEVNULL,
            stderr=fe,
            env={**os.environ, "TMPDIR": str(tmp)},
            preexec_fn=_ignore_sigint,
            stdin=subprocess.DEVNULL,
        )


@pytest.mark.parametrize(
    "sig, engine",
    [
        pytest.param(signal.SIGINT, "storm", id="sigint-nohup"),
        pytest.param(signal.SIGTERM, "storm", id="sigterm"),
        # a PRISM point takes several JVM starts (~10 s each on a loaded machine)
        pytest.param(signal.SIGINT, "prism", id="sigint-nohup-prism"),  # prism tier (conftest)
        pytest.param(signal.SIGTERM, "prism", id="sigterm-prism"),
    ],
)
def test_signal_to_a_background_sweep_ends_its_whole_tree(tmp_path, sig, engine):
    if engine == "prism" and not os.environ.get("PRISM"):
        pytest.skip("PRISM not installed: set PRISM=/path/to/bin/prism")
    props = tmp_path / "interrupt.props"
    # PRISM: the compact-form property alone (a JVM per point is enough to kill)
    props.write_text(PROPS if engine == "storm" else PROPS.splitlines()[1] + "\n")
    sweep = tmp_path / "interrupt.toml"
    sweep.write_text(SMALL.format(params=DEFAULT_PARAMS, props=props))
    results, tmp = tmp_path / "res", tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "TMPDIR": str(tmp)}
    cmd = [str(HRC), "sweep", str(sweep), "--results", str(results), "--jobs", "2", "--engine", engine]
    out_f, err_f = tmp_path / "out.txt", tmp_path / "err.txt"
    with open(out_f, "w") as fo, open(err_f, "w") as fe:
        proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, env=env, preexec_fn=_ignore_sigint, stdin=subprocess.DEVNULL)
    ps = psutil.Process(proc.pid)
    deadline = time.monotonic() + 240

    tree: list = []
    while time.monotonic() < deadline and proc.poll() is None:
        # a record is kept, and (prism) a JVM is running
        if _records(results):
            with contextlib.suppress(psutil.Error):
                tree = _tree(ps)
            if engine != "prism" or _java(tree):
                break
        time.sleep(0.05)
    assert proc.poll() is None, err_f.read_text()
    assert len(tree) >= 3 + (engine == "prism"), tree  # hrc, its 2 workers (and a JVM)
    proc.send_signal(sig)
    t0 = time.monotonic()
    gone, alive = psutil.wait_procs(tree, timeout=5)
    elapsed = time.monotonic() - t0
    info = _stragglers(alive, tmp)
    assert info == [], f"still alive after {elapsed:.1f} s: {info}"
    code = next(p.returncode for p in gone if p.pid == proc.pid)
    assert code == 128 + sig, (out_f.read_text(), err_f.read_text())
    assert "interrupted" in err_f.read_text()
    assert _leftover_prism_dirs(tmp) == []
    kept = _records(results)
    assert kept and all(json.loads(f.read_text())["status"] == "ok" for f in kept)
    if engine != "prism":
        return  # a rerun's reuse of the kept records: test_sigint_ends_the_sweep_and_keeps_the_records
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "4 points" in rerun.stdout
    cached = int(rerun.stdout.split("points (")[1].split(" cached")[0])
    assert cached >= len(kept), rerun.stdout


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint-nohup", "sigterm"])
def test_signal_during_a_prism_call_in_hrc_check_kills_the_jvm(tmp_path, sig):
    """The PRISM call of `hrc check --engine prism` runs in hrc's own process: the JVM (its
    own process group) and its folder go with it."""
    if not os.environ.get("PRISM"):
        pytest.skip("PRISM not installed: set PRISM=/path/to/bin/prism")
    model = Path(__file__).resolve().parents[2] / "models" / "hrc_high_p0.5.pm"
    props = tmp_path / "q.props"
    props.write_text('R{"checks"}=? [ F "end" ]\n')
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    args = ["check", str(model), str(props), "--engine", "prism", "--const", "x=1,p=0.5"]
    proc = _hrc_in_background(args, tmp, tmp_path / "err.txt")
    ps = psutil.Process(proc.pid)
    deadline, jvm = time.monotonic() + 120, []
    while not jvm and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        with contextlib.suppress(psutil.Error):  # the check's JVM, not `prism -version`
            jvm = [p for p in _java(_tree(ps)) if "-exportresults" in p.cmdline()]
    assert jvm and proc.poll() is None, (tmp_path / "err.txt").read_text()
    assert _leftover_prism_dirs(tmp)  # the call's folder exists while it runs
    proc.send_signal(sig)
    gone, alive = psutil.wait_procs([ps] + jvm, timeout=5)
    for p in alive:
        p.kill()
    assert alive == [], f"still alive after 5 s: {[(p.pid, p.name()) for p in alive]}"
    # psutil reaped hrc: its exit code is on the psutil object
    assert next(p.returncode for p in gone if p.pid == proc.pid) == 128 + sig
    assert _leftover_prism_dirs(tmp) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint-nohup", "sigterm"])
def test_signal_during_verifys_cross_check_ends_its_prism_servers_and_goldens(tmp_path, sig):
    """`hrc verify` with PRISM: the cross-check's warm PRISM servers (engines/prism/server.py)
    and the goldens' processes beside them go with hrc, and no PRISM call starts afterwards
    (a call whose server was stopped does not fall back to a JVM of its own)."""
    if not os.environ.get("PRISM"):
        pytest.skip("PRISM not installed: set PRISM=/path/to/bin/prism")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = _hrc_in_background(["verify", "--force", "--results", str(tmp_path / "res")], tmp, tmp_path / "err.txt")
    ps = psutil.Process(proc.pid)
    deadline, tree = time.monotonic() + 120, []
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        with contextlib.suppress(psutil.Error):
            tree = _tree(ps)
            calls = [p for p in _java(tree) if "-exportresults" in p.cmdline()]
            servers = [p for p in _java(tree) if any("NGServer" in a for a in p.cmdline())]
            # both servers listening and the goldens' 2 workers running; no call of its own JVM
            if len(servers) == 2 and not calls and len(tree) >= 5:
                break
    assert proc.poll() is None and len(servers) == 2, (tmp_path / "err.txt").read_text()
    proc.send_signal(sig)
    gone, alive = psutil.wait_procs(tree, timeout=5)
    time.sleep(1)  # a call that would start after the signal
    info = _stragglers(alive, tmp)
    assert info == [], f"still alive after 5 s: {info}"
    assert next(p.returncode for p in gone if p.pid == proc.pid) == 128 + sig
    assert "interrupted" in (tmp_path / "err.txt").read_text()
    assert _leftover_prism_dirs(tmp) == []
