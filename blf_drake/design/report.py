"""What ``python -m blf_drake design`` prints and writes: its table, its
JSON (a contract); the trade-off figures are
:mod:`blf_drake.outputs.design_plots`, the designed scenario
:mod:`blf_drake.design.scenario_file`.

JSON: ``{"scenario", "margin", "rho", "designs": {"log": {...}, "tan":
{...}}, "given": {"log": {...} | null, "tan": ...}, "tradeoff", "notes"}``;
each design's entry has (:data:`CONTRACT_KEYS`) ``gains`` (the controller
keys as in a scenario file), ``beta``, ``fastest_rate`` [1/s],
``rk2_max_step`` [s], ``predicted_sample_period`` [s],
``certified_e_bound`` (per joint) and ``conditions_hold``, and more
(:func:`assessment_json`); ``predicted_steps`` per designed design, the
steps its run is predicted to take (:func:`step_predictions`). Infinite
values (no effort limit) are null.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from blf_drake.atomic_files import write_file
from blf_drake.design.assess import Assessment
from blf_drake.design.gains import DESIGNS, DesignResult
from blf_drake.scenario.stiffness import StepPrediction, predict_steps
from blf_drake.scenario.uncertainty import certify_scenario, parameter_term_from_zero

#: The keys every design's JSON entry has (a contract).
CONTRACT_KEYS = (
    "gains",
    "beta",
    "fastest_rate",
    "rk2_max_step",
    "predicted_sample_period",
    "certified_e_bound",
    "conditions_hold",
)


def plain(value):
    """JSON-ready: numpy to Python, ±inf and NaN to None."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def assessment_json(a: Assessment) -> dict:
    """One design's JSON entry: :data:`CONTRACT_KEYS` first, then the rest."""
    entry = {
        "gains": a.gains,
        "beta": a.beta,
        "fastest_rate": a.fastest_rate,
        "rk2_max_step": a.rk2_max_step,
        "predicted_sample_period": a.predicted_sample_period,
        "certified_e_bound": a.certified_e_bound,
        "conditions_hold": a.conditions_hold,
        "Ke0": a.Ke0,
        "robust_gain": a.robust_gain,
        "model_rate": a.model_rate,
        "fastest_rate_bound": a.fastest_rate_bound,
        "sample_period_rule": a.sample_period_rule,
        "V0": a.V0,
        "V0_parts": a.V0_parts,
        "conditions": {
            name: {
                "value": c.value,
                "required": c.required,
                "holds": c.holds,
                "theorem": c.theorem,
                "meaning": c.meaning,
            }
            for name, c in a.conditions.items()
        },
        "trajectory_torque": a.trajectory_torque,
        "initial_torque": a.initial_torque,
        "predicted_peak_torque": a.predicted_peak_torque,
        "effort_limit": a.effort_limit,
        "peak_error": a.peak_error,
    }
    return plain(entry)


def result_json(result: DesignResult) -> dict:
    """The whole report (see the module docstring)."""
    rho = result.rho
    t = result.tradeoff
    return plain(
        {
            "scenario": result.source,
            "margin": result.margin,
            "rho": {
                "rho1": rho.rho1,
                "rho2": rho.rho2,
                "margin": rho.margin,
                "r_max": rho.r_max,
                "worst_ratio": rho.worst_ratio,
            },
            "designs": {n: assessment_json(a) for n, a in result.designs.items()},
            "given": {
                n: None if a is None else assessment_json(a)
                for n, a in result.given.items()
            },
            "tradeoff": {
                "c": t.c,
                "kn": t.kn,
                "robust_gain": t.robust_gain,
                "Ke0": t.Ke0,
                "fastest_rate": t.fastest_rate,
                "feasible": t.feasible,
                "chosen": t.chosen,
            },
            "notes": result.notes,
            "a_priori": a_priori_json(result),
            "predicted_steps": {
                name: {
                    "steps": p.steps,
                    "max_steps": p.budget,
                    "refused": p.refused,
                    "stiff": p.stiff,
                    "fastest_rate": p.fastest_rate,
                    "stable_step": p.stable_step,
                }
                for name, p in step_predictions(result).items()
            },
        }
    )


def a_priori_json(result: DesignResult) -> dict | None:
    """Per designed barrier design, its certificate over the scenario's
    ``uncertainty:`` set (:meth:`blf_drake.analysis.certificate.Certificate.json`);
    None without that section."""
    certificates = certify_scenario(result.prepared)
    if certificates is None:
        return None
    return {n: certificates[n].json() for n in DESIGNS if n in certificates}


def a_priori_lines(result: DesignResult) -> list[str]:
    """The designed gains' a-priori bounds over the ``uncertainty:`` set."""
    certificates = certify_scenario(result.prepared)
    if certificates is None:
        return []
    Delta = result.prepared.Delta
    lines = []
    for name in DESIGNS:
        c = certificates.get(name)
        if c is None or c.e_bound is None:
            continue
        ratio = c.e_bound / Delta
        worst = int(np.argmax(ratio))
        lines.append(
            f"a-priori over the uncertainty: set, {name} designed: V(0) <= "
            f"{c.V0_bound:.4g} (parameter term {c.parts['parameter']:.4g}), "
            f"|e_i|/Δ_i <= {ratio[worst]:.4f} (joint {worst + 1}); "
            "python -m blf_drake certify says what is proven and what sampled"
        )
    if lines and result.prepared.identified is not None:
        zero = parameter_term_from_zero(result.prepared)
        lines.append(
            f"parameter term of V(0) over the set: {c.parts['parameter']:.4g} from "
            f"the identification ({result.prepared.identified.path}), "
            f"{zero:.4g} from θ̂(0) = 0"
        )
    return lines


def write_json(result: DesignResult, path: Path) -> None:
    write_file(path, json.dumps(result_json(result), indent=2) + "\n")


# ------------------------------------------------------------------ table


def vector_text(values, digits: str = ".4g") -> str:
    """One value, or the most common one and the joints that differ."""
    values = [float(x) for x in values]
    common = max(set(values), key=values.count)
    others = [f"j{i + 1} {x:{digits}}" for i, x in enumerate(values) if x != common]
    return f"{common:{digits}}" + (f" ({', '.join(others)})" if others else "")


def _rows(a: Assessment | None, Delta: np.ndarray) -> list[str]:
    if a is None:
        return ["-"] * len(ROWS)
    cond = a.conditions
    effort = cond["effort"]
    return [
        vector_text(a.gains["designs"][a.design]["k"]),
        vector_text(a.Ke0),
        f"{a.gains['kn']:.4g}",
        f"{a.robust_gain:.4g}",
        f"{a.beta:.4g}",
        f"{cond['gain_condition'].value:.4g} ({cond['gain_margin'].value:.0%})",
        f"{cond['chi_bound_sampled'].value:.3f}",
        f"{a.fastest_rate:.4g}",
        f"{a.model_rate:.4g}",
        f"{a.fastest_rate_bound:.4g}",
        f"{a.rk2_max_step * 1e3:.4g}",
        f"{a.predicted_sample_period * 1e3:.4g}",
        f"{a.sample_period_rule * 1e3:.4g}",
        f"{a.V0:.4g}",
        certified_text(a.certified_e_bound / Delta),
        f"{cond['load_held'].value:.3f} ({cond['load_held'].required})",
        f"{effort.value:.2f}" if np.isfinite(a.effort_limit).any() else "no limits",
        "yes" if a.conditions_hold else "NO",
    ]


def certified_text(ratio: np.ndarray) -> str:
    """The largest certified |e_i|/Δ_i, as 1 − x where it is that close to 1."""
    worst = float(np.max(ratio))
    if worst >= 1.0 - 1e-12:
        return "1 − <1e-12"
    return f"{worst:.4f}" if worst < 0.9995 else f"1 − {1.0 - worst:.1e}"


ROWS = (
    "k",
    "Ke(0)",
    "kn",
    "kn ρ1² + ρ2",
    "β (eq. 32)",
    "λmin(Ke α) − 1/(4kn) (margin)",
    "max ‖χ‖/(ρ1‖e‖+ρ2‖r‖) sampled",
    "fastest rate [1/s]",
    "  law's blocks alone [1/s]",
    "  bound, any arm with eq. 17",
    "RK2 max step [ms]",
    "predicted sample period [ms]",
    "  2 λmin(M)/(Kr+knρ1²+ρ2) [ms]",
    "max V(0)",
    "certified max |e_i|/Δ_i",
    "estimated max |e_i|/Δ_i (load)",
    "peak τ / effort limit",
    "theorem's conditions hold",
)


def format_report(result: DesignResult) -> str:
    """The printed report: one column per design, designed and given."""
    Delta = result.prepared.Delta
    rho = result.rho
    columns = []
    for name in DESIGNS:
        columns.append((f"{name} designed", _rows(result.designs[name], Delta)))
        columns.append((f"{name} given", _rows(result.given[name], Delta)))
    header = ["", *(title for title, _ in columns)]
    cells = [header] + [
        [label, *(values[i] for _, values in columns)] for i, label in enumerate(ROWS)
    ]
    widths = [max(len(row[j]) for row in cells) for j in range(len(header))]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in cells
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    s = result.prepared.scenario
    intro = [
        f"scenario {result.source}: arm {s.arm_source().describe()}, "
        f"{len(Delta)} joints, {s.duration:g} s; margin {result.margin:.0%} of "
        "λmin(Ke(0) α)",
        f"designed: rho auto -> rho1 = {rho.rho1:.4g}, rho2 = {rho.rho2:.4g} (|e_i| < "
        f"Δ_i, ‖r‖ <= {rho.r_max:g}, margin {rho.margin:g}, worst fresh ratio "
        f"{rho.worst_ratio:.3g})",
        "rates: the loop linearized at e = r = 0 along the trajectory (nominal "
        "arm); RK2 step and sample period from it",
    ]
    notes = [f"note: {note}" for note in result.notes]
    return "\n".join(
        [*intro, "", *lines, *a_priori_lines(result), *step_lines(result), *notes]
    )


def step_predictions(result: DesignResult) -> dict[str, StepPrediction]:
    """The steps a run of each designed barrier design is predicted to take
    (:func:`blf_drake.scenario.stiffness.predict_steps`)."""
    return {name: predict_steps(result.prepared, name) for name in DESIGNS}


def step_lines(result: DesignResult) -> list[str]:
    """The designed scenario's runs: their predicted steps, and a warning
    where ``run`` would refuse them (or they come near the budget)."""
    lines, refused = [], False
    for prediction in step_predictions(result).values():
        if prediction.refused and refused:  # the cause and remedies said once
            lines.append(
                f"warning: run refuses design {prediction.design} too (about "
                f"{prediction.steps:.3g} steps)"
            )
        elif prediction.refused:
            refused = True
            lines.append(
                "warning: run refuses the designed scenario as it is: "
                + prediction.refusal()
            )
        elif prediction.warned:
            lines.append(f"warning: {prediction.warning()}")
        else:
            lines.append(f"steps predicted: {prediction.summary()}")
    return lines
