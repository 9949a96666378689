"""The plan request, validated once for the command line and for REST: targets (or a base
scenario), the options to try, seeds, noise, tolerances. A mistake raises PlanError naming the
field (the CLI's flag or the REST body's key)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from server.planner.errors import PlanError
from sim_core.config import Scenario, ScenarioError, format_validation_error, scenario_from_dict
from sim_core.planning.options import (
    CONTROLLERS,
    DEFAULT_TOLERANCE_M,
    NOISE_LEVELS,
    PATH_METHODS,
    Option,
    option_grid,
)

DEFAULT_BENT_ANGLES = [3.0, 4.0, 5.1, 6.0, 8.0]
MAX_RUNS = 20_000  # a request larger than this is a typo, not a plan


class PlanRequest(BaseModel):
    """What to plan. Give `targets` (a competition-day base scenario is built around them) or
    `scenario` (a whole scenario as data, whose targets and settings are the base)."""

    # strict: the JSON Schema is the rule (no "5" for 5); exactly one of targets or scenario
    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        strict=True,
        json_schema_extra={"oneOf": [{"required": ["targets"]}, {"required": ["scenario"]}]},
    )

    # not nullable: a field given is the one meant (exactly one of the two, says `oneOf`)
    targets: list[list[float]] = Field(None, description="[[x, y, z], …] in {I}, m")  # type: ignore[assignment]
    scenario: dict = Field(None, description="a base scenario (as in a scenario file)")  # type: ignore[assignment]
    bent_angles: list[float] = Field(
        default_factory=lambda: list(DEFAULT_BENT_ANGLES), min_length=1, max_length=20
    )
    paths: list[Literal["spline", "circle", "nmpc"]] = Field(
        default_factory=lambda: list(PATH_METHODS), min_length=1
    )
    controllers: list[Literal["pid", "mpc", "nmpc"]] = Field(
        default_factory=lambda: list(CONTROLLERS), min_length=1
    )
    seeds: int = Field(20, ge=1, le=1000, description="seeds per confirmed option")
    screen_seeds: int = Field(3, ge=1, le=1000, description="seeds per option in the screen")
    top_k: int = Field(3, ge=1, le=100, description="options confirmed with all the seeds")
    first_seed: int = Field(1, ge=0, description="seeds are first_seed, first_seed + 1, …")
    noise: Literal["realistic", "none"] = "realistic"
    tolerance_m: list[float] = Field(
        default_factory=lambda: [DEFAULT_TOLERANCE_M],
        min_length=1,
        description="per target (one number: every target), m",
    )

    @model_validator(mode="after")
    def _check(self) -> PlanRequest:
        if (self.targets is None) == (self.scenario is None):
            raise ValueError("give exactly one of targets or scenario")
        for a in self.bent_angles:
            if not 0.0 < a <= 15.0:
                raise ValueError(f"bent_angles: {a:g}° is outside (0, 15]")
        if any(t <= 0.0 for t in self.tolerance_m):
            raise ValueError("tolerance_m: must be > 0")
        return self


@dataclass(frozen=True)
class PlanSettings:
    """A request made concrete: the base scenario, the option grid, the seeds of each stage."""

    request: PlanRequest
    base: Scenario
    options: tuple[Option, ...]
    bent_angles: tuple[float, ...]
    screen_seeds: tuple[int, ...]
    seeds: tuple[int, ...]
    top_k: int
    noise: str
    tolerances_m: tuple[float, ...]

    @property
    def n_targets(self) -> int:
        return len(self.base.targets)

    @property
    def max_runs(self) -> int:
        """Runs of a complete plan (the screen, then the confirmed options' remaining seeds)."""
        n = len(self.options)
        k = min(self.top_k, n)
        return n * len(self.screen_seeds) + k * (len(self.seeds) - len(self.screen_seeds))


def _base_scenario(req: PlanRequest) -> Scenario:
    if req.scenario is not None:
        return scenario_from_dict(req.scenario, source="scenario")
    return scenario_from_dict(
        {
            "name": "plan",
            "description": "competition-day targets",
            "targets": req.targets,
        },
        source="targets",
    )


def settings_from_request(req: PlanRequest) -> PlanSettings:
    """Validate the request against the scenario (targets in the envelope, tolerances per
    target); PlanError names the field."""
    try:
        base = _base_scenario(req)
    except ScenarioError as exc:
        msg = str(exc)
        # "targets: targets: …" reads badly: the pydantic location already names the field
        raise PlanError(msg.replace("targets: targets", "targets", 1)) from None
    n = len(base.targets)
    tol = list(req.tolerance_m)
    if len(tol) == 1:
        tol = tol * n
    if len(tol) != n:
        raise PlanError(f"tolerance_m: give one number or one per target ({n}), got {len(tol)}")
    options = option_grid(req.bent_angles, list(req.paths), list(req.controllers))
    seeds = tuple(range(req.first_seed, req.first_seed + req.seeds))
    screen = seeds[: min(req.screen_seeds, req.seeds)]
    s = PlanSettings(
        request=req,
        base=base,
        options=tuple(options),
        bent_angles=tuple(sorted({o.bent_angle_deg for o in options})),
        screen_seeds=screen,
        seeds=seeds,
        top_k=min(req.top_k, len(options)),
        noise=req.noise,
        tolerances_m=tuple(float(t) for t in tol),
    )
    if s.max_runs > MAX_RUNS:
        raise PlanError(
            f"seeds: {s.max_runs} runs is more than {MAX_RUNS}; use fewer options or seeds"
        )
    return s


def parse_request(data: dict) -> PlanSettings:
    """A request from plain data (REST body, CLI flags); PlanError names the field."""
    try:
        req = PlanRequest.model_validate(data)
    except ValidationError as exc:
        raise PlanError(format_validation_error(exc)) from None
    return settings_from_request(req)


__all__ = ["NOISE_LEVELS", "PlanRequest", "PlanSettings", "parse_request", "settings_from_request"]
