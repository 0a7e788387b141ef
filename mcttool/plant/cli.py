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

    Returns the exit code and the generator's JSON report (``written`` or ``stale`` files).
    """
    from mcttool.plant.backends import generated_dir

    out_dir = Path(out_dir) if out_dir else generated_dir()
    env = dict(os.environ, PYTHONHASHSEED="0")
    cmd = [sys.executable, "-m", "mcttool.derivation.codegen", str(out_dir)]
    if check:
        cmd.append("--check")
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"code generation failed:\n{proc.stderr[-4000:]}")
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    return proc.returncode, report


def _cmd_regen(args) -> int:
    rc, report = run_regen(args.out, check=args.check)
    if args.json:
        emit_json({"check": bool(args.check), **report})
    elif args.check:
        if rc:
            print("generated/ is stale; these files differ from what derivation/ produces:")
            for name in report["stale"]:
                print(f"  {name}")
            print("run `mcttool regen` to rewrite them")
        else:
            print("generated/ matches derivation/")
    else:
        print(f"wrote {len(report['written'])} files: {', '.join(report['written'])}")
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
