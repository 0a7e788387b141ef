"""The current a field gives the plant at the turbine: speed, shear and direction.

The plant's environment input is ``[U_c, dU_dz, chi_c]`` (:mod:`mcttool.states`): the current
at the turbine's depth, its vertical shear there, and its direction measured from the mooring
axis X (NED: positive from X towards Y, i.e. clockwise seen from above, like a compass heading).
The mooring is laid along the field's mean current, so the axis is the circular mean of the
field's direction over its record in the planning depth range.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FieldEnvironment", "mooring_axis"]

SHEAR_STEP_M = 2.5          # half-width of the central difference for dU/dz, m


def mooring_axis(field, depth_range=(40.0, 200.0)) -> float:
    """Compass direction of the mooring axis: the field's mean current direction, rad.

    The circular mean of the direction over every time and the depths of ``depth_range``
    (clipped to the field's depths), weighted by speed; 0 for a field without direction.
    """
    direction = getattr(field, "direction", None)
    if direction is None:
        return 0.0
    z = np.asarray(field.depths)
    sel = (z >= depth_range[0]) & (z <= depth_range[1])
    if not sel.any():
        sel = np.ones_like(z, dtype=bool)
    s = np.asarray(field.speed)[:, sel]
    d = np.asarray(direction)[:, sel]
    return float(np.arctan2(np.sum(s * np.sin(d)), np.sum(s * np.cos(d))))


class FieldEnvironment:
    """``[U_c, dU_dz, chi_c]`` of a field at the turbine's depth and time.

    The shear is a central difference over +-2.5 m, limited so that the plant's linear profile
    about the turbine (:mod:`mcttool.derivation.current`) keeps at least 20 % of the turbine's
    current down at the anchor (the lower cable sits in the slow deep flow, not in still or
    reversed water, which the linear extrapolation of a strong near-surface shear would give).
    The direction is the field's at the turbine relative to the mooring axis.

    Parameters
    ----------
    field : object with ``depths``, ``speed_at(t, z)`` and optionally ``direction_at(t, z)``
    z_anchor : float
        Anchor depth, m.
    axis : float, optional
        Compass direction of the mooring axis, rad (default :func:`mooring_axis`).
    """

    def __init__(self, field, z_anchor: float, axis: float | None = None):
        self.field = field
        self.z_anchor = float(z_anchor)
        self.axis = mooring_axis(field) if axis is None else float(axis)
        self._has_direction = getattr(field, "direction", None) is not None

    def at(self, t: float, x: np.ndarray) -> np.ndarray:
        """The environment at time ``t`` (s) for the plant state ``x`` (its depth)."""
        from mcttool.states import IDX

        return self.at_depth(t, float(x[IDX["z"]]))

    def at_depth(self, t: float, depth_m: float) -> np.ndarray:
        """The environment at time ``t`` (s) at ``depth_m`` (m)."""
        f = self.field
        z_lo = max(depth_m - SHEAR_STEP_M, float(f.depths[0]))
        z_hi = min(depth_m + SHEAR_STEP_M, float(f.depths[-1]))
        speeds = f.speed_at([t], [z_lo, depth_m, z_hi])[0]
        u_c = float(speeds[1])
        shear = float((speeds[2] - speeds[0]) / (z_hi - z_lo))
        shear = max(shear, -0.8 * u_c / max(self.z_anchor - depth_m, 1.0))
        chi = 0.0
        if self._has_direction:
            d = float(f.direction_at([t], [depth_m])[0, 0])
            chi = float(np.angle(np.exp(1j * (d - self.axis))))     # wrapped to (-pi, pi]
        return np.array([u_c, shear, chi])
