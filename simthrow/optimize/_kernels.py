"""Compiled single-state kernels for the local solver's hot path.

A local SQP run evaluates one release state at a time, a few dozen times. In numpy, each evaluation
is dominated by the overhead of many tiny array operations (~0.3 ms for the 6R); these numba kernels
compute the same quantities as :mod:`simthrow.model.kinematics` and :mod:`simthrow.flight.vacuum` in a few
microseconds. They are tested against the vectorised numpy path and MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simthrow.flight import drag as _drag


@njit(cache=True, fastmath=False)
def chain_frames(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q):
    """Site position p (3,), joint anchors (n, 3) and world axes (n, 3) of the pose q, the frames of
    SerialChain._frames (one home for the loop: the objective kernels and the aim kernels use it)."""
    n = q.shape[0]
    pos = np.zeros(3)
    rot = np.eye(3)
    anchors = np.empty((n, 3))
    axes = np.empty((n, 3))
    tmp = np.empty((3, 3))
    for k in range(n):
        pos = pos + rot @ pre_pos[k]
        rot = rot @ pre_rot[k]
        anchor = pos + rot @ jpos[k]
        anchors[k] = anchor
        axes[k] = rot @ jaxis[k]
        x, y, z = jaxis[k, 0], jaxis[k, 1], jaxis[k, 2]
        ang = q[k] - qpos0[k]
        c, s = math.cos(ang), math.sin(ang)
        C = 1.0 - c
        tmp[0, 0] = c + x * x * C
        tmp[0, 1] = x * y * C - z * s
        tmp[0, 2] = x * z * C + y * s
        tmp[1, 0] = y * x * C + z * s
        tmp[1, 1] = c + y * y * C
        tmp[1, 2] = y * z * C - x * s
        tmp[2, 0] = z * x * C - y * s
        tmp[2, 1] = z * y * C + x * s
        tmp[2, 2] = c + z * z * C
        rot = rot @ tmp
        pos = anchor - rot @ jpos[k]
    p = pos + rot @ post_pos
    return p, anchors, axes


@njit(cache=True, fastmath=False)
def _release_state(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q, qdot):
    """p (3,), v (3,), J (3, n), dv/dq (3, n) of one state, as SerialChain.state computes them."""
    n = q.shape[0]
    p, anchors, axes = chain_frames(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q)
    J = np.empty((3, n))
    v = np.zeros(3)
    for k in range(n):
        r = p - anchors[k]
        a = axes[k]
        J[0, k] = a[1] * r[2] - a[2] * r[1]
        J[1, k] = a[2] * r[0] - a[0] * r[2]
        J[2, k] = a[0] * r[1] - a[1] * r[0]
        v += qdot[k] * J[:, k]
    dv = np.empty((3, n))
    w_cum = np.zeros(3)
    u_before = np.zeros(3)
    for k in range(n):
        a = axes[k]
        w_cum += qdot[k] * a
        u_before += qdot[k] * J[:, k]
        u = v - u_before
        jk = J[:, k]
        dv[0, k] = a[1] * u[2] - a[2] * u[1] + w_cum[1] * jk[2] - w_cum[2] * jk[1]
        dv[1, k] = a[2] * u[0] - a[0] * u[2] + w_cum[2] * jk[0] - w_cum[0] * jk[2]
        dv[2, k] = a[0] * u[1] - a[1] * u[0] + w_cum[0] * jk[1] - w_cum[1] * jk[0]
    return p, v, J, dv


@njit(cache=True, fastmath=False)
def objective_and_gradient(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, code, g):
    """Objective (Eq. 11 if code == 11, else Eq. 12) of one state x = (q, qdot) and its gradient (2n,)."""
    n = x.shape[0] // 2
    p, v, J, dv = _release_state(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x[:n], x[n:])
    disc = v[2] * v[2] + 2.0 * g * p[2]
    df_dp = np.zeros(3)
    df_dv = np.zeros(3)
    if disc >= 0.0:
        root = math.sqrt(disc)
        tau = (v[2] + root) / g
        dx = p[0] + v[0] * tau
        dy = p[1] + v[1] * tau
        f = math.hypot(dx, dy)
        if f > 0.0 and root > 0.0:
            ux, uy = dx / f, dy / f
            s = ux * v[0] + uy * v[1]
            df_dp[0], df_dp[1], df_dp[2] = ux, uy, s / root
            df_dv[0], df_dv[1], df_dv[2] = ux * tau, uy * tau, s * (1.0 + v[2] / root) / g
        elif f > 0.0:
            ux, uy = dx / f, dy / f
            df_dp[0], df_dp[1] = ux, uy
            df_dv[0], df_dv[1] = ux * tau, uy * tau
    elif code == 11:
        f = 0.0
    else:
        f = p[2] + v[2] * v[2] / (2.0 * g)
        df_dp[2] = 1.0
        df_dv[2] = v[2] / g
    grad = np.empty(2 * n)
    for k in range(n):
        gq = 0.0
        gqd = 0.0
        for c in range(3):
            gq += df_dp[c] * J[c, k] + df_dv[c] * dv[c, k]
            gqd += df_dv[c] * J[c, k]
        grad[k] = gq
        grad[n + k] = gqd
    return f, grad


@njit(cache=True, fastmath=False)
def reach_and_gradient(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, g):
    """Eq. 13 constraint ``vz^2 + 2 g z0`` of one state and its gradient (2n,)."""
    n = x.shape[0] // 2
    p, v, J, dv = _release_state(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x[:n], x[n:])
    c = v[2] * v[2] + 2.0 * g * p[2]
    grad = np.empty(2 * n)
    for k in range(n):
        grad[k] = 2.0 * g * J[2, k] + 2.0 * v[2] * dv[2, k]
        grad[n + k] = 2.0 * v[2] * J[2, k]
    return c, grad


# --- flight in air (simthrow.flight.drag) -----------------------------------------------------------

@njit(cache=True, fastmath=False)
def _chain_axes(pre_pos, pre_rot, jpos, jaxis, qpos0, q):
    """World joint axes (n, 3) of joint angles q, as SerialChain._frames computes them."""
    n = q.shape[0]
    rot = np.eye(3)
    axes = np.empty((n, 3))
    tmp = np.empty((3, 3))
    for k in range(n):
        rot = rot @ pre_rot[k]
        axes[k] = rot @ jaxis[k]
        x, y, z = jaxis[k, 0], jaxis[k, 1], jaxis[k, 2]
        ang = q[k] - qpos0[k]
        c, s = math.cos(ang), math.sin(ang)
        C = 1.0 - c
        tmp[0, 0] = c + x * x * C
        tmp[0, 1] = x * y * C - z * s
        tmp[0, 2] = x * z * C + y * s
        tmp[1, 0] = y * x * C + z * s
        tmp[1, 1] = c + y * y * C
        tmp[1, 2] = y * z * C - x * s
        tmp[2, 0] = z * x * C - y * s
        tmp[2, 1] = z * y * C + x * s
        tmp[2, 2] = c + z * z * C
        rot = rot @ tmp
    return axes


@njit(cache=True, fastmath=False)
def drag_objective_and_gradient(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, code, g, prm, spin, step,
                                tmax):
    """Objective of one state x = (q, qdot) flown in air (simthrow.flight.drag, coefficients ``prm``,
    Magnus lift if ``spin``, RK4 step ``step``) and its exact gradient (2n,).

    Where the ball lands: the distance |landing point| from the base, its gradient chained from the
    landing's d/d(p, v, w) through p, v (J, dv/dq) and the hand's angular velocity
    w = sum_k qdot_k a_k (dw/dqdot_k = a_k; dw/dq_j = a_j x sum_{k>j} qdot_k a_k, since turning joint j
    turns every later axis). Where it never lands: 0 (code 11) or, for Eq. 12, the vacuum apex height
    z0 + vz^2 / (2 g) while it is negative (0 above: such a state reaches the plane in vacuum but not
    in air, a thin sliver).
    """
    n = x.shape[0] // 2
    q = x[:n]
    qdot = x[n:]
    p, v, J, dv = _release_state(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, q, qdot)
    y0 = np.zeros(9)
    y0[0:3] = p
    y0[3:6] = v
    axes = _chain_axes(pre_pos, pre_rot, jpos, jaxis, qpos0, q)
    if spin:
        for k in range(n):
            y0[6:9] += qdot[k] * axes[k]
    lg = np.empty((2, 9))
    lx, ly, t, ok = _drag.landing_and_gradient(y0, prm, spin, step, tmax, lg)
    grad = np.zeros(2 * n)
    if not ok:
        if code == 11:
            return 0.0, grad
        apex = p[2] + v[2] * v[2] / (2.0 * g)
        if apex >= 0.0:
            return 0.0, grad
        for k in range(n):
            grad[k] = J[2, k] + v[2] / g * dv[2, k]
            grad[n + k] = v[2] / g * J[2, k]
        return apex, grad
    f = math.hypot(lx, ly)
    if f == 0.0:
        return 0.0, grad
    ux, uy = lx / f, ly / f
    df = np.empty(9)  # d f / d (p, v, w)
    for j in range(9):
        df[j] = ux * lg[0, j] + uy * lg[1, j]
    # angular velocity sums after each joint
    w_after = np.zeros(3)
    for k in range(n - 1, -1, -1):
        gq = 0.0
        gqd = 0.0
        for c in range(3):
            gq += df[c] * J[c, k] + df[3 + c] * dv[c, k]
            gqd += df[3 + c] * J[c, k]
        if spin:
            a = axes[k]
            cx = a[1] * w_after[2] - a[2] * w_after[1]
            cy = a[2] * w_after[0] - a[0] * w_after[2]
            cz = a[0] * w_after[1] - a[1] * w_after[0]
            gq += df[6] * cx + df[7] * cy + df[8] * cz
            gqd += df[6] * a[0] + df[7] * a[1] + df[8] * a[2]
            w_after += qdot[k] * a
        grad[k] = gq
        grad[n + k] = gqd
    return f, grad


# --- loop twins for the compiled local solver --------------------------------------------------------
# The same quantities as _release_state / objective_and_gradient / reach_and_gradient, written with
# explicit loops over 3-vectors and 3x3 matrices: no BLAS calls (whose per-call overhead dominates at
# these sizes, and whose pointers would keep a caller from numba's cache) and few allocations. About
# 5x faster inside compiled code; tests check them against the functions above to rounding.
@njit(cache=True, fastmath=False)
def _mm3(A, B, out):
    for i in range(3):
        for k in range(3):
            out[i, k] = A[i, 0] * B[0, k] + A[i, 1] * B[1, k] + A[i, 2] * B[2, k]


@njit(cache=True, fastmath=False)
def release_state_loops(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x):
    """p (3,), v (3,), J (3, n), dv/dq (3, n) of one state x = (q, qdot), as :func:`_release_state`."""
    n = x.shape[0] // 2
    anchors = np.empty((n, 3))
    axes = np.empty((n, 3))
    p = np.empty(3)
    plain_rot, plain_jpos = plain_frames(pre_rot, jpos)
    frames_into(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, np.empty((3, 3)), np.empty((3, 3)),
                np.empty((3, 3)), anchors, axes, p, plain_rot, plain_jpos)
    J = np.empty((3, n))
    v = np.zeros(3)
    for k in range(n):
        r0, r1, r2 = p[0] - anchors[k, 0], p[1] - anchors[k, 1], p[2] - anchors[k, 2]
        a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
        J[0, k] = a1 * r2 - a2 * r1
        J[1, k] = a2 * r0 - a0 * r2
        J[2, k] = a0 * r1 - a1 * r0
        qd = x[n + k]
        v[0] += qd * J[0, k]
        v[1] += qd * J[1, k]
        v[2] += qd * J[2, k]
    dv = np.empty((3, n))
    w0 = w1 = w2 = 0.0
    b0 = b1 = b2 = 0.0
    for k in range(n):
        a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
        qd = x[n + k]
        w0 += qd * a0
        w1 += qd * a1
        w2 += qd * a2
        b0 += qd * J[0, k]
        b1 += qd * J[1, k]
        b2 += qd * J[2, k]
        u0, u1, u2 = v[0] - b0, v[1] - b1, v[2] - b2
        j0, j1, j2 = J[0, k], J[1, k], J[2, k]
        dv[0, k] = a1 * u2 - a2 * u1 + w1 * j2 - w2 * j1
        dv[1, k] = a2 * u0 - a0 * u2 + w2 * j0 - w0 * j2
        dv[2, k] = a0 * u1 - a1 * u0 + w0 * j1 - w1 * j0
    return p, v, J, dv


@njit(cache=True, fastmath=False, inline="always")
def frames_into(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, rot, buf, tmp, anchors, axes, p,
                plain_rot, plain_jpos):
    """The frames of the pose q = x[:n]: the site position into p (3,), the joint anchors and world
    axes into anchors and axes (n, 3), with the work arrays rot, buf, tmp (3, 3). One loop for the
    local solver's kernel (:func:`release_state_loops`) and the population kernel
    (:func:`release_position_velocity_into`), written with explicit loops over 3-vectors and 3x3
    matrices, without BLAS or allocation; inlined into both (a call per state costs time here).

    plain_rot[k] / plain_jpos[k]: pre_rot[k] is the identity / jpos[k] is zero (see
    :func:`plain_frames`); those products are skipped, which changes no bit (x * 1 + y * 0 + z * 0
    is x, and adding a zero product leaves a sum as it is) and saves a third of the work on the
    study arms, whose bodies are not rotated and whose joints sit at the body origins."""
    n = x.shape[0] // 2
    pos0 = pos1 = pos2 = 0.0
    for i in range(3):
        for k in range(3):
            rot[i, k] = 1.0 if i == k else 0.0
    for k in range(n):
        pos0 += rot[0, 0] * pre_pos[k, 0] + rot[0, 1] * pre_pos[k, 1] + rot[0, 2] * pre_pos[k, 2]
        pos1 += rot[1, 0] * pre_pos[k, 0] + rot[1, 1] * pre_pos[k, 1] + rot[1, 2] * pre_pos[k, 2]
        pos2 += rot[2, 0] * pre_pos[k, 0] + rot[2, 1] * pre_pos[k, 1] + rot[2, 2] * pre_pos[k, 2]
        if not plain_rot[k]:
            _mm3(rot, pre_rot[k], buf)
            rot[:, :] = buf
        if plain_jpos[k]:
            anchors[k, 0], anchors[k, 1], anchors[k, 2] = pos0, pos1, pos2
        else:
            anchors[k, 0] = pos0 + rot[0, 0] * jpos[k, 0] + rot[0, 1] * jpos[k, 1] + rot[0, 2] * jpos[k, 2]
            anchors[k, 1] = pos1 + rot[1, 0] * jpos[k, 0] + rot[1, 1] * jpos[k, 1] + rot[1, 2] * jpos[k, 2]
            anchors[k, 2] = pos2 + rot[2, 0] * jpos[k, 0] + rot[2, 1] * jpos[k, 1] + rot[2, 2] * jpos[k, 2]
        for i in range(3):
            axes[k, i] = rot[i, 0] * jaxis[k, 0] + rot[i, 1] * jaxis[k, 1] + rot[i, 2] * jaxis[k, 2]
        ax, ay, az = jaxis[k, 0], jaxis[k, 1], jaxis[k, 2]
        ang = x[k] - qpos0[k]
        c, s = math.cos(ang), math.sin(ang)
        C = 1.0 - c
        tmp[0, 0] = c + ax * ax * C
        tmp[0, 1] = ax * ay * C - az * s
        tmp[0, 2] = ax * az * C + ay * s
        tmp[1, 0] = ay * ax * C + az * s
        tmp[1, 1] = c + ay * ay * C
        tmp[1, 2] = ay * az * C - ax * s
        tmp[2, 0] = az * ax * C - ay * s
        tmp[2, 1] = az * ay * C + ax * s
        tmp[2, 2] = c + az * az * C
        _mm3(rot, tmp, buf)
        rot[:, :] = buf
        if not plain_jpos[k]:
            pos0 = anchors[k, 0] - (rot[0, 0] * jpos[k, 0] + rot[0, 1] * jpos[k, 1] + rot[0, 2] * jpos[k, 2])
            pos1 = anchors[k, 1] - (rot[1, 0] * jpos[k, 0] + rot[1, 1] * jpos[k, 1] + rot[1, 2] * jpos[k, 2])
            pos2 = anchors[k, 2] - (rot[2, 0] * jpos[k, 0] + rot[2, 1] * jpos[k, 1] + rot[2, 2] * jpos[k, 2])
    p[0] = pos0 + rot[0, 0] * post_pos[0] + rot[0, 1] * post_pos[1] + rot[0, 2] * post_pos[2]
    p[1] = pos1 + rot[1, 0] * post_pos[0] + rot[1, 1] * post_pos[1] + rot[1, 2] * post_pos[2]
    p[2] = pos2 + rot[2, 0] * post_pos[0] + rot[2, 1] * post_pos[1] + rot[2, 2] * post_pos[2]


@njit(cache=True, fastmath=False)
def release_position_velocity_into(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, rot, buf, tmp,
                                   anchors, axes, p, v, plain_rot, plain_jpos):
    """p and v of one state x = (q, qdot) written into p (3,) and v (3,): the value part of
    :func:`release_state_loops`, operation for operation (so the values are the same to the last
    bit), without J, dv/dq or any allocation (the work arrays are the caller's, as in
    :func:`frames_into`). A population's values are ranked with it."""
    n = x.shape[0] // 2
    frames_into(pre_pos, pre_rot, jpos, jaxis, qpos0, post_pos, x, rot, buf, tmp, anchors, axes, p,
                plain_rot, plain_jpos)
    v[0] = v[1] = v[2] = 0.0
    for k in range(n):
        r0, r1, r2 = p[0] - anchors[k, 0], p[1] - anchors[k, 1], p[2] - anchors[k, 2]
        a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
        qd = x[n + k]
        v[0] += qd * (a1 * r2 - a2 * r1)
        v[1] += qd * (a2 * r0 - a0 * r2)
        v[2] += qd * (a0 * r1 - a1 * r0)


@njit(cache=True, fastmath=False)
def plain_frames(pre_rot, jpos):
    """(plain_rot, plain_jpos) of :func:`release_position_velocity_into`: which body rotations are
    exactly the identity and which joint anchors exactly zero."""
    n = pre_rot.shape[0]
    plain_rot = np.empty(n, np.bool_)
    plain_jpos = np.empty(n, np.bool_)
    for k in range(n):
        ok = True
        for i in range(3):
            for j in range(3):
                if pre_rot[k, i, j] != (1.0 if i == j else 0.0):
                    ok = False
        plain_rot[k] = ok
        plain_jpos[k] = jpos[k, 0] == 0.0 and jpos[k, 1] == 0.0 and jpos[k, 2] == 0.0
    return plain_rot, plain_jpos


@njit(cache=True, fastmath=False)
def vacuum_objective_value(p, v, code, g):
    """The objective of :func:`vacuum_objective_of_state` alone (Eq. 11 if code == 11, else Eq. 12),
    by the same operations."""
    disc = v[2] * v[2] + 2.0 * g * p[2]
    if disc >= 0.0:
        root = math.sqrt(disc)
        tau = (v[2] + root) / g
        return math.hypot(p[0] + v[0] * tau, p[1] + v[1] * tau)
    if code == 11:
        return 0.0
    return p[2] + v[2] * v[2] / (2.0 * g)


@njit(cache=True, fastmath=False)
def vacuum_objective_of_state(p, v, J, dv, code, g):
    """Objective (Eq. 11 if code == 11, else Eq. 12) and its gradient (2n,) from a release state's
    p, v, J, dv/dq, as :func:`objective_and_gradient` computes them."""
    n = J.shape[1]
    disc = v[2] * v[2] + 2.0 * g * p[2]
    dp0 = dp1 = dp2 = 0.0
    dv0 = dv1 = dv2 = 0.0
    if disc >= 0.0:
        root = math.sqrt(disc)
        tau = (v[2] + root) / g
        dx = p[0] + v[0] * tau
        dy = p[1] + v[1] * tau
        f = math.hypot(dx, dy)
        if f > 0.0 and root > 0.0:
            ux, uy = dx / f, dy / f
            s = ux * v[0] + uy * v[1]
            dp0, dp1, dp2 = ux, uy, s / root
            dv0, dv1, dv2 = ux * tau, uy * tau, s * (1.0 + v[2] / root) / g
        elif f > 0.0:
            ux, uy = dx / f, dy / f
            dp0, dp1 = ux, uy
            dv0, dv1 = ux * tau, uy * tau
    elif code == 11:
        f = 0.0
    else:
        f = p[2] + v[2] * v[2] / (2.0 * g)
        dp2 = 1.0
        dv2 = v[2] / g
    grad = np.empty(2 * n)
    for k in range(n):
        grad[k] = dp0 * J[0, k] + dv0 * dv[0, k] + dp1 * J[1, k] + dv1 * dv[1, k] + dp2 * J[2, k] + dv2 * dv[2, k]
        grad[n + k] = dv0 * J[0, k] + dv1 * J[1, k] + dv2 * J[2, k]
    return f, grad
