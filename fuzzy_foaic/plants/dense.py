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


def gram_lower(a: np.ndarray) -> np.ndarray:
    """``mju_mulMatMatT(a, a)`` for a stack (lanes, r, c): ``a a^T``, its lower triangle and diagonal
    computed (every entry a :func:`dot`, all at once), the upper triangle left zero (the Cholesky
    factor below reads only the lower one)."""
    r = a.shape[1]
    rows, cols = np.tril_indices(r)
    out = np.zeros((a.shape[0], r, r))
    out[:, rows, cols] = dot(a[:, rows], a[:, cols])
    return out


def chol_solve_spd(mat: np.ndarray, vec: np.ndarray, mindiag: float) -> np.ndarray:
    """``mju_cholFactor(mat, mindiag)`` then ``mju_cholSolve``: ``x`` with ``mat x = vec`` for a stack
    of symmetric positive definite matrices (lanes, n, n; the lower triangle read) and vectors (lanes, n)."""
    lo = mat.copy()
    n = lo.shape[1]
    for j in range(n):
        tmp = lo[:, j, j]
        if j:
            tmp = tmp - dot(lo[:, j, :j], lo[:, j, :j])
        deficient = tmp < mindiag
        diag = np.sqrt(np.where(deficient, mindiag, tmp))
        lo[:, j, j] = diag
        if j + 1 < n:  # the column below the diagonal, every row at once
            below = lo[:, j + 1 :, j]
            if j:
                below = below - dot(lo[:, j + 1 :, :j], lo[:, j, None, :j])
            lo[:, j + 1 :, j] = np.where(deficient[:, None], 0.0, below * (1 / diag)[:, None])
    res = vec.copy()
    for i in range(n):  # forward: L y = vec, row by row
        if i:
            res[:, i] = res[:, i] - dot(lo[:, i, :i], res[:, :i])
        res[:, i] = res[:, i] / lo[:, i, i]
    for j in range(n - 1, -1, -1):  # backward, by columns: each unknown subtracts the later ones last first
        res[:, j] = res[:, j] / lo[:, j, j]
        if j:
            res[:, :j] = res[:, :j] - lo[:, j, :j] * res[:, j, None]
    return res


def mul_mat_t_vec(mat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """``mju_mulMatTVec``: ``mat^T vec`` for stacks (lanes, r, c) and (lanes, r), the rows added in turn."""
    res = 0.0 + mat[:, 0] * vec[:, 0, None]
    for r in range(1, mat.shape[1]):
        res = res + mat[:, r] * vec[:, r, None]
    return res
