"""Sweeps of bad input on the command line beyond those of ``test_bad_input.py``, against its
standard: exit code 1, one line naming the value and what is allowed, no
traceback, nothing written or changed. Each case here was answered otherwise before its fix (an
internal error, a value ignored, a design expanded for hours, a run failing after the output
was staged).

The cases run ``mcttool.cli.main`` in-process in a fresh folder, like those of
``test_bad_input.py``, whose helpers they use.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcttool.cli import main
from test_bad_input import (CLOSED_SWEEP, GP_STUB, PLANNER_SWEEP, QUICK, _field_nc, _make,
                            _snapshot, assert_refused)

#: Files of these cases (name -> text, or a function writing the file); other names go to
#: ``test_bad_input._make``.
FILES = {
    "gp_list.json": "[1, 2]\n",
    "gp_stub.json": GP_STUB,
    "field.nc": _field_nc,
    "mpc_n.toml": QUICK + "mpc = { N = 100000 }\n",
    "mpc_scale.toml": QUICK + "mpc = { output_scale = 0.0 }\n",
    "data_dir.toml": QUICK.replace('["low"]', '["site"]') + 'data = { site = "dir" }\n',
    "sw_mpc_n.toml": CLOSED_SWEEP + 'planner = "fixed_50m"\n[grid.mpc]\nN = [40, 100000]\n',
    "sw_range.toml": PLANNER_SWEEP + "[grid]\nseed = {range = [0, 100001]}\n",
    "sw_product.toml": PLANNER_SWEEP + 'planner = "fixed_50m"\n[grid]\n'
                                       "seed = {range = [0, 1000]}\n"
                                       "noise_fraction = {linspace = [0.0, 0.5, 101]}\n",
    "sw_random_n.toml": PLANNER_SWEEP + 'planner = "fixed_50m"\n[random]\nn = 100001\n'
                                        "noise_fraction = {uniform = [0.0, 0.1]}\n",
    "sw_step0.toml": PLANNER_SWEEP + "[grid]\nseed = {range = [0, 10, 0]}\n",
    "sw_linspace_str.toml": PLANNER_SWEEP + '[grid]\nnoise_fraction = {linspace = ["a", 0.1, 3]}\n',
    "sw_n_alone.toml": PLANNER_SWEEP + "[random]\nn = 2\n",
    "sw_ok.toml": PLANNER_SWEEP + '[grid]\nseed = [1, 2]\nplanner = ["fixed_50m"]\n',
    "sw_name.toml": 'name = "../elsewhere"\n' + PLANNER_SWEEP + 'planner = "fixed_50m"\n',
}

# (id, argv, files the case needs, substrings of the message)
CASES = [
    # -- ocean: a saved GP that is JSON but not an object was an internal error (exit 3) -------
    ("forecast-model-list", ["ocean", "forecast", "--default", "low", "--model", "gp_list.json"],
     ["gp_list.json"], ["GP model file gp_list.json holds a JSON list", "mcttool ocean fit"]),
    # -- ocean: --units on a shipped field was ignored --------------------------------------
    ("fit-units-default", ["ocean", "fit", "--default", "low", "--units", "kn", "--train-days",
                           "1e6"], [], ["--units kn applies to a CSV input file",
                                        "not --default low"]),
    ("forecast-units-default", ["ocean", "forecast", "--default", "summer", "--units", "cm/s",
                                "--model", "gp_stub.json"], ["gp_stub.json"],
     ["--units cm/s applies to a CSV input file", "not --default summer"]),
    # -- ocean: --write-default ignored the options that shape a field ------------------------
    ("synth-write-default-days", ["ocean", "synth", "--write-default", "--days", "nan"], [],
     ["--days: --write-default regenerates the shipped separable fields", "--kind"]),
    ("synth-write-default-out", ["ocean", "synth", "--write-default", "--kind", "section",
                                 "--seed", "3", "--out", "mine.nc"], ["mine.nc"],
     ["--seed, --out: --write-default regenerates the shipped section fields"]),
    # -- ocean: options each in range, together a field of terabytes (MemoryError, exit 3) ---
    ("synth-cells", ["ocean", "synth", "--days", "366", "--dt", "1", "--dz", "0.5", "--zmax",
                     "11000"], [],
     ["--days 366, --dt 1 s, --dz 0.5 m and --zmax 11000 m", "31622400 times x 22001 depths",
      "at most 2e+07"]),
    # -- ocean: fit --dt resampled to a grid the GP cannot fit (one sample; or 10^5 and more) --
    ("fit-dt-coarse", ["ocean", "fit", "--default", "low", "--dt", "1e9"], [],
     ["--dt 1e+09 s", "allowed range [25.9143, 370200] s"]),
    ("fit-dt-fine", ["ocean", "fit", "--default", "low", "--dt", "20", "--window-days", "0.1",
                     "--max-iter", "1"], [], ["--dt 20 s", "allowed range [25.9143, 370200] s"]),
    # -- calibrate fitted one parameter in two columns ----------------------------------------
    ("calibrate-names-twice", ["calibrate", "--names", "J_spin, x_cap,J_spin", "--max-nfev", "1",
                               "--out", "c.toml"], [],
     ["--names 'J_spin, x_cap,J_spin' lists ['J_spin'] more than once"]),
    # -- MPC settings a study's runs failed on after staging the output ----------------------
    ("study-mpc-horizon", ["study", "--scenario", "mpc_n.toml", "--hours", "1", "--out", "o",
                           "--quiet"], ["mpc_n.toml"],
     ["mpc_n.toml", "horizon N = 100000 samples", "[20, 1000]"]),
    ("study-mpc-output-scale", ["study", "--scenario", "mpc_scale.toml", "--hours", "1", "--out",
                                "o", "--quiet"], ["mpc_scale.toml"],
     ["mpc_scale.toml", "output_scale = 0.0 m must be finite and > 0"]),
    ("study-data-dir", ["study", "--scenario", "data_dir.toml", "--hours", "1"],
     ["data_dir.toml", "dir/"], ["data file 'dir' of profile 'site' is a folder"]),
    ("sweep-mpc-horizon", ["sweep", "sw_mpc_n.toml", "--serial", "--out", "o"],
     ["sw_mpc_n.toml"], ["run mpc.N = 100000", "horizon N = 100000 samples", "[20, 1000]"]),
    # -- sweep designs too large to expand (the expansion ran for minutes to hours) ----------
    ("sweep-axis-long", ["sweep", "sw_range.toml", "--serial", "--out", "o"], ["sw_range.toml"],
     ["axis seed has 100001 values", "at most 100000 runs"]),
    ("sweep-design-large", ["sweep", "sw_product.toml", "--serial", "--out", "o"],
     ["sw_product.toml"], ["the design has 101000 runs", "seed (1000) x noise_fraction (101)",
                           "at most 100000"]),
    ("sweep-random-n-large", ["sweep", "sw_random_n.toml", "--serial", "--out", "o"],
     ["sw_random_n.toml"], ["the design has 100001 runs", "[random] n = 100001",
                            "at most 100000"]),
    # -- sweep axes and designs whose message named nothing -------------------------------
    ("sweep-range-step-0", ["sweep", "sw_step0.toml", "--serial", "--out", "o"],
     ["sw_step0.toml"], ["seed = {range = [0, 10, 0]}", "step 0"]),
    ("sweep-linspace-text", ["sweep", "sw_linspace_str.toml", "--serial", "--out", "o"],
     ["sw_linspace_str.toml"], ["noise_fraction = {linspace = ['a', 0.1, 3]}",
                                "two finite numbers"]),
    ("sweep-random-n-alone", ["sweep", "sw_n_alone.toml", "--serial", "--out", "o"],
     ["sw_n_alone.toml"], ["[random] n = 2 names no distribution"]),
    # -- sweep: the scheduler address and the output folder, before anything is written -------
    ("sweep-scheduler-no-port", ["sweep", "sw_ok.toml", "--out", "o", "--scheduler",
                                 "notanaddress"], ["sw_ok.toml"],
     ["--scheduler 'notanaddress' is not a Dask scheduler address", "missing port",
      "tcp://10.0.0.5:8786"]),
    ("sweep-scheduler-port", ["sweep", "sw_ok.toml", "--out", "o", "--scheduler",
                              "tcp://10.0.0.5:99999"], ["sw_ok.toml"],
     ["port 99999 is outside [1, 65535]"]),
    ("sweep-scheduler-scheme", ["sweep", "sw_ok.toml", "--out", "o", "--scheduler",
                                "http://10.0.0.5:8786"], ["sw_ok.toml"],
     ["unknown scheme 'http'", "tcp"]),
    ("sweep-runs-file", ["sweep", "sw_ok.toml", "--serial", "--out", "o", "--force"],
     ["sw_ok.toml", "o/runs"], ["--out o: o/runs is a file"]),
    ("sweep-name-path", ["sweep", "sw_name.toml", "--serial"], ["sw_name.toml"],
     ["sweep name '../elsewhere' is not a folder name", "--out"]),
]


# -- The sea-state scenario's turbulence, the response table a scenario names,
#    the study's plant sub-step, ``ocean describe``; each answered otherwise before its fix: an
#    internal error (exit 3), a run failing after the output was staged, or a study that ran.

def _table(**change):
    """A writer of the shipped response table with ``change`` (JSON)."""
    def write(path: Path) -> None:
        from mcttool.sim.response import load_response_table

        path.write_text(json.dumps({**load_response_table(), **change}))
    return write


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


FILES.update({
    "substep_tiny.toml": QUICK + "plant_substep_s = 1e-300\n",
    "substep_small.toml": QUICK + "plant_substep_s = 0.0001\n",
    "band_empty.json": _table(band_m=[]),
    "band_number.json": _table(band_m=35),
    "band_text.json": _table(band_m="x"),
    "band_nan.json": _table(band_m=[float("nan"), 205.0]),
    "speed_negative.json": _table(current_m_s=[-1.2, 1.6, 2.0, 2.2]),
    "depth_negative.json": _table(depth_m=[-40.0, 50.0, 75.0, 100.0]),
    "hs_repeated.json": _table(hs_m=[0.0, 2.0, 2.0, 5.0]),
    "no_bin.nc": _no_bin_nc,
})
for _name in ("band_empty", "band_number", "band_text", "band_nan", "speed_negative",
              "depth_negative", "hs_repeated"):
    FILES[f"{_name}.toml"] = _floor_toml(f"{_name}.json")

STUDY = ["study", "--hours", "1", "--out", "o", "--quiet"]

CASES += [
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
        content = FILES.get(name)
        if content is None:
            _make(folder, [name])
        elif callable(content):
            content(folder / name)
        else:
            (folder / name).write_text(content)


def _shipped_fields() -> Path:
    from mcttool.ocean.default_data import DATA_DIR

    return Path(DATA_DIR)


@pytest.mark.parametrize("argv, needs, expected", [c[1:] for c in CASES + GUARDS],
                         ids=[c[0] for c in CASES + GUARDS])
def test_bad_input_is_one_line_exit_1_and_writes_nothing(argv, needs, expected, tmp_path,
                                                         monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    _make_files(work, needs)
    monkeypatch.chdir(work)
    shipped = _shipped_fields()         # --write-default would rewrite these
    before = _snapshot(work, shipped)
    rc = main(argv)
    assert_refused(rc, *capsys.readouterr(), expected, command=argv[0])
    assert _snapshot(work, shipped) == before       # nothing written or changed


def test_the_limits_admit_what_the_project_runs():
    """The new bounds leave room for the shipped examples and the paper's settings: the MPC's
    40-sample horizon, the 2 400-run noise sweep and a year of the default synthetic field."""
    from mcttool.control.mpc import MAX_HORIZON, MPCSettings
    from mcttool.ocean.cli import MAX_SYNTH_CELLS, SYNTH_DEFAULTS
    from mcttool.sweep.spec import MAX_RUNS, load_spec

    assert MPCSettings(u_eq=(0.5, 0.5, -2.0e5), N=MAX_HORIZON).N == MAX_HORIZON
    with pytest.raises(ValueError, match="output_scale = -1.0 m"):
        MPCSettings(u_eq=(0.5, 0.5, -2.0e5), output_scale=-1.0)
    root = Path(__file__).resolve().parents[2]
    assert len(load_spec(root / "examples" / "sweep_noise.toml").runs) <= MAX_RUNS
    year = round(366 * 86400 / SYNTH_DEFAULTS["dt"]) * (400 / SYNTH_DEFAULTS["dz"] + 1)
    assert year <= MAX_SYNTH_CELLS


def test_a_sweep_on_an_unreachable_scheduler_writes_nothing(tmp_path, monkeypatch, capsys):
    """The cluster named by --scheduler is reached before the output folder is made: where no
    scheduler listens the sweep fails on Dask's connect timeout with nothing written."""
    import dask

    (tmp_path / "s.toml").write_text(PLANNER_SWEEP + '[grid]\nplanner = ["fixed_50m"]\n')
    monkeypatch.chdir(tmp_path)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        rc = main(["sweep", "s.toml", "--out", "o", "--scheduler", "tcp://127.0.0.1:1"])
    assert_refused(rc, *capsys.readouterr(), ["Timed out trying to connect"], command="sweep")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_the_shipped_study_settings_stay_allowed():
    """The new bounds admit the study's and the plant's defaults and the shipped tables."""
    from mcttool.sim.response import TURBULENCE_TABLE_TI, DepthFloor
    from mcttool.sim.study import StudyConfig

    assert StudyConfig().plant_substep_s == 0.1
    assert StudyConfig(plant_substep_s=0.001).plant_substep_s == 0.001
    assert StudyConfig(plant_substep_s=0.05).plant_substep_s == 0.05
    for ti in (None, TURBULENCE_TABLE_TI):
        DepthFloor.for_ocean(None, ti)
