"""Sea states of a run: the seeded H_s series' statistics, the named states, the turbulence
level, and the errors bad input gets."""

import numpy as np
import pytest

from mcttool.plant.environment import SeaState
from mcttool.sim import sea_states as ss
from mcttool.sim.environment import (TURBULENCE_BAND_HZ, TURBULENCE_F_LOW_HZ, TURBULENCE_TI,
                                     Turbulence)


def test_series_statistics_match_the_stated_process():
    # unclipped, a long series: log-normal with the stated median and sigma, AR(1) in ln H_s
    hs = ss.hs_series(40000, seed=3, bounds=(0.0, np.inf))
    g = np.log(hs)
    assert np.median(hs) == pytest.approx(ss.SERIES_MEDIAN_HS_M, rel=0.03)
    assert np.std(g) == pytest.approx(ss.SERIES_SIGMA_LN, rel=0.05)
    for lag in (1, 6, 12):
        r = np.corrcoef(g[:-lag], g[lag:])[0, 1]
        assert r == pytest.approx(np.exp(-lag * ss.SERIES_BLOCK_S / ss.SERIES_TAU_S), abs=0.03)


def test_series_is_seeded_and_within_the_record_range():
    a = ss.hs_series(48, seed=1)
    assert np.array_equal(a, ss.hs_series(48, seed=1))
    assert not np.array_equal(a, ss.hs_series(48, seed=2))
    lo, hi = ss.SERIES_BOUNDS_M
    assert a.min() >= lo and a.max() <= hi


def test_schedule_blocks_and_directions():
    sched = ss.sea_schedule("series", seed=0, t0_s=1000.0, duration_s=86400.0)
    assert len(sched.states) == 48
    assert sched.state_at(1000.0) is sched.states[0]
    assert sched.state_at(1000.0 + 1800.0) is sched.states[1]
    assert sched.state_at(1e9) is sched.states[-1]
    # direction through the record's three states
    assert ss.direction_for_hs([0.8, 2.0, 5.0]).tolist() == [60.0, 80.0, 90.0]
    for s in sched.states:
        assert s.direction_deg == pytest.approx(float(ss.direction_for_hs(s.hs)))


def test_named_states_are_the_record_values():
    assert ss.named_sea_state("irma").hs == 5.0 and ss.named_sea_state("irma").direction_deg == 90
    assert ss.named_sea_state("low_current").hs == 2.0
    assert ss.named_sea_state("normal").direction_deg == 60.0
    assert ss.named_sea_state("calm").calm


def test_mooring_frame_turns_the_direction():
    sched = ss.sea_schedule("irma")
    rel = sched.at(0.0, axis_rad=np.radians(10.0))
    assert rel.direction_deg == pytest.approx(80.0)
    assert sched.at(0.0, axis_rad=np.radians(100.0)).direction_deg == pytest.approx(350.0)


def test_mooring_frame_keeps_the_spectrum_and_spreading_of_the_state():
    state = SeaState(2.0, 80.0, seed=7, n_freq=20, omega_min=0.3, omega_max=1.5, n_dir=3,
                     spread_deg=45.0, s=10.0)
    rel = ss.SeaSchedule((state,)).at(0.0, axis_rad=np.radians(30.0))
    assert rel.direction_deg == pytest.approx(50.0)
    for name in ("hs", "seed", "n_freq", "omega_min", "omega_max", "n_dir", "spread_deg", "s"):
        assert getattr(rel, name) == getattr(state, name), name


def test_turbulence_level_is_the_reference_spectrum_in_the_band():
    turb = Turbulence(seed=4, f_high_hz=0.25)
    lo, hi = TURBULENCE_BAND_HZ
    share = ((TURBULENCE_F_LOW_HZ ** (-2 / 3) - 0.25 ** (-2 / 3))
             / (lo ** (-2 / 3) - hi ** (-2 / 3)))
    expected = TURBULENCE_TI / np.sqrt(3.0) * np.sqrt(share)
    assert turb.std == pytest.approx(np.full(3, expected), rel=1e-9)
    # P1: 37 % over 1 h - 0.1 s "equals 20 % over 10 min - 0.1 s" (three components together)
    assert np.sqrt(np.sum(turb.std**2)) == pytest.approx(0.20, abs=0.01)
    t = np.arange(0.0, 12 * 3600.0, 1.0)
    series = np.array([turb.at(tk) for tk in t[::4]])
    assert np.std(series, axis=0) == pytest.approx(turb.std, rel=0.15)


@pytest.mark.parametrize("hs, msg", [(-1.0, "-1.0 m is outside"), (np.nan, "nan m is outside")])
def test_bad_wave_height(hs, msg):
    with pytest.raises(ValueError, match=msg):
        SeaState(hs, 80.0)


@pytest.mark.parametrize("direction", [-5.0, 360.0, np.nan])
def test_bad_wave_direction(direction):
    with pytest.raises(ValueError, match=r"outside \[0, 360\)"):
        SeaState(2.0, direction)


def test_unresolvable_wave_period():
    sea = SeaState(2.0, 80.0, omega_max=2.0)
    ss.check_resolvable(sea, 0.05)
    with pytest.raises(ValueError, match=r"wave period 3.14 s .* needs integrator sub-steps"):
        ss.check_resolvable(sea, 0.5)


def test_unknown_sea_state_names_the_choices():
    from mcttool.sim.study import StudyConfig

    with pytest.raises(ValueError, match="sea_state 'storm' is not one of calm, normal"):
        StudyConfig(sea_state="storm")
    with pytest.raises(ValueError, match="not one of"):
        ss.named_sea_state("series")
