"""The ocean the plant sees beyond the linear profile: a current profile and a linear sea.

>>> from mcttool.plant.environment import ProfileEnvironment, SeaState
>>> sea = SeaState(hs=2.0, direction_deg=80.0, seed=1)
>>> env = ProfileEnvironment([0, 100, 325], [1.8, 1.2, 0.2], [0.1, 0.1, 0.0], sea=sea)
>>> x = plant.step(x, u, env, dt=2.0, t=t)                    # doctest: +SKIP

:class:`ProfileEnvironment` is a table of the current over depth (speed, direction and an
optional turbulence vector per depth); the compiled driver interpolates it, per NED component,
at the depth of every load point (rotor, hull and chamber drag stations, cable nodes) at every
integrator stage, adds the wave kinematics of a :class:`SeaState` there and, if given, the
turbulence of the rotor, the main body and the chamber at their load points. The 3-vector
``e = [U_c, dU_dz, chi_c]`` of :mod:`mcttool.states` is the special case
:meth:`ProfileEnvironment.linear`.

The sea follows the reference model (fact sheet §9.3): a Pierson-Moskowitz spectrum
``S(w) = 0.0081 g^2 w^-5 exp(-3.11 / (H_s^2 w^4))`` on 50 frequencies in 0.2-2 rad/s, the
spreading ``D(theta) ~ cos^2s((theta - theta_0)/2)`` with ``s = 25`` on 7 directions
``theta_0 + [-90, 90] deg``, amplitudes ``A = sqrt(2 S dw D dtheta)``, seeded uniform phases and
linear kinematics with the depth functions of ``h = 320 m``. The phases come from the seed's
own stream (:data:`mcttool.random_streams.WAVE_PHASES`): the waves are independent of the run's
sensor noise and turbulence, so they must not share their draws for the same seed. Two choices
are explicit:

* the discrete spreading weights are ``D(theta_j) / sum_j D(theta_j)`` (they sum to 1, so the
  sea keeps the spectrum's variance; the reference's normalisation constant ``N_s`` applied on
  the 30-degree grid sums to a little more than 1);
* the wavenumber: the reference uses the deep-water ``k = w^2/g`` inside the finite-depth
  functions (``sw_wave_deep_water_k = 1``, as coded); ``0`` solves ``w^2 = g k tanh kh``, which
  differs at the low frequencies (``kh = 1.3`` at 0.2 rad/s).

Conventions: ``direction_deg`` is where the waves come *from*, clockwise from north (the buoy
convention of the sea states in fact sheet §9.5); they propagate toward ``direction_deg + 180``.
The current's ``direction`` is where it flows *toward*, clockwise from north, in rad (like
``chi_c``).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from functools import lru_cache
from math import factorial, pi

import numpy as np

from mcttool.config_io import is_seed
from mcttool.random_streams import WAVE_PHASES, stream_rng

#: Pierson-Moskowitz constants of fact sheet §9.3: S = ALPHA g^2 w^-5 exp(-BETA / (H_s^2 w^4)).
PM_ALPHA = 0.0081
PM_BETA = 3.11
#: Largest significant wave height accepted, m (above the 5.0 m of the reference record's
#: hurricane sea state with margin; a choice).
HS_MAX = 20.0
#: Integrator sub-steps per shortest wave period required (a choice: RK4 / ROS2 keep the phase
#: error of the shortest wave well below 1 % at 10 sub-steps per period).
SUBSTEPS_PER_PERIOD = 10
#: Largest current speed in a profile, m/s (the plant's environment range).
SPEED_MAX = 4.0
#: Most directions of a sea state (a bound on its size; the driver's sums take any number).
MAX_DIRECTIONS = 64
#: Header length of the packed environment (mcttool/_native/mct_driver.c, ENV_HDR).
ENV_HDR = 8
#: The rows of :attr:`ProfileEnvironment.point_turbulence`: the load points each applies to.
POINT_TURBULENCE_ROWS = ("rotor", "main body", "chamber")


def pm_spectrum(omega, hs: float, g: float = 9.81) -> np.ndarray:
    """Pierson-Moskowitz spectral density ``S(omega)`` (m^2 s / rad) for ``H_s = hs`` (m)."""
    omega = np.asarray(omega, dtype=float)
    if hs <= 0.0:
        return np.zeros_like(omega)
    return PM_ALPHA * g**2 * omega**-5 * np.exp(-PM_BETA / (hs**2 * omega**4))


def spreading_density(theta_rel, s: float) -> np.ndarray:
    """``D(theta) = N_s cos^2s(theta/2)``, ``N_s = 2^(2s-1) (s!)^2 / (pi (2s)!)`` (1/rad),
    normalised on [-pi, pi] (fact sheet §9.3)."""
    n_s = 2.0 ** (2 * s - 1) * factorial(int(s)) ** 2 / (pi * factorial(int(2 * s)))
    return n_s * np.cos(np.asarray(theta_rel, dtype=float) / 2.0) ** (2 * s)


def spreading_weights(theta_rel, s: float) -> np.ndarray:
    """Discrete direction weights ``D(theta_j) / sum D(theta_j)`` (they sum to 1)."""
    d = spreading_density(theta_rel, s)
    return d / d.sum()


def wavenumber(omega, g: float, h: float, deep_water: bool) -> np.ndarray:
    """Wavenumber (1/m): ``w^2/g`` (deep water) or the root of ``w^2 = g k tanh kh`` (Newton
    from the deep-water value, which is below the root)."""
    omega = np.asarray(omega, dtype=float)
    k = omega**2 / g
    if deep_water:
        return k
    k = np.maximum(k, omega / np.sqrt(g * h))  # start between the shallow and deep limits
    for _ in range(50):
        th = np.tanh(k * h)
        f = g * k * th - omega**2
        df = g * th + g * k * h * (1.0 - th**2)
        step = f / df
        k = k - step
        if np.all(np.abs(step) <= 1e-14 * k):
            break
    return k


@dataclass(frozen=True)
class SeaState:
    """A linear directional sea (fact sheet §9.3).

    Parameters
    ----------
    hs : float
        Significant wave height, m (0 = calm), in [0, 20].
    direction_deg : float
        Direction the waves come from, clockwise from north, degrees in [0, 360).
    seed : int
        Seed of the component phases (drawn from its
        :data:`~mcttool.random_streams.WAVE_PHASES` stream), >= 0.
    n_freq, omega_min, omega_max : int, float, float
        Frequencies ``linspace(omega_min, omega_max, n_freq)``, rad/s, with ``d_omega`` their
        spacing.
    n_dir, spread_deg, s : int, float, float
        Directions ``theta_0 + linspace(-spread_deg, spread_deg, n_dir)``; spreading exponent.
    """

    hs: float
    direction_deg: float = 0.0
    seed: int = 0
    n_freq: int = 50
    omega_min: float = 0.2
    omega_max: float = 2.0
    n_dir: int = 7
    spread_deg: float = 90.0
    s: float = 25.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.hs) and 0.0 <= self.hs <= HS_MAX):
            raise ValueError(f"significant wave height H_s = {self.hs} m is outside [0, {HS_MAX:g}] m")
        if not (np.isfinite(self.direction_deg) and 0.0 <= self.direction_deg < 360.0):
            raise ValueError(f"wave direction {self.direction_deg} deg is outside [0, 360) deg")
        if not (np.isfinite(self.omega_min) and np.isfinite(self.omega_max)
                and 0.0 < self.omega_min < self.omega_max):
            raise ValueError(f"wave frequencies [{self.omega_min}, {self.omega_max}] rad/s must "
                             "satisfy 0 < omega_min < omega_max")
        if self.n_freq < 2 or not 1 <= self.n_dir <= MAX_DIRECTIONS:
            raise ValueError(f"n_freq = {self.n_freq} must be >= 2 and n_dir = {self.n_dir} in "
                             f"[1, {MAX_DIRECTIONS}]")
        if not 0.0 <= self.spread_deg <= 180.0:
            raise ValueError(f"spread_deg = {self.spread_deg} is outside [0, 180] deg")
        if not (self.s >= 1 and float(self.s).is_integer()):
            raise ValueError(f"spreading exponent s = {self.s} must be an integer >= 1")
        seed = self.seed
        if not is_seed(seed):
            raise ValueError(f"wave phase seed {seed!r} must be an integer >= 0")

    @property
    def calm(self) -> bool:
        return self.hs == 0.0

    @property
    def shortest_period(self) -> float:
        """``2 pi / omega_max``, s."""
        return 2.0 * pi / self.omega_max

    def frequencies(self) -> tuple[np.ndarray, float]:
        """Component frequencies (rad/s) and their spacing."""
        omega = np.linspace(self.omega_min, self.omega_max, self.n_freq)
        return omega, float(omega[1] - omega[0])

    def directions(self) -> np.ndarray:
        """Propagation directions (rad, clockwise from north, toward)."""
        theta0 = np.deg2rad(self.direction_deg + 180.0)
        if self.n_dir == 1:
            return np.array([theta0])
        return theta0 + np.deg2rad(np.linspace(-self.spread_deg, self.spread_deg, self.n_dir))

    def components(self, g: float = 9.81, h: float = 320.0, deep_water: bool = True) -> dict:
        """The wave components: ``omega`` (n_freq,), ``k`` (n_freq,), ``theta`` (n_dir,),
        ``amplitude`` and ``phase`` (n_freq, n_dir), ``weights`` (n_dir,), ``d_omega``."""
        return _components(self, float(g), float(h), bool(deep_water))

    def elevation(self, t, X, Y, g: float = 9.81, h: float = 320.0,
                  deep_water: bool = True) -> np.ndarray:
        """Surface elevation (m, up) ``sum A sin(k (X cos + Y sin) - w t + phase)``."""
        c = self.components(g, h, deep_water)
        psi = (c["k"][:, None] * (X * np.cos(c["theta"]) + Y * np.sin(c["theta"]))[None, :]
               - c["omega"][:, None] * t + c["phase"])
        return float(np.sum(c["amplitude"] * np.sin(psi)))


@lru_cache(maxsize=64)
def _components(sea: SeaState, g: float, h: float, deep_water: bool) -> dict:
    omega, d_omega = sea.frequencies()
    theta = sea.directions()
    theta_rel = theta - np.deg2rad(sea.direction_deg + 180.0)
    weights = spreading_weights(theta_rel, sea.s)
    S = pm_spectrum(omega, sea.hs, g)
    amp = np.sqrt(2.0 * S[:, None] * d_omega * weights[None, :])
    phase = stream_rng(sea.seed, WAVE_PHASES).uniform(0.0, 2.0 * pi, size=(sea.n_freq, sea.n_dir))
    k = wavenumber(omega, g, h, deep_water)
    out = {"omega": omega, "k": k, "theta": theta, "amplitude": amp, "phase": phase,
           "weights": weights, "d_omega": d_omega}
    for v in out.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return out


def wave_kinematics(sea: SeaState, points, t: float, g: float = 9.81, h: float = 320.0,
                    deep_water: bool = True) -> dict[str, np.ndarray]:
    """Linear-theory water velocity, acceleration and vertical gradient of the velocity at NED
    ``points`` (n, 3) and time ``t`` (a NumPy reference of the compiled driver's sums).

    With ``psi = k (X cos theta + Y sin theta) - omega t + phase`` (surface elevation
    ``A sin psi``, up) and the depth ``Z`` clamped to ``[0, h]``:
    ``V_N, V_E = A g k/omega cosh k(h-Z)/cosh kh sin psi (cos theta, sin theta)``,
    ``V_D = A g k/omega sinh k(h-Z)/cosh kh cos psi`` (down positive).

    Returns
    -------
    dict with ``velocity``, ``acceleration`` (partial time derivative), ``gradient`` (d/dZ),
    each (n, 3), NED.
    """
    P = np.atleast_2d(np.asarray(points, dtype=float))
    c = sea.components(g, h, deep_water)
    k, om = c["k"][:, None, None], c["omega"][:, None, None]
    th = c["theta"][None, :, None]
    Z = np.clip(P[:, 2], 0.0, h)[None, None, :]
    psi = (k * (P[:, 0] * np.cos(th) + P[:, 1] * np.sin(th)) - om * t
           + c["phase"][:, :, None])
    amp = (c["amplitude"][:, :, None] * g * k / om)
    ch = np.cosh(k * (h - Z)) / np.cosh(k * h)
    sh = np.sinh(k * (h - Z)) / np.cosh(k * h)
    sn, cs = np.sin(psi), np.cos(psi)
    hor = amp * ch * sn
    vel = np.stack([(hor * np.cos(th)).sum((0, 1)), (hor * np.sin(th)).sum((0, 1)),
                    (amp * sh * cs).sum((0, 1))], -1)
    ha = -om * amp * ch * cs
    acc = np.stack([(ha * np.cos(th)).sum((0, 1)), (ha * np.sin(th)).sum((0, 1)),
                    (om * amp * sh * sn).sum((0, 1))], -1)
    hg = -k * amp * sh * sn
    grad = np.stack([(hg * np.cos(th)).sum((0, 1)), (hg * np.sin(th)).sum((0, 1)),
                     (-k * amp * ch * cs).sum((0, 1))], -1)
    return {"velocity": vel, "acceleration": acc, "gradient": grad}


#: The sea states of the reference record (fact sheet §9.5, NOAA/CDIP Fort Pierce buoy as given
#: in P1): the 1 Oct "normal" day, the 25 Sep low-current event and hurricane Irma on 11 Sep.
SEA_STATES: dict[str, SeaState] = {
    "calm": SeaState(0.0, 0.0),
    "normal": SeaState(0.8, 60.0),
    "low_current": SeaState(2.0, 80.0),
    "irma": SeaState(5.0, 90.0),
}


def _as_table(name: str, values, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name} has {arr.shape[0]} entries, expected {n} (one per depth)")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} has non-finite entries")
    return arr


def _check_depths(z: np.ndarray) -> None:
    """Raise the ValueError naming what is wrong with a profile's depth table."""
    if z.size < 1 or not np.isfinite(z).all():
        raise ValueError(f"profile depths {z.tolist()} must be a non-empty finite array")
    if z[0] < 0.0 or np.any(np.diff(z) <= 0.0):
        raise ValueError(f"profile depths [{z[0]:g} .. {z[-1]:g}] m must be >= 0 and "
                         "strictly increasing")


def _horizontal_velocity(speed: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """NED velocity (n, 3) of a current ``speed`` (m/s) flowing toward ``direction`` (rad)."""
    vel = np.zeros((speed.shape[0], 3))
    vel[:, 0] = speed * np.cos(direction)
    vel[:, 1] = speed * np.sin(direction)
    return vel


@dataclass(frozen=True, eq=False)
class ProfileEnvironment:
    """The current over depth (and optionally a sea state) for the plant.

    Parameters
    ----------
    depths : array (nz,)
        Depths of the table, m, strictly increasing, >= 0; the current is held constant above
        the first and below the last.
    speed : array (nz,)
        Current speed, m/s, in [-4, 4] (a negative speed flows toward ``direction + pi``).
    direction : array (nz,) or float
        Direction the current flows toward, rad clockwise from north (``chi_c``).
    turbulence : array (nz, 3), optional
        NED velocity added at each depth, m/s (held over the step the environment is used for).
    sea : SeaState, optional
    point_turbulence : array (3, 3), optional
        NED velocity added at the hull's load points, m/s, one row each for the rotor, the main
        body's drag stations and the chamber's (:data:`POINT_TURBULENCE_ROWS`); the cable nodes
        get none (fact sheet §9.2 and §6: they see the current only). Unlike ``turbulence`` it
        is not part of :attr:`velocity`, the profile.
    """

    depths: np.ndarray
    speed: np.ndarray
    direction: np.ndarray
    turbulence: np.ndarray | None = None
    sea: SeaState | None = None
    point_turbulence: np.ndarray | None = None
    velocity: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        z = np.asarray(self.depths, dtype=float).reshape(-1)
        # one combined test per array (NaN fails every comparison); on failure
        # _check_depths and _as_table name what is wrong
        if not (z.size >= 1 and np.isfinite(z).all() and z[0] >= 0.0
                and (z[1:] > z[:-1]).all()):
            _check_depths(z)
        n = z.size
        speed = np.asarray(self.speed, dtype=float).reshape(-1)
        if not (speed.shape == (n,) and np.abs(speed).max() <= SPEED_MAX):
            speed = _as_table("profile speed", speed, n)
            bad = np.flatnonzero(np.abs(speed) > SPEED_MAX)
            raise ValueError(f"profile speed {speed[bad[0]]:g} m/s at {z[bad[0]]:g} m is outside "
                             f"[-{SPEED_MAX:g}, {SPEED_MAX:g}] m/s")
        direction = np.asarray(self.direction, dtype=float)
        if direction.size not in (1, n):
            raise ValueError(f"profile direction has {direction.size} entries, expected {n} "
                             "(one per depth) or one")
        direction = np.broadcast_to(direction.reshape(-1), (n,)).copy()
        if not np.isfinite(direction).all():
            direction = _as_table("profile direction", direction, n)
        vel = _horizontal_velocity(speed, direction)
        if self.turbulence is not None:
            turb = np.asarray(self.turbulence, dtype=float)
            if turb.shape != (n, 3) or not np.isfinite(turb).all():
                raise ValueError(f"turbulence has shape {turb.shape}, expected ({n}, 3) finite "
                                 "NED velocities")
            vel = vel + turb
        if self.sea is not None and not isinstance(self.sea, SeaState):
            raise ValueError(f"sea must be a SeaState, got {type(self.sea).__name__}")
        if self.point_turbulence is not None:
            tp = np.array(self.point_turbulence, dtype=float)
            if tp.shape != (3, 3) or not np.isfinite(tp).all():
                raise ValueError(f"point turbulence has shape {tp.shape}, expected (3, 3) finite "
                                 "NED velocities (rotor, main body, chamber)")
            tp.setflags(write=False)
            object.__setattr__(self, "point_turbulence", tp)
        for name, val in (("depths", z), ("speed", speed), ("direction", direction),
                          ("velocity", vel)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)

    # -----------------------------------------------------------------------------------------
    @classmethod
    def of_checked_depths(cls, depths: np.ndarray, speed: np.ndarray, direction: np.ndarray,
                          turbulence: np.ndarray | None = None, sea: SeaState | None = None,
                          point_turbulence: np.ndarray | None = None):
        """The profile of a field's rows on its own (already checked) depth table.

        The closed loop makes one per sample from a field whose depths were checked when it
        was loaded; this skips the depth table's checks and the array conversions. ``depths``
        must be a float array that is strictly increasing and >= 0, ``speed`` and
        ``direction`` float arrays of its length. Speeds beyond +-``SPEED_MAX`` (or NaN), a
        non-finite direction, a turbulence table, point turbulence that is not a finite (3, 3)
        float array or a sea state that is not one are left to the constructor, which checks
        and names them.
        """
        n = depths.shape[0]
        if (turbulence is not None or (sea is not None and not isinstance(sea, SeaState))
                or speed.shape != (n,) or direction.shape != (n,)
                or not np.abs(speed).max() <= SPEED_MAX or not np.isfinite(direction).all()
                or (point_turbulence is not None and not (
                    isinstance(point_turbulence, np.ndarray) and point_turbulence.dtype == float
                    and point_turbulence.shape == (3, 3)
                    and np.isfinite(point_turbulence).all()))):
            return cls(depths, speed, direction, turbulence, sea, point_turbulence)
        vel = _horizontal_velocity(speed, direction)
        env = object.__new__(cls)
        for name, val in (("depths", depths), ("speed", speed), ("direction", direction),
                          ("velocity", vel), ("turbulence", None), ("sea", sea),
                          ("point_turbulence", point_turbulence)):
            if val is not None and name != "sea":
                val.setflags(write=False)
            object.__setattr__(env, name, val)
        return env

    # -----------------------------------------------------------------------------------------
    @classmethod
    def linear(cls, e, z: float, z_max: float = 325.0, sea: SeaState | None = None,
               point_turbulence: np.ndarray | None = None):
        """The linear profile of ``e = [U_c, dU_dz, chi_c]`` about the depth ``z`` (m), on the
        table ``[0, z_max]`` (exact: the driver interpolates linearly)."""
        U_c, dU_dz, chi = (float(v) for v in np.asarray(e, dtype=float).reshape(3))
        depths = np.array([0.0, z_max])
        return cls(depths, U_c + dU_dz * (depths - z), chi, sea=sea,
                   point_turbulence=point_turbulence)

    def with_sea(self, sea: SeaState | None) -> "ProfileEnvironment":
        """The same current (and turbulence) with another sea state."""
        return ProfileEnvironment(self.depths, self.speed, self.direction, self.turbulence, sea,
                                  self.point_turbulence)

    def velocity_at(self, depth) -> np.ndarray:
        """Current (NED, m/s) at ``depth`` (m), interpolated as the driver does; shape (..., 3)."""
        d = np.asarray(depth, dtype=float)
        return np.stack([np.interp(d, self.depths, self.velocity[:, k]) for k in range(3)], -1)

    def gradient_at(self, depth: float) -> np.ndarray:
        """Vertical gradient of the current (NED, 1/s) at ``depth``: the slope of its segment."""
        z = self.depths
        if z.size == 1 or depth <= z[0] or depth >= z[-1]:
            return np.zeros(3)
        i = int(np.searchsorted(z, depth, side="right")) - 1
        return (self.velocity[i + 1] - self.velocity[i]) / (z[i + 1] - z[i])

    def equivalent_e(self, depth: float) -> np.ndarray:
        """``[U_c, dU_dz, chi_c]`` of the linear profile touching this one at ``depth``: speed,
        its vertical derivative along the flow and the direction there."""
        v = self.velocity_at(depth)
        speed = float(np.hypot(v[0], v[1]))
        chi = float(np.arctan2(v[1], v[0])) if speed > 0 else 0.0
        g = self.gradient_at(depth)
        shear = float(g[0] * np.cos(chi) + g[1] * np.sin(chi))
        return np.array([speed, shear, chi])

    def chord_e(self, depth: float, z_bottom: float) -> np.ndarray:
        """``[U_c, dU_dz, chi_c]`` of the linear profile through this one at ``depth`` and at
        ``z_bottom`` (m): the speed and direction at the turbine and the chord's slope along the
        flow. Unlike the local slope of :meth:`equivalent_e` (one 5 m bin of a measured
        profile), the chord does not extrapolate a local shear down the whole cable, which
        would give the lower cable a reversed current (the ROS2 Jacobian of the lumped plant)."""
        if z_bottom <= depth:
            return self.equivalent_e(depth)
        v = self._velocity_scalar(float(depth))
        speed = math.hypot(v[0], v[1])
        chi = math.atan2(v[1], v[0]) if speed > 0 else 0.0
        b = self._velocity_scalar(float(z_bottom))
        along = b[0] * math.cos(chi) + b[1] * math.sin(chi)
        return np.array([speed, (along - speed) / (z_bottom - depth), chi])

    def _velocity_scalar(self, depth: float) -> tuple[float, float, float]:
        """:meth:`velocity_at` of one depth, with the driver's arithmetic (``profile_at``)."""
        z, V = self.depths, self.velocity
        n = z.size
        if n == 1 or depth <= z[0]:
            return tuple(V[0].tolist())
        if depth >= z[-1]:
            return tuple(V[-1].tolist())
        i = bisect.bisect_right(z, depth) - 1      # searchsorted(side="right"), no dispatch
        lo, hi = V[i].tolist(), V[i + 1].tolist()
        f = (depth - float(z[i])) / (float(z[i + 1]) - float(z[i]))
        return tuple(a + f * (c - a) for a, c in zip(lo, hi))

    def pack(self, g: float = 9.81, h: float = 320.0, deep_water: bool = True,
             waves_on_cable: bool = False, accelerations: bool = False) -> np.ndarray:
        """The flat array the compiled driver reads (layout in ``mct_driver.c``)."""
        z, v = self.depths, self.velocity
        if self.sea is None or self.sea.calm:
            nf = nd = 0
            waves = np.zeros(0)
        else:
            nf, nd, waves = _packed_waves(self.sea, float(g), float(h), bool(deep_water))
        tp = self.point_turbulence
        hdr = np.zeros(ENV_HDR)
        hdr[:7] = [z.size, nf, nd, h, float(waves_on_cable), float(accelerations),
                   float(tp is not None)]
        tail = [] if tp is None else [tp.ravel()]
        return np.concatenate([hdr, z, v[:, 0], v[:, 1], v[:, 2], waves, *tail])


@lru_cache(maxsize=64)
def _packed_waves(sea: SeaState, g: float, h: float, deep_water: bool):
    """The driver's per-frequency and per-component blocks of a sea state (``mct_driver.c``):
    ``(n_freq, n_dir, [k, omega, q, sum_j a_ij]... [a, cos theta, sin theta, phase]...)``."""
    c = sea.components(g, h, deep_water)
    omega, k = c["omega"], c["k"]
    q = np.exp(-2.0 * k * h)
    a = c["amplitude"] * (g * k / omega / (1.0 + q))[:, None]
    nf, nd = a.shape
    fr = np.column_stack([k, omega, q, a.sum(axis=1)]).ravel()
    th = c["theta"]
    cp = np.stack([a, np.broadcast_to(np.cos(th), a.shape),
                   np.broadcast_to(np.sin(th), a.shape), c["phase"]], axis=-1).ravel()
    waves = np.concatenate([fr, cp])
    waves.setflags(write=False)
    return nf, nd, waves


def is_environment(e) -> bool:
    """True for an environment object (not the 3-vector ``e``)."""
    return isinstance(e, ProfileEnvironment)
