"""The ``mcttool`` console command.

Each topic module contributes its sub-commands through a ``register(subparsers)`` function; this
file only assembles them. Every sub-command that prints results accepts ``--json`` and then prints
exactly one JSON object on stdout (progress and log lines go to stderr).
"""

from __future__ import annotations

import argparse
import importlib
import sys

# Modules that contribute sub-commands, in help order. Each defines ``register(subparsers)``.
COMMAND_MODULES: tuple[str, ...] = (
    "mcttool.plant.cli",      # regen, trim, linearize, simulate, study (plant part)
    "mcttool.ocean.cli",      # ocean synth|qc|fit|forecast
    "mcttool.planning.cli",   # plan train|evaluate
    "mcttool.control.cli",    # track
    "mcttool.sweep.cli",      # sweep SPEC.toml (Dask)
)


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mcttool`` command; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = args.func(args)
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"mcttool {args.command}: error: {exc}", file=sys.stderr)
        return 1
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
