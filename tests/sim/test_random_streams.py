"""One seed, independent streams: a run's sensor noise, H_s series, wave phases and turbulence
take the same seed and share none of their draws; the same seed gives the same run bit for bit."""

from types import SimpleNamespace

import control
import numpy as np
import pytest

from mcttool.sim import sea_states as ss
from mcttool.sim.environment import Turbulence

TS = 2.0


def _shared(a, b, tol=1e-9) -> int:
    """How many values of ``a`` are also in ``b`` (within ``tol``): draws two processes share."""
    a, b = np.sort(np.ravel(a)), np.sort(np.ravel(b))
    i = np.clip(np.searchsorted(b, a), 1, b.size - 1)
    return int(np.sum(np.minimum(np.abs(a - b[i - 1]), np.abs(a - b[i])) <= tol))


def _hs_draws(seed: int, n: int = 48) -> np.ndarray:
    """The standard-normal draws behind ``hs_series(n, seed)``: the stationary start and the
    AR(1) innovations, recovered from the unclipped series."""
    g = np.log(ss.hs_series(n, seed, bounds=(0.0, np.inf)) / ss.SERIES_MEDIAN_HS_M)
    g /= ss.SERIES_SIGMA_LN
    a = np.exp(-ss.SERIES_BLOCK_S / ss.SERIES_TAU_S)
    return np.concatenate([g[:1], (g[1:] - a * g[:-1]) / np.sqrt(1.0 - a * a)])


class _NoiseRecorder:
    """The controller's sensor suite, keeping the standardised noise of every reading."""

    def __init__(self, sensors):
        self.sensors = sensors
        self.noise = []

    def __getattr__(self, name):
        return getattr(self.sensors, name)

    def measure(self, x, k, rng):
        y = self.sensors.measure(x, k, rng)
        e = (y - self.sensors.h(np.asarray(x)[:13])) / self.sensors.sigma
        self.noise.extend(e[np.isfinite(e)])
        return y


def _sensor_noise(seed: int, n_samples: int = 20) -> np.ndarray:
    """The standardised sensor noise of a closed-loop run of ``seed`` on the linear test plant."""
    from mcttool.control.linear_plant import LinearPlant, paper_like_model
    from mcttool.control.mpc import MPCSettings
    from mcttool.sim.controller import TrackingController, TrackingSettings
    from mcttool.sim.loop import FunctionEnvironment, LoopRun, ScheduleReference, run_loop

    m = paper_like_model(seed=0)
    ctrl = TrackingController(control.c2d(m.sys, TS, "zoh"),
                              MPCSettings(u_eq=tuple(m.u_eq), x_eq=tuple(m.x_eq)),
                              settings=TrackingSettings(frame_tau_s=0.0))
    sensors = _NoiseRecorder(ctrl.sensors)
    run_loop(LinearPlant.from_model(m), ctrl, m.x_eq, SimpleNamespace(x_eq=m.x_eq, u_eq=m.u_eq),
             LoopRun(n_samples * TS, seed=seed),
             FunctionEnvironment(lambda t: np.array([1.6, 0.0, 0.0])),
             ScheduleReference(lambda t: np.full(np.shape(t), 50.0)), sensors=sensors)
    return np.array(sensors.noise)


@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_the_waves_of_a_series_do_not_repeat_the_turbulences_phases(seed):
    """The study gives the series and the turbulence the run's seed: the first sea state's
    phases and the turbulence's are independent uniform draws, not the same numbers."""
    waves = ss.sea_schedule("series", seed=seed, duration_s=3600.0).states[0]
    wave_phase = waves.components()["phase"].ravel()
    turb_phase = Turbulence(seed, 0.25).phase.ravel()
    assert _shared(wave_phase, turb_phase) == 0
    r = np.corrcoef(wave_phase, turb_phase[:wave_phase.size])[0, 1]
    assert abs(r) < 0.2          # 350 pairs: independent gives |r| ~ 0.05
    # a named sea state with the same seed (the sea-state scenario's) neither
    named = ss.named_sea_state("irma", seed).components()["phase"].ravel()
    assert _shared(named, turb_phase) == 0


def test_the_hs_series_does_not_draw_the_sensor_noise():
    """The H_s series' start and innovations are not the first numbers of the sensor noise of
    a run with the same seed (both are standard-normal draws)."""
    seed = 0
    hs = _hs_draws(seed)
    noise = _sensor_noise(seed)
    assert noise.size >= 100
    assert _shared(hs, noise) == 0
    assert abs(np.corrcoef(hs, noise[:hs.size])[0, 1]) < 0.35    # 48 pairs


def test_the_blocks_of_a_series_have_their_own_phases():
    states = ss.sea_schedule("series", seed=3, duration_s=3 * ss.SERIES_BLOCK_S).states
    phases = [s.components()["phase"].ravel() for s in states]
    assert len({s.seed for s in states}) == 3
    assert _shared(phases[0], phases[1]) == 0 and _shared(phases[1], phases[2]) == 0


def test_the_streams_are_the_seeds_own():
    """A stream depends on its seed: another seed gives other draws; the same, the same."""
    from mcttool.random_streams import STREAMS, stream_rng

    for stream in STREAMS.values():
        a = stream_rng(7, stream).random(8)
        assert np.array_equal(a, stream_rng(7, stream).random(8))
        assert _shared(a, stream_rng(8, stream).random(8)) == 0
    with pytest.raises(ValueError, match="random stream 9 is not one of"):
        stream_rng(0, 9)
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match=f"seed {bad} must be an integer >= 0"):
            stream_rng(bad, 0)


@pytest.mark.slow
def test_a_run_with_waves_and_turbulence_is_its_seeds_bit_for_bit():
    """Sensor noise, waves and turbulence all random: the same seed, the same run; another seed,
    another run."""
    try:
        from mcttool.plant import Plant

        Plant(cable="lumped")
    except (ImportError, FileNotFoundError, OSError, RuntimeError) as exc:
        pytest.skip(f"nonlinear plant not available: {exc}")
    from mcttool.sim.scenarios import run_sea_state

    def run(seed):
        ds, _ = run_sea_state(hs=2.0, depth_m=50.0, duration_s=200.0, seed=seed,
                              turbulence_ti=0.135)
        return ds

    a, b, c = run(5), run(5), run(6)
    for name in ("z", "theta", "psi", "B_f", "B_a", "tau_em", "z_hat", "cable_tension"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert not np.array_equal(a["z"].values, c["z"].values)
    assert not np.array_equal(a["chi_inflow"].values, c["chi_inflow"].values)


def test_the_streams_bound_where_the_docstring_says():
    """mcttool.random_streams: a stream never starts where a plain-integer generator (< 2**128)
    or a forecast's ``[seed, key]`` one (seed < 2**96) does; above 2**96 ``[seed, id]`` is it."""
    from mcttool.random_streams import STREAMS, stream_rng

    for seed in (0, 5, 2**32 + 1, 2**96 - 1):
        for stream in STREAMS.values():
            a = stream_rng(seed, stream).random(4)
            assert not np.array_equal(a, np.random.default_rng(seed).random(4))
            assert not np.array_equal(a, np.random.default_rng([seed, stream]).random(4))
    big = 2**100
    assert np.array_equal(stream_rng(big, 2).random(4), np.random.default_rng([big, 2]).random(4))


def test_derived_seeds_are_the_seed_sequence_word_and_never_a_sum():
    from mcttool.random_streams import derived_seed

    assert derived_seed(3, 7) == int(np.random.SeedSequence([3, 7]).generate_state(1)[0])
    # a sum would make (0, 1) and (1, 0) one seed
    assert derived_seed(0, 1) != derived_seed(1, 0)
    assert 0 <= derived_seed(2**40, 5) < 2**32
