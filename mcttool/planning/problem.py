"""The depth-planning problem: settings, the depth grid, and the step tables every planner prices.

A planning step lasts T_p. At the planning instant t_k the turbine sits at z_k, chooses the target
z_{k+1} in {z_k - dz, z_k, z_k + dz} (clipped to the depth limits) and generates at z_{k+1} for the
rest of the step; the step is priced by a :class:`mcttool.power.NetPowerModel` with

* the mean generated power over the step at z_{k+1} (trapezoid over the field's own samples),
* the current the ballast is trimmed for before and after the step (paper eq. (14)): the mean
  current over the previous step at z_k and over this step at z_{k+1}. The trim follows the
  hour-mean current, not the 10-min turbulence (P1 low-passed its ADCP record at 1 h); at the
  first step the previous hour is clipped to the start of the field,
* the two depths (paper eq. (15)).

Why T_p = 1 h and dz = 10 m (the defaults):

* T_p = 1 h is P2's planning step (fact sheet §11.3). It is long against the plant: the slowest
  mode of the paper's linear model (eigenvalue -0.0033 +- 0.0021j) has a time constant of ~300 s,
  so a depth change settles in ~25 min, and the 10-min current field gives 6 samples per step.
* dz = 10 m: the fill change is |dB/dz| dz = (0.0365 / 14.02) * 10 = 0.026, which the pumps
  (7.45e-4 /s) deliver in 35 s, and which keeps every commanded step within +-10 m of the tracker's
  linearisation point. Pumping is therefore never the binding limit at 1 h; the tracker is. At
  10 m/h the whole 40-200 m range is crossed in 16 h, enough to follow the diurnal and
  multi-day structure of the Gulf Stream core. The energy of a 10 m rise is |zeta2| * 10 =
  0.37 kWh, small against the ~275 kWh generated per hour at 1.6 m/s, so the trade-off of
  eq. (12) is dominated by generation, as in the paper.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from mcttool import paper
from mcttool.power import (
    NetPowerModel,
    PowerSettings,
    SECONDS_PER_HOUR,
    make_power_model,
    mean_generated_power_kw,
)



@dataclass(frozen=True)
class PlanningSettings:
    """Settings of the planning problem shared by the environment and every planner.

    Attributes
    ----------
    t_p_s : float
        Planning step T_p, s (3600).
    dz_m : float
        Depth change of one rise/sink action, m (10); a multiple of ``grid_m``.
    grid_m : float
        Spacing of the depth grid, m (5, the ADCP bin size).
    z_min_m, z_max_m : float
        Depth limits, m (40 and 200, P2 / fact sheet §11.3).
    horizon_steps : int
        Planning horizon in steps, for the forecast seen by the planners (2, P2's T = 2 dt2).
    episode_steps : int
        Steps of an episode (24: the 24 h of the paper's comparison; a study or sweep run sets
        its own length with :meth:`for_hours`).
    start_depth_m : float
        Start depth of evaluation runs, m (50, the design depth).
    power_model : str
        ``"paper"`` (eqs. (12)-(15)) or ``"pump"`` (pump physics, fact sheet §11.1).
    params : mcttool.params.Params or None
        The turbine: the deepest allowed depth (:attr:`~mcttool.params.Params.max_depth`, the
        seabed less the clearance, within the cable's reach), the rotor area and the pump data
        of the power model come from it (None: the reference turbine, ``Params()``). Build
        settings for a turbine with :meth:`from_params`.
    """

    t_p_s: float = paper.PLANNING_STEP_S
    dz_m: float = 10.0
    grid_m: float = 5.0
    z_min_m: float = paper.PLANNING_DEPTH_MIN_M
    z_max_m: float = paper.PLANNING_DEPTH_MAX_M
    horizon_steps: int = 2
    episode_steps: int = 24
    start_depth_m: float = 50.0
    power_model: str = "paper"
    params: object = field(default=None, compare=False, repr=False)

    @classmethod
    def from_params(cls, params, **overrides) -> "PlanningSettings":
        """Settings for the turbine ``params``: P2's 40-200 m range, its deepest depth clipped to
        what the turbine may reach (on the grid), unless ``overrides`` set the limits."""
        grid = overrides.get("grid_m", cls.grid_m)
        z_min = overrides.get("z_min_m", paper.PLANNING_DEPTH_MIN_M)
        reach = z_min + grid * math.floor((params.max_depth - z_min) / grid + 1e-9)
        overrides.setdefault("z_max_m", min(paper.PLANNING_DEPTH_MAX_M, reach))
        return cls(params=params, **overrides)

    def for_hours(self, hours: float) -> "PlanningSettings":
        """These settings with ``episode_steps`` the steps of a run of ``hours`` h
        (:func:`run_steps`): what the oracle solves its DP over and how far it may plan.

        Raises
        ------
        ValueError
            ``hours`` is not a positive whole number of planning steps.
        """
        return dataclasses.replace(self, episode_steps=run_steps(hours, self.t_p_s))

    @property
    def turbine(self):
        """The turbine these settings plan for (:class:`mcttool.params.Params`)."""
        if self.params is not None:
            return self.params
        from mcttool.params import Params

        return Params()

    def __post_init__(self) -> None:
        for name in ("t_p_s", "dz_m", "grid_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PlanningSettings.{name} = {value!r} must be finite and > 0")
        ratio = self.dz_m / self.grid_m
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"PlanningSettings.dz_m = {self.dz_m} m must be a multiple of grid_m = {self.grid_m} m"
            )
        turbine = self.turbine
        if not 0.0 <= self.z_min_m < self.z_max_m <= turbine.max_depth:
            raise ValueError(
                f"depth limits [{self.z_min_m}, {self.z_max_m}] m must satisfy "
                f"0 <= z_min < z_max <= {turbine.max_depth} m (seabed {turbine.z_anchor} m less "
                f"{turbine.seabed_clearance} m clearance, cable {turbine.L_cable:.1f} m)"
            )
        span = (self.z_max_m - self.z_min_m) / self.grid_m
        if abs(span - round(span)) > 1e-9:
            raise ValueError(
                f"depth span {self.z_max_m - self.z_min_m} m is not a multiple of grid_m = {self.grid_m} m"
            )
        if self.horizon_steps < 1:
            raise ValueError(f"PlanningSettings.horizon_steps = {self.horizon_steps} must be >= 1")
        if self.episode_steps < 1:
            raise ValueError(f"PlanningSettings.episode_steps = {self.episode_steps} must be >= 1")
        check_depth(self.start_depth_m, self)
        make_power_model(self.power_model, self.t_p_h, turbine)  # validates the name

    @property
    def t_p_h(self) -> float:
        """Planning step, h."""
        return self.t_p_s / SECONDS_PER_HOUR

    @property
    def depths(self) -> np.ndarray:
        """Depth grid z_min, z_min + grid, ..., z_max, m."""
        n = int(round((self.z_max_m - self.z_min_m) / self.grid_m)) + 1
        return self.z_min_m + self.grid_m * np.arange(n)

    @property
    def step_cells(self) -> int:
        """Grid cells per rise/sink action."""
        return int(round(self.dz_m / self.grid_m))

    def power(self) -> NetPowerModel:
        """The step pricing model of these settings."""
        return make_power_model(self.power_model, self.t_p_h, self.turbine)

    @property
    def generation(self) -> PowerSettings:
        """rho, A, c_p of P_G (paper eq. (13)) for this turbine: its rotor area pi R^2.

        Every table the planners and the evaluation price (:func:`step_tables`, the forecast
        tables of :mod:`mcttool.planning.planners`) takes P_G from here, so a turbine with
        another rotor is priced with its own area everywhere.
        """
        return PowerSettings.from_params(self.turbine, t_p_h=self.t_p_h)


# Rewards of the environment: net energy of the step, that energy less the best energy any
# depth held over the step could have earned (its regret, an action-independent baseline), or
# the paper's eq. (11) indicator.
REWARD_MODES = ("energy", "regret", "paper")

# Actions of the environment and of every planner: Discrete(3), starting at 0 (STYLE §7).
RISE, HOLD, SINK = 0, 1, 2
ACTION_NAMES = ("rise", "hold", "sink")
ACTION_SIGN = np.array([-1, 0, 1])  # z positive down: rising lowers z


def run_steps(hours: float, t_p_s: float) -> int:
    """Planning steps of ``t_p_s`` s in a run of ``hours`` h.

    Raises
    ------
    ValueError
        ``hours`` is not a positive whole number of planning steps.
    """
    steps = hours * SECONDS_PER_HOUR / t_p_s
    n = int(round(steps))
    if n < 1 or abs(steps - n) > 1e-9:
        raise ValueError(f"hours = {hours:g} must be a positive whole number of planning steps "
                         f"of {t_p_s / SECONDS_PER_HOUR:g} h")
    return n


def check_depth(depth_m: float, settings: PlanningSettings) -> float:
    """Return ``depth_m`` as a float, or raise ValueError if it is outside the depth limits."""
    z = float(depth_m)
    if not math.isfinite(z) or z < settings.z_min_m - 1e-9 or z > settings.z_max_m + 1e-9:
        raise ValueError(
            f"depth {depth_m!r} m is outside the depth limits [{settings.z_min_m}, {settings.z_max_m}] m"
        )
    return z


def depth_index(depth_m: float, settings: PlanningSettings) -> int:
    """Index of ``depth_m`` on the depth grid; it must lie on the grid (within 1 mm)."""
    z = check_depth(depth_m, settings)
    pos = (z - settings.z_min_m) / settings.grid_m
    idx = int(round(pos))
    if abs(pos - idx) * settings.grid_m > 1e-3:
        raise ValueError(
            f"depth {depth_m} m is not on the {settings.grid_m} m planning grid from {settings.z_min_m} m"
        )
    return idx


def next_index(idx, action, settings: PlanningSettings):
    """Depth index after ``action`` (RISE/HOLD/SINK) from ``idx``, clipped to the grid."""
    n = len(settings.depths)
    return np.clip(np.asarray(idx) + ACTION_SIGN[np.asarray(action)] * settings.step_cells, 0, n - 1)


def _bracket(grid: np.ndarray, x: np.ndarray):
    """Left index and linear weight of each x in a strictly increasing grid (x inside the grid)."""
    i = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, grid.size - 2)
    w = np.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0.0, 1.0)
    return i, w


def depth_interp(depths: np.ndarray, row: np.ndarray, z) -> np.ndarray:
    """Linear interpolation of one time's ``row`` (on ``depths``) at the depths ``z`` (inside
    them), the depth step of :meth:`SpeedField.speed_at`."""
    zs = np.atleast_1d(np.asarray(z, dtype=float))
    out = np.empty(zs.size)
    last = depths.size - 2
    left = (np.searchsorted(depths, zs, side="right") - 1).tolist()
    for m, (zm, i) in enumerate(zip(zs.tolist(), left)):   # a few depths: scalar arithmetic,
        j = min(max(i, 0), last)                            # the rounding of _bracket
        lo, hi = float(depths[j]), float(depths[j + 1])
        w = min(max((zm - lo) / (hi - lo), 0.0), 1.0)
        out[m] = row[j] * (1.0 - w) + row[j + 1] * w
    return out


def bracket_scalar(grid: np.ndarray, x: float) -> tuple[int, float]:
    """:func:`_bracket` of one value ``x`` (inside ``grid``): ``(left index, weight)``."""
    # bisect_right is searchsorted(side="right") on a sorted grid (NaN too: past the end),
    # without numpy's dispatch, which costs more than the search on a scalar (several calls
    # per closed-loop sample)
    i = min(max(bisect.bisect_right(grid, x) - 1, 0), grid.size - 2)
    lo, hi = float(grid[i]), float(grid[i + 1])
    return i, min(max((x - lo) / (hi - lo), 0.0), 1.0)


@dataclass(frozen=True)
class SpeedField:
    """Current speed on a (time, depth) grid: the plain-array form the planners work on.

    Attributes
    ----------
    times_s : ndarray, shape (n_t,)
        Time since the field's first sample, s, strictly increasing.
    depths : ndarray, shape (n_z,)
        Depths, m, positive down, strictly increasing.
    speed : ndarray, shape (n_t, n_z)
        Current speed, m/s, finite and >= 0.
    name : str
        Label used in reports (e.g. ``"low shear"``).
    direction : ndarray, shape (n_t, n_z), or None
        Direction the current flows to, rad, clockwise from north (compass convention); None
        for a field that gives speed only.

    This is the field protocol every part reads (planners, forecasters, the plant's
    environment): ``times_s``, ``depths``, ``speed_at(t, z)`` and ``direction_at(t, z)``.
    """

    times_s: np.ndarray
    depths: np.ndarray
    speed: np.ndarray
    name: str = "field"
    attrs: dict = field(default_factory=dict, compare=False)
    direction: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=float)
        z = np.asarray(self.depths, dtype=float)
        v = np.asarray(self.speed, dtype=float)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "depths", z)
        object.__setattr__(self, "speed", v)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("SpeedField.times_s must be 1-D, >= 2 samples, strictly increasing")
        if z.ndim != 1 or z.size < 2 or np.any(np.diff(z) <= 0):
            raise ValueError("SpeedField.depths must be 1-D, >= 2 depths, strictly increasing")
        if v.shape != (t.size, z.size):
            raise ValueError(f"SpeedField.speed has shape {v.shape}, expected {(t.size, z.size)}")
        bad = ~np.isfinite(v)
        if bad.any():
            raise ValueError(f"SpeedField.speed has {int(bad.sum())} non-finite values (NaN/inf)")
        if (v < 0).any():
            raise ValueError(f"SpeedField.speed has negative speeds (min {v.min():.3g} m/s)")
        if self.direction is not None:
            d = np.asarray(self.direction, dtype=float)
            if d.shape != v.shape or not np.isfinite(d).all():
                raise ValueError(f"SpeedField.direction must be finite with the speed's shape "
                                 f"{v.shape}, got {d.shape}")
            object.__setattr__(self, "direction", d)
            # velocity components (east, north), interpolated for the direction
            object.__setattr__(self, "_components", (v * np.sin(d), v * np.cos(d)))

    @classmethod
    def from_current_field(cls, current_field, name: str | None = None) -> "SpeedField":
        """Build from a :class:`mcttool.ocean.CurrentField` (speed, and the direction of its
        east and north components where it has them)."""
        ds = current_field.ds
        speed = np.asarray(ds["speed"].transpose("time", "depth").values, dtype=float)
        direction = None
        if "east" in ds and "north" in ds:
            east = np.asarray(ds["east"].transpose("time", "depth").values, dtype=float)
            north = np.asarray(ds["north"].transpose("time", "depth").values, dtype=float)
            if np.isfinite(east).all() and np.isfinite(north).all():
                direction = np.arctan2(east, north)
        label = name or str(ds.attrs.get("name", ds.attrs.get("title", "field")))
        return cls(np.asarray(current_field.times_s, float), np.asarray(current_field.depths, float),
                   speed, name=label, attrs=dict(ds.attrs), direction=direction)

    def without_direction(self) -> "SpeedField":
        """The same speeds with the current along the mooring axis at every time and depth."""
        return SpeedField(self.times_s, self.depths, self.speed, name=self.name, attrs=self.attrs)

    def lowpassed(self, width_s: float) -> "SpeedField":
        """The field with a centred running mean of ``width_s`` over time (speed, and the
        direction of the running mean of the velocity components)."""
        from mcttool.ocean.synthetic import running_mean

        dt = float(np.median(np.diff(self.times_s)))
        direction = None
        if self.direction is not None:
            east = running_mean(self.speed * np.sin(self.direction), width_s, dt)
            north = running_mean(self.speed * np.cos(self.direction), width_s, dt)
            direction = np.arctan2(east, north)
        return SpeedField(self.times_s, self.depths, running_mean(self.speed, width_s, dt),
                          name=f"{self.name}, {width_s / 3600:g} h running mean",
                          attrs={**self.attrs, "lowpass_s": width_s}, direction=direction)

    @property
    def duration_s(self) -> float:
        """Time span covered, s."""
        return float(self.times_s[-1] - self.times_s[0])

    def speed_at(self, t_s, depths_m) -> np.ndarray:
        """Bilinear interpolation of the speed at times ``t_s`` (1-D) and depths (1-D), m/s.

        Returns an array of shape (len(t_s), len(depths_m)). Raises ValueError outside the field.
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        z = np.atleast_1d(np.asarray(depths_m, dtype=float))
        tol = 1e-6
        if t.min() < self.times_s[0] - tol or t.max() > self.times_s[-1] + tol:
            raise ValueError(
                f"time {t.min():.0f}..{t.max():.0f} s is outside the field "
                f"[{self.times_s[0]:.0f}, {self.times_s[-1]:.0f}] s"
            )
        if z.min() < self.depths[0] - tol or z.max() > self.depths[-1] + tol:
            raise ValueError(
                f"depth {z.min()}..{z.max()} m is outside the field [{self.depths[0]}, {self.depths[-1]}] m"
            )
        return self._bilinear(self.speed, t, z)

    def direction_at(self, t_s, depths_m) -> np.ndarray:
        """Direction the current flows to at times ``t_s`` and depths, rad clockwise from north.

        Interpolated as the direction of the bilinearly interpolated velocity; zeros for a
        field without direction. Shape (len(t_s), len(depths_m)).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        z = np.atleast_1d(np.asarray(depths_m, dtype=float))
        if self.direction is None:
            self.speed_at(t, z)   # same range checks
            return np.zeros((t.size, z.size))
        east, north = (self._bilinear(c, t, z) for c in self._components)
        return np.arctan2(east, north)

    def rows_at(self, t_s: float) -> tuple:
        """The field at one time on all its depths: ``(speed, east, north)``, m/s.

        The time interpolation of :meth:`speed_at` (same arithmetic, so the same values at
        the field's depths); east and north are None for a field without direction. The
        closed loop asks for one time several times per sample (the plant's profile, the
        recorded current, the controller), so the last time's rows are kept.
        """
        t = float(t_s)
        cache = self.__dict__.get("_rows_cache")
        if cache is not None and cache[0] == t:
            return cache[1]
        tol = 1e-6
        if not self.times_s[0] - tol <= t <= self.times_s[-1] + tol:
            raise ValueError(f"time {t:.0f} s is outside the field "
                             f"[{self.times_s[0]:.0f}, {self.times_s[-1]:.0f}] s")
        i, w = bracket_scalar(self.times_s, t)

        def row(values):
            return values[i] * (1.0 - w) + values[i + 1] * w

        comps = self.__dict__.get("_components")
        rows = (row(self.speed),) + ((None, None) if comps is None else tuple(map(row, comps)))
        object.__setattr__(self, "_rows_cache", (t, rows))
        return rows

    def _bilinear(self, values: np.ndarray, t: np.ndarray, z: np.ndarray) -> np.ndarray:
        it, wt = _bracket(self.times_s, t)
        rows = values[it] * (1.0 - wt)[:, None] + values[it + 1] * wt[:, None]
        jz, wz = _bracket(self.depths, z)
        return rows[:, jz] * (1.0 - wz) + rows[:, jz + 1] * wz

    def mean_speed(self, t_s, depths_m, window_s: float, centred: bool = True) -> np.ndarray:
        """Time-mean speed over a window around (``centred``) or ending at each time, m/s.

        The mean is the trapezoid of the bilinear interpolant on the field's own sampling
        interval; where the window reaches beyond the field's span the edge sample is held
        (a window ending at the first sample averages that sample), so near either end the
        mean leans towards the edge value. Shape (len(t_s), len(depths_m)).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if window_s <= 0:
            return self.speed_at(t, depths_m)
        dt = float(np.median(np.diff(self.times_s)))
        n = max(2, int(round(window_s / dt)) + 1)
        offsets = np.linspace(-0.5 * window_s, 0.5 * window_s, n) if centred else np.linspace(-window_s, 0.0, n)
        tt = np.clip(t[:, None] + offsets[None, :], self.times_s[0], self.times_s[-1])
        v = self.speed_at(tt.ravel(), depths_m).reshape(t.size, n, -1)
        w = np.ones(n)
        w[[0, -1]] = 0.5
        return np.tensordot(w / w.sum(), v, axes=([0], [1]))

    def window(self, t0_s: float, t1_s: float) -> "SpeedField":
        """The samples with t0 <= t <= t1, times re-based so the window starts at its first sample."""
        keep = (self.times_s >= t0_s - 1e-6) & (self.times_s <= t1_s + 1e-6)
        if keep.sum() < 2:
            raise ValueError(f"window [{t0_s}, {t1_s}] s holds fewer than 2 samples of the field")
        return SpeedField(self.times_s[keep], self.depths, self.speed[keep], name=self.name,
                          attrs=self.attrs,
                          direction=None if self.direction is None else self.direction[keep])


@dataclass(frozen=True)
class StepTables:
    """Per-step, per-depth inputs of the step pricing over an episode.

    Attributes
    ----------
    t0_s : float
        Start of the episode, s (field time).
    gen_kw : ndarray, shape (n_steps, n_z)
        Mean generated power during step k at grid depth j, kW.
    v_start, v_end : ndarray, shape (n_steps, n_z)
        Mean current at depth j over the step before t_k and over step k (the current the ballast
        is trimmed for before and after the step), m/s.
    depths : ndarray, shape (n_z,)
        The planning depth grid, m.
    """

    t0_s: float
    gen_kw: np.ndarray
    v_start: np.ndarray
    v_end: np.ndarray
    depths: np.ndarray

    @property
    def n_steps(self) -> int:
        """Number of steps."""
        return self.gen_kw.shape[0]


def step_tables(speed_field: SpeedField, t0_s: float, n_steps: int, settings: PlanningSettings,
                sub_samples: int | None = None, power: PowerSettings | None = None) -> StepTables:
    """Price-ready tables of ``n_steps`` planning steps from ``t0_s`` on a field.

    Parameters
    ----------
    speed_field : SpeedField
        The (true or sampled) current.
    t0_s : float
        Start, s (field time).
    n_steps : int
        Number of planning steps.
    settings : PlanningSettings
        Depth grid and step.
    sub_samples : int or None
        Sub-intervals per step for the generation mean; None uses the field's own sampling interval.
    power : PowerSettings or None
        rho, A, c_p of P_G; None takes the turbine's (:attr:`PlanningSettings.generation`).
    """
    if power is None:
        power = settings.generation
    if n_steps < 1:
        raise ValueError(f"n_steps = {n_steps} must be >= 1")
    if sub_samples is None:
        dt_field = float(np.median(np.diff(speed_field.times_s)))
        sub_samples = max(1, int(round(settings.t_p_s / dt_field)))
    depths = settings.depths
    t_fine = t0_s + settings.t_p_s / sub_samples * np.arange(n_steps * sub_samples + 1)
    v_fine = speed_field.speed_at(t_fine, depths)  # (n_steps*sub + 1, n_z)
    idx = np.arange(n_steps)[:, None] * sub_samples + np.arange(sub_samples + 1)[None, :]
    gen = mean_generated_power_kw(v_fine[idx], power, axis=1)  # (n_steps, n_z)
    # Mean current of the step ending at each planning instant (the first one: the hour before t0).
    t_grid = t0_s + settings.t_p_s * np.arange(n_steps + 1)
    v_grid = speed_field.mean_speed(t_grid, depths, settings.t_p_s, centred=False)
    return StepTables(float(t0_s), gen, v_grid[:-1], v_grid[1:], depths)
