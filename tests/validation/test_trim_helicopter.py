"""Harmonic-balance trim of the real helicopter (``symrotor.default_helicopter()``).

Issue 5's "Must show" on the coupled BO-105-like model: cold-start trims from hover
to 160 kt (and 170 kt with half the fuselage drag, as the paper does), hover power
against momentum theory plus profile power, C_T/sigma against the weight and the
paper, the power bucket, simulation from the trimmed orbit, harmonic truncation,
bad input and an infeasible condition. One model instance serves the module (the
trim evaluates the model in CasADi's virtual machine: nothing is compiled except
the RK4 simulation chunk, ~1 s). The time-marching trim that gives the same controls
is in benchmarks/trim.py (it takes minutes of simulation).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from symrotor import default_helicopter
from symrotor.core.units import deg, kts_to_ms
from symrotor.dynamics.simulation import simulate
from symrotor.physics.airframe.loads import SURFACE_CROSSFLOW_DRAG, SURFACE_PROFILE_DRAG
from trim import TrimError, sweep, trim, with_drag_scale
from trim.solver import PILOT_CONTROLS, SOLVER_TOL

COLD_SPEEDS_KTS = (0, 40, 60, 80, 120, 140, 160)


@pytest.fixture(scope="module")
def model():
    return default_helicopter()


@pytest.fixture(scope="module")
def cold_trims(model):
    """Every point from the analytic guess (no continuation, no user guess)."""
    return {v: trim(model, kts_to_ms(v), continuation=False) for v in COLD_SPEEDS_KTS}


@pytest.fixture(scope="module")
def trim170(model):
    return trim(with_drag_scale(model, 0.5), kts_to_ms(170), continuation=False)


@pytest.mark.slow
def test_cold_trims_converge_from_hover_to_160_kt_and_170_kt_reduced_drag(model, cold_trims,
                                                                           trim170):
    for v, r in list(cold_trims.items()) + [(170, trim170)]:
        assert r.converged, v
        assert r.solver["status"] == "Solve_Succeeded", v
        assert r.max_residual <= SOLVER_TOL, v
        assert np.all(r.inputs[len(PILOT_CONTROLS):] == 0.0)  # IBC off
    # Advance ratios the paper quotes (Figs. 2, 14, text): 0.188, 0.330, 0.40 at 80, 140
    # and 170 kt, printed to 2-3 digits: they are V / (Omega R) of this rotor (1 %). The
    # model's mu is the hub's in-plane speed, V cos(alpha_s) / (Omega R), with the shaft
    # incidence alpha_s of the trim: below 20 deg (cos > 0.94) at these speeds.
    omega_r = model.config.rotor.rotor_speed * model.config.rotor.radius
    for r, mu_paper in ((cold_trims[80], 0.188), (cold_trims[140], 0.330), (trim170, 0.40)):
        assert r.airspeed / omega_r == pytest.approx(mu_paper, rel=0.01)
        assert 0.94 < r.advance_ratio / (r.airspeed / omega_r) <= 1.0 + 1e-9


@pytest.mark.slow
def test_hover_power_is_momentum_plus_profile_power(model, cold_trims):
    """Main-rotor hover power = kappa T v_ideal + sigma c_d / 8 rho A (Omega R)^3 (1 - x0^4).

    Pitt-Peters inflow is uniform in hover and, with tip loss, balances the thrust on
    the effective disk B^2 pi R^2 (B = 1 - sqrt(2 C_T) / N, docs/performance.md), so
    the induced part is kappa = 1 / B times momentum theory's T sqrt(T / (2 rho A)).
    The profile part is bracketed by Padfield's drag fit (bo105.md) between its
    zero-lift value 0.0074 and its value at the blade's mean lift coefficient
    6 C_T / sigma / (1 - x0^3) (the section incidence varies along the twisted blade
    between these). The energy method's induced power (load times induced velocity)
    is kappa times the ideal power too: the inflow is uniform, so the loads' work on
    it is T v to within the in-plane components of the induced flow, which the shaft
    tilt and coning (a few degrees) make a fraction of a percent.
    """
    r = cold_trims[0]
    cfg = model.config
    rho, radius = cfg.environment.density, cfg.rotor.radius
    area, tip_speed = math.pi * radius**2, model.rotor_speed * radius
    sigma, x0 = cfg.rotor.solidity, cfg.rotor.root_cutout
    thrust = r.thrust_coefficient_over_solidity * sigma * rho * area * tip_speed**2
    ct = thrust / (rho * area * tip_speed**2)
    kappa = 1 / (1 - math.sqrt(2 * ct) / cfg.rotor.n_blades)
    # momentum theory's hover inflow on the effective disk, exact for steady Pitt-Peters
    # (solver tolerance)
    assert r.inflow["nu0"] == pytest.approx(kappa * math.sqrt(ct / 2), rel=1e-6)
    ideal = thrust * math.sqrt(thrust / (2 * rho * area))
    induced = kappa * ideal
    assert r.power_breakdown["induced"] == pytest.approx(induced, rel=0.01)
    alpha_mean = 6 * r.thrust_coefficient_over_solidity / (cfg.rotor.lift_slope * (1 - x0**3))
    cd_low, cd_high = 0.0074, 0.0074 + 0.00961 * alpha_mean + 0.29395 * alpha_mean**2
    profile = sigma / 8 * rho * area * tip_speed**3 * (1 - x0**4)
    assert induced + cd_low * profile < r.power_main < induced + cd_high * profile
    # figure of merit of the model in hover (main rotor): 1 / kappa at zero profile power
    fm = ideal / r.power_main
    assert fm == pytest.approx(ideal / (induced + (r.power_main - induced)), rel=1e-12)
    assert 0.6 < fm < 1 / kappa
    # the tail rotor takes a few percent (its thrust balances the main-rotor torque)
    assert 0.02 < r.power_tail / r.power_main < 0.10


@pytest.mark.slow
@pytest.mark.parametrize("speed_kts", [0, 80, 140])
def test_energy_balance_of_the_power_breakdown(model, cold_trims, speed_kts):
    """Issue 13: induced + profile + parasite + tail_rotor + climb = shaft power.

    The breakdown is an energy method over the trimmed revolution, independent of the
    torque the shaft power comes from: the blade stations' loads times the induced
    velocity (induced) and times the velocity relative to the air (profile), the
    airframe's loads times its velocity (parasite), the weight's work (climb, 0 in
    level flight) and the tail rotor's own shaft power. Over a periodic orbit the
    shaft's work equals these but for what the energy method leaves out: the blades'
    structural damping, the apparent-mass forces' work and the time-discretisation of
    the revolution's mean (each well below 1 %); the issue asks for 3 %.
    """
    r = cold_trims[speed_kts]
    b = r.power_breakdown
    assert set(b) == {"induced", "profile", "parasite", "tail_rotor",
                      "transmission_and_accessories", "climb"}
    rotor = b["induced"] + b["profile"] + b["parasite"] + b["tail_rotor"] + b["climb"]
    assert rotor == pytest.approx(r.power, rel=0.03)
    assert b["tail_rotor"] == r.power_tail
    assert abs(b["climb"]) < 1e-3 * r.power  # level flight: the path equation holds
    assert b["induced"] > 0 and b["profile"] > 0
    if speed_kts == 0:
        assert abs(b["parasite"]) < 0.01 * r.power  # no airspeed, no parasite drag
    else:
        # parasite power against the flat-plate estimate 1/2 rho V^3 f, f the drag
        # breakdown's total: a lower bound (the fuselage's plan-view area at the trim's
        # angle of attack and the tail surfaces' drag only add to it);
        # the upper bound adds those two at the trimmed angle of attack, and 2 % for the
        # tail surfaces' induced drag and the tail rotor thrust's work in the sideslip
        cfg = model.config
        v, rho = r.airspeed, cfg.environment.density
        alpha = r.attitude["angle_of_attack"]
        flat_plate = 0.5 * rho * v**3 * cfg.parasite_drag_area
        surfaces = sum(s.area * (SURFACE_PROFILE_DRAG + SURFACE_CROSSFLOW_DRAG
                                 * math.sin(abs(alpha) + abs(s.incidence))**2)
                       for s in (cfg.horizontal_tail, cfg.vertical_fin))
        extra = 0.5 * rho * v**3 * (cfg.fuselage.vertical_drag_area * math.sin(alpha)**2
                                    + surfaces)
        assert flat_plate < b["parasite"] < 1.02 * (flat_plate + extra)
    summary = r.summary()
    assert summary["engine_power_kw"] == pytest.approx(
        (r.power + b["transmission_and_accessories"]) / 1e3, rel=1e-12)
    assert summary["power_breakdown_kw"]["induced"] == pytest.approx(b["induced"] / 1e3,
                                                                     rel=1e-12)


@pytest.mark.slow
def test_thrust_coefficient_matches_weight_and_paper(model, cold_trims):
    cfg = model.config
    rho, radius = cfg.environment.density, cfg.rotor.radius
    weight = cfg.fuselage.mass * cfg.environment.gravity
    ct_weight = weight / (rho * math.pi * radius**2 * (model.rotor_speed * radius) ** 2)
    hover = cold_trims[0].thrust_coefficient_over_solidity
    # hover: thrust = weight but for the small tail-rotor and hub vertical forces: 1 %
    assert hover == pytest.approx(ct_weight / cfg.rotor.solidity, rel=0.01)
    # the paper's C_T/sigma = 0.071 (Results) at the default weight; its weight and
    # rotor data are not all published, so 3 %. Up to 80 kt the fuselage drag is below
    # 5 % of the weight and the thrust is the weight; above, the thrust also carries
    # the drag and the tailplane download (C_T/sigma 0.075 at 160 kt).
    for v in (0, 40, 60, 80):
        assert cold_trims[v].thrust_coefficient_over_solidity == pytest.approx(0.071,
                                                                               rel=0.03)
    assert cold_trims[160].thrust_coefficient_over_solidity > hover


@pytest.mark.slow
def test_power_curve_minimum_between_40_and_90_kt(cold_trims):
    speeds = np.array(COLD_SPEEDS_KTS, float)
    power = np.array([cold_trims[v].power for v in COLD_SPEEDS_KTS])
    k = int(np.argmin(power))
    assert 0 < k < speeds.size - 1  # an interior minimum: the power bucket
    # vertex of the parabola through the lowest sample and its neighbours
    v3, p3 = speeds[k - 1:k + 2], power[k - 1:k + 2]
    a, b, _ = np.polyfit(v3, p3, 2)
    v_min = -b / (2 * a)
    assert a > 0 and 40.0 < v_min < 90.0
    # hover and high speed need much more power than the bucket (induced, parasite)
    assert power[0] > 1.4 * power[k] and power[-1] > 2 * power[k]


@pytest.mark.slow
def test_trim_trends_are_physical(cold_trims):
    """Above 40 kt the disk must tilt further forward as drag grows (fuselage pitch
    down, forward cyclic, theta1s < 0 in the shared convention); the collective
    has the bucket shape of the power."""
    fwd = [v for v in COLD_SPEEDS_KTS if v >= 40]
    pitch = [cold_trims[v].attitude["pitch"] for v in fwd]
    cyclic = [cold_trims[v].controls["theta1s"] for v in fwd]
    assert np.all(np.diff(pitch) < 0) and np.all(np.diff(cyclic) < 0)
    collective = {v: cold_trims[v].controls["theta0"] for v in COLD_SPEEDS_KTS}
    assert collective[80] < collective[0] and collective[80] < collective[160]
    # root-extrapolated collective of a -8 deg twisted blade: 8-22 deg over the range
    # (a plausibility range; 160 kt is beyond the BO-105's never-exceed speed of about
    # 145 kt, and its advancing tip, M ~ 0.88, is far past the NACA 23012's drag
    # divergence at M = 0.69: about 20.5 deg there)
    # (160 kt is outside the plausibility range: with the drag breakdown of issue 13 the
    # model needs about 940 kW there, beyond the aircraft's installed power; only the
    # bucket is asserted for it)
    inside = {v: deg(c) for v, c in collective.items() if v <= 140}
    assert all(8.0 < c < 22.0 for c in inside.values()), inside


@pytest.mark.slow
def test_simulation_from_trimmed_orbit_stays_on_orbit(model, cold_trims):
    """Five revolutions of the nonlinear model (compiled RK4, 72 steps/rev) from
    x*(0) with the trimmed controls. Per state, the largest deviation from x*(t) is
    compared with that state's peak-to-peak along the orbit plus a floor in its own
    units. Measured: below 1 % for blades and inflow, ~2 % for the body velocities
    (the slow flight-dynamic drift started by the O(1e-4) truncation error); 5 % is
    allowed. A trim error of 0.1 deg in a control gives ratios of order 1 or more."""
    r = cold_trims[80]
    period = model.revolution_period
    sim = simulate(model, r.orbit(0.0)[:, 0], 5 * period, r.inputs, progress=False)
    assert sim.success
    deviation = np.max(np.abs(sim.states.T - r.orbit(sim.t)), axis=1)
    p2p = np.ptp(r.orbit(np.linspace(0, period, 144, endpoint=False)), axis=1)
    omega_r = model.rotor_speed * model.config.rotor.radius
    floor = []
    for name in model.state_names:
        if name in ("u", "v", "w"):
            floor.append(0.01)  # m/s
        elif name in ("p", "q", "r", "phi", "theta", "psi_f"):
            floor.append(1e-3)  # rad/s, rad
        elif name.startswith(("nu", "nu_tr")):
            floor.append(1e-4)  # inflow ratio
        elif name.endswith("_dot"):
            floor.append(1e-3 * omega_r)  # modal rates
        else:
            floor.append(1e-3)  # modal coordinates
    ratio = deviation / (p2p + np.array(floor))
    worst = int(np.argmax(ratio))
    assert ratio[worst] < 0.05, (model.state_names[worst], ratio[worst])


@pytest.mark.slow
@pytest.mark.parametrize("speed_kts", [80, 140])
def test_harmonic_truncation_converges(model, cold_trims, speed_kts):
    """Default H = 2N + 1 = 9 against H = 11: the blade spectrum decays fast, so the
    controls and attitudes move by < 0.01 deg (measured ~3e-4 deg at 80 kt)."""
    low = cold_trims[speed_kts]
    high = trim(model, kts_to_ms(speed_kts), harmonics=low.harmonics + 2, guess=low)
    assert high.converged
    for name in PILOT_CONTROLS:
        assert abs(deg(high.controls[name] - low.controls[name])) < 0.01, name
    for name in ("pitch", "roll"):
        assert abs(deg(high.attitude[name] - low.attitude[name])) < 0.01, name
    assert high.power == pytest.approx(low.power, rel=1e-4)


def test_bad_input_is_refused_before_solving(model):
    v_max = 0.5 * model.rotor_speed * model.config.rotor.radius
    for bad in (-1.0, float("nan"), float("inf"), 1.01 * v_max, 1000.0):
        with pytest.raises(ValueError, match="airspeed"):
            trim(model, bad)
    # 4 blades: the harmonics N-1, N, N+1 must be there for the 4/rev hub loads
    with pytest.raises(ValueError, match="harmonics must be an integer >= N \\+ 1 = 5"):
        trim(model, 40.0, harmonics=3)
    with pytest.raises(ValueError, match="rotating-frame"):
        trim(model.with_frame("fixed"), 40.0)


@pytest.mark.slow
def test_infeasible_condition_gives_clear_error_and_writes_nothing_half(model, tmp_path):
    """Ten times the fuselage drag at 160 kt: the disk would have to tilt by ~60 deg.
    IPOPT reports local infeasibility (44 iterations, measured); the error names the
    equations that stay unbalanced (the forces) and suggests what to try."""
    heavy = with_drag_scale(model, 10.0)
    with pytest.raises(TrimError) as info:
        trim(heavy, kts_to_ms(160), continuation=False, max_iter=8)
    err = info.value
    assert "did not converge" in str(err) and "drag_scale = 10" in str(err)
    assert set(err.residuals) >= {"force", "moment", "blade", "main_inflow", "flight_path"}
    assert set(err.last_iterate["controls"]) == set(PILOT_CONTROLS)
    out = tmp_path / "sweep"
    res = sweep(heavy, [kts_to_ms(160)], path=out, progress=False, continuation=False)
    assert res.points == () and len(res.failures) == 1
    message = next(iter(res.failures.values()))
    assert "Infeasible" in message and "force" in message
    doc = json.loads((out / "summary.json").read_text())
    assert doc["points"] == [] and len(doc["failures"]) == 1
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]  # no partial files


BEFORE_ISSUE_13 = Path(__file__).parent / "data" / "trim_80kt_before_issue13.json"


@pytest.mark.slow
def test_neutral_power_items_reproduce_the_trim_without_them():
    """Issue 13: tip loss off, no yawed-flow drag, every [drag] item 0, no tail-rotor tip
    loss or fin blockage give the trim of the model before those items existed.

    Reference: the 80 kt trim computed by the code of commit a12215c (the model before
    issues 13 and 14, data file beside this test), its airfoil interpolant patched to the
    quintic-in-alpha spline of today's table (the data file says so). The neutral values
    leave the equations as they were (the items drop out of the expression graph), so the
    same solver from the same start lands on the same iterate; 1e-8 deg is what the issue
    asks, far below the solver's scaled tolerance of 1e-8 on the residuals."""
    ref = json.loads(BEFORE_ISSUE_13.read_text())
    from symrotor.physics.params import load_config

    cfg = load_config()
    neutral = cfg.replace(rotor={"tip_loss": False, "aerodynamics": {"yawed_flow_drag": False}},
                          tail_rotor={"tip_loss": False, "fin_blockage_area": 0.0},
                          drag=dict.fromkeys(cfg.drag.ITEMS, 0.0),
                          transmission={"efficiency": 1.0, "accessory_power": 0.0})
    r = trim(default_helicopter(neutral), kts_to_ms(ref["airspeed_kts"]), continuation=False)
    assert r.converged and r.solver["status"] == ref["status"] == "Solve_Succeeded"
    for name, value in ref["controls_deg"].items():
        assert deg(r.controls[name]) == pytest.approx(float(value), abs=1e-8), name
    for name in ("pitch", "roll"):
        assert deg(r.attitude[name]) == pytest.approx(float(ref["attitude_deg"][name]),
                                                      abs=1e-8), name
    assert r.power == pytest.approx(float(ref["power_w"]), rel=1e-9)
    # the ideal transmission: the engine delivers the shaft power
    assert r.engine_power == r.power
