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
    for t in (load_response_table(), load_response_table(turbulence_ti=0.135)):
        shape = (len(t["hs_m"]), len(t["depth_m"]), len(t["current_m_s"]))
        for key in ("max_abs_euler_deg", "min_depth_m", "max_cable_tension_kN", "trim_failed"):
            assert np.shape(t[key]) == shape
        assert depth_floor(0.0, t) in t["depth_m"]
        assert depth_floor(0.0, t, speed=lambda z: 1.6) in t["depth_m"]


# one sea, three depths, speeds 1.6 / 2.0 / 2.4 m/s: 40 m holds up to 1.6 m/s, 50 m up to
# 2.0 m/s, no fill holds 40 m at 2.4 m/s (None)
SPEED_TABLE = {"hs_m": [0.0], "depth_m": [40.0, 50.0, 75.0], "current_m_s": [1.6, 2.0, 2.4],
               "max_abs_roll_pitch_deg": [[[1.0, 1.0, None], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]],
               "max_abs_euler_deg": [[[3.0, 3.0, None], [3.0, 3.0, 3.0], [3.0, 3.0, 3.0]]],
               "min_depth_m": [[[37.0, 31.0, None], [47.0, 44.0, 34.0], [72.0, 70.0, 69.0]]],
               "band_m": [35.0, 205.0]}


@pytest.mark.parametrize("speeds, floor", [
    ({40.0: 1.5, 50.0: 1.5, 75.0: 1.4}, 40.0),
    ({40.0: 1.7, 50.0: 1.6, 75.0: 1.5}, 50.0),     # 1.7 m/s at 40 m reads the 2.0 column
    ({40.0: 1.9, 50.0: 1.8, 75.0: 1.7}, 50.0),
    ({40.0: 2.3, 50.0: 2.2, 75.0: 2.0}, 75.0),     # 2.2 m/s at 50 m: the 2.4 column
    ({40.0: 2.6, 50.0: 2.5, 75.0: 2.5}, 75.0),     # above the table: no depth holds
    ({40.0: 2.6, 50.0: 1.9, 75.0: 1.8}, 50.0),     # faster than the table at 40 m only
])
def test_the_floor_reads_each_depth_at_its_current(speeds, floor):
    assert depth_floor(0.0, SPEED_TABLE, speed=speeds.__getitem__) == floor


def test_between_two_tabulated_speeds_both_columns_must_hold():
    """40 m held at 1.6 and 2.4 m/s but not at 2.0 m/s (one realisation per cell): a current of
    2.2 m/s reads both the 2.0 and the 2.4 column, so 40 m does not hold there; on a tabulated
    speed only its own column counts; above the table no depth holds (it does not say)."""
    table = dict(SPEED_TABLE, max_abs_roll_pitch_deg=[[[1.0] * 3] * 3],
                 max_abs_euler_deg=[[[3.0] * 3] * 3],
                 min_depth_m=[[[37.0, 31.0, 36.0], [47.0, 44.0, 46.0], [72.0, 70.0, 69.0]]])
    assert depth_floor(0.0, table, speed=lambda z: 2.2) == 50.0
    assert depth_floor(0.0, table, speed=lambda z: 1.8) == 50.0
    assert depth_floor(0.0, table, speed=lambda z: 2.4) == 40.0
    assert depth_floor(0.0, table, speed=lambda z: 3.0) == 75.0     # above: the deepest
    assert depth_floor(0.0, table, speed=lambda z: 2.4 + 1e-10) == 40.0   # on it, to 1e-9
    assert depth_floor(0.0, table, speed=lambda z: 1.6) == 40.0
    assert depth_floor(0.0, table, speed=lambda z: -1.0) == 40.0     # below: the lowest column


def test_a_repeated_tabulated_speed_holds_only_in_all_its_columns():
    """A user's table with two seeds at 2.0 m/s, in no order: 40 m failed in the second 2.0
    column only, so it does not hold at 2.0 m/s nor between 2.0 and a neighbour."""
    table = dict(SPEED_TABLE, current_m_s=[2.4, 2.0, 1.6, 2.0],
                 max_abs_roll_pitch_deg=[[[1.0] * 4] * 3], max_abs_euler_deg=[[[3.0] * 4] * 3],
                 min_depth_m=[[[37.0, 37.0, 36.0, 31.0], [47.0] * 4, [72.0] * 4]])
    for u in (2.0, 2.0 + 5e-10, 1.8, 2.2):
        assert depth_floor(0.0, table, speed=lambda z: u) == 50.0, u
    for u in (1.6, 1.0, 2.4):
        assert depth_floor(0.0, table, speed=lambda z: u) == 40.0, u
    assert depth_floor(0.0, table, speed=lambda z: 3.0) == 75.0


def test_without_a_speed_every_tabulated_current_must_hold():
    assert depth_floor(0.0, SPEED_TABLE) == 75.0
    with pytest.raises(ValueError, match=r"current speed nan m/s at 40 m"):
        depth_floor(0.0, SPEED_TABLE, speed=lambda z: float("nan"))


def test_the_run_floor_takes_the_fields_current_at_the_planning_instant():
    from mcttool.sim.response import DepthFloor

    class Sea:
        def hs_at(self, t):
            return 0.0

    class Field:                      # 1.5 m/s at 40 m until t = 3600 s, then 1.9 m/s
        def speed_at(self, times, depths):
            u = 1.5 if times[0] < 3600.0 else 1.9
            return np.array([[u - 0.001 * (z - 40.0) for z in depths]])

    floor = DepthFloor(Sea(), SPEED_TABLE, Field())
    assert floor(0.0) == 40.0 and floor(7200.0) == 50.0
    assert DepthFloor(Sea(), SPEED_TABLE)(0.0) == 75.0            # no field: every speed


def test_a_depth_no_fill_holds_is_a_missing_cell_not_a_run():
    from mcttool.sim.response import make_response_table

    t = make_response_table(hs_m=(0.0,), depths_m=(40.0,), speeds_m_s=(2.4,), duration_s=200.0)
    assert t["trim_failed"] == [[[True]]] and t["min_depth_m"] == [[[None]]]
    assert t["max_abs_roll_pitch_deg"] == [[[None]]]
    # such a cell does not hold: beside a held 50 m the floor is 50 m
    two = dict(t, depth_m=[40.0, 50.0], min_depth_m=[[[None], [45.0]]],
               max_abs_roll_pitch_deg=[[[None], [1.0]]], max_abs_euler_deg=[[[None], [3.0]]])
    assert depth_floor(0.0, two, speed=lambda z: 2.4) == 50.0


def test_the_floor_asks_what_depth_changes_roll_and_pitch_not_the_heading():
    """A row whose runs swung the heading past 6 deg at every depth (turbulent flow direction)
    but kept roll and pitch: depth would not help, so the floor stays at the shallowest."""
    table = dict(TABLE, max_abs_roll_pitch_deg=[[1.0, 1.0, 1.0], [2.0, 1.5, 1.0],
                                                 [7.0, 3.0, 2.0]],
                 max_abs_euler_deg=[[8.0, 8.0, 8.0], [9.0, 9.0, 9.0], [9.0, 8.0, 8.0]])
    assert depth_floor(0.0, table) == 40.0
    assert depth_floor(2.0, table) == 40.0
    assert depth_floor(5.0, table) == 50.0      # the 5 m sea still needs 50 m for pitch


def test_a_run_with_turbulence_takes_the_turbulent_table():
    from mcttool.sim.response import TURBULENCE_TABLE_TI, DepthFloor

    calm = DepthFloor.for_ocean(None, None)
    turbulent = DepthFloor.for_ocean(None, TURBULENCE_TABLE_TI)
    assert calm.table.get("turbulence_ti") is None
    assert turbulent.table["turbulence_ti"] == TURBULENCE_TABLE_TI
    assert turbulent.table["duration_s"] > calm.table["duration_s"]
    with pytest.raises(ValueError, match="no response table ships for turbulence intensity 0.37"):
        DepthFloor.for_ocean(None, 0.37)


def test_a_user_table_must_match_the_runs_turbulence(tmp_path):
    import json

    from mcttool.sim.response import DepthFloor

    path = tmp_path / "mine.json"
    path.write_text(json.dumps(dict(TABLE, turbulence_ti=0.2)))
    assert DepthFloor.for_ocean(None, 0.2, str(path)).table["turbulence_ti"] == 0.2
    with pytest.raises(ValueError, match="made with turbulence_ti = 0.2, the run has 0.3"):
        DepthFloor.for_ocean(None, 0.3, str(path))


def test_shipped_tables_roll_and_pitch_hold_and_turbulence_swings_the_depth():
    """Roll and pitch stay inside 6 deg in every cell of both shipped tables that trims. In the
    uniform currents every cell up to 2.2 m/s keeps the depth band, so that floor is the
    planner's 40 m there; faster, no fill holds 40 m (nor 50 m at 2.4 m/s) and the floor goes
    deeper. The turbulence swings the depth further from the held one in every cell; at 40 m a
    lull lifts the turbine out of the band in the faster currents, so the turbulent floor is
    deeper there. Neither floor is ever shallower in a faster current."""
    from mcttool.sim.response import TURBULENCE_TABLE_TI

    calm, turb = load_response_table(), load_response_table(turbulence_ti=TURBULENCE_TABLE_TI)
    for t in (calm, turb):
        assert np.shape(t["max_abs_roll_pitch_deg"]) == (len(t["hs_m"]), len(t["depth_m"]),
                                                          len(t["current_m_s"]))
        failed = np.asarray(t["trim_failed"])
        roll_pitch = np.asarray(t["max_abs_roll_pitch_deg"], dtype=object)[~failed]
        assert np.max(roll_pitch.astype(float)) < 6.0
        for h in t["hs_m"]:
            floors = [depth_floor(h, t, speed=lambda z, u=u: u) for u in t["current_m_s"]]
            assert floors == sorted(floors), (h, floors)
    u = np.asarray(calm["current_m_s"])
    slow = u <= 2.2
    failed = np.asarray(calm["trim_failed"])
    assert not failed[:, :, slow].any() and failed[:, 0, ~slow].all()
    calm_min = np.asarray(calm["min_depth_m"], dtype=object)[:, :, slow].astype(float)
    assert np.min(calm_min) > calm["band_m"][0]
    for h in calm["hs_m"]:
        floors = np.array([depth_floor(h, calm, speed=lambda z, v=v: v) for v in u])
        assert np.all(floors[slow] == 40.0) and np.all(floors[~slow] > 40.0), floors
    assert not np.any(turb["trim_failed"]) and turb["current_m_s"] == calm["current_m_s"][:4]
    held = np.asarray(calm["depth_m"])[None, :, None]
    assert np.all(held - np.asarray(turb["min_depth_m"]) > held - calm_min)
    at_40 = np.asarray(turb["min_depth_m"])[:, 0, :]
    assert np.any(at_40 < turb["band_m"][0])
    assert all(depth_floor(h, turb, speed=lambda z: 2.2) > 40.0 for h in turb["hs_m"])


def test_a_run_on_the_limits_held():
    """Within 6 deg and inside the band include the bounds: a 6.0 deg cell and a run whose
    shallowest depth was the band's 35 m both held."""
    table = {"hs_m": [0.0, 2.0], "depth_m": [40.0, 50.0],
             "max_abs_euler_deg": [[6.0, 1.0], [1.0, 1.0]],
             "min_depth_m": [[39.0, 49.0], [35.0, 45.0]], "band_m": [35.0, 205.0]}
    assert depth_floor(0.0, table) == 40.0
    assert depth_floor(2.0, table) == 40.0
    assert depth_floor(0.0, table, euler_limit_deg=5.9) == 50.0


def test_the_floor_keeps_the_tables_own_band():
    # a table made with the band's top at 45 m: the 40 m run that rose to 44 m left it
    table = dict(TABLE, band_m=[45.0, 205.0])
    assert depth_floor(0.0, table) == 50.0
    assert depth_floor(0.0, TABLE) == 40.0


def test_the_floor_is_the_shallowest_depth_whatever_the_tables_order():
    order = [2, 0, 1]                                  # depths 75, 40, 50
    table = dict(TABLE, depth_m=[TABLE["depth_m"][i] for i in order],
                 max_abs_euler_deg=[[row[i] for i in order] for row in TABLE["max_abs_euler_deg"]],
                 min_depth_m=[[row[i] for i in order] for row in TABLE["min_depth_m"]])
    for hs in (0.0, 0.5, 2.0, 3.0, 5.0, 8.0):
        assert depth_floor(hs, table) == depth_floor(hs, TABLE)


def test_a_sea_above_the_table_takes_the_deepest_depth_even_if_the_top_row_held():
    table = dict(TABLE, max_abs_euler_deg=[[1.0, 1.0, 1.0]] * 3,
                 min_depth_m=[[39.0, 49.0, 74.0]] * 3)
    assert depth_floor(5.0, table) == 40.0
    assert depth_floor(5.5, table) == 75.0             # beyond what was tabulated


@pytest.mark.parametrize("hs", [float("nan"), float("inf"), 20.5])
def test_floor_rejects_a_wave_height_that_is_no_number_or_beyond_the_sea_states(hs):
    with pytest.raises(ValueError, match=r"outside \[0, 20\] m"):
        depth_floor(hs, TABLE)
    assert depth_floor(20.0, TABLE) == max(TABLE["depth_m"])   # the last allowed sea: deepest


@pytest.mark.slow
def test_the_table_is_the_same_run_on_two_workers():
    from mcttool.sim.response import make_response_table

    kw = dict(hs_m=(0.0, 2.0), depths_m=(40.0,), speeds_m_s=(1.6, 2.4), duration_s=200.0)
    serial, parallel = make_response_table(**kw), make_response_table(**kw, jobs=2)
    assert serial == parallel
    assert serial["trim_failed"] == [[[False, True]], [[False, True]]]


@pytest.mark.parametrize("change, text", [
    ({"current_m_s": [1.6, 2.0]}, r"max_abs_euler_deg has shape \(1, 3, 3\), expected \(1, 3, 2\) "
                                  r"\(hs_m x depth_m x current_m_s\)"),
    ({"current_m_s": None}, r"has shape \(1, 3, 3\), expected \(1, 3\) \(hs_m x depth_m\)"),
    ({"depth_m": [40.0, 50.0]}, r"expected \(1, 2, 3\)"),
    ({"min_depth_m": [[[37.0, 31.0], [47.0, 44.0, 34.0], [72.0, 70.0, 69.0]]]},
     r"min_depth_m has shape"),
    ({"min_depth_m": [[["37", 31.0, None], [47.0, 44.0, 34.0], [72.0, 70.0, 69.0]]]},
     r"min_depth_m has the cell '37'; each is a number or null"),
    ({"current_m_s": [1.6, "fast", 2.4]}, r"current_m_s = \[1.6, 'fast', 2.4\] is not a list"),
])
def test_a_user_table_of_the_wrong_layout_is_refused_by_name(tmp_path, change, text):
    """A table whose cells do not have the shape of its axes (a speed axis too short or too
    long, none for 3-D cells, ragged rows) or hold no number is one ValueError naming the
    key and both shapes, when loaded and when read, not an IndexError or KeyError mid-run."""
    import json

    from mcttool.sim.response import DepthFloor

    table = {k: v for k, v in {**SPEED_TABLE, **change}.items() if v is not None}
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(table))
    with pytest.raises(ValueError, match=text):
        DepthFloor.for_ocean(None, None, str(path))
    with pytest.raises(ValueError, match=text):
        depth_floor(0.0, table, speed=lambda z: 2.5)
    assert depth_floor(0.0, SPEED_TABLE, speed=lambda z: 2.5) == 75.0     # the good one reads
