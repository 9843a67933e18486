"""The closed-loop row's numbers, from its interleaved rounds.

Every ratio of wall times is the median of the rounds' ratios, each
computed within its round (:mod:`blf_drake.bench.slices`); every time is
the median of the rounds' times; steps and derivative evaluations are the
warm-up's, a run in one piece (the runs are deterministic: every round's
are the same), the cost per evaluation the rounds' own (their runs cut in
slices, each boundary possibly ending one error-controlled step early).
"""

from __future__ import annotations

from blf_drake.bench.rounds import (
    cpu_share,
    headline_keys,
    median_of,
    ratio_keys,
    ratio_summary,
    rounds_record,
)

CASES = ("this", "drake_idc", "python_floor", "plant_only")


def compare_rounds(
    entries: list[dict], duration: float, warm: dict[str, dict] | None = None
) -> dict:
    """The row's times, ratios (median, spread, every round's) and counts
    (``warm``: the warm-up's results, a run in one piece; without it the
    last round's)."""
    wall = {case: median_of(entries, case) for case in CASES}
    row: dict = {f"wall_s_{case}": wall[case] for case in CASES}
    row.update({f"cpu_s_{case}": median_of(entries, case, "cpu_s") for case in CASES})
    row.update(_ratios(entries))
    row["cpu_share"] = cpu_share(entries)
    row["realtime_factor"] = duration / wall["this"]
    row["realtime_factor_drake_idc"] = duration / wall["drake_idc"]
    last = entries[-1]["results"]
    whole = warm or last
    for case in CASES:
        row[f"steps_{case}"] = whole[case]["steps"]
        row[f"derivative_evaluations_{case}"] = whole[case]["derivative_evaluations"]
        row[f"slice_steps_added_{case}"] = last[case]["steps"] - whole[case]["steps"]
        evaluations = last[case]["derivative_evaluations"]
        row[f"us_per_derivative_{case}"] = wall[case] / evaluations * 1e6
    row.update(_per_evaluation(row, last))
    row["rounds"] = rounds_record(entries)
    return row


def _ratios(entries: list[dict]) -> dict:
    row = headline_keys(entries, "ratio_to_drake_idc", "this", "drake_idc")
    for name, numerator, denominator in (
        ("ratio_to_plant_only", "this", "plant_only"),
        ("ratio_to_python_floor", "this", "python_floor"),
        ("python_floor_ratio_to_drake_idc", "python_floor", "drake_idc"),
    ):
        row.update(ratio_keys(name, ratio_summary(entries, numerator, denominator)))
    return row


def _per_evaluation(row: dict, timed: dict) -> dict:
    """(a)/(b) = (evaluations a / evaluations b) x (cost a / cost b): the
    cost ratio per evaluation is the median ratio over the evaluations' of
    the timed runs (``timed``: a round's results)."""

    def evaluations_of(case: str) -> int:
        return timed[case]["derivative_evaluations"]

    evaluations = evaluations_of("this") / evaluations_of("drake_idc")
    floor_evaluations = evaluations_of("this") / evaluations_of("python_floor")
    return {
        # How stiff the closed loop is against Drake's loop on the same path.
        "steps_ratio_to_drake_idc": row["steps_this"] / row["steps_drake_idc"],
        "evaluations_ratio_to_drake_idc": evaluations,
        "cost_per_evaluation_ratio_to_drake_idc": row["ratio_to_drake_idc"]
        / evaluations,
        # The floor's steps may differ under error control (it does not
        # track): per evaluation is the comparison that holds whatever the
        # steps.
        "cost_per_evaluation_ratio_to_python_floor": row["ratio_to_python_floor"]
        / floor_evaluations,
        "us_per_derivative_above_python_floor": row["us_per_derivative_this"]
        - row["us_per_derivative_python_floor"],
    }
