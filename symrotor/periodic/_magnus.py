"""Sixth-order Magnus step propagators of x' = A(t) x for a trigonometric-polynomial A(t).

Private kernel of :mod:`symrotor.periodic`. Every step propagator is independent of the
others (it starts from the identity), so all steps of a chunk are computed together
as stacked (n_chunk, n, n) matrix products; no Python right-hand side is called.

Per step [t_k, t_k + h] (Blanes, Casas and Ros, BIT 40 (2000) 434-450; Blanes,
Casas, Oteo and Ros, Phys. Rep. 470 (2009) eq. (257)), with A_1, A_2, A_3 at the
three Gauss-Legendre nodes c = 1/2 - sqrt(15)/10, 1/2, 1/2 + sqrt(15)/10:

    a1 = h A_2,  a2 = sqrt(15) h / 3 (A_3 - A_1),  a3 = 10 h / 3 (A_3 - 2 A_2 + A_1)
    C1 = [a1, a2],  C2 = -[a1, 2 a3 + C1] / 60
    Omega = a1 + a3 / 12 + [-20 a1 - a3 + C1, a2 + C2] / 240
    P_k = exp(Omega)

The scheme is time-symmetric, so the global error expands in even powers of h
(h^6, h^8, ...) and one Richardson extrapolation of two step counts gains two
orders. It is exact for constant A up to the truncation of the exponential, so the
step is limited by the time variation of A, not by the fast constant-coefficient
dynamics. The linear combinations a1, a2, a3, a1 + a3/12 and -20 a1 - a3 are taken
directly from the Fourier coefficients (one matrix product for all nodes).

The exponential is a Taylor polynomial evaluated by the Paterson-Stockmeyer scheme
(powers up to Omega^4, then Horner in Omega^4), its degree chosen from the
Al-Mohy-Higham bound ||Omega^k|| <= alpha^k, alpha = max(||Omega^3||^(1/3),
||Omega^4||^(1/4)), valid for k >= 6 (SIAM J. Matrix Anal. Appl. 31 (2009) 970-989,
Lemma 4.1), with scaling and squaring when alpha is too large for degree 20.
"""

from __future__ import annotations

import math

import numpy as np

#: Order of the Magnus scheme (global error ~ h^ORDER).
ORDER = 6
_SQRT15 = math.sqrt(15.0)
NODES = np.array([0.5 - _SQRT15 / 10.0, 0.5, 0.5 + _SQRT15 / 10.0])
# Bytes of one stacked (chunk, n, n) array: small enough to stay in cache, large
# enough that the per-call overhead of numpy is small beside the matrix products.
# At 2**19 (40 steps of 40 states) glibc's allocator returned the chunk's temporaries
# to the system and page-faulted them back on every chunk: 110-145 us a step instead
# of 62-65 on benchmarks/floquet.py's rotor-like system (64 and 120 steps).
_CHUNK_BYTES = 2**18
_DEGREES = (8, 12, 16, 20)
#: Series of more terms than this have the node values of a pass evaluated by FFT
#: (:func:`node_values_fft`), if they fit FFT_NODE_BYTES (the pass's node values and
#: one complex work array).
FFT_MIN_TERMS = 32
FFT_NODE_BYTES = 2**27
_FACTORIALS = np.array([math.factorial(k) for k in range(max(_DEGREES) + 2)], dtype=float)


def trig_basis_coefficients(M0: np.ndarray, Mc: np.ndarray, Ms: np.ndarray) -> np.ndarray:
    """Stack (1 + 2K, n*n): rows M0, Mc_1..Mc_K, Ms_1..Ms_K, flattened."""
    n = M0.shape[0]
    return np.concatenate([M0.reshape(1, n * n), Mc.reshape(-1, n * n),
                           Ms.reshape(-1, n * n)])


def _basis(times: np.ndarray, omega: float, K: int) -> np.ndarray:
    """(len(times), 1 + 2K): 1, cos(k w t), sin(k w t) for k = 1..K."""
    phase = omega * times[:, None] * np.arange(1, K + 1)
    return np.concatenate([np.ones((times.size, 1)), np.cos(phase), np.sin(phase)], axis=1)


def _node_combinations(h: float) -> np.ndarray:
    """(5, 3): a1, a2, a3, a1 + a3/12, -20 a1 - a3 from A at the three nodes."""
    s2, s3 = _SQRT15 * h / 3.0, 10.0 * h / 3.0
    return np.array([[0.0, h, 0.0], [-s2, 0.0, s2], [s3, -2 * s3, s3],
                     [s3 / 12, h - s3 / 6, s3 / 12], [-s3, -20 * h + 2 * s3, -s3]])


def complex_series(coefficients: np.ndarray, K: int) -> np.ndarray:
    """(K + 1, n*n) complex: C_0 = M0, C_m = Mc_m - i Ms_m, so that A(t) = Re sum_m C_m
    exp(i m w t) (the input of :func:`node_values_fft`)."""
    series = np.empty((K + 1, coefficients.shape[1]), dtype=complex)
    series[0] = coefficients[0]
    series[1:] = coefficients[1:K + 1] - 1j * coefficients[K + 1:]
    return series


def node_values_fft(series: np.ndarray, n_steps: int,
                    fractions: np.ndarray = NODES) -> np.ndarray:
    """A at the nodes t = (k + c) h of every step k of a uniform grid of ``n_steps``
    steps over the period, for each node fraction c: (len(fractions), n_steps, n*n).

    With w T = 2 pi, A((k + c) h) = Re sum_m C_m exp(i 2 pi m (k + c) / N)
    (:func:`complex_series`). Writing m = r + q N, exp(i 2 pi m c / N) = exp(i 2 pi r c /
    N) exp(i 2 pi q c): the series folds onto r = m mod N with the weights exp(i 2 pi q
    c) of its ceil((K + 1) / N) groups, and one inverse FFT of length N per node gives
    every step: O(K + N log N) per matrix entry instead of the O(N K) of summing the
    series at every node.
    """
    terms, nn = series.shape
    fractions = np.asarray(fractions, dtype=float)
    whole, rest = divmod(terms, n_steps)
    weights = np.exp(2j * np.pi * np.outer(fractions, np.arange(whole + 1)))
    folded = np.zeros((fractions.size, n_steps, nn), dtype=complex)
    if whole:
        folded += (weights[:, :whole] @ series[:whole * n_steps].reshape(whole, -1)
                   ).reshape(-1, n_steps, nn)
    if rest:
        folded[:, :rest] += weights[:, whole, None, None] * series[whole * n_steps:]
    folded *= np.exp(2j * np.pi * np.outer(fractions, np.arange(n_steps)) / n_steps)[
        :, :, None]
    return np.fft.ifft(folded, axis=1).real * n_steps


def magnus_omegas(coefficients: np.ndarray, omega: float, K: int, t_start: np.ndarray,
                  h: float, n: int, nodes: np.ndarray | None = None) -> np.ndarray:
    """Magnus exponents Omega_k (len(t_start), n, n) of the steps [t_k, t_k + h].

    ``nodes``: A at the steps' three nodes, (3, len(t_start), n*n), when already
    evaluated (:func:`node_values_fft`); else summed from the series here.
    """
    nk = t_start.size
    comb = _node_combinations(h)
    if nodes is None:
        times = (t_start[:, None] + h * NODES[None, :]).ravel()
        basis = _basis(times, omega, K).reshape(nk, 3, -1)  # (nk, node, basis)
        weights = np.einsum("cj,kjb->ckb", comb, basis)  # (5, nk, basis)
        combined = np.matmul(weights.reshape(5 * nk, -1), coefficients)
    else:
        combined = np.matmul(comb, nodes.reshape(3, -1))
    a1, a2, a3, base, x0 = combined.reshape(5, nk, n, n)
    c1 = a1 @ a2
    c1 -= a2 @ a1
    z = 2.0 * a3
    z += c1
    c2 = z @ a1
    c2 -= a1 @ z
    c2 *= 1.0 / 60.0
    x0 += c1
    a2 += c2
    out = x0 @ a2
    out -= a2 @ x0
    out *= 1.0 / 240.0
    out += base
    return out


def _one_norms(mats: np.ndarray) -> np.ndarray:
    return np.max(np.sum(np.abs(mats), axis=-2), axis=-1)


def _tail_bound(alpha: float, degree: int) -> float:
    """Bound of sum_{k > degree} alpha^k / k! (<= alpha^(m+1) / (m+1)! exp(alpha))."""
    return alpha ** (degree + 1) / _FACTORIALS[degree + 1] * math.exp(alpha)


def expm_taylor(X: np.ndarray, tol: float) -> np.ndarray:
    """exp(X) for stacked X (nk, n, n) with absolute truncation error <= tol (1-norm).

    The truncation error of the degree-m Taylor polynomial is at most
    sum_{k > m} ||X^k|| / k! <= sum_{k > m} alpha^k / k! for m + 1 >= 6.
    """
    nk, n, _ = X.shape
    powers = np.empty((4, nk, n, n))  # I, X, X^2, X^3
    powers[0] = np.eye(n)
    powers[1] = X
    np.matmul(X, X, out=powers[2])
    np.matmul(powers[2], X, out=powers[3])
    X4 = powers[2] @ powers[2]
    alpha = float(np.max(np.maximum(_one_norms(powers[3]) ** (1 / 3),
                                    _one_norms(X4) ** 0.25), initial=0.0))
    squarings = 0
    while True:
        a = alpha / 2.0**squarings
        degree = next((m for m in _DEGREES if _tail_bound(a, m) <= tol), None)
        if degree is not None:
            break
        squarings += 1
    if squarings:
        s = 2.0**-squarings
        for i in (1, 2, 3):
            powers[i] *= s**i
        X4 *= s**4
    # T_m(X) = B_0 + X^4 (B_1 + X^4 (... (B_{q-1} + X^4 / (4q)!))), m = 4q, with
    # B_j = sum_{i<4} X^i / (4j + i)!: all B_j from one product with the powers.
    q = degree // 4
    weights = 1.0 / _FACTORIALS[:4 * q].reshape(q, 4)
    blocks = (weights @ powers.reshape(4, -1)).reshape(q, nk, n, n)
    result = blocks[q - 1]
    result += X4 * (1.0 / _FACTORIALS[4 * q])
    for j in range(q - 2, -1, -1):
        result = X4 @ result
        result += blocks[j]
    return _square(result, squarings)


def _square(P: np.ndarray, squarings: int) -> np.ndarray:
    for _ in range(squarings):
        P = P @ P
    return P


def segment_transitions(coefficients: np.ndarray, omega: float, K: int, period: float,
                        n_steps: int, n_segments: int, tol: float, samples: int | None = None,
                        series: np.ndarray | None = None):
    """Transition matrices (n_segments, n, n) of equal segments of [0, period].

    Each segment is covered by n_steps / n_segments Magnus steps; their propagators
    are computed in chunks and multiplied in order (later steps on the left) by a
    pairwise tree within a chunk.

    Parameters
    ----------
    coefficients : ndarray (1 + 2K, n*n)
        From :func:`trig_basis_coefficients` [1/s].
    omega : float [rad/s]
    K : int
    period : float [s]
    n_steps, n_segments : int
        n_steps a multiple of n_segments.
    tol : float
        Absolute truncation error allowed in each step exponential.
    samples : int, optional
        Also return the transition matrices of the ``samples`` equal intervals
        [t_i, t_(i+1)], t_i = i period / samples (a multiple of n_segments dividing
        n_steps): the result is then (segments, intervals (samples, n, n))
        (:func:`symrotor.periodic._numerics.grouped_transitions`).
    series : ndarray, optional
        :func:`complex_series` of ``coefficients``, when the caller keeps it from one
        step count to the next (for a long series, whose node values are then formed
        by FFT).
    """
    from ._numerics import grouped_transitions

    n = int(round(math.sqrt(coefficients.shape[1])))
    h = period / n_steps
    nodes = None
    if fft_pays(K, n_steps, n):
        nodes = node_values_fft(complex_series(coefficients, K) if series is None
                                else series, n_steps)
    return grouped_transitions(
        lambda start, stop: expm_taylor(magnus_omegas(
            coefficients, omega, K, h * np.arange(start, stop), h, n,
            None if nodes is None else nodes[:, start:stop]), tol),
        n, n_steps, n_segments, max(1, _CHUNK_BYTES // (8 * n * n)), samples)


def fft_pays(K: int, n_steps: int, n: int, n_nodes: int = 3) -> bool:
    """Evaluate a pass's node values by FFT (:func:`node_values_fft`) when the series is
    long (the direct sum costs 2K + 1 products per node value, the FFT about log2 N)
    and the pass's ``n_nodes`` node values per step fit :data:`FFT_NODE_BYTES`."""
    return long_series(K) and n_nodes * n_steps * n * n * 16 <= FFT_NODE_BYTES


def long_series(K: int) -> bool:
    """A series of more than :data:`FFT_MIN_TERMS` terms (its node values by FFT)."""
    return 2 * K + 1 > FFT_MIN_TERMS
