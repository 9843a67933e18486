"""Benchmarks: ``python -m blf_drake.bench [--json OUT.json] [--quick] [--scaling]``.

Everything runs in one process and is reported side by side, as ratios:
absolute times on a shared machine mean little, ratios measured in the same
rounds do. Each case is repeated (median); ``--quick`` makes one repetition
of a short horizon (for the test suite).

The arms and their gains are the shipped scenarios' (:data:`BENCH_SCENARIOS`),
read with :func:`~blf_drake.scenario.load_scenario`: the bench times the
loops the scenarios run.

- ``closed_loop`` (:mod:`blf_drake.bench_loops`): 10 s of each arm, under
  error-controlled RK3 (accuracy 1e-6) and fixed-step RK2 at 1 kHz, driven
  by (a) this project's controller, (b) Drake's C++
  ``InverseDynamicsController`` on an exact model, (c) the plant alone. The
  headlines are ``ratio_to_drake_idc`` = wall time (a) / (b) and
  ``steps_ratio_to_drake_idc`` = integrator steps (a) / (b); ``valid`` is
  false when run (a) ended past the barrier (|e|/Δ ≥ 1) or not finite: its
  wall time is then that of a diverged run, not a timing.
- ``regressor``, ``yd_table``, ``scaling`` (``--scaling``)
  (:mod:`blf_drake.bench_costs`): µs per regressor sample and per table
  lookup against one inverse dynamics; the table's build time; the cost of
  one controller evaluation on random arms of 2 to 14 joints.
- ``targets``: whether the closed loops on the 7-dof arms meet
  :data:`STEPS_RATIO_TARGET` under RK3 and stay inside the barrier under
  RK2 at 1 kHz.

The JSON keys listed in :data:`CONTRACT` are a contract; extra keys may be
added.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from blf_drake.bench_costs import (
    TABLE_SECONDS,
    bench_regressor,
    bench_scaling,
    bench_yd_table,
    growth_exponent,
    random_revolute_arm,
)
from blf_drake.bench_loops import (
    DESIGN,
    INTEGRATORS,
    bench_closed_loop,
    make_drake_idc_loop,
    make_plant_only,
    simulate_once,
    timing_validity,
)
from blf_drake.limits import check_trajectory_limits
from blf_drake.scenario import PreparedScenario, load_scenario, prepare

__all__ = [
    "BENCH_SCENARIOS",
    "CONTRACT",
    "DESIGN",
    "INTEGRATORS",
    "bench_scenarios",
    "check_targets",
    "format_report",
    "main",
    "make_drake_idc_loop",
    "make_plant_only",
    "random_revolute_arm",
    "run",
    "simulate_once",
    "timing_validity",
]

#: Keys every JSON report has (per section, per row).
CONTRACT = {
    "closed_loop": (
        "arm",
        "integrator",
        "wall_s_this",
        "wall_s_drake_idc",
        "wall_s_plant_only",
        "ratio_to_drake_idc",
        "steps_this",
        "steps_drake_idc",
        "steps_ratio_to_drake_idc",
        "realtime_factor",
        "final_error_over_delta",
        "valid",
    ),
    "regressor": ("arm", "variant", "us_per_sample", "ratio_to_inverse_dynamics"),
    "yd_table": ("arm", "seconds"),
    "targets": ("target", "arm", "integrator", "value", "limit", "reached"),
}

#: Bench arm (the rows' ``arm``) → shipped scenario whose gains it runs.
BENCH_SCENARIOS = {
    "two_link_direct_drive": "paper",
    "iiwa14": "iiwa14",
    "panda": "panda",
}
CLOSED_LOOP_SECONDS = 10.0
#: Targets on the 7-dof arms: (a) takes at most this many times the steps
#: of (b) under RK3, and stays inside the barrier under RK2 at 1 kHz.
TARGET_ARMS = ("iiwa14", "panda")
STEPS_RATIO_TARGET = 2.0


def bench_scenarios(
    duration: float = CLOSED_LOOP_SECONDS,
) -> dict[str, PreparedScenario]:
    """The bench's arms, each with its shipped scenario prepared.

    The scenarios are checked over their own duration; the bench runs
    ``duration``, so their trajectories are checked again over it.
    """
    scenarios = {}
    for arm, name in BENCH_SCENARIOS.items():
        prepared = prepare(load_scenario(name))
        if prepared.scenario.arm != arm:
            raise ValueError(f"scenario '{name}' runs arm '{prepared.scenario.arm}'")
        check_trajectory_limits(prepared.plant, prepared.trajectory, duration)
        scenarios[arm] = prepared
    return scenarios


def check_targets(closed_loop: list[dict]) -> list[dict]:
    """The targets on the 7-dof arms, each with its measured value.

    Under RK3: steps a/b ≤ :data:`STEPS_RATIO_TARGET` (and a valid run);
    under RK2 at 1 kHz: "stable", the run ends inside the barrier.
    """
    targets = []
    for row in closed_loop:
        if row["arm"] not in TARGET_ARMS:
            continue
        rk3 = row["integrator"] == "rk3_error_control_1e-6"
        value = row["steps_ratio_to_drake_idc" if rk3 else "final_error_over_delta"]
        limit = STEPS_RATIO_TARGET if rk3 else 1.0
        targets.append(
            {
                "target": "steps_ratio_to_drake_idc" if rk3 else "stable",
                "arm": row["arm"],
                "integrator": row["integrator"],
                "value": value,
                "limit": limit,
                "reached": bool(row["valid"] and (value <= limit or not rk3)),
            }
        )
    return targets


# ------------------------------------------------------------------ report


def _cell(row: dict, key: str, fmt: str) -> str:
    value = row[key]
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return format(value, fmt)


def _format(
    rows: list[dict],
    columns: list[tuple[str, str, str]],
    timings: frozenset[str] = frozenset(),
) -> str:
    """A fixed-width table of (key, header, format) columns.

    In a row that is not a valid timing (``valid`` false) the columns
    named in ``timings`` print "invalid" instead of a number.
    """
    cells = [[header for _, header, _ in columns]]
    for row in rows:
        invalid = not row.get("valid", True)
        cells.append(
            [
                "invalid" if invalid and key in timings else _cell(row, key, fmt)
                for key, _, fmt in columns
            ]
        )
    widths = [max(len(row[i]) for row in cells) for i in range(len(columns))]
    lines = [
        "  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells
    ]
    return "\n".join(lines)


CLOSED_LOOP_COLUMNS = [
    ("arm", "arm", "s"),
    ("integrator", "integrator", "s"),
    ("valid", "valid", ""),
    ("wall_s_this", "(a) s", ".3f"),
    ("wall_s_drake_idc", "(b) s", ".3f"),
    ("wall_s_plant_only", "(c) s", ".3f"),
    ("ratio_to_drake_idc", "(a)/(b)", ".2f"),
    ("ratio_to_plant_only", "(a)/(c)", ".2f"),
    ("steps_this", "steps a", "d"),
    ("steps_drake_idc", "steps b", "d"),
    ("steps_plant_only", "steps c", "d"),
    ("steps_ratio_to_drake_idc", "steps a/b", ".2f"),
    ("derivative_evaluations_this", "derivs a", "d"),
    ("derivative_evaluations_drake_idc", "derivs b", "d"),
    ("us_per_derivative_this", "µs/deriv a", ".1f"),
    ("us_per_derivative_drake_idc", "µs/deriv b", ".1f"),
    ("evaluations_ratio_to_drake_idc", "derivs a/b", ".2f"),
    ("cost_per_evaluation_ratio_to_drake_idc", "µs a/b", ".2f"),
    ("realtime_factor", "RT (a)", ".2f"),
    ("final_error_over_delta", "|e|/Δ end", ".3f"),
]
#: What run (a)'s wall time gives: not printed when (a) diverged.
CLOSED_LOOP_TIMINGS = frozenset(
    {
        "wall_s_this",
        "ratio_to_drake_idc",
        "ratio_to_plant_only",
        "us_per_derivative_this",
        "cost_per_evaluation_ratio_to_drake_idc",
        "realtime_factor",
    }
)


def _closed_loop_notes(rows: list[dict]) -> list[str]:
    notes = ["(a)/(b) = derivs a/b × µs a/b."]
    notes += [
        f"{row['arm']}, {row['integrator']}: not a valid timing, run (a) "
        f"{row['invalid_reason']}."
        for row in rows
        if not row["valid"]
    ]
    return notes


def _target_lines(targets: list[dict]) -> list[str]:
    lines = []
    for t in targets:
        what = (
            f"steps a/b = {t['value']:.2f} (≤ {t['limit']:g})"
            if t["target"] == "steps_ratio_to_drake_idc"
            else f"stable, |e|/Δ end = {t['value']:.3f} (< 1)"
        )
        state = "reached" if t["reached"] else "NOT reached"
        lines.append(f"  {t['arm']}, {t['integrator']}: {what}: {state}")
    return lines


def format_report(report: dict) -> str:
    parts = [
        "closed loop (wall s; (a) this controller with the Yd table, "
        "(b) Drake InverseDynamicsController, (c) plant alone)",
        _format(report["closed_loop"], CLOSED_LOOP_COLUMNS, CLOSED_LOOP_TIMINGS),
        *_closed_loop_notes(report["closed_loop"]),
        "",
        "targets (7-dof arms)",
        *_target_lines(report["targets"]),
        "",
        "regressor (µs per sample, ratio to one inverse dynamics)",
        _format(
            report["regressor"],
            [
                ("arm", "arm", "s"),
                ("variant", "variant", "s"),
                ("p", "p", "d"),
                ("us_per_sample", "µs", ".2f"),
                ("ratio_to_inverse_dynamics", "ratio", ".2f"),
            ],
        ),
        "",
        f"Yd table ({TABLE_SECONDS:g} s at 1 ms)",
        _format(
            report["yd_table"],
            [
                ("arm", "arm", "s"),
                ("regressor", "regressor", "s"),
                ("samples", "samples", "d"),
                ("seconds", "build s", ".3f"),
                ("megabytes", "MB", ".1f"),
            ],
        ),
    ]
    if "scaling" in report:
        parts += ["", *_scaling_lines(report["scaling"])]
    return "\n".join(parts)


def _scaling_lines(rows: list[dict]) -> list[str]:
    keys = (
        "controller_eval_us",
        "table_lookup_us",
        "autodiff_base_us",
        "batched_base_us",
        "inverse_dynamics_us",
    )
    return [
        "scaling (random revolute arms; µs per evaluation)",
        _format(
            rows,
            [
                ("n", "n", "d"),
                ("p", "p", "d"),
                ("controller_eval_us", "controller", ".1f"),
                ("table_lookup_us", "table", ".2f"),
                ("autodiff_base_us", "autodiff", ".1f"),
                ("batched_base_us", "batched", ".2f"),
                ("inverse_dynamics_us", "inv. dyn.", ".2f"),
                ("controller_over_inverse_dynamics", "ctrl/ID", ".2f"),
            ],
        ),
        "growth, cost ∝ n^c fitted over n: "
        + ", ".join(
            f"{key.removesuffix('_us')} c = {growth_exponent(rows, key):.2f}"
            for key in keys
        ),
    ]


def run(quick: bool = False, scaling: bool = False) -> dict:
    """Runs the bench; returns the report (the JSON content)."""
    repetitions = 1 if quick else 3
    duration = 0.2 if quick else CLOSED_LOOP_SECONDS
    scenarios = bench_scenarios(duration)
    yd_rows, tables = bench_yd_table(scenarios, repetitions)
    closed_loop = bench_closed_loop(scenarios, tables, duration, repetitions)
    report = {
        "quick": quick,
        "closed_loop": closed_loop,
        "targets": check_targets(closed_loop),
        "regressor": bench_regressor(
            scenarios, tables, 50 if quick else 1000, repetitions
        ),
        "yd_table": yd_rows,
    }
    if scaling:
        report["scaling"] = bench_scaling(50 if quick else 1000, repetitions)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m blf_drake.bench", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--json", type=Path, help="write the report as JSON here")
    parser.add_argument(
        "--quick", action="store_true", help="one repetition, short horizon"
    )
    parser.add_argument(
        "--scaling", action="store_true", help="also random arms of 2 to 14 joints"
    )
    args = parser.parse_args(argv)
    report = run(quick=args.quick, scaling=args.scaling)
    print(format_report(report))
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
