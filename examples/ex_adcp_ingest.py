"""An instrument record through qc -> fit -> forecast -> a short study.

No public ADCP file covers the turbine's 40-200 m range, so the record is a synthetic moored
ADCP (:mod:`mcttool.ocean.synthetic_adcp`): an up-looking 75 kHz Workhorse at 232 m, 4 m cells,
2.5 days of 10-minute ensembles, written as a dolfyn NetCDF with ``mhkit.dolfyn.save``, with
deck ensembles, surface side-lobe contamination, spikes and poorly correlated cells planted.

1. ``mcttool ocean qc``: read with dolfyn, the generic preset (the record is not the reference
   site's), the per-rule report; the ``gulfstream`` preset refuses this record, in one line;
2. put the cleaned field on regular grids: 10 minutes for the study (one missing ensemble is
   bridged, longer gaps stay NaN) and 30-minute means for the GP;
3. ``mcttool ocean fit`` on the first 2 days, checking the 40-200 m coverage up front, and
   ``mcttool ocean forecast`` 12 h ahead from day 2 with the forecast figure;
4. ``mcttool study paper --scenario`` on the record (``data = { site = ... }``): 1 h from
   06:00 of day 1, DQN against fixed 50 m, noisy-truth forecaster (the GP fit is step 3).

Usage::

    python examples/ex_adcp_ingest.py [--out DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path

import numpy as np

from mcttool.cli import main as mcttool
from mcttool.ocean import CurrentField, coverage
from mcttool.ocean.synthetic_adcp import write_synthetic_adcp

DEPTH_RANGE_M = (40.0, 200.0)      # the planner's depth limits (PlanningSettings)


def run(argv: list[str], expect: int = 0) -> dict | None:
    """Run one ``mcttool`` command as typed, print it, return its JSON (if any)."""
    print("$ mcttool " + " ".join(argv))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = mcttool(argv)
    if rc != expect:
        sys.stderr.write(err.getvalue())
        raise SystemExit(f"exit {rc}, expected {expect}")
    if rc != 0:
        print("  exit", rc, "->", [x for x in err.getvalue().splitlines() if "error:" in x][0])
        return None
    return json.loads(out.getvalue()) if "--json" in argv else None


def qc_step(raw: Path, out: Path) -> CurrentField:
    # --force: a rerun replaces this example's own outputs in its --out folder
    rep = run(["ocean", "qc", str(raw), "--out", str(out / "clean.nc"), "--plot-dir",
               str(out / "figs"), "--force", "--json"])
    inst = rep["instrument"]
    print(f"  {inst['instrument']} looking {inst['orientation']} ({inst['orientation_source']}),"
          f" transducer {inst['instrument_depth_m']:.2f} m ({inst['instrument_depth_source']}),"
          f" bins {rep['depth_min_m']:.1f}..{rep['depth_max_m']:.1f} m")
    print(f"  preset {rep['preset']}: kept {rep['good_fraction']:.1%} of {rep['n_cells']} cells")
    for rule, n in rep["removed"].items():
        print(f"    {rule:18s} {n:6d}")
    for rule, why in rep["skip_reasons"].items():
        print(f"    {rule:18s} skipped: {why}")
    run(["ocean", "qc", str(raw), "--preset", "gulfstream", "--out", str(out / "ref.nc")],
        expect=1)
    return CurrentField.from_netcdf(out / "clean.nc")


def grids(clean: CurrentField, out: Path) -> tuple[Path, Path]:
    deployed = np.flatnonzero(np.isfinite(clean.speed).any(axis=1))[0]
    clean = clean.sel_time(float(clean.times_s[deployed]), float(clean.times_s[-1]))
    study = clean.resample(600.0).sel_depth(30.0, 210.0)
    try:
        coverage.check_complete(study, *DEPTH_RANGE_M)
    except ValueError as exc:
        print(f"  10-minute grid, gaps up to 20 min bridged: {exc}")
    # The plant sees a 1 h running mean of the record, so bridging gaps up to 1 h changes
    # little; the last ensemble lost cells to QC and has no later one to bridge to.
    study = clean.resample(600.0, max_gap_s=3600.0).sel_depth(30.0, 210.0)
    study = study.sel_time(0.0, float(study.times_s[-2]))
    coverage.check_complete(study, *DEPTH_RANGE_M)
    print(f"  study field (gaps up to 1 h bridged): {study}")
    gp_field = clean.resample(1800.0)
    return study.to_netcdf(out / "site_10min.nc"), gp_field.to_netcdf(out / "site_30min.nc")


def gp_steps(gp_file: Path, out: Path) -> None:
    info = run(["ocean", "fit", str(gp_file), "--train-days", "2", "--window-days", "1",
                "--max-iter", "25", "--depth-range", *map(str, DEPTH_RANGE_M), "--save",
                str(out / "gp.json"), "--force", "--json"])
    print(f"  fit {info['fit_s']:.1f} s, {info['iterations']} iterations, "
          f"{info['n_obs']} cells; bins left out (too little data): "
          f"{len(info['dropped_depths_m'])}")
    fc = run(["ocean", "forecast", str(gp_file), "--model", str(out / "gp.json"),
              "--t0-hours", "48", "--horizon-hours", "12", "--out", str(out / "forecast.nc"),
              "--plot-dir", str(out / "figs"), "--force", "--json"])
    print(f"  forecast {fc['n_times']} x {fc['n_depths']}: mean "
          f"{fc['mean_speed_range_m_s'][0]:.2f}..{fc['mean_speed_range_m_s'][1]:.2f} m/s, std "
          f"{fc['std_range_m_s'][0]:.2f}..{fc['std_range_m_s'][1]:.2f} m/s")


def study_step(study_file: Path, out: Path) -> None:
    scenario = out / "site.toml"
    scenario.write_text(f'hours = 1\nday = 1\nstart_hour = 6.0\nprofiles = ["site"]\n'
                        f'planners = ["dqn", "fixed_50m"]\nforecaster = "noisy_truth"\n'
                        f'solver = "daqp"\ndata = {{ site = "{study_file}" }}\n')
    summary = run(["study", "paper", "--scenario", str(scenario), "--out", str(out / "study"),
                   "--quiet", "--json"])
    for planner, row in summary["profiles"]["site"].items():
        print(f"  {planner:10s} {row['energy_kwh']:8.1f} kWh, rms tracking "
              f"{row['rms_tracking_error_m']:.2f} m")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/adcp-ingest"))
    args = parser.parse_args(argv)
    out = args.out
    raw = write_synthetic_adcp(out / "adcp_mooring.nc")
    print(f"instrument file {raw} ({raw.stat().st_size / 1e3:.0f} kB, dolfyn NetCDF)\n")
    clean = qc_step(raw, out)
    study_file, gp_file = grids(clean, out)
    gp_steps(gp_file, out)
    study_step(study_file, out)
    print("\nfigures: " + ", ".join(sorted(p.name for p in (out / "figs").glob("*.png"))
                                   + sorted(p.name for p in (out / "study").glob("*.png"))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
