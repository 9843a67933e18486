"""Figures of a sweep: what the runs show, beyond the table's worst cases.

Per design, over the runs that have a report: the empirical distribution
(ECDF) of a run's worst max_i |e_i|/Δ_i with the bound marked at 1
(:func:`plot_ecdf`), the same split by whether the theorem's conditions held
on the run (:func:`plot_ecdf_by_conditions`), and that ratio against the
mean of the run's drawn true-parameter scales
(:func:`plot_ratio_against_scale`); with an ``uncertainty:`` set, each
run's per-joint maxima against the a-priori bound
(:func:`plot_a_priori_per_joint`). Built without pyplot, as
:mod:`blf_drake.outputs.plots` builds its figures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from blf_drake.atomic_files import replacing
from blf_drake.outputs.plot_layout import DPI, design_color
from blf_drake.sweep.summary import mean_scale, worst_ratio

RATIO_LABEL = "run's worst max |e_i|/Δ_i"
#: How the figures draw runs by the theorem's conditions (the report's
#: ``theorem_conditions_hold``): label, colour, marker.
CONDITIONS = {
    True: ("conditions held", "tab:green", "o"),
    False: ("conditions did not hold", "tab:orange", "x"),
    None: ("no theorem (a baseline)", "0.4", "."),
}


def _reported(records: Sequence[dict], design: str) -> list[dict]:
    return [r for r in records if r["design"] == design and "report" in r]


def _past_bound(ratios: Sequence[float]) -> str:
    return f"{sum(x >= 1.0 for x in ratios)} of {len(ratios)} runs at 1 or past"


def _mark_bound(ax) -> None:
    ax.axvline(1.0, color="k", ls="--", lw=1.0, label="bound |e_i| = Δ_i")
    ax.grid(alpha=0.3)


def _legend_below(ax) -> None:
    """The axes' legend under it, where it hides no run."""
    ax.legend(
        fontsize="x-small",
        loc="upper center",
        bbox_to_anchor=(0.5, -0.14),
        frameon=False,
    )


def _design_axes(fig: Figure, count: int) -> list:
    ncols = min(count, 3)
    grid = fig.subplots(math.ceil(count / ncols), ncols, squeeze=False).ravel()
    for ax in grid[count:]:
        ax.set_visible(False)
    return list(grid[:count])


def plot_ecdf(records: Sequence[dict], designs: Sequence[str], title: str) -> Figure:
    """One ECDF per design of the runs' worst max |e_i|/Δ_i, the bound at 1."""
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for index, design in enumerate(designs):
        ratios = [worst_ratio(r["report"]) for r in _reported(records, design)]
        if ratios:
            ax.ecdf(
                ratios,
                color=design_color(design, index),
                label=f"{design} ({_past_bound(ratios)})",
            )
    _mark_bound(ax)
    ax.set_xlabel(RATIO_LABEL)
    ax.set_ylabel("fraction of runs at or below")
    ax.legend(fontsize="small", loc="upper left")
    fig.suptitle(f"{title}: distribution over the runs")
    return fig


def plot_ecdf_by_conditions(
    records: Sequence[dict], designs: Sequence[str], title: str
) -> Figure | None:
    """Per design with the theorem, the ECDF of the runs whose conditions held
    and of those whose conditions did not (None: no such design)."""
    checked = [
        d
        for d in designs
        if any(
            r["report"].get("theorem_conditions_hold") is not None
            for r in _reported(records, d)
        )
    ]
    if not checked:
        return None
    fig = Figure(figsize=(4.2 * min(len(checked), 3), 4.8), layout="constrained")
    for ax, design in zip(_design_axes(fig, len(checked)), checked, strict=True):
        runs = _reported(records, design)
        for held in (True, False):
            ratios = [
                worst_ratio(r["report"])
                for r in runs
                if r["report"].get("theorem_conditions_hold") is held
            ]
            label, color, _ = CONDITIONS[held]
            if ratios:
                ax.ecdf(
                    ratios,
                    color=color,
                    label=f"{label}: {_past_bound(ratios)}",
                )
        _mark_bound(ax)
        ax.set_title(design)
        ax.set_xlabel(RATIO_LABEL)
        ax.set_ylabel("fraction of runs at or below")
        _legend_below(ax)
    fig.suptitle(f"{title}: by whether the theorem's conditions held on the run")
    return fig


def plot_ratio_against_scale(
    records: Sequence[dict], designs: Sequence[str], title: str
) -> Figure | None:
    """Per design, each run's worst max |e_i|/Δ_i against the mean of its
    drawn true-parameter scales, marked by its conditions (None: no run drew
    a true arm)."""
    if not any(mean_scale(r) is not None for r in records):
        return None
    fig = Figure(figsize=(4.2 * min(len(designs), 3), 4.8), layout="constrained")
    for ax, design in zip(_design_axes(fig, len(designs)), designs, strict=True):
        runs = [r for r in _reported(records, design) if mean_scale(r) is not None]
        for held, (label, color, marker) in CONDITIONS.items():
            mine = [
                r for r in runs if r["report"].get("theorem_conditions_hold") is held
            ]
            if mine:
                ax.scatter(
                    [mean_scale(r) for r in mine],
                    [worst_ratio(r["report"]) for r in mine],
                    color=color,
                    marker=marker,
                    s=14,
                    label=f"{label} ({len(mine)})",
                )
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="bound |e_i| = Δ_i")
        ax.grid(alpha=0.3)
        ax.set_title(design)
        ax.set_xlabel("mean of the drawn true-parameter scales")
        ax.set_ylabel(RATIO_LABEL)
        _legend_below(ax)
    fig.suptitle(f"{title}: against the true arm drawn (1 = the nominal model)")
    return fig


def plot_a_priori_per_joint(
    records: Sequence[dict], designs: Sequence[str], title: str, Delta
) -> Figure | None:
    """Per barrier design and joint: every run's max |e_i|/Δ_i (a dot,
    coloured by whether the theorem's conditions held) and the a-priori
    bound over the scenario's ``uncertainty:`` set over Δ_i (a bar: the same
    for every run). None where no run has an a-priori bound."""
    shown = []
    for design in designs:
        runs = [
            r
            for r in _reported(records, design)
            if r["report"].get("a_priori_e_bound") is not None
        ]
        if runs:
            shown.append((design, runs))
    if not shown or Delta is None:
        return None
    n = len(Delta)
    fig = Figure(figsize=(7.0, 3.4 * len(shown)), layout="constrained")
    axes = fig.subplots(len(shown), 1, squeeze=False).ravel()
    for ax, (design, runs) in zip(axes, shown, strict=True):
        for held, (label, color, marker) in CONDITIONS.items():
            mine = [
                r for r in runs if r["report"].get("theorem_conditions_hold") is held
            ]
            if not mine:
                continue
            xs, ys = [], []
            for k, r in enumerate(mine):
                jitter = 0.3 * ((k * 0.618034) % 1.0 - 0.5)  # spread the dots
                xs += [i + 1 + jitter for i in range(n)]
                ys += list(r["report"]["max_abs_e_over_delta"])
            ax.plot(
                xs,
                ys,
                marker,
                ms=2.5,
                ls="none",
                color=color,
                alpha=0.6,
                label=f"{label} ({len(mine)} runs)",
            )
        bound = [
            b / d
            for b, d in zip(runs[0]["report"]["a_priori_e_bound"], Delta, strict=True)
        ]
        ax.hlines(
            bound,
            [i + 0.6 for i in range(n)],
            [i + 1.4 for i in range(n)],
            color="k",
            lw=2.0,
            label="a-priori bound over the set",
        )
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="Δ_i")
        ax.set_xticks(range(1, n + 1))
        ax.set_xlabel("joint")
        ax.set_ylabel(f"{design}: max |e_i|/Δ_i")
        ax.set_ylim(0.0, 1.05)
        ax.grid(alpha=0.3, axis="y")
        # Between the runs (low) and the bound (high) there is room for it.
        ax.legend(
            fontsize="x-small",
            loc="center",
            bbox_to_anchor=(0.5, 0.62),
            ncols=2,
            frameon=False,
        )
    fig.suptitle(f"{title}: per joint, every run against the a-priori bound")
    return fig


def write_sweep_figures(
    records: Sequence[dict],
    designs: Sequence[str],
    folder: Path | str,
    title: str,
    Delta=None,
    a_priori_designs: Sequence[str] | None = None,
) -> list[Path]:
    """Writes the sweep's figures as PNG in ``folder``; returns their paths
    (``sweep_ecdf``, and where they apply ``sweep_ecdf_conditions``,
    ``sweep_ratio_scale`` and, given the scenario's ``Delta`` and runs with
    an a-priori bound, ``sweep_a_priori_joints`` of ``a_priori_designs``,
    default ``designs``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figures = {
        "sweep_ecdf": plot_ecdf(records, designs, title),
        "sweep_ecdf_conditions": plot_ecdf_by_conditions(records, designs, title),
        "sweep_ratio_scale": plot_ratio_against_scale(records, designs, title),
        "sweep_a_priori_joints": plot_a_priori_per_joint(
            records,
            designs if a_priori_designs is None else a_priori_designs,
            title,
            Delta,
        ),
    }
    paths = []
    for stem, fig in figures.items():
        if fig is not None:
            path = folder / f"{stem}.png"
            with replacing(path) as stream:  # whole or not at all
                fig.savefig(stream, format="png", dpi=DPI)
            paths.append(path)
    return paths
