"""The symbolic Cholesky solve of symmetric positive-definite matrices (flat graphs).

References are LAPACK's dense solve (numpy.linalg.solve, a different algorithm: LU
with partial pivoting) and the closed-form derivative of a linear solve,
dx = -M^-1 dM x; on these well-conditioned matrices only round-off separates them, so
1e-10 relative is a safe bound.
"""

import casadi as ca
import numpy as np
import pytest

from symrotor.core.cholesky import cholesky_solve_function
from symrotor.core.graph import flat_function

RTOL = 1e-10


def _substructured_spd(rng, n_body=6, n_blades=4, n_modes=3):
    """A random SPD matrix with a body + blades pattern (blades coupled only to the body
    and among their own modes, stored mode-major as the rotor does)."""
    n = n_body + n_blades * n_modes
    pattern = np.zeros((n, n), dtype=bool)
    pattern[:n_body, :] = pattern[:, :n_body] = True
    for b in range(n_blades):
        idx = [n_body + b + n_blades * m for m in range(n_modes)]
        pattern[np.ix_(idx, idx)] = True
    half = rng.standard_normal((n, n)) * pattern
    return np.where(pattern, half + half.T, 0.0) + 4 * n * np.eye(n)


def _sparsity(matrix):
    return ca.sparsify(ca.DM(matrix)).sparsity()


def test_matches_a_dense_solve_and_uses_the_sparsity():
    """Against numpy.linalg.solve with two right-hand sides; the fill-reducing order
    eliminates the blades first, so the factor has no fill and the code is smaller
    than for a dense matrix of the same size."""
    rng = np.random.default_rng(5)
    matrix = _substructured_spd(rng)
    rhs = rng.standard_normal((matrix.shape[0], 2))
    fun = cholesky_solve_function(_sparsity(matrix), 2)
    x = np.array(fun(ca.DM(matrix), rhs))
    assert np.abs(x - np.linalg.solve(matrix, rhs)).max() <= RTOL * np.abs(x).max()
    dense = cholesky_solve_function(ca.Sparsity.dense(*matrix.shape), 2)
    assert fun.n_instructions() < 0.7 * dense.n_instructions()


def test_flat_graph_replaces_the_qr_node_and_differentiates_exactly():
    """flat_function(spd_solves=True) on an MX graph with a QR solve node: no call or
    solve left, the same values as LAPACK, and the AD derivative (of the flat graph)
    equals the closed form dx = -M^-1 dM x for a symmetric perturbation."""
    rng = np.random.default_rng(6)
    matrix = _substructured_spd(rng)
    n = matrix.shape[0]
    b = rng.standard_normal(n)
    sym = ca.MX.sym("M", _sparsity(matrix))
    flat = flat_function("x", [sym], [ca.solve(sym, ca.DM(b), "qr")], spd_solves=True)
    assert flat.is_a("SXFunction")
    ops = {flat.instruction_id(k) for k in range(flat.n_instructions())}
    assert ca.OP_CALL not in ops
    x = np.linalg.solve(matrix, b)
    assert np.abs(np.array(flat(ca.DM(matrix))).ravel() - x).max() <= RTOL * np.abs(x).max()
    s = flat.sx_in(0)
    i, j = 0, n - 1  # a body-blade coupling entry and its mirror
    seed = ca.DM(_sparsity(matrix), 0)
    seed[i, j] = seed[j, i] = 1.0
    derivative = ca.Function("dx", [s], [ca.jtimes(flat(s), s, seed)])
    direction = np.zeros((n, n))
    direction[i, j] = direction[j, i] = 1.0
    expected = -np.linalg.solve(matrix, direction @ x)
    got = np.array(derivative(ca.DM(matrix))).ravel()
    assert np.abs(got - expected).max() <= RTOL * np.abs(expected).max()


def test_refuses_a_massless_degree_of_freedom_and_a_non_square_pattern():
    with pytest.raises(ValueError, match="structurally zero diagonal entries \\[1\\]"):
        cholesky_solve_function(ca.Sparsity.triplet(2, 2, [0, 1], [0, 0]))
    with pytest.raises(ValueError, match="square"):
        cholesky_solve_function(ca.Sparsity.dense(2, 3))
