"""The response table's depth floor for the planners, and the shipped table's layout."""

import numpy as np
import pytest

from mcttool.sim.response import depth_floor, load_response_table

TABLE = {"hs_m": [0.0, 2.0, 5.0], "depth_m": [40.0, 50.0, 75.0],
         "max_abs_euler_deg": [[1.0, 1.0, 1.0], [7.0, 5.0, 2.0], [9.0, 8.0, 6.5]],
         "min_depth_m": [[39.0, 49.0, 74.0], [38.0, 48.0, 74.0], [30.0, 45.0, 73.0]],
         "band_m": [35.0, 205.0]}


@pytest.mark.parametrize("hs, floor", [(0.0, 40.0), (0.5, 50.0), (2.0, 50.0), (3.0, 75.0),
                                       (5.0, 75.0), (8.0, 75.0)])
def test_floor_is_the_shallowest_depth_held_in_the_next_higher_sea(hs, floor):
    assert depth_floor(hs, TABLE) == floor


def test_floor_rejects_bad_wave_height():
    with pytest.raises(ValueError, match="H_s = -1 m is outside"):
        depth_floor(-1, TABLE)


def test_planner_reference_lowers_targets_to_the_floor():
    from mcttool.planning.problem import PlanningSettings
    from mcttool.sim.loop import PlannerReference

    settings = PlanningSettings()

    class Shallowest:
        def plan(self, t, depth, forecast):
            return float(settings.depths[0])

    class Forecaster:
        def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
            from mcttool.planning.forecast import Forecast
            n = int(round(horizon_s / dt_s))
            return Forecast(times_s=t0_s + dt_s * np.arange(1, n + 1), depths=np.asarray(depths),
                            mean=np.full((n, len(depths)), 1.5), std=np.full((n, len(depths)), 0.1))

    ref = PlannerReference(Shallowest(), Forecaster(), settings, 1, 50.0,
                           depth_floor=lambda t: 62.0)
    ref.update(0, 0.0, 50.0)
    assert ref.now(0.0) == float(settings.depths[settings.depths >= 62.0][0])
    assert ref.record()["plan_floor_m"][1].tolist() == [62.0]


def test_shipped_table_layout():
    t = load_response_table()
    shape = (len(t["hs_m"]), len(t["depth_m"]))
    for key in ("max_abs_euler_deg", "min_depth_m", "max_cable_tension_kN"):
        assert np.shape(t[key]) == shape
    assert depth_floor(0.0, t) in t["depth_m"]
