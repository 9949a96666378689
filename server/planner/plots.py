"""The plan's pictures (matplotlib, no display):

- distributions.png: the summed miss of every run per option, best option first (a box per
  option over its seeds, the runs as dots, the floor of its BHA as a red tick);
- paths.png: plan view (east/north) and section view (TVD against the vertical section along the
  centre-to-last-target bearing) of the best options: for each, the reference path and the true
  path of its median run, with the floor path of its bent angle and the targets.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from server.planner.files import DISTRIBUTIONS_PNG, PATHS_PNG  # noqa: E402
from server.planner.state import PlanState, median_run  # noqa: E402
from sim_core.planning.options import Option  # noqa: E402

BEST_PATHS = 3


def _option(row: dict) -> Option:
    o = row["option"]
    return Option(o["bent_angle_deg"], o["path"], o["controller"])


def plot_distributions(p: PlanState, rows: list[dict]) -> None:
    rows = [r for r in rows if r.get("runs")]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * len(rows) + 2), 4.8))
    data, labels = [], []
    for i, r in enumerate(rows):
        key = r["option"]["key"]
        seeds = p.settings.seeds if r["stage"] == "confirmed" else p.settings.screen_seeds
        sc = [
            rec["score_m"] if rec["finished"] and rec["score_m"] is not None else np.nan
            for rec in p.runs_of(_option(r), seeds)
        ]
        data.append([v for v in sc if np.isfinite(v)] or [np.nan])
        labels.append(f"{key}{' *' if r['stage'] == 'confirmed' else ''}")
        ax.plot(np.full(len(sc), i + 1) + np.linspace(-0.12, 0.12, len(sc)), sc, "k.", ms=3)
        if r.get("floor_m") is not None:
            ax.plot([i + 0.7, i + 1.3], [r["floor_m"]] * 2, "r-", lw=1.5)
    ax.boxplot(data, whis=(10, 90), showfliers=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("summed miss (m)")
    ax.set_title("runs per option, best first (* confirmed; red: the BHA's floor)")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(p.out / DISTRIBUTIONS_PNG, dpi=110)
    plt.close(fig)


def plot_paths(p: PlanState, rows: list[dict]) -> None:
    targets = np.asarray(p.settings.base.targets, dtype=float)
    last = targets[-1]
    az = math.atan2(last[1], last[0])

    def vs(pts: np.ndarray) -> np.ndarray:
        return pts[:, 0] * math.cos(az) + pts[:, 1] * math.sin(az)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.4))
    drawn_floors: set[float] = set()
    for i, r in enumerate([r for r in rows if r.get("runs")][:BEST_PATHS]):
        key = r["option"]["key"]
        run = median_run(p.runs_of(_option(r)))
        if run is None:
            continue
        c = f"C{i}"
        for pts, st, lab in (
            (np.asarray(run["ref_path_i"]), "--", f"{key} reference"),
            (np.asarray(run["true_path_i"]), "-", f"{key} true (seed {run['seed']})"),
        ):
            ax1.plot(pts[:, 1], pts[:, 0], st, color=c, lw=1.1, label=lab)
            ax2.plot(vs(pts), pts[:, 2], st, color=c, lw=1.1, label=lab)
        a = float(r["option"]["bent_angle_deg"])
        fl = p.floors.get(a)
        if fl is not None and a not in drawn_floors and fl.get("path_i"):
            drawn_floors.add(a)
            pts = np.asarray(fl["path_i"])
            lab = f"floor {a:g}° ({fl['floor_m']:.4f} m)"
            ax1.plot(pts[:, 1], pts[:, 0], ":", color=c, lw=1.5, label=lab)
            ax2.plot(vs(pts), pts[:, 2], ":", color=c, lw=1.5, label=lab)
    ax1.plot(targets[:, 1], targets[:, 0], "ro", label="targets")
    ax2.plot(vs(targets), targets[:, 2], "ro", label="targets")
    ax1.set_xlabel("east (m)")
    ax1.set_ylabel("north (m)")
    ax1.set_title("plan view")
    ax1.set_aspect("equal", adjustable="datalim")
    ax2.set_xlabel(f"vertical section along {math.degrees(az) % 360:.0f}° (m)")
    ax2.set_ylabel("TVD (m)")
    ax2.invert_yaxis()
    ax2.set_title("section view")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax2.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(p.out / PATHS_PNG, dpi=110)
    plt.close(fig)


def write_plots(p: PlanState, rows: list[dict]) -> None:
    """Both pictures into the plan's directory."""
    plot_distributions(p, rows)
    plot_paths(p, rows)
