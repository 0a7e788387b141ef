"""The shipped default current fields (``mcttool/data/ocean/``).

The files are written by ``mcttool ocean synth --write-default`` (see :func:`write_default_fields`)
and never edited by hand: 30 days, 10-minute steps, 5 m bins from 0 to 400 m, one file per shear
variant, velocities stored as int16 at 1 mm/s resolution in compressed NetCDF-4.
"""

from __future__ import annotations

from pathlib import Path

from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import SHEAR_PROFILES, synthetic_gulf_stream

DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "ocean"
DEFAULT_DAYS = 30.0
DEFAULT_DT_S = 600.0
DEFAULT_DZ_M = 5.0
DEFAULT_SEEDS = {"low": 20170907, "high": 20170908}
STORAGE_RESOLUTION_M_S = 0.001


def default_path(shear: str = "low") -> Path:
    """Path of the shipped default field for ``shear`` ("low" or "high")."""
    if shear not in SHEAR_PROFILES:
        raise ValueError(f"shear {shear!r} must be one of {sorted(SHEAR_PROFILES)}")
    return DATA_DIR / f"gulf_stream_{shear}_shear.nc"


def load_default_field(shear: str = "low") -> CurrentField:
    """Read the shipped 30-day synthetic Gulf Stream field.

    Parameters
    ----------
    shear : {"low", "high"}

    Returns
    -------
    CurrentField
        4320 times x 81 depths (0..400 m), ``speed``, ``east``, ``north`` in m/s.
    """
    path = default_path(shear)
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing; regenerate it with "
                                "`mcttool ocean synth --write-default`")
    return CurrentField.from_netcdf(path)


def write_default_fields(out_dir: Path | None = None) -> list[Path]:
    """Regenerate both shipped defaults from :func:`synthetic_gulf_stream`; returns the paths."""
    paths = []
    for shear, seed in DEFAULT_SEEDS.items():
        field = synthetic_gulf_stream(DEFAULT_DAYS, DEFAULT_DT_S, DEFAULT_DZ_M, shear, seed)
        path = default_path(shear) if out_dir is None else Path(out_dir) / default_path(shear).name
        field.ds.attrs["regenerate_with"] = "mcttool ocean synth --write-default"
        paths.append(field.to_netcdf(path, complevel=9,
                                     speed_resolution=STORAGE_RESOLUTION_M_S))
    return paths
