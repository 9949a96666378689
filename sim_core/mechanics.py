"""Drill-string mechanics: buckling, burst, twist-off, bending (SPEC §11; thesis §3.3–3.4).

SI units throughout (m, Pa, N, N·m). Equation numbers are the thesis's.

Material data (the thesis does not state its constants; these are handbook values):
- 6061-T6 aluminium: E = 68.9 GPa, σ_ys = 276 MPa (ASM Aerospace Specification Metals /
  MatWeb datasheet values for 6061-T6).
- 316 stainless steel (annealed): E = 193 GPa, σ_ys = 205 MPa (ASTM A240 / A269 minimum yield).

Pipe (Drillbotics rule): OD 3/8 in, wall 0.049 in → ID 0.277 in.

Horizontal displacement ↔ radius of curvature. The thesis quotes radii with a "horizontal
displacement" (4.86 m ↔ 1.05 in, 1.19 m ↔ 4.48 in, 1.32 m ↔ 4 in) without saying how. All three
pairs follow from a circular arc leaving the vertical and building over 20 in (0.508 m) of TVD —
the Drillbotics 24 in of rock less the 4 in vertical pilot:
    h = R − √(R² − D²),   R = (D² + h²)/(2h),   D = 0.508 m.
The same arc gives the thesis's 22.6° dogleg over a 52.1 cm course and its 43.4 °/m (§3.4.4).

Twist-off (Table 3.3): the table's limit is the minimum over the WOB cases of Figure 3.9 at the
highest pressure; the text does not list the WOBs. Stresses at the outer wall (as the thesis
says), axial stresses of pressure, bending and WOB added as magnitudes (eq. 3.17–3.19), and a
WOB range 0–500 N reproduce the table (see `twist_off_torque`); the design point here is
p = 100 bar, WOB = 500 N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from sim_core.units import BAR_PA, INCH_M


@dataclass(frozen=True)
class Material:
    """Elastic modulus E and yield strength σ_ys, Pa."""

    name: str
    e_pa: float
    yield_pa: float


AL_6061_T6 = Material("6061-T6 aluminium", 68.9e9, 276e6)
SS_316 = Material("316 stainless steel", 193e9, 205e6)

#: The materials a scenario's `drillstring.material` names.
MATERIALS: dict[str, Material] = {"6061-T6": AL_6061_T6, "316": SS_316}


@dataclass(frozen=True)
class PipeGeometry:
    """Pipe cross-section; diameters in m."""

    od_m: float = 0.375 * INCH_M
    wall_m: float = 0.049 * INCH_M

    @property
    def id_m(self) -> float:
        return self.od_m - 2.0 * self.wall_m

    @property
    def area_m2(self) -> float:
        """Cross-section A = π/4·(OD² − ID²)."""
        return math.pi / 4.0 * (self.od_m**2 - self.id_m**2)

    @property
    def second_moment_m4(self) -> float:
        """I = π/64·(OD⁴ − ID⁴) (eq. 3.7)."""
        return math.pi / 64.0 * (self.od_m**4 - self.id_m**4)

    @property
    def radius_of_gyration_m(self) -> float:
        """r_g = √(I/A) (eq. 3.6)."""
        return math.sqrt(self.second_moment_m4 / self.area_m2)


DRILL_PIPE = PipeGeometry()

# Effective length factors, Table 3.1 (recommended values as printed in the thesis).
K_PINNED_PINNED = 1.0
K_FIXED_FIXED = 0.9
K_FIXED_PINNED = 0.9
K_FIXED_FREE = 2.1

# Arc depth behind the thesis's displacement ↔ radius pairs (module docstring).
BUILD_TVD_M = 20.0 * INCH_M


# ----------------------------------------------------------------------------- buckling
def critical_slenderness(mat: Material, k: float) -> float:
    """(L/r_g)_cr = √(2π²E / (K²σ_ys)) (eq. 3.10)."""
    return math.sqrt(2.0 * math.pi**2 * mat.e_pa / (k**2 * mat.yield_pa))


def euler_stress(mat: Material, pipe: PipeGeometry, length_m: float, k: float) -> float:
    """σ_cr = π²E / (K·L/r_g)² (eq. 3.5), Pa."""
    return math.pi**2 * mat.e_pa / (k * length_m / pipe.radius_of_gyration_m) ** 2


def johnson_stress(mat: Material, pipe: PipeGeometry, length_m: float, k: float) -> float:
    """σ_cr = σ_ys − (σ_ys·K·L / (2π·r_g))²/E (eq. 3.9; its r is the radius of gyration), Pa."""
    s = mat.yield_pa * k * length_m / (2.0 * math.pi * pipe.radius_of_gyration_m)
    return mat.yield_pa - s**2 / mat.e_pa


def buckling_stress(mat: Material, pipe: PipeGeometry, length_m: float, k: float) -> float:
    """Critical stress: Euler for L/r_g above the critical slenderness, else Johnson, Pa."""
    if length_m / pipe.radius_of_gyration_m > critical_slenderness(mat, k):
        return euler_stress(mat, pipe, length_m, k)
    return johnson_stress(mat, pipe, length_m, k)


def max_wob_buckling(
    mat: Material, pipe: PipeGeometry, length_m: float, k: float = K_PINNED_PINNED
) -> float:
    """Largest WOB before the unsupported length `length_m` buckles: F = σ_cr·A (eq. 3.11), N."""
    return buckling_stress(mat, pipe, length_m, k) * pipe.area_m2


# ----------------------------------------------------------------------------- burst
def burst_pressure(mat: Material, pipe: PipeGeometry, safety_factor: float = 3.0) -> float:
    """API burst P = 2·0.875·σ_ys·t / (OD·SF) (eq. 3.12), Pa. SF 3 drilling, 2 tripping."""
    return 2.0 * 0.875 * mat.yield_pa * pipe.wall_m / (pipe.od_m * safety_factor)


# ----------------------------------------------------------------------------- bending
def bending_stress(mat: Material, radius_of_curvature_m: float, r_m: float) -> float:
    """σ_z^b = E·r/RC (eq. 3.19), Pa, at distance r from the pipe axis; 0 for a straight pipe."""
    if math.isinf(radius_of_curvature_m):
        return 0.0
    return mat.e_pa * r_m / radius_of_curvature_m


def min_radius_of_curvature(mat: Material, pipe: PipeGeometry = DRILL_PIPE) -> float:
    """Smallest RC keeping the outer-wall bending stress at yield: RC = E·(OD/2)/σ_ys, m.

    Bending only, as the thesis's Figure 3.11 (pressure and WOB would add about 27 MPa,
    10 % of σ_ys, at 100 bar and 500 N).
    """
    return mat.e_pa * (pipe.od_m / 2.0) / mat.yield_pa


def radius_for_displacement(h_m: float, build_tvd_m: float = BUILD_TVD_M) -> float:
    """RC (m) of the arc from vertical reaching horizontal displacement h over `build_tvd_m`."""
    if h_m <= 0.0:
        return math.inf
    return (build_tvd_m**2 + h_m**2) / (2.0 * h_m)


def displacement_for_radius(rc_m: float, build_tvd_m: float = BUILD_TVD_M) -> float:
    """Horizontal displacement h = R − √(R² − D²) (m) of that arc; inverse of the above."""
    if math.isinf(rc_m):
        return 0.0
    return rc_m - math.sqrt(rc_m**2 - build_tvd_m**2)


# ----------------------------------------------------------------------------- twist-off
def wall_stresses(pipe: PipeGeometry, pressure_pa: float, r_m: float) -> tuple[float, float, float]:
    """(σ_r, σ_θ, σ_z^p) from internal pressure at radius r (eq. 3.15–3.17), Pa."""
    k2 = (pipe.id_m / pipe.od_m) ** 2
    a2 = (pipe.id_m / (2.0 * r_m)) ** 2
    sr = (k2 - a2) / (1.0 - k2) * pressure_pa
    st = (k2 + a2) / (1.0 - k2) * pressure_pa
    sz = k2 / (1.0 - k2) * pressure_pa
    return sr, st, sz


def twist_off_torque(
    mat: Material,
    pipe: PipeGeometry,
    radius_of_curvature_m: float,
    pressure_pa: float,
    wob_n: float,
) -> float:
    """Largest torque before von Mises yield at the outer wall (eq. 3.13–3.19), N·m.

    σ_z = σ_z^p + σ_z^b + WOB/A (magnitudes added, as the thesis); σ_r, σ_θ from pressure;
    τ_max = √((2σ_ys² − [(σ_z−σ_θ)² + (σ_θ−σ_r)² + (σ_r−σ_z)²]) / 6)   (eq. 3.14);
    T_max = τ_max·π/16·(OD² − ID²)(OD + ID)   (eq. 3.13, thin wall, mean radius).
    Returns 0 when the normal stresses alone already yield the pipe.
    """
    return TwistOff(mat, pipe, pressure_pa, wob_n).torque(radius_of_curvature_m)


class TwistOff:
    """`twist_off_torque` at a fixed pressure and WOB: the parts that do not depend on the
    bending worked out once, for a limit the supervisor checks every tick."""

    def __init__(self, mat: Material, pipe: PipeGeometry, pressure_pa: float, wob_n: float):
        self.mat = mat
        self.r = pipe.od_m / 2.0
        self.sr, self.st, self.szp = wall_stresses(pipe, pressure_pa, self.r)
        self.sz_wob = abs(wob_n) / pipe.area_m2
        self.two_yield2 = 2.0 * mat.yield_pa**2
        self.geo = math.pi / 16.0 * (pipe.od_m**2 - pipe.id_m**2) * (pipe.od_m + pipe.id_m)

    def torque(self, radius_of_curvature_m: float) -> float:
        """Largest torque (N·m) with the pipe bent to radius RC (m; inf = straight)."""
        sr, st = self.sr, self.st
        sz = self.szp + bending_stress(self.mat, radius_of_curvature_m, self.r) + self.sz_wob
        bracket = (sz - st) ** 2 + (st - sr) ** 2 + (sr - sz) ** 2
        v = (self.two_yield2 - bracket) / 6.0
        if v <= 0.0:
            return 0.0
        return math.sqrt(v) * self.geo


# ----------------------------------------------------------------------------- limits
def horizontal_displacement_m(pos_i) -> float:
    """Horizontal displacement of a point in {I} from the well head, √(x² + y²), m."""
    return math.hypot(float(pos_i[0]), float(pos_i[1]))


@dataclass(frozen=True)
class LoadCheck:
    """One measured load against its pipe limit (the supervisor trips on it, the display warns).

    value and limit in `unit`. `at_m` is what the limit depends on: the unsupported length for
    buckling (with `k_factor`), the horizontal displacement for twist-off; `where` says so.
    """

    code: str  # "buckling" or "twist_off"
    quantity: str  # "WOB", "TD torque"
    value: float
    limit: float
    unit: str
    at_m: float
    k_factor: float = K_PINNED_PINNED
    digits: int = 2

    @property
    def where(self) -> str:
        if self.code == "buckling":
            return f"({self.at_m:.2f} m unsupported, K {self.k_factor:g})"
        out = f"at {self.at_m / INCH_M:.1f} in ({self.at_m:.3f} m) displacement"
        if self.limit == 0.0:
            out += " (bending alone yields the pipe there)"
        return out

    @property
    def exceeded(self) -> bool:
        return self.value > self.limit

    @property
    def ratio(self) -> float:
        """value / limit (inf for a positive load on a zero limit)."""
        if self.limit > 0.0:
            return self.value / self.limit
        return math.inf if self.value > 0.0 else 0.0

    @property
    def limit_name(self) -> str:
        return self.code.replace("_", "-")

    def message(self) -> str:
        """E.g. 'TD torque 7.90 N·m above twist-off limit 6.00 N·m at 4.0 in displacement'."""
        d = self.digits
        rel = "above" if self.exceeded else f"at {self.ratio:.0%} of"
        return (
            f"{self.quantity} {self.value:.{d}f} {self.unit} {rel} {self.limit_name} limit "
            f"{self.limit:.{d}f} {self.unit} {self.where}"
        )


@dataclass(frozen=True)
class DrillStringLimits:
    """Limits of the drill string for the supervisor and the planner (SI units).

    min_radius_safe_m: smallest radius of curvature the planner accepts; the thesis's safety
    value 1.32 m (4 in over the build) for 6061-T6 by default (max_dls_rad_m = 1/RC_safe).
    max_wob_n: buckling WOB of the unsupported length (eq. 3.11) / buckling_safety_factor.
    burst_drilling_pa / burst_tripping_pa: eq. 3.12 with SF 3 / 2. Twist-off at the design
    pressure and WOB (default 100 bar, 500 N, the thesis's worst case of Table 3.3), divided by
    twist_off_safety_factor. build_tvd_m: the TVD over which a horizontal displacement is built
    (the arc of `radius_for_displacement`); the thesis's 20 in by default.
    """

    material: Material = AL_6061_T6
    pipe: PipeGeometry = DRILL_PIPE
    min_radius_safe_m: float = 1.32
    unsupported_length_m: float = 1.0
    k_factor: float = K_PINNED_PINNED
    design_pressure_pa: float = 100.0 * BAR_PA
    design_wob_n: float = 500.0
    build_tvd_m: float = BUILD_TVD_M
    buckling_safety_factor: float = 1.0
    twist_off_safety_factor: float = 1.0

    @property
    def max_dls_rad_m(self) -> float:
        return 1.0 / self.min_radius_safe_m

    @property
    def max_dls_deg_m(self) -> float:
        return math.degrees(self.max_dls_rad_m)

    @cached_property
    def min_radius_elastic_m(self) -> float:
        return min_radius_of_curvature(self.material, self.pipe)

    @cached_property
    def buckling_load_n(self) -> float:
        """Critical WOB of the unsupported length, no safety factor (eq. 3.11), N."""
        return max_wob_buckling(self.material, self.pipe, self.unsupported_length_m, self.k_factor)

    @cached_property
    def max_wob_n(self) -> float:
        """Largest WOB allowed: the buckling load over its safety factor, N."""
        return self.buckling_load_n / self.buckling_safety_factor

    @property
    def burst_drilling_pa(self) -> float:
        return burst_pressure(self.material, self.pipe, 3.0)

    @property
    def burst_tripping_pa(self) -> float:
        return burst_pressure(self.material, self.pipe, 2.0)

    @cached_property
    def _twist_off(self) -> TwistOff:
        return TwistOff(self.material, self.pipe, self.design_pressure_pa, self.design_wob_n)

    def twist_off_torque_at_radius_nm(self, radius_of_curvature_m: float) -> float:
        """Allowed torque (N·m) of the pipe bent to radius RC (m; inf = straight)."""
        return self._twist_off.torque(radius_of_curvature_m) / self.twist_off_safety_factor

    def twist_off_torque_at_dls_nm(self, dls_rad_m: float) -> float:
        """Allowed torque (N·m) at dogleg severity `dls_rad_m` (rad/m)."""
        rc = math.inf if dls_rad_m <= 0.0 else 1.0 / dls_rad_m
        return self.twist_off_torque_at_radius_nm(rc)

    def twist_off_torque_nm(self, horizontal_displacement_m: float) -> float:
        """Allowed torque (N·m) for a build to `horizontal_displacement_m` (Table 3.3)."""
        return self.twist_off_torque_at_radius_nm(
            radius_for_displacement(horizontal_displacement_m, self.build_tvd_m)
        )

    # ------------------------------------------------------------------ loads against limits
    def buckling_check(self, wob_n: float) -> LoadCheck:
        """The WOB (N, compression positive) against the buckling limit."""
        return LoadCheck(
            "buckling",
            "WOB",
            wob_n,
            self.max_wob_n,
            "N",
            self.unsupported_length_m,
            self.k_factor,
            digits=0,
        )

    def twist_off_check(self, torque_nm: float, horizontal_displacement_m: float) -> LoadCheck:
        """|torque| (N·m) against the twist-off limit at this horizontal displacement (m)."""
        h = horizontal_displacement_m
        limit = self.twist_off_torque_nm(h)
        return LoadCheck("twist_off", "TD torque", abs(torque_nm), limit, "N·m", h)

    def exceeded(
        self, wob_n: float, torque_nm: float, horizontal_displacement_m: float
    ) -> LoadCheck | None:
        """The first limit a measured WOB or torque exceeds (buckling first), else None.

        The same test as `checks(...)[k].exceeded`, without building the checks (every tick)."""
        if wob_n > self.max_wob_n:
            return self.buckling_check(wob_n)
        if abs(torque_nm) > self.twist_off_torque_nm(horizontal_displacement_m):
            return self.twist_off_check(torque_nm, horizontal_displacement_m)
        return None

    def checks(
        self, wob_n: float, torque_nm: float, horizontal_displacement_m: float
    ) -> tuple[LoadCheck, LoadCheck]:
        """(buckling, twist-off) checks of a measured WOB and torque at a displacement."""
        return (
            self.buckling_check(wob_n),
            self.twist_off_check(torque_nm, horizontal_displacement_m),
        )
