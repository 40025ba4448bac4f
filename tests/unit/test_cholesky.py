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


def _two_mass_model(spd: bool):
    """Two masses on springs with a configuration-dependent SPD mass matrix (a pendulum-
    like coupling m12 = 0.3 cos(q1 - q2)), its accelerations by a QR solve node."""
    from symrotor.core.model import SymbolicModel

    x, u, t = ca.MX.sym("x", 4), ca.MX.sym("u", 1), ca.MX.sym("t")
    q, qd = x[:2], x[2:]
    c = 0.3 * ca.cos(q[0] - q[1])
    mass = ca.vertcat(ca.horzcat(2.0, c), ca.horzcat(c, 1.0))
    rhs = ca.vertcat(-40.0 * q[0] + u[0] * ca.sin(3.0 * t), -25.0 * q[1])
    xdot = ca.vertcat(qd, ca.solve(mass, rhs, "qr"))
    f = ca.Function("f", [x, u, t], [xdot])
    g = ca.Function("g", [x, u, t], [ca.sum1(q)])
    return SymbolicModel(f, g, ("q1", "q2", "q1_dot", "q2_dot"), ("u",), ("sum_q",),
                         name="two_masses_spd" if spd else "two_masses",
                         spd_linear_solves=spd)


def test_a_model_declaring_spd_solves_simulates_the_same_states():
    """simulate's flat rates with the Cholesky solve against the same model with its QR
    node: the same RK4 states to round-off (1e-12 of the largest state after 400 steps).
    replace with a new f resets the declaration (the new graph must say so itself)."""
    from symrotor.dynamics.simulation import simulate

    x0 = np.array([0.1, -0.2, 0.0, 0.3])
    runs = [simulate(_two_mass_model(spd), x0, 2.0, np.array([1.0]), dt=0.005,
                     progress=False) for spd in (True, False)]
    scale = np.abs(runs[1].states).max()
    assert np.abs(runs[0].states - runs[1].states).max() <= 1e-12 * scale
    spd_model = _two_mass_model(True)
    assert spd_model.replace(name="renamed").spd_linear_solves
    assert not spd_model.replace(f=spd_model.f).spd_linear_solves
    with pytest.raises(ValueError, match="spd_linear_solves"):
        spd_model.replace(spd_linear_solves="yes")
