"""Step control of the monodromy: extrapolation over a sequence of step counts (private).

The monodromy schemes (sixth-order Magnus, Gauss-Legendre of order p) are
time-symmetric, so the global error of the segment transition matrices computed with
N steps expands in even powers of the step h = T / N,

    Phi(N) = Phi + a h^p + b h^q + ...,        q = p + 2.

Richardson on two counts N_{i-1} < N_i (ratio r = N_i / N_{i-1}) removes the h^p term:

    E_i = (Phi_i - Phi_{i-1}) / (r^p - 1)      (the estimated error of Phi_i),
    R_i = Phi_i + E_i                          (error  -b h_i^q g(r_i)),
    g(r) = r^p (r^(q-p) - 1) / (r^p - 1).

Two extrapolated results estimate the error of the later one, with w = h^q g(r):

    F_i = (R_{i-1} - R_i) w_i / (w_{i-1} - w_i),

so from the third count on the step control accepts the extrapolated R_i on the
estimate of R_i itself (the entry T_32 of an extrapolation tableau, with its error
T_33 - T_32), and the delivered error follows rtol instead of lying orders of
magnitude below it. With two counts only, Phi_i is accepted on E_i. Per multiplier the
estimates are the first-order eigenvalue changes under F_i or E_i (left and right
eigenvectors of the lifted matrix), plus a round-off level
``eps sqrt(N / m) cond_i``: below it a difference of two passes says nothing.

Prediction of the next count. After the first pair only E is known; the next-order
term is modelled as ``b h^2 ~ KAPPA (h nu)^2 a`` (nu the fastest rate of A(t)), with
KAPPA the largest ratio measured on benchmarks/floquet.py's two systems (0.07..0.16),
and the count chosen so that the predicted error of R is TARGET rtol. From the third
count on, the measured F gives the count (error ~ h^q). Predictions only choose step
counts; acceptance is always on an estimate of the returned result.

Eigen-data. The first pair runs the eigensolver; later passes refine the previous
pass's eigen-data by perturbation theory (:func:`_numerics.refined_eig`, accepted on
its eigenpair residuals at 1e-3 rtol, else the eigensolver runs again).
"""

from __future__ import annotations

import math

import numpy as np

from . import _numerics as _num

# Negative real multipliers: angles within this distance [rad] of -pi are put on +pi.
EDGE_SNAP = 1e-9
#: Next-order error model of the first prediction: err(R) ~ KAPPA (h nu)^2 err(Phi).
KAPPA = 0.15
#: Predicted counts aim at TARGET rtol, so that the next pass is accepted despite the
#: scatter of the prediction (acceptance is at rtol).
TARGET = 0.3
_GROW_MIN, _GROW_MAX = 1.25, 8.0
_EPS = float(np.finfo(float).eps)
# Eigenpair residual, relative to rtol, at which refined eigen-data are accepted: the
# neglected terms of the refinement stay far below what rtol resolves.
_REFINED_RTOL = 1e-3


def _g(r: float, p: int, q: int) -> float:
    """g(r) = r^p (r^(q-p) - 1) / (r^p - 1): the error factor of a Richardson pair."""
    return r**p * (r ** (q - p) - 1.0) / (r**p - 1.0)


def _growth(error: float, target: float, p: int, q: int, g_ref: float,
            scale: float = 1.0) -> float:
    """Count ratio f >= 1.25 with scale * error * f^-q g(f) / g_ref = target (fixed point).

    Not clamped above: the caller limits the next count, the scheme switch looks at
    the whole prediction.
    """
    if not math.isfinite(error):
        return math.inf
    f = 2.0
    for _ in range(4):
        f = (scale * error * _g(max(f, 1.0 + 1e-3), p, q) / (g_ref * target)) ** (1.0 / q)
        f = max(f, _GROW_MIN)
    return f


def _relative_norm(delta: np.ndarray, seg_norms: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(delta, axis=(1, 2)) / seg_norms))


def nice_count(n: int, m: int, low: int, limit: int) -> int:
    """Smallest count >= n (a multiple of m, <= limit) with a divisor in [low, 2 low].

    The divisor (a multiple of m with no prime factor above 5) is the sample count of
    the periodic eigenvectors kept from that pass: a count with no divisor near
    ``low`` would sample at every step (a prime count of 47 steps: 47 samples, a
    47-point FFT of n^2 columns, 10x the cost of 16). ``n`` itself when it is below
    ``low`` or nothing fits.
    """
    low = m * math.ceil(low / m)
    if n < low:
        return n
    divisors = [c for c in range(low, 2 * low + 1, m) if smooth(c)]
    for cand in range(n, min(limit, 2 * n) + 1, m):
        if any(cand % c == 0 for c in divisors):
            return cand
    return n


def smooth(c: int) -> bool:
    """True when c has no prime factor above 5 (a fast FFT length)."""
    for prime in (2, 3, 5):
        while c % prime == 0:
            c //= prime
    return c == 1


def refine(transitions, p: int, n_first: int, m: int, rtol: float, max_steps: int,
           tried: list, nu_T: float, switch_above: int | None = None,
           samples: int = 1) -> dict:
    """Segment transition matrices at increasing step counts until rtol is met.

    Parameters
    ----------
    transitions : callable
        ``transitions(n_steps, m, tol, keep)`` -> segment matrices (m, n, n); ``keep``
        False for a pass that is never returned (the first of a sequence).
    p : int
        Order of the scheme.
    n_first : int
        A priori first count (the coarse pass of the first pair).
    m : int
        Segments (every count is a multiple of m).
    rtol : float
    max_steps : int
        Largest count of any pass.
    tried : list
        Every count passed is appended.
    nu_T : float
        Fastest rate of A(t) times the period (the first prediction's model).
    switch_above : int, optional
        If a predicted count (before the x8 limit of one pass) exceeds it, return
        ``{"switch": True}`` (the caller changes the scheme).
    samples : int
        Preferred sample count of the periodic eigenvectors: every count is rounded
        up to one with a divisor in [samples, 2 samples] (:func:`nice_count`).

    Returns
    -------
    dict
        ``log_abs``, ``angle``, ``vectors`` (of the returned result), ``segments`` (the
        segment matrices of the returned pass, before any extrapolation), ``n_steps``,
        ``n_coarse`` (a first count for a rerun that should end near this one),
        ``error_estimate``, ``matrix_error_estimate``, ``extrapolated``, ``converged``,
        ``stopped_by`` ("converged", "round-off" or "max_steps"), ``m``.
    """
    q = p + 2
    max_steps = m * (int(max_steps) // m)
    # Every pass after the first may be returned: at least ``samples`` steps (the
    # periodic eigenvectors are sampled at step boundaries; fewer samples alias their
    # harmonics), and rounded so that 2 first has a divisor in [samples, 2 samples].
    first = max(m * math.ceil(n_first / m), m * math.ceil(samples / (2 * m)))
    first = nice_count(first, m, samples // 2, max_steps // 4)
    if 4 * first > max_steps:
        # The a priori sequence does not fit: spend the budget on the finest pair.
        first = max(m, m * (max_steps // (2 * m)))
    prev = transitions(first, m, rtol, False)  # never returned: no samples kept
    tried.append(first)
    counts = [first]
    R_prev, w_prev = None, None
    run = {"converged": False, "error_estimate": math.inf, "matrix_error_estimate": math.inf,
           "m": m, "stopped_by": "max_steps", "extrapolated": False}
    n_next = 2 * first
    best = None
    while n_next <= max_steps:
        segs = transitions(n_next, m, rtol, True)
        tried.append(n_next)
        N, r = n_next, n_next / counts[-1]
        diff = segs - prev
        E = diff / (r**p - 1.0)
        R = segs + E
        w = _g(r, p, q) / N**q
        F = None if R_prev is None else (R_prev - R) * (w / (w_prev - w))
        step = _assess(segs, R, E, F, m, N, rtol, None if best is None else best["eig"])
        best = step
        run.update(n_steps=N, n_coarse=max(m, N // 4))
        if step["accept"] is not None:
            break
        if _relative_norm(diff, step["seg_norms"]) < 1e4 * _EPS:
            run["stopped_by"] = "round-off"
            break  # the two counts agree to round-off: no refinement can help
        if F is None:  # first pair: the next-order term from the model
            f = _growth(step["est_phi"], TARGET * rtol, p, q, _g(2.0, p, q),
                        KAPPA * (nu_T / N) ** (q - p))
        else:
            f = _growth(step["est_R"], TARGET * rtol, p, q, _g(r, p, q))
        if switch_above is not None and f * N > switch_above:
            return {"switch": True}
        prev, R_prev, w_prev = segs, R, w
        counts.append(N)
        n_next = nice_count(m * math.ceil(min(f, _GROW_MAX) * N / m), m, samples, max_steps)
    if best is None:  # max_steps too small for a pair: one estimate-free pass
        eig = _num.lifted_eig(prev, EDGE_SNAP)
        run.update(n_steps=first, n_coarse=first, log_abs=eig.log_abs, angle=eig.angle,
                   vectors=eig.vectors, segments=prev)
        return run
    return _finish(run, best, segs)


def _assess(segs, R, E, F, m, N, rtol, basis=None) -> dict:
    """Estimates of Phi_N (from E) and R_N (from F), and which one (if any) is accepted.

    ``basis``: the eigen-data of the previous pass, from which those of this one are
    refined by perturbation theory when that is accurate enough
    (:func:`_numerics.refined_eig`; else the eigensolver runs).
    """
    perturbations = (E,) if F is None else (E, F)
    # With one pair only Phi can be accepted: take its eigenvalues (the first-order
    # changes are the same at Phi and at R), so that accepting it costs no second
    # eigendecomposition.
    eig = _eigen_data(segs if F is None else R, basis, perturbations, rtol)
    # Frobenius norms: within sqrt(n) of the 2-norm, and no SVD per pass.
    seg_norms = np.linalg.norm(segs, axis=(1, 2))
    roundoff = _EPS * math.sqrt(N / m) * eig.condition
    est = eig.rel_change + roundoff[None, :]
    spread = float(np.max(eig.log_abs) - np.min(eig.log_abs))
    amplification = math.exp(min(spread / m, 700.0))
    tol_mat = max(rtol / amplification, 1e-13)
    mats = [_relative_norm(P, seg_norms) for P in perturbations]
    out = {"eig": eig, "basis": basis, "rtol": rtol, "seg_norms": seg_norms,
           "est_phi": float(np.max(est[0])),
           "est_R": float(np.max(est[1])) if F is not None else math.inf,
           "mat_phi": mats[0], "mat_R": mats[1] if F is not None else math.inf,
           "amplification": amplification, "accept": None}
    if out["est_R"] <= rtol or out["mat_R"] <= tol_mat:
        out["accept"] = "R"
    elif out["est_phi"] <= rtol or out["mat_phi"] <= tol_mat:
        out["accept"] = "phi"
    return out


def _eigen_data(segments, basis, perturbations, rtol):
    """Eigen-data of the segment matrices: refined by perturbation theory from
    ``basis`` (the previous pass's) when there is one segment and the refinement's
    residuals are within :data:`_REFINED_RTOL` rtol, else by the eigensolver.
    ``perturbations``: as :func:`_numerics.lifted_eig`'s (None: none)."""
    if basis is not None and segments.shape[0] == 1:
        seeds = perturbations if perturbations is not None else (np.zeros_like(segments),)
        eig = _num.refined_eig(segments[0], basis, EDGE_SNAP, seeds, _REFINED_RTOL * rtol)
        if eig is not None:
            return eig
    return _num.lifted_eig(segments, EDGE_SNAP, perturbation=perturbations)


def _finish(run: dict, step: dict, segs: np.ndarray) -> dict:
    """The returned result: the accepted one, else the one with the smaller estimate."""
    choice = step["accept"]
    run["converged"] = choice is not None
    if choice is None:
        choice = "R" if step["est_R"] < step["est_phi"] else "phi"
    else:
        run["stopped_by"] = "converged"
    est, mat = ((step["est_R"], step["mat_R"]) if choice == "R"
                else (step["est_phi"], step["mat_phi"]))
    if choice == "R" or step["est_R"] == math.inf:
        eig = step["eig"]
    else:  # Phi accepted after eigen-data of R were taken: those of Phi itself
        eig = _eigen_data(segs, step["basis"], None, step["rtol"])
    run.update(log_abs=eig.log_abs, angle=eig.angle, vectors=eig.vectors, segments=segs,
               error_estimate=min(est, mat * step["amplification"]),
               matrix_error_estimate=mat, extrapolated=choice == "R")
    return run
