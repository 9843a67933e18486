"""Do bench runs agree? ``python -m blf_drake.bench.stability A.json B.json ...``

Reads reports of ``python -m blf_drake.bench --json`` (run one after
another on one machine) and prints every headline of each, side by side:
the closed loops' ``ratio_to_drake_idc`` per arm and integrator, the
analysis' ``ratio_to_state_only`` and the online regressor's
``ratio_to_inverse_dynamics`` per arm, the sweep's ``speedup`` and a sweep
run's ``overhead_fraction`` (where the reports have them), with how far
apart the runs are: (max - min) / min. Exit status 0 if every headline
agrees within :data:`AGREEMENT` (10 %), 1 if one does not, 2 on a
report that cannot be read. Each run's lowest ``cpu_share`` is printed
too: below 0.9 that run had a busy machine.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: Headlines agree when (max - min) / min is at most this.
AGREEMENT = 0.10


def headlines(report: dict) -> dict[str, float]:
    """Every headline of one report, by a name that says what it is."""
    found = {}
    for row in report.get("closed_loop", ()):
        found[f"(a)/(b) {row['arm']} {row['integrator']}"] = row["ratio_to_drake_idc"]
    for row in report.get("analysis", ()):
        found[f"analysis {row['arm']}"] = row["ratio_to_state_only"]
    for row in report.get("regressor", ()):
        if row["variant"] == "online":
            found[f"online regressor {row['arm']}"] = row["ratio_to_inverse_dynamics"]
    for row in report.get("sweep_scaling", ())[1:]:
        found[f"sweep speedup {row['workers']} workers"] = row["speedup"]
    for row in report.get("sweep_overhead", ()):
        found[f"sweep run overhead {row['scenario']}"] = row["overhead_fraction"]
    return found


def disagreement(values: list[float]) -> float:
    """(max - min) / min of one headline over the runs."""
    return (max(values) - min(values)) / min(values)


def compare(reports: list[dict]) -> list[dict]:
    """One row per headline the reports share: its values, how far apart."""
    every = [headlines(report) for report in reports]
    shared = [name for name in every[0] if all(name in h for h in every)]
    rows = []
    for name in shared:
        values = [h[name] for h in every]
        apart = disagreement(values)
        rows.append(
            {
                "headline": name,
                "values": values,
                "apart": apart,
                "agree": apart <= AGREEMENT,
            }
        )
    return rows


def lowest_cpu_share(report: dict) -> float | None:
    shares = [
        row["cpu_share"]
        for section in ("closed_loop", "analysis")
        for row in report.get(section, ())
        if "cpu_share" in row
    ]
    return min(shares) if shares else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m blf_drake.bench.stability",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("reports", type=Path, nargs="+", help="bench --json reports")
    args = parser.parse_args(argv)
    try:
        reports = [json.loads(path.read_text()) for path in args.reports]
    except (OSError, ValueError) as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return 2
    rows = compare(reports)
    width = max((len(row["headline"]) for row in rows), default=8)
    for row in rows:
        values = "  ".join(f"{v:7.3f}" for v in row["values"])
        verdict = "agree" if row["agree"] else "DO NOT AGREE"
        print(f"{row['headline']:<{width}}  {values}  {row['apart']:6.1%}  {verdict}")
    shares = [lowest_cpu_share(report) for report in reports]
    print(
        "lowest cpu/wall per run: "
        + ", ".join("-" if s is None else f"{s:.2f}" for s in shares)
    )
    held = all(row["agree"] for row in rows)
    print(
        f"every headline within {AGREEMENT:.0%}: {'yes' if held else 'NO'} "
        f"({sum(row['agree'] for row in rows)} of {len(rows)})"
    )
    return 0 if held else 1


if __name__ == "__main__":
    sys.exit(main())
