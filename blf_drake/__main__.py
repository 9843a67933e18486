"""``python -m blf_drake``: see :mod:`blf_drake.cli`."""

import sys

from blf_drake.cli import main

sys.exit(main())
