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


def _held_out_axis(result: Identification) -> tuple[np.ndarray, np.ndarray]:
    """(x, gap mask): each held-out sample's time, the logs one after the
    other; True before a sample where a block starts (lines break there)."""
    s = result.samples
    x = np.asarray(s.t_test, dtype=float).copy()
    offset = 0.0
    for k in np.unique(s.log_test):
        mine = s.log_test == k
        x[mine] += offset - x[mine].min() if k else 0.0
        offset = x[mine].max() + 1.0
    step = np.diff(x)
    gap = (
        np.r_[False, step > 2.0 * np.median(step)] if len(x) > 1 else np.zeros(1, bool)
    )
    return x, gap


def _broken(x: np.ndarray, y: np.ndarray, gap: np.ndarray):
    """x, y with NaN inserted at the gaps, so that blocks are not joined."""
    where = np.flatnonzero(gap)
    return np.insert(x, where, np.nan), np.insert(y, where, np.nan)


def held_out_torque_figure(result: Identification) -> Figure:
    """τ measured (filtered) and Y_b θ̂_b per joint, at the held-out samples."""
    plant = result.full.plant
    names, units = velocity_joint_names(plant), joint_units(plant)
    s = result.samples
    predicted = result.predicted_test_torque()
    rows, cols = _grid(len(names))
    fig = Figure(figsize=(5.0 * cols, 2.0 * rows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True)).ravel()
    x, gap = _held_out_axis(result)
    for i, ax in enumerate(axes[: len(names)]):
        ax.plot(
            *_broken(x, s.tau_test[:, i], gap), color="0.3", lw=1.2, label="measured"
        )
        ax.plot(
            *_broken(x, predicted[:, i], gap),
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
        ax.set_xlabel("t [s] of the held-out blocks (logs one after another)")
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
    x, gap = _held_out_axis(result)
    estimates = (
        ("consistent", result.theta_base, "tab:blue"),
        ("least squares", result.least_squares.theta_base, "tab:orange"),
    )
    for label, theta_b, color in estimates:
        residual = s.tau_test - result.predicted_test_torque(theta_b)
        rms = np.sqrt(np.mean(residual**2, axis=0))
        for i, ax in enumerate(axes[: len(names)]):
            ax.plot(
                *_broken(x, residual[:, i], gap),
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
