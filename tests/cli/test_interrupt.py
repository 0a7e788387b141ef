"""Ctrl-C on a study and on a sweep: one line, exit 130 within 10 s, the target untouched, the
finished runs kept (and reused by the rerun), no partial file left unmarked."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: How long Ctrl-C may take to end the command, s (issue 17's requirement).
INTERRUPT_LIMIT_S = 10.0


def _default_sigint() -> None:
    # A test run started in the background of a non-interactive shell inherits SIGINT ignored,
    # and Python then installs no KeyboardInterrupt handler: give the command a terminal's Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args, cwd):
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "mcttool.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _wait_for(proc, marker: str, timeout: float = 300.0) -> list[str]:
    """Lines of stderr until one contains ``marker``."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if marker in line:
            return lines
    proc.kill()
    pytest.fail(f"{marker!r} never appeared on stderr: {''.join(lines)[-2000:]}")


def _interrupt(proc) -> tuple[int, str, float]:
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the command was still alive 60 s after Ctrl-C")
    return proc.returncode, err, time.monotonic() - t0


@pytest.mark.slow
def test_ctrl_c_on_a_study_keeps_the_previous_result_and_resumes(tmp_path):
    scenario = tmp_path / "quick.toml"
    scenario.write_text('profiles = ["low"]\nplanners = ["fixed_50m", "oracle"]\n'
                        'forecaster = "noisy_truth"\nsolver = "daqp"\njobs = 1\n')
    target = tmp_path / "study"
    target.mkdir()
    # a previous complete result of another configuration (a study of one run, seed 1)
    other = tmp_path / "other.toml"
    other.write_text('profiles = ["low"]\nplanners = ["fixed_50m"]\nforecaster = "noisy_truth"\n'
                     'solver = "daqp"\njobs = 1\nseed = 1\n')
    args = ["study", "paper", "--hours", "1", "--out", str(target)]
    first = subprocess.run([sys.executable, "-m", "mcttool.cli", *args, "--scenario", str(other),
                            "--quiet"], cwd=tmp_path, capture_output=True, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg"))
    assert first.returncode == 0, first.stderr
    before = {p.relative_to(target): p.read_bytes() for p in target.rglob("*") if p.is_file()}

    proc = _start([*args, "--scenario", str(scenario)], tmp_path)
    _wait_for(proc, "low/fixed_50m: ")          # the first run finished, the second runs
    rc, err, took = _interrupt(proc)
    assert rc == 130, err
    assert took < INTERRUPT_LIMIT_S
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("mcttool study: interrupted") and "resumes" in last
    after = {p.relative_to(target): p.read_bytes() for p in target.rglob("*") if p.is_file()}
    assert after == before                      # the previous result, byte for byte
    staged = tmp_path / "study.partial"
    manifest = json.loads((staged / "mcttool-study.json").read_text())
    assert manifest["state"] == "interrupted"
    assert manifest["runs"]["low/fixed_50m"]["state"] == "done"
    assert "low/oracle" not in manifest["runs"]           # cut short: its file is removed
    assert sorted(p.name for p in (staged / "runs").iterdir()) == ["low_fixed_50m.nc"]

    rerun = subprocess.run([sys.executable, "-m", "mcttool.cli", *args, "--scenario",
                            str(scenario), "--quiet", "--json"], cwd=tmp_path,
                           capture_output=True, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg"))
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads(rerun.stdout)
    assert summary["resumed_runs"] == ["low/fixed_50m"]
    assert not staged.exists()
    assert set(summary["profiles"]["low"]) == {"fixed_50m", "oracle"}


SWEEP_SPEC = """
kind = "closed_loop"
name = "interrupted"
[base]
forecaster = "noisy_truth"
profiles = ["low"]
hours = 1
solver = "daqp"
[grid]
planner = ["fixed_50m", "oracle"]
seed = [0, 1]
"""


@pytest.mark.slow
def test_ctrl_c_on_a_dask_sweep_ends_in_one_line(tmp_path):
    (tmp_path / "spec.toml").write_text(SWEEP_SPEC)
    proc = _start(["sweep", "spec.toml", "--out", "o", "--workers", "2"], tmp_path)
    _wait_for(proc, "Dask:")
    time.sleep(5.0)                           # the workers are inside their first runs
    rc, err, took = _interrupt(proc)
    assert rc == 130, err
    assert took < INTERRUPT_LIMIT_S
    after = [ln for ln in err.splitlines() if ln.strip()]     # stderr after the "Dask:" line
    assert len(after) == 1 and after[0].startswith("mcttool sweep: interrupted"), err
    assert "Traceback" not in err
    assert not list(Path(tmp_path / "o").rglob("*.part"))    # no half-written file left


@pytest.mark.slow
def test_ctrl_c_on_a_study_on_dask_workers_ends_in_one_line(tmp_path):
    """jobs = 2: the profiles run on a Dask LocalCluster; Ctrl-C closes it and says so."""
    scenario = tmp_path / "two.toml"
    scenario.write_text('profiles = ["low", "high"]\nplanners = ["fixed_50m", "oracle"]\n'
                        'forecaster = "noisy_truth"\nsolver = "daqp"\njobs = 2\n')
    target = tmp_path / "study"
    # 4 h runs, two per worker: about 30 s of runs, so the Ctrl-C at 15 s comes while the
    # workers are inside them (with 1 h runs a fast machine had finished them by then)
    proc = _start(["study", "paper", "--hours", "4", "--out", str(target), "--scenario",
                   str(scenario)], tmp_path)
    time.sleep(15.0)                          # the cluster is up and the workers are running
    assert proc.poll() is None, proc.stderr.read()
    rc, err, took = _interrupt(proc)
    assert rc == 130, err
    assert took < INTERRUPT_LIMIT_S
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    # interrupted inside the runs (no profile done), and the command's one line is all it says
    assert len(lines) == 1 and lines[0].startswith("mcttool study: interrupted"), err
    assert not target.exists()                # nothing moved into place
    staged = tmp_path / "study.partial"
    if staged.exists():                       # marked, not left looking complete
        manifest = json.loads((staged / "mcttool-study.json").read_text())
        assert manifest["state"] == "interrupted"
