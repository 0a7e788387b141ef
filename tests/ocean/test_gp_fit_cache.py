"""The GP's hyperparameter search reused from the per-machine cache: the same fit as a new
search, a new search whenever anything it depends on changes, and a broken file searched
again."""

import numpy as np
import pytest

from mcttool.ocean import CurrentField, synthetic_gulf_stream
from mcttool.ocean.gp import SpatioTemporalGP

SETTINGS = dict(window_days=1, max_iter=8, fit_cache=True)


@pytest.fixture(scope="module")
def field():
    return synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=5)     # 96 x 9


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MCTTOOL_CACHE", str(tmp_path))
    return tmp_path / "gp"


def test_a_reused_search_is_the_search(field, cache):
    first = SpatioTemporalGP(**SETTINGS).fit(field)
    assert first.fit_info["cache"] == "stored" and first.fit_info["iterations"] > 0
    files = list(cache.glob("fit_*.json"))
    assert len(files) == 1
    again = SpatioTemporalGP(**SETTINGS).fit(field)
    assert again.fit_info["cache"] == "reused"
    np.testing.assert_array_equal(again.log_theta, first.log_theta)
    for key in ("nll", "iterations", "status", "n_obs"):
        assert again.fit_info[key] == first.fit_info[key]
    a = first.forecast(t0_s=86400.0, horizon_s=6 * 3600.0, depths=field.depths[:3])
    b = again.forecast(t0_s=86400.0, horizon_s=6 * 3600.0, depths=field.depths[:3])
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.std, b.std)
    fresh = SpatioTemporalGP(**{**SETTINGS, "fit_cache": False}).fit(field)
    assert fresh.fit_info["cache"] == "off"
    np.testing.assert_array_equal(fresh.log_theta, first.log_theta)
    assert list(cache.glob("fit_*.json")) == files


def test_other_data_or_settings_search_again(field, cache):
    SpatioTemporalGP(**SETTINGS).fit(field)
    ds = field.ds.copy(deep=True)
    ds["speed"][10, 3] = ds["speed"][10, 3] + 0.01                  # one cell of 864
    for gp, changed in ((SpatioTemporalGP(**SETTINGS), CurrentField(ds)),
                        (SpatioTemporalGP(**{**SETTINGS, "ftol": 1e-6}), field),
                        (SpatioTemporalGP(**{**SETTINGS, "kernel": "two_scale"}), field)):
        assert gp.fit(changed).fit_info["cache"] == "stored"
    assert len(list(cache.glob("fit_*.json"))) == 4


def test_a_broken_cache_file_is_searched_again(field, cache):
    first = SpatioTemporalGP(**SETTINGS).fit(field)
    (path,) = cache.glob("fit_*.json")
    for text in ("{not json", '{"log_theta": [1.0], "nll": 0, "status": "", "iterations": 1}',
                 '{"log_theta": "x"}'):
        path.write_text(text)
        gp = SpatioTemporalGP(**SETTINGS).fit(field)
        assert gp.fit_info["cache"] == "stored"
        np.testing.assert_array_equal(gp.log_theta, first.log_theta)


def test_the_planners_gp_reuses_its_search_unless_told_not_to(cache):
    """The registered ``gp`` forecaster (the study's, the trainer's) stores its search once and
    reuses it; ``[options.gp] fit_cache = false`` searches afresh and stores nothing."""
    from mcttool import registry
    from mcttool.planning.problem import SpeedField

    t = np.arange(0.0, 3 * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 251.0, 25.0)
    rng = np.random.default_rng(6)
    v = (1.9 - 0.004 * z)[None, :] * (1 + 0.1 * np.sin(2 * np.pi * t / 86400.0))[:, None]
    f = SpeedField(t, z, v + 0.03 * rng.standard_normal(v.shape), name="shear")
    make = registry.FORECASTERS.get("gp")
    states = [make(f, day=2).inner.gp.fit_info["cache"] for _ in range(2)]
    assert states == ["stored", "reused"]
    off = make(f, day=2, fit_cache=False).inner.gp
    assert off.fit_info["cache"] == "off" and len(list(cache.glob("fit_*.json"))) == 1
