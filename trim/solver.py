"""Trim of a rotating-frame helicopter model by Galerkin harmonic balance and IPOPT.

Steady straight flight at airspeed V, flight-path angle gamma (climb > 0) and
sideslip beta. The periodic orbit of the coupled model is the unknown:

* reference-blade modal coordinates and rates: harmonics 0..H;
* fuselage states (u..psi_f) and inflow (nu0, nus, nuc, nu_tr): harmonics 0, N, 2N
  (the coupled orbit vibrates at N/rev; more multiples on request);
* pilot controls theta0, theta1c, theta1s, theta_tr (IBC inputs held at zero);
* alpha, the mean incidence of the CG velocity in the body x-z plane.

Conditions fixed instead of solved: the mean body velocities
(u0, v0, w0) = V (cos alpha cos beta, sin beta, sin alpha cos beta), and the gauge
psi_f0 = 0 (heading is ignorable). Mean p, q, r come from the harmonic balance.

Counting (square system): Galerkin equations = coefficients c (every state on its
own harmonic set). Unknowns = c - 4 (u0, v0, w0, psi_f0 fixed) + 4 controls + alpha
= c + 1; equations = c + 1 (the flight-path condition: mean earth-axis vertical
velocity -V sin gamma, divided by V so that it stays regular in hover, where it
only fixes the irrelevant alpha).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from symrotor.core import checks
from symrotor.core.errors import TrimError, ValidationError
from symrotor.core.flight import FlightCondition
from symrotor.core.mbc import convert_states, fixed_frame_state_names
from symrotor.core.model import BladeCoordinates
from symrotor.core.results import ResultIO
from symrotor.core.units import deg, ms_to_kts
from symrotor.physics import names as _names
from symrotor.physics.power import BREAKDOWN_KEYS, engine_power

from .guess import rigid_blade_trim
from .harmonic_balance import HarmonicBalance, harmonic_basis, solve_square

# The helicopter's names (defined once in symrotor.physics.names; kept here by these
# names for the contract below and for existing imports).
FUSELAGE_STATES = _names.FUSELAGE_STATES
MAIN_INFLOW = _names.MAIN_INFLOW_STATES
TAIL_INFLOW = _names.TAIL_INFLOW_STATES
PILOT_CONTROLS = _names.PILOT_CONTROLS
#: What trim needs of a model, by name (the rest of the contract: :func:`trim_requirements`).
REQUIRED_STATES = FUSELAGE_STATES + MAIN_INFLOW + TAIL_INFLOW
REQUIRED_INPUTS = PILOT_CONTROLS
SOLVER_TOL = 1e-8  # max-norm of the scaled equations at convergence
#: Largest advance ratio mu = V / (Omega R) that trim accepts: beyond 0.5 the quasi-steady
#: blade-element and inflow models are not credible (reverse flow over much of the disk).
MAX_ADVANCE_RATIO = 0.5

# Typical magnitudes of the unknowns (the scaling that makes IPOPT's iterates O(1)).
_STATE_SCALE = {"u": 10.0, "v": 10.0, "w": 10.0, "p": 0.1, "q": 0.1, "r": 0.1, "phi": 0.1,
                "theta": 0.1, "psi_f": 0.1, "nu0": 0.05, "nus": 0.02, "nuc": 0.02,
                "nu_tr": 0.05}


@dataclass(frozen=True)
class TrimResult(ResultIO):
    """A trimmed periodic orbit. SI units and radians throughout.

    Attributes
    ----------
    airspeed, flight_path_angle, sideslip : float [m/s], [rad], [rad]
    harmonics : int
        Blade harmonics 0..H.
    converged : bool
    controls : dict[str, float] [rad]
        theta0 (root collective along the linear twist), theta1c, theta1s, theta_tr.
    attitude : dict[str, float] [rad]
        Mean pitch and roll; ``angle_of_attack`` of the CG velocity.
    inflow : dict[str, float] [-]
        Mean nu0, nus, nuc, nu_tr.
    blade_harmonics : dict[str, numpy.ndarray]
        Reference-blade coefficients per coordinate (labels in ``coefficient_labels``).
    power_main, power_tail, power : float [W]
        Shaft power of the main and tail rotors (aerodynamic torque times rotor speed)
        and their sum.
    advance_ratio, thrust_coefficient_over_solidity : float [-]
    residuals : dict[str, float]
        Max-norm per equation group at the solution (group units).
    max_residual : float
        Max of the scaled equations (dimensionless; solver tolerance 1e-8).
    solver : dict
        IPOPT status, iterations, wall time [s], number of unknowns, samples.
    inputs : numpy.ndarray [rad]
        Trimmed input vector in the model's ``input_names`` order (IBC zero).
    input_names, state_names, fixed_state_names : tuple of str
    coefficients : numpy.ndarray
        Harmonic coefficients of the independent states.
    layout : dict
        ``states`` (model indices), ``harmonics`` (per state), ``followers``
        ({index: [reference index, blade]}), ``period`` [s], ``n_blades``,
        ``blade_groups`` (position and velocity index lists per blade coordinate).
    power_breakdown : dict[str, float] [W]
        ``BREAKDOWN_KEYS`` (symrotor.physics.power): induced, profile, parasite and
        climb power by the energy method over the trimmed revolution (NaN for a model
        without ``info["power_breakdown"]``), the tail rotor's shaft power and the
        transmission and accessory losses (docs/performance.md).
    engine_power : float [W]
        ``power`` plus the transmission and accessory losses.
    """

    airspeed: float
    flight_path_angle: float
    sideslip: float
    harmonics: int
    converged: bool
    controls: dict
    attitude: dict
    inflow: dict
    blade_harmonics: dict
    power_main: float
    power_tail: float
    power: float
    advance_ratio: float
    thrust_coefficient_over_solidity: float
    residuals: dict
    max_residual: float
    solver: dict
    inputs: np.ndarray
    input_names: tuple
    state_names: tuple
    fixed_state_names: tuple
    coefficients: np.ndarray
    layout: dict = field(repr=False)
    power_breakdown: dict = field(default_factory=dict)
    engine_power: float = math.nan

    @property
    def flight_condition(self) -> FlightCondition:
        """Airspeed, flight-path angle and sideslip of this trim."""
        return FlightCondition(self.airspeed, self.flight_path_angle, self.sideslip)

    @property
    def period(self) -> float:
        """Period of the orbit in the rotating frame, one revolution [s]."""
        return float(self.layout["period"])

    # -- orbit ---------------------------------------------------------------------------
    def _rotating_states(self, t) -> np.ndarray:
        lay = self.layout
        omega = 2 * np.pi / lay["period"]
        nx = len(self.state_names)
        X = np.zeros((nx, t.size))
        starts = np.cumsum([0] + [2 * len(h) - (0 in h) for h in lay["harmonics"]])
        column = {}
        for j, (i, hs) in enumerate(zip(lay["states"], lay["harmonics"], strict=True)):
            column[i] = (starts[j], starts[j + 1], hs)
        followers = {int(k): v for k, v in lay["followers"].items()}
        for i in range(nx):
            ref, b = followers.get(i, (i, 0))
            a, e, hs = column[ref]
            shifted = t + b * lay["period"] / max(lay["n_blades"], 1)
            X[i] = harmonic_basis(shifted, hs, omega) @ self.coefficients[a:e]
        return X

    def orbit(self, t, frame: str = "rotating") -> np.ndarray:
        """Periodic state x*(t): rows in the model's ``state_names`` order of ``frame``.

        Parameters
        ----------
        t : array_like [s]
        frame : ``"rotating"`` (individual blades) or ``"fixed"`` (multiblade
            coordinates of :mod:`symrotor.core.mbc`, ``0, 1c, 1s, ..., d`` per blade
            coordinate, and their time derivatives; rows named ``fixed_state_names``).

        Returns
        -------
        numpy.ndarray, shape (n_states, len(t))
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        X = self._rotating_states(t)
        if frame == "rotating":
            return X
        if frame != "fixed":
            raise ValueError(f"frame must be 'rotating' or 'fixed', got {frame!r}")
        return _to_multiblade(X, t, self.layout)

    # -- display -------------------------------------------------------------------------
    def summary(self) -> dict:
        """The command-line JSON document (degrees, knots, kW)."""

        c = self.controls
        return {
            "airspeed_kts": ms_to_kts(self.airspeed),
            "converged": bool(self.converged),
            "advance_ratio": self.advance_ratio,
            "thrust_coefficient_over_solidity": self.thrust_coefficient_over_solidity,
            "power_kw": self.power / 1e3,
            "engine_power_kw": _kilowatts(self.engine_power),
            "power_breakdown_kw": {k: _kilowatts(self.power_breakdown.get(k, math.nan))
                                   for k in BREAKDOWN_KEYS},
            "controls_deg": {"collective": deg(c["theta0"]),
                             "longitudinal_cyclic": deg(c["theta1s"]),
                             "lateral_cyclic": deg(c["theta1c"]),
                             "tail_collective": deg(c["theta_tr"])},
            "attitude_deg": {"pitch": deg(self.attitude["pitch"]),
                             "roll": deg(self.attitude["roll"])},
            "max_residual": self.max_residual,
        }

    def plot(self):
        """Orbit over one revolution: fuselage rates, attitudes, blade coordinates, inflow."""
        import matplotlib.pyplot as plt

        period = self.layout["period"]
        t = np.linspace(0, period, 181)
        X = self.orbit(t)
        psi = np.degrees(2 * np.pi * t / period)
        fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
        groups = [("body rates [rad/s]", ("p", "q", "r")),
                  ("attitude [rad]", ("phi", "theta")),
                  ("reference blade", tuple(n for n in self.state_names
                                            if n.endswith("_b0"))),
                  ("inflow [-]", MAIN_INFLOW + TAIL_INFLOW)]
        for ax, (title, names) in zip(axes.ravel(), groups, strict=True):
            for n in names:
                if n in self.state_names:
                    ax.plot(psi, X[self.state_names.index(n)], label=n)
            ax.set_title(title)
            ax.legend(fontsize=8)
            ax.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel("azimuth psi [deg]")
        fig.suptitle(f"trim at {self.airspeed:.1f} m/s: power {self.power / 1e3:.0f} kW, "
                     f"C_T/sigma {self.thrust_coefficient_over_solidity:.4f}")
        fig.tight_layout()
        return fig


def _kilowatts(watts: float):
    """[W] -> [kW] for a summary; None (JSON null) where the model gives no value."""
    return float(watts) / 1e3 if math.isfinite(watts) else None


def _to_multiblade(X, t, layout) -> np.ndarray:
    """Rotating-frame orbit (n_states, n_times) -> multiblade coordinates, same shape."""
    blades = [BladeCoordinates(tuple(pos), tuple(vel) if vel else None, f"blade{j}")
              for j, (pos, vel) in enumerate(layout["blade_groups"])]
    Z = convert_states(X.T, t, blades=blades, n_blades=layout["n_blades"],
                       rotor_speed=2 * np.pi / layout["period"], to_fixed=True)
    return Z.T


# -- problem construction ------------------------------------------------------------------
def trim_requirements(model) -> list[str]:
    """What ``model`` lacks for :func:`trim`: an empty list when it can be trimmed.

    The contract: a :class:`~symrotor.core.model.SymbolicModel` in the rotating frame,
    with blade coordinates (``model.blades``: the reference blade's harmonics are the
    unknowns, the other blades follow), ``rotor_speed > 0``, the states
    :data:`REQUIRED_STATES` (fuselage u .. psi_f, main-rotor inflow nu0, nus, nuc, tail
    inflow nu_tr) and the inputs :data:`REQUIRED_INPUTS` (the pilot controls; any other
    input, e.g. IBC, is held at ``ibc_inputs``), and a
    :class:`~symrotor.physics.params.HelicopterConfig` as ``model.config`` (the analytic
    start and the scaling read it). Optional outputs, used for the result when present:
    ``thrust`` or ``ct``, ``mu``, ``power_main``, ``power_tail``.

    Examples
    --------
    >>> from symrotor.examples import blade_oscillators
    >>> trim_requirements(blade_oscillators(4))[0]
    'states u, v, w, p, q, r, phi, theta, psi_f, nu0, nus, nuc, nu_tr'
    """
    from symrotor.physics.params import HelicopterConfig

    missing = []
    states = [n for n in REQUIRED_STATES if n not in model.state_names]
    if states:
        missing.append("states " + ", ".join(states))
    inputs = [n for n in REQUIRED_INPUTS if n not in model.input_names]
    if inputs:
        missing.append("inputs " + ", ".join(inputs))
    if model.frame != "rotating":
        missing.append(f"a rotating-frame model (model.frame is {model.frame!r}; use "
                       "model.with_frame('rotating'))")
    if not model.blades:
        missing.append("blade coordinates (model.blades is empty)")
    if not model.rotor_speed > 0:
        missing.append("a rotor (rotor_speed > 0 rad/s)")
    if not isinstance(model.config, HelicopterConfig):
        missing.append("a HelicopterConfig as model.config (symrotor.load_config()), got "
                       f"{type(model.config).__name__}")
    return missing


def max_airspeed(config) -> float:
    """Largest airspeed trim accepts [m/s]: ``MAX_ADVANCE_RATIO`` Omega R of ``config``.

    The one airspeed range of the packages: trim, sweeps, the study and every command
    that takes airspeeds refuse speeds outside [0, max_airspeed] before any work.
    """
    return MAX_ADVANCE_RATIO * config.rotor.rotor_speed * config.rotor.radius


def _validate(model, airspeed, flight_path_angle, sideslip, harmonics):
    missing = trim_requirements(model)
    if missing:
        raise ValidationError(f"model {model.name!r} cannot be trimmed: it lacks "
                         + "; ".join(missing) + " (trim.solver.trim_requirements)")
    checks.finite_number(airspeed, "airspeed", low=0.0, high=max_airspeed(model.config),
                         unit="m/s", reason=f"advance ratio <= {MAX_ADVANCE_RATIO:g}")
    if not (math.isfinite(flight_path_angle) and abs(flight_path_angle) <= math.radians(30)):
        raise ValidationError(f"flight_path_angle must be in [-0.524, 0.524] rad (30 deg), got "
                         f"{flight_path_angle!r}")
    if not (math.isfinite(sideslip) and abs(sideslip) <= math.radians(30)):
        raise ValidationError(f"sideslip must be in [-0.524, 0.524] rad (30 deg), got {sideslip!r}")
    n_b = model.n_blades
    if not isinstance(harmonics, int) or harmonics < n_b + 1:
        raise ValidationError(f"harmonics must be an integer >= N + 1 = {n_b + 1}: the blade "
                         f"harmonics N-1, N, N+1 carry the N/rev hub loads that make the "
                         f"fuselage vibrate; got {harmonics!r}")


@dataclass(frozen=True, eq=False)
class TrimProblem:
    """The trim equations as CasADi expressions (also what ``opti=`` returns).

    Attributes
    ----------
    hb : HarmonicBalance
    unknowns : casadi.MX
        The unknown vector (an Opti variable when built inside an Opti).
    equations : casadi.MX
        Unscaled equations (Galerkin residuals, then the flight-path condition).
    coefficients, inputs, angle_of_attack : casadi.MX
        Expressions of the unknowns: full coefficient vector, model input vector.
    unknown_scale, equation_scale : numpy.ndarray
    guess : numpy.ndarray
    """

    hb: HarmonicBalance
    unknowns: ca.MX
    equations: ca.MX
    coefficients: ca.MX
    inputs: ca.MX
    angle_of_attack: ca.MX
    unknown_scale: np.ndarray
    equation_scale: np.ndarray
    guess: np.ndarray
    free_index: np.ndarray
    control_index: tuple
    flight: object
    airspeed: float
    flight_path_angle: float
    sideslip: float
    blade_harmonics: int


def typical_magnitude(model, state: str) -> float:
    """Typical magnitude of a state in its own units: the trim's unknown scaling.

    Body velocities 10 m/s, rates and angles 0.1 rad(/s), inflow 0.05 or 0.02; flap
    and lag modal coordinates 0.05 R (tip deflection) and torsion 0.05 rad, their
    rates times Omega.
    """
    if state in _STATE_SCALE:
        return _STATE_SCALE[state]
    length = model.config.rotor.radius if ("flap" in state or "lag" in state) else 1.0
    rate = model.rotor_speed if state.endswith("_dot") else 1.0
    return 0.05 * length * rate


def _harmonic_sets(model, harmonics, fuselage_multiples):
    n_b = model.n_blades
    blade = tuple(range(harmonics + 1))
    vib = tuple(k * n_b for k in range(fuselage_multiples + 1))
    sets = {}
    refs = set()
    for coord in model.blades:
        refs.add(coord.position[0])
        if coord.velocity:
            refs.add(coord.velocity[0])
    follower = {i for coord in model.blades
                for grp in (coord.position, coord.velocity or ()) for i in grp[1:]}
    for i, name in enumerate(model.state_names):
        if i in refs:
            sets[name] = blade
        elif i not in follower:
            sets[name] = vib
    return sets


_HARMONIC_BALANCES: dict = {}  # (id(model), harmonic sets, n_samples) -> HarmonicBalance


def _harmonic_balance(model, sets, n_samples) -> HarmonicBalance:
    """The model's discretization, reused across airspeeds and calls.

    Its sample matrices and compiled residual (with its Jacobian graph) are the fixed
    cost of a trim that does not depend on the flight condition; a sweep or a repeated
    trim builds them once. The entry keeps its model alive, so the id stays unique.
    """
    key = (id(model), tuple((n, tuple(h)) for n, h in sets.items()), n_samples)
    hb = _HARMONIC_BALANCES.get(key)
    if hb is None or hb.model is not model:
        hb = HarmonicBalance(model, model.revolution_period, sets, n_samples)
        _HARMONIC_BALANCES[key] = hb
    return hb


def _guess_coefficients(hb, model, est, airspeed, sideslip):
    """Coefficient vector of the analytic estimate (rigid first flap mode: tip = beta R)."""
    c = np.zeros(hb.n_coefficients)
    radius = model.config.rotor.radius
    aoa = est.angle_of_attack
    mean = {"u": airspeed * math.cos(aoa) * math.cos(sideslip),
            "v": airspeed * math.sin(sideslip),
            "w": airspeed * math.sin(aoa) * math.cos(sideslip),
            "theta": est.pitch_attitude, "phi": est.roll_attitude,
            "nu0": est.induced_inflow, "nuc": est.inflow_cos, "nu_tr": est.tail_inflow}
    for name, value in mean.items():
        c[hb.coefficient_index(name, "0")] = value
    flap = [b for b in model.blades if b.name.startswith("flap")]
    if flap:
        first = min(flap, key=lambda b: b.name)
        name = model.state_names[first.position[0]]
        omega = model.rotor_speed
        c[hb.coefficient_index(name, "0")] = est.coning * radius
        c[hb.coefficient_index(name, "1c")] = est.flap_cos * radius
        c[hb.coefficient_index(name, "1s")] = est.flap_sin * radius
        if first.velocity:
            rate = model.state_names[first.velocity[0]]
            c[hb.coefficient_index(rate, "1c")] = omega * est.flap_sin * radius
            c[hb.coefficient_index(rate, "1s")] = -omega * est.flap_cos * radius
    return c


def build_problem(model, airspeed, flight_path_angle=0.0, sideslip=0.0, harmonics=None,
                  *, fuselage_multiples=2, n_samples=None, guess=None, opti=None,
                  ibc_inputs=None) -> TrimProblem:
    """Assemble the trim equations (see the module docstring for the unknowns).

    Parameters
    ----------
    guess : TrimResult or None
        Continuation start (a nearby solved point); the analytic estimate if None.
    opti : casadi.Opti or None
        If given, the unknowns are Opti variables and the equations are added as
        constraints (initial values set from the guess).
    ibc_inputs : array_like or None [rad]
        Values of the non-pilot inputs (IBC), default zero.
    """
    harmonics = 2 * model.n_blades + 1 if harmonics is None else harmonics
    _validate(model, airspeed, flight_path_angle, sideslip, harmonics)
    hb = _harmonic_balance(model, _harmonic_sets(model, harmonics, fuselage_multiples),
                           n_samples)
    nc = hb.n_coefficients
    fixed = {hb.coefficient_index(n, "0"): n for n in ("u", "v", "w", "psi_f")}
    free_index = np.array([k for k in range(nc) if k not in fixed])
    n_unknowns = free_index.size + len(PILOT_CONTROLS) + 1
    if opti is not None:
        z = opti.variable(n_unknowns)
    else:
        z = ca.MX.sym("trim_unknowns", n_unknowns)
    nf = free_index.size
    c_free, ctrl, alpha = z[:nf], z[nf:nf + 4], z[nf + 4]
    # Flight condition as parameters (V, gamma, beta) outside an Opti, so that one
    # IPOPT solver serves every airspeed of a model (see solve_square's cache_key).
    flight = ca.MX.sym("flight", 3) if opti is None else ca.DM(
        [airspeed, flight_path_angle, sideslip])
    speed, gamma, beta = flight[0], flight[1], flight[2]
    means = {"u": speed * ca.cos(alpha) * ca.cos(beta), "v": speed * ca.sin(beta),
             "w": speed * ca.sin(alpha) * ca.cos(beta), "psi_f": 0.0}
    parts = [None] * nc
    for j, k in enumerate(free_index):
        parts[k] = c_free[j]
    for k, name in fixed.items():
        parts[k] = means[name]
    coeffs = ca.vertcat(*[ca.MX(p) if not isinstance(p, ca.MX) else p for p in parts])
    u_parts = [ca.MX(0.0)] * model.n_inputs
    ibc = np.zeros(model.n_inputs) if ibc_inputs is None else np.asarray(ibc_inputs, float)
    for i in range(model.n_inputs):
        u_parts[i] = ca.MX(float(ibc[i]))
    control_index = tuple(model.input_index(n) for n in PILOT_CONTROLS)
    for j, i in enumerate(control_index):
        u_parts[i] = ctrl[j]
    inputs = ca.vertcat(*u_parts)
    # A standalone solve evaluates the physics by compiled code with a compiled exact
    # Jacobian (IPOPT runs with a quasi-Newton Hessian, see _solve); inside a user's Opti
    # the symbolic model keeps every derivative order available.
    galerkin = (hb.residual(coeffs, inputs) if opti is not None
                else hb.compiled_residual_function(coeffs, inputs))
    th = coeffs[hb.coefficient_index("theta", "0")]
    ph = coeffs[hb.coefficient_index("phi", "0")]
    # mean earth-axis vertical velocity (z down) over V, plus sin(gamma): zero in trim
    path = (-ca.cos(alpha) * ca.cos(beta) * ca.sin(th)
            + ca.sin(beta) * ca.sin(ph) * ca.cos(th)
            + ca.sin(alpha) * ca.cos(beta) * ca.cos(ph) * ca.cos(th)
            + ca.sin(gamma))
    equations = ca.vertcat(galerkin, path)
    # scales
    state_scale = np.ones(nc)
    for i, s in hb.slices.items():
        state_scale[s] = typical_magnitude(model, model.state_names[i])
    unknown_scale = np.concatenate([state_scale[free_index], np.full(4, 0.1), [0.1]])
    equation_scale = np.concatenate([state_scale * model.rotor_speed, [1.0]])
    # initial guess
    if guess is None:
        est = rigid_blade_trim(model.config, airspeed, flight_path_angle)
        c0 = _guess_coefficients(hb, model, est, airspeed, sideslip)
        ctrl0 = [est.collective, est.lateral_cyclic, est.longitudinal_cyclic,
                 est.tail_collective]
        alpha0 = est.angle_of_attack
    else:
        c0 = _coefficients_from_result(hb, guess)
        ctrl0 = [guess.controls[n] for n in PILOT_CONTROLS]
        alpha0 = guess.attitude["angle_of_attack"]
    z0 = np.concatenate([c0[free_index], ctrl0, [alpha0]])
    problem = TrimProblem(hb=hb, unknowns=z, equations=equations, coefficients=coeffs,
                          inputs=inputs, angle_of_attack=alpha, unknown_scale=unknown_scale,
                          equation_scale=equation_scale, guess=z0, free_index=free_index,
                          control_index=control_index, flight=flight, airspeed=float(airspeed),
                          flight_path_angle=float(flight_path_angle), sideslip=float(sideslip),
                          blade_harmonics=int(harmonics))
    if opti is not None:
        opti.subject_to(equations / ca.DM(equation_scale) == 0)
        opti.set_initial(z, z0)
    return problem


def _coefficients_from_result(hb, result: TrimResult) -> np.ndarray:
    """Coefficients of a previous trim mapped onto this problem's harmonic sets."""
    X = result.orbit(hb.sample_times)
    return hb.coefficients_from_samples(X)


def _groups(model):
    out = {}
    for coord in model.blades:
        for i in coord.position + tuple(coord.velocity or ()):
            out[i] = "blade"
    for n, g in zip(FUSELAGE_STATES, ["force"] * 3 + ["moment"] * 3 + ["kinematics"] * 3,
                    strict=True):
        out[model.state_index(n)] = g
    for n in MAIN_INFLOW:
        out[model.state_index(n)] = "main_inflow"
    out[model.state_index("nu_tr")] = "tail_inflow"
    return out


def residual_groups(problem: TrimProblem, equations: np.ndarray) -> dict[str, float]:
    """Max-norm of the unscaled equations per group (group units: m/s^2, rad/s^2, ...)."""
    hb, model = problem.hb, problem.hb.model
    groups = _groups(model)
    out: dict[str, float] = {}
    for i, s in hb.slices.items():
        g = groups.get(i, "other")
        out[g] = max(out.get(g, 0.0), float(np.max(np.abs(equations[s]))))
    out["flight_path"] = float(abs(equations[-1]))
    return out


def _result(problem, z, equations, scaled_max, converged, solver_info) -> TrimResult:
    hb, model = problem.hb, problem.hb.model
    flight_value = [problem.airspeed, problem.flight_path_angle, problem.sideslip]
    f_c = ca.Function("c_of_z", [problem.unknowns, problem.flight],
                      [problem.coefficients, problem.inputs, problem.angle_of_attack])
    c, u, alpha = (np.asarray(v).reshape(-1) for v in f_c(z, flight_value))
    t = hb.sample_times
    X = hb.states(c, t)
    # outputs by the compiled code (the symbolic g in CasADi's VM costs ~10x more)
    Y = np.asarray(model.output_function.map(hb.n_samples)(
        X, np.tile(u[:, None], (1, t.size)), t[None, :]))
    y_mean = dict(zip(model.output_names, Y.mean(axis=1), strict=True))
    cfg = model.config
    rho = cfg.environment.density
    omega_r = model.rotor_speed * cfg.rotor.radius
    thrust_ref = rho * math.pi * cfg.rotor.radius**2 * omega_r**2 * cfg.rotor.solidity
    ct_sigma = (y_mean["thrust"] / thrust_ref if "thrust" in y_mean
                else y_mean.get("ct", float("nan")) / cfg.rotor.solidity)
    mu = y_mean.get("mu", problem.airspeed / omega_r)
    p_main, p_tail = y_mean.get("power_main", float("nan")), y_mean.get("power_tail", 0.0)
    breakdown = _power_breakdown(model, X, u, t, float(p_main + p_tail), float(p_tail))
    mean = lambda n: float(c[hb.coefficient_index(n, "0")])
    blade = {}
    for coord in model.blades:
        for grp in (coord.position, coord.velocity or ()):
            if grp:
                name = model.state_names[grp[0]]
                blade[name] = c[hb.slices[grp[0]]].copy()
    followers = {str(i): [ref, b] for i, (ref, b) in hb._dependent_map().items()}
    layout = {"states": list(hb.slices), "harmonics": [list(hb.harmonics[model.state_names[i]])
                                                       for i in hb.slices],
              "followers": followers, "period": hb.period, "n_blades": model.n_blades,
              "blade_groups": [[list(b.position), list(b.velocity or ())] for b in model.blades]}
    return TrimResult(
        airspeed=problem.airspeed, flight_path_angle=problem.flight_path_angle,
        sideslip=problem.sideslip, harmonics=problem.blade_harmonics,
        converged=bool(converged),
        controls={n: float(u[i]) for n, i in zip(PILOT_CONTROLS, problem.control_index,
                                                  strict=True)},
        attitude={"pitch": mean("theta"), "roll": mean("phi"), "angle_of_attack": float(alpha[0])},
        inflow={n: mean(n) for n in MAIN_INFLOW + TAIL_INFLOW},
        blade_harmonics=blade, power_main=float(p_main), power_tail=float(p_tail),
        power=float(p_main + p_tail), advance_ratio=float(mu),
        thrust_coefficient_over_solidity=float(ct_sigma),
        residuals=residual_groups(problem, equations), max_residual=float(scaled_max),
        solver=solver_info, inputs=u, input_names=tuple(model.input_names),
        state_names=tuple(model.state_names), fixed_state_names=fixed_frame_state_names(model),
        coefficients=c, layout=layout, power_breakdown=breakdown,
        engine_power=engine_power(cfg, float(p_main + p_tail)))


def _power_breakdown(model, X, u, t, shaft_power: float, tail_power: float) -> dict:
    """Means over the trimmed revolution of the energy method's parts [W]."""
    out = dict.fromkeys(BREAKDOWN_KEYS, math.nan)
    fun = model.info.get("power_breakdown")
    if fun is not None:
        p = np.tile(model.parameter_vector[:, None], (1, t.size))
        values = np.asarray(fun.map(t.size)(X, np.tile(u[:, None], (1, t.size)), p,
                                            t[None, :])).reshape(fun.n_out(), t.size)
        out.update({fun.name_out(i): float(values[i].mean()) for i in range(fun.n_out())})
    out["tail_rotor"] = tail_power
    out["transmission_and_accessories"] = engine_power(model.config, shaft_power) - shaft_power
    return out


def trim(model, airspeed: float, flight_path_angle: float = 0.0, sideslip: float = 0.0,
         harmonics: int | None = None, *, guess: TrimResult | None = None,
         fuselage_multiples: int = 2, n_samples: int | None = None, opti=None,
         continuation: bool = True, continuation_halvings: int | None = None,
         max_iter: int = 300, print_level: int = 0):
    """Trim a rotating-frame helicopter model in steady straight flight.

    Parameters
    ----------
    model : SymbolicModel
        Rotating frame, with the shared helicopter state and input names.
    airspeed : float [m/s]
        In [0, 0.5 Omega R].
    flight_path_angle : float [rad]
        Climb positive, ``|gamma| <= 30`` deg.
    sideslip : float [rad]
        ``|beta| <= 30`` deg.
    harmonics : int or None
        Blade harmonics 0..H (>= N + 1); default 2N + 1.
    guess : TrimResult or None
        Start from a solved point (continuation); default: analytic rigid-blade trim.
    fuselage_multiples : int
        Fuselage and inflow carry harmonics 0, N, ..., fuselage_multiples N.
    opti : casadi.Opti or None
        Deprecated: use ``build_problem(model, airspeed, ..., opti=opti)``, which adds
        the trim equations to a user's Opti and returns the :class:`TrimProblem`. Still
        accepted (it returns what ``build_problem`` returns), with a DeprecationWarning.
    continuation : bool
        If a cold start fails, retry by continuation in airspeed from hover.
    continuation_halvings : int, optional
        How often a failed step of that continuation is halved from the last solved
        point before it gives up (default :data:`CONTINUATION_HALVINGS`; 0: never).

    Returns
    -------
    TrimResult

    Raises
    ------
    TrimError
        IPOPT did not reach the tolerance; carries residuals per group, status and
        the last iterate (of the step that failed, after a continuation, with the
        fastest point it solved as ``last_solved``).
    """
    halvings = (CONTINUATION_HALVINGS if continuation_halvings is None
                else checks.integer(continuation_halvings, "continuation_halvings", low=0))
    if opti is not None:
        warnings.warn("trim.trim(..., opti=o) is deprecated: it returns a TrimProblem, not a "
                      "TrimResult; call trim.solver.build_problem(model, airspeed, ..., "
                      "opti=o) to add the trim equations to an Opti", DeprecationWarning,
                      stacklevel=2)
        return build_problem(model, airspeed, flight_path_angle, sideslip, harmonics,
                             fuselage_multiples=fuselage_multiples, n_samples=n_samples,
                             guess=guess, opti=opti)
    problem = build_problem(model, airspeed, flight_path_angle, sideslip, harmonics,
                            fuselage_multiples=fuselage_multiples, n_samples=n_samples,
                            guess=guess)
    result, err = _solve(problem, max_iter, print_level)
    if result is not None:
        return result
    if continuation and guess is None and airspeed > 0:
        def solve_at(v, start):
            return trim(model, v, flight_path_angle, sideslip, harmonics, guess=start,
                        fuselage_multiples=fuselage_multiples, n_samples=n_samples,
                        continuation=False, max_iter=max_iter)

        outcome = _continue_from_hover(solve_at, airspeed, halvings)
        if isinstance(outcome, TrimResult):
            return outcome
        raise _continuation_error(outcome, err, airspeed)
    raise err


#: Airspeed step [m/s] of the continuation from hover, and how often a step that fails
#: is halved (from the last solved point) before the continuation gives up.
CONTINUATION_STEP = 10.0
CONTINUATION_HALVINGS = 3


@dataclass(frozen=True)
class _ContinuationStop:
    """Where a continuation from hover stopped: the failed step's error, the step count
    it started with, the fastest point solved (None: hover failed) and how often the
    step had been halved."""

    error: TrimError
    steps: int
    last_solved: TrimResult | None
    halvings: int


def _continue_from_hover(solve_at, airspeed: float,
                         halvings_allowed: int) -> TrimResult | _ContinuationStop:
    """Trim by continuation in airspeed from hover: ``solve_at(v, start)`` at 0 and then
    at steps of about :data:`CONTINUATION_STEP`, each from the previous solution; a step
    that fails is halved from the last solved point, up to ``halvings_allowed`` times
    (near the edge of the trimmable range the solution changes fastest). The TrimResult
    at ``airspeed``, or a :class:`_ContinuationStop`."""
    steps = max(2, math.ceil(airspeed / CONTINUATION_STEP))
    step = airspeed / steps
    previous, reached, v, halvings = None, 0.0, 0.0, 0
    failed_at, error = math.inf, None  # the slowest airspeed that failed, and why
    while True:
        try:
            previous = solve_at(float(v), previous)
        except TrimError as exc:
            if previous is None:
                return _ContinuationStop(exc, steps, None, halvings)
            failed_at, error = v, exc
        else:
            if v >= airspeed:
                return previous
            reached = v
        # the next airspeed: one step on, never again at or past one that failed (the
        # step is halved instead), and exactly on airspeed at the end (summed steps fall
        # short by round-off, which would cost one more solve a hair's breadth away)
        while reached + step >= failed_at:
            if halvings == halvings_allowed:
                return _ContinuationStop(error, steps, previous, halvings)
            halvings += 1
            step /= 2.0
        v = airspeed if reached + step >= airspeed * (1.0 - 1e-9) else reached + step


def _continuation_error(stop: _ContinuationStop, cold_error: TrimError,
                        airspeed: float) -> TrimError:
    """The error of a continuation that stopped: it names the airspeed asked for, how
    the cold start failed, how far the continuation got (the fastest point solved is
    attached as ``last_solved``) and the failed step's own message."""
    last = stop.last_solved
    reached = (f"solved up to {ms_to_kts(last.airspeed):.1f} kt" if last is not None
               else "failed at its first step")
    message = (f"trim at {ms_to_kts(airspeed):.1f} kt: the start from the analytic guess "
               f"failed (IPOPT status {cold_error.status}); the continuation from hover in "
               f"{stop.steps} steps of {ms_to_kts(airspeed) / stop.steps:.1f} kt (halved "
               f"{stop.halvings} times after failed steps) {reached}, then: {stop.error}")
    step_error = stop.error
    return TrimError(message, step_error.residuals, step_error.status,
                     step_error.last_iterate, step_error.max_residual, last)


def _solve(problem: TrimProblem, max_iter: int, print_level: int):
    start = time.perf_counter()
    hb = problem.hb
    lower = np.full(problem.guess.size, -np.inf)
    upper = np.full(problem.guess.size, np.inf)
    nf = problem.free_index.size
    lower[nf:nf + 5], upper[nf:nf + 5] = -0.8, 0.8  # controls and alpha: physical range
    lower[-1], upper[-1] = -math.pi / 2, math.pi / 2
    sol = solve_square(problem.unknowns, problem.equations, problem.guess,
                       unknown_scale=problem.unknown_scale,
                       equation_scale=problem.equation_scale, tol=SOLVER_TOL,
                       max_iter=max_iter, print_level=print_level, bounds=(lower, upper),
                       parameters=problem.flight, parameter_values=[
                           problem.airspeed, problem.flight_path_angle, problem.sideslip],
                       cache_key=(id(hb.model), hb.model.name, problem.blade_harmonics,
                                  tuple(hb.harmonics[hb.model.state_names[0]]),
                                  hb.n_samples),
                       hessian="limited-memory")
    info = {"status": sol.status, "iterations": sol.iterations,
            "seconds": time.perf_counter() - start, "n_unknowns": int(problem.guess.size),
            "n_samples": int(hb.n_samples),
            "physics_samples": int(hb.physics_sample_times.size)}
    result = _result(problem, sol.solution, sol.residual, sol.max_scaled_residual,
                     sol.success, info)
    if sol.success:
        return result, None
    drag = problem.hb.model.config.fuselage.drag_scale
    msg = (f"trim at {ms_to_kts(problem.airspeed):.1f} kt ({problem.airspeed:.2f} m/s) did "
           f"not converge: IPOPT status {sol.status}, "
           f"max scaled residual {sol.max_scaled_residual:.3g} (tolerance {SOLVER_TOL:g}); "
           f"residuals per group: "
           + ", ".join(f"{k} {v:.3g}" for k, v in result.residuals.items())
           + f". At high speed the fuselage drag may make the condition infeasible "
             f"(drag_scale = {drag:g}): try a smaller drag_scale (the paper reduces it at "
             f"170 kt), more harmonics, or continuation from a nearby solved airspeed.")
    last = {"controls": result.controls, "coefficients": result.coefficients,
            "inputs": result.inputs, "angle_of_attack": result.attitude["angle_of_attack"]}
    return None, TrimError(msg, result.residuals, sol.status, last, sol.max_scaled_residual)


def with_drag_scale(model, drag_scale: float | None):
    """The model rebuilt with ``fuselage.drag_scale`` replaced (same model if unchanged).

    Parameters
    ----------
    drag_scale : float or None [-]
        Multiplies every fuselage aerodynamic force and moment; in [0, 10].

    Notes
    -----
    A model whose runtime parameters include ``fuselage.drag_scale`` (the helicopter)
    is the same model at another value (``model.with_parameters``: no rebuild, no
    compile). Otherwise it is rebuilt by ``model.info["builder"](config)`` when the
    model provides it, else by ``symrotor.default_helicopter(config)``.
    """
    if drag_scale is None or drag_scale == model.config.fuselage.drag_scale:
        return model
    if not (isinstance(drag_scale, (int, float)) and 0.0 <= drag_scale <= 10.0):
        raise ValidationError(f"drag_scale must be in [0, 10], got {drag_scale!r}")
    if "fuselage.drag_scale" in model.parameter_names:
        return model.with_parameters(fuselage={"drag_scale": float(drag_scale)})
    config = model.config.replace(fuselage={"drag_scale": float(drag_scale)})
    builder = model.info.get("builder")
    if builder is None:
        from symrotor.physics.helicopter import default_helicopter as builder
    return builder(config)
