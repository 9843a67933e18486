"""Figures of the gain designs themselves: the curves Ke(e) and the barrier
term of V against e/Δ (:func:`plot_gain_designs`), and each design's
simulated max |e_i| against the bound certified by V(0)
(:func:`plot_certified_bounds`).

Built without pyplot, as :mod:`blf_drake.outputs.plots` builds a run's time series;
:func:`blf_drake.outputs.plots.write_scenario_figures` writes these too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from blf_drake.law.barriers import GainDesign
from blf_drake.outputs.plot_layout import (
    design_color,
    figure_legend,
    run_tracking_error,
    units_per_joint,
)
from blf_drake.systems.simulation import SimulationResult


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
    position, force = units_per_joint(joint_units, n)[joint]
    for index, (name, design) in enumerate(designs.items()):
        e = np.zeros((s.size, design.k.size))
        e[:, joint] = s * design.Delta[joint]
        gain = design.gain(e)[:, joint]
        # The other joints are at e = 0, where every barrier term is 0.
        term = design.potential(e)
        label = f"{name}, k = {design.k[joint]:g}"
        ax_K.plot(s, gain, color=design_color(name, index), label=label)
        ax_U.plot(s, term, color=design_color(name, index), label=label)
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
        simulated = np.abs(run_tracking_error(result)).max(axis=0) / design.Delta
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
    figure_legend(fig, ax, ncols=2)
    fig.suptitle(f"{title}: error bounds")
    return fig
