"""The bench's text report: the JSON report's tables as fixed-width text."""

from __future__ import annotations

from blf_drake.bench.costs import TABLE_SECONDS, growth_exponent


def _cell(row: dict, key: str, fmt: str) -> str:
    value = row[key]
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, list | tuple):  # a spread: [min, max]
        return "–".join(format(v, fmt) for v in value)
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


#: A row whose runs had less CPU than this share of their wall time ran
#: on a busy machine (alone on a core: about 1).
BUSY_CPU_SHARE = 0.9

CLOSED_LOOP_COLUMNS = [
    ("arm", "arm", "s"),
    ("integrator", "integrator", "s"),
    ("valid", "valid", ""),
    ("wall_s_this", "(a) s", ".3f"),
    ("wall_s_drake_idc", "(b) s", ".3f"),
    ("wall_s_plant_only", "(c) s", ".3f"),
    ("ratio_to_drake_idc", "(a)/(b)", ".2f"),
    ("ratio_spread", "spread", ".2f"),
    ("cpu_ratio_to_drake_idc", "cpu a/b", ".2f"),
    ("repetitions", "rounds", "d"),
    ("cpu_share", "cpu/wall", ".2f"),
    ("ratio_to_plant_only", "(a)/(c)", ".2f"),
    ("ratio_to_python_floor", "(a)/(d)", ".2f"),
    ("python_floor_ratio_to_drake_idc", "(d)/(b)", ".2f"),
    ("steps_this", "steps a", "d"),
    ("steps_drake_idc", "steps b", "d"),
    ("steps_plant_only", "steps c", "d"),
    ("steps_ratio_to_drake_idc", "steps a/b", ".2f"),
    ("derivative_evaluations_this", "derivs a", "d"),
    ("derivative_evaluations_drake_idc", "derivs b", "d"),
    ("us_per_derivative_this", "µs/deriv a", ".1f"),
    ("us_per_derivative_drake_idc", "µs/deriv b", ".1f"),
    ("us_per_derivative_python_floor", "µs/deriv d", ".1f"),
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
        "ratio_spread",
        "cpu_ratio_to_drake_idc",
        "ratio_to_plant_only",
        "ratio_to_python_floor",
        "us_per_derivative_this",
        "cost_per_evaluation_ratio_to_drake_idc",
        "realtime_factor",
    }
)


def _closed_loop_notes(rows: list[dict]) -> list[str]:
    notes = [
        "Times: medians over the rounds, each round's runs cut in "
        f"{rows[0].get('slices', 1) if rows else 1} slices taken in turn; "
        "(a)/(b) and every ratio: the median "
        "of the rounds' ratios, spread [min–max]; cpu a/b: the same of CPU "
        "times; cpu/wall: CPU over wall time (1 alone on a core).",
        "(a)/(b) = derivs a/b × µs a/b.",
    ]
    busy = [
        f"{row['arm']} {row['integrator']}"
        for row in rows
        if row["cpu_share"] < BUSY_CPU_SHARE
    ]
    if busy:
        notes.append(
            f"cpu/wall < {BUSY_CPU_SHARE:g} (the machine took the core away; "
            f"the wall ratios are noisier than cpu a/b): {', '.join(busy)}."
        )
    notes += [
        f"{row['arm']}, {row['integrator']}: not a valid timing, run (a) "
        f"{row['invalid_reason']}."
        for row in rows
        if not row["valid"]
    ]
    return notes


#: How each target reads in the text report.
_TARGET_TEXT = {
    "steps_ratio_to_drake_idc": "steps a/b = {value:.2f} (≤ {limit:g})",
    "stable": "stable, |e|/Δ end = {value:.3f} (< 1)",
    "ratio_to_drake_idc": "(a)/(b) = {value:.2f} (≤ {limit:g})",
    "online_regressor": "online regressor {value:.2f} x inverse dynamics (≤ {limit:g})",
    "analysis_ratio_to_state_only": (
        "run with its analysis {value:.2f} x state only (≤ {limit:g})"
    ),
    "sweep_speedup": "sweep {value:.2f} x the runs per second of 1 (≥ {limit:g})",
    "sweep_overhead": (
        "a sweep run's overhead {value:.1%} of its wall time (≤ {limit:.0%})"
    ),
    "hardware_latency_p99": "latency p99 {value:.3g} s (≤ {limit:g})",
    "hardware_missed_fraction": "missed {value:.3%} of the ticks (≤ {limit:.1%})",
}


def _target_lines(targets: list[dict]) -> list[str]:
    lines = []
    for t in targets:
        text = _TARGET_TEXT.get(t["target"], t["target"] + " {value} (limit {limit})")
        if t["value"] is None:  # e.g. a hardware run without a tick
            what = f"{t['target']}: not measured"
        else:
            what = text.format(value=t["value"], limit=t["limit"])
        state = "reached" if t["reached"] else "NOT reached"
        spread = t.get("spread")
        if spread is not None:
            every = "in every round" if t["reached_in_every_round"] else "not in all"
            state += f" (rounds {spread[0]:.3g}–{spread[1]:.3g}: {every})"
        where = ", ".join(x for x in (t["arm"], t["integrator"]) if x)
        lines.append(f"  {where}: {what}: {state}")
    return lines


def format_report(report: dict) -> str:
    parts = [
        "closed loop (wall s; (a) this controller with the Yd table, "
        "(b) Drake InverseDynamicsController, (c) plant alone, (d) Python floor)",
        _format(report["closed_loop"], CLOSED_LOOP_COLUMNS, CLOSED_LOOP_TIMINGS),
        *_closed_loop_notes(report["closed_loop"]),
        "",
        "targets",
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
    parts += [
        "",
        "analysis (wall s; a run with every analysis output against the same "
        "simulation logging only the state and θ̂)",
        _format(
            report["analysis"],
            [
                ("arm", "arm", "s"),
                ("samples", "samples", "d"),
                ("wall_s_state_only", "state only", ".3f"),
                ("wall_s_simulate", "simulate", ".3f"),
                ("wall_s_lyapunov_batched", "e,r,Ke,V,V̇", ".3f"),
                ("wall_s_report", "report", ".3f"),
                ("ratio_to_state_only", "ratio", ".2f"),
                ("ratio_spread", "spread", ".2f"),
                ("cpu_ratio_to_state_only", "cpu ratio", ".2f"),
                ("repetitions", "rounds", "d"),
                ("ports_ratio_to_state_only", "ports logged", ".2f"),
            ],
        ),
    ]
    if report.get("sweep_overhead"):
        parts += ["", *_overhead_lines(report["sweep_overhead"])]
    if report.get("sweep_scaling"):
        first = report["sweep_scaling"][0]
        parts += [
            "",
            f"sweep (python -m blf_drake sweep {first['scenario']} --runs "
            f"{first['runs']} --designs {' '.join(first['designs'])} --duration "
            f"{first['duration_s']:g}; wall s, start-up included; medians of "
            f"{first['repetitions']} interleaved rounds)",
            _format(
                report["sweep_scaling"],
                [
                    ("workers", "workers", "d"),
                    ("runs", "runs", "d"),
                    ("wall_s", "wall s", ".2f"),
                    ("runs_per_second", "runs/s", ".3f"),
                    ("speedup", "speedup", ".2f"),
                    ("speedup_spread", "spread", ".2f"),
                    ("repetitions", "rounds", "d"),
                    ("same_records", "same records", "s"),
                ],
            ),
        ]
    if report.get("hardware") and not any(r["multicast"] for r in report["hardware"]):
        parts += ["", "hardware loop: skipped (no multicast route for udpm://)"]
    elif report.get("hardware"):
        parts += [
            "",
            "hardware loop (python -m blf_drake hardware against sim-robot "
            "--realtime over udpm://; ms)",
            _format(
                [_in_ms(row) for row in report["hardware"] if row["multicast"]],
                [
                    ("arm", "arm", "s"),
                    ("ticks", "ticks", "d"),
                    ("latency_p50", "latency p50", ".3f"),
                    ("latency_p99", "p99", ".3f"),
                    ("latency_max", "max", ".3f"),
                    ("period_p99", "period p99", ".3f"),
                    ("missed", "missed", "d"),
                    ("longest_missed_streak", "streak", "d"),
                    ("status", "status", "s"),
                ],
            ),
        ]
    if "scaling" in report:
        parts += ["", *_scaling_lines(report["scaling"])]
    return "\n".join(parts)


def _overhead_lines(rows: list[dict]) -> list[str]:
    first = rows[0]
    return [
        f"one sweep run ({first['scenario']} {first['design']}, "
        f"{first['duration_s']:g} s; wall s, medians of {first['runs']} runs "
        "after a warm-up; overhead: all but the simulation)",
        _format(
            rows,
            [
                ("wall_s_prepare", "prepare", ".3f"),
                ("wall_s_build_loop", "loop", ".3f"),
                ("wall_s_simulator", "simulator", ".3f"),
                ("wall_s_simulate", "simulate", ".3f"),
                ("wall_s_analysis", "analysis", ".3f"),
                ("wall_s_premises", "premises", ".3f"),
                ("wall_s_write", "write", ".4f"),
                ("wall_s_transfer", "transfer", ".4f"),
                ("wall_s_run", "run", ".3f"),
                ("overhead_fraction", "overhead", ".3f"),
                ("overhead_fraction_spread", "spread", ".3f"),
                ("wall_s_prepare_once", "prepare once", ".3f"),
            ],
        ),
        f"1,000 runs on 2 workers: {_projection(first)}",
    ]


def _projection(row: dict) -> str:
    ideal = row["projected_s_1000_runs_2_workers"] / 60
    text = f"{ideal:.1f} min at twice one worker's rate"
    measured = row.get("projected_s_1000_runs_2_workers_measured")
    if measured is not None:
        text += f", {measured / 60:.1f} min at the speedup measured"
    return text + " (projected from one run's time)"


def _scaling_lines(rows: list[dict]) -> list[str]:
    keys = (
        "controller_eval_us",
        "table_lookup_us",
        "online_base_us",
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
                ("online_base_us", "online", ".1f"),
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


def _in_ms(row: dict) -> dict:
    keys = ("latency_p50", "latency_p99", "latency_max", "period_p99")
    nan = float("nan")  # a run stopped before its first tick has no times
    return row | {k: nan if row.get(k) is None else row[k] * 1e3 for k in keys}
