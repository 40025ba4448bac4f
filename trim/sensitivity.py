"""Exact sensitivities of a trim to the model's runtime parameters (implicit functions).

At a trim the harmonic-balance equations E(z, p) = 0 hold (Galerkin residual and the
flight-path equation; z the unknown coefficients, controls and angle of attack, p the
runtime parameters of :mod:`symrotor.core.parameters`). By the implicit-function
theorem the trim moves with p as

    dz/dp = -(dE/dz)^-1 dE/dp,

with dE/dz the Jacobian IPOPT solves with (the compiled closed form of
:attr:`trim.HarmonicBalance.compiled_residual_function`) and dE/dp = [dR/dp; 0]
(:meth:`trim.HarmonicBalance.parameter_jacobian`; the flight-path equation has no
p). The controls and attitude follow from dz/dp; the power, the orbit mean of
``power_main + power_tail``, from the chain rule through the orbit states, the inputs
and p itself: mean_j (C_j P_j dc/dp + D_j du/dp + dg/dp(t_j)). Everything is exact to
round-off at the converged trim (docs/parameters.md); central differences of re-solved
trims converge to it (tests/validation/test_trim_sensitivities.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symrotor.core.errors import ValidationError

from .solver import PILOT_CONTROLS, TrimResult, build_problem

__all__ = ["TrimSensitivities", "floquet_sensitivities", "trim_sensitivities"]

#: A trim handed to :func:`trim_sensitivities` must satisfy its equations to this scaled
#: residual (the solver stops below 1e-8, typically at 1e-12; a result of another model
#: or condition is far off).
SENSITIVITY_RESIDUAL_TOL = 1e-6


@dataclass(frozen=True)
class TrimSensitivities:
    """Derivatives of a trim with respect to the runtime parameters p.

    Attributes
    ----------
    parameter_names, parameter_units : tuple of str
        The columns (the model's ``parameters``).
    controls : dict[str, numpy.ndarray]
        d control / d p for the pilot controls [rad per parameter unit].
    attitude : dict[str, numpy.ndarray]
        d pitch, d roll, d angle_of_attack / d p [rad per parameter unit].
    power : numpy.ndarray
        d (power_main + power_tail) / d p [W per parameter unit].
    """

    parameter_names: tuple
    parameter_units: tuple
    controls: dict
    attitude: dict
    power: np.ndarray

    def derivative(self, quantity: str, parameter: str) -> float:
        """d quantity / d parameter; quantity ``"power"``, a control or an attitude."""
        from symrotor.core.checks import name_index

        j = name_index(self.parameter_names, parameter, "parameter")
        table = {"power": self.power, **self.controls, **self.attitude}
        i = name_index(tuple(table), quantity, "trim quantity")
        return float(table[tuple(table)[i]][j])

    def summary(self) -> dict:
        """JSON-ready: per parameter, d power [kW/unit] and d controls [deg/unit]."""
        out = {}
        for j, (name, unit) in enumerate(zip(self.parameter_names, self.parameter_units,
                                             strict=True)):
            out[name] = {"unit": unit, "power_kw": float(self.power[j]) / 1e3,
                         "controls_deg": {k: float(np.degrees(v[j]))
                                          for k, v in self.controls.items()}}
        return out


def trim_sensitivities(model, result: TrimResult, *, fuselage_multiples: int = 2,
                       n_samples: int | None = None) -> TrimSensitivities:
    """d(controls, attitude, power)/dp of a converged trim, by the implicit-function theorem.

    Parameters
    ----------
    model : SymbolicModel
        The model ``result`` was trimmed with; it must have runtime parameters.
    result : TrimResult
        A converged trim of ``model``.
    fuselage_multiples, n_samples :
        As given to :func:`trim.trim` (the discretization the equations are written on).

    Raises
    ------
    ValidationError
        A model without runtime parameters, a result that did not converge or is not a
        trim of this model (its equations are not satisfied).
    """
    problem, dz, dc, du = _trim_derivatives(model, result, fuselage_multiples, n_samples)
    hb = problem.hb
    nf = problem.free_index.size
    controls = {n: du[i] for n, i in zip(PILOT_CONTROLS, problem.control_index, strict=True)}
    attitude = {"pitch": dc[hb.coefficient_index("theta", "0")],
                "roll": dc[hb.coefficient_index("phi", "0")], "angle_of_attack": dz[nf + 4]}
    c = hb.coefficients_from_samples(result.orbit(hb.sample_times))
    return TrimSensitivities(parameter_names=model.parameter_names,
                             parameter_units=model.parameters.units, controls=controls,
                             attitude=attitude,
                             power=_power_sensitivity(model, hb, c, result.inputs, dc, du))


def _trim_derivatives(model, result, fuselage_multiples, n_samples):
    """(problem, dz/dp, dc/dp, du/dp) at the trim ``result`` (all runtime parameters)."""
    if model.parameters is None:
        raise ValidationError(f"model {model.name!r} has no runtime parameters")
    if not isinstance(result, TrimResult) or not result.converged:
        raise ValidationError("result must be a converged TrimResult")
    problem = build_problem(model, result.airspeed, result.flight_path_angle,
                            result.sideslip, result.harmonics,
                            fuselage_multiples=fuselage_multiples, n_samples=n_samples,
                            guess=result)
    z, flight = problem.unknowns, problem.flight
    values = ca.Function("trim_point", [z, flight], [
        problem.equations, ca.jacobian(problem.equations, z), problem.coefficients,
        ca.jacobian(problem.coefficients, z), problem.inputs, ca.jacobian(problem.inputs, z)])
    e, jac, c, dc_dz, u, du_dz = (np.asarray(v) for v in values(
        problem.guess, [problem.airspeed, problem.flight_path_angle, problem.sideslip]))
    scaled = np.max(np.abs(e.ravel() / problem.equation_scale))
    if scaled > SENSITIVITY_RESIDUAL_TOL:
        raise ValidationError(f"result is not a trim of model {model.name!r} at these "
                              f"parameters: scaled residual {scaled:.3g} > "
                              f"{SENSITIVITY_RESIDUAL_TOL:g}")
    c, u = c.ravel(), u.ravel()
    de_dp = np.vstack([problem.hb.parameter_jacobian(c, u),
                       np.zeros((1, len(model.parameters)))])
    dz = -np.linalg.solve(jac, de_dp)
    return problem, dz, dc_dz @ dz, du_dz @ dz


def floquet_sensitivities(model, result: TrimResult, parameters, frame: str = "fixed", *,
                          n_samples: int | None = None, n_steps: int | None = None,
                          step_factor: float = 0.05):
    """Floquet exponents of the trimmed orbit's linear model and their exact p-derivatives.

    The linear model's A(t) moves with p directly and through the trim, so
    dA/dp_j (t) = d/de A(x*(t) + e dx*/dp_j, u* + e du*/dp_j, p + e e_j) (the model's
    compiled ``jac_dir`` along the orbit's derivative from the implicit-function
    theorem, :func:`trim_sensitivities`), sampled as :func:`symrotor.linearize`
    samples A and interpolated by the same Fourier series. The monodromy and its
    sensitivities are marched by :class:`symrotor.periodic.floquet_ad.SampledMonodromy`
    (RK4, exact derivatives of that product; eigenvalue perturbation).

    Parameters
    ----------
    model : SymbolicModel
        Rotating-frame model with runtime parameters (the helicopter).
    result : TrimResult
        A converged trim of ``model``.
    parameters : sequence of str
        Runtime parameter names (the columns of the gradients).
    frame : {"fixed", "rotating"}
        Frame of the linear model (``linearize``'s; the ignorable psi_f left out).
    n_samples : int, optional
        Samples of ``linearize`` (default: its adaptive choice).
    n_steps, step_factor :
        RK4 steps over the period (:class:`~symrotor.periodic.floquet_ad.SampledMonodromy`).

    Returns
    -------
    (FloquetSensitivity, LinearizedSystem)
        Exponents [1/s] sorted by decreasing real part and their gradients
        [1/s per parameter unit], ``parameters`` the values of the named parameters;
        and the linear model at p.
    """
    from symrotor.core.numpy_call import map_over_points
    from symrotor.dynamics.linearization import (
        fixed_frame_variation,
        linearize,
        orbit_states,
    )
    from symrotor.periodic.floquet_ad import SampledMonodromy
    from symrotor.periodic.system import PeriodicSystem

    if model.frame != "rotating" or frame not in ("fixed", "rotating"):
        raise ValidationError(f"floquet_sensitivities needs a rotating-frame model and frame "
                              f"'fixed' or 'rotating', got {model.frame!r} and {frame!r}")
    columns = [model.parameters.index(name) for name in parameters]
    problem, _, dc, du = _trim_derivatives(model, result, 2, None)
    plant = linearize(model, result, frame, n_samples=n_samples)
    names = plant.state_names
    frame_names = model.with_frame(frame).state_names if frame != model.frame \
        else model.state_names
    keep = [frame_names.index(n) for n in names]
    jac_dir, p0 = model.parametric_function("jac_dir"), model.parameter_vector
    n_s, T = plant.n_samples, plant.period
    times = np.arange(n_s) * T / n_s
    x_star = orbit_states(result, model, times)
    samples = np.empty((len(columns), n_s, len(keep), len(keep)))
    for k, j in enumerate(columns):
        d_orbit = problem.hb.states(dc[:, j], times)
        # all samples in one mapped call (threads as linearize's Jacobians)
        d_a, = map_over_points(jac_dir, n_s, (x_star, result.inputs, p0, times[None, :],
                                              d_orbit, du[:, j], np.eye(p0.size)[j]))
        if frame == "fixed":
            d_a = fixed_frame_variation(model, d_a, times)
        samples[k] = d_a[:, keep][:, :, keep]
    variations = [PeriodicSystem.from_samples(samples[k], period=T, trim_rtol=0.0)
                  for k in range(len(columns))]
    monodromy = SampledMonodromy(plant.A, lambda t: np.stack([v.A(t) for v in variations]),
                                 T, p0[columns], n_steps=n_steps, step_factor=step_factor)
    return monodromy.sensitivity(), plant


def _power_sensitivity(model, hb, c, u, dc, du) -> np.ndarray:
    """d mean(power_main + power_tail) / dp over the trim's samples (chain rule)."""
    rows = [model.output_index(n) for n in ("power_main", "power_tail")
            if n in model.output_names]
    t = hb.sample_times
    m, nx, nu = t.size, model.n_states, model.n_inputs
    X = hb.states(c, t)
    P = hb.state_matrix(t)
    args = [X, np.tile(u[:, None], (1, m)), np.tile(model.parameter_vector[:, None], (1, m)),
            t[None, :]]
    _, _, C, D = (np.asarray(a) for a in model.parametric_function("jac").map(m)(*args))
    _, G = (np.asarray(a) for a in model.parametric_function("jac_p").map(m)(*args))
    n_p = dc.shape[1]
    total = np.zeros(n_p)
    for j in range(m):
        dx = P[j * nx:(j + 1) * nx, :] @ dc
        total += (C[rows, j * nx:(j + 1) * nx] @ dx + D[rows, j * nu:(j + 1) * nu] @ du
                  + G[rows, j * n_p:(j + 1) * n_p]).sum(axis=0)
    return total / m
