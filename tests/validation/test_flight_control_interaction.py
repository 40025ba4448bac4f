"""Issue 19: the attitude-hold SAS closed together with the HHC loop (default helicopter).

1. ``with_attitude_hold`` closes the SAS on the linear model as A + B_sas K_sas, C + D_sas
   K_sas, coefficient by coefficient; checked at sample times against the same products
   of the plant's matrices evaluated there (round-off: sums of a few O(|A|) products,
   1e-12 relative).
2. (slow: compiles the SAS model) That closure is the linearization of
   ``default_helicopter(stability_augmentation=sas)`` itself: the SAS is linear in the
   fuselage states and adds to the inputs, so the two Floquet spectra must agree. They
   come from separate Fourier fits of sampled Jacobians (A_sas sampled, against A and B
   sampled and combined) whose highest resolved harmonic is not negligible (the
   linearization warns of it): they agree to that aliasing level, measured 7.5e-5
   relative on the exponents; asserted 3e-4 relative plus 1e-6 1/s.
3. The mode tables: participation shares partition each mode (body + rotor + controller
   = 1), and the discrete HHC loop leaves the body modes of the open loop in place, with
   their names
   (the IBC harmonics reach the fuselage as 4/rev hub loads only, docs/equations.md
   hub-load filtering; measured difference up to about 2e-4 1/s, on the heave
   subsidence, 2026-12-25; asserted 2e-3).
"""

import warnings

import numpy as np
import pytest

from design.controllers import DEFAULT_ATTITUDE_HOLD, SAS_INPUTS, with_attitude_hold
from design.interaction import interaction_modes
from design.tmatrix import CG_OUTPUTS, IBC_INPUTS
from symrotor.dynamics.linearization import linearize


@pytest.fixture(scope="module")
def plant_with_sas_inputs(helicopter_80kt):
    h = helicopter_80kt
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*highest harmonic.*")
        return linearize(h.model, h.trim, "fixed", inputs=IBC_INPUTS + SAS_INPUTS,
                         outputs=CG_OUTPUTS)


def test_attitude_hold_closed_on_the_linear_model(plant_with_sas_inputs):
    plant = plant_with_sas_inputs
    sas = DEFAULT_ATTITUDE_HOLD
    closed = with_attitude_hold(plant, sas)
    names = list(plant.state_names)
    K = np.zeros((3, len(names)))
    K[0, names.index("phi")], K[0, names.index("p")] = sas.k_phi, sas.k_p
    K[1, names.index("theta")], K[1, names.index("q")] = -sas.k_theta, -sas.k_q
    K[2, names.index("r")] = sas.k_r
    cols = [list(plant.input_names).index(u) for u in SAS_INPUTS]
    for t in np.linspace(0.0, plant.period, 5):
        A = plant.A(t) + plant.B(t)[:, cols] @ K
        C = plant.C(t) + plant.D(t)[:, cols] @ K
        np.testing.assert_allclose(closed.A(t), A, atol=1e-12 * np.abs(A).max())
        np.testing.assert_allclose(closed.C(t), C, atol=1e-12 * np.abs(C).max())


@pytest.mark.slow
def test_attitude_hold_closure_is_the_linearized_sas_model(helicopter_80kt,
                                                           plant_with_sas_inputs):
    import trim
    from symrotor import default_helicopter
    from symrotor.core.units import kts_to_ms

    model = default_helicopter(stability_augmentation=DEFAULT_ATTITUDE_HOLD)
    tr = trim.trim(model, kts_to_ms(80.0))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*highest harmonic.*")
        direct = linearize(model, tr, "fixed", inputs=IBC_INPUTS + SAS_INPUTS,
                           outputs=CG_OUTPUTS)
    a = np.sort(direct.floquet().exponents.real)
    b = np.sort(with_attitude_hold(plant_with_sas_inputs,
                                   DEFAULT_ATTITUDE_HOLD).floquet().exponents.real)
    print(f"largest relative difference {np.max(np.abs(a - b) / np.abs(b)):.2e}")
    np.testing.assert_allclose(a, b, rtol=3e-4, atol=1e-6)


def test_mode_tables_with_and_without_each_loop(helicopter_80kt, plant_with_sas_inputs):
    h = helicopter_80kt
    res = interaction_modes(plant_with_sas_inputs, sas=DEFAULT_ATTITUDE_HOLD,
                            rotor_speed=h.model.rotor_speed, airspeed_kts=80.0)
    print(res.table(6))
    for i in range(len(res.configurations)):
        total = res.body_share[i] + res.rotor_share[i] + res.controller_share[i]
        np.testing.assert_allclose(total, 1.0, atol=1e-9)
    open_loop = res.configurations.index("open loop")
    discrete = res.configurations.index("HHC discrete")
    assert res.controller_share[open_loop].max() == 0.0  # no controller states
    body = lambda i: np.sort_complex(res.exponents[i][res.body_share[i] > 0.9])
    a, b = body(open_loop), body(discrete)
    assert a.size == b.size and a.size >= 3  # phugoid pair and a real body mode at least
    assert np.abs(a.real - b.real).max() < 2e-3
    # the sampled-data modes carry the names of the plain plant's modes (issue 12's
    # names, matched by the MAC of their plant part): the body modes keep theirs
    named = lambda i: sorted(n for n, share in zip(res.names[i], res.body_share[i],
                                                   strict=True) if share > 0.9)
    assert named(discrete) == named(open_loop)
    assert all(named(open_loop))
