"""``linearize`` between its samples: the linear model against ``model.jacobians``.

Reference: the model's exact (AD, compiled) Jacobians evaluated at instants that are
not samples, here random times drawn independently of the sample grid, in both frames
(the fixed-frame ones by the exact multiblade transform of the rotating-frame
Jacobians, ``x_rot = P(t) z``: ``A_fixed = P^-1 (A P - dP/dt)``, ``B_fixed = P^-1 B``,
``C_fixed = C P``). The comparison is row by row, relative to each row's largest entry
over the period (rows are equations in their own units).

What is checked:

- on a model whose coefficients are smooth in azimuth (the isolated rotor in forward
  flight with an analytic airfoil), the default sample count meets ``SAMPLE_RTOL`` =
  1e-4 at random instants, and the error the linear model reports is what the
  independent check measures (within a factor 3: the reported value is the maximum
  over the midpoints between samples, where trigonometric interpolation errs most, so
  random instants see about as much or less);
- on the helicopter at 80, 140 and 170 kt, in both frames, the default sample count
  meets ``SAMPLE_RTOL`` at random instants (issue 11), without a warning;
- with a given, too small count the warning says by how much it misses, the reported
  accuracy is what an independent check at random instants finds, and doubling the
  samples lowers it (the representation converges).

The helicopter's coefficients vary fast where the innermost blade stations pass through
the airfoil's static stall near the reverse-flow circle (within a few degrees of
azimuth), so the default count grows to 1536 samples per revolution (README,
"Linear models between their samples").
"""

import warnings

import casadi as ca
import numpy as np
import pytest

import trim
from symrotor import default_helicopter
from symrotor.core.units import kts_to_ms
from symrotor.dynamics.linearization import (
    SAMPLE_RTOL,
    PeriodicOrbit,
    _to_fixed_jacobians,
    linearize,
    orbit_states,
)
from symrotor.physics.params import load_config
from symrotor.physics.rotor import isolated_rotor

RNG = np.random.default_rng(11)


def _row_relative_error(system, model_rot, orbit, u, times, frame):
    """max over times and matrices of |M_lin(t) - M(t)| / (row's largest |M|)."""
    names = system.state_names
    si = [model_rot.with_frame(frame).state_names.index(n) for n in names] \
        if frame == "fixed" else [model_rot.state_names.index(n) for n in names]
    oi = [model_rot.output_names.index(n) for n in system.output_names]
    ui = [model_rot.input_names.index(n) for n in system.input_names]
    exact, linear = {k: [] for k in "ABCD"}, {k: [] for k in "ABCD"}
    for t in times:
        x = orbit_states(orbit, model_rot, np.array([t]))[:, 0]
        mats = model_rot.jacobians(x, u, t)
        if frame == "fixed":
            mats = _to_fixed_jacobians(model_rot, *mats, t)
        A, B, C, D = mats
        for k, m in zip("ABCD", (A[np.ix_(si, si)], B[np.ix_(si, ui)], C[np.ix_(oi, si)],
                                 D[np.ix_(oi, ui)]), strict=True):
            exact[k].append(m)
            linear[k].append(getattr(system, k)(t))
    worst = 0.0
    for k in "ABCD":
        e, lin = np.array(exact[k]), np.array(linear[k])
        if e.size == 0:
            continue
        row = np.abs(e).max(axis=(0, 2))
        scale = np.where(row > 1e-12 * row.max(), row, max(row.max(), 1.0))
        worst = max(worst, float((np.abs(lin - e) / scale[None, :, None]).max()))
    return worst


@pytest.fixture(scope="module")
def smooth_rotor():
    """Isolated rotor at mu = 0.2 with an analytic airfoil, on a steady-in-azimuth
    orbit of its own: the coefficients are analytic in azimuth."""
    a, m = ca.SX.sym("alpha"), ca.SX.sym("mach")
    airfoil = ca.Function("analytic", [a, m], [5.7 * ca.sin(a) * ca.cos(a),
                                               0.01 + ca.sin(a) ** 2, -0.01 * ca.cos(a)])
    cfg = load_config().replace(rotor={"n_span_points": 4})
    model = isolated_rotor(cfg, advance_ratio=0.2, airfoil=airfoil)
    u = np.zeros(model.n_inputs)
    u[model.input_index("theta0")] = 0.15
    x0 = np.zeros(model.n_states)
    x0[model.state_index("nu0")] = 0.04
    orbit = PeriodicOrbit(lambda t: x0, u, model.revolution_period, "rotating")
    return model, orbit, u


@pytest.mark.parametrize("frame", ["rotating", "fixed"])
def test_smooth_model_meets_the_sample_accuracy(smooth_rotor, frame, monkeypatch):
    monkeypatch.setenv("SYMROTOR_JIT", "0")
    model, orbit, u = smooth_rotor
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no accuracy warning may fire here
        system = linearize(model, orbit, frame, outputs=("thrust", "hub_mx", "hub_my"))
    assert system.sample_error <= SAMPLE_RTOL
    times = RNG.uniform(0.0, system.period, 7)
    measured = _row_relative_error(system, model, orbit, u, times, frame)
    assert measured <= max(3 * system.sample_error, 1e-12)


@pytest.fixture(scope="module")
def helicopter():
    return default_helicopter()


@pytest.mark.slow
@pytest.mark.parametrize("knots", [80, 140, 170])
@pytest.mark.parametrize("frame", ["fixed", "rotating"])
def test_helicopter_meets_the_sample_accuracy_at_random_instants(helicopter, knots, frame):
    """Issue 11: with the default sample count, 1e-4 of each row's largest entry at any
    instant, at 80, 140 and 170 kt, in both frames; no accuracy warning."""
    tr = trim.trim(helicopter, kts_to_ms(knots))
    assert tr.converged
    outputs = ("a_z_g", "p_dot", "q_dot")
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*between its")
        system = linearize(helicopter, tr, frame, outputs=outputs)
    assert system.sample_error <= SAMPLE_RTOL
    times = RNG.uniform(0.0, system.period, 9)
    measured = _row_relative_error(system, helicopter, tr, np.asarray(tr.inputs), times,
                                   frame)
    assert measured <= SAMPLE_RTOL


@pytest.mark.slow
def test_helicopter_reports_its_accuracy_between_samples(helicopter):
    """A given, too small sample count: the warning says by how much, and the reported
    error is what an independent check at random instants finds; doubling lowers it."""
    model = helicopter
    tr = trim.trim(model, kts_to_ms(80))
    outputs = ("a_z_g", "p_dot", "q_dot")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        coarse = linearize(model, tr, "fixed", outputs=outputs, n_samples=96)
        finer = linearize(model, tr, "fixed", outputs=outputs, n_samples=192)
    said = [str(w.message) for w in caught if "between its" in str(w.message)]
    assert len(said) == sum(s.sample_error > SAMPLE_RTOL for s in (coarse, finer)) == 2
    assert f"{finer.sample_error:.2g}" in said[1]
    assert finer.sample_error < coarse.sample_error  # more samples, closer
    u = np.asarray(tr.inputs)
    times = RNG.uniform(0.0, finer.period, 9)
    measured = _row_relative_error(finer, model, tr, u, times, "fixed")
    assert measured <= 3 * finer.sample_error
