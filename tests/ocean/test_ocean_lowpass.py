"""The optional 1 h low-pass of the synthetic field (the paper's ADCP processing, §9.4)."""

import numpy as np

from mcttool.ocean.synthetic import running_mean, synthetic_gulf_stream


def test_running_mean_is_centred_and_exact():
    x = np.arange(20.0)[:, None] * np.ones((1, 2))
    r = running_mean(x, 3600.0, 600.0)                 # 6 samples
    assert r[8, 0] == np.mean(x[5:11, 0])               # centred window
    assert r[0, 0] == np.mean(x[0:3, 0])                # edges: the samples available
    np.testing.assert_array_equal(running_mean(x, 600.0, 600.0), x)


def test_one_hour_low_pass_removes_the_turbulence_but_keeps_the_mean():
    raw = synthetic_gulf_stream(days=4, shear="low", seed=3)
    smooth = synthetic_gulf_stream(days=4, shear="low", seed=3, lowpass_s=3600.0)
    s_raw = raw.ds["speed"].sel(depth=50.0).values
    s_smooth = smooth.ds["speed"].sel(depth=50.0).values
    # 10-minute jumps: ~0.3 m/s raw (turbulence band of the TI 37 % spectrum), < 0.1 filtered
    assert np.std(np.diff(s_raw)) > 0.2 > 0.1 > np.std(np.diff(s_smooth))
    assert abs(s_smooth.mean() - s_raw.mean()) < 0.05
    assert "lowpass_s=3600.0" in smooth.ds.attrs["source"]
    assert "lowpass_s" not in raw.ds.attrs["source"]
