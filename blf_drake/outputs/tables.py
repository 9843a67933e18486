"""The command line's tables: the comparison of a scenario's designs (one
row per design, the worst joint per metric, within 100 columns for a 7-dof
arm; the per-joint detail is in the JSON), the sample-period search and the
sweep summary. Cells are padded by their width on a terminal (a combining
dot, as in V̇, takes none)."""

from __future__ import annotations

import unicodedata
from collections.abc import Sequence

from blf_drake.analysis.metrics import CAP_NOTE, joints_at_cap
from blf_drake.analysis.premises import PREMISE_WORDS
from blf_drake.model.limits import joint_units
from blf_drake.scenario import PreparedScenario


def _worst(
    values: Sequence[float | None], digits: str, units: Sequence[str] | None = None
) -> str:
    """The largest entry and its joint, e.g. ``0.825 j2`` ('-': none), with
    its joint's unit if ``units`` are given (``0.0058 m j3``)."""
    indexed = [(x, i) for i, x in enumerate(values or []) if x is not None]
    if not indexed:
        return "-"
    value, i = max(indexed, key=lambda pair: pair[0])  # the first joint of a tie
    unit = f" {units[i]}" if units else ""
    return f"{value:{digits}}{unit} j{i + 1}"


def _scalar(value, digits: str = ".4g") -> str:
    return "-" if value is None else f"{value:{digits}}"


def _effort_cell(report: dict) -> str:
    """The worst peak |τ_i| / effort limit_i, ``!`` past 1 (``1.25! j4``; the
    report's message names the joints); ``-`` where the model gives none."""
    ratios = report.get("peak_tau_over_effort_limit") or []
    cell = _worst(ratios, ".2f")
    if cell != "-" and max(x for x in ratios if x is not None) > 1.0:
        value, joint = cell.split()
        cell = f"{value}! {joint}"  # a word would widen a 7-dof table past 100
    return cell


def theorem_cell(report: dict) -> str:
    """'holds', or ``no:`` and the premises of the theorem that failed.

    Reads ``premises`` ({name: {"holds", "detail"}}, named in the cell by
    :data:`PREMISE_WORDS`) where the report has them, else
    ``chi_bound_holds`` and ``beta_min``; ``-`` where the theorem was not
    checked (a baseline). A premise not decided on the run (``holds`` None)
    is not listed as failed; where none failed but some were not decided,
    ``undecided:`` and those (the theorem then does not apply:
    ``theorem_conditions_hold`` is false). Where every premise held but the
    run did not keep what the theorem promises (``guarantee_observed``
    false), ``holds; not kept``: a contradiction worth a look.
    """
    premises = report.get("premises")
    undecided = []
    if premises:
        # holds None: not decided on this run (e.g. the solution's accuracy
        # under noise); the failed premises already say why.
        failed = [name for name, p in premises.items() if p.get("holds") is False]
        undecided = [name for name, p in premises.items() if p.get("holds") is None]
    elif report.get("theorem_conditions_hold") is None:
        return "-"
    else:
        beta_min = report.get("beta_min")
        failed = [
            name
            for name, fails in (
                ("chi_bound", report.get("chi_bound_holds") is False),
                ("gain_condition", beta_min is not None and beta_min <= 0),
            )
            if fails
        ]
        if not failed and not report["theorem_conditions_hold"]:
            failed = ["conditions"]
    if failed:
        return "no: " + ", ".join(PREMISE_WORDS.get(name, name) for name in failed)
    if undecided:
        words = ", ".join(PREMISE_WORDS.get(name, name) for name in undecided)
        return "undecided: " + words
    return "holds; not kept" if report.get("guarantee_observed") is False else "holds"


def format_table(
    reports: dict[str, dict], prepared: PreparedScenario | None = None
) -> str:
    """The comparison table: one row per design, the worst joint per metric.

    Each per-joint metric shows its largest entry and that joint (``0.825
    j2``); the JSON report keeps every joint. With ``prepared`` (the
    scenario the reports are of) the certified bound is a fraction of Δ_i
    and the units are the joints' own (m and N on a prismatic joint, in each
    cell where the joints mix them); without it, the certified bound is in
    position units and the units are rad and N·m. The ``theorem`` column is
    :func:`theorem_cell`. Seven joints fit in 100 columns (with at most one
    failed premise named).
    """
    first = next(iter(reports.values()))
    n = len(first["max_abs_e_over_delta"])
    units = joint_units_of(prepared) or [("rad", "N·m")] * n
    delta = None if prepared is None else prepared.Delta

    def unit_of(k: int) -> tuple[str, list[str] | None]:
        """The header's unit where every joint shares it, else one per cell."""
        kinds = {u[k] for u in units}
        if len(kinds) == 1:
            return f"[{kinds.pop()}]", None
        return "", [u[k] for u in units]

    (e_header, e_units), (tau_header, tau_units) = unit_of(0), unit_of(1)

    def certified(r: dict) -> str:
        bound = r["certified_e_bound"]
        if bound is None:
            return "-" if r["gain_condition_holds"] is None else "none"
        if delta is None:
            return _worst(bound, ".4f", [u[0] for u in units])
        return _worst([b / d for b, d in zip(bound, delta, strict=True)], ".4f")

    columns = [
        (("design", ""), lambda name, r: name),
        (("max", "|e|/Δ"), lambda name, r: _worst(r["max_abs_e_over_delta"], ".3f")),
        (("RMS e", e_header), lambda name, r: _worst(r["rms_e"], ".2g", e_units)),
        (
            ("peak |τ|", tau_header),
            lambda name, r: _worst(r["max_abs_tau"], ".2f", tau_units),
        ),
        (("peak τ/", "limit"), lambda name, r: _effort_cell(r)),
        (("max V̇", "[W]"), lambda name, r: _scalar(r["max_Vdot"], ".3g")),
        (
            ("certified", "|e|/Δ ≤" if delta is not None else "|e| ≤"),
            lambda name, r: certified(r),
        ),
        (("theorem", ""), lambda name, r: theorem_cell(r)),
        (("status", ""), lambda name, r: r["status"]),
    ]
    header = [[title[k] for title, _ in columns] for k in (0, 1)]
    rows = [[cell(name, r) for _, cell in columns] for name, r in reports.items()]
    return _format_rows(header, rows)


def certificate_notes(
    reports: dict[str, dict], prepared: PreparedScenario
) -> list[str]:
    """Two lines per design whose certified bound reached the barrier gain's
    cap on some joint (:func:`blf_drake.analysis.metrics.joints_at_cap`): the
    table's "1.0000" there is no margin, not a rounding; and where θ̂(0) is
    identified, V(0)'s parameter term from it against θ̂(0) = 0 and the
    nominal model."""
    lines = []
    for name, report in reports.items():
        joints = joints_at_cap(report, prepared.Delta)
        if joints:
            which = ", ".join(str(i + 1) for i in joints)
            lines += [
                f"{name}: V(0) certified no bound short of the gain's cap, "
                f"(1 − 1e-6) Δ_i (joint{'s' if len(joints) > 1 else ''} {which}):",
                f"  {CAP_NOTE}",
            ]
    terms = next(
        (r["V0_parameter_term"] for r in reports.values() if "V0_parameter_term" in r),
        None,
    )
    if terms is not None and prepared.identified is not None:
        lines.append(
            f"V(0)'s parameter term ½ θ̃ᵀΓ⁻¹θ̃ of the true arm: "
            f"{terms['identified']:.4g} from the identification "
            f"({prepared.identified.path}); θ̂(0) = 0 would give "
            f"{terms['zero']:.4g}, the nominal model {terms['nominal']:.4g}"
        )
    return lines


def display_width(text: str) -> int:
    """Columns ``text`` takes on a terminal: a combining mark (the dot of V̇)
    takes none."""
    return sum(not unicodedata.combining(c) for c in text)


def _format_rows(header: list[list[str]], rows: list[list[str]]) -> str:
    """Left-aligned columns two spaces apart, the header rule under ``header``."""
    cells = [*header, *rows]
    widths = [max(display_width(row[i]) for row in cells) for i in range(len(cells[0]))]
    lines = [
        "  ".join(
            c + " " * (w - display_width(c)) for c, w in zip(row, widths, strict=True)
        )
        for row in cells
    ]
    lines.insert(len(header), "  ".join("-" * w for w in widths))
    return "\n".join(line.rstrip() for line in lines)


def format_period_table(searches) -> str:
    """One row per design: the run without sampling, then the bracket of T."""

    def ms(value):
        return "-" if value is None else f"{value * 1e3:.4g}"

    def failing(s) -> str:
        if not s.holds_continuous or s.smallest_failing is None:
            return "-"
        status = dict(s.trials).get(s.smallest_failing, "")
        return f"{ms(s.smallest_failing)} ({status})"

    header = [
        ["design", "without sampling", "holds at T", "fails at T", "runs"],
        ["", "(T = 0)", "[ms]", "[ms]", ""],
    ]
    rows = [
        [
            s.design,
            s.trials[0][1],
            ms(s.largest_holding),
            failing(s),
            str(len(s.trials)),
        ]
        for s in searches
    ]
    return _format_rows(header, rows)


def format_sweep_table(summaries) -> str:
    """One row per design: runs, failures, runs that left the bound, the worst
    max |e_i|/Δ_i, V̇ ≤ 0; then the same split by whether the theorem's
    conditions held on the run (``held:``, ``not held:``; ``-``: a design
    without the theorem).

    Counts are shown with their share, which never rounds a count above zero
    to 0 % (nor one short of all to 100 %); a ratio below 1 is never shown
    as 1 (:func:`blf_drake.sweep.summary.ratio_text`).
    """
    from blf_drake.sweep.summary import count_text, ratio_text  # (imports us)

    def split(group) -> list[str]:
        if group is None:
            return ["-", "-", "-"]
        return [
            str(group.runs),
            count_text(group.violations, group.runs),
            ratio_text(group.worst),
        ]

    overall = [["design", "runs", "failed", "left the", "worst max", "V̇ ≤ 0"]]
    overall.append(["", "", "", "bound", "|e_i|/Δ_i", ""])
    conditions = [["held:", "", "", "not held:", "", ""]]
    conditions.append(["runs", "left", "worst"] * 2)
    header = [[*a, *b] for a, b in zip(overall, conditions, strict=True)]
    rows = [
        [
            s.design,
            str(s.runs),
            str(s.failures),
            count_text(s.violations, s.reported),
            ratio_text(s.worst_max_abs_e_over_delta),
            count_text(s.vdot_nonpositive, s.vdot_runs),
            *split(s.held),
            *split(s.not_held),
        ]
        for s in summaries
    ]
    return _format_rows(header, rows)


def joint_units_of(prepared: PreparedScenario | None) -> list[tuple[str, str]] | None:
    """(position unit, force unit) per joint of the scenario's arm, if known."""
    if prepared is None or prepared.plant is None:
        return None
    return joint_units(prepared.plant)
