"""Hill's method refuses a default truncation whose Hill matrix would be huge."""

import numpy as np
import pytest

from symrotor.core.errors import ValidationError
from symrotor.periodic import PeriodicSystem
from symrotor.periodic.floquet import HILL_DEFAULT_MAX_DIM


def _system(n, K):
    rng = np.random.default_rng(3)
    A0 = -np.eye(n) + 0.1 * rng.standard_normal((n, n))
    Ac = 1e-3 * rng.standard_normal((K, n, n))
    return PeriodicSystem.from_trigonometric(A0, Ac, np.zeros_like(Ac), period=1.0)


def test_default_truncation_beyond_the_limit_is_refused_before_any_work():
    n = 10
    K = HILL_DEFAULT_MAX_DIM // (4 * n)  # default H = 2K + 2: (4K + 9) n rows > limit
    with pytest.raises(ValidationError, match="give harmonics=H"):
        _system(n, K).floquet("hill")


def test_an_explicit_truncation_is_accepted_and_agrees_with_the_monodromy():
    system = _system(4, 300)  # default H = 602 would need 4836 rows: fine, but slow
    hill = system.floquet("hill", harmonics=6)
    mono = system.floquet()
    # the 1e-3 harmonics move the exponents by ~1e-6; 6 harmonics converge to ~1e-12
    np.testing.assert_allclose(np.sort(hill.exponents.real), np.sort(mono.exponents.real),
                               atol=1e-8)
