"""Figures of a scenario's runs: tracking errors against ±Δ, torques, θ̂,
the Lyapunov function with the paper's bound on V̇, the gain designs and the
certified error bounds.

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot, so it works headless (``savefig`` renders with Agg) and shows inline
in a notebook. A run that stopped early just has shorter arrays; a run logged
without analysis ports (``e``, ``r``, ``Ke``, ``V``, ``Vdot`` None) gets its
tracking error from qd − q, and has no Lyapunov figure.

Axes are in the joints' own units (rad and N·m; m and N on a prismatic
joint: pass ``joint_units`` from :func:`blf_drake.limits.joint_units`), and
every θ entry is titled with what it is and its unit
(:func:`parameter_description`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake import limits
from blf_drake.analysis import lyapunov_rate_bound, tracking_error_of
from blf_drake.barriers import GainDesign
from blf_drake.control_law import ControlGains
from blf_drake.diagram import MakeArmPlant, MakeRegressor
from blf_drake.parameter_labels import (
    parameter_description,
    parameter_note,
    prismatic_joints,
)
from blf_drake.scenario import PreparedScenario
from blf_drake.simulation import SimulationResult

#: One colour per design in every figure (const, the baseline, in red).
DESIGN_COLORS = {"log": "tab:blue", "tan": "tab:green", "const": "tab:red"}
DPI = 120
_LYAPUNOV_SIGNALS = ("e", "r", "Ke", "V", "Vdot")
#: (position, force) unit of a joint unless told otherwise: a revolute one.
REVOLUTE_UNITS = ("rad", "N·m")


def _color(name: str, index: int) -> str:
    return DESIGN_COLORS.get(name, f"C{index + 3}")


def _label(name: str, result: SimulationResult) -> str:
    return name if result.status == "ok" else f"{name} ({result.status})"


def _tracking_error(result: SimulationResult) -> np.ndarray:
    return tracking_error_of(result) if result.e is None else result.e


def _axes_grid(fig: Figure, count: int, ncols: int) -> list:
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


def _joint_axes(fig: Figure, n: int) -> list:
    """One axes per joint: a column, or a grid beyond four joints."""
    return _axes_grid(fig, n, 1 if n <= 4 else math.ceil(math.sqrt(n)))


def _units(joint_units: Sequence[tuple[str, str]] | None, n: int) -> list:
    return list(joint_units) if joint_units is not None else [REVOLUTE_UNITS] * n


def _per_joint_figure(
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
    axes = _joint_axes(fig, n)
    for index, (name, result) in enumerate(results.items()):
        if len(result.t) == 0:
            continue
        y = signal(result)
        for i, ax in enumerate(axes):
            ax.plot(
                result.t,
                y[:, i],
                color=_color(name, index),
                lw=1.0,
                label=_label(name, result),
            )
            if result.status == "barrier_crossed":
                ax.scatter(result.t[-1], y[-1, i], marker="x", color="k", zorder=3)
    for i, ax in enumerate(axes):
        ax.set_ylabel(ylabel.format(i=i + 1, unit=units[i]))
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig, axes


def _figure_legend(fig: Figure, ax, ncols: int | None = None) -> None:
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


def _zoom_on_peak(ax, bound: float) -> None:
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


def plot_tracking_errors(
    results: Mapping[str, SimulationResult],
    Delta: np.ndarray,
    title: str,
    joint_units: Sequence[tuple[str, str]] | None = None,
) -> Figure:
    """e_i(t) of every design, one axes per joint, with the bounds ±Δ_i.

    Where some |e_i| comes within 10 % of Δ_i an inset zooms on it.
    ``joint_units``: (position, force) units per joint (default rad, N·m).
    """
    n = len(np.atleast_1d(Delta))
    units = [u[0] for u in _units(joint_units, n)]
    fig, axes = _per_joint_figure(
        results, _tracking_error, "e_{i} [{unit}]", f"{title}: tracking errors", units
    )
    for ax, bound in zip(axes, np.asarray(Delta, dtype=float), strict=True):
        for sign in (1.0, -1.0):
            ax.axhline(
                sign * bound,
                color="k",
                ls="--",
                lw=0.9,
                label="±Δ" if sign > 0 else "_nolegend_",
            )
        _zoom_on_peak(ax, bound)
    _figure_legend(fig, axes[0])
    return fig


def plot_torques(
    results: Mapping[str, SimulationResult],
    title: str,
    joint_units: Sequence[tuple[str, str]] | None = None,
) -> Figure:
    """τ_i(t) of every design, one axes per joint (a force on a prismatic one)."""
    n = next(iter(results.values())).q.shape[1]
    units = [u[1] for u in _units(joint_units, n)]
    fig, axes = _per_joint_figure(
        results, lambda r: r.tau, "τ_{i} [{unit}]", f"{title}: control torques", units
    )
    _figure_legend(fig, axes[0])
    return fig


def plot_parameter_estimates(
    result: SimulationResult,
    theta_true: np.ndarray,
    names: list[str],
    title: str,
    *,
    plant: MultibodyPlant | None = None,
) -> Figure:
    """θ̂_j(t) against the true θ_j (dashed), one small axes per parameter.

    Each axes is titled with the parameter, its unit and (for the paper's
    regressor) what it is (:func:`parameter_description`; ``plant`` tells
    which joints are prismatic); a note under the figure defines the symbols.
    """
    theta_true = np.asarray(theta_true, dtype=float)
    p = theta_true.size
    if len(names) != p or result.theta_hat.shape[1:] != (p,):
        raise ValueError(
            f"{p} true parameters, {len(names)} names and θ̂ of shape "
            f"{result.theta_hat.shape} do not match"
        )
    many = p > 8
    ncols = math.ceil(math.sqrt(p)) if many else min(p, 3)
    nrows = math.ceil(p / ncols)
    fig = Figure(
        figsize=(2.4 * ncols + 2.0, 1.4 + (1.35 if many else 2.1) * nrows),
        layout="constrained",
    )
    grid = _axes_grid(fig, p, ncols)
    small = "x-small" if many else "small"
    prismatic = prismatic_joints(plant)
    for j, ax in enumerate(grid):
        ax.plot(
            result.t,
            result.theta_hat[:, j],
            color="tab:blue",
            lw=1.0,
            label=f"θ̂ {names[j]}",
        )
        ax.axhline(theta_true[j], color="k", ls="--", lw=0.9, label=names[j])
        short, what, unit = parameter_description(names[j], prismatic)
        heading = f"{short} [{unit}]" if unit else short
        ax.set_title(f"{heading}\n{what}" if what else heading, fontsize=small)
        ax.tick_params(labelsize=small)
        ax.grid(alpha=0.3)
    fig.legend(  # one key for all the small axes: each is titled by its θ_j
        handles=grid[0].get_lines()[:2],
        labels=[f"estimate θ̂_j ({result.design})", "true θ_j"],
        loc="outside lower center",
        ncols=2,
        fontsize="small",
        frameon=False,
        # The symbols of the axes' titles, defined where the key is.
        title=parameter_note(names) or None,
        title_fontsize="x-small",
    )
    fig.suptitle(f"{title}: parameter estimates, design {result.design}")
    return fig


def plot_lyapunov(result: SimulationResult, gains: ControlGains, title: str) -> Figure:
    """V(t), and V̇(t) with the paper's bound −β‖x‖² (its eq. 33, V̇ ≤ −β‖x‖²).

    V̇ is negative and spans decades, so its axis is symmetric-log, linear
    near 0; the axes' title says so.
    """
    missing = [k for k in _LYAPUNOV_SIGNALS if getattr(result, k) is None]
    if missing:
        raise ValueError(f"the run logged no {', '.join(missing)}: nothing to plot")
    fig = Figure(figsize=(8.0, 5.8), layout="constrained")
    ax_V, ax_Vdot = fig.subplots(2, 1, sharex=True)
    t = result.t
    ax_V.plot(t, result.V, color="tab:blue", lw=1.0, label="V")
    if len(t) and np.all(result.V > 0):
        ax_V.set_yscale("log")
    ax_V.set_ylabel("V [J]")
    bound = lyapunov_rate_bound(gains, result.r, result.e, result.Ke)
    ax_Vdot.plot(t, result.Vdot, color="tab:blue", lw=1.0, label="V̇")
    ax_Vdot.plot(
        t, bound, color="k", ls="--", lw=0.9, label="−β‖x‖², the paper's bound (33)"
    )
    scale = max(np.abs(result.Vdot).max(initial=0.0), np.abs(bound).max(initial=0.0))
    if scale > 0:  # V̇ spans decades as the errors converge
        linear = max(1e-6 * scale, 1e-12)
        ax_Vdot.set_yscale("symlog", linthresh=linear)
        ax_Vdot.set_title(
            "V̇ on a symmetric log axis: below 0, lower is a faster decrease "
            f"(linear for |V̇| < {linear:.1g} W)",
            fontsize="small",
        )
    ax_Vdot.set_ylabel("V̇ [W]")
    ax_Vdot.set_xlabel("t [s]")
    for ax in (ax_V, ax_Vdot):
        ax.grid(alpha=0.3)
    _figure_legend(fig, ax_Vdot)
    fig.suptitle(f"{title}: Lyapunov function, design {result.design}")
    return fig


def plot_gain_designs(
    designs: Mapping[str, GainDesign],
    joint: int = 0,
    title: str = "",
    joint_units: Sequence[tuple[str, str]] | None = None,
) -> Figure:
    """Ke(e) (log scale) and the barrier term of V against e/Δ, for one joint."""
    s = np.linspace(-0.995, 0.995, 399)
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_K, ax_U = fig.subplots(1, 2, sharex=True)
    n = next(iter(designs.values())).k.size
    position, force = _units(joint_units, n)[joint]
    for index, (name, design) in enumerate(designs.items()):
        e = np.zeros((s.size, design.k.size))
        e[:, joint] = s * design.Delta[joint]
        gain = design.gain(e)[:, joint]
        # The other joints are at e = 0, where every barrier term is 0.
        term = design.potential(e)
        label = f"{name}, k = {design.k[joint]:g}"
        ax_K.plot(s, gain, color=_color(name, index), label=label)
        ax_U.plot(s, term, color=_color(name, index), label=label)
    ax_K.set_yscale("log")
    ax_K.set_ylabel(f"Ke_{joint + 1}(e) [{force}/{position}]")
    ax_U.set_ylabel(f"barrier term of V, joint {joint + 1} [J]")
    # The terms differ by decades near ±Δ; near e = 0 (where they are 0 and
    # alike, ~ e²) the log scale cuts them off at |e| = Δ/10.
    terms = [np.asarray(line.get_ydata()) for line in ax_U.get_lines()]
    tenth = int(np.searchsorted(s, 0.1))
    ax_U.set_yscale("log")
    ax_U.set_ylim(
        min(y[tenth] for y in terms), 1.5 * min(max(y.max() for y in terms), 1e3)
    )
    for ax in (ax_K, ax_U):
        ax.set_xlabel(f"e_{joint + 1} / Δ_{joint + 1}")
        ax.set_xlim(-1.0, 1.0)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small", loc="upper center")
    fig.suptitle(f"{title}: gain designs".lstrip(": "))
    return fig


def plot_certified_bounds(
    results: Mapping[str, SimulationResult],
    designs: Mapping[str, GainDesign],
    title: str,
) -> Figure:
    """Simulated max |e_i| against the bound certified by V(0), both over Δ_i.

    Grouped by design, one bar per joint: the filled bar is the simulation,
    the hatched outline the certificate (none for ``const``).
    """
    names = [name for name in results if len(results[name].t)]
    n = designs[names[0]].Delta.size if names else 0
    width = 0.8 / max(n, 1)
    fig = Figure(
        figsize=(2.0 + 1.6 * len(names) * max(1, n / 2), 4.5), layout="constrained"
    )
    ax = fig.subplots()
    for g, name in enumerate(names):
        design, result = designs[name], results[name]
        simulated = np.abs(_tracking_error(result)).max(axis=0) / design.Delta
        bound = design.certified_bound(result.V_initial)
        for i in range(n):
            x = g + (i - (n - 1) / 2) * width
            ax.bar(
                x,
                simulated[i],
                0.8 * width,
                color=f"C{i}",
                label=f"simulated max |e_{i + 1}| / Δ_{i + 1}" if g == 0 else None,
            )
            if bound is None:
                ax.text(
                    x,
                    simulated[i],
                    "no\nbound",
                    ha="center",
                    va="bottom",
                    fontsize="x-small",
                )
            else:
                ax.bar(
                    x,
                    bound[i] / design.Delta[i],
                    width,
                    fill=False,
                    hatch="//",
                    edgecolor="0.3",
                    label="certified bound from V(0)" if g == 0 and i == 0 else None,
                )
    ax.axhline(1.0, color="k", ls="--", lw=0.9, label="|e_i| = Δ_i")
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("|e_i| / Δ_i")
    ax.grid(alpha=0.3, axis="y")
    heights = [bar.get_height() for bar in ax.patches]
    ax.set_ylim(0.0, 1.15 * max([1.0, *heights]))
    _figure_legend(fig, ax, ncols=2)
    fig.suptitle(f"{title}: error bounds")
    return fig


def true_parameters(prepared: PreparedScenario) -> tuple[np.ndarray, list[str]]:
    """The arm's own θ and its names, read as the controller reads them."""
    plant = prepared.plant
    if plant is None:  # a PreparedScenario built by hand
        plant = MakeArmPlant(DiagramBuilder(), prepared.scenario.arm_source())
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    theta = regressor.parameters(plant.CreateDefaultContext())
    return theta, list(regressor.parameter_names)


def write_scenario_figures(
    prepared: PreparedScenario,
    results: Mapping[str, SimulationResult],
    folder: Path | str,
) -> list[Path]:
    """Writes every figure of a scenario's runs as PNG in ``folder``.

    ``results`` are runs of ``prepared``'s designs, baselines included: they
    appear in the tracking-error, torque, parameter (and, with a Lyapunov
    function of the paper's form, Lyapunov) figures; the certified bounds and
    the gain-design curves are of the gain designs only. Units are the
    arm's joints'. Returns the paths written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    name = prepared.scenario.name
    plant = prepared.plant
    units = None if plant is None else limits.joint_units(plant)
    ran = {k: r for k, r in results.items() if len(r.t)}
    gain_runs = {k: r for k, r in ran.items() if k in prepared.designs}
    figures: dict[str, Figure] = {}
    if ran:
        figures["tracking_error"] = plot_tracking_errors(
            ran, prepared.Delta, name, units
        )
        figures["torques"] = plot_torques(ran, name, units)
        theta, names = true_parameters(prepared)
        for design, result in ran.items():
            figures[f"parameters_{design}"] = plot_parameter_estimates(
                result, theta, names, name, plant=plant
            )
            if all(getattr(result, k) is not None for k in _LYAPUNOV_SIGNALS):
                figures[f"lyapunov_{design}"] = plot_lyapunov(
                    result, prepared.gains, name
                )
    if gain_runs:
        figures["certified_bounds"] = plot_certified_bounds(
            gain_runs, prepared.designs, name
        )
    if prepared.designs:
        figures["gain_designs"] = plot_gain_designs(
            prepared.designs, title=name, joint_units=units
        )
    paths = []
    for stem, fig in figures.items():
        path = folder / f"{stem}.png"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
    return paths
