"""Ocean environment: the current field, ADCP readers and QC, a synthetic Gulf Stream, a GP.

Modules
-------
* ``field``: :class:`CurrentField` (xarray time x depth, m/s, depth positive down);
* ``synthetic``: :func:`synthetic_gulf_stream`, the separable field and the site statistics it
  is built from;
* ``florida_current``: :func:`~mcttool.ocean.florida_current.florida_current_section`, a
  meandering section with eddies, wind, baroclinic mode, deep reversals, depth-decorrelated
  turbulence;
* ``default_data``: :func:`load_default_field` (the shipped fields: the ``summer``/``winter``
  sections and the ``low``/``high`` separable fields);
* ``describe``: what a field offers a depth planner (``mcttool ocean describe``);
* ``instruments``, ``readers``: instrument-aware ingest (RDI, Nortek, NOAA, WinADCP .mat, CSV,
  CF NetCDF) on dolfyn/MHKiT;
* ``qc``: ADCP quality control with presets and a per-rule report;
* ``coverage``: what a record must cover for a study or a GP;
* ``gp``, ``gp_components``: :class:`~mcttool.ocean.gp.SpatioTemporalGP` of the speed, and one
  per velocity component;
* ``cli``: ``mcttool ocean synth | describe | qc | fit | forecast``.

Example
-------
>>> from mcttool.ocean import load_default_field                      # doctest: +SKIP
>>> from mcttool.ocean.gp import SpatioTemporalGP                     # doctest: +SKIP
>>> field = load_default_field("low")                                 # doctest: +SKIP
>>> gp = SpatioTemporalGP().fit(field.sel_time(0, 20 * 86400))         # doctest: +SKIP
>>> fc = gp.forecast(25 * 86400, 86400, field.depths, observed=field)  # doctest: +SKIP
>>> fc.mean.shape  # (145, 81): t0 and 144 ten-minute steps         # doctest: +SKIP
"""

from mcttool.ocean.default_data import load_default_field
from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import synthetic_gulf_stream

__all__ = ["CurrentField", "load_default_field", "synthetic_gulf_stream"]
