"""The ``symrotor`` command line and its one error policy.

Adding a command
----------------
Subcommands live in ``design/commands/<name>.py`` and are discovered here, so adding
one needs no edit of this file. A command module defines

* ``HELP``: one line;
* ``add_arguments(parser)``: its options, with the argument types of
  :mod:`design.cli_checks` (``knots``, ``airspeed_list``, ``number(...)``,
  ``integer(...)``, ``input_file``, ``output_file``, ``output_directory``), so that a
  malformed value stops the command while parsing (exit 2, the message names the
  option);
* ``run(args) -> int``: first the checks that need the configuration
  (``cli_checks.configuration``, ``cli_checks.checked_airspeeds``, raising
  ``ValidationError``), then the work; the JSON document goes through
  :func:`emit_json`, files are written through :func:`write_outputs`, and the return
  value is the exit code (0, 1 or 3). Everything else is handled here: a command
  catches an exception only to add to its output (e.g. the JSON of a failed trim).

The policy (the README and docs/architecture.md list it for users)
-----------------------------------------------------------------
Exit codes: 0 success; 1 a computation failed (a ``SymrotorError`` other than bad
input, a file that could not be written, an unexpected error); 2 bad usage (argparse
errors, ``ValidationError`` from any check, a missing or invalid configuration);
3 a study case whose closed-loop simulation diverged (its JSON is still printed);
130 interrupted by Ctrl-C (what was finished is kept). Errors are one line on stderr,
``symrotor <command>: error: <message>``, never a traceback (``SYMROTOR_TRACEBACK=1``
shows it for unexpected errors). With ``--json``, stdout holds exactly one JSON
document, or nothing on a usage error: during the command both ``sys.stdout`` and the
process's file descriptor 1 (where CasADi and IPOPT print) go to stderr, and the
document is printed at the end, also when writing a file failed afterwards.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import pkgutil
import sys
import traceback

from symrotor.core import interrupt
from symrotor.core.errors import SymrotorError, ValidationError

from . import commands as _commands

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

# Documents emitted by the running command (printed by main when it ends).
_pending: list[list[dict]] = []


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("symrotor")
    except PackageNotFoundError:  # running from a source tree without install
        return "0.1.0+src"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="symrotor",
        description="Rotorcraft aeromechanics on CasADi: model, trim, Floquet analysis, "
        "HHC/IBC design (Lovera, Colaneri, Malpica, Celi, ERF 2003).",
        epilog="Exit codes: 0 success, 1 failed computation, 2 bad usage, 3 diverged "
               "study case, 130 interrupted (Ctrl-C).",
    )
    parser.add_argument("--version", action="version", version=f"symrotor {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{_commands.__name__}.{info.name}")
        name = getattr(module, "NAME", info.name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def emit_json(doc: dict) -> None:
    """Print the command's JSON document on stdout (when the command ends, see above)."""
    if _pending:
        _pending[-1].append(doc)
    else:  # called outside main(): print at once
        print(json.dumps(doc))


def write_outputs(command: str, writes) -> bool:
    """Write each output; a failure is reported and the others are still written.

    Parameters
    ----------
    command : str
        ``args.command``, for the messages.
    writes : iterable of (option, path, write)
        ``write()`` writes ``path`` (the option that named it, e.g. ``"--save"``).

    Returns
    -------
    bool
        True if every write succeeded (a command returns ``EXIT_FAILED`` otherwise).
    """
    ok = True
    for option, path, write in writes:
        if path is None:
            continue
        try:
            write()
        except OSError as exc:
            ok = False
            _error(command, f"{option}: {path} was not written: {exc.strerror or exc} (the "
                            "result is printed above)")
    return ok


def _error(command: str | None, message: str) -> None:
    prog = f"symrotor {command}" if command else "symrotor"
    print(f"{prog}: error: {message}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def _stdout_to_stderr(enabled: bool):
    """While the command runs under ``--json``, everything printed goes to stderr: Python's
    ``sys.stdout`` and the process's file descriptor 1 (C libraries print there)."""
    if not enabled:
        yield
        return
    saved_stdout = sys.stdout
    with contextlib.suppress(Exception):
        saved_stdout.flush()
    saved_fd = None
    with contextlib.suppress(OSError):
        saved_fd = os.dup(1)
        os.dup2(2, 1)
    sys.stdout = sys.stderr
    try:
        yield
    finally:
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        sys.stdout = saved_stdout
        if saved_fd is not None:
            os.dup2(saved_fd, 1)
            os.close(saved_fd)


def run_command(args) -> int:
    """Run a parsed command under the error policy; returns the exit code."""
    command = args.command
    docs: list[dict] = []
    _pending.append(docs)
    try:
        with _stdout_to_stderr(bool(getattr(args, "json", False))):
            code = _run_guarded(args, command)
    finally:
        _pending.pop()
    for doc in docs:  # the document is printed whatever happened after it was made
        print(json.dumps(doc), flush=True)
    return code


def _run_guarded(args, command: str) -> int:
    try:
        with interrupt.watch():  # a Ctrl-C that CasADi swallowed still stops the command
            code = int(args._run(args) or 0)
            interrupt.check()
        return code
    except KeyboardInterrupt:
        out = getattr(args, "out", None)
        kept = f"; what was finished is kept in {out}" if out else ""
        print(f"symrotor {command}: interrupted (Ctrl-C){kept}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except ValidationError as exc:
        _error(command, str(exc))
        return EXIT_USAGE
    except SymrotorError as exc:
        _error(command, str(exc))
        return EXIT_FAILED
    except OSError as exc:
        _error(command, f"file error: {exc}")
        return EXIT_FAILED
    except Exception as exc:  # a bug or an unforeseen failure: one line, not a traceback
        if os.environ.get("SYMROTOR_TRACEBACK", "").strip() not in ("", "0"):
            traceback.print_exc()
        _error(command, f"{type(exc).__name__}: {exc} (unexpected; set SYMROTOR_TRACEBACK=1 "
                        "for the traceback)")
        return EXIT_FAILED


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the command; returns the exit code (see the module doc).

    ``--help`` and ``--version`` exit through ``SystemExit(0)``, as argparse does.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        if exc.code in (0, None):
            raise
        return EXIT_USAGE  # argparse has printed the usage and the message
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return EXIT_OK
    return run_command(args)


if __name__ == "__main__":
    # ``python -m design.cli`` runs this file as __main__, a second copy of the module
    # beside the design.cli that the commands import: call that one's main, whose
    # pending JSON documents are the ones emit_json fills (else they went to stderr).
    from design.cli import main as _imported_main

    sys.exit(_imported_main())
