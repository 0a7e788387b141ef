"""``DepthPlanningEnv``: the depth-planning problem as a gymnasium environment.

One step is one planning step T_p (1 h by default). Actions are ``Discrete(3)``: 0 rise dz,
1 hold, 2 sink dz (clipped at the depth limits). The observation (:func:`build_observation`,
layout in :func:`observation_names`) is normalised and comes in three kinds
(:data:`OBSERVATIONS`):

``"paper"``
    The paper's state s_k = [x_k, v_c(k)] reduced to what a depth decision depends on: the
    depth, scaled to [-1, 1] over the depth limits, and the current at that depth now (the
    forecast's value at lead 0: measured, or the GP nowcast), divided by 2 m/s.
``"local"``
    The paper's two entries, the sine and cosine of the time of day, and for every lead
    h = 1..H and every candidate depth z + j dz (j = -H..H, clipped to the limits, the depths
    reachable within the horizon) the forecast mean minus the current now and the forecast std,
    both divided by 0.2 m/s.
``"profile"``
    As ``"local"``, but the forecast mean and std at leads h = 0..H cover every planning depth,
    as offsets z + j dz with j = -J..J, J = (z_max - z_min) / dz (clipped to the limits: an
    offset beyond a limit repeats the limit's value, "no better water there"). The network
    sees where in the whole water column the forecast puts the energy and how sure it is,
    relative to where the turbine is, so one rule ("rise toward faster water") holds at every
    depth.

Episodes are drawn by an episode source: :class:`HistoricalEpisodes` (windows of real or synthetic
fields, random start times on the field's own sampling grid) or :class:`GPSampleEpisodes` (fields
sampled from a fitted GP). Rewards: ``"energy"`` (net energy of the step, divided by
``reward_scale_kwh``), ``"regret"`` (that energy less the largest net energy of holding any
planning depth over the same step, divided by ``reward_scale_kwh``; about <= 0, a move can
save a little of the hold's pumping) or ``"paper"`` (eq.
(11): 1 if the step's net power at the chosen depth exceeds the net power of holding the depth,
else 0).

The regret's baseline ``b_k = max_j E_hold(k, j)`` depends on the episode's data and the step
only, not on the turbine's depth or actions, so every policy's return changes by the same
``sum_k gamma^k b_k`` and the optimal policy is the energy reward's. What it removes from the
learning targets is the hour-to-hour swing of the whole water column's energy (the cube of a
current that varies by tens of percent over a day), which the energy reward's Q-values must
carry although no action changes it; the depth decisions differ by a few percent of that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import gymnasium as gym
import numpy as np

from mcttool.planning.forecast import CachedForecaster, NoisyTruthForecaster, forecast_on
from mcttool.planning.problem import (
    ACTION_NAMES,
    HOLD,
    REWARD_MODES,
    PlanningSettings,
    SpeedField,
    StepTables,
    depth_index,
    next_index,
    step_tables,
)

ENV_ID = "mcttool/DepthPlanning-v0"
SPEED_SCALE = 2.0  # m/s
DSPEED_SCALE = 0.2  # m/s
OBS_CLIP = 10.0
SECONDS_PER_DAY = 86400.0


OBSERVATIONS = ("paper", "local", "profile")


def check_observation(kind: str) -> str:
    """Return ``kind`` if it is one of :data:`OBSERVATIONS`, else raise ValueError."""
    if kind not in OBSERVATIONS:
        raise ValueError(f"observation {kind!r} is not one of {OBSERVATIONS}")
    return kind


def _offsets_and_leads(settings: PlanningSettings, kind: str) -> tuple[range, range]:
    """Depth offsets j (units of dz) and leads h (steps) of the forecast block of ``kind``."""
    if kind == "profile":
        reach = int(math.ceil((settings.z_max_m - settings.z_min_m) / settings.dz_m - 1e-9))
        return range(-reach, reach + 1), range(0, settings.horizon_steps + 1)
    return range(-settings.horizon_steps, settings.horizon_steps + 1), range(1, settings.horizon_steps + 1)


def observation_names(settings: PlanningSettings, kind: str = "local") -> list[str]:
    """Names of the observation entries, in order (the layout a saved model is checked against)."""
    names = ["depth", "speed_now"]
    if check_observation(kind) == "paper":
        return names
    names += ["sin_time_of_day", "cos_time_of_day"]
    offsets, leads = _offsets_and_leads(settings, kind)
    for block in ("dmean", "std"):
        for h in leads:
            names += [f"{block}_lead{h}_off{j:+d}" for j in offsets]
    return names


def candidate_indices(idx: int, settings: PlanningSettings, kind: str = "local") -> np.ndarray:
    """Grid indices of the depths z + j dz of the observation's forecast block, clipped to the grid."""
    offsets, _ = _offsets_and_leads(settings, kind)
    return np.clip(idx + np.asarray(offsets) * settings.step_cells, 0, len(settings.depths) - 1)


def request_forecast(forecaster, t_s: float, settings: PlanningSettings,
                     horizon_steps: int | None = None):
    """Ask a forecaster for what the planners need at ``t_s``: the horizon on the whole grid."""
    steps = settings.horizon_steps if horizon_steps is None else int(horizon_steps)
    return forecaster.forecast(t_s, steps * settings.t_p_s, settings.depths, dt_s=settings.t_p_s)


def build_observation(t_s: float, depth_m: float, forecast, settings: PlanningSettings,
                      clock_offset_s: float = 0.0, kind: str = "local") -> np.ndarray:
    """The normalised observation at time ``t_s`` (field time, s) and depth (m); see the module.

    Parameters
    ----------
    t_s : float
        Planning instant, s.
    depth_m : float
        Depth, m, on the planning grid.
    forecast : Forecast-like
        Forecast from ``t_s`` covering ``horizon_steps * t_p_s``.
    settings : PlanningSettings
        Grid and horizon.
    clock_offset_s : float
        Time of day of the field's t = 0, s.
    kind : str
        One of :data:`OBSERVATIONS`.
    """
    check_observation(kind)
    idx = depth_index(depth_m, settings)
    cand = settings.depths[candidate_indices(idx, settings, kind)]
    _, lead_steps = _offsets_and_leads(settings, kind)
    leads = t_s + settings.t_p_s * np.arange(0, settings.horizon_steps + 1)
    mean, std = forecast_on(forecast, leads, np.concatenate([[settings.depths[idx]], cand]))
    v_now = mean[0, 0]
    z_norm = 2.0 * (settings.depths[idx] - settings.z_min_m) / (settings.z_max_m - settings.z_min_m) - 1.0
    head = [z_norm, v_now / SPEED_SCALE]
    if kind != "paper":
        phase = 2.0 * math.pi * ((t_s + clock_offset_s) % SECONDS_PER_DAY) / SECONDS_PER_DAY
        rows = np.asarray(lead_steps)
        dmean = (mean[rows, 1:] - v_now) / DSPEED_SCALE
        dstd = std[rows, 1:] / DSPEED_SCALE
        head = head + [math.sin(phase), math.cos(phase)] + list(dmean.ravel()) + list(dstd.ravel())
    obs = np.asarray(head, dtype=np.float32)
    return np.clip(obs, -OBS_CLIP, OBS_CLIP)


@dataclass(frozen=True)
class Episode:
    """One episode: the true field, its start, the forecaster, a label and, in the closed
    loop, the depth floor ``depth_floor(t) -> m`` the loop lowers shallower targets to (None:
    the planning range's own top)."""

    field: SpeedField
    t0_s: float
    forecaster: object
    label: str = ""
    depth_floor: Callable[[float], float] | None = None


def noisy_truth_factory(noise_fraction: float = 0.05, seed: int = 0) -> Callable:
    """Forecaster factory: :class:`NoisyTruthForecaster` on each field (cached)."""
    def make(speed_field: SpeedField):
        return CachedForecaster(NoisyTruthForecaster(speed_field, noise_fraction, seed))
    return make


class HistoricalEpisodes:
    """Episodes cut from fields (real or synthetic) at random start times.

    Parameters
    ----------
    fields : sequence of SpeedField
        The fields.
    windows : sequence of (float, float) or None
        Per field, the time span [t_start, t_end] (s) episodes must lie in (training days); None
        uses the whole field. The forecast horizon past the end is allowed (forecasters clamp).
    settings : PlanningSettings
        Episode length and step.
    forecaster_factory : callable
        ``factory(field) -> forecaster``, called once per field.
    start_every_s : float or None
        Start times are the field samples on multiples of this, s; None means T_p (episodes start
        on the planning clock, so every forecast origin recurs and the forecast cache works).
    """

    def __init__(self, fields: Sequence[SpeedField], settings: PlanningSettings = PlanningSettings(),
                 windows: Sequence[tuple[float, float]] | None = None,
                 forecaster_factory: Callable | None = None, start_every_s: float | None = None):
        if len(fields) == 0:
            raise ValueError("HistoricalEpisodes needs at least one field")
        self.fields = list(fields)
        self.settings = settings
        factory = forecaster_factory or noisy_truth_factory()
        self.forecasters = [factory(f) for f in self.fields]
        if windows is None:
            windows = [(float(f.times_s[0]), float(f.times_s[-1])) for f in self.fields]
        if len(windows) != len(self.fields):
            raise ValueError(f"{len(windows)} windows for {len(self.fields)} fields")
        span = settings.episode_steps * settings.t_p_s
        every = settings.t_p_s if start_every_s is None else float(start_every_s)
        if not every > 0:
            raise ValueError(f"start_every_s {start_every_s!r} must be > 0")
        self.starts = []
        for f, (a, b) in zip(self.fields, windows):
            on_clock = np.abs(f.times_s / every - np.round(f.times_s / every)) * every < 1e-3
            t = f.times_s[on_clock & (f.times_s >= a - 1e-6) & (f.times_s + span <= b + 1e-6)]
            if t.size == 0:
                raise ValueError(
                    f"field {f.name!r}: window [{a:.0f}, {b:.0f}] s is shorter than one episode ({span:.0f} s)"
                )
            self.starts.append(t)

    def sample(self, rng: np.random.Generator) -> Episode:
        """A random field and start time."""
        i = int(rng.integers(len(self.fields)))
        t0 = float(self.starts[i][rng.integers(self.starts[i].size)])
        return Episode(self.fields[i], t0, self.forecasters[i], label=f"{self.fields[i].name}")

    def episode(self, field_index: int, t0_s: float) -> Episode:
        """The episode of a given field and start (for evaluation)."""
        if not 0 <= field_index < len(self.fields):
            raise ValueError(f"field_index {field_index} outside 0..{len(self.fields) - 1}")
        return Episode(self.fields[field_index], float(t0_s), self.forecasters[field_index],
                       label=self.fields[field_index].name)


class GPSampleEpisodes:
    """Episodes on current fields sampled from a fitted GP (``gp.sample_fields``).

    Each episode draws one sample over the episode plus the forecast horizon, on the planning
    depth grid, at the GP's own time step ``dt_s``; the planner then sees that sample through a
    noisy-truth forecaster (the GP cannot forecast its own unconditioned sample better).

    Parameters
    ----------
    gp : object
        Has ``sample_fields(t0_s, horizon_s, depths, n, seed)`` -> (n, n_t, n_z).
    t_range : (float, float)
        Range of the start times, s.
    settings : PlanningSettings
        Episode length and grid.
    dt_s : float
        Time step of the samples, s (600).
    forecaster_factory : callable or None
        ``factory(field) -> forecaster``; default noisy truth.
    """

    def __init__(self, gp, t_range: tuple[float, float], settings: PlanningSettings = PlanningSettings(),
                 dt_s: float = 600.0, forecaster_factory: Callable | None = None):
        self.gp = gp
        self.t_range = (float(t_range[0]), float(t_range[1]))
        if not self.t_range[1] >= self.t_range[0]:
            raise ValueError(f"t_range {t_range} must be increasing")
        self.settings = settings
        self.dt_s = float(dt_s)
        self.factory = forecaster_factory or noisy_truth_factory()

    def sample(self, rng: np.random.Generator) -> Episode:
        """Draw a start time and one GP sample."""
        s = self.settings
        t0 = float(rng.uniform(*self.t_range))
        t0 = math.floor(t0 / self.dt_s) * self.dt_s
        horizon = (s.episode_steps + s.horizon_steps) * s.t_p_s
        seed = int(rng.integers(2**31 - 1))
        try:
            samples = np.asarray(self.gp.sample_fields(t0, horizon, s.depths, 1, seed, dt_s=self.dt_s))
        except TypeError:  # a sampler without the optional dt_s argument
            samples = np.asarray(self.gp.sample_fields(t0, horizon, s.depths, 1, seed))
        if samples.ndim != 3 or samples.shape[0] != 1 or samples.shape[2] != s.depths.size:
            raise ValueError(f"gp.sample_fields returned shape {samples.shape}, expected (1, n_t, {s.depths.size})")
        n_t = samples.shape[1]
        times = t0 + np.linspace(0.0, horizon, n_t)
        f = SpeedField(times, s.depths, np.maximum(samples[0], 0.0), name="gp sample")
        return Episode(f, t0, self.factory(f), label="gp sample")


class DepthPlanningEnv(gym.Env):
    """Depth planning as a gymnasium environment (see the module docstring).

    Parameters
    ----------
    episodes : HistoricalEpisodes or GPSampleEpisodes or None
        Episode source; None uses the training days of the shipped default fields seen through
        the noisy-truth forecaster (cheap; :func:`mcttool.planning.dqn.train_dqn` uses the GP).
    settings : PlanningSettings
        Planning problem.
    reward_mode : str
        ``"energy"`` or ``"paper"``.
    reward_scale_kwh : float
        Divisor of the energy and regret rewards, kWh.
    random_start_depth : bool
        Start episodes at a random grid depth (training) instead of ``settings.start_depth_m``.
    observation : str
        One of :data:`OBSERVATIONS` (see the module docstring).
    """

    metadata = {"render_modes": []}

    def __init__(self, episodes=None, settings: PlanningSettings = PlanningSettings(),
                 reward_mode: str = "energy", reward_scale_kwh: float = 100.0,
                 random_start_depth: bool = True, observation: str = "local"):
        super().__init__()
        self.observation = check_observation(observation)
        if reward_mode not in REWARD_MODES:
            raise ValueError(f"reward_mode {reward_mode!r} is not one of {REWARD_MODES}")
        if not (math.isfinite(reward_scale_kwh) and reward_scale_kwh > 0):
            raise ValueError(f"reward_scale_kwh {reward_scale_kwh!r} must be finite and > 0")
        if episodes is None:
            from mcttool.planning.data import default_training_episodes
            episodes = default_training_episodes(settings)
        self.episodes = episodes
        self.settings = settings
        self.reward_mode = reward_mode
        self.reward_scale_kwh = float(reward_scale_kwh)
        self.random_start_depth = bool(random_start_depth)
        self.power = settings.power()
        n_obs = len(observation_names(settings, self.observation))
        self.observation_space = gym.spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(n_obs,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(len(ACTION_NAMES))
        self._episode: Episode | None = None
        self._tables: StepTables | None = None
        self._k = 0
        self._idx = 0

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        """Start an episode; ``options`` may fix ``field_index``, ``t0_s`` and ``depth_m``."""
        super().reset(seed=seed)
        options = options or {}
        if "t0_s" in options:
            if not hasattr(self.episodes, "episode"):
                raise ValueError("this episode source cannot replay a given start time")
            episode = self.episodes.episode(int(options.get("field_index", 0)), float(options["t0_s"]))
        else:
            episode = self.episodes.sample(self.np_random)
        s = self.settings
        self._episode = episode
        self._tables = step_tables(episode.field, episode.t0_s, s.episode_steps, s)
        if self.reward_mode == "regret":
            tab = self._tables
            hold = self.power.step_energy(tab.gen_kw, tab.v_start, tab.v_end, tab.depths, tab.depths)
            self._best_hold_kwh = np.max(np.asarray(hold.net_kwh, dtype=float), axis=1)
        if "depth_m" in options:
            self._idx = depth_index(options["depth_m"], s)
        elif self.random_start_depth:
            self._idx = int(self.np_random.integers(len(s.depths)))
        else:
            self._idx = depth_index(s.start_depth_m, s)
        self._k = 0
        return self._observe(), self._info()

    def step(self, action):
        """Move to the chosen depth and price the step."""
        if self._tables is None:
            raise RuntimeError("call reset() before step()")
        if self._k >= self._tables.n_steps:
            raise RuntimeError("episode is over; call reset()")
        if not self.action_space.contains(int(action)):
            raise ValueError(f"action {action!r} is not in {{0, 1, 2}} (rise, hold, sink)")
        k, i_from = self._k, self._idx
        i_to = int(next_index(i_from, int(action), self.settings))
        energy = self._step_energy(k, i_from, i_to)
        if self.reward_mode == "energy":
            reward = float(energy.net_kwh) / self.reward_scale_kwh
        elif self.reward_mode == "regret":
            reward = (float(energy.net_kwh) - float(self._best_hold_kwh[k])) / self.reward_scale_kwh
        else:
            hold = self._step_energy(k, i_from, int(next_index(i_from, HOLD, self.settings)))
            reward = 1.0 if float(energy.net_kwh) > float(hold.net_kwh) + 1e-12 else 0.0  # eq. (11)
        self._k, self._idx = k + 1, i_to
        terminated = self._k >= self._tables.n_steps
        info = self._info()
        info.update(net_kwh=float(energy.net_kwh), generated_kwh=float(energy.generated_kwh),
                    pump_kwh=float(energy.pump_kwh))
        obs = self._observe() if not terminated else self._terminal_observation()
        return obs, reward, terminated, False, info

    # -- helpers -------------------------------------------------------------------------------
    def _step_energy(self, k: int, i_from: int, i_to: int):
        tab = self._tables
        return self.power.step_energy(tab.gen_kw[k, i_to], tab.v_start[k, i_from], tab.v_end[k, i_to],
                                      tab.depths[i_from], tab.depths[i_to])

    @property
    def t_s(self) -> float:
        """Field time of the current planning instant, s."""
        return self._episode.t0_s + self._k * self.settings.t_p_s

    @property
    def depth_m(self) -> float:
        """Current depth, m."""
        return float(self.settings.depths[self._idx])

    @property
    def episode(self) -> Episode | None:
        """The running episode."""
        return self._episode

    def _clock_offset(self) -> float:
        return float(self._episode.field.attrs.get("clock_offset_s", 0.0))

    def _observe(self) -> np.ndarray:
        fc = request_forecast(self._episode.forecaster, self.t_s, self.settings)
        return build_observation(self.t_s, self.depth_m, fc, self.settings, self._clock_offset(),
                                 self.observation)

    def _terminal_observation(self) -> np.ndarray:
        # The forecast past the episode end may leave the field; the terminal observation is never
        # acted on, but SB3 stores it as next_obs: give the observation of the last instant's data.
        try:
            return self._observe()
        except ValueError:
            return np.zeros(self.observation_space.shape, dtype=np.float32)

    def _info(self) -> dict:
        return {"t_s": self.t_s, "depth_m": self.depth_m, "step": self._k}


def register_env() -> None:
    """Register ``mcttool/DepthPlanning-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="mcttool.planning.env:DepthPlanningEnv")


register_env()
