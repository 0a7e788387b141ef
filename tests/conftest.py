"""Shared pytest configuration."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")


import pytest  # noqa: E402


@pytest.fixture(scope="module")
def model():
    """A 13-state linear test system with the paper's eigenvalues (MPC and estimator tests)."""
    from mcttool.control.linear_plant import paper_like_model

    return paper_like_model(seed=0)


@pytest.fixture(scope="module")
def sysd(model):
    """``model`` discretised with zero-order hold at Ts = 2 s."""
    import control

    return control.c2d(model.sys, 2.0, "zoh")
