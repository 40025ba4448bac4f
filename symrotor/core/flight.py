"""The flight condition of a trimmed orbit and of the linear model about it.

A :class:`FlightCondition` travels with the stages that describe one operating point,
as python-control's ``OperatingPoint`` does: the trim result
(``TrimResult.flight_condition``) and the linear model about it
(``LinearizedSystem.flight_condition``), so that the design code reads it from the
linear model instead of carrying it alongside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .results import ResultIO

__all__ = ["FlightCondition"]



@dataclass(frozen=True)
class FlightCondition(ResultIO):
    """Steady straight flight: airspeed, flight-path angle and sideslip.

    Parameters
    ----------
    airspeed : float [m/s]
        True airspeed, >= 0.
    flight_path_angle : float [rad]
        Climb positive, ``|gamma| <= pi/2``.
    sideslip : float [rad]
        ``|beta| <= pi/2``.

    Examples
    --------
    >>> from symrotor.core.units import kts_to_ms
    >>> FlightCondition(kts_to_ms(80.0)).airspeed_kts
    80.0
    """

    airspeed: float
    flight_path_angle: float = 0.0
    sideslip: float = 0.0

    def __post_init__(self):
        for name, low, high, unit in (("airspeed", 0.0, math.inf, "m/s"),
                                      ("flight_path_angle", -math.pi / 2, math.pi / 2, "rad"),
                                      ("sideslip", -math.pi / 2, math.pi / 2, "rad")):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and low <= value <= high):
                raise ValueError(f"{name} must be a finite number in [{low:g}, {high:g}] "
                                 f"{unit}, got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def airspeed_kts(self) -> float:
        """Airspeed [kt]."""
        # imported here: symrotor.units (the old path of core.units) binds on first import
        from .units import ms_to_kts

        return float(ms_to_kts(self.airspeed))
