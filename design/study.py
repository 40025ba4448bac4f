"""The paper's study: IBC at 80, 140, 170 kts over r = 0, 10, 100, 1000 (Fig. 2-25).

Per speed: trim (170 kts with reduced fuselage drag, as in the paper), linearize in the
fixed frame, open-loop Floquet exponents, T-matrix from the HTF (3, 4, 5/rev IBC ->
4/rev a_z [g], p_dot, q_dot [rad/s^2]); per r: gain with Q = I, R = r I, closed loop
eq. (60) judged by Floquet and by its average (the paper's LTI model), and the
nonlinear closed-loop simulation from trim with the IBC switched on at t = 0.

Everything is written under ``out_dir`` as it finishes (atomic writes): per case a JSON
document and the simulation (``.npz``), per speed the figures, and ``summary.json`` /
``summary.md`` rewritten after every case, so an interrupted study keeps what it
finished. Progress goes to stderr.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symrotor.core import checks, interrupt
from symrotor.core.results import atomic_write_bytes, atomic_write_text
from symrotor.dynamics.simulation import STEPS_PER_REV

from .closed_loop import (
    ClosedLoopSimulation,
    closed_loop,
    closed_loop_stability,
    simulate_closed_loop,
)
from .hhc import hhc_gain, mimo_compensator
from .tmatrix import CG_OUTPUTS, IBC_INPUTS, htf_t_matrix

__all__ = ["run_study", "replot_study", "prepare_speed", "run_case", "SpeedSetup",
           "PAPER_DRAG_SCALE",
           "DEFAULT_DURATION", "DEFAULT_ALPHA", "PAPER_ALPHA"]

#: Fuselage drag factor at 170 kts (the paper reduced the drag "until a trim was achieved").
PAPER_DRAG_SCALE = {170: 0.5}
DEFAULT_DURATION = 10.0  # [s] of flight after the IBC is switched on
#: The paper's compensator, C_c = -(2 / T_rev) I (loop gain alpha = 1).
PAPER_ALPHA = 1.0
#: The study's loop gain, C_c = -(2 alpha / T_rev) I: the paper's own (alpha = 1). With the
#: complete quasi-steady aerodynamics (symrotor.aerodynamics) the blade torsion modes
#: are about 10 % damped and the paper's gain is usable; ``--alpha`` scales it.
DEFAULT_ALPHA = PAPER_ALPHA
_KEYS = ("a_z_g", "p_dot", "q_dot")


def _say(progress, message):
    if progress:
        print(f"symrotor study: {message}", file=sys.stderr, flush=True)


@dataclass(frozen=True, eq=False)
class SpeedSetup:
    """Everything one speed needs before the r loop (not saved: holds models)."""

    speed_kts: float
    model: object
    trim: object
    plant: object
    t_matrix: object
    open_loop: object
    drag_scale: float


def _default_model():
    from symrotor import default_helicopter

    return default_helicopter()


def prepare_speed(speed_kts: float, *, model=None, drag_scale: float | None = None,
                  frame: str = "fixed", htf_harmonics: int | None = None,
                  progress: bool = True) -> SpeedSetup:
    """Trim, linearize (``frame``), open-loop Floquet and HTF T-matrix at one speed."""
    import trim as trim_pkg
    from symrotor.core.units import kts_to_ms
    from symrotor.dynamics.linearization import linearize
    from trim.solver import with_drag_scale

    checks.finite_number(speed_kts, "speed_kts", low=0.0, unit="kt")
    model = model if model is not None else _default_model()
    _check_speeds([speed_kts], model)
    if drag_scale is None:
        drag_scale = PAPER_DRAG_SCALE.get(int(round(speed_kts)))
    if drag_scale is not None and getattr(model, "config", None) is not None:
        model = with_drag_scale(model, drag_scale)
    t0 = time.perf_counter()
    _say(progress, f"{speed_kts:g} kts: trim")
    tr = trim_pkg.trim(model, kts_to_ms(speed_kts))
    _say(progress, f"{speed_kts:g} kts: linearize ({frame} frame)")
    plant = linearize(model, tr, frame, inputs=IBC_INPUTS, outputs=CG_OUTPUTS)
    open_loop = plant.floquet()
    T = htf_t_matrix(plant, revolution_period=model.revolution_period,
                     harmonics=htf_harmonics)
    _say(progress, f"{speed_kts:g} kts: ready in {time.perf_counter() - t0:.1f} s "
                   f"(open-loop max real part {open_loop.max_real:+.3g} 1/s)")
    scale = drag_scale if drag_scale is not None else 1.0
    return SpeedSetup(speed_kts, model, tr, plant, T, open_loop, float(scale))


@dataclass(frozen=True)
class CompileSchedule:
    """What :func:`precompile` did.

    Attributes
    ----------
    wall_seconds : float [s]
        Wall time of the whole schedule (cache lookups, code generation, compiles).
    built, loaded : int
        Libraries compiled, and found in the cache.
    compiler_seconds : float [s]
        Time spent in the C compiler, summed over the parallel compiles.
    models : int
        Distinct models the speeds need (a drag-scaled one is a model of its own).
    """

    wall_seconds: float
    built: int
    loaded: int
    compiler_seconds: float
    models: int


def precompile(speeds_kts, *, model=None) -> CompileSchedule:
    """Compile at once every library the study at ``speeds_kts`` needs.

    The models of the speeds (the default helicopter, and its drag-scaled variants of
    PAPER_DRAG_SCALE) each need their Jacobians (for the trim and the linearization),
    f and g (trim), and the rates of the closed-loop simulations (with every output for
    the first stage, with the measured ones for the others); the study runs no
    open-loop simulation, so the rates without outputs are not compiled. Run one after
    another as the study reaches them, the compiles leave a core idle; here they run
    together, one compiler per CPU (``symrotor.compile.compiled_all``, the largest
    first), and the study then loads them from the cache.
    """
    from symrotor.core.compile import cache_info, compiled_all
    from symrotor.dynamics.simulation import rates_to_compile
    from trim.solver import with_drag_scale

    model = model if model is not None else _default_model()
    _check_speeds(speeds_kts, model)
    models = {}
    for speed in speeds_kts:
        scale = PAPER_DRAG_SCALE.get(int(round(speed)))
        m = with_drag_scale(model, scale) if (
            scale is not None and getattr(model, "config", None) is not None) else model
        models.setdefault(m.definition_digest or id(m), m)
    before = cache_info()
    t0 = time.perf_counter()
    jacobians, others = [], []
    for m in models.values():
        jac, *plain = m.functions_to_compile()
        jacobians.append(jac)
        others += plain + rates_to_compile(m, CG_OUTPUTS)
    compiled_all(jacobians + others)  # the Jacobians (the longest compiles) first
    after = cache_info()
    return CompileSchedule(time.perf_counter() - t0, after.misses - before.misses,
                           after.hits - before.hits,
                           after.compile_seconds - before.compile_seconds, len(models))


def _check_speeds(speeds_kts, model) -> None:
    """The one airspeed range (trim.solver.max_airspeed of the model's configuration;
    the default helicopter's when ``model`` is None)."""
    from symrotor.core.units import ms_to_kts
    from symrotor.physics.params import load_config
    from trim.solver import MAX_ADVANCE_RATIO, max_airspeed

    config = load_config() if model is None else getattr(model, "config", None)
    maximum = ms_to_kts(max_airspeed(config)) if config is not None else math.inf
    checks.airspeeds(speeds_kts, "speeds_kts", maximum=maximum, unit="kt",
                     reason=f"advance ratio <= {MAX_ADVANCE_RATIO:g}")


def _check_case_options(r_values, duration, alpha, steps_per_rev) -> None:
    for r in r_values:
        checks.finite_number(r, "r", low=0.0)
    checks.finite_number(duration, "duration", low=0.0, low_open=True, unit="s")
    checks.finite_number(alpha, "alpha", low=0.0, low_open=True)
    checks.integer(steps_per_rev, "steps_per_rev", low=4)


def _per_output(values) -> dict:
    return {k: (None if v is None else float(v)) for k, v in zip(_KEYS, values, strict=True)}


def run_case(setup: SpeedSetup, r: float, *, duration: float = DEFAULT_DURATION,
             alpha: float = DEFAULT_ALPHA, steps_per_rev: int = STEPS_PER_REV,
             progress: bool = True):
    """One (speed, r) case: stability (Floquet and LTI) and the nonlinear run.

    Returns
    -------
    summary : dict
        The ``symrotor study --json`` document (keys fixed by the command line).
    stability : ClosedLoopStability
    simulation : ClosedLoopSimulation
    """
    _check_case_options([r], duration, alpha, steps_per_rev)
    K = hhc_gain(setup.t_matrix.matrix, None, float(r))
    omega = setup.model.rotor_speed
    comp = mimo_compensator(K, per_rev=4, rotor_speed=omega, alpha=alpha,
                            measured_names=CG_OUTPUTS, input_names=IBC_INPUTS)
    stab = closed_loop_stability(closed_loop(setup.plant, comp), r=float(r))
    ctrl = stab.controller_max_real
    _say(progress, f"{setup.speed_kts:g} kts, r = {r:g}: closed-loop Floquet max real part "
                   f"{stab.max_real:+.3g} 1/s (controller "
                   f"{'none' if ctrl is None else format(ctrl, '+.3g')}); "
                   f"simulating {duration:g} s")
    sim = simulate_closed_loop(setup.model, setup.trim, K, duration, r=float(r),
                               alpha=alpha, steps_per_rev=steps_per_rev,
                               progress=progress)
    if sim.diverged_at is not None:
        _say(progress, f"{setup.speed_kts:g} kts, r = {r:g}: the closed loop diverged at "
                       f"t = {sim.diverged_at:.2f} s (Floquet max real part "
                       f"{stab.max_real:+.3g} 1/s)")
    ibc = {str(h): float(np.degrees(sim.ibc_amplitude[-1, i]))
           for i, h in enumerate(sim.ibc_harmonics)}
    summary = {
        "airspeed_kts": float(setup.speed_kts),
        "r": float(r),
        "baseline_p2p": _per_output(sim.baseline_p2p),
        "final_p2p": _per_output(sim.final_p2p),
        "reduction_percent": _per_output(sim.reduction_percent),
        "time_to_90_percent_s": _per_output(sim.time_to_fraction(0.1)),
        "open_loop_max_real": float(setup.open_loop.max_real),
        "floquet_max_real": stab.max_real,
        "controller_max_real": stab.controller_max_real,
        "lti_max_real": stab.lti_max_real,
        "lti_controller_max_real": stab.lti_controller_max_real,
        "torsion_max_real": stab.torsion_max_real,
        "alpha": float(alpha),
        "ibc_deg": ibc,
        # the closed loop's Floquet modes, named (the compensator's "controller ...")
        "modes": stab.modes.records(),
    }
    # the nonlinear run stopped at a non-finite state: say so and when [s]
    summary["diverged"] = sim.diverged_at is not None
    summary["diverged_at_s"] = None if sim.diverged_at is None else float(sim.diverged_at)
    return summary, stab, sim


def _fmt(v, spec=".3g"):
    return "—" if v is None else format(v, spec)


def summary_markdown(cases: list[dict]) -> str:
    """The README table: reductions, settling times, stability by Floquet and LTI."""
    lines = [
        "| V [kts] | r | 4/rev a_z [g] base -> final | reduction a_z / p_dot / q_dot [%] "
        "| t90 a_z / p_dot / q_dot [s] | open-loop max Re | Floquet max Re (controller) "
        "| torsion max Re | LTI max Re (controller) | IBC 3/4/5 [deg] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        red = " / ".join(_fmt(c["reduction_percent"][k], ".1f") for k in _KEYS)
        t90 = " / ".join(_fmt(c["time_to_90_percent_s"][k], ".1f") for k in _KEYS)
        ibc = " / ".join(_fmt(c["ibc_deg"].get(h), ".2g") for h in ("3", "4", "5"))
        lines.append(
            f"| {c['airspeed_kts']:g} | {c['r']:g} | {_fmt(c['baseline_p2p']['a_z_g'])} -> "
            f"{_fmt(c['final_p2p']['a_z_g'])} | {red} | {t90} | "
            f"{_fmt(c['open_loop_max_real'], '+.3f')} | {_fmt(c['floquet_max_real'], '+.3f')} "
            f"({_fmt(c['controller_max_real'], '+.3f')}) | "
            f"{_fmt(c.get('torsion_max_real'), '+.3f')} | {_fmt(c['lti_max_real'], '+.3f')} "
            f"({_fmt(c['lti_controller_max_real'], '+.3f')}) | {ibc} |")
    return "\n".join(lines) + "\n"


def _save_figure(fig, path: Path):
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _speed_figures(out: Path, speed: float, sims: dict, stabs: dict):
    """Figures of one speed (paper Fig. 2-13 at 80 kts, 14-24 at 140, 25 at 170)."""
    import matplotlib.pyplot as plt

    from .closed_loop import WeightSweep

    tag = f"{speed:g}kts"
    labels = {"a_z_g": "vertical acceleration a_z [g]", "p_dot": "roll acceleration [rad/s^2]",
              "q_dot": "pitch acceleration [rad/s^2]"}
    for j, name in enumerate(_KEYS):
        for kind in ("p2p", "phase"):
            fig, ax = plt.subplots(figsize=(6, 4))
            for r, sim in sims.items():
                if kind == "p2p":
                    ax.plot(sim.t_windows, sim.p2p[:, j], label=f"r = {r:g}")
                else:
                    # wrapped to (-180, 180] deg, drawn as dots: no vertical lines at the
                    # wraps, and a phase that drifts (an unstable mode beating with the
                    # 4/rev) stays readable
                    ax.plot(sim.t_windows, np.degrees(sim.phase[:, j]), ".", ms=2,
                            label=f"r = {r:g}")
            if kind == "p2p" and sims:
                ax.axhline(next(iter(sims.values())).baseline_p2p[j], color="0.5", ls="--",
                           lw=0.8, label="baseline (IBC off)")
            if kind == "p2p":
                # decays by orders of magnitude (and an unstable loop grows): log axis
                ax.set_yscale("log")
            ax.set_xlabel("time [s]")
            ax.set_ylabel("peak-to-peak 4/rev " + labels[name] if kind == "p2p" else
                          "phase of 4/rev " + labels[name].split(" [")[0] + " [deg]")
            ax.set_title(f"4/rev {name}, {speed:g} kts")
            if sims:
                ax.legend(fontsize=8)
            fig.tight_layout()
            _save_figure(fig, out / f"{tag}_{name}_{kind}.png")
    for r, sim in sims.items():
        if r in (min(sims), max(sims)):
            fig, axes = plt.subplots(1, 2, figsize=(11, 4))
            for k, h in enumerate(sim.ibc_harmonics):
                axes[0].plot(sim.t, np.degrees(sim.ibc_amplitude[:, k]), label=f"{h}/rev")
                axes[1].plot(sim.t, np.degrees(sim.ibc_phase[:, k]), label=f"{h}/rev")
            axes[0].set_ylabel("IBC amplitude [deg]")
            axes[1].set_ylabel("IBC phase [deg]")
            for ax in axes:
                ax.set_xlabel("time [s]")
                ax.legend(fontsize=8)
            fig.suptitle(f"IBC inputs, {speed:g} kts, r = {r:g}")
            fig.tight_layout()
            _save_figure(fig, out / f"{tag}_ibc_r{r:g}.png")
    if stabs:
        sweep = WeightSweep(np.array(list(stabs)), tuple(stabs.values()), f"{speed:g} kts")
        _save_figure(sweep.plot_root_locus(), out / f"{tag}_root_locus_lti.png")
        _save_figure(sweep.plot_root_locus(lti=False), out / f"{tag}_root_locus_floquet.png")
        _save_figure(sweep.plot_real_parts(), out / f"{tag}_floquet_real_parts.png")


def run_study(out_dir, speeds_kts=(80, 140, 170), r_values=(0, 10, 100, 1000),
              duration: float = DEFAULT_DURATION, progress: bool = True, *, model=None,
              alpha: float = DEFAULT_ALPHA, steps_per_rev: int = STEPS_PER_REV,
              drag_scale: float | None = None) -> list[dict]:
    """Run the paper's study and write figures, ``summary.md`` and ``summary.json``.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    speeds_kts : sequence of float [kts]
    r_values : sequence of float
        Input weights (Q = I, R = r I).
    duration : float [s]
        Flight time after the IBC is switched on.
    progress : bool
        Progress lines on stderr.
    model : SymbolicModel, optional
        Default: ``symrotor.default_helicopter()``.
    alpha : float
        Loop gain, C_c = -(2 alpha / T_rev) I (default :data:`DEFAULT_ALPHA`; the
        paper's equations: :data:`PAPER_ALPHA` = 1).
    steps_per_rev : int
        Runge-Kutta steps per revolution of the nonlinear runs.
    drag_scale : float, optional [-]
        Fuselage drag multiplier at every speed (default: the paper's,
        :data:`PAPER_DRAG_SCALE`: 0.5 at 170 kt, the configuration's elsewhere). A
        runtime parameter of the helicopter: the same compiled model serves every value.

    Returns
    -------
    list of dict
        One summary per (speed, r) case that finished (the study JSON documents).
    """
    _check_case_options(r_values, duration, alpha, steps_per_rev)
    for speed in speeds_kts:
        checks.finite_number(speed, "speeds_kts", low=0.0, unit="kt")
    _check_speeds(speeds_kts, model)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases: list[dict] = []
    failures: list[str] = []
    diverged: list[str] = []
    start = time.perf_counter()

    def write_summary(interrupted=False):
        atomic_write_text(out / "summary.json", json.dumps(json_safe(
            {"cases": cases, "failures": failures, "diverged": diverged,
             "duration_s": duration, "alpha": alpha, "interrupted": interrupted,
             "wall_time_s": time.perf_counter() - start}), indent=2))
        md = (f"# IBC study (Lovera et al. 2003 reproduction)\n\nLoop gain alpha = {alpha:g} "
              f"(C_c = -(2 alpha / T_rev) I), {duration:g} s of flight with IBC on.\n\n"
              + summary_markdown(cases))
        if diverged:
            md += ("\nUnstable closed loops (the nonlinear run stopped when the state became "
                   "non-finite; final values are those of the last revolution before):\n"
                   + "".join(f"- {d}\n" for d in diverged))
        if failures:
            md += "\nNot finished:\n" + "".join(f"- {f}\n" for f in failures)
        atomic_write_text(out / "summary.md", md)

    def run_speed(speed):
        try:
            setup = prepare_speed(speed, model=model, drag_scale=drag_scale,
                                  progress=progress)
        except Exception as exc:  # keep the other speeds (the study reports it)
            failures.append(f"{speed:g} kts: {type(exc).__name__}: {exc}")
            _say(progress, failures[-1])
            write_summary()
            return
        sims: dict[float, ClosedLoopSimulation] = {}
        stabs = {}
        for r in r_values:
            interrupt.check()
            try:
                summary, stab, sim = run_case(setup, r, duration=duration, alpha=alpha,
                                              steps_per_rev=steps_per_rev, progress=progress)
            except Exception as exc:
                failures.append(f"{speed:g} kts, r = {r:g}: {type(exc).__name__}: {exc}")
                _say(progress, failures[-1])
                write_summary()
                continue
            case = f"{speed:g}kts_r{r:g}"
            if sim.diverged_at is not None:
                diverged.append(f"{speed:g} kts, r = {r:g}: diverged at t = "
                                f"{sim.diverged_at:.2f} s")
            atomic_write_text(out / f"{case}.json", json.dumps(json_safe(summary), indent=2))
            sim.save(out / f"{case}_simulation.npz")
            stab.save(out / f"{case}_stability.npz")
            cases.append(summary)
            sims[float(r)], stabs[float(r)] = sim, stab
            write_summary()
        _speed_figures(out, speed, sims, stabs)

    try:
        with interrupt.watch():  # also a Ctrl-C that CasADi swallowed
            for speed in speeds_kts:
                interrupt.check()
                run_speed(speed)
            interrupt.check()
    except KeyboardInterrupt:  # Ctrl-C: the finished cases stay, and the summary says so
        write_summary(interrupted=True)
        raise
    write_summary()
    _say(progress, f"done in {time.perf_counter() - start:.0f} s: {len(cases)} cases, "
                   f"{len(failures)} failures; written to {out}")
    return cases


def replot_study(out_dir) -> list[Path]:
    """Redraw the per-speed figures of a finished study from its saved results.

    Reads ``summary.json`` and each case's ``<speed>kts_r<r>_simulation.npz`` /
    ``_stability.npz`` under ``out_dir`` (nothing is recomputed) and rewrites the
    figures :func:`run_study` writes. Returns the figure paths.
    """
    from .closed_loop import ClosedLoopStability

    out = Path(out_dir)
    doc = json.loads((out / "summary.json").read_text())
    by_speed: dict[float, tuple[dict, dict]] = {}
    for case in doc["cases"]:
        speed, r = float(case["airspeed_kts"]), float(case["r"])
        stem = out / f"{speed:g}kts_r{r:g}"
        sims, stabs = by_speed.setdefault(speed, ({}, {}))
        sims[r] = ClosedLoopSimulation.load(f"{stem}_simulation.npz")
        stabs[r] = ClosedLoopStability.load(f"{stem}_stability.npz")
    before = set(out.glob("*.png"))
    for speed, (sims, stabs) in by_speed.items():
        _speed_figures(out, speed, sims, stabs)
    return sorted(set(out.glob("*.png")) | before)


def json_safe(doc):
    """Replace NaN/inf by None (strict JSON)."""
    if isinstance(doc, dict):
        return {k: json_safe(v) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [json_safe(v) for v in doc]
    if isinstance(doc, float) and not math.isfinite(doc):
        return None
    return doc
