"""Bad input into the simulation's Python surfaces (the response table and its depth floor,
the turbulence, the truth's sample windows, the sea-state scenario): a ValueError or TypeError
whose message names the value and what is allowed, never an IndexError, KeyError, numpy's own
message or a value read silently.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from mcttool.sim.response import DepthFloor, check_table_layout, depth_floor, load_response_table

NAN, INF = math.nan, math.inf

TABLE = {"hs_m": [0.0, 2.0, 5.0], "depth_m": [40.0, 50.0, 75.0],
         "max_abs_euler_deg": [[1.0, 1.0, 1.0], [7.0, 5.0, 2.0], [9.0, 8.0, 6.5]],
         "min_depth_m": [[39.0, 49.0, 74.0], [38.0, 48.0, 74.0], [30.0, 45.0, 73.0]],
         "band_m": [35.0, 205.0]}


def _with_speeds(table: dict, speeds) -> dict:
    """``table`` with a speed axis, every speed's column the same."""
    n = len(speeds)
    return dict(table, current_m_s=list(speeds),
                **{k: [[[v] * n for v in row] for row in table[k]]
                   for k in ("max_abs_euler_deg", "min_depth_m")})


SPEED_TABLE = _with_speeds(TABLE, [1.6, 2.0])


# ---- the response table's layout ----------------------------------------------------------------
# (id, change to TABLE (None: drop the key), message)
LAYOUT_CASES = [
    # band_m was read as table["band_m"][0]: an IndexError, a TypeError, numpy's str-float error
    ("band-empty", {"band_m": []}, r"band_m = \[\] is not \[top, bottom\] in m"),
    ("band-number", {"band_m": 35}, r"band_m = 35 is not \[top, bottom\] in m"),
    ("band-text", {"band_m": "35"}, r"band_m = '35' is not \[top, bottom\]"),
    # ... or silently: a NaN or reversed band held no depth, so the floor was always the deepest
    ("band-nan", {"band_m": [NAN, 205.0]}, r"band_m = \[nan, 205.0\] is not \[top, bottom\] in "
                                           r"m, two finite numbers with top < bottom"),
    ("band-reversed", {"band_m": [205.0, 35.0]}, r"band_m = \[205.0, 35.0\]"),
    # axes out of their range were read as if they made sense
    ("hs-negative", {"hs_m": [-1.0, 2.0, 5.0]}, r"hs_m holds -1, outside \[0, inf\)"),
    ("depth-negative", {"depth_m": [-40.0, 50.0, 75.0]}, r"depth_m holds -40, outside \(0, inf\)"),
    ("depth-zero", {"depth_m": [0.0, 50.0, 75.0]}, r"depth_m holds 0, outside \(0, inf\)"),
    # a repeated sea was read in its first row only, a repeated depth in either of its columns
    ("hs-repeated", {"hs_m": [0.0, 2.0, 2.0]}, r"hs_m repeats 2; each sea and depth is one row"),
    ("depth-repeated", {"depth_m": [40.0, 50.0, 50.0]}, r"depth_m repeats 50"),
    # a missing key was a KeyError (depth_floor) or a shape message about another key
    ("no-min-depth", {"min_depth_m": None}, r"lacks 'min_depth_m'"),
    ("no-hs", {"hs_m": None}, r"lacks 'hs_m'"),
    ("no-euler", {"max_abs_euler_deg": None},
     r"lacks 'max_abs_roll_pitch_deg' or 'max_abs_euler_deg'"),
]


def _changed(change: dict, base: dict = TABLE) -> dict:
    return {k: v for k, v in {**base, **change}.items() if v is not None}


@pytest.mark.parametrize("change, message", [c[1:] for c in LAYOUT_CASES],
                         ids=[c[0] for c in LAYOUT_CASES])
def test_a_table_of_a_bad_layout_is_refused_by_name_when_read_and_loaded(change, message,
                                                                         tmp_path):
    table = _changed(change)
    with pytest.raises(ValueError, match=message):
        depth_floor(0.0, table)
    with pytest.raises(ValueError, match=message):
        DepthFloor(None, table)
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(table))
    with pytest.raises(ValueError, match=rf"response table {path}"):
        load_response_table(str(path))


@pytest.mark.parametrize("speeds, message", [
    ([-1.6, 2.0], r"current_m_s holds -1.6, outside \(0, inf\)"),
    ([0.0, 2.0], r"current_m_s holds 0, outside \(0, inf\)"),
])
def test_a_table_speed_must_be_positive(speeds, message):
    with pytest.raises(ValueError, match=message):
        depth_floor(0.0, _with_speeds(TABLE, speeds), speed=lambda z: 1.8)


def test_a_repeated_speed_and_unsorted_axes_are_allowed():
    """Several seeds per speed repeat it, on purpose; the floor sorts the axes it reads."""
    assert depth_floor(2.0, _with_speeds(TABLE, [2.0, 2.0]), speed=lambda z: 1.8) == 50.0
    order = [2, 0, 1]
    shuffled = dict(TABLE, hs_m=[TABLE["hs_m"][i] for i in order],
                    max_abs_euler_deg=[TABLE["max_abs_euler_deg"][i] for i in order],
                    min_depth_m=[TABLE["min_depth_m"][i] for i in order])
    assert [depth_floor(h, shuffled) for h in (0.0, 1.0, 3.0)] == [40.0, 50.0, 75.0]


def test_a_table_that_is_no_dict_is_refused():
    with pytest.raises(ValueError, match=r"response table mine is a list, not a JSON object"):
        check_table_layout([TABLE], "mine")
    with pytest.raises(ValueError, match=r"response table given is a list"):
        depth_floor(0.0, [TABLE])


def test_the_shipped_tables_pass_the_layout_check():
    from mcttool.sim.response import TURBULENCE_TABLE_TI

    for ti in (None, TURBULENCE_TABLE_TI):
        check_table_layout(load_response_table(turbulence_ti=ti), "shipped")


# ---- depth_floor's other arguments --------------------------------------------------------------
@pytest.mark.parametrize("limit", [NAN, -1.0, 0.0, INF, 91.0])
def test_the_floor_refuses_a_roll_and_pitch_limit_out_of_range(limit):
    # NaN, 0 and negative limits held no run (the deepest depth, silently), inf every run
    with pytest.raises(ValueError, match=rf"euler_limit_deg = {limit} deg is outside \(0, 90\]"):
        depth_floor(0.0, TABLE, euler_limit_deg=limit)
    assert depth_floor(0.0, TABLE, euler_limit_deg=90.0) == 40.0


@pytest.mark.parametrize("hs", ["2", None, [2.0]])
def test_the_floor_refuses_a_wave_height_that_is_no_number(hs):
    message = re.escape(f"significant wave height H_s {hs!r} is not a number")
    with pytest.raises(TypeError, match=message):
        depth_floor(hs, TABLE)


def test_the_floor_refuses_a_limit_that_is_no_number():
    with pytest.raises(TypeError, match=r"euler_limit_deg '6' is not a number"):
        depth_floor(0.0, TABLE, euler_limit_deg="6")


def test_the_floor_refuses_a_speed_that_is_no_function():
    with pytest.raises(TypeError, match=r"speed = 1.6 is not a function of the depth"):
        depth_floor(0.0, SPEED_TABLE, speed=1.6)
    with pytest.raises(TypeError, match=r"current speed None at 40 m for the depth floor is not "
                                        r"a number"):
        depth_floor(0.0, SPEED_TABLE, speed=lambda z: None)
    assert depth_floor(0.0, SPEED_TABLE, speed=lambda z: 1.8) == 40.0


# ---- the truth's sample windows (the turbulence's interval_s and ensemble_s) --------------------
TIMES = np.arange(0.0, 7200.1, 600.0)


@pytest.mark.parametrize("times", [
    [0.0],                              # one sample: the median of no interval was NaN
    [],
    TIMES[::-1],                        # decreasing: a negative median, clipped to 2 s silently
    [0.0, 600.0, 300.0, 900.0],         # not monotone: read as 600 s silently
    [0.0, 0.0, 0.0, 600.0],             # a median interval of 0: held_window_s divided by it
    [0.0, math.nan, 1200.0],            # a NaN median: int(round(nan)) in held_window_s
    [0.0, 600.0, math.inf],
    [[0.0, 600.0], [1200.0, 1800.0]],   # not one axis
], ids=["single", "empty", "decreasing", "non-monotone", "repeated", "nan", "inf", "2-d"])
def test_sample_windows_refuse_times_that_are_not_increasing(times):
    from mcttool.sim.run import held_window_s, sample_interval_s

    message = r"sample times .* are not two or more finite, increasing times, s"
    with pytest.raises(ValueError, match=message):
        sample_interval_s(times)
    with pytest.raises(ValueError, match=message):
        held_window_s(times, None)
    with pytest.raises(ValueError, match=message):
        held_window_s(times, 900.0)


@pytest.mark.parametrize("lowpass", [math.nan, -900.0, math.inf])
def test_held_window_refuses_a_running_mean_out_of_range(lowpass):
    # NaN and inf were int(round(...)) errors naming no option, a negative one read as none
    from mcttool.sim.run import held_window_s

    with pytest.raises(ValueError, match=rf"lowpass_s = {lowpass} s is outside \[0, inf\) s"):
        held_window_s(TIMES, lowpass)


def test_held_window_refuses_a_running_mean_that_is_no_number():
    from mcttool.sim.run import held_window_s

    with pytest.raises(TypeError, match=r"running mean lowpass_s '900' is not a number"):
        held_window_s(TIMES, "900")


def test_sample_windows_of_good_times():
    from mcttool.sim.run import held_window_s, sample_interval_s

    assert sample_interval_s(TIMES) == 600.0
    assert held_window_s(TIMES, None) == held_window_s(TIMES, 0.0) == 600.0
    assert held_window_s(TIMES, 900.0) == 1200.0        # round(1.5) = 2 samples
    assert sample_interval_s([0.0, 1.0]) == 2.0         # within [2, 3600] s


# ---- the turbulence's arguments -----------------------------------------------------------------
@pytest.mark.parametrize("name, value", [
    ("intensity", "0.3"), ("intensity", None),
    ("intensity", True),                # was read as 1.0, the largest intensity allowed
    ("ensemble_s", "600"), ("interval_s", "600"), ("f_low_hz", "x"), ("f_high_hz", None)])
def test_turbulence_refuses_an_argument_that_is_no_number_by_name(name, value):
    # numpy's isfinite answered: "ufunc 'isfinite' not supported for the input types"
    from mcttool.sim.environment import Turbulence

    kwargs = {"seed": 0, "f_high_hz": 0.25, name: value}
    with pytest.raises(TypeError, match=re.escape(f"turbulence {name} {value!r} is not a "
                                                  "number")):
        Turbulence(**kwargs)


@pytest.mark.parametrize("kwargs, message", [
    ({"intensity": None}, "turbulence intensity None is not a number"),
    ({"intensity": 0.1, "ensemble_s": "600"}, "ensemble length ensemble_s '600' is not a number"),
])
def test_ensemble_turbulence_refuses_an_argument_that_is_no_number(kwargs, message):
    from mcttool.sim.environment import ensemble_turbulence

    with pytest.raises(TypeError, match=re.escape(message)):
        ensemble_turbulence(0, **kwargs)
    assert ensemble_turbulence(0, 0.1, ensemble_s=600).std[2] == 0.0    # horizontal only


# ---- the sea-state scenario ---------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, message", [
    ({"hs": "2"}, "sea-state scenario hs '2' is not a number"),
    ({"hs": 1.0, "depth_m": "50"}, "sea-state scenario depth_m '50' is not a number"),
    ({"hs": 1.0, "speed_m_s": "1.6"}, "sea-state scenario speed_m_s '1.6' is not a number"),
    ({"hs": 1.0, "direction_deg": "x"}, "sea-state scenario direction_deg 'x' is not a number"),
])
def test_the_sea_state_scenario_refuses_an_argument_that_is_no_number(kwargs, message):
    # numpy's isfinite (or float()) answered without naming the argument
    from mcttool.sim.scenarios import run_sea_state

    with pytest.raises(TypeError, match=re.escape(message)):
        run_sea_state(**kwargs)


def test_the_sea_state_scenario_names_both_when_given_a_sea_and_hs():
    from mcttool.sim.scenarios import run_sea_state

    with pytest.raises(ValueError, match=re.escape("one of them (got sea = 'normal', hs = 1.0)")):
        run_sea_state("normal", hs=1.0)


@pytest.mark.parametrize("duration", [0.0, math.nan, math.inf])
def test_a_scenario_run_of_no_length_is_refused(duration):
    # 0 s ran the scenario's default length (duration_s or default), NaN was int(round(nan))
    from mcttool.sim.scenarios import run_scenario, run_sea_state

    message = rf"duration {duration} s must be a positive multiple of the controller's sample"
    with pytest.raises(ValueError, match=message):
        run_sea_state(hs=1.0, duration_s=duration)
    with pytest.raises(ValueError, match=message):
        run_scenario("step-down", duration_s=duration)


@pytest.mark.parametrize("f_high", [10.5, 1e6, 1e300])
def test_turbulence_refuses_a_highest_frequency_above_the_spectrum(f_high):
    # it extrapolated the f^(-5/3) spectrum above its 10 Hz top, and 1e300 Hz gave NaN turbulence
    from mcttool.sim.environment import Turbulence

    with pytest.raises(ValueError, match=re.escape(f"f_high = {f_high} Hz is outside "
                                                   "(0.0002778, 10] Hz")):
        Turbulence(0, f_high)
    assert np.all(np.isfinite(Turbulence(0, 10.0).at(86400.0)))     # the spectrum's top
