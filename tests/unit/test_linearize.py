"""linearize() on a forced Duffing oscillator whose periodic orbit is known exactly.

x'' + c x' + k x + eps x^3 = F(t) + b u, with F(t) chosen so that x*(t) = a cos(w t)
solves it exactly (F := x*'' + c x*' + k x* + eps x*^3). Along the orbit
A(t) = [[0, 1], [-k - 3 eps x*(t)^2, -c]], B = [0; b]; output y = x^2 + d u x:
C = [2 x* + d u*, 0], D = d x*. These closed forms are the reference.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from symrotor.core.flight import FlightCondition
from symrotor.core.model import SymbolicModel
from symrotor.dynamics.linearization import LinearizedSystem, PeriodicOrbit, linearize

C_DAMP, K_STIFF, EPS, AMP, W, B_IN, D_OUT = 0.3, 2.0, 0.5, 0.8, 3.0, 1.5, 0.7
U_STAR = 0.2


def duffing_model():
    x, u, t = ca.SX.sym("x", 3), ca.SX.sym("u", 1), ca.SX.sym("t")
    xs = AMP * ca.cos(W * t)
    forcing = (-AMP * W**2 * ca.cos(W * t) + C_DAMP * (-AMP * W * ca.sin(W * t))
               + K_STIFF * xs + EPS * xs**3 - B_IN * U_STAR)
    acc = -C_DAMP * x[1] - K_STIFF * x[0] - EPS * x[0] ** 3 + forcing + B_IN * u[0]
    # third state psi_f: an ignorable "heading" that integrates x (nothing depends on it)
    f = ca.Function("f", [x, u, t], [ca.vertcat(x[1], acc, x[0])])
    g = ca.Function("g", [x, u, t], [ca.vertcat(x[0] ** 2 + D_OUT * u[0] * x[0], x[1])])
    return SymbolicModel(f, g, ("x", "v", "psi_f"), ("u",), ("y", "v_out"), frame="none")


def orbit():
    return PeriodicOrbit(lambda t: [AMP * np.cos(W * t), -AMP * W * np.sin(W * t), 0.0],
                         [U_STAR], 2 * np.pi / W)


def test_exact_jacobians_match_closed_form_along_orbit():
    sys_ = linearize(duffing_model(), orbit(), frame=None, n_samples=16)
    assert isinstance(sys_, LinearizedSystem)
    assert sys_.state_names == ("x", "v") and sys_.left_out_states == ("psi_f",)
    assert "psi_f" in sys_.note
    assert sys_.period == pytest.approx(2 * np.pi / W)
    for t in np.linspace(0, 2 * np.pi / W, 7):
        xs = AMP * np.cos(W * t)
        # x*^2 has harmonic 2 only: 16 samples resolve A(t) exactly (round-off)
        np.testing.assert_allclose(sys_.A(t), [[0, 1], [-K_STIFF - 3 * EPS * xs**2, -C_DAMP]],
                                   atol=1e-12)
        np.testing.assert_allclose(sys_.B(t), [[0], [B_IN]], atol=1e-12)
        np.testing.assert_allclose(sys_.C(t), [[2 * xs + D_OUT * U_STAR, 0], [0, 1]],
                                   atol=1e-12)
        np.testing.assert_allclose(sys_.D(t), [[D_OUT * xs], [0]], atol=1e-12)


def test_central_differences_agree_within_truncation():
    # Central differences with step h have error h^2/6 |f'''|: f''' = -6 eps for the
    # cubic (relative step 1e-4, |x| <= 1 so h = 1e-4): 1e-8 * eps; y = x^2 is exact.
    model = duffing_model()
    exact = linearize(model, orbit(), frame=None, n_samples=16)
    fd = linearize(model, orbit(), frame=None, n_samples=16, method="central", step=1e-4)
    bound = 1e-8 * EPS + 1e-9  # + round-off eps |f| / h ~ 1e-16 * 10 / 1e-4
    for t in (0.0, 0.37, 1.2):
        for name in "ABCD":
            np.testing.assert_allclose(getattr(fd, name)(t), getattr(exact, name)(t),
                                       atol=bound)


def test_state_and_io_selection():
    model = duffing_model()
    full = linearize(model, orbit(), frame=None, states="all", n_samples=16)
    assert full.state_names == ("x", "v", "psi_f") and full.left_out_states == ()
    # psi_f's column is zero: an ignorable state adds a zero exponent
    np.testing.assert_allclose(full.A(0.3)[:, 2], 0.0, atol=1e-14)
    part = linearize(model, orbit(), frame=None, outputs=["v_out"], n_samples=16)
    assert part.output_names == ("v_out",)
    with pytest.raises(ValueError, match="unknown output name 'nope'"):
        linearize(model, orbit(), frame=None, outputs=["nope"])
    with pytest.raises(ValueError, match="method"):
        linearize(model, orbit(), frame=None, method="forward")
    with pytest.raises(ValueError, match="frame 'none'"):
        linearize(model, PeriodicOrbit(lambda t: [0, 0, 0], [0.0], 1.0), frame="fixed")


def test_saves_and_loads(tmp_path):
    sys_ = linearize(duffing_model(), orbit(), frame=None, n_samples=16)
    back = LinearizedSystem.load(sys_.save(tmp_path / "lin.npz"))
    assert back.note == sys_.note and back.left_out_states == ("psi_f",)
    np.testing.assert_allclose(back.A(0.4), sys_.A(0.4))


def test_saves_and_loads_its_flight_condition(tmp_path):
    """A model linearized about a trim carries the trim's FlightCondition (what
    ``symrotor linearize --save`` writes): it saves and loads back as one."""
    condition = FlightCondition(41.2, flight_path_angle=0.05, sideslip=-0.02)
    sys_ = dataclasses.replace(linearize(duffing_model(), orbit(), frame=None, n_samples=16),
                               flight_condition=condition)
    back = LinearizedSystem.load(sys_.save(tmp_path / "lin.npz"))
    assert back.flight_condition == condition
