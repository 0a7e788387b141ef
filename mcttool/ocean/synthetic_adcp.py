"""A synthetic moored ADCP record in dolfyn's layout, written with dolfyn's own writer.

No public instrument file covers the turbine's 40-200 m depth range, so the gallery example and
tests use this: an up-looking RDI-type Workhorse Long Ranger moored on the seabed, sampling a
seeded :func:`~mcttool.ocean.synthetic.synthetic_gulf_stream` along its beams, with the
artefacts real records carry, each planted where the QC rules should find it:

* the first ``n_in_air`` ensembles are taken on deck (depth sensor 0 m, velocities noise);
* bins within the side-lobe layer ``D (1 - cos 20°)`` of the surface and above it read
  surface-contaminated velocities (a choice: +-2 m/s uniform noise);
* the echo amplitude jumps at the surface bin;
* ``n_spikes`` single-cell spikes of +1.5 m/s, and cells with only two correlating beams.

The velocities are in earth coordinates (``coord_sys = "earth"``, directions E, N, U, err),
correlation in RDI counts, echo in counts, as dolfyn reads an RDI file recorded in earth
coordinates.

The current comes from ``synthetic_gulf_stream(seed=seed)``'s own generator and the instrument's
errors from the seed's :data:`~mcttool.random_streams.ADCP_ERRORS` stream: the two are
independent processes, and a generator seeded alike would make the side-lobe noise the
current's meander phases again.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from mcttool.ocean.synthetic import synthetic_gulf_stream
from mcttool.random_streams import ADCP_ERRORS, stream_rng

BEAM_ANGLE_DEG = 20.0          # RDI Workhorse Long Ranger (75 kHz) beam angle
GOOD_CORRELATION = 120.0       # counts, well above the 64-count threshold
POOR_CORRELATION = 30.0        # counts, below it
ECHO_COUNTS = 60.0             # counts, the water-column echo
SURFACE_ECHO_RISE = 60.0       # counts at the surface bin (the surface is a strong reflector)


def _beam_profile(field, depth_m: float, rng_m: np.ndarray, t_s: np.ndarray):
    """East/north of ``field`` at the bin depths ``depth_m - rng_m`` (NaN above the surface)."""
    z = depth_m - rng_m
    inside = (z >= field.depths[0]) & (z <= field.depths[-1])
    east = np.full((t_s.size, rng_m.size), np.nan)
    north = np.full_like(east, np.nan)
    tt, zz = np.meshgrid(t_s, z[inside], indexing="ij")
    east[:, inside] = field.speed_at(tt, zz, var="east")
    north[:, inside] = field.speed_at(tt, zz, var="north")
    return east, north


def synthetic_adcp_dataset(days: float = 2.5, dt_s: float = 600.0, depth_m: float = 232.0,
                           cell_m: float = 4.0, blank_m: float = 2.0, n_in_air: int = 3,
                           n_spikes: int = 20, seed: int = 0,
                           latlon: tuple = (26.094, -79.800)) -> xr.Dataset:
    """The record as a dolfyn-layout ``xarray.Dataset`` (see the module docstring).

    Parameters
    ----------
    days : float, days
    dt_s : float, s
        Ensemble interval.
    depth_m : float, m
        Transducer depth while moored.
    cell_m, blank_m : float, m
        Bin size and blanking distance; bin ``k`` is centred ``blank + (k + 1/2) cell`` from
        the transducer.
    n_in_air, n_spikes : int
    seed : int
        >= 0: the current's seed, and through its ADCP_ERRORS stream the instrument errors'.
    latlon : (float, float), degrees
        Mooring position (default the paper's site, fact sheet §9.5).
    """
    rng = stream_rng(seed, ADCP_ERRORS)    # not the current's draws (module docstring)
    field = synthetic_gulf_stream(days=days + dt_s / 86400.0, dt=dt_s, dz=cell_m,
                                  zmax=depth_m, seed=seed)
    n_t = int(round(days * 86400.0 / dt_s))
    t_s = np.arange(n_t) * dt_s
    n_bins = int((depth_m + 6 * cell_m - blank_m) // cell_m)
    r = blank_m + (np.arange(n_bins) + 0.5) * cell_m
    east, north = _beam_profile(field, depth_m, r, t_s)
    z = depth_m - r
    contaminated = z < depth_m * (1 - np.cos(np.radians(BEAM_ANGLE_DEG))) + cell_m
    for comp in (east, north):
        comp[:, contaminated] = rng.uniform(-2.0, 2.0, (n_t, int(contaminated.sum())))
    depth = np.full(n_t, depth_m) + 0.05 * rng.standard_normal(n_t)
    depth[:n_in_air] = 0.0
    east[:n_in_air] = rng.uniform(-0.5, 0.5, (n_in_air, n_bins))
    north[:n_in_air] = rng.uniform(-0.5, 0.5, (n_in_air, n_bins))
    good = ~contaminated
    cells = np.argwhere(np.ones((n_t - n_in_air, int(good.sum())), bool))
    pick = cells[rng.choice(cells.shape[0], n_spikes, replace=False)]
    rows, cols = pick[:, 0] + n_in_air, np.flatnonzero(good)[pick[:, 1]]
    north[rows, cols] += 1.5
    corr = np.full((4, n_bins, n_t), GOOD_CORRELATION)
    low = rng.random((n_t, n_bins)) < 0.005
    corr[:2, low.T] = POOR_CORRELATION
    amp = np.full((4, n_bins, n_t), ECHO_COUNTS)
    amp[:, int(np.argmin(np.abs(z))):, :] += SURFACE_ECHO_RISE
    vel = np.stack([east, north, 0.01 * rng.standard_normal(east.shape),
                    0.02 * rng.standard_normal(east.shape)]).transpose(0, 2, 1)
    times = np.datetime64("2017-09-07T00:00:00", "ns") + (t_s * 1e9).astype("int64").astype(
        "timedelta64[ns]")
    return xr.Dataset(
        {"vel": (("dir", "range", "time"), vel.astype(np.float32), {"units": "m s-1"}),
         "depth": (("time",), depth.astype(np.float32), {"units": "m"}),
         "corr": (("beam", "range", "time"), corr.astype(np.float32), {"units": "1"}),
         "amp": (("beam", "range", "time"), amp.astype(np.float32), {"units": "1"})},
        coords={"time": times, "range": ("range", r, {"units": "m"}),
                "dir": ["E", "N", "U", "err"], "beam": np.arange(1, 5, dtype=np.int32)},
        attrs={"inst_make": "TRDI", "inst_model": "Workhorse", "inst_type": "ADCP",
               "coord_sys": "earth", "orientation": "up", "beam_angle": BEAM_ANGLE_DEG,
               "cell_size": cell_m, "blank_dist": blank_m, "n_cells": n_bins,
               "fs": 1.0 / dt_s, "latlon": list(latlon), "rotate_vars": ["vel"],
               "source": "mcttool.ocean.synthetic_adcp (seed %d)" % seed})


def write_synthetic_adcp(path, **kwargs) -> Path:
    """Write :func:`synthetic_adcp_dataset` with ``mhkit.dolfyn.save``; returns the path."""
    from mcttool.ocean.instruments import import_dolfyn
    dolfyn = import_dolfyn()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    dolfyn.save(synthetic_adcp_dataset(**kwargs), str(path), compression=True)
    return path
