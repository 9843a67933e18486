"""Numbers in messages: one rule for times.

Plain standard library, below every layer of the package.
"""

from __future__ import annotations

import math


def seconds(t: float) -> str:
    """A time in seconds as messages print it: 4 significant digits, but
    never coarser than 1 ms, the log period (t = 12.345 s, not 12.35:
    a message naming one log sample, or one interval, must tell it from the
    next); no unit."""
    t = float(t)
    if not math.isfinite(t) or t == 0.0:
        return f"{t:g}"
    digits = 4
    if abs(t) >= 1.0:
        digits = max(4, math.floor(math.log10(abs(t))) + 4)
    return f"{t:.{digits}g}"
