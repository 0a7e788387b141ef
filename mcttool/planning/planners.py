"""Depth planners behind one protocol, and the dynamic programme that gives the optimum.

Every planner has ``plan(t_s, depth_m, forecast) -> target depth (m)`` and may have
``reset(episode)`` (called at the start of a run; the oracle uses it to read the true future).
The target is one of ``depth - dz``, ``depth``, ``depth + dz`` (clipped to the limits).

* :class:`FixedDepthPlanner` - stay at 50 m (the paper's baseline).
* :class:`GreedyPlanner` - the depth that maximises the next step's net energy on the forecast mean.
* :class:`RecedingHorizonDPPlanner` - exact DP over the forecast horizon on the forecast mean;
  apply the first move.
* :class:`SampledDPPlanner` - DP over the horizon maximising the *expected* net energy over
  draws of the forecast's distribution (mean and uncertainty); apply the first move.
* :class:`OraclePlanner` - exact DP over the whole run on the *true* current (the upper bound).

:data:`PLANNERS` maps names to constructors taking ``(settings, **options)``, so a registry can
build any of them by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mcttool.config_io import is_finite_number, is_integer_at_least, is_seed
from mcttool.planning.forecast import forecast_on, instant_seed, sample_forecast
from mcttool.planning.problem import (
    ACTION_SIGN,
    HOLD,
    RISE,
    SINK,
    PlanningSettings,
    StepTables,
    check_depth,
    depth_index,
    next_index,
    step_tables,
)
from mcttool.power import NetPowerModel, generated_power_kw

# Tie-break order of the DP and greedy: hold first (no needless moves), then rise, then sink.
ACTION_ORDER = (HOLD, RISE, SINK)


class Planner(Protocol):
    """``plan(t_s, depth_m, forecast) -> target depth, m``; optional ``reset(episode)``."""

    name: str

    def plan(self, t_s: float, depth_m: float, forecast) -> float:  # pragma: no cover
        ...


def transition_energy(tables: StepTables, power: NetPowerModel, settings: PlanningSettings,
                      floor_idx=None):
    """Net energy of every (step, from-depth, action), kWh: shape (n_steps, n_z, 3).

    ``floor_idx`` (n_steps,), optional: per step the shallowest depth index the move may end
    at (:func:`floor_indices`); a move that would end shallower ends there, as the closed loop
    lowers a target above the depth floor.
    """
    n_z = len(tables.depths)
    i_from = np.arange(n_z)
    steps = np.arange(tables.n_steps)[:, None]
    out = np.empty((tables.n_steps, n_z, len(ACTION_SIGN)))
    for a in range(len(ACTION_SIGN)):
        i_to = floored_next_index(i_from, a, settings, floor_idx, tables.n_steps)
        e = power.step_energy(tables.gen_kw[steps, i_to], tables.v_start[:, i_from],
                              tables.v_end[steps, i_to], tables.depths[i_from][None, :],
                              tables.depths[i_to])
        out[:, :, a] = e.net_kwh
    return out


def floored_next_index(idx, action, settings: PlanningSettings, floor_idx, n_steps: int):
    """:func:`next_index` of every step (n_steps, len(idx)), raised to ``floor_idx[k]`` (None:
    no floor)."""
    to = np.broadcast_to(next_index(idx, action, settings), (n_steps, np.size(idx)))
    return to if floor_idx is None else np.maximum(to, np.asarray(floor_idx)[:, None])


def floor_indices(depth_floor, t0_s: float, n_steps: int, settings: PlanningSettings):
    """Per planning step k, the first grid index at or below ``depth_floor(t0 + k T_p)`` (the
    grid's last where the floor lies below it): the closed loop's rule
    (:class:`mcttool.sim.loop.PlannerReference`), or None without a floor."""
    if depth_floor is None:
        return None
    grid = settings.depths
    floors = np.array([float(depth_floor(t0_s + k * settings.t_p_s)) for k in range(n_steps)])
    return np.minimum(np.searchsorted(grid, floors - 1e-9, side="left"), grid.size - 1)


@dataclass(frozen=True)
class DPSolution:
    """Optimal values and policy of the planning DP.

    Attributes
    ----------
    value : ndarray, shape (n_steps + 1, n_z)
        Optimal net energy-to-go from step k at depth index j, kWh.
    policy : ndarray of int, shape (n_steps, n_z)
        Optimal action at (k, j).
    """

    value: np.ndarray
    policy: np.ndarray

    def path(self, start_idx: int, settings: PlanningSettings, floor_idx=None) -> np.ndarray:
        """Depth indices of the optimal path from ``start_idx`` (length n_steps + 1), with the
        floor the DP was solved with."""
        idx = [int(start_idx)]
        for k in range(self.policy.shape[0]):
            nxt = int(next_index(idx[-1], self.policy[k, idx[-1]], settings))
            idx.append(nxt if floor_idx is None else max(nxt, int(floor_idx[k])))
        return np.array(idx)


def solve_dp(tables: StepTables, power: NetPowerModel, settings: PlanningSettings,
             floor_idx=None) -> DPSolution:
    """Backward DP over the depth grid: the exact optimum of the planning problem on ``tables``
    (with moves ending no shallower than ``floor_idx[k]``, see :func:`transition_energy`)."""
    return solve_dp_energy(transition_energy(tables, power, settings, floor_idx), settings,
                           floor_idx)


def solve_dp_energy(q_all: np.ndarray, settings: PlanningSettings, floor_idx=None) -> DPSolution:
    """Backward DP on a table of transition energies (n_steps, n_z, 3), kWh.

    The value of a path is the sum of its transitions' entries, so a table of *expected*
    transition energies gives the path of the largest expected net energy. ``floor_idx`` is
    the floor the table was priced with (:func:`transition_energy`).
    """
    q_all = np.asarray(q_all, dtype=float)
    n_steps, n_z, _ = q_all.shape
    value = np.zeros((n_steps + 1, n_z))
    policy = np.zeros((n_steps, n_z), dtype=int)
    i_from = np.arange(n_z)
    targets = [floored_next_index(i_from, a, settings, floor_idx, n_steps)
               for a in range(len(ACTION_SIGN))]
    for k in range(n_steps - 1, -1, -1):
        q = np.stack([q_all[k, :, a] + value[k + 1, targets[a][k]] for a in ACTION_ORDER], axis=1)
        best = np.argmax(q, axis=1)  # first maximum: the tie-break order
        policy[k] = np.asarray(ACTION_ORDER)[best]
        value[k] = q[i_from, best]
    return DPSolution(value, policy)


def forecast_tables(t_s: float, forecast, settings: PlanningSettings, n_steps: int) -> StepTables:
    """Step tables built from a forecast mean at the planning instants t, t + T_p, ...

    The generation of a step is the trapezoid of P_G at its two ends (a forecast at T_p spacing
    carries no finer information). The mean is a speed: a forecast mean below 0 (a GP's where
    the flow nearly stops) is priced as still water, as the sampled DP clips its draws, not as
    a negative P_G ~ v^3.
    """
    leads = t_s + settings.t_p_s * np.arange(n_steps + 1)
    mean, _ = forecast_on(forecast, leads, settings.depths)
    mean = np.maximum(mean, 0.0)
    p = generated_power_kw(mean, settings.generation)
    return StepTables(float(t_s), 0.5 * (p[:-1] + p[1:]), mean[:-1], mean[1:], settings.depths)


def expected_transition_energy(samples: np.ndarray, power: NetPowerModel, settings: PlanningSettings,
                               t_s: float = 0.0) -> np.ndarray:
    """Mean over draws of the net energy of every (step, from-depth, action), kWh.

    Parameters
    ----------
    samples : ndarray, shape (n, n_steps + 1, n_z)
        Draws of the speed at the planning instants t, t + T_p, ... on the depth grid, m/s.
    power : NetPowerModel
        Step pricing.
    settings : PlanningSettings
        Grid.
    t_s : float
        First instant, s.

    Returns
    -------
    ndarray, shape (n_steps, n_z, 3)
    """
    v = np.asarray(samples, dtype=float)
    n, n_edges, n_z = v.shape
    p = generated_power_kw(v, settings.generation)
    # All draws stacked along the step axis: one vectorised pricing, then the mean over draws.
    tab = StepTables(float(t_s), (0.5 * (p[:, :-1] + p[:, 1:])).reshape(-1, n_z),
                     v[:, :-1].reshape(-1, n_z), v[:, 1:].reshape(-1, n_z), settings.depths)
    q = transition_energy(tab, power, settings)
    return q.reshape(n, n_edges - 1, n_z, -1).mean(axis=0)


def _check_horizon(horizon_steps) -> None:
    """A receding horizon given as an option: None (the settings') or an integer >= 1."""
    if horizon_steps is not None and not is_integer_at_least(horizon_steps, 1):
        raise ValueError(f"horizon_steps = {horizon_steps!r} must be an integer >= 1 (or absent: "
                         "the planning settings' horizon)")


def _target(depth_m: float, action: int, settings: PlanningSettings) -> float:
    return float(settings.depths[int(next_index(depth_index(depth_m, settings), action, settings))])


class FixedDepthPlanner:
    """Stay at one depth (default 50 m, the paper's baseline).

    Parameters
    ----------
    depth_m : float
        The depth, m, on the grid.
    settings : PlanningSettings
        Grid and limits.
    """

    def __init__(self, depth_m: float = 50.0, settings: PlanningSettings = PlanningSettings()):
        self.settings = settings
        self.depth_m = float(settings.depths[depth_index(depth_m, settings)])
        self.name = f"fixed_{self.depth_m:g}m"

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """Move one step toward the fixed depth (hold once there)."""
        z = check_depth(depth_m, self.settings)
        if abs(z - self.depth_m) < 1e-9:
            return z
        return _target(z, RISE if z > self.depth_m else SINK, self.settings)


class GreedyPlanner:
    """The move that maximises the next step's net energy on the forecast mean.

    Parameters
    ----------
    settings : PlanningSettings
        Problem.
    """

    name = "greedy"

    def __init__(self, settings: PlanningSettings = PlanningSettings()):
        self.settings = settings
        self.power = settings.power()

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """Best next depth on the forecast mean."""
        i = depth_index(depth_m, self.settings)
        q = transition_energy(forecast_tables(t_s, forecast, self.settings, 1), self.power, self.settings)
        best = max(ACTION_ORDER, key=lambda a: (q[0, i, a], -ACTION_ORDER.index(a)))
        return _target(depth_m, best, self.settings)


class RecedingHorizonDPPlanner:
    """Exact DP over the horizon on the forecast mean; the first move is applied.

    Parameters
    ----------
    settings : PlanningSettings
        Problem; ``horizon_steps`` sets the horizon unless ``horizon_steps`` is given.
    horizon_steps : int or None
        Steps of the receding horizon.
    """

    def __init__(self, settings: PlanningSettings = PlanningSettings(), horizon_steps: int | None = None,
                 name: str = "rh_dp"):
        self.check_values(horizon_steps=horizon_steps)
        self.settings = settings
        self.horizon_steps = int(settings.horizon_steps if horizon_steps is None else horizon_steps)
        self.power = settings.power()
        self.name = name

    @staticmethod
    def check_values(horizon_steps: int | None = None, name: str = "rh_dp") -> None:
        """Raise ValueError for an option the constructor refuses (before any run)."""
        _check_horizon(horizon_steps)

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """First move of the DP-optimal path over the forecast horizon."""
        i = depth_index(depth_m, self.settings)
        tab = forecast_tables(t_s, forecast, self.settings, self.horizon_steps)
        sol = solve_dp(tab, self.power, self.settings)
        return _target(depth_m, int(sol.policy[0, i]), self.settings)


class OraclePlanner:
    """Exact DP on the true current of the run: the upper bound of every planner.

    ``reset(episode)`` solves the DP on the episode's true field over ``settings.episode_steps``;
    ``plan`` then returns the optimal move from any (time, depth) of the run. An episode with a
    ``depth_floor`` (the closed loop's, from the sea state) is solved with it: the DP knows
    that a move ending above the floor ends at it, so the oracle stays the upper bound of the
    planners whose targets the loop lowers.
    """

    name = "oracle"

    def __init__(self, settings: PlanningSettings = PlanningSettings()):
        self.settings = settings
        self.power = settings.power()
        self._sol: DPSolution | None = None
        self._t0 = 0.0

    def reset(self, episode) -> None:
        """Solve the DP on the true field of ``episode`` (has ``field`` and ``t0_s``).

        Raises
        ------
        ValueError
            The field does not cover the episode, ``episode_steps`` x ``t_p_s`` from ``t0_s``
            (named with the hours the field has and the hours the episode needs).
        """
        self._check_covers(episode.field, float(episode.t0_s))
        n = self.settings.episode_steps
        tab = step_tables(episode.field, episode.t0_s, n, self.settings)
        floor_idx = floor_indices(getattr(episode, "depth_floor", None), float(episode.t0_s), n,
                                  self.settings)
        self._sol = solve_dp(tab, self.power, self.settings, floor_idx)
        self._t0 = float(episode.t0_s)

    def _check_covers(self, field, t0_s: float) -> None:
        """Refuse a field shorter than the episode before the DP reads beyond its end."""
        s = self.settings
        end_s = t0_s + s.episode_steps * s.t_p_s
        first, last = float(field.times_s[0]), float(field.times_s[-1])
        if t0_s < first - 1e-6 or end_s > last + 1e-6:
            name = getattr(field, "name", "field")
            raise ValueError(f"field {name!r} covers {first / 3600:.4g}..{last / 3600:.4g} h; "
                             f"the oracle's episode of {s.episode_steps} steps of {s.t_p_h:g} h "
                             f"from {t0_s / 3600:.4g} h needs {t0_s / 3600:.4g}.."
                             f"{end_s / 3600:.4g} h")

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """Optimal move at (t, depth); ignores the forecast (it knows the truth)."""
        if self._sol is None:
            raise RuntimeError("OraclePlanner.plan called before reset(episode)")
        k = int(round((t_s - self._t0) / self.settings.t_p_s))
        if not 0 <= k < self._sol.policy.shape[0]:
            raise ValueError(f"time {t_s} s is outside the oracle's run (step {k})")
        i = depth_index(depth_m, self.settings)
        return _target(depth_m, int(self._sol.policy[k, i]), self.settings)


class SampledDPPlanner:
    """DP over the horizon maximising the expected net energy over draws of the forecast.

    At each planning instant the planner draws ``n_samples`` futures of the current on the depth
    grid, prices every transition on every draw, averages, and solves the DP on the expected
    transition energies (:func:`solve_dp_energy`); the first move is applied and the plan is
    redone at the next instant. Where the forecast is certain this is the mean-only RH-DP;
    where it is not, the convexity of P_G ~ v^3 (E[v^3] = m^3 + 3 m s^2 for a Gaussian) and of
    the hold-depth cost max(dv, 0) of eq. (14) make the expected energy differ from the energy
    of the mean, and the planner weighs both.

    The draws come from the episode's forecaster when it has its own joint sampler
    (``sample(t0_s, horizon_s, depths, n, seed, dt_s)``, e.g. the GP's posterior through
    :class:`mcttool.planning.gp_adapter.GPForecaster`) and ``sampler`` allows it; otherwise
    from the forecast's mean and std with the correlation model of
    :func:`mcttool.planning.forecast.sample_forecast`.

    Parameters
    ----------
    settings : PlanningSettings
        Problem; ``horizon_steps`` sets the horizon unless ``horizon_steps`` is given.
    horizon_steps : int or None
        Steps of the receding horizon.
    n_samples : int
        Draws per planning instant (64: the Monte-Carlo error of a 1 h expected energy is then
        ~1/8 of the forecast spread of that energy).
    seed : int
        Seed of the draws (with the planning instant: the same question, the same draws), >= 0.
    sampler : {"forecast", "forecaster"}
        ``"forecast"``: draws from the forecast's mean and std (fast); ``"forecaster"``: the
        forecaster's own joint sampler when it has one (the GP's posterior; one conditioning
        solve per draw), else the forecast's.
    depth_corr_m : float
        Depth correlation length of the ``"forecast"`` draws, m (50).
    name : str
        Label.
    """

    def __init__(self, settings: PlanningSettings = PlanningSettings(), horizon_steps: int | None = None,
                 n_samples: int = 64, seed: int = 0, sampler: str = "forecast",
                 depth_corr_m: float = 50.0, name: str = "sample_dp"):
        self.check_values(horizon_steps=horizon_steps, n_samples=n_samples, seed=seed,
                          sampler=sampler, depth_corr_m=depth_corr_m)
        self.settings = settings
        self.horizon_steps = int(settings.horizon_steps if horizon_steps is None else horizon_steps)
        self.n_samples = int(n_samples)
        self.seed = int(seed)
        self.sampler = sampler
        self.depth_corr_m = float(depth_corr_m)
        self.power = settings.power()
        self.name = name
        self._joint = None

    @staticmethod
    def check_values(horizon_steps: int | None = None, n_samples: int = 64, seed: int = 0,
                     sampler: str = "forecast", depth_corr_m: float = 50.0,
                     name: str = "sample_dp") -> None:
        """Raise ValueError for an option the constructor refuses (before any run)."""
        _check_horizon(horizon_steps)
        if not is_integer_at_least(n_samples, 1):
            raise ValueError(f"n_samples = {n_samples!r} must be an integer >= 1")
        # numpy's SeedSequence, which the draws are seeded from, refuses a negative entropy; say
        # so before a run rather than at its first planning instant
        if not is_seed(seed):
            raise ValueError(f"seed = {seed!r} must be an integer >= 0")
        if sampler not in SAMPLERS:
            raise ValueError(f"sampler = {sampler!r} is not one of {SAMPLERS}")
        if not (is_finite_number(depth_corr_m) and depth_corr_m > 0):
            raise ValueError(f"depth_corr_m = {depth_corr_m!r} m must be finite and > 0")

    def reset(self, episode) -> None:
        """Take the episode forecaster's joint sampler, if it has one and ``sampler`` allows it."""
        fc = getattr(episode, "forecaster", None)
        inner = getattr(fc, "inner", fc)
        self._joint = getattr(inner, "sample", None) if self.sampler == "forecaster" else None

    def draws(self, t_s: float, forecast) -> np.ndarray:
        """Draws of the speed at t, t + T_p, ..., t + H T_p on the grid, (n, H + 1, n_z), m/s."""
        s = self.settings
        leads = t_s + s.t_p_s * np.arange(self.horizon_steps + 1)
        if self._joint is not None:
            v = np.asarray(self._joint(t_s, self.horizon_steps * s.t_p_s, s.depths, self.n_samples,
                                       instant_seed(self.seed, t_s), dt_s=s.t_p_s), dtype=float)
            if v.shape != (self.n_samples, leads.size, s.depths.size):
                raise ValueError(f"forecaster sampler returned shape {v.shape}, expected "
                                 f"{(self.n_samples, leads.size, s.depths.size)}")
            return np.maximum(v, 0.0)
        return sample_forecast(forecast, leads, s.depths, self.n_samples, self.seed, self.depth_corr_m)

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        """First move of the path of the largest expected net energy over the horizon."""
        i = depth_index(depth_m, self.settings)
        q = expected_transition_energy(self.draws(t_s, forecast), self.power, self.settings, t_s)
        sol = solve_dp_energy(q, self.settings)
        return _target(depth_m, int(sol.policy[0, i]), self.settings)


SAMPLERS = ("forecast", "forecaster")


def fixed_depth_planner(settings: PlanningSettings = PlanningSettings(), depth_m: float = 50.0,
                        **options) -> FixedDepthPlanner:
    """:class:`FixedDepthPlanner` in the registry's ``(settings, **options)`` form."""
    return FixedDepthPlanner(depth_m, settings, **options)

# Names a registry can build with ``PLANNERS[name](settings, **options)`` (the DQN is loaded from a
# file instead: :meth:`mcttool.planning.dqn.DQNPlanner.load`).
PLANNERS = {
    "fixed": fixed_depth_planner,
    "greedy": GreedyPlanner,
    "rh_dp": RecedingHorizonDPPlanner,
    "sample_dp": SampledDPPlanner,
    "oracle": OraclePlanner,
}
