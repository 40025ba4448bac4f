"""Compiled-function cache: hits and misses, equality with the VM, concurrency, fallback."""

import json
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

import symrotor.core.compile as cmp
import symrotor.core.graph as graph
from symrotor.core.compile import CompilerUnavailableWarning, cache_info, compiled, reset_cache_info

pytestmark = pytest.mark.skipif(cmp.find_compiler() is None, reason="no C compiler")


def _make_function(name: str, n: int = 4, terms: int = 3) -> ca.Function:
    """A small nonlinear SX function with its Jacobian as a second output."""
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p")
    y = ca.SX.zeros(n)
    for k in range(terms):
        y += ca.sin((k + 1) * x * p) / (k + 1) + ca.exp(-x[(k + 1) % n] ** 2) * x
    return ca.Function(name, [x, p], [y, ca.jacobian(y, x)])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SYMROTOR_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("SYMROTOR_JIT", raising=False)
    reset_cache_info()
    return tmp_path


# The script a child process runs: build the same function, compile it, report.
CHILD = textwrap.dedent("""
    import json, sys
    import casadi as ca
    sys.path.insert(0, {tests!r})
    from test_compile import _make_function
    from symrotor.core.compile import compiled, cache_info
    f = _make_function({name!r}, n={n}, terms={terms})
    fc = compiled(f)
    y, J = fc([0.1, 0.2, 0.3, 0.4][:{n}] + [0.5] * ({n} - 4), 1.3)
    info = cache_info()
    print(json.dumps({{"hits": info.hits, "misses": info.misses, "external": fc.is_a("External"),
                       "y": [float(v) for v in ca.vec(y).full().ravel()]}}))
""")


def _child(name, n=4, terms=3):
    from pathlib import Path

    script = CHILD.format(tests=str(Path(__file__).parent), name=name, n=n, terms=terms)
    return [sys.executable, "-c", script]


def test_miss_then_hit_in_the_same_process(cache):
    f = _make_function("cache_same_proc")
    first = compiled(f)
    assert first.is_a("External")
    assert (cache_info().misses, cache_info().hits) == (1, 0)
    second = compiled(_make_function("cache_same_proc"))  # rebuilt graph, same expression
    assert (cache_info().misses, cache_info().hits) == (1, 1)
    assert second.is_a("External")
    assert len(list(cache.glob("*.so"))) == 1


def test_compiler_flags_are_part_of_the_cache_key(cache, monkeypatch):
    compiled(_make_function("cache_flags"))
    monkeypatch.setattr(cmp, "COMPILER_FLAGS", ("-O2", "-fPIC", "-shared"))
    other = compiled(_make_function("cache_flags"))  # same source, other flags: new entry
    assert (cache_info().misses, cache_info().hits) == (2, 0)
    assert len(list(cache.glob("cache_flags-*.so"))) == 2
    np.testing.assert_allclose(np.asarray(other(np.ones(4), 0.5)[0]),
                               np.asarray(_make_function("cache_flags")(np.ones(4), 0.5)[0]),
                               rtol=1e-14)


def test_compiled_equals_virtual_machine(cache):
    f = _make_function("cache_equal", n=6, terms=5)
    fc = compiled(f)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, p = rng.normal(size=6), rng.normal()
        for out_c, out_vm in zip(fc(x, p), f(x, p), strict=True):
            # Same IEEE double operations and the same libm (-O1, no fast-math):
            # agreement to a few ulps.
            np.testing.assert_allclose(np.asarray(out_c), np.asarray(out_vm),
                                       rtol=1e-14, atol=1e-15)


def test_hit_across_processes(cache):
    runs = [json.loads(subprocess.run(_child("cache_cross_proc"), capture_output=True, text=True,
                                      check=True).stdout) for _ in range(2)]
    assert (runs[0]["misses"], runs[0]["hits"]) == (1, 0)
    assert (runs[1]["misses"], runs[1]["hits"]) == (0, 1)  # the compiler did not run
    assert runs[0]["external"] and runs[1]["external"]
    assert runs[0]["y"] == runs[1]["y"]


def test_two_processes_compile_the_same_function_at_once(cache):
    # Large enough that the compiles overlap in time.
    cmd = _child("cache_concurrent", n=12, terms=40)
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        results.append(json.loads(out))
    # The entry lock makes one process compile and the other load its library.
    assert sorted(r["misses"] for r in results) == [0, 1]
    assert results[0]["y"] == results[1]["y"]
    f = _make_function("cache_concurrent", n=12, terms=40)
    x = [0.1, 0.2, 0.3, 0.4] + [0.5] * 8
    np.testing.assert_allclose(results[0]["y"], np.asarray(ca.vec(f(x, 1.3)[0])).ravel(),
                               rtol=1e-14)
    assert len(list(cache.glob("*.so"))) == 1
    assert not list(cache.glob(".build-*"))  # no temporary build left behind


def test_corrupt_entry_is_detected_and_rebuilt(cache):
    f = _make_function("cache_corrupt")
    compiled(f)
    (lib,) = cache.glob("*.so")
    lib.write_bytes(b"\x7fELF garbage" + bytes(100))
    fc = compiled(f)
    info = cache_info()
    assert (info.misses, info.rebuilds, info.hits) == (2, 1, 0)
    x = [0.3, -0.2, 1.0, 0.7]
    np.testing.assert_allclose(np.asarray(fc(x, 0.9)[0]), np.asarray(f(x, 0.9)[0]), rtol=1e-14)
    compiled(f)
    assert cache_info().hits == 1  # the rebuilt entry is valid


def test_no_compiler_falls_back_with_one_warning(cache, monkeypatch):
    monkeypatch.setenv("CC", str(cache / "no-such-compiler"))
    monkeypatch.setattr(cmp, "_warned", False)
    f = _make_function("cache_fallback")
    with pytest.warns(CompilerUnavailableWarning, match="no working C compiler"):
        assert compiled(f) is f
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a second warning would raise
        assert compiled(f) is f
    assert cache_info().fallbacks == 2
    assert not list(cache.glob("*.so"))


def test_jit_disabled_by_environment_or_argument(cache, monkeypatch):
    f = _make_function("cache_disabled")
    assert compiled(f, jit=False) is f
    monkeypatch.setenv("SYMROTOR_JIT", "0")
    assert compiled(f) is f
    assert cache_info().misses == 0


def test_rejects_non_function():
    with pytest.raises(TypeError, match="casadi.Function"):
        compiled(lambda x: x)


def test_flat_function_expands_around_linear_solves(cache):
    x = ca.MX.sym("x", 3)
    mass = ca.diag(ca.vertcat(2 + ca.cos(x[0]), 3, 4)) + ca.DM.ones(3, 3)  # SPD
    rhs = ca.sin(x) * x[2]
    acc = ca.solve(mass, rhs, "qr")
    reference = ca.Function("ref", [x], [acc, ca.sumsqr(acc)])
    flat = graph.flat_function("flat_probe", [x], [acc, ca.sumsqr(acc)])
    assert flat.is_a("SXFunction")
    point = np.array([0.3, -1.2, 0.7])
    for fun in (flat, compiled(flat)):
        for got, want in zip(fun(point), reference(point), strict=True):
            np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-14)
    # a solve inside a called MX Function becomes an SX call node: same values
    inner = ca.Function("inner", [x], [acc])
    nested = graph.flat_function("flat_probe_nested", [x], [2 * inner(x)])
    np.testing.assert_allclose(np.asarray(nested(point)), 2 * np.asarray(reference(point)[0]),
                               rtol=1e-14)


def test_flat_function_keeps_mx_when_expansion_fails(monkeypatch):
    x = ca.MX.sym("x", 2)
    acc = ca.solve(ca.diag(ca.vertcat(2.0, 3.0)) + x[0] ** 2, ca.sin(x), "qr")
    # without isolating the solve, SX has no node for it and expansion fails
    monkeypatch.setattr(graph, "_isolate_linear_solves", lambda outputs, inputs, spd=False: outputs)
    kept = graph.flat_function("flat_probe_kept", [x], [acc])
    assert kept.is_a("MXFunction")
    point = np.array([0.4, -0.9])
    np.testing.assert_allclose(np.asarray(kept(point)),
                               np.asarray(ca.Function("ref", [x], [acc])(point)), rtol=1e-15)


def test_flat_function_shares_work_between_outputs():
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    heavy = ca.sin(x * t) * ca.exp(x) + ca.cos(x)
    f = ca.Function("f", [x, t], [heavy * 2])
    g = ca.Function("g", [x, t], [ca.sum1(heavy)])
    xm, tm = ca.MX.sym("x", 2), ca.MX.sym("t")
    fused = graph.flat_function("fused_probe", [xm, tm], [f(xm, tm), g(xm, tm)])
    separate = f.n_instructions() + g.n_instructions()
    # the shared part (sin, exp, cos of each entry) is computed once
    assert fused.n_instructions() < separate - 2 * 4
    np.testing.assert_allclose(np.asarray(fused(np.array([0.2, 0.5]), 1.5)[1]),
                               np.asarray(g(np.array([0.2, 0.5]), 1.5)), rtol=1e-15)


def test_compiled_all_builds_at_once_and_matches_compiled(cache):
    funs = [_make_function(f"cache_all_{k}", terms=k + 1) for k in range(3)]
    together = cmp.compiled_all(funs)
    assert all(f.is_a("External") for f in together)
    assert (cache_info().misses, cache_info().hits) == (3, 0)
    one_by_one = [compiled(f) for f in funs]  # now hits of the same entries
    assert (cache_info().misses, cache_info().hits) == (3, 3)
    for a, b, f in zip(together, one_by_one, funs, strict=True):
        for got, again, want in zip(a([0.1, 0.2, 0.3, 0.4], 1.3), b([0.1, 0.2, 0.3, 0.4], 1.3),
                                    f([0.1, 0.2, 0.3, 0.4], 1.3), strict=True):
            np.testing.assert_array_equal(np.asarray(got), np.asarray(again))
            np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-14)


def _deferred(name, identity, build):
    return cmp.compiled(cmp.DeferredFunction(name, identity, build))


def test_compiled_deferred_builds_only_on_a_miss(cache):
    calls = []

    def build():
        calls.append(1)
        return _make_function("deferred_fn")

    first = _deferred("deferred_fn", "recipe-a:1", build)
    assert first.is_a("External") and len(calls) == 1
    second = _deferred("deferred_fn", "recipe-a:1", build)
    assert second.is_a("External") and len(calls) == 1  # hit: nothing built
    assert (cache_info().misses, cache_info().hits) == (1, 1)
    # a new identity is a new entry; values equal the uncompiled function's
    third = _deferred("deferred_fn", "recipe-b:1", build)
    assert len(calls) == 2 and len(list(cache.glob("deferred_fn-*.so"))) == 2
    ref = _make_function("deferred_fn")
    for mine, exact in zip(third([0.1, 0.2, 0.3, 0.4], 1.3), ref([0.1, 0.2, 0.3, 0.4], 1.3),
                           strict=True):
        np.testing.assert_allclose(np.asarray(mine), np.asarray(exact), rtol=1e-14, atol=1e-15)


def test_compiled_deferred_without_identity_is_keyed_by_its_source(cache):
    # identity None: built at once, same cache entry as compiling the Function itself
    calls = []

    def build():
        calls.append(1)
        return _make_function("no_identity_fn")

    first = _deferred("no_identity_fn", None, build)
    second = compiled(_make_function("no_identity_fn"))
    assert first.is_a("External") and second.is_a("External") and len(calls) == 1
    assert (cache_info().misses, cache_info().hits) == (1, 1)


def test_compiled_deferred_checks_its_arguments(cache, monkeypatch):
    with pytest.raises(ValueError, match="identity"):
        _deferred("x", "", lambda: _make_function("x"))
    with pytest.raises(ValueError, match="named 'other'"):
        _deferred("other", "id:1", lambda: _make_function("not_other"))
    monkeypatch.setenv("SYMROTOR_JIT", "0")
    assert not _deferred("plain", "id:2", lambda: _make_function("plain")).is_a("External")
