"""``python -m blf_drake``: see :mod:`blf_drake.cli.main`."""

import sys

from blf_drake.cli.main import main

sys.exit(main())
