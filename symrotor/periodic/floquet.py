"""Floquet methods of :class:`~symrotor.periodic.system.PeriodicSystem` as pluggable solvers.

:meth:`PeriodicSystem.floquet` runs a :class:`FloquetSolver`: ``"monodromy"``
(:class:`MonodromySolver`) and ``"hill"`` (:class:`HillSolver`) by name, or any
subclass given as ``method``. The contract, as SciPy's ``OdeSolver`` states one for
``solve_ivp``:

* ``Solver(system, **options)`` takes the system and the method's options and checks
  every option there, before any work (``ValueError`` naming the option and its valid
  range);
* ``solve()`` returns a :class:`FloquetResult`. A subclass implements ``_solve()``,
  returning ``(log_abs, angle, vectors, n_steps, info)``: ``ln |mu_i|`` and
  ``arg mu_i`` in (-pi, pi] (negative real multipliers on +pi) of the n multipliers,
  the unit-norm monodromy eigenvectors at t = 0 as columns, the integration steps over
  the period (0 if none) and a dict of method details; the base class turns them into
  exponents in the strip (-w/2, w/2] sorted by decreasing real part
  (docs/conventions.md), multipliers and the result. It may return a sixth item, the
  harmonics of the periodic eigenvectors (:class:`PeriodicVectors`, or
  :class:`DeferredPeriodicVectors` to compute them only when the result's modal data
  are first read), from which the base class unfolds the exponents
  (:func:`symrotor.periodic.modes.unfold`, docs/modes.md); without it the result has
  no unfolded exponents. Before that, within
  each cluster of exponents that agree to within twice the method's accuracy
  (``_exponent_accuracy``), the base class replaces the arbitrary basis the
  eigen-solver returned by the canonical one of the states' roles
  (:func:`symrotor.periodic.modes.canonical_basis`);
* ``name`` is the method's name, recorded in ``FloquetResult.method``.

The methods themselves (docs/equations.md "Floquet exponents"): the monodromy by a
sixth-order Magnus scheme or Gauss-Legendre collocation with step control over a
sequence of step counts (``_step_control``: the returned extrapolated multipliers
are accepted on their own error estimate), and Hill's method on the truncated Hill matrix.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from threadpoolctl import ThreadpoolController

from symrotor.core.checks import name_index
from symrotor.core.results import ResultIO

from . import _magnus as _mg
from . import _numerics as _num
from . import _step_control as _sc
from .modes import ModeTable, canonical_basis, mode_table, participation_matrix, unfold

__all__ = ["FLOQUET_SOLVERS", "HILL_MAX_DIM", "LIFTED_MAX_DIM", "DeferredPeriodicVectors",
           "FloquetAccuracyWarning",
           "FloquetResult", "FloquetSolver", "HillSolver", "MonodromySolver",
           "PeriodicVectors", "StiffHillSolver"]

# Negative real multipliers: angles within this distance [rad] of -pi are put on +pi.
_EDGE_SNAP_HILL = 1e-7
# Floor of the relative accuracy of the multipliers: round-off of the eigenvalues of a
# matrix whose eigenvector matrix has a condition number up to 1e4 (exact double
# exponents of the flapping rotor split by 1e-15 to 1e-14 relative, both frames and
# both methods). Exponents closer than twice the accuracy form one cluster whose basis
# is made canonical (symrotor.periodic.modes.canonical_basis, docs/modes.md).
_ROUNDOFF = 1e4 * np.finfo(float).eps
# The fields of a FloquetResult derived from the periodic eigenvectors' harmonics.
_MODAL_FIELDS = ("unfolded_exponents", "principal_vectors", "harmonic_shifts",
                 "state_harmonics", "state_vectors")
#: Largest dimension m n of the lifted (block-cyclic) eigenproblem of the monodromy: its
#: dense eigendecomposition costs (m n)^3 and (m n)^2 memory. A system whose multipliers
#: span more magnitude than m segments within this size keep (a stiff system: a decay
#: ratio of at most 1e3 per segment, see MonodromySolver) is analysed by Hill's method,
#: whose size does not depend on the stiffness (StiffHillSolver).
LIFTED_MAX_DIM = 1024
#: Largest dimension (2H + 1) n of the Hill matrix the stiff path grows H to.
HILL_MAX_DIM = 2400
#: Largest Hill matrix (rows, (2H + 1) n) that ``method="hill"`` builds with its default
#: truncation H = max(8, 2K + 2): a dense complex eigendecomposition of this size takes
#: minutes and 1 GB. Linear models of the helicopter keep hundreds of harmonics of A(t)
#: (README, "Linear models between their samples"), whose default H would need a
#: Hill matrix of tens of thousands of rows; they are refused with a clear message.
HILL_DEFAULT_MAX_DIM = 6000
# h nu of the first pass of the step control at rtol 1e-9 (MonodromySolver).
_FIRST_THETA = 2.8


@functools.cache
def _blas_controller() -> ThreadpoolController:
    # The controller sees the BLAS libraries loaded when it is created: load scipy's
    # (it has its own OpenBLAS besides numpy's) first.
    import scipy.linalg  # noqa: F401

    return ThreadpoolController()


def _single_threaded_blas():
    """Context in which BLAS and LAPACK run on one thread.

    The monodromy is thousands of small stacked products and solves (40-160 rows):
    threads gain nothing on them when the machine is idle and lose a lot when another
    process holds a core (docs/architecture.md, "Measured design choices").
    """
    return _blas_controller().limit(limits=1, user_api="blas")


def _sample_count(n_steps: int, m: int, minimum: int) -> int | None:
    """Smallest sample count >= minimum that divides n_steps and is a multiple of m.

    Counts whose prime factors are at most 5 (fast FFT lengths) go first.
    """
    counts = [c for c in range(m * math.ceil(minimum / m), n_steps + 1, m) if n_steps % c == 0]
    return next((c for c in counts if _sc.smooth(c)), counts[0]) if counts else None


class FloquetAccuracyWarning(UserWarning):
    """A Floquet computation did not reach its accuracy target (see the message)."""


def _balancing_scale(M0: np.ndarray, Mc: np.ndarray, Ms: np.ndarray) -> np.ndarray:
    """Diagonal scaling s (powers of 2) balancing |M0| + sum_k (|Mc_k| + |Ms_k|).

    diag(s)^-1 M diag(s) has rows and columns of comparable norms (LAPACK gebal,
    without permutations) for the constant part and every harmonic at once.
    """
    from scipy.linalg.lapack import dgebal

    magnitude = np.abs(M0) + np.sum(np.abs(Mc), axis=0) + np.sum(np.abs(Ms), axis=0)
    # LAPACK directly (scipy's matrix_balance wraps the same call in 5x its cost).
    *_, scale, info = dgebal(magnitude, scale=1, permute=0)
    if info != 0:
        raise RuntimeError(f"dgebal failed (info={info})")
    return np.asarray(scale, dtype=float)


def check_harmonics(H, name) -> int:
    """A non-negative integer harmonic count, or ValueError naming ``name``."""
    if isinstance(H, bool) or int(H) != H or H < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {H!r}")
    return int(H)


@dataclass(frozen=True, repr=False, eq=False)
class FloquetResult(ResultIO):
    """Floquet characteristic exponents and multipliers of a periodic system.

    Attributes
    ----------
    exponents : ndarray (n,) complex [1/s]
        Imaginary parts in (-w/2, w/2], w = 2 pi / period; sorted by decreasing
        real part.
    multipliers : ndarray (n,) complex [-]
        exp(exponents * period) (may underflow to 0 for very fast decays; the
        exponents keep the information).
    vectors : ndarray (n, n) complex
        Columns: unit-norm monodromy eigenvectors at t = 0 (initial conditions of
        the Floquet modes, state coordinates). Within a cluster of repeated exponents
        (``info["canonical_clusters"]``) the canonical basis of the state roles
        (:func:`symrotor.periodic.modes.canonical_basis`): each vector has one
        inter-blade phase index.
    method : str
        ``"monodromy"`` or ``"hill"``: the method that computed the exponents (``"hill"``
        also when the monodromy was asked for a system too stiff for it, see
        ``info["stiff_switch"]``).
    period : float [s]
    state_names : tuple of str
    n_steps : int
        Integration steps over the period of the accepted monodromy (0 for Hill).
    info : dict
        Method details. Always ``method_detail`` (what ran, e.g. ``"magnus-6"``,
        ``"gauss-legendre-8 (switched from magnus-6)"``, ``"hill"``, or ``"hill (stiff:
        ...)"`` with the reason) and ``stiff_switch`` (True when the monodromy handed
        over to Hill because the multipliers span more magnitude than the lifted
        eigenproblem holds within :data:`LIFTED_MAX_DIM` and ``max_steps``; then also
        ``requested_method``, ``harmonics``, ``convergence_change``, ``rtol``,
        ``converged``, ``steps_tried``). Monodromy: ``scheme`` ("magnus" or "gauss-legendre"),
        ``order``, ``switched_from_magnus`` (the default scheme predicted too many
        steps for a strongly time-varying A(t) and Gauss-Legendre 8 took over),
        ``n_segments``, ``rtol``, ``error_estimate`` (estimated relative error of the
        returned multipliers: of the extrapolated ones when ``extrapolated``, else of
        the finest pass's), ``matrix_error_estimate`` (relative, Frobenius norm, per
        segment transition matrix), ``extrapolated``, ``steps_tried`` (step counts
        of every pass, all schemes), ``converged``, ``liouville_defect`` (the
        magnitude of ``sum ln|mu| - T trace A0``, Liouville's formula),
        ``periodicity_defect`` (relative closure defect of the periodic eigenvectors
        over one period);
        Hill: ``harmonics``, ``convergence_change`` [1/s] (largest change of an
        exponent from harmonics H to H+2, or None if not checked). Both:
        ``basis_tolerance`` [1/s] (exponents closer than this form a cluster: twice
        the method's accuracy, docs/modes.md) and ``canonical_clusters`` (the clusters
        whose basis was made canonical, as lists of positions in ``exponents``).
    unfolded_exponents : ndarray (n,) complex [1/s] or None
        The exponents on their physical branch, ``exponents + j k w`` with k the
        dominant harmonic of the mode's periodic eigenvector (the unfolding rule of
        :mod:`symrotor.periodic.modes`), in the order of ``exponents``. A monodromy
        result computes this field and the four after it (its modal data, from the
        harmonics of the periodic eigenvectors) when one of them is first read, or
        when it is saved, pickled or copied; until then it keeps the accepted pass's
        transition matrices over the sampling intervals (n x n each, 16-64 of them).
    principal_vectors : ndarray (n, n) complex or None
        Columns: that dominant harmonic of each periodic eigenvector, unit norm.
    harmonic_shifts : ndarray (n,) int or None
        k per exponent.
    state_harmonics : ndarray (n, n) int or None
        Per mode (column), the harmonic (relative to ``exponents``) that carries most
        of each state's energy; ``state_vectors`` the states' components there.
    state_vectors : ndarray (n, n) complex or None
    state_roles : tuple of StateRole or None
        The system's state roles (for the names of :meth:`modes`).
    revolution_period : float [s] or None
        The rotor revolution of the system (for per-rev frequencies).
    """

    exponents: np.ndarray
    multipliers: np.ndarray
    vectors: np.ndarray
    method: str
    period: float
    state_names: tuple = ()
    n_steps: int = 0
    info: dict = field(default_factory=dict)
    unfolded_exponents: np.ndarray | None = None
    principal_vectors: np.ndarray | None = None
    harmonic_shifts: np.ndarray | None = None
    state_harmonics: np.ndarray | None = None
    state_vectors: np.ndarray | None = None
    state_roles: tuple | None = None
    revolution_period: float | None = None

    def __getattribute__(self, name):
        # The modal fields of a monodromy result are computed on first access (the
        # periodic eigenvectors' harmonics cost a sizeable part of a small system's
        # analysis, and a caller after the exponents alone never reads them).
        if name in _MODAL_FIELDS:
            state = object.__getattribute__(self, "__dict__")
            compute = state.get("_pending_modal")
            if compute is not None:
                # Two threads may both compute (the same values); neither sees a field
                # before it is set.
                state.update(compute())
                state.pop("_pending_modal", None)
        return object.__getattribute__(self, name)

    def _defer(self, compute) -> None:
        """Compute the modal fields by ``compute()`` (-> {field: value}) when first read."""
        object.__setattr__(self, "_pending_modal", compute)

    def __getstate__(self):
        # Pickles and copies carry the values, not the computation.
        state = dict(object.__getattribute__(self, "__dict__"))
        if "_pending_modal" in state:
            state.update(state.pop("_pending_modal")())
        return state

    @property
    def max_real(self) -> float:
        """Largest real part of the exponents [1/s] (> 0: unstable)."""
        return float(np.max(self.exponents.real)) if self.exponents.size else -np.inf

    @property
    def omega(self) -> float:
        """Fundamental frequency 2 pi / period [rad/s]."""
        return 2.0 * np.pi / self.period

    def participation(self, state_indices) -> np.ndarray:
        """Fraction of each eigenvector's weight (``|v_i|^2``) in the given states.

        Parameters
        ----------
        state_indices : sequence of int or str
            State indices, or state names from ``state_names``.

        Returns
        -------
        ndarray (n,) in [0, 1], in the order of ``exponents``.
        """
        idx = []
        n = self.vectors.shape[0]
        for s in np.atleast_1d(np.asarray(state_indices, dtype=object)).tolist():
            if isinstance(s, str):
                idx.append(name_index(self.state_names, s, "state", where="state_indices"))
            else:
                i = int(s)
                if not -n <= i < n:
                    raise ValueError(f"state_indices: index {i} outside 0..{n - 1}")
                idx.append(i % n)
        w = np.abs(self.vectors) ** 2
        total = np.sum(w, axis=0)
        return np.sum(w[idx, :], axis=0) / np.where(total > 0, total, 1.0)

    @property
    def frame(self) -> str:
        """Frame of the states, from their roles: ``"rotating"``, ``"fixed"`` or ``""``."""
        roles = self.state_roles or ()
        if any(r.blade is not None for r in roles):
            return "rotating"
        if any(r.multiblade is not None for r in roles):
            return "fixed"
        return ""

    def modes(self) -> ModeTable:
        """The modes as a labelled table: one row per real mode or complex pair.

        Each row has the unfolded exponent, its damped frequency (rad/s, Hz, per rev),
        damping ratio ``-Re / |lambda|``, the dominant states with their participation
        factors and a name derived from the states' roles; rows are sorted by
        decreasing real part. A rotating-frame table also gives each blade mode's
        fixed-frame exponent (rotating -+ k Omega). See :mod:`symrotor.periodic.modes`
        and docs/modes.md for the rules. A result without unfolded exponents (a
        solver that gives no periodic eigenvectors, or a result saved before the rule)
        is tabulated with its folded exponents, ``ModeTable.unfolded`` False.
        """
        unfolded = self.unfolded_exponents is not None
        n = self.exponents.size
        return mode_table(
            self.unfolded_exponents if unfolded else self.exponents, self.vectors,
            self.principal_vectors if unfolded else self.vectors,
            self.harmonic_shifts if unfolded else np.zeros(n, dtype=int),
            self.state_vectors if unfolded else self.vectors,
            self.state_harmonics if unfolded else np.zeros((n, n), dtype=int),
            omega=self.omega,
            state_names=tuple(self.state_names) or tuple(f"x{i}" for i in range(n)),
            roles=self.state_roles, revolution_period=self.revolution_period,
            frame=self.frame, unfolded=unfolded,
            tolerance=float(self.info.get("basis_tolerance", 0.0)))

    def to_xarray(self):
        """The exponents as an ``xarray.Dataset`` over the dimension ``mode``.

        ``mode`` is the position in ``exponents`` (decreasing real part). Variables:
        ``real`` [1/s], ``imag`` [rad/s] (folded into (-w/2, w/2]), ``unfolded_imag``
        [rad/s] (the physical branch; NaN without unfolded exponents) and
        ``multiplier_abs`` [-]; attributes ``method``, ``period_s``, ``frame``.
        Needs the extra ``symrotor[dask]`` (xarray).
        """
        from symrotor.core.labelled import coordinate, require, variable

        xr = require("xarray")
        n = self.exponents.size
        unfolded = (np.full(n, np.nan) if self.unfolded_exponents is None
                    else np.asarray(self.unfolded_exponents).imag)
        return xr.Dataset(
            {"real": variable(("mode",), self.exponents.real, "1/s", "Floquet exponent"),
             "imag": variable(("mode",), self.exponents.imag, "rad/s",
                              "folded into (-w/2, w/2], w = 2 pi / period"),
             "unfolded_imag": variable(("mode",), unfolded, "rad/s",
                                       "on the branch of the dominant harmonic"),
             "multiplier_abs": variable(("mode",), np.abs(self.multipliers), "-")},
            coords={"mode": coordinate("mode", np.arange(n))},
            attrs={"method": self.method, "period_s": float(self.period),
                   "frame": self.frame})

    def plot(self, ax=None):
        """Exponents in the complex plane and their real parts; returns the Figure."""
        import matplotlib.pyplot as plt

        if ax is None:
            fig, (ax_plane, ax_bar) = plt.subplots(1, 2, figsize=(10, 4))
        else:
            fig, ax_plane, ax_bar = ax.figure, ax, None
        ex = self.exponents
        ax_plane.axvline(0.0, color="0.6", lw=0.8)
        for edge in (-self.omega / 2, self.omega / 2):
            ax_plane.axhline(edge, color="0.8", lw=0.8, ls="--")
        ax_plane.plot(ex.real, ex.imag, "x", color="C3" if self.max_real > 0 else "C0")
        ax_plane.set_xlabel("real part [1/s]")
        ax_plane.set_ylabel("imaginary part [rad/s]")
        ax_plane.set_title(f"Floquet exponents ({self.method})")
        if ax_bar is not None:
            colors = ["C3" if r > 0 else "C0" for r in ex.real]
            ax_bar.bar(np.arange(ex.size), ex.real, color=colors)
            ax_bar.axhline(0.0, color="0.3", lw=0.8)
            ax_bar.set_xlabel("exponent index (decreasing real part)")
            ax_bar.set_ylabel("real part [1/s]")
        fig.tight_layout()
        return fig

    def __repr__(self) -> str:
        n = self.exponents.size
        shown = ", ".join(f"{e.real:.4g}{e.imag:+.4g}j" for e in self.exponents[:4])
        more = ", ..." if n > 4 else ""
        return (f"FloquetResult(method={self.method!r}, n={n}, period={self.period:.6g} s, "
                f"max_real={self.max_real:.6g} 1/s, exponents=[{shown}{more}])")


class PeriodicVectors(NamedTuple):
    """Harmonics of the periodic eigenvectors, the optional sixth item of ``_solve()``.

    ``harmonics[k, :, j]`` is p_k of mode j's periodic eigenvector
    p_j(t) = sum_k p_k exp(j k w t) (``orders[k]`` its harmonic index), relative to the
    exponent ``base[j]``; ``base`` None means the folded exponents themselves.
    """

    harmonics: np.ndarray
    orders: np.ndarray
    base: np.ndarray | None = None


class DeferredPeriodicVectors:
    """:class:`PeriodicVectors` computed when first asked for (the sixth item of
    ``_solve()`` may be one).

    The harmonics are needed only for the modal data of a result (unfolded exponents,
    mode table); a caller that wants the exponents alone does not pay for them. Given
    to :meth:`FloquetSolver._result` untouched, the result computes its modal data on
    first access (:class:`FloquetResult`); ``harmonics``, ``orders``, ``base`` compute
    them at once.

    Parameters
    ----------
    compute : callable
        ``compute()`` -> PeriodicVectors.
    """

    def __init__(self, compute):
        self._compute, self._value = compute, None

    @property
    def computed(self) -> bool:
        """True once the harmonics have been computed."""
        return self._value is not None

    def value(self) -> PeriodicVectors:
        """The PeriodicVectors (computed on the first call)."""
        if self._value is None:
            self._value = self._compute()
            self._compute = None
        return self._value

    @property
    def harmonics(self) -> np.ndarray:
        return self.value().harmonics

    @property
    def orders(self) -> np.ndarray:
        return self.value().orders

    @property
    def base(self) -> np.ndarray | None:
        return self.value().base


class FloquetSolver:
    """Base class of the Floquet methods: the contract (module docstring).

    Parameters
    ----------
    system : PeriodicSystem
        The system whose Floquet exponents are wanted (only its A is used).
    """

    name = ""

    def __init__(self, system):
        self.system = system

    def solve(self) -> FloquetResult:
        """Run the method; the result of :meth:`PeriodicSystem.floquet`."""
        return self._result(*self._solve())

    def _solve(self):
        raise NotImplementedError("a FloquetSolver implements _solve() -> (log_abs, angle, "
                                  "vectors, n_steps, info)")

    def _result(self, log_abs, angle, vectors, n_steps, info,
                periodic: PeriodicVectors | DeferredPeriodicVectors | None = None
                ) -> FloquetResult:
        system = self.system
        T = system.period
        exponents = (log_abs + 1j * angle) / T
        tolerance = 2.0 * self._exponent_accuracy(exponents, info)
        # Deferred harmonics stay deferred: the canonical basis of the vectors does not
        # depend on them (the harmonics are re-based with the vectors, docs/modes.md).
        deferred = isinstance(periodic, DeferredPeriodicVectors) and not periodic.computed
        canon = self._canonical(exponents, vectors, tolerance, None if deferred else periodic)
        order = np.lexsort((-exponents.imag, -exponents.real))
        position = np.argsort(order)
        info = {**info, "basis_tolerance": float(tolerance),
                "canonical_clusters": [sorted(int(position[i]) for i in c)
                                       for c in canon.clusters]}
        modal = (dict.fromkeys(_MODAL_FIELDS) if deferred
                 else self._modal(exponents, canon, periodic, order))
        sorted_exponents = exponents[order]
        with np.errstate(under="ignore", over="ignore"):
            multipliers = np.exp(sorted_exponents * T)
        # exp(j pi) has a round-off imaginary part; negative real multipliers are real.
        edge = np.abs(sorted_exponents.imag * T - np.pi) <= 1e-15
        multipliers = np.where(edge, -np.abs(multipliers), multipliers)
        for arr in (sorted_exponents, multipliers):
            arr.setflags(write=False)
        vecs = np.ascontiguousarray(canon.vectors[:, order])
        vecs.setflags(write=False)
        result = FloquetResult(sorted_exponents, multipliers, vecs, self.name, T,
                               system.state_names, int(n_steps), info, **modal,
                               state_roles=system.state_roles,
                               revolution_period=system.revolution_period)
        if deferred:
            result._defer(functools.partial(self._deferred_modal, exponents, vectors,
                                            tolerance, periodic, order))
        return result

    def _canonical(self, exponents, vectors, tolerance, periodic):
        """:func:`symrotor.periodic.modes.canonical_basis` of the exponents' clusters."""
        system = self.system
        return canonical_basis(
            exponents, vectors, system.state_roles, omega=system.omega, tolerance=tolerance,
            **({} if periodic is None else dict(harmonics=periodic.harmonics,
                                                 orders=periodic.orders, base=periodic.base)))

    def _modal(self, exponents, canon, periodic, order) -> dict:
        """The modal fields of the result (None without harmonics), in ``order``."""
        modal = dict.fromkeys(_MODAL_FIELDS)
        if periodic is not None:
            values = self._unfold(exponents, canon.vectors,
                                  PeriodicVectors(canon.harmonics, periodic.orders, canon.base))
            for key, value in zip(_MODAL_FIELDS, values, strict=True):
                modal[key] = np.ascontiguousarray(value[..., order])
                modal[key].setflags(write=False)
        return modal

    def _deferred_modal(self, exponents, vectors, tolerance, periodic, order) -> dict:
        """The modal fields from deferred harmonics (the same canonical basis as the
        result's vectors: the same inputs)."""
        harmonics = periodic.value()
        return self._modal(exponents, self._canonical(exponents, vectors, tolerance, harmonics),
                           harmonics, order)

    def _exponent_accuracy(self, exponents, info) -> float:
        """Accuracy [1/s] of the exponents the method claims (default: round-off).

        A relative error e of a multiplier is an error e / T of its exponent.
        """
        return _ROUNDOFF / self.system.period

    def _unfold(self, exponents, vectors, periodic: PeriodicVectors) -> tuple:
        """The unfolding rule (symrotor.periodic.modes.unfold), relative to ``exponents``:
        the values of :data:`_MODAL_FIELDS`."""
        system = self.system
        roles = system.state_roles
        rates = None if roles is None else np.array([r.rate for r in roles])
        base = exponents if periodic.base is None else periodic.base
        unfolded, principal, shifts, state_harmonics, state_vectors = unfold(
            base, system.omega, periodic.harmonics, periodic.orders,
            participation_matrix(vectors), rates)
        # Harmonic indices relative to the folded exponents (a Hill base is a copy of
        # them shifted by whole harmonics).
        offset = shifts - np.rint((unfolded - exponents).imag / system.omega).astype(int)
        return (unfolded, principal, shifts - offset, state_harmonics - offset[None, :],
                state_vectors)


def _closure_defect(segments, exponents, vectors, period) -> float:
    """Relative closure defect ``max_j |p_j(T) - p_j(0)| / |p_j(0)|`` of the periodic
    eigenvectors p_j(t) = exp(-eta_j t) Phi(t, 0) v_j, Phi(T, 0) v_j propagated through
    the segment matrices (the products of the intervals the harmonics are sampled on):
    the accuracy of those samples, which for a fast-decaying mode is that of the
    integration amplified by exp((Re eta_max - Re eta_j) T)."""
    n = vectors.shape[0]
    # Real and imaginary parts side by side: real (n, n) x (n, 2n) products.
    x = np.concatenate([vectors.real, vectors.imag], axis=1)
    for segment in segments:
        x = segment @ x
    with np.errstate(over="ignore", under="ignore"):
        end = (x[:, :n] + 1j * x[:, n:]) * np.exp(-exponents * period)[None, :]
    return float(np.max(np.linalg.norm(end - vectors, axis=0)
                        / np.linalg.norm(vectors, axis=0)))


class MonodromySolver(FloquetSolver):
    """Floquet multipliers as eigenvalues of the monodromy matrix (``method="monodromy"``).

    Parameters: ``rtol``, ``order``, ``segments``, ``max_steps`` as in
    :meth:`PeriodicSystem.floquet`. The integration runs with BLAS on one thread.

    ``max_steps`` bounds every pass of the step control, and the memory is that of one
    chunk of steps plus the segment matrices. A system too stiff for the lifted
    eigenproblem (more than :data:`LIFTED_MAX_DIM` dimensions or ``max_steps`` for the
    segments its multipliers need; judged from the averaged system before integrating
    and from the multipliers after a pass) is handed to :class:`StiffHillSolver`, whose
    work does not grow with the stiffness; its result says so
    (``method == "hill"``, ``info["stiff_switch"]``, ``info["method_detail"]``).
    """

    name = "monodromy"

    def __init__(self, system, rtol: float = 1e-9, order: int | None = None,
                 segments: int | None = None, max_steps: int = 65536):
        super().__init__(system)
        if order is not None and not (isinstance(order, (int, np.integer))
                                      and 2 <= order <= 12 and order % 2 == 0):
            raise ValueError(f"order must be None (sixth-order Magnus) or an even integer "
                             f"in 2..12 (Gauss-Legendre), got {order!r}")
        if not (math.isfinite(rtol) and 1e-15 <= rtol < 1.0):
            raise ValueError(f"rtol must be in [1e-15, 1), got {rtol!r}")
        if segments is not None and (int(segments) != segments or segments < 1):
            raise ValueError(f"segments must be a positive integer, got {segments!r}")
        if int(max_steps) != max_steps or max_steps < 2:
            raise ValueError(f"max_steps must be an integer >= 2, got {max_steps!r}")
        self.rtol, self.order, self.segments, self.max_steps = rtol, order, segments, max_steps

    def solve(self) -> FloquetResult:
        with _single_threaded_blas():
            try:
                return super().solve()
            except _TooStiff as stiff:
                return StiffHillSolver(self.system, self.rtol, stiff.reason,
                                       stiff.steps_tried).solve()

    def _too_stiff(self, m: int) -> bool:
        """True when m segments exceed the lifted eigenproblem's size or max_steps."""
        return m * self.system.n_states > LIFTED_MAX_DIM or 2 * m > self.max_steps

    def _exponent_accuracy(self, exponents, info) -> float:
        """rtol (or the larger error estimate of an unconverged run) on the multipliers.

        Without a finite estimate (a pass too short for one) only the round-off floor.
        """
        estimate = info["error_estimate"]
        relative = max(self.rtol, estimate) if math.isfinite(estimate) else _ROUNDOFF
        return max(relative, _ROUNDOFF) / self.system.period

    def _solve(self):
        system = self.system
        rtol, order, segments, max_steps = self.rtol, self.order, self.segments, self.max_steps
        T, w = system.period, system.omega
        requested_order = order
        M0, Mc, Ms = system.trigonometric("A")
        K = Mc.shape[0]
        # Integrate the diagonally balanced system z = S^-1 x (S: powers of 2, so the
        # similarity is exact). Rotor states mix angles and rates, and the 1/s^2
        # stiffness entries make A(t) strongly non-normal; balancing keeps the norms
        # used by the exponential's degree choice and by the error estimates close
        # to the spectral quantities that matter. Multipliers are unchanged.
        scale = _balancing_scale(M0, Mc, Ms)
        sim = lambda M: M / scale[:, None] * scale[None, :]
        M0b, Mcb, Msb = sim(M0), sim(Mc), sim(Ms)
        # Starting resolution from the fastest dynamics seen at 16 sample times and
        # the highest harmonic of A that is not negligible (linearized models carry
        # many harmonics at round-off or 1e-4 level; the step control resolves them if
        # they matter, the a priori count need not).
        mags = np.max(np.abs(system.A_coefficients[K:]), axis=(1, 2))
        significant = np.nonzero(mags[1:] > 1e-3 * max(float(np.max(mags)), 1e-300))[0]
        K_eff = int(significant[-1]) + 1 if significant.size else 0
        phase = np.outer(np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False), np.arange(1, K + 1))
        sample = M0b + np.tensordot(np.cos(phase), Mcb, axes=1) \
            + np.tensordot(np.sin(phase), Msb, axes=1)
        # ||S^8||^(1/8) bounds the spectral radius from above and is close to it for
        # a balanced matrix; three stacked products instead of 16 eigenproblems.
        norm1 = max(float(np.max(np.linalg.norm(sample, ord=1, axis=(1, 2)))), 1e-300)
        rho = norm1  # rho <= ||S||_1: enough when the harmonics are faster anyway
        if norm1 > K_eff * w:
            power = sample / norm1  # scaled so that the powers cannot overflow
            for _ in range(3):
                power = power @ power
            rho = norm1 * float(np.max(np.linalg.norm(power, ord=1, axis=(1, 2)))) ** 0.125
        nu = max(rho, K_eff * w)  # fastest rate seen [rad/s]
        # Every pass also keeps Phi(t, 0) at equally spaced times when its step count
        # allows (the samples of the periodic eigenvectors, _periodic_harmonics): at
        # least 2 k + 1 of them, k the harmonics expected from the averaged system's
        # frequencies and the significant harmonics of A, with two of margin (a mode's
        # content further out, if any, aliases into the ones kept: only the dominant
        # harmonic is chosen from them).
        # The averaged system's exponents eta bound both choices. Cheap bounds first:
        # Re eta lies in the numerical range of the symmetric part, |Im eta| <= the
        # spectral (<= Frobenius) norm of the skew part. When they already give one
        # segment and the fewest samples, the eigenvalues themselves change nothing.
        # Largest ratio |mu_max / mu_min| per segment. The integration error of a
        # segment matrix is relative to its norm, so it reaches the smallest root
        # lambda amplified by this ratio.
        ratio_max = 1e3
        k_bound = math.ceil(float(np.linalg.norm(0.5 * (M0b - M0b.T))) / w)
        if (2 * (k_bound + K_eff + 2) + 1 <= 16
                and (segments is not None or self._segments_needed(
                    T * float(np.ptp(np.linalg.eigvalsh(0.5 * (M0b + M0b.T)))), 1,
                    ratio_max) == 1)):
            eig_avg, k_avg = None, k_bound
        else:
            eig_avg = np.linalg.eigvals(M0b)
            k_avg = math.ceil(float(np.max(np.abs(eig_avg.imag), initial=0.0)) / w)
        min_samples = max(16, 2 * (k_avg + K_eff + 2) + 1)
        intervals: dict[tuple[int, int], np.ndarray] = {}

        def first_count(p):
            """A priori count of the first pass: h nu = 2.8 (rtol / 1e-9)^(1/(p+2)).

            The sequence N, 2N, ~4N then ends near the count at which the extrapolated
            sixth-order Magnus result met rtol = 1e-9 on benchmarks/floquet.py's two
            systems (h nu = 0.53 and 0.75 there); at most h nu = 3, below the Magnus
            series' convergence bound (integral of ||A|| < pi).
            """
            theta = min(_FIRST_THETA * (rtol / 1e-9) ** (1.0 / (p + 2)), 3.0)
            return math.ceil(nu * T / theta)

        coefficients = _mg.trig_basis_coefficients(M0b, Mcb, Msb)
        # kept from pass to pass for a long series, whose node values are then formed
        # by FFT (_magnus.node_values_fft) instead of summed at every node
        series = _mg.complex_series(coefficients, K) if _mg.long_series(K) else None

        def scheme(order):
            """(order p, transitions(n_steps, m, tol[, samples]), a priori coarse count)."""
            if order is None:
                def transitions(n_steps, m, tol, samples=None):
                    # Truncation of each step exponential well below the step-count
                    # target, so that the Richardson difference sees the Magnus error.
                    return _mg.segment_transitions(coefficients, w, K, T, n_steps, m,
                                                   max(1e-3 * tol, 1e-17), samples,
                                                   series=series)

                return _mg.ORDER, transitions, max(2, first_count(_mg.ORDER))

            def evaluate(times):
                phase = w * np.asarray(times)[..., None] * np.arange(1, K + 1)
                return M0b + np.tensordot(np.cos(phase), Mcb, axes=1) \
                    + np.tensordot(np.sin(phase), Msb, axes=1)

            def transitions(n_steps, m, tol, samples=None):
                stages = order // 2
                nodes = None
                if series is not None and _mg.fft_pays(K, n_steps, system.n_states, stages):
                    nodes = _mg.node_values_fft(
                        series, n_steps, _num.gauss_legendre_tableau(stages)[2])
                return _num.gauss_legendre_segments(evaluate, T, n_steps, m, stages,
                                                    samples, nodes)

            return int(order), transitions, max(4, 2 * K_eff, first_count(int(order)))

        p, transitions, n_coarse = scheme(order)
        # The Magnus error grows with nested commutators of A(t) at different times:
        # when A(t) varies strongly over a period (e.g. rotating-frame rotor models)
        # Magnus needs many more steps than its h * nu suggests, while the
        # extrapolated Gauss-Legendre-8 sequence ends near 1.1 nu T steps at rtol 1e-9
        # (about 2.2 nu T for the whole sequence; its error ~ h^10). A
        # Gauss-Legendre-8 step costs 2-7 Magnus steps (LU of the 4n stage system;
        # about 2x at 6 states, 5.5x at 40 and 7x at 80), so switch when the Magnus
        # sequence predicts a final count above 8 nu T (1e-9 / rtol)^(1/10), the
        # middle of that break-even range.
        switch_above = (math.ceil(8.0 * nu * T * (1e-9 / rtol) ** 0.1)
                        if order is None else None)
        if segments is not None:
            m = int(segments)
        elif eig_avg is None:  # the numerical-range bound above gave one segment
            m = 1
        else:
            # A priori segment count from the spread of the averaged system's
            # exponents (the multipliers' spread is checked after the run).
            re_avg = eig_avg.real
            m = self._segments_needed(T * float(np.max(re_avg) - np.min(re_avg)), 1,
                                      ratio_max)
        n = system.n_states
        if segments is not None and self._too_stiff(m):
            raise ValueError(f"segments={m} needs a lifted eigenproblem of size {m * n} "
                             f"(<= {LIFTED_MAX_DIM}) and 2 x {m} steps (<= max_steps="
                             f"{max_steps}); use fewer segments or segments=None")
        if segments is None and self._too_stiff(m):
            raise _TooStiff(f"the averaged system's exponents span "
                            f"{T * float(np.ptp(re_avg)):.3g} in ln|mu|, {m} segments", [])
        tried: list[int] = []
        run = None
        while True:
            def recorded(n_steps, m, tol, keep=True, transitions=transitions):
                count = _sample_count(n_steps, m, min_samples) if keep else None
                if count is None:
                    return transitions(n_steps, m, tol)
                segs, intervals[(n_steps, m)] = transitions(n_steps, m, tol, count)
                return segs

            new_run = _sc.refine(recorded, p, n_coarse, m, rtol, max_steps, tried, nu * T,
                                 switch_above, min_samples)
            if new_run.get("switch"):
                order = 8
                p, transitions, n_coarse = scheme(order)
                switch_above = None
                continue
            if run is not None and run["converged"] and not new_run["converged"]:
                break  # the finer segmentation failed: keep the last good pass
            run = new_run
            spread = float(np.max(run["log_abs"]) - np.min(run["log_abs"]))
            if segments is not None or len(tried) > 24:
                break
            m_needed = self._segments_needed(spread, m, ratio_max)
            if m_needed <= m or m >= run["n_steps"]:
                break
            if self._too_stiff(m_needed):
                raise _TooStiff(f"the multipliers span {spread:.3g} in ln|mu|, {m_needed} "
                                "segments", tried)
            if not run["converged"] and run.get("stopped_by") == "max_steps":
                break  # more segments cannot help a count limited by max_steps
            # Small multipliers were lost to round-off in the product: keep more
            # segment transition matrices and redo the accuracy control with them.
            m, n_coarse = m_needed, run["n_coarse"]
        if not run["converged"]:
            warnings.warn(
                f"monodromy: estimated relative error {run['error_estimate']:.3g} of the "
                f"multipliers exceeds rtol={rtol:g} with {run['n_steps']} steps "
                f"(max_steps={max_steps}); raise max_steps or loosen rtol",
                FloquetAccuracyWarning, stacklevel=5)
        # Liouville: sum ln|mu| = integral of trace A over the period = T trace(A0).
        defect = float(abs(np.sum(run["log_abs"]) - T * np.trace(M0)))
        exponents = (run["log_abs"] + 1j * run["angle"]) / T
        closure = _closure_defect(run["segments"], exponents, run["vectors"], T)
        steps = intervals.get((run["n_steps"], run["m"]))

        def periodic():
            """The harmonics of the periodic eigenvectors (computed when first asked)."""
            samples = steps
            if samples is None:  # too few steps for the samples: one more pass with enough
                count = run["m"] * math.ceil(min_samples / run["m"])
                _, samples = transitions(count * math.ceil(run["n_steps"] / count), run["m"],
                                         rtol, count)
            harmonics, orders = self._periodic_harmonics(samples, exponents, run["vectors"])
            return PeriodicVectors(harmonics * scale[None, :, None], orders)

        vectors = run["vectors"] * scale[:, None]  # back to x = S z
        vectors = vectors / np.linalg.norm(vectors, axis=0)
        scheme = "magnus" if order is None else "gauss-legendre"
        switched = requested_order is None and order is not None
        info = {"scheme": scheme, "order": p,
                "method_detail": f"{scheme}-{p}" + (" (switched from magnus-6)" if switched
                                                   else ""),
                "stiff_switch": False, "switched_from_magnus": switched,
                "n_segments": int(run["m"]), "rtol": float(rtol),
                "error_estimate": float(run["error_estimate"]),
                "matrix_error_estimate": float(run["matrix_error_estimate"]),
                "extrapolated": bool(run["extrapolated"]), "steps_tried": tried,
                "converged": bool(run["converged"]), "liouville_defect": defect,
                "periodicity_defect": closure}
        return (run["log_abs"], run["angle"], vectors, run["n_steps"], info,
                DeferredPeriodicVectors(periodic))

    def _periodic_harmonics(self, steps, exponents, vectors):
        """Harmonics of the periodic eigenvectors p_j(t) = exp(-eta_j t) Phi(t, 0) v_j.

        ``steps`` holds the transition matrices of the M equal intervals of the period
        from the accepted pass of the monodromy (same steps, same accuracy); the
        samples Phi(t_i, 0) v_j at t_i = i T / M, i = 0..M-1, are propagated from them.
        Returns (harmonics (M, n, n) ordered as ``orders``, orders (M,)).
        """
        M = steps.shape[0]
        times = self.system.period * np.arange(M) / M
        n = vectors.shape[0]
        # A column that is the exact conjugate of the one before, with the conjugate
        # exponent (a real system's complex pair, as LAPACK returns it), has the
        # conjugate samples: its harmonic k is the conjugate of the other's -k.
        twin = np.zeros(n, dtype=bool)
        twin[_num.conjugate_twins(vectors, (exponents[1:] == np.conj(exponents[:-1]))
                                  & np.any(vectors[:, :-1].imag != 0, axis=0))] = True
        own = np.nonzero(~twin)[0]
        k = own.size
        # Real and imaginary parts side by side: one real (n, n) x (n, 2k) product per
        # interval.
        x = np.empty((M, n, 2 * k))
        x[0, :, :k] = vectors[:, own].real
        x[0, :, k:] = vectors[:, own].imag
        for i in range(M - 1):
            np.matmul(steps[i], x[i], out=x[i + 1])
        with np.errstate(over="ignore", under="ignore"):
            samples = (x[:, :, :k] + 1j * x[:, :, k:]) \
                * np.exp(-np.outer(times, exponents[own]))[:, None, :]
        orders = np.rint(np.fft.fftfreq(M, 1.0 / M)).astype(int)
        harmonics = np.empty((M, n, n), dtype=complex)
        harmonics[:, :, own] = np.fft.fft(samples, axis=0) / M
        pairs = np.nonzero(twin)[0]
        harmonics[:, :, pairs] = np.conj(harmonics[:, :, pairs - 1][(-np.arange(M)) % M])
        return harmonics, orders

    @staticmethod
    def _segments_needed(spread, m, ratio_max) -> int:
        """Power-of-2 segment count keeping the per-segment multiplier ratio <= ratio_max."""
        need = max(1, math.ceil(spread / math.log(ratio_max)))
        if need <= m:
            return m
        return max(2 * m, 1 << (need - 1).bit_length())


class HillSolver(FloquetSolver):
    """Floquet exponents as eigenvalues of the truncated Hill matrix (``method="hill"``).

    Parameters: ``harmonics``, ``check_convergence``, ``hill_tol`` as in
    :meth:`PeriodicSystem.floquet`.
    """

    name = "hill"

    def __init__(self, system, harmonics: int | None = None, check_convergence: bool = True,
                 hill_tol: float = 1e-6):
        super().__init__(system)
        self.harmonics = None if harmonics is None else check_harmonics(harmonics, "harmonics")
        self.check_convergence = bool(check_convergence)
        self.hill_tol = float(hill_tol)
        if self.harmonics is None:
            self._refuse_a_huge_default()

    def _default_harmonics(self) -> int:
        """The default truncation H = max(8, 2K + 2) for A(t)'s K harmonics."""
        return max(8, 2 * (self.system.A_coefficients.shape[0] // 2) + 2)

    def _refuse_a_huge_default(self):
        K, n = self.system.A_coefficients.shape[0] // 2, self.system.n_states
        H = self._default_harmonics()
        rows = (2 * (H + 2 * self.check_convergence) + 1) * n
        if rows > HILL_DEFAULT_MAX_DIM:
            from symrotor.core.errors import ValidationError

            raise ValidationError(
                f"floquet('hill'): the default truncation harmonics = 2K + 2 = {H} (A(t) "
                f"keeps K = {K} harmonics) needs a Hill matrix of {rows} rows, more than "
                f"{HILL_DEFAULT_MAX_DIM}; give harmonics=H with (2H + 1) x {n} states "
                f"below that (H <= {(HILL_DEFAULT_MAX_DIM // n - 1) // 2 - 2}), enough to "
                "cover the harmonics that matter, or use method='monodromy'")

    def solve(self) -> FloquetResult:
        # LAPACK's threads on a few-hundred-row eigenproblem: 7 s instead of
        # milliseconds when the cores are busy (136 rows, 2 cores, load 5).
        with _single_threaded_blas():
            return super().solve()

    def _exponent_accuracy(self, exponents, info) -> float:
        """``hill_tol`` times the scale of the convergence check, or the change it saw."""
        change = info.get("convergence_change") or 0.0
        return max(self.hill_tol * self._scale(exponents), change,
                   _ROUNDOFF / self.system.period)

    def _scale(self, exponents) -> float:
        """Scale [1/s] of the convergence check: max(1, w, max |Re|)."""
        return max(1.0, self.system.omega, float(np.max(np.abs(exponents.real), initial=0.0)))

    def _hill_once(self, H):
        system = self.system
        n = system.n_states
        lam, vecs = np.linalg.eig(system.hill_matrix(H))
        idx = _num.hill_select(lam, vecs, n, H, system.omega)
        lam = lam[idx]
        # Monodromy eigenvector at t = 0: the Floquet mode's periodic part at t = 0,
        # sum of its harmonic blocks.
        blocks = vecs[:, idx].reshape(2 * H + 1, n, n)
        v0 = blocks.sum(axis=0)
        norms = np.linalg.norm(v0, axis=0)
        v0 = v0 / np.where(norms > 0, norms, 1.0)
        angle = _num.fold_angle(lam.imag * system.period, _EDGE_SNAP_HILL)
        return lam.real * system.period, angle, v0, lam, blocks

    def _solve(self):
        K = self.system.A_coefficients.shape[0] // 2
        H = self._default_harmonics() if self.harmonics is None else self.harmonics
        log_abs, angle, v0, lam, blocks = self._hill_once(H)
        change = None
        if self.check_convergence and K > 0:
            la2, an2, *_ = self._hill_once(H + 2)
            T, w = self.system.period, self.system.omega
            e1 = (log_abs + 1j * angle) / T
            e2 = (la2 + 1j * an2) / T
            # Distance on the cylinder (imaginary parts are only defined modulo w).
            d_im = np.mod(e1.imag[:, None] - e2.imag[None, :] + w / 2, w) - w / 2
            dist = np.hypot(e1.real[:, None] - e2.real[None, :], d_im)
            change = float(np.max(np.min(dist, axis=1)))
            if change > self.hill_tol * self._scale(e1):
                warnings.warn(
                    f"hill: exponents changed by up to {change:.3g} 1/s from harmonics={H} "
                    f"to {H + 2}; increase harmonics", FloquetAccuracyWarning, stacklevel=4)
        info = {"method_detail": "hill", "stiff_switch": False, "harmonics": int(H),
                "convergence_change": change}
        # The Hill eigenvector's blocks are the harmonics -H..H of the periodic
        # eigenvector relative to the Hill eigenvalue itself.
        return log_abs, angle, v0, 0, info, PeriodicVectors(blocks, np.arange(-H, H + 1), lam)


class _TooStiff(Exception):
    """Raised inside MonodromySolver._solve: hand the system to StiffHillSolver."""

    def __init__(self, reason: str, steps_tried):
        super().__init__(reason)
        self.reason, self.steps_tried = reason, list(steps_tried)


class StiffHillSolver(HillSolver):
    """Hill's method for a system too stiff for the monodromy (see :class:`MonodromySolver`).

    The Hill matrix's size depends on the harmonics of A, not on how fast the fastest
    mode decays. H starts at max(8, 2K + 2) and grows (x1.5, up to :data:`HILL_MAX_DIM`)
    until the exponents change from H to H + 2 by at most rtol max(1/T, abs(eta)) (the
    monodromy's relative multiplier error rtol for the slow exponents, a relative error
    rtol of the exponent for the fast ones) plus the round-off of the eigenproblem,
    64 eps (sum over k of the 1-norms of A_k, plus H w); a constant A is exact at any H.

    Parameters
    ----------
    system : PeriodicSystem
    rtol : float
        The monodromy's ``rtol``.
    reason : str
        Why the monodromy handed over (recorded in ``info["method_detail"]``).
    steps_tried : list of int
        Step counts of the monodromy passes before the handover.
    """

    def __init__(self, system, rtol: float = 1e-9, reason: str = "", steps_tried=()):
        super().__init__(system)
        self.rtol, self.reason, self.steps_tried = float(rtol), reason, list(steps_tried)

    def _refuse_a_huge_default(self):
        # the monodromy handed over (not the user's choice); the size loop of _solve
        # stops at HILL_MAX_DIM
        return None

    def _exponent_accuracy(self, exponents, info) -> float:
        """The growth criterion at its largest, rtol max(1/T, max |eta|), or the change seen."""
        T = self.system.period
        largest = float(np.max(np.abs(exponents), initial=0.0))
        return max(self.rtol * max(1.0 / T, largest), info["convergence_change"],
                   _ROUNDOFF / T)

    def _solve(self):
        system = self.system
        T, w, n = system.period, system.omega, system.n_states
        K = system.A_coefficients.shape[0] // 2
        H = self._default_harmonics()
        while True:
            log_abs, angle, v0, lam, blocks = self._hill_once(H)
            if K == 0:  # block-diagonal Hill matrix: its eigenvalues are exact
                change, converged = 0.0, True
                break
            la2, an2, *_ = self._hill_once(H + 2)
            eta, eta2 = (log_abs + 1j * angle) / T, (la2 + 1j * an2) / T
            d_im = np.mod(eta.imag[:, None] - eta2.imag[None, :] + w / 2, w) - w / 2
            moved = np.min(np.hypot(eta.real[:, None] - eta2.real[None, :], d_im), axis=1)
            floor = 64 * np.finfo(float).eps * (
                float(np.abs(system.A_coefficients).sum(axis=0).max()) + H * w)
            allowed = self.rtol * np.maximum(1.0 / T, np.abs(eta)) + floor
            change, converged = float(np.max(moved)), bool(np.all(moved <= allowed))
            if converged or (2 * math.ceil(1.5 * H) + 1) * n > HILL_MAX_DIM:
                break
            H = math.ceil(1.5 * H)
        if not converged:
            warnings.warn(f"hill (stiff system): exponents changed by up to {change:.3g} 1/s "
                          f"from harmonics={H} to {H + 2}, more than rtol={self.rtol:g} "
                          "allows; the Hill matrix is at its size limit",
                          FloquetAccuracyWarning, stacklevel=5)
        info = {"method_detail": f"hill (stiff: {self.reason}; the monodromy would need "
                                 f"more than {LIFTED_MAX_DIM} lifted dimensions or "
                                 "max_steps)",
                "stiff_switch": True, "requested_method": "monodromy", "harmonics": int(H),
                "convergence_change": change, "rtol": self.rtol, "converged": converged,
                "steps_tried": self.steps_tried}
        return log_abs, angle, v0, 0, info, PeriodicVectors(blocks, np.arange(-H, H + 1), lam)


#: The Floquet methods by name (``PeriodicSystem.floquet(method=name)``).
FLOQUET_SOLVERS = {"monodromy": MonodromySolver, "hill": HillSolver}
