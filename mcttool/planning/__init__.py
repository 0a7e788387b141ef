"""mcttool.planning: depth planning of the turbine over a time-depth current field.

Modules
-------
problem    settings (T_p = 1 h, dz = 10 m, 40-200 m), the depth grid, :class:`SpeedField`, step tables
forecast   the forecaster protocol, validation, persistence and noisy-truth forecasters
gp_adapter the ocean GP as a forecaster (fitted on the training days only)
env        ``DepthPlanningEnv`` (gymnasium id ``mcttool/DepthPlanning-v0``), episode sources
planners   the ``Planner`` protocol, fixed depth, greedy, receding-horizon DP, sampled DP, DP oracle
dqn        ``DQNPlanner`` (stable-baselines3 DQN, eq. (20) exploration), training, save/load
callbacks  the eq. (20) exploration callback and the progress bar
evaluate   running planners on episodes and the comparison table
report     the evaluation of the shipped model on the held-out days, NetCDF and figures
data       the default fields, the training / held-out split, forecaster factories
cli        ``mcttool plan train|evaluate``

The names below are imported on first use, so ``import mcttool.planning`` (and the ``mcttool``
command) stays fast. Importing :mod:`mcttool.planning.env` registers the gymnasium environment;
``gymnasium.make("mcttool.planning.env:mcttool/DepthPlanning-v0")`` imports and makes it in one go.
"""

import importlib

_EXPORTS = {
    "ENV_ID": "env", "DepthPlanningEnv": "env", "HistoricalEpisodes": "env", "GPSampleEpisodes": "env",
    "Forecast": "forecast", "NoisyTruthForecaster": "forecast", "PersistenceForecaster": "forecast",
    "FixedDepthPlanner": "planners", "GreedyPlanner": "planners", "OraclePlanner": "planners",
    "Planner": "planners", "RecedingHorizonDPPlanner": "planners", "solve_dp": "planners",
    "SampledDPPlanner": "planners", "PLANNERS": "planners",
    "PlanningSettings": "problem", "SpeedField": "problem", "step_tables": "problem",
    "DQNPlanner": "dqn", "DQNSettings": "dqn", "train_dqn": "dqn",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"mcttool.planning.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'mcttool.planning' has no attribute {name!r}")
