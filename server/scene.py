"""The Viser 3-D scene and GUI panel of a live Session.

Scene (in {I}: x north, y east, z down; the viewer's up is −z): the rock block, the pilot hole,
the reference path, the true and estimated well paths growing live, the target spheres, the BHA
as a body (drill pipe, stabiliser, bent housing at the current bent angle, bit) posed at the true
and at the estimated state, the bit frame, and the uncertainty (`scene_ellipses`): a 95 %
ellipse where the hole is forecast to cross each target, labelled with the hit probability,
and one at each survey station.

The session thread calls `new_run(info)` and `update(frames, record, status)`; only it writes
the scene handles. The scene reads the run's information, its Frames and the recorder's record
(a recording drives it the same way as a live twin). Growing paths are split into frozen
chunks plus a short tail that is the only part rewritten, so an update sends a few kilobytes,
never a whole history. Plots keep a rolling window.
GUI callbacks run on viser's worker threads: they only submit actions to the session.
"""

from __future__ import annotations

import concurrent.futures
import json
import math
import time
from collections import deque

import numpy as np
import viser
import viser.transforms as vtf
from viser import uplot

from server.access import AccessPolicy
from server.planner.output import CANDIDATE_PATHS
from server.planner.scene import CandidatePaths, PlanSource
from server.resources import bundled_scenarios
from server.scene_ellipses import C_HIT_ELLIPSE, C_SURVEY_ELLIPSE, UncertaintyView
from server.scene_nodes import remove_all
from server.scene_nodes import segments as _segments
from server.session import ActionResult, invalid
from sim_core.config import ScenarioError, load_scenario
from sim_core.control import available_controllers as controllers_available
from sim_core.frames import norm, rot_i_body, rot_y
from sim_core.planning import PATH_BUILDERS
from sim_core.record import RunInfo, RunRecorder
from sim_core.supervisor import Mode
from sim_core.units import INCH_M, m_s_to_cm_min

BIT_RADIUS_M = 0.75 * INCH_M  # 1.5 in bit (SPEC §12)
PIPE_RADIUS_M = 0.1875 * INCH_M  # 3/8 in OD (SPEC §11)
HOUSING_RADIUS_M = 0.5 * INCH_M
PIPE_SHOWN_M = 0.08  # drill pipe drawn above the stabiliser (the hole shows the rest)
PATH_STEP_M = 0.002  # thin the growing paths to one point per 2 mm
CHUNK_POINTS = 80  # freeze a path chunk after this many points
PLOT_WINDOW_S = 150.0  # simulated seconds shown by the rolling plots
PLOT_WINDOW_TICKS = int(PLOT_WINDOW_S / 0.1)  # samples kept (a scenario dt below 0.1 s shows less)
PLOT_POINTS = 300
PLOT_PERIOD_S = 0.2
# Smallest y span a rolling plot shows (its unit): below it the plot holds a fixed range.
MIN_SPAN = {"wob": 2.0, "rop": 0.5, "hm": 1.0, "td": 10.0}
TIMELINE_MIN_S = 60.0  # the state timeline's x axis: 0 to this, doubled as the run goes on
STATUS_PERIOD_S = 0.25
MODES = [m.value for m in Mode]

C_ROCK = (196, 164, 120)
C_REF = (40, 110, 230)
C_TRUE = (220, 40, 40)
C_EST = (20, 170, 90)
C_TARGET = (255, 140, 0)
C_AIM = (120, 180, 255)
C_STEEL = (150, 155, 165)
C_HOUSING = (200, 60, 40)
C_BIT = (235, 190, 40)


def _wxyz(R: np.ndarray) -> np.ndarray:
    return vtf.SO3.from_matrix(R).wxyz


_Z_TO_X = _wxyz(rot_y(math.pi / 2))  # viser cylinders run along local +z; ours along body x


def y_range(lo: float, hi: float, min_span: float) -> tuple[float, float] | None:
    """A fixed y range for a plot whose data spans less than min_span, None to let the plot
    scale itself. uPlot's own range collapses on near-constant data (a blank plot while ROP is
    constant to 1e-9; tick labels "30 30 30" for WOB within a millinewton). The centre is
    rounded to a quarter of min_span, so the range stays put while the value hovers, and the
    range (2 × min_span wide) always holds the data."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= min_span:
        return None
    step = min_span / 4.0
    c = round((lo + hi) / 2.0 / step) * step
    return (c - min_span, c + min_span)


def thin(points: np.ndarray, n: int) -> np.ndarray:
    """At most n points, evenly strided, keeping the last."""
    if len(points) <= n:
        return points
    idx = np.linspace(0, len(points) - 1, n).round().astype(int)
    return points[idx]


class GrowingPath:
    """A well path that grows live: frozen chunks plus one tail node that is rewritten."""

    def __init__(self, server: viser.ViserServer, name: str, color, width: float):
        self.server, self.name, self.color, self.width = server, name, color, width
        self.nodes: list = []
        self.tail: list[np.ndarray] = []
        self.tail_node = None
        self.dirty = False
        self.n_points = 0

    def clear(self) -> None:
        remove_all(self.nodes + ([] if self.tail_node is None else [self.tail_node]))
        self.nodes, self.tail, self.tail_node, self.n_points = [], [], None, 0

    def add(self, p: np.ndarray) -> None:
        if self.tail and norm(p - self.tail[-1]) < PATH_STEP_M:
            return
        self.tail.append(np.asarray(p, dtype=float))
        self.n_points += 1
        self.dirty = True

    def flush(self) -> None:
        if not self.dirty or len(self.tail) < 2:
            return
        # Re-adding under the same name replaces the node: the client builds the short tail's
        # geometry afresh (assigning `points` kept stale bounds on some late-joining clients).
        self.tail_node = self.server.scene.add_line_segments(
            f"{self.name}/c{len(self.nodes)}",
            _segments(np.array(self.tail)),
            self.color,
            thickness=self.width,
            thickness_units="screen",
        )
        if len(self.tail) >= CHUNK_POINTS:  # freeze it; the next chunk starts at its last point
            self.nodes.append(self.tail_node)
            self.tail_node = None
            self.tail = [self.tail[-1]]
        self.dirty = False


class BHABody:
    """Drill pipe, stabiliser, bent housing and bit, posed from the Euler angles and the bit."""

    def __init__(self, server: viser.ViserServer, name: str, opacity: float | None, tint=None):
        sc = server.scene
        self.name = name
        self.root = sc.add_frame(name, show_axes=False)
        self.parts = []
        self.tint = tint
        self.opacity = opacity
        self.server = server
        self.l1 = self.l2 = 0.0

    def build(self, l1_m: float, l2_m: float, alpha_rad: float) -> None:
        sc = self.server.scene
        remove_all(self.parts)
        self.l1, self.l2 = l1_m, l2_m
        t, op = self.tint, self.opacity
        n = self.name
        self.parts = [
            sc.add_cylinder(
                f"{n}/pipe",
                radius=PIPE_RADIUS_M,
                height=PIPE_SHOWN_M,
                color=t or C_STEEL,
                opacity=op,
                wxyz=_Z_TO_X,
                position=(-l1_m - PIPE_SHOWN_M / 2, 0.0, 0.0),
            ),
            sc.add_cylinder(
                f"{n}/stabiliser",
                radius=BIT_RADIUS_M * 0.95,
                height=0.012,
                color=t or C_STEEL,
                opacity=op,
                wxyz=_Z_TO_X,
                position=(-l1_m, 0.0, 0.0),
            ),
            sc.add_cylinder(
                f"{n}/upper_housing",
                radius=HOUSING_RADIUS_M,
                height=l1_m,
                color=t or C_HOUSING,
                opacity=op,
                wxyz=_Z_TO_X,
                position=(-l1_m / 2, 0.0, 0.0),
            ),
        ]
        self.bend = sc.add_frame(f"{n}/bend", show_axes=False, wxyz=_wxyz(rot_y(alpha_rad)))
        self.parts += [
            self.bend,
            sc.add_cylinder(
                f"{n}/bend/lower_housing",
                radius=HOUSING_RADIUS_M,
                height=l2_m,
                color=t or C_HOUSING,
                opacity=op,
                wxyz=_Z_TO_X,
                position=(l2_m / 2, 0.0, 0.0),
            ),
            sc.add_icosphere(
                f"{n}/bend/bit",
                radius=BIT_RADIUS_M,
                color=t or C_BIT,
                opacity=op,
                position=(l2_m, 0.0, 0.0),
            ),
        ]
        self.alpha = alpha_rad

    def set_bent_angle(self, alpha_rad: float) -> None:
        self.alpha = alpha_rad
        self.bend.wxyz = _wxyz(rot_y(alpha_rad))

    def pose(self, bit_i: np.ndarray, phi: float, theta: float, psi: float) -> None:
        R = rot_i_body(phi, theta, psi)
        bit_dir = R @ rot_y(self.alpha) @ np.array([1.0, 0.0, 0.0])
        self.root.position = np.asarray(bit_i, dtype=float) - self.l2 * bit_dir
        self.root.wxyz = _wxyz(R)


class Scene:
    """The 3-D view and GUI of one Session (see the module docstring)."""

    def __init__(
        self,
        server: viser.ViserServer,
        session,
        access: AccessPolicy | None = None,
        plans: PlanSource | None = None,
    ):
        self.server = server
        self.session = session
        self.access = access if access is not None else AccessPolicy()
        self.unlocked: set[int] = set()  # Viser client ids that presented the control token
        sc = server.scene
        sc.set_up_direction("-z")
        sc.world_axes.visible = False
        server.gui.configure_theme(
            control_width="large", dark_mode=True, show_logo=False, show_share_button=False
        )
        self.static: list = []
        self.true_path = GrowingPath(server, "/well/true", C_TRUE, 4.0)
        self.est_path = GrowingPath(server, "/well/estimated", C_EST, 3.0)
        self.bha_true = BHABody(server, "/bha_true", None)
        self.bha_est = BHABody(server, "/bha_estimated", 0.35, tint=C_EST)
        self.bit_frame = sc.add_frame(
            "/bit_frame", axes_length=0.06, axes_radius=0.0025, origin_radius=0.004
        )
        self.ref_point = sc.add_icosphere("/aim", radius=0.006, color=C_AIM)
        self.candidates = CandidatePaths(server, plans)  # a plan's best options' paths
        self.uncertainty = UncertaintyView(server)
        self._buf = {
            k: deque(maxlen=PLOT_WINDOW_TICKS) for k in ("t", "wob", "rop", "hm", "tdc", "td")
        }
        self._last_plot = 0.0
        self._last_status = 0.0
        self.alpha_rad = 0.0
        self._build_gui()

    # ------------------------------------------------------------------ static geometry
    def new_run(self, info: RunInfo) -> None:
        sc = self.server.scene
        remove_all(self.static)
        self.static = []
        self.true_path.clear()
        self.est_path.clear()
        self.candidates.new_run(info.targets_i)
        self.uncertainty.new_run(info)
        for b in self._buf.values():
            b.clear()
        targets = info.targets_i
        pilot = info.scenario.operation.pilot_depth_m
        lo = np.minimum(targets.min(axis=0), 0.0) - 0.08
        hi = np.maximum(targets.max(axis=0), 0.0) + 0.08
        lo[2], hi[2] = 0.0, float(targets[:, 2].max()) + 0.1
        dims = hi - lo
        centre = (lo + hi) / 2
        self.static.append(
            sc.add_box(
                "/rock/block",
                color=C_ROCK,
                dimensions=tuple(dims),
                opacity=0.12,
                position=tuple(centre),
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
        )
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
        self.static.append(
            sc.add_line_segments(
                "/rock/edges",
                np.array([[corners[a], corners[b]] for a, b in edges], dtype=np.float32),
                (150, 120, 80),
                thickness=1.5,
                thickness_units="screen",
            )
        )
        self.static.append(
            sc.add_grid(
                "/rock/surface",
                width=float(dims[0]),
                height=float(dims[1]),
                plane="xy",
                cell_size=0.05,
                section_size=0.1,
                position=(float(centre[0]), float(centre[1]), 0.0),
                cell_color=(120, 110, 90),
                section_color=(170, 150, 110),
            )
        )
        self.static.append(
            sc.add_cylinder(
                "/rock/pilot_hole",
                radius=BIT_RADIUS_M,
                height=pilot,
                color=(70, 60, 50),
                opacity=0.45,
                position=(0.0, 0.0, pilot / 2),
            )
        )
        ref = thin(np.asarray(info.path.points_i, dtype=float), 400)
        ref = np.vstack([[0.0, 0.0, 0.0], ref])
        self.static.append(
            sc.add_line_segments(
                "/plan/reference",
                _segments(ref),
                C_REF,
                thickness=2.5,
                thickness_units="screen",
            )
        )
        for k, t in enumerate(targets):
            self.static.append(
                sc.add_icosphere(
                    f"/plan/target_{k + 1}",
                    radius=0.012,
                    color=C_TARGET,
                    opacity=0.8,
                    position=tuple(t),
                )
            )
            self.static.append(
                sc.add_label(
                    f"/plan/target_{k + 1}/label",
                    f"T{k + 1}",
                    position=(0.0, 0.02, 0.0),
                    font_screen_scale=1.2,
                )
            )
        bha = info.scenario.bha
        self.alpha_rad = info.bent_angle_rad
        self.bha_true.build(bha.l1_m, bha.l2_m, info.bent_angle_rad)
        self.bha_est.build(bha.l1_m, bha.l2_m, info.bent_angle_rad)
        x0 = np.array([0.0, 0.0, -info.scenario.rig.start_height_m])
        self.bha_true.pose(x0, 0.0, 0.0, 0.0)
        self.bha_est.pose(x0, 0.0, 0.0, 0.0)
        cam = self.server.initial_camera
        cam.look_at = (float(centre[0]), float(centre[1]), 0.45 * float(hi[2]))
        cam.position = (float(centre[0]) - 0.5, float(centre[1]) + 0.65, -0.12)
        cam.up = (0.0, 0.0, -1.0)
        self._refresh_controls(info)

    def poll(self) -> None:
        """Periodic work that does not wait for Frames (the session thread calls it a few times
        a second, running or not): the candidate paths of a plan as it progresses."""
        c = self.candidates
        if c.wanted.show != bool(self.c_cand.value):
            self.c_cand.value = c.wanted.show  # set through REST: the panel follows
        if int(self.s_cand.value) != c.wanted.top:
            self.s_cand.value = c.wanted.top
        with self.server.atomic():
            changed = c.refresh()
        legend = c.legend_html()
        if legend != self.h_cand.content:
            self.h_cand.content = legend
        if changed:
            self.server.flush()

    def new_bent_angle(self, alpha_rad: float) -> None:
        """Another bent sub fitted (α in rad)."""
        self.alpha_rad = alpha_rad
        self.bha_true.set_bent_angle(alpha_rad)
        self.bha_est.set_bent_angle(alpha_rad)

    # ------------------------------------------------------------------ per iteration
    def update(self, frames: list, record: RunRecorder, status: dict) -> None:
        """Draw the new Frames; `record` is the run so far (its last Frame and transitions)."""
        now = time.perf_counter()
        b = self._buf
        for f in frames:
            self.est_path.add(f.est_pos_i)
            if f.truth is not None:
                self.true_path.add(f.truth.pos_i)
            b["t"].append(f.t_s)
            b["wob"].append(f.wob_n)
            b["rop"].append(m_s_to_cm_min(f.est_rop_m_s))
            b["hm"].append(f.hm_pos_m * 100.0)  # cm
            b["tdc"].append(f.cmd_td_rpm)
            b["td"].append(f.td_rpm)
        f = frames[-1] if frames else record.last
        if f is not None and f.bent_angle_rad != self.alpha_rad:
            self.new_bent_angle(f.bent_angle_rad)
        with self.server.atomic():
            self.true_path.flush()
            self.est_path.flush()
            if f is not None:
                e = f.est_euler
                self.bha_est.pose(f.est_pos_i, float(e[0]), float(e[1]), float(e[2]))
                self.bit_frame.position = np.asarray(f.est_pos_i, dtype=float)
                self.bit_frame.wxyz = _wxyz(rot_i_body(float(e[0]), float(e[1]), float(e[2])))
                if f.truth is not None:
                    e = f.truth.euler
                    self.bha_true.pose(f.truth.pos_i, float(e[0]), float(e[1]), float(e[2]))
                if f.aim_pos_i is not None:
                    self.ref_point.position = np.asarray(f.aim_pos_i, dtype=float)
                self.ref_point.visible = f.aim_pos_i is not None
            if now - self._last_status >= STATUS_PERIOD_S:
                self._last_status = now
                self._show_status(f, record, status)
                self.uncertainty.update(f, record.survey_log)
            if now - self._last_plot >= PLOT_PERIOD_S and len(b["t"]) >= 2:
                self._last_plot = now
                self._plot(record)
        self.server.flush()

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        self.md_status = gui.add_markdown("**drilltwin** starting …")
        gui.add_html(legend_html())
        with gui.add_folder("Run"):
            self.b_start = gui.add_button("Start", icon=viser.Icon.PLAYER_PLAY)
            self.b_pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.b_resume = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
            self.b_reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.b_jam = gui.add_button("Jam drilling", color="red", icon=viser.Icon.ALERT_OCTAGON)
            self.s_speed = gui.add_slider("Speed ×", 1, 200, 1, int(self.session.speed))
        with gui.add_folder("BHA and plan"):
            self.d_bent = gui.add_dropdown("Bent angle °", ["5.1"])
            self.b_bent = gui.add_button("Fit bent sub")
            self.d_ctrl = gui.add_dropdown("Controller", ["pid"])
            self.b_ctrl = gui.add_button("Use controller (new run)")
            self.d_path = gui.add_dropdown("Path method", ["spline"])
            self.b_path = gui.add_button("Use path method (new run)")
            self.t_targets = gui.add_text("Targets [[x,y,z],…] m", "[]")
            self.b_targets = gui.add_button("Set targets (new run)")
            names = list(bundled_scenarios()) or ["(none)"]
            self.d_scen = gui.add_dropdown("Scenario", names)
            self.b_scen = gui.add_button("Load scenario (new run)")
        with gui.add_folder("Plan candidates"):
            self.c_cand = gui.add_checkbox(
                "Show paths", False, hint="the best options of the latest plan (planner page)"
            )
            self.s_cand = gui.add_slider("Best options", 1, CANDIDATE_PATHS, 1, 3)
            self.h_cand = gui.add_html("")
        with gui.add_folder("Plots"):
            # Rolling plots: x is seconds before now on a fixed range, so the client's x scale
            # never has to follow a moving window. y scales itself, except on near-constant
            # data (see y_range). The timeline's x runs from 0 to a round time ahead of now,
            # doubled when the run reaches it (the client pins an x range when it builds the
            # chart: an open end would stay where it was when the client joined).
            window = PLOT_WINDOW_S
            self._x_scale = uplot.Scale(time=False, range=(-window, 0.0))
            z = np.zeros(2)
            x0 = np.array([-window, 0.0])

            def rolling(title: str, *series: tuple[str, str]):
                return gui.add_uplot(
                    (x0, *([z] * len(series))),
                    (
                        uplot.Series(label="s before now"),
                        *(uplot.Series(label=lab, stroke=col) for lab, col in series),
                    ),
                    title=title,
                    scales={"x": self._x_scale},
                    aspect=2.2,
                )

            self.p_wob = rolling("WOB", ("WOB (N)", "orange"))
            self.p_rop = rolling("ROP", ("ROP (cm/min)", "lime"))
            self.p_hm = rolling("Hoisting-motor position", ("HM pos (cm)", "cyan"))
            self.p_td = rolling(
                "Top-drive command", ("TD cmd (RPM)", "violet"), ("TD (RPM)", "gray")
            )
            self._y_fixed: dict[str, tuple[float, float] | None] = dict.fromkeys(MIN_SPAN)
            self._timeline_end = TIMELINE_MIN_S
            self.p_modes = gui.add_uplot(
                (np.array([0.0, 1.0]), z),
                (uplot.Series(label="t (s)"), uplot.Series(label="state #", stroke="yellow")),
                title="State timeline",
                scales=self._timeline_scales(),
                aspect=2.2,
            )
            gui.add_markdown(
                "State #: "
                + ", ".join(f"{i} {m.replace('_', ' ').lower()}" for i, m in enumerate(MODES))
            )
        self.md_transitions = gui.add_markdown("")
        self._wire_callbacks()

    def _refresh_controls(self, info: RunInfo) -> None:
        sc = info.scenario
        angles = [f"{a:g}" for a in sc.bha.bent_angles_available_deg]
        self.d_bent.options = angles
        now = f"{math.degrees(info.bent_angle_rad):g}"
        self.d_bent.value = now if now in angles else angles[0]
        self.d_ctrl.options = controllers_available()
        self.d_ctrl.value = sc.controller.kind
        self.d_path.options = sorted(PATH_BUILDERS)
        self.d_path.value = sc.path.method
        self.t_targets.value = json.dumps([[round(c, 4) for c in t] for t in sc.targets])
        if sc.name in self.d_scen.options:
            self.d_scen.value = sc.name

    def may_control(self, client_id: int | None) -> bool:
        """May this Viser client press the panel's buttons? (The token, when one is needed.)"""
        if not self.access.token_required:
            return True
        return client_id is not None and client_id in self.unlocked

    def unlock(self, client_id: int, token: str) -> bool:
        """A tab presents the token: True (and its buttons work) when it is the right one."""
        ok = self.access.token_required and self.access.token_ok(token.strip())
        if ok:
            self.unlocked.add(client_id)
        return ok

    def _guard_panel(self) -> None:
        """With a control token, each browser tab unlocks the panel by entering it once."""
        if not self.access.token_required:
            return

        @self.server.on_client_connect
        def _(client) -> None:
            with client.gui.add_folder("Control token", order=-1.0):
                field = client.gui.add_text("Token", "", hint="needed to press the buttons")
                button = client.gui.add_button("Unlock controls", icon=viser.Icon.LOCK_OPEN)

            @button.on_click
            def _(event) -> None:
                ok = self.unlock(client.client_id, field.value)
                field.value = ""
                client.add_notification(
                    "Controls unlocked" if ok else "Unlock: refused",
                    "this tab may now control the rig" if ok else "token: wrong control token",
                    auto_close_seconds=4.0,
                    color="green" if ok else "red",
                )

        @self.server.on_client_disconnect
        def _(client) -> None:
            self.unlocked.discard(client.client_id)

    def _wire_callbacks(self) -> None:
        s = self.session
        self._guard_panel()
        locked = ActionResult(
            False, 401, "token: this tab has not presented the control token (Control token)"
        )

        def report(event, what: str, res) -> None:
            """Notify the clicking tab of an action's outcome; never waits for the session
            (a Future is reported when it resolves, from whichever thread resolves it)."""
            client = event.client
            if client is None:
                return
            if isinstance(res, concurrent.futures.Future):
                res.add_done_callback(lambda fut: report(event, what, fut.result()))
                return
            client.add_notification(
                what if res.ok else f"{what}: refused",
                res.message,
                auto_close_seconds=4.0,
                color="green" if res.ok else "red",
            )

        def control(register, undo=None):
            """Register a callback that runs only for a client allowed to control the rig; for
            another, the refusal is reported and `undo()` (if given) puts the widget back.

            Server-side assignments (the session thread keeping the slider in step with the
            speed, the panel following a change made through REST) call the callbacks too,
            with no client: those are not user actions and are ignored, so a callback never
            runs an action on the session thread."""

            def deco(fn):
                def guarded(event) -> None:
                    client = getattr(event, "client", None)
                    if client is None:
                        return
                    if not self.may_control(client.client_id):
                        report(event, "Refused", locked)
                        if undo is not None:
                            undo()
                        return
                    fn(event)

                register(guarded)
                return fn

            return deco

        def act(handle, what: str, kind: str, **kw):
            @control(handle.on_click)
            def _(event) -> None:
                report(event, what, s.submit(kind, **kw))

        act(self.b_start, "Start", "start")
        act(self.b_pause, "Pause", "pause")
        act(self.b_resume, "Resume", "resume")
        act(self.b_jam, "Jam drilling", "jam")

        @control(self.b_reset.on_click)
        def _(event) -> None:
            report(event, "Reset", s.rebuild(scenario=s.sc, what="reset"))

        @control(self.s_speed.on_update)
        def _(event) -> None:
            if float(self.s_speed.value) != s.speed:
                fut = s.submit("speed", speed=float(self.s_speed.value))
                fut.add_done_callback(
                    lambda f: None if f.result().ok else report(event, "Speed", f.result())
                )

        def show_wanted() -> None:
            self.c_cand.value = self.candidates.wanted.show

        def top_wanted() -> None:
            self.s_cand.value = self.candidates.wanted.top

        @control(self.c_cand.on_update, undo=show_wanted)
        def _(event) -> None:
            self.candidates.want(show=bool(self.c_cand.value))

        @control(self.s_cand.on_update, undo=top_wanted)
        def _(event) -> None:
            self.candidates.want(top=int(self.s_cand.value))

        @control(self.b_bent.on_click)
        def _(event) -> None:
            report(
                event,
                "Bent angle",
                s.submit("bent_angle", bent_angle_deg=float(self.d_bent.value)),
            )

        @control(self.b_ctrl.on_click)
        def _(event) -> None:
            report(
                event,
                "Controller",
                s.rebuild({"controller": {"kind": self.d_ctrl.value}}, what="controller"),
            )

        @control(self.b_path.on_click)
        def _(event) -> None:
            report(
                event,
                "Path method",
                s.rebuild({"path": {"method": self.d_path.value}}, what="path"),
            )

        @control(self.b_targets.on_click)
        def _(event) -> None:
            try:
                targets = json.loads(self.t_targets.value)
            except json.JSONDecodeError as exc:
                report(event, "Targets", invalid(f"targets: not valid JSON ({exc.msg})"))
                return
            report(event, "Targets", s.rebuild({"targets": targets}, what="targets"))

        @control(self.b_scen.on_click)
        def _(event) -> None:
            path = bundled_scenarios().get(self.d_scen.value)
            if path is None:
                report(event, "Scenario", invalid("scenario: not found"))
                return
            try:
                sc = load_scenario(path)
            except ScenarioError as exc:
                report(event, "Scenario", invalid(str(exc)))
                return
            report(event, "Scenario", s.rebuild(scenario=sc, what=f"scenario {sc.name}"))

    def _show_status(self, f, record: RunRecorder, status: dict) -> None:
        if int(self.s_speed.value) != int(status["speed"]):
            self.s_speed.value = int(status["speed"])
        if f is None:
            self.md_status.content = f"**{status['scenario']}** — {status['state']}"
            return
        achieved = status["achieved_speed"]
        self.md_status.content = (
            f"### {f.mode.replace('_', ' ')}\n"
            f"{f.reason}\n\n"
            f"**t** {f.t_s:7.1f} s · **run** {status['state']} · ×{status['speed']:g}"
            f" (achieved ×{achieved:.0f})\n\n"
            f"**bit MD** {f.est_bit_md_m:.3f} m · **hole MD** {f.est_md_m:.3f} m · "
            f"**hole TVD** {f.est_pos_i[2]:.3f} m · "
            f"**inc** {math.degrees(f.est_inc_rad):.1f}° · **az** {math.degrees(f.est_az_rad):.1f}°\n\n"
            f"**bent angle** {status['bent_angle_deg']:g}° · **{status['controller']}** + "
            f"**{status['path_method']}** · {status['scenario']} (seed {status['seed']})"
        )
        rows = [
            f"| {tr.t_s:.1f} | {tr.to_mode.replace('_', ' ').lower()} | {tr.reason} |"
            for tr in record.transitions[-6:][::-1]
        ]
        self.md_transitions.content = "| t (s) | state | reason |\n|---|---|---|\n" + "\n".join(
            rows
        )

    def _plot(self, record: RunRecorder) -> None:
        b = self._buf
        n = len(b["t"])
        idx = np.linspace(0, n - 1, min(n, PLOT_POINTS)).round().astype(int)

        def col(k: str) -> np.ndarray:
            return np.asarray(b[k], dtype=float)[idx]

        t = col("t")
        t = t - t[-1]
        series = {
            "wob": (col("wob"),),
            "rop": (col("rop"),),
            "hm": (col("hm"),),
            "td": (col("tdc"), col("td")),
        }
        handles = {"wob": self.p_wob, "rop": self.p_rop, "hm": self.p_hm, "td": self.p_td}
        for k, ys in series.items():
            self._set_y_range(k, handles[k], ys)
            handles[k].data = (t, *ys)
        xs, ys = [0.0], [0]
        for tr in record.transitions:
            xs += [tr.t_s, tr.t_s]
            ys += [ys[-1], MODES.index(tr.to_mode)]
        xs.append(max(float(record.t_end_s), xs[-1] + 0.1))
        ys.append(ys[-1])
        end = timeline_end(xs[-1])
        if end != self._timeline_end:
            self._timeline_end = end
            self.p_modes.scales = self._timeline_scales()
        self.p_modes.data = (np.array(xs), np.array(ys, dtype=float))

    def _timeline_scales(self) -> dict:
        return {
            "x": uplot.Scale(time=False, range=(0.0, self._timeline_end)),
            "y": uplot.Scale(range=(-0.5, len(MODES) - 0.5)),
        }

    def _set_y_range(self, key: str, handle, ys: tuple[np.ndarray, ...]) -> None:
        """Fix the plot's y range while its data is near-constant, free it otherwise (a change
        of range rebuilds the chart on the client, so it is sent only when it changes)."""
        finite = np.concatenate(ys)
        finite = finite[np.isfinite(finite)]
        want = None if finite.size == 0 else y_range(finite.min(), finite.max(), MIN_SPAN[key])
        if want == self._y_fixed[key]:
            return
        self._y_fixed[key] = want
        scales = {"x": self._x_scale}
        if want is not None:
            scales["y"] = uplot.Scale(range=want)
        handle.scales = scales


def timeline_end(t_s: float) -> float:
    """End of the state timeline's x axis for a run at t_s: TIMELINE_MIN_S doubled until > t_s."""
    end = TIMELINE_MIN_S
    while end <= t_s:
        end *= 2.0
    return end


def legend_html() -> str:
    """The colours of the 3-D view, from the same constants the scene draws with."""

    def swatch(rgb, label: str, round_: bool = False) -> str:
        shape = (
            "width:0.8em;height:0.8em;border-radius:50%" if round_ else "width:1.8em;height:0.3em"
        )
        return (
            f'<span style="display:inline-flex;align-items:center;gap:0.4em;margin-right:0.9em">'
            f'<span style="display:inline-block;{shape};background:rgb{tuple(rgb)}"></span>'
            f"{label}</span>"
        )

    items = [
        swatch(C_TRUE, "true path (simulation; the solid BHA)"),
        swatch(C_EST, "estimated path (EKF; the see-through green BHA)"),
        swatch(C_REF, "reference path"),
        swatch(C_TARGET, "targets", round_=True),
        swatch(C_AIM, "aim point of the controller", round_=True),
        swatch(C_HIT_ELLIPSE, "95 % ellipse where the hole will cross each target (P: hit)"),
        swatch(C_SURVEY_ELLIPSE, "95 % ellipse of each survey station's position"),
    ]
    return (
        '<div style="font-size:0.8em;line-height:1.8;padding:0 0.6em">' + "".join(items) + "</div>"
    )
