"""ADCP quality control with named presets, thresholds in each instrument's units, a report.

The rules run in a fixed order on a raw field from one of the ADCP readers
(:func:`mcttool.ocean.readers.read_winadcp_mat`, :func:`~mcttool.ocean.readers.read_dolfyn`).
A rule whose input variable is absent is reported as skipped, with the reason. Each rule only
marks cells; :class:`QCReport` counts how many cells each rule removed that no earlier rule had.

1. ``nonpositive_speed``: speed <= 0 or not finite;
2. ``instrument_depth``: whole ensembles with the transducer shallower than
   ``min_instrument_depth_m`` or not deployed (the reader marks those NaN);
3. ``near_surface``: bins shallower than ``min_bin_depth_m``;
4. ``side_lobe``: looking up, bins within ``D (1 - cos(beam_angle)) + one bin`` of the
   surface for a transducer at depth ``D`` (surface side-lobe reflection, RDI's rule of thumb;
   bad data mostly in the top ~50 m at the reference site, fact sheet §9.5). The beam angle is
   the instrument's own (dolfyn ``beam_angle``) unless the preset fixes it;
5. ``correlation``: fewer than ``min_good_beams`` beams above the correlation threshold, in
   the instrument's units: RDI counts (0-255) or Nortek percent;
6. ``percent_good``: recorded in earth coordinates, PG4 (4-beam solutions) <= the threshold;
   recorded in beam coordinates, fewer than ``min_good_beams`` beams above it;
7. ``error_velocity``: |error velocity| > ``max_error_velocity`` (RDI, earth coordinates);
8. ``surface_echo``: looking up, within the search zone an echo-amplitude rise >=
   ``max_echo_rise`` (counts; dB for Nortek Signatures) or a speed drop > ``max_speed_drop``
   from one bin to the next, going away from the transducer, marks the surface: that bin and
   every bin beyond it are removed. The ``gulfstream`` preset searches from bin
   ``surface_check_from_bin`` counted from the transducer (the reference code's rule for its
   5 m bins); the ``generic`` preset searches the bins within ``surface_zone_fraction`` of the
   water above the transducer (plus three cells) of the surface, so the rule cannot fire deep
   in the water column on fine bins;
9. ``spike``: a cell more than ``spike_threshold`` robust scales from its running median in
   time (per bin). The scale is the largest of the scaled MAD of the residuals, the scaled MAD
   of the first differences over sqrt(2), and ``spike_min_scale``, so it cannot collapse on a
   smooth or quantised record where most residuals are exactly zero;
10. ``implausible_speed``: speed above :data:`mcttool.ocean.field.MAX_PLAUSIBLE_SPEED_M_S`
    after the other rules (one bad cell no longer rejects a record).

``gaps`` are reported, not removed. A QC that keeps less than ``min_kept_fraction`` of the cells
raises ``ValueError`` naming the rule that removed most (:class:`QCRefused`).

After the rules, ``fill="reference"`` applies the reference model's rule for the bins above the
shallowest good one: a missing cell takes the last good value **below** it in the same ensemble,
and what still has no value is set to 0 (counted as ``filled_below`` and ``set_to_zero``). The
default ``fill="none"`` leaves NaN, which the GP handles as missing.
"""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import xarray as xr

from mcttool.ocean.field import MAX_PLAUSIBLE_SPEED_M_S, CurrentField

PRESETS = ("gulfstream", "generic")


@dataclass(frozen=True)
class QCSettings:
    """Thresholds of :func:`quality_control`. The defaults are the ``gulfstream`` preset.

    Attributes
    ----------
    preset : {"gulfstream", "generic"}
        Name recorded in the report (see :func:`preset_settings`).
    min_instrument_depth_m : float, m
        Reference: 300 m (fact sheet §9.4). Ensembles not deployed are removed at any value.
    min_bin_depth_m : float, m
        Reference: 20 m (§9.4).
    beam_angle_deg : float or None, degrees
        Beam angle from the vertical; None takes the instrument's (20° RDI Workhorse,
        25° Nortek Signature / RDI Sentinel V).
    min_correlation : float, counts
        RDI correlation threshold (reference: 64 counts, §9.4).
    min_correlation_percent : float, %
        Nortek correlation threshold; 50 % is dolfyn's ``correlation_filter`` default.
    min_good_beams : int
    min_percent_good : float, %
        Reference: PG4 > 50 % (§9.4).
    max_error_velocity : float, m/s
        0.15 m/s is the usual RDI screening scale of a 75 kHz, 5 m-bin profiler; the reference
        code has no such rule.
    surface_check_from_bin : int or None
        Reference: bins >= 30 (§9.4). None: use ``surface_zone_fraction``.
    surface_zone_fraction : float
        Share of the water above the transducer, next to the surface, searched for the
        surface echo when ``surface_check_from_bin`` is None.
    max_echo_rise : float, counts
        Reference: 30 counts (§9.4). For an instrument reporting dB it is converted at
        0.45 dB/count (RDI's nominal echo-intensity scale).
    max_speed_drop : float, m/s
        Reference: 0.3 m/s (§9.4).
    spike_window : int, samples (odd)
    spike_threshold : float
        In robust scales.
    spike_min_scale : float, m/s
        Floor of the despiking scale: 0.02 m/s, a choice below any current change the planner
        acts on and above the 1 mm/s quantisation of instrument records.
    min_kept_fraction : float
        A QC keeping less than this share of the cells is refused (0 disables).
    fill : {"none", "reference"}
    """

    preset: str = "gulfstream"
    min_instrument_depth_m: float = 300.0
    min_bin_depth_m: float = 20.0
    beam_angle_deg: float | None = 20.0
    min_correlation: float = 64.0
    min_correlation_percent: float = 50.0
    min_good_beams: int = 3
    min_percent_good: float = 50.0
    max_error_velocity: float = 0.15
    surface_check_from_bin: int | None = 30
    surface_zone_fraction: float = 0.1
    max_echo_rise: float = 30.0
    max_speed_drop: float = 0.3
    spike_window: int = 5
    spike_threshold: float = 5.0
    spike_min_scale: float = 0.02
    min_kept_fraction: float = 0.1
    fill: str = "none"

    def __post_init__(self):
        if self.preset not in PRESETS:
            raise ValueError(f"preset {self.preset!r} must be one of {PRESETS}")
        if self.fill not in ("none", "reference"):
            raise ValueError(f"fill {self.fill!r} must be 'none' or 'reference'")
        if self.spike_window < 3 or self.spike_window % 2 == 0:
            raise ValueError(f"spike_window {self.spike_window} must be an odd integer >= 3")
        if self.beam_angle_deg is not None and not 0 <= self.beam_angle_deg < 60:
            raise ValueError(f"beam_angle_deg {self.beam_angle_deg} must be within 0..60°")
        if not 1 <= self.min_good_beams <= 4:
            raise ValueError(f"min_good_beams {self.min_good_beams} must be within 1..4")
        if not 0 <= self.min_kept_fraction <= 1:
            raise ValueError(f"min_kept_fraction {self.min_kept_fraction} must be within 0..1")
        if not 0 < self.surface_zone_fraction <= 1:
            raise ValueError(f"surface_zone_fraction {self.surface_zone_fraction} must be "
                             "within (0, 1]")
        if not self.spike_min_scale > 0:
            raise ValueError(f"spike_min_scale {self.spike_min_scale} m/s must be > 0")


def preset_settings(name: str, **overrides) -> QCSettings:
    """Settings of a named preset, with overrides.

    * ``gulfstream``: the reference processing of the paper's 75 kHz ADCP at ~400 m
      (fact sheet §9.4), right only for that kind of record;
    * ``generic``: no site depths (only ensembles not deployed are removed, no bin-depth
      cut), the instrument's own beam angle, the surface echo searched near the surface only,
      no error-velocity rule (its scale depends on frequency and bin size).
    """
    if name == "gulfstream":
        base = QCSettings()
    elif name == "generic":
        base = QCSettings(preset="generic", min_instrument_depth_m=0.0, min_bin_depth_m=0.0,
                          beam_angle_deg=None, max_error_velocity=float("inf"),
                          surface_check_from_bin=None)
    else:
        raise ValueError(f"preset {name!r} must be one of {PRESETS}")
    return replace(base, **{k: v for k, v in overrides.items() if v is not None})


def auto_preset(field: CurrentField) -> str:
    """``gulfstream`` for a WinADCP export (the reference processing's input), else ``generic``."""
    return "gulfstream" if field.ds.attrs.get("reader") == "winadcp" else "generic"


class QCRefused(ValueError):
    """Quality control kept less than the stated fraction of the cells."""


@dataclass
class QCReport:
    """What :func:`quality_control` did.

    Attributes
    ----------
    n_cells : int
    removed : dict
        Rule name -> cells newly removed by that rule.
    skipped : list of str
        Rules that did not run.
    skip_reasons : dict
        Rule name -> why it did not run.
    gaps : dict
        ``n_gaps`` (runs of missing cells over all bins), ``longest_gap_samples``.
    filled_below, set_to_zero : int
        Cells set by the reference fill rule.
    preset : str
    """

    n_cells: int
    removed: dict = field(default_factory=dict)
    skipped: list = field(default_factory=list)
    skip_reasons: dict = field(default_factory=dict)
    gaps: dict = field(default_factory=dict)
    filled_below: int = 0
    set_to_zero: int = 0
    preset: str = "gulfstream"

    @property
    def n_removed(self) -> int:
        """Total cells removed."""
        return int(sum(self.removed.values()))

    @property
    def good_fraction(self) -> float:
        """Fraction of cells kept (0..1)."""
        return 1.0 - self.n_removed / self.n_cells if self.n_cells else float("nan")

    def skip(self, rule: str, reason: str) -> None:
        self.skipped.append(rule)
        self.skip_reasons[rule] = reason

    def to_dict(self) -> dict:
        """Plain-dict form (JSON-ready)."""
        d = asdict(self)
        d.update(n_removed=self.n_removed, good_fraction=self.good_fraction)
        return d


def _nan_quiet(func, *args, **kwargs):
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return func(*args, **kwargs)


def _running_median(x: np.ndarray, w: int) -> np.ndarray:
    """NaN-aware running median along axis 0 (edges use the available samples)."""
    h = w // 2
    pad = np.pad(x, ((h, h), (0, 0)), constant_values=np.nan)
    stack = np.stack([pad[i:i + x.shape[0]] for i in range(w)])
    return _nan_quiet(np.nanmedian, stack, axis=0)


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


class _Marker:
    """The growing mask of removed cells and the per-rule counts."""

    def __init__(self, shape, report: QCReport):
        self.bad = np.zeros(shape, bool)
        self.report = report

    def apply(self, name: str, mask: np.ndarray) -> None:
        mask = np.broadcast_to(mask, self.bad.shape)
        self.report.removed[name] = int((mask & ~self.bad).sum())
        self.bad |= mask


def _transducer_depth(ds: xr.Dataset) -> float:
    if "instrument_depth" in ds and np.any(np.isfinite(ds["instrument_depth"].values)):
        return float(np.nanmedian(ds["instrument_depth"].values))
    return float(ds.attrs.get("instrument_depth_m", np.nan))


def _geometry_rules(ds, depth, s, m: _Marker) -> None:
    """instrument_depth, near_surface, side_lobe."""
    rep = m.report
    if "instrument_depth" in ds:
        inst = np.asarray(ds["instrument_depth"].values, float)
        with np.errstate(invalid="ignore"):
            # The reference keeps ensembles deeper than 300 m; a NaN depth is never kept.
            out = ~(inst > s.min_instrument_depth_m) if s.min_instrument_depth_m > 0 \
                else ~np.isfinite(inst)
        m.apply("instrument_depth", out[:, None])
    else:
        rep.skip("instrument_depth", "no instrument depth series")
    m.apply("near_surface", (depth <= s.min_bin_depth_m)[None, :])
    z_inst = _transducer_depth(ds)
    angle = s.beam_angle_deg if s.beam_angle_deg is not None else \
        float(ds.attrs.get("beam_angle_deg", np.nan))
    if str(ds.attrs.get("orientation", "up")) != "up":
        rep.skip("side_lobe", "instrument looks down (no surface in its beams)")
    elif not (np.isfinite(z_inst) and np.isfinite(angle)):
        rep.skip("side_lobe", "transducer depth or beam angle unknown")
    else:
        cell = float(np.median(np.diff(depth))) if depth.size > 1 else 0.0
        contaminated = z_inst * (1 - np.cos(np.radians(angle))) + cell
        m.apply("side_lobe", (depth < contaminated)[None, :])


def _beam_rules(ds, s, m: _Marker) -> None:
    """correlation, percent_good, error_velocity in the instrument's units."""
    rep = m.report
    if "corr" in ds:
        corr = ds["corr"].transpose("time", "depth", ...).values
        pct = ds.attrs.get("corr_units", "counts") == "%"
        thresh = s.min_correlation_percent if pct else s.min_correlation
        m.apply("correlation", np.sum(corr > thresh, axis=-1) < s.min_good_beams)
    else:
        rep.skip("correlation", "no correlation variable")
    if "percent_good" in ds:
        m.apply("percent_good", ~(ds["percent_good"].values > s.min_percent_good))
    elif "percent_good_beam" in ds:
        pg = ds["percent_good_beam"].transpose("time", "depth", ...).values
        m.apply("percent_good", np.sum(pg > s.min_percent_good, axis=-1) < s.min_good_beams)
    else:
        rep.skip("percent_good", "no percent-good variable")
    if "error_velocity" in ds and np.isfinite(s.max_error_velocity):
        with np.errstate(invalid="ignore"):
            m.apply("error_velocity", np.abs(ds["error_velocity"].values) > s.max_error_velocity)
    else:
        rep.skip("error_velocity", "no error velocity" if "error_velocity" not in ds
                 else f"preset {s.preset} has no error-velocity rule")


def _surface_zone(ds, depth, bins_out, s) -> np.ndarray:
    """Bins (in transducer-outward order) where the surface echo is searched for."""
    if s.surface_check_from_bin is not None:
        return bins_out >= s.surface_check_from_bin
    z_inst = _transducer_depth(ds)
    cell = float(np.median(np.diff(np.sort(depth)))) if depth.size > 1 else 0.0
    return depth <= s.surface_zone_fraction * z_inst + 3 * cell


def _surface_echo_rule(ds, speed, depth, s, m: _Marker) -> None:
    rep = m.report
    if "bin" not in ds.coords:
        rep.skip("surface_echo", "no bin numbers")
        return
    if str(ds.attrs.get("orientation", "up")) != "up":
        rep.skip("surface_echo", "instrument looks down")
        return
    bins = np.asarray(ds["bin"].values, int)
    order = np.argsort(bins)               # from the transducer outwards
    sp = speed[:, order]
    n_t, n_z = speed.shape
    trigger = np.zeros((n_t, n_z), bool)
    with np.errstate(invalid="ignore"):
        trigger[:, 1:] |= sp[:, :-1] - sp[:, 1:] > s.max_speed_drop
        if "echo" in ds:
            rise = s.max_echo_rise * (0.45 if ds.attrs.get("echo_units") == "dB" else 1.0)
            ea = ds["echo"].values[:, order]
            trigger[:, 1:] |= (ea[:, 1:] - ea[:, :-1]) >= rise
    trigger &= _surface_zone(ds, depth[order], bins[order], s)[None, :]
    beyond = np.cumsum(trigger, axis=1) > 0
    mask = np.zeros_like(beyond)
    mask[:, order] = beyond
    m.apply("surface_echo", mask)


def _spike_rule(speed, s, m: _Marker) -> None:
    n_t = speed.shape[0]
    if n_t < s.spike_window:
        m.report.skip("spike", f"record of {n_t} ensembles is shorter than the spike window")
        return
    clean = np.where(m.bad, np.nan, speed)
    dev = clean - _running_median(clean, s.spike_window)
    mad = 1.4826 * _nan_quiet(np.nanmedian, np.abs(dev), axis=0)
    d1 = np.diff(clean, axis=0)
    mad_d = 1.4826 * _nan_quiet(np.nanmedian, np.abs(d1 - _nan_quiet(np.nanmedian, d1, axis=0)),
                                axis=0) / np.sqrt(2.0)
    scale = np.fmax(np.fmax(np.nan_to_num(mad), np.nan_to_num(mad_d)), s.spike_min_scale)
    with np.errstate(invalid="ignore"):
        m.apply("spike", np.abs(dev) > s.spike_threshold * scale[None, :])


def _refuse_if_too_little(report: QCReport, s: QCSettings, label: str) -> None:
    if report.good_fraction >= s.min_kept_fraction or report.n_cells == 0:
        return
    worst = max(report.removed, key=report.removed.get)
    raise QCRefused(f"{label}QC kept {report.good_fraction:.1%} of {report.n_cells} cells, below "
                    f"the minimum kept fraction {s.min_kept_fraction:.0%}; rule {worst!r} removed "
                    f"most ({report.removed[worst]} cells) under preset {s.preset!r}")


def quality_control(field: CurrentField, settings: QCSettings | None = None):
    """Apply the ADCP QC rules and return the cleaned field and a report.

    Parameters
    ----------
    field : CurrentField
        Raw field from an ADCP reader (extra variables ``instrument_depth``, ``corr``,
        ``percent_good``/``percent_good_beam``, ``error_velocity``, ``echo`` and the ``bin``
        coordinate are used when present).
    settings : QCSettings, optional
        Default the ``gulfstream`` preset (:func:`preset_settings`).

    Returns
    -------
    (CurrentField, QCReport)
        The field with removed cells NaN (or filled by ``fill="reference"``) and ``qc_mask``.

    Raises
    ------
    QCRefused
        Less than ``settings.min_kept_fraction`` of the cells kept.
    """
    s = settings or QCSettings()
    ds = field.ds
    speed = field.speed.copy()
    depth = field.depths
    report = QCReport(n_cells=int(speed.size), preset=s.preset)
    m = _Marker(speed.shape, report)
    with np.errstate(invalid="ignore"):
        m.apply("nonpositive_speed", ~np.isfinite(speed) | (speed <= 0))
    _geometry_rules(ds, depth, s, m)
    _beam_rules(ds, s, m)
    _surface_echo_rule(ds, speed, depth, s, m)
    _spike_rule(speed, s, m)
    with np.errstate(invalid="ignore"):
        m.apply("implausible_speed", speed > MAX_PLAUSIBLE_SPEED_M_S)
    report.gaps = _gap_stats(m.bad)
    _refuse_if_too_little(report, s, f"{ds.attrs.get('source', '')}: " if "source" in ds.attrs
                          else "")
    return _cleaned(ds, m.bad, depth, s, report), report


def _cleaned(ds: xr.Dataset, bad: np.ndarray, depth, s: QCSettings, report) -> CurrentField:
    out = ds.copy()
    values = {name: np.where(bad, np.nan, np.asarray(out[name].values, float))
              for name in ("speed", "east", "north") if name in out}
    if s.fill == "reference":
        values, report.filled_below, report.set_to_zero = _reference_fill(values, bad, depth)
    for name, v in values.items():
        out[name] = (("time", "depth"), v, out[name].attrs)
    out["qc_mask"] = (("time", "depth"), (~bad).astype(np.int8))
    out.attrs["qc"] = "mcttool.ocean.qc.quality_control " + str(asdict(s))
    return CurrentField(out)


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
