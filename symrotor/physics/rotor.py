"""The elastic rotor: per-blade equations by AD, and the isolated (hub-fixed) rotor model.

Each blade is one :class:`symrotor.lagrange.Lagrangian` with its modal coordinates
q_b and the body quasi-velocities (v, omega) of the hub-carrying body, written as a
CasADi SX Function of one blade at its own azimuth (:func:`blade_functions`). The
rotor models call these Functions from an MX graph (``map`` over the blades), which
keeps the compiled code small: the SX graph of one blade is built and compiled once.

Contributions of one blade (see :mod:`symrotor.kinematics` for the geometry):

* kinetic energy: two point masses per inertia station at chord offsets
  ``cg_offset +- k`` (k the polar radius of gyration) along the pitched chord,
  stations at Gauss points of every FE element (``inertia_points_per_element``), so
  the in-vacuum linearisation reproduces the FE mass, centrifugal (foreshortening)
  and propeller-moment terms;
* elastic energy 1/2 q' K_struct q (``BladeModes.structural_stiffness``);
* structural damping -2 zeta omega M_kk qdot_k per mode (rotating frequencies);
* gravity on every mass point (body-axis gravity vector as an input);
* blade-element aerodynamics at Gauss points over [root_cutout R, R] by
  ``symrotor.aerodynamics.blade_element_loads``, section velocity relative to the air
  (hub motion, blade motion, induced inflow Omega R lambda_i along -z_shaft) resolved
  in the deformed section frame; forces by virtual power at the elastic axis, the
  pitching moment by the virtual power of the section's rotation about its span axis.

Inputs are treated as quasi-static (their time derivatives are not states): the pitch
rate of a blade is the azimuthal derivative of its cyclic and IBC pitch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from symrotor.core.lagrange import (
    Lagrangian,
    cross,
    function_with_jacobian,
    solve_accelerations,
    with_full_jacobian,
)
from symrotor.core.model import BladeCoordinates, SymbolicModel
from symrotor.core.roles import StateRole

from .kinematics import (
    blade_axes,
    collective_pitch,
    section_point,
    shaft_axes,
)
from .names import MAIN_INFLOW_STATES, MAIN_ROTOR_INPUTS

__all__ = ["BladeFunctions", "MAIN_ROTOR_INPUTS", "blade_functions", "isolated_rotor",
           "RotorAssembly"]

INFLOW_STATES = MAIN_INFLOW_STATES
# mu = sqrt(mu_x^2 + mu_y^2 + eps^2) - eps: smooth in hover and exactly 0 there (so the
# Pitt-Peters wake skew vanishes and hover stays axisymmetric); bias below 1e-6 elsewhere.
MU_EPSILON = 1e-6


@dataclass(frozen=True)
class BladeFunctions:
    """SX Functions of one blade (all vectors in body axes of the hub-carrying body).

    Every Function carries its full SX Jacobian (``lagrange.function_with_jacobian``)
    and is called once per blade (per station) from the MX model graph.

    ``terms(v, om, q, qd, psi, u, g) -> (mass, rhs)``
        mass (6+n, 6+n) and rhs (6+n) contributions of inertia, elasticity, damping
        and gravity to ``M wdot = rhs`` over the local speeds ``[v, om, qd]``.
    ``station(v, om, q, qd, psi, u, nu, s) -> (gen, force, moment, am_mass, am_loads)``
        one aerodynamic Gauss station (parameters ``s``, a column of ``stations``):
        its generalized forces (6+n), its velocity-dependent aerodynamic force (3) and
        moment about the hub centre (3), body axes, the apparent-mass matrix (6+n,
        6+n) and the apparent-mass force and moment about the hub per unit local speed
        rate (6 x (6+n)), all multiplied by the quadrature weight
        (``symrotor.aerodynamics.add_section_aerodynamics``).
    ``stations`` : DM (n_s x n_span)
        Station parameters [r, weight, w, v, phi, dw, dv, vec G] per column.
    ``loads(v, om, q, qd, psi, u, g, wdot, f_aero, m_aero) -> (force, moment, root)``
        force/moment (3) the blade applies to the hub (moment about the hub centre)
        given the local speed rates and the blade's aerodynamic force and moment, and
        its root moments (flap, lag, torsion) [N m].
    ``energy(v, om, q, qd, psi, u) -> (T, V, jacobi)``
        kinetic and elastic energy [J] and T2 - T0 + V with T2, T0 the parts of T
        quadratic / independent of qd (the Jacobi integral at fixed v, om, Omega).
    ``parametric``
        True when every Function takes the runtime parameters p as a last input
        (``blade_functions(..., parametric=True)``).
    ``power(v, om, q, qd, psi, u, nu, s[, p]) -> (induced, profile)``
        the power [W] one aerodynamic station's loads take from the blade, split into
        induced and profile power (the energy method of docs/performance.md); for the
        power breakdown of a trim, not part of the equations of motion.
    ``flow(v, om, q, qd, psi, u, nu, s[, p]) -> (alpha, mach)``
        the station's circulatory angle of attack [rad] and Mach number [-]; for the
        stall margin of a trim, not part of the equations of motion.
    """

    terms: ca.Function
    station: ca.Function | None
    stations: ca.DM
    loads: ca.Function
    energy: ca.Function
    n_modes: int
    mode_names: tuple
    parametric: bool = False
    power: ca.Function | None = None
    flow: ca.Function | None = None

    def graph_size(self) -> dict:
        """SX instruction counts of the Functions and of their Jacobians."""
        out = {}
        for label in ("terms", "station", "loads"):
            fun = getattr(self, label)
            if fun is None:
                continue
            out[label] = fun.n_instructions()
            out[f"{label}_jacobian"] = fun.jacobian().n_instructions()
        return out


def _element_gauss(modes, per_element: int):
    """Gauss points and weights in every FE element."""
    nodes = np.asarray(modes.node_radii, dtype=float)
    x, w = np.polynomial.legendre.leggauss(per_element)
    r = (0.5 * (nodes[:-1, None] + nodes[1:, None])
         + 0.5 * np.diff(nodes)[:, None] * x[None, :]).ravel()
    weight = (0.5 * np.diff(nodes)[:, None] * w[None, :]).ravel()
    return r, weight


class _BladeInertia:
    """Kinetic energy of one blade from precomputed modal integrals (exact, small graph).

    A section at station r has its elastic-axis point at p = (r + u, v, w) in blade axes
    (e_r, e_t, e_n) from the hub, u = -1/2 q'G(r)q, v = V(r)'q, w = W(r)'q. Each
    component is a_c(q)' phi(r) on the basis phi = [1, r, W, V, vec G], so every
    integral int m p_c p_d, int m p_c pdot_d, ... is a bilinear form in the Gram
    matrix int m phi phi' (computed once, by Gauss quadrature exact for the FE
    polynomials). The section's mass is split into two points on the pitched chord at
    e +- sqrt(k^2 - e^2) ahead of the elastic axis (e = ``blade.cg_offset``, k the polar
    gyration radius about the elastic axis), so their centre of mass is at e and their
    polar moment m k^2. They add the section's rotational energy
    1/2 m k^2 (|w_s|^2 - (w_s . b2)^2), with w_s = w + thetadot e_r and b2 the chord
    direction (the torsional inertia and the propeller moment), and, for e != 0, the
    cross term m e v_EA . (w_s x b2) that couples the elastic-axis motion to the pitch
    (the inertial flap-torsion and lag-torsion coupling of an offset section centre of
    gravity). The pitch-dependent integrals (int m k^2 cos 2theta, int m k^2 sin 2theta
    and the cross term) are the only ones done per station.
    """

    def __init__(self, config, modes):
        rotor, blade = config.rotor, config.blade
        self.cg_offset = float(blade.cg_offset)
        n = len(modes.names)
        self.n = n
        m = blade.mass_per_length
        r, wt = _element_gauss(modes, 6)   # exact up to degree 11 (G G is degree 10)
        s = modes.evaluate(r)
        basis = np.vstack([np.ones_like(r), r, s.w, s.v,
                           s.foreshortening.reshape(len(r), n * n).T])
        self.gram = (basis * (m * wt)) @ basis.T
        self.first = basis @ (m * wt)
        self.mass = float(m * wt.sum())
        i_p = m * blade.polar_gyration_radius**2
        self.polar = i_p
        self.length = float(wt.sum())
        self.phi_1 = s.phi @ (i_p * wt)
        self.phi_2 = (s.phi * (i_p * wt)) @ s.phi.T
        # cos/sin 2 theta integrals: 2 points per element are exact for their
        # q-Hessian at constant pitch (degree 2), the FE frequency check needs no more.
        r2, w2 = _element_gauss(modes, 2)
        self.pitch_r, self.pitch_w = r2, i_p * w2
        s2 = modes.evaluate(r2)
        self.pitch_phi = s2.phi
        self.twist_per_radius = rotor.twist / rotor.radius
        # CG-offset cross term (e != 0 only): 2 points per element integrate its
        # q-Hessian at constant pitch exactly for the cubic-times-linear shapes' products
        # of degree <= 4 (the in-vacuum frequency check of a uniform blade needs no more).
        self.offset_w = m * self.cg_offset * w2
        self.offset_shapes = (r2, s2.w, s2.v, s2.foreshortening)

    def __call__(self, a_hub, w_b, q, qd, theta, theta_dot):
        """(T, dT/dA, dT/dw, int m p) in blade axes; A hub velocity, w frame rate."""
        n = self.n
        a_s, w_s = ca.SX.sym("A", 3), ca.SX.sym("w", 3)
        qs, qds = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        th, thd = ca.SX.sym("th"), ca.SX.sym("thd")
        zero_n = ca.SX.zeros(n)
        coeff = [ca.vertcat(0, 1, zero_n, zero_n, -0.5 * ca.vec(ca.mtimes(qs, qs.T))),
                 ca.vertcat(0, 0, zero_n, qs, ca.SX.zeros(n * n)),
                 ca.vertcat(0, 0, qs, zero_n, ca.SX.zeros(n * n))]
        rate = [ca.jtimes(c, qs, qds) for c in coeff]
        gram, first = ca.DM(self.gram), ca.DM(self.first)
        s1 = ca.vertcat(*[ca.dot(c, first) for c in coeff])
        s2 = ca.SX(3, 3)
        p = ca.SX(3, 3)
        kin_rel = 0
        for i in range(3):
            gc = ca.mtimes(gram, coeff[i])
            gr = ca.mtimes(gram, rate[i])
            kin_rel += ca.dot(rate[i], gr)
            for j in range(3):
                s2[i, j] = ca.dot(coeff[j], gc)
                p[i, j] = ca.dot(coeff[i], ca.mtimes(gram, rate[j]))
        s3 = ca.vertcat(*[ca.dot(c, first) for c in rate])
        s4 = ca.vertcat(p[1, 2] - p[2, 1], p[2, 0] - p[0, 2], p[0, 1] - p[1, 0])
        inertia = ca.trace(s2) * ca.SX.eye(3) - s2
        t_ea = (0.5 * self.mass * ca.dot(a_s, a_s) + ca.dot(a_s, cross(w_s, s1))
                + ca.dot(a_s, s3) + 0.5 * ca.dot(w_s, ca.mtimes(inertia, w_s))
                + ca.dot(w_s, s4) + 0.5 * kin_rel)
        # section rotation (two chord points)
        il = self.polar * self.length
        theta1 = thd * il + ca.dot(ca.DM(self.phi_1), qds)
        theta2 = thd**2 * il + 2 * thd * ca.dot(ca.DM(self.phi_1), qds) \
            + ca.dot(qds, ca.mtimes(ca.DM(self.phi_2), qds))
        pitch = th + self.twist_per_radius * ca.DM(self.pitch_r) \
            + ca.mtimes(ca.DM(self.pitch_phi).T, qs)
        c2 = ca.dot(ca.DM(self.pitch_w), ca.cos(2 * pitch))
        s2p = ca.dot(ca.DM(self.pitch_w), ca.sin(2 * pitch))
        wr, wt_, wn = w_s[0], w_s[1], w_s[2]
        t_rot = 0.5 * (il * ca.dot(w_s, w_s) + 2 * wr * theta1 + theta2
                       - (0.5 * (wt_**2 + wn**2) * il + 0.5 * (wt_**2 - wn**2) * c2
                          + wt_ * wn * s2p))
        total = t_ea + t_rot
        if self.cg_offset != 0.0:
            t_cross, chord_moment = self._offset_terms(a_s, w_s, qs, qds, pitch, thd)
            total = total + t_cross
            s1 = s1 + chord_moment
        fun = ca.Function("blade_kinetic", [a_s, w_s, qs, qds, th, thd],
                          [total, ca.gradient(total, a_s), ca.gradient(total, w_s), s1])
        return fun(a_hub, w_b, q, qd, theta, theta_dot)

    def _offset_terms(self, a_s, w_s, qs, qds, pitch, thd):
        """sum_j m e w_j v_EA,j . (w_s,j x b2_j) and sum_j m e w_j b2_j (blade axes).

        v_EA = A + w x p + pdot at the pitch stations (p = (r + u, v, w)), w_s the
        frame rate plus the section's pitch rate about e_r, b2 = (0, cos, sin) of the
        section pitch.
        """
        r, shape_w, shape_v, fore = self.offset_shapes
        t_cross, moment = 0, ca.SX.zeros(3)
        for j in range(len(r)):
            g = ca.DM(fore[j])
            u = -0.5 * ca.dot(qs, ca.mtimes(g, qs))
            p = ca.vertcat(r[j] + u, ca.dot(ca.DM(shape_v[:, j]), qs),
                           ca.dot(ca.DM(shape_w[:, j]), qs))
            p_dot = ca.vertcat(-ca.dot(qs, ca.mtimes(g, qds)), ca.dot(ca.DM(shape_v[:, j]), qds),
                               ca.dot(ca.DM(shape_w[:, j]), qds))
            v_ea = a_s + cross(w_s, p) + p_dot
            b2 = ca.vertcat(0, ca.cos(pitch[j]), ca.sin(pitch[j]))
            rate = w_s + ca.vertcat(thd + ca.dot(ca.DM(self.pitch_phi[:, j]), qds), 0, 0)
            t_cross = t_cross + self.offset_w[j] * ca.dot(v_ea, cross(rate, b2))
            moment = moment + self.offset_w[j] * b2
        return t_cross, moment


def blade_inertia(config, modes) -> _BladeInertia:
    """Modal inertia integrals of one blade; call it for (T, dT/dA, dT/dw, int m p)."""
    return _BladeInertia(config, modes)


def _shapes_at(modes, r):
    s = modes.evaluate(np.atleast_1d(r))
    return [{"w": s.w[:, i], "v": s.v[:, i], "phi": s.phi[:, i], "dw": s.dw[:, i],
             "dv": s.dv[:, i], "foreshortening": s.foreshortening[i]} for i in range(len(s.r))]


def _airfoil_for(config, airfoil):
    if airfoil is not None:
        return airfoil
    from .airfoil import load_airfoil

    return load_airfoil(config.rotor.airfoil)


def blade_functions(config, modes, *, aerodynamics: bool = True, damping: bool = True,
                    airfoil=None, input_names: tuple = MAIN_ROTOR_INPUTS,
                    rotor_speed: float | None = None, parametric: bool = False
                    ) -> BladeFunctions:
    """Build the SX Functions of one blade.

    Parameters
    ----------
    config : HelicopterConfig
        Calibrated configuration (geometry, blade mass, environment).
    modes : BladeModes
        Rotating modes (``symrotor.structure.blade_modes``) or an object with the same
        attributes (``names``, ``frequencies``, ``damping_ratios``, ``modal_mass``,
        ``structural_stiffness``, ``node_radii``, ``evaluate(r)``).
    aerodynamics : bool
        Include blade-element aerodynamics.
    damping : bool
        Include structural modal damping.
    airfoil : optional
        Airfoil table for ``blade_element_loads``; default ``load_airfoil(rotor.airfoil)``.
    input_names : tuple of str
        Order of the input vector ``u`` passed to the Functions.
    rotor_speed : float, optional [rad/s]
        Omega of the blade kinematics (default ``rotor.rotor_speed``; 0: rotor stopped).
    parametric : bool
        Every Function takes the runtime parameters p (:mod:`symrotor.physics.runtime`:
        hub position, air density and speed of sound here) as a last input ``p``.
    """
    extra, extra_names = [], []
    if parametric:
        from .runtime import parameter_symbol, symbolic_config

        p = parameter_symbol(ca.SX)
        config = symbolic_config(config, p)
        extra, extra_names = [p], ["p"]
    rotor, env = config.rotor, config.environment
    n_m = len(modes.names)
    omega = float(rotor.rotor_speed if rotor_speed is None else rotor_speed)
    shaft = shaft_axes(rotor.shaft_tilt)
    z_s = ca.DM(shaft[:, 2])
    hub_dm = ca.vertcat(config.fuselage.hub_x, 0.0, config.fuselage.hub_z)
    hub = hub_dm

    v, om = ca.SX.sym("v", 3), ca.SX.sym("om", 3)
    q, qd = ca.SX.sym("q", n_m), ca.SX.sym("qd", n_m)
    psi = ca.SX.sym("psi")
    u = ca.SX.sym("u", len(input_names))
    nu = ca.SX.sym("nu", 3)
    grav = ca.SX.sym("g", 3)
    controls = {name: u[i] for i, name in enumerate(input_names)}
    root_pitch = collective_pitch(psi, controls)
    axes = blade_axes(psi, shaft, rotor.precone)

    def new_lagrangian():
        return Lagrangian(q, qd, body_velocity=v, body_rate=om, time=psi, time_rate=omega)

    lag = new_lagrangian()

    # -- inertia: exact modal integrals (see blade_inertia) --------------------------------
    frame = ca.horzcat(axes.e_r, axes.e_t, axes.e_n)           # blade -> body
    kin = blade_inertia(config, modes)
    a_hub = ca.mtimes(frame.T, v + cross(om, hub_dm))
    w_blade = ca.mtimes(frame.T, om + omega * z_s)
    pitch_rate = omega * ca.jacobian(root_pitch, psi)
    t_kin, dt_da, dt_dw, first = kin(a_hub, w_blade, q, qd, root_pitch, pitch_rate)
    lag.add_kinetic_energy(t_kin)
    mass_total = float(kin.mass)
    momentum = ca.mtimes(frame, dt_da)          # sum m_i v_i, body axes
    angular = ca.mtimes(frame, dt_dw)           # sum m_i (r_i - hub) x v_i (+ section spin)
    first_moment = ca.mtimes(frame, first)      # sum m_i (r_i - hub)
    lag.add_force(momentum / mass_total, mass_total * grav)  # gravity: sum m_i g . dv_i

    # -- elasticity and damping --------------------------------------------------------
    k_struct = ca.DM(np.asarray(modes.structural_stiffness, dtype=float))
    lag.add_potential_energy(0.5 * ca.dot(q, ca.mtimes(k_struct, q)))
    if damping:
        c_modal = 2.0 * np.asarray(modes.damping_ratios) * np.asarray(modes.frequencies) \
            * np.diag(np.asarray(modes.modal_mass))
        lag.add_generalized_force(ca.vertcat(ca.DM.zeros(6), -ca.DM(c_modal) * qd))
    mass, rhs = lag.equations()
    names = ["v", "om", "q", "qd", "psi", "u"]
    terms = function_with_jacobian("blade_terms", [v, om, q, qd, psi, u, grav, *extra],
                                   [mass, rhs], names + ["g", *extra_names], ["mass", "rhs"])

    # -- aerodynamics: one Gauss station ------------------------------------------------
    station, stations, power, flow = None, ca.DM(0, 0), None, None
    if aerodynamics:
        from .aerodynamics import SectionGeometry, add_section_aerodynamics, gauss_legendre

        table = _airfoil_for(config, airfoil)
        r_aero, w_aero = gauss_legendre(int(rotor.n_span_points),
                                        rotor.root_cutout * rotor.radius, rotor.radius)
        r_aero, w_aero = np.asarray(r_aero, dtype=float), np.asarray(w_aero, dtype=float)
        stations = ca.DM(np.column_stack([_station_vector(r, w, shp) for r, w, shp in
                                          zip(r_aero, w_aero, _shapes_at(modes, r_aero),
                                              strict=True)]))
        par = ca.SX.sym("s", stations.size1())
        r, weight, shp = par[0], par[1], _station_shapes(par, n_m)
        aero = new_lagrangian()
        sec = section_point(axes, hub, r, shp, q, root_pitch + rotor.twist * r / rotor.radius)
        xr = r / rotor.radius
        lam_i = nu[0] + nu[1] * xr * ca.sin(psi) + nu[2] * xr * ca.cos(psi)
        air = -omega * rotor.radius * lam_i * z_s   # induced inflow: the air moves down
        out = add_section_aerodynamics(aero, sec, air, SectionGeometry.from_config(config),
                                       env.density, env.speed_of_sound, table,
                                       rotor.aerodynamics, weight)
        arm = sec.position - hub_dm
        moment = cross(arm, out.force) + out.moment
        # apparent mass: air loads linear in the accelerations (force, moment about hub)
        am_moment = out.moment_rate + ca.horzcat(*[cross(arm, out.force_rate[:, k])
                                                   for k in range(6 + n_m)])
        station = function_with_jacobian(
            "blade_station", [v, om, q, qd, psi, u, nu, par, *extra],
            [aero.forces, out.force, moment, out.mass, ca.vertcat(out.force_rate, am_moment)],
            names + ["nu", "s", *extra_names], ["gen", "force", "moment", "am_mass",
                                                "am_loads"],
            constant_inputs=("s",))
        power = ca.Function("blade_station_power", [v, om, q, qd, psi, u, nu, par, *extra],
                            [out.induced_power, out.profile_power],
                            names + ["nu", "s", *extra_names], ["induced", "profile"])
        flow = ca.Function("blade_station_flow", [v, om, q, qd, psi, u, nu, par, *extra],
                           [out.loads.alpha, out.loads.mach],
                           names + ["nu", "s", *extra_names], ["alpha", "mach"])

    # -- loads on the hub (blade equilibrium) and root moments ----------------------------
    wdot = ca.SX.sym("wdot", 6 + n_m)
    f_aero, m_aero = ca.SX.sym("f_aero", 3), ca.SX.sym("m_aero", 3)
    v_hub = v + cross(om, hub_dm)
    d_momentum = lag.acceleration_of(momentum, wdot)
    d_angular = lag.acceleration_of(angular, wdot)
    hub_force = f_aero + mass_total * grav - d_momentum
    hub_moment = m_aero + cross(first_moment, grav) - d_angular - cross(v_hub, momentum)
    root_arm = rotor.hub_radius * axes.e_r            # root point relative to the hub
    root = hub_moment - cross(root_arm, hub_force)
    root_loads = ca.vertcat(-ca.dot(root, axes.e_t), ca.dot(root, axes.e_n),
                            ca.dot(root, axes.e_r))
    loads = function_with_jacobian(
        "blade_loads", [v, om, q, qd, psi, u, grav, wdot, f_aero, m_aero, *extra],
        [hub_force, hub_moment, root_loads],
        names + ["g", "wdot", "f_aero", "m_aero", *extra_names], ["force", "moment", "root"])

    # -- energy (for conservation checks) -----------------------------------------------
    t0 = ca.substitute(t_kin, qd, ca.DM.zeros(n_m))
    t2 = 0.5 * ca.dot(qd, ca.mtimes(ca.hessian(t_kin, qd)[0], qd))
    energy = ca.Function("blade_energy", [v, om, q, qd, psi, u, *extra],
                         [t_kin, lag.potential, t2 - t0 + lag.potential],
                         names + extra_names, ["T", "V", "jacobi"])
    return BladeFunctions(terms=terms, station=station, stations=stations, loads=loads,
                          energy=energy, n_modes=n_m, mode_names=tuple(modes.names),
                          parametric=parametric, power=power, flow=flow)


def _station_vector(r, weight, shapes) -> np.ndarray:
    """[r, weight, w, v, phi, dw, dv, vec G] of one aerodynamic station."""
    return np.concatenate([[r, weight], shapes["w"], shapes["v"], shapes["phi"], shapes["dw"],
                           shapes["dv"], np.asarray(shapes["foreshortening"]).ravel(order="F")])


def _station_shapes(par, n: int) -> dict:
    """Inverse of _station_vector on an SX parameter column."""
    out = {}
    for k, key in enumerate(("w", "v", "phi", "dw", "dv")):
        out[key] = par[2 + k * n:2 + (k + 1) * n]
    out["foreshortening"] = ca.reshape(par[2 + 5 * n:2 + 5 * n + n * n], n, n)
    return out


# ---------------------------------------------------------------------------------------
# Assembly over blades (MX)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RotorAssembly:
    """Index bookkeeping of N blades x n modes in a global speed vector.

    Global speeds: ``[v, om]`` (``n_body`` = 6, or 0 for a fixed hub) then blade rates
    mode-major, blade-minor: mode k of blade b at ``n_body + k N + b``.
    """

    n_blades: int
    n_modes: int
    n_body: int

    @property
    def n_speeds(self) -> int:
        return self.n_body + self.n_blades * self.n_modes

    def blade_rows(self, b: int) -> list[int]:
        """Global indices of blade b's modal rates (local order)."""
        return [self.n_body + k * self.n_blades + b for k in range(self.n_modes)]

    def local_rows(self, b: int) -> tuple[list[int], list[int]]:
        """(local, global) index pairs of blade b's local speeds present globally."""
        local = list(range(6 - self.n_body, 6)) + [6 + k for k in range(self.n_modes)]
        glob = list(range(self.n_body)) + self.blade_rows(b)
        return local, glob

    def selector(self, b: int) -> ca.DM:
        """(n_speeds x (6 + n_modes)) 0/1 matrix mapping blade b's local speeds."""
        p = np.zeros((self.n_speeds, 6 + self.n_modes))
        local, glob = self.local_rows(b)
        p[glob, local] = 1.0
        return ca.DM(ca.sparsify(ca.DM(p)))


def blade_azimuths(t, omega: float, n_blades: int):
    """Row vector of blade azimuths psi_b = Omega t + 2 pi b / N [rad] (MX)."""
    return omega * t + ca.DM(2 * np.pi * np.arange(n_blades) / n_blades).T


def blade_contributions(fun: BladeFunctions) -> ca.Function:
    """MX Function of one blade: terms plus all aerodynamic stations, full Jacobian attached.

    ``(v, om, q, qd, psi, u, nu, g) -> (mass, rhs, aero, am_loads)`` with aero (6) the
    blade's velocity-dependent aerodynamic force and moment about the hub, body axes,
    and am_loads (6 x (6+n)) the apparent-mass force and moment per unit local speed
    rate (its mass matrix is inside ``mass``). Its Jacobian is generated once and
    called per blade (see ``lagrange.with_full_jacobian``).
    """
    n = fun.n_modes
    v, om, nu, grav = (ca.MX.sym(k, 3) for k in ("v", "om", "nu", "g"))
    q, qd, psi = ca.MX.sym("q", n), ca.MX.sym("qd", n), ca.MX.sym("psi")
    u = ca.MX.sym("u", fun.terms.size1_in(5))
    extra = [ca.MX.sym("p", fun.terms.size1_in(7))] if fun.parametric else []
    args = (v, om, q, qd, psi, u)
    mass, rhs = fun.terms(*args, grav, *extra)
    force, moment = ca.MX.zeros(3), ca.MX.zeros(3)
    am_loads = ca.MX(6, 6 + n)
    if fun.station is not None:
        for j in range(fun.stations.size2()):
            gen_j, force_j, moment_j, am_mass_j, am_loads_j = fun.station(
                *args, nu, fun.stations[:, j], *extra)
            rhs = rhs + gen_j
            mass = mass + am_mass_j
            am_loads = am_loads + am_loads_j
            force, moment = force + force_j, moment + moment_j
    blade = ca.Function("blade", [v, om, q, qd, psi, u, nu, grav, *extra],
                        [mass, rhs, ca.vertcat(force, moment), am_loads],
                        ["v", "om", "q", "qd", "psi", "u", "nu", "g"]
                        + ["p"] * len(extra), ["mass", "rhs", "aero", "am_loads"])
    return with_full_jacobian(blade)


def assemble_blades(fun: BladeFunctions, asm: RotorAssembly, v, om, qs, qds, psis, u, nu,
                    grav, p=None):
    """Sum the blades' (mass, rhs) contributions and their aerodynamic loads (MX).

    ``qs``, ``qds``: (n_modes x N) MX matrices of the blades' coordinates and rates.
    Returns (mass (n_speeds^2), rhs (n_speeds), aero (6 x N): per blade velocity-
    dependent aerodynamic force (3) and moment about the hub (3), body axes, and
    apparent (list of N (6 x (6+n)) MX): per blade apparent-mass loads per unit local
    speed rate, for :func:`blade_hub_loads`). ``p``: the runtime parameters of
    parametric blade Functions.
    """
    blade = blade_contributions(fun)
    extra = _parameter_argument(fun, p)
    mass = ca.MX(asm.n_speeds, asm.n_speeds)
    rhs = ca.MX(asm.n_speeds, 1)
    aero, apparent = [], []
    for b in range(asm.n_blades):
        mass_b, rhs_b, aero_b, am_b = blade(v, om, qs[:, b], qds[:, b], psis[b], u, nu, grav,
                                            *extra)
        sel = asm.selector(b)
        mass = mass + ca.mtimes([sel, mass_b, sel.T])
        rhs = rhs + ca.mtimes(sel, rhs_b)
        aero.append(aero_b)
        apparent.append(am_b)
    return mass, rhs, ca.horzcat(*aero), apparent


def station_calls(fun: BladeFunctions, function: ca.Function, blade_args, p) -> dict:
    """``function`` (one of ``fun``'s per-station Functions, e.g. ``fun.power``) called at
    every aerodynamic station j of every blade b: ``{(j, b): outputs}``.

    ``blade_args`` = (v, om, qs, qds, psis, u, nu) with qs, qds (n_modes x N) and psis
    the blade azimuths; ``p``: the runtime parameters of parametric blade Functions.
    """
    v, om, qs, qds, psis, u, nu = blade_args
    extra = _parameter_argument(fun, p)
    return {(j, b): function(v, om, qs[:, b], qds[:, b], psis[b], u, nu, fun.stations[:, j],
                             *extra)
            for b in range(qs.size2()) for j in range(fun.stations.size2())}


def _parameter_argument(fun: BladeFunctions, p) -> list:
    """``[p]`` for parametric blade Functions (p required), else ``[]``."""
    if fun.parametric != (p is not None):
        raise ValueError("parametric blade Functions take the runtime parameters p; "
                         "others take none")
    return [p] if fun.parametric else []


def blade_hub_loads(fun: BladeFunctions, asm: RotorAssembly, v, om, qs, qds, psis, u, grav,
                    wdot, aero, apparent, p=None):
    """Hub force and moment (sums over blades, body axes) and root moments (3 x N).

    ``aero`` (6 x N) and ``apparent`` from :func:`assemble_blades`: the blades' air loads
    are the velocity-dependent ones plus the apparent-mass ones at the accelerations
    ``wdot``.
    """
    force, moment, roots = ca.MX.zeros(3), ca.MX.zeros(3), []
    extra = _parameter_argument(fun, p)
    for b in range(asm.n_blades):
        wdot_b = ca.mtimes(asm.selector(b).T, wdot)
        air_b = aero[:, b] + ca.mtimes(apparent[b], wdot_b)
        f_b, m_b, root = fun.loads(v, om, qs[:, b], qds[:, b], psis[b], u, grav, wdot_b,
                                   air_b[0:3], air_b[3:6], *extra)
        force, moment = force + f_b, moment + m_b
        roots.append(root)
    return force, moment, ca.horzcat(*roots)


def inflow_quantities(config, aero_total, v_hub):
    """(ct, c_roll, c_pitch, mu, lambda_f, thrust, torque) from summed aerodynamic loads.

    ``aero_total`` (6): force (3) and moment about the hub (3), body axes;
    ``v_hub``: inertial hub velocity in body axes [m/s].
    """
    from .inflow import inflow_forcing_coefficients

    rotor = config.rotor
    shaft = shaft_axes(rotor.shaft_tilt)
    x_s, y_s, z_s = (ca.DM(shaft[:, k]) for k in range(3))
    thrust = ca.dot(aero_total[0:3], z_s)
    roll = -ca.dot(aero_total[3:6], x_s)       # about the forward shaft axis
    pitch = ca.dot(aero_total[3:6], y_s)
    ct, c_roll, c_pitch = inflow_forcing_coefficients(
        thrust, roll, pitch, config.environment.density, rotor.radius, rotor.rotor_speed)
    tip_speed = rotor.rotor_speed * rotor.radius
    lambda_f = ca.dot(v_hub, z_s) / tip_speed
    mu = ca.sqrt((ca.dot(v_hub, x_s) / tip_speed)**2 + (ca.dot(v_hub, y_s) / tip_speed)**2
                 + MU_EPSILON**2) - MU_EPSILON
    torque = -ca.dot(aero_total[3:6], z_s)  # aerodynamic torque resisting the rotation
    return ct, c_roll, c_pitch, mu, lambda_f, thrust, torque


def inflow_rates(kind: str, config, nu_states, ct, c_roll, c_pitch, mu, lambda_f):
    """Time derivatives of the main-rotor inflow states [1/s] for ``kind``.

    The thrust forcing is that of the effective disk when ``rotor.tip_loss`` is set
    (:func:`symrotor.physics.inflow.momentum_thrust_coefficient`).
    """
    from .inflow import momentum_thrust_coefficient, pitt_peters_rates, uniform_inflow_rate

    omega = config.rotor.rotor_speed
    ct = momentum_thrust_coefficient(ct, config.rotor.n_blades, config.rotor.tip_loss)
    if kind == "pitt-peters":
        return omega * pitt_peters_rates(nu_states, ct, c_roll, c_pitch, mu, lambda_f)
    if kind == "uniform":
        return omega * uniform_inflow_rate(nu_states[0], ct, mu, lambda_f)
    return ca.MX(0, 1)


INFLOW_KINDS = {"pitt-peters": INFLOW_STATES, "uniform": ("nu0",), "none": ()}


def _check_inflow(inflow: str, aerodynamics: bool) -> tuple:
    if inflow not in INFLOW_KINDS:
        raise ValueError(f"inflow must be one of {sorted(INFLOW_KINDS)}, got {inflow!r}")
    return INFLOW_KINDS[inflow] if aerodynamics else ()


def blade_state_names(mode_names, n_blades: int) -> tuple[tuple, tuple]:
    """Blade coordinate and rate names, mode-major, blade-minor."""
    pos = tuple(f"{m}_b{b}" for m in mode_names for b in range(n_blades))
    return pos, tuple(f"{p}_dot" for p in pos)


def blade_coordinates(mode_names, n_blades: int, offset: int) -> tuple:
    """BladeCoordinates per mode, positions starting at state index ``offset``."""
    n_m = len(mode_names)
    out = []
    for k, name in enumerate(mode_names):
        pos = tuple(offset + k * n_blades + b for b in range(n_blades))
        vel = tuple(i + n_m * n_blades for i in pos)
        out.append(BladeCoordinates(position=pos, velocity=vel, name=name))
    return tuple(out)


def blade_roles(modes, n_blades: int) -> tuple:
    """State roles of the blade coordinates and rates, in the order of
    :func:`blade_state_names` (rotating frame: one role per blade)."""
    numbers = [modes.kinds[:k + 1].count(kind) for k, kind in enumerate(modes.kinds)]
    pos = tuple(StateRole("blade", kind, number).on_blade(b)
                for kind, number in zip(modes.kinds, numbers, strict=True)
                for b in range(n_blades))
    return pos + tuple(dataclasses.replace(r, rate=True) for r in pos)


def inflow_roles(names) -> tuple:
    """State roles of inflow states (labelled by their names)."""
    return tuple(StateRole("inflow", name) for name in names)


ROOT_LOADS = ("root_flap", "root_lag", "root_torsion")


def _resolve_modes(config, modes):
    from .structure import blade_modes, calibrate_stiffness

    config = calibrate_stiffness(config)
    return config, (blade_modes(config) if modes is None else modes)


def isolated_rotor(config=None, *, hub_velocity=(0.0, 0.0, 0.0), advance_ratio=None,
                   shaft_angle=None, inflow: str = "pitt-peters", aerodynamics: bool = True,
                   damping: bool = True, gravity: bool = False, modes=None, airfoil=None
                   ) -> SymbolicModel:
    """The main rotor on a fixed hub, in the rotating frame.

    The hub is fixed in an inertial "body" frame with the aircraft's axes (x forward,
    y right, z down) and the configured shaft tilt; the air moves past it at
    ``-hub_velocity``.

    Parameters
    ----------
    config : HelicopterConfig, optional
        Default ``load_config()``; blade stiffnesses 0 are calibrated.
    hub_velocity : 3-sequence [m/s]
        Hub velocity relative to the air, body axes (ignored with ``advance_ratio``).
    advance_ratio : float, optional [-]
        mu >= 0: forward flight along body x at V = mu Omega R / cos(shaft angle).
    shaft_angle : float, optional [rad]
        Forward shaft tilt relative to the flight path; replaces ``rotor.shaft_tilt``.
    inflow : {"pitt-peters", "uniform", "none"}
        Main-rotor inflow model (states "nu0","nus","nuc" / "nu0" / none).
    aerodynamics, damping, gravity : bool
        Include blade aerodynamics, structural damping, gravity (along body z).
    modes : BladeModes, optional
        Default ``symrotor.structure.blade_modes(config)``.
    airfoil : optional
        Airfoil table (default ``load_airfoil(rotor.airfoil)``).

    Returns
    -------
    SymbolicModel
        States: blade coordinates, their rates, inflow; inputs ``MAIN_ROTOR_INPUTS``;
        outputs hub loads, thrust, torque, power, ct, mu, root loads per blade.
        ``info["jacobi_integral"]`` is a Function (x, u, t) -> T2 - T0 + V [J].
    """
    from .params import load_config

    config = load_config() if config is None else config
    if shaft_angle is not None:
        config = config.replace(rotor={"shaft_tilt": float(shaft_angle)})
    config, modes = _resolve_modes(config, modes)
    rotor = config.rotor
    if advance_ratio is not None:
        if not np.isfinite(advance_ratio) or advance_ratio < 0:
            raise ValueError(f"advance_ratio must be finite and >= 0, got {advance_ratio}")
        speed = advance_ratio * rotor.rotor_speed * rotor.radius / np.cos(rotor.shaft_tilt)
        hub_velocity = (speed, 0.0, 0.0)
    hub_velocity = np.asarray(hub_velocity, dtype=float).reshape(-1)
    if hub_velocity.size != 3 or not np.all(np.isfinite(hub_velocity)):
        raise ValueError(f"hub_velocity must be 3 finite numbers [m/s], got {hub_velocity}")
    inflow_names = _check_inflow(inflow, aerodynamics)
    fun = blade_functions(config, modes, aerodynamics=aerodynamics, damping=damping,
                          airfoil=airfoil)
    n_b, n_m = rotor.n_blades, fun.n_modes
    asm = RotorAssembly(n_blades=n_b, n_modes=n_m, n_body=0)
    q_names, qd_names = blade_state_names(modes.names, n_b)
    state_names = q_names + qd_names + inflow_names
    n_q = n_b * n_m

    x = ca.MX.sym("x", len(state_names))
    u = ca.MX.sym("u", len(MAIN_ROTOR_INPUTS))
    t = ca.MX.sym("t")
    # the body is the inertial frame: speeds fixed, the hub moves with hub_velocity
    v = ca.DM(hub_velocity)
    om = ca.DM.zeros(3)
    qs = ca.reshape(x[:n_q], n_b, n_m).T         # (n_m x N): mode-major, blade-minor
    qds = ca.reshape(x[n_q:2 * n_q], n_b, n_m).T
    nu = ca.vertcat(x[2 * n_q:], ca.MX.zeros(3 - len(inflow_names)))
    grav = ca.DM([0.0, 0.0, config.environment.gravity if gravity else 0.0])
    psis = blade_azimuths(t, rotor.rotor_speed, n_b)
    mass, rhs, aero, apparent = assemble_blades(fun, asm, v, om, qs, qds, psis, u, nu, grav)
    qdd = solve_accelerations(mass, rhs)
    aero_total = ca.sum2(aero)
    ct, c_roll, c_pitch, mu, lambda_f, thrust, torque = inflow_quantities(
        config, aero_total, v)
    nu_dot = inflow_rates(inflow if aerodynamics else "none", config, nu[:len(inflow_names)],
                          ct, c_roll, c_pitch, mu, lambda_f)
    xdot = ca.vertcat(x[n_q:2 * n_q], qdd, nu_dot)

    force, moment, root = blade_hub_loads(fun, asm, v, om, qs, qds, psis, u, grav, qdd, aero,
                                          apparent)
    outputs = {
        "hub_fx": force[0], "hub_fy": force[1], "hub_fz": force[2],
        "hub_mx": moment[0], "hub_my": moment[1], "hub_mz": moment[2],
        "thrust": thrust, "rotor_torque": torque, "power_main": torque * rotor.rotor_speed,
        "ct": ct, "mu": mu,
    }
    units = {"hub_fx": "N", "hub_fy": "N", "hub_fz": "N", "hub_mx": "N m", "hub_my": "N m",
             "hub_mz": "N m", "thrust": "N", "rotor_torque": "N m", "power_main": "W",
             "ct": "-", "mu": "-"}
    for b in range(n_b):
        for i, name in enumerate(ROOT_LOADS):
            outputs[f"{name}_b{b}"] = root[i, b]
            units[f"{name}_b{b}"] = "N m"
    y = ca.vertcat(*outputs.values())
    f = ca.Function("isolated_rotor_f", [x, u, t], [xdot], ["x", "u", "t"], ["xdot"])
    g = ca.Function("isolated_rotor_g", [x, u, t], [y], ["x", "u", "t"], ["y"])
    t_b, v_b, h_b = fun.energy.map(n_b)(ca.repmat(v, 1, n_b), ca.repmat(om, 1, n_b), qs, qds,
                                        psis, ca.repmat(u, 1, n_b))
    jacobi = ca.Function("jacobi_integral", [x, u, t], [ca.sum2(h_b)], ["x", "u", "t"],
                         ["jacobi"])
    energy = ca.Function("rotor_energy", [x, u, t], [ca.sum2(t_b), ca.sum2(v_b)],
                         ["x", "u", "t"], ["T", "V"])
    return SymbolicModel(
        f=f, g=g, state_names=state_names, input_names=MAIN_ROTOR_INPUTS,
        output_names=tuple(outputs), frame="rotating", rotor_speed=rotor.rotor_speed,
        n_blades=n_b, blades=blade_coordinates(modes.names, n_b, 0), config=config,
        state_roles=blade_roles(modes, n_b) + inflow_roles(inflow_names),
        info={"output_units": units, "jacobi_integral": jacobi, "energy": energy,
              "modes": modes, "inflow": inflow if aerodynamics else "none",
              "hub_velocity": tuple(hub_velocity), "blade_functions": fun,
              "graph_size": fun.graph_size()},
        name="isolated_rotor", spd_linear_solves=True)  # the blades' mass matrix
