"""numba kernels of the NMPC's compiled path (see `nmpc_kernels`): the shooting with its
sensitivities and the condensing. Imported only through `nmpc_kernels.jit_kernels()` (it imports
numba). Sizes: n prediction steps, c moves, nd = 7·n state unknowns, nz = 3·c + n moves and
slacks; matrices are C-ordered numpy arrays.
"""

from __future__ import annotations

import hashlib
import inspect

import numba
import numpy as np

from sim_core.control import _nmpc_rhs

# numba's on-disk cache is keyed by this file alone: a regenerated right-hand side must change
# this file too, or the cached machine code would keep the old model. A test checks the hash;
# a mismatch makes the compiled path unavailable (the NMPC then takes the pure path).
RHS_SHA256 = "e8cb631bba5e637f"  # first 16 hex digits of sha256(_nmpc_rhs.py)


def rhs_sha256() -> str:
    """The first 16 hex digits of the sha256 of `_nmpc_rhs.py`'s text."""
    return hashlib.sha256(inspect.getsource(_nmpc_rhs).encode()).hexdigest()[:16]


if rhs_sha256() != RHS_SHA256:
    raise ImportError("_nmpc_rhs.py was regenerated: update _nmpc_jit.RHS_SHA256")

NX = 7
NU = 3
NS = NX + NU  # sensitivity columns: ∂/∂x0 and ∂/∂u
NFX = len(_nmpc_rhs.FX_ROW)
NFU = len(_nmpc_rhs.FU_ROW)
RHS = NX + NFX + NFU  # f, the nonzeros of ∂f/∂x and of ∂f/∂u
FX_ROW, FX_COL = _nmpc_rhs.FX_ROW, _nmpc_rhs.FX_COL
FU_ROW, FU_COL = _nmpc_rhs.FU_ROW, _nmpc_rhs.FU_COL
# the state columns before the first one f depends on (the position) keep their unit column
# in ∂x⁺/∂x0: the sensitivities carry the columns from M0 on only
M0 = min(FX_COL)

_jit = numba.njit(cache=True, error_model="numpy")
averaged_rhs = _jit(_nmpc_rhs.averaged_rhs)
averaged_f = _jit(_nmpc_rhs.averaged_f)


@_jit
def _sens_rate(buf, z, dk):
    """dk = ∂f/∂x·z + [0 | ∂f/∂u] for z (7, 10), its columns from M0 on (the others are zero);
    buf: f and the Jacobians' nonzeros."""
    for i in range(NX):
        for m in range(M0, NS):
            dk[i, m] = 0.0
    for p in range(NFX):
        v = buf[NX + p]
        i, j = FX_ROW[p], FX_COL[p]
        for m in range(M0, NS):
            dk[i, m] += v * z[j, m]
    for p in range(NFU):
        dk[FU_ROW[p], NX + FU_COL[p]] += buf[NX + NFX + p]


@_jit
def rk4_sens(x0, u, rop, h_step, substeps, theta, xn, z, work, dk, zs):
    """RK4 of the averaged model over h_step s (`substeps` steps, as `averaged_model.rk4_step`)
    from x0 with input u: x⁺ into xn (7,), [∂x⁺/∂x0 | ∂x⁺/∂u] into z (7, 10). Scratch: work
    (4, RHS) for the right-hand sides, dk (4, 7, 10), zs (7, 10)."""
    h = h_step / substeps
    x = xn
    x[:] = x0
    z[:, :] = 0.0
    for i in range(NX):
        z[i, i] = 1.0
    xs = np.empty(NX)
    for i in range(NX):  # the columns before M0 of zs stay the unit columns of z
        for m in range(M0):
            zs[i, m] = z[i, m]
    for _ in range(substeps):
        averaged_rhs(x, u, rop, theta, work[0])
        _sens_rate(work[0], z, dk[0])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[0, i]
            for m in range(M0, NS):
                zs[i, m] = z[i, m] + 0.5 * h * dk[0, i, m]
        averaged_rhs(xs, u, rop, theta, work[1])
        _sens_rate(work[1], zs, dk[1])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[1, i]
            for m in range(M0, NS):
                zs[i, m] = z[i, m] + 0.5 * h * dk[1, i, m]
        averaged_rhs(xs, u, rop, theta, work[2])
        _sens_rate(work[2], zs, dk[2])
        for i in range(NX):
            xs[i] = x[i] + h * work[2, i]
            for m in range(M0, NS):
                zs[i, m] = z[i, m] + h * dk[2, i, m]
        averaged_rhs(xs, u, rop, theta, work[3])
        _sens_rate(work[3], zs, dk[3])
        for i in range(NX):
            k1, k2, k3, k4 = work[0, i], work[1, i], work[2, i], work[3, i]
            x[i] = x[i] + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            for m in range(M0, NS):
                d1, d2, d3, d4 = dk[0, i, m], dk[1, i, m], dk[2, i, m], dk[3, i, m]
                z[i, m] = z[i, m] + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)


@_jit
def rk4(x0, u, rop, h_step, substeps, theta, xn, work):
    """RK4 of the averaged model (x⁺ only, as `averaged_model.rk4_step`; the right-hand side
    without its Jacobians)."""
    h = h_step / substeps
    x = xn
    x[:] = x0
    xs = np.empty(NX)
    for _ in range(substeps):
        averaged_f(x, u, rop, theta, work[0])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[0, i]
        averaged_f(xs, u, rop, theta, work[1])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[1, i]
        averaged_f(xs, u, rop, theta, work[2])
        for i in range(NX):
            xs[i] = x[i] + h * work[2, i]
        averaged_f(xs, u, rop, theta, work[3])
        for i in range(NX):
            k1, k2, k3, k4 = work[0, i], work[1, i], work[2, i], work[3, i]
            x[i] = x[i] + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


@_jit
def _move(w, iu, k, c):
    """The input over prediction step k (`mpc_common.move_for_step`)."""
    j = min(k, c - 1)
    u = w[iu + NU * j : iu + NU * j + NU].copy()
    if k >= c:
        u[0] = 0.0
    return u


@_jit
def constraints(w, x0, rop, hs, n, c, substeps, theta, g):
    """The NLP's constraints g = [x_k − F(x_{k−1}, u_k) (7·n), wob_k + s_k, wob_k − s_k] at w."""
    iu = NX * n
    isl = iu + NU * c
    work = np.empty((4, RHS))
    xn = np.empty(NX)
    xprev = x0.copy()
    for k in range(n):
        rk4(xprev, _move(w, iu, k, c), rop, hs[k], substeps, theta, xn, work)
        for i in range(NX):
            g[NX * k + i] = w[NX * k + i] - xn[i]
            xprev[i] = w[NX * k + i]
    nd = NX * n
    for k in range(n):
        g[nd + k] = w[NX * k + 6] + w[isl + k]
        g[nd + n + k] = w[NX * k + 6] - w[isl + k]


@_jit
def shooting(w, x0, rop, hs, n, c, substeps, theta, g, a, b):
    """g (as `constraints`) and each step's A_k = ∂F/∂x_{k−1} (n, 7, 7), B_k = ∂F/∂u (n, 7, 3;
    the tool-face column zero after the control horizon, where ω_td is held at 0)."""
    iu = NX * n
    isl = iu + NU * c
    work = np.empty((4, RHS))
    xn = np.empty(NX)
    z = np.empty((NX, NS))
    dk = np.empty((4, NX, NS))
    zs = np.empty((NX, NS))
    xprev = x0.copy()
    for k in range(n):
        rk4_sens(xprev, _move(w, iu, k, c), rop, hs[k], substeps, theta, xn, z, work, dk, zs)
        for i in range(NX):
            g[NX * k + i] = w[NX * k + i] - xn[i]
            for j in range(NX):
                a[k, i, j] = z[i, j]
            for j in range(NU):
                b[k, i, j] = z[i, NX + j]
            if k >= c:
                b[k, i, 0] = 0.0
            xprev[i] = w[NX * k + i]
    nd = NX * n
    for k in range(n):
        g[nd + k] = w[NX * k + 6] + w[isl + k]
        g[nd + n + k] = w[NX * k + 6] - w[isl + k]


@_jit
def _backward(a, rhs, n):
    """rhs ← −L⁻ᵀ·rhs in place, by blocks (out_k = rhs_k + A_{k+1}ᵀ·out_{k+1})."""
    m = rhs.shape[1]
    for k in range(n - 2, -1, -1):
        for i in range(NX):
            for j in range(NX):
                v = a[k + 1, j, i]
                if v != 0.0:
                    for col in range(m):
                        rhs[NX * k + i, col] += v * rhs[NX * (k + 1) + j, col]
    for i in range(rhs.shape[0]):
        for col in range(m):
            rhs[i, col] = -rhs[i, col]


@_jit
def condense(
    w, n, c, a, b, g, r, jr, jr_colind, jr_row, w_band, reg, slack_reg,
    hc, gc, ac_t, band0, tx, t0, grad, jr_z, r_t,
):  # fmt: skip
    """The condensed QP of `NMPC._build_condensed` from the shooting (a, b, g) and the residuals
    r with their Jacobian jr (CSC nonzeros, `jr_colind`, `jr_row`). Writes hc (nz, nz), gc (nz,),
    ac_t (nz, 2n: the band rows' matrix transposed), band0 (2n,), tx (nd, nz), t0 (nd,),
    grad (nw,) and, for `step_multiplier`, jr_z (nr, nz) = ∂r/∂dz and r_t (nr,); returns f.
    Node k's state step depends on the moves 0…min(k, c−1) only (`_cols`), and hc is
    symmetric: the loops skip what is zero or mirrored."""
    nd = NX * n
    nu_all = NU * c
    nz = nu_all + n
    nr = r.shape[0]
    nw = nd + nz
    # the state steps: tx_k = A_k·tx_{k−1} + B_k·E_k, t0_k = A_k·t0_{k−1} − g_k
    for i in range(nd):
        for col in range(nz):
            tx[i, col] = 0.0
    for k in range(n):
        j = min(k, c - 1)
        ncol = _cols(k - 1, c) if k > 0 else 0
        for i in range(NX):
            s0 = -g[NX * k + i]
            if k > 0:
                for q in range(NX):
                    v = a[k, i, q]
                    if v != 0.0:
                        s0 += v * t0[NX * (k - 1) + q]
                        for col in range(ncol):
                            tx[NX * k + i, col] += v * tx[NX * (k - 1) + q, col]
            t0[NX * k + i] = s0
            for q in range(NU):
                tx[NX * k + i, NU * j + q] += b[k, i, q]
    # the residuals' Jacobian over (dz): jr_z = jr_x·tx + jr_z0, r_t = jr_x·t0; ∇f = jrᵀ·r + ∇lin
    for i in range(nr):
        r_t[i] = 0.0
        for q in range(nz):
            jr_z[i, q] = 0.0
    for i in range(nw):
        grad[i] = 0.0
    for col in range(nw):
        ncol = _cols(col // NX, c) if col < nd else 0
        for p in range(jr_colind[col], jr_colind[col + 1]):
            row = jr_row[p]
            v = jr[p]
            grad[col] += v * r[row]
            if col < nd:
                r_t[row] += v * t0[col]
                for q in range(ncol):
                    jr_z[row, q] += v * tx[col, q]
            else:
                jr_z[row, col - nd] += v
    isl = nd + nu_all
    f = 0.0
    ssum = 0.0
    ssq = 0.0
    for i in range(nr):
        f += r[i] * r[i]
    for k in range(n):
        s = w[isl + k]
        ssum += s
        ssq += s * s
        grad[isl + k] += w_band + slack_reg * s
    f = 0.5 * f + (w_band * ssum + 0.5 * slack_reg * ssq)
    # hc = jr_zᵀ·jr_z + reg·(txᵀ·tx + I) + slack, gc = jr_zᵀ·r_t + reg·txᵀ·t0 + txᵀ·∇f_x + ∇f_z
    for p in range(nz):
        for q in range(nz):
            hc[p, q] = 0.0
    for i in range(nr):
        end = 0  # past the row's last nonzero (the residuals hold no slacks: ≤ 3·c)
        for p in range(nz):
            if jr_z[i, p] != 0.0:
                end = p + 1
        for p in range(end):
            v = jr_z[i, p]
            if v != 0.0:
                for q in range(p, end):
                    hc[p, q] += v * jr_z[i, q]
    for i in range(nd):
        ncol = _cols(i // NX, c)
        for p in range(ncol):
            v = reg * tx[i, p]
            if v != 0.0:
                for q in range(p, ncol):
                    hc[p, q] += v * tx[i, q]
    for p in range(nz):
        hc[p, p] += reg + (slack_reg if p >= nu_all else 0.0)
        for q in range(p + 1, nz):
            hc[q, p] = hc[p, q]
    for p in range(nz):
        s = 0.0
        for i in range(nr):
            s += jr_z[i, p] * r_t[i]
        t = 0.0
        u = 0.0
        if p < nu_all:
            for i in range(nd):
                t += tx[i, p] * t0[i]
                u += tx[i, p] * grad[i]
        gc[p] = s + reg * t + u + grad[nd + p]
    # the band rows (wob_k ± s_k) over dz, and their value at dz = 0
    for k in range(n):
        iw = NX * k + 6
        for q in range(nz):
            ac_t[q, k] = tx[iw, q]
            ac_t[q, n + k] = tx[iw, q]
        ac_t[nu_all + k, k] += 1.0
        ac_t[nu_all + k, n + k] -= 1.0
        band0[k] = g[nd + k] + t0[iw]
        band0[n + k] = g[nd + n + k] + t0[iw]
    return f


@_jit
def _cols(k, c):
    """How many leading columns of tx node k's rows can be nonzero (its moves 0…min(k, c−1))."""
    return NU * (min(k, c - 1) + 1)


@_jit
def qp_data(
    w, x0, rop, hs, n, c, substeps, theta, r, jr, jr_colind, jr_row, w_band, reg, slack_reg,
    lbg, ubg, lbw, ubw, g, a, b, hc, gc, ac_t, band0, tx, t0, grad, jr_z, r_t,
    lba, uba, lbx, ubx,
):  # fmt: skip
    """One SQP iteration's QP at w in one call: `shooting`, `condense` and `qp_bounds` (lbg, ubg,
    lbw, ubw the NLP's bounds, whole); returns f."""
    shooting(w, x0, rop, hs, n, c, substeps, theta, g, a, b)
    f = condense(
        w, n, c, a, b, g, r, jr, jr_colind, jr_row, w_band, reg, slack_reg,
        hc, gc, ac_t, band0, tx, t0, grad, jr_z, r_t,
    )  # fmt: skip
    nd = NX * n
    qp_bounds(band0, lbg[nd:], ubg[nd:], w[nd:], lbw[nd:], ubw[nd:], lba, uba, lbx, ubx)
    return f


@_jit
def step_multiplier(n, a, g, lbg, ubg, tx, t0, jr, jr_colind, jr_row, jr_z, r_t, grad, reg,
                    dz, lam_band, dw, lam):  # fmt: skip
    """After the QP: the full step dw = [tx·dz + t0, dz], the shooting constraints' multipliers
    λ (nd,) from the states' stationarity, Lᵀ·λ = −(H·dw + ∇f + J_bandᵀ·λ_band)_X with
    H·dw's state rows jr_xᵀ·(jr_z·dz + r_t) + reg·dw_x (the pure path's m_z·dz + m_b·λ_band +
    m_0 as one vector), and returns (max(|λ|, |λ_band|), ∇f·dw, ‖violation of g‖₁)."""
    nd, nz = tx.shape
    nr = r_t.shape[0]
    for i in range(nd):
        s = t0[i]
        for q in range(nz):
            s += tx[i, q] * dz[q]
        dw[i] = s
    for q in range(nz):
        dw[nd + q] = dz[q]
    v = r_t.copy()
    for row in range(nr):
        for q in range(nz):
            v[row] += jr_z[row, q] * dz[q]
    for i in range(nd):
        lam[i] = reg * dw[i] + grad[i]
    for col in range(nd):
        for p in range(jr_colind[col], jr_colind[col + 1]):
            lam[col] += jr[p] * v[jr_row[p]]
    for k in range(n):
        lam[NX * k + 6] += lam_band[k] + lam_band[n + k]
    _backward(a, lam.reshape((nd, 1)), n)
    lam_max = 0.0
    for i in range(nd):
        lam_max = max(lam_max, abs(lam[i]))
    for q in range(lam_band.shape[0]):
        lam_max = max(lam_max, abs(lam_band[q]))
    gdw = 0.0
    for i in range(dw.shape[0]):
        gdw += grad[i] * dw[i]
    return lam_max, gdw, violation(g, lbg, ubg)


@_jit
def merit(w, x0, rop, hs, n, c, substeps, theta, r, w_band, slack_reg, g):
    """The merit's data at w: g (as `constraints`) and returns f = ½·|r|² + w_band·Σs + ½·ρ·|s|²
    for the residuals r at w."""
    constraints(w, x0, rop, hs, n, c, substeps, theta, g)
    isl = NX * n + NU * c
    f = 0.0
    for i in range(r.shape[0]):
        f += r[i] * r[i]
    ssum = 0.0
    ssq = 0.0
    for k in range(n):
        s = w[isl + k]
        ssum += s
        ssq += s * s
    return 0.5 * f + (w_band * ssum + 0.5 * slack_reg * ssq)


@_jit
def merit_phi(w, x0, rop, hs, n, c, substeps, theta, r, w_band, slack_reg, g, lbg, ubg, mu):
    """The ℓ1 merit f + μ·‖violation of g‖₁ at w (`merit`, `violation`)."""
    f = merit(w, x0, rop, hs, n, c, substeps, theta, r, w_band, slack_reg, g)
    return f + mu * violation(g, lbg, ubg)


@_jit
def violation(g, lbg, ubg):
    """‖constraint violation‖₁ of g against [lbg, ubg]."""
    v = 0.0
    for i in range(g.shape[0]):
        if g[i] < lbg[i]:
            v += lbg[i] - g[i]
        elif g[i] > ubg[i]:
            v += g[i] - ubg[i]
    return v


@_jit
def qp_bounds(band0, lbg_band, ubg_band, w_z, lbw_z, ubw_z, lba, uba, lbx, ubx):
    """The condensed QP's bounds: the band rows less their value at dz = 0, the moves' and
    slacks' bounds less their value at w."""
    for i in range(band0.shape[0]):
        lba[i] = lbg_band[i] - band0[i]
        uba[i] = ubg_band[i] - band0[i]
    for i in range(w_z.shape[0]):
        lbx[i] = lbw_z[i] - w_z[i]
        ubx[i] = ubw_z[i] - w_z[i]


@_jit
def shifted_guess(w_old, shift, n, c, phi0, rad, lbw, ubw, out):
    """`NMPC._shifted_guess` into out, clipped to [lbw, ubw]: the states and slacks through the
    (n, n) shift matrix, the moves one on (the last holding the tool face), whole turns of the
    tool face out of the moves and out of the nodes after them, and the nodes moved by the whole
    turns between the estimate's roll phi0 and w_old's (rad: the tool face one move of 1 RPM
    turns)."""
    iu = NX * n
    isl = iu + NU * c
    two_pi = 2.0 * np.pi
    for k in range(n):
        for i in range(NX):
            v = 0.0
            for j in range(n):
                v += shift[k, j] * w_old[NX * j + i]
            out[NX * k + i] = v
        v = 0.0
        for j in range(n):
            v += shift[k, j] * w_old[isl + j]
        out[isl + k] = v
    turns = np.empty(c)
    cum = 0.0
    for j in range(c):
        src = iu + NU * min(j + 1, c - 1)
        for q in range(NU):
            out[iu + NU * j + q] = w_old[src + q]
        if j == c - 1:
            out[iu + NU * j] = 0.0
        t = np.round(out[iu + NU * j] * (rad / two_pi))
        out[iu + NU * j] -= t * (two_pi / rad)
        cum += t
        turns[j] = cum
    whole = two_pi * np.round((phi0 - w_old[3]) / two_pi)
    for k in range(n):
        out[NX * k + 3] -= two_pi * turns[min(k, c - 1)]
        out[NX * k + 3] += whole
    for i in range(out.shape[0]):
        out[i] = min(max(out[i], lbw[i]), ubw[i])


@_jit
def box_qp(h, g, a_t, lba, uba, lbx, ubx, state, x, lam_a, lam_x):
    """The strictly convex QP min ½xᵀhx + gᵀx, lbx ≤ x ≤ ubx, lba ≤ a·x ≤ uba (a_t: a
    transposed, (nz, nb)) when none of the a-rows binds: a primal–dual active-set method on the
    bounds alone, from the bounds held last time (state (nz,) int8: −1 at the lower bound, +1
    at the upper, 0 free; updated), each pass solving for the free variables (Cholesky of their
    block of h) and moving the bounds that are crossed or pulled away from at once. Writes x and
    CasADi's multipliers (h·x + g + aᵀ·λ_a + λ_x = 0, λ < 0 at a lower bound, > 0 at an upper
    one). Returns False when an a-row is violated at the bounds' optimum, the free block is not
    positive definite or the passes run out: then the caller asks the general solver (daqp);
    a True solve is certified by `qp_optimal` before use."""
    nz, nb = a_t.shape
    hff = np.empty((nz, nz))
    rhs = np.empty(nz)
    free = np.empty(nz, dtype=np.int64)
    gscale = 1.0
    for i in range(nz):
        gscale = max(gscale, abs(g[i]))
        if state[i] < 0 and not lbx[i] > -np.inf or state[i] > 0 and not ubx[i] < np.inf:
            state[i] = 0
    for _ in range(2 * nz + 5):
        nf = 0
        for i in range(nz):
            if state[i] < 0:
                x[i] = lbx[i]
            elif state[i] > 0:
                x[i] = ubx[i]
            else:
                free[nf] = i
                nf += 1
        for a in range(nf):  # h_FF·x_F = −g_F − h_FB·x_B, by Cholesky (lower, in place)
            i = free[a]
            s = -g[i]
            for j in range(nz):
                if state[j] != 0:
                    s -= h[i, j] * x[j]
            rhs[a] = s
            for b in range(a + 1):
                hff[a, b] = h[i, free[b]]
        for j in range(nf):
            s = hff[j, j]
            for k in range(j):
                s -= hff[j, k] * hff[j, k]
            if not s > 0.0:
                return False
            hff[j, j] = np.sqrt(s)
            for i in range(j + 1, nf):
                s = hff[i, j]
                for k in range(j):
                    s -= hff[i, k] * hff[j, k]
                hff[i, j] = s / hff[j, j]
        for i in range(nf):
            s = rhs[i]
            for k in range(i):
                s -= hff[i, k] * rhs[k]
            rhs[i] = s / hff[i, i]
        for i in range(nf - 1, -1, -1):
            s = rhs[i]
            for k in range(i + 1, nf):
                s -= hff[k, i] * rhs[k]
            rhs[i] = s / hff[i, i]
        for a in range(nf):
            x[free[a]] = rhs[a]
        changed = False
        for i in range(nz):
            if state[i] == 0:
                if x[i] < lbx[i] - 1e-12 * (1.0 + abs(lbx[i])):
                    state[i] = -1
                    changed = True
                elif x[i] > ubx[i] + 1e-12 * (1.0 + abs(ubx[i])):
                    state[i] = 1
                    changed = True
                lam_x[i] = 0.0
                continue
            mu = g[i]  # the gradient; a bound holds while it pushes against it
            for j in range(nz):
                mu += h[i, j] * x[j]
            lam_x[i] = -mu
            if state[i] * mu > 1e-12 * gscale:
                state[i] = 0
                changed = True
        if not changed:
            break
    else:
        return False
    for r in range(nb):
        lam_a[r] = 0.0
        v = 0.0
        for p in range(nz):
            v += a_t[p, r] * x[p]
        if v < lba[r] - 1e-9 * (1.0 + abs(lba[r])) or v > uba[r] + 1e-9 * (1.0 + abs(uba[r])):
            return False
    return True


@_jit
def _near(v, lo, hi, tol):
    """v within [lo, hi] widened by tol·(1 + |bound|)."""
    return v >= lo - tol * (1.0 + abs(lo)) and v <= hi + tol * (1.0 + abs(hi))


@_jit
def qp_optimal(h, g, a_t, x, lam_a, lam_x, lba, uba, lbx, ubx, tol):
    """Whether (x, λ_a, λ_x) is an optimum of the convex QP min ½xᵀhx + gᵀx, lba ≤ a·x ≤ uba,
    lbx ≤ x ≤ ubx (CasADi's signs: h·x + g + aᵀ·λ_a + λ_x = 0, λ < 0 at a lower bound, > 0 at
    an upper one): stationarity relative to the gradient's size, feasibility, the multipliers'
    signs and complementarity, each to tol. A convex QP's KKT point is its solution, so this
    certifies a solve without asking the solver (its statistics cost more than the check)."""
    nz = x.shape[0]
    nb = lam_a.shape[0]
    scale = 1.0
    stat = 0.0
    for p in range(nz):
        hx = 0.0
        for q in range(nz):
            hx += h[p, q] * x[q]
        s = hx + g[p] + lam_x[p]
        for i in range(nb):
            s += a_t[p, i] * lam_a[i]
        scale = max(scale, abs(hx), abs(g[p]))
        stat = max(stat, abs(s))
    if not stat <= tol * scale:  # (also false for NaN)
        return False
    for p in range(nz):
        if not _near(x[p], lbx[p], ubx[p], tol):
            return False
        if lam_x[p] < 0.0 and not _near(x[p], lbx[p], lbx[p], tol):
            return False
        if lam_x[p] > 0.0 and not _near(x[p], ubx[p], ubx[p], tol):
            return False
    for i in range(nb):
        ax = 0.0
        for p in range(nz):
            ax += a_t[p, i] * x[p]
        if not _near(ax, lba[i], uba[i], tol):
            return False
        if lam_a[i] < 0.0 and not _near(ax, lba[i], lba[i], tol):
            return False
        if lam_a[i] > 0.0 and not _near(ax, uba[i], uba[i], tol):
            return False
    return True
