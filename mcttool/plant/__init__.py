"""The plant side: generated-code backends, the nonlinear simulator, trim, linearization and
calibration.

``Plant`` (:mod:`mcttool.plant.simulator`) integrates the generated equations of motion;
:func:`~mcttool.plant.trim.trim_point` finds an equilibrium; :func:`~mcttool.plant.linearize.
linearize` and :func:`~mcttool.plant.linearize.discretize` give the paper's 13-state model.
Names are loaded on first use, so ``import mcttool.plant`` stays cheap.
"""

from __future__ import annotations

from mcttool._lazy import lazy_exports

_EXPORTS = {
    "Plant": "mcttool.plant.simulator",
    "IntegratorSettings": "mcttool.plant.simulator",
    "trim_point": "mcttool.plant.trim",
    "TrimResult": "mcttool.plant.trim",
    "linearize": "mcttool.plant.linearize",
    "discretize": "mcttool.plant.linearize",
    "get_backend": "mcttool.plant.backends",
}
__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
