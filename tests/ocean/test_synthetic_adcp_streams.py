"""The synthetic ADCP's instrument errors are independent of the current it samples.

The record samples :func:`mcttool.ocean.synthetic.synthetic_gulf_stream` of its ``seed``, which
draws the current from ``numpy.random.default_rng(seed)`` (the meanders' phases first). The
instrument's errors (side-lobe noise, depth-sensor noise, spikes, poor correlation) are
another physical process: drawn from a generator seeded alike, the side-lobe noise would be
the meander phases again, rescaled.
"""

import numpy as np
import pytest

from mcttool.ocean import synthetic_adcp as sa


@pytest.mark.parametrize("seed", [0, 2])
def test_side_lobe_noise_is_not_the_currents_meander_phases(seed):
    depth_m, cell_m = 120.0, 4.0
    ds = sa.synthetic_adcp_dataset(days=0.5, depth_m=depth_m, cell_m=cell_m, blank_m=2.0,
                                   n_spikes=5, seed=seed)
    z = depth_m - ds["range"].values
    contaminated = z < depth_m * (1 - np.cos(np.radians(sa.BEAM_ANGLE_DEG))) + cell_m
    east = ds["vel"].sel(dir="E").values.T                        # (time, range)
    n_in_air = 3                                                   # the default deck ensembles
    noise = east[n_in_air:, contaminated]
    assert noise.size > 100 and np.all(np.abs(noise) <= 2.0)
    # The side-lobe noise is uniform on +-2 m/s: its uniform variates, in drawing order (time
    # major), against the first variates of a generator seeded with the seed (the current's).
    u = (np.ravel(east[:, contaminated]) + 2.0) / 4.0
    current = np.random.default_rng(seed).random(u.size)
    same = np.abs(u - current) < 1e-6                             # float32 storage: ~6e-8
    # Independent variates agree to 1e-6 with probability 2e-6 each: none of ~200.
    assert int(same.sum()) == 0, int(same.sum())
