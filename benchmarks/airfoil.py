"""Benchmark: one airfoil-table lookup (c_l, c_d, c_m at an angle of attack and Mach).

The shipped table's interpolant (``load_airfoil().interpolants().coefficients``: a
periodic quintic B-spline in alpha, cubic in Mach, whose equally spaced alpha knots let
CasADi find the knot span by one multiplication, ``lookup_mode`` "exact") against
three others in the same run, all compiled to C (symrotor.core.compile) and evaluated
on the same random points:

- the same spline by its C kernel (symrotor.core.spline_kernel: what the compiled rates
  of symrotor.simulate call);

- the same spline with a binary search for the alpha span (what CasADi does by default
  for more than 100 knots);
- CasADi's own ``interpolant("bspline")`` on the alpha grid padded periodically by 12
  points (the construction this project used before: CasADi's bspline interpolant has
  repeated end knots, so it accepts no "exact" lookup).

Values of the three agree to round-off (printed). Run: ``.venv/bin/python
benchmarks/airfoil.py``. Ends with one JSON line.
"""

from __future__ import annotations

import json
import time

import casadi as ca
import numpy as np

from symrotor.core.compile import compiled, find_compiler, jit_enabled
from symrotor.core.graph import flat_function
from symrotor.physics.airfoil import (
    ALPHA_SPLINE_DEGREE,
    COEFFICIENTS,
    MACH_SPLINE_DEGREE,
    load_airfoil,
)

N_POINTS = 20000
REPEATS = 25
PAD = 12  # the former periodic padding of the alpha grid


def former_interpolant(table) -> ca.Function:
    """CasADi's bspline interpolant on the periodically padded alpha grid (former code)."""
    period = 2 * np.pi
    alpha = np.concatenate([table.alpha[-PAD - 1:-1] - period, table.alpha,
                            table.alpha[1:PAD + 1] + period])
    stacked = np.stack([getattr(table, k) for k in COEFFICIENTS], axis=-1)
    stacked = np.concatenate([stacked[-PAD - 1:-1], stacked, stacked[1:PAD + 1]])
    spline = ca.interpolant("former", "bspline", [alpha.tolist(), table.mach.tolist()],
                            stacked.transpose(2, 0, 1).ravel(order="F"))
    point = ca.MX.sym("point", 2)
    return ca.Function("former_table", [point], [spline(point)])


def binary_twin(table) -> ca.Function:
    """The shipped spline (same knots and coefficients) with a binary search in alpha."""
    spline = table.interpolants()
    bspline = ca.Function.bspline("binary_bspline", [k.tolist() for k in spline.knots],
                                  spline.spline_coefficients.ravel().tolist(),
                                  [ALPHA_SPLINE_DEGREE, MACH_SPLINE_DEGREE], 3,
                                  {"lookup_mode": ["binary", spline.lookup_modes[1]]})
    point = ca.MX.sym("point", 2)
    return ca.Function("binary_table", [point], [bspline(point)])


def kernel_twin(table) -> ca.Function | None:
    """The shipped interpolant flattened as the simulation's rates are, its spline call
    swapped for the C kernel (``flat_function(..., evaluation_kernels=True)``); None
    without a compiler (then there is no kernel to swap in)."""
    if find_compiler() is None or not jit_enabled():
        return None
    point = ca.MX.sym("point", 2)
    inner = table.interpolants().coefficients
    return flat_function("kernel_table", [point], [ca.vertcat(*inner(point[0], point[1]))],
                         evaluation_kernels=True)


def batch(fun: ca.Function, n: int) -> ca.Function:
    x = ca.MX.sym("x", 2, n)
    return compiled(ca.Function(f"{fun.name()}_batch{n}", [x], [fun.map(n)(x)]))


def times_per_point(funs: dict, x: np.ndarray) -> dict:
    """Best CPU time per point of each Function, the repeats interleaved (fair under load)."""
    best = {}
    for label, fun in funs.items():
        fun(x)  # warm up
        best[label] = np.inf
    for _ in range(REPEATS):
        for label, fun in funs.items():
            t0 = time.process_time()  # CPU time: less sensitive to other load than wall time
            fun(x)
            best[label] = min(best[label], time.process_time() - t0)
    return {label: t / x.shape[1] for label, t in best.items()}


def main():
    table = load_airfoil()
    rng = np.random.default_rng(0)
    x = np.vstack([rng.uniform(-np.pi, np.pi, N_POINTS), rng.uniform(0.0, 1.0, N_POINTS)])
    inner = table.interpolants().coefficients
    point = ca.MX.sym("point", 2)
    variants = {
        "shipped (periodic, exact lookup)": ca.Function(
            "shipped_table", [point], [ca.vertcat(*inner(point[0], point[1]))]),
        "same spline, binary search": binary_twin(table),
        "former interpolant (padded grid)": former_interpolant(table),
    }
    kernel = kernel_twin(table)
    if kernel is not None:
        variants["C kernel (simulation rates)"] = kernel
    batches = {label: batch(fun, N_POINTS) for label, fun in variants.items()}
    results = times_per_point(batches, x)
    values = {label: np.asarray(f(x)) for label, f in batches.items()}
    base = results["shipped (periodic, exact lookup)"]
    ref = values["shipped (periodic, exact lookup)"]
    print(f"{table!r}; {N_POINTS} random (alpha, Mach) points, compiled C, best of {REPEATS} "
          "interleaved repeats")
    for label, t in results.items():
        diff = np.abs(values[label] - ref).max()
        print(f"  {label:34s} {t * 1e9:7.1f} ns per lookup  ({t / base:.2f} x shipped; "
              f"max |value difference| {diff:.1e})")
    summary = {"benchmark": "airfoil", "table": table.name, "n_points": N_POINTS,
               "shipped_ns": base * 1e9,
               "binary_search_ns": results["same spline, binary search"] * 1e9,
               "former_interpolant_ns": results["former interpolant (padded grid)"] * 1e9,
               "binary_over_shipped": results["same spline, binary search"] / base,
               "former_over_shipped": results["former interpolant (padded grid)"] / base}
    if kernel is not None:
        summary["kernel_ns"] = results["C kernel (simulation rates)"] * 1e9
        summary["shipped_over_kernel"] = base / results["C kernel (simulation rates)"]
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
