"""What every figure shares: the designs' colours, labels and units, the
axes grids (one placed by inches, :class:`FixedGrid`), one legend below the
axes, the zoom inset on a peak, lines thinned to the pixels
(:func:`decimate`) and tick labels that carry their power of ten.

Used by :mod:`blf_drake.outputs.plots` (a run's time series),
:mod:`blf_drake.outputs.parameter_plots` (θ̂),
:mod:`blf_drake.outputs.gain_plots` (the gain designs and their certified bounds)
and :mod:`blf_drake.outputs.sweep_plots`. Everything here works on a
:class:`matplotlib.figure.Figure` built without pyplot.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import Formatter, MaxNLocator

from blf_drake.analysis.metrics import tracking_error_of
from blf_drake.systems.simulation import SimulationResult

#: One colour per design in every figure (const, the baseline, in red).
DESIGN_COLORS = {"log": "tab:blue", "tan": "tab:green", "const": "tab:red"}
DPI = 120
#: (position, force) unit of a joint unless told otherwise: a revolute one.
REVOLUTE_UNITS = ("rad", "N·m")


def decimate(
    x: np.ndarray, y: np.ndarray, buckets: int
) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) thinned to what ``buckets`` pixel columns can show.

    The samples are cut into ``buckets`` runs of equal length; of each run
    only its smallest and its largest y are kept (in time order), and the
    first and last sample: at most 2 ``buckets`` + 2 points, drawn as the
    same envelope, the line's max and min exactly. A line of at most
    4 ``buckets`` samples, or one with a NaN or an infinity, is kept whole.
    """
    x, y = np.asarray(x), np.asarray(y)
    n = len(y)
    if n <= 4 * buckets or not np.all(np.isfinite(y)):
        return x, y
    size = -(-n // buckets)  # ceil: the last run may be shorter
    runs = np.pad(y, (0, size * buckets - n), mode="edge").reshape(buckets, size)
    starts = np.arange(buckets) * size
    keep = np.concatenate(
        ([0, n - 1], starts + runs.argmin(axis=1), starts + runs.argmax(axis=1))
    )
    keep = np.unique(np.minimum(keep, n - 1))  # sorted: in time order
    return x[keep], y[keep]


def design_color(name: str, index: int) -> str:
    return DESIGN_COLORS.get(name, f"C{index + 3}")


def run_label(name: str, result: SimulationResult) -> str:
    return name if result.status == "ok" else f"{name} ({result.status})"


def run_tracking_error(result: SimulationResult) -> np.ndarray:
    """The logged e, or qd − q for a run logged without analysis ports."""
    return tracking_error_of(result) if result.e is None else result.e


def axes_grid(
    fig: Figure, count: int, ncols: int, gridspec_kw: dict | None = None
) -> list:
    """``count`` axes sharing t in rows of ``ncols``, t labelled at the bottom
    (``gridspec_kw``: where they go, for a figure without a layout engine)."""
    nrows = math.ceil(count / ncols)
    grid = fig.subplots(
        nrows, ncols, sharex=True, squeeze=False, gridspec_kw=gridspec_kw
    ).ravel()
    for ax in grid[count:]:
        ax.set_visible(False)
    for j, ax in enumerate(grid[:count]):
        if j + ncols >= count:  # nothing visible below it
            ax.set_xlabel("t [s]")
            ax.xaxis.set_tick_params(labelbottom=True)
    return list(grid[:count])


@dataclasses.dataclass(frozen=True)
class FixedGrid:
    """A grid of equal axes placed by inches, not by a layout engine: what
    each axes and the room around it take, for a figure drawn many times
    over (a layout engine measures every text before each draw)."""

    #: Each axes' width and height.
    axes: tuple[float, float]
    #: Room left of the first column, right of the last, above, below.
    left: float
    right: float
    top: float
    bottom: float
    #: Room between two columns, and between two rows.
    between_columns: float
    between_rows: float

    def size(self, count: int, ncols: int) -> tuple[float, float]:
        """The figure's width and height for ``count`` axes in rows of ``ncols``."""
        nrows = math.ceil(count / ncols)
        width = self.left + self.right + ncols * self.axes[0]
        height = self.top + self.bottom + nrows * self.axes[1]
        return (
            width + (ncols - 1) * self.between_columns,
            height + (nrows - 1) * self.between_rows,
        )

    def figure(self, count: int, ncols: int) -> tuple[Figure, list]:
        """A figure of just the size for ``count`` axes in rows of ``ncols``."""
        width, height = self.size(count, ncols)
        fig = Figure(figsize=(width, height))
        place = {
            "left": self.left / width,
            "right": 1.0 - self.right / width,
            "top": 1.0 - self.top / height,
            "bottom": self.bottom / height,
            "wspace": self.between_columns / self.axes[0],
            "hspace": self.between_rows / self.axes[1],
        }
        return fig, axes_grid(fig, count, ncols, place)


class FactorInLabels(Formatter):
    """Tick labels with their power of ten in each ("−1.5e-6"), nothing above
    the axis: plain numbers for ticks from 1e-3 to 1e4, decimals as many as
    the ticks' step needs."""

    power = 0
    decimals = 0

    def set_locs(self, locs) -> None:
        locs = np.asarray(locs, dtype=float)
        largest = np.abs(locs).max(initial=0.0)
        order = math.floor(math.log10(largest)) if largest > 0 else 0
        self.power = order if not -3 <= order < 4 else 0
        steps = np.diff(np.sort(locs)) / 10.0**self.power
        step = steps[steps > 0].min(initial=1.0)
        self.decimals = next(
            (d for d in range(12) if abs(round(step, d) - step) <= 1e-9 * step), 12
        )

    def __call__(self, x, pos=None) -> str:
        text = f"{x / 10.0**self.power:.{self.decimals}f}"
        if float(text) == 0.0:
            return "0"
        text = text.replace("-", "\N{MINUS SIGN}")
        return f"{text}e{self.power}" if self.power else text


def joint_axes(fig: Figure, n: int) -> list:
    """One axes per joint: a column, or a grid beyond four joints."""
    return axes_grid(fig, n, 1 if n <= 4 else math.ceil(math.sqrt(n)))


def units_per_joint(joint_units: Sequence[tuple[str, str]] | None, n: int) -> list:
    """``joint_units`` as a list, or revolute units for each of ``n`` joints."""
    return list(joint_units) if joint_units is not None else [REVOLUTE_UNITS] * n


def per_joint_figure(
    results: Mapping[str, SimulationResult],
    signal,
    ylabel: str,
    title: str,
    units: Sequence[str],
) -> tuple[Figure, list]:
    """One axes per joint; ``ylabel`` is formatted with the joint's ``i``
    (from 1) and ``unit``."""
    n = next(iter(results.values())).q.shape[1]
    fig = Figure(figsize=(8.0, 1.4 + 2.6 * min(n, 4)), layout="constrained")
    axes = joint_axes(fig, n)
    for index, (name, result) in enumerate(results.items()):
        if len(result.t) == 0:
            continue
        y = signal(result)
        for i, ax in enumerate(axes):
            ax.plot(
                result.t,
                y[:, i],
                color=design_color(name, index),
                lw=1.0,
                label=run_label(name, result),
            )
            if result.status == "barrier_crossed":
                ax.scatter(result.t[-1], y[-1, i], marker="x", color="k", zorder=3)
    for i, ax in enumerate(axes):
        ax.set_ylabel(ylabel.format(i=i + 1, unit=units[i]))
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig, axes


def figure_legend(fig: Figure, ax, ncols: int | None = None) -> None:
    """One legend for every axes, below them, where it hides no data."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside lower center",
        # At most four entries a row: with every baseline of a comparison
        # (eight entries) one row is wider than the figure.
        ncols=ncols or min(len(labels), 4),
        fontsize="small",
        frameon=False,
    )


#: Extra room made above (or below) the data for a zoom inset, as a fraction
#: of the data's range, and where the inset sits (axes fractions).
_INSET_ROOM = 0.6
_INSET_SIZE = (0.3, 0.26)


def zoom_on_peak(ax, bound: float) -> None:
    """Insets a zoom on the largest excursion of e_i toward ±Δ_i.

    Over a whole run the designs' curves lie on top of each other; they part
    only where |e_i| nears Δ_i, which is where the barrier acts. The inset
    sits in room made beside the data on the side of the peak; its time
    ticks are labelled on its far side (above an inset over the data), clear
    of the ±Δ line and of the lines joining it to the zoomed box.
    """
    lines = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
    peaks = [np.abs(line.get_ydata()).max(initial=0.0) for line in lines]
    if not peaks or max(peaks) < 0.9 * bound:
        return
    line = lines[int(np.argmax(peaks))]
    t, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    k = int(np.argmax(np.abs(y)))
    sign = 1.0 if y[k] > 0 else -1.0
    near = sign * y > 0.8 * bound
    lo, hi = k, k
    while lo > 0 and near[lo - 1]:
        lo -= 1
    while hi < len(t) - 1 and near[hi + 1]:
        hi += 1
    pad = max(0.5 * (t[hi] - t[lo]), 0.01 * (t[-1] - t[0]))
    top = max(peaks[int(np.argmax(peaks))], bound)
    window = sign * np.array([0.8 * bound, top + 0.15 * (top - 0.8 * bound)])

    y0, y1 = ax.get_ylim()
    room = _INSET_ROOM * (y1 - y0)
    ax.set_ylim((y0, y1 + room) if sign > 0 else (y0 - room, y1))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    width, height = _INSET_SIZE
    data_share = 1.0 / (1.0 + _INSET_ROOM)  # of the axes' height
    # Above the data with its labels on top, or below it with them beneath.
    box_y = data_share + 0.01 if sign > 0 else 1.0 - data_share - 0.01 - height

    def covered(box_x: float) -> int:
        count = 0
        for other in lines:
            u = (np.asarray(other.get_xdata()) - x0) / (x1 - x0)
            v = (np.asarray(other.get_ydata()) - y0) / (y1 - y0)
            inside = (u > box_x) & (u < box_x + width)
            inside &= (v > box_y) & (v < box_y + height)
            count += int(inside.sum())
        return count

    # Where its tick labels stay inside the axes: clear of the axes' own
    # y labels on the left, of the figure's edge on the right.
    box_x = min((0.62, 0.36, 0.1), key=covered)
    inset = ax.inset_axes([box_x, box_y, width, height])
    for other in lines:
        inset.plot(
            other.get_xdata(), other.get_ydata(), color=other.get_color(), lw=1.0
        )
    inset.axhline(sign * bound, color="k", ls="--", lw=0.9)
    inset.set_xlim(t[lo] - pad, t[hi] + pad)
    inset.set_ylim(sorted(window))
    if sign > 0:
        inset.xaxis.tick_top()
    inset.tick_params(labelsize="x-small")
    inset.xaxis.set_major_locator(MaxNLocator(nbins=3))
    # No label at the inset's corners, where the joining lines arrive.
    inset.yaxis.set_major_locator(MaxNLocator(nbins=3, prune="both"))
    ax.indicate_inset_zoom(inset, edgecolor="0.4")
