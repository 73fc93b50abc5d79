"""results/cache/<kind>/ (pipeline/json_cache.py): an answer is computed once per key, read
back after, recomputed on --force, on a key change (any part, or the code), on a file that
does not read back, and never kept when ``keep`` refuses it."""

from __future__ import annotations

from generator.pipeline.json_cache import cached_json, json_key


def _counted(calls: list[int], value: dict):
    def compute():
        calls.append(1)
        return value

    return compute


def test_an_answer_is_computed_once_per_key(tmp_path):
    calls: list[int] = []
    kw = dict(dump=lambda v: v, load=lambda v: v, folder=tmp_path)
    assert cached_json("k", ["a", 1], _counted(calls, {"v": 1.5}), **kw) == {"v": 1.5}
    assert cached_json("k", ["a", 1], _counted(calls, {"v": 9.0}), **kw) == {"v": 1.5}  # read back
    assert len(calls) == 1
    assert cached_json("k", ["a", 2], _counted(calls, {"v": 2.0}), **kw) == {"v": 2.0}  # another part
    assert cached_json("k", ["a", 1], _counted(calls, {"v": 3.0}), force=True, **kw) == {"v": 3.0}
    assert cached_json("k", ["a", 1], _counted(calls, {"v": 4.0}), **kw) == {"v": 3.0}  # force rewrote it
    assert len(calls) == 3


def test_refused_and_unreadable_answers_are_recomputed(tmp_path):
    calls: list[int] = []
    kw = dict(dump=lambda v: v, load=lambda v: {"v": v["v"]}, folder=tmp_path)
    cached_json("k", ["x"], _counted(calls, {"v": "ERROR"}), keep=lambda v: v["v"] != "ERROR", **kw)
    assert not list(tmp_path.rglob("*.json"))
    cached_json("k", ["x"], _counted(calls, {"v": 1}), **kw)
    (path,) = tmp_path.rglob("*.json")
    assert path.name == f"{json_key('k', ['x'])}.json" and path.parent.name == "k"
    path.write_text("{not json")
    assert cached_json("k", ["x"], _counted(calls, {"v": 2}), **kw) == {"v": 2}
    path.write_text('{"w": 1}')  # another shape: load raises KeyError
    assert cached_json("k", ["x"], _counted(calls, {"v": 3}), **kw) == {"v": 3}
    assert len(calls) == 4
    assert cached_json("k", ["x"], _counted(calls, {"v": 5}), dump=lambda v: v, load=lambda v: v, folder=None) == {
        "v": 5
    }
    assert len(calls) == 5


def test_the_key_follows_the_code(monkeypatch):
    import generator.pipeline.json_cache as jc

    before = json_key("k", ["x"])
    monkeypatch.setattr(jc, "code_digest", lambda: "another checkout")
    assert json_key("k", ["x"]) != before
