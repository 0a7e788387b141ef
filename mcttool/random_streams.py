"""One seed, one independent random stream per random process of a run.

A run has one seed (:class:`mcttool.sim.loop.LoopRun` ``seed``, a study's ``seed``, ``mcttool
track --seed``) and a sea state its phase seed (:class:`mcttool.plant.environment.SeaState`
``seed``, which the ``series`` derives from the run's). The processes they seed are physically
independent: the sensors' noise knows nothing of the waves, the waves nothing of the
turbulence. Generators seeded alike would give them the same numbers, and so correlate what
is independent (seeded directly with 0, the first sea state of the series would have the
turbulence's phases, and the series' H_s the sensor noise's first numbers). Each process therefore
draws from its own stream of the seed: the child ``SeedSequence(seed, spawn_key=(id,))``,
the stream ``numpy.random.SeedSequence(seed).spawn(n)[id]`` gives.

============  ==  =============================================================================
stream        id  draws
============  ==  =============================================================================
SENSOR_NOISE  0   the sensors' Gaussian noise, every sample (:func:`mcttool.sim.loop.run_loop`)
HS_SERIES     1   the AR(1) process of ln H_s (:func:`mcttool.sim.sea_states.hs_series`)
WAVE_PHASES   2   a sea state's component phases (:class:`mcttool.plant.environment.SeaState`)
TURBULENCE    3   the turbulence's phases (:class:`mcttool.sim.environment.Turbulence`)
ADCP_ERRORS   4   a synthetic ADCP record's instrument errors
                  (:func:`mcttool.ocean.synthetic_adcp.synthetic_adcp_dataset`)
ENSEMBLE_TB   5   the phases of the turbulence a field's 10-minute ensembles would hold, in a
                  steady current (:func:`mcttool.sim.environment.ensemble_turbulence`)
============  ==  =============================================================================

A child's entropy is its seed's 32-bit words, padded with zeros to four (128 bits), followed
by its id, so no two (seed, stream) pairs start from the same state, nor from that of a
generator seeded with a plain integer below 2**128 or with the forecasts' two numbers
``[seed, key]`` for a seed below 2**96 (a larger one fills the four words itself, and a key
equal to an id would then repeat that stream; the command line takes seeds below 2**32). A
run stays reproducible from its seed alone. A new process takes the next id; an id is never
reused or renumbered, as that would change what every earlier seed gave.
"""

from __future__ import annotations

import numpy as np

from mcttool.config_io import is_seed

__all__ = ["SENSOR_NOISE", "HS_SERIES", "WAVE_PHASES", "TURBULENCE", "ADCP_ERRORS",
           "ENSEMBLE_TURBULENCE", "STREAMS", "stream_rng", "derived_seed"]

SENSOR_NOISE = 0
HS_SERIES = 1
WAVE_PHASES = 2
TURBULENCE = 3
ADCP_ERRORS = 4
ENSEMBLE_TURBULENCE = 5
#: Every stream by name (the table of the module docstring).
STREAMS = {"sensor_noise": SENSOR_NOISE, "hs_series": HS_SERIES, "wave_phases": WAVE_PHASES,
           "turbulence": TURBULENCE, "adcp_errors": ADCP_ERRORS,
           "ensemble_turbulence": ENSEMBLE_TURBULENCE}


def stream_rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of process ``stream`` (one of :data:`STREAMS`) for ``seed``.

    Parameters
    ----------
    seed : int
        The user's seed, >= 0.
    stream : int
        The process's id.

    Returns
    -------
    numpy.random.Generator
        ``default_rng(SeedSequence(seed, spawn_key=(stream,)))``.
    """
    if stream not in STREAMS.values():
        raise ValueError(f"random stream {stream!r} is not one of {sorted(STREAMS.values())} "
                         f"({', '.join(STREAMS)})")
    if not is_seed(seed):
        raise ValueError(f"seed {seed!r} must be an integer >= 0")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(stream),)))


def derived_seed(*words: int) -> int:
    """One 32-bit integer seed from several (a seed and a key: a time, a component), for a
    sampler that takes an ``int``: the first word of ``SeedSequence(words)``. Distinct word
    lists give unrelated seeds, where a sum (``seed + key``) would give one pair another's."""
    return int(np.random.SeedSequence([int(w) for w in words]).generate_state(1)[0])
