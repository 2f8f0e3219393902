"""The Cholesky factorisation the compiled kernels share (numba, no allocation)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["cholesky"]


@njit(cache=True)
def cholesky(A, L):
    """Lower-triangular ``L`` with ``L L^T = A`` for a symmetric ``A`` (only ``L``'s lower triangle is
    written); False, ``L`` incomplete, when ``A`` is not numerically positive definite."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0):
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True
