"""The paper's integrated study: depth planner + Kalman filter + MPC on the nonlinear plant.

:func:`mcttool.sim.study.run_study` runs every (profile, planner) pair of a
:class:`~mcttool.sim.study.StudyConfig`: each hour the planner picks the next depth from a forecast
of the current; every 2 s the Kalman filter reads the sensors and the MPC moves the turbine there
with its two buoyancy tanks, on the nonlinear plant with the lumped-mass cable, driven by the true
current. It writes the study folder (``results.nc``, ``summary.json``, five figures,
``scene.html``, ``report.html``).

The default here is the documentation's small setting: **1 h** per run, both profiles of the
default study (the Florida Current sections ``summer`` and ``winter``), the shipped DQN, the
fixed 50 m baseline and the oracle, with the **noisy-truth forecaster** (the true current with
5 % error) in place of the Gaussian process, whose fit takes 10-35 s per profile, and the DAQP
QP solver. It takes well under a minute on 2 cores. In one hour the planners have made a single
decision, so its gains say little; ``--full`` runs the real study, the defaults of
``mcttool study paper`` (24 h, GP forecast; about 3-5 min on 2 cores).

Usage::

    python examples/ex_paper_study.py [--out DIR] [--jobs N]
    python examples/ex_paper_study.py --full [--out study-out]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mcttool.sim.report import summary_table_text
from mcttool.sim.study import load_config, run_study

#: The documentation's setting (see the module docstring); ``--full`` uses no overrides.
DOCS_SETTING = dict(hours=1, planners=["dqn", "fixed_50m", "oracle"], forecaster="noisy_truth",
                    solver="daqp")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true",
                        help="the real study (mcttool study paper defaults: 24 h, GP forecast)")
    parser.add_argument("--out", type=Path, default=None,
                        help="study folder (default: out/paper-study, or study-out with --full)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="worker processes, one profile each (default: the cores)")
    args = parser.parse_args(argv)

    out = args.out or Path("study-out" if args.full else "out/paper-study")
    config = load_config(jobs=args.jobs) if args.full else load_config(jobs=args.jobs,
                                                                        **DOCS_SETTING)
    print(f"{'full' if args.full else 'documentation'} setting: {config.hours:g} h per run, "
          f"profiles {', '.join(config.profiles)}, planners {', '.join(config.planners)}, "
          f"forecaster {config.forecaster}, QP solver {config.solver}")
    summary = run_study(config, out)
    print(f"{summary['failed_runs']} failed runs; runs took {summary['runs_wall_s']:.0f} s, "
          f"the whole study {summary['wall_s']:.0f} s\n")
    print(summary_table_text(summary))
    print("\n(gain % and plan. %: net energy vs fixed_50m, closed loop and with the planning "
          "model on the same path)")
    print(f"\nstudy folder {out}:")
    for path in sorted(out.iterdir()):
        if path.is_file():
            print(f"  {path.name:<16}{path.stat().st_size / 1e3:>9.0f} kB")
    return 1 if summary["failed_runs"] else 0


if __name__ == "__main__":
    sys.exit(main())
