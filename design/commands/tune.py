"""``symrotor tune``: optimise the HHC weights Q, R for the closed-loop stability margin."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from design import cli_checks as ck
from design.cli import EXIT_FAILED, EXIT_OK, emit_json, write_outputs

HELP = "tune the HHC weights Q and R (IPOPT, exact Floquet-exponent gradients)"


def add_arguments(p):
    p.add_argument("--speed", type=ck.knots, required=True, metavar="KTS",
                   help="nominal airspeed [kts]: its T-matrix is used in K")
    p.add_argument("--speeds", type=ck.airspeed_list, default=None, metavar="LIST",
                   help="comma-separated airspeeds [kts] tuned at once (default: --speed)")
    p.add_argument("--sigma-min", type=ck.number(unit="1/s"), default=None, metavar="X",
                   help="require every closed-loop exponent's real part <= -X [1/s]")
    p.add_argument("--alpha", type=ck.number(low=0.0, low_open=True), default=None,
                   metavar="A", help="loop gain > 0 of C_c = -(2 A / T_rev) I (default: the "
                                     "study's, design.study.DEFAULT_ALPHA)")
    p.add_argument("--tune-gain", action="store_true",
                   help="also tune the loop gain alpha of C_c = -(2 alpha / T_rev) I")
    p.add_argument("--weights", type=weighting, default="r-per-input", metavar="KIND",
                   help="which weights are tuned: r-per-input (default: Q = I, one R "
                        "weight per IBC harmonic), phase-invariant (one weight per output "
                        "and per input), component (every diagonal entry of Q and R)")
    p.add_argument("--max-iter", type=ck.integer(low=0), default=100,
                   help="IPOPT iterations >= 0, over all rounds (default 100)")
    ck.add_model_arguments(p, drag_help="fuselage drag multiplier in [0, 10] (default: the "
                                        "study's, 0.5 at 170 kt)")
    p.add_argument("--save", type=ck.output_file, default=None, metavar="FILE",
                   help="write the TuningResult (.npz)")
    p.add_argument("--plot", type=ck.figure_file, default=None, metavar="FILE",
                   help="write the exponents before/after (PNG)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def weighting(text: str) -> str:
    """``--weights``: a name of ``design.tuning.WEIGHTINGS`` with hyphens for
    underscores (checked on use: the tuning module is imported only by ``tune``)."""
    from design.tuning import WEIGHTINGS

    name = text.replace("-", "_")
    if name not in WEIGHTINGS:
        choices = ", ".join(w.replace("_", "-") for w in WEIGHTINGS)
        raise argparse.ArgumentTypeError(f"--weights must be one of {choices}, got {text!r}")
    return name


def parse_speeds(text, nominal: float) -> list[float]:
    """The airspeeds [kt] to tune at: ``--speeds`` (text or parsed) or the nominal one."""
    if not text:
        return [nominal]
    return list(ck.airspeed_list(text) if isinstance(text, str) else text)


def run(args) -> int:
    from design.study import DEFAULT_ALPHA, prepare_speed
    from design.tuning import paper_grid_start, tune

    alpha = DEFAULT_ALPHA if args.alpha is None else args.alpha
    config = ck.model_configuration(args, drag_scale=False)
    (nominal_speed,) = ck.checked_airspeeds([args.speed], config, "--speed")
    speeds = ck.checked_airspeeds(parse_speeds(args.speeds, nominal_speed), config, "--speeds")
    if nominal_speed not in speeds:
        speeds = [nominal_speed] + speeds
    model = ck.helicopter(config)
    setups = [prepare_speed(s, model=model, drag_scale=args.drag_scale, progress=not args.json)
              for s in speeds]
    nominal = setups[speeds.index(nominal_speed)]
    T = np.asarray(nominal.t_matrix.matrix)
    plants = [s.plant for s in setups]
    omega = nominal.model.rotor_speed
    # Start from the best feasible r of the paper's grid, so the optimiser starts where
    # the grid ends.
    start = paper_grid_start(plants, T, rotor_speed=omega, alpha=alpha)
    grid, best_r, r_start = start.grid, start.best_r, start.r_start
    res = tune(plants, T, rotor_speed=omega, r0=np.full(T.shape[1], r_start),
               sigma_min=args.sigma_min, tune_gain=args.tune_gain, max_iter=args.max_iter,
               alpha=alpha, weighting=args.weights,
               labels=[f"{s:g} kts" for s in speeds])
    doc = {
        "Q": [float(v) for v in res.Q],
        "R": [float(v) for v in res.R],
        "margin_before": float(res.margin_before),
        "margin_after": float(res.margin_after),
        "converged": bool(res.converged),
        "feasible": bool(res.feasible),
        "weighting": res.weighting,
        "alpha": float(res.alpha),
        "speeds_kts": speeds,
        "paper_grid_margins": {f"{r:g}": float(e.margin) for r, e in grid.items()},
        "paper_grid_feasible": {f"{r:g}": e.feasible for r, e in grid.items()},
        "start_r": best_r,
        "status": res.status,
        "message": res.message,
    }
    if args.json:
        emit_json(doc)
    else:
        print(f"tuned at {', '.join(f'{s:g}' for s in speeds)} kts: {res.message}")
        print("paper grid margins [1/s]: " + ", ".join(
            f"r={r:g}: {e.margin:.4g}{'' if e.feasible else ' (a plant mode destabilised)'}"
            for r, e in grid.items()))
        print(f"Q = {np.array2string(res.Q, precision=4)}")
        print(f"R = {np.array2string(res.R, precision=4)}")
    written = write_outputs(args.command, [
        ("--save", args.save, lambda: res.save(args.save)),
        ("--plot", args.plot, lambda: res.plot().savefig(args.plot, dpi=120))])
    if not res.feasible:
        print(f"symrotor tune: no feasible weights: {res.message}", file=sys.stderr)
        return EXIT_FAILED
    if not res.converged:
        change = ("margin improved" if res.margin_after > res.margin_before
                  else "margin not improved")
        print(f"symrotor tune: stopped before convergence (weights feasible, {change}: "
              f"{res.margin_before:.4g} -> {res.margin_after:.4g} 1/s): {res.message}",
              file=sys.stderr)
    return EXIT_OK if written else EXIT_FAILED
