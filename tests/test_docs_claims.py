"""Claims of the user documentation that the code once contradicted.

docs/user_guide/sweeps.md: ``[base]`` holds scenario values on top of the scenario file (any
StudyConfig field), and a scalar ``[base] profile`` is a one-value axis. A held-out ``day``
depends on the field, so a ``[base] day`` must be checked against the fields the runs use, not
against the default study's profiles (the Florida Current sections) that no run of a sweep over
the separable fields uses.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mcttool.sweep import spec_from_dict


def _planner_spec(base: dict, grid: dict) -> dict:
    return {"kind": "planner", "base": {"forecaster": "noisy_truth", **base}, "grid": grid}


def test_a_base_day_of_the_separable_fields_runs_on_them():
    spec = spec_from_dict(_planner_spec({"day": 24}, {"profile": ["low", "high"],
                                                      "planner": ["fixed_50m"]}))
    assert [(r.parameters["profile"], r.parameters["day"]) for r in spec.runs] == [
        ("low", 24), ("high", 24)]


def test_a_scalar_base_profile_sets_the_fields_a_base_day_is_checked_on():
    spec = spec_from_dict(_planner_spec({"day": 21, "profile": "high"},
                                        {"planner": ["fixed_50m", "rh_dp"]}))
    assert dict(spec.dims)["profile"] == ["high"]
    assert {r.parameters["day"] for r in spec.runs} == {21}


def test_a_drawn_profile_sets_the_fields_a_base_day_is_checked_on():
    data = _planner_spec({"day": 22}, {"planner": ["fixed_50m"]})
    data["random"] = {"n": 2, "design_seed": 1, "profile": {"choice": ["low", "high"]}}
    spec = spec_from_dict(data)
    assert {r.parameters["day"] for r in spec.runs} == {22}


def test_a_base_day_is_still_refused_for_a_field_whose_runs_cannot_start_on_it():
    # day 24 is held out on "low" (21-28) but not on "summer" (40-54): the summer runs would fail
    with pytest.raises(ValueError, match=r"\[base\] with profile = 'summer': day 24 is not a "
                                         r"held-out day of the embedded field 'summer'"):
        spec_from_dict(_planner_spec({"day": 24}, {"profile": ["low", "summer"],
                                                   "planner": ["fixed_50m"]}))


def test_profiles_of_different_first_days_need_no_base_day():
    # each run takes its own field's first held-out day (21 and 40)
    spec = spec_from_dict(_planner_spec({}, {"profile": ["low", "summer"],
                                             "planner": ["fixed_50m"]}))
    assert {r.parameters["profile"]: r.parameters["day"] for r in spec.runs} == {
        "low": None, "summer": None}


# docs/cli.md: "nothing is written when the input is refused". Sizes for an existing cluster are
# refused input; the sweep used to create its output folder before the cluster options were read.
def test_a_sweep_refused_for_sizing_an_existing_cluster_writes_nothing(tmp_path, capsys):
    from mcttool.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text('kind = "planner"\n[base]\nforecaster = "noisy_truth"\n'
                    '[grid]\nplanner = ["fixed_50m"]\nprofile = ["low"]\n')
    out = tmp_path / "out"
    # an address nothing listens on: the refusal must come before any connection is tried
    rc = main(["sweep", str(spec), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9",
               "--workers", "2"])
    err = capsys.readouterr().err
    assert rc == 1 and "existing cluster (tcp://127.0.0.1:9) is used as it is" in err
    assert not out.exists()


# docs/user_guide/ocean.md: CSV units are "declared by --units ... and --depth-units ... or in
# the header (depth [ft], speed (cm/s)); a header and an option that disagree are an error". A
# header and an option that agree were refused: the unit check took "depth [ft]" for a speed.
def _csv_in_cm_s_and_ft(path, speed_header="speed (cm/s)"):
    rows = [f"time,depth [ft],{speed_header}"]
    for k in range(6 * 24):                              # one day of 10-minute ensembles
        for depth_ft in range(0, 700, 20):               # 0..680 ft, up to 207 m
            speed_cm_s = 160.0 + 20.0 * np.sin(k / 50.0) - 0.05 * depth_ft
            rows.append(f"{1.5e9 + 600.0 * k},{depth_ft},{speed_cm_s:.2f}")
    path.write_text("\n".join(rows) + "\n")
    return path


def test_csv_units_in_the_header_and_the_same_options_are_read(tmp_path, capsys):
    from mcttool.cli import main

    csv = _csv_in_cm_s_and_ft(tmp_path / "currents.csv")
    out = tmp_path / "clean.nc"
    rc = main(["ocean", "qc", str(csv), "--units", "cm/s", "--depth-units", "ft",
               "--site-latitude", "48.5", "--out", str(out), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert rc == 0 and out.is_file()
    assert report["depth_max_m"] == pytest.approx(680 * 0.3048)      # feet read as feet


def test_csv_units_an_option_contradicting_the_header_is_refused(tmp_path, capsys):
    from mcttool.cli import main

    csv = _csv_in_cm_s_and_ft(tmp_path / "currents.csv")
    out = tmp_path / "clean.nc"
    assert main(["ocean", "qc", str(csv), "--units", "m/s", "--out", str(out)]) == 1
    assert "velocity units 'm/s' contradict the column header's 'cm/s'" in capsys.readouterr().err
    assert not out.exists()


def test_csv_speed_header_without_its_unit_is_still_checked_for_cm_s(tmp_path, capsys):
    from mcttool.cli import main

    csv = _csv_in_cm_s_and_ft(tmp_path / "currents.csv", speed_header="speed")
    assert main(["ocean", "qc", str(csv), "--out", str(tmp_path / "clean.nc")]) == 1
    assert "if the file is in cm/s, pass --units cm/s" in capsys.readouterr().err
