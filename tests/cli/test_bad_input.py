"""Bad input on every command: exit code 1, one line naming the value (and the allowed range),
no traceback, and nothing written or changed -- checked on a snapshot of the working folder.

Each case runs ``mcttool.cli.main`` in-process in a fresh folder holding the files it names.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcttool.cli import main

SHARED_RDI = Path("/work/shared/reference/data/RDI_test01.000")


# ---- files the cases refer to -------------------------------------------------------------------
def _field_nc(path: Path, seconds: float = 3 * 86400.0) -> None:
    """A small CF current field (what ``mcttool ocean qc`` writes), ``seconds`` long."""
    from mcttool.ocean.field import CurrentField

    n = max(2, int(seconds // 600) + 1)
    times = np.datetime64("2020-01-01T00:00:00", "ns") + np.arange(n) * np.timedelta64(600, "s")
    depths = np.arange(0.0, 301.0, 10.0)
    speed = np.tile(np.linspace(1.8, 0.2, depths.size), (n, 1))
    ds = xr.Dataset({"speed": (("time", "depth"), speed, {"units": "m s-1"})},
                    coords={"time": times, "depth": ("depth", depths, {"units": "m"})})
    CurrentField(ds).to_netcdf(path)


def _no_latitude_nc(path: Path) -> None:
    """A field whose record does not say where it was taken (site_latitude NaN)."""
    from mcttool.ocean.field import CurrentField

    _field_nc(path)
    field = CurrentField.from_netcdf(path)
    field.ds.attrs["site_latitude"] = float("nan")
    path.unlink()
    field.to_netcdf(path)


def _one_sample_nc(path: Path) -> None:
    """A field of one time sample (no time step, no span)."""
    from mcttool.ocean.field import CurrentField

    depths = np.arange(0.0, 301.0, 10.0)
    ds = xr.Dataset({"speed": (("time", "depth"), np.linspace(1.8, 0.2, depths.size)[None, :],
                               {"units": "m s-1"})},
                    coords={"time": [np.datetime64("2020-01-01T00:00:00", "ns")],
                            "depth": ("depth", depths, {"units": "m"})})
    CurrentField(ds).to_netcdf(path)


def _hole_nc(path: Path) -> None:
    """A 3-day field whose 100 m bin holds no valid sample."""
    from mcttool.ocean.field import CurrentField

    _field_nc(path)
    field = CurrentField.from_netcdf(path)
    field.ds["speed"].values[:, list(field.depths).index(100.0)] = np.nan
    path.unlink()
    field.to_netcdf(path)


def _zeros_nc(path: Path) -> None:
    """A 3-day field whose every speed is 0 (the reference fill of a record QC emptied)."""
    from mcttool.ocean.field import CurrentField

    _field_nc(path)
    field = CurrentField.from_netcdf(path)
    field.ds["speed"].values[:] = 0.0
    path.unlink()
    field.to_netcdf(path)


def _surface_gap_nc(path: Path) -> None:
    """A 3-day field with one missing cell at 0 m, above the planning depths."""
    from mcttool.ocean.field import CurrentField

    _field_nc(path)
    field = CurrentField.from_netcdf(path)
    field.ds["speed"].values[5, 0] = np.nan
    path.unlink()
    field.to_netcdf(path)


def _partial_direction_nc(path: Path) -> None:
    """A 3-day field with complete speeds whose east and north miss one cell."""
    from mcttool.ocean.field import CurrentField

    _field_nc(path)
    field = CurrentField.from_netcdf(path)
    east = np.zeros(field.ds["speed"].shape)
    east[7, 3] = np.nan
    field.ds["east"] = (("time", "depth"), east, {"units": "m s-1"})
    field.ds["north"] = (("time", "depth"), field.ds["speed"].values.copy(), {"units": "m s-1"})
    path.unlink()
    field.to_netcdf(path)


def _truncated_nc(path: Path) -> None:
    _field_nc(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _ten_second_nc(path: Path) -> None:
    _field_nc(path, seconds=0.0)


def _truncated_rdi(path: Path) -> None:
    path.write_bytes(SHARED_RDI.read_bytes()[:1000])


def _sweep_folder(path: Path) -> None:
    """What ``mcttool sweep`` leaves: runs/ and a summary (no study manifest)."""
    (path / "runs").mkdir(parents=True)
    (path / "runs" / "0123456789abcdef.nc").write_bytes(b"CDF\x01 a finished sweep run")
    (path / "sweep_summary.json").write_text("{}\n")


QUICK = 'profiles = ["low"]\nplanners = ["fixed_50m"]\nforecaster = "noisy_truth"\njobs = 1\n'
PLANNER_SWEEP = 'kind = "planner"\n[base]\nforecaster = "noisy_truth"\nprofiles = ["low"]\nhours = 6\n'
CLOSED_SWEEP = PLANNER_SWEEP.replace('"planner"', '"closed_loop"', 1)
GP_STUB = '{"format": "mcttool-gp-1", "settings": {}}'

FILES = {
    "dir/": None,                                   # a folder
    "afile.txt": "I am a file\n",
    "both.toml": "m_b = 5.0\n[params]\nV_tank = 30.0\n",
    "bool.toml": "m_b = true\n",
    "list.toml": "m_b = [1.0, 2.0]\n",
    "str.toml": 'm_b = "heavy"\n',
    "ncable.toml": "n_cable = 5.5\n",
    "nstrips.toml": "n_strips = true\n",
    "unknown.toml": "m_bb = 4.0\n",
    "broken.toml": "m_b = = 4\n",
    "negative.toml": "m_b = -5.0\n",
    "switch.toml": "sw_cable_as_coded = 0.5\n",
    "coeffs.toml": "cp_coeffs = [1.0, 2.0]\n",
    "coeffs_str.toml": 'cp_coeffs = ["a", "b"]\n',
    "physics.toml": 'physics = "quantum"\n',
    "ptable.toml": "params = 3\n",
    "small_rotor.toml": "R_rotor = 4.0\n",
    "hours_str.toml": 'hours = "2"\n',
    "no_profiles.toml": "profiles = []\n",
    "no_planners.toml": "planners = []\n",
    "profiles_str.toml": 'profiles = "low"\n',
    "day3.toml": "day = 3\n",
    "day_frac.toml": "day = 21.5\n",
    "planner_bad.toml": 'planners = ["sideways"]\n',
    "noise.toml": "noise_fraction = 1.5\n",
    "start_deep.toml": "start_depth_m = 400.0\n",
    "seed_neg.toml": "seed = -1\n",
    "study_both.toml": "hours = 2\n[study]\nday = 22\n",
    "mpc_key.toml": "[mpc]\nhorizon = 10\n",
    "data_missing.toml": 'profiles = ["site"]\ndata = { site = "missing.nc" }\n',
    "data_short.toml": 'profiles = ["site"]\nday = 1\ndata = { site = "short.nc" }\n',
    "data_trunc.toml": 'profiles = ["site"]\nday = 1\ndata = { site = "trunc.nc" }\n',
    "data_partial_direction.toml": 'profiles = ["site"]\nday = 1\nhours = 1\nforecaster = '
                                   '"persistence"\nplanners = ["fixed_50m"]\n'
                                   'data = { site = "partial_direction.nc" }\n',
    "data_speed_uv.toml": 'profiles = ["site"]\nday = 1\nhours = 1\nforecaster = "gp_uv"\n'
                          'planners = ["fixed_50m"]\ndata = { site = "field.nc" }\n',
    "data_gap.toml": 'profiles = ["site"]\nday = 1\nhours = 1\nforecaster = "noisy_truth"\n'
                      'planners = ["fixed_50m"]\ndata = { site = "surface_gap.nc" }\n',
    "data_nolat_uv.toml": 'profiles = ["site"]\nday = 1\nhours = 1\nforecaster = "gp_uv"\n'
                          'planners = ["fixed_50m"]\ndata = { site = "nolat.nc" }\n',
    "model_missing.toml": 'model = "missing.zip"\n',
    "forecaster.toml": 'forecaster = "crystal ball"\n',
    "lowpass_bool.toml": "truth_lowpass_s = true\n",
    "planners_twice.toml": 'planners = ["dqn", "dqn"]\n',
    "start_hour.toml": "start_hour = 25.0\n",
    "jobs_str.toml": 'jobs = "all"\n',
    "opt_name.toml": "[options.supervisr]\nz_min_m = 30.0\n",
    "opt_key.toml": "[options.supervisor]\nz_min = 30.0\n",
    "opt_part_key.toml": "[options.gp]\nlength_scale = 3.0\n",
    "opt_given_key.toml": "[options.persistence]\nseed = 3\n",
    "opt_no_options.toml": "[options.oracle]\nhorizon_steps = 6\n",
    "opt_part_type.toml": "[options.gp]\nfit_cache = 1\n",
    "opt_type.toml": '[options.supervisor]\nz_min_m = "shallow"\n',
    "opt_noise.toml": 'forecaster = "noisy_truth"\n[options.noisy_truth]\nnoise_fraction = 2.0\n',
    "opt_horizon.toml": '[options.rh_dp]\nhorizon_steps = 0\n',
    "opt_samples.toml": '[options.sample_dp]\nn_samples = 0\n',
    "opt_smooth.toml": '[options.persistence]\nsmooth_s = -60.0\n',
    "opt_design.toml": '[options.tracking]\ndesign_depth = 400.0\n',
    "opt_model.toml": '[options.dqn]\nmodel = "missing.zip"\n',
    "opt_ti.toml": "[options.turbulence]\nintensity = 2.0\n",
    "opt_table.toml": '[options.depth_floor]\ntable = "mine.json"\n',
    "turb_037.toml": QUICK + "turbulence = true\n[options.turbulence]\nintensity = 0.37\n",
    "table_text.toml": QUICK + '[options.depth_floor]\ntable = "afile.txt"\n',
    "mpc_len.toml": "mpc = { r_delta = [1.0] }\n",
    "mpc_type.toml": 'mpc = { depth_rate_max = "fast" }\n',
    "mpc_ts.toml": QUICK + "mpc = { Ts = 7.0 }\n",
    "quick.toml": QUICK,
    "sw_ok.toml": PLANNER_SWEEP + "[grid]\nseed = [1, 2]\n",
    "sw_seed.toml": PLANNER_SWEEP + "[grid]\nseed = [1.5, 2.5]\n",
    "sw_vtank_str.toml": CLOSED_SWEEP + '[grid.params]\nV_tank = ["big", "small"]\n',
    "sw_ncable.toml": CLOSED_SWEEP + "[grid.params]\nn_cable = [5.5, 6.5]\n",
    "sw_vtank_neg.toml": CLOSED_SWEEP + "[grid.params]\nV_tank = [-1.0, 30.0]\n",
    "sw_hours_str.toml": PLANNER_SWEEP.replace("hours = 6", 'hours = "6"'),
    "sw_empty_axis.toml": PLANNER_SWEEP + "[grid]\nseed = []\n",
    "sw_uniform.toml": PLANNER_SWEEP + "[random]\nn = 3\nnoise_fraction = {uniform = [1, 0]}\n",
    "sw_unknown.toml": PLANNER_SWEEP + "frobnicate = 1\n",
    "sw_kind.toml": PLANNER_SWEEP.replace('"planner"', '"fast"', 1),
    "sw_planner_int.toml": PLANNER_SWEEP + "[grid]\nplanner = [3, 4]\n",
    "sw_no_profiles.toml": PLANNER_SWEEP.replace('profiles = ["low"]', "profiles = []"),
    "sw_noise_bool.toml": PLANNER_SWEEP + "[grid]\nnoise_fraction = [true, false]\n",
    "sw_planning_str.toml": PLANNER_SWEEP + '[grid.planning]\ndz_m = ["ten", "five"]\n',
    "sw_planning_tp.toml": PLANNER_SWEEP + '[grid.planning]\nt_p_s = [3600.0, 14400.0]\n',
    "sw_mpc_planner.toml": PLANNER_SWEEP + "[grid.mpc]\nN = [10, 20]\n",
    "sw_design_seed.toml": PLANNER_SWEEP + "[random]\nn = 2\ndesign_seed = -1\n"
                           "noise_fraction = {uniform = [0, 0.1]}\n",
    "empty.000": b"",
    "noise.000": bytes(range(256)) * 2,
    "empty.nc": b"",
    "text.nc": "hello\n",
    "trunc.nc": _truncated_nc,
    "hole.nc": _hole_nc,
    "one.nc": _one_sample_nc,
    "zeros.nc": _zeros_nc,
    "surface_gap.nc": _surface_gap_nc,
    "nolat.nc": _no_latitude_nc,
    "short.nc": _ten_second_nc,
    "ms.csv": "time,depth,speed\n1700000000000,10,1.2\n1700000600000,10,1.3\n",
    "cms.csv": "time,depth,speed\n2020-01-01T00:00,10,120\n2020-01-01T00:10,10,130\n",
    "data.xyz": "1 2 3\n",
    "gp_bad.json": "{not json",
    "gp_stub.json": GP_STUB,
    "model.txt": "not a model\n",
    "binary.toml": b"\x89HDF\r\n\x1a\n",
    "field.nc": _field_nc,
    "partial_direction.nc": _partial_direction_nc,
}

# (id, argv, files the case needs, substrings of the message)
CASES = [
    # -- argument errors (argparse): exit 1 like every bad input ------------------------------
    ("arg-float", ["trim", "--current", "abc"], [], ["--current", "'abc'"]),
    ("arg-exclusive", ["trim", "--depth", "50", "--fill", "0.5"], [], ["--fill", "--depth"]),
    ("arg-choice", ["simulate", "--cable", "rope"], [], ["'rope'"]),
    ("build-cable", ["build", "--cable", "rope"], [], ["'rope'", "lumped, quasi_static"]),
    ("arg-int", ["study", "paper", "--jobs", "x"], [], ["--jobs", "'x'"]),
    ("arg-command", ["fly"], [], ["'fly'"]),
    ("arg-unknown", ["trim", "--bogus"], [], ["--bogus"]),
    ("arg-train-no-out", ["plan", "train"], [], ["--out"]),
    ("arg-qc-no-input", ["ocean", "qc"], [], ["input"]),
    ("arg-sweep-no-spec", ["sweep"], [], ["SPEC.toml"]),
    ("arg-track-no-scenario", ["track"], [], ["--scenario"]),
    # -- operating point and simulation ---------------------------------------------------------
    ("trim-depth-shallow", ["trim", "--depth", "0.5"], [], ["--depth 0.5 m", "[10, 315]"]),
    ("trim-depth-seabed", ["trim", "--depth", "400"], [], ["--depth 400 m", "[10, 315]"]),
    ("trim-depth-params", ["trim", "--depth", "3", "--params", "small_rotor.toml"],
     ["small_rotor.toml"], ["--depth 3 m", "[4, 321]"]),
    # the rotor disc stays above the seabed: a hub 0.1 m above it was accepted and trimmed
    ("trim-depth-rotor-seabed", ["trim", "--current", "3", "--depth", "324.9"], [],
     ["--depth 324.9 m", "[10, 315]"]),
    ("trim-direction", ["trim", "--direction", "1000"], [], ["--direction 1000", "[0, 360)"]),
    # too weak a current to hold the depth: Newton stalls at fills below 0, said as such
    ("trim-weak-current", ["trim", "--current", "0.2", "--depth", "50"], [],
     ["holding 50 m at 0.2 m/s", "outside [0, 1]", "B_f = -0.0"]),
    ("trim-direction-neg", ["trim", "--direction", "-10"], [], ["--direction -10", "[0, 360)"]),
    ("trim-direction-360", ["trim", "--direction", "360"], [], ["--direction 360", "[0, 360)"]),
    ("trim-current-neg", ["trim", "--current", "-1"], [], ["--current -1", "[0, 4]"]),
    ("trim-current-big", ["trim", "--current", "9"], [], ["--current 9", "[0, 4]"]),
    ("trim-current-nan", ["trim", "--current", "nan"], [], ["--current nan"]),
    ("trim-current-inf", ["trim", "--current", "inf"], [], ["--current inf"]),
    ("trim-shear", ["trim", "--shear", "0.5"], [], ["--shear 0.5", "[-0.1, 0.1]"]),
    ("trim-fill", ["trim", "--fill", "1.5"], [], ["--fill 1.5", "[0, 1]"]),
    ("linearize-depth", ["linearize", "--depth", "1000"], [], ["--depth 1000", "[10, 315]"]),
    ("sim-dt-zero", ["simulate", "--dt", "0"], [], ["--dt 0 s", "(0, 600]"]),
    ("sim-dt-neg", ["simulate", "--dt", "-2"], [], ["--dt -2 s"]),
    ("sim-duration-zero", ["simulate", "--duration", "0"], [], ["--duration 0 s", "(0, 86400]"]),
    ("sim-duration-huge", ["simulate", "--duration", "1e9"], [], ["--duration 1e+09 s"]),
    ("sim-duration-steps", ["simulate", "--duration", "10", "--dt", "3"], [],
     ["--duration 10 s", "--dt 3 s"]),
    ("sim-fill-step-up", ["simulate", "--fill-step", "0.9"], [],
     ["--fill-step +0.9", "out of [0, 1]", "allowed [-0.5"]),
    ("sim-fill-step-down", ["simulate", "--fill-step", "-0.6"], [], ["--fill-step -0.6"]),
    ("sim-out-dir", ["simulate", "--out", "dir"], ["dir/"], ["--out dir", "is a folder"]),
    ("sim-out-under-file", ["simulate", "--out", "afile.txt/run.nc"], ["afile.txt"],
     ["afile.txt", "is a file, not a folder"]),
    ("calibrate-nfev", ["calibrate", "--max-nfev", "0"], [], ["--max-nfev 0"]),
    ("calibrate-names-empty", ["calibrate", "--names", ""], [],
     ["--names is given an empty value ''"]),
    # an empty path would be read as ".", the current folder
    ("regen-out-empty", ["regen", "--check", "--out", ""], [], ["--out is given an empty value"]),
    ("describe-empty", ["ocean", "describe", ""], [], ["argument 3 is empty"]),
    ("study-out-equals-empty", ["study", "--out="], [], ["--out is given an empty value"]),
    ("calibrate-names-commas", ["calibrate", "--names", " , "], [], ["--names ' , '"]),
    ("calibrate-out-dir", ["calibrate", "--out", "dir"], ["dir/"], ["--out dir", "folder"]),
    # -- parameter files --------------------------------------------------------------------
    ("params-both", ["trim", "--params", "both.toml"], ["both.toml"],
     ["both.toml", "['m_b']", "[params]"]),
    ("params-bool", ["trim", "--params", "bool.toml"], ["bool.toml"],
     ["bool.toml", "m_b = True", "number"]),
    ("params-list", ["trim", "--params", "list.toml"], ["list.toml"],
     ["list.toml", "m_b = [1.0, 2.0]", "number"]),
    ("params-str", ["trim", "--params", "str.toml"], ["str.toml"], ["m_b = 'heavy'"]),
    ("params-ncable", ["trim", "--params", "ncable.toml"], ["ncable.toml"],
     ["n_cable = 5.5", "integer"]),
    ("params-nstrips", ["trim", "--params", "nstrips.toml"], ["nstrips.toml"],
     ["n_strips = True", "integer"]),
    ("params-unknown", ["trim", "--params", "unknown.toml"], ["unknown.toml"], ["'m_bb'"]),
    ("params-toml", ["trim", "--params", "broken.toml"], ["broken.toml"],
     ["broken.toml", "not valid TOML"]),
    ("params-missing", ["trim", "--params", "nothere.toml"], [], ["nothere.toml",
                                                                  "does not exist"]),
    ("params-negative", ["trim", "--params", "negative.toml"], ["negative.toml"],
     ["m_b = -5", "> 0"]),
    ("params-switch", ["trim", "--params", "switch.toml"], ["switch.toml"],
     ["sw_cable_as_coded = 0.5", "0 or 1"]),
    ("params-coeffs", ["trim", "--params", "coeffs.toml"], ["coeffs.toml"],
     ["cp_coeffs", "7 coefficients"]),
    ("params-coeffs-str", ["trim", "--params", "coeffs_str.toml"], ["coeffs_str.toml"],
     ["cp_coeffs = ['a', 'b']", "numbers"]),
    ("params-physics", ["trim", "--params", "physics.toml"], ["physics.toml"],
     ["physics = 'quantum'"]),
    ("params-table", ["trim", "--params", "ptable.toml"], ["ptable.toml"],
     ["params = 3", "table"]),
    ("params-on-track", ["track", "--scenario", "step-down", "--params", "ncable.toml"],
     ["ncable.toml"], ["n_cable = 5.5"]),
    # -- scenario files and the study ---------------------------------------------------------
    ("study-hours-str", ["study", "--scenario", "hours_str.toml"], ["hours_str.toml"],
     ["hours_str.toml", "hours = '2'", "number"]),
    ("study-profiles-empty", ["study", "--scenario", "no_profiles.toml"], ["no_profiles.toml"],
     ["profiles = []", "non-empty"]),
    ("study-planners-empty", ["study", "--scenario", "no_planners.toml"], ["no_planners.toml"],
     ["planners = []"]),
    ("study-profiles-str", ["study", "--scenario", "profiles_str.toml"], ["profiles_str.toml"],
     ["profiles = 'low'"]),
    ("study-day3", ["study", "--scenario", "day3.toml"], ["day3.toml"], ["day 3", "held-out"]),
    ("study-day-frac", ["study", "--scenario", "day_frac.toml"], ["day_frac.toml"],
     ["day = 21.5", "integer"]),
    ("study-planner", ["study", "--scenario", "planner_bad.toml"], ["planner_bad.toml"],
     ["'sideways'"]),
    ("study-noise", ["study", "--scenario", "noise.toml"], ["noise.toml"],
     ["noise_fraction = 1.5", "[0, 1)"]),
    ("study-start-depth", ["study", "--scenario", "start_deep.toml"], ["start_deep.toml"],
     ["start_depth_m = 400", "[10, 315]"]),
    ("study-seed", ["study", "--scenario", "seed_neg.toml"], ["seed_neg.toml"], ["seed = -1"]),
    ("study-both", ["study", "--scenario", "study_both.toml"], ["study_both.toml"],
     ["['hours']", "[study]"]),
    ("study-mpc-key", ["study", "--scenario", "mpc_key.toml"], ["mpc_key.toml"], ["'horizon'"]),
    ("study-data-missing", ["study", "--scenario", "data_missing.toml"], ["data_missing.toml"],
     ["missing.nc", "does not exist"]),
    ("study-data-short", ["study", "--scenario", "data_short.toml"],
     ["data_short.toml", "short.nc"], ["short.nc", "record spans 0..0.1667 h", "needs up to 48 h"]),
    ("study-data-trunc", ["study", "--scenario", "data_trunc.toml"],
     ["data_trunc.toml", "trunc.nc"], ["trunc.nc", "could not be read"]),
    # the two-component GP, like the speed GP, needs the site's latitude (inertial period)
    ("study-data-latitude-uv", ["study", "--scenario", "data_nolat_uv.toml"],
     ["data_nolat_uv.toml", "nolat.nc"], ["nolat.nc", "site latitude is unknown"]),
    ("study-data-surface-gap", ["study", "--scenario", "data_gap.toml"],
     ["data_gap.toml", "surface_gap.nc"], ["surface_gap.nc", "1 cell(s) missing in 0..300 m",
                                           "0.8333 h, 0 m"]),
    ("study-data-partial-direction", ["study", "--scenario", "data_partial_direction.toml"],
     ["data_partial_direction.toml", "partial_direction.nc"],
     ["partial_direction.nc", "missing at 1 of", "current_direction = false"]),
    ("study-data-direction-uv", ["study", "--scenario", "data_speed_uv.toml"],
     ["data_speed_uv.toml", "field.nc"], ["field.nc", "has no direction", "'gp_uv'"]),
    ("study-model", ["study", "--scenario", "model_missing.toml"], ["model_missing.toml"],
     ["missing.zip"]),
    ("study-forecaster", ["study", "--scenario", "forecaster.toml"], ["forecaster.toml"],
     ["'crystal ball'"]),
    ("study-lowpass-bool", ["study", "--scenario", "lowpass_bool.toml"], ["lowpass_bool.toml"],
     ["truth_lowpass_s = True"]),
    ("study-planners-twice", ["study", "--scenario", "planners_twice.toml"],
     ["planners_twice.toml"], ["['dqn', 'dqn']", "twice"]),
    ("study-start-hour", ["study", "--scenario", "start_hour.toml"], ["start_hour.toml"],
     ["start_hour = 25", "[0, 24)"]),
    ("study-jobs-str", ["study", "--scenario", "jobs_str.toml"], ["jobs_str.toml"],
     ["jobs = 'all'", "integer"]),
    # an [options.NAME] table is checked before any run: misspelt, it would be ignored
    ("study-options-name", ["study", "--scenario", "opt_name.toml"], ["opt_name.toml"],
     ["[options.supervisr] names no part", "'supervisor'"]),
    ("study-options-key", ["study", "--scenario", "opt_key.toml"], ["opt_key.toml"],
     ["[options.supervisor] key(s) ['z_min']", "'z_min_m'"]),
    # a shipped part's table holds only what its factory takes
    ("study-options-part-key", ["study", "--scenario", "opt_part_key.toml"],
     ["opt_part_key.toml"], ["[options.gp] key(s) ['length_scale']", "takes ['fit_cache']"]),
    ("study-options-given-key", ["study", "--scenario", "opt_given_key.toml"],
     ["opt_given_key.toml"], ["[options.persistence] key(s) ['seed']", "set by the run"]),
    ("study-options-no-options", ["study", "--scenario", "opt_no_options.toml"],
     ["opt_no_options.toml"], ["[options.oracle]", "'oracle' takes no options"]),
    ("study-options-part-type", ["study", "--scenario", "opt_part_type.toml"],
     ["opt_part_type.toml"], ["[options.gp]: fit_cache = 1", "true or false"]),
    # an option's value is checked by the part's own check_values before any run (it failed
    # in every run, after the trims and the GP fit)
    ("study-options-value-forecaster", ["study", "--scenario", "opt_noise.toml"],
     ["opt_noise.toml"], ["[options.noisy_truth]: noise_fraction = 2.0", "[0, 1)"]),
    ("study-options-value-horizon", ["study", "--scenario", "opt_horizon.toml"],
     ["opt_horizon.toml"], ["[options.rh_dp]: horizon_steps = 0", ">= 1"]),
    ("study-options-value-samples", ["study", "--scenario", "opt_samples.toml"],
     ["opt_samples.toml"], ["[options.sample_dp]: n_samples = 0", ">= 1"]),
    ("study-options-value-persistence", ["study", "--scenario", "opt_smooth.toml"],
     ["opt_smooth.toml"], ["[options.persistence]: smooth_s = -60.0", "> 0"]),
    ("study-options-value-controller", ["study", "--scenario", "opt_design.toml"],
     ["opt_design.toml"], ["[options.tracking]: design_depth = 400.0", "(0, 325)"]),
    ("study-options-value-model", ["study", "--scenario", "opt_model.toml"],
     ["opt_model.toml"], ["[options.dqn]: model = 'missing.zip'", "does not exist"]),
    ("study-options-type", ["study", "--scenario", "opt_type.toml"], ["opt_type.toml"],
     ["z_min_m = 'shallow'", "number"]),
    ("study-options-ti", ["study", "--scenario", "opt_ti.toml"], ["opt_ti.toml"],
     ["intensity 2.0", "[0, 1]"]),
    ("study-options-table", ["study", "--scenario", "opt_table.toml"], ["opt_table.toml"],
     ["table = 'mine.json'", "no such response-table file"]),
    # the depth floor's table is read before any run: without one made at TI 0.37 every run
    # failed after the output was staged
    ("study-turbulence-table", ["study", "--scenario", "turb_037.toml", "--hours", "1"],
     ["turb_037.toml"], ["depth_floor: no response table ships for turbulence intensity 0.37"]),
    ("study-table-not-json", ["study", "--scenario", "table_text.toml", "--hours", "1"],
     ["table_text.toml", "afile.txt"], ["response table afile.txt: not a JSON file"]),
    ("study-mpc-length", ["study", "--scenario", "mpc_len.toml"], ["mpc_len.toml"],
     ["r_delta = [1.0]", "3 finite numbers >= 0"]),
    ("study-mpc-type", ["study", "--scenario", "mpc_type.toml"], ["mpc_type.toml"],
     ["depth_rate_max = 'fast'", "number"]),
    # a sample time that does not divide the 1 h planning step would replan every 514 x 7 s
    ("study-mpc-ts", ["study", "--scenario", "mpc_ts.toml", "--hours", "7"], ["mpc_ts.toml"],
     ["mpc.Ts = 7 s", "must divide the planning step of 3600 s"]),
    ("study-scenario-missing", ["study", "--scenario", "nothere.toml"], [], ["nothere.toml"]),
    ("study-out-file", ["study", "--out", "afile.txt", "--scenario", "quick.toml"],
     ["afile.txt", "quick.toml"], ["--out afile.txt", "is a file"]),
    ("study-out-sweep", ["study", "--out", "sweep-out", "--scenario", "quick.toml", "--hours",
                         "1"], ["sweep-out", "quick.toml"],
     ["sweep-out", "not an mcttool study", "--force"]),
    ("study-out-user", ["study", "--out", "dir", "--scenario", "quick.toml", "--hours", "1"],
     ["dir/", "dir/notes.txt", "quick.toml"], ["--out dir", "not an mcttool study"]),
    ("study-out-here", ["study", "--out", ".", "--scenario", "quick.toml", "--hours", "1"],
     ["quick.toml"], ["--out . is the current folder", "--out study-out"]),
    ("study-out-above", ["study", "--out", "..", "--scenario", "quick.toml", "--hours", "1"],
     ["quick.toml"], ["--out .. is the current folder or one above it"]),
    ("design-point-options", ["study", "design-point", "--hours", "2", "--out", "dp"], [],
     ["--hours, --out apply to study paper, not design-point"]),
    ("study-which", ["study", "fly"], [], ["argument STUDY: invalid choice: 'fly'",
                                           "'paper', 'design-point'"]),
    ("study-hours-zero", ["study", "--hours", "0"], [], ["--hours 0 h", "(0, 48]"]),
    ("study-hours-big", ["study", "--hours", "100"], [], ["--hours 100 h", "(0, 48]"]),
    ("study-jobs-zero", ["study", "--jobs", "0"], [], ["--jobs 0"]),
    # -- sweep specs: every run's values checked before the first run -------------------------
    ("sweep-seed-float", ["sweep", "sw_seed.toml", "--serial"], ["sw_seed.toml"],
     ["seed = 1.5", "integer"]),
    ("sweep-param-str", ["sweep", "sw_vtank_str.toml", "--serial"], ["sw_vtank_str.toml"],
     ["params.V_tank = 'big'", "number"]),
    ("sweep-ncable", ["sweep", "sw_ncable.toml", "--serial"], ["sw_ncable.toml"],
     ["params.n_cable = 5.5", "integer"]),
    ("sweep-param-range", ["sweep", "sw_vtank_neg.toml", "--serial"], ["sw_vtank_neg.toml"],
     ["V_tank = -1", "> 0"]),
    ("sweep-hours-str", ["sweep", "sw_hours_str.toml", "--serial"], ["sw_hours_str.toml"],
     ["hours = '6'"]),
    ("sweep-empty-axis", ["sweep", "sw_empty_axis.toml", "--serial"], ["sw_empty_axis.toml"],
     ["seed", "no values"]),
    ("sweep-uniform", ["sweep", "sw_uniform.toml", "--serial"], ["sw_uniform.toml"],
     ["noise_fraction", "low must be < high"]),
    ("sweep-unknown", ["sweep", "sw_unknown.toml", "--serial"], ["sw_unknown.toml"],
     ["'frobnicate'"]),
    ("sweep-kind", ["sweep", "sw_kind.toml", "--serial"], ["sw_kind.toml"], ["'fast'"]),
    ("sweep-planner-int", ["sweep", "sw_planner_int.toml", "--serial"],
     ["sw_planner_int.toml"], ["planner = 3", "string"]),
    ("sweep-profiles-empty", ["sweep", "sw_no_profiles.toml", "--serial"],
     ["sw_no_profiles.toml"], ["profiles = []"]),
    ("sweep-noise-bool", ["sweep", "sw_noise_bool.toml", "--serial"], ["sw_noise_bool.toml"],
     ["noise_fraction = True", "number"]),
    ("sweep-planning-str", ["sweep", "sw_planning_str.toml", "--serial"],
     ["sw_planning_str.toml"], ["planning.dz_m = 'ten'"]),
    # the run's own planning step, not the default one, decides whether its hours are whole
    ("sweep-planning-step", ["sweep", "sw_planning_tp.toml", "--serial"],
     ["sw_planning_tp.toml"], ["planning.t_p_s = 14400.0", "hours = 6", "planning steps of 4 h"]),
    ("sweep-mpc-on-planner", ["sweep", "sw_mpc_planner.toml", "--serial"],
     ["sw_mpc_planner.toml"], ["[mpc]", "'planner'"]),
    ("sweep-missing", ["sweep", "nothere.toml"], [], ["nothere.toml", "does not exist"]),
    ("sweep-out-file", ["sweep", "sw_ok.toml", "--out", "afile.txt", "--serial"],
     ["sw_ok.toml", "afile.txt"], ["--out afile.txt", "is a file"]),
    ("sweep-design-seed", ["sweep", "sw_design_seed.toml", "--serial"], ["sw_design_seed.toml"],
     ["design_seed = -1", "integer >= 0"]),
    ("sweep-out-user", ["sweep", "sw_ok.toml", "--out", "o", "--serial"],
     ["sw_ok.toml", "o/sweep.nc"], ["--out o already holds sweep.nc", "--force"]),
    ("sweep-out-study", ["sweep", "sw_ok.toml", "--out", "o", "--serial"],
     ["sw_ok.toml", "o/mcttool-study.json"], ["--out o holds an mcttool study", "--force"]),
    ("sweep-workers", ["sweep", "sw_seed.toml", "--workers", "0"], ["sw_seed.toml"],
     ["--workers 0"]),
    # -- ocean files ----------------------------------------------------------------------------
    ("qc-empty-000", ["ocean", "qc", "empty.000"], ["empty.000"], ["empty.000",
                                                                   "not recognized"]),
    ("qc-noise-000", ["ocean", "qc", "noise.000"], ["noise.000"], ["noise.000",
                                                                   "not recognized"]),
    ("qc-empty-nc", ["ocean", "qc", "empty.nc"], ["empty.nc"], ["empty.nc", "not a NetCDF"]),
    ("qc-text-nc", ["ocean", "qc", "text.nc"], ["text.nc"], ["text.nc", "not a NetCDF"]),
    ("qc-trunc-nc", ["ocean", "qc", "trunc.nc"], ["trunc.nc"], ["trunc.nc",
                                                                "could not be read"]),
    ("qc-epoch-ms", ["ocean", "qc", "ms.csv"], ["ms.csv"], ["ms.csv", "1.7e+12",
                                                            "epoch milliseconds"]),
    ("qc-cm-s", ["ocean", "qc", "cms.csv"], ["cms.csv"], ["cms.csv", "130", "--units cm/s"]),
    ("qc-units-nc", ["ocean", "qc", "text.nc", "--units", "cm/s"], ["text.nc"],
     ["--units cm/s", "CSV"]),
    ("qc-missing", ["ocean", "qc", "nothere.nc"], [], ["nothere.nc", "does not exist"]),
    ("qc-extension", ["ocean", "qc", "data.xyz"], ["data.xyz"], ["data.xyz", "'.xyz'"]),
    ("qc-error-velocity", ["ocean", "qc", "ms.csv", "--max-error-velocity", "0"], ["ms.csv"],
     ["--max-error-velocity 0"]),
    ("qc-out-dir", ["ocean", "qc", "ms.csv", "--out", "dir"], ["ms.csv", "dir/"],
     ["--out dir", "folder"]),
    ("synth-days", ["ocean", "synth", "--days", "0"], [], ["--days 0", "[0.1, 366]"]),
    ("synth-dt", ["ocean", "synth", "--dt", "0"], [], ["--dt 0 s"]),
    ("synth-out-dir", ["ocean", "synth", "--days", "1", "--out", "dir"], ["dir/"],
     ["--out dir", "folder"]),
    ("synth-plot-dir-file", ["ocean", "synth", "--days", "1", "--plot-dir", "afile.txt"],
     ["afile.txt"], ["--plot-dir afile.txt", "is a file"]),
    ("fit-window", ["ocean", "fit", "--default", "low", "--window-days", "0"], [],
     ["--window-days 0"]),
    ("fit-iter", ["ocean", "fit", "--default", "low", "--max-iter", "0"], [], ["--max-iter 0"]),
    ("fit-no-input", ["ocean", "fit"], [], ["--default"]),
    ("forecast-model-bad", ["ocean", "forecast", "--default", "low", "--model", "gp_bad.json"],
     ["gp_bad.json"], ["gp_bad.json", "could not be read"]),
    ("forecast-model-stub", ["ocean", "forecast", "--default", "low", "--model",
                             "gp_stub.json"], ["gp_stub.json"], ["gp_stub.json"]),
    ("forecast-horizon", ["ocean", "forecast", "--default", "low", "--model", "gp_stub.json",
                          "--horizon-hours", "0"], ["gp_stub.json"], ["--horizon-hours 0"]),
    ("forecast-model-missing", ["ocean", "forecast", "--default", "low", "--model", "no.json"],
     [], ["no.json"]),
    # -- planner ------------------------------------------------------------------------------
    ("train-shipped", ["plan", "train", "--out", "SHIPPED"], [], ["dqn_default.zip",
                                                                   "shipped", "--force"]),
    ("train-noise-gp", ["plan", "train", "--out", "m.zip", "--forecaster", "gp", "--noise",
                        "0.1"], [], ["--noise 0.1 applies to --forecaster noisy_truth", "'gp'"]),
    ("train-not-zip", ["plan", "train", "--out", "model.txt"], [], ["--out model.txt", ".zip"]),
    ("train-out-dir", ["plan", "train", "--out", "dir"], ["dir/"], ["--out dir", "folder"]),
    ("train-timesteps", ["plan", "train", "--out", "m.zip", "--timesteps", "0"], [],
     ["--timesteps 0"]),
    ("train-noise", ["plan", "train", "--out", "m.zip", "--forecaster", "noisy_truth",
                     "--noise", "1.5"], [],
     ["--noise 1.5", "[0, 1)"]),
    ("evaluate-day", ["plan", "evaluate", "--days", "5"], [], ["day 5", "held-out"]),
    ("evaluate-days-twice", ["plan", "evaluate", "--days", "40,41,40"], [],
     ["--days '40,41,40' lists day(s) [40] more than once"]),
    ("evaluate-days-text", ["plan", "evaluate", "--days", "a,b"], [], ["'a,b'"]),
    ("evaluate-model", ["plan", "evaluate", "--model", "missing.zip"], [], ["missing.zip"]),
    ("evaluate-noise", ["plan", "evaluate", "--noise", "-1"], [], ["--noise -1"]),
    # the shipped model's forecaster is the GP, which has no noise fraction
    ("evaluate-noise-gp", ["plan", "evaluate", "--noise", "0.1"], [],
     ["--noise 0.1 applies to the noisy_truth forecaster", "'gp' (the model's"]),
    ("evaluate-noise-persistence", ["plan", "evaluate", "--forecaster", "persistence",
                                    "--noise", "0.1"], [], ["--noise 0.1", "'persistence'"]),
    ("evaluate-out-file", ["plan", "evaluate", "--out", "afile.txt"], ["afile.txt"],
     ["--out afile.txt", "is a file"]),
    # -- tracking -----------------------------------------------------------------------------
    ("track-scenario", ["track", "--scenario", "sideways"], [], ["'sideways'"]),
    ("track-duration", ["track", "--scenario", "step-down", "--duration", "10"], [],
     ["--duration 10 s", "[200, 86400]"]),
    ("track-perturb", ["track", "--scenario", "step-down", "--perturb", "3"], [],
     ["factor 3", "[0.5, 1.5]"]),
    ("track-out-file", ["track", "--scenario", "step-down", "--out", "afile.txt"],
     ["afile.txt"], ["--out afile.txt", "is a file"]),
    ("track-turbulence", ["track", "--scenario", "sea-state", "--turbulence", "2"], [],
     ["--turbulence 2.0", "[0, 1]"]),
    ("track-turbulence-nan", ["track", "--response-table", "--out", "t.json", "--turbulence",
                              "nan"], [], ["--turbulence nan", "[0, 1]"]),
    ("track-turbulence-scenario", ["track", "--scenario", "step-down", "--turbulence", "0.1"],
     [], ["sea-state scenario", "'step-down'"]),
    ("track-table-jobs", ["track", "--response-table", "--out", "t.json", "--jobs", "0"], [],
     ["--jobs 0", "[1, inf)"]),
    ("track-jobs-scenario", ["track", "--scenario", "step-down", "--jobs", "2"], [],
     ["--jobs 2 applies to --response-table"]),
    ("track-current-range", ["track", "--scenario", "sea-state", "--current", "0"], [],
     ["--current 0", "(0, 4] m/s"]),
    ("track-current-nan", ["track", "--scenario", "sea-state", "--current", "nan"], [],
     ["--current nan", "(0, 4] m/s"]),
    ("track-current-scenario", ["track", "--scenario", "ramp", "--current", "2.0"], [],
     ["--current applies to the sea-state scenario", "'ramp'"]),
    ("track-table-exists", ["track", "--response-table", "--out", "table.json"], ["table.json"],
     ["table.json exists", "--force"]),
    ("track-table-scenario", ["track", "--response-table", "--out", "t.json", "--scenario",
                              "step-down", "--hs", "2"], [],
     ["--scenario, --hs: --response-table runs its own H_s x depth x current grid"]),
    ("track-table-params", ["track", "--response-table", "--out", "t.json", "--params",
                            "bool.toml"], ["bool.toml"], ["--params: --response-table"]),
    ("track-table-duration", ["track", "--response-table", "--out", "t.json", "--duration",
                              "5"], [], ["--duration 5 s", "[200, 86400]"]),
    ("track-table-dir", ["track", "--response-table", "--out", "dir", "--force"], ["dir/"],
     ["--out dir is a folder"]),
    ("track-controller", ["track", "--scenario", "step-down", "--controller", "pid"], [],
     ["--controller: controller 'pid' is not one of ['tracking']"]),
    ("track-controller-import", ["track", "--scenario", "ramp", "--controller", "nomod:pid"],
     [], ["--controller: controller 'nomod:pid': cannot import module 'nomod'"]),
    ("track-controller-sea", ["track", "--scenario", "sea-state", "--controller", "x:y"], [],
     ["--controller 'x:y' applies to step-down", "the sea-state scenario runs 'tracking'"]),
    ("track-seed", ["track", "--scenario", "step-down", "--seed", "-1"], [],
     ["--seed -1", "[0, 2**32 - 1]"]),
    ("track-perturb-sea", ["track", "--scenario", "sea-state", "--perturb", "1.2",
                           "--duration", "200"], [], ["--perturb 1.2", "sea-state scenario"]),
    ("track-hs-scenario", ["track", "--scenario", "step-down", "--hs", "2"], [],
     ["--hs", "sea-state scenario", "'step-down'"]),
    ("track-depth-scenario", ["track", "--scenario", "step-up", "--depth", "60"], [],
     ["--depth", "sea-state scenario", "'step-up'"]),
    ("track-supervisor-scenario", ["track", "--scenario", "ramp", "--no-supervisor"], [],
     ["--no-supervisor", "sea-state scenario"]),
    ("track-wave-dir-sea", ["track", "--scenario", "sea-state", "--wave-dir", "30"], [],
     ["--wave-dir 30", "--hs"]),
    ("track-wave-dir-range", ["track", "--scenario", "sea-state", "--hs", "1", "--wave-dir",
                              "1000"], [], ["--wave-dir 1000 deg", "[0, 360)"]),
    # -- outputs already on disk: replaced only with --force ----------------------------------
    ("sim-out-exists", ["simulate", "--out", "mine.nc"], ["mine.nc"],
     ["--out mine.nc exists", "--force"]),
    ("calibrate-out-exists", ["calibrate", "--out", "mine.toml"], ["mine.toml"],
     ["--out mine.toml exists", "--force"]),
    ("calibrate-default-exists", ["calibrate"], ["calibrated.toml"],
     ["--out calibrated.toml exists", "--force"]),
    ("synth-out-exists", ["ocean", "synth", "--days", "1", "--out", "mine.nc"], ["mine.nc"],
     ["--out mine.nc exists", "--force"]),
    ("synth-plot-dir-taken", ["ocean", "synth", "--days", "1", "--out", "new.nc", "--plot-dir",
                              "figs"], ["figs/profile.png"],
     ["--plot-dir figs already holds profile.png", "--force"]),
    ("qc-out-exists", ["ocean", "qc", "field.nc", "--out", "mine.nc"], ["field.nc", "mine.nc"],
     ["--out mine.nc exists", "--force"]),
    ("qc-default-out-exists", ["ocean", "qc", "field.nc"], ["field.nc", "ocean_qc.nc"],
     ["--out ocean_qc.nc exists", "--force"]),
    ("qc-plot-dir-taken", ["ocean", "qc", "field.nc", "--out", "new.nc", "--plot-dir", "figs"],
     ["field.nc", "figs/qc_time_depth.png"], ["qc_time_depth.png", "--force"]),
    ("fit-save-exists", ["ocean", "fit", "--default", "low", "--save", "mine.json"],
     ["mine.json"], ["--save mine.json exists", "--force"]),
    ("forecast-out-exists", ["ocean", "forecast", "--default", "low", "--model", "gp_stub.json",
                             "--out", "mine.nc"], ["gp_stub.json", "mine.nc"],
     ["--out mine.nc exists", "--force"]),
    ("forecast-plot-dir-taken", ["ocean", "forecast", "--default", "low", "--model",
                                 "gp_stub.json", "--out", "new.nc", "--plot-dir", "figs"],
     ["gp_stub.json", "figs/forecast.png"], ["--plot-dir figs already holds forecast.png"]),
    ("train-out-exists", ["plan", "train", "--out", "mine.zip"], ["mine.zip"],
     ["--out mine.zip exists", "--force"]),
    ("train-metadata-exists", ["plan", "train", "--out", "mine.zip"], ["mine.json"],
     ["mine.json exists", "--force"]),
    ("evaluate-out-taken", ["plan", "evaluate", "--out", "ev"], ["ev/evaluation.json"],
     ["--out ev already holds evaluation.json", "--force"]),
    ("track-out-taken", ["track", "--scenario", "step-down", "--out", "run"],
     ["run/results.nc", "run/depth.png"],
     ["--out run already holds depth.png, results.nc", "--force"]),
    # -- folders and binary files where a file is expected ------------------------------------
    ("regen-out-file", ["regen", "--out", "afile.txt"], ["afile.txt"],
     ["--out afile.txt is a file"]),
    ("regen-out-user", ["regen", "--out", "mine"], ["mine/manifest.json"],
     ["--out mine holds files but no manifest.json of mcttool regen", "--force"]),
    ("regen-out-under-file", ["regen", "--check", "--out", "afile.txt/gen"], ["afile.txt"],
     ["afile.txt", "is a file, not a folder"]),
    ("params-dir", ["trim", "--params", "dir"], ["dir/"], ["parameter file dir is a folder"]),
    ("params-binary", ["trim", "--params", "binary.toml"], ["binary.toml"],
     ["parameter file binary.toml", "not UTF-8"]),
    ("study-scenario-dir", ["study", "--scenario", "dir"], ["dir/"],
     ["scenario file dir is a folder"]),
    ("sweep-binary", ["sweep", "binary.toml"], ["binary.toml"],
     ["sweep spec binary.toml", "not UTF-8"]),
    ("qc-input-dir", ["ocean", "qc", "dir"], ["dir/"], ["input file dir is a folder"]),
    ("describe-input-dir", ["ocean", "describe", "dir"], ["dir/"], ["dir is a folder"]),
    ("describe-empty-bin", ["ocean", "describe", "hole.nc"], ["hole.nc"],
     ["hole.nc", "no valid sample at [100.0] m", "complete hourly profiles"]),
    ("describe-zeros", ["ocean", "describe", "zeros.nc"], ["zeros.nc"],
     ["zeros.nc", "every valid speed of the field is 0 m/s"]),
    ("describe-one-sample", ["ocean", "describe", "one.nc"], ["one.nc"],
     ["one.nc has 1 time sample(s)", ">= 24 h"]),
    # the file would be silently ignored for the shipped field
    ("describe-file-and-default", ["ocean", "describe", "one.nc", "--default", "low"],
     ["one.nc"], ["give a field file (one.nc) or --default low, not both"]),
    ("evaluate-model-dir", ["plan", "evaluate", "--model", "dir"], ["dir/"],
     ["--model dir is a folder"]),
    # -- ocean options checked before any reading or fitting ----------------------------------
    ("qc-units", ["ocean", "qc", "ms.csv", "--units", "furlongs"], ["ms.csv"],
     ["'furlongs'", "'ft/s'"]),
    ("qc-latitude", ["ocean", "qc", "cms.csv", "--site-latitude", "100"], ["cms.csv"],
     ["--site-latitude 100 deg", "[-90, 90]"]),
    ("qc-instrument-depth", ["ocean", "qc", "cms.csv", "--instrument-depth", "-5"],
     ["cms.csv"], ["--instrument-depth -5 m", "[0, 11000]"]),
    ("qc-bin-depth", ["ocean", "qc", "cms.csv", "--bin-depth", "-3"], ["cms.csv"],
     ["--bin-depth -3 m", "[0, 11000]"]),
    ("fit-train-days", ["ocean", "fit", "--default", "low", "--train-days", "0"], [],
     ["--train-days 0 days", "(0, inf)"]),
    ("synth-days-short", ["ocean", "synth", "--days", "0.05"], [], ["--days 0.05",
                                                                    "[0.1, 366]"]),
    ("synth-dt-separable", ["ocean", "synth", "--days", "1", "--dt", "30000"], [],
     ["--dt 30000 s", "[1, 21600]"]),
    ("synth-dt-section", ["ocean", "synth", "--kind", "section", "--days", "1", "--dt", "5000"],
     [], ["--dt 5000 s", "[1, 3600]"]),
    ("synth-zmax-section", ["ocean", "synth", "--kind", "section", "--days", "1", "--zmax",
                            "5"], [], ["--zmax 5 m", "[10, 1000]"]),
    ("synth-dz-zmax", ["ocean", "synth", "--days", "1", "--dz", "10", "--zmax", "5"], [],
     ["--dz 10 m", "[0.5, 5]"]),
    ("synth-seed", ["ocean", "synth", "--days", "1", "--seed", "-1"], [],
     ["--seed -1", "[0, 2**32 - 1]"]),
    ("synth-start", ["ocean", "synth", "--kind", "section", "--days", "1", "--start",
                     "notadate"], [], ["--start 'notadate'"]),
    ("synth-start-separable", ["ocean", "synth", "--days", "1", "--start", "2020-01-01"], [],
     ["--start '2020-01-01'", "--kind section only"]),
    ("synth-shear-section", ["ocean", "synth", "--kind", "section", "--days", "1", "--shear",
                             "high"], [], ["--shear high", "--kind separable only"]),
    ("fit-file-and-default", ["ocean", "fit", "field.nc", "--default", "low"], ["field.nc"],
     ["input file (field.nc) or --default low, not both"]),
    ("forecast-file-and-default", ["ocean", "forecast", "field.nc", "--default", "low",
                                   "--model", "gp_stub.json"], ["field.nc", "gp_stub.json"],
     ["input file (field.nc) or --default low, not both"]),
    ("fit-dt", ["ocean", "fit", "--default", "low", "--dt", "0"], [], ["--dt 0 s", "(0, inf)"]),
    # fit and forecast take the units and the shipped fields that qc and describe take
    ("fit-units-nc", ["ocean", "fit", "field.nc", "--units", "kn"], ["field.nc"],
     ["--units kn", "CSV input only"]),
    ("fit-dt-winter", ["ocean", "fit", "--default", "winter", "--dt", "0"], [],
     ["--dt 0 s", "(0, inf)"]),
    ("fit-max-gap-alone", ["ocean", "fit", "--default", "low", "--max-gap", "-1"], [],
     ["--max-gap -1 s", "--dt"]),
    ("fit-max-gap", ["ocean", "fit", "--default", "low", "--dt", "600", "--max-gap", "nan"],
     [], ["--max-gap nan s", "(0, inf)"]),
    ("forecast-t0", ["ocean", "forecast", "--default", "low", "--model", "gp_stub.json",
                     "--t0-hours", "-1"], ["gp_stub.json"], ["--t0-hours -1 h", "range [0, "]),
    # -- planner: checked before the fields are loaded or a forecaster fitted -----------------
    ("train-seed", ["plan", "train", "--out", "m.zip", "--seed", "-1"], [],
     ["--seed -1", "[0, 2**32 - 1]"]),
    ("evaluate-horizon-long", ["plan", "evaluate", "--horizons", "24,100000"], [],
     ["a 100000 h run needs 100000 h"]),
]


def _make(folder: Path, names: list[str]) -> None:
    for name in names:
        if name.endswith("/"):
            (folder / name).mkdir(parents=True, exist_ok=True)
            continue
        if name == "sweep-out":
            _sweep_folder(folder / name)
            continue
        content = FILES[name] if name in FILES else "a user's file\n"
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if callable(content):
            content(path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def _snapshot(*folders: Path) -> dict:
    out = {}
    for folder in folders:
        for p in sorted(folder.rglob("*")):
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def _shipped_model() -> Path:
    from mcttool.planning.dqn import DEFAULT_MODEL

    return Path(DEFAULT_MODEL)


def test_the_table_has_every_case_of_the_issue():
    assert len(CASES) >= 60
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("argv, needs, expected", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_1_and_writes_nothing(argv, needs, expected, tmp_path,
                                                         monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    _make(work, needs)
    monkeypatch.chdir(work)
    shipped = _shipped_model()
    argv = [str(shipped) if a == "SHIPPED" else a for a in argv]
    before = _snapshot(work, shipped.parent)
    rc = main(argv)
    assert_refused(rc, *capsys.readouterr(), expected)
    assert _snapshot(work, shipped.parent) == before       # nothing written or changed


def assert_refused(rc: int, out: str, err: str, expected, command: str | None = None) -> None:
    """Exit code 1, no traceback, and a last stderr line ``mcttool ...: error: ...`` holding
    every text of ``expected``; with ``command``, that line is the only one and names it."""
    assert rc == 1, err
    assert "Traceback" not in err and "Traceback" not in out
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and lines[-1].startswith(f"mcttool {command}" if command else "mcttool"), err
    assert "error:" in lines[-1], err
    if command is not None:
        assert len(lines) == 1, err         # the refusal alone: nothing ran before it
    for text in expected:
        assert text in lines[-1], f"{text!r} not in {lines[-1]!r}"


@pytest.mark.skipif(not SHARED_RDI.exists(), reason="/work/shared not present")
def test_a_truncated_rdi_file_names_the_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _truncated_rdi(tmp_path / "cut.000")
    before = _snapshot(tmp_path)
    assert main(["ocean", "qc", "cut.000"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "cut.000" in err.splitlines()[-1] and "could not be read" in err
    assert _snapshot(tmp_path) == before


def test_regen_writes_into_an_earlier_regen_or_with_force(tmp_path):
    """``regen --out``: the shipped generated/ (an earlier regen) is a target; a folder of a
    user's files only with --force."""
    from mcttool.cli_util import InputError
    from mcttool.plant.backends import generated_dir
    from mcttool.plant.cli import _check_regen_target

    _check_regen_target(Path(generated_dir()), force=False)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("a user's notes\n")
    with pytest.raises(InputError, match="no manifest.json of mcttool regen"):
        _check_regen_target(mine, force=False)
    _check_regen_target(mine, force=True)


def test_design_point_json_is_one_object(tmp_path, monkeypatch, capsys):
    """``study design-point --json``: the trim and the linear model in one JSON object."""
    monkeypatch.chdir(tmp_path)
    assert main(["study", "design-point", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["trim"]["x_eq"][9] == pytest.approx(50.0)
    assert result["linearize"]["omega_n_max"] == pytest.approx(1.29, abs=0.02)


def test_debug_shows_the_traceback(tmp_path, monkeypatch):
    from mcttool.cli_util import InputError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match="--depth 0.5 m"):
        main(["--debug", "trim", "--depth", "0.5"])
    with pytest.raises(InputError, match="--depth 0.5 m"):
        main(["trim", "--depth", "0.5", "--debug"])      # after the sub-command too


def test_a_bug_is_not_reported_as_bad_input(monkeypatch, capsys):
    """An exception that is not bad input: one line naming it, exit 3, the traceback with
    --debug (a genuine bug is never silenced as an input error)."""
    import mcttool.plant.cli_trim as cli_trim

    def broken(*_a, **_k):
        raise TypeError("unsupported operand")

    monkeypatch.setattr(cli_trim, "_check_trim_args", broken)
    assert main(["trim"]) == 3
    err = capsys.readouterr().err
    assert "internal error: TypeError: unsupported operand" in err and "--debug" in err
    with pytest.raises(TypeError):
        main(["--debug", "trim"])


def test_train_may_replace_the_shipped_model_only_with_force(monkeypatch, tmp_path):
    """--force lets the check pass (the training itself is not run here)."""
    from mcttool.cli_util import InputError
    from mcttool.planning.cli import _check_train_out

    shipped = _shipped_model()
    _check_train_out(shipped, force=True)
    with pytest.raises(InputError, match="shipped model"):
        _check_train_out(shipped, force=False)
    _check_train_out(tmp_path / "mine.zip", force=False)


def test_argument_errors_exit_1_in_a_subprocess(tmp_path):
    """The console entry point itself: an argument error is exit 1 (argparse's own is 2)."""
    import os
    import subprocess
    import sys

    # this tree's mcttool, whichever tree the environment installed
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get(
        "PYTHONPATH")])))
    for entry in ("mcttool", "mcttool.cli"):        # python -m mcttool, and the module itself
        proc = subprocess.run([sys.executable, "-m", entry, "trim", "--current", "abc"],
                              cwd=tmp_path, capture_output=True, text=True, env=env)
        assert proc.returncode == 1
        assert proc.stderr.strip().splitlines() == [
            "mcttool trim: error: argument --current: invalid float value: 'abc'"]
    assert json.dumps(list(tmp_path.iterdir())) == "[]"


def test_importing_the_module_entry_point_runs_nothing(monkeypatch, capsys):
    """Sphinx's autodoc and pydoc import ``mcttool.__main__``: that must not run the command
    line on their own arguments (it would exit)."""
    import importlib
    import sys

    monkeypatch.setattr(sys, "argv", ["sphinx-build", "-b", "html", "docs", "out"])
    sys.modules.pop("mcttool.__main__", None)
    importlib.import_module("mcttool.__main__")
    assert capsys.readouterr().err == ""


def test_a_closed_pipe_ends_the_command_silently_with_141(monkeypatch, capsys):
    """``mcttool ... --json | head``: the reader closing the pipe is not bad input; nothing is
    printed and the exit code is the shell's 128 + SIGPIPE."""
    import sys

    class ClosedPipe:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["build", "--json"]) == 141
    assert capsys.readouterr().err == ""


def test_force_replaces_what_the_refusal_protects(tmp_path, monkeypatch):
    """The refused outputs are written with --force (the refusal is not a dead end)."""
    monkeypatch.chdir(tmp_path)
    Path("mine.nc").write_text("a user's file\n")
    (tmp_path / "figs").mkdir()
    Path("figs/profile.png").write_text("a user's figure\n")
    argv = ["ocean", "synth", "--days", "0.1", "--zmax", "50", "--out", "mine.nc",
            "--plot-dir", "figs"]
    assert main(argv) == 1
    assert main([*argv, "--force"]) == 0
    assert Path("mine.nc").read_bytes()[:3] in (b"CDF", b"\x89HD")      # NetCDF now
    assert Path("figs/profile.png").read_bytes()[:4] == b"\x89PNG"


def test_a_sweep_replaces_a_users_files_only_with_force_and_resumes_its_own(tmp_path,
                                                                           monkeypatch):
    """A sweep resumes in its own folder without --force; a user's sweep.nc is replaced only
    with it, and the user's other files stay."""
    monkeypatch.chdir(tmp_path)
    Path("sw.toml").write_text(FILES["sw_ok.toml"] + 'planner = ["fixed_50m"]\n')
    Path("o").mkdir()
    Path("o/sweep.nc").write_text("a user's file\n")
    Path("o/notes.txt").write_text("a user's notes\n")
    argv = ["sweep", "sw.toml", "--out", "o", "--serial"]
    assert main(argv) == 1
    assert Path("o/sweep.nc").read_text() == "a user's file\n"
    assert main([*argv, "--force"]) == 0
    assert Path("o/sweep.nc").read_bytes()[:3] in (b"CDF", b"\x89HD")
    assert main(argv) == 0                                 # its own folder: resumed
    assert json.loads(Path("o/sweep_summary.json").read_text())["n_resumed"] == 2
    assert Path("o/notes.txt").read_text() == "a user's notes\n"


# ---- a profile's field short of its runs: refused before any run starts ---------------------
#: A user's field module (the field protocol only): ``hours`` from t = 0, 0..``z_max`` m.
USER_FIELD = '''
import numpy as np


class Field:
    def __init__(self, hours=48.0, z_max=300.0):
        self.times_s = np.arange(0.0, hours * 3600.0 + 1.0, 600.0)
        self.depths = np.arange(0.0, z_max + 1.0, 10.0)

    def speed_at(self, t, z):
        return np.full((np.atleast_1d(t).size, np.atleast_1d(z).size), 1.6)

    def direction_at(self, t, z):
        return np.zeros((np.atleast_1d(t).size, np.atleast_1d(z).size))


def field(**options):
    return Field(**options)
'''


def _shallow_record(path: Path) -> None:
    """22 days of a current field measured down to 100 m only (day 21 fits; 205 m does not)."""
    from mcttool.ocean.field import CurrentField

    times = np.datetime64("2020-01-01") + np.arange(22 * 144 + 1) * np.timedelta64(10, "m")
    depths = np.arange(0.0, 101.0, 10.0)
    CurrentField.from_arrays(times, depths, np.full((times.size, depths.size), 1.5)).to_netcdf(
        path)


@pytest.fixture
def user_field_work(tmp_path, monkeypatch) -> Path:
    """An empty working folder (the current directory) with :data:`USER_FIELD` importable as
    ``user_field``."""
    parts, work = tmp_path / "parts", tmp_path / "work"
    parts.mkdir()
    work.mkdir()
    (parts / "user_field.py").write_text(USER_FIELD)
    monkeypatch.syspath_prepend(str(parts))
    monkeypatch.chdir(work)
    return work


# "low" runs first: were the fields checked in its worker, its run would be staged first
STUDY = 'profiles = ["low", "{bad}"]\nplanners = ["fixed_50m"]\nforecaster = "noisy_truth"\n' \
        'jobs = 1\nhours = 1\n'


@pytest.mark.parametrize("extra, bad, message", [
    ("", "user_field:field",
     "field 'user_field:field' covers 0..48 h; a 1 h run from day 21 hour 0 needs 504..505 h"),
    ('[options."user_field:field"]\nhours = 600.0\nz_max = 100.0\n', "user_field:field",
     "field 'user_field:field' covers depths 0..100 m; a run needs 35..205 m (the planning "
     "range and the supervisor's 5 m margin)"),
    ('data = { site = "shallow.nc" }\n', "site",
     "data file shallow.nc of profile 'site': record's valid bins span 0..100 m; the depth "
     "range 35..205 m is missing 100..205 m"),
])
def test_a_study_refuses_a_field_short_of_its_runs_before_any_run(extra, bad, message,
                                                                  user_field_work, capsys):
    work = user_field_work
    _shallow_record(work / "shallow.nc")
    Path("s.toml").write_text(STUDY.format(bad=bad) + extra)
    before = _snapshot(work)
    rc = main(["study", "--scenario", "s.toml", "--out", "out", "--quiet"])
    out, err = capsys.readouterr()
    assert rc == 1 and out == ""
    assert err.strip().splitlines() == [f"mcttool study: error: {message}"]
    # no staging folder, no run of "low": the study stopped before its first run
    assert _snapshot(work) == before


def test_a_sweep_refuses_a_field_short_of_a_run_before_any_run(user_field_work, capsys):
    work = user_field_work
    # the 48 h field holds the runs of day 1 from hour 0 and the 1 h run from hour 20, not the
    # 5 h run from hour 20 (the last run of the design: every run is checked)
    Path("sw.toml").write_text('name = "x"\nkind = "closed_loop"\n[base]\nforecaster = '
                               '"noisy_truth"\nprofiles = ["user_field:field"]\n'
                               'planner = "fixed_50m"\nday = 1\n'
                               '[grid]\nhours = [1, 5]\nstart_hour = [0.0, 20.0]\n')
    before = _snapshot(work)
    rc = main(["sweep", "sw.toml", "--out", "sw", "--serial"])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.splitlines() == [     # the refusal alone: no line about the sweep before it
        "mcttool sweep: error: run hours = 5.0, start_hour = 20.0, profile = 'user_field:field', "
        "planner = 'fixed_50m': field 'user_field:field' covers 0..48 h; a 5 h run from day 1 "
        "hour 20 needs 44..49 h"]
    assert _snapshot(work) == before


def test_a_sweep_refused_by_the_runner_says_one_line(tmp_path, monkeypatch, capsys):
    """A sweep the runner refuses (--serial with a cluster's option) prints the refusal alone,
    and the line about the sweep only when it starts."""
    monkeypatch.chdir(tmp_path)
    Path("sw.toml").write_text(PLANNER_SWEEP + '[grid]\nseed = [1, 2]\nplanner = ["fixed_50m"]\n')
    rc = main(["sweep", "sw.toml", "--out", "sw", "--serial", "--workers", "2"])
    assert rc == 1
    assert capsys.readouterr().err.splitlines() == [
        "mcttool sweep: error: serial runs use no cluster: drop --scheduler, --workers and "
        "--threads-per-worker (or --serial)"]
    assert not Path("sw").exists()
    assert main(["sweep", "sw.toml", "--out", "sw", "--serial"]) == 0
    assert capsys.readouterr().err.splitlines()[0] == (
        "sweep 'sw': 2 planner runs on seed (2) x planner (1) x profile (1), serially; output sw")
