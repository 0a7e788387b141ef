"""``plant_environment = "linear"``: the plant is given the paper's ``[U_c, dU_dz, chi_c]`` at
the turbine instead of the profile at every load point, and only where that form can hold
the ocean (calm water, no turbulence)."""

import numpy as np
import pytest

from mcttool.sim.environment import FieldEnvironment
from mcttool.sim.run import RunParts, ocean_environment, run_one
from mcttool.sim.study import StudyConfig, load_config
from mcttool.states import IDX


def _config(environment: str):
    return load_config(profiles=["low"], planners=["fixed_50m"], forecaster="persistence",
                       sea_state="calm", supervisor=False, depth_floor=False, anticipate=False,
                       hours=1, day=21, jobs=1, plant_environment=environment)


def test_the_linear_form_is_refused_where_it_cannot_carry_the_ocean():
    with pytest.raises(ValueError, match=r"plant_environment 'linear' carries no waves or "
                                         r"turbulence: it needs sea_state = 'calm' \(got "
                                         r"'series'\)"):
        StudyConfig(plant_environment="linear")
    with pytest.raises(ValueError, match=r"turbulence = false \(got true\)"):
        StudyConfig(plant_environment="linear", sea_state="calm", turbulence=True)
    with pytest.raises(ValueError, match=r"plant_environment 'lines' is not one of profile, "
                                         r"linear"):
        StudyConfig(plant_environment="lines")


def test_the_plant_is_given_the_line_through_the_profile_at_the_turbine():
    """The run's plant steps on the 3-vector of the field at the turbine's depth (what the
    loop records); the switch acts (the separable field's profile is not a line, so the
    runs differ) and the turbine stays in its band."""
    linear, profile = _config("linear"), _config("profile")
    parts = RunParts(linear)
    env = ocean_environment(linear, parts.truth("low"), 325.0, 21 * 86400.0, 3600.0, 2.0,
                            parts.plant())
    assert isinstance(env, FieldEnvironment)
    e = env.at(21 * 86400.0, np.eye(1, IDX["z"] + 1, IDX["z"]).ravel() * 50.0)
    assert e.shape == (3,) and 0.5 < e[0] < 3.0

    ds = run_one(linear, "low", "fixed_50m", parts=parts)
    ref = FieldEnvironment(parts.truth("low"), 325.0)
    t, z = ds["time"].values, ds["z"].values
    expected = np.array([ref.at_depth(float(ti), float(zi)) for ti, zi in zip(t[::97], z[::97])])
    np.testing.assert_allclose(np.column_stack([ds[n].values[::97] for n in
                                                ("U_c", "dU_dz", "chi_c")]), expected,
                               rtol=0, atol=1e-12)
    other = run_one(profile, "low", "fixed_50m")
    assert not np.array_equal(ds["z"].values, other["z"].values)
    assert 35.0 < ds["z"].values.min() and ds["z"].values.max() < 205.0
