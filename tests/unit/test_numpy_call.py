"""symrotor._numpy_call.NumpyCall: a Function evaluated on preallocated numpy arrays."""

import casadi as ca
import numpy as np
import pytest

from symrotor.core.numpy_call import NumpyCall


def _mapped():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    f = ca.Function("f", [x, p], [ca.densify(ca.vertcat(ca.sin(x) * p[0], p[1] * x[0])),
                                  ca.densify(ca.jacobian(ca.sin(x) * p[0], x))])
    return f.map(5)


def test_results_equal_the_dm_call():
    # Reference: the same Function called the usual way (casadi.DM results).
    fun = _mapped()
    call = NumpyCall(fun)
    rng = np.random.default_rng(0)
    X, P = rng.standard_normal((3, 5)), rng.standard_normal((2, 5))
    mine = call(X, P)
    for got, ref in zip(mine, fun(X, P), strict=True):
        np.testing.assert_array_equal(got, np.asarray(ref))
    # None keeps an input; a broadcastable value fills it
    again = call(None, np.array([[2.0], [3.0]]))
    np.testing.assert_array_equal(again[0], np.asarray(fun(X, np.tile([[2.0], [3.0]], 5))[0]))


def test_sparse_outputs_are_refused():
    x = ca.SX.sym("x", 2)
    with pytest.raises(ValueError, match="not dense"):
        NumpyCall(ca.Function("s", [x], [ca.diag(x)]))


def _threads_in_subprocess(value):
    """MAP_THREADS of a fresh interpreter with SYMROTOR_THREADS = value (None: unset)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "SYMROTOR_THREADS"}
    if value is not None:
        env["SYMROTOR_THREADS"] = value
    return subprocess.run([sys.executable, "-c", "from symrotor.core.numpy_call import "
                           "MAP_THREADS; print(MAP_THREADS)"], env=env, capture_output=True,
                          text=True)


def test_map_threads_follow_the_environment_variable():
    import os

    default = _threads_in_subprocess(None)
    assert int(default.stdout) == max(1, min(2, os.cpu_count() or 1)), default.stderr
    assert int(_threads_in_subprocess("1").stdout) == 1
    assert int(_threads_in_subprocess("3").stdout) == 3
    for bad in ("0", "two", "-1"):
        run = _threads_in_subprocess(bad)
        assert run.returncode != 0
        assert "SYMROTOR_THREADS must be an integer >= 1" in run.stderr and repr(bad) in run.stderr
