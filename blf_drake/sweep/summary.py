"""A sweep's records summed up per design, split by whether the theorem's
conditions held on the run (the report's ``theorem_conditions_hold``).

The paper's claim is that a barrier design (log, tan) never leaves
|e_i| < Δ_i in a run whose conditions hold; :func:`claim_lines` says, with
counts, whether the sweep kept it, and which premises failed in the other
runs (the report's ``premises``). Given Δ, it also counts the runs whose
bound certified by V(0) reached the barrier gain's cap: there the
certificate keeps no |e_i| from Δ_i in double precision (the paper
scenario's log, k = 0.01, in every run).
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Iterable

import numpy as np

from blf_drake.analysis.metrics import CAP_NOTE, VDOT_SLACK, joints_at_cap
from blf_drake.analysis.premises import PREMISE_WORDS


def worst_ratio(report: dict) -> float:
    """A run's worst max_i |e_i|/Δ_i (over the joints), and at least 1 if it
    left the bound (``violated``): the monitor checks |e_i| < Δ_i at every
    step, the log only every millisecond, so a run stopped at the barrier
    between two samples logged less than 1."""
    ratio = max(report["max_abs_e_over_delta"])
    return max(ratio, 1.0) if report["violated"] else ratio


@dataclasses.dataclass
class RunGroup:
    """Runs of one design: how many, how many left the bound (and which),
    and the largest max |e_i|/Δ_i (None: no run)."""

    runs: int = 0
    violations: int = 0
    worst: float | None = None
    violating_runs: list[int] = dataclasses.field(default_factory=list)

    def add(self, run: int, report: dict) -> None:
        self.runs += 1
        if report["violated"]:
            self.violations += 1
            self.violating_runs.append(run)
        ratio = worst_ratio(report)
        self.worst = ratio if self.worst is None else max(self.worst, ratio)


@dataclasses.dataclass
class DesignSummary:
    """Per design over a sweep's runs.

    ``failures``: runs that could not be set up or timed out (no report) or
    whose simulation failed (status 'failed'); their reasons are in the
    records. ``violations`` of the ``reported`` runs (those with a report)
    left |e_i| < Δ_i at some time (``violation_rate``: their fraction);
    ``worst_max_abs_e_over_delta`` is the largest max |e_i|/Δ_i over them.
    ``vdot_nonpositive`` of the ``vdot_runs`` reported runs with a V̇ (none
    for a design without a Lyapunov function) had max V̇ ≤ 0. ``held`` and
    ``not_held`` split the reported runs by whether the theorem's conditions
    held (None: a design without the theorem); ``failed_premises`` counts,
    over ``not_held``, the runs on which each premise failed.
    """

    design: str
    runs: int
    failures: int
    reported: int
    violations: int
    violation_rate: float | None
    worst_max_abs_e_over_delta: float | None
    vdot_runs: int
    vdot_nonpositive: int
    vdot_nonpositive_fraction: float | None
    held: RunGroup | None
    not_held: RunGroup | None
    failed_premises: dict[str, int]
    #: Reported runs whose certified bound reached the gain's cap,
    #: (1 − 1e-6) Δ_i, for some joint (None: Δ not given, or no bound).
    certified_at_cap: int | None = None
    #: Against the a-priori bound of the scenario's uncertainty: set (None:
    #: no such bound, or Δ not given): the runs that have it, those whose
    #: max |e_i| went past it (all; with the conditions holding), and the
    #: largest max |e_i| / a-priori bound_i.
    a_priori_runs: int | None = None
    a_priori_exceeded: int | None = None
    a_priori_exceeded_held: int | None = None
    a_priori_worst: float | None = None


def summarize(
    records: list[dict], designs: Iterable[str], Delta=None
) -> list[DesignSummary]:
    """One :class:`DesignSummary` per design, in the order of ``designs``;
    with the bound ``Delta`` (Δ_i), also ``certified_at_cap``."""
    summaries = []
    for name in designs:
        mine = [r for r in records if r["design"] == name]
        reported = [r for r in mine if "report" in r]
        reports = [r["report"] for r in reported]
        everything, held, not_held = RunGroup(), RunGroup(), RunGroup()
        premises: collections.Counter = collections.Counter()
        checked = False
        for record in reported:
            report = record["report"]
            everything.add(record["run"], report)
            conditions = report.get("theorem_conditions_hold")
            checked |= conditions is not None
            if conditions is True:
                held.add(record["run"], report)
            elif conditions is False:
                not_held.add(record["run"], report)
                for premise, p in (report.get("premises") or {}).items():
                    premises[premise] += p.get("holds") is False
        vdots = [r["max_Vdot"] for r in reports if r["max_Vdot"] is not None]
        nonpositive = sum(v <= VDOT_SLACK for v in vdots)
        at_cap = None if Delta is None else [joints_at_cap(r, Delta) for r in reports]
        a_priori = _against_a_priori(reports, Delta)
        summaries.append(
            DesignSummary(
                design=name,
                runs=len(mine),
                failures=len(mine)
                - len(reports)
                + sum(r["status"] == "failed" for r in reports),
                reported=len(reports),
                violations=everything.violations,
                violation_rate=everything.violations / len(reports)
                if reports
                else None,
                worst_max_abs_e_over_delta=everything.worst,
                vdot_runs=len(vdots),
                vdot_nonpositive=nonpositive,
                vdot_nonpositive_fraction=nonpositive / len(vdots) if vdots else None,
                held=held if checked else None,
                not_held=not_held if checked else None,
                failed_premises={k: v for k, v in premises.items() if v},
                certified_at_cap=None
                if at_cap is None or all(x is None for x in at_cap)
                else sum(bool(x) for x in at_cap),
                **a_priori,
            )
        )
    return summaries


def _against_a_priori(reports: list[dict], Delta) -> dict:
    """The a-priori fields of :class:`DesignSummary` over ``reports``."""
    mine = [r for r in reports if r.get("a_priori_e_bound") is not None]
    if Delta is None or not mine:
        return {}
    Delta = np.asarray(Delta, dtype=float)
    ratios = [
        float(
            np.max(
                np.asarray(r["max_abs_e_over_delta"]) * Delta
                / np.asarray(r["a_priori_e_bound"])
            )
        )
        for r in mine
    ]
    past = [ratio > 1.0 or r["violated"] for ratio, r in zip(ratios, mine, strict=True)]
    held = [r.get("theorem_conditions_hold") is True for r in mine]
    return {
        "a_priori_runs": len(mine),
        "a_priori_exceeded": sum(past),
        "a_priori_exceeded_held": sum(p and h for p, h in zip(past, held, strict=True)),
        "a_priori_worst": max(ratios),
    }


def claim_lines(summaries: list[DesignSummary], barriers: Iterable[str]) -> list[str]:
    """The paper's claim on this sweep, and why conditions did not hold.

    ``barriers``: the designs the claim is about (log, tan).
    """
    lines = []
    mine = [s for s in summaries if s.design in set(barriers) and s.held]
    if mine:
        names = " and ".join(s.design for s in mine)
        verb = "never leave" if len(mine) > 1 else "never leaves"
        lines.append(
            f"paper's claim: {names} {verb} the bound in a run whose conditions hold"
        )
        broken = [s for s in mine if s.held.violations]
        if not any(s.held.runs for s in mine):
            verdict = "not tested (no run had its conditions hold)"
        else:
            verdict = "NOT KEPT" if broken else "kept"
        counts = ", ".join(
            f"{s.design} {s.held.violations} of {s.held.runs}" for s in mine
        )
        lines.append(
            f"  {verdict}: runs that left it, of those whose conditions held: {counts}"
        )
        for s in broken:
            runs = ", ".join(map(str, s.held.violating_runs[:10]))
            more = " …" if len(s.held.violating_runs) > 10 else ""
            lines.append(
                f"  {s.design} left it with its conditions holding: runs {runs}{more}"
            )
        for s in mine:
            if s.certified_at_cap:
                lines += [
                    f"  {s.design}: in {s.certified_at_cap} of {s.reported} runs "
                    "V(0) certified no bound short of the gain's cap, (1 − 1e-6) Δ_i:",
                    f"    there {CAP_NOTE}",
                ]
    for s in summaries:
        if s.a_priori_runs:
            lines.append(
                f"a-priori bound (the uncertainty: set, before any run): {s.design} "
                f"went past it in {s.a_priori_exceeded} of {s.a_priori_runs} runs "
                f"({s.a_priori_exceeded_held} with its conditions holding); largest "
                f"max |e_i| / bound_i {s.a_priori_worst:.4g}"
            )
    for s in summaries:
        if s.not_held is None or not s.not_held.runs:
            continue
        why = ", ".join(
            f"{PREMISE_WORDS.get(name, name)} {count}"
            for name, count in sorted(s.failed_premises.items(), key=lambda kv: -kv[1])
        )
        lines.append(
            f"{s.design}: conditions did not hold in {s.not_held.runs} of "
            f"{s.held.runs + s.not_held.runs} runs (failed: {why or 'see the records'})"
        )
    return lines


def ratio_text(value: float | None, digits: int = 4) -> str:
    """``value`` to ``digits`` significant digits, or as many more as a value
    below 1 takes not to show as 1 (0.9999987 is ``0.999999``, not ``1``)."""
    if value is None:
        return "-"
    text = f"{value:.{digits}g}"
    while value < 1.0 <= float(text) and digits < 17:
        digits += 1
        text = f"{value:.{digits}g}"
    return text


def count_text(count: int, total: int) -> str:
    """``count (share)``; the share is never 0 % for a count above zero nor
    100 % for one below ``total``."""
    if total == 0:
        return "-"
    share = f"{count / total:.0%}"
    if count and share == "0%":
        share = "<1%"
    elif count < total and share == "100%":
        share = ">99%"
    return f"{count} ({share})"


def mean_scale(record: dict) -> float | None:
    """The mean of a run's drawn true-parameter scales (None: none drawn)."""
    scales = record.get("draws", {}).get("true_theta_scale")
    return float(np.mean(scales)) if scales else None
