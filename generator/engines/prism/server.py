"""PRISM's Nailgun server mode: one warm JVM for a series of PRISM command lines.

PRISM ships a Nailgun server (``lib/nailgun-server-*.jar`` and ``prism.PrismNG``, the class
behind PRISM's own ``ngprism`` script and the ``-ng`` switch of its regression harness): a
JVM that runs ``PrismCL``'s ``main`` once per client connection, with that connection's
arguments, its standard output and its exit code. Each call still builds a fresh ``Prism``
object from its command line, so its answer is the answer of ``prism ARGS``; what the JVM
saves is its own start, class loading and JIT warm-up -- about half the CPU of a paper-sweep
call on this project's compact models (measured: 7.8 CPU s for ``prism`` against 4.2 CPU s
for the same call on a warm server).

:class:`PrismServer` starts one such JVM through the ``prism`` launcher (``PRISM_MAINCLASS``
names Nailgun's server, so PRISM's own classpath, library path and heap settings apply) on a
free loopback port, and :meth:`PrismServer.run` sends one command line and returns what the
process runner returns (:class:`~generator.engines.prism.process.Finished`). No Nailgun client
is packaged for Python, so the client side of the protocol (length-prefixed chunks: ``A``
argument, ``E`` environment, ``D`` directory, ``C`` command; ``1``/``2`` output, ``X`` exit,
``H`` heartbeat) is the ~60 lines below.

Safety: a server is bound to 127.0.0.1 and lives only as long as the ``with`` block of
:func:`servers` (verify's cross-check phase); it is one process group, killed with the
caller as every PRISM JVM is (:mod:`.process`). A call that overruns its budget kills its
server (the call is reported timed out, exactly as a killed ``prism`` process), and a
server that cannot start, or is lost mid-call, makes the caller run ``prism`` itself.
"""

from __future__ import annotations

__all__ = ["SERVER_ENV", "PrismServer", "ServerLost", "ServerStopped", "servers"]

import contextlib
import os
import socket
import struct
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from generator.engines import activity
from generator.engines.prism import process
from generator.errors import EngineError

SERVER_ENV = "HRC_PRISM_SERVER"
"""Environment variable: ``0`` runs every PRISM call as its own ``prism`` process."""

_NAILGUN_SERVER = "com.martiansoftware.nailgun.NGServer"
_NAIL = "prism.PrismNG"
_STARTED = "started on 127.0.0.1, port"
_HEARTBEAT = 1.0  # seconds between the client's heartbeats (Nailgun's own interval)
_START_WAIT = 60.0  # seconds a JVM may take to start listening


class ServerLost(EngineError):
    """The server could not be reached or broke the protocol before the call's exit code
    (the caller runs ``prism`` itself)."""


class ServerStopped(EngineError):
    """Its owner stopped the server (an interrupted run): the call ends, and nothing runs
    in its place."""


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _chunk(kind: str, data: str = "") -> bytes:
    payload = data.encode("utf-8")
    return struct.pack(">iB", len(payload), ord(kind)) + payload


def _read_exact(sock: socket.socket, n: int, deadline: float) -> bytes:
    """``n`` bytes, sending a heartbeat each second the server is silent."""
    buf = b""
    while len(buf) < n:
        if time.monotonic() > deadline:
            raise TimeoutError
        try:
            got = sock.recv(n - len(buf))
        except socket.timeout:
            sock.sendall(_chunk("H"))
            continue
        if not got:
            raise ServerLost("the PRISM server closed the connection before the exit code")
        buf += got
    return buf


class PrismServer:
    """One PRISM JVM in Nailgun server mode (use one server from one thread at a time)."""

    def __init__(self, executable: str) -> None:
        self.executable = executable
        self._folder = Path(tempfile.mkdtemp(prefix=f"{process.TEMP_PREFIX}{os.getpid()}-server-"))
        self._lock = threading.Lock()
        self.calls = 0
        self.stopped = False  # by its owner (close), not by a failure
        self.port = _free_port()
        env = {**os.environ, "PRISM_MAINCLASS": _NAILGUN_SERVER}
        self._log = self._folder / "server.log"
        with self._log.open("w") as log:  # the JVM's own output goes to a file (never a full pipe)
            self._proc = process.start([executable, f"127.0.0.1:{self.port}"], cwd=self._folder, env=env, log=log)

    def wait_ready(self, wait: float = _START_WAIT) -> bool:
        """True once the JVM listens; False (and the JVM is gone) if it exits or overruns."""
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            # the JVM prints its line before it listens: ready when a connection is accepted
            if _STARTED in self._log.read_text(errors="replace") and self._accepts():
                return True
            if self._proc.poll() is not None:
                break
            time.sleep(0.05)
        self._kill()
        return False

    def _accepts(self) -> bool:
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=_HEARTBEAT) as sock:
                sock.sendall(_chunk("C", "ng-version"))  # Nailgun's own version nail: a harmless probe
                return True
        except OSError:
            return False

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def run(self, cmd: Sequence[str], *, cwd: Path, timeout: float, what: str, model: str) -> process.Finished:
        """``cmd`` (``[prism, args...]``) on this server; at ``timeout`` seconds the server is
        killed and the call is ``timed_out``. Raises :class:`ServerLost` when nothing can be
        said about the call (the caller then runs ``prism`` itself)."""
        if self.stopped:
            raise ServerStopped("the PRISM server was stopped")
        if not self.alive:
            raise ServerLost("the PRISM server is not running")
        with self._lock, activity.doing("prism", model, what + " (server)"):
            self.calls += 1
            deadline = time.monotonic() + timeout
            out: list[bytes] = []
            err: list[bytes] = []
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=_HEARTBEAT) as sock:
                    request = [_chunk("A", a) for a in cmd[1:]]
                    request += [_chunk("E", "NAILGUN_FILESEPARATOR=/"), _chunk("E", "NAILGUN_PATHSEPARATOR=:")]
                    request += [_chunk("D", str(cwd)), _chunk("C", _NAIL)]
                    sock.sendall(b"".join(request))
                    while True:
                        size, kind = struct.unpack(">iB", _read_exact(sock, 5, deadline))
                        data = _read_exact(sock, size, deadline) if size else b""
                        if kind == ord("1"):
                            out.append(data)
                        elif kind == ord("2"):
                            err.append(data)
                        elif kind == ord("S"):  # the nail asks for standard input: there is none
                            sock.sendall(_chunk("."))
                        elif kind == ord("X"):
                            code = int(data.decode("ascii").strip())
                            return process.Finished(_text(out), _text(err), code, False)
                        else:
                            raise ServerLost(f"the PRISM server sent an unknown chunk {kind!r}")
            except TimeoutError:
                self._kill()  # the JVM is still computing: it goes, as a killed `prism` would
                return process.Finished(_text(out), _text(err), None, True)
            except ServerLost:
                self._kill()
                raise
            except (OSError, struct.error, ValueError) as exc:
                if self.stopped:
                    raise ServerStopped("the PRISM server was stopped during the call") from None
                self._kill()
                raise ServerLost(f"the PRISM server failed: {exc}") from None
            except BaseException:  # interrupted: the JVM goes with the call
                self.close()
                raise

    def close(self) -> None:
        """Stop the server for good: a call in flight ends with :class:`ServerStopped`."""
        self.stopped = True
        self._kill()

    def _kill(self) -> None:
        process.stop(self._proc)
        with contextlib.suppress(OSError):
            for f in self._folder.iterdir():
                f.unlink()
            self._folder.rmdir()


def _text(parts: list[bytes]) -> str:
    return b"".join(parts).decode("utf-8", errors="replace")


def enabled() -> bool:
    """:data:`SERVER_ENV` unset, empty or ``1``: servers; ``0``: a JVM per call."""
    value = os.environ.get(SERVER_ENV, "").strip()
    if value not in {"", "0", "1"}:
        raise EngineError(f"{SERVER_ENV}={value!r}: expected 0 (a JVM per PRISM call) or 1 (warm PRISM servers)")
    return value != "0"


@contextlib.contextmanager
def servers(executable: str | None, n: int) -> Iterator[list[PrismServer]]:
    """Up to ``n`` ready servers of ``executable`` (none when it is unknown, when
    :data:`SERVER_ENV` is ``0``, or when this PRISM has no server mode); all are stopped on
    leaving the block."""
    started: list[PrismServer] = []
    try:
        if executable and enabled():
            with contextlib.suppress(OSError):
                started = [PrismServer(executable) for _ in range(max(0, n))]
        ready = [s for s in started if s.wait_ready()]
        yield ready
    finally:
        for s in started:
            s.close()
