"""A compiled SQP for small bound- and inequality-constrained problems (the local solve).

Problem (maximise f; internally F = -f is minimised):

    min F(x)   subject to   lower <= x <= upper,   c(x) >= 0   (m constraints),   x in R^nx

with nx = 2n <= 14 here (release states of an n-joint arm). Each iteration

1. solves the quadratic programme (QP) of the step d

       min  g.d + 1/2 d.B.d   s.t.   lower - x <= d <= upper - x,   c + J d >= 0

   with the dense dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983).
   It starts from the unconstrained minimiser -B^-1 g and adds the most violated constraint at a
   time, dropping constraints whose multiplier would turn negative, so it needs no feasible start
   point and ends with the multipliers. For problems this small the projected quantities
   z = H n+ and r = N* n+ come from B^-1 and the active rows N through the Cholesky factor of
   N' B^-1 N (q x q, q <= nx), which grows by one row per added constraint and is refactored when
   one is dropped: a few hundred flops per step, far less than SLSQP's Python-level overhead.
   Where a constraint is violated at x (an Eq. 13 start below the landing plane, say) and its
   linearisation may be inconsistent, the QP gets one more variable delta in [0, 1] as in Kraft's
   SLSQP: violated rows become c (1 - delta) + J d >= 0 and rho delta^2 / 2 is added, so d = 0,
   delta = 1 is always feasible and delta -> 0 when the linearisation can be met.
2. steps along d with SLSQP's line search on the L1 merit F + sum mu_j max(0, -c_j), the
   weights mu_j updated as Powell's max(|lambda_j|, (mu_j + |lambda_j|) / 2): accept when the
   merit falls by a tenth of the predicted decrease, else cut the step by the minimiser of the
   quadratic model (by at least 0.1), at most ten times, then take the last point anyway (which
   lets the iterates cross the jump of Eq. 12 at the grazing edge, as SLSQP's do). Iterates are
   clipped into the bounds (the step already respects them; the clip only removes rounding).
3. updates B by Powell's damped BFGS formula with the gradient of the Lagrangian
   F - lambda.c, which keeps B positive definite (the QP needs it) even where the curvature
   along the step is negative; B starts as the identity, as in SLSQP. B restarts from the
   identity (at most MAX_RESETS times) where SLSQP would stop: when the QP fails (B
   ill-conditioned) or returns an ascent direction of the merit. With ``jump_restart`` it also
   restarts after a step taken without sufficient decrease (see docs/solvers.md for why the
   study's procedures run without it).

It stops when the QP step is negligible (|d| <= xtol, or the predicted change |g.d| <= ftol) or a
step changes F by less than ftol or moves x by less than xtol, in each case with every constraint
met within ctol.

The problem enters through one evaluation kernel, :func:`evaluate_vacuum` ``(x, params) -> (f, g,
c, J)`` (objective to maximise, its gradient (nx,), constraints (m,), their Jacobian (m, nx)), for
the vacuum throw problems: the Eq. 11/12 objective, the KTOP constraints q -+ dq(qdot) within the
bounds of spec section 4, the Eq. 13 reach constraint. ``params`` is built by
:meth:`ThrowProblem.compiled_terms`, which returns None for problems the kernel does not cover (the
local solve then falls back to SLSQP). The loop calls the kernel by name rather than taking it as an
argument: numba cannot cache a function that receives another compiled function together with
tuple arguments, and without the cache every process would compile the loop again (~15 s). Another
objective (a flight model with drag) plugs in as a branch of the kernel chosen by a flag in
``params`` (flags[0] is already the objective code), with the same (f, g, c, J) contract.

Status codes: 0 converged, 1 iteration limit, 2 no descent direction, 3 QP infeasible or singular.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simthrow.optimize._kernels import (
    plain_frames,
    release_position_velocity_into,
    release_state_loops,
    vacuum_objective_of_state,
    vacuum_objective_value,
)

CONVERGED, MAXITER, LINESEARCH, QP_FAILED = 0, 1, 2, 3
MAX_RESETS = 10
"""Restarts of the quasi-Newton matrix from the identity after a failed QP or an ascent direction."""
STATUS_TEXT = {CONVERGED: "converged", MAXITER: "iteration limit", LINESEARCH: "no descent direction",
               QP_FAILED: "QP infeasible or singular"}


# --- the KTOP displacement (a numba twin of simthrow.model.limits.displacement_and_derivative) ---------
@njit(cache=True)
def displacement_one(qdot, a, j, has_jerk):
    """(dq, d dq / d qdot) [rad, s] of one joint: qdot^2/(2a) (Eq. 14), or with a jerk limit the
    time-optimal jerk-limited profile from rest (spec section 4)."""
    if not has_jerk:
        return qdot * qdot / (2.0 * a), qdot / a
    s = abs(qdot)
    sign = 1.0 if qdot > 0 else (-1.0 if qdot < 0 else 0.0)
    if s >= a * a / j:
        return s * s / (2.0 * a) + s * a / (2.0 * j), sign * (s / a + a / (2.0 * j))
    root = math.sqrt(s / j)
    return s * root, sign * 1.5 * root


@njit(cache=True)
def evaluate_vacuum(x, params):
    """Objective, gradient, constraints and Jacobian of one vacuum throw problem at x (2n,).

    params = (pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q_min, q_max, accel, jerk,
    flags (objective code, ktop, has_jerk, reach) as int64 (4,), g [m/s^2]).
    Constraints: KTOP: q - dq - q_min (n), q_max - q - dq (n); then Eq. 13 when asked.
    """
    pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q_min, q_max, accel, jerk, flags, g = params
    code, ktop, has_jerk, reach = flags[0], flags[1], flags[2], flags[3]
    nx = x.shape[0]
    n = nx // 2
    p, v, Jx, dv = release_state_loops(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x)
    f, grad = vacuum_objective_of_state(p, v, Jx, dv, code, g)
    m = (2 * n if ktop else 0) + (1 if reach else 0)
    c = np.zeros(m)
    J = np.zeros((m, nx))
    if ktop:
        for k in range(n):
            dq, ddq = displacement_one(x[n + k], accel[k], jerk[k], has_jerk != 0)
            c[k] = x[k] - dq - q_min[k]
            J[k, k] = 1.0
            J[k, n + k] = -ddq
            c[n + k] = q_max[k] - x[k] - dq
            J[n + k, k] = -1.0
            J[n + k, n + k] = -ddq
    if reach:  # Eq. 13: vz^2 + 2 g z0 >= 0, as _kernels.reach_and_gradient
        c[m - 1] = v[2] * v[2] + 2.0 * g * p[2]
        for k in range(n):
            J[m - 1, k] = 2.0 * g * Jx[2, k] + 2.0 * v[2] * dv[2, k]
            J[m - 1, n + k] = 2.0 * v[2] * Jx[2, k]
    return f, grad, c, J


# --- the QP ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _cholesky(A, q):
    """Lower Cholesky factor of the leading q x q block of A; ok False if not positive definite."""
    L = np.zeros((q, q))
    for i in range(q):
        for k in range(i + 1):
            s = A[i, k]
            for p in range(k):
                s -= L[i, p] * L[k, p]
            if i == k:
                if s <= 0.0:
                    return L, False
                L[i, i] = math.sqrt(s)
            else:
                L[i, k] = s / L[k, k]
    return L, True


@njit(cache=True)
def _chol_solve(L, b):
    y = np.empty(b.shape[0])
    _chol_solve_into(L, b, b.shape[0], y)
    return y


@njit(cache=True, inline="always")
def _chol_solve_into(L, b, q, y):
    """y[:q] = (L L')^-1 b[:q] for the lower factor in L's leading q x q block, without allocation
    (the QP's inner loop solves with it; inlined there, as a call measured slower)."""
    for i in range(q):
        s = b[i]
        for p in range(i):
            s -= L[i, p] * y[p]
        y[i] = s / L[i, i]
    for i in range(q - 1, -1, -1):
        s = y[i]
        for p in range(i + 1, q):
            s -= L[p, i] * y[p]
        y[i] = s / L[i, i]


@njit(cache=True)
def _dot(a, b):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _mv(A, x):
    """A @ x without BLAS (sizes here are tiny, and BLAS pointers would stop numba's caching)."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for k in range(A.shape[1]):
            s += A[i, k] * x[k]
        out[i] = s
    return out


@njit(cache=True)
def _spd_inverse(B):
    """Inverse of a symmetric positive definite matrix by Cholesky; ok False if not positive definite."""
    nx = B.shape[0]
    L, ok = _cholesky(B, nx)
    inv = np.zeros((nx, nx))
    if not ok:
        return inv, False
    e = np.zeros(nx)
    for i in range(nx):
        e[:] = 0.0
        e[i] = 1.0
        inv[:, i] = _chol_solve(L, e)
    return inv, True


@njit(cache=True)
def _factor_active(C, CG, active, q, L):
    """Cholesky factor (into L's leading q x q block) of M = N' G^-1 N over the active rows; ok flag."""
    for i in range(q):
        for k in range(i + 1):
            s = _dot(C[active[i]], CG[active[k]])
            for t in range(k):
                s -= L[i, t] * L[k, t]
            if i == k:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, k] = s / L[k, k]
    return True


@njit(cache=True)
def qp_dual(Ginv, a, C, b, rownorm):
    """Goldfarb-Idnani: min a.x + 1/2 x.G.x s.t. C x >= b, given G^-1 (nv, nv), C (mc, nv).

    Returns (x, multipliers (mc,), code): code 0 solved, 1 singular active set, 2 infeasible,
    3 iteration limit. rownorm: |C_j| (the constraint to add is the most violated after scaling).
    The Cholesky factor L of M = N' G^-1 N (N the active rows) grows by one row per added
    constraint and is refactored when one is dropped; rows C_j G^-1 are computed when first needed.
    """
    nv = a.shape[0]
    mc = b.shape[0]
    x = -_mv(Ginv, a)
    lam = np.zeros(mc)
    CG = np.empty((mc, nv))
    have = np.zeros(mc, dtype=np.bool_)
    isact = np.zeros(mc, dtype=np.bool_)
    active = np.zeros(nv, dtype=np.int64)
    u = np.zeros(nv + 1)
    L = np.zeros((nv + 1, nv + 1))
    rhs = np.empty(nv + 1)
    r = np.empty(nv + 1)
    z = np.empty(nv)
    q = 0
    tol = 1e-12
    for _outer in range(10 * (mc + nv) + 10):
        p = -1
        worst = -tol
        for jj in range(mc):
            if isact[jj]:
                continue
            s = (_dot(C[jj], x) - b[jj]) / rownorm[jj]
            if s < worst:
                worst = s
                p = jj
        if p < 0:
            for k in range(q):
                lam[active[k]] = u[k]
            return x, lam, 0
        if not have[p]:
            CG[p] = _mv(Ginv, C[p])
            have[p] = True
        npl = C[p]
        Gn = CG[p]
        nGn = _dot(npl, Gn)
        u[q] = 0.0
        for _inner in range(nv + mc + 10):
            # r = M^-1 N' G^-1 n+ and z = G^-1 n+ - G^-1 N r (the primal step direction)
            for k in range(q):
                rhs[k] = _dot(C[active[k]], Gn)
            _chol_solve_into(L, rhs, q, r)
            for i in range(nv):
                z[i] = Gn[i]
            for k in range(q):
                rk = r[k]
                row = CG[active[k]]
                for i in range(nv):
                    z[i] -= rk * row[i]
            t1 = np.inf
            l = -1  # noqa: E741  (l: the blocking constraint, as in Goldfarb and Idnani)
            for k in range(q):
                if r[k] > 0.0:
                    t = u[k] / r[k]
                    if t < t1:
                        t1 = t
                        l = k  # noqa: E741
            zn = _dot(z, npl)
            if q >= nv or zn <= 1e-13 * nGn:
                t2 = np.inf
            else:
                t2 = -(_dot(npl, x) - b[p]) / zn
            t = min(t1, t2)
            if t == np.inf:
                return x, lam, 2  # infeasible
            for k in range(q):
                u[k] -= t * r[k]
            u[q] += t
            if t2 < np.inf:
                for i in range(nv):
                    x[i] += t * z[i]
                if t == t2:  # full step: p joins the active set, L grows by one row
                    for i in range(q):
                        s = rhs[i]
                        for k in range(i):
                            s -= L[q, k] * L[i, k]
                        L[q, i] = s / L[i, i]
                    s = nGn
                    for k in range(q):
                        s -= L[q, k] * L[q, k]
                    if s <= 1e-14 * nGn:
                        return x, lam, 1
                    L[q, q] = math.sqrt(s)
                    active[q] = p
                    isact[p] = True
                    q += 1
                    break
            # a multiplier reached zero: drop constraint l, refactor, and try p again
            isact[active[l]] = False
            for k in range(l, q - 1):
                active[k] = active[k + 1]
                u[k] = u[k + 1]
            u[q - 1] = u[q]
            q -= 1
            if not _factor_active(C, CG, active, q, L):
                return x, lam, 1
        else:
            return x, lam, 3
    return x, lam, 3


# --- the SQP loop ---------------------------------------------------------------------------------------
@njit(cache=True)
def _violation(c):
    v = 0.0
    for j in range(c.shape[0]):
        if -c[j] > v:
            v = -c[j]
    return v


@njit(cache=True)
def solve_vacuum(params, x0, lower, upper, maxiter, ftol, xtol, ctol, jump_restart=False):
    """The SQP loop (see the module docstring) on the problem :func:`evaluate_vacuum` computes.

    jump_restart: also restart B from the identity after a step taken without sufficient decrease
    (fewer iterations from guesses near the grazing edge of Eq. 12; SLSQP does not, and without it
    the iterates follow SLSQP's more closely).

    Returns (x, f, iterations, status, evaluations).
    """
    nx = x0.shape[0]
    x = np.minimum(np.maximum(x0, lower), upper)
    f, g, c, J = evaluate_vacuum(x, params)
    m = c.shape[0]
    F = -f
    gF = -g
    B = np.eye(nx)
    mu = np.zeros(m)
    lam = np.zeros(m)
    rho = 1e4
    fresh = True  # B is the identity
    resets = 0
    status = MAXITER
    nev = 1
    it = 0
    for it in range(1, maxiter + 1):  # noqa: B007  (it is returned: the iteration count)
        # QP data: variables d (nx) [and delta], rows: lower bounds, upper bounds, constraints [, delta]
        elastic = _violation(c) > 0.0
        nv = nx + 1 if elastic else nx
        mc = 2 * nx + m + (2 if elastic else 0)
        Cq = np.zeros((mc, nv))
        bq = np.empty(mc)
        for i in range(nx):
            Cq[i, i] = 1.0
            bq[i] = lower[i] - x[i]
            Cq[nx + i, i] = -1.0
            bq[nx + i] = x[i] - upper[i]
        for j in range(m):
            Cq[2 * nx + j, :nx] = J[j]
            bq[2 * nx + j] = -c[j]
            if elastic and c[j] < 0.0:
                Cq[2 * nx + j, nx] = -c[j]
        if elastic:
            Cq[2 * nx + m, nx] = 1.0
            bq[2 * nx + m] = 0.0
            Cq[2 * nx + m + 1, nx] = -1.0
            bq[2 * nx + m + 1] = -1.0
        rown = np.empty(mc)
        for jj in range(mc):
            s = 0.0
            for i in range(nv):
                s += Cq[jj, i] * Cq[jj, i]
            rown[jj] = math.sqrt(s) if s > 0.0 else 1.0
        Binv, okb = _spd_inverse(B)
        if not okb:  # lost positive definiteness to rounding: restart the quasi-Newton model
            B = np.eye(nx)
            Binv = np.eye(nx)
        Ginv = np.zeros((nv, nv))
        Ginv[:nx, :nx] = Binv
        aq = np.zeros(nv)
        aq[:nx] = gF
        if elastic:
            Ginv[nx, nx] = 1.0 / rho
        d_full, lq, qpcode = qp_dual(Ginv, aq, Cq, bq, rown)
        if qpcode != 0:
            if not fresh and resets < MAX_RESETS:  # an ill-conditioned B: restart from the identity
                B = np.eye(nx)
                fresh = True
                resets += 1
                continue
            status = QP_FAILED
            break
        d = d_full[:nx]
        lam_new = lq[2 * nx: 2 * nx + m]
        viol = _violation(c)
        dnorm = 0.0
        for i in range(nx):
            if abs(d[i]) > dnorm:
                dnorm = abs(d[i])
        gd = _dot(gF, d)
        if viol <= ctol and (dnorm <= xtol or abs(gd) <= ftol):
            lam = lam_new
            status = CONVERGED
            break
        # merit weights and directional derivative of the L1 merit
        pen0 = 0.0
        for j in range(m):
            al = abs(lam_new[j])
            mu[j] = max(al, 0.5 * (mu[j] + al))
            if c[j] < 0.0:
                pen0 += mu[j] * (-c[j])
        phi0 = F + pen0
        dphi = gd - pen0
        if dphi >= 0.0:  # not a descent direction of the merit (SLSQP's exit mode 8)
            if not fresh and resets < MAX_RESETS:
                B = np.eye(nx)
                fresh = True
                resets += 1
                continue
            lam = lam_new
            status = LINESEARCH
            break
        # SLSQP's line search: Armijo with 1/10 of the predicted decrease, backtracking by the
        # quadratic model's minimiser (at least 0.1 of the step); after 10 cuts the last trial
        # point is taken as it is. Taking it lets the iterates leave the grazing edge of Eq. 12
        # (where the slope grows without bound towards a jump), as SLSQP's do.
        alpha = 1.0
        xn = x.copy()
        fn, gn, cn, Jn = f, g, c, J
        for line in range(11):
            for i in range(nx):
                xn[i] = min(max(x[i] + alpha * d[i], lower[i]), upper[i])
            fn, gn, cn, Jn = evaluate_vacuum(xn, params)
            nev += 1
            pen = 0.0
            for j in range(m):
                if cn[j] < 0.0:
                    pen += mu[j] * (-cn[j])
            h1 = -fn + pen - phi0
            h3 = alpha * dphi
            if h1 <= 0.1 * h3 or line == 10:
                break
            alpha *= max(h3 / (2.0 * (h3 - h1)), 0.1)
        # damped BFGS on the Lagrangian F - lam.c
        s = xn - x
        y = (-gn) - gF
        for j in range(m):
            for i in range(nx):
                y[i] -= lam_new[j] * (Jn[j, i] - J[j, i])
        Bs = _mv(B, s)
        sBs = _dot(s, Bs)
        sy = _dot(s, y)
        dF = abs(-fn - F)
        x = xn.copy()
        f, g, c, J = fn, gn, cn, Jn
        F = -f
        gF = -g
        lam = lam_new  # noqa: F841  (the multipliers of the accepted point, kept beside x, f, g for reading)
        if jump_restart and h1 > 0.1 * h3:  # a step taken without sufficient decrease (across the
            B = np.eye(nx)  # jump of Eq. 12): its curvature is meaningless, restart from the identity
            fresh = True
        elif sBs > 1e-300:
            fresh = False
            if sy < 0.2 * sBs:
                theta = 0.8 * sBs / (sBs - sy)
                y = theta * y + (1.0 - theta) * Bs
                sy = _dot(s, y)
            if sy > 1e-300:
                for i in range(nx):
                    for k in range(nx):
                        B[i, k] += y[i] * y[k] / sy - Bs[i] * Bs[k] / sBs
        snorm = 0.0
        for i in range(nx):
            snorm = max(snorm, abs(s[i]))
        if (dF <= ftol or snorm <= xtol) and _violation(c) <= ctol:
            status = CONVERGED
            break
    return x, f, it, status, nev


@njit(cache=True)
def _population_values(params, X, out):
    """Objective of each row of X under ``params`` into out: the same values as
    :func:`evaluate_vacuum`, to the last bit, without its derivatives or allocations per state
    (0.6 instead of 0.9 to 1.2 us per 6R state, measured side by side)."""
    n = X.shape[1] // 2
    rot, buf, tmp = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    anchors, axes = np.empty((n, 3)), np.empty((n, 3))
    p, v = np.empty(3), np.empty(3)
    code, g = params[10][0], params[11]
    plain_rot, plain_jpos = plain_frames(params[1], params[2])
    for i in range(X.shape[0]):
        release_position_velocity_into(params[0], params[1], params[2], params[3], params[4], params[5], X[i],
                                       rot, buf, tmp, anchors, axes, p, v, plain_rot, plain_jpos)
        out[i] = vacuum_objective_value(p, v, code, g)


@njit(cache=True)
def best_of_vacuum(params, X):
    """Index of the best state by the objective of ``params`` among the rows of X (a population; the
    first of equal values)."""
    values = np.empty(X.shape[0])
    _population_values(params, X, values)
    best = -np.inf
    k = 0
    for i in range(X.shape[0]):
        if values[i] > best:
            best = values[i]
            k = i
    return k


@njit(cache=True)
def values_vacuum(params, X):
    """Objective of each state (row) of X under ``params`` (a population's values)."""
    out = np.empty(X.shape[0])
    _population_values(params, X, out)
    return out


@njit(cache=True)
def constraint_violation_vacuum(params, x):
    """Largest violation of the inequality constraints c(x) >= 0 at x (0 when met)."""
    c = evaluate_vacuum(x, params)[2]
    return _violation(c)


@njit(cache=True)
def multistart_vacuum(params, X0, lower, upper, maxiter, ftol, xtol, ctol, jump_restart, feasibility_tol, tie):
    """Local solves (:func:`solve_vacuum`) from each row of X0 in turn, in one compiled call.

    Keeps the best result that meets every constraint within ``feasibility_tol``: a later start
    replaces it only when its objective is larger by more than ``tie`` * max(1, |best|), so an
    optimum found again within rounding keeps the earlier start's result. The same rule as the
    Python loop of :func:`simthrow.optimize.solvers.solve` over :func:`solve_vacuum`, without its
    per-start overhead (about 30 us a start: unboxing the parameters, the result objects).

    Returns (index of the best start, or -1 when no result is feasible; its x, f, iterations,
    status).
    """
    best_i, best_x, best_f, best_it, best_status = -1, X0[0].copy(), 0.0, 0, 0
    for i in range(X0.shape[0]):
        x, f, it, status, _ = solve_vacuum(params, X0[i], lower, upper, maxiter, ftol, xtol, ctol, jump_restart)
        if _violation(evaluate_vacuum(x, params)[2]) > feasibility_tol:
            continue
        if best_i < 0 or f > best_f + tie * max(1.0, abs(best_f)):
            best_i, best_x, best_f, best_it, best_status = i, x, f, it, status
    return best_i, best_x, best_f, best_it, best_status
