"""Evaluate a casadi.Function on preallocated numpy arrays.

Converting large ``casadi.DM`` results to numpy goes element by element through
Python lists (for the tuner's mapped node functions it cost more than the
evaluation itself); ``Function.buffer`` lets the Function read and write numpy
memory directly. :func:`map_over_points` evaluates a Function at many points in one
mapped call.
"""

from __future__ import annotations

import os

import casadi as ca
import numpy as np

#: Environment variable that sets :data:`MAP_THREADS` (an integer >= 1), read at import:
#: processes that share the cores (e.g. the workers of a Dask LocalCluster,
#: design.envelope.connect) set it so that their threads do not oversubscribe them.
THREADS_VARIABLE = "SYMROTOR_THREADS"


def _map_threads() -> int:
    text = os.environ.get(THREADS_VARIABLE)
    if text is None:
        return max(1, min(2, os.cpu_count() or 1))
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ValueError(f"{THREADS_VARIABLE} must be an integer >= 1 (threads of a mapped "
                         f"evaluation), got {text!r}")
    return value


#: Threads of a mapped evaluation over many points (CasADi ``map(..., "thread", n)``):
#: min(2, cores), or the value of the environment variable :data:`THREADS_VARIABLE`.
MAP_THREADS = _map_threads()


class NumpyCall:
    """``fun`` bound to column-major numpy arrays for its inputs and outputs.

    Parameters
    ----------
    fun : casadi.Function
        Inputs and outputs must be dense (``casadi.densify`` them when building).

    Attributes
    ----------
    args, results : list of numpy.ndarray
        One Fortran-ordered array per input / output, shaped like the Function's.
        ``results`` are overwritten by the next call: copy what must be kept.
    """

    def __init__(self, fun: ca.Function):
        for i in range(fun.n_in()):
            if not fun.sparsity_in(i).is_dense():
                raise ValueError(f"input {fun.name_in(i)!r} of {fun.name()} is not dense")
        for i in range(fun.n_out()):
            if not fun.sparsity_out(i).is_dense():
                raise ValueError(f"output {fun.name_out(i)!r} of {fun.name()} is not dense")
        self.fun = fun
        self.args = [np.zeros((fun.size1_in(i), fun.size2_in(i)), order="F")
                     for i in range(fun.n_in())]
        self.results = [np.zeros((fun.size1_out(i), fun.size2_out(i)), order="F")
                        for i in range(fun.n_out())]
        self._buffer, self._evaluate = fun.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a.reshape(-1, order="F")))
        for i, r in enumerate(self.results):
            self._buffer.set_res(i, memoryview(r.reshape(-1, order="F")))

    def __call__(self, *values) -> list:
        """Set the inputs that are given (None keeps the current value) and evaluate."""
        for a, v in zip(self.args, values, strict=False):
            if v is not None:
                a[...] = v
        self._evaluate()
        if self._buffer.ret() != 0:
            raise RuntimeError(f"evaluation of {self.fun.name()} failed "
                               f"(code {self._buffer.ret()})")
        return self.results


def map_over_points(fun: ca.Function, count: int, args, threads: int = MAP_THREADS):
    """``fun`` at ``count`` points in one mapped call (CasADi ``map`` on ``threads``).

    Parameters
    ----------
    fun : casadi.Function
    count : int
        Number of points.
    args : sequence of array_like
        One per input of ``fun``: an array (rows, count), a column per point, or a
        scalar / 1-D array, the same at every point.

    Returns
    -------
    tuple of numpy.ndarray
        One (count, rows, cols) array per output: the output at each point.
    """
    columns = []
    for arg in args:
        arr = np.asarray(arg, dtype=float)
        columns.append(arr if arr.ndim == 2 and arr.shape[1] == count and count > 1
                       else np.repeat(arr.reshape(-1, 1), count, axis=1))
    out = fun.map(count, "thread", threads)(*columns)
    out = out if isinstance(out, (tuple, list)) else [out]
    stacks = []
    for matrix in out:  # horizontally concatenated: (rows, cols * count)
        arr = np.asarray(matrix, dtype=float)
        # explicit widths: an empty output (no rows) has no width to infer
        stacks.append(arr.reshape(arr.shape[0], count, arr.shape[1] // count)
                      .transpose(1, 0, 2))
    return tuple(stacks)
