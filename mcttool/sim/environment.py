"""The current a field gives the plant at the turbine: speed, shear and direction.

The plant's environment input is ``[U_c, dU_dz, chi_c]`` (:mod:`mcttool.states`): the current
at the turbine's depth, its vertical shear there, and its direction measured from the mooring
axis X (NED: positive from X towards Y, i.e. clockwise seen from above, like a compass heading).
The mooring is laid along the field's mean current, so the axis is the circular mean of the
field's direction over its record in the planning depth range.
"""

from __future__ import annotations

import math

import numpy as np

from mcttool.planning.problem import bracket_scalar
from mcttool.random_streams import TURBULENCE, stream_rng

__all__ = ["FieldEnvironment", "OceanEnvironment", "SampleLog", "Turbulence", "inflow_direction",
           "mooring_axis", "turbulence_profile"]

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
        rows = f.rows_at(t) if hasattr(f, "rows_at") else None
        if rows is None:
            speeds = f.speed_at([t], [z_lo, depth_m, z_hi])[0]
            u_lo, u_c, u_hi = (float(v) for v in speeds)
        else:
            _check_depths(f, min(z_lo, depth_m), max(z_hi, depth_m))
            # once per sample: the brackets of depth_interp in scalars
            at = bracket_scalar(f.depths, depth_m)
            u_lo, u_c, u_hi = (_at_bracket(rows[0], b) for b in
                               (bracket_scalar(f.depths, z_lo), at,
                                bracket_scalar(f.depths, z_hi)))
        shear = (u_hi - u_lo) / (z_hi - z_lo)
        shear = max(shear, -0.8 * u_c / max(self.z_anchor - depth_m, 1.0))
        chi = 0.0
        if self._has_direction:
            if rows is not None:
                d = math.atan2(_at_bracket(rows[1], at), _at_bracket(rows[2], at))
            else:
                d = float(f.direction_at([t], [depth_m])[0, 0])
            a = d - self.axis
            chi = math.atan2(math.sin(a), math.cos(a))       # wrapped to (-pi, pi]
        return np.array([u_c, shear, chi])


def _at_bracket(row: np.ndarray, bracket: tuple[int, float]) -> float:
    """``row`` interpolated at a bracket of :func:`bracket_scalar` (depth_interp's arithmetic)."""
    j, w = bracket
    return float(row[j] * (1.0 - w) + row[j + 1] * w)


def _check_depths(field, z_lo: float, z_hi: float) -> None:
    tol = 1e-6
    if z_lo < field.depths[0] - tol or z_hi > field.depths[-1] + tol:
        raise ValueError(f"depth {z_lo}..{z_hi} m is outside the field "
                         f"[{field.depths[0]}, {field.depths[-1]}] m")


#: Turbulence of the reference model (fact sheet §9.2): total three-component intensity TI over
#: 1/3600-10 Hz of a one-sided f^(-5/3) spectrum, split sigma_x = sigma / sqrt(1 + a^2 + b^2),
#: sigma_y = a sigma_x, sigma_z = b sigma_x with a = b = 1.
TURBULENCE_TI = 0.37
TURBULENCE_BAND_HZ = (1.0 / 3600.0, 10.0)
TURBULENCE_RATIOS = (1.0, 1.0, 1.0)
#: Lowest frequency synthesised, Hz: the 10-minute ensembles of a field hold the slower part.
TURBULENCE_F_LOW_HZ = 1.0 / 600.0
#: Log-spaced frequencies of the synthesis (a choice: log spacing gives each decade of the
#: f^(-5/3) spectrum its share, unlike the reference's linear bins, whose lowest bin carries two
#: thirds of the realised variance, §9.2).
TURBULENCE_N_FREQ = 200
#: Half-width of the depth band about the turbine the turbulence is applied in, m (choice: the
#: hull, rotor and chamber lie within 20 m of the rotor centre; the cable below sees the mean
#: profile).
TURBULENCE_DEPTH_BAND_M = 30.0


class Turbulence:
    """Seeded turbulence at the turbine: longitudinal, lateral and vertical velocity per unit
    mean speed, the part of the §9.2 spectrum between the 10-minute ensembles and the loop's
    Nyquist frequency.

    Each component is ``sum_k sqrt(2 S(f_k) df_k) sin(2 pi f_k t + phi_k)`` on log-spaced
    ``f_k`` in ``[1/600 Hz, f_high]``, with the one-sided ``S(f) = A f^(-5/3)`` whose integral
    over 1/3600-10 Hz is ``(TI_c U)^2`` for component intensity ``TI_c`` (the reference's level;
    its 4/3 factor compensated the sinusoids' half variance, which the ``sqrt(2 S df)``
    amplitude includes). Of the 37 % total over the whole band, the synthesised band carries
    ``sqrt(0.30)``, the "20 % over 10 min" P1 quotes.

    The phases come from the seed's :data:`~mcttool.random_streams.TURBULENCE` stream: a run
    seeds its sea state and sensor noise with the same seed, and the turbulence must not repeat
    their draws.

    Parameters
    ----------
    seed : int
        >= 0.
    f_high_hz : float
        Highest frequency, Hz (the loop holds the environment for a sample: ``1 / (2 Ts)``).
    intensity : float
        Total three-component intensity over 1/3600-10 Hz (default the reference's 0.37).
    """

    def __init__(self, seed: int, f_high_hz: float, intensity: float = TURBULENCE_TI):
        if not (np.isfinite(intensity) and 0.0 <= intensity <= 1.0):
            raise ValueError(f"turbulence intensity {intensity} is outside [0, 1]")
        if not (np.isfinite(f_high_hz) and f_high_hz > TURBULENCE_F_LOW_HZ):
            raise ValueError(f"turbulence f_high = {f_high_hz} Hz must exceed "
                             f"{TURBULENCE_F_LOW_HZ:.4g} Hz")
        a, b = TURBULENCE_RATIOS[1:]
        ti_c = intensity / np.sqrt(1 + a * a + b * b) * np.array(TURBULENCE_RATIOS)
        lo, hi = TURBULENCE_BAND_HZ
        edges = np.geomspace(TURBULENCE_F_LOW_HZ, f_high_hz, TURBULENCE_N_FREQ + 1)
        f = np.sqrt(edges[:-1] * edges[1:])
        # exact band variance per bin: integral of A f^(-5/3) over the bin
        share = (edges[:-1] ** (-2 / 3) - edges[1:] ** (-2 / 3)) / (lo ** (-2 / 3) - hi ** (-2 / 3))
        rng = stream_rng(seed, TURBULENCE)
        self.f_hz = f
        self.amplitude = np.sqrt(2.0 * share)[None, :] * ti_c[:, None]      # (3, n) per unit U
        self.phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, f.size))

    def at(self, t: float) -> np.ndarray:
        """``[u_long, u_lat, w_down]`` per unit mean speed at time ``t`` (s)."""
        return np.sum(self.amplitude * np.sin(2.0 * np.pi * self.f_hz * t + self.phase), axis=1)

    @property
    def std(self) -> np.ndarray:
        """Standard deviation of each component per unit mean speed."""
        return np.sqrt(0.5 * np.sum(self.amplitude**2, axis=1))


def turbulence_profile(turbulence: Turbulence, t: float, depths, speed, direction,
                       depth_m: float) -> np.ndarray:
    """The NED turbulence velocity on a profile table at time ``t``, m/s, shape (nz, 3).

    :meth:`Turbulence.at` scaled by the current at the table depth nearest the turbine
    (``depth_m``), its longitudinal and lateral parts turned into each depth's flow
    ``direction`` (rad), tapered linearly to zero :data:`TURBULENCE_DEPTH_BAND_M` above and
    below the turbine.
    """
    depths = np.asarray(depths, dtype=float)
    i = int(np.argmin(np.abs(depths - depth_m)))
    u_l, u_t, w = turbulence.at(t) * abs(float(speed[i]))
    taper = np.clip(1.0 - np.abs(depths - depth_m) / TURBULENCE_DEPTH_BAND_M, 0, 1)
    c, s = np.cos(direction), np.sin(direction)
    return taper[:, None] * np.column_stack([u_l * c - u_t * s, u_l * s + u_t * c,
                                             np.full_like(c, w)])


def inflow_direction(depths, speed, direction, turbulence_ned, depth_m: float) -> float:
    """Direction of the flow at the table depth nearest the turbine with its turbulence, rad
    from the mooring axis: what a weathervaning turbine turns towards."""
    i = int(np.argmin(np.abs(np.asarray(depths) - depth_m)))
    north = speed[i] * np.cos(direction[i]) + turbulence_ned[i, 0]
    east = speed[i] * np.sin(direction[i]) + turbulence_ned[i, 1]
    return float(np.arctan2(east, north))


class SampleLog:
    """What an environment gave the plant per sample, for the run's dataset: ``H_s`` and, with
    turbulence, ``chi_inflow`` (:func:`inflow_direction`)."""

    def __init__(self):
        self.hs: list[float] = []
        self.inflow: list[float] = []

    def add(self, sea, inflow: float | None = None) -> None:
        self.hs.append(0.0 if sea is None else float(sea.hs))
        if inflow is not None:
            self.inflow.append(inflow)

    def record(self) -> dict:
        """``{name: (dims, values, attrs)}`` of the samples so far; the log starts afresh."""
        out = {"H_s": ("time", np.asarray(self.hs),
                       {"units": "m", "long_name": "significant wave height"})}
        if self.inflow:
            out["chi_inflow"] = ("time", np.asarray(self.inflow), {
                "units": "rad", "long_name": "flow direction at the turbine with its "
                                             "turbulence, from the mooring axis (X)"})
        self.hs, self.inflow = [], []
        return out


class OceanEnvironment:
    """The plant's ocean in the closed loop: a field's whole profile, turbulence and waves.

    :meth:`at` returns a :class:`mcttool.plant.environment.ProfileEnvironment` (what
    ``Plant.step`` accepts): the field's speed and direction relative to the mooring axis at
    every field depth down to the anchor, the :class:`Turbulence` at the turbine applied
    with a linear taper to zero :data:`TURBULENCE_DEPTH_BAND_M` above and below it (scaled by
    the current there), and the sea state of a :class:`mcttool.sim.sea_states.SeaSchedule`
    turned into the mooring frame. ``record()`` gives the loop the H_s of every sample.

    Parameters
    ----------
    field : object with ``depths``, ``speed_at``, optionally ``direction_at``
    z_anchor : float
        Anchor depth, m.
    sea : mcttool.sim.sea_states.SeaSchedule or None
        None = calm.
    turbulence : Turbulence or None
    axis : float, optional
        Compass direction of the mooring axis, rad (default :func:`mooring_axis`).
    """

    def __init__(self, field, z_anchor: float, sea=None, turbulence: Turbulence | None = None,
                 axis: float | None = None):
        self.field = field
        self.linear = FieldEnvironment(field, z_anchor, axis)
        self.axis = self.linear.axis
        z = np.asarray(field.depths, dtype=float)
        keep = z <= z_anchor
        keep[min(np.count_nonzero(keep), z.size - 1)] = True        # one depth at or below it
        self.depths = z[keep]
        from mcttool.plant.environment import ProfileEnvironment
        ProfileEnvironment(self.depths, np.zeros(self.depths.size), 0.0)   # checks the table once
        self.sea = sea
        self.turbulence = turbulence
        self._log = SampleLog()

    def at_depth(self, t: float, depth_m: float) -> np.ndarray:
        """``[U_c, dU_dz, chi_c]`` of the field (no turbulence, no waves) at ``depth_m``."""
        return self.linear.at_depth(t, depth_m)

    def mean_e(self, t: float, depth_m: float) -> np.ndarray:
        """What the loop records: the field's ``[U_c, dU_dz, chi_c]`` at the turbine."""
        return self.linear.at_depth(t, depth_m)

    def at(self, t: float, x: np.ndarray):
        from mcttool.plant.environment import ProfileEnvironment
        from mcttool.states import IDX

        f = self.field
        m = self.depths.size                # a prefix of the field's depths
        if hasattr(f, "rows_at"):
            rows = f.rows_at(t)
            speed = rows[0][:m]
            d = (np.arctan2(rows[1][:m], rows[2][:m]) - self.axis if rows[1] is not None
                 else np.zeros(m))
        else:
            speed = np.asarray(f.speed_at([t], self.depths)[0], dtype=float)
            if self.linear._has_direction:
                d = np.asarray(f.direction_at([t], self.depths)[0], dtype=float) - self.axis
            else:
                d = np.zeros_like(speed)
        turb = inflow = None
        if self.turbulence is not None:
            depth = float(x[IDX["z"]])
            turb = turbulence_profile(self.turbulence, t, self.depths, speed, d, depth)
            inflow = inflow_direction(self.depths, speed, d, turb, depth)
        sea = None if self.sea is None else self.sea.at(t, self.axis)
        self._log.add(sea, inflow)
        return ProfileEnvironment.of_checked_depths(self.depths, speed, d, turb, sea)

    def record(self) -> dict:
        """Per sample the loop asked for: H_s and, with turbulence, the inflow direction."""
        return self._log.record()
