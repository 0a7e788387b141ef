"""The response table: what tracking can hold in a sea state, for the planners.

:func:`make_response_table` runs the ``sea-state`` tracking scenario
(:func:`mcttool.sim.scenarios.run_sea_state`, supervisor on) on a grid of H_s x depth x current
speed and records the largest |Euler| deviation and the shallowest depth of every run. The
speed matters near the top: in a strong current the tanks hold a shallow depth with little air
to spare, and a lull lifts the turbine faster than they can flood (above about 2.25 m/s no fill
holds 40 m at all).
``mcttool track --response-table --out FILE`` writes it; the package ships one
(``mcttool/data/response_table.json``, :func:`load_response_table`).

:func:`depth_floor` reads it for the planners: the shallowest depth of the table whose run, in
the smallest tabulated sea at least as high as the current one and in every calmer one, and at
both tabulated speeds that bracket the current's at that depth, kept roll and pitch within
6 deg and the depth band. :class:`mcttool.sim.loop.PlannerReference`
lowers each planned target above this floor to it (``depth_floor``), so a planner that does not
know the sea does not send the turbine into the surface layer in a storm. The floor asks only
what depth changes: the waves' forcing and the surface's nearness decay with depth; the
heading's swing in turbulence is nearly as large at 100 m as at 40 m (the shipped turbulent
table), and nothing steers the yaw, so a yaw excursion would only send the planner to the
deepest row for nothing.

Two tables ship: ``response_table.json`` in uniform currents, and
``response_table_turbulence.json`` with the turbulence of :data:`TURBULENCE_TABLE_TI` added at
the turbine from 1/3600 Hz (runs as long as a study's, 24 h, so that a cell meets as many of
its lulls as a study run does).
:meth:`DepthFloor.for_ocean` picks the one a run's ocean needs.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from mcttool.config_io import check_real
from mcttool.ocean.florida_current import PARAMETERS as SECTION_PARAMETERS
from mcttool.plant.environment import HS_MAX

__all__ = ["RESPONSE_HS_M", "RESPONSE_DEPTHS_M", "TURBULENCE_TABLE_TI", "make_response_table",
           "load_response_table", "check_table_layout", "depth_floor", "DepthFloor"]

#: H_s of the table, m: calm and the record's three (fact sheet §9.5).
RESPONSE_HS_M = (0.0, 0.8, 2.0, 5.0)
#: Depths of the table, m: the planner's upper limit and below.
RESPONSE_DEPTHS_M = (40.0, 50.0, 75.0, 100.0)
#: Current speeds of the table, m/s (a choice: the shipped sections' speeds at 40-100 m lie
#: within 1.15-2.17 m/s from their 5th to 95th percentiles and reach 2.54 m/s at 40 m, where
#: 2-4 % of their samples exceed 2.2 m/s; 1.6 m/s is the design speed; above about 2.25 m/s
#: no fill holds 40 m). :func:`depth_floor` reads a depth whose current exceeds the table's
#: fastest column as not held, so the table covers the sections' currents.
RESPONSE_SPEEDS_M_S = (1.2, 1.6, 2.0, 2.2, 2.4, 2.6)
#: The metrics of a table cell (each an array n_h x n_d, or n_h x n_d x n_u with speeds).
CELL_KEYS = ("max_abs_euler_deg", "max_abs_roll_pitch_deg", "max_abs_yaw_dev_deg",
             "min_depth_m", "max_cable_tension_kN", "supervisor_interventions", "qp_failures")
#: Length of each run, s (a choice: 100 peak periods of the 5 m sea, past the start transient).
RESPONSE_DURATION_S = 1200.0
#: Length of each run with turbulence, s: a study run's 24 h, so that a cell meets as many of
#: the turbulence's lulls as one run of the study does (the sea-state scenario carries the band
#: a field's ensembles would, periods up to 1 h).
RESPONSE_TURBULENT_DURATION_S = 86400.0
#: Intensity of the shipped turbulent table: the level the Florida Current sections carry in
#: their ensembles (the §9.2 spectrum bounded by the record's normal day,
#: :data:`mcttool.ocean.florida_current.PARAMETERS` ``turbulence_ti``), continued into what
#: they average out.
TURBULENCE_TABLE_TI = float(SECTION_PARAMETERS["turbulence_ti"][0])
TABLE_FILES = {None: "response_table.json", TURBULENCE_TABLE_TI: "response_table_turbulence.json"}
EULER_LIMIT_DEG = 6.0
BAND_M = (35.0, 205.0)


def make_response_table(hs_m=RESPONSE_HS_M, depths_m=RESPONSE_DEPTHS_M,
                        duration_s: float | None = None, seed: int = 0,
                        turbulence_ti: float | None = None, progress=None,
                        speeds_m_s=RESPONSE_SPEEDS_M_S, jobs: int = 1) -> dict:
    """Run the grid and return the table (JSON-ready).

    Parameters
    ----------
    duration_s : float, optional
        Length of each run, s (default :data:`RESPONSE_DURATION_S`, or
        :data:`RESPONSE_TURBULENT_DURATION_S` with turbulence).
    turbulence_ti : float, optional
        Intensity of the turbulence added at the turbine, in [0, 1] (None: none): the
        sea-state scenario's, what 10-minute ensembles average out and the band they hold.
    speeds_m_s : sequence of float
        Uniform current speeds, m/s (each run trims and linearises the controller there).
    jobs : int
        Runs at once (> 1: a local Dask cluster, :func:`mcttool.sim.executor.map_tasks`); the
        table is the same.

    Returns
    -------
    dict
        ``hs_m`` (n_h,), ``depth_m`` (n_d,), ``current_m_s`` (n_u,), the :data:`CELL_KEYS`
        metrics (n_h x n_d x n_u; None where no fill holds the depth in that current, the
        cell's ``trim_failed`` entry then true), and how it was made (``turbulence_ti`` None
        without turbulence).
    """
    from mcttool.sim.executor import map_tasks

    if duration_s is None:
        duration_s = RESPONSE_DURATION_S if turbulence_ti is None else RESPONSE_TURBULENT_DURATION_S
    grid = [(float(h), float(d), float(u)) for h in hs_m for d in depths_m for u in speeds_m_s]

    def report(i, m):
        if progress and isinstance(m, dict):
            hs, depth, speed = grid[i]
            progress(f"H_s {hs:g} m at {depth:g} m in {speed:g} m/s: " + (
                "no fill holds the depth" if m["trim_failed"] else
                f"|Euler| {m['max_abs_euler_deg']:.2f} deg, min depth {m['min_depth_m']:.1f} m"))

    cells = map_tasks(_cell, [(*g, duration_s, seed, turbulence_ti) for g in grid], jobs=jobs,
                      on_result=report)
    for c in cells:
        if isinstance(c, Exception):
            raise c
    n_d, n_u = len(depths_m), len(speeds_m_s)
    out = {k: [[[cells[(i * n_d + j) * n_u + k_u][k] for k_u in range(n_u)] for j in range(n_d)]
               for i in range(len(hs_m))] for k in (*CELL_KEYS, "trim_failed")}
    command = "mcttool track --response-table --out FILE" + (
        f" --turbulence {turbulence_ti:g}" if turbulence_ti is not None else "")
    return {"hs_m": list(map(float, hs_m)), "depth_m": list(map(float, depths_m)),
            "current_m_s": list(map(float, speeds_m_s)), **out,
            "duration_s": duration_s, "seed": seed, "euler_limit_deg": EULER_LIMIT_DEG,
            "band_m": list(BAND_M), "turbulence_ti": turbulence_ti,
            "made_by": f"{command} (mcttool.sim.response)"}


def _cell(hs, depth, speed, duration_s, seed, turbulence_ti) -> dict:
    """One run's metrics, or None for each where the trim finds no fill for the depth."""
    from mcttool.plant.trim import TrimInfeasible
    from mcttool.sim.scenarios import run_sea_state

    try:
        _ds, m = run_sea_state(hs=hs, depth_m=depth, duration_s=duration_s, seed=seed,
                               turbulence_ti=turbulence_ti, speed_m_s=speed)
    except TrimInfeasible:
        return {**{k: None for k in CELL_KEYS}, "trim_failed": True}
    return {**{k: float(m[k]) for k in CELL_KEYS}, "trim_failed": False}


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
    check_table_layout(table, str(path or "shipped"))
    return table


#: What each axis of a table allows: its lowest value, whether that value is allowed, and
#: whether a value may repeat (a speed may: several seeds per speed; a repeated sea or depth
#: would be read in one of its rows only).
AXIS_RANGES = {"hs_m": (0.0, True, False), "depth_m": (0.0, False, False),
               "current_m_s": (0.0, False, True)}


def check_table_layout(table: dict, name: str) -> None:
    """Raise ValueError unless ``table`` is a dict with the keys :func:`depth_floor` reads, its
    axes (``hs_m`` >= 0 m, ``depth_m`` > 0 m and, if given, ``current_m_s`` > 0 m/s) are lists
    of finite numbers, distinct but for the speeds (:data:`AXIS_RANGES`), its ``band_m`` (if
    given) is ``[top, bottom]`` in m with top < bottom, and each cell metric :func:`depth_floor`
    reads has the axes' shape, a number or None (no fill held the depth) per cell."""
    if not isinstance(table, dict):
        raise ValueError(f"response table {name} is a {type(table).__name__}, not a JSON "
                         "object (dict)")
    for k in ("hs_m", "depth_m", "min_depth_m"):
        if k not in table:
            raise ValueError(f"response table {name} lacks {k!r}")
    if "max_abs_roll_pitch_deg" not in table and "max_abs_euler_deg" not in table:
        raise ValueError(f"response table {name} lacks 'max_abs_roll_pitch_deg' or "
                         "'max_abs_euler_deg'")
    axes = [k for k in ("hs_m", "depth_m", "current_m_s") if k in table]
    shape = []
    for k in axes:
        try:
            a = np.asarray(table[k], dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.ndim != 1 or a.size == 0 or not np.isfinite(a).all():
            raise ValueError(f"response table {name}: {k} = {table[k]!r} is not a list of "
                             "finite numbers")
        low, closed, repeats = AXIS_RANGES[k]
        outside = a[(a < low) if closed else (a <= low)]
        if outside.size:
            raise ValueError(f"response table {name}: {k} holds {outside[0]:g}, outside "
                             f"{'[' if closed else '('}{low:g}, inf)")
        values, counts = np.unique(a, return_counts=True)
        if not repeats and (counts > 1).any():
            raise ValueError(f"response table {name}: {k} repeats {values[counts > 1][0]:g}; "
                             "each sea and depth is one row (only current_m_s may repeat a "
                             "value: several seeds per speed)")
        shape.append(a.size)
    if "band_m" in table:
        band = table["band_m"]
        try:
            top, bottom = (float(v) for v in band)
        except (TypeError, ValueError):
            top = bottom = float("nan")
        if isinstance(band, str) or not (np.isfinite([top, bottom]).all() and top < bottom):
            raise ValueError(f"response table {name}: band_m = {band!r} is not [top, bottom] "
                             "in m, two finite numbers with top < bottom")
    for k in ("max_abs_euler_deg", "max_abs_roll_pitch_deg", "min_depth_m"):
        if k not in table:
            continue
        try:
            cells = np.array(table[k], dtype=object)
        except ValueError:          # ragged below the top level
            cells = None
        if cells is None or cells.shape != tuple(shape):
            raise ValueError(f"response table {name}: {k} has shape "
                             f"{'ragged' if cells is None else cells.shape}, expected "
                             f"{tuple(shape)} ({' x '.join(axes)})")
        bad = next((v for v in cells.ravel() if v is not None and (
            isinstance(v, bool) or not isinstance(v, (int, float)))), None)
        if bad is not None:
            raise ValueError(f"response table {name}: {k} has the cell {bad!r}; each is a "
                             "number or null")


def depth_floor(hs: float, table: dict, euler_limit_deg: float = EULER_LIMIT_DEG,
                speed=None) -> float:
    """The shallowest tabulated depth whose run stayed within the bands in the sea ``hs`` (m)
    and in every calmer tabulated sea.

    The sea is rounded up to the next tabulated H_s (conservative); above the table's highest,
    or when no depth of the row held, the deepest tabulated depth is returned. Held = roll and
    pitch within ``euler_limit_deg`` (all three angles for a table without
    ``max_abs_roll_pitch_deg``) and the shallowest depth inside the band. The floor is the
    deepest of the rows' up to that sea, so that it never rises with H_s: a table of one seed
    per cell may hold a depth in a higher sea that a calmer one did not.

    A table with ``current_m_s`` is read at each depth at ``speed(depth)`` (m/s): a depth holds
    there if it held in both tabulated columns that bracket that speed (the one column of a
    tabulated speed; the lowest column below the table, where the current pushes less). Above
    the table's fastest column a depth does not hold: the table does not say it would, and a
    faster current lifts the turbine more (above about 2.25 m/s no fill holds 40 m). Both
    columns, not the faster one only: each cell is one realisation of the turbulence, so what
    the table reads need not grow worse with the speed from one column to the next. Without
    ``speed`` a depth
    holds only if it held at every tabulated speed. A speed the table repeats (several seeds)
    holds only if it held in each of its columns. A cell where no fill held the depth (None)
    did not hold.
    """
    check_table_layout(table, "given")
    check_real(euler_limit_deg, "roll and pitch limit euler_limit_deg")
    if not (np.isfinite(euler_limit_deg) and 0.0 < euler_limit_deg <= 90.0):
        raise ValueError(f"roll and pitch limit euler_limit_deg = {euler_limit_deg} deg is "
                         "outside (0, 90] deg")
    if speed is not None and not callable(speed):
        raise TypeError(f"speed = {speed!r} is not a function of the depth (m) giving the "
                        "current speed there (m/s); e.g. lambda z: 1.6")
    return _floor(hs, table, _held(table, euler_limit_deg), speed)


def _floor(hs: float, table: dict, held_cells: np.ndarray, speed) -> float:
    """:func:`depth_floor` of a checked table whose cells' :func:`_held` is ``held_cells``."""
    check_real(hs, "significant wave height H_s")
    if not (np.isfinite(hs) and 0.0 <= hs <= HS_MAX):
        raise ValueError(f"significant wave height H_s = {hs} m is outside [0, {HS_MAX:g}] m")
    h = np.asarray(table["hs_m"], dtype=float)
    d = np.asarray(table["depth_m"], dtype=float)
    rows = np.argsort(h, kind="stable")            # searchsorted needs the seas in order
    row = int(np.searchsorted(h[rows], hs - 1e-9))
    if row >= h.size:
        return float(d.max())
    held = held_cells[rows[:row + 1]]                              # (rows, n_d[, n_u])
    if held.ndim == 3:
        held = _at_speed(held, np.asarray(table["current_m_s"], dtype=float), d, speed)
    order = np.argsort(d)
    floors = [next((float(d[i]) for i in order if ok[i]), float(d.max())) for ok in held]
    return max(floors)


def _held(table: dict, euler_limit_deg: float) -> np.ndarray:
    """Per cell: the run kept roll and pitch (or all angles) within the limit and the depth
    inside the band; a missing (None) cell did not."""
    def cells(key):
        return np.array(table[key], dtype=object)

    euler = cells("max_abs_roll_pitch_deg" if "max_abs_roll_pitch_deg" in table
                  else "max_abs_euler_deg")
    zmin = cells("min_depth_m")
    missing = np.vectorize(lambda v: v is None, otypes=[bool])
    bad = missing(euler) | missing(zmin)
    e = np.where(bad, np.inf, euler).astype(float)
    z = np.where(bad, -np.inf, zmin).astype(float)
    return (e <= euler_limit_deg) & (z >= table.get("band_m", BAND_M)[0])


def _at_speed(held: np.ndarray, speeds: np.ndarray, depths: np.ndarray, speed) -> np.ndarray:
    """``held`` (rows, n_d, n_u) read at each depth's speed column (rows, n_d); every column
    must hold when no speed is given."""
    if speed is None:
        return held.all(axis=2)
    sorted_u = np.sort(speeds)
    use = np.empty((depths.size, speeds.size), dtype=bool)
    beyond = np.zeros(depths.size, dtype=bool)
    for j, z in enumerate(depths):
        value = speed(float(z))
        try:
            u = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"current speed {value!r} at {z:g} m for the depth floor is not a "
                            "number (m/s)") from None
        if not np.isfinite(u):
            raise ValueError(f"current speed {u} m/s at {z:g} m for the depth floor is not finite")
        u = abs(u)
        i_above = int(np.searchsorted(sorted_u, u - 1e-9))
        if i_above == speeds.size:           # faster than every column: not known to hold
            beyond[j], use[j] = True, False
            continue
        above = sorted_u[i_above]
        below = sorted_u[max(int(np.searchsorted(sorted_u, u + 1e-9, side="right")) - 1, 0)]
        # the columns of the bracketing speeds: one speed on a tabulated one or below the
        # table, else both neighbours; every column of a speed the table repeats (its seeds)
        use[j] = (speeds >= min(below, above) - 1e-9) & (speeds <= above + 1e-9)
    return (held | ~use[None]).all(axis=2) & ~beyond[None]


class DepthFloor:
    """``floor(t)``: the depth floor of the response table for the sea state at ``t`` (s) and,
    for a table with speeds, the current at each tabulated depth then.

    The speeds are the ``field``'s at ``t``, what a profiler on the turbine measures at the
    planning instant (as the H_s is the sea state's then); without a field every tabulated
    speed must hold.

    Parameters
    ----------
    sea : mcttool.sim.sea_states.SeaSchedule
    table : dict, optional
        Default: the shipped table.
    field : object with ``speed_at(times, depths)``, optional
    """

    def __init__(self, sea, table: dict | None = None, field=None):
        self.sea = sea
        if table is not None:
            check_table_layout(table, "given")
        self.table = table if table is not None else load_response_table()
        self.field = field
        # what every cell held, once: the floor is asked at every planning step
        self._held = _held(self.table, EULER_LIMIT_DEG)

    @classmethod
    def for_ocean(cls, sea, turbulence_ti: float | None, path: str | None = None, field=None):
        """The floor of a run's ocean: the table at ``path``, else the shipped one made with
        the run's turbulence intensity (None: no turbulence)."""
        table = load_response_table(path, None if path else turbulence_ti)
        made = table.get("turbulence_ti")
        if path and made != turbulence_ti:
            raise ValueError(f"response table {path} was made with turbulence_ti = {made}, "
                             f"the run has {turbulence_ti}")
        return cls(sea, table, field)

    def __call__(self, t: float) -> float:
        speed = None
        if self.field is not None and "current_m_s" in self.table:
            depths = np.asarray(self.table["depth_m"], dtype=float)
            row = np.abs(np.asarray(self.field.speed_at([t], depths), dtype=float)[0])
            speed = dict(zip(depths.tolist(), row.tolist())).__getitem__
        return _floor(self.sea.hs_at(t), self.table, self._held, speed)
