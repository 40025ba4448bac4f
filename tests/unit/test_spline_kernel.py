"""The C kernel of tensor B-splines (symrotor.core.spline_kernel) and its use in flat graphs.

References are independent evaluators of the same spline: scipy's BSpline (de Boor's
recursion in scipy) and CasADi's own B-spline node. Tolerances: both evaluate the same
piecewise polynomial in double precision, in different orders, so the values agree to
a few hundred ulps of the coefficients' size (1e-13 relative here, 1e-12 absolute for
the airfoil table whose coefficients are O(1)).
"""

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import BSpline

import symrotor.core.compile as cmp
from symrotor.core import graph
from symrotor.core import spline_kernel as spline_kernel_module
from symrotor.core.spline_kernel import span_polynomials, spline_kernel
from symrotor.physics.airfoil import load_airfoil

needs_compiler = pytest.mark.skipif(cmp.find_compiler() is None, reason="no C compiler")


def _clamped_knots(breaks, degree):
    return np.r_[[breaks[0]] * degree, breaks, [breaks[-1]] * degree]


def _tensor_reference(knots, degrees, coef, x0, x1):
    """sum_ij c[j, i, :] N_i(x0) M_j(x1) by scipy, one direction at a time."""
    along0 = BSpline(knots[0], np.moveaxis(coef, 1, 0), degrees[0])(x0)  # (n1, m)
    return BSpline(knots[1], along0, degrees[1])(x1)


@pytest.mark.parametrize("degree", [1, 3, 5])
def test_span_polynomials_sum_to_the_spline_on_uneven_knots(degree):
    rng = np.random.default_rng(degree)
    knots = _clamped_knots(np.sort(rng.uniform(0.0, 2.0, 9)) + np.arange(9), degree)
    n = knots.size - degree - 1
    coef = rng.standard_normal(n)
    P = span_polynomials(knots, degree)
    x = rng.uniform(knots[degree], knots[n], 400)
    s = np.searchsorted(knots, x, side="right") - 1
    w = (x - knots[s]) / (knots[s + 1] - knots[s])
    powers = w[:, None] ** np.arange(degree + 1)
    basis = np.einsum("krq,kq->kr", P[s], powers)
    value = np.einsum("kr,kr->k", basis, coef[s[:, None] - degree + np.arange(degree + 1)])
    expected = BSpline(knots, coef, degree)(x)
    np.testing.assert_allclose(value, expected, rtol=0, atol=1e-13 * np.abs(coef).max())
    np.testing.assert_allclose(basis.sum(axis=1), 1.0, rtol=0, atol=1e-13)  # partition of 1


@needs_compiler
@pytest.mark.parametrize("max_buckets", [4096, 1])  # bucket lookup, bisection
def test_kernel_equals_scipy_on_an_even_and_an_uneven_direction(monkeypatch, max_buckets):
    monkeypatch.setattr(spline_kernel_module, "MAX_BUCKETS", max_buckets)
    rng = np.random.default_rng(3)
    even = np.linspace(-1.0, 1.0, 15)  # equally spaced: span by division
    uneven = _clamped_knots(np.r_[0.0, np.cumsum(rng.uniform(0.05, 0.3, 8))], 3)
    knots, degrees = (even, uneven), (5, 3)
    n0, n1 = even.size - 6, uneven.size - 4
    coef = rng.standard_normal((n1, n0, 2))
    source = spline_kernel_module.kernel_source(knots, degrees, coef, ("a", "b"), ("y0", "y1"))
    assert ("while" in source) == (max_buckets == 1) and "sk_B0" not in source  # even: division
    kernel = spline_kernel(f"probe_kernel_{max_buckets}", knots, degrees, coef)
    x0 = rng.uniform(even[5], even[n0], 300)
    x1 = rng.uniform(uneven[3], uneven[n1], 300)
    got = np.array([np.asarray(v).ravel() for v in kernel.map(300)(x0[None], x1[None])]).T
    expected = np.array([_tensor_reference(knots, degrees, coef, a, b)
                         for a, b in zip(x0, x1, strict=True)])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(coef).max())


@needs_compiler
def test_kernel_of_the_airfoil_table_equals_casadis_spline():
    table = load_airfoil()
    f = table.interpolants()
    kernel = spline_kernel("naca_probe_kernel", f.knots, (5, 3), f.spline_coefficients,
                           ("alpha", "mach"), ("cl", "cd", "cm"))
    rng = np.random.default_rng(0)
    alpha = np.r_[-np.pi, np.pi, 0.0, rng.uniform(-np.pi, np.pi, 3000)]
    mach = np.r_[0.0, 1.0, 0.5, rng.uniform(0.0, 1.0, 3000)]
    got = np.array([np.asarray(v).ravel() for v in kernel.map(alpha.size)(alpha[None], mach[None])])
    expected = np.array(table.evaluate(alpha, mach))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert np.all(np.isnan(np.array(kernel(np.nan, 0.3), dtype=float)))


@needs_compiler
def test_flat_graph_calls_the_kernel_and_keeps_the_values():
    table = load_airfoil()
    coefficients = table.interpolants().coefficients
    a, m = ca.MX.sym("a", 4), ca.MX.sym("m", 4)
    loads = [ca.vertcat(*coefficients(a[k], m[k])) for k in range(4)]
    outputs = [ca.vertcat(*loads) * ca.cos(a[0])]
    plain = graph.flat_function("probe_plain", [a, m], outputs)
    fast = graph.flat_function("probe_fast", [a, m], outputs, evaluation_kernels=True)

    def called(fun):
        nodes = fun.instructions_sx()
        return {nodes[k].which_function().name() for k in range(fun.n_instructions())
                if fun.instruction_id(k) == ca.OP_CALL}

    assert called(plain) == {"naca23012_table"}
    assert called(fast) == {"naca23012_table_kernel"}
    rng = np.random.default_rng(1)
    args = [rng.uniform(-0.5, 0.5, 4), rng.uniform(0.1, 0.8, 4)]
    np.testing.assert_allclose(np.array(fast(*args)), np.array(plain(*args)), rtol=0,
                               atol=1e-12)


def test_replay_without_kernels_is_the_same_graph(monkeypatch):
    """With no compiler the registered kernels cannot be made: the graph keeps CasADi's
    spline calls, and the replay of a graph with nothing to replace returns it."""
    monkeypatch.setenv("SYMROTOR_JIT", "0")
    assert spline_kernel("never_built", (np.linspace(0, 1, 8), np.linspace(0, 1, 8)), (3, 3),
                         np.zeros((4, 4, 1))) is None
    x = ca.SX.sym("x", 3)
    flat = ca.Function("probe", [x], [ca.sin(x[0]) * x[1] + x[2] ** 2])
    assert graph._replayed_with_kernels(flat) is flat


def test_kernel_refuses_coefficients_of_the_wrong_shape():
    with pytest.raises(ValueError, match="coefficients must be"):
        from symrotor.core.spline_kernel import kernel_source
        kernel_source((np.linspace(0, 1, 8), np.linspace(0, 1, 8)), (3, 3),
                      np.zeros((3, 4, 1)), ("a", "b"), ("y",))


@needs_compiler
def test_kernel_leaves_no_files_while_it_lives(monkeypatch, tmp_path, capfd):
    """The jit's source, object and library are removed once loaded, so a process that
    is killed (or leaves by os._exit, as worker processes do) leaves nothing behind;
    the kernel still evaluates and CasADi does not complain when it is freed."""
    import gc
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    knots = _clamped_knots(np.linspace(0.0, 1.0, 6), 3)
    coef = np.random.default_rng(5).standard_normal((knots.size - 4, knots.size - 4, 1))
    kernel = spline_kernel("leak_probe_kernel", (knots, knots), (3, 3), coef)
    assert list(tmp_path.iterdir()) == []
    value = float(kernel(0.3, 0.6))
    expected = _tensor_reference((knots, knots), (3, 3), coef, 0.3, 0.6)[0]
    assert value == pytest.approx(expected, rel=0, abs=1e-13 * np.abs(coef).max())
    del kernel
    gc.collect()
    assert "Failed to remove" not in capfd.readouterr().err
