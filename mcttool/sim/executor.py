"""Where runs execute: in this process, one after another, or on a Dask cluster.

The study and the sweeps share this one executor. A Dask ``LocalCluster`` gets one
single-threaded worker process per core (Dask's nannies start workers with one BLAS/OpenMP
thread; torch is set to one thread in the task), or an existing cluster is used through its
scheduler address. Results come back to the client, which writes every file, so a remote
cluster needs no shared file system.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from typing import Callable, Iterable

__all__ = ["default_workers", "check_cluster_options", "open_client", "client_info",
           "single_threaded", "map_tasks"]


def default_workers() -> int:
    """Workers of the default LocalCluster: one single-threaded process per core."""
    return max(1, os.cpu_count() or 1)


def check_cluster_options(scheduler: str | None = None, workers: int | None = None,
                          threads_per_worker: int | None = None) -> None:
    """Refuse a combination :func:`open_client` cannot honour (a caller checks it before it
    writes anything): sizes for an existing cluster, or sizes below 1."""
    if scheduler is not None:
        if workers is not None or threads_per_worker is not None:
            raise ValueError("--workers / --threads-per-worker size a new LocalCluster; an "
                             f"existing cluster ({scheduler}) is used as it is")
        return
    for name, v in (("workers", workers), ("threads_per_worker", threads_per_worker)):
        if v is not None and not (isinstance(v, int) and v >= 1):
            raise ValueError(f"{name} = {v!r} must be an integer >= 1")


def open_client(scheduler: str | None = None, workers: int | None = None,
                threads_per_worker: int | None = None):
    """A Dask client: on the scheduler at ``scheduler``, else on a new LocalCluster.

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler (``tcp://host:8786``); the cluster is then used as it
        is (``workers`` and ``threads_per_worker`` must be None).
    workers : int or None
        Worker processes of the LocalCluster (default: the machine's cores).
    threads_per_worker : int or None
        Threads per worker (default 1: the runs are single-threaded Python).

    Returns
    -------
    (distributed.Client, distributed.LocalCluster or None)
    """
    from distributed import Client, LocalCluster

    check_cluster_options(scheduler, workers, threads_per_worker)
    if scheduler is not None:
        return Client(scheduler, set_as_default=False), None
    cluster = LocalCluster(n_workers=workers or default_workers(),
                           threads_per_worker=threads_per_worker or 1, processes=True,
                           dashboard_address=":0")   # any free port: no clash with others'
    return Client(cluster, set_as_default=False), cluster


def client_info(client) -> dict:
    """Scheduler address, dashboard, worker and thread counts of a client's cluster."""
    info = client.scheduler_info()
    ws = info.get("workers", {})
    return {"scheduler": info.get("address", str(client.scheduler.address)),
            "dashboard": getattr(client, "dashboard_link", None),
            "n_workers": len(ws), "threads": int(sum(w.get("nthreads", 0) for w in ws.values()))}


def in_dask_worker() -> bool:
    """True inside a Dask worker."""
    try:
        from distributed import get_worker

        get_worker()
        return True
    except (ImportError, ValueError):
        return False


def single_threaded() -> None:
    """One torch thread in a Dask worker (the workers already fill the cores), and the worker's
    state machine quiet about the tasks a Ctrl-C cancels (one WARNING per cancelled task, which
    would follow the command's one line)."""
    if in_dask_worker():
        import torch

        torch.set_num_threads(1)
        logging.getLogger("distributed.worker.state_machine").setLevel(logging.ERROR)


def map_tasks(fn: Callable, args: Iterable[tuple], *, jobs: int = 1, scheduler: str | None = None,
              on_result: Callable[[int, object], None] | None = None) -> list:
    """``[fn(*a) for a in args]``, serially (``jobs`` = 1, no scheduler) or on Dask.

    ``on_result(i, result)`` is called as each task finishes (in completion order on Dask). An
    exception of a task is returned as its result (the caller decides what a failure means).
    """
    args = list(args)
    results: list = [None] * len(args)
    if jobs <= 1 and scheduler is None:
        for i, a in enumerate(args):
            results[i] = _call(fn, a)
            if on_result:
                on_result(i, results[i])
        return results
    from distributed import as_completed

    client, cluster = open_client(scheduler, None if scheduler else min(jobs, len(args)))
    try:
        futures = [client.submit(_call, fn, a, pure=False) for a in args]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures, loop=client.loop):
            i = index[fut.key]
            try:
                results[i] = fut.result()
            except Exception as exc:   # the worker died (KilledWorker), or the task was lost
                results[i] = exc
            if on_result:
                on_result(i, results[i])
        return results
    finally:
        _close(client, cluster, interrupted=sys.exc_info()[0] is not None)


#: How long closing the Dask client, and then the local cluster, may take, s (a close that hangs
#: must not keep a finished or interrupted command alive).
CLOSE_TIMEOUT_S = 10.0


def _close(client, cluster, interrupted: bool) -> None:
    """Close the client and the local cluster. A Ctrl-C during the close is held until both are
    closed and then raised (unless an exception is already on its way): an interrupted close
    leaves the worker processes to Dask's exit handlers, which wait about 10 s for them. A
    second Ctrl-C interrupts the close itself."""
    held = []

    def hold(*_):
        held.append(1)
        if len(held) > 1:
            raise KeyboardInterrupt

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, hold) if main else None
    # closing kills a worker still inside an interrupted run after 4 s, and the nanny (in this
    # process) says so at WARNING: what the close is for, not news
    nanny = logging.getLogger("distributed.nanny")
    nanny_level = nanny.level
    nanny.setLevel(logging.ERROR)
    try:
        for part in (client, cluster):
            if part is None:
                continue
            try:
                part.close(timeout=CLOSE_TIMEOUT_S)
            except TimeoutError:     # asyncio's and distributed's TimeoutError are this one
                print(f"warning: the Dask {type(part).__name__} did not close within "
                      f"{CLOSE_TIMEOUT_S:g} s; its workers end with this process",
                      file=sys.stderr)
    finally:
        nanny.setLevel(nanny_level)
        if main:
            signal.signal(signal.SIGINT, previous)
    if held and not interrupted:
        raise KeyboardInterrupt


def _call(fn, a):
    single_threaded()
    try:
        return fn(*a)
    except Exception as exc:   # returned, not raised: one failing task must not end the others
        return exc
