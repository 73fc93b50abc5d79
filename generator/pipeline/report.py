"""Certification report: results/report/report.md and a self-contained report.html
(figures embedded as base64 PNG, no external resources: it opens offline).

Every number in the report is read from the same DataFrames that were written to
results/tables, so the two cannot disagree.
"""

from __future__ import annotations

import base64
import html
import platform
import re
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator import __version__
from generator.model.params import Params
from generator.render.prism import MODELS, ROOT


def parameter_table(params: Params) -> pd.DataFrame:
    """Every key of the parameter file with its value and the source comment."""
    rows, section = [], ""
    for line in Path(params.source).read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s.strip("[]")
            continue
        m = re.match(r"^([A-Za-z_0-9]+)\s*=\s*(.*?)\s*(?:#\s*(.*))?$", s)
        if m and not s.startswith("#"):
            rows.append({"parameter": f"{section}.{m.group(1)}", "value": m.group(2),
                         "source": (m.group(3) or "").strip()})
    return pd.DataFrame(rows)


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                             text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True, timeout=10).stdout
        return out.stdout.strip() + (" (with uncommitted changes)" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git checkout)"


def _storm_version() -> str:
    import stormpy

    return f"stormpy {stormpy.__version__}, {stormpy.info.storm_long_version()}"


def _verdict_frame(verdicts: Sequence[Any]) -> pd.DataFrame:
    return pd.DataFrame([{
        "requirement": v.requirement.name, "PCTL": v.requirement.text,
        "robot": v.point["robot"], "strategy": v.point["strategy"], "p": v.point["p"],
        "verdict": v.status, "value": v.value, "bound": f"{v.requirement.op} {v.requirement.bound:g}",
        "margin": v.margin, "note": v.expected_failure or v.error or ""} for v in verdicts])


def write_report(*, results: Path, params: Params, records: Sequence[dict[str, Any]],
                 df: pd.DataFrame, verdicts: Sequence[Any], goldens: Sequence[Any],
                 comparison: pd.DataFrame, agreement: tuple[int, int], belief: pd.DataFrame,
                 figures: Sequence[Path], stale: Sequence[str], wall_seconds: float
                 ) -> dict[str, Path]:
    out = results / "report"
    out.mkdir(parents=True, exist_ok=True)
    vf = _verdict_frame(verdicts)
    ptab = parameter_table(params)
    model_hashes = sorted({(r["model"]["path"], r["model"]["sha256"]) for r in records
                           if r.get("status") == "ok"})
    counts = vf["verdict"].value_counts().to_dict() if not vf.empty else {}
    kinds = sorted({k for r in records if r.get("status") == "ok"
                    for k in (x["kind"] for x in r["runs"][0]["results"])})
    states = sorted({r["runs"][0]["states"] for r in records if r.get("status") == "ok"})
    prov = pd.DataFrame([
        ("toolkit", f"hrc-trust-verify {__version__}"), ("git commit", _git_commit()),
        ("engine", _storm_version()), ("PRISM", "not used (stormpy engine)"),
        ("parameters", f"{Path(params.source).name} sha256 {params.digest()}"),
        ("date (UTC)", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S")),
        ("machine", f"{platform.node()} {platform.machine()} {platform.python_version()}"),
        ("run time", f"{wall_seconds:.0f} s"),
    ], columns=["item", "value"])
    hashes = pd.DataFrame(model_hashes, columns=["model", "sha256"])
    cmp_cells = comparison[comparison["sign_agrees"].notna()] if not comparison.empty else comparison
    gold = pd.DataFrame([{"properties": g.props, "model": g.model, "passed": g.passed,
                          "failed": g.failed, "unsupported": g.unsupported} for g in goldens])
    metrics = [c for c in ("efficiency", "accuracy", "fatigue_end", "fatigue_mean", "trust_end",
                           "trust_mean", "checks", "rexec", "errors") if c in df]
    summary = df[["robot", "strategy", "p", *metrics]] if not df.empty else df

    exactness = (
        "All DTMC values are computed by Storm's sparse engine in floating point (precision "
        "1e-10). The runner checks the paper's `F \"end\"` properties on the compact form of each "
        "DTMC (no round counter; step-bounded C<=K, I=K, F[K,K] with K = 1+3N), which gives the "
        "same numbers exactly (generator/compact.py; tested property by property in exact "
        "arithmetic), so the model sizes above are those of the compact form; properties that "
        "cannot be translated run on the full DTMC of models/. Requirement verdicts are Storm's "
        "answers on the finite model. "
        "The finite model approximates the paper's game in two documented places: the robot's "
        "trust estimate (canonical belief per estimate, mean-preserving randomised rounding) and "
        "the fatigue level chain (equivalent-time work step, mean-preserving split). The "
        "belief-approximation table compares the DTMC with a seeded Monte Carlo simulation of "
        "the exact Bayes filter and the continuous fatigue curve; those are *estimates* with 95 % "
        "confidence intervals. POMDP results (beyond-the-paper section) are lower and upper "
        "bounds labelled with their method; MDP values are full-information optima, an upper "
        "bound for any robot that does not see trust, never presented as POMDP values.")
    sections: list[tuple[str, str, Any]] = [
        ("What was verified", "text",
         f"Models: DTMC form (strategy switch x: 0 no-trust, 1 single-round, 2 multi-round "
         f"ISTSG); strategies {', '.join(sorted({r['point']['strategy'] for r in records}))}; "
         f"robots {', '.join(sorted({r['point']['robot'] for r in records}))}; design task mixes "
         f"P(nrm) {', '.join(f'{m:g}' for m in sorted({r['point']['design_mix'] for r in records}, reverse=True))}, "
         f"each evaluated at p = its design mix; {len(records)} sweep points "
         f"({sum(1 for r in records if r.get('status') != 'ok')} failed); model sizes "
         f"{', '.join(str(s) for s in states)} states. Result kinds: {', '.join(kinds)}. "
         + ("Committed models/ match a fresh render." if not stale else
            "STALE MODELS: " + "; ".join(stale))),
        ("Exactness and approximations", "text", exactness),
        ("Requirements", "text",
         f"{counts.get('PASS', 0)} passed, {counts.get('FAIL', 0)} failed, "
         f"{counts.get('XFAIL', 0)} expected failures (documented in properties/requirements.props), "
         f"{counts.get('XPASS', 0)} unexpected passes, {counts.get('ERROR', 0)} errors."),
        ("Requirement verdicts", "table", vf),
        ("Results per point", "table", summary),
        ("Paper comparison (Tables 3-5, high robot)", "text",
         f"Relative difference of multi-round vs the other model, ours beside the paper's. "
         f"Sign agreement: {agreement[0]} of {agreement[1]} cells. 'row mean' is the mean of the "
         f"five cells; 'ratio of means' is the relative difference of the mean values (the paper's "
         f"'Mean' column is neither)."),
        ("Paper comparison table", "table", comparison),
        ("RESULT goldens (hrc check --test)", "table", gold),
        ("Approximation error of the finite model (DTMC vs exact Bayes filter and continuous fatigue, simulated; high robot)", "table", belief),
        ("Parameters and their sources", "table", ptab),
        ("Provenance", "table", prov),
        ("Model files", "table", hashes),
    ]
    md = ["# Certification report: trust-aware robot strategies for warehouse picking", ""]
    body = []
    for title, kind, content in sections:
        md += [f"## {title}", ""]
        body.append(f"<h2>{html.escape(title)}</h2>")
        if kind == "text":
            md += [content, ""]
            body.append(f"<p>{html.escape(content)}</p>")
        else:
            if content is None or content.empty:
                md += ["(none)", ""]
                body.append("<p>(none)</p>")
            else:
                md += [content.to_markdown(index=False, floatfmt=".6g"), ""]
                body.append(content.to_html(index=False, float_format=lambda v: f"{v:.6g}",
                                            border=0, classes="t", na_rep=""))
    beyond = results / "beyond"
    extra_figs: list[Path] = []
    if (beyond / "optimality_gap.md").exists():
        intro = ("Computed by `make beyond` (hrc beyond, about 10 minutes), not re-run by `make "
                 "verify`; each table row carries its own provenance (model sha256, engine, "
                 "rounds, bound type).")
        md += ["## Beyond the paper: optimality gap and robustness", "", intro, ""]
        body.append("<h2>Beyond the paper: optimality gap and robustness</h2>"
                    f"<p>{html.escape(intro)}</p>")
        for name in ("optimality_gap", "robustness", "estimator", "statistical"):
            f = beyond / f"{name}.md"
            if f.exists():
                text = f.read_text()
                md += [text, ""]
                body.append(f"<pre>{html.escape(text)}</pre>")
        extra_figs = sorted(beyond.glob("*.png"))
    md += ["## Figures", ""]
    body.append("<h2>Figures</h2>")
    for fig in [*figures, *extra_figs]:
        if fig.suffix != ".png":
            continue
        rel = Path("..") / fig.relative_to(results)
        md += [f"![{fig.stem}]({rel.as_posix()})", ""]
        data = base64.b64encode(fig.read_bytes()).decode()
        body.append(f'<figure><img alt="{fig.stem}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{html.escape(fig.stem)}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
             "table.t{border-collapse:collapse;font-size:12px;margin-bottom:1em}"
             "table.t td,table.t th{border:1px solid #ccc;padding:2px 6px}"
             "img{max-width:100%}figure{margin:1em 0}")
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<title>HRC certification report</title>"
            f"<style>{style}</style></head><body>"
            "<h1>Certification report: trust-aware robot strategies for warehouse picking</h1>"
            + "\n".join(body) + "</body></html>\n")
    md_path, html_path = out / "report.md", out / "report.html"
    md_path.write_text("\n".join(md) + "\n")
    html_path.write_text(page)
    return {"md": md_path, "html": html_path}
