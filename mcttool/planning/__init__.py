"""mcttool.planning: depth planning of the turbine over a time-depth current field.

Modules
-------
problem    settings (T_p = 1 h, dz = 10 m, 40-200 m), the depth grid, :class:`SpeedField`, step tables
forecast   the forecaster protocol, validation, persistence and noisy-truth forecasters
gp_adapter the ocean GP as a forecaster (fitted on the training days only)
env        ``DepthPlanningEnv`` (gymnasium id ``mcttool/DepthPlanning-v0``), episode sources
planners   the ``Planner`` protocol, fixed depth, greedy, receding-horizon DP, DP oracle
dqn        ``DQNPlanner`` (stable-baselines3 DQN, eq. (20) exploration), training, save/load
evaluate   running planners on episodes and the comparison table
report     the evaluation of the shipped model on the held-out days, NetCDF and figures
data       the default fields, the training / held-out split, forecaster factories
cli        ``mcttool plan train|evaluate``

Importing this package registers the gymnasium environment; stable-baselines3 and torch are
imported only by :mod:`mcttool.planning.dqn`.
"""

from mcttool.planning.env import ENV_ID, DepthPlanningEnv, HistoricalEpisodes, GPSampleEpisodes
from mcttool.planning.forecast import Forecast, NoisyTruthForecaster, PersistenceForecaster
from mcttool.planning.planners import (
    FixedDepthPlanner,
    GreedyPlanner,
    OraclePlanner,
    Planner,
    RecedingHorizonDPPlanner,
    solve_dp,
)
from mcttool.planning.problem import PlanningSettings, SpeedField, step_tables

__all__ = [
    "ENV_ID", "DepthPlanningEnv", "HistoricalEpisodes", "GPSampleEpisodes", "Forecast",
    "NoisyTruthForecaster", "PersistenceForecaster", "FixedDepthPlanner", "GreedyPlanner",
    "OraclePlanner", "Planner", "RecedingHorizonDPPlanner", "solve_dp", "PlanningSettings",
    "SpeedField", "step_tables",
]
