"""Numerical kernels of :mod:`symrotor.periodic` (private).

- Gauss-Legendre step propagators of x' = A(t) x for a trigonometric-polynomial A(t),
  vectorised over a chunk of steps (one batched linear solve, no Python right-hand
  side), and the segment transition matrices built from them chunk by chunk (memory
  independent of the step count);
- ordered products of step propagators over segments (batched tree reduction);
- eigenvalues of the monodromy matrix from segment transition matrices through the
  block-cyclic lifted eigenproblem (keeps small multipliers that a single product
  over the period would lose to round-off);
- selection of the true exponents among the eigenvalues of the truncated Hill matrix.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

# Bytes allowed for the batched stage matrices of one chunk of steps.
_CHUNK_BYTES = 48 * 2**20


@lru_cache(maxsize=8)
def gauss_legendre_tableau(stages: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Butcher tableau (a, b, c) of the s-stage Gauss-Legendre method (order 2s).

    The collocation conditions sum_j a_ij c_j^(k-1) = c_i^k / k (k = 1..s) define a;
    b are the Gauss weights on [0, 1].
    """
    x, w = np.polynomial.legendre.leggauss(stages)
    c = (x + 1.0) / 2.0
    b = w / 2.0
    powers = np.arange(1, stages + 1)
    vandermonde = c[None, :] ** (powers[:, None] - 1)  # (k, j): c_j^(k-1)
    rhs = c[None, :] ** powers[:, None] / powers[:, None]  # (k, i): c_i^k / k
    a = np.linalg.solve(vandermonde, rhs).T  # (i, j)
    for arr in (a, b, c):
        arr.setflags(write=False)
    return a, b, c


def step_propagators(evaluate_A, t0: float, t1: float, n_steps: int,
                     stages: int) -> np.ndarray:
    """Transition matrices of the ``n_steps`` Gauss-Legendre steps covering [t0, t1].

    Parameters
    ----------
    evaluate_A : callable
        ``evaluate_A(times)`` -> real array (len(times), n, n) [1/s].
    t0, t1 : float [s]
    n_steps : int
    stages : int
        Gauss-Legendre stages s (order 2s).

    Returns
    -------
    ndarray (n_steps, n, n)
        P_k with x(t_{k+1}) = P_k x(t_k).
    """
    h = (t1 - t0) / n_steps
    n = evaluate_A(np.array([t0])).shape[-1]
    out = np.empty((n_steps, n, n))
    chunk = _steps_per_chunk(n, stages)
    for start in range(0, n_steps, chunk):
        stop = min(n_steps, start + chunk)
        out[start:stop] = _gauss_legendre_steps(evaluate_A, t0, h, np.arange(start, stop),
                                                stages, n)
    return out


def _steps_per_chunk(n: int, stages: int) -> int:
    sn = stages * n
    return max(1, int(_CHUNK_BYTES // (8 * sn * (sn + n) * 2)))


def _gauss_legendre_steps(evaluate_A, t0, h, k, stages, n, A_nodes=None) -> np.ndarray:
    """Propagators (len(k), n, n) of the steps [t0 + h k, t0 + h (k + 1)]; ``A_nodes``
    (len(k), stages, n, n): A at their nodes, when already evaluated."""
    a, b, c = gauss_legendre_tableau(stages)
    sn = stages * n
    if A_nodes is None:
        times = t0 + h * (k[:, None] + c[None, :])  # (nk, s)
        A_nodes = evaluate_A(times.ravel()).reshape(k.size, stages, n, n)
    # Stage equations for K_i = x'(t_i): K_i = A_i (x0 + h sum_j a_ij K_j), i.e.
    # (I - h [a_ij A_i]) K = [A_i] x0, solved for x0 = I (all columns at once).
    S = -h * a[None, :, None, :, None] * A_nodes[:, :, :, None, :]  # (nk, i, n, j, n)
    S = S.reshape(k.size, sn, sn) + np.eye(sn)
    K = np.linalg.solve(S, A_nodes.reshape(k.size, sn, n))
    K = K.reshape(k.size, stages, n, n)
    return np.eye(n) + h * np.einsum("i,kirc->krc", b, K)


def gauss_legendre_segments(evaluate_A, period: float, n_steps: int, n_segments: int,
                            stages: int, samples: int | None = None, nodes=None):
    """Transition matrices (n_segments, n, n) of equal segments of [0, period].

    The same steps as :func:`step_propagators` over [0, period], formed and multiplied
    chunk by chunk (:func:`grouped_transitions`), so the memory is that of one chunk
    and the segment matrices, not of all ``n_steps`` propagators. ``samples``: as for
    :func:`grouped_transitions`. ``nodes``: A at every step's nodes, (stages, n_steps,
    n*n), when already evaluated (e.g. by FFT, ``_magnus.node_values_fft``).
    """
    h = period / n_steps
    n = evaluate_A(np.array([0.0])).shape[-1]

    def block(start, stop):
        steps = np.arange(start, stop)
        if nodes is None:
            return _gauss_legendre_steps(evaluate_A, 0.0, h, steps, stages, n)
        given = np.moveaxis(nodes[:, start:stop], 0, 1).reshape(stop - start, stages, n, n)
        return _gauss_legendre_steps(evaluate_A, 0.0, h, steps, stages, n, given)

    return grouped_transitions(block, n, n_steps, n_segments, _steps_per_chunk(n, stages),
                               samples)


def grouped_transitions(step_block, n: int, n_steps: int, n_segments: int, chunk: int,
                        samples: int | None = None):
    """Segment transition matrices from step propagators formed ``chunk`` at a time.

    Parameters
    ----------
    step_block : callable
        ``step_block(start, stop)`` -> propagators (stop - start, n, n) of the steps
        start..stop - 1 of the grid.
    n, n_steps, n_segments : int
        State dimension, steps over the period, segments (a divisor of n_steps).
    chunk : int
        Most steps formed at once (the memory bound).
    samples : int, optional
        Also return the transition matrices of the ``samples`` equal intervals of the
        period (a multiple of n_segments dividing n_steps): the result is then
        (segments, intervals (samples, n, n)); Phi(t_i, 0) is the product of the first
        i of them.
    """
    groups_count = samples if samples is not None else n_segments
    if n_steps % groups_count or groups_count % n_segments:
        raise ValueError(f"n_steps={n_steps}, n_segments={n_segments}, samples={samples}: "
                         "need samples | n_steps and n_segments | samples")
    per_group = n_steps // groups_count
    groups = np.empty((groups_count, n, n))
    # Calls of (nearly) equal length, none above ``chunk``: a short last call (20 + 4
    # steps instead of 12 + 12) is one more array size for the allocator, which then
    # returned the chunks' memory to the system and page-faulted it back (up to 1100
    # faults a call on benchmarks/floquet.py at rtol 1e-6..1e-8, a quarter of the time).
    if per_group < chunk:
        # Short groups: the steps of several whole groups per chunk, each group's
        # product by a tree.
        batch = _even_split(groups_count, max(1, chunk // per_group))
        for g0 in range(0, groups_count, batch):
            g1 = min(groups_count, g0 + batch)
            props = step_block(g0 * per_group, g1 * per_group)
            groups[g0:g1] = ordered_product(props.reshape(g1 - g0, per_group, n, n))
    else:
        length = _even_split(per_group, chunk)
        for g in range(groups_count):
            acc = None
            for start in range(g * per_group, (g + 1) * per_group, length):
                prod = ordered_product(step_block(start, min((g + 1) * per_group,
                                                             start + length)))
                acc = prod if acc is None else prod @ acc
            groups[g] = acc
    if samples is None:
        return groups
    segments = ordered_product(groups.reshape(n_segments, samples // n_segments, n, n))
    # The intervals, not their prefix products: only the returned pass's samples are
    # used, and only applied to the eigenvectors (n x n columns, not n x n matrices).
    return segments, groups


def _even_split(total: int, most: int) -> int:
    """Length of the calls that cover ``total`` items in as few calls of at most
    ``most`` as possible, all of (nearly) equal length."""
    calls = -(-total // most)
    return -(-total // calls)


def ordered_product(mats: np.ndarray) -> np.ndarray:
    """Products P_{q-1} ... P_1 P_0 along axis -3 (later factors on the left).

    ``mats`` has shape (..., q, n, n); the result (..., n, n). Batched pairwise
    (tree) reduction: log2(q) vectorised matrix products.
    """
    while mats.shape[-3] > 1:
        q = mats.shape[-3]
        paired = mats[..., 1:q - q % 2:2, :, :] @ mats[..., 0:q - q % 2:2, :, :]
        if q % 2:
            paired = np.concatenate([paired, mats[..., q - 1:q, :, :]], axis=-3)
        mats = paired
    return mats[..., 0, :, :]


def fold_angle(theta: np.ndarray, snap: float) -> np.ndarray:
    """Angles [rad] folded into (-pi, pi]; within ``snap`` of -pi they become +pi."""
    theta = np.asarray(theta, dtype=float)
    folded = theta - 2.0 * np.pi * np.round(theta / (2.0 * np.pi))
    near_edge = np.abs(np.abs(folded) - np.pi) <= snap
    return np.where(near_edge, np.pi, np.where(folded > np.pi, folded - 2.0 * np.pi, folded))


class LiftedEigen(NamedTuple):
    """Monodromy eigen-data from :func:`lifted_eig`."""

    log_abs: np.ndarray
    angle: np.ndarray
    vectors: np.ndarray
    quality: float
    rel_change: np.ndarray | None
    condition: np.ndarray | None = None
    #: One segment with a perturbation: the eigenvector matrix W (n, n) as LAPACK gave
    #: it and its inverse, the basis of :func:`refined_eig`.
    right: np.ndarray | None = None
    left: np.ndarray | None = None


def lifted_eig(segments: np.ndarray, snap: float,
               perturbation: np.ndarray | tuple | None = None) -> LiftedEigen:
    """Monodromy eigenvalues (as logs) and eigenvectors from segment transition matrices.

    With one segment this is the plain eigenproblem of the product. With m > 1 the
    block-cyclic matrix L (blocks Phi_k below the diagonal, Phi_{m-1} in the corner)
    is used: its eigenvalues are the m-th roots lambda of the multipliers mu, and the
    first block of its eigenvector is the monodromy eigenvector at t = 0. Its
    eigenvalues carry backward errors of order eps * max ||Phi_k|| instead of
    eps * ||prod Phi_k||, so multipliers many orders of magnitude below the largest
    one keep their relative accuracy.

    Parameters
    ----------
    segments : ndarray (m, n, n)
    snap : float [rad]
        Multiplier angles within ``snap`` of -pi are reported as +pi (negative real
        multipliers sit on the edge of the strip, included side).
    perturbation : ndarray (m, n, n) or tuple of them, optional
        A change dPhi_k of the segment matrices (e.g. their estimated error). The
        first-order relative change of each multiplier is returned: with the
        eigenvectors W of L (or of Phi_0 for m = 1), d lambda_i = (W^-1 dL W)_ii and
        |d mu / mu| = m |d lambda / lambda|. A tuple of perturbations gives one row of
        changes per perturbation (one eigendecomposition for all).

    Returns
    -------
    LiftedEigen
        log_abs (n,): ln |mu|; angle (n,): arg mu in (-pi, pi]; vectors (n, n)
        complex: unit-norm eigenvectors (columns); quality: max ||Phi_k||_F /
        min |lambda|, the ratio by which round-off on the largest entries is
        amplified relative to the smallest multiplier; rel_change (n,) or None:
        first-order |d mu / mu| for ``perturbation`` (inf where the eigenvector
        matrix is singular), (k, n) for a tuple of k perturbations; condition (n,) or
        None (with a perturbation): m ||y_i|| ||w_i|| ||L||_F / |lambda_i| with the
        left and right eigenvectors y_i, w_i of L (y_i^T w_i = 1), the bound of
        |d mu_i / mu_i| per unit relative change ||dL||_F / ||L||_F of the segments.
    """
    m, n, _ = segments.shape
    if m == 1:
        L = segments[0]
        lam_all, vec_all = np.linalg.eig(L)
        keep = np.arange(n)
    else:
        L = block_cyclic(segments)
        lam_all, vec_all = np.linalg.eig(L)
        # The m roots of one multiplier are lambda * exp(2 pi j k / m): one per window
        # of width 2 pi / m in arg(lambda). Put the window edge in the middle of the
        # widest empty gap of the multiplier angles so that no root sits on it.
        mu_angle = np.mod(m * np.angle(lam_all), 2.0 * np.pi)
        sorted_angles = np.sort(mu_angle)
        gaps = np.diff(np.concatenate([sorted_angles, sorted_angles[:1] + 2.0 * np.pi]))
        i = int(np.argmax(gaps))
        edge = (sorted_angles[i] + gaps[i] / 2.0) / m  # in lambda-angle units
        rel = np.mod(np.angle(lam_all) - edge, 2.0 * np.pi)
        keep = np.nonzero(rel < 2.0 * np.pi / m)[0]
        if keep.size != n:
            # Clusters overlap (e.g. a defective multiplier): fall back on the n roots of
            # largest |lambda| within each window by sorting on the window index.
            order = np.argsort(rel)
            keep = order[:n]
    lam = lam_all[keep]
    v0 = vec_all[:n, keep]
    tiny = np.finfo(float).tiny
    log_abs = m * np.log(np.maximum(np.abs(lam), tiny))
    angle = fold_angle(m * np.angle(lam), snap)
    if m == 1 and np.isrealobj(segments):
        # LAPACK returns real eigenvalues with an exact zero imaginary part; keep
        # negative real multipliers exactly on the included edge (+pi).
        real_neg = (lam.imag == 0) & (lam.real < 0)
        angle = np.where(real_neg, np.pi, angle)
    norms = np.linalg.norm(v0, axis=0)
    vectors = v0 / np.where(norms > 0, norms, 1.0)
    seg_norm = float(np.max(np.linalg.norm(segments, axis=(1, 2))))
    with np.errstate(over="ignore", divide="ignore"):
        quality = min(seg_norm / max(float(np.min(np.abs(lam))), tiny), 1e300)
    rel_change = condition = rows = None
    if perturbation is not None:
        several = isinstance(perturbation, tuple)
        dLs = [p[0] if m == 1 else block_cyclic(p)
               for p in (perturbation if several else (perturbation,))]
        rel_change, condition, rows = _first_order_change(vec_all, dLs, keep, lam, m)
        condition = condition * float(np.linalg.norm(L))
        if not several:
            rel_change = rel_change[0]
    if m == 1 and rows is not None:
        return LiftedEigen(log_abs, angle, vectors, quality, rel_change, condition,
                           vec_all, rows)
    return LiftedEigen(log_abs, angle, vectors, quality, rel_change, condition)


def refined_eig(matrix: np.ndarray, basis: LiftedEigen, snap: float, perturbation: tuple,
                tol: float) -> LiftedEigen | None:
    """Eigen-data of ``matrix`` (n, n) by perturbation theory from a nearby matrix's.

    ``basis`` is :func:`lifted_eig` of one segment near ``matrix`` (e.g. a coarser pass
    of the same monodromy), with its eigenvector matrix W and inverse Y. In that basis
    B = Y matrix W = D + E (D diagonal, E off-diagonal and small) the eigenvectors are
    e_i + c_i with c_ji = (E_ji + sum_k E_jk c_ki) / (lambda_i - D_j) and
    lambda_i = D_i + sum_k E_ik c_ki, solved by fixed-point iteration (each pass gains
    one order in max |C|; C starts at 0). Accepted when the residual of every
    eigenpair of B, ||B x_i - lambda_i x_i|| / (|lambda_i| ||x_i||), is <= ``tol``
    (B is near diagonal, so its eigenvalues are conditioned ~1 and that is their
    relative error); else None, and the caller runs the eigensolver (close
    eigenvalues, a basis too far away). Real eigenvalues and conjugate pairs of the
    basis (LAPACK's exact structure for a real matrix) are kept exactly.
    ``perturbation``: as in :func:`lifted_eig` (a tuple of one-segment arrays); the
    first-order changes are taken in the basis (their relative error is max |C|).
    """
    W, Y = basis.right, basis.left
    if W is None or Y is None:
        return None
    B = Y @ (matrix @ W)
    d = np.diag(B).copy()
    E = B - np.diag(d)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        C = np.zeros_like(B)
        lam = d
        for _ in range(4):
            denom = lam[None, :] - d[:, None]
            np.fill_diagonal(denom, 1.0)
            C_new = (E + E @ C) / denom
            np.fill_diagonal(C_new, 0.0)
            change = float(np.max(np.abs(C_new - C)))
            C, lam = C_new, d + np.sum(E * C_new.T, axis=1)
            if not math.isfinite(change) or change > 1e-2 or change < 1e-15:
                break
        X = C + np.eye(B.shape[0])
        residual = np.linalg.norm(B @ X - X * lam[None, :], axis=0) \
            / (np.abs(lam) * np.linalg.norm(X, axis=0))
    if not np.all(np.isfinite(residual)) or float(np.max(residual)) > tol:
        return None
    vec = W + W @ C
    real = np.all(W.imag == 0, axis=0)
    lam = np.where(real, lam.real, lam)
    vec[:, real] = vec[:, real].real
    # Conjugate pairs are consecutive (LAPACK): keep them exact.
    second = conjugate_twins(W, ~real[:-1])
    first = second - 1
    lam[second], vec[:, second] = np.conj(lam[first]), vec[:, first].conj()
    tiny = np.finfo(float).tiny
    log_abs = np.log(np.maximum(np.abs(lam), tiny))
    angle = fold_angle(np.angle(lam), snap)
    angle = np.where(real & (lam.real < 0), np.pi, angle)
    norms = np.linalg.norm(vec, axis=0)
    vectors = vec / np.where(norms > 0, norms, 1.0)
    with np.errstate(over="ignore", divide="ignore"):
        quality = min(float(np.linalg.norm(matrix)) / max(float(np.min(np.abs(lam))), tiny),
                      1e300)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rel_change = np.array([np.abs(np.sum((Y @ p[0]) * W.T, axis=1)) / np.abs(lam)
                               for p in perturbation])
        condition = (np.linalg.norm(Y, axis=1) * np.linalg.norm(W, axis=0) / np.abs(lam)
                     * float(np.linalg.norm(matrix)))
    rel_change = np.where(np.isfinite(rel_change), rel_change, np.inf)
    condition = np.where(np.isfinite(condition), condition, np.inf)
    return LiftedEigen(log_abs, angle, vectors, quality, rel_change, condition, W, Y)


def conjugate_twins(vectors: np.ndarray, candidate: np.ndarray) -> np.ndarray:
    """Indices j whose column is the exact conjugate of column j - 1 (pairs disjoint).

    ``candidate`` (n - 1,) bool: which j - 1 may start a pair (e.g. the non-real ones).
    """
    match = candidate & np.all(vectors[:, 1:] == vectors[:, :-1].conj(), axis=0)
    twins, j = [], 0
    for i in np.nonzero(match)[0]:
        if i >= j:  # column i not already the second of a pair
            twins.append(i + 1)
            j = i + 2
    return np.array(twins, dtype=int)


def block_cyclic(segments: np.ndarray) -> np.ndarray:
    """(m n, m n) matrix with Phi_k in block (k+1, k) and Phi_{m-1} in block (0, m-1)."""
    m, n, _ = segments.shape
    L = np.zeros((m * n, m * n), dtype=segments.dtype)
    for k in range(m - 1):
        L[(k + 1) * n:(k + 2) * n, k * n:(k + 1) * n] = segments[k]
    L[0:n, (m - 1) * n:m * n] = segments[m - 1]
    return L


def _first_order_change(vectors: np.ndarray, dLs: list, keep: np.ndarray,
                        lam: np.ndarray, m: int):
    """(m |(W^-1 dL W)_ii| / |lambda_i| per dL (k, n), m ||y_i|| ||w_i|| / |lambda_i|,
    the rows ``keep`` of W^-1 (None if W is singular)).

    For the kept eigenvalues; inf where W is singular or dL not finite.
    """
    W = vectors[:, keep]
    k = len(dLs)
    try:
        # Rows `keep` of W_full^-1 (the left eigenvectors, scaled so that y_i^T w_i = 1):
        # columns `keep` of W_full^-T.
        rows = np.linalg.solve(vectors.T, np.eye(vectors.shape[0])[:, keep]).T  # (n, mn)
    except np.linalg.LinAlgError:
        return np.full((k, keep.size), np.inf), np.full(keep.size, np.inf), None
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.full((k, keep.size), np.inf)
        for j, dL in enumerate(dLs):
            if np.all(np.isfinite(dL)):
                d_lam = np.sum((rows @ dL) * W.T, axis=1)
                out[j] = m * np.abs(d_lam) / np.abs(lam)
        cond = m * np.linalg.norm(rows, axis=1) * np.linalg.norm(W, axis=0) / np.abs(lam)
    return (np.where(np.isfinite(out), out, np.inf),
            np.where(np.isfinite(cond), cond, np.inf), rows)


def hill_select(eigenvalues: np.ndarray, eigenvectors: np.ndarray, n: int, H: int,
                omega: float) -> np.ndarray:
    """Indices of the n true Floquet exponents among the Hill-matrix eigenvalues.

    Each exponent eta appears in the infinite Hill matrix as eta + j k omega for every
    integer k, with the eigenvector shifted by k harmonic blocks. In the truncated
    matrix the copies whose eigenvectors reach the truncation edge are inaccurate
    (the spurious eigenvalues). The eigenvector's weight centroid over the harmonic
    blocks, sum_k k |X_k|^2 / sum_k |X_k|^2, shifts by one per copy, so the copy with
    the centroid nearest 0 is the best resolved one. Candidates are taken in order of
    |centroid|, skipping shifted copies (eigenvalue differing by j k omega, k != 0, and
    eigenvector equal to a block shift) of those already taken.

    Parameters
    ----------
    eigenvalues : ndarray ((2H+1) n,)
    eigenvectors : ndarray ((2H+1) n, (2H+1) n)
    n : int
    H : int
    omega : float [rad/s]

    Returns
    -------
    ndarray (n,) of int
    """
    nb = 2 * H + 1
    blocks = eigenvectors.reshape(nb, n, -1)
    weights = np.sum(np.abs(blocks) ** 2, axis=1)  # (nb, ncols)
    weights = weights / np.sum(weights, axis=0, keepdims=True)
    harmonic = np.arange(-H, H + 1)
    centroid = harmonic @ weights
    order = np.argsort(np.abs(centroid), kind="stable")
    chosen: list[int] = []
    for idx in order:
        if len(chosen) == n:
            break
        if not any(_is_shifted_copy(eigenvalues, blocks, idx, j, omega) for j in chosen):
            chosen.append(int(idx))
    if len(chosen) < n:  # every candidate looked like a copy: take the most central
        rest = [int(i) for i in order if int(i) not in chosen]
        chosen.extend(rest[:n - len(chosen)])
    return np.array(chosen, dtype=int)


def _is_shifted_copy(lam: np.ndarray, blocks: np.ndarray, i: int, j: int,
                     omega: float) -> bool:
    diff = lam[i] - lam[j]
    k = int(np.round(diff.imag / omega))
    if k == 0 or abs(diff - 1j * k * omega) > 1e-3 * omega:
        return False
    vi, vj = blocks[:, :, i], blocks[:, :, j]
    # Eigenvalue eta - j k omega has the eigenvector X'_a = X_{a+k} (a block shift).
    for shift in (k, -k):
        a = np.roll(vj, -shift, axis=0)
        if shift > 0:
            a[-shift:] = 0
        elif shift < 0:
            a[:-shift] = 0
        denom = np.linalg.norm(a) * np.linalg.norm(vi)
        if denom > 0 and abs(np.vdot(a.ravel(), vi.ravel())) / denom > 0.9:
            return True
    return False
