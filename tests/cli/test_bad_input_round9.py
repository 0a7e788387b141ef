"""A ninth sweep of bad input on the command line (the sea-state scenario's turbulence, the
response table a scenario names, the study's plant sub-step, ``ocean describe``), against the
standard of ``test_bad_input.py``: exit code 1, one line naming the value and what is allowed,
no traceback, nothing written or changed. Each case was answered otherwise before its fix: an
internal error (exit 3), a run failing after the output was staged, or a study that ran.

The cases run ``mcttool.cli.main`` in-process in a fresh folder, like those of
``test_bad_input.py``, whose helpers they use.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcttool.cli import main
from test_bad_input import QUICK, _snapshot, assert_refused


def _table(**change) -> str:
    """The shipped response table with ``change`` (JSON text)."""
    from mcttool.sim.response import load_response_table

    return json.dumps({**load_response_table(), **change})


def _no_bin_nc(path: Path) -> None:
    """A 2-day field spanning 0-300 m in two bins, none within the planners' 40-200 m."""
    import xarray as xr

    from mcttool.ocean.field import CurrentField

    n = 2 * 144 + 1
    times = np.datetime64("2020-01-01T00:00:00", "ns") + np.arange(n) * np.timedelta64(600, "s")
    speed = np.tile([1.8, 0.2], (n, 1)) + 0.01 * np.random.default_rng(0).standard_normal((n, 2))
    ds = xr.Dataset({"speed": (("time", "depth"), speed, {"units": "m s-1"})},
                    coords={"time": times, "depth": ("depth", [0.0, 300.0], {"units": "m"})})
    CurrentField(ds).to_netcdf(path)


def _floor_toml(table: str) -> str:
    return QUICK + f'[options.depth_floor]\ntable = "{table}"\n'


FILES = {
    "substep_tiny.toml": QUICK + "plant_substep_s = 1e-300\n",
    "substep_small.toml": QUICK + "plant_substep_s = 0.0001\n",
    "band_empty.json": lambda: _table(band_m=[]),
    "band_number.json": lambda: _table(band_m=35),
    "band_text.json": lambda: _table(band_m="x"),
    "band_nan.json": lambda: _table(band_m=[float("nan"), 205.0]),
    "speed_negative.json": lambda: _table(current_m_s=[-1.2, 1.6, 2.0, 2.2]),
    "depth_negative.json": lambda: _table(depth_m=[-40.0, 50.0, 75.0, 100.0]),
    "hs_repeated.json": lambda: _table(hs_m=[0.0, 2.0, 2.0, 5.0]),
    "no_bin.nc": _no_bin_nc,
}
for _name in ("band_empty", "band_number", "band_text", "band_nan", "speed_negative",
              "depth_negative", "hs_repeated"):
    FILES[f"{_name}.toml"] = _floor_toml(f"{_name}.json")

STUDY = ["study", "--hours", "1", "--out", "o", "--quiet"]

# (id, argv, files the case needs, substrings of the message)
CASES = [
    # -- the study's plant sub-step: the C driver's int wrapped 2e300 sub-steps to none, and the
    #    study ran (its plant never moved); 1e-4 s made a 24 h run last days ---------------------
    ("study-substep-tiny", [*STUDY, "--scenario", "substep_tiny.toml"], ["substep_tiny.toml"],
     ["plant_substep_s = 1e-300 s must be in [0.001, 0.25] s"]),
    ("study-substep-small", [*STUDY, "--scenario", "substep_small.toml"], ["substep_small.toml"],
     ["plant_substep_s = 0.0001 s must be in [0.001, 0.25] s"]),
    # -- a scenario's response table: band_m was read as band_m[0] mid-check (exit 3) ---------
    ("floor-band-empty", [*STUDY, "--scenario", "band_empty.toml"],
     ["band_empty.toml", "band_empty.json"],
     ["band_empty.json: band_m = [] is not [top, bottom] in m"]),
    ("floor-band-number", [*STUDY, "--scenario", "band_number.toml"],
     ["band_number.toml", "band_number.json"], ["band_m = 35 is not [top, bottom]"]),
    ("floor-band-text", [*STUDY, "--scenario", "band_text.toml"],
     ["band_text.toml", "band_text.json"], ["band_m = 'x' is not [top, bottom]"]),
    # -- ... or ran: a NaN band held no depth, a negative speed and a repeated sea were read -----
    ("floor-band-nan", [*STUDY, "--scenario", "band_nan.toml"],
     ["band_nan.toml", "band_nan.json"], ["band_m = [nan, 205.0] is not [top, bottom]"]),
    ("floor-speed-negative", [*STUDY, "--scenario", "speed_negative.toml"],
     ["speed_negative.toml", "speed_negative.json"],
     ["speed_negative.json: current_m_s holds -1.2, outside (0, inf)"]),
    ("floor-hs-repeated", [*STUDY, "--scenario", "hs_repeated.toml"],
     ["hs_repeated.toml", "hs_repeated.json"], ["hs_m repeats 2; each sea and depth is one row"]),
    # -- ... or failed every run after the output was staged (the field asked at -40 m) ---------
    ("floor-depth-negative", [*STUDY, "--scenario", "depth_negative.toml"],
     ["depth_negative.toml", "depth_negative.json"],
     ["depth_negative.json: depth_m holds -40, outside (0, inf)"]),
    # -- ocean describe: a field spanning 40-200 m without a bin inside it was numpy's "attempt
    #    to get argmax of an empty sequence" ----------------------------------------------------
    ("describe-no-bin", ["ocean", "describe", "no_bin.nc", "--json"], ["no_bin.nc"],
     ["field no_bin.nc has no depth bin within 40..200 m (the nearest are at 0 and 300 m)"]),
]


# The rest of the sweep, answered right before this round (kept as guards, not tests of a fix):
# the sea-state scenario's values and a scenario's turbulence, sea and plant settings.
SEA = ["track", "--scenario", "sea-state", "--duration", "200", "--json"]
GUARD_TOML = {
    "g_ti_nan.toml": "turbulence = true\n[options.turbulence]\nintensity = nan\n",
    "g_ti_neg.toml": "turbulence = true\n[options.turbulence]\nintensity = -0.1\n",
    "g_ti_str.toml": 'turbulence = true\n[options.turbulence]\nintensity = "high"\n',
    "g_ti_bool.toml": "turbulence = true\n[options.turbulence]\nintensity = true\n",
    "g_turb_num.toml": "turbulence = 0.5\n",
    "g_sea_name.toml": 'sea_state = "storm"\n',
    "g_sea_num.toml": "sea_state = 3\n",
    "g_lowpass_nan.toml": "truth_lowpass_s = nan\n",
    "g_lowpass_neg.toml": "truth_lowpass_s = -5\n",
    "g_lowpass_inf.toml": "truth_lowpass_s = inf\n",
    "g_substep_nan.toml": "plant_substep_s = nan\n",
    "g_substep_zero.toml": "plant_substep_s = 0\n",
    "g_substep_big.toml": "plant_substep_s = 0.5\n",
}
FILES.update({name: QUICK + text for name, text in GUARD_TOML.items()})
GUARDS = [
    *[(f"sea-depth-{v}", [*SEA, "--hs", "1", "--depth", v], [],
       [f"depth {w} m is outside [35, 205] m"])
      for v, w in (("nan", "nan"), ("inf", "inf"), ("-5", "-5.0"), ("1e308", "1e+308"))],
    *[(f"sea-hs-{v}", [*SEA, "--hs", v], [],
       [f"--hs {w} m is outside the allowed range [0, 20] m"])
      for v, w in (("nan", "nan"), ("inf", "inf"), ("-1", "-1"), ("1e308", "1e+308"))],
    *[(f"sea-turbulence-{v}", [*SEA, "--turbulence", v], [],
       [f"--turbulence {w} is outside [0, 1]"])
      for v, w in (("nan", "nan"), ("inf", "inf"), ("-0.1", "-0.1"), ("1e308", "1e+308"))],
    *[(f"sea-duration-{v}", [*SEA, "--duration", v], [],
       [f"--duration {w} s is outside the allowed range [200, 86400] s"])
      for v, w in (("nan", "nan"), ("inf", "inf"), ("1e308", "1e+308"), ("199", "199"))],
    ("sea-and-hs", [*SEA, "--sea", "normal", "--hs", "1"], [],
     ["one of them (got sea = 'normal', hs = 1.0)"]),
    ("table-exists", ["track", "--response-table", "--out", "band_nan.json"], ["band_nan.json"],
     ["--out band_nan.json exists; pass --force to replace it"]),
    *[(f"study-{name[2:-5]}", [*STUDY, "--scenario", name], [name], [name, text])
      for name, text in (("g_ti_nan.toml", "intensity = nan must be a finite number"),
                         ("g_ti_neg.toml", "turbulence intensity -0.1 is outside [0, 1]"),
                         ("g_ti_str.toml", "intensity = 'high' must be a finite number"),
                         ("g_ti_bool.toml", "intensity = True must be a finite number"),
                         ("g_turb_num.toml", "turbulence = 0.5 must be true or false"),
                         ("g_sea_name.toml", "sea_state 'storm' is not one of calm, normal"),
                         ("g_sea_num.toml", "sea_state = 3 must be a string"),
                         ("g_lowpass_nan.toml", "truth_lowpass_s = nan must be a finite number"),
                         ("g_lowpass_neg.toml", "truth_lowpass_s = -5.0 s must be in (0, 21600]"),
                         ("g_lowpass_inf.toml", "truth_lowpass_s = inf must be a finite number"),
                         ("g_substep_nan.toml", "plant_substep_s = nan must be a finite number"),
                         ("g_substep_zero.toml", "plant_substep_s = 0.0 s must be in [0.001"),
                         ("g_substep_big.toml", "plant_substep_s = 0.5 s must be in [0.001, "
                                                "0.25] s"))],
]


def _make_files(folder: Path, names: list[str]) -> None:
    for name in names:
        content = FILES[name]
        path = folder / name
        if name.endswith(".nc"):
            content(path)
        else:
            path.write_text(content() if callable(content) else content)


@pytest.mark.parametrize("argv, needs, expected", [c[1:] for c in CASES + GUARDS],
                         ids=[c[0] for c in CASES + GUARDS])
def test_bad_input_is_one_line_exit_1_and_writes_nothing(argv, needs, expected, tmp_path,
                                                         monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    _make_files(work, needs)
    monkeypatch.chdir(work)
    before = _snapshot(work)
    rc = main(argv)
    assert_refused(rc, *capsys.readouterr(), expected)
    assert _snapshot(work) == before       # nothing written or changed
    assert not (work / "o").exists() and not (work / "o.partial").exists()


def test_the_shipped_study_settings_stay_allowed():
    """The new bounds admit the study's and the plant's defaults and the shipped tables."""
    from mcttool.sim.response import TURBULENCE_TABLE_TI, DepthFloor
    from mcttool.sim.study import StudyConfig

    assert StudyConfig().plant_substep_s == 0.1
    assert StudyConfig(plant_substep_s=0.001).plant_substep_s == 0.001
    assert StudyConfig(plant_substep_s=0.05).plant_substep_s == 0.05
    for ti in (None, TURBULENCE_TABLE_TI):
        DepthFloor.for_ocean(None, ti)
