"""The designed scenario as a file: ``design --write``.

The source scenario's keys (defaults left out, relative paths rewritten to
start from the new file's folder) with the controller section written out,
every designed value under a comment that says which condition it
satisfies. :func:`write_scenario` loads the file back and checks that it
gives the designed gains.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_data
from pydrake.multibody.parsing import ModelDirectives

from blf_drake.atomic_files import WriteError, write_file
from blf_drake.design.gains import DESIGNS, DesignResult
from blf_drake.design.report import (
    certified_text,
    plain,
    step_predictions,
    vector_text,
)
from blf_drake.model.arms import shipped_models
from blf_drake.scenario import prepare
from blf_drake.scenario.loading import parse_scenario
from blf_drake.scenario.schema import DesignConfig, Scenario
from blf_drake.scenario.shape import yaml_fields


def _moved(path: str, source: Path, target: Path) -> str:
    """A path relative to ``source`` made relative to ``target`` (absolute stays)."""
    if not path or Path(path).expanduser().is_absolute():
        return path
    return os.path.relpath(source / Path(path), target)


def _section(value, default):
    """A dataclass as YAML data, keys left at their default left out (an
    optional section, default None, against its own defaults)."""
    if not hasattr(value, "__dataclass_fields__"):
        return value
    if default is None:
        default = type(value)()
    return {
        key: _section(getattr(value, key), getattr(default, key))
        for key in yaml_fields(type(value))
        if getattr(value, key) != getattr(default, key)
    }


def scenario_data(scenario: Scenario, folder: Path) -> dict:
    """The scenario as YAML data for a file in ``folder`` (relative paths
    rewritten to start there), controller and defaults left out."""
    source = Path(scenario.folder)
    default = Scenario()
    data = {}
    for key in yaml_fields(Scenario):
        if key == "controller":
            continue
        value = getattr(scenario, key)
        if key != "arm" and value == getattr(default, key):
            continue
        if key == "directives":
            data[key] = yaml_load_data(
                yaml_dump_typed(ModelDirectives(directives=value))
            )["directives"]
        else:
            data[key] = _section(value, getattr(default, key))
    if data.get("arm") and data["arm"] not in shipped_models():
        data["arm"] = _moved(data["arm"], source, folder)
    elif not data.get("arm"):
        data.pop("arm", None)
    if "package_map" in data:
        data["package_map"] = {
            name: _moved(path, source, folder)
            for name, path in data["package_map"].items()
        }
    if data.get("theta_hat0"):
        data["theta_hat0"] = _moved(data["theta_hat0"], source, folder)
    if data.get("uncertainty", {}).get("identified"):
        data["uncertainty"]["identified"] = _moved(
            data["uncertainty"]["identified"], source, folder
        )
    data["trajectory"] = _trajectory_data(scenario.trajectory)
    knots = data["trajectory"].get("knots_file")
    if knots:
        data["trajectory"]["knots_file"] = _moved(knots, source, folder)
    return data


#: The trajectory keys a file shows, by kind (the others keep their default).
TRAJECTORY_KEYS = {
    "sine_ramp": ("kind", "amplitude", "frequency", "ramp", "offset"),
    "piecewise_polynomial": ("kind", "times", "knots", "knots_file"),
}


def _trajectory_data(t) -> dict:
    keys = TRAJECTORY_KEYS.get(t.kind, tuple(yaml_fields(type(t))))
    data = {key: getattr(t, key) for key in keys}
    if t.kind == "piecewise_polynomial":
        data = {k: v for k, v in data.items() if k == "kind" or v}
    return data


def _dump(data) -> str:
    return yaml.safe_dump(
        data, default_flow_style=None, sort_keys=False, width=88, allow_unicode=True
    )


def _flow(value) -> str:
    """One value on one line (flow style; a number as Python writes it)."""
    if isinstance(value, bool | str):
        return yaml.safe_dump([value], default_flow_style=True).strip()[1:-1]
    if isinstance(value, int | float | np.floating):
        return repr(float(value))
    return yaml.safe_dump(plain(value), default_flow_style=True, width=10_000).strip()


def _comment(text: str, indent: str) -> list[str]:
    return [
        f"{indent}# {line}"
        for line in textwrap.wrap(text, width=86 - len(indent), break_on_hyphens=False)
    ]


def controller_yaml(result: DesignResult) -> list[str]:
    """The controller section, every designed value commented with the
    condition it satisfies."""
    c = result.scenario.controller
    prepared = result.prepared
    # The design with the least λmin(Ke(0) α) sets kn and the margins.
    first = min(
        result.designs.values(),
        key=lambda a: float(np.min(a.Ke0 * prepared.gains.alpha)),
    )
    cond = first.conditions
    rho = result.rho
    lam = float(np.min(first.Ke0 * prepared.gains.alpha))
    e0 = cond["initial_error_inside_Delta"].value
    lines = ["controller:"]

    def key(name, value, *comments):
        for comment in comments:
            lines.extend(_comment(comment, "  "))
        lines.append(f"  {name}: {_flow(value)}")

    key("alpha", c.alpha, "α: the convergence rate of e asked for (eq. 13)")
    key(
        "Kr",
        c.Kr,
        f"λmin(Kr) = {np.min(c.Kr):.4g} > 0, so β = min(λmin(Kr), λmin(Ke α) − "
        f"1/(4 kn)) = {first.beta:.4g} > 0 (eq. 32)",
    )
    key(
        "Delta",
        c.Delta,
        f"larger than every initial error: max |e_i(0)|/Δ_i = {e0:.3g} < 1",
    )
    key("Gamma", c.Gamma, "Γ: the adaptation gain asked for (eq. 20)")
    key(
        "kn",
        c.kn,
        f"1/(4 kn) = {0.25 / c.kn:.4g} <= (1 − {result.margin:g}) λmin(Ke(0) α) = "
        f"{(1 - result.margin) * lam:.4g}: λmin(Ke α) − 1/(4 kn) = "
        f"{cond['gain_condition'].value:.4g} > 0 (eq. 31), "
        f"{cond['gain_margin'].value:.1%} of λmin(Ke(0) α) (design {first.design}; "
        "the least kn that does it)",
    )
    key(
        "rho",
        "auto",
        f"ρ1 = {rho.rho1:.4g}, ρ2 = {rho.rho2:.4g} for this kn: ‖χ‖ <= ρ1‖e‖ + ρ2‖r‖ "
        f"(eq. 17) on |e_i| < Δ_i, ‖r‖ <= rho_r_max (fresh samples at most "
        f"{rho.worst_ratio:.2f} of it)",
    )
    key("rho_r_max", c.rho_r_max)
    key("rho_margin", c.rho_margin)
    if c.sample_period:
        key("sample_period", c.sample_period, "kept from the source")
    lines.append("  designs:")
    for name, design in c.designs.items():
        value = _flow(
            {"k": design.k}
            if name in prepared.designs
            else _section(design, DesignConfig())
        )
        if name in result.designs:
            a = result.designs[name]
            given = result.given[name]
            then = "" if given is None else f" (the source's: {given.fastest_rate:.3g})"
            lines += _comment(
                f"Ke(0) = {vector_text(a.Ke0)}, λmin(Ke(0) α) = "
                f"{np.min(a.Ke0 * prepared.gains.alpha):.4g}: the least fastest rate "
                f"near e = 0, {a.fastest_rate:.3g} 1/s{then}, with |e_i| <= "
                f"{a.conditions['load_held'].value:.3g} Δ_i estimated while θ̂(0) "
                "misses the trajectory's torque; certified |e_i| <= "
                f"{certified_text(a.certified_e_bound / prepared.Delta)} Δ_i from V(0)",
                "    ",
            )
        elif name in prepared.designs:
            lines += _comment(
                f"Ke = {vector_text(prepared.designs[name].gain_at_zero())}, tan's "
                "Ke(0): no barrier, so no bound on |e_i| (for comparison)",
                "    ",
            )
        else:
            lines.append("    # kept from the source (not designed)")
        lines.append(f"    {name}: {value}")
    return lines


def scenario_yaml(result: DesignResult, folder: Path, intro: str = "") -> str:
    """The designed scenario as the text of a file in ``folder``; ``intro``
    (a paragraph) commented at its top. A run predicted past its step
    budget is said there too (:func:`blf_drake.design.report.step_predictions`)."""
    s = result.scenario
    data = scenario_data(s, folder)
    head = _comment(intro, "") if intro else []
    head += _comment(
        f"Designed by `python -m blf_drake design` from scenario '{result.source}': "
        "the barrier designs' k and kn chosen for the theorem's conditions with a "
        f"{result.margin:.0%} margin and the least fastest rate of the loop "
        "linearized at e = r = 0 (blf_drake.design.gains). Every designed value says "
        "which condition it satisfies.",
        "",
    )
    refused = [p for p in step_predictions(result).values() if p.refused]
    if refused:
        worst = max(refused, key=lambda p: p.steps)
        head += _comment(
            f"WARNING: run refuses this scenario as it is: {worst.refusal()}", ""
        )
    before = {
        k: v
        for k, v in data.items()
        if list(yaml_fields(Scenario)).index(k)
        < list(yaml_fields(Scenario)).index("controller")
    }
    after = {k: v for k, v in data.items() if k not in before}
    text = "\n".join(head) + "\n" + (_dump(before) if before else "")
    text += "\n".join(controller_yaml(result)) + "\n"
    return text + (_dump(after) if after else "")


def write_scenario(result: DesignResult, path: Path, intro: str = "") -> None:
    """Writes the designed scenario once it is checked to load to the same
    gains, whole or not at all (:mod:`blf_drake.atomic_files`): a file
    already at ``path`` is replaced only by a good one. ``intro``: see
    :func:`scenario_yaml`."""
    folder = path.parent.absolute()
    try:  # (there first: its paths are relative to it, and resolved through it)
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise WriteError(error.errno, error.strerror, str(path)) from None
    text = scenario_yaml(result, folder, intro)
    again = parse_scenario(text)  # as load_scenario would read it from path
    again.name, again.folder = path.stem, str(folder)
    again = prepare(again)
    mine = result.prepared
    same = again.gains.kn == mine.gains.kn and all(
        np.array_equal(again.designs[n].k, mine.designs[n].k) for n in DESIGNS
    )
    if not same:
        raise RuntimeError(f"{path}: does not load back to the designed gains")
    write_file(path, text)
