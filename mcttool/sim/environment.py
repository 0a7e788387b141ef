"""The current a field gives the plant at the turbine: speed, shear and direction.

The plant's environment input is ``[U_c, dU_dz, chi_c]`` (:mod:`mcttool.states`): the current
at the turbine's depth, its vertical shear there, and its direction measured from the mooring
axis X (NED: positive from X towards Y, i.e. clockwise seen from above, like a compass heading).
The mooring is laid along the field's mean current, so the axis is the circular mean of the
field's direction over its record in the planning depth range.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from mcttool.config_io import check_real
from mcttool.planning.problem import bracket_scalar
from mcttool.random_streams import TURBULENCE, stream_rng

__all__ = ["FieldEnvironment", "OceanEnvironment", "SampleLog", "Turbulence",
           "ensemble_turbulence", "inflow_direction", "mooring_axis", "point_coherence",
           "turbulence_points"]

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
#: Length of a field's ensembles, s (the 10-minute averages of a record, fact sheet §9.4): the
#: plant's turbulence is what their boxcar average leaves of the spectrum.
TURBULENCE_ENSEMBLE_S = 600.0
#: Log-spaced frequencies of the synthesis (a choice: log spacing gives each decade of the
#: f^(-5/3) spectrum its share, unlike the reference's linear bins, whose lowest bin carries two
#: thirds of the realised variance, §9.2).
TURBULENCE_N_FREQ = 200
#: Spatial coherence of the reference model (fact sheet §9.2): ``exp(-C r f / U)`` between two
#: points a distance ``r`` apart in the plane across the flow, with C = 27.
TURBULENCE_COHERENCE_C = 27.0
#: Mean speed in the coherence, m/s (a choice: the site's design speed, fact sheet §9.5; the
#: coherence is fixed per run while the amplitudes follow the current at the turbine).
TURBULENCE_COHERENCE_SPEED = 1.6
#: The points the turbulence is synthesised at (fact sheet §9.2): the rotor centre, whose
#: series the main body takes; the mean over the rotor disc, which the rotor's single inflow
#: point takes (its blades integrate the disc); and the chamber's centre.
TURBULENCE_POINTS = ("hull", "rotor", "chamber")
#: Rings and azimuths of the equal-area mesh on which the disc mean is taken (a choice; the
#: reference's own mesh is 25 radii by N_m azimuths).
DISC_MESH = (16, 32)


def _disc_mesh(radius: float) -> np.ndarray:
    """Points (y, z) of an equal-area mesh on the disc of ``radius`` (m): ring centres at
    ``R sqrt((i + 1/2) / n_r)``, ``n_theta`` azimuths each, shape (n_r n_theta, 2)."""
    n_r, n_t = DISC_MESH
    r = radius * np.sqrt((np.arange(n_r) + 0.5) / n_r)
    a = 2.0 * np.pi * (np.arange(n_t) + 0.5) / n_t
    return np.column_stack([np.outer(r, np.cos(a)).ravel(), np.outer(r, np.sin(a)).ravel()])


def point_coherence(f_hz, rotor_radius_m: float, chamber_offset_m: float,
                    speed: float = TURBULENCE_COHERENCE_SPEED,
                    c: float = TURBULENCE_COHERENCE_C) -> np.ndarray:
    """Coherence matrices of :data:`TURBULENCE_POINTS` at each frequency, shape (n, 3, 3).

    Entries are means of ``exp(-c r f / speed)`` over the point pairs: 1 between a point and
    itself; for the disc mean the mean over the disc (with itself, with the centre and with the
    chamber's centre ``chamber_offset_m`` above the rotor's). The matrices are covariances of
    averages of one field with that coherence, so they are positive semi-definite.
    """
    f = np.asarray(f_hz, dtype=float)
    mesh = _disc_mesh(rotor_radius_m)
    pair = np.linalg.norm(mesh[:, None, :] - mesh[None, :, :], axis=-1).ravel()
    # the disc's pair distances, binned (1 cm) so that each frequency sums over the bins only
    counts, edges = np.histogram(pair, bins=int(np.ceil(pair.max() / 0.01)) + 1)
    mid = 0.5 * (edges[:-1] + edges[1:])
    w = counts / counts.sum()
    to_centre = np.hypot(mesh[:, 0], mesh[:, 1])
    to_chamber = np.hypot(mesh[:, 0], mesh[:, 1] + chamber_offset_m)
    a = c * f / speed
    out = np.empty((f.size, 3, 3))
    out[:, 0, 0] = out[:, 2, 2] = 1.0
    out[:, 1, 1] = np.exp(-np.outer(a, mid)) @ w
    out[:, 0, 1] = out[:, 1, 0] = np.exp(-np.outer(a, to_centre)).mean(axis=1)
    out[:, 0, 2] = out[:, 2, 0] = np.exp(-a * chamber_offset_m)
    out[:, 1, 2] = out[:, 2, 1] = np.exp(-np.outer(a, to_chamber)).mean(axis=1)
    return out


def _cholesky_psd(m: np.ndarray) -> np.ndarray:
    """Lower factors ``L L^T = m`` of a stack of semi-definite matrices (n, k, k); a pivot that
    round-off takes below zero is set to zero (the coherence of near points is ~1 at low f)."""
    n, k, _ = m.shape
    L = np.zeros_like(m)
    for j in range(k):
        d = m[:, j, j] - np.sum(L[:, j, :j] ** 2, axis=1)
        L[:, j, j] = np.sqrt(np.maximum(d, 0.0))
        for i in range(j + 1, k):
            num = m[:, i, j] - np.sum(L[:, i, :j] * L[:, j, :j], axis=1)
            ok = L[:, j, j] > 1e-12
            L[:, i, j] = np.where(ok, num / np.where(ok, L[:, j, j], 1.0), 0.0)
    return L


@lru_cache(maxsize=16)
def _coherence_factor(f_low_hz: float, f_high_hz: float, radius: float, offset: float):
    """``(coherence, lower factor)`` of :class:`Turbulence`'s frequencies (read-only arrays):
    the same for every seed, so a sweep of runs computes them once."""
    edges = np.geomspace(f_low_hz, f_high_hz, TURBULENCE_N_FREQ + 1)
    coh = point_coherence(np.sqrt(edges[:-1] * edges[1:]), radius, offset)
    factor = _cholesky_psd(coh)
    coh.setflags(write=False)
    factor.setflags(write=False)
    return coh, factor


class Turbulence:
    """Seeded turbulence at the turbine: longitudinal, lateral and vertical velocity per unit
    mean speed at the rotor centre, over the rotor disc and at the chamber, the part of the
    §9.2 spectrum that a field's ensembles do not hold, up to the loop's Nyquist frequency.

    Each component at the rotor centre is ``sum_k sqrt(2 S(f_k) W(f_k) df_k) sin(2 pi f_k t +
    phi_k)`` on log-spaced ``f_k`` in ``[f_low, f_high]``, with the one-sided ``S(f) = A
    f^(-5/3)`` whose integral over 1/3600-10 Hz is ``(TI_c U)^2`` for component intensity
    ``TI_c`` (the reference's level; its 4/3 factor compensated the sinusoids' half variance,
    which the ``sqrt(2 S df)`` amplitude includes). ``W(f) = 1 - sinc^2(f T)`` below the
    ensembles' Nyquist frequency ``1 / (2 T)`` and 1 above it is what the boxcar average of a
    field's ``T``-second ensembles (``ensemble_s``) leaves of each frequency's variance: the
    ensembles carry ``S sinc^2`` up to that frequency (as a section's record does, and
    :func:`ensemble_turbulence`), so the flow the plant meets, ensembles plus this, carries the
    whole spectrum. With ``ensemble_s=None``, ``W = 1``: the sharp band from ``f_low``; from
    1/600 Hz that band holds ``sqrt(0.30)`` of the 37 % total, the "20 % over 10 min" P1
    quotes.

    A study's plant meets the record itself, its samples ``dt`` apart (``interval_s``)
    interpolated linearly in time (:meth:`mcttool.planning.problem.SpeedField.rows_at`). The
    interpolation is a triangle of half-width ``dt``, whose power transfer is
    ``sinc^4(f dt)``, and a section's record holds its ensembles' band only up to its Nyquist
    frequency (:func:`mcttool.ocean.florida_current.turbulence`); so with ``interval_s``,
    ``W(f) = 1 - sinc^2(f T) sinc^4(f dt)`` below ``1 / (2 dt)`` and 1 above it (the
    interpolated record gives the plant about two thirds of its samples' turbulence variance).

    The three points of :data:`TURBULENCE_POINTS` are correlated as in the reference's
    Veers-type synthesis (§9.2): per frequency the lower Cholesky factor ``L`` of their
    coherence matrix (:func:`point_coherence`) weighs one independent phase per point,
    ``u_j = sum_k sum_m L_jm(f_k) sqrt(2 S df_k) sin(2 pi f_k t + phi_mk)``. ``L_00 = 1``, so
    the rotor centre's series is the single-point series of the same seed. The disc mean is the
    average of the disc's turbulence: its variance at ``f`` is the disc's mean coherence, which
    falls below 1/2 above about 0.005 Hz (periods under 200 s) on a 10 m rotor.

    The phases come from the seed's :data:`~mcttool.random_streams.TURBULENCE` stream: a run
    seeds its sea state and sensor noise with the same seed, and the turbulence must not repeat
    their draws.

    Parameters
    ----------
    seed : int
        >= 0.
    f_high_hz : float
        Highest frequency, Hz, in (f_low, 10] (the loop holds the environment for a sample:
        ``1 / (2 Ts)``, at most the spectrum's 10 Hz).
    intensity : float
        Total three-component intensity over 1/3600-10 Hz (default the reference's 0.37).
    rotor_radius_m, chamber_offset_m : float, optional
        Rotor tip radius and the chamber centre's height above the shaft axis, m (default the
        shipped turbine's ``R_rotor`` and ``-zc_vbc``, :class:`mcttool.params.Params`).
    f_low_hz : float, optional
        Lowest frequency, Hz, in [1/3600, f_high) (default the spectrum's 1/3600 Hz).
    stream : int, optional
        The seed's stream of the phases (default :data:`~mcttool.random_streams.TURBULENCE`).
    ensemble_s : float or None, optional
        Length of the ensembles whose averages the flow's record already holds, s, in
        [2, 3600] (default :data:`TURBULENCE_ENSEMBLE_S`); None: the whole spectrum from
        ``f_low`` (a steady current without :func:`ensemble_turbulence`, or the sharp band).
    interval_s : float or None, optional
        Interval of the record's samples, s, in [2, 3600], when the plant meets them
        interpolated linearly in time (a study's truth); None (default): the ensembles' band
        as a continuous flow (:func:`ensemble_turbulence`). Needs ``ensemble_s``.
    """

    def __init__(self, seed: int, f_high_hz: float, intensity: float = TURBULENCE_TI,
                 rotor_radius_m: float | None = None, chamber_offset_m: float | None = None,
                 f_low_hz: float = TURBULENCE_BAND_HZ[0], stream: int = TURBULENCE,
                 ensemble_s: float | None = TURBULENCE_ENSEMBLE_S,
                 interval_s: float | None = None):
        from mcttool.params import Params

        # a number first: numpy's isfinite of a string or None names neither the value nor it
        for name, val in (("intensity", intensity), ("f_low_hz", f_low_hz),
                          ("f_high_hz", f_high_hz)):
            check_real(val, f"turbulence {name}")
        for name, val in (("ensemble_s", ensemble_s), ("interval_s", interval_s)):
            if val is not None:
                check_real(val, f"turbulence {name}")
        if not (np.isfinite(intensity) and 0.0 <= intensity <= 1.0):
            raise ValueError(f"turbulence intensity {intensity} is outside [0, 1]")
        lowest = TURBULENCE_BAND_HZ[0]
        if not (np.isfinite(f_low_hz) and lowest - 1e-15 <= f_low_hz):
            raise ValueError(f"turbulence f_low = {f_low_hz} Hz is below the spectrum's "
                             f"{lowest:.4g} Hz")
        highest = TURBULENCE_BAND_HZ[1]
        if not (np.isfinite(f_high_hz) and f_low_hz < f_high_hz <= highest + 1e-12):
            # above the spectrum's top it would be extrapolated (more than (TI U)^2 in all),
            # and 2 pi f t overflows for a huge f (sin(inf): NaN turbulence)
            raise ValueError(f"turbulence f_high = {f_high_hz} Hz is outside "
                             f"({f_low_hz:.4g}, {highest:g}] Hz (above f_low, up to the "
                             "spectrum's top)")
        if ensemble_s is not None and not (np.isfinite(ensemble_s) and
                                           2.0 <= ensemble_s <= 3600.0):
            raise ValueError(f"turbulence ensemble length {ensemble_s} s is outside [2, 3600] s")
        if interval_s is not None and not (ensemble_s is not None and np.isfinite(interval_s)
                                           and 2.0 <= interval_s <= 3600.0):
            raise ValueError(f"turbulence sample interval {interval_s} s is outside [2, 3600] s"
                             if ensemble_s is not None else
                             f"turbulence sample interval {interval_s} s needs an ensemble_s")
        P = Params()
        radius = P.R_rotor if rotor_radius_m is None else float(rotor_radius_m)
        offset = -P.zc_vbc if chamber_offset_m is None else float(chamber_offset_m)
        for name, val in (("rotor radius", radius), ("chamber offset", offset)):
            if not (np.isfinite(val) and 0.0 < val <= 100.0):
                raise ValueError(f"turbulence {name} {val} m is outside (0, 100] m")
        a, b = TURBULENCE_RATIOS[1:]
        ti_c = intensity / np.sqrt(1 + a * a + b * b) * np.array(TURBULENCE_RATIOS)
        lo, hi = TURBULENCE_BAND_HZ
        edges = np.geomspace(f_low_hz, f_high_hz, TURBULENCE_N_FREQ + 1)
        f = np.sqrt(edges[:-1] * edges[1:])
        # exact band variance per bin: integral of A f^(-5/3) over the bin
        share = (edges[:-1] ** (-2 / 3) - edges[1:] ** (-2 / 3)) / (lo ** (-2 / 3) - hi ** (-2 / 3))
        rng = stream_rng(seed, stream)
        self.f_hz = f
        if ensemble_s is not None:      # what the ensembles' boxcar average leaves
            held = np.sinc(f * float(ensemble_s)) ** 2
            # a record holds its band up to its Nyquist frequency (ensemble_turbulence too)
            dt = float(ensemble_s if interval_s is None else interval_s)
            if interval_s is not None:  # of which the interpolated record keeps this much
                held = held * np.sinc(f * dt) ** 4
            share = share * (1.0 - np.where(f < 0.5 / dt, held, 0.0))
        self.amplitude = np.sqrt(2.0 * share)[None, :] * ti_c[:, None]      # (3, n) per unit U
        # the rotor centre's phases first (the single-point series), then the other points'
        self.phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, f.size))
        self._phases = np.concatenate(
            [self.phase[:, None, :], rng.uniform(0.0, 2.0 * np.pi, size=(3, 2, f.size))], axis=1)
        self.coherence, self.factor = _coherence_factor(float(f_low_hz), float(f_high_hz),
                                                        radius, offset)
        self._omega = 2.0 * np.pi * f

    def at(self, t: float) -> np.ndarray:
        """``[u_long, u_lat, w_down]`` per unit mean speed at the rotor centre at time ``t`` (s)."""
        return np.sum(self.amplitude * np.sin(2.0 * np.pi * self.f_hz * t + self.phase), axis=1)

    def at_points(self, t: float) -> np.ndarray:
        """``[u_long, u_lat, w_down]`` per unit mean speed at each of :data:`TURBULENCE_POINTS`
        at time ``t`` (s), shape (3 points, 3 components)."""
        waves = self.amplitude[:, None, :] * np.sin(self._omega * t + self._phases)
        return np.einsum("kjm,cmk->jc", self.factor, waves)

    @property
    def std(self) -> np.ndarray:
        """Standard deviation of each component per unit mean speed (at every point but the
        disc mean, whose variance the disc's coherence lowers: :attr:`std_points`)."""
        return np.sqrt(0.5 * np.sum(self.amplitude**2, axis=1))

    @property
    def std_points(self) -> np.ndarray:
        """Standard deviation per point and component per unit mean speed, (3, 3): the
        expectation over the phases."""
        var = 0.5 * np.einsum("kjm,ck->jc", self.factor**2, self.amplitude**2)
        return np.sqrt(var)


def ensemble_turbulence(seed: int, intensity: float, ensemble_s: float = TURBULENCE_ENSEMBLE_S,
                        rotor_radius_m: float | None = None,
                        chamber_offset_m: float | None = None) -> Turbulence:
    """The turbulence a field's ``ensemble_s`` ensembles hold, for a steady current that has
    none (the sea-state scenario and its response table).

    The same spectrum and points as :class:`Turbulence`, from 1/3600 Hz to the ensembles'
    Nyquist frequency, weighted by their boxcar average (amplitude ``|sinc(f dt)|``) and
    horizontal only: what :func:`mcttool.ocean.florida_current.turbulence` puts into a section's
    10-minute record. Its phases come from the seed's own stream
    (:data:`~mcttool.random_streams.ENSEMBLE_TURBULENCE`). ``rotor_radius_m`` and
    ``chamber_offset_m`` as for :class:`Turbulence`.
    """
    from mcttool.random_streams import ENSEMBLE_TURBULENCE

    if not (np.isfinite(check_real(ensemble_s, "ensemble length ensemble_s"))
            and 2.0 <= ensemble_s <= 1200.0):
        raise ValueError(f"ensemble length {ensemble_s} s is outside [2, 1200] s")
    turb = Turbulence(seed, 0.5 / ensemble_s, intensity, rotor_radius_m, chamber_offset_m,
                      stream=ENSEMBLE_TURBULENCE, ensemble_s=None)
    turb.amplitude = turb.amplitude * np.abs(np.sinc(turb.f_hz * ensemble_s))[None, :]
    turb.amplitude[2] = 0.0
    return turb


def turbulence_points(turbulence, t: float, speed: float, direction: float) -> np.ndarray:
    """The NED turbulence velocity of the plant's rotor, main body and chamber at ``t``, m/s,
    shape (3, 3) (rows :data:`mcttool.plant.environment.POINT_TURBULENCE_ROWS`).

    :meth:`Turbulence.at_points` (summed over a sequence of them, e.g. two bands) scaled by the
    current's ``speed`` (m/s) at the turbine, its longitudinal and lateral parts turned into
    the flow ``direction`` there (rad): the rotor takes the disc mean, the main body the rotor
    centre's series, the chamber its own.
    """
    parts = turbulence if isinstance(turbulence, (tuple, list)) else (turbulence,)
    hull, rotor, chamber = sum(p.at_points(t) for p in parts) * abs(float(speed))
    u = np.stack([rotor, hull, chamber])
    c, s = math.cos(direction), math.sin(direction)
    return np.column_stack([u[:, 0] * c - u[:, 1] * s, u[:, 0] * s + u[:, 1] * c, u[:, 2]])


def inflow_direction(speed: float, direction: float, turbulence_ned: np.ndarray) -> float:
    """Direction of the flow at the turbine with the main body's turbulence (row 1 of
    :func:`turbulence_points`), rad from the mooring axis: what a weathervaning turbine turns
    towards."""
    north = speed * math.cos(direction) + float(turbulence_ned[1, 0])
    east = speed * math.sin(direction) + float(turbulence_ned[1, 1])
    return math.atan2(east, north)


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
    every field depth down to the anchor, the :class:`Turbulence` at the rotor, main body and
    chamber (:func:`turbulence_points`, scaled by the current at the field depth nearest the
    turbine), and the sea state of a :class:`mcttool.sim.sea_states.SeaSchedule`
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
            i = int(np.argmin(np.abs(self.depths - float(x[IDX["z"]]))))
            turb = turbulence_points(self.turbulence, t, float(speed[i]), float(d[i]))
            inflow = inflow_direction(float(speed[i]), float(d[i]), turb)
        sea = None if self.sea is None else self.sea.at(t, self.axis)
        self._log.add(sea, inflow)
        return ProfileEnvironment.of_checked_depths(self.depths, speed, d, None, sea, turb)

    def record(self) -> dict:
        """Per sample the loop asked for: H_s and, with turbulence, the inflow direction."""
        return self._log.record()
