"""Study output folders (mcttool.sim.outdir): staged, swapped in only when complete, never
deleting a file they did not write, resumable by configuration hash."""

import json

import numpy as np
import pytest
import xarray as xr

from mcttool.sim.outdir import MANIFEST, OutputFolderError, StudyOutput, run_config_hash


def _write_run(out: StudyOutput, key: str, value: float = 1.0):
    profile, planner = key.split("/")
    path = out.run_path(profile, planner)
    path.parent.mkdir(parents=True, exist_ok=True)
    xr.Dataset({"z": ("time", np.full(4, value))}).to_netcdf(path)
    return path


def _study(target, runs: dict, extra: dict | None = None, force=False) -> StudyOutput:
    """A complete study of ``runs`` ({key: hash}) with the result files ``extra``."""
    with StudyOutput(target, force=force) as out:
        for key, h in runs.items():
            if not out.has_run(key, h):
                out.begin_run(key, h)
                _write_run(out, key)
                out.finish_run(key)
        for name, text in (extra or {"summary.json": "{}"}).items():
            (out.dir / name).write_text(text)
        out.commit(keep_runs=set(runs))
    return out


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_a_complete_study_is_moved_into_place_with_its_manifest(tmp_path):
    target = tmp_path / "study"
    _study(target, {"low/dqn": "h1", "low/oracle": "h2"})
    manifest = json.loads((target / MANIFEST).read_text())
    assert manifest["state"] == "complete"
    assert manifest["files"] == ["runs/low_dqn.nc", "runs/low_oracle.nc", "summary.json"]
    assert manifest["runs"]["low/dqn"] == {"hash": "h1", "file": "runs/low_dqn.nc",
                                           "state": "done"}
    assert not (tmp_path / "study.partial").exists()


def test_a_folder_that_is_not_a_study_is_refused_and_kept_with_force(tmp_path):
    target = tmp_path / "sweep-out"
    (target / "runs").mkdir(parents=True)
    (target / "runs" / "abc.nc").write_text("a sweep run")
    (target / "summary.json").write_text("the sweep's summary")
    before = _tree(target)
    with pytest.raises(OutputFolderError, match="not an mcttool study.*--force"):
        StudyOutput(target).__enter__()
    assert _tree(target) == before and not (tmp_path / "sweep-out.partial").exists()
    _study(target, {"low/dqn": "h1"}, force=True)
    after = _tree(target)
    assert after["runs/abc.nc"] == b"a sweep run"                    # kept in place
    assert after["kept-files/summary.json"] == b"the sweep's summary"   # a name the study uses
    assert "runs/low_dqn.nc" in after


def test_a_rerun_reuses_runs_of_the_same_hash_and_keeps_added_files(tmp_path):
    target = tmp_path / "study"
    _study(target, {"low/dqn": "h1", "low/oracle": "h2"})
    (target / "notes.txt").write_text("mine")
    inode = (target / "runs" / "low_dqn.nc").stat().st_ino
    out = _study(target, {"low/dqn": "h1", "low/oracle": "h2-changed"})
    assert out.reused == ["low/dqn"]
    assert (target / "runs" / "low_dqn.nc").stat().st_ino == inode      # the same file
    assert (target / "notes.txt").read_text() == "mine"
    manifest = json.loads((target / MANIFEST).read_text())
    assert manifest["runs"]["low/oracle"]["hash"] == "h2-changed"
    assert "notes.txt" not in manifest["files"]


def test_a_failed_study_leaves_the_previous_result_and_its_finished_runs(tmp_path):
    target = tmp_path / "study"
    _study(target, {"low/dqn": "old"}, {"summary.json": "old summary"})
    before = _tree(target)
    with pytest.raises(RuntimeError, match="boom"):
        with StudyOutput(target) as out:
            out.begin_run("low/dqn", "new")
            _write_run(out, "low/dqn")
            out.finish_run("low/dqn")
            out.begin_run("low/oracle", "new2")
            out.run_path("low", "oracle").write_bytes(b"\x89HDF\r\n\x1a\n half a file")
            (out.dir / "results.nc").write_text("half")
            raise RuntimeError("boom")
    assert _tree(target) == before
    staged = tmp_path / "study.partial"
    manifest = json.loads((staged / MANIFEST).read_text())
    assert manifest["state"] == "failed"
    assert list(manifest["runs"]) == ["low/dqn"]            # the cut-short run is removed
    assert not (staged / "runs" / "low_oracle.nc").exists()
    # the rerun resumes the finished run and clears the rest of the attempt
    with StudyOutput(target) as out:
        assert out.has_run("low/dqn", "new")
        assert not (out.dir / "results.nc").exists()


def test_ctrl_c_marks_the_staged_study_interrupted(tmp_path):
    target = tmp_path / "study"
    with pytest.raises(KeyboardInterrupt, match="1 finished run.*resumes"):
        with StudyOutput(target) as out:
            out.begin_run("low/dqn", "h")
            _write_run(out, "low/dqn")      # complete on disk, not yet recorded as finished
            raise KeyboardInterrupt
    assert not target.exists()
    manifest = json.loads((tmp_path / "study.partial" / MANIFEST).read_text())
    assert manifest["state"] == "interrupted" and manifest["runs"]["low/dqn"]["state"] == "done"


def test_a_swap_cut_short_is_undone(tmp_path):
    target = tmp_path / "study"
    _study(target, {"low/dqn": "h1"})
    before = _tree(target)
    target.rename(tmp_path / ".study.replaced")           # the first rename of a swap only
    with StudyOutput(target):
        pass
    assert _tree(target) == before


def test_the_staging_name_taken_by_other_files_is_refused(tmp_path):
    (tmp_path / "study.partial").mkdir()
    (tmp_path / "study.partial" / "thesis.tex").write_text("precious")
    with pytest.raises(OutputFolderError, match="not a staged mcttool study"):
        StudyOutput(tmp_path / "study").__enter__()
    assert (tmp_path / "study.partial" / "thesis.tex").read_text() == "precious"


def test_the_run_hash_follows_what_the_run_depends_on():
    from mcttool.params import Params
    from mcttool.sim.study import load_config

    base = load_config(forecaster="noisy_truth", planners=["fixed_50m", "oracle"], jobs=1)
    h = run_config_hash(base, "low", "oracle")
    same = load_config(forecaster="noisy_truth", planners=["oracle"], jobs=2)
    assert run_config_hash(same, "low", "oracle") == h        # other runs, other workers
    assert run_config_hash(load_config(forecaster="noisy_truth", seed=1), "low", "oracle") != h
    assert run_config_hash(base, "high", "oracle") != h
    assert run_config_hash(base, "low", "oracle",
                           Params.preset("consistent")) != h


def _not_json(name):
    raise ValueError(f"{name} is not JSON")


def test_the_json_files_are_strict_json_with_null_for_what_is_not_a_number():
    """Python's json writes NaN and Infinity, which JSON has not (a browser's or jq's parser
    refuses the file): the commands' files write null, and numpy values as numbers."""
    import numpy as np

    from mcttool.cli_util import json_text

    text = json_text({"a": float("nan"), "b": [np.float64(np.inf), np.int64(3)],
                      "c": {"d": np.array([1.5, np.nan])}})
    assert json.loads(text, parse_constant=_not_json) == {"a": None, "b": [None, 3],
                                                          "c": {"d": [1.5, None]}}
    assert text.endswith("\n")


def test_a_study_whose_runs_fail_leaves_the_target_as_it_was(tmp_path, monkeypatch, capsys):
    """run_study end to end with a run that raises (as a turbine leaving the water column does):
    the earlier study in the target is untouched, the summary goes to the staging folder, the
    command exits 1 and says where it is."""
    import mcttool.sim.run as run
    from mcttool.cli import main

    target = tmp_path / "study"
    _study(target, {"low/fixed_50m": "an earlier configuration"},
           {"summary.json": "earlier", "report.html": "earlier"})
    before = _tree(target)

    def leaves_the_water(*_a, **_k):
        raise RuntimeError("depth -3.2 m: the turbine left the water column")

    monkeypatch.setattr(run, "run_one", leaves_the_water)
    # a second profile whose forecaster fails: its time is not a number, null in the file
    real_forecaster = run.RunParts.forecaster

    def fails_on_high(self, profile):
        if profile == "high":
            raise ValueError("the record of 'high' ends before its forecast starts")
        return real_forecaster(self, profile)

    monkeypatch.setattr(run.RunParts, "forecaster", fails_on_high)
    scenario = tmp_path / "s.toml"
    scenario.write_text('profiles = ["low", "high"]\nplanners = ["fixed_50m"]\n'
                        'forecaster = "noisy_truth"\nsolver = "daqp"\njobs = 1\n')
    rc = main(["study", "paper", "--hours", "1", "--scenario", str(scenario), "--out",
               str(target), "--quiet", "--json"])
    assert rc == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["failed_runs"] == 2 and summary["output"] == str(tmp_path / "study.partial")
    assert _tree(target) == before
    staged = json.loads((tmp_path / "study.partial" / "summary.json").read_text(),
                        parse_constant=_not_json)
    assert "left the water column" in staged["profiles"]["low"]["fixed_50m"]["error"]
    assert staged["forecaster_wall_s"]["high"] is None
    assert json.loads((tmp_path / "study.partial" / MANIFEST).read_text())["state"] == "failed"


def test_an_output_edited_since_its_study_is_kept_on_a_rerun(tmp_path):
    """The manifest's digests tell an output someone annotated from one the study wrote: a
    rerun replaces the untouched ones and keeps the edited one under kept-files/."""
    target = tmp_path / "study"
    _study(target, {"low/dqn": "h1"}, extra={"summary.json": "{}", "report.md": "# r"})
    assert set(json.loads((target / MANIFEST).read_text())["digests"]) == {"summary.json",
                                                                           "report.md"}
    (target / "summary.json").write_text('{"note": "mine"}')
    _study(target, {"low/dqn": "h1"}, extra={"summary.json": "{\"new\": 1}", "report.md": "# s"})
    after = _tree(target)
    assert after["summary.json"] == b'{"new": 1}' and after["report.md"] == b"# s"
    assert after["kept-files/summary.json"] == b'{"note": "mine"}'
    assert "kept-files/report.md" not in after
