"""Storm's own built model as arrays: its sparse matrix, labels and reward vectors.

Storm writes a built sparse model to the Unified Markov Binary format (``export_to_umb``: a
tar of flat binary arrays -- CSR row starts, targets, probabilities, one bit vector per
label, one double per state/choice/branch per reward structure); reading those arrays with
numpy costs milliseconds where walking the matrix entry by entry from Python costs seconds
at a million transitions. What is read is exactly the model Storm checks.
"""

from __future__ import annotations

__all__ = ["ModelArrays", "ModelFormatError", "SCRATCH", "from_storm"]

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import scipy.sparse as sp


class ModelFormatError(Exception):
    """The exported model is not a DTMC in the layout read here."""


@dataclass(frozen=True)
class ModelArrays:
    """A DTMC built by Storm: ``matrix`` (rows = source states, CSR), the initial state, the
    labels Storm built (Storm's name -> bool per state) and, per reward structure, the
    reward collected by one step from each state (state + action + expected transition
    reward, Storm's ``C<=k`` step) and the state reward alone (Storm's ``I=k``)."""

    matrix: sp.csr_matrix
    initial: int
    labels: Mapping[str, np.ndarray]
    step_rewards: Mapping[str, np.ndarray]
    state_rewards: Mapping[str, np.ndarray | None]
    transposed: sp.csr_matrix  # columns = source states: a forward step is transposed @ d

    @property
    def states(self) -> int:
        return int(self.matrix.shape[0])


def _bits(raw: bytes, n: int) -> np.ndarray:
    """A UMB bit vector (64-bit words, least significant bit first) as n booleans."""
    words = np.frombuffer(raw, dtype="<u8")
    return np.unpackbits(words.view(np.uint8), bitorder="little")[:n].astype(bool)


SCRATCH = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
"""Where the export is written and read back at once: memory where the system has it (on a
disk the archive's write and the folder's removal cost several ms a point), else the
default temporary folder."""


def from_storm(stormpy: Any, model: Any) -> ModelArrays:
    """The arrays of a built (float) Storm DTMC."""
    with tempfile.TemporaryDirectory(prefix="hrc-umb-", dir=SCRATCH) as d:
        path = Path(d) / "model.umb"
        opts = stormpy.developer.storage._storage.UmbExportOptions()
        opts.compression = stormpy.developer.storage._storage.CompressionMode.NO_COMPRESSION
        umb = stormpy.developer.storage._storage.sparse_model_to_umb(model, opts)
        stormpy.io.umb_to_archive(umb, str(path), opts)
        files = _untar(path.read_bytes())
    return _read(files)


def _untar(raw: bytes) -> dict[str, bytes]:
    """The regular files of an uncompressed ustar archive (what Storm writes): 512-byte
    headers (name, octal size, type), each file's data padded to 512 bytes. Read directly:
    tarfile's member objects cost more than the arrays."""
    files: dict[str, bytes] = {}
    at = 0
    long_name: str | None = None  # from a pax ("x") or GNU ("L") header: the next name
    while at + 512 <= len(raw):
        head = raw[at : at + 512]
        if not head.strip(b"\0"):
            break
        name = head[:100].split(b"\0", 1)[0].decode()
        prefix = head[345:500].split(b"\0", 1)[0].decode()
        size = int(head[124:136].split(b"\0", 1)[0].strip() or b"0", 8)
        kind = head[156:157]
        at += 512
        data = raw[at : at + size]
        at += (size + 511) // 512 * 512
        if kind == b"x":
            for record in data.decode().splitlines():
                key, _, value = record.partition(" ")[2].partition("=")
                if key == "path":
                    long_name = value
        elif kind == b"L":
            long_name = data.split(b"\0", 1)[0].decode()
        elif kind in (b"0", b"\0"):
            files[long_name or (f"{prefix}/{name}" if prefix else name)] = data
            long_name = None
        elif kind in (b"5", b"g"):
            long_name = None
        else:
            raise ModelFormatError(f"unexpected archive member type {kind!r} ({name})")
    if "index.json" not in files:
        raise ModelFormatError("no index.json in Storm's UMB export")
    return files


def _read(files: Mapping[str, bytes]) -> ModelArrays:
    index = json.loads(files["index.json"])
    ts = index["transition-system"]
    n, choices, branches = int(ts["#states"]), int(ts["#choices"]), int(ts["#branches"])
    if choices != n or ts.get("time") != "discrete" or ts.get("#players", 0):
        raise ModelFormatError(f"not a DTMC ({n} states, {choices} choices)")
    if ts.get("branch-probability-type", {}).get("type") != "double":
        raise ModelFormatError("branch probabilities are not doubles")
    indptr = np.frombuffer(files["choice-to-branches.bin"], dtype="<u8").astype(np.int64)
    targets = np.frombuffer(files["branch-to-target.bin"], dtype="<u8").astype(np.int64)
    probs = np.frombuffer(files["branch-to-probability.bin"], dtype="<f8").copy()
    if len(indptr) != n + 1 or len(targets) != branches or len(probs) != branches:
        raise ModelFormatError("matrix arrays of unexpected length")
    matrix = sp.csr_matrix((probs, targets, indptr), shape=(n, n))
    initial = np.flatnonzero(_bits(files["state-is-initial.bin"], n))
    if len(initial) != 1:
        raise ModelFormatError(f"{len(initial)} initial states")
    labels: dict[str, np.ndarray] = {}
    steps: dict[str, np.ndarray] = {}
    states: dict[str, np.ndarray | None] = {}
    ann = index.get("annotations", {})
    for key, info in ann.get("aps", {}).items():
        if info.get("applies-to") != ["states"]:
            raise ModelFormatError(f"label {info.get('alias', key)!r} not on states")
        labels[info.get("alias", key)] = _bits(files[f"annotations/aps/{key}/states/values.bin"], n)
    for key, info in ann.get("rewards", {}).items():
        name = info.get("alias", key)
        step = np.zeros(n)
        state = None
        for where in info.get("applies-to", []):
            v = np.frombuffer(files[f"annotations/rewards/{key}/{where}/values.bin"], dtype="<f8")
            if where == "states":
                state = v.copy()
                step += v
            elif where == "choices":
                step += v
            elif where == "branches":
                step += np.asarray(sp.csr_matrix((probs * v, targets, indptr), shape=(n, n)).sum(axis=1)).ravel()
            else:
                raise ModelFormatError(f"reward {name!r} on {where}")
        steps[name], states[name] = step, state
    return ModelArrays(matrix, int(initial[0]), labels, steps, states, matrix.T.tocsr())
