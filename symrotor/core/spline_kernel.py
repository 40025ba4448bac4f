"""A C kernel for evaluating a two-dimensional tensor-product B-spline (straight-line C).

CasADi's own B-spline node (``casadi.Function.bspline``) evaluates the basis functions
by the Cox-de Boor recursion at every call: on a quintic-by-cubic spline about 110
divisions by knot differences, in generic loops over the dimensions and degrees. It is
about 40 % of one evaluation of the default helicopter's compiled rates (32 airfoil
lookups, benchmarks/simulate.py). The basis functions of one knot span are polynomials
of the local coordinate, fixed by the knots alone; this kernel tabulates them once per
span (their Taylor coefficients at the span's left knot, from the derivatives of the
basis functions, de Boor, "A Practical Guide to Splines", Springer 1978, ch. X), so a
call costs one span lookup per direction, two Horner evaluations and the tensor
contraction with the (p_1 + 1)(p_2 + 1) coefficients of the span.

``spline_kernel(name, knots, degrees, coefficients)`` returns a CasADi Function built
by ``casadi.Function.jit`` (its body is inserted into generated C, so a compiled
Function calling it has no call into CasADi at run time), or None when it cannot be
built (no C compiler, or ``SYMROTOR_JIT=0``). It evaluates only: it has no derivatives,
and CasADi cannot serialize it, so it belongs in graphs that are compiled and evaluated
(the flat rates of ``symrotor.simulate``), not in the model's own Functions.

Differences from ``casadi.Function.bspline`` on the same data (both evaluate the same
piecewise polynomial; the values agree to round-off inside the knots, tested in
tests/unit/test_spline_kernel.py): outside the outermost valid spans the kernel
continues the polynomial of the edge span, where CasADi's spline falls to zero (the
airfoil tables clamp Mach and pad alpha so that neither happens); a NaN argument gives
NaN outputs, where CasADi's gives zeros.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile

import casadi as ca
import numpy as np
from scipy.interpolate import BSpline

__all__ = ["span_polynomials", "spline_kernel", "kernel_source"]

#: A knot vector is treated as equally spaced (span found by one division) when every
#: knot is within this fraction of the range of its equally spaced position; else the
#: span is found by bisection.
EQUAL_SPACING_RTOL = 1e-12


def span_polynomials(knots: np.ndarray, degree: int) -> np.ndarray:
    """P[s, r, q]: the basis function N_{s - p + r} on the knot span s as a polynomial
    sum_q P[s, r, q] w^q of w = (x - t_s) / (t_{s+1} - t_s) in [0, 1).

    Rows of empty spans (repeated knots) and of spans outside [p, n - 1] are zero.
    Taylor coefficients at t_s from the right: N^(q)(t_s) h^q / q!.
    """
    t = np.asarray(knots, dtype=float)
    n = t.size - degree - 1
    out = np.zeros((n, degree + 1, degree + 1))
    unit = np.eye(n)
    for s in range(degree, n):
        h = t[s + 1] - t[s]
        if h <= 0.0:
            continue
        for r in range(degree + 1):
            basis = BSpline(t, unit[s - degree + r], degree, extrapolate=False)
            for q in range(degree + 1):
                out[s, r, q] = basis(t[s], nu=q) * h**q / math.factorial(q)
    return out


def _equally_spaced(t: np.ndarray) -> bool:
    reference = np.linspace(t[0], t[-1], t.size)
    return bool(np.all(np.abs(t - reference) <= EQUAL_SPACING_RTOL * (t[-1] - t[0])))


def _array(name: str, values: np.ndarray, ctype: str = "double") -> str:
    body = ",".join(repr(float(v)) if ctype == "double" else str(int(v))
                    for v in np.asarray(values).ravel())
    return f"static const {ctype} {name}[{np.asarray(values).size}] = {{{body}}};\n"


#: Most buckets of the direct span lookup on unevenly spaced knots; beyond, bisection.
MAX_BUCKETS = 4096


def _buckets(t: np.ndarray, degree: int):
    """(width, first span of each bucket) of equal buckets over [t_p, t_n] no wider than
    the shortest span, so that a bucket holds at most one knot inside; None if that
    takes more than MAX_BUCKETS."""
    n = t.size - degree - 1
    inner = t[degree:n + 1]
    steps = np.diff(inner)
    width = float(steps[steps > 0].min())
    count = int(np.ceil((inner[-1] - inner[0]) / width))
    if count > MAX_BUCKETS:
        return None
    starts = inner[0] + width * np.arange(count)
    first = np.searchsorted(t, starts, side="right") - 1
    return width, np.clip(first, degree, n - 1)


def _span_code(k: int, t: np.ndarray, degree: int) -> str:
    """C that sets sk_s{k} (span index) and sk_w{k} (local coordinate) for sk_x{k}: by
    one division on equally spaced knots, else by a bucket table (one division, one
    comparison) or, with too many buckets, bisection."""
    n = t.size - degree - 1
    even = _equally_spaced(t)
    buckets = None if even else _buckets(t, degree)
    if even:
        h = (t[-1] - t[0]) / (t.size - 1)
        find = (f"double sk_f{k} = floor((sk_x{k} - {float(t[0])!r}) / {float(h)!r});\n"
                f"if (sk_f{k} < {degree}) sk_f{k} = {degree};\n"
                f"if (sk_f{k} > {n - 1}) sk_f{k} = {n - 1};\n"
                f"int sk_s{k} = (int) sk_f{k};\n")
    elif buckets is not None:
        width, first = buckets
        find = (_array(f"sk_B{k}", first, "int")
                + f"double sk_f{k} = floor((sk_x{k} - {float(t[degree])!r}) / {width!r});\n"
                f"if (sk_f{k} < 0) sk_f{k} = 0;\n"
                f"if (sk_f{k} > {first.size - 1}) sk_f{k} = {first.size - 1};\n"
                f"int sk_s{k} = sk_B{k}[(int) sk_f{k}];\n"
                f"if (sk_s{k} < {n - 1} && sk_x{k} >= sk_t{k}[sk_s{k} + 1]) ++sk_s{k};\n")
    else:
        find = (f"int sk_s{k} = {degree}, sk_hi{k} = {n};\n"
                f"while (sk_hi{k} - sk_s{k} > 1) {{ int sk_m = (sk_s{k} + sk_hi{k}) / 2;"
                f" if (sk_x{k} < sk_t{k}[sk_m]) sk_hi{k} = sk_m; else sk_s{k} = sk_m; }}\n")
    return find + (f"double sk_w{k} = (sk_x{k} - sk_t{k}[sk_s{k}])"
                   f" / (sk_t{k}[sk_s{k} + 1] - sk_t{k}[sk_s{k}]);\n")


def _basis_code(k: int, degree: int) -> str:
    """C that sets sk_b{k}_r, the degree + 1 nonzero basis functions, by Horner (written
    out: the degrees are known when the kernel is generated)."""
    m = degree + 1
    code = f"const double* sk_p{k} = sk_P{k} + {m * m} * sk_s{k};\n"
    for r in range(m):
        horner = f"sk_p{k}[{m * r + degree}]"
        for q in range(degree - 1, -1, -1):
            horner = f"sk_p{k}[{m * r + q}] + sk_w{k} * ({horner})"
        code += f"double sk_b{k}_{r} = {horner};\n"
    return code


def kernel_source(knots, degrees, coefficients: np.ndarray, inputs, outputs) -> str:
    """The body of the kernel for ``casadi.Function.jit``: two scalar inputs, one scalar
    output per entry of the last axis of ``coefficients`` (n_1, n_0, m), C order as for
    ``casadi.Function.bspline`` (the first direction fastest after the output)."""
    t0, t1 = (np.asarray(k, dtype=float) for k in knots)
    p0, p1 = (int(d) for d in degrees)
    c = np.asarray(coefficients, dtype=float)
    n0, n1, m = t0.size - p0 - 1, t1.size - p1 - 1, c.shape[-1]
    if c.shape != (n1, n0, m):
        raise ValueError(f"coefficients must be (n_1, n_0, m) = ({n1}, {n0}, m) for these "
                         f"knots and degrees, got {c.shape}")
    x0, x1 = inputs
    src = (_array("sk_c", c) + _array("sk_t0", t0) + _array("sk_t1", t1)
           + _array("sk_P0", span_polynomials(t0, p0))
           + _array("sk_P1", span_polynomials(t1, p1)))
    src += f"double sk_x0 = {x0}[0], sk_x1 = {x1}[0];\n"
    src += "if (sk_x0 != sk_x0 || sk_x1 != sk_x1) {\n"
    src += "".join(f"  {o}[0] = sk_x0 + sk_x1;\n" for o in outputs) + "} else {\n"
    src += _span_code(0, t0, p0) + _span_code(1, t1, p1)
    src += _basis_code(0, p0) + _basis_code(1, p1)
    # coefficient (j, i, o) of the span: c[((s1 - p1 + j) n0 + s0 - p0 + i) m + o]
    src += f"const double* sk_c0 = sk_c + ((sk_s1 - {p1}) * {n0} + (sk_s0 - {p0})) * {m};\n"
    for o in range(m):  # written out: sum_j b1_j sum_i b0_i c(j, i, o)
        rows = []
        for j in range(p1 + 1):
            terms = " + ".join(f"sk_b0_{i} * sk_c0[{(j * n0 + i) * m + o}]"
                               for i in range(p0 + 1))
            rows.append(f"sk_b1_{j} * ({terms})")
        src += f"double sk_o{o} = " + "\n  + ".join(rows) + ";\n"
    src += "".join(f"{o}[0] = sk_o{k};\n" for k, o in enumerate(outputs)) + "}\n"
    return src


def spline_kernel(name: str, knots, degrees, coefficients: np.ndarray,
                  inputs=("x0", "x1"), outputs=None) -> ca.Function | None:
    """The tensor B-spline (knots, degrees, coefficients (n_1, n_0, m)) as a compiled
    CasADi Function of two scalars with m scalar outputs, or None without a compiler.

    Parameters
    ----------
    name : str
        A C identifier.
    knots : (array, array)
        Knot vectors of the two directions.
    degrees : (int, int)
    coefficients : numpy.ndarray (n_1, n_0, m)
    inputs, outputs : sequences of str
        C identifiers of the arguments and results (default y0..y{m-1}).
    """
    from symrotor.core.compile import find_compiler, jit_enabled  # compile imports graph

    m = np.asarray(coefficients).shape[-1]
    outputs = tuple(outputs) if outputs is not None else tuple(f"y{k}" for k in range(m))
    if len(outputs) != m:
        raise ValueError(f"outputs must name the {m} outputs, got {outputs}")
    compiler = find_compiler() if jit_enabled() else None
    if compiler is None:
        return None
    body = kernel_source(knots, degrees, coefficients, inputs, outputs)
    # CasADi compiles the body for its virtual machine now. Its source, object and
    # library files would stay in the temporary directory until the Function is freed,
    # which never happens in a process that is killed or leaves by os._exit (worker
    # processes of the envelope): 2.7 MB a process were left behind. They go into a
    # private directory removed as soon as the library is loaded (the mapped library
    # stays valid once unlinked, and the body is kept in memory for code generation),
    # and CasADi is told not to remove them again.
    directory = tempfile.mkdtemp(prefix="symrotor-jit-")
    options = {"jit_cleanup": False,
               "jit_options": {"compiler": compiler[0], "flags": [*compiler[1:], "-O1"],
                               "directory": os.path.join(directory, ""), "cleanup": False}}
    try:
        return ca.Function.jit(name, body, list(inputs), list(outputs), options)
    except RuntimeError:  # the compiler refused it: the caller keeps CasADi's spline
        return None
    finally:
        shutil.rmtree(directory, ignore_errors=True)
