"""Multiblade (Coleman) coordinates: exact rotating <-> fixed frame transformation.

For N blades, blade b = 0..N-1 at psi_b = psi + 2 pi b / N, psi = Omega t, a blade
coordinate q_b is written (docs/equations.md)

    q_b = q0 + sum_k (qkc cos k psi_b + qks sin k psi_b) + (-1)^b qd,

with k = 1..(N-1)/2 (odd N) or 1..N/2-1 (even N), and qd only for even N. In
matrix form q = T1(psi) z. The closed-form inverse (the forward multiblade
transform) is

    q0 = (1/N) sum q_b,  qkc = (2/N) sum q_b cos k psi_b,  qks = (2/N) sum q_b sin k psi_b,
    qd = (1/N) sum (-1)^b q_b.

With T2 = dT1/dpsi and T3 = d2T1/dpsi2 (constant Omega), qdot = T1 zdot + Omega T2 z.
The fixed-frame model is built nonlinearly and exactly: the blade states are
x_rot = Tbar(t) z, and zdot = Tbar(t)^-1 (f_rot(Tbar(t) z, u, t) - dTbar/dt z).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:  # annotations only: model.py imports this module (SymbolicModel.with_frame)
    from .model import SymbolicModel

__all__ = [
    "convert_states",
    "frame_period",
    "fixed_frame_state_names",
    "fixed_to_rotating_states",
    "mbc_matrices",
    "multiblade_harmonics",
    "multiblade_suffixes",
    "rotating_to_fixed_states",
    "transform_frame",
]


def multiblade_harmonics(n_blades: int) -> tuple[tuple[str, int], ...]:
    """The multiblade coordinates of ``n_blades`` blades as (kind, harmonic) pairs.

    kind is ``"0"`` (collective), ``"c"``/``"s"`` (cyclic cosine/sine of harmonic k)
    or ``"d"`` (reactionless, even N only); the order is 0, 1c, 1s, 2c, 2s, ..., d.
    """
    if not isinstance(n_blades, (int, np.integer)) or n_blades < 1:
        raise ValueError(f"n_blades must be an integer >= 1, got {n_blades!r}")
    n = int(n_blades)
    coords: list[tuple[str, int]] = [("0", 0)]
    for k in range(1, (n - 1) // 2 + 1):
        coords += [("c", k), ("s", k)]
    if n % 2 == 0:
        coords.append(("d", n // 2))
    return tuple(coords)


def frame_period(frame: str, n_blades: int, rotor_speed: float) -> float | None:
    """Period [s] of a rotor model written in ``frame`` (docs/equations.md "Periodicity").

    ``2 pi / Omega`` in the rotating frame; in the fixed frame ``2 pi / (N Omega)`` for
    odd N and ``4 pi / (N Omega)`` for even N (the reactionless coordinates flip sign
    over ``2 pi / (N Omega)``); None for frame ``"none"`` or without a rotor.

    Examples
    --------
    >>> import math
    >>> frame_period("fixed", 4, 2 * math.pi) == frame_period("rotating", 4, 2 * math.pi) / 2
    True
    >>> frame_period("fixed", 3, 2 * math.pi)
    0.3333333333333333
    """
    if frame == "none" or rotor_speed <= 0:
        return None
    t_rev = 2 * np.pi / rotor_speed
    if frame == "rotating":
        return t_rev
    if frame != "fixed":
        raise ValueError(f"frame must be 'rotating', 'fixed' or 'none', got {frame!r}")
    n = int(n_blades)
    return t_rev / n * (2 if n % 2 == 0 else 1)


def multiblade_suffixes(n_blades: int) -> tuple[str, ...]:
    """Name suffixes of the multiblade coordinates: ``("0", "1c", "1s", ..., "d")``."""
    return tuple("0" if kind == "0" else "d" if kind == "d" else f"{k}{kind}"
                 for kind, k in multiblade_harmonics(n_blades))


def _matrices(n_blades: int, psi, cos, sin, assemble):
    """T1, T2, T3 and the inverse of T1, entry by entry, for numpy or CasADi ``psi``."""
    coords = multiblade_harmonics(n_blades)
    n = n_blades
    t1, t2, t3, inv = ([[None] * n for _ in range(n)] for _ in range(4))
    for b in range(n):
        psi_b = psi + 2 * np.pi * b / n
        sign = (-1.0) ** b
        for j, (kind, k) in enumerate(coords):
            if kind == "0":
                t1[b][j], t2[b][j], t3[b][j] = 1.0 + 0 * psi, 0 * psi, 0 * psi
                inv[j][b] = 1.0 / n + 0 * psi
            elif kind == "d":
                # (-1)^b = cos(N/2 (psi_b - psi)): a fixed pattern, no time derivative
                t1[b][j], t2[b][j], t3[b][j] = sign + 0 * psi, 0 * psi, 0 * psi
                inv[j][b] = sign / n + 0 * psi
            else:
                c, s = cos(k * psi_b), sin(k * psi_b)
                if kind == "c":
                    t1[b][j], t2[b][j], t3[b][j] = c, -k * s, -(k**2) * c
                    inv[j][b] = 2.0 / n * c
                else:
                    t1[b][j], t2[b][j], t3[b][j] = s, k * c, -(k**2) * s
                    inv[j][b] = 2.0 / n * s
    return tuple(assemble(m) for m in (t1, t2, t3, inv))


def _assemble_numpy(rows):
    # entries are scalars or arrays of psi (shape S): result (S..., N, N)
    return np.moveaxis(np.array([[np.asarray(e, dtype=float) for e in row] for row in rows]),
                       (0, 1), (-2, -1))


def _assemble_casadi(rows):
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def mbc_matrices(n_blades: int, psi):
    """Multiblade transformation matrices at azimuth ``psi``.

    Parameters
    ----------
    n_blades : int
    psi : float or array_like [rad]
        Azimuth of blade 0 (Omega t).

    Returns
    -------
    T1, T2, T3 : ndarray, shape (..., N, N)
        q = T1 z, dT1/dpsi = T2, d2T1/dpsi2 = T3 (rows: blades, columns:
        multiblade coordinates in the order of :func:`multiblade_suffixes`);
        a leading axis per entry of ``psi`` when it is an array.
    """
    t1, t2, t3, _ = _matrices(n_blades, np.asarray(psi, dtype=float), np.cos, np.sin,
                              _assemble_numpy)
    return t1, t2, t3


def _check_blades(model: SymbolicModel) -> None:
    if not model.blades:
        raise ValueError(f"model {model.name!r} has no blade coordinates (model.blades is "
                         "empty): a multiblade transformation needs them")
    if model.rotor_speed <= 0:
        raise ValueError(f"model {model.name!r} has rotor_speed {model.rotor_speed}; the "
                         "multiblade transformation needs rotor_speed > 0 rad/s")
    for coord in model.blades:
        groups = [coord.position] + ([coord.velocity] if coord.velocity is not None else [])
        for group in groups:
            if len(group) != model.n_blades:
                raise ValueError(f"blade coordinate {coord.name!r} lists {len(group)} states, "
                                 f"the model has n_blades = {model.n_blades}")
            if any(not 0 <= i < model.n_states for i in group):
                raise ValueError(f"blade coordinate {coord.name!r} has a state index outside "
                                 f"0..{model.n_states - 1}")


def _groups(model: SymbolicModel):
    """(position indices, velocity indices or None) per blade coordinate."""
    return [(list(c.position), None if c.velocity is None else list(c.velocity))
            for c in model.blades]


def _to_rotating_expr(model, z, omega, mats):
    """Rotating-frame state as an expression of the fixed-frame state ``z``."""
    t1, t2, _, _ = mats
    x = [z[i] for i in range(model.n_states)]
    for pos, vel in _groups(model):
        zp = ca.vertcat(*[z[i] for i in pos])
        qp = ca.mtimes(t1, zp)
        for b, i in enumerate(pos):
            x[i] = qp[b]
        if vel is not None:
            zv = ca.vertcat(*[z[i] for i in vel])
            qv = ca.mtimes(t1, zv) + omega * ca.mtimes(t2, zp)
            for b, i in enumerate(vel):
                x[i] = qv[b]
    return ca.vertcat(*x)


def _to_fixed_expr(model, x, omega, mats):
    """Fixed-frame state as an expression of the rotating-frame state ``x``."""
    _, t2, _, inv = mats
    z = [x[i] for i in range(model.n_states)]
    for pos, vel in _groups(model):
        zp = ca.mtimes(inv, ca.vertcat(*[x[i] for i in pos]))
        for j, i in enumerate(pos):
            z[i] = zp[j]
        if vel is not None:
            zv = ca.mtimes(inv, ca.vertcat(*[x[i] for i in vel]) - omega * ca.mtimes(t2, zp))
            for j, i in enumerate(vel):
                z[i] = zv[j]
    return ca.vertcat(*z)


def _fixed_rates(model, z, f_rot, omega, mats):
    """zdot = Tbar^-1 (f_rot - dTbar/dt z) for the blade states, f_rot elsewhere."""
    _, t2, t3, inv = mats
    zdot = [f_rot[i] for i in range(model.n_states)]
    for pos, vel in _groups(model):
        zp = ca.vertcat(*[z[i] for i in pos])
        zp_dot = ca.mtimes(inv, ca.vertcat(*[f_rot[i] for i in pos]) - omega * ca.mtimes(t2, zp))
        for j, i in enumerate(pos):
            zdot[i] = zp_dot[j]
        if vel is not None:
            zv = ca.vertcat(*[z[i] for i in vel])
            # d/dt (T1 zv + Omega T2 zp) = T1 zv' + Omega T2 zv + Omega^2 T3 zp + Omega T2 zp'
            rhs = (ca.vertcat(*[f_rot[i] for i in vel]) - omega * ca.mtimes(t2, zv)
                   - omega**2 * ca.mtimes(t3, zp) - omega * ca.mtimes(t2, zp_dot))
            zv_dot = ca.mtimes(inv, rhs)
            for j, i in enumerate(vel):
                zdot[i] = zv_dot[j]
    return ca.vertcat(*zdot)


def _rotating_rates(model, z, f_fix, omega, mats):
    """qdot = Tbar zdot + dTbar/dt z for the blade states, f_fix elsewhere."""
    t1, t2, t3, _ = mats
    xdot = [f_fix[i] for i in range(model.n_states)]
    for pos, vel in _groups(model):
        zp = ca.vertcat(*[z[i] for i in pos])
        zp_dot = ca.vertcat(*[f_fix[i] for i in pos])
        qp_dot = ca.mtimes(t1, zp_dot) + omega * ca.mtimes(t2, zp)
        for b, i in enumerate(pos):
            xdot[i] = qp_dot[b]
        if vel is not None:
            zv = ca.vertcat(*[z[i] for i in vel])
            zv_dot = ca.vertcat(*[f_fix[i] for i in vel])
            qv_dot = (ca.mtimes(t1, zv_dot) + omega * ca.mtimes(t2, zv)
                      + omega**2 * ca.mtimes(t3, zp) + omega * ca.mtimes(t2, zp_dot))
            for b, i in enumerate(vel):
                xdot[i] = qv_dot[b]
    return ca.vertcat(*xdot)


def fixed_frame_state_names(model: SymbolicModel) -> tuple[str, ...]:
    """State names of ``model`` (rotating frame) in multiblade coordinates, same order.

    Each per-blade state ``<coordinate>_b<k>`` becomes ``<coordinate>_<suffix>`` with the
    suffixes of :func:`multiblade_suffixes` (``_dot`` appended for rates).
    """
    names = list(model.state_names)
    suffixes = multiblade_suffixes(model.n_blades)
    for coord in model.blades:
        for j, i in enumerate(coord.position):
            names[i] = f"{coord.name}_{suffixes[j]}"
        for j, i in enumerate(coord.velocity or ()):
            names[i] = f"{coord.name}_{suffixes[j]}_dot"
    return tuple(names)


def _frame_roles(model: SymbolicModel, frame: str) -> tuple:
    """The model's state roles with its blade coordinates' roles rewritten for ``frame``.

    Blade b's role becomes that of multiblade coordinate j (the j-th of
    :func:`multiblade_harmonics`) and back, as the states themselves.
    """
    roles = list(model.state_roles)
    if not roles:
        return ()
    coords = multiblade_harmonics(model.n_blades)
    for coord in model.blades:
        for group in (coord.position, coord.velocity or ()):
            for j, i in enumerate(group):
                kind, k = coords[j]
                roles[i] = (roles[i].as_multiblade(kind, k) if frame == "fixed"
                            else roles[i].on_blade(j))
    return tuple(roles)


def _rotating_names(model: SymbolicModel) -> list[str]:
    saved = model.info.get("rotating_state_names")
    if saved is not None and len(saved) == model.n_states:
        return list(saved)
    names = list(model.state_names)
    for coord in model.blades:
        for b, i in enumerate(coord.position):
            names[i] = f"{coord.name}_b{b}"
        for b, i in enumerate(coord.velocity or ()):
            names[i] = f"{coord.name}_b{b}_dot"
    return names


def transform_frame(model: SymbolicModel, frame: str) -> SymbolicModel:
    """The same model written in another frame, exactly (nonlinear, with dT/dt terms).

    Parameters
    ----------
    model : SymbolicModel
        A model with ``frame`` ``"rotating"`` or ``"fixed"``, ``rotor_speed > 0``
        and ``blades`` naming its per-blade states.
    frame : str
        ``"fixed"`` (multiblade coordinates) or ``"rotating"`` (individual blades).

    Returns
    -------
    SymbolicModel
        In the new frame; the per-blade states are replaced in place by their N
        multiblade coordinates (``flap1_0, flap1_1c, flap1_1s, flap1_d`` and rates
        ``flap1_0_dot, ...`` for four blades) or back, and so are their roles
        (``model.state_roles``: blade b <-> multiblade coordinate). Outputs are unchanged
        functions of the rotating-frame state. ``blades`` keeps the same indices.
        Its ``period`` is that of the new frame (:func:`frame_period`).
    """
    targets = ("fixed", "rotating")
    if frame not in targets:
        raise ValueError(f"frame must be one of {targets}, got {frame!r}")
    if model.frame not in targets:
        raise ValueError(f"model {model.name!r} has frame {model.frame!r}; only 'rotating' and "
                         "'fixed' models can be transformed")
    if frame == model.frame:
        return model
    _check_blades(model)
    omega, n = float(model.rotor_speed), model.n_blades
    # An SX model is inlined (its derivatives then stay compact: the MX call-node route
    # made a 13-state toy's Jacobian 0.3 MB of C); MX models stay MX, as call nodes.
    # A model with runtime parameters is transformed with p an input (f_p, g_p).
    parametric = model.f_p is not None
    f_src, g_src = (model.f_p, model.g_p) if parametric else (model.f, model.g)
    sym = ca.SX if f_src.is_a("SXFunction") and g_src.is_a("SXFunction") else ca.MX
    s = sym.sym("x", model.n_states)
    u = sym.sym("u", model.n_inputs)
    t = sym.sym("t")
    p = [sym.sym("p", len(model.parameters))] if parametric else []
    mats = _matrices(n, omega * t, ca.cos, ca.sin, _assemble_casadi)
    info = dict(model.info)
    if frame == "fixed":
        x_phys = _to_rotating_expr(model, s, omega, mats)
        rates = _fixed_rates(model, s, f_src(x_phys, u, *p, t), omega, mats)
        names = fixed_frame_state_names(model)
        info["rotating_state_names"] = list(model.state_names)
    else:
        x_phys = _to_fixed_expr(model, s, omega, mats)
        rates = _rotating_rates(model, x_phys, f_src(x_phys, u, *p, t), omega, mats)
        names = _rotating_names(model)
        info.pop("rotating_state_names", None)
    # outputs are the same functions of the physical state, whatever the frame
    y = g_src(x_phys, u, *p, t)
    args, labels = [s, u, *p, t], ["x", "u", *(["p"] if parametric else []), "t"]
    f_new = ca.Function(f"{model.name}_f_{frame}", args, [rates], labels, ["xdot"])
    g_new = ca.Function(f"{model.name}_g_{frame}", args, [y], labels, ["y"])
    fields = {"f_p": f_new, "g_p": g_new} if parametric else {"f": f_new, "g": g_new}
    # the multiblade maps wrap f and g; their linear solves are the same ones
    return model.replace(**fields, state_names=tuple(names), frame=frame, info=info,
                         state_roles=_frame_roles(model, frame),
                         spd_linear_solves=model.spd_linear_solves)


def convert_states(states, t, *, blades, n_blades: int, rotor_speed: float,
                   to_fixed: bool) -> np.ndarray:
    """Multiblade <-> individual-blade states (numpy), without a model.

    The kernel of :func:`rotating_to_fixed_states` and :func:`fixed_to_rotating_states`
    for callers that hold only the blade layout (e.g. a saved trim result).

    Parameters
    ----------
    states : array_like, shape (n_states,) or (n_times, n_states)
    t : float or array_like, shape (n_times,) [s]
    blades : sequence of BladeCoordinates
        The per-blade state indices (the same in both frames).
    n_blades : int
    rotor_speed : float [rad/s]
    to_fixed : bool
        True: rotating -> fixed (multiblade coordinates); False: back.

    Returns
    -------
    ndarray, same shape as ``states``

    Examples
    --------
    Two blades flapping as q_b = 0.1 + 0.02 (-1)^b: collective 0.1, reactionless 0.02.

    >>> from symrotor.core.model import BladeCoordinates
    >>> flap = BladeCoordinates(position=(0, 1), velocity=None, name="flap")
    >>> convert_states([0.12, 0.08], 0.0, blades=[flap], n_blades=2, rotor_speed=40.0,
    ...                to_fixed=True).round(12)
    array([0.1 , 0.02])
    """
    states = np.asarray(states, dtype=float)
    t = np.asarray(t, dtype=float)
    if states.ndim == 2 and t.shape != (states.shape[0],):
        raise ValueError(f"t must have one entry per row of states ({states.shape[0]}), "
                         f"got shape {t.shape}")
    omega = float(rotor_speed)
    t1, t2, _, inv = _matrices(int(n_blades), omega * t, np.cos, np.sin, _assemble_numpy)
    out = states.copy()
    mv = lambda m, v: np.einsum("...ij,...j->...i", m, v)
    for coord in blades:
        pos = list(coord.position)
        vel = None if coord.velocity is None else list(coord.velocity)
        if to_fixed:
            zp = mv(inv, states[..., pos])
            out[..., pos] = zp
            if vel is not None:
                out[..., vel] = mv(inv, states[..., vel] - omega * mv(t2, zp))
        else:
            zp = states[..., pos]
            out[..., pos] = mv(t1, zp)
            if vel is not None:
                out[..., vel] = mv(t1, states[..., vel]) + omega * mv(t2, zp)
    return out


def _convert(model, states, t, to_fixed: bool):
    _check_blades(model)
    states = np.asarray(states, dtype=float)
    if states.shape[-1] != model.n_states:
        raise ValueError(f"states have {states.shape[-1]} entries per row, the model has "
                         f"{model.n_states} states")
    return convert_states(states, t, blades=model.blades, n_blades=model.n_blades,
                          rotor_speed=model.rotor_speed, to_fixed=to_fixed)


def rotating_to_fixed_states(model_rot: SymbolicModel, x_rot, t):
    """Multiblade states from rotating-frame states (numpy).

    Parameters
    ----------
    model_rot : SymbolicModel
        The model (either frame: the blade indices are the same in both).
    x_rot : array_like, shape (n_states,) or (n_times, n_states)
    t : float or array_like, shape (n_times,) [s]

    Returns
    -------
    ndarray, same shape as ``x_rot``
    """
    return _convert(model_rot, x_rot, t, to_fixed=True)


def fixed_to_rotating_states(model: SymbolicModel, x_fixed, t):
    """Rotating-frame states from multiblade states (numpy); inverse of
    :func:`rotating_to_fixed_states`, same arguments."""
    return _convert(model, x_fixed, t, to_fixed=False)
