"""Running the PRISM JVM so that nothing outlives the caller.

* Each call runs in its own temporary folder ``hrc-prism-<pid>-*`` (``pid`` of the process
  that started it, so that a parent can remove the folders of a worker it had to kill:
  :func:`remove_temp_dirs`) and in its own process group (``start_new_session``), killed
  as a group when the call's time budget runs out, when the caller is interrupted
  (KeyboardInterrupt, SystemExit) and, on Linux, when the thread that started it dies
  (``PR_SET_PDEATHSIG``: a worker killed with SIGKILL takes its JVM with it).
* :func:`kill_all` kills every JVM this process started that is still running and removes
  their folders (a worker's SIGTERM handler calls it before it exits).
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterator, Sequence

from generator.engines import activity

TEMP_PREFIX = "hrc-prism-"
_PR_SET_PDEATHSIG = 1
_LIVE: dict[int, tuple[subprocess.Popen[str], Path]] = {}  # pid -> (JVM, its folder)


@dataclass(frozen=True)
class Finished:
    stdout: str
    stderr: str
    returncode: int | None  # None: killed at the deadline
    timed_out: bool


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


@contextlib.contextmanager
def call_folder() -> Iterator[Path]:
    """A temporary folder for one PRISM call, removed afterwards whatever happened."""
    with tempfile.TemporaryDirectory(prefix=f"{TEMP_PREFIX}{os.getpid()}-") as tmp:
        yield Path(tmp)


def _kill_group(proc: subprocess.Popen[str]) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(ProcessLookupError):
        proc.kill()


def start(
    cmd: Sequence[str], *, cwd: Path, env: dict[str, str] | None = None, log: IO[str] | None = None
) -> subprocess.Popen[str]:
    """Start a PRISM JVM in its own process group, its output piped (or, for a long-lived
    server of :mod:`.server`, into ``log``); it is killed by :func:`stop`, :func:`kill_all`
    or the death of the thread that started it."""
    proc = subprocess.Popen(
        list(cmd),
        cwd=cwd,
        env=env,
        stdout=log if log is not None else subprocess.PIPE,
        stderr=subprocess.STDOUT if log is not None else subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
        preexec_fn=_die_with_parent,
    )
    _LIVE[proc.pid] = (proc, cwd)
    return proc


def run(cmd: Sequence[str], *, cwd: Path, timeout: float, what: str, model: str) -> Finished:
    """Run PRISM; at ``timeout`` seconds its process group is killed (``timed_out``)."""
    proc = start(cmd, cwd=cwd)
    try:
        with activity.doing("prism", model, what):
            try:
                out, err = proc.communicate(timeout=timeout)
                return Finished(out, err, proc.returncode, False)
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                out, err = proc.communicate()
                return Finished(out or "", err or "", None, True)
    except BaseException:  # interrupted (KeyboardInterrupt, SystemExit): the JVM goes too
        _kill_group(proc)
        with contextlib.suppress(Exception):
            proc.wait(timeout=2)
        raise
    finally:
        _LIVE.pop(proc.pid, None)


def stop(proc: subprocess.Popen[str]) -> None:
    """Kill a JVM started by :func:`start` (its whole group) and wait for it."""
    _kill_group(proc)
    with contextlib.suppress(Exception):
        proc.wait(timeout=5)
    _LIVE.pop(proc.pid, None)


def kill_all() -> None:
    """Kill every PRISM group this process started that still runs; remove their folders."""
    for proc, folder in list(_LIVE.values()):
        _kill_group(proc)
        with contextlib.suppress(Exception):
            proc.wait(timeout=1)
        shutil.rmtree(folder, ignore_errors=True)
    _LIVE.clear()


def remove_temp_dirs(pid: int) -> list[str]:
    """Remove the PRISM folders left by process ``pid`` (after it was killed)."""
    gone = glob.glob(os.path.join(tempfile.gettempdir(), f"{TEMP_PREFIX}{pid}-*"))
    for folder in gone:
        shutil.rmtree(folder, ignore_errors=True)
    return gone
