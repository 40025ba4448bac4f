"""Benchmark: exact Floquet-exponent gradient vs finite differences, and the tuner's time.

Plant: the helicopter linearized at 80 kts (fixed frame, IBC 3/4/5 rev inputs, a_z,
p_dot, q_dot outputs) when ``--helicopter`` is given (trim + linearization take a few
minutes on a cold cache), otherwise a synthetic plant of similar size (a 30-state
stable LTP system with 4/rev couplings), said in the output.

The gradients are those the tuner's epigraph rows need (every controller exponent,
a complex pair once, and the largest others), by the adjoint (eigenvector)
propagation. Baselines in the same run: what a user would otherwise do, central
finite differences of the same exponents in each of the 12 log-weights (24
monodromies), and the former forward sensitivities (all exponents, n_p matrix
marches). Printed: best CPU times, their ratios, the agreement of the gradients, and
one IPOPT tuning run (converged, feasible, margin). The last line is a JSON document
of the headline figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

# benchmarks/trim.py would shadow the trim package (which --helicopter's trim needs):
# drop this script's folder from the path
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]


def synthetic_plant(n_modes: int = 15, seed: int = 3):
    from symrotor.periodic import PeriodicSystem

    rng = np.random.default_rng(seed)
    omega = 44.4
    nx = 2 * n_modes
    freqs = rng.uniform(5, 300, n_modes)
    damp = rng.uniform(0.02, 0.3, n_modes)
    A0 = np.zeros((nx, nx))
    for k, (w, z) in enumerate(zip(freqs, damp, strict=True)):
        A0[2 * k, 2 * k + 1] = 1.0
        A0[2 * k + 1, 2 * k] = -w**2
        A0[2 * k + 1, 2 * k + 1] = -2 * z * w
    A4 = 0.05 * rng.standard_normal((nx, nx)) * (np.abs(A0) > 0)
    B0 = rng.standard_normal((nx, 6))
    C0 = rng.standard_normal((3, nx)) * 0.01
    D0 = rng.standard_normal((3, 6)) * 0.1

    def fun(t):
        c, s = np.cos(4 * omega * t), np.sin(4 * omega * t)
        return A0 + A4 * c, B0 * (1 + 0.3 * s), C0 * (1 + 0.2 * c), D0 * (1 + 0.5 * s)

    return PeriodicSystem.from_function(fun, 2 * np.pi / omega / 2, 32), omega


def helicopter_plant():
    from design.study import prepare_speed

    setup = prepare_speed(80.0)
    return setup.plant, np.asarray(setup.t_matrix.matrix), setup.model.rotor_speed


def best_cpu(fun, rounds: int = 3):
    """(best CPU time [s] over ``rounds`` calls, last output): CPU time is not inflated
    by waiting for a core on the shared machine."""
    best, out = np.inf, None
    for _ in range(rounds):
        c0 = time.process_time()
        out = fun()
        best = min(best, time.process_time() - c0)
    return best, out


def nearest(values, targets):
    """Index of the value nearest to each target (exponents tracked across a small step)."""
    return np.array([int(np.argmin(np.abs(values - t))) for t in targets])


def main(argv=None):
    from design.tuning import ClosedLoopEvaluator, closed_loop_case, tune

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--helicopter", action="store_true", help="use the 80 kts helicopter")
    ap.add_argument("--max-iter", type=int, default=100)
    args = ap.parse_args(argv)

    if args.helicopter:
        plant, T, omega = helicopter_plant()
        label = "helicopter, 80 kts"
    else:
        plant, omega = synthetic_plant()
        T = plant.t_matrix(harmonic=2, harmonics=8)  # 4/rev at period T_rev/2
        label = "synthetic 30-state LTP plant"
    n2, m2 = T.shape
    nz = n2 + m2
    case = closed_loop_case(plant, T, omega, 4, label, None, nz, 1.0)
    ev = ClosedLoopEvaluator([case], 0.5, 200.0)
    r0 = float(np.mean(np.diag(T.T @ T)))
    z = np.log(np.concatenate([np.ones(n2), np.full(m2, r0)]))
    mono = case.monodromy
    print(f"plant: {label}; closed loop {case.n_plant + case.n_ctrl} states, "
          f"{mono.n_steps} RK4 steps per period, {nz} parameters")

    # The tuner's rows: the controller exponents (a pair once) and the largest others.
    (n_other,) = [o for _, o in ev.row_counts(z)]
    select = ev._selector(0)
    t_adj, sens = best_cpu(lambda: mono.adjoint_sensitivity(z, select))
    t_fwd, sens_fwd = best_cpu(lambda: mono.sensitivity(z))
    mask = ev.controller_mask(sens, case)
    upper = sens.exponents.imag >= 0
    rows = np.concatenate([np.flatnonzero(mask & upper),
                           np.flatnonzero(~mask & upper)[:n_other]])
    grad = sens.real_gradients[rows]

    def fd_gradient():
        # h = 1e-5 in ln(weight): truncation ~ h^2 |d3 eta| ~ 1e-10, round-off
        # ~ eps |eta| / h ~ 1e-10, both far below the gradients compared.
        h = 1e-5
        out = np.empty((rows.size, nz))
        for k in range(nz):
            dz = np.zeros(nz)
            dz[k] = h
            plus, minus = mono.exponents(z + dz), mono.exponents(z - dz)
            targets = sens.exponents[rows]
            out[:, k] = (plus[nearest(plus, targets)].real
                         - minus[nearest(minus, targets)].real) / (2 * h)
        return out

    t_fd, fd = best_cpu(fd_gradient, 1)
    scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1e-300)
    rel = float(np.max(np.abs(fd - grad) / scale))
    rel_fwd = float(np.max(np.abs(sens_fwd.real_gradients[rows] - grad) / scale))
    print(f"gradients of {rows.size} exponents (the tuner's rows) in {nz} log-weights, "
          "best CPU time:")
    print(f"  adjoint (eigenvector propagation): {t_adj * 1e3:.1f} ms")
    print(f"  forward sensitivities (the former method): {t_fwd * 1e3:.1f} ms "
          f"({t_fwd / t_adj:.1f}x the adjoint; gradients agree to {rel_fwd:.1e})")
    print(f"  central differences ({2 * nz} monodromies): {t_fd * 1e3:.1f} ms; ratio "
          f"FD / adjoint = {t_fd / t_adj:.1f} (target 10); largest difference "
          f"{rel:.1e} of each row's largest entry")

    t0 = time.perf_counter()
    res = tune(plant, T, rotor_speed=omega, r0=np.full(m2, r0), max_iter=args.max_iter)
    t_opt = time.perf_counter() - t0
    print(f"tune: {t_opt:.1f} s, {res.iterations} iterations, {res.status}, converged "
          f"{res.converged}, feasible {res.feasible}: margin {res.margin_before:.4g} -> "
          f"{res.margin_after:.4g} 1/s")
    print(json.dumps({"benchmark": "tuning", "plant": label, "timing": "best CPU",
                      "adjoint_gradient_s": t_adj, "forward_gradient_s": t_fwd,
                      "fd_gradient_s": t_fd, "fd_over_adjoint": t_fd / t_adj,
                      "forward_over_adjoint": t_fwd / t_adj,
                      "gradient_rel_diff": rel, "optimizer_s": t_opt,
                      "iterations": res.iterations, "converged": res.converged,
                      "feasible": res.feasible, "margin_before": res.margin_before,
                      "margin_after": res.margin_after}))


if __name__ == "__main__":
    main()
