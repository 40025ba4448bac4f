"""Nonlinear simulation: RK4 order and accuracy against closed forms, inputs of every kind,
closed loop with a feedback law, bad input, non-finite states, save/load."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from symrotor.core.compile import cache_info
from symrotor.core.model import SymbolicModel
from symrotor.dynamics.simulation import FeedbackLaw, SimulationError, SimulationResult, simulate


def oscillator(omega=1.0, zeta=0.0, name="osc") -> SymbolicModel:
    """q'' + 2 zeta omega q' + omega^2 q = u, output the energy-like q^2 + (q'/omega)^2."""
    x, u, t = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("t")
    f = ca.Function("f", [x, u, t], [ca.vertcat(x[1], u - 2 * zeta * omega * x[1]
                                                 - omega**2 * x[0])])
    g = ca.Function("g", [x, u, t], [ca.vertcat(x[0], x[0] ** 2 + (x[1] / omega) ** 2)])
    return SymbolicModel(f, g, ("q", "q_dot"), ("force",), ("position", "energy"), name=name)


def mathieu(a=1.3, q=0.2, omega=30.0) -> SymbolicModel:
    """Mathieu equation in time, x'' + Omega^2 (a - 2 q cos 2 Omega t) x = 0, as a rotor
    model (rotor_speed Omega) so that the step comes from steps_per_rev."""
    x, u, t = ca.SX.sym("x", 2), ca.SX.sym("u", 0), ca.SX.sym("t")
    acc = -(omega**2) * (a - 2 * q * ca.cos(2 * omega * t)) * x[0]
    f = ca.Function("f", [x, u, t], [ca.vertcat(x[1], acc)])
    g = ca.Function("g", [x, u, t], [x[0]])
    return SymbolicModel(f, g, ("x", "x_dot"), (), ("x",), rotor_speed=omega, name="mathieu")


def rk4_error_bound(freq, h, span, amplitude):
    """Global RK4 error for harmonic motion: the local phase error of one step is
    (freq h)^5 / 120, accumulated over span / h steps: amplitude freq^5 h^4 span / 120.
    A factor 2 covers the amplitude error of the same order."""
    return 2 * amplitude * freq**5 * h**4 * span / 120


def test_rk4_is_fourth_order():
    model = oscillator()
    errors = []
    for dt in (0.05, 0.025, 0.0125):
        res = simulate(model, [1.0, 0.0], 10.0, [0.0], dt=dt)
        errors.append(abs(res.state("q")[-1] - np.cos(10.0)))  # closed form cos t
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # Error ratio 16 on halving the step (order 4), up to the O(h^5) remainder.
    np.testing.assert_allclose(orders, 4.0, atol=0.1)


def test_forced_damped_oscillator_steady_state():
    w, zeta, force, freq = 2.0, 0.1, 0.7, 1.5
    model = oscillator(w, zeta)
    # Closed-form steady state of q'' + 2 zeta w q' + w^2 q = F cos(freq t)
    amp = force / np.hypot(w**2 - freq**2, 2 * zeta * w * freq)
    phase = np.arctan2(2 * zeta * w * freq, w**2 - freq**2)
    exact = lambda t: amp * np.cos(freq * t - phase)
    x0 = [exact(0.0), amp * freq * np.sin(phase)]
    t = ca.SX.sym("t")
    u_fun = ca.Function("u", [t], [force * ca.cos(freq * t)])
    dt, span = 0.01, 10.0
    res = simulate(model, x0, span, u_fun, dt=dt)
    tol = rk4_error_bound(max(w, freq), dt, span, amp)
    assert np.max(np.abs(res.state("q") - exact(res.t))) < tol
    np.testing.assert_allclose(res.t, np.linspace(0, span, 1001), atol=1e-12)
    np.testing.assert_allclose(res.input("force"), force * np.cos(freq * res.t), atol=1e-14)
    np.testing.assert_allclose(res.outputs["position"], res.state("q"), atol=0)
    # the same input as a Python callable gives the same numbers (to round-off)
    res_py = simulate(model, x0, span, lambda t: [force * np.cos(freq * t)], dt=dt)
    np.testing.assert_allclose(res_py.states, res.states, rtol=0, atol=1e-13)


def test_constant_and_dict_inputs_agree():
    model = oscillator(1.5, 0.2)
    a = simulate(model, [0.0, 0.0], 3.0, [0.4], dt=0.01)
    b = simulate(model, [0.0, 0.0], 3.0, {"force": 0.4}, dt=0.01)
    c = simulate(model, [0.0, 0.0], 3.0, np.array([0.4]), dt=0.01)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.states, c.states)
    # step response of a damped oscillator: q -> F / w^2
    long = simulate(model, [0.0, 0.0], 60.0, {"force": 0.4}, dt=0.02)
    assert long.state("q")[-1] == pytest.approx(0.4 / 1.5**2, rel=1e-6)


def test_mathieu_rotor_model_against_a_second_integrator():
    model = mathieu()
    x0 = [1.0, 0.0]
    span = 2.05 * model.revolution_period  # not a whole number of revolutions or chunks
    coarse = simulate(model, x0, span, steps_per_rev=144)
    fine = simulate(model, x0, span, steps_per_rev=288)
    assert coarse.t[-1] == span and coarse.t.size == int(np.ceil(2.05 * 144)) + 1
    np.testing.assert_allclose(np.diff(coarse.t[:-1]), model.revolution_period / 144,
                               rtol=1e-10)
    ref = solve_ivp(lambda t, x: model.f(x, [], t).full().ravel(), (0, span), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12, t_eval=coarse.t)
    # Richardson: the error of the coarse run is about 16/15 |coarse - fine|.
    estimate = 16 / 15 * np.max(np.abs(coarse.states[-1] - fine.states[-1]))
    error = np.max(np.abs(coarse.states[-1] - ref.y[:, -1]))
    assert error < 1.5 * estimate
    assert estimate < 1e-3 * np.max(np.abs(coarse.states))  # the test is meaningful
    cv = simulate(model, x0, span, steps_per_rev=144, method="cvodes", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(cv.t, coarse.t)
    # CVODES controls the local error (rtol 1e-10); the global error over a few hundred
    # steps stays within about 100 times that, relative to the state magnitude.
    np.testing.assert_allclose(cv.states, ref.y.T, rtol=0,
                               atol=100 * 1e-10 * np.max(np.abs(ref.y)))


def integral_loop(a=1.0, b=1.0, ki=2.0, reference=0.5, u_base=0.3):
    """Plant x' = -a x + b u, y = x; integral law xc' = r - y, u = u_base + ki xc."""
    x, u, t = ca.SX.sym("x"), ca.SX.sym("u"), ca.SX.sym("t")
    plant = SymbolicModel(ca.Function("f", [x, u, t], [-a * x + b * u]),
                          ca.Function("g", [x, u, t], [ca.vertcat(x, u)]),
                          ("x",), ("u",), ("y", "u_seen"), name="plant")
    xc, y = ca.SX.sym("xc"), ca.SX.sym("y")
    law = FeedbackLaw(fc=ca.Function("fc", [xc, y, t], [reference - y]),
                      hc=ca.Function("hc", [xc, t], [ki * xc]),
                      state_names=("xc",), output_names=("y",), input_names=("u",),
                      base_inputs={"u": u_base}, initial_state=[0.1])
    # closed loop z' = A z + c with z = (x, xc)
    A = np.array([[-a, b * ki], [-1.0, 0.0]])
    c = np.array([b * u_base, reference])
    return plant, law, A, c


def test_feedback_law_closed_loop_matches_matrix_exponential():
    plant, law, A, c = integral_loop()
    z0 = np.array([0.0, 0.1])
    dt, span = 0.01, 10.0
    res = simulate(plant, [0.0], span, law, dt=dt)
    z_star = -np.linalg.solve(A, c)
    exact = np.array([expm(A * t) @ (z0 - z_star) + z_star for t in res.t])
    freq = np.max(np.abs(np.linalg.eigvals(A)))
    tol = rk4_error_bound(freq, dt, span, np.max(np.abs(exact)))
    assert np.max(np.abs(res.state("x") - exact[:, 0])) < tol
    assert np.max(np.abs(res.state("xc") - exact[:, 1])) < tol
    assert res.controller_state_names == ("xc",)
    # applied input = base + ki xc, and the output g saw the same input
    np.testing.assert_allclose(res.input("u"), 0.3 + 2.0 * res.state("xc"), atol=1e-14)
    np.testing.assert_allclose(res.outputs["u_seen"], res.input("u"), atol=1e-14)
    # integral action: y -> r
    long = simulate(plant, [0.0], 60.0, law, dt=0.05)
    assert long.outputs["y"][-1] == pytest.approx(0.5, abs=1e-9)
    cv = simulate(plant, [0.0], span, law, dt=dt, method="cvodes", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(cv.controller_states[:, 0], exact[:, 1], atol=1e-8)


def test_bad_input_is_refused_early():
    model = oscillator()
    with pytest.raises(ValueError, match="unknown input name 'thrust'.*valid names: force"):
        simulate(model, [0, 0], 1.0, {"thrust": 1.0}, dt=0.1)
    with pytest.raises(ValueError, match="x0 has 3 entries, the model has 2 states"):
        simulate(model, [0, 0, 0], 1.0, [0.0], dt=0.1)
    with pytest.raises(ValueError, match="x0 is not finite .state 'q_dot'"):
        simulate(model, [0, np.nan], 1.0, [0.0], dt=0.1)
    with pytest.raises(ValueError, match="inputs has 2 entries"):
        simulate(model, [0, 0], 1.0, [0.0, 1.0], dt=0.1)
    with pytest.raises(ValueError, match="give dt"):
        simulate(model, [0, 0], 1.0, [0.0])
    with pytest.raises(ValueError, match="t_final"):
        simulate(model, [0, 0], -1.0, [0.0], dt=0.1)
    with pytest.raises(ValueError, match="method"):
        simulate(model, [0, 0], 1.0, [0.0], dt=0.1, method="euler")
    with pytest.raises(ValueError, match="Python callable"):
        simulate(model, [0, 0], 1.0, lambda t: [0.0], dt=0.1, method="cvodes")
    with pytest.raises(ValueError, match="returned 2 values at t = 0 s"):
        simulate(model, [0, 0], 1.0, lambda t: [0.0, 0.0], dt=0.1)
    with pytest.raises(ValueError, match="non-finite value for input 'force'"):
        simulate(model, [0, 0], 1.0, lambda t: [np.inf if t > 0.5 else 0.0], dt=0.1)
    plant, law, _, _ = integral_loop()
    wrong = FeedbackLaw(law.fc, law.hc, law.state_names, ("altitude",), law.input_names)
    with pytest.raises(ValueError, match="unknown output name 'altitude'.*valid names: y"):
        simulate(plant, [0.0], 1.0, wrong, dt=0.1)
    with pytest.raises(ValueError, match="fc must map"):
        FeedbackLaw(law.fc, law.hc, ("a", "b"), law.output_names, law.input_names)
    res = simulate(model, [1, 0], 0.3, [0.0], dt=0.1)
    with pytest.raises(KeyError, match="valid names: q, q_dot"):
        res.state("flap")


def test_non_finite_state_stops_and_keeps_history():
    # x' = x^2, x(0) = 1 blows up at t = 1 (closed form x = 1 / (1 - t))
    x, u, t = ca.SX.sym("x"), ca.SX.sym("u", 0), ca.SX.sym("t")
    model = SymbolicModel(ca.Function("f", [x, u, t], [x**2]),
                          ca.Function("g", [x, u, t], [x]), ("x",), (), ("y",), name="blowup")
    with pytest.raises(SimulationError, match=r"state 'x' became non-finite at t = ") as info:
        simulate(model, [1.0], 2.0, dt=0.01)
    partial = info.value.result
    assert isinstance(partial, SimulationResult) and not partial.success
    assert partial.status == "non-finite state"
    assert np.all(np.isfinite(partial.states)) and 0.9 < partial.t[-1] < 1.1
    assert partial.t.size == partial.states.shape[0] == partial.outputs["y"].size
    # the history up to the blow-up is still accurate where the solution is smooth
    early = partial.t < 0.5
    np.testing.assert_allclose(partial.state("x")[early], 1 / (1 - partial.t[early]), rtol=1e-7)


def test_save_load_round_trip(tmp_path):
    plant, law, _, _ = integral_loop()
    res = simulate(plant, [0.0], 1.0, law, dt=0.1)
    path = res.save(tmp_path / "run")
    back = SimulationResult.load(path)
    np.testing.assert_array_equal(back.t, res.t)
    np.testing.assert_array_equal(back.states, res.states)
    np.testing.assert_array_equal(back.controller_states, res.controller_states)
    assert back.outputs.keys() == res.outputs.keys()
    for name in res.outputs:
        np.testing.assert_array_equal(back.outputs[name], res.outputs[name])
    assert (back.state_names, back.input_names, back.status, back.step) == (
        res.state_names, res.input_names, res.status, res.step)
    fig = back.plot(["x", "xc", "u", "y"])
    assert len(fig.axes) == 4


def test_chunk_function_is_compiled_and_cached():
    first = simulate(oscillator(name="osc_cache_probe"), [1, 0], 1.0, [0.0], dt=0.01)
    before = cache_info()
    # a new model object with the same expressions reuses the compiled library on disk
    second = simulate(oscillator(name="osc_cache_probe"), [1, 0], 1.0, [0.0], dt=0.01)
    after = cache_info()
    if before.fallbacks == 0:  # the model's compiled functions come from the disk cache
        assert after.hits > before.hits and after.misses == before.misses
    np.testing.assert_array_equal(first.states, second.states)


def test_progress_lines_go_to_stderr(capsys, monkeypatch):
    import symrotor.dynamics.simulation as sim

    monkeypatch.setattr(sim, "PROGRESS_INTERVAL", 0.0)
    simulate(oscillator(), [1, 0], 2.0, [0.0], dt=0.001, progress=True)
    err = capsys.readouterr().err
    assert "symrotor.simulate: t = " in err and "done" in err
    simulate(oscillator(), [1, 0], 2.0, [0.0], dt=0.001, progress=False)
    assert capsys.readouterr().err == ""


def test_definition_digest_identifies_the_model():
    # the digest keys the compiled rates and Jacobians: equal for the same equations built
    # twice, different when a coefficient changes
    assert oscillator(2.0).definition_digest == oscillator(2.0).definition_digest
    assert oscillator(2.0).definition_digest != oscillator(2.5).definition_digest


def test_warm_cache_loads_the_rates_without_forming_them(monkeypatch):
    # A second process-like start (fresh model object, per-model memo empty) must load the
    # compiled rates by their identity, without forming the flat graph again.
    import symrotor.dynamics.simulation as sim

    model = oscillator(3.0, 0.1, name="osc_deferred")
    simulate(model, [1.0, 0.0], 1.0, 0.0, dt=0.01, progress=False)
    built = []
    original = sim._fast_model_function
    monkeypatch.setattr(sim, "_fast_model_function",
                        lambda *a: built.append(a) or original(*a))
    again = oscillator(3.0, 0.1, name="osc_deferred")
    res = simulate(again, [1.0, 0.0], 1.0, 0.0, dt=0.01, progress=False)
    assert built == [] and np.all(np.isfinite(res.states))


@pytest.mark.parametrize("method, order, steps", [
    # the fixed-step Dormand-Prince scheme: steps large enough that round-off (~1e-16 a
    # step, 512 steps) stays 1e3 below the error
    ("dop853", 8, (0.5, 0.25, 0.125)),
    # Adams-Bashforth-Moulton 6: its start (five DOP853 steps, eighth order) does not show
    ("adams", 6, (0.25, 0.125, 0.0625)),
])
def test_fixed_step_scheme_has_its_order(method, order, steps):
    """Against the closed form cos t: error ratio 2^order on halving the step, up to the
    next term. The largest error over 64 s (not the end value, which a phase and an
    amplitude error can cancel)."""
    model = oscillator()
    errors = []
    for dt in steps:
        res = simulate(model, [1.0, 0.0], 64.0, [0.0], dt=dt, method=method)
        errors.append(np.abs(res.state("q") - np.cos(res.t)).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, float(order), atol=0.3)
    assert res.method == method


def test_dop853_integrates_a_polynomial_in_time_exactly():
    """x' = sum_k t^k / k!, k <= 7: the eighth-order scheme's quadrature is exact for
    polynomials of degree 7 (Butcher's order conditions b . c^k = 1 / (k + 1)), so one
    step of 1 s lands on sum_k 1 / (k + 1)! to round-off."""
    x, u, t = ca.SX.sym("x"), ca.SX.sym("u", 0), ca.SX.sym("t")
    rate = sum(t**k / math.factorial(k) for k in range(8))
    model = SymbolicModel(ca.Function("f", [x, u, t], [rate]),
                          ca.Function("g", [x, u, t], [x]), ("x",), (), ("x",), name="poly")
    res = simulate(model, [0.0], 1.0, None, dt=1.0, method="dop853")
    exact = sum(1.0 / math.factorial(k + 1) for k in range(8))
    assert res.state("x")[-1] == pytest.approx(exact, abs=1e-14)
    assert res.method == "dop853"


def test_dop853_rotor_model_uses_its_default_steps_and_matches_rk4_finely():
    """Mathieu rotor model: DOP853 at its default 16 steps per revolution against RK4 at
    720 (RK4's own error there: (a^0.5 h Omega)^4 ~ 1e-10 relative per revolution)."""
    from symrotor.dynamics.simulation import DEFAULT_STEPS_PER_REV

    model = mathieu()
    span = 5 * model.revolution_period
    fine = simulate(model, [1.0, 0.0], span, None, steps_per_rev=720)
    res = simulate(model, [1.0, 0.0], span, None, method="dop853")
    assert res.t.size == 5 * DEFAULT_STEPS_PER_REV["dop853"] + 1
    np.testing.assert_allclose(res.states[-1], fine.states[-1], rtol=0,
                               atol=1e-6 * np.abs(fine.states).max())


# -- Adams-Bashforth-Moulton (method="adams") -----------------------------------------
def test_adams_weights_are_the_published_ones():
    """Hairer, Norsett & Wanner, Solving ODEs I (2nd ed.), Tables III.1.1 and III.1.2: the
    5-step Adams-Bashforth weights (1901, -2774, 2616, -1274, 251) / 720 and the 5-step
    Adams-Moulton weights (475, 1427, -798, 482, -173, 27) / 1440."""
    from symrotor.dynamics.simulation import ADAMS_SCHEMES

    scheme = ADAMS_SCHEMES["adams"]
    np.testing.assert_allclose(scheme.beta, np.array([1901, -2774, 2616, -1274, 251]) / 720,
                               rtol=1e-15)
    np.testing.assert_allclose(scheme.gamma,
                               np.array([475, 1427, -798, 482, -173, 27]) / 1440, rtol=1e-15)
    assert (scheme.order, scheme.history) == (6, 5)


def test_adams_integrates_a_polynomial_in_time_exactly():
    """x' = sum_k t^k / k!, k <= 5: the corrector integrates the quintic through its six
    nodes exactly, the DOP853 start is exact to degree 7, so 16 steps land on
    sum_k 2^(k+1) / (k + 1)! to round-off."""
    x, u, t = ca.SX.sym("x"), ca.SX.sym("u", 0), ca.SX.sym("t")
    rate = sum(t**k / math.factorial(k) for k in range(6))
    model = SymbolicModel(ca.Function("f", [x, u, t], [rate]),
                          ca.Function("g", [x, u, t], [x]), ("x",), (), ("x",), name="poly5")
    res = simulate(model, [0.0], 2.0, None, dt=0.125, method="adams")
    exact = sum(2.0 ** (k + 1) / math.factorial(k + 1) for k in range(6))
    assert res.t.size == 17
    assert res.state("x")[-1] == pytest.approx(exact, abs=1e-13)


def test_adams_history_carries_across_chunks_and_lands_on_t_final():
    """The Mathieu rotor model: one revolution per chunk (steps_per_rev) and the same step
    given as dt (chunks of 256 steps) do the same arithmetic, so their states agree to
    round-off whatever the chunk boundaries; the run ends on t_final with a shortened
    RK4 step; against RK4 at 720 steps per revolution."""
    from symrotor.dynamics.simulation import DEFAULT_STEPS_PER_REV

    model = mathieu()
    n = DEFAULT_STEPS_PER_REV["adams"]
    span = 7.3 * model.revolution_period
    per_rev = simulate(model, [1.0, 0.0], span, None, method="adams")
    by_dt = simulate(model, [1.0, 0.0], span, None, method="adams",
                     dt=model.revolution_period / n)
    assert per_rev.t[-1] == span and per_rev.t.size == math.ceil(7.3 * n) + 1
    np.testing.assert_allclose(per_rev.states, by_dt.states, rtol=0, atol=1e-13)
    fine = simulate(model, [1.0, 0.0], span, None, steps_per_rev=720)
    np.testing.assert_allclose(per_rev.states[-1], fine.states[-1], rtol=0,
                               atol=1e-4 * np.abs(fine.states).max())


def test_adams_outputs_and_closed_loop():
    """Outputs and inputs at every step start are the model's at the recorded state (the
    corrected state's evaluation), and a feedback law runs in the loop: the integral loop
    against its matrix exponential (ABM6's error ~ (freq dt)^6 per unit time)."""
    plant, law, A, c = integral_loop()
    z0 = np.array([0.0, 0.1])
    dt, span = 0.01, 10.0
    res = simulate(plant, [0.0], span, law, dt=dt, method="adams")
    z_star = -np.linalg.solve(A, c)
    exact = np.array([expm(A * t) @ (z0 - z_star) + z_star for t in res.t])
    np.testing.assert_allclose(res.state("x"), exact[:, 0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.state("xc"), exact[:, 1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.input("u"), 0.3 + 2.0 * res.state("xc"), atol=1e-14)
    np.testing.assert_allclose(res.outputs["u_seen"], res.input("u"), atol=1e-14)
    np.testing.assert_allclose(res.outputs["y"], res.state("x"), atol=1e-14)


def test_adams_short_runs_and_bad_step_counts():
    """Fewer steps than its history: the run is all starter (DOP853) steps, so it equals a
    DOP853 run; a revolution of fewer steps than the history is refused."""
    model = oscillator()
    short = simulate(model, [1.0, 0.0], 0.3, [0.0], dt=0.1, method="adams")
    dop = simulate(model, [1.0, 0.0], 0.3, [0.0], dt=0.1, method="dop853")
    np.testing.assert_array_equal(short.states, dop.states)
    with pytest.raises(ValueError, match="steps_per_rev > 5"):
        simulate(mathieu(), [1.0, 0.0], 1.0, None, method="adams", steps_per_rev=5)
