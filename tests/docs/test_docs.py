"""The text the documentation prints from the code (docs/_ext): it must say what the code says.

These are fast checks of the build-time generators, not a documentation build (``make docs``
takes about a minute and runs separately).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import sympy as sp

DOCS_EXT = Path(__file__).resolve().parents[2] / "docs" / "_ext"
sys.path.insert(0, str(DOCS_EXT))

mct_model_text = pytest.importorskip("mct_model_text")
mct_docs = pytest.importorskip("mct_docs")  # needs sphinx (dev extra)


def test_rotation_section_prints_the_derivations_matrix():
    from mcttool.derivation.frames import Rzyx

    phi, theta, psi = sp.symbols("phi theta psi", real=True)
    text = mct_model_text.rotation()
    assert mct_model_text.tex(Rzyx(phi, theta, psi)) in text


def test_mass_matrix_entries_are_the_models_with_switches_substituted():
    from mcttool.derivation.model import build_model
    from mcttool.params import SWITCHES

    model = build_model("quasi_static")
    S = model.S
    text = mct_model_text.mass_matrix()
    as_coded = model.M.subs({S.P[n]: 1 for n in SWITCHES})
    # As coded the ballast water is not in the mass, so the fills do not appear in M.
    coded_part = text.split("**`consistent`**")[0]
    assert "B_f" not in coded_part and "B_a" not in coded_part
    assert "B_f" in text.split("**`consistent`**")[1]
    # Every non-zero upper-triangle entry is printed, and only those.
    nonzero = [(i, j) for i in range(7) for j in range(i, 7) if sp.expand(as_coded[i, j]) != 0]
    printed = [ln for ln in coded_part.splitlines() if ln.startswith("M_{")]
    assert [ln.split("}")[0] for ln in printed] == [f"M_{{{i + 1}{j + 1}" for i, j in nonzero]
    assert mct_model_text.tex(sp.factor_terms(sp.expand(as_coded[4, 4]))) in text


def test_eigen_table_has_every_paper_eigenvalue():
    from mcttool.plant.linearize import PAPER_EIGENVALUES

    text = mct_model_text.eigen_table()
    rows = [ln for ln in text.splitlines() if ln.startswith("| ") and "j |" in ln]
    assert len(rows) == len(PAPER_EIGENVALUES)
    for lam in PAPER_EIGENVALUES:
        assert f"{lam.real:.4f} {lam.imag:+.4f}j" in text


def test_cli_reference_lists_every_sub_command_and_option():
    import argparse

    from mcttool.cli import build_parser

    text = mct_model_text.cli_reference()
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        assert f"## `mcttool {name}`" in text
        for act in p._actions:
            for opt in act.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"`{opt}" in text, (name, opt)


def test_settings_table_lists_every_field_with_its_default():
    import dataclasses

    from mcttool.power import PowerSettings

    text = mct_model_text.section("settings:mcttool.power.PowerSettings")
    for f in dataclasses.fields(PowerSettings):
        assert f"| `{f.name}` | `{f.default!r}` |" in text
    with pytest.raises(ValueError, match="unknown section"):
        mct_model_text.section("no_such_section")


@pytest.mark.parametrize("line, expected", [
    ("speed |v| in m/s", r"speed \|v\| in m/s"),
    ("code ``|x|`` stays", "code ``|x|`` stays"),
    (":math:`|x|` stays", ":math:`|x|` stays"),
    ("| a | b |", "| a | b |"),                       # table / line-block lines untouched
    ("no pipes here", "no pipes here"),
])
def test_absolute_value_pipes_are_escaped_outside_code(line, expected):
    assert mct_docs.escape_pipes(line) == expected


def test_invalid_rest_is_detected_and_sphinx_roles_are_not_errors():
    bad = "Two lines\nof a paragraph\n    then an indented line.\n"
    assert mct_docs.rest_problems(bad)
    assert mct_docs.rest_problems("A :class:`Plant` with *emphasis* and ``code``.\n") == []


ROOT = Path(__file__).resolve().parents[2]
#: The prose a reader follows: the README and every page of docs/.
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_every_test_file_the_docs_name_exists():
    """A page that cites a test by its path names a file that is there (the tests moved into
    topic folders once and left the pages pointing at tests/test_*.py)."""
    import re

    missing = []
    for page in PAGES:
        for path in re.findall(r"tests/[\w/*]+\.py", page.read_text()):
            if not list(ROOT.glob(path)):
                missing.append(f"{page.relative_to(ROOT)}: {path}")
    assert missing == []


def test_every_option_the_docs_show_is_an_option_of_its_command():
    """``mcttool CMD ... --opt`` in a page: CMD is a sub-command and --opt one of its options."""
    import argparse
    import re

    from mcttool.cli import build_parser

    def find(parser, words):
        for act in parser._actions:
            if isinstance(act, argparse._SubParsersAction) and words and words[0] in act.choices:
                return find(act.choices[words[0]], words[1:])
        return parser

    top = build_parser()
    unknown = []
    for page in PAGES:
        for line in page.read_text().splitlines():
            for m in re.finditer(r"mcttool ([a-z][a-z-]*(?: [a-z][a-z-]*)?)([^`|\n#]*)", line):
                parser = find(top, m.group(1).split())
                if parser is top:           # prose ("mcttool is a toolbox"), not a command
                    continue
                options = {s for act in parser._actions for s in act.option_strings}
                for opt in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", m.group(2)):
                    if opt not in options:
                        unknown.append(f"{page.relative_to(ROOT)}: {parser.prog} {opt}")
    assert unknown == []
