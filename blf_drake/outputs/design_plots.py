"""Figures of ``python -m blf_drake design``: the trade-off between the
barrier gain Ke(0), the loop's fastest rate and the least kn, the chosen and
the source's gains marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from blf_drake.atomic_files import replacing
from blf_drake.design.gains import DESIGNS, DesignResult


def tradeoff_figure(result: DesignResult, name: str):
    """Fastest rate and the least kn against Ke(0) for design ``name``, the
    chosen and the source's gains marked."""
    t = result.tradeoff
    Ke0 = np.min(t.Ke0[name], axis=1)  # the least over the joints
    rate = t.fastest_rate[name]
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_rate, ax_kn = fig.subplots(2, 1, sharex=True)
    feasible = t.feasible.astype(bool)
    ax_rate.loglog(Ke0, rate, color="0.6", lw=1.0, label="every Ke(0) tried")
    ax_rate.loglog(
        Ke0[feasible],
        rate[feasible],
        ".",
        color="tab:blue",
        label="τ(0) within the effort limits",
    )
    ax_kn.loglog(Ke0, t.kn, color="tab:blue", label="least kn (the margin)")
    ax_kn.loglog(Ke0, t.robust_gain, color="tab:orange", label="kn ρ1² + ρ2")
    marks = [("designed", result.designs[name], "*", "tab:green", 14)]
    if result.given.get(name) is not None:
        marks.append(("the source's gains", result.given[name], "s", "tab:red", 7))
    for label, a, marker, color, size in marks:
        x = float(np.min(a.Ke0))
        ax_rate.loglog(x, a.fastest_rate, marker, ms=size, color=color, label=label)
        ax_kn.loglog(x, a.gains["kn"], marker, ms=size, color=color)
    ax_rate.set_ylabel("fastest rate near e = 0 [1/s]")
    ax_kn.set_ylabel("kn, kn ρ1² + ρ2")
    ax_kn.set_xlabel("Ke(0), least over the joints (others raised to hold the load)")
    design = result.prepared.designs[name]
    per_k = float(design.k[0] / design.gain_at_zero()[0])
    top = ax_rate.secondary_xaxis(
        "top", functions=(lambda x: x * per_k, lambda k: k / per_k)
    )
    top.set_xlabel(f"k_1 of design {name}")
    for ax in (ax_rate, ax_kn):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
    fig.suptitle(f"{result.source}: gain trade-off, design {name}")
    return fig


def write_design_figures(result: DesignResult, folder: Path) -> list[Path]:
    """Writes each barrier design's trade-off figure in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in DESIGNS:
        path = folder / f"{result.source}_design_{name}.png"
        with replacing(path) as stream:  # whole or not at all
            tradeoff_figure(result, name).savefig(stream, format="png", dpi=120)
        paths.append(path)
    return paths
