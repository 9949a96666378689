"""Uncertainty ellipses of the 3-D view: at each target's depth and at each survey station.

Frame {I}: x north, y east, z down, m. An ellipse is the 95 % contour of a 2-D Gaussian
(|x|² ≤ χ²₂(0.95) = −2·ln 0.05 in its principal axes, ≈ 2.45 σ):
- at a target: the forecast crossing of the target plane and its covariance (`TargetHit`,
  the estimate's covariance carried along the arc to the target, SPEC §9), labelled with the
  probability of passing within the scoring radius;
- at a survey station: the station position's covariance from the survey error model
  (`SurveyRecord.position_cov_i`), in the plane normal to the hole at the station.

`UncertaintyView` keeps the nodes (only the session thread writes them) and redraws a target's
ellipse when the Frame's hit forecasts change, the stations' when a survey is booked.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from server.scene_nodes import remove_all, segments
from sim_core.record import RunInfo
from sim_core.survey_mode import SurveyLog
from sim_core.telemetry import sym3_matrix

ELLIPSE_CHI2_95 = -2.0 * math.log(0.05)  # χ²(2 dof) at 95 %: 5.99
ELLIPSE_POINTS = 48
C_HIT_ELLIPSE = (255, 60, 200)
C_SURVEY_ELLIPSE = (60, 220, 230)


def ellipse_points(
    centre_i: np.ndarray, cov_i: np.ndarray, normal_i: np.ndarray | None = None
) -> np.ndarray:
    """(ELLIPSE_POINTS + 1, 3) closed 95 % ellipse of a covariance about `centre_i` ({I}, m).

    With `normal_i` the covariance is first projected on the plane normal to it; without, the
    two largest principal axes of `cov_i` span the ellipse (a covariance that lies in a plane,
    as the target crossing's does, gives exactly that plane).
    """
    c = np.asarray(centre_i, dtype=float)
    cov = np.asarray(cov_i, dtype=float)
    if normal_i is not None:
        n = np.asarray(normal_i, dtype=float)
        n = n / np.linalg.norm(n)
        proj = np.eye(3) - np.outer(n, n)
        cov = proj @ cov @ proj
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    axes = [v[:, j] * math.sqrt(max(w[j], 0.0) * ELLIPSE_CHI2_95) for j in (2, 1)]
    a = np.linspace(0.0, 2.0 * math.pi, ELLIPSE_POINTS + 1)
    return c + np.outer(np.cos(a), axes[0]) + np.outer(np.sin(a), axes[1])


def sym3_cov(parts) -> np.ndarray | None:
    """The 3×3 matrix of (xx, yy, zz, xy, xz, yz), None when not six finite numbers."""
    v = [float(x) for x in parts]
    if len(v) != 6 or not all(math.isfinite(x) for x in v):
        return None
    return sym3_matrix(v)


def hit_label(probability: float, probability_user: float, radii_m: tuple[float, float]) -> str:
    """'P 87 % ≤ 19 mm · 52 % ≤ 10 mm': the label at a target's ellipse."""
    return (
        f"P {100 * probability:.0f} % ≤ {1000 * radii_m[0]:.0f} mm · "
        f"{100 * probability_user:.0f} % ≤ {1000 * radii_m[1]:.0f} mm"
    )


class UncertaintyView:
    """The ellipse nodes of one run: `/uncertainty/target_k` and `/uncertainty/survey/s_n`."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.radii = (0.01905, 0.01)
        self.targets: dict[int, list] = {}  # target index → [ellipse, label]
        self.stations: list = []
        self._hits = None  # the Frame's hit list last drawn
        self._station_key: tuple = ()

    def new_run(self, info: RunInfo) -> None:
        self.clear()
        hit = info.scenario.hit
        self.radii = (hit.scoring_radius_m, hit.user_radius_m)

    def clear(self) -> None:
        remove_all([h for hs in self.targets.values() for h in hs])
        remove_all(self.stations)
        self.targets, self.stations = {}, []
        self._hits, self._station_key = None, ()

    def update(self, frame, survey_log: SurveyLog) -> None:
        """Redraw what changed: the target ellipses from `frame.hits` (a Frame or None), the
        survey stations' from the run's survey log (the record's)."""
        if frame is not None and frame.hits is not self._hits:
            drawn = {h.index: h for h in self._hits or ()}
            self._hits = frame.hits
            for h in frame.hits:
                if h != drawn.get(h.index):  # a passed target's final forecast stays as drawn
                    self._draw_target(h)
        self._draw_stations(survey_log)

    def _draw_target(self, hit) -> None:
        cov = sym3_cov(hit.crossing_cov_i)
        if cov is None or len(hit.crossing_i) != 3:
            return
        k = hit.index
        sc = self.server.scene
        name = f"/uncertainty/target_{k + 1}"
        pts = ellipse_points(np.array(hit.crossing_i), cov)
        # re-adding under the same name replaces the node (fresh bounds on every client)
        ellipse = sc.add_line_segments(
            name, segments(pts), C_HIT_ELLIPSE, thickness=3.0, thickness_units="screen"
        )
        label = sc.add_label(
            f"{name}/label",
            hit_label(hit.probability, hit.probability_user, self.radii),
            position=tuple(float(x) for x in pts[0]),
            font_screen_scale=0.9,
        )
        self.targets[k] = [ellipse, label]

    def _draw_stations(self, survey_log: SurveyLog) -> None:
        recs = [
            r
            for r in survey_log.definitive()
            if r.position_i is not None and r.position_cov_i is not None
        ]
        key = tuple(r.station.md_m for r in recs)
        if key == self._station_key:
            return
        self._station_key = key
        remove_all(self.stations)
        self.stations = []
        sc = self.server.scene
        for n, r in enumerate(recs):
            pts = ellipse_points(np.array(r.position_i), r.position_cov_i, r.station.tangent_i)
            self.stations.append(
                sc.add_line_segments(
                    f"/uncertainty/survey/s{n + 1}",
                    segments(pts),
                    C_SURVEY_ELLIPSE,
                    thickness=2.0,
                    thickness_units="screen",
                )
            )
