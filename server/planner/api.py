"""REST for plans (`add_plan_routes`): start a plan job, read its progress and results, cancel
it, fetch its files and the scenario of an option to load into the twin.

    POST   /api/plans                  {targets | scenario, bent_angles, paths, controllers,
                                        seeds, screen_seeds, top_k, noise, tolerance_m}
    GET    /api/plans                  the jobs (id, status, progress)
    GET    /api/plans/{id}             status and the plan so far (plan.json)
    DELETE /api/plans/{id}             cancel (the partial plan stays)
    GET    /api/plans/{id}/scenario    ?option=KEY (default: the recommended one): a scenario
    GET    /api/plans/{id}/files/NAME  plan.csv, distributions.png, paths.png, recommended.yaml
    GET    /api/scene/candidates       what the 3-D view shows of a plan's best options
    POST   /api/scene/candidates       {show, plan_id, top}: show or hide them
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Annotated

from fastapi import FastAPI, Query
from fastapi.responses import FileResponse, JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from server.openapi_doc import documented
from server.planner.errors import PlanError
from server.planner.files import DISTRIBUTIONS_PNG, PATHS_PNG, PLAN_CSV, RECOMMENDED
from server.planner.jobs import PlanBusy, PlanJobs
from server.planner.output import CANDIDATE_PATHS
from server.planner.request import PlanRequest, parse_request
from sim_core.planning.options import Option, option_scenario

FILES = {
    PLAN_CSV: "text/csv",
    DISTRIBUTIONS_PNG: "image/png",
    PATHS_PNG: "image/png",
    RECOMMENDED: "application/yaml",
}


class CandidatesRequest(BaseModel):
    """Show or hide a plan's best options' paths in the 3-D view."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    show: bool = Field(True, description="show (true) or hide (false) the paths")
    plan_id: str | None = Field(
        None, max_length=64, description="the plan (default: the latest one, as plans start)"
    )
    top: int | None = Field(
        None, ge=1, le=CANDIDATE_PATHS, description="how many of the best options (default 3)"
    )


def _err(code: int, msg: str) -> JSONResponse:
    """A refusal in the service's one shape (server.schema.ErrorReply)."""
    return JSONResponse({"ok": False, "detail": msg}, status_code=code)


def add_plan_routes(app: FastAPI, jobs: PlanJobs, candidates: Callable[[], object | None]) -> None:
    """The /api/plans and /api/scene/candidates endpoints on `app`, backed by `jobs` and the
    3-D view's candidate-path layer (`candidates()`: a `scene.CandidatePaths`, None without a
    3-D view)."""

    def no_scene() -> JSONResponse:
        return _err(409, "show: this server has no 3-D view")

    def no_job(jid: str) -> JSONResponse:
        return _err(404, f"id: no plan {jid!r}")

    @app.post(
        "/api/plans",
        tags=["plans"],
        status_code=202,
        summary="Start a plan job",
        responses=documented(409),
    )
    async def start_plan(body: PlanRequest) -> JSONResponse:
        """Plan the options for a set of targets in worker processes (one plan at a time per
        server; 409 while one runs; 422 names the field of a bad or too large request)."""
        try:
            job = await asyncio.to_thread(
                jobs.start, body.model_dump(mode="json", exclude_none=True)
            )
        except PlanError as exc:
            return _err(422, str(exc))
        except PlanBusy as exc:
            return _err(409, str(exc))
        layer = candidates()
        if layer is not None:
            layer.want(latest=True)  # the 3-D view follows the new plan (cleared until it has runs)
        return JSONResponse(
            {"id": job.id, "status": job.status, "total": job.settings.max_runs}, status_code=202
        )

    @app.get("/api/plans", tags=["plans"], summary="The plan jobs of this server")
    def list_plans() -> dict:
        return {"plans": [j.as_dict(with_plan=False) for j in jobs.list()]}

    @app.get(
        "/api/plans/{jid}",
        tags=["plans"],
        summary="A plan's status, progress and results",
        responses=documented(404),
    )
    def get_plan(jid: str) -> JSONResponse:
        job = jobs.get(jid)
        if job is None:
            return no_job(jid)
        return JSONResponse(job.as_dict())

    @app.delete(
        "/api/plans/{jid}",
        tags=["plans"],
        summary="Cancel a plan (partial plan stays)",
        responses=documented(404),
    )
    async def cancel_plan(jid: str) -> JSONResponse:
        job = await asyncio.to_thread(jobs.cancel, jid)
        if job is None:
            return no_job(jid)
        return JSONResponse(job.as_dict(with_plan=False))

    @app.get(
        "/api/plans/{jid}/scenario",
        tags=["plans"],
        summary="The scenario of an option",
        responses=documented(404, 409),
    )
    def plan_scenario(
        jid: str,
        option: Annotated[str | None, Query(description="option key; default: recommended")] = None,
    ) -> JSONResponse:
        """The scenario that drills `option` (load it with POST /api/actions/scenario)."""
        job = jobs.get(jid)
        if job is None:
            return no_job(jid)
        plan = job.plan() or {}
        if option is None:
            rec = plan.get("recommended")
            if not rec:
                return _err(409, "option: the plan has no recommendation yet; name an option")
            option = rec["option"]["key"]
        s = job.settings
        match = [o for o in s.options if o.key == option]
        if not match:
            have = ", ".join(o.key for o in s.options)
            return _err(422, f"option: {option!r} is not an option of this plan (have: {have})")
        o: Option = match[0]
        sc = option_scenario(s.base, o, s.noise)
        sc = sc.model_copy(update={"name": f"plan-{o.key}"})
        return JSONResponse({"option": o.as_dict(), "scenario": sc.model_dump(mode="json")})

    @app.get(
        "/api/plans/{jid}/files/{name}",
        tags=["plans"],
        summary="A file of the plan",
        responses=documented(404, ok={"content": {t: {} for t in sorted(set(FILES.values()))}}),
    )
    def plan_file(jid: str, name: str):
        job = jobs.get(jid)
        if job is None:
            return no_job(jid)
        if name not in FILES:
            return _err(404, f"name: no file {name!r} (have: {', '.join(FILES)})")
        path = job.out / name
        if not path.exists():
            return _err(404, f"name: {name} is not written yet")
        return FileResponse(path, media_type=FILES[name])

    @app.get(
        "/api/scene/candidates",
        tags=["plans"],
        summary="A plan's paths in the 3-D view",
        responses=documented(409),
    )
    def get_candidates() -> JSONResponse:
        """What is asked (show, plan_id, top) and what the 3-D view draws (`drawn`: rank,
        option, the seed of the median run drawn, colour), or why nothing (`note`)."""
        layer = candidates()
        if layer is None:
            return no_scene()
        return JSONResponse(layer.status())

    @app.post(
        "/api/scene/candidates",
        tags=["plans"],
        summary="Show a plan's paths in 3-D",
        responses=documented(404, 409),
    )
    def set_candidates(body: CandidatesRequest) -> JSONResponse:
        """Show (or hide) the reference path and the median run of the plan's best `top`
        options in the 3-D view, each labelled; drawn within a second, redrawn as the plan
        progresses, cleared when a new plan starts or the twin drills other targets."""
        layer = candidates()
        if layer is None:
            return no_scene()
        if body.plan_id is not None and jobs.get(body.plan_id) is None:
            return _err(404, f"plan_id: no plan {body.plan_id!r}")
        layer.want(show=body.show, plan_id=body.plan_id, top=body.top, latest=body.plan_id is None)
        return JSONResponse(layer.status())


__all__ = ["add_plan_routes", "parse_request"]
