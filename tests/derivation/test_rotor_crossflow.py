"""The rotor's cross-flow coefficients: identified from the reference trim, checked against the
reference rotor's published loads (fact sheet §10.3)."""

import pytest

from mcttool.derivation.identify_rotor_crossflow import PUBLISHED_ROTOR, identify
from mcttool.params import Params


pytestmark = pytest.mark.slow   # identifies the coefficients from the BEM rotor


@pytest.fixture(scope="module")
def identified():
    return identify()


def test_shipped_coefficients_are_the_identified_ones(identified):
    res = identified
    shipped = Params.preset("as_coded")
    for name in ("rotor_nu_re", "rotor_nu_im", "rotor_kappa_re", "rotor_kappa_im"):
        assert getattr(shipped, name) == pytest.approx(res[name], rel=1e-5)


def test_required_loads_agree_with_the_published_rotor_loads(identified):
    """Closing our model's balance at the reference trim needs the rotor loads the reference
    model reports there (to the rounding of its load table, 0.01-0.05 kN, 0.1 kN m)."""
    req = identified["required_rotor_loads"]
    assert req["F_y"] == pytest.approx(PUBLISHED_ROTOR["F_y"], abs=30.0)
    assert req["F_z"] == pytest.approx(PUBLISHED_ROTOR["F_z"], abs=50.0)
    assert req["M_y"] == pytest.approx(PUBLISHED_ROTOR["M_y"], abs=200.0)
