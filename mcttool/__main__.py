"""``python -m mcttool``: the ``mcttool`` command, for an environment without its console script
(a source tree on ``PYTHONPATH``)."""

import sys

from mcttool.cli import main

if __name__ == "__main__":      # importing the module (Sphinx, pydoc) runs nothing
    sys.exit(main())
