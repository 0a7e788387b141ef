"""Sea states of a closed-loop run: a named sea, calm, or a seeded series of H_s for a study.

Named states (fact sheet §9.5, the NOAA/CDIP Fort Pierce buoy values P1 gives for its three
records; :data:`mcttool.plant.environment.SEA_STATES`):

``calm``         no waves
``normal``       H_s 0.8 m from 60 deg (1 Oct)
``low_current``  H_s 2.0 m from 80 deg (25 Sep)
``irma``         H_s 5.0 m from 90 deg (11 Sep, hurricane Irma)

``series`` (the study's default) is a seeded H_s time series with these statistics, all stated
choices (the fact sheets give the record's three values, no climatology):

* ``ln H_s`` is a stationary Ornstein-Uhlenbeck (AR(1)) process: a log-normal H_s with median
  :data:`SERIES_MEDIAN_HS_M` = 1.2 m and log standard deviation :data:`SERIES_SIGMA_LN` = 0.5,
  autocorrelation time :data:`SERIES_TAU_S` = 6 h (the "several hours" over which a sea
  builds and decays);
* clipped to the record's range :data:`SERIES_BOUNDS_M` = 0.8-5.0 m;
* one sea state per :data:`SERIES_BLOCK_S` = 30 min (the usual stationarity window of a
  spectral sea-state estimate), each with its own phase seed (``seed * 100003 + i`` for the
  block ``i``);
* the direction is interpolated in H_s through the record's three states (60 deg at 0.8 m,
  80 deg at 2.0 m, 90 deg at 5.0 m): the larger seas of the record came from further east.

Directions are compass "from" directions; :meth:`SeaSchedule.at` turns them into the plant's
frame, whose X axis is the mooring axis.

A run gives its one seed to the series, to the sensor noise and to the turbulence. The series'
H_s draws come from the seed's :data:`~mcttool.random_streams.HS_SERIES` stream and each
state's phases from :data:`~mcttool.random_streams.WAVE_PHASES`, so the sea shares no draws
with the run's other processes: they are physically independent (:mod:`mcttool.random_streams`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mcttool.plant.environment import SEA_STATES, SUBSTEPS_PER_PERIOD, SeaState
from mcttool.random_streams import HS_SERIES, stream_rng

__all__ = ["SEA_STATE_NAMES", "SeaSchedule", "hs_series", "named_sea_state", "sea_schedule",
           "check_resolvable", "SERIES_MEDIAN_HS_M", "SERIES_SIGMA_LN", "SERIES_TAU_S",
           "SERIES_BOUNDS_M", "SERIES_BLOCK_S"]

SERIES_MEDIAN_HS_M = 1.2          # median H_s of the series, m (choice)
SERIES_SIGMA_LN = 0.5             # standard deviation of ln H_s (choice)
SERIES_TAU_S = 6 * 3600.0         # autocorrelation time of ln H_s, s (choice)
SERIES_BOUNDS_M = (0.8, 5.0)      # the reference record's H_s range, m (fact sheet §9.5)
SERIES_BLOCK_S = 1800.0           # length of one stationary sea state, s (choice)
#: The record's (H_s, from-direction) pairs the series' direction is interpolated through.
RECORD_HS_DIR = ((0.8, 60.0), (2.0, 80.0), (5.0, 90.0))

SEA_STATE_NAMES = (*SEA_STATES, "series")


def named_sea_state(name: str, seed: int = 0) -> SeaState:
    """The named sea state ``name`` (not ``series``) with component phases from ``seed``."""
    if name not in SEA_STATES:
        raise ValueError(f"sea state {name!r} is not one of {', '.join(SEA_STATE_NAMES)}")
    s = SEA_STATES[name]
    return SeaState(s.hs, s.direction_deg, seed=seed)


def hs_series(n_blocks: int, seed: int, *, median_m: float = SERIES_MEDIAN_HS_M,
              sigma_ln: float = SERIES_SIGMA_LN, tau_s: float = SERIES_TAU_S,
              block_s: float = SERIES_BLOCK_S, bounds=SERIES_BOUNDS_M) -> np.ndarray:
    """Seeded H_s of ``n_blocks`` consecutive sea states, m (module docstring).

    The first block is drawn from the stationary distribution; the AR(1) coefficient
    ``exp(-block_s / tau_s)`` gives the autocorrelation time ``tau_s``.
    """
    if n_blocks < 1:
        raise ValueError(f"n_blocks = {n_blocks} must be >= 1")
    if not (np.isfinite(median_m) and median_m > 0 and np.isfinite(sigma_ln) and sigma_ln >= 0
            and np.isfinite(tau_s) and tau_s > 0):
        raise ValueError(f"series statistics median {median_m} m, sigma_ln {sigma_ln}, tau "
                         f"{tau_s} s must be > 0 (sigma_ln >= 0)")
    rng = stream_rng(seed, HS_SERIES)
    a = np.exp(-block_s / tau_s)
    g = np.empty(n_blocks)
    g[0] = rng.standard_normal()
    innovations = rng.standard_normal(n_blocks) * np.sqrt(1.0 - a * a)
    for i in range(1, n_blocks):
        g[i] = a * g[i - 1] + innovations[i]
    return np.clip(median_m * np.exp(sigma_ln * g), *bounds)


def direction_for_hs(hs) -> np.ndarray:
    """From-direction (deg) for ``hs`` (m), interpolated through the record's three states."""
    h, d = np.array(RECORD_HS_DIR).T
    return np.interp(hs, h, d)


def check_resolvable(sea: SeaState, max_substep_s: float) -> None:
    """ValueError unless the integrator's sub-step resolves the sea's shortest wave period."""
    if sea.calm:
        return
    need = sea.shortest_period / SUBSTEPS_PER_PERIOD
    if max_substep_s > need + 1e-12:
        raise ValueError(f"wave period {sea.shortest_period:.3g} s (omega_max = "
                         f"{sea.omega_max:g} rad/s) needs integrator sub-steps <= {need:.3g} s; "
                         f"the plant's is {max_substep_s:g} s")


@dataclass(frozen=True)
class SeaSchedule:
    """Sea states over time: ``states[i]`` holds on ``[t0 + i block, t0 + (i+1) block)``.

    Attributes
    ----------
    states : tuple of SeaState
        Compass from-directions.
    t0_s, block_s : float
        Start and length of each state, s (a single state holds for ever).
    name : str
    """

    states: tuple
    t0_s: float = 0.0
    block_s: float = SERIES_BLOCK_S
    name: str = "series"

    def state_at(self, t: float) -> SeaState:
        """The sea state (compass directions) at time ``t`` (s)."""
        if len(self.states) == 1:
            return self.states[0]
        i = int(min(max((t - self.t0_s) // self.block_s, 0), len(self.states) - 1))
        return self.states[i]

    def at(self, t: float, axis_rad: float = 0.0) -> SeaState:
        """The sea state at ``t`` in the plant's frame (X along the mooring axis ``axis_rad``,
        a compass direction in rad)."""
        return _in_plant_frame(self.state_at(t), float(axis_rad))

    def hs_at(self, t: float) -> float:
        return float(self.state_at(t).hs)


@lru_cache(maxsize=256)
def _in_plant_frame(s: SeaState, axis_rad: float) -> SeaState:
    """``s`` with its direction from the mooring axis ``axis_rad`` (rad); one object per state
    and axis, so that the plant packs each state's waves once."""
    if s.calm or axis_rad == 0.0:
        return s
    rel = float(np.mod(s.direction_deg - np.degrees(axis_rad), 360.0))
    # only the direction turns: the spectrum, the spreading and the phases are the state's
    return dataclasses.replace(s, direction_deg=0.0 if rel >= 360.0 else rel)


def sea_schedule(name: str, *, seed: int = 0, t0_s: float = 0.0,
                 duration_s: float = 86400.0) -> SeaSchedule:
    """The sea of a run: a named state, or the ``series`` over ``[t0_s, t0_s + duration_s]``."""
    if name == "series":
        n = max(1, int(np.ceil(duration_s / SERIES_BLOCK_S)))
        hs = hs_series(n, seed)
        dirs = direction_for_hs(hs)
        states = tuple(SeaState(float(h), float(d), seed=seed * 100003 + i)
                       for i, (h, d) in enumerate(zip(hs, dirs)))
        return SeaSchedule(states, t0_s, SERIES_BLOCK_S, "series")
    return SeaSchedule((named_sea_state(name, seed),), t0_s, SERIES_BLOCK_S, name)
