"""``mcttool sweep``: specs, Dask vs serial, resume, failures (mcttool.sweep)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcttool.sweep import load_spec, run_sweep, spec_from_dict
from mcttool.sweep.runner import TIMING_METRICS, run_path

PLANNER_SPEC = """
kind = "planner"
name = "tiny"
[base]
forecaster = "noisy_truth"
profiles = ["summer"]
hours = 12
[grid]
noise_fraction = [0.1, 0.2]
planner = ["dqn", "rh_dp"]
seed = {range = [0, 2]}
"""

CLOSED_LOOP_SPEC = """
kind = "closed_loop"
[base]
forecaster = "noisy_truth"
noise_fraction = 0.1
solver = "daqp"
hours = 1
profiles = ["high"]
planners = ["rh_dp"]
[grid]
seed = [0, 1]
"""


def _write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def client():
    """A 2-worker LocalCluster (processes, no dashboard), closed after the module."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _numbers(out: Path) -> xr.Dataset:
    ds = xr.load_dataset(out / "sweep.nc")
    return ds.drop_vars([v for v in TIMING_METRICS if v in ds])


# -- Dask == serial ----------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("text", [PLANNER_SPEC, CLOSED_LOOP_SPEC], ids=["planner", "closed_loop"])
def test_two_worker_cluster_gives_the_serial_numbers(tmp_path, client, text):
    spec = load_spec(_write(tmp_path, text))
    serial = run_sweep(spec, tmp_path / "serial", serial=True)
    dask = run_sweep(spec, tmp_path / "dask", client=client)
    assert serial["n_failed"] == dask["n_failed"] == 0
    assert dask["n_executed"] == len(spec.runs) and dask["workers"]["n_workers"] == 2
    a, b = _numbers(tmp_path / "serial"), _numbers(tmp_path / "dask")
    xr.testing.assert_identical(a, b)
    assert np.isfinite(a["energy_kwh"]).all() and (a["energy_kwh"] > 0).all()
    # the runs differ from one another (the noise really is swept) ...
    assert np.unique(a["energy_kwh"].values).size > 1
    for run in spec.runs:
        with xr.open_dataset(run_path(tmp_path / "serial", run)) as s, \
                xr.open_dataset(run_path(tmp_path / "dask", run)) as d:
            # ... every run file holds the same arrays, and the Dask one was made by a worker
            assert d.attrs["sweep_host"].split(":")[-1] != str(os.getpid())
            assert s.attrs["sweep_host"].split(":")[-1] == str(os.getpid())
            assert json.loads(d.attrs["sweep_parameters"]) == run.parameters
            for v in s.data_vars:
                if not s[v].attrs.get("wall_clock") and np.issubdtype(s[v].dtype, np.number):
                    np.testing.assert_array_equal(s[v].values, d[v].values, err_msg=v)


# -- resume ------------------------------------------------------------------------------------
def test_resume_skips_finished_runs(tmp_path):
    spec = load_spec(_write(tmp_path, PLANNER_SPEC))
    out = tmp_path / "out"
    first = run_sweep(spec, out, serial=True)
    assert first["n_executed"] == len(spec.runs) == 8
    numbers = _numbers(out)
    files = {r.run_id: run_path(out, r) for r in spec.runs}
    mtimes = {k: p.stat().st_mtime_ns for k, p in files.items()}
    gone, broken = spec.runs[1], spec.runs[5]
    files[gone.run_id].unlink()
    files[broken.run_id].write_bytes(b"not a netcdf file")   # a run killed mid-write
    events = []
    again = run_sweep(spec, out, serial=True, progress=events.append)
    assert again["n_resumed"] == 6 and again["n_executed"] == 2
    assert {e["run_id"] for e in events if "run_id" in e} == {gone.run_id, broken.run_id}
    for k, p in files.items():
        if k in (gone.run_id, broken.run_id):
            assert p.is_file()
        else:
            assert p.stat().st_mtime_ns == mtimes[k], f"run {k} was redone"
    xr.testing.assert_identical(_numbers(out), numbers)     # the redone runs: the same numbers
    third = run_sweep(spec, out, serial=True)
    assert third["n_executed"] == 0 and third["n_done"] == 8
    # the axes in another order are the same runs: nothing to redo
    reordered = spec_from_dict({"kind": "planner",
                                "base": {"forecaster": "noisy_truth", "profiles": ["summer"],
                                         "hours": 12},
                                "grid": {"seed": [1, 0], "planner": ["rh_dp", "dqn"],
                                         "noise_fraction": [0.2, 0.1]}})
    assert {r.run_id for r in reordered.runs} == set(files)
    assert run_sweep(reordered, out, serial=True)["n_executed"] == 0


def test_a_changed_model_or_data_file_gives_the_run_a_new_id(tmp_path):
    """A run is resumed only if the files it reads are unchanged: the DQN model and the data
    file are part of its ID; a planner that reads neither keeps its ID."""
    from mcttool.planning.dqn import DEFAULT_MODEL

    model = tmp_path / "model.zip"
    model.write_bytes(Path(DEFAULT_MODEL).read_bytes())

    def ids():
        spec = spec_from_dict({"kind": "planner",
                               "base": {"forecaster": "noisy_truth", "profiles": ["summer"],
                                        "hours": 6, "model": str(model)},
                               "grid": {"planner": ["dqn", "fixed_50m"]}})
        return {r.parameters["planner"]: r.run_id for r in spec.runs}

    before = ids()
    assert ids() == before                              # stable for the same contents
    model.write_bytes(model.read_bytes() + b"\0")       # the model retrained in place
    after = ids()
    assert after["dqn"] != before["dqn"]
    assert after["fixed_50m"] == before["fixed_50m"]


# -- failures ----------------------------------------------------------------------------------
FAILING_SPEC = """
kind = "planner"
[base]
forecaster = "noisy_truth"
profiles = ["low"]
hours = 6
[grid]
start_depth_m = [50, 250]      # 250 m is below the planners' 200 m limit: those runs raise
planner = ["rh_dp", "fixed_50m"]
"""


@pytest.mark.slow
def test_a_failing_run_is_recorded_and_the_rest_complete(tmp_path, client):
    spec = load_spec(_write(tmp_path, FAILING_SPEC))
    out = tmp_path / "out"
    summary = run_sweep(spec, out, client=client)
    assert (summary["n_runs"], summary["n_done"], summary["n_failed"]) == (4, 2, 2)
    for f in summary["failed"]:
        assert f["coords"]["start_depth_m"] == 250.0
        assert "250" in f["error"] and "ValueError" in f["error"]
        record = json.loads((out / "runs" / f"{f['run_id']}.error.json").read_text())
        assert record["parameters"]["start_depth_m"] == 250.0 and "Traceback" in record["traceback"]
    ds = xr.load_dataset(out / "sweep.nc")
    ok = ds.sel(start_depth_m=50.0)
    bad = ds.sel(start_depth_m=250.0)
    assert np.isfinite(ok["energy_kwh"]).all() and np.isnan(bad["energy_kwh"]).all()
    assert set(ok["status"].values.ravel()) == {"done"}
    assert set(bad["status"].values.ravel()) == {"failed"}
    saved = json.loads((out / "sweep_summary.json").read_text())
    assert saved["n_failed"] == 2 and len(saved["runs"]) == 4

    # the command line: the same sweep exits 1 and names the failures; done runs are kept
    from mcttool.cli import main

    assert main(["sweep", str(tmp_path / "spec.toml"), "--out", str(out), "--serial"]) == 1
    assert json.loads((out / "sweep_summary.json").read_text())["n_resumed"] == 2


def test_cli_json_reports_the_sweep(tmp_path, capsys):
    from mcttool.cli import main

    spec = _write(tmp_path, FAILING_SPEC.replace("[50, 250]", "[50, 60]"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--serial", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["n_done"] == 4 and res["n_failed"] == 0
    assert res["axes"] == {"start_depth_m": [50.0, 60.0], "planner": ["rh_dp", "fixed_50m"],
                           "profile": ["low"]}
    assert main(["sweep", str(spec), "--serial", "--workers", "2"]) == 1   # error, exit 1


def test_cli_runs_on_an_existing_scheduler(tmp_path, client, capsys):
    from mcttool.cli import main

    spec = _write(tmp_path, FAILING_SPEC.replace("[50, 250]", "[50, 60]"))
    address = client.scheduler.address
    rc = main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", address, "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0 and res["n_executed"] == 4 and res["workers"]["scheduler"] == address
    assert res["workers"]["n_workers"] == 2
    # an existing cluster is used as it is: sizing it is an error naming the scheduler
    assert main(["sweep", str(spec), "--scheduler", address, "--workers", "2"]) == 1
    assert address in capsys.readouterr().err


# -- specs -------------------------------------------------------------------------------------
def test_random_design_is_seeded_and_crossed_with_the_grid(tmp_path):
    text = PLANNER_SPEC.replace("seed = {range = [0, 2]}", "") + """
[random]
n = 5
design_seed = 7
seed_ = 0
"""
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['seed_'\]"):
        load_spec(_write(tmp_path, text))
    text = text.replace("seed_ = 0", "seed = {integers = [0, 1000]}\n"
                                      "start_depth_m = {choice = [40, 50, 60]}")
    spec = load_spec(_write(tmp_path, text))
    other = load_spec(_write(tmp_path, text.replace("design_seed = 7", "design_seed = 8"), "c.toml"))
    assert spec.samples != other.samples
    assert [d for d, _ in spec.dims] == ["noise_fraction", "planner", "profile", "sample"]
    assert len(spec.runs) == 2 * 2 * 1 * 5
    again = load_spec(_write(tmp_path, text, "b.toml"))
    assert [r.run_id for r in spec.runs] == [r.run_id for r in again.runs]
    s = spec.samples
    assert all(isinstance(v, int) and 0 <= v < 1000 for v in s["seed"])
    assert set(s["start_depth_m"]) <= {40.0, 50.0, 60.0}
    # a larger design starts with the smaller one's samples (raising n only adds runs)
    bigger = load_spec(_write(tmp_path, text.replace("n = 5", "n = 9"), "d.toml"))
    assert {k: v[:5] for k, v in bigger.samples.items()} == s
    assert {r.run_id for r in spec.runs} < {r.run_id for r in bigger.runs}
    # every grid point sees the same samples
    by_sample = {}
    for r in spec.runs:
        by_sample.setdefault(r.coords["sample"], set()).add(r.parameters["seed"])
    assert all(len(v) == 1 for v in by_sample.values())


@pytest.mark.parametrize("data, message", [
    ({"grid": {"seed": [0]}}, "missing kind"),
    ({"kind": "plant"}, r"kind 'plant' is not one of \('planner', 'closed_loop'\)"),
    ({"kind": "planner", "sweep": {}}, r"unknown key\(s\) \['sweep'\]"),
    ({"kind": "planner", "grid": {"noise": [0.1]}}, r"unknown parameter\(s\) \['noise'\]"),
    ({"kind": "planner", "grid": {"mpc": {"N": [20]}}},
     r"\[mpc\] overrides apply to kind closed_loop"),
    ({"kind": "closed_loop", "grid": {"params": {"V_tnak": [30.0]}}},
     r"unknown parameter\(s\) \['params.V_tnak'\]"),
    ({"kind": "planner", "grid": {"seed": []}}, "axis seed has no values"),
    ({"kind": "planner", "grid": {"seed": 3}}, "seed = 3 must be a list"),
    ({"kind": "planner", "grid": {"seed": [1, 1]}}, "repeats a value"),
    ({"kind": "planner", "grid": {"seed": [0.5]}}, "seed = 0.5 must be an integer"),
    ({"kind": "planner", "grid": {"day": [40, 3]}},
     r"run day = 3, profile = 'summer', planner = 'dqn': day 3 is not a held-out day"),
    ({"kind": "planner", "grid": {"planner": ["dqn", "psychic"]}}, "planner 'psychic'"),
    ({"kind": "planner", "base": {"hours": 1.5}}, "hours = 1.5 must be a whole number"),
    ({"kind": "planner", "base": {"forecaster": "crystal"}}, r"\[base\]: forecaster 'crystal'"),
    ({"kind": "planner", "random": {"n": 3, "noise_fraction": {"uniform": [0.2, 0.1]}}},
     "low must be < high"),
    ({"kind": "planner", "random": {"n": 3, "noise_fraction": {"gamma": [1, 2]}}},
     "distribution 'gamma' is not one of"),
    ({"kind": "planner", "random": {"noise_fraction": {"uniform": [0.1, 0.2]}}},
     "n is missing or 0"),
    ({"kind": "planner", "grid": {"seed": [0, 1]}, "random": {"n": 2, "seed": {"integers": [0, 9]}}},
     "both a \\[grid\\] axis and a \\[random\\] parameter"),
    ({"kind": "closed_loop", "grid": {"mpc": {"N": [0]}}}, "mpc settings"),
    ({"kind": "closed_loop", "grid": {"mpc": {"solver": ["daqp"]}}},
     r"unknown parameter\(s\) \['mpc.solver'\]"),
    ({"kind": "planner", "grid": {"planning": {"start_depth_m": [60.0]}}},
     r"unknown parameter\(s\) \['planning.start_depth_m'\]"),
])
def test_bad_specs_are_refused_with_the_value_named(data, message):
    with pytest.raises(ValueError, match=message):
        spec_from_dict(data)


def test_spec_reads_a_scenario_file_and_namespaced_axes(tmp_path):
    (tmp_path / "scenario.toml").write_text('hours = 2\nforecaster = "noisy_truth"\n'
                                             'profiles = ["low", "high"]\n[mpc]\nN = 30\n')
    spec = load_spec(_write(tmp_path, 'kind = "closed_loop"\nscenario = "scenario.toml"\n'
                                      '[base]\nhours = 1\n[grid]\n"params.V_tank" = [30, 31.25]\n'
                                      '[grid.mpc]\nNc = [10, 20]\n'))
    assert dict(spec.dims) == {"params.V_tank": [30.0, 31.25], "mpc.Nc": [10, 20],
                               "profile": ["low", "high"], "planner": ["dqn", "fixed_50m", "oracle"]}
    p = spec.runs[0].parameters
    assert p["hours"] == 1.0 and p["forecaster"] == "noisy_truth" and p["mpc.N"] == 30
    assert isinstance(p["params.V_tank"], float)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_spec(tmp_path / "nope.toml")
    bad = _write(tmp_path, 'kind = "planner"\nscenario = "missing.toml"\n', "c.toml")
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        load_spec(bad)
    assert math.isclose(spec.runs[0].parameters["params.V_tank"], 30.0)


def test_a_base_planner_or_profile_is_a_one_value_axis():
    """``[base] planner = "oracle"`` runs the oracle only, not the scenario's planners."""
    spec = spec_from_dict({"kind": "planner", "base": {"planner": "oracle", "profile": "low"},
                           "grid": {"seed": [0, 1]}})
    assert dict(spec.dims) == {"seed": [0, 1], "profile": ["low"], "planner": ["oracle"]}
    assert {r.parameters["planner"] for r in spec.runs} == {"oracle"}
    spec = spec_from_dict({"kind": "planner", "base": {"planners": ["greedy", "rh_dp"]}})
    assert dict(spec.dims)["planner"] == ["greedy", "rh_dp"]
