"""How much of the §9.2 turbulence spectrum the plant meets, with each way of synthesising it.

The along-stream spectrum ``S(f) ~ f^(-5/3)`` from 1/3600 Hz to the loop's Nyquist frequency
(0.25 Hz) is the whole. A field's 10-minute record holds ``S sinc^2(f T)`` up to its Nyquist
frequency (1/1200 Hz); the sea-state scenario adds that band as a continuous flow
(:func:`mcttool.sim.environment.ensemble_turbulence`), a study's plant meets the record
interpolated linearly between samples, which keeps a further ``sinc^4(f dt)``. Printed (with
``--json`` one JSON object on stdout) per setting: the share of the whole the record's band and
the plant's :class:`~mcttool.sim.environment.Turbulence` carry, and the share missing, for the
sharp band from 1/600 Hz and for the weight the toolbox uses.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/diag_turbulence_band.py [--json]``.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from mcttool.cli_util import json_text
from mcttool.sim.environment import (TURBULENCE_BAND_HZ, TURBULENCE_ENSEMBLE_S, TURBULENCE_TI,
                                     Turbulence, ensemble_turbulence)

F_HIGH_HZ = 0.25          # the loop's Nyquist frequency at Ts = 2 s


def _share(weight) -> float:
    """Integral of f^(-5/3) weight(f) over [1/3600 Hz, F_HIGH_HZ] over the unweighted one."""
    f = np.geomspace(TURBULENCE_BAND_HZ[0], F_HIGH_HZ, 400001)
    s = f ** (-5.0 / 3.0)
    return float(np.trapezoid(s * weight(f), f) / np.trapezoid(s, f))


def shares() -> list[dict]:
    """One row per setting: the record's share, the plant turbulence's and the missing one."""
    T = TURBULENCE_ENSEMBLE_S
    whole = Turbulence(0, F_HIGH_HZ, ensemble_s=None).std[0] ** 2

    def turb(**kw) -> float:
        return float(Turbulence(0, F_HIGH_HZ, **kw).std[0] ** 2 / whole)

    continuous = float(ensemble_turbulence(0, TURBULENCE_TI).std[0] ** 2 / whole)
    interpolated = _share(lambda f: np.where(f < 0.5 / T, np.sinc(f * T) ** 6, 0.0))
    sharp = turb(f_low_hz=1.0 / T, ensemble_s=None)
    rows = [("scenario (continuous ensemble band)", "sharp band from 1/600 Hz", continuous, sharp),
            ("scenario (continuous ensemble band)", "1 - sinc^2 below 1/1200 Hz", continuous,
             turb()),
            ("study (interpolated record)", "sharp band from 1/600 Hz", interpolated, sharp),
            ("study (interpolated record)", "1 - sinc^2 sinc^4 below 1/1200 Hz", interpolated,
             turb(interval_s=T))]
    return [{"plant": p, "turbulence": w, "record_share": r, "turbulence_share": t,
             "missing_share": 1.0 - r - t} for p, w, r, t in rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    rows = shares()
    if args.json:
        sys.stdout.write(json_text({"rows": rows}, indent=None))
        return
    print(f"{'plant':38s}{'turbulence':36s}{'record':>8s}{'turb.':>8s}{'missing':>9s}")
    for r in rows:
        print(f"{r['plant']:38s}{r['turbulence']:36s}{r['record_share']:8.3f}"
              f"{r['turbulence_share']:8.3f}{r['missing_share']:9.3f}")


if __name__ == "__main__":
    main()
