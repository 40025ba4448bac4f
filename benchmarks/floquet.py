"""Benchmark: monodromy of two 40-state, 3-harmonic periodic systems.

Ours (PeriodicSystem.floquet at its defaults: sixth-order Magnus, rtol 1e-9) against
what a user would otherwise write: scipy.integrate.solve_ivp(DOP853, rtol 1e-10,
atol 1e-12) on the 1600-dimensional matrix ODE Phi' = A(t) Phi, in the same run, on

- "rotor-like": lightly damped modes 5..400 rad/s with periodic stiffness and damping
  couplings, period 0.07 s (a hard case: fast, lightly damped, non-normal);
- "easy": a random 40-state system, period 0.25 s, exponents well inside the stable
  half-plane (-13..-3 1/s), 3 harmonics of moderate size (few steps: the fixed cost of
  a call is about a third of it, and most of it below about 20 states, printed).

Accuracy (largest relative error of the multipliers) of both is measured against an
independent reference: DOP853 at rtol 1e-13, atol 1e-15 (a different algorithm from
ours), cross-checked against our Gauss-Legendre order-12 scheme at rtol 1e-12 (the
two references must agree to 1e-11, or the benchmark says so). Ours at rtol 1e-6 and
1e-11 and at the loosest rtol that matches DOP853's accuracy are reported beside, and
Hill's method (harmonics 12) once; the easy kind at 2..16 states shows the fixed cost of
a call and each contender's delivered accuracy. A long series (the rotor-like system with 383
harmonics, as many as the linearized helicopter carries) times the Magnus nodes
evaluated by FFT against the summed series. A monodromy result computes its modal data
(unfolded exponents, principal and state vectors) when first read: "ours" is the
analysis a caller after the multipliers pays (as DOP853's eigenvalues are), and the
default rtol is also timed with the modal data read once.

Timing: the machine is shared (2 cores, several agents), so every contender is run
in interleaved rounds (ours, DOP853, ours at other rtols, ...) and the best CPU time
of each over the rounds is kept (CPU time is not inflated by waiting for a core; ours
runs BLAS on one thread, DOP853's 40x40 products are below OpenBLAS's threading
threshold). Wall times of the same best rounds are printed beside. Ends with one JSON
line.
"""

from __future__ import annotations

import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from symrotor.periodic import PeriodicSystem

RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
ROUNDS = 7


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


def easy_system(n=40, n_harmonics=3, period=0.25, seed=1):
    """Random dense A0 (eigenvalues in a disk of radius 5 about -8 1/s) and harmonics.

    The k-th harmonic's entries are N(0, (2 / (k sqrt(n)))^2), so its spectral norm is
    about 4 / k 1/s: a genuinely periodic system that stays well damped.
    """
    rng = np.random.default_rng(seed)
    A0 = 5.0 * rng.standard_normal((n, n)) / np.sqrt(n) - 8.0 * np.eye(n)
    Ac = [2.0 * rng.standard_normal((n, n)) / np.sqrt(n) / (k + 1) for k in range(n_harmonics)]
    As = [2.0 * rng.standard_normal((n, n)) / np.sqrt(n) / (k + 1) for k in range(n_harmonics)]
    return PeriodicSystem.from_trigonometric(A0, Ac, As, period=period)


def mult_error(mu, ref):
    """Largest relative error of multipliers matched to the nearest reference."""
    return float(max(np.min(np.abs(ref - m)) / abs(m) for m in mu))


def scipy_monodromy(sys_, rtol, atol):
    """Phi(T) by solve_ivp(DOP853) on the vectorised matrix ODE; (Phi(T), nfev)."""
    n, T = sys_.n_states, sys_.period
    rhs = lambda t, y: (sys_.A(t) @ y.reshape(n, n)).ravel()
    sol = solve_ivp(rhs, (0.0, T), np.eye(n).ravel(), method="DOP853", rtol=rtol, atol=atol)
    return sol.y[:, -1].reshape(n, n), sol.nfev


def interleaved(contenders: dict, rounds: int) -> dict:
    """{name: (best CPU s, wall s of that round, last output)} over interleaved rounds."""
    best = {}
    for _ in range(rounds):
        for name, fun in contenders.items():
            c0, w0 = time.process_time(), time.perf_counter()
            out = fun()
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            if name not in best or cpu < best[name][0]:
                best[name] = (cpu, wall, out)
    return best


def run_system(label: str, sys_) -> dict:
    n, T = sys_.n_states, sys_.period
    ref = np.linalg.eigvals(scipy_monodromy(sys_, 1e-13, 1e-15)[0])
    ref_gl = sys_.floquet(rtol=1e-12, order=12).multipliers
    ref_agreement = mult_error(ref_gl, ref)
    if ref_agreement > 1e-11:
        print(f"WARNING: the two references differ by {ref_agreement:.2e}")

    def scipy_run():
        phi, nfev = scipy_monodromy(sys_, 1e-10, 1e-12)
        return np.linalg.eigvals(phi), nfev

    def with_modal_data():
        res = sys_.floquet()
        res.unfolded_exponents  # noqa: B018 (computes the deferred modal data)
        return res

    contenders = {"scipy": scipy_run}
    contenders.update({rtol: (lambda rtol=rtol: sys_.floquet(rtol=rtol)) for rtol in RTOLS})
    contenders["modal"] = with_modal_data
    best = interleaved(contenders, ROUNDS)
    t_scipy, w_scipy, (mu_scipy, nfev) = best["scipy"]
    err_scipy = mult_error(mu_scipy, ref)
    t_ours, w_ours, ours = best[1e-9]
    err_ours = mult_error(ours.multipliers, ref)
    print(f"\n{label}: {n} states, 3 harmonics, period {T} s, exponents "
          f"{ours.exponents.real.min():.3g}..{ours.exponents.real.max():.3g} 1/s")
    print(f"  reference: DOP853 rtol 1e-13 (Gauss-Legendre 12 at rtol 1e-12 agrees to "
          f"{ref_agreement:.1e})")
    print(f"  scipy DOP853 (rtol 1e-10, atol 1e-12): {1e3 * t_scipy:.1f} ms CPU "
          f"({1e3 * w_scipy:.1f} ms wall), {nfev} rhs evaluations, max rel. multiplier "
          f"error {err_scipy:.2e}")
    matched = None
    for rtol in RTOLS:
        t, w, res = best[rtol]
        err = mult_error(res.multipliers, ref)
        if matched is None and err <= err_scipy:
            matched = rtol
        kind = "extrapolated" if res.info["extrapolated"] else "finest pass"
        print(f"  ours rtol {rtol:g}{' (default)' if rtol == 1e-9 else ''}: "
              f"{1e3 * t:.2f} ms CPU ({1e3 * w:.2f} ms wall), passes "
              f"{res.info['steps_tried']}, returned {kind}, estimated error "
              f"{res.info['error_estimate']:.1e}, actual {err:.1e} ({err / rtol:.2g} rtol), "
              f"{t_scipy / t:.1f}x DOP853")
    t_modal = best["modal"][0]
    print(f"  default rtol with the modal data read (unfolded exponents, computed on first "
          f"access): {1e3 * t_modal:.2f} ms CPU, {t_scipy / t_modal:.1f}x DOP853")
    accurate = "at least as accurate as" if err_ours <= err_scipy else "LESS accurate than"
    print(f"  default rtol: {t_scipy / t_ours:.1f}x faster than DOP853 (ours {accurate} "
          f"DOP853: {err_ours:.1e} vs {err_scipy:.1e}; target >= 5x)")
    t_matched = best[matched][0] if matched is not None else None
    if matched is not None:
        print(f"  matched accuracy: ours at rtol {matched:g} "
              f"({mult_error(best[matched][2].multipliers, ref):.1e} <= {err_scipy:.1e}): "
              f"{t_scipy / t_matched:.1f}x faster than DOP853")
    return {"n_states": n, "period_s": T, "ours_cpu_s": round(t_ours, 5),
            "ours_wall_s": round(w_ours, 5), "ours_with_modal_data_cpu_s": round(t_modal, 5),
            "scipy_dop853_cpu_s": round(t_scipy, 5),
            "speedup_vs_scipy": round(t_scipy / t_ours, 2), "ours_rel_err": err_ours,
            "scipy_rel_err": err_scipy, "ours_n_steps": int(ours.n_steps),
            "ours_steps_tried": list(ours.info["steps_tried"]),
            "ours_error_estimate": ours.info["error_estimate"],
            "delivered_over_rtol": {f"{r:g}": mult_error(best[r][2].multipliers, ref) / r
                                    for r in RTOLS},
            "ours_matched_rtol": matched,
            "speedup_at_matched_accuracy": (round(t_scipy / t_matched, 2)
                                            if t_matched else None),
            "reference_agreement": ref_agreement}


LONG_HARMONICS = 383  # as many as the linearized default helicopter carries at 80 kt
LONG_ROUNDS = 3


def run_long_series() -> dict:
    """A long Fourier series: the rotor-like system with 383 harmonics, its Magnus nodes
    evaluated by FFT (the default above FFT_MIN_TERMS terms) against the summed series,
    interleaved rounds, same passes; multipliers compared."""
    from symrotor.periodic import _magnus

    sys_ = rotor_like_system(n_harmonics=LONG_HARMONICS)
    default = _magnus.FFT_MIN_TERMS

    def with_threshold(threshold):
        def run():
            _magnus.FFT_MIN_TERMS = threshold
            try:
                return sys_.floquet()
            finally:
                _magnus.FFT_MIN_TERMS = default
        return run

    best = interleaved({"fft": with_threshold(default), "summed": with_threshold(10**9)},
                       LONG_ROUNDS)
    (t_fft, _, fft), (t_sum, _, summed) = best["fft"], best["summed"]
    agreement = mult_error(fft.multipliers, summed.multipliers)
    print(f"\nlong series ({sys_.n_states} states, {LONG_HARMONICS} harmonics, passes "
          f"{fft.info['steps_tried']}): node values by FFT {1e3 * t_fft:.0f} ms CPU, "
          f"summed series {1e3 * t_sum:.0f} ms ({t_sum / t_fft:.1f}x), multipliers equal "
          f"to {agreement:.1e}, best of {LONG_ROUNDS} interleaved rounds")
    return {"long_series_harmonics": LONG_HARMONICS, "long_series_fft_cpu_s": round(t_fft, 4),
            "long_series_summed_cpu_s": round(t_sum, 4),
            "long_series_fft_speedup": round(t_sum / t_fft, 2),
            "long_series_multiplier_agreement": agreement,
            "long_series_steps_tried": list(fft.info["steps_tried"])}


SIZES = (2, 4, 8, 16, 40)


def passes_share(sys_, runs: int = 5) -> float:
    """Fraction of a default call's CPU time spent in its Magnus passes (the step
    propagators and their products), the rest being the call's fixed cost (balancing,
    norms, eigen-data, estimates); best of ``runs``."""
    from symrotor.periodic import _magnus

    original = _magnus.segment_transitions
    spent = [0.0]

    def timed(*args, **kwargs):
        t0 = time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            spent[0] += time.process_time() - t0

    shares = []
    _magnus.segment_transitions = timed
    try:
        for _ in range(runs):
            spent[0] = 0.0
            t0 = time.process_time()
            sys_.floquet()
            shares.append(spent[0] / (time.process_time() - t0))
    finally:
        _magnus.segment_transitions = original
    return max(shares)


def run_sizes() -> dict:
    """The easy system's kind at fewer states: is a call's fixed cost (balancing, norms,
    the eigenproblem) small beside the passes, and how accurate is each contender?

    Ours at the default rtol and at rtol 1e-11, DOP853 as above, interleaved rounds; the
    errors against DOP853 at rtol 1e-13. DOP853 at rtol 1e-10 delivers ~1e-12 here
    (its step control is local), ours follows rtol (0.1..1 rtol, the error control's
    design), so "as fast at equal accuracy" compares ours at 1e-11 with it.
    """
    print("\nsmaller systems of the easy kind (default rtol 1e-9 and 1e-11 vs DOP853 rtol "
          "1e-10):")
    out = {}
    for n in SIZES:
        sys_ = easy_system(n=n)
        ref = np.linalg.eigvals(scipy_monodromy(sys_, 1e-13, 1e-15)[0])
        best = interleaved({"scipy": lambda sys_=sys_: np.linalg.eigvals(
                                scipy_monodromy(sys_, 1e-10, 1e-12)[0]),
                            "default": lambda sys_=sys_: sys_.floquet(),
                            "tight": lambda sys_=sys_: sys_.floquet(rtol=1e-11)}, ROUNDS)
        t_s, t_d, t_t = (best[k][0] for k in ("scipy", "default", "tight"))
        share = passes_share(sys_)
        e_s = mult_error(best["scipy"][2], ref)
        e_d, e_t = (mult_error(best[k][2].multipliers, ref) for k in ("default", "tight"))
        print(f"  {n:2d} states: DOP853 {1e3 * t_s:.2f} ms (error {e_s:.1e}); ours "
              f"{1e3 * t_d:.2f} ms ({e_d:.1e}, {t_s / t_d:.1f}x), at rtol 1e-11 "
              f"{1e3 * t_t:.2f} ms ({e_t:.1e}, {t_s / t_t:.1f}x); passes {100 * share:.0f} % "
              f"of a default call")
        out[str(n)] = {"scipy_dop853_cpu_s": round(t_s, 5), "scipy_rel_err": e_s,
                       "ours_cpu_s": round(t_d, 5), "ours_rel_err": e_d,
                       "speedup_vs_scipy": round(t_s / t_d, 2),
                       "ours_rtol_1e-11_cpu_s": round(t_t, 5),
                       "ours_rtol_1e-11_rel_err": e_t,
                       "speedup_at_rtol_1e-11": round(t_s / t_t, 2),
                       "passes_share_of_default_call": round(share, 3)}
    return {"sizes": out}


def main():
    print(f"timings: best CPU time of {ROUNDS} interleaved rounds per contender "
          "(shared machine)")
    results = {"rotor_like": run_system("rotor-like", rotor_like_system()),
               "easy": run_system("easy", easy_system())}
    long_series = run_long_series()
    sizes = run_sizes()
    sys_ = rotor_like_system()
    t0 = time.process_time()
    hill = sys_.floquet("hill", harmonics=12, check_convergence=False)
    t_hill = time.process_time() - t0
    ref = np.linalg.eigvals(scipy_monodromy(sys_, 1e-13, 1e-15)[0])
    print(f"\nHill (H = 12) on the rotor-like system: {t_hill:.2f} s CPU, max rel. multiplier "
          f"error {mult_error(hill.multipliers, ref):.2e}")
    ratios = {k: r["speedup_vs_scipy"] for k, r in results.items()}
    print(f"speed-up vs DOP853 at the default rtol: rotor-like {ratios['rotor_like']}x, "
          f"easy {ratios['easy']}x (target >= 5x on both)")
    print(json.dumps({"benchmark": "floquet", "timing": "best CPU of interleaved rounds",
                      **{f"{k}_{key}": v for k, r in results.items() for key, v in r.items()},
                      "hill_cpu_s": round(t_hill, 4), **long_series, **sizes}))


if __name__ == "__main__":
    main()
