"""Plant sub-commands: ``regen``, ``simulate``, ``trim``, ``linearize``, ``study`` (plant part)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from mcttool.cli_util import add_json_flag, emit_json


def run_regen(out_dir: Path | None = None, check: bool = False) -> tuple[int, dict]:
    """Run the code generator in a subprocess with ``PYTHONHASHSEED=0`` (deterministic output).

    The subprocess imports ``mcttool.derivation`` from the same tree as this process (``-P``
    keeps the working directory off its path); the default target is ``mcttool.generated`` as
    this process imports it, i.e. the code the plant loads.

    Returns the exit code and the generator's JSON report (``written`` or ``stale`` files, and
    the ``derivation`` and ``generated`` folders it used).
    """
    import importlib.util

    from mcttool.plant.backends import generated_dir

    out_dir = Path(out_dir) if out_dir else generated_dir()
    env = dict(os.environ, PYTHONHASHSEED="0")
    cmd = [sys.executable, "-P", "-m", "mcttool.derivation.codegen", str(out_dir)]
    if check:
        cmd.append("--check")
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"code generation failed:\n{proc.stderr[-4000:]}")
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    here = Path(importlib.util.find_spec("mcttool.derivation").origin).resolve().parent
    if Path(report["derivation"]) != here:
        raise RuntimeError(f"the code generator imported derivation/ from {report['derivation']}, "
                           f"this process from {here}; run mcttool from one tree")
    return proc.returncode, report


def _cmd_regen(args) -> int:
    rc, report = run_regen(args.out, check=args.check)
    trees = f"{report['generated']} against {report['derivation']}"
    if args.json:
        emit_json({"check": bool(args.check), **report})
    elif args.check:
        if rc:
            print(f"generated code is stale ({trees}); these files differ from what the "
                  "derivation produces:")
            for name in report["stale"]:
                print(f"  {name}")
            print("run `mcttool regen` to rewrite them")
        else:
            print(f"generated code matches the derivation ({trees})")
    else:
        print(f"wrote {len(report['written'])} files into {report['generated']} from "
              f"{report['derivation']}: {', '.join(report['written'])}")
    return rc


def register(sub) -> None:
    """Add the plant sub-commands."""
    p = sub.add_parser("regen", help="regenerate CasADi and C code from the SymPy derivation")
    p.add_argument("--check", action="store_true",
                   help="exit non-zero naming the stale files instead of writing")
    p.add_argument("--out", type=Path, default=None, help="target folder (default: generated/)")
    add_json_flag(p)
    p.set_defaults(func=_cmd_regen)

    from mcttool.plant import cli_trim  # trim, linearize, simulate, study

    cli_trim.register(sub)
