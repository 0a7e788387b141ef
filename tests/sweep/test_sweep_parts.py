"""The parts a sweep's runs share in one process (fields, forecasters, controller, plant) are
shared only by runs whose configurations differ in fields the parts do not read."""

from __future__ import annotations

import dataclasses
import sys
import types

import numpy as np
import pytest

from mcttool.sim.run import RUN_ONLY_FIELDS, RunParts
from mcttool.sim.study import StudyConfig
from mcttool.sweep import run_sweep, spec_from_dict
from mcttool.sweep.runner import _parts
from mcttool.sweep.spec import study_config

BASE = {"forecaster": "persistence", "profiles": ["low"], "hours": 6, "solver": "daqp"}


def _config(**changes) -> StudyConfig:
    return StudyConfig(**{**BASE, "profiles": ("low",), "planners": ("oracle",), **changes})


def test_a_truth_lowpass_sweep_gives_every_run_its_own_truth(tmp_path):
    """The oracle knows the truth: with the truth of the first run everywhere the two runs of
    a ``truth_lowpass_s`` sweep would earn the same energy."""
    from mcttool.planning.env import Episode
    from mcttool.planning.evaluate import run_planner

    spec = spec_from_dict({"kind": "planner", "base": BASE,
                           "grid": {"planner": ["oracle"], "truth_lowpass_s": [3600, 7200]}})
    summary = run_sweep(spec, tmp_path / "out", serial=True)
    assert summary["n_failed"] == 0
    energy = {}
    for run in spec.runs:
        width = run.parameters["truth_lowpass_s"]
        parts = _parts(study_config(run.parameters))
        assert parts.truth("low").attrs["lowpass_s"] == width
        energy[width] = next(r["metrics"]["energy_kwh"] for r in summary["runs"]
                             if r["run_id"] == run.run_id)
        # the run's energy is the oracle's on its own truth, built afresh (no shared parts)
        fresh = RunParts(study_config(run.parameters))
        settings = _settings(fresh.config)
        truth = fresh.truth("low")
        t0_s = fresh.config.day * 86400.0
        r = run_planner(fresh.planner("oracle", settings),
                        Episode(truth, t0_s, fresh.forecaster("low"), label="low"), settings)
        assert energy[width] == pytest.approx(float(r.net_kwh.sum()), rel=1e-12)
    assert energy[3600] != energy[7200]


def _settings(config, params=None):
    """The planning settings of a planner-only run (mcttool.sweep.runner)."""
    from mcttool.params import Params
    from mcttool.planning.problem import PlanningSettings

    base = PlanningSettings.from_params(params or Params())
    return dataclasses.replace(base.for_hours(config.hours), start_depth_m=config.start_depth_m)


@pytest.mark.parametrize("changes, differs", [
    ({"truth_lowpass_s": 7200.0},
     lambda p: p.truth("low").attrs.get("lowpass_s") == 7200.0),
    ({"current_direction": False},
     lambda p: not np.any(p.truth("low").direction)),
    ({"plant_substep_s": 0.05},
     lambda p: p.plant().integrator.max_substep == 0.05),
    ({"supervisor": False},
     lambda p: type(p.controller()).__name__ == "TrackingController"),
])
def test_runs_that_differ_in_a_part_setting_get_their_own_parts(changes, differs):
    base = _config(truth_lowpass_s=3600.0)
    other = dataclasses.replace(base, **changes)
    assert _parts(base) is not _parts(other)
    assert differs(_parts(other)) and not differs(_parts(base))


def test_a_noise_sweep_gives_every_run_its_noise():
    """``noise_fraction`` (the spec's own example axis) reaches the noisy-truth forecaster:
    the forecast's std is proportional to it."""
    spec = spec_from_dict({"kind": "planner", "base": {**BASE, "forecaster": "noisy_truth"},
                           "grid": {"planner": ["rh_dp"], "noise_fraction": [0.1, 0.2]}})
    t0_s = study_config(spec.runs[0].parameters).day * 86400.0
    std = {}
    for run in spec.runs:
        config = study_config(run.parameters)
        fc = _parts(config).forecaster("low").forecast(t0_s, 7200.0, np.array([50.0, 100.0]),
                                                       dt_s=600.0)
        std[config.noise_fraction] = fc.std[1:]
    assert np.all(std[0.1] > 0)
    np.testing.assert_allclose(std[0.2], 2.0 * std[0.1], rtol=1e-12)


def test_runs_that_differ_only_in_run_settings_share_their_parts():
    """The GP fit of a configuration is reused by runs of other lengths, starts and seas."""
    base = _config()
    for changes in ({"hours": 12.0}, {"start_depth_m": 60.0}, {"sea_state": "calm"},
                    {"anticipate": False}, {"depth_floor": False}, {"start_hour": 6.0}):
        assert _parts(dataclasses.replace(base, **changes)) is _parts(base), changes


def test_run_only_fields_are_study_config_fields():
    names = {f.name for f in dataclasses.fields(StudyConfig)}
    assert RUN_ONLY_FIELDS < names
    # every other field is in the key: a new field of StudyConfig changes the key
    base = _config()
    for name in names - RUN_ONLY_FIELDS:
        assert name in RunParts.key(base), name


#: The functions that may read ``hours`` and ``start_hour``: the field's coverage check, which
#: check_fields repeats for every run before a study or sweep starts.
COVERAGE_CHECKS = {"check_field_covers", "check_record"}


class _ReadRecorder:
    """A StudyConfig whose field reads are recorded with the function that made them (its
    methods run on the recorder, so their reads are recorded too)."""

    def __init__(self, config):
        object.__setattr__(self, "_config", config)
        object.__setattr__(self, "reads", set())

    def __getattr__(self, name):
        value = getattr(self._config, name)
        if name in {f.name for f in dataclasses.fields(self._config)}:
            self.reads.add((name, sys._getframe(1).f_code.co_name))
        elif callable(value) and hasattr(value, "__func__"):
            return types.MethodType(value.__func__, self)
        return value


@pytest.mark.parametrize("forecaster", ["persistence", "noisy_truth"])
def test_the_parts_read_no_run_only_field(forecaster):
    """What :data:`RUN_ONLY_FIELDS` claims: building every part reads none of them (but the
    run's hours and start in the field's coverage check)."""
    plain = _config(forecaster=forecaster)
    config = _ReadRecorder(plain)
    parts = RunParts(config)
    parts.truth("low")
    parts.forecaster("low")
    parts.anticipation_forecast("low")
    parts.controller()
    parts.plant()
    for planner in ("oracle", "dqn", "rh_dp"):
        parts.planner(planner, _settings(plain))
    read = {name for name, _ in config.reads}
    assert {"truth_lowpass_s", "current_direction", "plant_substep_s", "supervisor",
            "forecaster", "controller", "solver"} <= read      # the recorder sees the reads
    wrong = {(name, where) for name, where in config.reads if name in RUN_ONLY_FIELDS
             and not (name in ("hours", "start_hour") and where in COVERAGE_CHECKS)}
    assert not wrong
