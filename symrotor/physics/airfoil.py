"""Airfoil section tables c_l, c_d, c_m (angle of attack x Mach) as smooth CasADi interpolants.

A table is a plain ``.npz`` file with the arrays

- ``alpha`` (n_alpha,) [rad]: strictly increasing, from exactly -pi to exactly pi;
- ``mach`` (n_mach,) [-]: strictly increasing, >= 0;
- ``cl``, ``cd``, ``cm`` (n_alpha, n_mach) [-]: lift, drag and quarter-chord pitching
  moment (positive nose up) coefficients, periodic in alpha (the rows at -pi and pi equal);

and optionally ``name`` and ``description`` (strings) and ``metadata`` (a JSON string).
The shipped ``symrotor/physics/data/naca23012.npz`` is written by ``scripts/make_airfoil_tables.py``
(the procedure and its sources are in the file's ``description``); a measured table in
the same layout replaces it without code changes (``load_airfoil(path)``).

Interpolation is by CasADi tensor B-splines, quintic (C4) in alpha and cubic (C2) in
Mach, fitted here (``scipy.interpolate``). Quintic in alpha because the linear models
(``symrotor.dynamics.linearize``) contain the slopes dc/dalpha: for a cubic spline those
are only C1, so A(t) of a trimmed rotor had a jump of its second derivative at every
alpha knot a blade station crossed, and its Fourier coefficients decayed like k^-3 (the
linear model between equispaced samples erred as n^-2: 2e-4 of a row's largest entry at
1536 samples per revolution at 80 kt); quintic slopes are C3, so the coefficients decay
like k^-5 and the error as n^-4 (1e-5 at the same count). Mach changes slowly along a
blade's path and stays cubic. The extra cost of the quintic spline in the compiled rates
is within the timing noise (benchmarks/simulate.py):

- periodic in alpha: the rows at -pi and pi are one row of a 2 pi periodic spline, so
  values and all spline derivatives agree across the wrap (the blade element code takes
  the angle of attack from ``atan2``, which wraps at +-pi); :data:`PERIODIC_PAD` spans of
  the periodic spline are kept beyond each end, because a CasADi B-spline is 0 outside
  its knots and ``atan2`` can return pi plus round-off;
- not-a-knot in Mach, and Mach is clamped to the table's range inside the Functions
  (``fmin``/``fmax``: the Mach derivative is zero outside the range).

On a uniform alpha grid the periodic knots are equally spaced, and CasADi locates the
knot span by one multiplication (``lookup_mode`` "exact") instead of a binary search;
CasADi only accepts that for a knot vector that is equally spaced to 1e-14 of its range,
which a not-a-knot or clamped spline (repeated end knots) never is.

The compiled rates of ``symrotor.simulate`` evaluate the same spline by a C kernel
(:mod:`symrotor.core.spline_kernel`: the basis polynomials of every knot span tabulated
once, instead of CasADi's Cox-de Boor recursion with its divisions at every call),
registered here for each table (``symrotor.core.graph.register_evaluation_kernel``);
the values agree to round-off and the model's own Functions, which are differentiated,
keep CasADi's spline.
"""

from __future__ import annotations

import functools
import io
import json
import os
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.interpolate import make_interp_spline

from symrotor.core.graph import register_evaluation_kernel
from symrotor.core.results import atomic_write_bytes
from symrotor.core.spline_kernel import spline_kernel

DATA_DIR = Path(__file__).resolve().parent / "data"
COEFFICIENTS = ("cl", "cd", "cm")
ALPHA_SPLINE_DEGREE = 5  # quintic: C4 values, C3 slopes (module docstring)
MACH_SPLINE_DEGREE = 3  # cubic: C2
# Spans of the periodic alpha spline kept beyond -pi and pi (see the module docstring):
# atan2 overshoots pi by round-off only; 4 spans (2 deg on the shipped grid) is ample.
PERIODIC_PAD = 4
# CasADi's test of an equally spaced knot vector (casadi/core/interpolant.cpp,
# is_equally_spaced): every spacing within 1e-14 of the range of the first one.
_EQUAL_SPACING_RTOL = 1e-14
_LINEAR_LOOKUP_MAX_KNOTS = 100  # CasADi's default: a linear scan up to 100 knots
# Tolerances of the table checks: the grid must end at +-pi to round-off of a grid built
# in degrees and converted, and the table must repeat itself across the wrap.
_ALPHA_END_ATOL = 1e-9  # [rad]
_PERIODIC_ATOL = 1e-9  # [-]
# A B-spline interpolant of degree p needs at least p + 1 points in its direction.
_MIN_POINTS = {"alpha": ALPHA_SPLINE_DEGREE + 1, "mach": MACH_SPLINE_DEGREE + 1}


@dataclass(frozen=True)
class AirfoilInterpolants:
    """CasADi Functions of a table: each takes (alpha [rad], mach [-]) scalars (SX/MX/DM).

    Attributes
    ----------
    cl, cd, cm : casadi.Function
        One coefficient each, output named like the Function.
    coefficients : casadi.Function
        All three at once (outputs ``cl``, ``cd``, ``cm``), sharing one spline evaluation.
    knots : tuple of numpy.ndarray
        The B-spline's knot vectors in alpha [rad] (quintic, periodic, extended by
        :data:`PERIODIC_PAD` spans) and in Mach (cubic, not-a-knot).
    spline_coefficients : numpy.ndarray (n_mach_coef, n_alpha_coef, 3)
        Its coefficients for (cl, cd, cm): with ``knots`` they define the spline for any
        other evaluator (``casadi.Function.bspline`` takes them flattened in C order).
    lookup_modes : tuple of str
        How CasADi finds the knot span in alpha and in Mach ("exact": one
        multiplication, on equally spaced knots; "linear" or "binary" search otherwise).
    """

    cl: ca.Function
    cd: ca.Function
    cm: ca.Function
    coefficients: ca.Function
    knots: tuple = ()
    spline_coefficients: np.ndarray | None = None
    lookup_modes: tuple = ()


@dataclass(frozen=True, eq=False)
class AirfoilTable:
    """Section coefficients over angle of attack and Mach number.

    Parameters
    ----------
    alpha : array_like (n_alpha,) [rad]
        Strictly increasing, from -pi to pi.
    mach : array_like (n_mach,) [-]
        Strictly increasing, >= 0.
    cl, cd, cm : array_like (n_alpha, n_mach) [-]
        Lift, drag, quarter-chord moment (nose up positive); periodic in alpha.
    name : str
        Short name (e.g. the file stem).
    description : str
        How the table was made and its sources.
    metadata : dict
        Parameters of the generating procedure (JSON-serializable).

    Raises
    ------
    ValueError
        A grid not strictly increasing or not spanning [-pi, pi], shapes that do not
        match the grids, non-finite values, or a table that does not repeat at +-pi.
    """

    alpha: np.ndarray
    mach: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    name: str = "airfoil"
    description: str = ""
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        for key in ("alpha", "mach", *COEFFICIENTS):
            value = np.array(getattr(self, key), dtype=float)
            value.flags.writeable = False  # the cached interpolants must stay in step
            object.__setattr__(self, key, value)
        alpha, mach = self.alpha, self.mach
        for key, grid in (("alpha", alpha), ("mach", mach)):
            if grid.ndim != 1 or grid.size < _MIN_POINTS[key]:
                raise ValueError(f"{key} must be a 1-D grid of at least {_MIN_POINTS[key]} "
                                 f"points, got shape {grid.shape}")
            if not np.all(np.isfinite(grid)):
                raise ValueError(f"{key} must be finite")
            if not np.all(np.diff(grid) > 0):
                raise ValueError(f"{key} must be strictly increasing")
        if abs(alpha[0] + np.pi) > _ALPHA_END_ATOL or abs(alpha[-1] - np.pi) > _ALPHA_END_ATOL:
            raise ValueError(f"alpha must span exactly [-pi, pi] rad (a B-spline is 0 "
                             f"outside its grid), got [{alpha[0]:.12g}, {alpha[-1]:.12g}]")
        if mach[0] < 0:
            raise ValueError(f"mach must be >= 0, got a grid starting at {mach[0]}")
        for key in COEFFICIENTS:
            value = getattr(self, key)
            if value.shape != (alpha.size, mach.size):
                raise ValueError(f"{key} must have shape (n_alpha, n_mach) = "
                                 f"{(alpha.size, mach.size)}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{key} must be finite (found NaN or inf)")
            jump = np.max(np.abs(value[0] - value[-1]))
            if jump > _PERIODIC_ATOL:
                raise ValueError(f"{key} must be periodic in alpha: rows at -pi and pi "
                                 f"differ by up to {jump:.3g} (> {_PERIODIC_ATOL:g})")
        if not isinstance(self.name, str) or not isinstance(self.description, str):
            raise ValueError("name and description must be strings")
        json.dumps(self.metadata)  # refuse what cannot be saved, now rather than later

    def __repr__(self) -> str:
        return (f"AirfoilTable({self.name!r}, {self.alpha.size} alpha in [-180, 180] deg x "
                f"{self.mach.size} Mach in [{self.mach[0]:g}, {self.mach[-1]:g}])")

    # ------------------------------------------------------------------ CasADi
    @cached_property
    def _interpolants(self) -> AirfoilInterpolants:
        stacked = np.stack([getattr(self, key) for key in COEFFICIENTS], axis=-1)
        alpha_knots, alpha_coef = _periodic_spline(self.alpha, stacked, PERIODIC_PAD)
        mach_spline = make_interp_spline(self.mach, np.moveaxis(alpha_coef, 1, 0),
                                         k=MACH_SPLINE_DEGREE, axis=0)  # not-a-knot
        coef = mach_spline.c  # (Mach, alpha, output)
        knots = [alpha_knots.tolist(), mach_spline.t.tolist()]
        opts = {"lookup_mode": [_lookup_mode(alpha_knots), _lookup_mode(mach_spline.t)]}
        degree = [ALPHA_SPLINE_DEGREE, MACH_SPLINE_DEGREE]
        alpha = ca.SX.sym("alpha")
        mach = ca.SX.sym("mach")
        mach_clamped = ca.fmin(ca.fmax(mach, float(self.mach[0])), float(self.mach[-1]))
        point = ca.vertcat(alpha, mach_clamped)
        # CasADi's coefficient layout: output fastest, then alpha, then Mach (C order here)
        spline_all = _spline_function(f"{self.name}_table", knots, coef, degree, opts)
        values = spline_all(point)
        coefficients = ca.Function(f"{self.name}_coefficients", [alpha, mach],
                                   [values[0], values[1], values[2]],
                                   ["alpha", "mach"], list(COEFFICIENTS))
        singles = {}
        for j, key in enumerate(COEFFICIENTS):
            spline = _spline_function(f"{self.name}_{key}_table", knots, coef[:, :, j:j + 1],
                                      degree, opts)
            singles[key] = ca.Function(f"{self.name}_{key}", [alpha, mach], [spline(point)],
                                       ["alpha", "mach"], [key])
        return AirfoilInterpolants(coefficients=coefficients, **singles,
                                   knots=(alpha_knots, np.asarray(mach_spline.t)),
                                   spline_coefficients=coef,
                                   lookup_modes=tuple(opts["lookup_mode"]))

    def interpolants(self) -> AirfoilInterpolants:
        """CasADi Functions cl, cd, cm (alpha [rad], mach [-]) and the combined one.

        Built once per table and cached (tables from :func:`load_airfoil` are cached by
        name, so a model build reuses the same Functions). Alpha is expected in
        [-pi, pi] (e.g. from ``atan2``); Mach is clamped to the table's range.
        """
        return self._interpolants

    casadi_functions = interpolants

    # ------------------------------------------------------------------ numpy
    def evaluate(self, alpha, mach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cl, cd, cm) at broadcast arrays ``alpha`` [rad] and ``mach`` [-], as numpy."""
        return self._evaluate(self._interpolants.coefficients, alpha, mach)

    def slopes(self, alpha, mach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(dcl, dcd, dcm) / dalpha [1/rad] at broadcast ``alpha``, ``mach``, by AD."""
        return self._evaluate(self._dalpha, alpha, mach)

    #: Mach step [-] of the stall curve behind :meth:`stall_angle`.
    STALL_MACH_STEP = 0.005

    def stall_angle(self, mach) -> np.ndarray:
        """Positive static-stall angle [rad] at each Mach number [-] (same shape).

        The first maximum of c_l above alpha = 0 (c_l,max; the flat plate's second
        maximum near 45 deg is not stall; pi/4 where c_l rises all the way there) of
        the interpolant the model evaluates: the first sign change of dc_l/dalpha on a
        0.25 deg grid, refined by bisection to 1e-9 rad, at Mach numbers
        ``STALL_MACH_STEP`` apart and interpolated linearly between them (held beyond
        the table's Mach range).
        """
        grid, curve = self._stall_curve
        return np.interp(np.asarray(mach, dtype=float), grid, curve)

    @cached_property
    def _stall_curve(self) -> tuple[np.ndarray, np.ndarray]:
        step = self.STALL_MACH_STEP
        mach = np.arange(self.mach[0], self.mach[-1] + step / 2, step)
        alpha = np.radians(np.arange(0.25, 45.0 + 0.125, 0.25))
        slope = self.slopes(alpha[:, None], mach[None, :])[0]
        falling = slope <= 0
        first = np.argmax(falling, axis=0)
        found = falling.any(axis=0) & (first > 0)
        lo = alpha[np.maximum(first - 1, 0)]
        hi = np.where(found, alpha[first], np.pi / 4)
        while np.max(hi - lo) > 1e-9:  # bisection on the slope's sign change
            mid = 0.5 * (lo + hi)
            up = self.slopes(mid, mach)[0] > 0
            lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        return mach, np.where(found, 0.5 * (lo + hi), np.pi / 4)

    @cached_property
    def _dalpha(self) -> ca.Function:
        f = self._interpolants.coefficients
        alpha, mach = ca.SX.sym("alpha"), ca.SX.sym("mach")
        outs = f(alpha, mach)
        return ca.Function(f"{self.name}_dalpha", [alpha, mach],
                           [ca.jacobian(o, alpha) for o in outs])

    @staticmethod
    def _evaluate(function: ca.Function, alpha, mach):
        a, m = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(mach, float))
        flat_a, flat_m = a.ravel(), m.ravel()
        if flat_a.size == 0:
            return tuple(np.zeros(a.shape) for _ in COEFFICIENTS)
        outs = function.map(flat_a.size)(flat_a[None, :], flat_m[None, :])
        return tuple(np.asarray(o).ravel().reshape(a.shape) for o in outs)

    # ------------------------------------------------------------------ I/O, plot
    def to_bytes(self) -> bytes:
        """The table in the ``.npz`` layout of the module docstring."""
        buf = io.BytesIO()
        np.savez_compressed(buf, alpha=self.alpha, mach=self.mach, cl=self.cl, cd=self.cd,
                            cm=self.cm, name=np.array(self.name),
                            description=np.array(self.description),
                            metadata=np.array(json.dumps(self.metadata, sort_keys=True)))
        return buf.getvalue()

    def save(self, path: str | os.PathLike) -> Path:
        """Write the table to ``path`` (``.npz``) atomically; returns the path."""
        return atomic_write_bytes(path, self.to_bytes())

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> AirfoilTable:
        """Read a table file (layout in the module docstring), validated."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"airfoil table file {path} does not exist")
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ("alpha", "mach", *COEFFICIENTS) if k not in data]
            if missing:
                raise ValueError(f"airfoil table {path} lacks the arrays {missing}")
            arrays = {k: np.array(data[k]) for k in ("alpha", "mach", *COEFFICIENTS)}
            name = str(data["name"]) if "name" in data else path.stem
            description = str(data["description"]) if "description" in data else ""
            metadata = json.loads(str(data["metadata"])) if "metadata" in data else {}
        return cls(name=name, description=description, metadata=metadata, **arrays)

    def plot(self, machs=(0.0, 0.3, 0.5, 0.7, 0.9), n_points: int = 1441,
             alpha_range_deg=(-180.0, 180.0)):
        """c_l, c_d, c_m against alpha [deg] for several Mach numbers (from the splines).

        Parameters
        ----------
        machs : sequence of float [-]
        n_points : int
            Points per curve.
        alpha_range_deg : (float, float) [deg]
            Plotted range of the angle of attack, within [-180, 180] (e.g. the stall).

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib.pyplot as plt

        lo, hi = (float(v) for v in alpha_range_deg)
        if not -180.0 <= lo < hi <= 180.0:
            raise ValueError(f"alpha_range_deg must be increasing within [-180, 180] deg, "
                             f"got {alpha_range_deg}")
        alpha = np.radians(np.linspace(lo, hi, n_points))
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 8))
        for mach in machs:
            values = self.evaluate(alpha, mach)
            for ax, value in zip(axes, values, strict=True):
                ax.plot(np.degrees(alpha), value, label=f"M = {mach:g}")
        for ax, label in zip(axes, ("$c_l$", "$c_d$", "$c_{m,c/4}$"), strict=True):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize="small")
        axes[0].set_title(self.name)
        axes[-1].set_xlabel("angle of attack [deg]")
        if (lo, hi) == (-180.0, 180.0):
            axes[-1].set_xticks(np.arange(-180, 181, 45))
        fig.tight_layout()
        return fig


def _periodic_spline(alpha: np.ndarray, values: np.ndarray, pad: int):
    """Knots and coefficients of the periodic quintic interpolant of ``values`` over ``alpha``.

    ``values`` (n_alpha, ...) repeats its first row at the end. The knot sequence of a
    periodic spline repeats the grid with period 2 pi and its coefficients with period
    n_alpha - 1; both are extended by ``pad`` spans on each side. A uniform grid gets
    knots -pi + i h exactly (h = 2 pi / (n_alpha - 1)), so that CasADi accepts them as
    equally spaced.
    """
    spline = make_interp_spline(alpha, values, k=ALPHA_SPLINE_DEGREE, bc_type="periodic", axis=0)
    n = alpha.size - 1
    period = alpha[-1] - alpha[0]
    k = np.arange(-pad, spline.t.size + pad)
    i = k - ALPHA_SPLINE_DEGREE  # knot k sits at grid point i (alpha[i] for 0 <= i <= n)
    spacing = np.diff(alpha)
    if np.all(np.abs(spacing - period / n) <= 1e-9 * period / n):
        knots = alpha[0] + i * (period / n)
    else:
        knots = alpha[np.mod(i, n)] + period * np.floor_divide(i, n)
    inner = slice(pad, pad + spline.t.size)
    assert np.allclose(knots[inner], spline.t, rtol=0, atol=1e-9 * period)
    j = np.arange(-pad, spline.c.shape[0] + pad)
    return knots, spline.c[np.mod(j, n)]


def _spline_function(name: str, knots, coef: np.ndarray, degree, opts) -> ca.Function:
    """A tensor B-spline (coefficients ``coef[mach, alpha, output]``) callable on SX and MX.

    ``Function.bspline`` builds an MX node, which SX expressions cannot inline; the
    ``never_inline`` wrapper makes SX graphs (and generated C) call it as a function,
    as they call CasADi's own interpolants.
    """
    spline = ca.Function.bspline(name + "_bspline", knots, coef.ravel().tolist(), degree,
                                 coef.shape[-1], opts)
    point = ca.MX.sym("point", len(knots))
    wrapper = ca.Function(name, [point], [spline(point)], {"never_inline": True})
    # Compiled simulation rates evaluate the same spline by a C kernel (module docstring)
    register_evaluation_kernel(wrapper, functools.partial(_kernel_function, name, knots,
                                                          degree, coef))
    return wrapper


def _kernel_function(name: str, knots, degree, coef: np.ndarray) -> ca.Function | None:
    """point -> values of :func:`_spline_function`'s spline by :func:`spline_kernel`
    (None without a C compiler)."""
    kernel = spline_kernel(re.sub(r"\W", "_", name) + "_kernel", knots, degree, coef)
    if kernel is None:
        return None
    point = ca.SX.sym("point", len(knots))
    return ca.Function(name + "_by_kernel", [point],
                       [ca.vertcat(*kernel.call([point[0], point[1]]))])


def _equally_spaced(knots: np.ndarray) -> bool:
    """CasADi's condition for the "exact" lookup (see :data:`_EQUAL_SPACING_RTOL`)."""
    margin = (knots[-1] - knots[0]) * _EQUAL_SPACING_RTOL
    steps = np.diff(knots)
    reference = knots[0] + np.arange(knots.size) * (knots[-1] - knots[0]) / (knots.size - 1)
    return bool(np.all(np.abs(steps - steps[0]) <= margin)
                and np.all(np.abs(knots - reference) <= margin))


def _lookup_mode(knots: np.ndarray) -> str:
    """How CasADi finds the knot span: arithmetically when it can, else scan or bisect."""
    if _equally_spaced(knots):
        return "exact"
    return "linear" if knots.size <= _LINEAR_LOOKUP_MAX_KNOTS else "binary"


@functools.lru_cache(maxsize=16)
def _load_cached(key: str) -> AirfoilTable:
    return AirfoilTable.from_file(key)


def load_airfoil(name: str | os.PathLike = "naca23012") -> AirfoilTable:
    """Load an airfoil table by name (``symrotor/physics/data/<name>.npz``) or from a path.

    Cached: the same name (or resolved path) returns the same table object, whose
    CasADi interpolants are built once. A file changed on disk after it was loaded is
    not reread in the same process (call ``AirfoilTable.from_file`` for that).

    Parameters
    ----------
    name : str or path
        A bare name such as ``"naca23012"``, or the path of an ``.npz`` table.

    Raises
    ------
    ValueError
        No such table, or a table that fails validation (see :class:`AirfoilTable`).
    """
    text = os.fspath(name)
    is_path = isinstance(name, os.PathLike) or os.sep in text or text.endswith(".npz")
    path = Path(text) if is_path else DATA_DIR / f"{text}.npz"
    if not path.is_file():
        shipped = sorted(p.stem for p in DATA_DIR.glob("*.npz"))
        raise ValueError(f"name must be a shipped airfoil table {shipped} or the path of "
                         f"an .npz table; {path} does not exist")
    return _load_cached(str(path.resolve()))
