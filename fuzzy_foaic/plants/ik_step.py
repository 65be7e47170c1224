"""The IK's damped-least-squares step on the tool-axis task, for one world and many: one compiled loop.

One step of :class:`~fuzzy_foaic.plants.ik.DampedLeastSquaresIK`'s 5-D task (the tip position
and the tool axis, written in the tool frame) is

    e = [R^T (p_d - p); (e_z x R^T a_d)_xy],   dq = J^T (J J^T + lambda^2 I)^-1 e

with ``J`` the first five rows of the frame's ``LOCAL`` Jacobian. :func:`damped_axis_steps` takes
it for a stack of worlds (one row each; a single run is a stack of one) in one call compiled by
numba: the task error in plain arithmetic, then MuJoCo's small dense routines (``mju_dot``,
``mju_mulMatMatT``, ``mju_cholFactor``, ``mju_cholSolve``, ``mju_mulMatTVec``) with the same
operations in the same order as MuJoCo's C code (4.1.0, the version of ``requirements.lock``),
so that the numbers are the C routines' bit for bit (a test checks them against each other).
Compiled without fast-math: every ``+ - * /`` and square root is IEEE's, none fused.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

MINDIAG = mujoco.mjMINVAL
"""The Cholesky factor's smallest diagonal (MuJoCo's ``mjMINVAL``, what the C routines are given)."""


@njit(cache=True, nogil=True)
def _dot(a, b, n):  # pragma: no cover - compiled
    """``mju_dot(a, b, n)``: four running sums over blocks of four, ``(r0 + r2) + (r1 + r3)``, then
    the remaining one to three products added left to right."""
    i = 0
    res = 0.0
    if n >= 4:
        r0 = a[0] * b[0]
        r1 = a[1] * b[1]
        r2 = a[2] * b[2]
        r3 = a[3] * b[3]
        i = 4
        while i <= n - 4:
            r0 = r0 + a[i] * b[i]
            r1 = r1 + a[i + 1] * b[i + 1]
            r2 = r2 + a[i + 2] * b[i + 2]
            r3 = r3 + a[i + 3] * b[i + 3]
            i += 4
        res = (r0 + r2) + (r1 + r3)
    left = n - i
    if left == 3:
        res = res + (a[i] * b[i] + a[i + 1] * b[i + 1] + a[i + 2] * b[i + 2])
    elif left == 2:
        res = res + (a[i] * b[i] + a[i + 1] * b[i + 1])
    elif left == 1:
        res = res + a[i] * b[i]
    return res


@njit(cache=True, nogil=True)
def chol_factor(mat, mindiag):  # pragma: no cover - compiled
    """``mju_cholFactor(mat, mindiag)`` in place on the lower triangle of ``mat`` (n, n): a diagonal
    below ``mindiag`` is set to its square root and the column under it to zero."""
    n = mat.shape[0]
    for j in range(n):
        tmp = mat[j, j]
        if j:
            tmp = tmp - _dot(mat[j], mat[j], j)
        deficient = tmp < mindiag
        if deficient:
            tmp = mindiag
        diag = math.sqrt(tmp)
        mat[j, j] = diag
        inv = 1 / diag
        for i in range(j + 1, n):
            if deficient:
                mat[i, j] = 0.0
            elif j:
                mat[i, j] = (mat[i, j] - _dot(mat[i], mat[j], j)) * inv
            else:
                mat[i, j] = mat[i, j] * inv


@njit(cache=True, nogil=True)
def chol_solve(x, mat, vec):  # pragma: no cover - compiled
    """``mju_cholSolve(x, mat, vec)``: ``x`` with ``L L^T x = vec`` for the factor in ``mat``'s lower
    triangle. MuJoCo 4.1.0's order: each unknown multiplied by its diagonal's reciprocal; forward, a
    row's whole blocks of four as one :func:`_dot` subtracted, then its last one to three products one
    at a time; backward, the rows past the last whole block of four one at a time, then each block of
    four rows within itself and, for the rows above it, one sum of four products
    ``(r0 + r1) + (r2 + r3)`` subtracted."""
    n = mat.shape[0]
    inv = np.empty(n)
    for i in range(n):
        inv[i] = 1 / mat[i, i]
    for i in range(n):
        x[i] = vec[i]
    for i in range(n):  # forward: L y = vec
        whole = i // 4 * 4
        if whole:
            x[i] = x[i] - _dot(mat[i], x, whole)
        for k in range(whole, i):
            x[i] = x[i] - mat[i, k] * x[k]
        x[i] = x[i] * inv[i]
    top = n // 4 * 4
    for j in range(n - 1, top - 1, -1):  # backward: the rows past the blocks
        x[j] = x[j] * inv[j]
        for k in range(j):
            x[k] = x[k] - mat[j, k] * x[j]
    for b in range(top - 4, -1, -4):  # then a block of four rows at a time, the last first
        for j in range(b + 3, b - 1, -1):
            x[j] = x[j] * inv[j]
            for k in range(b, j):
                x[k] = x[k] - mat[j, k] * x[j]
        for k in range(b):
            x[k] = x[k] - ((mat[b, k] * x[b] + mat[b + 1, k] * x[b + 1]) + (mat[b + 2, k] * x[b + 2] + mat[b + 3, k] * x[b + 3]))


@njit(cache=True, nogil=True)
def damped_one(r, j, target, axis, lambda2, tolerance, q, scratch):  # pragma: no cover - compiled
    """One damped-least-squares step of one world towards the tip at ``target`` (3,) [m, world]
    with the tool axis ``axis`` (3,) (unit, world), from the frame's placement ``r`` (4, 4
    homogeneous, world) and its ``LOCAL`` Jacobian ``j`` (6, nv) at ``q`` (nv,) [rad];
    ``lambda2`` the damping squared, ``tolerance`` [m, rad]; ``scratch`` (7, 5) working memory.

    Returns the task error's norm; where it is not below the tolerance, adds the step to ``q`` in
    place (below it the step is not taken)."""
    nv = q.shape[0]
    dx, dy, dz = target[0] - r[0, 3], target[1] - r[1, 3], target[2] - r[2, 3]
    ax, ay, az = axis[0], axis[1], axis[2]
    e0 = r[0, 0] * dx + r[1, 0] * dy + r[2, 0] * dz
    e1 = r[0, 1] * dx + r[1, 1] * dy + r[2, 1] * dz
    e2 = r[0, 2] * dx + r[1, 2] * dy + r[2, 2] * dz
    d0 = r[0, 0] * ax + r[1, 0] * ay + r[2, 0] * az
    d1 = r[0, 1] * ax + r[1, 1] * ay + r[2, 1] * az
    norm = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2 + d1 * d1 + d0 * d0)
    if norm < tolerance:
        return norm
    gram, err, x = scratch[:5], scratch[5], scratch[6]
    err[0], err[1], err[2], err[3], err[4] = e0, e1, e2, -d1, d0
    for a in range(5):  # mju_mulMatMatT, then + lambda^2 I (the single solve's own sum)
        for b in range(a + 1):
            gram[a, b] = _dot(j[a], j[b], nv) + (lambda2 if a == b else 0.0)
    chol_factor(gram, MINDIAG)
    chol_solve(x, gram, err)
    for k in range(nv):  # mju_mulMatTVec: the rows added in turn
        total = 0.0 + j[0, k] * x[0]
        for a in range(1, 5):
            total = total + j[a, k] * x[a]
        q[k] = q[k] + total
    return norm


@njit(cache=True, nogil=True)
def damped_axis_steps(pose, jac, target, axis, lambda2, tolerance, q, error):  # pragma: no cover - compiled
    """:func:`damped_one` of each world ``w`` of a stack: ``pose[w]``, ``jac[w]``, ``target[w]``,
    ``axis[w]``, ``lambda2[w]``, ``tolerance[w]``, ``q[w]`` (in place); the error norms into ``error[w]``."""
    scratch = np.empty((7, 5))
    for w in range(q.shape[0]):
        error[w] = damped_one(pose[w], jac[w], target[w], axis[w], lambda2[w], tolerance[w], q[w], scratch)


@njit(cache=True, nogil=True)
def ik_rows(rows, pose, jac, target, axis, lambda2, tolerance, q_ik, scratch):  # pragma: no cover - compiled
    """One damped-least-squares step of each row's IK reference ``q_ik[j]`` (in place) towards
    ``target[k]`` with its tool axis ``axis[k]``, from the frame's placement and Jacobian at it
    (``pose``, ``jac``: :meth:`Physics.frame_kinematics`); ``scratch`` (7, 5)."""
    for k in range(rows.shape[0]):
        j = rows[k]
        damped_one(pose[k], jac[k], target[k], axis[k], lambda2[j], tolerance[j], q_ik[j], scratch)
