"""The response table: what tracking can hold in a sea state, for the planners.

:func:`make_response_table` runs the ``sea-state`` tracking scenario
(:func:`mcttool.sim.scenarios.run_sea_state`, supervisor on) on a grid of H_s x depth and
records the largest |Euler| deviation and the shallowest depth of every run.
``mcttool track --response-table --out FILE`` writes it; the package ships one
(``mcttool/data/response_table.json``, :func:`load_response_table`).

:func:`depth_floor` reads it for the planners: the shallowest depth of the table whose run, in
the smallest tabulated sea at least as high as the current one, kept ``|Euler| <= 6 deg`` and the
depth band. :class:`mcttool.sim.loop.PlannerReference` raises each planned target to this floor
(``depth_floor``), so a planner that does not know the sea does not send the turbine into the
surface layer in a storm.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["RESPONSE_HS_M", "RESPONSE_DEPTHS_M", "make_response_table", "load_response_table",
           "depth_floor", "DepthFloor"]

#: H_s of the table, m: calm and the record's three (fact sheet §9.5).
RESPONSE_HS_M = (0.0, 0.8, 2.0, 5.0)
#: Depths of the table, m: the planner's upper limit and below.
RESPONSE_DEPTHS_M = (40.0, 50.0, 75.0, 100.0)
#: Length of each run, s (a choice: 100 peak periods of the 5 m sea, past the start transient).
RESPONSE_DURATION_S = 1200.0
EULER_LIMIT_DEG = 6.0
BAND_M = (35.0, 205.0)


def make_response_table(hs_m=RESPONSE_HS_M, depths_m=RESPONSE_DEPTHS_M,
                        duration_s: float = RESPONSE_DURATION_S, seed: int = 0,
                        progress=None) -> dict:
    """Run the grid and return the table (JSON-ready).

    Returns
    -------
    dict
        ``hs_m`` (n_h,), ``depth_m`` (n_d,), ``max_abs_euler_deg``, ``min_depth_m``,
        ``max_cable_tension_kN``, ``supervisor_interventions`` (n_h x n_d), and how it was made.
    """
    from mcttool.sim.scenarios import run_sea_state

    keys = ("max_abs_euler_deg", "min_depth_m", "max_cable_tension_kN",
            "supervisor_interventions", "qp_failures")
    out = {k: [] for k in keys}
    for hs in hs_m:
        rows = {k: [] for k in keys}
        for depth in depths_m:
            _ds, m = run_sea_state(hs=float(hs), depth_m=float(depth), duration_s=duration_s,
                                   seed=seed)
            for k in keys:
                rows[k].append(float(m[k]))
            if progress:
                progress(f"H_s {hs:g} m at {depth:g} m: |Euler| {m['max_abs_euler_deg']:.2f} "
                         f"deg, min depth {m['min_depth_m']:.1f} m")
        for k in keys:
            out[k].append(rows[k])
    return {"hs_m": list(map(float, hs_m)), "depth_m": list(map(float, depths_m)), **out,
            "duration_s": duration_s, "seed": seed, "euler_limit_deg": EULER_LIMIT_DEG,
            "band_m": list(BAND_M),
            "made_by": "mcttool track --response-table --out FILE (mcttool.sim.response)"}


def load_response_table(path: str | Path | None = None) -> dict:
    """A response table: ``path`` or the shipped ``mcttool/data/response_table.json``."""
    if path is None:
        text = resources.files("mcttool.data").joinpath("response_table.json").read_text()
    else:
        text = Path(path).read_text()
    table = json.loads(text)
    for k in ("hs_m", "depth_m", "max_abs_euler_deg", "min_depth_m"):
        if k not in table:
            raise ValueError(f"response table {path or 'shipped'} lacks {k!r}")
    return table


def depth_floor(hs: float, table: dict, euler_limit_deg: float = EULER_LIMIT_DEG) -> float:
    """The shallowest tabulated depth whose run stayed within the bands in the sea ``hs`` (m).

    The sea is rounded up to the next tabulated H_s (conservative); above the table's highest,
    or when no depth of the row held, the deepest tabulated depth is returned.
    """
    if not (np.isfinite(hs) and hs >= 0):
        raise ValueError(f"significant wave height H_s = {hs} m is outside [0, 20] m")
    h = np.asarray(table["hs_m"], dtype=float)
    d = np.asarray(table["depth_m"], dtype=float)
    row = int(np.searchsorted(h, hs - 1e-9))
    if row >= h.size:
        return float(d.max())
    euler = np.asarray(table["max_abs_euler_deg"], dtype=float)[row]
    zmin = np.asarray(table["min_depth_m"], dtype=float)[row]
    ok = (euler <= euler_limit_deg) & (zmin >= table.get("band_m", BAND_M)[0])
    order = np.argsort(d)
    for i in order:
        if ok[i]:
            return float(d[i])
    return float(d.max())


class DepthFloor:
    """``floor(t)``: the depth floor of the response table for the sea state at ``t`` (s).

    Parameters
    ----------
    sea : mcttool.sim.sea_states.SeaSchedule
    table : dict, optional
        Default: the shipped table.
    """

    def __init__(self, sea, table: dict | None = None):
        self.sea = sea
        self.table = table if table is not None else load_response_table()

    def __call__(self, t: float) -> float:
        return depth_floor(self.sea.hs_at(t), self.table)
