"""Forecast-noise robustness of the depth planners: energy vs noise level, mean and spread.

The shape of the planning paper's robustness table, as a sweep (``examples/sweep_noise.toml``,
run with :func:`mcttool.sweep.run_sweep` on a Dask LocalCluster):

1. the shipped DQN, receding-horizon DP on the forecast mean (``rh_dp``) and fixed 50 m;
2. forecast noise of 5, 10, 15 and 20 % (the noisy-truth forecaster: the true future plus a
   seeded error, correlated in depth, growing with the lead time);
3. on both shears, ``--runs`` samples per level -- each a held-out day and a noise seed drawn
   by the spec's seeded random design, the same samples for every planner and level;
4. every run is a 24 h planner-only run priced by the planning power model on the true field.

It prints, per shear, planner and noise level, the mean and standard deviation over the runs
of the net energy (kWh per 24 h) and of the paired gain over fixed 50 m on the same sample
(%), and draws the gains with their spread (``noise_robustness.png`` in ``--out``). The
sweep's files (``sweep.nc``, ``sweep_summary.json``, ``runs/``) are in ``--out`` too, so a
second call -- or a call with more runs -- only runs what is missing.

The default (10 runs per level) keeps this under a minute; ``--full`` runs the paper's 100.

Usage::

    python examples/noise_robustness.py [--runs 10 | --full] [--out DIR] [--workers 2] [--serial]
                                        [--fresh]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
import tomllib
from pathlib import Path

import xarray as xr

from mcttool.sweep import run_sweep, spec_from_dict

SPEC = Path(__file__).resolve().parent / "sweep_noise.toml"
PLANNERS = ("dqn", "rh_dp", "fixed_50m")
BASELINE = "fixed_50m"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="planner energy vs forecast-noise level")
    parser.add_argument("--runs", type=int, default=10, help="runs per noise level (default 10)")
    parser.add_argument("--full", action="store_true", help="the paper's 100 runs per level")
    parser.add_argument("--out", type=Path, default=Path("results/noise_robustness"))
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster workers (default: the machine's cores)")
    parser.add_argument("--serial", action="store_true", help="no Dask: one run after another")
    parser.add_argument("--fresh", action="store_true",
                        help="delete the runs already in --out first (default: resume from them)")
    args = parser.parse_args(argv)
    runs = 100 if args.full else args.runs
    if runs < 2:
        parser.error(f"--runs {runs} must be >= 2 (a spread needs two runs)")

    with SPEC.open("rb") as fh:
        data = tomllib.load(fh)
    data["random"]["n"] = runs
    spec = spec_from_dict(data, source=SPEC)
    if args.fresh:
        for name in ("runs", "sweep.nc", "sweep_summary.json"):
            path = args.out / name
            shutil.rmtree(path) if path.is_dir() else path.unlink(missing_ok=True)
    t0 = time.perf_counter()
    summary = run_sweep(spec, args.out, serial=args.serial, workers=args.workers)
    wall = time.perf_counter() - t0
    who = ("" if not summary["n_executed"] else " serially" if args.serial else
           f" on {summary['workers']['n_workers']} Dask workers")
    print(f"{summary['n_runs']} runs of 24 h: {summary['n_executed']} executed{who}, "
          f"{summary['n_resumed']} read from disk, {summary['n_failed']} failed, in {wall:.1f} s")
    if summary["n_failed"]:
        for f in summary["failed"]:
            print(f"failed: {f['coords']}: {f['error']}", file=sys.stderr)
        return 1

    ds = xr.load_dataset(args.out / "sweep.nc")
    energy = ds["energy_kwh"]
    gain = 100.0 * (energy - energy.sel(planner=BASELINE)) / energy.sel(planner=BASELINE)
    print(f"\nnet energy per 24 h (kWh) and gain over fixed 50 m on the same sample (%), "
          f"mean +- std over {runs} runs per level")
    print(f"{'shear':<5} {'planner':<10} {'noise %':>7} {'energy kWh':>18} {'gain %':>15}")
    for shear in ds["profile"].values:
        for name in PLANNERS:
            for nf in ds["noise_fraction"].values:
                e = energy.sel(profile=shear, planner=name, noise_fraction=nf)
                g = gain.sel(profile=shear, planner=name, noise_fraction=nf)
                print(f"{shear:<5} {name:<10} {100 * nf:>7.0f} "
                      f"{float(e.mean()):>9.1f} +- {float(e.std(ddof=1)):>5.1f} "
                      f"{float(g.mean()):>7.2f} +- {float(g.std(ddof=1)):>4.2f}")
    png = plot(gain, args.out / "noise_robustness.png", runs)
    print(f"\nwrote {png} and {args.out / 'sweep.nc'}")
    return 0


def plot(gain: xr.DataArray, path: Path, runs: int) -> Path:
    """Gain over fixed 50 m vs noise level, mean +- one standard deviation, one panel per shear."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shears = list(gain["profile"].values)
    fig, axes = plt.subplots(1, len(shears), figsize=(4.2 * len(shears), 3.4), sharey=True,
                             squeeze=False)
    x = 100.0 * gain["noise_fraction"].values
    for ax, shear in zip(axes[0], shears):
        for k, name in enumerate(PLANNERS):
            g = gain.sel(profile=shear, planner=name)
            mean, std = g.mean("sample").values, g.std("sample", ddof=1).values
            ax.errorbar(x + 0.25 * (k - 1), mean, yerr=std, marker="o", capsize=3, label=name)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(f"{shear} shear")
        ax.set_xlabel("forecast noise at 1 h lead (%)")
        ax.set_xticks(x)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("gain over fixed 50 m (%)")
    axes[0][-1].legend(fontsize=8)
    fig.suptitle(f"24 h net energy gain, mean +- std over {runs} runs per level", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(main())
