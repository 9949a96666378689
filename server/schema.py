"""The wire schema: pydantic models generated from the core's record types, and the converters.

The Frame (sim_core.telemetry) and the records it carries (TruthRecord, TargetGuidance,
Transition, SurveyRecord, TargetPassed) are the source of truth. Their wire models are generated
from the dataclasses' type hints at import time, each field's description taken from its
definition (`telemetry.doc`) or, for the core's plain dataclasses, from its comment in the
source. So the JSON Schema the rig-floor page and a connected rig read can never drift from the
code: a field of a type this module does not know fails at import.

Wire rules: numpy arrays and tuples become lists, numpy scalars become Python numbers,
non-finite floats (nan, inf) become null. Positions in {I} (x north, y east, z down, m), angles
in rad, SI units. The supervisor's mode groups are served with the schemas (`MODE_GROUPS`).
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import math
import tokenize
import types
import typing
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, create_model

from server.limits import MAX_YAML_CHARS
from server.recording.store import RecorderStatus
from server.riglink.jsonlines import measurement_schema
from server.riglink.status import LinkStatus
from sim_core.config import (
    MAX_NAME_CHARS,
    MAX_SEED,
    MAX_TARGETS,
    ControllerConfig,
    PathConfig,
)
from sim_core.guidance import TargetGuidance
from sim_core.supervisor import DRILLING_MODES, END_MODES, HOISTING_MODES, Mode
from sim_core.telemetry import Frame

SCHEMA_VERSION = 2

# A float that may be null on the wire (nan / inf in the core).
WireFloat = Annotated[float | None, Field(description="null when not finite (nan or inf)")]
WireVector = list[WireFloat]

#: The supervisor's modes and their groups, defined once in sim_core.supervisor.
MODE_GROUPS: dict[str, list[str]] = {
    "all": [m.value for m in Mode],
    "drilling": [m.value for m in DRILLING_MODES],
    "hoisting": [m.value for m in HOISTING_MODES],
    "end": [m.value for m in END_MODES],
}


def _field_comments(cls: type) -> dict[str, str]:
    """`name: type  # comment` lines of a dataclass's source → {name: comment}."""
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):  # pragma: no cover - source not shipped
        return {}
    out: dict[str, str] = {}
    line_of_name: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.NAME and tok.start[1] == 4 and tok.start[0] not in line_of_name:
            line_of_name[tok.start[0]] = tok.string
        elif tok.type == tokenize.COMMENT and tok.start[0] in line_of_name:
            out[line_of_name[tok.start[0]]] = tok.string.lstrip("# ").strip()
    return out


def field_docs(cls: type) -> dict[str, str]:
    """Each field's description: its `doc` metadata, else its source comment."""
    notes = _field_comments(cls)
    for f in dataclasses.fields(cls):
        if "doc" in f.metadata:
            notes[f.name] = f.metadata["doc"]
    return notes


_MODELS: dict[type, type[BaseModel]] = {}


def _wire_type(tp: Any, where: str) -> Any:
    """The wire type of a core type hint; an unknown type fails (naming the field)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is float:
        return WireFloat
    if tp in (int, str, bool):
        return tp
    if tp is np.ndarray:
        return WireVector
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1 and len(args) == 2:
            return _wire_type(inner[0], where) | None
    if origin is list and len(args) == 1:
        return list[_wire_type(args[0], where)]
    if origin is tuple and args and all(a is float for a in args if a is not Ellipsis):
        return WireVector
    if dataclasses.is_dataclass(tp):
        return wire_model(tp)
    raise TypeError(f"{where}: no wire type for {tp!r}")


def wire_model(cls: type) -> type[BaseModel]:
    """The pydantic wire model of a core dataclass (built once, nested records included)."""
    if cls in _MODELS:
        return _MODELS[cls]
    hints = typing.get_type_hints(cls)
    notes = field_docs(cls)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        typ = _wire_type(hints[f.name], f"{cls.__name__}.{f.name}")
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = ...
        desc = notes.get(f.name)
        fields[f.name] = (typ, Field(default, description=desc) if desc else default)
    doc = inspect.getdoc(cls) or cls.__name__
    model = create_model(cls.__name__ + "Wire", __doc__=doc, **fields)
    model.model_config = ConfigDict(extra="forbid")
    model.model_rebuild(force=True)
    _MODELS[cls] = model
    return model


TargetGuidanceWire = wire_model(TargetGuidance)
FrameWire = wire_model(Frame)
FrameWire.__doc__ = (
    "One tick of the twin: measurements, estimate, supervisor mode and reason, command, "
    "reference, guidance, the simulated truth (null for a connected rig) and the tick's events."
)


# ----------------------------------------------------------------------------- converters
def jsonable(v):
    """Plain JSON from numpy values, dataclasses, nan and inf (nan/inf → null)."""
    if isinstance(v, float):  # the common case first (numpy's float64 too)
        return float(v) if math.isfinite(v) else None
    if isinstance(v, str):
        return str(v)
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, np.floating):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: jsonable(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    return v


def guidance_to_wire(g: TargetGuidance) -> dict:
    """TargetGuidance → JSON-ready dict (matches TargetGuidanceWire)."""
    return jsonable(g)


def frame_to_wire(frame: Frame) -> dict:
    """Frame → JSON-ready dict (matches FrameWire)."""
    return jsonable(frame)


def frame_from_wire(data: dict) -> Frame:
    """A Frame from its wire form (a recording, a socket): vectors back to numpy arrays,
    nested records back to their types; null floats back to nan."""
    return _from_wire(Frame, data)


def _from_wire(cls: type, data: dict):
    hints = typing.get_type_hints(cls)
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name in data:
            kw[f.name] = _value_from_wire(hints[f.name], data[f.name])
    return cls(**kw)


def _value_from_wire(tp: Any, v: Any):
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if v is None:
            return None
        tp = next(a for a in args if a is not type(None))
        origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is float:
        return math.nan if v is None else float(v)
    if tp is np.ndarray:
        return np.array([math.nan if x is None else x for x in v], dtype=float)
    if origin is tuple:
        return tuple(math.nan if x is None else float(x) for x in v)
    if origin is list:
        return [_value_from_wire(args[0], x) for x in v]
    if dataclasses.is_dataclass(tp):
        return _from_wire(tp, v)
    return v


# ----------------------------------------------------------------------------- live state
RunState = Literal["idle", "running", "paused", "finished", "error"]


class Transition(BaseModel):
    t_s: float = Field(description="simulated time of the transition, s")
    from_mode: str
    to_mode: str
    reason: str


class Alarm(BaseModel):
    level: Literal["info", "warning", "alarm"]
    code: str = Field(
        description="stable identifier, e.g. 'safety', 'wob_limit'; the pipe's limits: "
        "'buckling_limit', 'twist_off_limit' (exceeded), 'buckling_near', 'twist_off_near'"
    )
    message: str


class ToolFace(BaseModel):
    """Current and required tool face for the dial, in the convention the guidance names."""

    mode: Literal["gravity", "magnetic"]
    current_rad: WireFloat = Field(description="tool face the bend points at now, [0, 2π)")
    required_rad: WireFloat = Field(description="tool face to set for the next target, [0, 2π)")
    target_index: int | None = Field(description="the target the required tool face is for")


class ReplaySpan(BaseModel):
    start_s: float = Field(description="simulated time of the recording's first Frame, s")
    end_s: float = Field(description="simulated time of the recording's last Frame, s")


class RunStatus(BaseModel):
    state: RunState
    run_id: int = Field(description="increments on every reset, new scenario or replay seek")
    speed: float = Field(description="requested speed: simulated s per wall s")
    achieved_speed: float = Field(description="measured over the last seconds")
    behind: bool = Field(description="true when the machine cannot keep the requested speed")
    tick: int
    scenario: str
    seed: int
    controller: str
    path_method: str
    bent_angle_deg: float
    bha_dls_deg_m: float
    bent_angles_available_deg: list[float]
    bent_angle_change_allowed: bool
    bent_angle_reason: str = Field(description="why a bent-angle change is or is not allowed now")
    demo: bool = Field(description="demo switch: bent angle may change at any time")
    loop: bool = Field(description="start the next run (next seed) when one finishes")
    error: str | None = None
    building: str | None = Field(
        None, description="what a new run is being built for (off the session thread), or null"
    )
    build_error: str | None = Field(
        None, description="why the last requested new run could not be built, or null"
    )
    source: str = Field(
        "simulation",
        description="where the measurements come from: "
        "'simulation', or 'rig <url>' when mirroring a connected rig",
    )
    mirror: LinkStatus | None = Field(None, description="the rig link's status (mirror mode)")
    recording: str | None = Field(None, description="the SQLite file this run is recorded to")
    replay: ReplaySpan | None = Field(None, description="a replayed recording's span (seek)")
    recorder: RecorderStatus | None = Field(
        None, description="how the recording keeps up (counts, backlog, lag, records dropped)"
    )


class LiveState(BaseModel):
    """What the live feed sends and GET /api/state returns: the whole current state.

    The latest value wins: a display that joins late gets all it needs from one message;
    history comes from GET /api/frames."""

    schema_version: int = SCHEMA_VERSION
    seq: int = Field(description="publication number; consecutive for one server process")
    wall_time_s: float = Field(description="server wall clock (Unix s) when the frame was stepped")
    t_s: float = Field(description="simulated time since the run started, s")
    mode: str
    phase: str
    reason: str
    status: RunStatus
    alarms: list[Alarm]
    tool_face: ToolFace | None
    guidance: list[TargetGuidanceWire]  # type: ignore[valid-type]
    recent_transitions: list[Transition]
    frame: FrameWire | None  # type: ignore[valid-type]


class FramesPage(BaseModel):
    run_id: int
    frames: list[FrameWire]  # type: ignore[valid-type]
    next_since: float | None = Field(
        description="pass as `since` for the next page; null when this page reaches the latest"
    )


# ----------------------------------------------------------------------------- request bodies
class _Body(BaseModel):
    # strict: `{"speed": true}` or `{"start": 0}` is an error, not a number or a bool; extra
    # fields are errors; every bound the validation applies is in the JSON Schema too
    model_config = ConfigDict(extra="forbid", strict=True)


class NoFields(_Body):
    """The body of an action without fields: `{}` (actions take JSON only; see README)."""


class SpeedBody(_Body):
    speed: float = Field(ge=1.0, le=200.0, description="real time × speed, 1 to 200")


class SeekBody(_Body):
    t_s: float = Field(
        ge=0.0, allow_inf_nan=False, description="recording time to play on from, s (replay only)"
    )


class BentAngleBody(_Body):
    bent_angle_deg: float = Field(
        gt=0.0, le=15.0, description="one of the scenario's available bent subs, deg"
    )


Point3 = Annotated[
    list[Annotated[float, Field(allow_inf_nan=False)]],
    Field(min_length=3, max_length=3, description="[x, y, z], m"),
]


class TargetsBody(_Body):
    targets: list[Point3] = Field(
        min_length=1,
        max_length=MAX_TARGETS,
        description="[[x, y, z], …] in {I} (north, east, down), metres, by increasing depth",
    )


# the names a scenario accepts, held once in the scenario models
ControllerKind = ControllerConfig.model_fields["kind"].annotation
PathMethod = PathConfig.model_fields["method"].annotation


class ControllerBody(_Body):
    kind: ControllerKind = Field(  # type: ignore[valid-type]
        description="directional controller (GET /api/scenario `available` lists those usable)"
    )


class PathMethodBody(_Body):
    method: PathMethod = Field(  # type: ignore[valid-type]
        description="reference path method, see GET /api/scenario `available`"
    )


class ResetBody(_Body):
    seed: int | None = Field(
        None, ge=0, le=MAX_SEED, description="noise seed for the new run (default: keep)"
    )
    start: bool = Field(True, description="start the new run at once")


class ScenarioBody(_Body):
    """Exactly one of: a bundled scenario's name, a scenario as JSON, a scenario as YAML text."""

    model_config = ConfigDict(
        json_schema_extra={
            "oneOf": [{"required": ["name"]}, {"required": ["scenario"]}, {"required": ["yaml"]}]
        }
    )

    # not nullable: a field given is the one meant (exactly one of the three, says `oneOf`)
    name: str = Field(
        None,  # type: ignore[assignment]
        min_length=1,
        max_length=MAX_NAME_CHARS,
        description="bundled scenario, e.g. 's3-jam' (404 when there is none of that name)",
    )
    scenario: dict = Field(None, description="scenario fields as in a scenario file")  # type: ignore[assignment]
    yaml: str = Field(
        None,  # type: ignore[assignment]
        max_length=MAX_YAML_CHARS,
        description=f"a scenario file's text (at most {MAX_YAML_CHARS:,} characters)",
    )


class FieldError(BaseModel):
    loc: list[str | int] = Field(description="where: 'body' or 'query', then the field path")
    msg: str
    type: str


class ErrorReply(BaseModel):
    """A refused request. `detail` says what was wrong, naming the field; a refused action
    also carries `message` and the run's `status`, a validation error its `errors`."""

    ok: Literal[False] = False
    detail: str = Field(description="what was wrong, naming the field")
    message: str | None = None
    status: RunStatus | None = None
    errors: list[FieldError] | None = Field(None, description="each invalid field (422)")


class ActionReply(BaseModel):
    ok: bool
    message: str
    status: RunStatus


def json_schemas() -> dict:
    """The JSON Schemas of the wire types (served at /api/schema) and the mode groups."""
    return {
        "version": SCHEMA_VERSION,
        "modes": MODE_GROUPS,
        "frame": FrameWire.model_json_schema(),
        "guidance": TargetGuidanceWire.model_json_schema(),
        "live_state": LiveState.model_json_schema(),
        "measurement": measurement_schema(),
    }
