"""Allocation-free 3×3 / 3-vector helpers for the compiled 5 kHz loop (numba allocations cost more
than the arithmetic at this size)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def matTvec(M, v, out):
    """out = Mᵀ v."""
    for i in range(M.shape[1]):
        acc = 0.0
        for k in range(M.shape[0]):
            acc += M[k, i] * v[k]
        out[i] = acc


@njit(cache=True)
def matmul(A, B, out):
    """out = A B (out must not alias A or B)."""
    for i in range(A.shape[0]):
        for j in range(B.shape[1]):
            acc = 0.0
            for k in range(A.shape[1]):
                acc += A[i, k] * B[k, j]
            out[i, j] = acc


@njit(cache=True)
def inv3(A, out):
    """out = A⁻¹ of a 3×3 matrix by the adjugate (A non-singular)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    r = 1.0 / det
    out[0, 0] = c00 * r
    out[1, 0] = c01 * r
    out[2, 0] = c02 * r
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * r
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * r
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * r
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * r
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * r
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * r
