"""`hrc check --test` on files of PRISM's own regression corpus and examples (tests/corpus_prism).

Each ``*.props`` file there is PRISM's (prism-tests/functionality/verify, prism-examples) with
its ``// RESULT`` lines as PRISM ships them, or one written here whose RESULT lines PRISM 4.10
printed (``test_prism_passes_its_own_annotations`` runs ``prism -test`` on those). A file
``MODEL.props`` belongs to ``MODEL``; ``PROPS.args`` and ``MODEL.args`` are read as PRISM's
harness reads them. No annotation may FAIL; the (passed, unsupported) counts are pinned, and
every UNSUPPORTED line says why.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from generator.cli.main import main
from generator.engines.prism import PrismEngine

CORPUS = Path(__file__).resolve().parents[1] / "corpus_prism"
SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed, (\d+) unsupported$")
MODEL_OF = {"dtmcs/herman.pctl": "dtmcs/herman3.pm", "ctmcs/peer2peer.csl": "ctmcs/peer2peer4_4.sm"}
# (passed, unsupported) per file, over all runs of its .args files
EXPECTED = {
    "ctmcs/ctmc_rewards.sm.props": (18, 0),  # R[C<=0] is 0 here (Storm rejects the bound 0)
    "ctmcs/ctmc_rewards2.sm.props": (17, 0),
    "ctmcs/ctmc_rewards_bsccs.sm.props": (14, 0),
    "ctmcs/deadlock_rewards.sm.props": (5, 0),
    "ctmcs/peer2peer.csl": (2, 0),  # R=? [ I=T ]: hrc gave 0.0292 before (issue 30)
    "dtmcs/deadlock_rewards.pm.props": (3, 0),
    "mdps/deadlock_rewards.nm.props": (3, 0),
    "dtmcs/herman.pctl": (10, 0),
    "dtmcs/bounded-reach/bounded-reach-1.pm.props": (150, 0),  # 6 RESULT: Error (negative, empty bounds)
    "dtmcs/bounded-reach/bounded-reach-2.pm.props": (9, 0),
    "pomdps/3x3grid.prism.props": (1, 0),
    "pomdps/3x3grid_bounded.prism.props": (1, 0),  # K=2 from the model's own 3x3grid_bounded.prism.args
    "mdps/multi-pareto/test1.nm.props": (2, 0),  # Pareto curves, PRISM's [(x,y),...] syntax
    "mdps/multi-pareto/test2.nm.props": (1, 0),
    "mdps/multi-pareto/simple2.nm.props": (3, 0),
    # PRISM 4.10 itself fails this one (it keeps the dominated point (12.99995, 3.99999))
    "mdps/multi-pareto/multiobj_dominated_point.prism.props": (1, 0),
    # co-safe LTL rewards by a DFA product (3 RESULT: Error:co-safe in each robot file)
    "dtmcs/rewards/dtmc_rewards.pm.cosafety.props": (81, 0),
    "dtmcs/rewards/cosafe/robot.pm.cosafe.props": (11, 0),
    "ctmcs/rewards/cosafe/robot.sm.cosafe.props": (11, 0),
    "mdps/rewards/cosafe/robot.nm.cosafe.props": (12, 0),
    "dtmcs/pctl/pctl-until.prism.props": (5, 0),
    "dtmcs/dtmc_pctl.pm.props": (30, 0),  # 61 .args lines: float and -exact runs
    "mdps/reach/mdp_simple.nm.props": (3, 0),
    "mdps/ltl/robot.nm.props": (4, 0),  # float and -exact  # a label in the property file used as a state filter
    "mdps/decl.nm.props": (28, 0),  # label/const declarations, func(...), filter(forall, ...), model constants
}
# files whose RESULT lines were written here from PRISM's output, and PRISM's files whose new
# capability (Pareto curves) is checked against PRISM 4.10 itself -> PRISM's switches for them
COUNTED_DIFFERENTLY = {
    "dtmcs/herman.pctl",
    "mdps/decl.nm.props",
}  # PRISM runs a property only for the constants it uses
WRITTEN_HERE = {
    "mdps/deadlock_rewards.nm.props": [],
    "mdps/multi-pareto/test1.nm.props": [],
    "mdps/multi-pareto/test2.nm.props": [],
    "mdps/multi-pareto/simple2.nm.props": [],
    "dtmcs/rewards/dtmc_rewards.pm.cosafety.props": [],
    "dtmcs/rewards/cosafe/robot.pm.cosafe.props": [],
    "ctmcs/rewards/cosafe/robot.sm.cosafe.props": [],
    "mdps/rewards/cosafe/robot.nm.cosafe.props": [],
    "ctmcs/deadlock_rewards.sm.props": [],
    "dtmcs/deadlock_rewards.pm.props": [],
    "dtmcs/herman.pctl": ["-const", "k=1:2:3,K=1:1:4"],
    "mdps/decl.nm.props": ["-const", "k=0:1"],
}


def _files() -> list[str]:
    return sorted(
        str(p.relative_to(CORPUS))
        for p in CORPUS.rglob("*")
        if p.suffix in (".props", ".pctl", ".csl") and not p.name.endswith(".args")
    )


def _model(rel: str) -> Path:
    """PRISM's harness: PROPS names its model up to the model's extension (robot.pm.cosafe.props)."""
    if rel in MODEL_OF:
        return CORPUS / MODEL_OF[rel]
    path = CORPUS / rel
    for ext in (".pm", ".nm", ".sm", ".prism"):
        if ext + "." in path.name:
            return path.with_name(path.name.split(ext + ".")[0] + ext)
    return CORPUS / rel.rsplit(".", 1)[0]


def test_expected_table_covers_the_corpus() -> None:
    assert set(EXPECTED) == set(_files())


@pytest.mark.parametrize("rel", sorted(EXPECTED))
def test_prism_corpus_file(rel: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["check", str(_model(rel)), str(CORPUS / rel), "--test"])
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    m = SUMMARY.match(lines[-1])
    assert m, out[-2000:]
    passed, failed, unsupported = (int(x) for x in m.groups())
    assert failed == 0 and code == 0, out[-3000:]
    assert (passed, unsupported) == EXPECTED[rel], out[-3000:]
    for ln in lines:
        if ln.startswith("UNSUPPORTED"):
            assert " - " in ln and ln.split(" - ", 1)[1].strip(), ln


@pytest.mark.parametrize("rel", sorted(WRITTEN_HERE))
def test_prism_passes_its_own_annotations(rel: str) -> None:
    exe = PrismEngine()._resolve()
    if exe is None:
        pytest.skip("PRISM not installed (set PRISM=/path/to/prism)")
    out = subprocess.run(
        [exe, str(_model(rel)), str(CORPUS / rel), "-test", *WRITTEN_HERE[rel]],
        capture_output=True,
        text=True,
        timeout=600,
    ).stdout
    assert "Testing result: FAIL" not in out and "Error: Testing failed" not in out, out[-2000:]
    assert out.count("Testing result: PASS") == EXPECTED[rel][0] or rel in COUNTED_DIFFERENTLY, out[-2000:]
