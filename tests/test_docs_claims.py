"""Claims of the user documentation that the code once contradicted.

docs/user_guide/sweeps.md: ``[base]`` holds scenario values on top of the scenario file (any
StudyConfig field), and a scalar ``[base] profile`` is a one-value axis. A held-out ``day``
depends on the field, so a ``[base] day`` must be checked against the fields the runs use, not
against the default study's profiles (the Florida Current sections) that no run of a sweep over
the separable fields uses.
"""

from __future__ import annotations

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
