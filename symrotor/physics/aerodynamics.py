"""Blade-element (strip theory) section aerodynamics, quasi-steady thin-airfoil theory.

Conventions (docs/aerodynamics.md): ``u_t = V_rel . e_t`` and ``u_p = V_rel . e_n`` are
the components of the section's velocity relative to the air along the in-plane lead
direction ``e_t`` and the disk normal ``e_n`` (up), so ``u_p > 0`` for air flowing down
through the disk and ``u_t > 0`` in normal (non-reversed) flow. With
``phi_in = atan2(u_p, u_t)``, ``alpha = theta - phi_in`` wrapped to (-pi, pi] and
``U = sqrt(u_t^2 + u_p^2)``, the table loads per unit span are

    f_n =  1/2 rho c U (c_l u_t - c_d u_p)      (along e_n, up)
    f_t = -1/2 rho c U (c_l u_p + c_d u_t)      (along e_t, lead)
    m   =  1/2 rho c^2 U^2 c_m                  (nose up, about the aerodynamic centre)

(:func:`blade_element_loads`). No small-angle assumption is made and reverse flow
(``u_t < 0``) is covered by the full-range airfoil table.

A moving blade section adds the terms of quasi-steady thin-airfoil theory
(Theodorsen's with C(k) = 1, :func:`quasi_steady_section_loads`,
:func:`add_section_aerodynamics`): the circulatory angle of attack is taken from the
relative velocity at the three-quarter chord (the pitch-rate lift), a non-circulatory
force ``pi rho b^2 U theta_dot`` acts normal to the chord at the three-quarter chord
(the pitch damping), and the air's apparent mass and inertia act on the accelerations.
Each term is switchable (``[rotor.aerodynamics]``); reverse flow moves the
three-quarter-chord point to the geometric quarter chord (:func:`collocation_point`).

Every function accepts CasADi SX/MX expressions (the result is then symbolic);
:func:`blade_element_loads` and :func:`inflow_angle_of_attack` also floats/numpy arrays.

Regularisation at U = 0 (the root of the reverse-flow circle): the speed is
``U = sqrt(u_t^2 + u_p^2 + VELOCITY_EPSILON^2)`` with ``VELOCITY_EPSILON = 1e-3``
m/s, so its derivative stays finite (relative load error (eps/U)^2 / 2: 5e-11 at
U = 100 m/s, 5e-7 at U = 1 m/s). The angle of attack is undefined at U = 0; it is
replaced by 0 when ``u_t^2 + u_p^2 < ANGLE_GUARD^2`` (1e-12 m/s): the loads there
are O(U^2) ~ 1e-24, so the switch is invisible in values, and it keeps the AD
derivatives of atan2 (0/0 at the origin) from producing NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.lagrange import cross

VELOCITY_EPSILON = 1e-3  # [m/s] regularises U = sqrt(u_t^2 + u_p^2 + eps^2) near U = 0
ANGLE_GUARD = 1e-12  # [m/s] below this speed the (undefined) angle of attack is set to 0

__all__ = [
    "ANGLE_GUARD",
    "VELOCITY_EPSILON",
    "SectionContribution",
    "SectionGeometry",
    "SectionLoads",
    "add_section_aerodynamics",
    "apparent_mass",
    "blade_element_loads",
    "chord_point_velocity",
    "collocation_point",
    "gauss_legendre",
    "inflow_angle_of_attack",
    "quasi_steady_section_loads",
    "section_pitch_rate",
]


# ---------------------------------------------------------------------------
# numeric / symbolic dispatch shared by the aerodynamic modules


def is_symbolic(*values) -> bool:
    """True if any value is a CasADi SX or MX expression."""
    return any(isinstance(v, (ca.SX, ca.MX)) for v in values)


def to_numpy(value):
    """CasADi DM (or float) -> float for 1x1, else a flat numpy array."""
    if isinstance(value, ca.DM):
        arr = np.array(value.full(), dtype=float)
        return float(arr[0, 0]) if arr.size == 1 else arr.reshape(-1)
    return value


def as_vector(value, length: int, name: str):
    """A length-``length`` column: SX/MX kept symbolic, numbers as DM; checks the size."""
    if isinstance(value, (ca.SX, ca.MX, ca.DM)):
        if value.numel() != length:
            raise ValueError(f"{name} must have {length} elements, got shape {value.shape}")
        return ca.reshape(value, length, 1)
    if isinstance(value, (list, tuple)) and any(is_symbolic(v) for v in value):
        if len(value) != length:
            raise ValueError(f"{name} must have {length} elements, got {len(value)}")
        return ca.vertcat(*value)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != length:
        raise ValueError(f"{name} must have {length} elements, got {arr.size}")
    return ca.DM(arr)


# ---------------------------------------------------------------------------


def gauss_legendre(n: int, a: float = -1.0, b: float = 1.0):
    """Gauss-Legendre nodes and weights on [a, b].

    Parameters
    ----------
    n : int
        Number of points (>= 1); exact for polynomials of degree 2 n - 1.
    a, b : float
        Interval ends, ``a < b`` (e.g. root cut-out and tip radius [m]).

    Returns
    -------
    nodes, weights : numpy.ndarray, shape (n,)
        ``sum(weights * f(nodes))`` approximates the integral of f over [a, b].
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if not (np.isfinite(a) and np.isfinite(b) and a < b):
        raise ValueError(f"need finite a < b, got a = {a!r}, b = {b!r}")
    x, w = np.polynomial.legendre.leggauss(int(n))
    half = 0.5 * (b - a)
    return a + half * (x + 1.0), half * w


def _wrapped_angle_of_attack(u_t, u_p, theta):
    """alpha = theta - atan2(u_p, u_t) wrapped to (-pi, pi] (atan2 of sin and cos)."""
    # sin(theta - phi) U and cos(theta - phi) U; U > 0 cancels inside atan2.
    s = ca.sin(theta) * u_t - ca.cos(theta) * u_p
    c = ca.cos(theta) * u_t + ca.sin(theta) * u_p
    speed2 = u_t**2 + u_p**2
    return ca.if_else(speed2 > ANGLE_GUARD**2, ca.atan2(s, c), 0.0)


def inflow_angle_of_attack(u_t, u_p, theta):
    """Section angle of attack alpha = theta - atan2(u_p, u_t), wrapped to (-pi, pi] [rad].

    Parameters
    ----------
    u_t, u_p : float, array or CasADi expression [m/s]
        Tangential (lead) and normal (up) components of the section velocity
        relative to the air.
    theta : float, array or CasADi expression [rad]
        Section pitch (nose up).

    Returns
    -------
    alpha : same kind as the inputs [rad]
    """
    if is_symbolic(u_t, u_p, theta):
        return _wrapped_angle_of_attack(u_t, u_p, theta)
    ut, up, th = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (u_t, u_p, theta)))
    out = np.arctan2(np.sin(th) * ut - np.cos(th) * up, np.cos(th) * ut + np.sin(th) * up)
    return float(out) if out.ndim == 0 else out


def _airfoil_coefficients(airfoil, alpha, mach):
    """(c_l, c_d, c_m) from a table object, a CasADi Function or a plain callable."""
    if isinstance(airfoil, ca.Function):
        if airfoil.n_in() != 2:
            raise ValueError(f"airfoil Function must take (alpha, mach), got {airfoil.n_in()} "
                             "inputs")
        out = airfoil(alpha, mach)
        if airfoil.n_out() == 3:
            return tuple(out)
        if airfoil.n_out() == 1 and out.numel() == 3:
            return out[0], out[1], out[2]
        raise ValueError("airfoil Function must return [cl, cd, cm] (3 outputs or one 3-vector)")
    interpolants = getattr(airfoil, "interpolants", None)
    if callable(interpolants):  # symrotor.airfoil.AirfoilTable: its combined spline Function
        cl, cd, cm = interpolants().coefficients(alpha, mach)
        return cl, cd, cm
    if all(callable(getattr(airfoil, k, None)) for k in ("cl", "cd", "cm")):
        return airfoil.cl(alpha, mach), airfoil.cd(alpha, mach), airfoil.cm(alpha, mach)
    if callable(getattr(airfoil, "coefficients", None)):
        cl, cd, cm = airfoil.coefficients(alpha, mach)
        return cl, cd, cm
    if callable(airfoil):
        cl, cd, cm = airfoil(alpha, mach)
        return cl, cd, cm
    raise ValueError("airfoil must be an airfoil table (cl, cd, cm), a CasADi Function "
                     f"(alpha, mach) -> [cl, cd, cm] or a callable; got {type(airfoil).__name__}")


def _strip_loads(u_t, u_p, alpha, chord, density, speed_of_sound, airfoil, u_r=None):
    """Table loads at angle ``alpha``, with speed, Mach number and lift/drag directions
    from the velocity (u_t, u_p) of the point where they act (module docstring).

    With the radial velocity ``u_r`` (yawed flow) the drag acts along the whole
    relative velocity (u_t, u_p, u_r) with its dynamic pressure (:func:`yawed_flow_drag`);
    the fourth value returned is then the radial force, else 0."""
    speed = ca.sqrt(u_t**2 + u_p**2 + VELOCITY_EPSILON**2)
    cl, cd, cm = _airfoil_coefficients(airfoil, alpha, speed / speed_of_sound)
    half_rho_c_u = 0.5 * density * chord * speed
    m_pitch = half_rho_c_u * chord * speed * cm
    if u_r is None:
        # the normal-flow drag, written as before the yawed-flow term existed so that
        # switching it off gives the same expression graph (and bitwise the same trim)
        f_n = half_rho_c_u * (cl * u_t - cd * u_p)
        f_t = -half_rho_c_u * (cl * u_p + cd * u_t)
        return f_t, f_n, m_pitch, 0.0
    # yawed flow: the drag along the whole relative velocity (yawed_flow_drag)
    drag_ratio, f_r = yawed_flow_drag(speed, u_r, cd, 0.5 * density * chord)
    f_n = half_rho_c_u * (cl * u_t - cd * drag_ratio * u_p)
    f_t = -half_rho_c_u * (cl * u_p + cd * drag_ratio * u_t)
    return f_t, f_n, m_pitch, f_r


def yawed_flow_drag(speed, u_r, cd, half_rho_c):
    """Yawed-flow profile drag: (|U| / speed [-], radial force [N/m]).

    The independence principle takes the lift, its angle of attack and the drag
    coefficient from the velocity normal to the span, speed = |(u_t, u_p)|; the
    viscous drag, however, acts along the whole relative velocity (u_t, u_p, u_r) with
    its dynamic pressure: per unit span -1/2 rho c c_d |U| U, U = (u_t, u_p, u_r). So
    the chord-plane drag grows by |U| / speed and a radial drag -1/2 rho c c_d |U| u_r
    appears. The profile power is the disk mean of D |U|, proportional to |U|^3; with
    U^2 = (r + mu sin psi)^2 + (mu cos psi)^2 its expansion in mu gives
    sigma c_d / 8 (1 + 4.5 mu^2) instead of the (1 + 3 mu^2) of the normal flow alone
    (Johnson, *Helicopter Theory*, 1980, ch. 5: the radial flow's drag in the rotor
    profile power).
    """
    speed3 = ca.sqrt(speed**2 + u_r**2)
    return speed3 / speed, -half_rho_c * cd * speed3 * u_r


def _section_loads(u_t, u_p, theta, chord, density, speed_of_sound, airfoil):
    alpha = _wrapped_angle_of_attack(u_t, u_p, theta)
    return _strip_loads(u_t, u_p, alpha, chord, density, speed_of_sound, airfoil)[:3]


_NUMERIC_CACHE: dict = {}


def _numeric_loads_function(airfoil, n: int):
    """A CasADi Function evaluating the loads on n numeric sections (cached per airfoil)."""
    key = (id(airfoil), n)
    hit = _NUMERIC_CACHE.get(key)
    if hit is not None and hit[0] is airfoil:
        return hit[1]
    args = [ca.MX.sym(k) for k in ("u_t", "u_p", "theta", "chord", "rho", "a")]
    try:
        one = ca.Function("section_loads", args, list(_section_loads(*args, airfoil)))
        fun = one.map(n)
    except Exception:  # a plain Python callable that does not take MX: evaluate pointwise
        fun = None
    _NUMERIC_CACHE[key] = (airfoil, fun)
    return fun


def blade_element_loads(u_t, u_p, theta, chord, density, speed_of_sound, airfoil):
    """Quasi-steady section loads per unit span (strip theory, full angle range).

    Parameters
    ----------
    u_t : float, array or CasADi expression [m/s]
        Section velocity relative to the air along e_t (in-plane, lead direction);
        negative in reverse flow.
    u_p : float, array or CasADi expression [m/s]
        Section velocity relative to the air along e_n (disk normal, up); positive
        when the air flows down through the disk.
    theta : float, array or CasADi expression [rad]
        Section pitch, nose up (collective + twist + cyclic + IBC + elastic torsion).
    chord : float or CasADi expression [m]
    density : float or CasADi expression [kg/m^3]
    speed_of_sound : float or CasADi expression [m/s]
        Mach number = U / speed_of_sound is passed to the table.
    airfoil : AirfoilTable, CasADi Function or callable
        A ``symrotor.airfoil.AirfoilTable`` (its ``interpolants().coefficients``
        Function of (alpha [rad] in [-pi, pi], mach [-]) is used), or a Function
        (alpha, mach) -> [cl, cd, cm] (three outputs or one 3-vector), or an object
        with callable ``cl``, ``cd``, ``cm`` attributes, or a callable returning
        (cl, cd, cm).

    Returns
    -------
    f_t : [N/m]
        Force along e_t (lead positive): -1/2 rho c U (c_l u_p + c_d u_t).
    f_n : [N/m]
        Force along e_n (up positive): 1/2 rho c U (c_l u_t - c_d u_p).
    m_pitch : [N m/m]
        Pitching moment about the quarter chord, nose up: 1/2 rho c^2 U^2 c_m.

    Notes
    -----
    U is regularised by ``VELOCITY_EPSILON`` (module docstring) so the loads are
    differentiable everywhere, including the root of the reverse-flow circle.
    """
    if is_symbolic(u_t, u_p, theta, chord, density, speed_of_sound):
        return _section_loads(u_t, u_p, theta, chord, density, speed_of_sound, airfoil)
    for name, value in (("chord", chord), ("density", density),
                        ("speed_of_sound", speed_of_sound)):
        if np.any(np.asarray(value, dtype=float) <= 0.0):
            raise ValueError(f"{name} must be > 0, got {value!r}")
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                   (u_t, u_p, theta, chord, density, speed_of_sound)))
    shape = arrays[0].shape
    flat = [a.reshape(1, -1) for a in arrays]
    n = flat[0].shape[1]
    fun = _numeric_loads_function(airfoil, n)
    if fun is not None:
        outs = [np.asarray(o.full(), dtype=float).reshape(shape) for o in fun(*flat)]
    else:
        outs = np.zeros((3, n))
        for j in range(n):
            vals = _section_loads(*(ca.DM(float(a[0, j])) for a in flat), airfoil)
            outs[:, j] = [float(v) for v in vals]
        outs = [o.reshape(shape) for o in outs]
    if not shape:
        return tuple(float(o) for o in outs)
    return tuple(outs)


# ---------------------------------------------------------------------------
# Quasi-steady thin-airfoil theory of a moving section (Theodorsen with C(k) = 1)


@dataclass(frozen=True)
class SectionGeometry:
    """Chordwise layout of a blade section.

    Positions are fractions of the chord aft of the leading edge [-]: 0 is the
    leading edge, 0.25 the quarter chord, 1 the trailing edge.

    Attributes
    ----------
    chord : float [m]
    elastic_axis : float [-]
        Elastic (and feathering) axis: the reference point of the section's
        kinematics, about which the pitching moment is returned.
    aerodynamic_center : float [-]
        Point where the table's lift and drag act and about which its c_m is given.
    """

    chord: float
    elastic_axis: float = 0.25
    aerodynamic_center: float = 0.25

    def __post_init__(self):
        if not (np.isfinite(self.chord) and self.chord > 0):
            raise ValueError(f"chord must be > 0 m, got {self.chord!r}")
        for name in ("elastic_axis", "aerodynamic_center"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be in [0, 1] (fraction of the chord aft of "
                                 f"the leading edge), got {value!r}")

    @classmethod
    def from_config(cls, config) -> SectionGeometry:
        """The main-rotor blade section of a ``HelicopterConfig``."""
        return cls(chord=config.rotor.chord, elastic_axis=config.blade.elastic_axis,
                   aerodynamic_center=config.blade.aerodynamic_center)

    def ahead_of_elastic_axis(self, x):
        """Distance [m] by which the chord point ``x`` [-] lies ahead of the elastic axis."""
        return (self.elastic_axis - x) * self.chord


@dataclass(frozen=True)
class SectionLoads:
    """Quasi-steady loads per unit span of a section, in its own plane.

    Forces are components along the section's lead (``e_t``) and normal (``e_n``)
    directions [N/m]; moments are about the elastic axis, nose up [N m/m]. The
    acceleration (apparent-mass) terms are not here: they belong to the mass matrix
    (:func:`add_section_aerodynamics`).

    Attributes
    ----------
    f_t, f_n, moment :
        Totals of the two parts below.
    circulatory : tuple (f_t, f_n, moment)
        Table lift, drag and moment at the aerodynamic centre, at the angle of attack
        ``alpha``.
    pitch_rate : tuple (f_t, f_n, moment)
        The non-circulatory pitch-rate force (zero when switched off).
    alpha : [rad]
        Circulatory angle of attack (at the three-quarter chord of the flow, or at the
        aerodynamic centre when ``three_quarter_chord`` is off).
    mach : [-]
        Mach number of the velocity at the aerodynamic centre.
    collocation : [-]
        The flow's three-quarter-chord point, fraction of the chord aft of the geometric
        leading edge (0.75 in normal flow, 0.25 in reverse flow, smoothly blended).
    f_r : [N/m]
        Radial (spanwise, outward) drag of the yawed flow (:func:`yawed_flow_drag`);
        0 without a radial velocity.
    """

    f_t: object
    f_n: object
    moment: object
    circulatory: tuple
    pitch_rate: tuple
    alpha: object
    mach: object
    collocation: object
    f_r: object = 0.0


def chord_point_velocity(u_t, u_p, theta, theta_dot, offset):
    """Velocity (u_t, u_p) [m/s] of the chord point ``offset`` [m] ahead of a reference point.

    The chord is a rigid line rotating at ``theta_dot`` about the span axis, so a point
    ``offset`` ahead moves relative to the reference point by ``offset * theta_dot``
    along the chord normal (-sin theta, cos theta) in the (lead, normal) plane.
    """
    return (u_t - offset * theta_dot * ca.sin(theta),
            u_p + offset * theta_dot * ca.cos(theta))


def collocation_point(u_t, blend_speed: float):
    """The flow's three-quarter chord, fraction of the chord aft of the leading edge [-].

    Thin-airfoil theory places the downwash that sets the circulation (the Kutta
    condition's collocation point) and the non-circulatory pitch-rate force at the
    three-quarter chord measured from the edge the flow meets first. In reverse flow
    (``u_t < 0``) the geometric trailing edge leads, so that point is the geometric
    quarter chord. The switch is blended by the smooth sign ``tanh(u_t / blend_speed)``
    (an assumption: the width is a configuration value,
    ``rotor.aerodynamics.reverse_flow_blend_speed``), so the model stays differentiable
    and periodic in azimuth; beyond a few widths the point is at 3/4 (or 1/4) to
    round-off (``1 - tanh(5) = 9e-5``, ``1 - tanh(15) = 2e-13``).
    """
    return 0.5 + 0.25 * ca.tanh(u_t / blend_speed)


def quasi_steady_section_loads(u_t, u_p, theta, theta_dot, geometry: SectionGeometry,
                               density, speed_of_sound, airfoil, terms=None,
                               u_r=None) -> SectionLoads:
    """Velocity-dependent quasi-steady loads of a moving section (Theodorsen, C(k) = 1).

    Parameters
    ----------
    u_t, u_p : CasADi expression or DM [m/s]
        Velocity of the section's elastic-axis point relative to the air along the
        lead direction e_t and the normal e_n (sign conventions of
        :func:`blade_element_loads`).
    theta : [rad]
        Section pitch, nose up, from e_t towards e_n.
    theta_dot : [rad/s]
        The section's inertial rotation rate about its span axis (nose up).
    geometry : SectionGeometry
    density, speed_of_sound : [kg/m^3], [m/s]
    airfoil :
        Table as in :func:`blade_element_loads`.
    terms : AerodynamicsConfig, optional
        Which terms to include (``symrotor.params.AerodynamicsConfig``; default all).
    u_r : CasADi expression, optional [m/s]
        Velocity relative to the air along the span (outward); with
        ``terms.yawed_flow_drag`` the drag acts along the whole relative velocity
        (:func:`yawed_flow_drag`) and ``SectionLoads.f_r`` is its radial force.

    Returns
    -------
    SectionLoads

    Notes
    -----
    Circulatory part (quasi-steady Theodorsen, NACA Report 496, with C(k) = 1): the
    angle of attack is taken from the relative velocity at the flow's three-quarter
    chord, ``alpha = theta - atan2(u_p,3/4, u_t,3/4)``; for small angles this is
    Theodorsen's ``(h_dot + U theta + b (1/2 - a) theta_dot) / U``, but it stays bounded
    as U -> 0. The table's c_l, c_d, c_m at that angle act at the aerodynamic centre,
    with speed, Mach number and the lift and drag directions from the velocity there,
    so the pitch rate changes the angle but tilts no force (no false in-plane force,
    undistorted induced and profile power).

    Non-circulatory pitch-rate part: the force ``pi rho b^2 U theta_dot`` normal to the
    chord at the flow's three-quarter chord (b = c/2, U = u_t), which is Theodorsen's
    ``pi rho b^2 U theta_dot`` lift together with his pitch-damping moment
    ``-pi rho b^3 (1/2 - a) U theta_dot`` about the elastic axis; for an elastic axis at
    the quarter chord that moment is ``-(pi/8) rho c^3 U theta_dot``, independent of
    C(k). In reverse flow (U < 0) the point moves to the geometric quarter chord, so
    with U's sign the term remains dissipative (:func:`collocation_point`).

    Left out by quasi-steady theory: the lift deficiency C(k) (the returning and shed
    wake: circulation follows the motion instantly), Greenberg's pulsating-stream term
    ``pi rho b^2 U_dot theta`` (the free-stream variation enters only through the
    instantaneous U of the circulatory part), dynamic stall and compressibility in the
    non-circulatory terms.
    """
    from .params import AerodynamicsConfig

    terms = AerodynamicsConfig() if terms is None else terms
    chord = geometry.chord
    x_col = collocation_point(u_t, terms.reverse_flow_blend_speed)
    ut_ac, up_ac = chord_point_velocity(
        u_t, u_p, theta, theta_dot, geometry.ahead_of_elastic_axis(geometry.aerodynamic_center))
    if terms.three_quarter_chord:
        ut_col, up_col = chord_point_velocity(u_t, u_p, theta, theta_dot,
                                              geometry.ahead_of_elastic_axis(x_col))
        alpha = _wrapped_angle_of_attack(ut_col, up_col, theta)
    else:
        alpha = _wrapped_angle_of_attack(ut_ac, up_ac, theta)
    yawed = u_r if terms.yawed_flow_drag else None
    f_t, f_n, m_ac, f_r = _strip_loads(ut_ac, up_ac, alpha, chord, density, speed_of_sound,
                                       airfoil, yawed)
    cos_t, sin_t = ca.cos(theta), ca.sin(theta)
    # moment about the elastic axis of a force at a chord point `offset` ahead of it
    arm_ac = geometry.ahead_of_elastic_axis(geometry.aerodynamic_center)
    circulatory = (f_t, f_n, m_ac + arm_ac * (f_n * cos_t - f_t * sin_t))
    if terms.pitch_damping:
        normal_force = np.pi * density * (0.5 * chord)**2 * ut_ac * theta_dot
        pitch_rate = (-normal_force * sin_t, normal_force * cos_t,
                      geometry.ahead_of_elastic_axis(x_col) * normal_force)
    else:
        pitch_rate = (0.0, 0.0, 0.0)
    total = tuple(c + p for c, p in zip(circulatory, pitch_rate, strict=True))
    mach = ca.sqrt(ut_ac**2 + up_ac**2 + VELOCITY_EPSILON**2) / speed_of_sound
    return SectionLoads(f_t=total[0], f_n=total[1], moment=total[2], circulatory=circulatory,
                        pitch_rate=pitch_rate, alpha=alpha, mach=mach, collocation=x_col,
                        f_r=f_r)


def apparent_mass(geometry: SectionGeometry, density: float) -> tuple[float, float, float]:
    """Theodorsen's non-circulatory inertia of the air per unit span.

    Returns
    -------
    mass : float [kg/m]
        ``pi rho b^2``, moving with the mid-chord point normal to the chord.
    offset : float [m]
        Position of the mid-chord ahead of the elastic axis (``a b`` in Theodorsen's
        notation).
    inertia : float [kg m]
        ``pi rho b^4 / 8`` about the mid-chord.

    Notes
    -----
    Acting on the accelerations, these give exactly the acceleration terms of
    Theodorsen's non-circulatory loads, ``pi rho b^2 (h_ddot - b a theta_ddot)`` and
    ``-pi rho b^2 (b^2 (1/8 + a^2) theta_ddot - a b h_ddot)`` about the elastic axis.
    """
    b = 0.5 * geometry.chord
    return (np.pi * density * b**2, geometry.ahead_of_elastic_axis(0.5),
            np.pi * density * b**4 / 8.0)


@dataclass(frozen=True)
class SectionContribution:
    """What one aerodynamic section adds to a :class:`symrotor.lagrange.Lagrangian`.

    The velocity-dependent loads are already added to the Lagrangian's generalized
    forces (virtual power). The apparent-mass terms are linear in the accelerations
    ``wdot`` of the Lagrangian's speeds: ``mass`` enters the mass matrix
    (``M wdot = rhs``), and the air's force and moment on the section are
    ``force_rate @ wdot`` and ``moment_rate @ wdot``.

    Attributes
    ----------
    loads : SectionLoads
        Per unit span (not multiplied by the weight).
    force, moment : SX (3,) [N], [N m]
        Velocity-dependent force on the section and its moment about the elastic-axis
        point, in the Lagrangian's axes, multiplied by the quadrature weight.
    mass : SX (n_w, n_w)
        Apparent-mass matrix contribution (weighted); zeros when switched off.
    force_rate, moment_rate : SX (3, n_w)
        Apparent-mass force and moment (about the elastic-axis point) per unit ``wdot``.
    induced_power, profile_power : SX [W]
        The power the velocity-dependent loads take from the section's motion, split by
        the energy method of docs/performance.md (weighted): ``-F . v_air`` (the load
        times the induced velocity of the air) and ``-(F . v_rel + m theta_dot)`` (drag
        times the speed relative to the air, with the small work of the moment and of
        the pitch-rate force on the pitch motion).
    """

    loads: SectionLoads
    force: ca.SX
    moment: ca.SX
    mass: ca.SX
    force_rate: ca.SX
    moment_rate: ca.SX
    induced_power: ca.SX = 0.0
    profile_power: ca.SX = 0.0


def section_pitch_rate(lagrangian, section) -> ca.SX:
    """The section's inertial rotation rate about its deformed span axis [rad/s], nose up.

    By definition ``(d chord / dt) . chord_normal``. With ``chord = cos(theta) lead +
    sin(theta) normal`` and ``chord_normal = -sin(theta) lead + cos(theta) normal``
    (``SectionPoint``'s convention) and (lead, normal) orthonormal, so that
    ``(d lead / dt) . lead = (d normal / dt) . normal = 0`` and ``(d normal / dt) . lead
    = -(d lead / dt) . normal``, it is ``theta_dot + (d lead / dt) . normal``: the pitch
    rate plus the frame's rotation rate about the span. That form does not differentiate
    the pitch rotation (the expression of the definition took a third of a rotor
    station's graph); tests/unit/test_section_contribution.py checks both agree.

    Parameters
    ----------
    lagrangian : symrotor.lagrange.Lagrangian
        Its kinematics give the rates (``inertial_rate``, ``rate_in_body_axes``).
    section : symrotor.kinematics.SectionPoint
    """
    return lagrangian.rate_in_body_axes(section.pitch) \
        + ca.dot(lagrangian.inertial_rate(section.lead), section.normal)


def _symmetric_outer(scaled_row, row):
    """``scaled_row' row`` for a row ``scaled_row`` proportional to ``row`` (so the product
    is symmetric): the upper triangle computed, the lower one the same expressions."""
    full = ca.mtimes(scaled_row.T, row)
    return ca.triu(full) + ca.triu(full, False).T


def add_section_aerodynamics(lagrangian, section, air_velocity, geometry: SectionGeometry,
                             density, speed_of_sound, airfoil, terms=None,
                             weight=1.0) -> SectionContribution:
    """Add one section's quasi-steady aerodynamics to a Lagrangian (virtual power).

    Parameters
    ----------
    lagrangian : symrotor.lagrange.Lagrangian
        Its kinematics give the section's velocities and rotation rate.
    section : symrotor.kinematics.SectionPoint
        Elastic-axis point and the deformed section frame (``position``, ``span``,
        ``lead``, ``normal``, ``chord``, ``chord_normal``, ``pitch``).
    air_velocity : SX (3,) [m/s]
        Velocity of the air at the section (e.g. induced inflow), same axes.
    geometry, density, speed_of_sound, airfoil, terms :
        As in :func:`quasi_steady_section_loads`.
    weight : float or SX [m]
        Span length the section stands for (quadrature weight).

    Returns
    -------
    SectionContribution

    Notes
    -----
    The section's pitch rate is its inertial rotation rate about the deformed span
    axis, ``(d chord / dt) . chord_normal`` (:func:`section_pitch_rate`), from the
    Lagrangian's kinematics: it includes the root pitch rate of the azimuth-dependent
    controls, the elastic torsion rate, the rotation of the span axis by flap slope and
    precone (the shaft rate's component along the span) and the body rates. The forces act at the
    elastic-axis point together with their moment about it, which is the virtual
    power of forces applied at their chord points. Apparent mass
    (:func:`apparent_mass`): the air's force ``-m_a a_n`` at the mid-chord, with a_n the
    part of the mid-chord point's normal acceleration that is linear in the
    coordinates' accelerations ``qddot`` (Theodorsen's h_ddot and theta_ddot terms;
    the convective part, e.g. of the blade's rotation, is left out with the other
    velocity products of the non-circulatory flow). The accelerations include those of
    a free body carrying the section (the fuselage's): its rows of the mass matrix carry
    the reaction of the air's force at the hub, which Newton's third law requires of the
    hub loads. And the couple ``-I_a theta_ddot``.
    """
    from .params import AerodynamicsConfig

    terms = AerodynamicsConfig() if terms is None else terms
    lag = lagrangian
    vel = lag.velocity(section.position)
    v_rel = vel - air_velocity
    theta_dot = section_pitch_rate(lag, section)
    loads = quasi_steady_section_loads(ca.dot(v_rel, section.lead),
                                       ca.dot(v_rel, section.normal), section.pitch,
                                       theta_dot, geometry, density, speed_of_sound,
                                       airfoil, terms, u_r=ca.dot(v_rel, section.span))
    # the radial (yawed-flow) drag acts at the elastic axis: its moment arm along the
    # chord to the aerodynamic centre would turn it about the flap and lag axes only
    local = loads.f_t * section.lead + loads.f_n * section.normal
    if terms.yawed_flow_drag:
        local = local + loads.f_r * section.span
    force = weight * local
    lag.add_force(vel, force)
    lag.add_moment(theta_dot, weight * loads.moment)
    n_w = lag.speeds.numel()
    mass, force_rate, moment_rate = ca.SX(n_w, n_w), ca.SX(3, n_w), ca.SX(3, n_w)
    if terms.apparent_mass:
        m_a, offset, i_a = apparent_mass(geometry, density)
        # normal velocity of the mid-chord point: n . v_EA + offset theta_dot (rigid
        # chord), so its speed Jacobian is a reverse product of the velocity already formed
        j_pitch = ca.jacobian(theta_dot, lag.speeds)
        j_n = ca.jtimes(vel, lag.speeds, section.chord_normal, True).T + offset * j_pitch
        # all speeds, the free body's (fuselage) too: the air's force on the section
        # reacts on the hub, so the fuselage rows must carry it (Newton's third law;
        # the symmetric mass matrix m_a J^T J is the virtual power of -m_a a_n)
        # Each term is a scaled outer product: the scale goes on one factor (n_w
        # products instead of n_w^2), the matrix's lower triangle reuses the upper
        # one's expressions, and arm x (f j_k) is formed as (arm x f) j_k.
        mass = (_symmetric_outer((weight * m_a) * j_n, j_n)
                + _symmetric_outer((weight * i_a) * j_pitch, j_pitch))
        normal_force = (-weight * m_a) * section.chord_normal
        force_rate = ca.mtimes(normal_force, j_n)
        moment_rate = ca.mtimes(cross(offset * section.chord, normal_force), j_n) \
            - ca.mtimes((weight * i_a) * section.span, j_pitch)
    return SectionContribution(loads=loads, force=force, moment=weight * loads.moment
                               * section.span, mass=mass, force_rate=force_rate,
                               moment_rate=moment_rate,
                               induced_power=-ca.dot(force, air_velocity),
                               profile_power=-(ca.dot(force, v_rel)
                                               + weight * loads.moment * theta_dot))
