"""Nonlinear time marching of a :class:`~symrotor.model.SymbolicModel`.

``simulate(model, x0, t_final, inputs)`` integrates ``x' = f(x, u, t)`` with a
fixed-step explicit Runge-Kutta scheme on the grid ``t_k = t0 + k h`` (the last step
shortened to land on ``t_final``): the classical fourth-order scheme (``method="rk4"``,
72 steps per revolution by default), or the eighth-order solution of Dormand and
Prince's 8(5,3) pair at a fixed step (``method="dop853"``, 12 stages, 16 steps per
revolution by default: as accurate as RK4 at 72 on the default helicopter with 2/3 of
its evaluations; benchmarks/simulate.py). How it is made fast:

- the model's rates are compiled to C once per model (:func:`symrotor.compile.compiled`,
  cached on disk) as flat SX graphs: ``f`` and ``g`` inlined, common subexpressions
  merged, linear solves kept as calls to the model's own solver, or written out as
  symbolic Cholesky solves when the model declares them symmetric positive definite
  (``SymbolicModel.spd_linear_solves``: the helicopter's mass matrix)
  (:func:`symrotor.compile.flat_function`);
- the first stage ``k1 = f(x_k)`` evaluates ``f`` and ``g`` together, and its outputs are
  the recorded ones at ``t_k``: outputs at almost no extra cost (the point where the run
  stops gets one more evaluation);
- ``mapaccum`` strings a chunk of steps (one rotor revolution, or 256 steps without a
  rotor) into one CasADi Function around the compiled rates, called from Python once
  per chunk on preallocated buffers, so the inner loop never returns to Python.

``method="adams"`` marches with the sixth-order Adams-Bashforth-Moulton pair in PECE
mode (:class:`AdamsPredictorCorrector`, 84 steps per revolution by default): two
evaluations a step whatever the order, the second one giving the outputs at the next
step's start; the run's first five steps are DOP853 steps of the same length (the
history), a last step shortened to land on ``t_final`` an RK4 step.

``method="cvodes"`` uses CasADi's CVODES integrator instead (variable step, for
comparison; outputs at the same points).

Inputs may be

- a constant: a vector in ``model.input_names`` order, or a dict ``{name: value}``
  (inputs not named are zero);
- a ``casadi.Function`` of time ``t -> u`` (evaluated inside the chunk: fast);
- a Python callable ``u(t) -> vector`` (evaluated in Python at every Runge-Kutta
  stage time, a chunk at a time: simple but slow for large runs);
- a :class:`FeedbackLaw` with its own states, integrated jointly with the model
  inside the chunk (closed loop; the stages after the first evaluate only the
  outputs the law measures).
"""

from __future__ import annotations

import re
import sys
import time
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from symrotor.core import interrupt
from symrotor.core.checks import name_index
from symrotor.core.compile import DeferredFunction, compiled_all
from symrotor.core.errors import SimulationError
from symrotor.core.graph import flat_function, inline_call
from symrotor.core.model import SymbolicModel, bind_parameters
from symrotor.core.numpy_call import NumpyCall
from symrotor.core.results import ResultIO

__all__ = ["FeedbackLaw", "STEPS_PER_REV", "SimulationError", "SimulationResult",
           "ExplicitRungeKutta", "RUNGE_KUTTA_SCHEMES", "DEFAULT_STEPS_PER_REV",
           "AdamsPredictorCorrector", "ADAMS_SCHEMES", "ADAMS_STARTER",
           "rates_to_compile", "simulate"]

#: Fixed Runge-Kutta steps per rotor revolution of every simulation by default (5 deg of
#: azimuth; the study, the T-matrix identification and the nonlinear closed loop use it).
STEPS_PER_REV = 72


@dataclass(frozen=True)
class ExplicitRungeKutta:
    """An explicit Runge-Kutta scheme by its Butcher tableau (c, A, b).

    Attributes
    ----------
    name : str
    c : tuple of float
        Stage times as fractions of the step (c[0] = 0).
    a : tuple of tuple of float
        Stage weights, row i has the i weights of the earlier stages.
    b : tuple of float
        Weights of the step.
    order : int
    source : str
    """

    name: str
    c: tuple
    a: tuple
    b: tuple
    order: int
    source: str

    @property
    def stage_times(self) -> tuple:
        """The distinct stage times (fractions of the step), in order of first use."""
        return tuple(dict.fromkeys(self.c))


def _dormand_prince_8() -> ExplicitRungeKutta:
    # The coefficients of Hairer's DOP853 (E. Hairer, S. P. Norsett, G. Wanner, Solving
    # Ordinary Differential Equations I, 2nd ed., Springer 1993, sec. II.5 and its code
    # dop853.f), as scipy ships them (scipy.integrate._ivp.dop853_coefficients, the
    # table behind scipy's DOP853): the 12 stages of the eighth-order solution.
    from scipy.integrate._ivp import dop853_coefficients as dop

    n = dop.N_STAGES
    return ExplicitRungeKutta(
        "dop853", tuple(float(v) for v in dop.C[:n]),
        tuple(tuple(float(v) for v in dop.A[i, :i]) for i in range(n)),
        tuple(float(v) for v in dop.B), 8,
        "Dormand & Prince 8(5,3), eighth-order solution (Hairer, Norsett & Wanner 1993)")


def _classical_rk4() -> ExplicitRungeKutta:
    return ExplicitRungeKutta("rk4", (0.0, 0.5, 0.5, 1.0),
                              ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
                              (1 / 6, 1 / 3, 1 / 3, 1 / 6), 4, "classical Runge-Kutta")


class _SchemesByName(Mapping):
    """Schemes by name, each built on first use (the DOP853 table imports
    scipy.integrate, which ``import symrotor`` should not pay: docs/architecture.md,
    "Measured design choices")."""

    def __init__(self, factories):
        self._factories, self._built = dict(factories), {}

    def __getitem__(self, name):
        if name not in self._built:
            self._built[name] = self._factories[name]()
        return self._built[name]

    def __iter__(self):
        return iter(self._factories)

    def __len__(self):
        return len(self._factories)


#: The fixed-step schemes of :func:`simulate` by ``method`` name.
RUNGE_KUTTA_SCHEMES = _SchemesByName({"rk4": _classical_rk4, "dop853": _dormand_prince_8})


def _lagrange_integrals(nodes) -> tuple:
    """Integrals over [0, 1] of the Lagrange basis polynomials on ``nodes`` (in steps),
    in exact rational arithmetic: the weights of an Adams formula."""
    from fractions import Fraction

    weights = []
    for j, node in enumerate(nodes):
        poly = [Fraction(1)]  # coefficients, lowest degree first
        for i, other in enumerate(nodes):
            if i != j:  # times (s - other) / (node - other)
                scale = Fraction(node - other)
                poly = [(a - other * b) / scale
                        for a, b in zip([Fraction(0), *poly], [*poly, Fraction(0)], strict=True)]
        weights.append(sum(c / (k + 1) for k, c in enumerate(poly)))
    return tuple(weights)


@dataclass(frozen=True)
class AdamsPredictorCorrector:
    """A fixed-step Adams-Bashforth-Moulton pair in PECE mode.

    One step of length h from ``x_n``, with ``f_j`` the rates at the earlier step starts
    ``t_j = t_n - (n - j) h`` (Hairer, Norsett & Wanner, Solving Ordinary Differential
    Equations I, 2nd ed., Springer 1993, sec. III.1)::

        predict   x* = x_n + h sum_j beta_j f_(n-j)                   (Adams-Bashforth)
        evaluate  f* = f(x*, t_n + h)
        correct   x_(n+1) = x_n + h (gamma_0 f* + sum_(j>=1) gamma_j f_(n+1-j))
                                                                         (Adams-Moulton)
        evaluate  f_(n+1) = f(x_(n+1), t_n + h)

    Two evaluations per step whatever the order (the last one also gives the outputs at
    the next step's start); the weights integrate the polynomial through the rates at
    the nodes over the step (:func:`_lagrange_integrals`).

    Attributes
    ----------
    name : str
    beta : tuple of float
        Predictor weights of f_n, f_(n-1), ... (newest first).
    gamma : tuple of float
        Corrector weights of f*, f_n, f_(n-1), ...
    order : int
        Order of the PECE pair (the corrector's).
    source : str
    """

    name: str
    beta: tuple
    gamma: tuple
    order: int
    source: str

    @property
    def history(self) -> int:
        """Number of earlier rates a step needs (f_n back to f_(n-history+1))."""
        return max(len(self.beta), len(self.gamma) - 1)


def _adams_bashforth_moulton(steps: int) -> AdamsPredictorCorrector:
    """The ``steps``-step Adams-Bashforth predictor (order ``steps``) with the
    ``steps``-step Adams-Moulton corrector (order ``steps + 1``)."""
    beta = _lagrange_integrals([-j for j in range(steps)])
    gamma = _lagrange_integrals([1 - j for j in range(steps + 1)])
    return AdamsPredictorCorrector(
        "adams", tuple(float(b) for b in beta), tuple(float(g) for g in gamma), steps + 1,
        f"Adams-Bashforth {steps}-step predictor, Adams-Moulton {steps}-step corrector, "
        "PECE (Hairer, Norsett & Wanner 1993, sec. III.1)")


#: The fixed-step multistep schemes of :func:`simulate` by ``method`` name: ``"adams"``,
#: the sixth-order Adams-Bashforth-Moulton pair (5 steps).
ADAMS_SCHEMES = MappingProxyType({"adams": _adams_bashforth_moulton(5)})
#: The one-step scheme that starts a multistep run: its first ``history`` steps at the
#: same step length (eighth order, so that they add nothing to the run's error).
ADAMS_STARTER = "dop853"
#: Steps per revolution of each scheme by default: RK4's 72 (5 deg), and for DOP853 the
#: count at which it is as accurate on benchmarks/simulate.py's flight from an untrimmed
#: start (5.8e-6 of the largest state over 8 s against 1.5e-5 for RK4 at 72, both against
#: RK4 at 288 steps per revolution). Near trim at 80 kt it is less accurate than RK4 at 72
#: (3.1e-6 against 9.3e-7 with a collective doublet, same benchmark): the innermost
#: aerodynamic station passes close to the reverse-flow boundary there, a fast feature
#: no fixed step of 16-32 per revolution resolves; at 50 kt it is more accurate than RK4
#: at 72 (README, simulation; scripts/integrator_convergence.py).
#: For Adams (two evaluations a step), 84: on the same benchmark as accurate as RK4 at 72
#: in its three flights (untrimmed: 4.9e-6 against 1.5e-5; trimmed at 80 kt with the
#: doublet 8.3e-7 against 9.3e-7 once per revolution, 9.4e-7 for both at the 12 times a
#: revolution its grid shares with the reference's; at 50 kt 5.0e-8 against 5.1e-7) with
#: 168 instead of 288 evaluations per revolution. Near trim at 80 kt it is not uniformly
#: so: kicked from the trim (scripts/integrator_convergence.py's case) 7.4e-7 against
#: RK4's 5.0e-7, and finer steps (96) barely help (the same innermost station).
DEFAULT_STEPS_PER_REV = {"rk4": STEPS_PER_REV, "dop853": 16, "adams": 84}

#: Steps per chunk (one compiled call) for models without a rotor.
CHUNK_STEPS_NO_ROTOR = 256
#: Minimum interval between two progress lines [s].
PROGRESS_INTERVAL = 2.0


@dataclass(frozen=True, eq=False)
class FeedbackLaw:
    """A dynamic feedback law ``xc' = fc(xc, y, t)``, ``u = base_inputs + hc(xc, t)``.

    Parameters
    ----------
    fc : casadi.Function
        ``(xc, y, t) -> xc_dot``; ``y`` is the vector of the model outputs named in
        ``output_names``.
    hc : casadi.Function
        ``(xc, t) -> delta_u``, added to the model inputs named in ``input_names``.
    state_names : tuple of str
        Names of the controller states ``xc``.
    output_names : tuple of str
        Model outputs the law measures (its ``y``), in order.
    input_names : tuple of str
        Model inputs the law drives, in order.
    base_inputs : array_like or dict or None
        Inputs the law adds to (e.g. the trimmed pilot controls), as a vector in
        model input order or a dict; None means zero.
    initial_state : array_like or None
        ``xc`` at the start; None means zero.
    """

    fc: ca.Function
    hc: ca.Function
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    base_inputs: Any = None
    initial_state: Any = None

    def __post_init__(self):
        for attr in ("state_names", "output_names", "input_names"):
            object.__setattr__(self, attr, tuple(getattr(self, attr)))
        nc, ny, nu = len(self.state_names), len(self.output_names), len(self.input_names)
        if not isinstance(self.fc, ca.Function) or not isinstance(self.hc, ca.Function):
            raise ValueError("fc and hc must be casadi.Function objects")
        if self.fc.n_in() != 3 or self.hc.n_in() != 2:
            raise ValueError(f"fc must take (xc, y, t) and hc (xc, t); they take "
                             f"{self.fc.n_in()} and {self.hc.n_in()} inputs")
        if (self.fc.numel_in(0), self.fc.numel_in(1), self.fc.numel_in(2),
                self.fc.numel_out(0)) != (nc, ny, 1, nc):
            raise ValueError(f"fc must map xc ({nc}, state_names), y ({ny}, output_names), "
                             f"t (1) to xc_dot ({nc}); it has sizes {self.fc.numel_in(0)}, "
                             f"{self.fc.numel_in(1)}, {self.fc.numel_in(2)} -> "
                             f"{self.fc.numel_out(0)}")
        if (self.hc.numel_in(0), self.hc.numel_in(1), self.hc.numel_out(0)) != (nc, 1, nu):
            raise ValueError(f"hc must map xc ({nc}), t (1) to delta_u ({nu}, input_names); "
                             f"it has sizes {self.hc.numel_in(0)}, {self.hc.numel_in(1)} -> "
                             f"{self.hc.numel_out(0)}")
        xc0 = np.zeros(nc) if self.initial_state is None else np.asarray(
            self.initial_state, dtype=float).reshape(-1)
        if xc0.size != nc or not np.all(np.isfinite(xc0)):
            raise ValueError(f"initial_state must have {nc} finite entries (state_names), "
                             f"got {xc0}")
        object.__setattr__(self, "initial_state", xc0)


@dataclass(frozen=True, eq=False)
class SimulationResult(ResultIO):
    """Time history of a simulation.

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
    states : ndarray, shape (n, n_states)
        One row per time, columns in ``state_names`` order.
    outputs : dict of str -> ndarray, shape (n,)
        Model outputs (units in ``model.info["output_units"]``).
    inputs : ndarray, shape (n, n_inputs)
        Inputs applied at each time (including any feedback).
    state_names, input_names, output_names : tuple of str
    controller_states : ndarray, shape (n, n_controller_states) or None
    controller_state_names : tuple of str
    success : bool
    status : str
        ``"finished"`` or ``"non-finite state"`` / ``"integrator failure"``.
    message : str
    method : str
        ``"rk4"``, ``"dop853"``, ``"adams"`` or ``"cvodes"``.
    step : float [s]
        Nominal time step (output spacing).
    model_name : str
    wall_time : float [s]
    """

    t: np.ndarray
    states: np.ndarray
    outputs: dict
    inputs: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    controller_states: np.ndarray | None = None
    controller_state_names: tuple = ()
    success: bool = True
    status: str = "finished"
    message: str = ""
    method: str = "rk4"
    step: float = float("nan")
    model_name: str = ""
    wall_time: float = 0.0

    def state(self, name: str) -> np.ndarray:
        """History of one state (or controller state) by name."""
        if name in self.controller_state_names:
            return self.controller_states[:, self.controller_state_names.index(name)]
        # the model states come first: a found name indexes them; any other raises
        names = self.state_names + tuple(self.controller_state_names)
        return self.states[:, name_index(names, name, "state")]

    def input(self, name: str) -> np.ndarray:
        """History of one applied input by name."""
        return self.inputs[:, name_index(self.input_names, name, "input")]

    def signal(self, name: str) -> np.ndarray:
        """History of any state, controller state, output or input by name."""
        if name in self.outputs:
            return self.outputs[name]
        if name in self.input_names:
            return self.input(name)
        if name in self.controller_state_names:
            return self.state(name)
        # the model states come first: a found name indexes them; any other raises
        names = self.state_names + tuple(self.controller_state_names) + tuple(
            self.output_names) + tuple(self.input_names)
        return self.states[:, name_index(names, name, "signal")]

    def plot(self, names=None):
        """One panel per named signal against time; returns a matplotlib Figure.

        ``names`` defaults to the outputs (at most six), else the first six states.
        """
        import matplotlib.pyplot as plt

        if names is None:
            names = list(self.output_names[:6]) or list(self.state_names[:6])
        elif isinstance(names, str):
            names = [names]
        signals = [self.signal(n) for n in names]
        fig, axes = plt.subplots(len(names), 1, sharex=True, squeeze=False,
                                 figsize=(7, 1.8 + 1.4 * len(names)))
        for ax, name, values in zip(axes[:, 0], names, signals, strict=True):
            ax.plot(self.t, values, lw=1)
            ax.set_ylabel(name)
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        title = f"{self.model_name} ({self.method})"
        if not self.success:
            title += f": {self.status}"
        axes[0, 0].set_title(title)
        fig.tight_layout()
        return fig

    def __repr__(self) -> str:
        return (f"SimulationResult({self.model_name!r}, method={self.method!r}, "
                f"t=[{self.t[0]:g}, {self.t[-1]:g}] s, {self.t.size} samples, "
                f"states={len(self.state_names)}, status={self.status!r})")


# -- inputs ----------------------------------------------------------------------------
def _first_non_finite(values: np.ndarray, names) -> str | None:
    """Name of the first non-finite entry of ``values`` (None if all are finite)."""
    bad = np.flatnonzero(~np.isfinite(values))
    return names[int(bad[0])] if bad.size else None


def _input_vector(model: SymbolicModel, value, label: str) -> np.ndarray:
    """A constant input given as vector, dict or None -> vector in model order."""
    nu = model.n_inputs
    if value is None:
        return np.zeros(nu)
    if isinstance(value, Mapping):
        vec = np.zeros(nu)
        for name, v in value.items():
            vec[name_index(model.input_names, name, "input", where=label)] = float(v)
    else:
        vec = np.asarray(value, dtype=float).reshape(-1)
        if vec.size != nu:
            raise ValueError(f"{label} has {vec.size} entries, the model has {nu} inputs "
                             f"({', '.join(model.input_names)})")
    bad = _first_non_finite(vec, model.input_names)
    if bad is not None:
        raise ValueError(f"{label} is not finite (input {bad!r})")
    return vec


@dataclass
class _InputPlan:
    kind: str  # "constant", "casadi", "callable", "feedback"
    base: np.ndarray
    function: Any = None  # casadi Function of t, Python callable or FeedbackLaw
    key: tuple = field(default_factory=tuple)


def _plan_inputs(model: SymbolicModel, inputs) -> _InputPlan:
    nu = model.n_inputs
    if isinstance(inputs, FeedbackLaw):
        for name in inputs.output_names:
            name_index(model.output_names, name, "output", where="the feedback law")
        for name in inputs.input_names:
            name_index(model.input_names, name, "input", where="the feedback law")
        base = _input_vector(model, inputs.base_inputs, "feedback base_inputs")
        return _InputPlan("feedback", base, inputs, ("feedback", id(inputs)))
    if isinstance(inputs, ca.Function):
        if inputs.n_in() != 1 or inputs.numel_in(0) != 1 or inputs.numel_out(0) != nu:
            raise ValueError(f"a casadi.Function input must map t (1) to u ({nu} entries, "
                             f"{', '.join(model.input_names)}); it has {inputs.n_in()} inputs "
                             f"of size {inputs.numel_in(0) if inputs.n_in() else 0} -> "
                             f"{inputs.numel_out(0)}")
        return _InputPlan("casadi", np.zeros(nu), inputs, ("casadi", id(inputs)))
    if callable(inputs):
        return _InputPlan("callable", np.zeros(nu), inputs, ("callable",))
    return _InputPlan("constant", _input_vector(model, inputs, "inputs"), None, ("constant",))


def _evaluate_callable(plan: _InputPlan, model: SymbolicModel, times: np.ndarray) -> np.ndarray:
    """The Python input function at ``times`` -> (n_inputs, len(times))."""
    values = np.empty((model.n_inputs, times.size))
    for j, tj in enumerate(times):
        value = np.asarray(plan.function(float(tj)), dtype=float).reshape(-1)
        if value.size != model.n_inputs:
            raise ValueError(f"the input function returned {value.size} values at t = {tj:g} s; "
                             f"the model has {model.n_inputs} inputs "
                             f"({', '.join(model.input_names)})")
        bad = _first_non_finite(value, model.input_names)
        if bad is not None:
            raise ValueError(f"the input function returned a non-finite value for input "
                             f"{bad!r} at t = {tj:g} s")
        values[:, j] = value
    return values


# -- symbolic pieces -------------------------------------------------------------------
def _closed_loop_graph(model: SymbolicModel, plan: _InputPlan, evaluate, output_names):
    """MX graph of the augmented state ``X = (x, xc)``: symbols [X, t, u_base] and
    expressions Xdot, y, u, where ``evaluate(x, u, t) -> (xdot, y)`` evaluates the model
    and ``y`` holds the outputs ``output_names`` (at least those the feedback law measures)."""
    nx = model.n_states
    nc = len(plan.function.state_names) if plan.kind == "feedback" else 0
    X = ca.MX.sym("X", nx + nc)
    t = ca.MX.sym("t")
    ub = ca.MX.sym("u_base", model.n_inputs)
    x, xc = X[:nx], X[nx:]
    u = ub
    if plan.kind == "casadi":
        u = u + plan.function(t)
    if plan.kind == "feedback":
        law = plan.function
        select = np.zeros((model.n_inputs, len(law.input_names)))
        for j, name in enumerate(law.input_names):
            select[model.input_names.index(name), j] = 1.0
        u = u + ca.mtimes(ca.DM(select), law.hc(xc, t))
    xdot, y = evaluate(x, u, t)
    rates = [xdot]
    if plan.kind == "feedback":
        measured = ca.vertcat(*[y[output_names.index(n)] for n in law.output_names])
        rates.append(law.fc(xc, measured, t))
    return [X, t, ub], ca.vertcat(*rates), y, u, nx + nc


def _closed_loop(model: SymbolicModel, plan: _InputPlan):
    """MX Functions (X, t, u_base) -> Xdot and (X, t, u_base) -> (y, u) of the augmented
    state, differentiable (CVODES uses them)."""
    inputs, rate, y, u, n_aug = _closed_loop_graph(
        model, plan, lambda x, u, t: (model.f(x, u, t), model.g(x, u, t)), model.output_names)
    return (ca.Function("rate", inputs, [rate]), ca.Function("record", inputs, [y, u]),
            n_aug)


# Tag of how the flat rate functions are formed from the model (part of their cache key
# with the model's definition_digest): change it when _fast_model_function changes.
_RATES_RECIPE = "rates-flat-cse-v3"


def _rates_label(model: SymbolicModel, output_names: tuple, kernels: bool = True) -> str:
    label = re.sub(r"\W", "_", model.name) + ("" if kernels else "_splines")
    if not output_names:
        return label + "_rates"
    return label + ("_rates_outputs" if output_names == model.output_names
                    else "_rates_measured")


def _fast_model_function(model: SymbolicModel, output_names: tuple,
                         kernels: bool = True) -> ca.Function:
    """Fast (uncompiled) (x, u, t) -> xdot, or -> (xdot, y) with the outputs
    ``output_names`` of the model (see :func:`symrotor.compile.flat_function`); for a
    model with runtime parameters (x, u, p, t), the same for every p. With ``kernels``
    the airfoil tables' splines are evaluated by their C kernels
    (:mod:`symrotor.core.spline_kernel`) where a compiler is available."""
    x, u, t = ca.MX.sym("x", model.n_states), ca.MX.sym("u", model.n_inputs), ca.MX.sym("t")
    if model.f_p is not None:
        p = [ca.MX.sym("p", len(model.parameters))]
        f, g = model.f_p, model.g_p
    else:
        p, f, g = [], model.f, model.g
    outputs = inline_call(f, [x, u, *p, t])
    if output_names:
        y = inline_call(g, [x, u, *p, t])[0]
        outputs.append(ca.vertcat(*[y[model.output_names.index(n)] for n in output_names]))
    return flat_function(_rates_label(model, output_names, kernels), [x, u, *p, t], outputs,
                         spd_solves=model.spd_linear_solves, evaluation_kernels=kernels)


def _rates_to_compile(model: SymbolicModel, output_names: tuple,
                      kernels: bool = True) -> DeferredFunction:
    """:func:`_fast_model_function`, deferred and keyed by the model's digest: a warm
    cache then loads it without forming the flat graph."""
    digest = model.definition_digest
    solves = "cholesky" if model.spd_linear_solves else "qr"
    splines = "kernels" if kernels else "casadi-splines"
    identity = None if digest is None else (
        f"{_RATES_RECIPE}:{solves}:{splines}:{'|'.join(output_names)}:{digest}")
    return DeferredFunction(_rates_label(model, output_names, kernels), identity,
                            lambda: _fast_model_function(model, output_names, kernels))


def rates_to_compile(model: SymbolicModel, measured_outputs=(), *,
                     evaluation_kernels: bool = True) -> list[DeferredFunction]:
    """The rate Functions :func:`simulate` compiles for a feedback law that measures
    ``measured_outputs`` (names; empty: an open-loop run), for a schedule that compiles
    them together with others (``symrotor.compile.compiled_all``).

    ``evaluation_kernels=False`` gives the same rates with the airfoil tables evaluated
    by CasADi's own B-spline node instead of their C kernels (what simulate compiled
    before the kernels; benchmarks/simulate.py times both)."""
    selections = dict.fromkeys((tuple(model.output_names), tuple(measured_outputs)))
    return [_rates_to_compile(model, s, evaluation_kernels) for s in selections]


_rates_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _model_rates(model: SymbolicModel, *selections: tuple) -> list:
    """:func:`_fast_model_function` compiled for each output selection, once per model
    whatever the inputs or feedback law of a run (they are assembled around it in
    :func:`_rk_chunk`), so a new law or gain does not need the C compiler. A model
    with runtime parameters gets the library of its structure at its p."""
    per_model = _rates_cache.setdefault(model, {})
    missing = list(dict.fromkeys(s for s in selections if s not in per_model))
    built = compiled_all(_rates_to_compile(model, s) for s in missing)
    if model.f_p is not None:
        built = [bind_parameters(fun, model.parameter_vector, fun.name()) for fun in built]
    per_model.update(zip(missing, built, strict=True))
    return [per_model[s] for s in selections]


def _stage_functions(model: SymbolicModel, plan: _InputPlan):
    """(record_stage, rate_stage, n_aug) of the augmented state X = (x, xc): record_stage
    (X, t, u_base) -> (Xdot, y, u) with every output, rate_stage (X, t, u_base) -> Xdot
    evaluating only the outputs a feedback law measures; both around the compiled rates."""
    law = plan.function if plan.kind == "feedback" else None
    measured = tuple(law.output_names) if law else ()
    with_outputs, rates_only = _model_rates(model, tuple(model.output_names), measured)
    inputs, rate, y, u, n_aug = _closed_loop_graph(
        model, plan, lambda x, u, t: tuple(with_outputs(x, u, t)), model.output_names)
    record_stage = ca.Function("record_stage", inputs, [rate, y, u])
    inputs, rate, *_ = _closed_loop_graph(
        model, plan,
        lambda x, u, t: tuple(rates_only(x, u, t)) if measured else (rates_only(x, u, t), None),
        measured)
    return record_stage, ca.Function("rate_stage", inputs, [rate]), n_aug


def _rk_chunk(model: SymbolicModel, plan: _InputPlan, n_steps: int,
              scheme: ExplicitRungeKutta):
    """(chunk, record_stage): chunk (X0, D) -> (X, Y, U) runs ``n_steps`` steps of
    ``scheme``; record_stage is (X, t, u_base) -> (Xdot, y, u).

    Column k of D is [t_k, h_k, u_base(t_k + c h_k) for each distinct stage time c of
    the scheme]; column k of X is the state at t_k + h_k, columns k of Y and U the
    outputs and inputs at t_k: the first stage k1 = f(x_k) evaluates f and g together
    (outputs at almost no extra cost), the other stages only f and the outputs a
    feedback law measures.

    The chunk is a CasADi ``mapaccum`` evaluated by CasADi's virtual machine around the
    compiled model functions: on the default helicopter it runs nearly as fast as the
    same chunk compiled to C (docs/architecture.md, "Measured design choices"), and the
    C compiler then runs once per model instead of once per input kind, feedback law
    and gain.
    """
    record_stage, rate_stage, n_aug = _stage_functions(model, plan)
    nu = model.n_inputs
    times = scheme.stage_times
    X = ca.MX.sym("X", n_aug)
    d = ca.MX.sym("d", 2 + len(times) * nu)
    t, h = d[0], d[1]
    u_at = {c: d[2 + j * nu:2 + (j + 1) * nu] for j, c in enumerate(times)}
    # inlined: each level of MX Function calls costs the virtual machine ~2 us a call
    k1, y, u = record_stage.call([X, t, u_at[scheme.c[0]]], True, False)
    stages = [k1]
    for c, row in zip(scheme.c[1:], scheme.a[1:], strict=True):
        x_stage = X + h * sum(w * k for w, k in zip(row, stages, strict=True) if w != 0.0)
        k_i, = rate_stage.call([x_stage, t + c * h, u_at[c]], True, False)
        stages.append(k_i)
    X_next = X + h * sum(w * k for w, k in zip(scheme.b, stages, strict=True) if w != 0.0)
    step = ca.Function(f"{scheme.name}_step", [X, d], [X_next, y, u])
    label = re.sub(r"\W", "_", model.name)
    return (step.mapaccum(f"sim_{label}_{plan.kind}_{scheme.name}x{n_steps}", n_steps),
            record_stage)


_chunk_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cached_chunk(model: SymbolicModel, plan: _InputPlan, n_steps: int, scheme,
                  build=None):
    """``build(model, plan, n_steps, scheme)`` (default :func:`_rk_chunk`), once per
    model, input plan, chunk length and scheme."""
    # Keep the plan's function object in the value so that its id stays unique.
    per_model = _chunk_cache.setdefault(model, {})
    key = (*plan.key, n_steps, scheme.name)
    if key not in per_model:
        per_model[key] = ((build or _rk_chunk)(model, plan, n_steps, scheme), plan.function)
    return per_model[key][0]


def _adams_chunk(model: SymbolicModel, plan: _InputPlan, n_steps: int,
                 scheme: AdamsPredictorCorrector):
    """(chunk, record_stage): chunk (Z0, D) -> (Z, Y, U) runs ``n_steps`` PECE steps of
    ``scheme``; record_stage as in :func:`_rk_chunk`.

    Z = [X_n, f_n, f_(n-1), ..., f_(n-history+1)] (n_aug x (1 + history)) carries the
    state and the earlier rates from step to step; column k of D is [t_k, h_k,
    u_base(t_k + h_k)]; block k of Z (its 1 + history columns) is the accumulator after
    step k, columns k of Y and U the outputs and inputs at t_k + h_k, from the step's
    second evaluation (the next step's start). A zero-length step leaves X unchanged.
    """
    # Both evaluations call the rates with every output (the predicted state's outputs
    # are dropped): alternating with the rates-only library cost about 6 us a step more
    # on the default helicopter (26 against 32 us for the pair), the two libraries
    # evicting each other from the caches.
    record_stage, _, n_aug = _stage_functions(model, plan)
    nu, history = model.n_inputs, scheme.history
    Z = ca.MX.sym("Z", n_aug, 1 + history)
    d = ca.MX.sym("d", 2 + nu)
    t, h, u_end = d[0], d[1], d[2:]
    X, rates = Z[:, 0], Z[:, 1:]
    beta, gamma = ca.DM(scheme.beta), ca.DM(scheme.gamma[1:])
    x_pred = X + h * ca.mtimes(rates[:, :beta.numel()], beta)
    f_pred = record_stage.call([x_pred, t + h, u_end], True, False)[0]
    X_next = X + h * (scheme.gamma[0] * f_pred + ca.mtimes(rates[:, :gamma.numel()], gamma))
    f_next, y, u = record_stage.call([X_next, t + h, u_end], True, False)
    step = ca.Function(f"{scheme.name}_step", [Z, d],
                       [ca.horzcat(X_next, f_next, rates[:, :history - 1]), y, u])
    label = re.sub(r"\W", "_", model.name)
    return (step.mapaccum(f"sim_{label}_{plan.kind}_{scheme.name}x{n_steps}", n_steps),
            record_stage)


class _Progress:
    def __init__(self, enabled, t0, t_final):
        self.enabled, self.t0, self.t_final = enabled, t0, t_final
        self.start = self.last = time.perf_counter()
        self.printed = False

    def update(self, t_now):
        if self.enabled is False:
            return
        now = time.perf_counter()
        elapsed = now - self.start
        # progress=None: only runs that last more than a couple of seconds report
        if now - self.last < PROGRESS_INTERVAL or (self.enabled is None
                                                   and elapsed < PROGRESS_INTERVAL):
            return
        self.last = now
        done = (t_now - self.t0) / (self.t_final - self.t0)
        left = elapsed * (1 - done) / max(done, 1e-12)
        print(f"symrotor.simulate: t = {t_now:.3f} of {self.t_final:.3f} s ({100 * done:.0f}%), "
              f"{elapsed:.1f} s wall, about {left:.0f} s left", file=sys.stderr, flush=True)
        self.printed = True

    def finish(self, t_now):
        if self.printed:
            print(f"symrotor.simulate: done, t = {t_now:.3f} s in "
                  f"{time.perf_counter() - self.start:.1f} s wall", file=sys.stderr, flush=True)


def _time_grid(model, t0, t_final, steps_per_rev, dt):
    if dt is not None:
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a finite time step > 0 s, got {dt}")
        h = float(dt)
    elif model.rotor_speed > 0:
        if int(steps_per_rev) != steps_per_rev or steps_per_rev < 1:
            raise ValueError(f"steps_per_rev must be an integer >= 1, got {steps_per_rev}")
        h = model.revolution_period / int(steps_per_rev)
    else:
        raise ValueError(f"model {model.name!r} has no rotor (rotor_speed = 0): give dt [s]")
    span = t_final - t0
    n_steps = max(1, int(np.ceil(span / h - 1e-9)))
    starts = t0 + h * np.arange(n_steps)
    steps = np.full(n_steps, h)
    steps[-1] = t_final - starts[-1]  # the last step lands exactly on t_final
    return h, starts, steps


def simulate(model: SymbolicModel, x0, t_final: float, inputs=None, *, t0: float = 0.0,
             steps_per_rev: int | None = None, dt: float | None = None, method: str = "rk4",
             progress: bool | None = None, rtol: float = 1e-8,
             atol: float = 1e-10) -> SimulationResult:
    """Integrate the model from ``x0`` at ``t0`` to ``t_final``.

    Parameters
    ----------
    model : SymbolicModel
    x0 : array_like, shape (n_states,)
        Initial state, in ``model.state_names`` order.
    t_final : float [s]
        End time (> t0); the last step is shortened to land on it exactly.
    inputs : array_like, dict, casadi.Function, callable, FeedbackLaw or None
        Constant vector or ``{name: value}`` (others zero), a casadi Function
        ``t -> u``, a Python callable ``u(t)`` (slow: called at every stage time)
        or a :class:`FeedbackLaw`. None means zero inputs.
    t0 : float [s]
    steps_per_rev : int, optional
        Steps per rotor revolution (used when ``dt`` is None and the model has a rotor);
        default :data:`DEFAULT_STEPS_PER_REV` of the method (72 for ``"rk4"``, 16 for
        ``"dop853"``, 84 for ``"adams"``; CVODES records its outputs on the RK4 grid).
    dt : float or None [s]
        Fixed step; required for a model without a rotor.
    method : {"rk4", "dop853", "adams", "cvodes"}
        Compiled fixed-step RK4 (default); the fixed-step eighth-order Dormand-Prince
        scheme (:data:`RUNGE_KUTTA_SCHEMES`; fewer evaluations for the same accuracy,
        but outputs only at its 16 step starts per revolution: keep RK4 where outputs are
        analysed harmonically); the sixth-order Adams-Bashforth-Moulton pair
        (:data:`ADAMS_SCHEMES`, two evaluations a step, 84 steps per revolution; needs
        ``steps_per_rev`` > 5); or CASADI's CVODES (BDF, variable step, output on the
        same grid; not with a Python-callable input).
    progress : bool or None
        Progress lines on stderr: True always (every couple of seconds), None only
        for runs longer than a couple of seconds, False never.
    rtol, atol : float
        CVODES tolerances (``method="cvodes"`` only).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Bad arguments: wrong-length or non-finite ``x0``, unknown input/output
        names, bad times or steps.
    SimulationError
        A state became non-finite (or CVODES failed); ``error.result`` holds the
        history up to the last finite step.
    """
    if not isinstance(model, SymbolicModel):
        raise ValueError(f"model must be a SymbolicModel, got {type(model).__name__}")
    methods = [*RUNGE_KUTTA_SCHEMES, *ADAMS_SCHEMES, "cvodes"]
    if method not in methods:
        raise ValueError(f"method must be one of {methods}, got {method!r}")
    if steps_per_rev is None:
        steps_per_rev = DEFAULT_STEPS_PER_REV.get(method, STEPS_PER_REV)
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.size != model.n_states:
        raise ValueError(f"x0 has {x0.size} entries, the model has {model.n_states} states "
                         f"({', '.join(model.state_names[:12])}"
                         f"{', ...' if model.n_states > 12 else ''})")
    bad = _first_non_finite(x0, model.state_names)
    if bad is not None:
        raise ValueError(f"x0 is not finite (state {bad!r})")
    t0, t_final = float(t0), float(t_final)
    if not (np.isfinite(t0) and np.isfinite(t_final) and t_final > t0):
        raise ValueError(f"t_final must be finite and > t0 = {t0} s, got {t_final}")
    plan = _plan_inputs(model, inputs)
    if method == "cvodes" and plan.kind == "callable":
        raise ValueError("method='cvodes' needs inputs CasADi can differentiate: a constant, "
                         "a casadi.Function of t or a FeedbackLaw (not a Python callable); "
                         "use method='rk4'")
    h, starts, steps = _time_grid(model, t0, t_final, steps_per_rev, dt)
    n_steps = starts.size
    chunk = model.rotor_speed > 0 and dt is None
    # one revolution per chunk whatever the run length, so one compiled function serves all
    chunk_steps = int(steps_per_rev) if chunk else min(n_steps, CHUNK_STEPS_NO_ROTOR)
    if method in ADAMS_SCHEMES and chunk and chunk_steps <= ADAMS_SCHEMES[method].history:
        raise ValueError(f"method={method!r} needs steps_per_rev > "
                         f"{ADAMS_SCHEMES[method].history} (its history of earlier steps), "
                         f"got {steps_per_rev}")
    law = plan.function if plan.kind == "feedback" else None
    nx = model.n_states
    X0 = np.concatenate([x0, law.initial_state]) if law else x0
    wall_start = time.perf_counter()

    # Outputs and inputs are recorded at the start of each step (from the first
    # Runge-Kutta stage); the point where the run stops gets one more evaluation.
    history_X = [X0[:, None]]
    history_Y, history_U, times = [], [], []
    if method in RUNGE_KUTTA_SCHEMES:
        advance, rate_record = _rk_advance(model, plan, chunk_steps,
                                           RUNGE_KUTTA_SCHEMES[method])
    elif method in ADAMS_SCHEMES:
        advance, rate_record = _adams_advance(model, plan, chunk_steps,
                                              ADAMS_SCHEMES[method], h)
    else:
        rate, record, n_aug = _closed_loop(model, plan)
        advance = _cvodes_advance(model, plan, rate, record, n_aug, rtol, atol)
        rate_record = None
    meter = _Progress(progress, t0, t_final)
    X, t_now = X0, t0
    status, message = "finished", ""
    for first in range(0, n_steps, chunk_steps):
        count = min(chunk_steps, n_steps - first)
        c_starts, c_steps = starts[first:first + count], steps[first:first + count]
        try:
            Xs, Ys, Us = advance(X, c_starts, c_steps)
        except RuntimeError as err:  # CVODES failures
            status, message = "integrator failure", (
                f"the integrator failed between t = {c_starts[0]:g} s and "
                f"{c_starts[-1] + c_steps[-1]:g} s: {err}")
            break
        ends = c_starts + c_steps
        finite = np.all(np.isfinite(Xs), axis=0)
        if not finite.all():
            j = int(np.argmin(finite))
            bad = _first_non_finite(Xs[:, j], model.state_names + (law.state_names if law else ()))
            status = "non-finite state"
            message = (f"state {bad!r} became non-finite at t = {ends[j]:.6g} s "
                       f"(step {first + j + 1} of {n_steps}); the history is kept up to "
                       f"t = {c_starts[j]:.6g} s. Try a smaller step or check the inputs.")
            # states after steps 0..j-1; outputs at the starts of steps 0..j, the last
            # of which is the last finite state
            history_X.append(Xs[:, :j])
            history_Y.append(Ys[:, :j + 1])
            history_U.append(Us[:, :j + 1])
            times.append(c_starts[:j + 1])
            break
        history_X.append(Xs)
        history_Y.append(Ys)
        history_U.append(Us)
        times.append(c_starts)
        X = Xs[:, -1]
        t_now = starts[first + count] if first + count < n_steps else t_final
        meter.update(t_now)
    if status != "non-finite state":  # outputs at the last state (end, or CVODES failure)
        if rate_record is None:
            rate_record = _closed_loop(model, plan)[1]
        *_, y_end, u_end = rate_record(X, t_now,
                                       _stage_inputs(plan, model, np.array([t_now]))[:, 0])
        history_Y.append(np.asarray(y_end).reshape(-1, 1))
        history_U.append(np.asarray(u_end).reshape(-1, 1))
        times.append(np.array([t_now]))
    t_all = np.concatenate(times)
    meter.finish(t_all[-1])
    X_all = np.concatenate(history_X, axis=1).T
    Y_all = np.concatenate(history_Y, axis=1)
    result = SimulationResult(
        t=t_all, states=X_all[:, :nx].copy(),
        outputs={name: Y_all[i].copy() for i, name in enumerate(model.output_names)},
        inputs=np.concatenate(history_U, axis=1).T.copy(),
        state_names=tuple(model.state_names), input_names=tuple(model.input_names),
        output_names=tuple(model.output_names),
        controller_states=X_all[:, nx:].copy() if law else None,
        controller_state_names=tuple(law.state_names) if law else (),
        success=status == "finished", status=status, message=message or "finished",
        method=method, step=h, model_name=model.name,
        wall_time=time.perf_counter() - wall_start)
    if status != "finished":
        raise SimulationError(message, result)
    return result


def _stage_inputs(plan: _InputPlan, model: SymbolicModel, times: np.ndarray) -> np.ndarray:
    """Base inputs (before casadi-function/feedback parts) at ``times``: (nu, len)."""
    if plan.kind == "callable":
        return _evaluate_callable(plan, model, times)
    return np.repeat(plan.base[:, None], times.size, axis=1)


def _padded_grid(starts: np.ndarray, steps: np.ndarray, n: int):
    """(step starts, step lengths) of a chunk of n steps: a short last chunk is padded
    with zero-length steps at its end (they leave the state unchanged; discarded)."""
    pad = n - starts.size
    return (np.concatenate([starts, np.full(pad, starts[-1] + steps[-1])]),
            np.concatenate([steps, np.zeros(pad)]))


def _rk_advance(model, plan, chunk_steps, scheme: ExplicitRungeKutta):
    """(advance, rate_record): advance(X, starts, steps) -> (X at the step ends, outputs
    and inputs at the step starts) over one chunk."""
    fun, rate_record = _cached_chunk(model, plan, chunk_steps, scheme)
    # Evaluate on preallocated numpy buffers: converting the chunk's results from
    # casadi.DM to numpy took ~8% of a helicopter run.
    n = chunk_steps
    call = NumpyCall(fun)
    fractions = scheme.stage_times

    def advance(X, starts, steps):
        count = starts.size
        t_pad, h_pad = _padded_grid(starts, steps, n)
        stage_times = np.concatenate([t_pad + c * h_pad for c in fractions])
        base = _stage_inputs(plan, model, stage_times)
        results = call(np.reshape(X, (-1, 1)),
                       np.vstack([t_pad, h_pad] + [base[:, j * n:(j + 1) * n]
                                                   for j in range(len(fractions))]))
        return tuple(res[:, :count].copy() for res in results)

    return advance, rate_record


def _adams_advance(model, plan, chunk_steps, scheme: AdamsPredictorCorrector, h: float):
    """(advance, rate_record) as :func:`_rk_advance` for an Adams scheme at the step h.

    The run's first ``scheme.history`` steps are :data:`ADAMS_STARTER` steps of the same
    length (the rates at their ends start the history); a last step shorter than h (one
    that lands on t_final) is an RK4 step. The history and the outputs at the next
    step's start are carried from one call to the next (one run, chunk after chunk).
    """
    fun, rate_record = _cached_chunk(model, plan, chunk_steps, scheme, _adams_chunk)
    call = NumpyCall(fun)
    history = scheme.history
    starter, _ = _rk_advance(model, plan, history, RUNGE_KUTTA_SCHEMES[ADAMS_STARTER])
    last_step, _ = _rk_advance(model, plan, 1, RUNGE_KUTTA_SCHEMES["rk4"])
    carried = {}  # "Z": accumulator at the next step's start, "y", "u": outputs there

    def start(X, starts, steps):
        Xs, Ys, Us = starter(X, starts, steps)
        if starts.size == history:
            ends = starts + steps
            records = [rate_record(Xs[:, j], ends[j], _stage_inputs(plan, model,
                                                                      ends[j:j + 1])[:, 0])
                       for j in range(history)]
            carried["Z"] = np.column_stack(
                [Xs[:, -1]] + [np.asarray(r[0]).ravel() for r in reversed(records)])
            carried["y"], carried["u"] = (np.asarray(v).ravel() for v in records[-1][1:])
        return Xs, Ys, Us

    def multistep(starts, steps):
        count = starts.size
        t_pad, h_pad = _padded_grid(starts, steps, chunk_steps)
        base = _stage_inputs(plan, model, t_pad + h_pad)
        Zs, Y_end, U_end = call(carried["Z"], np.vstack([t_pad, h_pad, base]))
        blocks = Zs.reshape(Zs.shape[0], chunk_steps, 1 + history)
        carried["Z"] = blocks[:, count - 1, :].copy()
        Ys = np.column_stack([carried["y"], Y_end[:, :count - 1]])
        Us = np.column_stack([carried["u"], U_end[:, :count - 1]])
        carried["y"], carried["u"] = Y_end[:, count - 1].copy(), U_end[:, count - 1].copy()
        return blocks[:, :count, 0].copy(), Ys, Us

    def advance(X, starts, steps):
        parts, first = [], 0
        full = int(np.count_nonzero(steps >= h * (1.0 - 1e-9)))
        if "Z" not in carried:
            first = min(history, full)
            if first:
                parts.append(start(X, starts[:first], steps[:first]))
        if first < full and "Z" in carried:
            parts.append(multistep(starts[first:full], steps[first:full]))
            first = full
        if first < starts.size:  # the shortened last step, or a run too short to start
            X_now = parts[-1][0][:, -1] if parts else X
            parts.append(last_step(X_now, starts[first:], steps[first:]))
        return tuple(np.concatenate([p[k] for p in parts], axis=1) for k in range(3))

    return advance, rate_record


def _cvodes_advance(model, plan, rate, record, n_aug, rtol, atol) -> Callable:
    # Time relative to the chunk start (a parameter), so one integrator serves every
    # chunk with the same grid; at most two grids (full chunks and the last one).
    X = ca.MX.sym("X", n_aug)
    tau = ca.MX.sym("tau")
    p = ca.MX.sym("p", 1 + model.n_inputs)
    dae = {"x": X, "t": tau, "p": p, "ode": rate(X, p[0] + tau, p[1:])}
    integrators: dict[tuple, ca.Function] = {}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}

    def advance(X0, starts, steps):
        grid = tuple(np.round(starts - starts[0] + steps, 15))
        if grid not in integrators:
            integrators[grid] = ca.integrator("cvodes_chunk", "cvodes", dae, 0.0,
                                              list(grid), opts)
        params = np.concatenate([[starts[0]], plan.base])
        Xs = np.asarray(interrupt.call(integrators[grid], x0=X0, p=params,
                                       what="the CVODES integration")["xf"])
        # outputs at the step starts, as the Runge-Kutta path records them
        at_starts = np.column_stack([X0, Xs[:, :-1]])
        rec = record.map(starts.size)
        Ys, Us = (np.asarray(v) for v in rec(at_starts, starts[None, :],
                                             np.repeat(plan.base[:, None], starts.size, axis=1)))
        return Xs, Ys, Us

    return advance
