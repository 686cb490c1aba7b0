"""The allocation MIQP by bounds over its 256 on/off patterns, kept between ticks (compiled).

For one on/off pattern ``S`` (the thrusters that are on) the allocation problem of
:mod:`lander_control.miqp_allocation` is a convex box QP: ``x_i = 0`` off ``S``, ``m <= x_i <= 1``
on it, cost ``J(x; b)``. Its optimal value ``V_S(b)`` is a convex function of the scaled wrench
``b``: ``J`` is jointly convex in ``(x, b)`` and the box does not depend on ``b``. The MIQP's
optimum is ``min_S V_S(b)``.

Two bounds per pattern are kept between ticks:

- an upper bound: a point ``x_S`` of the box; ``J(x_S; b)`` is the cost of a feasible answer;
- a lower bound, a supporting plane: for *any* point ``x0`` (solved at ``b0``) and every ``x`` of
  the box, joint convexity gives ``J(x; b) >= J(x0; b0) + g'(x - x0) + (b0 - A x0)'(b - b0)``
  with ``g`` the gradient in ``x`` at ``(x0, b0)``; minimising the right side over the box gives
  ``V_S(b) >= alpha_S + G_S' b`` with ``G_S = b0 - A x0`` and
  ``alpha_S = J(x0; b0) - G_S' b0 + min_box g'(x - x0)``. The last term is computed exactly (it is
  separable), so the plane is valid whatever the accuracy of ``x0``; at a KKT point it is zero
  and the plane is the tangent of ``V_S`` at ``b0``.

When the pattern's columns ``A_S`` do not span all six wrench directions (five thrusters or fewer),
the part of ``b`` outside their range, ``P b`` with ``P`` the projector onto that complement, costs
exactly ``|P b|^2 / 2`` whatever the thrusts: ``V_S(b) = W_S(b - P b) + |P b|^2 / 2`` with ``W_S``
convex. The plane is then taken on ``W_S`` only and that quadratic kept, which is tighter by
``|P (b - b0)|^2 / 2``: ``V_S(b) >= alpha_S + G_S' b + |N_S' b|^2 / 2`` (``N_S``: orthonormal
basis of the complement, ``G_S = b0 - A x0 - P b0``). Most patterns that a fast-changing wrench
leaves below the incumbent are of this kind.

A tick first solves the previous tick's optimal pattern, whose cost is the incumbent, then solves,
in increasing order of their lower bound, only the patterns whose bound lies below the incumbent
(each solve refreshes both bounds of its pattern and may lower the incumbent). It stops when every
pattern left has a lower bound at or above the incumbent: the answer is then a global optimum over
all 256 patterns, within ``prune_tol`` of the cost. Each pattern QP is solved by a primal active-set
method from that pattern's last working set (usually the first equality-constrained step is already
optimal). If a pattern QP does not finish within the iteration limit the tick returns that status
and the caller solves it another way (DAQP's branch and bound).

The functions here are plain loops compiled by numba (``cache=True``: compiled once per machine,
then loaded); per call they allocate only a few scratch vectors of eight. Arrays, in the scaled
units of the allocator:

- ``cons``: the constants, flat: ``a`` (6 x 8, the scaled allocation matrix), ``h`` (8 x 8,
  ``a'a + eps I``), ``b_of_w`` (6, the wrench to ``b``), then ``c, eps, m, kappa, prune_tol,
  rho_2 (N), min_on (N)``;
- ``perp`` (256, 6, 6): per pattern the first ``n_perp`` columns are ``N_S`` (none when ``A_S``
  has rank six);
- ``bounds`` (23, 256): a column per pattern, rows ``G (6) | p = A x_S (6) | alpha | gamma |
  x_S (8)`` with ``gamma = J(x_S; 0)`` so that ``J(x_S; b) = gamma - p'b + |b|^2 / 2``, then the
  current tick's lower bound;
- ``state`` (256, 8) int8: per pattern and thruster 0 free, 1 at ``m``, 2 at 1 (the working set);
- ``ints`` int64: ``n_perp`` (256), candidates (256), then four outputs: best pattern (read first:
  the previous tick's is solved first), pattern QPs solved, active-set iterations, exit flag
  (1 optimal, -4 iteration limit, -7 singular);
- ``out`` (9,): thrusts (N) and their residual (N).

(Few arguments because each one costs the call about 0.1 us.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_THRUSTERS = 8
N_PATTERNS = 1 << N_THRUSTERS
#: Row layout of ``bounds`` (one column per pattern); the last two rows are the tick's own.
COL_G, COL_P, COL_ALPHA, COL_GAMMA, COL_X = 0, 6, 12, 13, 14
ROW_LOWER = COL_X + N_THRUSTERS
BOUNDS_ROWS = ROW_LOWER + 1
#: Layout of ``cons`` (constants) and ``ints`` (see the module docstring).
N_CONSTS = 7
OFF_A, OFF_H = 0, 6 * N_THRUSTERS
OFF_B_OF_W = OFF_H + N_THRUSTERS * N_THRUSTERS
OFF_CONSTS = OFF_B_OF_W + 6
CONS_SIZE = OFF_CONSTS + N_CONSTS
OFF_N_PERP, OFF_CAND, OFF_INFO = 0, N_PATTERNS, 2 * N_PATTERNS
INTS_SIZE = OFF_INFO + 4
FREE, AT_MIN, AT_MAX = 0, 1, 2
EXIT_OPTIMAL, EXIT_ITERATION_LIMIT, EXIT_SINGULAR = 1, -4, -7
#: A multiplier below minus this releases its bound (units of the scaled gradient, order one).
_DUAL_TOL = 1e-14


@njit(cache=True)
def _store(s, x, b, atb, a, h, consts, bounds, state, perp, n_perp):
    """Pattern ``s``'s point (x clipped into its box) and its supporting plane there, at ``b``."""
    c, eps, m, kappa = consts[0], consts[1], consts[2], consts[3]
    xs = bounds[COL_X : COL_X + N_THRUSTERS, s]
    # the feasible point: x clipped into the box (it leaves it by rounding only)
    fuel_tie = 0.0
    for i in range(N_THRUSTERS):
        if (s >> i) & 1:
            v = x[i]
            if state[s, i] == AT_MIN or v < m:
                v = m
            elif state[s, i] == AT_MAX or v > 1.0:
                v = 1.0
            xs[i] = v
            d = v - m
            fuel_tie += c * v + 0.5 * eps * (d * d + kappa * m * m)
        else:
            xs[i] = 0.0
    # min over the box of g'(y - xs), computed exactly: the plane then holds whatever xs is
    lin = c - eps * m
    slack = 0.0
    for i in range(N_THRUSTERS):
        if (s >> i) & 1:
            g = lin - atb[i]
            for j in range(N_THRUSTERS):
                g += h[i, j] * xs[j]
            lo = g * (m - xs[i])
            hi = g * (1.0 - xs[i])
            slack += lo if lo < hi else hi
    ax = np.empty(6)
    pp = 0.0
    rr = 0.0
    for r in range(6):
        v = 0.0
        for i in range(N_THRUSTERS):
            v += a[r, i] * xs[i]
        ax[r] = v
        bounds[COL_P + r, s] = v
        pp += v * v
        rr += (v - b[r]) * (v - b[r])
    bounds[COL_GAMMA, s] = 0.5 * pp + fuel_tie
    plane_c = 0.5 * rr + fuel_tie + slack  # J(xs; b) + slack
    # P b, the part of b outside the range of the pattern's columns
    pb = np.zeros(6)
    for k in range(n_perp[s]):
        nb = 0.0
        for r in range(6):
            nb += perp[s, r, k] * b[r]
        plane_c -= 0.5 * nb * nb
        for r in range(6):
            pb[r] += perp[s, r, k] * nb
    for r in range(6):
        gr = b[r] - ax[r] - pb[r]
        bounds[COL_G + r, s] = gr
        plane_c -= gr * b[r]
    bounds[COL_ALPHA, s] = plane_c


@njit(cache=True)
def _pattern_qp(pattern, x, st, atb, h, consts, iter_limit, free_idx, chol, rhs):
    """Box QP of one pattern by a primal active-set method; x, st: feasible start, updated.

    Returns (exit flag, iterations). ``x`` stays feasible throughout (steps stop at the first
    bound they meet); ``st`` is the working set (bounds held).
    """
    c, eps, m = consts[0], consts[1], consts[2]
    lin = c - eps * m
    iters = 0
    while iters < iter_limit:
        iters += 1
        # equality-constrained step: minimise over the free thrusters, the others held
        nf = 0
        for i in range(N_THRUSTERS):
            if (pattern >> i) & 1 and st[i] == FREE:
                free_idx[nf] = i
                nf += 1
        if nf > 0:
            for p in range(nf):
                i = free_idx[p]
                r = -(lin - atb[i])
                for j in range(N_THRUSTERS):
                    if not ((pattern >> j) & 1 and st[j] == FREE):
                        r -= h[i, j] * x[j]
                rhs[p] = r
                for q in range(p + 1):
                    chol[p, q] = h[i, free_idx[q]]
            # Cholesky in place (lower), then two triangular solves
            for p in range(nf):
                for q in range(p + 1):
                    s = chol[p, q]
                    for k in range(q):
                        s -= chol[p, k] * chol[q, k]
                    if p == q:
                        chol[p, p] = np.sqrt(s)
                    else:
                        chol[p, q] = s / chol[q, q]
            for p in range(nf):
                s = rhs[p]
                for k in range(p):
                    s -= chol[p, k] * rhs[k]
                rhs[p] = s / chol[p, p]
            for p in range(nf - 1, -1, -1):
                s = rhs[p]
                for k in range(p + 1, nf):
                    s -= chol[k, p] * rhs[k]
                rhs[p] = s / chol[p, p]
            if rhs[0] != rhs[0]:
                return EXIT_SINGULAR, iters  # NaN: the factorisation failed
            # step towards the EQP point, stopping at the first bound met
            step = 1.0
            block = -1
            block_at = FREE
            for p in range(nf):
                i = free_idx[p]
                d = rhs[p] - x[i]
                if d < 0.0:
                    t = (m - x[i]) / d
                    at = AT_MIN
                elif d > 0.0:
                    t = (1.0 - x[i]) / d
                    at = AT_MAX
                else:
                    continue
                if t < step:
                    step = t
                    block = i
                    block_at = at
            if step < 0.0:
                step = 0.0
            for p in range(nf):
                i = free_idx[p]
                x[i] += step * (rhs[p] - x[i])
            if block >= 0:
                st[block] = block_at
                x[block] = m if block_at == AT_MIN else 1.0
                continue  # another EQP with the larger working set
        # at the EQP point: bounds whose multiplier has the wrong sign are released
        worst = -_DUAL_TOL
        release = -1
        for i in range(N_THRUSTERS):
            if (pattern >> i) & 1 and st[i] != FREE:
                g = lin - atb[i]
                for j in range(N_THRUSTERS):
                    g += h[i, j] * x[j]
                lam = g if st[i] == AT_MIN else -g
                if lam < worst:
                    worst = lam
                    release = i
        if release < 0:
            return EXIT_OPTIMAL, iters
        st[release] = FREE
    return EXIT_ITERATION_LIMIT, iters


@njit(cache=True)
def solve_tick(wrench, cons, perp, bounds, state, ints, out, iter_limit):
    """The global optimum over all patterns for the (6,) ``wrench``; see the module docstring.

    ``b = b_of_w * wrench`` is the scaled wrench. Returns the exit flag (also ``info[3]``); on
    success ``out`` holds the eight thrusts in newtons (each 0 or within ``[min_on, max]``
    exactly) and, last, their residual (eq. 31) in newtons.
    """
    a = cons[OFF_A : OFF_A + 6 * N_THRUSTERS].reshape((6, N_THRUSTERS))
    h = cons[OFF_H : OFF_H + N_THRUSTERS * N_THRUSTERS].reshape((N_THRUSTERS, N_THRUSTERS))
    b_of_w = cons[OFF_B_OF_W : OFF_B_OF_W + 6]
    consts = cons[OFF_CONSTS : OFF_CONSTS + N_CONSTS]
    n_perp = ints[OFF_N_PERP : OFF_N_PERP + N_PATTERNS]
    cand = ints[OFF_CAND : OFF_CAND + N_PATTERNS]
    info = ints[OFF_INFO : OFF_INFO + 4]
    tol, rho, min_on = consts[4], consts[5], consts[6]
    b = np.empty(6)
    for r in range(6):
        b[r] = b_of_w[r] * wrench[r]
    atb = np.empty(N_THRUSTERS)
    for i in range(N_THRUSTERS):
        s = 0.0
        for r in range(6):
            s += a[r, i] * b[r]
        atb[i] = s
    half_bb = 0.0
    for r in range(6):
        half_bb += 0.5 * b[r] * b[r]
    free_idx = np.empty(N_THRUSTERS, dtype=np.int64)
    chol = np.empty((N_THRUSTERS, N_THRUSTERS))
    rhs = np.empty(N_THRUSTERS)
    x = np.empty(N_THRUSTERS)
    st = np.empty(N_THRUSTERS, dtype=np.int8)
    # the previous tick's optimal pattern first, solved exactly: it is the incumbent
    best = info[0]
    for i in range(N_THRUSTERS):
        x[i] = bounds[COL_X + i, best]
        st[i] = state[best, i]
    flag, iters = _pattern_qp(best, x, st, atb, h, consts, iter_limit, free_idx, chol, rhs)
    solves = 1
    if flag != EXIT_OPTIMAL:
        info[1] = solves
        info[2] = iters
        info[3] = flag
        return flag
    for i in range(N_THRUSTERS):
        state[best, i] = st[i]
    _store(best, x, b, atb, a, h, consts, bounds, state, perp, n_perp)
    incumbent = bounds[COL_GAMMA, best] + half_bb  # J of the stored point at b
    for r in range(6):
        incumbent -= bounds[COL_P + r, best] * b[r]
    # every pattern's plane, row by row (contiguous over the patterns)
    for s in range(N_PATTERNS):
        bounds[ROW_LOWER, s] = bounds[COL_ALPHA, s]
    for r in range(6):
        br = b[r]
        for s in range(N_PATTERNS):
            bounds[ROW_LOWER, s] += bounds[COL_G + r, s] * br
    bounds[ROW_LOWER, best] = np.inf  # solved
    c, eps, m, kappa = consts[0], consts[1], consts[2], consts[3]
    per_on = c * m + 0.5 * eps * kappa * m * m  # least fuel and tie-break of a thruster that is on
    n = 0
    for s in range(N_PATTERNS):
        if bounds[ROW_LOWER, s] >= incumbent - tol:
            continue
        # the exact quadratic outside the pattern's range, only where the plane is not enough
        perp_q = 0.0
        for k in range(n_perp[s]):
            nb = 0.0
            for r in range(6):
                nb += perp[s, r, k] * b[r]
            perp_q += 0.5 * nb * nb
        bounds[ROW_LOWER, s] += perp_q
        if bounds[ROW_LOWER, s] < incumbent - tol:
            # the halfspace bound along the pattern's last residual u (in its range): for every
            # x of the box |A x - b| >= u'b - max_box u'A x, and the maximum is separable
            gn = 0.0
            for r in range(6):
                gn += bounds[COL_G + r, s] * bounds[COL_G + r, s]
            if gn > 1e-18:
                gn = 1.0 / np.sqrt(gn)
                short = 0.0
                for r in range(6):
                    short += bounds[COL_G + r, s] * gn * b[r]
                n_on = 0
                for i in range(N_THRUSTERS):
                    if (s >> i) & 1:
                        d = 0.0
                        for r in range(6):
                            d += bounds[COL_G + r, s] * a[r, i]
                        d *= gn
                        short -= d if d > m * d else m * d
                        n_on += 1
                if short > 0.0:
                    hb = perp_q + 0.5 * short * short + n_on * per_on
                    if hb > bounds[ROW_LOWER, s]:
                        bounds[ROW_LOWER, s] = hb
        if bounds[ROW_LOWER, s] < incumbent - tol:
            cand[n] = s
            n += 1
    remaining = n
    while remaining > 0:
        # the candidate with the lowest lower bound next
        k_min = 0
        for k in range(1, remaining):
            if bounds[ROW_LOWER, cand[k]] < bounds[ROW_LOWER, cand[k_min]]:
                k_min = k
        s = cand[k_min]
        remaining -= 1
        cand[k_min] = cand[remaining]
        if bounds[ROW_LOWER, s] >= incumbent - tol:
            break  # every other candidate's bound is at least as high
        for i in range(N_THRUSTERS):
            x[i] = bounds[COL_X + i, s]
            st[i] = state[s, i]
        f, it = _pattern_qp(s, x, st, atb, h, consts, iter_limit, free_idx, chol, rhs)
        solves += 1
        iters += it
        if f != EXIT_OPTIMAL:
            flag = f
            break  # reported below: the caller solves this tick another way
        for i in range(N_THRUSTERS):
            state[s, i] = st[i]
        _store(s, x, b, atb, a, h, consts, bounds, state, perp, n_perp)
        value = bounds[COL_GAMMA, s] + half_bb  # J of the stored (clipped) point at b
        for r in range(6):
            value -= bounds[COL_P + r, s] * b[r]
        if value < incumbent:
            incumbent = value
            best = s
    for i in range(N_THRUSTERS):
        if (best >> i) & 1:
            t = bounds[COL_X + i, best] * rho
            out[i] = min_on if t < min_on else (rho if t > rho else t)
        else:
            out[i] = 0.0
    q = 0.0
    for r in range(6):
        s_r = -rho * b[r]
        for i in range(N_THRUSTERS):
            s_r += a[r, i] * out[i]
        q += s_r * s_r
    out[N_THRUSTERS] = np.sqrt(q)
    info[0] = best
    info[1] = solves
    info[2] = iters
    info[3] = flag
    return flag


def complements(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``perp`` and ``n_perp``: per pattern an orthonormal basis of the complement of its range.

    A singular value counts as zero below 1e-12 of the largest (structural zeros are at rounding
    level): a direction kept by mistake would make the bound wrong, one dropped only looser.
    """
    perp = np.zeros((N_PATTERNS, 6, 6))
    n_perp = np.zeros(N_PATTERNS, dtype=np.int64)
    scale = np.linalg.norm(a, 2)
    for s in range(1, N_PATTERNS):
        cols = a[:, [(s >> i) & 1 == 1 for i in range(N_THRUSTERS)]]
        u, sv, _ = np.linalg.svd(cols, full_matrices=True)
        rank = int(np.sum(sv > 1e-12 * scale))
        n_perp[s] = 6 - rank
        perp[s, :, : 6 - rank] = u[:, rank:]
    perp[0] = np.eye(6)  # all off: every direction is outside
    n_perp[0] = 6
    return perp, n_perp


def initial_bounds(m: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds that know nothing: planes at minus infinity, every thruster of a pattern at ``m``."""
    bounds = np.zeros((BOUNDS_ROWS, N_PATTERNS))
    state = np.zeros((N_PATTERNS, N_THRUSTERS), dtype=np.int8)
    bounds[COL_ALPHA] = -np.inf
    bounds[COL_GAMMA] = np.inf
    for s in range(N_PATTERNS):
        on = [(s >> i) & 1 == 1 for i in range(N_THRUSTERS)]
        bounds[COL_X : COL_X + N_THRUSTERS, s] = np.where(on, m, 0.0)
        state[s] = np.where(on, AT_MIN, FREE)
    return bounds, state
