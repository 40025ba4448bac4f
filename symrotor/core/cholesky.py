"""Symbolic Cholesky solves of symmetric positive-definite matrices (straight-line SX).

A mass matrix is the Hessian of the kinetic energy in the speeds, so it is symmetric
and, with mass in every degree of freedom, positive definite. Where a solve is only
evaluated (the flat rates of ``simulate``), writing its Cholesky factorization (Golub &
Van Loan, "Matrix Computations", 4th ed., Alg. 4.2.1) out for the matrix's sparsity
pattern, in an order that eliminates the sparse rows first, replaces CasADi's general
sparse QR node by straight-line code of about half the cost
(``symrotor.core.graph.flat_function(..., spd_solves=True)``). Differentiated graphs
keep the QR node, whose derivatives reuse its factorization.
"""

from __future__ import annotations

import functools
import hashlib

import casadi as ca
import numpy as np

__all__ = ["cholesky_solve_function"]


def _fill_reducing_order(pattern: np.ndarray) -> list[int]:
    """Rows by increasing number of nonzeros (a minimum-degree order fixed in advance).

    For a body coupled with several blades (each blade's modes coupled among themselves
    and with the six body speeds, not with the other blades) this eliminates the blades'
    blocks first and the dense body block last, so the factor has no fill outside the
    pattern: the Schur-complement order of a substructured system.
    """
    return sorted(range(pattern.shape[0]), key=lambda i: (int(pattern[i].sum()), i))


def _structural(x) -> bool:
    """False for an SX entry that is exactly zero (so its products are skipped)."""
    return not (x.is_constant() and float(x) == 0.0)


def _cholesky_factor(A: ca.SX, order: list[int]) -> list[list]:
    """Lower Cholesky factor L (nested lists of SX) of A permuted by ``order``: reads
    one entry of each symmetric pair (the lower triangle in the elimination order)."""
    n = len(order)
    L = [[A[order[i], order[j]] if j <= i else ca.SX(0) for j in range(n)] for i in range(n)]
    for j in range(n):
        for k in range(j):
            if _structural(L[j][k]):
                L[j][j] = L[j][j] - L[j][k] * L[j][k]
        L[j][j] = ca.sqrt(L[j][j])
        for i in range(j + 1, n):
            for k in range(j):
                if _structural(L[i][k]) and _structural(L[j][k]):
                    L[i][j] = L[i][j] - L[i][k] * L[j][k]
            if _structural(L[i][j]):
                L[i][j] = L[i][j] / L[j][j]
    return L


def _cholesky_apply(L: list[list], order: list[int], column) -> ca.SX:
    """A^-1 column by the two triangular solves with the factor of :func:`_cholesky_factor`."""
    n = len(order)
    y = [column[order[i]] for i in range(n)]
    for i in range(n):  # L y = P b
        for k in range(i):
            if _structural(L[i][k]):
                y[i] = y[i] - L[i][k] * y[k]
        y[i] = y[i] / L[i][i]
    for i in reversed(range(n)):  # L^T z = y
        for k in range(i + 1, n):
            if _structural(L[k][i]):
                y[i] = y[i] - L[k][i] * y[k]
        y[i] = y[i] / L[i][i]
    x = [None] * n
    for i in range(n):
        x[order[i]] = y[i]
    return ca.vertcat(*x)


@functools.lru_cache(maxsize=32)
def _cholesky_solve(pattern: tuple, n: int, n_rhs: int) -> ca.Function:
    sparsity = ca.Sparsity.triplet(n, n, list(pattern[0]), list(pattern[1]))
    A = ca.SX.sym("A", sparsity)
    b = ca.SX.sym("b", n, n_rhs)
    dense = np.zeros((n, n), dtype=bool)
    dense[list(pattern[0]), list(pattern[1])] = True
    order = _fill_reducing_order(dense)
    L = _cholesky_factor(A, order)
    x = ca.horzcat(*[_cholesky_apply(L, order, b[:, c]) for c in range(n_rhs)])
    tag = hashlib.sha256(repr(pattern).encode()).hexdigest()[:12]
    return ca.Function(f"cholesky_solve_{n}x{n_rhs}_{tag}", [A, b], [x], ["A", "b"], ["x"])


def cholesky_solve_function(sparsity: ca.Sparsity, n_rhs: int = 1) -> ca.Function:
    """SX Function ``(A, b) -> A^-1 b`` for a symmetric positive-definite ``A`` of this
    sparsity pattern, by its Cholesky factorization written out symbolically in a
    fill-reducing order (one entry of each symmetric pair is read). ``b`` is dense
    (n, n_rhs).

    Raises
    ------
    ValueError
        If the pattern is not square or has a structurally zero diagonal entry (a
        degree of freedom without mass).
    """
    n = sparsity.size1()
    if sparsity.size2() != n:
        raise ValueError(f"a Cholesky solve needs a square matrix, got {sparsity.size()}")
    pattern = np.array(ca.DM(sparsity, 1)) != 0
    if not np.all(np.diag(pattern)):
        missing = [int(i) for i in np.flatnonzero(~np.diag(pattern))]
        raise ValueError(f"matrix has structurally zero diagonal entries {missing} "
                         "(degrees of freedom without mass): it is not positive definite")
    rows, cols = np.nonzero(pattern | pattern.T)
    return _cholesky_solve((tuple(int(r) for r in rows), tuple(int(c) for c in cols)), n,
                           int(n_rhs))
