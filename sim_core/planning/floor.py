"""The physical floor of a BHA: the smallest summed horizontal miss at the targets' TVDs that any
path drillable with that BHA can reach (SPEC §12).

An optimal-control solve over the planning model of `nmpc_path.plan` (the one model reduced to
5 states — y_c, z_c, θ, ψ, MD — on a TVD grid, tool face φ and slide share f as the inputs): the
curvature is f·DLS with f ∈ [0, 1] (sliding at the full DLS 2α/(L1+L2), rotating straight, or
any mix), the path leaves the pilot hole vertically at the pilot depth (kicking off deeper is
rotating first), and the extra build from WOB is left out (WOB at its nominal value).

The floor is a property of the hole's curvature, so the bit's tilt by α relative to the BHA
axis (`model.bit_direction_ic`) is set to zero here: in the averaged model a change of the slide
share would swing the bit's heading by up to α at once, a kink no real hole has. With that
tilt kept, the thesis BHA would "reach" S3 to 1.5 mm; without it the solve gives SPEC §12's
figures (α = 5.1°: S1 0.006 m, S2 0.008 m, S3 0.025 m; α = 6°: S3 0.004 m; α = 8°: 0).

Several initial guesses (tool faces towards each target) guard against local minima.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sim_core.config import Scenario
from sim_core.model import ModelParams
from sim_core.planning.nmpc_path import plan


@dataclass(frozen=True)
class FloorResult:
    """The floor of one bent angle: summed and per-target horizontal misses (m), the path in {I}."""

    bent_angle_deg: float
    cost_m: float  # Σ horizontal misses at the targets' TVDs, m
    misses_m: tuple[float, ...]  # per target below the kick-off, m
    path_i: np.ndarray  # (N, 3) in {I}, m, from the kick-off
    status: str
    solve_time_s: float
    mean_slide_fraction: float

    def as_dict(self) -> dict:
        """JSON-ready summary (the path left out)."""
        return {
            "bent_angle_deg": self.bent_angle_deg,
            "floor_m": self.cost_m,
            "floor_misses_m": list(self.misses_m),
            "status": self.status,
            "solve_time_s": self.solve_time_s,
            "mean_slide_fraction": self.mean_slide_fraction,
        }


def floor_params(scenario: Scenario, bent_angle_deg: float) -> ModelParams:
    """The scenario's model parameters at `bent_angle_deg`, curvature only (no bit tilt, no WOB
    build)."""
    p = ModelParams.from_scenario(scenario, bent_angle_deg=bent_angle_deg)
    return dataclasses.replace(p, alpha_rad=0.0, wob_build_k=0.0)


def floor_solve(
    scenario: Scenario, bent_angle_deg: float, step_m: float = 0.02, samples: int = 301
) -> FloorResult:
    """The floor of the scenario's targets for a BHA with `bent_angle_deg` (see the module doc).

    step_m: TVD grid of the solve (m); samples: points of the returned path.
    """
    kick = np.array([0.0, 0.0, scenario.operation.pilot_depth_m])
    res = plan(
        kick,
        np.asarray(scenario.targets, dtype=float),
        floor_params(scenario, bent_angle_deg),
        slide_max=1.0,
        step_m=step_m,
        samples=samples,
    )
    return FloorResult(
        bent_angle_deg=float(bent_angle_deg),
        cost_m=float(res.cost_m),
        misses_m=tuple(float(m) for m in res.misses_m),
        path_i=np.asarray(res.path.points_i, dtype=float),
        status=res.status,
        solve_time_s=res.solve_time_s,
        mean_slide_fraction=float(res.info["mean_slide_fraction"]),
    )
