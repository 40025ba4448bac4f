"""The coupled rotor-fuselage helicopter model (the paper's model), rotating frame.

``default_helicopter()`` assembles, with the AD assembler of :mod:`symrotor.lagrange`:

* the rigid fuselage part (9 states u, v, w, p, q, r, phi, theta, psi_f; nonlinear
  Euler equations through the body quasi-velocities; gravity; fuselage, tailplane,
  fin and tail-rotor loads from :mod:`symrotor.airframe`), :mod:`symrotor.fuselage`;
* N elastic blades (fundamental flap, lag, torsion modes of :mod:`symrotor.structure`)
  whose kinetic energy is written with the hub moving with the fuselage, so one mass
  matrix couples blade and fuselage accelerations exactly (:mod:`symrotor.rotor`);
* blade-element aerodynamics with Pitt-Peters three-state inflow ("nu0","nus","nuc")
  and the tail rotor's uniform inflow ("nu_tr").

Per evaluation the model solves ``M(x, t) wdot = rhs(x, u, t)`` for the body and blade
accelerations (an MX linear-solve node: exact Jacobians by AD, small compiled code; the
mass matrix is symmetric positive definite, so ``simulate``'s flat rates solve it by a
symbolic Cholesky factorization instead, ``spd_linear_solves``);
the blade terms are SX Functions (inertia/elasticity/gravity per blade, one per
aerodynamic station) with their full sparse Jacobians attached, wrapped in one MX
Function per blade, so their code is generated once.

Size (default model): per-blade SX Functions of a few thousand instructions (terms,
station, loads), their Jacobians a few tens of thousands; f and g are MX graphs of a
few hundred nodes. Compiled once and cached on disk; ``benchmarks/model.py`` measures
the evaluation cost.

Modelling choices and limitations: see :mod:`symrotor.rotor`,
:mod:`symrotor.kinematics` and :mod:`symrotor.fuselage` (structural stiffness at zero
pitch, no rotary inertia of bending, section CG on the elastic axis, quasi-static
inputs, Pitt-Peters skew along the shaft x axis, no rotor downwash on the airframe).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from symrotor.core.lagrange import cross, solve_accelerations
from symrotor.core.model import SymbolicModel

from .airframe.body import fuselage_functions, fuselage_mass_properties
from .names import FUSELAGE_ROLES, FUSELAGE_STATES, HELICOPTER_INPUTS, TAIL_INFLOW_STATES
from .rotor import (
    INFLOW_STATES,
    ROOT_LOADS,
    RotorAssembly,
    _resolve_modes,
    assemble_blades,
    blade_azimuths,
    blade_coordinates,
    blade_functions,
    blade_hub_loads,
    blade_inertia,
    blade_roles,
    blade_state_names,
    inflow_quantities,
    inflow_rates,
    inflow_roles,
    station_calls,
)
from .runtime import helicopter_parameters, nested_changes, parameter_symbol, symbolic_config

__all__ = ["AttitudeHold", "FUSELAGE_STATES", "HELICOPTER_INPUTS", "default_helicopter"]



@dataclass(frozen=True)
class AttitudeHold:
    """Proportional-derivative attitude-hold stability augmentation (off by default).

    Added to the inputs' values (the pilot's trim controls)::

        theta1c  += k_phi phi + k_p p            (lateral cyclic: roll)
        theta1s  -= k_theta theta + k_q q        (longitudinal cyclic: pitch)
        theta_tr += k_psi psi_f + k_r r          (tail-rotor collective: yaw)

    Signs: with the rotor turning counterclockwise seen from above, psi = 0 aft and
    theta = ... + theta1c cos psi + theta1s sin psi (Johnson's signs), theta1c > 0
    tilts the disk to port (rolls left), theta1s > 0 tilts it back (pitches nose up:
    forward flight trims with theta1s < 0), and theta_tr > 0 pushes the tail to
    starboard (yaws nose left), so positive gains oppose the disturbance (checked on
    the isolated rotor's hub moments). psi_f is ignorable (heading does
    not enter the dynamics), so ``k_psi = 0`` leaves a zero exponent and is fine.

    Attributes
    ----------
    k_phi, k_theta, k_psi : float [rad/rad]
    k_p, k_q, k_r : float [rad/(rad/s)] = [s]
    """

    k_phi: float = 0.0
    k_theta: float = 0.0
    k_psi: float = 0.0
    k_p: float = 0.0
    k_q: float = 0.0
    k_r: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value):
                raise ValueError(f"AttitudeHold.{f.name} must be a finite number, got "
                                 f"{value!r}")

    def increments(self, x, state_names):
        """(d theta1c, d theta1s, d theta_tr) [rad] from the state vector (MX/SX)."""
        s = {name: x[state_names.index(name)] for name in FUSELAGE_STATES}
        return (self.k_phi * s["phi"] + self.k_p * s["p"],
                -(self.k_theta * s["theta"] + self.k_q * s["q"]),
                self.k_psi * s["psi_f"] + self.k_r * s["r"])


#: How ``simulate``'s flat rates solve the mass matrix (``default_helicopter(mass_solver=)``).
MASS_SOLVERS = ("cholesky", "qr")

OUTPUT_UNITS = {
    "a_x_g": "g", "a_y_g": "g", "a_z_g": "g",
    "p_dot": "rad/s^2", "q_dot": "rad/s^2", "r_dot": "rad/s^2",
    "hub_fx": "N", "hub_fy": "N", "hub_fz": "N",
    "hub_mx": "N m", "hub_my": "N m", "hub_mz": "N m",
    "thrust": "N", "rotor_torque": "N m", "power_main": "W", "power_tail": "W",
    "thrust_tail": "N", "ct": "-", "mu": "-",
}


def default_helicopter(config=None, frame: str = "rotating", *, aerodynamics: bool = True,
                       rotor_running: bool = True,
                       stability_augmentation: AttitudeHold | None = None,
                       damping: bool = True, modes=None, airfoil=None,
                       mass_solver: str = "cholesky") -> SymbolicModel:
    """The coupled BO-105-like helicopter (nine fuselage states, elastic blades, inflow).

    Parameters
    ----------
    config : HelicopterConfig, optional
        Default ``load_config()``; blade stiffnesses 0 are calibrated
        (``symrotor.structure.calibrate_stiffness``), ``model.config`` holds the result.
    frame : {"rotating", "fixed"}
        "fixed" returns ``model.with_frame("fixed")`` (multiblade coordinates).
    aerodynamics : bool
        Blade, fuselage, empennage and tail-rotor aerodynamics (False: in vacuum, the
        inflow states are then frozen).
    rotor_running : bool
        False stops the rotor (Omega = 0 in the blade kinematics, no blade aerodynamics
        or inflow dynamics; the blades are then elastic appendages).
    stability_augmentation : AttitudeHold, optional
        Attitude-hold feedback on the cyclics and tail collective (default none).
    damping : bool
        Structural blade damping.
    modes : BladeModes, optional
        Default ``symrotor.structure.blade_modes(config)``.
    airfoil : optional
        Blade airfoil table (default ``load_airfoil(config.rotor.airfoil)``).
    mass_solver : {"cholesky", "qr"}
        How ``simulate``'s flat rates solve the accelerations from the symmetric
        positive-definite mass matrix: a symbolic Cholesky factorization (default,
        ``SymbolicModel.spd_linear_solves``) or the QR node of the model's graph (the
        former solver, for comparison; same results to round-off). The model's
        graph, and so its Jacobians and trim, always keeps the QR node.

    Returns
    -------
    SymbolicModel
        See the shared model conventions for state, input and output names;
        ``info`` holds "output_units", "fuselage_mass_properties",
        "modes", "graph_size" (SX instruction counts of the per-blade and fuselage
        Functions).
    """
    from .params import load_config

    if frame not in ("rotating", "fixed"):
        raise ValueError(f"frame must be 'rotating' or 'fixed', got {frame!r}")
    if mass_solver not in MASS_SOLVERS:
        raise ValueError(f"mass_solver must be one of {MASS_SOLVERS}, got {mass_solver!r}")
    if stability_augmentation is not None and not isinstance(stability_augmentation,
                                                             AttitudeHold):
        raise ValueError("stability_augmentation must be an AttitudeHold or None, got "
                         f"{type(stability_augmentation).__name__}")
    config = load_config() if config is None else config
    config, modes = _resolve_modes(config, modes)
    rotor = config.rotor
    omega = float(rotor.rotor_speed) if rotor_running else 0.0
    blade_aero = aerodynamics and rotor_running
    fun = blade_functions(config, modes, aerodynamics=blade_aero, damping=damping,
                          airfoil=airfoil, input_names=HELICOPTER_INPUTS, rotor_speed=omega,
                          parametric=True)
    inertia = blade_inertia(config, modes)
    props = fuselage_mass_properties(config, inertia)
    fus = fuselage_functions(config, None, aerodynamics=aerodynamics, blade_inertia=inertia)
    p = parameter_symbol(ca.MX)
    pc = symbolic_config(config, p)   # the configuration with p for its runtime values

    n_b, n_m = rotor.n_blades, fun.n_modes
    asm = RotorAssembly(n_blades=n_b, n_modes=n_m, n_body=6)
    q_names, qd_names = blade_state_names(modes.names, n_b)
    state_names = FUSELAGE_STATES + q_names + qd_names + INFLOW_STATES + TAIL_INFLOW_STATES
    n_q = n_b * n_m
    i_q = len(FUSELAGE_STATES)
    i_nu = i_q + 2 * n_q

    x = ca.MX.sym("x", len(state_names))
    u_in = ca.MX.sym("u", len(HELICOPTER_INPUTS))
    t = ca.MX.sym("t")
    u = u_in
    if stability_augmentation is not None:
        d1c, d1s, dtr = stability_augmentation.increments(x, state_names)
        u = ca.vertcat(u_in[0], u_in[1] + d1c, u_in[2] + d1s, u_in[3] + dtr, u_in[4:])
    v, om, euler = x[0:3], x[3:6], x[6:9]
    qs = ca.reshape(x[i_q:i_q + n_q], n_b, n_m).T
    qds = ca.reshape(x[i_q + n_q:i_nu], n_b, n_m).T
    nu = x[i_nu:i_nu + 3]
    nu_tr = x[i_nu + 3]
    theta_tr = u[HELICOPTER_INPUTS.index("theta_tr")]

    mass_f, rhs_f, grav, euler_dot, nu_tr_dot, tail = fus(v, om, euler, theta_tr, nu_tr, p)
    psis = blade_azimuths(t, omega, n_b)
    mass, rhs, aero, apparent = assemble_blades(fun, asm, v, om, qs, qds, psis, u, nu, grav,
                                                p)
    body = ca.DM(ca.sparsify(ca.DM(np.eye(asm.n_speeds)[:, :6])))
    mass = mass + ca.mtimes([body, mass_f, body.T])
    rhs = rhs + ca.mtimes(body, rhs_f)
    wdot = solve_accelerations(mass, rhs)

    hub = ca.vertcat(pc.fuselage.hub_x, 0.0, pc.fuselage.hub_z)
    v_hub = v + cross(om, hub)
    ct, c_roll, c_pitch, mu, lambda_f, thrust, torque = inflow_quantities(
        pc, ca.sum2(aero), v_hub)
    if blade_aero:
        nu_dot = inflow_rates("pitt-peters", config, nu, ct, c_roll, c_pitch, mu, lambda_f)
    else:
        nu_dot = ca.MX.zeros(3)
    if not aerodynamics:
        nu_tr_dot = ca.MX(0)
    xdot = ca.vertcat(wdot[0:6], euler_dot, qds_flat(x, i_q, n_q), wdot[6:], nu_dot,
                      nu_tr_dot)

    force, moment, root = blade_hub_loads(fun, asm, v, om, qs, qds, psis, u, grav, wdot, aero,
                                          apparent, p)
    g0 = pc.environment.gravity
    accel = (wdot[0:3] + cross(om, v)) / g0
    outputs = {
        "a_x_g": accel[0], "a_y_g": accel[1], "a_z_g": accel[2],
        "p_dot": wdot[3], "q_dot": wdot[4], "r_dot": wdot[5],
        "hub_fx": force[0], "hub_fy": force[1], "hub_fz": force[2],
        "hub_mx": moment[0], "hub_my": moment[1], "hub_mz": moment[2],
        "thrust": thrust, "rotor_torque": torque, "power_main": torque * omega,
        "power_tail": tail[1], "thrust_tail": tail[0], "ct": ct, "mu": mu,
    }
    units = dict(OUTPUT_UNITS)
    for b in range(n_b):
        for i, name in enumerate(ROOT_LOADS):
            outputs[f"{name}_b{b}"] = root[i, b]
            units[f"{name}_b{b}"] = "N m"
    breakdown = power_breakdown_function(
        fun, x, u_in, p, t, (v, om, qs, qds, psis, u, nu), pc.fuselage.mass * grav, tail[3])
    flow = section_flow_function(fun, x, u_in, p, t, (v, om, qs, qds, psis, u, nu))
    f_p = ca.Function("helicopter_f", [x, u_in, p, t], [xdot], ["x", "u", "p", "t"], ["xdot"])
    g_p = ca.Function("helicopter_g", [x, u_in, p, t], [ca.vertcat(*outputs.values())],
                      ["x", "u", "p", "t"], ["y"])

    def configure(current, changes):
        """The configuration's checks (its messages) and the fuselage part's."""
        new = current.replace(**nested_changes(changes))
        return new, {"fuselage_mass_properties": fuselage_mass_properties(new, inertia)}

    model = SymbolicModel(
        f=None, g=None, f_p=f_p, g_p=g_p,
        parameters=helicopter_parameters(config, configure),
        state_names=state_names, input_names=HELICOPTER_INPUTS,
        output_names=tuple(outputs), frame="rotating", rotor_speed=omega, n_blades=n_b,
        blades=blade_coordinates(modes.names, n_b, i_q), config=config,
        state_roles=(FUSELAGE_ROLES + blade_roles(modes, n_b)
                     + inflow_roles(INFLOW_STATES + TAIL_INFLOW_STATES)),
        info={"output_units": units,
              "fuselage_mass_properties": props, "modes": modes,
              "blade_functions": fun, "fuselage_function": fus,
              "stability_augmentation": stability_augmentation,
              "graph_size": {**fun.graph_size(), "fuselage": fus.n_instructions()},
              "aerodynamics": aerodynamics, "rotor_running": rotor_running,
              "power_breakdown": breakdown, "section_flow": flow},
        name="helicopter", spd_linear_solves=mass_solver == "cholesky")
    return model.with_frame("fixed") if frame == "fixed" else model


def power_breakdown_function(fun, x, u_in, p, t, blade_args, weight, airframe_power):
    """``power_breakdown(x, u, p, t) -> (induced, profile, parasite, climb)`` [W].

    The energy method of docs/performance.md, independent of the torque: the blade
    stations' loads times the induced velocity (induced) and times the velocity
    relative to the air (profile), summed over stations and blades; the power the
    airframe loads absorb, -(F . v + M . omega) (parasite: fuselage, drag items, tail
    surfaces, tail-rotor force); and the weight's, -W . v (climb). Averaged over a
    trimmed revolution they add up to the main-rotor shaft power. Zero where the
    model has no blade aerodynamics. ``p`` are the runtime parameters
    (:mod:`symrotor.physics.runtime`).
    """
    induced, profile = ca.MX(0), ca.MX(0)
    if fun.power is not None:
        for p_ind, p_pro in station_calls(fun, fun.power, blade_args, p).values():
            induced, profile = induced + p_ind, profile + p_pro
    climb = -ca.dot(weight, blade_args[0])
    return ca.Function("power_breakdown", [x, u_in, p, t],
                       [induced, profile, airframe_power, climb], ["x", "u", "p", "t"],
                       ["induced", "profile", "parasite", "climb"])


def section_flow_function(fun, x, u_in, p, t, blade_args):
    """``section_flow(x, u, p, t) -> (alpha, mach)``, each (stations x blades).

    The circulatory angle of attack [rad] and Mach number [-] at every aerodynamic
    station (rows, root to tip) of every blade (columns): what a stall margin compares
    with the airfoil table's stall angle at that Mach number. None without blade
    aerodynamics.
    """
    if fun.flow is None:
        return None
    n_s, n_b = fun.stations.size2(), blade_args[2].size2()
    alpha, mach = ca.MX(n_s, n_b), ca.MX(n_s, n_b)
    for (j, b), (a, m) in station_calls(fun, fun.flow, blade_args, p).items():
        alpha[j, b], mach[j, b] = a, m
    return ca.Function("section_flow", [x, u_in, p, t], [alpha, mach], ["x", "u", "p", "t"],
                       ["alpha", "mach"])


def qds_flat(x, i_q: int, n_q: int):
    """The blade rates block of the state (the blade coordinates' derivatives)."""
    return x[i_q + n_q:i_q + 2 * n_q]
