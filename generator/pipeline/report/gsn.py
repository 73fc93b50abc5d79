"""The assurance case in Goal Structuring Notation, laid out from the run.

Top goal (the system meets its requirements in the verified scope) in the context of the
parameters and the model scope, under the assumption of the finite model's approximation;
a strategy (argue over each requirement); one goal per requirement, each supported by a
solution (its evidence: points, engine, model hashes, smallest margin) and set in its
context (the rationale) and, where the requirement has expected failures, a justification.
With the game layer (issue 26) each requirement also has its game evidence as a solution
node Sg (statistical model checking), and the top goal the game's assumptions A1.
Only geometry and wrapped text are computed here; templates/report/gsn.svg.j2 draws it.
"""

from __future__ import annotations

__all__ = ["COL", "Diagram", "Edge", "GOAL_H", "GOAL_W", "LINE", "Node", "SIDE_W", "assurance_case"]

import textwrap
from dataclasses import dataclass
from typing import Sequence

from generator.pipeline.report.requirements_view import RequirementView, signed

COL = 345  # width of one requirement's column
GOAL_W, GOAL_H = 290, 78
SIDE_W = 150  # context / justification boxes under a goal
LINE = 13  # text line height


@dataclass(frozen=True)
class Node:
    id: str
    kind: str  # goal | strategy | solution | context | assumption | justification
    x: float  # centre
    y: float  # top
    w: float
    h: float
    lines: tuple[str, ...]
    status: str = ""  # verdict colour of goals and solutions
    href: str = ""


@dataclass(frozen=True)
class Edge:
    points: tuple[tuple[float, float], ...]  # a polyline; the arrowhead is at the last point
    kind: str  # "supported" (filled arrowhead) | "context" (hollow arrowhead)

    @property
    def path(self) -> str:
        return " ".join(f"{x:.1f},{y:.1f}" for x, y in self.points)


def _line(x1: float, y1: float, x2: float, y2: float, kind: str) -> Edge:
    return Edge(((x1, y1), (x2, y2)), kind)


@dataclass(frozen=True)
class Diagram:
    width: float
    height: float
    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]


def _wrap(text: str, chars: int, max_lines: int) -> tuple[str, ...]:
    lines = textwrap.wrap(text, chars) or [""]
    if len(lines) > max_lines:
        lines = lines[:max_lines]
        lines[-1] = lines[-1][: max(0, chars - 1)].rstrip() + "…"
    return tuple(lines)


def _box(
    id_: str,
    kind: str,
    x: float,
    y: float,
    w: float,
    head: str,
    body: str,
    chars: int,
    max_lines: int,
    status: str = "",
    href: str = "",
) -> Node:
    lines = (head, *_wrap(body, chars, max_lines)) if body else (head,)
    return Node(id_, kind, x, y, w, LINE * len(lines) + 16, lines, status, href)


def assurance_case(
    views: Sequence[RequirementView], *, scope: str, parameters: str, approximation: str, overall: str, game: str = ""
) -> Diagram:
    """``game``: the game layer's assumptions (reference robot, test, error bounds); when
    given, each requirement also has its game evidence as a solution node Sg."""
    n = max(1, len(views))
    inner = max(3, n) * COL
    width = inner + 60  # room right of the last column for its justification edge
    cx = 20 + inner / 2
    nodes: list[Node] = []
    edges: list[Edge] = []
    g0 = _box(
        "G0",
        "goal",
        cx,
        10,
        360,
        "G0 (claim)",
        f"The robot strategies meet every requirement in the verified scope: {overall}",
        52,
        3,
        status=overall,
        href="#summary",
    )
    c0 = _box("C0", "context", 20 + 130, 14, 260, "C0 (context)", f"{scope}; {parameters}", 42, 5, href="#parameters")
    a0 = _box(
        "A0", "assumption", 20 + inner - 130, 16, 240, "A0 (assumption)", approximation, 34, 4, href="#approximations"
    )
    nodes += [g0, c0, a0]
    if game:
        a1 = _box(
            "A1",
            "assumption",
            20 + inner - 130,
            a0.y + a0.h + 26,
            240,
            "A1 (assumption: game)",
            game,
            34,
            6,
            href="#game",
        )
        nodes.append(a1)
        edges.append(
            Edge(
                (
                    (cx + g0.w / 2, g0.y + g0.h * 0.8),
                    (a1.x - a1.w / 2 - 30, a1.y + a1.h / 2),
                    (a1.x - a1.w / 2 - 8, a1.y + a1.h / 2),
                ),
                "context",
            )
        )
    edges += [
        _line(cx - g0.w / 2, g0.y + g0.h / 2, c0.x + c0.w / 2, c0.y + c0.h / 2, "context"),
        _line(cx + g0.w / 2, g0.y + g0.h / 2, a0.x - a0.w / 2, a0.y + a0.h / 2, "context"),
    ]
    top = max(n.y + n.h for n in nodes) + 30
    s0 = _box(
        "S0",
        "strategy",
        cx,
        top,
        380,
        "S0 (strategy)",
        "Argument over each requirement, checked on every point of the sweep "
        "(robot, strategy, task mix) by probabilistic model checking",
        56,
        3,
        href="#matrix",
    )
    nodes.append(s0)
    edges.append(_line(cx, g0.y + g0.h, cx, s0.y, "supported"))
    gy = s0.y + s0.h + 40
    x0 = cx - n * COL / 2 + COL / 2
    bottom = gy
    for i, v in enumerate(views):
        x = x0 + i * COL
        g = _box(
            f"G{i + 1}",
            "goal",
            x,
            gy,
            GOAL_W,
            f"G{i + 1}: {v.name} ({v.status})",
            f"{v.text} holds at every point in scope ({v.scope})",
            42,
            3,
            status=v.status,
            href=f"#{v.anchor}",
        )
        nodes.append(g)
        edges.append(_line(cx, s0.y + s0.h, x, gy, "supported"))
        sy = gy + g.h + 30
        ev = v.evidence
        engines = sorted({e.engine for e in ev if e.engine})
        models = len({e.model_sha256 for e in ev if e.model_sha256})
        margin = (
            f"worst {signed(v.worst_margin)}"
            if v.worst_margin is not None
            else f"min margin {signed(v.min_margin) or 'n/a'}"
        )
        sol_lines = (
            f"Sn{i + 1} (evidence)",
            f"{len(ev)} verdicts",
            ", ".join(engines) or "-",
            f"{models} model hash{'es' if models != 1 else ''}",
            margin,
        )
        r = 70
        sol = Node(
            f"Sn{i + 1}", "solution", x - COL / 4 - 8, sy, 2 * r, 2 * r, sol_lines, v.status, f"#{v.anchor}-evidence"
        )
        nodes.append(sol)
        edges.append(_line(x - 40, gy + g.h, sol.x, sy, "supported"))
        side_x = x + COL / 4 + 4
        c = _box(
            f"C{i + 1}",
            "context",
            side_x,
            sy,
            SIDE_W,
            f"C{i + 1} (rationale)",
            v.rationale or "no rationale given",
            23,
            5,
            href=f"#{v.anchor}",
        )
        nodes.append(c)
        edges.append(_line(x + 40, gy + g.h, side_x, sy, "context"))
        col_bottom = max(sy + 2 * r, c.y + c.h)
        if game:
            gy2 = sy + 2 * r + 24
            gsol = Node(
                f"Sg{i + 1}",
                "solution",
                x - COL / 4 - 8,
                gy2,
                2 * r,
                2 * r,
                (f"Sg{i + 1} (game)", "statistical", "model checking", *_wrap(v.game_counts, 20, 2)),
                v.status,
                "#game",
            )
            nodes.append(gsol)
            xl = x - COL / 4 - 8 - r - 4  # left of Sn, inside this column
            edges.append(Edge(((x - 40, gy + g.h), (xl, sy + r), (xl, gy2 + r), (gsol.x - r, gy2 + r)), "supported"))
            col_bottom = max(col_bottom, gy2 + 2 * r)
        if v.xfail_reasons:
            reasons = "; ".join(f"({cond}) {why}" for cond, why in v.xfail_reasons)
            j = _box(
                f"J{i + 1}",
                "justification",
                side_x,
                c.y + c.h + 26,
                SIDE_W,
                f"J{i + 1}: {len(v.xfail_reasons)} expected failures",
                reasons,
                19,
                5,
                href="#deviations",
            )
            nodes.append(j)
            # in the context of the goal: routed right of the rationale box
            # (the template draws J and A as ellipses 16 px wider and 12 px taller than the box)
            xr, ym, yj = side_x + SIDE_W / 2 + 26, gy + g.h / 2, j.y + j.h / 2
            edges.append(Edge(((x + GOAL_W / 2, ym), (xr, ym), (xr, yj), (side_x + SIDE_W / 2 + 16, yj)), "context"))
            col_bottom = max(col_bottom, j.y + j.h + 26)
        bottom = max(bottom, col_bottom)
    return Diagram(width, bottom + 12, tuple(nodes), tuple(edges))
