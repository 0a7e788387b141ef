"""The up-front coverage checks of a current record (mcttool.ocean.coverage) on small records
whose coverage is known by construction: which bins count, which depth and time ranges a
record reaches, where the first missing cell is, and what the GP's time scales need."""

import re

import numpy as np
import pytest

from mcttool.ocean import CurrentField, coverage

T0 = np.datetime64("2021-06-01T00:00:00", "ns")


def _field(depths, n_t=12, dt_s=600.0, speed=None):
    """A record of ``n_t`` samples ``dt_s`` apart, 1.5 m/s everywhere unless ``speed``."""
    times = T0 + (np.arange(n_t) * dt_s * 1e9).astype("int64").astype("timedelta64[ns]")
    depths = np.asarray(depths, float)
    speed = np.full((n_t, depths.size), 1.5) if speed is None else speed
    return CurrentField.from_arrays(times, depths, speed, check_speed=False)


def test_a_bin_counts_by_its_own_share_of_finite_samples_from_the_threshold_on():
    """A bin is valid when *its* samples are at least ``min_valid_fraction`` finite: 1 of 10
    is exactly 10 % and counts; an empty bin does not, however full the others are."""
    speed = np.full((10, 3), 1.5)
    speed[1:, 1] = np.nan                        # 55 m: 1 of 10 samples
    speed[:, 2] = np.nan                         # 60 m: none
    f = _field([50.0, 55.0, 60.0], n_t=10, speed=speed)
    np.testing.assert_array_equal(coverage.valid_depth_range(f, 0.1), [50.0, 55.0])
    np.testing.assert_array_equal(coverage.valid_depth_range(f, 0.2), [50.0])
    coverage.check_valid_bins(f, min_bins=2)     # exactly the 2 needed
    with pytest.raises(ValueError, match=r"only 2 bin\(s\) of 3 have >= 10% valid samples; "
                                         "3 are needed"):
        coverage.check_valid_bins(f, min_bins=3)


def test_depth_coverage_names_a_missing_top_or_bottom_and_counts_the_bins_inside():
    """The planning range 40..200 m is covered by bins from 40 m or shallower to 200 m or
    deeper with at least 2 bins inside; a record from 45 m lacks 40..45 m, and one whose only
    bin inside is 100 m has 1 bin there however many lie outside."""
    coverage.check_depth_coverage(_field([30.0, 100.0, 150.0, 210.0]), 40.0, 200.0)
    with pytest.raises(ValueError, match=r"record's valid bins span 45..250 m; the depth range "
                                         r"40..200 m is missing 40..45 m$"):
        coverage.check_depth_coverage(_field(np.arange(45.0, 251.0, 5.0)), 40.0, 200.0)
    with pytest.raises(ValueError, match=r"is missing only 1 bin\(s\) inside it$"):
        coverage.check_depth_coverage(_field([30.0, 100.0, 210.0, 250.0]), 40.0, 200.0)


def test_a_slack_water_zero_is_a_current_and_an_all_zero_record_is_not():
    """One sample of 0 m/s (slack water) is a legal record; every finite speed 0 is the
    reference fill of an empty record."""
    speed = np.full((12, 2), 1.2)
    speed[5, 0] = 0.0
    coverage.check_not_degenerate(_field([50.0, 55.0], speed=speed))
    with pytest.raises(ValueError, match=r"every valid speed of the field is 0 m/s \(24 cells\)"):
        coverage.check_not_degenerate(_field([50.0, 55.0], speed=np.zeros((12, 2))))


def test_a_complete_record_holds_every_cell_of_the_bins_bracketing_the_range():
    """A run interpolates the current between the bins about the turbine, so the bins at or
    beyond both ends (35 and 205 m for 40..200 m on a 10 m grid from 5 m) must be complete;
    a gap beyond them (25 or 215 m) does not matter; the refusal names the first missing cell's
    hour and depth."""
    z = np.arange(5.0, 226.0, 10.0)              # 5, 15, ..., 35, 45, ..., 205, 215, 225

    def with_gap(depth, sample):
        speed = np.full((12, z.size), 1.5)
        speed[sample, int(np.flatnonzero(z == depth)[0])] = np.nan
        return _field(z, speed=speed)

    coverage.check_complete(with_gap(215.0, 3), 40.0, 200.0)
    coverage.check_complete(with_gap(25.0, 3), 40.0, 200.0)
    with pytest.raises(ValueError, match=r"1 cell\(s\) missing in 40..200 m, first at 0.5 h, "
                                         "205 m;"):
        coverage.check_complete(with_gap(205.0, 3), 40.0, 200.0)
    with pytest.raises(ValueError, match=r"first at 1.5 h, 35 m;"):
        coverage.check_complete(with_gap(35.0, 9), 40.0, 200.0)
    with pytest.raises(ValueError, match=r"first at 1 h, 125 m;"):
        coverage.check_complete(with_gap(125.0, 6), 40.0, 200.0)


def test_training_days_are_counted_from_the_start_and_the_shortfall_is_stated():
    """A record whose last sample is 3 days after its first (hourly) spans 3 days and 1 h with
    that sample's interval: it covers training days 0..3, and for 0..3.5 it is 11 h short; a
    negative start is no day of the record."""
    f = _field([50.0, 55.0], n_t=3 * 24 + 1, dt_s=3600.0)
    coverage.check_training_days(f, 0.0, 3.0)
    with pytest.raises(ValueError, match=r"training on days 0..3.5 needs") as exc:
        coverage.check_training_days(f, 0.0, 3.5)
    short = float(re.search(r"needs ([0-9.]+) day\(s\) more", str(exc.value)).group(1))
    assert short == pytest.approx(0.5 - 1 / 24, abs=0.001)
    with pytest.raises(ValueError, match=r"training days -1..2 must satisfy 0 <= start < stop"):
        coverage.check_training_days(f, -1.0, 2.0)


def test_a_run_fits_between_the_first_and_last_samples_and_the_smoothing_window_in_the_record():
    """A 2 h run from 1 h on a record whose samples run 0..3 h (19 samples, 600 s apart) ends
    on the last sample and fits; one from -0.5 h does not; the record is 3 h 10 min long with
    its last sample's interval, so that smoothing window fits and a longer one is refused, also
    when it comes with the run."""
    f = _field([50.0, 55.0], n_t=19)
    coverage.check_run_length(f, 3600.0, 2.0)
    with pytest.raises(ValueError, match=r"record spans 0..3 h; a 1 h run from -0.5 h"):
        coverage.check_run_length(f, -1800.0, 1.0)
    coverage.check_smoothing_window(f, 3 * 3600.0 + 600.0)
    with pytest.raises(ValueError, match=r"shorter than the 3.333 h smoothing window"):
        coverage.check_run_length(f, 0.0, 1.0, lowpass_s=3 * 3600.0 + 1200.0)


@pytest.mark.parametrize("days, pairs", [(13, {"M2", "K1"}), (14, {"M2"}), (15, set())])
def test_the_tides_a_record_cannot_separate_follow_the_rayleigh_periods(days, pairs):
    """M2/S2 need 1 / (1/12 - 1/12.4206) h = 14.77 days, K1/O1 1 / (1/23.9345 - 1/25.8193) h =
    13.66 days (the periods of mcttool.ocean.synthetic.TIDES): a 13-day record separates
    neither, a 14-day one K1/O1 only, a 15-day one both."""
    f = _field([50.0, 55.0], n_t=days * 24 + 1, dt_s=3600.0)
    msgs = coverage.gp_time_scale_warnings(f, window_days=4.0)
    found = {m.split("separate the ")[1][:2] for m in msgs if "cannot separate" in m}
    assert found == pairs
    assert not any("window" in m for m in msgs)   # longer than the 4-day window


def test_a_record_shorter_than_the_window_or_the_horizon_is_warned_about():
    """A 3-day record (72 hourly samples) is shorter than a 4-day likelihood window, and a
    4.5-day forecast horizon is beyond it; a 2-day horizon is not."""
    f = _field([50.0, 55.0], n_t=3 * 24, dt_s=3600.0)
    msgs = coverage.gp_time_scale_warnings(f, window_days=4.0, horizon_s=4.5 * 86400.0)
    assert any("record of 3 days is shorter than the GP's 4-day window" in m for m in msgs)
    assert any("forecast horizon 108 h is beyond the record's 72 h" in m for m in msgs)
    assert coverage.gp_time_scale_warnings(f, None, horizon_s=2 * 86400.0) == []


def test_a_whole_record_of_days_trains_on_those_days():
    """Two days of ten-minute samples (288, the last at 1 d 23 h 50 min) span two whole days
    with the last sample's interval: training on days 0..2 is allowed, 0..2.01 is not, and the
    GP's 2-day window is not said to be longer than the record."""
    f = _field([50.0, 55.0], n_t=288, dt_s=600.0)
    assert coverage.record_span_s(f) == 2 * 86400.0
    coverage.check_training_days(f, 0.0, 2.0)
    with pytest.raises(ValueError, match=r"record spans 2 days; training on days 0..2.01"):
        coverage.check_training_days(f, 0.0, 2.01)
    assert not any("shorter than the GP's 2-day window" in m
                   for m in coverage.gp_time_scale_warnings(f, 2.0))
