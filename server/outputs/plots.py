"""PNG plots of a run (matplotlib's object API: no pyplot, no backend chosen, no display).

- path.png: the well in 3-D, in plan view (north/east) and in section view (TVD against the
  vertical section along the centre-to-last-target bearing): reference, true, estimated, targets;
- drilling.png: WOB, ROP, HM position and speed, TD command, the state timeline.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import BinaryIO

import numpy as np

from sim_core.record import RunResult
from sim_core.supervisor import Mode
from sim_core.units import m_s_to_cm_min

MODE_ORDER = [m.value for m in Mode]


def _section(p: np.ndarray, az: float) -> np.ndarray:
    return p[:, 0] * math.cos(az) + p[:, 1] * math.sin(az)


def plot_path(result: RunResult, path: Path | BinaryIO, targets: np.ndarray) -> Path | BinaryIO:
    """Draw the well path (3-D, plan, section) into `path` (a file name or a binary buffer), PNG."""
    ref = result.path.points_i
    tru = result.true_path_i
    est = result.est_path_i
    last = targets[-1]
    az = math.atan2(last[1], last[0])
    from matplotlib.figure import Figure  # a slow import: only when drawing

    fig = Figure(figsize=(15, 5.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    for pts, lab, st in (
        (ref, "reference", "k--"),
        (tru, "true", "C0-"),
        (est, "estimated", "C1-"),
    ):
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], st, label=lab, lw=1.2)
    ax.scatter(targets[:, 0], targets[:, 1], targets[:, 2], c="r", s=40, label="targets")
    ax.invert_zaxis()
    ax.set_xlabel("north (m)")
    ax.set_ylabel("east (m)")
    ax.set_zlabel("TVD (m)")
    ax.set_title("well path (3-D)")
    ax.legend(loc="upper left", fontsize=8)

    ax2 = fig.add_subplot(1, 3, 2)
    for pts, lab, st in (
        (ref, "reference", "k--"),
        (tru, "true", "C0-"),
        (est, "estimated", "C1-"),
    ):
        if len(pts):
            ax2.plot(pts[:, 1], pts[:, 0], st, label=lab)
    ax2.plot(targets[:, 1], targets[:, 0], "ro", label="targets")
    ax2.set_xlabel("east (m)")
    ax2.set_ylabel("north (m)")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_title("plan view")
    ax2.grid(True, alpha=0.3)

    ax3 = fig.add_subplot(1, 3, 3)
    for pts, lab, st in (
        (ref, "reference", "k--"),
        (tru, "true", "C0-"),
        (est, "estimated", "C1-"),
    ):
        if len(pts):
            ax3.plot(_section(pts, az), pts[:, 2], st, label=lab)
    ax3.plot(_section(targets, az), targets[:, 2], "ro", label="targets")
    ax3.invert_yaxis()
    ax3.set_xlabel(f"vertical section along {math.degrees(az) % 360:.0f}° (m)")
    ax3.set_ylabel("TVD (m)")
    ax3.set_title("section view")
    ax3.grid(True, alpha=0.3)
    # fixed margins: a tight layout would draw the figure twice to measure it
    fig.subplots_adjust(left=0.03, right=0.98, bottom=0.11, top=0.93, wspace=0.4)
    fig.savefig(path, dpi=110)
    return path


def plot_drilling(result: RunResult, path: Path | BinaryIO) -> Path | BinaryIO:
    """Draw the drilling curves (WOB, ROP, HM, TD, state) into `path` (file or buffer), PNG."""
    frames = result.frames
    t = np.array([f.t_s for f in frames])

    def col(k):
        return np.array([getattr(f, k) for f in frames], dtype=float)

    from matplotlib.figure import Figure  # a slow import: only when drawing

    fig = Figure(figsize=(12, 14))
    axes = fig.subplots(6, 1, sharex=True)
    axes[0].plot(t, col("wob_n"), lw=0.8)
    axes[0].set_ylabel("WOB (N)")
    if frames[0].truth is not None:
        true_rop = np.array([f.truth.rop_m_s for f in frames], dtype=float)
        axes[1].plot(t, m_s_to_cm_min(true_rop), lw=0.8, label="true")
    axes[1].plot(t, m_s_to_cm_min(col("est_rop_m_s")), lw=0.8, label="estimated")
    axes[1].set_ylabel("ROP (cm/min)")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, col("hm_pos_m"), lw=0.8)
    axes[2].set_ylabel("HM position (m)")
    axes[3].plot(t, col("hm_rpm"), lw=0.8, label="measured")
    axes[3].plot(t, col("cmd_hm_rpm"), lw=0.6, alpha=0.7, label="command")
    axes[3].set_ylabel("HM speed (RPM)")
    axes[3].legend(fontsize=8)
    axes[4].plot(t, col("cmd_td_rpm"), lw=0.6)
    axes[4].set_ylabel("TD command (RPM)")
    modes = [f.mode for f in frames]
    idx = np.array([MODE_ORDER.index(m) for m in modes])
    axes[5].step(t, idx, where="post")
    axes[5].set_yticks(range(len(MODE_ORDER)))
    axes[5].set_yticklabels(MODE_ORDER, fontsize=7)
    axes[5].set_ylabel("state")
    axes[5].set_xlabel("time (s)")
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.subplots_adjust(left=0.12, right=0.98, bottom=0.04, top=0.99, hspace=0.12)
    fig.savefig(path, dpi=100)
    return path


def write_plots(result: RunResult, out: Path) -> list[Path]:
    """Write path.png and drilling.png into the directory `out`."""
    targets = np.asarray(result.summary.get("targets") or [], dtype=float)
    if targets.size == 0:
        targets = np.zeros((0, 3))
    return [
        plot_path(result, out / "path.png", targets),
        plot_drilling(result, out / "drilling.png"),
    ]
