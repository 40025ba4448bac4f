"""A rotor blade section's pitch rate and apparent-mass terms against their definitions.

``symrotor.aerodynamics.add_section_aerodynamics`` forms the pitch rate as
``theta_dot + (d lead / dt) . normal`` and the apparent-mass matrix and loads as scaled
outer products (cheaper expressions). Here they are compared, on a deformed,
flapping, lagging, twisting section of the default rotor with a moving hub, with the
definitions written out directly: the pitch rate ``(d chord / dt) . chord_normal``
(Johnson, "Rotorcraft Aeromechanics", sec. 5.3: the section's rotation rate about the
span axis), and Theodorsen's non-circulatory force ``-m_a a_n`` at the mid-chord and
couple ``-I_a theta_ddot`` (NACA Report 496) by their virtual power: mass matrix
``m_a J_n' J_n + I_a J_theta' J_theta`` and force ``-m_a n J_n`` with ``J_n`` the
Jacobian of the mid-chord normal velocity in the speeds (taken by ``jacobian`` here,
by a reverse product in the code).
"""

import casadi as ca
import numpy as np
import pytest

from symrotor.core.lagrange import Lagrangian, cross
from symrotor.physics import rotor as rotor_functions
from symrotor.physics.aerodynamics import (
    SectionGeometry,
    add_section_aerodynamics,
    apparent_mass,
    gauss_legendre,
    section_pitch_rate,
)
from symrotor.physics.kinematics import (
    blade_axes,
    collective_pitch,
    section_point,
    shaft_axes,
)
from symrotor.physics.params import load_config

# Round-off of the two orders of evaluation: the terms are sums of a few hundred
# products of O(1) numbers.
RTOL = 1e-13


@pytest.fixture(scope="module")
def section():
    config, modes = rotor_functions._resolve_modes(load_config(), None)
    rotor = config.rotor
    n = len(modes.names)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    v, om, psi = ca.SX.sym("v", 3), ca.SX.sym("om", 3), ca.SX.sym("psi")
    u = ca.SX.sym("u", 3)
    controls = {"theta0": u[0], "theta1c": u[1], "theta1s": u[2]}
    axes = blade_axes(psi, shaft_axes(rotor.shaft_tilt), rotor.precone)
    r_aero, w_aero = gauss_legendre(int(rotor.n_span_points),
                                    rotor.root_cutout * rotor.radius, rotor.radius)
    r = float(r_aero[3])
    shapes = rotor_functions._shapes_at(modes, np.array([r]))[0]
    hub = np.array([config.fuselage.hub_x, 0.0, config.fuselage.hub_z])
    sec = section_point(axes, hub, r, shapes, q,
                        collective_pitch(psi, controls) + rotor.twist * r / rotor.radius)
    lag = Lagrangian(q, qd, body_velocity=v, body_rate=om, time=psi,
                     time_rate=rotor.rotor_speed)
    out = add_section_aerodynamics(
        lag, sec, ca.DM.zeros(3), SectionGeometry.from_config(config),
        config.environment.density, config.environment.speed_of_sound,
        rotor_functions._airfoil_for(config, None), rotor.aerodynamics, float(w_aero[3]))
    symbols = [v, om, q, qd, psi, u]
    rng = np.random.default_rng(7)
    points = [[rng.uniform(-1.0, 1.0, s.numel()) * scale for s, scale in
               zip(symbols, (20.0, 0.5, 0.05, 2.0, np.pi, 0.2), strict=True)]
              for _ in range(20)]
    return config, lag, sec, out, symbols, points, float(w_aero[3])


def _assert_agree(symbols, points, ours, reference):
    fun = ca.Function("pair", symbols, [ca.vec(ours), ca.vec(reference)])
    for point in points:
        a, b = (np.asarray(x).ravel() for x in fun(*point))
        scale = max(np.max(np.abs(b)), 1e-300)
        np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * scale)


def test_pitch_rate_is_the_chord_rotation_rate(section):
    _, lag, sec, _, symbols, points, _ = section
    definition = ca.dot(lag.inertial_rate(sec.chord), sec.chord_normal)
    _assert_agree(symbols, points, section_pitch_rate(lag, sec), definition)


def test_apparent_mass_terms_equal_their_virtual_power(section):
    config, lag, sec, out, symbols, points, weight = section
    geometry = SectionGeometry.from_config(config)
    m_a, offset, i_a = apparent_mass(geometry, config.environment.density)
    vel = lag.velocity(sec.position)
    theta_dot = ca.dot(lag.inertial_rate(sec.chord), sec.chord_normal)
    j_pitch = ca.jacobian(theta_dot, lag.speeds)
    # the mid-chord point's normal velocity n . v_EA + offset theta_dot, n held fixed
    normal = ca.SX.sym("n", 3)
    j_n = ca.substitute(ca.jacobian(ca.dot(vel, normal), lag.speeds), normal,
                        sec.chord_normal) + offset * j_pitch
    mass = weight * (m_a * ca.mtimes(j_n.T, j_n) + i_a * ca.mtimes(j_pitch.T, j_pitch))
    force_rate = -weight * m_a * ca.mtimes(sec.chord_normal, j_n)
    arm = offset * sec.chord
    moment_rate = ca.horzcat(*[cross(arm, force_rate[:, k])
                               for k in range(lag.speeds.numel())]) \
        - weight * i_a * ca.mtimes(sec.span, j_pitch)
    _assert_agree(symbols, points, ca.densify(out.mass), mass)
    _assert_agree(symbols, points, out.force_rate, force_rate)
    _assert_agree(symbols, points, out.moment_rate, moment_rate)
    sym = ca.Function("asym", symbols, [ca.densify(out.mass - out.mass.T)])
    for point in points:
        assert np.all(np.asarray(sym(*point)) == 0.0)  # the same expressions, mirrored
