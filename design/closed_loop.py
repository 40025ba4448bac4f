"""Closed loop of a linear time-periodic plant with an HHC/IBC compensator (eq. (60)).

With the plant ``x' = A x + B u``, ``y = C x + D u`` and the compensator
``xc' = A_c xc + B_c y``, ``u = C_c xc`` (no feedthrough), the closed loop A_e of
eq. (60) adds the blocks of :func:`design.compensator.feedback_blocks` to the plant's A
(docs/equations.md "HHC compensator and closed loop").

The plant and the compensator have their own periods (the helicopter: T_rev in the
rotating frame, T_rev/N or 2 T_rev/N in the fixed frame; the compensator's
cos(N psi): T_rev/N); the closed loop is periodic with their least common multiple,
which :func:`closed_loop` computes and records.

Stability is judged twice, side by side: by the Floquet exponents of A_e(t) and by
the eigenvalues of its average over the period (the constant-coefficient
approximation, the paper's "LTI" model). The exponents that belong to the
compensator are told from the rest by their eigenvectors: an exponent is a
controller exponent when the compensator states carry more than half of its
participation (``CONTROLLER_PARTICIPATION = 0.5``), measured by the participation
factors of the eigenvectors, ``p_ik = |r_ik l_ki|`` with r the right and l the left
eigenvectors (l = inverse of the matrix of right eigenvectors; Perez-Arriaga et al.
1982), summed over the compensator states; they add up to one over all states and,
unlike the share of ``|r|^2``, do not depend on the units of the states. (With the share
of ``|r|^2`` a controller mode of the helicopter is dominated by the plant's forced 4/rev
response in SI units: blade rates in m/s against integrated inputs in rad s.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from symrotor.core.checks import name_indices
from symrotor.core.errors import UnknownNameError, ValidationError
from symrotor.core.results import ResultIO
from symrotor.core.roles import StateRole, other_roles
from symrotor.dynamics.simulation import STEPS_PER_REV
from symrotor.periodic.modes import ModeTable, participation_factors, track_modes

from .compensator import feedback_blocks

__all__ = [
    "CONTROLLER_PARTICIPATION",
    "ClosedLoopSystem",
    "ClosedLoopStability",
    "WeightSweep",
    "closed_loop",
    "common_period",
    "closed_loop_stability",
    "harmonic_of_input",
    "participation_factors",
    "weight_sweep",
]

CONTROLLER_PARTICIPATION = 0.5


def common_period(period_a: float, period_b: float, *, max_denominator: int = 64,
                  rtol: float = 1e-9) -> float:
    """Least common multiple of two periods [s].

    The ratio must be a rational number with denominator at most ``max_denominator``
    (within ``rtol``), as it is for harmonics of one rotor revolution.

    Raises
    ------
    ValueError
        Non-positive periods, or periods whose ratio is not such a rational.

    Examples
    --------
    A four-bladed rotor's fixed-frame plant (T_rev / 2) and its 4/rev compensator
    (T_rev / 4) close a loop of period T_rev / 2:

    >>> common_period(0.5, 0.25)
    0.5
    """
    for value, name in ((period_a, "period_a"), (period_b, "period_b")):
        if not np.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be finite and > 0 s, got {value}")
    ratio = Fraction(period_a / period_b).limit_denominator(max_denominator)
    if abs(float(ratio) - period_a / period_b) > rtol * period_a / period_b:
        raise ValueError(
            f"periods {period_a:g} s and {period_b:g} s are not commensurate (ratio "
            f"{period_a / period_b:.12g} is not p/q with q <= {max_denominator})")
    # period_a / period_b = p / q  ->  lcm = q * period_a = p * period_b
    return ratio.denominator * period_a


@dataclass(frozen=True, eq=False)
class ClosedLoopSystem:
    """The closed loop of eq. (60) as a PeriodicSystem, with where it came from.

    Attributes
    ----------
    system : PeriodicSystem
        States: the plant's states then the compensator's; inputs: the plant's inputs
        (added to the compensator's command); outputs: the plant's outputs then the
        compensator's commands.
    period : float [s]
        Least common multiple of ``plant_period`` and ``compensator_period``.
    plant_period, compensator_period : float [s]
    controller_states : tuple of int
        Indices of the compensator states in ``system``.
    note : str
        A sentence saying which periods were combined.
    """

    system: object
    period: float
    plant_period: float
    compensator_period: float
    controller_states: tuple[int, ...]
    note: str

    def floquet(self, method: str = "monodromy", **options):
        """Floquet exponents of A_e over the common period (PeriodicSystem.floquet)."""
        return self.system.floquet(method=method, **options)

    def lti_eigen(self):
        """Eigenvalues [1/s] and right eigenvectors of the period average of A_e."""
        A0 = np.asarray(self.system.average().A)
        return np.linalg.eig(A0)

    def __repr__(self):
        return (f"ClosedLoopSystem(states={len(self.system.state_names)}, "
                f"controller_states={len(self.controller_states)}, period={self.period:.6g} s)")


def closed_loop(plant, compensator, *, n_samples: int | None = None) -> ClosedLoopSystem:
    """Close the loop of eq. (60) between a plant and a compensator.

    Parameters
    ----------
    plant : PeriodicSystem
        Linear periodic plant; its inputs named as the compensator's outputs are
        driven by the compensator, its outputs named as the compensator's inputs are
        measured.
    compensator : PeriodicSystem
        From :func:`design.hhc.mimo_compensator` (D_c = 0 is required).
    n_samples : int, optional
        Samples over the common period for the Fourier conversion of A_e. Default:
        enough to resolve the products of the plant's and the compensator's
        harmonics exactly, with one harmonic of margin.

    Returns
    -------
    ClosedLoopSystem
    """
    from symrotor.periodic.system import PeriodicSystem

    try:
        u_idx = name_indices(plant.input_names, compensator.output_names, "input")
        y_idx = name_indices(plant.output_names, compensator.input_names, "output")
    except UnknownNameError as exc:
        raise UnknownNameError(
            "the compensator's outputs must be plant inputs and its inputs plant outputs, "
            f"by name: compensator outputs {list(compensator.output_names)}, inputs "
            f"{list(compensator.input_names)}; plant inputs {list(plant.input_names)}, "
            f"outputs {list(plant.output_names)} ({exc})") from None
    if np.any(np.asarray(compensator.D(0.0)) != 0):
        raise ValueError("the compensator must have no direct feedthrough (D_c = 0)")
    t_p, t_c = float(plant.period), float(compensator.period)
    period = common_period(t_p, t_c)
    nx, nc = len(plant.state_names), len(compensator.state_names)
    if n_samples is None:
        # A_e holds products B_c C, B_c D C_c: harmonics add (in the common period's base)
        k_max = (plant.n_harmonics * round(period / t_p)
                 + compensator.n_harmonics * round(period / t_c))
        n_samples = 2 * k_max + 4
    if int(n_samples) != n_samples or n_samples < 2:
        raise ValueError(f"n_samples must be an integer >= 2, got {n_samples}")

    # All samples at once (the matrices of every sample time stacked on a first axis):
    # one product of the harmonics' cos / sin table with each coefficient array, where
    # a call per sample time cost the study's closed loops seconds each (the fixed-frame
    # helicopter carries a few hundred harmonics, the closed loop about 1300 samples).
    times = np.arange(int(n_samples)) * period / int(n_samples)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (plant.A(times), plant.B(times),
                                                        plant.C(times), plant.D(times)))
    A_c, B_c, C_c = (np.asarray(m, dtype=float) for m in (compensator.A(times),
                                                           compensator.B(times),
                                                           compensator.C(times)))
    top, lower, corner = feedback_blocks(B[:, :, u_idx], C[:, y_idx, :],
                                         D[:, y_idx][:, :, u_idx], B_c, C_c, A_c)
    # np.block of stacked matrices joins along the last two axes: per sample time
    A_e = np.block([[A, top], [lower, corner]])
    B_e = np.block([[B], [B_c @ D[:, y_idx, :]]])
    C_e = np.block([[C, D[:, :, u_idx] @ C_c], [np.zeros((times.size, nc, nx)), C_c]])
    D_e = np.block([[D], [np.zeros((times.size, nc, D.shape[2]))]])

    # The compensator's states are the controller's (their roles name its modes).
    plant_roles = plant.state_roles or other_roles(plant.state_names)
    system = PeriodicSystem.from_samples(
        A_e, B_e, C_e, D_e, period=period,
        state_names=tuple(plant.state_names) + tuple(compensator.state_names),
        state_roles=plant_roles + tuple(StateRole("controller", name)
                                        for name in compensator.state_names),
        revolution_period=plant.revolution_period,
        input_names=tuple(plant.input_names),
        output_names=tuple(plant.output_names) + tuple(f"cmd_{n}"
                                                       for n in compensator.output_names))
    note = (f"closed loop periodic with {period:.6g} s: least common multiple of the "
            f"plant's period {t_p:.6g} s and the compensator's {t_c:.6g} s")
    return ClosedLoopSystem(system, period, t_p, t_c, tuple(range(nx, nx + nc)), note)


@dataclass(frozen=True)
class ClosedLoopStability(ResultIO):
    """Floquet exponents and averaged-loop eigenvalues of one closed loop.

    Attributes
    ----------
    exponents : complex array [1/s]
        Floquet exponents of A_e (imaginary parts in the strip of the common
        period), sorted by decreasing real part.
    controller_participation : array
        Per exponent, the compensator states' share of its eigenvector's weight.
    lti_eigenvalues : complex array [1/s]
        Eigenvalues of the average of A_e over the common period, decreasing real part.
    lti_controller_participation : array
    torsion_participation : array
        Per exponent, the blade torsion coordinates' share of its eigenvector's weight
        (:func:`torsion_states`; empty if none).
    modes : ModeTable or None
        The Floquet modes of the closed loop, named (the compensator's as
        ``controller ...``), unfolded, with damping ratios (:meth:`FloquetResult.modes`).
    period : float [s]
    r : float or None
        The input weight (R = r I) this loop was designed with, when known.
    method : str
        Floquet method used.
    note : str
    """

    exponents: np.ndarray
    controller_participation: np.ndarray
    lti_eigenvalues: np.ndarray
    lti_controller_participation: np.ndarray
    period: float
    r: float | None = None
    method: str = "monodromy"
    note: str = ""
    threshold: float = CONTROLLER_PARTICIPATION
    torsion_participation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    modes: ModeTable | None = None

    @property
    def controller_exponents(self) -> np.ndarray:
        return self.exponents[self.controller_participation > self.threshold]

    @property
    def lti_controller_eigenvalues(self) -> np.ndarray:
        return self.lti_eigenvalues[self.lti_controller_participation > self.threshold]

    @property
    def max_real(self) -> float:
        return float(np.max(self.exponents.real))

    @property
    def controller_max_real(self) -> float | None:
        c = self.controller_exponents
        return float(np.max(c.real)) if c.size else None

    @property
    def torsion_max_real(self) -> float | None:
        """Largest real part of the exponents that lie mostly on blade torsion [1/s]."""
        if self.torsion_participation.size != self.exponents.size:
            return None
        t = self.exponents[self.torsion_participation > self.threshold]
        return float(np.max(t.real)) if t.size else None

    @property
    def lti_max_real(self) -> float:
        return float(np.max(self.lti_eigenvalues.real))

    @property
    def lti_controller_max_real(self) -> float | None:
        c = self.lti_controller_eigenvalues
        return float(np.max(c.real)) if c.size else None

    def __repr__(self):
        ctrl = self.controller_max_real
        lti_ctrl = self.lti_controller_max_real
        fmt = lambda v: "none" if v is None else f"{v:+.4g}"
        return (f"ClosedLoopStability(r={self.r}, n={self.exponents.size}, "
                f"max_real={self.max_real:+.4g} 1/s, controller_max_real={fmt(ctrl)}, "
                f"lti_max_real={self.lti_max_real:+.4g}, lti_controller_max_real="
                f"{fmt(lti_ctrl)}, period={self.period:.6g} s)")

    def plot(self, ax=None):
        """Floquet exponents and LTI eigenvalues in the complex plane (controller marked)."""
        import matplotlib.pyplot as plt

        fig = ax.figure if ax is not None else plt.figure(figsize=(6, 4.5))
        ax = ax or fig.add_subplot(111)
        c = self.controller_participation > self.threshold
        lc = self.lti_controller_participation > self.threshold
        ax.plot(self.exponents.real[~c], self.exponents.imag[~c], "k.", label="Floquet")
        ax.plot(self.exponents.real[c], self.exponents.imag[c], "ro", mfc="none",
                label="Floquet, controller")
        ax.plot(self.lti_eigenvalues.real[~lc], self.lti_eigenvalues.imag[~lc], "b+",
                label="LTI (averaged)")
        ax.plot(self.lti_eigenvalues.real[lc], self.lti_eigenvalues.imag[lc], "bx",
                label="LTI, controller")
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("real part [1/s]")
        ax.set_ylabel("imaginary part [rad/s]")
        ax.set_title(f"closed loop, r = {self.r}")
        ax.legend(fontsize=8)
        return fig


def closed_loop_stability(loop: ClosedLoopSystem, *, method: str = "monodromy",
                          r: float | None = None, **floquet_options) -> ClosedLoopStability:
    """Floquet exponents of A_e and eigenvalues of its average, controller ones marked."""
    fl = loop.floquet(method=method, **floquet_options)
    exponents = np.asarray(fl.exponents)
    participation = participation_factors(fl.vectors, loop.controller_states)
    torsion = torsion_states(loop.system.state_names or (), loop.system.state_roles)
    torsion_share = participation_factors(fl.vectors, torsion) if torsion \
        else np.zeros(0)
    lam, vec = loop.lti_eigen()
    order = np.argsort(-lam.real, kind="stable")
    lam, vec = lam[order], vec[:, order]
    return ClosedLoopStability(
        exponents=exponents, controller_participation=participation,
        lti_eigenvalues=lam, lti_controller_participation=participation_factors(
            vec, loop.controller_states),
        period=loop.period, r=r, method=method, note=loop.note,
        torsion_participation=torsion_share, modes=fl.modes())


def torsion_states(state_names, roles=None) -> list[int]:
    """Indices of the blade torsion coordinates and their rates among ``state_names``.

    By their roles when given (``StateRole`` kind ``"blade"``, quantity
    ``"torsion"``); otherwise by name: the rotor names its blade coordinates after the
    structural modes (``symrotor.structure``: ``torsion1``, ...), per blade
    (``torsion1_b0``) or in multiblade coordinates (``torsion1_1c``), and their rates
    with ``_dot``.
    """
    if roles:
        return [i for i, r in enumerate(roles) if r.kind == "blade" and r.quantity == "torsion"]
    return [i for i, name in enumerate(state_names) if name.startswith("torsion")]


@dataclass(frozen=True)
class WeightSweep(ResultIO):
    """Closed-loop stability over the input weight r (Q = I, R = r I).

    Attributes
    ----------
    r_values : array
    results : tuple of ClosedLoopStability
        One per r, in the order of ``r_values``.
    label : str
        What the sweep is (e.g. the flight condition).
    """

    r_values: np.ndarray
    results: tuple = field(default_factory=tuple)
    label: str = ""

    def plot_root_locus(self, ax=None, *, lti: bool = True):
        """Controller poles over r (paper Fig. 12/24: LTI; ``lti=False``: Floquet)."""
        import matplotlib.pyplot as plt

        fig = ax.figure if ax is not None else plt.figure(figsize=(6, 4.5))
        ax = ax or fig.add_subplot(111)
        markers = "osd^v<>p*h"
        for i, (r, res) in enumerate(zip(self.r_values, self.results, strict=True)):
            poles = res.lti_controller_eigenvalues if lti else res.controller_exponents
            ax.plot(poles.real, poles.imag, markers[i % len(markers)], mfc="none",
                    label=f"r = {r:g}")
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("real part [1/s]")
        ax.set_ylabel("imaginary part [rad/s]")
        kind = "LTI (averaged) closed loop" if lti else "Floquet"
        ax.set_title(f"{kind}: controller poles {self.label}".strip())
        ax.legend(fontsize=8)
        return fig

    def plot_real_parts(self, ax=None, *, n_modes: int = 8):
        """Real parts of the least damped Floquet modes over r, named (paper Fig. 13).

        The modes are followed from one r to the next by the MAC of their eigenvectors
        (:func:`symrotor.periodic.modes.track_modes`); the ``n_modes`` tracks with the
        largest real part anywhere are drawn, the compensator's dashed. Results saved
        without a mode table are drawn as marks (red: controller).
        """
        import matplotlib.pyplot as plt

        fig = ax.figure if ax is not None else plt.figure(figsize=(7, 4.8))
        ax = ax or fig.add_subplot(111)
        x = np.maximum(np.asarray(self.r_values, dtype=float), 1e-1)  # r = 0 at the edge
        tables = [res.modes for res in self.results]
        if tables and all(t is not None for t in tables):
            tracks = track_modes(tables)
            highest = lambda tr: max(v for v in tracks.values(tr, "real") if v is not None)
            for k, track in enumerate(sorted(tracks.tracks, key=highest, reverse=True)
                                      [:n_modes]):
                y = [np.nan if v is None else v for v in tracks.values(track, "real")]
                kind = next(tables[t][row].kind for t, row in enumerate(track.rows)
                            if row is not None)
                ax.plot(x, y, "o-" if kind != "controller" else "s--", color=f"C{k % 10}",
                        ms=4, label=track.name)
            ax.legend(fontsize=7, loc="best")
        else:
            for xr, res in zip(x, self.results, strict=True):
                ex = res.exponents[:n_modes]
                ctrl = res.controller_participation[:n_modes] > res.threshold
                ax.plot(np.full(ex.size, xr)[~ctrl], ex.real[~ctrl], "k_", ms=14)
                ax.plot(np.full(ex.size, xr)[ctrl], ex.real[ctrl], "r_", ms=14)
        ax.set_xscale("log")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("r (R = r I; r = 0 drawn at 0.1)")
        ax.set_ylabel("real part of exponent [1/s]")
        ax.set_title(f"least damped Floquet modes {self.label}".strip())
        fig.tight_layout()
        return fig

    def plot(self):
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
        self.plot_root_locus(axes[0])
        self.plot_real_parts(axes[1])
        fig.tight_layout()
        return fig


def weight_sweep(plant, t_matrix, r_values, *, per_rev: int, rotor_speed: float,
                 alpha: float = 1.0, method: str = "monodromy", label: str = "",
                 n_samples: int | None = None, **floquet_options) -> WeightSweep:
    """Design K for each r (Q = I, R = r I), close the loop, compare Floquet and LTI.

    ``t_matrix`` is the (2n x 2m) T-matrix of the plant's measured outputs and
    harmonic inputs, with rows and columns in the order of the plant's named outputs
    ``t_matrix.output_names`` / inputs ``t_matrix.input_names`` when it is a
    :class:`design.tmatrix.TMatrix`; a bare array uses the plant's own order.
    """
    from .hhc import hhc_gain, mimo_compensator

    matrix, measured, inputs = _t_matrix_parts(t_matrix, plant)
    results = []
    for r in r_values:
        if not np.isfinite(r) or r < 0:
            raise ValueError(f"r_values must be finite and >= 0, got {r}")
        K = hhc_gain(matrix, None, float(r))
        comp = mimo_compensator(K, per_rev=per_rev, rotor_speed=rotor_speed, alpha=alpha,
                                measured_names=measured, input_names=inputs)
        loop = closed_loop(plant, comp, n_samples=n_samples)
        results.append(closed_loop_stability(loop, method=method, r=float(r),
                                             **floquet_options))
    return WeightSweep(np.asarray(r_values, dtype=float), tuple(results), label)


def _t_matrix_parts(t_matrix, plant):
    matrix = getattr(t_matrix, "matrix", t_matrix)
    matrix = np.asarray(matrix, dtype=float)
    measured = getattr(t_matrix, "output_names", None) or tuple(plant.output_names)
    inputs = getattr(t_matrix, "input_names", None) or tuple(plant.input_names)
    if matrix.shape != (2 * len(measured), len(inputs)):
        raise ValueError(f"t_matrix has shape {matrix.shape}, expected "
                         f"({2 * len(measured)}, {len(inputs)}) for {len(measured)} measured "
                         f"outputs and {len(inputs)} harmonic inputs")
    return matrix, tuple(measured), tuple(inputs)


# ----------------------------------------------------------------------------- nonlinear


def harmonic_of_input(input_name: str) -> tuple[int, str]:
    """The harmonic and the part of a harmonic pitch input's name.

    Parameters
    ----------
    input_name : str
        ``theta<k>c`` or ``theta<k>s`` (conventions: the cosine and sine parts of the
        k/rev blade pitch input [rad]).

    Returns
    -------
    (int, str)
        k [per rev] and ``"c"`` or ``"s"``.

    Raises
    ------
    ValidationError
        Any other name.

    Examples
    --------
    >>> harmonic_of_input("theta3c")
    (3, 'c')
    >>> harmonic_of_input("theta10s")
    (10, 's')
    """
    body, part = input_name[len("theta"):-1], input_name[-1:]
    if not input_name.startswith("theta") or part not in ("c", "s") or not body.isdigit():
        raise ValidationError(f"harmonic input names look like 'theta3c'/'theta3s', got "
                              f"{input_name!r}")
    return int(body), part


def ibc_feedback_law(gain, *, per_rev: int, rotor_speed: float, measured, inputs,
                     base_inputs=None, alpha: float = 1.0):
    """The compensator of :func:`design.hhc.mimo_compensator` as a simulation FeedbackLaw.

    ``xc' = K [cos(N Omega t) I; sin(N Omega t) I] y``, ``u = base + C_c xc``,
    ``C_c = -(2 alpha / T_rev) I`` (:meth:`design.compensator.HHCCompensator.feedback_law`);
    compiled with the model in :func:`symrotor.simulate`.
    """
    from .compensator import HHCCompensator

    K = np.asarray(gain, dtype=float)
    n_meas, n_in = len(measured), len(inputs)
    if K.shape != (n_in, 2 * n_meas):
        raise ValueError(f"gain must be ({n_in}, {2 * n_meas}) for {n_in} inputs and "
                         f"{n_meas} measured outputs, got {K.shape}")
    return HHCCompensator(K, per_rev, rotor_speed, alpha, tuple(measured),
                          tuple(inputs)).feedback_law(base_inputs)


@dataclass(frozen=True)
class ClosedLoopSimulation(ResultIO):
    """Nonlinear closed-loop run: IBC switched on at t = 0 from trim, pilot controls fixed.

    Attributes
    ----------
    t_windows : array (n_w,) [s]
        End times of the sliding one-revolution analysis windows.
    p2p : array (n_w, n_out)
        N/rev peak-to-peak magnitude of each measured output (a_z in g, angular
        accelerations in rad/s^2).
    phase : array (n_w, n_out) [rad]
        atan2(y_Ns, y_Nc).
    output_names : tuple of str
    baseline_p2p : array (n_out,)
        N/rev peak-to-peak along the trimmed orbit (IBC off).
    t : array (n,) [s]
        Simulation times.
    ibc_harmonics : tuple of int
        The input harmonics (per rev), e.g. (3, 4, 5).
    ibc_amplitude : array (n, n_h) [rad]
        sqrt(theta_kc^2 + theta_ks^2) per harmonic over time.
    ibc_phase : array (n, n_h) [rad]
        atan2(theta_ks, theta_kc).
    per_rev : int
    r : float or None
    airspeed : float [m/s] or None
    wall_time : float [s]
    diverged_at : float [s] or None
        When the closed loop is unstable and the state became non-finite, the time it
        did; the record then ends at the last whole revolution before it (None: the run
        finished).
    """

    t_windows: np.ndarray
    p2p: np.ndarray
    phase: np.ndarray
    output_names: tuple
    baseline_p2p: np.ndarray
    t: np.ndarray
    ibc_harmonics: tuple
    ibc_amplitude: np.ndarray
    ibc_phase: np.ndarray
    per_rev: int = 4
    r: float | None = None
    airspeed: float | None = None
    wall_time: float = 0.0
    diverged_at: float | None = None

    @property
    def final_p2p(self) -> np.ndarray:
        """Magnitude over the last revolution of the run."""
        return self.p2p[-1]

    @property
    def reduction_percent(self) -> np.ndarray:
        return 100.0 * (1.0 - self.final_p2p / self.baseline_p2p)

    def time_to_fraction(self, fraction: float = 0.1) -> list:
        """Per output, the first window end time after which the magnitude stays below
        ``fraction`` of the baseline [s] (None if it never does)."""
        return time_to_fraction(self.t_windows, self.p2p, self.baseline_p2p, fraction)


    def __repr__(self):
        red = ", ".join(f"{n}: {v:.1f}%" for n, v in zip(self.output_names,
                                                        self.reduction_percent, strict=True))
        end = "" if self.diverged_at is None else f", diverged at {self.diverged_at:.3g} s"
        return (f"ClosedLoopSimulation(r={self.r}, {self.t[-1]:.3g} s, reductions {red}{end})")

    def plot(self):
        """N/rev magnitudes and phases of the outputs, IBC amplitudes and phases."""
        import matplotlib.pyplot as plt

        n = len(self.output_names)
        fig, axes = plt.subplots(2, n + 1, figsize=(4 * (n + 1), 6.5), squeeze=False)
        for j, name in enumerate(self.output_names):
            axes[0, j].plot(self.t_windows, self.p2p[:, j])
            axes[0, j].axhline(self.baseline_p2p[j], color="0.5", ls="--", lw=0.8)
            axes[0, j].set_title(f"{self.per_rev}/rev {name} peak-to-peak")
            axes[1, j].plot(self.t_windows, np.degrees(self.phase[:, j]))
            axes[1, j].set_title(f"{self.per_rev}/rev {name} phase [deg]")
            axes[1, j].set_xlabel("time [s]")
        for k, h in enumerate(self.ibc_harmonics):
            axes[0, n].plot(self.t, np.degrees(self.ibc_amplitude[:, k]), label=f"{h}/rev")
            axes[1, n].plot(self.t, np.degrees(self.ibc_phase[:, k]), label=f"{h}/rev")
        axes[0, n].set_title("IBC amplitude [deg]")
        axes[1, n].set_title("IBC phase [deg]")
        axes[0, n].legend(fontsize=8)
        axes[1, n].set_xlabel("time [s]")
        end = "" if self.diverged_at is None else f" (diverged at {self.diverged_at:.3g} s)"
        fig.suptitle(f"IBC on at t = 0, r = {self.r}{end}")
        fig.tight_layout()
        return fig


def time_to_fraction(times, p2p, baseline, fraction: float = 0.1) -> list:
    """Per column of ``p2p`` (n_times, n_out), the first of ``times`` after which it stays
    below ``fraction`` of ``baseline`` [s] (None if it never does)."""
    out = []
    for j in range(p2p.shape[1]):
        above = np.nonzero(p2p[:, j] > fraction * baseline[j])[0]
        if above.size == 0:
            out.append(float(times[0]))
        elif above[-1] + 1 < times.size:
            out.append(float(times[above[-1] + 1]))
        else:
            out.append(None)
    return out


def orbit_harmonics(model, trim_result, outputs, per_rev: int,
                    samples_per_rev: int = STEPS_PER_REV):
    """N/rev peak-to-peak and phase of outputs along the trimmed orbit (IBC off)."""
    from symrotor.dynamics.harmonic_analysis import harmonics
    from symrotor.dynamics.linearization import orbit_states

    t_rev = model.revolution_period
    t = np.arange(samples_per_rev + 1) * t_rev / samples_per_rev
    X = orbit_states(trim_result, model, t)
    u = np.asarray(trim_result.inputs, dtype=float)
    idx = [model.output_index(n) for n in outputs]
    Y = np.array([model.output(X[:, i], u, t[i])[idx] for i in range(t.size)])
    h = harmonics(t, Y, model.rotor_speed, per_rev)
    return h.p2p[-1], h.phase[-1]


def simulate_closed_loop(model, trim_result, gain, duration: float, *, per_rev: int = 4,
                         inputs=None, outputs=None, alpha: float = 1.0,
                         steps_per_rev: int = STEPS_PER_REV, r: float | None = None,
                         progress: bool | None = None) -> ClosedLoopSimulation:
    """Trim, then the IBC loop switched on at t = 0 with pilot controls fixed.

    Parameters
    ----------
    model : SymbolicModel
        Nonlinear model in the frame of ``trim_result.orbit`` (rotating).
    trim_result : TrimResult
    gain : array (2m, 2n)
        K from :func:`design.hhc.hhc_gain`, columns [y_Nc; y_Ns] of ``outputs``.
    duration : float [s]
    inputs, outputs : sequence of str
        Harmonic inputs (default 3, 4, 5/rev IBC) and measured outputs (default
        a_z_g, p_dot, q_dot).
    """
    import time

    from symrotor.dynamics.harmonic_analysis import harmonics
    from symrotor.dynamics.linearization import orbit_states
    from symrotor.dynamics.simulation import SimulationError, simulate

    from .tmatrix import CG_OUTPUTS, IBC_INPUTS

    inputs = tuple(IBC_INPUTS if inputs is None else inputs)
    outputs = tuple(CG_OUTPUTS if outputs is None else outputs)
    if not np.isfinite(duration) or duration < 2 * model.revolution_period:
        raise ValueError(f"duration must cover at least two revolutions "
                         f"({2 * model.revolution_period:.3g} s), got {duration}")
    start = time.perf_counter()
    law = ibc_feedback_law(gain, per_rev=per_rev, rotor_speed=model.rotor_speed,
                           measured=outputs, inputs=inputs, base_inputs=trim_result.inputs,
                           alpha=alpha)
    x0 = orbit_states(trim_result, model, 0.0)[:, 0]
    # whole revolutions, so that the record is one uniform grid for the harmonic analysis
    n_revs = int(np.ceil(duration / model.revolution_period - 1e-9))
    diverged_at = None
    try:
        sim = simulate(model, x0, n_revs * model.revolution_period, law,
                       steps_per_rev=steps_per_rev, progress=progress)
    except SimulationError as exc:
        # an unstable loop: keep the whole revolutions before the state blew up, so
        # that the growth is reported (and plotted) instead of lost
        sim, diverged_at = exc.result, float(exc.result.t[-1])
        n_revs = (len(sim.t) - 1) // steps_per_rev
        if n_revs < 2:
            raise
    keep = n_revs * steps_per_rev + 1  # drop a round-off sliver of a last step, if any
    t = np.asarray(sim.t)[:keep]
    h = harmonics(t, {n: np.asarray(sim.outputs[n])[:keep] for n in outputs},
                  model.rotor_speed, per_rev)
    baseline, _ = orbit_harmonics(model, trim_result, outputs, per_rev, steps_per_rev)
    parts: dict[int, dict[str, np.ndarray]] = {}
    for name in inputs:
        k, part = harmonic_of_input(name)
        parts.setdefault(k, {})[part] = np.asarray(sim.input(name))[:keep]
    orders = tuple(sorted(parts))
    cos = np.stack([parts[k].get("c", np.zeros(t.size)) for k in orders], axis=1)
    sin = np.stack([parts[k].get("s", np.zeros(t.size)) for k in orders], axis=1)
    return ClosedLoopSimulation(
        t_windows=np.asarray(h.t), p2p=np.asarray(h.p2p), phase=np.asarray(h.phase),
        output_names=outputs, baseline_p2p=np.asarray(baseline), t=t, ibc_harmonics=orders,
        ibc_amplitude=np.hypot(cos, sin), ibc_phase=np.arctan2(sin, cos), per_rev=per_rev,
        r=r, airspeed=_airspeed(trim_result),
        wall_time=time.perf_counter() - start, diverged_at=diverged_at)


def _airspeed(orbit) -> float | None:
    """The orbit's airspeed [m/s] from its flight condition, None if it has none."""
    condition = getattr(orbit, "flight_condition", None)
    return None if condition is None else condition.airspeed
