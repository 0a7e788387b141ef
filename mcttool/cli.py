"""The ``mcttool`` console command.

Each topic module contributes its sub-commands through a ``register(subparsers)`` function; this
file only assembles them. Every sub-command that prints results accepts ``--json`` and then prints
exactly one JSON object on stdout (progress and log lines go to stderr).

One error path: bad input and unreadable or unwritable files end as one line
``mcttool CMD: error: ...`` on stderr and exit code 1, argument errors included; Ctrl-C ends as
one line and exit code 130; a reader that closes the pipe early (``mcttool ... | head``) ends it
silently with 141 (128 + SIGPIPE, as a shell reports a tool killed by the signal); anything else
is a bug and ends as one line naming the exception, exit code 3. ``--debug`` re-raises instead,
with the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from mcttool.cli_util import InputError

# Modules that contribute sub-commands, in help order. Each defines ``register(subparsers)``.
COMMAND_MODULES: tuple[str, ...] = (
    "mcttool.plant.cli",      # build, regen, trim, linearize, simulate, calibrate, study
    "mcttool.ocean.cli",      # ocean synth|describe|qc|fit|forecast
    "mcttool.planning.cli",   # plan train|evaluate
    "mcttool.control.cli",    # track
    "mcttool.sweep.cli",      # sweep SPEC.toml (Dask)
)

#: Exit codes (documented in docs/cli.md).
EXIT_OK, EXIT_INPUT, EXIT_BUG, EXIT_INTERRUPTED, EXIT_PIPE = 0, 1, 3, 130, 141

#: What bad input and I/O raise once it reaches the command line: a value out of range, a missing
#: or unreadable file (the readers turn a file's own parsing errors into ``ValueError`` naming
#: the file, see :func:`mcttool.cli_util.reading`), a solver that gave up on the request.
INPUT_ERRORS = (ValueError, OSError, RuntimeError, InputError)


class _ArgumentError(Exception):
    """An argument the parser refused (raised instead of argparse's exit with status 2)."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors take the one error path (exit code 1, not 2)."""

    def error(self, message: str):  # noqa: D102 (argparse's hook)
        raise _ArgumentError(self.prog, message)


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every registered sub-command."""
    parser = Parser(
        prog="mcttool",
        description="Model, trim, plan and control a buoyancy-controlled marine current turbine.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            # Only a module that is not written yet may be absent; a broken import must surface.
            if exc.name != name:
                raise
            continue
        module.register(sub)
    _add_debug(parser, top=True)
    return parser


def _add_debug(parser: argparse.ArgumentParser, top: bool = False) -> None:
    """``--debug`` on the top-level parser and on every sub-command (before or after it)."""
    parser.add_argument("--debug", action="store_true",
                        default=False if top else argparse.SUPPRESS,
                        help="on an error, show the Python traceback instead of one line")
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                _add_debug(child)


def _command_name(args: argparse.Namespace) -> str:
    """``study``, ``ocean qc``, ``plan train``: the words the user typed."""
    words = [getattr(args, "command", None)]
    words += [getattr(args, k, None) for k in ("ocean_command", "plan_command")]
    return " ".join(w for w in words if w)


def _silence_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's final flush of what is still
    buffered for a closed pipe does not fail a second time."""
    try:
        sys.stdout.flush()
    except (BrokenPipeError, OSError, ValueError):
        pass
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass    # a stdout without a file descriptor (a test's capture) needs nothing


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mcttool`` command; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        print(f"{exc.prog}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    name = f"mcttool {_command_name(args)}"
    empty = _empty_argument(argv)
    if empty is not None:
        print(f"{name}: error: {empty}", file=sys.stderr)
        return EXIT_INPUT
    if args.debug:
        return int(args.func(args) or 0)
    try:
        rc = args.func(args)
    except KeyboardInterrupt as exc:
        detail = f": {_one_line(exc)}" if str(exc) else ""
        print(f"{name}: interrupted{detail}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_PIPE
    except INPUT_ERRORS as exc:
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except Exception as exc:  # a bug: named in one line, the traceback with --debug
        print(f"{name}: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(a bug; rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_BUG
    return int(rc or 0)


def _empty_argument(argv: list[str]) -> str | None:
    """The message for an empty argument (``--out ""``), None if there is none: a path read
    from it would be ``.``, the current folder, which nobody means."""
    for i, arg in enumerate(argv):
        if not arg.strip():
            option = argv[i - 1] if i and argv[i - 1].startswith("-") else None
            if option and "=" not in option:
                return f"{option} is given an empty value {arg!r}; give a value or leave it out"
            return f"argument {i + 1} is empty ({arg!r}); give a value or leave it out"
    for arg in argv:        # --out= (the same, in one word)
        if arg.startswith("--") and arg.endswith("=") and len(arg) > 3:
            return f"{arg[:-1]} is given an empty value; give a value or leave it out"
    return None


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (an OSError with its file name)."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
