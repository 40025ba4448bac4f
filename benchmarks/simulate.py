"""Benchmark: 8 s of flight at 72 steps per revolution with symrotor.simulate.

Compiled chunked RK4 (one compiled call per revolution; stage functions flattened to
SX, outputs from the first stage) against the baselines a user would otherwise write,
both on the same compiled right-hand side (``model.rhs_function``) in the same run:
scipy.integrate.solve_ivp (RK45, rtol 1e-6), and a plain RK4 loop in numpy on the same
grid (which also checks that simulate's states are the same RK4 states, to round-off).
Each timing is the best of ``REPEATS`` runs (the machine is shared). Prints wall
times, the real-time factor and the ratios, then one JSON line of headline figures.

Also, on the helicopter: the CPU cost of one evaluation of the compiled rates (what
each RK4 stage calls), with the mass matrix solved by the symbolic Cholesky
factorization (the default) against the former sparse QR solve, and with the airfoil
tables evaluated by their C kernels (the default, symrotor.core.spline_kernel) against
CasADi's B-spline node, best of interleaved rounds on batches of states; and the
accuracy of the 72-step run against the same run at 288 steps per revolution (RK4's
error falls 256x from 72 to 288 steps, so the finer run is the reference to better
than 1 % of the coarse run's error); and the fixed-step eighth-order Dormand-Prince
scheme (``method="dop853"``) at its default 16 steps per revolution and the sixth-order
Adams-Bashforth-Moulton pair (``method="adams"``, two evaluations a step) at its default
84 against the same reference (at the times the grids share: every step of RK4 and
DOP853, every seventh of Adams) and RK4, by CPU time of interleaved rounds. The accuracy
comparison is repeated in trimmed flight (80 kt and 50 kt, with a smooth 1 deg collective doublet
from 1 to 3 s), where the states stay near the trimmed orbit instead of diving away: at
80 kt the innermost aerodynamic station passes close to the reverse-flow boundary,
which limits DOP853's accuracy; at 50 kt it does not (scripts/integrator_convergence.py).
There the schemes are compared once per revolution and at every time the grids share.

Uses ``symrotor.default_helicopter()`` when it exists, else a stand-in of similar
size (benchmarks/model.py says which). No trim: the run starts from a plausible
state (zero blade deflections, hover-like inflow and collective).
Run: ``.venv/bin/python benchmarks/simulate.py``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model import benchmark_model  # noqa: E402  (sibling benchmark script)

# This directory also holds benchmarks/trim.py: off the path again, so that ``import
# trim`` (the trimmed-flight case) finds the package.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from symrotor.core.compile import cache_info  # noqa: E402
from symrotor.dynamics.simulation import DEFAULT_STEPS_PER_REV, simulate  # noqa: E402

FLIGHT_SECONDS = 8.0
STEPS_PER_REV = 72
REFERENCE_STEPS_PER_REV = 288
REPEATS = 3
RATE_ROUNDS = 5
RATE_BATCH = 1000
TARGET_REALTIME_FACTOR = 50.0  # issue 18 item 2 (issue 11 asked for 20)
SPLINES_KEY = "cholesky_casadi_splines"


def best_of(repeats: int, run):
    """(best wall time [s], all wall times [s], last result) of ``repeats`` calls."""
    walls, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        walls.append(time.perf_counter() - start)
    return min(walls), walls, result


def numpy_rk4(rhs, x0, u0, t_grid):
    """Classical RK4 in numpy over the compiled rhs on the given time grid."""
    x, states = np.array(x0, dtype=float), [np.array(x0, dtype=float)]
    for t, t_next in zip(t_grid[:-1], t_grid[1:], strict=True):
        h = t_next - t
        k1 = np.asarray(rhs(x, u0, t)).ravel()
        k2 = np.asarray(rhs(x + h / 2 * k1, u0, t + h / 2)).ravel()
        k3 = np.asarray(rhs(x + h / 2 * k2, u0, t + h / 2)).ravel()
        k4 = np.asarray(rhs(x + h * k3, u0, t_next)).ravel()
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x)
    return np.array(states)


def per_solver_costs(x0, u0) -> dict:
    """Per mass solver: best CPU time [us] of one compiled-rates evaluation (one mapped
    call on a batch of states per round) and of the whole simulation [s], measured in
    interleaved rounds (the machine is shared: only CPU times of the same rounds
    compare). Also, in the same rounds, the Cholesky rates with the airfoil tables
    evaluated by CasADi's B-spline node instead of their C kernels (key SPLINES_KEY:
    what simulate compiled before the kernels; rates only), and the largest difference
    of its rates from the kernels' over the batch."""
    import casadi as ca

    import symrotor
    from symrotor.core.compile import compiled
    from symrotor.dynamics.simulation import rates_to_compile
    from symrotor.physics.helicopter import MASS_SOLVERS

    rng = np.random.default_rng(0)
    states = np.asarray(x0)[:, None] + 1e-2 * rng.standard_normal((len(x0), RATE_BATCH))
    runs = {}
    variants = [(solver, solver, True) for solver in MASS_SOLVERS]
    if "cholesky" in MASS_SOLVERS:
        variants.append((SPLINES_KEY, "cholesky", False))
    for key, solver, kernels in variants:
        model = symrotor.default_helicopter(mass_solver=solver)
        # [0]: rates and every output (the first RK4 stage); [1]: the rates alone
        rates = compiled(rates_to_compile(model, evaluation_kernels=kernels)[-1])
        args = [states, np.tile(np.asarray(u0)[:, None], (1, RATE_BATCH))]
        if model.f_p is not None:
            args.append(np.tile(np.asarray(model.parameter_vector)[:, None], (1, RATE_BATCH)))
        args.append(np.linspace(0.0, 1.0, RATE_BATCH)[None, :])
        if kernels:
            simulate(model, x0, model.revolution_period, u0, steps_per_rev=STEPS_PER_REV,
                     progress=False)  # compiles or loads its rates
        runs[key] = (model if kernels else None, rates.map(RATE_BATCH),
                     [ca.DM(a) for a in args], [], [])
    for _ in range(RATE_ROUNDS):
        for model, mapped, args, rate_times, sim_times in runs.values():
            start = time.process_time()
            mapped(*args)
            rate_times.append(time.process_time() - start)
            if model is None:
                continue
            start = time.process_time()
            simulate(model, x0, FLIGHT_SECONDS, u0, steps_per_rev=STEPS_PER_REV,
                     progress=False)
            sim_times.append(time.process_time() - start)
    costs = {key: {"rates_us": 1e6 * min(r) / RATE_BATCH,
                   "simulate_cpu_s": min(sm) if sm else None}
             for key, (_, _, _, r, sm) in runs.items()}
    if SPLINES_KEY in runs and "cholesky" in runs:
        ours = np.array(runs["cholesky"][1](*runs["cholesky"][2]))
        theirs = np.array(runs[SPLINES_KEY][1](*runs[SPLINES_KEY][2]))
        finite = np.isfinite(ours) & np.isfinite(theirs)
        costs[SPLINES_KEY]["max_rates_rel_diff_vs_kernels"] = float(
            np.max(np.abs(ours[finite] - theirs[finite])) / np.max(np.abs(theirs[finite])))
    return costs


TRIM_SPEED = 41.2  # [m/s], 80 kt: the study's flight condition
# [m/s], 50 kt: mu = 0.12, where the innermost aerodynamic station (r/R = 0.216) stays
# clear of the reverse-flow region (scripts/integrator_convergence.py)
LOW_TRIM_SPEED = 25.7
DOUBLET_DEG = 1.0  # [deg] collective, one period of a sine from 1 to 3 s (sin^2 window)


def grid_difference(states, steps_per_rev: int, fine, fine_steps_per_rev: int,
                    per_revolution: bool = False) -> float:
    """Largest state difference [fraction of the fine run's largest state] at the times
    both grids share (every 1/gcd of a revolution; once per revolution if
    ``per_revolution``)."""
    common = 1 if per_revolution else math.gcd(steps_per_rev, fine_steps_per_rev)
    ours = states[::steps_per_rev // common]
    theirs = fine[::fine_steps_per_rev // common]
    n = min(len(ours), len(theirs))
    return float(np.max(np.abs(ours[:n] - theirs[:n])) / np.max(np.abs(fine)))


def trimmed_flight_errors(model, speed: float = TRIM_SPEED) -> dict:
    """Largest state difference [fraction of the largest state] over 8 s from the trim
    at ``speed`` [m/s] with a smooth collective doublet, against RK4 at 288 steps per
    revolution, for RK4 at 72 and DOP853 and Adams at their default counts, compared
    once per revolution (keys by method) and at every time the grids share (keys
    ``"<method>_within_revolution"``)."""
    import casadi as ca

    from trim.solver import trim

    point = trim(model, speed)
    if not point.converged:
        raise RuntimeError(f"trim at {speed} m/s did not converge: {point.solver}")
    x0 = np.asarray(point.orbit(np.array([0.0]))).reshape(-1)
    t = ca.MX.sym("t")
    s = t - 1.0
    window = ca.if_else(ca.logic_and(s >= 0.0, s <= 2.0),
                        ca.sin(np.pi * s) * ca.sin(np.pi * s / 2) ** 2, 0.0)
    du = np.zeros(model.n_inputs)
    du[model.input_names.index("theta0")] = np.radians(DOUBLET_DEG)
    inputs = ca.Function("doublet", [t], [ca.DM(point.inputs) + ca.DM(du) * window])
    fine = simulate(model, x0, FLIGHT_SECONDS, inputs, steps_per_rev=REFERENCE_STEPS_PER_REV,
                    progress=False).states
    errors = {}
    for method, n in (("rk4", STEPS_PER_REV), ("dop853", DEFAULT_STEPS_PER_REV["dop853"]),
                      ("adams", DEFAULT_STEPS_PER_REV["adams"])):
        states = simulate(model, x0, FLIGHT_SECONDS, inputs, method=method, steps_per_rev=n,
                          progress=False).states
        errors[method] = grid_difference(states, n, fine, REFERENCE_STEPS_PER_REV, True)
        errors[f"{method}_within_revolution"] = grid_difference(states, n, fine,
                                                                REFERENCE_STEPS_PER_REV)
    return errors


def _trimmed_summary(errors: dict, speed: float) -> dict:
    """The JSON entry of one trimmed-flight comparison (empty when it was not run)."""
    if not errors:
        return {}
    summary = {"speed_m_s": speed, "rk4_max_state_rel_diff": errors["rk4"],
               "dop853_max_state_rel_diff": errors["dop853"],
               "dop853_as_accurate_as_rk4": errors["dop853"] <= errors["rk4"]}
    for method in ("rk4", "dop853", "adams"):
        summary[f"{method}_max_state_rel_diff"] = errors[method]
        summary[f"{method}_max_state_rel_diff_within_revolution"] = errors[
            f"{method}_within_revolution"]
    summary["adams_as_accurate_as_rk4"] = errors["adams"] <= errors["rk4"]
    summary["adams_as_accurate_as_rk4_within_revolution"] = (
        errors["adams_within_revolution"] <= errors["rk4_within_revolution"])
    return summary


def main() -> dict:
    model, x0, u0, label = benchmark_model()
    print(f"model: {label}, {model.n_states} states, Omega = {model.rotor_speed:g} rad/s")
    start = time.perf_counter()
    simulate(model, x0, model.revolution_period, u0, steps_per_rev=STEPS_PER_REV,
             progress=False)  # builds / loads the compiled revolution
    setup = time.perf_counter() - start
    print(f"setup (compile or cache load of one revolution of steps): {setup:.2f} s; "
          f"cache {cache_info()}")

    wall, walls, res = best_of(REPEATS, lambda: simulate(
        model, x0, FLIGHT_SECONDS, u0, steps_per_rev=STEPS_PER_REV, progress=False))
    n_steps = res.t.size - 1
    rtf = FLIGHT_SECONDS / wall
    print(f"symrotor.simulate rk4: {n_steps} steps in {wall:.3f} s wall (best of "
          f"{REPEATS}: {', '.join(f'{w:.3f}' for w in walls)}), {1e6 * wall / n_steps:.0f} us "
          f"per step, {rtf:.1f} x faster than real time (target {TARGET_REALTIME_FACTOR:g})")

    fine = simulate(model, x0, FLIGHT_SECONDS, u0, steps_per_rev=REFERENCE_STEPS_PER_REV,
                    progress=False)
    diff_fine = grid_difference(res.states, STEPS_PER_REV, fine.states,
                                REFERENCE_STEPS_PER_REV)
    print(f"RK4 at {STEPS_PER_REV} steps/rev against {REFERENCE_STEPS_PER_REV} steps/rev: "
          f"largest state difference over the run {diff_fine:.1e} of the largest state")
    # The eighth-order Dormand-Prince scheme at its default step count: fewer evaluations
    # (12 x 16 = 192 per revolution against RK4's 4 x 72 = 288) for the same accuracy
    # against the same reference; CPU times of interleaved rounds (the machine is shared).
    # Adams-Bashforth-Moulton at its default count: two evaluations a step (2 x 84 = 168
    # per revolution), compared at the times its grid shares with the reference's.
    n_dop, n_adams = DEFAULT_STEPS_PER_REV["dop853"], DEFAULT_STEPS_PER_REV["adams"]
    diff_dop, diff_adams = (
        grid_difference(simulate(model, x0, FLIGHT_SECONDS, u0, method=method,
                                 progress=False).states, n, fine.states,
                        REFERENCE_STEPS_PER_REV)
        for method, n in (("dop853", n_dop), ("adams", n_adams)))
    cpu = {"rk4": [], "dop853": [], "adams": []}
    wall_of = {}
    for _ in range(REPEATS):
        for method in cpu:
            start, start_wall = time.process_time(), time.perf_counter()
            simulate(model, x0, FLIGHT_SECONDS, u0, method=method, progress=False)
            cpu[method].append(time.process_time() - start)
            if cpu[method][-1] == min(cpu[method]):
                wall_of[method] = time.perf_counter() - start_wall
    cpu_rk4, cpu_dop, cpu_adams = min(cpu["rk4"]), min(cpu["dop853"]), min(cpu["adams"])
    print(f"dop853 at {n_dop} steps/rev: largest state difference against {REFERENCE_STEPS_PER_REV}"
          f" steps/rev {diff_dop:.1e} of the largest state (RK4 at {STEPS_PER_REV}: "
          f"{diff_fine:.1e}); CPU {cpu_dop:.3f} s against RK4's {cpu_rk4:.3f} s "
          f"({cpu_rk4 / cpu_dop:.2f}x), {FLIGHT_SECONDS / cpu_dop:.1f} x real time by CPU "
          f"(RK4 {FLIGHT_SECONDS / cpu_rk4:.1f} x), best of {REPEATS} interleaved rounds")
    print(f"adams at {n_adams} steps/rev: largest state difference against "
          f"{REFERENCE_STEPS_PER_REV} steps/rev {diff_adams:.1e} of the largest state at the "
          f"{math.gcd(n_adams, REFERENCE_STEPS_PER_REV)} times per revolution the grids share "
          f"(RK4 at {STEPS_PER_REV}: {diff_fine:.1e}); CPU {cpu_adams:.3f} s "
          f"({cpu_rk4 / cpu_adams:.2f}x less than RK4), {FLIGHT_SECONDS / cpu_adams:.1f} x real "
          f"time by CPU, {FLIGHT_SECONDS / wall_of['adams']:.1f} x by wall (target "
          f"{TARGET_REALTIME_FACTOR:g}), same rounds")
    per_solver, trimmed, trimmed_low = {}, {}, {}
    if "default_helicopter" in label:
        trimmed = trimmed_flight_errors(model)
        trimmed_low = trimmed_flight_errors(model, LOW_TRIM_SPEED)
        for speed, errors in ((TRIM_SPEED, trimmed), (LOW_TRIM_SPEED, trimmed_low)):
            verdict = {m: "as accurate" if errors[m] <= errors["rk4"] else "less accurate"
                       for m in ("dop853", "adams")}
            print(f"trimmed flight ({speed:g} m/s, {DOUBLET_DEG:g} deg collective doublet), "
                  f"largest state difference against RK4 at {REFERENCE_STEPS_PER_REV} "
                  f"steps/rev, once per revolution: RK4 at {STEPS_PER_REV} "
                  f"{errors['rk4']:.1e}, dop853 at {n_dop} {errors['dop853']:.1e} "
                  f"({verdict['dop853']}), adams at {n_adams} {errors['adams']:.1e} "
                  f"({verdict['adams']}); at every time the grids share: RK4 "
                  f"{errors['rk4_within_revolution']:.1e}, dop853 "
                  f"{errors['dop853_within_revolution']:.1e}, adams "
                  f"{errors['adams_within_revolution']:.1e}")
        per_solver = per_solver_costs(x0, u0)
        for solver, cost in per_solver.items():
            if cost["simulate_cpu_s"] is None:
                continue
            print(f"mass solve {solver}: compiled rates {cost['rates_us']:.1f} us CPU per "
                  f"evaluation, {FLIGHT_SECONDS:g} s of flight in {cost['simulate_cpu_s']:.3f} s "
                  f"CPU ({FLIGHT_SECONDS / cost['simulate_cpu_s']:.1f} x real time), best of "
                  f"{RATE_ROUNDS} interleaved rounds")
        if SPLINES_KEY in per_solver:
            before, after = per_solver[SPLINES_KEY], per_solver["cholesky"]
            print(f"airfoil tables by CasADi's B-spline node instead of the C kernels: rates "
                  f"{before['rates_us']:.1f} us against {after['rates_us']:.1f} us "
                  f"({before['rates_us'] / after['rates_us']:.2f}x), largest rate difference "
                  f"{before['max_rates_rel_diff_vs_kernels']:.1e} of the largest rate, same rounds")
        if {"qr", "cholesky"} <= per_solver.keys():
            before, after = per_solver["qr"], per_solver["cholesky"]
            print(f"Cholesky against the former QR solve: rates "
                  f"{before['rates_us'] / after['rates_us']:.2f}x, simulation "
                  f"{before['simulate_cpu_s'] / after['simulate_cpu_s']:.2f}x cheaper")
    rhs = model.rhs_function  # compiled (x, u, t) -> xdot
    wall_ivp, walls_ivp, sol = best_of(REPEATS, lambda: solve_ivp(
        lambda t, x: np.asarray(rhs(x, u0, t)).ravel(), (0.0, FLIGHT_SECONDS), x0,
        method="RK45", rtol=1e-6, atol=1e-8, t_eval=res.t))
    scale = np.max(np.abs(res.states))
    diff = float(np.max(np.abs(sol.y[:, -1] - res.states[-1])) / scale)
    print(f"solve_ivp RK45 (rtol 1e-6) on the compiled rhs: {sol.nfev} evaluations in "
          f"{wall_ivp:.3f} s wall (best of {REPEATS}), {FLIGHT_SECONDS / wall_ivp:.1f} x real "
          f"time; final-state difference {diff:.1e} of the largest state")

    wall_np, _, states_np = best_of(1, lambda: numpy_rk4(rhs, x0, u0, res.t))
    diff_np = float(np.max(np.abs(states_np - res.states)) / scale)
    print(f"RK4 loop in numpy on the compiled rhs (same grid): {wall_np:.3f} s wall, "
          f"{FLIGHT_SECONDS / wall_np:.1f} x real time; largest state difference over the "
          f"run {diff_np:.1e} of the largest state (round-off: the same RK4 states)")
    print(f"speed-up over solve_ivp: {wall_ivp / wall:.1f}; over the numpy RK4 loop: "
          f"{wall_np / wall:.1f}")
    summary = {"benchmark": "simulate", "model": label, "n_states": model.n_states,
               "flight_s": FLIGHT_SECONDS, "steps_per_rev": STEPS_PER_REV,
               "wall_s": wall, "realtime_factor": rtf, "solve_ivp_wall_s": wall_ivp,
               "speedup_vs_solve_ivp": wall_ivp / wall, "setup_s": setup,
               "final_state_rel_diff_vs_solve_ivp": diff,
               "target_realtime_factor_met": rtf >= TARGET_REALTIME_FACTOR,
               "faster_than_solve_ivp": wall < wall_ivp, "repeats": REPEATS,
               "wall_s_runs": walls, "n_steps": n_steps, "us_per_step": 1e6 * wall / n_steps,
               "numpy_rk4_wall_s": wall_np, "speedup_vs_numpy_rk4": wall_np / wall,
               "max_state_rel_diff_vs_numpy_rk4": diff_np,
               "reference_steps_per_rev": REFERENCE_STEPS_PER_REV,
               "max_state_rel_diff_vs_reference": diff_fine,
               "per_mass_solver": per_solver,
               "dop853": {"steps_per_rev": n_dop, "max_state_rel_diff_vs_reference": diff_dop,
                          "cpu_s": cpu_dop, "rk4_cpu_s": cpu_rk4,
                          "speedup_vs_rk4_cpu": cpu_rk4 / cpu_dop,
                          "realtime_factor_cpu": FLIGHT_SECONDS / cpu_dop,
                          "as_accurate_as_rk4": diff_dop <= diff_fine},
               "adams": {"steps_per_rev": n_adams, "max_state_rel_diff_vs_reference": diff_adams,
                         "cpu_s": cpu_adams, "wall_s": wall_of["adams"], "rk4_cpu_s": cpu_rk4,
                         "speedup_vs_rk4_cpu": cpu_rk4 / cpu_adams,
                         "realtime_factor_cpu": FLIGHT_SECONDS / cpu_adams,
                         "realtime_factor_wall": FLIGHT_SECONDS / wall_of["adams"],
                         "target_realtime_factor_met_cpu":
                             FLIGHT_SECONDS / cpu_adams >= TARGET_REALTIME_FACTOR,
                         "as_accurate_as_rk4": diff_adams <= diff_fine},
               "trimmed_flight": _trimmed_summary(trimmed, TRIM_SPEED),
               "trimmed_flight_50kt": _trimmed_summary(trimmed_low, LOW_TRIM_SPEED)}
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
