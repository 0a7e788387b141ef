"""The benchmarks' ``--json`` output: strict JSON (no ``NaN``/``Infinity``), documented fields.

Python's ``json`` writes a NaN as ``NaN``, which jq, JavaScript and ``json.loads(...,
parse_constant=...)`` checks refuse; the benchmarks write through
:func:`mcttool.cli_util.json_text`, which writes it as ``null``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"


def strict_loads(text: str):
    """``json.loads`` that fails the test on ``NaN``, ``Infinity`` or ``-Infinity``."""
    def refuse(constant):
        pytest.fail(f"benchmark JSON contains {constant}, which is not JSON")
    return json.loads(text, parse_constant=refuse)


def run_benchmark(script: str, *args: str, cwd: Path) -> str:
    """Stdout of ``benchmarks/<script> --json <args>``, importing this checkout's mcttool."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, str(BENCHMARKS / script), "--json", *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_strict_loads_refuses_what_python_json_writes():
    # The checker must catch what json.dumps writes for a NaN, or the tests below prove nothing.
    with pytest.raises(pytest.fail.Exception, match="NaN"):
        strict_loads(json.dumps({"fraction": float("nan")}))


def test_no_benchmark_writes_json_with_the_json_module():
    # json.dump/json.dumps write NaN as NaN; every benchmark's JSON goes through json_text.
    offenders = [f"{p.name}:{n}" for p in sorted(BENCHMARKS.glob("*.py"))
                 for n, line in enumerate(p.read_text().splitlines(), 1)
                 if re.search(r"\bjson\.dumps?\(", line)]
    assert offenders == []


def test_florida_current_json(tmp_path):
    text = run_benchmark("bench_florida_current.py", "--days", "1", "--repeat", "1", cwd=tmp_path)
    assert text.endswith("}\n") and text.count("\n") == 1      # one object on one line
    res = strict_loads(text)
    assert set(res) == {"days", "dt_s", "dz_m", "rows"}
    assert res["days"] == 1.0
    assert [r["kind"] for r in res["rows"]] == ["section", "separable"]
    assert all(set(r) == {"kind", "depths", "wall_s"} and r["wall_s"] > 0 for r in res["rows"])


def test_wave_kernel_json(tmp_path):
    text = run_benchmark("bench_wave_kernel.py", "--reps", "20", cwd=tmp_path)
    assert text.startswith("{\n \"")                             # indent=1 kept
    res = strict_loads(text)
    assert set(res) == {"load_avg_1min", "t_s", "components", "us_per_call"}
    assert isinstance(res["components"], int) and res["components"] > 0
    kernels = res["us_per_call"]["this"]
    assert {"line_11", "points_28", "call", "ros2_waves", "ros2_calm"} <= set(kernels)
    assert all(v > 0 for v in kernels.values())


@pytest.mark.slow
def test_plant_json(tmp_path):
    res = strict_loads(run_benchmark("bench_plant.py", "--hours", "0.01", cwd=tmp_path))
    assert set(res) == {"rhs_us", "wall_s_per_sim_hour"}
    assert set(res["rhs_us"]) == {"lambdify", "casadi", "c", "c_given_nodes"}
    assert set(res["wall_s_per_sim_hour"]) == {"quasi_static", "lumped"}


def test_dqn_reward_fraction_without_qualifying_runs_is_null():
    """validate_dqn_reward.py's ``where_oracle_gains_over_fixed_40m`` when no run qualifies.

    The script builds its JSON inline after training, so this writes the same object shape
    (with the script's ``default=float``) from a real :func:`where_planning_pays` result.
    """
    from mcttool.cli_util import json_text
    from mcttool.planning.report import where_planning_pays

    # The oracle earns no more than fixed 40 m on either run: no run qualifies, fractions are NaN.
    runs = [{"planners": {"oracle": {"energy_kwh": e}, "fixed_40m": {"energy_kwh": e},
                          "dqn": {"energy_kwh": e - 1.0}}} for e in (100.0, 120.0)]
    pays = where_planning_pays(runs)
    assert pays["n_runs"] == 0 and pays["fraction"]["dqn"] != pays["fraction"]["dqn"]
    rows = [{"reward_mode": "energy", "where_oracle_gains_over_fixed_40m": pays}]
    text = json_text({"rows": rows, "choice": "energy", "train_days": (0.0, 32.0)},
                     indent=None, default=float)
    res = strict_loads(text)
    frac = res["rows"][0]["where_oracle_gains_over_fixed_40m"]["fraction"]
    assert frac == {"oracle": None, "fixed_40m": None, "dqn": None}
    assert res["train_days"] == [0.0, 32.0]


def test_turbulence_band_json(tmp_path):
    """The shares of the spectrum the plant meets: the sharp band from 1/600 Hz leaves a share
    out in both settings, the toolbox's weight none (to the quadrature's accuracy)."""
    res = strict_loads(run_benchmark("diag_turbulence_band.py", cwd=tmp_path))
    rows = res["rows"]
    assert [r["turbulence"].startswith("sharp") for r in rows] == [True, False, True, False]
    for r in rows:
        assert set(r) == {"plant", "turbulence", "record_share", "turbulence_share",
                          "missing_share"}
        assert r["missing_share"] > 0.25 if r["turbulence"].startswith("sharp") else (
            abs(r["missing_share"]) < 0.01)


def test_heading_response_json(tmp_path):
    """A heading that follows the inflow through a 300 s lag: the deviations are ordered as the
    lag makes them (the fast turbulence is what it cannot follow) and the gain falls with the
    period; a run without turbulence is refused in one line."""
    import numpy as np
    import xarray as xr
    from scipy import signal

    n, ts = 43200, 2.0
    rng = np.random.default_rng(5)
    b, a = np.exp(-ts / 1000.0), np.exp(-ts / 300.0)
    slow = signal.lfilter([1 - b], [1, -b], rng.standard_normal(n)) * 0.5
    inflow = 0.2 + slow + 0.02 * rng.standard_normal(n)          # + white "turbulence"
    psi = np.pi + signal.lfilter([1 - a], [1, -a], inflow - 0.2)
    c = np.exp(-ts / 900.0)                                       # the hull swings round slower
    azimuth = 0.2 + signal.lfilter([1 - c], [1, -c], inflow - 0.2)
    ds = xr.Dataset({"psi": ("time", psi), "chi_inflow": ("time", inflow),
                     "x": ("time", 550.0 * np.cos(azimuth)), "y": ("time", 550.0 * np.sin(azimuth)),
                     "chi_c": ("time", np.full(n, 0.2)), "phi": ("time", np.zeros(n)),
                     "theta": ("time", np.zeros(n))},
                    coords={"time": ts * np.arange(n)}, attrs={"Ts": ts, "psi_eq": np.pi})
    ds.to_netcdf(tmp_path / "run.nc")
    res = strict_loads(run_benchmark("diag_heading_response.py", "run.nc", cwd=tmp_path))
    (run,) = res["runs"]
    assert run["max_abs_yaw_to_inflow_deg"] > run["max_abs_yaw_to_10min_inflow_deg"]
    gains = [band["gain"] for band in run["bands"]]
    assert gains == sorted(gains, reverse=True) and 0.8 < gains[0] < 1.0, gains
    assert all(sw["gain"] < g for sw, g in zip(run["azimuth_bands"], gains))
    assert 0 < run["max_abs_yaw_to_azimuth_deg"] < run["max_abs_yaw_to_inflow_deg"]
    ds.drop_vars("chi_inflow").to_netcdf(tmp_path / "calm.nc")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, str(BENCHMARKS / "diag_heading_response.py"),
                           "calm.nc"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "error: calm.nc has no chi_inflow: a run with turbulence is needed"
