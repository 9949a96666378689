"""The one record per tick: a Frame — the contract between the loop and everything around it.

The loop emits Frames; the recorder, the live session, the 3-D scene, the rig-floor page, REST,
the deliverables and the CLI read Frames (and the run's `RunInfo`), never the twin's parts. A
list of Frames from a live twin, a socket or a file drives every edge the same way.

Each field is defined once, here, with its meaning and units (`doc`); the time-series row
(`Frame.row`, one flattening rule: `flatten`), the wire form and the JSON Schema
(`server.schema`) are all generated from these definitions.

Positions are in {I} (x north, y east, z down, m); Euler angles of the BHA in {Ic}; angles in
rad; motor speeds in RPM; SI otherwise. `truth` is None for a connected rig. Besides the state of
the tick a Frame carries the tick's events: supervisor transitions, a survey record booked, the
guidance recorded when the bit passed a target's depth.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any

import numpy as np

from sim_core.guidance import TargetGuidance
from sim_core.hit_probability import TargetHit
from sim_core.sensors import Measurement
from sim_core.supervisor import Transition
from sim_core.survey_mode import SurveyRecord
from sim_core.sym3 import SYM3, sym3_matrix, sym3_parts  # noqa: F401 (re-exported)

XYZ = ("x", "y", "z")
EULER = ("phi", "theta", "psi")


def doc(text: str, *, default: Any = dataclasses.MISSING, parts: tuple[str, ...] | None = None):
    """A dataclass field with its description (and, for vectors, the names of its components).

    A mutable default ([]) is given as a factory.
    """
    meta = {"doc": text}
    if parts is not None:
        meta["parts"] = parts
    if isinstance(default, list):
        return field(default_factory=list, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(slots=True)
class TruthRecord:
    """The simulated rig's truth at the tick (simulation only)."""

    pos_i: np.ndarray = doc("true bit position in {I}, m", parts=XYZ)
    euler: np.ndarray = doc("true BHA roll φ, pitch θ, yaw ψ in {Ic}, rad", parts=EULER)
    wob_n: float = doc("true weight on bit, N")
    rop_m_s: float = doc("true rate of penetration, m/s")
    p_hm_m: float = doc("true hoisting-motor position, m, down positive")
    l_drilled_m: float = doc("hole drilled so far along the hole, m")
    jammed: bool = doc("the downhole motor is stalled (jam drilling)")


SHADOW_SIGNALS = ("wob", "inc", "az", "depth")  # the residuals of shadow mode, in this order


@dataclass(slots=True)
class ShadowRecord:
    """Shadow mode at the tick (`sim_core.shadow`): the model's prediction from the commands the
    rig acts on, and the residuals measured − predicted."""

    inputs: str = doc(
        "what drove the model: 'setpoints' the rig reports, the twin's own 'commands' (a rig "
        "that follows them) or the 'measured' motor speeds"
    )
    td_rpm_in: float = doc("top-drive speed the model was driven with this tick, RPM")
    hm_rpm_in: float = doc("hoisting-motor speed the model was driven with this tick, RPM")
    since_anchor_s: float = doc("time since the model was re-anchored to the measurements, s")
    pred_wob_n: float = doc("predicted weight on bit, N")
    pred_inc_rad: float = doc("predicted tool-axis inclination as the IMU would read it, rad")
    pred_az_rad: float = doc("predicted tool-axis azimuth as the IMU would read it, rad")
    pred_depth_m: float = doc("predicted string position (hoisting motor), m MD, down positive")
    res_wob_n: float = doc("WOB residual, measured − predicted, N")
    res_inc_rad: float = doc("inclination residual, measured − predicted, rad")
    res_az_rad: float = doc("azimuth residual, measured − predicted, wrapped to ±π, rad")
    res_depth_m: float = doc("string-position residual, measured − predicted, m")
    mean_wob_n: float = doc("WOB residual's mean over the alarm window, N")
    mean_inc_rad: float = doc("inclination residual's mean over the alarm window, rad")
    mean_az_rad: float = doc("azimuth residual's mean over the alarm window, rad")
    mean_depth_m: float = doc("string-position residual's mean over the alarm window, m")
    alarms: list[str] = doc(
        "residuals whose mean has been past its threshold for the persistence time "
        "(of wob, inc, az, depth): model mismatch or a sensor fault",
        default=[],
    )


@dataclass(slots=True)
class TargetPassed:
    """Guidance recorded when the estimated bit passed a target's depth (TVD), for the targets
    from that one on."""

    target: int = doc("index of the target whose depth was passed (0-based)")
    t_s: float = doc("simulated time, s")
    md_m: float = doc("estimated hole MD then, m")
    estimate: list[TargetGuidance] = doc("guidance from the estimate", default=[])
    truth: list[TargetGuidance] | None = doc("guidance from the truth (simulation)", default=None)
    survey: list[TargetGuidance] | None = doc(
        "guidance from the last survey projected to the bit (once there is one)", default=None
    )
    hit: TargetHit | None = doc(
        "probability that the bit passed within the radii of this target, as estimated "
        "when its depth was passed (final)",
        default=None,
    )

    def as_dict(self) -> dict:
        """The summary's `guidance_at_targets` entry (display units, see TargetGuidance)."""
        out: dict = {
            "target": self.target,
            "t_s": self.t_s,
            "md_m": self.md_m,
            "estimate": [g.as_dict() for g in self.estimate],
        }
        if self.truth is not None:
            out["truth"] = [g.as_dict() for g in self.truth]
        if self.survey is not None:
            out["survey"] = [g.as_dict() for g in self.survey]
        if self.hit is not None:
            out["hit"] = self.hit.as_dict()
        return out


@dataclass(slots=True)
class Frame:
    # time and supervisor
    t_s: float = doc("simulated time since the run started, s")
    mode: str = doc("supervisor mode (drilling state machine, SPEC §5)")
    phase: str = doc("'vertical' (pilot hole) or 'directional'")
    reason: str = doc("why the supervisor entered the current mode")
    # measurements
    hm_pos_m: float = doc("hoisting-motor position (encoder), m, down positive")
    hm_rpm: float = doc("hoisting-motor speed, RPM")
    td_rpm: float = doc("top-drive speed, RPM")
    td_angle_rad: float = doc("top-drive angle, rad (not wrapped)")
    td_torque_nm: float = doc("top-drive torque, N·m")
    wob_n: float = doc("weight on bit from the load cell, N")
    imu_phi: float = doc("IMU roll φ in {Ic}, rad")
    imu_theta: float = doc("IMU pitch θ in {Ic}, rad")
    imu_psi: float = doc("IMU yaw ψ in {Ic}, rad")
    # estimate
    est_pos_i: np.ndarray = doc("estimated bit position in {I} (north, east, down), m", parts=XYZ)
    est_bit_pos_i: np.ndarray = doc(
        "estimated bit position now in {I}, m: on bottom the bit above; off bottom up the hole "
        "from it by the MD the bit is off bottom, along the hole direction",
        parts=XYZ,
    )
    est_euler: np.ndarray = doc("estimated BHA roll φ, pitch θ, yaw ψ in {Ic}, rad", parts=EULER)
    est_inc_rad: float = doc("hole inclination from vertical, rad")
    est_az_rad: float = doc("hole azimuth from north, clockwise, rad")
    est_md_m: float = doc("measured depth of the hole bottom, m")
    est_bit_md_m: float = doc(
        "measured depth of the bit now (off bottom: above the hole bottom), m"
    )
    est_rop_m_s: float = doc("rate of penetration, m/s")
    est_bias: np.ndarray = doc(
        "estimated accelerometer bias states (y, z body), g", parts=("y", "z")
    )
    est_pos_var_m2: float = doc("trace of the estimated position covariance, m²")
    on_bottom: bool = doc("the bit is on bottom (WOB above the on-bottom threshold)")
    # command and control
    cmd_td_rpm: float = doc("top-drive speed command, RPM")
    cmd_hm_rpm: float = doc("hoisting-motor speed command, RPM")
    cmd_motor_on: bool = doc("downhole motor commanded on")
    slide_fraction: float = doc("share of the rotate/slide cycle spent sliding, 0 to 1")
    sliding: bool = doc("sliding (top drive holds the tool face) rather than rotating")
    dls_required_rad_m: float = doc("build the directional controller asks for, rad/m")
    solve_time_s: float = doc("controller solve time, s")
    ctrl_status: str = doc("controller status text")
    fallback: bool = doc("the controller fell back to the directional PID this tick")
    # reference
    phi_ref: float | None = doc("tool-face (roll) reference φ_r, rad, unwrapped near φ")
    ref_pos_i: np.ndarray | None = doc("reference point on the path in {I}, m", parts=XYZ)
    aim_pos_i: np.ndarray | None = doc("point the controller aims at in {I}, m", parts=XYZ)
    cross_track_m: float | None = doc("distance from the bit to the reference path, m")
    next_target: int = doc("index of the next target not yet passed (0-based)")
    # the BHA now (a bent-sub change shows here)
    bent_angle_rad: float = doc("bent-sub angle α of the BHA in the hole, rad")
    bha_dls_rad_m: float = doc("the BHA's build rate when sliding, 2α/(L1+L2), rad/m")
    # guidance (SPEC §9)
    guidance: list[TargetGuidance] = doc(
        "guidance to every target from the estimate (SPEC §9)", default=[]
    )
    guidance_truth: list[TargetGuidance] = doc(
        "the same guidance from the simulated truth", default=[]
    )
    guidance_survey: list[TargetGuidance] = doc(
        "the same guidance from the last survey station projected to the bit", default=[]
    )
    # uncertainty (SPEC §8–9)
    est_pos_cov_i: np.ndarray | None = doc(
        "covariance of the estimated bit position in {I}, m²", default=None, parts=SYM3
    )
    est_euler_cov: np.ndarray | None = doc(
        "covariance of the estimated roll, pitch, yaw, rad²", default=None, parts=SYM3
    )
    est_acc_bias: np.ndarray | None = doc(
        "estimated accelerometer bias (body x, y, z), g", default=None, parts=XYZ
    )
    est_roll_bias_rad: float | None = doc("estimated roll (magnetometer) bias, rad", default=None)
    hits: list[TargetHit] = doc(
        "per target: probability that the bit passes within the scoring radius and the "
        "user's radius (forecast along the arc; final once its depth is passed)",
        default=[],
    )
    # survey mode
    survey_stage: str | None = doc("stage of the SURVEY mode, null outside it", default=None)
    survey_count: int = doc("definitive survey stations so far", default=0)
    safety_count: int = doc("safety sequences started so far in this run", default=0)
    # how the run stands (Gymnasium's terminated / truncated)
    terminated: bool = doc("the operation ended (FINISHED or ABORTED)", default=False)
    truncated: bool = doc("stopped at the scenario's time limit before it ended", default=False)
    # the truth (simulation only)
    truth: TruthRecord | None = doc("simulated truth; null for a connected rig", default=None)
    # shadow mode
    shadow: ShadowRecord | None = doc(
        "the model predicting alongside the rig and its residuals; null when off", default=None
    )
    # events of this tick
    transitions: list[Transition] = doc("supervisor transitions during this tick", default=[])
    survey: SurveyRecord | None = doc("survey record booked during this tick", default=None)
    targets_passed: list[TargetPassed] = doc(
        "guidance recorded as the bit passed targets' depths this tick", default=[]
    )

    @property
    def true_pos_i(self) -> np.ndarray | None:
        """True bit position in {I}, m (None for a connected rig)."""
        return None if self.truth is None else self.truth.pos_i

    def row(self) -> dict:
        """The Frame as one flat time-series row (see `flatten`)."""
        return flatten(self)


#: The Measurement's scalar readings a Frame carries under the same names.
MEASURED_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(Measurement)
    if f.name != "t_s" and f.name in {g.name for g in dataclasses.fields(Frame)}
)


# ----------------------------------------------------------------------------- one flattening rule
def field_doc(cls: type, name: str) -> str | None:
    """The description of a field of one of the Frame's record types."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.metadata.get("doc")
    return None


_PLANS: dict[tuple[type, str], tuple[tuple[str, str, tuple[str, ...] | None], ...]] = {}
_NAMES: dict[tuple, tuple[str, ...]] = {}
_SCALARS = (float, int, str)


def _plan(cls: type, prefix: str) -> tuple[tuple[str, str, tuple[str, ...] | None], ...]:
    """(field name, column name, parts) of a record type's fields under `prefix` ("" at the
    top), worked out once."""
    plan = _PLANS.get((cls, prefix))
    if plan is None:
        plan = tuple(
            (f.name, f"{prefix}_{f.name}" if prefix else f.name, f.metadata.get("parts"))
            for f in dataclasses.fields(cls)
        )
        _PLANS[(cls, prefix)] = plan
    return plan


def _names(prefix: str, parts: tuple[str, ...] | None, n: int) -> tuple[str, ...]:
    """The column names of an n-vector field (`prefix_<part>`, or `prefix_<k>` from 0)."""
    key = (prefix, parts, n)
    names = _NAMES.get(key)
    if names is None:
        names = tuple(
            f"{prefix}_{k}" for k in (parts if parts is not None and len(parts) == n else range(n))
        )
        _NAMES[key] = names
    return names


def _flat_record(out: dict, prefix: str, record: Any) -> None:
    for name, key, parts in _plan(type(record), prefix):
        v = getattr(record, name)
        if type(v) in _SCALARS:
            out[key] = v
        else:
            _flat_into(out, key, v, parts)


def _keep(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    out[prefix] = v


def _none(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    out[prefix] = math.nan


def _bool(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    out[prefix] = int(v)


def _sequence(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    out.update(zip(_names(prefix, parts, len(v)), v, strict=True))


def _ndarray(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    _sequence(out, prefix, v.tolist() if v.ndim == 1 else v, parts)


def _list(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    for k, item in enumerate(v, start=1):
        _flat_into(out, f"{prefix}_{k}", item, None)


def _record(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    _flat_record(out, prefix, v)


#: how a value of each type is flattened (`_how`), worked out once per type
_HOW: dict[type, Any] = {}


def _how(t: type):
    """The flattening of a value of type `t`: the rule of `flatten`, decided by the type alone
    (a None, a 1-D or other array, a bool, a list, a tuple, a record, or a scalar kept)."""
    if t in _SCALARS:
        how = _keep
    elif t is type(None):
        how = _none
    elif issubclass(t, np.ndarray):
        how = _ndarray
    elif issubclass(t, bool | np.bool_):
        how = _bool
    elif issubclass(t, list):
        how = _list
    elif issubclass(t, tuple):
        how = _sequence
    elif dataclasses.is_dataclass(t):
        how = _record
    else:
        how = _keep
    _HOW[t] = how
    return how


def _flat_into(out: dict, prefix: str, v: Any, parts: tuple[str, ...] | None) -> None:
    how = _HOW.get(type(v))
    if how is None:
        how = _how(type(v))
    how(out, prefix, v, parts)


def flatten(record: Any) -> dict:
    """A record as a flat dict of scalars, by one rule.

    Scalars keep their field name (bools become 0/1, None becomes nan); a vector field becomes
    `name_<part>` with the part names of its definition (`est_pos_i_x`, `est_euler_phi`); a
    nested record `name_<field>` (`truth_wob_n`); a list `name_<k>_…` with k from 1
    (`guidance_2_dls_required_deg_m`, `transitions_1_to_mode`). Rows of one run may differ in
    their columns (events, guidance lists): a table takes the union.
    """
    out: dict = {}
    _flat_record(out, "", record)
    return out


def frame_columns(rows: list[dict]) -> list[str]:
    """The union of the rows' columns, in the order they first appear."""
    seen: dict[str, None] = {}
    for r in rows:
        for k in r:
            if k not in seen:
                seen[k] = None
    return list(seen)


# ----------------------------------------------------------------------------- the same, by columns
@dataclass(slots=True)
class Column:
    """One column of the records' flat rows: where it is present and its values there."""

    rows: np.ndarray  # indices of the rows that have it, increasing
    values: list  # the value `flatten` gives in each of those rows
    types: frozenset[type]  # the types of `values`


class _Columns:
    """Column pieces as the flattening makes them: a piece is (rows, values, types)."""

    def __init__(self) -> None:
        self.pieces: dict[str, list[tuple[int, np.ndarray, list, frozenset]]] = {}
        self._seq = 0

    def add(self, key: str, rows: np.ndarray, values: list, types: frozenset | None = None) -> None:
        if types is None:
            types = frozenset(map(type, values))
        self.pieces.setdefault(key, []).append((self._seq, rows, values, types))
        self._seq += 1

    def columns(self) -> dict[str, Column]:
        """The columns in the order of `frame_columns` over the rows: by the first row that has
        a column, then by the order within that row (the order the pieces were made in)."""
        first = {k: min((int(p[1][0]), p[0]) for p in ps) for k, ps in self.pieces.items()}
        return {k: _joined(self.pieces[k]) for k in sorted(first, key=first.__getitem__)}


def _joined(pieces: list) -> Column:
    if len(pieces) == 1:
        _, rows, values, types = pieces[0]
        return Column(rows, values, types)
    # a name made twice (a list of values of different types): a row's last value wins, as in
    # a row's dict
    by_row: dict[int, Any] = {}
    for _, rows, values, _ in pieces:
        by_row.update(zip(rows.tolist(), values, strict=True))
    rows = sorted(by_row)
    values = [by_row[r] for r in rows]
    return Column(np.array(rows, dtype=np.intp), values, frozenset(map(type, values)))


def _by_type(values: list) -> list[tuple[type, list[int] | None]]:
    """The types of `values` in the order they first appear, each with the positions of its
    values (None: every value is of that one type)."""
    if len(set(map(type, values))) == 1:
        return [(type(values[0]), None)]
    pos: dict[type, list[int]] = {}
    for k, v in enumerate(values):
        pos.setdefault(type(v), []).append(k)
    return list(pos.items())


def _subset(rows: np.ndarray, values: list, pos: list[int] | None) -> tuple[np.ndarray, list]:
    """The rows and values at the positions `pos` (None: all)."""
    return (rows, values) if pos is None else (rows[pos], [values[k] for k in pos])


def _cols_record(out: _Columns, prefix: str, rows: np.ndarray, records: list) -> None:
    for name, key, parts in _plan(type(records[0]), prefix):
        _cols_into(out, key, rows, list(map(attrgetter(name), records)), parts)


def _cols_into(
    out: _Columns, prefix: str, rows: np.ndarray, values: list, parts: tuple[str, ...] | None
) -> None:
    for t, pos in _by_type(values):
        how = _HOW.get(t)
        if how is None:
            how = _how(t)
        _COLUMN_HOW[how](out, prefix, *_subset(rows, values, pos), parts, t)


def _cols_keep(out, prefix, rows, values, parts, t) -> None:
    out.add(prefix, rows, values, frozenset((t,)))


def _cols_none(out, prefix, rows, values, parts, t) -> None:
    out.add(prefix, rows, [math.nan] * len(values), frozenset((float,)))


def _cols_bool(out, prefix, rows, values, parts, t) -> None:
    out.add(prefix, rows, [int(v) for v in values], frozenset((int,)))


def _cols_sequence(out, prefix, rows, values, parts, t) -> None:
    lengths = [len(v) for v in values]
    for n in dict.fromkeys(lengths):
        pos = (
            None
            if lengths.count(n) == len(lengths)
            else [k for k, m in enumerate(lengths) if m == n]
        )
        sub_rows, sub = _subset(rows, values, pos)
        for j, name in enumerate(_names(prefix, parts, n)):
            out.add(name, sub_rows, [v[j] for v in sub])


def _cols_ndarray(out, prefix, rows, values, parts, t) -> None:
    try:  # (rows, n) when every array is 1-D of one length (and of one dtype: no upcast)
        table = np.array(values) if len(set(map(attrgetter("dtype"), values))) == 1 else None
    except ValueError:  # arrays of different shapes
        table = None
    if table is not None and table.ndim == 2:
        for j, name in enumerate(_names(prefix, parts, table.shape[1])):
            col = table[:, j].tolist()  # a row's `.tolist()` part
            out.add(name, rows, col, frozenset((type(col[0]),)))
        return
    for k, v in enumerate(values):  # arrays not 1-D or of different lengths: one by one
        _cols_sequence(out, prefix, rows[k : k + 1], [v.tolist() if v.ndim == 1 else v], parts, t)


def _cols_list(out, prefix, rows, values, parts, t) -> None:
    lengths = [len(v) for v in values]
    shortest = min(lengths)
    for k in range(max(lengths)):
        pos = None if k < shortest else [i for i, n in enumerate(lengths) if n > k]
        sub_rows, sub = _subset(rows, values, pos)
        _cols_into(out, f"{prefix}_{k + 1}", sub_rows, [v[k] for v in sub], None)


def _cols_records(out, prefix, rows, values, parts, t) -> None:
    _cols_record(out, prefix, rows, values)


#: the columnar form of each rule of `_how`
_COLUMN_HOW = {
    _keep: _cols_keep,
    _none: _cols_none,
    _bool: _cols_bool,
    _sequence: _cols_sequence,
    _ndarray: _cols_ndarray,
    _list: _cols_list,
    _record: _cols_records,
}


def flatten_columns(records: list) -> dict[str, Column]:
    """The records' rows of `flatten` as columns, by the same rule: `frame_columns` of the
    rows, in that order, each with the rows that have it and their values (the same values,
    of the same types). One pass per field over all records rather than a dict per record."""
    out = _Columns()
    if records:
        _cols_record(out, "", np.arange(len(records), dtype=np.intp), list(records))
    return out.columns()
