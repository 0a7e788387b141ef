"""What the shipped current fields offer a depth planner: ``ocean describe`` on each default.

Prints, for the separable defaults (``low``, ``high``) and the Florida Current section defaults
(``summer``, ``winter``), the statistics of :func:`mcttool.ocean.describe.describe_field`
(hourly means over the planner's 40–200 m). With an output folder as argument it also draws a
section snapshot and the first 10 days of the ``summer`` mooring record.

    python examples/ex_describe_fields.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from mcttool.ocean.default_data import (DEFAULT_DT_S, DEFAULT_NAMES, SECTION_DAYS,
                                        SECTION_DEFAULTS, load_default_field)
from mcttool.ocean.describe import describe_field

ROWS = [("hours", lambda d: f"{d['n_hours']}"),
        ("depth of max speed p5/p50/p95 [m]",
         lambda d: "{p5:g} / {p50:g} / {p95:g}".format(**d["depth_of_max_speed_m"])),
        ("best depth not the shallowest",
         lambda d: f"{d['fraction_hours_best_depth_not_shallowest']:.3f}"),
        ("power gain best vs 40 m [%]",
         lambda d: f"{d['power_gain_best_over_shallowest_percent']:.2f}"),
        ("profile monotone", lambda d: f"{d['fraction_hours_profile_monotone']:.3f}"),
        ("turbulence corr. 10 / 25 / 50 m",
         lambda d: " / ".join(f"{d['turbulence_depth_correlation'][k]:.2f}"
                              for k in ("10", "25", "50"))),
        ("mean speed 40 / 100 / 200 m [m/s]",
         lambda d: " / ".join(f"{d['mean_speed_m_s'][d['depths_m'].index(z)]:.2f}"
                              for z in (40.0, 100.0, 200.0)))]


def main(out_dir=None):
    described = {name: describe_field(load_default_field(name), name) for name in DEFAULT_NAMES}
    width = 36
    print(f"{'':{width}s}" + "".join(f"{n:>20s}" for n in described))
    for label, fmt in ROWS:
        print(f"{label:{width}s}" + "".join(f"{fmt(d):>20s}" for d in described.values()))
    if out_dir is not None:
        from mcttool.ocean import florida_current as fc
        from mcttool.viz.florida_current_figures import plot_section_and_mooring
        spec = SECTION_DEFAULTS["summer"]
        # The same draws as the shipped field (one Generator, processes drawn first).
        proc = fc.draw_processes(SECTION_DAYS, DEFAULT_DT_S, np.random.default_rng(spec["seed"]),
                                 spec["start"])
        x = np.arange(-30.0, 41.0, 2.0)
        z = np.arange(0.0, 326.0, 5.0)
        along, _ = fc.section_snapshot(proc, 144 * 3, x, z)
        path = plot_section_and_mooring(x, z, along, load_default_field("summer"),
                                        Path(out_dir) / "florida_current.png")
        print(f"wrote {path.name}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
