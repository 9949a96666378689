"""The live service: FastAPI (REST, OpenAPI docs, the rig-floor page and its live feed) under
uvicorn, and the Viser 3-D scene on its own port, in one process.

    drilltwin serve [--scenario FILE] [--host 127.0.0.1] [--port 8000] [--viser-port 8080]

`create_app(settings)` builds the app and its Session (a bad scenario fails here, before any
socket opens); the lifespan starts the session thread and Viser and stops both on shutdown.
REST lives under /api (see /docs); the live feed is Server-Sent Events at /api/feed; the page is
served from web/ at /.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import json
import logging
import socket
import sys
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import uvicorn
from fastapi import Body, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from server import resources
from server.access import AccessPolicy, ActionGuard, make_policy
from server.downloads import content_disposition
from server.http_errors import HeadAsGet, OptionsAnswer, http_error
from server.limits import BodyLimit
from server.openapi_doc import documented
from server.openapi_doc import install as install_openapi
from server.outputs.end_of_well import end_of_well_html
from server.planner.api import add_plan_routes
from server.planner.jobs import PlanJobs
from server.schema import (
    ActionReply,
    BentAngleBody,
    ControllerBody,
    FramesPage,
    LiveState,
    NoFields,
    PathMethodBody,
    ResetBody,
    ScenarioBody,
    SeekBody,
    SpeedBody,
    TargetsBody,
    frame_to_wire,
    json_schemas,
)
from server.session import ActionResult, Session, invalid
from sim_core.config import (
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
    scenario_from_yaml,
    updated_scenario,
)
from sim_core.control import available_controllers
from sim_core.deliverables import survey_csv_text
from sim_core.planning import PATH_BUILDERS
from sim_core.record import RunResult

log = logging.getLogger("drilltwin.server")
FEED_KEEPALIVE_S = 10.0
BUILD_WAIT_S = 60.0  # a request for a new run waits this long for its build, s
FEED_END = (-1, "")  # queued to every live-feed stream to end it (shutdown)


@dataclass
class Settings:
    scenario: Scenario
    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int | None = 8080  # None: no 3-D scene (lighter tests)
    speed: float = 10.0
    demo: bool = False
    loop: bool = False
    autostart: bool = True
    feed_hz: float = 20.0
    access: AccessPolicy | None = None  # None: the policy for `host` (see server/access.py)
    link: object = None  # a started rig link (mirror mode), see server.riglink
    runner: object = None  # what the session steps instead of a Twin (a FramePlayer: replay)
    record_dir: str | None = None  # record each run there (SQLite)
    plan_workers: int | None = None  # worker processes of a plan job (default: cores − 1)


def default_scenario() -> Scenario:
    """S3 with full noise (the bare `drilltwin serve`)."""
    path = resources.bundled_scenarios().get(resources.DEFAULT_SCENARIO)
    if path is None:
        raise ScenarioError(
            f"the bundled scenario '{resources.DEFAULT_SCENARIO}' was not found; "
            "pass --scenario FILE or set DRILLTWIN_SCENARIO_DIR"
        )
    return load_scenario(path)


# ----------------------------------------------------------------------------- replies
def _reply(session: Session, res: ActionResult) -> JSONResponse:
    body = {"ok": res.ok, "message": res.message, "status": session.status()}
    if not res.ok:
        body["detail"] = res.message
    return JSONResponse(body, status_code=res.code)


def _loc(loc) -> str:
    parts = [str(x) for x in loc if x not in ("body", "query", "path")]
    return ".".join(parts) or "body"


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = exc.errors()
    if any(e.get("type") == "json_invalid" for e in errors):
        e = next(e for e in errors if e.get("type") == "json_invalid")
        where = e.get("loc", ["body", "?"])[-1]
        msg = f"body: malformed JSON at position {where}: {e.get('ctx', {}).get('error', '')}"
        return JSONResponse({"ok": False, "detail": msg.rstrip(": ")}, status_code=400)
    lines = []
    for e in errors:
        m = str(e.get("msg", "")).removeprefix("Value error, ")
        lines.append(f"{_loc(e.get('loc', ()))}: {m}")
    clean = [{k: v for k, v in e.items() if k in ("loc", "msg", "type")} for e in errors]
    return JSONResponse({"ok": False, "detail": "; ".join(lines), "errors": clean}, status_code=422)


# ----------------------------------------------------------------------------- the app
def create_app(settings: Settings) -> FastAPI:
    access = settings.access if settings.access is not None else make_policy(settings.host)
    session = Session(
        settings.scenario,
        speed=settings.speed,
        demo=settings.demo,
        loop=settings.loop,
        feed_hz=settings.feed_hz,
        autostart=settings.autostart,
        link=settings.link,
        record_dir=settings.record_dir,
        runner=settings.runner,
    )
    plan_jobs = PlanJobs(workers=settings.plan_workers)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        viser_server = gate = None
        if settings.viser_port is not None:
            import viser  # the 3-D stack: only when the scene is wanted

            from server.scene import Scene
            from server.scene_gate import BROWSER_BLOCKED_PORTS, SceneGate, inner_port

            # Viser on loopback, on a port of its own that browsers do not open; the gate on
            # the 3-D view's port checks the websocket's Origin and relays (server/scene_gate.py)
            with contextlib.redirect_stdout(io.StringIO()):  # its banner names the inner port
                viser_server = viser.ViserServer(host="127.0.0.1", port=inner_port(), verbose=False)
            if viser_server.get_port() not in BROWSER_BLOCKED_PORTS:
                log.warning("no browser-blocked port was free: Viser's loopback port is ordinary")
            gate = SceneGate(settings.host, settings.viser_port, viser_server.get_port(), access)
            got = gate.start()
            if settings.viser_port not in (0, got):
                log.warning("viser port %d busy: the 3-D view is on %d", settings.viser_port, got)
            scene = Scene(viser_server, session, access, plans=plan_jobs.plan_file)
            app.state.candidates = scene.candidates
            session.attach_scene(scene)
        app.state.viser = viser_server
        app.state.viser_port = None if gate is None else gate.port
        session.hub.bind(asyncio.get_running_loop())
        session.start()
        try:
            yield
        finally:
            session.hub.bind(None)
            if not session.stop():
                log.warning("the session thread did not stop in time")
            if settings.link is not None:
                settings.link.stop()
            if gate is not None:
                gate.stop()
            if viser_server is not None:
                viser_server.stop()
            await asyncio.to_thread(plan_jobs.shutdown)

    app = FastAPI(
        title="drilltwin live service",
        version="0.1.0",
        description=(
            "A live digital twin of the Drillbotics miniature drilling rig. One session runs the "
            "twin at real time × speed; GET the state, the frames since a time, the scenario and "
            "the summary; POST rig-floor actions. Live feed: Server-Sent Events at /api/feed "
            "(one LiveState JSON per event, latest value wins). Positions in {I}: x north, "
            "y east, z down, metres; angles in rad."
        ),
        lifespan=lifespan,
    )
    app.state.session = session
    app.state.settings = settings
    app.state.access = access
    app.state.feeds_ended = False
    app.add_middleware(ActionGuard, policy=access)
    app.add_middleware(OptionsAnswer)
    app.add_middleware(HeadAsGet)
    app.add_middleware(BodyLimit)  # outermost: a huge body is refused before anything reads it
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, http_error)

    def viser_port() -> int | None:
        return getattr(app.state, "viser_port", None)

    # ------------------------------------------------------------------ reads
    @app.get("/api/health", tags=["read"], summary="Liveness: is the session thread stepping?")
    def health() -> dict:
        h = session.health()
        h["viser_port"] = viser_port()
        return h

    @app.get(
        "/api/state",
        tags=["read"],
        summary="The current state: time, mode and reason, status, alarms, guidance, latest Frame",
        responses={200: {"model": LiveState}},
    )
    def state() -> Response:
        return Response(session.latest_pair[1], media_type="application/json")

    @app.get(
        "/api/frames",
        tags=["read"],
        summary="Frames with t_s > since (for late joiners), oldest first, paged",
        responses=documented(422, ok={"model": FramesPage}),
    )
    def frames(
        since: Annotated[float, Query(description="simulated time, s; -1 for the start")] = -1.0,
        limit: Annotated[
            int, Query(ge=1, le=1000, description="frames per page (≤ 1000: a page stays ~2 MB)")
        ] = 500,
        every: Annotated[int, Query(ge=1, le=1000, description="keep every n-th frame")] = 1,
    ) -> Response:
        run_id, chunk, next_since = session.frames_since(since, limit, every)
        body = {
            "run_id": run_id,
            "frames": [frame_to_wire(f) for f in chunk],
            "next_since": next_since,
        }
        return Response(json.dumps(body, allow_nan=False), media_type="application/json")

    @app.get("/api/scenario", tags=["read"], summary="The scenario of this run and the options")
    def scenario() -> dict:
        sc = session.sc
        return {
            "scenario": sc.model_dump(mode="json"),
            "available": {
                "bent_angles_deg": list(sc.bha.bent_angles_available_deg),
                "controllers": available_controllers(),
                "path_methods": sorted(PATH_BUILDERS),
                "scenarios": sorted(resources.bundled_scenarios()),
            },
            "envelope": sc.envelope.model_dump(),
        }

    @app.get(
        "/api/summary",
        tags=["read"],
        summary="The run's summary so far (scores, states)",
        responses=documented(503),
    )
    async def summary() -> JSONResponse:
        res = await session.acall("summary")
        if not res.ok:
            return _reply(session, res)
        return JSONResponse(res.data)

    @app.get("/api/schema", tags=["read"], summary="JSON Schemas of the Frame and the live state")
    def schema() -> dict:
        return json_schemas()

    @app.get(
        "/api/feed",
        tags=["live"],
        summary="Live feed (Server-Sent Events): the whole LiveState at each update",
        response_class=StreamingResponse,
        responses={200: {"content": {"text/event-stream": {}}}},
    )
    async def feed(request: Request) -> StreamingResponse:
        sub = session.hub.subscribe()

        async def events() -> AsyncIterator[str]:
            try:
                seq0, payload = session.latest_pair
                yield f"retry: 2000\nid: {seq0}\ndata: {payload}\n\n"
                while not app.state.feeds_ended:
                    try:
                        seq, payload = await asyncio.wait_for(sub.queue.get(), FEED_KEEPALIVE_S)
                    except TimeoutError:
                        yield ": keep-alive\n\n"
                        continue
                    if (seq, payload) == FEED_END:
                        return
                    if seq > seq0:
                        yield f"id: {seq}\ndata: {payload}\n\n"
            finally:
                session.hub.unsubscribe(sub)

        return StreamingResponse(
            events(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    # ------------------------------------------------------------------ actions
    async def act(kind: str, **kw) -> JSONResponse:
        return _reply(session, await session.acall(kind, **kw))

    async def rebuild(
        what: str, update: dict | None = None, scenario=None, start: bool | None = None
    ) -> JSONResponse:
        """A new run built off the session thread; answered when it is swapped in, superseded
        by a newer request (409) or failed (the reason)."""
        fut = session.rebuild(update, scenario=scenario, what=what, start=start)
        try:
            res = await asyncio.wait_for(asyncio.wrap_future(fut), BUILD_WAIT_S)
        except TimeoutError:
            res = ActionResult(
                False, 503, f"{what}: still building after {BUILD_WAIT_S:.0f} s (see the status)"
            )
        return _reply(session, res)

    # 400, 401, 403, 413, 415 and 422 are added by rule (server/openapi_doc.py)
    replies = documented(409, 503, ok={"model": ActionReply})

    @app.post("/api/actions/start", tags=["actions"], responses=replies)
    async def start(_: Annotated[NoFields, Body()]) -> JSONResponse:
        """Start the run (a finished run starts over); 409 when already running or paused."""
        return _reply(session, await session.acall("start", timeout=BUILD_WAIT_S))

    @app.post("/api/actions/pause", tags=["actions"], responses=replies)
    async def pause(_: Annotated[NoFields, Body()]) -> JSONResponse:
        return await act("pause")

    @app.post("/api/actions/resume", tags=["actions"], responses=replies)
    async def resume(_: Annotated[NoFields, Body()]) -> JSONResponse:
        return await act("resume")

    @app.post("/api/actions/reset", tags=["actions"], responses=replies)
    async def reset(body: ResetBody) -> JSONResponse:
        """A new run of the current scenario (bent angle and settings kept)."""
        sc = session.sc
        if body.seed is not None:
            try:
                sc = updated_scenario(sc, {"seed": body.seed})
            except ScenarioError as exc:
                return _reply(session, invalid(str(exc).removeprefix("scenario: ")))
        return await rebuild("reset", scenario=sc, start=body.start)

    @app.post("/api/actions/speed", tags=["actions"], responses=replies)
    async def speed(body: SpeedBody) -> JSONResponse:
        """Real time × speed, 1 to 200 (the achieved speed is in the status)."""
        return await act("speed", speed=body.speed)

    @app.post("/api/actions/seek", tags=["actions"], responses=replies)
    async def seek(body: SeekBody) -> JSONResponse:
        """Replay only: play on from recording time `t_s` (409 for a live or mirrored run)."""
        return await act("seek", t_s=body.t_s)

    @app.post("/api/actions/jam", tags=["actions"], responses=replies)
    async def jam(_: Annotated[NoFields, Body()]) -> JSONResponse:
        """Jam drilling: stall the downhole motor; the supervisor must notice and recover."""
        return await act("jam")

    @app.post("/api/actions/bent-angle", tags=["actions"], responses=replies)
    async def bent_angle(body: BentAngleBody) -> JSONResponse:
        """Fit another bent sub from the scenario's BHA set; only out of the hole or before
        kick-off (409 with the reason), unless the server runs with the demo switch."""
        return await act("bent_angle", bent_angle_deg=body.bent_angle_deg)

    @app.post("/api/actions/targets", tags=["actions"], responses=replies)
    async def targets(body: TargetsBody) -> JSONResponse:
        """New targets (checked against the competition envelope); starts a new run."""
        return await rebuild("targets", {"targets": body.targets})

    @app.post("/api/actions/controller", tags=["actions"], responses=replies)
    async def controller(body: ControllerBody) -> JSONResponse:
        """Directional controller by name; starts a new run."""
        have = await asyncio.to_thread(available_controllers)
        if body.kind not in have:
            return _reply(
                session,
                invalid(
                    f"kind: controller '{body.kind}' is not available (have: {', '.join(have)})"
                ),
            )
        return await rebuild("controller", {"controller": {"kind": body.kind}})

    @app.post("/api/actions/path-method", tags=["actions"], responses=replies)
    async def path_method(body: PathMethodBody) -> JSONResponse:
        """Reference path method by name; starts a new run."""
        if body.method not in PATH_BUILDERS:
            have = ", ".join(sorted(PATH_BUILDERS))
            return _reply(
                session,
                invalid(f"method: path method '{body.method}' is not available (have: {have})"),
            )
        return await rebuild("path method", {"path": {"method": body.method}})

    @app.post(
        "/api/actions/scenario",
        tags=["actions"],
        responses=documented(404, 409, 503, ok=replies[200]),
    )
    async def load(body: ScenarioBody) -> JSONResponse:
        """Load a scenario: a bundled one by name, or one given as JSON or as YAML text."""
        given = [k for k in ("name", "scenario", "yaml") if getattr(body, k) is not None]
        if len(given) != 1:
            return _reply(session, invalid("body: give exactly one of name, scenario or yaml"))
        try:
            if body.name is not None:
                path = resources.bundled_scenarios().get(body.name)
                if path is None:
                    have = ", ".join(sorted(resources.bundled_scenarios()))
                    return _reply(
                        session,
                        ActionResult(
                            False, 404, f"name: no bundled scenario '{body.name}' (have: {have})"
                        ),
                    )
                sc = load_scenario(path)
            elif body.scenario is not None:
                sc = scenario_from_dict(body.scenario, source="scenario")
            else:
                sc = scenario_from_yaml(body.yaml or "", source="yaml")
        except ScenarioError as exc:
            return _reply(session, invalid(str(exc)))
        return await rebuild(f"scenario {sc.name}", scenario=sc)

    _add_deliverables(app, session)
    add_plan_routes(
        app, plan_jobs, lambda: getattr(app.state, "candidates", None)
    )  # /api/plans: plan jobs in worker processes
    app.state.plan_jobs = plan_jobs
    install_openapi(app, access)  # every refusal the request rules give, documented

    # ------------------------------------------------------------------ the page
    web = resources.web_dir()
    if web is not None:
        app.mount("/", StaticFiles(directory=web, html=True), name="web")
    return app


def end_feeds(app: FastAPI) -> None:
    """End every live-feed stream; call on the web server's event loop. An endless stream would
    otherwise hold the server's graceful shutdown until its timeout (and an error in the log)."""
    app.state.feeds_ended = True
    for sub in list(app.state.session.hub.subscribers):
        sub.put(FEED_END)


class FeedEndingServer(uvicorn.Server):
    """uvicorn's server that ends the live feeds as it starts to shut down (Ctrl-C, SIGTERM,
    `should_exit`), so open connections finish inside the graceful-shutdown time."""

    def __init__(self, config: uvicorn.Config, app: FastAPI):
        super().__init__(config)
        self.drilltwin_app = app

    async def shutdown(self, sockets=None) -> None:
        end_feeds(self.drilltwin_app)
        await super().shutdown(sockets)


def _add_deliverables(app: FastAPI, session: Session) -> None:
    """Download endpoints for the deliverables: the definitive survey and the end-of-well report."""
    report_lock = threading.Lock()  # matplotlib figures: one report at a time

    async def snapshot() -> ActionResult:
        """The run so far, taken on the session thread (consistent): `data` is (run_id,
        RunResult); 409 while the run has no frames yet (idle, or a new run just swapped in)."""
        return await session.acall("result", timeout=30.0)

    def filename(result: RunResult, run_id: int, ext: str) -> str:
        """The snapshot's own name and run (not the session's now: a new run may have begun)."""
        return f"{result.info.scenario.name}-run{run_id}-{ext}"

    @app.get(
        "/api/deliverables/survey.csv",
        tags=["deliverables"],
        summary="Definitive survey of the run so far (CSV: header, stations, projection to bit)",
        response_class=Response,
        responses=documented(409, 503, ok={"content": {"text/csv": {}}}),
    )
    async def survey_csv() -> Response:
        res = await snapshot()
        if not res.ok:
            return _reply(session, res)
        run_id, result = res.data
        text = await asyncio.to_thread(survey_csv_text, result)
        name = filename(result, run_id, "survey.csv")
        return Response(
            text,
            media_type="text/csv",
            headers={"Content-Disposition": content_disposition("attachment", name)},
        )

    @app.get(
        "/api/deliverables/report.html",
        tags=["deliverables"],
        summary="End-of-well report of the run so far (one self-contained HTML page)",
        response_class=Response,
        responses=documented(409, 503, ok={"content": {"text/html": {}}}),
    )
    async def report_html() -> Response:
        res = await snapshot()
        if not res.ok:
            return _reply(session, res)
        run_id, result = res.data

        def render() -> str:
            with report_lock:
                return end_of_well_html(result)

        html = await asyncio.to_thread(render)
        name = filename(result, run_id, "report.html")
        return Response(
            html,
            media_type="text/html",
            headers={"Content-Disposition": content_disposition("inline", name)},
        )


# ----------------------------------------------------------------------------- CLI entry
def _port_free(host: str, port: int) -> bool:
    if port == 0:
        return True
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _access_note(access: AccessPolicy) -> str:
    """The start-up lines that say who may control the rig (the generated token, if any)."""
    if not access.token_required:
        return "  control         open to this machine (listening on loopback, no token)"
    if access.generated:
        return (
            f"  control token   {access.token}\n"
            "                  (generated: actions need 'Authorization: Bearer <token>'; set your "
            "own with --token or DRILLTWIN_TOKEN)"
        )
    return "  control token   required (given with --token or DRILLTWIN_TOKEN)"


def _start_link(args, sc: Scenario):
    """Open and start the rig link of `--rig`; MappingError / ValueError name what is wrong."""
    from server.riglink.connect import open_link
    from server.riglink.mapping import load_mapping

    link = open_link(args.rig, sc, load_mapping(args.rig_mapping), control=bool(args.control))
    link.start(wait_s=15.0)
    return link


def _stop_then(link, code: int) -> int:
    if link is not None:
        link.stop()
    return code


def serve(args) -> int:
    """`drilltwin serve`: returns an exit code (2 for bad input, with one message)."""

    def fail(msg: str) -> int:
        print(f"drilltwin: error: {msg}", file=sys.stderr)
        return 2

    speed = float(getattr(args, "speed", 10.0))
    if not 1.0 <= speed <= 200.0:
        return fail(f"--speed: {speed:g} is outside 1 to 200")
    for name in ("port", "viser_port"):
        p = getattr(args, name)
        if not 0 <= p <= 65535:
            return fail(f"--{name.replace('_', '-')}: {p} is not a port number")
    link = None
    try:
        access = make_policy(
            args.host, getattr(args, "token", None), getattr(args, "allow_origin", None) or ()
        )
    except ValueError as exc:
        return fail(str(exc))
    try:
        sc = getattr(args, "scenario_obj", None)
        if sc is None:
            sc = (
                load_scenario(resources.scenario_path(args.scenario))
                if args.scenario
                else default_scenario()
            )
        if getattr(args, "rig", None):
            link = _start_link(args, sc)
        elif getattr(args, "control", False) or getattr(args, "rig_mapping", None):
            return fail("--control and --rig-mapping go with --rig URL")
        app = create_app(
            Settings(
                scenario=sc,
                host=args.host,
                port=args.port,
                viser_port=args.viser_port,
                speed=speed,
                demo=bool(getattr(args, "demo", False)),
                loop=bool(getattr(args, "loop", False)),
                access=access,
                link=link,
                record_dir=getattr(args, "record", None),
                runner=getattr(args, "runner", None),
            )
        )
    except ScenarioError as exc:
        return _stop_then(link, fail(str(exc)))
    except (ValueError, RuntimeError) as exc:  # a bad rig URL, mapping, or no sample from it
        return _stop_then(link, fail(str(exc)))
    if not _port_free(args.host, args.port):
        return _stop_then(link, fail(f"--port: {args.host}:{args.port} is already in use"))
    where = Path(args.scenario).name if args.scenario else resources.DEFAULT_SCENARIO
    head = f"drilltwin: serving '{sc.name}' ({where}) at ×{speed:g}"
    if link is not None:
        head = f"drilltwin: MIRROR of {args.rig} ('{sc.name}', {where})"
    elif getattr(args, "runner", None) is not None:
        head = f"drilltwin: replaying {args.file} ('{sc.name}') at ×{speed:g}"
    print(
        f"{head}\n"
        f"  rig-floor page  http://{args.host}:{args.port}/\n"
        f"  REST docs       http://{args.host}:{args.port}/docs\n"
        f"  3-D view        http://{args.host}:{args.viser_port}/ (next free port if busy)",
        file=sys.stderr,
    )
    print(_access_note(access), file=sys.stderr, flush=True)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    config = uvicorn.Config(
        app, host=args.host, port=args.port, log_level="warning", timeout_graceful_shutdown=2
    )
    FeedEndingServer(config, app).run()
    return 0
