"""Trim sweeps over airspeed by continuation, written point by point."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symrotor.core import checks, interrupt
from symrotor.core.results import ResultIO, atomic_write_text
from symrotor.core.units import deg, kts_to_ms, ms_to_kts

from .solver import (
    MAX_ADVANCE_RATIO,
    TrimError,
    TrimResult,
    max_airspeed,
    trim,
    with_drag_scale,
)

#: The trim quantities of a labelled sweep or envelope (``to_xarray``): name, unit and
#: the value of a :class:`~trim.solver.TrimResult` in that unit.
TRIM_VARIABLES = (
    ("collective", "deg", lambda p: deg(p.controls["theta0"])),
    ("longitudinal_cyclic", "deg", lambda p: deg(p.controls["theta1s"])),
    ("lateral_cyclic", "deg", lambda p: deg(p.controls["theta1c"])),
    ("tail_collective", "deg", lambda p: deg(p.controls["theta_tr"])),
    ("pitch", "deg", lambda p: deg(p.attitude["pitch"])),
    ("roll", "deg", lambda p: deg(p.attitude["roll"])),
    ("power", "kW", lambda p: p.power / 1e3),
    ("engine_power", "kW", lambda p: p.engine_power / 1e3),
)


@dataclass(frozen=True)
class SweepResult(ResultIO):
    """Trims over airspeed.

    Attributes
    ----------
    airspeeds : numpy.ndarray [m/s]
        Requested airspeeds.
    points : tuple of TrimResult
        The converged points, in airspeed order.
    failures : dict[str, str]
        Airspeed [m/s] (as text) -> error message of the points that failed (the
        sweep's ``summary.json`` keys them by the airspeed in knots, ``"150.0 kt"``).
    """

    airspeeds: np.ndarray
    points: tuple
    failures: dict

    def table(self) -> list[dict]:
        """One summary (the ``symrotor trim --json`` document) per converged point."""
        return [p.summary() for p in self.points]

    def to_xarray(self):
        """The sweep as an ``xarray.Dataset`` over the dimension ``airspeed_kts``.

        One variable per :data:`TRIM_VARIABLES` entry (units in its attributes), NaN
        where the point failed; ``converged`` [bool]; the attribute ``failures`` maps
        the failed airspeeds (``"150.0 kt"``) to their reasons. Needs the extra
        ``symrotor[dask]`` (xarray).
        """
        from symrotor.core.labelled import coordinate, require, variable

        xr = require("xarray")
        found = {_file_name(p.airspeed): p for p in self.points}
        points = [found.get(_file_name(v)) for v in self.airspeeds]
        data = {name: variable(("airspeed_kts",), np.array(
            [np.nan if p is None else value(p) for p in points]), unit)
            for name, unit, value in TRIM_VARIABLES}
        data["converged"] = variable(("airspeed_kts",), np.array([p is not None
                                                                  for p in points]), "-")
        failures = {f"{ms_to_kts(float(v)):.1f} kt": msg for v, msg in self.failures.items()}
        return xr.Dataset(data, coords={"airspeed_kts": coordinate(
            "airspeed_kts", ms_to_kts(np.asarray(self.airspeeds, dtype=float)))},
            attrs={"failures": failures})

    def plot_power(self):
        """Power required [kW] against airspeed [kt] (main, tail, total)."""
        import matplotlib.pyplot as plt

        v = [ms_to_kts(p.airspeed) for p in self.points]
        fig, ax = plt.subplots(figsize=(7, 4.5))
        ax.plot(v, [p.power / 1e3 for p in self.points], "o-", label="total")
        ax.plot(v, [p.power_main / 1e3 for p in self.points], "s--", label="main rotor")
        ax.plot(v, [p.power_tail / 1e3 for p in self.points], "^--", label="tail rotor")
        ax.set_xlabel("airspeed [kt]")
        ax.set_ylabel("shaft power [kW]")
        ax.set_title("power required")
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        return fig

    def plot_controls(self):
        """Controls and attitudes [deg] against airspeed [kt]."""
        import matplotlib.pyplot as plt

        v = [ms_to_kts(p.airspeed) for p in self.points]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
        for name, label in (("theta0", "collective theta0"), ("theta1s", "longitudinal theta1s"),
                            ("theta1c", "lateral theta1c"), ("theta_tr", "tail collective")):
            a1.plot(v, [deg(p.controls[name]) for p in self.points], "o-", label=label)
        for name in ("pitch", "roll"):
            a2.plot(v, [deg(p.attitude[name]) for p in self.points], "o-", label=name)
        for ax, title in ((a1, "controls [deg]"), (a2, "attitude [deg]")):
            ax.set_xlabel("airspeed [kt]")
            ax.set_title(title)
            ax.grid(True, alpha=0.3)
            ax.legend()
        fig.tight_layout()
        return fig


def sweep(model, airspeeds, *, harmonics: int | None = None, drag_scale: float | None = None,
          path: str | Path | None = None, progress: bool = True, resume: bool = True,
          on_point=None,
          **trim_options) -> SweepResult:
    """Trim at each airspeed by continuation from the nearest solved one.

    Parameters
    ----------
    model : SymbolicModel
    airspeeds : array_like [m/s]
        Solved in increasing order; each starts from the last converged point (the
        analytic guess for the first, or after a failure). Every airspeed must be in
        [0, :func:`trim.solver.max_airspeed`] (checked before any work).
    harmonics : int or None
    drag_scale : float or None
        Fuselage drag multiplier (rebuilds the model), e.g. < 1 for 170 kt.
    path : str or Path or None
        Directory: every converged point is written as ``trim_<kts>kt.npz`` as soon as
        it is solved, with ``summary.json`` (points, failures keyed by the airspeed in
        knots, and what the sweep was run with) rewritten after each point, so an
        interrupted sweep keeps what it finished.
    progress : bool
        One line per point on stderr.
    resume : bool
        When ``path`` holds a sweep of the same model and options, its finished
        points are loaded instead of solved again (an interrupted sweep continues);
        otherwise, or with ``resume=False``, the previous sweep's files are removed
        first and a note says so (no stale points beside new ones).
    on_point : callable, optional
        ``on_point(airspeed, point, error)`` after each airspeed [m/s] is attempted:
        its TrimResult and None, or None and the TrimError; e.g. to analyse and write
        each point as soon as it is trimmed (``symrotor campbell``). Points kept from
        an earlier run are passed as well.

    Raises
    ------
    ValidationError
        An airspeed outside the range (before any work).
    KeyboardInterrupt
        Ctrl-C: ``summary.json`` records the finished points and ``"interrupted": true``.
    """
    model = with_drag_scale(model, drag_scale)
    v_all = np.sort(checks.airspeeds(airspeeds, "airspeeds", maximum=max_airspeed(model.config),
                                     unit="m/s", reason=f"advance ratio <= {MAX_ADVANCE_RATIO:g}"))
    out = Path(path) if path is not None else None
    run = _run_identity(model, harmonics, trim_options)
    done = _previous_points(out, run, resume, progress, {_file_name(v) for v in v_all})
    points: list[TrimResult] = []
    failures: dict[str, str] = {}
    previous = None
    try:
        with interrupt.watch():  # also a Ctrl-C that CasADi's argument conversion swallowed
            for k, v in enumerate(v_all):
                interrupt.check()
                previous = _sweep_point(model, v, k, v_all.size, harmonics, previous, done,
                                        points, failures, out, run, progress, trim_options,
                                        on_point)
            interrupt.check()
    except KeyboardInterrupt:
        _write(out, points, failures, run, interrupted=True)
        raise
    return SweepResult(airspeeds=v_all, points=tuple(points), failures=failures)


def _sweep_point(model, v, k, n, harmonics, previous, done, points, failures, out, run,
                 progress, options, on_point):
    """Solve (or take from an earlier run) one point; returns the next continuation start."""
    start = time.perf_counter()
    point, error = done.get(_file_name(v)), None
    if point is not None:
        points.append(point)
        _report(progress, k, n, v, f"kept from {out} (earlier run)", start)
    else:
        point, error = _attempt(model, v, harmonics, previous, options)
        if point is None:
            failures[f"{v:.4f}"] = str(error)
            _report(progress, k, n, v, f"FAILED ({error.status})", start)
        else:
            if out is not None:
                point.save(out / _file_name(v))
            points.append(point)  # listed in summary.json only once its file is written
            _report(progress, k, n, v, f"power {point.power / 1e3:.1f} kW", start)
        _write(out, points, failures, run)
    if on_point is not None:
        on_point(float(v), point, error)
    return point


def _file_name(v: float) -> str:
    return f"trim_{ms_to_kts(v):06.1f}kt.npz"


def _run_identity(model, harmonics, options) -> dict:
    """What determines the sweep's points besides the airspeeds (JSON, for resuming)."""
    run = {"model": model.name, "model_digest": model.definition_digest,
           "harmonics": harmonics, "options": {k: repr(v) for k, v in sorted(options.items())}}
    if model.parameters is not None:  # one definition serves every value: tell them apart
        run["parameters"] = {k: repr(v) for k, v in model.parameters.as_dict().items()}
    return run


def _previous_points(out, run, resume, progress, wanted) -> dict:
    """Points of an earlier sweep in ``out`` with the same identity that this sweep wants
    again: {file name: point}. Every other point file of the earlier sweep is removed."""
    if out is None or not (out / "summary.json").exists():
        return {}
    try:
        old = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        old = None
    old = old if isinstance(old, dict) else {}
    files = old.get("files")
    if not isinstance(files, list):  # written before the list was kept: from the points
        files = [_file_name(kts_to_ms(float(p["airspeed_kts"])))
                 for p in old.get("points", []) if isinstance(p, dict) and "airspeed_kts" in p]
    same = resume and old.get("run") == run and run["model_digest"] is not None
    kept = {}
    for name in (Path(str(f)).name for f in files):
        if same and name in wanted:
            try:
                kept[name] = TrimResult.load(out / name)
                continue
            except (OSError, ValueError):
                pass
        (out / name).unlink(missing_ok=True)
    if progress:
        print(f"[sweep] {out}: " + (
            f"resuming the earlier sweep: {len(kept)} finished point(s) kept, "
            f"{len(files) - len(kept)} removed" if same else
            f"overwriting the earlier sweep ({len(files)} point file(s) removed: "
            "other model or options)"), file=sys.stderr, flush=True)
    return kept


def _attempt(model, v, harmonics, previous, options):
    """Trim from the previous point; if that fails, once more from the analytic guess.

    Unless the caller says otherwise, trim's own continuation from hover (after a failed
    cold start) does not halve its failed steps here: the sweep already continues over
    airspeed, and every point beyond the trimmable range would pay for the halvings
    again (2-3x the time of a failed point)."""
    options = {"continuation_halvings": 0, **options}
    error = None
    for start in ((previous, None) if previous is not None else (None,)):
        try:
            return trim(model, float(v), harmonics=harmonics, guess=start, **options), None
        except TrimError as exc:
            error = exc
    return None, error


def _report(progress, k, n, v, text, start):
    if progress:
        print(f"[sweep {k + 1}/{n}] {ms_to_kts(v):6.1f} kt: {text} "
              f"({time.perf_counter() - start:.1f} s)", file=sys.stderr, flush=True)


def _write(out, points, failures, run, interrupted=False):
    if out is None:
        return
    doc = {"points": [p.summary() for p in points],
           # keyed by the airspeed in knots, like the file names and the command line
           "failures": {f"{ms_to_kts(float(v)):.1f} kt": msg for v, msg in failures.items()},
           "files": [_file_name(p.airspeed) for p in points],
           "interrupted": bool(interrupted), "run": run}
    atomic_write_text(out / "summary.json", json.dumps(doc, indent=2))
