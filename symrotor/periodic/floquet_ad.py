"""Floquet exponents with exact parameter sensitivities (for gradient-based design).

The monodromy matrix of x' = A(t, p) x is computed by a fixed-step fourth-order
Runge-Kutta product together with its parameter sensitivities S_j = dPhi/dp_j,
marched by the same RK4 steps on the variational equations
S_j' = A S_j + (dA/dp_j) Phi. For an explicit fixed-step scheme this is exactly the
forward-mode derivative of the discrete product (internal and external
differentiation coincide), so the gradient is exact for that discretisation; dA/dp
comes from CasADi's AD of the parametric part. Phi and all S_j are stacked side by
side, so a stage is two matrix products (BLAS) whatever the number of parameters.
The exponent derivatives follow from first-order eigenvalue perturbation with left
and right eigenvectors,

    d mu_i / dp = l_i^H (d Phi / dp) r_i / (l_i^H r_i),   eta_i = ln(mu_i) / T.

``A(t, p) = A_fixed(t) + A_param(t, p)``: the fixed part is sampled numerically (any
callable, e.g. ``PeriodicSystem.A``), the parametric part is a CasADi Function
``(t, p) -> matrix``, evaluated with its p-Jacobian at all RK4 nodes in one mapped
call per parameter value.

Eigenvalue derivatives break down where eigenvalues coalesce; for constraints use a
smooth aggregate of the real parts such as :func:`ks_max`
(Kreisselmeier-Steinhauser), whose gradient stays bounded there for complex-conjugate
pairs, which share their real part.

The accuracy of the RK4 product is that of the step: use
``symrotor.periodic.PeriodicSystem.floquet`` for reference values and this module for
gradients (``n_steps`` is chosen so that h * max rho(A) <= ``step_factor``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse

from symrotor.core.numpy_call import NumpyCall
from symrotor.core.results import ResultIO

from ._numerics import conjugate_twins, fold_angle, ordered_product

# Bytes of the stacked per-step arrays formed at once (P_k, Q_k and their factors).
_CHUNK_BYTES = 2**24


@dataclass(frozen=True)
class FloquetSensitivity(ResultIO):
    """Floquet exponents of x' = A(t, p) x and their derivatives with respect to p.

    Attributes
    ----------
    exponents : ndarray, complex, shape (n,) [1/s]
        Sorted by decreasing real part; imaginary parts in (-w/2, w/2], w = 2 pi / T.
    gradients : ndarray, complex, shape (n, n_p) [1/s per unit parameter]
        d exponents / d p (row i belongs to exponent i).
    multipliers : ndarray, complex, shape (n,)
    vectors : ndarray, complex, shape (n, n)
        Right eigenvectors of the monodromy matrix (columns), unit 2-norm.
    period : float [s]
    parameters : ndarray, shape (n_p,)
    n_steps : int
        RK4 steps used over the period.
    """

    exponents: np.ndarray
    gradients: np.ndarray
    multipliers: np.ndarray
    vectors: np.ndarray
    period: float
    parameters: np.ndarray
    n_steps: int

    @property
    def real_gradients(self) -> np.ndarray:
        """d Re(eta) / dp, shape (n, n_p) [1/s per unit parameter]."""
        return self.gradients.real


def _exponents(mu: np.ndarray, period: float) -> np.ndarray:
    """Exponents ln(mu)/T with imaginary parts in (-w/2, w/2] (as symrotor.periodic)."""
    # A very stable mode can underflow to a zero multiplier: keep its log finite.
    mag = np.maximum(np.abs(mu), np.finfo(float).tiny)
    return (np.log(mag) + 1j * fold_angle(np.angle(mu), 1e-12)) / period


class ParametricMonodromy:
    """Monodromy matrix of x' = (A_fixed(t) + A_param(t, p)) x and its Jacobian in p.

    Parameters
    ----------
    a_fixed : callable
        ``a_fixed(t) -> (n, n)`` numpy array [1/s]; sampled once at the RK4 stage times.
    a_param : casadi.Function
        ``(t, p) -> (n, n)`` parametric part [1/s], or ``(t, p, d) -> (n, n)`` with
        time-varying numeric data d(t) given by ``data``.
    period : float [s]
    n_steps : int, optional
        RK4 steps over the period; default from ``step_factor``.
    step_factor : float
        Target h * max_t rho(A(t, p0)) (spectral radius) used to choose ``n_steps`` when
        it is not given.
    p_reference : array_like, optional
        Parameters used to size the step when ``n_steps`` is None.
    data : callable, optional
        ``data(t) -> 1-D array`` of numeric data entering ``a_param`` as its third
        input (sampled at the stage times like ``a_fixed``).
    inner : casadi.Function, optional
        ``p -> q``: a time-independent map evaluated once per parameter value, with
        ``a_param`` taking q instead of p (e.g. an HHC gain K(Q, R) that every node
        would otherwise recompute); dA/dp = dA/dq dq/dp by the chain rule.
    """

    def __init__(self, a_fixed: Callable[[float], np.ndarray], a_param: ca.Function,
                 period: float, *, n_steps: int | None = None, step_factor: float = 0.05,
                 p_reference=None, data: Callable[[float], np.ndarray] | None = None,
                 inner: ca.Function | None = None):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period}")
        n_in = 3 if data is not None else 2
        if a_param.n_in() != n_in or a_param.numel_in(0) != 1:
            raise ValueError("a_param must be a casadi.Function (t, p) -> A_param, or "
                             "(t, p, d) -> A_param when data is given")
        self.n_d = a_param.numel_in(2) if data is not None else 0
        self._data = data
        if data is not None and np.asarray(data(0.0)).size != self.n_d:
            raise ValueError(f"data(t) must return {self.n_d} values (a_param's third input)")
        self.period = float(period)
        self.n = a_param.size1_out(0)
        self.n_q = a_param.numel_in(1)  # the parameters a_param takes
        if inner is not None and (inner.n_in() != 1 or inner.numel_out(0) != self.n_q):
            raise ValueError(f"inner must be a casadi.Function p -> q with {self.n_q} outputs "
                             "(a_param's second input)")
        self.n_p = inner.numel_in(0) if inner is not None else self.n_q
        self._inner = None
        if inner is not None:
            p_in = ca.SX.sym("p", self.n_p)
            q_out = inner(p_in)
            self._inner = NumpyCall(ca.Function("inner", [p_in], [
                q_out, ca.densify(ca.jacobian(q_out, p_in))]))
        self.a_param = a_param
        probe = np.asarray(a_fixed(0.0), dtype=float)
        if probe.shape != (self.n, self.n):
            raise ValueError(f"a_fixed(t) must return a ({self.n}, {self.n}) array, got "
                             f"{probe.shape}")
        if n_steps is None:
            p0 = np.zeros(self.n_p) if p_reference is None else np.asarray(p_reference, float)
            ts = np.linspace(0, self.period, 16, endpoint=False)
            # The step is set by the spectral radius (the time scales of the modes),
            # not by the norm, which badly scaled states inflate.
            radius = max(np.abs(np.linalg.eigvals(np.asarray(a_fixed(t)) +
                                                  np.asarray(self._param(t, p0)))).max()
                         for t in ts)
            n_steps = int(np.ceil(self.period * max(radius, 1e-12) / step_factor))
            n_steps = max(n_steps, 16)
        if int(n_steps) < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        self.n_steps = int(n_steps)
        h = self.period / self.n_steps
        self._h = h
        t0 = np.arange(self.n_steps) * h
        # RK4 node times, node-major per step: (t_k, t_k + h/2, t_k + h) for each k
        self._nodes = np.stack([t0, t0 + h / 2, t0 + h], axis=1).reshape(-1)
        # fixed part at the nodes (n_steps, 3, n, n), sampled once
        self._fixed = np.stack([np.asarray(a_fixed(t), dtype=float)
                                for t in self._nodes]).reshape(self.n_steps, 3, self.n, self.n)
        self._node_data = self._sample_data(self._nodes)
        t_s, p_s = ca.SX.sym("t"), ca.SX.sym("q", self.n_q)
        d_s = ca.SX.sym("d", max(self.n_d, 1))
        a_sym = self.a_param(*([t_s, p_s] if self._data is None else [t_s, p_s, d_s]))
        # Only the entries of A_param that depend on p enter the sensitivities (for an
        # HHC loop: the compensator's rows): keep the dense block rows R x columns C.
        depends = np.array(ca.jacobian(ca.vec(a_sym), p_s).sparsity().get_triplet()[0],
                           dtype=int)
        self._rows = np.unique(depends % self.n)
        self._cols = np.unique(depends // self.n)
        block = a_sym[self._rows.tolist(), self._cols.tolist()] if depends.size else ca.SX(0, 0)
        m = self._nodes.size
        self._value_nodes = NumpyCall(ca.Function(
            "a_param", [t_s, p_s, d_s], [ca.densify(ca.vec(a_sym))]).map(m))
        self._jac_nodes = NumpyCall(ca.Function(
            "a_param_jac", [t_s, p_s, d_s],
            [ca.densify(ca.jacobian(ca.vec(block), p_s))]).map(m))
        for call in (self._value_nodes, self._jac_nodes):
            call.args[0][...] = self._nodes[None, :]
            call.args[2][...] = self._node_data
        self._block_sym = (t_s, p_s, d_s, ca.vec(block))
        self._vjp_calls: dict[int, NumpyCall] = {}
        # A_param linear in q (dA/dq independent of q, as for an HHC gain): dA/dq at
        # the nodes once, as a sparse (nodes |R| |C|, n_q) matrix for the adjoint.
        self._jac_all = None
        if depends.size and not ca.depends_on(ca.jacobian(ca.vec(block), p_s), p_s):
            nrc = self._rows.size * self._cols.size
            da = self._jac_nodes(None, np.zeros((self.n_q, 1)))[0]  # (nrc, n_q m)
            # Stored (nodes |R| |C|, n_q) row-wise; its transpose (column-wise) is the
            # fast layout for J^T seeds (scipy's row-wise product with a wide matrix of
            # few rows is 10x slower).
            self._jac_all = scipy.sparse.csr_matrix(
                da.reshape(nrc, m, self.n_q).transpose(1, 0, 2).reshape(m * nrc, self.n_q))
        self._factor = self._left_factor()

    def _left_factor(self) -> np.ndarray | None:
        """M (nodes, n_q / |R|, |C|) if A_param[R, C](t, q) = L M(t) + const, else None.

        L = reshape(q, |R|, n_q / |R|) column-major: q is vec of a time-independent
        left factor (an HHC gain K(Q, R) times the demodulation and output matrices
        M(t)). Then u^T (dA/dq) x at a node is vec(u[R] (M x[C])^T): the adjoint
        contracts through M (|R| + |C| products per entry of L) instead of through the
        stored dA/dq (|R| |C| per entry). Detected exactly on the stored dA/dq: every
        nonzero d A[r, c] / d L[r', l] has r' = r and the value M[l, c] of row r = 0.
        """
        jac, nr, nc = self._jac_all, self._rows.size, self._cols.size
        if jac is None or self.n_q % nr:
            return None
        n_l, m = self.n_q // nr, self._nodes.size
        coo = jac.tocoo()
        node, rc = np.divmod(coo.row, nr * nc)
        c, r = np.divmod(rc, nr)
        l, r_q = np.divmod(coo.col, nr)
        if np.any(r_q != r):
            return None
        factor = np.zeros((m, n_l, nc))
        first = r == 0
        factor[node[first], l[first], c[first]] = coo.data[first]
        # every row r repeats row 0's coefficients, with round-off of the AD at most
        same = np.abs(coo.data - factor[node, l, c]) <= 1e-13 * np.abs(coo.data).max()
        if not (np.all(same) and coo.nnz == nr * np.count_nonzero(factor)):
            return None
        return factor.reshape(self.n_steps, 3, n_l, nc)

    def _vjp_nodes(self, q: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        """sum over nodes of (d vec A_param[R, C] / dq)^T seeds_node: (n_q, k).

        ``seeds``: (nodes, |R| |C|, k), real or complex, column-major vec of the
        R x C block per node.
        Reverse mode (CasADi's jtimes) at every node: no dense dA/dq is formed.
        """
        if np.iscomplexobj(seeds):  # (re, im) pairs as real columns (a view)
            m, nrc, k = seeds.shape
            pairs = np.ascontiguousarray(seeds).view(float).reshape(m, nrc, 2 * k)
            return np.ascontiguousarray(self._vjp_nodes(q, pairs)).view(complex)
        m, nrc, k = seeds.shape
        if self._jac_all is not None:
            return np.asarray(self._jac_all.T @ seeds.reshape(m * nrc, k))
        call = self._vjp_calls.get(k)
        if call is None:
            t_s, q_s, d_s, vec_block = self._block_sym
            w_s = ca.SX.sym("w", nrc, k)
            call = NumpyCall(ca.Function("a_param_vjp", [t_s, q_s, d_s, w_s], [
                ca.densify(ca.jtimes(vec_block, q_s, w_s, True))]).map(m))
            call.args[0][...] = self._nodes[None, :]
            call.args[2][...] = self._node_data
            self._vjp_calls[k] = call
        out = call(None, q[:, None], None, seeds.transpose(1, 0, 2).reshape(nrc, m * k))[0]
        return out.reshape(self.n_q, m, k).sum(axis=1)

    def inner_values(self, p) -> np.ndarray:
        """q = inner(p), the argument ``a_param`` takes (p itself without an inner map)."""
        return self._inner_values(np.asarray(p, dtype=float).reshape(-1))[0]

    def _inner_values(self, p: np.ndarray):
        """(q, dq/dp (n_q, n_p) or None) of the parameters p."""
        if self._inner is None:
            return p, None
        q, jac = self._inner(p[:, None])
        return np.array(q).reshape(-1), np.array(jac).reshape(self.n_q, self.n_p)

    def _param_nodes(self, p: np.ndarray) -> np.ndarray:
        """A_param at the nodes, (n_steps, 3, n, n)."""
        m, n = self._nodes.size, self.n
        p = self._inner_values(p)[0]
        # column k of the mapped output is vec(A) at node k (column-major: (r, c) at r + n c)
        # times and data were set once; p is broadcast to every node
        a = self._value_nodes(None, p[:, None])[0].T.reshape(m, n, n)
        return a.transpose(0, 2, 1).reshape(self.n_steps, 3, n, n)

    def _param_jacobian_nodes(self, p: np.ndarray) -> np.ndarray:
        """d A_param[R, C] / dp at the nodes, (n_steps, 3, n_p, |R|, |C|)."""
        m, nr, nc = self._nodes.size, self._rows.size, self._cols.size
        q, dq = self._inner_values(p)
        da = self._jac_nodes(None, q[:, None])[0]  # (nr nc, n_q m)
        da = da.reshape(nc, nr, m, self.n_q).transpose(2, 3, 1, 0)  # vec is column-major
        if dq is not None:  # chain rule: d/dp = d/dq dq/dp, over all nodes and entries
            da = (da.reshape(m, self.n_q, nr * nc).transpose(0, 2, 1) @ dq).transpose(0, 2, 1)
        return da.reshape(self.n_steps, 3, self.n_p, nr, nc)

    def _march(self, p: np.ndarray, with_sensitivity: bool):
        """RK4 product of Phi, and of its sensitivities S_j = dPhi/dp_j.

        For the linear system the RK4 step is a matrix, Phi_{k+1} = P_k Phi_k, and on
        the variational equations S_{k+1} = P_k S_k + Q_k Phi_k with Q_k = dP_k/dp (the
        same step applied to [[A, 0], [dA, A]]). P_k and Q_k are formed for all steps
        at once (stacked products, in chunks of steps) and multiplied by a pairwise
        (tree) reduction, so no Python loop runs per step.
        """
        n, n_p = self.n, self.n_p
        A = self._fixed + self._param_nodes(p)
        sens = with_sensitivity and self._rows.size > 0
        da = self._param_jacobian_nodes(p) if sens else None
        chunk = max(1, _CHUNK_BYTES // (8 * n * n * (n_p + 1) * 4))
        phi = np.eye(n)
        S = np.zeros((n_p, n, n))
        for start in range(0, self.n_steps, chunk):
            stop = min(self.n_steps, start + chunk)
            P, Q = self._step_matrices(A[start:stop], None if da is None else da[start:stop])
            if Q is None:
                phi = ordered_product(P) @ phi
                continue
            P, Q = _ordered_sensitivity_product(P, Q)
            S = P @ S + Q @ phi
            phi = P @ phi
        if not with_sensitivity:
            return phi, None
        return phi, S.transpose(1, 2, 0)

    def _step_matrices(self, A: np.ndarray, da: np.ndarray | None):
        """RK4 step matrices P (m, n, n) of x' = A x and their p-derivatives Q (m, n_p, n, n).

        ``A``: (m, 3, n, n) at t_k, t_k + h/2, t_k + h; ``da``: (m, 3, n_p, |R|, |C|).
        """
        h, eye = self._h, np.eye(self.n)
        A0, Am, A1 = A[:, 0], A[:, 1], A[:, 2]
        F1 = eye + (h / 2) * A0
        E2 = Am @ F1
        F2 = eye + (h / 2) * E2
        E3 = Am @ F2
        F3 = eye + h * E3
        E4 = A1 @ F3
        P = eye + (h / 6) * (A0 + 2 * E2 + 2 * E3 + E4)
        if da is None:
            return P, None
        rows, cols = self._rows, self._cols

        def embed_times(d, F):
            """dA (rows R, columns C) @ F, as full (m, n_p, n, n) matrices."""
            out = np.zeros((d.shape[0], self.n_p, self.n, self.n))
            out[:, :, rows, :] = d @ F[:, None, cols, :]
            return out

        dE1 = np.zeros((A.shape[0], self.n_p, self.n, self.n))
        dE1[:, :, rows[:, None], cols[None, :]] = da[:, 0]
        dE2 = embed_times(da[:, 1], F1) + (h / 2) * (Am[:, None] @ dE1)
        dE3 = embed_times(da[:, 1], F2) + (h / 2) * (Am[:, None] @ dE2)
        dE4 = embed_times(da[:, 2], F3) + h * (A1[:, None] @ dE3)
        return P, (h / 6) * (dE1 + 2 * dE2 + 2 * dE3 + dE4)

    def _param(self, t, p):
        p = self._inner_values(np.asarray(p, float).reshape(-1))[0]
        args = (t, p) if self._data is None else (t, p, np.asarray(self._data(t), float))
        return self.a_param(*args)

    def _sample_data(self, ts):
        if self._data is None:
            return np.zeros((1, len(ts)))
        return np.column_stack([np.asarray(self._data(t), dtype=float).reshape(-1)
                                for t in ts])

    def _checked(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1)
        if p.size != self.n_p:
            raise ValueError(f"p has {p.size} entries, expected {self.n_p}")
        return p

    def evaluate(self, p) -> tuple[np.ndarray, np.ndarray]:
        """Return (Phi(T), dPhi/dp) with dPhi/dp of shape (n, n, n_p)."""
        return self._march(self._checked(p), with_sensitivity=True)

    def monodromy(self, p) -> np.ndarray:
        """Phi(T) alone (no derivative), e.g. for finite-difference baselines."""
        return self._march(self._checked(p), with_sensitivity=False)[0]

    def exponents(self, p) -> np.ndarray:
        """Exponents at p (sorted by decreasing real part), without gradients."""
        eta = _exponents(np.linalg.eigvals(self.monodromy(p)), self.period)
        return eta[np.lexsort((-eta.imag, -eta.real))]

    def step_products(self, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A at the nodes (n_steps, 3, n, n), step matrices P_k (n_steps, n, n), Phi(T)).

        Phi(T) is the same tree product of the same P_k as :meth:`monodromy`.
        """
        p = self._checked(p)
        A = self._fixed + self._param_nodes(p)
        P = np.empty((self.n_steps, self.n, self.n))
        chunk = max(1, _CHUNK_BYTES // (8 * self.n * self.n * 8))
        for start in range(0, self.n_steps, chunk):
            P[start:start + chunk] = self._step_matrices(A[start:start + chunk], None)[0]
        return A, P, ordered_product(P)

    def adjoint_sensitivity(self, p, select=None) -> FloquetSensitivity:
        """Exponents, and exact gradients of selected ones by eigenvector propagation.

        The same derivative of the same RK4 product as :meth:`sensitivity` (forward
        mode), computed in reverse: with right and left eigenvectors r_i, l_i of Phi,

            d mu_i / dp = sum_k u_{k+1}^T (dP_k / dp) x_k / (l_i^H r_i),

        x_k = P_{k-1} ... P_0 r_i marched forward, u_{k+1} = P_{k+1}^T ... P_{N-1}^T
        conj(l_i) backward, and u^T (dP_k/dp) x the reverse-mode (vector-Jacobian)
        product of one RK4 step through its stages, contracted with dA/dp at the
        nodes. The work is n_selected vector marches instead of n_p matrix ones (one
        per conjugate pair: the other member's gradient is its conjugate), contracted
        through M(t) when A_param[R, C] = L(q) M(t) (see ``_left_factor``).

        Parameters
        ----------
        p : array_like (n_p,)
        select : callable, optional
            ``select(exponents, vectors) -> bool mask`` (sorted order, as in the
            result) of the exponents whose gradients are wanted; default all.

        Returns
        -------
        FloquetSensitivity
            Rows of ``gradients`` not selected are NaN.
        """
        p = self._checked(p)
        A, P, phi = self.step_products(p)
        mu, left, right = scipy.linalg.eig(phi, left=True, right=True)
        eta = _exponents(mu, self.period)
        order = np.lexsort((-eta.imag, -eta.real))
        mu, left, right, eta = mu[order], left[:, order], right[:, order], eta[order]
        right = right / np.linalg.norm(right, axis=0)
        mask = np.ones(self.n, bool) if select is None else np.asarray(
            select(eta, right), dtype=bool)
        grads = np.full((self.n, self.n_p), np.nan, dtype=complex)
        idx, partner = _conjugate_pairs(mu, right, mask)
        if idx.size:
            if self._rows.size == 0:
                grads[idx] = 0.0
            else:
                r, l = right[:, idx], left[:, idx]
                u_end = l.conj() / np.sum(l.conj() * r, axis=0)  # u^T r = 1
                q, dq = self._inner_values(p)
                dmu = self._adjoint_products(A, P, r, u_end, q)  # d mu / dq
                if dq is not None:
                    dmu = dmu @ dq
                safe = np.where(np.abs(mu[idx]) < np.finfo(float).tiny,
                                np.finfo(float).tiny, mu[idx])
                grads[idx] = dmu / (safe[:, None] * self.period)
        # the conjugate member of a pair (same real matrix, real p): the conjugate gradient
        grads[partner[:, 1]] = grads[partner[:, 0]].conj()
        grads[~mask] = np.nan  # a member marched for its selected conjugate only
        return FloquetSensitivity(exponents=eta, gradients=grads, multipliers=mu,
                                  vectors=right, period=self.period,
                                  parameters=np.asarray(p, float), n_steps=self.n_steps)

    def _adjoint_products(self, A, P, x0, u_end, q) -> np.ndarray:
        """sum_k u_{k+1}^T (dP_k/dq) x_k for every column pair of x0, u_end: (s, n_q)."""
        N, s = self.n_steps, x0.shape[1]
        # Forward march of the columns x, backward march of the rows u^T (so that the
        # adjoint stages below are contiguous row-times-matrix products, not products
        # with transposed views), real arithmetic on [Re | Im] stacked.
        X = np.empty((N + 1, self.n, 2 * s))
        X[0] = np.hstack([x0.real, x0.imag])
        for k in range(N):
            np.matmul(P[k], X[k], out=X[k + 1])
        U = np.empty((N + 1, 2 * s, self.n))
        U[N] = np.vstack([u_end.real.T, u_end.imag.T])
        for k in range(N - 1, -1, -1):
            np.matmul(U[k + 1], P[k], out=U[k])
        x, u = X[:N], U[1:]
        # The RK4 step's stages (forward) and their adjoints (backward) at every step.
        h = self._h
        A0, Am, A1 = A[:, 0], A[:, 1], A[:, 2]
        s2 = x + (h / 2) * (A0 @ x)
        s3 = x + (h / 2) * (Am @ s2)
        s4 = x + h * (Am @ s3)
        bar4 = (h / 6) * u
        bar3 = (h / 3) * u + h * (bar4 @ A1)
        bar2 = (h / 3) * u + (h / 2) * (bar3 @ Am)
        bar1 = (h / 6) * u + (h / 2) * (bar2 @ Am)
        # u^T dP x = bar1^T dA_0 x + bar2^T dA_m s2 + bar3^T dA_m s3 + bar4^T dA_1 s4,
        # dA/dq nonzero only on the block rows R x columns C.
        pairs = ((bar1, x, 0), (bar2, s2, 1), (bar3, s3, 1), (bar4, s4, 2))
        rows, cols = self._rows, self._cols
        if self._factor is not None:
            return self._factored_products(pairs, s)

        def part(a, index):
            return a[:, index, :s] + 1j * a[:, index, s:]

        def part_rows(a, index):
            return (a[:, :s, index] + 1j * a[:, s:, index]).transpose(0, 2, 1)

        # the seeds of the nodes are the outer products v[C] b[R]^T (vec column-major:
        # c |R| + r), complex
        seeds = np.zeros((N, 3, cols.size, rows.size, s), dtype=complex)
        for b, v, node in pairs:
            seeds[:, node] += part(v, cols)[:, :, None] * part_rows(b, rows)[:, None]
        return self._vjp_nodes(q, seeds.reshape(3 * N, cols.size * rows.size, s)).T

    def _factored_products(self, pairs, s: int) -> np.ndarray:
        """The adjoint's contraction for A_param[R, C] = L M(t) (see _left_factor).

        d/dL of sum_nodes b^T L M v = sum_nodes b[R] (M v[C])^T, for the (b rows
        (N, 2s, n), v columns (N, n, 2s), stage) pairs; returns (s, n_q), vec L
        column-major.
        """
        rows, cols = self._rows, self._cols
        b_all, mv_all = [], []
        for b, v, node in pairs:
            mv = self._factor[:, node] @ v[:, cols, :]  # (N, n_l, 2s), real
            b_all.append(b[:, :s, rows] + 1j * b[:, s:, rows])  # (N, s, |R|)
            mv_all.append(mv[:, :, :s] + 1j * mv[:, :, s:])  # (N, n_l, s)
        b_all = np.concatenate(b_all).transpose(1, 2, 0)  # (s, |R|, 4N)
        mv_all = np.concatenate(mv_all).transpose(2, 0, 1)  # (s, 4N, n_l)
        grad = np.ascontiguousarray(b_all) @ np.ascontiguousarray(mv_all)  # (s, |R|, n_l)
        return grad.transpose(0, 2, 1).reshape(s, self.n_q)

    def sensitivity(self, p) -> FloquetSensitivity:
        """Exponents and their exact gradients at parameters p."""
        phi, dphi = self.evaluate(p)
        mu, left, right = scipy.linalg.eig(phi, left=True, right=True)
        eta = _exponents(mu, self.period)
        mu = np.where(np.abs(mu) < np.finfo(float).tiny, np.finfo(float).tiny, mu)
        grads = np.empty((self.n, self.n_p), dtype=complex)
        for i in range(self.n):
            l, r = left[:, i], right[:, i]
            denom = np.vdot(l, r)
            dmu = np.einsum("a,abk,b->k", l.conj(), dphi, r) / denom
            grads[i] = dmu / (mu[i] * self.period)
        order = np.lexsort((-eta.imag, -eta.real))
        right = right / np.linalg.norm(right, axis=0)
        return FloquetSensitivity(exponents=eta[order], gradients=grads[order],
                                  multipliers=mu[order], vectors=right[:, order],
                                  period=self.period, parameters=np.asarray(p, float),
                                  n_steps=self.n_steps)


class SampledMonodromy(ParametricMonodromy):
    """Monodromy of x' = A(t) x and its derivatives when A and dA/dp are known functions.

    For systems whose dependence on p is not a CasADi expression one can differentiate,
    e.g. a linear model of a trimmed orbit, whose A(t) moves with p directly and
    through the orbit: ``a(t)`` gives A at the nominal p and ``da(t)`` its exact
    derivatives (n_p, n, n); both are sampled once at the RK4 nodes. The sensitivities
    (:meth:`sensitivity`) are those of the nominal p; the same marching and eigenvalue
    perturbation as :class:`ParametricMonodromy`.

    Parameters
    ----------
    a : callable
        ``a(t) -> (n, n)`` [1/s].
    da : callable
        ``da(t) -> (n_p, n, n)`` [1/s per unit parameter].
    period : float [s]
    parameters : array_like, shape (n_p,)
        The nominal p (recorded in the result).
    n_steps : int, optional
        RK4 steps; default from ``step_factor`` (h * max_t rho(A(t)) <= step_factor).
    step_factor : float
    """

    def __init__(self, a: Callable[[float], np.ndarray], da: Callable[[float], np.ndarray],
                 period: float, parameters, *, n_steps: int | None = None,
                 step_factor: float = 0.05):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period}")
        self.period = float(period)
        self._nominal = np.asarray(parameters, dtype=float).reshape(-1)
        probe, dprobe = np.asarray(a(0.0), dtype=float), np.asarray(da(0.0), dtype=float)
        self.n, self.n_p = probe.shape[0], self._nominal.size
        if probe.shape != (self.n, self.n) or dprobe.shape != (self.n_p, self.n, self.n):
            raise ValueError(f"a(t) must be ({self.n}, {self.n}) and da(t) "
                             f"({self.n_p}, {self.n}, {self.n}), got {probe.shape} and "
                             f"{dprobe.shape}")
        if n_steps is None:
            ts = np.linspace(0, self.period, 16, endpoint=False)
            radius = max(np.abs(np.linalg.eigvals(np.asarray(a(t)))).max() for t in ts)
            n_steps = max(16, int(np.ceil(self.period * max(radius, 1e-12) / step_factor)))
        if int(n_steps) < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        self.n_steps = int(n_steps)
        self._h = self.period / self.n_steps
        t0 = np.arange(self.n_steps) * self._h
        nodes = np.stack([t0, t0 + self._h / 2, t0 + self._h], axis=1).reshape(-1)
        shape = (self.n_steps, 3)
        self._fixed = np.stack([np.asarray(a(t), float) for t in nodes]).reshape(
            *shape, self.n, self.n)
        self._derivative = np.stack([np.asarray(da(t), float) for t in nodes]).reshape(
            *shape, self.n_p, self.n, self.n)
        self._rows = self._cols = np.arange(self.n)

    def _param_nodes(self, p: np.ndarray) -> np.ndarray:
        return np.zeros_like(self._fixed)

    def _param_jacobian_nodes(self, p: np.ndarray) -> np.ndarray:
        return self._derivative

    def _checked(self, p) -> np.ndarray:
        p = self._nominal if p is None else super()._checked(p)
        if not np.array_equal(p, self._nominal):
            raise ValueError("a SampledMonodromy is known at its nominal parameters only")
        return p

    def sensitivity(self, p=None) -> FloquetSensitivity:
        """Exponents and their exact gradients at the nominal parameters."""
        return super().sensitivity(self._nominal if p is None else p)


def _conjugate_pairs(mu: np.ndarray, vectors: np.ndarray, mask: np.ndarray):
    """(indices to march, (k, 2) array of [computed, conjugate] indices) for ``mask``.

    LAPACK returns the eigenpairs of a real matrix as exact conjugates, the Im > 0
    member first (:func:`conjugate_twins`): for a selected Im < 0 member the gradient is
    the conjugate of its twin's, so only the twin is marched. Anything not an exact
    conjugate is marched itself.
    """
    second = conjugate_twins(vectors, (mu[1:] == mu[:-1].conj()) & (mu[:-1].imag > 0))
    second = second[mask[second]]
    first = second - 1
    march = mask.copy()
    march[first], march[second] = True, False
    return np.flatnonzero(march), np.stack([first, second], axis=1)


def _ordered_sensitivity_product(P: np.ndarray, Q: np.ndarray):
    """Product of the steps (P_k, Q_k), k = 0..m-1, applied in order.

    A step maps (Phi, S) to (P Phi, P S + Q Phi); two steps compose as
    (P2 P1, Q2 P1 + P2 Q1). ``P``: (m, n, n), ``Q``: (m, n_p, n, n); returns the
    composite (n, n), (n_p, n, n). Batched pairwise reduction: log2(m) stacked products.
    """
    while P.shape[0] > 1:
        m = P.shape[0]
        even, odd = slice(0, m - m % 2, 2), slice(1, m - m % 2, 2)
        P1, P2, Q1, Q2 = P[even], P[odd], Q[even], Q[odd]
        P_next = P2 @ P1
        Q_next = Q2 @ P1[:, None] + P2[:, None] @ Q1
        if m % 2:
            P_next = np.concatenate([P_next, P[-1:]])
            Q_next = np.concatenate([Q_next, Q[-1:]])
        P, Q = P_next, Q_next
    return P[0], Q[0]


def ks_max(values, gradients=None, rho: float = 50.0):
    """Kreisselmeier-Steinhauser smooth maximum and its gradient.

    KS(v) = max(v) + ln(sum exp(rho (v - max v))) / rho, an upper bound of max(v)
    within ln(len(v)) / rho.

    Parameters
    ----------
    values : array_like, shape (n,)
    gradients : array_like, shape (n, n_p), optional
    rho : float [1/(unit of values)]
        Sharpness; larger is closer to the max and less smooth.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("ks_max needs at least one value")
    if rho <= 0:
        raise ValueError(f"rho must be > 0, got {rho}")
    vmax = v.max()
    e = np.exp(rho * (v - vmax))
    ks = vmax + np.log(e.sum()) / rho
    if gradients is None:
        return ks
    w = e / e.sum()
    return ks, w @ np.asarray(gradients, dtype=float)
