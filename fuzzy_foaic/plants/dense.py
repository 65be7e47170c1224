"""MuJoCo's small dense routines (``mju_dot``, ``mju_mulMatMatT``, ``mju_cholFactor``,
``mju_cholSolve``, ``mju_mulMatTVec``) over lanes: the same operations in the same order as
MuJoCo's C code, each on a stack of matrices (one per world, leading axis), so that the batched
IK step equals the single run's bit for bit (:meth:`DampedLeastSquaresIK._solve_axis` calls the
C routines; a test checks the two against each other).
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``mju_dot`` along the last axis: four running sums over blocks of four, ``(r0 + r2) + (r1 + r3)``,
    then the remaining one to three products added left to right."""
    n = a.shape[-1]
    i = 0
    res = 0.0
    if n >= 4:
        r0 = a[..., 0] * b[..., 0]
        r1 = a[..., 1] * b[..., 1]
        r2 = a[..., 2] * b[..., 2]
        r3 = a[..., 3] * b[..., 3]
        i = 4
        while i <= n - 4:
            r0 = r0 + a[..., i] * b[..., i]
            r1 = r1 + a[..., i + 1] * b[..., i + 1]
            r2 = r2 + a[..., i + 2] * b[..., i + 2]
            r3 = r3 + a[..., i + 3] * b[..., i + 3]
            i += 4
        res = (r0 + r2) + (r1 + r3)
    left = n - i
    if left == 3:
        res = res + (a[..., i] * b[..., i] + a[..., i + 1] * b[..., i + 1] + a[..., i + 2] * b[..., i + 2])
    elif left == 2:
        res = res + (a[..., i] * b[..., i] + a[..., i + 1] * b[..., i + 1])
    elif left == 1:
        res = res + a[..., i] * b[..., i]
    return res


def mul_mat_mat_t(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``mju_mulMatMatT``: ``a b^T`` for stacks (lanes, r1, c) and (lanes, r2, c), each entry a :func:`dot`."""
    out = np.empty((a.shape[0], a.shape[1], b.shape[1]))
    for i in range(a.shape[1]):
        for j in range(b.shape[1]):
            out[:, i, j] = dot(a[:, i], b[:, j])
    return out


def chol_solve_spd(mat: np.ndarray, vec: np.ndarray, mindiag: float) -> np.ndarray:
    """``mju_cholFactor(mat, mindiag)`` then ``mju_cholSolve``: ``x`` with ``mat x = vec`` for a stack
    of symmetric positive definite matrices (lanes, n, n) and vectors (lanes, n)."""
    lo = mat.copy()
    n = lo.shape[1]
    for j in range(n):
        tmp = lo[:, j, j]
        if j:
            tmp = tmp - dot(lo[:, j, :j], lo[:, j, :j])
        deficient = tmp < mindiag
        tmp = np.where(deficient, mindiag, tmp)
        diag = np.sqrt(tmp)
        lo[:, j, j] = diag
        inv = 1 / diag
        for i in range(j + 1, n):
            value = (lo[:, i, j] - dot(lo[:, i, :j], lo[:, j, :j])) * inv if j else lo[:, i, j] * inv
            lo[:, i, j] = np.where(deficient, 0.0, value)
    res = vec.copy()
    for i in range(n):
        if i:
            res[:, i] = res[:, i] - dot(lo[:, i, :i], res[:, :i])
        res[:, i] = res[:, i] / lo[:, i, i]
    for i in range(n - 1, -1, -1):  # MuJoCo 4 subtracts the later unknowns first
        for j in range(n - 1, i, -1):
            res[:, i] = res[:, i] - lo[:, j, i] * res[:, j]
        res[:, i] = res[:, i] / lo[:, i, i]
    return res


def mul_mat_t_vec(mat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """``mju_mulMatTVec``: ``mat^T vec`` for stacks (lanes, r, c) and (lanes, r), the rows added in turn."""
    res = np.zeros((mat.shape[0], mat.shape[2]))
    for r in range(mat.shape[1]):
        res = res + mat[:, r] * vec[:, r, None]
    return res
