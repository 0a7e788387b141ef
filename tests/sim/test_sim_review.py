"""Faults found in a review of the closed-loop layer, each pinned by a case that failed before
its fix: a NaN sample read as a fine one by the run's figures, a depth floor that rose with the
sea, and estimator counts carried from one run into the next by a shared controller."""

import warnings
from types import SimpleNamespace

import control
import numpy as np
import pytest
import xarray as xr

from mcttool.sim.metrics import DEPTH_BAND_M, energy_metrics, safety_metrics
from mcttool.sim.response import depth_floor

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


# H_s 0.8 m: the 40 m run rose past the band's 35 m; H_s 2.0 m (another seed's luck): the
# 40 m run held. The floor of the 2 m sea must not be shallower than that of the 0.8 m sea.
NOISY = {"hs_m": [0.0, 0.8, 2.0, 5.0], "depth_m": [40.0, 50.0, 75.0],
         "max_abs_roll_pitch_deg": [[1.0, 1.0, 1.0], [1.2, 1.1, 1.0], [1.5, 1.3, 1.1],
                                    [7.0, 5.0, 2.0]],
         "max_abs_euler_deg": [[1.0, 1.0, 1.0], [1.2, 1.1, 1.0], [1.5, 1.3, 1.1],
                               [7.0, 5.0, 2.0]],
         "min_depth_m": [[39.0, 49.0, 74.0], [34.0, 49.0, 74.0], [36.0, 48.0, 74.0],
                         [38.0, 47.0, 74.0]],
         "band_m": [35.0, 205.0]}


def test_the_depth_floor_never_rises_with_the_sea():
    assert depth_floor(0.0, NOISY) == 40.0
    assert depth_floor(0.5, NOISY) == 50.0        # rounded up to the 0.8 m row
    assert depth_floor(1.5, NOISY) == 50.0        # the 2 m row alone said 40 m
    assert depth_floor(2.0, NOISY) == 50.0
    assert depth_floor(4.0, NOISY) == 50.0        # the 5 m row: 50 m for pitch
    floors = [depth_floor(h, NOISY) for h in np.linspace(0.0, 6.0, 61)]
    assert np.all(np.diff(floors) >= 0.0)


def test_the_depth_floor_reads_a_table_whose_seas_are_out_of_order():
    order = [2, 0, 3, 1]
    shuffled = dict(NOISY, hs_m=[NOISY["hs_m"][i] for i in order],
                    **{k: [NOISY[k][i] for i in order]
                       for k in ("max_abs_roll_pitch_deg", "max_abs_euler_deg", "min_depth_m")})
    for hs in (0.0, 0.5, 0.8, 1.5, 2.0, 4.0, 5.0, 6.0):
        assert depth_floor(hs, shuffled) == depth_floor(hs, NOISY)


class _DropDepth:
    """The controller's sensors with the pressure depth lost on every third sample."""

    def __init__(self, sensors):
        self.sensors = sensors
        self.i = sensors.names.index("pressure_depth")

    def measure(self, x, k, rng):
        y = self.sensors.measure(x, k, rng)
        if k % 3 == 0:
            y[self.i] = np.nan
        return y


def test_a_controller_shared_by_two_runs_counts_each_runs_missing_readings_once():
    """A study's planners of one profile share one controller: the second run's estimator
    counts were the first run's plus its own (est_missing 14, then 28, for 14 each)."""
    from mcttool.control.linear_plant import LinearPlant, paper_like_model
    from mcttool.control.mpc import MPCSettings
    from mcttool.sim.controller import TrackingController, TrackingSettings
    from mcttool.sim.loop import FunctionEnvironment, LoopRun, ScheduleReference, run_loop

    m = paper_like_model(seed=0)
    ctrl = TrackingController(control.c2d(m.sys, TS, "zoh"),
                              MPCSettings(u_eq=tuple(m.u_eq), x_eq=tuple(m.x_eq)),
                              settings=TrackingSettings(frame_tau_s=0.0))
    plant = LinearPlant.from_model(m)
    start = SimpleNamespace(x_eq=m.x_eq, u_eq=m.u_eq)
    sensors = _DropDepth(ctrl.sensors)

    def run():
        return run_loop(plant, ctrl, m.x_eq, start, LoopRun(40 * TS),
                        FunctionEnvironment(lambda t: np.array([1.6, 0.0, 0.0])),
                        ScheduleReference(lambda t: np.full(np.shape(t), 50.0)),
                        sensors=sensors)

    first, second = run(), run()
    assert first.attrs["est_missing"] == 14          # samples 0, 3, ..., 39
    assert second.attrs["est_missing"] == 14
    np.testing.assert_array_equal(first["z_hat"].values, second["z_hat"].values)
