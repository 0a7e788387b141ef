"""Sweeps and Monte Carlo studies: many independent runs on Dask (``mcttool sweep``).

A spec (:mod:`mcttool.sweep.spec`) names a run kind, a base scenario and the axes that vary
(a full-factorial grid and/or a seeded random design). :func:`run_sweep`
(:mod:`mcttool.sweep.runner`) runs every point -- serially or on a ``dask.distributed``
cluster (a LocalCluster sized to the machine, or an existing scheduler) -- writes one NetCDF
file per run, resumes from what is on disk, records failures without stopping, and aggregates
the metrics into ``sweep.nc`` and ``sweep_summary.json``.
"""

from mcttool.sweep.runner import aggregate, execute_run, open_client, run_sweep
from mcttool.sweep.spec import RunPoint, SweepSpec, load_spec, run_id, spec_from_dict

__all__ = ["RunPoint", "SweepSpec", "aggregate", "execute_run", "load_spec", "open_client",
           "run_id", "run_sweep", "spec_from_dict"]
