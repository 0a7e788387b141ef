"""Tracking control: the paper's condensed MPC (proxsuite), its QP back-ends, scaling and checks.

Main entry points: :class:`~mcttool.control.mpc.TrackingMPC` with
:class:`~mcttool.control.mpc.MPCSettings`. The controller that closes the loop with a Kalman
estimator is :class:`mcttool.sim.controller.TrackingController`; the loop is
:func:`mcttool.sim.loop.run_loop`.
"""

from mcttool.control.mpc import MPCSettings, TrackingMPC

__all__ = ["MPCSettings", "TrackingMPC"]
