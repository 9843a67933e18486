"""Figures of a scenario's runs over time: tracking errors against ±Δ,
torques, θ̂, and the Lyapunov function with the paper's bound on V̇; and
:func:`write_scenario_figures`, which writes them with the figures of the
gain designs (:mod:`blf_drake.outputs.gain_plots`).

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot, so it works headless (``savefig`` renders with Agg) and shows inline
in a notebook. A run that stopped early just has shorter arrays; a run logged
without analysis ports (``e``, ``r``, ``Ke``, ``V``, ``Vdot`` None) gets its
tracking error from qd − q, and has no Lyapunov figure.

Axes are in the joints' own units (rad and N·m; m and N on a prismatic
joint: pass ``joint_units`` from :func:`blf_drake.model.limits.joint_units`).
The parameter figures (a panel per θ entry for a few, the errors by body for
many) are in :mod:`blf_drake.outputs.parameter_plots`, their functions here
too. The layout they share (colours, axes grids, the legend, the zoom inset)
is in :mod:`blf_drake.outputs.plot_layout`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from blf_drake.analysis.metrics import lyapunov_rate_bound
from blf_drake.atomic_files import replacing
from blf_drake.law.control_law import ControlGains
from blf_drake.model import limits
from blf_drake.outputs.gain_plots import plot_certified_bounds, plot_gain_designs
from blf_drake.outputs.parameter_plots import (  # here too, as they always were
    parameter_figures,
    plot_parameter_estimates,
    true_parameters,
)
from blf_drake.outputs.plot_layout import (
    DPI,
    figure_legend,
    per_joint_figure,
    run_tracking_error,
    units_per_joint,
    zoom_on_peak,
)
from blf_drake.scenario import PreparedScenario
from blf_drake.systems.simulation import SimulationResult

__all__ = [
    "plot_lyapunov",
    "plot_parameter_estimates",
    "plot_torques",
    "plot_tracking_errors",
    "true_parameters",
    "write_scenario_figures",
]

_LYAPUNOV_SIGNALS = ("e", "r", "Ke", "V", "Vdot")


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
    units = [u[0] for u in units_per_joint(joint_units, n)]
    fig, axes = per_joint_figure(
        results,
        run_tracking_error,
        "e_{i} [{unit}]",
        f"{title}: tracking errors",
        units,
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
        zoom_on_peak(ax, bound)
    figure_legend(fig, axes[0])
    return fig


def plot_torques(
    results: Mapping[str, SimulationResult],
    title: str,
    joint_units: Sequence[tuple[str, str]] | None = None,
) -> Figure:
    """τ_i(t) of every design, one axes per joint (a force on a prismatic one)."""
    n = next(iter(results.values())).q.shape[1]
    units = [u[1] for u in units_per_joint(joint_units, n)]
    fig, axes = per_joint_figure(
        results, lambda r: r.tau, "τ_{i} [{unit}]", f"{title}: control torques", units
    )
    figure_legend(fig, axes[0])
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
    figure_legend(fig, ax_Vdot)
    fig.suptitle(f"{title}: Lyapunov function, design {result.design}")
    return fig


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
        figures.update(parameter_figures(prepared, ran, name))
        for design, result in ran.items():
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
        with replacing(path) as stream:  # whole or not at all
            fig.savefig(stream, format="png", dpi=DPI)
        paths.append(path)
    return paths
