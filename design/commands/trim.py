"""``symrotor trim``: trim the default helicopter at one airspeed."""

from __future__ import annotations

from design import cli_checks as ck
from design.cli import EXIT_FAILED, EXIT_OK, emit_json, write_outputs

HELP = "trim the helicopter in steady level flight by harmonic balance (IPOPT)"


def add_arguments(parser) -> None:
    parser.add_argument("--speed", type=ck.knots, required=True, metavar="KTS",
                        help="airspeed [kt], in [0, advance ratio 0.5]")
    ck.add_model_arguments(parser, drag_help="fuselage drag multiplier in [0, 10] (the paper "
                                             "reduces it at 170 kt)")
    parser.add_argument("--harmonics", type=ck.integer(low=1), default=None, metavar="H",
                        help="blade harmonics 0..H, H >= N + 1 (default 2N+1)")
    parser.add_argument("--save", default=None, metavar="FILE", type=ck.output_file,
                        help="write the TrimResult (.npz)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args) -> int:
    from symrotor.core.errors import TrimError, ValidationError
    from symrotor.core.units import kts_to_ms, ms_to_kts
    from trim import trim

    config = ck.model_configuration(args)
    (speed,) = ck.checked_airspeeds([args.speed], config, "--speed")
    n_b = config.rotor.n_blades
    if args.harmonics is not None and args.harmonics < n_b + 1:
        raise ValidationError(f"--harmonics must be >= N + 1 = {n_b + 1} for {n_b} blades, "
                              f"got {args.harmonics}")
    model = ck.helicopter(config)
    try:
        result = trim(model, kts_to_ms(speed), harmonics=args.harmonics)
    except TrimError as exc:
        if args.json:
            doc = {"airspeed_kts": speed, "converged": False,
                   "max_residual": exc.max_residual, "status": exc.status,
                   "message": str(exc)}
            if exc.last_solved is not None:  # how far the continuation from hover got
                doc["last_solved_airspeed_kts"] = ms_to_kts(exc.last_solved.airspeed)
            emit_json(doc)
        raise
    summary = result.summary()
    if args.json:
        emit_json(summary)
    else:
        c, a = summary["controls_deg"], summary["attitude_deg"]
        print(f"trim at {summary['airspeed_kts']:.1f} kt (mu = {summary['advance_ratio']:.3f}): "
              f"C_T/sigma = {summary['thrust_coefficient_over_solidity']:.4f}, "
              f"power = {summary['power_kw']:.1f} kW")
        print("  controls [deg]: " + ", ".join(f"{k} {v:.3f}" for k, v in c.items()))
        print(f"  attitude [deg]: pitch {a['pitch']:.3f}, roll {a['roll']:.3f}; "
              f"max residual {summary['max_residual']:.2e}")
    saved = write_outputs(args.command, [("--save", args.save,
                                          lambda: result.save(args.save))])
    return EXIT_OK if result.converged and saved else EXIT_FAILED
