"""ADCP quality control as the paper's data source and the reference model did it.

The rules run in a fixed order on a field from one of the ADCP readers
(:func:`mcttool.ocean.readers.read_winadcp_mat`, :func:`~mcttool.ocean.readers.read_dolfyn`).
A rule whose input variable is absent is reported as skipped. Each rule only marks cells;
:class:`QCReport` counts how many cells each rule removed that no earlier rule had. The rules,
with the reference model's thresholds from fact sheet §9.4:

1. ``nonpositive_speed``: speed <= 0 or not finite;
2. ``instrument_depth``: whole ensembles with the instrument shallower than 300 m;
3. ``near_surface``: bins shallower than 20 m;
4. ``side_lobe``: bins within ``D (1 - cos(beam_angle)) + one bin`` of the surface, for a
   transducer at depth ``D`` (surface side-lobe reflection, bad data mostly in the top ~50 m,
   §9.5);
5. ``correlation``: fewer than 3 beams with correlation > 64 counts;
6. ``percent_good``: PG4 <= 50 %;
7. ``error_velocity``: |error velocity| > 0.15 m/s. This is the usual RDI screening scale for a
   75 kHz, 5 m-bin profiler; the reference code has no such rule;
8. ``surface_echo``: from bin 30 on (counted from the transducer), an echo-amplitude rise of
   >= 30 counts or a speed drop of > 0.3 m/s from one bin to the next marks the surface. That
   bin and every bin beyond it are removed;
9. ``spike``: despiking. A cell more than 5 scaled MADs from its 5-sample running median in time
   (per bin) is removed;
10. ``gaps``: reported, not removed: runs of missing cells per bin, the longest run and the count.

After the rules, ``fill="reference"`` applies the reference model's rule for the bins above the
shallowest good one: a missing cell takes the last good value **below** it in the same ensemble,
and what still has no value is set to 0 (counted as ``filled_below`` and ``set_to_zero``). The
default ``fill="none"`` leaves NaN, which the GP handles as missing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import xarray as xr

from mcttool.ocean.field import CurrentField


@dataclass(frozen=True)
class QCSettings:
    """Thresholds of :func:`quality_control` (defaults: fact sheet §9.4).

    Attributes
    ----------
    min_instrument_depth_m : float, m
    min_bin_depth_m : float, m
    beam_angle_deg : float, degrees
        Beam angle from the vertical (20° for RDI Workhorse/Long Ranger).
    min_correlation : float, counts
    min_good_beams : int
    min_percent_good : float, %
    max_error_velocity : float, m/s
    surface_check_from_bin : int
    max_echo_rise : float, counts
    max_speed_drop : float, m/s
    spike_window : int, samples (odd)
    spike_threshold : float
        In scaled median absolute deviations.
    fill : {"none", "reference"}
    """

    min_instrument_depth_m: float = 300.0
    min_bin_depth_m: float = 20.0
    beam_angle_deg: float = 20.0
    min_correlation: float = 64.0
    min_good_beams: int = 3
    min_percent_good: float = 50.0
    max_error_velocity: float = 0.15
    surface_check_from_bin: int = 30
    max_echo_rise: float = 30.0
    max_speed_drop: float = 0.3
    spike_window: int = 5
    spike_threshold: float = 5.0
    fill: str = "none"

    def __post_init__(self):
        if self.fill not in ("none", "reference"):
            raise ValueError(f"fill {self.fill!r} must be 'none' or 'reference'")
        if self.spike_window < 3 or self.spike_window % 2 == 0:
            raise ValueError(f"spike_window {self.spike_window} must be an odd integer >= 3")
        if not 0 <= self.beam_angle_deg < 60:
            raise ValueError(f"beam_angle_deg {self.beam_angle_deg} must be within 0..60°")
        if not 1 <= self.min_good_beams <= 4:
            raise ValueError(f"min_good_beams {self.min_good_beams} must be within 1..4")


@dataclass
class QCReport:
    """What :func:`quality_control` did.

    Attributes
    ----------
    n_cells : int
    removed : dict
        Rule name -> cells newly removed by that rule.
    skipped : list of str
        Rules whose input variable was absent.
    gaps : dict
        ``n_gaps`` (runs of missing cells over all bins), ``longest_gap_samples``.
    filled_below, set_to_zero : int
        Cells set by the reference fill rule.
    """

    n_cells: int
    removed: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)
    gaps: dict = field(default_factory=dict)
    filled_below: int = 0
    set_to_zero: int = 0

    @property
    def n_removed(self) -> int:
        """Total cells removed."""
        return int(sum(self.removed.values()))

    @property
    def good_fraction(self) -> float:
        """Fraction of cells kept (0..1)."""
        return 1.0 - self.n_removed / self.n_cells if self.n_cells else float("nan")

    def to_dict(self) -> dict:
        """Plain-dict form (JSON-ready)."""
        d = asdict(self)
        d.update(n_removed=self.n_removed, good_fraction=self.good_fraction)
        return d


def _running_median(x: np.ndarray, w: int) -> np.ndarray:
    """NaN-aware running median along axis 0 (edges use the available samples)."""
    h = w // 2
    pad = np.pad(x, ((h, h), (0, 0)), constant_values=np.nan)
    stack = np.stack([pad[i:i + x.shape[0]] for i in range(w)])
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmedian(stack, axis=0)


def _bins_from_transducer(ds: xr.Dataset) -> np.ndarray | None:
    if "bin" in ds.coords:
        return np.asarray(ds["bin"].values, int)
    return None


def _gap_stats(bad: np.ndarray) -> dict:
    n_gaps, longest = 0, 0
    for j in range(bad.shape[1]):
        col = np.concatenate([[False], bad[:, j], [False]]).astype(int)
        d = np.diff(col)
        starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        n_gaps += starts.size
        if starts.size:
            longest = max(longest, int(np.max(stops - starts)))
    return {"n_gaps": int(n_gaps), "longest_gap_samples": int(longest)}


def quality_control(field: CurrentField, settings: QCSettings | None = None):
    """Apply the ADCP QC rules and return the cleaned field and a report.

    Parameters
    ----------
    field : CurrentField
        Raw field from an ADCP reader (extra variables ``instrument_depth``, ``corr``,
        ``percent_good``, ``error_velocity``, ``echo`` and the ``bin`` coordinate are used
        when present).
    settings : QCSettings, optional

    Returns
    -------
    (CurrentField, QCReport)
        The field with removed cells NaN (or filled by ``fill="reference"``) and ``qc_mask``.
    """
    s = settings or QCSettings()
    ds = field.ds
    speed = field.speed.copy()
    n_t, n_z = speed.shape
    depth = field.depths
    bad = np.zeros((n_t, n_z), bool)
    report = QCReport(n_cells=int(speed.size))

    def apply(name, mask):
        new = mask & ~bad
        report.removed[name] = int(new.sum())
        bad[:] |= mask

    with np.errstate(invalid="ignore"):
        apply("nonpositive_speed", ~np.isfinite(speed) | (speed <= 0))
    if "instrument_depth" in ds:
        inst = np.asarray(ds["instrument_depth"].values, float)
        apply("instrument_depth", np.repeat((~(inst > s.min_instrument_depth_m))[:, None],
                                            n_z, 1))
        z_inst = float(np.nanmedian(inst))
    else:
        report.skipped.append("instrument_depth")
        z_inst = float(ds.attrs.get("instrument_depth_m", np.nan))
    apply("near_surface", np.repeat((depth <= s.min_bin_depth_m)[None, :], n_t, 0))
    if np.isfinite(z_inst) and str(ds.attrs.get("orientation", "up")) == "up":
        cell = float(np.median(np.diff(depth))) if n_z > 1 else 0.0
        contaminated = z_inst * (1 - np.cos(np.radians(s.beam_angle_deg))) + cell
        apply("side_lobe", np.repeat((depth < contaminated)[None, :], n_t, 0))
    else:
        report.skipped.append("side_lobe")
    if "corr" in ds:
        corr = ds["corr"].transpose("time", "depth", ...).values
        n_good = np.sum(corr > s.min_correlation, axis=-1)
        apply("correlation", n_good < s.min_good_beams)
    else:
        report.skipped.append("correlation")
    if "percent_good" in ds:
        apply("percent_good", ~(ds["percent_good"].values > s.min_percent_good))
    else:
        report.skipped.append("percent_good")
    if "error_velocity" in ds:
        with np.errstate(invalid="ignore"):
            apply("error_velocity", np.abs(ds["error_velocity"].values) > s.max_error_velocity)
    else:
        report.skipped.append("error_velocity")
    bins = _bins_from_transducer(ds)
    if bins is not None:
        order = np.argsort(bins)               # from the transducer outwards
        sp = speed[:, order]
        with np.errstate(invalid="ignore"):
            trigger = np.zeros((n_t, n_z), bool)
            drop = sp[:, :-1] - sp[:, 1:] > s.max_speed_drop
            trigger[:, 1:] |= drop
            if "echo" in ds:
                ea = ds["echo"].values[:, order]
                trigger[:, 1:] |= (ea[:, 1:] - ea[:, :-1]) >= s.max_echo_rise
        trigger &= (bins[order] >= s.surface_check_from_bin)[None, :]
        beyond = np.cumsum(trigger, axis=1) > 0
        mask = np.zeros_like(beyond)
        mask[:, order] = beyond
        apply("surface_echo", mask)
    else:
        report.skipped.append("surface_echo")
    clean = np.where(bad, np.nan, speed)
    if n_t >= s.spike_window:
        med = _running_median(clean, s.spike_window)
        dev = clean - med
        with np.errstate(invalid="ignore"):
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                mad = 1.4826 * np.nanmedian(np.abs(dev), axis=0)
            apply("spike", np.abs(dev) > s.spike_threshold * np.maximum(mad, 1e-3)[None, :])
    else:
        report.skipped.append("spike")
    report.gaps = _gap_stats(bad)

    out = ds.copy()
    values = {}
    for name in ("speed", "east", "north"):
        if name in out:
            values[name] = np.where(bad, np.nan, np.asarray(out[name].values, float))
    if s.fill == "reference":
        values, report.filled_below, report.set_to_zero = _reference_fill(values, bad, depth)
    for name, v in values.items():
        out[name] = (("time", "depth"), v, out[name].attrs)
    out["qc_mask"] = (("time", "depth"), (~bad).astype(np.int8))
    out.attrs["qc"] = "mcttool.ocean.qc.quality_control " + str(asdict(s))
    return CurrentField(out), report


def _reference_fill(values, bad, depth):
    """Reference model: fill from the last good value below; what remains becomes 0."""
    filled = {}
    n_below = n_zero = 0
    for name, v in values.items():
        v = v.copy()
        # Walk from the deepest bin upwards carrying the last good value.
        last = np.full(v.shape[0], np.nan)
        for j in range(v.shape[1] - 1, -1, -1):
            miss = np.isnan(v[:, j])
            if name == "speed":
                n_below += int(np.sum(miss & np.isfinite(last)))
            v[miss, j] = last[miss]
            last = np.where(np.isfinite(v[:, j]), v[:, j], last)
        rest = np.isnan(v)
        if name == "speed":
            n_zero = int(rest.sum())
        v[rest] = 0.0
        filled[name] = v
    return filled, n_below, n_zero
