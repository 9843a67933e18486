"""The bench's targets, evaluated from the medians of its rounds.

Each target is ``{"target", "arm", "integrator", "value", "limit",
"reached", "spread", "reached_in_every_round"}``: ``value`` the median
(:mod:`blf_drake.bench.rounds`), ``spread`` the rounds' [min, max] (None
for what is not timed: steps, the end of a run), ``reached_in_every_round``
whether the worst round met it too (None without a spread).
"""

from __future__ import annotations

#: Targets on the 7-dof arms: (a) takes at most this many times the steps
#: of (b) under RK3, and stays inside the barrier under RK2 at 1 kHz.
TARGET_ARMS = ("iiwa14", "panda")
STEPS_RATIO_TARGET = 2.0
#: (a)/(b) on every arm and integrator.
RATIO_TARGET = 1.5
#: The online regressor per sample against one inverse dynamics (7-dof arms).
ONLINE_REGRESSOR_TARGET = 10.0
#: A run with its analysis against the state-only run.
ANALYSIS_TARGET = 1.25
#: ``sweep --workers 2`` against ``--workers 1``, runs per second.
SWEEP_SPEEDUP_TARGET = 1.7


def target(
    name: str,
    where: str,
    integrator: str,
    value: float,
    limit: float,
    reached: bool,
    spread: list[float] | None = None,
    at_least: bool = False,
) -> dict:
    """One target's entry; ``reached`` is the caller's verdict on the median
    (a diverged run fails whatever its value), ``at_least``: the limit is a
    floor, not a ceiling."""
    every = None
    if spread is not None:
        worst = spread[0] if at_least else spread[1]
        every = bool(reached) and (worst >= limit if at_least else worst <= limit)
    return {
        "target": name,
        "arm": where,
        "integrator": integrator,
        "value": value,
        "limit": limit,
        "reached": bool(reached),
        "spread": spread,
        "reached_in_every_round": every,
    }


def check_targets(
    closed_loop: list[dict],
    regressor: list[dict] | None = None,
    analysis_rows: list[dict] | None = None,
    sweep_rows: list[dict] | None = None,
    overhead_rows: list[dict] | None = None,
) -> list[dict]:
    """The targets, each with its measured value (the median) and spread.

    Every closed loop: (a)/(b) ≤ :data:`RATIO_TARGET` (and a valid run). On
    the 7-dof arms, under RK3: steps a/b ≤ :data:`STEPS_RATIO_TARGET` (and a
    valid run); under RK2 at 1 kHz: "stable", the run ends inside the
    barrier; the ``online`` regressor ≤ :data:`ONLINE_REGRESSOR_TARGET`
    inverse dynamics. Every arm's analysis: ≤ :data:`ANALYSIS_TARGET`.
    A sweep on more workers: ≥ :data:`SWEEP_SPEEDUP_TARGET` x the runs per
    second of one (and the same records, none failed). A sweep run: all but
    its simulation ≤ its ``overhead_target`` of its wall time.
    """
    targets = [_steps_target(row) for row in closed_loop if row["arm"] in TARGET_ARMS]
    targets += [
        _ceiling(
            "ratio_to_drake_idc",
            row,
            "ratio_to_drake_idc",
            RATIO_TARGET,
            row["integrator"],
            row["valid"],
        )
        for row in closed_loop
    ]
    targets += [
        _ceiling(
            "online_regressor",
            row,
            "ratio_to_inverse_dynamics",
            ONLINE_REGRESSOR_TARGET,
        )
        for row in regressor or ()
        if row["arm"] in TARGET_ARMS and row["variant"] == "online"
    ]
    targets += [
        _ceiling(
            "analysis_ratio_to_state_only", row, "ratio_to_state_only", ANALYSIS_TARGET
        )
        for row in analysis_rows or ()
    ]
    targets += [_sweep_target(row) for row in (sweep_rows or ())[1:]]
    targets += [_overhead_target(row) for row in overhead_rows or ()]
    return targets


def _ceiling(
    name: str,
    row: dict,
    key: str,
    limit: float,
    integrator: str = "",
    valid: bool = True,
) -> dict:
    """A row's headline ratio ``row[key]`` ≤ ``limit`` (and a valid run)."""
    value = row[key]
    return target(
        name,
        row["arm"],
        integrator,
        value,
        limit,
        valid and value <= limit,
        row.get("ratio_spread"),
    )


def _steps_target(row: dict) -> dict:
    rk3 = row["integrator"] == "rk3_error_control_1e-6"
    value = row["steps_ratio_to_drake_idc" if rk3 else "final_error_over_delta"]
    limit = STEPS_RATIO_TARGET if rk3 else 1.0
    return target(
        "steps_ratio_to_drake_idc" if rk3 else "stable",
        row["arm"],
        row["integrator"],
        value,
        limit,
        row["valid"] and (value <= limit or not rk3),
    )


def _sweep_target(row: dict) -> dict:
    value, limit = row["speedup"], SWEEP_SPEEDUP_TARGET
    reached = value >= limit and row["same_records"] and not row["failed"]
    return target(
        "sweep_speedup",
        f"{row['workers']} workers",
        "",
        value,
        limit,
        reached,
        row.get("speedup_spread"),
        at_least=True,
    )


def _overhead_target(row: dict) -> dict:
    value, limit = row["overhead_fraction"], row["overhead_target"]
    return target(
        "sweep_overhead",
        f"{row['scenario']} {row['design']}",
        "",
        value,
        limit,
        value <= limit and not row["failed"],
        row["overhead_fraction_spread"],
    )
