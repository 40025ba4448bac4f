"""Exact Floquet-exponent sensitivities (symrotor.floquet_ad).

Reference: the damped Mathieu equation x'' + 2 zeta x' + (a - 2 q cos 2t) x = 0.
The substitution x = exp(-zeta t) y gives y'' + (a - zeta^2 - 2 q cos 2t) y = 0, so
inside a stability region of the undamped equation (between the characteristic
values a_1(q) and b_2(q) of scipy.special) both exponents have real part exactly
-zeta: d Re(eta)/d a = 0 and d Re(eta)/d zeta = -1 in closed form.
"""

import casadi as ca
import numpy as np
import pytest
from scipy.special import mathieu_a, mathieu_b

from symrotor.periodic.floquet_ad import ParametricMonodromy, ks_max

Q = 0.5


def _mathieu(q=Q, **kw):
    def a_fixed(t):
        return np.array([[0.0, 1.0], [2 * q * np.cos(2 * t), 0.0]])

    t, p = ca.SX.sym("t"), ca.SX.sym("p", 2)
    a_param = ca.Function("ap", [t, p], [ca.vertcat(ca.horzcat(0, 0),
                                                     ca.horzcat(-p[0], -2 * p[1]))])
    return ParametricMonodromy(a_fixed, a_param, np.pi, **kw)


def test_real_parts_and_gradients_closed_form():
    zeta = 0.1
    a1, b2 = mathieu_a(1, Q), mathieu_b(2, Q)
    a = 0.5 * (a1 + b2)  # middle of the stable region between a_1 and b_2
    mono = _mathieu(n_steps=400)
    sens = mono.sensitivity([a + zeta**2, zeta])
    # RK4 with h = pi/400 on |A| ~ 2: relative monodromy error ~ (h|A|)^4 ~ 1e-7.
    np.testing.assert_allclose(sens.exponents.real, -zeta, atol=1e-6)
    np.testing.assert_allclose(sens.real_gradients[:, 0], 0.0, atol=1e-5)
    np.testing.assert_allclose(sens.real_gradients[:, 1], -1.0, atol=1e-5)


def test_gradients_equal_central_differences():
    mono = _mathieu(n_steps=200)
    p0 = np.array([0.3, 0.05])  # unstable tongue of a_0: real exponents, distinct
    sens = mono.sensitivity(p0)
    h = 1e-6
    for k in range(2):
        dp = np.zeros(2)
        dp[k] = h
        fd = (mono.sensitivity(p0 + dp).exponents - mono.sensitivity(p0 - dp).exponents) / (2 * h)
        # Central differences: truncation O(h^2 eta''') ~ 1e-12, round-off ~ eps/h ~ 1e-10.
        np.testing.assert_allclose(sens.gradients[:, k], fd, rtol=1e-6, atol=1e-8)


def test_ks_max_bounds_and_gradient():
    v = np.array([-1.0, -0.5, -0.49])
    g = np.eye(3)
    ks, dks = ks_max(v, g, rho=100.0)
    assert v.max() <= ks <= v.max() + np.log(3) / 100
    np.testing.assert_allclose(dks.sum(), 1.0)
    with pytest.raises(ValueError, match="rho"):
        ks_max(v, rho=0)


def test_bad_input():
    with pytest.raises(ValueError, match="period"):
        _mathieu().__class__(lambda t: np.eye(2), ca.Function(
            "f", [ca.SX.sym("t"), ca.SX.sym("p")], [ca.SX.zeros(2, 2)]), -1.0)
    mono = _mathieu(n_steps=10)
    with pytest.raises(ValueError, match="p has 3 entries"):
        mono.evaluate([1.0, 2.0, 3.0])


def test_value_only_path_matches():
    mono = _mathieu(n_steps=100)
    p = [0.3, 0.05]
    np.testing.assert_allclose(mono.exponents(p), mono.sensitivity(p).exponents, rtol=1e-12)


def test_chunked_step_matrices_give_the_same_product(monkeypatch):
    # P_k and Q_k are formed in chunks of steps; chunk boundaries must not change the
    # product (reference: the same computation in one chunk; only round-off differs).
    import symrotor.periodic.floquet_ad as fad

    mono = _mathieu(n_steps=300)
    p = [0.3, 0.05]
    phi, dphi = mono.evaluate(p)
    monkeypatch.setattr(fad, "_CHUNK_BYTES", 8 * 2 * 2 * 3 * 4 * 7)  # 7 steps a chunk
    phi_c, dphi_c = mono.evaluate(p)
    np.testing.assert_allclose(phi_c, phi, rtol=1e-12, atol=1e-12 * np.abs(phi).max())
    np.testing.assert_allclose(dphi_c, dphi, rtol=1e-12, atol=1e-12 * np.abs(dphi).max())
    np.testing.assert_allclose(mono.monodromy(p), phi, rtol=1e-12,
                               atol=1e-12 * np.abs(phi).max())


def test_adjoint_gradients_equal_forward_and_closed_form():
    # Second algorithm for the same derivative: eigenvector propagation (reverse mode)
    # against the forward sensitivities, both exact for the same RK4 product, so they
    # agree to round-off; and the closed form d Re(eta)/d zeta = -1 of the damped
    # Mathieu equation in its stable region (RK4 error ~ 1e-7, as above).
    zeta = 0.1
    a = 0.5 * (mathieu_a(1, Q) + mathieu_b(2, Q))
    mono = _mathieu(n_steps=400)
    p = [a + zeta**2, zeta]
    forward, adjoint = mono.sensitivity(p), mono.adjoint_sensitivity(p)
    np.testing.assert_allclose(adjoint.exponents, forward.exponents, rtol=0, atol=1e-14)
    np.testing.assert_allclose(adjoint.gradients, forward.gradients, rtol=0, atol=1e-11)
    np.testing.assert_allclose(adjoint.real_gradients[:, 1], -1.0, atol=1e-5)
    # Selected rows only: the others are NaN, the selected ones unchanged.
    first = mono.adjoint_sensitivity(p, lambda eta, vectors: np.arange(eta.size) == 0)
    np.testing.assert_allclose(first.gradients[0], forward.gradients[0], atol=1e-11)
    assert np.all(np.isnan(first.gradients[1]))


def test_inner_map_chain_rule():
    # The same system with the parameters passed through a time-independent inner map
    # q = (exp(w0), exp(w1)): dRe(eta)/dw = dRe(eta)/dq * q (chain rule, closed form).
    zeta = 0.1
    a = 0.5 * (mathieu_a(1, Q) + mathieu_b(2, Q))
    w = ca.SX.sym("w", 2)
    inner = ca.Function("inner", [w], [ca.exp(w)])
    plain = _mathieu(n_steps=400)
    mapped = ParametricMonodromy(plain_fixed(), plain.a_param, np.pi, n_steps=400,
                                 inner=inner)
    q = np.array([a + zeta**2, zeta])
    ref = plain.sensitivity(q)
    for sens in (mapped.sensitivity(np.log(q)), mapped.adjoint_sensitivity(np.log(q))):
        np.testing.assert_allclose(sens.exponents, ref.exponents, atol=1e-14)
        np.testing.assert_allclose(sens.gradients, ref.gradients * q[None, :], atol=1e-11)


def plain_fixed(q=Q):
    return lambda t: np.array([[0.0, 1.0], [2 * q * np.cos(2 * t), 0.0]])


def test_adjoint_nonlinear_parameters():
    # A_param nonlinear in p: the adjoint's reverse-mode products come from CasADi's
    # jtimes at every node instead of a stored dA/dp; same derivative as forward mode.
    t, p = ca.SX.sym("t"), ca.SX.sym("p", 2)
    a_param = ca.Function("ap", [t, p], [ca.vertcat(
        ca.horzcat(0, 0), ca.horzcat(-ca.exp(p[0]) * (1 + 0.1 * ca.sin(2 * t)),
                                     -2 * p[1] ** 2))])
    mono = ParametricMonodromy(plain_fixed(), a_param, np.pi, n_steps=300)
    assert mono._jac_all is None  # the nonlinear path
    p0 = [np.log(1.2), 0.3]
    forward, adjoint = mono.sensitivity(p0), mono.adjoint_sensitivity(p0)
    np.testing.assert_allclose(adjoint.gradients, forward.gradients, rtol=0, atol=1e-11)


def _left_factor_system():
    # Rows 2, 3 of A_param are L M(t) with L = reshape(p, 2, 2) column-major (the
    # structure of an HHC gain times its demodulation and output matrices), coupled to
    # a damped plant block; complex exponents, so conjugate pairs occur.
    def a_fixed(t):
        return np.array([[-0.3, 1.0, 0.5, 0.0], [-4.0, -0.2, 0.0, 0.7],
                         [0.0, 0.0, -0.5, 0.0], [0.0, 0.0, 0.0, -0.4]])

    t, p = ca.SX.sym("t"), ca.SX.sym("p", 4)
    L = ca.reshape(p, 2, 2)
    M = ca.vertcat(ca.horzcat(ca.cos(t), 0.3, 0.1, 0), ca.horzcat(0.2, ca.sin(t), 0, -0.2))
    a_param = ca.Function("ap", [t, p], [ca.vertcat(ca.SX.zeros(2, 4), L @ M)])
    return ParametricMonodromy(a_fixed, a_param, 2 * np.pi, n_steps=300)


def test_adjoint_left_factor_path_equals_forward_and_stored_jacobian():
    # Three computations of the same derivative of the same RK4 product: forward
    # sensitivities, the adjoint contracted through the left factor M(t), and the
    # adjoint contracted through the stored sparse dA/dp; all exact, so they agree to
    # round-off.
    mono = _left_factor_system()
    assert mono._factor is not None  # the structure is detected
    p = np.array([-0.4, 0.3, -0.2, -0.5])
    forward, factored = mono.sensitivity(p), mono.adjoint_sensitivity(p)
    assert np.any(np.abs(forward.exponents.imag) > 1e-3)  # conjugate pairs are exercised
    mono._factor = None
    stored = mono.adjoint_sensitivity(p)
    scale = np.abs(forward.gradients).max()
    np.testing.assert_allclose(factored.gradients, forward.gradients, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(stored.gradients, forward.gradients, rtol=0, atol=1e-11 * scale)


def test_adjoint_selected_conjugate_member_alone():
    # Only the Im < 0 member of a pair selected: its gradient is the conjugate of the
    # marched member's, equal to the forward one; the unselected member stays NaN.
    mono = _left_factor_system()
    p = np.array([-0.4, 0.3, -0.2, -0.5])
    forward = mono.sensitivity(p)
    (i,) = np.flatnonzero(forward.exponents.imag < -1e-3)[:1]
    sens = mono.adjoint_sensitivity(p, lambda eta, vectors: np.arange(eta.size) == i)
    np.testing.assert_allclose(sens.gradients[i], forward.gradients[i], rtol=0,
                               atol=1e-11 * np.abs(forward.gradients).max())
    assert np.all(np.isnan(np.delete(sens.gradients, i, axis=0)))
