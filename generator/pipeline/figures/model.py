"""The model's building blocks: paper Figs. 6 (fatigue), 7 (trust matrices), 8 (intervention)."""

from __future__ import annotations

__all__ = [
    "build_fig6",
    "build_fig7",
    "build_fig8",
    "expand_pattern",
    "fatigue_series",
    "fig6_fatigue",
    "fig7_trust_matrices",
    "fig8_intervention",
    "intervention_series",
    "model_figures",
    "trust_series",
]

import shutil
import tempfile
from pathlib import Path
from typing import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from generator.model import fatigue as fat
from generator.model.game import build_tables
from generator.model.human import check_probability
from generator.model.params import SCENARIO_KINDS, TASKS, TRUST_LEVELS, Params
from generator.paths import CACHE
from generator.pipeline.json_cache import json_key
from generator.pipeline.figures.common import (
    DEFAULT_FATIGUE_PATTERN,
    TASK_COLOURS,
    TASK_NAMES,
    KIND_TITLES,
    new_figure,
    save,
    style,
)


def expand_pattern(spells: Sequence[tuple[bool, int]]) -> list[bool]:
    """[(work?, rounds), ...] -> one boolean per round (True = work)."""
    out: list[bool] = []
    for work, n in spells:
        if n < 0:
            raise ValueError(f"fatigue pattern: negative spell length {n}")
        out.extend([bool(work)] * int(n))
    return out


def fatigue_series(params: Params, pattern: Sequence[bool] | None = None) -> dict[str, np.ndarray]:
    """The two Fig. 6 series along a work (True) / rest (False) pattern.

    ``t``: rounds 0..len(pattern); ``continuous``: the exact curve
    (:func:`fatigue.continuous_curve`, F(0) = 0); ``chain``: the expected fatigue
    E[level] * F_max / levels of the discretised level chain started at level 0 (the
    same rested start), the distribution pushed through the work/rest level tables;
    ``chain_level``: the same expectation in level units; ``spells``: E[F] of the spell
    chain (fatigue.spell_chain), which lies on the continuous curve.
    """
    pat = list(expand_pattern(DEFAULT_FATIGUE_PATTERN) if pattern is None else pattern)
    f = params.fatigue
    tables = build_tables(params, next(iter(params.robots)))
    mats = tables.fatigue_np
    levels = np.arange(tables.n_fat, dtype=float)
    dist = np.zeros(tables.n_fat)
    dist[0] = 1.0
    expected = [float(dist @ levels)]
    for work in pat:
        dist = dist @ mats["work" if work else "rest"]
        expected.append(float(dist @ levels))
    chain_level = np.array(expected)
    sp = fat.spell_chain(params)
    vals = np.array([float(v) for v in sp.value])
    sdist = np.zeros(sp.n)
    sdist[sp.initial] = 1.0
    spells = [float(sdist @ vals)]
    step = {m: sp.dense(m) for m in ("work", "rest")}  # once: a 1,254 x 1,254 table from fractions
    for work in pat:
        sdist = sdist @ step["work" if work else "rest"]
        spells.append(float(sdist @ vals))
    return {
        "t": np.arange(len(pat) + 1, dtype=float),
        "spells": np.array(spells),
        "continuous": fat.continuous_curve(f, pat),
        "chain": chain_level * f.F_max / f.levels,
        "chain_level": chain_level,
        "work": np.array(pat, dtype=bool),
    }


def _spells(pattern: np.ndarray) -> list[tuple[bool, int, int]]:
    """(work?, start round, end round) for each maximal spell."""
    out: list[tuple[bool, int, int]] = []
    start = 0
    for i in range(1, len(pattern) + 1):
        if i == len(pattern) or pattern[i] != pattern[start]:
            out.append((bool(pattern[start]), start, i))
            start = i
    return out


def build_fig6(params: Params, pattern: Sequence[bool] | None = None) -> Figure:
    s = fatigue_series(params, pattern)
    f = params.fatigue
    with style():
        fig = new_figure(figsize=(7.0, 4.0))
        ax = fig.add_subplot()
        rest_label = "rest spell"
        for work, a, b in _spells(s["work"]):
            if not work:
                ax.axvspan(a, b, color="0.9", zorder=0, label=rest_label)
                rest_label = "_nolegend_"
        ax.plot(s["t"], s["continuous"], color="tab:blue", lw=2, label="continuous model F(t) (eqs. 8-9)")
        ax.plot(
            s["t"],
            s["chain"],
            color="tab:red",
            lw=1.5,
            ls="--",
            label=f"discretised level chain (fatigue.model=levels): E[level]\u00b7F_max/{f.levels}",
        )
        ax.plot(s["t"], s["spells"], color="black", lw=1.0, ls=":", label="spell chain (fatigue.model=spells): E[F]")
        ax.set_xlim(0, s["t"][-1])
        ax.set_ylim(0, f.F_max * 1.05)
        ax.set_xlabel(
            "round t (work/rest pattern: "
            + ", ".join(f"{b - a} {'work' if w else 'rest'}" for w, a, b in _spells(s["work"]))
            + ")"
        )
        ax.set_ylabel("fatigue F")
        ax.set_title(
            f"Fig. 6: human fatigue (k_work={f.k_work:g}, t_half={f.t_half:g}, k_rest={f.k_rest:g}, F_max={f.F_max:g})"
        )
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
        fig.tight_layout()
    return fig


def fig6_fatigue(params: Params, out_dir: str | Path, pattern: Sequence[bool] | None = None) -> list[Path]:
    """Continuous fatigue curve vs the expected level of the discretised chain."""
    return save(build_fig6(params, pattern), out_dir, "fig6_fatigue")


# --------------------------------------------------------------------------- Fig. 7


def trust_series(params: Params) -> dict[str, dict[str, np.ndarray]]:
    """Per scenario: ``matrix`` (rows = current trust 1..7, the quantised table) and
    ``expected`` E[h' | h] for h = 1..7."""
    tables = build_tables(params, next(iter(params.robots)))
    levels = np.array(TRUST_LEVELS, dtype=float)
    return {name: {"matrix": m, "expected": m @ levels} for name, m in tables.trust_np.items()}


def build_fig7(params: Params) -> Figure:
    series = trust_series(params)
    lo, hi = TRUST_LEVELS[0], TRUST_LEVELS[-1]
    with style():
        fig = new_figure(figsize=(12.0, 6.4))
        axes = fig.subplots(len(TASKS), len(SCENARIO_KINDS), sharex=True, sharey=True, squeeze=False)
        image = None
        for i, task in enumerate(TASKS):
            for j, kind in enumerate(SCENARIO_KINDS):
                ax = axes[i][j]
                name = f"{task}_{kind}"
                s = series[name]
                # x = initial trust (matrix row), y = next trust (matrix column)
                image = ax.imshow(
                    s["matrix"].T,
                    origin="lower",
                    cmap="Blues",
                    vmin=0.0,
                    vmax=1.0,
                    extent=(lo - 0.5, hi + 0.5, lo - 0.5, hi + 0.5),
                    interpolation="nearest",
                )
                ax.plot(TRUST_LEVELS, s["expected"], color="red", lw=1.8, marker="o", ms=3, label="expected next trust")
                ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.6, ls=":", label="h' = h")
                sc = params.trust.scenarios[name]
                ax.set_title(
                    f"{task}: {KIND_TITLES.get(kind, kind)}\n"
                    f"\u03b1={sc.alpha:g}, \u03b2={sc.beta:g}, \u03c3={sc.sigma:g}",
                    fontsize=8,
                )
                ax.set_xticks(TRUST_LEVELS)
                ax.set_yticks(TRUST_LEVELS)
                if i == len(TASKS) - 1:
                    ax.set_xlabel("initial trust h")
                if j == 0:
                    ax.set_ylabel("next trust h'")
        axes[0][0].legend(loc="upper left", fontsize=7)
        fig.suptitle("Fig. 7: trust transition matrices P(h' | h) per scenario (red: expected next trust)")
        # fixed layout (tight_layout would cost one more full draw of 8 heatmaps)
        fig.subplots_adjust(left=0.05, right=0.91, bottom=0.08, top=0.87, wspace=0.08, hspace=0.32)
        cax = fig.add_axes((0.925, 0.08, 0.013, 0.79))
        fig.colorbar(image, cax=cax, label="P(h' | h)")
    return fig


def fig7_trust_matrices(params: Params, out_dir: str | Path) -> list[Path]:
    """Heatmap per trust scenario, initial (x) vs next (y) trust, expected value in red."""
    return save(build_fig7(params), out_dir, "fig7_trust_matrices")


# --------------------------------------------------------------------------- Fig. 8


def intervention_series(params: Params, n: int = 601) -> dict[str, dict[str, np.ndarray]]:
    """Per task: continuous ``h``/``p`` = S(c - k h) P0 on [1, 7] (n points; the integer
    levels are on the grid when 6 divides n-1) and the quantised model values
    ``levels``/``points`` = P(check | task, h) at h = 1..7 (exact tables, as floats)."""
    tables = build_tables(params, next(iter(params.robots)))
    h = np.linspace(TRUST_LEVELS[0], TRUST_LEVELS[-1], n)
    levels = np.array(TRUST_LEVELS, dtype=float)
    return {
        t: {
            "h": h,
            "p": np.asarray(check_probability(params, t, h), dtype=float),
            "levels": levels,
            "points": np.array([float(v) for v in tables.check_true[t]]),
        }
        for t in TASKS
    }


def build_fig8(params: Params) -> Figure:
    series = intervention_series(params)
    hu = params.human
    with style():
        fig = new_figure(figsize=(6.4, 4.2))
        ax = fig.add_subplot()
        for t in TASKS:
            s = series[t]
            c = TASK_COLOURS.get(t)
            ax.plot(
                s["h"],
                s["p"],
                color=c,
                lw=2,
                label=f"{TASK_NAMES.get(t, t)}: S({hu.c[t]:g} - {hu.k:g}h)\u00b7{hu.P0[t]:g}",
            )
            ax.plot(
                s["levels"],
                s["points"],
                ls="none",
                marker="o",
                color=c,
                mfc="white",
                mew=1.5,
                label=f"{t}: model table at h = 1..7",
            )
        ax.set_xlim(TRUST_LEVELS[0] - 0.2, TRUST_LEVELS[-1] + 0.2)
        ax.set_ylim(0, 1.02)
        ax.set_xticks(TRUST_LEVELS)
        ax.set_xlabel("human trust h")
        ax.set_ylabel("P(check | task, robot executes, h)")
        ax.set_title("Fig. 8: human intervention probability")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
    return fig


def fig8_intervention(params: Params, out_dir: str | Path) -> list[Path]:
    """P(check | task, trust): continuous curves and the quantised points at 1..7."""
    return save(build_fig8(params), out_dir, "fig8_intervention")


def model_figures(params: Params, out_dir: str | Path, cache: Path | None = CACHE / "figures") -> list[Path]:
    """Figs. 6, 7 and 8. They depend on the parameters alone: drawn once per parameter set,
    code and matplotlib version into ``cache`` (results/cache/figures/<key>/), copied from
    there after (a folder missing a file is drawn again)."""
    names = [f"{n}.{ext}" for n in ("fig6_fatigue", "fig7_trust_matrices", "fig8_intervention") for ext in _FORMATS]
    out = Path(out_dir)
    if cache is None:
        return _draw_model_figures(params, out)
    cache.mkdir(parents=True, exist_ok=True)
    kept = cache / json_key("figures", [params.digest(), matplotlib.__version__, _FORMATS])

    def complete() -> bool:
        return all((kept / n).is_file() for n in names)

    if not complete():
        tmp = Path(tempfile.mkdtemp(dir=cache, prefix=".drawing-"))
        try:
            drawn = sorted(p.name for p in _draw_model_figures(params, tmp))
            if drawn != sorted(names):
                raise ValueError(f"model figures: drew {drawn}, expected {sorted(names)}")
            shutil.rmtree(kept, ignore_errors=True)
            tmp.replace(kept)
        except OSError:  # another process kept the same figures first
            pass
        finally:
            shutil.rmtree(tmp, ignore_errors=True)  # gone already when it became `kept`
        if not complete():
            return _draw_model_figures(params, out)
    out.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copyfile(kept / n, out / n)
    return [out / n for n in names]


_FORMATS = ("png", "svg")  # what save() writes


def _draw_model_figures(params: Params, out_dir: Path) -> list[Path]:
    return fig6_fatigue(params, out_dir) + fig7_trust_matrices(params, out_dir) + fig8_intervention(params, out_dir)
