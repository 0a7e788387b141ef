"""Execute a sweep's runs (serially or on Dask), write one file per run, aggregate, resume.

Layout of the output folder ``OUT``:

* ``runs/<id>.nc`` -- one NetCDF file per finished run; ``<id>`` is the run's stable hash
  (:func:`mcttool.sweep.spec.run_id`). Its attributes hold the run's parameters
  (``sweep_parameters``, JSON, and one ``param_*`` attribute per scalar parameter) and metrics
  (``sweep_metrics``, JSON). Written to a temporary name and renamed, so a file that exists is
  complete;
* ``runs/<id>.error.json`` -- a run that failed: its parameters, the error and the traceback;
* ``sweep.nc`` -- every run's metrics on one dimension per swept axis (``sample`` for a random
  design), NaN where a run failed, plus ``status`` and ``run_id``;
* ``sweep_summary.json`` -- axes, counts (runs, done, resumed, executed, failed with their
  errors), per-run metrics, wall time, runs per minute and the workers.

A restarted sweep reads what is on disk: a run whose file exists, opens and carries its own ID
is not run again; failed runs are tried again (a failure is not a result).

Every run is :func:`execute_run` ``(kind, parameters)``: a pure function of its parameters
(the sensor noise, the sea, the turbulence, the forecast errors and the random design are all
seeded from them), so its numbers do not depend on the worker or the order. The workers return
the run's dataset and metrics; the client writes the files, so a remote cluster needs no shared
file system.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path
from typing import Callable

import numpy as np
import xarray as xr

from mcttool.cli_util import json_text
from mcttool.sim.executor import client_info, open_client, single_threaded
from mcttool.sweep.spec import SAMPLE_DIM, RunPoint, SweepSpec, study_config

#: Metrics that measure the machine, not the run (left out when comparing runs).
TIMING_METRICS = ("wall_s", "cpu_s")

# Per-process parts that do not change between runs (the workers keep them): the fields, the
# fitted forecasters (a GP fit takes 10-35 s), the controller and the plant, per RunParts.key.
_PARTS: dict = {}


def _namespace(p: dict, ns: str) -> dict:
    return {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith(ns + ".")}


def _params(p: dict):
    """The turbine of a run: ``Params()`` with the run's ``params.NAME`` overrides (or None)."""
    from mcttool.params import Params

    overrides = _namespace(p, "params")
    return Params.preset("as_coded", **overrides) if overrides else None


def _parts(config, params=None):
    """Shared :class:`~mcttool.sim.run.RunParts` of runs whose configurations differ only in
    fields the parts do not read (:meth:`~mcttool.sim.run.RunParts.key`)."""
    from mcttool.sim.run import RunParts

    key = RunParts.key(config, params)
    if key not in _PARTS:
        if len(_PARTS) >= 32:      # a long sweep over many configurations: keep memory bounded
            _PARTS.clear()
        _PARTS[key] = RunParts(config, params)
    return _PARTS[key]


def _planner_run(p: dict) -> tuple[xr.Dataset, dict]:
    """Planner only on the true field (priced by the planning power model)."""
    import dataclasses

    from mcttool.planning.env import Episode
    from mcttool.planning.evaluate import run_planner
    from mcttool.planning.problem import PlanningSettings

    config = study_config(p)
    parts = _parts(config, _params(p))
    base = PlanningSettings.from_params(parts.params, **_namespace(p, "planning"))
    settings = dataclasses.replace(base.for_hours(config.hours),
                                   start_depth_m=config.start_depth_m)
    profile = config.profiles[0]
    truth = parts.truth(profile)
    planner = parts.planner(config.planners[0], settings)
    t0_s = config.day * 86400.0 + config.start_hour * 3600.0
    episode = Episode(truth, t0_s, parts.forecaster(profile), label=profile)
    r = run_planner(planner, episode, settings)
    ds = xr.Dataset(
        {"depth_m": ("instant", r.depths_m, {"units": "m", "long_name": "depth (positive down)"}),
         "net_kwh": ("step", r.net_kwh, {"units": "kWh", "long_name": "net energy of the step"}),
         "generated_kwh": ("step", r.generated_kwh, {"units": "kWh"}),
         "pump_kwh": ("step", r.pump_kwh, {"units": "kWh"})},
        coords={"time_s": ("instant", r.times_s, {"units": "s",
                                                  "long_name": "time since the field's start"})})
    metrics = {"energy_kwh": float(r.net_kwh.sum()), "generated_kwh": float(r.generated_kwh.sum()),
               "pump_kwh": float(r.pump_kwh.sum()), "mean_depth_m": float(np.mean(r.depths_m[1:])),
               "depth_changes": int(np.count_nonzero(np.diff(r.depths_m)))}
    return ds, metrics


def _closed_loop_run(p: dict) -> tuple[xr.Dataset, dict]:
    """The study's online run (:func:`mcttool.sim.run.run_one`) for one profile and planner."""
    from mcttool.sim.metrics import energy_metrics
    from mcttool.sim.run import run_one

    config = study_config(p)
    ds = run_one(config, config.profiles[0], config.planners[0], parts=_parts(config, _params(p)))
    metrics = energy_metrics(ds)
    metrics["planning_model_kwh"] = float(ds.attrs["planning_model_kwh"])
    return ds, metrics


def execute_run(kind: str, parameters: dict) -> dict:
    """Run one point of a sweep; never raises for a failing run.

    Parameters
    ----------
    kind : str
        ``"planner"`` or ``"closed_loop"``.
    parameters : dict
        The run's parameters (:attr:`mcttool.sweep.spec.RunPoint.parameters`).

    Returns
    -------
    dict
        ``status`` ("done" or "failed"), ``metrics`` (energy in kWh, depths in m, wall time
        in s), ``dataset`` (xarray.Dataset or None), ``error`` and ``traceback`` (failed runs),
        ``wall_s`` (s) and ``host`` (``hostname:pid`` of the process that ran it).
    """
    single_threaded()   # one core per task: the workers already fill the machine
    t0 = time.perf_counter()
    host = f"{platform.node()}:{os.getpid()}"
    try:
        if kind == "planner":
            ds, metrics = _planner_run(parameters)
        elif kind == "closed_loop":
            ds, metrics = _closed_loop_run(parameters)
        else:
            raise ValueError(f"kind {kind!r} is not 'planner' or 'closed_loop'")
    except Exception as exc:   # a failing run is a result of the sweep, not its end
        return {"status": "failed", "metrics": {}, "dataset": None,
                "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc(),
                "wall_s": time.perf_counter() - t0, "host": host}
    wall = time.perf_counter() - t0
    metrics.setdefault("wall_s", wall)
    return {"status": "done", "metrics": metrics, "dataset": ds, "error": None,
            "traceback": None, "wall_s": wall, "host": host}


def execute_runs(kind: str, parameter_list: list[dict]) -> list[dict]:
    """:func:`execute_run` for several runs in one task (short runs: less scheduling per run)."""
    return [execute_run(kind, p) for p in parameter_list]


# -- files -------------------------------------------------------------------------------------
def run_path(out: Path, run: RunPoint) -> Path:
    """``OUT/runs/<id>.nc``."""
    return Path(out) / "runs" / f"{run.run_id}.nc"


def error_path(out: Path, run: RunPoint) -> Path:
    """``OUT/runs/<id>.error.json``."""
    return Path(out) / "runs" / f"{run.run_id}.error.json"


def read_finished(out: Path, run: RunPoint) -> dict | None:
    """The metrics of a finished run from its file, or None (no file, unreadable, other ID)."""
    path = run_path(out, run)
    if not path.is_file():
        return None
    try:
        with xr.open_dataset(path) as ds:
            if ds.attrs.get("sweep_run_id") != run.run_id:
                return None
            return json.loads(ds.attrs["sweep_metrics"])
    except Exception:   # a truncated or foreign file: run it again
        return None


def _attr_value(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float, str)):
        return v
    return None


def write_run(out: Path, spec: SweepSpec, run: RunPoint, result: dict) -> Path:
    """Write a run's file (``.nc`` when done, ``.error.json`` when failed); returns its path."""
    runs = Path(out) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    if result["status"] != "done":
        path = error_path(out, run)
        record = {"run_id": run.run_id, "kind": spec.kind, "coords": run.coords,
                  "parameters": run.parameters, "error": result["error"],
                  "traceback": result["traceback"], "host": result.get("host"),
                  "wall_s": result.get("wall_s")}
        path.write_text(json.dumps(record, indent=1, default=list) + "\n")
        return path
    ds = result["dataset"]
    attrs = {"sweep_run_id": run.run_id, "sweep_kind": spec.kind, "sweep_name": spec.name,
             "sweep_parameters": json.dumps(run.parameters, sort_keys=True, default=list),
             "sweep_coords": json.dumps(run.coords, default=list),
             "sweep_metrics": json.dumps(result["metrics"]),
             "sweep_host": str(result.get("host"))}
    for k, v in run.parameters.items():
        v = _attr_value(v)
        if v is not None:
            attrs["param_" + k.replace(".", "_")] = v
    ds = ds.assign_attrs(attrs)
    path = run_path(out, run)
    part = path.with_name(path.name + ".part")
    _to_netcdf(ds, part)
    os.replace(part, path)
    error_path(out, run).unlink(missing_ok=True)
    return path


def _to_netcdf(ds: xr.Dataset, path: Path) -> None:
    """Write in-memory data with a local lock: with a distributed Client as dask's default
    scheduler xarray would take a cluster-wide lock for every variable (~0.1 s per file)."""
    import dask

    with dask.config.set(scheduler="synchronous"):
        ds.to_netcdf(path)


# -- aggregation -------------------------------------------------------------------------------
_UNITS = (("_kwh", "kWh"), ("_m", "m"), ("_deg", "deg"), ("_s", "s"))


def _units(name: str) -> str:
    return next((u for suffix, u in _UNITS if name.endswith(suffix)), "1")


def _coord(values: list) -> np.ndarray:
    if all(isinstance(v, bool) for v in values):
        return np.array([int(v) for v in values], dtype=np.int8)
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=str)
    if all(isinstance(v, (int, float)) for v in values):
        return np.array(values)
    return np.array([json.dumps(v, default=list) for v in values], dtype=str)


def aggregate(spec: SweepSpec, records: dict) -> xr.Dataset:
    """Every run's metrics on the sweep's dimensions (NaN where a run failed or is missing).

    Parameters
    ----------
    spec : SweepSpec
    records : dict
        ``run_id -> {"status": ..., "metrics": {...}}``.

    Returns
    -------
    xarray.Dataset
        One variable per metric (units in the attributes), ``status`` ("done", "failed" or
        "missing") and ``run_id``, on one dimension per swept axis.
    """
    dims = spec.dims
    names = [d for d, _ in dims]
    shape = tuple(len(v) for _, v in dims)
    metrics: list[str] = []
    for rec in records.values():
        for m in rec.get("metrics") or {}:
            if m not in metrics:
                metrics.append(m)
    data = {m: np.full(shape, np.nan) for m in metrics}
    status = np.full(shape, "missing", dtype=object)
    ids = np.full(shape, "", dtype=object)
    for run in spec.runs:
        ids[run.index] = run.run_id
        rec = records.get(run.run_id)
        if rec is None:
            continue
        status[run.index] = rec["status"]
        for m, v in (rec.get("metrics") or {}).items():
            data[m][run.index] = np.nan if v is None else float(v)
    coords = {d: (d, _coord(v)) for d, v in dims}
    for name, values in spec.samples.items():
        coords[name] = (SAMPLE_DIM, _coord(values))
    ds = xr.Dataset(
        {m: (names, a, {"units": _units(m)}) for m, a in data.items()}, coords=coords)
    ds["status"] = (names, status.astype(str))
    ds["run_id"] = (names, ids.astype(str))
    ds.attrs.update({"sweep_name": spec.name, "sweep_kind": spec.kind,
                     "sweep_base": json.dumps(spec.base, sort_keys=True, default=list),
                     "sweep_spec": json.dumps(spec.to_dict(), default=list),
                     "n_runs": len(spec.runs),
                     "n_failed": int(np.sum(status == "failed")),
                     "conventions": "CF-1.8"})
    return ds


# -- execution ---------------------------------------------------------------------------------
def run_sweep(spec: SweepSpec, out_dir: str | Path, *, client=None, scheduler: str | None = None,
              workers: int | None = None, threads_per_worker: int | None = None,
              serial: bool = False, batch_size: int | None = None,
              progress: Callable[[dict], None] | None = None) -> dict:
    """Run every run of ``spec`` not finished in ``out_dir``; write the files and the summary.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Output folder (see the module docstring); reused runs are read from it.
    client : distributed.Client, optional
        Run on this client (left open); otherwise one is opened with :func:`open_client` and
        closed at the end.
    scheduler, workers, threads_per_worker
        See :func:`open_client`.
    serial : bool
        Run in this process, one after another (no Dask).
    batch_size : int, optional
        Runs per Dask task (default :func:`default_batch_size`).
    progress : callable, optional
        Receives ``{"done": n, "total": n, "run_id", "coords", "status", "error",
        "metrics"}`` after every run (resumed runs are reported once, first, after the checks
        below passed, as ``{"resumed": n, "total": n}``; a cluster, when one is used, as
        ``{"cluster": {...}}``).

    Returns
    -------
    dict
        The summary (also ``sweep_summary.json``).

    Raises
    ------
    ValueError
        Before anything is written: a run's field that does not cover the run's depths or
        hours (named with the run's axis values), or, off ``serial``, a part registered in
        this process only.
    """
    if serial and (client is not None or scheduler is not None or workers or threads_per_worker):
        raise ValueError("serial runs use no cluster: drop --scheduler, --workers and "
                         "--threads-per-worker (or --serial)")
    if not serial:      # before anything is written
        if client is None:
            from mcttool.sim.executor import check_cluster_options

            check_cluster_options(scheduler, workers, threads_per_worker)
        _check_reachable(spec)
    _check_fields(spec)
    if serial or client is not None or scheduler is None:
        return _sweep_into(Path(out_dir), spec, client, workers, threads_per_worker, serial,
                           batch_size, progress)
    # an existing cluster is reached before anything is written: an address where no
    # scheduler listens fails (Dask's connect timeout) with the output folder untouched
    from mcttool.sim.executor import open_client

    client, _ = open_client(scheduler)
    try:
        return _sweep_into(Path(out_dir), spec, client, None, None, False, batch_size, progress)
    finally:
        client.close()


def _sweep_into(out: Path, spec: SweepSpec, client, workers, threads_per_worker, serial: bool,
                batch_size, progress) -> dict:
    """:func:`run_sweep` once its checks passed: the runs not on disk in ``out``, the files
    and the summary (``client`` None off ``serial``: a new LocalCluster)."""
    (out / "runs").mkdir(parents=True, exist_ok=True)
    say = progress or (lambda _e: None)
    t_start = time.perf_counter()
    records, pending = _resume(out, spec.runs)
    say({"resumed": len(records), "total": len(spec.runs)})
    done = len(records)

    def finish(run: RunPoint, result: dict) -> None:
        nonlocal done
        write_run(out, spec, run, result)
        records[run.run_id] = {"status": result["status"], "metrics": result["metrics"],
                               "error": result.get("error"), "resumed": False,
                               "host": result.get("host")}
        done += 1
        say({"done": done, "total": len(spec.runs), "run_id": run.run_id, "coords": run.coords,
             "status": result["status"], "error": result.get("error"),
             "metrics": result["metrics"]})

    if serial:
        workers_info, runs_wall = _run_serial(spec, pending, finish)
    else:
        workers_info, runs_wall = _run_on_cluster(spec, pending, finish, say, client=client,
                                                  workers=workers,
                                                  threads_per_worker=threads_per_worker,
                                                  batch_size=batch_size)
    ds = aggregate(spec, records)
    part = out / "sweep.nc.part"
    _to_netcdf(ds, part)
    os.replace(part, out / "sweep.nc")
    summary = _summary(spec, out, records, len(pending), workers_info,
                       time.perf_counter() - t_start, runs_wall)
    (out / "sweep_summary.json").write_text(json_text(summary))
    return summary


def _resume(out: Path, runs: list[RunPoint]) -> tuple[dict, list[RunPoint]]:
    """The finished runs' records (read from disk) and the runs still to do."""
    records: dict = {}
    pending: list[RunPoint] = []
    for run in runs:
        metrics = read_finished(out, run)
        if metrics is None:
            pending.append(run)
        else:
            records[run.run_id] = {"status": "done", "metrics": metrics, "resumed": True}
    return records, pending


def _check_reachable(spec: SweepSpec) -> None:
    """Refuse a part registered only in this process (the Dask workers would not know it)."""
    from mcttool import registry

    kinds = (("planner", registry.PLANNERS), ("profile", registry.FIELDS),
             ("forecaster", registry.FORECASTERS), ("controller", registry.CONTROLLERS))
    registry.check_reachable([(reg, r.parameters[key]) for r in spec.runs for key, reg in kinds
                              if isinstance(r.parameters.get(key), str)],
                             "the sweep's Dask workers")


def _check_fields(spec: SweepSpec) -> None:
    """Refuse, before anything is written, a field that does not cover the depths and hours
    of a run (:func:`mcttool.sim.run.check_fields`, the run's own checks), naming the run by
    its axis values; each field is built once."""
    from mcttool.sim.run import check_fields

    built: dict = {}
    for run in spec.runs:
        p = run.parameters
        try:
            check_fields(study_config(p), _params(p), built,
                         planning=_namespace(p, "planning") if spec.kind == "planner" else None)
        except ValueError as exc:
            where = ", ".join(f"{k} = {v!r}" for k, v in run.coords.items()) or "the base scenario"
            raise ValueError(f"run {where}: {exc}") from None


def _run_serial(spec: SweepSpec, pending: list[RunPoint], finish) -> tuple[dict, float]:
    """Every pending run in this process; (workers info, wall time of the runs, s)."""
    t_runs = time.perf_counter()
    for run in pending:
        finish(run, execute_run(spec.kind, run.parameters))
    return {"scheduler": "serial", "n_workers": 1, "threads": 1}, time.perf_counter() - t_runs


def _run_on_cluster(spec: SweepSpec, pending: list[RunPoint], finish, say, *, client,
                    workers, threads_per_worker, batch_size) -> tuple[dict, float]:
    """Every pending run on Dask (a given client, or a new LocalCluster, closed after);
    (workers info, wall time of the runs without the cluster's start and stop, s)."""
    own_client = cluster = None
    if client is None and pending:
        own_client, cluster = open_client(None, workers, threads_per_worker)
        client = own_client
    info = client_info(client) if client is not None else {"scheduler": None, "n_workers": 0,
                                                           "threads": 0}
    if client is not None:
        say({"cluster": info})
    t_runs = time.perf_counter()
    try:
        if pending:
            _run_on_dask(client, spec, pending, finish, batch_size)
        return info, time.perf_counter() - t_runs
    finally:
        if own_client is not None:
            own_client.close()
        if cluster is not None:   # only the LocalCluster we started (not --scheduler's)
            cluster.close()


def _summary(spec: SweepSpec, out: Path, records: dict, n_pending: int, workers_info: dict,
             wall_s: float, runs_wall: float) -> dict:
    """``sweep_summary.json``: axes, counts, per-run metrics, wall times, the workers."""
    runs = spec.runs
    failed = [{"run_id": r.run_id, "coords": r.coords, "error": records[r.run_id]["error"]}
              for r in runs if records[r.run_id]["status"] == "failed"]
    executed = sum(1 for r in records.values() if not r.get("resumed"))
    return {
        "name": spec.name, "kind": spec.kind, "spec": spec.source,
        "axes": {d: v for d, v in spec.dims},
        "random": spec.samples,
        "n_runs": len(runs), "n_done": sum(1 for r in records.values() if r["status"] == "done"),
        "n_resumed": len(runs) - n_pending, "n_executed": executed, "n_failed": len(failed),
        "failed": failed,
        "wall_s": wall_s, "runs_wall_s": runs_wall,
        "runs_per_minute": 60.0 * executed / runs_wall if executed and runs_wall > 0 else None,
        "workers": workers_info,
        "outputs": {"sweep_nc": str(out / "sweep.nc"), "runs": str(out / "runs")},
        "runs": [{"run_id": r.run_id, "coords": r.coords, "status": records[r.run_id]["status"],
                  "resumed": bool(records[r.run_id].get("resumed")),
                  "metrics": records[r.run_id]["metrics"],
                  **({"error": records[r.run_id]["error"]}
                     if records[r.run_id]["status"] == "failed" else {})}
                 for r in runs],
    }


def default_batch_size(kind: str, n_pending: int, n_threads: int) -> int:
    """Runs per Dask task: 1 for closed-loop runs (seconds each); planner-only runs take
    ~30 ms, about as long as scheduling a task, so they go in batches -- about eight batches
    per worker thread, so the load still balances -- of at most 50."""
    if kind != "planner":
        return 1
    return int(min(50, max(1, n_pending // (8 * max(1, n_threads)))))


def _run_on_dask(client, spec: SweepSpec, pending: list[RunPoint], finish,
                 batch_size: int | None = None) -> None:
    """Submit every pending run (in batches) and write each as its batch completes."""
    from distributed import as_completed

    threads = max(1, client_info(client)["threads"])
    size = batch_size or default_batch_size(spec.kind, len(pending), threads)
    batches = [pending[i:i + size] for i in range(0, len(pending), size)]
    keys = [f"mcttool-sweep-{b[0].run_id}-{len(b)}" for b in batches]
    futures = client.map(execute_runs, [spec.kind] * len(batches),
                         [[run.parameters for run in b] for b in batches], key=keys)
    by_key = {f.key: b for f, b in zip(futures, batches)}
    for fut in as_completed(futures, loop=client.loop):
        batch = by_key[fut.key]
        try:
            results = fut.result()
        except Exception as exc:   # the worker died (KilledWorker), or the task was lost
            lost = {"status": "failed", "metrics": {}, "dataset": None,
                    "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(), "host": None, "wall_s": None}
            results = [lost] * len(batch)
        finally:
            fut.release()
        for run, result in zip(batch, results):
            finish(run, result)


def progress_printer(stream=None, every: int | None = None) -> Callable[[dict], None]:
    """A ``progress`` callback printing one line per run (or every ``every`` runs) to stderr."""
    stream = stream or sys.stderr

    def show(event: dict) -> None:
        if "cluster" in event:
            c = event["cluster"]
            print(f"Dask: {c['n_workers']} workers, {c['threads']} threads at {c['scheduler']}"
                  + (f" (dashboard {c['dashboard']})" if c.get("dashboard") else ""),
                  file=stream, flush=True)
            return
        if "resumed" in event:
            if event["resumed"]:
                print(f"resuming: {event['resumed']} of {event['total']} runs already on disk",
                      file=stream, flush=True)
            return
        n, total = event["done"], event["total"]
        step = every or (max(1, total // 20) if total > 50 else 1)
        if event["status"] == "failed":
            where = ", ".join(f"{k}={v}" for k, v in event["coords"].items())
            print(f"[{n}/{total}] {event['run_id']} FAILED ({where}): {event['error']}",
                  file=stream, flush=True)
        elif n % step == 0 or n == total:
            where = ", ".join(f"{k}={v}" for k, v in event["coords"].items())
            e = event["metrics"].get("energy_kwh")
            tail = f": {e:.1f} kWh" if e is not None else ""
            print(f"[{n}/{total}] {event['run_id']} ({where}){tail}", file=stream, flush=True)

    return show
