"""Power items of issue 13 (docs/performance.md): their closed forms and bad input.

References: the yawed-flow drag law -1/2 rho c c_d |U| U written out by hand; the
effective-radius tip loss B = 1 - sqrt(2 C_T) / N and momentum theory on the disk
B^2 pi R^2 (a steady hover inflow solved by bracketing); the transmission law
P_engine = P_shaft / eta + P_accessories. Configuration errors name the key.
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from symrotor.physics.aerodynamics import SectionGeometry, quasi_steady_section_loads
from symrotor.physics.inflow import effective_radius, momentum_thrust_coefficient
from symrotor.physics.params import AerodynamicsConfig, ConfigurationError, load_config
from symrotor.physics.power import BREAKDOWN_KEYS, engine_power

RHO, SOUND, CHORD, CD = 1.225, 340.3, 0.27, 0.011


def _drag_only(alpha, mach):
    """A section with drag only (c_l = c_m = 0): the loads are the drag alone."""
    return 0 * alpha, CD + 0 * alpha, 0 * alpha


@pytest.mark.parametrize("yawed", [True, False])
def test_yawed_flow_drag_acts_along_the_whole_relative_velocity(yawed):
    u = ca.SX.sym("u", 3)
    terms = AerodynamicsConfig(three_quarter_chord=False, pitch_damping=False,
                               apparent_mass=False, yawed_flow_drag=yawed)
    loads = quasi_steady_section_loads(u[0], u[1], 0.05, 0.0, SectionGeometry(chord=CHORD),
                                       RHO, SOUND, _drag_only, terms,
                                       u_r=u[2] if yawed else None)
    fun = ca.Function("f", [u], [ca.vertcat(loads.f_t, loads.f_n, loads.f_r)])
    for vel in ([150.0, -8.0, 60.0], [40.0, 3.0, -45.0], [-20.0, 5.0, 30.0]):
        vel = np.array(vel)
        seen = vel if yawed else np.array([vel[0], vel[1], 0.0])
        # the speed is regularised by VELOCITY_EPSILON = 1e-3 m/s: relative error
        # (1e-3 / 20 m/s)^2 / 2 = 1.25e-9 at the slowest section here
        rtol = 2e-9
        expected = -0.5 * RHO * CHORD * CD * np.linalg.norm(seen) * seen
        got = fun(vel).full().ravel()  # DM to numpy explicitly (not np.ravel of a DM)
        np.testing.assert_allclose(got, expected, rtol=rtol, atol=1e-12)
        # its power -F . U = 1/2 rho c c_d |U|^3: the profile power the radial flow adds
        power = -float(np.dot(got, seen))
        assert power == pytest.approx(0.5 * RHO * CHORD * CD * np.linalg.norm(seen)**3,
                                      rel=rtol)


def test_effective_radius_and_momentum_on_the_effective_disk():
    ct, n = 0.0050, 4
    b = effective_radius(ct, n)
    # |C_T| regularised by TIP_LOSS_EPSILON = 1e-6: relative 2e-8 in sqrt(C_T)
    assert b == pytest.approx(1 - math.sqrt(2 * ct) / n, rel=1e-9)
    assert momentum_thrust_coefficient(ct, n, False) == ct
    assert momentum_thrust_coefficient(ct, n, True) == pytest.approx(ct / b**2, rel=1e-12)
    # steady hover inflow of the uniform momentum balance 2 lambda^2 = C_T / B^2: the
    # induced power T v is 1 / B times the ideal one (kappa = 1 / B, about 1.025 here)
    lam = brentq(lambda x: 2 * x**2 - momentum_thrust_coefficient(ct, n, True), 1e-6, 1.0,
                 xtol=1e-15, rtol=1e-15)
    kappa = lam / math.sqrt(ct / 2)
    assert kappa == pytest.approx(1 / b, rel=1e-9)
    assert 1.02 < kappa < 1.03


def test_engine_power_is_shaft_power_over_efficiency_plus_accessories():
    cfg = load_config().replace(transmission={"efficiency": 0.95, "accessory_power": 8e3})
    assert engine_power(cfg, 300e3) == pytest.approx(300e3 / 0.95 + 8e3, rel=1e-15)
    ideal = cfg.replace(transmission={"efficiency": 1.0, "accessory_power": 0.0})
    assert engine_power(ideal, 300e3) == 300e3
    assert BREAKDOWN_KEYS == ("induced", "profile", "parasite", "tail_rotor",
                              "transmission_and_accessories", "climb")


def test_parasite_drag_area_is_the_breakdown_total():
    cfg = load_config()
    items = sum(getattr(cfg.drag, k) for k in cfg.drag.ITEMS)
    assert cfg.parasite_drag_area == pytest.approx(cfg.fuselage.drag_area + items, rel=1e-15)
    bare = cfg.replace(drag=dict.fromkeys(cfg.drag.ITEMS, 0.0))
    assert bare.parasite_drag_area == cfg.fuselage.drag_area  # today's single drag area
    assert cfg.replace(fuselage={"drag_scale": 0.5}).parasite_drag_area == pytest.approx(
        0.5 * cfg.parasite_drag_area, rel=1e-15)


@pytest.mark.parametrize("section, key, value, message", [
    ("drag", "hub", -0.1, "drag.hub = -0.1 is out of range: must be in [0.0"),
    ("drag", "landing_gear", -1.0, "drag.landing_gear = -1.0 is out of range"),
    ("drag", "miscellaneous", float("nan"), "drag.miscellaneous"),
    ("fuselage", "drag_area", -0.5, "fuselage.drag_area = -0.5 is out of range"),
    ("tail_rotor", "fin_blockage_area", -0.2, "tail_rotor.fin_blockage_area = -0.2"),
    ("transmission", "efficiency", 0.0, "transmission.efficiency = 0.0 is out of range: "
                                        "must be in (0.0, 1.0]"),
    ("transmission", "efficiency", 1.01, "transmission.efficiency = 1.01 is out of range"),
    ("transmission", "accessory_power", -5.0, "transmission.accessory_power = -5.0"),
])
def test_bad_power_items_are_refused_naming_the_key(tmp_path, section, key, value, message):
    with pytest.raises(ConfigurationError, match=_literal(message)):
        load_config().replace(**{section: {key: value}})
    # and from a configuration file (nan has no TOML literal but "nan")
    path = tmp_path / "bad.toml"
    path.write_text(f"[{section}]\n{key} = {value!r}\n".replace("'", ""))
    with pytest.raises(ConfigurationError, match=_literal(message)):
        load_config(path)


def test_flags_must_be_booleans():
    with pytest.raises(ConfigurationError, match="tip_loss"):
        load_config().replace(rotor={"tip_loss": 1})
    with pytest.raises(ConfigurationError, match="yawed_flow_drag"):
        load_config().replace(rotor={"aerodynamics": {"yawed_flow_drag": "yes"}})


def _literal(text: str) -> str:
    import re

    return re.escape(text)
