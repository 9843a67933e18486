"""θ̂ of a run against the true θ, readable on any arm.

A few parameters (the paper's p1, p2, p3, fd1, fd2; at most
:data:`EACH_PANEL_MAX`) get one axes each: θ̂_j(t) against θ_j, titled with
what the parameter is and its unit (:func:`parameter_description`).

Many (55 base parameters of a 7-dof arm) get one axes per body
(:func:`parameter_groups`): each line the error θ̂_j(t) − θ_j of one of the
body's parameters times s_j, the RMS over the run of ‖Yd_j(t)‖, column j of
the desired regressor (:func:`torque_scale`). Since the law's feedforward is
Yd θ̂, s_j (θ̂_j − θ_j) is the torque [N·m] the error adds to it, RMS along
the trajectory: every parameter on one axis in one unit, those that cost
torque apart from those that do not. Every parameter is drawn; θ̂ at the
run's end is ``theta_hat_final`` in the run's JSON, in the regressor's
``parameter_names`` order.

The true θ is the simulated arm's (:func:`true_theta`): the scenario's
``faults.true_theta_scale`` and payload change it, at the times they do.
Lines are thinned to what the axes' pixels can show, each line's max and
min kept (:func:`blf_drake.outputs.plot_layout.decimate`).
"""

from __future__ import annotations

import dataclasses
import math
import re
import textwrap
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake.model.desired_regressor import calc_regressor_batch, sample_trajectory
from blf_drake.model.parameter_labels import (
    parameter_description,
    parameter_note,
    prismatic_joints,
)
from blf_drake.model.true_arm import segment_index
from blf_drake.outputs.plot_layout import (
    FactorInLabels,
    FixedGrid,
    axes_grid,
    decimate,
)
from blf_drake.scenario import PreparedScenario
from blf_drake.systems.diagram import MakeArmPlant, MakeRegressor
from blf_drake.systems.simulation import SimulationResult

#: Up to this many parameters, one axes each (θ̂_j against θ_j in its unit).
EACH_PANEL_MAX = 12
#: At most this many lines in one axes of the grouped figure (tab10's colours).
GROUP_LINES_MAX = 10
#: Columns of the grouped figure, and each axes' size [in].
GROUP_COLUMNS = 3
GROUP_AXES = (3.3, 1.75)
#: Runs a line is cut into, each keeping its smallest and largest sample
#: (:func:`decimate`): more than an axes' 396 pixel columns.
LINE_BUCKETS = 500
#: The kinds of a joint's parameters (the others are a body's): their group.
_JOINT_KINDS = {"damping": "joint damping", "reflected_inertia": "reflected inertia"}
#: At most this many samples to compute the torque scale s_j on.
_SCALE_SAMPLES = 1001


def true_parameters(prepared: PreparedScenario) -> tuple[np.ndarray, list[str]]:
    """The arm's own θ and its names, read as the controller reads them."""
    plant = _plant(prepared)
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    theta = regressor.parameters(plant.CreateDefaultContext())
    return theta, list(regressor.parameter_names)


def true_theta(prepared: PreparedScenario, times: np.ndarray) -> np.ndarray:
    """θ of the arm simulated at each time, (N, p): the nominal one changed
    by the scenario's true arm (scaled from t = 0, a payload from its time
    on; a sample at the change's time is the one before it)."""
    if prepared.plant is None:  # built by hand: no true arm to apply
        theta, _ = true_parameters(prepared)
        return np.tile(theta, (len(times), 1))
    regressor = MakeRegressor(prepared.plant, prepared.scenario.regressor)
    end = float(np.max(times, initial=0.0))
    segments = prepared.true_segments(math.nextafter(end, math.inf))
    thetas = np.array([regressor.parameters(context) for _, context in segments])
    return thetas[segment_index(times, segments)]


def torque_scale(prepared: PreparedScenario, times: np.ndarray) -> np.ndarray:
    """s_j = RMS over ``times`` of ‖Yd_j(t)‖₂ [N·m per unit of θ_j]: column j
    of the desired regressor Yd(qd, qd', qd''), along the scenario's
    trajectory (at most :data:`_SCALE_SAMPLES` of the times, evenly)."""
    times = np.asarray(times, dtype=float)
    stride = max(1, math.ceil(len(times) / _SCALE_SAMPLES))
    plant = _plant(prepared)
    regressor = MakeRegressor(plant, prepared.scenario.regressor)
    Yd = calc_regressor_batch(
        regressor, *sample_trajectory(prepared.trajectory, times[::stride])
    )
    return np.sqrt(np.mean(np.sum(Yd**2, axis=1), axis=0))


def parameter_groups(names: list[str]) -> list[tuple[str, list[int], list[str]]]:
    """[(title, indices, short names)]: the parameters by the body their
    (first) term belongs to, in the names' order; a joint's damping and
    reflected inertia grouped by kind over the joints; names of no body
    (the paper's, unknown ones) together. A group of more than
    :data:`GROUP_LINES_MAX` is split in nearly equal parts ("link_2 (1/2)");
    a title is cut to :data:`_HEADING_CHARS` characters. The short name
    is the term's kind (its joint, for a joint's), with "+k" for a base
    parameter combining k more terms."""
    groups: dict[str, list[tuple[int, str]]] = {}
    for j, name in enumerate(names):
        title, short = _group_of(name)
        groups.setdefault(title, []).append((j, short))
    split = []
    for title, members in groups.items():
        parts = math.ceil(len(members) / GROUP_LINES_MAX)
        for k, part in enumerate(np.array_split(np.arange(len(members)), parts)):
            heading = _shortened(title, _HEADING_CHARS)
            heading += f" ({k + 1}/{parts})" if parts > 1 else ""
            chosen = [members[i] for i in part]
            split.append((heading, [j for j, _ in chosen], [s for _, s in chosen]))
    return split


def _group_of(name: str) -> tuple[str, str]:
    terms = re.split(r" [+-] ", name)
    owner, _, kind = terms[0].rpartition(".")
    more = f" +{len(terms) - 1}" if len(terms) > 1 else ""
    if not owner or not parameter_description(terms[0])[2]:
        return "parameters", name
    if kind in _JOINT_KINDS:
        return _JOINT_KINDS[kind], owner + more
    return owner, kind + more


def plot_parameter_estimates(
    result: SimulationResult,
    theta_true: np.ndarray,
    names: list[str],
    title: str,
    *,
    plant: MultibodyPlant | None = None,
    scale: np.ndarray | None = None,
    grouped: bool | None = None,
) -> Figure:
    """θ̂_j(t) of one run against the true θ_j: one axes per parameter, or
    (``grouped``; by default beyond :data:`EACH_PANEL_MAX` parameters) the
    errors θ̂_j − θ_j one axes per body (:func:`parameter_groups`).

    ``theta_true``: (p,), or (N, p) per logged sample for a true arm that
    changes (:func:`true_theta`). ``scale``: s_j of :func:`torque_scale`, by
    which the grouped figure multiplies each error (None: the errors in
    their own units). ``plant`` tells which joints are prismatic (units).
    """
    p = len(names)
    theta = np.asarray(theta_true, dtype=float)
    shapes = {(p,), (len(result.t), p)}
    if theta.shape not in shapes or result.theta_hat.shape != (len(result.t), p):
        raise ValueError(
            f"true parameters of shape {theta.shape}, {p} names and θ̂ of shape "
            f"{result.theta_hat.shape} do not match"
        )
    theta = np.broadcast_to(theta, result.theta_hat.shape)
    if grouped if grouped is not None else p > EACH_PANEL_MAX:
        fig = _plot_grouped(result, theta, names, scale, prismatic_joints(plant))
        fig.suptitle(f"{title}: parameter errors, design {result.design}")
    else:
        fig = _plot_each(result, theta, names, prismatic_joints(plant))
        fig.suptitle(f"{title}: parameter estimates, design {result.design}")
    return fig


def _plot_each(
    result: SimulationResult, theta: np.ndarray, names: list[str], prismatic: set
) -> Figure:
    """One axes per parameter, θ̂_j against θ_j (dashed)."""
    p = len(names)
    ncols = min(p, 3)
    fig = Figure(
        figsize=(2.4 * ncols + 2.0, 1.4 + 2.1 * math.ceil(p / ncols)),
        layout="constrained",
    )
    grid = axes_grid(fig, p, ncols)
    for j, ax in enumerate(grid):
        ax.plot(
            *decimate(result.t, result.theta_hat[:, j], LINE_BUCKETS),
            color="tab:blue",
            lw=1.0,
            label=f"θ̂ {names[j]}",
        )
        _true_line(ax, result.t, theta[:, j], names[j])
        short, what, unit = parameter_description(names[j], prismatic)
        heading = f"{short} [{unit}]" if unit else short
        ax.set_title(f"{heading}\n{what}" if what else heading, fontsize="small")
        ax.tick_params(labelsize="small")
        ax.grid(alpha=0.3)
    fig.legend(  # one key for all the small axes: each is titled by its θ_j
        handles=grid[0].get_lines()[:2],
        labels=[f"estimate θ̂_j ({result.design})", "true θ_j"],
        loc="outside lower center",
        ncols=2,
        fontsize="small",
        frameon=False,
        # The symbols of the axes' titles, defined where the key is.
        title=_wrapped(parameter_note(names), fig) or None,
        title_fontsize="x-small",
    )
    return fig


def _true_line(ax, t: np.ndarray, theta_j: np.ndarray, name: str) -> None:
    """θ_j dashed: a horizontal line, or θ_j(t) where the true arm changes."""
    if len(theta_j) == 0 or np.all(theta_j == theta_j[0]):
        level = theta_j[0] if len(theta_j) else np.nan
        ax.axhline(level, color="k", ls="--", lw=0.9, label=name)
    else:
        ax.plot(*decimate(t, theta_j, LINE_BUCKETS), "k--", lw=0.9, label=name)


def _plot_grouped(
    result: SimulationResult,
    theta: np.ndarray,
    names: list[str],
    scale: np.ndarray | None,
    prismatic: set,
) -> Figure:
    """One axes per body, the errors of its parameters (times ``scale``)."""
    groups = parameter_groups(names)
    labels = [
        [
            _legend_label(short, None if scale is not None else names[j], prismatic)
            for j, short in zip(members, shorts, strict=True)
        ]
        for _, members, shorts in groups
    ]
    note = _grouped_note(names, scale is not None)
    ncols = min(len(groups), GROUP_COLUMNS)
    fig, grid = _grouped_grid(len(groups), ncols, labels, note)
    error = result.theta_hat - theta
    if scale is not None:
        error = error * np.asarray(scale, dtype=float)
    unit = "" if scale is None else " N·m"
    for k, (ax, (heading, members, _), keys) in enumerate(
        zip(grid, groups, labels, strict=True)
    ):
        for color, (j, key) in enumerate(zip(members, keys, strict=True)):
            ax.plot(
                *decimate(result.t, error[:, j], LINE_BUCKETS),
                color=f"C{color}",
                lw=1.0,
                label=key,
            )
        ax.axhline(0.0, color="k", ls="--", lw=0.9, label="_nolegend_")
        peak = np.abs(error[:, members]).max(initial=0.0)
        # At y = 1 as set: placing it above whatever is on top measures the
        # axes' texts once more before each draw, and nothing is (the tick
        # labels carry their own factor).
        ax.set_title(f"{heading}: peak {peak:.2g}{unit}", fontsize="small", y=1.0)
        ax.yaxis.set_major_formatter(FactorInLabels())
        if k % ncols == 0:
            ax.set_ylabel("s_j (θ̂_j − θ_j) [N·m]" if unit else "θ̂_j − θ_j")
        ax.tick_params(labelsize="small")
        ax.grid(alpha=0.3)
        ax.legend(
            loc="center left",
            bbox_to_anchor=(1.0, 0.5),
            fontsize="x-small",
            frameon=False,
            handlelength=1.2,
        )
    fig.text(
        0.5,
        _NOTE_PAD / fig.get_figheight(),
        _wrapped(note, fig),
        ha="center",
        va="bottom",
        fontsize="x-small",
    )
    return fig


#: Inches: a line of x-small (~7 pt) text, one character of it (at most),
#: and the room under the note.
_NOTE_LINE = 0.125
_LEGEND_CHAR = 0.06
_NOTE_PAD = 0.08
#: Characters of a legend entry and of an axes' group name at most (the
#: regressor's parameter_names give each in full).
_LEGEND_CHARS = 24
_HEADING_CHARS = 26


def _grouped_grid(
    count: int, ncols: int, labels: list[list[str]], note: str
) -> tuple[Figure, list]:
    """The grouped figure's axes, with room for the widest legend, the
    titles, the time axis (also above an empty place of the last row) and
    the note's lines under it all."""
    legend = 0.4 + _LEGEND_CHAR * max(len(label) for keys in labels for label in keys)
    partial = count % ncols != 0 and count > ncols
    grid = FixedGrid(
        axes=GROUP_AXES,
        left=0.85,
        right=legend,
        top=0.65,
        bottom=0.6 + _NOTE_PAD,
        between_columns=legend + 0.55,
        between_rows=0.35 + (0.45 if partial else 0.0),
    )
    lines = len(_wrap(note, grid.size(count, ncols)[0]))
    grid = dataclasses.replace(grid, bottom=grid.bottom + lines * _NOTE_LINE)
    return grid.figure(count, ncols)


def _shortened(text: str, chars: int) -> str:
    """``text`` cut to ``chars`` characters, "…" for its middle (names that
    differ at their end stay apart)."""
    if len(text) <= chars:
        return text
    tail = (chars - 1) // 2
    return text[: chars - 1 - tail] + "…" + text[-tail:]


def _legend_label(short: str, name: str | None, prismatic: set) -> str:
    """``short``, cut to :data:`_LEGEND_CHARS`, with the unit of the
    parameter ``name`` (None: the figure's unit, N·m)."""
    label = _shortened(short, _LEGEND_CHARS)
    unit = "" if name is None else parameter_description(name, prismatic)[2]
    return f"{label} [{unit}]" if unit else label


def _grouped_note(names: list[str], scaled: bool) -> str:
    """What the grouped figure's lines are, under its axes."""
    parts = [
        "each line: one parameter's error θ̂_j − θ_j "
        + (
            "times s_j = RMS over the run of ‖Yd_j(t)‖ (column j of the desired "
            "regressor): the torque the error adds to the feedforward Yd θ̂"
            if scaled
            else "in its own unit"
        ),
        "dashed: no error",
    ]
    if any(re.search(r" [+-] ", name) for name in names):
        parts.append(
            "+k: a base parameter, its first term and k more (the regressor's "
            "parameter_names give each in full)"
        )
    parts.append("θ̂ at the run's end: theta_hat_final in the run's JSON")
    return "; ".join(parts)


def _wrapped(text: str, fig: Figure) -> str:
    """``text`` in lines that fit the figure's width at x-small (~7 pt)."""
    return "\n".join(_wrap(text, fig.get_figwidth()))


def _wrap(text: str, width: float) -> list[str]:
    """``text`` in lines of x-small text no wider than ``width`` inches."""
    return textwrap.wrap(text, int((width - 0.3) / _LEGEND_CHAR)) if text else []


def parameter_figures(
    prepared: PreparedScenario,
    results: Mapping[str, SimulationResult],
    title: str,
) -> dict[str, Figure]:
    """``parameters_<design>`` of each run: θ̂ against the true arm's θ."""
    if not results:
        return {}
    _, names = true_parameters(prepared)
    longest = max(results.values(), key=lambda r: len(r.t)).t
    scale = torque_scale(prepared, longest) if len(names) > EACH_PANEL_MAX else None
    return {
        f"parameters_{design}": plot_parameter_estimates(
            result,
            true_theta(prepared, result.t),
            names,
            title,
            plant=prepared.plant,
            scale=scale,
        )
        for design, result in results.items()
    }


def _plant(prepared: PreparedScenario) -> MultibodyPlant:
    if prepared.plant is not None:
        return prepared.plant
    return MakeArmPlant(DiagramBuilder(), prepared.scenario.arm_source())
