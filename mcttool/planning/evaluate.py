"""Run planners over held-out days and compare them with the fixed-depth baseline and the oracle.

Every planner is run on the same episodes (e.g. 24 h from 00:00 of each held-out day, start at
50 m) and priced on the *true* current with the same net-power model. Per planner the evaluation
reports (:func:`summarise`) the mean net energy of a run (kWh), the mean per-run gain over fixed
50 m (%), the fraction of the oracle's gain it captures (sum of its gains over the sum of the
oracle's gains: runs with a large possible gain weigh more, and a run the oracle cannot improve
does not divide by ~0), and the mean pumping energy per run (kWh). When a planner named
``fixed_40m`` (the top of the depth range) is among them, the same gain and fraction are also
given over it: climbing to the top is the plan that needs no forecast, so the gain over it is
what the forecast and the planning earn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcttool.planning.env import Episode, request_forecast
from mcttool.planning.problem import PlanningSettings, depth_index, next_index, step_tables
from mcttool.power import path_energy_kwh

BASELINE = "fixed_50m"
ORACLE = "oracle"
SHALLOWEST = "fixed_40m"


@dataclass(frozen=True)
class PlannerRun:
    """One planner on one episode.

    Attributes
    ----------
    times_s : ndarray, shape (n_steps + 1,)
        Planning instants, s (field time).
    depths_m : ndarray, shape (n_steps + 1,)
        Depth at every instant, m.
    net_kwh, generated_kwh, pump_kwh : ndarray, shape (n_steps,)
        Energy of every step, kWh.
    """

    times_s: np.ndarray
    depths_m: np.ndarray
    net_kwh: np.ndarray
    generated_kwh: np.ndarray
    pump_kwh: np.ndarray


def run_planner(planner, episode: Episode, settings: PlanningSettings,
                start_depth_m: float | None = None) -> PlannerRun:
    """Run ``planner`` over ``episode`` and price its path on the true current.

    Raises
    ------
    ValueError
        If the planner asks for a depth that is not reachable in one step.
    """
    if hasattr(planner, "reset"):
        planner.reset(episode)
    z0 = settings.start_depth_m if start_depth_m is None else start_depth_m
    idx = [depth_index(z0, settings)]
    n = settings.episode_steps
    times = episode.t0_s + settings.t_p_s * np.arange(n + 1)
    horizon = max(settings.horizon_steps, int(getattr(planner, "horizon_steps", 0)))
    for k in range(n):
        z = float(settings.depths[idx[-1]])
        fc = request_forecast(episode.forecaster, times[k], settings, horizon)
        target = float(planner.plan(float(times[k]), z, fc))
        reachable = {float(settings.depths[int(next_index(idx[-1], a, settings))]) for a in range(3)}
        if not any(abs(target - r) < 1e-6 for r in reachable):
            raise ValueError(
                f"planner {getattr(planner, 'name', planner)!r} asked for {target} m from {z} m; "
                f"reachable in one step: {sorted(reachable)} m"
            )
        idx.append(depth_index(target, settings))
    tab = step_tables(episode.field, episode.t0_s, n, settings)
    e = path_energy_kwh(settings.power(), tab.gen_kw, tab.v_start, tab.v_end, tab.depths, np.array(idx))
    return PlannerRun(times, settings.depths[np.array(idx)], np.asarray(e.net_kwh),
                      np.asarray(e.generated_kwh), np.asarray(e.pump_kwh))


def _gain_fraction(energy: np.ndarray, reference: np.ndarray, oracle: np.ndarray) -> float:
    """Sum of the gains over ``reference`` divided by the oracle's (NaN if the oracle gains nothing)."""
    oracle_gain = float(np.sum(oracle - reference))
    return float(np.sum(energy - reference) / oracle_gain) if oracle_gain > 0 else float("nan")


def summarise(energy: dict, pump: dict) -> dict:
    """Per-planner summary of per-run net and pump energies (kWh arrays keyed by planner name).

    Returns ``{name: {energy_kwh, gain_percent, oracle_fraction, pump_kwh}}``, plus
    ``gain_over_fixed_40m_percent`` and ``oracle_fraction_over_fixed_40m`` when ``fixed_40m`` is
    among the planners (see the module docstring).
    """
    base, oracle = energy[BASELINE], energy[ORACLE]
    top = energy.get(SHALLOWEST)
    out = {}
    for name in energy:
        e = energy[name]
        row = {
            "energy_kwh": float(e.mean()),
            "gain_percent": float(np.mean(100.0 * (e - base) / base)),
            "oracle_fraction": _gain_fraction(e, base, oracle),
            "pump_kwh": float(pump[name].mean()),
        }
        if top is not None:
            row["gain_over_fixed_40m_percent"] = float(np.mean(100.0 * (e - top) / top))
            row["oracle_fraction_over_fixed_40m"] = _gain_fraction(e, top, oracle)
        out[name] = row
    return out


def evaluate(planners: dict, episodes: list[Episode], settings: PlanningSettings,
             labels: list[dict] | None = None) -> dict:
    """Run every planner on every episode; return the summary and the runs.

    Parameters
    ----------
    planners : dict of name -> planner
        Must contain ``"fixed_50m"`` and ``"oracle"`` (the reference points of gain and fraction).
    episodes : list of Episode
        The held-out runs.
    settings : PlanningSettings
        Problem (``episode_steps`` is the length of every run).
    labels : list of dict or None
        Per-episode description copied into ``days`` (e.g. profile and date).

    Returns
    -------
    dict
        ``{"planners": {name: {...}} (see :func:`summarise`), "days": [...],
        "runs": {name: [PlannerRun, ...]}}`` (``runs`` is for plots; drop it before printing JSON).
    """
    for needed in (BASELINE, ORACLE):
        if needed not in planners:
            raise ValueError(f"evaluate() needs a planner named {needed!r}; got {sorted(planners)}")
    if not episodes:
        raise ValueError("evaluate() needs at least one episode")
    runs = {name: [run_planner(p, ep, settings) for ep in episodes] for name, p in planners.items()}
    energy = {name: np.array([r.net_kwh.sum() for r in rs]) for name, rs in runs.items()}
    pump = {name: np.array([r.pump_kwh.sum() for r in rs]) for name, rs in runs.items()}
    base = energy[BASELINE]
    days = []
    for i, ep in enumerate(episodes):
        day = dict(labels[i]) if labels else {"label": ep.label}
        day["t0_s"] = float(ep.t0_s)
        day["planners"] = {
            name: {"energy_kwh": float(energy[name][i]),
                   "gain_percent": float(100.0 * (energy[name][i] - base[i]) / base[i]),
                   "pump_kwh": float(pump[name][i])}
            for name in planners
        }
        days.append(day)
    return {"planners": summarise(energy, pump), "days": days, "runs": runs}
