"""Trim on the toy helicopter (symrotor.examples.toy_helicopter): every code path of
trim.trim in seconds. The full helicopter's validation is in tests/validation."""

import math
import re

import casadi as ca
import numpy as np
import pytest

from symrotor.core.units import kts_to_ms
from symrotor.examples import toy_helicopter
from trim import TrimError, TrimProblem, TrimResult, trim
from trim.guess import glauert_inflow
from trim.solver import (
    CONTINUATION_HALVINGS,
    PILOT_CONTROLS,
    SOLVER_TOL,
    build_problem,
    trim_requirements,
)


@pytest.fixture(scope="module")
def model():
    return toy_helicopter()


@pytest.fixture(scope="module")
def trim80(model):
    return trim(model, kts_to_ms(80), harmonics=5)


def test_glauert_inflow_hover_and_high_speed_limits():
    ct = 0.005
    assert glauert_inflow(ct, 0.0, 0.0) == pytest.approx(math.sqrt(ct / 2), rel=1e-12)
    # high speed: nu -> ct / (2 mu) (Glauert's forward-flight limit), error O(nu^2/mu^2)
    mu = 0.4
    assert glauert_inflow(ct, mu, 0.0) == pytest.approx(ct / (2 * mu), rel=1e-3)


def test_cold_trim_converges_with_small_residuals(trim80):
    r = trim80
    assert r.converged
    assert r.max_residual < SOLVER_TOL
    assert r.solver["status"] == "Solve_Succeeded"
    # vertical force balance: mean thrust ~ weight (fuselage has no lift; drag tilts it)
    cfg = toy_helicopter().config
    assert 0.06 < r.thrust_coefficient_over_solidity < 0.08
    assert r.advance_ratio == pytest.approx(kts_to_ms(80) / (44.4 * 4.91), rel=0.01)
    assert set(r.controls) == set(PILOT_CONTROLS)
    assert np.all(r.inputs[4:] == 0.0)  # IBC held at zero
    assert r.power > 0 and cfg is not None


def test_orbit_is_a_periodic_solution_of_the_model(model, trim80):
    """The Galerkin residual is zero only in projection; the pointwise residual
    xdot - f(x) along the orbit must be small compared with each state's rate scale
    (it is the truncation error: harmonics above H that the physics generates)."""
    t = np.linspace(0, model.revolution_period, 50, endpoint=False)
    x = trim80.orbit(t)
    omega = model.rotor_speed
    x_next = trim80.orbit(t + model.revolution_period)
    assert np.allclose(x, x_next, atol=1e-12)  # periodic by construction
    # xdot by the orbit's own derivative (central difference with tiny step)
    h = 1e-6
    xdot = (trim80.orbit(t + h) - trim80.orbit(t - h)) / (2 * h)
    f = np.array([model.rhs(x[:, j], trim80.inputs, t[j]) for j in range(t.size)]).T
    peak = np.ptp(xdot, axis=1) + np.ptp(x, axis=1) * omega * 1e-2 + 1e-6
    rel = np.max(np.abs(xdot - f), axis=1) / peak
    assert np.max(rel) < 0.05


def test_simulation_from_trimmed_orbit_stays_on_orbit(model, trim80):
    from symrotor.dynamics.simulation import simulate

    T = model.revolution_period
    sim = simulate(model, trim80.orbit([0.0])[:, 0], 5 * T, trim80.inputs, method="cvodes",
                   rtol=1e-10, atol=1e-12, progress=False)
    assert sim.success
    ref = trim80.orbit(sim.t).T
    p2p = np.ptp(trim80.orbit(np.linspace(0, T, 72)), axis=1)
    # floor: 1e-4 in the state's own units (m/s, rad/s, rad, m, -) for states that
    # barely move; the bound: 5 % of the state's peak-to-peak along the orbit.
    dev = np.max(np.abs(sim.states - ref), axis=0)
    bad = {n: (d, p) for n, d, p in zip(model.state_names, dev, p2p, strict=True)
           if d > 0.05 * p + 1e-4}
    assert not bad, bad


def test_harmonic_truncation_converges(model, trim80):
    r7 = trim(model, kts_to_ms(80), harmonics=7, guess=trim80)
    for n in PILOT_CONTROLS:
        # 0.01 deg: far below control resolution, far above the solver tolerance
        assert abs(r7.controls[n] - trim80.controls[n]) < math.radians(0.01), n


def test_save_load_roundtrip_and_frames(model, trim80, tmp_path):
    path = trim80.save(tmp_path / "trim80")
    back = TrimResult.load(path)
    t = np.linspace(0, 0.3, 7)
    assert np.array_equal(back.orbit(t), trim80.orbit(t))
    assert back.controls == trim80.controls
    from symrotor.core.mbc import rotating_to_fixed_states

    fixed_ref = rotating_to_fixed_states(model, trim80.orbit(t).T, t).T
    assert np.allclose(trim80.orbit(t, frame="fixed"), fixed_ref, atol=1e-12)
    fig = trim80.plot()
    assert len(fig.axes) == 4


def test_opti_mode_adds_constraints_and_reproduces_trim(model, trim80):
    opti = ca.Opti()
    prob = build_problem(model, kts_to_ms(80), harmonics=5, opti=opti)
    opti.minimize(0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()
    u = np.asarray(sol.value(prob.inputs)).reshape(-1)
    # both solves reach the 1e-8 scaled tolerance on a well-conditioned square system
    assert np.allclose(u, trim80.inputs, atol=1e-6)


def test_trim_with_opti_is_deprecated_and_names_build_problem(model):
    with pytest.warns(DeprecationWarning, match="build_problem"):
        prob = trim(model, kts_to_ms(80), harmonics=5, opti=ca.Opti())
    assert isinstance(prob, TrimProblem)


def test_a_model_outside_the_contract_is_refused_saying_what_it_lacks(model):
    # a user-authored model without the inflow states, the tail control or a config
    lacking = model.replace(state_names=tuple(n if n not in ("nus", "nuc") else n + "_x"
                                              for n in model.state_names),
                            input_names=tuple("tail" if n == "theta_tr" else n
                                              for n in model.input_names),
                            config=None)
    with pytest.raises(ValueError) as err:
        trim(lacking, 10.0)
    message = str(err.value)
    for part in ("states nus, nuc", "inputs theta_tr", "HelicopterConfig",
                 "trim_requirements"):
        assert part in message
    assert trim_requirements(model) == []
    assert "rotating-frame" in " ".join(trim_requirements(model.with_frame("fixed")))


def test_trim_result_carries_its_flight_condition(trim80):
    fc = trim80.flight_condition
    assert fc.airspeed == trim80.airspeed and fc.airspeed_kts == pytest.approx(80.0)
    assert (fc.flight_path_angle, fc.sideslip) == (0.0, 0.0)


def test_bad_input_errors(model):
    with pytest.raises(ValueError, match="airspeed"):
        trim(model, -1.0)
    with pytest.raises(ValueError, match="airspeed"):
        trim(model, 500.0)
    with pytest.raises(ValueError, match="harmonics"):
        trim(model, 10.0, harmonics=2)
    with pytest.raises(ValueError, match="flight_path_angle"):
        trim(model, 10.0, flight_path_angle=1.0)


def test_infeasible_condition_raises_trim_error_with_suggestion(tmp_path):
    # a drag area 10x the default at 140 kt needs more thrust tilt than the rotor gives
    heavy = toy_helicopter(toy_helicopter().config.replace(fuselage={"drag_area": 10.0}))
    with pytest.raises(TrimError) as info:
        trim(heavy, kts_to_ms(190), harmonics=5, continuation=False, max_iter=60)
    err = info.value
    assert "drag_scale" in str(err)
    assert set(err.residuals) >= {"blade", "force", "moment"}
    assert "controls" in err.last_iterate and err.status


def test_a_failed_continuation_names_the_asked_speed_and_keeps_its_last_point():
    # Cold start and continuation both fail for the 10x drag area at 190 kt: the error
    # says which airspeed was asked, how far the continuation got (its step halved near
    # the edge), and carries that point (a converged trim below 190 kt); its residuals
    # are the failed step's.
    from symrotor.core.units import ms_to_kts

    heavy = toy_helicopter(toy_helicopter().config.replace(fuselage={"drag_area": 10.0}))
    with pytest.raises(TrimError) as info:
        trim(heavy, kts_to_ms(190), harmonics=5, max_iter=60)
    err, msg = info.value, str(info.value)
    assert msg.startswith("trim at 190.0 kt: the start from the analytic guess failed")
    found = re.search(r"continuation from hover in (\d+) steps of ([\d.]+) kt \(halved "
                      r"(\d+) times after failed steps\) solved up to ([\d.]+) kt, then: "
                      r"trim at ([\d.]+) kt", msg)
    assert found, msg
    steps, step, halvings, reached, failed = (float(g) for g in found.groups())
    assert steps * step == pytest.approx(190.0, abs=0.1 * steps)
    assert halvings == CONTINUATION_HALVINGS
    last = err.last_solved
    assert last is not None and last.converged and 0.0 < last.airspeed < kts_to_ms(190)
    assert reached == pytest.approx(ms_to_kts(last.airspeed), abs=0.05)
    # it gave up on a step halved every time allowed, from the last solved point
    assert failed - reached == pytest.approx(step / 2**CONTINUATION_HALVINGS, abs=0.1)
    assert "drag_scale" in msg and set(err.residuals) >= {"force"} and err.status


def test_sweep_keeps_finished_points_and_reports_failure(tmp_path, capsys):
    import json

    from trim import SweepResult, sweep

    heavy = toy_helicopter(toy_helicopter().config.replace(fuselage={"drag_area": 10.0}))
    speeds = kts_to_ms(np.array([0.0, 60.0, 190.0]))
    res = sweep(heavy, speeds, harmonics=5, path=tmp_path, continuation=False, max_iter=60)
    assert [round(p.airspeed, 6) for p in res.points] == [round(v, 6) for v in speeds[:2]]
    assert len(res.failures) == 1 and "drag_scale" in next(iter(res.failures.values()))
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert len(doc["points"]) == 2 and len(doc["failures"]) == 1
    assert len(list(tmp_path.glob("trim_*kt.npz"))) == 2
    assert "[sweep 3/3]" in capsys.readouterr().err
    assert len(res.plot_power().axes) == 1 and len(res.plot_controls().axes) == 2
    back = SweepResult.load(res.save(tmp_path / "sweep"))
    assert back.points[1].controls == res.points[1].controls


def test_drag_scale_rebuilds_model(model):
    from trim import with_drag_scale

    light = with_drag_scale(model, 0.5)
    assert light.config.fuselage.drag_scale == 0.5
    assert with_drag_scale(model, None) is model
    with pytest.raises(ValueError, match="drag_scale"):
        with_drag_scale(model, -1.0)
    v = kts_to_ms(120)
    # less drag, less power (parasite power ~ drag_scale V^3)
    assert trim(light, v, harmonics=5).power < trim(model, v, harmonics=5).power


def test_continuation_halvings_are_checked_first_and_zero_keeps_the_plain_steps():
    heavy = toy_helicopter(toy_helicopter().config.replace(fuselage={"drag_area": 10.0}))
    with pytest.raises(ValueError, match="continuation_halvings"):
        trim(heavy, kts_to_ms(190), harmonics=5, continuation_halvings=-1)
    with pytest.raises(TrimError) as info:
        trim(heavy, kts_to_ms(190), harmonics=5, max_iter=60, continuation_halvings=0)
    assert "(halved 0 times after failed steps)" in str(info.value)


def test_continuation_steps_land_on_the_airspeed_and_halve_from_the_last_solved_point():
    # A stand-in solver records the airspeeds tried: the steps of 10 m/s or less from
    # hover end exactly on the airspeed (no extra solve a round-off away), and a failing
    # step is retried at half the step from the last solved point, CONTINUATION_HALVINGS
    # times, before the continuation stops there.
    from trim.solver import _continue_from_hover

    tried = []

    def solve_at(v, start, limit=None):
        tried.append(v)
        if limit is not None and v > limit:
            raise TrimError(f"no trim at {v}", {}, "Infeasible_Problem_Detected", {})
        return v  # "the solution" is its airspeed

    for airspeed in (87.97, 108.5, 13.3):
        tried.clear()
        assert _continue_from_hover(solve_at, airspeed, 3) == airspeed
        steps = math.ceil(airspeed / 10.0)
        assert len(tried) == steps + 1 and tried[0] == 0.0 and tried[-1] == airspeed
        assert np.allclose(np.diff(tried), airspeed / steps)
    tried.clear()
    stop = _continue_from_hover(lambda v, s: solve_at(v, s, limit=56.0), 100.0, 3)
    assert stop.last_solved == 55.0 and stop.halvings == CONTINUATION_HALVINGS
    assert str(stop.error) == "no trim at 56.25"
    # 0..50 by 10; 60 fails: 55 (step 5) solves; 60 is not tried again: 57.5 (step
    # 2.5) fails, 56.25 (step 1.25, the third halving) fails: stop at 55
    assert tried == pytest.approx([0, 10, 20, 30, 40, 50, 60, 55, 57.5, 56.25])
    tried.clear()
    stop = _continue_from_hover(lambda v, s: solve_at(v, s, limit=-1.0), 100.0, 3)
    assert stop.last_solved is None and tried == [0.0]  # hover itself failed
