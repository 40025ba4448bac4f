"""AirfoilTable: loading, validation errors, CasADi interpolants (SX/MX), clamping, I/O."""

import casadi as ca
import matplotlib
import numpy as np
import pytest

from symrotor.physics.airfoil import AirfoilTable, load_airfoil


def small_table(**overrides):
    """A valid synthetic table: cl = sin 2a (1 + M), cd = 1 - cos 2a + M, cm = -sin a / 4."""
    alpha = np.linspace(-np.pi, np.pi, 73)
    mach = np.linspace(0.0, 0.9, 4)
    a, m = np.meshgrid(alpha, mach, indexing="ij")
    fields = dict(alpha=alpha, mach=mach, cl=np.sin(2 * a) * (1 + m),
                  cd=1 - np.cos(2 * a) + m, cm=-np.sin(a) / 4, name="plate")
    for key in ("cl", "cd", "cm"):
        fields[key][-1] = fields[key][0]
    fields.update(overrides)
    return AirfoilTable(**fields)


def test_load_default_table_is_cached_with_its_interpolants():
    table = load_airfoil()
    assert table is load_airfoil("naca23012")
    assert table.interpolants() is table.interpolants()
    assert table.casadi_functions() is table.interpolants()
    assert table.name == "naca23012" and "Prandtl-Glauert" in table.description
    assert table.cl.shape == (table.alpha.size, table.mach.size)
    assert table.alpha[0] == -np.pi and table.alpha[-1] == np.pi
    assert table.mach[0] == 0.0 and table.mach[-1] == 1.0
    with pytest.raises(ValueError):  # arrays are read-only: the splines stay in step
        table.cl[0, 0] = 1.0


def test_interpolants_reproduce_the_data_at_the_knots_and_agree_with_each_other():
    table = small_table()
    f = table.interpolants()
    i, j = 17, 2
    a, m = table.alpha[i], table.mach[j]
    # bspline interpolation passes through the data (round-off of the fit: 1e-12)
    assert abs(float(f.cl(a, m)) - table.cl[i, j]) < 1e-12
    assert abs(float(f.cd(a, m)) - table.cd[i, j]) < 1e-12
    assert abs(float(f.cm(a, m)) - table.cm[i, j]) < 1e-12
    combined = [float(v) for v in f.coefficients(0.123, 0.41)]
    singles = [float(g(0.123, 0.41)) for g in (f.cl, f.cd, f.cm)]
    np.testing.assert_allclose(combined, singles, atol=1e-13)
    cl, cd, cm = table.evaluate(np.array([[0.123, -2.0]]), 0.41)
    assert cl.shape == (1, 2) and abs(cl[0, 0] - combined[0]) < 1e-15


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
def test_functions_are_callable_symbolically_and_differentiable(sym):
    table = small_table()
    f = table.interpolants()
    a, m = sym.sym("a"), sym.sym("m")
    cl, cd, cm = f.coefficients(a, m)
    grad = ca.Function("g", [a, m], [ca.jacobian(cl, a), ca.jacobian(f.cd(a, m), m)])
    dcl_da, dcd_dm = (float(v) for v in grad(0.2, 0.5))
    # the data are sin 2a (1 + M) and 1 - cos 2a + M: derivatives 2 cos 2a (1 + M) and 1,
    # reproduced by the quintic alpha spline to its slope error h^5/240 max|f^(6)| =
    # (5 deg)^5 / 240 * 64 * 1.5 = 2e-6 (tests/validation/test_airfoil_table.py)
    assert abs(dcl_da - 2 * np.cos(0.4) * 1.5) < 1e-5
    assert abs(dcd_dm - 1.0) < 1e-9  # linear in M: exact


def test_mach_is_clamped_to_the_table_range():
    table = small_table()
    f = table.interpolants()
    for low, inside in ((-0.3, 0.0), (1.7, 0.9)):
        np.testing.assert_allclose([float(v) for v in f.coefficients(0.4, low)],
                                   [float(v) for v in f.coefficients(0.4, inside)], atol=0)
    m = ca.SX.sym("m")
    d = ca.Function("d", [m], [ca.jacobian(f.cd(0.4, m), m)])
    assert float(d(1.5)) == 0.0 and abs(float(d(0.5)) - 1.0) < 1e-9


def test_alpha_just_past_the_wrap_keeps_its_values():
    # atan2 can return pi (+ round-off); the periodic padding keeps the spline alive there
    table = small_table()
    cl, cd, _ = table.evaluate(np.array([np.pi + 1e-3, -np.pi + 1e-3]), 0.3)
    np.testing.assert_allclose(cd[0], cd[1], atol=1e-9)
    np.testing.assert_allclose(cl[0], cl[1], atol=1e-9)


def test_save_and_load_round_trip_by_path(tmp_path):
    table = small_table(metadata={"source": "synthetic"}, description="a test plate")
    path = table.save(tmp_path / "plate.npz")
    back = load_airfoil(path)
    assert back is load_airfoil(str(path))  # cached by resolved path
    for key in ("alpha", "mach", "cl", "cd", "cm"):
        np.testing.assert_array_equal(getattr(back, key), getattr(table, key))
    assert back.name == "plate" and back.description == "a test plate"
    assert back.metadata == {"source": "synthetic"}
    # a measured table needs only the five arrays
    np.savez(tmp_path / "bare.npz", alpha=table.alpha, mach=table.mach, cl=table.cl,
             cd=table.cd, cm=table.cm)
    bare = AirfoilTable.from_file(tmp_path / "bare.npz")
    assert bare.name == "bare" and bare.description == ""


def test_plot_returns_a_figure_with_three_axes():
    fig = small_table().plot(machs=(0.0, 0.5), n_points=181)
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 3
    assert "plate" in repr(small_table())


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"alpha": np.linspace(-np.pi, 3.0, 73)}, "alpha must span"),
        ({"alpha": np.linspace(np.pi, -np.pi, 73)}, "alpha must be strictly increasing"),
        ({"alpha": np.linspace(-np.pi, np.pi, 3), "cl": np.zeros((3, 4)),
          "cd": np.zeros((3, 4)), "cm": np.zeros((3, 4))}, "alpha must be a 1-D grid"),
        ({"mach": np.array([0.0, 0.5, 0.4, 0.9])}, "mach must be strictly increasing"),
        ({"mach": np.array([-0.1, 0.3, 0.6, 0.9])}, "mach must be >= 0"),
        ({"mach": np.array([0.0, 0.3, 0.6])}, "mach must be a 1-D grid"),
        ({"cl": np.zeros((73, 5))}, "cl must have shape"),
        ({"cd": np.full((73, 4), np.nan)}, "cd must be finite"),
        ({"cm": np.tile(np.linspace(0, 1, 73)[:, None], (1, 4))}, "cm must be periodic"),
    ],
)
def test_invalid_tables_are_refused_naming_the_field(overrides, match):
    with pytest.raises(ValueError, match=match):
        small_table(**overrides)


def test_loader_errors(tmp_path):
    with pytest.raises(ValueError, match="name must be a shipped airfoil table"):
        load_airfoil("naca0000")
    with pytest.raises(ValueError, match="does not exist"):
        load_airfoil(tmp_path / "missing.npz")
    np.savez(tmp_path / "partial.npz", alpha=np.linspace(-np.pi, np.pi, 5))
    with pytest.raises(ValueError, match=r"lacks the arrays \['mach', 'cl', 'cd', 'cm'\]"):
        load_airfoil(tmp_path / "partial.npz")


def test_uniform_alpha_grid_is_looked_up_directly_and_any_grid_works():
    # A uniform alpha grid gives equally spaced periodic knots: CasADi's "exact" lookup
    # (one multiplication); a non-uniform grid falls back to a search and still
    # interpolates. Mach knots (not-a-knot, repeated ends) are scanned.
    uniform = small_table()
    assert uniform.interpolants().lookup_modes == ("exact", "linear")
    u = np.linspace(0.0, 1.0, 73)
    alpha = -np.pi + 2 * np.pi * (u + 0.03 * np.sin(2 * np.pi * u))  # strictly increasing
    a, m = np.meshgrid(alpha, uniform.mach, indexing="ij")
    fields = dict(alpha=alpha, mach=uniform.mach, cl=np.sin(2 * a) * (1 + m),
                  cd=1 - np.cos(2 * a) + m, cm=-np.sin(a) / 4, name="warped")
    for key in ("cl", "cd", "cm"):
        fields[key][-1] = fields[key][0]
    warped = AirfoilTable(**fields)
    assert warped.interpolants().lookup_modes == ("linear", "linear")  # 87 knots, <= 100
    # the spline reproduces the data at the knots (round-off of the fit: 1e-12) ...
    cl, cd, cm = warped.evaluate(alpha, 0.3)
    np.testing.assert_allclose(cl, np.sin(2 * alpha) * 1.3, atol=1e-12)
    # ... is periodic in value and slope (the same periodic spline on both sides) ...
    ends = np.array([-np.pi, np.pi])
    np.testing.assert_allclose(*warped.evaluate(ends, 0.3)[0], atol=1e-12)
    np.testing.assert_allclose(*warped.slopes(ends, 0.3)[0], atol=1e-10)
    # ... and between the knots follows the data to the quintic-spline error, at most
    # (61/46080) h^6 max|f^(6)| = (61/46080) (0.11)^6 (64 * 1.3) = 2e-7 for the widest
    # span h (the uniform-grid bound with the widest span; the grid is mildly warped)
    between = 0.5 * (alpha[1:] + alpha[:-1])
    h = np.diff(alpha).max()
    np.testing.assert_allclose(warped.evaluate(between, 0.3)[0], np.sin(2 * between) * 1.3,
                               atol=61 / 46080 * h ** 6 * 64 * 1.3)


def test_spline_knots_and_coefficients_rebuild_the_same_function():
    table = small_table()
    f = table.interpolants()
    rebuilt = ca.Function.bspline("again", [k.tolist() for k in f.knots],
                                  f.spline_coefficients.ravel().tolist(), [5, 3], 3,
                                  {"lookup_mode": ["binary", "binary"]})
    for point in ([0.3, 0.2], [-3.1, 0.85], [np.pi, 0.0]):
        np.testing.assert_allclose(np.asarray(rebuilt(point)).ravel(),
                                   [float(v) for v in f.coefficients(*point)], atol=1e-13)
