"""The shipped default current fields (``mcttool/data/ocean/``).

Two kinds, never edited by hand:

* **section** (``"summer"``, ``"winter"``): the Florida Current section at the mooring,
  :func:`mcttool.ocean.florida_current.florida_current_section`, 56 days each, days 0–40 for
  training and days 40–56 held out (stated in the files' ``train_days`` / ``held_out_days``
  attributes). The two differ by season, which sets the wind-stress periods (10/15 days in
  summer, 5/40 days in winter) and the phase of the annual cycle, which reaches the field as
  the sign of the seasonal baroclinic mode only (the jet follows the transport without its
  annual line): summer starts 2015-07-01 (its held-out days contain the planning paper's
  week, Aug 10–16, 2015), winter 2017-12-01 (the annual transport minimum is in January).
  Stored as ``east``/``north`` only (the reader recomputes ``speed``), int16 at 1 mm/s, zlib 9.
  Written by :func:`write_section_defaults` (``mcttool ocean synth --kind section
  --write-default``); each file's ``regenerate_with`` attribute is the single command line that
  writes the same content.
* **separable** (``"low"``, ``"high"``): one exponential profile times one time series,
  :func:`mcttool.ocean.synthetic.synthetic_gulf_stream`, 30 days, kept for comparison and
  for the study until it moves to the section fields (``mcttool ocean synth --write-default``).

All fields: 10-minute steps, 5 m bins (section 0–325 m, the seabed; separable 0–400 m).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import SHEAR_PROFILES, synthetic_gulf_stream

DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "ocean"
DEFAULT_DAYS = 30.0
DEFAULT_DT_S = 600.0
DEFAULT_DZ_M = 5.0
DEFAULT_SEEDS = {"low": 20170907, "high": 20170908}
STORAGE_RESOLUTION_M_S = 0.001

SECTION_DAYS = 56.0
SECTION_ZMAX_M = 325.0
SECTION_TRAIN_DAYS = (0.0, 40.0)
SECTION_HELD_OUT_DAYS = (40.0, 56.0)
SECTION_DEFAULTS = {"summer": {"seed": 20150701, "start": "2015-07-01T00:00:00"},
                    "winter": {"seed": 20171201, "start": "2017-12-01T00:00:00"}}
DEFAULT_NAMES = tuple(SECTION_DEFAULTS) + tuple(SHEAR_PROFILES)


def default_path(name: str = "low") -> Path:
    """Path of the shipped default field ``name`` (see :data:`DEFAULT_NAMES`)."""
    if name in SECTION_DEFAULTS:
        return DATA_DIR / f"florida_current_{name}.nc"
    if name in SHEAR_PROFILES:
        return DATA_DIR / f"gulf_stream_{name}_shear.nc"
    raise ValueError(f"default field {name!r} must be one of {list(DEFAULT_NAMES)}")


def load_default_field(name: str = "low", shear: str | None = None) -> CurrentField:
    """Read a shipped default field.

    Parameters
    ----------
    name : {"summer", "winter", "low", "high"}
        ``summer``/``winter``: 56-day Florida Current sections (8064 times x 66 depths,
        0..325 m); ``low``/``high``: the 30-day separable fields (4320 x 81, 0..400 m).
    shear : str, optional
        Former name of ``name`` (``load_default_field(shear="low")``).

    Returns
    -------
    CurrentField
        ``speed``, ``east``, ``north`` in m/s.
    """
    name = shear if shear is not None else name
    path = default_path(name)
    if not path.exists():
        kind = "--kind section " if name in SECTION_DEFAULTS else ""
        raise FileNotFoundError(f"{path} is missing; regenerate it with "
                                f"`mcttool ocean synth {kind}--write-default`")
    return CurrentField.from_netcdf(path)


def write_default_fields(out_dir: Path | None = None) -> list[Path]:
    """Regenerate the separable defaults from :func:`synthetic_gulf_stream`; returns the paths."""
    paths = []
    for shear, seed in DEFAULT_SEEDS.items():
        field = synthetic_gulf_stream(DEFAULT_DAYS, DEFAULT_DT_S, DEFAULT_DZ_M, shear, seed)
        path = default_path(shear) if out_dir is None else Path(out_dir) / default_path(shear).name
        field.ds.attrs["regenerate_with"] = "mcttool ocean synth --write-default"
        paths.append(field.to_netcdf(path, complevel=9,
                                     speed_resolution=STORAGE_RESOLUTION_M_S))
    return paths


def write_velocity_only(field: CurrentField, path) -> Path:
    """Write ``east``/``north`` (int16 at 1 mm/s, zlib 9) without ``speed``; returns the path.

    The reader recomputes the speed, so the file is a third smaller; the speed read back is
    within ``sqrt(2) / 2`` mm/s of the original.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = field.ds[["east", "north"]]
    enc = {v: {"zlib": True, "complevel": 9, "shuffle": True, "dtype": "int16",
               "scale_factor": STORAGE_RESOLUTION_M_S, "_FillValue": np.int16(-32768)}
           for v in ("east", "north")}
    enc["time"] = {"units": "seconds since 1970-01-01 00:00:00", "dtype": "int64"}
    ds.to_netcdf(path, engine="netcdf4", encoding=enc)
    return path


def section_command_line(name: str, out: str | None = None) -> str:
    """The ``mcttool ocean synth`` command that writes the content of section default ``name``."""
    spec = SECTION_DEFAULTS[name]
    return (f"mcttool ocean synth --kind section --days {SECTION_DAYS:g} --dt {DEFAULT_DT_S:g} "
            f"--dz {DEFAULT_DZ_M:g} --zmax {SECTION_ZMAX_M:g} --seed {spec['seed']} "
            f"--start {spec['start']} --out {out or default_path(name).name}")


def section_default_field(name: str) -> CurrentField:
    """Generate section default ``name`` with its train/held-out attributes (not written)."""
    from mcttool.ocean.florida_current import PARAMETERS, florida_current_section
    spec = SECTION_DEFAULTS[name]
    field = florida_current_section(SECTION_DAYS, DEFAULT_DT_S, DEFAULT_DZ_M, spec["seed"],
                                    zmax=SECTION_ZMAX_M, start=spec["start"])
    t0 = np.datetime64(spec["start"], "s")

    def stamp(day):
        return str(t0 + np.timedelta64(int(round(day * 86400)), "s"))

    field.ds.attrs.update({
        "title": f"synthetic Florida Current section at the mooring, {name}",
        "default_name": name,
        "train_days": list(SECTION_TRAIN_DAYS),
        "held_out_days": list(SECTION_HELD_OUT_DAYS),
        "train_period_utc": f"{stamp(SECTION_TRAIN_DAYS[0])} .. {stamp(SECTION_TRAIN_DAYS[1])}",
        "held_out_period_utc": (f"{stamp(SECTION_HELD_OUT_DAYS[0])} .. "
                                f"{stamp(SECTION_HELD_OUT_DAYS[1])}"),
        "regenerate_with": section_command_line(name),
        "florida_current_parameters": json.dumps(PARAMETERS),
    })
    return field


def write_section_defaults(out_dir: Path | None = None) -> list[Path]:
    """Regenerate the section defaults (``summer``, ``winter``); returns the paths."""
    paths = []
    for name in SECTION_DEFAULTS:
        path = default_path(name) if out_dir is None else Path(out_dir) / default_path(name).name
        paths.append(write_velocity_only(section_default_field(name), path))
    return paths
