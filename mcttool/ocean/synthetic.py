"""A synthetic Gulf Stream (Florida Current at 26° N) over time and depth.

The field is the sum of physically distinct parts, each with its own statistics stated below and
pinned by ``tests/ocean/test_ocean_synthetic.py``. None of the numbers is tuned to make a planner
look good; each is taken from the fact sheet or from standard Gulf Stream knowledge as cited:

* **Mean profile** (along-stream), ``U(z) = U_b + (U_0 - U_b) exp(-z / H)``. ``H`` is solved so
  that ``U(50 m) = 1.6 m/s``, the site mean flow and design speed (fact sheet §9.5). The low-shear
  variant has a 1.7 m/s core near the surface and 0.6 m/s at depth. The high-shear
  variant is the surface-intensified jet of the Florida Straits: a ~1.9 m/s core and a weak
  (0.1 m/s) deep flow. Mean heading 9.25° east of north, the middle of the 4.29°–14.20° range of
  the "normal" Oct 1 record at 75 m (§9.5).
* **Meanders / wind-driven variability**, periods 2–20 days, 1/f spectrum. They modulate the whole
  jet, so the along-stream part is ``U(z) m(t)`` with ``std(m) = 0.20``. With that value the
  Irma high (2.09 m/s) and the low-current event (0.87 m/s) at 75 m (§9.5) are about two standard
  deviations from the site mean. Direction swings ``delta(t)`` have std 5°, half the 10° spread of
  the Oct 1 record.
* **Tides**, barotropic (the same at every depth), rotary with a 0.3 minor/major axis ratio:
  M2 6, S2 2, K1 5, O1 4 cm/s major-axis amplitude. These are the few-cm/s tidal currents of the
  Florida Straits, where the diurnal species are as strong as the semidiurnal ones.
* **Inertial oscillation** at ``f = 2 Omega sin(lat)`` (27.2 h at 26.094° N), clockwise, with a
  slowly varying envelope (periods > 4 days). 5 cm/s rms per component at the surface, decaying
  as ``exp(-z / 50 m)`` (wind-forced in the mixed layer).
* **Turbulence**, the fact sheet's Veers-type model (§9.2): a one-sided spectrum ``A f^(-5/3)``
  whose level is set by P1's TI = 37 % over 1 h – 0.1 s, with ``sigma_x = sigma / sqrt(3)`` and
  ``a = b = 1``. Depth coherence is ``exp(-C |dz| f / U)`` with C = 27. Only the part that
  10-minute ensembles resolve is kept: ``f`` from 1/3600 Hz to the Nyquist frequency, weighted
  by the boxcar average ``sinc^2(f dt)``.

* **Optional processing as the paper's data** (``lowpass_s``): P1 states that the ADCP record
  behind the reference model was low-passed at 1 h (fact sheet §9.4), and its "normal" record at
  75 m spans only 1.06–1.34 m/s over 13 h (§9.5). ``lowpass_s=3600`` applies a 1 h running mean,
  which removes the turbulence band (all of it lies above 1/3600 Hz) and leaves the tides, the
  inertial oscillation and the meanders. The shipped default fields keep the raw 10-minute
  ensembles (``lowpass_s=None``): the GP and the shipped DQN are fitted to those.

Every random part is drawn from one ``numpy.random.Generator(seed)``, so the same seed gives the
same field.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcttool.ocean.field import SITE_LATITUDE_DEG, SITE_LONGITUDE_DEG, CurrentField

EARTH_ROTATION_RAD_S = 7.2921159e-5
DESIGN_DEPTH_M = 50.0          # fact sheet §9.5 / paper: design depth and speed
DESIGN_SPEED_M_S = 1.6
MEAN_HEADING_DEG = 9.25        # middle of 4.29°..14.20° (Oct 1 record at 75 m, §9.5)

# Tidal constituents: period (h) and major-axis amplitude (m/s).
TIDES = {"M2": (12.4206012, 0.06), "S2": (12.0, 0.02), "K1": (23.9344697, 0.05),
         "O1": (25.8193417, 0.04)}
TIDAL_MINOR_RATIO = 0.3

MEANDER_BAND_DAYS = (2.0, 20.0)
MEANDER_REL_STD = 0.20
MEANDER_DIRECTION_STD_DEG = 5.0

INERTIAL_STD_M_S = 0.05        # rms per component at the surface
INERTIAL_EFOLD_M = 50.0
INERTIAL_ENVELOPE_MIN_PERIOD_DAYS = 4.0

TURBULENCE_TI = 0.37           # P1, total 3-component intensity over 1 h .. 0.1 s (§9.2)
LOWPASS_S = None               # raw ensembles; 3600 s = P1's 1 h low-pass (§9.4)
TURBULENCE_BAND_HZ = (1.0 / 3600.0, 10.0)
TURBULENCE_COHERENCE_C = 27.0


@dataclass(frozen=True)
class ShearProfile:
    """Mean along-stream profile ``U(z) = deep + (surface - deep) exp(-z / efold)``.

    Attributes
    ----------
    name : str
        ``"low"`` or ``"high"``.
    surface_speed : float, m/s
        Core speed at the surface.
    deep_speed : float, m/s
        Asymptotic speed at depth.
    """

    name: str
    surface_speed: float
    deep_speed: float

    @property
    def efold_m(self) -> float:
        """E-folding depth, m, solved from ``U(50 m) = 1.6 m/s`` (fact sheet §9.5)."""
        ratio = (DESIGN_SPEED_M_S - self.deep_speed) / (self.surface_speed - self.deep_speed)
        return -DESIGN_DEPTH_M / np.log(ratio)

    def speed(self, z) -> np.ndarray:
        """Mean speed at depth ``z`` (m, positive down), m/s."""
        z = np.asarray(z, float)
        return self.deep_speed + (self.surface_speed - self.deep_speed) * np.exp(-z / self.efold_m)

    def shear(self, z) -> np.ndarray:
        """Vertical shear ``-dU/dz`` at ``z``, 1/s (positive: speed falls with depth)."""
        z = np.asarray(z, float)
        return (self.surface_speed - self.deep_speed) / self.efold_m * np.exp(-z / self.efold_m)


SHEAR_PROFILES = {
    "low": ShearProfile("low", surface_speed=1.70, deep_speed=0.60),
    "high": ShearProfile("high", surface_speed=1.90, deep_speed=0.10),
}


def inertial_period_s(latitude_deg: float = SITE_LATITUDE_DEG) -> float:
    """Inertial period ``2 pi / (2 Omega sin(lat))``, s."""
    if not 1.0 <= abs(latitude_deg) <= 90.0:
        raise ValueError(f"latitude {latitude_deg}° must be within 1..90° (N or S)")
    return 2 * np.pi / (2 * EARTH_ROTATION_RAD_S * np.sin(np.radians(abs(latitude_deg))))


def _check_args(days, dt, dz, shear, zmax):
    if not (np.isfinite(days) and 0.1 <= days <= 3650):
        raise ValueError(f"days {days} must be within 0.1..3650")
    if not (np.isfinite(dt) and 1.0 <= dt <= 86400.0 / 4):
        raise ValueError(f"dt {dt} s must be within 1..21600 s")
    if not (np.isfinite(dz) and 0.5 <= dz <= zmax):
        raise ValueError(f"dz {dz} m must be within 0.5..{zmax} m")
    if shear not in SHEAR_PROFILES:
        raise ValueError(f"shear {shear!r} must be one of {sorted(SHEAR_PROFILES)}")


def _band_process(rng, n, dt, f_lo, f_hi, psd, size=()):
    """Random-phase series with one-sided spectrum ``psd(f)`` on the record's Fourier grid.

    The amplitudes are deterministic (``sqrt(2 S df)``), the phases random, so the variance of
    every realisation over the record equals the integral of ``psd`` over the band exactly.
    Returns shape ``size + (n,)``.
    """
    f = np.fft.rfftfreq(n, dt)
    df = 1.0 / (n * dt)
    band = (f >= f_lo) & (f <= f_hi) & (f > 0) & (f < 0.5 / dt)
    amp = np.zeros(f.size)
    amp[band] = np.sqrt(2.0 * psd(f[band]) * df)
    phase = rng.uniform(0, 2 * np.pi, size=size + (f.size,))
    spec = amp * np.exp(1j * phase) * n / 2.0
    return np.fft.irfft(spec, n=n, axis=-1)


def _normalised_band(rng, n, dt, f_lo, f_hi, psd_shape, std, size=()):
    """Band process with ``psd_shape`` scaled to the target ``std`` (exact per realisation)."""
    f = np.fft.rfftfreq(n, dt)
    band = (f >= f_lo) & (f <= f_hi) & (f > 0) & (f < 0.5 / dt)
    if not np.any(band):
        return np.zeros(size + (n,))
    df = 1.0 / (n * dt)
    var_shape = float(np.sum(psd_shape(f[band])) * df)
    return _band_process(rng, n, dt, f_lo, f_hi, lambda ff: psd_shape(ff) * std**2 / var_shape,
                         size)


def turbulence_psd(f, mean_speed, ti=TURBULENCE_TI):
    """Along-stream turbulence spectrum of fact sheet §9.2, one-sided, (m/s)^2/Hz.

    ``S(f) = A f^(-5/3)`` with ``A = (2/3) TI_x^2 U^2 / (f_min^(-2/3) - f_max^(-2/3))`` so that
    its integral over ``[f_min, f_max]`` is ``(TI_x U)^2``; ``TI_x = TI / sqrt(3)`` (a = b = 1).
    (The factor 4/3 in the model's code multiplies the amplitude of sinusoids; the variance
    normalisation is 2/3.)
    """
    f_min, f_max = TURBULENCE_BAND_HZ
    ti_x = ti / np.sqrt(3.0)
    a = (2.0 / 3.0) * (ti_x * mean_speed) ** 2 / (f_min ** (-2 / 3) - f_max ** (-2 / 3))
    return a * np.asarray(f, float) ** (-5.0 / 3.0)


def _turbulence(rng, n, dt, z, mean_speed, ti):
    """Along- and cross-stream 10-minute-resolved turbulence, shape (2, n, n_z)."""
    f = np.fft.rfftfreq(n, dt)
    df = 1.0 / (n * dt)
    band = (f >= TURBULENCE_BAND_HZ[0]) & (f > 0) & (f < 0.5 / dt)
    out = np.zeros((2, n, z.size))
    if not np.any(band):
        return out
    fb = f[band]
    # 10-minute ensembles average the velocity over dt: power transfer sinc^2(f dt).
    transfer = np.sinc(fb * dt) ** 2
    u_ref = float(np.mean(mean_speed))
    dzm = np.abs(z[:, None] - z[None, :])
    sig = np.sqrt(turbulence_psd(fb, 1.0, ti) * transfer * 2.0 * df)       # per unit speed
    for comp in range(2):
        spec = np.zeros((f.size, z.size), complex)
        xi = (rng.standard_normal((fb.size, z.size))
              + 1j * rng.standard_normal((fb.size, z.size))) / np.sqrt(2.0)
        for k, fk in enumerate(fb):
            coh = np.exp(-TURBULENCE_COHERENCE_C * dzm * fk / u_ref)
            chol = np.linalg.cholesky(coh + 1e-10 * np.eye(z.size))
            spec[np.flatnonzero(band)[k]] = sig[k] * (chol @ xi[k])
        # Complex Gaussian coefficients: E|c|^2 = sig^2, so E[x^2] = sum sig^2 / 2 per bin.
        out[comp] = np.fft.irfft(spec * n / 2.0, n=n, axis=0) * mean_speed[None, :]
    return out


def synthetic_components(days=30.0, dt=600.0, dz=5.0, shear="low", seed=0, zmax=400.0,
                         latitude=SITE_LATITUDE_DEG, turbulence_ti=TURBULENCE_TI):
    """The synthetic field split into its parts (along- and cross-stream, m/s).

    Parameters
    ----------
    days : float, days
    dt : float, s
    dz : float, m
    shear : {"low", "high"}
    seed : int
    zmax : float, m
    latitude : float, degrees north
    turbulence_ti : float
        Total 3-component turbulence intensity (fact sheet §9.2).

    Returns
    -------
    dict
        ``t_s`` (n_t,), ``z`` (n_z,), ``mean`` (n_z,), and for each part ``meander``, ``tide``,
        ``inertial``, ``turbulence`` a pair ``(along, cross)`` of arrays (n_t, n_z).
    """
    _check_args(days, dt, dz, shear, zmax)
    rng = np.random.default_rng(seed)
    n = int(round(days * 86400.0 / dt))
    t = np.arange(n) * dt
    z = np.arange(0.0, zmax + dz / 2, dz)
    prof = SHEAR_PROFILES[shear]
    mean = prof.speed(z)

    f_lo, f_hi = 1.0 / (MEANDER_BAND_DAYS[1] * 86400), 1.0 / (MEANDER_BAND_DAYS[0] * 86400)
    m, delta = _normalised_band(rng, n, dt, f_lo, f_hi, lambda f: 1.0 / f,
                                MEANDER_REL_STD, size=(2,))
    delta = delta * (np.radians(MEANDER_DIRECTION_STD_DEG) / MEANDER_REL_STD)
    meander = (mean[None, :] * m[:, None], mean[None, :] * delta[:, None])

    tide_a = np.zeros(n)
    tide_c = np.zeros(n)
    for period_h, amp in TIDES.values():
        w = 2 * np.pi / (period_h * 3600.0)
        ph = rng.uniform(0, 2 * np.pi)
        tide_a += amp * np.cos(w * t + ph)
        tide_c += TIDAL_MINOR_RATIO * amp * np.sin(w * t + ph)
    tide = (np.repeat(tide_a[:, None], z.size, 1), np.repeat(tide_c[:, None], z.size, 1))

    # Envelope c(t) = c_r + i c_i with E|c|^2 = 2 sigma^2; velocity a + i c = c(t) exp(-i f t)
    # turns clockwise (northern hemisphere).
    env = _normalised_band(rng, n, dt, 0.0, 1.0 / (INERTIAL_ENVELOPE_MIN_PERIOD_DAYS * 86400),
                           lambda f: np.ones_like(f), INERTIAL_STD_M_S, size=(2,))
    c = (env[0] + 1j * env[1]) * np.exp(-1j * 2 * np.pi / inertial_period_s(latitude) * t)
    decay = np.exp(-z / INERTIAL_EFOLD_M)
    inertial = (c.real[:, None] * decay[None, :], c.imag[:, None] * decay[None, :])

    turb = _turbulence(rng, n, dt, z, mean, turbulence_ti)
    return {"t_s": t, "z": z, "mean": mean, "profile": prof, "meander": meander, "tide": tide,
            "inertial": inertial, "turbulence": (turb[0], turb[1])}


def running_mean(values: np.ndarray, width_s: float, dt: float) -> np.ndarray:
    """Centred running mean over ``width_s`` along axis 0 (edges use the samples available)."""
    n = max(1, int(round(width_s / dt)))
    if n == 1:
        return values
    kernel = np.ones(n)
    pad = n // 2
    cs = np.cumsum(np.pad(values, ((pad, n - 1 - pad), (0, 0)), constant_values=0.0), axis=0)
    cs = np.vstack([np.zeros((1, values.shape[1])), cs])
    sums = cs[n:] - cs[:-n]
    counts = np.convolve(np.ones(values.shape[0]), kernel, mode="same")[:, None]
    # mode="same" centres like the padding above for odd n; for even n both take pad = n // 2
    return sums / counts


def synthetic_gulf_stream(days=30.0, dt=600.0, dz=5.0, shear="low", seed=0, zmax=400.0,
                          start="2017-09-07T00:00:00", latitude=SITE_LATITUDE_DEG,
                          turbulence_ti=TURBULENCE_TI,
                          lowpass_s: float | None = LOWPASS_S) -> CurrentField:
    """Synthetic Florida Current at the paper's site (see the module docstring for the physics).

    Parameters
    ----------
    days : float, days
        Record length; ``round(days * 86400 / dt)`` samples.
    dt : float, s
        Time step (600 s = 10-minute ensembles).
    dz : float, m
        Bin size; bins at ``0, dz, ..., zmax``.
    shear : {"low", "high"}
        Mean-profile variant.
    seed : int
        Seed of the one random generator used; same seed, same field.
    zmax : float, m
        Deepest bin.
    start : str
        ISO time of the first sample (UTC).
    latitude : float, degrees north
        Sets the inertial period.
    turbulence_ti : float
        Total turbulence intensity of the §9.2 model (0 switches turbulence off).
    lowpass_s : float or None, s
        Width of a running mean applied to the velocity components (3600 s: as the paper's ADCP
        data were low-passed at 1 h, §9.4); None (default) for the raw ensembles.

    Returns
    -------
    CurrentField
        ``speed``, ``east``, ``north`` (m/s) on the grid.
    """
    comp = synthetic_components(days, dt, dz, shear, seed, zmax, latitude, turbulence_ti)
    along = comp["mean"][None, :] + sum(comp[k][0] for k in ("meander", "tide", "inertial",
                                                               "turbulence"))
    cross = sum(comp[k][1] for k in ("meander", "tide", "inertial", "turbulence"))
    th = np.radians(MEAN_HEADING_DEG)
    # Heading measured clockwise from north: along = (sin th, cos th), cross (to starboard) =
    # (cos th, -sin th) in (east, north).
    east = along * np.sin(th) + cross * np.cos(th)
    north = along * np.cos(th) - cross * np.sin(th)
    if lowpass_s is not None:
        east, north = running_mean(east, lowpass_s, dt), running_mean(north, lowpass_s, dt)
    speed = np.hypot(east, north)
    t0 = np.datetime64(start, "ns")
    times = t0 + (comp["t_s"] * 1e9).astype("int64").astype("timedelta64[ns]")
    attrs = {
        "title": f"synthetic Gulf Stream (Florida Current), {shear} shear",
        "source": (f"mcttool.ocean.synthetic.synthetic_gulf_stream(days={days}, dt={dt}, dz={dz}, "
                   f"shear={shear!r}, seed={seed}, zmax={zmax}, start={start!r}, "
                   f"latitude={latitude}, turbulence_ti={turbulence_ti}"
                   + (f", lowpass_s={lowpass_s})" if lowpass_s is not None else ")")),
        "shear": shear, "seed": int(seed),
        "site_latitude": float(latitude), "site_longitude": SITE_LONGITUDE_DEG,
    }
    return CurrentField.from_arrays(times, comp["z"], speed, east, north, attrs=attrs)
