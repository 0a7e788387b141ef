"""Ocean environment: the current field, ADCP readers and QC, a synthetic Gulf Stream, a GP.

Public names: :class:`CurrentField`, :func:`load_default_field`, :func:`synthetic_gulf_stream`;
the GP lives in :mod:`mcttool.ocean.gp` (``SpatioTemporalGP``, ``Forecast``).
"""

from mcttool.ocean.default_data import load_default_field
from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import synthetic_gulf_stream

__all__ = ["CurrentField", "load_default_field", "synthetic_gulf_stream"]
