"""The response table: what tracking can hold in a sea state, for the planners.

:func:`make_response_table` runs the ``sea-state`` tracking scenario
(:func:`mcttool.sim.scenarios.run_sea_state`, supervisor on) on a grid of H_s x depth and
records the largest |Euler| deviation and the shallowest depth of every run.
``mcttool track --response-table --out FILE`` writes it; the package ships one
(``mcttool/data/response_table.json``, :func:`load_response_table`).

:func:`depth_floor` reads it for the planners: the shallowest depth of the table whose run, in
the smallest tabulated sea at least as high as the current one and in every calmer one, kept
roll and pitch within 6 deg and the depth band. :class:`mcttool.sim.loop.PlannerReference`
lowers each planned target above this floor to it (``depth_floor``), so a planner that does not
know the sea does not send the turbine into the surface layer in a storm. The floor asks only
what depth changes: the waves' forcing and the surface's nearness decay with depth; the
heading's swing in turbulence is nearly as large at 100 m as at 40 m (the shipped turbulent
table), and nothing steers the yaw, so a yaw excursion would only send the planner to the
deepest row for nothing.

Two tables ship: ``response_table.json`` in the uniform design current, and
``response_table_turbulence.json`` with the sub-10-minute turbulence of
:data:`TURBULENCE_TABLE_TI` added at the turbine (longer runs: its slowest synthesised period
is 10 min). :func:`table_for` picks the one a run's ocean needs.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from mcttool.ocean.florida_current import PARAMETERS as SECTION_PARAMETERS
from mcttool.plant.environment import HS_MAX

__all__ = ["RESPONSE_HS_M", "RESPONSE_DEPTHS_M", "TURBULENCE_TABLE_TI", "make_response_table",
           "load_response_table", "depth_floor", "DepthFloor"]

#: H_s of the table, m: calm and the record's three (fact sheet §9.5).
RESPONSE_HS_M = (0.0, 0.8, 2.0, 5.0)
#: Depths of the table, m: the planner's upper limit and below.
RESPONSE_DEPTHS_M = (40.0, 50.0, 75.0, 100.0)
#: Length of each run, s (a choice: 100 peak periods of the 5 m sea, past the start transient).
RESPONSE_DURATION_S = 1200.0
#: Length of each run with turbulence, s (a choice: 18 periods of the slowest synthesised
#: turbulence, 600 s).
RESPONSE_TURBULENT_DURATION_S = 10800.0
#: Intensity of the shipped turbulent table: the level the Florida Current sections carry in
#: their ensembles (the §9.2 spectrum bounded by the record's normal day,
#: :data:`mcttool.ocean.florida_current.PARAMETERS` ``turbulence_ti``), continued above 1/600 Hz.
TURBULENCE_TABLE_TI = float(SECTION_PARAMETERS["turbulence_ti"][0])
TABLE_FILES = {None: "response_table.json", TURBULENCE_TABLE_TI: "response_table_turbulence.json"}
EULER_LIMIT_DEG = 6.0
BAND_M = (35.0, 205.0)


def make_response_table(hs_m=RESPONSE_HS_M, depths_m=RESPONSE_DEPTHS_M,
                        duration_s: float | None = None, seed: int = 0,
                        turbulence_ti: float | None = None, progress=None) -> dict:
    """Run the grid and return the table (JSON-ready).

    Parameters
    ----------
    duration_s : float, optional
        Length of each run, s (default :data:`RESPONSE_DURATION_S`, or
        :data:`RESPONSE_TURBULENT_DURATION_S` with turbulence).
    turbulence_ti : float, optional
        Sub-10-minute turbulence intensity added at the turbine (None: none).

    Returns
    -------
    dict
        ``hs_m`` (n_h,), ``depth_m`` (n_d,), ``max_abs_euler_deg``,
        ``max_abs_roll_pitch_deg``, ``max_abs_yaw_dev_deg``, ``min_depth_m``,
        ``max_cable_tension_kN``, ``supervisor_interventions`` (n_h x n_d), and how it was
        made (``turbulence_ti`` None without turbulence).
    """
    from mcttool.sim.scenarios import run_sea_state

    if duration_s is None:
        duration_s = RESPONSE_DURATION_S if turbulence_ti is None else RESPONSE_TURBULENT_DURATION_S
    keys = ("max_abs_euler_deg", "max_abs_roll_pitch_deg", "max_abs_yaw_dev_deg",
            "min_depth_m", "max_cable_tension_kN", "supervisor_interventions", "qp_failures")
    out = {k: [] for k in keys}
    for hs in hs_m:
        rows = {k: [] for k in keys}
        for depth in depths_m:
            _ds, m = run_sea_state(hs=float(hs), depth_m=float(depth), duration_s=duration_s,
                                   seed=seed, turbulence_ti=turbulence_ti)
            for k in keys:
                rows[k].append(float(m[k]))
            if progress:
                progress(f"H_s {hs:g} m at {depth:g} m: |Euler| {m['max_abs_euler_deg']:.2f} "
                         f"deg, min depth {m['min_depth_m']:.1f} m")
        for k in keys:
            out[k].append(rows[k])
    command = "mcttool track --response-table --out FILE" + (
        f" --turbulence {turbulence_ti:g}" if turbulence_ti is not None else "")
    return {"hs_m": list(map(float, hs_m)), "depth_m": list(map(float, depths_m)), **out,
            "duration_s": duration_s, "seed": seed, "euler_limit_deg": EULER_LIMIT_DEG,
            "band_m": list(BAND_M), "turbulence_ti": turbulence_ti,
            "made_by": f"{command} (mcttool.sim.response)"}


def load_response_table(path: str | Path | None = None, turbulence_ti: float | None = None) -> dict:
    """A response table: ``path``, or the shipped one made at ``turbulence_ti``
    (:data:`TABLE_FILES`)."""
    if path is None:
        if turbulence_ti not in TABLE_FILES:
            raise ValueError(f"no response table ships for turbulence intensity {turbulence_ti} "
                             f"(shipped: {sorted(k for k in TABLE_FILES if k is not None)} and "
                             "none); make one with `mcttool track --response-table --turbulence "
                             "TI --out FILE`")
        text = resources.files("mcttool.data").joinpath(TABLE_FILES[turbulence_ti]).read_text()
    else:
        text = Path(path).read_text()
    try:
        table = json.loads(text)
    except ValueError as exc:      # not JSON (a UnicodeDecodeError is one too)
        raise ValueError(f"response table {path}: not a JSON file ({exc})") from None
    if not isinstance(table, dict):
        raise ValueError(f"response table {path or 'shipped'} is not a JSON object")
    for k in ("hs_m", "depth_m", "max_abs_euler_deg", "min_depth_m"):
        if k not in table:
            raise ValueError(f"response table {path or 'shipped'} lacks {k!r}")
    return table


def depth_floor(hs: float, table: dict, euler_limit_deg: float = EULER_LIMIT_DEG) -> float:
    """The shallowest tabulated depth whose run stayed within the bands in the sea ``hs`` (m)
    and in every calmer tabulated sea.

    The sea is rounded up to the next tabulated H_s (conservative); above the table's highest,
    or when no depth of the row held, the deepest tabulated depth is returned. Held = roll and
    pitch within ``euler_limit_deg`` (all three angles for a table without
    ``max_abs_roll_pitch_deg``) and the shallowest depth inside the band. The floor is the
    deepest of the rows' up to that sea, so that it never rises with H_s: a table of one seed
    per cell may hold a depth in a higher sea that a calmer one did not.
    """
    if not (np.isfinite(hs) and 0.0 <= hs <= HS_MAX):
        raise ValueError(f"significant wave height H_s = {hs} m is outside [0, {HS_MAX:g}] m")
    h = np.asarray(table["hs_m"], dtype=float)
    d = np.asarray(table["depth_m"], dtype=float)
    rows = np.argsort(h, kind="stable")            # searchsorted needs the seas in order
    row = int(np.searchsorted(h[rows], hs - 1e-9))
    if row >= h.size:
        return float(d.max())
    euler = np.asarray(table.get("max_abs_roll_pitch_deg", table["max_abs_euler_deg"]),
                       dtype=float)[rows[:row + 1]]
    zmin = np.asarray(table["min_depth_m"], dtype=float)[rows[:row + 1]]
    ok = (euler <= euler_limit_deg) & (zmin >= table.get("band_m", BAND_M)[0])
    order = np.argsort(d)
    floors = [next((float(d[i]) for i in order if held[i]), float(d.max())) for held in ok]
    return max(floors)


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

    @classmethod
    def for_ocean(cls, sea, turbulence_ti: float | None, path: str | None = None):
        """The floor of a run's ocean: the table at ``path``, else the shipped one made with
        the run's turbulence intensity (None: no turbulence)."""
        table = load_response_table(path, None if path else turbulence_ti)
        made = table.get("turbulence_ti")
        if path and made != turbulence_ti:
            raise ValueError(f"response table {path} was made with turbulence_ti = {made}, "
                             f"the run has {turbulence_ti}")
        return cls(sea, table)

    def __call__(self, t: float) -> float:
        return depth_floor(self.sea.hs_at(t), self.table)
