"""``mcttool sweep SPEC.toml``: expand a sweep spec into runs and execute them with Dask."""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import sys
import threading
from pathlib import Path

from mcttool.cli_util import InputError, add_force_flag, add_json_flag, check_out_dir, emit_json

#: After Ctrl-C the sweep gets this long to close its cluster before the process ends hard, s
#: (a choice: under the 10 s a user waits for Ctrl-C to take effect).
INTERRUPT_GRACE_S = 6.0


def register(subparsers) -> None:
    """Add ``sweep`` to the top-level parser."""
    p = subparsers.add_parser(
        "sweep", help="grid / random sweeps and Monte Carlo studies, run on Dask",
        description="Expand SPEC.toml (a base scenario plus [grid] axes and/or a [random] "
                    "design) into independent runs and execute them on a dask.distributed "
                    "cluster: a LocalCluster sized to this machine unless --scheduler names a "
                    "running one. One NetCDF file per run in OUT/runs/, the aggregate in "
                    "OUT/sweep.nc and OUT/sweep_summary.json. Runs already on disk are not "
                    "redone; a failed run is recorded and the others complete (exit code 1).")
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="sweep spec (see the user guide)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: sweep-<spec name> in the current folder)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of a running Dask scheduler (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the LocalCluster (default: the machine's cores)")
    p.add_argument("--threads-per-worker", type=int, default=None,
                   help="threads per LocalCluster worker (default 1)")
    p.add_argument("--serial", action="store_true",
                   help="run in this process, one run after another (no Dask)")
    add_force_flag(p, "sweep.nc and sweep_summary.json in an --out folder that is not an earlier "
                      "sweep's (its other files are left alone)")
    add_json_flag(p)
    p.set_defaults(func=_sweep)


def _sweep(args) -> int:
    from mcttool.sweep.runner import progress_printer, run_sweep
    from mcttool.sweep.spec import load_spec

    for name in ("workers", "threads_per_worker"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise ValueError(f"--{name.replace('_', '-')} {v} must be >= 1")
    if args.scheduler is not None:
        _check_scheduler(args.scheduler)
    spec = load_spec(args.spec)
    if args.out is None and Path(spec.name).name != spec.name:
        # the default folder is named after the spec: a name with a folder in it would put
        # the sweep elsewhere
        raise InputError(f"sweep name {spec.name!r} is not a folder name (it holds a path "
                         "separator or is '.' or '..'); pass --out DIR, or name the sweep "
                         "without one")
    out = _check_sweep_out(check_out_dir(args.out or Path(f"sweep-{spec.name}")), args.force)
    n = len(spec.runs)
    where = ("serially" if args.serial else f"on {args.scheduler}" if args.scheduler
             else "on a LocalCluster")
    show = progress_printer()

    def progress(event: dict) -> None:
        # the runner reports the resumed runs first, once its checks passed: a refused sweep
        # prints its error alone
        if "resumed" in event:
            print(f"sweep {spec.name!r}: {n} {spec.kind} runs on "
                  + " x ".join(f"{d} ({len(v)})" for d, v in spec.dims)
                  + f", {where}; output {out}", file=sys.stderr, flush=True)
        show(event)

    with _Interruptible(out):
        summary = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                            threads_per_worker=args.threads_per_worker, serial=args.serial,
                            progress=progress)
    rate = summary["runs_per_minute"]
    print(f"{summary['n_done']}/{summary['n_runs']} runs done ({summary['n_resumed']} from disk, "
          f"{summary['n_executed']} run now"
          + (f", {rate:.1f} runs/min" if rate else "") + f"), {summary['n_failed']} failed; "
          f"wrote {out / 'sweep.nc'} and {out / 'sweep_summary.json'}", file=sys.stderr)
    for f in summary["failed"]:
        print(f"  failed {f['run_id']}: {f['error']}", file=sys.stderr)
    if args.json:
        emit_json({k: v for k, v in summary.items() if k != "runs"}
                  | {"summary_file": str(out / "sweep_summary.json")})
    return 1 if summary["n_failed"] else 0


#: The files a sweep writes at the top of its folder (its runs go into ``runs/``).
SWEEP_FILES = ("sweep.nc", "sweep_summary.json")


def _check_scheduler(address: str) -> None:
    """``--scheduler`` as Dask reads an address (a known scheme; host and port where the
    scheme has them), before the spec is read or anything is written."""
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import backends

    scheme, location = parse_address(address)
    try:
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r}; known: {', '.join(sorted(backends))}")
        if scheme in ("tcp", "tls", "ws", "wss"):
            _, port = parse_host_port(location)
            if not 1 <= port <= 65535:
                raise ValueError(f"port {port} is outside [1, 65535]")
    except ValueError as exc:
        raise InputError(f"--scheduler {address!r} is not a Dask scheduler address ({exc}); "
                         "give SCHEME://HOST:PORT, e.g. tcp://10.0.0.5:8786") from None


def _check_sweep_out(out: Path, force: bool) -> Path:
    """``out`` if a sweep may write there: new, an earlier sweep's folder (the same command
    resumes it) or one whose :data:`SWEEP_FILES` are absent; a study's folder or files of those
    names that no sweep wrote are replaced only with ``force``."""
    runs = out / "runs"
    if runs.exists() and not runs.is_dir():     # where the runs go: not replaced even with force
        raise InputError(f"--out {out}: {runs} is a file; the sweep writes its runs into a "
                         "folder of that name: move it, or give another --out")
    if force or not out.is_dir():
        return out
    if (out / "mcttool-study.json").exists():
        raise InputError(f"--out {out} holds an mcttool study (mcttool-study.json); give another "
                         "folder, or pass --force to write the sweep beside it")
    taken = [n for n in SWEEP_FILES if (out / n).exists()]
    if taken and not _is_sweep_summary(out / "sweep_summary.json"):
        raise InputError(f"--out {out} already holds {', '.join(taken)}, not an mcttool sweep's; "
                         f"pass --force to replace {'them' if len(taken) > 1 else 'it'}")
    return out


def _is_sweep_summary(path: Path) -> bool:
    """True for a ``sweep_summary.json`` a sweep wrote (:func:`mcttool.sweep.runner.run_sweep`)."""
    import json

    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(summary, dict) and {"kind", "n_runs", "runs", "axes"} <= summary.keys()


class _Interruptible:
    """Ctrl-C during a sweep: the LocalCluster's worker processes stopped at once, the
    half-written files removed, one line, and the process gone within the grace time.

    Finished runs are complete files in ``OUT/runs`` (written under a temporary name and
    renamed), so the same command resumes them.
    """

    def __init__(self, out: Path):
        self.out = Path(out)
        self._previous = None
        self._timer = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_interrupt)
        return self

    def __exit__(self, exc_type, exc, tb):
        if self._timer is not None:
            self._timer.cancel()
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if isinstance(exc, KeyboardInterrupt):
            removed = self._remove_parts()
            raise KeyboardInterrupt(
                f"finished runs kept in {self.out / 'runs'}"
                + (f", {removed} half-written file(s) removed" if removed else "")
                + "; the same command resumes the sweep") from exc
        return False

    def _on_interrupt(self, signum, frame):
        # the cluster's shutdown messages would bury the one line the user needs
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        for child in multiprocessing.active_children():   # the LocalCluster's workers
            child.kill()
        self._timer = threading.Timer(INTERRUPT_GRACE_S, self._hard_exit)
        self._timer.daemon = True
        self._timer.start()
        signal.signal(signal.SIGINT, self._hard_exit_on_signal)   # a second Ctrl-C: now
        raise KeyboardInterrupt

    def _hard_exit_on_signal(self, signum, frame):
        self._hard_exit()

    def _hard_exit(self):
        removed = self._remove_parts()
        print(f"mcttool sweep: interrupted: finished runs kept in {self.out / 'runs'}"
              + (f", {removed} half-written file(s) removed" if removed else "")
              + "; the same command resumes the sweep", file=sys.stderr, flush=True)
        for child in multiprocessing.active_children():
            child.kill()
        os._exit(130)

    def _remove_parts(self) -> int:
        """Remove the ``*.part`` files the runner writes before renaming (never a finished run)."""
        n = 0
        for path in list(self.out.glob("*.part")) + list((self.out / "runs").glob("*.part")):
            path.unlink(missing_ok=True)
            n += 1
        return n
