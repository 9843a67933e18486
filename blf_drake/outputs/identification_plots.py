"""Figures of ``python -m blf_drake identify``: measured against predicted
torque per joint on the held-out samples, and the residuals of the
consistent and the plain least-squares estimates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from blf_drake.atomic_files import replacing
from blf_drake.identification.identify import Identification
from blf_drake.model.limits import joint_units, velocity_joint_names


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n <= 2 else 2
    return -(-n // cols), cols


def held_out_torque_figure(result: Identification) -> Figure:
    """τ measured (filtered) and Y_b θ̂_b per joint, at the held-out samples."""
    plant = result.full.plant
    names, units = velocity_joint_names(plant), joint_units(plant)
    s = result.samples
    predicted = result.predicted_test_torque()
    rows, cols = _grid(len(names))
    fig = Figure(figsize=(5.0 * cols, 2.0 * rows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True)).ravel()
    index = np.arange(len(s.tau_test))
    for i, ax in enumerate(axes[: len(names)]):
        ax.plot(index, s.tau_test[:, i], color="0.3", lw=1.2, label="measured")
        ax.plot(
            index,
            predicted[:, i],
            "--",
            color="tab:blue",
            lw=1.0,
            label="Y θ̂ (consistent)",
        )
        ax.set_ylabel(f"{names[i]} [{units[i][1]}]")
        ax.grid(alpha=0.3)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize="small")
    for ax in axes[len(names) - cols : len(names)]:
        ax.set_xlabel("held-out sample (blocks of every log, in order)")
    fig.suptitle(f"{result.arm}: held-out torque, measured and predicted")
    return fig


def residual_figure(result: Identification) -> Figure:
    """Held-out residual τ − Y_b θ̂_b per joint, consistent and plain least
    squares, with each joint's RMS in the legend."""
    plant = result.full.plant
    names, units = velocity_joint_names(plant), joint_units(plant)
    s = result.samples
    rows, cols = _grid(len(names))
    fig = Figure(figsize=(5.0 * cols, 2.0 * rows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True)).ravel()
    index = np.arange(len(s.tau_test))
    estimates = (
        ("consistent", result.theta_base, "tab:blue"),
        ("least squares", result.least_squares.theta_base, "tab:orange"),
    )
    for label, theta_b, color in estimates:
        residual = s.tau_test - result.predicted_test_torque(theta_b)
        rms = np.sqrt(np.mean(residual**2, axis=0))
        for i, ax in enumerate(axes[: len(names)]):
            ax.plot(
                index,
                residual[:, i],
                color=color,
                lw=0.8,
                label=f"{label} (RMS {rms[i]:.3g})",
            )
    for i, ax in enumerate(axes[: len(names)]):
        ax.set_ylabel(f"{names[i]} [{units[i][1]}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small")
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    fig.suptitle(f"{result.arm}: held-out residual τ − Y θ̂")
    return fig


def write_identification_figures(result: Identification, folder: Path) -> list[Path]:
    """Writes both figures in ``folder``; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in (
        ("identify_torque.png", held_out_torque_figure),
        ("identify_residual.png", residual_figure),
    ):
        path = folder / name
        with replacing(path) as stream:  # whole or not at all
            make(result).savefig(stream, format="png", dpi=110)
        paths.append(path)
    return paths
