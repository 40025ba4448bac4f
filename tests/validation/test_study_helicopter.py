"""Issue 6 "Must show" on the real helicopter (symrotor.default_helicopter(), 80 kts).

One trimmed and linearized helicopter is shared by every test of the module (module
fixture): trim (harmonic balance, IPOPT), rotating- and fixed-frame linear periodic
models with the study's inputs (3, 4, 5/rev IBC) and outputs (4/rev a_z [g], p_dot,
q_dot [rad/s^2]). References and tolerances:

- Exact (AD, compiled) Jacobians vs central differences: the difference must be the
  truncation error of the step, O(h^2). Its size is estimated independently by
  Richardson's rule from a second step 2h, E(h) ~ (FD(2h) - FD(h)) / 3, and the test
  asks that the measured error be that estimate (within 30 % plus the round-off
  eps |f| / h), and that it fall by ~100 when h falls by 10 (second order).
- Floquet exponents: the real parts are invariant under the periodic multiblade change
  of coordinates, so the rotating and fixed frames must agree; the monodromy
  (Gauss-Legendre, rtol 1e-9 on the transition matrices, i.e. ~1e-9 / T ~ 1e-8 1/s on
  well-conditioned exponents) and Hill's method (H = 8: it moved the exponents by
  1e-9 1/s from H = 8 to 12) must agree. The tolerance 1e-6 1/s is 100 times the
  monodromy accuracy, for the nearly equal pairs (torsion collective and reactionless
  at -1.507 and -1.510 1/s) whose multipliers are ill-conditioned. Measured when
  written: 2e-10 (frames) and 3e-9 1/s (Hill).
- HTF T-matrix (linear, s = 0) vs the T-matrix identified from the nonlinear simulation
  (+-0.1 deg per input, 3 s runs, last revolution): they differ by the nonlinearity
  O(amplitude^2) and by the transient still alive after 3 s (torsion and lag modes
  damped at 1.3-1.5 and 0.08-0.7 1/s); the difference is printed and must stay below
  5 % (Frobenius, relative) and below 10 % for each row.
- Closed loop (80 kts, r = 100, the paper's loop gain alpha = 1): Floquet theory
  says it is stable; the revolution-averaged loop on the quasi-static plant
  (design.hhc.averaged_loop_exponents, a closed form) predicts the decay rates of the
  4/rev harmonics. Its slowest rate (along the weakest T direction) must equal the
  slowest compensator Floquet exponent within 5 % (the plant's own dynamics, which
  the quasi-static model leaves out, are 30 times faster than the loop at 4/rev
  demodulation bandwidth: measured 0.4 % apart), and after 3 s of flight at that
  rate (about 2.7 1/s: exp(-8) ~ 3e-4 left) the nonlinear run must have removed more
  than 95 % of each of a_z, p_dot, q_dot.
"""

import json
import warnings

import numpy as np
import pytest

import trim
from design.cli import main as cli_main
from design.hhc import averaged_loop_exponents, hhc_gain
from design.study import PAPER_ALPHA, prepare_speed, run_case
from design.tmatrix import CG_OUTPUTS, IBC_INPUTS, htf_t_matrix, identified_t_matrix
from symrotor import default_helicopter
from symrotor.core.units import kts_to_ms
from symrotor.dynamics.linearization import _central_jacobians, linearize

SPEED_KTS = 80.0


@pytest.fixture(scope="module")
def helicopter():
    model = default_helicopter()
    tr = trim.trim(model, kts_to_ms(SPEED_KTS))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*highest harmonic.*")
        rot = linearize(model, tr, "rotating", inputs=IBC_INPUTS, outputs=CG_OUTPUTS)
        fixed = linearize(model, tr, "fixed", inputs=IBC_INPUTS, outputs=CG_OUTPUTS)
    return model, tr, rot, fixed


@pytest.mark.slow
def test_exact_jacobians_equal_central_differences_within_truncation(helicopter):
    model, tr, _, _ = helicopter
    u = np.asarray(tr.inputs)
    eps = np.finfo(float).eps
    for t in (0.0, 0.37 * model.revolution_period):
        x = np.asarray(tr.orbit(np.array([t]), frame="rotating")).reshape(-1)
        exact = model.jacobians(x, u, t)
        scale = np.linalg.norm(model.rhs(x, u, t)) + np.linalg.norm(model.output(x, u, t))
        errors = {}
        # Steps 2e-4 and 2e-5: at 1e-3 the next term of the expansion (h^4) still shows
        # where the innermost station's angle of attack is near stall (the thrust row's
        # inflow column; with the quintic table the error fell only 43x from 1e-3 to 1e-4,
        # and the Richardson estimate from 6e-4 and 3e-4 was 40 % low).
        for h in (2e-4, 2e-5):
            fd_h = _central_jacobians(model, x, u, t, h)
            fd_2h = _central_jacobians(model, x, u, t, 2 * h)
            for name, J, a, b in zip("ABCD", exact, fd_h, fd_2h, strict=True):
                err = np.linalg.norm(a - J)
                richardson = np.linalg.norm(b - a) / 3
                roundoff = 10 * eps * scale / h * np.sqrt(J.size)
                assert err <= 1.3 * richardson + roundoff, (name, t, h, err, richardson)
                assert err >= 0.7 * richardson - roundoff, (name, t, h, err, richardson)
                errors[name, h] = err
        for name in "ABCD":
            ratio = errors[name, 2e-4] / errors[name, 2e-5]
            assert 50 < ratio < 200, (name, t, ratio)  # second order: 10^2


@pytest.mark.slow
def test_floquet_exponents_rotating_vs_fixed_and_monodromy_vs_hill(helicopter):
    _, _, rot, fixed = helicopter
    real_rot = np.sort(rot.floquet().exponents.real)
    real_fixed = np.sort(fixed.floquet().exponents.real)
    real_hill = np.sort(fixed.floquet(method="hill", harmonics=8,
                                      check_convergence=False).exponents.real)
    print(f"max |Re| difference: rotating vs fixed {np.abs(real_rot - real_fixed).max():.2e}"
          f", Hill vs monodromy {np.abs(real_hill - real_fixed).max():.2e} 1/s")
    assert real_rot.size == real_fixed.size == 36  # 37 states without the heading psi_f
    np.testing.assert_allclose(real_rot, real_fixed, rtol=0, atol=1e-6)
    np.testing.assert_allclose(real_hill, real_fixed, rtol=0, atol=1e-6)


@pytest.mark.slow
def test_htf_t_matrix_vs_identified_from_nonlinear_simulation(helicopter):
    model, tr, rot, fixed = helicopter
    T_fixed = htf_t_matrix(fixed, revolution_period=model.revolution_period)
    T_rot = htf_t_matrix(rot, revolution_period=model.revolution_period)
    # same linear physics in two frames, exact transform of the same Jacobians: equal to
    # the Fourier fits' trimming level (1e-12 relative per coefficient; 6e-11 measured)
    assert T_rot.difference(T_fixed) < 1e-8
    T_id = identified_t_matrix(model, tr, settle_time=3.0)
    total = T_id.difference(T_fixed)
    rows = (np.linalg.norm(T_id.matrix - T_fixed.matrix, axis=1)
            / np.linalg.norm(T_fixed.matrix, axis=1))
    print(f"identified vs HTF T-matrix: relative Frobenius difference {total:.2e}; per row "
          + ", ".join(f"{n} {v:.1e}" for n, v in zip(T_fixed.row_names, rows, strict=True)))
    assert total < 0.05
    assert rows.max() < 0.10


@pytest.mark.slow
def test_floquet_command_json_on_the_helicopter(helicopter, capsys):
    assert cli_main(["floquet", "--speed", f"{SPEED_KTS:g}", "--frame", "fixed",
                     "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)  # stdout holds the one document
    assert set(doc) == {"airspeed_kts", "frame", "period_s", "exponents", "modes"}
    modes = doc["modes"]  # issue 12: named, unfolded, decreasing real part
    assert all(list(m) == ["name", "real", "imag", "frequency_hz", "frequency_per_rev",
                           "damping_ratio", "dominant_states"] for m in modes)
    assert [m["real"] for m in modes] == sorted((m["real"] for m in modes), reverse=True)
    lag = next(m for m in modes if m["name"] == "regressing lag1")
    assert lag["frequency_hz"] == pytest.approx(lag["imag"] / (2 * np.pi))
    assert lag["damping_ratio"] == pytest.approx(-lag["real"] / np.hypot(lag["real"],
                                                                          lag["imag"]))
    assert doc["frame"] == "fixed" and doc["airspeed_kts"] == SPEED_KTS
    model = helicopter[0]
    assert doc["period_s"] == pytest.approx(model.revolution_period / 2, rel=1e-12)
    real = [e["real"] for e in doc["exponents"]]
    assert real == sorted(real, reverse=True) and len(real) == 36
    assert all(set(e) == {"real", "imag"} for e in doc["exponents"])


@pytest.fixture(scope="module")
def setup_80(helicopter):
    model, _, _, _ = helicopter
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*highest harmonic.*")
        return prepare_speed(SPEED_KTS, model=model, progress=False)


@pytest.mark.slow
def test_closed_loop_reduces_4_per_rev_cg_accelerations(setup_80):
    r, alpha, duration = 100.0, PAPER_ALPHA, 3.0
    T = setup_80.t_matrix.matrix
    rates = -averaged_loop_exponents(hhc_gain(T, None, r), T, setup_80.model.revolution_period,
                                     alpha).real
    summary, stab, sim = run_case(setup_80, r, duration=duration, alpha=alpha,
                                  progress=False)
    assert -stab.controller_max_real == pytest.approx(rates.min(), rel=0.05)
    # the slowest direction decays by e^-6 (0.25 %) or more, so a reduction above 95 %
    # is what the loop must deliver (measured 2.15 1/s x 3 s = 6.45 at the paper's gain)
    assert rates.min() * duration > 6.0
    print(f"80 kts, r = {r:g}: reductions {summary['reduction_percent']}, t90 "
          f"{summary['time_to_90_percent_s']}, Floquet max {stab.max_real:+.3g}, LTI max "
          f"{stab.lti_max_real:+.3g} 1/s")
    assert sim.diverged_at is None
    assert stab.max_real < 0  # Floquet: stable
    for key in ("a_z_g", "p_dot", "q_dot"):
        assert summary["reduction_percent"][key] > 95.0, key


@pytest.mark.slow
def test_study_command_json_on_the_helicopter(capsys):
    assert cli_main(["study", "--speed", f"{SPEED_KTS:g}", "--r", "1000", "--duration", "3",
                     "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)  # stdout holds the one document
    assert set(doc) == {"airspeed_kts", "r", "baseline_p2p", "final_p2p",
                        "reduction_percent", "time_to_90_percent_s", "open_loop_max_real",
                        "floquet_max_real", "controller_max_real", "lti_max_real",
                        "lti_controller_max_real", "torsion_max_real", "alpha", "ibc_deg",
                        "modes", "diverged", "diverged_at_s"}
    assert doc["diverged"] is False and doc["diverged_at_s"] is None
    assert doc["alpha"] == PAPER_ALPHA  # the study's default is the paper's gain
    # issue 12: the closed loop's named modes, the compensator's six integrators' as
    # controller modes, the largest real part that of the Floquet result
    names = [m["name"] for m in doc["modes"]]
    assert sum(n.startswith("controller hhc_") for n in names) >= 3
    assert doc["modes"][0]["real"] == pytest.approx(doc["floquet_max_real"], abs=1e-12)
    for key in ("baseline_p2p", "final_p2p", "reduction_percent", "time_to_90_percent_s"):
        assert set(doc[key]) == {"a_z_g", "p_dot", "q_dot"}
    assert set(doc["ibc_deg"]) == {"3", "4", "5"}
    assert doc["airspeed_kts"] == SPEED_KTS and doc["r"] == 1000.0
    # r = 1000 is Floquet-stable; p_dot, q_dot decay at ~2 1/s: exp(-6) left after 3 s
    assert doc["floquet_max_real"] < 0
    assert doc["torsion_max_real"] < 0
    assert doc["reduction_percent"]["p_dot"] > 60 and doc["reduction_percent"]["q_dot"] > 60


@pytest.mark.slow
def test_precompile_schedules_exactly_what_the_study_loads(monkeypatch, tmp_path):
    """design.study.precompile (what ``symrotor demo`` runs first) compiles every
    library the study then loads from the cache, and none that it does not (the demo's
    first run pays for each; the plain open-loop rates were compiled and never used).
    A fresh model, so that no library is already held in memory by earlier tests."""
    import symrotor.core.compile as compile_module
    from design.study import precompile, run_study

    scheduled, loaded = [], []
    real_all, real_load = compile_module.compiled_all, compile_module._load

    def scheduling(funs, **options):
        funs = list(funs)
        scheduled.extend(f.name if isinstance(f.name, str) else f.name() for f in funs)
        return real_all(funs, **options)

    def loading(name, lib, expected=None):
        loaded.append(name)
        return real_load(name, lib, expected)

    model = default_helicopter()
    monkeypatch.setattr(compile_module, "compiled_all", scheduling)
    precompile((SPEED_KTS,), model=model)
    monkeypatch.setattr(compile_module, "_load", loading)
    run_study(tmp_path, speeds_kts=(SPEED_KTS,), r_values=(0.0,), duration=0.3,
              progress=False, model=model)
    assert set(scheduled) == set(loaded), (sorted(scheduled), sorted(loaded))
