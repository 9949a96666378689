"""A plan's candidate paths in the live 3-D view (Viser).

For the best options of a plan (plan.json's `candidates`, best first) the layer draws, in one
colour per option: the option's reference path (dashed), the true path of its median run
(solid) and a label "#rank option · median". Points are in {I} (x north, y east, z down; m),
as the rest of the scene.

Who asks for it (the planner page through REST, the Viser panel) only sets what is *wanted*
(`want`: shown or not, which plan — the latest by default — and how many options); the session
thread calls `refresh()`, which reads that plan's plan.json (again only when the file changed)
and redraws when what should be shown changed. So only the session thread writes these nodes,
as the rest of the scene. Nothing is drawn while the plan has no finished run, and nothing when
the twin's run drills other targets than the plan's (a new run with new targets clears it).
"""

from __future__ import annotations

import html
import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from server.planner.output import CANDIDATE_PATHS
from server.scene_nodes import remove_all, segments

if TYPE_CHECKING:
    import viser

ROOT_NODE = "/plan_candidates"
# One colour per rank; none of them is a colour the rest of the scene uses.
PALETTE = [(175, 90, 255), (165, 225, 60), (240, 240, 240), (255, 165, 150), (0, 110, 160)]
LEGEND_STYLE = "font-size:0.8em;line-height:1.7;padding:0 0.6em"
TARGET_MATCH_M = 1e-6  # plan and run drill the same targets when every coordinate is this close

# (plan id or None for the latest plan) → (the plan's id, its plan.json), or None: no such plan
PlanSource = Callable[[str | None], tuple[str, Path] | None]


@dataclass(frozen=True)
class Wanted:
    """What the users asked the 3-D view to show."""

    show: bool = False
    plan_id: str | None = None  # None: the latest plan
    top: int = 3  # how many of the best options (1 to CANDIDATE_PATHS)


def dashed(points: np.ndarray) -> np.ndarray:
    """Every other segment of a polyline (a dashed line from line segments), shape (n, 2, 3)."""
    return segments(points)[::2]


def label_point(points: np.ndarray, rank: int) -> np.ndarray:
    """Where the label of the option ranked `rank` sits on its path: further down for a lower
    rank, so the labels of paths that run close together do not overlap."""
    frac = min(0.45 + 0.1 * (rank - 1), 0.95)
    return points[int(round(frac * (len(points) - 1)))]


class CandidatePaths:
    """The candidate-path layer of one Viser scene (see the module docstring)."""

    def __init__(self, server: viser.ViserServer, source: PlanSource | None) -> None:
        self.server = server
        self.source = source
        self.root = server.scene.add_frame(ROOT_NODE, show_axes=False)  # the options' groups
        self._wanted = Wanted()
        self._lock = threading.Lock()
        self._targets: np.ndarray | None = None
        self._read_cache: tuple[Path, int, dict | None] | None = None
        self._signature: tuple = (None, ())  # (plan id, what is drawn): nothing
        self.nodes: list = []
        self.plan_id: str | None = None  # the plan drawn
        self.drawn: list[dict] = []  # rank, option key, seed, score, median of what is drawn
        self.note = ""  # why nothing is drawn, when nothing is

    # ------------------------------------------------------------------ any thread
    @property
    def wanted(self) -> Wanted:
        return self._wanted

    def want(
        self,
        show: bool | None = None,
        plan_id: str | None = None,
        top: int | None = None,
        latest: bool = False,
    ) -> Wanted:
        """Ask for the candidates to be shown or hidden (of plan `plan_id`, or of the latest plan
        when `latest`), `top` of them; drawn at the session thread's next refresh."""
        with self._lock:
            w = self._wanted
            if show is not None:
                w = replace(w, show=bool(show))
            if plan_id is not None or latest:
                w = replace(w, plan_id=plan_id)
            if top is not None:
                w = replace(w, top=max(1, min(CANDIDATE_PATHS, int(top))))
            self._wanted = w
            return w

    def status(self) -> dict:
        """What is wanted and what is drawn (JSON-ready)."""
        w = self._wanted
        return {
            "show": w.show,
            "plan_id": w.plan_id,
            "top": w.top,
            "shown_plan_id": self.plan_id,
            "drawn": list(self.drawn),
            "note": self.note,
        }

    # ------------------------------------------------------------------ session thread
    def new_run(self, targets_i: np.ndarray) -> None:
        """The twin started a run drilling `targets_i` ({I}, m)."""
        self._targets = np.asarray(targets_i, dtype=float).reshape(-1, 3)

    def _read(self, path: Path) -> dict | None:
        try:
            mtime = path.stat().st_mtime_ns
        except OSError:
            return None
        c = self._read_cache
        if c is not None and c[0] == path and c[1] == mtime:
            return c[2]
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError):
            doc = None  # mid-rename on some file systems: try again next time
        self._read_cache = (path, mtime, doc)
        return doc

    def _same_targets(self, targets) -> bool:
        if self._targets is None:
            return True
        t = np.asarray(targets, dtype=float).reshape(-1, 3)
        return t.shape == self._targets.shape and bool(
            np.all(np.abs(t - self._targets) <= TARGET_MATCH_M)
        )

    def _wanted_candidates(self) -> tuple[str | None, list[dict], str]:
        w = self._wanted
        if not w.show:
            return None, [], "hidden"
        got = None if self.source is None else self.source(w.plan_id)
        if got is None:
            return None, [], "no plan yet" if w.plan_id is None else f"no plan {w.plan_id!r}"
        pid, path = got
        doc = self._read(path)
        if doc is None:
            return pid, [], "the plan has no results yet"
        if not self._same_targets(doc.get("targets", [])):
            return pid, [], "the plan is for other targets than the twin's run"
        cands = (doc.get("candidates") or [])[: w.top]
        return pid, cands, "" if cands else "the plan has no finished run yet"

    def refresh(self) -> bool:
        """Draw what is wanted if it differs from what is drawn; True when the scene changed."""
        pid, cands, note = self._wanted_candidates()
        self.note = note
        sig = (pid, tuple((c["rank"], c["option"]["key"], c["seed"]) for c in cands))
        if sig == self._signature:
            return False
        self._signature = sig
        self.clear()
        self.plan_id = pid if cands else None
        for i, c in enumerate(cands):
            self._draw(i, c)
        return True

    def clear(self) -> None:
        remove_all(self.nodes)
        self.nodes, self.drawn = [], []

    def _draw(self, i: int, c: dict) -> None:
        sc = self.server.scene
        color = PALETTE[i % len(PALETTE)]
        ref = np.asarray(c["ref_path_i"], dtype=float).reshape(-1, 3)
        run = np.asarray(c["true_path_i"], dtype=float).reshape(-1, 3)
        key = c["option"]["key"]
        base = f"{ROOT_NODE}/{i + 1}"
        # one group per option: removing it removes its lines and label
        self.nodes.append(sc.add_frame(base, show_axes=False))
        if len(ref) >= 2:
            sc.add_line_segments(
                f"{base}/reference", dashed(ref), color, thickness=2.0, thickness_units="screen"
            )
        if len(run) >= 2:
            sc.add_line_segments(
                f"{base}/run", segments(run), color, thickness=2.5, thickness_units="screen"
            )
        where = ref if len(ref) else run
        if len(where):
            med = c.get("median_m")
            text = f"#{c['rank']} {key}" + ("" if med is None else f" · {med:.4f} m")
            sc.add_label(
                f"{base}/label",
                text,
                position=tuple(float(v) for v in label_point(where, c["rank"])),
                font_screen_scale=1.0,
            )
        self.drawn.append(
            {
                "rank": c["rank"],
                "option": key,
                "stage": c.get("stage"),
                "seed": c["seed"],
                "score_m": c["score_m"],
                "median_m": c.get("median_m"),
                "color": list(color),
            }
        )

    def legend_html(self) -> str:
        """What is drawn, in its colours (for the panel), or why nothing is."""
        if not self.drawn:
            return f'<div style="{LEGEND_STYLE}"><i>{html.escape(self.note or "nothing shown")}</i></div>'
        items = [f"plan {html.escape(str(self.plan_id))}: dashed reference, solid median run"]
        for d in self.drawn:
            med = "—" if d["median_m"] is None else f"{d['median_m']:.4f} m"
            items.append(
                f'<span style="color:rgb{tuple(d["color"])}">■</span> #{d["rank"]} '
                f"<b>{html.escape(d['option'])}</b> ({html.escape(str(d['stage']))}) "
                f"median {med}, seed {d['seed']}"
            )
        return f'<div style="{LEGEND_STYLE}">' + "<br>".join(items) + "</div>"
