"""The exceptions of symrotor, trim and design: one base class and one rule.

Every error the packages raise on purpose derives from :class:`SymrotorError`, so
``except SymrotorError`` catches them all; each also derives from the built-in type
it has always been (``ValueError``, ``KeyError``, ``RuntimeError``), so existing
``except ValueError`` or ``except RuntimeError`` clauses keep working.

The rule (docs/architecture.md, "Failures"):

* Bad input raises :class:`ValidationError` (a ``ValueError``) before any work, with a
  message that names the parameter, the valid range and the unit.
* A function that cannot deliver what it promises raises its error and attaches what
  it computed (:class:`TrimError` with the last iterate, :class:`SimulationError` with
  the history so far).
* A function whose every outcome is an answer, of a quality it reports, returns a
  result with a status instead (``TuningResult.converged`` / ``feasible``, sweeps and
  studies with their ``failures``, a Floquet result with its error estimate and a
  ``FloquetAccuracyWarning``).
* Ctrl-C raises ``KeyboardInterrupt``, also when CasADi turned it into a failed solve
  (:mod:`symrotor.core.interrupt`); nothing retries after it.

The classes live here, in the lowest layer, so that every layer (and the command line)
can raise and catch them without importing upward; the homes they had before
(``trim.TrimError``, ``symrotor.simulate.SimulationError``, ``design.tuning.TuningError``,
``symrotor.model.UnknownNameError``) re-export the same objects.
"""

from __future__ import annotations

__all__ = ["ConfigurationError", "ResultFileError", "SimulationError", "SymrotorError",
           "TrimError", "TuningError", "UnknownNameError", "ValidationError"]


class SymrotorError(Exception):
    """Base class of every error symrotor, trim and design raise on purpose.

    Every subclass pickles with its message and all its attributes (what it computed
    reaches the caller across a process boundary, e.g. from a worker of a process pool
    or of Dask): unpickling does not call ``__init__``, whose signature a subclass may
    extend.
    """

    def __reduce__(self):
        return _rebuilt_error, (type(self), self.args), self.__dict__ or None


def _rebuilt_error(cls, args):
    """An instance of the exception class ``cls`` with ``args``, without its __init__
    (the attributes are restored by pickle from the instance's state)."""
    error = cls.__new__(cls, *args)
    error.args = args
    return error


class ValidationError(SymrotorError, ValueError):
    """Bad input, refused before any work (the message names the parameter and range)."""


class ConfigurationError(ValidationError):
    """An invalid helicopter configuration: a field's type or range, a section, a file."""


class UnknownNameError(ValidationError, KeyError):
    """A state, input, output (or other signal) name that is not there (catch as either
    ``KeyError`` or ``ValueError``)."""

    def __str__(self):  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""


class ResultFileError(ValidationError):
    """A file that is not a result saved by ``ResultIO.save`` of the expected type."""


class TrimError(SymrotorError, RuntimeError):
    """The trim did not converge.

    Attributes
    ----------
    residuals : dict[str, float]
        Max-norm of the equations per group, in the group's units.
    status : str
        IPOPT's return status.
    last_iterate : dict
        ``controls``, ``coefficients``, ``inputs``, ``angle_of_attack`` at the last iterate.
    max_residual : float
        Max-norm of the scaled (dimensionless) equations at the last iterate: the same
        quantity as ``TrimResult.max_residual`` of a converged trim.
    last_solved : TrimResult or None
        When the trim went by continuation in airspeed from hover: the fastest point it
        solved before the step that failed (None otherwise, or if the first step failed).
    """

    def __init__(self, message, residuals, status, last_iterate, max_residual=float("nan"),
                 last_solved=None):
        super().__init__(message)
        self.residuals = residuals
        self.status = status
        self.last_iterate = last_iterate
        self.max_residual = float(max_residual)
        self.last_solved = last_solved


class SimulationError(SymrotorError, RuntimeError):
    """A simulation stopped early; ``result`` holds the history computed so far."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class TuningError(SymrotorError, RuntimeError):
    """The optimiser did not find weights meeting the constraints (carries the best found)."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result
