"""Linear time-periodic models along a periodic orbit, from exact Jacobians.

``linearize(model, trim_result)`` evaluates ``A = df/dx``, ``B = df/du``,
``C = dg/dx``, ``D = dg/du`` of the model's compiled exact Jacobian along the trimmed
orbit ``x*(t)`` at ``n_samples`` uniformly spaced times over one period, and returns
them as a labelled :class:`symrotor.periodic.PeriodicSystem` (Fourier coefficients by
FFT of the samples).

Period. In the rotating frame the orbit and the Jacobians repeat every revolution,
``2 pi / Omega``. In the fixed frame (multiblade coordinates) they repeat every
``2 pi / (N Omega)`` for odd N, and every ``4 pi / (N Omega)`` for even N because the
reactionless coordinates flip sign over ``2 pi / (N Omega)``
(docs/equations.md "Periodicity"); the model's ``period`` says which.

The orbit. ``linearize`` needs of its orbit what :class:`Orbit` states: ``orbit(t,
frame)`` returning the states as an array of shape ``(n_states, len(t))`` (one column
per time, rows in the state order of that frame) and ``inputs`` (constant, model input
order); optionally ``flight_condition``, which the linear model then carries.
``TrimResult`` and :class:`PeriodicOrbit` are orbits.

Heading. ``psi_f`` is ignorable (nothing depends on it): its column of A is zero and
it only adds a zero exponent, so by default it is left out (``states=None``); the
returned system's ``info``/note says so. ``states="all"`` keeps every state.

Fixed frame from the rotating model. By default (``frame_transform="numeric"``) a
rotating-frame model is not rewritten and recompiled in multiblade coordinates: its
compiled rotating-frame Jacobians are evaluated at the same physical point of the orbit
and transformed exactly with the multiblade matrices, ``x_rot = P(t) z``,

    A_fixed = P^-1 (A_rot P - dP/dt),  B_fixed = P^-1 B_rot,  C_fixed = C_rot P,
    D_fixed = D_rot,

with ``P = [[T1, 0], [Omega T2, T1]]`` on each blade coordinate's (position, rate)
states and the identity elsewhere (docs/equations.md "Multiblade coordinates").
This is the chain rule of the fixed-frame model's equations, so it gives the same
matrices to round-off, without the fixed-frame model's own compile (about a minute for
the default helicopter). ``frame_transform="symbolic"`` differentiates the model
rewritten by :func:`symrotor.mbc.transform_frame` instead (the cross-check).

Evaluation. The times of a sample level (its samples and the midpoints that check it)
are evaluated together: the orbit once for all of them, the compiled Jacobians in chunks
of one mapped call (CasADi ``map`` on :data:`JACOBIAN_THREADS` threads), the multiblade
transform as one batched solve; the matrices are those of one call per time.

Finite differences (``method="central"``) are available for comparison: central
differences of the compiled right-hand side and outputs, step ``h_j = step *
max(1, |z_j|)``; their truncation error is O(h^2 f'''), their round-off
``O(eps |f| / h)``.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from symrotor.core.checks import name_indices
from symrotor.core.flight import FlightCondition
from symrotor.core.model import SymbolicModel
from symrotor.core.numpy_call import MAP_THREADS, map_over_points
from symrotor.periodic.system import PeriodicSystem

__all__ = ["linearize", "LinearizedSystem", "Orbit", "PeriodicOrbit", "orbit_period",
           "fixed_frame_variation", "JACOBIAN_THREADS", "MAX_SAMPLES_PER_REV",
           "orbit_states", "IGNORABLE_STATES", "SAMPLE_RTOL", "SampleError",
           "between_samples_error"]

IGNORABLE_STATES = ("psi_f",)
#: Accuracy ``linearize`` keeps between its samples by default: midway between them every
#: row of A, B, C, D is within this fraction of the row's largest entry.
SAMPLE_RTOL = 1e-4
START_SAMPLES_PER_REV = 48  # first sample count of the doubling (per revolution)
# Where the doubling stops (and warns). The default helicopter needs 1536 per revolution
# for SAMPLE_RTOL at 80-170 kt (README, "Linear models between their samples"); two
# doublings more are the margin.
MAX_SAMPLES_PER_REV = 6144
#: Threads of the mapped Jacobian evaluation (:data:`symrotor.core.numpy_call.MAP_THREADS`).
JACOBIAN_THREADS = MAP_THREADS
_EVALUATION_CHUNK = 256  # times per mapped call (bounded memory; Ctrl-C between chunks)
_MATRIX_LABELS = ("A", "B", "C", "D")
_METHODS = ("exact", "central")
_FRAME_TRANSFORMS = ("numeric", "symbolic")


@dataclass(frozen=True, repr=False, eq=False)
class LinearizedSystem(PeriodicSystem):
    """A :class:`PeriodicSystem` from :func:`linearize`, saying how it was made.

    Attributes
    ----------
    frame : str
        Frame of the states (``"rotating"``, ``"fixed"`` or ``"none"``).
    method : str
        ``"exact"`` (compiled AD Jacobians) or ``"central"`` (finite differences).
    left_out_states : tuple of str
        Model states not in the system (by default the ignorable heading ``psi_f``).
    flight_condition : FlightCondition or None
        The flight condition of the orbit (from its ``flight_condition``, e.g. a
        ``TrimResult``), None when the orbit has none.
    note : str
        One sentence saying all of the above.
    sample_error : float [-] or None
        Largest difference from the exact Jacobians midway between the samples,
        relative to each row's largest entry (:func:`between_samples_error`).
    n_samples : int or None
        Samples over the period the system was made from (at ``k period / n_samples``).
    """

    frame: str = "none"
    method: str = "exact"
    left_out_states: tuple = ()
    note: str = ""
    flight_condition: FlightCondition | None = None
    sample_error: float | None = None
    n_samples: int | None = None

    def __repr__(self) -> str:
        return (f"LinearizedSystem(frame={self.frame!r}, states={self.n_states}, "
                f"inputs={self.n_inputs}, outputs={self.n_outputs}, "
                f"period={self.period:.6g} s, harmonics={self.n_harmonics}, "
                f"method={self.method!r}, left_out={list(self.left_out_states)})")


@runtime_checkable
class Orbit(Protocol):
    """What :func:`linearize` needs of a periodic orbit (the contract it owns).

    Attributes
    ----------
    inputs : array_like, shape (n_inputs,)
        The constant inputs on the orbit, in the model's input order.

    Methods
    -------
    orbit(t, frame)
        States at the times ``t`` [s] (array, shape (n_times,)) in ``frame``
        (``"rotating"``, ``"fixed"``, or None for a model with frame ``"none"``):
        an array of shape ``(n_states, n_times)``, rows in that frame's state order.

    An orbit may also have ``flight_condition`` (a
    :class:`~symrotor.core.flight.FlightCondition`) and ``period`` [s]; the linear model
    carries the first, and the second is the period of a model with frame ``"none"``.
    """

    inputs: object

    def orbit(self, t, frame: str | None = None): ...


@dataclass(frozen=True, eq=False)
class PeriodicOrbit:
    """A periodic orbit given by a callable, for models without a trim result.

    Parameters
    ----------
    states : callable
        ``states(t) -> x`` (one time [s]) in the model's state order.
    inputs : array_like
        Constant inputs on the orbit, in the model's input order.
    period : float [s]
        Period of the orbit.
    frame : str
        Frame of the states returned by ``states``.
    """

    states: object
    inputs: object
    period: float
    frame: str = "none"

    def __post_init__(self):
        if not callable(self.states):
            raise ValueError("states must be a callable t -> x")
        if not np.isfinite(self.period) or self.period <= 0:
            raise ValueError(f"period must be finite and > 0 s, got {self.period}")

    def orbit(self, t, frame=None):
        """States at the times ``t`` [s], shape (n_states, len(t)) (the :class:`Orbit`
        protocol)."""
        if frame not in (None, self.frame):
            raise ValueError(f"this orbit is given in frame {self.frame!r}, not {frame!r}")
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([np.asarray(self.states(ti), dtype=float).reshape(-1) for ti in t],
                        axis=1)


def orbit_period(model: SymbolicModel, default: float | None = None) -> float:
    """Period [s] of a trimmed orbit (and its linearization) in the model's frame."""
    if model.period is not None:
        return model.period
    if default is None:
        raise ValueError(f"model {model.name!r} has frame 'none': give period=")
    return float(default)


def orbit_states(orbit: Orbit, model: SymbolicModel, t) -> np.ndarray:
    """States of ``orbit`` at the times ``t`` in ``model``'s frame, shape (n_states, n_t).

    Checks the orientation the :class:`Orbit` protocol fixes and says what came back
    otherwise.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    frame = None if model.frame == "none" else model.frame
    x = np.asarray(orbit.orbit(t, frame=frame), dtype=float)
    if x.shape != (model.n_states, t.size):
        raise ValueError(f"orbit.orbit(t, frame={frame!r}) returned shape {x.shape}; the "
                         f"Orbit protocol asks for ({model.n_states}, {t.size}): one row per "
                         "state, one column per time")
    return x


def _select(names_all, selection, what: str, default):
    if selection is None:
        return list(default)
    if isinstance(selection, str):
        if selection == "all":
            return list(range(len(names_all)))
        selection = [selection]
    return name_indices(names_all, selection, what)


def _central_jacobians(model, x, u, t, step):
    nx, nu = model.n_states, model.n_inputs
    z = np.concatenate([x, u])
    cols_f, cols_g = [], []
    for j in range(nx + nu):
        h = step * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        fp, fm = model.rhs(zp[:nx], zp[nx:], t), model.rhs(zm[:nx], zm[nx:], t)
        gp, gm = model.output(zp[:nx], zp[nx:], t), model.output(zm[:nx], zm[nx:], t)
        cols_f.append((fp - fm) / (2 * h))
        cols_g.append((gp - gm) / (2 * h))
    J_f, J_g = np.stack(cols_f, axis=1), np.stack(cols_g, axis=1)
    return J_f[:, :nx], J_f[:, nx:], J_g[:, :nx], J_g[:, nx:]


def _mbc_state_maps(model: SymbolicModel, t):
    """``P(t)`` and ``dP/dt`` with ``x_rot = P z_fixed`` (module docstring): (n, n) each
    for one time ``t`` [s], (len(t), n, n) for an array of times."""
    from symrotor.core.mbc import mbc_matrices

    omega = float(model.rotor_speed)
    times = np.atleast_1d(np.asarray(t, dtype=float))
    t1, t2, t3 = mbc_matrices(model.n_blades, omega * times)  # (len(times), N, N) each
    n = model.n_states
    P = np.broadcast_to(np.eye(n), (times.size, n, n)).copy()
    P_dot = np.zeros((times.size, n, n))
    for coord in model.blades:
        pos = np.asarray(coord.position)[:, None], np.asarray(coord.position)[None, :]
        P[:, pos[0], pos[1]] = t1
        P_dot[:, pos[0], pos[1]] = omega * t2  # d T1/dt = Omega T2
        if coord.velocity is not None:
            vel = np.asarray(coord.velocity)[:, None], np.asarray(coord.velocity)[None, :]
            P[:, vel[0], vel[1]] = t1
            P[:, vel[0], pos[1]] = omega * t2
            P_dot[:, vel[0], vel[1]] = omega * t2
            P_dot[:, vel[0], pos[1]] = omega**2 * t3  # d (Omega T2)/dt = Omega^2 T3
    return (P[0], P_dot[0]) if np.ndim(t) == 0 else (P, P_dot)


def _to_fixed_jacobians(model_rot: SymbolicModel, A, B, C, D, t):
    """Rotating-frame Jacobians at ``t`` [s] in multiblade coordinates; ``t`` may be an
    array of times with A, B, C, D stacked along a first axis of that length."""
    P, P_dot = _mbc_state_maps(model_rot, t)
    solve = np.linalg.solve
    return solve(P, A @ P - P_dot), solve(P, B), C @ P, D


def _exact_jacobians(model: SymbolicModel, states, inputs, times):
    """The compiled Jacobians (A, B, C, D) at the columns of ``states`` (n, len(times)),
    each stacked (len(times), rows, cols), in one mapped call."""
    return map_over_points(model.jacobian_function, times.size,
                           (states, inputs, times[None, :]), JACOBIAN_THREADS)


def fixed_frame_variation(model_rot: SymbolicModel, dA, t) -> np.ndarray:
    """A change dA of a rotating-frame state matrix at time t [s] in multiblade coordinates.

    The fixed-frame A is ``P^-1 (A P - P')`` with the multiblade map P(t) of
    ``linearize`` (numeric transform), so a change of A that leaves P alone (e.g. a
    derivative with respect to a model parameter) maps as ``P^-1 dA P``. ``t`` may be an
    array of times with dA stacked along a first axis of that length.
    """
    P = _mbc_state_maps(model_rot, t)[0]
    return np.linalg.solve(P, np.asarray(dA) @ P)


def linearize(model: SymbolicModel, trim_result, frame: str | None = "fixed", *,
              inputs=None, outputs=None, states=None, n_samples: int | None = None,
              method: str = "exact", step: float = 1e-5, period: float | None = None,
              frame_transform: str = "numeric", sample_rtol: float | None = None):
    """Linear time-periodic model along a trimmed orbit.

    Parameters
    ----------
    model : SymbolicModel
        The nonlinear model (any frame; it is transformed to ``frame`` when needed).
    trim_result : Orbit
        A TrimResult, a PeriodicOrbit or anything with ``orbit(t, frame)`` (shape
        (n_states, len(t))) and ``inputs``: the :class:`Orbit` protocol.
    frame : {"fixed", "rotating"} or None
        Frame of the linear model; None keeps the model's own frame (required for
        models with frame ``"none"``).
    inputs, outputs : sequence of str, optional
        Inputs and outputs to keep, by name (default all, in model order).
    states : None, "all" or sequence of str
        None leaves out the ignorable heading ``psi_f``; ``"all"`` keeps every state.
    n_samples : int, optional
        Samples over one period. Default: start at 48 per revolution (at least 16)
        and double until the model is within ``sample_rtol`` of the exact Jacobians
        midway between the samples (at most :data:`MAX_SAMPLES_PER_REV` per
        revolution); a given count is checked the same way and a warning says by how
        much it misses.
    sample_rtol : float [-]
        Accuracy between samples, relative to each row's largest entry
        (:data:`SAMPLE_RTOL`).
    method : {"exact", "central"}
        Exact Jacobians (compiled AD) or central finite differences for comparison.
    step : float
        Relative step of the central differences.
    period : float [s], optional
        Needed only for models with frame ``"none"`` (else taken from the frame).
    frame_transform : {"numeric", "symbolic"}
        For a rotating-frame model linearized in the fixed frame: transform the
        rotating-frame Jacobians with the multiblade matrices (default, no new compile)
        or differentiate the model rewritten in the fixed frame.

    Returns
    -------
    LinearizedSystem
        A PeriodicSystem labelled with the kept state, input and output names and the
        states' roles (``model.state_roles``), which also records the frame, the
        method and the states left out (``note``).
    """
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if not np.isfinite(step) or not 0 < step < 1:
        raise ValueError(f"step must be in (0, 1), got {step}")
    if frame_transform not in _FRAME_TRANSFORMS:
        raise ValueError(f"frame_transform must be one of {_FRAME_TRANSFORMS}, got "
                         f"{frame_transform!r}")
    model_rot = None  # set when the fixed-frame matrices come from the rotating model
    if frame is not None and frame != model.frame:
        if frame not in ("fixed", "rotating"):
            raise ValueError(f"frame must be 'fixed', 'rotating' or None, got {frame!r}")
        if frame == "fixed" and model.frame == "rotating" and frame_transform == "numeric":
            model_rot = model
        model = model.with_frame(frame)  # symbolic only: nothing is compiled unless used
    T = orbit_period(model, period if period is not None else getattr(trim_result, "period",
                                                                       None))

    u_star = np.asarray(trim_result.inputs, dtype=float).reshape(-1)
    if u_star.size != model.n_inputs:
        raise ValueError(f"trim_result.inputs has {u_star.size} entries, the model has "
                         f"{model.n_inputs} inputs")
    default_states = [i for i, n in enumerate(model.state_names) if n not in IGNORABLE_STATES]
    si = _select(model.state_names, states, "state", default_states)
    ui = _select(model.input_names, inputs, "input", range(model.n_inputs))
    oi = _select(model.output_names, outputs, "output", range(model.n_outputs))
    left_out = [n for i, n in enumerate(model.state_names) if i not in si]

    cache: dict[float, tuple] = {}
    source = model if model_rot is None else model_rot

    def evaluate(times):
        # Many times at once: the orbit's harmonic series and the mapped Jacobian call
        # cost little more for a chunk of times than for one.
        new = [t for t in dict.fromkeys(float(t) for t in times) if t not in cache]
        for start in range(0, len(new), _EVALUATION_CHUNK):
            chunk = np.array(new[start:start + _EVALUATION_CHUNK])
            x = orbit_states(trim_result, source, chunk)
            if method == "exact":
                A, B, C, D = _exact_jacobians(source, x, u_star, chunk)
            else:
                A, B, C, D = (np.stack(m) for m in zip(*(
                    _central_jacobians(source, x[:, k], u_star, t, step)
                    for k, t in enumerate(chunk)), strict=True))
            if model_rot is not None:
                A, B, C, D = _to_fixed_jacobians(model_rot, A, B, C, D, chunk)
            for k, t in enumerate(chunk.tolist()):
                cache[t] = (A[k][np.ix_(si, si)], B[k][np.ix_(si, ui)],
                            C[k][np.ix_(oi, si)], D[k][np.ix_(oi, ui)])

    def matrices(t):
        evaluate([t])
        return cache[float(t)]

    t_rev = model.revolution_period if np.isfinite(model.revolution_period) else T
    aliased = _outputs_not_repeating(matrices, T) if T < t_rev else ()
    if aliased:
        listed = ", ".join(model.output_names[oi[i]] for i in aliased)
        warnings.warn(f"linearize: the outputs {listed} "
                      f"do not repeat over the {model.frame}-frame period {T:.6g} s "
                      "(per-blade quantities repeat every revolution), so their rows of C "
                      "and D are aliased; linearize in the rotating frame or leave them out "
                      "(outputs=...)", stacklevel=2)
    sample_rtol = SAMPLE_RTOL if sample_rtol is None else sample_rtol
    if not (np.isfinite(sample_rtol) and sample_rtol > 0):
        raise ValueError(f"sample_rtol must be finite and > 0, got {sample_rtol!r}")
    adaptive = n_samples is None
    if adaptive:
        n_samples = max(16, int(round(START_SAMPLES_PER_REV * T / t_rev)))
        max_samples = max(n_samples, int(round(MAX_SAMPLES_PER_REV * T / t_rev)))
    if int(n_samples) != n_samples or n_samples < 4:
        raise ValueError(f"n_samples must be an integer >= 4, got {n_samples}")
    n_samples = int(n_samples)
    names = dict(state_names=tuple(model.state_names[i] for i in si),
                 input_names=tuple(model.input_names[i] for i in ui),
                 output_names=tuple(model.output_names[i] for i in oi),
                 state_roles=(tuple(model.state_roles[i] for i in si)
                              if model.state_roles else None),
                 revolution_period=(float(model.revolution_period)
                                    if np.isfinite(model.revolution_period) else None))
    while True:
        # the times from_function and between_samples_error evaluate, by their expressions
        evaluate([i * T / n_samples for i in range(n_samples)]
                 + [(2 * i + 1) * T / (2 * n_samples) for i in range(n_samples)])
        with warnings.catch_warnings():  # replaced by the measured check below
            warnings.filterwarnings("ignore", message=".*highest harmonic the")
            system = LinearizedSystem.from_function(matrices, T, n_samples, **names)
        error = between_samples_error(system, matrices, n_samples, skip_outputs=aliased)
        if error.value <= sample_rtol or not adaptive or n_samples >= max_samples:
            break
        n_samples *= 2  # the midpoints just checked are half of the new samples
    if error.value > sample_rtol:
        warnings.warn(f"linearize: between its {n_samples} samples the linear model is off "
                      f"the exact Jacobians by up to {error.value:.2g} of a row's largest "
                      f"entry ({error.where}), above sample_rtol = {sample_rtol:g}; "
                      "give more n_samples (or a smoother model)", stacklevel=2)
    note = (f"linearized in the {model.frame} frame ({method} Jacobians, {n_samples} samples "
            f"over the period {T:.6g} s; between samples within {error.value:.1g} of each "
            "row's largest entry)")
    if model_rot is not None:
        note += "; rotating-frame Jacobians transformed by the multiblade matrices"
    if left_out:
        note += f"; left out (ignorable): {', '.join(left_out)}"
    if aliased:
        note += (f"; {len(aliased)} outputs do not repeat over the period (aliased C, D "
                 "rows, left out of the accuracy check)")
    return dataclasses.replace(
        system, frame=model.frame, method=method, left_out_states=tuple(left_out), note=note,
        flight_condition=getattr(trim_result, "flight_condition", None),
        sample_error=float(error.value), n_samples=n_samples)


@dataclass(frozen=True)
class SampleError:
    """Largest row-relative difference between a linear model and the exact matrices.

    Attributes
    ----------
    value : float [-]
        max over the checked times, matrices and rows of
        ``|M_fourier(t) - M(t)|`` divided by the row's largest ``|M|`` over the samples
        and checked times (rows whose largest entry is below 1e-12 of the matrix's are
        compared with the matrix's largest entry instead: they are round-off).
    where : str
        The matrix, row name and time (fraction of the period) of that maximum.
    """

    value: float
    where: str


def _outputs_not_repeating(matrices, period: float) -> tuple[int, ...]:
    """Output rows whose C or D at ``t + period`` differs from ``t`` (beyond 1e-9 of the
    matrix's largest entry) at two generic times: they do not have the system's period."""
    rows = set()
    for t in (0.0, 0.37 * period):
        now, later = matrices(t), matrices(t + period)
        for k in (2, 3):  # C, D
            a, b = np.asarray(now[k]), np.asarray(later[k])
            if a.size:
                bad = np.max(np.abs(a - b), axis=1) > 1e-9 * max(np.max(np.abs(a)), 1e-300)
                rows.update(np.flatnonzero(bad).tolist())
    return tuple(sorted(rows))


def between_samples_error(system: PeriodicSystem, matrices, n_samples: int, *,
                          skip_outputs=()) -> SampleError:
    """How well ``system`` reproduces ``matrices(t)`` midway between its samples.

    ``matrices(t) -> (A, B, C, D)`` is what was sampled at ``t_i = i T / n_samples``; the
    check evaluates it at ``t = (2 i + 1) T / (2 n_samples)`` (the same expression as
    the samples of ``2 n_samples``, so a cache keyed by t serves a doubling). Midpoints
    are where trigonometric interpolation between equispaced samples errs most.
    ``skip_outputs``: output rows (of C and D) left out of the check.
    """
    T = system.period
    times = [(2 * i + 1) * T / (2 * n_samples) for i in range(n_samples)]
    samples = [matrices(i * T / n_samples) for i in range(n_samples)]
    exact = [matrices(t) for t in times]
    worst, where = 0.0, "none"
    for k, label in enumerate(_MATRIX_LABELS):
        at_mid = np.stack([np.asarray(m[k], dtype=float) for m in exact])
        if at_mid.size == 0:
            continue
        at_samples = np.stack([np.asarray(m[k], dtype=float) for m in samples])
        row_max = np.maximum(np.abs(at_mid).max(axis=(0, 2)), np.abs(at_samples).max(axis=(0, 2)))
        floor = 1e-12 * max(float(row_max.max()), np.finfo(float).tiny)
        scale = np.where(row_max > floor, row_max, max(float(row_max.max()), 1.0))
        model_mid = getattr(system, label)(np.asarray(times))
        rel = np.abs(model_mid - at_mid) / scale[None, :, None]
        if label in "CD" and skip_outputs:
            rel[:, list(skip_outputs), :] = 0.0
        i_t, i_row, _ = np.unravel_index(int(np.argmax(rel)), rel.shape)
        if rel[i_t, i_row, :].max() > worst:
            worst = float(rel.max())
            rows = system.state_names if label in "AB" else system.output_names
            row = rows[i_row] if rows else str(i_row)
            where = f"{label}, row {row}, t = {times[i_t] / T:.3f} T"
    return SampleError(value=worst, where=where)
