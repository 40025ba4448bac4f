"""design.tuning on a small synthetic rotor-like plant.

Plant: a blade-like mode x'' + 2 zeta w x' + w^2 x = cos(4 psi) u_c + sin(4 psi) u_s,
y = x + d (cos(4 psi) u_c + sin(4 psi) u_s), psi = Omega t (IBC-like harmonic inputs,
4/rev output with a direct feedthrough like an acceleration), and a slow airframe-like
mode z' = -0.2 z that no 4/rev loop moves (it sets the open-loop maximum real part).
The T-matrix comes from the plant's HTF. The closed loop is assembled here a second
time, independently of design.tuning, in numpy, and analysed by PeriodicSystem.floquet
(monodromy): the reference for the exponents of the tuning problem's RK4 monodromy.
"""

import numpy as np
import pytest

from design.closed_loop import participation_factors
from design.hhc import hhc_gain
from design.tuning import tune
from symrotor.periodic import PeriodicSystem

OMEGA = 2 * np.pi  # rotor speed [rad/s]: T_rev = 1 s
W, ZETA, N = 30.0, 0.1, 4


def _plant():
    def fun(t):
        c, s = np.cos(N * OMEGA * t), np.sin(N * OMEGA * t)
        A = np.array([[0.0, 1.0, 0.0], [-W**2, -2 * ZETA * W, 0.0], [0.0, 0.0, -0.2]])
        B = np.array([[0.0, 0.0], [c, s], [0.0, 0.0]])
        C = np.array([[1.0, 0.0, 0.0]])
        D = 1e-3 * np.array([[c, s]])
        return A, B, C, D

    return PeriodicSystem.from_function(fun, 2 * np.pi / OMEGA, 64)


def _closed_loop(plant, T, q, r, alpha=1.0):
    K = hhc_gain(T, np.diag(q), np.diag(r))
    cc = -(2 / (2 * np.pi / OMEGA)) * alpha * np.eye(2)

    def fun(t):
        M = np.vstack([np.cos(N * OMEGA * t) * np.eye(1), np.sin(N * OMEGA * t) * np.eye(1)])
        top = np.hstack([plant.A(t), plant.B(t) @ cc])
        low = np.hstack([K @ M @ plant.C(t), K @ M @ plant.D(t) @ cc])
        return np.vstack([top, low])

    return PeriodicSystem.from_function(fun, plant.period, 64)


def _controller_margin(sys_cl):
    fl = sys_cl.floquet()
    part = participation_factors(fl.vectors, [3, 4])
    return -fl.exponents.real[part > 0.5].max(), fl


@pytest.fixture(scope="module")
def problem():
    plant = _plant()
    T = plant.t_matrix(harmonic=N, harmonics=8)
    return plant, T


def test_exponents_match_independent_closed_loop(problem):
    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, r0=np.ones(2), max_iter=0, n_steps=2000)
    ref = _closed_loop(plant, T, np.ones(2), np.ones(2)).floquet().exponents
    # RK4 with h = 1/2000 s on |A| ~ 30 1/s: (h|A|)^4 ~ 5e-8 relative per period.
    np.testing.assert_allclose(np.sort_complex(res.exponents_before[0]), np.sort_complex(ref),
                               atol=1e-4)


def test_tuned_weights_beat_the_paper_grid(problem):
    from design.tuning import evaluate_weights

    plant, T = problem
    # r = 0 is the limit R -> 0 (the tuner is log-parameterised; the evaluation is not).
    grid = {r: evaluate_weights(plant, T, 1.0, r, rotor_speed=OMEGA)
            for r in (0.0, 10.0, 100.0, 1000.0)}
    feasible = [r for r, e in grid.items() if e.feasible]
    start = max(feasible, key=lambda r: grid[r].margin)
    res = tune(plant, T, rotor_speed=OMEGA, r0=max(start, 1e-6) * np.ones(2),
               tune_gain=True, max_iter=40)
    # Feasible, not necessarily a KKT point: the optimum sits where controller
    # exponents meet (a kink of the max), where IPOPT stalls.
    assert res.feasible, res.message
    tuned, fl = _controller_margin(_closed_loop(plant, T, res.Q, res.R, res.alpha))
    # The tuned margin is re-evaluated by the independent closed loop (monodromy method).
    np.testing.assert_allclose(tuned, res.margin_after, rtol=1e-3)
    for r in feasible:
        assert tuned > grid[r].margin, (r, grid[r], tuned)
    # No non-controller exponent right of the open-loop maximum (+ tolerance); the
    # independent monodromy agrees with the tuner's RK4 to ~1e-6 1/s.
    assert fl.exponents.real.max() <= max(res.open_loop_max_real + 1e-3 + 1e-6, -tuned)


def test_weights_only_tuning_improves_on_start(problem):
    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, r0=100 * np.ones(2), max_iter=30)
    assert res.margin_after > res.margin_before


def test_impossible_sigma_min_is_reported(problem):
    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, sigma_min=50.0, max_iter=15)
    assert not res.converged
    assert "NOT met" in res.message and "best margin found" in res.message


def test_bad_input(problem):
    plant, T = problem
    with pytest.raises(ValueError, match="t_matrix"):
        tune(plant, T[:1], rotor_speed=OMEGA)
    with pytest.raises(ValueError, match="rotor_speed"):
        tune(plant, T, rotor_speed=-1.0)
    with pytest.raises(ValueError, match="q0 and r0"):
        tune(plant, T, rotor_speed=OMEGA, q0=[-1.0, 1.0])


def test_controller_margin_matches_tune_start(problem):
    from design.tuning import controller_margin

    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, r0=10 * np.ones(2), max_iter=0)
    m = controller_margin(plant, T, 1.0, 10.0, rotor_speed=OMEGA)
    np.testing.assert_allclose(m, res.margin_before, rtol=1e-12)
    # R = 0: K = inv(T); compare with the independent closed loop.
    m0 = controller_margin(plant, T, 1.0, 0.0, rotor_speed=OMEGA)
    ref, _ = _controller_margin(_closed_loop(plant, T, np.ones(2), np.zeros(2)))
    np.testing.assert_allclose(m0, ref, rtol=1e-3)


def test_early_stop_returns_a_feasible_point_no_worse_than_the_start(problem):
    # From a feasible start, an IPOPT run cut short must not hand back an infeasible or
    # worse iterate: the best feasible point evaluated (at least the start) is returned.
    # Reference: the independent numeric closed loop (_closed_loop, monodromy method).
    from design.tuning import evaluate_weights

    plant, T = problem
    assert evaluate_weights(plant, T, 1.0, 100.0, rotor_speed=OMEGA).feasible
    for max_iter in (1, 2, 3):
        res = tune(plant, T, rotor_speed=OMEGA, r0=100 * np.ones(2), tune_gain=True,
                   max_iter=max_iter)
        assert res.feasible, res.message
        assert res.margin_after >= res.margin_before - 1e-12
        margin, fl = _controller_margin(_closed_loop(plant, T, res.Q, res.R, res.alpha))
        # tuner (RK4) and independent monodromy agree to ~1e-6 1/s (see above)
        np.testing.assert_allclose(margin, res.margin_after, rtol=1e-3)
        assert fl.exponents.real.max() <= max(res.open_loop_max_real + 1e-3 + 1e-6, -margin)


def _evaluator(problem, r=10.0):
    from design.tuning import ClosedLoopEvaluator, closed_loop_case

    plant, T = problem
    case = closed_loop_case(plant, T, OMEGA, N, "", 2000, 4, 1.0)
    z = np.log(np.array([1.0, 1.0, r, r]))
    return ClosedLoopEvaluator([case], 0.5, 200.0), z


def test_frozen_classification_is_the_study_one_away_from_the_threshold(problem):
    ev, z = _evaluator(problem)
    (sens,) = ev.at(z)
    study = ev.controller_mask(sens, ev.cases[0])
    ev.frozen = ev.controller_counts(z)
    (sens,) = ev.at(z)
    np.testing.assert_array_equal(ev._row_mask(sens.vectors, 0), study)


def test_converged_needs_ipopt_success_and_an_unchanged_classification(problem):
    # converged is IPOPT's own status of the last round, never a relabel
    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, r0=100 * np.ones(2), max_iter=60)
    assert res.converged, res.message
    assert res.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    last_round = res.message.split("[")[1].split("]")[0].split("; ")[-1]
    assert last_round.startswith(res.status) and "controller set changed" not in last_round
    short = tune(plant, T, rotor_speed=OMEGA, r0=100 * np.ones(2), max_iter=1)
    assert not short.converged and short.status == "Maximum_Iterations_Exceeded"


def _rotations(angles) -> np.ndarray:
    """Block diagonal of the 2 x 2 rotations by ``angles`` (one per (cosine, sine) pair
    of adjacent entries)."""
    out = np.zeros((2 * len(angles), 2 * len(angles)))
    for k, a in enumerate(angles):
        out[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[np.cos(a), -np.sin(a)],
                                                 [np.sin(a), np.cos(a)]]
    return out


def test_phase_invariant_weights_make_the_gain_independent_of_the_azimuth_origin():
    """Counting the azimuth from delta later rotates the (cosine, sine) pair of every
    k/rev coefficient by k delta: the outputs' 4/rev rows ([c block; s block]) by
    4 delta, the IBC inputs' 3, 4, 5/rev column pairs by 3, 4, 5 delta, T' = P_y T P_u^T.
    With one weight per pair (P^T Q P = Q, P^T R P = R) the gain turns with them,
    K' = P_u K P_y^T (docs/conventions.md); with different weights on a pair's
    components it does not."""
    from design.tuning import _Variables

    rng = np.random.default_rng(3)
    n, m = 3, 6
    T = rng.standard_normal((2 * n, m))
    delta = 0.37
    swap = np.concatenate([[k, k + n] for k in range(n)])  # [c; s] blocks -> pairs
    P_y = _rotations([4 * delta] * n)[np.ix_(np.argsort(swap), np.argsort(swap))]
    P_u = _rotations([3 * delta, 4 * delta, 5 * delta])
    for weighting in ("phase_invariant", "r_per_input"):
        variables = _Variables.of(np.zeros(2 * n + m), 2 * n, m, False, weighting)
        z = variables.z(rng.standard_normal(variables.E.shape[1]))
        Q, R = np.diag(np.exp(z[:2 * n])), np.diag(np.exp(z[2 * n:]))
        K, K_turned = hhc_gain(T, Q, R), hhc_gain(P_y @ T @ P_u.T, Q, R)
        np.testing.assert_allclose(K_turned, P_u @ K @ P_y.T, atol=1e-12 * np.abs(K).max())
    Q_split = np.diag(np.exp(rng.standard_normal(2 * n)))
    K, K_turned = hhc_gain(T, Q_split, R), hhc_gain(P_y @ T @ P_u.T, Q_split, R)
    assert np.abs(K_turned - P_u @ K @ P_y.T).max() > 1e-3 * np.abs(K).max()


def test_weightings_map_their_variables():
    from design.tuning import _Variables

    start = np.log(np.arange(1.0, 14.0))  # 6 output weights, 6 input weights, alpha
    pairs = _Variables.of(start, 6, 6, True, "phase_invariant")
    assert pairs.E.shape == (13, 7) and pairs.q_free
    y = pairs.y(start)  # each pair's mean of ln(weight)
    np.testing.assert_allclose(y[0], (start[0] + start[3]) / 2)
    np.testing.assert_allclose(y[3], (start[6] + start[7]) / 2)
    np.testing.assert_allclose(y[6], start[12])  # the loop gain keeps its own variable
    held = _Variables.of(start[:12], 6, 6, False, "r_per_input")
    assert held.E.shape == (12, 3) and not held.q_free
    z = held.z(np.zeros(3))
    np.testing.assert_allclose(z[:6], start[:6])  # Q held at its start
    np.testing.assert_allclose(z[6:], 0.0)
    full = _Variables.of(start, 6, 6, True, "component")
    np.testing.assert_array_equal(full.E, np.eye(13))


@pytest.mark.parametrize("weighting", ["phase_invariant", "r_per_input"])
def test_paired_weightings_keep_each_pair_equal(problem, weighting):
    from design.tuning import controller_margin

    plant, T = problem
    # an unequal start is replaced by each pair's geometric mean: R = 10 here
    res = tune(plant, T, rotor_speed=OMEGA, q0=[1.0, 1.0], r0=[1.0, 100.0], max_iter=30,
               weighting=weighting)
    assert res.weighting == weighting and res.feasible, res.message
    np.testing.assert_allclose(res.margin_before,
                               controller_margin(plant, T, 1.0, 10.0, rotor_speed=OMEGA),
                               rtol=1e-12)
    assert res.Q[0] == res.Q[1] and res.R[0] == res.R[1]
    if weighting == "r_per_input":
        np.testing.assert_array_equal(res.Q, [1.0, 1.0])
    assert res.margin_after > res.margin_before


def test_unknown_weighting_is_refused(problem):
    plant, T = problem
    with pytest.raises(ValueError, match="weighting must be one of"):
        tune(plant, T, rotor_speed=OMEGA, weighting="diagonal")


def test_a_start_outside_the_bounds_starts_on_them(problem):
    """r0 below exp(log_bounds[0]) (here 1e-9 against 1e-4): IPOPT starts on the
    bound, the margin before is the one there, and the message says so."""
    from design.tuning import controller_margin

    plant, T = problem
    res = tune(plant, T, rotor_speed=OMEGA, r0=[1e-9, 1e-9], max_iter=0)
    assert "2 starting weight(s) outside exp(log_bounds)" in res.message
    np.testing.assert_allclose(res.margin_before,
                               controller_margin(plant, T, 1.0, np.exp(-9.2),
                                                 rotor_speed=OMEGA), rtol=1e-12)
