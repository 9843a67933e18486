"""``python -m blf_drake.bench``: see :mod:`blf_drake.bench.suite`."""

import sys

from blf_drake.bench.suite import main

sys.exit(main())
