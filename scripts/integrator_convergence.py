#!/usr/bin/env python
"""How the fixed-step integrators of ``symrotor.simulate`` converge on the helicopter.

For each case (flight speed and configuration) this trims the default helicopter,
starts from the trimmed state at azimuth 0 with a small kick (pitch rate +0.02 rad/s,
heave +0.5 m/s; the inputs stay at trim, so the right-hand side has no input kink),
flies 2 s and reports the largest state difference, once per revolution, from RK4 at
1152 steps per revolution (RK4's error falls as h^4: the reference is better than
RK4 at 144 by 8^4 = 4096x), as a fraction of the largest state, for RK4 at 72 and 144,
DOP853 (``method="dop853"``, 12 stages a step) at several step counts and the
Adams-Bashforth-Moulton pair (``method="adams"``, two evaluations a step) at 84, 96
and 144; the default helicopter also at 30, 110 and 140 kt.

It also reports where the innermost aerodynamic station meets the reverse-flow
region: its radius r0/R, the advance ratio mu (at psi = 270 deg the tangential speed
of the station is about Omega R (r0/R - mu)), and the smallest local Mach number the
station sees over the trimmed revolution (``section_flow``). The cases show that the
erratic, low-order convergence of DOP853 at 80 kt comes from that station: at
mu = 0.19 it passes within a few m/s of the reverse-flow boundary, where its angle of
attack sweeps to -35 deg and back (through the table's negative stall) within a few
tens of degrees of azimuth; with the station further out (root cutout 0.3) or at
50 kt, the same scheme converges regularly and far below RK4's error.

Run ``python scripts/integrator_convergence.py [--out FILE.json] [--quick]``; each
configuration is a model of its own (compiled once, cached). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

FLIGHT_SECONDS = 2.0
REFERENCE_STEPS = 1152
RK4_STEPS = (72, 144)
DOP853_STEPS = (12, 16, 20, 24, 32, 48, 64)
ADAMS_STEPS = (84, 96, 144)
KICK = {"q": 0.02, "w": 0.5}  # [rad/s], [m/s] added to the trimmed state

CASES = (
    ("default, 80 kt", {}, 80.0),
    ("default, 50 kt", {}, 50.0),
    ("root cutout 0.3 (default 0.2), 80 kt", {"rotor": {"root_cutout": 0.3}}, 80.0),
    ("former table (smooth stall), 80 kt", {"rotor": {"airfoil": "naca23012_simple"}}, 80.0),
    ("default, 30 kt", {}, 30.0),
    ("default, 110 kt", {}, 110.0),
    ("default, 140 kt", {}, 140.0),
)


def _errors(model, x0, inputs, runs) -> dict:
    from symrotor.dynamics.simulation import simulate

    ref = simulate(model, x0, FLIGHT_SECONDS, inputs, method="rk4",
                   steps_per_rev=REFERENCE_STEPS, progress=False).states[::REFERENCE_STEPS]
    scale = np.max(np.abs(ref))
    out = {}
    for method, n in runs:
        states = simulate(model, x0, FLIGHT_SECONDS, inputs, method=method, steps_per_rev=n,
                          progress=False).states[::n]
        k = min(len(states), len(ref))
        out[f"{method}@{n}"] = float(np.max(np.abs(states[:k] - ref[:k])) / scale)
    return out


def _innermost_station(model, point) -> dict:
    """r0/R, mu and the innermost station's smallest Mach number over the revolution."""
    from symrotor.physics.aerodynamics import gauss_legendre

    rotor = model.config.rotor
    # the stations as the blade Functions place them (symrotor.physics.rotor)
    radii, _ = gauss_legendre(int(rotor.n_span_points), rotor.root_cutout * rotor.radius,
                              rotor.radius)
    r0 = radii[0] / rotor.radius
    flow = model.info["section_flow"]
    times = np.linspace(0.0, model.revolution_period, 360, endpoint=False)
    orbit = np.asarray(point.orbit(times))
    orbit = orbit if orbit.shape[0] == model.n_states else orbit.T
    p = np.asarray(model.parameter_vector)
    mach = [float(np.min(np.array(flow(orbit[:, k], point.inputs, p, t)[1])[0]))
            for k, t in enumerate(times)]
    mu = float(point.airspeed / (rotor.rotor_speed * rotor.radius))
    return {"r0_over_R": float(r0), "mu": mu, "min_mach_innermost": float(min(mach))}


def run_case(label, changes, knots, runs) -> dict:
    import symrotor
    from symrotor.core.units import kts_to_ms
    from trim.solver import trim

    config = symrotor.default_helicopter().config
    model = symrotor.default_helicopter(config.replace(**changes) if changes else config)
    point = trim(model, kts_to_ms(knots))
    if not point.converged:
        raise RuntimeError(f"{label}: trim did not converge: {point.solver}")
    x0 = np.asarray(point.orbit(np.array([0.0]))).reshape(-1).copy()
    for name, value in KICK.items():
        x0[model.state_names.index(name)] += value
    result = {"case": label, "speed_kt": knots, **_innermost_station(model, point)}
    result["errors"] = _errors(model, x0, point.inputs, runs)
    return result


def main(argv=None) -> list:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the results as JSON")
    parser.add_argument("--quick", action="store_true",
                        help="the first two cases, DOP853 at 16 and 24 and Adams at 84 only")
    args = parser.parse_args(argv)
    cases = CASES[:2] if args.quick else CASES
    dop = (16, 24) if args.quick else DOP853_STEPS
    adams = ADAMS_STEPS[:1] if args.quick else ADAMS_STEPS
    runs = ([("rk4", n) for n in RK4_STEPS] + [("dop853", n) for n in dop]
            + [("adams", n) for n in adams])
    results = []
    for label, changes, knots in cases:
        results.append(run_case(label, changes, knots, runs))
        print(f"done: {label}", file=sys.stderr, flush=True)
    head = ["case", "r0/R", "mu", "min M (r0)"] + [k for k in results[0]["errors"]]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in results:
        cells = [r["case"], f"{r['r0_over_R']:.3f}", f"{r['mu']:.3f}",
                 f"{r['min_mach_innermost']:.3f}"] + [f"{v:.1e}" for v in r["errors"].values()]
        print("| " + " | ".join(cells) + " |")
    if args.out:
        from symrotor.core.results import atomic_write_text

        atomic_write_text(args.out, json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    main()
