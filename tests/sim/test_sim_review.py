"""Faults found in a review of the closed-loop layer, each pinned by a case that failed before
its fix: a NaN sample read as a fine one by the run's figures."""

import warnings

import numpy as np
import pytest
import xarray as xr

from mcttool.sim.metrics import DEPTH_BAND_M, energy_metrics, safety_metrics

TS = 2.0


def _run(n=10, **series):
    """A run's dataset at the design depth, level and facing the current, with ``series``."""
    base = {"phi": np.zeros(n), "theta": np.zeros(n), "psi": np.full(n, np.pi),
            "z": np.full(n, 50.0), "z_ref": np.full(n, 50.0), "z_ref_shaped": np.full(n, 50.0),
            "P_gen": np.full(n, 360e3), "P_pump": np.zeros(n),
            "cable_tension": np.full(n, 6.0e5)}
    base.update(series)
    return xr.Dataset({k: ("time", np.asarray(v, dtype=float)) for k, v in base.items()},
                      coords={"time": TS * np.arange(n)},
                      attrs={"psi_eq": np.pi, "Ts": TS, "wall_s": 1.0})


def test_the_energies_of_a_run_with_a_missing_power_sample_are_nan_not_the_rest_summed():
    # 10 samples of 2 s at 360 kW: 2 kWh; 36 kW of pumping over 2 samples: 0.04 kWh
    pump = np.zeros(10)
    pump[3:5] = 36e3
    m = energy_metrics(_run(P_pump=pump))
    assert m["generated_kwh"] == pytest.approx(2.0)
    assert m["pump_kwh"] == pytest.approx(0.04)
    assert m["energy_kwh"] == pytest.approx(1.96)
    gen = np.full(10, 360e3)
    gen[-1] = np.nan                    # xarray's sum skipped it: 1.8 kWh, a finite figure
    m = energy_metrics(_run(P_gen=gen))
    assert np.isnan(m["generated_kwh"]) and np.isnan(m["energy_kwh"])
    pump[4] = np.nan
    m = energy_metrics(_run(P_pump=pump))
    assert np.isnan(m["pump_kwh"]) and np.isnan(m["energy_kwh"])
    assert m["generated_kwh"] == pytest.approx(2.0)


def test_a_missing_depth_makes_the_time_outside_the_band_nan_not_inside():
    lo, hi = DEPTH_BAND_M
    z = np.full(10, 100.0)
    z[[1, 2, 7]] = [lo - 0.5, lo - 2.0, hi + 1.0]
    assert safety_metrics(_run(z=z))["time_outside_band_s"] == pytest.approx(3 * TS)
    z[5] = np.nan                       # NaN compares False with both bounds: it read as inside
    assert np.isnan(safety_metrics(_run(z=z))["time_outside_band_s"])


def test_a_tension_missing_at_one_sample_makes_the_maximum_nan():
    tension = np.full(10, 6.0e5)
    tension[4] = 8.25e5
    assert safety_metrics(_run(cable_tension=tension))["max_cable_tension_kN"] == \
        pytest.approx(825.0)
    tension[6] = np.nan                 # nanmax gave 825 kN from the samples left
    assert np.isnan(safety_metrics(_run(cable_tension=tension))["max_cable_tension_kN"])
    # a plant without a cable records none: NaN, without numpy's all-NaN warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        none = safety_metrics(_run(cable_tension=np.full(10, np.nan)))
    assert np.isnan(none["max_cable_tension_kN"])
