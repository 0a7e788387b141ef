"""``python -m mcttool``: the ``mcttool`` command, for an environment without its console script
(a source tree on ``PYTHONPATH``)."""

import sys

from mcttool.cli import main

sys.exit(main())
