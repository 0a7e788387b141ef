"""The Florida Current page prints the generator's parameter table from the code."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "docs" / "_ext"))
mct_model_text = pytest.importorskip("mct_model_text")


def test_markdown_section_is_the_parameter_table():
    from mcttool.ocean.florida_current import PARAMETERS
    text = mct_model_text.section("markdown:mcttool.ocean.florida_current."
                                  "parameter_table_markdown")
    lines = text.splitlines()
    assert lines[0] == "| parameter | value | unit | source |"
    assert len(lines) == 2 + len(PARAMETERS)
    for name, (value, _, source) in PARAMETERS.items():
        assert f"| `{name}` | {value:g} |" in text and source in text
