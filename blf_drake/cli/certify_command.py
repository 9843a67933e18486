"""``python -m blf_drake certify SCENARIO [--json OUT]``: the bound on |e_i|
every barrier design keeps over the scenario's ``uncertainty:`` set, before
any run (:mod:`blf_drake.analysis.certificate`).

JSON: ``{"scenario", "set", "designs": {name: {"a_priori_e_bound",
"V0_bound", "V0_bound_parts", "proven", "sampled", ...}}}`` (the keys of
:meth:`~blf_drake.analysis.certificate.Certificate.json`, a contract).
"""

from __future__ import annotations

import argparse
import collections
import json

import numpy as np
from pydrake.multibody.tree import BodyIndex

from blf_drake.analysis.metrics import CAP_NOTE, joints_at_cap
from blf_drake.atomic_files import write_file
from blf_drake.model.uncertainty import ArmBox
from blf_drake.scenario import ScenarioError, load_scenario, prepare
from blf_drake.scenario.uncertainty import certify_scenario, uncertainty_box


def describe_box(box: ArmBox) -> str:
    """E.g. ``7 bodies, 7 rotors, a payload (24 coordinates)``."""
    kinds = collections.Counter(c.kind for c in box.coordinates)
    words = {"body": "bodies", "damping": "dampings", "rotor": "rotor inertias"}
    parts = [f"{kinds[k]} {w}" for k, w in words.items() if kinds[k]]
    if kinds["payload"]:
        index = next(c.index for c in box.coordinates if c.kind == "payload")
        body = box.plant.get_body(BodyIndex(index))
        parts.append(f"a payload on {body.name()}")
    what = ", ".join(parts) or "the nominal arm only"
    return f"{what} ({len(box.coordinates)} coordinates)"


def certify_command(args: argparse.Namespace) -> int:
    """Prints each barrier design's certificate; writes the JSON; returns 0."""
    scenario = load_scenario(args.scenario)
    if scenario.uncertainty is None:
        raise ScenarioError(
            f"scenario {scenario.name}: no uncertainty: section (the set of "
            "arms and initial states to certify)"
        )
    prepared = prepare(scenario)
    u = scenario.uncertainty
    box = uncertainty_box(prepared)
    certificates = {
        name: c
        for name, c in certify_scenario(prepared).items()
        if prepared.designs[name].constrains_error
    }
    set_text = (
        f"{describe_box(box)}; |e_i(0)| <= {u.initial_error:g} Δ_i, "
        f"|v_i(0) − v0_i| <= {u.initial_velocity_error:g}"
    )
    print(f"scenario {scenario.name}: the set: {set_text}")
    print(
        f"{'design':8}{'V(0) bound':>12}{'kinetic':>11}{'barrier':>11}"
        f"{'parameter':>11}   largest a-priori |e_i|/Δ_i"
    )
    notes = []
    for name, c in certificates.items():
        ratio = c.e_bound / prepared.Delta
        worst = int(np.argmax(ratio))
        p = c.parts
        print(
            f"{name:8}{c.V0_bound:12.5g}{p['kinetic']:11.4g}{p['barrier']:11.4g}"
            f"{p['parameter']:11.5g}   {ratio[worst]:.4f} (joint {worst + 1})"
        )
        at_cap = joints_at_cap({"certified_e_bound": c.e_bound}, prepared.Delta)
        if at_cap:
            joints = ", ".join(str(i + 1) for i in at_cap)
            notes.append(f"{name}: {CAP_NOTE} (joints {joints})")
    any_certificate = next(iter(certificates.values()), None)
    if any_certificate is not None:
        ratio = any_certificate.parts["parameter"] / max(
            any_certificate.parameter_sampled, 1e-300
        )
        print(
            f"parameter term: bound {any_certificate.parts['parameter']:.6g}, "
            f"largest at the sampled vertices {any_certificate.parameter_sampled:.6g}"
            f" (bound / sampled {ratio:.4f})"
        )
        for line in any_certificate.proven:
            print(f"proven: {line}")
        for line in any_certificate.sampled:
            print(f"sampled: {line}")
    for note in notes:
        print(note)
    if args.json:
        write_file(
            args.json,
            json.dumps(
                {
                    "scenario": scenario.name,
                    "set": set_text,
                    "designs": {n: c.json() for n, c in certificates.items()},
                },
                indent=2,
            ),
        )
        print(f"wrote {args.json}")
    return 0
