"""Tuning the HHC weights on the helicopter at 80 kts (issue 7, "Must show").

Reference points: the paper's grid Q = I, R = r I, r = 0, 10, 100, 1000, at the study's
loop gain (design.study.DEFAULT_ALPHA), judged by the same closed loop and controller-
mode definition as the tuner (design.tuning.evaluate_weights). A grid point whose loop
destabilises a plant mode (a non-controller exponent right of the open loop's largest
real part) is infeasible for the tuner; the tuned weights must beat the feasible grid
points on the margin and be more stable overall than the infeasible ones. The tuned
loop is then flown in the nonlinear model, which must still reduce the 4/rev CG
accelerations.
"""

import numpy as np
import pytest

from design.tuning import PAPER_R_GRID

pytestmark = pytest.mark.slow

R_GRID = PAPER_R_GRID  # the paper's Fig. 2-25 grid


@pytest.fixture(scope="module")
def grid_start():
    from design.study import DEFAULT_ALPHA, prepare_speed
    from design.tuning import paper_grid_start

    setup = prepare_speed(80.0, progress=False)
    T = np.asarray(setup.t_matrix.matrix)
    start = paper_grid_start(setup.plant, T, rotor_speed=setup.model.rotor_speed,
                             alpha=DEFAULT_ALPHA, r_grid=R_GRID)
    return setup, T, start


def _tuned(grid_start, **options):
    from design.study import DEFAULT_ALPHA
    from design.tuning import evaluate_weights, tune

    setup, T, start = grid_start
    omega = setup.model.rotor_speed
    res = tune(setup.plant, T, rotor_speed=omega, r0=np.full(T.shape[1], start.r_start),
               alpha=DEFAULT_ALPHA, **options)
    after = evaluate_weights(setup.plant, T, res.Q, res.R, rotor_speed=omega,
                             alpha=DEFAULT_ALPHA)
    return setup, T, start.grid, res, after


@pytest.fixture(scope="module")
def tuned(grid_start):
    """One weight per harmonic component, a few iterations (no convergence asked)."""
    return _tuned(grid_start, max_iter=12)


@pytest.fixture(scope="module")
def tuned_per_input(grid_start):
    """Q = I and one weight per IBC harmonic, to convergence (``symrotor tune``'s
    default, ``--weights r-per-input``)."""
    return _tuned(grid_start, max_iter=100, weighting="r_per_input")


def test_tuned_weights_beat_the_paper_grid(tuned):
    _, _, grid, res, after = tuned
    assert after.feasible and res.feasible, res.message
    # The tuner's own bookkeeping and an independent re-evaluation agree.
    np.testing.assert_allclose(after.margin, res.margin_after, rtol=1e-9)
    for r, e in grid.items():
        if e.feasible:
            assert after.margin > e.margin, (r, e, after)
        else:  # r's loop destabilises a plant mode; the tuned loop does not
            assert max(after.others_max, -after.margin) < e.others_max, (r, e, after)


def test_per_input_tuning_converges_above_the_paper_grid(tuned_per_input):
    """Issue 18 item 3: IPOPT ends Solve_Succeeded or Solved_To_Acceptable_Level with
    the study's classification unchanged (``converged``), the weights are feasible,
    and the margin beats every feasible grid point (which have Q = I, R = r I: the
    same family with one r for all inputs). The re-evaluation by evaluate_weights uses
    the same RK4 monodromy: equal to round-off."""
    _, _, grid, res, after = tuned_per_input
    assert res.converged and res.feasible and after.feasible, res.message
    assert res.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"), res.status
    np.testing.assert_allclose(after.margin, res.margin_after, rtol=1e-9)
    np.testing.assert_array_equal(res.Q, np.ones(6))  # Q = I held
    assert np.array_equal(res.R[0::2], res.R[1::2])  # one weight per (cos, sin) pair
    best = max(e.margin for e in grid.values() if e.feasible)
    assert after.margin > best, (after.margin, best)


def test_tuned_loop_still_reduces_vibration(tuned):
    from design.closed_loop import simulate_closed_loop
    from design.hhc import hhc_gain
    from design.study import DEFAULT_ALPHA

    setup, T, _, res, _ = tuned
    K = hhc_gain(T, np.diag(res.Q), np.diag(res.R))
    sim = simulate_closed_loop(setup.model, setup.trim, K, 8.0, alpha=DEFAULT_ALPHA,
                               progress=False)
    assert sim.diverged_at is None
    # Exponents of the slowest controller mode ~ -margin: after 8 s the 4/rev
    # harmonics are down by exp(-8 margin) up to the plant's transients; require 80 %
    # (the paper's "80-90 %" claim), with margin >= 0.34 1/s this is a wide bound.
    assert np.all(np.asarray(sim.reduction_percent) > 80.0), sim.reduction_percent


def test_tune_command_json(capsys):
    import json

    from design.cli import main

    code = main(["tune", "--speed", "80", "--max-iter", "2", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert {"Q", "R", "margin_before", "margin_after", "converged"} <= set(doc)
    assert len(doc["Q"]) == 6 and len(doc["R"]) == 6
    assert isinstance(doc["converged"], bool)
    assert doc["weighting"] == "r_per_input"  # the default: Q = I, one r per IBC harmonic
    # the start is the best feasible point of the paper's grid (which r that is depends
    # on the physics: r = 100 before issue 13's power items, r = 0 with them)
    margins, feasible = doc["paper_grid_margins"], doc["paper_grid_feasible"]
    candidates = [r for r in margins if feasible[r]] or list(margins)
    assert doc["start_r"] == float(max(candidates, key=lambda r: margins[r]))
    assert np.isfinite(doc["margin_before"]) and np.isfinite(doc["margin_after"])
    assert code == (0 if doc["feasible"] else 1)
