"""mcttool: model, trim, plan and control a buoyancy-controlled marine current turbine.

The public state order is the paper's, ``[u v w p_b p_r q r x y z phi theta psi]``
(see :mod:`mcttool.states`). The names below load their modules on first use, so
``import mcttool`` is cheap (torch, gymnasium and stable-baselines3 load only with a planner)::

    from mcttool import Params, Plant, trim_point, linearize, discretize
    from mcttool import TrackingController, run_loop, run_one, run_study
"""

from __future__ import annotations

import mcttool._checkout  # noqa: F401  (installs the checkout finder first)
from mcttool._lazy import lazy_exports
from mcttool.states import ENV_NAMES, INPUT_NAMES, STATE_NAMES

__version__ = "0.1.0"

_LAZY = {
    "Params": "mcttool.params",
    "load_params": "mcttool.params",
    "Plant": "mcttool.plant.simulator",
    "trim_point": "mcttool.plant.trim",
    "linearize": "mcttool.plant.linearize",
    "discretize": "mcttool.plant.linearize",
    "TrackingMPC": "mcttool.control.mpc",
    "MPCSettings": "mcttool.control.mpc",
    "KalmanEstimator": "mcttool.estimation.kalman",
    "CurrentField": "mcttool.ocean.field",
    "SpeedField": "mcttool.planning.problem",
    "PlanningSettings": "mcttool.planning.problem",
    "Controller": "mcttool.sim.controller",
    "TrackingController": "mcttool.sim.controller",
    "run_loop": "mcttool.sim.loop",
    "run_one": "mcttool.sim.run",
    "run_study": "mcttool.sim.study",
    "load_config": "mcttool.sim.study",
    "run_scenario": "mcttool.sim.scenarios",
}

# The lazy names are reachable as attributes but not listed in __all__: each is documented
# (and star-imported) from its own module.
__all__ = ["STATE_NAMES", "INPUT_NAMES", "ENV_NAMES", "__version__"]

__getattr__ = lazy_exports(__name__, _LAZY)[0]
