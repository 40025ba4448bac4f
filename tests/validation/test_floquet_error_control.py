"""Step control of the monodromy: achieved accuracy against a closed-form monodromy.

Reference. For constant B and a rotation R(t) = exp(J k w t) (2x2 blocks, k turns per
period, R(0) = R(T) = I), z = R(t)^-1 x turns x' = B x into z' = A(t) z with
A(t) = R^T (B R - R'), a genuinely periodic A(t) (harmonics 0 and 2k) whose monodromy
is R(T)^-1 exp(B T) R(0) = exp(B T): the multipliers are exactly exp(lambda_i(B) T).

Tolerance. The step control accepts when its first-order estimate of the relative
error of the multipliers of the finer of two step counts is <= rtol, and returns the
Richardson-extrapolated (more accurate) result. The estimate is asymptotic: the next
term of the error expansion (two orders higher for these symmetric schemes, with the
step ratio 2: a relative correction ~ 2^-2 = 25 %) and the extrapolation step itself
(at most the estimate) bound the achieved error by 2 rtol. The multipliers here are
well conditioned (eigenvector matrix of condition ~ 10) and far above round-off.
"""

import warnings

import numpy as np
import pytest

from symrotor.periodic import FloquetAccuracyWarning, PeriodicSystem

RTOLS = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11]
EIGENVALUES = np.array([-0.3 + 8j, -0.3 - 8j, -1.0 + 15j, -1.0 - 15j, 0.2, -2.5])  # [1/s]


def _rotating_frame_system(turns=2, period=1.0):
    rng = np.random.default_rng(12)
    n = EIGENVALUES.size
    w = 2 * np.pi / period
    D = np.zeros((n, n))
    for b, lam in enumerate(EIGENVALUES[[0, 2]]):
        D[2 * b:2 * b + 2, 2 * b:2 * b + 2] = [[lam.real, lam.imag], [-lam.imag, lam.real]]
    D[4, 4], D[5, 5] = EIGENVALUES[4].real, EIGENVALUES[5].real
    V = rng.standard_normal((n, n)) + 2 * np.eye(n)
    B = V @ D @ np.linalg.inv(V)

    def A(t):
        c, s = np.cos(turns * w * t), np.sin(turns * w * t)
        R, dR = np.zeros((n, n)), np.zeros((n, n))
        for b in range(n // 2):
            R[2 * b:2 * b + 2, 2 * b:2 * b + 2] = [[c, -s], [s, c]]
            dR[2 * b:2 * b + 2, 2 * b:2 * b + 2] = turns * w * np.array([[-s, -c], [c, -s]])
        return R.T @ (B @ R - dR)

    # 32 samples resolve the harmonics 0..2k = 4 exactly (FFT, trimmed at round-off).
    return PeriodicSystem.from_function(A, period, 32), np.exp(EIGENVALUES * period)


def _max_rel_error(mu, ref):
    # Each computed multiplier against the nearest exact one (they are well separated).
    return max(np.min(np.abs(ref - m)) / abs(m) for m in mu)


@pytest.mark.parametrize("order", [None, 8])
def test_achieved_error_follows_rtol(order):
    sys_, exact = _rotating_frame_system()
    assert sys_.n_harmonics == 4
    steps = []
    for rtol in RTOLS:
        with warnings.catch_warnings():
            warnings.simplefilter("error", FloquetAccuracyWarning)
            res = sys_.floquet(rtol=rtol, order=order)
        assert res.info["converged"] and res.info["error_estimate"] <= rtol
        assert _max_rel_error(res.multipliers, exact) <= 2 * rtol, rtol
        steps.append(res.n_steps)
        assert res.info["steps_tried"][-1] == res.n_steps
    # The work grows as rtol tightens: error ~ h^p, so 1e5 in rtol needs (1e5)^(1/p)
    # times the steps (p = 6 or 8: x6.8 or x4.2); the counts only ever grow.
    assert steps == sorted(steps)
    p = sys_.floquet(order=order).info["order"]
    assert steps[-1] / steps[0] > 0.5 * 1e5 ** (1 / p)


def test_step_limit_warns_and_reports():
    # max_steps = 80 leaves one pair, 40 and 80 steps: far from rtol = 1e-11 but in the
    # asymptotic regime (error ratio ~ 2^6 between the counts), so the reported
    # estimate of the (then not extrapolated) result is right to the next-order
    # correction (~25 %, factor 2 allowed).
    sys_, exact = _rotating_frame_system()
    with pytest.warns(FloquetAccuracyWarning, match="max_steps"):
        res = sys_.floquet(rtol=1e-11, max_steps=80)
    assert not res.info["converged"] and not res.info["extrapolated"]
    assert res.n_steps == 80 and res.info["steps_tried"] == [40, 80]
    achieved = _max_rel_error(res.multipliers, exact)
    assert 0.5 * achieved <= res.info["error_estimate"] <= 2 * achieved


def test_magnus_and_gauss_legendre_agree_on_the_rotor_like_problem():
    # Independent schemes (explicit exponential Magnus vs implicit collocation) on a
    # lightly damped 12-state system with 3 harmonics: agree to their rtol 1e-10.
    rng = np.random.default_rng(3)
    n_modes, T = 6, 0.07
    wn = np.linspace(20.0, 400.0, n_modes)
    n = 2 * n_modes
    A0 = np.zeros((n, n))
    for i, w_i in enumerate(wn):
        A0[2 * i, 2 * i + 1] = 1.0
        A0[2 * i + 1, 2 * i], A0[2 * i + 1, 2 * i + 1] = -w_i**2, -0.04 * w_i
    Ac, As = [], []
    for k in range(3):
        for out in (Ac, As):
            M = np.zeros((n, n))
            M[1::2, 0::2] = 0.05 * rng.standard_normal((n_modes, n_modes)) * np.outer(wn, wn)
            out.append(M / (k + 1))
    sys_ = PeriodicSystem.from_trigonometric(A0, Ac, As, period=T)
    magnus = sys_.floquet(rtol=1e-10)
    gauss = sys_.floquet(rtol=1e-10, order=10)
    assert magnus.info["scheme"] == "magnus" and gauss.info["scheme"] == "gauss-legendre"
    assert _max_rel_error(magnus.multipliers, gauss.multipliers) < 4e-10
