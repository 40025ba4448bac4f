"""Validation of the shipped NACA 23012-like table and its CasADi interpolants.

References, each independent of the code under test:

- Leishman & Beddoes (1989), Table 1 (NACA 0012), in tests/validation/data/: their
  static Kirchhoff model, evaluated here from the published formula and numbers, for the
  separation onset, the maximum lift against Mach and the published static-stall normal
  force C_N1 (see the data file's header for the source and its precision);
- closed forms: the Prandtl-Glauert lift slope 6.11 / sqrt(1 - M^2) (Padfield's 23012
  value) with the Kirchhoff factor, Padfield's drag fit, Lock's drag-rise law about the
  23012's drag-divergence Mach number, the flat plate at large angles;
- the documented generating procedure (scripts/make_airfoil_tables.py) with the error
  bound of periodic spline interpolation on a uniform grid (Favard's constants; the
  interpolant is quintic in alpha), and the mean value theorem for the continuity
  checks, on the interpolant and on the procedure's own blend points.

No tabulated NACA 23012 static lift curve through stall was available for this test (see
the README); the stall parameters are the NACA 0012's, and the comparison is with them.
Each tolerance is derived where it is used.
"""

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from symrotor.physics.airfoil import load_airfoil

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "make_airfoil_tables.py"
DATA = Path(__file__).resolve().parent / "data" / "leishman_beddoes_1989_naca0012.csv"
H_ALPHA = np.radians(0.5)  # [rad] alpha spacing of the shipped table
ALPHA0 = np.radians(-1.2)  # [rad] NACA 23012 zero-lift angle (Abbott & von Doenhoff)
LIFT_SLOPE = 6.11  # [1/rad] Padfield's NACA 23012 lift slope
EPS = np.radians(1.0)  # [rad] smoothing of |x| in the procedure (its docstring)
M_DD = 0.69  # NACA 23012 drag-divergence Mach number (Becker 1941, the script's source)


def published_rows():
    """Leishman & Beddoes' Table 1 rows (dicts of floats) used by the table (M <= 0.75)."""
    with open(DATA, encoding="utf-8") as fh:
        rows = [{k: float(v) for k, v in row.items()}
                for row in csv.DictReader(line for line in fh if not line.startswith("#"))]
    return [row for row in rows if row["mach"] <= 0.75]


def kirchhoff(f):
    return 0.25 * (1.0 + np.sqrt(f)) ** 2


def beta(mach):
    """Prandtl-Glauert factor of the procedure (its softplus cap at 0.9 is 4e-5 at M 0.7)."""
    mach_e = 0.9 - 0.02 * np.logaddexp(0.0, (0.9 - mach) / 0.02)
    return np.sqrt(1.0 - mach_e ** 2)


def leishman_beddoes_cl(alpha, mach, row):
    """Their static Kirchhoff lift, from the published formula, with the 23012's slope.

    f = 1 - 0.3 exp((s - s_1) / S1) below s_1, 0.04 + 0.66 exp((s_1 - s) / S2) above,
    in the procedure's smooth coordinates s = sqrt(x^2 + e^2), s_1 = sqrt(a1^2 + e^2)
    (f = 0.7 at |x| = a1, as theirs), without the blend of the two branches; normal force
    scaled by K(f), leading-edge suction by sqrt f.
    """
    x = alpha - ALPHA0
    a1, s1, s2 = (np.radians(row[k]) for k in ("alpha1_deg", "S1_deg", "S2_deg"))
    s, s_1 = np.sqrt(x ** 2 + EPS ** 2), np.sqrt(a1 ** 2 + EPS ** 2)
    f = np.where(s <= s_1, 1 - 0.3 * np.exp((s - s_1) / s1),
                 0.04 + 0.66 * np.exp((s_1 - s) / s2))
    cl_a = LIFT_SLOPE / beta(mach) * x
    return cl_a * (kirchhoff(f) * np.cos(alpha) ** 2 + np.sqrt(f) * np.sin(alpha) ** 2), f


def first_maximum(alpha, values):
    """(value, alpha) of the first local maximum of ``values`` for alpha > zero lift."""
    rising = np.diff(values) > 0
    start = np.searchsorted(alpha, ALPHA0)
    k = start + np.argmax(rising[start:-1] & ~rising[start + 1:]) + 1
    return values[k], alpha[k]


@pytest.fixture(scope="module")
def table():
    return load_airfoil("naca23012")


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("make_airfoil_tables", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sixth_derivative_max(script, mach, alpha):
    """max|f^(6)| of the procedure's (cl, cd, cm) over ``alpha`` at ``mach``.

    A sixth central difference with step h/8: its own error is O((h/8)^2 f^(8)), about
    (h/8)^2 / S^2 ~ 1e-3 relative for the narrowest feature of the procedure (the stall
    scale S ~ 2 deg), so a factor 1.1 covers it; its round-off, 64 u |f| / (h/8)^6 ~ 1e4,
    adds at most 1e-11 to a bound (times the factor 61/46080 h^6 = 6e-16 below).
    """
    step = H_ALPHA / 8
    f = [np.array(script.section_coefficients(alpha + j * step, mach)) for j in range(-3, 4)]
    weights = (1, -6, 15, -20, 15, -6, 1)
    sixth = sum(w * v for w, v in zip(weights, f, strict=True)) / step ** 6
    return 1.1 * np.abs(sixth).max(axis=1), f[3]


# Error of periodic spline interpolation of odd degree r - 1 with nodes at the knots of a
# uniform grid of spacing h: |f - s| <= K_r (h / pi)^r max|f^(r)| and |f' - s'| <=
# K_(r-1) (h / pi)^(r-1) max|f^(r)|, with Favard's constants K_r (for the cubic, r = 4,
# these are Hall & Meyer's 5/384 and 1/24, J. Approx. Theory 16 (1976) 105-122). The
# interpolant is quintic in alpha, r = 6: K_6 / pi^6 = 61/46080, K_5 / pi^5 = 1/240.
VALUE_FACTOR = 61 / 46080
SLOPE_FACTOR = 1 / 240


def spline_bound(script, mach, alpha):
    """(61/46080) h^6 max|f^(6)| for cl, cd, cm along alpha at a Mach node.

    The bound holds for periodic quintic spline interpolation of a periodic function,
    with the maximum over the whole period (``alpha`` must cover it); at a Mach node the
    tensor spline is the 1-D alpha spline of that column.
    """
    f6, values = sixth_derivative_max(script, mach, alpha)
    return VALUE_FACTOR * H_ALPHA ** 6 * f6, values


# The influence of a quintic-spline datum decays by this factor per knot: the modulus of
# the root inside the unit circle nearest to it of the quintic's Euler-Frobenius
# polynomial z^4 + 26 z^3 + 66 z^2 + 26 z + 1, 0.4306 (the cubic's z^2 + 4 z + 1: 2 - sqrt 3).
DECAY = float(max(abs(r) for r in np.roots([1, 26, 66, 26, 1]) if abs(r) < 1))


def local_spline_bound(script, mach, lo, hi, window_deg=10.0, order=0):
    """Spline error bound on [lo, hi] [rad] from the procedure near it, at a Mach node.

    The error of quintic spline interpolation at a point is set by f^(6) within a few
    knots: the contribution of data k knots away decays like DECAY^k. So: the bound with
    max|f^(6)| over [lo, hi] +- ``window_deg`` plus the global bound times the decay over
    the window (20 knots: 5e-8). ``order`` 0 is the value bound (61/46080 h^6), 1 the
    slope bound (h^5 / 240).
    """
    w = np.radians(window_deg)
    near = np.linspace(lo - w, hi + w, 4001)
    f6_near = sixth_derivative_max(script, mach, near)[0]
    f6_all = sixth_derivative_max(script, mach, np.linspace(-np.pi, np.pi, 14401))[0]
    factor = VALUE_FACTOR * H_ALPHA ** 6 if order == 0 else SLOPE_FACTOR * H_ALPHA ** 5
    return factor * (f6_near + f6_all * DECAY ** (w / H_ALPHA))


def test_script_regenerates_the_shipped_table(table, script, tmp_path):
    # Same procedure, same numpy: equal to round-off; 1e-12 allows last-ulp differences
    # of the transcendental functions between numpy builds (values are O(1)).
    fresh = script.build_table()
    for key in ("alpha", "mach", "cl", "cd", "cm"):
        np.testing.assert_allclose(getattr(fresh, key), getattr(table, key), rtol=0, atol=1e-12)
    assert fresh.description == table.description
    assert fresh.metadata["parameters"] == table.metadata["parameters"]
    assert script.main(["--out", str(tmp_path / "t.npz")]) == 0
    again = load_airfoil(tmp_path / "t.npz")
    np.testing.assert_array_equal(again.cl, fresh.cl)


def test_script_uses_the_published_separation_parameters(script):
    # The generator's Leishman-Beddoes rows are the data file's (M = 0.3 ... 0.75).
    rows = published_rows()
    used = script.PARAMETERS["separation_table"]
    assert used["mach"] == [row["mach"] for row in rows]
    for key in ("alpha1_deg", "S1_deg", "S2_deg", "K1"):
        assert used[key] == [row[key] for row in rows], key


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.5, 0.6125, 0.7, 0.75, 0.9])
def test_interpolant_follows_the_procedure_within_the_spline_error(table, script, mach):
    assert np.any(np.isclose(table.mach, mach, rtol=0, atol=1e-12))  # a Mach node
    alpha = np.linspace(-np.pi, np.pi, 14401)
    bound, exact = spline_bound(script, mach, alpha)
    spline = table.evaluate(alpha, mach)
    for j, name in enumerate(("cl", "cd", "cm")):
        err = np.abs(spline[j] - exact[j]).max()
        assert err <= bound[j], f"{name} at M={mach}: {err:.3g} > {bound[j]:.3g}"


@pytest.fixture(scope="module")
def with_derivatives(table):
    """(alpha [n], mach) -> [cl, cd, cm, and their d/dalpha, d2/dalpha2, d3/dalpha3] of
    the interpolant."""
    import casadi as ca

    f = table.interpolants().coefficients
    a, m = ca.SX.sym("a"), ca.SX.sym("m")
    outs = f(a, m)
    d1 = [ca.jacobian(o, a) for o in outs]
    d2 = [ca.jacobian(g, a) for g in d1]
    d3 = [ca.jacobian(g, a) for g in d2]
    fun = ca.Function("f", [a, m], [*outs, *d1, *d2, *d3])

    def evaluate(alpha, mach):
        res = fun.map(alpha.size, "serial")(alpha[None, :], np.full((1, alpha.size), mach))
        return [np.asarray(r).ravel() for r in res]

    return evaluate


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.62, 0.73])
def test_values_and_slopes_continuous_everywhere_including_the_wrap(table, with_derivatives,
                                                                     mach):
    """Mean value theorem on a fine grid of spacing d (including the step across +-pi).

    Along alpha the tensor spline is a quintic spline, so f'' is a cubic between knots;
    M2 = max|f''| over the fine grid plus d max|f'''| there (by AD) bounds |f''| between
    the grid points up to O(d^2 max|f''''|), below 1e-6 of M2 at this d.
    Then |f'(x+d) - f'(x)| <= d M2 and |f(x+d) - f(x)| <= d (max(|f'(x)|, |f'(x+d)|)
    + d M2). A jump of size J in f (or f') at resolution d = 2.5e-4 rad would need
    J <= ~d * 20 (or d * M2) to pass.
    """
    d = 2.5e-4
    # the fine grid runs from -pi + d/2 to pi - d/2, then wraps: the last step crosses pi
    alpha = np.arange(-np.pi + d / 2, np.pi, d)
    alpha = np.append(alpha, alpha[0] + 2 * np.pi)  # the neighbour across the wrap
    vals = with_derivatives(alpha, mach)
    m2 = [np.abs(f2).max() + d * np.abs(f3).max() for f2, f3 in zip(vals[6:9], vals[9:],
                                                                      strict=True)]
    vals[:6] = [np.append(v[:-1], v[0]) for v in vals[:6]]  # f(x + 2 pi) = f(x) (periodic)
    for j, name in enumerate(("cl", "cd", "cm")):
        v, s = vals[j], vals[3 + j]
        # round-off of the spline evaluation, 1e-12, allowed on top of the bounds
        assert np.all(np.abs(np.diff(s)) <= d * m2[j] + 1e-12), f"{name}' jumps"
        slope_bound = d * (np.maximum(np.abs(s[:-1]), np.abs(s[1:])) + d * m2[j])
        assert np.all(np.abs(np.diff(v)) <= slope_bound + 1e-12), f"{name} jumps"


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.5, 0.7, 0.75, 0.9])
def test_procedure_is_continuous_with_its_slope_at_every_blend_point(script, mach):
    """Value and slope of the generating procedure across each blend point and +-pi.

    Blend points (in |x|, x = alpha - a0): the two separation-point branches meet over
    [s_1 - d, s_1 + d], the flat plate takes over on [s_b, s_b + D]; both signs of x, and
    the wrap at +-pi. At each point p, with e = 1e-6 rad: one-sided central differences
    (step e/10) just left and right of p must agree within 2e M2 (mean value theorem;
    M2 = the largest |f''| over p +- 1 deg, by second differences with step 0.01 deg)
    plus their rounding, 4 u |f| / (e/10) with u = 2.2e-16 (1e-8); the values within
    2e (|f'| + e M2). A kink of the smooth step or an end not matching would leave a slope
    jump of order 0.1-1 /rad here.
    """
    p = script.PARAMETERS
    a1, s2 = (np.radians(script.separation_parameter(k, mach)) for k in ("alpha1_deg",
                                                                           "S2_deg"))
    s_1 = np.sqrt(a1 ** 2 + EPS ** 2)
    half = max(p["separation_blend_S2"] * s2, np.radians(p["separation_blend_min_deg"]))
    s_b = s_1 + p["flat_plate_start_S2"] * s2
    blend_s = [s_1 - half, s_1 + half, s_b, s_b + np.radians(p["flat_plate_blend_deg"])]
    points = [ALPHA0 + sign * np.sqrt(s ** 2 - EPS ** 2) for s in blend_s for sign in (1, -1)]
    points.append(np.pi)  # the wrap: pi - e against -pi + e, 2 e apart across it
    e, h = 1e-6, 1e-7

    def f(alpha):
        return np.array(script.section_coefficients(np.asarray(alpha, float), mach))

    def slope(alpha):
        return (f(alpha + h) - f(alpha - h)) / (2 * h)

    for point in points:
        window = point + np.radians(np.linspace(-1, 1, 201))
        m2 = np.abs(np.diff(f(window), 2, axis=1)).max(axis=1) / np.radians(0.01) ** 2
        left, right = point - e, point + e
        if point == np.pi:
            right = -np.pi + e
        rounding = 4 * 2.2e-16 * (np.abs(f(left)) + 1) / h
        assert np.all(np.abs(slope(right) - slope(left)) <= 2 * e * m2 + rounding), point
        assert np.all(np.abs(f(right) - f(left))
                      <= 2 * e * (np.abs(slope(left)) + e * m2) + 1e-12), point


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.45, 0.75])
def test_periodic_wrap_of_values_and_slopes(table, mach):
    # -pi and pi are the same point of a periodic spline (alpha knots repeat with period
    # 2 pi, coefficients with the period of the grid): the two evaluations use the same
    # coefficients on knot spans 2 pi apart, so they differ by the round-off of the
    # de Boor recursion on O(1) data (~1e-15) for values and that divided by the knot
    # spacing (0.0087 rad) for slopes (~1e-13). Hence 1e-12 and 1e-10.
    ends = np.array([-np.pi, np.pi])
    for v in table.evaluate(ends, mach):
        assert abs(v[0] - v[1]) <= 1e-12
    for s in table.slopes(ends, mach):
        assert abs(s[0] - s[1]) <= 1e-10
    # and just past the ends (round-off of atan2) the functions do not fall to zero
    cl, cd, cm = table.evaluate(np.array([-np.pi - 1e-9, np.pi + 1e-9]), mach)
    assert cd.min() > 0.007


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.5, 0.7])
def test_attached_lift_slope_is_prandtl_glauert_with_the_kirchhoff_factor(table, script, mach):
    """Slope at zero lift = (6.11 / beta) (K(f0) cos^2 a0 + sqrt(f0) sin^2 a0).

    f0 is Leishman & Beddoes' separation point at zero lift from the published row
    (M < 0.3 uses the M = 0.3 row, as the procedure holds it): f0 = 1 - 0.3 exp((e -
    s_1)/S1), the procedure's smooth |x| being e there and s_1 = sqrt(a1^2 + e^2); the
    derivatives of K(f) and of the trigonometric factors multiply c_l,a = 0 at zero lift.
    The Kirchhoff factor is within 0.2 % of 1 at M <= 0.3 and 5.4 % below it at M = 0.7
    (their fit separates a little at zero lift already at high Mach). Tolerance: the
    slope error of quintic spline interpolation (``local_spline_bound``).
    """
    rows = {row["mach"]: row for row in published_rows()}
    row = rows[max(mach, 0.3)]
    a1, s1 = np.radians(row["alpha1_deg"]), np.radians(row["S1_deg"])
    f0 = 1 - 0.3 * np.exp((EPS - np.sqrt(a1 ** 2 + EPS ** 2)) / s1)
    reference = LIFT_SLOPE / beta(mach) * (kirchhoff(f0) * np.cos(ALPHA0) ** 2
                                            + np.sqrt(f0) * np.sin(ALPHA0) ** 2)
    bound = local_spline_bound(script, mach, ALPHA0, ALPHA0, order=1)[0]
    slope = table.slopes(ALPHA0, mach)[0]
    assert abs(slope - reference) <= bound, (slope, reference, bound)


@pytest.mark.parametrize(("mach", "alpha_max_deg"), [(0.0, 5.0), (0.3, 5.0), (0.5, 3.0)])
def test_attached_drag_is_padfields_fit(table, script, mach, alpha_max_deg):
    # Padfield: c_d = 0.0074 + 0.00961 a + 0.29395 a^2, made even by |a| smoothed as
    # sqrt(a^2 + e^2), e = 1 deg: the table exceeds the even fit by
    # 0.00961 (sqrt(a^2 + e^2) - |a|) in [0, 0.00961 e] = [0, 1.68e-4]. On top: the
    # separation drag of the Kirchhoff flow, c_l,a sin a cos a (1 - sqrt f)^2 / 4, bounded
    # here from the published row (f_1 branch, |x| below alpha1 in this range; a few 1e-6
    # at most), and the spline error, whose local bound (5 deg window: 10 knots to the
    # stall, decay 2e-6) is set by the smoothed |a|.
    eps = np.radians(1.0)
    alpha = np.radians(np.linspace(-alpha_max_deg, alpha_max_deg, 241))
    row = {r["mach"]: r for r in published_rows()}[max(mach, 0.3)]
    a1, s1 = np.radians(row["alpha1_deg"]), np.radians(row["S1_deg"])
    x = alpha - ALPHA0
    f = 1 - 0.3 * np.exp((np.sqrt(x ** 2 + eps ** 2) - np.sqrt(a1 ** 2 + eps ** 2)) / s1)
    separation = np.abs(LIFT_SLOPE / beta(mach) * x * np.sin(alpha) * np.cos(alpha)
                        * (1 - np.sqrt(f)) ** 2 / 4).max()
    tol = separation + local_spline_bound(script, mach, alpha[0], alpha[-1], window_deg=5.0)[1]
    cd = table.evaluate(alpha, mach)[1]
    fit_even = 0.0074 + 0.00961 * np.abs(alpha) + 0.29395 * alpha ** 2
    excess = cd - fit_even
    assert np.all(excess >= -tol) and np.all(excess <= 0.00961 * eps + tol)
    smoothed = 0.0074 + 0.00961 * np.sqrt(alpha ** 2 + eps ** 2) + 0.29395 * alpha ** 2
    np.testing.assert_allclose(cd, smoothed, atol=tol)


def test_drag_divergence_at_the_23012_drag_divergence_mach_number(table):
    # Lock's law 20 (M_e - M_c)^4 above M_c, M_c = M_dd - (0.1/80)^(1/3), so that
    # d c_d / dM = 0.1 at M_dd = 0.69. At alpha = 0 the separation drag vanishes (sin a =
    # 0) and the rest of c_d does not depend on Mach: the rise over M = 0.5 is Lock's law.
    # Mach nodes: the spline reproduces the data (1e-9 covers its round-off).
    m_c = M_DD - (0.1 / 80) ** (1 / 3)
    machs = np.array([0.5, 0.6, 0.7, 0.75, 0.8, 0.9, 1.0])
    mach_e = 0.9 - 0.02 * np.logaddexp(0.0, (0.9 - machs) / 0.02)
    cd0 = table.evaluate(np.zeros(machs.size), machs)[1]
    np.testing.assert_allclose(cd0 - cd0[0], 20 * np.maximum(mach_e - m_c, 0) ** 4, atol=1e-9)
    # the slope at M_dd (between nodes 0.6875 and 0.7): the not-a-knot spline's derivative
    # error is about h^3 / 24 max|f''''| = 0.0125^3 / 24 * 480 = 4e-5; hence 1e-4.
    import casadi as ca

    m = ca.SX.sym("m")
    dcd = ca.Function("dcd", [m], [ca.jacobian(table.interpolants().cd(0.0, m), m)])
    assert abs(float(dcd(M_DD)) - 0.1) < 1e-4


@pytest.mark.parametrize("mach", [0.0, 0.5, 0.9, 1.0])
def test_flat_plate_limits_at_90_deg(table, mach):
    # Flat plate normal force c_n = 2 sin a (Hoerner's plate value ~1.98-2.0) with the
    # centre of pressure at mid-chord: at +-90 deg, c_l = 0, c_d = 2, c_m = -+0.5. These
    # are knots of the table, where the interpolant reproduces the data (round-off).
    cl, cd, cm = table.evaluate(np.array([np.pi / 2, -np.pi / 2]), mach)
    np.testing.assert_allclose(cl, 0.0, atol=1e-12)
    np.testing.assert_allclose(cd, 2.0, atol=1e-12)
    np.testing.assert_allclose(cm, [-0.5, 0.5], atol=1e-12)
    # between knots (90.25 deg) the closed forms, to the spline error of sin 2a (64 h^6
    # 61/46080 = 4e-14) and of the other features (1e-7 covers them)
    a = np.radians(90.25)
    cl, cd, _ = table.evaluate(a, mach)
    np.testing.assert_allclose(cl, np.sin(2 * a), atol=1e-7)
    np.testing.assert_allclose(cd, 0.0074 + (2 - 0.0074) * np.sin(a) ** 2, atol=1e-7)


@pytest.mark.parametrize("row", published_rows(), ids=lambda r: f"M{r['mach']:g}")
def test_separation_onset_is_leishman_beddoes(table, script, row):
    """At |x| = alpha_1 the separation point is 0.7 and c_n = K(0.7) c_l,a cos a + c_d,a sin a.

    Published row, 23012 slope and zero-lift angle; c_d,a is Padfield's fit plus Lock's
    rise (closed forms above). Both signs of x. Tolerance: the spline bound of the
    procedure test at this Mach number (a Mach node).
    """
    mach = row["mach"]
    a1 = np.radians(row["alpha1_deg"])
    m_c = M_DD - (0.1 / 80) ** (1 / 3)
    alpha_grid = np.linspace(-np.pi, np.pi, 14401)
    bound = spline_bound(script, mach, alpha_grid)[0]
    for x in (a1, -a1):
        alpha = ALPHA0 + x
        cl_a = LIFT_SLOPE / beta(mach) * x
        mach_e = 0.9 - 0.02 * np.logaddexp(0.0, (0.9 - mach) / 0.02)
        cd_a = (0.0074 + 0.00961 * np.sqrt(alpha ** 2 + EPS ** 2) + 0.29395 * alpha ** 2
                + 20 * max(mach_e - m_c, 0) ** 4)
        reference = kirchhoff(0.7) * cl_a * np.cos(alpha) + cd_a * np.sin(alpha)
        cl, cd, _ = table.evaluate(alpha, mach)
        c_n = cl * np.cos(alpha) + cd * np.sin(alpha)
        assert abs(c_n - reference) <= bound[0] + bound[1], (x, c_n, reference)


def blend_effect(mach, row):
    """Bound on |c_l(procedure) - c_l(their formula)|: the blend of the f branches only.

    In the band [s_1 - d, s_1 + d], d = max(S2 / 2, 1 deg) (the documented half-width),
    the procedure's f is a convex combination of their two branches f_1, f_2, so it is
    within max |f_2 - f_1| of theirs and not below min(f_1, f_2); c_l moves by at most
    c_l,a (dK/df cos^2 a + sin^2 a / (2 sqrt f)) |df|, largest at the band's far end
    and the smallest f. Outside the band the two are identical.
    """
    a1, s1, s2 = (np.radians(row[k]) for k in ("alpha1_deg", "S1_deg", "S2_deg"))
    s_1 = np.sqrt(a1 ** 2 + EPS ** 2)
    half = max(0.5 * s2, np.radians(1.0))
    band = s_1 + half * np.linspace(-1, 1, 2001)
    f_1 = 1 - 0.3 * np.exp((band - s_1) / s1)
    f_2 = 0.04 + 0.66 * np.exp((s_1 - band) / s2)
    gap, f_low = np.abs(f_2 - f_1).max(), np.minimum(f_1, f_2).min()
    sin2 = np.sin(s_1 + half + abs(ALPHA0)) ** 2
    sensitivity = (1 + np.sqrt(f_low)) / (4 * np.sqrt(f_low)) + sin2 / (2 * np.sqrt(f_low))
    return LIFT_SLOPE / beta(mach) * (s_1 + half) * sensitivity * gap


def test_lift_curve_through_stall_is_leishman_beddoes_static_model(table, script):
    """The table's c_l from zero lift to the flat-plate blend against their static model.

    Their model from the published formula and rows (``leishman_beddoes_cl``): the
    procedure differs from it only by the blend of the two separation-point branches
    (``blend_effect``), the interpolant from the procedure by the spline bound; up to
    s_b = s_1 + 3 S2 the flat plate has not started. Both signs of x (negative stall).
    This is the gradual post-stall drop of their fit (e^(-dx/S2) in f), where the former
    table fell from c_l 1.32 to 0.45 within 3 deg at M = 0.5.
    """
    alpha_grid = np.linspace(-np.pi, np.pi, 14401)
    for row in published_rows():
        mach = row["mach"]
        a1, s2 = np.radians(row["alpha1_deg"]), np.radians(row["S2_deg"])
        s_b = np.sqrt(a1 ** 2 + EPS ** 2) + 3 * s2
        x = np.linspace(0.0, np.sqrt(s_b ** 2 - EPS ** 2), 4001)
        tol = blend_effect(mach, row) + spline_bound(script, mach, alpha_grid)[0][0]
        for alpha in (ALPHA0 + x, ALPHA0 - x):
            theirs, _ = leishman_beddoes_cl(alpha, mach, row)
            err = np.abs(table.evaluate(alpha, mach)[0] - theirs).max()
            assert err <= tol, (mach, err, tol)


def test_maximum_lift_against_mach_follows_the_published_static_stall(table, script):
    """c_l,max(M) against their model's and their published static-stall C_N1.

    (1) The table's first maximum is within the blend effect and the spline bound of their
    model's (a maximum moves by at most the largest difference of the two curves).
    (2) C_N1, the 0012's static-stall normal force, published with the 0012's own slope:
    the table's c_n,max is as close to it as their model with the 23012's slope is, within
    the same terms and C_N1's printed precision (0.005).
    (3) The trend: c_l,max falls monotonically from M = 0.3 to 0.75.
    """
    alpha = ALPHA0 + np.radians(np.linspace(0.0, 20.0, 40001))
    alpha_grid = np.linspace(-np.pi, np.pi, 14401)
    maxima = []
    for row in published_rows():
        mach = row["mach"]
        tol = blend_effect(mach, row) + spline_bound(script, mach, alpha_grid)[0][0]
        cl = table.evaluate(alpha, mach)[0]
        cl_max, alpha_max = first_maximum(alpha, cl)
        theirs, _ = leishman_beddoes_cl(alpha, mach, row)
        their_max, their_alpha = first_maximum(alpha, theirs)
        assert abs(cl_max - their_max) <= tol, (mach, cl_max, their_max)

        cd = table.evaluate(alpha_max, mach)[1]
        cn_max = cl_max * np.cos(alpha_max) + cd * np.sin(alpha_max)
        their_cn = their_max * np.cos(their_alpha) + cd * np.sin(their_alpha)
        assert abs(cn_max - row["CN1"]) <= abs(their_cn - row["CN1"]) + tol + 0.005, mach
        maxima.append(cl_max)
    assert np.all(np.diff(maxima) < 0)


def test_flat_plate_beyond_the_blend_and_in_reverse_flow(table):
    # Beyond |x| = s_b + 20 deg (s_b <= 22.2 deg at any Mach) the procedure is the flat
    # plate; from 60 deg on, 33 knots or more from any other feature (whose influence on a
    # periodic quintic spline decays by DECAY = 0.43 per knot: 0.43^33 = 8e-13), the
    # interpolant is the spline of sin 2a alone: error <= (61/46080) h^6 64 = 4e-14.
    # Hence 1e-7, through 180 deg.
    wide = np.radians(np.linspace(60, 180, 500))
    for mach in (0.0, 0.5, 0.9):
        for a in (wide, -wide):
            np.testing.assert_allclose(table.evaluate(a, mach)[0], np.sin(2 * a), atol=1e-7)
