"""The model contract shared by every stage: a labelled first-order ODE.

A :class:`SymbolicModel` is ``x' = f(x, u, t)``, ``y = g(x, u, t)`` given as CasADi
Functions (SX or MX inside), with state, input and output labels, the frame it is
written in and the rotor data needed to reason about periodicity. Everything
downstream (simulation, trim, linearization, design) consumes only this contract,
so a user-built model works with all of them.

Numerical evaluation goes through compiled C code (``symrotor.compile``); the
compiled functions are built lazily on first use and cached on disk.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from .checks import name_index
from .compile import DeferredFunction, compiled
from .errors import UnknownNameError, ValidationError  # noqa: F401 (UnknownNameError: its former home)
from .graph import flat_function, inline_call
from .mbc import frame_period, transform_frame
from .parameters import ModelParameters, flatten_changes
from .roles import StateRole

# Tag of how jacobian_function is formed from f and g (part of its cache key with
# definition_digest): change it when the recipe changes, so that libraries built by the
# old recipe are not reused.
_JACOBIAN_RECIPE = "jacobian-flat-cse-v1"

# Tag of how the parametric compiled Functions are formed (see _JACOBIAN_RECIPE).
_PARAMETRIC_RECIPE = "parametric-v1"
_P_ARGS = ["x", "u", "p", "t"]
_PARAMETRIC_OUTPUTS = {"rhs": ("xdot",), "out": ("y",), "jac": ("A", "B", "C", "D"),
                       "jac_p": ("f_p", "g_p"), "jac_dir": ("dA",)}

FRAMES = ("rotating", "fixed", "none")


def bind_parameters(fun: ca.Function, p, name: str) -> ca.Function:
    """``fun(x, u, p, t)`` at a fixed p, as an MX Function ``(x, u, t)`` that inlines into
    its callers (so that a compiled ``fun`` stays one library for every p)."""
    x = ca.MX.sym("x", fun.sparsity_in(0))
    u = ca.MX.sym("u", fun.sparsity_in(1))
    t = ca.MX.sym("t", fun.sparsity_in(3))
    return ca.Function(name, [x, u, t], fun.call([x, u, ca.DM(p), t]), ["x", "u", "t"],
                       fun.name_out(), {"always_inline": True})


@dataclass(frozen=True)
class BladeCoordinates:
    """One blade degree of freedom repeated on every blade (for multiblade transforms).

    Attributes
    ----------
    position : tuple[int, ...]
        State indices of the coordinate on blades 0..N-1 (rotating frame).
    velocity : tuple[int, ...] or None
        State indices of its time derivative on blades 0..N-1, or None for a
        first-order coordinate.
    name : str
        Name of the coordinate (e.g. ``"flap1"``).
    """

    position: tuple[int, ...]
    velocity: tuple[int, ...] | None
    name: str


@dataclass(frozen=True, eq=False)
class SymbolicModel:
    """A labelled ODE model ``x' = f(x, u, t)``, ``y = g(x, u, t)``.

    Parameters
    ----------
    f : casadi.Function
        ``f(x, u, t) -> xdot`` [state units / s].
    g : casadi.Function
        ``g(x, u, t) -> y``.
    state_names, input_names, output_names : tuple of str
    frame : str
        ``"rotating"`` (individual blade coordinates), ``"fixed"`` (multiblade
        coordinates) or ``"none"`` (no rotor).
    rotor_speed : float [rad/s]
        Omega; 0 for models without a rotor.
    n_blades : int
    blades : tuple of BladeCoordinates
        Which states are per-blade coordinates in the rotating frame; a fixed-frame
        model made by ``with_frame`` keeps the same indices (now its multiblade
        coordinates) so that the inverse transform can use them.
    config : object
        The parameter object the model was built from (for provenance).
    info : dict
        Free-form metadata (units of outputs, notes).
    name : str
    state_roles : tuple of StateRole
        What each state is (blade coordinate, fuselage, inflow, ...), one per state, or
        empty when the model does not say; ``with_frame`` rewrites the blade roles with
        the coordinates and ``linearize`` carries them to the linear system, whose
        modes are named from them (:mod:`symrotor.core.roles`, docs/modes.md).
    f_p, g_p : casadi.Function, optional
        A model with runtime parameters (docs/parameters.md) gives ``f_p(x, u, p, t)``
        and ``g_p(x, u, p, t)`` and ``parameters``; pass ``f=None, g=None``: they are
        then ``f_p`` and ``g_p`` at ``p = parameters.vector`` (small MX Functions). The
        compiled functions (rates, outputs, Jacobians, the flat rates of ``simulate``,
        the trim residual) are built from ``f_p`` and ``g_p`` with p an input, so one
        compiled library serves every value of p.
    parameters : ModelParameters, optional
        The labelled runtime parameter vector (names, units, defaults, ranges, values).
    spd_linear_solves : bool
        Every linear solve ``A \\ b`` in f and g has a symmetric positive-definite A
        (a mass matrix): the flat rates ``simulate`` evaluates then solve it by a
        symbolic Cholesky factorization instead of the QR node
        (``symrotor.core.graph.flat_function``). ``replace`` with a new f, g, f_p or
        g_p resets it to False unless it is given too.
    """

    f: ca.Function
    g: ca.Function
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    frame: str = "none"
    rotor_speed: float = 0.0
    n_blades: int = 0
    blades: tuple[BladeCoordinates, ...] = ()
    config: Any = None
    info: dict = field(default_factory=dict)
    name: str = "model"
    state_roles: tuple[StateRole, ...] = ()
    f_p: ca.Function | None = None
    g_p: ca.Function | None = None
    parameters: ModelParameters | None = None
    spd_linear_solves: bool = False
    _compiled: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.spd_linear_solves, bool):
            raise ValueError(f"spd_linear_solves must be True or False, got "
                             f"{self.spd_linear_solves!r}")
        self._bind_parameters()
        if self.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {self.frame!r}")
        nx, nu, ny = len(self.state_names), len(self.input_names), len(self.output_names)
        for fun, label in ((self.f, "f"), (self.g, "g")):
            if fun.n_in() != 3:
                raise ValueError(f"{label} must take (x, u, t), it takes {fun.n_in()} inputs")
            if fun.size1_in(0) != nx or fun.size1_in(1) != nu or fun.numel_in(2) != 1:
                raise ValueError(
                    f"{label} inputs have sizes {fun.size1_in(0)}, {fun.size1_in(1)}, "
                    f"{fun.numel_in(2)}; expected x: {nx} (state_names), u: {nu} "
                    "(input_names), t: 1"
                )
        if self.f.size1_out(0) != nx:
            raise ValueError(f"f returns {self.f.size1_out(0)} rates, expected {nx}")
        if self.g.size1_out(0) != ny:
            raise ValueError(f"g returns {self.g.size1_out(0)} outputs, expected {ny}")
        for names, label in (
            (self.state_names, "state_names"),
            (self.input_names, "input_names"),
            (self.output_names, "output_names"),
        ):
            if len(set(names)) != len(names):
                raise ValueError(f"{label} has duplicate names")
        roles = tuple(self.state_roles)
        if roles and (len(roles) != nx or not all(isinstance(r, StateRole) for r in roles)):
            raise ValueError(f"state_roles must be empty or one StateRole per state ({nx}), "
                             f"got {len(roles)} entries")
        object.__setattr__(self, "state_roles", roles)
        if self.rotor_speed < 0 or not np.isfinite(self.rotor_speed):
            raise ValueError(f"rotor_speed must be finite and >= 0 rad/s, got {self.rotor_speed}")

    def _bind_parameters(self) -> None:
        """Check f_p, g_p and parameters; f, g = f_p, g_p at the current values."""
        given = [v is not None for v in (self.f_p, self.g_p, self.parameters)]
        if not any(given):
            return
        if not all(given):
            raise ValueError("a model with runtime parameters needs f_p, g_p and parameters")
        if not isinstance(self.parameters, ModelParameters):
            raise ValueError(f"parameters must be a ModelParameters, got "
                             f"{type(self.parameters).__name__}")
        n_p = len(self.parameters)
        for fun, label in ((self.f_p, "f_p"), (self.g_p, "g_p")):
            if fun.n_in() != 4 or fun.numel_in(2) != n_p:
                raise ValueError(f"{label} must take (x, u, p, t) with p of {n_p} entries "
                                 f"(parameters), it takes {fun.n_in()} inputs")
        p = ca.DM(self.parameters.vector)
        for label, fun in (("f", self.f_p), ("g", self.g_p)):
            if getattr(self, label) is None:
                object.__setattr__(self, label, bind_parameters(fun, p, fun.name()))

    # -- sizes, labels ------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_outputs(self) -> int:
        return len(self.output_names)

    @property
    def period(self) -> float | None:
        """Period [s] of the model's periodic orbits in its frame, None without a rotor.

        T_rev = 2 pi / Omega in the rotating frame; in the fixed frame T_rev / N for odd
        N and 2 T_rev / N for even N (:func:`symrotor.core.mbc.frame_period`).
        """
        return frame_period(self.frame, self.n_blades, self.rotor_speed)

    @property
    def revolution_period(self) -> float:
        """Duration of one rotor revolution 2 pi / Omega [s] (inf without a rotor)."""
        return 2 * np.pi / self.rotor_speed if self.rotor_speed > 0 else np.inf

    def state_index(self, name: str) -> int:
        return name_index(self.state_names, name, "state")

    def input_index(self, name: str) -> int:
        return name_index(self.input_names, name, "input")

    def output_index(self, name: str) -> int:
        return name_index(self.output_names, name, "output")

    def replace(self, **changes) -> SymbolicModel:
        """A copy with some fields changed (compiled functions are rebuilt lazily).

        A parametric model given new ``f_p``/``g_p`` or ``parameters`` rebinds f and g
        (unless they are given too). Given a new ``f`` or ``g`` alone, a parametric model
        becomes a model without runtime parameters (f and g at the current p): f_p and
        g_p would no longer describe it, and the compiled paths that use them would
        silently ignore the new function."""
        given = set(changes)
        if {"f", "g", "f_p", "g_p"} & given:
            changes.setdefault("spd_linear_solves", False)  # the new graphs must say so
        if self.f_p is not None and {"f_p", "g_p", "parameters"} & given:
            changes.setdefault("f", None)
            changes.setdefault("g", None)
        elif self.f_p is not None and {"f", "g"} & given:
            changes.setdefault("f", self.f)
            changes.setdefault("g", self.g)
            changes.update(f_p=None, g_p=None, parameters=None, _compiled={})
        if {"f_p", "g_p"} & set(changes):
            changes.setdefault("_compiled", {})
        return dataclasses.replace(self, **changes)

    # -- runtime parameters -------------------------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the runtime parameters (empty for a model without them)."""
        return self.parameters.names if self.parameters is not None else ()

    @property
    def parameter_vector(self) -> np.ndarray:
        """The current runtime parameter values p (empty without parameters)."""
        return self.parameters.vector if self.parameters is not None else np.zeros(0)

    def with_parameters(self, changes=None, **sections) -> SymbolicModel:
        """The same model at other runtime parameter values: no rebuild, no compile.

        ``model.with_parameters(fuselage={"mass": 2500.0}, environment={"density": 1.0})``
        (the layout of ``HelicopterConfig.replace``) or
        ``model.with_parameters({"fuselage.mass": 2500.0})``. The compiled libraries
        of the model are shared (they take p as an input); ``config`` and the
        value-dependent ``info`` entries follow the new values.

        Raises
        ------
        UnknownNameError
            A name that is not a runtime parameter (the message lists them).
        ConfigurationError
            A value out of range, with the configuration's message.
        """
        flat = flatten_changes(changes, sections)
        if self.parameters is None:
            if flat:
                raise ValidationError(f"model {self.name!r} has no runtime parameters; "
                                      f"cannot set {', '.join(flat)}")
            return self
        if not flat:
            return self
        params, config, info_changes = self.parameters.updated(flat, self.config)
        info = {**self.info, **info_changes}
        return dataclasses.replace(self, f=None, g=None, parameters=params,
                                   config=self.config if config is None else config,
                                   info=info, _compiled=self._compiled)


    # -- compiled functions -------------------------------------------------------------
    @cached_property
    def _symbols(self):
        x = ca.MX.sym("x", self.n_states)
        u = ca.MX.sym("u", self.n_inputs)
        t = ca.MX.sym("t")
        return x, u, t

    def _plain(self, label: str, outputs: list) -> ca.Function:
        x, u, t = self._symbols
        return ca.Function(f"{self.name}_{label}", [x, u, t], outputs, ["x", "u", "t"],
                           [f"o{i}" for i in range(len(outputs))])

    def functions_to_compile(self) -> list:
        """What :attr:`rhs_function`, :attr:`output_function` and
        :attr:`jacobian_function` compile (Functions and DeferredFunctions), for a
        schedule that compiles them together (``symrotor.compile.compiled_all``); the
        properties then load the cached libraries."""
        if self.f_p is not None:  # the libraries of the structure, shared by every p
            return [self._parametric_recipe(label) for label in ("jac", "rhs", "out")]
        x, u, t = self._symbols
        return [self._jacobian_recipe(), self._plain("rhs", [self.f(x, u, t)]),
                self._plain("out", [self.g(x, u, t)])]

    def _bound(self, label: str) -> ca.Function:
        """The parametric compiled Function ``label`` at the current p: (x, u, t) -> ..."""
        fun = self.parametric_function(label)
        return bind_parameters(fun, ca.DM(self.parameter_vector), fun.name())

    @cached_property
    def rhs_function(self) -> ca.Function:
        """Compiled ``(x, u, t) -> xdot``."""
        if self.f_p is not None:
            return self._bound("rhs")
        x, u, t = self._symbols
        return compiled(self._plain("rhs", [self.f(x, u, t)]))

    @cached_property
    def output_function(self) -> ca.Function:
        """Compiled ``(x, u, t) -> y``."""
        if self.f_p is not None:
            return self._bound("out")
        x, u, t = self._symbols
        return compiled(self._plain("out", [self.g(x, u, t)]))

    @cached_property
    def jacobian_function(self) -> ca.Function:
        """Compiled ``(x, u, t) -> (A, B, C, D)``: exact Jacobians of f and g.

        Differentiated with f and g inlined and their common subexpressions merged
        (:func:`symrotor.compile.flat_function`): on the helicopter the Jacobians then
        share the mass-matrix and aerodynamic work, which makes them several times
        cheaper to evaluate and to compile than differentiating the two call nodes
        (docs/architecture.md, "Measured design choices").
        """
        if self.f_p is not None:
            return self._bound("jac")
        return compiled(self._jacobian_recipe())

    def _jacobian_recipe(self) -> DeferredFunction:
        """The Jacobians (A, B, C, D) as a DeferredFunction keyed by the model's digest."""
        name = f"{self.name}_jac"

        def build():
            x, u, t = self._symbols
            xdot = inline_call(self.f, [x, u, t])[0]
            y = inline_call(self.g, [x, u, t])[0]
            return flat_function(name, [x, u, t],
                                 [ca.jacobian(xdot, x), ca.jacobian(xdot, u),
                                  ca.jacobian(y, x), ca.jacobian(y, u)])

        digest = self.definition_digest
        return DeferredFunction(
            name, None if digest is None else f"{_JACOBIAN_RECIPE}:{digest}", build)

    def parametric_function(self, label: str) -> ca.Function:
        """A compiled Function of (x, u, p, t), shared by every value of p.

        ``label``: ``"rhs"`` -> xdot, ``"out"`` -> y, ``"jac"`` -> (A, B, C, D) (exact
        Jacobians with respect to x and u, formed as :attr:`jacobian_function`),
        ``"jac_p"`` -> (df/dp, dg/dp) (exact, for sensitivities), ``"jac_dir"``:
        (x, u, p, t, dx, du, dp) -> the directional derivative of A = df/dx along
        (dx, du, dp) (second derivatives of f, for Floquet sensitivities of a trimmed
        orbit; dense (n_x, n_x), forward mode). Each is keyed in the
        compile cache by :attr:`definition_digest` (the structure, not the values) and
        built once per process for all the models :meth:`with_parameters` makes.
        """
        if self.f_p is None:
            raise ValidationError(f"model {self.name!r} has no runtime parameters")
        if label not in _PARAMETRIC_OUTPUTS:
            raise ValueError(f"label must be one of {sorted(_PARAMETRIC_OUTPUTS)}, got "
                             f"{label!r}")
        store = self._shared_store()
        if label not in store:
            store[label] = compiled(self._parametric_recipe(label))
        return store[label]

    def _parametric_recipe(self, label: str) -> DeferredFunction:
        name = f"{self.name}_{label}_p"

        def build():
            x, u, t = self._symbols
            p = ca.MX.sym("p", len(self.parameters))
            args = [x, u, p, t]
            outputs = _PARAMETRIC_OUTPUTS[label]
            if label == "rhs":
                return ca.Function(name, args, [self.f_p(*args)], _P_ARGS, list(outputs))
            if label == "out":
                return ca.Function(name, args, [self.g_p(*args)], _P_ARGS, list(outputs))
            xdot = inline_call(self.f_p, args)[0]
            if label == "jac_dir":
                seeds = [ca.MX.sym(f"d{k}", a.sparsity()) for k, a in zip("xup", args,
                                                                          strict=False)]
                d_a = ca.jtimes(ca.jacobian(xdot, x), ca.vertcat(x, u, p), ca.vertcat(*seeds))
                return flat_function(name, args + seeds, [ca.densify(d_a)])
            y = inline_call(self.g_p, args)[0]
            wrt = (x, u) if label == "jac" else (p,)
            # (A, B, C, D) for "jac", (df/dp, dg/dp) for "jac_p"
            return flat_function(name, args, [ca.jacobian(e, w) for e in (xdot, y)
                                              for w in wrt])

        return DeferredFunction(name, f"{_PARAMETRIC_RECIPE}:{label}:{self.definition_digest}",
                                build)

    def _shared_store(self) -> dict:
        """The compiled parametric Functions, shared with the models of other values."""
        store = self._compiled
        if store.get("f_p") is not self.f_p or store.get("g_p") is not self.g_p:
            store = {"f_p": self.f_p, "g_p": self.g_p}  # another definition: its own store
            object.__setattr__(self, "_compiled", store)
        return store

    @cached_property
    def definition_digest(self) -> str | None:
        """SHA-256 of the serialized f and g: what every derived Function is made of.

        Keys the compile cache of Functions derived from the model
        (:class:`symrotor.compile.DeferredFunction`), so that a warm cache loads them
        without forming them (forming and generating code for the helicopter's
        Jacobians costs several times the digest). None when f or g cannot be serialized
        (e.g. a Callback); their Functions are then keyed by their generated source.
        A model with runtime parameters is digested from ``f_p`` and ``g_p``: the same
        for every value of p (:attr:`parameter_digest` tells values apart).
        """
        f, g = (self.f_p, self.g_p) if self.f_p is not None else (self.f, self.g)
        try:
            digest = hashlib.sha256(f.serialize().encode())
            digest.update(g.serialize().encode())
        except RuntimeError:
            return None
        return digest.hexdigest()

    @property
    def parameter_digest(self) -> str:
        """SHA-256 of the definition and the runtime parameter values: this model's
        identity (e.g. whether a sweep's saved points belong to it)."""
        digest = hashlib.sha256(str(self.definition_digest).encode())
        for name, value in zip(self.parameter_names, self.parameter_vector, strict=True):
            digest.update(f"{name}={value!r};".encode())
        return digest.hexdigest()

    # -- numpy evaluation ---------------------------------------------------------------
    def _check(self, x, u):
        x = np.asarray(x, dtype=float).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        if x.size != self.n_states:
            raise ValueError(f"x has {x.size} entries, the model has {self.n_states} states")
        if u.size != self.n_inputs:
            raise ValueError(f"u has {u.size} entries, the model has {self.n_inputs} inputs")
        return x, u

    def rhs(self, x, u, t: float = 0.0) -> np.ndarray:
        """State derivative at (x, u, t), in the order of ``state_names``."""
        x, u = self._check(x, u)
        return np.asarray(self.rhs_function(x, u, t)).reshape(-1)

    def output(self, x, u, t: float = 0.0) -> np.ndarray:
        """Outputs at (x, u, t), in the order of ``output_names``."""
        x, u = self._check(x, u)
        return np.asarray(self.output_function(x, u, t)).reshape(-1)

    def jacobians(self, x, u, t: float = 0.0):
        """Exact (A, B, C, D) = d(f, g)/d(x, u) at (x, u, t), dense numpy arrays."""
        x, u = self._check(x, u)
        return tuple(np.asarray(m) for m in self.jacobian_function(x, u, t))

    def with_frame(self, frame: str) -> SymbolicModel:
        """The same model written in another frame (``"rotating"`` or ``"fixed"``)."""
        if frame == self.frame:
            return self
        return transform_frame(self, frame)

    def __repr__(self) -> str:
        return (f"SymbolicModel({self.name!r}, frame={self.frame!r}, states={self.n_states}, "
                f"inputs={self.n_inputs}, outputs={self.n_outputs}, "
                f"rotor_speed={self.rotor_speed:g} rad/s, n_blades={self.n_blades})")
