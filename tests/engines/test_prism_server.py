"""PRISM's Nailgun server mode (engines/prism/server.py): the client's side of the protocol
against a stand-in server, and the real PRISM's answers on a warm server against its answers
as a process of its own."""

from __future__ import annotations

import dataclasses
import re
import sys
import time
from pathlib import Path

import pytest

from generator.engines.prism import PrismEngine, process
from generator.engines.prism.server import SERVER_ENV, PrismServer, ServerLost, servers
from generator.errors import EngineError
from generator.props.files import NamedProperty

# A stand-in Nailgun server: `fake-ng 127.0.0.1:PORT` listens like NGServer (its line is
# printed before it listens, as NGServer's is), reads one request per connection and then,
# by $FAKE_NG: "echo" answers the arguments on stdout and "oops" on stderr, exit 3; "hang"
# never answers and counts the heartbeats it receives into $FAKE_NG_LOG; "close" hangs up.
_FAKE_NG = r"""#!{python}
import os, socket, struct, sys, time
host, port = sys.argv[1].rsplit(":", 1)
print(f"NGServer fake started on 127.0.0.1, port {{port}}.", flush=True)
time.sleep(0.3)
srv = socket.socket(); srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
srv.bind((host, int(port))); srv.listen()
mode, log = os.environ["FAKE_NG"], os.environ.get("FAKE_NG_LOG")
def chunk(kind, data=b""):
    return struct.pack(">iB", len(data), ord(kind)) + data
while True:
    conn, _ = srv.accept()
    f = conn.makefile("rb")
    args, command = [], None
    while command is None:
        head = f.read(5)
        if len(head) < 5:
            break
        n, kind = struct.unpack(">iB", head)
        data = f.read(n).decode()
        if kind == ord("A"):
            args.append(data)
        elif kind == ord("C"):
            command = data
    if command != "prism.PrismNG":
        f.close(); conn.close(); continue  # the readiness probe
    if mode == "echo":
        conn.sendall(chunk("1", " ".join(args).encode()) + chunk("2", b"oops") + chunk("X", b"3"))
    elif mode == "hang":
        beats = 0
        while True:
            head = f.read(5)
            if len(head) < 5:
                break
            beats += struct.unpack(">iB", head)[1] == ord("H")
            open(log + ".tmp", "w").write(str(beats)); os.replace(log + ".tmp", log)
    f.close(); conn.close()
"""


@pytest.fixture
def fake_ng(tmp_path, monkeypatch):
    def make(mode: str) -> PrismServer:
        script = tmp_path / "fake-ng"
        script.write_text(_FAKE_NG.format(python=sys.executable))
        script.chmod(0o755)
        monkeypatch.setenv("FAKE_NG", mode)
        monkeypatch.setenv("FAKE_NG_LOG", str(tmp_path / "beats"))
        srv = PrismServer(str(script))
        assert srv.wait_ready(wait=20)
        return srv

    made = []
    yield lambda mode: made.append(make(mode)) or made[-1]
    for s in made:
        s.close()


def test_a_call_sends_the_arguments_and_returns_output_and_exit_code(fake_ng, tmp_path):
    srv = fake_ng("echo")
    got = srv.run(["prism", "m.pm", "p.props", "-const", "x=0:2"], cwd=tmp_path, timeout=20, what="t", model="m")
    assert (got.stdout, got.stderr, got.returncode, got.timed_out) == ("m.pm p.props -const x=0:2", "oops", 3, False)
    assert srv.calls == 1 and srv.alive


def test_a_call_over_its_budget_kills_the_server_and_times_out(fake_ng, tmp_path):
    srv = fake_ng("hang")
    t0 = time.monotonic()
    got = srv.run(["prism", "m.pm"], cwd=tmp_path, timeout=2.5, what="t", model="m")
    assert got.timed_out and got.returncode is None
    assert time.monotonic() - t0 < 15  # killed at its budget, not at the server's leisure
    assert not srv.alive and srv._proc.pid not in process._LIVE
    assert int((tmp_path / "beats").read_text()) >= 1  # the client kept the session alive
    with pytest.raises(ServerLost):  # a dead server answers nothing more
        srv.run(["prism", "m.pm"], cwd=tmp_path, timeout=5, what="t", model="m")


def test_a_server_that_hangs_up_is_lost_and_the_engine_runs_prism_itself(fake_ng, tmp_path, monkeypatch):
    srv = fake_ng("close")
    with pytest.raises(ServerLost):
        srv.run(["prism", "m.pm"], cwd=tmp_path, timeout=20, what="t", model="m")
    ran = []
    monkeypatch.setattr(process, "run", lambda cmd, **kw: ran.append(cmd) or process.Finished("", "", 0, False))
    engine = PrismEngine(executable=srv.executable, server=srv)
    engine._run([srv.executable, "m.pm"], cwd=tmp_path, timeout=5, what="t", model="m")
    assert ran == [[srv.executable, "m.pm"]]


def test_no_server_when_switched_off_or_when_the_executable_has_no_server_mode(tmp_path, monkeypatch):
    monkeypatch.setenv(SERVER_ENV, "0")
    with servers(sys.executable, 2) as ready:
        assert ready == []
    monkeypatch.setenv(SERVER_ENV, "off")  # a value that is neither: said, not guessed
    with pytest.raises(EngineError, match=r"HRC_PRISM_SERVER='off': expected 0 .* or 1"):
        with servers(sys.executable, 2):
            pass
    monkeypatch.delenv(SERVER_ENV)
    not_prism = tmp_path / "not-prism"
    not_prism.write_text("#!/bin/sh\necho 'Error: File 127.0.0.1 not found'\nexit 1\n")
    not_prism.chmod(0o755)
    with servers(str(not_prism), 2) as ready:  # exits at once: no server, and nothing left running
        assert ready == []
    assert not any(p.poll() is None for p, _ in process._LIVE.values())


CORPUS = Path(__file__).resolve().parents[1] / "corpus"


def test_a_warm_server_answers_as_prism_does_with_each_question_asked_once(tmp_path):
    """Knuth's die (PRISM's case study): P(d=k) = 1/6 and 11/3 expected coin flips. The same
    properties, one of them asked twice and one that PRISM rejects, give the same runs on a
    warm server as with a JVM per call, and the duplicate is PRISM's question once."""
    real = PrismEngine()
    if not real.available():
        pytest.skip(real.unavailable_reason())
    model = tmp_path / "die.pm"  # the corpus's die, with a model constant to sweep
    model.write_text(re.sub(r"^dtmc$", "dtmc\nconst int k;", (CORPUS / "die.pm").read_text(), count=1, flags=re.M))
    props = [
        NamedProperty(name="one", text="P=? [ F s=7 & d=k ]", line=1),
        NamedProperty(name="flips", text='R{"coin_flips"}=? [ F s=7 ]', line=2),
        NamedProperty(name="bad", text="P=? [ F nosuchvar=1 ]", line=3),
        NamedProperty(name="flips_again", text='R{"coin_flips"}=? [ F s=7 ]', line=4),
    ]
    bindings = [{"k": 1}, {"k": 6}]
    alone = real.check_sweep(model=model, properties=props, bindings=bindings)
    with servers(real._resolve(), 1) as ready:
        if not ready:
            pytest.skip("this PRISM has no Nailgun server mode")
        warm = dataclasses.replace(real, server=ready[0])
        first = warm.check_sweep(model=model, properties=props, bindings=bindings)
        second = warm.check_sweep(model=model, properties=props, bindings=bindings)  # JVM reused
        assert ready[0].calls >= 2 and ready[0].alive
    for runs in (first, second):
        for a, b in zip(alone, runs):
            assert [(r.name, r.value, r.ok) for r in a.results] == [(r.name, r.value, r.ok) for r in b.results]
    for run in alone:
        one, flips, bad, again = run.results
        assert one.value == pytest.approx(1 / 6, rel=1e-6) and flips.value == pytest.approx(11 / 3, rel=1e-6)
        assert not bad.ok and again.value == flips.value and again.name == "flips_again"


def test_each_question_is_asked_once_and_every_property_keeps_its_number():
    from generator.engines.prism.commands import distinct

    a = NamedProperty(name="a", text="P=? [ F x=1 ]", line=1)
    b = NamedProperty(name="b", text="P=? [ F x=2 ]", line=2)
    a2 = NamedProperty(name="a2", text="P=? [ F x=1 ]", line=3)
    unique, numbers = distinct([a, b, a2, b])
    assert unique == [a, b] and numbers == [1, 2, 1, 2]
