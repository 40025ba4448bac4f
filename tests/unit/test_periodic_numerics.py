"""Kernels of the monodromy: Taylor exponential, Magnus order, multiplier sensitivities.

References: closed-form exponentials (rotations, Jordan blocks) and scipy.linalg.expm;
the closed-form monodromy exp(B T) of a rotating-frame system (see
tests/validation/test_floquet_error_control.py); eigenvalues of perturbed matrices
(first-order perturbation theory, checked against the exact change).
"""


import numpy as np
import pytest
from scipy.linalg import expm

from symrotor.periodic import _magnus as mg
from symrotor.periodic import _numerics as num

EPS = np.finfo(float).eps


@pytest.mark.parametrize("scale", [0.01, 0.3, 1.0, 2.0])
def test_taylor_exponential_against_scipy(scale):
    # Truncation bounded by tol (absolute, 1-norm); evaluation round-off ~ eps times
    # the sum of the terms' norms, <= exp(||X||) ~ 10 here: 1e3 eps allowed.
    rng = np.random.default_rng(0)
    X = scale * rng.standard_normal((4, 5, 5)) / np.sqrt(5)
    tol = 1e-14
    E = mg.expm_taylor(X, tol)
    for Xi, Ei in zip(X, E, strict=True):
        assert np.linalg.norm(Ei - expm(Xi), 1) <= tol + 1e3 * EPS * np.linalg.norm(expm(Xi), 1)


def test_taylor_exponential_with_squaring_closed_forms():
    # Rotation generator theta J (exp = rotation by theta) and a Jordan block
    # [[a, b], [0, a]] (exp = e^a [[1, b], [0, 1]]); ||X|| ~ 40 forces scaling and
    # squaring (degree 20 alone would need alpha < ~7). s ~ 4 squarings amplify the
    # relative rounding error ~ 2^s: 1e3 eps allowed.
    theta, a, b = 40.0, -3.0, 30.0
    X = np.array([[[0.0, -theta], [theta, 0.0]], [[a, b], [0.0, a]]])
    E = mg.expm_taylor(X, 1e-15)
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    jordan = np.exp(a) * np.array([[1.0, b], [0.0, 1.0]])
    np.testing.assert_allclose(E[0], rot, atol=1e3 * EPS)
    np.testing.assert_allclose(E[1], jordan, atol=1e3 * EPS * np.abs(jordan).max())


def test_magnus_scheme_is_sixth_order(rotating_frame_system):
    # Multiplier error against the closed form exp(lambda T): halving h divides it by
    # 2^6 = 64 in the asymptotic regime; the next term (h^8) changes the ratio by
    # ~ 2^-2 relative at these step counts, so 64 / 1.5 .. 64 * 1.5.
    sys_, exact = rotating_frame_system()
    M0, Mc, Ms = sys_.trigonometric("A")
    coefficients = mg.trig_basis_coefficients(M0, Mc, Ms)
    errors = []
    for n_steps in (200, 400):
        phi = mg.segment_transitions(coefficients, sys_.omega, Mc.shape[0], sys_.period,
                                     n_steps, 1, 1e-17)[0]
        mu = np.linalg.eigvals(phi)
        errors.append(max(np.min(np.abs(exact - m)) / abs(m) for m in mu))
    assert 64 / 1.5 < errors[0] / errors[1] < 64 * 1.5


def _matched_rel_change(mu0, mu1):
    return np.array([np.min(np.abs(mu1 - m)) / abs(m) for m in mu0])


@pytest.mark.parametrize("m", [1, 2, 3])
def test_first_order_multiplier_changes(m):
    # Perturbation of size delta = 1e-7 relative: the first-order estimate differs from
    # the exact change by O(delta^2 kappa^2) ~ 1e-14 absolute here, i.e. 1e-4 relative
    # of changes ~ 1e-7.
    rng = np.random.default_rng(5 + m)
    n = 4
    segments = np.eye(n) + 0.4 * rng.standard_normal((m, n, n))
    delta = 1e-7 * rng.standard_normal((m, n, n))
    eig = num.lifted_eig(segments, 1e-9, perturbation=delta)
    mu = np.exp(eig.log_abs + 1j * eig.angle)
    product = np.linalg.multi_dot(list(segments[::-1])) if m > 1 else segments[0]
    perturbed = (np.linalg.multi_dot(list((segments + delta)[::-1])) if m > 1
                 else segments[0] + delta[0])
    np.testing.assert_allclose(np.sort(np.abs(mu)), np.sort(np.abs(np.linalg.eigvals(product))),
                               rtol=1e-12)
    exact_change = _matched_rel_change(mu, np.linalg.eigvals(perturbed))
    np.testing.assert_allclose(eig.rel_change, exact_change, rtol=1e-4, atol=1e-15)


def test_first_order_change_of_a_defective_matrix_is_infinite_or_large():
    # A Jordan block has no eigenvector basis: the first-order estimate must not claim
    # a small change (the real change is ~ sqrt(delta)).
    J = np.array([[[1.0, 1.0], [0.0, 1.0]]])
    eig = num.lifted_eig(J, 1e-9, perturbation=np.full((1, 2, 2), 1e-10))
    assert np.all(eig.rel_change > 1e-6)


@pytest.mark.parametrize("size", [1e-8, 1e-5])
def test_refined_eigen_data_match_the_eigensolver(size):
    # Eigen-data of A + dA from those of A by perturbation theory, against LAPACK on
    # A + dA (a second algorithm). Accepted only when the eigenpair residuals in the
    # near-diagonal basis are <= tol; that bounds the relative eigenvalue error (B's
    # eigenvalues are conditioned ~1, the transformation back adds eps cond(W)).
    # The vectors' error is the residual over the relative gap (>= 1e-2 here).
    rng = np.random.default_rng(11)
    n = 12
    A = rng.standard_normal((n, n)) / np.sqrt(n) + np.diag(np.linspace(-3.0, 3.0, n))
    dA = size * rng.standard_normal((n, n))
    basis = num.lifted_eig(A[None], 1e-9, perturbation=(dA[None],))
    tol = 1e-12
    ref = num.refined_eig(A + dA, basis, 1e-9, (dA[None],), tol)
    assert ref is not None
    lam, V = np.linalg.eig(A + dA)
    mu = np.exp(ref.log_abs + 1j * ref.angle)
    cond = np.linalg.cond(basis.right)
    assert max(_matched_rel_change(mu, lam)) <= tol + 1e3 * EPS * cond
    # Real matrix: real eigenvalues stay exactly real, pairs exactly conjugate.
    assert sorted(np.round(mu.imag, 12)) == sorted(np.round(-mu.imag, 12))
    for i, m in enumerate(mu):
        j = int(np.argmin(np.abs(lam - m)))
        v = V[:, j] * np.vdot(V[:, j], ref.vectors[:, i])
        v /= abs(np.vdot(V[:, j], ref.vectors[:, i]))
        assert np.linalg.norm(v - ref.vectors[:, i]) <= 1e-9


def test_refinement_declines_close_eigenvalues():
    # Two eigenvalues 1e-9 apart and a perturbation 1e-6 that mixes them: perturbation
    # theory does not apply, the eigensolver must run (None).
    A = np.diag([1.0, 1.0 + 1e-9, 2.0])
    dA = 1e-6 * np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    basis = num.lifted_eig(A[None], 1e-9, perturbation=(dA[None],))
    assert num.refined_eig(A + dA, basis, 1e-9, (dA[None],), 1e-12) is None


def _long_series(n=5, K=40, seed=3):
    rng = np.random.default_rng(seed)
    k = np.arange(1, K + 1)[:, None, None]
    M0 = rng.standard_normal((n, n)) - 3.0 * np.eye(n)
    return M0, rng.standard_normal((K, n, n)) / k**2, rng.standard_normal((K, n, n)) / k**2


@pytest.mark.parametrize("n_steps", [7, 40, 81, 200])
def test_node_values_by_fft_equal_the_summed_series(n_steps):
    """The FFT evaluation folds the series onto the grid (n_steps < 2K + 1 aliases
    several harmonics onto one bin): against summing cos/sin at every node, for the
    Magnus nodes and the four Gauss-Legendre nodes of order 8."""
    M0, Mc, Ms = _long_series()
    K, n = Mc.shape[0], M0.shape[0]
    coefficients = mg.trig_basis_coefficients(M0, Mc, Ms)
    period = 0.3
    h = period / n_steps
    for fractions in (mg.NODES, num.gauss_legendre_tableau(4)[2]):
        ours = mg.node_values_fft(mg.complex_series(coefficients, K), n_steps, fractions)
        times = h * (np.arange(n_steps)[:, None] + fractions[None, :])
        summed = (mg._basis(times.ravel(), 2 * np.pi / period, K) @ coefficients)
        summed = summed.reshape(n_steps, fractions.size, n * n).transpose(1, 0, 2)
        np.testing.assert_allclose(ours, summed, rtol=0,
                                   atol=1e2 * EPS * np.abs(coefficients).sum(axis=0).max())


@pytest.mark.parametrize("order", [None, 8])
def test_floquet_with_fft_nodes_equals_the_summed_series(order, monkeypatch):
    """A 40-harmonic system: the monodromy from FFT node values (the default for series
    of more than FFT_MIN_TERMS terms) and from the summed series give the same
    multipliers to round-off, with the same passes (Magnus-6 and Gauss-Legendre 8)."""
    from symrotor.periodic import PeriodicSystem

    M0, Mc, Ms = _long_series()
    assert 2 * Mc.shape[0] + 1 > mg.FFT_MIN_TERMS
    system = PeriodicSystem.from_trigonometric(M0, list(Mc), list(Ms), period=0.3)
    fft = system.floquet(order=order)
    monkeypatch.setattr(mg, "FFT_MIN_TERMS", 10**9)
    summed = system.floquet(order=order)
    assert fft.info["steps_tried"] == summed.info["steps_tried"]
    np.testing.assert_allclose(np.sort_complex(fft.multipliers),
                               np.sort_complex(summed.multipliers), rtol=1e-12, atol=0)


def test_fft_nodes_only_where_they_fit():
    # 3 nodes x 1000 steps x 40^2 entries x 16 B = 77 MB fits 2^27 B; 10^4 steps do not
    assert mg.fft_pays(383, 1000, 40)
    assert not mg.fft_pays(383, 10_000, 40)
    assert not mg.fft_pays(3, 1000, 40)  # a short series: summed directly
