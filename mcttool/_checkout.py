"""Keep ``mcttool.derivation`` and ``mcttool.generated`` from the checkout ``mcttool/`` is
imported from (installed by ``import mcttool``)."""

import importlib.abc
import importlib.util
import sys
from pathlib import Path

#: Top of the source checkout this package is imported from (None when installed).
_CHECKOUT = Path(__file__).resolve().parent.parent
if not ((_CHECKOUT / "pyproject.toml").is_file()
        and (_CHECKOUT / "derivation" / "codegen.py").is_file()):
    _CHECKOUT = None


class _CheckoutTrees(importlib.abc.MetaPathFinder):
    """Import ``mcttool.derivation`` and ``mcttool.generated`` from the checkout of this package.

    pyproject maps the two folders beside ``mcttool/`` into the package. An editable install
    does that with a finder bound to the tree that was installed, so a different checkout put on
    ``PYTHONPATH`` would run its own ``mcttool/`` against the installed tree's generated code;
    this finder, first on ``sys.meta_path``, keeps all three from one checkout.
    """

    def find_spec(self, fullname, path=None, target=None):
        sub = fullname[len("mcttool."):] if fullname.startswith("mcttool.") else ""
        if _CHECKOUT is None or sub not in ("derivation", "generated"):
            return None
        init = _CHECKOUT / sub / "__init__.py"
        if not init.is_file():       # generated/ before the first `mcttool regen`
            return None
        return importlib.util.spec_from_file_location(
            fullname, init, submodule_search_locations=[str(init.parent)])


if _CHECKOUT is not None and not any(isinstance(f, _CheckoutTrees) for f in sys.meta_path):
    sys.meta_path.insert(0, _CheckoutTrees())
