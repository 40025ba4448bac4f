"""CasADi graph tools: arrange a Function's graph for fast compiled evaluation.

``flat_function(name, inputs, outputs)`` merges the common subexpressions of an MX graph
and expands it to flat SX with the linear solves kept as calls (or, for symmetric
positive-definite matrices, written out as Cholesky solves); ``inline_call`` calls a
Function on MX arguments so that such merging can see through it. Compiling the result
to C and caching it is :mod:`symrotor.core.compile`'s job.
"""

from __future__ import annotations

import casadi as ca

from .cholesky import cholesky_solve_function

__all__ = ["flat_function", "inline_call"]

#: Flat SX graphs up to this size get a second common-subexpression pass (it takes
#: about 1 s per 60k instructions; larger graphs come from MX models whose sharing
#: the MX pass before expansion already found).
SX_CSE_MAX_INSTRUCTIONS = 20_000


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
                  spd_solves: bool = False) -> ca.Function:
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
    default helicopter's rates: 18.7 instead of 23.5 us per call, benchmarks/model.py). A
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
    if flat.n_instructions() <= SX_CSE_MAX_INSTRUCTIONS:
        # SX Functions called on MX stay separate call nodes above (f and g of an SX
        # model repeat each other's work): merge them now that the graph is flat.
        sx_in = flat.sx_in()
        flat = ca.Function(name, sx_in, ca.cse(flat.call(sx_in)))
    return flat
