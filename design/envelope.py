"""Flight-envelope studies on Dask: airspeed x gross mass x altitude, labelled, resumable.

A grid of configurations (gross mass, ISA altitude) and airspeeds is cut into one task
per configuration. A task runs the airspeed continuation of :func:`trim.sweep` and, at
each trimmed point, the fixed-frame linear model, its Floquet exponents, the power
margin against the engines' rating and the retreating-blade stall margin (and, with
HHC weights R, the closed loop of each). Tasks carry configurations and results
(numbers and arrays), never CasADi objects: each worker process builds or loads the
compiled helicopter once (:func:`worker_model`) and gives it other runtime parameters
(:meth:`~symrotor.core.model.SymbolicModel.with_parameters`, no compile) per task.

The client is the one writer of the zarr store. The store is created with one chunk
per configuration (the whole airspeed, mode and r axes, one mass, one altitude), and
each finished task is written into its own region, its ``done`` flag last. A region's
chunks belong to that configuration alone, so writes never overlap, and a write cut
short by an interruption leaves its flag unset: the store opens, every flagged
configuration is complete, and a rerun computes only the others (resume). A failed
point is recorded with its reason (``failure``) and does not stop the rest; a worker
that dies loses its running task only (Dask runs it again elsewhere).

``design.envelope.envelope`` is the API, ``symrotor envelope`` the command
(docs/envelope.md).
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import time
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from symrotor.core import checks, interrupt
from symrotor.core.errors import ValidationError
from symrotor.core.numpy_call import MAP_THREADS, THREADS_VARIABLE

__all__ = ["ConfigurationResult", "EnvelopeGrid", "EnvelopeResult", "envelope",
           "run_configuration", "stall_margin", "worker_model"]

#: Frame of the linear models whose Floquet exponents the envelope records.
FRAME = "fixed"
#: Harmonic of the HHC loop of the closed-loop cases (per rev; N = 4 blades).
HHC_PER_REV = 4


# -- the grid -------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnvelopeGrid:
    """The points of an envelope study.

    Attributes
    ----------
    airspeeds_kts : tuple of float [kt]
        Strictly increasing; each configuration is trimmed over them by continuation.
    masses_kg : tuple of float [kg]
        Gross masses (``fuselage.mass``), strictly increasing.
    altitudes_m : tuple of float [m]
        ISA pressure altitudes (density and speed of sound), strictly increasing.
    r_values : tuple of float [-]
        HHC control weights R of the closed-loop cases (Q = I); empty: open loop only.
    """

    airspeeds_kts: tuple
    masses_kg: tuple
    altitudes_m: tuple
    r_values: tuple = ()

    @property
    def configurations(self) -> list[tuple[int, int]]:
        """(mass index, altitude index) of every task."""
        return [(i, j) for i in range(len(self.masses_kg)) for j in range(len(self.altitudes_m))]

    @property
    def n_points(self) -> int:
        """Airspeeds x masses x altitudes (the closed-loop cases not counted)."""
        return len(self.airspeeds_kts) * len(self.masses_kg) * len(self.altitudes_m)

    def document(self) -> dict:
        """JSON of the grid (the store's identity for resuming)."""
        return {"airspeeds_kts": list(self.airspeeds_kts), "masses_kg": list(self.masses_kg),
                "altitudes_m": list(self.altitudes_m), "r": list(self.r_values)}


def _axis(values, name: str, *, low, high, unit: str, allow_empty: bool = False) -> tuple:
    arr = np.asarray(values, dtype=float).reshape(-1) if values is not None else np.zeros(0)
    if arr.size == 0 and not allow_empty:
        raise ValidationError(f"{name} must hold at least one value [{unit}]")
    for v in arr:
        checks.finite_number(float(v), name, low=low, high=high, unit=unit)
    if np.any(np.diff(arr) <= 0):
        raise ValidationError(f"{name} must be strictly increasing, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def check_grid(grid: EnvelopeGrid, config) -> EnvelopeGrid:
    """``grid`` with every axis checked against ``config``; raises before any work.

    Airspeeds in [0, advance ratio 0.5] of the configuration, altitudes in the ISA
    troposphere [0, 11000] m, R >= 0, every axis non-empty (R may be) and strictly
    increasing, and every (mass, altitude) a valid configuration (the configuration's
    own checks and messages: the mass range of ``fuselage.mass`` and its cross checks).

    Raises
    ------
    ValidationError
    """
    from symrotor.core.units import ISA_TROPOPAUSE, ms_to_kts
    from trim.solver import MAX_ADVANCE_RATIO, max_airspeed

    checks.airspeeds(grid.airspeeds_kts, "airspeeds_kts",
                     maximum=ms_to_kts(max_airspeed(config)), unit="kt",
                     reason=f"advance ratio <= {MAX_ADVANCE_RATIO:g} of configuration "
                            f"{config.name!r}")
    speeds = _axis(grid.airspeeds_kts, "airspeeds_kts", low=0.0, high=None, unit="kt")
    masses = _axis(grid.masses_kg, "masses_kg", low=0.0, high=None, unit="kg")
    altitudes = _axis(grid.altitudes_m, "altitudes_m", low=0.0, high=ISA_TROPOPAUSE, unit="m")
    r_values = _axis(grid.r_values, "r_values", low=0.0, high=None, unit="-", allow_empty=True)
    for mass in masses:
        configured(config, mass, altitudes[0])  # the configuration's range and cross checks
    return EnvelopeGrid(speeds, masses, altitudes, r_values)


def configured(config, mass_kg: float, altitude_m: float):
    """``config`` at a gross mass [kg] and ISA altitude [m] (validated by the
    configuration itself)."""
    from symrotor.core.units import isa_density, isa_speed_of_sound

    return config.replace(fuselage={"mass": float(mass_kg)},
                          environment={"density": isa_density(altitude_m),
                                       "speed_of_sound": isa_speed_of_sound(altitude_m)})


# -- one task: a configuration over airspeed -------------------------------------------------
@dataclass(frozen=True)
class ConfigurationResult:
    """What one task returns: a configuration's points over airspeed (numbers only).

    Attributes
    ----------
    mass_index, altitude_index : int
        The configuration's position in the grid.
    trim : ndarray (n_speeds, n_trim) [units of ``trim.sweep.TRIM_VARIABLES``]
        NaN rows where the point failed.
    exponents : ndarray (n_speeds, n_modes) complex [1/s]
        Open-loop Floquet exponents (fixed frame), decreasing real part; NaN where failed.
    power_margin : ndarray (n_speeds,) [kW]
        Engines' maximum continuous power minus the engine power required.
    stall_margin : ndarray (n_speeds,) [deg]
        Smallest (stall angle at the section's Mach number - section angle of attack)
        over the stations, blades and the revolution (:func:`stall_margin`).
    plants : tuple
        With HHC weights R in the grid: per airspeed, None (failed) or the
        :class:`HHCPlant` its closed-loop cases need; empty otherwise.
    failures : tuple of str
        Per airspeed, "" or why the point has no values.
    seconds : float [s]
        Wall time of the task on its worker.
    """

    mass_index: int
    altitude_index: int
    trim: np.ndarray
    exponents: np.ndarray
    power_margin: np.ndarray
    stall_margin: np.ndarray
    plants: tuple
    failures: tuple
    seconds: float = 0.0


@dataclass(frozen=True)
class HHCPlant:
    """What the closed-loop cases of one point need (numbers only, no CasADi).

    Attributes
    ----------
    plant : LinearizedSystem
        Fixed frame, IBC inputs, CG outputs (:mod:`design.tmatrix`).
    t_matrix : TMatrix
        Its HTF T-matrix at the HHC harmonic.
    rotor_speed : float [rad/s]
    """

    plant: object
    t_matrix: object
    rotor_speed: float


@dataclass(frozen=True)
class ClosedLoopCase:
    """One closed-loop case (a task of its own): a point's HHC loop at weight R.

    Attributes
    ----------
    mass_index, altitude_index, speed_index, r_index : int
        Its position in the grid.
    max_real : float [1/s]
        Largest real part of the closed loop's Floquet exponents (NaN: failed).
    failure : str
        "" or why it has no value.
    """

    mass_index: int
    altitude_index: int
    speed_index: int
    r_index: int
    max_real: float
    failure: str = ""


@functools.lru_cache(maxsize=4)
def worker_model(config_path: str | None = None):
    """The helicopter of ``config_path`` (None: the default set), built or loaded once per
    process: every task of a worker reuses it with its own runtime parameters."""
    from symrotor.physics.helicopter import default_helicopter
    from symrotor.physics.params import load_config

    return default_helicopter(load_config(config_path))


def stall_margin(model, point, *, n_azimuth: int = 72) -> float:
    """Retreating-blade stall margin of a trim [rad]: the smallest alpha_stall(M) - alpha.

    Over ``n_azimuth`` samples of the revolution and every aerodynamic station of every
    blade, alpha is the section's circulatory angle of attack and M its Mach number
    (``model.info["section_flow"]``), alpha_stall(M) the airfoil table's static-stall
    angle at that Mach number (:meth:`~symrotor.physics.airfoil.AirfoilTable.stall_angle`).
    The smallest margin lies on the retreating side. Sections in reverse flow (the
    inboard retreating blade at high advance ratio) are left out:
    their angle is measured from the trailing edge and is not a stall of the lifting
    section. Negative: some section is past c_l,max. Sections in reverse flow
    are those with ``abs(alpha) > pi / 2``.
    """
    from symrotor.physics.airfoil import load_airfoil

    flow = model.info.get("section_flow")
    if flow is None:
        return math.nan
    t = np.arange(n_azimuth) * point.period / n_azimuth
    X = point.orbit(t)
    p = np.tile(model.parameter_vector[:, None], (1, t.size))
    alpha, mach = (np.asarray(o) for o in flow.map(t.size)(
        X, np.tile(point.inputs[:, None], (1, t.size)), p, t[None, :]))
    forward = np.abs(alpha) < np.pi / 2
    stall = load_airfoil(model.config.rotor.airfoil).stall_angle(mach[forward])
    return float(np.min(stall - alpha[forward]))


def _hhc_plant(model, point) -> HHCPlant:
    from design.tmatrix import CG_OUTPUTS, IBC_INPUTS, htf_t_matrix
    from symrotor.dynamics.linearization import linearize

    plant = linearize(model, point, FRAME, inputs=IBC_INPUTS, outputs=CG_OUTPUTS)
    return HHCPlant(plant, htf_t_matrix(plant, revolution_period=model.revolution_period),
                    float(model.rotor_speed))


def closed_loop_case(hhc: HHCPlant, r: float, indices: tuple) -> ClosedLoopCase:
    """One task: the HHC loop (Q = I, R = r I, 4/rev) closed around a point's plant, and
    the largest real part of its Floquet exponents (``indices``: mass, altitude,
    speed, r)."""
    from design.closed_loop import weight_sweep

    try:
        sweep = weight_sweep(hhc.plant, hhc.t_matrix, [float(r)], per_rev=HHC_PER_REV,
                             rotor_speed=hhc.rotor_speed)
        return ClosedLoopCase(*indices, float(sweep.results[0].max_real))
    except Exception as exc:  # noqa: BLE001 - recorded; the other cases go on
        return ClosedLoopCase(*indices, math.nan, f"{type(exc).__name__}: {exc}")


@dataclass(frozen=True)
class _Point:
    """One trimmed point's values (inside a task)."""

    trim: list
    exponents: np.ndarray
    power_margin: float
    stall_margin: float
    hhc: HHCPlant | None


def _analyse_point(model, config, point, closed_loop: bool) -> _Point:
    """Linear model, Floquet exponents and margins of one trim (and its HHC plant)."""
    from symrotor.core.units import deg
    from symrotor.dynamics.linearization import linearize
    from trim.sweep import TRIM_VARIABLES

    # with closed-loop cases one linear model serves both (the same A)
    hhc = _hhc_plant(model, point) if closed_loop else None
    plant = hhc.plant if closed_loop else linearize(model, point, FRAME, inputs=(),
                                                    outputs=())
    return _Point([value(point) for _, _, value in TRIM_VARIABLES], plant.floquet().exponents,
                  (config.engine.power_available - point.engine_power) / 1e3,
                  deg(stall_margin(model, point)), hhc)


def _task_model(grid: EnvelopeGrid, mass_index: int, altitude_index: int, config_path):
    """The worker's model at the task's mass and air, and that configuration."""
    base = worker_model(config_path)
    config = configured(base.config, grid.masses_kg[mass_index], grid.altitudes_m[altitude_index])
    env = config.environment
    model = base.with_parameters(fuselage={"mass": config.fuselage.mass},
                                 environment={"density": env.density,
                                              "speed_of_sound": env.speed_of_sound})
    return model, config


def run_configuration(grid: EnvelopeGrid, mass_index: int, altitude_index: int,
                      config_path: str | None = None) -> ConfigurationResult:
    """One task: the configuration (mass, altitude) of ``grid`` over its airspeeds.

    Runs where it is called (a Dask worker, or the client for a serial run); the model
    comes from :func:`worker_model`. Failures of single points are recorded. With HHC
    weights in the grid the result carries each point's :class:`HHCPlant`, whose
    closed-loop cases are tasks of their own (:func:`closed_loop_case`).
    """
    import trim as trim_pkg
    from symrotor.core.units import kts_to_ms
    from symrotor.dynamics.linearization import IGNORABLE_STATES
    from trim.sweep import TRIM_VARIABLES

    start = time.perf_counter()
    model, config = _task_model(grid, mass_index, altitude_index, config_path)
    speeds = kts_to_ms(np.asarray(grid.airspeeds_kts, dtype=float))
    points: list = [None] * speeds.size
    failures = [""] * speeds.size
    index = {float(v): k for k, v in enumerate(speeds)}

    def analyse(airspeed, point, error):
        k = index[airspeed]
        try:
            if point is None:
                raise RuntimeError(f"trim failed: {error}")
            points[k] = _analyse_point(model, config, point, bool(grid.r_values))
        except Exception as exc:  # noqa: BLE001 - recorded; the other points go on
            failures[k] = str(exc) if point is None else f"{type(exc).__name__}: {exc}"

    trim_pkg.sweep(model, speeds, progress=False, on_point=analyse)
    # one exponent per state of the linear model, also when every point failed (the
    # store's mode axis is made from the first result to arrive)
    n_modes = sum(name not in IGNORABLE_STATES for name in model.state_names)
    column = lambda get, width=None, fill=np.nan: np.array(
        [get(p) if p is not None else np.full(width, fill) if width else fill
         for p in points])
    return ConfigurationResult(
        mass_index, altitude_index,
        trim=column(lambda p: p.trim, len(TRIM_VARIABLES)).reshape(speeds.size, -1),
        exponents=column(lambda p: p.exponents, n_modes, np.nan + 0j).reshape(speeds.size, -1),
        power_margin=column(lambda p: p.power_margin),
        stall_margin=column(lambda p: p.stall_margin),
        plants=tuple(None if p is None else p.hhc for p in points) if grid.r_values else (),
        failures=tuple(failures), seconds=time.perf_counter() - start)


# -- the store (client side, the one writer) --------------------------------------------------
_STORE_VERSION = 1


def _template(grid: EnvelopeGrid, n_modes: int, config_name: str):
    """The empty Dataset of the store (NaN, nothing done), one chunk per configuration."""
    from symrotor.core.labelled import coordinate, require, variable
    from trim.sweep import TRIM_VARIABLES

    xr = require("xarray")
    dims = ("airspeed_kts", "mass_kg", "altitude_m")
    shape = tuple(len(a) for a in (grid.airspeeds_kts, grid.masses_kg, grid.altitudes_m))
    full = lambda *extra: np.full(shape + extra, np.nan)
    data = {name: variable(dims, full(), unit) for name, unit, _ in TRIM_VARIABLES}
    data.update({
        "exponent_real": variable(dims + ("mode",), full(n_modes), "1/s",
                                  "open-loop Floquet exponents, fixed frame, decreasing"),
        "exponent_imag": variable(dims + ("mode",), full(n_modes), "rad/s",
                                  "folded into (-Omega N / 2, Omega N / 2]"),
        "max_real": variable(dims, full(), "1/s", "largest open-loop Floquet real part"),
        "power_margin": variable(dims, full(), "kW", "engines' maximum continuous power "
                                 "minus engine power required"),
        "stall_margin": variable(dims, full(), "deg", "smallest stall angle minus section "
                                 "angle of attack (retreating blade)"),
        "failure": variable(dims, np.full(shape, "", dtype=object), "-",
                            "why the point has no values (empty: it has)"),
        "done": variable(dims[1:], np.zeros(shape[1:], dtype=bool), "-",
                         "the configuration's region is complete"),
    })
    coords = {"airspeed_kts": coordinate("airspeed_kts", np.array(grid.airspeeds_kts)),
              "mass_kg": coordinate("mass_kg", np.array(grid.masses_kg)),
              "altitude_m": coordinate("altitude_m", np.array(grid.altitudes_m)),
              "mode": coordinate("mode", np.arange(n_modes))}
    if grid.r_values:
        data["closed_loop_max_real"] = variable(dims + ("r",), full(len(grid.r_values)),
                                                "1/s", "largest closed-loop Floquet real "
                                                "part of the HHC loop (Q = I, R = r I)")
        data["closed_loop_failure"] = variable(
            dims + ("r",), np.full(shape + (len(grid.r_values),), "", dtype=object), "-",
            "why the closed-loop case has no value (empty: it has)")
        coords["r"] = coordinate("r", np.array(grid.r_values))
    attrs = {"grid": json.dumps(grid.document()), "configuration": config_name,
             "store_version": _STORE_VERSION}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _chunks(ds) -> dict:
    """One chunk per configuration: whole along every axis but mass and altitude."""
    return {name: {"chunks": tuple(1 if d in ("mass_kg", "altitude_m") else ds.sizes[d]
                                   for d in var.dims)}
            for name, var in ds.variables.items() if var.dims}


def _point_label(grid: EnvelopeGrid, i: int, j: int, k: int) -> str:
    """``"40 kt, 2200 kg, 0 m"``: the key of a point in the failures of a run."""
    return (f"{grid.airspeeds_kts[k]:g} kt, {grid.masses_kg[i]:g} kg, "
            f"{grid.altitudes_m[j]:g} m")


def _earlier_run(store: Path, grid: EnvelopeGrid) -> tuple[set, dict] | None:
    """The finished (mass, altitude) indices of an earlier run of the same grid in
    ``store`` and the failures recorded there; None when there is no store yet."""
    from symrotor.core.labelled import require

    xr = require("xarray")
    if not store.exists() or not any(store.iterdir()):
        return None
    try:
        with xr.open_zarr(store, consolidated=False) as old:
            same = json.loads(old.attrs.get("grid", "{}")) == grid.document()
            done = np.asarray(old["done"].values) if same else None
            why = np.asarray(old["failure"].values) if same else None
            why_closed = (np.asarray(old["closed_loop_failure"].values)
                          if same and "closed_loop_failure" in old else None)
    except Exception as exc:  # noqa: BLE001 - any unreadable store: say which and why
        raise ValidationError(f"out: {store} is not an envelope store that can be resumed "
                              f"({type(exc).__name__}: {exc}); give another --out") from None
    if done is None:
        raise ValidationError(f"out: {store} holds an envelope of another grid; give "
                              "another --out (a rerun of the same grid resumes)")
    finished = {(int(i), int(j)) for i, j in zip(*np.nonzero(done), strict=True)}
    failures = {}
    for i, j in sorted(finished):
        for k in range(len(grid.airspeeds_kts)):
            label = _point_label(grid, i, j, k)
            if why[k, i, j]:
                failures[label] = str(why[k, i, j])
            for n, r in enumerate(grid.r_values if why_closed is not None else ()):
                if why_closed[k, i, j, n] and not why[k, i, j]:
                    failures[f"{label}, r {r:g}"] = str(why_closed[k, i, j, n])
    return finished, failures


def _create_store(store: Path, template) -> None:
    """Write the empty store beside ``store`` and move it there: a store is complete or
    absent, never half made (an interruption leaves a hidden temporary directory)."""
    import shutil
    import tempfile

    from symrotor.core.results import default_mode

    store.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=store.parent, prefix=f".{store.name}.", suffix=".tmp"))
    try:
        tmp.chmod(default_mode(directory=True))  # mkdtemp makes it 0700
        template.to_zarr(tmp, mode="w", consolidated=False, encoding=_chunks(template))
        if store.exists():
            store.rmdir()  # empty (an earlier store would have been resumed)
        tmp.rename(store)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


_DIMS = ("airspeed_kts", "mass_kg", "altitude_m")


def _region(i: int, j: int) -> dict:
    return {"mass_kg": slice(i, i + 1), "altitude_m": slice(j, j + 1)}


def _cube(values) -> np.ndarray:
    """Per-airspeed values (n_speeds, ...) as one configuration's region."""
    return np.asarray(values)[:, None, None, ...]


def _write(store: Path, i: int, j: int, data: dict) -> None:
    from symrotor.core.labelled import require

    require("xarray").Dataset(data).to_zarr(store, region=_region(i, j), consolidated=False)


def _write_open_loop(store: Path, result: ConfigurationResult) -> None:
    """A configuration's trims, exponents and margins into its region of the store."""
    from trim.sweep import TRIM_VARIABLES

    data = {name: (_DIMS, _cube(result.trim[:, k]))
            for k, (name, _, _) in enumerate(TRIM_VARIABLES)}
    real = result.exponents.real
    found = ~np.isnan(real).all(axis=1)
    data.update({
        "exponent_real": (_DIMS + ("mode",), _cube(real)),
        "exponent_imag": (_DIMS + ("mode",), _cube(result.exponents.imag)),
        "max_real": (_DIMS, _cube(np.where(found, np.max(np.where(found[:, None], real, 0.0),
                                                          axis=1, initial=-np.inf), np.nan))),
        "power_margin": (_DIMS, _cube(result.power_margin)),
        "stall_margin": (_DIMS, _cube(result.stall_margin)),
        "failure": (_DIMS, _cube(np.array(result.failures, dtype=object)))})
    _write(store, result.mass_index, result.altitude_index, data)


def _write_closed_loop(store: Path, i: int, j: int, values, failures) -> None:
    _write(store, i, j, {"closed_loop_max_real": (_DIMS + ("r",), _cube(values)),
                         "closed_loop_failure": (_DIMS + ("r",), _cube(failures))})


def _mark_done(store: Path, i: int, j: int) -> None:
    """The configuration's flag, written after all of its values."""
    _write(store, i, j, {"done": (("mass_kg", "altitude_m"), np.ones((1, 1), dtype=bool))})


class _Writer:
    """The client's one writer of the store: open-loop regions as their tasks finish,
    the closed-loop values of a configuration once all of its cases are in, then its
    ``done`` flag."""

    def __init__(self, store: Path, grid: EnvelopeGrid, config_name: str, created: bool,
                 failures: dict):
        self.store, self.grid, self.config_name, self.created = store, grid, config_name, created
        self.pending: dict = {}   # (i, j) -> cases still running
        self.closed: dict = {}    # (i, j) -> (values, failures) of the cases
        self.failures = dict(failures)

    def configuration(self, result: ConfigurationResult) -> list:
        """Write the open-loop values; return the closed-loop cases to run, as
        (HHCPlant, r, indices)."""
        if not self.created:  # the mode axis is known from the first result
            _create_store(self.store, _template(self.grid, result.exponents.shape[1],
                                                self.config_name))
            self.created = True
        _write_open_loop(self.store, result)
        key = (result.mass_index, result.altitude_index)
        self._record(key, result.failures)
        cases = [(hhc, r, (*key, k, n)) for k, hhc in enumerate(result.plants)
                 if hhc is not None for n, r in enumerate(self.grid.r_values)]
        n_v, n_r = len(self.grid.airspeeds_kts), len(self.grid.r_values)
        failed = np.array([["" if hhc is not None else "no plant: the point failed"] * n_r
                           for hhc in (result.plants or [None] * n_v)], dtype=object)
        self.closed[key] = (np.full((n_v, n_r), np.nan), failed.reshape(n_v, n_r))
        self.pending[key] = len(cases)
        if not cases:
            self._finish(key)
        return cases

    def case(self, case: ClosedLoopCase) -> None:
        key = (case.mass_index, case.altitude_index)
        values, failures = self.closed[key]
        values[case.speed_index, case.r_index] = case.max_real
        failures[case.speed_index, case.r_index] = case.failure
        if case.failure:
            r = self.grid.r_values[case.r_index]
            label = _point_label(self.grid, *key, case.speed_index)
            self.failures[f"{label}, r {r:g}"] = case.failure
        self.pending[key] -= 1
        if self.pending[key] == 0:
            self._finish(key)

    def _finish(self, key) -> None:
        if self.grid.r_values:
            _write_closed_loop(self.store, *key, *self.closed[key])
        _mark_done(self.store, *key)
        del self.pending[key], self.closed[key]

    def _record(self, key, failures) -> None:
        for k, why in enumerate(failures):
            if why:
                self.failures[_point_label(self.grid, *key, k)] = why


# -- the client -------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnvelopeResult:
    """What an envelope run did.

    Attributes
    ----------
    store : Path
        The zarr store (open it with ``xarray.open_zarr(store, consolidated=False)``).
    grid : EnvelopeGrid
    computed, kept : int
        Configurations computed by this run, and kept from an earlier one.
    failures : dict
        ``"<kts> kt, <kg> kg, <m> m"`` (``", r <R>"`` for a closed-loop case) -> reason, of
        every failed point in the store (this run's and the kept configurations').
    seconds : float [s]
        Wall time of the run.
    workers : int
        Dask workers of the cluster (0: serial in this process).
    """

    store: Path
    grid: EnvelopeGrid
    computed: int
    kept: int
    failures: dict = field(default_factory=dict)
    seconds: float = 0.0
    workers: int = 0

    def to_xarray(self):
        """The store's Dataset (loaded)."""
        from symrotor.core.labelled import require

        with require("xarray").open_zarr(self.store, consolidated=False) as ds:
            return ds.load()

    def document(self) -> dict:
        """The ``symrotor envelope --json`` document."""
        return {"store": str(self.store), **self.grid.document(),
                "configurations_computed": self.computed, "configurations_kept": self.kept,
                "points": self.grid.n_points, "failures": dict(self.failures),
                "seconds": self.seconds, "workers": self.workers}


def _say(progress: bool, message: str) -> None:
    if progress:
        print(f"symrotor envelope: {message}", file=sys.stderr, flush=True)


def connect(*, workers: int | None = None, scheduler: str | None = None,
            timeout: float = 10.0):
    """A Dask client: of an existing scheduler at ``scheduler``, else of a new
    LocalCluster of ``workers`` processes (one thread each). Refused with a
    ValidationError when the scheduler cannot be reached within ``timeout`` [s]."""
    from symrotor.core.labelled import require

    distributed = require("distributed")
    if scheduler is not None:
        try:
            return distributed.Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValidationError(f"--scheduler: cannot reach the Dask scheduler at "
                                  f"{scheduler!r} within {timeout:g} s ({exc})") from None
    n = checks.integer(workers if workers is not None else 1, "workers", low=1)
    # Each worker's mapped Jacobians run on threads (symrotor.core.numpy_call.MAP_THREADS):
    # share the cores among the workers instead of giving every worker all of them.
    threads = max(1, min(MAP_THREADS, (os.cpu_count() or 1) // n))
    cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None,
                                       env={THREADS_VARIABLE: str(threads)})
    return distributed.Client(cluster)


def envelope(grid: EnvelopeGrid, out, *, config_path=None, workers: int | None = None,
             scheduler: str | None = None, client=None, progress: bool = True,
             resume: bool = True, timeout: float = 10.0) -> EnvelopeResult:
    """Run an envelope study on Dask and write its zarr store.

    Parameters
    ----------
    grid : EnvelopeGrid
        Checked against the configuration first (:func:`check_grid`).
    out : path
        The zarr store (a directory). A store of the same grid is resumed: its finished
        configurations are kept. A store of another grid is refused.
    config_path : path, optional
        Helicopter configuration TOML (default: the BO-105-like set); read by the
        workers (the path must be readable there).
    workers : int, optional
        Workers of a new LocalCluster (default 1); 0 runs serially in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``), instead of a
        LocalCluster.
    client : distributed.Client, optional
        A client to use (not closed here); instead of ``workers``/``scheduler``.
    progress : bool
        One line per finished configuration on stderr.
    resume : bool
        False: refuse an existing store instead of resuming it.
    timeout : float [s]
        How long to try reaching ``scheduler``.

    Returns
    -------
    EnvelopeResult

    Raises
    ------
    ValidationError
        A bad grid, an unwritable or foreign store, an unreachable scheduler: before any
        work.
    KeyboardInterrupt
        Ctrl-C: the configurations finished so far are in the store.
    """
    from symrotor.physics.params import load_config

    started = time.perf_counter()
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise ValidationError("give one of workers, scheduler and client")
    config = load_config(config_path)
    grid = check_grid(grid, config)
    store = checks.output_directory(out, "out")
    earlier = _earlier_run(store, grid)
    if earlier is not None and not resume:
        raise ValidationError(f"out: {store} exists (resume=False)")
    done, kept_failures = earlier if earlier is not None else (None, {})
    todo = [c for c in grid.configurations if done is None or c not in done]
    kept = 0 if done is None else len(done)
    _say(progress, f"{len(grid.configurations)} configurations x {len(grid.airspeeds_kts)} "
                   f"airspeeds into {store}" + (f"; {kept} kept from the earlier run"
                                                 if kept else ""))
    path = None if config_path is None else str(Path(config_path).resolve())
    own_client = client is None and workers != 0
    if own_client:
        client = connect(workers=workers, scheduler=scheduler, timeout=timeout)
    n_workers = 0 if client is None else len(client.scheduler_info()["workers"])
    writer = _Writer(store, grid, config.name, done is not None, kept_failures)
    try:
        _run_tasks(grid, todo, path, client, writer, progress)
    finally:
        if own_client:
            _close(client)
    return EnvelopeResult(store, grid, len(todo), kept, writer.failures,
                          time.perf_counter() - started, n_workers)


def _close(client) -> None:
    """Close a client this module made, and its LocalCluster if it made one."""
    cluster = client.cluster
    client.close()
    if cluster is not None:
        cluster.close()


def _report(progress, grid, k, n, result, n_cases) -> None:
    found = sum(not why for why in result.failures)
    cases = f"; {n_cases} closed-loop cases" if n_cases else ""
    _say(progress, f"[{k}/{n}] {grid.masses_kg[result.mass_index]:g} kg, "
                   f"{grid.altitudes_m[result.altitude_index]:g} m: {found} of "
                   f"{len(result.failures)} points ({result.seconds:.1f} s on its worker)"
                   f"{cases}")


def _run_tasks(grid, todo, config_path, client, writer, progress) -> None:
    """Run the configurations and their closed-loop cases, writing each as it finishes:
    on the client's cluster, or serially here without a client."""
    if client is None:
        with interrupt.watch():
            for k, (i, j) in enumerate(todo, start=1):
                interrupt.check()
                result = run_configuration(grid, i, j, config_path)
                cases = writer.configuration(result)
                _report(progress, grid, k, len(todo), result, len(cases))
                for hhc, r, indices in cases:
                    interrupt.check()
                    writer.case(closed_loop_case(hhc, r, indices))
        return
    from symrotor.core.labelled import require

    distributed = require("distributed")
    tag = time.monotonic_ns()  # keys of this run (a rerun must not reuse finished ones)
    running = [client.submit(run_configuration, grid, i, j, config_path, pure=False,
                             key=f"envelope-{tag}-{i}-{j}") for i, j in todo]
    queue = distributed.as_completed(running)
    done = 0
    try:
        for future in queue:
            value = future.result()
            if isinstance(value, ClosedLoopCase):
                writer.case(value)
                continue
            done += 1
            cases = writer.configuration(value)
            _report(progress, grid, done, len(todo), value, len(cases))
            plants = {}
            for hhc, r, indices in cases:  # closed-loop cases fan out per point
                if id(hhc) not in plants:
                    plants[id(hhc)] = client.scatter(hhc)
                case = client.submit(closed_loop_case, plants[id(hhc)], r, indices,
                                     pure=False, key=f"envelope-{tag}-case-" +
                                     "-".join(map(str, indices)))
                running.append(case)
                queue.add(case)
    finally:  # also on Ctrl-C: nothing keeps running for a client that stopped
        client.cancel([f for f in running if not f.done()])


class _CallableModule(types.ModuleType):
    """``design.envelope(...)``, the name the envelope study is known by, calls
    :func:`envelope`, while ``design.envelope`` stays the module that holds it (once the
    submodule is imported the package attribute is the module, so the module itself
    must be the callable)."""

    def __call__(self, *args, **kwargs):
        return envelope(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
