"""Compile CasADi Functions to C and cache the shared libraries on disk.

``compiled(fun, *, jit=True)`` returns a Function with the same name, inputs and
outputs as ``fun``, evaluated by C code built with the system compiler and loaded
with ``casadi.external``. The shared library is cached on disk, keyed by a SHA-256
of the generated C source, the compiler command and flags and the CasADi version,
so a second process finds it and skips the compiler.

Cache directory: ``$SYMROTOR_CACHE_DIR``, else ``~/.cache/symrotor``.
``SYMROTOR_JIT=0`` disables compilation (CasADi's virtual machine is used).
``compiled_all(funs)`` compiles several at once (one compiler process per CPU).
The graph a Function is built from is prepared for fast compiled evaluation by
:mod:`symrotor.core.graph`. The compiler is ``$CC``, else ``cc``, else ``gcc``; it is
checked once with a tiny test compile. Without a working compiler a
:class:`CompilerUnavailableWarning` is issued once and the Function is returned unchanged.

Concurrency and integrity: each build writes to its own temporary file and is
moved into place with ``os.replace`` (atomic), under an ``fcntl`` lock on the cache
entry so that two processes compiling the same function at once do the work once
and both load a complete library. A checksum file written after the library lets
a truncated or corrupted entry be detected and rebuilt.

A cache that cannot be written: a complete entry is read without writing anything (no
lock is taken to read), so a read-only cache that holds every library works as is.
When an entry must be built and the cache directory cannot be created or written
(read-only mount, no permission, a full disk), the libraries of this process go to a
temporary directory instead, and if that fails too the Function is evaluated by
CasADi's virtual machine; one :class:`CacheUnavailableWarning` per process says so and
names ``SYMROTOR_CACHE_DIR`` and ``SYMROTOR_JIT=0``. Ctrl-C during a compile kills the
compiler processes before ``KeyboardInterrupt`` propagates.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .graph import flat_function, inline_call  # noqa: F401 (the old path symrotor.compile)
from .results import atomic_write_text

try:  # POSIX only; elsewhere the atomic rename alone keeps the cache valid.
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

log = logging.getLogger(__name__)

#: Optimization and linking flags (part of the cache key). -O1: same speed as -O2 on
#: the model's Jacobians at a third of the build time (docs/equations.md, "CasADi facts").
#: Measured again for the helicopter's rates (both the MX-structured rhs and the flat
#: SX rates of symrotor.simulate): -O2, -O3 and -fno-math-errno were all within the
#: run-to-run noise (+-5%) of -O1, so one set of flags serves every size. -march=native
#: is left out: a cached library must run on any x86-64 machine sharing the cache, and
#: with FMA contraction the compiled code would no longer match the VM to the last bit.
COMPILER_FLAGS = ("-O1", "-fPIC", "-shared")
#: A compile that takes longer than this prints a one-line note on stderr [s].
PROGRESS_NOTE_SECONDS = 2.0
#: Generated sources larger than this announce the compile before it starts [bytes].
LARGE_SOURCE_BYTES = 500_000


class CompilerUnavailableWarning(RuntimeWarning):
    """No working C compiler: CasADi's (slower) virtual machine is used instead."""


class CacheUnavailableWarning(RuntimeWarning):
    """The compile cache cannot be written: a temporary cache or the virtual machine is used."""


@dataclass(frozen=True)
class CacheInfo:
    """Statistics of the compile cache in this process.

    Attributes
    ----------
    hits : int
        Functions loaded from an existing cache entry.
    misses : int
        Functions compiled (no valid entry found).
    rebuilds : int
        Misses caused by a corrupt entry (included in ``misses``).
    fallbacks : int
        Functions returned uncompiled because no compiler works.
    compile_seconds : float [s]
        Total wall time spent in the C compiler.
    cache_dir : str
        Directory of the cache.
    """

    hits: int
    misses: int
    rebuilds: int
    fallbacks: int
    compile_seconds: float
    cache_dir: str


_stats = {"hits": 0, "misses": 0, "rebuilds": 0, "fallbacks": 0, "compile_seconds": 0.0}
_stats_lock = threading.Lock()
# Set in the worker threads of compiled_all: progress notes as whole lines (they interleave)
_print_style = threading.local()
_compiler_checked: dict[str, list[str] | None] = {}
_warned = False
# Fallback when the cache directory cannot be written (see the module docstring).
_fallback = {"dir": None, "failed": False, "warned": False}
_fallback_lock = threading.Lock()
# Compiler processes running now (killed on Ctrl-C, see compiled_all).
_active_compilers: set = set()
_active_lock = threading.Lock()


def cache_dir() -> Path:
    """Directory holding the compiled libraries (``$SYMROTOR_CACHE_DIR`` or ~/.cache/symrotor)."""
    env = os.environ.get("SYMROTOR_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "symrotor"


def cache_info() -> CacheInfo:
    """Hits, misses and compile time of the compile cache in this process."""
    with _stats_lock:
        return CacheInfo(cache_dir=str(cache_dir()), **_stats)


def reset_cache_info() -> None:
    """Zero the statistics of :func:`cache_info` (e.g. between test cases)."""
    with _stats_lock:
        _stats.update(hits=0, misses=0, rebuilds=0, fallbacks=0, compile_seconds=0.0)


def _count(key: str, amount: float = 1) -> None:
    with _stats_lock:
        _stats[key] += amount


def _compiler_candidates() -> list[list[str]]:
    env = os.environ.get("CC")
    if env:
        return [shlex.split(env)]
    return [[name] for name in ("cc", "gcc") if shutil.which(name)]


def find_compiler() -> list[str] | None:
    """The working C compiler command (checked once per ``$CC`` value), or None."""
    key = os.environ.get("CC", "")
    if key in _compiler_checked:
        return _compiler_checked[key]
    found = None
    for cmd in _compiler_candidates():
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp, "probe.c")
            src.write_text("#include <math.h>\ndouble probe(double x) { return sin(x); }\n")
            try:
                proc = subprocess.run([*cmd, *COMPILER_FLAGS, "-o", str(Path(tmp, "probe.so")),
                                       str(src), "-lm"], capture_output=True, timeout=60)
            except (OSError, subprocess.SubprocessError):
                continue
            if proc.returncode == 0:
                found = cmd
                break
    _compiler_checked[key] = found
    return found


def jit_enabled() -> bool:
    """False when ``SYMROTOR_JIT=0`` (or ``false``/``no``/``off``) is set."""
    return os.environ.get("SYMROTOR_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


def _generate_source(fun: ca.Function) -> str:
    gen = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
    gen.add(fun)
    return gen.dump()


def _entry_key(source: str, compiler: list[str]) -> str:
    digest = hashlib.sha256()
    for part in (source, " ".join(compiler), " ".join(COMPILER_FLAGS), ca.__version__):
        digest.update(part.encode())
        digest.update(b"\0")
    return digest.hexdigest()[:32]


def _file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _valid_entry(lib: Path, checksum: Path) -> bool:
    try:
        return checksum.read_text().strip() == _file_sha256(lib)
    except OSError:
        return False


def _load(name: str, lib: Path, expected: ca.Function | None = None) -> ca.Function | None:
    try:
        loaded = ca.external(name, str(lib))
    except RuntimeError:
        return None
    if expected is not None and (loaded.n_in() != expected.n_in()
                                 or loaded.n_out() != expected.n_out()):
        return None
    return loaded


def _build(fun: ca.Function, source: str, compiler: list[str], lib: Path, checksum: Path):
    """Compile ``source`` into ``lib`` atomically and write its checksum."""
    directory = lib.parent
    size_mb = len(source) / 1e6
    announce = len(source) > LARGE_SOURCE_BYTES
    whole_lines = getattr(_print_style, "whole_lines", False)
    if announce:
        print(f"symrotor: compiling {fun.name()} ({size_mb:.1f} MB C) ...",
              end="\n" if whole_lines else "", file=sys.stderr, flush=True)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as tmp:
        src = Path(tmp, f"{fun.name()}.c")
        src.write_text(source)
        out = Path(tmp, "lib.so")
        returncode, stderr = _run_compiler([*compiler, *COMPILER_FLAGS, "-o", str(out),
                                            str(src), "-lm"])
        if returncode != 0:
            if announce:
                print(f"symrotor: compiling {fun.name()} failed" if whole_lines else " failed",
                      file=sys.stderr)
            if "No space left on device" in stderr:  # the disk, not the code
                raise OSError(errno.ENOSPC, f"no space left on device in {directory}")
            raise RuntimeError(f"C compiler {' '.join(compiler)} failed on {fun.name()}:\n"
                               f"{stderr[-4000:]}")
        os.replace(out, lib)  # atomic: readers see no library or a complete one
    elapsed = time.perf_counter() - start
    atomic_write_text(checksum, _file_sha256(lib))
    _count("compile_seconds", elapsed)
    log.info("compiled %s (%.2f MB C) in %.1f s", fun.name(), size_mb, elapsed)
    if announce:
        print(f"symrotor: compiled {fun.name()} in {elapsed:.0f} s" if whole_lines
              else f" {elapsed:.0f} s", file=sys.stderr)
    elif elapsed > PROGRESS_NOTE_SECONDS:
        print(f"symrotor: compiling {fun.name()} ({size_mb:.1f} MB C) ... {elapsed:.0f} s",
              file=sys.stderr)


def _run_compiler(cmd: list[str]) -> tuple[int, str]:
    """Run the compiler; (return code, stderr). On any interruption it is killed first."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with _active_lock:
        _active_compilers.add(proc)
    try:
        _, stderr = proc.communicate()
    except BaseException:  # KeyboardInterrupt included: leave no compiler behind
        proc.kill()
        proc.wait()
        raise
    finally:
        with _active_lock:
            _active_compilers.discard(proc)
    return proc.returncode, stderr


def _kill_active_compilers() -> None:
    with _active_lock:
        procs = list(_active_compilers)
    for proc in procs:
        with contextlib.suppress(OSError):
            proc.kill()
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.wait(timeout=10)


class _EntryLock:
    """Exclusive advisory lock on one cache entry (no-op without fcntl)."""

    def __init__(self, path: Path):
        self.path = path
        self.fh = None

    def __enter__(self):
        if fcntl is not None:
            self.fh = open(self.path, "a")
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        if self.fh is not None:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
            self.fh.close()


def _working_compiler() -> list[str] | None:
    """The compiler, or None after a one-time CompilerUnavailableWarning."""
    global _warned
    compiler = find_compiler()
    if compiler is None:
        _count("fallbacks")
        if not _warned:
            _warned = True
            tried = os.environ.get("CC") or "cc, gcc"
            warnings.warn(f"no working C compiler found (tried {tried}); symrotor falls back "
                          "to CasADi's virtual machine, which is several times slower. "
                          "Install gcc or set CC to a working compiler.",
                          CompilerUnavailableWarning, stacklevel=3)
    return compiler


def _lookup(directory: Path, name: str, stem: str, expected) -> ca.Function | None:
    """A complete, valid cache entry loaded without writing anything (else None)."""
    lib, checksum = directory / f"{stem}.so", directory / f"{stem}.sha256"
    if lib.exists() and _valid_entry(lib, checksum):
        return _load(name, lib, expected)
    return None


def _fallback_directory() -> Path | None:
    """The temporary cache of this process (created once), or None if none can be made."""
    with _fallback_lock:
        if _fallback["dir"] is None and not _fallback["failed"]:
            try:
                _fallback["dir"] = Path(tempfile.mkdtemp(prefix="symrotor-cache-"))
            except OSError:
                _fallback["failed"] = True
        return _fallback["dir"]


def _warn_unwritable(directory: Path, exc: OSError, fallback: Path | None) -> None:
    with _fallback_lock:
        if _fallback["warned"]:
            return
        _fallback["warned"] = True
    instead = (f"compiled libraries go to the temporary directory {fallback} for this "
               "process" if fallback is not None else
               "CasADi's virtual machine is used (slower) for what is not in the cache")
    warnings.warn(f"symrotor: the compile cache {directory} cannot be written "
                  f"({exc.strerror or exc}); {instead}. Set SYMROTOR_CACHE_DIR to a writable "
                  "directory to keep the libraries, or SYMROTOR_JIT=0 to use the virtual "
                  "machine without compiling.", CacheUnavailableWarning, stacklevel=4)


def _cached_library(name: str, key: str, compiler: list[str], make,
                    expected: ca.Function | None = None) -> ca.Function:
    """Load cache entry ``name-key``, or build it from ``make() -> (fun, source)``.

    ``expected``: when known, a loaded library must have its numbers of inputs and
    outputs (else the entry is rebuilt). A directory that cannot be written is replaced
    by the process's temporary cache, and that by the uncompiled Function."""
    stem = f"{name}-{key}"
    primary = cache_dir()
    directories = [primary] + ([_fallback["dir"]] if _fallback["dir"] is not None else [])
    for directory in directories:  # reading takes no lock and writes nothing
        loaded = _lookup(directory, name, stem, expected)
        if loaded is not None:
            _count("hits")
            return loaded
    built: dict = {}
    error = None
    directory = primary if _fallback["dir"] is None else _fallback["dir"]
    while directory is not None:
        try:
            loaded = _build_entry(directory, name, stem, compiler, make, expected, built)
        except OSError as exc:
            error = error or exc
            directory = _fallback_directory() if directory == primary else None
            continue
        if error is not None:
            _warn_unwritable(primary, error, directory)
        return loaded
    _warn_unwritable(primary, error, None)
    _count("fallbacks")
    return built["fun"] if "fun" in built else make()[0]


def _build_entry(directory: Path, name: str, stem: str, compiler, make, expected,
                 built: dict) -> ca.Function:
    """Build (under the entry's lock) and load one cache entry in ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    lib, checksum = directory / f"{stem}.so", directory / f"{stem}.sha256"
    with _EntryLock(directory / f"{stem}.lock"):
        corrupt = False
        if lib.exists():  # another process may have built it while we waited
            if _valid_entry(lib, checksum):
                loaded = _load(name, lib, expected)
                if loaded is not None:
                    _count("hits")
                    return loaded
            corrupt = True
            log.warning("cache entry %s is corrupt; rebuilding it", lib)
        if "fun" not in built:
            built["fun"], built["source"] = make()
        _count("misses")
        if corrupt:
            _count("rebuilds")
        _build(built["fun"], built["source"], compiler, lib, checksum)
    loaded = _load(name, lib, built["fun"])
    if loaded is None:
        raise RuntimeError(f"compiled library {lib} for {name} could not be loaded")
    return loaded


@dataclass(frozen=True)
class DeferredFunction:
    """A Function to compile that is built only when the cache has no library for it.

    For Functions that are expensive to form or to generate code for (the
    helicopter's Jacobians: common-subexpression merging and code generation of an
    11 MB source), a cheap ``identity`` of what they are made of replaces the generated
    source as the cache key, so a warm cache loads the library without building
    anything.

    Attributes
    ----------
    name : str
        Name of the Function ``build`` returns.
    identity : str or None
        Determines the Function completely: e.g. a digest of the serialized Functions
        it is derived from (:attr:`symrotor.model.SymbolicModel.definition_digest`)
        plus a tag of the recipe (change the tag when the recipe changes). The
        compiler, flags and CasADi version are added to the key. None when no such
        identity is known: the Function is then built at once and keyed by its
        generated source, as a plain Function is.
    build : callable
        ``build() -> casadi.Function`` named ``name``.
    """

    name: str
    identity: str | None
    build: Callable[[], ca.Function]

    def __post_init__(self):
        if self.identity is not None and (not isinstance(self.identity, str)
                                          or not self.identity):
            raise ValueError(f"identity must be a non-empty string or None, got "
                             f"{self.identity!r}")
        if not callable(self.build):
            raise ValueError("build must be callable: build() -> casadi.Function")

    def function(self) -> ca.Function:
        """Build the Function (checks its name)."""
        fun = self.build()
        if not isinstance(fun, ca.Function) or fun.name() != self.name:
            raise ValueError(f"build() must return a casadi.Function named {self.name!r}")
        return fun


def compiled(fun, *, jit: bool = True) -> ca.Function:
    """Return ``fun`` evaluated by compiled C code, cached on disk.

    Parameters
    ----------
    fun : casadi.Function or DeferredFunction
        Any code-generatable Function (SX or MX; no Callbacks), or the recipe of one
        (built only on a cache miss, keyed by its identity when it has one).
    jit : bool
        False returns the Function unchanged (as does ``SYMROTOR_JIT=0``).

    Returns
    -------
    casadi.Function
        Same name, inputs and outputs as the Function; the Function itself when
        compilation is disabled or no C compiler works (then a
        :class:`CompilerUnavailableWarning` is issued once per process).
    """
    deferred = isinstance(fun, DeferredFunction)
    if not deferred and not isinstance(fun, ca.Function):
        raise TypeError(f"fun must be a casadi.Function or DeferredFunction, got "
                        f"{type(fun).__name__}")
    if deferred and fun.identity is None:  # nothing cheaper than the source to key it by
        fun, deferred = fun.function(), False
    if not jit or not jit_enabled():
        return fun.function() if deferred else fun
    compiler = _working_compiler()
    if compiler is None:
        return fun.function() if deferred else fun
    if deferred:
        def make():
            built = fun.function()
            return built, _generate_source(built)

        key = _entry_key("deferred\0" + fun.identity, compiler)
        return _cached_library(fun.name, key, compiler, make)
    source = _generate_source(fun)
    return _cached_library(fun.name(), _entry_key(source, compiler), compiler,
                           lambda: (fun, source), expected=fun)


def compiled_all(funs, *, jit: bool = True) -> list:
    """:func:`compiled` for several Functions, with their C compiles run at the same time.

    Parameters
    ----------
    funs : iterable of casadi.Function or DeferredFunction
    jit : bool
        As for :func:`compiled`.

    Returns
    -------
    list of casadi.Function
        ``compiled(f)`` for each ``f``, in order.

    Notes
    -----
    The compiler runs in subprocesses, so threads overlap them (at most one per CPU):
    on two cores the first run of the helicopter's two rate functions takes about half
    the wall time of compiling them one after the other (benchmarks/first_run.py).
    Cache hits are not slowed down.
    """
    funs = list(funs)
    if len(funs) < 2:
        return [compiled(f, jit=jit) for f in funs]

    def work(fun):
        _print_style.whole_lines = True
        return compiled(fun, jit=jit)

    pool = ThreadPoolExecutor(max_workers=min(len(funs), os.cpu_count() or 1))
    try:
        return list(pool.map(work, funs))
    except BaseException:  # Ctrl-C reaches this thread only: stop the workers' compilers
        _kill_active_compilers()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
