"""Figures: files written, byte-identical re-runs, and the plotted numbers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from generator.model import fatigue as fat
from generator.pipeline import figures as F
from generator.model.params import load_params

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def df():
    rows = []
    for robot, shift in (("high", 0.0), ("low", -1.0)):
        for s_i, strat in enumerate(("no-trust", "single-round", "multi-round")):
            for p in (0.1, 0.3, 0.5, 0.7, 0.9):  # deliberately not in plot order
                rows.append(
                    {
                        "robot": robot,
                        "strategy": strat,
                        "p": p,
                        "trust_end": 4.5 + shift + 0.3 * s_i - p,
                        "efficiency": 1500.0 + 100 * s_i + 200 * p + 50 * shift,
                        "fatigue_end": 2.0 + s_i - p,
                        "accuracy": 0.95 - 0.02 * s_i + 0.01 * shift,
                    }
                )
    return pd.DataFrame(rows)


def _render_all(params, df, out):
    return {
        "fig6": F.fig6_fatigue(params, out),
        "fig7": F.fig7_trust_matrices(params, out),
        "fig8": F.fig8_intervention(params, out),
        "fig11": F.fig11_trust(df, out),
        "fig12": F.fig12_efficiency(df, out),
        "fig13": F.fig13_fatigue(df, out),
        "fig14": F.fig14_accuracy(df, out, 0.9),
    }


@pytest.fixture(scope="module")
def rendered(params, df, tmp_path_factory):
    """Each figure drawn twice: once by its own function, once through the wrappers."""
    first = _render_all(params, df, tmp_path_factory.mktemp("figs_a"))
    b = tmp_path_factory.mktemp("figs_b")
    wrapped = F.model_figures(params, b) + F.result_figures(df, b, 0.9)
    return first, wrapped


def test_each_function_writes_png_and_svg(rendered):
    first, _ = rendered
    for name, paths in first.items():
        assert [p.suffix for p in paths] == [".png", ".svg"], name
        png, svg = paths
        assert png.name.startswith(name + "_")
        data = png.read_bytes()
        assert data[:8] == PNG_MAGIC, name
        assert len(data) > 1000, name
        text = svg.read_text(encoding="utf-8")
        assert "<svg" in text and len(text) > 1000, name


def test_reruns_are_byte_identical(rendered):
    first, wrapped = rendered
    again = {p.name: p for p in wrapped}
    for name, paths in first.items():
        for a in paths:
            assert a.read_bytes() == again[a.name].read_bytes(), f"{name}: {a.name} differs between runs"


def test_no_pyplot_figures_left_open(rendered):
    import matplotlib.pyplot as plt

    assert plt.get_fignums() == []


def test_svg_has_no_date(rendered):
    first, _ = rendered
    for paths in first.values():
        assert "<dc:date>" not in paths[1].read_text(encoding="utf-8")


def test_wrappers_return_all_paths(rendered):
    first, wrapped = rendered
    assert len(wrapped) == 14
    assert [p.name for p in wrapped] == [p.name for paths in first.values() for p in paths]
    assert all(p.exists() and p.stat().st_size > 0 for p in wrapped)


# ----------------------------------------------------------------- Fig. 6 numbers


def _S(x):
    return 1.0 / (1.0 + math.exp(-x))


def test_fig6_continuous_series_matches_the_formula(params):
    f = params.fatigue
    s = F.fatigue_series(params)
    pattern = [True] * 40 + [False] * 30 + [True] * 30
    assert s["work"].tolist() == pattern
    np.testing.assert_array_equal(s["continuous"], fat.continuous_curve(f, pattern))

    k, th, fmax, kr = f.k_work, f.t_half, f.F_max, f.k_rest

    def work(t, t0, f0):  # F_work(t) = [S(k(t-t0-t_half)) - S(-k t_half)] (F_max - F(t0)) + F(t0)
        return (_S(k * (t - t0 - th)) - _S(-k * th)) * (fmax - f0) + f0

    f40 = work(40, 0, 0.0)
    f70 = f40 * math.exp(-kr * 30)
    expected = {
        0: 0.0,
        10: work(10, 0, 0.0),
        20: work(20, 0, 0.0),
        40: f40,
        50: f40 * math.exp(-kr * 10),
        70: f70,
        80: work(80, 70, f70),
        100: work(100, 70, f70),
    }
    for t, v in expected.items():
        assert s["continuous"][t] == pytest.approx(v, abs=1e-12), t
    # continuity at the switches: no jump at t = 40 or 70
    assert abs(s["continuous"][41] - s["continuous"][40]) < 1.0
    assert s["continuous"][71] > s["continuous"][70]


def test_fig6_chain_series(params):
    s = F.fatigue_series(params)
    f = params.fatigue
    assert s["chain"][0] == 0.0
    rows = fat.level_tables(params)["work"]
    assert s["chain_level"][1] == pytest.approx(fat.expected_level(rows[0]), abs=1e-12)
    np.testing.assert_allclose(s["chain"], s["chain_level"] * f.F_max / f.levels)
    d = np.diff(s["chain"])
    assert (d[:40] >= -1e-12).all() and (d[40:70] <= 1e-12).all() and (d[70:] >= -1e-12).all()


def test_fig6_plots_the_series(params):
    fig = F.build_fig6(params)
    s = F.fatigue_series(params)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    cont = next(ln for lab, ln in lines.items() if lab.startswith("continuous"))
    chain = next(ln for lab, ln in lines.items() if lab.startswith("discretised"))
    np.testing.assert_array_equal(cont.get_ydata(), s["continuous"])
    np.testing.assert_array_equal(chain.get_ydata(), s["chain"])
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("continuous" in t for t in legend) and any("discretised" in t for t in legend)
    # the spell chain's expectation lies on the paper's curve (no spell reaches its cap here)
    spells = next(ln for lab, ln in lines.items() if lab.startswith("spell chain"))
    np.testing.assert_allclose(spells.get_ydata(), s["continuous"], atol=1e-4)


def test_fig6_custom_pattern(params):
    pat = [True] * 5 + [False] * 5
    s = F.fatigue_series(params, pat)
    assert len(s["t"]) == len(s["continuous"]) == len(s["chain"]) == 11
    assert F.expand_pattern([(True, 5), (False, 5)]) == pat
    assert "5 work, 5 rest" in F.build_fig6(params, pat).axes[0].get_xlabel()


# ----------------------------------------------------------------- Fig. 7 / 8 numbers


def test_fig7_expected_next_trust(params):
    s = F.trust_series(params)
    assert len(s) == 8
    for name, d in s.items():
        m = d["matrix"]
        assert m.shape == (7, 7)
        np.testing.assert_allclose(m.sum(axis=1), 1.0, atol=1e-9)
        np.testing.assert_allclose(d["expected"], m @ np.arange(1, 8), atol=1e-12)
    fig = F.build_fig7(params)
    assert sum(1 for ax in fig.axes if ax.images) == 8
    red = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_color() == "red"]
    assert len(red) == 8


def test_fig8_cpx_at_trust_5(params):
    s = F.intervention_series(params)["cpx"]
    i = int(np.argmin(np.abs(s["h"] - 5.0)))
    assert s["h"][i] == pytest.approx(5.0, abs=1e-12)
    want = 1.0 / (1.0 + math.exp(-(3.65 - 0.9 * 5)))
    assert abs(s["p"][i] - want) < 1e-9
    assert abs(s["points"][4] - want) < 1e-6  # quantised table at h = 5
    fig = F.build_fig8(params)
    ys = [ln.get_ydata() for ln in fig.axes[0].get_lines() if ln.get_color() == "tab:red"]
    assert any(len(y) == len(s["p"]) and np.array_equal(y, s["p"]) for y in ys)


# ----------------------------------------------------------------- results


def test_mix_labels_and_order(df):
    assert F.mix_label(0.7) == "[0.7, 0.3]"
    assert F.mix_label(0.9) == "[0.9, 0.1]"
    mixes, table = F.result_table(df, "efficiency", "high")
    assert mixes == [0.9, 0.7, 0.5, 0.3, 0.1]
    assert list(table) == ["no-trust", "single-round", "multi-round"]
    np.testing.assert_allclose(table["no-trust"], [1500 + 200 * p for p in mixes])
    fig = F.build_fig12(df)
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels()]
    assert labels == ["[0.9, 0.1]", "[0.7, 0.3]", "[0.5, 0.5]", "[0.3, 0.7]", "[0.1, 0.9]"]


def test_fig11_line_styles(df):
    fig = F.build_fig11(df)
    styles = {ln.get_label(): ln.get_linestyle() for ln in fig.axes[0].get_lines()}
    assert styles["multi-round, high robot"] == "-"
    assert styles["multi-round, low robot"] == "--"
    assert len(styles) == 6


def test_fig14_requirement_line_and_robot_choice(df):
    fig = F.build_fig14(df, 0.9)
    ax = fig.axes[0]
    ep = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(ep) == 1 and ep[0].get_color() == "black"
    assert list(ep[0].get_ydata()) == [0.9, 0.9]
    assert "high" in ax.get_title()
    # 3 strategies x 5 mixes, high robot only
    assert len(ax.patches) == 15
    heights = sorted({round(p.get_height(), 9) for p in ax.patches})
    assert heights == [0.91, 0.93, 0.95]
    only_low = df[df["robot"] == "low"]
    assert F.pick_robot(only_low) == "low"
    assert "low" in F.build_fig13(only_low).axes[0].get_title()


def test_bad_frames_are_one_line_errors(df):
    with pytest.raises(ValueError, match="lacks column"):
        F.build_fig12(df.drop(columns=["efficiency"]))
    with pytest.raises(ValueError, match="several rows"):
        F.build_fig12(pd.concat([df, df.iloc[:1]]))


def test_model_figures_are_drawn_once_per_parameter_set(params, tmp_path, monkeypatch):
    """Figs. 6-8 depend on the parameters alone: the second call copies the kept files, a
    kept folder missing a file is drawn again, and another parameter set is drawn on its
    own. (A stand-in drawer writes each file's name and the parameter digest; that the kept
    files equal a direct drawing byte for byte is test_reruns_are_byte_identical.)"""
    import generator.pipeline.figures.model as M  # the module whose drawing is replaced

    draws: list[str] = []

    def drawer(p, out):
        draws.append(p.digest())
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for stem in ("fig6_fatigue", "fig7_trust_matrices", "fig8_intervention"):
            for ext in ("png", "svg"):
                (out / f"{stem}.{ext}").write_text(f"{stem}.{ext} {p.digest()}")
                paths.append(out / f"{stem}.{ext}")
        return paths

    monkeypatch.setattr(M, "_draw_model_figures", drawer)
    cache = tmp_path / "cache"
    first = F.model_figures(params, tmp_path / "a", cache=cache)
    second = F.model_figures(params, tmp_path / "b", cache=cache)
    assert len(draws) == 1 and [p.name for p in second] == [p.name for p in first]
    assert [p.read_text() for p in second] == [f"{p.name} {params.digest()}" for p in first]
    (kept,) = [d for d in cache.iterdir() if not d.name.startswith(".")]
    (kept / "fig7_trust_matrices.svg").unlink()
    F.model_figures(params, tmp_path / "c", cache=cache)
    assert len(draws) == 2 and (kept / "fig7_trust_matrices.svg").is_file()
    other = params.replace("fatigue.t_half", 30.0)
    F.model_figures(other, tmp_path / "d", cache=cache)
    assert draws[-1] == other.digest() != params.digest()
    assert len([d for d in cache.iterdir() if not d.name.startswith(".")]) == 2
    assert F.model_figures(params, tmp_path / "e", cache=None)[0].read_text().endswith(params.digest())
    assert len(draws) == 4  # cache=None: drawn, nothing kept
