"""The wire schema: pydantic models generated from the core's dataclasses, and the converters.

The Frame (sim_core.telemetry) and the per-target guidance (sim_core.guidance.TargetGuidance) are
the source of truth. Their wire models are built from the dataclass fields at import time, with
each field's description taken from its comment in the dataclass source, so the JSON Schema the
rig-floor page and a connected rig read can never drift from the code (a field of a type this
module does not know fails at import, and a test checks every field is on the wire).

Wire rules: numpy arrays become lists, numpy scalars become Python numbers, non-finite floats
(nan, inf) become null. Positions in {I} (x north, y east, z down, m), angles in rad, SI units.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import math
import tokenize
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, create_model

from sim_core.config import (
    MAX_NAME_CHARS,
    MAX_SCENARIO_FILE_BYTES,
    MAX_SEED,
    MAX_TARGETS,
    ControllerConfig,
    PathConfig,
)
from sim_core.guidance import TargetGuidance
from sim_core.telemetry import Frame

SCHEMA_VERSION = 1

# A float that may be null on the wire (nan / inf in the core).
WireFloat = Annotated[float | None, Field(description="null when not finite (nan or inf)")]
WireVector = list[WireFloat]


def _field_comments(cls: type) -> dict[str, str]:
    """`name: type  # comment` lines of a dataclass's source → {name: comment}."""
    try:
        src = inspect.getsource(cls)
    except (OSError, TypeError):  # pragma: no cover - source not shipped
        return {}
    out: dict[str, str] = {}
    pending: str | None = None
    line_of_name: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.NAME and tok.start[1] == 4 and tok.start[0] not in line_of_name:
            pending = tok.string
            line_of_name[tok.start[0]] = pending
        elif tok.type == tokenize.COMMENT and tok.start[0] in line_of_name:
            out[line_of_name[tok.start[0]]] = tok.string.lstrip("# ").strip()
    return out


# dataclass annotation (a string: the core uses `from __future__ import annotations`) → wire type
_KINDS: dict[str, tuple[str, Any]] = {
    "float": ("float", WireFloat),
    "float | None": ("float", WireFloat),
    "int": ("int", int),
    "str": ("str", str),
    "bool": ("bool", bool),
    "np.ndarray": ("vector", WireVector),
    "np.ndarray | None": ("vector", WireVector | None),
    "tuple[float, float, float]": ("vector", WireVector),
    "dict | None": ("dict", dict[str, WireFloat | int | str] | None),
    "str | None": ("str?", str | None),
    "int | None": ("int?", int | None),
    "bool | None": ("bool?", bool | None),
}
UNMAPPED: list[str] = []  # fields sent as plain JSON because their type is not mapped (a test
# keeps this empty; the service still runs when the core grows a field of a new type)


def _plan(cls: type, overrides: dict[str, tuple[str, Any]]) -> list[tuple[str, str, Any, Any]]:
    """(name, kind, wire type, default) for each dataclass field; unknown types fail here."""
    plan = []
    for f in dataclasses.fields(cls):
        if f.name in overrides:
            kind, typ = overrides[f.name]
        elif f.type == "list" and f.name.startswith("guidance") and "list" in overrides:
            kind, typ = overrides["list"]  # the core types guidance lists as a bare `list`
        elif f.type in _KINDS:
            kind, typ = _KINDS[f.type]
        else:
            UNMAPPED.append(f"{cls.__name__}.{f.name}: {f.type}")
            kind, typ = "any", Any
        default = ... if f.default is dataclasses.MISSING else f.default
        if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = None if f.name == "truth" else []
        plan.append((f.name, kind, typ, default))
    return plan


# Units and meaning of the Frame fields whose dataclass line carries no comment.
_FRAME_NOTES = {
    "t_s": "simulated time since the run started, s",
    "mode": "supervisor mode (drilling state machine, SPEC §5)",
    "phase": "'vertical' (pilot hole) or 'directional'",
    "reason": "why the supervisor entered the current mode",
    "hm_pos_m": "hoisting-motor position (encoder), m, down positive",
    "hm_rpm": "hoisting-motor speed, RPM",
    "td_rpm": "top-drive speed, RPM",
    "td_angle_rad": "top-drive angle, rad (not wrapped)",
    "td_torque_nm": "top-drive torque, N·m",
    "wob_n": "weight on bit from the load cell, N",
    "imu_phi": "IMU roll φ in {Ic}, rad",
    "imu_theta": "IMU pitch θ in {Ic}, rad",
    "imu_psi": "IMU yaw ψ in {Ic}, rad",
    "est_pos_i": "estimated bit position in {I} (north, east, down), m",
    "est_inc_rad": "hole inclination from vertical, rad",
    "est_az_rad": "hole azimuth from north, clockwise, rad",
    "est_md_m": "measured depth of the hole bottom, m",
    "est_bit_md_m": "measured depth of the bit now (off bottom: above the hole bottom), m",
    "est_rop_m_s": "rate of penetration, m/s",
    "est_bias": "estimated accelerometer bias states",
    "on_bottom": "the bit is on bottom (WOB above the on-bottom threshold)",
    "cmd_td_rpm": "top-drive speed command, RPM",
    "cmd_hm_rpm": "hoisting-motor speed command, RPM",
    "cmd_motor_on": "downhole motor commanded on",
    "slide_fraction": "share of the rotate/slide cycle spent sliding, 0 to 1",
    "sliding": "sliding (top drive holds the tool face) rather than rotating",
    "dls_required_rad_m": "build the directional controller asks for, rad/m",
    "solve_time_s": "controller solve time, s",
    "ctrl_status": "controller status text",
    "fallback": "the controller fell back to the directional PID this tick",
    "phi_ref": "tool-face (roll) reference φ_r, rad, unwrapped near φ",
    "ref_pos_i": "reference point on the path in {I}, m",
    "aim_pos_i": "point the controller aims at in {I}, m",
    "cross_track_m": "distance from the bit to the reference path, m",
    "next_target": "index of the next target not yet passed",
    "guidance": "guidance to every target from the estimate (SPEC §9)",
    "guidance_truth": "the same guidance from the simulated truth",
    "guidance_survey": "the same guidance from the last survey station projected to the bit",
    "survey_stage": "stage of the SURVEY mode, null outside it",
    "survey_count": "definitive survey stations so far",
    "truth": "simulated truth (x_m, y_m, z_m, φ, θ, ψ, wob_n, rop_m_s, …); null for a real rig",
}


def _model(cls: type, plan, doc: str, extra_notes: dict[str, str] | None = None) -> type[BaseModel]:
    notes = {**(extra_notes or {}), **_field_comments(cls)}
    fields = {}
    for name, _kind, typ, default in plan:
        desc = notes.get(name)
        fields[name] = (typ, Field(default, description=desc) if desc else default)
    model = create_model(cls.__name__ + "Wire", __doc__=doc, **fields)
    model.model_config = ConfigDict(extra="forbid")
    model.model_rebuild(force=True)
    return model


_GUIDANCE_PLAN = _plan(TargetGuidance, {})
TargetGuidanceWire = _model(
    TargetGuidance,
    _GUIDANCE_PLAN,
    "Guidance to one target (SPEC §9): DLS required against the BHA's, distance, direction.",
)
_FRAME_PLAN = _plan(Frame, {"list": ("guidance", list[TargetGuidanceWire])})
FrameWire = _model(
    Frame,
    _FRAME_PLAN,
    "One tick of the twin: measurements, estimate, supervisor mode and reason, command, "
    "reference, guidance, and the simulated truth (null for a connected rig).",
    _FRAME_NOTES,
)


# ----------------------------------------------------------------------------- converters
def _num(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _vec(v) -> list[float | None] | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=float).ravel()
    if np.all(np.isfinite(a)):
        return a.tolist()
    return [x if math.isfinite(x) else None for x in a.tolist()]


def _plain(v):
    if isinstance(v, (np.integer, int)) and not isinstance(v, bool):
        return int(v)
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, str):
        return v
    return _num(v)


def _convert(obj, plan) -> dict:
    out = {}
    for name, kind, _typ, _default in plan:
        v = getattr(obj, name)
        if kind == "float":
            out[name] = None if v is None else _num(v)
        elif kind == "vector":
            out[name] = _vec(v)
        elif kind == "int":
            out[name] = int(v)
        elif kind == "bool":
            out[name] = bool(v)
        elif kind == "str":
            out[name] = str(v)
        elif kind == "dict":
            out[name] = None if v is None else {k: _plain(x) for k, x in v.items()}
        elif kind == "guidance":
            out[name] = [guidance_to_wire(g) for g in v]
        elif v is None:
            out[name] = None
        elif kind == "str?":
            out[name] = str(v)
        elif kind == "int?":
            out[name] = int(v)
        elif kind == "bool?":
            out[name] = bool(v)
        else:
            out[name] = jsonable(v)
    return out


def jsonable(v):
    """Plain JSON from numpy values, dataclasses, nan and inf (nan/inf → null)."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: jsonable(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def guidance_to_wire(g: TargetGuidance) -> dict:
    """TargetGuidance → JSON-ready dict (matches TargetGuidanceWire)."""
    return _convert(g, _GUIDANCE_PLAN)


def frame_to_wire(frame: Frame) -> dict:
    """Frame → JSON-ready dict (matches FrameWire); fast enough for every published frame."""
    return _convert(frame, _FRAME_PLAN)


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


class RunStatus(BaseModel):
    state: RunState
    run_id: int = Field(description="increments on every reset or new scenario")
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


class SpeedBody(_Body):
    speed: float = Field(ge=1.0, le=200.0, description="real time × speed, 1 to 200")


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

    name: str | None = Field(
        None, max_length=MAX_NAME_CHARS, description="bundled scenario, e.g. 's3-jam'"
    )
    scenario: dict | None = Field(None, description="scenario fields as in a scenario file")
    yaml: str | None = Field(
        None, max_length=MAX_SCENARIO_FILE_BYTES, description="a scenario file's text"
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
    """The JSON Schemas of the wire types (served at /api/schema)."""
    return {
        "version": SCHEMA_VERSION,
        "frame": FrameWire.model_json_schema(),
        "guidance": TargetGuidanceWire.model_json_schema(),
        "live_state": LiveState.model_json_schema(),
    }
