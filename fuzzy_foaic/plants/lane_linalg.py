"""MuJoCo's small dense routines (``mju_dot``, ``mju_mulMatMatT``, ``mju_cholFactor``,
``mju_cholSolve``, ``mju_mulMatTVec``) over lanes: the same operations in the same order as
MuJoCo's C code (4.1.0, the version of ``requirements.lock``), each on a stack of matrices (one
per world, leading axis), so that the batched IK step equals the single run's bit for bit
(:meth:`DampedLeastSquaresIK._solve_axis` calls the C routines; a test checks the two against each
other).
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
    of symmetric positive definite matrices (lanes, n, n; the lower triangle read) and vectors (lanes, n).

    The solve is MuJoCo 4.1.0's: each unknown multiplied by its diagonal's reciprocal (4.0 divided);
    forward, a row's whole blocks of four as one :func:`dot` subtracted, then its last one to three
    products one at a time; backward, the rows past the last whole block of four one at a time, then
    each block of four rows within itself and, for the rows above it, as one sum of four products
    ``(r0 + r1) + (r2 + r3)`` subtracted."""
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
    inv = 1 / np.diagonal(lo, axis1=1, axis2=2)
    res = vec.copy()
    for i in range(n):  # forward: L y = vec, row by row
        whole = i // 4 * 4
        if whole:
            res[:, i] = res[:, i] - dot(lo[:, i, :whole], res[:, :whole])
        for k in range(whole, i):
            res[:, i] = res[:, i] - lo[:, i, k] * res[:, k]
        res[:, i] = res[:, i] * inv[:, i]
    top = n // 4 * 4
    for j in range(n - 1, top - 1, -1):  # backward: the rows past the blocks, each subtracted from those above
        res[:, j] = res[:, j] * inv[:, j]
        if j:
            res[:, :j] = res[:, :j] - lo[:, j, :j] * res[:, j, None]
    for b in range(top - 4, -1, -4):  # then a block of four rows at a time, the last first
        for j in range(b + 3, b - 1, -1):
            res[:, j] = res[:, j] * inv[:, j]
            res[:, b:j] = res[:, b:j] - lo[:, j, b:j] * res[:, j, None]
        if b:
            p = [lo[:, j, :b] * res[:, j, None] for j in range(b, b + 4)]
            res[:, :b] = res[:, :b] - ((p[0] + p[1]) + (p[2] + p[3]))
    return res


def mul_mat_t_vec(mat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """``mju_mulMatTVec``: ``mat^T vec`` for stacks (lanes, r, c) and (lanes, r), the rows added in turn."""
    res = 0.0 + mat[:, 0] * vec[:, 0, None]
    for r in range(1, mat.shape[1]):
        res = res + mat[:, r] * vec[:, r, None]
    return res
