"""Issue 19 "Must show": sampled-data stability of the discrete T-matrix controller on the
default helicopter at 80 kt (nonlinear simulation against the hybrid periodic model).

The controller: 1-revolution window, update at the window end, inputs held, K from the
HTF T-matrix with R = 0 (K = T^-1). The loop gain is chosen from the hybrid model
itself, so the test does not depend on today's aerodynamics: the crossing alpha_c where
the controller multipliers leave the unit circle (bisection), then alpha = 0.9 alpha_c
(stable) and 1.5 alpha_c (unstable).

Independent path: the nonlinear model is marched by RK4 (72 steps per revolution) from
the trimmed orbit, and its window estimates are the trapezoid rule on the recorded
outputs; the hybrid model is the fixed-frame linearization, its flow integrated by
DOP853 and the estimate as the exact integral. They differ by the nonlinearity
(inputs below 0.3 deg here, see N_UPDATES_UNSTABLE), the O(h^2) trapezoid and RK4
errors and the linearization's
Fourier fits. Checks:

1. Every window estimate of the run equals the hybrid model's forced response (the
   baseline 4/rev of the trim orbit as forcing) within 1 % of the baseline plus 2 % of
   the estimate itself (measured on the current model, 2026-12-25: the error is 0.10 %
   of the baseline in the stable case; 0.68 of the bound at most in the unstable one,
   where it reaches 7.3 % of the baseline as the estimate grows to 6.5 times it).
2. The dominant multiplier measured in the run: a least-squares fit of the command
   recursion c_{k+1} = A c_k + b over the run; its largest eigenvalue must be the
   hybrid model's largest controller multiplier within 5 % in modulus and lie on the
   same side of the unit circle. (The fit sees six commands of a 42-state loop: the
   other controller pair, |mu| within ~15 % of the dominant one, and the plant
   transient bias it; measured 0.8 % and 2.9 %.)
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from design.discrete import (
    DiscreteHHC,
    critical_alpha,
    sampled_data_flow,
    sampled_data_loop,
    sampled_data_stability,
    simulate_discrete_loop,
)
from design.hhc import hhc_gain
from design.tmatrix import CG_OUTPUTS, IBC_INPUTS

N_UPDATES = 14
# The unstable loop's commands grow by |mu| ~ 1.5 an update: 0.28 deg after 12 updates,
# 0.61 deg after 14 (measured before issue 13's power items; with them 0.31 deg after 12,
# so 11 are compared; with issues 11 and 14 too, 0.18 deg after 11). Beyond about 0.3 deg
# the nonlinear run departs from the linear prediction by more than the 2 % the bound
# allows (5 % measured at 0.6 deg: with the static-stall table the 4/rev response
# depends on the IBC amplitude), so the unstable case is compared over the updates that
# stay in the linear range.
N_UPDATES_UNSTABLE = 11


@pytest.fixture(scope="module")
def discrete_80(helicopter_80kt):
    h = helicopter_80kt
    K = hhc_gain(h.t_matrix.matrix, None, 0.0)
    c = DiscreteHHC(K, 4, h.model.rotor_speed, 1.0, 1, 0, "hold", CG_OUTPUTS, IBC_INPUTS)
    flow = sampled_data_flow(h.plant, c)
    alpha_c = critical_alpha(h.plant, c, flow=flow, rtol=1e-4)
    assert alpha_c is not None
    return h, c, flow, alpha_c


def _fitted_multiplier(commands):
    """Largest eigenvalue of A in c_{k+1} = A c_k + b (least squares over the run)."""
    S0 = np.hstack([commands[:-1], np.ones((len(commands) - 1, 1))])
    X, *_ = np.linalg.lstsq(S0, commands[1:], rcond=None)
    ev = np.linalg.eigvals(X[:-1].T)
    return ev[np.argmax(np.abs(ev))]


@pytest.mark.parametrize("factor", [0.9, 1.5])
def test_hybrid_multipliers_against_the_nonlinear_run(discrete_80, factor):
    h, c0, flow, alpha_c = discrete_80
    c = replace(c0, alpha=factor * alpha_c)
    loop = sampled_data_loop(h.plant, c, flow=flow)
    stab = sampled_data_stability(loop)
    mu = stab.controller_max_multiplier_modulus
    assert (mu < 1.0) == (factor < 1.0)
    n_updates = N_UPDATES if factor < 1.0 else N_UPDATES_UNSTABLE
    sim = simulate_discrete_loop(h.model, h.trim, c, n_updates * c.update_period)
    assert sim.diverged_at is None
    assert np.rad2deg(np.abs(sim.commands).max()) < 0.3  # inside the linear range
    predicted = loop.estimates(h.baseline, n_updates)
    error = np.linalg.norm(sim.estimates - predicted, axis=1)
    bound = 0.01 * np.linalg.norm(h.baseline) + 0.02 * np.linalg.norm(predicted, axis=1)
    print(f"alpha = {c.alpha:.4g} ({factor} alpha_c): controller max |mu| {mu:.4f}; "
          f"estimate error / bound max {np.max(error / bound):.3f}")
    assert np.all(error < bound)
    fitted = _fitted_multiplier(sim.commands)
    print(f"  multiplier fitted to the run {fitted:.4f} (|.| {abs(fitted):.4f}), hybrid "
          f"{stab.controller_multipliers[0]:.4f}")
    assert abs(fitted) == pytest.approx(mu, rel=0.05)
    assert (abs(fitted) < 1.0) == (mu < 1.0)


STUDY_KEYS = {"airspeed_kts", "r", "baseline_p2p", "final_p2p", "reduction_percent",
              "time_to_90_percent_s", "open_loop_max_real", "floquet_max_real",
              "controller_max_real", "lti_max_real", "lti_controller_max_real",
              "torsion_max_real", "alpha", "ibc_deg"}


@pytest.mark.parametrize("controller", ["discrete", "adaptive"])
def test_study_command_json_for_the_sampled_data_controllers(capsys, controller):
    """The study's keys plus controller, update_period_s and the multiplier moduli; the
    exponent keys are ln|mu| / T_u of the multipliers the same document reports."""
    from design.cli import main as cli_main

    args = ["study", "--speed", "80", "--r", "100", "--controller", controller,
            "--window", "1", "--duration", "1.5", "--json"]
    if controller == "adaptive":
        args += ["--t-error-gain", "0.8", "--t-error-phase", "20"]
    assert cli_main(args) == 0
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert STUDY_KEYS | {"controller", "update_period_s", "max_multiplier_modulus",
                         "controller_max_multiplier_modulus"} <= set(doc)
    assert doc["controller"] == controller
    t_u = doc["update_period_s"]
    assert t_u == pytest.approx(2 * np.pi / 44.4, rel=1e-12)  # one revolution, bo105.toml
    assert doc["floquet_max_real"] == pytest.approx(
        np.log(doc["max_multiplier_modulus"]) / t_u, rel=1e-12)
    assert doc["controller_max_real"] == pytest.approx(
        np.log(doc["controller_max_multiplier_modulus"]) / t_u, rel=1e-12)
    assert set(doc["ibc_deg"]) == {"3", "4", "5"}
    assert doc["max_multiplier_modulus"] < 1.0
