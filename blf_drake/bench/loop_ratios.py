"""The closed-loop row's numbers, from its interleaved rounds.

Every ratio of wall times is the median of the rounds' ratios, each
computed within its round (:mod:`blf_drake.bench.rounds`); every time is
the median of the rounds' times; steps and derivative evaluations are the
last round's (the same in every round: the runs are deterministic).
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


def compare_rounds(entries: list[dict], duration: float) -> dict:
    """The row's times, ratios (median, spread, every round's) and counts."""
    wall = {case: median_of(entries, case) for case in CASES}
    row: dict = {f"wall_s_{case}": wall[case] for case in CASES}
    row.update({f"cpu_s_{case}": median_of(entries, case, "cpu_s") for case in CASES})
    row.update(_ratios(entries))
    row["cpu_share"] = cpu_share(entries)
    row["realtime_factor"] = duration / wall["this"]
    row["realtime_factor_drake_idc"] = duration / wall["drake_idc"]
    last = entries[-1]["results"]
    for case in CASES:
        row[f"steps_{case}"] = last[case]["steps"]
        evaluations = last[case]["derivative_evaluations"]
        row[f"derivative_evaluations_{case}"] = evaluations
        row[f"us_per_derivative_{case}"] = wall[case] / evaluations * 1e6
    row.update(_per_evaluation(row))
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


def _per_evaluation(row: dict) -> dict:
    """(a)/(b) = (evaluations a / evaluations b) x (cost a / cost b): the
    cost ratio per evaluation is the median ratio over the evaluations'."""
    evaluations = (
        row["derivative_evaluations_this"] / row["derivative_evaluations_drake_idc"]
    )
    floor_evaluations = (
        row["derivative_evaluations_this"] / row["derivative_evaluations_python_floor"]
    )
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
