"""The two passes of the explicit step kernel (eqs. 5, 7, 9, 12 + stabilization) on the
:class:`~hmps.kernels.layout.Layout` of a model, with per-particle material.

Conventions are those of :mod:`hmps.kernels.types`, plus: ``L(x)_i = sum_j w_ij (x_j - x_i)``
(the MPS Laplacian sum), ``s_i = sum_j w_ij r0_ij`` (zero for a full, centrally symmetric
neighbourhood), ``c_i`` the stabilization coefficient and ``rho_i`` the density of particle i,
``nu = phys.viscous_coef``.

Stabilization folded in exactly.  The energy ``(1/2) sum_i c_i sum_j w_ij |z_ij|^2`` with
``z_ij = u_j - u_i - H_i r0_ij`` (H's variation drops out: ``sum_j w z_ij (x) r0_ij = 0``)
gives the force ``sum_j w_ij [(c_i + c_j)(u_j - u_i) - (c_i H_i + c_j H_j) r0_ij]`` on i, so
with ``Qt = Q - c H`` the total force is

    f_i = G_i + sum_j w_ij Qt_j r0_ij,
    G_i = Qt_i s_i + sum_j w_ij (c_i + c_j)(u_j - u_i) + rho_i nu L(v)_i

(+ ``scale f_ext`` on the free DOFs, times the mask).

* :func:`pass1`: per particle, from u and v of the start of the step: ``B = sum_j (u_j -
  u_i) (x) w r0``, ``H = B A^-1``, ``E``, ``S`` (the particle's Lamé constants), ``Qt =
  (I + H) S A^-1 - c_i H`` and ``G``.  Writes Qt (9, n) and G (3, n); H (n, 3, 3) only when
  asked.  On the table path ``s_i = 0`` and the Laplacian is ``2 c_i L(u)_i`` (the
  neighbourhood has one material label).
* :func:`pass2`: ``f_i = G_i + sum_j w_ij Qt_j r0_ij``, then either (``update``) the fused
  symplectic Euler update of every DOF, ``v += (dt / rho_i) mask (f + scale f_ext)``,
  ``u += dt v`` (a fixed DOF keeps its velocity), or ``mask (f + scale f_ext) -> F``.
  Pass 2 reads only Qt and G of other particles, so u, v are updated in place.

Interior tiles: every sum is a loop over the lanes of a tile (unit stride, unsigned
indices, table offsets fixed per loop, groups of 8/4/2/1 entries), which LLVM vectorises;
lanes accumulate in a per-thread scratch with a constant row stride; only the tile's runs
of interior particles are written out.  CSR particles: scalar code, i-terms hoisted.

State is structure-of-arrays (U, V, P = f_ext, M = mask, Qt, G, F of shape (3 or 9, n)):
:class:`Work`.  All arithmetic is float64; fastmath = {"contract"} only.  The summation
order differs from :mod:`hmps.kernels.passes` (pair differences, hoisted i-terms), so the
two agree to round-off, not bitwise.
"""
from collections import namedtuple

import numba
import numpy as np
from numba import njit, prange

from .layout import NSCR, TILE
from .tensor3 import green_lagrange, mm, svk_pk2
from .types import OPTS

_TS = np.uint64(TILE)
_R = tuple(np.uint64(r * TILE) for r in range(NSCR))  # row starts in the scratch
_RV = np.uint64(15 * TILE)  # scratch row of the viscous Laplacian

Work = namedtuple("Work", "U V P M QT G F scratch")
"""Work arrays of the step kernel (see :func:`make_work`): state U, V (3, n); f_ext P and
mask M (3, n); Qt (9, n); G (3, n); force F (3, n) of the unfused path; per-thread scratch."""


def make_work(n: int) -> Work:
    """Work arrays for ``n`` particles (reuse them across calls)."""
    e = lambda *s: np.zeros(s)  # noqa: E731
    return Work(U=e(3, n), V=e(3, n), P=e(3, n), M=e(3, n), QT=e(9, n), G=e(3, n), F=e(3, n),
                scratch=e(numba.config.NUMBA_NUM_THREADS, NSCR * TILE))


# ---------------------------------------------------------- interior tile building blocks
# All index arithmetic below is uint64 (Numba adds no negative-index wrap-around, so the
# loads at i +- o are unit-stride vector loads).

@njit(inline="always", **OPTS)
def _zero(dst, d0, L):
    for tt in range(L):
        dst[d0 + tt] = 0.0


@njit(inline="always", **OPTS)
def _copy(src, s0, dst, d0, L):
    """dst[d0 + tt] = src[s0 + tt]."""
    for tt in range(L):
        dst[d0 + tt] = src[s0 + tt]


@njit(inline="always", **OPTS)
def _diff8(src, dst, d0, i0, L, off, c, k):
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    o4, o5, o6, o7 = off[k + 4], off[k + 5], off[k + 6], off[k + 7]
    c0, c1, c2, c3 = c[k], c[k + 1], c[k + 2], c[k + 3]
    c4, c5, c6, c7 = c[k + 4], c[k + 5], c[k + 6], c[k + 7]
    for tt in range(L):
        t = i0 + tt
        dst[d0 + tt] += (c0 * (src[t + o0] - src[t - o0]) + c1 * (src[t + o1] - src[t - o1])
                         + c2 * (src[t + o2] - src[t - o2]) + c3 * (src[t + o3] - src[t - o3])
                         + c4 * (src[t + o4] - src[t - o4]) + c5 * (src[t + o5] - src[t - o5])
                         + c6 * (src[t + o6] - src[t - o6]) + c7 * (src[t + o7] - src[t - o7]))


@njit(inline="always", **OPTS)
def _diff4(src, dst, d0, i0, L, off, c, k):
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    c0, c1, c2, c3 = c[k], c[k + 1], c[k + 2], c[k + 3]
    for tt in range(L):
        t = i0 + tt
        dst[d0 + tt] += (c0 * (src[t + o0] - src[t - o0]) + c1 * (src[t + o1] - src[t - o1])
                         + c2 * (src[t + o2] - src[t - o2]) + c3 * (src[t + o3] - src[t - o3]))


@njit(inline="always", **OPTS)
def _diff2(src, dst, d0, i0, L, off, c, k):
    o0, o1 = off[k], off[k + 1]
    c0, c1 = c[k], c[k + 1]
    for tt in range(L):
        t = i0 + tt
        dst[d0 + tt] += c0 * (src[t + o0] - src[t - o0]) + c1 * (src[t + o1] - src[t - o1])


@njit(inline="always", **OPTS)
def _diff1(src, dst, d0, i0, L, off, c, k):
    o0 = off[k]
    c0 = c[k]
    for tt in range(L):
        t = i0 + tt
        dst[d0 + tt] += c0 * (src[t + o0] - src[t - o0])


@njit(inline="always", **OPTS)
def _diff_acc(src, dst, d0, i0, L, off, c, k0, k1):
    """dst[d0 + tt] += sum_{k0 <= k < k1} c[k] (src[i0+tt+off[k]] - src[i0+tt-off[k]])."""
    k = k0
    while k1 - k >= 8:
        _diff8(src, dst, d0, i0, L, off, c, k)
        k += 8
    if k1 - k >= 4:
        _diff4(src, dst, d0, i0, L, off, c, k)
        k += 4
    if k1 - k >= 2:
        _diff2(src, dst, d0, i0, L, off, c, k)
        k += 2
    if k1 - k >= 1:
        _diff1(src, dst, d0, i0, L, off, c, k)


@njit(inline="always", **OPTS)
def _lap8(src, dst, d0, i0, L, off, c, k):
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    o4, o5, o6, o7 = off[k + 4], off[k + 5], off[k + 6], off[k + 7]
    c0, c1, c2, c3 = c[k], c[k + 1], c[k + 2], c[k + 3]
    c4, c5, c6, c7 = c[k + 4], c[k + 5], c[k + 6], c[k + 7]
    for tt in range(L):
        t = i0 + tt
        x = src[t]
        dst[d0 + tt] += (c0 * ((src[t + o0] - x) + (src[t - o0] - x))
                         + c1 * ((src[t + o1] - x) + (src[t - o1] - x))
                         + c2 * ((src[t + o2] - x) + (src[t - o2] - x))
                         + c3 * ((src[t + o3] - x) + (src[t - o3] - x))
                         + c4 * ((src[t + o4] - x) + (src[t - o4] - x))
                         + c5 * ((src[t + o5] - x) + (src[t - o5] - x))
                         + c6 * ((src[t + o6] - x) + (src[t - o6] - x))
                         + c7 * ((src[t + o7] - x) + (src[t - o7] - x)))


@njit(inline="always", **OPTS)
def _lap4(src, dst, d0, i0, L, off, c, k):
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    c0, c1, c2, c3 = c[k], c[k + 1], c[k + 2], c[k + 3]
    for tt in range(L):
        t = i0 + tt
        x = src[t]
        dst[d0 + tt] += (c0 * ((src[t + o0] - x) + (src[t - o0] - x))
                         + c1 * ((src[t + o1] - x) + (src[t - o1] - x))
                         + c2 * ((src[t + o2] - x) + (src[t - o2] - x))
                         + c3 * ((src[t + o3] - x) + (src[t - o3] - x)))


@njit(inline="always", **OPTS)
def _lap1(src, dst, d0, i0, L, off, c, k):
    o0 = off[k]
    c0 = c[k]
    for tt in range(L):
        t = i0 + tt
        x = src[t]
        dst[d0 + tt] += c0 * ((src[t + o0] - x) + (src[t - o0] - x))


@njit(inline="always", **OPTS)
def _lap_acc(src, dst, d0, i0, L, off, c):
    """dst[d0 + tt] += sum_k c[k] ((src[t+off[k]] - src[t]) + (src[t-off[k]] - src[t])), t = i0 + tt."""
    m = off.shape[0]
    k = 0
    while m - k >= 8:
        _lap8(src, dst, d0, i0, L, off, c, k)
        k += 8
    if m - k >= 4:
        _lap4(src, dst, d0, i0, L, off, c, k)
        k += 4
    while k < m:
        _lap1(src, dst, d0, i0, L, off, c, k)
        k += 1


@njit(inline="always", **OPTS)
def _grad4(src, dst, dB, i0, L, off, hc, k):
    """B rows dB, dB+TILE, dB+2 TILE += sum of 4 half-table entries c_k (src[t+o] - src[t-o])."""
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    x0, x1, x2, x3 = hc[k, 0], hc[k + 1, 0], hc[k + 2, 0], hc[k + 3, 0]
    y0, y1, y2, y3 = hc[k, 1], hc[k + 1, 1], hc[k + 2, 1], hc[k + 3, 1]
    z0, z1, z2, z3 = hc[k, 2], hc[k + 1, 2], hc[k + 2, 2], hc[k + 3, 2]
    e0 = dB
    e1 = dB + _TS
    e2 = e1 + _TS
    for tt in range(L):
        t = i0 + tt
        d0 = src[t + o0] - src[t - o0]
        d1 = src[t + o1] - src[t - o1]
        d2 = src[t + o2] - src[t - o2]
        d3 = src[t + o3] - src[t - o3]
        dst[e0 + tt] += (x0 * d0 + x1 * d1) + (x2 * d2 + x3 * d3)
        dst[e1 + tt] += (y0 * d0 + y1 * d1) + (y2 * d2 + y3 * d3)
        dst[e2 + tt] += (z0 * d0 + z1 * d1) + (z2 * d2 + z3 * d3)


@njit(inline="always", **OPTS)
def _gradlap4(src, dst, dB, dG, i0, L, off, hc, wl, k):
    """_grad4 plus row dG += sum of wl_k ((src[t+o] - src[t]) + (src[t-o] - src[t]))."""
    o0, o1, o2, o3 = off[k], off[k + 1], off[k + 2], off[k + 3]
    x0, x1, x2, x3 = hc[k, 0], hc[k + 1, 0], hc[k + 2, 0], hc[k + 3, 0]
    y0, y1, y2, y3 = hc[k, 1], hc[k + 1, 1], hc[k + 2, 1], hc[k + 3, 1]
    z0, z1, z2, z3 = hc[k, 2], hc[k + 1, 2], hc[k + 2, 2], hc[k + 3, 2]
    l0, l1, l2, l3 = wl[k], wl[k + 1], wl[k + 2], wl[k + 3]
    e0 = dB
    e1 = dB + _TS
    e2 = e1 + _TS
    for tt in range(L):
        t = i0 + tt
        x = src[t]
        p0 = src[t + o0] - x
        m0 = src[t - o0] - x
        p1 = src[t + o1] - x
        m1 = src[t - o1] - x
        p2 = src[t + o2] - x
        m2 = src[t - o2] - x
        p3 = src[t + o3] - x
        m3 = src[t - o3] - x
        d0 = p0 - m0
        d1 = p1 - m1
        d2 = p2 - m2
        d3 = p3 - m3
        dst[e0 + tt] += (x0 * d0 + x1 * d1) + (x2 * d2 + x3 * d3)
        dst[e1 + tt] += (y0 * d0 + y1 * d1) + (y2 * d2 + y3 * d3)
        dst[e2 + tt] += (z0 * d0 + z1 * d1) + (z2 * d2 + z3 * d3)
        dst[dG + tt] += (l0 * (p0 + m0) + l1 * (p1 + m1)) + (l2 * (p2 + m2) + l3 * (p3 + m3))


@njit(inline="always", **OPTS)
def _combine_g(sc, dG, i0, L, stab, rho, use_u, use_v):
    """Row dG (holding L(u) if ``use_u``) := 2 c_i L(u) + rho_i (nu L(v)) (row _RV, if ``use_v``)."""
    for tt in range(L):
        t = i0 + tt
        g = (2.0 * stab[t]) * sc[dG + tt] if use_u else 0.0
        if use_v:
            g += rho[t] * sc[_RV + tt]
        sc[dG + tt] = g


@njit(inline="always", **OPTS)
def _constitutive_tile(sc, i0, L, A, mu, lam, stab):
    """Scratch rows 0-8 hold B; replace them by Qt = (I + H) S A^-1 - c H, H = B A^-1, with
    each lane's own Lamé constants and stabilization coefficient."""
    R = _R
    for tt in range(L):
        t = i0 + tt
        c = stab[t]
        b = (sc[R[0] + tt], sc[R[1] + tt], sc[R[2] + tt], sc[R[3] + tt], sc[R[4] + tt],
             sc[R[5] + tt], sc[R[6] + tt], sc[R[7] + tt], sc[R[8] + tt])
        h = mm(b, A)
        s = svk_pk2(green_lagrange(h), mu[t], lam[t])
        f = (h[0] + 1.0, h[1], h[2], h[3], h[4] + 1.0, h[5], h[6], h[7], h[8] + 1.0)
        q = mm(mm(f, s), A)
        sc[R[0] + tt] = q[0] - c * h[0]
        sc[R[1] + tt] = q[1] - c * h[1]
        sc[R[2] + tt] = q[2] - c * h[2]
        sc[R[3] + tt] = q[3] - c * h[3]
        sc[R[4] + tt] = q[4] - c * h[4]
        sc[R[5] + tt] = q[5] - c * h[5]
        sc[R[6] + tt] = q[6] - c * h[6]
        sc[R[7] + tt] = q[7] - c * h[7]
        sc[R[8] + tt] = q[8] - c * h[8]


@njit(inline="always", **OPTS)
def _store_h_run(sc, s0, i0, L, A, H):
    """H[i0 + tt] = B A^-1 from scratch rows 0-8 at lanes s0 + tt (before _constitutive_tile)."""
    R = _R
    for tt in range(L):
        e = s0 + tt
        b = (sc[R[0] + e], sc[R[1] + e], sc[R[2] + e], sc[R[3] + e], sc[R[4] + e],
             sc[R[5] + e], sc[R[6] + e], sc[R[7] + e], sc[R[8] + e])
        h = mm(b, A)
        i = i0 + tt
        H[i, 0, 0], H[i, 0, 1], H[i, 0, 2] = h[0], h[1], h[2]
        H[i, 1, 0], H[i, 1, 1], H[i, 1, 2] = h[3], h[4], h[5]
        H[i, 2, 0], H[i, 2, 1], H[i, 2, 2] = h[6], h[7], h[8]


@njit(inline="always", **OPTS)
def _update_run(sc, d0, ua, va, pa, ma, kdt, i0, L, dt, scale):
    """Symplectic Euler on one component of a run of particles i0..i0+L-1; f at sc[d0 + tt]:
    v += (dt / rho) mask (f + scale fext), u += dt v."""
    for tt in range(L):
        t = i0 + tt
        vf = va[t] + kdt[t] * (ma[t] * (sc[d0 + tt] + scale * pa[t]))
        va[t] = vf
        ua[t] = ua[t] + dt * vf


@njit(inline="always", **OPTS)
def _force_run(sc, d0, fa, pa, ma, i0, L, scale):
    for tt in range(L):
        t = i0 + tt
        fa[t] = ma[t] * (sc[d0 + tt] + scale * pa[t])


# ------------------------------------------------------------------- pass 1 (per item)
@njit(**OPTS)
def _pass1_tile(fg, it, sc, A, U, V, QT, G, mu, lam, rho, stab, wv, use_u, use_v, H, store_h):
    """Pass 1 on interior tile ``it`` (table path)."""
    i0 = fg.tile_i0[it]
    L = fg.tile_len[it]
    nh4 = fg.half_off.shape[0]
    for a in range(3):
        ua = U[a]
        dB = np.uint64(3 * a) * _TS
        dg = np.uint64(9 + a) * _TS
        for r in range(3):
            _zero(sc, dB + np.uint64(r) * _TS, L)
        _zero(sc, dg, L)
        for k in range(0, nh4, 4):
            if use_u:
                _gradlap4(ua, sc, dB, dg, i0, L, fg.half_off, fg.half_c, fg.half_wl, k)
            else:
                _grad4(ua, sc, dB, i0, L, fg.half_off, fg.half_c, k)
        if use_v:
            _zero(sc, _RV, L)
            _lap_acc(V[a], sc, _RV, i0, L, fg.lap_off, wv)
        if use_u or use_v:
            _combine_g(sc, dg, i0, L, stab, rho, use_u, use_v)
    if store_h:
        for q in range(fg.run_ptr[it], fg.run_ptr[it + 1]):
            _store_h_run(sc, fg.run_off[q], i0 + fg.run_off[q], fg.run_len[q], A, H)
    _constitutive_tile(sc, i0, L, A, mu, lam, stab)
    for q in range(fg.run_ptr[it], fg.run_ptr[it + 1]):
        s0 = fg.run_off[q]
        t0 = i0 + s0
        ln = fg.run_len[q]
        for r in range(9):
            _copy(sc, np.uint64(r) * _TS + s0, QT[r], t0, ln)
        for r in range(3):
            _copy(sc, np.uint64(9 + r) * _TS + s0, G[r], t0, ln)


@njit(inline="always", **OPTS)
def _pass1_csr_one(fg, ib, U, V, QT, G, mu, lam, rho, stab, visc, use_u, use_v, H, store_h):
    i = fg.bidx[ib]
    ci = stab[i]
    u0, u1, u2 = U[0, i], U[1, i], U[2, i]
    v0, v1, v2 = V[0, i], V[1, i], V[2, i]
    b0 = b1 = b2 = b3 = b4 = b5 = b6 = b7 = b8 = 0.0
    l0 = l1 = l2 = 0.0
    m0 = m1 = m2 = 0.0
    for k in range(np.uint64(fg.bptr[ib]), np.uint64(fg.bptr[ib + 1])):
        j = fg.bnbr[k]
        wk = fg.bw[k]
        r0, r1, r2 = fg.bwr0[k, 0], fg.bwr0[k, 1], fg.bwr0[k, 2]
        d0 = U[0, j] - u0
        d1 = U[1, j] - u1
        d2 = U[2, j] - u2
        b0 += d0 * r0
        b1 += d0 * r1
        b2 += d0 * r2
        b3 += d1 * r0
        b4 += d1 * r1
        b5 += d1 * r2
        b6 += d2 * r0
        b7 += d2 * r1
        b8 += d2 * r2
        if use_u:
            wc = wk * (ci + stab[j])
            l0 += wc * d0
            l1 += wc * d1
            l2 += wc * d2
        if use_v:
            m0 += wk * (V[0, j] - v0)
            m1 += wk * (V[1, j] - v1)
            m2 += wk * (V[2, j] - v2)
    A = (fg.bainv[ib, 0], fg.bainv[ib, 1], fg.bainv[ib, 2], fg.bainv[ib, 3], fg.bainv[ib, 4],
         fg.bainv[ib, 5], fg.bainv[ib, 6], fg.bainv[ib, 7], fg.bainv[ib, 8])
    h = mm((b0, b1, b2, b3, b4, b5, b6, b7, b8), A)
    s = svk_pk2(green_lagrange(h), mu[i], lam[i])
    f = (h[0] + 1.0, h[1], h[2], h[3], h[4] + 1.0, h[5], h[6], h[7], h[8] + 1.0)
    q = mm(mm(f, s), A)
    qt = (q[0] - ci * h[0], q[1] - ci * h[1], q[2] - ci * h[2],
          q[3] - ci * h[3], q[4] - ci * h[4], q[5] - ci * h[5],
          q[6] - ci * h[6], q[7] - ci * h[7], q[8] - ci * h[8])
    s0, s1, s2 = fg.bs[ib, 0], fg.bs[ib, 1], fg.bs[ib, 2]
    g0 = qt[0] * s0 + qt[1] * s1 + qt[2] * s2
    g1 = qt[3] * s0 + qt[4] * s1 + qt[5] * s2
    g2 = qt[6] * s0 + qt[7] * s1 + qt[8] * s2
    if use_u:
        g0 += l0
        g1 += l1
        g2 += l2
    if use_v:
        rv = rho[i] * visc
        g0 += rv * m0
        g1 += rv * m1
        g2 += rv * m2
    for r in range(9):
        QT[r, i] = qt[r]
    G[0, i], G[1, i], G[2, i] = g0, g1, g2
    if store_h:
        H[i, 0, 0], H[i, 0, 1], H[i, 0, 2] = h[0], h[1], h[2]
        H[i, 1, 0], H[i, 1, 1], H[i, 1, 2] = h[3], h[4], h[5]
        H[i, 2, 0], H[i, 2, 1], H[i, 2, 2] = h[6], h[7], h[8]


@njit(**OPTS)
def _pass1_csr(fg, ch, U, V, QT, G, mu, lam, rho, stab, visc, use_u, use_v, H, store_h):
    """Pass 1 on the CSR particles of chunk ``ch`` (general neighbour lists, i-terms hoisted)."""
    for ib in range(fg.cptr[ch], fg.cptr[ch + 1]):
        _pass1_csr_one(fg, ib, U, V, QT, G, mu, lam, rho, stab, visc, use_u, use_v, H, store_h)


@njit(parallel=True, **OPTS)
def pass1(fg, phys, wv, use_u, U, V, work, H, store_h):
    """Pass 1 on all particles, one parallel loop over the work items: Qt -> work.QT,
    G -> work.G, and H (n, 3, 3) if ``store_h``.  ``wv = phys.viscous_coef * fg.lap_w``;
    ``use_u``: some stabilization coefficient is non-zero."""
    visc = phys.viscous_coef
    use_v = visc != 0.0
    mu, lam, rho, stab = phys.mu, phys.lam, phys.rho, phys.stab_coef
    QT, G, scratch = work.QT, work.G, work.scratch
    A = (fg.ainv_t[0], fg.ainv_t[1], fg.ainv_t[2], fg.ainv_t[3], fg.ainv_t[4],
         fg.ainv_t[5], fg.ainv_t[6], fg.ainv_t[7], fg.ainv_t[8])
    for w in prange(fg.items.shape[0]):
        item = fg.items[w]
        if item >= 0:
            sc = scratch[numba.get_thread_id()]
            _pass1_tile(fg, item, sc, A, U, V, QT, G, mu, lam, rho, stab, wv, use_u, use_v, H, store_h)
        else:
            _pass1_csr(fg, -1 - item, U, V, QT, G, mu, lam, rho, stab, visc, use_u, use_v, H, store_h)


# ------------------------------------------------------------------- pass 2 (per item)
@njit(**OPTS)
def _pass2_tile(fg, it, sc, QT, G, U, V, P, M, F, kdt, dt, scale, update):
    """f = G + sum_o c_o (Qt[i+o] - Qt[i-o]) on tile ``it``; fused update (or f -> F) of its runs."""
    i0 = fg.tile_i0[it]
    L = fg.tile_len[it]
    for a in range(3):
        df = np.uint64(12 + a) * _TS
        _copy(G[a], i0, sc, df, L)
        for b in range(3):
            _diff_acc(QT[3 * a + b], sc, df, i0, L, fg.ax_off, fg.ax_c, fg.ax_ptr[b], fg.ax_ptr[b + 1])
        for q in range(fg.run_ptr[it], fg.run_ptr[it + 1]):
            s0 = fg.run_off[q]
            if update:
                _update_run(sc, df + s0, U[a], V[a], P[a], M[a], kdt, i0 + s0, fg.run_len[q], dt, scale)
            else:
                _force_run(sc, df + s0, F[a], P[a], M[a], i0 + s0, fg.run_len[q], scale)


@njit(inline="always", **OPTS)
def _pass2_csr_one(fg, ib, QT, G, U, V, P, M, F, kdt, dt, scale, update):
    i = fg.bidx[ib]
    # nine independent accumulators (one FMA per pair each: no add chain per component)
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = a8 = 0.0
    for k in range(np.uint64(fg.bptr[ib]), np.uint64(fg.bptr[ib + 1])):
        j = fg.bnbr[k]
        r0, r1, r2 = fg.bwr0[k, 0], fg.bwr0[k, 1], fg.bwr0[k, 2]
        a0 += QT[0, j] * r0
        a1 += QT[1, j] * r1
        a2 += QT[2, j] * r2
        a3 += QT[3, j] * r0
        a4 += QT[4, j] * r1
        a5 += QT[5, j] * r2
        a6 += QT[6, j] * r0
        a7 += QT[7, j] * r1
        a8 += QT[8, j] * r2
    fs = (G[0, i] + ((a0 + a1) + a2), G[1, i] + ((a3 + a4) + a5), G[2, i] + ((a6 + a7) + a8))
    for a in range(3):
        fm = M[a, i] * (fs[a] + scale * P[a, i])
        if update:
            vf = V[a, i] + kdt[i] * fm
            V[a, i] = vf
            U[a, i] = U[a, i] + dt * vf
        else:
            F[a, i] = fm


@njit(**OPTS)
def _pass2_csr(fg, ch, QT, G, U, V, P, M, F, kdt, dt, scale, update):
    """f = G + sum_j w Qt_j r0 on the CSR particles of chunk ``ch``; fused update (or f -> F)."""
    for ib in range(fg.cptr[ch], fg.cptr[ch + 1]):
        _pass2_csr_one(fg, ib, QT, G, U, V, P, M, F, kdt, dt, scale, update)


@njit(parallel=True, **OPTS)
def pass2(fg, work, U, V, kdt, dt, scale, update):
    """Pass 2 on all particles, one parallel loop over the work items: the force
    f = G + sum_j w Qt_j r0 and, fused (``update``), the symplectic Euler update of u, v in
    place with ``kdt = dt / rho`` (n,); else mask (f + scale fext) -> work.F.  Reads only Qt
    and G of other particles."""
    QT, G, P, M, F, scratch = work.QT, work.G, work.P, work.M, work.F, work.scratch
    for w in prange(fg.items.shape[0]):
        item = fg.items[w]
        if item >= 0:
            sc = scratch[numba.get_thread_id()]
            _pass2_tile(fg, item, sc, QT, G, U, V, P, M, F, kdt, dt, scale, update)
        else:
            _pass2_csr(fg, -1 - item, QT, G, U, V, P, M, F, kdt, dt, scale, update)


# ------------------------------------------------------------------------- state and force
@njit(**OPTS)
def any_nonzero(x):
    """True if some entry of the 1-d array ``x`` is non-zero."""
    for i in range(x.shape[0]):
        if x[i] != 0.0:
            return True
    return False


@njit(parallel=True, **OPTS)
def load_state(loads, u, v, work):
    """u, v (n, 3) -> work.U, work.V; f_ext -> work.P; mask -> work.M (structure of arrays)."""
    # unpacked before the parallel loop: Numba's parfors lose writes through a tuple's field
    U, V, P, M = work.U, work.V, work.P, work.M
    mask, fext = loads.mask, loads.fext
    for i in prange(u.shape[0]):
        for a in range(3):
            M[a, i] = mask[i, a]
            P[a, i] = fext[i, a]
            U[a, i] = u[i, a]
            V[a, i] = v[i, a]


@njit(parallel=True, **OPTS)
def store_state(work, u, v):
    """work.U, work.V -> u, v (n, 3)."""
    U, V = work.U, work.V
    for i in prange(u.shape[0]):
        for a in range(3):
            u[i, a] = U[a, i]
            v[i, a] = V[a, i]


@njit(**OPTS)
def force(fg, phys, loads, scale, u, v, H, work, out):
    """Force per unit volume on the free DOFs, as ``stress_pass + force_pass`` of
    :mod:`hmps.kernels.passes`: out = mask (f_int + stabilization + viscosity + scale f_ext);
    H = F - I of u."""
    load_state(loads, u, v, work)
    wv = phys.viscous_coef * fg.lap_w
    pass1(fg, phys, wv, any_nonzero(phys.stab_coef), work.U, work.V, work, H, True)
    pass2(fg, work, work.U, work.V, phys.rho[:0], 0.0, scale, False)
    for i in range(u.shape[0]):
        for a in range(3):
            out[i, a] = work.F[a, i]
