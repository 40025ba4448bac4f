"""Accuracy of simulate's fixed-step schemes on the trimmed helicopter at 50 kt.

Model: ``symrotor.default_helicopter()`` trimmed by harmonic balance at 50 kt (mu =
0.12, where the innermost aerodynamic station stays clear of the reverse-flow region;
README "Simulation"), started at azimuth 0 from the trimmed state with a small kick
(pitch rate +0.02 rad/s, heave +0.5 m/s), inputs held at trim, 2 s of flight.

Reference: RK4 at 1152 steps per revolution, a second run of a different step: RK4's
global error falls as h^4 (Hairer, Norsett & Wanner, Solving ODEs I, thm. II.3.6), so
it lies 16^4 = 65536 times below the error of RK4 at 72 and 8^4 = 4096 times below the
one at 144, far below every difference compared here. States are compared once per
revolution, as the largest difference over the run relative to the largest state.

What is checked (scripts/integrator_convergence.py measured 3.3e-7 for RK4 at 72,
1.9e-8 at 144, 4.2e-8 for DOP853 at 16):
- ``DEFAULT_STEPS_PER_REV["dop853"]`` is what its comment says: at that count the
  eighth-order scheme is at least as accurate as RK4 at its default 72 steps (measured
  8x more accurate, so the inequality has room);
- ``DEFAULT_STEPS_PER_REV["adams"]``: the sixth-order Adams-Bashforth-Moulton pair at
  its 84 steps (168 evaluations per revolution against RK4's 288) is at least as
  accurate as RK4 at 72 (measured 7.7e-8, 4x below RK4's 3.3e-7; at 80 kt it is not:
  7.4e-7 against 5.0e-7, README "Simulation");
- RK4 converges at its order: halving the step divides the error by at least 11
  (2^3.5; measured 17, the order-4 value 16 up to the next term), which fails if the
  right-hand side had a feature no step of 72 per revolution resolves (at 80 kt the
  innermost station's passage near reverse flow gives 7x).
"""

import functools

import numpy as np
import pytest

from symrotor import default_helicopter
from symrotor.core.units import kts_to_ms
from symrotor.dynamics.simulation import DEFAULT_STEPS_PER_REV, STEPS_PER_REV, simulate
from trim import trim

SPEED_KTS = 50.0
FLIGHT_SECONDS = 2.0
REFERENCE_STEPS = 1152
KICK = {"q": 0.02, "w": 0.5}  # [rad/s], [m/s] added to the trimmed state
MIN_HALVING_RATIO = 2.0**3.5  # RK4: 16 expected (module docstring)


@pytest.fixture(scope="module")
def kicked_trim():
    model = default_helicopter()
    point = trim(model, kts_to_ms(SPEED_KTS))
    assert point.converged
    x0 = np.asarray(point.orbit(np.array([0.0]))).reshape(-1).copy()
    for name, value in KICK.items():
        x0[model.state_names.index(name)] += value
    reference = simulate(model, x0, FLIGHT_SECONDS, point.inputs, method="rk4",
                         steps_per_rev=REFERENCE_STEPS, progress=False)
    per_rev = reference.states[::REFERENCE_STEPS]

    @functools.cache
    def error(method, steps_per_rev):
        res = simulate(model, x0, FLIGHT_SECONDS, point.inputs, method=method,
                       steps_per_rev=steps_per_rev, progress=False)
        states = res.states[::steps_per_rev]
        n = min(len(states), len(per_rev))
        assert n >= 13  # 2 s = 14 revolutions of 0.1415 s
        return float(np.max(np.abs(states[:n] - per_rev[:n])) / np.max(np.abs(per_rev)))

    return error


@pytest.mark.slow
def test_dop853_default_count_is_as_accurate_as_rk4(kicked_trim):
    dop = kicked_trim("dop853", DEFAULT_STEPS_PER_REV["dop853"])
    rk4 = kicked_trim("rk4", STEPS_PER_REV)
    assert dop <= rk4, (dop, rk4)


@pytest.mark.slow
def test_rk4_converges_at_its_order(kicked_trim):
    coarse = kicked_trim("rk4", STEPS_PER_REV)
    fine = kicked_trim("rk4", 2 * STEPS_PER_REV)
    assert coarse / fine >= MIN_HALVING_RATIO, (coarse, fine)


@pytest.mark.slow
def test_adams_default_count_is_as_accurate_as_rk4(kicked_trim):
    adams = kicked_trim("adams", DEFAULT_STEPS_PER_REV["adams"])
    rk4 = kicked_trim("rk4", STEPS_PER_REV)
    assert adams <= rk4, (adams, rk4)
