"""The closed loop and the studies: controller protocol, the one loop, runs, study, sweeps' runs.

Main entry points: :class:`~mcttool.sim.controller.TrackingController` (a
:class:`~mcttool.sim.controller.Controller`), :func:`~mcttool.sim.loop.run_loop`,
:func:`~mcttool.sim.run.run_one`, :func:`~mcttool.sim.study.run_study`,
:func:`~mcttool.sim.scenarios.run_scenario`. Names load on first use.
"""

from __future__ import annotations

from mcttool._lazy import lazy_exports

_EXPORTS = {
    "Controller": "mcttool.sim.controller",
    "TrackingController": "mcttool.sim.controller",
    "run_loop": "mcttool.sim.loop",
    "run_one": "mcttool.sim.run",
    "RunParts": "mcttool.sim.run",
    "run_study": "mcttool.sim.study",
    "StudyConfig": "mcttool.sim.study",
    "load_config": "mcttool.sim.study",
    "run_scenario": "mcttool.sim.scenarios",
}
__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
