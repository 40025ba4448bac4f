"""d(max Floquet real part)/d(fuselage drag area) of the trimmed helicopter (issue 14).

:func:`trim.floquet_sensitivities`: the linear model's A(t) moves with p directly and
through the trim (implicit-function theorem), its derivative is the model's compiled
second derivative along the orbit's derivative, and the monodromy's sensitivity is
marched by RK4 (symrotor.periodic.floquet_ad). Reference: a central difference of
re-solved trims, re-linearized on the same samples, whose exponents come from the
Magnus-6 monodromy with error control (``PeriodicSystem.floquet``, rtol 1e-12): another
algorithm than the RK4 product differentiated.

Step and tolerance. The airfoil table is a B-spline, cubic in Mach: its third Mach
derivative jumps at the knots the blade sections sweep through, so the exponent's third
derivative in p is rough and central differences converge erratically above h ~ 0.01
m^2 (measured with a table cubic in alpha too: 1e-4 relative off at h = 0.05, 4e-5 at
0.01, 4e-8 at 0.0025 and 0.001). At h = 0.001
m^2 the truncation is below 1e-7 relative. The trims end at scaled residuals ~1e-14
(asserted), which move the exponent by ~1e-12 1/s, i.e. 5e-10 1/s per m^2 over 2h,
1e-7 of the derivative (~7e-3 1/s per m^2). rtol 1e-5 leaves a margin of 100 over
both and is far below a missing orbit term (the direct term alone is off by tens of
percent).
"""

import numpy as np
import pytest

from symrotor import default_helicopter
from symrotor.core.units import kts_to_ms
from symrotor.dynamics.linearization import linearize
from trim import floquet_sensitivities, trim

SPEED = kts_to_ms(80)
NAME, STEP = "fuselage.drag_area", 1e-3


@pytest.fixture(scope="module")
def model():
    return default_helicopter()


def _max_real_part(model, guess, value, n_samples):
    shifted = model.with_parameters({NAME: value})
    result = trim(shifted, SPEED, guess=guess)
    assert result.max_residual < 1e-12
    plant = linearize(shifted, result, "fixed", n_samples=n_samples)
    return float(np.max(plant.floquet(rtol=1e-12).exponents.real))


@pytest.mark.slow
def test_max_floquet_real_part_derivative_in_drag_area_is_exact(model):
    result = trim(model, SPEED)
    sens, plant = floquet_sensitivities(model, result, [NAME], step_factor=0.02)
    top = int(np.argmax(sens.exponents.real))
    # the RK4 product's exponents are those of the Magnus monodromy of the same system
    reference = float(np.max(plant.floquet(rtol=1e-12).exponents.real))
    assert sens.exponents.real[top] == pytest.approx(reference, abs=1e-10)
    p0 = model.parameters.value(NAME)
    central = (_max_real_part(model, result, p0 + STEP, plant.n_samples)
               - _max_real_part(model, result, p0 - STEP, plant.n_samples)) / (2 * STEP)
    assert sens.real_gradients[top, 0] == pytest.approx(central, rel=1e-5)
