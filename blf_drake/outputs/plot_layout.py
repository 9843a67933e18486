"""What every figure shares: the designs' colours, labels and units, the
axes grids, one legend below the axes, and the zoom inset on a peak.

Used by :mod:`blf_drake.outputs.plots` (a run's time series),
:mod:`blf_drake.outputs.gain_plots` (the gain designs and their certified bounds)
and :mod:`blf_drake.outputs.sweep_plots`. Everything here works on a
:class:`matplotlib.figure.Figure` built without pyplot.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from blf_drake.analysis.metrics import tracking_error_of
from blf_drake.systems.simulation import SimulationResult

#: One colour per design in every figure (const, the baseline, in red).
DESIGN_COLORS = {"log": "tab:blue", "tan": "tab:green", "const": "tab:red"}
DPI = 120
#: (position, force) unit of a joint unless told otherwise: a revolute one.
REVOLUTE_UNITS = ("rad", "N·m")


def design_color(name: str, index: int) -> str:
    return DESIGN_COLORS.get(name, f"C{index + 3}")


def run_label(name: str, result: SimulationResult) -> str:
    return name if result.status == "ok" else f"{name} ({result.status})"


def run_tracking_error(result: SimulationResult) -> np.ndarray:
    """The logged e, or qd − q for a run logged without analysis ports."""
    return tracking_error_of(result) if result.e is None else result.e


def axes_grid(fig: Figure, count: int, ncols: int) -> list:
    """``count`` axes sharing t in rows of ``ncols``, t labelled at the bottom."""
    nrows = math.ceil(count / ncols)
    grid = fig.subplots(nrows, ncols, sharex=True, squeeze=False).ravel()
    for ax in grid[count:]:
        ax.set_visible(False)
    for j, ax in enumerate(grid[:count]):
        if j + ncols >= count:  # nothing visible below it
            ax.set_xlabel("t [s]")
            ax.xaxis.set_tick_params(labelbottom=True)
    return list(grid[:count])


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
