"""Gradient-based tuning of the HHC weights Q and R under Floquet-exponent constraints.

The closed loop of eq. (60) of the paper (docs/equations.md; its blocks from
:mod:`design.compensator`, here as CasADi expressions of the weights) depends on the
weights only through K = (T' Q T + R)^-1 T' Q. With Q = diag(exp(z_q)) and
R = diag(exp(z_r)) (positive by construction) the Floquet exponents of A_e and their
exact gradients in z come from :class:`symrotor.floquet_ad.ParametricMonodromy`
(adjoint propagation of the eigenvectors through the RK4 monodromy, K(z) evaluated
once per z as its time-independent inner map). IPOPT then solves the epigraph form::

    maximise   s
    subject to Re(eta_i) + s <= 0           for every controller exponent i (a row each)
               Re(eta_j) <= max Re(eta_open_loop) + tol   for the largest others j
               s >= sigma_min, Re(eta_j) <= -sigma_min     (if sigma_min)

so that s is the margin -max Re(eta_controller) at a solution, and exponents that
meet at the maximum are separate smooth rows (a smoothed maximum stalls there).

over one or several plants (flight conditions) with one set of weights and the
T-matrix of a nominal condition, optionally with perturbed T-matrices for robustness.
Controller exponents are those whose eigenvector has more than half of its weight in
the compensator states (as in the study); within one IPOPT solve (a round) their
number is frozen, and rounds repeat until the classification stops changing. The
weights enter K only through their
ratios, so the problem has a flat direction: the first output weight is held at its
starting value to remove it.

Note: for square T the steady state of the incremental T-matrix law is y_N = 0 for any
weights, so a steady vibration index does not depend on Q and R; the optimisation
therefore targets the dynamics (the stability margin). A bound on the steady IBC
amplitude (``ibc_bound``) is checked, since it is independent of Q and R.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from design.closed_loop import common_period, participation_factors
from design.compensator import (
    demodulation_matrix,
    feedback_blocks,
    gain_formula,
    integrator_output_gain,
)
from symrotor.core import interrupt
from symrotor.core.errors import TuningError
from symrotor.core.results import ResultIO
from symrotor.periodic.floquet_ad import FloquetSensitivity, ParametricMonodromy, ks_max


@dataclass(frozen=True)
class TuningResult(ResultIO):
    """Weights found by :func:`tune` and the margins before and after.

    Attributes
    ----------
    Q, R : ndarray
        Diagonals of the output and input weights.
    alpha : float
        Loop gain (tuned only with ``tune_gain=True``).
    margin_before, margin_after : float [1/s]
        Minus the largest real part of the controller exponents (worst case over the
        plants) for the starting and the tuned weights.
    exponents_before, exponents_after : tuple of ndarray [1/s]
        Closed-loop exponents per plant (RK4 monodromy of the tuning problem).
    controller_before, controller_after : tuple of ndarray of bool
        Which exponents belong to the compensator.
    open_loop_max_real : float [1/s]
    converged : bool
        The last round's IPOPT status is Solve_Succeeded or Solved_To_Acceptable_Level
        (``status``), the controller classification did not change in that round,
        every constraint holds, and the returned weights are IPOPT's solution.
    feasible : bool
        Every constraint holds at the returned weights (true also when IPOPT stopped
        at its iteration limit: the margin of a stability-margin optimisation often
        sits at a kink where eigenvalues meet, and IPOPT stalls there). When IPOPT
        stops without success at an infeasible or worse iterate, the best feasible
        point it evaluated is returned (the message says so).
    status : str
        IPOPT's return status of the last round (every round's in ``message``).
    iterations : int
        IPOPT iterations over all rounds.
    wall_time : float [s]
    message : str
    weighting : str
        Which weights were the variables (:data:`WEIGHTINGS`, ``tune(weighting=...)``).
    """

    Q: np.ndarray
    R: np.ndarray
    margin_before: float
    margin_after: float
    exponents_before: tuple
    exponents_after: tuple
    controller_before: tuple
    controller_after: tuple
    open_loop_max_real: float
    converged: bool
    status: str
    iterations: int
    wall_time: float
    message: str = ""
    labels: tuple = ()
    alpha: float = 1.0
    feasible: bool = False
    weighting: str = "component"

    def plot(self):
        """Closed-loop exponents before and after tuning (controller ones filled)."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 5))
        for k, (eb, ea, cb, ca_) in enumerate(zip(self.exponents_before, self.exponents_after,
                                                   self.controller_before,
                                                   self.controller_after, strict=True)):
            tag = f" ({self.labels[k]})" if self.labels else ""
            ax.scatter(eb.real[~cb], eb.imag[~cb], marker="x", c="0.6", label=f"before{tag}")
            ax.scatter(eb.real[cb], eb.imag[cb], marker="o", facecolors="none",
                       edgecolors="C0", label=f"before, controller{tag}")
            ax.scatter(ea.real[ca_], ea.imag[ca_], marker="o", c="C3",
                       label=f"after, controller{tag}")
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel("Re(eta) [1/s]")
        ax.set_ylabel("Im(eta) [rad/s]")
        ax.set_title(f"Closed-loop Floquet exponents: margin {self.margin_before:.3g} -> "
                     f"{self.margin_after:.3g} 1/s")
        ax.legend(fontsize=7)
        return fig


def hhc_gain_expression(t_matrix, q_diag, r_diag):
    """K = (T' Q T + R)^-1 T' Q for diagonal Q, R as a CasADi expression (the symbolic
    counterpart of :func:`design.hhc.hhc_gain`, differentiable in the weights)."""
    return gain_formula(ca.SX(t_matrix), ca.diag(q_diag), ca.diag(r_diag), ca.solve)


@dataclass(frozen=True)
class ClosedLoopCase:
    """The tuner's closed loop of one plant: A_e(t) as a function of the weights.

    Attributes
    ----------
    monodromy : ParametricMonodromy
        RK4 monodromy and sensitivities in z = [ln q; ln r; (ln alpha)].
    n_plant, n_ctrl : int
        Plant and compensator states (the compensator's come last).
    label : str
    a_fixed, data : callable
        The plant's A(t) padded to the loop's size, and the plant's B, C, D at t
        (the data of the parametric part).
    """

    monodromy: ParametricMonodromy
    n_plant: int
    n_ctrl: int
    label: str = ""
    a_fixed: object = None
    data: object = None

    def closed_loop_matrix(self, t: float, z) -> np.ndarray:
        """A_e(t) [1/s] at the weights z: the plant's part plus the compensator's blocks."""
        q = self.monodromy.inner_values(z)  # the weights enter through K(z) and the gain
        param = self.monodromy.a_param(t, q, self.data(t))
        return np.asarray(self.a_fixed(t)) + np.asarray(param)


def closed_loop_case(plant, t_matrix, rotor_speed, harmonic, label, n_steps, n_params,
                     alpha) -> ClosedLoopCase:
    """Closed loop of one plant as a ParametricMonodromy in z = [ln q; ln r; (ln alpha)].

    ``n_params`` is ``2n + 2m`` (weights only) or ``2n + 2m + 1`` (with ln alpha, which
    then replaces ``alpha``); ``n_steps`` None sizes the RK4 step from the loop.
    """
    nx, m2, n = plant.n_states, plant.n_inputs, plant.n_outputs
    if t_matrix.shape != (2 * n, m2):
        raise ValueError(f"t_matrix must be (2 x outputs, inputs) = ({2 * n}, {m2}) for this "
                         f"plant, got {t_matrix.shape}")
    t_rev = 2 * np.pi / rotor_speed
    period = common_period(plant.period, t_rev / harmonic)

    def a_fixed(t):
        out = np.zeros((nx + m2, nx + m2))
        out[:nx, :nx] = plant.A(t)
        return out

    def data(t):
        return np.concatenate([plant.B(t).ravel(order="F"), plant.C(t).ravel(order="F"),
                               plant.D(t).ravel(order="F"), [1.0]])

    # The weights enter only through K and the gain, which do not depend on t: K(z)
    # (a 2n x 2n solve) is the monodromy's time-independent inner map, evaluated once
    # per z instead of at every RK4 node; A_param is linear in q = [vec K; (gain)]
    # (the gain only when tuned: a fixed one keeps the plant rows parameter-free).
    z = ca.SX.sym("z", n_params)
    tuned_gain = n_params > 2 * n + m2
    K_z = hhc_gain_expression(t_matrix, ca.exp(z[: 2 * n]), ca.exp(z[2 * n: 2 * n + m2]))
    inner = ca.Function("hhc_gain", [z], [ca.vertcat(ca.vec(K_z), *(
        [ca.exp(z[2 * n + m2])] if tuned_gain else []))])
    tt = ca.SX.sym("t")
    q = ca.SX.sym("q", m2 * 2 * n + int(tuned_gain))
    d = ca.SX.sym("d", nx * m2 + n * nx + n * m2 + 1)
    B = ca.reshape(d[: nx * m2], nx, m2)
    C = ca.reshape(d[nx * m2: nx * m2 + n * nx], n, nx)
    D = ca.reshape(d[nx * m2 + n * nx: -1], n, m2)
    K = ca.reshape(q[: m2 * 2 * n], m2, 2 * n)
    B_c = demodulation_matrix(K, tt, per_rev=harmonic, rotor_speed=rotor_speed, cos=ca.cos,
                              sin=ca.sin)
    C_c = integrator_output_gain(q[-1] if tuned_gain else ca.SX(alpha), rotor_speed) \
        * ca.SX.eye(m2)
    top, lower, corner = feedback_blocks(B, C, D, B_c, C_c)
    a_param = ca.Function("hhc_param", [tt, q, d], [ca.vertcat(
        ca.horzcat(ca.SX.zeros(nx, nx), top), ca.horzcat(lower, corner))])
    mono = ParametricMonodromy(a_fixed, a_param, period, n_steps=n_steps, data=data,
                               p_reference=np.zeros(n_params), inner=inner)
    return ClosedLoopCase(mono, nx, m2, label, a_fixed, data)


_Case, _build_case = ClosedLoopCase, closed_loop_case  # the former private names


#: KS weights below exp(-KS_CUTOFF) of the largest are dropped: the exponents behind
#: them get no gradient (the adjoint computes only the ones that matter).
KS_CUTOFF = 40.0
#: Rows of the tuner for the non-controller exponents of each case: the largest few
#: (only the largest can be active; the next ones keep IPOPT's linearisation valid
#: where two of them meet).
OTHER_ROWS = 3
#: Value [1/s] of a row with no exponent behind it (far below any bound; no gradient).
INACTIVE_ROW = -1e3


class ClosedLoopEvaluator:
    """Exponents, controller masks, epigraph rows and KS aggregates of the cases, cached
    at the last z.

    Gradients come from the adjoint (eigenvector) propagation of
    :meth:`ParametricMonodromy.adjoint_sensitivity`, for the exponents that the
    constraints and aggregates use: every controller exponent, and the others within
    KS_CUTOFF / rho_constraint of the largest (rows of the rest are NaN).
    """

    def __init__(self, cases: Sequence[ClosedLoopCase], threshold: float, rho: float):
        self.cases, self.threshold, self.rho = cases, threshold, rho
        # Constraints use a 10x sharper KS: KS >= max, so KS <= bound is conservative,
        # and its overestimate (ln(n) / rho_c, ln 2 / rho_c for a complex pair at the
        # max) stays below the tolerances of the bounds.
        self.rho_constraint = 10.0 * rho
        self._z = None
        self.n_evaluations = 0
        self._frozen = None

    @property
    def frozen(self):
        """Per case, the number of controller exponents held for a round of :func:`tune`
        (the rows' exponents are then the ones with the largest compensator shares), or
        None: the participation threshold decides, as in the study."""
        return self._frozen

    @frozen.setter
    def frozen(self, counts):
        self._frozen = None if counts is None else tuple(int(c) for c in counts)
        self._z = None  # the selection of the gradients changes with it

    def controller_counts(self, z) -> tuple[int, ...]:
        """Per case, the number of controller exponents at z (the study's definition)."""
        return tuple(int(np.sum(self.controller_mask(sens, case)))
                     for sens, case in zip(self.at(z), self.cases, strict=True))

    def at(self, z):
        z = np.asarray(z, dtype=float).reshape(-1)
        if self._z is None or not np.array_equal(z, self._z):
            self._sens = [c.monodromy.adjoint_sensitivity(z, self._selector(k))
                          for k, c in enumerate(self.cases)]
            self._z = z.copy()
            self.n_evaluations += 1
        return self._sens

    def _selector(self, k: int):
        """The exponents whose gradients the rows and aggregates of case k need (see the
        class)."""
        near = KS_CUTOFF / self.rho_constraint

        def select(exponents, vectors):
            ctrl = self._row_mask(vectors, k)
            re = exponents.real
            wanted = ctrl | (re >= re.max() - near)
            others = np.flatnonzero(~ctrl)
            if others.size:
                wanted |= ~ctrl & (re >= re[others].max() - near)
                # the other rows: the OTHER_ROWS largest, a pair counted once
                top = others[np.argsort(-re[others], kind="stable")]
                wanted[top[:2 * OTHER_ROWS]] = True
            return wanted

        return select

    def _mask(self, vectors, case) -> np.ndarray:
        share = participation_factors(vectors, range(case.n_plant, case.n_plant + case.n_ctrl))
        mask = share > self.threshold
        if not mask.any():
            mask[np.argsort(-share)[: case.n_ctrl]] = True
        return mask

    def _row_mask(self, vectors, k: int) -> np.ndarray:
        """The controller exponents of the rows: as the study (see controller_mask), or
        with a frozen count the ones with the largest compensator shares, which keeps
        the rows continuous where a share crosses the threshold."""
        case = self.cases[k]
        if self._frozen is None:
            return self._mask(vectors, case)
        share = participation_factors(vectors, range(case.n_plant, case.n_plant + case.n_ctrl))
        mask = np.zeros(share.size, bool)
        mask[np.argsort(-share, kind="stable")[: self._frozen[k]]] = True
        return mask

    def controller_mask(self, sens: FloquetSensitivity, case: ClosedLoopCase) -> np.ndarray:
        """Controller exponents: participation share of the compensator states above the
        threshold (the study's definition); never empty: if no mode passes, the n_ctrl
        modes with the largest share."""
        return self._mask(sens.vectors, case)

    def rows(self, z, counts) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Epigraph rows: the largest controller and other real parts with gradients.

        One row per exponent (a complex pair counted once, by its Im >= 0 member), per
        case the ``counts[k] = (n_controller, n_other)`` largest in decreasing order;
        a case with fewer fills the rest with INACTIVE_ROW. Sorted rows are continuous in z and,
        as a set, have the linearisation of the individual exponents (their bounds are
        equal), so IPOPT sees one smooth constraint per exponent instead of a max.

        Returns
        -------
        (controller values, their gradients (rows, nz), other values, gradients)
        """
        out = ([], [], [], [])
        for k, (sens, (n_c, n_o)) in enumerate(zip(self.at(z), counts, strict=True)):
            mask = self._row_mask(sens.vectors, k)
            upper = sens.exponents.imag >= 0.0
            for pick, n, (vals, grads) in ((mask, n_c, out[:2]), (~mask, n_o, out[2:])):
                idx = np.flatnonzero(pick & upper)
                idx = idx[np.argsort(-sens.exponents.real[idx], kind="stable")][:n]
                # Fewer at z than rows: the missing rows are inactive constants (a
                # repeated exponent would make two rows identical, and IPOPT's
                # multipliers unbounded).
                pad = n - idx.size
                vals.append(np.concatenate([sens.exponents.real[idx],
                                            np.full(pad, INACTIVE_ROW)]))
                grads.append(np.vstack([sens.real_gradients[idx], np.zeros((pad, len(z)))]))
        return tuple(np.concatenate(a) if a else np.zeros((0,) if k % 2 == 0 else (0, len(z)))
                     for k, a in enumerate(out))

    def row_counts(self, z) -> list[tuple[int, int]]:
        """Per case (controller exponents, at most OTHER_ROWS others) at z, a pair once."""
        counts = []
        for k, sens in enumerate(self.at(z)):
            mask = self._row_mask(sens.vectors, k)
            upper = sens.exponents.imag >= 0.0
            counts.append((max(1, int(np.sum(mask & upper))),
                           min(OTHER_ROWS, int(np.sum(~mask & upper)))))
        return counts

    def aggregates(self, z):
        """KS of controller real parts and of the other real parts, with gradients."""
        vals_c, grads_c, vals_o, grads_o = [], [], [], []
        for sens, case in zip(self.at(z), self.cases, strict=True):
            mask = self.controller_mask(sens, case)
            vals_c.append(sens.exponents.real[mask])
            grads_c.append(sens.real_gradients[mask])
            vals_o.append(sens.exponents.real[~mask])
            grads_o.append(sens.real_gradients[~mask])
        # Exponents without a gradient (NaN rows) are more than KS_CUTOFF / rho_constraint
        # below the largest of their kind: their KS weights are < exp(-KS_CUTOFF).
        grads_c = [np.nan_to_num(g) for g in grads_c]
        grads_o = [np.nan_to_num(g) for g in grads_o]
        ks_c = ks_max(np.concatenate(vals_c), np.vstack(grads_c), self.rho)
        others = np.concatenate(vals_o)
        ks_o = ks_max(others, np.vstack(grads_o), self.rho_constraint) if others.size else (
            -np.inf, np.zeros(len(z)))
        all_vals = np.concatenate(vals_c + vals_o)
        ks_a = ks_max(all_vals, np.vstack(grads_c + grads_o), self.rho_constraint)
        return ks_c, ks_o, ks_a


_Evaluator = ClosedLoopEvaluator  # the former private name


class _Callback(ca.Callback):
    """value(z) and its Jacobian as CasADi callbacks (for IPOPT)."""

    def __init__(self, name, n_in, n_out, value, jacobian=None):
        ca.Callback.__init__(self)
        self._n_in, self._n_out = n_in, n_out
        self._value, self._jacobian = value, jacobian
        self._jac_cb = None
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1 if self._jacobian is not None else 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._n_in, 1) if i == 0 else ca.Sparsity.dense(
            self._n_out if self._jacobian is None else 0, 1)

    def get_sparsity_out(self, i):
        if self._jacobian is None:  # this is a Jacobian callback
            return ca.Sparsity.dense(self._n_out, self._n_in)
        return ca.Sparsity.dense(self._n_out, 1)

    def eval(self, arg):
        return [ca.DM(self._value(np.asarray(arg[0]).reshape(-1)))]

    def has_jacobian(self):
        return self._jacobian is not None

    def get_jacobian(self, name, inames, onames, opts):
        # Keep a Python reference: CasADi does not own Callback objects (casadi #3217).
        self._jac_cb = _Callback(name, self._n_in, self._n_out, self._jacobian)
        return self._jac_cb


def tune(plants, t_matrix, *, rotor_speed: float, harmonic: int = 4, alpha: float = 1.0,
         q0=None, r0=None, sigma_min: float | None = None, other_tolerance: float = 1e-3,
         log_bounds: tuple[float, float] = (-9.2, 9.2), rho: float = 200.0,
         participation_threshold: float = 0.5, t_matrix_errors: Sequence[np.ndarray] = (),
         ibc_bound: float | None = None, baseline_harmonics=None, max_iter: int = 100,
         max_rounds: int = 10,
         n_steps: int | None = None, labels: Sequence[str] = (), verbose: bool = False,
         tune_gain: bool = False, weighting: str = "component",
         raise_on_failure: bool = False) -> TuningResult:
    """Optimise diagonal Q and R for the closed-loop stability margin.

    Parameters
    ----------
    plants : PeriodicSystem or sequence of PeriodicSystem
        Helicopter LTP models (one per flight condition) whose inputs are the IBC
        harmonic coefficients in the order of the T-matrix columns [rad] and whose
        outputs are the n measured signals (the T-matrix rows are [y_c (n); y_s (n)]).
    t_matrix : ndarray, shape (2n, 2m)
        Nominal T-matrix used in K for every plant.
    rotor_speed : float [rad/s]
    harmonic : int
        Harmonic (per rev) that the compensator demodulates (N = 4).
    alpha : float
        Loop gain on C_c = -(2 / T_rev) alpha I (the starting value if ``tune_gain``).
    tune_gain : bool
        Also optimise ln(alpha) (a scalar the user exposes besides Q and R), within a
        factor 20 of the starting ``alpha``.
    weighting : {"component", "phase_invariant", "r_per_input"}
        Which weights are the variables (:data:`WEIGHTINGS`). ``"component"``: every
        diagonal entry of Q and R (one per harmonic component). ``"phase_invariant"``:
        one weight per output signal and one per input, shared by its cosine and sine
        components (T-matrix rows k and k + n; columns 2 j and 2 j + 1, the inputs in
        (cosine, sine) pairs as ``design.tmatrix.IBC_INPUTS``), so that the cost weighs
        each harmonic's magnitude whatever its phase and the gain does not depend on
        where the azimuth is counted from (docs/conventions.md, "Harmonic
        coefficients"); ``q0`` and ``r0`` start from the geometric mean of each pair.
        ``"r_per_input"``: Q stays at ``q0`` (the paper's Q = I by default) and each
        input pair has its weight (R = diag(r_3 I_2, r_4 I_2, r_5 I_2) for the IBC
        harmonics): the paper's R = r I with one r per input, phase-invariant too.
        ``symrotor tune`` defaults to ``"r_per_input"``: on the helicopter its optimum
        is a regular KKT point and IPOPT converges; ``"component"`` (the default here,
        for any inputs) reaches feasible, better margins there but not convergence
        within the iteration limit, its optimum being non-smooth where controller
        exponents meet (README, "Tuning Q and R").
    q0, r0 : array_like, optional
        Starting diagonals (default Q = I and R = mean(diag(T'QT)) I, a balanced start).
    sigma_min : float [1/s], optional
        Every closed-loop exponent must have real part <= -sigma_min.
    other_tolerance : float [1/s]
        Slack on "no non-controller exponent right of the open-loop value", read as the
        least-damped one: the KS aggregate of the non-controller real parts must stay
        below the largest open-loop real part (+ tol), so no plant mode becomes less
        stable than the open loop's least-stable mode. Per-mode bounds are not used:
        with D = 0 the trace of A_e (the sum of all real parts) does not depend on K, so
        the compensator cannot move left without some plant mode moving right, and
        per-mode bounds would pin the compensator to the origin. The constraints use a
        KS aggregate 10x sharper than the objective's, an upper bound of the max.
    log_bounds : (float, float)
        Bounds on ln of each weight.
    rho : float [s]
        Kreisselmeier-Steinhauser sharpness of the evaluator's aggregates
        (:meth:`ClosedLoopEvaluator.aggregates`; the tuner's rows do not use them).
    t_matrix_errors : sequence of ndarray
        Perturbed T-matrices (design models) checked on the first plant (robustness).
    ibc_bound : float [rad], optional
        Bound on the magnitude of each steady IBC harmonic; needs ``baseline_harmonics``
        (the open-loop output harmonics y_0, shape (2n,)).
    max_iter : int
        IPOPT iterations, in total over the rounds.
    max_rounds : int
        IPOPT solves at most. Each round freezes the controller classification of its
        starting point (the rows' exponents are that many with the largest
        compensator shares, so no share crossing the threshold makes a row jump inside
        a solve); the next round starts from the solution, until a round ends with
        IPOPT's success (Solve_Succeeded or Solved_To_Acceptable_Level) and the
        study's classification at its solution equals the frozen one.

    Returns
    -------
    TuningResult
    """
    from symrotor.periodic.system import PeriodicSystem

    plants = [plants] if isinstance(plants, PeriodicSystem) else list(plants)
    if not plants:
        raise ValueError("plants must hold at least one PeriodicSystem")
    t_matrix = np.asarray(t_matrix, dtype=float)
    if not (np.isfinite(rotor_speed) and rotor_speed > 0):
        raise ValueError(f"rotor_speed must be > 0 rad/s, got {rotor_speed}")
    if sigma_min is not None and not np.isfinite(sigma_min):
        raise ValueError(f"sigma_min must be finite (1/s), got {sigma_min}")
    if not log_bounds[0] < log_bounds[1]:
        raise ValueError(f"log_bounds must be increasing, got {log_bounds}")
    n2, m2 = t_matrix.shape
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    if weighting != "component" and (n2 % 2 or m2 % 2):
        raise ValueError(f"weighting={weighting!r} pairs cosine and sine components: "
                         f"t_matrix needs an even number of rows and columns, got "
                         f"{t_matrix.shape}")
    q0 = np.ones(n2) if q0 is None else np.asarray(q0, float)
    if r0 is None:  # balanced start: R comparable to T'QT
        r0 = np.full(m2, float(np.mean(np.diag(t_matrix.T @ (q0[:, None] * t_matrix)))))
    r0 = np.asarray(r0, float)
    if q0.shape != (n2,) or r0.shape != (m2,) or np.any(q0 <= 0) or np.any(r0 <= 0):
        raise ValueError(f"q0 and r0 must be positive vectors of length {n2} and {m2}")
    _check_ibc(t_matrix, ibc_bound, baseline_harmonics)

    labels = tuple(labels) or tuple(f"plant {k}" for k in range(len(plants)))
    if not (np.isfinite(alpha) and alpha > 0):
        raise ValueError(f"alpha must be > 0, got {alpha}")
    n_params = n2 + m2 + int(tune_gain)
    cases = [closed_loop_case(p, t_matrix, rotor_speed, harmonic, lab, n_steps, n_params, alpha)
             for p, lab in zip(plants, labels, strict=True)]
    for k, t_err in enumerate(t_matrix_errors):
        cases.append(closed_loop_case(plants[0], np.asarray(t_err, float), rotor_speed, harmonic,
                                 f"{labels[0]}, T error {k}", n_steps, n_params, alpha))
    open_loop = max(float(np.max(p.floquet().exponents.real)) for p in plants)
    ev = ClosedLoopEvaluator(cases, participation_threshold, rho)
    z_given = np.log(np.concatenate([q0, r0] + ([[alpha]] if tune_gain else [])))
    variables = _Variables.of(z_given, n2, m2, tune_gain, weighting)
    y0 = variables.y(z_given)  # pairs at their geometric mean
    nz = y0.size
    # IPOPT starts inside the bounds: weights outside exp(log_bounds) start on them, and
    # the margin before is the one there (the message says how many were moved). The
    # first output weight is fixed (below) and the loop gain has bounds of its own.
    movable = np.arange(int(variables.q_free), nz - int(tune_gain))
    inside = y0.copy()
    inside[movable] = np.clip(y0[movable], *log_bounds)
    n_moved = int(np.count_nonzero(inside != y0))
    y0 = inside
    z0 = variables.z(y0)

    best = {"margin": -np.inf, "z": None}  # best feasible point IPOPT evaluated

    def feasible_at(summary):
        # judged on the true maxima (the KS constraints are conservative)
        return summary["others_max"] <= open_loop + other_tolerance + 1e-9 and (
            sigma_min is None or summary["all_max"] <= -sigma_min + 1e-9)

    def track(z):
        summary = _summary(ev, z)  # exponents cached by the evaluator: no new monodromy
        if feasible_at(summary) and summary["margin"] > best["margin"]:
            best.update(margin=summary["margin"], z=np.array(z, dtype=float))

    # Epigraph form: maximise s subject to Re(eta_i) + s <= 0 for every controller
    # exponent i (one row each), so that IPOPT sees smooth constraints where
    # exponents meet instead of a (smoothed) maximum that stalls there; the other
    # exponents' largest real parts get one row each, below the open loop's (and
    # -sigma_min). sigma_min on the controller exponents is the bound s >= sigma_min.
    bound_o = open_loop + other_tolerance if sigma_min is None else min(
        open_loop + other_tolerance, -sigma_min)
    before = _summary(ev, z0)
    lbx = np.append(np.full(nz, float(log_bounds[0])),
                    -np.inf if sigma_min is None else sigma_min)
    ubx = np.append(np.full(nz, float(log_bounds[1])), np.inf)
    # K depends on Q and R only through their ratio (K(cQ, cR) = K(Q, R)): fix the first
    # output weight to remove that flat direction, which otherwise stalls the solver.
    if variables.q_free:
        lbx[0] = ubx[0] = y0[0]
    if tune_gain:  # the RK4 step is sized for the starting loop: keep alpha within 20x
        lbx[nz - 1], ubx[nz - 1] = np.log(alpha) - np.log(20.0), np.log(alpha) + np.log(20.0)

    def objective(x):
        track(variables.z(x[:nz]))
        return [-x[nz]]

    def objective_jac(x):
        g = np.zeros((1, nz + 1))
        g[0, nz] = -1.0
        return g

    def solve_round(z_start, budget):
        """One IPOPT solve with the controller classification of z_start frozen."""
        counts = ev.row_counts(z_start)
        n_c, n_o = sum(c for c, _ in counts), sum(o for _, o in counts)

        def constraints(x):
            vc, _, vo, _ = ev.rows(variables.z(x[:nz]), counts)
            return np.concatenate([vc + x[nz], vo - bound_o])

        def constraints_jac(x):
            _, gc, _, go = ev.rows(variables.z(x[:nz]), counts)
            return np.vstack([np.hstack([gc @ variables.E, np.ones((n_c, 1))]),
                              np.hstack([go @ variables.E, np.zeros((n_o, 1))])])

        f_cb = _Callback("tune_f", nz + 1, 1, objective, objective_jac)
        g_cb = _Callback("tune_g", nz + 1, n_c + n_o, constraints, constraints_jac)
        xs = ca.MX.sym("x", nz + 1)
        nlp = {"x": xs, "f": f_cb(xs), "g": g_cb(xs)}
        opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": budget,
                "ipopt.print_level": 5 if verbose else 0, "print_time": False,
                "ipopt.sb": "yes",  # no banner on stdout
                "ipopt.tol": 1e-6,
                "ipopt.acceptable_tol": 1e-3, "ipopt.acceptable_iter": 5,
                "ipopt.acceptable_obj_change_tol": 1e-5}
        solver = ca.nlpsol("tune", "ipopt", nlp, opts)
        vc = ev.rows(z_start, counts)[0]
        x0 = np.append(variables.y(z_start), -vc.max())  # s: the round's start margin
        # Ctrl-C inside IPOPT or a callback: CasADi makes it a failed solve; raise it
        sol = interrupt.call(solver, x0=x0, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0,
                             stats=solver.stats, what="the tuning's IPOPT solve")
        return variables.z(np.asarray(sol["x"]).reshape(-1)[:nz]), solver.stats(), constraints

    start = time.perf_counter()
    z_opt, iterations, rounds = z0, 0, []
    while True:
        # The controller set of the rows is frozen for a round (its count at the
        # round's start, the exponents with the largest compensator shares), so that no
        # share crossing the threshold makes a row jump inside a solve; the next round
        # starts from the solution with the classification found there.
        counts_start = ev.controller_counts(z_opt)
        ev.frozen = counts_start
        z_opt, stats, constraints = solve_round(z_opt, max(max_iter - iterations, 0))
        iterations += int(stats.get("iter_count", 0))
        # the classification needs only the eigenvectors, the same frozen or not: one
        # evaluation at the solution serves both masks
        at_solution = ev.at(z_opt)
        frozen_masks = [ev._row_mask(sens.vectors, k) for k, sens in enumerate(at_solution)]
        ev.frozen = None
        unchanged = all(np.array_equal(m, ev.controller_mask(sens, case)) for m, sens, case
                        in zip(frozen_masks, at_solution, cases, strict=True))
        success = bool(stats.get("success", False))
        rounds.append(f"{stats.get('return_status')} ({stats.get('iter_count')} iterations"
                      f"{'' if unchanged else ', controller set changed'})")
        if (success and unchanged) or iterations >= max_iter or len(rounds) >= max_rounds:
            break
    wall = time.perf_counter() - start
    after = _summary(ev, z_opt)
    note = ""
    # Stopped early (iteration limit, stall at a kink of the max): the last iterate may
    # be infeasible or worse than a point already evaluated; return the best feasible one.
    if not (success and unchanged and feasible_at(after)) and best["z"] is not None and (
            not feasible_at(after) or best["margin"] > after["margin"]):
        z_opt, after = best["z"], _summary(ev, best["z"])
        note = "; returned the best feasible point evaluated (not IPOPT's last iterate)"
    g_final = np.asarray(constraints(np.append(variables.y(z_opt), after["margin"])))
    feasible = feasible_at(after)
    converged = success and unchanged and feasible and not note
    message = (f"IPOPT: {stats.get('return_status')} after {iterations} iterations in "
               f"{len(rounds)} round(s) [{'; '.join(rounds)}]; margin "
               f"{before['margin']:.4g} -> {after['margin']:.4g} 1/s{note}")
    if n_moved:
        low, high = np.exp(log_bounds)
        message += (f"; {n_moved} starting weight(s) outside exp(log_bounds) = "
                    f"[{low:.3g}, {high:.3g}] started on the bounds (widen log_bounds to "
                    f"start there)")
    if not feasible:
        message += ("; constraints NOT met: "
                    f"max Re of non-controller exponents {after['others_max']:.4g} 1/s "
                    f"(bound {open_loop + other_tolerance:.4g})")
        if sigma_min is not None:
            message += (f", max Re of all exponents {after['all_max']:.4g} 1/s (required "
                        f"<= {-sigma_min:.4g}); best margin found {after['margin']:.4g} 1/s")
        message += f"; constraint values {np.array2string(g_final, precision=4)}"
    result = TuningResult(
        Q=np.exp(z_opt[:n2]), R=np.exp(z_opt[n2:n2 + m2]),
        alpha=float(np.exp(z_opt[-1])) if tune_gain else float(alpha),
        margin_before=before["margin"],
        margin_after=after["margin"], exponents_before=before["exponents"],
        exponents_after=after["exponents"], controller_before=before["mask"],
        controller_after=after["mask"], open_loop_max_real=open_loop, converged=converged,
        status=str(stats.get("return_status")), iterations=iterations,
        wall_time=wall, message=message, labels=tuple(c.label for c in cases),
        feasible=bool(feasible), weighting=weighting)
    if raise_on_failure and not converged:
        raise TuningError(message, result)
    return result


@dataclass(frozen=True)
class _Variables:
    """The log-weights z = [ln diag Q; ln diag R (; ln alpha)] as z = base + E y of the
    optimisation variables y (:func:`tune`'s ``weighting``)."""

    E: np.ndarray
    base: np.ndarray
    q_free: bool

    @classmethod
    def of(cls, z_start, n2: int, m2: int, tune_gain: bool, weighting: str) -> _Variables:
        """Columns of E: one per variable weight (a pair of components shares one);
        the loop gain, if tuned, is the last. ``"r_per_input"`` holds Q in ``base``."""
        nz = n2 + m2 + int(tune_gain)
        if weighting == "component":
            groups = [(k,) for k in range(n2 + m2)]
        else:  # rows: cosine block, then sine block; columns: (cosine, sine) pairs
            groups = [] if weighting == "r_per_input" else [
                (k, k + n2 // 2) for k in range(n2 // 2)]
            groups += [(n2 + 2 * j, n2 + 2 * j + 1) for j in range(m2 // 2)]
        if tune_gain:
            groups.append((nz - 1,))
        E = np.column_stack([np.isin(np.arange(nz), g).astype(float) for g in groups])
        held = ~E.any(axis=1)
        return cls(E, np.where(held, z_start, 0.0), weighting != "r_per_input")

    def z(self, y) -> np.ndarray:
        return self.base + self.E @ y

    def y(self, z) -> np.ndarray:
        """The variables closest to z (each group's mean of ln(weight))."""
        return (self.E.T @ (np.asarray(z) - self.base)) / self.E.sum(axis=0)


@dataclass(frozen=True)
class WeightEvaluation(ResultIO):
    """Closed-loop stability of given weights, as :func:`tune` judges it.

    Attributes
    ----------
    margin : float [1/s]
        -max Re of the controller exponents (worst over the plants).
    others_max : float [1/s]
        Largest real part of the other (plant) exponents.
    open_loop_max : float [1/s]
        Largest open-loop real part (worst over the plants).
    feasible : bool
        ``others_max <= open_loop_max + other_tolerance``: no plant mode less stable
        than the open loop's least-stable one (the constraint of :func:`tune`).
    """

    margin: float
    others_max: float
    open_loop_max: float
    feasible: bool


def evaluate_weights(plants, t_matrix, q, r, *, rotor_speed: float, harmonic: int = 4,
                     alpha: float = 1.0, n_steps: int | None = None,
                     participation_threshold: float = 0.5,
                     other_tolerance: float = 1e-3) -> WeightEvaluation:
    """Margin and feasibility of given weights (Q = diag q, R = diag r).

    Same closed loop, controller-mode definition and RK4 monodromy as :func:`tune`, so
    that a grid of weights (e.g. the paper's r) and the tuned weights compare exactly.
    ``r`` may contain zeros (R = 0, K = T^-1 for square T).
    """
    from symrotor.periodic.system import PeriodicSystem

    plants = [plants] if isinstance(plants, PeriodicSystem) else list(plants)
    t_matrix = np.asarray(t_matrix, dtype=float)
    q = np.broadcast_to(np.asarray(q, float), (t_matrix.shape[0],))
    r = np.broadcast_to(np.asarray(r, float), (t_matrix.shape[1],))
    if np.any(q <= 0) or np.any(r < 0):
        raise ValueError("q must be > 0 and r >= 0")
    tiny = np.finfo(float).tiny
    z = np.log(np.concatenate([q, np.maximum(r, tiny)]))
    cases = [closed_loop_case(p, t_matrix, rotor_speed, harmonic, "", n_steps, z.size, alpha)
             for p in plants]
    summary = _summary(ClosedLoopEvaluator(cases, participation_threshold, 200.0), z)
    open_loop = max(float(np.max(p.floquet().exponents.real)) for p in plants)
    return WeightEvaluation(summary["margin"], summary["others_max"], open_loop,
                            bool(summary["others_max"] <= open_loop + other_tolerance))


#: The paper's weight grid: Q = I, R = r I for these r (Fig. 2-25).
PAPER_R_GRID = (0.0, 10.0, 100.0, 1000.0)
#: The weightings of :func:`tune` (``weighting=``): which weights are its variables.
WEIGHTINGS = ("component", "phase_invariant", "r_per_input")


@dataclass(frozen=True)
class GridStart:
    """The paper's grid evaluated, and the point a tuning run starts from.

    Attributes
    ----------
    grid : dict[float, WeightEvaluation]
        Each r of the grid and its closed loop's margin and feasibility.
    best_r : float
        The feasible r with the largest margin (every r when none is feasible).
    r_start : float
        The R diagonal the tuner starts from: ``best_r``, or for r = 0 a tiny positive R
        (the weights are log-parameterised).
    """

    grid: dict
    best_r: float
    r_start: float


def paper_grid_start(plants, t_matrix, *, rotor_speed: float, alpha: float,
                     r_grid=PAPER_R_GRID) -> GridStart:
    """Evaluate the paper's grid and start where it ends: the best feasible r (no plant
    mode less stable than in open loop), so that the tuned weights can only improve on
    the grid."""
    t_matrix = np.asarray(t_matrix, dtype=float)
    grid = {float(r): evaluate_weights(plants, t_matrix, 1.0, r, rotor_speed=rotor_speed,
                                       alpha=alpha) for r in r_grid}
    feasible = [r for r in grid if grid[r].feasible] or list(grid)
    best_r = max(feasible, key=lambda r: grid[r].margin)
    r_start = best_r if best_r > 0 else 1e-6 * float(np.mean(np.diag(t_matrix.T @ t_matrix)))
    return GridStart(grid, best_r, r_start)


def controller_margin(plants, t_matrix, q, r, **options) -> float:
    """Margin -max Re(controller exponents) [1/s] of given weights (see evaluate_weights)."""
    return evaluate_weights(plants, t_matrix, q, r, **options).margin


def _summary(ev: ClosedLoopEvaluator, z) -> dict:
    sens = ev.at(z)
    masks = tuple(ev.controller_mask(s, c) for s, c in zip(sens, ev.cases, strict=True))
    ctrl = np.concatenate([s.exponents.real[m] for s, m in zip(sens, masks, strict=True)])
    others = np.concatenate([s.exponents.real[~m] for s, m in zip(sens, masks, strict=True)])
    return {
        "margin": float(-ctrl.max()) if ctrl.size else float("nan"),
        "others_max": float(others.max()) if others.size else -np.inf,
        "all_max": float(max(ctrl.max(initial=-np.inf), others.max(initial=-np.inf))),
        "exponents": tuple(s.exponents for s in sens),
        "mask": masks,
    }


def _check_ibc(t_matrix, ibc_bound, baseline):
    if ibc_bound is None:
        return
    if baseline is None:
        raise ValueError("ibc_bound needs baseline_harmonics (open-loop y_0, shape (2n,))")
    baseline = np.asarray(baseline, float).reshape(-1)
    u_ss = -np.linalg.lstsq(t_matrix, baseline, rcond=None)[0]
    amp = np.hypot(u_ss[0::2], u_ss[1::2])
    if np.any(amp > ibc_bound):
        raise ValueError(f"ibc_bound = {ibc_bound} rad cannot be met: the steady IBC "
                         f"amplitudes (independent of Q and R for square T) are "
                         f"{np.array2string(amp, precision=4)} rad")
