"""Ocean environment: the current field, ADCP readers and QC, a synthetic Gulf Stream, a GP.

Modules
-------
field         :class:`CurrentField` (xarray time x depth, m/s, depth positive down)
synthetic     :func:`synthetic_gulf_stream`, the site statistics it is built from (separable)
florida_current  :func:`~mcttool.ocean.florida_current.florida_current_section`, a meandering
              section with eddies, wind, baroclinic mode, deep reversals, depth-decorrelated
              turbulence
default_data  :func:`load_default_field` (shipped 30-day fields, low and high shear)
readers       CF NetCDF, CSV (long/wide), RDI WinADCP .mat, MHKiT/dolfyn ADCP datasets
qc            ADCP quality control with a per-rule report and the reference fill rule
gp            :class:`~mcttool.ocean.gp.SpatioTemporalGP` and its ``Forecast``
plots         profile, time-depth map, forecast with bands
cli           ``mcttool ocean synth | qc | fit | forecast``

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
