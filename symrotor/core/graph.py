"""CasADi graph tools: arrange a Function's graph for fast compiled evaluation.

``flat_function(name, inputs, outputs)`` merges the common subexpressions of an MX graph
and expands it to flat SX with the linear solves kept as calls (or, for symmetric
positive-definite matrices, written out as Cholesky solves); ``inline_call`` calls a
Function on MX arguments so that such merging can see through it. Compiling the result
to C and caching it is :mod:`symrotor.core.compile`'s job.

``register_evaluation_kernel(fun, make)`` names a faster, evaluation-only stand-in for
a Function (e.g. an airfoil table's spline, :mod:`symrotor.core.spline_kernel`) that
``flat_function(..., evaluation_kernels=True)`` calls in its place.
"""

from __future__ import annotations

import casadi as ca

from .cholesky import cholesky_solve_function

__all__ = ["flat_function", "inline_call", "register_evaluation_kernel"]

#: Flat SX graphs up to this size get a second common-subexpression pass (its cost
#: grows with the graph: docs/architecture.md, "Measured design choices"; larger graphs
#: come from MX models whose sharing the MX pass before expansion already found).
SX_CSE_MAX_INSTRUCTIONS = 20_000


# Function (by CasADi's identity, its hash) -> [the Function, its stand-in maker, the
# stand-in once made (None: cannot be made)]: the Function is kept so that its identity
# is not reused.
_evaluation_kernels: dict = {}
_NOT_MADE = object()


def register_evaluation_kernel(fun: ca.Function, make) -> None:
    """Let flat graphs built with ``evaluation_kernels=True`` call ``make()`` instead of
    ``fun``: a Function with the same inputs and outputs and the same values to
    round-off, without derivatives (``make()`` runs on first use and may return None:
    ``fun`` stays)."""
    _evaluation_kernels.setdefault(hash(fun), [fun, make, _NOT_MADE])


def _kernel_for(fun: ca.Function):
    entry = _evaluation_kernels.get(hash(fun))
    if entry is None:
        return None
    if entry[2] is _NOT_MADE:
        entry[2] = entry[1]()
    return entry[2]


def _replayed_with_kernels(flat: ca.Function) -> ca.Function:
    """The SX Function ``flat`` rebuilt instruction by instruction, with the calls of
    Functions registered by :func:`register_evaluation_kernel` calling their stand-ins
    (SX has no graph substitution; the replay of an unchanged graph is the same graph)."""
    nodes = flat.instructions_sx()
    kernels = {k: _kernel_for(nodes[k].which_function())
               for k in range(flat.n_instructions()) if flat.instruction_id(k) == ca.OP_CALL}
    if not any(kernels.values()):
        return flat
    sx_in = flat.sx_in()
    work = {}
    out_nz = [[None] * flat.nnz_out(i) for i in range(flat.n_out())]
    for k in range(flat.n_instructions()):
        op = flat.instruction_id(k)
        i_in, i_out = flat.instruction_input(k), flat.instruction_output(k)
        if op == ca.OP_INPUT:
            work[i_out[0]] = sx_in[i_in[0]].nz[i_in[1]]
        elif op == ca.OP_OUTPUT:
            out_nz[i_out[0]][i_out[1]] = work[i_in[0]]
        elif op == ca.OP_CONST:
            work[i_out[0]] = ca.SX(flat.instruction_constant(k))
        elif op == ca.OP_CALL:
            fun = nodes[k].which_function()
            args, start = [], 0
            for j in range(fun.n_in()):
                n = fun.nnz_in(j)
                args.append(ca.SX(fun.sparsity_in(j), ca.vertcat(
                    *[work[i] for i in i_in[start:start + n]])) if n else ca.SX(fun.sparsity_in(j)))
                start += n
            results = (kernels[k] or fun).call(args)
            values = [r.nz[q] for r in results for q in range(r.nnz())]
            for index, value in zip(i_out, values, strict=True):
                if index >= 0:
                    work[index] = value
        else:
            a = [work[i] for i in i_in if i >= 0]
            work[i_out[0]] = ca.SX.binary(op, *a) if len(a) == 2 else ca.SX.unary(op, a[0])
    outputs = []
    for i in range(flat.n_out()):
        out = ca.SX.zeros(flat.sparsity_out(i))
        for q, value in enumerate(out_nz[i]):
            if value is not None:
                out.nz[q] = value
        outputs.append(out)
    return ca.Function(flat.name(), sx_in, outputs)


def _isolate_linear_solves(outputs: list, inputs: list, spd: bool = False) -> list:
    """``outputs`` with every top-level linear solve ``A \\ b`` moved into its own MX
    Function called as one node (``never_inline``): SX has no linear-solver node, so
    this is what lets the rest of the graph be expanded to SX, while the solve keeps
    the model's own solver (same plugin, same numbers). With ``spd`` (every such A is
    symmetric positive definite) each solve becomes a call of the SX Cholesky solve of
    its pattern instead, which the expansion inlines."""
    graph = ca.Function("graph", inputs, outputs)
    solves = [graph.instruction_MX(k) for k in range(graph.n_instructions())
              if graph.instruction_id(k) == ca.OP_SOLVE]
    calls = []
    for i, node in enumerate(solves):
        b, A = node.dep(0), node.dep(1)
        if spd:
            calls.append(cholesky_solve_function(A.sparsity(), b.size2())(A, b))
            continue
        b_sym = ca.MX.sym("b", b.sparsity())
        A_sym = ca.MX.sym("A", A.sparsity())
        body = ca.graph_substitute(node, [b, A], [b_sym, A_sym])
        solve = ca.Function(f"linear_solve{i}", [A_sym, b_sym], [body], {"never_inline": True})
        calls.append(solve(A, b))
    return ca.graph_substitute(outputs, solves, calls) if solves else outputs


def inline_call(fun: ca.Function, args: list) -> list:
    """Call ``fun`` on MX ``args``: an MX Function is inlined (so that common
    subexpression elimination can share its nodes with other calls), an SX Function
    stays one call node (inlining it on MX would make one MX node per SX operation)."""
    if fun.is_a("MXFunction"):
        return fun.call(args, True, False)
    return fun.call(args)


def flat_function(name: str, inputs: list, outputs: list, *,
                  spd_solves: bool = False, evaluation_kernels: bool = False) -> ca.Function:
    """A Function of MX ``inputs`` -> ``outputs`` arranged for fast evaluation.

    Parameters
    ----------
    name : str
    inputs : list of casadi.MX
        Purely symbolic inputs.
    outputs : list of casadi.MX
        Only linear solves at the top level of this graph are isolated; one inside a
        called MX Function keeps that Function as one opaque call. Inline such
        Functions first: ``fun.call(args, True, False)``.
    spd_solves : bool
        Every linear solve's matrix is symmetric positive definite (e.g. a mass matrix,
        ``SymbolicModel.spd_linear_solves``): the solves are written out as symbolic
        Cholesky solves (:func:`symrotor.core.cholesky.cholesky_solve_function`) and
        inlined, instead of kept as calls of the model's QR solver. For graphs that
        are evaluated, not differentiated: the QR node's derivatives reuse its
        factorization, a differentiated symbolic factorization would not.
    evaluation_kernels : bool
        Calls of Functions that have an evaluation kernel
        (:func:`register_evaluation_kernel`) call the kernel instead. Also only for
        graphs that are evaluated: kernels have no derivatives.

    Returns
    -------
    casadi.Function
        An SXFunction when the graph can be flattened, else the MXFunction; compile it
        with :func:`symrotor.core.compile.compiled`.

    Notes
    -----
    Common subexpressions are merged in MX first (so outputs that repeat work already
    done for others, e.g. the model outputs g next to the rates f, cost little), then
    the graph is expanded to one flat SX graph with the linear solves kept as calls:
    no MX call boundaries, copies or sparsity projections are left at run time (the
    default helicopter's rates about a fifth cheaper a call: docs/architecture.md,
    "Measured design choices"; benchmarks/model.py measures it). A
    graph that cannot be expanded (an MX node with no SX form other than a top-level
    linear solve; Functions it calls, even Callbacks, become SX call nodes) stays MX.
    """
    outputs = ca.cse(outputs)
    mx = ca.Function(name, inputs, outputs)
    try:
        flat = ca.Function(name, inputs,
                           _isolate_linear_solves(outputs, inputs, spd_solves)).expand()
    except RuntimeError:
        return mx
    if evaluation_kernels:
        flat = _replayed_with_kernels(flat)
    if flat.n_instructions() <= SX_CSE_MAX_INSTRUCTIONS:
        # SX Functions called on MX stay separate call nodes above (f and g of an SX
        # model repeat each other's work): merge them now that the graph is flat.
        sx_in = flat.sx_in()
        flat = ca.Function(name, sx_in, ca.cse(flat.call(sx_in)))
    return flat
