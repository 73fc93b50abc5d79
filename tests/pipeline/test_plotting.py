"""The one style/save helper (generator/pipeline/plotting.py)."""

from __future__ import annotations

from matplotlib.figure import Figure

from generator.pipeline.plotting import save, style


def _figure() -> Figure:
    with style():
        fig = Figure(figsize=(3, 2))
        ax = fig.subplots()
        ax.plot([0, 1, 2], [1, 3, 2], "o-", label="a")
        ax.legend()
    return fig


def test_save_is_byte_reproducible(tmp_path):
    a = save(_figure(), tmp_path / "a", "f")
    b = save(_figure(), tmp_path / "b", "f")
    assert [p.name for p in a] == ["f.png", "f.svg"]
    for pa, pb in zip(a, b):
        assert pa.read_bytes() == pb.read_bytes()
    svg = a[1].read_text()
    assert "<dc:date>" not in svg and b"Software" not in a[0].read_bytes()
    assert [p.name for p in save(_figure(), tmp_path / "c", "g", svg=False)] == ["g.png"]
