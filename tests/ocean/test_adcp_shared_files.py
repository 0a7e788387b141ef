"""Every shared real ADCP file either QCs with a correct depth axis or is refused in one line.

The depth axis is checked against the instrument geometry read independently with dolfyn:
bin depth = transducer depth -/+ the bin-centre range (looking up/down), the first bin centre
beyond the blanking distance, bins one cell apart; the orientation is the one the files'
README states. Skipped when the shared folder is absent.
"""

import json
import sys
import warnings
from contextlib import redirect_stdout

import numpy as np
import pytest
import xarray as xr
from adcp_shared import shared_file

from mcttool.cli import main
from mcttool.ocean.readers import read_any

# file -> (orientation per the README, reader options, refusal without them, refusal of the
# QC with them or None when it keeps data)
CASES = {
    "adcp/RDI_withBT.000": ("down", {}, None, None),
    "adcp/RiverPro_test01.PD0": ("down", {}, None, None),
    # Beam velocities 94 % missing: no earth-coordinate velocity survives the rotation.
    "adcp/RDI_7f79.000": ("up", {"instrument_depth": 60.0}, "all 32 bins lie above the sea",
                          "rule 'nonpositive_speed' removed most"),
    "adcp/sentinelv_b5.pd0": ("up", {}, None, None),
    # Correlation at most 25 % (Nortek units) on every beam: nothing passes 50 %.
    "adcp/Sig1000_IMU.ad2cp": ("up", {"instrument_depth": 25.0}, "all 20 bins lie above the",
                               "rule 'correlation' removed most"),
    "adcp/Sig100_avg.ad2cp": ("up", {}, None, None),
    "adcp/AWAC_test01.wpr": ("up", {}, None, None),
    "RDI_test01.000": ("up", {}, None, None),
    "RDI_test01.dolfyn.nc": ("up", {}, None, None),
}


def _dolfyn(path) -> xr.Dataset:
    import mhkit.dolfyn as dolfyn
    with redirect_stdout(sys.stderr), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dolfyn.load(str(path)) if str(path).endswith(".nc") else dolfyn.read(str(path))


def _qc(capsys, path, out, extra):
    rc = main(["ocean", "qc", str(path), "--out", str(out), "--json", *extra])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def _expected_transducer_depth(ds, field):
    """Transducer depth from the record: RDI depth series, else pressure while deployed."""
    if field.ds.attrs["instrument_depth_source"] == "given":
        return field.ds.attrs["instrument_depth_m"]
    if "depth" in ds:
        return float(np.median(ds["depth"].values))
    p = np.asarray(ds["pressure_avg" if "pressure_avg" in ds else "pressure"].values, float)
    p = p[(p > 0) & (p < 11000)]
    deployed = p[p >= 0.5 * np.percentile(p, 95)]
    # 1 dbar = 1e4 Pa; seawater 1027 kg/m3 (dolfyn's reference density, which its equation of
    # state raises by 4.5e-3 kg/m3 per dbar: 1 % at 2300 dbar), g = 9.81 m/s2.
    return float(np.median(deployed)) * 1e4 / (1027 * 9.81)


def _check_geometry(field, ds, orientation):
    """Bin depths = transducer depth -/+ bin-centre range, bins beyond the blank, one cell apart."""
    assert field.ds.attrs["orientation"] == orientation
    rng = np.asarray(ds["range_avg" if field.ds.attrs["profile"] == "avg" else "range"], float)
    z_inst = field.ds.attrs["instrument_depth_m"]
    assert z_inst == pytest.approx(_expected_transducer_depth(ds, field), rel=0.02, abs=0.05)
    sign = -1.0 if orientation == "up" else 1.0
    expect = np.sort(z_inst + sign * rng)
    np.testing.assert_allclose(field.depths, expect[expect >= 0], atol=1e-3)
    cell = ds.attrs.get("cell_size") or ds.attrs.get("cell_size_avg")
    blank = ds.attrs.get("blank_dist") or ds.attrs.get("blank_dist_avg")
    if cell is not None:
        np.testing.assert_allclose(np.diff(rng), float(cell), rtol=1e-4)
        if blank is not None:
            assert rng[0] >= float(blank) + 0.5 * float(cell) - 1e-6


def _options(opts):
    return [x for k, v in opts.items() for x in (f"--{k.replace('_', '-')}", str(v))]


@pytest.mark.parametrize("name", sorted(CASES))
def test_shared_file_qcs_with_the_instrument_geometry_or_is_refused(name, tmp_path, capsys):
    pytest.importorskip("mhkit.dolfyn")
    path = shared_file(name)
    orientation, opts, refusal, qc_refusal = CASES[name]
    if refusal is not None:
        rc, out, err = _qc(capsys, path, tmp_path / "refused.nc", [])
        assert rc == 1 and out == ""
        line = [x for x in err.splitlines() if "error:" in x]
        assert len(line) == 1 and refusal in line[0]
        assert not (tmp_path / "refused.nc").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        field = read_any(path, **opts)
    _check_geometry(field, _dolfyn(path), orientation)
    rc, out, err = _qc(capsys, path, tmp_path / "clean.nc", _options(opts))
    if qc_refusal is not None:
        line = [x for x in err.splitlines() if "error:" in x]
        assert rc == 1 and len(line) == 1 and qc_refusal in line[0]
        assert not (tmp_path / "clean.nc").exists()
        return
    assert rc == 0, err
    rep = json.loads(out)
    assert 0 < rep["good_fraction"] <= 1 and rep["n_removed"] < rep["n_cells"]
    clean = xr.open_dataset(tmp_path / "clean.nc")
    np.testing.assert_allclose(clean["depth"].values, field.depths, atol=1e-3)
    speed = clean["speed"].values
    assert np.isfinite(speed).any() and np.nanmax(speed) > 0
