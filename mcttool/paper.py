"""The published numbers of the paper and of the planning paper, written once.

Hasankhani, Ondes, Tang, Sultan, VanZwieten, *Integrated Path Planning and Tracking Control of
Marine Current Turbine in Uncertain Ocean Environments* (the paper), and the planning paper it
builds on (P2 in the fact sheet). Code compares against these values; it never computes with
them where a :class:`mcttool.params.Params` field says the same thing.
"""

from __future__ import annotations

import numpy as np

#: The 13 eigenvalues of the paper's linear model (its Section IV), 1/s.
EIGENVALUES = np.array([
    -0.2731 + 1.2585j, -0.2731 - 1.2585j, -0.2588 + 0.9618j, -0.2588 - 0.9618j,
    -0.2647 + 0.3564j, -0.2647 - 0.3564j, -0.1754 + 0.3793j, -0.1754 - 0.3793j,
    -0.1121 + 0.1549j, -0.1121 - 0.1549j, -0.0033 + 0.0021j, -0.0033 - 0.0021j, -0.0483 + 0.0j,
])
#: Largest natural frequency of the paper's linear model, rad/s.
OMEGA_N_MAX = 1.29

#: Operating point of the paper's linearisation (its eq. (10)), state order of mcttool.states.
X_EQ = np.array([0, 0, 0, 0, 1.49, 0, 0, 554.50, 0.38, 50, 0.01, 0.00, 3.14])
#: Inputs at that point: fills of the forward and aft tanks, generator torque (N m).
U_EQ = np.array([0.4677, 0.4677, -188280.0])
#: Environment at that point: 1.6 m/s uniform current along X.
E_EQ = np.array([1.6, 0.0, 0.0])

#: Coefficients of the paper's net-power model, eqs. (12)-(15) (fact sheet §11.2): water
#: density of the power model (kg/m^3), average power coefficient, hold-depth coefficient
#: (kWh per m/s of current rise) and change-depth coefficient (kWh per m of depth change).
POWER_RHO = 1030.0
POWER_CP = 0.415
ZETA1_KWH_PER_M_S = 9.113
ZETA2_KWH_PER_M = -0.0365
#: Energy to empty both tanks at 50 m behind the zeta's, kWh (fact sheet §11.1).
E2_KWH = 14.02

#: The planning problem of P2 (fact sheet §11.3): step, depth limits, depth change per action.
PLANNING_STEP_S = 3600.0
PLANNING_DEPTH_MIN_M = 40.0
PLANNING_DEPTH_MAX_M = 200.0

#: Gains over the fixed 50 m baseline: the paper's integrated study ("over 9 %" in 24 h) and
#: the planning paper's reinforcement-learning planner (+18.3 % in 200 h).
STUDY_GAIN_PERCENT_24H = 9.0
PLANNING_GAIN_PERCENT_200H = 18.3

__all__ = ["EIGENVALUES", "OMEGA_N_MAX", "X_EQ", "U_EQ", "E_EQ", "POWER_RHO", "POWER_CP",
           "ZETA1_KWH_PER_M_S", "ZETA2_KWH_PER_M", "E2_KWH", "PLANNING_STEP_S",
           "PLANNING_DEPTH_MIN_M", "PLANNING_DEPTH_MAX_M", "STUDY_GAIN_PERCENT_24H",
           "PLANNING_GAIN_PERCENT_200H"]
