"""The simulated rig's tick as one function over numbers: motors, ROP logic, jams, the Euler step
of the model and its process noise, the load cell (thesis §2.5, §6.1, §7.4.1; SPEC §2–3).

Written once, run either way: `Plant` calls `plant_step` as plain Python (the pure path) or as
numba machine code (`kernels.plant_kernel()`), the same operations in the same order, so both
give the same numbers. The Euler step inside is the kernel generated from `model.derivative`
(`sim_core/_euler_kernel.py`); the hoisting speed and the load cell are `model`'s own functions.

Arguments (units: s, RPM, m, m/s, N·m, N):
- `s` (`N_STATE`,): the plant's scalars (`T` … `ON_BOTTOM`, flags as 0.0/1.0), updated in place;
- `x` (7,): the model state [x_c, y_c, z_c, φ, θ, ψ, P_wob], replaced by the new state `x_out`;
- `cmd` (3,): commanded top-drive and hoisting-motor speeds, RPM, and the downhole motor on (1.0);
- `c` (`N_CONST`,): the run's constants (`DT` … `SD_POS`);
- `theta`: `kernels.param_vector(params)`; `params`: the model parameters as a one-element
  record array, `kernels.param_record(params)` (`.view(np.recarray)` for plain Python);
- `normals`, `k`: standard normal draws of the plant's generator and the index of the next one
  (the caller keeps at least 6 ahead); returns the new index.
"""

from __future__ import annotations

from sim_core._euler_kernel import euler_step
from sim_core.model import hoist_speed_m_s, load_cell_wob
from sim_core.units import RPM_TO_RAD_S

# the plant's scalars in `s`, by the names `Plant` gives them (flags as 0.0/1.0 here)
STATE_FIELDS = (
    "t",
    "td_rpm",
    "hm_rpm",
    "motor_on_time",
    "p_hm",
    "l_drilled",
    "rop",
    "torque",
    "td_angle",
    "jammed",
    "on_bottom",
)
T, TD_RPM, HM_RPM, MOTOR_ON_TIME, P_HM, L_DRILLED, ROP, TORQUE, TD_ANGLE, JAMMED, ON_BOTTOM = range(
    len(STATE_FIELDS)
)
N_STATE = len(STATE_FIELDS)
FLAGS = frozenset(("jammed", "on_bottom"))
# the run's constants in `c`: dt; the rig's speed and acceleration limits; the downhole motor's
# spin-up; process noise on (1.0) and its σ per step on the Euler-rate and position channels;
# the ROP model (1.0: the thesis's constant ROP) with its nominal ROP, reference WOB, WOB
# exponent and torque at nominal
(
    DT,
    TD_LIMIT,
    HM_LIMIT,
    TD_ACCEL,
    HM_ACCEL,
    SPINUP,
    NOISY,
    SD_OMEGA,
    SD_POS,
    ROP_THESIS,
    ROP_NOMINAL,
    WOB_REF,
    WOB_EXPONENT,
    TORQUE_NOMINAL,
) = range(14)
N_CONST = 14


def slew(current: float, target: float, rate: float, dt: float) -> float:
    """`current` moved towards `target` by at most rate·dt."""
    step = rate * dt
    return current + max(-step, min(step, target - current))


def rop_and_torque(wob: float, motor_ready: bool, on_bottom: bool, jammed: bool, c) -> tuple:
    """(ROP m/s, top-drive torque N·m) the rock gives at `wob` N (SPEC §3)."""
    if not (motor_ready and on_bottom):
        return 0.0, 0.0
    if jammed:
        return 0.0, 3.0 * c[TORQUE_NOMINAL]
    if c[ROP_THESIS] != 0.0:
        rop = c[ROP_NOMINAL]
    else:
        rop = min(3.0 * c[ROP_NOMINAL], c[ROP_NOMINAL] * (wob / c[WOB_REF]) ** c[WOB_EXPONENT])
    return rop, c[TORQUE_NOMINAL] * wob / c[WOB_REF]


def plant_step(s, x, cmd, c, theta, params, normals, k, u, rop_dt, x_out) -> int:
    """One tick of the plant (see the module docstring); `u` (2,) and `rop_dt` (2,) are scratch
    arrays for the Euler kernel's inputs."""
    dt = c[DT]
    params = params[0]
    td_cmd = max(-c[TD_LIMIT], min(c[TD_LIMIT], cmd[0]))
    hm_cmd = max(-c[HM_LIMIT], min(c[HM_LIMIT], cmd[1]))
    td_rpm = slew(s[TD_RPM], td_cmd, c[TD_ACCEL], dt)
    hm_rpm = slew(s[HM_RPM], hm_cmd, c[HM_ACCEL], dt)
    motor_on = cmd[2] != 0.0
    motor_on_time = s[MOTOR_ON_TIME] + dt if motor_on else 0.0
    motor_ready = motor_on and motor_on_time >= c[SPINUP]

    on_bottom = s[P_HM] > s[L_DRILLED]
    jammed = s[JAMMED] != 0.0 and on_bottom
    rop, torque = rop_and_torque(x[6], motor_ready, on_bottom, jammed, c)
    p_hm_next = s[P_HM] + dt * hoist_speed_m_s(hm_rpm, params)
    # the bit cannot drill past where the string holds it
    rop = max(0.0, min(rop, (p_hm_next - s[L_DRILLED]) / dt))

    u[0] = td_rpm
    u[1] = hm_rpm
    rop_dt[0] = rop
    rop_dt[1] = dt
    euler_step(x, u, rop_dt, theta, x_out)
    if rop > 0.0 and c[NOISY] != 0.0:
        for i in range(3):  # the Euler-rate channels' 3 draws, then the position channels' 3
            x_out[3 + i] += c[SD_OMEGA] * normals[k + i]
            x_out[i] += c[SD_POS] * normals[k + 3 + i]
        k += 6
    l_drilled = s[L_DRILLED] + dt * rop
    x_out[6] = load_cell_wob(p_hm_next, l_drilled, params)

    s[TD_RPM] = td_rpm
    s[HM_RPM] = hm_rpm
    s[MOTOR_ON_TIME] = motor_on_time
    s[ON_BOTTOM] = 1.0 if on_bottom else 0.0
    s[JAMMED] = 1.0 if jammed else 0.0
    s[ROP] = rop
    s[TORQUE] = torque
    s[P_HM] = p_hm_next
    s[L_DRILLED] = l_drilled
    s[TD_ANGLE] += dt * td_rpm * RPM_TO_RAD_S
    s[T] += dt
    return k
