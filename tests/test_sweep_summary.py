"""A sweep's summary and figures: violations split by whether the theorem's
conditions held, the paper's claim said with counts, figures that never
round a value below the bound up to it, and the ECDF drawn from the runs."""

from __future__ import annotations

import numpy as np
import pytest

from blf_drake.outputs.sweep_plots import (
    plot_ecdf,
    plot_ecdf_by_conditions,
    plot_ratio_against_scale,
    write_sweep_figures,
)
from blf_drake.outputs.tables import format_sweep_table
from blf_drake.sweep.summary import (
    claim_lines,
    count_text,
    ratio_text,
    summarize,
    worst_ratio,
)

DESIGNS = ("log", "tan", "idc_exact")


def record(run, design, ratios, held, failed=(), scale=1.0, vdot=-1.0):
    """A record as run_one writes it, with what the summary reads."""
    premises = None
    if held is not None:
        premises = {
            name: {"holds": name not in failed, "detail": ""}
            for name in ("chi_bound", "gain_condition", "accurate_solution")
        }
    return {
        "run": run,
        "design": design,
        "draws": {"true_theta_scale": [scale, scale + 0.2]},
        "report": {
            "max_abs_e_over_delta": ratios,
            "violated": max(ratios) >= 1.0,
            "max_Vdot": vdot if held is not None else None,
            "status": "ok",
            "theorem_conditions_hold": held,
            "premises": premises,
        },
    }


@pytest.fixture
def records():
    return [
        record(0, "log", [0.5, 0.9999987], True),
        record(1, "log", [0.3, 0.7], False, ["chi_bound"], scale=0.6),
        record(2, "log", [0.2, 0.4], True, scale=1.3),
        record(0, "tan", [0.6, 0.8], True),
        record(1, "tan", [1.02, 0.5], True, scale=0.6, vdot=0.3),
        record(2, "tan", [1.1, 0.5], False, ["chi_bound", "gain_condition"]),
        record(0, "idc_exact", [0.4, 0.3], None),
        record(1, "idc_exact", [1.3, 0.3], None),
        {"run": 2, "design": "idc_exact", "error": "RuntimeError: x"},
    ]


def test_a_value_below_one_is_never_shown_as_one():
    assert ratio_text(0.9999987) == "0.999999"  # the digits it takes to stay < 1
    assert ratio_text(0.99995) == "0.99995"
    assert ratio_text(0.81234) == "0.8123"
    assert ratio_text(1.0000001) == "1"
    assert ratio_text(1.17) == "1.17" and ratio_text(None) == "-"
    for value in np.linspace(0.999, 1.0, 400, endpoint=False):
        assert float(ratio_text(value)) < 1.0


def test_a_share_is_never_rounded_to_none_or_all():
    assert count_text(1, 250) == "1 (<1%)"
    assert count_text(199, 200) == "199 (>99%)"
    assert count_text(0, 200) == "0 (0%)" and count_text(200, 200) == "200 (100%)"
    assert count_text(50, 200) == "50 (25%)" and count_text(0, 0) == "-"


def test_a_run_stopped_at_the_barrier_between_samples_counts_as_at_it():
    """The monitor saw |e_i| ≥ Δ_i at a step; the log, 1 ms apart, did not."""
    stopped = record(0, "log", [0.9993, 0.5], True)["report"]
    stopped["violated"], stopped["status"] = True, "barrier_crossed"
    assert worst_ratio(stopped) == 1.0
    assert worst_ratio(record(0, "log", [0.9993, 0.5], True)["report"]) == 0.9993


def test_violations_are_split_by_the_theorems_conditions(records):
    log, tan, baseline = summarize(records, DESIGNS)
    assert (log.held.runs, log.held.violations) == (2, 0)
    assert (log.not_held.runs, log.failed_premises) == (1, {"chi_bound": 1})
    assert log.worst_max_abs_e_over_delta == 0.9999987
    assert (tan.held.runs, tan.held.violations, tan.held.violating_runs) == (2, 1, [1])
    assert (tan.not_held.violations, tan.violations) == (1, 2)
    assert tan.failed_premises == {"chi_bound": 1, "gain_condition": 1}
    assert (tan.vdot_nonpositive, tan.vdot_runs) == (2, 3)
    assert baseline.held is None and baseline.not_held is None
    assert (baseline.runs, baseline.reported, baseline.failures) == (3, 2, 1)
    assert baseline.vdot_runs == 0


def test_the_table_and_the_claim_say_it_with_counts(records):
    summaries = summarize(records, DESIGNS)
    table = format_sweep_table(summaries)
    (log_row,) = [line for line in table.splitlines() if line.startswith("log")]
    assert log_row.split() == [
        *("log", "3", "0", "0", "(0%)", "0.999999", "3", "(100%)"),
        *("2", "0", "(0%)", "0.999999", "1", "0", "(0%)", "0.7"),
    ]
    (baseline_row,) = [x for x in table.splitlines() if x.startswith("idc_exact")]
    assert baseline_row.split()[-7:] == ["-"] * 7
    claim, verdict, broken, *why = claim_lines(summaries, ["log", "tan"])
    assert claim == (
        "paper's claim: log and tan never leave the bound in a run whose "
        "conditions hold"
    )
    assert verdict == (
        "  NOT KEPT: runs that left it, of those whose conditions held: "
        "log 0 of 2, tan 1 of 2"
    )
    assert broken == "  tan left it with its conditions holding: runs 1"
    assert why == [
        "log: conditions did not hold in 1 of 3 runs (failed: χ bound 1)",
        "tan: conditions did not hold in 1 of 3 runs (failed: χ bound 1, β > 0 1)",
    ]
    kept = [r for r in records if r["run"] != 1 or r["design"] != "tan"]
    assert claim_lines(summarize(kept, DESIGNS), ["log", "tan"])[1].startswith(
        "  kept: "
    )


def test_the_ecdf_is_the_runs_worst_ratios(records):
    fig = plot_ecdf(records, DESIGNS, "test")
    ax = fig.axes[0]
    lines = {line.get_label().split()[0]: line for line in ax.get_lines()}
    x, y = lines["tan"].get_xdata(), lines["tan"].get_ydata()
    np.testing.assert_allclose(x[1:], [0.8, 1.02, 1.1])  # sorted, one per run
    np.testing.assert_allclose(y, [0.0, 1 / 3, 2 / 3, 1.0])
    assert "2 of 3 runs at 1 or past" in lines["tan"].get_label()
    assert any(list(line.get_xdata()) == [1.0, 1.0] for line in ax.get_lines())
    assert len(lines["idc_exact"].get_xdata()) == 1 + 2  # the failed run: none


def test_the_split_ecdf_and_the_scatter_show_each_run_once(records):
    split = plot_ecdf_by_conditions(records, DESIGNS, "test")
    assert [ax.get_title() for ax in split.axes] == ["log", "tan"]  # no theorem
    tan = split.axes[1]
    held, not_held = (
        line for line in tan.get_lines() if "conditions" in line.get_label()
    )
    assert len(held.get_xdata()) - 1 + len(not_held.get_xdata()) - 1 == 3
    scatter = plot_ratio_against_scale(records, DESIGNS, "test")
    points = sum(len(c.get_offsets()) for c in scatter.axes[1].collections)
    assert points == 3
    np.testing.assert_allclose(
        sorted(scatter.axes[1].collections[0].get_offsets()[:, 0]), [0.7, 1.1]
    )


def test_the_figures_are_written(tmp_path, records):
    paths = write_sweep_figures(records, DESIGNS, tmp_path / "figs", "test")
    assert [p.name for p in paths] == [
        "sweep_ecdf.png",
        "sweep_ecdf_conditions.png",
        "sweep_ratio_scale.png",
    ]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_runs_whose_certified_bound_reaches_the_cap_are_counted(records):
    """Given Δ, the runs whose bound certified by V(0) is at the gain's cap
    (1 − 1e-6) Δ_i for some joint, counted by hand here: log's runs 0 and 2
    (one joint each, one exactly at Δ, one between the cap and Δ), none of
    tan's; none without Δ."""
    Delta = [0.1, 0.2]
    bounds = {
        ("log", 0): [0.05, 0.2],  # joint 2 at Δ
        ("log", 1): [0.0999998, 0.1],  # 1 − 2e-6 of Δ_1: short of the cap
        ("log", 2): [0.09999995, 0.1],  # 1 − 5e-7 of Δ_1: past the cap
        ("tan", 0): [0.09, 0.19],
        ("tan", 1): [0.09, 0.19],
        ("tan", 2): [0.09, 0.19],
    }
    for record in records:
        key = (record["design"], record["run"])
        if key in bounds:
            record["report"]["certified_e_bound"] = bounds[key]
        elif "report" in record:
            record["report"]["certified_e_bound"] = None
    log, tan, baseline = summarize(records, DESIGNS, Delta)
    assert (log.certified_at_cap, tan.certified_at_cap) == (2, 0)
    assert baseline.certified_at_cap is None
    lines = claim_lines([log, tan, baseline], ["log", "tan"])
    (line,) = [x for x in lines if "certified no bound" in x]
    assert line == (
        "  log: in 2 of 3 runs V(0) certified no bound short of the gain's cap, "
        "(1 − 1e-6) Δ_i:"
    )
    following = lines[lines.index(line) + 1]
    assert following.startswith("    there the certificate leaves no")
    assert all(
        s.certified_at_cap is None for s in summarize(records, DESIGNS)
    )
