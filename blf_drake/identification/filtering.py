"""The samples an identification fits: q, v, v̇ and τ, filtered alike.

Differentiating twice amplifies noise, and a filter applied to τ but not
to the model (or with another phase) biases the fit. Here one zero-phase
low-pass filter H (a Butterworth of order :data:`ORDER` run forwards and
backwards, scipy's ``sosfiltfilt``) is applied to q, v and τ, and v̇ is
the derivative of H v (central differences of the filtered velocity: a
zero-phase differentiating filter). The regressor is then evaluated at the
filtered states, and H is applied once more to both τ and every column of
Y (Gautier's parallel filtering: whatever H does to the model it does to
the measurement), and both are decimated alike. Samples within
:data:`EDGE_PERIODS` cut-off periods of either end, where the filter has
no data on one side, are dropped.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from blf_drake.formatting import seconds

#: The Butterworth filter's order (run twice: order 8 in magnitude, no phase).
ORDER = 4
#: Cut-off periods dropped at either end of a log.
EDGE_PERIODS = 3.0
#: A log's sample intervals may differ by this fraction of the median one.
UNIFORM_TOLERANCE = 0.01


@dataclasses.dataclass(frozen=True)
class FilterSettings:
    """``cutoff`` in Hz (H's −6 dB point once run both ways); ``decimation``:
    every k-th filtered sample is kept for the fit (0: the most that keeps
    about 10 samples per cut-off period)."""

    cutoff: float = 5.0
    decimation: int = 0

    def check(self, sample_rate: float) -> None:
        if not (np.isfinite(self.cutoff) and self.cutoff > 0):
            raise ValueError(f"cutoff = {self.cutoff}: must be > 0 Hz")
        if not self.cutoff < 0.5 * sample_rate:
            raise ValueError(
                f"cutoff = {self.cutoff:g} Hz: must be below half the log's "
                f"sample rate ({0.5 * sample_rate:g} Hz)"
            )
        if isinstance(self.decimation, bool) or not (
            isinstance(self.decimation, int) and self.decimation >= 0
        ):
            raise ValueError(f"decimation = {self.decimation!r}: an integer >= 0")


def sample_interval(t: np.ndarray, where: str = "log") -> float:
    """The log's sample interval, refusing one not sampled uniformly."""
    dt = np.diff(t)
    h = float(np.median(dt))
    worst = int(np.argmax(np.abs(dt - h)))
    if abs(dt[worst] - h) > UNIFORM_TOLERANCE * h:
        raise ValueError(
            f"{where}: t is not sampled uniformly (interval {dt[worst]:.6g} s "
            f"at t = {seconds(t[worst])} s, median {h:.6g} s): resample it onto a "
            "uniform grid"
        )
    return h


class ZeroPhaseFilter:
    """H and its derivative at a sample interval ``h`` (module docstring)."""

    def __init__(self, settings: FilterSettings, h: float):
        from scipy import signal  # scipy only when a log is filtered

        settings.check(1.0 / h)
        self.settings = settings
        self.h = h
        self._sos = signal.butter(
            ORDER, settings.cutoff, btype="low", fs=1.0 / h, output="sos"
        )
        period_samples = 1.0 / (settings.cutoff * h)
        self.edge = int(np.ceil(EDGE_PERIODS * period_samples))
        self.step = settings.decimation or max(1, int(period_samples / 10))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """H x along the first axis (time)."""
        from scipy import signal

        return signal.sosfiltfilt(self._sos, x, axis=0)

    def derivative(self, x: np.ndarray) -> np.ndarray:
        """d/dt H x (second-order central differences, one-sided at the ends)."""
        return np.gradient(self(x), self.h, axis=0)
