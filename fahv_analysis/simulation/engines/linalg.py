"""Dense LU factorisation and solve, the numba kernels shared by the implicit engines
(:mod:`.adaptive`, :mod:`.sdirk`).

The systems are the Newton matrices ``I - h gamma J`` of the closed loop (a few dozen
states), factored once per step size and solved once per Newton iteration: small enough
that a plain loop without BLAS is the fastest (no call overhead, no allocation).

Both kernels work in place. They are compiled into the engines' per-loop kernels
(:meth:`~fahv_analysis.system.compiled.CompiledLoop.specialize`). numba's on-disk cache
does not track calls into other modules: after editing this file, delete the cached
machine code of the engines (``engines/__pycache__/*.nb*`` and ``*.nb*`` in the loop
cache directory, :func:`~fahv_analysis.system.compiled.cache_directory`), or the engines
keep the old kernels.
"""

from __future__ import annotations

import numpy as np

from fahv_analysis.kernel import kernel

__all__ = ["lu_factor", "lu_solve"]


@kernel
def lu_factor(A: np.ndarray, piv: np.ndarray) -> bool:
    """LU factorisation with partial pivoting, in place (``PA = LU``).

    Parameters
    ----------
    A : ndarray, shape (n, n), float64
        The matrix; overwritten by ``L`` (unit diagonal, not stored) below the diagonal
        and ``U`` on and above it.
    piv : ndarray, shape (n,), int64
        Receives the row swapped with row ``k`` at step ``k``.

    Returns
    -------
    bool
        False when a pivot column is exactly zero (singular matrix; ``A`` is then only
        partly factored), else True.
    """
    n = A.shape[0]
    for k in range(n):
        pk = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > amax:
                amax = abs(A[i, k])
                pk = i
        piv[k] = pk
        if amax == 0.0:
            return False
        if pk != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[pk, j]
                A[pk, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            lik = A[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= lik * A[k, j]
    return True


@kernel
def lu_solve(LU: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve ``A x = b`` in place from the factors of :func:`lu_factor`.

    Parameters
    ----------
    LU : ndarray, shape (n, n), float64
        The factors (:func:`lu_factor`'s ``A``).
    piv : ndarray, shape (n,), int64
        The pivots of :func:`lu_factor`.
    b : ndarray, shape (n,), float64
        The right-hand side; overwritten by the solution ``x``.
    """
    n = b.shape[0]
    for k in range(n):
        pk = piv[k]
        if pk != k:
            tmp = b[k]
            b[k] = b[pk]
            b[pk] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * b[j]
        b[i] = s / LU[i, i]
