"""Plant sub-commands: ``regen``, ``simulate``, ``trim``, ``linearize``, ``study`` (plant part)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from mcttool.cli_util import InputError, add_force_flag, add_json_flag, check_out_dir, emit_json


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


def _check_regen_target(out: Path, force: bool) -> None:
    """A folder ``regen --out`` may write into: new, empty or an earlier regen's (its
    ``manifest.json`` is the generator's); another non-empty folder only with ``force``."""
    if force or not out.is_dir() or not any(out.iterdir()):
        return
    try:
        manifest = json.loads((out / "manifest.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        manifest = None
    if not (isinstance(manifest, dict) and {"generator_version", "file_sha256"} <= manifest.keys()):
        raise InputError(f"--out {out} holds files but no manifest.json of mcttool regen; give a "
                         "new or empty folder, or pass --force to write the generated files "
                         "into it")


def _cmd_regen(args) -> int:
    if args.out is not None:
        check_out_dir(args.out)
        if not args.check:
            _check_regen_target(args.out, args.force)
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


#: What ``mcttool build`` compiles by default: the study's lumped plant, the quasi-static plant
#: of trims and linearisations (``study design-point``), and the MPC kernels.
BUILD_DEFAULT = ("lumped", "quasi_static")


def build_libraries(cables=BUILD_DEFAULT) -> list[dict]:
    """Compile (or find already compiled) the plant libraries of ``cables``, the MPC kernels and
    the speed-quantile kernel into the cache, the compilers running side by side; one record
    per library."""
    import time
    from concurrent.futures import ThreadPoolExecutor

    from mcttool.control.kernels import library_file
    from mcttool.ocean.gp_components import quantile_library_file
    from mcttool.plant.backends import compile_library, variants

    kernels = {"mpc_kernels": library_file, "speed_quantiles": quantile_library_file}

    def one(name):
        t0 = time.perf_counter()
        if name in kernels:
            lib = kernels[name]()
            path = None if lib is None else str(lib)
        else:
            path = str(compile_library(name))
        return {"name": name, "path": path, "seconds": round(time.perf_counter() - t0, 2)}

    known = variants()
    for name in cables:
        if name not in known:
            raise ValueError(f"--cable {name!r} must be one of {', '.join(known)}")
    names = list(dict.fromkeys(cables)) + list(kernels)
    with ThreadPoolExecutor(max_workers=max(1, min(len(names), os.cpu_count() or 1))) as pool:
        return list(pool.map(one, names))


def _cmd_build(args) -> int:
    from mcttool.plant.backends import cflags

    flags = list(cflags())
    records = build_libraries(tuple(args.cable) if args.cable else BUILD_DEFAULT)
    if args.json:
        emit_json({"libraries": records, "cflags": flags})
    else:
        for r in records:
            where = r["path"] or "not compiled (no C compiler: the numpy twins are used)"
            print(f"{r['name']}: {where} ({r['seconds']:.1f} s)")
        print(f"flags: {' '.join(flags)}")
    return 0


def register(sub) -> None:
    """Add the plant sub-commands."""
    p = sub.add_parser("build", help="compile the plant's C libraries and the MPC kernels into "
                                     "the cache (make install runs it; later runs reuse them)")
    p.add_argument("--cable", action="append", default=None, metavar="VARIANT",
                   help="a generated cable variant to compile (repeatable; default: "
                        f"{', '.join(BUILD_DEFAULT)})")
    add_json_flag(p)
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("regen", help="regenerate CasADi and C code from the SymPy derivation")
    p.add_argument("--check", action="store_true",
                   help="exit non-zero naming the stale files instead of writing")
    p.add_argument("--out", type=Path, default=None, help="target folder (default: generated/)")
    add_force_flag(p, "files of the generated names in a non-empty --out folder that holds no "
                      "earlier regen")
    add_json_flag(p)
    p.set_defaults(func=_cmd_regen)

    from mcttool.plant import cli_trim  # trim, linearize, simulate, study

    cli_trim.register(sub)
