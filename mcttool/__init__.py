"""mcttool: model, trim, plan and control a buoyancy-controlled marine current turbine.

The public state order is the paper's, ``[u v w p_b p_r q r x y z phi theta psi]``
(see :mod:`mcttool.states`).
"""

from mcttool.states import ENV_NAMES, INPUT_NAMES, STATE_NAMES

__version__ = "0.1.0"
__all__ = ["STATE_NAMES", "INPUT_NAMES", "ENV_NAMES", "__version__"]
