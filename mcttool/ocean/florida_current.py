"""A synthetic Florida Current section sampled by a fixed ADCP mooring.

The field is a cross-stream × depth section of the current at 26° N whose parts are separate
physical processes, each with its own time scales; the mooring (26.094° N, 79.800° W, fact sheet
§9.5) samples it at cross-stream position ``x = 0``. Stream coordinates: ``x`` cross-stream,
positive offshore (to the right of the flow, ≈ east), ``y`` along-stream (≈ north), ``z`` depth,
positive down. Every magnitude and period is in :data:`PARAMETERS` with its source ("choice"
where the published record gives no number; none is tuned on what a planner earns). The
sources are those of ``florida-current-facts.md``: Beal et al. (2008), Lee, Schott and Zantopp
(1985), Lee (1975), Düing and Johnson (1971), Soloviev et al. (2017).

Parts (along-stream ``u``, cross-stream ``v``):

* **Jet** ``u = A(t) V(z) G(x - x_c(t) + s z)``: a lateral profile ``G`` (Gaussian, steeper on
  the inshore side) whose core moves laterally (``x_c``, "lateral meandering of the inshore
  front at several days", Lee 1975), tilts inshore with depth (``s``, choice), and whose
  strength ``A = (T(t) - T_a(t)) / T_0`` follows the transport ``T`` without its annual line
  ``T_a``: mean 31.0 Sv, an annual cycle of 4.7 Sv peak to peak (maximum in July, minimum in
  January) and a continuum with spectral slope −1.5 from weeks to seasons (Beal et al. 2008;
  Lee et al. 1985). The annual cycle reaches the mooring as the seasonal baroclinic mode below,
  the summer-minus-winter difference Beal et al. measured across the section; scaling the jet
  by ``T_a`` as well would count it twice (over 0.3 m/s at the surface, zero below 200 m).
  ``V(z)`` is solved so that the time mean of the jet and the eddies at the mooring is the
  climatological profile :func:`mean_profile` (1.70 m/s at the surface at 79.8° W, Beal et
  al.); the deep events below mid-depth are not compensated, so the record's mean there is
  lower by theirs. A moving core turns
  the path: the streamline angle ``-(dx_c/dt) / c`` (meanders carried north at the eddies'
  speed ``c``) gives ``v``.
* **Frontal eddies**: cyclonic elliptic Gaussian vortices (10 km east–west, 2.5× longer
  north–south) on the inshore (cyclonic-shear) side of the core, carried north at 0.25 m/s,
  one passage every 1–2 days (Lee 1975), confined to the upper layer.
* **Wind**: a synthetic meridional wind stress with spectral peaks at the periods where the
  transport is coherent with it (10 and 15 days in summer, 5 and 40 days in winter, Lee et al.
  1985), driving a damped slab ``du/dt = tau / (rho h) - u / T_d`` whose shape is confined to
  the upper ~100 m (Beal et al.'s secondary variability maximum over the top 100 m).
* **Seasonal baroclinic mode**: ``0.075 m/s · cos(pi z / 300 m) · cos(annual)``, the first
  baroclinic mode with its zero crossing at 150 m and a summer-minus-winter difference of
  0.15 m/s at the surface (Beal et al.).
* **Deep southward flow**: intermittent events (no seasonal cycle, Soloviev et al. 2017) that
  turn the lower half of the column southward, at up to 0.30 m/s (Düing and Johnson 1971).
* **Tides**: barotropic, rotary, M2/S2/K1/O1 (the amplitudes of
  :data:`mcttool.ocean.synthetic.TIDES`, a choice).
* **Turbulence**: the fact sheet's §9.2 spectrum shape, the part 10-minute ensembles resolve,
  with an exponential depth correlation of length ``turbulence_corr_length`` (choice): an ADCP
  record decorrelates over depth (facts §5). Its level is the largest the reference record
  allows: the normal day's 13 h at 75 m stay within 1.06–1.34 m/s (§9.5), so the ensembles'
  std is at most 0.28 / 4.84 m/s there (``turbulence_ti`` = 0.135 of the §9.2 spectrum; P1's
  0.37 is a simulation setting over 1 h – 0.1 s that would put 2.7 times that std into the
  ensembles). The faster turbulence is the plant's (:class:`mcttool.sim.environment.Turbulence`).

The along/cross components are rotated into east/north by the mean heading (9.25° east of
north) — with the cross-stream parts and the deep reversal the direction varies with time and
depth. Bins below the seabed (325 m, ``Params.z_anchor``) continue the profile.

All random draws come from one ``numpy.random.Generator(seed)`` in a fixed order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcttool.ocean.field import SITE_LATITUDE_DEG, SITE_LONGITUDE_DEG, CurrentField
from mcttool.ocean.synthetic import (MEAN_HEADING_DEG, TIDAL_MINOR_RATIO, TIDES,
                                     TURBULENCE_BAND_HZ, TURBULENCE_TI, turbulence_psd)

DAY_S = 86400.0
YEAR_DAYS = 365.25
RHO_SEAWATER = 1025.0           # kg/m^3, standard surface seawater density

#: The reference record's "normal" day at 75 m (fact sheet §9.5): 13 h of ensembles with mean
#: 1.19 m/s and range 1.06–1.34 m/s. It bounds the ensemble-resolved turbulence.
RECORD_NORMAL_DAY = {"hours": 13.0, "mean_m_s": 1.19, "range_m_s": 1.34 - 1.06}


def expected_normal_range(n: int) -> float:
    """Expected range of ``n`` independent standard normal samples,
    ``E[R_n] = int 1 - Phi(x)^n - (1 - Phi(x))^n dx`` (4.84 for n = 78)."""
    from scipy import integrate, stats

    def integrand(x):
        return 1.0 - stats.norm.cdf(x) ** n - stats.norm.sf(x) ** n
    return float(integrate.quad(integrand, -12.0, 12.0, limit=200)[0])


def _resolved_turbulence_ti(dt: float = 600.0) -> float:
    """TI of the §9.2 spectrum whose 10-min-resolved part (1/3600 Hz to Nyquist, boxcar
    ensembles) has the relative std the normal day's range allows when all of it is
    turbulence: ``sigma / U = range / (E[R_n] mean)`` with n the day's ensembles (iid; an
    upper bound). The variance sum runs over a 30-day record's frequencies."""
    n = int(round(30 * DAY_S / dt))
    f = np.fft.rfftfreq(n, dt)
    band = (f >= TURBULENCE_BAND_HZ[0]) & (f > 0) & (f < 0.5 / dt)
    var_37 = np.sum(turbulence_psd(f[band], 1.0) * np.sinc(f[band] * dt) ** 2) / (n * dt)
    day = RECORD_NORMAL_DAY
    ensembles = int(round(day["hours"] * 3600.0 / dt))
    rel_std = day["range_m_s"] / (expected_normal_range(ensembles) * day["mean_m_s"])
    return float(round(TURBULENCE_TI * rel_std / np.sqrt(var_37), 3))

#: name -> (value, unit, source). Every number the generator uses; "choice" where the
#: published record gives none.
PARAMETERS: dict[str, tuple[float, str, str]] = {
    # mean structure
    "transport_mean": (31.0, "Sv", "Beal et al. 2008, 26° N, 2001–2006"),
    "transport_std": (4.0, "Sv", "Beal et al. 2008 (31.0 ± 4.0 Sv), all periods"),
    "annual_cycle_pp": (4.7, "Sv", "Beal et al. 2008, peak to peak"),
    "annual_max_day": (197.7, "day of year", "Beal et al. 2008: max May–July, min January; "
                       "choice within those: a sinusoid cannot centre both windows (16 June "
                       "and 16 January are 214 days apart), so its maximum (16 July, 1-based "
                       "day 197.7) lies near the middle (day 198.2) of the days that put both "
                       "in theirs (183.4-213), and its minimum falls on 15 January"),
    "core_speed_surface": (1.70, "m/s", "Beal et al. 2008, climatological core at 79.8° W"),
    "speed_50m": (1.60, "m/s", "fact sheet §9.5, site mean flow / design speed at 50 m"),
    "deep_speed": (0.20, "m/s", "choice; P2's week spans 0.2–2 m/s over 0–350 m (§9.5)"),
    "width_inshore": (10.0, "km", "choice; Beal et al.: core ≈ 10 km east of the shelf break"),
    "width_offshore": (25.0, "km", "choice (the Straits are ≈ 80 km wide at 26° N)"),
    "core_tilt": (10.0, "km per 300 m", "choice: the deep core leans inshore on the slope"),
    # transport continuum
    "transport_slope": (-1.5, "", "Lee et al. 1985, weeks to seasons, no gap"),
    "transport_band_short": (7.0, "days", "Lee et al. 1985 ('weeks'; 1–3 week fluctuations)"),
    "transport_band_long": (180.0, "days", "Lee et al. 1985 ('seasons'), choice: half a year "
                            "(the annual cycle is its own line)"),
    # lateral meandering
    "meander_std": (4.0, "km", "choice"),
    "meander_band_short": (3.0, "days", "Lee 1975 ('several days'), choice of band"),
    "meander_band_long": (10.0, "days", "Lee 1975 ('several days'), choice of band"),
    "meander_phase_speed": (0.25, "m/s", "Lee 1975, northward translation of frontal features"),
    # frontal eddies
    "eddy_size_ew": (10.0, "km", "Lee 1975, east–west size (taken as 2 × the radius of "
                     "maximum speed)"),
    "eddy_aspect_ns": (2.5, "", "Lee 1975, north–south 2–3× longer (middle)"),
    "eddy_translation": (0.25, "m/s", "Lee 1975, northward"),
    "eddy_interval_min": (1.0, "days", "Lee 1975, spectral peaks at 1–2 day intervals"),
    "eddy_interval_max": (2.0, "days", "Lee 1975"),
    "eddy_speed": (0.5, "m/s", "choice: peak swirl, uniform 0.5–1.5× per eddy"),
    "eddy_offset_std": (3.0, "km", "choice: scatter of the eddy track about x_c − width_inshore"),
    "eddy_depth": (100.0, "m", "facts §5: eddies act on the upper 100 m (Gaussian scale)"),
    # wind
    "wind_stress_std": (0.05, "N/m^2", "choice"),
    "wind_periods_summer": (10.0, "days", "Lee et al. 1985, coherence (and 15 days)"),
    "wind_periods_summer_2": (15.0, "days", "Lee et al. 1985"),
    "wind_periods_winter": (5.0, "days", "Lee et al. 1985, coherence (and 40 days)"),
    "wind_periods_winter_2": (40.0, "days", "Lee et al. 1985"),
    "wind_peak_rel_width": (0.15, "", "choice: std of each peak / its frequency"),
    "wind_depth": (60.0, "m", "Beal et al.: variability maximum over the top 100 m (Gaussian "
                   "scale 60 m: 6 % of the amplitude at 100 m)"),
    "wind_damping": (2.0, "days", "choice: slab damping time"),
    # seasonal baroclinic mode
    "baroclinic_zero_crossing": (150.0, "m", "Beal et al. 2008"),
    "baroclinic_surface_diff": (0.15, "m/s", "Beal et al. 2008, summer minus winter"),
    "baroclinic_offset": (5.0, "km", "choice; Beal et al.: centred just offshore of the core"),
    # deep southward flow
    "deep_flow_max": (0.30, "m/s", "Düing and Johnson 1971, southward, lower half"),
    "deep_flow_min": (0.10, "m/s", "choice: event amplitudes uniform 0.10–0.30 m/s"),
    "deep_event_interval": (10.0, "days", "choice: mean time between starts (Poisson); "
                            "intermittent, no seasonal cycle (Soloviev et al. 2017)"),
    "deep_event_duration_min": (1.0, "days", "choice"),
    "deep_event_duration_max": (3.0, "days", "choice"),
    "water_depth": (325.0, "m", "seabed at the anchor, mcttool.params.Params.z_anchor"),
    # turbulence
    "turbulence_ti": (_resolved_turbulence_ti(), "", "fact sheet §9.2 spectrum, its level "
                      "bounded by the record's normal day (§9.5: 13 h at 75 m within "
                      "1.06–1.34 m/s); P1's TI = 0.37 would give the ensembles 2.7x that std"),
    "turbulence_corr_length": (30.0, "m", "choice: exp(-|dz| / L) depth correlation"),
    # direction
    "mean_heading": (MEAN_HEADING_DEG, "deg", "middle of 4.3°–14.2° at 75 m (§9.5)"),
}


def _p(name: str) -> float:
    return float(PARAMETERS[name][0])


def parameter_table_markdown() -> str:
    """The :data:`PARAMETERS` table as Markdown (name, value, unit, source)."""
    rows = ["| parameter | value | unit | source |", "|---|---|---|---|"]
    rows += [f"| `{k}` | {v:g} | {u} | {s} |" for k, (v, u, s) in PARAMETERS.items()]
    return "\n".join(rows)


# ---------------------------------------------------------------- vertical and lateral shapes
def mean_profile(z) -> np.ndarray:
    """Time-mean along-stream speed at the mooring, m/s.

    ``U(z) = U_d + (U_0 - U_d) exp(-(z / H)^2)`` with ``U_0`` the climatological core speed,
    ``U_d`` the deep speed and ``H`` solved from ``U(50 m) = 1.6 m/s``: the vertical shear is
    concentrated in the thermocline below the upper 100 m.
    """
    u0, ud, u50 = _p("core_speed_surface"), _p("deep_speed"), _p("speed_50m")
    h = 50.0 / np.sqrt(-np.log((u50 - ud) / (u0 - ud)))
    z = np.asarray(z, float)
    return ud + (u0 - ud) * np.exp(-(z / h) ** 2)


def lateral_shape(dx_km) -> np.ndarray:
    """Jet's lateral shape ``G``: 1 at the core, Gaussian with the inshore/offshore widths.

    Parameters
    ----------
    dx_km : array, km
        Position relative to the core, positive offshore.
    """
    dx = np.asarray(dx_km, float)
    width = np.where(dx < 0, _p("width_inshore"), _p("width_offshore"))
    return np.exp(-0.5 * (dx / width) ** 2)


def core_offset_km(z) -> np.ndarray:
    """Inshore shift of the core with depth, km (positive: the core at ``z`` lies inshore)."""
    return _p("core_tilt") * np.asarray(z, float) / 300.0


def baroclinic_mode(z) -> np.ndarray:
    """First baroclinic mode ``cos(pi z / (2 z_0))``, 1 at the surface, zero at ``z_0`` = 150 m.

    The mode of uniform stratification over a 2 z_0 = 300 m column; only the zero crossing and
    the surface value are published.
    """
    return np.cos(np.pi * np.asarray(z, float) / (2.0 * _p("baroclinic_zero_crossing")))


def wind_shape(z) -> np.ndarray:
    """Vertical shape of the wind-driven flow, ``exp(-(z / 60 m)^2)``."""
    return np.exp(-(np.asarray(z, float) / _p("wind_depth")) ** 2)


def eddy_shape(z) -> np.ndarray:
    """Vertical shape of the frontal eddies, ``exp(-(z / 100 m)^2)``."""
    return np.exp(-(np.asarray(z, float) / _p("eddy_depth")) ** 2)


def deep_shape(z, water_depth=None) -> np.ndarray:
    """Share of the deep reversal: 0 above mid-depth, 1 below three quarters, sin^2 between."""
    h = _p("water_depth") if water_depth is None else water_depth
    s = np.clip((np.asarray(z, float) - 0.5 * h) / (0.25 * h), 0.0, 1.0)
    return np.sin(0.5 * np.pi * s) ** 2


# ---------------------------------------------------------------- random series
def spectral_series(rng, n, dt, psd, size=()):
    """Random-phase series of ``n`` samples, step ``dt`` s, with one-sided spectrum ``psd(f)``.

    Deterministic amplitudes ``sqrt(2 S(f) df)`` and uniform random phases on the record's
    Fourier grid (periodic over ``n dt``), so the periodogram of a realisation is ``psd``.
    Returns shape ``size + (n,)``.
    """
    f = np.fft.rfftfreq(n, dt)
    df = 1.0 / (n * dt)
    s = np.zeros(f.size)
    s[1:] = psd(f[1:])
    amp = np.sqrt(2.0 * s * df)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=size + (f.size,))
    return np.fft.irfft(amp * np.exp(1j * phase) * n / 2.0, n=n, axis=-1)


def _scaled_psd(shape, std, f_grid):
    """``shape`` rescaled so that its integral over ``f_grid`` (rfft grid, no DC) is ``std^2``."""
    df = f_grid[1] - f_grid[0]
    var = float(np.sum(shape(f_grid[1:])) * df)
    return lambda f: shape(f) * std ** 2 / var


def _padded_grid(days, longest_period_days, dt_coarse):
    """Coarse grid covering the record and at least 4 longest periods (no periodic wrap)."""
    span = max(days, 4.0 * longest_period_days) * DAY_S
    return int(np.ceil(span / dt_coarse)), dt_coarse


def transport_psd(f, std=None):
    """Transport continuum ``S(f) ∝ f^slope`` on the weeks-to-seasons band, Sv^2/Hz.

    Normalised so that the continuum plus the annual line have ``transport_std`` (4.0 Sv).
    """
    f = np.asarray(f, float)
    lo, hi = 1.0 / (_p("transport_band_long") * DAY_S), 1.0 / (_p("transport_band_short") * DAY_S)
    if std is None:
        std = np.sqrt(_p("transport_std") ** 2 - 0.5 * (0.5 * _p("annual_cycle_pp")) ** 2)
    band = (f >= lo) & (f <= hi)
    integral = (hi ** (_p("transport_slope") + 1) - lo ** (_p("transport_slope") + 1)) / (
        _p("transport_slope") + 1)
    with np.errstate(divide="ignore"):
        return np.where(band, std ** 2 / integral * np.abs(f) ** _p("transport_slope"), 0.0)


def wind_periods_days(month: int) -> tuple[float, float]:
    """Periods of the wind-stress peaks for a month: summer (April–September) or winter."""
    if 4 <= month <= 9:
        return _p("wind_periods_summer"), _p("wind_periods_summer_2")
    return _p("wind_periods_winter"), _p("wind_periods_winter_2")


def wind_stress_psd(periods_days, f):
    """Shape of the meridional wind-stress spectrum: Gaussian peaks of equal variance at
    ``periods_days``, each of std ``wind_peak_rel_width`` times its frequency."""
    f = np.asarray(f, float)
    out = np.zeros_like(f)
    for p in periods_days:
        fc = 1.0 / (p * DAY_S)
        width = _p("wind_peak_rel_width") * fc
        out += np.exp(-0.5 * ((f - fc) / width) ** 2) / width
    return out


@dataclass(frozen=True)
class Processes:
    """The drawn time series of one realisation (sampled at the record's times ``t_s``).

    Attributes
    ----------
    t_s : (n_t,), s since the start
    transport_sv : (n_t,), Sv
    core_km : (n_t,), km, core position offshore of the mooring
    core_rate : (n_t,), m/s, d(core)/dt
    wind_stress : (n_t,), N/m^2, meridional (northward positive)
    wind_u : (n_t,), m/s, slab response at the surface
    annual : (n_t,), cos of the annual phase (1 at the transport maximum)
    deep_weight : (n_t,), 0..1 envelope of the deep events
    deep_speed : (n_t,), m/s, southward speed of the current event
    eddies : (n_e, 3) rows ``(t_centre_s, offset_km, swirl_m_s)``: time the centre crosses the
        mooring's latitude (s), offset of the centre from ``x_c - width_inshore`` (km), peak
        swirl (m/s)
    deep_events : (n_d, 3) rows ``(start_s, duration_s, speed_m_s)``
    """

    t_s: np.ndarray
    transport_sv: np.ndarray
    core_km: np.ndarray
    core_rate: np.ndarray
    wind_stress: np.ndarray
    wind_u: np.ndarray
    annual: np.ndarray
    deep_weight: np.ndarray
    deep_speed: np.ndarray
    eddies: np.ndarray
    deep_events: np.ndarray


def _draw_transport(rng, t_s, days, start_doy):
    n, dt = _padded_grid(days, _p("transport_band_long"), 6 * 3600.0)
    grid = np.arange(n) * dt
    # Periodic over n dt >= 4 longest periods: the record sees a segment, not a wrap.
    cont = np.interp(t_s, grid, spectral_series(rng, n, dt, transport_psd))
    annual = np.cos(2 * np.pi * (start_doy + t_s / DAY_S - _p("annual_max_day")) / YEAR_DAYS)
    return _p("transport_mean") + annual_transport(annual) + cont, annual


def annual_transport(annual) -> np.ndarray:
    """The transport's annual line, Sv, from the cosine of the annual phase."""
    return 0.5 * _p("annual_cycle_pp") * np.asarray(annual, float)


def _draw_meander(rng, t_s, days):
    n, dt = _padded_grid(days, _p("meander_band_long"), 1800.0)
    f = np.fft.rfftfreq(n, dt)
    lo, hi = 1.0 / (_p("meander_band_long") * DAY_S), 1.0 / (_p("meander_band_short") * DAY_S)
    shape = (lambda ff: ((ff >= lo) & (ff <= hi)).astype(float))
    x = spectral_series(rng, n, dt, _scaled_psd(shape, _p("meander_std"), f))
    grid = np.arange(n) * dt
    rate = np.gradient(x * 1e3, dt)
    return np.interp(t_s, grid, x), np.interp(t_s, grid, rate)


def _draw_wind(rng, t_s, days, month, wind_depth_m):
    periods = wind_periods_days(month)
    n, dt = _padded_grid(days, max(periods), 3600.0)
    f = np.fft.rfftfreq(n, dt)
    tau = spectral_series(rng, n, dt, _scaled_psd(lambda ff: wind_stress_psd(periods, ff),
                                                  _p("wind_stress_std"), f))
    # Damped slab du/dt = tau / (rho h) - u / T_d, solved in the frequency domain (the along-
    # channel response: the Straits' walls block the cross-stream Ekman transport).
    h = wind_depth_m
    gain = 1.0 / (RHO_SEAWATER * h * (1.0 / (_p("wind_damping") * DAY_S) + 2j * np.pi * f))
    u = np.fft.irfft(np.fft.rfft(tau) * gain, n=n)
    grid = np.arange(n) * dt
    return np.interp(t_s, grid, tau), np.interp(t_s, grid, u)


def _draw_eddies(rng, days):
    lo, hi = _p("eddy_interval_min") * DAY_S, _p("eddy_interval_max") * DAY_S
    # Passages start before the record so that an eddy can be overhead at t = 0.
    margin = 2.0 * _p("eddy_aspect_ns") * _p("eddy_size_ew") * 1e3 / _p("eddy_translation")
    n_max = int(np.ceil((days * DAY_S + 2 * margin) / lo)) + 1
    times = -margin + np.cumsum(rng.uniform(lo, hi, n_max))
    times = times[times <= days * DAY_S + margin]
    offset = rng.normal(0.0, _p("eddy_offset_std"), n_max)[: times.size]
    swirl = _p("eddy_speed") * rng.uniform(0.5, 1.5, n_max)[: times.size]
    return np.column_stack([times, offset, swirl])


def _draw_deep_events(rng, days):
    mean_gap = _p("deep_event_interval") * DAY_S
    n_max = int(np.ceil(days * DAY_S / mean_gap * 3)) + 10
    starts = -_p("deep_event_duration_max") * DAY_S + np.cumsum(rng.exponential(mean_gap, n_max))
    dur = rng.uniform(_p("deep_event_duration_min"), _p("deep_event_duration_max"), n_max) * DAY_S
    speed = rng.uniform(_p("deep_flow_min"), _p("deep_flow_max"), n_max)
    keep = starts <= days * DAY_S
    return np.column_stack([starts[keep], dur[keep], speed[keep]])


def _deep_envelope(t_s, events):
    """Envelope ``sin^2(pi (t - start) / duration)`` per event (events do not add above 1)."""
    w = np.zeros(t_s.size)
    v = np.zeros(t_s.size)
    for start, dur, speed in events:
        s = (t_s - start) / dur
        inside = (s > 0) & (s < 1)
        e = np.where(inside, np.sin(np.pi * s) ** 2, 0.0)
        take = e > w
        w = np.where(take, e, w)
        v = np.where(take, speed, v)
    return w, v


def draw_processes(days, dt, rng, start="2017-09-07T00:00:00") -> Processes:
    """Draw every random time series of one realisation (fixed draw order).

    Parameters
    ----------
    days : float, days
    dt : float, s
    rng : numpy.random.Generator
    start : str
        ISO start time (UTC); sets the annual phase and the wind season.
    """
    n = int(round(days * DAY_S / dt))
    t_s = np.arange(n) * dt
    t0 = np.datetime64(start, "D")
    start_doy = float((t0 - t0.astype("datetime64[Y]")).astype(int)) + 1.0
    month = int(str(t0)[5:7])
    transport, annual = _draw_transport(rng, t_s, days, start_doy)
    core, rate = _draw_meander(rng, t_s, days)
    h_wind = _p("wind_depth") * np.sqrt(np.pi) / 2.0     # ∫ wind_shape dz, m
    tau, u_w = _draw_wind(rng, t_s, days, month, h_wind)
    eddies = _draw_eddies(rng, days)
    deep = _draw_deep_events(rng, days)
    w, v = _deep_envelope(t_s, deep)
    return Processes(t_s, transport, core, rate, tau, u_w, annual, w, v, eddies, deep)


# ---------------------------------------------------------------- the section
def eddy_mean_along(z) -> np.ndarray:
    """Expected time-mean along-stream velocity of the eddies at the mooring, m/s.

    One passage at cross-stream distance ``X`` adds ``S e^(1/2) (X / a) exp(-X^2 / 2a^2)
    b sqrt(2 pi) / c`` (m/s · s); averaged over ``X ~ N(width_inshore, meander_std^2 +
    eddy_offset_std^2)`` (Gauss–Hermite), the mean swirl and the mean interval.
    """
    a = 0.5 * _p("eddy_size_ew")
    b_m = _p("eddy_aspect_ns") * a * 1e3
    nodes, weights = np.polynomial.hermite_e.hermegauss(64)
    x = _p("width_inshore") + np.hypot(_p("meander_std"), _p("eddy_offset_std")) * nodes
    mean_shape = np.sum(weights * (x / a) * np.exp(-0.5 * (x / a) ** 2)) / np.sqrt(2 * np.pi)
    per_passage = (_p("eddy_speed") * np.exp(0.5) * mean_shape * b_m * np.sqrt(2 * np.pi)
                   / _p("eddy_translation"))
    interval = 0.5 * (_p("eddy_interval_min") + _p("eddy_interval_max")) * DAY_S
    return per_passage / interval * eddy_shape(z)


def _core_amplitude(z) -> np.ndarray:
    """``V(z)``: core speed whose time mean at the mooring, with the eddies' mean, is
    :func:`mean_profile`, m/s.

    The core position is zero-mean Gaussian with std ``meander_std``; the expectation of the
    lateral shape over it is taken by Gauss–Hermite quadrature.
    """
    nodes, weights = np.polynomial.hermite_e.hermegauss(64)
    xc = _p("meander_std") * nodes
    dx = 0.0 - xc[None, :] + core_offset_km(z)[:, None]
    mean_g = lateral_shape(dx) @ weights / np.sqrt(2 * np.pi)
    return (mean_profile(z) - eddy_mean_along(z)) / mean_g


def jet(proc: Processes, x_km: float, z) -> tuple[np.ndarray, np.ndarray]:
    """Along- and cross-stream velocity of the meandering jet at ``x_km``, each (n_t, n_z)."""
    z = np.asarray(z, float)
    # the annual line is the baroclinic term's (seasonal_baroclinic), not the jet's
    a = (proc.transport_sv - annual_transport(proc.annual)) / _p("transport_mean")
    dx = x_km - proc.core_km[:, None] + core_offset_km(z)[None, :]
    u = a[:, None] * _core_amplitude(z)[None, :] * lateral_shape(dx)
    angle = -proc.core_rate / _p("meander_phase_speed")
    return u, u * angle[:, None]


def eddy_velocity(proc: Processes, x_km: float, z) -> tuple[np.ndarray, np.ndarray]:
    """Along- and cross-stream velocity of the frontal eddies at ``x_km``, each (n_t, n_z).

    Each eddy is a cyclonic elliptic Gaussian vortex, streamfunction
    ``psi = -S a e^(1/2) exp(-(X^2 / a^2 + Y^2 / b^2) / 2)`` (peak swirl ``S`` at ``X = a``),
    ``u_along = d psi / dX``, ``u_cross = -d psi / dY``; its centre sits on the inshore side of
    the core, ``x_c - width_inshore`` plus a scatter, and moves north at ``c``.
    """
    a = 0.5 * _p("eddy_size_ew") * 1e3
    b = _p("eddy_aspect_ns") * a
    c = _p("eddy_translation")
    ev = proc.eddies
    if ev.size == 0:
        zero = np.zeros((proc.t_s.size, np.size(z)))
        return zero, zero
    t_c = ev[:, 0]
    i_c = np.clip(np.searchsorted(proc.t_s, t_c), 0, proc.t_s.size - 1)
    x_e = (proc.core_km[i_c] - _p("width_inshore") + ev[:, 1]) * 1e3          # m, per eddy
    X = x_km * 1e3 - x_e[None, :]                                              # (1, n_e)
    Y = -c * (proc.t_s[:, None] - t_c[None, :])                                # mooring - centre
    psi = -ev[None, :, 2] * a * np.exp(0.5) * np.exp(-0.5 * (X ** 2 / a ** 2 + Y ** 2 / b ** 2))
    along = np.sum(-psi * X / a ** 2, axis=1)
    cross = np.sum(psi * Y / b ** 2, axis=1)
    shape = eddy_shape(z)[None, :]
    return along[:, None] * shape, cross[:, None] * shape


def seasonal_baroclinic(proc: Processes, x_km: float, z) -> np.ndarray:
    """Along-stream seasonal baroclinic term (n_t, n_z), m/s: summer minus winter 0.15 m/s."""
    lateral = np.exp(-0.5 * ((x_km - _p("baroclinic_offset")) / _p("width_offshore")) ** 2)
    amp = 0.5 * _p("baroclinic_surface_diff") * lateral
    return amp * proc.annual[:, None] * baroclinic_mode(z)[None, :]


def tides(rng, t_s, n_z) -> tuple[np.ndarray, np.ndarray]:
    """Barotropic rotary tides (the same at every depth), along and cross, each (n_t, n_z)."""
    along = np.zeros(t_s.size)
    cross = np.zeros(t_s.size)
    for period_h, amp in TIDES.values():
        w = 2 * np.pi / (period_h * 3600.0)
        ph = rng.uniform(0, 2 * np.pi)
        along += amp * np.cos(w * t_s + ph)
        cross += TIDAL_MINOR_RATIO * amp * np.sin(w * t_s + ph)
    return np.repeat(along[:, None], n_z, 1), np.repeat(cross[:, None], n_z, 1)


def turbulence(rng, n, dt, z, mean_speed, ti=None, corr_length=None):
    """Along- and cross-stream turbulence resolved by ``dt`` ensembles, shape (2, n, n_z).

    Spectrum per component: the §9.2 ``A f^(-5/3)`` level (TI) times the ensemble boxcar
    transfer ``sinc^2(f dt)`` on ``[1/3600 Hz, Nyquist)``, scaled by the mean speed per depth;
    depth correlation ``exp(-|dz| / L)``, the same at every frequency.
    """
    ti = _p("turbulence_ti") if ti is None else ti
    ell = _p("turbulence_corr_length") if corr_length is None else corr_length
    f = np.fft.rfftfreq(n, dt)
    df = 1.0 / (n * dt)
    band = (f >= TURBULENCE_BAND_HZ[0]) & (f > 0) & (f < 0.5 / dt)
    out = np.zeros((2, n, z.size))
    if not np.any(band) or ti == 0:
        return out
    sig = np.sqrt(turbulence_psd(f[band], 1.0, ti) * np.sinc(f[band] * dt) ** 2 * 2.0 * df)
    corr = np.exp(-np.abs(z[:, None] - z[None, :]) / ell) if ell > 0 else np.eye(z.size)
    chol = np.linalg.cholesky(corr + 1e-10 * np.eye(z.size))
    for comp in range(2):
        xi = (rng.standard_normal((band.sum(), z.size))
              + 1j * rng.standard_normal((band.sum(), z.size))) / np.sqrt(2.0)
        spec = np.zeros((f.size, z.size), complex)
        spec[band] = sig[:, None] * (xi @ chol.T)
        out[comp] = np.fft.irfft(spec * n / 2.0, n=n, axis=0) * mean_speed[None, :]
    return out


def deep_reversal(proc: Processes, along_so_far: np.ndarray, z) -> np.ndarray:
    """Along-stream term that turns the lower half toward ``-speed`` during deep events.

    ``u <- (1 - w) u - w S`` with ``w = envelope(t) * deep_shape(z)``: at full weight the flow
    there is southward at the event's speed ``S`` (≤ 0.30 m/s).
    """
    w = proc.deep_weight[:, None] * deep_shape(z)[None, :]
    return -w * (along_so_far + proc.deep_speed[:, None])


# ---------------------------------------------------------------- assembly
def resolved_parts(proc: Processes, x_km: float, z) -> dict:
    """The parts that vary across the section (jet, eddies, wind, baroclinic, deep) at ``x_km``.

    The wind-driven flow and the deep reversal are taken uniform across the section (choice).
    Returns a dict of ``(along, cross)`` pairs of (n_t, n_z) arrays, m/s.
    """
    z = np.asarray(z, float)
    zero = np.zeros((proc.t_s.size, z.size))
    parts = {"jet": jet(proc, x_km, z), "eddies": eddy_velocity(proc, x_km, z),
             "wind": (proc.wind_u[:, None] * wind_shape(z)[None, :], zero),
             "baroclinic": (seasonal_baroclinic(proc, x_km, z), zero)}
    along = sum(p[0] for p in parts.values())
    parts["deep"] = (deep_reversal(proc, along, z), zero)
    return parts


def section_snapshot(proc: Processes, t_index: int, x_km, z) -> tuple[np.ndarray, np.ndarray]:
    """Along- and cross-stream velocity across the section at one time, each (n_x, n_z), m/s.

    The resolved parts of :func:`resolved_parts` (no tides, no turbulence: those are the same
    across the section or point statistics).
    """
    rows = []
    for x in np.atleast_1d(np.asarray(x_km, float)):
        parts = resolved_parts(proc, float(x), z)
        rows.append((sum(p[0][t_index] for p in parts.values()),
                     sum(p[1][t_index] for p in parts.values())))
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])


def _check_args(days, dt, dz, zmax):
    if not (np.isfinite(days) and 0.1 <= days <= 3650):
        raise ValueError(f"days {days} must be within 0.1..3650")
    if not (np.isfinite(dt) and 1.0 <= dt <= 3600.0):
        raise ValueError(f"dt {dt} s must be within 1..3600 s")
    if not (np.isfinite(zmax) and 10.0 <= zmax <= 1000.0):
        raise ValueError(f"zmax {zmax} m must be within 10..1000 m")
    if not (np.isfinite(dz) and 0.5 <= dz <= zmax):
        raise ValueError(f"dz {dz} m must be within 0.5..{zmax} m")


def section_components(days=30.0, dt=600.0, dz=5.0, seed=0, zmax=325.0,
                       start="2017-09-07T00:00:00", x_km=0.0, turbulence_ti=None,
                       turbulence_corr_length=None) -> dict:
    """The section at cross-stream position ``x_km`` split into its parts (m/s).

    Parameters
    ----------
    days : float, days
    dt : float, s
    dz : float, m
        Bins at ``0, dz, ..., zmax``.
    seed : int
    zmax : float, m
    start : str
        ISO start time (UTC): annual phase and wind season.
    x_km : float, km
        Cross-stream position, positive offshore; the mooring is at 0.
    turbulence_ti, turbulence_corr_length : float, optional
        Override :data:`PARAMETERS` (``turbulence_ti = 0`` switches turbulence off).

    Returns
    -------
    dict
        ``t_s`` (n_t,), ``z`` (n_z,), ``processes`` (:class:`Processes`) and for each part
        ``jet``, ``eddies``, ``wind``, ``baroclinic``, ``deep``, ``tide``, ``turbulence`` a pair
        ``(along, cross)`` of (n_t, n_z) arrays.
    """
    _check_args(days, dt, dz, zmax)
    rng = np.random.default_rng(seed)
    z = np.arange(0.0, zmax + dz / 2, dz)
    proc = draw_processes(days, dt, rng, start)
    n = proc.t_s.size
    parts = resolved_parts(proc, x_km, z)
    parts["tide"] = tides(rng, proc.t_s, z.size)
    turb = turbulence(rng, n, dt, z, mean_profile(z), turbulence_ti, turbulence_corr_length)
    parts["turbulence"] = (turb[0], turb[1])
    return {"t_s": proc.t_s, "z": z, "processes": proc, **parts}


PART_NAMES = ("jet", "eddies", "wind", "baroclinic", "deep", "tide", "turbulence")


def florida_current_section(days=30.0, dt=600.0, dz=5.0, seed=0, zmax=325.0,
                            start="2017-09-07T00:00:00", turbulence_ti=None,
                            turbulence_corr_length=None) -> CurrentField:
    """The synthetic Florida Current at the mooring (module docstring for the physics).

    Parameters
    ----------
    days : float, days
        Record length; ``round(days * 86400 / dt)`` samples.
    dt : float, s
        Ensemble interval (600 s: 10-minute ensembles).
    dz : float, m
        Bin size; bins at ``0, dz, ..., zmax``.
    seed : int
        Seed of the one random generator; same seed, same field.
    zmax : float, m
        Deepest bin.
    start : str
        ISO time of the first sample (UTC); sets the annual phase and the wind season.
    turbulence_ti, turbulence_corr_length : float, optional
        Override the turbulence intensity and its depth correlation length (m).

    Returns
    -------
    CurrentField
        ``speed``, ``east``, ``north`` (m/s).
    """
    comp = section_components(days, dt, dz, seed, zmax, start, 0.0, turbulence_ti,
                              turbulence_corr_length)
    along = sum(comp[k][0] for k in PART_NAMES)
    cross = sum(comp[k][1] for k in PART_NAMES)
    th = np.radians(_p("mean_heading"))
    # Heading clockwise from north: along = (sin th, cos th), cross (offshore, to starboard) =
    # (cos th, -sin th) in (east, north).
    east = along * np.sin(th) + cross * np.cos(th)
    north = along * np.cos(th) - cross * np.sin(th)
    times = (np.datetime64(start, "ns")
             + (comp["t_s"] * 1e9).astype("int64").astype("timedelta64[ns]"))
    args = (f"days={days}, dt={dt}, dz={dz}, seed={seed}, zmax={zmax}, start={start!r}"
            + (f", turbulence_ti={turbulence_ti}" if turbulence_ti is not None else "")
            + (f", turbulence_corr_length={turbulence_corr_length}"
               if turbulence_corr_length is not None else ""))
    attrs = {"title": "synthetic Florida Current section at the mooring",
             "source": f"mcttool.ocean.florida_current.florida_current_section({args})",
             "kind": "section", "seed": int(seed), "start": str(start),
             "site_latitude": SITE_LATITUDE_DEG, "site_longitude": SITE_LONGITUDE_DEG}
    return CurrentField.from_arrays(times, comp["z"], np.hypot(east, north), east, north,
                                    attrs=attrs)
