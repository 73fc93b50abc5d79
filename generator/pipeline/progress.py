"""The sweep's progress line says what a long engine call is doing.

A worker checking a point writes the engine's current step (:mod:`generator.engines.activity`)
to ``<results>/cache/activity/<sweep>/<pid>.json`` when that folder exists (the progress line
makes it); a thread of the sweep process reads those files every second and puts the
longest-running step that has run for more than ``activity.QUIET_SECONDS`` on the tqdm bar:

    sweep paper:  40%|####      | 12/30 [01:02<01:30] high x=2 p=0.5: prism: PRISM -exact hrc_req, 611,024 states, hrc_high_p0.5.pm, 42 s

In a log (stderr not a terminal) the line is written at most every ``LOG_EVERY`` seconds.
"""

from __future__ import annotations

__all__ = ["LOG_EVERY", "activity_folder", "current_line", "reporting", "watching"]

import contextlib
import json
import os
import shutil
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator

from generator.engines import activity

LOG_EVERY = 15.0


def activity_folder(out_dir: Path) -> Path:
    """Where the workers of the sweep whose records go to ``out_dir`` write their steps."""
    return Path(out_dir).parent.parent / "cache" / "activity" / Path(out_dir).name


@contextlib.contextmanager
def reporting(out_dir: Path, label: str) -> Iterator[None]:
    """Within the block, this process's engine steps are written for the progress line --
    if a progress line watches this sweep (:func:`watching` made its folder): without one
    the steps would only cost file writes (three a point, several ms on a slow disk)."""
    folder = activity_folder(out_dir)
    if not folder.is_dir():
        yield
        return
    path = folder / f"{os.getpid()}.json"

    def sink(act: activity.Activity | None) -> None:
        try:
            if act is None:
                path.unlink(missing_ok=True)
                return
            folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(
                json.dumps(
                    {
                        "label": label,
                        "engine": act.engine,
                        "model": act.model,
                        "phase": act.phase,
                        "states": act.states,
                        "started": act.started,
                    }
                )
            )
            os.replace(tmp, path)
        except OSError:
            pass  # progress is a courtesy: never fail a point over it

    activity.set_sink(sink)
    try:
        yield
    finally:
        activity.set_sink(None)
        sink(None)


def _read(folder: Path) -> list[tuple[str, activity.Activity]]:
    out = []
    for f in folder.glob("*.json"):
        try:
            d = json.loads(f.read_text())
            out.append(
                (
                    str(d["label"]),
                    activity.Activity(d["engine"], d["model"], d["phase"], d["states"], float(d["started"])),
                )
            )
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return out


def current_line(folder: Path, now: float | None = None) -> str:
    """The longest-running step that has run longer than QUIET_SECONDS ('' if none)."""
    now = time.time() if now is None else now
    steps = [(label, act) for label, act in _read(folder) if now - act.started >= activity.QUIET_SECONDS]
    if not steps:
        return ""
    label, act = min(steps, key=lambda s: s[1].started)
    more = f" (+{len(steps) - 1} more)" if len(steps) > 1 else ""
    return f"{label}: {act.line(now)}{more}"


@contextlib.contextmanager
def watching(out_dir: Path, bar: Any, *, every: float = 1.0) -> Iterator[None]:
    """A thread that shows the workers' long steps on ``bar`` while the block runs."""
    folder = activity_folder(out_dir)
    shutil.rmtree(folder, ignore_errors=True)  # steps of an earlier, killed sweep
    folder.mkdir(parents=True, exist_ok=True)  # the workers write their steps only into it
    stop = threading.Event()
    tty = sys.stderr.isatty()

    def loop() -> None:
        shown, last_log = "", 0.0
        while not stop.wait(every):
            line = current_line(folder)
            if line == shown and not line:
                continue
            now = time.monotonic()
            if tty:
                bar.set_postfix_str(line, refresh=True)
            elif line and now - last_log >= LOG_EVERY:
                bar.set_postfix_str(line, refresh=True)
                last_log = now
            elif not line:
                bar.set_postfix_str("", refresh=False)
            shown = line

    thread = threading.Thread(target=loop, name="hrc-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=2)
        shutil.rmtree(folder, ignore_errors=True)
