"""Benchmark: monodromy of a 40-state, 3-harmonic periodic system.

Ours (PeriodicSystem.floquet at its defaults: sixth-order Magnus, rtol 1e-9) against
what a user would otherwise write: scipy.integrate.solve_ivp(DOP853, rtol 1e-10,
atol 1e-12) on the 1600-dimensional matrix ODE Phi' = A(t) Phi, in the same run.

Accuracy (largest relative error of the multipliers) of both is measured against an
independent reference: DOP853 at rtol 1e-13, atol 1e-15 (a different algorithm from
ours), cross-checked against our Gauss-Legendre order-12 scheme at rtol 1e-12 (the
two references must agree to 1e-11, or the benchmark says so). Ours at rtol 1e-6 and
1e-11, ours at the loosest rtol that matches DOP853's accuracy, and Hill's method
(harmonics 12) are reported beside. Timings are the best of
several repeats (the machine is shared). Ends with one JSON line.
"""

from __future__ import annotations

import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from symrotor.periodic import PeriodicSystem


def rotor_like_system(n_modes=20, n_harmonics=3, period=0.07, seed=0, coupling=0.02):
    """Lightly damped modes 5..400 rad/s with periodic stiffness/damping coupling."""
    rng = np.random.default_rng(seed)
    n = 2 * n_modes
    wn = np.linspace(5.0, 400.0, n_modes)
    zeta = rng.uniform(0.005, 0.1, n_modes)
    A0 = np.zeros((n, n))
    for i in range(n_modes):
        A0[2 * i, 2 * i + 1] = 1.0
        A0[2 * i + 1, 2 * i] = -wn[i] ** 2
        A0[2 * i + 1, 2 * i + 1] = -2.0 * zeta[i] * wn[i]
    Ac, As = [], []
    for k in range(n_harmonics):
        for out in (Ac, As):
            M = np.zeros((n, n))
            M[1::2, 0::2] = coupling * rng.standard_normal((n_modes, n_modes)) \
                * wn[:, None] * wn[None, :] / (k + 1)
            M[1::2, 1::2] = coupling * rng.standard_normal((n_modes, n_modes)) \
                * np.sqrt(wn[:, None] * wn[None, :]) / (k + 1)
            out.append(M)
    return PeriodicSystem.from_trigonometric(A0, Ac, As, period=period)


def mult_error(mu, ref):
    """Largest relative error of multipliers matched to the nearest reference."""
    return float(max(np.min(np.abs(ref - m)) / abs(m) for m in mu))


def best_time(fun, repeat=3):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fun()
        times.append(time.perf_counter() - t0)
    return min(times), out


def scipy_monodromy(sys_, rtol, atol):
    """Phi(T) by solve_ivp(DOP853) on the vectorised matrix ODE; (Phi(T), nfev)."""
    n, T = sys_.n_states, sys_.period
    rhs = lambda t, y: (sys_.A(t) @ y.reshape(n, n)).ravel()
    sol = solve_ivp(rhs, (0.0, T), np.eye(n).ravel(), method="DOP853", rtol=rtol, atol=atol)
    return sol.y[:, -1].reshape(n, n), sol.nfev


def main():
    sys_ = rotor_like_system()
    n, T = sys_.n_states, sys_.period
    ref = np.linalg.eigvals(scipy_monodromy(sys_, 1e-13, 1e-15)[0])
    ref_gl = sys_.floquet(rtol=1e-12, order=12).multipliers
    ref_agreement = mult_error(ref_gl, ref)
    if ref_agreement > 1e-11:
        print(f"WARNING: the two references differ by {ref_agreement:.2e}")

    t_ours, ours = best_time(lambda: sys_.floquet(rtol=1e-9), repeat=7)

    def scipy_run():
        phi, nfev = scipy_monodromy(sys_, 1e-10, 1e-12)
        return np.linalg.eigvals(phi), nfev

    t_scipy, (mu_scipy, nfev) = best_time(scipy_run, repeat=3)
    t_loose, loose = best_time(lambda: sys_.floquet(rtol=1e-6), repeat=5)
    t_tight, tight = best_time(lambda: sys_.floquet(rtol=1e-11), repeat=5)
    t_hill, hill = best_time(lambda: sys_.floquet("hill", harmonics=12,
                                                  check_convergence=False), repeat=1)
    err_ours = mult_error(ours.multipliers, ref)
    err_scipy = mult_error(mu_scipy, ref)
    err_hill = mult_error(hill.multipliers, ref)
    print(f"system: {n} states, 3 harmonics, period {T} s, exponents "
          f"{ours.exponents.real.min():.3g}..{ours.exponents.real.max():.3g} 1/s")
    print(f"reference: DOP853 rtol 1e-13 (Gauss-Legendre 12 at rtol 1e-12 agrees to "
          f"{ref_agreement:.1e})")
    for label, t, res in (("1e-9 (default)", t_ours, ours), ("1e-6", t_loose, loose),
                          ("1e-11", t_tight, tight)):
        print(f"ours (Magnus 6, rtol {label}): {t:.4f} s, passes {res.info['steps_tried']}"
              f" steps, estimated error {res.info['error_estimate']:.1e}, max rel. "
              f"multiplier error {mult_error(res.multipliers, ref):.2e}")
    print(f"scipy DOP853 (rtol 1e-10, atol 1e-12): {t_scipy:.4f} s, {nfev} rhs evaluations, "
          f"max rel. multiplier error {err_scipy:.2e}")
    print(f"Hill (H = 12): {t_hill:.3f} s, max rel. multiplier error {err_hill:.2e}")
    # Matched accuracy: the loosest rtol at which ours is at least as accurate as DOP853.
    matched_rtol, t_matched = None, None
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9):
        t_r, res = best_time(lambda rtol=rtol: sys_.floquet(rtol=rtol), repeat=5)
        if mult_error(res.multipliers, ref) <= err_scipy:
            matched_rtol, t_matched = rtol, t_r
            print(f"matched accuracy: ours at rtol {rtol:g} ({t_r:.4f} s, error "
                  f"{mult_error(res.multipliers, ref):.1e}): {t_scipy / t_r:.1f}x DOP853")
            break
    accurate = "at least as accurate as" if err_ours <= err_scipy else "LESS accurate than"
    print(f"speed-up ours vs scipy: {t_scipy / t_ours:.1f}x (ours {accurate} DOP853 "
          f"here: {err_ours:.1e} vs {err_scipy:.1e}; target >= 3x)")
    print(json.dumps({"benchmark": "floquet", "n_states": n, "ours_s": round(t_ours, 4),
                      "scipy_dop853_s": round(t_scipy, 4), "hill_s": round(t_hill, 4),
                      "speedup_vs_scipy": round(t_scipy / t_ours, 2),
                      "ours_rel_err": err_ours, "scipy_rel_err": err_scipy,
                      "hill_rel_err": err_hill, "ours_n_steps": int(ours.n_steps),
                      "ours_steps_tried": list(ours.info["steps_tried"]),
                      "ours_error_estimate": ours.info["error_estimate"],
                      "ours_rtol_1e-11_s": round(t_tight, 4),
                      "ours_rtol_1e-11_rel_err": mult_error(tight.multipliers, ref),
                      "speedup_vs_scipy_at_rtol_1e-11": round(t_scipy / t_tight, 2),
                      "ours_matched_rtol": matched_rtol,
                      "speedup_at_matched_accuracy": (round(t_scipy / t_matched, 2)
                                                      if t_matched else None),
                      "reference_agreement": ref_agreement}))


if __name__ == "__main__":
    main()
