"""Tracking control: the paper's condensed MPC (proxsuite), QP back-ends and checks, the closed
loop and its scenarios.

Main entry points: :class:`~mcttool.control.mpc.TrackingMPC` with
:class:`~mcttool.control.mpc.MPCSettings`, :func:`~mcttool.control.closed_loop.run_closed_loop`,
:func:`~mcttool.control.scenarios.run_scenario`.
"""

from mcttool.control.mpc import MPCSettings, TrackingMPC

__all__ = ["MPCSettings", "TrackingMPC"]
