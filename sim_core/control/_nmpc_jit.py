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
RHS_SHA256 = "af629b498cdd3bac"  # first 16 hex digits of sha256(_nmpc_rhs.py)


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

_jit = numba.njit(cache=True)
averaged_rhs = _jit(_nmpc_rhs.averaged_rhs)


@_jit
def _sens_rate(buf, z, dk):
    """dk = ∂f/∂x·z + [0 | ∂f/∂u] for z (7, 10); buf: f and the Jacobians' nonzeros."""
    dk[:, :] = 0.0
    for p in range(NFX):
        v = buf[NX + p]
        i, j = FX_ROW[p], FX_COL[p]
        for m in range(NS):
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
    for _ in range(substeps):
        averaged_rhs(x, u, rop, theta, work[0])
        _sens_rate(work[0], z, dk[0])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[0, i]
            for m in range(NS):
                zs[i, m] = z[i, m] + 0.5 * h * dk[0, i, m]
        averaged_rhs(xs, u, rop, theta, work[1])
        _sens_rate(work[1], zs, dk[1])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[1, i]
            for m in range(NS):
                zs[i, m] = z[i, m] + 0.5 * h * dk[1, i, m]
        averaged_rhs(xs, u, rop, theta, work[2])
        _sens_rate(work[2], zs, dk[2])
        for i in range(NX):
            xs[i] = x[i] + h * work[2, i]
            for m in range(NS):
                zs[i, m] = z[i, m] + h * dk[2, i, m]
        averaged_rhs(xs, u, rop, theta, work[3])
        _sens_rate(work[3], zs, dk[3])
        for i in range(NX):
            k1, k2, k3, k4 = work[0, i], work[1, i], work[2, i], work[3, i]
            x[i] = x[i] + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            for m in range(NS):
                d1, d2, d3, d4 = dk[0, i, m], dk[1, i, m], dk[2, i, m], dk[3, i, m]
                z[i, m] = z[i, m] + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)


@_jit
def rk4(x0, u, rop, h_step, substeps, theta, xn, work):
    """RK4 of the averaged model (x⁺ only, as `averaged_model.rk4_step`)."""
    h = h_step / substeps
    x = xn
    x[:] = x0
    xs = np.empty(NX)
    for _ in range(substeps):
        averaged_rhs(x, u, rop, theta, work[0])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[0, i]
        averaged_rhs(xs, u, rop, theta, work[1])
        for i in range(NX):
            xs[i] = x[i] + 0.5 * h * work[1, i]
        averaged_rhs(xs, u, rop, theta, work[2])
        for i in range(NX):
            xs[i] = x[i] + h * work[2, i]
        averaged_rhs(xs, u, rop, theta, work[3])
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
    hc, gc, ac_t, band0, tx, t0, grad, m_z, m_b, m_0,
):  # fmt: skip
    """The condensed QP of `NMPC._build_condensed` from the shooting (a, b, g) and the residuals
    r with their Jacobian jr (CSC nonzeros, `jr_colind`, `jr_row`). Writes hc (nz, nz), gc (nz,),
    ac_t (nz, 2n: the band rows' matrix transposed), band0 (2n,), tx (nd, nz), t0 (nd,),
    grad (nw,), m_z (nd, nz), m_b (nd, 2n), m_0 (nd,); returns f."""
    nd = NX * n
    nu_all = NU * c
    nz = nu_all + n
    nr = r.shape[0]
    nw = nd + nz
    # the state steps: tx_k = A_k·tx_{k−1} + B_k·E_k, t0_k = A_k·t0_{k−1} − g_k
    tx[:, :] = 0.0
    for k in range(n):
        j = min(k, c - 1)
        for i in range(NX):
            s0 = -g[NX * k + i]
            if k > 0:
                for q in range(NX):
                    s0 += a[k, i, q] * t0[NX * (k - 1) + q]
            t0[NX * k + i] = s0
            if k > 0:
                for q in range(NX):
                    v = a[k, i, q]
                    if v != 0.0:
                        for col in range(nu_all):
                            tx[NX * k + i, col] += v * tx[NX * (k - 1) + q, col]
            for q in range(NU):
                tx[NX * k + i, NU * j + q] += b[k, i, q]
    # the residuals' Jacobian over (dz): jr_z = jr_x·tx + jr_z0, r_t = jr_x·t0; ∇f = jrᵀ·r + ∇lin
    jr_z = np.zeros((nr, nz))
    r_t = np.zeros(nr)
    for i in range(nw):
        grad[i] = 0.0
    for col in range(nw):
        for p in range(jr_colind[col], jr_colind[col + 1]):
            row = jr_row[p]
            v = jr[p]
            grad[col] += v * r[row]
            if col < nd:
                r_t[row] += v * t0[col]
                for q in range(nu_all):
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
    hc[:, :] = 0.0
    ttx = np.zeros((nz, nz))
    for i in range(nr):
        for p in range(nz):
            v = jr_z[i, p]
            if v != 0.0:
                for q in range(nz):
                    hc[p, q] += v * jr_z[i, q]
    for i in range(nd):
        for p in range(nu_all):
            v = tx[i, p]
            if v != 0.0:
                for q in range(nu_all):
                    ttx[p, q] += v * tx[i, q]
    for p in range(nz):
        for q in range(nz):
            hc[p, q] += reg * ttx[p, q]
        hc[p, p] += reg + (slack_reg if p >= nu_all else 0.0)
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
    # the shooting multipliers: λ = m_z·dz + m_b·λ_band + m_0 (Lᵀ·λ = −(H·dw + ∇f + J_bᵀ·λ_b)_X)
    for i in range(nd):
        for q in range(nz):
            m_z[i, q] = reg * tx[i, q]
        m_0[i] = reg * t0[i] + grad[i]
        for q in range(2 * n):
            m_b[i, q] = 0.0
    for col in range(nd):
        for p in range(jr_colind[col], jr_colind[col + 1]):
            row = jr_row[p]
            v = jr[p]
            m_0[col] += v * r_t[row]
            for q in range(nz):
                m_z[col, q] += v * jr_z[row, q]
    for k in range(n):
        m_b[NX * k + 6, k] = 1.0
        m_b[NX * k + 6, n + k] = 1.0
    _backward(a, m_z, n)
    _backward(a, m_b, n)
    m0 = m_0.reshape((nd, 1))
    _backward(a, m0, n)
    return f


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
def recover(tx, t0, m_z, m_b, m_0, dz, lam_band, dw):
    """The full step dw = [tx·dz + t0, dz] and the largest multiplier, max(|λ_dyn|, |λ_band|)
    with λ_dyn = m_z·dz + m_b·λ_band + m_0."""
    nd, nz = tx.shape
    lam_max = 0.0
    for i in range(nd):
        s = t0[i]
        lam = m_0[i]
        for q in range(nz):
            s += tx[i, q] * dz[q]
            lam += m_z[i, q] * dz[q]
        for q in range(lam_band.shape[0]):
            lam += m_b[i, q] * lam_band[q]
        dw[i] = s
        lam_max = max(lam_max, abs(lam))
    for q in range(nz):
        dw[nd + q] = dz[q]
    for q in range(lam_band.shape[0]):
        lam_max = max(lam_max, abs(lam_band[q]))
    return lam_max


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
